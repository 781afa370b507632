// Chart builders: pure functions from API data to Plotly figures ({data, layout}) or to the
// updates that Plotly.extendTraces takes. No DOM, no fetching: the pages draw what these return.

export const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf",
  "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22"];

const X_TITLES = { frames: "frames", generations: "generation", wall: "wall time (s)" };

// A generation axis with whole ticks only: Plotly's automatic step is at least range/nticks,
// so nticks no larger than the generations drawn never gives 0.5 (it did, early in a run).
export const generationAxis = (count) => ({ title: { text: "generation" },
  nticks: Math.min(10, Math.max(2, count)) });
const xAxis = (x, count) => (x === "generations" ? generationAxis(count) : { title: { text: X_TITLES[x] } });

export function baseLayout(title, extra = {}) {
  return {
    title: { text: title, font: { size: 14 }, x: 0, xanchor: "left" },
    margin: { l: 60, r: 20, t: 36, b: 90 },
    height: 340,
    legend: { orientation: "h", y: -0.3, yanchor: "top" },
    hovermode: "x unified",
    paper_bgcolor: "rgba(0,0,0,0)",
    plot_bgcolor: "#fff",
    ...extra,
  };
}

function rgba(hex, alpha) {
  const n = parseInt(hex.slice(1), 16);
  return `rgba(${(n >> 16) & 255},${(n >> 8) & 255},${n & 255},${alpha})`;
}

// The x value of a generation: its cumulative frames, its index, or seconds since `start`.
export function xOf(generation, mode, start) {
  if (mode === "generations") return generation.index;
  if (mode === "wall") return (Date.parse(generation.created_at) - start) / 1000;
  return generation.frames_total;
}

// "log y" on returns that can be negative (Pendulum, LunarLander), where a log axis would
// draw nothing: a signed log, sign(y)·log10(1 + |y|), ticked at ±1, 2, 5 × 10^k in the
// returns' own units and hovered with the raw value. It is close to log10(y) for returns
// above ~10, and one mapping for every run, so a curve grown by extendTraces keeps its scale.
export const symlog = (y) => (y === null || y === undefined ? y : Math.sign(y) * Math.log10(1 + Math.abs(y)));
const STEPS = [0, 1, 2, 3, 4, 5, 6, 7].flatMap((k) => [1, 2, 5].map((m) => m * 10 ** k));
const tickText = (v) => (Math.abs(v) < 1e4 ? String(v) : v.toExponential(0).replace("+", ""));

const POWERS = STEPS.filter((v) => v > 0 && Math.log10(v) % 1 === 0);
export const SYMLOG_DENSE_SPAN = 2.5; // signed-log units (decades) an axis may span with 1-2-5 ticks
export const SYMLOG_DECADE_SPAN = 5; // beyond this, ±1 goes too (it sat on 0)

// Ticks that stay apart: near 0 the 1-2-5 steps are 0.18 signed-log units apart, which
// overlapped once the returns spanned a few decades; such an axis gets one tick a decade,
// and a wider one drops ±1 as well. From the values drawn (raw returns), so a curve's axis
// is chosen once per full draw.
export function symlogTicks(values) {
  const ys = values.filter(Number.isFinite).map(symlog);
  const span = ys.length ? Math.max(0, ...ys) - Math.min(0, ...ys) : 0;
  const steps = span > SYMLOG_DECADE_SPAN ? POWERS.filter((v) => v >= 10)
    : span > SYMLOG_DENSE_SPAN ? POWERS : STEPS.filter((v) => v > 0);
  const ticks = [...steps.map((v) => -v).reverse(), 0, ...steps];
  return { tickvals: ticks.map(symlog), ticktext: ticks.map(tickText) };
}

function valueAxis(title, logY, traces = []) {
  if (!logY) return { title: { text: title } };
  const values = traces.flatMap((t) => t.y || []);
  return { title: { text: `${title} (signed log)` }, type: "linear", ...symlogTicks(values) };
}

