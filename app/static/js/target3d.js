// The target body of a capture run in the 3D view: its shape as a triangle mesh with outline edges in body
// axes (sphere; cylinder with its axis along body z; box with its edges along body x, y, z, as in
// sim.capture.target), and its LVLH position and body-to-LVLH attitude at any time from the stored time
// series (target_x, target_y, target_z, target_qw ... target_qz), so that both renderers draw the same body.

const RINGS = 24; // segments of a circle: the outlines show the spin, the silhouette stays round enough

function circle(out, lines, radius, z, axis = "z") {
  const first = out.length / 3;
  for (let k = 0; k < RINGS; k++) {
    const a = (2 * Math.PI * k) / RINGS;
    const c = radius * Math.cos(a), s = radius * Math.sin(a);
    if (axis === "z") out.push(c, s, z);
    else if (axis === "y") out.push(c, z, s);
    else out.push(z, c, s);
    lines.push(first + k, first + ((k + 1) % RINGS));
  }
  return first;
}

function sphereMesh(radius) {
  const positions = [], triangles = [], lines = [];
  const stacks = 12;
  for (let i = 0; i <= stacks; i++) {
    const polar = (Math.PI * i) / stacks;
    for (let k = 0; k < RINGS; k++) {
      const a = (2 * Math.PI * k) / RINGS;
      positions.push(radius * Math.sin(polar) * Math.cos(a), radius * Math.sin(polar) * Math.sin(a), radius * Math.cos(polar));
    }
  }
  for (let i = 0; i < stacks; i++) {
    for (let k = 0; k < RINGS; k++) {
      const a = i * RINGS + k, b = i * RINGS + ((k + 1) % RINGS), c = a + RINGS, d = b + RINGS;
      triangles.push(a, c, b, b, c, d);
    }
  }
  // Three great circles: a spinning sphere looks the same, its outline does not.
  for (const axis of ["z", "y", "x"]) circle(positions, lines, radius * 1.002, 0, axis);
  return { positions, triangles, lines };
}

function cylinderMesh(radius, half) {
  const positions = [], triangles = [], lines = [];
  const bottom = circle(positions, lines, radius, -half);
  const top = circle(positions, lines, radius, half);
  for (let k = 0; k < RINGS; k++) {
    const a = bottom + k, b = bottom + ((k + 1) % RINGS), c = top + k, d = top + ((k + 1) % RINGS);
    triangles.push(a, b, c, b, d, c);
    if (k % (RINGS / 4) === 0) lines.push(a, c); // four generators: the roll about the axis shows
  }
  const centres = positions.length / 3;
  positions.push(0, 0, -half, 0, 0, half);
  for (let k = 0; k < RINGS; k++) {
    triangles.push(centres, bottom + ((k + 1) % RINGS), bottom + k);
    triangles.push(centres + 1, top + k, top + ((k + 1) % RINGS));
  }
  return { positions, triangles, lines };
}

function boxMesh(hx, hy, hz) {
  const positions = [];
  for (const x of [-hx, hx]) for (const y of [-hy, hy]) for (const z of [-hz, hz]) positions.push(x, y, z);
  // vertex index = 4 ix + 2 iy + iz
  const faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]];
  const triangles = faces.flatMap(([a, b, c, d]) => [a, b, c, a, c, d]);
  const lines = [];
  for (let i = 0; i < 8; i++) for (const bit of [4, 2, 1]) if (!(i & bit)) lines.push(i, i | bit);
  return { positions, triangles, lines };
}

/** Body-frame mesh {positions, triangles, lines, radius} of `target` (the scenario's target section). */
export function targetMesh(target) {
  let mesh, radius;
  if (target.shape === "cylinder") {
    mesh = cylinderMesh(target.radius, target.length / 2);
    radius = Math.hypot(target.radius, target.length / 2);
  } else if (target.shape === "box") {
    const [a, b, c] = target.edges;
    mesh = boxMesh(a / 2, b / 2, c / 2);
    radius = 0.5 * Math.hypot(a, b, c);
  } else {
    mesh = sphereMesh(target.radius);
    radius = target.radius;
  }
  return { ...mesh, positions: new Float32Array(mesh.positions), radius };
}

function lower(time, t) {
  let lo = 0, hi = time.length - 1;
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (time[mid] <= t) lo = mid; else hi = mid; }
  return lo;
}

/** Whether the time series carry a target's state. */
export function hasTargetSeries(series) {
  return ["target_x", "target_y", "target_z", "target_qw", "target_qx", "target_qy", "target_qz"].every((k) => series[k]);
}

/**
 * The target's state at time t from the series: {position: [x, y, z] (LVLH, m), quaternion: [w, x, y, z]}
 * (linear in position, normalised linear blend of the two samples' quaternions, the shorter way round).
 */
export function targetState(series, t) {
  const time = series.time;
  const n = time.length;
  const lo = t <= time[0] ? 0 : t >= time[n - 1] ? n - 1 : lower(time, t);
  const hi = Math.min(lo + 1, n - 1);
  const w = hi === lo ? 0 : Math.min(1, Math.max(0, (t - time[lo]) / (time[hi] - time[lo] || 1)));
  const at = (key, i) => series[key][i];
  const position = ["x", "y", "z"].map((a) => at(`target_${a}`, lo) + w * (at(`target_${a}`, hi) - at(`target_${a}`, lo)));
  const qa = ["w", "x", "y", "z"].map((a) => at(`target_q${a}`, lo));
  let qb = ["w", "x", "y", "z"].map((a) => at(`target_q${a}`, hi));
  if (qa.reduce((s, v, k) => s + v * qb[k], 0) < 0) qb = qb.map((v) => -v);
  const q = qa.map((v, k) => v + w * (qb[k] - v));
  const norm = Math.hypot(...q) || 1;
  return { position, quaternion: q.map((v) => v / norm) };
}

/** Body-frame point p rotated by the unit quaternion q = [w, x, y, z] and moved to `position`. */
export function toLvlh(q, position, px, py, pz) {
  const [w, x, y, z] = q;
  // v' = v + 2 r x (r x v + w v), r = (x, y, z)
  const cx = y * pz - z * py + w * px, cy = z * px - x * pz + w * py, cz = x * py - y * px + w * pz;
  return [
    position[0] + px + 2 * (y * cz - z * cy),
    position[1] + py + 2 * (z * cx - x * cz),
    position[2] + pz + 2 * (x * cy - y * cx),
  ];
}
