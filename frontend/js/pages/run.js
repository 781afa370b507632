// Run detail: curves that grow live (SSE + Plotly.extendTraces), the population's spread,
// weight statistics with the direct-init overlay, HNE scales and sizes, timing, the config,
// elites to download, replays, and the run's controls.
import { api, runEvents, urls } from "../api.js";
import {
  extension, fitnessFan, framesSplit, layerScales, learningCurve, parameterCounts, timingBreakdown,
  weightHistogram, weightsOverTime,
} from "../charts.js";
import { clear, errorBox, fmtAge, fmtCompression, fmtFrames, fmtNumber, h, plot, statusBadge } from "../dom.js";

const CURVE_POINTS = 1000; // the API thins long runs to this many generations
const FIELDS = ["index", "frames_total", "frames_evaluation", "frames_validation", "fitness_max", "fitness_mean", "fitness_median",
  "elite_validation_mean", "elite_validation_std", "evaluation_wall_s", "validation_wall_s",
  "decode_wall_s", "summary", "layer_scales", "created_at"];
const FINISHED = ["completed", "failed", "cancelled"];
const STALL_CHECK_MS = 10000;
const ELITES_SHOWN = 25;

function flatten(config, prefix = "") {
  return Object.entries(config).flatMap(([key, value]) =>
    value && typeof value === "object" && !Array.isArray(value) && Object.keys(value).length
      ? flatten(value, `${prefix}${key}.`)
      : [[`${prefix}${key}`, Array.isArray(value) ? value.join(", ") : JSON.stringify(value)]]);
}

function card(title, value, id) {
  return h("div", { class: "card" }, h("div", { class: "card-title" }, title),
    h("div", { class: "card-value", id }, value));
}

