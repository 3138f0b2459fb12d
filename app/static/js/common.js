// Shared helpers of the dashboard pages: calls to the public /v1 API, formatting, small DOM builders.

export const API = "/v1";

/** The API key of the user's team (localStorage; set in the top bar), or "" for an open service. */
export const KEY_STORAGE = "tethernet.apiKey";
export function apiKey() {
  try { return localStorage.getItem(KEY_STORAGE) || ""; } catch { return ""; }
}

/** Request headers with the API key, if one is set. */
export function authHeaders(headers = {}) {
  const key = apiKey();
  return key ? { ...headers, Authorization: `Bearer ${key}` } : headers;
}

/** An HTTP error with the problem+json document (RFC 9457) the API answered, if any. */
export class ApiError extends Error {
  constructor(status, problem, text) {
    super((problem && (problem.detail || problem.title)) || text || `HTTP ${status}`);
    this.status = status;
    this.problem = problem || null;
  }
}

/** fetch() a /v1 path and decode JSON; throws ApiError on a non-2xx answer. */
export async function api(path, { method = "GET", body, signal } = {}) {
  const init = { method, headers: authHeaders({ Accept: "application/json" }), signal };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = typeof body === "string" ? body : JSON.stringify(body);
  }
  const response = await fetch(path.startsWith("/") ? path : `${API}/${path}`, init);
  const text = await response.text();
  let data = null;
  if (text) {
    try { data = JSON.parse(text); } catch { data = null; }
  }
  if (response.status === 401) document.getElementById("api-key")?.classList.add("needed"); // point at the field
  if (!response.ok) throw new ApiError(response.status, data, text);
  return { data, response };
}

/** Build an element: el("td", {class: "x", onclick: f}, child, "text", ...). */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key.startsWith("on") && typeof value === "function") node.addEventListener(key.slice(2), value);
    else if (key === "class") node.className = value;
    else if (key === "dataset") Object.assign(node.dataset, value);
    else if (key === "style" && typeof value === "object") Object.assign(node.style, value);
    else if (key in node && typeof value !== "string") node[key] = value;
    else node.setAttribute(key, value === true ? "" : value);
  }
  for (const child of children.flat()) {
    if (child === undefined || child === null || child === false) continue;
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}

/** A number with a sensible count of significant digits; "–" for null. */
export function num(value, digits = 4) {
  if (value === null || value === undefined || value === "") return "–";
  if (typeof value === "boolean") return value ? "yes" : "no";
  if (typeof value !== "number") return String(value);
  if (!Number.isFinite(value)) return String(value);
  if (value === 0) return "0";
  const magnitude = Math.abs(value);
  if (magnitude >= 1e6 || magnitude < 1e-3) return value.toExponential(digits - 1);
  return Number(value.toPrecision(digits)).toString();
}

export function percent(fraction, digits = 2) {
  if (fraction === null || fraction === undefined) return "–";
  return `${(100 * fraction).toFixed(digits)} %`;
}

export function when(iso) {
  if (!iso) return "–";
  const date = new Date(iso);
  return date.toLocaleString(undefined, { dateStyle: "short", timeStyle: "medium" });
}

/** A short timestamp for tables: the time of day for today, the date otherwise (full value as a tooltip). */
export function shortWhen(iso) {
  if (!iso) return "–";
  const date = new Date(iso);
  const today = new Date().toDateString() === date.toDateString();
  const text = today
    ? date.toLocaleTimeString(undefined, { hour: "2-digit", minute: "2-digit", second: "2-digit", hour12: false })
    : date.toLocaleDateString(undefined, { year: "2-digit", month: "2-digit", day: "2-digit" });
  const node = document.createElement("span");
  node.textContent = text;
  node.title = date.toISOString();
  return node;
}

export function duration(startIso, endIso) {
  if (!startIso) return "–";
  const seconds = ((endIso ? new Date(endIso) : new Date()) - new Date(startIso)) / 1000;
  return seconds < 120 ? `${seconds.toFixed(1)} s` : `${(seconds / 60).toFixed(1)} min`;
}

export function statusBadge(status, progress) {
  const wrap = el("span", { class: "status", dataset: { status } }, el("span", { class: `badge ${status}` }, status));
  if (status === "running" || status === "queued") {
    const fraction = Math.max(0, Math.min(1, progress || 0));
    wrap.append(
      el("span", { class: "progress", title: `${(100 * fraction).toFixed(0)} % of simulated time` },
        el("span", { style: { width: `${(100 * fraction).toFixed(1)}%` } })),
    );
  }
  return wrap;
}

/** A run's capture decision for a table cell: "–" without a target, marked where the runs compared with it
 * (metrics.capture_outcome_confirmed false) reached another outcome. */
export function captureOutcomeCell(outcome, confirmed) {
  if (outcome == null) return "–";
  if (confirmed !== false) return outcome;
  return el("span", { class: "warn", title: "not confirmed: the runs compared with this result reached another outcome" }, `${outcome} (unconfirmed)`);
}

export const ACTIVE = new Set(["queued", "running", "cancelling"]);

/** Show a problem+json (or any error) in a message box, listing each offending field. */
export function showError(box, error, prefix = "") {
  box.replaceChildren();
  box.className = "message error";
  box.hidden = false;
  const problem = error && error.problem;
  box.append(el("strong", {}, prefix + (problem ? problem.title || "Error" : "Error")), ": ",
    problem ? problem.detail || "" : String(error && error.message ? error.message : error));
  if (problem && Array.isArray(problem.errors) && problem.errors.length > 1) {
    box.append(el("ul", {}, problem.errors.map((e) => el("li", {}, el("code", {}, e.field || "?"), ": ", e.message || ""))));
  }
}

