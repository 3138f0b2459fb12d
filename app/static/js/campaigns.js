// Campaigns page: submit a study (JSON, with examples built on the paper baseline) and list campaigns with
// their progress. Data: POST/GET /v1/campaigns.

import { ACTIVE, api, el, initChrome, num, poll, shortWhen, showError, showOk, statusBadge } from "./common.js";
import { serverEstimate } from "./estimates.js";

initChrome("campaigns");

const BASELINE = JSON.parse(document.getElementById("baseline").textContent);
const MATERIALS = ["spectra", "kevlar", "zylon", "carbon_fibre"];
const textarea = document.getElementById("campaign-json");
const message = document.getElementById("campaign-message");

/** The paper baseline's main inputs (the API fills every other field with its default). */
function baseWithoutSnapshots() {
  const b = BASELINE;
  return {
    engine: b.engine,
    net: {
      knots_per_side: b.net.knots_per_side, mesh_length: b.net.mesh_length, cable_diameter: b.net.cable_diameter,
      material: typeof b.net.material === "object" ? b.net.material.name : b.net.material,
    },
    bullets: { mass: b.bullets.mass, speed: b.bullets.speed, shooting_angle: b.bullets.shooting_angle },
    numerics: { snapshot_count: 0 }, // campaigns read scalar outputs; snapshots only cost storage
  };
}

const EXAMPLES = {
  paper: () => ({
    name: "paper-study",
    base: baseWithoutSnapshots(),
    design: {
      kind: "one_at_a_time",
      for_each: { "net.material": MATERIALS },
      sweeps: {
        "bullets.speed": [10, 13, 16, 19, 22, 25, 28],
        "bullets.shooting_angle": [35, 40, 45, 50, 55, 60, 65, 70],
        "bullets.mass": [0.4, 0.7, 1.0, 1.3, 1.6, 1.9, 2.2],
      },
    },
  }),
  small: () => ({
    name: "two-materials-two-speeds",
    base: baseWithoutSnapshots(),
    design: { kind: "one_at_a_time", for_each: { "net.material": ["kevlar", "zylon"] }, sweeps: { "bullets.speed": [10, 14] } },
  }),
  lhs: () => ({
    name: "latin-hypercube-20",
    base: baseWithoutSnapshots(),
    design: { kind: "latin_hypercube", samples: 20, seed: 1, ranges: { "bullets.speed": [10, 28], "bullets.shooting_angle": [35, 70], "bullets.mass": [0.4, 2.2] } },
  }),
};

const showEstimate = serverEstimate("campaign", document.getElementById("campaign-size"));

/** The server's estimate of the campaign in the box (members as the service expands them, work, limits). */
function showSize() {
  let spec;
  try {
    spec = JSON.parse(textarea.value);
    textarea.classList.remove("invalid");
  } catch {
    document.getElementById("campaign-size").textContent = "not valid JSON";
    textarea.classList.add("invalid");
    return;
  }
  showEstimate(spec);
}

function load(example) {
  textarea.value = JSON.stringify(EXAMPLES[example](), null, 2);
  showSize();
}

for (const button of document.querySelectorAll("[data-example]")) button.addEventListener("click", () => load(button.dataset.example));
textarea.addEventListener("input", showSize);
load("small");

document.getElementById("campaign-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  let spec;
  try { spec = JSON.parse(textarea.value); } catch (error) { showError(message, error); return; }
  const button = document.getElementById("campaign-submit");
  button.disabled = true;
  try {
    const { data } = await api("/v1/campaigns", { method: "POST", body: spec });
    showOk(message, "Queued campaign ", el("a", { href: `/dashboard/campaigns/${data.id}`, id: "campaign-link", class: "mono" }, data.id),
      ` with ${data.members} members.`);
    refresh();
  } catch (error) {
    showError(message, error, "Not submitted: ");
  } finally {
    button.disabled = false;
  }
});

const table = document.getElementById("campaigns-table");
const state = { offset: 0, limit: 25 };
let anyActive = false;

async function refresh() {
  try {
    const { data } = await api(`/v1/campaigns?limit=${state.limit}&offset=${state.offset}`);
    const body = table.tBodies[0];
    body.replaceChildren();
    anyActive = false;
    for (const c of data.items) {
      if (ACTIVE.has(c.status)) anyActive = true;
      body.append(el("tr", { dataset: { id: c.id, status: c.status } },
        el("td", { class: "text" }, shortWhen(c.timing?.created_at)),
        el("td", { class: "text" }, el("a", { href: `/dashboard/campaigns/${c.id}` }, c.name)),
        el("td", { class: "text" }, c.kind),
        el("td", { class: "text status-cell" }, statusBadge(c.status, c.progress)),
        el("td", {}, c.members), el("td", {}, c.counts.succeeded), el("td", {}, c.counts.failed),
        el("td", {}, c.counts.running), el("td", {}, c.counts.queued),
        el("td", {}, c.timing?.elapsed != null ? `${num(c.timing.elapsed, 3)} s` : "–"),
        el("td", {}, num(c.timing?.members_per_second, 3))));
    }
    if (!data.items.length) body.append(el("tr", {}, el("td", { class: "empty", colSpan: 11 }, "no campaign yet")));
    const last = Math.min(data.offset + data.items.length, data.total);
    document.getElementById("page-info").textContent = data.total ? `${data.offset + 1}–${last} of ${data.total}` : "";
    document.getElementById("campaigns-summary").textContent = `${data.total} campaign${data.total === 1 ? "" : "s"}`;
    document.getElementById("prev-page").disabled = data.offset === 0;
    document.getElementById("next-page").disabled = last >= data.total;
  } catch (error) {
    table.tBodies[0].replaceChildren(el("tr", {}, el("td", { class: "empty", colSpan: 11 }, `could not list campaigns: ${error.message}`)));
  }
}

document.getElementById("prev-page").addEventListener("click", () => { state.offset = Math.max(0, state.offset - state.limit); refresh(); });
document.getElementById("next-page").addEventListener("click", () => { state.offset += state.limit; refresh(); });

poll(async () => { await refresh(); return anyActive ? 2000 : 8000; });
