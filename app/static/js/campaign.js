// One campaign: progress (polled), each output against each swept input with one line per material (the
// paper's figures 7-9), the sensitivity table and the results table with downloads; for runs with a target,
// the capture probability per for_each group with its 95 % Wilson interval.
// Data: GET /v1/campaigns/{id}, /results (JSON pages; CSV/Parquet downloads), /sensitivity, /capture.

import {
  ACTIVE, api, captureOutcomeCell, colourOf, el, initChrome, labelOf, num, poll, showError, statusBadge, when,
} from "./common.js";
import { xyPlot } from "./plots.js";

initChrome("campaigns");

const id = decodeURIComponent(location.pathname.split("/").filter(Boolean).pop());
const base = `/v1/campaigns/${encodeURIComponent(id)}`;
document.getElementById("campaign-id").textContent = id;
const message = document.getElementById("campaign-message");

const FIGURE_OUTPUTS = ["max_area", "deployment_time", "travelling_distance", "effective_period"];
const TABLE_OUTPUTS = [...FIGURE_OUTPUTS, "peak_tension", "energy_balance_error"];
const CAPTURE_OUTPUTS = ["capture_outcome", "first_contact_time", "area_at_first_contact"];
const MATERIAL_PATH = "net.material";

let campaign = null;
let lastDone = -1;
let sensitivityRows = [];

function renderStatus(c) {
  document.getElementById("campaign-name").textContent = c.name;
  document.title = `Campaign ${c.name} · tethernet`;
  document.getElementById("campaign-status").replaceChildren(statusBadge(c.status, c.progress));
  const done = c.counts.succeeded + c.counts.failed + c.counts.cancelled;
  document.querySelector("#campaign-progress > span").style.width = `${(100 * c.progress).toFixed(1)}%`;
  document.getElementById("campaign-progress-text").textContent = `${done} / ${c.members} members finished (${(100 * c.progress).toFixed(0)} %)`;
  document.getElementById("campaign-counts").replaceChildren(...["queued", "running", "succeeded", "failed", "cancelled"].map((k) =>
    el("div", { class: "card", dataset: { count: k } }, el("div", { class: "k" }, k), el("div", { class: "v" }, c.counts[k]))));
  const t = c.timing || {};
  const facts = [
    ["design", c.kind], ["members", c.members], ["members per worker task", c.chunk_size],
    ["varied inputs", c.varied_paths.join(", ")], ["submitted", when(t.created_at)], ["first start", when(t.started_at)],
    ["last finish", when(t.finished_at)], ["elapsed", t.elapsed != null ? `${num(t.elapsed, 3)} s` : "–"],
    ["throughput", t.members_per_second != null ? `${num(t.members_per_second, 3)} members/s` : "–"],
  ];
  document.getElementById("campaign-facts").replaceChildren(...facts.flatMap(([k, v]) => [el("dt", {}, k), el("dd", {}, v)]));
  const actions = document.getElementById("campaign-actions");
  actions.replaceChildren();
  if (ACTIVE.has(c.status)) {
    actions.append(el("button", { type: "button", class: "danger", onclick: async () => {
      try { await api(base, { method: "DELETE" }); } catch (error) { showError(message, error); }
    } }, "cancel campaign"));
  }
  document.getElementById("campaign-downloads").replaceChildren(el("span", { class: "muted" }, "download:"),
    el("a", { href: `${base}/results?format=csv`, download: `campaign-${id}-results.csv`, id: "results-csv" }, "results (CSV)"),
    el("a", { href: `${base}/results?format=json`, target: "_blank" }, "results (JSON)"),
    el("a", { href: `${base}/results?format=parquet`, download: `campaign-${id}-results.parquet` }, "results (Parquet)"),
    el("a", { href: `${base}/sensitivity?format=csv`, download: `campaign-${id}-sensitivity.csv`, id: "sensitivity-csv" }, "sensitivity (CSV)"),
    el("span", { class: "muted" }, "·"),
    el("a", { href: `/dashboard/?campaign_id=${encodeURIComponent(id)}`, id: "members-link" }, "members in the simulations table"));
}

