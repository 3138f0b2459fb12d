"""The engine registry (``sim.engines``): a third engine registered from here, with no edit elsewhere, goes
through validation, the work estimate, ``simulate`` and ``simulate_batch``'s fallback; the built-in engines'
limit messages name the fields that help them."""

from __future__ import annotations

import numpy as np
import pydantic
import pytest

from sim import Scenario, ScenarioError, preflight, simulate, simulate_batch
from sim.driver import Samples
from sim.engines import ENGINES, Engine, get_engine, register_engine
from sim.massspring.model import build_mass_spring

TOY_MAX_STEP = 1e-3


class DriftingStepper:
    """Knots flying at their initial velocities, no forces at all: the area of the bullets grows as t^2."""

    engine = "drifting"

    def __init__(self, scenario, environment):
        model = build_mass_spring(scenario)
        self.time_step = scenario.numerics.time_step
        self.polylines = model.polylines
        self.position, self.velocity = environment.to_relative_eci(model.position, model.velocity)
        self.mass = model.mass
        self.total_mass = float(model.mass.sum())
        self.bullets = model.bullets
        self.steps = 0

    def _sample(self, out: Samples, s: int) -> None:
        out.bullet_position[s] = self.position[self.bullets]
        out.bullet_velocity[s] = self.velocity[self.bullets]
        total = self.mass.sum()
        out.com[s] = (self.mass[:, None] * self.position).sum(axis=0) / total
        out.com_velocity[s] = (self.mass[:, None] * self.velocity).sum(axis=0) / total
        out.kinetic[s] = 0.5 * (self.mass * (self.velocity**2).sum(axis=1)).sum()
        out.elastic[s] = out.dissipated[s] = out.external_work[s] = out.tension[s] = out.strain[s] = 0.0
        out.points[s] = self.position

    def initial(self) -> Samples:
        out = Samples.allocate(1, self.position.shape[0])
        self._sample(out, 0)
        return out

    def advance(self, chaser_r, chaser_v, interval):
        count = chaser_r.shape[0] - 1
        out = Samples.allocate(count, self.position.shape[0])
        for s in range(count):
            self.position = self.position + interval * self.velocity
            self.steps += 1
            self._sample(out, s)
        return out, count


class DriftingEngine(Engine):
    name = "drifting"
    work_fields = ("numerics.t_end", "net.knots_per_side")

    def check(self, scenario):
        if scenario.numerics.time_step > TOY_MAX_STEP:
            raise ScenarioError("numerics.time_step", f"the drifting engine needs (0, {TOY_MAX_STEP:g}] s")

    def time_step(self, scenario):
        return scenario.numerics.output_interval

    def node_count(self, scenario):
        return scenario.net.knots_per_side**2

    def seconds_per_node_step(self, scenario):
        return 1e-3  # deliberately dear, to reach the work limit with a small net

    def stepper(self, scenario, environment):
        return DriftingStepper(scenario, environment)

    def diagnostics(self, stepper):
        return {"drift_steps": stepper.steps}


@pytest.fixture
def drifting():
    engine = register_engine(DriftingEngine())
    yield engine
    ENGINES.unregister("drifting")


TOY = {"engine": "drifting", "perturbations": {"gravity": False}, "net": {"knots_per_side": 4},
       "numerics": {"t_end": 0.05, "snapshot_count": 3, "stop_after_first_expansion": False}}


def test_unknown_engine_is_refused_naming_the_registered_ones():
    with pytest.raises(pydantic.ValidationError) as excinfo:
        Scenario.model_validate({"engine": "drifting"})
    error = excinfo.value.errors()[0]
    assert error["loc"] == ("engine",)
    assert "mass_spring" in error["msg"] and "ancf" in error["msg"]


