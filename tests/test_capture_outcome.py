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
