// One run: status and progress (polled), inputs and metrics, the area curve with the four metrics marked,
// the centre of mass and the bullets in LVLH, the net in 3D, tension and energy, the scenario, downloads.
// A capture run (a target in the scenario) also gets its capture outcome, the target body in the 3D view
// and the contact timeline (contact force and contact points against time).
// Data: GET /v1/simulations/{id}, /timeseries, /snapshots.

import {
  ACTIVE, api, duration, el, initChrome, METRIC_LABELS, num, percent, poll, showError, statusBadge, when,
} from "./common.js";
import { netView } from "./net3d.js";
import { timePlot, xyPlot } from "./plots.js";
import { hasTargetSeries, targetMesh } from "./target3d.js";

initChrome("simulations");

const id = decodeURIComponent(location.pathname.split("/").filter(Boolean).pop());
const base = `/v1/simulations/${encodeURIComponent(id)}`;
document.getElementById("sim-id").textContent = id;
document.title = `Simulation ${id.slice(0, 8)} · tethernet`;
const message = document.getElementById("sim-message");

const COLOURS = {
  area: "#2563eb", max: "#dc2626", deploy: "#9333ea", threshold: "#ea580c", period: "#16a34a", designed: "#9ca3af",
  com: "#111827", bullets: ["#dc2626", "#2563eb", "#16a34a", "#9333ea"],
};

let rendered = false;

/** LVLH position of the target when the scenario gives a target distance: (0, +-D, 0). */
function targetOf(scenario) {
  const approach = scenario?.approach || {};
  if (approach.target_distance == null) return null;
  const sign = approach.direction === "-v_bar" ? -1 : 1;
  const offset = approach.net_gun_offset || [0, 0, 0];
  return { distance: approach.target_distance, position: [0, sign * approach.target_distance, 0], offset };
}

/** The capture outcome of a run with a target (sim.capture.outcome) as metric cards. */
// Each capture figure carries its estimated error (``bar``) like the four metrics, but no limit: only the
// outcome enters the accuracy guarantee (sim.accuracy.CAPTURE_FIGURES).
function captureCards(m, card, bar) {
  const outcome = m.captured ? "captured" : m.capture_outcome;
  return [
    card("capture_outcome", outcome, "", m.captured ? [`held from ${num(m.captured_time)} s`, bar("captured_time")] : {
      passed: "the net went past the target", bounced: "the net bounced off", undecided: "not decided before t_end",
    }[m.capture_outcome] || ""),
    card("first_contact_time", [num(m.first_contact_time), bar("first_contact_time")], m.first_contact_time != null ? "s" : "",
      m.first_contact_time == null ? "no contact" : [`net area then ${num(m.area_at_first_contact)} m²`, bar("area_at_first_contact")]),
    card("peak_contact_force", [num(m.peak_contact_force), bar("peak_contact_force")], "N",
      [`up to ${m.contact_points_max ?? "–"} contact points at once`, bar("contact_points_max")]),
    card("target_delta_v", [num(m.target_delta_v), bar("target_delta_v")], "m/s", [`final spin ${num(m.target_spin_final)} rad/s`, bar("target_spin_final")]),
  ];
}