def test_a_registered_engine_validates_and_estimates_its_work(drifting):
    scenario = Scenario.model_validate(TOY)
    assert get_engine("drifting") is drifting and "drifting" in ENGINES
    work = scenario.work()
    steps = 0.05 / scenario.numerics.output_interval
    assert work.node_steps == pytest.approx(16 * steps)
    assert work.core_seconds == pytest.approx(16 * steps * 1e-3)
    assert scenario.node_steps() == work.node_steps
    # Its own start-up check, at the field it names.
    with pytest.raises(pydantic.ValidationError) as excinfo:
        Scenario.model_validate({**TOY, "numerics": {**TOY["numerics"], "time_step": 2e-3, "output_interval": 2e-3}})
    assert excinfo.value.errors()[0]["loc"] == ("numerics", "time_step")
    # Its work limit, with its own advice.
    with pytest.raises(pydantic.ValidationError) as excinfo:
        Scenario.model_validate({**TOY, "numerics": {**TOY["numerics"], "t_end": 60.0}})
    error = excinfo.value.errors()[0]
    assert error["loc"] == ("numerics", "t_end") and "core-seconds" in error["msg"]
    assert "numerics.t_end, net.knots_per_side" in error["msg"]


def test_a_registered_engine_runs_through_simulate_and_the_batch_fallback(drifting):
    scenario = preflight(TOY)
    result = simulate(scenario)
    assert result.stats.engine == "drifting"
    assert result.diagnostics == {"drift_steps": 50}
    # No forces: the bullets' square grows with the shooting speed, side s + 2 v_side t.
    assert result.metrics.energy_balance_error == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.diff(result.area) > 0)
    batch = simulate_batch([scenario, {**TOY, "bullets": {"speed": 12.0}}, {**TOY, "bullets": {"speed": -1}}])
    assert batch[0].metrics == result.metrics
    assert batch[1].metrics.max_area > result.metrics.max_area
    assert isinstance(batch[2], pydantic.ValidationError)


@pytest.mark.parametrize(
    ("engine", "helps", "not_named"),
    [
        ("mass_spring", "net.segments_per_cable", "ancf.elements_per_cable"),
        ("ancf", "ancf.elements_per_cable", "net.segments_per_cable"),
    ],
)
def test_work_limit_messages_come_from_the_engine(engine, helps, not_named):
    data = {"engine": engine, "net": {"knots_per_side": 41, "segments_per_cable": 8},
            "ancf": {"elements_per_cable": 8}, "numerics": {"t_end": 60.0}}
    with pytest.raises(pydantic.ValidationError) as excinfo:
        Scenario.model_validate(data)
    message = excinfo.value.errors()[0]["msg"]
    assert helps in message and not_named not in message and "time_step" not in message


@pytest.mark.parametrize(("overrides", "field", "words"), [
    ({"net.mesh_length": 0.001}, "numerics.t_end", "a longer net.mesh_length"),
    ({"net.damping_coefficient": 1e4}, "net.damping_coefficient", "reduce net.damping_coefficient, "),
])
def test_a_limit_points_at_what_shortens_the_step(overrides, field, words):
    """An audit's findings: at the smallest mesh the step-count limit said "reduce net.segments_per_cable",
    already at its minimum of 1; at the largest damping coefficient the work limit pointed at net.knots_per_side
    and named no damping. A field at its minimum is not named; the damping leads where it shortens the step."""
    with pytest.raises(pydantic.ValidationError) as excinfo:
        Scenario().with_overrides(overrides)
    (item,) = excinfo.value.errors()
    assert ".".join(map(str, item["loc"])) == field and words in item["msg"], item
    assert "segments_per_cable" not in item["msg"]


def test_ancf_newton_statistics_are_the_results_diagnostics():
    scenario = Scenario.model_validate(
        {"engine": "ancf", "net": {"knots_per_side": 3}, "numerics": {"t_end": 0.01, "snapshot_count": 0}}
    )
    newton = simulate(scenario).diagnostics["newton"]
    assert newton["steps"] == pytest.approx(0.01 / 5e-5)
    assert newton["newton_iterations"] >= newton["steps"]
