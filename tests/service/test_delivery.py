"""Job delivery on a real migrated SQLite database and the real embedded broker (kombu's SQL transport),
in process: the reconciler sends a queued row nobody holds once no message for it is in the broker, and
only then (no re-send behind a backlog); delivered broker messages are pruned; Idempotency-Key; health
on workers; output and campaign limits checked before anything is queued."""

from __future__ import annotations

from datetime import timedelta

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select, text

from app.api.main import create_app
from app.core import broker
from app.core.config import Settings
from app.db.models import Campaign, Simulation, WorkerRow, utcnow
from app.db.session import session_factory
from app.services import queue
from app.services.submission import simulation_row
from sim import Scenario
from tests.service.conftest import migrated_settings
from worker.sweeper import Reconciler, finish_campaigns

TINY = {"net": {"knots_per_side": 3}, "numerics": {"t_end": 0.05, "snapshot_count": 2}}


@pytest.fixture
def settings(tmp_path) -> Settings:
    return migrated_settings(tmp_path, queue=f"q-{tmp_path.name}", resend_delay=5, lease_seconds=5)


def _row(session, sent_ago: float | None, **extra) -> str:
    sent_at = None if sent_ago is None else utcnow() - timedelta(seconds=sent_ago)
    status = extra.pop("status", None)
    row = simulation_row(Scenario.model_validate(TINY), sent_at=sent_at, send_count=int(sent_at is not None), **extra)
    row.created_at = utcnow() - timedelta(seconds=sent_ago or 60)
    if status:
        row.status = status
    session.add(row)
    session.commit()
    return row.id


def _broker_rows(settings) -> list[str]:
    return sorted(broker.waiting_rows(settings))


def test_a_row_whose_api_died_before_sending_is_sent_once(session, settings):
    """Reproduction 1: the row was committed, the API was killed before queueing its message."""
    lost = _row(session, sent_ago=30)
    fresh = _row(session, sent_ago=1)  # within the delay: its API may still be sending it
    sent: list[str] = []
    reconciler = Reconciler(settings, lambda i: queue.send_run(settings, i) or sent.append(i))
    assert reconciler.run_once() == []  # first pass: seen missing, not yet sent
    assert reconciler.run_once() == [lost] == sent
    assert _broker_rows(settings) == [lost]
    row = session.get(Simulation, lost)
    session.refresh(row)
    assert row.send_count == 2 and row.sent_at > utcnow() - timedelta(seconds=5)
    # Its message is waiting now: later passes send nothing, however long it waits behind a backlog.
    for _ in range(3):
        assert reconciler.run_once() == []
    assert sent == [lost] and fresh not in sent


def test_a_backlog_is_not_sent_again_and_a_taken_message_is(session, settings):
    """Reproduction 7 (no re-send storm) and 3 (a worker took the message and died before claiming)."""
    ids = [_row(session, sent_ago=60) for _ in range(20)]
    for simulation_id in ids:
        queue.send_run(settings, simulation_id)
    sent: list[str] = []
    reconciler = Reconciler(settings, lambda i: queue.send_run(settings, i) or sent.append(i))
    for _ in range(4):
        assert reconciler.run_once() == []
    # A worker takes the first message (kombu marks it delivered) and dies before claiming its row.
    with broker._sql_engine(settings).begin() as connection:
        connection.exec_driver_sql(
            "UPDATE kombu_message SET visible = 0 WHERE id = (SELECT MIN(id) FROM kombu_message)"
        )
    assert reconciler.run_once() == []
    assert reconciler.run_once() == [ids[0]]
    assert sent == [ids[0]]
    # The delivered message is pruned; the waiting ones stay.
    assert broker.prune_delivered(settings) == 1
    assert _broker_rows(settings) == sorted(ids)


def test_a_held_row_is_not_sent_again(session, settings):
    """A campaign member waiting in a running chunk holds a live lease while queued: not lost."""
    held = _row(session, sent_ago=60)
    row = session.get(Simulation, held)
    row.lease_expires_at = utcnow() + timedelta(seconds=30)
    session.commit()
    reconciler = Reconciler(settings, lambda i: pytest.fail(f"{i} was sent"))
    assert reconciler.run_once() == [] and reconciler.run_once() == []


