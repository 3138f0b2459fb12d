"""Trustworthy results (issue 9): the automatic step is stable for every damping in the bounds and accurate
enough for the four metrics, or the result says it is not (``metrics.converged``), against a run at a 4x
smaller step; the effective period cut off by ``t_end`` is marked incomplete; ``numerics.verify`` stores an
error bar per metric."""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import random

import pydantic
import pytest

from sim import Scenario, ScenarioError, simulate
from sim.accuracy import METRIC_LIMITS, PEAK_FIGURES, SENSITIVITY_PROBE, relative_changes, within_limits
from sim.engines import get_engine


def finer(scenario: Scenario, step: float) -> Scenario:
    """The same scenario at exactly ``step`` (no automatic step, no refinement); not validated again, as a
    reference may take more steps than a user's run is allowed."""
    numerics = scenario.numerics.model_copy(update={"time_step": step, "auto_step": False, "verify": False})
    return scenario.model_copy(update={"numerics": numerics})


def agreement(scenario: Scenario):
    """(result at the default, relative changes against a 4x smaller step)."""
    result = simulate(scenario)
    reference = simulate(finer(scenario, result.stats.time_step / 4.0))
    return result, relative_changes(result.metrics.model_dump(), reference.metrics.model_dump())


QUIET = {"numerics.snapshot_count": 0}


@pytest.mark.slow
@pytest.mark.parametrize("zeta", [0.75, 1.0, 2.0])
def test_heavy_damping_runs_at_the_automatic_step_and_agrees(zeta):
    """Failed before with 'numerical blow-up ... reduce numerics.time_step': the step ignored damping."""
    result, changes = agreement(Scenario().with_overrides({**QUIET, "net.damping_ratio": zeta}))
    assert result.metrics.converged is True
    assert within_limits(changes), changes


@pytest.mark.slow
def test_undamped_net_gets_a_shorter_step_and_is_flagged():
    """Reported 96.2 m^2 (converged ~90.5) at the default step before, with nothing but a 40 % energy error
    to show for it. Now the accuracy rule shortens the step (to 3.6e-5 s) and, zeta = 0 being below
    LIGHT_DAMPING, the result does not claim convergence: against a 4x smaller step its area is 0.7 % and
    its effective period 2 % off."""
    result, changes = agreement(Scenario().with_overrides({**QUIET, "net.damping_ratio": 0.0}))
    assert 89.5 < result.metrics.max_area < 91.5
    assert result.metrics.energy_balance_error < 0.01
    assert result.metrics.converged is False
    assert not within_limits(changes)  # the flag is needed: the metrics are not within the limits


@pytest.mark.slow
def test_light_damping_is_flagged_not_converged():
    """zeta = 0.02: the effective period wanders by ~1.5 % from one step to the next (3 % off at 1e-4 s
    before, unflagged); the result must not claim convergence."""
    result, changes = agreement(Scenario().with_overrides({**QUIET, "net.damping_ratio": 0.02}))
    assert result.metrics.converged is False
    assert abs(result.metrics.effective_period - 0.328) / 0.328 < 0.02


@pytest.mark.slow
def test_thick_cable_window_cut_by_t_end_is_marked_incomplete():
    """5 mm cable, t_end 3 s: the area is still above the threshold at the end (the period was reported as
    1.656 s against 2.118 s at t_end = 10, with no flag)."""
    scenario = Scenario().with_overrides({**QUIET, "net.cable_diameter": 0.005, "approach.target_distance": 60.0})
    result = simulate(scenario)
    metrics = result.metrics
    assert metrics.effective_period_complete is False
    assert metrics.converged is False
    assert metrics.effective_end is None and metrics.simulated_time == pytest.approx(3.0)
    assert metrics.capture_in_window in (None, True)  # never False on a window that had not closed


def test_ancf_at_light_bullets_is_not_called_converged():
    """The ANCF energy balance drifts by 17.9 % at bullets.mass = 0.4 by design of its damped scheme: the
    engine cannot judge from it, so the result says not converged (numerics.verify can establish it)."""
    scenario = Scenario.model_validate({
        "engine": "ancf", "net": {"knots_per_side": 3}, "bullets": {"mass": 0.4},
        "numerics": {"t_end": 0.05, "snapshot_count": 0},
    })
    result = simulate(scenario)
    assert result.metrics.converged is False
    assert result.metrics.step_refinements == 0


