"""The chaser's reference orbit: origin and axes of the LVLH frame through the run.

The chaser is heavy and compact, so it feels only gravity (two-body, plus J2 if switched on); drag and
SRP act on the net relative to it. Without J2 the orbit is Keplerian and propagated analytically (exact
to round-off); with J2 it is integrated with DOP853 at tight tolerance and read from its dense output, in
fixed segments of ``EPHEMERIS_SEGMENT`` from the shot. With gravity off the chaser drifts in a straight
line (free space).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sim.jit import njit
from sim.orbit import forces
from sim.orbit.kepler import kepler_propagate


@njit(cache=True, error_model="numpy")
def _two_body_j2_rhs(_t: float, y: np.ndarray) -> np.ndarray:
    """State derivative under two-body gravity and J2 (compiled: scipy calls it ~60 times per run)."""
    gx, gy, gz = forces.two_body(y[0], y[1], y[2])
    jx, jy, jz = forces.j2(y[0], y[1], y[2])
    return np.array([y[3], y[4], y[5], gx + jx, gy + jy, gz + jz])


EPHEMERIS_SEGMENT = 3.0
"""Span of each DOP853 integration of the J2 orbit [s]. DOP853's steps depend on the span it is asked for,
and the folded net amplifies the ~1e-13 relative differences this makes in the chaser's state: integrated
over ``[0, t_end]``, a capture run of the 5 x 5 net differed between ``t_end`` 1.0 and 1.3 s from 0.313 s on
(the centre of mass by 3.5 mm by 1 s). Fixed segments from the shot make a run's ephemeris, and so the run up
to any time, the same whatever ``t_end``; 3 s is the default ``t_end``, whose ephemeris (and results) are
those of the single integration over it as before."""

Ephemeris = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""``times [s] -> (position [m], velocity [m/s])``, each (T, 3), ECI."""


def reference_orbit(
    position: np.ndarray, velocity: np.ndarray, t_end: float, gravity: bool, j2: bool
) -> Ephemeris:
    """The chaser's ephemeris over ``[0, t_end]`` [s] from its ECI state at the shot (with J2: over whole
    ``EPHEMERIS_SEGMENT`` s, independent of ``t_end`` up to any time within them)."""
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

    # Imported here, not at the top: scipy.integrate (with the scipy.optimize and scipy.special it loads) is
    # 0.6-0.9 s of CPU at import, and every API process, CLI command and worker imports this module through
    # sim.driver while only a run with J2 integrates (sixteenth session, `python -X importtime`).
    from scipy.integrate import solve_ivp

    segments = []
    state = np.concatenate([r0, v0])
    for k in range(max(1, int(np.ceil(t_end / EPHEMERIS_SEGMENT - 1e-9)))):
        solution = solve_ivp(
            _two_body_j2_rhs,
            (k * EPHEMERIS_SEGMENT, (k + 1) * EPHEMERIS_SEGMENT),
            state,
            method="DOP853",
            rtol=1e-13,
            atol=1e-7,
            dense_output=True,
        )
        if not solution.success:
            raise RuntimeError(f"reference orbit propagation failed: {solution.message}")
        segments.append(solution.sol)
        state = solution.y[:, -1]

    def perturbed(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(times, dtype=float)
        # A time on a segment's end is read from the segment before it (the default run's single one).
        index = np.clip(np.ceil(t / EPHEMERIS_SEGMENT) - 1, 0, len(segments) - 1).astype(int)
        y = np.empty((t.size, 6))
        for k in np.unique(index):
            y[index == k] = segments[k](t[index == k]).T
        return np.ascontiguousarray(y[:, :3]), np.ascontiguousarray(y[:, 3:])

    return perturbed
