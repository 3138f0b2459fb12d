"""Operations on 8 lanes at once, for the batched mass-spring kernels (:mod:`sim.massspring.lane_kernel`).

A lane quantity is an 8-tuple of doubles; ``_ld``/``_st`` move 8 consecutive doubles of a flat array. Written
with one expression per lane, the 8 copies of each scalar operation sit side by side after inlining, and
LLVM's SLP vectoriser packs them into vector instructions (no aliasing question between lanes, unlike a loop
over lanes storing into the force array). Numba leaves that pass off by default: :func:`slp_vectorize`
turns it on while the lane kernels compile. No operation here reassociates or fuses: each lane computes
exactly what the scalar kernel computes.
"""

import contextlib

import numba
import numpy as np

from sim.jit import njit
from sim.orbit.node_forces import compile_without_slp

LANES = 8
"""Scenarios integrated together: the width of every operation here."""

ZERO = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

_U1, _U2, _U3, _U4, _U5, _U6, _U7 = (np.uint64(k) for k in range(1, 8))


@contextlib.contextmanager
def slp_vectorize():
    """Compile with LLVM's SLP vectoriser, which numba leaves off by default (``NUMBA_SLP_VECTORIZE``). It
    packs isomorphic scalar operations without reassociating them: results are unchanged. The environment's
    scalar functions are compiled without it first (:func:`sim.orbit.node_forces.compile_without_slp`)."""
    compile_without_slp()
    previous = numba.config.SLP_VECTORIZE
    numba.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.config.SLP_VECTORIZE = previous


@njit(cache=True, error_model="numpy")
def ld(x, o):
    """``x[o : o + 8]`` as a lane tuple."""
    u = np.uint64(o)  # unsigned: no negative-index wraparound, so the 8 loads are provably consecutive
    return (
        x[u], x[u + _U1], x[u + _U2], x[u + _U3], x[u + _U4], x[u + _U5], x[u + _U6], x[u + _U7],
    )


@njit(cache=True, error_model="numpy")
def st(x, o, v):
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
def st_add(x, o, v):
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
def st_sub(x, o, v):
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
def add(a, b):
    return (
        a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5], a[6] + b[6], a[7] + b[7],
    )


@njit(cache=True, error_model="numpy")
def sub(a, b):
    return (
        a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3], a[4] - b[4], a[5] - b[5], a[6] - b[6], a[7] - b[7],
    )


@njit(cache=True, error_model="numpy")
def mul(a, b):
    return (
        a[0] * b[0], a[1] * b[1], a[2] * b[2], a[3] * b[3], a[4] * b[4], a[5] * b[5], a[6] * b[6], a[7] * b[7],
    )


@njit(cache=True, error_model="numpy")
def maximum(a, b):
    return (
        max(a[0], b[0]), max(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]), max(a[4], b[4]), max(a[5], b[5]),
        max(a[6], b[6]), max(a[7], b[7]),
    )


@njit(cache=True, error_model="numpy")
def recip(a):
    return (
        1.0 / a[0], 1.0 / a[1], 1.0 / a[2], 1.0 / a[3], 1.0 / a[4], 1.0 / a[5], 1.0 / a[6], 1.0 / a[7],
    )


@njit(cache=True, error_model="numpy")
def axpy(a, c, b):
    """``a + c b`` with a scalar ``c``."""
    return (
        a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2], a[3] + c * b[3], a[4] + c * b[4], a[5] + c * b[5],
        a[6] + c * b[6], a[7] + c * b[7],
    )


@njit(cache=True, error_model="numpy")
def rk4_sum(a, b, c, d):
    """``a + 2 b + 2 c + d``, in the scalar kernel's order."""
    return (
        a[0] + 2.0 * b[0] + 2.0 * c[0] + d[0], a[1] + 2.0 * b[1] + 2.0 * c[1] + d[1],
        a[2] + 2.0 * b[2] + 2.0 * c[2] + d[2], a[3] + 2.0 * b[3] + 2.0 * c[3] + d[3],
        a[4] + 2.0 * b[4] + 2.0 * c[4] + d[4], a[5] + 2.0 * b[5] + 2.0 * c[5] + d[5],
        a[6] + 2.0 * b[6] + 2.0 * c[6] + d[6], a[7] + 2.0 * b[7] + 2.0 * c[7] + d[7],
    )


@njit(cache=True, error_model="numpy")
def transpose3(r0, r1, r2, r3, r4, r5, r6, r7):
    """Eight lanes' 3-value results -> three lane tuples."""
    return (
        (r0[0], r1[0], r2[0], r3[0], r4[0], r5[0], r6[0], r7[0]),
        (r0[1], r1[1], r2[1], r3[1], r4[1], r5[1], r6[1], r7[1]),
        (r0[2], r1[2], r2[2], r3[2], r4[2], r5[2], r6[2], r7[2]),
    )


@njit(cache=True, error_model="numpy")
def transpose4(r0, r1, r2, r3, r4, r5, r6, r7):
    """Eight lanes' 4-value results -> four lane tuples."""
    return (
        (r0[0], r1[0], r2[0], r3[0], r4[0], r5[0], r6[0], r7[0]),
        (r0[1], r1[1], r2[1], r3[1], r4[1], r5[1], r6[1], r7[1]),
        (r0[2], r1[2], r2[2], r3[2], r4[2], r5[2], r6[2], r7[2]),
        (r0[3], r1[3], r2[3], r3[3], r4[3], r5[3], r6[3], r7[3]),
    )


@njit(cache=True, error_model="numpy")
def transpose6(r0, r1, r2, r3, r4, r5, r6, r7):
    """Eight lanes' 6-value results -> six lane tuples."""
    return (
        (r0[0], r1[0], r2[0], r3[0], r4[0], r5[0], r6[0], r7[0]),
        (r0[1], r1[1], r2[1], r3[1], r4[1], r5[1], r6[1], r7[1]),
        (r0[2], r1[2], r2[2], r3[2], r4[2], r5[2], r6[2], r7[2]),
        (r0[3], r1[3], r2[3], r3[3], r4[3], r5[3], r6[3], r7[3]),
        (r0[4], r1[4], r2[4], r3[4], r4[4], r5[4], r6[4], r7[4]),
        (r0[5], r1[5], r2[5], r3[5], r4[5], r5[5], r6[5], r7[5]),
    )