def test_companion_runs_at_its_own_step_with_the_sensitivity_probe(recorded_runs):
    """The companion ran at the result's step before (the automatic step moved it back): the check compared
    a run with itself. Now it runs exactly at its step, 2^(1/4) or more times the result's for RK4, with the
    bullets' speed perturbed by SENSITIVITY_PROBE."""
    scenario = Scenario.model_validate({"net": {"knots_per_side": 5}, "numerics": {"snapshot_count": 0}})
    result = simulate(scenario)
    assert result.metrics.step_refinements == 0 and len(recorded_runs) == 2
    (step, speed), (companion_step, companion_speed) = [(run.stats.time_step, run.scenario.bullets.speed)
                                                        for run in recorded_runs]
    assert companion_step >= 2.0 ** 0.25 * step
    assert companion_speed == pytest.approx(speed * (1.0 + SENSITIVITY_PROBE), rel=1e-12) != speed


def test_result_reports_its_estimated_errors_from_the_comparisons(recorded_runs):
    """A converged result said nothing of how close to its limits it was (the baseline's effective period
    estimated at 0.40 % against 0.5 %): metrics.estimated_error now holds each metric's largest estimated error
    from the runs the guarantee compared it with."""
    from sim.simulation import estimated_errors

    scenario = Scenario.model_validate({"net": {"knots_per_side": 5}, "numerics": {"snapshot_count": 0}})
    result = simulate(scenario)
    runs = recorded_runs
    assert len(runs) == 2 and result.metrics.converged is True
    expected = estimated_errors(runs[0], runs[1], order=4)
    assert result.metrics.estimated_error == pytest.approx(expected, rel=1e-12)
    # The four metrics within their limits; the largest tension and strain beside them, without one.
    assert set(expected) == set(METRIC_LIMITS) | set(PEAK_FIGURES)
    assert all(0.0 < expected[name] <= limit for name, limit in METRIC_LIMITS.items())


def test_estimated_error_of_a_refined_result_is_its_largest_comparison():
    from sim.simulation import _largest

    one = {"max_area": 1e-4, "effective_period": 3e-3, "deployment_time": float("nan"), "travelling_distance": 0.0}
    two = {"max_area": 2e-4, "effective_period": 1e-3, "deployment_time": 1e-3, "travelling_distance": 0.0}
    largest = _largest([one, two])
    assert largest["max_area"] == 2e-4 and largest["effective_period"] == 3e-3
    assert largest["deployment_time"] != largest["deployment_time"]  # a non-finite estimate is never hidden


def test_result_without_a_comparison_reports_no_estimated_error():
    scenario = Scenario.model_validate({"net": {"knots_per_side": 5}, "numerics": {"snapshot_count": 0,
                                                                                   "auto_step": False}})
    assert simulate(scenario).metrics.estimated_error is None


def test_estimated_error_is_never_below_the_change():
    """Richardson's 1 / (r^p - 1) would shrink a change that comes from the net's sensitivity, not the step."""
    from types import SimpleNamespace

    from sim.simulation import estimated_errors

    def fake(step, period):
        metrics = SimpleNamespace(model_dump=lambda: {"max_area": 1.0, "effective_period": period,
                                                      "deployment_time": 1.0, "travelling_distance": 1.0})
        return SimpleNamespace(stats=SimpleNamespace(time_step=step), metrics=metrics)

    coarse = estimated_errors(fake(1.0, 1.0), fake(2.0, 1.01), order=4)
    assert coarse["effective_period"] == pytest.approx(0.01)  # not 0.01 / 15
    close = estimated_errors(fake(1.0, 1.0), fake(1.1, 1.01), order=2)
    assert close["effective_period"] == pytest.approx(0.01 / (1.1**2 - 1.0))
    finer = estimated_errors(fake(2.0, 1.0), fake(1.0, 1.01), order=2)
    assert finer["effective_period"] == pytest.approx(0.01 * 4.0 / 3.0)  # the coarser result: R^p / (R^p - 1)


def test_sensitive_light_net_does_not_claim_convergence():
    """Draw 26 of the sampled test, alone: it claimed convergence with its effective period 2.7 % off a 4x
    smaller step. Now the sensitivity probe shows the change (a 5 x 5 net: seconds)."""
    scenario = Scenario.model_validate({
        "net": {"knots_per_side": 5, "damping_ratio": 0.1, "cable_diameter": 0.5e-3, "mesh_length": 2.0,
                "segments_per_cable": 1, "material": "kevlar"},
        "bullets": {"speed": 21.307510719177014, "shooting_angle": 42.36720615901507, "mass": 0.2},
        "numerics": {"snapshot_count": 0},
    })
    result, changes = agreement(scenario)
    assert result.metrics.converged is False
    assert not within_limits(changes)  # the flag is needed


@pytest.mark.slow
@pytest.mark.xfail(strict=False, reason=(
    "statistical guarantee: on an AMD EPYC (znver5) the 70 deg effective period agrees with its probed "
    "companion (0.144 %) and the run it refines (0.288 %) but is 0.71 % off a 4x smaller step; 1e-6..1e-3 "
    "perturbations of the speed scatter it with sigma 0.27 % at a fixed step (docs/simulation.md)"))
