"""System-level checks of the ANCF engine: conservation laws and convergence (SPEC section 8).

Small nets (3 x 3 and 5 x 5 knots, the default cable) keep these fast; agreement with the mass-spring
engine on the paper's net is in ``test_ancf_agreement.py``.
"""

import numpy as np
import pytest
from pydantic import ValidationError

from sim.ancf.engine import UNDAMPED_LONGEST_STEP, AncfStepper
from sim.driver import run
from sim.scenario import Scenario
from sim.simulation import simulate

FREE_SPACE = {"perturbations.gravity": False, "perturbations.drag": False, "perturbations.srp": False}


def ancf(**overrides):
    return Scenario(engine="ancf").with_overrides({k.replace("__", "."): v for k, v in overrides.items()})


def test_momentum_is_conserved_in_free_space():
    """No external force: the consistent-mass momentum ``u^T M q'`` is constant. Every Newton update keeps
    it exactly (internal forces are translation invariant, the matrix's mass part exact), so only
    round-off remains: 1e-10 of the centre-of-mass speed (~5 m/s)."""
    scenario = ancf(**{k.replace(".", "__"): v for k, v in FREE_SPACE.items()}, net__knots_per_side=3,
                    numerics__t_end=0.1, numerics__stop_after_first_expansion=False)
    result = simulate(scenario)
    velocity = result.com_velocity
    drift = np.max(np.linalg.norm(velocity - velocity[0], axis=1))
    assert drift < 1e-10 * np.linalg.norm(velocity[0])
    # The cables did work on the bullets meanwhile (the test is not trivial).
    assert result.metrics.peak_tension > 1.0


def test_energy_is_conserved_without_damping():
    """c = 0, rho_inf = 1 (the trapezoidal rule, no numerical dissipation), free space, 3 x 3 net, 0.1 s
    with steps of 1e-5 s: kinetic + elastic energy stays within 1e-3 of the initial kinetic energy (the
    trapezoidal rule is exact for energy in linear systems; the error here comes from the cables snapping
    taut within a step)."""
    scenario = ancf(**{k.replace(".", "__"): v for k, v in FREE_SPACE.items()}, net__knots_per_side=3,
                    net__damping_coefficient=0.0, ancf__spectral_radius=1.0, numerics__time_step=1e-5,
                    numerics__t_end=0.1, numerics__stop_after_first_expansion=False)
    result = simulate(scenario)
    energy = result.energy
    total = energy["kinetic"] + energy["elastic"]
    assert np.all(energy["dissipated"] == 0.0)
    assert np.max(np.abs(total - total[0])) < 1e-3 * energy["kinetic"][0]
    assert energy["elastic"].max() > 0.0 or result.metrics.peak_tension > 1.0


def _metrics(scenario):
    m = simulate(scenario).metrics
    return np.array([m.max_area, m.deployment_time, m.travelling_distance, m.effective_period])


# SPEC section 8: area and effective period within 0.5 %, deployment time and distance within 1 %.
CONVERGENCE_BANDS = np.array([0.005, 0.01, 0.01, 0.005])


def test_convergence_in_the_time_step():
    """The engine's default step (``ancf.max_time_step``, 5e-5 s) against half of it."""
    coarse = _metrics(ancf(net__knots_per_side=5))
    fine = _metrics(ancf(net__knots_per_side=5, ancf__max_time_step=2.5e-5))
    assert np.all(np.abs(coarse / fine - 1.0) < CONVERGENCE_BANDS), coarse / fine - 1.0


def test_convergence_in_elements_per_cable():
    two = _metrics(ancf(net__knots_per_side=5))
    four = _metrics(ancf(net__knots_per_side=5, ancf__elements_per_cable=4))
    assert np.all(np.abs(two / four - 1.0) < CONVERGENCE_BANDS), two / four - 1.0


@pytest.mark.parametrize("per_cable", [1, 3])
def test_odd_element_counts_run_and_keep_the_mass(per_cable):
    """Odd counts put an element across the fold; it starts slack. The run completes and keeps the mass."""
    holder = {}

    def make(scenario, environment):
        holder["stepper"] = AncfStepper(scenario, environment)
        return holder["stepper"]

    scenario = ancf(net__knots_per_side=3, ancf__elements_per_cable=per_cable, numerics__t_end=0.05,
                    numerics__stop_after_first_expansion=False)
    result = run(scenario, make)
    model = holder["stepper"].model
    assert model.total_mass == pytest.approx(scenario.net.net_mass + 4 * scenario.bullets.mass, rel=1e-12)
    assert np.isfinite(result.area).all()
    assert result.snapshots.shape[1] == model.knot_count + model.point_elements.size
    assert result.polylines.shape == (scenario.net.cable_count, per_cable * 4 + 1)


