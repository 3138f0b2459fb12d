"""Environment forces on the net's nodes relative to the chaser, for both engines' inner loops.

``env`` is a float vector of switches and constants (layout ``ENV_*`` below), built once per run by
:func:`sim.environment.run_environment`.
"""

import functools
import math

from numba import types

from sim.constants import R_EARTH
from sim.jit import njit
from sim.orbit import forces
from sim.orbit.atmosphere import density

# Layout of the environment vector ``env`` passed to the kernels.
ENV_GRAVITY, ENV_J2, ENV_DRAG, ENV_SRP, ENV_ECLIPSE = 0, 1, 2, 3, 4
ENV_CONST = 5  # 5, 6, 7: constant acceleration [m/s^2]
ENV_SUN = 8  # 8, 9, 10: unit vector Earth -> Sun
ENV_SRP_PRESSURE = 11  # radiation pressure at the Sun's distance [N/m^2]
ENV_SIZE = 12


@njit(cache=True, error_model="numpy")
def gravity_at(x, y, z, use_j2):
    """Central gravity, plus J2 with ``use_j2``, at the ECI position ``x, y, z`` [m] [m/s^2]."""
    gx, gy, gz = forces.two_body(x, y, z)
    if use_j2:
        jx, jy, jz = forces.j2(x, y, z)
        gx += jx
        gy += jy
        gz += jz
    return gx, gy, gz


@njit(cache=True, error_model="numpy")
def chaser_gravity(cx, cy, cz, gravity, use_j2):
    """:func:`gravity_at` the chaser's position ``c`` [m] (zero without ``gravity``) [m/s^2]: what the
    relative motion subtracts from each node's."""
    if not gravity:
        return 0.0, 0.0, 0.0
    return gravity_at(cx, cy, cz, use_j2)


def _node_acceleration(px, py, pz, vx, vy, vz, mass, ballistic, reflective, chaser, field, switches):
    """The environment's relative acceleration of one node [m/s^2] and its power on the relative motion [W].

    ``p``, ``v``: the node's position [m] and velocity [m/s] relative to the chaser; ``mass`` [kg],
    ``ballistic`` (Cd A / m [m^2/kg]) and ``reflective`` (Cr A / m [m^2/kg]) the node's; ``chaser`` the tuple
    (position [m] (3), velocity [m/s] (3), :func:`chaser_gravity` [m/s^2] (3), air density [kg/m^3]);
    ``field`` (constant acceleration [m/s^2] (3), unit vector to the Sun (3), radiation pressure [N/m^2]);
    ``switches`` (gravity, J2, drag, SRP, eclipse). The scalar kernels call this per node, the batched engine
    per node and lane (``sim.massspring.lane_kernel``): one definition of the environment's physics. The
    per-node conditions (no ballistic coefficient, not reflective, in shadow) select a computed value rather
    than branch, so that 8 lanes' copies stay side by side for the vectoriser.
    """
    gravity, use_j2, use_drag, use_srp, use_eclipse = switches
    cx, cy, cz, vcx, vcy, vcz, gcx, gcy, gcz, rho_atm = chaser
    ax, ay, az, sx, sy, sz, pressure = field
    x = cx + px
    y = cy + py
    z = cz + pz
    if gravity:
        gx, gy, gz = gravity_at(x, y, z, use_j2)
        ax += gx - gcx
        ay += gy - gcy
        az += gz - gcz
    if use_drag:
        dx, dy, dz = forces.drag(x, y, z, vcx + vx, vcy + vy, vcz + vz, ballistic, rho_atm)
        on = ballistic > 0.0
        ax = ax + dx if on else ax
        ay = ay + dy if on else ay
        az = az + dz if on else az
    if use_srp:
        shadow = use_eclipse & forces.in_shadow(x, y, z, sx, sy, sz)
        on = (reflective > 0.0) & (shadow ^ True)
        rx, ry, rz = forces.solar_radiation(sx, sy, sz, pressure, reflective)
        ax = ax + rx if on else ax
        ay = ay + ry if on else ay
        az = az + rz if on else az
    return ax, ay, az, mass * (ax * vx + ay * vy + az * vz)


node_acceleration = njit(cache=True, error_model="numpy")(_node_acceleration)
# The scalar loop's copy, inlined by numba; the lanes call node_acceleration, which LLVM inlines there (as
# for sim.massspring.kernel.spring_force).
_node_acceleration_inlined = njit(error_model="numpy", inline="always")(_node_acceleration)


@njit(cache=True, error_model="numpy")
def switches_of(env):
    """The switches (gravity, J2, drag, SRP, eclipse) of an environment vector, as :func:`node_acceleration`
    takes them."""
    return env[ENV_GRAVITY] != 0.0, env[ENV_J2] != 0.0, env[ENV_DRAG] != 0.0, env[ENV_SRP] != 0.0, (
        env[ENV_ECLIPSE] != 0.0
    )


WORK_ROWS = 10
"""Rows of :func:`environment`'s scratch array: the nodes' positions and velocities (6), then their
accelerations (3) and powers (1), one row per component."""


@njit(error_model="numpy", inline="always")
def _nodes(work, mass, ballistic, reflective, chaser, field, switches):
    """:func:`node_acceleration` of every node, from and into ``work`` (``WORK_ROWS``, n) rows. No reduction
    and unit strides: LLVM vectorises this loop (8 nodes per AVX-512 instruction) with each node's arithmetic
    unchanged, so the results are the same bits as one node at a time."""
    px, py, pz, vx, vy, vz = work[0], work[1], work[2], work[3], work[4], work[5]
    ox, oy, oz, op = work[6], work[7], work[8], work[9]
    for i in range(work.shape[1]):
        ax, ay, az, power = _node_acceleration_inlined(
            px[i], py[i], pz[i], vx[i], vy[i], vz[i], mass[i], ballistic[i], reflective[i], chaser, field, switches,
        )
        ox[i] = ax
        oy[i] = ay
        oz[i] = az
        op[i] = power


