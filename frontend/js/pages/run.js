// Run detail, section by section (pages/run/): the head with its controls and warnings, the
// initial policies' probe, the charts of the generations, the elite's weight statistics, the
// elites with downloads and replay, the elite's lineage, and the config. This module holds
// the page's state (the
// run and its generations), fetches them and keeps them live over SSE, and tells each
// section what changed.
import { api, contract, runEvents } from "../api.js";
import { h } from "../dom.js";
import { chartsSection } from "./run/charts.js";
import { elitesSection } from "./run/elites.js";
import { headSection } from "./run/head.js";
import { lineageSection } from "./run/lineage.js";
import { logSection } from "./run/log.js";
import { probeSection } from "./run/probe.js";
import { weightsSection } from "./run/weights.js";

const CURVE_POINTS = 1000; // the API thins long runs to this many generations
const RUN_REFRESH_MS = 300; // events come in bursts: the run is read again once per burst
const RESULTS_REFRESH_MS = 1000; // elites and weight statistics: heavier, read less often

function flatten(config, prefix = "") {
  return Object.entries(config).flatMap(([key, value]) =>
    value && typeof value === "object" && !Array.isArray(value) && Object.keys(value).length
      ? flatten(value, `${prefix}${key}.`)
      : [[`${prefix}${key}`, Array.isArray(value) ? value.join(", ") : JSON.stringify(value)]]);
}

function configSection(run) {
  return h("section", {}, h("details", { id: "config" }, h("summary", {}, "Hyperparameters"),
    h("table", { class: "config" }, h("tbody", {}, flatten(run.config).map(([k, v]) => h("tr", {}, h("th", {}, k), h("td", {}, v)))))));
}

export async function runPage(view, runId) {
  // Both at once: a long run's generations are the slow part of opening its page.
  const [run, page] = await Promise.all([api.getRun(runId),
    api.generations(runId, { fields: contract.curve_fields, maxPoints: CURVE_POINTS })]);
  const state = { runId, run, generations: page.items, start: Date.parse(run.started_at || run.created_at) };

  const head = headSection(state, (changed) => setRun(changed));
  const probe = probeSection(state);
  const charts = chartsSection(state, page);
  const weights = weightsSection(state);
  const elites = elitesSection(state);
  const runLog = logSection(state);
  const lineage = lineageSection(state);
  view.append(head.element, probe.element, charts.element, weights.element, elites.element,
    lineage.element, runLog.element, configSection(run));
  function setRun(changed) {
    state.run = changed;
    head.draw();
    probe.draw();
  }
  setRun(run);
  await charts.draw();

  // -- live: new generations are drawn once per animation frame, the run re-read per burst --
  const pending = [];
  let frame = null;
  function flush() {
    frame = null;
    const fresh = pending.splice(0);
    if (!fresh.length) return;
    state.generations.push(...fresh);
    charts.extend(fresh);
    reloadResults();
  }
  // The weight statistics and the elites grow with the run too: read again once per burst.
  let resultsTimer = null;
  const reloadResults = () => {
    clearTimeout(resultsTimer);
    resultsTimer = setTimeout(() => { elites.load(); weights.load(); lineage.load(); }, RESULTS_REFRESH_MS);
  };
  let refreshTimer = null;
  const refreshRun = () => {
    clearTimeout(refreshTimer);
    refreshTimer = setTimeout(async () => {
      try { setRun(await api.getRun(runId)); } catch { /* the next event tries again */ }
    }, RUN_REFRESH_MS);
  };
  const last = state.generations.length ? state.generations[state.generations.length - 1].index : -1;
  const close = contract.finished.includes(run.status) ? () => {} : runEvents(runId, last, {
    generation: (g) => { pending.push(g); frame ??= requestAnimationFrame(flush); refreshRun(); },
    status: () => refreshRun(),
    end: () => { refreshRun(); elites.load(); setTimeout(runLog.load, RUN_REFRESH_MS * 2); },
  });

  await Promise.all([elites.load(), weights.load(), runLog.load()]);
  head.checkStall();
  return () => {
    close(); head.close(); runLog.close(); clearTimeout(refreshTimer); clearTimeout(resultsTimer);
    if (frame) cancelAnimationFrame(frame);
  };
}
