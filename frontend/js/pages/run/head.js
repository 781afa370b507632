// The run page's head: name and status, the controls, the stat cards, the warnings, how far
// the phase playing now is (GET /runs/{id}/progress: an Atari generation takes minutes), and
// a stall notice when the run stores nothing for longer than its work should take (judged by
// the API from the database and the queue: GET /queue, "runs").
import { api, contract, urls } from "../../api.js";
import { showErrors } from "../../form.js";
import { clear, errorBox, fmtAge, fmtCompression, fmtDuration, fmtFrames, fmtNumber, h, statusBadge } from "../../dom.js";

const STALL_CHECK_MS = 10000;
const PROGRESS_MS = 2000; // workers say how far their chunks are about once a second

// "Generation 3 · evaluate: 37 / 64 episodes · 1 of 2 chunks stored · 3,400 frames/s"
export function progressText(p) {
  if (p.phase === null) return "";
  const episodes = p.episodes === null ? `${p.episodes_done.toLocaleString()} episodes`
    : `${p.episodes_done.toLocaleString()} / ${p.episodes.toLocaleString()} episodes`;
  const chunks = p.chunks === null ? `${p.chunks_stored} chunks stored`
    : `${p.chunks_stored} of ${p.chunks} chunks stored`;
  const speed = p.playing.length ? ` · ${Math.round(p.frames_per_s).toLocaleString()} frames/s`
    + ` on ${p.playing.length} chunk${p.playing.length > 1 ? "s" : ""}` : " · waiting for a worker";
  const left = p.phase_eta_s === null || p.phase_eta_s === undefined ? ""
    : ` · about ${fmtDuration(p.phase_eta_s)} left in this ${p.phase === "evaluate" ? "generation's evaluation" : "phase"}`;
  return `Generation ${p.generation} · ${p.phase}: ${episodes} · ${chunks}${speed}${left}`;
}

// "Budget 42% · about 2.5 h to go (training)": from the run and its progress, if known.
export function budgetText(run, p) {
  const spent = `Budget ${Math.floor(100 * run.budget_done)}% spent`;
  const eta = p && p.run_eta_s !== null && p.run_eta_s !== undefined
    ? ` · about ${fmtDuration(p.run_eta_s)} of training to go` : "";
  return `${spent}${eta}`;
}

function card(title, value, id) {
  return h("div", { class: "card" }, h("div", { class: "card-title" }, title),
    h("div", { class: "card-value", id }, value));
}

