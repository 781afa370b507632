// Sweeps: the list (#/sweeps) and a sweep's page (#/sweeps/<id>): every point with its runs,
// n, mean and t-interval; the best point and what choosing it means; the score against each
// swept field and a parallel-coordinates view; pause, resume and cancel as a whole. Live: the
// runs stream says when one of its runs changed, and the page reads the sweep again.
import { api, runListEvents } from "../api.js";
import { errorBox, fmtAge, fmtDuration, fmtFrames, fmtNumber, h, plot, statusBadge } from "../dom.js";
import { scoreByField, sweepParcoords } from "../sweep_charts.js";

const RELOAD_MS = 1000; // a burst of run changes (a generation of 8 runs) is one read
const PENDING_MS = 2000; // while the tests that score its runs are played

const counts = (runs) => Object.entries(runs).sort().map(([s, n]) => `${n} ${s}`).join(", ");

export async function sweepsPage(view) {
  const page = await api.listSweeps({ limit: 200 });
  view.append(h("div", { class: "page-head" }, h("h1", {}, "Sweeps"),
    h("a", { class: "button", href: "#/new" }, "New sweep (the new-run form)")));
  if (!page.items.length) {
    view.append(h("p", { class: "muted", id: "no-sweeps" }, "No sweeps yet: on the new-run form, list fields to sweep, or use `hne sweep`."));
    return null;
  }
  view.append(h("table", { id: "sweeps-table" },
    h("thead", {}, h("tr", {}, ["id", "name", "status", "swept fields", "seeds", "runs", "created"].map((t) => h("th", {}, t)))),
    h("tbody", {}, page.items.map((s) => h("tr", { dataset: { sweep: s.id } },
      h("td", {}, h("a", { href: `#/sweeps/${s.id}` }, s.id)), h("td", {}, h("a", { href: `#/sweeps/${s.id}` }, s.name)),
      h("td", {}, statusBadge(s.status)), h("td", {}, s.fields.join(", ")), h("td", { class: "num" }, s.seeds),
      h("td", {}, counts(s.runs)), h("td", {}, `${fmtAge(s.created_at)} ago`))))));
  return null;
}

const interval = (p) => (p.ci_low === null ? "–" : `[${fmtNumber(p.ci_low, 2)}, ${fmtNumber(p.ci_high, 2)}]`);
const compareLink = (groups) => `#/compare?groups=${groups.map(encodeURIComponent).join(",")}`;

function pointsTable(sweep, fields) {
  const best = sweep.best?.index;
  return h("table", { id: "sweep-points" },
    h("thead", {}, h("tr", {}, ["point", ...fields, "scored", "mean", "std", `${Math.round(100 * sweep.scoring.ci_level)}% interval`, "runs", ""].map((t) => h("th", {}, t)))),
    h("tbody", {}, sweep.points.map((p) => h("tr", { dataset: { point: p.index }, class: p.index === best ? "best" : null },
      h("td", { class: "num" }, p.index), fields.map((f) => h("td", { class: "num" }, String(p.values[f]))),
      h("td", { class: "num" }, `${p.n} / ${p.runs.length}`), h("td", { class: "num point-mean" }, fmtNumber(p.mean, 2)),
      h("td", { class: "num" }, fmtNumber(p.std, 2)), h("td", { class: "num point-ci" }, interval(p)),
      h("td", {}, p.runs.map((r) => h("a", { href: `#/runs/${r.id}`, class: "point-run", title: `run ${r.id}, seed ${r.seed}: ${r.status}` },
        statusBadge(r.status), r.score === null ? "" : ` ${fmtNumber(r.score, 1)}`))),
      h("td", {}, h("a", { href: compareLink([p.group]) }, "group"))))));
}

