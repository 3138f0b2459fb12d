"""The local runner runs every member on a process pool and records a failing member without stopping others."""

from __future__ import annotations

import csv
import json

import pytest

from sim import simulate
from sim.campaign import CampaignSpec, run_local
from sim.campaign.designs import CampaignError
from sim.campaign.results import OUTPUT_COLUMNS
from sim.warmup import warm_up
from tethernet.cli import main

# A 3 x 3 net for 0.1 s: a few milliseconds per run once compiled.
TINY_BASE = {
    "net": {"knots_per_side": 3},
    "numerics": {"t_end": 0.1, "output_interval": 0.01, "snapshot_count": 0},
}


MEMBER_TIME_LIMIT = 3.0
"""Wall time after which run_local stops a member [s]: 20 times a mass-spring member's below (0.15 s), a third
of an ANCF member's (measured 0.93 s per 0.2 s simulated, ~9 s in all)."""


def tiny_spec() -> CampaignSpec:
    # The ANCF members are valid scenarios that cannot finish within MEMBER_TIME_LIMIT: 1e-5 s steps over
    # 2 s of simulated time on the 3 x 3 net (200,000 implicit steps), so the runner
    # stops and fails them at run time. (No scenario inside the bounds blows up any more: the mass-spring
    # step accounts for damping, and the ANCF step control keeps the energy balance bounded or refuses the
    # step at validation.)
    return CampaignSpec.model_validate({
        "name": "tiny",
        "base": {**TINY_BASE, "ancf": {"max_time_step": 1e-5},
                 "numerics": {**TINY_BASE["numerics"], "t_end": 2.0, "stop_after_first_expansion": False}},
        "design": {"kind": "grid", "parameters": {"engine": ["mass_spring", "ancf"], "bullets.speed": [8.0, 12.0]}},
    })


def test_pool_records_a_failing_member_and_runs_the_others():
    warm_up()  # the pool's processes load the compiled kernels from numba's cache, not charged compile time
    spec = tiny_spec()
    calls = []
    run = run_local(spec, workers=2, chunk_size=1, progress=lambda *args: calls.append(args),
                    member_time_limit=MEMBER_TIME_LIMIT)
    assert [row["member"] for row in run.rows] == [0, 1, 2, 3]
    engines = [row["engine"] for row in run.rows]
    statuses = [row["status"] for row in run.rows]
    assert statuses == ["failed" if engine == "ancf" else "succeeded" for engine in engines]
    assert run.succeeded == 2 and run.failed == 2
    for failed in (row for row in run.rows if row["engine"] == "ancf"):
        assert failed["error"].startswith("MemberOverTime: stopped after the member time limit of 3 s")
        assert all(failed[c] is None for c in OUTPUT_COLUMNS)
    ok = [row for row in run.rows if row["engine"] == "mass_spring"]
    for row in ok:
        assert row["error"] is None
        assert row["max_area"] > 0 and row["com_speed"] > 0
    assert {row["bullets.speed"] for row in ok} == {8.0, 12.0}
    # The pool's results are the library's.
    first = run.rows[engines.index("mass_spring")]
    direct = simulate(spec.base.with_overrides({"bullets.speed": first["bullets.speed"]})).metrics
    assert first["max_area"] == direct.max_area
    assert first["deployment_time"] == direct.deployment_time
    # Progress: a start call, then one per chunk, ending at (4 done, 4 members, 2 failed).
    assert calls[0] == (0, 4, 0) and calls[-1] == (4, 4, 2) and len(calls) == 5