export async function runPage(view, runId) {
  // Both at once: a long run's generations are the slow part of opening its page.
  const [loaded, page] = await Promise.all([api.getRun(runId),
    api.generations(runId, { fields: FIELDS, maxPoints: CURVE_POINTS })]);
  let run = loaded;
  const generations = page.items;
  const start = Date.parse(run.started_at || run.created_at);
  let xMode = "frames";
  let logY = false;

  // -- head and controls ---------------------------------------------------------------
  const status = h("span", { id: "run-status" });
  // A run that stores nothing for longer than its work should take (judged by the API from
  // the database and the queue: GET /queue, "runs") says so here, with the reason.
  const stallBox = h("div", { id: "run-stall" });
  let stallTimer = null;
  async function checkStall() {
    clearTimeout(stallTimer);
    if (FINISHED.includes(run.status)) { stallBox.replaceChildren(); return; }
    try {
      const entry = ((await api.queue()).runs || []).find((r) => r.run_id === runId);
      stallBox.replaceChildren(entry && entry.stalled ? h("p", { class: "error" },
        h("strong", {}, "Stalled: "), `${entry.reason}. Last progress ${fmtAge(entry.last_progress_at)} ago.`) : "");
    } catch { /* the next check tries again */ }
    stallTimer = setTimeout(checkStall, STALL_CHECK_MS);
  }
  const controls = h("div", { class: "controls" });
  const message = h("div", { class: "form-message" });
  const act = (label, call, id) => h("button", { type: "button", id, onclick: async () => {
    message.replaceChildren();
    try {
      const result = await call();
      if (result && result.id && result.id !== runId) { location.hash = `#/runs/${result.id}`; return; }
      run = result || await api.getRun(runId);
      drawHead();
    } catch (error) { message.append(errorBox(error)); }
  } }, label);
  function drawHead() {
    clear(status).append(statusBadge(run.pause_requested && run.status === "running" ? "pausing" : run.status));
    clear(controls).append(
      ["queued", "running"].includes(run.status) && !run.pause_requested ? act("Pause", () => api.pauseRun(runId), "pause") : "",
      run.status === "paused" ? act("Resume", () => api.resumeRun(runId), "resume") : "",
      ["queued", "running", "paused"].includes(run.status) ? act("Cancel", () => api.cancelRun(runId), "cancel") : "",
      act("Clone", () => api.cloneRun(runId), "clone"),
      h("a", { class: "button", href: `#/new?from=${runId}` }, "Edit as new"),
      h("a", { class: "button", href: urls.csv(runId), download: `run-${runId}-generations.csv` }, "CSV"));
    document.getElementById("card-gens").textContent = run.generations_done;
    document.getElementById("card-frames").textContent = fmtFrames(run.frames_total);
    document.getElementById("card-best").textContent = fmtNumber(run.best_score);
    document.getElementById("card-test").textContent = fmtNumber(run.test_score);
    warningsBox.replaceChildren(...run.warnings.map((w) => h("p", {}, w)));
    warningsBox.hidden = !run.warnings.length;
    drawProbe();
  }
  const warningsBox = h("div", { class: "warning", id: "run-warnings" });
  const method = `${run.algorithm.toUpperCase()} · ${run.encoding === "hyper" ? "HNE" : "DNE"}`;
  view.append(
    h("div", { class: "page-head" },
      h("h1", {}, `${run.name} `, h("span", { class: "muted" }, `#${run.id}`), " ", status), controls),
    h("p", { class: "muted" }, `${run.env_id} · ${method} · seed ${run.seed}`,
      run.group ? [" · group ", h("a", { href: `#/runs?group=${encodeURIComponent(run.group)}` }, run.group)] : ""),
    message,
    stallBox,
    run.error ? h("details", { class: "error", open: true }, h("summary", {}, "The run failed"), h("pre", {}, run.error)) : "",
    h("div", { class: "cards" },
      card("generations", run.generations_done, "card-gens"), card("frames", fmtFrames(run.frames_total), "card-frames"),
      card("best elite", fmtNumber(run.best_score), "card-best"), card("test score", fmtNumber(run.test_score), "card-test"),
      card("genome / policy parameters", `${run.genome_size.toLocaleString()} / ${run.policy_params.toLocaleString()} (${fmtCompression(run)})`, "card-params")),
    warningsBox);
  // What generation 0's policies do with their inputs (probed when the run starts; the
  // figures that showed relu hypernetworks' Nature-DQNs press one button whatever the screen).
  const probeBox = h("section", { id: "initial-policies" });
  view.append(probeBox);
  function drawProbe() {
    const probe = run.initial_policies;
    if (!probe) {
      probeBox.replaceChildren(h("h2", {}, "Initial policies"), h("p", { class: "muted" },
        FINISHED.includes(run.status) ? "Not probed: the run started before probing existed."
          : "Probed when the run starts."));
      return;
    }
    const actions = probe.single_action === null ? "Continuous actions: no single-action count."
      : `${probe.single_action} of ${probe.policies} pick the same action on every observation `
        + `(median ${fmtNumber(probe.distinct_actions)} distinct actions).`;
    probeBox.replaceChildren(h("h2", {}, "Initial policies"),
      h("p", { class: "muted" }, `The first ${probe.policies} policies of generation 0, each shown the same `
        + `${probe.observations} observations of random play. ${actions} Independently drawn weights `
        + `have chunks that correlate about 0; the direct init's pre-activations are about 0.3–1.`),
      h("table", { class: "probe" }, h("thead", {}, h("tr", {},
        ["layer", `chunk correlation (chunks of ${probe.chunk_size})`, "mean |pre-activation|"].map((t) => h("th", {}, t)))),
      h("tbody", {}, probe.layers.map((l) => h("tr", { dataset: { layer: l.name } }, h("td", {}, l.name),
        h("td", { class: "num" }, fmtNumber(l.chunk_correlation, 3)),
        h("td", { class: "num" }, fmtNumber(l.mean_abs_preactivation, 3)))))));
  }
  drawHead();

  // -- learning curve --------------------------------------------------------------------
  const curve = h("div", { class: "chart", id: "curve" });
  const fan = h("div", { class: "chart", id: "fan" });
  const xSelect = h("select", { id: "x-axis", onchange: () => { xMode = xSelect.value; redrawCurves(); } },
    [["frames", "frames"], ["generations", "generations"], ["wall", "wall time"]].map(([v, t]) => h("option", { value: v }, t)));
  const logBox = h("input", { type: "checkbox", id: "log-y", onchange: () => { logY = logBox.checked; redrawCurves(); } });
  const downsampled = page.downsampled ? h("small", { class: "muted" }, ` (${page.items.length} of ${page.total} generations shown)`) : "";
  view.append(h("section", {},
    h("div", { class: "chart-controls" }, h("label", {}, "x axis ", xSelect), " ",
      h("label", {}, logBox, " log y"), downsampled),
    h("div", { class: "grid-2" }, curve, fan)));
  function drawFan() {
    plot(fan, fitnessFan(generations, { x: xMode === "frames" ? "generations" : xMode, start }));
  }
  function redrawCurves() {
    plot(curve, learningCurve(generations, { x: xMode, logY, start }));
    drawFan();
  }
  // The reward curve first; the other charts follow in the next task, so a long run's page
  // shows its curve without waiting for 1,000-bar timing charts.
  // Each first draw stamps the page's clock on its chart (read by bench/bench_dashboard.py).
  const stamp = (el) => () => { el.dataset.drawnMs ??= String(Math.round(performance.now())); };
  if (generations.length) plot(curve, learningCurve(generations, { x: xMode, logY, start })).then(stamp(curve));
  else curve.append(h("p", { class: "muted", id: "no-generations" }, "No generation yet: the curve appears with the first one."));

  // -- timing, sizes, layer scales -----------------------------------------------------------
  const timing = h("div", { class: "chart", id: "timing" });
  const frames = h("div", { class: "chart", id: "frames-split" });
  const sizes = h("div", { class: "chart small", id: "sizes" });
  const scales = h("div", { class: "chart", id: "scales" });
  view.append(h("section", {}, h("div", { class: "grid-2" }, frames, timing),
    h("div", { class: "grid-2" }, sizes, run.encoding === "hyper" ? scales : h("p", { class: "muted" },
      "Layer scales apply to HNE runs (encoding 'hyper')."))));
  function drawSide() {
    if (!generations.length) return;
    plot(timing, timingBreakdown(generations)).then(stamp(timing));
    plot(frames, framesSplit(generations));
    if (run.encoding === "hyper") plot(scales, layerScales(generations));
  }
  await new Promise((resolve) => setTimeout(resolve, 0));
  if (generations.length) drawFan();
  plot(sizes, parameterCounts(run));
  drawSide();

  // -- live ---------------------------------------------------------------------------------
  const pending = [];
  let frame = null;
  function flush() {
    frame = null;
    const fresh = pending.splice(0);
    if (!fresh.length) return;
    const first = generations.length === 0;
    generations.push(...fresh);
    if (first) { document.getElementById("no-generations")?.remove(); redrawCurves(); drawSide(); return; }
    const curveNew = extension(learningCurve(fresh, { x: xMode, logY, start }));
    window.Plotly.extendTraces(curve, curveNew.update, curveNew.traces);
    const fanNew = extension(fitnessFan(fresh, { x: xMode === "frames" ? "generations" : xMode, start }));
    window.Plotly.extendTraces(fan, fanNew.update, fanNew.traces);
    const timingNew = extension(timingBreakdown(fresh));
    window.Plotly.extendTraces(timing, timingNew.update, timingNew.traces);
    const framesNew = extension(framesSplit(fresh));
    window.Plotly.extendTraces(frames, framesNew.update, framesNew.traces);
    if (run.encoding === "hyper") {
      const scalesNew = extension(layerScales(fresh));
      if (scalesNew.traces.length === scales.data?.length) window.Plotly.extendTraces(scales, scalesNew.update, scalesNew.traces);
    }
    curve.dataset.points = String(generations.length);
  }
  curve.dataset.points = String(generations.length);
  const last = generations.length ? generations[generations.length - 1].index : -1;
  let refreshTimer = null;
  const refreshRun = () => {
    clearTimeout(refreshTimer);
    refreshTimer = setTimeout(async () => { try { run = await api.getRun(runId); drawHead(); } catch { /* next event */ } }, 300);
  };
  const close = FINISHED.includes(run.status) ? () => {} : runEvents(runId, last, {
    generation: (g) => { pending.push(g); frame ??= requestAnimationFrame(flush); refreshRun(); },
    status: () => refreshRun(),
    end: () => { refreshRun(); loadElites(); },
  });

  // -- weight statistics ---------------------------------------------------------------------
  const layerSelect = h("select", { id: "layer" });
  const genSelect = h("select", { id: "histogram-generation" });
  const overTime = h("div", { class: "chart", id: "weights-over-time" });
  const histogram = h("div", { class: "chart", id: "weights-histogram" });
  const weightsNote = h("p", { class: "muted" });
  view.append(h("section", { id: "weights" }, h("h2", {}, "Weight statistics of the elite"),
    h("div", { class: "chart-controls" }, h("label", {}, "layer ", layerSelect), " ",
      h("label", {}, "histogram at generation ", genSelect)), weightsNote,
    h("div", { class: "grid-2" }, overTime, histogram)));
  let stats = [];
  async function loadWeights() {
    try {
      stats = await api.weightStats(runId);
    } catch (error) { weightsNote.replaceChildren(errorBox(error)); return; }
    if (!stats.length) { weightsNote.textContent = "No weight statistics yet."; return; }
    const layers = [...new Set(stats.filter((s) => s.kind !== "direct_init").map((s) => `${s.kind}:${s.name}`))]
      .sort((a, b) => Number(b.startsWith("policy:")) - Number(a.startsWith("policy:"))); // policy layers first
    const generationsWithStats = [...new Set(stats.map((s) => s.generation))].sort((a, b) => a - b);
    const keepLayer = layerSelect.value;
    const keepGen = genSelect.value;
    clear(layerSelect).append(...layers.map((l) => h("option", { value: l }, l.replace(/^policy:/, ""))));
    clear(genSelect).append(...generationsWithStats.map((g) => h("option", { value: g }, g)));
    layerSelect.value = layers.includes(keepLayer) ? keepLayer : layers[0];
    genSelect.value = keepGen && generationsWithStats.includes(Number(keepGen)) ? keepGen
      : String(generationsWithStats[generationsWithStats.length - 1]);
    weightsNote.textContent = "The histogram overlays the direct encoding's initial distribution of the same layer "
      + "(DNE init) on the weights this run's elite has at that generation.";
    drawWeights();
  }
  function drawWeights() {
    const [kind, name] = layerSelect.value.split(/:(.*)/s);
    plot(overTime, weightsOverTime(stats, name, kind));
    const generation = Number(genSelect.value);
    const stat = stats.find((s) => s.kind === kind && s.name === name && s.generation === generation);
    const reference = kind === "policy" ? stats.find((s) => s.kind === "direct_init" && s.name === name) : null;
    if (stat) plot(histogram, weightHistogram(stat.stats, reference ? reference.stats : null, generation));
  }
  layerSelect.addEventListener("change", drawWeights);
  genSelect.addEventListener("change", drawWeights);

  // -- elites and replay -----------------------------------------------------------------------
  const elitesBody = h("tbody");
  const replayBox = h("div", { id: "replay" });
  const episodes = h("input", { type: "number", id: "replay-episodes", min: 1, value: 5, size: 4 });
  const replayButton = h("button", { type: "button", id: "replay-button", onclick: () => replay() }, "Replay latest elite");
  view.append(h("section", { id: "elites" }, h("h2", {}, "Elites"),
    h("p", { class: "muted", id: "elite-sizes" }, "A genome JSON is the elite's seed list with its config: it decodes to "
      + `${run.genome_size.toLocaleString()} genome parameters, which generate the ${run.policy_params.toLocaleString()}`
      + ` weights of the policy (${fmtCompression(run)}); "weights" downloads those as safetensors.`),
    h("div", { class: "chart-controls" }, replayButton, " ", h("label", {}, "episodes ", episodes)), replayBox,
    h("table", { class: "elites" }, h("thead", {}, h("tr", {},
      ["generation", "validation mean", "± std", "genome (mutations)", "download"].map((t) => h("th", {}, t)))), elitesBody)));
  async function loadElites() {
    try {
      const elites = await api.elites(runId);
      clear(elitesBody).append(...elites.slice(-ELITES_SHOWN).reverse().map((e) => h("tr", { dataset: { generation: e.generation } },
        h("td", {}, e.generation), h("td", { class: "num" }, fmtNumber(e.validation_mean, 2)),
        h("td", { class: "num" }, fmtNumber(e.validation_std, 2)), h("td", { class: "num" }, e.genome_length),
        h("td", {}, h("a", { href: urls.elite(runId, e.generation), download: `run-${runId}-gen-${e.generation}-elite.json`,
          class: "download-json" }, "genome JSON"), " · ",
        h("a", { href: urls.weights(runId, e.generation), download: `run-${runId}-gen-${e.generation}.safetensors` }, "weights"),
        " · ", h("button", { type: "button", class: "link", onclick: () => replay(e.generation) }, "replay")))));
      replayButton.disabled = !elites.length;
      if (!elites.length) elitesBody.append(h("tr", {}, h("td", { colspan: 5, class: "muted" }, "No elite yet.")));
    } catch (error) { replayBox.replaceChildren(errorBox(error)); }
  }
  async function replay(generation) {
    replayBox.replaceChildren(h("p", { class: "muted" }, "Replay queued: a worker decodes the elite and plays it…"));
    try {
      let done = await api.createReplay({ run_id: runId, generation: generation ?? null, episodes: Number(episodes.value) || 5 });
      while (!["completed", "failed"].includes(done.status)) {
        await new Promise((r) => setTimeout(r, 500));
        done = await api.getReplay(done.id);
      }
      if (done.status === "failed") { replayBox.replaceChildren(errorBox(done.error)); return; }
      const same = done.matches_recorded === null ? "" : done.matches_recorded
        ? "identical to the recorded validation returns" : "DIFFERENT from the recorded returns";
      replayBox.replaceChildren(h("div", { class: "replay-result" },
        done.video_url ? h("img", { src: done.video_url, alt: "the first replayed episode", class: "replay-video" }) : "",
        h("div", {}, h("p", {}, `Mean return ${fmtNumber(done.mean_return, 2)} over ${done.returns.length} episodes`,
          same ? ` — ${same}.` : "."),
        h("p", { class: "muted returns" }, done.returns.map((r) => fmtNumber(r, 2)).join(", ")))));
    } catch (error) { replayBox.replaceChildren(errorBox(error)); }
  }

  // -- hyperparameters ---------------------------------------------------------------------------
  view.append(h("section", {}, h("details", { id: "config" }, h("summary", {}, "Hyperparameters"),
    h("table", { class: "config" }, h("tbody", {}, flatten(run.config).map(([k, v]) => h("tr", {}, h("th", {}, k), h("td", {}, v))))))));

  await Promise.all([loadElites(), loadWeights()]);
  checkStall();
  return () => { close(); clearTimeout(refreshTimer); clearTimeout(stallTimer); if (frame) cancelAnimationFrame(frame); };
}
