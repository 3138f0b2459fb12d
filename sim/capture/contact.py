"""Net-target contact: the force law and the pass over the net's nodes and cable segments (compiled), and
the contact's explicit step limit.

**Normal force** (Hunt & Crossley 1975, with the damping of Lankarani & Nikravesh 1990 by default; the
family is reviewed by Gilardi & Sharf 2002): ``F_n = max(K delta^n (1 + D delta'), 0)`` for a penetration
``delta = r_c - f > 0``, ``f`` the signed distance of the contact point to the surface and ``r_c`` the
contact radius (half the cable diameter; ``contact.bullet_radius`` for bullets). ``D = 3 (1 - e^2) / (4 v0)``
(Lankarani-Nikravesh) or ``3 (1 - e) / (2 v0)`` (Hunt-Crossley), with ``v0`` the penetration rate when the
contact began (remembered per node and per segment at the start of each step; not below
``contact.min_impact_speed``, and not below the current ``|delta'|``, so that a contact struck again harder
is damped as that impact and the damping force stays within ``D v0`` of the elastic force). The force never
pulls.

**Friction**: regularised Coulomb, ``F_t = -mu F_n v_t / max(|v_t|, v_eps)``, ``v_t`` the tangential velocity
of the contact point relative to the body's surface point; viscous below ``v_eps`` (no stick state).

**What the explicit step can integrate**: the viscous coefficients (normal damping ``K delta^n D`` and the
friction's ``mu F_n / v_eps``) are capped at ``m / dt`` for the contact's mass ``m`` (the node's; for a
segment ``1 / ((1-t)^2/m_a + t^2/m_b)``) and the step ``dt``: above it RK4 would amplify, not damp. The cap
raises the friction's regularisation speed to ``mu F_n dt / m`` on a light node pressed hard (a knot with
1000 N at dt = 2e-5 s: 9 m/s), i.e. slip that one step cannot stop is not stopped within that step.

**Where**: every cable segment at its point closest to the surface (the minimum of the signed distance
over the closed segment; convex bodies have one), with the cable's radius, so that a target smaller than a
mesh cannot pass between knots; and every bullet as a sphere of ``contact.bullet_radius`` with its own
stiffness (a node without cables, as in tests, is a point with the cable's radius and stiffness). A
segment's force acts at its closest point ``s = a + t (b - a)`` and is shared ``(1 - t)`` to a and ``t`` to b,
so that the force and moment on the net equal those of the single force at ``s``. Knots have no contact of
their own: a knot pressed on the body is the closest point of each of its cables, so it gets up to four
segment contacts; per unit of node mass that is the stiffness ``K / (m_c / 2 n)`` for every knot and
interior point (each carries half of each attached segment), which is what the step limit uses. Each
segment's penetration is a continuous function of the node positions, so contacts switch on and off without
jumps in force or stored energy.

**Balance**: the body receives ``-F`` at the contact point of the net (node position, or ``s``); with the
moment taken about its centre from that point, the net + target total linear and angular momentum are
unchanged by contact (exactly per force evaluation).

**Energy**: the elastic part stores ``U = K delta^(n+1) / (n+1)``; the damping and friction power is
returned as dissipated, so the energy balance of the run stays closed.
"""

import math

import numpy as np
from numba import njit

from sim.capture.geometry import SHAPE_SPHERE, point_distance, segment_minimum
from sim.capture.rigid_body import BODY_OMEGA, BODY_POS, BODY_QUAT, BODY_VEL, to_body, to_world

# Layout of the target's parameter vector ``params``.
P_ACTIVE, P_SHAPE = 0, 1
P_DIMS = 2  # 2, 3, 4: shape parameters (see sim.capture.geometry) [m]
P_MASS = 5  # [kg]
P_INERTIA = 6  # 6, 7, 8: principal moments [kg m^2]
P_BALLISTIC, P_REFLECTIVE = 9, 10  # Cd A / m, Cr A / m [m^2/kg]
P_STIFFNESS, P_EXPONENT = 11, 12  # K [N/m^n], n [-]
P_DAMPING = 13  # D v0 [-]: 3 (1 - e^2) / 4 or 3 (1 - e) / 2
P_MIN_SPEED = 14  # [m/s]
P_FRICTION, P_FRICTION_SPEED = 15, 16  # mu [-], v_eps [m/s]
P_CABLE_RADIUS = 17  # contact radius of cable segments [m]
P_BOUND = 18  # bounding radius of the body [m]
P_STEP = 19  # the integration step in use [s] (set by the step loop)
P_REFINE = 20  # steps per base step in output intervals where the net is near the body [-]
P_SIZE = 21


