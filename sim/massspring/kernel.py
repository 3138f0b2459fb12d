"""Compiled kernels of the mass-spring engine: forces, the RK4 step loop and the per-sample measurements.

State: node positions and velocities *relative to the chaser* in ECI axes (``rho``, ``rho'``, (n, 3)). The
net is forced by the difference of gravity ``g(R_P + rho) - g(R_P)`` (Encke-style: no 7,000 km offset in
the integrated numbers), the cable forces, and the perturbations on each node. Two scalars ride along in the
state: the energy dissipated by the cables and the work of the external forces, so that the energy
balance ``E_kin + E_el + dissipated - work`` can be checked at every sample.

The chaser's position and velocity at each stage are interpolated (cubic Hermite) between the exact
ephemeris points given at the output samples; over 1 ms its error is ~1e-20 m, and it enters the
relative dynamics only through the gravity gradient.

Compiled with LLVM's SLP vectoriser, after the environment's scalar functions were compiled without it
(:func:`sim.orbit.node_forces.compile_without_slp`: 0.82x the run time of a kernel compiled around their SLP
versions, which a cache made before that change still holds until this file changes).

Inside :func:`advance` the state is kept as structure of arrays (``P[component, node]``, padded to a
multiple of ``LANES`` nodes), and every loop works on 8 consecutive springs or nodes at once with the
operations of :mod:`sim.massspring.lane_ops`, so that LLVM's SLP vectoriser packs them (numba's loop
vectoriser gives up on these loops: too many arrays to check for aliasing). The springs are taken in *runs*
(:func:`cable_layout`): consecutive springs whose two ends both advance by one node, as the cables of a
net's grid do, so that their ends are contiguous loads and each node's cable force is summed without
scatter conflicts. Each node still receives its springs' forces in the springs' order, starting from 0,
and the power sums run in the springs' and nodes' order: the arithmetic is exactly that of the plain loop
over springs (and of the batched engine's lanes, :mod:`sim.massspring.lane_kernel`), bit for bit.
Measured on the default net (121 nodes, 220 springs, one core): see docs/simulation.md, "Mass-spring kernel
speed (issue 13)".
"""


import numpy as np

from sim.capture import coupling
from sim.jit import njit
from sim.massspring.lane_ops import LANES, ZERO, add, axpy, ld, maximum, mul, rk4_sum, st, sub, transpose4, transpose6
from sim.orbit.interpolation import hermite_state
from sim.orbit.node_forces import node_acceleration, setting
from sim.sample_rows import write_sample


def _spring_force(dx, dy, dz, dvx, dvy, dvz, rest, stiffness, damping):
    """One tension-only Kelvin-Voigt cable: ``T = k (r - l) + c r'`` when ``r > l``, clipped at 0.

    ``d``, ``dv``: the far end's position [m] and velocity [m/s] relative to the near end; ``rest`` [m],
    ``stiffness`` [N/m], ``damping`` [N s/m]. Returns (force on the near end [N] (3; the far end takes its
    opposite), power dissipated beyond the elastic store [W], tension [N], strain [-]). Both engines call it
    through :func:`spring_forces8`: 8 springs of one net here, one spring of 8 nets in the lanes.
    """
    length = np.sqrt(dx * dx + dy * dy + dz * dz)
    inv = 1.0 / max(length, 1e-300)
    ux = dx * inv
    uy = dy * inv
    uz = dz * inv
    rate = dvx * ux + dvy * uy + dvz * uz
    # Written without branches: in a half-open net slack and taut cables alternate unpredictably.
    stretch = max(length - rest, 0.0)
    elastic = stiffness * stretch
    # The damped tension is computed for slack cables too and then discarded, so that the choice is a
    # select and not a branch: a branch per spring splits the code into blocks the SLP vectoriser cannot
    # pack. Same values either way.
    taut = max(elastic + damping * rate, 0.0)
    tension = taut if stretch > 0.0 else 0.0
    # Power into the spring beyond the elastic store: c r'^2 while damped, -k stretch r' when slack.
    return tension * ux, tension * uy, tension * uz, (tension - elastic) * rate, tension, stretch / rest


spring_force = njit(cache=True, error_model="numpy")(_spring_force)


