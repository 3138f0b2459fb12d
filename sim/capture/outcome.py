"""The capture rule and the capture outcome of a run with a target (SPEC section 9; docs/simulation.md).

**Rule.** The rule is checked every ``CHECK_INTERVAL`` of simulated time from the first contact on, with
``c_T`` the target's centre, ``c_N`` the centre of mass of the net and bullets and ``sep = |c_N - c_T|``:

- *captured*: ``c_T`` lies inside the convex hull of the net's points (knots, interior points, bullets) at
  every check of a window of ``target.hold_time``, and the net is held: either over the window it moved with
  the target (the displacement of its centre of mass relative to the target's, ``|d(c_N - c_T)|``, at most
  ``D = target.hold_speed * hold_time``), or, while the target stayed inside the hull, the net **turned
  back**: ``sep`` rose by more than ``D`` from its lowest and then fell by more than ``D`` from its highest
  since. The net's centre of mass moves only by the contact forces (the orbital forcing differs by ~1e-6
  m/s^2 across the net), and without force the distance to a point has no maximum: so either says the
  target has taken up the net's momentum (a held net may bounce on the target, its mean relative velocity
  over the window is small; or, wrapped around it, its heavy bullets swing metres beyond it and back, as
  the baseline net does around a tumbling cylinder at 6-8 m), while a net that flows around the target and
  on keeps its speed, and one that bounces off does not come back. ``captured_time`` is the window's
  start.
- *passed*: ``c_T`` is not inside the hull and the net's centre of mass is beyond the target's centre along
  the shot by more than the target's bounding radius plus half the net's designed side (the net went past
  or beside it).
- *bounced*: after a contact, every point of the net is farther than ``target.release_distance`` from the
  target's bounding sphere and ``sep`` is growing.
- *undecided*: none of these before ``numerics.t_end``.

The run stops at the first decision (a run with a target does not stop after the first expansion).
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from sim.capture.coupling import C_COUNT, C_FIRST_TIME, C_FORCE, C_STEPS
from sim.capture.rigid_body import BODY_DV, BODY_OMEGA, BODY_POS, BODY_QUAT

CHECK_INTERVAL = 0.01
"""Simulated time between two evaluations of the capture rule [s]."""

HULL_TOLERANCE = 1e-9
"""A point within this distance outside a hull face still counts as inside [m] (round-off of Qhull)."""


def inside_hull(points: np.ndarray, point: np.ndarray) -> bool:
    """Whether ``point`` (3,) lies inside the convex hull of ``points`` (P, 3); False for a flat hull."""
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return False
    return bool(np.all(hull.equations[:, :3] @ point + hull.equations[:, 3] <= HULL_TOLERANCE))


class TurnBack:
    """Whether a distance, sampled at the checks, rose by more than ``margin`` [m] from its lowest and then fell
    by more than ``margin`` from its highest since (the net went away from the target and came back); the
    margin ignores the rattle of a net on the body. :meth:`reset` when the target leaves the hull."""

    def __init__(self, margin: float):
        self.margin = margin
        self.reset()

    def reset(self) -> bool:
        self.lowest = self.highest = None
        self.turned = False
        return False

    def update(self, distance: float) -> bool:
        if self.lowest is None:
            self.lowest = distance
        elif self.highest is None:
            self.lowest = min(self.lowest, distance)
            if distance > self.lowest + self.margin:
                self.highest = distance
        else:
            self.highest = max(self.highest, distance)
            self.turned = self.turned or distance < self.highest - self.margin
        return self.turned


class CaptureTracker:
    """Applies the rule to the chunks of a run as they come (full-resolution samples), and keeps the target's
    series. Frames: everything here is relative ECI, the integration frame; the rule is frame-invariant."""

    def __init__(self, scenario, initial, forward):
        """``forward``: the travelling direction (unit vector, relative ECI axes at the shot)."""
        target = scenario.target
        self.hold_time = target.hold_time
        self.drift_limit = target.hold_speed * target.hold_time
        """``D`` [m]: the largest displacement over the hold of a net moving with the target, and the margin
        of a turn-back."""
        self.release = target.release_distance
        self.bound = target.bounding_radius()
        self.pass_margin = self.bound + 0.5 * (scenario.net.knots_per_side - 1) * scenario.net.mesh_length
        self.interval = scenario.numerics.output_interval
        self.stride = max(1, round(CHECK_INTERVAL / self.interval))
        self.forward = np.asarray(forward, dtype=float)
        self.bodies = [initial.target]
        self.contacts = [initial.contact]
        self.checks: deque = deque()
        self.turn = TurnBack(self.drift_limit)
        self.touched = False
        self.decided = False
        self.outcome = "undecided"
        self.captured_time: float | None = None
        self.last_sep: float | None = None

    def accept(self, samples, done: int) -> None:
        """Take a chunk whose first sample is number ``done + 1``, before its points are thinned."""
        self.bodies.append(samples.target)
        self.contacts.append(samples.contact)
        for k in range(samples.target.shape[0]):
            index = done + 1 + k
            if samples.contact[k, C_COUNT] > 0:
                self.touched = True
            if self.decided or index % self.stride:
                continue
            self._check(index * self.interval, samples.points[k], samples.com[k], samples.target[k])

    def _check(self, time: float, points: np.ndarray, com: np.ndarray, body: np.ndarray) -> None:
        centre = body[BODY_POS:BODY_POS + 3]
        sep = float(np.linalg.norm(com - centre))
        enclosed = self.touched and inside_hull(points, centre)
        self.checks.append((time, enclosed, sep, com - centre))
        while self.checks and self.checks[0][0] < time - self.hold_time - 1e-9:
            self.checks.popleft()
        start = self.checks[0]
        drift = float(np.linalg.norm(com - centre - start[3]))
        turned_back = self.turn.update(sep) if enclosed else self.turn.reset()
        if (
            enclosed and time - start[0] >= self.hold_time - 1e-9 and all(c[1] for c in self.checks)
            and (drift <= self.drift_limit or turned_back)
        ):
            self._decide("captured", start[0])
            return
        if not enclosed and float((com - centre) @ self.forward) > self.pass_margin:
            self._decide("passed")
            return
        if self.touched and self.last_sep is not None and sep > self.last_sep:
            nearest = float(np.min(np.linalg.norm(points - centre, axis=1))) - self.bound
            if nearest > self.release:
                self._decide("bounced")
                return
        self.last_sep = sep

    def _decide(self, outcome: str, captured_time: float | None = None) -> None:
        self.decided = True
        self.outcome = outcome
        self.captured_time = captured_time

    def finish(self, result, environment):
        """``result`` with the capture metrics set and the target's series added (``result.extras``)."""
        from sim.orbit.frames import eci_relative_to_lvlh

        bodies = np.concatenate(self.bodies)
        contacts = np.concatenate(self.contacts)
        time = result.time
        count = time.size
        bodies, contacts = bodies[:count], contacts[:count]
        first_time = area = None
        if contacts[-1, C_FIRST_TIME] >= 0:
            first_time = float(contacts[-1, C_FIRST_TIME])
            area = float(np.interp(first_time, time, result.area))
        metrics = result.metrics.model_copy(update={
            "capture_outcome": self.outcome,
            "captured": self.outcome == "captured",
            "captured_time": self.captured_time,
            "first_contact_time": first_time,
            "area_at_first_contact": area,
            "contact_points_max": int(contacts[:, C_COUNT].max()),
            "peak_contact_force": float(contacts[:, C_FORCE].max()),
            "target_delta_v": float(np.linalg.norm(bodies[-1, BODY_DV:BODY_DV + 3])),
            "target_spin_final": float(np.linalg.norm(bodies[-1, BODY_OMEGA:BODY_OMEGA + 3])),
        })
        _, _, rotation, omega = environment.frames(time)
        position, velocity = eci_relative_to_lvlh(
            rotation, omega, bodies[:, BODY_POS:BODY_POS + 3], bodies[:, BODY_POS + 3:BODY_POS + 6]
        )
        result.metrics = metrics
        result.stats.steps = int(contacts[1:, C_STEPS].sum())  # the steps vary: finer near the target
        result.target = {
            "position": position,
            "velocity": velocity,
            "attitude": _attitude_in_lvlh(rotation, bodies[:, BODY_QUAT:BODY_QUAT + 4]),
            "angular_velocity": bodies[:, BODY_OMEGA:BODY_OMEGA + 3].copy(),
            "contact_force": contacts[:, C_FORCE].copy(),
            "contact_count": contacts[:, C_COUNT].copy(),
            "steps": contacts[:, C_STEPS].copy(),
        }
        return result


def _attitude_in_lvlh(rotation: np.ndarray, quaternion_eci: np.ndarray) -> np.ndarray:
    """(T, 4) body-to-LVLH quaternions (w, x, y, z) from body-to-ECI ones and the LVLH-to-ECI rotations."""
    from scipy.spatial.transform import Rotation

    body = Rotation.from_quat(np.roll(quaternion_eci, -1, axis=1))
    lvlh = Rotation.from_matrix(rotation).inv() * body
    return np.roll(lvlh.as_quat(), 1, axis=1)