export function showOk(box, ...content) {
  box.replaceChildren(...content);
  box.className = "message ok";
  box.hidden = false;
}

/** Poll fn every `interval` ms (or what fn returns, in ms; false stops); returns a stop function. */
export function poll(fn, interval = 1500) {
  let stopped = false;
  let timer = null;
  const tick = async () => {
    if (stopped) return;
    let next = interval;
    try {
      const answer = await fn();
      if (answer === false) return;
      if (typeof answer === "number") next = answer;
    } catch (error) {
      console.warn("poll:", error);
    }
    if (!stopped) timer = setTimeout(tick, next);
  };
  tick();
  return () => { stopped = true; clearTimeout(timer); };
}

/** Download links (<a download href="/v1/...">) carry no headers: with a key set, fetch the file with it. */
function keyedDownloads() {
  document.addEventListener("click", async (event) => {
    const link = event.target.closest && event.target.closest("a[download]");
    if (!link || !apiKey() || !link.getAttribute("href")?.startsWith(API)) return;
    event.preventDefault();
    const response = await fetch(link.href, { headers: authHeaders() });
    if (!response.ok) { alert(`${link.textContent}: HTTP ${response.status}`); return; }
    const url = URL.createObjectURL(await response.blob());
    const save = Object.assign(document.createElement("a"), { href: url, download: link.getAttribute("download") });
    document.body.append(save);
    save.click();
    save.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  });
}

/** The top bar's key field: stored in localStorage, the page reloads to show the team's work. */
function keyField() {
  const input = document.getElementById("api-key");
  if (!input) return;
  input.value = apiKey();
  input.addEventListener("change", () => {
    try {
      if (input.value.trim()) localStorage.setItem(KEY_STORAGE, input.value.trim());
      else localStorage.removeItem(KEY_STORAGE);
    } catch (error) { console.warn("localStorage:", error); }
    location.reload();
  });
}

/** Top bar: highlight the current section, show /v1/health, take the API key. */
export function initChrome(section) {
  for (const link of document.querySelectorAll(".topbar nav a")) {
    link.classList.toggle("active", link.dataset.nav === section);
  }
  keyField();
  keyedDownloads();
  const badge = document.getElementById("health");
  if (!badge) return;
  const check = async () => {
    try {
      const response = await fetch(`${API}/health`, { headers: { Accept: "application/json" } });
      const body = await response.json();
      badge.className = `health ${body.status === "ok" ? "ok" : "bad"}`;
      badge.textContent = `${body.mode || ""} · database ${body.database?.ok ? "ok" : "down"} · broker ${body.broker?.ok ? "ok" : "down"}`;
      badge.title = `GET /v1/health: ${JSON.stringify(body)}`;
    } catch (error) {
      badge.className = "health bad";
      badge.textContent = "API unreachable";
    }
  };
  check();
  setInterval(check, 30000);
}

/** The value at a dotted path of an object ("bullets.speed"). */
export function getPath(object, path) {
  return path.split(".").reduce((node, part) => (node == null ? undefined : node[part]), object);
}

/** Set the value at a dotted path, creating sections as needed. */
export function setPath(object, path, value) {
  const parts = path.split(".");
  let node = object;
  for (const part of parts.slice(0, -1)) {
    if (typeof node[part] !== "object" || node[part] === null) node[part] = {};
    node = node[part];
  }
  node[parts[parts.length - 1]] = value;
}

export const METRIC_LABELS = {
  max_area: ["maximum area", "m²"],
  deployment_time: ["deployment time", "s"],
  travelling_distance: ["travelling distance", "m"],
  effective_period: ["effective period", "s"],
  peak_tension: ["peak tension", "N"],
  peak_strain: ["peak strain", "–"],
  energy_balance_error: ["energy balance error", "–"],
  com_speed: ["centre-of-mass speed", "m/s"],
  net_mass: ["net mass", "kg"],
  simulated_time: ["simulated time", "s"],
  capture_time: ["capture time", "s"],
  capture_outcome: ["capture outcome", ""],
  first_contact_time: ["first contact", "s"],
  peak_contact_force: ["peak contact force", "N"],
  target_delta_v: ["target delta-v", "m/s"],
  area_at_first_contact: ["area at first contact", "m²"],
};

export const INPUT_LABELS = {
  "bullets.speed": ["shooting speed", "m/s"],
  "bullets.shooting_angle": ["shooting angle", "deg"],
  "bullets.mass": ["bullet mass", "kg"],
  "net.material": ["material", ""],
  "net.knots_per_side": ["knots per side", "–"],
  "net.mesh_length": ["mesh length", "m"],
  "net.cable_diameter": ["cable diameter", "m"],
  "net.damping_ratio": ["damping ratio", "–"],
  "numerics.t_end": ["t_end", "s"],
  "approach.target_distance": ["target distance", "m"],
  engine: ["engine", ""],
};

export function labelOf(name) {
  const entry = METRIC_LABELS[name] || INPUT_LABELS[name];
  if (!entry) return name;
  return entry[1] ? `${entry[0]} [${entry[1]}]` : entry[0];
}

/** A stable colour per category (materials get the same colour on every page). */
const PALETTE = ["#2563eb", "#dc2626", "#16a34a", "#9333ea", "#ea580c", "#0891b2", "#ca8a04", "#db2777", "#4b5563", "#65a30d"];
const MATERIAL_COLOURS = { spectra: "#2563eb", kevlar: "#dc2626", zylon: "#16a34a", carbon_fibre: "#9333ea" };
export function colourOf(key, index = 0) {
  if (key in MATERIAL_COLOURS) return MATERIAL_COLOURS[key];
  return PALETTE[index % PALETTE.length];
}