@njit(error_model="numpy", inline="always")
def spring_forces8(dx, dy, dz, dvx, dvy, dvz, r, k, c):
    """:func:`spring_force` of 8 springs side by side (8-tuples in, six 8-tuples out), for the SLP
    vectoriser; LLVM inlines the 8 copies. Inlined where it is called: as a function of 72 scalars it was
    called, not inlined, and its arguments passed one by one through the stack, unvectorised."""
    return transpose6(
        spring_force(dx[0], dy[0], dz[0], dvx[0], dvy[0], dvz[0], r[0], k[0], c[0]),
        spring_force(dx[1], dy[1], dz[1], dvx[1], dvy[1], dvz[1], r[1], k[1], c[1]),
        spring_force(dx[2], dy[2], dz[2], dvx[2], dvy[2], dvz[2], r[2], k[2], c[2]),
        spring_force(dx[3], dy[3], dz[3], dvx[3], dvy[3], dvz[3], r[3], k[3], c[3]),
        spring_force(dx[4], dy[4], dz[4], dvx[4], dvy[4], dvz[4], r[4], k[4], c[4]),
        spring_force(dx[5], dy[5], dz[5], dvx[5], dvy[5], dvz[5], r[5], k[5], c[5]),
        spring_force(dx[6], dy[6], dz[6], dvx[6], dvy[6], dvz[6], r[6], k[6], c[6]),
        spring_force(dx[7], dy[7], dz[7], dvx[7], dvy[7], dvz[7], r[7], k[7], c[7]),
    )


@njit(error_model="numpy", inline="always")
def node_accelerations8(px, py, pz, vx, vy, vz, mass, ballistic, reflective, chasers, fields, switches):
    """:func:`sim.orbit.node_forces.node_acceleration` of 8 nodes side by side (8-tuples in; ``chasers``,
    ``fields`` 8-tuples of its tuples, one per node), as 8-tuples (ax, ay, az, power): 8 nodes of one net
    here (the same chaser and field), one node of 8 nets in the lanes. Inlined where it is called, so that
    constant ``switches`` remove their branches."""
    c0, c1, c2, c3, c4, c5, c6, c7 = chasers
    e0, e1, e2, e3, e4, e5, e6, e7 = fields
    m, bc, rf = mass, ballistic, reflective
    return transpose4(
        node_acceleration(px[0], py[0], pz[0], vx[0], vy[0], vz[0], m[0], bc[0], rf[0], c0, e0, switches),
        node_acceleration(px[1], py[1], pz[1], vx[1], vy[1], vz[1], m[1], bc[1], rf[1], c1, e1, switches),
        node_acceleration(px[2], py[2], pz[2], vx[2], vy[2], vz[2], m[2], bc[2], rf[2], c2, e2, switches),
        node_acceleration(px[3], py[3], pz[3], vx[3], vy[3], vz[3], m[3], bc[3], rf[3], c3, e3, switches),
        node_acceleration(px[4], py[4], pz[4], vx[4], vy[4], vz[4], m[4], bc[4], rf[4], c4, e4, switches),
        node_acceleration(px[5], py[5], pz[5], vx[5], vy[5], vz[5], m[5], bc[5], rf[5], c5, e5, switches),
        node_acceleration(px[6], py[6], pz[6], vx[6], vy[6], vz[6], m[6], bc[6], rf[6], c6, e6, switches),
        node_acceleration(px[7], py[7], pz[7], vx[7], vy[7], vz[7], m[7], bc[7], rf[7], c7, e7, switches),
    )


# Columns of the run table of :func:`cable_layout`.
RUN_A, RUN_B, RUN_LENGTH, RUN_SLOT, RUN_MODE, RUN_LOW, RUN_HIGH = range(7)
RUN_COLUMNS = 7
# How a run's forces reach its nodes: its two ends' node ranges are disjoint (two plain passes), or they
# overlap and each node of their union takes its far-end term first (the lower spring), or its near-end one.
MODE_APART, MODE_FAR_FIRST, MODE_NEAR_FIRST = 0, 1, 2
MAX_GAP = 2
"""Runs with the same end offset this many nodes apart or less are merged, the gap filled with inert
springs (no rest length limit reached: zero force, power, tension and strain): the rows of a grid's cables
along one direction become one run."""


