"""The mass-spring kernels for ``LANES`` (8) scenarios at once: scenarios that share the net's topology, the
integrator and the step are integrated together, every array holding the 8 lanes' values contiguously
(positions ``pos[node, component, lane]``).

The physics is not repeated here: each spring's force is :func:`sim.massspring.kernel.spring_force` and each
node's environment :func:`sim.orbit.node_forces.node_acceleration`, called once per lane (inlined, side by
side, so that the SLP vectoriser packs the 8 copies: :mod:`sim.massspring.lane_ops`); the samples are
measured by :func:`sim.massspring.kernel.measure` per lane. What is lane-shaped is the plumbing around
them: loads and stores of 8 lanes, and the integrators' stage updates, each lane's in the scalar kernel's
order. So a lane reproduces :func:`sim.simulate` of its scenario bit for bit (no fastmath, no
reassociation); ``tests/test_sim_batch.py`` checks it. The node's scalar functions are compiled without
the SLP vectoriser before these kernels (:func:`sim.orbit.node_forces.compile_without_slp`).

Lane-shaped arrays (SI units, as in :mod:`sim.massspring.kernel`):
``mass, ballistic, reflective`` (n, LANES); ``rest, stiffness, damping`` (s, LANES); ``env`` (ENV_SIZE, LANES)
(the switches must agree across lanes); ``carry`` (CARRY_SIZE, LANES); chaser states (3, LANES).
"""

import math

import numpy as np

from sim.constants import R_EARTH
from sim.jit import njit
from sim.massspring.kernel import (
    CARRY_DISSIPATED,
    CARRY_POWER_D,
    CARRY_POWER_W,
    CARRY_READY,
    CARRY_WORK,
    METHOD_RK4,
    measure,
    node_accelerations8,
    spring_forces8,
)
from sim.massspring.lane_ops import (
    LANES,
    ZERO,
    add,
    axpy,
    ld,
    maximum,
    mul,
    recip,
    rk4_sum,
    st,
    st_add,
    st_sub,
    sub,
    transpose3,
)
from sim.orbit.atmosphere import density
from sim.orbit.interpolation import hermite_state
from sim.orbit.node_forces import (
    ENV_CONST,
    ENV_DRAG,
    ENV_ECLIPSE,
    ENV_GRAVITY,
    ENV_J2,
    ENV_SRP,
    ENV_SRP_PRESSURE,
    ENV_SUN,
    chaser_gravity,
)
from sim.sample_rows import write_sample


@njit(cache=True, error_model="numpy")
def cable_forces(p, v, springs, rest, stiffness, damping, f):
    """:func:`sim.massspring.kernel.cable_forces` per lane, on flat arrays (``rest`` etc. (s, LANES) flat).

    Overwrites ``f``; returns 8-tuples (dissipated power, largest tension, largest strain)."""
    f[:] = 0.0
    dissipated = largest_tension = largest_strain = ZERO
    for s in range(springs.shape[0]):
        a = springs[s, 0] * (3 * LANES)
        b = springs[s, 1] * (3 * LANES)
        o = s * LANES
        fx, fy, fz, power, tension, strain = spring_forces8(
            sub(ld(p, b), ld(p, a)), sub(ld(p, b + LANES), ld(p, a + LANES)),
            sub(ld(p, b + 2 * LANES), ld(p, a + 2 * LANES)),
            sub(ld(v, b), ld(v, a)), sub(ld(v, b + LANES), ld(v, a + LANES)),
            sub(ld(v, b + 2 * LANES), ld(v, a + 2 * LANES)),
            ld(rest, o), ld(stiffness, o), ld(damping, o),
        )
        dissipated = add(dissipated, power)
        largest_tension = maximum(largest_tension, tension)
        largest_strain = maximum(largest_strain, strain)
        st_add(f, a, fx)
        st_add(f, a + LANES, fy)
        st_add(f, a + 2 * LANES, fz)
        st_sub(f, b, fx)
        st_sub(f, b + LANES, fy)
        st_sub(f, b + 2 * LANES, fz)
    return dissipated, largest_tension, largest_strain