def test_snapshots_hold_points_along_each_cable():
    scenario = ancf(net__knots_per_side=3, numerics__t_end=0.02, numerics__stop_after_first_expansion=False,
                    numerics__snapshot_count=3)
    result = simulate(scenario)
    # 2 elements x 4 points per element + 1: the folded cable's cusp is a point of its polyline.
    assert result.polylines.shape == (scenario.net.cable_count, 9)
    first = result.snapshots[0][result.polylines[0]]
    lengths = np.linalg.norm(np.diff(first, axis=0), axis=1).sum()
    # The folded cable is two straight halves of l0 / 2: its polyline is as long as the cable.
    assert lengths == pytest.approx(scenario.net.mesh_length, rel=1e-9)


def test_long_step_newton_failures_are_retried_as_substeps_not_a_blow_up():
    """ancf.max_time_step = 1e-3 s is allowed by validation; before, the folded 3 x 3 net blew up at 0.02 s
    ("the energy balance drifted by 3560 %") once the cables snapped taut: unconverged Newton iterates were
    accepted. Now such a step is rejected and retried as substeps: the run completes, and its area at 0.1 s
    is that of the default 5e-5 s step within 0.1 % (measured: 2e-5)."""
    overrides = dict(net__knots_per_side=3, numerics__t_end=0.1, numerics__output_interval=0.01,
                     numerics__snapshot_count=0)
    long = simulate(ancf(**overrides, ancf__max_time_step=1e-3, numerics__time_step=1e-3))
    default = simulate(ancf(**overrides))
    assert long.stats.time_step == pytest.approx(1e-3)
    assert long.diagnostics["newton"]["rejected_steps"] > 0
    assert long.area[-1] == pytest.approx(default.area[-1], rel=1e-3)


def test_energy_conserving_rule_at_a_long_step_runs():
    """rho_inf = 1 (the trapezoidal rule) at 1e-4 s steps, inside the documented bounds, on a 3 x 3 net: the
    whipping cables create energy in many steps each below the per-step rejection threshold; before the
    run-long control (``kernel.DRIFT_PER_LEVEL``) the balance drifted past the driver's blow-up bound (50 % of
    the initial kinetic energy) at 0.17 s. Now the run completes, the control engaged (a sticky level), and
    the balance error stays within 20 % (measured 10.7 % over 0.5 s: two sticky levels of 5 % each)."""
    holder = {}

    def make(scenario, environment):
        holder["stepper"] = AncfStepper(scenario, environment)
        return holder["stepper"]

    scenario = ancf(net__knots_per_side=3, ancf__spectral_radius=1.0, ancf__max_time_step=1e-4,
                    numerics__time_step=1e-4, numerics__t_end=0.3, numerics__stop_after_first_expansion=False)
    result = run(scenario, make)
    assert holder["stepper"].statistics["sticky_level"] >= 1
    assert result.metrics.energy_balance_error < 0.2


@pytest.mark.parametrize("rho", [0.25, 1.0])
def test_long_steps_without_full_numerical_damping_are_refused_at_the_field(rho):
    """rho_inf > 0 at ancf.max_time_step = 1e-3 s: the finest step the control reaches (1e-3 / 32 s) still
    creates energy (3 x 3 net over 3 s: 26 % at rho_inf = 0.25, 46 % at 1, rising towards the driver's 50 %
    blow-up bound), so the scenario is refused at validation naming the field and the allowed range; the
    longest allowed step validates, and rho_inf = 0 keeps 1e-3 s."""
    with pytest.raises(ValidationError) as raised:
        ancf(ancf__spectral_radius=rho, ancf__max_time_step=1e-3, numerics__time_step=1e-3)
    (error,) = raised.value.errors()
    assert error["loc"] == ("ancf", "max_time_step")
    assert f"(0, {UNDAMPED_LONGEST_STEP:g}] s" in error["msg"]
    ancf(ancf__spectral_radius=rho, ancf__max_time_step=UNDAMPED_LONGEST_STEP, numerics__time_step=1e-3)
    ancf(ancf__spectral_radius=0.0, ancf__max_time_step=1e-3, numerics__time_step=1e-3)
