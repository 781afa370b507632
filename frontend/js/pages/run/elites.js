// The run's elites, newest first, with their downloads (seed-list JSON, safetensors weights),
// replay (a worker decodes an elite, plays it and renders its first episode) and test (any
// generation's elite on fresh seeds that chose nothing: the unbiased score its validation is not).
import { api, urls } from "../../api.js";
import { clear, errorBox, fmtCompression, fmtNumber, h } from "../../dom.js";

const ELITES_SHOWN = 25;  // the newest; "show all" lists every generation's (a long run has thousands)

export function elitesSection(state) {
  const { run, runId } = state;
  const body = h("tbody");
  const replayBox = h("div", { id: "replay" });
  const episodes = h("input", { type: "number", id: "replay-episodes", min: 1, value: 5, size: 4 });
  const replayButton = h("button", { type: "button", id: "replay-button", onclick: () => replay() }, "Replay latest elite");
  const testBox = h("div", { id: "elite-test" });
  const testEpisodes = h("input", { type: "number", id: "test-episodes", min: 1, value: 30, size: 4 });
  let elites = [];
  let showAll = false;
  const more = h("button", { type: "button", class: "link", id: "elites-more", hidden: true,
    onclick: () => { showAll = !showAll; render(); } });
  const element = h("section", { id: "elites" }, h("h2", {}, "Elites"),
    h("p", { class: "muted", id: "elite-sizes" }, "A genome JSON is the elite's seed list with its config: it decodes to "
      + `${run.genome_size.toLocaleString()} genome parameters, which generate the ${run.policy_params.toLocaleString()}`
      + ` weights of the policy (${fmtCompression(run)}); "weights" downloads those as safetensors.`),
    h("div", { class: "chart-controls" }, replayButton, " ", h("label", {}, "episodes ", episodes), " ",
      h("label", { title: "A test plays the elite on seeds that none of the episodes that chose it used" }, "test episodes ", testEpisodes)),
    replayBox, testBox,
    h("table", { class: "elites" }, h("thead", {}, h("tr", {},
      ["generation", "validation mean", "± std", "genome (mutations)", "download"].map((t) => h("th", {}, t)))), body),
    more);

  const row = (e) => h("tr", { dataset: { generation: e.generation } },
    h("td", {}, e.generation), h("td", { class: "num" }, fmtNumber(e.validation_mean, 2)),
    h("td", { class: "num" }, fmtNumber(e.validation_std, 2)), h("td", { class: "num" }, e.genome_length),
    h("td", {}, h("a", { href: urls.elite(runId, e.generation), download: `run-${runId}-gen-${e.generation}-elite.json`,
      class: "download-json" }, "genome JSON"), " · ",
    h("a", { href: urls.weights(runId, e.generation), download: `run-${runId}-gen-${e.generation}.safetensors` }, "weights"),
    " · ", h("button", { type: "button", class: "link", onclick: () => replay(e.generation) }, "replay"),
    " · ", h("button", { type: "button", class: "link test-elite", onclick: () => test(e.generation) }, "test")));
  function render() {
    clear(body).append(...(showAll ? elites : elites.slice(-ELITES_SHOWN)).slice().reverse().map(row));
    if (!elites.length) body.append(h("tr", {}, h("td", { colspan: 5, class: "muted" }, "No elite yet.")));
    more.hidden = elites.length <= ELITES_SHOWN;
    more.textContent = showAll ? `Show the newest ${ELITES_SHOWN} only`
      : `Show all ${elites.length.toLocaleString()} elites (the newest ${ELITES_SHOWN} are shown)`;
  }
  async function load() {
    try {
      elites = await api.elites(runId);
      replayButton.disabled = !elites.length;
      render();
    } catch (error) { replayBox.replaceChildren(errorBox(error)); }
  }
  async function replay(generation) {
    replayBox.replaceChildren(h("p", { class: "muted" }, "Replay queued: a worker decodes the elite and plays it…"));
    try {
      const queued = await api.createReplay({ run_id: runId, generation: generation ?? null, episodes: Number(episodes.value) || 5 });
      const done = await api.finishedReplay(queued.id);
      if (done.status === "failed") { replayBox.replaceChildren(errorBox(done.error)); return; }
      const same = done.matches_recorded === null ? "" : done.matches_recorded
        ? "identical to the recorded validation returns" : "DIFFERENT from the recorded returns";
      replayBox.replaceChildren(h("div", { class: "replay-result" },
        done.video_url ? h("img", { src: done.video_url, alt: "the first replayed episode", class: "replay-video" }) : "",
        h("div", {}, h("p", {}, done.generation === null ? "" : `Elite of generation ${done.generation}: `,
          `mean return ${fmtNumber(done.mean_return, 2)} over ${done.returns.length} episodes`,
          same ? ` — ${same}.` : "."),
        h("p", { class: "muted returns" }, done.returns.map((r) => fmtNumber(r, 2)).join(", ")))));
    } catch (error) { replayBox.replaceChildren(errorBox(error)); }
  }
  async function test(generation) {
    testBox.replaceChildren(h("p", { class: "muted" }, `Test of generation ${generation}'s elite queued: a worker plays it on fresh seeds…`));
    try {
      const asked = await api.createTest(runId, { generation, episodes: Number(testEpisodes.value) || 30 });
      const done = await api.finishedTest(runId, asked.id);
      if (done.status === "failed") { testBox.replaceChildren(errorBox(done.error)); return; }
      testBox.replaceChildren(h("p", { class: "test-result" }, `Test of generation ${done.generation}'s elite: mean return `
        + `${fmtNumber(done.mean, 2)} over ${done.episodes} fresh episodes; its validation mean ${fmtNumber(done.validation_mean, 2)} `
        + "was measured on the episodes that chose it, and so is biased upwards."));
    } catch (error) { testBox.replaceChildren(errorBox(error)); }
  }
  return { element, load };
}
