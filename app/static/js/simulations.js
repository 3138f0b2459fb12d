// Simulations page: the submission form (pre-filled with the paper baseline) and the table of stored runs
// with filters, sorting, pagination and live status. Data: POST/GET /v1/simulations, GET /v1/materials.

import {
  ACTIVE, api, captureOutcomeCell, duration, el, getPath, initChrome, num, poll, setPath, shortWhen, showError, showOk, statusBadge,
} from "./common.js";
import { serverEstimate } from "./estimates.js";

initChrome("simulations");

const BASELINE = JSON.parse(document.getElementById("baseline").textContent);
let scenario = structuredClone(BASELINE);
let materials = ["spectra", "kevlar", "zylon", "carbon_fibre"];
/** The server's work estimate of the scenario in the form (POST /v1/estimates/simulation). */
const showEstimate = serverEstimate("simulation", document.getElementById("work-estimate"));

// ------------------------------------------------------------------------------------------- the form

const FORM_SECTIONS = [
  ["Net", [
    { path: "engine", label: "engine", type: "select", options: ["mass_spring", "ancf"] },
    { path: "net.material", label: "material", type: "material" },
    { path: "net.knots_per_side", label: "knots per side N [–]", type: "int", min: 2 },
    { path: "net.mesh_length", label: "mesh length l0 [m]", step: "any" },
    { path: "net.cable_diameter", label: "cable diameter d [m]", step: "any" },
    { path: "net.damping_ratio", label: "damping ratio ζ [–]", step: "any" },
    { path: "net.initial_compression", label: "folded spacing s [–]", step: "any" },
    { path: "net.segments_per_cable", label: "segments per cable [–]", type: "int", min: 1 },
    { path: "ancf.elements_per_cable", label: "ANCF elements per cable [–]", type: "int", min: 1 },
  ]],
  ["Bullets", [
    { path: "bullets.mass", label: "bullet mass m_b [kg]", step: "any" },
    { path: "bullets.speed", label: "shooting speed v [m/s]", step: "any" },
    { path: "bullets.shooting_angle", label: "shooting angle θ [deg]", step: "any" },
  ]],
  ["Orbit and numerics", [
    { path: "orbit.altitude", label: "altitude [m]", step: "any" },
    { path: "orbit.inclination", label: "inclination [deg]", step: "any" },
    { path: "numerics.integrator", label: "integrator", type: "select", options: ["rk4", "verlet"] },
    { path: "numerics.time_step", label: "time step [s]", step: "any" },
    { path: "numerics.t_end", label: "t_end [s]", step: "any" },
    { path: "numerics.output_interval", label: "output interval [s]", step: "any" },
    { path: "numerics.snapshot_count", label: "snapshots [–]", type: "int", min: 0 },
  ]],
];
const CHECKS = [
  ["perturbations.gravity", "gravity"], ["perturbations.j2", "J2"], ["perturbations.drag", "drag"],
  ["perturbations.srp", "solar radiation pressure"], ["perturbations.eclipse", "eclipse"],
  ["numerics.stop_after_first_expansion", "stop after first expansion"], ["ancf.bending", "ANCF bending"],
];

const fieldsBox = document.getElementById("form-fields");
const jsonBox = document.getElementById("scenario-json");
const message = document.getElementById("submit-message");
const inputs = new Map();

function materialName(value) {
  return value && typeof value === "object" ? value.name : value;
}

function buildForm() {
  fieldsBox.replaceChildren();
  for (const [title, fields] of FORM_SECTIONS) {
    const grid = el("div", { class: "form-grid" });
    for (const field of fields) {
      let input;
      if (field.type === "select" || field.type === "material") {
        const options = field.type === "material" ? materials : field.options;
        input = el("select", { name: field.path }, options.map((o) => el("option", { value: o }, o)));
      } else {
        input = el("input", { type: "number", name: field.path, step: field.type === "int" ? "1" : field.step, min: field.min });
      }
      input.dataset.path = field.path;
      input.addEventListener("change", () => onFieldChange(field, input));
      inputs.set(field.path, input);
      grid.append(el("label", {}, field.label, input));
    }
    fieldsBox.append(el("fieldset", {}, el("legend", {}, title), grid));
  }
  const checks = el("div", { class: "checks" });
  for (const [path, label] of CHECKS) {
    const box = el("input", { type: "checkbox", name: path });
    box.dataset.path = path;
    box.addEventListener("change", () => { setPath(scenario, path, box.checked); syncJson(); });
    inputs.set(path, box);
    checks.append(el("label", {}, box, label));
  }
  fieldsBox.append(el("fieldset", {}, el("legend", {}, "Forces and stopping"), checks));
}

