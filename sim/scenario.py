"""The scenario: every input of a net-deployment run, with units, defaults and bounds.

Defaults reproduce the paper's baseline (Shan, Guo & Gill 2017, Table 2): a Kevlar net of 11 x 11 knots,
1 m meshes, 1 mm cables, four 1 kg bullets shot at 10 m/s and 55 deg, and the orbit of ``SPEC.md``
section 2 (circular, 770 km, 98.4 deg). The dotted paths of the fields (``net.material``,
``bullets.speed``, ...) are the public contract shared by the CLI, the HTTP API and campaigns.
"""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field, StrictBool, ValidationError, field_validator, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from sim import limits
from sim.capture.target import ContactConfig, TargetConfig
from sim.constants import MU_EARTH, R_EARTH
from sim.engines import ENGINES, get_engine  # the registry: it imports an engine's module when first asked
from sim.errors import ScenarioError, field_error
from sim.field_range import with_ranges
from sim.materials import Material, lookup_material
from sim.section import Section


def bounded_vector(bound: float) -> Any:
    """Three finite components, each within [-bound, bound] (errors name the component: ``....0``)."""
    component = Annotated[float, Field(ge=-bound, le=bound)]
    return tuple[component, component, component]


class NetConfig(Section):
    """The square net of ``knots_per_side x knots_per_side`` knots joined by cables (SPEC section 3)."""

    knots_per_side: int = Field(
        11, ge=2, le=limits.MAX_KNOTS_PER_SIDE, description="Knots along each side N [-]; N x N knots"
    )
    mesh_length: float = Field(
        1.0, ge=1e-3, le=10.0, description="Unstretched cable length l0 between knots [m]; at least 1 mm"
    )
    cable_diameter: float = Field(1e-3, ge=1e-6, le=0.05, description="Cable diameter d [m]; at least 1 um")
    material: Material = Field(
        default_factory=lambda: lookup_material("kevlar"),
        description="A material name of SPEC Table 1 (spectra, kevlar, zylon, carbon_fibre) or a custom "
        "material object {name, youngs_modulus [Pa], density [kg/m^3], tensile_strength [Pa], "
        "elongation_at_break [-]}",
    )
    damping_ratio: float = Field(
        0.1, ge=0.0, le=2.0, description="Damping ratio zeta [-]; c = 2 zeta sqrt(k m_c) per cable"
    )
    damping_coefficient: float | None = Field(
        None, ge=0.0, le=1e4, description="Kelvin-Voigt coefficient c of one cable [N s/m]; overrides damping_ratio"
    )
    initial_compression: float = Field(
        0.1, ge=1e-3, le=1.0, description="Folded knot spacing as a fraction s of the mesh length [-]"
    )
    segments_per_cable: int = Field(
        1, ge=1, le=limits.MAX_SEGMENTS_PER_CABLE,
        description="Mass-spring engine: point-mass segments per cable (1 = the paper's lumped-mass model) [-]",
    )
    drag_coefficient: float = Field(2.2, ge=0.0, le=5.0, description="Cable drag coefficient Cd [-]")
    reflectivity: float = Field(1.3, ge=0.0, le=2.0, description="Cable radiation-pressure coefficient Cr [-]")

    @field_validator("material", mode="before")
    @classmethod
    def _material_by_name(cls, value: Any) -> Any:
        if isinstance(value, str):
            return lookup_material(value)
        return value

    @model_validator(mode="after")
    def _net_fits_limits(self) -> NetConfig:
        side = (self.knots_per_side - 1) * self.mesh_length
        if side > limits.MAX_NET_SIDE:  # either field can be changed: told at the section, with both ranges
            most_knots = math.floor(limits.MAX_NET_SIDE / self.mesh_length + 1e-9) + 1
            longest_mesh = math.floor(limits.MAX_NET_SIDE / (self.knots_per_side - 1) * 1e3) / 1e3  # whole mm
            raise ValueError(
                f"the net's side (knots_per_side - 1) * mesh_length = {side:g} m is above the limit of "
                f"{limits.MAX_NET_SIDE:g} m; allowed: knots_per_side at most {most_knots} with mesh_length "
                f"{self.mesh_length:g} m, or mesh_length at most {longest_mesh:g} m with knots_per_side "
                f"{self.knots_per_side}"
            )
        return self

    @property
    def cable_area(self) -> float:
        """Cable cross-section A = pi d^2 / 4 [m^2]."""
        return math.pi * self.cable_diameter**2 / 4.0

    @property
    def cable_count(self) -> int:
        """Number of cables 2 N (N - 1) [-]."""
        return 2 * self.knots_per_side * (self.knots_per_side - 1)

    @property
    def cable_stiffness(self) -> float:
        """Axial stiffness of one cable k = E A / l0 [N/m]."""
        return self.material.youngs_modulus * self.cable_area / self.mesh_length

    @property
    def cable_mass(self) -> float:
        """Mass of one cable m_c = rho A l0 [kg]."""
        return self.material.density * self.cable_area * self.mesh_length

    @property
    def cable_damping(self) -> float:
        """Kelvin-Voigt coefficient of one whole cable c [N s/m]."""
        if self.damping_coefficient is not None:
            return self.damping_coefficient
        return 2.0 * self.damping_ratio * math.sqrt(self.cable_stiffness * self.cable_mass)

    @property
    def designed_area(self) -> float:
        """Area of the fully opened net ((N - 1) l0)^2 [m^2]."""
        return ((self.knots_per_side - 1) * self.mesh_length) ** 2

    @property
    def net_mass(self) -> float:
        """Mass of all cables, bullets excluded [kg]."""
        return self.cable_count * self.cable_mass


