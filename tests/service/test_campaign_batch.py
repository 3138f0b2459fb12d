"""A campaign chunk in the worker, in this process on a migrated SQLite database: the batch's rows are
claimed in one statement (finished, cancelled and live rows skipped), leases of the whole batch renewed in
one, a member cancelled mid-batch stops there, one over the per-member time limit fails with the reason,
and every other member's stored outcome is what ``sim.simulate`` gives."""

from __future__ import annotations

from datetime import timedelta

import pytest

from app.core.config import Settings
from app.db.models import Campaign, Simulation, new_id, utcnow
from app.services.submission import cancel, simulation_row
from sim import Scenario, simulate
from tests.service.conftest import migrated_settings
from worker import batch_claims, campaign_tasks, jobs

pytestmark = pytest.mark.usefixtures("lane_groups_of_four")  # in this process: the tests below run the chunks here

TINY = {"net.knots_per_side": 3, "numerics.t_end": 0.2, "numerics.output_interval": 0.01,
        "numerics.snapshot_count": 2, "numerics.stop_after_first_expansion": False}


@pytest.fixture
def settings(tmp_path) -> Settings:
    return migrated_settings(tmp_path, lease_seconds=5, max_attempts=2)


def campaign_rows(session, scenarios: list[Scenario]) -> tuple[str, list[str]]:
    campaign = Campaign(id=new_id(), name="batch", kind="grid", status="queued", spec={}, varied_paths=[],
                        member_count=len(scenarios), chunk_size=len(scenarios), created_at=utcnow())
    session.add(campaign)
    ids = []
    for index, scenario in enumerate(scenarios):
        row = simulation_row(scenario, id=new_id(), campaign_id=campaign.id, campaign_member=index,
                             campaign_inputs={})
        session.add(row)
        ids.append(row.id)
    session.commit()
    return campaign.id, ids


def test_a_batch_is_claimed_in_one_go_and_its_leases_renewed_together(session, settings):
    _, ids = campaign_rows(session, [Scenario().with_overrides(TINY) for _ in range(5)])
    assert cancel(session, ids[4])
    claims = batch_claims.claim_many(session, ids, settings.lease_seconds, settings.max_attempts)
    assert [c.simulation_id for c in claims] == ids[:4] and {c.attempt for c in claims} == {1}
    assert batch_claims.claim_many(session, ids, settings.lease_seconds, settings.max_attempts) == []  # live
    session.expire_all()
    assert [session.get(Simulation, i).status for i in ids] == ["running"] * 4 + ["cancelled"]

    assert cancel(session, ids[1])
    assert batch_claims.heartbeat_many(session, claims, settings.lease_seconds) == {ids[0], ids[2], ids[3]}

    # A lease that ran out: the row is claimed again (attempt 2); the old claim's heartbeat no longer holds.
    row = session.get(Simulation, ids[0])
    row.lease_expires_at = utcnow() - timedelta(seconds=1)
    session.commit()
    again = batch_claims.claim_many(session, ids, settings.lease_seconds, settings.max_attempts)
    assert [(c.simulation_id, c.attempt) for c in again] == [(ids[0], 2)]
    assert batch_claims.heartbeat_many(session, claims, settings.lease_seconds) == {ids[2], ids[3]}
    # Out of attempts once its lease runs out again: failed with the reason, not claimed.
    session.expire_all()
    row = session.get(Simulation, ids[0])
    row.lease_expires_at = utcnow() - timedelta(seconds=1)
    session.commit()
    assert batch_claims.claim_many(session, ids, settings.lease_seconds, settings.max_attempts) == []
    session.expire_all()
    assert session.get(Simulation, ids[0]).status == "failed"
    assert "gave up after 2 attempts" in session.get(Simulation, ids[0]).error


