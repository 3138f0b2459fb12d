"""Conservation laws of the mass-spring engine (SPEC section 8)."""

import numpy as np
import pytest

from sim import simulate
from tests.conftest import FREE_SPACE

FULL_RUN = {"numerics.stop_after_first_expansion": False, "numerics.t_end": 1.6}


def momentum(result):
    # In free space the LVLH frame does not rotate, so LVLH momentum is inertial momentum.
    return result.com_velocity * result.metrics.total_mass


@pytest.mark.parametrize("integrator", ["rk4", "verlet"])
def test_momentum_is_conserved_to_round_off_without_external_forces(baseline, integrator):
    scenario = baseline.with_overrides(
        {**FREE_SPACE, **FULL_RUN, "numerics.integrator": integrator, "numerics.time_step": 5e-5}
    )
    result = simulate(scenario)
    p = momentum(result)
    drift = np.max(np.linalg.norm(p - p[0], axis=1)) / np.linalg.norm(p[0])
    # Round-off of ~3e4 steps of pairwise forces: 1e-12 leaves two orders of margin over what is seen.
    assert drift < 1e-12


@pytest.mark.parametrize("segments", [1, 3])
def test_the_reported_mass_times_the_centre_s_velocity_is_the_shot_s_momentum(baseline, segments):
    """Only the bullets move at the shot: the momentum relative to the chaser is 4 m_b v cos(theta) along the
    travelling direction (their sideways parts cancel). An audit's finding: ``total_mass`` was net_mass + 4 m_b,
    4 cable masses more than the knots integrated (SPEC section 4 gives a corner knot its bullet alone), so
    total_mass * com_velocity was 0.1 % off the momentum (and drifted by 1e-2 kg m/s over a capture run)."""
    result = simulate(baseline.with_overrides({**FREE_SPACE, "numerics.t_end": 0.01,
                                               "net.segments_per_cable": segments}))
    bullets = baseline.bullets
    expected = 4 * bullets.mass * bullets.speed * np.cos(np.radians(bullets.shooting_angle))
    assert np.linalg.norm(momentum(result)[0]) == pytest.approx(expected, rel=1e-12)
    assert result.metrics.total_mass < result.metrics.net_mass + 4 * bullets.mass


def undamped_energy_drift(baseline, time_step, integrator="rk4"):
    scenario = baseline.with_overrides(
        {**FREE_SPACE, **FULL_RUN, "net.damping_ratio": 0.0, "numerics.time_step": time_step,
         "numerics.integrator": integrator, "numerics.auto_step": False}
    )
    result = simulate(scenario)
    total = result.energy["kinetic"] + result.energy["elastic"]
    assert np.all(result.energy["dissipated"] == pytest.approx(0.0, abs=1e-9 * total[0]))
    return np.max(np.abs(total - total[0])) / total[0]


def test_undamped_energy_is_conserved_within_the_step_tolerance(baseline):
    """With c = 0 the undamped net rings at its highest modes (omega ~ 1.9e4 rad/s), so the tolerance is set
    by the step: below 0.5 % at dt = 2.5e-5 s, and the drift falls faster than dt^3 when the step halves
    (RK4 is fourth order; tension-only kinks cost some of it)."""
    coarse = undamped_energy_drift(baseline, 5e-5)
    fine = undamped_energy_drift(baseline, 2.5e-5)
    assert fine < 5e-3
    assert coarse / fine > 8.0


def test_damped_energy_balance_closes(baseline):
    """E_kin + E_el + dissipated = E_kin(0) in free space: the accumulated damping work accounts for the loss."""
    result = simulate(baseline.with_overrides({**FREE_SPACE, "numerics.time_step": 5e-5}))
    energy = result.energy
    assert energy["dissipated"][-1] > 0.05 * energy["kinetic"][0]  # the damping did real work
    assert np.all(np.abs(energy["external_work"]) < 1e-12)
    assert result.metrics.energy_balance_error < 1e-3
