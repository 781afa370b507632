// The compare page's statistics, drawn from the compare endpoint's `final_scores` and
// `aggregates` as the backend computed them (backend/comparison.py, scoring.py, aggregates.py,
// atari5.py): nothing is recomputed here, and every interval says the method that drew it.
import { compareBands, profileChart } from "../charts.js";
import { figureButtons, fmtFrames, fmtNumber, h, plot } from "../dom.js";

const fmtP = (p) => (p === null || p === undefined ? "–" : p < 1e-4 ? p.toExponential(2) : p.toFixed(4));
const interval = (low, high, digits = 2) => (low === null || low === undefined ? "–" : `[${fmtNumber(low, digits)}, ${fmtNumber(high, digits)}]`);
const table = (cls, headers, rows) => h("table", { class: cls },
  h("thead", {}, h("tr", {}, headers.map((t) => h("th", {}, t)))), h("tbody", {}, rows));
const num = (text) => h("td", { class: "num" }, text);

// What a pair's adjusted tests allow one to say (comparison.verdict's values, in words).
const VERDICTS = {
  "a>b": (p) => `${p.a} > ${p.b}`,
  "a<b": (p) => `${p.a} < ${p.b}`,
  equivalent: (p) => `equivalent within ±${fmtNumber(p.equivalence.margin, 2)}`,
  both: (p) => `differ, by less than ±${fmtNumber(p.equivalence.margin, 2)}`,
  inconclusive: (p) => (p.equivalence ? "inconclusive: neither a difference nor equivalence shown" : "no difference found (not parity: set a margin)"),
};

function budget(finals, key) {
  return [
    h("p", { class: "muted", id: `budget${key}` }, `Every run is scored at ${fmtFrames(finals.at_frames)} frames `
      + `(${finals.at_frames.toLocaleString()}: its last generation within ${Math.round(finals.tolerance * 100)}% above) by a test of `
      + `that generation's elite: ${finals.test_episodes} episodes on seeds that no training or validation episode up to it used.`),
    finals.frames_note ? h("p", { class: "warning", id: `frames-note${key}` }, `Frames: ${finals.frames_note}.`) : "",
  ];
}

// What a run's test is doing, where its score would be (the endpoint lists the pending runs).
const testCell = (finals, r) => (r.score !== null ? fmtNumber(r.score, 2) : finals.pending.includes(r.run) ? `test ${r.test}` : "left out");

function perSeed(finals) {
  const rows = Object.entries(finals.runs).flatMap(([name, runs]) => runs.map((r) => h("tr", { class: r.unequal ? "unequal" : "", dataset: { test: r.test } },
    h("td", {}, name), h("td", {}, h("a", { href: `#/runs/${r.run}` }, `#${r.run}`)), num(r.seed), num(r.generation),
    h("td", { class: "num test-score" }, testCell(finals, r)), num(fmtNumber(r.validation, 2)), h("td", { class: "num bias" }, fmtNumber(r.bias, 2)),
    num(r.frames.toLocaleString()), num(r.final_frames.toLocaleString()),
    h("td", {}, r.unequal ? `more than ${Math.round(finals.tolerance * 100)}% from the budget` : ""))));
  return table("per-seed", ["group", "run", "seed", "generation", `test (${finals.test_episodes} episodes)`, "validation",
    "validation − test", "scored at frames", "frames used", "flag"], rows);
}

// Validation − test per group: the winner's curse the validation mean carries, beside the
// verdict and never in it. Shown whenever the two differ for the runs shown.
function biasTable(finals, key) {
  const groups = Object.entries(finals.bias);
  if (!groups.length || groups.every(([, b]) => b.mean === 0 && (b.std ?? 0) === 0)) return [];
  const level = Math.round(finals.ci_level * 100);
  return [h("h3", {}, "Selection bias of the validation score"),
    h("p", { class: "muted" }, "Each elite was chosen as the best of its candidates on its validation episodes, so its validation mean "
      + "overstates what it scores on fresh episodes. Descriptive only: every verdict here uses the tests."),
    table("bias", ["group", "n", "mean of validation − test", `${level}% CI (t-interval)`],
      groups.map(([name, b]) => h("tr", { id: `bias${key}-${name}` }, h("td", {}, name), num(b.n), num(fmtNumber(b.mean, 2)),
        num(interval(b.ci_low, b.ci_high)))))];
}

function pendingSections(finals, title, key) {
  const n = finals.pending.length;
  return [
    h("h2", {}, title), ...budget(finals, key),
    h("p", { class: "warning pending-tests", id: `pending${key}` }, `${n} test${n === 1 ? "" : "s"} pending: `
      + "the verdict waits until every run's test has landed (this page reads them again as they do)."),
    h("h3", {}, "Per-seed scores"), perSeed(finals), ...biasTable(finals, key),
  ];
}