async function allResults() {
  let path = `${base}/results?format=json&limit=500`;
  let columns = null;
  const items = [];
  while (path) {
    const { data } = await api(path);
    columns = columns || data.columns;
    items.push(...data.items);
    path = data.next;
  }
  return { columns, items };
}

const asNumber = (v) => (v === null || v === undefined || v === "" ? NaN : Number(v));

/** The plots: rows of figures, one row per swept input, one figure per output, one line per material. */
function renderFigures(c, rows) {
  const box = document.getElementById("figures");
  box.replaceChildren();
  const ok = rows.filter((r) => r.status === "succeeded");
  if (!ok.length) { box.append(el("span", { class: "muted" }, "plots appear as members succeed")); return; }
  const byMaterial = c.varied_paths.includes(MATERIAL_PATH);
  const materialOf = (r) => (byMaterial ? String(r[MATERIAL_PATH]) : "all members");
  const materials = [...new Set(rows.map(materialOf))];
  let inputs;
  const oat = c.kind === "one_at_a_time";
  if (oat) {
    inputs = [...new Set(rows.map((r) => r.sweep).filter((s) => s && s !== MATERIAL_PATH))];
  } else {
    inputs = c.varied_paths.filter((p) => p !== MATERIAL_PATH && rows.some((r) => Number.isFinite(asNumber(r[p]))));
  }
  const lines = oat || inputs.length === 1;
  box.dataset.inputs = inputs.join(" ");
  box.dataset.materials = materials.join(" ");
  for (const input of inputs) {
    box.append(el("div", { class: "fig-row-title" }, `against ${labelOf(input)} `, el("span", { class: "muted small mono" }, input)));
    const grid = el("div", { class: "figure-grid", dataset: { input } });
    box.append(grid);
    for (const output of FIGURE_OUTPUTS) {
      const fig = el("div", { class: "fig", dataset: { input, output } });
      grid.append(fig);
      const series = materials.map((material, index) => {
        const members = ok.filter((r) => materialOf(r) === material && (!oat || r.sweep === input))
          .map((r) => [asNumber(r[input]), asNumber(r[output])]).filter(([x, y]) => Number.isFinite(x) && Number.isFinite(y))
          .sort((a, b) => a[0] - b[0]);
        return { label: material, x: members.map((p) => p[0]), y: members.map((p) => p[1]), color: colourOf(material, index), markers: true, line: lines, width: 1.8 };
      });
      const plot = xyPlot(fig, { title: labelOf(output), xLabel: labelOf(input), yLabel: labelOf(output), height: 220, series });
      plot.root.dataset.lines = String(series.filter((s) => s.x.length).length);
    }
  }
}

function percentCell(value) {
  if (value === null || value === undefined || !Number.isFinite(value)) return el("td", { class: "muted" }, "–");
  const strength = Math.min(1, Math.abs(value));
  const colour = value < 0 ? `rgba(220,38,38,${0.08 + 0.35 * strength})` : `rgba(22,163,74,${0.08 + 0.35 * strength})`;
  return el("td", { style: { background: colour } }, `${value >= 0 ? "+" : ""}${(100 * value).toFixed(2)} %`);
}