// state: { runId, run }; onRun(run) is called with the run after a control changed it.
export function headSection(state, onRun) {
  const { run } = state;
  const status = h("span", { id: "run-status" });
  const controls = h("div", { class: "controls" });
  const message = h("div", { class: "form-message" });
  const stallBox = h("div", { id: "run-stall" });
  const progressBox = h("p", { id: "run-progress", class: "muted" });
  const budgetBox = h("p", { id: "run-budget", class: "muted" });
  const warningsBox = h("div", { class: "warning", id: "run-warnings" });
  const title = h("span", { id: "run-name" });
  const tagsBox = h("p", { id: "run-page-tags" });
  const notesBox = h("p", { id: "run-page-notes", class: "notes" });
  const editBox = h("div", { id: "run-edit" });
  const cards = {
    gens: card("generations", run.generations_done, "card-gens"),
    frames: card("frames", fmtFrames(run.frames_total), "card-frames"),
    best: card("best elite · latest", "", "card-best"),
    test: card("test score", fmtNumber(run.test_score), "card-test"),
  };
  const act = (label, call, id) => h("button", { type: "button", id, onclick: async () => {
    message.replaceChildren();
    try {
      const result = await call();
      if (result && result.id && result.id !== state.runId) { location.hash = `#/runs/${result.id}`; return; }
      onRun(result || await api.getRun(state.runId));
    } catch (error) { message.append(errorBox(error)); }
  } }, label);

  const notify = { wanted: false, sent: false };
  async function askToNotify() {
    const answer = Notification.permission === "granted" ? "granted" : await Notification.requestPermission();
    if (answer !== "granted") {
      message.replaceChildren(errorBox("This browser refused notifications for this page (its site settings can allow them)."));
      return;
    }
    notify.wanted = true;
    draw();
  }

  function draw() {
    const current = state.run;
    const id = state.runId;
    const moves = contract.transitions[current.status]; // the state machine's, from the API
    clear(status).append(statusBadge(current.pause_requested && current.status === "running" ? "pausing" : current.status));
    clear(controls).append(
      moves.includes("paused") && !current.pause_requested ? act("Pause", () => api.pauseRun(id), "pause") : "",
      // A sweep's waiting run can be started before its turn: the same move, queued.
      moves.includes("queued") ? act(current.status === "waiting" ? "Start now" : "Resume", () => api.resumeRun(id), "resume") : "",
      moves.includes("cancelled") ? act("Cancel", () => api.cancelRun(id), "cancel") : "",
      act("Clone", () => api.cloneRun(id), "clone"),
      h("button", { type: "button", id: "edit", onclick: () => openEdit() }, "Edit"),
      h("button", { type: "button", id: "delete", onclick: () => remove() }, "Delete"),
      h("a", { class: "button", href: `#/new?from=${id}` }, "Edit as new"),
      h("a", { class: "button", href: urls.csv(id), download: `run-${id}-generations.csv` }, "CSV"),
      contract.active.includes(current.status) && "Notification" in window
        ? h("button", { type: "button", id: "notify", disabled: notify.wanted, onclick: askToNotify },
          notify.wanted ? "Will notify" : "Notify me when it ends") : "");
    if (notify.wanted && !notify.sent && contract.finished.includes(current.status)) {
      notify.sent = true;
      // A browser notification, while this page is open (scripts: HNE_WEBHOOK_URL).
      new Notification(`Run #${id} ${current.status}`, {
        body: `${current.name}: best ${fmtNumber(current.best_score)}, latest ${fmtNumber(current.last_score)}`
          + (current.test_score !== null ? `, test ${fmtNumber(current.test_score)}` : ""), tag: `hne-run-${id}` });
    }
    title.textContent = `${current.name} `;
    tagsBox.replaceChildren(...current.tags.map((t) =>
      h("a", { class: "chip", href: `#/runs?tag=${encodeURIComponent(t)}` }, t)));
    tagsBox.hidden = !current.tags.length;
    notesBox.textContent = current.notes;
    notesBox.hidden = !current.notes;
    cards.gens.lastChild.textContent = current.generations_done;
    cards.frames.lastChild.textContent = fmtFrames(current.frames_total);
    // The best generation's elite is not what replay and "latest" download play: the
    // latest generation's is. Both are shown, so that the two can be told apart.
    cards.best.lastChild.textContent = `${fmtNumber(current.best_score)} · ${fmtNumber(current.last_score)}`;
    cards.best.title = "Best: the highest validation mean of any generation's elite. Latest: the "
      + "last generation's elite, which Replay and the latest download use (each generation's "
      + "elite downloads from the elites table).";
    cards.test.lastChild.textContent = fmtNumber(current.test_score);
    if (progressTimer === null && contract.active.includes(current.status)) checkProgress();
    if (!contract.active.includes(current.status)) budgetBox.textContent = budgetText(current, null);
    warningsBox.replaceChildren(...current.warnings.map((w) => h("p", {}, w)));
    warningsBox.hidden = !current.warnings.length;
  }

  // Name, group, tags and notes are the run's own labels (PATCH); its config never changes.
  function openEdit() {
    const current = state.run;
    const field = (label, name, value, multiline = false) => h("label", { class: "field", dataset: { field: name } },
      label, multiline ? h("textarea", { name, rows: 3 }, value) : h("input", { name, value }),
      h("small", { class: "field-error", role: "alert" }));
    const form = h("form", { id: "run-edit-form", onsubmit: async (e) => {
      e.preventDefault();
      const values = Object.fromEntries(new FormData(form).entries());
      const changes = { name: values.name.trim(), group: values.group.trim() || null,
        tags: values.tags.split(",").map((t) => t.trim()).filter(Boolean), notes: values.notes };
      message.replaceChildren();
      try {
        onRun(await api.updateRun(state.runId, changes));
        editBox.replaceChildren();
      } catch (error) {
        // Beside the field it names (as the new-run form does); the rest in the banner.
        const rest = error.detail ? showErrors(form, error.detail) : [error];
        if (rest.length) message.append(errorBox(rest.map((d) => (d.field ? `${d.field}: ${d.message}` : String(d.message || d))).join("; ")));
      }
    } },
    field("name ", "name", current.name), field("group ", "group", current.group || ""),
    field("tags (comma-separated) ", "tags", current.tags.join(", ")),
    field("notes ", "notes", current.notes, true),
    h("button", { type: "submit", id: "run-edit-save" }, "Save"), " ",
    h("button", { type: "button", onclick: () => editBox.replaceChildren() }, "Cancel"));
    editBox.replaceChildren(form);
  }

  async function remove() {
    const current = state.run;
    const what = `Delete run #${current.id} “${current.name}” and its ${current.generations_done} stored generations? This cannot be undone.`;
    if (!window.confirm(what)) return;
    message.replaceChildren();
    try {
      await api.deleteRun(state.runId);
      location.hash = "#/runs";
    } catch (error) { message.append(errorBox(error)); }
  }

  let stallTimer = null;
  async function checkStall() {
    clearTimeout(stallTimer);
    if (contract.finished.includes(state.run.status)) { stallBox.replaceChildren(); return; }
    try {
      const entry = ((await api.queue()).runs || []).find((r) => r.run_id === state.runId);
      stallBox.replaceChildren(entry && entry.stalled ? h("p", { class: "error" },
        h("strong", {}, "Stalled: "), `${entry.reason}. Last progress ${fmtAge(entry.last_progress_at)} ago.`) : "");
    } catch { /* the next check tries again */ }
    stallTimer = setTimeout(checkStall, STALL_CHECK_MS);
  }

  let progressTimer = null;
  async function checkProgress() {
    clearTimeout(progressTimer);
    progressTimer = null;
    if (!contract.active.includes(state.run.status)) {
      progressBox.replaceChildren();
      budgetBox.textContent = budgetText(state.run, null);
      return;
    }
    try {
      const p = await api.runProgress(state.runId);
      progressBox.textContent = progressText(p);
      budgetBox.textContent = budgetText(state.run, p);
      // Frames still playing are not in frames_total until their generation is stored:
      // the first Atari generation would otherwise show 0 for hours.
      cards.frames.lastChild.textContent = fmtFrames(state.run.frames_total)
        + (p.phase && p.frames ? ` + ${fmtFrames(p.frames)} playing` : "");
    } catch { /* the next check tries again */ }
    progressTimer = setTimeout(checkProgress, PROGRESS_MS);
  }

  const method = `${run.algorithm.toUpperCase()} · ${run.encoding === "hyper" ? "HNE" : "DNE"}`;
  const element = h("div", {},
    h("div", { class: "page-head" },
      h("h1", {}, title, h("span", { class: "muted" }, `#${run.id}`), " ", status), controls),
    editBox,
    h("p", { class: "muted" }, `${run.env_id} · ${method} · seed ${run.seed}`,
      run.group ? [" · group ", h("a", { href: `#/runs?group=${encodeURIComponent(run.group)}` }, run.group)] : "",
      run.repeat_of ? [" · ", h("span", { id: "repeat-of", title: "A run is deterministic: this one's results are that run's again, and compare counts them once" },
        "repeat of ", h("a", { href: `#/runs/${run.repeat_of}` }, `#${run.repeat_of}`), " (the same config and seed)")] : ""),
    tagsBox,
    notesBox,
    message,
    progressBox,
    budgetBox,
    stallBox,
    run.error ? h("details", { class: "error", open: true }, h("summary", {}, "The run failed"), h("pre", {}, run.error)) : "",
    h("div", { class: "cards" }, cards.gens, cards.frames, cards.best, cards.test,
      card("genome / policy parameters", `${run.genome_size.toLocaleString()} / ${run.policy_params.toLocaleString()} (${fmtCompression(run)})`, "card-params")),
    run.chunk_space ? h("p", { id: "chunk-space", class: "muted" }, run.chunk_space.text) : "",
    warningsBox);
  return { element, draw, checkStall, checkProgress,
    close: () => { clearTimeout(stallTimer); clearTimeout(progressTimer); } };
}
