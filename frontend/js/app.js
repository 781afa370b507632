// The dashboard's router: #/runs, #/new, #/runs/<id>, #/sweeps, #/sweeps/<id>, #/compare?...,
// #/summary, #/workers.
import { learnContracts, setToken, token } from "./api.js";
import { clear, h } from "./dom.js";
import { comparePage } from "./pages/compare.js";
import { newRunPage } from "./pages/new_run.js";
import { runPage } from "./pages/run.js";
import { runsPage } from "./pages/runs.js";
import { summaryPage } from "./pages/summary.js";
import { sweepPage, sweepsPage } from "./pages/sweeps.js";
import { workersPage } from "./pages/workers.js";

const view = document.getElementById("view");
let leave = null; // the current page's cleanup (closes its event streams and timers)

function parse(hash) {
  const [path, search = ""] = (hash.replace(/^#/, "") || "/runs").split("?");
  return { parts: path.split("/").filter(Boolean), params: new URLSearchParams(search) };
}

async function route() {
  if (leave) { leave(); leave = null; }
  const { parts, params } = parse(location.hash);
  clear(view);
  document.querySelectorAll("nav a").forEach((a) => {
    a.classList.toggle("active", a.dataset.page === (parts[0] || "runs"));
  });
  const pages = {
    runs: () => (parts[1] ? runPage(view, Number(parts[1])) : runsPage(view, params)),
    new: () => newRunPage(view, params),
    sweeps: () => (parts[1] ? sweepPage(view, Number(parts[1])) : sweepsPage(view)),
    compare: () => comparePage(view, params),
    summary: () => summaryPage(view, params),
    workers: () => workersPage(view),
  };
  const page = pages[parts[0]] || pages.runs;
  try {
    await learnContracts();
    leave = (await page()) || null;
  } catch (error) {
    view.append(h("div", { class: "error", role: "alert" }, `This page failed: ${error.message}`));
  }
}

document.getElementById("token").addEventListener("click", () => {
  const value = prompt("API token (HNE_API_TOKEN); empty to forget it", token());
  if (value !== null) { setToken(value.trim()); route(); }
});

window.addEventListener("hashchange", route);
route();
