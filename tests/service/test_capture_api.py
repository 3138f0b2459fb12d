"""Capture outcomes through the API and a real worker (embedded mode): a small Monte Carlo campaign of a
3 x 3 net against a sphere at two distances; its capture summary (probability and 95 % Wilson interval per
group) agrees with its results table; the simulations list filters on ``captured`` and
``capture_outcome_confirmed`` and sorts by
``area_at_first_contact`` in SQL. A reduced copy of examples/capture-study.json gives the same capture
summary through the API and through ``tethernet campaign`` here."""

from __future__ import annotations

import csv
import io
import json

import pytest

from sim.campaign.capture import wilson_interval
from tests.service.stack import ROOT, Stack, start_stack, wait_until

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]

STUDY = {
    "name": "tiny capture study",
    "base": {
        "net": {"knots_per_side": 3},
        "approach": {"target_distance": 0.8},
        "target": {"shape": "sphere", "radius": 0.5, "mass": 100.0},
        "numerics": {"t_end": 1.5, "output_interval": 0.01, "snapshot_count": 0},
    },
    "design": {
        "kind": "monte_carlo", "samples": 3, "seed": 3,
        "for_each": {"approach.target_distance": [0.8, 2.0]},
        "distributions": {"bullets.speed": {"uniform": {"low": 9.5, "high": 10.5}}},
    },
}
"""At 0.8 m this net closes around the sphere, at 2.0 m it bounces off (checked with sim.simulate)."""


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    running = start_stack(tmp_path_factory.mktemp("capture"), ("w1",))
    yield running
    running.close()


def test_capture_summary_filter_and_sort(stack: Stack):
    response = stack.client.post("/v1/campaigns", json=STUDY)
    assert response.status_code == 202, response.text
    campaign_id = response.json()["id"]

    def finished():
        body = stack.client.get(f"/v1/campaigns/{campaign_id}").json()
        return body if body["counts"]["queued"] + body["counts"]["running"] == 0 else None

    wait_until(finished, timeout=240, interval=0.5, what="the capture campaign")
    rows = list(csv.DictReader(io.StringIO(
        stack.client.get(f"/v1/campaigns/{campaign_id}/results", params={"format": "csv"}).text)))
    assert len(rows) == 6 and all(r["status"] == "succeeded" for r in rows)
    assert {"captured", "capture_outcome", "area_at_first_contact", "first_contact_time"} <= set(rows[0])

    summary = stack.client.get(f"/v1/campaigns/{campaign_id}/capture").json()
    assert summary["complete"] is True
    groups = {item["group"]["approach.target_distance"]: item for item in summary["items"]}
    for distance, item in groups.items():
        members = [r for r in rows if float(r["approach.target_distance"]) == distance]
        k = sum(r["captured"] == "True" for r in members)
        assert (item["members"], item["counted"], item["captured"]) == (3, 3, k)
        assert item["probability"] == pytest.approx(k / 3)
        assert item["interval"] == pytest.approx(list(wilson_interval(k, 3)))
        # Every outcome counted, the undecided (counted as misses) among them.
        assert item["outcomes"] == {o: sum(r["capture_outcome"] == o for r in members)
                                    for o in ("captured", "passed", "bounced", "undecided")}
        assert item["undecided"] == item["outcomes"]["undecided"]
        # The outcomes the members' accuracy guarantee confirmed, as their stored results say (CSV: True/False/empty).
        assert item["confirmed"] == sum(r["capture_outcome_confirmed"] == "True" for r in members)
    assert groups[0.8]["captured"] == 3 and groups[2.0]["captured"] == 0
    assert groups[2.0]["outcomes"]["bounced"] == 3

    listed = stack.client.get("/v1/simulations", params={
        "campaign_id": campaign_id, "captured": "true", "sort": "-area_at_first_contact"}).json()
    assert listed["total"] == 3
    areas = [item["metrics"]["area_at_first_contact"] for item in listed["items"]]
    assert all(item["metrics"]["captured"] for item in listed["items"])
    assert areas == sorted(areas, reverse=True)
    bounced = stack.client.get("/v1/simulations", params={"campaign_id": campaign_id,
                                                          "capture_outcome": "bounced"}).json()
    assert bounced["total"] == 3
    # The confirmation is a column the list filters on in SQL, as the stored results say it.
    for flag in (True, False):
        confirmed = stack.client.get("/v1/simulations", params={
            "campaign_id": campaign_id, "capture_outcome_confirmed": str(flag).lower(), "limit": 10}).json()
        assert sorted(item["id"] for item in confirmed["items"]) == sorted(
            r["simulation_id"] for r in rows if r["capture_outcome_confirmed"] == str(flag)), flag
        assert all(item["metrics"]["capture_outcome_confirmed"] is flag for item in confirmed["items"])