function renderHeader(sim) {
  document.getElementById("sim-status").replaceChildren(statusBadge(sim.status, sim.progress),
    ACTIVE.has(sim.status) ? el("span", { class: "muted small" }, ` ${(100 * (sim.progress || 0)).toFixed(0)} % of t_end simulated`) : "");
  const actions = document.getElementById("sim-actions");
  actions.replaceChildren();
  if (ACTIVE.has(sim.status)) {
    actions.append(el("button", { type: "button", class: "danger", onclick: async () => {
      try { await api(base, { method: "DELETE" }); } catch (error) { showError(message, error); }
    } }, "cancel run"));
  }
  const i = sim.inputs;
  const rows = [
    ["engine", i.engine], ["material", i.material], ["knots per side N", i.knots_per_side],
    ["net side", `${num(i.net_side)} m`], ["mesh length", `${num(i.mesh_length)} m`],
    ["cable diameter", `${num(i.cable_diameter)} m`], ["bullet mass", `${num(i.bullet_mass)} kg`],
    ["shooting speed", `${num(i.speed)} m/s`], ["shooting angle", `${num(i.shooting_angle)} deg`],
    ["t_end", `${num(i.t_end)} s`], ["submitted", when(sim.created_at)],
    ["run time", sim.started_at ? duration(sim.started_at, sim.finished_at) : "–"],
    ["attempts", sim.stats?.attempts ?? "–"], ["steps", sim.stats?.steps ?? "–"],
    ["time step", sim.stats?.time_step ? `${num(sim.stats.time_step)} s` : "–"],
  ];
  document.getElementById("inputs").replaceChildren(...rows.flatMap(([k, v]) => [el("dt", {}, k), el("dd", {}, v)]));

  const m = sim.metrics;
  const cards = document.getElementById("metrics");
  cards.replaceChildren();
  if (m) {
    const card = (key, value, unit, extra) => el("div", { class: "card", dataset: { metric: key } },
      el("div", { class: "k" }, (METRIC_LABELS[key] || [key])[0]),
      el("div", { class: "v" }, value, unit ? el("small", {}, ` ${unit}`) : "", extra ? el("div", { class: "k" }, extra) : ""));
    // numerics.verify: the relative change of each metric on halving the step, shown as its error bar; else
    // the accuracy guarantee's estimated error (its comparison with the companion run), against the limit.
    const bar = (key) => m.numerical_error && m.numerical_error[key] != null
      ? el("span", { class: "error-bar", dataset: { errorBar: key } }, ` ± ${percent(m.numerical_error[key], 2)}`)
      : m.estimated_error && m.estimated_error[key] != null
        ? el("small", { class: "estimated-error", dataset: { estimatedError: key } }, ` est. error ${percent(m.estimated_error[key], 2)}`)
        : "";
    const flag = (key, ok, yes, no) => el("li", { class: ok ? "flag ok" : "flag warn", dataset: { flag: key, value: String(ok) } },
      ok ? yes : no);
    cards.append(el("ul", { class: "quality", id: "quality" },
      flag("converged", m.converged === true, "converged: within 0.5 % / 1 % of a 4× smaller step",
        "not converged: the accuracy guarantee was not established (see docs/simulation.md)"),
      // Whether the stored samples resolve the metrics (metrics.sampling_error: each read from every other sample).
      ...(m.sampling_resolved == null ? [] : [flag("sampling_resolved", m.sampling_resolved,
        "the samples resolve the metrics", "the samples do not resolve the metrics: reduce numerics.output_interval")]),
      flag("effective_period_complete", m.effective_period_complete !== false, "effective window closed before the run ended",
        "effective window still open at t_end: the effective period is a lower bound"),
      flag("peak_found", m.peak_found !== false, "area peak found", "no peak before t_end"),
      flag("energy_balance_error", (m.energy_balance_error ?? 1) <= 0.005, `energy balance error ${percent(m.energy_balance_error, 3)}`,
        `energy balance error ${percent(m.energy_balance_error, 3)}`),
      // With a target: whether the runs the result was compared with reached its capture outcome too.
      ...(m.capture_outcome == null ? [] : [flag("capture_outcome_confirmed", m.capture_outcome_confirmed === true,
        "capture outcome confirmed by the runs compared with it",
        m.capture_outcome_confirmed === false ? "capture outcome not confirmed: a run compared with it reached another"
          : "capture outcome not confirmed: no run was compared with it")]),
    ));
    cards.append(
      card("max_area", [num(m.max_area), bar("max_area")], "m²", m.designed_area ? `${percent(m.max_area / m.designed_area, 1)} of the designed ${num(m.designed_area)} m²` : ""),
      card("deployment_time", [num(m.deployment_time), bar("deployment_time")], "s", m.peak_found === false ? "no peak found before t_end" : "time of the largest area"),
      card("travelling_distance", [num(m.travelling_distance), bar("travelling_distance")], "m", "centre of mass at the deployment time"),
      card("effective_period", [num(m.effective_period), bar("effective_period")], "s", m.effective_start != null ? `area ≥ ${num(m.effective_threshold)} m² from ${num(m.effective_start)} to ${num(m.effective_end)} s` : ""),
      // The largest tension and strain carry their estimated error too, without a limit (sim.accuracy.PEAK_FIGURES).
      card("peak_tension", [num(m.peak_tension), bar("peak_tension")], "N",
        m.cable_broken ? "a cable passed its elongation at break" : [`peak strain ${num(m.peak_strain)}`, bar("peak_strain")]),
      card("energy_balance_error", percent(m.energy_balance_error, 3), "", "relative energy balance error"),
    );
    if (m.capture_outcome != null) cards.append(...captureCards(m, card, bar));
    const target = targetOf(sim.scenario);
    if (target) {
      cards.append(card("capture_time", num(m.capture_time), m.capture_time != null ? "s" : "",
        m.capture_time == null ? `the net does not reach the target ${num(target.distance)} m away`
          : `net at the target ${num(target.distance)} m away; ${m.capture_in_window ? "inside" : "outside"} the effective period`));
    }
  } else if (sim.status === "failed" || sim.status === "cancelled") {
    cards.append(el("div", { class: "message error" }, el("strong", {}, sim.status), ": ", sim.error?.message || "",
      sim.error?.field ? [" (field ", el("code", {}, sim.error.field), ")"] : ""));
  } else {
    cards.append(el("div", { class: "muted" }, "metrics appear when the run has succeeded"));
  }

  const links = document.getElementById("downloads");
  links.replaceChildren(el("span", { class: "muted" }, "download:"),
    el("a", { href: `${base}`, target: "_blank" }, "simulation (JSON)"));
  if (sim.status === "succeeded") {
    links.append(
      el("a", { href: `${base}/timeseries?format=csv`, download: `${id}-timeseries.csv`, id: "download-csv" }, "time series (CSV)"),
      el("a", { href: `${base}/timeseries?format=json`, target: "_blank", id: "download-timeseries-json" }, "time series (JSON)"),
      el("a", { href: `${base}/snapshots`, target: "_blank", id: "download-snapshots" }, "snapshots (JSON)"),
    );
  }
  document.getElementById("scenario").textContent = JSON.stringify(sim.scenario, null, 2);
}

