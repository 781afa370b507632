// A sweep's figures, pure data → figure (no DOM, no fetching), from GET /sweeps/{id}: the final
// score against each swept field (each run a dot, each point its mean and t-interval) and a
// parallel-coordinates view of every point (Plotly parcoords: one axis per field, the last the
// point's mean score, lines coloured by it). Inselberg's parallel coordinates; the view W&B's
// sweeps and Optuna's plot_parallel_coordinate give of a search.
import { baseLayout, COLORS } from "./charts.js";

const numeric = (values) => values.every((v) => typeof v === "number");

// A field's axis: numbers on a linear or, when they span a decade or more and are all
// positive (step sizes), a log axis; anything else (names, booleans) as categories in the
// order the sweep lists them.
export function fieldAxis(values) {
  const distinct = [...new Set(values.map((v) => JSON.stringify(v)))].map((v) => JSON.parse(v));
  if (numeric(distinct)) {
    const positive = distinct.every((v) => v > 0);
    const log = positive && Math.max(...distinct) / Math.min(...distinct) >= 10;
    return { kind: log ? "log" : "linear", values: distinct.sort((a, b) => a - b) };
  }
  return { kind: "category", values: distinct };
}

const position = (axis, value) => (axis.kind === "category"
  ? axis.values.findIndex((v) => JSON.stringify(v) === JSON.stringify(value)) : value);

export function scoreByField(sweep, field) {
  const axis = fieldAxis(sweep.points.map((p) => p.values[field]));
  const scored = sweep.points.filter((p) => p.mean !== null);
  const dots = sweep.points.flatMap((p) => p.runs.filter((r) => r.score !== null)
    .map((r) => ({ x: position(axis, p.values[field]), y: r.score, text: `run ${r.id} (seed ${r.seed}), point ${p.index}` })));
  const data = [
    { type: "scatter", mode: "markers", name: "a run", x: dots.map((d) => d.x), y: dots.map((d) => d.y),
      text: dots.map((d) => d.text), hoverinfo: "text+y", marker: { color: "#9aa5b1", size: 6, opacity: 0.7 } },
    { type: "scatter", mode: "markers", name: `a point's mean (${Math.round(100 * sweep.scoring.ci_level)}% t-interval)`,
      x: scored.map((p) => position(axis, p.values[field])), y: scored.map((p) => p.mean),
      text: scored.map((p) => `point ${p.index}: ${p.group}`), hoverinfo: "text+y",
      error_y: { type: "data", symmetric: false, visible: true, color: COLORS[0],
        array: scored.map((p) => (p.ci_high === null ? 0 : p.ci_high - p.mean)),
        arrayminus: scored.map((p) => (p.ci_low === null ? 0 : p.mean - p.ci_low)) },
      marker: { color: COLORS[0], size: 9, symbol: "diamond" } },
  ];
  const xaxis = { title: { text: field }, type: axis.kind === "category" ? "linear" : axis.kind };
  if (axis.kind === "category") Object.assign(xaxis, { tickvals: axis.values.map((_, i) => i), ticktext: axis.values.map(String) });
  else if (axis.values.length <= 12) Object.assign(xaxis, { tickvals: axis.values, ticktext: axis.values.map(String) });
  return { data, layout: baseLayout(`Final score against ${field}`, {
    xaxis, yaxis: { title: { text: sweep.scoring.score ? `score (${sweep.scoring.score})` : "score" } }, hovermode: "closest" }) };
}

// One line per point with a mean; points still without a scored run are left out (the count
// is returned beside the figure, for the page to say).
export function sweepParcoords(sweep, fields) {
  const scored = sweep.points.filter((p) => p.mean !== null);
  const dimensions = fields.map((field) => {
    const axis = fieldAxis(sweep.points.map((p) => p.values[field]));
    const at = scored.map((p) => position(axis, p.values[field]));
    if (axis.kind === "category") {
      return { label: field, values: at, tickvals: axis.values.map((_, i) => i), ticktext: axis.values.map(String) };
    }
    if (axis.kind === "log") {
      return { label: `${field} (log)`, values: at.map(Math.log10), tickvals: axis.values.map(Math.log10), ticktext: axis.values.map(String) };
    }
    return { label: field, values: at };
  });
  dimensions.push({ label: "mean score", values: scored.map((p) => p.mean) });
  const figure = {
    data: [{ type: "parcoords", dimensions,
      line: { color: scored.map((p) => p.mean), colorscale: "Viridis", showscale: true, colorbar: { title: { text: "mean" } } } }],
    layout: baseLayout("Every point: fields and mean score", { margin: { l: 70, r: 70, t: 100, b: 30 }, height: 410 }),
  };
  return { figure, left: sweep.points.length - scored.length };
}
