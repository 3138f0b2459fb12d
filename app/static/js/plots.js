// Plots: time series with uPlot (vendored), and a small canvas plotter for x-y paths and per-category lines
// (trajectories in LVLH, campaign outputs against inputs), where x is not monotonic or data is sparse.

import uPlot from "../vendor/uplot/uPlot.esm.js";
import { el, num } from "./common.js";

const DPR = () => window.devicePixelRatio || 1;

function legend(items) {
  return el("div", { class: "plot-legend" }, items.map((item) =>
    el("span", {}, el("i", { class: item.kind || "", style: { background: item.color, color: item.color } }), item.label)));
}

function withAlpha(colour, alpha) {
  if (colour.startsWith("#") && colour.length === 7) {
    const r = parseInt(colour.slice(1, 3), 16), g = parseInt(colour.slice(3, 5), 16), b = parseInt(colour.slice(5, 7), 16);
    return `rgba(${r},${g},${b},${alpha})`;
  }
  return colour;
}

/**
 * A time-series plot (uPlot) with optional marks drawn on the canvas.
 *
 * spec: {title, x: Float64Array|number[], xLabel, yLabel, height,
 *        series: [{label, values, color, width, dash, scale}], y2Label,
 *        marks: {bands: [{x0, x1, color, label}], vlines: [{x, color, label, dash}],
 *                hlines: [{y, color, label, dash}], points: [{x, y, color, label}]}}
 * Returns {plot, root}; root carries data-marks listing the marks drawn (for tests and screen readers).
 */
export function timePlot(container, spec) {
  const marks = spec.marks || {};
  const root = el("div", { class: "plot time-plot" });
  container.append(root);
  const drawn = [];
  const toCanvas = (u, value, axis) => u.valToPos(value, axis, true);

  const drawBands = (u) => {
    const { top, height } = u.bbox;
    const ctx = u.ctx;
    for (const band of marks.bands || []) {
      const x0 = toCanvas(u, band.x0, "x"), x1 = toCanvas(u, band.x1, "x");
      ctx.save();
      ctx.fillStyle = withAlpha(band.color, 0.16);
      ctx.fillRect(Math.min(x0, x1), top, Math.abs(x1 - x0), height);
      ctx.restore();
    }
  };
  const drawMarks = (u) => {
    const { left, top, width, height } = u.bbox;
    const ctx = u.ctx;
    const dpr = DPR();
    ctx.save();
    ctx.lineWidth = 1.5 * dpr;
    for (const line of marks.vlines || []) {
      const x = toCanvas(u, line.x, "x");
      ctx.strokeStyle = line.color;
      ctx.setLineDash(line.dash ? [6 * dpr, 4 * dpr] : []);
      ctx.beginPath(); ctx.moveTo(x, top); ctx.lineTo(x, top + height); ctx.stroke();
    }
    for (const line of marks.hlines || []) {
      const y = toCanvas(u, line.y, "y");
      ctx.strokeStyle = line.color;
      ctx.setLineDash(line.dash ? [6 * dpr, 4 * dpr] : []);
      ctx.beginPath(); ctx.moveTo(left, y); ctx.lineTo(left + width, y); ctx.stroke();
      if (line.text) {
        ctx.setLineDash([]);
        ctx.fillStyle = line.color;
        ctx.font = `${11 * dpr}px sans-serif`;
        ctx.fillText(line.text, left + 6 * dpr, y - 4 * dpr);
      }
    }
    ctx.setLineDash([]);
    for (const point of marks.points || []) {
      const x = toCanvas(u, point.x, "x"), y = toCanvas(u, point.y, "y");
      ctx.fillStyle = point.color;
      ctx.strokeStyle = "#fff";
      ctx.lineWidth = 2 * dpr;
      ctx.beginPath(); ctx.arc(x, y, 5.5 * dpr, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      if (point.text) {
        ctx.font = `${11 * dpr}px sans-serif`;
        ctx.fillStyle = point.color;
        const right = x + 110 * dpr > left + width;
        ctx.textAlign = right ? "right" : "left";
        ctx.fillText(point.text, x + (right ? -9 : 9) * dpr, y - 8 * dpr);
      }
    }
    ctx.restore();
    root.dataset.drawn = String(Number(root.dataset.drawn || 0) + 1);
  };

  const scales = { x: { time: false } };
  const axes = [
    { label: spec.xLabel || "time [s]", grid: { stroke: "#eef0f3" }, ticks: { stroke: "#d9dde4" } },
    { label: spec.yLabel || "", scale: "y", grid: { stroke: "#eef0f3" }, ticks: { stroke: "#d9dde4" }, size: 60 },
  ];
  if (spec.series.some((s) => s.scale === "y2")) {
    scales.y2 = { auto: true };
    axes.push({ label: spec.y2Label || "", scale: "y2", side: 1, grid: { show: false }, size: 60 });
  }
  if (spec.yRange) scales.y = { range: spec.yRange };
  const options = {
    title: spec.title,
    width: Math.max(300, container.clientWidth - 4),
    height: spec.height || 300,
    scales,
    axes,
    cursor: { drag: { x: true, y: false } },
    legend: { show: true, live: true },
    series: [
      { label: spec.xLabel || "time [s]", value: (u, v) => (v == null ? "–" : num(v, 4)) },
      ...spec.series.map((s) => ({
        label: s.label,
        stroke: s.color,
        width: s.width || 1.6,
        dash: s.dash,
        scale: s.scale || "y",
        points: { show: false },
        value: (u, v) => (v == null ? "–" : num(v, 4)),
      })),
    ],
    hooks: { drawClear: [drawBands], draw: [drawMarks] },
  };
  const data = [Array.from(spec.x), ...spec.series.map((s) => Array.from(s.values))];
  const plot = new uPlot(options, data, root);
  for (const band of marks.bands || []) drawn.push({ label: band.label, color: band.color, kind: "band" });
  for (const line of marks.vlines || []) drawn.push({ label: line.label, color: line.color, kind: line.dash ? "dash" : "" });
  for (const line of marks.hlines || []) drawn.push({ label: line.label, color: line.color, kind: line.dash ? "dash" : "" });
  for (const point of marks.points || []) drawn.push({ label: point.label, color: point.color, kind: "" });
  root.dataset.marks = [
    ...(marks.points || []).map((m) => m.id),
    ...(marks.vlines || []).map((m) => m.id),
    ...(marks.hlines || []).map((m) => m.id),
    ...(marks.bands || []).map((m) => m.id),
  ].filter(Boolean).join(" ");
  if (drawn.length) root.append(legend(drawn));
  const resize = () => plot.setSize({ width: Math.max(300, container.clientWidth - 4), height: spec.height || 300 });
  new ResizeObserver(() => resize()).observe(container);
  return { plot, root };
}

/** Round tick steps (1, 2, 5 x 10^n) covering [lo, hi]. */
export function niceTicks(lo, hi, count = 6) {
  if (!(hi > lo)) return Object.assign([lo], { step: 1 });
  const raw = (hi - lo) / count;
  const power = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * power).find((s) => s >= raw) || 10 * power;
  const ticks = [];
  for (let t = Math.ceil(lo / step) * step; t <= hi + step * 1e-9; t += step) ticks.push(Math.abs(t) < step * 1e-9 ? 0 : t);
  ticks.step = step;
  return ticks;
}