// The traces on that scale: y mapped, the raw value kept for the hover.
function onScale(traces, logY) {
  if (!logY) return traces;
  return traces.map((t) => ({ ...t, y: t.y.map(symlog), customdata: t.y,
    ...(t.hoverinfo === "skip" ? {} : { hovertemplate: "%{customdata:.4g}" }) }));
}

// Smoothing as TensorBoard's slider does it: an exponential moving average with weight w in
// [0, 1), debiased so that the first points are not pulled towards zero; null stays null.
export function ema(ys, weight) {
  if (!weight) return ys;
  let last = 0;
  let seen = 0;
  return ys.map((y) => {
    if (y === null || y === undefined || !Number.isFinite(y)) return y;
    last = last * weight + (1 - weight) * y;
    seen += 1;
    return last / (1 - weight ** seen);
  });
}

// The traces smoothed (every y but the hover-less band edges' raw values go through ema).
function smoothed(traces, weight) {
  return weight ? traces.map((t) => ({ ...t, y: ema(t.y, weight) })) : traces;
}

const smoothTitle = (title, weight) => (weight ? `${title}, smoothed ${weight}` : title);

// Learning curve: elite validation mean with a ±std band, and population max / mean / median.
// Traces, in order: band upper, band lower (fills to upper), max, mean, median, and the elite
// last, drawn on top (it often equals the population max on solved tasks).
export const ELITE_TRACE = 5;
export function learningCurve(generations, { x = "frames", logY = false, start = 0, smoothing = 0 } = {}) {
  const xs = generations.map((g) => xOf(g, x, start));
  const elite = generations.map((g) => g.elite_validation_mean);
  const std = generations.map((g) => g.elite_validation_std || 0);
  const line = (name, ys, color, extra = {}) => ({
    type: "scatter", mode: "lines", name, x: xs, y: ys, line: { color, width: 1.5 }, ...extra,
  });
  const raw = smoothed([
      line("elite + std", elite.map((m, i) => m + std[i]), "rgba(0,0,0,0)",
        { showlegend: false, hoverinfo: "skip" }),
      line("elite ± std", elite.map((m, i) => m - std[i]), "rgba(0,0,0,0)",
        { fill: "tonexty", fillcolor: rgba(COLORS[0], 0.2), hoverinfo: "skip" }),
      line("population max", generations.map((g) => g.fitness_max), COLORS[1]),
      line("population mean", generations.map((g) => g.fitness_mean), COLORS[2]),
      line("population median", generations.map((g) => g.fitness_median), COLORS[3],
        { line: { color: COLORS[3], width: 1.5, dash: "dot" } }),
      line("elite (validation mean)", elite, COLORS[0], { line: { color: COLORS[0], width: 3 } }),
    ], smoothing);
  return {
    data: onScale(raw, logY),
    layout: baseLayout("Reward", {
      xaxis: xAxis(x, generations.length),
      yaxis: valueAxis(smoothTitle("episode return", smoothing), logY, raw),
    }),
  };
}

// What Plotly.extendTraces needs to append new points: build the same figure from only the
// new generations, and extend every trace of the drawn figure with that figure's x and y.
export function extension(figureOfNew) {
  const update = { x: figureOfNew.data.map((t) => t.x), y: figureOfNew.data.map((t) => t.y) };
  if (figureOfNew.data.every((t) => t.customdata)) update.customdata = figureOfNew.data.map((t) => t.customdata);
  return { update, traces: figureOfNew.data.map((_, i) => i) };
}