@njit(cache=True, error_model="numpy")
def normal_force(stiffness, exponent, damping, depth, depth_rate):
    """Hunt-Crossley normal force ``max(K delta^n (1 + D delta'), 0)`` [N] and its elastic part ``K delta^n``."""
    elastic = stiffness * depth**exponent
    return max(elastic * (1.0 + damping * depth_rate), 0.0), elastic


@njit(cache=True, error_model="numpy")
def _contact(params, stiffness, body, wwx, wwy, wwz, px, py, pz, vx, vy, vz, radius, memory, update, mass):
    """One contact of a point of the net at ECI-relative position p with velocity v against the body.

    Returns (force on the net point (3), lever arm p - centre (3), dissipated power [W], stored energy [J],
    normal force [N], new memory); a zero force and ``touching = False`` when there is no penetration.
    """
    q = body[BODY_QUAT:BODY_QUAT + 4]
    rx = px - body[BODY_POS]
    ry = py - body[BODY_POS + 1]
    rz = pz - body[BODY_POS + 2]
    bx, by, bz = to_body(q, rx, ry, rz)
    f, nbx, nby, nbz = point_distance(int(params[1]), params[P_DIMS:P_DIMS + 3], bx, by, bz)
    depth = radius - f
    if depth <= 0.0:
        return False, 0.0, 0.0, 0.0, rx, ry, rz, 0.0, 0.0, 0.0, 0.0
    nx, ny, nz = to_world(q, nbx, nby, nbz)
    # Velocity of the net point relative to the body's material point at the same place.
    ux = vx - (body[BODY_VEL] + wwy * rz - wwz * ry)
    uy = vy - (body[BODY_VEL + 1] + wwz * rx - wwx * rz)
    uz = vz - (body[BODY_VEL + 2] + wwx * ry - wwy * rx)
    normal_speed = ux * nx + uy * ny + uz * nz
    depth_rate = -normal_speed
    v0 = memory if memory > 0.0 else max(depth_rate, params[P_MIN_SPEED])
    if update and memory <= 0.0:
        memory = v0
    exponent = params[P_EXPONENT]
    # A contact hit again faster than it began is damped as that faster impact: |D delta'| stays below D v0,
    # so the damping force never exceeds (D v0) times the elastic one (and stays within the explicit step).
    v0 = max(v0, abs(depth_rate))
    # Viscous coefficients the explicit step can integrate: c dt / m <= 1 for the contact's mass ``mass``.
    reach = mass / params[P_STEP]
    elastic = stiffness * depth**exponent
    damping = min(params[P_DAMPING] / v0, reach / max(elastic, 1e-300))
    fn, elastic = normal_force(stiffness, exponent, damping, depth, depth_rate)
    tx = ux - normal_speed * nx
    ty = uy - normal_speed * ny
    tz = uz - normal_speed * nz
    slip = math.sqrt(tx * tx + ty * ty + tz * tz)
    ft = -params[P_FRICTION] * fn / max(slip, params[P_FRICTION_SPEED], params[P_FRICTION] * fn / reach)
    fx = fn * nx + ft * tx
    fy = fn * ny + ft * ty
    fz = fn * nz + ft * tz
    power = fx * ux + fy * uy + fz * uz
    dissipated = -(power + elastic * depth_rate)
    energy = stiffness * depth ** (exponent + 1.0) / (exponent + 1.0)
    return True, fx, fy, fz, rx, ry, rz, dissipated, energy, fn, memory


