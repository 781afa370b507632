// Compare: runs or groups, mean ± 95% t-interval bands against frames (the paper's Fig. 3
// comparison), every run scored at its environment's frame budget by a test of its elite there, and the statistics the backend computes:
// per-group t-intervals, Holm-adjusted pairwise tests, equivalence (TOST) for a margin, the
// detectable effect and a seed planner, and rliable's aggregates (compare_stats.js draws them).
// The URL (#/compare?groups=a,b&runs=1,2&test=welch&by=method&margin=10&unit=percent&ref=a
// &plan=50&at=300000&tests=30) is the shareable state; by=method regroups the chosen runs by algorithm x
// encoding (GA-DNE, GA-HNE, ES-DNE, ES-HNE, RS).
import { api } from "../api.js";
import { compareBands } from "../charts.js";
import { clear, errorBox, figureButtons, h, plot } from "../dom.js";
import { configDiff } from "../config_diff.js";
import { aggregateSections, pendingTests, scoreSections } from "./compare_stats.js";

const list = (value) => (value || "").split(",").map((s) => s.trim()).filter(Boolean);
const positive = (value) => (Number(value) > 0 ? Number(value) : null);

// The URL parameters of each request field that is not a list, with its default.
const SCALARS = { test: ["test", "welch"], by: ["by", "group"], margin: ["margin", null],
  margin_unit: ["unit", "points"], reference: ["ref", null], plan_effect: ["plan", null],
  at_frames: ["at", null], test_episodes: ["tests", null], each: ["each", null] };
const PAGE_ONLY = ["each"]; // URL state the page reads and the API does not
const RUN_CURVE_POINTS = 500; // per overlaid run (its lowest, highest and last per bucket)
const PENDING_MS = 2000; // how often the page reads a comparison whose tests are being played

function hashOf(state) {
  const params = new URLSearchParams();
  if (state.groups.length) params.set("groups", state.groups.join(","));
  if (state.runs.length) params.set("runs", state.runs.join(","));
  for (const [field, [key, fallback]] of Object.entries(SCALARS)) {
    if (state[field] !== null && state[field] !== "" && state[field] !== fallback) params.set(key, state[field]);
  }
  return `#/compare?${params.toString()}`;
}

function stateOf(params) {
  return {
    groups: list(params.get("groups")),
    runs: list(params.get("runs")).map(Number).filter(Number.isInteger),
    test: params.get("test") === "mannwhitney" ? "mannwhitney" : "welch",
    by: params.get("by") === "method" ? "method" : "group",
    margin: positive(params.get("margin")),
    margin_unit: params.get("unit") === "percent" ? "percent" : "points",
    reference: params.get("ref") || null,
    plan_effect: positive(params.get("plan")),
    at_frames: positive(params.get("at")) && Math.round(positive(params.get("at"))),
    test_episodes: positive(params.get("tests")) && Math.round(positive(params.get("tests"))),
    each: params.get("each") === "1" ? "1" : null,
  };
}

const select = (id, value, options) => h("select", { id },
  options.map(([v, t]) => h("option", { value: v, selected: v === value }, t)));

