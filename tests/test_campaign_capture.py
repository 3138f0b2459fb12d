"""Capture probability per group with the Wilson interval, on known counts."""

import pytest

from sim.campaign.capture import capture_summary, wilson_interval
from sim.campaign.designs import Member


def test_wilson_interval_matches_known_values():
    """Reference values (Newcombe 1998, table I; Brown, Cai & DasGupta 2001): 81/263 -> (0.2553, 0.3662);
    0/10 -> (0, 0.2775); 10/10 -> (0.7225, 1)."""
    assert wilson_interval(81, 263) == pytest.approx((0.2553, 0.3662), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    low, high = wilson_interval(192, 385)  # the example study's size: +-5 % at p = 0.5
    assert high - low == pytest.approx(0.0994, abs=5e-4)


def test_capture_summary_counts_per_group_and_leaves_out_failures():
    members = [Member(i, {}, {}, group={"approach.target_distance": d}) for i, d in enumerate([3, 3, 3, 6, 6, 6])]
    rows = [
        {"member": 0, "status": "succeeded", "captured": True},
        {"member": 1, "status": "succeeded", "captured": False},
        {"member": 2, "status": "failed", "captured": None},
        {"member": 3, "status": "succeeded", "captured": True},
        {"member": 4, "status": "succeeded", "captured": True},
    ]
    first, second = capture_summary(members, rows)
    assert first["group"] == {"approach.target_distance": 3}
    assert (first["members"], first["counted"], first["captured"], first["not_counted"]) == (3, 2, 1, 1)
    assert first["probability"] == 0.5 and first["interval"] == wilson_interval(1, 2)
    assert (second["members"], second["counted"], second["captured"]) == (3, 2, 2)
    assert second["probability"] == 1.0