def _ceil_lanes(count):
    return -(-count // LANES) * LANES


def cable_layout(springs, rest, stiffness, damping, node_count):
    """The runs of ``springs`` (s, 2) for :func:`cable_forces`, and the spring parameters in their slots.

    A run is a range of consecutive springs (in the springs' order) with ends ``a0 + q``, ``b0 + q``; its
    springs take consecutive slots ``slot0 + q`` of the spring arrays, padded to a multiple of ``LANES``
    with inert springs, and zero slots around it where its two node ranges overlap (the far end's term of a
    node at the run's edge then reads a zero). ``rest`` [m], ``stiffness`` [N/m], ``damping`` [N s/m] per
    spring. Returns (runs (R, RUN_COLUMNS) int64, slot parameters (3, T): rest length (inf where inert),
    stiffness, damping; padded node count m: node arrays of this length are read and written).
    """
    a = springs[:, 0].astype(np.int64)
    b = springs[:, 1].astype(np.int64)
    runs = []  # [a0, b0, length]
    run_of = np.zeros(springs.shape[0], dtype=np.int64)
    for s in range(springs.shape[0]):
        if runs:
            a0, b0, length = runs[-1]
            gap = a[s] - (a0 + length)
            if b[s] - a[s] == b0 - a0 and 0 <= gap <= MAX_GAP:
                runs[-1][2] += gap + 1
                run_of[s] = len(runs) - 1
                continue
        runs.append([int(a[s]), int(b[s]), 1])
        run_of[s] = len(runs) - 1
    table = np.zeros((len(runs), RUN_COLUMNS), dtype=np.int64)
    slots = 0
    high = _ceil_lanes(node_count)
    for r, (a0, b0, length) in enumerate(runs):
        length8 = _ceil_lanes(length)
        offset = abs(b0 - a0)
        if offset >= length8:
            mode, before, low, top = MODE_APART, 0, 0, 0
            after = 0
            high = max(high, a0 + length8, b0 + length8)
        else:
            mode = MODE_FAR_FIRST if b0 > a0 else MODE_NEAR_FIRST
            low = min(a0, b0)
            top = low + _ceil_lanes(max(a0, b0) + length8 - low)
            before, after = offset, top - low - length8
            high = max(high, top)
        table[r] = (a0, b0, length8, slots + before, mode, low, top)
        slots += before + length8 + after
    params = np.zeros((3, slots))
    params[0] = np.inf
    # Each spring's slot: its run's first slot plus its near end's distance from the run's first near end.
    slot = table[run_of, RUN_SLOT] + a - table[run_of, RUN_A]
    params[0, slot] = rest
    params[1, slot] = stiffness
    params[2, slot] = damping
    return table, params, _ceil_lanes(high)


@njit(cache=True, error_model="numpy")
def cable_forces(P, V, m, runs, params, F, nodes):
    """Every cable's :func:`spring_force` into the slots of ``F`` (4 T: force on the near end x, y, z [N],
    power [W], each T long), and the sum on each node, in the springs' order, into ``nodes`` (3 m) [N].

    ``P``, ``V`` (3 m: x, y, z, each m long) positions [m] and velocities [m/s]; ``runs``, ``params`` (3 T)
    of :func:`cable_layout`. Flat arrays and offsets, no views: each view of an array costs a reference
    count update. Returns (power dissipated by the springs [W], largest tension [N], largest strain [-]).
    """
    T = params.size // 3
    largest_tension = largest_strain = ZERO
    for r in range(runs.shape[0]):
        a0, b0, t0 = runs[r, RUN_A], runs[r, RUN_B], runs[r, RUN_SLOT]
        for q in range(0, runs[r, RUN_LENGTH], LANES):
            a, b, t = a0 + q, b0 + q, t0 + q
            f = spring_forces8(
                sub(ld(P, b), ld(P, a)), sub(ld(P, m + b), ld(P, m + a)), sub(ld(P, 2 * m + b), ld(P, 2 * m + a)),
                sub(ld(V, b), ld(V, a)), sub(ld(V, m + b), ld(V, m + a)), sub(ld(V, 2 * m + b), ld(V, 2 * m + a)),
                ld(params, t), ld(params, T + t), ld(params, 2 * T + t),
            )
            st(F, t, f[0])
            st(F, T + t, f[1])
            st(F, 2 * T + t, f[2])
            st(F, 3 * T + t, f[3])
            largest_tension = maximum(largest_tension, f[4])
            largest_strain = maximum(largest_strain, f[5])
    nodes[:] = 0.0
    dissipated = 0.0
    for r in range(runs.shape[0]):
        a0, b0, t0, length = runs[r, RUN_A], runs[r, RUN_B], runs[r, RUN_SLOT], runs[r, RUN_LENGTH]
        mode = runs[r, RUN_MODE]
        for t in range(3 * T + t0, 3 * T + t0 + length):  # in the springs' order (inert slots add zeros)
            dissipated += F[t]
        if mode == MODE_APART:  # no node at both ends of the run's springs
            for q in range(0, length, LANES):
                for k in range(3):
                    a, b, t = k * m + a0 + q, k * m + b0 + q, k * T + t0 + q
                    st(nodes, a, add(ld(nodes, a), ld(F, t)))
                    st(nodes, b, sub(ld(nodes, b), ld(F, t)))
        else:
            far_first = mode == MODE_FAR_FIRST
            for p in range(runs[r, RUN_LOW], runs[r, RUN_HIGH], LANES):
                for k in range(3):
                    # The slots of the springs with p as near end, as far end.
                    o, ta, tb = k * m + p, k * T + p - a0 + t0, k * T + p - b0 + t0
                    if far_first:
                        st(nodes, o, add(sub(ld(nodes, o), ld(F, tb)), ld(F, ta)))
                    else:
                        st(nodes, o, sub(add(ld(nodes, o), ld(F, ta)), ld(F, tb)))
    most_tension = most_strain = 0.0
    for q in range(LANES):
        most_tension = max(most_tension, largest_tension[q])
        most_strain = max(most_strain, largest_strain[q])
    return dissipated, most_tension, most_strain


# Rows of the padded node parameters (each m long) of :func:`advance`.
NODE_INV_MASS, NODE_MASS, NODE_BALLISTIC, NODE_REFLECTIVE = range(4)


@njit(cache=True, error_model="numpy", inline="always")
def _nodes(P, V, m, count, node, chaser, field, switches, nodes, acc, power):
    """``acc = nodes / mass +`` :func:`node_acceleration` for 8 nodes at a time, each node's power into
    ``power``. Inlined where it is called, so that constant ``switches`` remove their branches."""
    chasers = (chaser, chaser, chaser, chaser, chaser, chaser, chaser, chaser)
    fields = (field, field, field, field, field, field, field, field)
    for p in range(0, count, LANES):
        px, py, pz = ld(P, p), ld(P, m + p), ld(P, 2 * m + p)
        ux, uy, uz = ld(V, p), ld(V, m + p), ld(V, 2 * m + p)
        w, bc, rf = ld(node, NODE_MASS * m + p), ld(node, NODE_BALLISTIC * m + p), ld(node, NODE_REFLECTIVE * m + p)
        ax, ay, az, pw = node_accelerations8(px, py, pz, ux, uy, uz, w, bc, rf, chasers, fields, switches)
        inv = ld(node, NODE_INV_MASS * m + p)
        st(acc, p, add(mul(ld(nodes, p), inv), ax))
        st(acc, m + p, add(mul(ld(nodes, m + p), inv), ay))
        st(acc, 2 * m + p, add(mul(ld(nodes, 2 * m + p), inv), az))
        st(power, p, pw)


@njit(cache=True, error_model="numpy")
def accelerations(P, V, m, chaser_r, chaser_v, count, node, env, nodes, acc, power):
    """``acc`` (3 m) = the cable (and contact) forces ``nodes`` (3 m) [N] over the mass, plus the
    environment's relative acceleration (:func:`sim.orbit.node_forces.node_acceleration`; set up as
    :func:`sim.orbit.node_forces.environment` does) of the first ``count`` nodes (a multiple of ``LANES``)
    [m/s^2]; ``node`` the padded node parameters (``NODE_*`` rows); each node's environment power on the
    relative motion [W] into ``power``."""
    switches, chaser, field = setting(chaser_r, chaser_v, env)
    gravity, use_j2, use_drag, use_srp, use_eclipse = switches
    # The usual switch settings get a copy of the node loop without their branches (the vectoriser packs
    # only straight-line code); the results are the same as with the switches read at run time.
    if gravity and use_j2 and use_drag and use_srp and use_eclipse:
        _nodes(P, V, m, count, node, chaser, field, (True, True, True, True, True), nodes, acc, power)
    elif not (gravity or use_drag or use_srp):
        _nodes(P, V, m, count, node, chaser, field, (False, False, False, False, False), nodes, acc, power)
    else:
        _nodes(P, V, m, count, node, chaser, field, switches, nodes, acc, power)


@njit(cache=True, error_model="numpy", inline="always")
def derivative(P, V, chaser_r, chaser_v, n, m, count, node, runs, params, springs, env, acc, F, nodes, power, target,
               with_target, stage, update):
    """Accelerations (into ``acc`` (3 m)) and the rates of the two energy accumulators.

    The node and cable arrays are :func:`advance`'s (``F``, ``nodes``, ``power``: scratch). ``target``
    (``sim.capture.coupling``, if ``with_target``): the contact forces join the cable forces and the body's
    rate goes to its RK4 ``stage`` (``update``: the state is a step's start); its kernels take (n, 3) views
    of ``P``, ``V`` and ``nodes``. Returns (dissipated power [W], external power [W], largest tension [N],
    largest strain [-]).
    """
    dissipated, tension, strain = cable_forces(P, V, m, runs, params, F, nodes)
    target_power = 0.0
    if with_target:
        # (n, 3) views of the rows (strides 8 and 8 m bytes): the contact reads and adds in place what a
        # copy to (n, 3) arrays and back gave, without moving the whole net's state at every evaluation.
        contact_loss, target_power, _, _, _ = coupling.target_derivative(
            P.reshape(3, m)[:, :n].T, V.reshape(3, m)[:, :n].T, chaser_r, chaser_v, springs, env, target, stage,
            update, nodes.reshape(3, m)[:, :n].T,
        )
        dissipated += contact_loss
    accelerations(P, V, m, chaser_r, chaser_v, count, node, env, nodes, acc, power)
    external = 0.0
    for i in range(n):  # in the nodes' order
        external += power[i]
    if with_target:
        external += target_power
    return dissipated, external, tension, strain


@njit(cache=True, error_model="numpy")
def measure(pos, vel, mass, springs, rest, stiffness, bullets, bullet_pos, bullet_vel, com, com_vel):
    """Fill one sample: bullet states (4, 3), centre of mass and its velocity (3,); return (E_kin, E_el) [J]."""
    kinetic = 0.0
    total_mass = 0.0
    for k in range(3):
        com[k] = 0.0
        com_vel[k] = 0.0
    for i in range(pos.shape[0]):
        m = mass[i]
        total_mass += m
        kinetic += 0.5 * m * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        for k in range(3):
            com[k] += m * pos[i, k]
            com_vel[k] += m * vel[i, k]
    for k in range(3):
        com[k] /= total_mass
        com_vel[k] /= total_mass
    elastic = 0.0
    for s in range(springs.shape[0]):
        a = springs[s, 0]
        b = springs[s, 1]
        length = np.sqrt(
            (pos[b, 0] - pos[a, 0]) ** 2 + (pos[b, 1] - pos[a, 1]) ** 2 + (pos[b, 2] - pos[a, 2]) ** 2
        )
        if length > rest[s]:
            elastic += 0.5 * stiffness[s] * (length - rest[s]) ** 2
    for c in range(bullets.shape[0]):
        for k in range(3):
            bullet_pos[c, k] = pos[bullets[c], k]
            bullet_vel[c, k] = vel[bullets[c], k]
    return kinetic, elastic


METHOD_RK4 = 0
METHOD_VERLET = 1

# Layout of the carried integrator state ``carry``.
CARRY_DISSIPATED, CARRY_WORK = 0, 1  # accumulated energies since the shot [J]
CARRY_POWER_D, CARRY_POWER_W, CARRY_READY = 2, 3, 4  # Verlet: last powers [W], whether ``acc`` is current
CARRY_SIZE = 5


@njit(cache=True, error_model="numpy", inline="always")
def _rk4_step(P, V, carry, dt, r0, v0, r1, v1, h, tau, dtau, net, springs, env, work, scratch, target, with_target):
    """One classical Runge-Kutta step of the nodes (``P``, ``V`` (3 m)) and of the target's body, if any;
    returns (largest tension, largest strain) at its start."""
    n, m, count, node, runs, params = net
    a1, a2, a3, a4, v2, v3, sp, sv, cr, cv = work
    F, nodes, power = scratch
    size = P.size
    half = 0.5 * dt
    hermite_state(r0, v0, r1, v1, h, tau, cr, cv)
    d1, w1, tension, strain = derivative(
        P, V, cr, cv, n, m, count, node, runs, params, springs, env, a1, F, nodes, power, target,
        with_target, 0, True,
    )
    if with_target:
        coupling.stage_body(target, 0, half)
    for o in range(0, size, LANES):
        st(sp, o, axpy(ld(P, o), half, ld(V, o)))
        st(sv, o, axpy(ld(V, o), half, ld(a1, o)))
    hermite_state(r0, v0, r1, v1, h, tau + 0.5 * dtau, cr, cv)
    d2, w2, _, _ = derivative(
        sp, sv, cr, cv, n, m, count, node, runs, params, springs, env, a2, F, nodes, power, target,
        with_target, 1, False,
    )
    if with_target:
        coupling.stage_body(target, 1, half)
    for o in range(0, size, LANES):
        s = ld(sv, o)
        st(v2, o, s)
        st(sp, o, axpy(ld(P, o), half, s))
        st(sv, o, axpy(ld(V, o), half, ld(a2, o)))
    d3, w3, _, _ = derivative(
        sp, sv, cr, cv, n, m, count, node, runs, params, springs, env, a3, F, nodes, power, target,
        with_target, 2, False,
    )
    if with_target:
        coupling.stage_body(target, 2, dt)
    for o in range(0, size, LANES):
        s = ld(sv, o)
        st(v3, o, s)
        st(sp, o, axpy(ld(P, o), dt, s))
        st(sv, o, axpy(ld(V, o), dt, ld(a3, o)))
    hermite_state(r0, v0, r1, v1, h, tau + dtau, cr, cv)
    d4, w4, _, _ = derivative(
        sp, sv, cr, cv, n, m, count, node, runs, params, springs, env, a4, F, nodes, power, target,
        with_target, 3, False,
    )
    if with_target:
        coupling.finish_body(target, dt)
    sixth = dt / 6.0
    for o in range(0, size, LANES):
        u = ld(V, o)
        st(P, o, axpy(ld(P, o), sixth, rk4_sum(u, ld(v2, o), ld(v3, o), ld(sv, o))))
        st(V, o, axpy(u, sixth, rk4_sum(ld(a1, o), ld(a2, o), ld(a3, o), ld(a4, o))))
    carry[CARRY_DISSIPATED] += sixth * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
    carry[CARRY_WORK] += sixth * (w1 + 2.0 * w2 + 2.0 * w3 + w4)
    return tension, strain


@njit(cache=True, error_model="numpy", inline="always")
def _verlet_step(P, V, A, carry, dt, r0, v0, r1, v1, h, tau, dtau, net, springs, env, work, scratch, target,
                 with_target):
    """One velocity-Verlet step with the velocity-dependent (damping) forces evaluated at the predicted
    velocity ``v + dt a`` (Groot & Warren 1997, lambda = 1/2). Symplectic, and energy-conserving to O(dt^2),
    without damping; one force evaluation per step. ``A`` (3 m) carries the accelerations between steps.
    Returns (largest tension, largest strain) at the step's end. (A target is refused with Verlet:
    ``target`` is the inactive placeholder here.)"""
    n, m, count, node, runs, params = net
    a1, _, _, _, _, _, _, sv, cr, cv = work
    F, nodes, power = scratch
    size = P.size
    half = 0.5 * dt
    tension = strain = 0.0
    if carry[CARRY_READY] == 0.0:
        hermite_state(r0, v0, r1, v1, h, tau, cr, cv)
        d0, w0, tension, strain = derivative(
            P, V, cr, cv, n, m, count, node, runs, params, springs, env, A, F, nodes, power, target, with_target,
            0, False,
        )
        carry[CARRY_POWER_D] = d0
        carry[CARRY_POWER_W] = w0
        carry[CARRY_READY] = 1.0
    for o in range(0, size, LANES):
        a = ld(A, o)
        u = axpy(ld(V, o), half, a)
        st(V, o, u)
        st(P, o, axpy(ld(P, o), dt, u))
        st(sv, o, axpy(u, half, a))
    hermite_state(r0, v0, r1, v1, h, tau + dtau, cr, cv)
    d1, w1, tension, strain = derivative(
        P, sv, cr, cv, n, m, count, node, runs, params, springs, env, a1, F, nodes, power, target,
        with_target, 0, False,
    )
    for o in range(0, size, LANES):
        a = ld(a1, o)
        st(A, o, a)
        st(V, o, axpy(ld(V, o), half, a))
    carry[CARRY_DISSIPATED] += half * (carry[CARRY_POWER_D] + d1)
    carry[CARRY_WORK] += half * (carry[CARRY_POWER_W] + w1)
    carry[CARRY_POWER_D] = d1
    carry[CARRY_POWER_W] = w1
    return tension, strain


@njit(cache=True, error_model="numpy")
def _to_rows(pos, m, out):
    """(n, 3) -> the first n of each m-long row of ``out`` (3 m)."""
    for i in range(pos.shape[0]):
        for k in range(3):
            out[k * m + i] = pos[i, k]


@njit(cache=True, error_model="numpy")
def _to_nodes(rows, m, out):
    """The first n of each m-long row of ``rows`` (3 m) -> (n, 3)."""
    for i in range(out.shape[0]):
        for k in range(3):
            out[i, k] = rows[k * m + i]


@njit(cache=True, error_model="numpy")
def advance(
    method, pos, vel, acc, carry, ephemeris_r, ephemeris_v, sample_interval, steps_per_sample, model, layout,
    bullets, out_bullet_pos, out_bullet_vel, out_com, out_com_vel, out_scalars, out_positions, target, out_body,
    out_contact,
):
    """Advance ``len(ephemeris_r) - 1`` output samples in place with ``method`` (``METHOD_*``).

    ``pos``, ``vel``, ``acc`` (n, 3) and ``carry`` (``CARRY_*``) are the state; ``model`` the tuple
    (mass, springs, rest, stiffness, damping, ballistic, reflective, env); ``layout`` its springs'
    :func:`cable_layout`; ``ephemeris_r``, ``ephemeris_v``
    (S+1, 3) the chaser's exact state at the chunk's sample times. Sample s (1-based within the chunk) is
    written to row s-1 of the ``out_*`` arrays; scalar rows hold E_kin, E_el, dissipated, work, and the
    largest tension and strain over the interval. Returns the number of samples completed: fewer than asked
    only if the state stopped being finite. With a target (``sim.capture.coupling``) its body state goes to
    ``out_body`` (S, 16), the largest total normal force [N] and contact count over each interval to
    ``out_contact`` (S, 2), and its kinetic and contact energy join the sample's energies.
    """
    n = pos.shape[0]
    mass, springs, rest, stiffness = model[0], model[1], model[2], model[3]
    env = model[7]
    runs, params, m = layout
    # Padding nodes: unit mass, no drag or radiation, no springs but inert ones: they stay finite, unread.
    count = -(-n // LANES) * LANES
    node = np.zeros(4 * m)
    node[NODE_INV_MASS * m : NODE_MASS * m + m] = 1.0
    node[NODE_INV_MASS * m : NODE_INV_MASS * m + n] = 1.0 / mass
    node[NODE_MASS * m : NODE_MASS * m + n] = mass
    node[NODE_BALLISTIC * m : NODE_BALLISTIC * m + n] = model[5]
    node[NODE_REFLECTIVE * m : NODE_REFLECTIVE * m + n] = model[6]
    net = (n, m, count, node, runs, params.reshape(-1))
    size = 3 * m
    work = (
        np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(size),
        np.zeros(size), np.zeros(size), np.empty(3), np.empty(3),
    )
    scratch = (np.zeros(4 * params.shape[1]), np.zeros(size), np.zeros(m))
    P, V, A = np.zeros(size), np.zeros(size), np.zeros(size)
    return _advance_samples(
        method, pos, vel, acc, carry, ephemeris_r, ephemeris_v, sample_interval, steps_per_sample, mass, springs,
        rest, stiffness, env, net, work, scratch, P, V, A, bullets, out_bullet_pos, out_bullet_vel, out_com,
        out_com_vel, out_scalars, out_positions, target, out_body, out_contact,
    )


@njit(cache=True, error_model="numpy", _nrt=False)
def _advance_samples(
    method, pos, vel, acc, carry, ephemeris_r, ephemeris_v, sample_interval, steps_per_sample, mass, springs, rest,
    stiffness, env, net, work, scratch, P, V, A, bullets, out_bullet_pos, out_bullet_vel, out_com, out_com_vel,
    out_scalars, out_positions, target, out_body, out_contact,
):
    """:func:`advance`'s sample loop over the arrays it made, compiled without numba's reference counting.

    Hand-written for speed: with reference counting, each array passed into the inlined step and evaluation
    (38 per evaluation then, the target's 25-array tuple among them, and 51 per step) took an atomic
    increment and decrement, about 400 atomic operations per RK4 step, 37 % of the default deployment's run
    (perf); without, the run took 59.0 -> 40.7 ms (``python -m bench.kernel_speed --baseline 2fc6bbf``, the
    same bits). Nothing here allocates or keeps an array: every one is owned by the caller, which holds it to
    the end. numba builds the functions called here the same way and keeps that build for their other
    callers, so none of them may allocate (a compile error) or return an array (tests/test_kernel_compile.py).
    """
    n, m = net[0], net[1]
    _to_rows(pos, m, P)
    _to_rows(vel, m, V)
    _to_rows(acc, m, A)
    samples = ephemeris_r.shape[0] - 1
    with_target = coupling.active(target)
    for s in range(samples):
        r0 = ephemeris_r[s]
        v0 = ephemeris_v[s]
        r1 = ephemeris_r[s + 1]
        v1 = ephemeris_v[s + 1]
        largest_tension = 0.0
        largest_strain = 0.0
        steps = steps_per_sample
        if with_target:  # the contact's step where the net is near the target
            steps = coupling.steps_in_interval(pos, vel, mass, springs, target, sample_interval, steps_per_sample)
        dt = sample_interval / steps
        dtau = 1.0 / steps
        for step in range(steps):
            tau = step * dtau
            if method == METHOD_RK4:
                tension, strain = _rk4_step(
                    P, V, carry, dt, r0, v0, r1, v1, sample_interval, tau, dtau, net, springs, env, work, scratch,
                    target, with_target,
                )
            else:
                tension, strain = _verlet_step(
                    P, V, A, carry, dt, r0, v0, r1, v1, sample_interval, tau, dtau, net, springs, env, work, scratch,
                    target, with_target,
                )
            largest_tension = max(largest_tension, tension)
            largest_strain = max(largest_strain, strain)
        _to_nodes(P, m, pos)
        _to_nodes(V, m, vel)
        kinetic, elastic = measure(
            pos, vel, mass, springs, rest, stiffness, bullets, out_bullet_pos[s], out_bullet_vel[s], out_com[s],
            out_com_vel[s],
        )
        if with_target:
            body_kinetic, contact_energy = coupling.measure_target(pos, vel, r1, v1, springs, env, target)
            kinetic += body_kinetic
            elastic += contact_energy
            coupling.record_sample(target, s, out_body, out_contact, steps)
        write_sample(
            out_scalars, s, kinetic, elastic, carry[CARRY_DISSIPATED], carry[CARRY_WORK], largest_tension,
            largest_strain,
        )
        for i in range(n):
            for k in range(3):
                out_positions[s, i, k] = pos[i, k]
        if not np.isfinite(kinetic + elastic):
            _to_nodes(A, m, acc)
            return s
    _to_nodes(A, m, acc)
    return samples
