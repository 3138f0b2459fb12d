"""The mass-spring engine as a :class:`sim.driver.Stepper`."""

from __future__ import annotations

import functools
import math

import numpy as np

from sim.driver import Samples
from sim.engines import Engine
from sim.environment import RunEnvironment
from sim.errors import ScenarioError
from sim.massspring import kernel
from sim.massspring.model import MassSpringModel, build_mass_spring, max_stable_step
from sim.materials import lookup_material
from sim.sample_rows import SAMPLE_SIZE
from sim.scenario import Scenario

AUTO_STEP_MARGIN = 0.8
"""Fraction of the stability limit used when the step is shortened automatically [-]."""


def _steps_per_interval(output_interval: float, time_step: float) -> int:
    return max(1, math.ceil(output_interval / time_step - 1e-9))


def check_step(scenario: Scenario, model: MassSpringModel | None = None) -> int:
    """Integration steps per output interval for ``scenario``.

    The requested step is shortened to divide the output interval; above the integrator's stability limit it
    is shortened to ``AUTO_STEP_MARGIN`` of the limit (``numerics.auto_step``) or refused with a
    ``ScenarioError`` naming ``numerics.time_step``.
    """
    numerics = scenario.numerics
    steps = _steps_per_interval(numerics.output_interval, numerics.time_step)
    limit = max_stable_step(model, numerics.integrator) if model is not None else _stable_step(scenario)
    if numerics.output_interval / steps <= limit:
        return steps
    if numerics.auto_step:
        return _steps_per_interval(numerics.output_interval, AUTO_STEP_MARGIN * limit)
    raise ScenarioError(
        "numerics.time_step",
        f"{numerics.time_step:g} s is above the {numerics.integrator} stability limit of this net (stiff "
        f"cables, light knots); allowed: (0, {limit:.3g}] s, or set numerics.auto_step",
    )


def _stable_step(scenario: Scenario) -> float:
    """The stability limit [s] of the scenario's net, cached on what it depends on: validating a campaign of
    thousands of members would otherwise build the same net thousands of times."""
    net = scenario.net
    return _stable_step_cached(
        net.knots_per_side, net.segments_per_cable, net.mesh_length, net.cable_diameter,
        net.material.youngs_modulus, net.material.density, scenario.bullets.mass, scenario.numerics.integrator,
    )


@functools.lru_cache(maxsize=1024)
def _stable_step_cached(knots, segments, mesh_length, diameter, youngs_modulus, density, bullet_mass, integrator):
    scenario = Scenario.model_construct(
        net=Scenario.model_fields["net"].default_factory().model_copy(update={
            "knots_per_side": knots, "segments_per_cable": segments, "mesh_length": mesh_length,
            "cable_diameter": diameter,
            "material": lookup_material("kevlar").model_copy(update={"youngs_modulus": youngs_modulus,
                                                                    "density": density}),
        }),
        bullets=Scenario.model_fields["bullets"].default_factory().model_copy(update={"mass": bullet_mass}),
    )
    return max_stable_step(build_mass_spring(scenario), integrator)


def effective_time_step(scenario: Scenario) -> float:
    """The step [s] a run of ``scenario`` will take (see :func:`check_step`)."""
    return scenario.numerics.output_interval / check_step(scenario)


def preflight(scenario: Scenario) -> None:
    """Cheap checks that a run would start (no integration)."""
    check_step(scenario)


