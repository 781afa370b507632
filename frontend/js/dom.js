// Small DOM and formatting helpers shared by the pages.

export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key.startsWith("on") && typeof value === "function") el.addEventListener(key.slice(2), value);
    else if (key === "class") el.className = value;
    else if (key === "dataset") Object.assign(el.dataset, value);
    else if (value === true) el.setAttribute(key, "");
    else el.setAttribute(key, value);
  }
  for (const child of children.flat(Infinity)) {
    if (child === undefined || child === null || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return el;
}

export function clear(el) {
  while (el.firstChild) el.removeChild(el.firstChild);
  return el;
}

export function fmtNumber(value, digits = 1) {
  if (value === null || value === undefined || Number.isNaN(value)) return "–";
  const text = Number(value).toLocaleString(undefined, { maximumFractionDigits: digits });
  return /^-0([.,]0*)?$/.test(text) ? "0" : text; // -0.004 rounds to 0, not "-0"
}

export function fmtFrames(value) {
  if (!value) return "0";
  if (value >= 1e9) return `${(value / 1e9).toFixed(2)}B`;
  if (value >= 1e6) return `${(value / 1e6).toFixed(2)}M`;
  if (value >= 1e3) return `${(value / 1e3).toFixed(1)}k`;
  return String(value);
}

// A run's genome against the policy it generates: "4.7× smaller" (HNE), "1×" (DNE).
export function fmtCompression(run) {
  const ratio = run.compression;
  if (!ratio) return "–";
  if (ratio >= 1) return `${fmtNumber(ratio)}× smaller`;
  return `${fmtNumber(1 / ratio)}× larger`;
}

export function fmtDuration(seconds) {
  if (seconds === null || seconds === undefined) return "–";
  if (seconds < 90) return `${Math.round(seconds)} s`;
  if (seconds < 5400) return `${Math.round(seconds / 60)} min`;
  if (seconds < 172800) return `${(seconds / 3600).toFixed(1)} h`;
  return `${(seconds / 86400).toFixed(1)} d`;
}

export function fmtAge(iso) {
  if (!iso) return "–";
  return fmtDuration(Math.max(0, (Date.now() - Date.parse(iso)) / 1000));
}

export function statusBadge(status) {
  return h("span", { class: `badge status-${status}` }, status);
}

export function errorBox(error) {
  return h("div", { class: "error", role: "alert" }, error && error.message ? error.message : String(error));
}

// Draw a figure into a container; later draws of the same container replace it.
export function plot(el, figure) {
  return window.Plotly.react(el, figure.data, figure.layout,
    { responsive: true, displaylogo: false });
}
