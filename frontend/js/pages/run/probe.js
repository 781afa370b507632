// What generation 0's policies do with their inputs, probed when the run starts: the figures
// that showed relu hypernetworks' Nature-DQNs press one button whatever the screen.
import { contract } from "../../api.js";
import { fmtNumber, h } from "../../dom.js";

export function probeSection(state) {
  const element = h("section", { id: "initial-policies" });
  function draw() {
    const { run } = state;
    const probe = run.initial_policies;
    if (!probe) {
      element.replaceChildren(h("h2", {}, "Initial policies"), h("p", { class: "muted" },
        contract.finished.includes(run.status) ? "Not probed: the run started before probing existed."
          : "Probed when the run starts."));
      return;
    }
    const actions = probe.single_action === null ? "Continuous actions: no single-action count."
      : `${probe.single_action} of ${probe.policies} pick the same action on every observation `
        + `(median ${fmtNumber(probe.distinct_actions)} distinct actions).`;
    element.replaceChildren(h("h2", {}, "Initial policies"),
      h("p", { class: "muted" }, `The first ${probe.policies} policies of generation 0, each shown the same `
        + `${probe.observations} observations of random play. ${actions} Independently drawn weights `
        + "have chunks that correlate about 0; the direct init's pre-activations are about 0.3–1."),
      h("table", { class: "probe" }, h("thead", {}, h("tr", {},
        ["layer", `chunk correlation (chunks of ${probe.chunk_size})`, "mean |pre-activation|"].map((t) => h("th", {}, t)))),
      h("tbody", {}, probe.layers.map((l) => h("tr", { dataset: { layer: l.name } }, h("td", {}, l.name),
        h("td", { class: "num" }, fmtNumber(l.chunk_correlation, 3)),
        h("td", { class: "num" }, fmtNumber(l.mean_abs_preactivation, 3)))))),
      stepsTable(probe.mutation_steps));
  }
  return { element, draw };
}

// How far one mutation of each kind moves these policies, per layer: a sigma means the same
// under both encodings only when the H and z columns are close to the DNE one.
function stepsTable(steps) {
  if (!steps) return "";
  const kinds = ["dne", ...Object.keys(steps.ratio)];
  const label = { dne: "DNE-equivalent", H: "H-mutation", z: "z-mutation" };
  const pct = (v) => (v === null || v === undefined ? "–" : `${fmtNumber(100 * v, 1)}%`);
  const sigmas = Object.entries(steps.sigmas).map(([t, s]) => `${t}: ${fmtNumber(s, 4)}`).join(", ");
  return h("div", { id: "mutation-steps" },
    h("h3", {}, "One mutation's step, ‖ΔW‖ / ‖W‖"),
    h("p", { class: "muted" }, `${steps.children} parents of generation 0, each mutated once per kind `
      + `(sigma used: ${sigmas}; the DNE-equivalent adds sigma ${fmtNumber(steps.sigma, 4)} × N(0, I) to the weights). `
      + "Outside 0.5–2× of the DNE step, the encodings are not mutated alike."),
    h("table", { class: "probe" }, h("thead", {}, h("tr", {},
      ["layer", ...kinds.map((k) => label[k] || k)].map((t) => h("th", {}, t)))),
    h("tbody", {}, steps.layers.map((l) => h("tr", { dataset: { layer: l.name } }, h("td", {}, l.name),
      kinds.map((k) => h("td", { class: "num" }, pct(l[k]))))),
    h("tr", { class: "median" }, h("td", {}, "median"), kinds.map((k) => h("td", { class: "num" },
      pct(steps.median[k]) + (k === "dne" ? "" : ` (${fmtNumber(steps.ratio[k], 2)}×)`)))))));
}