// Spread of the population's fitness per generation: min-max, 5-95% and 25-75% fans, median.
export function fitnessFan(generations, { x = "generations", start = 0, logY = false, smoothing = 0 } = {}) {
  const xs = generations.map((g) => xOf(g, x, start));
  const q = (key) => generations.map((g) => (g.summary || {})[key]);
  const band = (lo, hi, name, alpha) => [
    { type: "scatter", mode: "lines", x: xs, y: q(hi), line: { width: 0 }, showlegend: false,
      hoverinfo: "skip", name: `${name} high` },
    { type: "scatter", mode: "lines", x: xs, y: q(lo), line: { width: 0 }, fill: "tonexty",
      fillcolor: rgba(COLORS[2], alpha), name, hoverinfo: "skip" },
  ];
  const raw = smoothed([
      ...band("min", "max", "min–max", 0.12),
      ...band("q05", "q95", "5–95%", 0.22),
      ...band("q25", "q75", "25–75%", 0.35),
      { type: "scatter", mode: "lines", x: xs, y: q("median"), name: "median",
        line: { color: COLORS[2], width: 2 } },
    ], smoothing);
  return {
    data: onScale(raw, logY),
    layout: baseLayout("Population fitness spread", {
      xaxis: xAxis(x, generations.length), yaxis: valueAxis(smoothTitle("fitness", smoothing), logY, raw),
    }),
  };
}

// One stacked part per generation: a bar while a run is short; past BAR_LIMIT generations a
// stacked area, which says the same and which Plotly draws in a fraction of the time of a
// thousand SVG bars.
export const BAR_LIMIT = 200;
function stackedPart(generations, name, key, color, group) {
  return {
    name, x: generations.map((g) => g.index), y: generations.map((g) => g[key]),
    ...(generations.length <= BAR_LIMIT ? { type: "bar", marker: { color } }
      : { type: "scatter", mode: "lines", stackgroup: group, line: { color, width: 1 } }),
  };
}

function stackedLayout(title, yTitle, count) {
  return baseLayout(title, { barmode: "stack", xaxis: generationAxis(count),
    yaxis: { title: { text: yTitle } } });
}

// Seconds per generation spent evaluating, validating and decoding (decoding is part of both).
export function timingBreakdown(generations) {
  const bars = generations.length <= BAR_LIMIT;
  return {
    data: [stackedPart(generations, "evaluation", "evaluation_wall_s", COLORS[0], "time"),
      stackedPart(generations, "validation", "validation_wall_s", COLORS[4], "time"),
      { type: "scatter", mode: bars ? "lines+markers" : "lines", name: "of which decoding",
        x: generations.map((g) => g.index), y: generations.map((g) => g.decode_wall_s),
        line: { color: COLORS[8] } }],
    layout: stackedLayout("Time per generation", "seconds (summed over chunks)", generations.length),
  };
}

// Frames per generation: training evaluation and elite validation, what the budget is spent on.
export function framesSplit(generations) {
  return {
    data: [stackedPart(generations, "evaluation", "frames_evaluation", COLORS[0], "frames"),
      stackedPart(generations, "validation", "frames_validation", COLORS[4], "frames")],
    layout: stackedLayout("Frames per generation", "frames", generations.length),
  };
}

// HNE layer scales per generation (one line per generated layer).
export function layerScales(generations) {
  const names = [...new Set(generations.flatMap((g) => Object.keys(g.layer_scales || {})))];
  return {
    data: names.map((name, i) => ({
      type: "scatter", mode: "lines", name, x: generations.map((g) => g.index),
      y: generations.map((g) => (g.layer_scales || {})[name] ?? null),
      line: { color: COLORS[i % COLORS.length] },
    })),
    layout: baseLayout("Layer scales", {
      xaxis: generationAxis(generations.length), yaxis: { title: { text: "scale" } },
    }),
  };
}

// What an algorithm reports of its own update, one line per statistic (OpenAI-ES: the gradient
// estimate's norm, the update ratio ‖Δθ‖/‖θ‖ and the mean's norm), on a log axis: they differ
// by orders of magnitude. The names are the data's, so a new algorithm's statistics show too.
export function algorithmStats(generations) {
  const names = [...new Set(generations.flatMap((g) => Object.keys(g.algorithm_stats || {})))];
  return {
    data: names.map((name, i) => ({
      type: "scatter", mode: "lines", name: name.replaceAll("_", " "), x: generations.map((g) => g.index),
      y: generations.map((g) => (g.algorithm_stats || {})[name] ?? null),
      line: { color: COLORS[(i + 3) % COLORS.length] },
    })),
    layout: baseLayout("Update statistics", {
      xaxis: generationAxis(generations.length), yaxis: { type: "log", dtick: "D2", title: { text: "value" } },
    }),
  };
}