/** Tick labels with as many decimals as the step needs (99.85, 99.9, 99.95 rather than 99.9 three times). */
function tickLabel(value, step) {
  const magnitude = Math.max(Math.abs(value), step);
  if (magnitude >= 1e5 || (magnitude < 1e-3 && value !== 0)) return value.toExponential(2);
  const decimals = Math.max(0, Math.ceil(-Math.log10(step) - 1e-9) + (Math.abs(step / Math.pow(10, Math.floor(Math.log10(step))) - 2.5) < 1e-9 ? 1 : 0));
  return value.toFixed(Math.min(decimals, 8));
}

function extent(values) {
  let lo = Infinity, hi = -Infinity;
  for (const v of values) {
    if (v === null || v === undefined || !Number.isFinite(v)) continue;
    if (v < lo) lo = v;
    if (v > hi) hi = v;
  }
  return [lo, hi];
}

function pad([lo, hi], fraction = 0.06) {
  if (!Number.isFinite(lo)) return [0, 1];
  if (hi === lo) {
    const d = Math.abs(lo) > 0 ? Math.abs(lo) * 0.1 : 1;
    return [lo - d, hi + d];
  }
  const d = (hi - lo) * fraction;
  return [lo - d, hi + d];
}

/**
 * An x-y plot on a canvas: paths (trajectories) or lines with markers (one per category).
 *
 * spec: {title, xLabel, yLabel, height, equal: bool (same metres per pixel on both axes),
 *        series: [{label, x, y, color, width, dash, markers, endMarker}], categoricalX: [labels]}
 * Returns {canvas, root, redraw}.
 */
