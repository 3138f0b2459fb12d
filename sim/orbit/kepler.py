"""Two-body propagation with universal variables (Curtis, *Orbital Mechanics for Engineering Students*,
algorithms 3.3 and 3.4). Exact to round-off for any conic; used for the chaser's reference orbit when
no perturbation acts on it, and as the analytic reference in tests.
"""

from __future__ import annotations

import math

import numpy as np

from sim.constants import MU_EARTH
from sim.jit import njit


@njit(cache=True)
def _stumpff_c(z: float) -> float:
    if z > 1e-8:
        return (1.0 - math.cos(math.sqrt(z))) / z
    if z < -1e-8:
        return (math.cosh(math.sqrt(-z)) - 1.0) / (-z)
    return 0.5 - z / 24.0 + z * z / 720.0


@njit(cache=True)
def _stumpff_s(z: float) -> float:
    if z > 1e-8:
        sz = math.sqrt(z)
        return (sz - math.sin(sz)) / sz**3
    if z < -1e-8:
        sz = math.sqrt(-z)
        return (math.sinh(sz) - sz) / sz**3
    return 1.0 / 6.0 - z / 120.0 + z * z / 5040.0


def kepler_propagate(
    position: np.ndarray, velocity: np.ndarray, times: np.ndarray, mu: float = MU_EARTH
) -> tuple[np.ndarray, np.ndarray]:
    """ECI states at ``times`` [s] after the state (``position`` [m], ``velocity`` [m/s]).

    Returns (T, 3) positions [m] and velocities [m/s].
    """
    return _propagate(
        np.asarray(position, dtype=np.float64),
        np.asarray(velocity, dtype=np.float64),
        np.atleast_1d(np.asarray(times, dtype=np.float64)),
        mu,
    )


@njit(cache=True)
def _propagate(r0: np.ndarray, v0: np.ndarray, times: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray]:
    r0_norm = np.sqrt(np.sum(r0 * r0))
    radial_speed = np.sum(r0 * v0) / r0_norm
    alpha = 2.0 / r0_norm - np.sum(v0 * v0) / mu  # 1 / a
    sqrt_mu = math.sqrt(mu)
    out_r = np.empty((times.size, 3))
    out_v = np.empty((times.size, 3))
    chi = 0.0
    for n, t in enumerate(times):
        if n == 0 or abs(alpha) < 1e-14:
            chi = sqrt_mu * abs(alpha) * t
        # Newton iterations on the universal Kepler equation; warm-started from the previous time.
        for _ in range(50):
            z = alpha * chi * chi
            c, s = _stumpff_c(z), _stumpff_s(z)
            f_chi = (
                r0_norm * radial_speed / sqrt_mu * chi * chi * c
                + (1.0 - alpha * r0_norm) * chi**3 * s
                + r0_norm * chi
                - sqrt_mu * t
            )
            df_chi = (
                r0_norm * radial_speed / sqrt_mu * chi * (1.0 - alpha * chi * chi * s)
                + (1.0 - alpha * r0_norm) * chi * chi * c
                + r0_norm
            )
            step = f_chi / df_chi
            chi -= step
            if abs(step) < 1e-13 * max(1.0, abs(chi)):
                break
        z = alpha * chi * chi
        c, s = _stumpff_c(z), _stumpff_s(z)
        f = 1.0 - chi * chi / r0_norm * c
        g = t - chi**3 / sqrt_mu * s
        r = f * r0 + g * v0
        r_norm = np.sqrt(np.sum(r * r))
        f_dot = sqrt_mu / (r_norm * r0_norm) * (alpha * chi**3 * s - chi)
        g_dot = 1.0 - chi * chi / r_norm * c
        out_r[n] = r
        out_v[n] = f_dot * r0 + g_dot * v0
    return out_r, out_v