function renderSensitivity(result) {
  sensitivityRows = result.items || [];
  const tableEl = document.getElementById("sensitivity-table");
  const everything = document.getElementById("all-outputs").checked;
  const oat = sensitivityRows.some((r) => "dependency" in r);
  document.getElementById("sensitivity-method").textContent = oat
    ? `D = (ΔO/O₁)/(ΔI/I₁) between each sweep's ends, per material${result.complete ? "" : " (so far)"}`
    : `standardised regression coefficient (Spearman rank correlation)${result.complete ? "" : " (so far)"}`;
  const outputs = [...new Set(sensitivityRows.map((r) => r.output))].filter((o) => everything || FIGURE_OUTPUTS.includes(o));
  const keys = [];
  const cells = new Map();
  for (const r of sensitivityRows) {
    const key = `${r.material ?? ""}\u0000${r.input}`;
    if (!cells.has(key)) { cells.set(key, {}); keys.push([key, r.material, r.input]); }
    cells.get(key)[r.output] = r;
  }
  const head = el("thead", {}, el("tr", {}, el("th", { class: "text" }, "material"), el("th", { class: "text" }, "input"),
    outputs.map((o) => el("th", { title: o }, labelOf(o)))));
  const body = el("tbody");
  for (const [key, material, input] of keys) {
    const tr = el("tr", { dataset: { material: material ?? "", input } }, el("td", { class: "text" }, material ?? "–"), el("td", { class: "text mono" }, input));
    for (const o of outputs) {
      const r = cells.get(key)[o];
      if (!r) { tr.append(el("td", { class: "muted" }, "–")); continue; }
      if (oat) tr.append(percentCell(r.dependency));
      else tr.append(el("td", {}, `${num(r.src, 3)} (${num(r.spearman, 3)})`));
    }
    body.append(tr);
  }
  if (!keys.length) body.append(el("tr", {}, el("td", { class: "empty", colSpan: 2 + outputs.length }, "no sensitivity yet (needs succeeded members at both ends of a sweep)")));
  tableEl.replaceChildren(head, body);
}
document.getElementById("all-outputs").addEventListener("change", () => renderSensitivity({ items: sensitivityRows, complete: campaign?.status && !ACTIVE.has(campaign.status) }));

function renderResults(c, data) {
  const tableEl = document.getElementById("results-table");
  const varied = c.varied_paths;
  const has = (name) => data.columns?.includes(name) || data.items.some((r) => name in r);
  // The capture columns are in every table; shown for members that ran with a target only.
  const outputs = [...TABLE_OUTPUTS, ...(data.items.some((r) => r.capture_outcome != null) ? CAPTURE_OUTPUTS : [])];
  const cols = [
    ["member", "member"], ["status", "status"], ...(has("sweep") && c.kind === "one_at_a_time" ? [["sweep", "swept"]] : []),
    ...varied.map((p) => [p, labelOf(p)]), ...outputs.filter(has).map((o) => [o, labelOf(o)]),
    ...(has("wall_time") ? [["wall_time", "wall time [s]"]] : []), ...(has("simulation_id") ? [["simulation_id", "run"]] : []),
  ];
  const text = new Set(["status", "sweep", MATERIAL_PATH, "simulation_id"]);
  const head = el("thead", {}, el("tr", {}, cols.map(([k, label]) => el("th", { class: text.has(k) ? "text" : "", title: k }, label))));
  const body = el("tbody");
  for (const r of data.items) {
    body.append(el("tr", { dataset: { member: r.member, status: r.status } }, cols.map(([k]) => {
      if (k === "status") return el("td", { class: "text status-cell", title: r.error || "" }, statusBadge(r.status, 0));
      if (k === "capture_outcome") return el("td", { class: "text" }, captureOutcomeCell(r.capture_outcome, r.capture_outcome_confirmed));
      if (k === "simulation_id") return el("td", { class: "text" }, r.simulation_id ? el("a", { href: `/dashboard/simulations/${r.simulation_id}`, class: "mono" }, r.simulation_id.slice(0, 8)) : "–");
      return el("td", { class: text.has(k) ? "text" : "" }, typeof r[k] === "number" ? num(r[k]) : (r[k] ?? "–"));
    })));
  }
  tableEl.replaceChildren(head, body);
  document.getElementById("results-summary").textContent = `${data.items.length} member${data.items.length === 1 ? "" : "s"}`;
}

const percentOf = (p) => `${(100 * p).toFixed(1)} %`;