document.getElementById("copy-scenario").addEventListener("click", async () => {
  try { await navigator.clipboard.writeText(document.getElementById("scenario").textContent); } catch { /* not allowed */ }
});

function areaPlot(columns, m) {
  const marks = { bands: [], vlines: [], hlines: [], points: [] };
  if (m.effective_start != null && m.effective_end != null) {
    marks.bands.push({ id: "effective-period", x0: m.effective_start, x1: m.effective_end, color: COLOURS.period,
      label: `effective period ${num(m.effective_period)} s (${num(m.effective_start)}–${num(m.effective_end)} s)` });
  }
  if (m.effective_threshold != null) {
    marks.hlines.push({ id: "threshold", y: m.effective_threshold, color: COLOURS.threshold, dash: true,
      label: `effective threshold ${num(m.effective_threshold)} m² (80 % of the designed area)`, text: `${num(m.effective_threshold)} m²` });
  }
  if (m.designed_area != null) {
    marks.hlines.push({ id: "designed-area", y: m.designed_area, color: COLOURS.designed, dash: true, label: `designed area ${num(m.designed_area)} m²` });
  }
  if (m.deployment_time != null) {
    marks.vlines.push({ id: "deployment-time", x: m.deployment_time, color: COLOURS.deploy, dash: true, label: `deployment time ${num(m.deployment_time)} s` });
  }
  if (m.capture_time != null) {
    marks.vlines.push({ id: "capture-time", x: m.capture_time, color: "#0891b2", label: `capture time ${num(m.capture_time)} s (net at the target)` });
  }
  if (m.max_area != null && m.deployment_time != null) {
    marks.points.push({ id: "max-area", x: m.deployment_time, y: m.max_area, color: COLOURS.max,
      label: `maximum area ${num(m.max_area)} m²`, text: `max ${num(m.max_area)} m² at ${num(m.deployment_time)} s` });
  }
  const top = Math.max(m.designed_area || 0, m.max_area || 0, ...columns.area) * 1.08;
  return timePlot(document.getElementById("area-plot"), {
    x: columns.time,
    xLabel: "time since the shot [s]",
    yLabel: "net area [m²]",
    height: 330,
    yRange: [0, top],
    series: [{ label: "area [m²]", values: columns.area, color: COLOURS.area, width: 2 }],
    marks,
  });
}

