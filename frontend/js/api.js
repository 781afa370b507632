// The one module that knows the API's URLs. Every call returns parsed JSON or throws an
// ApiError whose `detail` is the API's list of {field, message, type}.

const BASE = "/api/v1";
const TOKEN_KEY = "hne-token";

export class ApiError extends Error {
  constructor(status, detail) {
    const list = Array.isArray(detail) ? detail : [{ field: "request", message: String(detail) }];
    super(list.map((d) => `${d.field}: ${d.message}`).join("; "));
    this.status = status;
    this.detail = list;
  }
}

export function token() {
  return localStorage.getItem(TOKEN_KEY) || "";
}

export function setToken(value) {
  if (value) localStorage.setItem(TOKEN_KEY, value);
  else localStorage.removeItem(TOKEN_KEY);
}

function query(params) {
  const entries = Object.entries(params || {}).filter(([, v]) => v !== undefined && v !== null && v !== "");
  return entries.length ? "?" + new URLSearchParams(entries).toString() : "";
}

async function request(method, path, body) {
  const headers = { Accept: "application/json" };
  if (token()) headers.Authorization = `Bearer ${token()}`;
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const response = await fetch(BASE + path, {
    method, headers, body: body === undefined ? undefined : JSON.stringify(body),
  });
  if (response.status === 204) return null;
  const text = await response.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch { data = text; }
  if (!response.ok) throw new ApiError(response.status, data && data.detail ? data.detail : text);
  return data;
}

const get = (path, params) => request("GET", path + query(params));

// What the API says of itself that pages would otherwise retype (GET /contracts: statuses,
// the state machine's moves, sort keys, the stream's fields): learned once, before the first
// page is drawn (app.js), and read synchronously after that.
export const contract = {};
let learning = null;
export function learnContracts() {
  learning ??= get("/contracts").then((body) => Object.assign(contract, body))
    .catch((error) => { learning = null; throw error; });
  return learning;
}
const post = (path, body) => request("POST", path, body ?? {});

export const urls = {
  elite: (runId, generation) => `${BASE}/runs/${runId}/elites/${generation}`,
  weights: (runId, generation) => `${BASE}/runs/${runId}/elites/${generation}/weights.safetensors`,
  csv: (runId) => `${BASE}/runs/${runId}/generations.csv`,
  docs: () => "/docs",
};

export const api = {
  health: () => get("/health"),
  presets: () => get("/presets"),
  environments: () => get("/environments"),
  configSchema: () => get("/schema/config"),
  queue: () => get("/queue"),

  listRuns: (params) => get("/runs", params),
  getRun: (id) => get(`/runs/${id}`),
  runProgress: (id) => get(`/runs/${id}/progress`),
  runLog: (id, limit) => get(`/runs/${id}/log`, { limit }),
  createRun: (body) => post("/runs", body),
  checkRun: (body) => post("/runs-check", body),
  cancelRun: (id) => post(`/runs/${id}/cancel`),
  pauseRun: (id) => post(`/runs/${id}/pause`),
  resumeRun: (id) => post(`/runs/${id}/resume`),
  cloneRun: (id) => post(`/runs/${id}/clone`),
  updateRun: (id, changes) => request("PATCH", `/runs/${id}`, changes),
  deleteRun: (id) => request("DELETE", `/runs/${id}`),

  generations: (id, { since, fields, maxPoints } = {}) =>
    get(`/runs/${id}/generations`, { since, fields: fields && fields.join(","), max_points: maxPoints }),
  weightStats: (id, generation) => get(`/runs/${id}/weight-stats`, { generation }),
  elites: (id) => get(`/runs/${id}/elites`),
  elite: (id, generation) => get(`/runs/${id}/elites/${generation}`),

  listSweeps: (params) => get("/sweeps", params),
  getSweep: (id) => get(`/sweeps/${id}`),
  createSweep: (body) => post("/sweeps", body),
  checkSweep: (body) => post("/sweeps-check", body),
  controlSweep: (id, action) => post(`/sweeps/${id}/${action}`), // cancel, pause or resume

  lineage: (id, generation) => get(`/runs/${id}/lineage`, { generation }),
  family: (id, generation, elite) => get(`/runs/${id}/generations/${generation}/family`, { elite }),

  compare: (body) => post("/compare", body),
  createTest: (id, body) => post(`/runs/${id}/tests`, body),
  tests: (id) => get(`/runs/${id}/tests`),
  // A test of an elite polled until it has completed or failed (it is played as a replay).
  finishedTest: async (id, testId, everyMs = 500) => {
    for (;;) {
      const test = await get(`/runs/${id}/tests/${testId}`);
      if (contract.replay_finished.includes(test.status)) return test;
      await new Promise((resolve) => setTimeout(resolve, everyMs));
    }
  },
  createReplay: (body) => post("/replays", body),
  getReplay: (id) => get(`/replays/${id}`),
  // A replay polled until it has completed or failed (a worker plays it in the background).
  finishedReplay: async (id, everyMs = 500) => {
    for (;;) {
      const replay = await get(`/replays/${id}`);
      if (contract.replay_finished.includes(replay.status)) return replay;
      await new Promise((resolve) => setTimeout(resolve, everyMs));
    }
  },
};

