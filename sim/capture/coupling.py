"""The target's part of the mass-spring engine's force evaluation and Runge-Kutta step (compiled), and the
packing of the target's arrays for the kernels.

The engine carries a tuple ``target`` (layout ``T_*``) through its kernels. With ``params[P_ACTIVE] == 0``
(no target in the scenario) none of it is touched and the net's arithmetic is exactly the deployment-only
run's. The body is integrated with the same classical RK4 stages as the nodes, from the same force
evaluations, so that the contact's action and reaction enter both at the same instants.
"""

import math

import numpy as np

from sim.capture.contact import (
    CONTACT_HORIZON,
    P_ACTIVE,
    P_BALLISTIC,
    P_BODY_INVERSE_MASS,
    P_BOUND,
    P_CABLE_RADIUS,
    P_EXPONENT,
    P_INERTIA,
    P_MASS,
    P_OMEGA_DT,
    P_REFINE,
    P_REFLECTIVE,
    P_SIZE,
    P_STEP,
    P_STIFFNESS,
    contact_forces,
    contact_stiffness,
    reduced_mass,
)
from sim.capture.geometry import segment_to_point
from sim.capture.rigid_body import BODY_SIZE, body_rate, kinetic_energy, normalise_attitude
from sim.jit import njit
from sim.orbit.node_forces import ENV_CONST, node_acceleration, setting

(T_PARAMS, T_RADIUS, T_NODE_MEMORY, T_SPRING_MEMORY, T_BODY, T_STAGE, T_RATES, T_FORCE, T_TORQUE, T_BMASS,
 T_BBALLISTIC, T_BREFLECTIVE, T_BACC, T_STATS, T_SCRATCH, T_NODE_STIFFNESS, T_CONTACT_MASS, T_OUTCODE,
 T_NODE_ENERGY, T_SPRING_ENERGY, T_CANDIDATES, T_SPRING_CANDIDATES, T_CANDIDATE_COUNT, T_NEAR, T_NEAR_SPRINGS,
 T_NEAR_COUNT, T_ORIGIN, T_NEAR_SKIN) = range(28)

# Layout of the statistics vector ``target[T_STATS]``, kept by the start-of-step force evaluations.
S_FORCE_MAX, S_COUNT_MAX = 0, 1  # largest total normal force [N] and contact count over the current sample
S_TIME, S_FIRST_TIME = 2, 3  # time of the current step's start [s]; of the first one in contact (-1: none)
S_PEAK = 4  # largest total normal force over the run [N]
STATS_SIZE = 5

NEAR_SPEED_FACTOR = 3.0
"""An output interval takes the contact step if a point of the net, at this many times its speed relative to
the body, could reach the body's bounding sphere within the interval [-]."""

NEAR_MARGIN = 0.01
"""... or is within this distance of it [m]."""


@njit(cache=True)
def active(target):
    return target[T_PARAMS][P_ACTIVE] != 0.0