@njit(cache=True, error_model="numpy")
def contact_forces(pos, vel, mass, springs, node_radius, node_stiffness, params, body, node_memory, spring_memory,
                   update, force, body_force, body_torque):
    """Add the contact forces on the net's nodes to ``force`` (n, 3) [N]; write the reaction on the body
    (``body_force`` [N], ``body_torque`` about its centre [N m], ECI axes).

    Contacts: every cable segment (``springs``) at its point closest to the surface, with the cable's radius
    and ``params[P_STIFFNESS]``; and the nodes with ``node_stiffness > 0`` (the bullets; isolated points) with
    their own radius and stiffness. ``update``: the state is the start of a step: remember the impact speed
    of new contacts and forget ended ones. Returns (dissipated power [W], stored contact energy [J], total
    normal force [N], number of contacts).
    """
    q = body[BODY_QUAT:BODY_QUAT + 4]
    cx, cy, cz = body[BODY_POS], body[BODY_POS + 1], body[BODY_POS + 2]
    wwx, wwy, wwz = to_world(q, body[BODY_OMEGA], body[BODY_OMEGA + 1], body[BODY_OMEGA + 2])
    bound = params[P_BOUND]
    for k in range(3):
        body_force[k] = 0.0
        body_torque[k] = 0.0
    dissipated = 0.0
    energy = 0.0
    total = 0.0
    count = 0
    for i in range(pos.shape[0]):
        stiffness = node_stiffness[i]
        if stiffness <= 0.0:
            continue
        reach = bound + node_radius[i]
        dx = pos[i, 0] - cx
        dy = pos[i, 1] - cy
        dz = pos[i, 2] - cz
        if dx * dx + dy * dy + dz * dz >= reach * reach:
            if update:
                node_memory[i] = 0.0
            continue
        touching, fx, fy, fz, rx, ry, rz, d, e, fn, memory = _contact(
            params, stiffness, body, wwx, wwy, wwz, pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], vel[i, 1],
            vel[i, 2], node_radius[i], node_memory[i], update, mass[i],
        )
        if update:
            node_memory[i] = memory if touching else 0.0
        if not touching:
            continue
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        _react(body_force, body_torque, fx, fy, fz, rx, ry, rz)
        dissipated += d
        energy += e
        total += fn
        count += 1
    radius = params[P_CABLE_RADIUS]
    stiffness = params[P_STIFFNESS]
    reach = bound + radius
    shape = int(params[P_SHAPE])
    dims = params[P_DIMS:P_DIMS + 3]
    for s in range(springs.shape[0]):
        a = springs[s, 0]
        b = springs[s, 1]
        # Distance of the body's centre to the segment: a cheap test that rejects nearly every segment.
        ex = pos[b, 0] - pos[a, 0]
        ey = pos[b, 1] - pos[a, 1]
        ez = pos[b, 2] - pos[a, 2]
        ax = pos[a, 0] - cx
        ay = pos[a, 1] - cy
        az = pos[a, 2] - cz
        length2 = ex * ex + ey * ey + ez * ez
        t = 0.0 if length2 < 1e-300 else min(max(-(ax * ex + ay * ey + az * ez) / length2, 0.0), 1.0)
        gx = ax + t * ex
        gy = ay + t * ey
        gz = az + t * ez
        if gx * gx + gy * gy + gz * gz >= reach * reach:
            if update:
                spring_memory[s] = 0.0
            continue
        if shape != SHAPE_SPHERE:
            pax, pay, paz = to_body(q, ax, ay, az)
            sbx, sby, sbz = to_body(q, ex, ey, ez)
            t = segment_minimum(shape, dims, pax, pay, paz, pax + sbx, pay + sby, paz + sbz, radius)
            if t < 0.0:
                if update:
                    spring_memory[s] = 0.0
                continue
        touching, fx, fy, fz, rx, ry, rz, d, e, fn, memory = _contact(
            params, stiffness, body, wwx, wwy, wwz,
            pos[a, 0] + t * ex, pos[a, 1] + t * ey, pos[a, 2] + t * ez,
            vel[a, 0] + t * (vel[b, 0] - vel[a, 0]), vel[a, 1] + t * (vel[b, 1] - vel[a, 1]),
            vel[a, 2] + t * (vel[b, 2] - vel[a, 2]),
            radius, spring_memory[s], update, 1.0 / ((1.0 - t) ** 2 / mass[a] + t * t / mass[b]),
        )
        if update:
            spring_memory[s] = memory if touching else 0.0
        if not touching:
            continue
        wa = 1.0 - t
        force[a, 0] += wa * fx
        force[a, 1] += wa * fy
        force[a, 2] += wa * fz
        force[b, 0] += t * fx
        force[b, 1] += t * fy
        force[b, 2] += t * fz
        _react(body_force, body_torque, fx, fy, fz, rx, ry, rz)
        dissipated += d
        energy += e
        total += fn
        count += 1
    return dissipated, energy, total, count


