// Runs: the table of every run, searched, filtered, sorted and paged through the URL, updated
// live over SSE. The statuses, algorithms and encodings to filter by and the columns to sort by are
// the API's (contract).
import { api, contract, runListEvents } from "../api.js";
import { sparklinePath } from "../charts.js";
import { clear, errorBox, fmtAge, fmtCompression, fmtDuration, fmtFrames, fmtNumber, h, sparkSvg, statusBadge } from "../dom.js";
import { bulkBar, columnChooser, savedViews } from "./runs_tools.js";

const FILTERS = ["q", "status", "env", "algorithm", "encoding", "group", "tag", "archived"];
const PAGE = 100; // rows a page shows unless the URL says (?limit=, at most the API's 500)
const COLUMNS = [
  ["", null], ["id", "id"], ["name", "name"], ["status", "status"], ["env", "env"],
  ["method", null], ["group", null], ["best elite", "best_score"], ["frames", "frames_total"],
  ["gens", null], ["budget", null], ["duration", null], ["curve", null], ["age", "created_at"],
];

// How long a run has played: from its start to its end, or to now while it is active.
function duration(run) {
  if (!run.started_at) return "–";
  const end = run.finished_at ? Date.parse(run.finished_at) : Date.now();
  return fmtDuration(Math.max(0, (end - Date.parse(run.started_at)) / 1000));
}
const SPARK_POINTS = 40;
const RELOAD_MS = 500; // how long a reload waits for more updates to arrive with it

function hashWith(params) {
  const entries = [...params.entries()].filter(([, v]) => v);
  return "#/runs" + (entries.length ? "?" + new URLSearchParams(entries).toString() : "");
}

