"""The mass-spring engine as a :class:`sim.driver.Stepper`."""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from sim.accuracy import ENERGY_TOLERANCE
from sim.capture import coupling
from sim.capture.contact import contact_step_limits
from sim.capture.work import capture_step_count, capture_steps, check_clear_of_net, contact_refinement
from sim.driver import Samples
from sim.engines import Engine
from sim.environment import RunEnvironment
from sim.errors import ScenarioError
from sim.massspring import batch, kernel
from sim.massspring.lane_ops import slp_vectorize
from sim.massspring.model import MassSpringModel, build_mass_spring
from sim.massspring.stability import accurate_step_factor, highest_mode, stable_step_factor
from sim.materials import lookup_material
from sim.sample_rows import SAMPLE_SIZE
from sim.scenario import Scenario

AUTO_STEP_MARGIN = 0.8
"""Fraction of the (damped) stability limit used when the step is chosen automatically [-]."""


def _steps_per_interval(output_interval: float, time_step: float) -> int:
    return max(1, math.ceil(output_interval / time_step - 1e-9))


def _on_ladder(steps: int) -> int:
    """``steps`` rounded up to 1-8, then 4, 5, 6 or 7 times a power of two (10, 12, 14, 16, 20, 24, ...): the
    automatic step then takes few distinct values, so that scenarios differing in material, diameter or
    damping still share the batched engine's lanes (which need equal steps), for at most 25 % more steps."""
    if steps <= 8:
        return steps
    power = 1 << (steps.bit_length() - 3)  # steps / power in [4, 8)
    return power * math.ceil(steps / power)


@dataclass(frozen=True)
class StepLimits:
    """What limits the step of a net (:mod:`sim.massspring.stability`)."""

    omega_max: float
    """Gershgorin bound of the highest angular frequency [rad/s]."""
    zeta_top: float
    """Damping ratio of that mode [-]."""
    stable: float
    """Largest stable step with the integrator, damping included [s]."""
    accurate: float
    """Step of the a-priori accuracy rule [s]."""


def step_limits(scenario: Scenario, model: MassSpringModel | None = None) -> StepLimits:
    """The stability limit and the a-priori accurate step of ``scenario``'s net (``model`` if given)."""
    integrator = scenario.numerics.integrator
    if model is not None:
        omega_max, zeta_top = highest_mode(model.mass, model.springs, model.stiffness, model.damping)
    else:
        omega_max, zeta_top = _highest_mode(scenario)
    if omega_max == 0.0:
        return StepLimits(0.0, 0.0, math.inf, math.inf)
    key = float(f"{zeta_top:.4g}")  # the factors are smooth in zeta_top; a coarse key keeps the cache small
    return StepLimits(
        omega_max, zeta_top, stable_step_factor(integrator, key) / omega_max,
        accurate_step_factor(integrator, zeta_top) / omega_max,
    )


def check_step(scenario: Scenario, model: MassSpringModel | None = None, count_limit: bool = True) -> int:
    """Integration steps per output interval for ``scenario``.

    ``numerics.auto_step``: the step is the requested one, shortened to ``AUTO_STEP_MARGIN`` of the damped
    stability limit and to the a-priori accuracy rule (:mod:`sim.massspring.stability`), and to divide the
    output interval. Without it the requested step is taken as it is (shortened to divide the interval), or
    refused with a ``ScenarioError`` naming ``numerics.time_step`` if it is above the stability limit.
    """
    numerics = scenario.numerics
    limits = step_limits(scenario, model)
    if limits.stable == 0.0:  # below the stability search's smallest candidate (sim.massspring.stability._Y)
        (field, *_) = _step_fields(scenario, limits) or ("net.damping_ratio",)
        raise ScenarioError(
            field,
            f"the cables' damping (damping ratio {limits.zeta_top:.3g} in the net's highest mode, "
            f"{limits.omega_max:.3g} rad/s) leaves no explicit step: stable ones lie below "
            f"{1e-6 / limits.omega_max:.3g} s; reduce {field}",
        )
    if numerics.auto_step:
        requested = _steps_per_interval(numerics.output_interval, numerics.time_step)
        needed = _steps_per_interval(numerics.output_interval, min(AUTO_STEP_MARGIN * limits.stable, limits.accurate))
        steps = requested if requested >= needed else max(requested, _on_ladder(needed))
        if count_limit:
            _check_step_count(scenario, numerics.output_interval / steps, limits)
        return steps
    steps = _steps_per_interval(numerics.output_interval, numerics.time_step)
    if numerics.output_interval / steps <= limits.stable:
        return steps
    raise ScenarioError(
        "numerics.time_step",
        f"{numerics.time_step:g} s is above the {numerics.integrator} stability limit of this net (stiff or "
        f"strongly damped cables, light knots: highest mode {limits.omega_max:.3g} rad/s with damping ratio "
        f"{limits.zeta_top:.2g}); allowed: (0, {limits.stable:.3g}] s, or set numerics.auto_step",
    )


