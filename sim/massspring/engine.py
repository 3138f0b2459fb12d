"""The mass-spring engine as a :class:`sim.driver.Stepper`."""

from __future__ import annotations

import functools
import math

import numpy as np

from sim.capture import coupling
from sim.driver import SAMPLE_SIZE, Samples
from sim.environment import RunEnvironment
from sim.errors import ScenarioError
from sim.massspring import kernel
from sim.massspring.model import MassSpringModel, build_mass_spring, max_stable_step
from sim.materials import lookup_material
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
        self._chaser0 = (environment.chaser_position, environment.chaser_velocity)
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
        has_target = getattr(scenario, "target", None) is not None
        self.target = coupling.target_arrays(scenario, model, environment, self.time_step) if has_target else None
        self._target_arrays = self.target if has_target else coupling.inactive_target()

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
        if self.target is not None:
            chaser_r, chaser_v = self._chaser0
            body_kinetic, contact_energy = coupling.measure_target(
                self.position, self.velocity, chaser_r, chaser_v, m.springs, self.env, self.target
            )
            out.kinetic[0] += body_kinetic
            out.elastic[0] += contact_energy
            out.target = self.target[coupling.T_BODY].copy()[None]
            out.contact = np.array([[0.0, 0.0, -1.0, 0.0]])
        return out

    def advance(self, chaser_r: np.ndarray, chaser_v: np.ndarray, interval: float) -> tuple[Samples, int]:
        m = self.model
        count = chaser_r.shape[0] - 1
        out = Samples.allocate(count, self.position.shape[0])
        scalars = np.empty((count, SAMPLE_SIZE))
        completed = kernel.advance(
            self.method, self.position, self.velocity, self.acceleration, self.carry, chaser_r, chaser_v,
            interval, self.steps_per_sample, self.arrays, m.bullets, out.bullet_position, out.bullet_velocity,
            out.com, out.com_velocity, scalars, out.points, self._target_arrays, *self._target_rows(count),
        )
        out.take_scalars(scalars)
        if self.target is not None:
            out.target, out.contact = self._rows
        return out, completed

    def _target_rows(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Output rows of the target's state (S, 16) and contact (S, CONTACT_ROW) for the next ``count`` samples."""
        size = count if self.target is not None else 1
        self._rows = (np.zeros((size, coupling.BODY_SIZE)), np.zeros((size, coupling.CONTACT_ROW)))
        return self._rows