function onFieldChange(field, input) {
  input.classList.remove("invalid");
  let value;
  if (field.type === "select") value = input.value;
  else if (field.type === "material") value = input.value;
  else if (input.value === "") value = null;
  else value = field.type === "int" ? parseInt(input.value, 10) : parseFloat(input.value);
  if (field.type === "material" && materialName(getPath(scenario, field.path)) === value) return;
  setPath(scenario, field.path, value);
  syncJson();
}

function syncFields() {
  for (const [path, input] of inputs) {
    const value = getPath(scenario, path);
    if (input.type === "checkbox") input.checked = Boolean(value);
    else if (path === "net.material") input.value = materialName(value) ?? "";
    else input.value = value ?? "";
  }
}

function syncJson() {
  jsonBox.value = JSON.stringify(scenario, null, 2);
  jsonBox.classList.remove("invalid");
  showEstimate(scenario);
}

jsonBox.addEventListener("input", () => {
  try {
    scenario = JSON.parse(jsonBox.value);
    jsonBox.classList.remove("invalid");
    syncFields();
    showEstimate(scenario);
  } catch {
    jsonBox.classList.add("invalid");
  }
});

document.getElementById("reset-button").addEventListener("click", () => {
  scenario = structuredClone(BASELINE);
  for (const input of inputs.values()) input.classList.remove("invalid");
  message.hidden = true;
  syncFields();
  syncJson();
});

document.getElementById("submit-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  for (const input of inputs.values()) input.classList.remove("invalid");
  if (jsonBox.classList.contains("invalid")) {
    showError(message, new Error("the scenario JSON does not parse; fix it or reset to the baseline"));
    return;
  }
  const button = document.getElementById("submit-button");
  button.disabled = true;
  try {
    const { data } = await api("/v1/simulations", { method: "POST", body: scenario });
    showOk(message, "Queued ", el("a", { href: `/dashboard/simulations/${data.id}`, class: "mono", id: "submitted-link" }, data.id),
      ` (${data.status}); it appears in the table below.`);
    message.dataset.simulationId = data.id;
    refresh();
  } catch (error) {
    showError(message, error, "Not submitted: ");
    const fields = [error.problem?.field, ...(error.problem?.errors || []).map((e) => e.field)].filter(Boolean);
    let shown = false;
    for (const field of fields) {
      const input = inputs.get(field);
      if (input) { input.classList.add("invalid"); shown = true; }
    }
    if (!shown && fields.length) document.getElementById("json-details").open = true;
  } finally {
    button.disabled = false;
  }
});

// ------------------------------------------------------------------------------------ filters and table

const RANGES = [
  ["speed", "speed [m/s]"], ["shooting_angle", "angle [deg]"], ["bullet_mass", "bullet mass [kg]"],
  ["net_side", "net side [m]"], ["max_area", "max area [m²]"], ["deployment_time", "deployment time [s]"],
  ["travelling_distance", "travelling distance [m]"], ["effective_period", "effective period [s]"],
  ["peak_tension", "peak tension [N]"],
];
const filtersForm = document.getElementById("filters");
const params = new URLSearchParams(location.search);
const state = {
  sort: params.get("sort") || "-created_at",
  offset: parseInt(params.get("offset") || "0", 10) || 0,
  limit: 25,
};

