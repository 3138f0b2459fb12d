"""The ANCF cable engine as a :class:`sim.driver.Stepper`.

State: ANCF coordinates (positions and slopes) *relative to the chaser* in ECI axes, as the mass-spring
engine's nodes; slopes transform like position differences (rotation only, and their LVLH rest becomes
``R (omega x r_x)`` in ECI). Time integration: :mod:`sim.ancf.kernel` (generalised-alpha, Newton).
"""

from __future__ import annotations

import math

import numpy as np

from sim.ancf import kernel, linalg
from sim.ancf.linalg import add_scalar_element_matrix, add_vector_diagonal
from sim.ancf.model import AncfModel, build_ancf
from sim.driver import Samples
from sim.engines import Engine
from sim.environment import RunEnvironment
from sim.errors import ScenarioError, SimulationError
from sim.orbit.node_forces import WORK_ROWS as ENVIRONMENT_WORK_ROWS
from sim.sample_rows import SAMPLE_SIZE
from sim.scenario import Scenario


def mass_blocks(model: AncfModel) -> tuple[np.ndarray, np.ndarray]:
    """The mass matrix (elements and bullets) in the block storage of ``model.pattern``."""
    diag, off = model.pattern.empty()
    add_scalar_element_matrix(model.pattern, model.element_mass, diag, off)
    add_vector_diagonal(model.pattern, model.bullets, np.full(model.bullets.size, model.bullet_mass), diag)
    return diag, off


def steps_per_sample(scenario: Scenario) -> int:
    """Integration steps per output interval: the requested step, capped at ``ancf.max_time_step`` and
    shortened to divide the interval. (The implicit scheme has no stability limit; the cap is for the
    accuracy of the energy balance, see :class:`sim.scenario.AncfConfig`.)"""
    numerics = scenario.numerics
    step = min(numerics.time_step, scenario.ancf.max_time_step)
    return max(1, math.ceil(numerics.output_interval / step - 1e-9))


LONGEST_STEP = 1e-3
"""Longest ``ancf.max_time_step`` accepted with ``rho_inf = 0`` [s] (the field's bound)."""

UNDAMPED_LONGEST_STEP = 5e-4
"""Longest ``ancf.max_time_step`` accepted with ``rho_inf > 0`` [s]. The run-long step control
(``kernel.DRIFT_PER_LEVEL``) refines down to ``max_time_step / 2^MAX_SPLITS`` at most; measured on the 3 x 3
net over 3 s (no early stop): from 1e-3 s the finest level (3.1e-5 s steps) is reached and energy is still
created there at rho_inf = 0.25, 0.5, 0.8, 0.9 and 1 (balance errors 26, 30, 45, 41 and 46 %, against the
driver's blow-up bound of 50 %); from 5e-4 s (1.6e-5 s) it is 27-28 % at 3 s, 2-3 % beyond the last raise
(rho_inf = 0.8, 0.9, 1; Kevlar and carbon fibre; longer runs not measured). With rho_inf = 0, 1e-3 s stays
one level short of the finest (21.5 %, 3 x 3 net)."""


def longest_step(spectral_radius: float) -> float:
    """The longest ``ancf.max_time_step`` [s] whose energy balance the step control keeps bounded."""
    return LONGEST_STEP if spectral_radius == 0.0 else UNDAMPED_LONGEST_STEP


