"""Sensitivity tables on synthetic models with known answers.

One-at-a-time: for ``O = c I^p`` the dependency between the sweep's ends is exactly
``D = ((I_2/I_1)^p - 1) / ((I_2 - I_1)/I_1)`` and tends to ``p`` as the step shrinks.
Sampled: for a noise-free linear model the standardised regression coefficients are
``b_k std(I_k) / std(O)`` (sample standard deviations) with ``R^2 = 1``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.campaign import CampaignSpec, one_at_a_time_sensitivity, sampled_sensitivity, sensitivity_table
from sim.campaign.results import member_row
from sim.campaign.sensitivity import dependency, standardised_regression

# Exponents p of O = c(material) * speed^p_v * angle^p_a * mass^p_m, per output and material.
EXPONENTS = {
    "kevlar": {"max_area": (0.3, -1.2, 0.5), "deployment_time": (-1.0, 0.25, 0.75)},
    "zylon": {"max_area": (0.1, -0.8, 0.4), "deployment_time": (-0.9, 0.5, 0.6)},
}
SCALE = {"kevlar": 2.0, "zylon": 3.5}
PATHS = ("bullets.speed", "bullets.shooting_angle", "bullets.mass")


def synthetic_rows(spec: CampaignSpec, fail: set[int] = frozenset()) -> list[dict]:
    rows = []
    for m in spec.expand():
        material = m.inputs["net.material"]
        bullets = m.scenario.bullets
        inputs = {"bullets.speed": bullets.speed, "bullets.shooting_angle": bullets.shooting_angle,
                  "bullets.mass": bullets.mass}
        outputs = {}
        for output, exponents in EXPONENTS[material].items():
            value = SCALE[material]
            for path, p in zip(PATHS, exponents, strict=True):
                value *= inputs[path] ** p
            outputs[output] = value
        if m.index in fail:
            outcome = {"status": "failed", "outputs": {}, "error": "SimulationError: blow-up", "wall_time": 0.0}
        else:
            outcome = {"status": "succeeded", "outputs": outputs, "error": None, "wall_time": 0.0}
        rows.append(member_row(m, outcome, spec.varied_paths()))
    return rows


def oat_spec(sweeps: dict) -> CampaignSpec:
    return CampaignSpec.model_validate({
        "name": "synthetic",
        "design": {"kind": "one_at_a_time", "sweeps": sweeps, "for_each": {"net.material": ["kevlar", "zylon"]}},
    })


def test_dependency_of_a_power_law_between_the_sweep_ends_is_exact():
    sweeps = {"bullets.speed": [10, 13, 16, 28], "bullets.shooting_angle": [35, 50, 70], "bullets.mass": [0.4, 2.2]}
    spec = oat_spec(sweeps)
    table = one_at_a_time_sensitivity(spec, synthetic_rows(spec), outputs=("max_area", "deployment_time"))
    assert len(table) == 2 * 3 * 2
    seen = set()
    for row in table:
        k = PATHS.index(row["input"])
        p = EXPONENTS[row["material"]][row["output"]][k]
        i1, i2 = sweeps[row["input"]][0], sweeps[row["input"]][-1]
        expected = ((i2 / i1) ** p - 1.0) / ((i2 - i1) / i1)
        assert row["dependency"] == pytest.approx(expected, rel=1e-12)
        assert (row["input_start"], row["input_end"]) == (i1, i2)
        seen.add((row["material"], row["input"], row["output"]))
    assert len(seen) == 12
    assert {"material", "input", "output", "dependency"} <= set(table[0])


def test_dependency_tends_to_the_exponent_for_small_steps():
    # D = ((1 + h)^p - 1) / h = p + p (p - 1) h / 2 + O(h^2); h = 1e-6 puts D within 1e-6 of p.
    spec = oat_spec({"bullets.speed": [10, 10.00001], "bullets.shooting_angle": [50, 50.00005],
                     "bullets.mass": [1.0, 1.000001]})
    for row in one_at_a_time_sensitivity(spec, synthetic_rows(spec), outputs=("max_area", "deployment_time")):
        p = EXPONENTS[row["material"]][row["output"]][PATHS.index(row["input"])]
        assert row["dependency"] == pytest.approx(p, abs=1e-5)


def test_dependency_formula_and_undefined_cases():
    assert dependency(10.0, 20.0, 4.0, 3.0) == pytest.approx(-0.25)
    # The example: -0.3561 is a 35.61 % fall of the output per 100 % rise of the input.
    assert dependency(1.0, 2.0, 1.0, 1.0 - 0.3561) == pytest.approx(-0.3561)
    assert dependency(0.0, 1.0, 1.0, 2.0) is None
    assert dependency(1.0, 1.0, 1.0, 2.0) is None
    assert dependency(1.0, 2.0, 0.0, 2.0) is None
    assert dependency(1.0, 2.0, 1.0, math.nan) is None


def test_a_failed_sweep_end_gives_no_dependency_and_does_not_disturb_the_others():
    spec = oat_spec({"bullets.speed": [10, 28], "bullets.mass": [0.4, 2.2]})
    # Member 1 is kevlar's speed sweep end.
    table = sensitivity_table(spec, synthetic_rows(spec, fail={1}), outputs=("max_area",))
    by_key = {(r["material"], r["input"]): r["dependency"] for r in table}
    assert by_key[("kevlar", "bullets.speed")] is None
    assert by_key[("kevlar", "bullets.mass")] == pytest.approx(((2.2 / 0.4) ** 0.5 - 1) / (1.8 / 0.4))
    assert by_key[("zylon", "bullets.speed")] == pytest.approx(((2.8) ** 0.1 - 1) / 1.8)


def test_without_for_each_the_base_material_is_reported():
    spec = CampaignSpec.model_validate({
        "name": "one material", "base": {"net": {"material": "zylon"}},
        "design": {"kind": "one_at_a_time", "sweeps": {"bullets.speed": [10, 20]}},
    })
    rows = []
    for m in spec.expand():
        outcome = {"status": "succeeded", "outputs": {"max_area": m.inputs["bullets.speed"] ** 2}}
        rows.append(member_row(m, outcome, spec.varied_paths()))
    (row,) = one_at_a_time_sensitivity(spec, rows, outputs=("max_area",))
    assert row["material"] == "zylon"
    assert row["dependency"] == pytest.approx(3.0)  # ((2)^2 - 1) / 1


def linear_rows(spec: CampaignSpec, coefficients: dict[str, float], offset: float = 5.0) -> list[dict]:
    rows = []
    for m in spec.expand():
        value = offset + sum(b * m.inputs[path] for path, b in coefficients.items())
        outcome = {"status": "succeeded", "outputs": {"max_area": value}}
        rows.append(member_row(m, outcome, spec.varied_paths()))
    return rows


def test_standardised_regression_coefficients_of_a_linear_model():
    spec = CampaignSpec.model_validate({
        "name": "linear",
        "design": {"kind": "monte_carlo", "samples": 300, "seed": 11, "distributions": {
            "bullets.speed": {"uniform": {"low": 10, "high": 28}},
            "bullets.shooting_angle": {"normal": {"mean": 50, "std": 5}},
            "bullets.mass": {"uniform": {"low": 0.4, "high": 2.2}},
        }},
    })
    coefficients = {"bullets.speed": 3.0, "bullets.shooting_angle": -2.0, "bullets.mass": 0.5}
    rows = linear_rows(spec, coefficients)
    table = sampled_sensitivity(spec, rows, outputs=("max_area",))
    assert [r["input"] for r in table] == list(coefficients)
    x = np.array([[r[p] for p in coefficients] for r in rows])
    y = np.array([r["max_area"] for r in rows])
    for k, row in enumerate(table):
        b = list(coefficients.values())[k]
        assert row["src"] == pytest.approx(b * x[:, k].std(ddof=1) / y.std(ddof=1), rel=1e-9)
        assert row["r2"] == pytest.approx(1.0, abs=1e-12)
        assert row["samples"] == 300
        assert row["material"] == "kevlar"
    src = {r["input"]: r["src"] for r in table}
    # Ranking by |SRC|: speed (3 x 5.2 = 15.6) > angle (2 x 5 = 10) > mass (0.5 x 0.52 = 0.26).
    assert abs(src["bullets.speed"]) > abs(src["bullets.shooting_angle"]) > abs(src["bullets.mass"])
    # Spearman follows the sign of each coefficient; for independent inputs it is close to the SRC.
    # (mass's share, SRC 0.014, is below the sampling noise of a rank correlation, 1/sqrt(300) = 0.06).
    for row in table:
        assert row["spearman"] == pytest.approx(row["src"], abs=0.1)
        if abs(row["src"]) > 0.3:
            assert np.sign(row["spearman"]) == np.sign(coefficients[row["input"]])


def test_rank_correlation_of_a_monotonic_model_is_one_and_groups_split_by_material():
    spec = CampaignSpec.model_validate({
        "name": "monotonic",
        "design": {"kind": "latin_hypercube", "samples": 40, "seed": 2,
                   "ranges": {"bullets.speed": [10, 28], "bullets.mass": [0.4, 2.2]},
                   "for_each": {"net.material": ["kevlar", "zylon"]}},
    })
    rows = []
    for m in spec.expand():
        sign = 1.0 if m.inputs["net.material"] == "kevlar" else -1.0
        value = sign * math.exp(m.inputs["bullets.speed"] / 3.0)  # depends on speed only, monotonically
        rows.append(member_row(m, {"status": "succeeded", "outputs": {"max_area": value}}, spec.varied_paths()))
    table = sampled_sensitivity(spec, rows, outputs=("max_area",))
    by_key = {(r["material"], r["input"]): r for r in table}
    assert by_key[("kevlar", "bullets.speed")]["spearman"] == pytest.approx(1.0)
    assert by_key[("zylon", "bullets.speed")]["spearman"] == pytest.approx(-1.0)
    assert abs(by_key[("kevlar", "bullets.mass")]["spearman"]) < 0.5
    assert by_key[("kevlar", "bullets.speed")]["samples"] == 40


def test_regression_needs_more_samples_than_inputs():
    assert standardised_regression(np.ones((2, 2)), np.array([1.0, 2.0])) is None
    src, r2 = standardised_regression(np.array([[1.0, 2.0], [2.0, 2.0], [3.0, 2.0], [4.0, 2.0]]),
                                      np.array([2.0, 4.0, 6.0, 8.0]))
    assert src[0] == pytest.approx(1.0) and math.isnan(src[1]) and r2 == pytest.approx(1.0)


def test_a_path_that_is_sometimes_unset_groups_the_rows_instead_of_entering_the_regression():
    spec = CampaignSpec.model_validate({
        "name": "grid", "design": {"kind": "grid", "parameters": {
            "net.damping_coefficient": [None, 0.01], "bullets.speed": [10, 12, 14, 16, 18]}},
    })
    rows = [member_row(m, {"status": "succeeded", "outputs": {"max_area": 2.0 * m.inputs["bullets.speed"]}},
                       spec.varied_paths()) for m in spec.expand()]
    table = sampled_sensitivity(spec, rows, outputs=("max_area",))
    assert [(r["net.damping_coefficient"], r["input"]) for r in table] == [(None, "bullets.speed"),
                                                                         (0.01, "bullets.speed")]
    assert all(r["src"] == pytest.approx(1.0) and r["samples"] == 5 for r in table)
