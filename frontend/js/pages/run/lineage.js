// The elite's lineage (Deep GA runs): its ancestor in every generation with the mutation that
// made it, checked by the API against the seed list, and a generation's family tree. Read
// when opened (a long run's walk reads every generation's fitness), again as elites arrive.
import { api } from "../../api.js";
import { familyTree, lineagePath, madeBy } from "../../lineage_charts.js";
import { clear, errorBox, fmtNumber, h, plot } from "../../dom.js";

export function lineageSection(state) {
  const note = h("p", { class: "muted", id: "lineage-note" });
  const path = h("div", { class: "chart", id: "lineage-path" });
  const table = h("div", { id: "lineage-mutations" });
  const genSelect = h("select", { id: "family-generation" });
  const tree = h("div", { class: "chart", id: "family-tree" });
  const details = h("details", { id: "lineage" }, h("summary", {}, "Lineage of the elite"), note, path, table,
    h("div", { class: "chart-controls" }, h("label", {}, "family tree of generation ", genSelect)), tree);
  const element = h("section", {}, details);
  let lineage = null;

  async function drawTree() {
    if (!genSelect.value) return;
    try {
      plot(tree, familyTree(await api.family(state.runId, Number(genSelect.value), lineage.generation)));
    } catch (error) { tree.replaceChildren(errorBox(error)); }
  }
  async function load() {
    if (!details.open) return;
    try {
      lineage = await api.lineage(state.runId);
    } catch (error) {
      note.replaceChildren(errorBox(error));
      return;
    }
    const made = lineage.steps.filter((s) => s.made_by === "mutation");
    note.textContent = `The elite of generation ${lineage.generation}: ${lineage.mutations} mutation(s) over `
      + `${lineage.steps.length} generations, each found at the generation and individual that drew its seed, in the `
      + `order of its seed list.${lineage.note ? ` ${lineage.note}.` : ""}`;
    plot(path, lineagePath(lineage));
    table.replaceChildren(h("table", { class: "lineage" },
      h("thead", {}, h("tr", {}, ["#", "generation", "individual", "made by", "seed", "σ", "parent rank", "fitness (rank)", "validation"].map((t) => h("th", {}, t)))),
      h("tbody", {}, made.map((s) => h("tr", { dataset: { position: s.position } },
        h("td", { class: "num" }, s.position), h("td", { class: "num" }, s.generation), h("td", { class: "num" }, s.index),
        h("td", {}, madeBy(s)), h("td", { class: "num seed" }, s.mutation.seed_text), h("td", { class: "num" }, s.mutation.sigma),
        h("td", { class: "num" }, s.parent_rank + 1), h("td", { class: "num" }, `${fmtNumber(s.fitness, 2)} (${s.rank + 1})`),
        h("td", { class: "num" }, fmtNumber(s.validation_mean, 2)))))));
    const keep = genSelect.value;
    const gens = lineage.steps.filter((s) => s.generation > 0).map((s) => s.generation);
    clear(genSelect).append(...gens.map((g) => h("option", { value: g }, g)));
    const lastMade = made.length ? String(made[made.length - 1].generation) : String(gens[gens.length - 1] ?? "");
    genSelect.value = gens.includes(Number(keep)) ? keep : lastMade;
    await drawTree();
  }
  details.addEventListener("toggle", load);
  genSelect.addEventListener("change", drawTree);
  return { element, load };
}
