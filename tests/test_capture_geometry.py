"""The cylinder's capsule test (``sim.capture.geometry.segment_to_axis``), which spares the contact's root search
the cable segments that cannot touch a cylinder: the closest distance to the axis segment, against a dense
sampling of both segments, and never a rejection of a segment that comes within a cable's radius of the body."""

import numpy as np

from sim.capture.geometry import SHAPE_CYLINDER, point_distance, segment_to_axis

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