class BulletConfig(Section):
    """The four corner bullets (flying weights)."""

    mass: float = Field(1.0, ge=1e-3, le=100.0, description="Mass of each bullet m_b [kg]; at least 1 g")
    speed: float = Field(10.0, gt=0.0, le=200.0, description="Shooting speed v relative to the chaser [m/s]")
    shooting_angle: float = Field(
        55.0, gt=0.0, lt=90.0, description="Angle theta between a bullet's velocity and the travelling direction [deg]"
    )
    drag_area: float = Field(1.0e-3, ge=0.0, le=1.0, description="Bullet cross-section for drag and SRP [m^2]")
    drag_coefficient: float = Field(2.2, ge=0.0, le=5.0, description="Bullet drag coefficient Cd [-]")
    reflectivity: float = Field(1.3, ge=0.0, le=2.0, description="Bullet radiation-pressure coefficient Cr [-]")


MIN_PERIGEE_ALTITUDE = 100e3
"""Lowest perigee altitude of the chaser's orbit [m]: below it the atmosphere ends the orbit within a few turns."""
MAX_ECCENTRICITY = 0.9
"""Eccentricity of the chaser's orbit, an upper bound not reached [-]."""


class StateVector(Section):
    position: bounded_vector(1e9) = Field(
        ..., description="ECI position of the chaser [m]; each component within [-1e9, 1e9] m, |r| above R_E"
    )
    velocity: bounded_vector(2e4) = Field(
        ..., description="ECI velocity of the chaser [m/s]; each component within [-20000, 20000] m/s, making "
        "with the position an orbit of eccentricity below 0.9 and perigee at least 100 km up, as the elements'"
    )

    @model_validator(mode="after")
    def _above_ground(self) -> StateVector:
        radius = math.dist(self.position, (0.0, 0.0, 0.0))
        if radius < R_EARTH:
            raise field_error(type(self).__name__, "position",
                              f"is inside the Earth: |r| = {radius:.7g} m is below R_E = {R_EARTH:.7g} m",
                              self.position)
        problem = _orbit_problem(self.position, self.velocity)
        if problem is not None:
            raise field_error(type(self).__name__, "velocity", f"at this position {problem}", self.velocity)
        return self


