"""The scenario sections of a capture run: the target body (``target.*``) and the contact law (``contact.*``).

Both are optional in :class:`sim.scenario.Scenario`; without ``target`` a run is the deployment-only run.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, ValidationError, field_validator, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from sim.errors import field_error
from sim.section import Section

Vector3 = tuple[float, float, float]


def _bounded(value: Vector3, limit: float, what: str) -> Vector3:
    if max(abs(c) for c in value) > limit:
        raise ValueError(f"each component must lie within [-{limit:g}, {limit:g}] {what}")
    return value


class TargetConfig(Section):
    """A rigid debris object (SPEC section 9): sphere, cylinder (axis along body z) or box (edges along body
    x, y, z). Its centre starts at ``approach.target_distance`` along the travelling direction plus
    ``offset``; attitude, spin and velocity are given at the shot."""

    shape: Literal["sphere", "cylinder", "box"] = Field("sphere", description="Shape of the target body")
    radius: float | None = Field(
        None, gt=0.0, le=20.0, description="Radius of a sphere or cylinder [m]; required for those shapes"
    )
    length: float | None = Field(
        None, gt=0.0, le=50.0, description="Length of a cylinder along its body z axis [m]; required for a cylinder"
    )
    edges: Vector3 | None = Field(
        None, description="Edge lengths of a box along body x, y, z [m], each in (0, 50]; required for a box"
    )
    mass: float = Field(
        1000.0, gt=0.0, le=1e5,
        description="Mass of the target m_T [kg]; a target not much heavier than a bullet makes the contact step "
        "finer (each contact is resolved for the point and the body together), up to the work limit",
    )
    inertia: Vector3 | None = Field(
        None,
        description="Principal moments of inertia J1, J2, J3 about body x, y, z [kg m^2], each in (0, 1e7], each "
        "at most the sum of the other two, and J1 + J2 + J3 at most 2 M R^2 (R the bounding radius); default: the "
        "shape's at uniform density",
    )
    offset: Vector3 = Field(
        (0.0, 0.0, 0.0),
        description="LVLH offset of the target's centre from the point at target_distance on the travelling "
        "direction [m], each in [-100, 100]",
    )
    attitude: tuple[float, float, float, float] = Field(
        (1.0, 0.0, 0.0, 0.0),
        description="Unit quaternion (w, x, y, z) rotating body axes to LVLH axes at the shot [-]; normalised",
    )
    euler_angles: Vector3 | None = Field(
        None,
        description="Attitude as Z-Y-X Euler angles (yaw about LVLH z, then pitch about y, then roll about x), "
        "each in [-360, 360] [deg]; overrides attitude",
    )
    angular_velocity: Vector3 = Field(
        (0.0, 0.0, 0.0),
        description="Inertial angular velocity in body axes at the shot [rad/s], each in [-10, 10]",
    )
    velocity: Vector3 = Field(
        (0.0, 0.0, 0.0),
        description="Velocity of the centre relative to the chaser in LVLH axes at the shot [m/s], each in [-50, 50]",
    )
    drag_coefficient: float = Field(2.2, ge=0.0, le=5.0, description="Drag coefficient Cd of the target [-]")
    reflectivity: float = Field(1.3, ge=0.0, le=2.0, description="Radiation-pressure coefficient Cr of the target [-]")
    hold_time: float = Field(
        0.5, gt=0.0, le=10.0,
        description="Capture rule: how long the target's centre must stay inside the net's convex hull [s]",
    )
    hold_speed: float = Field(
        0.5, gt=0.0, le=10.0,
        description="Capture rule: largest mean speed of the net's centre of mass relative to the target's over "
        "the hold, its relative displacement over hold_time (the target has taken up the net's momentum); "
        "hold_speed * hold_time is also the margin by which the distance between the centres must rise and fall "
        "back for a net wrapped around the target to count as turned back by it [m/s]",
    )
    release_distance: float = Field(
        1.0, gt=0.0, le=100.0,
        description="Escape rule: after contact, the net has bounced off once every node is farther than this "
        "from the target's surface and moving away [m]",
    )

    @field_validator("edges", "inertia")
    @classmethod
    def _positive(cls, value: Vector3 | None, info) -> Vector3 | None:
        limit = 50.0 if info.field_name == "edges" else 1e7
        if value is not None and not all(0.0 < c <= limit for c in value):
            raise ValueError(f"each component must lie in (0, {limit:g}]")
        return value

    @field_validator("offset")
    @classmethod
    def _offset(cls, value: Vector3) -> Vector3:
        return _bounded(value, 100.0, "m")

    @field_validator("euler_angles")
    @classmethod
    def _angles(cls, value: Vector3 | None) -> Vector3 | None:
        return None if value is None else _bounded(value, 360.0, "deg")

    @field_validator("angular_velocity")
    @classmethod
    def _spin(cls, value: Vector3) -> Vector3:
        return _bounded(value, 10.0, "rad/s")

    @field_validator("velocity")
    @classmethod
    def _velocity(cls, value: Vector3) -> Vector3:
        return _bounded(value, 50.0, "m/s")

    @field_validator("attitude")
    @classmethod
    def _unit(cls, value: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        norm = math.sqrt(sum(c * c for c in value))
        if not 1e-6 < norm < 1e6:
            raise ValueError("the quaternion (w, x, y, z) must have a norm in (1e-6, 1e6)")
        return tuple(c / norm for c in value)

    @model_validator(mode="after")
    def _dimensions_of_shape(self) -> TargetConfig:
        needed = {"sphere": ("radius",), "cylinder": ("radius", "length"), "box": ("edges",)}[self.shape]
        missing = [name for name in needed if getattr(self, name) is None]
        if missing:  # reported at the missing field (target.length), as pydantic reports a missing field
            raise ValidationError.from_exception_data(type(self).__name__, [
                InitErrorDetails(type=PydanticCustomError("missing", "required for a {shape}", {"shape": self.shape}),
                                 loc=(name,), input=None)
                for name in missing
            ])
        return self

    @model_validator(mode="after")
    def _inertia_of_a_body(self) -> TargetConfig:
        """Given principal moments must be a rigid body's (each at most the sum of the other two) and one of
        ``target.mass`` within the target's bounding sphere (``J1 + J2 + J3 = 2 sum m r^2 <= 2 M R^2``), reported
        at target.inertia."""
        if self.inertia is None:
            return self
        j = self.inertia
        problem = None
        for k in range(3):
            others = j[(k + 1) % 3] + j[(k + 2) % 3]
            if j[k] > others * (1.0 + 1e-9):
                problem = (f"J{k + 1} = {j[k]:g} kg m^2 is above J{(k + 1) % 3 + 1} + J{(k + 2) % 3 + 1} = {others:g}: "
                           "no rigid body has these principal moments")
                break
        radius = self.bounding_radius()
        most = 2.0 * self.mass * radius * radius
        if problem is None and sum(j) > most * (1.0 + 1e-9):
            problem = (f"J1 + J2 + J3 = {sum(j):g} kg m^2 is above 2 M R^2 = {most:g} kg m^2, the most a body of "
                       f"target.mass {self.mass:g} kg within its bounding radius {radius:g} m can have")
        if problem:
            raise field_error(type(self).__name__, "inertia", problem, j)
        return self

    def dimensions(self) -> tuple[float, float, float]:
        """The kernels' shape parameters [m]: sphere (R, 0, 0); cylinder (R, L/2, 0); box (half edges)."""
        if self.shape == "sphere":
            return (self.radius, 0.0, 0.0)
        if self.shape == "cylinder":
            return (self.radius, 0.5 * self.length, 0.0)
        return tuple(0.5 * e for e in self.edges)

    def principal_inertia(self) -> tuple[float, float, float]:
        """J1, J2, J3 [kg m^2]: as given, or the shape's at uniform density."""
        if self.inertia is not None:
            return self.inertia
        m = self.mass
        if self.shape == "sphere":
            j = 0.4 * m * self.radius**2
            return (j, j, j)
        if self.shape == "cylinder":
            r, h = self.radius, self.length
            side = m * (3.0 * r * r + h * h) / 12.0
            return (side, side, 0.5 * m * r * r)
        a, b, c = self.edges
        return (m * (b * b + c * c) / 12.0, m * (a * a + c * c) / 12.0, m * (a * a + b * b) / 12.0)

    def contact_mass(self) -> float:
        """The body's mass along a contact's normal [kg], at its lowest over the surface: ``1 / M_n = 1 / M +
        (r x n)^T J^-1 (r x n)`` for a contact at ``r`` from the centre with normal ``n``. A sphere's normal
        passes through its centre (``M_n = M``); for the other shapes ``|r x n|`` is at most the bounding
        radius R and ``J^-1`` at most ``1 / J_min``: ``1 / M_n <= 1 / M + R^2 / J_min``."""
        if self.shape == "sphere":
            return self.mass
        return 1.0 / (1.0 / self.mass + self.bounding_radius() ** 2 / min(self.principal_inertia()))

    def bounding_radius(self) -> float:
        """Radius of the smallest sphere about the centre that holds the body [m]."""
        x, y, z = self.dimensions()
        if self.shape == "sphere":
            return x
        if self.shape == "cylinder":
            return math.hypot(x, y)
        return math.sqrt(x * x + y * y + z * z)

    def mean_projected_area(self) -> float:
        """Cross-section for drag and SRP [m^2]: the orientation average of a convex body's projected area,
        a quarter of its surface (Cauchy's formula), so that the forcing does not depend on the attitude."""
        if self.shape == "sphere":
            return math.pi * self.radius**2
        if self.shape == "cylinder":
            return 0.25 * (2.0 * math.pi * self.radius**2 + 2.0 * math.pi * self.radius * self.length)
        a, b, c = self.edges
        return 0.5 * (a * b + b * c + a * c)

    def rotation(self):
        """The body-to-LVLH attitude at the shot (:meth:`quaternion`) as a ``scipy.spatial.transform.Rotation``."""
        from scipy.spatial.transform import Rotation

        w, x, y, z = self.quaternion()
        return Rotation.from_quat([x, y, z, w])

    def quaternion(self) -> tuple[float, float, float, float]:
        """The body-to-LVLH attitude at the shot as a unit quaternion (w, x, y, z)."""
        if self.euler_angles is None:
            return self.attitude
        yaw, pitch, roll = (math.radians(a) for a in self.euler_angles)
        cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
        cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
        cr, sr = math.cos(roll / 2), math.sin(roll / 2)
        return (
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        )


