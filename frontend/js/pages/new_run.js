// New run: a preset picker and a form generated from the config schema; the API validates, and
// its errors are shown beside the fields they name. Fields listed under "Sweep these fields"
// make the form a sweep's base instead (POST /sweeps): one group of runs per point.
import { api, contract } from "../api.js";
import { errorBox, fmtCompression, fmtDuration, fmtFrames, fmtNumber, h } from "../dom.js";
import { schemaForm, showErrors } from "../form.js";

// The expected cost of one run (the API's estimate): a generation by phase, and the budget.
function costTable(cost) {
  const share = (frames) => (cost.generation_frames ? ` (${Math.round((100 * frames) / cost.generation_frames)}%)` : "");
  const wall = (s) => (s === null ? "–" : fmtDuration(s));
  const row = (name, phase, extra) => h("tr", {}, h("th", {}, name), h("td", { class: "num" }, phase.episodes.toLocaleString()),
    h("td", { class: "num" }, `${phase.frames.toLocaleString()}${extra ?? share(phase.frames)}`));
  return h("div", { id: "run-cost" },
    h("table", { class: "cost" },
      h("thead", {}, h("tr", {}, ["per generation", "episodes", "frames"].map((t) => h("th", {}, t)))),
      h("tbody", {},
        row("evaluation", cost.evaluation),
        row(`validation (C ${cost.elite_candidates} × E ${cost.validation_episodes})`, cost.validation),
        row("generation", { episodes: cost.evaluation.episodes + cost.validation.episodes, frames: cost.generation_frames }, ""),
        row("test (once, at the end)", cost.test, ""))),
    h("p", {}, `Budget: ${cost.generations.toLocaleString()} generation(s), about ${fmtFrames(cost.total_frames)} training frames. `
      + (cost.frames_per_second ? `At the ${fmtNumber(cost.frames_per_second, 0)} frames/s per worker measured here for this env `
        + `and ${cost.workers} worker(s)`
        + (cost.sharing_runs ? `, shared with ${cost.sharing_runs} other active run(s) (an equal share each)` : "")
        + `: about ${wall(cost.generation_wall_s)} per generation, ${wall(cost.total_wall_s)} in all.`
        : "Wall time: no run of this env has been measured here yet.")),
    h("small", {}, `Episode lengths ${cost.basis}; later generations of survival tasks play longer episodes.`));
}

// "hyper.sigma_z=0.01,0.03" per line → the sweep's fields (values as JSON where they parse).
export function sweepFields(text) {
  const value = (v) => { try { return JSON.parse(v); } catch { return v; } };
  return text.split("\n").map((line) => line.trim()).filter(Boolean).map((line) => {
    const at = line.indexOf("=");
    return { field: at < 0 ? line : line.slice(0, at).trim(),
      values: at < 0 ? [] : line.slice(at + 1).split(",").map((v) => value(v.trim())) };
  });
}

function sweepCheckText(found) {
  const cost = found.estimate;
  return [h("p", { id: "sweep-check" }, `A sweep of ${cost.points} points × seeds = ${cost.runs} runs, `
    + `${fmtFrames(cost.total_frames)} training frames in all`
    + (cost.wall_s === null ? " (wall time unknown: no run of this env has played here yet)." : `, about ${fmtDuration(cost.wall_s)} on ${cost.workers} worker(s).`)),
  h("ul", {}, found.points.slice(0, 12).map((p) => h("li", {}, Object.entries(p.values).map(([k, v]) => `${k}=${v}`).join(" "))),
    found.points.length > 12 ? h("li", {}, `… ${found.points.length - 12} more`) : ""),
  cost.warnings.length ? h("div", { class: "warning" }, cost.warnings.map((w) => h("p", {}, w))) : ""];
}