export async function comparePage(view, params) {
  const state = stateOf(params);
  const recent = await api.listRuns({ limit: 200, sort: "id", order: "desc" });
  const knownGroups = [...new Set(recent.items.map((r) => r.group).filter(Boolean))].sort();
  const groupBoxes = knownGroups.map((g) => h("label", { class: "chip" },
    h("input", { type: "checkbox", name: "group", value: g, checked: state.groups.includes(g) }), ` ${g}`));
  const inputs = {
    runs: h("input", { id: "compare-runs", type: "text", value: state.runs.join(","), placeholder: "run ids, e.g. 3,4,7" }),
    test: select("compare-test", state.test, [["welch", "Welch t-test (Cohen's d)"], ["mannwhitney", "Mann–Whitney U (rank-biserial)"]]),
    by: select("compare-by", state.by, [["group", "run group"], ["method", "method (algorithm × encoding)"]]),
    margin: h("input", { id: "compare-margin", type: "number", min: "0", step: "any", value: state.margin ?? "", placeholder: "none" }),
    margin_unit: select("compare-margin-unit", state.margin_unit, [["points", "score points"], ["percent", "% of reference"]]),
    reference: h("input", { id: "compare-reference", type: "text", value: state.reference ?? "", placeholder: "group (for %)" }),
    plan_effect: h("input", { id: "compare-plan", type: "number", min: "0", step: "any", value: state.plan_effect ?? "", placeholder: "score points" }),
    at_frames: h("input", { id: "compare-at", type: "number", min: "1", step: "1", value: state.at_frames ?? "", placeholder: "fewest used" }),
    test_episodes: h("input", { id: "compare-tests", type: "number", min: "1", step: "1", value: state.test_episodes ?? "", placeholder: "the runs' own" }),
    each: h("input", { id: "compare-each", type: "checkbox", checked: state.each === "1" }),
  };
  const pick = h("form", { class: "filters", onsubmit: (e) => {
    e.preventDefault();
    location.hash = hashOf({
      groups: [...pick.querySelectorAll("input[name=group]:checked")].map((i) => i.value),
      runs: list(inputs.runs.value).map(Number).filter(Number.isInteger),
      test: inputs.test.value, by: inputs.by.value, margin: positive(inputs.margin.value),
      margin_unit: inputs.margin_unit.value, reference: inputs.reference.value.trim() || null,
      plan_effect: positive(inputs.plan_effect.value), at_frames: positive(inputs.at_frames.value),
      test_episodes: positive(inputs.test_episodes.value),
      each: inputs.each.checked ? "1" : null,
    });
  } },
  h("div", {}, h("strong", {}, "Groups: "), groupBoxes.length ? groupBoxes : h("span", { class: "muted" }, "no groups yet")),
  h("label", {}, "Runs ", inputs.runs), " ", h("label", {}, "Test ", inputs.test), " ",
  h("label", {}, "Group by ", inputs.by), " ",
  h("label", { title: "Draw every run's own curve under its group's band" }, inputs.each, " each run"), " ",
  h("div", {}, h("label", { title: "Claim parity only if a TOST rejects a difference this large" }, "Equivalence margin ", inputs.margin), " ",
    inputs.margin_unit, " ", inputs.reference, " ",
    h("label", { title: "Seeds per group a t-test needs to detect this difference at 80% power" }, "Plan for an effect of ", inputs.plan_effect), " ",
    h("label", { title: "Score every run at its last generation within 5% above this many frames" }, "Score at frames ", inputs.at_frames), " ",
    h("label", { title: "Episodes each run's elite is tested on at that generation, on fresh seeds" }, "Test episodes ", inputs.test_episodes)),
  h("button", { type: "submit", id: "compare-button" }, "Compare"));

  const chart = h("div", { class: "chart tall", id: "compare-chart" });
  const tables = h("div", { id: "compare-tables" });
  const share = h("p", { class: "muted" });
  view.append(h("div", { class: "page-head" }, h("h1", {}, "Compare")), pick, share, chart, tables);
  if (!state.groups.length && !state.runs.length) {
    chart.append(h("p", { class: "muted" }, "Pick groups (e.g. one per method: DNE, HNE, RS) or run ids."));
    return null;
  }
  share.append("Shareable link: ", h("a", { href: location.href, id: "share-link" }, location.href));
  const body = Object.fromEntries(Object.entries(state).filter(([k, v]) => v !== null && !PAGE_ONLY.includes(k)));
  let result;
  try {
    result = await api.compare(body);
  } catch (error) {
    chart.replaceChildren(errorBox(error));
    return null;
  }
  const members = Object.entries(result.groups).flatMap(([group, ids]) => ids.map((id) => ({ id, group })));
  const runs = state.each && (result.curves || result.by_environment) ? await runCurves(members) : null;
  if (result.curves) {
    await plot(chart, compareBands(result, runs));
    chart.dataset.groups = String(Object.keys(result.curves.groups).length);
    chart.dataset.runs = String(runs ? runs.length : 0);
  } else {
    chart.replaceChildren(h("p", { class: "muted", id: "no-curves" },
      `No common curve: ${result.curves_note}. The final scores below are still compared.`));
  }
  const memberList = h("p", { class: "muted" }, Object.entries(result.groups).map(([name, ids]) =>
    h("span", { class: "member" }, `${name}: `, ids.map((id, i) => [i ? ", " : "", h("a", { href: `#/runs/${id}` }, `#${id}`)]), "  ")));
  clear(tables).append(memberList, exportBar(chart, result));
  if (result.repeats_note) {  // runs of one config and seed are one sample, not two
    tables.append(h("p", { class: "warning", id: "repeats" }, `Repeats left out: ${result.repeats_note}.`));
  }
  // data-ready: whether every test has landed and the verdict is drawn (what a reader waits for).
  const scores = h("div", { id: "compare-scores", dataset: { ready: String(!pendingTests(result)) } },
    ...scoreSections(result, runs), ...aggregateSections(result.aggregates));
  tables.append(scores); // in the page before its charts draw (a detached chart is drawn 700 px wide)
  tables.append(await configSection(members));
  // The tests the scores wait on land without an event: read the comparison again until none is pending.
  let timer = null;
  const poll = () => {
    if (!pendingTests(result)) return;
    timer = setTimeout(async () => {
      try {
        result = await api.compare(body);
        scores.replaceChildren(...scoreSections(result, runs), ...aggregateSections(result.aggregates));
        scores.dataset.ready = String(!pendingTests(result));
      } catch (error) {
        scores.replaceChildren(errorBox(error));
        return;
      }
      poll();
    }, PENDING_MS);
  };
  poll();
  return () => clearTimeout(timer);
}