// How many of a comparison's tests at the budget are still being played (0: its verdict is drawn).
export const pendingTests = (result) => (result.final_scores ? [result.final_scores]
  : Object.values(result.by_environment).map((e) => e.final_scores)).reduce((n, t) => n + t.pending.length, 0);

// One environment's table (`key` tells the ids of several apart; `title` names it); while a
// test is pending, only the runs and where their tests stand.
export function finalScoreSections(finals, { title = "Final scores", key = "" } = {}) {
  if (!finals.ready) return pendingSections(finals, title, key);
  const level = Math.round(finals.ci_level * 100);
  const family = finals.adjusted_over ?? finals.pairs.filter((p) => p.p_adjusted !== null).length;
  const groups = table("final-scores", ["group", "n", "mean", "std", `${level}% CI (${finals.ci_method}-interval)`],
    Object.entries(finals.groups).map(([name, g]) => h("tr", {}, h("td", {}, name), num(g.n),
      num(fmtNumber(g.mean, 2)), num(fmtNumber(g.std, 2)), num(interval(g.ci_low, g.ci_high)))));
  const pairs = table("pairs", ["a", "b", "mean a − mean b", `${level}% CI (Welch)`, "statistic", "p", `p (${finals.adjustment})`,
    "effect size", `detectable at ${Math.round(finals.power * 100)}% power`, ...(finals.margin !== null ? ["TOST p (holm)"] : []),
    ...(finals.plan_effect !== null ? [`seeds to detect ${fmtNumber(finals.plan_effect, 2)}`] : []), "verdict", "note"],
  finals.pairs.map((p) => h("tr", {}, h("td", {}, p.a), h("td", {}, p.b), num(fmtNumber(p.difference, 2)),
    num(interval(p.diff_ci_low, p.diff_ci_high)), num(fmtNumber(p.statistic, 3)), num(fmtP(p.p_value)),
    h("td", { class: "num p-adjusted" }, fmtP(p.p_adjusted)),
    num(p.effect_size === null ? "–" : `${p.effect_size.toFixed(2)} (${p.effect_size_name.replace("_", " ")})`),
    h("td", { class: "num detectable" }, `${fmtNumber(p.detectable_effect, 2)} (d = ${fmtNumber(p.detectable_d, 2)}, n = ${p.n_a}+${p.n_b})`),
    ...(finals.margin !== null ? [num(fmtP(p.equivalence && p.equivalence.p_adjusted))] : []),
    ...(finals.plan_effect !== null ? [num(p.seeds_to_detect ?? "–")] : []),
    h("td", { class: "verdict" }, VERDICTS[p.verdict](p)), h("td", {}, p.note || ""))));
  const margin = finals.margin === null ? "No equivalence margin set: a pair without a significant difference is not shown to be equal."
    : `Equivalence margin ±${fmtNumber(finals.margin, 3)} score points`
      + (finals.margin_unit === "percent" ? ` (${finals.margin_given}% of |mean| of ${finals.reference})` : "")
      + `: a pair is equivalent when two one-sided Welch tests (TOST) reject a larger difference, Holm-adjusted over the pairs.`;
  return [
    h("h2", {}, title), ...budget(finals, key), groups,
    h("p", { class: "muted", id: `ci-method${key}` }, `Intervals: ${finals.ci_method_text}; a difference of means: Welch's interval.`),
    finals.note ? h("p", { class: "muted", id: `no-test${key}` }, `Some groups are ${finals.note}.`) : "",
    finals.left_out.length ? h("p", { class: "warning", id: `left-out${key}` }, `Left out: ${finals.left_out.map((o) => `run ${o.run} (${o.reason})`).join("; ")}.`) : "",
    h("h3", {}, "Per-seed scores"), perSeed(finals), ...biasTable(finals, key),
    h("h2", {}, `Pairwise tests (${finals.test === "welch" ? "Welch t-test" : "Mann–Whitney U"})`),
    finals.pairs.length ? pairs : h("p", { class: "muted", id: `no-pairs${key}` }, "The significance test needs at least two groups with two runs or more each."),
    h("p", { class: "muted", id: `adjustment${key}` }, `p (${finals.adjustment}): Holm-adjusted over the ${family} pair${family === 1 ? "" : "s"} shown; `
      + `verdicts use the adjusted values at α = ${finals.alpha}. Detectable: the smallest difference a two-sided t-test at α = ${finals.alpha} `
      + `finds with ${Math.round(finals.power * 100)}% power at these n, in score points (pooled SD × d).`),
    h("p", { class: "muted", id: `margin${key}` }, margin),
  ];
}

