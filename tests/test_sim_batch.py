"""The batched mass-spring engine (``sim.simulate_batch``): each lane is the scenario's own run.

Tolerance: none. A lane performs the scalar kernel's operations in the same order (no fastmath), so its
samples and metrics are compared for exact equality with :func:`sim.simulate` of the same scenario.
"""

from __future__ import annotations

import numpy as np
import pydantic
import pytest

from sim import Scenario, SimulationError, simulate, simulate_batch
from sim.massspring import batch

# The paper's net for the first expansion (the default scenario), varied the way a campaign varies it.
VARIED = [
    {},
    {"net.material": "spectra", "bullets.speed": 24.0},
    {"net.material": "zylon", "bullets.shooting_angle": 40.0},
    {"net.material": "carbon_fibre", "bullets.mass": 0.6, "bullets.speed": 18.0},
    {"bullets.mass": 2.0, "bullets.shooting_angle": 65.0},
    {"orbit.altitude": 420e3, "orbit.inclination": 51.6, "bullets.speed": 14.0},
    {"net.damping_coefficient": 0.0, "bullets.speed": 12.0},
]

FREE_SPACE = {"perturbations.gravity": False, "perturbations.drag": False, "perturbations.srp": False}

# A 3 x 3 net for 0.1 s: a few milliseconds per run once compiled.
TINY = {"net.knots_per_side": 3, "numerics.t_end": 0.1, "numerics.output_interval": 0.01,
        "numerics.snapshot_count": 4}

SERIES = ("time", "area", "area_rate", "com", "com_velocity", "bullets", "tension", "strain", "snapshot_time",
          "snapshots")


def assert_same_run(lane, alone):
    assert lane.metrics == alone.metrics
    for name in SERIES:
        assert np.array_equal(getattr(lane, name), getattr(alone, name)), name
    for name, series in alone.energy.items():
        assert np.array_equal(lane.energy[name], series), name
    assert lane.stats.steps == alone.stats.steps and lane.stats.time_step == alone.stats.time_step
    assert np.array_equal(lane.polylines, alone.polylines)


def test_each_lane_reproduces_simulate_bit_for_bit():
    scenarios = [Scenario().with_overrides(o) for o in VARIED]
    # Two in free space: their own group (other perturbation switches), run in lanes too.
    scenarios += [Scenario().with_overrides({**FREE_SPACE, "bullets.speed": s}) for s in (11.0, 22.0)]
    assert len({batch.group_key(s) for s in scenarios}) == 2
    calls = []
    results = simulate_batch(scenarios, progress=calls.append)
    assert len(results) == len(scenarios)
    for scenario, result in zip(scenarios, results, strict=True):
        assert_same_run(result, simulate(scenario))
    # The runs stop at different times (each at its own first expansion), as simulate() stops them.
    assert len({r.metrics.simulated_time for r in results}) > 3
    assert calls[-1] == 1.0 and len(calls) == len(scenarios)


def test_lanes_refill_with_ragged_durations_and_verlet():
    """More members than lanes: a finished lane takes the next one; durations and stop settings differ per
    lane, and the Verlet integrator (restarted per lane) matches too."""
    members = []
    for k in range(batch.LANES + 4):
        members.append(Scenario().with_overrides({
            **TINY, "bullets.speed": 8.0 + 2.0 * k, "numerics.t_end": 0.05 + 0.02 * (k % 5),
            "numerics.stop_after_first_expansion": k % 2 == 0,
        }))
    members += [Scenario().with_overrides({**TINY, "numerics.integrator": "verlet", "bullets.speed": s})
                for s in (9.0, 15.0, 21.0)]
    results = simulate_batch(members)
    for scenario, result in zip(members, results, strict=True):
        assert_same_run(result, simulate(scenario))


def test_momentum_is_conserved_in_every_free_space_lane():
    scenarios = [
        Scenario().with_overrides({**FREE_SPACE, "bullets.speed": speed, "bullets.mass": mass})
        for speed, mass in ((10.0, 1.0), (25.0, 0.5), (16.0, 2.2))
    ]
    for result in simulate_batch(scenarios):
        # No external force: the centre of mass moves uniformly (as fired), whatever the cables do.
        drift = np.max(np.abs(result.com_velocity - result.com_velocity[0]))
        assert drift < 1e-9 * result.scenario.bullets.speed


def test_a_lane_that_blows_up_is_reported_without_stopping_the_others():
    # A Kelvin-Voigt coefficient of 1e4 N s/m on cables of about 1 g makes the explicit integration blow up;
    # the stability limit (from stiffness and masses) does not see damping, so it shares the others' lanes.
    scenarios = [Scenario().with_overrides({**TINY, "bullets.speed": s}) for s in (10.0, 20.0)]
    scenarios.insert(1, Scenario().with_overrides({**TINY, "net.damping_coefficient": 1e4}))
    assert len({batch.group_key(s) for s in scenarios}) == 1
    results = simulate_batch(scenarios)
    assert isinstance(results[1], SimulationError)
    with pytest.raises(SimulationError) as alone:
        simulate(scenarios[1])
    assert str(results[1]) == str(alone.value)
    for k in (0, 2):
        assert_same_run(results[k], simulate(scenarios[k]))


def test_incompatible_scenarios_fall_back_to_simulate():
    lone_size = Scenario().with_overrides({**TINY, "net.knots_per_side": 4})
    ancf = Scenario(engine="ancf").with_overrides({**TINY, "numerics.t_end": 0.02, "numerics.snapshot_count": 0})
    tiny = [Scenario().with_overrides({**TINY, "bullets.speed": s}) for s in (10.0, 14.0)]
    invalid = {"bullets": {"speed": -1.0}}
    assert batch.group_key(ancf) is None
    assert batch.group_key(lone_size) != batch.group_key(tiny[0])
    results = simulate_batch([tiny[0], lone_size, invalid, ancf, tiny[1]])
    assert isinstance(results[2], pydantic.ValidationError)
    assert results[3].stats.engine == "ancf"
    assert results[3].metrics == simulate(ancf).metrics
    for k, scenario in ((0, tiny[0]), (1, lone_size), (4, tiny[1])):
        assert_same_run(results[k], simulate(scenario))
