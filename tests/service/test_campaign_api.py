"""Campaigns through the real API and a real worker process (embedded mode: SQLite database, SQLite
broker): a small study completes with one results row per member (CSV, JSON pages, Parquet) equal to
``sim.simulate``'s, a failing member is recorded without stopping the others, the sensitivity table comes
from SQL, errors name the field, the size limit is checked before anything is queued, a cancelled campaign
cancels what has not run, and ``tethernet campaign --server`` writes the same tables."""

from __future__ import annotations

import csv
import io
import json

import pyarrow.parquet as pq
import pytest

from app.api.schemas import ResultsPage
from sim import Scenario, simulate
from sim.campaign.sensitivity import dependency
from tests.service.stack import Stack, start_stack, wait_until
from tethernet.cli import main as tethernet

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]

TINY_BASE = {
    "net": {"knots_per_side": 3},
    "numerics": {"t_end": 0.2, "output_interval": 0.01, "snapshot_count": 0},
}
"""A 3 x 3 net for 0.2 s: milliseconds per member."""

SOFT_TIME_LIMIT = 20.0
"""TETHERNET_TASK_SOFT_TIME_LIMIT of this module's worker [s]: above the longest member of the other tests (the
killed batch's 5.5 s of the full net), far below the long ANCF members of STUDY."""

STUDY = {
    "name": "tiny study",
    # ANCF members at 1e-5 s steps (about 1 s of wall time per 0.2 s simulated on the 3 x 3 net): members 4
    # and 9 simulate 20 s (~90 s of wall time) and are stopped and failed at the worker's soft time limit.
    # (No scenario inside the bounds blows up mid-run any more: the mass-spring step accounts for damping,
    # the ANCF step control bounds the energy balance or validation refuses the step.)
    "base": {**TINY_BASE, "engine": "ancf", "ancf": {"max_time_step": 1e-5},
             "numerics": {**TINY_BASE["numerics"], "time_step": 1e-3, "stop_after_first_expansion": False}},
    "design": {
        "kind": "one_at_a_time",
        "for_each": {"net.material": ["kevlar", "zylon"]},
        "sweeps": {"bullets.speed": [10, 15, 20], "numerics.t_end": [0.2, 20.0]},
    },
}
FINISHED = ("succeeded", "completed", "failed", "cancelled")


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    def limits(running: Stack) -> None:
        running.env.update(TETHERNET_CAMPAIGN_CHUNK_SIZE="8", TETHERNET_MAX_CAMPAIGN_MEMBERS="40",
                           TETHERNET_TASK_SOFT_TIME_LIMIT=str(SOFT_TIME_LIMIT))

    running = start_stack(tmp_path_factory.mktemp("campaigns"), ("w1",), before_api=limits)
    yield running
    running.close()


def submit(stack: Stack, spec: dict) -> dict:
    response = stack.client.post("/v1/campaigns", json=spec)
    assert response.status_code == 202, response.text
    body = response.json()
    assert response.headers["location"] == f"/v1/campaigns/{body['id']}" == body["location"]
    return body


def wait_finished(stack: Stack, campaign_id: str, timeout: float = 180.0) -> dict:
    def finished():
        body = stack.tn.campaign(campaign_id).model_dump(mode="json")
        done = body["status"] in FINISHED and body["counts"]["queued"] + body["counts"]["running"] == 0
        return body if done else None

    return wait_until(finished, timeout=timeout, interval=0.5, what=f"campaign {campaign_id} to finish")