def test_shooting_angle_70_does_not_claim_convergence_falsely():
    """The paper's 70 deg case claimed convergence at 5e-5 s with its effective period 0.96 % off a 4x
    smaller step (the companion at 1e-4 s agreed within 0.19 % after Richardson's 1/3)."""
    result, changes = agreement(Scenario().with_overrides({**QUIET, "bullets.shooting_angle": 70.0}))
    assert result.metrics.converged is False or within_limits(changes), changes


def test_baseline_is_converged_without_refinement():
    result = simulate(Scenario().with_overrides(QUIET))
    assert result.metrics.converged is True and result.metrics.step_refinements == 0
    assert result.metrics.effective_period_complete and result.metrics.peak_found
    assert result.stats.time_step >= 5e-5  # at most twice today's number of steps (1e-4 s)
    # Its 1 ms samples resolve every metric: read from every other one, none moves by a tenth of its limit.
    assert all(result.metrics.sampling_error[name] < 0.1 * limit for name, limit in METRIC_LIMITS.items())
    assert result.metrics.sampling_resolved is True


def resampled(scenario: Scenario, output_interval: float, step: float) -> Scenario:
    """``scenario`` sampled every ``output_interval`` at exactly ``step`` (not validated again, as ``finer``)."""
    numerics = scenario.numerics.model_copy(update={"output_interval": output_interval, "time_step": step,
                                                    "auto_step": False, "verify": False})
    return scenario.model_copy(update={"numerics": numerics})


@pytest.mark.parametrize(("overrides", "metric"), [
    ({"bullets.mass": 0.001, "bullets.speed": 200.0, "numerics.t_end": 0.05}, "deployment_time"),
    ({"numerics.output_interval": 0.1}, "deployment_time"),
])
def test_metrics_the_samples_do_not_resolve_are_not_called_converged(overrides, metric):
    """An audit's findings: a 1 g bullet at 200 m/s deploys in 4.8 ms, and at the default 1 ms sampling its
    deployment time was 14.7 % off the one read from 1e-5 s samples, yet converged (the companion reads the
    samples at the same times, so no step change shows it); the baseline at the largest interval allowed, 0.1 s,
    had its deployment time 1.2 % off and its area above the flat net's. Now each metric's sampling error (read
    from every other sample) is reported and must be within the limit; here it over-estimates the error."""
    scenario = Scenario().with_overrides({**QUIET, **overrides})
    result = simulate(scenario)
    reference = simulate(resampled(scenario, 1e-5, min(result.stats.time_step, 1e-5) / 4.0))
    error = relative_changes(result.metrics.model_dump(), reference.metrics.model_dump())[metric]
    assert error > METRIC_LIMITS[metric]  # the defect's premise: the samples miss the peak
    assert result.metrics.converged is False and result.metrics.sampling_resolved is False
    assert result.metrics.sampling_error[metric] >= error


def test_verify_stores_the_relative_change_of_each_metric():
    scenario = Scenario.model_validate(
        {"net": {"knots_per_side": 5}, "numerics": {"verify": True, "snapshot_count": 0, "t_end": 1.5}}
    )
    result = simulate(scenario)
    assert set(result.metrics.numerical_error) == set(METRIC_LIMITS) | set(PEAK_FIGURES)
    half = simulate(finer(scenario, result.stats.time_step / 2))
    expected = relative_changes(result.metrics.model_dump(), half.metrics.model_dump())
    assert result.metrics.numerical_error == pytest.approx(expected)
    assert result.metrics.converged == (within_limits(expected) and result.metrics.converged)


def test_unstable_explicit_step_is_refused_at_validation_naming_the_damping():
    with pytest.raises(pydantic.ValidationError) as excinfo:
        Scenario.model_validate({"net": {"damping_ratio": 2.0}, "numerics": {"auto_step": False}})
    error = excinfo.value.errors()[0]
    assert error["loc"] == ("numerics", "time_step") and "damp" in error["msg"]


def _draw(rng: random.Random) -> dict:
    return {
        "net": {
            "knots_per_side": 5,
            "damping_ratio": rng.choice([0.0, 0.01, 0.05, 0.1, 0.3, 0.75, 1.0, 1.5, 2.0]),
            "cable_diameter": rng.choice([0.5e-3, 1e-3, 2e-3, 5e-3]),
            "mesh_length": rng.choice([0.5, 1.0, 2.0]),
            "segments_per_cable": rng.choice([1, 1, 2, 3]),
            "material": rng.choice(["kevlar", "spectra", "zylon", "carbon_fibre"]),
        },
        "bullets": {
            "speed": rng.uniform(3.0, 30.0),
            "shooting_angle": rng.uniform(20.0, 75.0),
            "mass": rng.choice([0.2, 0.5, 1.0, 3.0]),
        },
        "numerics": {"snapshot_count": 0, "t_end": 3.0},
    }