@njit(cache=True, error_model="numpy")
def target_derivative(pos, vel, chaser_r, chaser_v, springs, env, target, stage, update, force):
    """Contact forces on the nodes (added to ``force`` [N]) and the body's rate into ``target[T_RATES][stage]``
    (state: the body at the step's start for stage 0, else the stage state). Returns (dissipated power [W],
    external power on the body [W], contact energy [J], total normal force [N], contacts)."""
    params = target[T_PARAMS]
    body = target[T_BODY] if stage == 0 else target[T_STAGE]
    body_force = target[T_FORCE]
    body_torque = target[T_TORQUE]
    dissipated, energy, total, count = contact_forces(
        pos, vel, target[T_CONTACT_MASS], springs, target[T_RADIUS], target[T_NODE_STIFFNESS], params, body,
        target[T_NODE_MEMORY], target[T_SPRING_MEMORY], update, force, body_force, body_torque, target[T_OUTCODE],
        target[T_NODE_ENERGY], target[T_SPRING_ENERGY], stage == 0, target[T_CANDIDATES],
        target[T_SPRING_CANDIDATES], target[T_CANDIDATE_COUNT], target[T_NEAR], target[T_NEAR_SPRINGS],
        target[T_NEAR_COUNT], target[T_ORIGIN], target[T_NEAR_SKIN],
    )
    bacc = target[T_BACC]
    # The body's environment as sim.orbit.node_forces.environment gives a one-node net (its sums from 0, the
    # same bits), without that function's scratch array: nothing here allocates (the mass-spring sample loop
    # that calls this is compiled without numba's runtime).
    switches, chaser, field = setting(chaser_r, chaser_v, env)
    ax, ay, az, power = node_acceleration(
        body[0], body[1], body[2], body[3], body[4], body[5], target[T_BMASS][0], target[T_BBALLISTIC][0],
        target[T_BREFLECTIVE][0], chaser, field, switches,
    )
    bacc[0, 0] = 0.0 + ax
    bacc[0, 1] = 0.0 + ay
    bacc[0, 2] = 0.0 + az
    external = 0.0 + power
    # perturbations.constant_acceleration is a test force on the net's nodes only: take it off the body.
    for k in range(3):
        bacc[0, k] -= env[ENV_CONST + k]
        external -= params[P_MASS] * env[ENV_CONST + k] * body[3 + k]
    body_rate(body, body_force, body_torque, params[P_MASS], params[P_INERTIA:P_INERTIA + 3], bacc[0],
              target[T_RATES][stage])
    if update:
        stats = target[T_STATS]
        stats[S_FORCE_MAX] = max(stats[S_FORCE_MAX], total)
        stats[S_COUNT_MAX] = max(stats[S_COUNT_MAX], float(count))
        stats[S_PEAK] = max(stats[S_PEAK], total)
        if count > 0 and stats[S_FIRST_TIME] < 0.0:
            stats[S_FIRST_TIME] = stats[S_TIME]
    return dissipated, external, energy, total, count


@njit(cache=True, error_model="numpy")
def stage_body(target, stage, h):
    """Stage state: body at the step's start plus ``h`` times the rate of ``stage``."""
    body = target[T_BODY]
    rate = target[T_RATES][stage]
    out = target[T_STAGE]
    for k in range(BODY_SIZE):
        out[k] = body[k] + h * rate[k]


@njit(cache=True, error_model="numpy")
def finish_body(target, dt):
    """The RK4 update of the body from its four stage rates, then the quaternion normalised."""
    body = target[T_BODY]
    r = target[T_RATES]
    sixth = dt / 6.0
    for k in range(BODY_SIZE):
        body[k] += sixth * (r[0, k] + 2.0 * r[1, k] + 2.0 * r[2, k] + r[3, k])
    normalise_attitude(body)
    target[T_STATS][S_TIME] += dt


