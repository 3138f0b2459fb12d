"""The mass-spring engine for many scenarios at once: ``LANES`` (8) scenarios that share the net's
topology, the integrator and the step are integrated together, every array holding the 8 lanes' values
contiguously (positions ``pos[node, component, lane]``). Each spring and node operation then works on 8
consecutive doubles with no scatter conflicts: written as 8-tuples (``_ld``/``_st``, ``_add``, ...), the
8 copies of each scalar operation sit side by side and LLVM's SLP vectoriser packs them into one vector
instruction (numba leaves that pass off by default; :func:`_slp_vectorize` turns it on while compiling).

Each lane performs exactly the scalar operations of :mod:`sim.massspring.kernel` in the same order (no
fastmath, no reassociation), so a lane reproduces :func:`sim.simulate` of its scenario bit for bit. Keep the
two in step: ``tests/test_sim_batch.py`` compares them.

Lane-shaped arrays (SI units, as in :mod:`sim.massspring.kernel`):
``mass, ballistic, reflective`` (n, LANES); ``rest, stiffness, damping`` (s, LANES); ``env`` (ENV_SIZE, LANES)
(the switches must agree across lanes); ``carry`` (CARRY_SIZE, LANES); chaser states (3, LANES).
"""

import contextlib
import math

import numba
import numpy as np
from numba import njit

from sim.constants import J2_EARTH, MU_EARTH, OMEGA_EARTH, R_EARTH
from sim.driver import (
    SAMPLE_DISSIPATED,
    SAMPLE_ELASTIC,
    SAMPLE_KINETIC,
    SAMPLE_SIZE,
    SAMPLE_STRAIN,
    SAMPLE_TENSION,
    SAMPLE_WORK,
)
from sim.massspring.kernel import CARRY_DISSIPATED, CARRY_POWER_D, CARRY_POWER_W, CARRY_READY, CARRY_WORK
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
)

LANES = 8
"""Scenarios integrated together. The kernels are written for exactly 8 lanes: each per-lane quantity is an
8-tuple (``_ld``/``_st`` move 8 consecutive doubles), so that after inlining the 8 copies of every scalar
operation sit side by side and LLVM's SLP vectoriser packs them into vector instructions (no aliasing
question between lanes, unlike a loop over lanes with stores into the force array)."""

METHOD_RK4 = 0
METHOD_VERLET = 1

_R2 = R_EARTH * R_EARTH
_U1, _U2, _U3, _U4, _U5, _U6, _U7 = (np.uint64(k) for k in range(1, 8))


@contextlib.contextmanager
def _slp_vectorize():
    """Compile with LLVM's SLP vectoriser, which numba leaves off by default (``NUMBA_SLP_VECTORIZE``). It
    packs isomorphic scalar operations without reassociating them: results are unchanged."""
    previous = numba.config.SLP_VECTORIZE
    numba.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.config.SLP_VECTORIZE = previous


# --- per-lane scalar pieces, written exactly as in sim.orbit.forces / sim.orbit.node_forces -------------


@njit(cache=True, error_model="numpy")
def _two_body(x, y, z):
    r2 = x * x + y * y + z * z
    factor = -MU_EARTH / (r2 * math.sqrt(r2))
    return factor * x, factor * y, factor * z


@njit(cache=True, error_model="numpy")
def _j2(x, y, z):
    mu, j2_coefficient, radius = MU_EARTH, J2_EARTH, R_EARTH
    r2 = x * x + y * y + z * z
    factor = -1.5 * j2_coefficient * mu * radius * radius / (r2 * r2 * math.sqrt(r2))
    z2 = 5.0 * z * z / r2
    return factor * x * (1.0 - z2), factor * y * (1.0 - z2), factor * z * (3.0 - z2)


# --- 8-lane tuple operations (generated; one line per lane keeps each a plain scalar expression) --------


@njit(cache=True, error_model="numpy")
def _ld(x, o):
    u = np.uint64(o)  # unsigned: no negative-index wraparound, so the 8 loads are provably consecutive
    return (
        x[u], x[u + _U1], x[u + _U2], x[u + _U3], x[u + _U4], x[u + _U5], x[u + _U6], x[u + _U7],
    )


@njit(cache=True, error_model="numpy")
def _st(x, o, v):
    u = np.uint64(o)
    x[u] = v[0]
    x[u + _U1] = v[1]
    x[u + _U2] = v[2]
    x[u + _U3] = v[3]
    x[u + _U4] = v[4]
    x[u + _U5] = v[5]
    x[u + _U6] = v[6]
    x[u + _U7] = v[7]


@njit(cache=True, error_model="numpy")
def _st_add(x, o, v):
    u = np.uint64(o)
    x[u] += v[0]
    x[u + _U1] += v[1]
    x[u + _U2] += v[2]
    x[u + _U3] += v[3]
    x[u + _U4] += v[4]
    x[u + _U5] += v[5]
    x[u + _U6] += v[6]
    x[u + _U7] += v[7]


@njit(cache=True, error_model="numpy")
def _st_sub(x, o, v):
    u = np.uint64(o)
    x[u] -= v[0]
    x[u + _U1] -= v[1]
    x[u + _U2] -= v[2]
    x[u + _U3] -= v[3]
    x[u + _U4] -= v[4]
    x[u + _U5] -= v[5]
    x[u + _U6] -= v[6]
    x[u + _U7] -= v[7]


@njit(cache=True, error_model="numpy")
def _add(a, b):
    return (
        a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5], a[6] + b[6], a[7] + b[7],
    )


@njit(cache=True, error_model="numpy")
def _sub(a, b):
    return (
        a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3], a[4] - b[4], a[5] - b[5], a[6] - b[6], a[7] - b[7],
    )


