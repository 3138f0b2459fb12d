"""The cylinder's capsule test (``sim.capture.geometry.segment_to_axis``), which spares the contact's root search
the cable segments that cannot touch a cylinder: the closest distance to the axis segment, against a dense
sampling of both segments, and never a rejection of a segment that comes within a cable's radius of the body.
And the segment's deepest point (``segment_excess``) in closed form on a sphere and a cylinder's side, against
the bracketing search it replaced there."""

import numpy as np
import pytest

from sim.capture.geometry import (
    SEGMENT_TOLERANCE,
    SHAPE_CYLINDER,
    SHAPE_SPHERE,
    bracketed_minimum,
    point_distance,
    segment_excess,
    segment_to_axis,
)

RADIUS, HALF_LENGTH = 0.5, 0.5
SAMPLES = np.linspace(0.0, 1.0, 401)


def _sampled_axis_distance2(a, d):
    points = a[None, :] + SAMPLES[:, None] * d[None, :]
    axis = np.stack([np.zeros_like(SAMPLES), np.zeros_like(SAMPLES), -HALF_LENGTH + 2 * HALF_LENGTH * SAMPLES], 1)
    gaps = points[:, None, :] - axis[None, :, :]
    return float(np.min(np.sum(gaps**2, axis=2)))


def test_the_distance_to_the_axis_is_the_closest_of_both_segments():
    rng = np.random.default_rng(20261224)
    for _ in range(300):
        a = rng.uniform(-1.5, 1.5, 3)
        d = rng.uniform(-1.0, 1.0, 3) * rng.choice([1.0, 1e-3])  # long and short segments
        exact = segment_to_axis(HALF_LENGTH, *a, *d)
        sampled = _sampled_axis_distance2(a, d)
        # The sampling's spacing (2.5e-3 of each segment, at most 1.7 m and 1 m long) bounds how far above
        # the exact minimum it can be.
        assert exact <= sampled + 1e-12
        assert np.sqrt(sampled) - np.sqrt(exact) < 5e-3


def test_parallel_and_degenerate_segments():
    assert segment_to_axis(HALF_LENGTH, 1.0, 0.0, -2.0, 0.0, 0.0, 4.0) == 1.0  # parallel to the axis, beside it
    assert segment_to_axis(HALF_LENGTH, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0) == (2.0 - HALF_LENGTH) ** 2  # a point
    assert segment_to_axis(HALF_LENGTH, -1.0, 0.3, 0.2, 2.0, 0.0, 0.0) == 0.3**2  # across the axis


def test_a_rejected_segment_never_comes_within_the_cables_radius():
    rng = np.random.default_rng(7)
    dims = np.array([RADIUS, HALF_LENGTH, 0.0])
    cable = 0.01
    rejected = 0
    for _ in range(2000):
        a = rng.uniform(-1.0, 1.0, 3)
        d = rng.uniform(-0.6, 0.6, 3)
        if segment_to_axis(HALF_LENGTH, *a, *d) < (RADIUS + cable) ** 2:
            continue
        rejected += 1
        nearest = min(point_distance(SHAPE_CYLINDER, dims, *(a + t * d))[0] for t in SAMPLES[::2])
        assert nearest >= cable
    assert rejected > 200


CABLE = 5e-4  # the default cable's radius [m]


def _segment_near_the_surface(shape, dims, rng):
    """A cable segment (a, d) lying across the surface near a random surface point (on a cylinder: its side,
    a cap or a rim), 2 mm inside to 3 mm outside it, 5 cm to 1 m long [m]."""
    phi = rng.uniform(0.0, 2.0 * np.pi)
    if shape == SHAPE_SPHERE:
        point = rng.normal(size=3)
        point *= dims[0] / np.linalg.norm(point)
    else:
        kind = rng.uniform()
        rim = dims[0] * (np.sqrt(rng.uniform()) if 0.6 <= kind < 0.8 else 1.0)
        z = rng.uniform(-dims[1], dims[1]) if kind < 0.6 else dims[1] * rng.choice([-1.0, 1.0])
        point = np.array([rim * np.cos(phi), rim * np.sin(phi), z])
    _, nx, ny, nz = point_distance(shape, dims, *point)
    normal = np.array([nx, ny, nz])
    d = rng.normal(size=3)
    d -= 0.8 * (d @ normal) * normal
    d *= rng.choice([0.05, 0.3, 1.0]) / np.linalg.norm(d)
    return point + normal * rng.uniform(-2e-3, 3e-3) - rng.uniform() * d, d


def _excess(shape, dims, a, d, slope, t):
    """h(t) of the contact pass: the signed distance at t plus the chord's ``slope`` times t [m] (inf for t < 0, no
    minimum inside the segment); a contact where it is below the threshold ``CABLE - delta_a``."""
    return point_distance(shape, dims, *(a + t * d))[0] + slope * t if t >= 0.0 else np.inf


@pytest.mark.parametrize("shape,dims", [(SHAPE_SPHERE, (0.5, 0.0, 0.0)), (SHAPE_CYLINDER, (0.5, 0.5, 0.0))])
def test_the_closed_form_deepest_point_is_the_searchs_to_round_off(shape, dims):
    """On 3,000 segments across the surface: the same contacts as the bracketing search, t within its bracket's
    width, and an excess never above the search's (the closed form is the exact minimum; the search's t is off
    by up to ``SEGMENT_TOLERANCE``). On the cylinder the closed form answers only where the deepest point is on
    the side; on a cap or a rim the search does (a bracket, lo < hi)."""
    dims = np.array(dims)
    rng = np.random.default_rng(24)
    contacts = closed = searched = 0
    for _ in range(3000):
        a, d = _segment_near_the_surface(shape, dims, rng)
        fa, nax, nay, naz = point_distance(shape, dims, *a)
        fb, nbx, nby, nbz = point_distance(shape, dims, *(a + d))
        da, db = max(CABLE - fa, 0.0), max(CABLE - fb, 0.0)
        slope, reach = db - da, CABLE - da
        t, lo, hi = segment_excess(shape, dims, *a, *d, fa, nax, nay, naz, fb, nbx, nby, nbz, slope, reach)
        ga, gb = np.array([nax, nay, naz]) @ d + slope, np.array([nbx, nby, nbz]) @ d + slope
        if t < 0.0 and not (ga < 0.0 < gb):
            continue  # the deepest point at an end: decided before either way
        reference, _, _ = bracketed_minimum(shape, dims, *a, *d, fa, ga, fb, gb, slope, reach)
        found, expected = _excess(shape, dims, a, d, slope, t), _excess(shape, dims, a, d, slope, reference)
        assert (found < reach) == (expected < reach), (a, d)
        if found < reach:
            contacts += 1
            assert abs(t - reference) <= SEGMENT_TOLERANCE
            assert found <= expected + 1e-15
        if t >= 0.0:
            closed += lo == hi
            searched += lo < hi
            x, y, z = a + t * d
            if lo == hi and shape == SHAPE_CYLINDER:  # closed form only where the side is the surface
                assert abs(z) <= dims[1] and abs(z) - dims[1] <= np.hypot(x, y) - dims[0]
    assert contacts > 1000 and closed > 500, (contacts, closed, searched)
    assert (searched > 100) == (shape == SHAPE_CYLINDER)