function buildFilters() {
  const selects = [
    ["engine", ["", "mass_spring", "ancf"]],
    ["material", ["", ...materials]],
    ["status", ["", "queued", "running", "succeeded", "failed", "cancelled"]],
    ["converged", ["", "true", "false"], "whether the accuracy guarantee held (metrics.converged)"],
    ["capture_outcome", ["", "captured", "passed", "bounced", "undecided"], "the capture decision (runs with a target)"],
    ["capture_outcome_confirmed", ["", "true", "false"], "whether the runs compared with the result reached its capture outcome"],
  ];
  const labels = { capture_outcome: "capture", capture_outcome_confirmed: "capture confirmed" };
  filtersForm.replaceChildren();
  for (const [name, options, title] of selects) {
    const select = el("select", { name }, options.map((o) => el("option", { value: o }, o || "any")));
    select.value = params.get(name) || "";
    filtersForm.append(el("label", title ? { title } : {}, labels[name] || name, select));
  }
  const campaign = el("input", { type: "text", name: "campaign_id", placeholder: "any", value: params.get("campaign_id") || "", style: { width: "110px" } });
  filtersForm.append(el("label", { title: "members of one campaign (its id)" }, "campaign", campaign));
  const members = el("input", { type: "checkbox", name: "include_members", checked: params.get("include_members") === "true" });
  filtersForm.append(el("label", { title: "campaign members are hidden unless a campaign is selected or this is ticked" }, members, "campaign members"));
  for (const [name, label] of RANGES) {
    const low = el("input", { type: "number", step: "any", name: `${name}_min`, placeholder: "min", value: params.get(`${name}_min`) || "" });
    const high = el("input", { type: "number", step: "any", name: `${name}_max`, placeholder: "max", value: params.get(`${name}_max`) || "" });
    filtersForm.append(el("div", { class: "range" }, label, el("span", { class: "pair" }, low, high)));
  }
  filtersForm.append(el("div", { class: "actions", style: { marginTop: 0 } },
    el("button", { type: "submit" }, "Apply"),
    el("button", { type: "button", onclick: () => { filtersForm.reset(); for (const i of filtersForm.elements) { if (i.type === "checkbox") i.checked = false; else if (i.name) i.value = ""; } state.offset = 0; refresh(); } }, "Clear")));
}

filtersForm.addEventListener("submit", (event) => { event.preventDefault(); state.offset = 0; refresh(); });
filtersForm.addEventListener("change", () => { state.offset = 0; refresh(); });

function query() {
  const q = new URLSearchParams();
  for (const input of filtersForm.elements) {
    if (input.type === "checkbox") { if (input.name && input.checked) q.set(input.name, "true"); continue; }
    if (input.name && input.value !== "") q.set(input.name, input.value);
  }
  q.set("sort", state.sort);
  q.set("limit", String(state.limit));
  q.set("offset", String(state.offset));
  return q;
}

const COLUMNS = [
  { key: "created_at", label: "submitted", sort: "created_at", text: true, render: (r) => shortWhen(r.created_at) },
  { key: "id", label: "id", text: true, render: (r) => el("a", { href: `/dashboard/simulations/${r.id}`, class: "mono run-link" }, r.id.slice(0, 8)) },
  { key: "campaign", label: "campaign", text: true, render: (r) => (r.campaign_id
    ? el("a", { href: `/dashboard/campaigns/${r.campaign_id}`, class: "mono campaign-link", title: `member ${r.campaign_member} of campaign ${r.campaign_id}` }, `${r.campaign_id.slice(0, 8)} #${r.campaign_member}`)
    : "–") },
  { key: "status", label: "status", sort: "status", text: true, render: (r) => statusBadge(r.status, r.progress) },
  { key: "engine", label: "engine", sort: "engine", text: true, render: (r) => r.inputs.engine },
  { key: "material", label: "material", sort: "material", text: true, render: (r) => r.inputs.material },
  { key: "knots_per_side", label: "N", sort: "knots_per_side", render: (r) => r.inputs.knots_per_side },
  { key: "speed", label: "v [m/s]", sort: "speed", render: (r) => num(r.inputs.speed) },
  { key: "shooting_angle", label: "θ [deg]", sort: "shooting_angle", render: (r) => num(r.inputs.shooting_angle) },
  { key: "bullet_mass", label: "m_b [kg]", sort: "bullet_mass", render: (r) => num(r.inputs.bullet_mass) },
  { key: "max_area", label: "max area [m²]", sort: "max_area", render: (r) => num(r.metrics?.max_area) },
  { key: "deployment_time", label: "deploy. time [s]", sort: "deployment_time", render: (r) => num(r.metrics?.deployment_time) },
  { key: "travelling_distance", label: "travel. dist. [m]", sort: "travelling_distance", render: (r) => num(r.metrics?.travelling_distance) },
  { key: "effective_period", label: "eff. period [s]", sort: "effective_period", render: (r) => num(r.metrics?.effective_period) },
  { key: "peak_tension", label: "peak tension [N]", sort: "peak_tension", render: (r) => num(r.metrics?.peak_tension) },
  { key: "capture", label: "capture", text: true, render: (r) => captureOutcomeCell(r.metrics?.capture_outcome, r.metrics?.capture_outcome_confirmed) },
  { key: "run_time", label: "run time", render: (r) => (r.started_at ? duration(r.started_at, r.finished_at) : "–") },
  { key: "actions", label: "", text: true, render: (r) => (ACTIVE.has(r.status)
    ? el("button", { type: "button", class: "danger small", onclick: () => cancel(r.id) }, "cancel")
    : (r.error ? el("span", { class: "muted small", title: r.error.message }, r.error.field ? `error at ${r.error.field}` : "error") : "")) },
];

