"""The default scenario against independent implementations (SPEC section 8) and step convergence."""

from pathlib import Path

import numpy as np
import pytest

from sim import simulate
from tests.conftest import FREE_SPACE

REFERENCE_CSV = Path(__file__).resolve().parent / "data" / "baseline-area.csv"
"""Reference area curves of two independent codes (provenance: tests/data/README.md)."""

# SPEC section 8: bands that three independent codes agree on, default Kevlar scenario.
BANDS = {
    "max_area": (99.85, 0.06),
    "deployment_time": (0.865, 0.006),
    "travelling_distance": (4.68, 0.04),
    "effective_period": (0.309, 0.003),
}


@pytest.fixture(scope="module")
def default_result(baseline):
    return simulate(baseline)


@pytest.mark.parametrize("name", list(BANDS))
def test_default_scenario_lands_in_the_reference_bands(default_result, name):
    centre, half_width = BANDS[name]
    value = getattr(default_result.metrics, name)
    assert abs(value - centre) <= half_width, f"{name} = {value:.5g}, band {centre} +- {half_width}"


def test_default_area_curve_follows_the_reference_codes(baseline):
    """In free space, as the reference codes ran, the area curve stays within 0.5 m^2 of the mean of the two
    reference curves over the first expansion (they agree with each other within 0.5 m^2)."""
    lines = [line for line in REFERENCE_CSV.read_text().splitlines() if line and not line.startswith("#")]
    assert lines[0].split(",") == ["time_s", "area_exudyn_m2", "area_mujoco_m2"]
    data = np.loadtxt(lines[1:], delimiter=",")
    result = simulate(baseline.with_overrides(FREE_SPACE))
    times = data[:, 0]
    inside = times <= result.time[-1]
    ours = np.interp(times[inside], result.time, result.area)
    reference = 0.5 * (data[inside, 1] + data[inside, 2])
    assert np.max(np.abs(ours - reference)) < 0.5


def test_halving_the_step_changes_the_metrics_below_the_limits(baseline, default_result):
    finer = simulate(baseline.with_overrides({"numerics.time_step": baseline.numerics.time_step / 2}))
    limits = {"max_area": 0.005, "effective_period": 0.005, "deployment_time": 0.01, "travelling_distance": 0.01}
    for name, limit in limits.items():
        coarse_value = getattr(default_result.metrics, name)
        fine_value = getattr(finer.metrics, name)
        change = abs(coarse_value - fine_value) / abs(fine_value)
        assert change < limit, f"{name}: {coarse_value:.6g} -> {fine_value:.6g} ({change:.2%})"


def test_the_default_run_stops_after_the_first_expansion(default_result):
    m = default_result.metrics
    assert m.peak_found
    assert m.effective_end is not None
    # It ran past the end of the effective period, but not to t_end.
    assert m.effective_end < m.simulated_time < default_result.scenario.numerics.t_end
    assert default_result.area[-1] < m.effective_threshold
