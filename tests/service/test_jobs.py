"""The job life cycle in SQL (worker.jobs, worker.sweeper) on a real migrated SQLite database: claims
are exclusive, a cancelled or taken-over job stops, results never overwrite a finished row, and a job
that has lost its worker too often is failed with its reason."""

from __future__ import annotations

from datetime import timedelta

import pytest

from app.core.config import Settings
from app.db.models import Simulation, utcnow
from app.services.submission import cancel, simulation_row
from sim import Scenario
from tests.service.conftest import migrated_settings
from worker import jobs
from worker.sweeper import sweep_once


@pytest.fixture
def settings(tmp_path) -> Settings:
    return migrated_settings(tmp_path, lease_seconds=5, max_attempts=2)


def new_row(session) -> str:
    row = simulation_row(Scenario())
    session.add(row)
    session.commit()
    return row.id


def test_a_job_is_claimed_once(session, settings):
    simulation_id = new_row(session)
    first = jobs.claim(session, simulation_id, settings.lease_seconds, settings.max_attempts)
    assert isinstance(first, jobs.Claim) and first.attempt == 1
    second = jobs.claim(session, simulation_id, settings.lease_seconds, settings.max_attempts)
    assert isinstance(second, jobs.Skip) and "running on" in second.reason
    assert jobs.heartbeat(session, first, 0.5, settings.lease_seconds)
    assert session.get(Simulation, simulation_id).progress == 0.5


def test_cancellation_stops_heartbeats_and_discards_results(session, settings):
    simulation_id = new_row(session)
    claim = jobs.claim(session, simulation_id, settings.lease_seconds, settings.max_attempts)
    assert cancel(session, simulation_id)
    assert not jobs.heartbeat(session, claim, 0.7, settings.lease_seconds)
    assert not jobs.store_failure(session, claim, "too late")
    session.expire_all()
    row = session.get(Simulation, simulation_id)
    assert row.status == "cancelled" and row.error == "cancelled by request"
    again = jobs.claim(session, simulation_id, settings.lease_seconds, settings.max_attempts)
    assert isinstance(again, jobs.Skip) and again.reason == "already cancelled"


def _expire_lease(session, simulation_id: str) -> None:
    row = session.get(Simulation, simulation_id)
    row.lease_expires_at = utcnow() - timedelta(seconds=1)
    session.commit()


def test_lost_jobs_are_sent_again_then_given_up(session, settings):
    simulation_id = new_row(session)
    sent: list[str] = []
    first = jobs.claim(session, simulation_id, settings.lease_seconds, settings.max_attempts)
    _expire_lease(session, simulation_id)
    assert sweep_once(settings, sent.append) == [simulation_id] == sent
    session.expire_all()
    assert session.get(Simulation, simulation_id).status == "queued"
    # The old holder has lost the job: its heartbeat fails, a new delivery claims it.
    assert not jobs.heartbeat(session, first, 0.9, settings.lease_seconds)
    second = jobs.claim(session, simulation_id, settings.lease_seconds, settings.max_attempts)
    assert isinstance(second, jobs.Claim) and second.attempt == 2
    # Lost again, with max_attempts used up: failed with the reason, not sent again.
    _expire_lease(session, simulation_id)
    assert sweep_once(settings, sent.append) == []
    session.expire_all()
    row = session.get(Simulation, simulation_id)
    assert row.status == "failed" and "gave up after 2 attempts" in row.error
    assert sent == [simulation_id]
