"""The work of a run with a target: how many steps it takes at the contact's finer step.

The mass-spring engine steps an output interval at ``contact_refinement`` times its deployment step when some
point of the net could reach the target within the interval (``sim.capture.coupling.steps_in_interval``).
Before the run, where that starts is bounded by the net's flight: no point of the folded net closes on the
target faster than ``approach_speed`` (a margin on the bullets' speed plus the target's speed and its surface speed from
spin), so no interval before ``(gap - reach) / approach_speed`` (less the look-ahead) can be refined; every
interval after it is counted refined, since a net held on the target stays near it to ``numerics.t_end``.
"""

from __future__ import annotations

import math

import numpy as np

from sim.capture.contact import contact_refinement

__all__ = ["approach_speed", "capture_step_count", "capture_steps", "contact_refinement", "earliest_near_time"]


APPROACH_MARGIN = 1.25
"""Factor on the bullets' speed for the net's fastest points before contact [-]: the knots whipped ahead of
the bullets come close to it (a 5 x 5 net shot at 10 m/s first takes the contact step at 0.556 s for a
sphere 6 m away, 5.5 m from the folded net: 9.9 m/s)."""


def approach_speed(scenario) -> float:
    """Fastest closing speed of the net on the target before contact [m/s]: ``APPROACH_MARGIN`` times the
    bullets' shooting speed, plus the target's speed relative to the chaser and the surface speed of its spin
    at its bounding radius."""
    target = scenario.target
    spin = math.sqrt(sum(w * w for w in target.angular_velocity)) * target.bounding_radius()
    return APPROACH_MARGIN * scenario.bullets.speed + math.sqrt(sum(v * v for v in target.velocity)) + spin


def check_clear_of_net(scenario) -> None:
    """Raise :class:`sim.ScenarioError` at ``approach.target_distance`` if a knot of the folded net starts inside
    the target's body or within the bullets' radius of its surface: its run would start in contact and blow up.
    Checked when the net is built for a run (:meth:`sim.massspring.engine.MassSpringEngine.stepper`), not while
    validating, since tests drive point sets of their own beside a body that would hold the folded net."""
    from sim.capture.geometry import SHAPES, point_distance
    from sim.errors import ScenarioError
    from sim.net import folded_knot_positions, target_centre_at_shot

    target = scenario.target
    body = target.rotation().inv().apply(folded_knot_positions(scenario) - target_centre_at_shot(scenario))
    dims = np.asarray(target.dimensions(), dtype=float)
    shape = SHAPES[target.shape]
    inside = sum(point_distance(shape, dims, *point)[0] < scenario.contact.bullet_radius for point in body)
    if inside:
        raise ScenarioError(
            "approach.target_distance",
            f"the folded net starts inside the target: {inside} of its {len(body)} knots are within the "
            f"{target.shape} or the bullets' radius ({scenario.contact.bullet_radius:g} m) of its surface at "
            f"the shot; shoot from farther away (the target's bounding radius is {target.bounding_radius():.3g} "
            "m), or move it by target.offset",
        )


def initial_gap(scenario) -> float:
    """Distance from the target's centre to the nearest knot of the folded net at the shot [m]."""
    from sim.net import folded_knot_positions, target_centre_at_shot

    return float(np.min(np.linalg.norm(folded_knot_positions(scenario) - target_centre_at_shot(scenario), axis=1)))


def earliest_near_time(scenario) -> float:
    """Start of the first output interval that can take the contact step [s] (0: from the shot on)."""
    from sim.capture.coupling import NEAR_MARGIN, NEAR_SPEED_FACTOR

    target = scenario.target
    gap = initial_gap(scenario)
    reach = target.bounding_radius() + NEAR_MARGIN + max(scenario.contact.bullet_radius, scenario.net.cable_diameter)
    interval = scenario.numerics.output_interval
    speed = approach_speed(scenario)
    intervals = math.floor((gap - reach) / (speed * interval) - NEAR_SPEED_FACTOR)
    return max(0, intervals) * interval


def capture_steps(scenario, time_step: float) -> tuple[float, float]:
    """(steps at the deployment step ``time_step`` [s], steps at the contact step) [-] of a run of ``scenario``
    (with a target) up to ``numerics.t_end``: the deployment's step up to :func:`earliest_near_time`, the
    contact's after it."""
    t_end = scenario.numerics.t_end
    near = min(earliest_near_time(scenario), t_end)
    return near / time_step, contact_refinement(scenario, time_step) * (t_end - near) / time_step


def capture_step_count(scenario, time_step: float) -> float:
    """Steps [-] of a run of ``scenario`` (with a target) up to ``numerics.t_end`` at the deployment step
    ``time_step`` [s] (:func:`capture_steps`, both kinds)."""
    return sum(capture_steps(scenario, time_step))