@njit(cache=True, error_model="numpy")
def _mul(a, b):
    return (
        a[0] * b[0], a[1] * b[1], a[2] * b[2], a[3] * b[3], a[4] * b[4], a[5] * b[5], a[6] * b[6], a[7] * b[7],
    )


@njit(cache=True, error_model="numpy")
def _div(a, b):
    return (
        a[0] / b[0], a[1] / b[1], a[2] / b[2], a[3] / b[3], a[4] / b[4], a[5] / b[5], a[6] / b[6], a[7] / b[7],
    )


@njit(cache=True, error_model="numpy")
def _max(a, b):
    return (
        max(a[0], b[0]), max(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]), max(a[4], b[4]), max(a[5], b[5]),
        max(a[6], b[6]), max(a[7], b[7]),
    )


@njit(cache=True, error_model="numpy")
def _recip(a):
    return (
        1.0 / a[0], 1.0 / a[1], 1.0 / a[2], 1.0 / a[3], 1.0 / a[4], 1.0 / a[5], 1.0 / a[6], 1.0 / a[7],
    )


@njit(cache=True, error_model="numpy")
def _smul(c, a):
    return (
        c * a[0], c * a[1], c * a[2], c * a[3], c * a[4], c * a[5], c * a[6], c * a[7],
    )


@njit(cache=True, error_model="numpy")
def _axpy(a, c, b):
    return (
        a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2], a[3] + c * b[3], a[4] + c * b[4], a[5] + c * b[5],
        a[6] + c * b[6], a[7] + c * b[7],
    )


@njit(cache=True, error_model="numpy")
def _rk4_sum(a, b, c, d):
    return (
        a[0] + 2.0 * b[0] + 2.0 * c[0] + d[0], a[1] + 2.0 * b[1] + 2.0 * c[1] + d[1],
        a[2] + 2.0 * b[2] + 2.0 * c[2] + d[2], a[3] + 2.0 * b[3] + 2.0 * c[3] + d[3],
        a[4] + 2.0 * b[4] + 2.0 * c[4] + d[4], a[5] + 2.0 * b[5] + 2.0 * c[5] + d[5],
        a[6] + 2.0 * b[6] + 2.0 * c[6] + d[6], a[7] + 2.0 * b[7] + 2.0 * c[7] + d[7],
    )


@njit(cache=True, error_model="numpy")
def _norm(x, y, z):
    return (
        np.sqrt(x[0] * x[0] + y[0] * y[0] + z[0] * z[0]), np.sqrt(x[1] * x[1] + y[1] * y[1] + z[1] * z[1]),
        np.sqrt(x[2] * x[2] + y[2] * y[2] + z[2] * z[2]), np.sqrt(x[3] * x[3] + y[3] * y[3] + z[3] * z[3]),
        np.sqrt(x[4] * x[4] + y[4] * y[4] + z[4] * z[4]), np.sqrt(x[5] * x[5] + y[5] * y[5] + z[5] * z[5]),
        np.sqrt(x[6] * x[6] + y[6] * y[6] + z[6] * z[6]), np.sqrt(x[7] * x[7] + y[7] * y[7] + z[7] * z[7]),
    )


@njit(cache=True, error_model="numpy")
def _inv_clamped(a):
    return (
        1.0 / max(a[0], 1e-300), 1.0 / max(a[1], 1e-300), 1.0 / max(a[2], 1e-300), 1.0 / max(a[3], 1e-300),
        1.0 / max(a[4], 1e-300), 1.0 / max(a[5], 1e-300), 1.0 / max(a[6], 1e-300), 1.0 / max(a[7], 1e-300),
    )


@njit(cache=True, error_model="numpy")
def _dot(ax, ay, az, bx, by, bz):
    return (
        ax[0] * bx[0] + ay[0] * by[0] + az[0] * bz[0], ax[1] * bx[1] + ay[1] * by[1] + az[1] * bz[1],
        ax[2] * bx[2] + ay[2] * by[2] + az[2] * bz[2], ax[3] * bx[3] + ay[3] * by[3] + az[3] * bz[3],
        ax[4] * bx[4] + ay[4] * by[4] + az[4] * bz[4], ax[5] * bx[5] + ay[5] * by[5] + az[5] * bz[5],
        ax[6] * bx[6] + ay[6] * by[6] + az[6] * bz[6], ax[7] * bx[7] + ay[7] * by[7] + az[7] * bz[7],
    )


@njit(cache=True, error_model="numpy")
def _stretch(length, rest):
    return (
        max(length[0] - rest[0], 0.0), max(length[1] - rest[1], 0.0), max(length[2] - rest[2], 0.0),
        max(length[3] - rest[3], 0.0), max(length[4] - rest[4], 0.0), max(length[5] - rest[5], 0.0),
        max(length[6] - rest[6], 0.0), max(length[7] - rest[7], 0.0),
    )


@njit(cache=True, error_model="numpy")
def _tension(stretch, elastic, damping, rate):
    return (
        max(elastic[0] + damping[0] * rate[0], 0.0) if stretch[0] > 0.0 else 0.0,
        max(elastic[1] + damping[1] * rate[1], 0.0) if stretch[1] > 0.0 else 0.0,
        max(elastic[2] + damping[2] * rate[2], 0.0) if stretch[2] > 0.0 else 0.0,
        max(elastic[3] + damping[3] * rate[3], 0.0) if stretch[3] > 0.0 else 0.0,
        max(elastic[4] + damping[4] * rate[4], 0.0) if stretch[4] > 0.0 else 0.0,
        max(elastic[5] + damping[5] * rate[5], 0.0) if stretch[5] > 0.0 else 0.0,
        max(elastic[6] + damping[6] * rate[6], 0.0) if stretch[6] > 0.0 else 0.0,
        max(elastic[7] + damping[7] * rate[7], 0.0) if stretch[7] > 0.0 else 0.0,
    )


