// The dashboard talks only to the public REST API; anything it does, a script can do.

export class ApiError extends Error {
  constructor(status, detail) {
    super(detail);
    this.status = status;
  }
}

const TOKEN_KEY = "fieldant-token";

export function token() {
  return localStorage.getItem(TOKEN_KEY) || "";
}

export function setToken(value) {
  localStorage.setItem(TOKEN_KEY, value.trim());
}

/** Whether `value` opens the server's write endpoints (nothing is written). */
export async function tokenOpens(value) {
  const response = await fetch("/api/token", { headers: { Authorization: `Bearer ${value.trim()}` } });
  return response.ok;
}

const NO_TOKEN = "Changes need the server's API token: paste it in the box at the top right " +
  "(the server keeps it in data/api-token) and press Save.";

/** fetch JSON from /api; errors become ApiError with the API's own message. */
export async function api(path, { method = "GET", json, form } = {}) {
  const headers = {};
  if (token()) headers.Authorization = `Bearer ${token()}`;
  let body;
  if (json !== undefined) {
    headers["Content-Type"] = "application/json";
    body = JSON.stringify(json);
  } else if (form !== undefined) {
    body = form;
  }
  let response;
  try {
    response = await fetch(`/api${path}`, { method, headers, body });
  } catch (err) {
    throw new ApiError(0, `The FieldAnt server cannot be reached (${err.message}).`);
  }
  if (response.status === 204) return null;
  const text = await response.text();
  let data = null;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    data = { detail: text };
  }
  if (!response.ok) {
    let detail = (data && data.detail) || `The server could not do this (${response.statusText || response.status}).`;
    if (response.status === 401) detail = NO_TOKEN;
    if (response.status === 413) detail = `The file is too large for the server: ${detail}`;
    throw new ApiError(response.status, detail);
  }
  return data;
}

/** Show an error (or clear it) in the element next to what caused it. */
export function say(element, error) {
  element.textContent = error ? (error.message || String(error)) : "";
}

/** Every item of a paged list (`{items, next}`), following `next` up to `maxPages` pages. */
export async function listAll(path, { maxPages = 20 } = {}) {
  const sep = path.includes("?") ? "&" : "?";
  let page = await api(`${path}${sep}limit=1000`);
  const items = [...page.items];
  for (let k = 1; page.next && k < maxPages; k += 1) {
    page = await api(page.next.replace(/^\/api/, ""));
    items.push(...page.items);
  }
  return items;
}