def test_a_chunk_runs_in_lanes_storing_each_outcome(session, settings, monkeypatch, damping_blind_step):
    # A Kelvin-Voigt coefficient of 1e4 N s/m blows up at a step that ignores damping; 5e-5 s, shorter than
    # every member's automatic step, puts them all in the same lanes.
    short = {**TINY, "numerics.time_step": 5e-5}
    scenarios = [Scenario().with_overrides({**short, "bullets.speed": 10.0 + k}) for k in range(6)]
    scenarios.append(Scenario().with_overrides({**short, "net.damping_coefficient": 1e4}))  # blows up
    campaign_id, ids = campaign_rows(session, scenarios)
    monkeypatch.setattr(campaign_tasks, "get_settings", lambda: settings)
    stored: list[tuple[str, int]] = []  # (id, rows already finished when it was stored)
    store = jobs.store_success

    def spy(session_, claim, result):
        finished = session_.query(Simulation).filter(Simulation.status == "succeeded").count()
        stored.append((claim.simulation_id, finished))
        return store(session_, claim, result)

    monkeypatch.setattr(jobs, "store_success", spy)
    tally = campaign_tasks.run_chunk(campaign_id, ids)
    assert tally == {"succeeded": 6, "failed": 1}
    assert sorted(n for _, n in stored) == list(range(6))  # stored one by one, as each finished
    session.expire_all()
    for k, simulation_id in enumerate(ids[:6]):
        row = session.get(Simulation, simulation_id)
        assert row.status == "succeeded" and row.attempts == 1
        assert row.metrics["max_area"] == simulate(scenarios[k]).metrics.max_area
        assert 0 < row.wall_time < 5
    failed = session.get(Simulation, ids[6])
    assert failed.status == "failed" and "blow-up" in failed.error
    assert session.get(Campaign, campaign_id).status == "completed"
    # Delivered again: nothing is run twice.
    assert campaign_tasks.run_chunk(campaign_id, ids) == {"skipped": 7}


def test_cancel_and_the_soft_limit_stop_members_mid_batch(session, settings, monkeypatch):
    long = {**TINY, "numerics.t_end": 3.0}
    scenarios = [Scenario().with_overrides({**long, "bullets.speed": 10.0 + k}) for k in range(5)]
    campaign_id, ids = campaign_rows(session, scenarios)
    monkeypatch.setattr(campaign_tasks, "get_settings", lambda: settings)
    checks = []
    check = campaign_tasks.Batch.check

    def spy(batch, running):
        checks.append(running)
        if len(checks) == 3:
            cancel(batch.session, ids[1])  # cancelled by a user while its lane runs
            batch.last_beat = 0.0  # the next renewal is due now
        if len(checks) == 5:
            batch.settings = batch.settings.model_copy(update={"task_soft_time_limit": 1e-9})
        return check(batch, running)

    monkeypatch.setattr(campaign_tasks.Batch, "check", spy)
    tally = campaign_tasks.run_chunk(campaign_id, ids)
    assert tally == {"stopped": 1, "failed": 4}
    session.expire_all()
    assert session.get(Simulation, ids[1]).status == "cancelled"
    for simulation_id in ids[:1] + ids[2:]:
        row = session.get(Simulation, simulation_id)
        assert row.status == "failed" and "soft time limit" in row.error
    assert len(checks) < 20  # stopped early, not run to the end


def test_members_in_lanes_show_their_progress_while_the_batch_runs(session, settings, monkeypatch):
    """Before, a member's row stayed at progress 0 until its lane finished: only the lease was renewed."""
    durations = [0.4, 0.2, 0.3, 0.25]
    scenarios = [Scenario().with_overrides({**TINY, "numerics.t_end": t, "bullets.speed": 10.0 + 20 * t})
                 for t in durations]
    campaign_id, ids = campaign_rows(session, scenarios)
    monkeypatch.setattr(campaign_tasks, "get_settings", lambda: settings)
    seen: dict[str, list[float]] = {simulation_id: [] for simulation_id in ids}
    check = campaign_tasks.Batch.check

    def spy(batch, running):
        batch.last_beat = 0.0  # renew (and write progress) at every check
        stops = check(batch, running)
        batch.session.expire_all()
        for simulation_id in ids:
            row = batch.session.get(Simulation, simulation_id)
            if row.status == "running":
                seen[simulation_id].append(row.progress)
        return stops

    monkeypatch.setattr(campaign_tasks.Batch, "check", spy)
    assert campaign_tasks.run_chunk(campaign_id, ids) == {"succeeded": 4}
    for simulation_id, t_end in zip(ids, durations, strict=True):
        fractions = seen[simulation_id]
        assert fractions == sorted(fractions)
        # 50 ms of simulated time per chunk of steps: each chunk's fraction was written while it ran.
        assert [f for f in fractions if 0.0 < f < 1.0] == pytest.approx(
            [k * 0.05 / t_end for k in range(1, round(t_end / 0.05))], rel=1e-9
        )
    session.expire_all()
    assert {session.get(Simulation, i).progress for i in ids} == {1.0}