function bestCard(sweep) {
  if (!sweep.best) {
    return h("p", { id: "sweep-best", class: "muted" }, "No best point yet: a point needs two completed runs for an interval.");
  }
  const point = sweep.points[sweep.best.index];
  return h("div", { id: "sweep-best", class: "card" }, h("div", { class: "card-title" }, "best point"),
    h("div", { class: "card-value" }, `#${point.index}: ${Object.entries(point.values).map(([k, v]) => `${k}=${v}`).join(" ")}`),
    h("p", {}, `mean ${fmtNumber(sweep.best.mean, 2)}, ${Math.round(100 * sweep.scoring.ci_level)}% interval ${interval(sweep.best)} over ${point.n} runs. `,
      h("a", { href: compareLink([point.group]) }, "its group")),
    h("small", { class: "help" }, sweep.best.note));
}

export async function sweepPage(view, id) {
  let sweep = await api.getSweep(id);
  const fields = sweep.fields;
  const head = h("div", { class: "page-head" });
  const message = h("div", { class: "form-message" });
  const summary = h("p", { id: "sweep-summary", class: "muted" });
  const best = h("div");
  const table = h("div");
  const parcoords = h("div", { class: "chart", id: "sweep-parcoords" });
  const parcoordsNote = h("p", { class: "muted", id: "sweep-parcoords-note" });
  const byField = fields.map((f) => h("div", { class: "chart sweep-field", dataset: { field: f } }));
  view.append(head, message, summary, best, h("h2", {}, "Points"), table,
    h("h2", {}, "Where the score lies"), parcoordsNote, parcoords, ...byField);

  const act = (label, action) => h("button", { type: "button", id: `sweep-${action}`, onclick: async () => {
    message.replaceChildren();
    try { sweep = await api.controlSweep(id, action); draw(); } catch (error) { message.append(errorBox(error)); }
  } }, label);

  function draw() {
    const live = sweep.status === "running" || sweep.status === "paused";
    head.replaceChildren(h("h1", {}, h("span", { id: "sweep-name" }, sweep.name), " ", h("span", { id: "sweep-status" }, statusBadge(sweep.status))),
      h("div", { class: "controls" }, sweep.status === "running" ? act("Pause", "pause") : "",
        sweep.status === "paused" ? act("Resume", "resume") : "", live ? act("Cancel", "cancel") : "",
        h("a", { class: "button", href: compareLink(sweep.points.map((p) => p.group)) }, "Compare every point")));
    const cost = sweep.estimate;
    summary.replaceChildren(`${sweep.points.length} points (${sweep.mode}) × ${sweep.seeds} seeds; runs: ${counts(sweep.runs)}; `
      + `at most ${sweep.parallel} playing at once. Estimated at the start: ${fmtFrames(cost.total_frames)} training frames`
      + (cost.wall_s === null ? "." : `, about ${fmtDuration(cost.wall_s)}.`) + " Each run is scored "
      + (sweep.scoring.score ? `by a test of its elite at ${fmtFrames(sweep.scoring.at_frames)} frames (${sweep.scoring.test_episodes} episodes on fresh seeds)` : "once it has completed")
      + ` (as on the compare page); intervals: ${sweep.scoring.ci_method_text}.`
      + (sweep.scoring.note ? ` ${sweep.scoring.note}.` : ""));
    best.replaceChildren(bestCard(sweep));
    table.replaceChildren(pointsTable(sweep, fields));
    const { figure, left } = sweepParcoords(sweep, fields);
    parcoordsNote.textContent = left ? `${left} of ${sweep.points.length} points have no completed run yet and are not drawn.` : "";
    plot(parcoords, figure);
    fields.forEach((f, i) => plot(byField[i], scoreByField(sweep, f)));
    if (sweep.scoring.pending.length) reload(PENDING_MS); // tests land without a run event
  }

  let timer = null;
  const reload = (after = RELOAD_MS) => {
    clearTimeout(timer);
    timer = setTimeout(async () => {
      try { sweep = await api.getSweep(id); draw(); } catch (error) { message.replaceChildren(errorBox(error)); }
    }, after);
  };
  draw();
  const close = runListEvents({ ready: () => reload(), run: (run) => { if (run.sweep_id === id) reload(); }, refresh: () => reload() });
  return () => { close(); clearTimeout(timer); };
}