@njit(cache=True, error_model="numpy")
def _react(body_force, body_torque, fx, fy, fz, rx, ry, rz):
    """The body's share of a contact: ``-F`` applied at lever arm r from its centre."""
    body_force[0] -= fx
    body_force[1] -= fy
    body_force[2] -= fz
    body_torque[0] -= ry * fz - rz * fy
    body_torque[1] -= rz * fx - rx * fz
    body_torque[2] -= rx * fy - ry * fx


def damping_constant(law: str, restitution: float) -> float:
    """``D v0`` [-] of the damping law: Lankarani-Nikravesh ``3 (1 - e^2) / 4``, Hunt-Crossley ``3 (1 - e) / 2``."""
    if law == "hunt_crossley":
        return 1.5 * (1.0 - restitution)
    return 0.75 * (1.0 - restitution**2)


def peak_penetration(stiffness: float, exponent: float, mass: float, speed: float) -> float:
    """Largest penetration [m] of an undamped impact of a point of ``mass`` [kg] at ``speed`` [m/s] on a fixed
    body: ``m v^2 / 2 = K delta^(n+1) / (n+1)``."""
    return ((exponent + 1.0) * mass * speed * speed / (2.0 * stiffness)) ** (1.0 / (exponent + 1.0))


CONTACT_OMEGA_DT = 1.0
"""Largest ``omega dt`` of the stiffest contact in the steps where the net is near the body [-]: RK4 is stable
to 2.83, but an impact lasting ~pi / omega must take several steps for its restitution and energy to be
right (at 1.0 the default net's energy balance closes to ~1e-3 through a capture)."""

WHIP_FACTOR = 5.0
"""Impact speed of the net's light inner knots over the shooting speed [-]: they are whipped ahead of the
bullets at the peak (about 50 m/s for a 10 m/s shot of the default net)."""


def contact_step_limit(scenario) -> float:
    """The integration step [s] near the target, ``inf`` without a target.

    A contact is a spring of stiffness ``dF/d delta = n K delta^(n-1)``; at the deepest penetration of a
    node hitting at ``v`` its frequency is ``omega = sqrt(n K delta^(n-1) / m)`` (``omega ~ v^0.2`` for
    n = 3/2). The step keeps ``omega dt <= CONTACT_OMEGA_DT`` for the cable's mass per segment contact
    ``m_c / (2 n)`` (see the module's docstring) with ``K``, and the bullets with their mass and
    ``contact.bullet_stiffness``, at ``v = WHIP_FACTOR`` times the approach speed (the bullets' speed plus
    the target's speed and its surface speed from spin). The engine takes this step only in the output
    intervals where some point of the net can reach the target (``sim.capture.coupling.steps_in_interval``):
    the net's flight before contact keeps the deployment's step.
    """
    target = getattr(scenario, "target", None)
    if target is None:
        return math.inf
    contact = scenario.contact
    net = scenario.net
    per_contact = 0.5 * net.cable_mass / net.segments_per_cable
    spin = math.sqrt(sum(w * w for w in target.angular_velocity)) * target.bounding_radius()
    speed = WHIP_FACTOR * (scenario.bullets.speed + math.sqrt(sum(v * v for v in target.velocity)) + spin)
    limit = math.inf
    for mass, stiffness in ((per_contact, contact.stiffness), (scenario.bullets.mass, contact.bullet_stiffness)):
        depth = peak_penetration(stiffness, contact.exponent, mass, speed)
        omega = math.sqrt(contact.exponent * stiffness * depth ** (contact.exponent - 1.0) / mass)
        limit = min(limit, CONTACT_OMEGA_DT / omega)
    return limit


def node_contacts(model, cable_radius: float, contact) -> tuple[np.ndarray, np.ndarray]:
    """(n,) contact radius [m] and stiffness [N/m^n] of each node's own contact: the bullets; nodes without
    cables (points, in tests) with the cable's; 0 stiffness (no contact of its own) for the other nodes."""
    n = model.mass.size
    radius = np.full(n, cable_radius)
    stiffness = np.zeros(n)
    stiffness[np.bincount(model.springs.ravel(), minlength=n) == 0] = contact.stiffness
    radius[model.bullets] = contact.bullet_radius
    stiffness[model.bullets] = contact.bullet_stiffness
    return radius, stiffness
