"""The capture rule (sim.capture.outcome) on synthetic nets: wrapped around a sphere, passing beside it,
bouncing off it."""

from types import SimpleNamespace

import numpy as np
import pytest

from sim import Scenario
from sim.capture.outcome import CaptureTracker, inside_hull
from sim.capture.rigid_body import BODY_POS, BODY_QUAT, BODY_SIZE

CENTRE = np.array([0.0, 5.0, 0.0])
INTERVAL = 1e-3


def _scenario():
    return Scenario.model_validate({"approach": {"target_distance": 5.0}, "target": {"shape": "sphere", "radius": 0.5}})


def _samples(points, com, contacts):
    """Samples of a still target at CENTRE with the given net points (S, P, 3), com (S, 3), contacts (S,)."""
    count = points.shape[0]
    body = np.zeros((count, BODY_SIZE))
    body[:, BODY_POS:BODY_POS + 3] = CENTRE
    body[:, BODY_QUAT] = 1.0
    contact = np.zeros((count, 4))
    contact[:, 1] = contacts
    contact[:, 2] = -1.0
    return SimpleNamespace(target=body, contact=contact, points=points, com=com)


def _track(points, com, contacts, chunk=50):
    tracker = CaptureTracker(_scenario(), _samples(points[:1], com[:1], contacts[:1]), np.array([0.0, 1.0, 0.0]))
    done = 0
    while done < points.shape[0] - 1 and not tracker.decided:
        part = slice(done + 1, min(done + 1 + chunk, points.shape[0]))
        tracker.accept(_samples(points[part], com[part], contacts[part]), done)
        done = part.stop - 1
    return tracker, done * INTERVAL


def _sphere_points(radius, count=121):
    k = np.arange(count) + 0.5
    polar = np.arccos(1 - 2 * k / count)
    azimuth = np.pi * (1 + 5**0.5) * k
    return radius * np.stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], 1)


def test_inside_hull():
    cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    assert inside_hull(cube, np.zeros(3))
    assert not inside_hull(cube, np.array([1.5, 0.0, 0.0]))
    assert not inside_hull(np.c_[cube[:, :2], np.zeros(8)], np.zeros(3))  # flat: encloses nothing


def test_net_wrapped_around_the_sphere_is_captured_after_the_hold_time():
    """A net closed around the target (points on a 0.52 m sphere about its centre), touching it, its centre of
    mass bouncing on it (+-0.03 m at 25 Hz, up to 4.7 m/s): captured, with the hold window starting at the first
    check after contact (0.01 s)."""
    steps = 900
    t = np.arange(steps + 1) * INTERVAL
    points = np.repeat((CENTRE + _sphere_points(0.52))[None], steps + 1, axis=0)
    # Bouncing on the target: +-5 m/s at 25 Hz, little net displacement over the hold.
    com = CENTRE[None] + np.outer(0.03 * np.sin(2 * np.pi * 25 * t), [0.0, 1.0, 0.0])
    tracker, stopped = _track(points, com, np.full(steps + 1, 6))
    assert tracker.outcome == "captured"
    assert tracker.captured_time == pytest.approx(0.01)
    assert stopped == pytest.approx(0.01 + _scenario().target.hold_time, abs=0.05)


def test_net_flowing_through_the_target_is_not_captured():
    """An enclosing net whose centre of mass flies on at 3 m/s, passing the target's centre (the distance
    between the centres is the same before and after): the net has kept its momentum, not captured."""
    steps = 800
    t = np.arange(steps + 1) * INTERVAL
    points = np.repeat((CENTRE + _sphere_points(0.52))[None], steps + 1, axis=0)
    com = CENTRE[None] + np.outer((t - t[-1] / 2) * 3.0, [0.0, 1.0, 0.0])
    tracker, _ = _track(points, com, np.full(steps + 1, 6))
    assert tracker.outcome != "captured"


def test_net_passing_beside_the_sphere_is_not_captured():
    """A flat 10 m net 7 m to the side of the target flies past it at 5 m/s without contact: passed, once its
    centre is more than R + 5 m beyond the target's centre."""
    steps = 3000
    t = np.arange(steps + 1) * INTERVAL
    grid = np.array([[x, 0.0, z] for x in np.linspace(2, 12, 11) for z in np.linspace(-5, 5, 11)])
    offsets = np.outer(5.0 * t, [0.0, 1.0, 0.0])
    points = grid[None] + offsets[:, None]
    com = points.mean(axis=1)
    tracker, stopped = _track(points, com, np.zeros(steps + 1))
    assert tracker.outcome == "passed" and tracker.captured_time is None
    assert stopped == pytest.approx((5.0 + 5.5) / 5.0, abs=0.06)