class AncfStepper:
    engine = "ancf"

    def __init__(self, scenario: Scenario, environment: RunEnvironment):
        model = build_ancf(scenario)
        self.model = model
        self.total_mass = model.total_mass
        self.steps_per_sample = steps_per_sample(scenario)
        self.time_step = scenario.numerics.output_interval / self.steps_per_sample
        self.polylines = model.polylines
        self.coefficients = kernel.generalized_alpha(scenario.ancf.spectral_radius)
        q, v = environment.to_relative_eci(model.position, model.velocity)
        self.q = np.ascontiguousarray(q)
        self.v = np.ascontiguousarray(v)
        mass = model.mass_matrix
        # Per quadrature point: active (taut), held (tension-only suspended this step), flips this step, and
        # whether the Newton matrix holds its stiffness; last, the environment's scratch rows (the kernel's sample
        # loop allocates nothing).
        flags = (np.zeros((model.elements.shape[0], model.weight.size), dtype=np.int64) for _ in range(4))
        self.model_tuple = (
            model.elements, model.weight, model.ds, model.dds, model.axial_rigidity, model.strain_rate_coefficient,
            model.bending_stiffness, model.tension_only, mass.indptr.astype(np.int64),
            mass.indices.astype(np.int64), mass.data, model.lumped_mass, model.ballistic, model.reflective,
            environment.env, *flags, np.empty((ENVIRONMENT_WORK_ROWS, model.lumped_mass.size)),
        )
        pattern = model.pattern
        # Constant part of the Newton matrix: M + h^2 beta' K_bending (assembled once).
        alpha_m, alpha_f, beta, _ = self.coefficients
        stiffness_factor = self.time_step**2 * beta * (1.0 - alpha_f) / (1.0 - alpha_m)
        mass_diag, mass_off = mass_blocks(model)
        base_diag, base_off = mass_diag.copy(), mass_off.copy()
        if model.bending_stiffness > 0.0:
            add_scalar_element_matrix(pattern, stiffness_factor * model.bending_matrix, base_diag, base_off)
        # The mass matrix, factored once, gives the initial acceleration.
        column = pattern.column_buffer()
        if not linalg.factor(mass_diag, mass_off, pattern.col_ptr, pattern.update_ptr, pattern.update_target, column):
            raise SimulationError("the ANCF mass matrix is not positive definite", time=0.0)
        diag, off = pattern.empty()
        self.newton = (
            base_diag, base_off, diag, off, pattern.col_ptr, pattern.row_index, pattern.rank, pattern.update_ptr,
            pattern.update_a, pattern.update_b, pattern.update_target, pattern.slots, column,
            np.empty((model.weight.size, 7)),
        )
        self.carry = np.zeros(kernel.CARRY_SIZE)
        self.carry[kernel.CARRY_FACTOR_AGE] = -1.0
        self.carry[kernel.CARRY_DRIFT_LIMIT] = kernel.drift_limit(scenario.ancf.spectral_radius, self.time_step)
        self.accel = np.zeros_like(self.q)
        n = self.q.shape[0]
        work = tuple(np.empty((n, 3)) for _ in range(5))
        r0, v0 = environment.ephemeris(np.zeros(1))
        dissipated, power = kernel.initial_acceleration(
            self.q, self.v, r0[0], v0[0], self.model_tuple,
            (mass_diag, mass_off, pattern.col_ptr, pattern.row_index, pattern.rank), self.accel, work,
        )
        self.pseudo = self.accel.copy()
        self.carry[kernel.CARRY_POWER_D] = dissipated
        self.carry[kernel.CARRY_POWER_W] = power
        self.point_count = model.knot_count + model.point_elements.size

    @property
    def statistics(self) -> dict[str, float]:
        """Counters of the run so far: steps, Newton iterations, factorisations, unconverged steps and the
        largest last update [m] of those, steps rejected by the step control (``kernel.MAX_SPLITS``), and the
        sticky split level reached (``kernel.DRIFT_PER_LEVEL``: the run ended taking every step as ``2^level``
        substeps)."""
        c = self.carry
        return {
            "steps": c[kernel.CARRY_STEPS],
            "newton_iterations": c[kernel.CARRY_ITERATIONS],
            "factorisations": c[kernel.CARRY_FACTORISATIONS],
            "unconverged_steps": c[kernel.CARRY_UNCONVERGED],
            "largest_unconverged_update": c[kernel.CARRY_RESIDUAL_CHANGE],
            "rejected_steps": c[kernel.CARRY_REJECTED],
            "sticky_level": c[kernel.CARRY_LEVEL],
        }

    def initial(self) -> Samples:
        m = self.model
        out = Samples.allocate(1, self.point_count)
        kinetic, elastic = kernel.measure(
            self.q, self.v, self.model_tuple, m.translation_weight, m.bullets, out.bullet_position[0],
            out.bullet_velocity[0], out.com[0], out.com_velocity[0], np.empty_like(self.q),
        )
        out.kinetic[0], out.elastic[0] = kinetic, elastic
        out.dissipated[0] = out.external_work[0] = 0.0
        out.tension[0] = out.strain[0] = 0.0
        kernel.sample_points(self.q, m.elements, m.knot_count, m.point_elements, m.point_shape, out.points[0])
        return out

    def advance(self, chaser_r: np.ndarray, chaser_v: np.ndarray, interval: float) -> tuple[Samples, int]:
        m = self.model
        count = chaser_r.shape[0] - 1
        out = Samples.allocate(count, self.point_count)
        scalars = np.empty((count, SAMPLE_SIZE))
        completed = kernel.advance(
            self.q, self.v, self.accel, self.pseudo, self.carry, chaser_r, chaser_v, interval,
            self.steps_per_sample, self.model_tuple, self.newton, self.coefficients, m.translation_weight,
            m.bullets, m.knot_count, m.point_elements, m.point_shape, out.bullet_position, out.bullet_velocity,
            out.com, out.com_velocity, scalars, out.points,
        )
        out.take_scalars(scalars)
        return out, completed