export async function newRunPage(view, params) {
  const [schema, presets, environments] = await Promise.all([
    api.configSchema(), api.presets(), api.environments()]);
  const form = schemaForm(schema, { choices: { "config.env.id": environments.map((e) => e.id) } });
  const presetSelect = h("select", { id: "preset", name: "preset" },
    h("option", { value: "" }, "(none: the defaults below)"),
    presets.map((p) => h("option", { value: p.name }, p.name)));
  const presetHelp = h("small", { class: "help" });
  // The hypernetwork's fields matter only to an HNE run: shown when the encoding is 'hyper'.
  // An algorithm's own section (ES's config.es) shows only when it is chosen, and the fields
  // it does not use (the GA's truncation, for ES) hide: the registry says which (contract).
  const row = (path) => form.element.querySelector(`[data-field='${path}']`);
  const showSections = () => {
    const hyperFields = row("config.hyper");
    if (hyperFields) hyperFields.hidden = form.fields.get("config.encoding")?.read() !== "hyper";
    const chosen = form.fields.get("config.algorithm")?.read();
    for (const algorithm of contract.algorithms) {
      const section = algorithm.section && row(`config.${algorithm.section}`);
      if (section) section.hidden = algorithm.name !== chosen;
    }
    const unused = new Set(contract.algorithms.find((a) => a.name === chosen)?.unused || []);
    for (const path of contract.algorithms.flatMap((a) => a.unused)) {
      const field = form.element.querySelector(`.field[data-field='config.${path}']`);
      if (field) field.hidden = unused.has(path);
    }
  };
  const applyPreset = () => {
    const preset = presets.find((p) => p.name === presetSelect.value);
    presetHelp.textContent = preset ? `${preset.description} ${preset.validation_split}` : "";
    if (preset) form.write(preset.config);
    else form.reset(); // "(none: the defaults below)" means the defaults, not the last preset
    showSections();
  };
  presetSelect.addEventListener("change", applyPreset);

  const runField = (name, title, input, help) => h("div", { class: "field", dataset: { field: name } },
    h("label", { for: input.id }, title), input, h("small", { class: "help" }, help),
    h("small", { class: "field-error", role: "alert" }));
  const nameInput = h("input", { id: "run-name", name: "name", type: "text", placeholder: "optional" });
  const groupInput = h("input", { id: "run-group", name: "group", type: "text", placeholder: "e.g. cartpole-dne" });
  const tagsInput = h("input", { id: "run-tags", name: "tags", type: "text", placeholder: "comma-separated" });
  const notesInput = h("textarea", { id: "run-notes", name: "notes", rows: 2 });
  const repeatsInput = h("input", { id: "run-repeats", name: "repeats", type: "number", min: 1, value: 1 });
  const sweepInput = h("textarea", { id: "sweep-fields", name: "fields", rows: 3, placeholder: "e.g. hyper.sigma_z=0.01,0.03,0.1" });
  const seedsInput = h("input", { id: "sweep-seeds", name: "seeds", type: "number", min: 1, value: 3 });
  const parallelInput = h("input", { id: "sweep-parallel", name: "parallel", type: "number", min: 1, value: 4 });
  const hoursInput = h("input", { id: "sweep-hours", name: "max_hours", type: "number", min: 0, step: "any", placeholder: "no cap" });
  const message = h("div", { class: "form-message" });
  const submit = h("button", { type: "submit", id: "submit-run" }, "Start run");
  const sweeping = () => sweepInput.value.trim() !== "";
  const number = (input, fallback) => (input.value === "" ? fallback : Number(input.value));

  // What the API would create from the form as it stands (POST /runs-check), shown before
  // submitting: the genome's and policy's sizes and any warning (a hypernetwork that
  // compresses nothing, ...). Asked a moment after the last edit; a stale answer is dropped.
  const checkBox = h("div", { id: "run-check", class: "muted" });
  let checkTimer = null;
  let checkSeq = 0;
  const readSweep = () => ({
    name: nameInput.value.trim() || null,
    tags: tagsInput.value.split(",").map((t) => t.trim()).filter(Boolean),
    notes: notesInput.value,
    preset: presetSelect.value || null,
    config: form.read(),
    fields: sweepFields(sweepInput.value),
    seeds: number(seedsInput, 3),
    parallel: number(parallelInput, 4),
    max_hours: number(hoursInput, null),
  });
  const readBody = () => ({
    name: nameInput.value.trim() || null,
    group: groupInput.value.trim() || null,
    tags: tagsInput.value.split(",").map((t) => t.trim()).filter(Boolean),
    notes: notesInput.value,
    repeats: repeatsInput.value === "" ? 1 : Number(repeatsInput.value),
    preset: presetSelect.value || null,
    config: form.read(),
  });
  async function check() {
    const seq = ++checkSeq;
    let shown;
    submit.textContent = sweeping() ? "Start sweep" : "Start run";
    try {
      if (sweeping()) {
        const found = await api.checkSweep(readSweep());
        if (seq === checkSeq) checkBox.replaceChildren(...sweepCheckText(found));
        return;
      }
      const found = await api.checkRun(readBody());
      const ratio = fmtCompression(found);
      shown = [h("p", {}, `${found.runs > 1 ? `${found.runs} runs, each with a` : "A"} genome of `
        + `${found.genome_size.toLocaleString()} parameters generating a policy of `
        + `${found.policy_params.toLocaleString()} (${ratio}).`),
      found.chunk_space ? h("p", { id: "chunk-space" }, found.chunk_space.text) : "",
      costTable(found.estimate),
      found.warnings.length ? h("div", { class: "warning" }, found.warnings.map((w) => h("p", {}, w))) : ""];
    } catch (error) {
      shown = [h("p", {}, "Not valid yet: ", (error.detail || [error]).map((d) => d.field ? `${d.field}: ${d.message}` : String(d.message || d)).join("; "))];
    }
    if (seq === checkSeq) checkBox.replaceChildren(...shown);
  }
  const scheduleCheck = () => { clearTimeout(checkTimer); checkTimer = setTimeout(check, 300); };

  const element = h("form", { class: "new-run", novalidate: true, oninput: scheduleCheck, onchange: () => { showSections(); scheduleCheck(); }, onsubmit: async (e) => {
    e.preventDefault();
    submit.disabled = true;
    message.replaceChildren();
    const body = readBody();
    try {
      if (sweeping()) {
        const sweep = await api.createSweep(readSweep());
        showErrors(element, []);
        location.hash = `#/sweeps/${sweep.id}`;
        return;
      }
      const created = await api.createRun(body);
      showErrors(element, []);
      location.hash = created.siblings.length > 1 && created.group
        ? `#/runs?group=${encodeURIComponent(created.group)}` : `#/runs/${created.id}`;
    } catch (error) {
      const rest = error.detail ? showErrors(element, error.detail) : [error];
      message.append(errorBox(rest.length ? rest.map((d) => d.message ? `${d.field}: ${d.message}` : String(d)).join("; ")
        : "The run was not created: see the fields marked below."));
      element.querySelector(".invalid input, .invalid select, .invalid textarea")?.focus();
    } finally {
      submit.disabled = false;
    }
  } },
  h("div", { class: "page-head" }, h("h1", {}, "New run"), submit),
  message,
  checkBox,
  h("fieldset", {}, h("legend", {}, "Run"),
    runField("preset", "Preset", presetSelect, "Fills the form with a preset's settings (the paper's Table 1 for Frostbite)."),
    presetHelp,
    runField("name", "Name", nameInput, "Shown in the run list."),
    runField("group", "Group", groupInput, "Runs compared together share a group."),
    runField("tags", "Tags", tagsInput, "Free labels to filter by."),
    runField("notes", "Notes", notesInput, ""),
    runField("repeats", "Repeat with k seeds", repeatsInput,
      "Creates k runs with seeds seed, seed+1, … in one group.")),
  h("fieldset", { id: "sweep-section" }, h("legend", {}, "Sweep these fields (optional)"),
    runField("fields", "Swept fields", sweepInput,
      "One per line: a config field and its values, e.g. hyper.sigma_z=0.01,0.03,0.1. Every combination is a point, one group of runs each; the form below is every point's base."),
    runField("seeds", "Seeds per point", seedsInput, "Runs per point, seeds seed, seed+1, …: a point's interval needs two or more."),
    runField("parallel", "Runs at once", parallelInput, "The sweep's runs playing at a time; the rest wait, so other runs keep their share."),
    runField("max_hours", "Cap (hours)", hoursInput, "Refuse the sweep if it is estimated to take longer here.")),
  h("fieldset", {}, h("legend", {}, "Configuration"), form.element));
  view.append(element);

  const wanted = params.get("preset") || (presets.some((p) => p.name === "cartpole-quick") ? "cartpole-quick" : "");
  presetSelect.value = wanted;
  applyPreset();
  check();
  if (params.get("from")) {
    try {
      const run = await api.getRun(Number(params.get("from")));
      presetSelect.value = "";
      form.write(run.config);
      showSections();
      groupInput.value = run.group || "";
      check();
    } catch (error) { message.append(errorBox(error)); }
  }
}