@njit(cache=True, error_model="numpy")
def _dissipation(tension, elastic, rate):
    return (
        (tension[0] - elastic[0]) * rate[0], (tension[1] - elastic[1]) * rate[1], (tension[2] - elastic[2]) * rate[2],
        (tension[3] - elastic[3]) * rate[3], (tension[4] - elastic[4]) * rate[4], (tension[5] - elastic[5]) * rate[5],
        (tension[6] - elastic[6]) * rate[6], (tension[7] - elastic[7]) * rate[7],
    )


@njit(cache=True, error_model="numpy")
def _power(m, ax, ay, az, vx, vy, vz):
    return (
        m[0] * (ax[0] * vx[0] + ay[0] * vy[0] + az[0] * vz[0]),
        m[1] * (ax[1] * vx[1] + ay[1] * vy[1] + az[1] * vz[1]),
        m[2] * (ax[2] * vx[2] + ay[2] * vy[2] + az[2] * vz[2]),
        m[3] * (ax[3] * vx[3] + ay[3] * vy[3] + az[3] * vz[3]),
        m[4] * (ax[4] * vx[4] + ay[4] * vy[4] + az[4] * vz[4]),
        m[5] * (ax[5] * vx[5] + ay[5] * vy[5] + az[5] * vz[5]),
        m[6] * (ax[6] * vx[6] + ay[6] * vy[6] + az[6] * vz[6]),
        m[7] * (ax[7] * vx[7] + ay[7] * vy[7] + az[7] * vz[7]),
    )


@njit(cache=True, error_model="numpy")
def _two_body8(x, y, z):
    r0 = _two_body(x[0], y[0], z[0])
    r1 = _two_body(x[1], y[1], z[1])
    r2 = _two_body(x[2], y[2], z[2])
    r3 = _two_body(x[3], y[3], z[3])
    r4 = _two_body(x[4], y[4], z[4])
    r5 = _two_body(x[5], y[5], z[5])
    r6 = _two_body(x[6], y[6], z[6])
    r7 = _two_body(x[7], y[7], z[7])
    return (
        (r0[0], r1[0], r2[0], r3[0], r4[0], r5[0], r6[0], r7[0]),
        (r0[1], r1[1], r2[1], r3[1], r4[1], r5[1], r6[1], r7[1]),
        (r0[2], r1[2], r2[2], r3[2], r4[2], r5[2], r6[2], r7[2]),
    )


@njit(cache=True, error_model="numpy")
def _j28(x, y, z):
    r0 = _j2(x[0], y[0], z[0])
    r1 = _j2(x[1], y[1], z[1])
    r2 = _j2(x[2], y[2], z[2])
    r3 = _j2(x[3], y[3], z[3])
    r4 = _j2(x[4], y[4], z[4])
    r5 = _j2(x[5], y[5], z[5])
    r6 = _j2(x[6], y[6], z[6])
    r7 = _j2(x[7], y[7], z[7])
    return (
        (r0[0], r1[0], r2[0], r3[0], r4[0], r5[0], r6[0], r7[0]),
        (r0[1], r1[1], r2[1], r3[1], r4[1], r5[1], r6[1], r7[1]),
        (r0[2], r1[2], r2[2], r3[2], r4[2], r5[2], r6[2], r7[2]),
    )


@njit(cache=True, error_model="numpy")
def _sub_mul(a, c, b):
    return (
        a[0] - c[0] * b[0], a[1] - c[1] * b[1], a[2] - c[2] * b[2], a[3] - c[3] * b[3], a[4] - c[4] * b[4],
        a[5] - c[5] * b[5], a[6] - c[6] * b[6], a[7] - c[7] * b[7],
    )


@njit(cache=True, error_model="numpy")
def _axmy(a, c, b):
    return (
        a[0] - c * b[0], a[1] - c * b[1], a[2] - c * b[2], a[3] - c * b[3], a[4] - c * b[4], a[5] - c * b[5],
        a[6] - c * b[6], a[7] - c * b[7],
    )


@njit(cache=True, error_model="numpy")
def _add_if(a, b, on):
    return (
        a[0] + b[0] if on[0] > 0.0 else a[0], a[1] + b[1] if on[1] > 0.0 else a[1],
        a[2] + b[2] if on[2] > 0.0 else a[2], a[3] + b[3] if on[3] > 0.0 else a[3],
        a[4] + b[4] if on[4] > 0.0 else a[4], a[5] + b[5] if on[5] > 0.0 else a[5],
        a[6] + b[6] if on[6] > 0.0 else a[6], a[7] + b[7] if on[7] > 0.0 else a[7],
    )


@njit(cache=True, error_model="numpy")
def _drag_factor(rho, ballistic, speed):
    return (
        -0.5 * rho[0] * ballistic[0] * speed[0], -0.5 * rho[1] * ballistic[1] * speed[1],
        -0.5 * rho[2] * ballistic[2] * speed[2], -0.5 * rho[3] * ballistic[3] * speed[3],
        -0.5 * rho[4] * ballistic[4] * speed[4], -0.5 * rho[5] * ballistic[5] * speed[5],
        -0.5 * rho[6] * ballistic[6] * speed[6], -0.5 * rho[7] * ballistic[7] * speed[7],
    )


@njit(cache=True, error_model="numpy")
def _neg_mul(a, b):
    return (
        -a[0] * b[0], -a[1] * b[1], -a[2] * b[2], -a[3] * b[3], -a[4] * b[4], -a[5] * b[5], -a[6] * b[6],
        -a[7] * b[7],
    )