def _orbit_problem(position, velocity) -> str | None:
    """What keeps the orbit of an ECI state from being one the run can follow, as the elements are held to: a
    perigee at least MIN_PERIGEE_ALTITUDE up and an eccentricity below MAX_ECCENTRICITY (a radial or zero velocity
    has no orbital plane, so no LVLH frame). None if it is such an orbit."""
    r, v = math.dist(position, (0.0, 0.0, 0.0)), math.dist(velocity, (0.0, 0.0, 0.0))
    hx = position[1] * velocity[2] - position[2] * velocity[1]
    hy = position[2] * velocity[0] - position[0] * velocity[2]
    hz = position[0] * velocity[1] - position[1] * velocity[0]
    h = math.sqrt(hx * hx + hy * hy + hz * hz)
    if h <= 1e-9 * r * max(v, 1e-300):
        return "the velocity is radial or zero: no orbital plane, so no LVLH frame; give it a component across r"
    energy = 0.5 * v * v - MU_EARTH / r
    eccentricity = math.sqrt(max(0.0, 1.0 + 2.0 * energy * h * h / MU_EARTH**2))
    if eccentricity >= MAX_ECCENTRICITY:
        return f"it gives an orbit of eccentricity {eccentricity:.4g}; allowed: below {MAX_ECCENTRICITY:g}"
    perigee_altitude = h * h / MU_EARTH / (1.0 + eccentricity) - R_EARTH
    if perigee_altitude < MIN_PERIGEE_ALTITUDE:
        return (f"it gives an orbit with its perigee at {perigee_altitude / 1e3:.1f} km; allowed: at least "
                f"{MIN_PERIGEE_ALTITUDE / 1e3:g} km up")
    return None


class OrbitConfig(Section):
    """The chaser's orbit: classical elements (``altitude`` or ``semi_major_axis``) or a state vector.

    The default (SPEC section 2) is circular, 770 km altitude, 98.4 deg inclination, RAAN and argument of
    latitude 0, epoch 2026-01-01T00:00:00Z.
    """

    altitude: float | None = Field(
        770e3, ge=MIN_PERIGEE_ALTITUDE, le=50000e3,
        description="Altitude of a circular orbit above R_E (sets a = R_E + h) [m]"
    )
    semi_major_axis: float | None = Field(
        None, ge=R_EARTH + MIN_PERIGEE_ALTITUDE, le=1e8,
        description="Semi-major axis a [m], at least R_E + 100 km (6,478,137 m); overrides altitude"
    )
    eccentricity: float = Field(0.0, ge=0.0, lt=MAX_ECCENTRICITY, description="Eccentricity e [-]")
    inclination: float = Field(98.4, ge=0.0, le=180.0, description="Inclination i [deg]")
    raan: float = Field(0.0, ge=0.0, lt=360.0, description="Right ascension of the ascending node [deg]")
    argument_of_perigee: float = Field(0.0, ge=0.0, lt=360.0, description="Argument of perigee [deg]")
    true_anomaly: float = Field(0.0, ge=0.0, lt=360.0, description="True anomaly at the epoch [deg]")
    state_vector: StateVector | None = Field(None, description="ECI state of the chaser; overrides the elements")
    epoch: datetime = Field(
        datetime(2026, 1, 1, tzinfo=UTC), description="UTC epoch of the shot (ISO 8601), for the Sun direction"
    )

    @field_validator("epoch", mode="before")
    @classmethod
    def _epoch_is_a_date(cls, value: Any) -> Any:
        # pydantic's lax mode reads a number as Unix seconds: 0 was 1970 (found by the fuzzer: the OpenAPI document
        # says a date-time string).
        if isinstance(value, bool | int | float):
            raise ValueError("must be an ISO 8601 date-time, e.g. \"2026-01-01T00:00:00Z\", not a number")
        return value

    @model_validator(mode="after")
    def _perigee_above_ground(self) -> OrbitConfig:
        if self.state_vector is None:
            perigee_radius = self.semi_major() * (1.0 - self.eccentricity)
            if perigee_radius < R_EARTH + MIN_PERIGEE_ALTITUDE:  # told at the eccentricity, with its range for a
                largest = max(0.0, 1.0 - (R_EARTH + MIN_PERIGEE_ALTITUDE) / self.semi_major())
                raise field_error(
                    type(self).__name__, "eccentricity",
                    f"puts the perigee at {(perigee_radius - R_EARTH) / 1e3:.1f} km, below the limit of 100 km; "
                    f"allowed with a semi-major axis of {self.semi_major() / 1e3:.1f} km: [0, {largest:.4g}]",
                    self.eccentricity,
                )
        return self

    def semi_major(self) -> float:
        """Semi-major axis [m] from ``semi_major_axis`` or ``altitude``."""
        if self.semi_major_axis is not None:
            return self.semi_major_axis
        return R_EARTH + (self.altitude if self.altitude is not None else 770e3)