def test_a_campaign_whose_members_ended_is_finished(session, settings):
    campaign = Campaign(name="c", kind="grid", status="running", spec={}, varied_paths=[], member_count=2,
                        chunk_size=1, created_at=utcnow())
    session.add(campaign)
    session.commit()
    for index in range(2):
        _row(session, sent_ago=60, campaign_id=campaign.id, campaign_member=index, status="succeeded",
             finished_at=utcnow())
    assert finish_campaigns(settings) == 1
    session.refresh(campaign)
    assert campaign.status == "succeeded" and campaign.finished_at is not None


@pytest.fixture
def client(settings):
    with TestClient(create_app(settings)) as client:
        yield client


def _count(settings) -> int:
    session = session_factory(settings.resolved_database_url)()
    try:
        return session.execute(select(func.count()).select_from(Simulation)).scalar_one()
    finally:
        session.close()


def test_a_retried_post_with_the_same_idempotency_key_creates_one_row(client, settings):
    first = client.post("/v1/simulations", json=TINY, headers={"Idempotency-Key": "abc-1"})
    again = client.post("/v1/simulations", json=TINY, headers={"Idempotency-Key": "abc-1"})
    assert first.status_code == again.status_code == 202
    assert again.json() == first.json() and again.headers["idempotent-replayed"] == "true"
    assert _count(settings) == 1
    changed = {**TINY, "bullets": {"speed": 12}}
    other = client.post("/v1/simulations", json=changed, headers={"Idempotency-Key": "abc-1"})
    assert other.status_code == 422 and other.json()["field"] == "Idempotency-Key"
    assert _count(settings) == 1
    assert client.post("/v1/simulations", json=TINY).json()["id"] != first.json()["id"]
    assert _count(settings) == 2


def test_a_retried_campaign_post_creates_one_campaign(client, settings):
    spec = {"name": "idem", "base": TINY, "design": {"kind": "grid", "parameters": {"bullets.speed": [10, 12]}}}
    first = client.post("/v1/campaigns", json=spec, headers={"Idempotency-Key": "camp-1"})
    again = client.post("/v1/campaigns", json=spec, headers={"Idempotency-Key": "camp-1"})
    assert first.status_code == again.status_code == 202, first.text
    assert again.json() == first.json() and again.headers["idempotent-replayed"] == "true"
    assert "idempotent-replayed" not in first.headers
    assert _count(settings) == 2
    changed = {**spec, "name": "other"}
    assert client.post("/v1/campaigns", json=changed, headers={"Idempotency-Key": "camp-1"}).status_code == 422
    # Once the campaign is purged a retry still gets the first answer (an audit's finding: a 500, the route
    # reading the purged campaign), as a run's does; the campaign itself is gone.
    location = first.headers["location"]
    assert client.delete(location).status_code == 200
    assert client.delete(f"{location}?purge=true").status_code == 204
    after = client.post("/v1/campaigns", json=spec, headers={"Idempotency-Key": "camp-1"})
    assert after.status_code == 202 and after.json() == first.json(), after.text
    assert client.get(location).status_code == 404 and _count(settings) == 0


def test_health_is_503_when_jobs_are_queued_and_no_worker_is_alive(client, settings, session):
    assert client.get("/v1/health").status_code == 200
    assert client.post("/v1/simulations", json=TINY).status_code == 202
    body = client.get("/v1/health")
    assert body.status_code == 503
    assert body.json()["workers"] == {"ok": False, "live": 0, "processes": 0,
                                      "detail": "no live worker: queued jobs cannot run"}
    assert body.json()["queue"]["queued"] == 1 and body.json()["queue"]["oldest_queued_age"] >= 0
    session.add(WorkerRow(name="w", pid=1, pool="prefork", concurrency=1, started_at=utcnow(), heartbeat_at=utcnow()))
    session.commit()
    assert client.get("/v1/health").status_code == 200
    # A wedged (frozen) worker stops beating: once its heartbeat is older than the lease, 503 again.
    stale = (utcnow() - timedelta(seconds=6)).replace(tzinfo=None)
    session.execute(text("UPDATE workers SET heartbeat_at = :t"), {"t": stale})
    session.commit()
    assert client.get("/v1/health").status_code == 503