@njit(cache=True, error_model="numpy")
def steps_in_interval(pos, vel, mass, springs, target, interval, steps):
    """Steps for the next output interval of ``interval`` [s]: at least ``steps``, and enough that
    ``omega dt <= params[P_OMEGA_DT]`` (``CONTACT_OMEGA_DT``) for ``omega`` a bound on the highest frequency of
    the contacts the net could make within it.

    A node or a cable segment could make one if it could reach the body's bounding sphere within the interval
    at ``NEAR_SPEED_FACTOR`` times its speed relative to the body (``NEAR_*``). That contact's stiffness is
    ``contact_stiffness`` at the deepest penetration its contact energy at the last step's start plus the
    kinetic energy of its contact mass at that speed could reach. Contact mass, for that energy: a node's share
    ``m_i / k_i`` (``node_contact_mass``), a bullet's whole mass (its own contact is stiffer than its cables' by
    ``contact.bullet_stiffness / K``), a segment the lighter share of its ends, each paired with the body's
    (``contact.reduced_mass``).

    The bound (:func:`contact_frequency_bound`): each node carries the stiffness of its own contact and of the
    segments it ends, the body that of all of them; ``omega = sqrt(max_i S_i / m_i) + sqrt(S_B / M_n)``. An
    interval longer than ``CONTACT_HORIZON`` in which some point is near takes the a-priori step instead,
    ``steps * params[P_REFINE]`` (``contact_step_limit``). Sets ``params[P_STEP]``, the step the contact's
    viscous caps use."""
    params = target[T_PARAMS]
    body = target[T_BODY]
    cx, cy, cz = body[0], body[1], body[2]
    spin = np.sqrt(body[10] ** 2 + body[11] ** 2 + body[12] ** 2) * params[P_BOUND]
    reach = params[P_BOUND] + NEAR_MARGIN
    speed = target[T_SCRATCH][:, 0]
    load = target[T_SCRATCH][:, 1]
    share = target[T_CONTACT_MASS]
    node_stiffness = target[T_NODE_STIFFNESS]
    node_energy = target[T_NODE_ENERGY]
    spring_energy = target[T_SPRING_ENERGY]
    cable_stiffness = params[P_STIFFNESS]
    exponent = params[P_EXPONENT]
    inverse_body_mass = params[P_BODY_INVERSE_MASS]
    body_load = 0.0
    for i in range(pos.shape[0]):
        u = np.sqrt((vel[i, 0] - body[3]) ** 2 + (vel[i, 1] - body[4]) ** 2 + (vel[i, 2] - body[5]) ** 2) + spin
        speed[i] = u
        load[i] = 0.0
        gap = np.sqrt((pos[i, 0] - cx) ** 2 + (pos[i, 1] - cy) ** 2 + (pos[i, 2] - cz) ** 2)
        if node_stiffness[i] > 0.0 and gap - target[T_RADIUS][i] < reach + NEAR_SPEED_FACTOR * u * interval:
            m = reduced_mass(share[i] if node_stiffness[i] <= cable_stiffness else mass[i], inverse_body_mass)
            v = NEAR_SPEED_FACTOR * u
            k = contact_stiffness(node_stiffness[i], exponent, node_energy[i] + 0.5 * m * v * v)
            load[i] += k
            body_load += k
    for s in range(springs.shape[0]):
        a = springs[s, 0]
        b = springs[s, 1]
        gap = np.sqrt(segment_to_point(pos, a, b, cx, cy, cz))
        u = max(speed[a], speed[b])
        if gap - params[P_CABLE_RADIUS] < reach + NEAR_SPEED_FACTOR * u * interval:
            m = reduced_mass(min(share[a], share[b]), inverse_body_mass)
            v = NEAR_SPEED_FACTOR * u
            k = contact_stiffness(cable_stiffness, exponent, spring_energy[s] + 0.5 * m * v * v)
            load[a] += k
            load[b] += k
            body_load += k
    # body_load > 0: some contact near could penetrate (the rule per contact had this as its omega > 0).
    if body_load > 0.0 and interval > CONTACT_HORIZON * (1.0 + 1e-9):
        steps = steps * int(params[P_REFINE])
    elif body_load > 0.0:
        omega = contact_frequency_bound(load, mass, body_load, inverse_body_mass)
        steps = max(steps, int(math.ceil(interval * omega / params[P_OMEGA_DT] - 1e-9)))
    params[P_STEP] = interval / steps
    return steps