SECONDS_PER_VECTOR_STEP = 1.5e-6
"""Wall time of one coordinate-vector step of the implicit integrator on one core [s], measured on the default
net (bench/ancf.py): 1.86 ms per step over 1,221 vectors, Newton iterations included."""

WORK_PER_VECTOR = 10
"""One ANCF vector-step over one mass-spring node-step (1.5e-6 s against 1.4e-7 s), for node-step counts [-]."""


class AncfEngine(Engine):
    """Absolute-nodal-coordinate cable elements, implicit generalised-alpha with Newton (``sim.ancf``)."""

    name = "ancf"
    description = "ANCF cable elements (continuous cables, optional bending), implicit generalised-alpha"
    work_fields = ("ancf.elements_per_cable", "net.knots_per_side", "numerics.t_end")
    node_step_weight = WORK_PER_VECTOR

    def time_step(self, scenario: Scenario) -> float:
        return scenario.numerics.output_interval / steps_per_sample(scenario)

    def check(self, scenario: Scenario) -> None:
        """Refuse a step longer than :func:`longest_step` at ``ancf.max_time_step``."""
        rho = scenario.ancf.spectral_radius
        limit = longest_step(rho)
        if self.time_step(scenario) > limit * (1.0 + 1e-9):
            raise ScenarioError(
                "ancf.max_time_step",
                f"with ancf.spectral_radius {rho:g} steps above {limit:g} s are not stable on the folded net "
                f"(the energy balance runs away); allowed: (0, {limit:g}] s, or ancf.spectral_radius 0 for steps "
                f"up to {LONGEST_STEP:g} s",
            )

    def node_count(self, scenario: Scenario) -> int:
        """The coordinate 3-vectors: positions of knots and interior nodes, one slope per cable end at each
        knot, one per interior node and two at the fold (see ``sim.ancf.model``)."""
        per_cable = scenario.ancf.elements_per_cable
        cables = scenario.net.cable_count
        positions = scenario.net.knots_per_side**2 + cables * (per_cable - 1)
        slopes = cables * (2 + (per_cable - 1) + (1 if per_cable % 2 == 0 else 0))
        return positions + slopes

    def seconds_per_node_step(self, scenario: Scenario) -> float:
        return SECONDS_PER_VECTOR_STEP

    def stepper(self, scenario: Scenario, environment: RunEnvironment) -> AncfStepper:
        return AncfStepper(scenario, environment)

    def diagnostics(self, stepper: AncfStepper) -> dict:
        """The Newton statistics (:attr:`AncfStepper.statistics`)."""
        return {"newton": stepper.statistics}


ENGINE = AncfEngine()
