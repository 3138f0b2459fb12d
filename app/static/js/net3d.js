// The 3D view of the net: plays the deployment from the stored snapshots (GET /v1/simulations/{id}/snapshots).
// Every cable is drawn as its polyline (knot, interior points, knot), so the curved cables of ANCF runs and
// of refined mass-spring runs show as curves. LVLH axes are used as they are, with x (radial) up.
// three.js (vendored) renders with WebGL; without WebGL the view falls back to a 2D-canvas projection.

import * as THREE from "../vendor/three/three.subset.min.js";
import { OrbitControls } from "../vendor/three/three.subset.min.js";
import { targetState, toLvlh } from "./target3d.js";

const CABLE = 0x7dd3fc;
const KNOT = 0xe2e8f0;
const BULLET = 0xf97316;
const COM_PATH = 0xfacc15;
const TARGET = 0x22d3ee;
const BODY = "#f472b6";
const BODY_EDGE = "#9d174d";
const DOUBLE_SIDE = 2; // THREE.DoubleSide: the body's faces are drawn whichever way they are wound

/** Flatten snapshots to one Float32Array per instant, the segment index list and the knot indices. */
function prepare(snapshots) {
  const frames = snapshots.points.map((points) => {
    const flat = new Float32Array(points.length * 3);
    points.forEach((p, i) => { flat[3 * i] = p[0]; flat[3 * i + 1] = p[1]; flat[3 * i + 2] = p[2]; });
    return flat;
  });
  const segments = [];
  const knots = new Set();
  for (const line of snapshots.polylines) {
    for (let k = 0; k + 1 < line.length; k++) segments.push(line[k], line[k + 1]);
    if (line.length) { knots.add(line[0]); knots.add(line[line.length - 1]); }
  }
  const box = { min: [Infinity, Infinity, Infinity], max: [-Infinity, -Infinity, -Infinity] };
  for (const flat of frames) {
    for (let i = 0; i < flat.length; i += 3) {
      for (let a = 0; a < 3; a++) {
        if (flat[i + a] < box.min[a]) box.min[a] = flat[i + a];
        if (flat[i + a] > box.max[a]) box.max[a] = flat[i + a];
      }
    }
  }
  return { frames, segments, knots: [...knots], box };
}

const times0 = (snapshots) => snapshots.time[0] || 0;
const timesEnd = (snapshots) => snapshots.time[snapshots.time.length - 1] || 0;

function include(box, point) {
  if (!point) return;
  for (let a = 0; a < 3; a++) {
    box.min[a] = Math.min(box.min[a], point[a]);
    box.max[a] = Math.max(box.max[a], point[a]);
  }
}

/** Linear interpolation of the net between the two snapshots around time t. */
function interpolate(prepared, times, t, out) {
  const n = times.length;
  if (t <= times[0]) { out.set(prepared.frames[0]); return 0; }
  if (t >= times[n - 1]) { out.set(prepared.frames[n - 1]); return n - 1; }
  let hi = 1;
  while (hi < n - 1 && times[hi] < t) hi++;
  const lo = hi - 1;
  const w = (t - times[lo]) / (times[hi] - times[lo] || 1);
  const a = prepared.frames[lo], b = prepared.frames[hi];
  for (let i = 0; i < out.length; i++) out[i] = a[i] + w * (b[i] - a[i]);
  return w < 0.5 ? lo : hi;
}

/** Value of a sampled series at time t (linear), for the bullets and the centre of mass. */
function sample(time, values, t) {
  let lo = 0, hi = time.length - 1;
  if (t <= time[0]) return values[0];
  if (t >= time[hi]) return values[hi];
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (time[mid] <= t) lo = mid; else hi = mid; }
  const w = (t - time[lo]) / (time[hi] - time[lo] || 1);
  return values[lo] + w * (values[hi] - values[lo]);
}

function webglAvailable() {
  try {
    const canvas = document.createElement("canvas");
    return Boolean(canvas.getContext("webgl2") || canvas.getContext("webgl"));
  } catch {
    return false;
  }
}