def test_small_campaign_completes_with_one_row_per_member(stack: Stack):
    submitted = submit(stack, STUDY)
    assert submitted["members"] == 2 * (3 + 2) == 10
    body = wait_finished(stack, submitted["id"])
    assert body["status"] == "completed"  # finished, some members failed
    assert body["counts"] == {"queued": 0, "running": 0, "succeeded": 8, "failed": 2, "cancelled": 0}
    assert body["progress"] == 1.0 and body["chunk_size"] == 8  # chunks of 8 and 2
    assert body["timing"]["started_at"] and body["timing"]["finished_at"]
    assert body["timing"]["members_per_second"] > 0
    assert body["varied_paths"] == ["net.material", "bullets.speed", "numerics.t_end"]
    base = f"/v1/campaigns/{submitted['id']}"

    # CSV: one row per member, in member order, inputs by dotted path, outputs by metric name.
    as_csv = stack.client.get(f"{base}/results", params={"format": "csv"})
    assert as_csv.status_code == 200 and as_csv.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(as_csv.text)))
    assert len(rows) == 10
    assert [int(r["member"]) for r in rows] == list(range(10))
    assert [r["net.material"] for r in rows] == ["kevlar"] * 5 + ["zylon"] * 5
    assert [r["sweep"] for r in rows[:5]] == ["bullets.speed"] * 3 + ["numerics.t_end"] * 2
    assert [r["status"] for r in rows].count("failed") == 2
    for r in (rows[4], rows[9]):
        assert r["status"] == "failed" and "soft time limit" in r["error"] and r["max_area"] == ""
    # A member's outputs are the library's, to the last digit.
    expected = simulate(Scenario.model_validate(STUDY["base"]).with_overrides(
        {"net.material": "zylon", "bullets.speed": 15})).metrics
    assert float(rows[6]["max_area"]) == expected.max_area
    assert float(rows[6]["deployment_time"]) == expected.deployment_time
    assert float(rows[6]["bullets.speed"]) == 15.0

    # JSON, paged; Parquet, whole.
    page = stack.client.get(f"{base}/results", params={"format": "json", "limit": 4}).json()
    assert page["total"] == 10 and len(page["items"]) == 4 and page["next"]
    second = stack.client.get(page["next"]).json()
    assert [r["member"] for r in second["items"]] == [4, 5, 6, 7]
    assert page["items"][0]["max_area"] == float(rows[0]["max_area"])
    failed = stack.client.get(f"{base}/results", params={"status": "failed"}).json()
    assert [r["member"] for r in failed["items"]] == [4, 9]
    parquet = stack.client.get(f"{base}/results", params={"format": "parquet"})
    table = pq.read_table(io.BytesIO(parquet.content))
    assert table.num_rows == 10 and "max_area" in table.column_names and "bullets.speed" in table.column_names

    # Sensitivity between the sweep ends, per material, from the stored rows.
    sensitivity = stack.client.get(f"{base}/sensitivity").json()
    assert sensitivity["method"] == "dependency" and sensitivity["complete"]
    items = {(r["material"], r["input"], r["output"]): r for r in sensitivity["items"]}
    for material, first, last in (("kevlar", rows[0], rows[2]), ("zylon", rows[5], rows[7])):
        row = items[(material, "bullets.speed", "max_area")]
        assert row["dependency"] == pytest.approx(
            dependency(10.0, 20.0, float(first["max_area"]), float(last["max_area"])), rel=1e-12
        )
        assert items[(material, "numerics.t_end", "max_area")]["dependency"] is None  # failed end
    sens_csv = stack.client.get(f"{base}/sensitivity", params={"format": "csv"}).text
    assert len(list(csv.DictReader(io.StringIO(sens_csv)))) == len(sensitivity["items"])

    # The members are ordinary simulations too.
    members = stack.client.get("/v1/simulations", params={"campaign_id": submitted["id"], "limit": 100}).json()
    assert members["total"] == 10
    listed = stack.client.get("/v1/campaigns", params={"name": "tiny study"}).json()
    assert submitted["id"] in [c["id"] for c in listed["items"]]


def test_results_rows_match_the_documents_schema(stack: Stack):
    """A converged member's row carries its estimated_error as an object, which the results page's schema
    (app.api.schemas.ResultsPage, the OpenAPI document's) refused: only scalars (found by schemathesis)."""
    spec = {"name": "rows", "base": TINY_BASE, "design": {"kind": "grid", "parameters": {"bullets.speed": [10, 12]}}}
    submitted = submit(stack, spec)
    assert wait_finished(stack, submitted["id"])["counts"]["succeeded"] == 2
    page = stack.client.get(f"/v1/campaigns/{submitted['id']}/results", params={"format": "json"}).json()
    ResultsPage.model_validate(page)
    assert all(isinstance(row["estimated_error"]["max_area"], float) for row in page["items"])


def test_invalid_campaigns_name_the_field_and_queue_nothing(stack: Stack):
    before = stack.total()
    bad_member = {**STUDY, "design": {"kind": "one_at_a_time", "sweeps": {"bullets.speed": [10, 500]}}}
    response = stack.client.post("/v1/campaigns", json=bad_member)
    assert response.status_code == 422
    assert response.headers["content-type"].startswith("application/problem+json")
    problem = response.json()
    assert problem["field"] == "design.sweeps.bullets.speed[1]" and problem["errors"][0]["member"] == 1
    assert "200" in problem["detail"]

    unknown = {**STUDY, "design": {"kind": "grid", "parameters": {"bullets.sped": [1, 2]}}}
    problem = stack.client.post("/v1/campaigns", json=unknown).json()
    assert problem["field"] == "design.parameters" and "bullets.sped" in problem["detail"]

    # TETHERNET_MAX_CAMPAIGN_MEMBERS=40: 41 members are refused before any is stored or queued.
    too_big = {**STUDY, "design": {"kind": "monte_carlo", "samples": 41, "seed": 1,
                                   "distributions": {"bullets.speed": {"uniform": {"low": 10, "high": 20}}}}}
    response = stack.client.post("/v1/campaigns", json=too_big)
    assert response.status_code == 422
    assert response.json()["field"] == "design" and "41 members, above the limit of 40" in response.json()["detail"]
    assert stack.total() == before


