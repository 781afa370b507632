// The runs list's tools for a researcher with dozens of runs a week: actions on the selected
// runs (compare, tag, archive or bring back, delete), a column chooser and saved views. The
// choices of columns and views are this browser's (localStorage), not the lab's.
import { api } from "../api.js";
import { errorBox, h } from "../dom.js";

const HIDDEN_KEY = "hne.runs.hiddenColumns";
const VIEWS_KEY = "hne.runs.views";

function stored(key, fallback) {
  try { return JSON.parse(localStorage.getItem(key)) ?? fallback; } catch { return fallback; }
}

// One request per run, in order; what failed is said, the rest is done.
async function each(ids, call) {
  const failed = [];
  for (const id of ids) {
    try { await call(id); } catch (error) { failed.push(`#${id}: ${error.message || error}`); }
  }
  return failed;
}

// selected: the Set of checked run ids; archivedView: the page lists archived runs;
// done(): after an action (the selection is cleared; the live list brings the changes).
export function bulkBar(selected, { archivedView, done }) {
  const message = h("span", { class: "bulk-message", id: "bulk-message" });
  const run = async (what, call) => {
    message.replaceChildren();
    const ids = [...selected];
    const failed = await each(ids, call);
    message.replaceChildren(failed.length ? errorBox(`${what}: ${failed.join("; ")}`)
      : `${what}: ${ids.length} run${ids.length > 1 ? "s" : ""}.`);
    done();
  };
  const buttons = {
    compare: h("button", { type: "button", id: "compare-selected", onclick: () => {
      location.hash = `#/compare?runs=${[...selected].join(",")}`;
    } }, "Compare selected"),
    tag: h("button", { type: "button", id: "bulk-tag", onclick: async () => {
      const tag = (window.prompt("Tag to add to the selected runs:") || "").trim();
      if (!tag) return;
      await run(`tagged “${tag}”`, async (id) => {
        const current = await api.getRun(id);
        if (!current.tags.includes(tag)) await api.updateRun(id, { tags: [...current.tags, tag] });
      });
    } }, "Tag…"),
    archive: h("button", { type: "button", id: "bulk-archive", onclick: () => run(
      archivedView ? "brought back" : "archived", (id) => api.updateRun(id, { archived: !archivedView })) },
    archivedView ? "Unarchive" : "Archive"),
    remove: h("button", { type: "button", id: "bulk-delete", class: "danger", onclick: async () => {
      const ids = [...selected];
      if (!window.confirm(`Delete ${ids.length} run(s) (${ids.map((i) => `#${i}`).join(", ")}) and every result they stored? This cannot be undone. (Archive keeps them.)`)) return;
      await run("deleted", (id) => api.deleteRun(id));
    } }, "Delete…"),
  };
  const count = h("span", { class: "muted", id: "bulk-count" });
  const refresh = () => {
    for (const button of Object.values(buttons)) button.disabled = selected.size < 1;
    count.textContent = selected.size ? `${selected.size} selected` : "";
  };
  refresh();
  const element = h("div", { class: "bulk", id: "bulk-actions" }, count, " ", Object.values(buttons).map((b) => [b, " "]), message);
  return { element, refresh };
}

// labels: the runs table's column labels (in order); index 0 (the checkboxes) always shows.
export function columnChooser(labels) {
  const hidden = new Set(stored(HIDDEN_KEY, []));
  const style = h("style");
  const apply = () => {
    style.textContent = labels.map((label, i) => (hidden.has(label)
      ? `table.runs tr > :nth-child(${i + 1}) { display: none; }` : "")).join("\n");
    localStorage.setItem(HIDDEN_KEY, JSON.stringify([...hidden]));
  };
  const boxes = labels.slice(1).map((label) => h("label", { class: "chip" },
    h("input", { type: "checkbox", checked: !hidden.has(label), dataset: { column: label }, onchange: (e) => {
      if (e.target.checked) hidden.delete(label); else hidden.add(label);
      apply();
    } }), ` ${label}`));
  apply();
  return h("details", { class: "columns", id: "column-chooser" }, h("summary", {}, "Columns"), style, boxes);
}

// Named links to filtered, sorted views of the list, kept in this browser.
export function savedViews(currentHash) {
  const views = stored(VIEWS_KEY, {});
  const list = h("span", { id: "saved-views" });
  const draw = () => {
    list.replaceChildren(...Object.entries(views).map(([name, hash]) => h("span", { class: "chip" },
      h("a", { href: hash }, name), " ",
      h("button", { type: "button", class: "link", title: `forget the view “${name}”`, onclick: () => {
        delete views[name];
        localStorage.setItem(VIEWS_KEY, JSON.stringify(views));
        draw();
      } }, "×"))));
  };
  const save = h("button", { type: "button", id: "save-view", onclick: () => {
    const name = (window.prompt("Name this view (its filters, sort and page size):") || "").trim();
    if (!name) return;
    views[name] = currentHash;
    localStorage.setItem(VIEWS_KEY, JSON.stringify(views));
    draw();
  } }, "Save view");
  draw();
  return h("div", { class: "views" }, "Views: ", list, " ", save);
}
