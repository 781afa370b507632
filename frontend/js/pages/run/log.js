// The run's log: what the workers did with it, a line each (GET /runs/{id}/log, from Redis:
// recent lines, a courtesy; the stored results are the database's). Read again every few
// seconds while the run is active.
import { api, contract } from "../../api.js";
import { h } from "../../dom.js";

const LOG_MS = 3000;
const LINES = 300;

const clock = (seconds) => new Date(seconds * 1000).toLocaleTimeString([], { hour12: false });

export function logSection(state) {
  const list = h("ol", { class: "run-log", id: "run-log-lines" });
  const note = h("p", { class: "muted" });
  const element = h("details", { id: "run-log", open: contract.active.includes(state.run.status) },
    h("summary", {}, h("h2", { class: "inline" }, "Log")), note, list);
  let timer = null;
  async function load() {
    clearTimeout(timer);
    try {
      const lines = await api.runLog(state.runId, LINES);
      note.textContent = lines.length ? `The newest ${lines.length} line(s), kept a week in the queue's Redis.`
        : "No line yet (or the queue's Redis was emptied since): the workers write one per stored chunk and phase.";
      list.replaceChildren(...lines.map((line) => h("li", { class: `log-${line.level}` },
        h("time", {}, clock(line.at)), " ", h("span", { class: "muted" }, line.worker), " ", line.text)));
    } catch { /* the next read tries again */ }
    if (contract.active.includes(state.run.status)) timer = setTimeout(load, LOG_MS);
  }
  return { element, load, close: () => clearTimeout(timer) };
}