@njit(cache=True, error_model="numpy")
def setting(chaser_r, chaser_v, env):
    """What :func:`node_acceleration` takes besides the node, for one evaluation: (switches, chaser, field),
    from the chaser's position ``chaser_r`` [m] and velocity ``chaser_v`` [m/s] and the environment vector."""
    switches = switches_of(env)
    gravity, use_j2, use_drag = switches[0], switches[1], switches[2]
    cx, cy, cz = chaser_r[0], chaser_r[1], chaser_r[2]
    gcx, gcy, gcz = chaser_gravity(cx, cy, cz, gravity, use_j2)
    rho_atm = 0.0
    if use_drag:
        # One density for the whole net: across 10 m the scale height (> 50 km) changes it by < 2e-4.
        rho_atm = density(math.sqrt(cx * cx + cy * cy + cz * cz) - R_EARTH)
    chaser = (cx, cy, cz, chaser_v[0], chaser_v[1], chaser_v[2], gcx, gcy, gcz, rho_atm)
    field = (
        env[ENV_CONST], env[ENV_CONST + 1], env[ENV_CONST + 2], env[ENV_SUN], env[ENV_SUN + 1], env[ENV_SUN + 2],
        env[ENV_SRP_PRESSURE],
    )
    return switches, chaser, field


@njit(cache=True, error_model="numpy")
def environment(pos, vel, chaser_r, chaser_v, mass, ballistic, reflective, env, acc, work):
    """Add the environment's relative acceleration of every node to ``acc`` (n, 3) [m/s^2].

    Returns the power of these forces on the relative motion [W]. ``work`` (``WORK_ROWS``, n) is the caller's
    scratch space: nothing here allocates, so that the ANCF sample loop, compiled without numba's reference
    counting, can call it.

    Hand-written for speed: with every perturbation on (the default), the nodes' states are copied into rows
    (structure of arrays) so that the node loop vectorises (:func:`_nodes`), and the power is summed
    afterwards in node order, as before: the same bits (tests/test_kernel_pins.py). Measured on the default
    net mid-deployment (121 nodes), CPU time per call, medians of 5 fresh processes each, alternating with
    9bf5631: 1.82 -> 0.89 us (the whole derivative 4.64 -> 3.72 us); LLVM left the loop over the (n, 3)
    arrays scalar.
    """
    switches, chaser, field = setting(chaser_r, chaser_v, env)
    gravity, use_j2, use_drag, use_srp, use_eclipse = switches
    n = pos.shape[0]
    power = 0.0
    if gravity and use_j2 and use_drag and use_srp and use_eclipse:
        for i in range(n):
            for k in range(3):
                work[k, i] = pos[i, k]
                work[3 + k, i] = vel[i, k]
        _nodes(work, mass, ballistic, reflective, chaser, field, (True, True, True, True, True))
        for i in range(n):
            for k in range(3):
                acc[i, k] += work[6 + k, i]
            power += work[9, i]
        return power
    # Other switch settings (free space, tests): one node at a time. Packed, their loop kept its branches and
    # the copies made it slower (two-body alone: 0.78 -> 0.90 us per call).
    for i in range(n):
        ax, ay, az, node_power = _node_acceleration_inlined(
            pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], vel[i, 1], vel[i, 2], mass[i], ballistic[i], reflective[i],
            chaser, field, switches,
        )
        acc[i, 0] += ax
        acc[i, 1] += ay
        acc[i, 2] += az
        power += node_power
    return power


@functools.cache
def compile_without_slp() -> None:
    """Compile (or load from numba's cache) the environment's scalar functions with LLVM's SLP vectoriser
    off, once per process, before a kernel compiled with it on (``sim.massspring.lane_ops.slp_vectorize``)
    would compile them as its callees.

    Why: compiled on their own with SLP, their x, y and z arithmetic is packed in pairs, and the 8 nodes
    (or 8 lanes) that the mass-spring kernels set side by side are then no longer packed together. Which
    of the two a process got depended on whether the ANCF kernel (no SLP) had compiled them first. Measured
    on an AMD znver3 (AVX2), quiet, fresh processes alternating, caches compiled each way: the default
    deployment's run 0.147 -> 0.120 s (0.82x), the scalar kernel 15 -> 12.5 us per step and 16 lanes for
    0.3 s 0.514 -> 0.436 s (0.85x) in ``bench/_lanes_run.py``; the same numbers (SLP reorders no
    arithmetic). Each function is compiled here with the signatures the kernels call it with (a compiled
    caller loaded from the cache does not load its callees)."""
    x, y, z, v = R_EARTH + 7.0e5, 1.0, 2.0, 7.5e3
    forces.two_body(x, y, z)
    forces.j2(x, y, z)
    forces.drag(x, y, z, 1.0, v, 0.0, 1.0, 1.0e-13)
    forces.in_shadow(x, y, z, 1.0, 0.0, 0.0)
    forces.solar_radiation(1.0, 0.0, 0.0, 4.56e-6, 1.0)
    density(7.0e5)
    for use_j2 in (types.boolean, types.literal(True), types.literal(False)):
        gravity_at.compile((types.float64, types.float64, types.float64, use_j2))
    chaser_gravity(x, y, z, True, True)