@njit(cache=True, error_model="numpy")
def contact_frequency_bound(load, mass, body_load, inverse_body_mass):
    """An upper bound [rad/s] on the highest angular frequency of the net's points and the body held by their
    contacts alone: ``sqrt(max_i S_i / m_i) + sqrt(S_B / M_n)``, ``load`` (n,) the stiffnesses S_i [N/m] of the
    contacts on point i (of ``mass`` (n,) [kg]), ``body_load`` S_B [N/m] their sum on the body, whose mass along
    a contact's normal is ``1 / inverse_body_mass``.

    Why a bound: contact c (stiffness k_c) stores ``k_c (w_c . x - X)^2 / 2`` for the displacements x of the
    points it acts on (weights w_c >= 0 summing to 1: a node's own contact, or a segment's two ends) and X of
    the body. With ``(a - b)^2 <= (1 + e) a^2 + (1 + 1/e) b^2`` and ``(w . x)^2 <= sum_j w_j x_j^2``, the
    Rayleigh quotient of the stiffness over the kinetic metric is at most ``(1 + e) max_i S_i / m_i +
    (1 + 1/e) S_B / M_n``, least at the square of the sum of the roots. For one contact against a heavy body it
    is that contact's ``sqrt(k / m)``; it counts every contact a point takes part in, and the coupled mode of a
    light body held by many contacts (``S_B / M_n``), which a bound per contact misses."""
    highest = 0.0
    for i in range(load.shape[0]):
        if load[i] > 0.0:
            highest = max(highest, load[i] / mass[i])
    return math.sqrt(highest) + math.sqrt(body_load * inverse_body_mass)


@njit(cache=True, error_model="numpy")
def measure_target(pos, vel, chaser_r, chaser_v, springs, env, target):
    """At a sample: (kinetic energy of the body [J], contact energy [J]), without touching the memory."""
    scratch = target[T_SCRATCH]
    _, _, energy, _, _ = target_derivative(pos, vel, chaser_r, chaser_v, springs, env, target, 0, False, scratch)
    params = target[T_PARAMS]
    return kinetic_energy(target[T_BODY], params[P_MASS], params[P_INERTIA:P_INERTIA + 3]), energy


def inactive_target():
    """The placeholder tuple of a run without a target (never read by the kernels)."""
    return pack(np.zeros(P_SIZE), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(BODY_SIZE), np.ones(1))


def pack(params, node_radius, node_stiffness, spring_memory, body, contact_mass):
    """The kernels' target tuple (``T_*``) from its parameters and initial body state; work arrays allocated.
    ``contact_mass`` (n,): each node's mass per contact it can take part in [kg] (``node_contact_mass``)."""
    node_count = contact_mass.size
    return (
        params, node_radius, np.zeros(node_count), spring_memory, body, np.zeros(BODY_SIZE),
        np.zeros((4, BODY_SIZE)), np.zeros(3), np.zeros(3),
        np.array([params[P_MASS] if params[P_MASS] > 0 else 1.0]), np.array([params[P_BALLISTIC]]),
        np.array([params[P_REFLECTIVE]]), np.zeros((1, 3)), np.array([0.0, 0.0, 0.0, -1.0, 0.0]),
        np.zeros((node_count, 3)), node_stiffness, contact_mass, np.zeros(node_count, dtype=np.int64),
        np.zeros(node_count), np.zeros(spring_memory.size), np.zeros(node_count, dtype=np.int64),
        np.zeros(spring_memory.size, dtype=np.int64), np.zeros(2, dtype=np.int64),
        np.zeros(node_count, dtype=np.int64), np.zeros(spring_memory.size, dtype=np.int64),
        np.zeros(2, dtype=np.int64), np.zeros((node_count + 1, 3)), np.array([-1.0]),
    )


