// The REST API (api/openapi.json), same origin: POST JSON, problems as ApiError.

// An RFC 9457 problem from the server (or a transport failure dressed as one).
export class ApiError extends Error {
  constructor(problem) {
    super(problem.detail || problem.title || "request failed");
    this.problem = problem;
  }
}

// The server's bearer token, when it needs one (--auth-token-file): given in
// the page's address as #token=… (a fragment never reaches the server or its
// log), kept for this tab in sessionStorage, and taken out of the address.
const TOKEN_KEY = "formation-token";

export function accessToken(loc = window.location, storage = window.sessionStorage) {
  const match = /(?:^#|&)token=([^&]*)/.exec(loc.hash || "");
  if (match) {
    storage.setItem(TOKEN_KEY, decodeURIComponent(match[1]));
    if (window.history?.replaceState) window.history.replaceState(null, "", loc.pathname + loc.search);
  }
  return storage.getItem(TOKEN_KEY);
}

function authHeaders() {
  const token = accessToken();
  return token ? { Authorization: `Bearer ${token}` } : {};
}

export const post = (path, body) => call("POST", path, body);
export const get = (path) => call("GET", path);
export const remove = (path) => call("DELETE", path);

// queued: a 202 is the answer asked for (a sweep's), not a run still computing.
async function call(method, path, body, { queued = false } = {}) {
  let response;
  try {
    const headers = { Accept: "application/json", ...authHeaders() };
    if (body !== undefined) headers["Content-Type"] = "application/json";
    response = await fetch(path, {
      method,
      headers,
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (e) {
    throw new ApiError({ title: "Server unreachable", detail: `${path}: ${e.message}`, status: 0 });
  }
  const text = await response.text();
  let parsed = null;
  try {
    parsed = text ? JSON.parse(text) : null;
  } catch {
    parsed = null;
  }
  if (!response.ok) {
    const problem = parsed && typeof parsed === "object" ? parsed
      : { title: response.statusText, detail: text.slice(0, 300) };
    if (response.status === 401) {
      problem.detail = `${problem.detail || "unauthorized"}: open the page as /#token=<the server's token>`;
    }
    throw new ApiError({ status: response.status, ...problem });
  }
  if (response.status === 202 && !queued) {
    // a simulation still computing: not used by the viewer, which streams
    throw new ApiError({ title: "Still running", detail: `${path} answered 202`, status: 202 });
  }
  return parsed;
}

export const createTransform = (spec) => post("/api/v1/transforms", spec);
export const createStabilizer = (request) => post("/api/v1/stabilizers", request);
export const createFormation = (spec) => post("/api/v1/formations", spec);
// A sweep (202: queued), its progress and aggregate, its runs, its cancellation.
export const startSweep = (request) => call("POST", "/api/v1/sweeps", request, { queued: true });
export const sweep = (id) => get(`/api/v1/sweeps/${encodeURIComponent(id)}`);
export const sweepRuns = (id, after = -1) =>
  get(`/api/v1/sweeps/${encodeURIComponent(id)}/runs?limit=500&after=${after}`);
export const cancelSweep = (id) => remove(`/api/v1/sweeps/${encodeURIComponent(id)}`);
// ‖e^{Ft}‖₂ of a stored stabilizer's loop over the default grid.
export const transientCurve = (id) => get(`/api/v1/stabilizers/${encodeURIComponent(id)}/transient`);

// Prefixes the pointers of a problem answered to a sub-request so that they
// point into the viewer's whole request (e.g. "/n" of a transform → "/transform/n").
export function rebase(problem, prefix) {
  if (!problem.errors) return problem;
  return { ...problem, errors: problem.errors.map((e) => ({ ...e, pointer: prefix + (e.pointer || "") })) };
}
