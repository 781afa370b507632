// Workers: who is working on what, queue lengths, and failed jobs with their tracebacks.
import { api } from "../api.js";
import { sparklinePath } from "../charts.js";
import { clear, errorBox, fmtAge, fmtNumber, h, sparkSvg } from "../dom.js";

const REFRESH_MS = 2000;
// A worker's system samples (GET /queue: its last 15 minutes), each as its latest value and a
// sparkline: CPU (100% = one core), resident memory, and the frames its chunks played.
const METRICS = [["cpu_percent", "CPU", (v) => `${fmtNumber(v, 0)}%`], ["rss_mb", "memory", (v) => `${fmtNumber(v, 0)} MB`],
  ["frames_per_s", "frames/s", (v) => fmtNumber(v, 0)]];

function metricCell(samples, key, format) {
  if (!samples.length) return h("td", { class: "muted" }, "–");
  const values = samples.map((m) => m[key]);
  const svg = sparkSvg(sparklinePath(values, 60, 14), 60, 16);
  return h("td", { class: "num metric", dataset: { metric: key }, title: `the last ${samples.length} samples, one each 10 s` },
    format(values[values.length - 1]), " ", svg);
}

export async function workersPage(view) {
  const body = h("div", { id: "queue" });
  view.append(h("div", { class: "page-head" }, h("h1", {}, "Workers and queue")), body);
  let timer = null;
  async function refresh() {
    let status;
    try {
      status = await api.queue();
    } catch (error) {
      clear(body).append(errorBox(error));
      timer = setTimeout(refresh, REFRESH_MS);
      return;
    }
    clear(body);
    if (!status.available) {
      body.append(h("p", { class: "error" }, `The queue is not reachable: ${status.reason}. `
        + "Runs wait in the database until a worker's reconciler enqueues them."));
    }
    body.append(
      h("h2", {}, `Workers (${status.workers.length})`),
      h("table", { class: "workers" },
        h("thead", {}, h("tr", {}, ["name", "host", "pid", "queue", "state", "current job", "last heartbeat", "alive", ...METRICS.map(([, label]) => label)].map((t) => h("th", {}, t)))),
        h("tbody", {}, status.workers.length ? status.workers.map((w) => h("tr", {},
          h("td", {}, w.name), h("td", {}, w.hostname), h("td", { class: "num" }, w.pid),
          h("td", {}, (w.queues || []).join(", ") || "–"), h("td", {}, w.state),
          h("td", {}, w.current_job ? (w.run_id ? h("a", { href: `#/runs/${w.run_id}` }, w.current_job) : w.current_job) : "–"), h("td", { title: w.last_heartbeat || "" }, w.last_heartbeat ? `${fmtAge(w.last_heartbeat)} ago` : "–"),
          h("td", {}, w.alive ? "yes" : "no"),
          METRICS.map(([key, , format]) => metricCell(w.metrics || [], key, format))))
          : h("tr", {}, h("td", { colspan: 8 + METRICS.length, class: "muted" }, "No worker is registered: start one with `hne worker`."))),
      ),
      h("h2", {}, `Active runs (${(status.runs || []).length})`),
      h("table", { class: "active-runs" },
        h("thead", {}, h("tr", {}, ["run", "status", "last progress", "expected within", "state"].map((t) => h("th", {}, t)))),
        h("tbody", {}, (status.runs || []).length ? status.runs.map((r) => h("tr", { class: r.stalled ? "stalled" : "" },
          h("td", {}, h("a", { href: `#/runs/${r.run_id}` }, `#${r.run_id}`)), h("td", {}, r.status),
          h("td", { title: r.last_progress_at }, `${fmtAge(r.last_progress_at)} ago`),
          h("td", { class: "num" }, `${Math.round(r.expected_within_s)} s`),
          h("td", {}, r.stalled ? h("span", { class: "bad" }, `stalled: ${r.reason}`) : "progressing")))
          : h("tr", {}, h("td", { colspan: 5, class: "muted" }, "No run is queued or running.")))),
      h("h2", {}, "Queues"),
      h("table", { class: "queues" },
        h("thead", {}, h("tr", {}, h("th", {}, "queue"), Object.entries(status.queue_fields || {}).map(([k, what]) => h("th", { title: what }, k)))),
        h("tbody", {}, Object.entries(status.queues || {}).map(([name, q]) => h("tr", {}, h("td", {}, name),
          Object.keys(status.queue_fields || {}).map((k) => h("td", { class: "num" }, q[k] ?? "–")))))),
      h("h2", {}, `Failed jobs (${(status.failed_jobs || []).length})`),
      (status.failed_jobs || []).length ? h("div", { class: "failed" }, status.failed_jobs.map((job) => h("details", {},
        h("summary", {}, `${job.id} — ${job.function}(${(job.args || []).join(", ")}) `, job.ended_at ? h("span", { class: "muted" }, fmtAge(job.ended_at) + " ago") : ""),
        h("pre", {}, job.traceback || job.exc_info || "(no traceback)"))))
        : h("p", { class: "muted" }, "None."));
    timer = setTimeout(refresh, REFRESH_MS);
  }
  await refresh();
  return () => clearTimeout(timer);
}
