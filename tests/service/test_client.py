"""The package's client (``tethernet_client``) end to end against a running stack (API and a worker
process, embedded mode) with access control on: submit, wait with progress, metrics, series as numpy
arrays, a campaign's results as an Arrow table; the sync and async clients; problems as ``ApiError``."""

from __future__ import annotations

import asyncio
import subprocess
import sys

import numpy as np
import pyarrow as pa
import pytest

from tests.conftest import run_coroutine
from tests.service.stack import ROOT, Stack, start_stack
from tethernet_client import ApiError, AsyncClient, Client, NotSucceeded

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]

SHORT = {"numerics": {"t_end": 0.3, "stop_after_first_expansion": False, "snapshot_count": 2}}
"""The baseline net for 0.3 s: a fraction of a second of work."""
CAMPAIGN = {
    "name": "client-2",
    "base": {"net": {"knots_per_side": 3}, "numerics": {"t_end": 0.2, "output_interval": 0.01, "snapshot_count": 0}},
    "design": {"kind": "grid", "parameters": {"bullets.speed": [10, 14]}},
}


def make_key(stack: Stack) -> None:
    stack.key = stack.cli("keys", "create", "--team", "client-team").stdout.strip()


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    running = start_stack(tmp_path_factory.mktemp("client"), ("w1",), before_api=make_key)
    yield running
    running.close()


def test_sync_client_end_to_end(stack: Stack):
    seen = []
    with Client(stack.base_url, api_key=stack.key) as tn:
        submitted = tn.submit(SHORT, idempotency_key="client-test-1")
        assert submitted.status == "queued" and submitted.location == f"/v1/simulations/{submitted.id}"
        run = tn.wait(submitted.id, timeout=120, interval=0.2, progress=lambda s: seen.append((s.status, s.progress)))
        assert run.status == "succeeded", run.error
        assert seen and seen[-1] == ("succeeded", 1.0)
        assert all(b >= a for (_, a), (_, b) in zip(seen, seen[1:], strict=False))  # progress never goes back

        metrics = tn.metrics(submitted.id)
        assert metrics == run.metrics and metrics["max_area"] > 0
        series = tn.timeseries(submitted.id)
        assert isinstance(series["area"], np.ndarray) and series["area"].dtype == np.float64
        assert series.units["area"] == "m^2" and series.units["time"] == "s"
        assert len(series["time"]) == len(series["area"]) > 10
        np.testing.assert_allclose(series["time"][-1], 0.3, atol=1e-9)
        # The sampled area never exceeds the interpolated peak, and comes within 1 % of it.
        assert series["area"].max() <= metrics["max_area"] * (1 + 1e-9)
        assert series["area"].max() >= 0.99 * metrics["max_area"] or metrics["max_area"] < 1.0
        snapshots = tn.snapshots(submitted.id)
        assert len(snapshots["time"]) == 2

        listed = tn.simulations(status="succeeded")
        assert submitted.id in {item.id for item in listed.items}

        # Problems are ApiError with the status and the offending field.
        with pytest.raises(ApiError) as invalid:
            tn.submit({"bullets": {"speed": -1}})
        assert invalid.value.status == 422 and invalid.value.field == "bullets.speed"
        with pytest.raises(ApiError) as finished:
            tn.cancel(submitted.id)
        assert finished.value.status == 409

        # Campaign: submit, wait, results as Arrow.
        campaign = tn.submit_campaign(CAMPAIGN)
        assert campaign.members == 2
        status = tn.wait_campaign(campaign.id, timeout=120, interval=0.3)
        assert status.status == "succeeded" and status.counts.succeeded == 2
        table = tn.campaign_results(campaign.id)
        assert isinstance(table, pa.Table) and table.num_rows == 2
        assert table.column("bullets.speed").to_pylist() == [10, 14]
        members = {row["simulation_id"]: row for row in tn.campaign_rows(campaign.id)}
        for simulation_id, max_area in zip(table.column("simulation_id").to_pylist(),
                                           table.column("max_area").to_pylist(), strict=True):
            assert max_area == members[simulation_id]["max_area"] == tn.metrics(simulation_id)["max_area"]
        assert tn.sensitivity(campaign.id)["members_succeeded"] == 2
        assert tn.campaign_results_csv(campaign.id).startswith(b"member,")

        # Purge: the run is gone.
        assert tn.purge(submitted.id) is None
        with pytest.raises(ApiError) as gone:
            tn.simulation(submitted.id)
        assert gone.value.status == 404


def test_the_api_says_at_start_up_that_keys_are_required(stack: Stack):
    assert "tethernet: access control: API keys required" in stack.log("api")


def test_without_a_key_the_client_gets_401(stack: Stack):
    with Client(stack.base_url) as tn:
        with pytest.raises(ApiError) as refused:
            tn.simulations()
        assert refused.value.status == 401
        assert tn.health()["status"] == "ok"


def test_async_client_end_to_end(stack: Stack):
    async def scenario():
        seen = []

        async def progress(status):  # a coroutine works as a callback too
            seen.append(status.status)

        async with AsyncClient(stack.base_url, api_key=stack.key) as tn:
            ids = [(await tn.submit(SHORT)).id for _ in range(2)]
            runs = await asyncio.gather(*(tn.wait(i, timeout=120, interval=0.2, progress=progress) for i in ids))
            assert [r.status for r in runs] == ["succeeded", "succeeded"]
            metrics = await tn.metrics(ids[0])
            series = await tn.timeseries(ids[1])
            assert series["area"].max() <= metrics["max_area"] * (1 + 1e-9)
            campaign = await tn.submit_campaign(CAMPAIGN)
            await tn.wait_campaign(campaign.id, timeout=120, interval=0.3)
            table = await tn.campaign_results(campaign.id)
            assert table.num_rows == 2
        return seen

    seen = run_coroutine(scenario())
    assert seen.count("succeeded") == 2


def test_a_cancelled_run_has_no_metrics(stack: Stack):
    with Client(stack.base_url, api_key=stack.key) as tn:
        run = tn.submit({"numerics": {"t_end": 20.0, "stop_after_first_expansion": False, "snapshot_count": 0}})
        tn.cancel(run.id)
        with pytest.raises(NotSucceeded, match="cancelled"):
            tn.metrics(tn.wait(run.id, timeout=60).id)


def test_the_client_does_not_import_the_library_or_the_server():
    heavy = "('sim', 'fastapi', 'sqlalchemy', 'celery', 'numpy', 'pyarrow')"
    code = f"import sys, tethernet_client; print(sorted(m for m in {heavy} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_campaign_command_uses_the_client_with_a_key(stack: Stack, tmp_path, capsys, monkeypatch):
    import json

    from tethernet.cli import main as tethernet

    path = tmp_path / "spec.json"
    path.write_text(json.dumps(CAMPAIGN))
    monkeypatch.delenv("TETHERNET_API_KEY", raising=False)
    refused = tethernet(["campaign", str(path), "--server", stack.base_url, "--out", str(tmp_path / "a"), "--quiet"])
    assert refused == 2 and "HTTP 401" in capsys.readouterr().err
    out = tmp_path / "b"
    monkeypatch.setenv("TETHERNET_API_KEY", stack.key)
    assert tethernet(["campaign", str(path), "--server", stack.base_url, "--out", str(out), "--quiet"]) == 0
    assert (out / "results.csv").read_text().count("\n") == 3  # header and two members
    assert "2 members, 2 succeeded, 0 failed" in capsys.readouterr().out
