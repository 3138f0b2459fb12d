"""The chaser's reference orbit: origin and axes of the LVLH frame through the run.

The chaser is heavy and compact, so it feels only gravity (two-body, plus J2 if switched on); drag and
SRP act on the net relative to it. Without J2 the orbit is Keplerian and propagated analytically (exact
to round-off); with J2 it is integrated with DOP853 at tight tolerance and read from its dense output, in
fixed segments of ``EPHEMERIS_SEGMENT`` from the shot. With gravity off the chaser drifts in a straight
line (free space).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from functools import lru_cache
from threading import Lock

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

    return _j2_orbit(r0.tobytes(), v0.tobytes(), max(1, int(np.ceil(t_end / EPHEMERIS_SEGMENT - 1e-9))))


ORBITS_KEPT = 8
"""J2 reference orbits (chaser states at the shot) a process keeps for later runs [-]."""

READINGS_KEPT = 512
"""Readings (one chunk's sample times each) an orbit keeps [-]: a 3 s run reads 60 chunks of 50 samples (about
2.5 kB each: at most 1.3 MB an orbit, 10 MB for ``ORBITS_KEPT``)."""


@lru_cache(maxsize=ORBITS_KEPT)
def _j2_orbit(position: bytes, velocity: bytes, segment_count: int) -> _J2Orbit:
    """The orbit from this state (the bytes of its float64 vectors) over ``segment_count`` segments, shared by
    every run that starts from it: a run's companion and refinements, a campaign's members."""
    return _J2Orbit(np.frombuffer(position), np.frombuffer(velocity), segment_count)


class _J2Orbit:
    """The J2 reference orbit as an :data:`Ephemeris`: DOP853 over each ``EPHEMERIS_SEGMENT``, read from its dense
    output. Each reading (an array of times) is kept and answered again by a copy: the runs of one chaser state
    read the same chunks' sample times, and the integration and its dense output were 5 % of the CPU of
    ``simulate`` on varied default-net scenarios (4.2 % reading, 1.1 % integrating; eighteenth session)."""

    def __init__(self, r0: np.ndarray, v0: np.ndarray, segment_count: int):
        # Imported here, not at the top: scipy.integrate (with the scipy.optimize and scipy.special it loads)
        # is 0.6-0.9 s of CPU at import, and every API process, CLI command and worker imports this module
        # through sim.driver while only a run with J2 integrates (sixteenth session, `python -X importtime`).
        from scipy.integrate import solve_ivp

        self._segments = []
        state = np.concatenate([r0, v0])
        for k in range(segment_count):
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
            self._segments.append(solution.sol)
            state = solution.y[:, -1]
        self._readings: OrderedDict[bytes, tuple[np.ndarray, np.ndarray]] = OrderedDict()
        self._lock = Lock()

    def __call__(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(times, dtype=float)
        key = t.tobytes()
        with self._lock:
            kept = self._readings.get(key)
            if kept is not None:
                self._readings.move_to_end(key)
        if kept is None:
            kept = self._read(t)
            with self._lock:
                self._readings[key] = kept
                if len(self._readings) > READINGS_KEPT:
                    self._readings.popitem(last=False)
        return kept[0].copy(), kept[1].copy()

    def _read(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # A time on a segment's end is read from the segment before it (the default run's single one).
        index = np.clip(np.ceil(t / EPHEMERIS_SEGMENT) - 1, 0, len(self._segments) - 1).astype(int)
        y = np.empty((t.size, 6))
        for k in np.unique(index):
            y[index == k] = self._segments[k](t[index == k]).T
        return np.ascontiguousarray(y[:, :3]), np.ascontiguousarray(y[:, 3:])
