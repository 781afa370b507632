// The run page's charts of its generations: the learning curve and the population's spread
// (with their x-axis and log-y controls), then frames and time per generation, parameter
// counts, HNE layer scales and the algorithm's own update statistics (ES). ``extend`` grows every chart with new generations
// (Plotly.extendTraces) instead of drawing it again.
import {
  algorithmStats, extension, fitnessFan, framesSplit, layerScales, learningCurve, parameterCounts,
  timingBreakdown,
} from "../../charts.js";
import { h, plot } from "../../dom.js";

// state: { run, generations, start }; downsampled: the page of generations the API thinned.
export function chartsSection(state, page) {
  const { run, generations, start } = state;
  let xMode = "frames";
  let logY = false;
  let smoothing = 0;  // an EMA's weight: 0 draws the stored values as they are
  const curve = h("div", { class: "chart", id: "curve" });
  const fan = h("div", { class: "chart", id: "fan" });
  const timing = h("div", { class: "chart", id: "timing" });
  const frames = h("div", { class: "chart", id: "frames-split" });
  const sizes = h("div", { class: "chart small", id: "sizes" });
  const scales = h("div", { class: "chart", id: "scales" });
  // Shown once a generation carries update statistics (an ES run's do; a GA's have none).
  const updates = h("div", { class: "chart", id: "algorithm-stats", hidden: true });
  const hasStats = (gs) => gs.some((g) => g.algorithm_stats && Object.keys(g.algorithm_stats).length);
  const hyper = run.encoding === "hyper";
  const xSelect = h("select", { id: "x-axis", onchange: () => { xMode = xSelect.value; redrawCurves(); } },
    [["frames", "frames"], ["generations", "generations"], ["wall", "wall time"]].map(([v, t]) => h("option", { value: v }, t)));
  const logBox = h("input", { type: "checkbox", id: "log-y", onchange: () => { logY = logBox.checked; redrawCurves(); } });
  const smoothValue = h("output", { id: "smoothing-value" }, "0");
  const smoothRange = h("input", { type: "range", id: "smoothing", min: "0", max: "0.99", step: "0.01", value: "0",
    oninput: () => { smoothing = Number(smoothRange.value); smoothValue.textContent = smoothRange.value; redrawCurves(); } });
  const downsampled = page.downsampled ? h("small", { class: "muted" }, ` (${page.items.length} of ${page.total} generations shown)`) : "";
  const element = h("div", {},
    h("section", {},
      h("div", { class: "chart-controls" }, h("label", {}, "x axis ", xSelect), " ",
        h("label", {}, logBox, " log y"), " ",
        h("label", { title: "An exponential moving average of each curve, as TensorBoard's slider" }, "smoothing ", smoothRange, " ", smoothValue),
        downsampled),
      h("div", { class: "grid-2" }, curve, fan)),
    h("section", {}, h("div", { class: "grid-2" }, frames, timing),
      h("div", { class: "grid-2" }, sizes, hyper ? scales : h("p", { class: "muted" },
        "Layer scales apply to HNE runs (encoding 'hyper').")),
      h("div", { class: "grid-2" }, updates)));

  const fanX = () => (xMode === "frames" ? "generations" : xMode);
  const drawFan = () => plot(fan, fitnessFan(generations, { x: fanX(), start, logY, smoothing }));
  function redrawCurves() {
    plot(curve, learningCurve(generations, { x: xMode, logY, start, smoothing }));
    drawFan();
  }
  // Each first draw stamps the page's clock on its chart (read by bench/bench_dashboard.py).
  const stamp = (el) => () => { el.dataset.drawnMs ??= String(Math.round(performance.now())); };
  function drawSide() {
    if (!generations.length) return;
    plot(timing, timingBreakdown(generations)).then(stamp(timing));
    plot(frames, framesSplit(generations));
    if (hyper) plot(scales, layerScales(generations));
    drawUpdates();
  }
  function drawUpdates() {
    if (!hasStats(generations)) return;
    updates.hidden = false;
    plot(updates, algorithmStats(generations));
  }

  // The reward curve first; the other charts follow in the next task, so a long run's page
  // shows its curve without waiting for 1,000-bar timing charts.
  async function draw() {
    if (generations.length) plot(curve, learningCurve(generations, { x: xMode, logY, start, smoothing })).then(stamp(curve));
    else curve.append(h("p", { class: "muted", id: "no-generations" }, "No generation yet: the curve appears with the first one."));
    curve.dataset.points = String(generations.length);
    await new Promise((resolve) => setTimeout(resolve, 0));
    if (generations.length) drawFan();
    plot(sizes, parameterCounts(run));
    drawSide();
  }

  const grow = (el, figure) => {
    const fresh = extension(figure);
    window.Plotly.extendTraces(el, fresh.update, fresh.traces);
  };
  // New generations, already appended to state.generations.
  function extend(fresh) {
    if (generations.length === fresh.length) {  // the first ones: draw from scratch
      document.getElementById("no-generations")?.remove();
      redrawCurves();
      drawSide();
    } else {
      if (smoothing) redrawCurves();  // a smoothed point depends on every earlier one
      else {
        grow(curve, learningCurve(fresh, { x: xMode, logY, start }));
        grow(fan, fitnessFan(fresh, { x: fanX(), start, logY }));
      }
      grow(timing, timingBreakdown(fresh));
      grow(frames, framesSplit(fresh));
      if (hasStats(fresh)) drawUpdates();  // redrawn: a statistic may appear only later
      if (hyper) {
        const scalesNew = extension(layerScales(fresh));
        if (scalesNew.traces.length === scales.data?.length) window.Plotly.extendTraces(scales, scalesNew.update, scalesNew.traces);
      }
    }
    curve.dataset.points = String(generations.length);
    if (generations.length <= 10) {  // whole ticks: as many as the generations, up to 10
      const nticks = Math.min(10, Math.max(2, generations.length));
      const byGeneration = [fan, timing, frames, ...(hyper ? [scales] : []), ...(xMode === "generations" ? [curve] : [])];
      for (const el of byGeneration) if (el.layout) window.Plotly.relayout(el, { "xaxis.nticks": nticks });
    }
  }
  return { element, draw, extend };
}