def target_arrays(scenario, model, environment, time_step):
    """The kernels' target tuple for ``scenario`` (with a target) and the engine's ``model``: the body's state
    at the shot in the nodes' frame (relative ECI), its parameters and the contact law's."""
    from scipy.spatial.transform import Rotation

    from sim.capture.contact import (
        CONTACT_OMEGA_DT,
        P_BODY_INVERSE_MASS,
        P_BOUND,
        P_CABLE_RADIUS,
        P_DAMPING,
        P_DIMS,
        P_EXPONENT,
        P_FRICTION,
        P_FRICTION_SPEED,
        P_MIN_SPEED,
        P_SHAPE,
        P_STIFFNESS,
        contact_refinement,
        damping_constant,
        node_contacts,
    )
    from sim.capture.geometry import SHAPES
    from sim.capture.rigid_body import BODY_OMEGA, BODY_POS, BODY_QUAT, BODY_VEL
    from sim.net import target_centre_at_shot

    target, contact = scenario.target, scenario.contact
    params = np.zeros(P_SIZE)
    params[P_ACTIVE] = 1.0
    params[P_SHAPE] = SHAPES[target.shape]
    params[P_DIMS:P_DIMS + 3] = target.dimensions()
    params[P_MASS] = target.mass
    params[P_INERTIA:P_INERTIA + 3] = target.principal_inertia()
    area = target.mean_projected_area()
    params[P_BALLISTIC] = target.drag_coefficient * area / target.mass
    params[P_REFLECTIVE] = target.reflectivity * area / target.mass
    params[P_STIFFNESS] = contact.stiffness
    params[P_EXPONENT] = contact.exponent
    params[P_DAMPING] = damping_constant(contact.damping_law, contact.restitution)
    params[P_MIN_SPEED] = contact.min_impact_speed
    params[P_FRICTION] = contact.friction
    params[P_FRICTION_SPEED] = contact.friction_speed
    params[P_CABLE_RADIUS] = 0.5 * scenario.net.cable_diameter
    params[P_BOUND] = target.bounding_radius()
    params[P_STEP] = time_step
    params[P_OMEGA_DT] = CONTACT_OMEGA_DT
    params[P_REFINE] = contact_refinement(scenario, time_step)
    params[P_BODY_INVERSE_MASS] = 1.0 / target.contact_mass()

    centre = target_centre_at_shot(scenario)
    position, velocity = environment.to_relative_eci(centre[None], np.asarray(target.velocity, dtype=float)[None])
    _, _, rotation, _ = environment.frames(np.zeros(1))
    body_to_eci = Rotation.from_matrix(rotation[0]) * target.rotation()
    qx, qy, qz, qw = body_to_eci.as_quat()
    body = np.zeros(BODY_SIZE)
    body[BODY_POS:BODY_POS + 3] = position[0]
    body[BODY_VEL:BODY_VEL + 3] = velocity[0]
    body[BODY_QUAT:BODY_QUAT + 4] = (qw, qx, qy, qz)
    body[BODY_OMEGA:BODY_OMEGA + 3] = target.angular_velocity
    radius, stiffness = node_contacts(model, 0.5 * scenario.net.cable_diameter, contact)
    contacts_per_node = np.bincount(model.springs.ravel(), minlength=model.mass.size) + (stiffness > 0)
    contact_mass = model.mass / np.maximum(contacts_per_node, 1)
    return pack(params, radius, stiffness, np.zeros(model.springs.shape[0]), body, contact_mass)


# Layout of the per-sample contact rows.
C_FORCE, C_COUNT = 0, 1  # largest total normal force [N] and contact count over the interval
C_FIRST_TIME, C_STEPS = 2, 3  # start of the first step in contact [s] (-1: none yet); steps in the interval
CONTACT_ROW = 4


@njit(cache=True)
def record_sample(target, s, out_body, out_contact, steps):
    """Write sample ``s``: the body's state and the contact row (``C_*``); start the next interval."""
    stats = target[T_STATS]
    body = target[T_BODY]
    for k in range(BODY_SIZE):
        out_body[s, k] = body[k]
    out_contact[s, C_FORCE] = stats[S_FORCE_MAX]
    out_contact[s, C_COUNT] = stats[S_COUNT_MAX]
    out_contact[s, C_FIRST_TIME] = stats[S_FIRST_TIME]
    out_contact[s, C_STEPS] = steps
    stats[S_FORCE_MAX] = 0.0
    stats[S_COUNT_MAX] = 0.0