// Runs on several environments (the endpoint's `by_environment`): each environment's curves and
// table at its own budget, Holm over the pairs of all tables; nothing pools different games.
// `runs` (each run's own curve, or null) are drawn on the chart of their environment.
export function scoreSections(result, runs = null) {
  if (result.final_scores) return finalScoreSections(result.final_scores);
  return [
    h("p", { class: "warning", id: "environments-note" }, `Final scores: ${result.final_scores_note}.`),
    ...Object.entries(result.by_environment).map(([env, entry], i) => {
      const chart = h("div", { class: "chart", id: `compare-chart-env-${i}` });
      const ids = new Set(Object.values(entry.final_scores.runs).flat().map((r) => r.run));
      const mine = runs && runs.filter((r) => ids.has(r.run));
      if (entry.curves) {
        requestAnimationFrame(() => plot(chart, compareBands(entry, mine)));
      } else {
        chart.append(h("p", { class: "muted" }, `No common curve: ${entry.curves_note}.`));
      }
      const slug = env.toLowerCase().replace(/[^a-z0-9]+/g, "-").replace(/^-|-$/g, "");
      const exports = h("p", { class: "export" }, "Export: ",
        ...figureButtons(chart, `comparison-${slug}`, { key: `-env-${i}`, disabled: !entry.curves }));
      return h("section", { class: "environment-scores", id: `scores-env-${i}` }, h("h2", {}, env), chart, exports,
        ...finalScoreSections(entry.final_scores, { title: "Final scores", key: `-env-${i}` }));
    }),
  ];
}

function aggregateBlock(title, aggregate, xTitle, id) {
  const chart = h("div", { class: "chart", id: `${id}-profile` });
  const block = h("div", { class: "aggregate", id },
    h("h3", {}, title),
    table("iqm", ["group", "IQM", `95% CI (${aggregate.ci_method || "none"})`], Object.entries(aggregate.iqm).map(([name, v]) =>
      h("tr", {}, h("td", {}, name), num(fmtNumber(v.value, 3)), num(interval(v.ci_low, v.ci_high, 3))))),
    aggregate.improvement.length ? table("improvement", ["X", "Y", "P(X > Y)", "95% CI"], aggregate.improvement.map((p) =>
      h("tr", {}, h("td", {}, p.a), h("td", {}, p.b), num(fmtNumber(p.p, 3)), num(interval(p.ci_low, p.ci_high, 3))))) : "",
    aggregate.ci_note ? h("p", { class: "muted" }, `Intervals: ${aggregate.ci_note}.`) : "", chart);
  requestAnimationFrame(() => plot(chart, profileChart(aggregate, `${title}: performance profile`, xTitle)));
  return block;
}

// Atari-5's predicted 57-game median (backend/atari5.py), one row per group with all five games.
function atari5Section(atari5) {
  const games = atari5.games;
  return h("div", { id: "atari5" },
    h("h2", {}, "Atari-5: the 57-game median, predicted"),
    table("atari5", ["group", `predicted median (${atari5.unit})`, ...games.map((g) => `${g} (% human)`)],
      Object.entries(atari5.groups).map(([name, g]) => h("tr", {}, h("td", {}, name),
        num(fmtNumber(g.predicted_median, 1)),
        ...games.map((game) => num(`${fmtNumber(g.games[game].human_normalised, 1)} (n = ${g.games[game].runs})`))))),
    h("p", { class: "muted" }, `${atari5.model}. It is ${atari5.note}.`));
}

export function aggregateSections(aggregates) {
  const across = aggregates.across_environments;
  return [
    h("h2", {}, "RL aggregates (rliable)"),
    h("p", { class: "muted" }, "Agarwal et al. 2021: interquartile mean (IQM), probability of improvement and performance profiles of the scores above."),
    ...Object.entries(aggregates.per_environment).map(([env, a], i) => aggregateBlock(env, a, "score τ", `aggregate-env-${i}`)),
    across ? h("div", { id: "across-environments" },
      h("h2", {}, `Across environments (${across.environments.join(", ")})`),
      h("p", { class: "muted" }, `Scores normalised as ${across.normalisation}: 0 is a random policy, 1 the reference `
        + `(Atari: human; others: gymnasium's solved threshold). ${across.runs_per_environment} run(s) per group and environment.`
        + (across.note ? ` ${across.note}.` : "")),
      aggregateBlock("All environments", across, "normalised score τ", "aggregate-across")) : "",
    aggregates.atari5 ? atari5Section(aggregates.atari5) : "",
  ];
}