class ApproachConfig(Section):
    """Where the net is shot from and where the target is, along the V-bar."""

    target_distance: float | None = Field(
        None, gt=0.0, le=1000.0, description="Distance D from the net gun to the target along the V-bar [m]"
    )
    direction: Literal["+v_bar", "-v_bar"] = Field(
        "+v_bar", description="Side of the chaser where the target sits: ahead (+v_bar) or behind (-v_bar)"
    )
    net_gun_offset: bounded_vector(100.0) = Field(
        (0.0, 0.0, 0.0),
        description="LVLH position of the net-gun exit relative to the chaser's centre of mass [m]; each "
        "component within [-100, 100] m",
    )
    pointing_in_plane: float = Field(
        0.0, ge=-10.0, le=10.0,
        description="Pointing error of the net gun in the orbit plane [deg]: the bullets' velocities turned about "
        "LVLH z by this angle",
    )
    pointing_out_of_plane: float = Field(
        0.0, ge=-10.0, le=10.0,
        description="Pointing error of the net gun out of the orbit plane [deg]: the bullets' velocities then "
        "turned about LVLH x by this angle",
    )


class PerturbationConfig(Section):
    """Forces beyond the cables; each can be switched off."""

    gravity: StrictBool = Field(True, description="Central gravity; false puts the net in free space (no orbit)")
    j2: StrictBool = Field(True, description="Earth-oblateness term J2 on chaser and net")
    drag: StrictBool = Field(True, description="Aerodynamic drag in an atmosphere co-rotating with the Earth")
    srp: StrictBool = Field(True, description="Solar radiation pressure (cannonball model)")
    eclipse: StrictBool = Field(True, description="Switch SRP off inside the Earth's cylindrical shadow")
    constant_acceleration: bounded_vector(1e3) = Field(
        (0.0, 0.0, 0.0),
        description="Extra acceleration on every node of the net (not a target), ECI axes [m/s^2] (for tests); "
        "each component within "
        "[-1000, 1000] m/s^2",
    )


class NumericsConfig(Section):
    """Time integration and output sampling."""

    integrator: Literal["rk4", "verlet"] = Field(
        "rk4",
        description="rk4: classical Runge-Kutta of order 4, four force evaluations per step; verlet: velocity "
        "Verlet, one evaluation per step, symplectic without damping, needs about 8x smaller steps for the "
        "same accuracy of the metrics",
    )
    time_step: float = Field(
        1e-4, ge=limits.MIN_TIME_STEP, le=1e-2,
        description="Integration step dt [s]; shortened if needed to divide output_interval",
    )
    auto_step: StrictBool = Field(
        True,
        description="Let the engine choose the step: time_step at most, shortened to 80 % of the stability limit "
        "(damping included) and to the a-priori accuracy rule, and halved (up to twice) and rerun if the result "
        "misses the accuracy guarantee (see docs/simulation.md); false: take time_step as it is and refuse an "
        "unstable one with an error",
    )
    verify: StrictBool = Field(
        False,
        description="Rerun at half the step and store each metric's relative change (metrics.numerical_error); "
        "about triples the cost",
    )
    t_end: float = Field(
        3.0, gt=0.0, le=limits.MAX_T_END,
        description="Upper bound of simulated time after the shot [s]: the run ends at the last output_interval "
        "within it"
    )
    output_interval: float = Field(
        1e-3, ge=limits.MIN_OUTPUT_INTERVAL, le=0.1, description="Spacing of the stored time series [s]"
    )
    snapshot_count: int = Field(
        40, ge=0, le=limits.MAX_SNAPSHOTS, description="Instants at which all node positions are stored [-]"
    )
    stop_after_first_expansion: StrictBool = Field(
        True,
        description="Stop before t_end once the first expansion is over (the area has peaked and fallen back "
        "below the effective threshold, or below stop_fraction of its peak)",
    )
    stop_fraction: float = Field(
        0.5, gt=0.0, lt=1.0, description="Area, as a fraction of its peak, below which the expansion is over [-]"
    )

    @model_validator(mode="after")
    def _sampling_consistent(self) -> NumericsConfig:
        if self.output_interval < self.time_step:
            raise field_error(type(self).__name__, "output_interval",
                              f"must be at least numerics.time_step ({self.time_step:g} s)", self.output_interval)
        if self.output_interval > self.t_end:
            raise field_error(type(self).__name__, "output_interval",
                              f"must be at most numerics.t_end ({self.t_end:g} s)", self.output_interval)
        steps = self.t_end / self.time_step
        if steps > limits.MAX_STEPS:
            raise field_error(
                type(self).__name__,
                "t_end",
                f"t_end / time_step = {steps:.3g} steps is above the limit of {limits.MAX_STEPS:.3g}",
                self.t_end,
            )
        return self