export function parameterCounts(run) {
  return {
    data: [{
      type: "bar", orientation: "h", y: ["genome", "policy"],
      x: [run.genome_size, run.policy_params], marker: { color: [COLORS[0], COLORS[8]] },
      text: [run.genome_size.toLocaleString(), run.policy_params.toLocaleString()],
      textposition: "auto",
    }],
    layout: baseLayout(`Parameters (${run.encoding})`, {
      height: 180, hovermode: "closest",
      // Ticks at 1, 2 and 5 of each decade, not at every digit (they ran into each other).
      xaxis: { type: "log", dtick: "D2", title: { text: "count" } },
    }),
  };
}

// One layer's weight statistics over generations: mean ± std, 5–95% quantiles, min and max.
export const MARKERS_BELOW = 20;
export function weightsOverTime(stats, name, kind = "policy") {
  const rows = stats.filter((s) => s.kind === kind && s.name === name)
    .sort((a, b) => a.generation - b.generation);
  const xs = rows.map((r) => r.generation);
  const v = (f) => rows.map((r) => f(r.stats));
  // Markers while there are few generations: one point drawn as a line is invisible.
  const mode = xs.length < MARKERS_BELOW ? "lines+markers" : "lines";
  const trace = (label, ys, color, extra = {}) => ({
    type: "scatter", mode, name: label, x: xs, y: ys, line: { color, width: 1.5 }, ...extra,
  });
  const quantile = (s, key) => (s.quantiles || {})[key] ?? null;
  return {
    data: [
      trace("max", v((s) => s.max), COLORS[8], { line: { color: COLORS[8], dash: "dot", width: 1 } }),
      trace("q95", v((s) => quantile(s, "q95")), COLORS[4]),
      trace("mean", v((s) => s.mean), COLORS[0], { line: { color: COLORS[0], width: 2.5 } }),
      trace("std", v((s) => s.std), COLORS[1]),
      trace("q05", v((s) => quantile(s, "q05")), COLORS[4]),
      trace("min", v((s) => s.min), COLORS[8], { line: { color: COLORS[8], dash: "dot", width: 1 } }),
    ],
    layout: baseLayout(`Weights of ${name} over generations`, {
      xaxis: generationAxis(xs.length), yaxis: { title: { text: "value" } },
    }),
  };
}

// Bin centres of a stored histogram (fixed bins from hist_low to hist_high).
export function binCentres(stat) {
  const n = stat.hist_counts.length;
  const width = (stat.hist_high - stat.hist_low) / n;
  return Array.from({ length: n }, (_, i) => stat.hist_low + (i + 0.5) * width);
}

// A layer's histogram at one generation, with the direct-init distribution overlaid: the
// paper's "DNE init vs HNE generated" diagnostic. Both are densities (fractions of weights).
export function weightHistogram(stat, reference = null, generation = null) {
  const density = (s) => {
    const total = s.count || s.hist_counts.reduce((a, b) => a + b, 0) || 1;
    return s.hist_counts.map((c) => c / total);
  };
  const data = [{
    type: "bar", name: `generation ${generation ?? ""}`.trim(), x: binCentres(stat),
    y: density(stat), marker: { color: rgba(COLORS[0], 0.7) },
  }];
  if (reference) {
    data.push({
      type: "scatter", mode: "lines", name: "direct init (DNE)", x: binCentres(reference),
      y: density(reference), line: { color: COLORS[1], width: 2, shape: "hvh" },
    });
  }
  const outside = stat.underflow + stat.overflow;
  return {
    data,
    layout: baseLayout(`Histogram of ${stat.name}` + (outside ? ` (${outside} outside the bins)` : ""), {
      bargap: 0.02, hovermode: "closest",
      xaxis: { title: { text: "weight value" } }, yaxis: { title: { text: "fraction of weights" } },
    }),
  };
}