const table = document.getElementById("runs-table");

function buildHead() {
  const row = table.tHead.rows[0];
  row.replaceChildren();
  const current = state.sort.split(",")[0];
  for (const column of COLUMNS) {
    const th = el("th", { class: `${column.text ? "text" : ""} ${column.sort ? "sortable" : ""}`, dataset: { key: column.key } }, column.label);
    if (column.sort) {
      if (current === column.sort) th.classList.add("sorted-asc");
      if (current === `-${column.sort}`) th.classList.add("sorted-desc");
      th.title = "sort";
      th.addEventListener("click", () => {
        state.sort = current === `-${column.sort}` ? column.sort : `-${column.sort}`;
        state.offset = 0;
        buildHead();
        refresh();
      });
    }
    row.append(th);
  }
}

async function cancel(id) {
  try {
    await api(`/v1/simulations/${id}`, { method: "DELETE" });
  } catch (error) {
    alert(error.message);
  }
  refresh();
}

let anyActive = false;

let requestCount = 0;

async function refresh() {
  const q = query();
  history.replaceState(null, "", `${location.pathname}?${q}`);
  const mine = ++requestCount;
  try {
    const { data } = await api(`/v1/simulations?${q}`);
    if (mine !== requestCount) return; // a newer request (other filters or sort) is on its way
    render(data);
    table.dataset.query = q.toString();
    table.dataset.sort = state.sort;
  } catch (error) {
    if (mine !== requestCount) return;
    const body = table.tBodies[0];
    body.replaceChildren(el("tr", {}, el("td", { class: "empty", colSpan: COLUMNS.length }, `could not list: ${error.message}`)));
    if (error.problem?.field) {
      const input = filtersForm.elements[error.problem.field];
      if (input) input.classList.add("invalid");
    }
  }
}

function render(page) {
  for (const input of filtersForm.elements) input.classList?.remove("invalid");
  const body = table.tBodies[0];
  body.replaceChildren();
  anyActive = false;
  for (const row of page.items) {
    if (ACTIVE.has(row.status)) anyActive = true;
    const tr = el("tr", { dataset: { id: row.id, status: row.status } });
    for (const column of COLUMNS) {
      tr.append(el("td", { class: `${column.text ? "text" : ""} ${column.key === "status" ? "status-cell" : ""}`, dataset: { key: column.key } }, column.render(row)));
    }
    body.append(tr);
  }
  if (!page.items.length) body.append(el("tr", {}, el("td", { class: "empty", colSpan: COLUMNS.length }, "no simulation matches")));
  const last = Math.min(page.offset + page.items.length, page.total);
  document.getElementById("page-info").textContent = page.total ? `${page.offset + 1}–${last} of ${page.total}` : "";
  document.getElementById("list-summary").textContent = `${page.total} run${page.total === 1 ? "" : "s"} match`;
  document.getElementById("prev-page").disabled = page.offset === 0;
  document.getElementById("next-page").disabled = !page.next;
  document.getElementById("poll-info").textContent = anyActive ? "live: refreshing every 1.5 s" : "";
}

document.getElementById("prev-page").addEventListener("click", () => { state.offset = Math.max(0, state.offset - state.limit); refresh(); });
document.getElementById("next-page").addEventListener("click", () => { state.offset += state.limit; refresh(); });

// ------------------------------------------------------------------------------------------------ start

async function start() {
  try {
    const { data } = await api("/v1/materials");
    materials = data.items.map((m) => m.name);
  } catch (error) {
    console.warn("materials:", error);
  }
  buildForm();
  syncFields();
  syncJson();
  buildFilters();
  buildHead();
  // Live progress: every 1.5 s while a run on the page is queued or running; otherwise every 6 s.
  poll(async () => {
    await refresh();
    return anyActive ? 1500 : 6000;
  });
}

start();