def test_cancel_stops_what_has_not_run(stack: Stack):
    # 36 members of a full-size net (about 0.3 s each) in chunks of 8: most are still queued at the DELETE.
    spec = {
        "name": "to cancel",
        "base": {"numerics": {"snapshot_count": 0}},
        "design": {"kind": "grid", "parameters": {"bullets.speed": [10, 12, 14, 16, 18, 20],
                                                  "bullets.mass": [0.5, 0.75, 1.0, 1.25, 1.5, 2.0]}},
    }
    submitted = submit(stack, spec)
    cancelled = stack.client.delete(f"/v1/campaigns/{submitted['id']}")
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
    body = wait_finished(stack, submitted["id"])
    counts = body["counts"]
    assert body["status"] == "cancelled"
    assert counts["cancelled"] > 0 and counts["queued"] == counts["running"] == 0
    assert counts["succeeded"] + counts["failed"] + counts["cancelled"] == 36
    # Cancelled members have no outputs and say why.
    rows = stack.client.get(f"/v1/campaigns/{submitted['id']}/results", params={"status": "cancelled"}).json()
    assert rows["items"] and all(r["max_area"] is None and "cancelled" in r["error"] for r in rows["items"])


def test_cli_against_the_server_writes_the_tables(stack: Stack, tmp_path, capsys):
    path = tmp_path / "study.json"
    # One material: five members, one of them stopped at the time limit (a member of 20 s less to wait for).
    design = {**STUDY["design"], "for_each": {"net.material": ["zylon"]}}
    path.write_text(json.dumps({**STUDY, "name": "through the cli", "design": design}))
    out = tmp_path / "out"
    assert tethernet(["campaign", str(path), "--server", stack.base_url, "--out", str(out), "--quiet"]) == 0
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert len(rows) == 5 and [r["status"] for r in rows].count("succeeded") == 4
    assert rows[4]["status"] == "failed" and "soft time limit" in rows[4]["error"]
    table = list(csv.DictReader((out / "sensitivity.csv").open()))
    assert {r["material"] for r in table} == {"zylon"}
    printed = capsys.readouterr().out
    assert "5 members, 4 succeeded, 1 failed" in printed


def test_a_worker_killed_mid_batch_loses_no_member(stack: Stack):
    # One chunk of eight members of different lengths, run one after the other (the SIMD lanes are off by
    # default, sim.massspring.batch.MIN_GROUP). The only worker is
    # SIGKILLed once the shortest members are stored and the others still run: the stored ones stay as they
    # are (run once), the others come back through their leases, re-sent one by one by a new worker.
    spec = {
        "name": "killed",
        "base": {"numerics": {"stop_after_first_expansion": False, "snapshot_count": 2}},
        "design": {"kind": "grid", "parameters": {"numerics.t_end": [0.3, 0.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5]}},
    }
    submitted = submit(stack, spec)
    members_url = "/v1/simulations"

    def statuses():
        params = {"campaign_id": submitted["id"], "limit": 10}
        return {item["id"]: item["status"] for item in stack.client.get(members_url, params=params).json()["items"]}

    def some_stored_others_running():
        seen = list(statuses().values())
        return seen.count("succeeded") >= 1 and seen.count("running") >= 2

    wait_until(some_stored_others_running, timeout=90, interval=0.1, what="a member stored mid-batch")
    stack.kill("w1")
    # What the killed worker stored is read after the kill: read at the poll, a member it finished in between
    # (under the suite's load, once in CI) was counted among those in flight.
    at_kill = statuses()
    stored_before = {i for i, status in at_kill.items() if status == "succeeded"}
    assert stored_before and len(stored_before) < 8, at_kill
    stack.start_worker("w2")
    body = wait_finished(stack, submitted["id"], timeout=240)
    assert body["status"] == "succeeded"
    assert body["counts"]["succeeded"] == 8
    members = stack.client.get(members_url, params={"campaign_id": submitted["id"], "limit": 10}).json()
    attempts = {item["id"]: stack.get(item["id"])["stats"]["attempts"] for item in members["items"]}
    assert all(attempts[i] == 1 for i in stored_before), (attempts, at_kill)  # stored before the kill: never run again
    assert all(attempts[i] == 2 for i in set(attempts) - stored_before), (attempts, at_kill)  # in flight: run once more
