"""The batched mass-spring engine (``sim.simulate_batch``): each lane is the scenario's own run.

Tolerance: none. A lane performs the scalar kernel's operations in the same order (no fastmath), so its
samples and metrics are compared for exact equality with :func:`sim.simulate` of the same scenario.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import pydantic
import pytest

from sim import Scenario, SimulationError, simulate, simulate_batch
from sim.massspring import batch

pytestmark = pytest.mark.usefixtures("lane_groups_of_four")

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


def spy_groups(monkeypatch, batches: list | None = None) -> list[int]:
    """Sizes of the groups of first runs run in lanes: in each batch of lanes, the members that had not run
    before (the later batches are their companions'). ``batches`` gets each batch's [(index, scenario)]."""
    sizes = []
    seen: set[int] = set()
    run_group = batch.run_lanes

    def spy(members, *rest):
        if batches is not None:
            batches.append(list(members))
        first = [index for index, _ in members if index not in seen]
        seen.update(first)
        if first:
            sizes.append(len(first))
        return run_group(members, *rest)

    monkeypatch.setattr(batch, "run_lanes", spy)
    return sizes


def test_each_lane_reproduces_simulate_bit_for_bit(monkeypatch):
    scenarios = [Scenario().with_overrides(o) for o in VARIED]
    # Four in free space: their own group (other perturbation switches), run in lanes too.
    scenarios += [Scenario().with_overrides({**FREE_SPACE, "bullets.speed": s}) for s in (11.0, 15.0, 19.0, 23.0)]
    # The automatic step depends on the material and the damping (stability and accuracy): the default,
    # spectra, heavier bullets and another orbit share one step; zylon, carbon fibre and c = 0 take others.
    keys = [batch.group_key(s) for s in scenarios]
    assert keys[0] == keys[1] == keys[4] == keys[5] != keys[6]
    groups = spy_groups(monkeypatch)
    calls = []
    results = simulate_batch(scenarios, progress=calls.append)
    sizes = Counter(keys).values()
    assert sorted(groups) == sorted(size for size in sizes if size >= 4) == [4, 4]
    assert len(results) == len(scenarios)
    for scenario, result in zip(scenarios, results, strict=True):
        assert_same_run(result, simulate(scenario))
    # The runs stop at different times (each at its own first expansion), as simulate() stops them.
    assert len({r.metrics.simulated_time for r in results}) > 3
    assert calls[-1] == 1.0 and len(calls) == len(scenarios)


def test_lanes_refill_with_ragged_durations_and_verlet(monkeypatch):
    """More members than lanes: a finished lane takes the next one; durations and stop settings differ per
    lane, and the Verlet integrator (restarted per lane) matches too."""
    members = []
    for k in range(batch.LANES + 4):
        members.append(Scenario().with_overrides({
            **TINY, "bullets.speed": 8.0 + 2.0 * k, "numerics.t_end": 0.05 + 0.02 * (k % 5),
            "numerics.stop_after_first_expansion": k % 2 == 0,
        }))
    members += [Scenario().with_overrides({**TINY, "numerics.integrator": "verlet", "bullets.speed": s})
                for s in (9.0, 13.0, 17.0, 21.0)]
    groups = spy_groups(monkeypatch)
    results = simulate_batch(members)
    assert sorted(groups) == [4, batch.LANES + 4]
    for scenario, result in zip(members, results, strict=True):
        assert_same_run(result, simulate(scenario))


@pytest.mark.parametrize("switches", [
    {"perturbations.drag": False, "perturbations.eclipse": False},
    {"perturbations.j2": False, "perturbations.srp": False},
])
def test_lanes_of_four_materials_reproduce_simulate_with_other_perturbation_switches(monkeypatch, switches):
    """The lane kernel has branch-free copies of its node loop for all perturbations on and for free space;
    other switch settings take the general one. Four materials (each its own stiffness, damping, cable
    masses), speeds, bullet masses and constant accelerations share one group at a common step."""
    common = {**TINY, **switches, "numerics.time_step": 2.5e-5}
    scenarios = [
        Scenario().with_overrides({**common, **overrides}) for overrides in (
            {"net.material": "kevlar"},
            {"net.material": "zylon", "bullets.speed": 20.0},
            {"net.material": "carbon_fibre", "perturbations.constant_acceleration": (0.0, 0.3, -0.1)},
            {"net.material": "spectra", "bullets.mass": 2.0, "bullets.shooting_angle": 60.0},
            {"net.material": "zylon", "bullets.speed": 13.0, "perturbations.constant_acceleration": (0.2, 0, 0)},
        )
    ]
    assert len({batch.group_key(s) for s in scenarios}) == 1
    groups = spy_groups(monkeypatch)
    results = simulate_batch(scenarios)
    assert groups == [len(scenarios)]
    for scenario, result in zip(scenarios, results, strict=True):
        assert np.max(result.tension) > 0.0  # the cables were stretched: the spring forces took part
        assert_same_run(result, simulate(scenario))


def test_momentum_is_conserved_in_every_free_space_lane():
    scenarios = [
        Scenario().with_overrides({**FREE_SPACE, "bullets.speed": speed, "bullets.mass": mass})
        for speed, mass in ((10.0, 1.0), (25.0, 0.5), (16.0, 2.2), (20.0, 1.4))
    ]
    for result in simulate_batch(scenarios):
        # No external force: the centre of mass moves uniformly (as fired), whatever the cables do.
        drift = np.max(np.abs(result.com_velocity - result.com_velocity[0]))
        assert drift < 1e-9 * result.scenario.bullets.speed


def test_a_lane_that_blows_up_is_reported_without_stopping_the_others(monkeypatch, damping_blind_step):
    # A Kelvin-Voigt coefficient of 1e4 N s/m on cables of about 1 g makes the explicit integration blow up
    # at a step that ignores damping.
    # A step of 5e-5 s, shorter than every member's automatic one, gives them all the same step.
    short = {**TINY, "numerics.time_step": 5e-5}
    scenarios = [Scenario().with_overrides({**short, "bullets.speed": s}) for s in (10.0, 20.0, 15.0)]
    scenarios.insert(1, Scenario().with_overrides({**short, "net.damping_coefficient": 1e4}))
    assert len({batch.group_key(s) for s in scenarios}) == 1
    groups = spy_groups(monkeypatch)
    results = simulate_batch(scenarios)
    assert groups == [4]
    assert isinstance(results[1], SimulationError)
    with pytest.raises(SimulationError) as alone:
        simulate(scenarios[1])
    assert str(results[1]) == str(alone.value)
    for k in (0, 2, 3):
        assert_same_run(results[k], simulate(scenarios[k]))


def test_incompatible_scenarios_fall_back_to_simulate(monkeypatch):
    lone_size = Scenario().with_overrides({**TINY, "net.knots_per_side": 4})
    ancf = Scenario(engine="ancf").with_overrides({**TINY, "numerics.t_end": 0.02, "numerics.snapshot_count": 0})
    tiny = [Scenario().with_overrides({**TINY, "bullets.speed": s}) for s in (10.0, 12.0, 14.0, 16.0)]
    pair = [Scenario().with_overrides({**TINY, "numerics.integrator": "verlet", "bullets.speed": s}) for s in (9, 11)]
    invalid = {"bullets": {"speed": -1.0}}
    assert batch.group_key(ancf) is None
    assert batch.group_key(lone_size) != batch.group_key(tiny[0])
    groups = spy_groups(monkeypatch)
    listed = [tiny[0], lone_size, invalid, ancf, tiny[1], pair[0], tiny[2], pair[1], tiny[3]]
    results = simulate_batch(listed)
    assert groups == [4]  # the pair is below the groups of four: run alone, like the odd size and the ANCF scenario
    assert isinstance(results[2], pydantic.ValidationError)
    assert results[3].stats.engine == "ancf"
    assert results[3].metrics == simulate(ancf).metrics
    for k in (0, 1, 4, 5, 6, 7, 8):
        assert_same_run(results[k], simulate(listed[k]))


def test_a_campaign_chunk_runs_in_lanes_with_the_outputs_of_single_runs(monkeypatch, damping_blind_step):
    from sim.campaign.local import run_chunk
    from sim.campaign.results import run_member

    base = Scenario().with_overrides({**TINY, "numerics.time_step": 5e-5}).model_dump(mode="json")
    chunk = [(k, {"bullets.speed": 9.0 + k}) for k in range(5)] + [(5, {"net.damping_coefficient": 1e4})]
    groups = spy_groups(monkeypatch)
    outcomes = run_chunk(base, chunk)
    assert groups == [6]
    assert [index for index, _ in outcomes] == list(range(6))
    for index, outcome in outcomes:
        alone = run_member(Scenario.model_validate(base).with_overrides(dict(chunk)[index]))
        assert (outcome["status"], outcome["outputs"], outcome["error"]) == (
            alone["status"], alone["outputs"], alone["error"]
        )
    assert outcomes[5][1]["error"].startswith("SimulationError: numerical blow-up")


def test_companion_and_refinement_runs_in_lanes_give_simulate_flags(monkeypatch):
    """The accuracy guarantee's further runs of lane members (companions, refinements) run in lanes of
    their own key; each member's result, flags included (converged, step_refinements, numerical_error,
    estimated_error), is that of simulate() of its scenario."""
    from sim.accuracy import SENSITIVITY_PROBE

    short = {**TINY, "numerics.t_end": 0.3}
    # Sampled every ms, where TINY's 10 ms leaves the 3 x 3 net's 0.1-0.16 s peak unresolved (sampling errors of
    # 1-6 %: none converged).
    resolved = {**short, "numerics.output_interval": 1e-3}
    scenarios = [Scenario().with_overrides({**resolved, "bullets.speed": s}) for s in (10.0, 12.0, 16.0, 18.0, 20.0)]
    scenarios.append(Scenario().with_overrides({**resolved, "bullets.speed": 14.0, "numerics.verify": True}))
    # A 5 x 5 net whose runs are refined twice: the finer runs share a key too.
    scenarios += [Scenario().with_overrides({**short, "net.knots_per_side": 5, "numerics.t_end": 0.6,
                                             "bullets.speed": s}) for s in (10.0, 12.0, 14.0, 16.0)]
    batches: list = []
    groups = spy_groups(monkeypatch, batches)
    results = simulate_batch(scenarios)
    assert groups == [6, 4]

    def is_companion(index, run):
        return not run.numerics.auto_step and run.bullets.speed == scenarios[index].bullets.speed * (
            1.0 + SENSITIVITY_PROBE)

    later = batches[2:]
    assert any(all(is_companion(index, run) for index, run in members) for members in later)
    assert any(any(run.numerics.auto_step and run is not scenarios[index] for index, run in members)
               for members in later)  # a refinement
    for scenario, result in zip(scenarios, results, strict=True):
        alone = simulate(scenario)
        assert_same_run(result, alone)
        assert (result.metrics.converged, result.metrics.step_refinements, result.metrics.numerical_error,
                result.metrics.estimated_error) == (alone.metrics.converged, alone.metrics.step_refinements,
                                                    alone.metrics.numerical_error, alone.metrics.estimated_error)
    flags = [(r.metrics.converged, r.metrics.step_refinements) for r in results]
    assert (True, 0) in flags and any(refined > 0 for _, refined in flags)
    assert results[5].metrics.numerical_error is not None and results[0].metrics.numerical_error is None


def test_lanes_are_off_by_default(monkeypatch):
    """The scalar kernel runs a batch faster than the lanes do (``batch.MIN_GROUP``): with groups from 6 of a
    CPU with AVX-512, a batch of 96 varied scenarios took 1.27x its time without lanes."""
    from sim.engines import get_engine

    monkeypatch.setattr(get_engine("mass_spring"), "min_batch", batch.MIN_GROUP)  # the default, not the fixture's
    scenarios = [Scenario().with_overrides({**TINY, "bullets.speed": 10.0 + k}) for k in range(2 * batch.LANES)]
    groups = spy_groups(monkeypatch)
    results = simulate_batch(scenarios)
    assert groups == []
    assert [r.metrics for r in results] == [simulate(s).metrics for s in scenarios]
