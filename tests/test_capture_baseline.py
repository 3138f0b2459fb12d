"""A scenario without a target runs exactly as before the capture code existed.

The stored values were computed with the code of main at df75dc9 (before sim.capture), same machine and
numba; a capture edit that changes one floating-point operation of the net's path changes the last digits.
"""

from sim import Scenario, simulate

BEFORE_CAPTURE = {
    "rk4": (99.85444686307505, 0.861447840426071, 4.656666609312014, 0.31117628973164446, 164.95558737170037),
    "verlet": (99.81522577810033, 0.8613417439738409, 4.656093091508019, 0.31043403437809924, 165.8561461658453),
}


def _figures(result):
    m = result.metrics
    return (m.max_area, m.deployment_time, m.travelling_distance, m.effective_period,
            float(result.energy["kinetic"][-1]))


def test_baseline_without_target_is_bit_identical_rk4():
    assert _figures(simulate(Scenario())) == BEFORE_CAPTURE["rk4"]


def test_baseline_without_target_is_bit_identical_verlet():
    scenario = Scenario().with_overrides({"numerics.integrator": "verlet", "numerics.time_step": 2.5e-5})
    assert _figures(simulate(scenario)) == BEFORE_CAPTURE["verlet"]


def test_no_target_has_no_capture_outcome():
    result = simulate(Scenario().with_overrides({"numerics.t_end": 0.2}))
    assert result.metrics.captured is None and result.target is None