function pathPlots(columns, m, target, hasBody) {
  const bullets = [0, 1, 2, 3].filter((b) => columns[`bullet${b}_x`]);
  const axis = { x: 0, y: 1, z: 2 };
  for (const [box, vertical, label] of [["path-yx", "x", "x (radial) [m]"], ["path-yz", "z", "z (orbit normal) [m]"]]) {
    xyPlot(document.getElementById(box), {
      title: `${vertical === "x" ? "y–x" : "y–z"} projection`,
      xLabel: "y (along-track, V-bar) [m]",
      yLabel: label,
      height: 230,
      equal: true,
      series: [
        ...bullets.map((b) => ({ label: `bullet ${b}`, x: columns[`bullet${b}_y`], y: columns[`bullet${b}_${vertical}`], color: COLOURS.bullets[b], width: 1.3, endMarker: true })),
        { label: "centre of mass", x: columns.com_y, y: columns[`com_${vertical}`], color: COLOURS.com, width: 2.6, endMarker: true },
        ...(hasBody ? [{ label: "target centre", x: columns.target_y, y: columns[`target_${vertical}`], color: "#db2777", width: 2, endMarker: true }]
          : target ? [{ label: `target (${num(target.distance)} m)`, x: [target.position[1]], y: [target.position[axis[vertical]]], color: "#0891b2", line: false, markers: true }] : []),
      ],
    });
  }
}

/** Contact force and number of contact points against time (a capture run), first contact and hold marked. */
function contactPlot(columns, m) {
  const marks = { vlines: [] };
  if (m.first_contact_time != null) {
    marks.vlines.push({ id: "first-contact", x: m.first_contact_time, color: "#0891b2", dash: true, label: `first contact ${num(m.first_contact_time)} s` });
  }
  if (m.captured_time != null) {
    marks.vlines.push({ id: "captured-time", x: m.captured_time, color: "#16a34a", label: `held from ${num(m.captured_time)} s (captured)` });
  }
  const { plot, root } = timePlot(document.getElementById("contact-plot"), {
    x: columns.time,
    yLabel: "contact force [N]",
    y2Label: "contact points [–]",
    height: 260,
    series: [
      { label: "largest total normal force [N]", values: columns.contact_force, color: "#db2777", width: 1.6 },
      { label: "contact points [–]", values: columns.contact_count, color: "#4b5563", width: 1.2, scale: "y2" },
    ],
    marks,
  });
  root.dataset.points = String(plot.data[0].length);
  root.dataset.peakForce = String(Math.max(...plot.data[1]));
}

function tensionPlot(columns) {
  timePlot(document.getElementById("tension-plot"), {
    x: columns.time,
    yLabel: "largest tension [N]",
    y2Label: "largest strain [–]",
    height: 260,
    series: [
      { label: "tension [N]", values: columns.tension, color: "#dc2626", width: 1.6 },
      ...(columns.strain ? [{ label: "strain [–]", values: columns.strain, color: "#6b7280", width: 1.2, dash: [4, 3], scale: "y2" }] : []),
    ],
  });
}

function energyPlot(columns) {
  const names = [
    ["energy_kinetic", "kinetic", "#2563eb"], ["energy_elastic", "elastic", "#16a34a"],
    ["energy_dissipated", "dissipated", "#ea580c"], ["energy_external_work", "work of external forces", "#9333ea"],
  ].filter(([key]) => columns[key]);
  const series = names.map(([key, label, color]) => ({ label: `${label} [J]`, values: columns[key], color }));
  if (columns.energy_kinetic && columns.energy_elastic && columns.energy_dissipated) {
    const work = columns.energy_external_work || columns.time.map(() => 0);
    const total = columns.time.map((_, i) => columns.energy_kinetic[i] + columns.energy_elastic[i] + columns.energy_dissipated[i] - work[i]);
    series.push({ label: "balance K + U + D − W [J]", values: total, color: "#111827", dash: [5, 4], width: 1.2 });
  }
  timePlot(document.getElementById("energy-plot"), { x: columns.time, yLabel: "energy [J]", height: 260, series });
}

