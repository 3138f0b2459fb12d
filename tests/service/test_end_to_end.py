"""End to end, in both modes: the API and real worker processes, a submission polled to ``succeeded``
with the metrics ``sim.simulate`` gives; outputs as JSON and CSV; listing; cancellation; and a worker
SIGKILLed in the middle of a run, whose job another worker runs again."""

from __future__ import annotations

import csv
import io
import json
import os
import signal

import pytest

from sim import Scenario, simulate
from tests.service.conftest import forget_redis_queue
from tests.service.stack import BASELINE, LONG_RUN, Stack, start_stack, wait_until

pytestmark = [pytest.mark.integration, pytest.mark.timeout(240)]


@pytest.fixture(scope="module", params=["embedded", "postgres+redis"])
def stack(request, tmp_path_factory):
    data_dir = tmp_path_factory.mktemp(request.param.replace("+", "-"))
    urls = {}
    if request.param == "postgres+redis":
        urls = {
            "database_url": request.getfixturevalue("postgres_url"),
            "broker_url": request.getfixturevalue("redis_url"),
        }
    running = start_stack(data_dir, ("w1", "w2"), **urls)
    yield running
    running.close()
    if "broker_url" in urls:
        forget_redis_queue(urls["broker_url"], running.queue)


@pytest.fixture(scope="module")
def baseline_metrics() -> dict:
    return simulate(Scenario.from_file(str(BASELINE))).metrics.model_dump(mode="json")


def test_baseline_end_to_end(stack: Stack, baseline_metrics):
    scenario = json.loads(BASELINE.read_text())
    simulation_id = stack.submit(scenario)
    body = stack.wait_status(simulation_id, ("succeeded", "failed"))
    assert body["status"] == "succeeded", body["error"]
    assert body["progress"] == 1.0
    assert body["scenario"] == Scenario.model_validate(scenario).model_dump(mode="json")
    assert set(body["metrics"]) == set(baseline_metrics)
    for name, expected in baseline_metrics.items():
        if isinstance(expected, float):
            assert body["metrics"][name] == pytest.approx(expected, rel=1e-12, abs=0), name
        else:  # flags, vectors, and None where a metric does not apply
            assert body["metrics"][name] == expected, name

    series = stack.client.get(f"/v1/simulations/{simulation_id}/timeseries").json()
    assert series["units"]["area"] == "m^2"
    area = series["columns"]["area"]
    assert max(area) == pytest.approx(baseline_metrics["max_area"], rel=2e-3)

    as_csv = stack.client.get(f"/v1/simulations/{simulation_id}/timeseries", params={"format": "csv"})
    assert as_csv.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(as_csv.text)))
    assert len(rows) == series["sample_count"] == len(area)
    assert [float(row["area"]) for row in rows] == area
    by_accept = stack.client.get(f"/v1/simulations/{simulation_id}/timeseries", headers={"accept": "text/csv"})
    assert by_accept.text == as_csv.text

    snapshots = stack.client.get(f"/v1/simulations/{simulation_id}/snapshots").json()
    count = Scenario.model_validate(scenario).numerics.snapshot_count
    assert len(snapshots["time"]) == len(snapshots["points"]) == count
    assert len(snapshots["points"][0]) == 121 and len(snapshots["polylines"]) == 220

    listed = stack.client.get(
        "/v1/simulations",
        params={
            "engine": "mass_spring",
            "material": "kevlar",
            "max_area_min": 99,
            "speed_max": 10,
            "sort": "-max_area",
        },
    ).json()
    assert simulation_id in [item["id"] for item in listed["items"]]
    none = stack.client.get("/v1/simulations", params={"max_area_min": 1000}).json()
    assert none["total"] == 0 and none["items"] == []


def test_cancel_running(stack: Stack):
    simulation_id = stack.submit(LONG_RUN)
    stack.wait_status(simulation_id, ("running",))
    response = stack.client.delete(f"/v1/simulations/{simulation_id}")
    assert response.status_code == 200 and response.json()["status"] == "cancelled"
    # The worker notices at its next heartbeat, stops the run, and takes the next job; the row stays cancelled.
    wait_until(
        lambda: any(
            f"simulation {simulation_id} stopped: now cancelled" in stack.log(name) for name in stack.processes
        ),
        timeout=30,
        what="the worker to stop the cancelled run",
    )
    follow_up = stack.submit({})
    assert stack.wait_status(follow_up, ("succeeded", "failed"))["status"] == "succeeded"
    assert stack.get(simulation_id)["status"] == "cancelled"
    again = stack.client.delete(f"/v1/simulations/{follow_up}")
    assert again.status_code == 409
    assert again.headers["content-type"] == "application/problem+json"


def test_pool_process_killed_mid_run_is_run_again(stack: Stack):
    """Only the process running the job dies (as under the OOM killer): its worker re-queues the job
    (reject_on_worker_lost) and a new pool process, seeing the holder dead, runs it again at once."""
    simulation_id = stack.submit(LONG_RUN)
    wait_until(
        lambda: (body := stack.get(simulation_id))["status"] == "running" and body["progress"] > 0.05,
        timeout=90,
        what="the long run to make progress",
    )
    holder = _worker_of(stack, simulation_id)
    os.kill(stack.pid_of_worker_child(holder), signal.SIGKILL)
    body = stack.wait_status(simulation_id, ("succeeded", "failed"), timeout=150)
    assert body["status"] == "succeeded", body["error"]
    assert body["stats"]["attempts"] == 2
    assert _worker_of(stack, simulation_id) != holder


def test_worker_killed_mid_run_is_run_again(stack: Stack):
    simulation_id = stack.submit(LONG_RUN)
    running = wait_until(
        lambda: (body := stack.get(simulation_id))["status"] == "running" and body["progress"] > 0.05 and body,
        timeout=90,
        what="the long run to make progress",
    )
    assert running["stats"]["attempts"] == 1
    # The row names host:pid of the pool process; kill its whole worker (main process and pool) at once.
    victim = stack.worker_holding(stack.pid_of_worker_child(_worker_of(stack, simulation_id)))
    stack.kill(victim)

    body = stack.wait_status(simulation_id, ("succeeded", "failed"), timeout=150)
    assert body["status"] == "succeeded", body["error"]
    assert body["stats"]["attempts"] == 2
    survivor = stack.worker_holding(stack.pid_of_worker_child(_worker_of(stack, simulation_id)))
    assert survivor != victim
    running_rows = stack.client.get("/v1/simulations", params={"status": "running"}).json()
    assert running_rows["total"] == 0


def _worker_of(stack: Stack, simulation_id: str) -> str:
    """``simulations.worker`` of a row, read from SQL (the API does not expose process ids)."""
    from sqlalchemy import create_engine, text

    url = stack.env.get("TETHERNET_DATABASE_URL") or f"sqlite:///{stack.data_dir / 'tethernet.sqlite'}"
    engine = create_engine(url)
    try:
        with engine.connect() as connection:
            return connection.execute(
                text("SELECT worker FROM simulations WHERE id = :id"), {"id": simulation_id}
            ).scalar_one()
    finally:
        engine.dispose()
