// An elite's lineage and a generation's family tree, pure data → figure (no DOM, no fetching),
// from GET /runs/{id}/lineage and /runs/{id}/generations/{g}/family.
import { baseLayout, COLORS } from "./charts.js";

const GREY = "#9aa5b1";
const LINE = "#d62728";

// What made an ancestor, as its marker says it: a mutation by its target (H, z or the direct
// encoding's theta), the fresh draw of generation 0, or the elite carried unchanged.
export function madeBy(step) {
  if (step.made_by === "mutation") return `mutation of ${step.mutation.target}`;
  return step.made_by === "init" ? "drawn fresh" : "elite carried";
}

export function lineagePath(lineage) {
  const steps = lineage.steps;
  const kinds = [...new Set(steps.map(madeBy))];
  const hover = (s) => `generation ${s.generation}, individual ${s.index} (rank ${s.rank + 1})<br>${madeBy(s)}`
    + (s.mutation ? `: seed ${s.mutation.seed_text}, σ ${s.mutation.sigma}` : "");
  const data = [
    { type: "scatter", mode: "lines", name: "the line", x: steps.map((s) => s.generation), y: steps.map((s) => s.fitness),
      line: { color: GREY, width: 1 }, hoverinfo: "skip", showlegend: false },
    ...kinds.map((kind, i) => {
      const mine = steps.filter((s) => madeBy(s) === kind);
      const carried = kind === "elite carried";
      return { type: "scatter", mode: "markers", name: kind, x: mine.map((s) => s.generation), y: mine.map((s) => s.fitness),
        text: mine.map(hover), hoverinfo: "text+y",
        marker: { size: carried ? 7 : 10, color: carried ? GREY : COLORS[i % COLORS.length], symbol: carried ? "circle-open" : "circle" } };
    }),
  ];
  const scored = steps.filter((s) => s.validation_mean !== null);
  if (scored.length) {
    data.push({ type: "scatter", mode: "markers", name: "validation score", x: scored.map((s) => s.generation),
      y: scored.map((s) => s.validation_mean), marker: { symbol: "diamond-open", size: 9, color: "#2ca02c" } });
  }
  return { data, layout: baseLayout(`The elite of generation ${lineage.generation}: its ancestor in every generation`, {
    xaxis: { title: { text: "generation" } }, yaxis: { title: { text: "training fitness" } }, hovermode: "closest" }) };
}

// Parents (the previous generation's top T) at x = g − 1, children at x = g, an edge per child;
// the elite's line drawn over them.
export function familyTree(family) {
  const byParent = Object.fromEntries(family.parents.map((p) => [p.index, p]));
  const edges = { x: [], y: [] };
  for (const c of family.children) {
    edges.x.push(family.generation - 1, family.generation, null);
    edges.y.push(byParent[c.parent].fitness, c.fitness, null);
  }
  const g = family.generation;
  const child = family.line.child === 0 ? family.carried : family.children.find((c) => c.index === family.line.child);
  const parent = byParent[family.line.parent];
  const data = [
    { type: "scatter", mode: "lines", name: "parent → child", x: edges.x, y: edges.y, line: { color: GREY, width: 0.6 }, opacity: 0.5, hoverinfo: "skip" },
    { type: "scatter", mode: "markers", name: `top ${family.parents.length} of generation ${g - 1}`, x: family.parents.map(() => g - 1),
      y: family.parents.map((p) => p.fitness), text: family.parents.map((p) => `#${p.index} (rank ${p.rank + 1}): ${p.children} children`),
      hoverinfo: "text+y", marker: { color: COLORS[0], size: family.parents.map((p) => 6 + Math.sqrt(p.children) * 2) } },
    { type: "scatter", mode: "markers", name: `children of generation ${g}`, x: family.children.map(() => g),
      y: family.children.map((c) => c.fitness), text: family.children.map((c) => `#${c.index}, child of #${c.parent}`),
      hoverinfo: "text+y", marker: { color: COLORS[2], size: 5 } },
  ];
  if (child && (parent || family.line.child === 0)) {
    data.push({ type: "scatter", mode: "lines+markers", name: `the line of generation ${family.elite_generation}'s elite`,
      x: [g - 1, g], y: [parent ? parent.fitness : child.fitness, child.fitness], line: { color: LINE, width: 3 }, marker: { color: LINE, size: 10 } });
  }
  return { data, layout: baseLayout(`Generation ${g} as children of generation ${g - 1}`, {
    xaxis: { title: { text: "generation" }, tickvals: [g - 1, g], range: [g - 1.3, g + 0.3] },
    yaxis: { title: { text: "training fitness" } }, hovermode: "closest" }) };
}
