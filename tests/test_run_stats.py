"""What a result cost: ``stats.total_wall_time`` and ``stats.runs`` count every run ``simulate`` made for it
(the companion, refinements, the verification rerun). A campaign's ``wall_time`` column, the service's stored
``wall_time`` and ``tethernet run`` gave the returned run's own integration time: the capture study's members
said 2.7 s (median) while each took 2 to 6 runs: 368 s summed against 576 s of wall for 128 members on two
processes."""

from __future__ import annotations

import time

from sim import Scenario, simulate
from sim.campaign.results import outcome_of

SMALL = {"net": {"knots_per_side": 5}, "numerics": {"t_end": 1.0, "snapshot_count": 0}}


def test_a_result_counts_its_companion_and_its_verification():
    started = time.perf_counter()
    result = simulate(SMALL)
    elapsed = time.perf_counter() - started
    stats = result.stats
    # The run and its companion; a refinement adds its run (and its companion, unless the energy pre-check
    # halved the step before any comparison).
    assert stats.runs == 2 if not result.metrics.step_refinements else stats.runs > 2
    assert stats.wall_time < stats.total_wall_time <= elapsed
    assert stats.spent_wall_time == stats.total_wall_time
    assert result.to_dict(include_series=False, include_snapshots=False)["stats"]["runs"] == stats.runs

    verified = simulate(Scenario.model_validate(SMALL).with_overrides({"numerics.verify": True}))
    assert verified.stats.runs == stats.runs + 1  # the rerun at half the step


def test_a_campaign_member_reports_what_it_cost():
    result = simulate(SMALL)
    assert outcome_of(result)["wall_time"] == result.stats.total_wall_time