/**
 * Mount the view in `container`. `series` is the time-series columns (for bullets and the CoM path).
 * Options: `target`, an LVLH point marked (the approach's target distance without a target body); `body`,
 * the target body of a capture run {shape, mesh (target3d.targetMesh)}, placed from the series at each time.
 * Returns {setTime(t), times, start, end, renderer: "webgl"|"canvas2d"}.
 */
export function netView(container, snapshots, series, { onFrame, target, body } = {}) {
  const prepared = prepare(snapshots);
  include(prepared.box, target);
  if (body) {
    for (const t of [times0(snapshots), timesEnd(snapshots)]) {
      const { position } = targetState(series, t);
      include(prepared.box, position.map((v) => v - body.mesh.radius));
      include(prepared.box, position.map((v) => v + body.mesh.radius));
    }
    container.dataset.targetShape = body.shape;
  }
  const times = snapshots.time;
  const pointCount = snapshots.points[0]?.length || 0;
  const current = new Float32Array(pointCount * 3);
  const overlay = document.createElement("div");
  overlay.className = "overlay mono";
  const key = document.createElement("div");
  key.className = "axes-key";
  key.innerHTML = '<span style="color:#f87171">x radial (up)</span><br><span style="color:#4ade80">y along-track</span><br>' +
    '<span style="color:#60a5fa">z orbit normal</span><br><span style="color:#f97316">● bullets</span> <span style="color:#facc15">— CoM path</span>' +
    (target ? '<br><span style="color:#22d3ee">● target</span>' : "") +
    (body ? `<br><span style="color:${BODY}">■ target (${body.shape})</span>` : "");
  container.dataset.points = String(pointCount);
  container.dataset.polylines = String(snapshots.polylines.length);
  container.dataset.maxPolylineLength = String(Math.max(0, ...snapshots.polylines.map((l) => l.length)));
  container.dataset.snapshots = String(times.length);

  const bulletsAt = (t) => [0, 1, 2, 3].filter((b) => series[`bullet${b}_x`]).map((b) =>
    ["x", "y", "z"].map((axis) => sample(series.time, series[`bullet${b}_${axis}`], t)));
  const view = webglAvailable() ? webglView() : canvasView();
  container.append(overlay, key);
  container.dataset.renderer = view.renderer;

  /** The body's LVLH state at t, also written on the container (for tests: what was drawn). */
  const bodyAt = (t) => {
    const state = targetState(series, t);
    container.dataset.targetPosition = state.position.map((v) => v.toFixed(6)).join(",");
    container.dataset.targetQuaternion = state.quaternion.map((v) => v.toFixed(6)).join(",");
    return state;
  };

  function describe(t, index) {
    overlay.textContent = `t = ${t.toFixed(3)} s · snapshot ${index + 1}/${times.length} · ${pointCount} points, ${snapshots.polylines.length} cables`;
    container.dataset.frame = String(index);
    container.dataset.time = t.toFixed(4);
    if (onFrame) onFrame(t, index);
  }

  // ------------------------------------------------------------------------------------------- WebGL
  function webglView() {
    const width = container.clientWidth || 600, height = container.clientHeight || 460;
    const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setSize(width, height);
    renderer.setClearColor(0x0b1220, 1);
    container.append(renderer.domElement);

    const scene = new THREE.Scene();
    const position = new THREE.BufferAttribute(current, 3);
    position.setUsage(THREE.DynamicDrawUsage);
    const cables = new THREE.BufferGeometry();
    cables.setAttribute("position", position);
    cables.setIndex(prepared.segments);
    scene.add(new THREE.LineSegments(cables, new THREE.LineBasicMaterial({ color: CABLE })));
    const knots = new THREE.BufferGeometry();
    knots.setAttribute("position", position);
    knots.setIndex(prepared.knots);
    scene.add(new THREE.Points(knots, new THREE.PointsMaterial({ color: KNOT, size: 3, sizeAttenuation: false })));

    const size = Math.max(...prepared.box.max.map((v, a) => v - prepared.box.min[a]), 1);
    const bulletMeshes = [0, 1, 2, 3].map(() => {
      const mesh = new THREE.Mesh(new THREE.SphereGeometry(size * 0.012, 12, 8), new THREE.MeshBasicMaterial({ color: BULLET }));
      scene.add(mesh);
      return mesh;
    });
    if (series.com_x) {
      const n = series.time.length;
      const path = new Float32Array(n * 3);
      for (let i = 0; i < n; i++) { path[3 * i] = series.com_x[i]; path[3 * i + 1] = series.com_y[i]; path[3 * i + 2] = series.com_z[i]; }
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute("position", new THREE.BufferAttribute(path, 3));
      const indices = [];
      for (let i = 0; i + 1 < n; i++) indices.push(i, i + 1);
      geometry.setIndex(indices);
      scene.add(new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: COM_PATH })));
    }
    scene.add(new THREE.AxesHelper(Math.max(1, size * 0.15)));
    if (target) {
      const marker = new THREE.Mesh(new THREE.SphereGeometry(size * 0.025, 16, 12), new THREE.MeshBasicMaterial({ color: TARGET }));
      marker.position.set(target[0], target[1], target[2]);
      scene.add(marker);
    }
    let bodyGroup = null;
    if (body) {
      const vertices = new THREE.BufferAttribute(body.mesh.positions, 3);
      const faces = new THREE.BufferGeometry();
      faces.setAttribute("position", vertices);
      faces.setIndex(body.mesh.triangles);
      const edges = new THREE.BufferGeometry();
      edges.setAttribute("position", vertices);
      edges.setIndex(body.mesh.lines);
      bodyGroup = new THREE.Group();
      bodyGroup.add(new THREE.Mesh(faces, new THREE.MeshBasicMaterial({ color: BODY, side: DOUBLE_SIDE })));
      bodyGroup.add(new THREE.LineSegments(edges, new THREE.LineBasicMaterial({ color: BODY_EDGE })));
      scene.add(bodyGroup);
    }

    const centre = new THREE.Vector3(...prepared.box.min.map((v, a) => (v + prepared.box.max[a]) / 2));
    const fov = 40;
    const radius = 0.5 * Math.hypot(...prepared.box.max.map((v, a) => v - prepared.box.min[a])) || 1;
    const camera = new THREE.PerspectiveCamera(fov, width / height, radius / 1000, radius * 200);
    camera.up.set(1, 0, 0); // LVLH x (radial) up
    const direction = new THREE.Vector3(0.45, -0.75, 1.0).normalize();
    const fit = radius / Math.sin((Math.PI / 180) * (fov / 2)) / Math.min(1, width / height);
    camera.position.copy(centre).addScaledVector(direction, 1.05 * fit);
    camera.lookAt(centre);
    const controls = new OrbitControls(camera, renderer.domElement);
    controls.target.copy(centre);
    controls.update();

    let dirty = true;
    controls.addEventListener("change", () => { dirty = true; });
    const loop = () => {
      if (dirty) { renderer.render(scene, camera); dirty = false; container.dataset.rendered = String(Number(container.dataset.rendered || 0) + 1); }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
    new ResizeObserver(() => {
      const w = container.clientWidth, h = container.clientHeight;
      if (!w || !h) return;
      renderer.setSize(w, h);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
      dirty = true;
    }).observe(container);

    return {
      renderer: "webgl",
      draw(t) {
        const index = interpolate(prepared, times, t, current);
        position.needsUpdate = true;
        bulletsAt(t).forEach((p, b) => bulletMeshes[b].position.set(p[0], p[1], p[2]));
        if (bodyGroup) {
          const { position: p, quaternion: q } = bodyAt(t);
          bodyGroup.position.set(p[0], p[1], p[2]);
          bodyGroup.quaternion.set(q[1], q[2], q[3], q[0]); // three.js orders (x, y, z, w)
        }
        dirty = true;
        return index;
      },
    };
  }

  // ------------------------------------------------------------------------- 2D canvas (no WebGL)
  function canvasView() {
    const canvas = document.createElement("canvas");
    container.append(canvas);
    let yaw = -0.6, pitch = 0.35;
    let lastT = times[0] || 0;
    const centre = prepared.box.min.map((v, a) => (v + prepared.box.max[a]) / 2);
    const size = Math.max(...prepared.box.max.map((v, a) => v - prepared.box.min[a]), 1);
    // screen right = rotated y (along-track), screen up = x (radial), depth = z
    const project = (x, y, z, w, h) => {
      const dy = y - centre[1], dz = z - centre[2], dx = x - centre[0];
      const r1 = dy * Math.cos(yaw) - dz * Math.sin(yaw);
      const d1 = dy * Math.sin(yaw) + dz * Math.cos(yaw);
      const u2 = dx * Math.cos(pitch) - d1 * Math.sin(pitch);
      const scale = (0.8 * Math.min(w, h)) / size;
      return [w / 2 + r1 * scale, h / 2 - u2 * scale];
    };
    const paint = (t) => {
      const dpr = window.devicePixelRatio || 1;
      const w = container.clientWidth || 600, h = container.clientHeight || 460;
      canvas.width = w * dpr; canvas.height = h * dpr;
      canvas.style.width = `${w}px`; canvas.style.height = `${h}px`;
      const ctx = canvas.getContext("2d");
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      ctx.fillStyle = "#0b1220"; ctx.fillRect(0, 0, w, h);
      ctx.strokeStyle = "#7dd3fc"; ctx.lineWidth = 1;
      ctx.beginPath();
      const s = prepared.segments;
      for (let k = 0; k < s.length; k += 2) {
        const a = project(current[3 * s[k]], current[3 * s[k] + 1], current[3 * s[k] + 2], w, h);
        const b = project(current[3 * s[k + 1]], current[3 * s[k + 1] + 1], current[3 * s[k + 1] + 2], w, h);
        ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]);
      }
      ctx.stroke();
      if (body) {
        const { position, quaternion } = bodyAt(t);
        const v = body.mesh.positions;
        const screen = [];
        for (let i = 0; i < v.length; i += 3) screen.push(project(...toLvlh(quaternion, position, v[i], v[i + 1], v[i + 2]), w, h));
        ctx.fillStyle = BODY;
        const tri = body.mesh.triangles;
        for (let k = 0; k < tri.length; k += 3) { // one path each: mixed windings would cancel in one path
          ctx.beginPath();
          ctx.moveTo(...screen[tri[k]]); ctx.lineTo(...screen[tri[k + 1]]); ctx.lineTo(...screen[tri[k + 2]]);
          ctx.fill();
        }
        ctx.strokeStyle = BODY_EDGE;
        ctx.beginPath();
        const lines = body.mesh.lines;
        for (let k = 0; k < lines.length; k += 2) { ctx.moveTo(...screen[lines[k]]); ctx.lineTo(...screen[lines[k + 1]]); }
        ctx.stroke();
      }
      if (target) {
        const q = project(target[0], target[1], target[2], w, h);
        ctx.fillStyle = "#22d3ee";
        ctx.beginPath(); ctx.arc(q[0], q[1], 5, 0, 2 * Math.PI); ctx.fill();
      }
      ctx.fillStyle = "#f97316";
      for (const p of bulletsAt(t)) {
        const q = project(p[0], p[1], p[2], w, h);
        ctx.beginPath(); ctx.arc(q[0], q[1], 4, 0, 2 * Math.PI); ctx.fill();
      }
      container.dataset.rendered = String(Number(container.dataset.rendered || 0) + 1);
    };
    let drag = null;
    canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      yaw += (e.clientX - drag[0]) * 0.01; pitch += (e.clientY - drag[1]) * 0.01;
      drag = [e.clientX, e.clientY];
      paint(lastT);
    });
    canvas.addEventListener("pointerup", () => { drag = null; });
    return {
      renderer: "canvas2d",
      draw(t) {
        const index = interpolate(prepared, times, t, current);
        lastT = t;
        paint(t);
        return index;
      },
    };
  }

  return {
    renderer: view.renderer,
    times,
    start: times[0] || 0,
    end: times[times.length - 1] || 0,
    setTime(t) {
      const index = view.draw(t);
      describe(t, index);
      return index;
    },
  };
}