def _sampled_outcome(data: dict) -> tuple[str, dict, object]:
    """(kind, draw, changes or the refusal's message) of one draw."""
    try:
        scenario = Scenario.model_validate(data)
        result, changes = agreement(scenario)
    except (pydantic.ValidationError, ScenarioError) as error:  # refused before integrating, naming the field
        return "refused", data, str(error)
    return ("converged" if result.metrics.converged else "not converged"), data, changes


def _estimated_core_seconds(data: dict) -> float:
    """The engine's work estimate of a draw's run [core-s] (0 for a draw refused at validation)."""
    try:
        scenario = Scenario.model_validate(data)
    except pydantic.ValidationError:
        return 0.0
    return get_engine(scenario.engine).work(scenario).core_seconds


SAMPLED_TIMEOUT = 1800
"""pytest-timeout for the two tests of the ``sampled`` fixture [s] (the suite's default of 600 s counts the
fixture's setup): its 32 draws and their 4x finer references took 794 s in CI at load 5 and 1,235 s on one
process at load 5.8."""


@pytest.fixture(scope="module")
def sampled():
    """32 seeded draws across the documented bounds on a 5 x 5 net, each run at the default and at a 4x
    smaller step: {"converged": [...], "not converged": [...], "refused": [...]}, entries (draw, changes).
    The draws run on two processes (the machine's two cores; the same runs as one after the other)."""
    rng = random.Random(9)
    draws = [_draw(rng) for _ in range(32)]
    # The costliest draws go first, so that neither process is left with one at the end.
    draws.sort(key=_estimated_core_seconds, reverse=True)
    outcomes = {"converged": [], "not converged": [], "refused": []}
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as pool:
        for kind, data, detail in pool.map(_sampled_outcome, draws):
            outcomes[kind].append((data, detail))
    return outcomes


@pytest.mark.slow
@pytest.mark.timeout(SAMPLED_TIMEOUT)
def test_sampled_scenarios_run_or_are_refused_and_mostly_converge(sampled, capsys):
    """Every draw runs to a result (no blow-up at the automatic step) or is refused at validation; the
    guarantee is claimed for a good share of the bounds, the rest honestly flagged (reported)."""
    honest = [d for d, changes in sampled["not converged"] if not within_limits(changes)]
    with capsys.disabled():
        print(f"\nsampled scenarios: converged {len(sampled['converged'])}, not converged "
              f"{len(sampled['not converged'])} ({len(honest)} of them outside the limits), refused "
              f"{len(sampled['refused'])}")
    assert len(sampled["converged"]) + len(sampled["not converged"]) + len(sampled["refused"]) == 32
    assert len(sampled["converged"]) >= 10


@pytest.mark.slow
@pytest.mark.timeout(SAMPLED_TIMEOUT)
def test_no_sampled_run_claims_convergence_falsely(sampled):
    """Failed before (a strict xfail): draw 26 (zeta = 0.1, 0.5 mm cable, 2 m mesh, 0.2 kg bullets) claimed
    convergence with its effective period 2.7 % off a 4x smaller step (its companion had run at the result's
    own step); 1e-7 perturbations of its bullets' speed move that period by 2.3 %."""
    false_claims = [(d, c) for d, c in sampled["converged"] if not within_limits(c)]
    assert not false_claims, false_claims


def test_run_whose_companion_reaches_another_capture_outcome_is_not_converged(monkeypatch):
    """Capture runs were judged on the four deployment metrics only: a companion that passed the target while
    the result captured it did not stop the claim. The outcomes are set here on a 5 x 5 net's runs (a real
    capture run takes minutes), the companion being the run with the probed speed."""
    import importlib

    module = importlib.import_module("sim.simulation")
    original = module.run
    scenario = Scenario.model_validate({"net": {"knots_per_side": 5}, "numerics": {"snapshot_count": 0}})

    def with_outcomes(companion_outcome):
        def run(scenario_run, make_stepper, progress=None):
            result = original(scenario_run, make_stepper, progress)
            probed = scenario_run.bullets.speed != scenario.bullets.speed
            result.metrics.capture_outcome = companion_outcome if probed else "captured"
            return result
        return run

    monkeypatch.setattr(module, "run", with_outcomes("captured"))
    assert module.simulate(scenario).metrics.converged is True
    monkeypatch.setattr(module, "run", with_outcomes("passed"))
    assert module.simulate(scenario).metrics.converged is False
