"""The chaser's reference orbit: origin and axes of the LVLH frame through the run.

The chaser is heavy and compact, so it feels only gravity (two-body, plus J2 if switched on); drag and
SRP act on the net relative to it. Without J2 the orbit is Keplerian and propagated analytically (exact
to round-off); with J2 it is integrated once with DOP853 at tight tolerance and read from its dense
output. With gravity off the chaser drifts in a straight line (free space).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from sim.orbit import forces
from sim.orbit.kepler import kepler_propagate


@njit(cache=True, error_model="numpy")
def _two_body_j2_rhs(_t: float, y: np.ndarray) -> np.ndarray:
    """State derivative under two-body gravity and J2 (compiled: scipy calls it ~60 times per run)."""
    gx, gy, gz = forces.two_body(y[0], y[1], y[2])
    jx, jy, jz = forces.j2(y[0], y[1], y[2])
    return np.array([y[3], y[4], y[5], gx + jx, gy + jy, gz + jz])


Ephemeris = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""``times [s] -> (position [m], velocity [m/s])``, each (T, 3), ECI."""


def reference_orbit(
    position: np.ndarray, velocity: np.ndarray, t_end: float, gravity: bool, j2: bool
) -> Ephemeris:
    """The chaser's ephemeris over ``[0, t_end]`` [s] from its ECI state at the shot."""
    r0 = np.asarray(position, dtype=float)
    v0 = np.asarray(velocity, dtype=float)
    if not gravity:

        def straight(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            t = np.asarray(times, dtype=float)[:, None]
            return r0 + v0 * t, np.repeat(v0[None, :], t.shape[0], axis=0)

        return straight

    if not j2:

        def keplerian(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return kepler_propagate(r0, v0, times)

        return keplerian

    solution = solve_ivp(
        _two_body_j2_rhs,
        (0.0, max(t_end, 1e-9)),
        np.concatenate([r0, v0]),
        method="DOP853",
        rtol=1e-13,
        atol=1e-7,
        dense_output=True,
    )
    if not solution.success:
        raise RuntimeError(f"reference orbit propagation failed: {solution.message}")

    def perturbed(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        y = solution.sol(np.asarray(times, dtype=float)).T
        return np.ascontiguousarray(y[:, :3]), np.ascontiguousarray(y[:, 3:])

    return perturbed
