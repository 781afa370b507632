// Summary: every method across every environment it was run on, the view Agarwal et al. (2021)
// argue for: final scores normalised per environment (0 = a random policy, 1 = the reference:
// human on Atari, gymnasium's solved threshold elsewhere), their IQM with stratified-bootstrap
// intervals, the probability that one method beats another, and performance profiles. The
// backend computes all of it (POST /compare with by=method); this page only picks the runs:
// every group of the latest runs, or those in the URL (#/summary?groups=a,b).
import { api } from "../api.js";
import { errorBox, h } from "../dom.js";
import { aggregateSections, pendingTests } from "./compare_stats.js";

export async function summaryPage(view, params) {
  const chosen = (params.get("groups") || "").split(",").map((s) => s.trim()).filter(Boolean);
  const recent = await api.listRuns({ limit: 500, sort: "id", order: "desc" });
  const groups = chosen.length ? chosen : [...new Set(recent.items.map((r) => r.group).filter(Boolean))].sort();
  view.append(h("div", { class: "page-head" }, h("h1", {}, "Summary across environments")));
  if (!groups.length) {
    view.append(h("p", { class: "muted", id: "no-groups" }, "No run groups yet: submit runs with a group to summarise them."));
    return null;
  }
  const body = h("div", { id: "summary" });
  view.append(h("p", { class: "muted" }, "Methods (algorithm × encoding) over the runs of ",
    groups.map((g, i) => [i ? ", " : "", h("a", { href: `#/compare?groups=${encodeURIComponent(g)}&by=method` }, g)]),
    ", each run scored at one frame budget per environment as on the compare page."), body);
  // The scores are tests of the runs' elites at the budget: while some are still being played,
  // say how many, and read the comparison again until they have landed.
  let timer = null;
  const draw = async () => {
    let result;
    try {
      result = await api.compare({ groups, by: "method" });
    } catch (error) {
      body.replaceChildren(errorBox(error));
      return;
    }
    const pending = pendingTests(result);
    if (pending) {
      body.replaceChildren(h("p", { class: "warning", id: "summary-pending" },
        `${pending} test${pending === 1 ? "" : "s"} pending: the summary waits until every run's test at the budget has landed.`));
      timer = setTimeout(draw, PENDING_MS);
      return;
    }
    body.replaceChildren();
    if (!result.aggregates.across_environments) {
      body.append(h("p", { class: "muted", id: "one-environment" },
        "These runs span fewer than two environments with score anchors and runs of every method: the per-environment aggregates follow."));
    }
    body.append(...aggregateSections(result.aggregates));
  };
  await draw();
  return () => clearTimeout(timer);
}

const PENDING_MS = 2000;