// Each compared run's own curve (its frames and elite validation means).
async function runCurves(members) {
  return Promise.all(members.map(async ({ id, group }) => {
    const page = await api.generations(id, { fields: ["frames_total", "elite_validation_mean"], maxPoints: RUN_CURVE_POINTS });
    return { run: id, group, frames: page.items.map((g) => g.frames_total), scores: page.items.map((g) => g.elite_validation_mean) };
  }));
}

// The config fields in which the compared runs differ (the seed among them, where seeds vary).
async function configSection(members) {
  const runs = await Promise.all(members.map(async ({ id, group }) => ({ ...(await api.getRun(id)), group })));
  const diff = configDiff(runs);
  const head = h("tr", {}, h("th", {}, "field"), runs.map((r) => h("th", {}, h("a", { href: `#/runs/${r.id}` }, `#${r.id}`), h("br"), h("small", { class: "muted" }, r.group))));
  const rows = diff.fields.map(([field, values]) => h("tr", {}, h("th", {}, field),
    values.map((v, i) => h("td", { class: i && v !== values[0] ? "differs" : "" }, v))));
  return h("section", { id: "config-diff" }, h("h2", {}, "Config differences"),
    h("p", { class: "muted" }, diff.fields.length
      ? `${diff.fields.length} field(s) differ between these ${runs.length} runs; ${diff.same} are the same in all.`
      : `The ${runs.length} runs' configs are the same in all ${diff.same} fields.`),
    diff.fields.length ? h("div", { class: "table-scroll" }, h("table", { class: "config-diff" }, h("thead", {}, head), h("tbody", {}, rows))) : "");
}

function download(name, type, text) {
  const link = h("a", { href: URL.createObjectURL(new Blob([text], { type })), download: name });
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(link.href), 10_000);
}

// The comparison for a paper: the figure (PNG, SVG: Plotly's own export; with several
// environments each section has its own) and the data (the API's answer as JSON; every run's
// score at its environment's budget as CSV, one row a seed).
function exportBar(chart, result) {
  const csv = () => {
    const rows = [["group", "run", "seed", "generation", "score", "test", "validation", "bias", "frames", "final_frames", "unequal", "environment"]];
    const tables = result.final_scores ? [[result.environments[0], result.final_scores]]
      : Object.entries(result.by_environment).map(([env, entry]) => [env, entry.final_scores]);
    for (const [env, finals] of tables) {
      for (const [group, entries] of Object.entries(finals.runs)) {
        for (const e of entries) rows.push([group, e.run, e.seed, e.generation, e.score ?? "", e.test, e.validation, e.bias ?? "", e.frames, e.final_frames, e.unequal, env]);
      }
    }
    const quote = (v) => (/[",\n]/.test(String(v)) ? `"${String(v).replace(/"/g, '""')}"` : String(v));
    download("comparison-scores.csv", "text/csv", rows.map((r) => r.map(quote).join(",")).join("\n") + "\n");
  };
  const json = () => download("comparison.json", "application/json", JSON.stringify(result, null, 2));
  const button = (label, id, onclick, disabled = false) => h("button", { type: "button", id, onclick, disabled }, label);
  return h("p", { class: "export", id: "compare-export" }, "Export: ",
    ...figureButtons(chart, "comparison", { disabled: !result.curves }), " ",
    button("scores (CSV)", "export-csv", csv), " ", button("all (JSON)", "export-json", json));
}
