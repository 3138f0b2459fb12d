"""Capture probability per group with the Wilson interval, on known counts."""

from pathlib import Path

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


def test_capture_summary_counts_each_outcome_and_the_undecided_as_misses():
    """A member not decided by t_end counted as a miss without a word: the summary now says how many of the
    n were undecided (the probability is that of a capture by t_end) and counts every outcome."""
    members = [Member(i, {}, {}, group={}) for i in range(5)]
    outcomes = ["captured", "undecided", "undecided", "bounced", "passed"]
    rows = [{"member": i, "status": "succeeded", "captured": o == "captured", "capture_outcome": o}
            for i, o in enumerate(outcomes)]
    (only,) = capture_summary(members, rows)
    assert (only["counted"], only["captured"], only["undecided"]) == (5, 1, 2)
    assert only["outcomes"] == {"captured": 1, "passed": 1, "bounced": 1, "undecided": 2}
    assert only["probability"] == 0.2 and only["interval"] == wilson_interval(1, 5)


def test_capture_summary_counts_the_outcomes_the_accuracy_guarantee_confirmed():
    """A capture probability counted outcomes without saying whether a second run had reached them: a member whose
    companion disagreed (not converged, but so is one whose effective period alone missed its limit) weighed as
    much as a confirmed one. ``confirmed`` counts the n whose every compared run reached the same outcome."""
    members = [Member(i, {}, {}, group={}) for i in range(5)]
    confirmations = [True, False, None, True, True]  # None: no comparison was made (auto_step off)
    rows = [{"member": i, "status": "succeeded", "captured": True, "capture_outcome": "captured",
             "capture_outcome_confirmed": c} for i, c in enumerate(confirmations)]
    rows.append({"member": 5, "status": "failed", "captured": None, "capture_outcome_confirmed": None})
    (only,) = capture_summary([*members, Member(5, {}, {}, group={})], rows)
    assert (only["counted"], only["captured"], only["confirmed"], only["not_counted"]) == (5, 5, 3, 1)


def test_sensitivity_table_gains_captured_for_runs_with_a_target():
    """Capture that happens above 10 m/s only: the rank correlation of captured with the speed is positive
    and large, and nothing about capture appears for runs without a target."""
    from sim.campaign.designs import CampaignSpec
    from sim.campaign.sensitivity import SENSITIVITY_OUTPUTS, sensitivity_table

    spec = CampaignSpec.model_validate({"name": "s", "base": {}, "design": {
        "kind": "monte_carlo", "samples": 20, "distributions": {"bullets.speed": {"uniform": {"low": 9, "high": 11}},
                                                              "bullets.mass": {"uniform": {"low": 0.9, "high": 1.1}}}}})
    members = spec.expand(validate=False)
    outputs = {o: 1.0 for o in SENSITIVITY_OUTPUTS}
    rows = [{"member": m.index, "status": "succeeded", **m.inputs, **outputs,
             "captured": m.inputs["bullets.speed"] > 10} for m in members]
    table = [r for r in sensitivity_table(spec, rows) if r["output"] == "captured"]
    by_input = {r["input"]: r for r in table}
    assert by_input["bullets.speed"]["spearman"] > 0.7
    assert abs(by_input["bullets.mass"]["spearman"]) < by_input["bullets.speed"]["spearman"]
    without = [{**r, "captured": None} for r in rows]
    assert not [r for r in sensitivity_table(spec, without) if r["output"] == "captured"]


def test_the_campaign_summary_prints_how_many_outcomes_were_confirmed(capsys):
    from app.campaign_cli import _print_summary

    group = {"group": {"approach.target_distance": 4.5}, "members": 4, "counted": 4, "captured": 4, "not_counted": 0,
             "probability": 1.0, "interval": wilson_interval(4, 4), "outcomes": {"captured": 4}, "undecided": 0,
             "confirmed": 3}
    _print_summary({"name": "c", "kind": "monte_carlo", "members": 4, "succeeded": 4, "failed": 0, "wall_time": 1.0,
                    "where": "here", "errors": [], "sensitivity": [], "capture": [group], "out": Path("out")})
    printed = capsys.readouterr().out
    assert "confirmed" in printed
    assert "1 rest on one run or on runs that disagreed" in printed