class MassSpringStepper:
    engine = "mass_spring"

    def __init__(self, scenario: Scenario, environment: RunEnvironment, model: MassSpringModel | None = None):
        """``model`` replaces the net built from the scenario (tests drive arbitrary point sets this way)."""
        model = build_mass_spring(scenario) if model is None else model
        self.steps_per_sample = check_step(scenario, model)
        self.time_step = scenario.numerics.output_interval / self.steps_per_sample
        self.model = model
        self.env = environment.env
        self.polylines = model.polylines
        self.position, self.velocity = environment.to_relative_eci(model.position, model.velocity)
        self.position = np.ascontiguousarray(self.position)
        self.velocity = np.ascontiguousarray(self.velocity)
        self.acceleration = np.zeros_like(self.position)
        self.carry = np.zeros(kernel.CARRY_SIZE)
        self.method = {"rk4": kernel.METHOD_RK4, "verlet": kernel.METHOD_VERLET}[scenario.numerics.integrator]
        self.arrays = (
            model.mass, model.springs, model.rest_length, model.stiffness, model.damping, model.ballistic,
            model.reflective, self.env,
        )

    def initial(self) -> Samples:
        m = self.model
        out = Samples.allocate(1, self.position.shape[0])
        kinetic, elastic = kernel.measure(
            self.position, self.velocity, m.mass, m.springs, m.rest_length, m.stiffness, m.bullets,
            out.bullet_position[0], out.bullet_velocity[0], out.com[0], out.com_velocity[0],
        )
        out.kinetic[0], out.elastic[0] = kinetic, elastic
        out.dissipated[0] = out.external_work[0] = 0.0
        out.tension[0] = out.strain[0] = 0.0
        out.points[0] = self.position
        return out

    def advance(self, chaser_r: np.ndarray, chaser_v: np.ndarray, interval: float) -> tuple[Samples, int]:
        m = self.model
        count = chaser_r.shape[0] - 1
        out = Samples.allocate(count, self.position.shape[0])
        scalars = np.empty((count, SAMPLE_SIZE))
        completed = kernel.advance(
            self.method, self.position, self.velocity, self.acceleration, self.carry, chaser_r, chaser_v,
            interval, self.steps_per_sample, self.arrays, m.bullets, out.bullet_position, out.bullet_velocity,
            out.com, out.com_velocity, scalars, out.points,
        )
        out.take_scalars(scalars)
        return out, completed


SECONDS_PER_NODE_STEP = {"rk4": 1.4e-7, "verlet": 4.0e-8}
"""Wall time of one node-step on one core [s], measured on the baseline (121 nodes, 3 s without early stop:
RK4 0.49 s for 30,000 steps, Verlet 0.20 s for 42,000 steps; bench/simulation.py)."""


class MassSpringEngine(Engine):
    """Point masses joined by Kelvin-Voigt springs, explicit RK4 or velocity Verlet (``sim.massspring``)."""

    name = "mass_spring"
    description = "lumped-mass net (point masses and Kelvin-Voigt springs), explicit RK4 or Verlet"
    work_fields = ("net.knots_per_side", "net.segments_per_cable", "numerics.t_end")
    min_batch = 4
    """``sim.massspring.batch.MIN_GROUP``: an 8-lane step costs about three scalar steps."""

    def check(self, scenario: Scenario) -> None:
        check_step(scenario)

    def time_step(self, scenario: Scenario) -> float:
        return effective_time_step(scenario)

    def node_count(self, scenario: Scenario) -> int:
        net = scenario.net
        return net.knots_per_side**2 + net.cable_count * (net.segments_per_cable - 1)

    def seconds_per_node_step(self, scenario: Scenario) -> float:
        return SECONDS_PER_NODE_STEP[scenario.numerics.integrator]

    def stepper(self, scenario: Scenario, environment: RunEnvironment) -> MassSpringStepper:
        return MassSpringStepper(scenario, environment)

    def batch_key(self, scenario: Scenario) -> tuple | None:
        """Equal keys mean the same net topology (knots, segments per cable), integrator, steps per output
        interval and output interval, and the same perturbation switches; everything else (materials,
        bullets, orbits, durations, stop settings) may differ per lane."""
        numerics, p = scenario.numerics, scenario.perturbations
        try:
            steps = check_step(scenario)
        except ScenarioError:  # the scenario's own run reports it
            return None
        return (
            scenario.net.knots_per_side, scenario.net.segments_per_cable, numerics.integrator, steps,
            numerics.output_interval, p.gravity, p.gravity and p.j2, p.drag, p.srp, p.eclipse,
        )

    def run_batch(self, members: list, outcomes) -> list:
        from sim.massspring.batch import run_lanes

        return run_lanes(members, outcomes)


ENGINE = MassSpringEngine()
