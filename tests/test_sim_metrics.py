"""Metric extraction on synthetic area curves with known peaks and crossings (SPEC section 7)."""

import numpy as np
import pytest

from sim.metrics import (
    bullet_area,
    bullet_area_rate,
    capture_time,
    deployment_metrics,
    first_expansion_end,
)

DESIGNED = 100.0


def bell(t, peak_time=0.86, peak_area=99.9, width=0.22, floor=1.0):
    """A smooth single-peaked curve, A(t) = floor + (peak - floor) exp(-((t - t_p) / w)^2), and its rate."""
    shape = np.exp(-(((t - peak_time) / width) ** 2))
    area = floor + (peak_area - floor) * shape
    rate = (peak_area - floor) * shape * (-2.0 * (t - peak_time) / width**2)
    return area, rate


def analytic_crossings(level, peak_time=0.86, peak_area=99.9, width=0.22, floor=1.0):
    half = width * np.sqrt(-np.log((level - floor) / (peak_area - floor)))
    return peak_time - half, peak_time + half


def straight_line_com(t, speed=5.4):
    com = np.zeros((t.size, 3))
    com[:, 1] = speed * t
    velocity = np.zeros((t.size, 3))
    velocity[:, 1] = speed
    return com, velocity


@pytest.mark.parametrize("interval", [1e-3, 5e-3])
def test_peak_and_crossings_are_found_between_samples(interval):
    t = np.arange(0.0, 1.3, interval)
    area, rate = bell(t)
    com, velocity = straight_line_com(t)
    m = deployment_metrics(t, area, rate, com, velocity, DESIGNED)
    start, end = analytic_crossings(80.0)
    assert m.max_area == pytest.approx(99.9, abs=1e-5)
    assert m.deployment_time == pytest.approx(0.86, abs=1e-4)  # the peak lies off the sample grid at 5 ms
    assert m.effective_start == pytest.approx(start, abs=1e-6)
    assert m.effective_end == pytest.approx(end, abs=1e-6)
    assert m.effective_period == pytest.approx(end - start, abs=2e-6)
    assert m.travelling_distance == pytest.approx(5.4 * 0.86, abs=1e-3)
    assert m.peak_found


def test_wiggles_below_the_window_do_not_move_the_deployment_time():
    """Cable vibrations put small wiggles on a flat peak; two crests of nearly equal height must not make t_d
    jump between them."""
    t = np.arange(0.0, 1.3, 1e-3)
    area, rate = bell(t)
    omega, amplitude = 2 * np.pi * 60.0, 0.02  # 0.02 m^2 at 60 Hz: a tenth of the 0.2 m^2 window
    area = area + amplitude * np.sin(omega * t)
    rate = rate + amplitude * omega * np.cos(omega * t)
    com, velocity = straight_line_com(t)
    m = deployment_metrics(t, area, rate, com, velocity, DESIGNED)
    assert m.deployment_time == pytest.approx(0.86, abs=3e-3)
    assert m.max_area == pytest.approx(99.9, abs=amplitude + 1e-3)


def test_never_reaching_the_threshold_gives_zero_effective_period():
    t = np.arange(0.0, 1.5, 1e-3)
    area, rate = bell(t, peak_area=70.0)
    com, velocity = straight_line_com(t)
    m = deployment_metrics(t, area, rate, com, velocity, DESIGNED)
    assert m.effective_period == 0.0
    assert m.effective_start is None
    assert m.max_area == pytest.approx(70.0, abs=1e-5)


def test_a_run_still_expanding_reports_no_peak():
    t = np.arange(0.0, 0.5, 1e-3)
    area, rate = bell(t)
    com, velocity = straight_line_com(t)
    m = deployment_metrics(t, area, rate, com, velocity, DESIGNED)
    assert not m.peak_found


def test_first_expansion_ends_below_threshold_or_well_below_the_peak():
    t = np.arange(0.0, 2.0, 1e-3)
    area, _ = bell(t)
    end = first_expansion_end(area, 80.0, 0.5)
    assert t[end] == pytest.approx(analytic_crossings(80.0)[1], abs=1.5e-3)
    low, _ = bell(t, peak_area=60.0)
    end = first_expansion_end(low, 80.0, 0.5)
    assert t[end] == pytest.approx(analytic_crossings(30.0, peak_area=60.0)[1], abs=1.5e-3)
    assert first_expansion_end(area[:800], 80.0, 0.5) is None


def test_bullet_area_and_its_rate():
    # A square of side s spinning and growing: area s^2, rate 2 s s'.
    t = np.linspace(0.0, 1.0, 11)
    side = 1.0 + 3.0 * t
    angle = 0.7 * t
    corners = np.array([[-0.5, 0, -0.5], [0.5, 0, -0.5], [0.5, 0, 0.5], [-0.5, 0, 0.5]])
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.zeros((t.size, 3, 3))
    rotation[:, 0, 0], rotation[:, 0, 2], rotation[:, 2, 0], rotation[:, 2, 2], rotation[:, 1, 1] = c, -s, s, c, 1
    positions = side[:, None, None] * np.einsum("tij,kj->tki", rotation, corners)
    velocity = np.gradient(positions, t, axis=0, edge_order=2)
    assert bullet_area(positions) == pytest.approx(side**2, rel=1e-12)
    # The finite-difference velocities are exact for this quadratic-in-t growth only up to the rotation.
    assert bullet_area_rate(positions, velocity) == pytest.approx(2 * side * 3.0, rel=2e-2)


def test_capture_time_interpolates_the_crossing():
    t = np.arange(0.0, 2.0, 1e-2)
    com, velocity = straight_line_com(t, speed=5.0)
    assert capture_time(t, com, velocity, np.array([0.0, 1.0, 0.0]), 4.321) == pytest.approx(4.321 / 5.0, abs=1e-9)
    assert capture_time(t, com, velocity, np.array([0.0, 1.0, 0.0]), 50.0) is None


@pytest.mark.parametrize("batched", [False, True])
def test_a_non_finite_metric_is_a_failed_run_not_a_result(monkeypatch, batched):
    """A NaN metric went out as a result: stored as ``NaN`` in the metrics JSON, which PostgreSQL refuses (the
    job then retried until given up, as if its worker had died) and which an HTTP answer cannot encode. No
    finite scenario is known to give one; a defect that did would now fail the run, naming the metric."""
    from dataclasses import replace

    import sim.driver
    from sim import Scenario, SimulationError, simulate, simulate_batch

    real = sim.driver.deployment_metrics
    monkeypatch.setattr(sim.driver, "deployment_metrics", lambda *a, **k: replace(real(*a, **k), max_area=np.nan))
    scenario = Scenario().with_overrides({"net.knots_per_side": 3, "numerics.t_end": 0.1,
                                          "numerics.output_interval": 0.01, "numerics.snapshot_count": 2})
    if batched:
        outcome = simulate_batch([scenario])[0]
        assert isinstance(outcome, SimulationError)
        message = str(outcome)
    else:
        with pytest.raises(SimulationError) as raised:
            simulate(scenario)
        message = str(raised.value)
    assert "non-finite max_area" in message