def test_cli_writes_one_results_row_per_member_and_the_sensitivity_table(tmp_path, capsys):
    path = tmp_path / "study.json"
    path.write_text(json.dumps({
        "name": "tiny study",
        "base": TINY_BASE,
        "design": {"kind": "one_at_a_time", "sweeps": {"bullets.speed": [10, 20]},
                   "for_each": {"net.material": ["kevlar", "zylon"]}},
    }))
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    with open(out / "results.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 4
    assert [r["net.material"] for r in rows] == ["kevlar", "kevlar", "zylon", "zylon"]
    assert all(r["status"] == "succeeded" for r in rows)
    with open(out / "sensitivity.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    assert {(r["material"], r["input"]) for r in table} == {("kevlar", "bullets.speed"), ("zylon", "bullets.speed")}
    com = {r["material"]: float(r["dependency"]) for r in table if r["output"] == "com_speed"}
    # The centre of mass moves with the bullets' momentum: twice the speed, twice the net's speed.
    assert com["kevlar"] == pytest.approx(1.0, abs=0.01)
    printed = capsys.readouterr().out
    assert "4 members, 4 succeeded, 0 failed" in printed


def test_cli_names_the_field_of_an_invalid_campaign(tmp_path, capsys):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({
        "name": "bad", "base": TINY_BASE,
        "design": {"kind": "one_at_a_time", "sweeps": {"bullets.speed": [10, 500]}},
    }))
    assert main(["campaign", str(path), "--out", str(tmp_path / "o"), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "design.sweeps.bullets.speed[1]" in err and "member 1" in err
    assert not (tmp_path / "o").exists()


def test_cli_names_a_design_field_as_the_api_does(tmp_path, capsys):
    """``design.samples``, as the request spells it and the API answers; pydantic's location has the design's
    kind in it (``design.monte_carlo.samples``), which the CLI printed."""
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({
        "name": "bad", "base": TINY_BASE,
        "design": {"kind": "monte_carlo", "samples": 0, "samplez": 1,
                   "distributions": {"bullets.speed": {"normal": {"mean": 10, "std": 1}}}},
    }))
    assert main(["campaign", str(path), "--out", str(tmp_path / "o"), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "error: design.samples: Input should be greater than or equal to 1; allowed: 1 to 20000" in err
    assert "error: design.samplez: Extra inputs are not permitted" in err and "monte_carlo" not in err


def test_cli_tells_an_unknown_parameter_without_pydantics_prefix(tmp_path, capsys):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"name": "bad", "design": {"kind": "grid", "parameters": {"bullets.sped": [1, 2]}}}))
    assert main(["campaign", str(path), "--out", str(tmp_path / "o"), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "error: design.parameters: unknown parameter 'bullets.sped'" in err and "Value error" not in err


def test_an_invalid_member_tells_its_cause_without_pydantics_prefix():
    """A member whose scenario a model-level check refuses (the net's side above 200 m)."""
    spec = CampaignSpec.model_validate({
        "name": "wide", "base": {"net": {"knots_per_side": 22}},
        "design": {"kind": "one_at_a_time", "sweeps": {"net.mesh_length": [1.0, 10.0]}},
    })
    with pytest.raises(CampaignError) as caught:
        spec.expand()
    assert "the net's side" in str(caught.value) and "Value error" not in str(caught.value)


def test_cli_member_time_limit_stops_and_records_the_members_over_it(tmp_path, capsys):
    warm_up()
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(tiny_spec().model_dump(mode="json")))
    out = tmp_path / "out"
    code = main(["campaign", str(path), "--out", str(out), "--workers", "2", "--chunk-size", "1", "--quiet",
                 "--member-time-limit", str(MEMBER_TIME_LIMIT)])
    printed = capsys.readouterr()
    assert code == 0, printed
    with open(out / "results.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["status"] for r in rows] == ["failed" if r["engine"] == "ancf" else "succeeded" for r in rows]
    assert all(r["error"].startswith("MemberOverTime: stopped after the member time limit of 3 s")
               for r in rows if r["engine"] == "ancf")
    assert "4 members, 2 succeeded, 2 failed" in printed.out


@pytest.mark.parametrize("extra, message", [
    (["--member-time-limit", "0"], "--member-time-limit: must be a number of seconds above 0"),
    (["--member-time-limit", "5", "--server", "http://127.0.0.1:9"], "--member-time-limit: applies to local runs"),
])
def test_cli_refuses_a_member_time_limit_it_cannot_apply(tmp_path, capsys, extra, message):
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps({"name": "t", "base": TINY_BASE,
                                "design": {"kind": "grid", "parameters": {"bullets.speed": [8.0, 12.0]}}}))
    assert main(["campaign", str(path), "--out", str(tmp_path / "o"), "--quiet", *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_metrics_mapping_is_a_json_cell_in_the_results_csv():
    """The results CSV wrote ``estimated_error`` as Python's repr of a dict (single quotes), which no JSON
    reader parses; it is JSON now, the same mapping the JSON answers carry."""
    import csv
    import io
    import json

    from sim.campaign.results import to_csv

    estimate = {"max_area": 1.5e-4, "effective_period": 4.0e-3, "peak_contact_force": 0.12}
    text = to_csv([{"member": 0, "estimated_error": estimate, "numerical_error": None}])
    (row,) = csv.DictReader(io.StringIO(text))
    assert json.loads(row["estimated_error"]) == estimate and row["numerical_error"] == ""


def test_the_printed_summary_has_a_row_per_group_uncut(tmp_path, capsys):
    """A sampled design with a for_each path: one row per group in the printed sensitivity table (the second
    group's values overwrote the first's), with the group's column; redirected output is not folded to 80
    columns (the capture table's probabilities were cut to "100…")."""
    path = tmp_path / "study.json"
    path.write_text(json.dumps({
        "name": "grouped",
        "base": TINY_BASE,
        "design": {"kind": "monte_carlo", "samples": 4, "seed": 1, "for_each": {"bullets.mass": [0.5, 1.0]},
                   "distributions": {"bullets.speed": {"uniform": {"low": 9.0, "high": 11.0}}}},
    }))
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "standardised regression coefficient" in printed and "…" not in printed
    rows = [line for line in printed.splitlines() if "bullets.speed" in line]
    assert len(rows) == 2, printed
    assert "0.5" in rows[0] and "1.0" in rows[1] and "bullets.mass" in printed