/** Capture probability per group (GET /capture): hidden for campaigns whose members ran without a target. */
function renderCapture(summary) {
  const panel = document.getElementById("capture-panel");
  const items = summary.items || [];
  if (!items.some((g) => g.counted > 0)) { panel.hidden = true; return; }
  panel.hidden = false;
  document.getElementById("capture-method").textContent =
    `k captured of n counted, 95 % Wilson score interval${summary.complete ? "" : " (so far)"}`;
  const head = el("thead", {}, el("tr", {}, el("th", { class: "text" }, "group"), el("th", {}, "members"),
    el("th", {}, "n counted"), el("th", {}, "k captured"), el("th", {}, "probability"), el("th", {}, "95 % interval"),
    el("th", { class: "text" }, ""), el("th", { title: "of n: not decided by numerics.t_end, counted as not captured" }, "undecided"),
    el("th", { title: "of n: outcomes every run of the member's accuracy guarantee reached" }, "confirmed"),
    el("th", {}, "not counted")));
  const body = el("tbody");
  for (const [index, g] of items.entries()) {
    const label = Object.entries(g.group).map(([k, v]) => `${labelOf(k)} = ${v}`).join(", ") || "all members";
    const [low, high] = g.interval || [null, null];
    // The bar: the probability, with the interval as a whisker over 0-100 %.
    const bar = g.probability == null ? "" : el("span", { class: "capture-bar" },
      el("span", { class: "fill", style: { width: `${100 * g.probability}%` } }),
      el("span", { class: "whisker", style: { left: `${100 * low}%`, width: `${100 * (high - low)}%` } }));
    body.append(el("tr", { dataset: { index: String(index) } },
      el("td", { class: "text" }, label), el("td", { dataset: { key: "members" } }, g.members),
      el("td", { dataset: { key: "counted" } }, g.counted), el("td", { dataset: { key: "captured" } }, g.captured),
      el("td", { dataset: { key: "probability" } }, g.probability == null ? "–" : percentOf(g.probability)),
      el("td", { dataset: { key: "interval" } }, low == null ? "–" : `${percentOf(low)} – ${percentOf(high)}`),
      el("td", { class: "text" }, bar),
      el("td", { class: g.undecided ? "warn" : "", dataset: { key: "undecided" } }, g.undecided ?? 0),
      el("td", { class: (g.confirmed ?? 0) < g.counted ? "warn" : "", dataset: { key: "confirmed" } }, g.confirmed ?? 0),
      el("td", { dataset: { key: "not_counted" } }, g.not_counted)));
  }
  document.getElementById("capture-table").replaceChildren(head, body);
  // Undecided members count as misses: the probability is that of a capture by t_end.
  const undecided = items.reduce((sum, g) => sum + (g.undecided || 0), 0);
  const note = document.getElementById("capture-undecided");
  note.hidden = undecided === 0;
  note.textContent = undecided === 0 ? "" : `${undecided} member(s) not decided by numerics.t_end count as not captured: `
    + "the probability is that of a capture by t_end; raise numerics.t_end to decide them.";
}

async function refreshTables(c) {
  const [results, sensitivity, capture] = await Promise.all([
    allResults(), api(`${base}/sensitivity`).then((r) => r.data), api(`${base}/capture`).then((r) => r.data),
  ]);
  renderCapture(capture);
  renderFigures(c, results.items);
  renderSensitivity(sensitivity);
  renderResults(c, results);
}

let lastTables = 0;
poll(async () => {
  try {
    const { data: c } = await api(base);
    campaign = c;
    renderStatus(c);
    const done = c.counts.succeeded + c.counts.failed + c.counts.cancelled;
    const finished = !ACTIVE.has(c.status);
    // Tables and plots: on every change while running (at most every 4 s), and once when finished.
    if (finished) {
      await refreshTables(c);
      document.body.dataset.final = c.status;
      document.body.dataset.ready = "true";
      return false;
    }
    if (done !== lastDone && (Date.now() - lastTables > 4000 || lastDone < 0)) {
      lastDone = done;
      lastTables = Date.now();
      await refreshTables(c);
    }
  } catch (error) {
    showError(message, error);
    if (error.status === 404) return false;
  }
  return 2000;
});