class MetricsConfig(Section):
    """How the four deployment metrics are extracted (SPEC section 7)."""

    effective_area_fraction: float = Field(
        0.8, gt=0.0, lt=1.0, description="Fraction of the designed area that counts as 'effective' [-]"
    )
    peak_window: float = Field(
        2e-3,
        gt=0.0,
        le=0.05,
        description="Area band below the peak, as a fraction of the peak, fitted to locate the deployment "
        "time; wiggles smaller than this do not move it [-]",
    )


class AncfConfig(Section):
    """Options of the ANCF cable engine (SPEC section 5; ``sim.ancf``)."""

    elements_per_cable: int = Field(
        2, ge=1, le=8,
        description="ANCF cable elements per cable [-]; 2 = the paper's scheme, each cable folded at its centre",
    )
    bending: StrictBool = Field(False, description="Include bending energy with E I, I = pi d^4 / 64")
    tension_only: StrictBool = Field(True, description="No compressive axial stress (a slack cable carries no force)")
    gauss_points: int = Field(
        5, ge=3, le=8,
        description="Gauss-Legendre points per element for the axial forces [-]; 5 integrates the smooth "
        "strain energy exactly",
    )
    max_time_step: float = Field(
        5e-5, ge=limits.MIN_TIME_STEP, le=1e-3,
        description="Longest step the ANCF engine takes [s]; a longer numerics.time_step is shortened to it "
        "(and to divide the output interval). The folded cables whip open: at 1e-4 s the metrics are "
        "unchanged but the energy balance of the default net drifts by tens of percent, at 5e-5 s by a few. "
        "The step control splits steps that create energy (and, after each 5 % of the energy created, takes "
        "every later step in twice as many substeps, up to 32); with ancf.spectral_radius > 0 a step above "
        "5e-4 s is refused (measured: the finest substep from 1e-3 s still creates energy)",
    )
    spectral_radius: float = Field(
        0.0, ge=0.0, le=1.0,
        description="Generalised-alpha high-frequency spectral radius rho_inf [-]: 1 conserves energy "
        "(trapezoidal rule; on the folded net it needs steps of ~1e-5 s, which the step control reaches by "
        "itself from ancf.max_time_step up to 5e-4 s), lower values damp the unresolved axial modes; 0 "
        "(asymptotic annihilation, still second order, the only value allowing steps up to 1e-3 s) keeps 1e-4 s "
        "steps stable",
    )