// Live updates. Server-sent events where the browser can open them; where it cannot (a proxy
// that buffers, or a server that needs a token even for reads, which EventSource cannot send)
// the same handlers are fed by polling, so a page never silently stops updating.
const POLL_MS = 2000;

// An EventSource on `path` with a JSON listener per event name; when it cannot be opened, or
// the server closes it for good, `fallback()` (polling) takes over. Returns a close function.
function eventStream(path, listeners, fallback) {
  let closed = false;
  let source = null;
  const close = () => { closed = true; source?.close(); };
  if (token() || !("EventSource" in window)) {
    fallback();
    return close;
  }
  source = new EventSource(BASE + path);
  for (const [name, listener] of Object.entries(listeners)) {
    source.addEventListener(name, (e) => listener(JSON.parse(e.data), close));
  }
  source.onerror = () => {
    if (source && source.readyState === EventSource.CLOSED && !closed) { source = null; fallback(); }
  };
  return close;
}

export function runEvents(id, since, handlers) {
  let closed = false;
  let last = since;
  let timer = null;
  const onGeneration = (g) => { last = Math.max(last, g.index); handlers.generation?.(g); };
  const poll = async () => {
    if (closed) return;
    try {
      const page = await api.generations(id, { since: last });
      page.items.forEach(onGeneration);
      const run = await api.getRun(id);
      handlers.status?.({ id, status: run.status });
      if (contract.finished.includes(run.status)) { handlers.end?.(run); return; }
    } catch (error) { handlers.error?.(error); }
    timer = setTimeout(poll, POLL_MS);
  };
  const closeStream = eventStream(`/runs/${id}/events?since=${since}`, {
    generation: onGeneration,
    status: (data) => handlers.status?.(data),
    end: (data, close) => { close(); handlers.end?.(data); },
  }, poll);
  return () => { closed = true; closeStream(); clearTimeout(timer); };
}

export function runListEvents(handlers) {
  let closed = false;
  let timer = null;
  const poll = () => {
    if (closed) return;
    timer = setTimeout(() => { handlers.refresh?.(); poll(); }, POLL_MS * 2);
  };
  // 'ready' comes once the stream follows every change: whatever changed before it (after a
  // page read the list, before the stream was open) only a read after it can show.
  const closeStream = eventStream("/runs-events", {
    ready: (data) => handlers.ready?.(data),
    run: (data) => handlers.run?.(data),
    deleted: (data) => handlers.deleted?.(data),
  }, poll);
  return () => { closed = true; closeStream(); clearTimeout(timer); };
}