@njit(cache=True, error_model="numpy")
def _lane_chaser(cr, cv, gravity, rho, q):
    """Lane ``q``'s ``chaser`` tuple of :func:`node_acceleration`."""
    return (
        cr[q], cr[LANES + q], cr[2 * LANES + q], cv[q], cv[LANES + q], cv[2 * LANES + q], gravity[0][q],
        gravity[1][q], gravity[2][q], rho[q],
    )


@njit(cache=True, error_model="numpy")
def _lane_field(env, q):
    """Lane ``q``'s ``field`` tuple of :func:`node_acceleration` (``env`` (ENV_SIZE, LANES) flat)."""
    return (
        env[ENV_CONST * LANES + q], env[(ENV_CONST + 1) * LANES + q], env[(ENV_CONST + 2) * LANES + q],
        env[ENV_SUN * LANES + q], env[(ENV_SUN + 1) * LANES + q], env[(ENV_SUN + 2) * LANES + q],
        env[ENV_SRP_PRESSURE * LANES + q],
    )


@njit(cache=True, error_model="numpy", inline="always")
def _nodes(p, v, mass, ballistic, reflective, chasers, fields, switches, f):
    """:func:`sim.massspring.kernel.node_accelerations8` of every node in each lane, added to ``f``; returns
    the power (8-tuple).
    Inlined where it is called, so that constant ``switches`` remove their branches."""
    power = ZERO
    for i in range(p.size // (3 * LANES)):
        o = i * (3 * LANES)
        n = i * LANES
        px, py, pz = ld(p, o), ld(p, o + LANES), ld(p, o + 2 * LANES)
        vx, vy, vz = ld(v, o), ld(v, o + LANES), ld(v, o + 2 * LANES)
        m, bc, rf = ld(mass, n), ld(ballistic, n), ld(reflective, n)
        ax, ay, az, pw = node_accelerations8(px, py, pz, vx, vy, vz, m, bc, rf, chasers, fields, switches)
        st_add(f, o, ax)
        st_add(f, o + LANES, ay)
        st_add(f, o + 2 * LANES, az)
        power = add(power, pw)
    return power


@njit(cache=True, error_model="numpy")
def environment(p, v, cr, cv, mass, ballistic, reflective, env, f):
    """:func:`sim.orbit.node_forces.environment` per lane: adds to ``f``; returns the power (8-tuple).
    ``cr``, ``cv`` (3, LANES) flat; ``env`` (ENV_SIZE, LANES) flat, switches read from lane 0."""
    gravity = env[ENV_GRAVITY * LANES] != 0.0
    use_j2 = env[ENV_J2 * LANES] != 0.0
    use_drag = env[ENV_DRAG * LANES] != 0.0
    use_srp = env[ENV_SRP * LANES] != 0.0
    use_eclipse = env[ENV_ECLIPSE * LANES] != 0.0
    g = transpose3(
        chaser_gravity(cr[0], cr[LANES], cr[2 * LANES], gravity, use_j2),
        chaser_gravity(cr[1], cr[LANES + 1], cr[2 * LANES + 1], gravity, use_j2),
        chaser_gravity(cr[2], cr[LANES + 2], cr[2 * LANES + 2], gravity, use_j2),
        chaser_gravity(cr[3], cr[LANES + 3], cr[2 * LANES + 3], gravity, use_j2),
        chaser_gravity(cr[4], cr[LANES + 4], cr[2 * LANES + 4], gravity, use_j2),
        chaser_gravity(cr[5], cr[LANES + 5], cr[2 * LANES + 5], gravity, use_j2),
        chaser_gravity(cr[6], cr[LANES + 6], cr[2 * LANES + 6], gravity, use_j2),
        chaser_gravity(cr[7], cr[LANES + 7], cr[2 * LANES + 7], gravity, use_j2),
    )
    rho = ZERO
    if use_drag:
        # As the scalar kernel: one density per net, at the chaser.
        rho = (
            density(math.sqrt(cr[0] ** 2 + cr[LANES] ** 2 + cr[2 * LANES] ** 2) - R_EARTH),
            density(math.sqrt(cr[1] ** 2 + cr[LANES + 1] ** 2 + cr[2 * LANES + 1] ** 2) - R_EARTH),
            density(math.sqrt(cr[2] ** 2 + cr[LANES + 2] ** 2 + cr[2 * LANES + 2] ** 2) - R_EARTH),
            density(math.sqrt(cr[3] ** 2 + cr[LANES + 3] ** 2 + cr[2 * LANES + 3] ** 2) - R_EARTH),
            density(math.sqrt(cr[4] ** 2 + cr[LANES + 4] ** 2 + cr[2 * LANES + 4] ** 2) - R_EARTH),
            density(math.sqrt(cr[5] ** 2 + cr[LANES + 5] ** 2 + cr[2 * LANES + 5] ** 2) - R_EARTH),
            density(math.sqrt(cr[6] ** 2 + cr[LANES + 6] ** 2 + cr[2 * LANES + 6] ** 2) - R_EARTH),
            density(math.sqrt(cr[7] ** 2 + cr[LANES + 7] ** 2 + cr[2 * LANES + 7] ** 2) - R_EARTH),
        )
    chasers = (
        _lane_chaser(cr, cv, g, rho, 0), _lane_chaser(cr, cv, g, rho, 1), _lane_chaser(cr, cv, g, rho, 2),
        _lane_chaser(cr, cv, g, rho, 3), _lane_chaser(cr, cv, g, rho, 4), _lane_chaser(cr, cv, g, rho, 5),
        _lane_chaser(cr, cv, g, rho, 6), _lane_chaser(cr, cv, g, rho, 7),
    )
    fields = (
        _lane_field(env, 0), _lane_field(env, 1), _lane_field(env, 2), _lane_field(env, 3), _lane_field(env, 4),
        _lane_field(env, 5), _lane_field(env, 6), _lane_field(env, 7),
    )
    # The usual switch settings get a copy of the node loop without their branches (the vectoriser packs
    # only straight-line code); the results are the same as with the switches read at run time.
    if gravity and use_j2 and use_drag and use_srp and use_eclipse:
        return _nodes(p, v, mass, ballistic, reflective, chasers, fields, (True, True, True, True, True), f)
    if not (gravity or use_drag or use_srp):
        return _nodes(p, v, mass, ballistic, reflective, chasers, fields, (False, False, False, False, False), f)
    return _nodes(p, v, mass, ballistic, reflective, chasers, fields, (gravity, use_j2, use_drag, use_srp,
                                                                        use_eclipse), f)


@njit(cache=True, error_model="numpy", inline="always")
def derivative(p, v, cr, cv, model, f):
    """Accelerations into ``f``; returns 8-tuples (dissipated power, external power, largest tension,
    largest strain)."""
    mass, springs, rest, stiffness, damping, ballistic, reflective, env = model
    dissipated, tension, strain = cable_forces(p, v, springs, rest, stiffness, damping, f)
    for i in range(mass.size // LANES):
        inv_m = recip(ld(mass, i * LANES))
        o = i * (3 * LANES)
        st(f, o, mul(ld(f, o), inv_m))
        st(f, o + LANES, mul(ld(f, o + LANES), inv_m))
        st(f, o + 2 * LANES, mul(ld(f, o + 2 * LANES), inv_m))
    external = environment(p, v, cr, cv, mass, ballistic, reflective, env, f)
    return dissipated, external, tension, strain


@njit(cache=True, error_model="numpy", inline="always")
def _rk4_step(pos, vel, carry, dt, r0, v0, r1, v1, h, tau, dtau, model, work):
    """:func:`sim.massspring.kernel._rk4_step` per lane; returns 8-tuples (largest tension, largest strain)
    at the step's start. ``carry`` (CARRY_SIZE, LANES) flat."""
    k1a, k2a, k3a, k4a, k2v, k3v, stage_pos, stage_vel, cr, cv = work
    size = pos.size
    half = 0.5 * dt
    hermite_state(r0, v0, r1, v1, h, tau, cr, cv)
    d1, w1, tension, strain = derivative(pos, vel, cr, cv, model, k1a)
    for o in range(0, size, LANES):
        st(stage_pos, o, axpy(ld(pos, o), half, ld(vel, o)))
        st(stage_vel, o, axpy(ld(vel, o), half, ld(k1a, o)))
    hermite_state(r0, v0, r1, v1, h, tau + 0.5 * dtau, cr, cv)
    d2, w2, _, _ = derivative(stage_pos, stage_vel, cr, cv, model, k2a)
    for o in range(0, size, LANES):
        sv = ld(stage_vel, o)
        st(k2v, o, sv)
        st(stage_pos, o, axpy(ld(pos, o), half, sv))
        st(stage_vel, o, axpy(ld(vel, o), half, ld(k2a, o)))
    d3, w3, _, _ = derivative(stage_pos, stage_vel, cr, cv, model, k3a)
    for o in range(0, size, LANES):
        sv = ld(stage_vel, o)
        st(k3v, o, sv)
        st(stage_pos, o, axpy(ld(pos, o), dt, sv))
        st(stage_vel, o, axpy(ld(vel, o), dt, ld(k3a, o)))
    hermite_state(r0, v0, r1, v1, h, tau + dtau, cr, cv)
    d4, w4, _, _ = derivative(stage_pos, stage_vel, cr, cv, model, k4a)
    sixth = dt / 6.0
    for o in range(0, size, LANES):
        vo = ld(vel, o)
        st(pos, o, axpy(ld(pos, o), sixth, rk4_sum(vo, ld(k2v, o), ld(k3v, o), ld(stage_vel, o))))
        st(vel, o, axpy(vo, sixth, rk4_sum(ld(k1a, o), ld(k2a, o), ld(k3a, o), ld(k4a, o))))
    od, ow = CARRY_DISSIPATED * LANES, CARRY_WORK * LANES
    st(carry, od, axpy(ld(carry, od), sixth, rk4_sum(d1, d2, d3, d4)))
    st(carry, ow, axpy(ld(carry, ow), sixth, rk4_sum(w1, w2, w3, w4)))
    return tension, strain


@njit(cache=True, error_model="numpy", inline="always")
def _verlet_step(pos, vel, acc, carry, dt, r0, v0, r1, v1, h, tau, dtau, model, work):
    """:func:`sim.massspring.kernel._verlet_step` per lane; a lane whose ``CARRY_READY`` is 0 (just started)
    gets its accelerations first. Returns 8-tuples (largest tension, largest strain) at the step's end."""
    k1a, _, _, _, _, _, _, stage_vel, cr, cv = work
    size = pos.size
    half = 0.5 * dt
    ready = True
    for q in range(LANES):
        ready = ready and carry[CARRY_READY * LANES + q] != 0.0
    if not ready:
        hermite_state(r0, v0, r1, v1, h, tau, cr, cv)
        d0, w0, _, _ = derivative(pos, vel, cr, cv, model, k1a)
        for q in range(LANES):
            if carry[CARRY_READY * LANES + q] == 0.0:
                for o in range(q, size, LANES):
                    acc[o] = k1a[o]
                carry[CARRY_POWER_D * LANES + q] = d0[q]
                carry[CARRY_POWER_W * LANES + q] = w0[q]
                carry[CARRY_READY * LANES + q] = 1.0
    for o in range(0, size, LANES):
        a = ld(acc, o)
        vo = axpy(ld(vel, o), half, a)
        st(vel, o, vo)
        st(pos, o, axpy(ld(pos, o), dt, vo))
        st(stage_vel, o, axpy(vo, half, a))
    hermite_state(r0, v0, r1, v1, h, tau + dtau, cr, cv)
    d1, w1, tension, strain = derivative(pos, stage_vel, cr, cv, model, k1a)
    for o in range(0, size, LANES):
        a = ld(k1a, o)
        st(acc, o, a)
        st(vel, o, axpy(ld(vel, o), half, a))
    od, ow = CARRY_DISSIPATED * LANES, CARRY_WORK * LANES
    opd, opw = CARRY_POWER_D * LANES, CARRY_POWER_W * LANES
    st(carry, od, axpy(ld(carry, od), half, add(ld(carry, opd), d1)))
    st(carry, ow, axpy(ld(carry, ow), half, add(ld(carry, opw), w1)))
    st(carry, opd, d1)
    st(carry, opw, w1)
    return tension, strain


@njit(cache=True, error_model="numpy")
def advance(
    method, pos, vel, acc, carry, ephemeris_r, ephemeris_v, sample_interval, steps_per_sample, model, bullets,
    out_bullet_pos, out_bullet_vel, out_com, out_com_vel, out_scalars, out_positions, completed,
):
    """:func:`sim.massspring.kernel.advance` per lane.

    State ``pos``, ``vel``, ``acc`` (n, 3, LANES), ``carry`` (CARRY_SIZE, LANES); ``model`` the tuple (mass
    (n, LANES), springs (s, 2), rest, stiffness, damping (s, LANES), ballistic, reflective (n, LANES), env
    (ENV_SIZE, LANES)); ``ephemeris_r``, ``ephemeris_v`` (S+1, 3, LANES). Outputs are lane-first:
    ``out_bullet_pos`` (LANES, S, 4, 3), ``out_com`` (LANES, S, 3), ``out_scalars`` (LANES, S, SAMPLE_SIZE),
    ``out_positions`` (LANES, S, n, 3). ``completed`` (LANES,) receives, per lane, the number of samples
    completed with a finite state (S if all were).
    """
    size = pos.shape[0] * 3 * LANES
    work = (
        np.empty(size), np.empty(size), np.empty(size), np.empty(size), np.empty(size),
        np.empty(size), np.empty(size), np.empty(size), np.empty(3 * LANES), np.empty(3 * LANES),
    )
    mass, springs, rest, stiffness, damping, ballistic, reflective, env = model
    flat = (
        mass.reshape(-1), springs, rest.reshape(-1), stiffness.reshape(-1), damping.reshape(-1),
        ballistic.reshape(-1), reflective.reshape(-1), env.reshape(-1),
    )
    p, v, a, cf = pos.reshape(-1), vel.reshape(-1), acc.reshape(-1), carry.reshape(-1)
    return _advance_samples(
        method, pos, vel, carry, p, v, a, cf, ephemeris_r, ephemeris_v, sample_interval, steps_per_sample, model,
        flat, work, bullets, out_bullet_pos, out_bullet_vel, out_com, out_com_vel, out_scalars, out_positions,
        completed,
    )


@njit(cache=True, error_model="numpy", _nrt=False)
def _advance_samples(
    method, pos, vel, carry, p, v, a, cf, ephemeris_r, ephemeris_v, sample_interval, steps_per_sample, model, flat,
    work, bullets, out_bullet_pos, out_bullet_vel, out_com, out_com_vel, out_scalars, out_positions, completed,
):
    """:func:`advance`'s sample loop over the arrays it made (``p``, ``v``, ``a``, ``cf``: flat views of the
    state), compiled without numba's reference counting, as :func:`sim.massspring.kernel._advance_samples` and
    for the same reason (an atomic increment and decrement for each array passed into the inlined step and
    evaluation). Nothing here allocates or keeps an array."""
    n = pos.shape[0]
    dt = sample_interval / steps_per_sample
    dtau = 1.0 / steps_per_sample
    mass, springs, rest, stiffness = model[0], model[1], model[2], model[3]
    samples = ephemeris_r.shape[0] - 1
    for q in range(LANES):
        completed[q] = samples
    for s in range(samples):
        r0 = ephemeris_r[s].reshape(-1)
        v0 = ephemeris_v[s].reshape(-1)
        r1 = ephemeris_r[s + 1].reshape(-1)
        v1 = ephemeris_v[s + 1].reshape(-1)
        largest_tension = largest_strain = ZERO
        for step in range(steps_per_sample):
            tau = step * dtau
            if method == METHOD_RK4:
                tension, strain = _rk4_step(p, v, cf, dt, r0, v0, r1, v1, sample_interval, tau, dtau, flat, work)
            else:
                tension, strain = _verlet_step(
                    p, v, a, cf, dt, r0, v0, r1, v1, sample_interval, tau, dtau, flat, work
                )
            largest_tension = maximum(largest_tension, tension)
            largest_strain = maximum(largest_strain, strain)
        for q in range(LANES):
            # The scalar kernel's measurement of lane q (views of the lane-shaped arrays).
            kinetic, elastic = measure(
                pos[:, :, q], vel[:, :, q], mass[:, q], springs, rest[:, q], stiffness[:, q], bullets,
                out_bullet_pos[q, s], out_bullet_vel[q, s], out_com[q, s], out_com_vel[q, s],
            )
            write_sample(
                out_scalars[q], s, kinetic, elastic, carry[CARRY_DISSIPATED, q], carry[CARRY_WORK, q],
                largest_tension[q], largest_strain[q],
            )
            for i in range(n):
                for k in range(3):
                    out_positions[q, s, i, k] = pos[i, k, q]
            if completed[q] == samples and not np.isfinite(kinetic + elastic):
                completed[q] = s
    return samples