def test_health_names_the_part_down_without_hosts(tmp_path):
    settings = migrated_settings(tmp_path, broker_url="redis://127.0.0.1:1/0", broker_timeout=1)
    with TestClient(create_app(settings)) as client:
        body = client.get("/v1/health").json()
    assert not body["broker"]["ok"] and "127.0.0.1" not in body["broker"]["detail"]
    assert ":1" not in body["broker"]["detail"]


OVERSIZED = {"net": {"knots_per_side": 2}, "numerics": {"time_step": 6e-6, "output_interval": 6e-6, "t_end": 30,
                                                        "stop_after_first_expansion": False}}


def test_a_run_storing_too_much_output_is_refused_before_queueing(client, settings):
    """Reproduction 8: 4 % of the work limit but 5,000,001 samples."""
    response = client.post("/v1/simulations", json=OVERSIZED)
    assert response.status_code == 422
    assert response.json()["field"] == "numerics.output_interval"
    assert "100000" in response.json()["detail"]
    assert _count(settings) == 0 and _broker_rows(settings) == []


def test_an_over_limit_campaign_is_refused_before_its_members_are_validated(client, settings, monkeypatch):
    """Reproduction 9: the total work is known from the base when only the shot varies."""
    from sim.campaign.designs import CampaignSpec

    monkeypatch.setattr(CampaignSpec, "expand", lambda *a, **k: pytest.fail("members were expanded"))
    grid = {"bullets.speed": [5 + 0.1 * k for k in range(50)], "bullets.shooting_angle": [10 + k for k in range(50)]}
    base = {"numerics": {"t_end": 20.0, "stop_after_first_expansion": False}}
    spec = {"name": "big", "base": base, "design": {"kind": "grid", "parameters": grid}}
    response = client.post("/v1/campaigns", json=spec)
    assert response.status_code == 422 and response.json()["field"] == "design", response.text
    oversized = {"name": "big", "base": OVERSIZED, "design": {"kind": "grid", "parameters": {"bullets.speed": [5, 6]}}}
    response = client.post("/v1/campaigns", json=oversized)
    assert response.status_code == 422 and response.json()["field"] == "base.numerics.output_interval"
    assert _count(settings) == 0


CAPTURE_BASE = {
    "approach": {"target_distance": 4.5},
    "target": {"shape": "sphere", "radius": 0.5, "mass": 500.0},
    "numerics": {"t_end": 3.0, "snapshot_count": 0},
}
"""A capture run: how fast the net closes on the target sets when the contact's finer step starts, so the speed
changes its work (2.28e7 node-steps at 10 m/s, 2.84e7 at 28 m/s for the capture study's base)."""


def _capture_work(speed: float) -> tuple[float, float]:
    """(node-steps, estimated core-seconds) of :data:`CAPTURE_BASE` shot at ``speed`` [m/s]."""
    scenario = Scenario.model_validate(CAPTURE_BASE).with_overrides({"bullets.speed": speed})
    return scenario.node_steps(), scenario.engine_object().work(scenario).core_seconds


def test_a_campaign_member_shot_faster_at_a_target_is_held_to_the_run_limit(tmp_path):
    """With a target, a member's work depends on its speed: the per-run limit is checked for each speed, not once
    for the base's configuration. The member at 28 m/s is above the limit, the base's speed below it: before,
    the campaign was accepted (202) and its member ran beyond the limit."""
    slow, fast = _capture_work(10.0)[1], _capture_work(28.0)[1]
    assert fast > 1.1 * slow
    settings = migrated_settings(tmp_path, queue=f"q-{tmp_path.name}", max_run_core_seconds=(slow + fast) / 2)
    spec = {"name": "fast", "base": CAPTURE_BASE,
            "design": {"kind": "grid", "parameters": {"bullets.speed": [10.0, 28.0]}}}
    with TestClient(create_app(settings)) as client:
        response = client.post("/v1/campaigns", json=spec)
        assert response.status_code == 422, response.text
        problem = response.json()
        assert problem["errors"][0]["member"] == 1 and "(member 1)" in problem["detail"], problem
        assert "this service's limit" in problem["detail"] and problem["errors"][0]["type"] == "work_limit"
        assert client.post("/v1/campaigns", json={**spec, "design": {"kind": "grid", "parameters": {
            "bullets.speed": [9.0, 10.0]}}}).status_code == 202
    assert _count(settings) == 2


