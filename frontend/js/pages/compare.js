// Compare: runs or groups, mean ± 95% CI bands against frames (the paper's Fig. 3 comparison),
// and the final-score table with the backend's significance test and effect size. The URL
// (#/compare?groups=a,b&runs=1,2&test=welch&by=method) is the shareable state; by=method regroups
// the chosen runs by algorithm x encoding (GA-DNE, GA-HNE, ES-DNE, ES-HNE, RS).
import { api } from "../api.js";
import { compareBands } from "../charts.js";
import { clear, errorBox, fmtNumber, h, plot } from "../dom.js";

const list = (value) => (value || "").split(",").map((s) => s.trim()).filter(Boolean);

function hashOf({ groups, runs, test, by }) {
  const params = new URLSearchParams();
  if (groups.length) params.set("groups", groups.join(","));
  if (runs.length) params.set("runs", runs.join(","));
  if (test && test !== "welch") params.set("test", test);
  if (by === "method") params.set("by", by);
  return `#/compare?${params.toString()}`;
}

export async function comparePage(view, params) {
  const groups = list(params.get("groups"));
  const runs = list(params.get("runs")).map(Number).filter(Number.isInteger);
  const test = params.get("test") === "mannwhitney" ? "mannwhitney" : "welch";
  const by = params.get("by") === "method" ? "method" : "group";

  const recent = await api.listRuns({ limit: 200, sort: "id", order: "desc" });
  const knownGroups = [...new Set(recent.items.map((r) => r.group).filter(Boolean))].sort();
  const groupBoxes = knownGroups.map((g) => h("label", { class: "chip" },
    h("input", { type: "checkbox", name: "group", value: g, checked: groups.includes(g) }), ` ${g}`));
  const runsInput = h("input", { id: "compare-runs", type: "text", value: runs.join(","), placeholder: "run ids, e.g. 3,4,7" });
  const testSelect = h("select", { id: "compare-test" },
    [["welch", "Welch t-test (Cohen's d)"], ["mannwhitney", "Mann–Whitney U (rank-biserial)"]]
      .map(([v, t]) => h("option", { value: v, selected: v === test }, t)));
  const bySelect = h("select", { id: "compare-by" },
    [["group", "run group"], ["method", "method (algorithm × encoding)"]]
      .map(([v, t]) => h("option", { value: v, selected: v === by }, t)));
  const pick = h("form", { class: "filters", onsubmit: (e) => {
    e.preventDefault();
    location.hash = hashOf({
      groups: [...pick.querySelectorAll("input[name=group]:checked")].map((i) => i.value),
      runs: list(runsInput.value).map(Number).filter(Number.isInteger), test: testSelect.value,
      by: bySelect.value,
    });
  } },
  h("div", {}, h("strong", {}, "Groups: "), groupBoxes.length ? groupBoxes : h("span", { class: "muted" }, "no groups yet")),
  h("label", {}, "Runs ", runsInput), " ", h("label", {}, "Test ", testSelect), " ",
  h("label", {}, "Group by ", bySelect), " ",
  h("button", { type: "submit", id: "compare-button" }, "Compare"));

  const chart = h("div", { class: "chart tall", id: "compare-chart" });
  const tables = h("div", { id: "compare-tables" });
  const share = h("p", { class: "muted" });
  view.append(h("div", { class: "page-head" }, h("h1", {}, "Compare")), pick, share, chart, tables);
  if (!groups.length && !runs.length) {
    chart.append(h("p", { class: "muted" }, "Pick groups (e.g. one per method: DNE, HNE, RS) or run ids."));
    return null;
  }
  share.append("Shareable link: ", h("a", { href: location.href, id: "share-link" }, location.href));
  let result;
  try {
    result = await api.compare({ groups, runs, test, by });
  } catch (error) {
    chart.replaceChildren(errorBox(error));
    return null;
  }
  if (result.curves) {
    plot(chart, compareBands(result));
    chart.dataset.groups = String(Object.keys(result.curves.groups).length);
  } else {
    chart.replaceChildren(h("p", { class: "muted", id: "no-curves" },
      `No common curve: ${result.curves_note}. The final scores below are still compared.`));
  }

  const members = h("p", { class: "muted" }, Object.entries(result.groups).map(([name, ids]) =>
    h("span", { class: "member" }, `${name}: `, ids.map((id, i) => [i ? ", " : "", h("a", { href: `#/runs/${id}` }, `#${id}`)]), "  ")));
  clear(tables).append(members);
  if (result.repeats_note) {  // runs of one config and seed are one sample, not two
    tables.append(h("p", { class: "warning", id: "repeats" }, `Repeats left out: ${result.repeats_note}.`));
  }
  const finals = result.final_scores;
  const level = Math.round(finals.ci_level * 100);
  tables.append(
    h("h2", {}, "Final scores"),
    h("p", { class: "muted" }, "Each run's test score when it has one, else its last elite validation mean."),
    h("table", { class: "final-scores" },
      h("thead", {}, h("tr", {}, ["group", "n", "mean", "std", `${level}% CI`].map((t) => h("th", {}, t)))),
      h("tbody", {}, Object.entries(finals.groups).map(([name, g]) => h("tr", {},
        h("td", {}, name), h("td", { class: "num" }, g.n), h("td", { class: "num" }, fmtNumber(g.mean, 2)),
        h("td", { class: "num" }, fmtNumber(g.std, 2)),
        h("td", { class: "num" }, g.ci_low === null ? "–" : `[${fmtNumber(g.ci_low, 2)}, ${fmtNumber(g.ci_high, 2)}]`))))),
    finals.note ? h("p", { class: "muted", id: "no-test" }, `Some groups are ${finals.note}.`) : "",
    finals.pairs.length ? "" : h("p", { class: "muted", id: "no-pairs" },
      "The significance test needs at least two groups with two runs or more each."),
    h("h2", {}, `Pairwise tests (${finals.test === "welch" ? "Welch t-test" : "Mann–Whitney U"})`),
    h("table", { class: "pairs" },
      h("thead", {}, h("tr", {}, ["a", "b", "mean a", "mean b", "statistic", "p-value", "effect size", "note"].map((t) => h("th", {}, t)))),
      h("tbody", {}, finals.pairs.map((p) => h("tr", {},
        h("td", {}, p.a), h("td", {}, p.b), h("td", { class: "num" }, fmtNumber(p.mean_a, 2)),
        h("td", { class: "num" }, fmtNumber(p.mean_b, 2)), h("td", { class: "num" }, fmtNumber(p.statistic, 3)),
        h("td", { class: "num" }, p.p_value === null ? "–" : p.p_value < 1e-4 ? p.p_value.toExponential(2) : p.p_value.toFixed(4)),
        h("td", { class: "num" }, p.effect_size === null ? "–" : `${p.effect_size.toFixed(2)} (${p.effect_size_name.replace("_", " ")})`),
        h("td", {}, p.note || ""))))),
    h("p", { class: "muted" }, "p-values are not corrected for multiple comparisons."));
  return null;
}