def test_net_bouncing_off_is_decided_bounced():
    """A small net touches the target and comes back at 2 m/s: bounced once all its points are more than
    target.release_distance (1 m) from the target's bounding sphere."""
    steps = 2000
    t = np.arange(steps + 1) * INTERVAL
    grid = np.array([[x, 0.0, z] for x in np.linspace(-1, 1, 5) for z in np.linspace(-1, 1, 5)])
    y = 4.5 - 2.0 * t  # starts touching the sphere's front (y = 4.5) and moves back
    points = grid[None] + np.outer(y, [0.0, 1.0, 0.0])[:, None]
    com = points.mean(axis=1)
    contacts = (t < 0.02).astype(float)
    tracker, stopped = _track(points, com, contacts)
    assert tracker.outcome == "bounced"
    assert stopped == pytest.approx(0.5, abs=0.06)


def _wrapped_with_bullets(com):
    """A net wrapped around the target (a 0.52 m sphere of points about its centre) whose heavy bullets are
    out at ``com`` (S, 3): the hull of both encloses the target's centre."""
    tetra = 0.2 * np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    wrapped = np.repeat((CENTRE + _sphere_points(0.52))[None], com.shape[0], axis=0)
    return np.concatenate([wrapped, com[:, None, :] + tetra[None]], axis=1)


def test_net_whose_bullets_swing_around_the_target_and_back_is_captured():
    """The defect: the baseline net wrapped around the example study's tumbling cylinder at 6-8 m, its bullets
    swinging metres beyond the target and back (the net's centre of mass 2.6 m short of the target, then 5.6 m
    beyond it, then back to 0.9 m), the target inside the net's hull all the while: undecided at 10 s, since
    the centre of mass never moved less than 0.25 m in 0.5 s. Here its centre of mass whirls around the target
    on a 4 m x 1.5 m ellipse (at least 2.4 m/s): captured once the distance has risen and fallen back by more
    than hold_speed * hold_time."""
    steps = 3000
    t = np.arange(steps + 1) * INTERVAL
    omega = 2 * np.pi / 4.0
    com = CENTRE[None] + np.stack([1.5 * np.sin(omega * t), -4.0 * np.cos(omega * t), 0 * t], axis=1)
    tracker, stopped = _track(_wrapped_with_bullets(com), com, np.full(steps + 1, 6))
    assert tracker.outcome == "captured"
    # The distance is least (1.5 m) at t = 1 s, largest (4 m) at 2 s, 0.25 m below it about 0.45 s later.
    sep = np.linalg.norm(com - CENTRE, axis=1)
    turned = t[(t > 2.0) & (sep < 4.0 - 0.25)][0]
    assert stopped == pytest.approx(turned, abs=0.02)
    assert tracker.captured_time == pytest.approx(stopped - _scenario().target.hold_time, abs=0.02)


def test_net_rattling_as_it_flows_through_the_target_is_not_captured():
    """The turn-back rule ignores the rattle: an enclosing net flying on at 3 m/s through the target's centre,
    its centre of mass jittering by +-0.03 m at 25 Hz (up to 4.7 m/s, so the distance has local maxima), is not
    captured."""
    steps = 800
    t = np.arange(steps + 1) * INTERVAL
    com = CENTRE[None] + np.outer((t - t[-1] / 2) * 3.0 + 0.03 * np.sin(2 * np.pi * 25 * t), [0.0, 1.0, 0.0])
    tracker, _ = _track(_wrapped_with_bullets(com), com, np.full(steps + 1, 6))
    assert tracker.outcome != "captured"


def test_a_study_member_wrapped_around_the_tumbling_cylinder_is_captured():
    """Member 25 of examples/capture-study.json at 8 members per distance (8 m, a 4 s study; seed 14): before,
    undecided at 10 s (target inside the net's hull from 0.96 s on, the net's centre of mass swinging 5.6 m
    beyond it and back); now captured, the hold window starting after the first contact."""
    import json
    from pathlib import Path

    from sim import simulate
    from sim.campaign.designs import CampaignSpec

    raw = json.loads((Path(__file__).resolve().parents[1] / "examples" / "capture-study.json").read_text())
    raw["design"]["samples"] = 8
    member = CampaignSpec.model_validate(raw).expand()[25]
    assert member.overrides["approach.target_distance"] == 8.0
    scenario = Scenario.model_validate(raw["base"]).with_overrides({**member.overrides, "numerics.auto_step": False})
    metrics = simulate(scenario).metrics
    assert metrics.capture_outcome == "captured", metrics.capture_outcome
    assert metrics.first_contact_time < metrics.captured_time < scenario.numerics.t_end