def _step_fields(scenario: Scenario, limits: StepLimits) -> tuple[str, ...]:
    """The fields of the net whose reduction lengthens its step, the most effective first: its damping where it
    is above critical in the highest mode, then its segments per cable where there is more than one (naming a
    field already at its minimum told the user nothing)."""
    net = scenario.net
    damping = "net.damping_coefficient" if net.damping_coefficient is not None else "net.damping_ratio"
    return (*((damping,) if limits.zeta_top > 1.0 else ()),
            *(("net.segments_per_cable",) if net.segments_per_cable > 1 else ()))


DAMPING_LEADS = 10.0
"""How many times shorter than the accuracy rule's the damped stability limit makes the step before a work-limit
error points at the damping rather than at the net's size [-]: at the largest damping coefficient (1e4 N s/m)
10,000 times; with 8 segments per cable at the default damping ratio (its highest mode at 1.96) 4.6 times, where
the segments are the cause."""


def _work_fields_of_net(scenario: Scenario, fields: tuple[str, ...]) -> tuple[str, ...]:
    """The engine's work ``fields`` (the net's size first) for a run without a target: led by the damping where it
    sets the step (``DAMPING_LEADS``), with the damping last where it only shortens it, without the segments
    per cable where there is one."""
    limits = step_limits(scenario)
    damping = tuple(field for field in _step_fields(scenario, limits) if field.startswith("net.damping"))
    leads = damping if damping and limits.stable * DAMPING_LEADS < limits.accurate else ()
    size = tuple(field for field in fields if field != "net.segments_per_cable" or scenario.net.segments_per_cable > 1)
    return (*leads, *size, *(field for field in damping if field not in leads))


def _check_step_count(scenario: Scenario, step: float, limits: StepLimits) -> None:
    """Refuse, at the field to change, a step so short that the run would take more than the library's
    ``MAX_STEPS`` (very strong damping, a very stiff net, short or light cables)."""
    from sim.limits import MAX_STEPS

    count = scenario.numerics.t_end / step
    if count <= MAX_STEPS:
        return
    fields = (*_step_fields(scenario, limits), "numerics.t_end")
    cables = "" if len(fields) > 1 else (" (the cables' length, stiffness and mass set that mode: a longer "
                                         "net.mesh_length, a thicker net.cable_diameter or a softer material "
                                         "lengthens the step)")
    raise ScenarioError(
        fields[0],
        f"the net's highest mode ({limits.omega_max:.3g} rad/s, damping ratio {limits.zeta_top:.3g}) needs steps of "
        f"{step:.3g} s, {count:.3g} steps up to numerics.t_end, above the limit of {MAX_STEPS:.3g}: reduce "
        + " or ".join(fields) + cables,
    )


def _highest_mode(scenario: Scenario) -> tuple[float, float]:
    """``highest_mode`` of the scenario's net, cached on what it depends on: validating a campaign of
    thousands of members would otherwise build the same net thousands of times."""
    net = scenario.net
    return _highest_mode_cached(
        net.knots_per_side, net.segments_per_cable, net.mesh_length, net.cable_diameter,
        net.material.youngs_modulus, net.material.density, scenario.bullets.mass, net.damping_ratio,
        net.damping_coefficient,
    )


@functools.lru_cache(maxsize=1024)
def _highest_mode_cached(knots, segments, mesh_length, diameter, youngs_modulus, density, bullet_mass,
                         damping_ratio, damping_coefficient):
    scenario = Scenario.model_construct(
        net=Scenario.model_fields["net"].default_factory().model_copy(update={
            "knots_per_side": knots, "segments_per_cable": segments, "mesh_length": mesh_length,
            "cable_diameter": diameter, "damping_ratio": damping_ratio, "damping_coefficient": damping_coefficient,
            "material": lookup_material("kevlar").model_copy(update={"youngs_modulus": youngs_modulus,
                                                                    "density": density}),
        }),
        bullets=Scenario.model_fields["bullets"].default_factory().model_copy(update={"mass": bullet_mass}),
    )
    m = build_mass_spring(scenario)
    return highest_mode(m.mass, m.springs, m.stiffness, m.damping)