def test_a_capture_campaigns_total_work_counts_each_members_speed(tmp_path):
    """The campaign's total work with a target is its members' (their speeds' contact steps), not the base's times
    the member count: slow members of a base shot at 28 m/s need less than twice the base's work, and a limit
    between the two admits them (before, the base's estimate refused the campaign); above it, they are refused."""
    fast_base = {**CAPTURE_BASE, "bullets": {"speed": 28.0}}
    base_work = _capture_work(28.0)[0]
    total = _capture_work(10.0)[0] + _capture_work(10.5)[0]
    assert total < 0.9 * 2 * base_work
    settings = migrated_settings(tmp_path, queue=f"q-{tmp_path.name}",
                                 max_campaign_node_steps=(total + 2 * base_work) / 2)
    spec = {"name": "slow", "base": fast_base,
            "design": {"kind": "grid", "parameters": {"bullets.speed": [10.0, 10.5]}}}
    with TestClient(create_app(settings)) as client:
        accepted = client.post("/v1/campaigns", json=spec)
        assert accepted.status_code == 202, accepted.text
        refused = client.post("/v1/campaigns", json={**spec, "design": {"kind": "grid", "parameters": {
            "bullets.speed": [27.0, 28.0]}}})
    assert refused.status_code == 422 and refused.json()["field"] == "design", refused.text
    assert "node-steps" in refused.json()["detail"]
    assert _count(settings) == 2


def test_a_consumer_idle_while_jobs_wait_is_restarted(settings):
    """A worker with a free pool slot that takes nothing while messages wait (kombu counting a failed
    acknowledgement as in flight for ever, with prefetch 1) restarts itself; a busy one does not."""
    from worker.sweeper import ConsumerWatch

    restarted = []
    active = {"n": 0}
    watch = ConsumerWatch(settings, 1, lambda: restarted.append(1), active=lambda: active["n"], waiting=lambda s: 2)
    assert not watch.check(now=0.0) and not watch.check(now=4.0)  # settings.resend_delay is 5 s
    assert watch.check(now=5.5) and restarted == [1]
    busy = ConsumerWatch(settings, 1, lambda: restarted.append(2), active=lambda: 1, waiting=lambda s: 2)
    assert not any(busy.check(now=t) for t in (0.0, 10.0, 20.0)) and restarted == [1]
    empty = ConsumerWatch(settings, 1, lambda: restarted.append(3), active=lambda: 0, waiting=lambda s: 0)
    assert not any(empty.check(now=t) for t in (0.0, 10.0, 20.0)) and restarted == [1]


def test_the_worker_healthcheck_reads_the_heartbeat(settings, session, tmp_path):
    import os
    import socket
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if not k.startswith("TETHERNET_")}
    # A lease of 60 s: with 5 s, a healthcheck process that took longer to start (CI at load 5) read the fresh
    # heartbeat below as stale.
    env.update(TETHERNET_DATA_DIR=str(settings.data_dir), TETHERNET_LEASE_SECONDS="60")

    seen = []

    def check() -> int:
        done = subprocess.run([sys.executable, "-m", "tethernet", "worker", "--healthcheck"], env=env,
                              capture_output=True, text=True)
        seen.append(done.stdout + done.stderr)  # shown when an assertion fails (once under load: 1, not 0)
        return done.returncode

    assert check() == 1
    stale = WorkerRow(name=f"w@x ({socket.gethostname()}:1)", pid=1, pool="prefork", concurrency=1,
                      started_at=utcnow() - timedelta(seconds=300), heartbeat_at=utcnow() - timedelta(seconds=120))
    session.add(stale)
    session.commit()
    assert check() == 1  # beaten longer than a lease ago
    stale.heartbeat_at = utcnow()
    session.commit()
    assert check() == 0, seen


def test_the_members_of_a_waiting_campaign_chunk_are_seen_waiting(session, settings):
    """Members queued behind a backlog in a chunk message are not taken for lost (nor re-sent)."""
    from app.services.campaigns import send_chunk

    ids = [_row(session, sent_ago=60) for _ in range(3)]
    send_chunk(settings, "campaign-id", ids)
    assert _broker_rows(settings) == sorted(ids)
    reconciler = Reconciler(settings, lambda i: pytest.fail(f"{i} was sent"))
    assert reconciler.run_once() == [] and reconciler.run_once() == []