function player(view, m) {
  const scrub = document.getElementById("scrub");
  const label = document.getElementById("snap-time");
  const button = document.getElementById("play");
  const speed = document.getElementById("play-speed");
  const steps = 1000;
  scrub.max = String(steps);
  const toT = (v) => view.start + (view.end - view.start) * (v / steps);
  const toV = (t) => Math.round(((t - view.start) / (view.end - view.start || 1)) * steps);
  const show = (t) => { view.setTime(t); label.textContent = `t = ${t.toFixed(3)} s`; scrub.value = String(toV(t)); };
  let playing = false, t = view.start, last = 0;
  const frame = (now) => {
    if (!playing) return;
    t += ((now - last) / 1000) * parseFloat(speed.value);
    last = now;
    if (t >= view.end) { t = view.end; playing = false; button.textContent = "▶ play"; }
    show(t);
    if (playing) requestAnimationFrame(frame);
  };
  button.addEventListener("click", () => {
    playing = !playing;
    button.textContent = playing ? "❚❚ pause" : "▶ play";
    if (playing) {
      if (t >= view.end) t = view.start;
      last = performance.now();
      requestAnimationFrame(frame);
    }
  });
  scrub.addEventListener("input", () => { playing = false; button.textContent = "▶ play"; t = toT(Number(scrub.value)); show(t); });
  // Start on the most opened net (the deployment time), the picture a reader wants first.
  t = m.deployment_time != null ? Math.min(Math.max(m.deployment_time, view.start), view.end) : view.end;
  show(t);
}

async function renderResults(sim) {
  rendered = true;
  document.getElementById("results").hidden = false;
  const [{ data: ts }, snapshots] = await Promise.all([
    api(`${base}/timeseries?format=json`),
    api(`${base}/snapshots`).then((r) => r.data).catch((error) => ({ error })),
  ]);
  const columns = ts.columns;
  const m = sim.metrics || {};
  const target = targetOf(sim.scenario);
  const body = sim.scenario?.target && hasTargetSeries(columns)
    ? { shape: sim.scenario.target.shape, mesh: targetMesh(sim.scenario.target) } : null;
  // Each panel on its own: a failure in one shows in that panel and leaves the others drawn.
  const section = (boxId, draw) => {
    try {
      draw();
    } catch (error) {
      console.error(boxId, error);
      document.getElementById(boxId).append(el("div", { class: "message error" }, `could not draw: ${error.message}`));
      document.body.dataset.drawErrors = `${document.body.dataset.drawErrors || ""} ${boxId}`.trim();
    }
  };
  section("area-plot", () => areaPlot(columns, m));
  section("paths-panel", () => pathPlots(columns, m, target, Boolean(body)));
  if (columns.contact_force && columns.contact_count) {
    document.getElementById("contact-panel").hidden = false;
    section("contact-plot", () => contactPlot(columns, m));
  }
  section("tension-plot", () => tensionPlot(columns));
  section("energy-plot", () => energyPlot(columns));
  const container = document.getElementById("net3d");
  if (snapshots.error || !snapshots.time?.length) {
    container.replaceChildren(el("div", { class: "overlay" }, snapshots.error ? `snapshots: ${snapshots.error.message}` : "this run stored no snapshots (numerics.snapshot_count = 0)"));
    container.dataset.renderer = "none";
    for (const id of ["play", "scrub"]) document.getElementById(id).disabled = true;
  } else {
    section("net3d-panel", () => player(netView(container, snapshots, columns, { target: body ? null : target?.position, body }), m));
  }
  document.body.dataset.ready = "true";
}

poll(async () => {
  try {
    const { data: sim } = await api(base);
    renderHeader(sim);
    if (sim.status === "succeeded" && !rendered) await renderResults(sim);
    if (!ACTIVE.has(sim.status)) {
      document.body.dataset.final = sim.status;
      return false;
    }
  } catch (error) {
    showError(message, error);
    if (error.status === 404) return false;
  }
  return 1000;
});