def effective_time_step(scenario: Scenario) -> float:
    """The step [s] a run of ``scenario`` will take (see :func:`check_step`), even if it would take more steps
    than the library allows (for the work estimate)."""
    return scenario.numerics.output_interval / check_step(scenario, count_limit=False)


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
        self.total_mass = float(model.mass.sum())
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
        self.layout = kernel.cable_layout(
            model.springs, model.rest_length, model.stiffness, model.damping, model.mass.size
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
        with slp_vectorize():  # the kernels are written for LLVM's SLP vectoriser (sim.massspring.lane_ops)
            completed = kernel.advance(
                self.method, self.position, self.velocity, self.acceleration, self.carry, chaser_r, chaser_v,
                interval, self.steps_per_sample, self.arrays, self.layout, m.bullets, out.bullet_position,
                out.bullet_velocity, out.com, out.com_velocity, scalars, out.points, self._target_arrays,
                *self._target_rows(count),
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

FINER_NAMED = 1.01
"""How many times finer [-] than at its default a field must make the contact step to be named as what makes it
fine (first among a work limit's fields, and in its advice): a 500 kg target makes it 1.0003 times finer than the
default 1000 kg one, and was named first, "1 times finer"."""


def _stiffer_than_default(scenario: Scenario) -> dict[str, float]:
    """The contact stiffness fields whose step limit is finer than at the contact section's defaults, with how
    many times finer [-] (at least :data:`FINER_NAMED`), among those that set the contact step (the finest limit)."""
    limits = contact_step_limits(scenario)
    defaults = contact_step_limits(scenario.model_copy(update={"contact": type(scenario.contact)()}))
    default_step = min(defaults.values())
    return {field: default_step / limit for field, limit in limits.items()
            if default_step / limit >= FINER_NAMED}


def _finer_than_default(scenario: Scenario) -> dict[str, float]:
    """The fields that make the contact step finer than at their defaults, with how many times finer [-]: the
    contact stiffnesses (:func:`_stiffer_than_default`), then ``target.mass`` (:func:`_lighter_than_default`)."""
    finer = _stiffer_than_default(scenario)
    lighter = _lighter_than_default(scenario)
    if lighter is not None:
        finer["target.mass"] = lighter
    return finer


def _lighter_than_default(scenario: Scenario) -> float | None:
    """How many times finer [-] the contact step is than against a target of the default mass (and the shape's
    own inertia), if the target's mass makes it finer by at least :data:`FINER_NAMED`: a contact resolves the pair
    of the net's point and the body (``sim.capture.contact.reduced_mass``), stiffer than the point alone when the
    body is light."""
    target = scenario.target
    default_mass = type(target).model_fields["mass"].default
    heavy = scenario.model_copy(update={"target": target.model_copy(update={"mass": default_mass, "inertia": None})})
    step, heavy_step = min(contact_step_limits(scenario).values()), min(contact_step_limits(heavy).values())
    return heavy_step / step if heavy_step / step >= FINER_NAMED else None


COMPANION_STABILITY_MARGIN = 0.97
"""Fraction of the damped stability limit a coarse companion run may use [-]. The limit is that of the
Gershgorin bound of the highest frequency, which lies above the net's true highest frequency (baseline net,
all cables taut: 19,780 against 15,320 rad/s, 1.29x), so 0.97 of it is 0.75 of the true limit; a companion
that blows up all the same is replaced by one at half the step (:class:`sim.simulation.AccuracyPlan`)."""

LIGHT_DAMPING = 0.08
"""Cable damping ratio below which the mass-spring engine does not call a run converged without a
verification rerun (see :meth:`MassSpringEngine.judge`) [-]."""

SECONDS_PER_NODE_STEP = {"rk4": 1.4e-7, "verlet": 4.0e-8}
"""Wall time of one node-step on one core [s], measured on the baseline (121 nodes, 3 s without early stop:
RK4 0.49 s for 30,000 steps, Verlet 0.20 s for 42,000 steps; bench/simulation.py)."""

CONTACT_STEP_COST = 2.0
"""Cost of a step at the contact step over a deployment step of the same net [-]: the contact pass over the
nodes and segments near the target and the body. Measured on the baseline at 4.5 m (3 s runs, CPU per step,
six processes alternating with the previous code, load 2-2.8): 1.31-1.40 on the sphere, 1.79-2.04 on the
tumbling cylinder (median 1.95), against 24-27 us per deployment step: the bound of the cylinder's. (1.7 was
measured against the deployment step before issue 13's vectorised kernel made it faster.)"""

CAPTURE_COMPANION_SHARE = 1.0
"""Cost of a capture run's companion over the run's [-]: its contact intervals take the same contact step (set
by the contact, not by the deployment step), so it costs about as much (measured 0.9 and 1.0, baseline at
4.5 m on the sphere and the cylinder)."""


class MassSpringEngine(Engine):
    """Point masses joined by Kelvin-Voigt springs, explicit RK4 or velocity Verlet (``sim.massspring``)."""

    name = "mass_spring"
    description = "lumped-mass net (point masses and Kelvin-Voigt springs), explicit RK4 or Verlet"
    work_fields = ("net.knots_per_side", "net.segments_per_cable", "numerics.t_end")
    min_batch = batch.MIN_GROUP
    has_contact = True

    def check(self, scenario: Scenario) -> None:
        check_step(scenario)

    def time_step(self, scenario: Scenario) -> float:
        return effective_time_step(scenario)

    def node_count(self, scenario: Scenario) -> int:
        net = scenario.net
        return net.knots_per_side**2 + net.cable_count * (net.segments_per_cable - 1)

    def seconds_per_node_step(self, scenario: Scenario) -> float:
        return SECONDS_PER_NODE_STEP[scenario.numerics.integrator]

    def step_count(self, scenario: Scenario, time_step: float) -> tuple[float, float | None]:
        """With a target, the contact's finer step from the earliest time the net can near it
        (:mod:`sim.capture.work`)."""
        if scenario.target is None:
            return super().step_count(scenario, time_step)
        return capture_step_count(scenario, time_step), time_step / contact_refinement(scenario, time_step)

    def work(self, scenario: Scenario):
        """With a target, the core-seconds count each contact step at ``CONTACT_STEP_COST`` deployment steps and
        the companion run (``CAPTURE_COMPANION_SHARE``); the node-steps stay the steps' count."""
        work = super().work(scenario)
        if scenario.target is None:
            return work
        base, contact = capture_steps(scenario, work.time_step)
        core = self.node_count(scenario) * self.seconds_per_node_step(scenario) * (
            base + CONTACT_STEP_COST * contact) * (1.0 + CAPTURE_COMPANION_SHARE)
        return dataclasses.replace(work, core_seconds=core)

    def work_fields_for(self, scenario: Scenario) -> tuple[str, ...]:
        """With a target: first any contact stiffness that makes the contact step finer than the contact
        section's defaults would (the finest first; the step grows as the stiffness's -0.4 power), then
        ``numerics.t_end`` (the contact intervals run from the net's nearing the target to its end), then the
        net's size."""
        if scenario.target is None:
            return _work_fields_of_net(scenario, self.work_fields)
        return self._work_fields_with_target(_finer_than_default(scenario))

    @staticmethod
    def _work_fields_with_target(finer: dict[str, float]) -> tuple[str, ...]:
        """The fields ``finer`` names (the finest first), then the duration and the net's size."""
        rest = ("numerics.t_end", "net.knots_per_side", "net.segments_per_cable")
        return (*sorted(finer, key=lambda field: -finer[field]), *rest)

    def work_advice(self, scenario: Scenario) -> str:
        """With a target, says how much of the work the contact step takes and which stiffness, or how light a
        target, makes it fine (a lighter target is not a way to reduce the work: it is named, not advised)."""
        if scenario.target is None:
            return super().work_advice(scenario)
        finer = _finer_than_default(scenario)
        fields = self._work_fields_with_target(finer)
        advice = "reduce " + ", ".join(field for field in fields if field != "target.mass")
        step = self.time_step(scenario)
        base, contact = capture_steps(scenario, step)
        share = CONTACT_STEP_COST * contact / (base + CONTACT_STEP_COST * contact)
        refinement = contact_refinement(scenario, step)
        per_step = f"{refinement}" if refinement < 10**6 else f"{refinement:.3g}"
        advice += (f" (the contact step near the target, {step / refinement:.2g} s, {per_step} per deployment "
                   f"step, makes {share:.0%} of the estimate")
        lighter = finer.pop("target.mass", None)
        for field, factor in finer.items():
            name = field.split(".")[1]
            advice += (f"; {field} {getattr(scenario.contact, name):g} makes it {factor:.3g} times finer than at "
                       f"its default {getattr(type(scenario.contact)(), name):g}")
        if lighter is not None:
            advice += (f"; target.mass {scenario.target.mass:g} kg makes it {lighter:.3g} times finer than at its "
                       f"default {type(scenario.target).model_fields['mass'].default:g} kg: each contact resolves "
                       "the net's point together with the body's mass along the normal")
        return advice + ")"

    def check_run(self, scenario: Scenario) -> None:
        if scenario.target is not None:
            check_clear_of_net(scenario)

    def stepper(self, scenario: Scenario, environment: RunEnvironment) -> MassSpringStepper:
        self.check_run(scenario)
        return MassSpringStepper(scenario, environment)

    def batch_key(self, scenario: Scenario) -> tuple | None:
        """Equal keys mean the same net topology (knots, segments per cable), integrator, steps per output
        interval and output interval, and the same perturbation switches; everything else (materials,
        bullets, orbits, durations, stop settings) may differ per lane. A scenario with a target runs alone
        (its contact step changes from one output interval to the next, :mod:`sim.capture`)."""
        if scenario.target is not None:
            return None
        numerics, p = scenario.numerics, scenario.perturbations
        try:
            steps = check_step(scenario)
        except ScenarioError:  # the scenario's own run reports it
            return None
        return (
            scenario.net.knots_per_side, scenario.net.segments_per_cable, numerics.integrator, steps,
            numerics.output_interval, p.gravity, p.gravity and p.j2, p.drag, p.srp, p.eclipse,
        )

    def judge(self, result) -> bool | None:
        """None (not established) if a metric is incomplete (no peak, or the window still open at the end) or
        the cables are lightly damped (``LIGHT_DAMPING``): there the metrics wander by more than the limits
        from one step to the next, however small (measured: zeta = 0.02, effective period 0.326 to 0.330 s
        for steps from 4.8e-5 to 6e-6 s, with energy errors below 1e-4). False (refine first) if the energy
        balance misses ``ENERGY_TOLERANCE``; else True (the companion comparison decides)."""
        m = result.metrics
        net = result.scenario.net
        zeta = net.cable_damping / (2.0 * math.sqrt(net.cable_stiffness * net.cable_mass))
        if not m.peak_found or not m.effective_period_complete or zeta < LIGHT_DAMPING:
            return None
        return m.energy_balance_error <= ENERGY_TOLERANCE

    def companion_step(self, scenario: Scenario, time_step: float) -> float:
        """The step of the companion run: the shortest step dividing the output interval at least
        ``2^(1/p)`` times ``time_step`` (p the order), if it is within ``COMPANION_STABILITY_MARGIN`` of the
        damped stability limit and at most twice ``time_step``; else half of ``time_step``. At the ratio
        ``r = 2^(1/p)`` the Richardson scale ``1 / (r^p - 1)`` is 1: the change to the companion is then the
        estimated error of a pure step error, and the floor of :func:`sim.simulation.estimated_errors` (the
        change itself, for changes that do not come from the step) costs nothing; a longer step would add its
        own error to the change (baseline, period: -0.7 % at 1.43e-4 s against -0.15 % at 1e-4 s)."""
        interval = scenario.numerics.output_interval
        steps = round(interval / time_step)
        coarse_steps = math.floor(steps / 2.0 ** (1.0 / self.order(scenario)) + 1e-9)
        if coarse_steps >= 1:
            coarse = interval / coarse_steps
            if coarse <= 2.0 * time_step * (1.0 + 1e-9) and coarse <= COMPANION_STABILITY_MARGIN * step_limits(
                    scenario).stable:
                return coarse
        return time_step / 2.0

    def order(self, scenario: Scenario) -> int:
        """4 for RK4, 2 for Verlet: the integrators' orders. The metrics also move by the folded net's
        sensitivity, by more than any power of the step (baseline: the effective period within 0.8 % under
        1e-7 to 1e-6 perturbations of the bullets' speed); the companion's sensitivity probe and the floor of
        :func:`sim.simulation.estimated_errors` account for that, not a lower order."""
        return 4 if scenario.numerics.integrator == "rk4" else 2

    def run_batch(self, members: list, outcomes) -> list:
        return batch.run_lanes(members, outcomes)


ENGINE = MassSpringEngine()