@njit(cache=True, error_model="numpy")
def _srp_lane_on(reflective, along, px, py, pz, eclipse):
    shadow = eclipse & (along < 0.0) & (px * px + py * py + pz * pz < _R2)
    return 1.0 if (reflective > 0.0) & (shadow ^ True) else 0.0


@njit(cache=True, error_model="numpy")
def _srp_on(reflective, along, px, py, pz, eclipse):
    """1.0 where the node reflects and (with ``eclipse``) is not in the cylindrical shadow, else 0.0."""
    return (
        _srp_lane_on(reflective[0], along[0], px[0], py[0], pz[0], eclipse),
        _srp_lane_on(reflective[1], along[1], px[1], py[1], pz[1], eclipse),
        _srp_lane_on(reflective[2], along[2], px[2], py[2], pz[2], eclipse),
        _srp_lane_on(reflective[3], along[3], px[3], py[3], pz[3], eclipse),
        _srp_lane_on(reflective[4], along[4], px[4], py[4], pz[4], eclipse),
        _srp_lane_on(reflective[5], along[5], px[5], py[5], pz[5], eclipse),
        _srp_lane_on(reflective[6], along[6], px[6], py[6], pz[6], eclipse),
        _srp_lane_on(reflective[7], along[7], px[7], py[7], pz[7], eclipse),
    )


@njit(cache=True, error_model="numpy")
def cable_forces(p, v, springs, rest, stiffness, damping, f):
    """:func:`sim.massspring.kernel.cable_forces` per lane, on flat arrays (``rest`` etc. (s, LANES) flat).

    Overwrites ``f``; returns 8-tuples (dissipated power, largest tension, largest strain)."""
    f[:] = 0.0
    zero = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    dissipated = largest_tension = largest_strain = zero
    for s in range(springs.shape[0]):
        a = springs[s, 0] * (3 * LANES)
        b = springs[s, 1] * (3 * LANES)
        o = s * LANES
        pax, pay, paz = _ld(p, a), _ld(p, a + LANES), _ld(p, a + 2 * LANES)
        pbx, pby, pbz = _ld(p, b), _ld(p, b + LANES), _ld(p, b + 2 * LANES)
        vax, vay, vaz = _ld(v, a), _ld(v, a + LANES), _ld(v, a + 2 * LANES)
        vbx, vby, vbz = _ld(v, b), _ld(v, b + LANES), _ld(v, b + 2 * LANES)
        r, k, c = _ld(rest, o), _ld(stiffness, o), _ld(damping, o)
        dx, dy, dz = _sub(pbx, pax), _sub(pby, pay), _sub(pbz, paz)
        length = _norm(dx, dy, dz)
        inv = _inv_clamped(length)
        ux, uy, uz = _mul(dx, inv), _mul(dy, inv), _mul(dz, inv)
        rate = _dot(_sub(vbx, vax), _sub(vby, vay), _sub(vbz, vaz), ux, uy, uz)
        stretch = _stretch(length, r)
        elastic = _mul(k, stretch)
        tension = _tension(stretch, elastic, c, rate)
        dissipated = _add(dissipated, _dissipation(tension, elastic, rate))
        largest_tension = _max(largest_tension, tension)
        largest_strain = _max(largest_strain, _div(stretch, r))
        fx, fy, fz = _mul(tension, ux), _mul(tension, uy), _mul(tension, uz)
        _st_add(f, a, fx)
        _st_add(f, a + LANES, fy)
        _st_add(f, a + 2 * LANES, fz)
        _st_sub(f, b, fx)
        _st_sub(f, b + LANES, fy)
        _st_sub(f, b + 2 * LANES, fz)
    return dissipated, largest_tension, largest_strain