export async function runsPage(view, params) {
  const sort = params.get("sort") || "id";
  const order = params.get("order") || "desc";
  const offset = Math.max(0, Number.parseInt(params.get("offset") || "0", 10) || 0);
  const limit = Math.min(500, Math.max(1, Number.parseInt(params.get("limit") || "", 10) || PAGE));
  const selected = new Set();
  const rows = new Map(); // run id -> <tr>
  const sparkDone = new Map(); // run id -> generations_done drawn

  const filterBar = h("form", { class: "filters", onsubmit: (e) => {
    e.preventDefault();
    const next = new URLSearchParams();
    for (const name of FILTERS) next.set(name, filterBar.elements[name].value.trim());
    next.set("sort", sort); next.set("order", order);
    if (params.get("limit")) next.set("limit", params.get("limit"));
    location.hash = hashWith(next);
  } },
  h("label", {}, "name ", h("input", { name: "q", type: "search", value: params.get("q") || "", size: 14, placeholder: "search", id: "run-search" })),
  h("label", {}, "status ", h("select", { name: "status" },
    ["", ...contract.statuses].map((s) => h("option", { value: s, selected: params.get("status") === s }, s || "any")))),
  h("label", {}, "env ", h("input", { name: "env", value: params.get("env") || "", size: 14, placeholder: "CartPole-v1" })),
  h("label", {}, "algorithm ", h("select", { name: "algorithm" },
    ["", ...contract.algorithms.map((a) => a.name)].map((s) => h("option", { value: s, selected: params.get("algorithm") === s }, s || "any")))),
  h("label", {}, "encoding ", h("select", { name: "encoding" },
    ["", ...contract.encodings].map((s) => h("option", { value: s, selected: params.get("encoding") === s }, s || "any")))),
  h("label", {}, "group ", h("input", { name: "group", value: params.get("group") || "", size: 12 })),
  h("label", {}, "tag ", h("input", { name: "tag", value: params.get("tag") || "", size: 10 })),
  h("label", {}, "archived ", h("select", { name: "archived", id: "archived-filter" },
    [["", "hidden"], ["true", "only"], ["any", "shown too"]].map(([v, t]) => h("option", { value: v, selected: (params.get("archived") || "") === v }, t)))),
  h("button", { type: "submit" }, "Filter"));

  const bulk = bulkBar(selected, { archivedView: params.get("archived") === "true", done: () => {
    selected.clear();
    tbody.querySelectorAll("input[type=checkbox]").forEach((box) => { box.checked = false; });
    allBox.checked = false;
    bulk.refresh();
    reloadSoon();
  } });
  const allBox = h("input", { type: "checkbox", id: "select-page", "aria-label": "select every run on this page", onchange: (e) => {
    for (const [id, tr] of rows) {
      const box = tr.querySelector("input[type=checkbox]");
      box.checked = e.target.checked;
      if (e.target.checked) selected.add(id); else selected.delete(id);
    }
    bulk.refresh();
  } });
  const tbody = h("tbody");
  const header = h("tr", {}, COLUMNS.map(([label, key], i) => {
    if (i === 0) return h("th", {}, allBox);
    if (!key || !contract.sort_keys.includes(key)) return h("th", {}, label);
    const active = key === sort;
    const next = new URLSearchParams(params);
    next.set("sort", key);
    next.set("order", active && order === "desc" ? "asc" : "desc");
    next.delete("offset");
    return h("th", { class: active ? `sorted ${order}` : "" },
      h("a", { href: hashWith(next) }, label, active ? (order === "desc" ? " ▼" : " ▲") : ""));
  }));
  const summary = h("span", { class: "muted", id: "runs-summary" });
  const pageLink = (to, label, id) => {
    const next = new URLSearchParams(params);
    next.set("offset", String(to));
    return h("a", { class: "button", id, href: hashWith(next) }, label);
  };
  const pager = h("p", { class: "pager" }, summary);
  view.append(h("section", {},
    h("div", { class: "page-head" }, h("h1", {}, "Runs"),
      h("div", {}, h("a", { class: "button", href: "#/new" }, "New run"))),
    filterBar, h("div", { class: "list-tools" }, savedViews(location.hash || "#/runs"),
      columnChooser(COLUMNS.map(([label]) => label || "select"))),
    bulk.element, h("table", { class: "runs" }, h("thead", {}, header), tbody), pager));

  const query = { sort, order, limit, offset };
  for (const name of FILTERS) if (params.get(name)) query[name] = params.get(name);

  const paths = new Map(); // run id -> the sparkline drawn last (rows are re-made on updates)
  const drawSpark = (cell, path) => clear(cell).append(sparkSvg(path, 100, 24));
  async function sparkline(run, cell) {
    if (paths.has(run.id)) drawSpark(cell, paths.get(run.id));
    if (sparkDone.get(run.id) === run.generations_done || run.generations_done < 2) return;
    sparkDone.set(run.id, run.generations_done);
    try {
      const page = await api.generations(run.id, { fields: ["index", "elite_validation_mean"], maxPoints: SPARK_POINTS });
      paths.set(run.id, sparklinePath(page.items.map((g) => g.elite_validation_mean), 100, 22));
      const current = rows.get(run.id)?.querySelector(".spark-cell") || cell;
      drawSpark(current, paths.get(run.id));
    } catch { sparkDone.delete(run.id); } // the row stays without a curve; the next update tries again
  }

  function rowOf(run) {
    const check = h("input", { type: "checkbox", "aria-label": `select run ${run.id}`, checked: selected.has(run.id),
      onchange: (e) => {
        if (e.target.checked) selected.add(run.id); else selected.delete(run.id);
        bulk.refresh();
      } });
    const spark = h("td", { class: "spark-cell" });
    const tr = h("tr", { dataset: { runId: run.id, status: run.status } },
      h("td", {}, check),
      h("td", {}, h("a", { href: `#/runs/${run.id}` }, run.id)),
      h("td", {}, h("a", { href: `#/runs/${run.id}` }, run.name)),
      h("td", {}, statusBadge(run.pause_requested && run.status === "running" ? "pausing" : run.status),
        run.archived ? [" ", h("span", { class: "badge archived" }, "archived")] : ""),
      h("td", {}, run.env_id),
      h("td", { title: "policy parameters ÷ genome parameters" },
        `${run.algorithm.toUpperCase()} · ${run.encoding === "hyper" ? `HNE ${fmtCompression(run)}` : "DNE"}`),
      h("td", {}, run.group ? h("a", { href: `#/runs?group=${encodeURIComponent(run.group)}` }, run.group) : "–"),
      h("td", { class: "num" }, fmtNumber(run.best_score)),
      h("td", { class: "num" }, fmtFrames(run.frames_total)),
      h("td", { class: "num" }, run.generations_done),
      h("td", { class: "num budget", title: "training budget spent (generations or frames, whichever ends the run)" },
        h("span", { class: "bar", style: `--done: ${Math.round(100 * run.budget_done)}%` }),
        `${Math.floor(100 * run.budget_done)}%`),
      h("td", { class: "num", title: run.started_at ? `started ${run.started_at}` : "not started" }, duration(run)),
      spark,
      h("td", { class: "num", title: run.created_at }, fmtAge(run.created_at)));
    sparkline(run, spark);
    return tr;
  }

  const shown = new Map(); // run id -> the run its row shows
  function show(run) {
    const tr = rowOf(run);
    rows.set(run.id, tr);
    shown.set(run.id, run);
    return tr;
  }
  // The page is the API's page: a row is updated where it stands while its place cannot
  // change; an update that may move it (its sort value changed, it left or may enter the
  // page's filters) or a deletion reloads the page, at most one reload at a time and a few a
  // second, so the order, the page size and the pager's total stay the API's.
  let reloading = null;
  let again = false;
  function reloadSoon() {
    if (reloading) { again = true; return; }
    reloading = new Promise((resolve) => setTimeout(resolve, RELOAD_MS)).then(load).finally(() => {
      reloading = null;
      if (again) { again = false; reloadSoon(); }
    });
  }
  function put(run) {
    const before = shown.get(run.id);
    const field = contract.sort_fields[sort] || "id"; // an update that moves it may move the row
    if (before && matches(run) && before[field] === run[field]) {
      const old = rows.get(run.id);
      old.replaceWith(show(run));
    } else if (before || matches(run)) {
      reloadSoon();
    }
  }

  async function load() {
    try {
      const page = await api.listRuns(query);
      clear(tbody);
      rows.clear();
      shown.clear();
      page.items.forEach((run) => tbody.append(show(run)));
      summary.textContent = page.items.length
        ? `${offset + 1}–${offset + page.items.length} of ${page.total} runs` : `0 of ${page.total} runs`;
      pager.querySelectorAll("a").forEach((a) => a.remove());
      if (offset > 0) pager.prepend(pageLink(Math.max(0, offset - limit), "← previous", "runs-prev"), " ");
      if (offset + page.items.length < page.total) pager.append(" ", pageLink(offset + limit, "next →", "runs-next"));
      const filtered = FILTERS.some((name) => query[name]);
      if (!page.items.length) tbody.append(h("tr", {}, h("td", { colspan: COLUMNS.length, class: "muted", id: "runs-empty" },
        filtered ? h("span", {}, "No runs match these filters. ", h("a", { href: "#/runs" }, "Show every run"))
          : page.total ? "No runs on this page." : "No runs yet: start one from “New run”.")));
    } catch (error) {
      view.append(errorBox(error));
    }
  }
  await load();

  const matches = (run) => FILTERS.every((name) => {
    const want = query[name];
    if (name === "archived" && !want) return !run.archived; // the default view hides them
    if (!want) return true;
    // As the API filters: q and env by part of the text in any case, the others exactly.
    if (name === "q") return run.name.toLowerCase().includes(want.toLowerCase());
    if (name === "env") return run.env_id.toLowerCase().includes(want.toLowerCase());
    if (name === "archived") return want === "any" || run.archived === (want === "true");
    const have = { status: run.status, algorithm: run.algorithm, encoding: run.encoding,
      group: run.group, tag: null }[name];
    return name === "tag" ? (run.tags || []).includes(want) : have === want;
  });
  return runListEvents({
    run: put,
    deleted: reloadSoon, // the page refills and the total drops, wherever the run stood
    ready: reloadSoon, // a change between the first read and the stream's start is not lost
    refresh: load,
  });
}
