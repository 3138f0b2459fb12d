"""The fault suite (issue 10): faults injected for real (processes killed or frozen by their own PIDs,
servers of the test's own: a redis-server on a free port and a PostgreSQL cluster made with initdb), on
both modes where they apply. After each fault every accepted job reaches a final status exactly once
(succeeded here: the scenarios are tiny and valid), none stays queued or running past a bounded time,
there is one stored output per run and no duplicate row for a retried request.

The figures (faults injected, jobs accepted, lost, duplicates, the longest wait before a job was sent
again) are written to ``artifacts/faults.json`` and printed at the end of the module.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
import time
import uuid
from pathlib import Path

import httpx
import pytest
from sqlalchemy import create_engine, text

from tests.service.servers import PostgresServer, RedisServer
from tests.service.stack import ROOT, Stack, wait_until
from tethernet_client import Client

pytestmark = [pytest.mark.integration, pytest.mark.timeout(180)]

TINY = {"net": {"knots_per_side": 3}, "numerics": {"t_end": 0.05, "snapshot_count": 2}}
MID_RUN = {"numerics": {"t_end": 12.0, "stop_after_first_expansion": False, "snapshot_count": 2}}
"""A default net for 12 s without the early stop: a few seconds of work on a quiet machine (its progress is
written once a second), to kill mid-run."""

SETTINGS = {
    "TETHERNET_LEASE_SECONDS": "6",
    "TETHERNET_SWEEP_INTERVAL": "1",
    "TETHERNET_RESEND_DELAY": "3",
    "TETHERNET_DATABASE_TIMEOUT": "3",
    "TETHERNET_BROKER_TIMEOUT": "2",
    "TETHERNET_BROKER_POLLING_INTERVAL": "0.05",
    "TETHERNET_CAMPAIGN_CHUNK_SIZE": "1",
}
DONE_WITHIN = 60.0
"""Seconds after the fault within which every accepted job must have finished."""
ANSWER_WITHIN = 10.0
"""Seconds within which a request must answer while a dependency is frozen (timeouts of 2-3 s)."""

FIGURES: dict[str, dict] = {}


@pytest.fixture(scope="module", autouse=True)
def _figures():
    yield
    totals = {
        "faults_injected": sum(f["faults"] for f in FIGURES.values()),
        "jobs_accepted": sum(f["accepted"] for f in FIGURES.values()),
        "jobs_lost": sum(f["lost"] for f in FIGURES.values()),
        "duplicates": sum(f["duplicates"] for f in FIGURES.values()),
        "longest_wait_before_resend_s": max((f["longest_resend_wait"] for f in FIGURES.values()), default=0.0),
    }
    out = ROOT / "artifacts" / "faults.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"totals": totals, "tests": FIGURES}, indent=2))
    print("\nfault suite:", json.dumps(totals))


class Service:
    """A stack (API + one worker) with, in distributed mode, its own Redis and PostgreSQL."""

    def __init__(self, mode: str, data_dir: Path):
        self.mode = mode
        self.redis = self.postgres = None
        urls = {}
        if mode == "distributed":
            self.redis = RedisServer(data_dir / "redis")
            self.redis.start()
            self.postgres = PostgresServer()
            self.postgres.start()
            urls = {"database_url": self.postgres.url, "broker_url": self.redis.url}
        self.stack = Stack(data_dir, **urls)
        self.stack.env.update(SETTINGS)
        self.stack.cli("db", "upgrade")
        url = urls.get("database_url") or f"sqlite:///{data_dir / 'tethernet.sqlite'}"
        self.engine = create_engine(url, pool_pre_ping=True)

    def ensure_up(self) -> None:
        if "api" not in self.stack.processes:
            self.stack.start_api(require_ok=False)
        if "w1" not in self.stack.processes:
            self.stack.start_worker("w1")

    def close(self) -> None:
        self.stack.close()
        self.engine.dispose()
        for server in (self.redis, self.postgres):
            if server is not None:
                server.close()

    # --- accounting ------------------------------------------------------------------------------
    def rows(self, ids) -> dict[str, dict]:
        with self.engine.connect() as connection:
            result = connection.execute(
                text("SELECT s.id, s.status, s.send_count, s.sent_at, s.created_at, s.error, s.attempts, s.progress, "
                     "(SELECT COUNT(*) FROM simulation_outputs o WHERE o.simulation_id = s.id) AS outputs "
                     "FROM simulations s")
            ).mappings().all()
        wanted = set(ids)
        return {r["id"]: dict(r) for r in result if r["id"] in wanted}

    def count_rows(self) -> int:
        with self.engine.connect() as connection:
            return connection.execute(text("SELECT COUNT(*) FROM simulations")).scalar_one()

    def settle(self, name: str, ids, fault_at: float, faults: int, expected_rows: int | None = None) -> dict:
        """Wait for every accepted job to finish; check them; record the figures."""
        ids = list(ids)

        def finished():
            rows = self.rows(ids)
            return len(rows) == len(ids) and all(r["status"] in ("succeeded", "failed", "cancelled")
                                                 for r in rows.values())

        try:
            wait_until(finished, timeout=DONE_WITHIN, interval=0.5, what=f"{len(ids)} jobs to finish")
        finally:
            rows = self.rows(ids)
            lost = [i for i in ids if i not in rows or rows[i]["status"] != "succeeded"]
            waits = []
            for row in rows.values():
                if row["send_count"] > 1 and row["sent_at"] is not None:
                    sent = _epoch(row["sent_at"])
                    waits.append(max(0.0, sent - max(fault_at, _epoch(row["created_at"]))))
            duplicates = (self.count_rows() - expected_rows) if expected_rows is not None else 0
            FIGURES[name] = {
                "mode": self.mode, "faults": faults, "accepted": len(ids), "lost": len(lost),
                "duplicates": max(duplicates, 0), "resent": len(waits),
                "longest_resend_wait": round(max(waits, default=0.0), 2),
            }
        assert not lost, {i: tuple(rows.get(i, {}).get(key) for key in ("status", "attempts", "error")) for i in lost}
        assert all(r["outputs"] == 1 for r in rows.values()), "a run has no or several stored outputs"
        if expected_rows is not None:
            assert self.count_rows() == expected_rows, "a retried request made a second row"
        return FIGURES[name]


def _epoch(value) -> float:
    from datetime import UTC, datetime

    if isinstance(value, str):  # SQLite through a plain text() query
        value = datetime.fromisoformat(value)
    if value.tzinfo is None:
        value = value.replace(tzinfo=UTC)
    return value.timestamp()


@pytest.fixture(scope="module", params=["embedded", "distributed"])
def service(request, tmp_path_factory):
    running = Service(request.param, tmp_path_factory.mktemp(f"faults-{request.param}"))
    running.ensure_up()
    yield running
    running.close()


@pytest.fixture(scope="module")
def distributed(tmp_path_factory):
    running = Service("distributed", tmp_path_factory.mktemp("faults-servers"))
    running.ensure_up()
    yield running
    running.close()


def _pool_children(stack: Stack, name: str) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(stack.processes[name].pid)], capture_output=True, text=True).stdout
    return [int(pid) for pid in out.split()]


def _submit_and_wait_taken(stack: Stack, worker: str) -> str:
    """Submit a tiny run and wait until ``worker`` has taken its message from the broker (its log says
    one more task ``received``)."""
    before = stack.log(worker).count("] received")
    simulation_id = stack.submit(TINY)
    wait_until(lambda: stack.log(worker).count("] received") > before, timeout=20,
               what="the worker to take the message")
    return simulation_id


def _post(stack: Stack, path: str, body: dict, key: str | None = None, timeout: float = 30.0) -> httpx.Response:
    headers = {"Idempotency-Key": key} if key else {}
    return httpx.post(stack.base_url + path, json=body, headers=headers, timeout=timeout)


def _get(stack: Stack, simulation_id: str, timeout: float = 30.0) -> httpx.Response:
    return httpx.get(f"{stack.base_url}/v1/simulations/{simulation_id}", timeout=timeout)


# ------------------------------------------------------------------------------------------- the API


def test_api_killed_mid_burst(service: Service, request):
    """Reproduction 1: clients submitting while the API is SIGKILLed twice; each retries a failed request
    with the same Idempotency-Key until it is answered."""
    service.ensure_up()
    stack = service.stack
    before = service.count_rows()
    accepted: dict[str, str] = {}
    lock = threading.Lock()
    stop = threading.Event()

    def client(number: int):
        for k in range(6):
            key = f"burst-{number}-{k}-{uuid.uuid4().hex[:6]}"
            deadline = time.monotonic() + 45
            while time.monotonic() < deadline and not stop.is_set():
                try:
                    response = _post(stack, "/v1/simulations", TINY, key=key, timeout=10)
                except httpx.TransportError:
                    time.sleep(0.1)
                    continue
                if response.status_code == 202:
                    with lock:
                        accepted[key] = response.json()["id"]
                    break
                time.sleep(0.1)

    threads = [threading.Thread(target=client, args=(n,)) for n in range(6)]
    for thread in threads:
        thread.start()
    fault_at = time.time()
    for _ in range(2):
        wait_until(lambda: len(accepted) >= 4, timeout=30, what="a few accepted jobs")
        time.sleep(0.3)
        fault_at = min(fault_at, time.time())
        stack.kill("api")
        time.sleep(0.5)
        stack.start_api(require_ok=False)
    for thread in threads:
        thread.join(timeout=60)
    stop.set()
    assert len(accepted) == 36
    service.settle(request.node.name, accepted.values(), fault_at, faults=2, expected_rows=before + 36)


def test_api_killed_while_queueing_a_campaign(service: Service, request):
    """Reproduction 1, campaigns: the API dies after storing the members, while sending their chunks."""
    service.ensure_up()
    stack = service.stack
    members = 60
    spec = {"name": f"kill-{uuid.uuid4().hex[:6]}", "base": TINY,
            "design": {"kind": "grid", "parameters": {"bullets.speed": [5 + 0.1 * k for k in range(members)]}}}
    thread = threading.Thread(target=lambda: _swallow(lambda: _post(stack, "/v1/campaigns", spec, timeout=30)))
    thread.start()

    def stored():
        with service.engine.connect() as connection:
            return connection.execute(
                text("SELECT c.id FROM campaigns c WHERE c.name = :n AND (SELECT COUNT(*) FROM simulations s "
                     "WHERE s.campaign_id = c.id) = :m"), {"n": spec["name"], "m": members}
            ).scalar_one_or_none()

    campaign_id = wait_until(stored, timeout=30, interval=0.005, what="the campaign's members to be stored")
    fault_at = time.time()
    stack.kill("api")
    thread.join(timeout=30)
    with service.engine.connect() as connection:
        ids = connection.execute(text("SELECT id FROM simulations WHERE campaign_id = :c"),
                                 {"c": campaign_id}).scalars().all()
    figures = service.settle(request.node.name, ids, fault_at, faults=1)
    stack.start_api(require_ok=False)

    def campaign_finished():
        with service.engine.connect() as connection:
            return connection.execute(text("SELECT status FROM campaigns WHERE id = :c"),
                                      {"c": campaign_id}).scalar_one() == "succeeded"

    # Finished by the workers' sweepers, without the API reading it.
    wait_until(campaign_finished, timeout=15, what="the campaign to be finished")
    assert figures["accepted"] == members


def _swallow(call):
    try:
        call()
    except httpx.TransportError:
        pass


# ---------------------------------------------------------------------------------------- workers


def test_idle_pool_process_killed(service: Service, request):
    """Reproduction 4: an idle pool process SIGKILLed; later jobs still run, SIGTERM still stops the worker."""
    service.ensure_up()
    stack = service.stack
    for pid in _pool_children(stack, "w1"):
        os.kill(pid, signal.SIGKILL)
    fault_at = time.time()
    time.sleep(1.0)
    ids = [stack.submit(TINY) for _ in range(4)]
    service.settle(request.node.name, ids, fault_at, faults=1)
    started = time.monotonic()
    stack.stop("w1")  # SIGTERM, SIGKILL after 15 s
    assert time.monotonic() - started < 14, "the worker did not stop on SIGTERM"


def _freeze_outside_sqlite_writes(stack: Stack, group: int, attempts: int = 50) -> None:
    """SIGSTOP the worker's process group at a moment none of its processes holds a write lock on the
    embedded SQLite files (the results database, kombu's broker): frozen inside its heartbeat's or its broker
    poll's transaction, it would block every writer until thawed, and the API would answer a submission 503
    "stored but could not be queued" (seen once, in a CI run of this test; 6 reruns passed). That is
    the embedded default's limit, not what this test is about: a worker wedged outside them."""
    import sqlite3

    files = []
    if "TETHERNET_DATABASE_URL" not in stack.env:
        files.append(stack.data_dir / "tethernet.sqlite")
    if "TETHERNET_BROKER_URL" not in stack.env:
        files.append(stack.data_dir / "broker.sqlite")
    files = [path for path in files if path.exists()]
    for _ in range(attempts):
        os.killpg(group, signal.SIGSTOP)
        try:
            for path in files:
                connection = sqlite3.connect(path, timeout=0.2, isolation_level=None)
                try:
                    connection.execute("BEGIN IMMEDIATE")  # fails while another connection holds a write lock
                    connection.execute("ROLLBACK")
                finally:
                    connection.close()
            return
        except sqlite3.OperationalError:
            os.killpg(group, signal.SIGCONT)
            time.sleep(0.05)
    raise AssertionError(f"the worker held a write lock on {files} at each of {attempts} attempts")


def test_health_is_503_while_the_only_worker_is_frozen(service: Service, request):
    """A wedged worker (SIGSTOP, all its processes): /v1/health answers 503 naming the workers once its
    heartbeat is older than the lease, while /v1/health/ready (the API's own readiness) answers 200;
    thawed, the worker runs the queued job."""
    service.ensure_up()
    stack = service.stack
    group = stack.processes["w1"].pid
    _freeze_outside_sqlite_writes(stack, group)
    fault_at = time.time()
    try:
        simulation_id = stack.submit(TINY)

        def degraded():
            response = httpx.get(stack.base_url + "/v1/health", timeout=15)
            return response.status_code == 503 and response.json()

        body = wait_until(degraded, timeout=20, interval=0.5, what="/v1/health to answer 503")
        assert body["workers"]["live"] == 0 and not body["workers"]["ok"] and body["database"]["ok"]
        assert body["queue"]["queued"] >= 1 and body["queue"]["oldest_queued_age"] > 0
        # The API itself still takes jobs: its readiness (the compose API healthcheck) stays 200.
        readiness = httpx.get(stack.base_url + "/v1/health/ready", timeout=15)
        assert readiness.status_code == 200, readiness.text
        assert readiness.json()["database"]["ok"] and readiness.json()["broker"]["ok"]
    finally:
        os.killpg(group, signal.SIGCONT)
    service.settle(request.node.name, [simulation_id], fault_at, faults=1)
    wait_until(lambda: httpx.get(stack.base_url + "/v1/health", timeout=15).status_code == 200, timeout=20,
               what="/v1/health to answer 200 again")


def test_worker_killed_while_idle(service: Service, request):
    service.ensure_up()
    stack = service.stack
    fault_at = time.time()
    stack.kill("w1")
    ids = [stack.submit(TINY) for _ in range(2)]
    stack.start_worker("w1")
    service.settle(request.node.name, ids, fault_at, faults=1)


def test_pool_process_killed_after_taking_a_message(service: Service, request):
    """The pool process (frozen, so that it never claims the row) is SIGKILLed after its worker handed it
    the message; its worker stays up."""
    service.ensure_up()
    stack = service.stack
    children = _pool_children(stack, "w1")
    for pid in children:
        os.kill(pid, signal.SIGSTOP)
    simulation_id = _submit_and_wait_taken(stack, "w1")
    fault_at = time.time()
    for pid in children:
        os.kill(pid, signal.SIGKILL)
    service.settle(request.node.name, [simulation_id], fault_at, faults=1)


def test_worker_killed_after_taking_a_message(service: Service, request):
    """Reproduction 3: the worker took the message (its pool process, frozen, never claims the row) and
    is SIGKILLed; another worker runs the job once the message is known lost."""
    service.ensure_up()
    stack = service.stack
    for pid in _pool_children(stack, "w1"):
        os.kill(pid, signal.SIGSTOP)
    simulation_id = _submit_and_wait_taken(stack, "w1")
    assert stack.get(simulation_id)["status"] == "queued"
    fault_at = time.time()
    stack.kill("w1")
    stack.start_worker("w1")
    service.settle(request.node.name, [simulation_id], fault_at, faults=1)


def test_worker_killed_mid_run(service: Service, request):
    service.ensure_up()
    stack = service.stack
    simulation_id = stack.submit(MID_RUN)
    wait_until(lambda: (b := stack.get(simulation_id))["status"] == "running" and b["progress"] > 0.05,
               timeout=60, what="the run to make progress")
    fault_at = time.time()
    stack.kill("w1")
    stack.start_worker("w1")
    service.settle(request.node.name, [simulation_id], fault_at, faults=1)
    assert stack.get(simulation_id)["stats"]["attempts"] == 2


def test_a_backlog_is_not_sent_again(service: Service, request):
    """Reproduction 7: jobs waiting behind a long run for longer than the resend delay keep their one
    message (the old sweeper re-sent such jobs up to 10 times each)."""
    service.ensure_up()
    stack = service.stack
    long_run = stack.submit({"numerics": {"t_end": 15.0, "stop_after_first_expansion": False, "snapshot_count": 2}})
    wait_until(lambda: stack.get(long_run)["status"] == "running", timeout=30, what="the long run to start")
    backlog = [stack.submit(TINY) for _ in range(10)]
    fault_at = time.time()
    figures = service.settle(request.node.name, [long_run, *backlog], fault_at, faults=0)
    rows = service.rows(backlog)
    waited = max(_epoch(r["sent_at"]) for r in rows.values()) - fault_at
    assert figures["resent"] == 0, {i: r["send_count"] for i, r in rows.items()}
    FIGURES[request.node.name]["backlog_wait_s"] = round(time.time() - fault_at, 1)
    assert waited < 1.0


# ----------------------------------------------------------------------------- Redis and PostgreSQL


def test_redis_restarted_without_persistence(distributed: Service, request):
    """Reproduction 2: jobs waiting in Redis when it restarts without persistence."""
    distributed.ensure_up()
    stack = distributed.stack
    stack.stop("w1")
    ids = [stack.submit(TINY) for _ in range(8)]
    fault_at = time.time()
    distributed.redis.restart()
    stack.start_worker("w1")
    figures = distributed.settle(request.node.name, ids, fault_at, faults=1)
    assert figures["resent"] == len(ids)


@pytest.fixture
def short_lease(tmp_path):
    """A stack of its own (PostgreSQL, Redis, API, one worker) whose jobs renew a 3 s lease every 0.6 s, so that a
    renewal reuses its pooled connection without a ping (pinged only after 1 s idle)."""
    running = Service("distributed", tmp_path)
    try:
        running.stack.env["TETHERNET_LEASE_SECONDS"] = "3"
        running.ensure_up()
        yield running
    finally:
        running.close()


def test_connections_dropped_by_the_database_mid_run(short_lease: Service, request):
    """The defect (CI, eighth session: test_postgres_restarted lost its long run once in four runs of the
    suite): a heartbeat that met a connection the database had dropped raised OperationalError out of the
    simulation, which was taken for the run's own failure and stored, the database being back, as "internal
    error: OperationalError": an accepted job lost. Here the database stays up and drops every client
    connection (``pg_terminate_backend``, as on a failover or an administrator's kill) while the long run
    beats its lease every 0.6 s (a 3 s lease), so that its next heartbeat takes the dead connection without a
    ping (pinged only after 1 s idle): the job must go on and succeed, on its first attempt."""
    running = short_lease
    stack = running.stack
    simulation_id = stack.submit(MID_RUN)
    fault_at = time.time()

    def beating():
        row = running.rows([simulation_id]).get(simulation_id)
        return row is not None and row["status"] == "running" and row["progress"] > 0

    wait_until(beating, timeout=60, interval=0.1, what="the long run to beat its lease")
    assert _get(stack, simulation_id).status_code == 200  # the API's connection used just before
    assert _drop_client_connections(running) >= 2
    # The API's next request on its dropped connection answers 503 (the next one reconnects), never a 500;
    # the package's client sends it again and gets the answer.
    seen = []
    http = httpx.Client(base_url=stack.base_url, timeout=30.0,
                        event_hooks={"response": [lambda response: seen.append(response.status_code)]})
    with Client(http=http) as tn:
        assert tn.simulation(simulation_id).id == simulation_id
    http.close()
    assert set(seen) <= {200, 503} and seen[-1] == 200, seen
    answers = [_get(stack, simulation_id).status_code for _ in range(3)]
    assert set(answers) <= {200, 503} and answers[-1] == 200, answers
    figures = running.settle(request.node.name, [simulation_id], fault_at, faults=1)
    assert figures["lost"] == 0
    assert running.rows([simulation_id])[simulation_id]["attempts"] == 1  # it ran on, not run again


def _drop_client_connections(running: Service) -> int:
    """Terminate every client connection to the service's own PostgreSQL but ours; how many."""
    with running.engine.connect() as connection:
        return connection.execute(text(
            "SELECT COUNT(pg_terminate_backend(pid)) FROM pg_stat_activity "
            "WHERE pid <> pg_backend_pid() AND backend_type = 'client backend'")).scalar_one()


def test_connections_dropped_by_the_database_under_a_campaign_member(short_lease: Service, request):
    """The same under a campaign's batch: its lease renewal (between chunks of steps) met the dropped
    connection, the OperationalError became the member's outcome, and the member was stored as failed with
    "internal error". Now the batch runs on and the member succeeds on its first attempt."""
    running = short_lease
    stack = running.stack
    spec = {"name": "dropped", "base": MID_RUN, "design": {
        "kind": "monte_carlo", "samples": 1, "seed": 1,
        "distributions": {"bullets.speed": {"uniform": {"low": 9.99, "high": 10.01}}}}}
    response = _post(stack, "/v1/campaigns", spec)
    assert response.status_code == 202, response.text
    fault_at = time.time()

    def member_beating():
        with running.engine.connect() as connection:
            row = connection.execute(text(
                "SELECT id, status, progress FROM simulations WHERE campaign_id = :c"),
                {"c": response.json()["id"]}).mappings().first()
        return row["id"] if row is not None and row["status"] == "running" and row["progress"] > 0 else None

    member = wait_until(member_beating, timeout=60, interval=0.1, what="the member to beat its lease")
    assert _drop_client_connections(running) >= 1
    figures = running.settle(request.node.name, [member], fault_at, faults=1)
    assert figures["lost"] == 0
    assert running.rows([member])[member]["attempts"] == 1


def test_postgres_restarted(distributed: Service, request):
    distributed.ensure_up()
    stack = distributed.stack
    ids = [stack.submit(TINY) for _ in range(3)]
    ids.append(stack.submit(MID_RUN))
    wait_until(lambda: stack.get(ids[-1])["status"] == "running", timeout=30, what="the long run to start")
    fault_at = time.time()
    distributed.postgres.restart()

    def submitted():
        try:
            response = _post(stack, "/v1/simulations", TINY, timeout=15)
        except httpx.TransportError:
            return None
        return response.json()["id"] if response.status_code == 202 else None

    ids += [wait_until(submitted, timeout=30, interval=0.5, what="a submission after the restart") for _ in range(3)]
    distributed.settle(request.node.name, ids, fault_at, faults=1)


def _frozen(distributed: Service, server, name: str):
    distributed.ensure_up()
    stack = distributed.stack
    before = stack.submit(TINY)
    server.freeze()
    fault_at = time.time()
    answers = []
    try:
        for call in (lambda: _post(stack, "/v1/simulations", TINY, timeout=30),
                     lambda: httpx.get(stack.base_url + "/v1/health", timeout=30)):
            started = time.monotonic()
            response = call()
            elapsed = time.monotonic() - started
            answers.append(elapsed)
            assert response.status_code == 503, response.text
            assert elapsed < ANSWER_WITHIN, f"answered after {elapsed:.1f} s"
            assert response.headers["content-type"].startswith("application/") and "127.0.0.1" not in response.text
    finally:
        time.sleep(1.0)
        server.thaw()
    after = wait_until(lambda: (r := _post(stack, "/v1/simulations", TINY, timeout=15)).status_code == 202
                       and r.json()["id"], timeout=30, interval=0.5, what="a submission after the thaw")
    figures = distributed.settle(name, [before, after], fault_at, faults=1)
    figures["slowest_503_s"] = round(max(answers), 2)
    return figures


def test_redis_frozen(distributed: Service, request):
    """Reproduction 5, the broker: SIGSTOP, requests answer 503 within the timeout, then recover."""
    _frozen(distributed, distributed.redis, request.node.name)


def test_postgres_frozen(distributed: Service, request):
    """Reproduction 5, the database."""
    _frozen(distributed, distributed.postgres, request.node.name)