@njit(cache=True, error_model="numpy")
def environment(p, v, cr, cv, mass, ballistic, reflective, env, f):
    """:func:`sim.orbit.node_forces.environment` per lane: adds to ``f``; returns the power (8-tuple).
    ``cr``, ``cv`` (3, LANES) flat; ``env`` (ENV_SIZE, LANES) flat, switches read from lane 0."""
    gravity = env[ENV_GRAVITY * LANES] != 0.0
    use_j2 = env[ENV_J2 * LANES] != 0.0
    use_drag = env[ENV_DRAG * LANES] != 0.0
    use_srp = env[ENV_SRP * LANES] != 0.0
    use_eclipse = env[ENV_ECLIPSE * LANES] != 0.0
    cx, cy, cz = _ld(cr, 0), _ld(cr, LANES), _ld(cr, 2 * LANES)
    vcx, vcy, vcz = _ld(cv, 0), _ld(cv, LANES), _ld(cv, 2 * LANES)
    zero = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    gcx = gcy = gcz = zero
    if gravity:
        gcx, gcy, gcz = _two_body8(cx, cy, cz)
        if use_j2:
            jx, jy, jz = _j28(cx, cy, cz)
            gcx, gcy, gcz = _add(gcx, jx), _add(gcy, jy), _add(gcz, jz)
    rho = zero
    if use_drag:
        rho = (
            density(math.sqrt(cx[0] * cx[0] + cy[0] * cy[0] + cz[0] * cz[0]) - R_EARTH),
            density(math.sqrt(cx[1] * cx[1] + cy[1] * cy[1] + cz[1] * cz[1]) - R_EARTH),
            density(math.sqrt(cx[2] * cx[2] + cy[2] * cy[2] + cz[2] * cz[2]) - R_EARTH),
            density(math.sqrt(cx[3] * cx[3] + cy[3] * cy[3] + cz[3] * cz[3]) - R_EARTH),
            density(math.sqrt(cx[4] * cx[4] + cy[4] * cy[4] + cz[4] * cz[4]) - R_EARTH),
            density(math.sqrt(cx[5] * cx[5] + cy[5] * cy[5] + cz[5] * cz[5]) - R_EARTH),
            density(math.sqrt(cx[6] * cx[6] + cy[6] * cy[6] + cz[6] * cz[6]) - R_EARTH),
            density(math.sqrt(cx[7] * cx[7] + cy[7] * cy[7] + cz[7] * cz[7]) - R_EARTH),
        )
    sx, sy, sz = _ld(env, ENV_SUN * LANES), _ld(env, (ENV_SUN + 1) * LANES), _ld(env, (ENV_SUN + 2) * LANES)
    pressure = _ld(env, ENV_SRP_PRESSURE * LANES)
    ax0, ay0, az0 = _ld(env, ENV_CONST * LANES), _ld(env, (ENV_CONST + 1) * LANES), _ld(env, (ENV_CONST + 2) * LANES)
    power = zero
    for i in range(p.size // (3 * LANES)):
        o = i * (3 * LANES)
        m = i * LANES
        ax, ay, az = ax0, ay0, az0
        x = _add(cx, _ld(p, o))
        y = _add(cy, _ld(p, o + LANES))
        z = _add(cz, _ld(p, o + 2 * LANES))
        vx, vy, vz = _ld(v, o), _ld(v, o + LANES), _ld(v, o + 2 * LANES)
        if gravity:
            gx, gy, gz = _two_body8(x, y, z)
            if use_j2:
                jx, jy, jz = _j28(x, y, z)
                gx, gy, gz = _add(gx, jx), _add(gy, jy), _add(gz, jz)
            ax, ay, az = _add(ax, _sub(gx, gcx)), _add(ay, _sub(gy, gcy)), _add(az, _sub(gz, gcz))
        if use_drag:
            # sim.orbit.forces.drag, where the node has a ballistic coefficient (computed anyway, then selected).
            bc = _ld(ballistic, m)
            wx, wy, wz = _add(vcx, vx), _add(vcy, vy), _add(vcz, vz)
            ux, uy = _axpy(wx, OMEGA_EARTH, y), _axmy(wy, OMEGA_EARTH, x)
            factor = _drag_factor(rho, bc, _norm(ux, uy, wz))
            ax, ay, az = _add_if(ax, _mul(factor, ux), bc), _add_if(ay, _mul(factor, uy), bc), _add_if(
                az, _mul(factor, wz), bc
            )
        if use_srp:
            # sim.orbit.forces.solar_radiation, where the node reflects and is not in the cylindrical shadow.
            cr_a = _ld(reflective, m)
            along = _dot(x, y, z, sx, sy, sz)
            on = _srp_on(cr_a, along, _sub_mul(x, along, sx), _sub_mul(y, along, sy), _sub_mul(z, along, sz),
                         use_eclipse)
            factor = _neg_mul(pressure, cr_a)
            ax, ay, az = _add_if(ax, _mul(factor, sx), on), _add_if(ay, _mul(factor, sy), on), _add_if(
                az, _mul(factor, sz), on
            )
        _st_add(f, o, ax)
        _st_add(f, o + LANES, ay)
        _st_add(f, o + 2 * LANES, az)
        power = _add(power, _power(_ld(mass, m), ax, ay, az, vx, vy, vz))
    return power


@njit(cache=True, error_model="numpy")
def derivative(p, v, cr, cv, model, f):
    """Accelerations into ``f``; returns 8-tuples (dissipated power, external power, largest tension,
    largest strain)."""
    mass, springs, rest, stiffness, damping, ballistic, reflective, env = model
    dissipated, tension, strain = cable_forces(p, v, springs, rest, stiffness, damping, f)
    for i in range(mass.size // LANES):
        inv_m = _recip(_ld(mass, i * LANES))
        o = i * (3 * LANES)
        _st(f, o, _mul(_ld(f, o), inv_m))
        _st(f, o + LANES, _mul(_ld(f, o + LANES), inv_m))
        _st(f, o + 2 * LANES, _mul(_ld(f, o + 2 * LANES), inv_m))
    external = environment(p, v, cr, cv, mass, ballistic, reflective, env, f)
    return dissipated, external, tension, strain


@njit(cache=True, error_model="numpy")
def _rk4_step(pos, vel, carry, dt, r0, v0, r1, v1, h, tau, dtau, model, work):
    """:func:`sim.massspring.kernel._rk4_step` per lane; returns 8-tuples (largest tension, largest strain)
    at the step's start. ``carry`` (CARRY_SIZE, LANES) flat."""
    k1a, k2a, k3a, k4a, k2v, k3v, stage_pos, stage_vel, cr, cv = work
    size = pos.size
    half = 0.5 * dt
    hermite_state(r0, v0, r1, v1, h, tau, cr, cv)
    d1, w1, tension, strain = derivative(pos, vel, cr, cv, model, k1a)
    for o in range(0, size, LANES):
        _st(stage_pos, o, _axpy(_ld(pos, o), half, _ld(vel, o)))
        _st(stage_vel, o, _axpy(_ld(vel, o), half, _ld(k1a, o)))
    hermite_state(r0, v0, r1, v1, h, tau + 0.5 * dtau, cr, cv)
    d2, w2, _, _ = derivative(stage_pos, stage_vel, cr, cv, model, k2a)
    for o in range(0, size, LANES):
        sv = _ld(stage_vel, o)
        _st(k2v, o, sv)
        _st(stage_pos, o, _axpy(_ld(pos, o), half, sv))
        _st(stage_vel, o, _axpy(_ld(vel, o), half, _ld(k2a, o)))
    d3, w3, _, _ = derivative(stage_pos, stage_vel, cr, cv, model, k3a)
    for o in range(0, size, LANES):
        sv = _ld(stage_vel, o)
        _st(k3v, o, sv)
        _st(stage_pos, o, _axpy(_ld(pos, o), dt, sv))
        _st(stage_vel, o, _axpy(_ld(vel, o), dt, _ld(k3a, o)))
    hermite_state(r0, v0, r1, v1, h, tau + dtau, cr, cv)
    d4, w4, _, _ = derivative(stage_pos, stage_vel, cr, cv, model, k4a)
    sixth = dt / 6.0
    for o in range(0, size, LANES):
        vo = _ld(vel, o)
        _st(pos, o, _axpy(_ld(pos, o), sixth, _rk4_sum(vo, _ld(k2v, o), _ld(k3v, o), _ld(stage_vel, o))))
        _st(vel, o, _axpy(vo, sixth, _rk4_sum(_ld(k1a, o), _ld(k2a, o), _ld(k3a, o), _ld(k4a, o))))
    od, ow = CARRY_DISSIPATED * LANES, CARRY_WORK * LANES
    _st(carry, od, _axpy(_ld(carry, od), sixth, _rk4_sum(d1, d2, d3, d4)))
    _st(carry, ow, _axpy(_ld(carry, ow), sixth, _rk4_sum(w1, w2, w3, w4)))
    return tension, strain


@njit(cache=True, error_model="numpy")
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
        a = _ld(acc, o)
        vo = _axpy(_ld(vel, o), half, a)
        _st(vel, o, vo)
        _st(pos, o, _axpy(_ld(pos, o), dt, vo))
        _st(stage_vel, o, _axpy(vo, half, a))
    hermite_state(r0, v0, r1, v1, h, tau + dtau, cr, cv)
    d1, w1, tension, strain = derivative(pos, stage_vel, cr, cv, model, k1a)
    for o in range(0, size, LANES):
        a = _ld(k1a, o)
        _st(acc, o, a)
        _st(vel, o, _axpy(_ld(vel, o), half, a))
    od, ow = CARRY_DISSIPATED * LANES, CARRY_WORK * LANES
    opd, opw = CARRY_POWER_D * LANES, CARRY_POWER_W * LANES
    _st(carry, od, _axpy(_ld(carry, od), half, _add(_ld(carry, opd), d1)))
    _st(carry, ow, _axpy(_ld(carry, ow), half, _add(_ld(carry, opw), w1)))
    _st(carry, opd, d1)
    _st(carry, opw, w1)
    return tension, strain


@njit(cache=True, error_model="numpy")
def measure(pos, vel, mass, springs, rest, stiffness, bullets, s, out_bullet_pos, out_bullet_vel, out_com,
            out_com_vel, out_scalars):
    """:func:`sim.massspring.kernel.measure` per lane (arrays 3-D here), into sample ``s`` of the lane-first
    outputs; E_kin and E_el into ``out_scalars``."""
    for q in range(LANES):
        kinetic = 0.0
        total_mass = 0.0
        c0 = c1 = c2 = w0 = w1 = w2 = 0.0
        for i in range(pos.shape[0]):
            m = mass[i, q]
            total_mass += m
            kinetic += 0.5 * m * (vel[i, 0, q] ** 2 + vel[i, 1, q] ** 2 + vel[i, 2, q] ** 2)
            c0 += m * pos[i, 0, q]
            c1 += m * pos[i, 1, q]
            c2 += m * pos[i, 2, q]
            w0 += m * vel[i, 0, q]
            w1 += m * vel[i, 1, q]
            w2 += m * vel[i, 2, q]
        out_com[q, s, 0] = c0 / total_mass
        out_com[q, s, 1] = c1 / total_mass
        out_com[q, s, 2] = c2 / total_mass
        out_com_vel[q, s, 0] = w0 / total_mass
        out_com_vel[q, s, 1] = w1 / total_mass
        out_com_vel[q, s, 2] = w2 / total_mass
        elastic = 0.0
        for sp in range(springs.shape[0]):
            a = springs[sp, 0]
            b = springs[sp, 1]
            length = np.sqrt(
                (pos[b, 0, q] - pos[a, 0, q]) ** 2 + (pos[b, 1, q] - pos[a, 1, q]) ** 2
                + (pos[b, 2, q] - pos[a, 2, q]) ** 2
            )
            if length > rest[sp, q]:
                elastic += 0.5 * stiffness[sp, q] * (length - rest[sp, q]) ** 2
        out_scalars[q, s, SAMPLE_KINETIC] = kinetic
        out_scalars[q, s, SAMPLE_ELASTIC] = elastic
        for c in range(bullets.shape[0]):
            for k in range(3):
                out_bullet_pos[q, s, c, k] = pos[bullets[c], k, q]
                out_bullet_vel[q, s, c, k] = vel[bullets[c], k, q]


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
    n = pos.shape[0]
    size = n * 3 * LANES
    dt = sample_interval / steps_per_sample
    dtau = 1.0 / steps_per_sample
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
    samples = ephemeris_r.shape[0] - 1
    for q in range(LANES):
        completed[q] = samples
    zero = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for s in range(samples):
        r0 = ephemeris_r[s].reshape(-1)
        v0 = ephemeris_v[s].reshape(-1)
        r1 = ephemeris_r[s + 1].reshape(-1)
        v1 = ephemeris_v[s + 1].reshape(-1)
        largest_tension = largest_strain = zero
        for step in range(steps_per_sample):
            tau = step * dtau
            if method == METHOD_RK4:
                tension, strain = _rk4_step(p, v, cf, dt, r0, v0, r1, v1, sample_interval, tau, dtau, flat, work)
            else:
                tension, strain = _verlet_step(
                    p, v, a, cf, dt, r0, v0, r1, v1, sample_interval, tau, dtau, flat, work
                )
            largest_tension = _max(largest_tension, tension)
            largest_strain = _max(largest_strain, strain)
        measure(pos, vel, mass, springs, rest, stiffness, bullets, s, out_bullet_pos, out_bullet_vel, out_com,
                out_com_vel, out_scalars)
        for q in range(LANES):
            out_scalars[q, s, SAMPLE_DISSIPATED] = carry[CARRY_DISSIPATED, q]
            out_scalars[q, s, SAMPLE_WORK] = carry[CARRY_WORK, q]
            out_scalars[q, s, SAMPLE_TENSION] = largest_tension[q]
            out_scalars[q, s, SAMPLE_STRAIN] = largest_strain[q]
            for i in range(n):
                for k in range(3):
                    out_positions[q, s, i, k] = pos[i, k, q]
            energy = out_scalars[q, s, SAMPLE_KINETIC] + out_scalars[q, s, SAMPLE_ELASTIC]
            if completed[q] == samples and not np.isfinite(energy):
                completed[q] = s
    return samples


# --- Python side: grouping scenarios into lanes and driving one RunLoop per lane ---------------------------


MIN_GROUP = 4
"""Smallest group of compatible scenarios run in lanes; smaller ones run with :func:`sim.simulate` (an 8-lane
step costs about three scalar steps, so fewer than 4 members would not gain)."""


def group_key(scenario) -> tuple | None:
    """What scenarios must share to run in the same lanes, or None if this one cannot run in lanes.

    Equal keys mean the same net topology (knots, segments per cable), integrator, steps per output
    interval and output interval, and the same perturbation switches; everything else (materials, bullets,
    orbits, durations, stop settings) may differ per lane.
    """
    from sim.massspring.engine import check_step

    if scenario.engine != "mass_spring" or scenario.target is not None:  # a target runs alone (sim.capture)
        return None
    numerics, p = scenario.numerics, scenario.perturbations
    try:
        steps = check_step(scenario)
    except Exception:  # noqa: BLE001 - the scenario's own run reports it
        return None
    return (
        scenario.net.knots_per_side, scenario.net.segments_per_cable, numerics.integrator, steps,
        numerics.output_interval, p.gravity, p.gravity and p.j2, p.drag, p.srp, p.eclipse,
    )


class _Lanes:
    """The lane-shaped state and parameters of one group, and the run of each occupied lane."""

    def __init__(self, first_stepper, method: int, interval: float):
        m = first_stepper.model
        n, s = m.mass.size, m.springs.shape[0]
        from sim.massspring.kernel import CARRY_SIZE

        self.method = method
        self.interval = interval
        self.steps_per_sample = first_stepper.steps_per_sample
        self.springs = m.springs
        self.bullets = m.bullets
        self.pos = np.zeros((n, 3, LANES))
        self.vel = np.zeros((n, 3, LANES))
        self.acc = np.zeros((n, 3, LANES))
        self.carry = np.zeros((CARRY_SIZE, LANES))
        self.mass = np.ones((n, LANES))
        self.ballistic = np.zeros((n, LANES))
        self.reflective = np.zeros((n, LANES))
        self.rest = np.ones((s, LANES))
        self.stiffness = np.zeros((s, LANES))
        self.damping = np.zeros((s, LANES))
        self.env = np.zeros((first_stepper.env.size, LANES))
        self.runs: list = [None] * LANES
        self.model = (
            self.mass, self.springs, self.rest, self.stiffness, self.damping, self.ballistic, self.reflective,
            self.env,
        )

    def compatible(self, stepper) -> bool:
        m = stepper.model
        return (
            stepper.steps_per_sample == self.steps_per_sample
            and m.springs.shape == self.springs.shape and np.array_equal(m.springs, self.springs)
            and np.array_equal(m.bullets, self.bullets)
        )

    def load(self, q: int, stepper) -> None:
        """Put ``stepper``'s net and state into lane ``q``."""
        m = stepper.model
        self.pos[:, :, q] = stepper.position
        self.vel[:, :, q] = stepper.velocity
        self.acc[:, :, q] = 0.0
        self.carry[:, q] = 0.0
        self.mass[:, q] = m.mass
        self.ballistic[:, q] = m.ballistic
        self.reflective[:, q] = m.reflective
        self.rest[:, q] = m.rest_length
        self.stiffness[:, q] = m.stiffness
        self.damping[:, q] = m.damping
        self.env[:, q] = stepper.env


class _LaneRun:
    def __init__(self, index, stepper, environment, loop):
        self.index = index
        self.stepper = stepper
        self.environment = environment
        self.loop = loop
        self.cost = 0.0


def _run_group(members, results, report) -> list:
    """Run ``members`` [(index, scenario)] of one group in lanes; fill ``results[index]``. Returns the members
    that turned out incompatible with the group (to be run alone)."""
    import time as wallclock

    from sim.driver import RunLoop, Samples
    from sim.environment import run_environment
    from sim.massspring.engine import MassSpringStepper

    pending = list(reversed(members))
    alone = []
    lanes = None

    def start_next():
        while pending:
            index, scenario = pending.pop()
            try:
                environment = run_environment(scenario)
                stepper = MassSpringStepper(scenario, environment)
            except Exception as error:  # noqa: BLE001 - reported for this scenario, as simulate() would raise it
                results[index] = error
                report()
                continue
            nonlocal lanes
            if lanes is None:
                method = {"rk4": METHOD_RK4, "verlet": METHOD_VERLET}[scenario.numerics.integrator]
                lanes = _Lanes(stepper, method, scenario.numerics.output_interval)
            if not lanes.compatible(stepper):
                alone.append((index, scenario))
                continue
            return _LaneRun(index, stepper, environment, RunLoop(scenario, environment, stepper.initial()))
        return None

    # Fill the lanes; lanes left empty carry a copy of the first lane, unobserved.
    for q in range(LANES):
        run = start_next()
        if run is None:
            break
        lanes.load(q, run.stepper)
        lanes.runs[q] = run
    if lanes is None or all(r is None for r in lanes.runs):
        return alone
    filler = next(r for r in lanes.runs if r is not None)
    for q in range(LANES):
        if lanes.runs[q] is None:
            lanes.load(q, filler.stepper)

    n = lanes.pos.shape[0]
    completed = np.zeros(LANES, dtype=np.int64)
    while any(r is not None for r in lanes.runs):
        started = wallclock.perf_counter()
        active = [q for q in range(LANES) if lanes.runs[q] is not None]
        counts = {q: lanes.runs[q].loop.chunk_count() for q in active}
        count = max(counts.values())
        eph_r = np.empty((count + 1, 3, LANES))
        eph_v = np.empty((count + 1, 3, LANES))
        for q in active:
            loop = lanes.runs[q].loop
            r, v = lanes.runs[q].environment.ephemeris(loop.chunk_times())
            c = counts[q]
            eph_r[: c + 1, :, q] = r
            eph_v[: c + 1, :, q] = v
            eph_r[c + 1 :, :, q] = r[-1]  # beyond this lane's end: samples computed and discarded
            eph_v[c + 1 :, :, q] = v[-1]
        for q in range(LANES):
            if lanes.runs[q] is None:
                eph_r[:, :, q] = eph_r[:, :, active[0]]
                eph_v[:, :, q] = eph_v[:, :, active[0]]
        out_bp = np.empty((LANES, count, 4, 3))
        out_bv = np.empty((LANES, count, 4, 3))
        out_com = np.empty((LANES, count, 3))
        out_cv = np.empty((LANES, count, 3))
        out_sc = np.empty((LANES, count, SAMPLE_SIZE))
        out_pts = np.empty((LANES, count, n, 3))
        with _slp_vectorize():
            advance(
                    lanes.method, lanes.pos, lanes.vel, lanes.acc, lanes.carry, eph_r, eph_v, lanes.interval,
                lanes.steps_per_sample, lanes.model, lanes.bullets, out_bp, out_bv, out_com, out_cv, out_sc,
                out_pts, completed,
            )
        share = (wallclock.perf_counter() - started) / len(active)
        for q in active:
            run = lanes.runs[q]
            c = counts[q]
            samples = Samples(
                bullet_position=out_bp[q, :c], bullet_velocity=out_bv[q, :c], com=out_com[q, :c],
                com_velocity=out_cv[q, :c], kinetic=None, elastic=None, dissipated=None, external_work=None,
                tension=None, strain=None, points=out_pts[q, :c],
            )
            samples.take_scalars(out_sc[q, :c])
            tick = wallclock.perf_counter()
            try:
                run.loop.accept(samples, min(int(completed[q]), c))
                finished = run.loop.finished
            except Exception as error:  # noqa: BLE001 - this lane's failure, the others go on
                results[run.index] = error
                finished = False
                lanes.runs[q] = None
            run.cost += share + wallclock.perf_counter() - tick
            if finished:
                results[run.index] = run.loop.result(run.stepper, run.cost)
                lanes.runs[q] = None
            if lanes.runs[q] is None:
                report()
                following = start_next()
                if following is not None:
                    lanes.load(q, following.stepper)
                    lanes.runs[q] = following
    return alone


def simulate_batch(scenarios, progress=None) -> list:
    """Simulate many scenarios, integrating compatible mass-spring ones together in SIMD lanes.

    Returns one entry per scenario, in order: its :class:`sim.SimulationResult`, or the exception that
    :func:`sim.simulate` would have raised for it (``pydantic.ValidationError``, :class:`sim.ScenarioError`,
    :class:`sim.SimulationError`); a failing scenario never stops the others. Each result equals what
    :func:`sim.simulate` gives for the scenario (same samples, same early stop, same metrics), except
    ``stats.wall_time``: a lane's share of the batch's time.

    Scenarios are grouped by :func:`group_key` (topology, integrator, step, output interval, perturbation
    switches); groups of at least ``MIN_GROUP`` run ``LANES`` at a time, a lane that finishes taking the
    group's next scenario. Other scenarios (the ANCF engine, lone members) run with :func:`sim.simulate`.
    ``progress`` is called with the fraction of scenarios finished (0 to 1).
    """
    from sim.scenario import Scenario
    from sim.simulate import simulate

    total = len(scenarios)
    results: list = [None] * total
    finished = 0

    def report():
        nonlocal finished
        finished += 1
        if progress is not None:
            progress(finished / max(total, 1))

    groups: dict = {}
    alone = []
    for index, scenario in enumerate(scenarios):
        if not isinstance(scenario, Scenario):
            try:
                scenario = Scenario.model_validate(scenario)
            except Exception as error:  # noqa: BLE001 - reported for this scenario
                results[index] = error
                report()
                continue
        key = group_key(scenario)
        if key is None:
            alone.append((index, scenario))
        else:
            groups.setdefault(key, []).append((index, scenario))
    for members in groups.values():
        if len(members) < MIN_GROUP:
            alone.extend(members)
        else:
            alone.extend(_run_group(members, results, report))
    for index, scenario in sorted(alone, key=lambda item: item[0]):
        try:
            results[index] = simulate(scenario)
        except Exception as error:  # noqa: BLE001 - reported for this scenario
            results[index] = error
        report()
    return results