export function xyPlot(container, spec) {
  const root = el("div", { class: "plot xy" });
  if (spec.title) root.append(el("h3", {}, spec.title));
  const canvas = el("canvas", { role: "img", "aria-label": spec.title || "plot" });
  root.append(canvas);
  root.append(legend(spec.series.filter((s) => s.label).map((s) => ({ label: s.label, color: s.color, kind: s.dash ? "dash" : "" }))));
  container.append(root);
  const height = spec.height || 300;

  const redraw = () => {
    const dpr = DPR();
    const width = Math.max(240, root.clientWidth || container.clientWidth || 400);
    canvas.style.height = `${height}px`;
    canvas.width = Math.round(width * dpr);
    canvas.height = Math.round(height * dpr);
    const ctx = canvas.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, width, height);
    const margin = { left: 62, right: 14, top: 10, bottom: 40 };
    const plotW = width - margin.left - margin.right;
    const plotH = height - margin.top - margin.bottom;
    let xr = pad(extent(spec.series.flatMap((s) => Array.from(s.x))));
    let yr = pad(extent(spec.series.flatMap((s) => Array.from(s.y))));
    if (spec.categoricalX) xr = [-0.5, spec.categoricalX.length - 0.5];
    if (spec.equal) {
      // Same scale on both axes: widen the narrower range about its centre.
      const sx = (xr[1] - xr[0]) / plotW, sy = (yr[1] - yr[0]) / plotH;
      const s = Math.max(sx, sy);
      const cx = (xr[0] + xr[1]) / 2, cy = (yr[0] + yr[1]) / 2;
      xr = [cx - (s * plotW) / 2, cx + (s * plotW) / 2];
      yr = [cy - (s * plotH) / 2, cy + (s * plotH) / 2];
    }
    const px = (x) => margin.left + ((x - xr[0]) / (xr[1] - xr[0])) * plotW;
    const py = (y) => margin.top + plotH - ((y - yr[0]) / (yr[1] - yr[0])) * plotH;

    // grid and ticks
    ctx.font = "11px sans-serif";
    ctx.strokeStyle = "#eef0f3";
    ctx.fillStyle = "#667085";
    ctx.lineWidth = 1;
    const xticks = spec.categoricalX ? spec.categoricalX.map((_, i) => i) : niceTicks(xr[0], xr[1], Math.max(3, Math.round(plotW / 80)));
    const yticks = niceTicks(yr[0], yr[1], Math.max(3, Math.round(plotH / 45)));
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (const t of xticks) {
      const x = px(t);
      ctx.beginPath(); ctx.moveTo(x, margin.top); ctx.lineTo(x, margin.top + plotH); ctx.stroke();
      ctx.fillText(spec.categoricalX ? spec.categoricalX[t] : tickLabel(t, xticks.step), x, margin.top + plotH + 5);
    }
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    for (const t of yticks) {
      const y = py(t);
      ctx.beginPath(); ctx.moveTo(margin.left, y); ctx.lineTo(margin.left + plotW, y); ctx.stroke();
      ctx.fillText(tickLabel(t, yticks.step), margin.left - 6, y);
    }
    ctx.strokeStyle = "#9ca3af";
    ctx.strokeRect(margin.left, margin.top, plotW, plotH);
    // axis labels
    ctx.fillStyle = "#1d2330";
    ctx.textAlign = "center";
    ctx.textBaseline = "bottom";
    ctx.fillText(spec.xLabel || "", margin.left + plotW / 2, height - 4);
    ctx.save();
    ctx.translate(13, margin.top + plotH / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.textBaseline = "middle";
    ctx.fillText(spec.yLabel || "", 0, 0);
    ctx.restore();

    // data
    ctx.save();
    ctx.beginPath();
    ctx.rect(margin.left, margin.top, plotW, plotH);
    ctx.clip();
    for (const s of spec.series) {
      const xs = Array.from(s.x), ys = Array.from(s.y);
      ctx.strokeStyle = s.color;
      ctx.fillStyle = s.color;
      ctx.lineWidth = s.width || 1.6;
      ctx.setLineDash(s.dash ? [5, 4] : []);
      if (s.line !== false) {
        ctx.beginPath();
        let started = false;
        for (let i = 0; i < xs.length; i++) {
          if (!Number.isFinite(xs[i]) || !Number.isFinite(ys[i])) { started = false; continue; }
          if (!started) { ctx.moveTo(px(xs[i]), py(ys[i])); started = true; } else ctx.lineTo(px(xs[i]), py(ys[i]));
        }
        ctx.stroke();
      }
      ctx.setLineDash([]);
      if (s.markers) {
        for (let i = 0; i < xs.length; i++) {
          if (!Number.isFinite(xs[i]) || !Number.isFinite(ys[i])) continue;
          ctx.beginPath(); ctx.arc(px(xs[i]), py(ys[i]), 3.2, 0, 2 * Math.PI); ctx.fill();
        }
      }
      if (s.endMarker && xs.length) {
        const i = xs.length - 1;
        ctx.beginPath(); ctx.arc(px(xs[i]), py(ys[i]), 4, 0, 2 * Math.PI); ctx.fill();
      }
    }
    ctx.restore();
    root.dataset.series = String(spec.series.length);
    root.dataset.drawn = String(Number(root.dataset.drawn || 0) + 1);
  };
  redraw();
  let lastWidth = root.clientWidth;
  new ResizeObserver(() => {
    if (root.clientWidth !== lastWidth) { lastWidth = root.clientWidth; redraw(); }
  }).observe(root);
  return { canvas, root, redraw };
}