def reduced_capture_study() -> dict:
    """``examples/capture-study.json`` made small: a 5 x 5 net, 1.5 s, two distances (1.5 and 3 m, where the
    small net captures the tumbling cylinder in some members), two members each; same target, dispersions
    and seed."""
    raw = json.loads((ROOT / "examples" / "capture-study.json").read_text(encoding="utf-8"))
    raw["name"] = "capture-study (reduced)"
    raw["base"]["net"] = {"knots_per_side": 5}
    raw["base"]["numerics"]["t_end"] = 1.5
    raw["design"]["samples"] = 2
    raw["design"]["for_each"] = {"approach.target_distance": [1.5, 3.0]}
    return raw


def test_the_capture_study_gives_the_same_probabilities_through_the_api_and_locally(stack: Stack, tmp_path, capsys):
    """``tethernet campaign --server`` (the API on the embedded default and its worker) and ``tethernet
    campaign`` here: the same members, counts, probabilities and Wilson intervals per group, in capture.json
    and in ``GET /v1/campaigns/{id}/capture``, and the same printed tables (through the server, the sampled
    design's sensitivity was printed as a one-at-a-time dependency table of dashes)."""
    from tethernet.cli import main

    spec = tmp_path / "capture-study-reduced.json"
    spec.write_text(json.dumps(reduced_capture_study()), encoding="utf-8")
    remote, local = tmp_path / "remote", tmp_path / "local"
    assert main(["campaign", str(spec), "--server", stack.base_url, "--out", str(remote), "--quiet"]) == 0
    printed_remote = capsys.readouterr().out
    assert main(["campaign", str(spec), "--out", str(local), "--workers", "1", "--quiet"]) == 0
    printed_local = capsys.readouterr().out

    def tables(printed: str) -> list[str]:  # the lines between the header and the paths written
        lines = printed.splitlines()
        start = next(k for k, line in enumerate(lines) if "standardised regression coefficient" in line)
        end = next(k for k, line in enumerate(lines) if line.startswith("wrote "))
        return lines[start:end]

    assert tables(printed_remote) == tables(printed_local)
    assert "dependency D" not in printed_remote and "…" not in printed_remote
    through_api = json.loads((remote / "capture.json").read_text())["items"]
    here = json.loads((local / "capture.json").read_text())["items"]

    campaigns = stack.client.get("/v1/campaigns", params={"limit": 100}).json()["items"]
    campaign_id = next(c["id"] for c in campaigns if c["name"] == "capture-study (reduced)")
    summary = stack.client.get(f"/v1/campaigns/{campaign_id}/capture").json()
    assert summary["complete"] is True and summary["items"] == through_api
    assert [item["group"] for item in here] == [{"approach.target_distance": d} for d in (1.5, 3.0)]
    for api_item, local_item in zip(through_api, here, strict=True):
        assert api_item == local_item
        assert api_item["members"] == api_item["counted"] == 2 and api_item["not_counted"] == 0
        k = api_item["captured"]
        assert api_item["probability"] == k / 2 and api_item["interval"] == list(wilson_interval(k, 2))
