"""Compiled kernels of the mass-spring engine: forces, the RK4 step loop and the per-sample measurements.

State: node positions and velocities *relative to the chaser* in ECI axes (``rho``, ``rho'``, (n, 3)). The
net is forced by the difference of gravity ``g(R_P + rho) - g(R_P)`` (Encke-style: no 7,000 km offset in
the integrated numbers), the cable forces, and the perturbations on each node. Two scalars ride along in the
state: the energy dissipated by the cables and the work of the external forces, so that the energy
balance ``E_kin + E_el + dissipated - work`` can be checked at every sample.

The chaser's position and velocity at each stage are interpolated (cubic Hermite) between the exact
ephemeris points given at the output samples; over 1 ms its error is ~1e-20 m, and it enters the
relative dynamics only through the gravity gradient.
"""

import numpy as np
from numba import njit

from sim.capture import coupling
from sim.orbit.interpolation import hermite_state
from sim.orbit.node_forces import environment
from sim.sample_rows import write_sample


def _spring_force(dx, dy, dz, dvx, dvy, dvz, rest, stiffness, damping):
    """One tension-only Kelvin-Voigt cable: ``T = k (r - l) + c r'`` when ``r > l``, clipped at 0.

    ``d``, ``dv``: the far end's position [m] and velocity [m/s] relative to the near end; ``rest`` [m],
    ``stiffness`` [N/m], ``damping`` [N s/m]. Returns (force on the near end [N] (3; the far end takes its
    opposite), power dissipated beyond the elastic store [W], tension [N], strain [-]). The scalar kernel
    calls this per spring, the batched engine per spring and lane (``sim.massspring.lane_kernel``).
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
    tension = max(elastic + damping * rate, 0.0) if stretch > 0.0 else 0.0
    # Power into the spring beyond the elastic store: c r'^2 while damped, -k stretch r' when slack.
    return tension * ux, tension * uy, tension * uz, (tension - elastic) * rate, tension, stretch / rest


spring_force = njit(cache=True, error_model="numpy")(_spring_force)
# The scalar loop's copy, inlined by numba (measured: 8 % faster per step than leaving it to LLVM); the lanes
# call spring_force, which LLVM inlines there, as numba inlining 8 copies would triple their compile time.
_spring_force_inlined = njit(error_model="numpy", inline="always")(_spring_force)


@njit(cache=True, error_model="numpy")
def cable_forces(pos, vel, springs, rest, stiffness, damping, force):
    """Every cable's :func:`spring_force`, applied pairwise (they sum to zero to round-off).

    Overwrites ``force`` (n, 3) [N]; returns (power dissipated by the springs [W], largest tension [N],
    largest strain [-]).
    """
    force[:, :] = 0.0
    dissipated = 0.0
    largest_tension = 0.0
    largest_strain = 0.0
    for s in range(springs.shape[0]):
        a = springs[s, 0]
        b = springs[s, 1]
        fx, fy, fz, power, tension, strain = _spring_force_inlined(
            pos[b, 0] - pos[a, 0], pos[b, 1] - pos[a, 1], pos[b, 2] - pos[a, 2],
            vel[b, 0] - vel[a, 0], vel[b, 1] - vel[a, 1], vel[b, 2] - vel[a, 2], rest[s], stiffness[s], damping[s],
        )
        dissipated += power
        largest_tension = max(largest_tension, tension)
        largest_strain = max(largest_strain, strain)
        force[a, 0] += fx
        force[a, 1] += fy
        force[a, 2] += fz
        force[b, 0] -= fx
        force[b, 1] -= fy
        force[b, 2] -= fz
    return dissipated, largest_tension, largest_strain


@njit(cache=True, error_model="numpy")
def derivative(
    pos, vel, chaser_r, chaser_v, mass, springs, rest, stiffness, damping, ballistic, reflective, env, acc,
    target, stage, update,
):
    """Accelerations (into ``acc``) and the rates of the two energy accumulators.

    ``target`` (``sim.capture.coupling``): with a target, the contact forces join the cable forces and the
    body's rate goes to its RK4 ``stage`` (``update``: the state is a step's start).
    Returns (dissipated power [W], external power [W], largest tension [N], largest strain [-]).
    """
    dissipated, tension, strain = cable_forces(pos, vel, springs, rest, stiffness, damping, acc)
    target_power = 0.0
    if coupling.active(target):
        contact_loss, target_power, _, _, _ = coupling.target_derivative(
            pos, vel, chaser_r, chaser_v, springs, env, target, stage, update, acc
        )
        dissipated += contact_loss
    for i in range(pos.shape[0]):
        inv_m = 1.0 / mass[i]
        acc[i, 0] *= inv_m
        acc[i, 1] *= inv_m
        acc[i, 2] *= inv_m
    external = environment(pos, vel, chaser_r, chaser_v, mass, ballistic, reflective, env, acc)
    if coupling.active(target):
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


@njit(cache=True, error_model="numpy")
def _rk4_step(pos, vel, carry, dt, r0, v0, r1, v1, h, tau, dtau, model, work, target):
    """One classical Runge-Kutta step of the nodes (and of the target's body, if any); returns (largest
    tension, largest strain) at its start."""
    mass, springs, rest, stiffness, damping, ballistic, reflective, env = model
    k1a, k2a, k3a, k4a, k2v, k3v, stage_pos, stage_vel, cr, cv = work
    n = pos.shape[0]
    half = 0.5 * dt
    hermite_state(r0, v0, r1, v1, h, tau, cr, cv)
    d1, w1, tension, strain = derivative(
        pos, vel, cr, cv, mass, springs, rest, stiffness, damping, ballistic, reflective, env, k1a, target, 0, True
    )
    with_target = coupling.active(target)
    if with_target:
        coupling.stage_body(target, 0, half)
    for i in range(n):
        for k in range(3):
            stage_pos[i, k] = pos[i, k] + half * vel[i, k]
            stage_vel[i, k] = vel[i, k] + half * k1a[i, k]
    hermite_state(r0, v0, r1, v1, h, tau + 0.5 * dtau, cr, cv)
    d2, w2, _, _ = derivative(
        stage_pos, stage_vel, cr, cv, mass, springs, rest, stiffness, damping, ballistic, reflective, env, k2a,
        target, 1, False,
    )
    if with_target:
        coupling.stage_body(target, 1, half)
    for i in range(n):
        for k in range(3):
            k2v[i, k] = stage_vel[i, k]
            stage_pos[i, k] = pos[i, k] + half * k2v[i, k]
            stage_vel[i, k] = vel[i, k] + half * k2a[i, k]
    d3, w3, _, _ = derivative(
        stage_pos, stage_vel, cr, cv, mass, springs, rest, stiffness, damping, ballistic, reflective, env, k3a,
        target, 2, False,
    )
    if with_target:
        coupling.stage_body(target, 2, dt)
    for i in range(n):
        for k in range(3):
            k3v[i, k] = stage_vel[i, k]
            stage_pos[i, k] = pos[i, k] + dt * k3v[i, k]
            stage_vel[i, k] = vel[i, k] + dt * k3a[i, k]
    hermite_state(r0, v0, r1, v1, h, tau + dtau, cr, cv)
    d4, w4, _, _ = derivative(
        stage_pos, stage_vel, cr, cv, mass, springs, rest, stiffness, damping, ballistic, reflective, env, k4a,
        target, 3, False,
    )
    if with_target:
        coupling.finish_body(target, dt)
    sixth = dt / 6.0
    for i in range(n):
        for k in range(3):
            pos[i, k] += sixth * (vel[i, k] + 2.0 * k2v[i, k] + 2.0 * k3v[i, k] + stage_vel[i, k])
            vel[i, k] += sixth * (k1a[i, k] + 2.0 * k2a[i, k] + 2.0 * k3a[i, k] + k4a[i, k])
    carry[CARRY_DISSIPATED] += sixth * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
    carry[CARRY_WORK] += sixth * (w1 + 2.0 * w2 + 2.0 * w3 + w4)
    return tension, strain


@njit(cache=True, error_model="numpy")
def _verlet_step(pos, vel, acc, carry, dt, r0, v0, r1, v1, h, tau, dtau, model, work, target):
    """One velocity-Verlet step with the velocity-dependent (damping) forces evaluated at the predicted
    velocity ``v + dt a`` (Groot & Warren 1997, lambda = 1/2). Symplectic, and energy-conserving to O(dt^2),
    without damping; one force evaluation per step. ``acc`` carries the accelerations between steps.
    Returns (largest tension, largest strain) at the step's end. (A target is refused with Verlet:
    ``target`` is the inactive placeholder here.)"""
    mass, springs, rest, stiffness, damping, ballistic, reflective, env = model
    k1a, _, _, _, _, _, _, stage_vel, cr, cv = work
    n = pos.shape[0]
    half = 0.5 * dt
    tension = strain = 0.0
    if carry[CARRY_READY] == 0.0:
        hermite_state(r0, v0, r1, v1, h, tau, cr, cv)
        d0, w0, tension, strain = derivative(
            pos, vel, cr, cv, mass, springs, rest, stiffness, damping, ballistic, reflective, env, acc, target, 0,
            False,
        )
        carry[CARRY_POWER_D] = d0
        carry[CARRY_POWER_W] = w0
        carry[CARRY_READY] = 1.0
    for i in range(n):
        for k in range(3):
            vel[i, k] += half * acc[i, k]
            pos[i, k] += dt * vel[i, k]
            stage_vel[i, k] = vel[i, k] + half * acc[i, k]
    hermite_state(r0, v0, r1, v1, h, tau + dtau, cr, cv)
    d1, w1, tension, strain = derivative(
        pos, stage_vel, cr, cv, mass, springs, rest, stiffness, damping, ballistic, reflective, env, k1a, target, 0,
        False,
    )
    for i in range(n):
        for k in range(3):
            acc[i, k] = k1a[i, k]
            vel[i, k] += half * acc[i, k]
    carry[CARRY_DISSIPATED] += half * (carry[CARRY_POWER_D] + d1)
    carry[CARRY_WORK] += half * (carry[CARRY_POWER_W] + w1)
    carry[CARRY_POWER_D] = d1
    carry[CARRY_POWER_W] = w1
    return tension, strain


@njit(cache=True, error_model="numpy")
def advance(
    method, pos, vel, acc, carry, ephemeris_r, ephemeris_v, sample_interval, steps_per_sample, model, bullets,
    out_bullet_pos, out_bullet_vel, out_com, out_com_vel, out_scalars, out_positions, target, out_body,
    out_contact,
):
    """Advance ``len(ephemeris_r) - 1`` output samples in place with ``method`` (``METHOD_*``).

    ``pos``, ``vel``, ``acc`` (n, 3) and ``carry`` (``CARRY_*``) are the state; ``model`` the tuple
    (mass, springs, rest, stiffness, damping, ballistic, reflective, env); ``ephemeris_r``, ``ephemeris_v``
    (S+1, 3) the chaser's exact state at the chunk's sample times. Sample s (1-based within the chunk) is
    written to row s-1 of the ``out_*`` arrays; scalar rows hold E_kin, E_el, dissipated, work, and the
    largest tension and strain over the interval. Returns the number of samples completed: fewer than asked
    only if the state stopped being finite. With a target (``sim.capture.coupling``) its body state goes to
    ``out_body`` (S, 16), the largest total normal force [N] and contact count over each interval to
    ``out_contact`` (S, 2), and its kinetic and contact energy join the sample's energies.
    """
    n = pos.shape[0]
    work = (
        np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
        np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty(3), np.empty(3),
    )
    mass, springs, rest, stiffness = model[0], model[1], model[2], model[3]
    samples = ephemeris_r.shape[0] - 1
    for s in range(samples):
        r0 = ephemeris_r[s]
        v0 = ephemeris_v[s]
        r1 = ephemeris_r[s + 1]
        v1 = ephemeris_v[s + 1]
        largest_tension = 0.0
        largest_strain = 0.0
        steps = steps_per_sample
        if coupling.active(target):  # the contact's step where the net is near the target
            steps = coupling.steps_in_interval(pos, vel, mass, springs, target, sample_interval, steps_per_sample)
        dt = sample_interval / steps
        dtau = 1.0 / steps
        for step in range(steps):
            tau = step * dtau
            if method == METHOD_RK4:
                tension, strain = _rk4_step(
                    pos, vel, carry, dt, r0, v0, r1, v1, sample_interval, tau, dtau, model, work, target
                )
            else:
                tension, strain = _verlet_step(
                    pos, vel, acc, carry, dt, r0, v0, r1, v1, sample_interval, tau, dtau, model, work, target
                )
            largest_tension = max(largest_tension, tension)
            largest_strain = max(largest_strain, strain)
        kinetic, elastic = measure(
            pos, vel, mass, springs, rest, stiffness, bullets, out_bullet_pos[s], out_bullet_vel[s], out_com[s],
            out_com_vel[s],
        )
        if coupling.active(target):
            body_kinetic, contact_energy = coupling.measure_target(pos, vel, r1, v1, springs, model[7], target)
            kinetic += body_kinetic
            elastic += contact_energy
            coupling.record_sample(target, s, out_body, out_contact, steps)
        write_sample(
            out_scalars, s, kinetic, elastic, carry[CARRY_DISSIPATED], carry[CARRY_WORK], largest_tension,
            largest_strain,
        )
        out_positions[s, :, :] = pos
        if not np.isfinite(kinetic + elastic):
            return s
    return samples
