// Weight statistics of the elite: one layer over the generations, and its histogram at a
// chosen generation with the direct encoding's initial distribution overlaid ("DNE init").
import { api } from "../../api.js";
import { weightHistogram, weightsOverTime } from "../../charts.js";
import { clear, errorBox, h, plot } from "../../dom.js";

export function weightsSection(state) {
  const layerSelect = h("select", { id: "layer" });
  const genSelect = h("select", { id: "histogram-generation" });
  const overTime = h("div", { class: "chart", id: "weights-over-time" });
  const histogram = h("div", { class: "chart", id: "weights-histogram" });
  const note = h("p", { class: "muted" });
  const element = h("section", { id: "weights" }, h("h2", {}, "Weight statistics of the elite"),
    h("div", { class: "chart-controls" }, h("label", {}, "layer ", layerSelect), " ",
      h("label", {}, "histogram at generation ", genSelect)), note,
    h("div", { class: "grid-2" }, overTime, histogram));
  let stats = [];

  function draw() {
    const [kind, name] = layerSelect.value.split(/:(.*)/s);
    plot(overTime, weightsOverTime(stats, name, kind));
    const generation = Number(genSelect.value);
    const stat = stats.find((s) => s.kind === kind && s.name === name && s.generation === generation);
    const reference = kind === "policy" ? stats.find((s) => s.kind === "direct_init" && s.name === name) : null;
    if (stat) plot(histogram, weightHistogram(stat.stats, reference ? reference.stats : null, generation));
  }
  async function load() {
    try {
      stats = await api.weightStats(state.runId);
    } catch (error) { note.replaceChildren(errorBox(error)); return; }
    if (!stats.length) { note.textContent = "No weight statistics yet."; return; }
    const layers = [...new Set(stats.filter((s) => s.kind !== "direct_init").map((s) => `${s.kind}:${s.name}`))]
      .sort((a, b) => Number(b.startsWith("policy:")) - Number(a.startsWith("policy:"))); // policy layers first
    const withStats = [...new Set(stats.map((s) => s.generation))].sort((a, b) => a - b);
    const keepLayer = layerSelect.value;
    const keepGen = genSelect.value;
    // The picker follows a live run while it shows the newest generation (or nothing yet);
    // a generation the user picked stays.
    const wasNewest = !keepGen || genSelect.selectedIndex === genSelect.options.length - 1;
    clear(layerSelect).append(...layers.map((l) => h("option", { value: l }, l.replace(/^policy:/, ""))));
    clear(genSelect).append(...withStats.map((g) => h("option", { value: g }, g)));
    layerSelect.value = layers.includes(keepLayer) ? keepLayer : layers[0];
    genSelect.value = !wasNewest && withStats.includes(Number(keepGen)) ? keepGen
      : String(withStats[withStats.length - 1]);
    note.textContent = "The histogram overlays the direct encoding's initial distribution of the same layer "
      + "(DNE init) on the weights this run's elite has at that generation.";
    draw();
  }
  layerSelect.addEventListener("change", draw);
  genSelect.addEventListener("change", draw);
  return { element, load };
}
