"""Campaign designs expand to exactly the members they should, reproducibly, and are checked before they run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from sim.campaign import CampaignError, CampaignLimits, CampaignSpec, Member, load_spec

ROOT = Path(__file__).resolve().parents[1]


def spec(design: dict, base: dict | None = None) -> CampaignSpec:
    return CampaignSpec.model_validate({"name": "t", "base": base or {}, "design": design})


# ----------------------------------------------------------------------------------------------- grid


def test_grid_is_the_full_factorial_in_listed_order():
    s = spec({"kind": "grid", "parameters": {"bullets.speed": [10, 20, 30], "net.material": ["kevlar", "zylon"]}})
    members = s.expand()
    assert s.member_count() == len(members) == 6
    assert [m.index for m in members] == list(range(6))
    assert [m.overrides for m in members] == [
        {"bullets.speed": v, "net.material": mat} for v in (10, 20, 30) for mat in ("kevlar", "zylon")
    ]
    assert members[3].inputs == {"bullets.speed": 20.0, "net.material": "zylon"}
    assert members[3].scenario.bullets.speed == 20.0
    assert members[3].scenario.net.material.name == "zylon"
    assert all(m.sweep is None and m.group == {} for m in members)


# ------------------------------------------------------------------------------------------ one at a time


def test_paper_study_expands_to_four_materials_times_three_sweeps():
    s = load_spec(str(ROOT / "examples" / "paper-study.json"))
    members = s.expand()
    speeds = [10, 13, 16, 19, 22, 25, 28]
    angles = [35, 40, 45, 50, 55, 60, 65, 70]
    masses = [0.4, 0.7, 1.0, 1.3, 1.6, 1.9, 2.2]
    materials = ["spectra", "kevlar", "zylon", "carbon_fibre"]
    assert len(members) == s.member_count() == 4 * (7 + 8 + 7) == 88
    assert s.varied_paths() == ["net.material", "bullets.speed", "bullets.shooting_angle", "bullets.mass"]
    k = 0
    for material in materials:
        for path, values, others in (
            ("bullets.speed", speeds, {"bullets.shooting_angle": 55.0, "bullets.mass": 1.0}),
            ("bullets.shooting_angle", angles, {"bullets.speed": 10.0, "bullets.mass": 1.0}),
            ("bullets.mass", masses, {"bullets.speed": 10.0, "bullets.shooting_angle": 55.0}),
        ):
            for value in values:
                m = members[k]
                assert m.index == k
                assert m.sweep == path
                assert m.group == {"net.material": material}
                assert m.overrides == {"net.material": material, path: value}
                assert m.inputs == {"net.material": material, path: float(value), **others}
                assert m.scenario.net.material.name == material
                k += 1
    # Everything not varied stays at the base.
    assert all(m.scenario.net.knots_per_side == 11 and m.scenario.engine == "mass_spring" for m in members)


def test_one_at_a_time_without_for_each_and_sweep_needs_two_values():
    s = spec({"kind": "one_at_a_time", "sweeps": {"bullets.speed": [10, 12], "bullets.mass": [1, 2, 3]}})
    assert len(s.expand()) == 5
    with pytest.raises(ValidationError, match="at least 2"):
        spec({"kind": "one_at_a_time", "sweeps": {"bullets.speed": [10]}})
    with pytest.raises(ValidationError, match="both in sweeps and in for_each"):
        spec({"kind": "one_at_a_time", "sweeps": {"bullets.speed": [10, 12]}, "for_each": {"bullets.speed": [1]}})


# ------------------------------------------------------------------------------------------- Monte Carlo


MC = {
    "kind": "monte_carlo",
    "samples": 400,
    "seed": 7,
    "distributions": {
        "bullets.speed": {"normal": {"mean": 20.0, "std": 2.0}},
        "bullets.shooting_angle": {"uniform": {"low": 40.0, "high": 60.0}},
        "bullets.mass": {"truncated_normal": {"mean": 1.0, "std": 0.5, "low": 0.8, "high": 1.5}},
    },
}


def test_monte_carlo_draws_are_reproducible_from_the_seed():
    first = spec(MC).expand()
    again = spec(MC).expand()
    other = spec({**MC, "seed": 8}).expand()
    assert len(first) == 400
    assert [m.overrides for m in first] == [m.overrides for m in again]
    assert [m.overrides for m in first] != [m.overrides for m in other]
    # The documented generator: PCG64 seeded with the seed, paths drawn in listed order.
    rng = np.random.default_rng(7)
    speeds = rng.normal(20.0, 2.0, 400)
    angles = rng.uniform(40.0, 60.0, 400)
    assert [m.overrides["bullets.speed"] for m in first] == pytest.approx(speeds.tolist(), abs=0)
    assert [m.overrides["bullets.shooting_angle"] for m in first] == pytest.approx(angles.tolist(), abs=0)


def test_monte_carlo_distributions_have_the_asked_moments_and_bounds():
    members = spec({**MC, "samples": 4000}).expand()
    speed = np.array([m.inputs["bullets.speed"] for m in members])
    angle = np.array([m.inputs["bullets.shooting_angle"] for m in members])
    mass = np.array([m.inputs["bullets.mass"] for m in members])
    # Standard errors for n = 4000: mean 2/sqrt(n) = 0.032, std about 0.022; 5 sigma bands.
    assert speed.mean() == pytest.approx(20.0, abs=0.16)
    assert speed.std() == pytest.approx(2.0, abs=0.12)
    assert angle.min() >= 40.0 and angle.max() < 60.0
    assert angle.mean() == pytest.approx(50.0, abs=5 * 20 / math.sqrt(12 * 4000))
    assert mass.min() >= 0.8 and mass.max() <= 1.5


def test_monte_carlo_repeats_the_same_samples_for_each_group_and_rounds_integer_fields():
    design = {
        "kind": "monte_carlo",
        "samples": 5,
        "seed": 1,
        "distributions": {"net.knots_per_side": {"uniform": {"low": 3, "high": 6}}},
        "for_each": {"net.material": ["kevlar", "zylon"]},
    }
    members = spec(design).expand()
    assert len(members) == 10
    knots = [m.overrides["net.knots_per_side"] for m in members]
    assert all(isinstance(k, int) and 3 <= k <= 6 for k in knots)
    assert knots[:5] == knots[5:]
    assert [m.group["net.material"] for m in members] == ["kevlar"] * 5 + ["zylon"] * 5


def test_distributions_are_checked():
    with pytest.raises(ValidationError, match="exactly one distribution"):
        two = {"normal": {"mean": 1, "std": 1}, "uniform": {"low": 0, "high": 1}}
        spec({**MC, "distributions": {"bullets.speed": two}})
    with pytest.raises(ValidationError, match="high"):
        spec({**MC, "distributions": {"bullets.speed": {"uniform": {"low": 5, "high": 1}}}})
    with pytest.raises(ValidationError, match="greater than 0"):
        spec({**MC, "distributions": {"bullets.speed": {"normal": {"mean": 5, "std": 0}}}})
    with pytest.raises(ValidationError, match="cannot be sampled"):
        spec({**MC, "distributions": {"engine": {"uniform": {"low": 0, "high": 1}}}})


# ------------------------------------------------------------------------------------------ Latin hypercube


LHS = {
    "kind": "latin_hypercube",
    "samples": 50,
    "seed": 3,
    "ranges": {"bullets.speed": [10.0, 28.0], "bullets.shooting_angle": [35.0, 70.0], "bullets.mass": [0.4, 2.2]},
}


def test_latin_hypercube_puts_one_point_in_every_stratum_of_every_range():
    members = spec(LHS).expand()
    assert len(members) == 50
    for path, (low, high) in LHS["ranges"].items():
        values = np.array([m.overrides[path] for m in members])
        assert values.min() >= low and values.max() <= high
        strata = np.floor((values - low) / (high - low) * 50).astype(int)
        assert sorted(strata.tolist()) == list(range(50))


def test_latin_hypercube_is_reproducible_from_the_seed():
    from scipy.stats import qmc

    members = spec(LHS).expand()
    assert [m.overrides for m in members] == [m.overrides for m in spec(LHS).expand()]
    assert [m.overrides for m in members] != [m.overrides for m in spec({**LHS, "seed": 4}).expand()]
    unit = qmc.LatinHypercube(d=3, rng=np.random.default_rng(3)).random(50)
    assert [m.overrides["bullets.speed"] for m in members] == pytest.approx((10 + 18 * unit[:, 0]).tolist())


def test_latin_hypercube_ranges_are_checked():
    with pytest.raises(ValidationError, match="must be above low"):
        spec({**LHS, "ranges": {"bullets.speed": [20.0, 10.0]}})


# ------------------------------------------------------------------------------------ validation and limits


def test_unknown_path_is_named():
    with pytest.raises(ValidationError, match="bullets.sped"):
        spec({"kind": "grid", "parameters": {"bullets.sped": [1, 2]}})
    with pytest.raises(ValidationError, match="unknown parameter 'nett.material'"):
        spec({"kind": "one_at_a_time", "sweeps": {"bullets.speed": [1, 2]}, "for_each": {"nett.material": ["x"]}})


def test_unknown_design_kind_is_rejected():
    with pytest.raises(ValidationError, match="kind"):
        spec({"kind": "sobol", "samples": 3})


def test_an_invalid_member_names_the_member_and_the_field():
    s = spec({"kind": "one_at_a_time", "sweeps": {"bullets.speed": [10, 250]}})
    with pytest.raises(CampaignError) as caught:
        s.expand()
    error = caught.value
    assert error.member == 1
    assert error.field == "design.sweeps.bullets.speed[1]"
    assert "bullets.speed" in str(error) and "200" in str(error)

    s = spec({"kind": "grid", "parameters": {"net.material": ["kevlar", "unobtainium"]}})
    with pytest.raises(CampaignError) as caught:
        s.expand()
    assert caught.value.field == "design.parameters.net.material[1]"
    assert "unobtainium" in str(caught.value) and "zylon" in str(caught.value)


def test_member_count_limit_is_checked_before_expanding():
    s = spec({"kind": "grid", "parameters": {"bullets.speed": list(range(1, 101)), "bullets.mass": list(range(1, 101)),
                                             "bullets.shooting_angle": list(range(1, 90))}})
    assert s.member_count() == 100 * 100 * 89
    with pytest.raises(CampaignError, match="890000 members, above the limit of 20000") as caught:
        s.expand()
    assert caught.value.field == "design"
    with pytest.raises(CampaignError, match="above the limit of 10"):
        spec({**MC, "samples": 11}).expand(CampaignLimits(max_members=10))


def test_total_work_limit_counts_node_steps():
    s = spec({"kind": "grid", "parameters": {"bullets.speed": [10, 20, 30]}})
    work = sum(m.scenario.node_steps() for m in s.expand())
    step = s.expand()[0].scenario.work().time_step  # the automatic step (7.1e-5 s for the baseline net)
    assert work == pytest.approx(3 * 121 * 3.0 / step)
    with pytest.raises(CampaignError, match="node-steps"):
        s.expand(CampaignLimits(max_node_steps=work * 0.99))
    assert len(s.expand(CampaignLimits(max_node_steps=work))) == 3


def test_members_round_trip_through_json():
    for m in spec(MC).expand()[:5]:
        again = Member.from_dict(json.loads(json.dumps(m.to_dict())))
        assert again == m


@pytest.mark.parametrize(("design", "field", "words"), [
    ({**MC, "samples": "5"}, "samples", "must be an integer, not a string ('5')"),
    ({**MC, "distributions": {"bullets.speed": {"normal": {"mean": "10", "std": 1}}}},
     "distributions.bullets.speed.normal.mean", "must be a number, not a string ('10')"),
    ({**MC, "distributions": {"bullets.speed": {"uniform": {"low": True, "high": 20}}}},
     "distributions.bullets.speed.uniform.low", "must be a number, not true"),
    ({**LHS, "ranges": {"bullets.speed": [True, 20.0]}}, "ranges", "the ends of a range must be numbers"),
])
def test_a_designs_numbers_are_numbers(design, field, words):
    """As a scenario's (tests/test_sim_scenario.py): pydantic's lax mode read a string as its number and ``true``
    as 1, against the OpenAPI document's number (the fuzzer found it in the scenario's sections)."""
    with pytest.raises(ValidationError) as caught:
        spec(design)
    (item,) = caught.value.errors()
    assert ".".join(str(part) for part in item["loc"]).endswith(field) and words in item["msg"], item