// The compare endpoint's curves: per group, mean and its 95% CI band against frames.
// `runs`, optional: each compared run's own curve ({run, group, frames, scores}), drawn thin
// in its group's colour under the bands (as W&B and TensorBoard overlay runs), as steps: at
// those frames the known elite is the last finished generation's.
export function compareBands(result, runs = null) {
  const frames = result.curves.frames;
  const data = [];
  const colorOf = Object.fromEntries(Object.keys(result.curves.groups)
    .map((name, i) => [name, COLORS[i % COLORS.length]]));
  for (const curve of runs || []) {
    const color = colorOf[curve.group] || COLORS[COLORS.length - 1];
    data.push({ type: "scatter", mode: "lines", x: curve.frames, y: curve.scores, name: `#${curve.run}`,
      legendgroup: curve.group, showlegend: false, opacity: 0.5, line: { color, width: 1, shape: "hv" },
      hovertemplate: `#${curve.run} (${curve.group}): %{y:.4g}<extra></extra>` });
  }
  Object.entries(result.curves.groups).forEach(([name, group]) => {
    const color = colorOf[name];
    data.push(
      { type: "scatter", mode: "lines", x: frames, y: group.ci_high, line: { width: 0 },
        showlegend: false, hoverinfo: "skip", name: `${name} CI high`, legendgroup: name },
      { type: "scatter", mode: "lines", x: frames, y: group.ci_low, line: { width: 0 },
        fill: "tonexty", fillcolor: rgba(color, 0.2), showlegend: false, hoverinfo: "skip",
        name: `${name} CI low`, legendgroup: name },
      { type: "scatter", mode: "lines", x: frames, y: group.mean, line: { color, width: 2.5 },
        name: `${name} (n=${group.runs})`, legendgroup: name },
    );
  });
  const level = Math.round((result.curves.ci_level || 0.95) * 100);
  const method = result.curves.ci_method === "t" ? "t-interval" : result.curves.ci_method;
  return {
    data,
    layout: baseLayout(`Elite score, mean and ${level}% CI (${method})${runs ? ", and each run" : ""}`, {
      height: 420, xaxis: { title: { text: "frames" } },
      yaxis: { title: { text: "elite validation mean" } },
    }),
  };
}

// A performance profile (Agarwal et al. 2021): per group, the fraction of runs scoring above each
// threshold tau, as steps; `aggregate` is one of the compare endpoint's aggregates.
export function profileChart(aggregate, title, xTitle) {
  const taus = aggregate.profile.taus;
  const data = Object.entries(aggregate.profile.groups).map(([name, fractions], i) => ({
    type: "scatter", mode: "lines", line: { shape: "hv", color: COLORS[i % COLORS.length], width: 2 },
    x: taus, y: fractions, name }));
  return {
    data,
    layout: baseLayout(title, { height: 300, hovermode: "closest",
      xaxis: { title: { text: xTitle } }, yaxis: { title: { text: "fraction of runs > τ" }, range: [0, 1.05] } }),
  };
}

// An inline SVG path for a sparkline: the points scaled into width × height.
export function sparklinePath(values, width = 100, height = 24) {
  const ys = values.filter((v) => Number.isFinite(v));
  if (ys.length < 2) return "";
  const lo = Math.min(...ys);
  const hi = Math.max(...ys);
  const span = hi - lo || 1;
  return ys.map((v, i) => {
    const px = (i / (ys.length - 1)) * width;
    const py = height - ((v - lo) / span) * height;
    return `${i ? "L" : "M"}${px.toFixed(1)},${py.toFixed(1)}`;
  }).join("");
}