class ContactConfig(Section):
    """Net-target contact (SPEC section 9): compliant normal force ``F_n = K delta^n (1 + D delta')`` of the
    Hunt & Crossley (1975) family with ``D`` from the coefficient of restitution (Lankarani & Nikravesh 1990
    by default), never pulling, and regularised Coulomb friction ``F_t = -mu F_n v_t / max(|v_t|, v_eps)``.

    The default stiffnesses keep the penetration of a cable or a bullet hitting at 10 m/s below half the
    1 mm cable's diameter (about 0.42 mm; a knot whipped at 50 m/s: 1.6 mm). Where the net is near the
    target the engine's step keeps ``omega dt <= 1`` for the contacts it can make
    (``sim.capture.coupling.steps_in_interval``; the hardest impact, a knot whipped at 50 m/s, needs
    ``sim.capture.contact.contact_step_limit``, 2.2e-5 s for the default net, scaling as ``K^-0.4``),
    elsewhere it keeps the deployment's step.
    """

    stiffness: float = Field(
        2e7, gt=0.0, le=1e13,
        description="Contact stiffness K of a cable segment [N/m^exponent] (N/m^1.5 for n = 1.5)",
    )
    bullet_stiffness: float = Field(
        3.5e10, gt=0.0, le=1e15, description="Contact stiffness of a bullet [N/m^exponent]",
    )
    exponent: float = Field(1.5, ge=1.0, le=2.0, description="Exponent n of the penetration (3/2: Hertz) [-]")
    restitution: float = Field(
        0.5, ge=0.0, le=1.0, description="Coefficient of restitution e of an impact, sets the damping D [-]"
    )
    damping_law: Literal["lankarani_nikravesh", "hunt_crossley", "flores"] = Field(
        "lankarani_nikravesh",
        description="D from e and the impact speed v0: lankarani_nikravesh D = 3 (1 - e^2) / (4 v0) and "
        "hunt_crossley D = 3 (1 - e) / (2 v0) (both derived for e near 1: e = 0.5 rebounds at 0.73 and 0.66); "
        "flores D = 8 (1 - e) / (5 e v0), which rebounds within 0.04 of e for any e",
    )
    min_impact_speed: float = Field(
        0.5, gt=0.0, le=100.0,
        description="Smallest impact speed v0 used in D [m/s]: slower contacts (resting, pressed) are damped as "
        "if hit at this speed, which keeps the damping within the explicit step's reach",
    )
    friction: float = Field(0.3, ge=0.0, le=2.0, description="Coulomb friction coefficient mu [-]")
    friction_speed: float = Field(
        0.1, gt=0.0, le=10.0,
        description="Regularisation speed v_eps of the friction [m/s]: below it friction is viscous; the explicit "
        "step needs mu F_n dt / (v_eps m) < 2 for a node of mass m pressed with F_n",
    )
    bullet_radius: float = Field(
        0.02, gt=0.0, le=1.0, description="Contact radius of a bullet [m] (knots and cables: half the cable diameter)"
    )