class Scenario(Section):
    """One net deployment. Every number carries its unit in its description."""

    engine: str = Field(
        "mass_spring",
        description="Simulation engine, a name of the registry sim.engines.ENGINES: mass_spring (lumped masses and "
        "springs, explicit) or ancf (ANCF cable elements, implicit)",
        # The registry's names when the schema is made (an engine registered later is listed from then on).
        json_schema_extra=lambda schema: schema.update(enum=list(ENGINES)),
    )
    net: NetConfig = Field(default_factory=NetConfig)
    bullets: BulletConfig = Field(default_factory=BulletConfig)
    orbit: OrbitConfig = Field(default_factory=OrbitConfig)
    approach: ApproachConfig = Field(default_factory=ApproachConfig)
    perturbations: PerturbationConfig = Field(default_factory=PerturbationConfig)
    numerics: NumericsConfig = Field(default_factory=NumericsConfig)
    metrics: MetricsConfig = Field(default_factory=MetricsConfig)
    ancf: AncfConfig = Field(default_factory=AncfConfig)
    target: TargetConfig | None = Field(
        None, description="A rigid target body to capture (sim.capture); absent: a deployment-only run"
    )
    contact: ContactConfig = Field(default_factory=ContactConfig)

    @field_validator("engine")
    @classmethod
    def _engine_registered(cls, value: str) -> str:
        if value not in ENGINES:
            raise ValueError(f"unknown engine {value!r}; allowed: {', '.join(ENGINES)}")
        return value

    @model_validator(mode="wrap")
    @classmethod
    def _engine_can_start(cls, data: Any, handler: Any) -> Scenario:
        """The engine's start-up checks (the step's stability) and the work limit, reported at the field they
        name; a crossed bound's message gets the field's allowed range (:mod:`sim.field_range`)."""
        try:
            scenario = handler(data)
        except ValidationError as error:
            raise with_ranges(cls, error) from None
        _target_runnable(cls.__name__, scenario)
        engine = scenario.engine_object()
        try:
            engine.check_work(scenario, limits.MAX_CORE_SECONDS)
            engine.check(scenario)
        except ScenarioError as error:
            detail = InitErrorDetails(
                type=PydanticCustomError("value_error", "{message}", {"message": error.message}),
                loc=tuple(error.field.split(".")),
                input=_value_at(scenario, error.field),
            )
            raise ValidationError.from_exception_data(cls.__name__, [detail]) from None
        return scenario

    def engine_object(self):
        """The :class:`sim.engines.Engine` that runs this scenario."""
        return get_engine(self.engine)

    def work(self):
        """The engine's work estimate (:class:`sim.engines.WorkEstimate`: node-steps, estimated core-seconds,
        step) of a run up to ``numerics.t_end``."""
        return self.engine_object().work(self)

    def node_count(self) -> int:
        """Integrated unknowns of the engine: point masses (mass-spring) or coordinate 3-vectors (ANCF) [-]."""
        return self.engine_object().node_count(self)

    def node_steps(self) -> float:
        """Work estimate in mass-spring node-step equivalents up to ``t_end``, with the step the engine will
        use [-] (``work().node_steps``)."""
        return self.work().node_steps

    def core_seconds(self) -> float:
        """Work estimate: wall time of a run up to ``t_end`` on one core [s] (``work().core_seconds``)."""
        return self.work().core_seconds

    def with_overrides(self, overrides: dict[str, Any]) -> Scenario:
        """A copy with values set by dotted path, e.g. ``{"bullets.speed": 12, "net.material": "zylon"}``.

        The result is validated again; an unknown path raises ``ValueError`` naming it.
        """
        data = self.model_dump(mode="json")
        for path, value in overrides.items():
            set_path(data, path, value)
        return Scenario.model_validate(data)

    @classmethod
    def from_file(cls, path: str) -> Scenario:
        with open(path, encoding="utf-8") as handle:
            return cls.model_validate(json.load(handle))


def _target_runnable(title: str, scenario: Scenario) -> None:
    """A target needs its distance, the mass-spring engine and RK4; each refusal names its field."""
    if scenario.target is None:
        return
    problem = None
    if scenario.approach.target_distance is None:
        problem = ("approach", "target_distance"), "a target needs approach.target_distance (0, 1000] m"
    elif not scenario.engine_object().has_contact:
        able = ", ".join(name for name in ENGINES if ENGINES[name].has_contact)
        problem = ("target",), f"the {scenario.engine} engine has no contact model yet: a target needs engine {able}"
    elif scenario.numerics.integrator != "rk4":
        problem = ("numerics", "integrator"), "a target's body is integrated with rk4 only: set integrator rk4"
    if problem is not None:
        loc, message = problem
        detail = InitErrorDetails(
            type=PydanticCustomError("value_error", "{message}", {"message": message}), loc=loc, input=None
        )
        raise ValidationError.from_exception_data(title, [detail])


def set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set ``data[a][b][c] = value`` for ``path = "a.b.c"``, checking each part exists in the scenario."""
    parts = path.split(".")
    node: Any = data
    model: type[BaseModel] = Scenario
    for depth, part in enumerate(parts):
        fields = model.model_fields
        if part not in fields:
            where = ".".join(parts[:depth]) or "the scenario"
            raise ValueError(f"unknown parameter {path!r}: {where} has no field {part!r}; "
                             f"its fields: {', '.join(fields)}")
        if depth == len(parts) - 1:
            node[part] = value
            return
        annotation = fields[part].annotation
        sub_model = _model_of(annotation)
        if sub_model is None:
            raise ValueError(f"unknown parameter {path!r}: {'.'.join(parts[: depth + 1])} is not a section")
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
        model = sub_model


def _value_at(scenario: Scenario, path: str) -> Any:
    try:
        return get_path(scenario.model_dump(), path)
    except (KeyError, TypeError):
        return None


def get_path(data: dict[str, Any], path: str) -> Any:
    """``data[a][b][c]`` for ``path = "a.b.c"``; ``KeyError`` if absent."""
    node: Any = data
    for part in path.split("."):
        node = node[part]
    return node


def _model_of(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        if isinstance(arg, type) and issubclass(arg, BaseModel):
            return arg
    return None
