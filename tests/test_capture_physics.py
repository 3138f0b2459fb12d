"""Capture physics against analytic solutions and conservation laws (SPEC section 9), tolerances stated."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sim import Scenario, simulate
from sim.capture import coupling
from sim.capture.contact import damping_constant, depth_power
from sim.capture.rigid_body import BODY_OMEGA, BODY_POS, BODY_QUAT, BODY_VEL
from tests.capture_points import lvlh_to_eci, point_model, run_points, scenario

FAR = [[100.0, 0.0, 0.0]]


def _rotation(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def test_free_tumbling_axisymmetric_cylinder_follows_the_torque_free_solution():
    """Torque-free axisymmetric body: omega_3 constant, (omega_1, omega_2) turning at
    lambda = omega_3 (J3 - J1) / J1 in body axes; energy and |h| constant. Tolerances: 1e-9 relative on the
    components after 2 s (RK4 error at the contact-limited step), 1e-12 on energy and |h|, |q| = 1 to 1e-14."""
    w0 = np.array([0.4, 0.0, 2.0])
    s = scenario({"shape": "cylinder", "radius": 0.5, "length": 2.0, "mass": 500.0, "angular_velocity": tuple(w0)},
                 numerics={"t_end": 2.0})
    result, stepper = run_points(s, point_model([1.0], FAR, [[0.0, 0.0, 0.0]]))
    j1, _, j3 = s.target.principal_inertia()
    rate = w0[2] * (j3 - j1) / j1
    t = result.time
    omega = result.target["angular_velocity"]
    expected = np.stack([w0[0] * np.cos(rate * t), w0[0] * np.sin(rate * t), np.full_like(t, w0[2])], axis=1)
    assert np.max(np.abs(omega - expected)) < 1e-9 * np.linalg.norm(w0)
    inertia = np.array(s.target.principal_inertia())
    energy = 0.5 * np.sum(inertia * omega**2, axis=1)
    assert np.max(np.abs(energy / energy[0] - 1)) < 1e-12
    body = stepper.target[coupling.T_BODY]
    h_world = _rotation(body[BODY_QUAT:BODY_QUAT + 4]) @ (inertia * body[BODY_OMEGA:BODY_OMEGA + 3])
    h0 = _rotation(np.array(s.target.quaternion())) @ (inertia * w0)  # body = LVLH = ECI rotation aside
    assert abs(np.linalg.norm(h_world) / np.linalg.norm(h0) - 1) < 1e-12
    assert abs(np.linalg.norm(body[BODY_QUAT:BODY_QUAT + 4]) - 1) < 1e-14
    assert result.metrics.first_contact_time is None and result.metrics.capture_outcome == "undecided"


def _momenta(stepper):
    m = stepper.model.mass
    pos, vel = stepper.position, stepper.velocity
    body = stepper.target[coupling.T_BODY]
    mass_t = stepper.target[coupling.T_PARAMS][5]
    inertia = stepper.target[coupling.T_PARAMS][6:9]
    p = (m[:, None] * vel).sum(axis=0) + mass_t * body[BODY_VEL:BODY_VEL + 3]
    r_t = body[BODY_POS:BODY_POS + 3]
    spin = _rotation(body[BODY_QUAT:BODY_QUAT + 4]) @ (inertia * body[BODY_OMEGA:BODY_OMEGA + 3])
    h = np.cross(pos, m[:, None] * vel).sum(axis=0) + np.cross(r_t, mass_t * body[BODY_VEL:BODY_VEL + 3]) + spin
    p_scale = (m * np.linalg.norm(vel, axis=1)).sum() + mass_t * np.linalg.norm(body[BODY_VEL:BODY_VEL + 3])
    h_scale = np.linalg.norm(np.cross(pos, m[:, None] * vel), axis=1).sum() + np.linalg.norm(spin) + np.linalg.norm(
        np.cross(r_t, mass_t * body[BODY_VEL:BODY_VEL + 3]))
    return p, h, p_scale, h_scale


def _momentum_errors(s, step_divisor=1, monkeypatch=None):
    """(|dp| / p_scale, |dh| / h_scale, stepper) of ``s``'s net against its target from one output interval after
    the shot (long before any contact) to ``numerics.t_end``, with every step (the deployment's and the
    contact's) divided by ``step_divisor``."""
    from sim.capture import contact
    from sim.massspring.model import build_mass_spring

    if step_divisor != 1:
        monkeypatch.setattr(contact, "CONTACT_OMEGA_DT", contact.CONTACT_OMEGA_DT / step_divisor)
        s = s.model_copy(update={"numerics": s.numerics.model_copy(
            update={"time_step": s.numerics.time_step / step_divisor})})
    result, stepper = run_points(s, build_mass_spring(s))
    assert result.metrics.contact_points_max > 3
    assert stepper.time_step == pytest.approx(s.numerics.time_step)
    p1, h1, p_scale, h_scale = _momenta(stepper)
    fresh = run_points(s.model_copy(update={"numerics": s.numerics.model_copy(update={"t_end": 1e-3})}),
                       build_mass_spring(s))[1]
    p0, h0, _, _ = _momenta(fresh)
    return np.linalg.norm(p1 - p0) / p_scale, np.linalg.norm(h1 - h0) / h_scale, stepper


def _free_space_shot(shape):
    return Scenario.model_validate({
        "approach": {"target_distance": 2.0},
        "target": {**shape, "mass": 50.0, "angular_velocity": (0.3, -0.2, 0.5), "velocity": (0.1, -0.2, 0.05),
                   "offset": (0.3, 0.0, -0.2)},
        "perturbations": {"gravity": False, "drag": False, "srp": False},
        "numerics": {"t_end": 1.0},
    })


@pytest.mark.parametrize("shape", [{"shape": "sphere", "radius": 0.5}, {"shape": "box", "edges": (1.0, 0.6, 0.8)}])
def test_net_and_target_in_free_space_conserve_momentum_and_angular_momentum(shape, monkeypatch):
    """The baseline net shot at a spinning, drifting target 2 m away, in free space, through several contacts
    (0.79 s to 1 s). "Relative": to the sum of the magnitudes of the parts' momenta (each node's ``m v``,
    the body's ``m v``) and angular momenta about the origin (each node's ``r x m v``, the body's
    ``r x m v`` and its spin ``R J omega``) at the end.

    - Integrated at the default steps (1e-4 s; near the target each output interval's contact step, down to
      ~1.5e-5 s): linear momentum kept to 1e-12 (RK4 keeps linear invariants exactly: ~2e-15 seen) and
      angular momentum to 1e-9 (seen: 3.7e-10 on the sphere, 6.1e-10 on the box).
    - What is left of it is RK4's truncation error of a quadratic invariant, not an imbalance of the
      contact: with every step divided by 4 the angular-momentum error falls by more than 4^3 = 64 (RK4's
      h^4 would give 256; seen 440 and 160: slack/taut switches of the cables and contact onsets are not
      smooth). Most of it is the net's own, whipped at its peak near 0.8 s: the same shot with the target
      60 m aside and no contact leaves 2.8e-7 kg m^2/s by 1 s at 1e-4 s, more than with the target, whose
      intervals take the contact's finer step.
    - Each force evaluation: the contact forces on the nodes and the body's reaction sum to zero, and so do
      their moments (the node's force at its point, the body's force and torque about its centre), to 1e-13
      of the sum of their magnitudes (round-off).
    """
    s = _free_space_shot(shape)
    dp, dh, _ = _momentum_errors(s)
    assert dp < 1e-12
    assert dh < 1e-9
    dp_fine, dh_fine, _ = _momentum_errors(s, 4, monkeypatch)
    assert dp_fine < 1e-12
    assert dh_fine < dh / 4**3
    monkeypatch.undo()

    # One force evaluation in a contact state of the run (0.85 s: the net's centre on the target).
    from sim.massspring.model import build_mass_spring

    s_mid = s.model_copy(update={"numerics": s.numerics.model_copy(update={"t_end": 0.85})})
    _, mid = run_points(s_mid, build_mass_spring(s))
    force = np.zeros_like(mid.position)
    target = mid.target
    chaser_r, chaser_v = mid._chaser0
    _, _, _, total, count = coupling.target_derivative(
        mid.position, mid.velocity, chaser_r, chaser_v, mid.model.springs, mid.env, target, 0, False, force,
    )
    assert count > 0 and total > 0
    body = target[coupling.T_BODY]
    body_force, body_torque = target[coupling.T_FORCE], target[coupling.T_TORQUE]
    centre = body[BODY_POS:BODY_POS + 3]
    moments = np.cross(mid.position, force)
    net_force = force.sum(axis=0) + body_force
    net_moment = moments.sum(axis=0) + np.cross(centre, body_force) + body_torque
    assert np.linalg.norm(net_force) < 1e-13 * (np.abs(force).sum() + np.abs(body_force).sum())
    assert np.linalg.norm(net_moment) < 1e-13 * (np.abs(moments).sum() + np.abs(np.cross(centre, body_force)).sum())


@pytest.mark.parametrize("exponent", [1.5, 1.0, 1.3, 2.0])
def test_the_contact_laws_power_of_the_penetration_is_the_power(exponent):
    """Hertz's 3/2 is taken as delta * sqrt(delta) (a pow call costs ten times more): within 2 ulp of the power,
    and any other exponent is the power itself. The reference is the C library's pow (``math.pow``), which the
    compiled kernel calls: numpy's own vectorised power differs from it by 1 ulp on AVX-512 CPUs (seen on an
    Intel Emerald Rapids at exponent 1.3)."""
    depths = np.geomspace(1e-9, 1e-2, 200)
    exact = np.array([math.pow(d, exponent) for d in depths])
    fast = np.array([depth_power(d, exponent) for d in depths])
    if exponent == 1.5:
        assert np.all(np.abs(fast - exact) <= 2 * np.spacing(exact))
    else:
        assert np.array_equal(fast, exact)


def _predicted_restitution(e, law, v0, stiffness, mass, exponent=1.5):
    """Rebound ratio of the 1-DOF contact law mu x'' = -K x^n (1 + D x'), D = c / v0, integrated to 1e-12."""
    d = damping_constant(law, e) / v0

    def rhs(_, y):
        x, v = y
        return [v, -stiffness * max(x, 0.0) ** exponent * max(1 + d * v, 0.0) / mass] if x > 0 else [v, 0.0]

    def out(_, y):
        return y[0]

    out.terminal, out.direction = True, -1
    sol = solve_ivp(rhs, (1e-12, 1.0), [1e-12, v0], events=out, rtol=1e-12, atol=1e-16)
    return -sol.y_events[0][0][1] / v0


@pytest.mark.parametrize("e,law", [(0.9, "lankarani_nikravesh"), (0.6, "lankarani_nikravesh"),
                                   (0.8, "hunt_crossley"), (0.3, "flores")])
def test_bullet_rebounds_from_heavy_sphere_as_the_contact_law_predicts(e, law):
    """A 1 kg bullet at 5 m/s head-on on a 1e5 kg sphere: its rebound ratio equals the law's own prediction
    (the 1-DOF contact integrated to 1e-12) within 2e-3; the prediction itself lies between e and e + 0.2:
    both laws are derived for e near 1 and damp less than configured further from it (Lankarani-Nikravesh:
    0.6 gives 0.756; see docs/simulation.md)."""
    v0 = 5.0
    s = scenario({"shape": "sphere", "radius": 0.5, "mass": 1e5}, {"restitution": e, "damping_law": law, "friction": 0},
                 {"t_end": 0.05, "time_step": 5e-6})
    result, stepper = run_points(s, point_model([1.0], [[0.0, 0.4, 0.0]], [[0.0, v0, 0.0]]))
    body = stepper.target[coupling.T_BODY]
    relative_after = stepper.velocity[0] - body[BODY_VEL:BODY_VEL + 3]
    rotation = lvlh_to_eci(s)
    ratio = -(rotation.T @ relative_after)[1] / v0
    reduced = 1.0 / (1.0 + 1.0 / 1e5)
    predicted = _predicted_restitution(e, law, v0, s.contact.bullet_stiffness, reduced)
    assert abs(ratio - predicted) < 2e-3
    if law == "flores":  # Flores et al. 2011: derived for any e
        assert abs(predicted - e) < 0.05
    else:
        assert e <= predicted < e + 0.2
    assert result.metrics.first_contact_time is not None


def test_frictionless_contact_with_restitution_one_conserves_energy():
    """e = 1, mu = 0: kinetic energy of bullet + sphere after the impact equals the initial one to 1e-4
    relative (RK4 at 5e-6 s over a contact of ~0.1 ms; the error is that of the step: halving it divides the
    error by more than 4), and the stored contact energy is back to zero."""
    errors = []
    for step in (5e-6, 2.5e-6):
        s = scenario({"shape": "sphere", "radius": 0.5, "mass": 20.0}, {"restitution": 1.0, "friction": 0.0},
                     {"t_end": 0.05, "time_step": step})
        result, _ = run_points(s, point_model([1.0], [[0.0, 0.4, 0.1]], [[0.0, 4.0, 0.0]]))
        kinetic = result.energy["kinetic"]
        assert result.metrics.contact_points_max == 1
        assert result.energy["elastic"][-1] == 0.0
        assert result.metrics.target_delta_v > 0.1
        errors.append(abs(kinetic[-1] / kinetic[0] - 1))
    assert errors[0] < 1e-4
    assert errors[1] < errors[0] / 4


@pytest.mark.parametrize("target_mass", [0.01, 0.1, 20.0])
def test_a_light_target_is_hit_at_the_contact_step_as_at_a_fine_step(target_mass):
    """e = 1, mu = 0, a 1 kg bullet at 4 m/s head-on on a sphere of ``target_mass`` [kg], at the engine's own
    contact step (base step 1e-4 s): the kinetic energy after the impact is the initial one within 1e-2 and
    the sphere's speed that of a 5e-6 s base step within 3e-3 (the contact step's accuracy, ``omega dt <= 1``:
    0.2 % here for every mass), which is the elastic impact's 2 m v0 / (m + M) within 5e-3 (7.92 m/s for
    0.01 kg). Failed before: the step resolved the bullet against a fixed body, too coarse for the pair when
    the body is light: 45 % of the kinetic energy created with the 0.01 kg sphere, 2 % with the 0.1 kg one (and
    off the axis, 0.1 m, the 0.01 kg sphere left at 15.3 m/s instead of 7.8); the 20 kg sphere is the control
    (it passed before too)."""
    speeds = []
    for step in (1e-4, 5e-6):
        s = scenario({"shape": "sphere", "radius": 0.5, "mass": target_mass}, {"restitution": 1.0, "friction": 0.0},
                     {"t_end": 0.05, "time_step": step})
        result, _ = run_points(s, point_model([1.0], [[0.0, 0.4, 0.0]], [[0.0, 4.0, 0.0]]))
        kinetic = result.energy["kinetic"]
        assert result.metrics.contact_points_max == 1
        assert abs(kinetic[-1] / kinetic[0] - 1) < 1e-2
        speeds.append(result.metrics.target_delta_v)
    assert speeds[0] == pytest.approx(speeds[1], rel=3e-3)
    assert speeds[1] == pytest.approx(2 * 4.0 / (1.0 + target_mass), rel=5e-3)


def test_node_sliding_on_a_box_face_decelerates_at_the_coulomb_rate():
    """A point pressed on the top face of a heavy box by a constant 10 m/s^2 and sliding at 1 m/s along it
    decelerates at mu g (mu = 0.3): the speed after 0.2 s is 1 - 0.06 m/s within 1e-3 m/s."""
    g, mu, v0 = 10.0, 0.3, 1.0
    probe = scenario({"shape": "box", "edges": (4.0, 4.0, 1.0), "mass": 1e5}, {"friction": mu})
    rotation = lvlh_to_eci(probe)
    s = scenario({"shape": "box", "edges": (4.0, 4.0, 1.0), "mass": 1e5}, {"friction": mu},
                 {"t_end": 0.2, "time_step": 2e-5},
                 perturbations={"constant_acceleration": tuple(rotation @ np.array([0.0, 0.0, -g]))})
    radius, stiffness = s.contact.bullet_radius, s.contact.bullet_stiffness
    settled = (1.0 * g / stiffness) ** (2 / 3)
    start = [[-0.5, 1.0, 0.5 + radius - settled]]
    result, _ = run_points(s, point_model([1.0], start, [[v0, 0.0, 0.0]]))
    speed = result.com_velocity[:, 0]
    assert abs(speed[-1] - (v0 - mu * g * result.time[-1])) < 1e-3
    slope = np.polyfit(result.time[50:], speed[50:], 1)[0]
    assert abs(slope + mu * g) < 1e-2 * mu * g


def test_cable_segment_is_stopped_by_a_sphere_smaller_than_the_mesh():
    """Two knots 1 m apart, joined by a cable, fly at 2 m/s past both sides of a 0.1 m sphere: neither knot
    touches it, the cable between them does, and the pair is stopped before the sphere's centre (without the
    target it flies 0.6 m past it)."""
    cable_mass = 0.01
    model = point_model(
        [cable_mass, cable_mass, 1.0], [[-0.5, 0.5, 0.0], [0.5, 0.5, 0.0], FAR[0]],
        [[0.0, 2.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 0.0]], springs=[(0, 1)], rest=[1.0], stiffness=[1e5],
        bullets=[2, 2, 2, 2],
    )
    s = scenario({"shape": "sphere", "radius": 0.1, "mass": 100.0}, {"friction": 0.0}, {"t_end": 0.5})
    result, stepper = run_points(s, model)
    rotation = lvlh_to_eci(s)
    knots = stepper.position[:2] @ rotation  # ECI-relative -> LVLH rows
    centre = rotation.T @ stepper.target[coupling.T_BODY][BODY_POS:BODY_POS + 3]
    assert result.metrics.first_contact_time == pytest.approx(0.2, abs=0.002)
    assert np.all(knots[:, 1] < centre[1])
    assert np.all((stepper.velocity[:2] @ rotation)[:, 1] < 0.5)


def test_target_scenario_refusals_name_the_field():
    from pydantic import ValidationError

    base = {"approach": {"target_distance": 5.0}, "target": {"shape": "sphere", "radius": 0.5}}
    for extra, field in (
        ({"engine": "ancf"}, "target"),
        ({"numerics": {"integrator": "verlet", "time_step": 2e-5}}, "numerics.integrator"),
        ({"approach": {}}, "approach.target_distance"),
    ):
        with pytest.raises(ValidationError) as error:
            Scenario.model_validate({**base, **extra})
        assert field in str(error.value).replace("\n", ".").replace(" ", "")[:400] or field.split(".")[-1] in str(
            error.value)
    with pytest.raises(ValidationError) as error:
        Scenario.model_validate({**base, "target": {"shape": "cylinder", "radius": 0.5}})
    (missing,) = error.value.errors()
    assert missing["loc"] == ("target", "length") and missing["type"] == "missing", missing


def test_a_target_run_goes_on_past_the_first_expansion():
    s = Scenario.model_validate({"approach": {"target_distance": 30.0}, "target": {"shape": "sphere", "radius": 0.5},
                                 "numerics": {"t_end": 1.5, "snapshot_count": 0}})
    result = simulate(s)
    assert result.metrics.simulated_time == pytest.approx(1.5)
    assert result.metrics.capture_outcome == "undecided" and result.metrics.first_contact_time is None


def _interval_steps(speed, gap, mass=2.26e-3, bullet=False, interval=1e-3, outwards=((0.6, 0.0, 0.8),),
                    body_mass=1e5):
    """Steps the engine takes for an output ``interval`` [s] (base steps of 1e-4 s) with free points of ``mass``
    [kg] (knots, or one bullet) at ``gap`` [m] from a sphere's surface (of ``body_mass`` [kg]) along each of the
    unit vectors ``outwards``, each approaching it at ``speed`` [m/s]."""
    from sim.environment import run_environment

    s = scenario({"shape": "sphere", "radius": 0.5, "mass": body_mass}, numerics={"time_step": 1e-4})
    env = run_environment(s)
    count = len(outwards)
    model = point_model([mass] * count + [1.0], [[0.0, 0.0, 0.0]] * count + FAR[:1],
                        [[0.0, 0.0, 0.0]] * (count + 1), bullets=[0 if bullet else count] * 4)
    target = coupling.target_arrays(s, model, env, 1e-4)
    centre = target[coupling.T_BODY][BODY_POS:BODY_POS + 3]
    pos, vel = env.to_relative_eci(model.position, model.velocity)
    for i, outward in enumerate(np.asarray(outwards, dtype=float)):
        pos[i] = centre + (0.5 + gap) * outward
        vel[i] = -speed * outward
    steps = coupling.steps_in_interval(np.ascontiguousarray(pos), np.ascontiguousarray(vel), model.mass,
                                       model.springs, target, interval, round(interval / 1e-4))
    return steps, s


def _highest_contact_frequency(masses, contacts, body_mass, inertia):
    """sqrt of the largest eigenvalue [rad/s] of ``M^-1 K`` for point masses (3 DOF each) and a rigid body (6 DOF:
    ``body_mass`` [kg], principal ``inertia`` [kg m^2]) joined only by linear contact springs: ``contacts`` of
    (stiffness [N/m], {point: weight}, unit normal, lever arm from the body's centre [m]), each stretched by
    ``n . (sum_j w_j x_j - X - theta x r)``."""
    n = len(masses)
    size = 3 * n + 6
    stiffness = np.zeros((size, size))
    for k, weights, normal, lever in contacts:
        g = np.zeros(size)
        for j, w in weights.items():
            g[3 * j:3 * j + 3] = w * normal
        g[3 * n:3 * n + 3] = -normal
        g[3 * n + 3:] = -np.cross(lever, normal)
        stiffness += k * np.outer(g, g)
    inverse_root = 1.0 / np.sqrt(np.concatenate([np.repeat(masses, 3), [body_mass] * 3, inertia]))
    return float(np.sqrt(np.linalg.eigvalsh(inverse_root[:, None] * stiffness * inverse_root[None, :]).max()))


def test_the_contact_frequency_bound_is_above_the_highest_frequency_of_its_contacts():
    """``coupling.contact_frequency_bound`` (the step rule's omega) against the eigenvalues of the contact springs'
    stiffness over the masses, the body's rotation included (its mass along a normal at its lowest,
    ``1 / (1/M + R^2 / J_min)``): 400 random sets of points, node and segment contacts and bodies from 1e-3 to
    1e3 kg. It is a bound (never below), and for one contact on a heavy body within 1e-3 of its sqrt(k / m)."""
    rng = np.random.default_rng(3)
    for _ in range(400):
        n = int(rng.integers(1, 7))
        masses = 10.0 ** rng.uniform(-3.5, 0.0, n)
        body_mass = 10.0 ** rng.uniform(-3.0, 3.0)
        radius = rng.uniform(0.1, 1.0)
        inertia = body_mass * radius**2 * rng.uniform(0.2, 0.7, 3)
        contacts = []
        load = np.zeros(n)
        for _ in range(int(rng.integers(1, 10))):
            k = 10.0 ** rng.uniform(3.0, 7.0)
            if n > 1 and rng.random() < 0.6:
                a, b = rng.choice(n, 2, replace=False)
                t = rng.random()
                weights = {int(a): 1.0 - t, int(b): t}
            else:
                weights = {int(rng.integers(n)): 1.0}
            normal = rng.normal(size=3)
            lever = rng.normal(size=3)
            contacts.append((k, weights, normal / np.linalg.norm(normal), radius * lever / np.linalg.norm(lever)))
            for j in weights:
                load[j] += k
        body_load = sum(k for k, *_ in contacts)
        inverse_body_mass = 1.0 / body_mass + radius**2 / inertia.min()
        bound = coupling.contact_frequency_bound(load, masses, body_load, inverse_body_mass)
        assert _highest_contact_frequency(masses, contacts, body_mass, inertia) <= bound * (1 + 1e-12)
    one = coupling.contact_frequency_bound(np.array([1e6]), np.array([2e-3]), 1e6, 1e-5)
    assert one == pytest.approx(np.sqrt(1e6 / 2e-3), rel=1e-3)


def test_the_contact_step_resolves_a_light_body_held_by_many_contacts():
    """Eight knots (2.26 g each) pressing on one side of a 20 g sphere: the body's mode, moved by all eight contacts
    at once, is faster than any one contact of a knot and the body (``k (1/m + 1/M)``), which alone set the step
    before. The step the engine takes keeps omega dt <= 1 for the highest frequency of the eight contacts at the
    stiffness the rule gives each (its deepest penetration at three times the approach speed, computed here
    independently), from the eigenvalues of the whole system."""
    from sim.capture.contact import CONTACT_OMEGA_DT

    count, mass, speed, gap = 8, 2.26e-3, 2.0, 0.005
    polar = np.radians(25.0)
    normals = [np.array([np.cos(polar), np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth)])
               for azimuth in 2 * np.pi * np.arange(count) / count]
    steps, s = _interval_steps(speed, gap, mass, outwards=normals, body_mass=0.02)
    k, n = s.contact.stiffness, s.contact.exponent
    reduced = 1.0 / (1.0 / mass + 1.0 / 0.02)
    v = 3.0 * speed
    depth = ((n + 1) * 0.5 * reduced * v * v / k) ** (1 / (n + 1))
    linear = n * k * depth ** (n - 1)
    contacts = [(linear, {i: 1.0}, normals[i], 0.5 * normals[i]) for i in range(count)]
    inertia = np.full(3, 0.4 * 0.02 * 0.25)
    highest = _highest_contact_frequency(np.full(count, mass), contacts, 0.02, inertia)
    one_contact = np.sqrt(linear / reduced)
    assert highest > 1.2 * one_contact  # the coupled mode is what sets the step here
    assert 1e-3 / steps * highest <= CONTACT_OMEGA_DT


def test_contact_step_of_an_interval_resolves_the_impact_its_points_can_make():
    """The step near the target keeps omega dt <= 1 (CONTACT_OMEGA_DT) for the hardest impact a point can make
    within the output interval: at three times its speed, omega = sqrt(n K delta^(n-1) / m) at the deepest
    penetration K delta^(n+1) / (n+1) = m (3 v)^2 / 2 (computed here independently), for a knot with the
    cable's K and for a bullet with its own K and whole mass. A slow point takes fewer steps than a whipped
    one; a point that cannot reach the target keeps the deployment's step; an output interval longer than
    CONTACT_HORIZON (1 ms) near the target takes the a-priori step of the hardest impact."""
    from sim.capture.contact import CONTACT_OMEGA_DT

    for speed, mass, bullet in ((0.5, 2.26e-3, False), (5.0, 2.26e-3, False), (50.0, 2.26e-3, False),
                                (10.0, 1.0, True)):
        steps, s = _interval_steps(speed, 0.01, mass, bullet)
        k = s.contact.bullet_stiffness if bullet else s.contact.stiffness
        n = s.contact.exponent
        v = 3.0 * speed
        depth = ((n + 1) * 0.5 * mass * v * v / k) ** (1 / (n + 1))
        omega = np.sqrt(n * k * depth ** (n - 1) / mass)
        assert steps == max(10, int(np.ceil(1e-3 * omega / CONTACT_OMEGA_DT - 1e-9)))
        assert 1e-3 / steps * omega <= CONTACT_OMEGA_DT
    assert _interval_steps(0.5, 0.01)[0] < _interval_steps(50.0, 0.01)[0]
    assert _interval_steps(1.0, 0.5)[0] == 10  # 0.5 m away at 1 m/s: out of reach within 1 ms
    # A 10 ms interval is too long for speeds at its start to bound its impacts: the a-priori step.
    from sim.capture.contact import contact_step_limit

    steps, s = _interval_steps(0.5, 0.01, interval=1e-2)
    assert steps == 100 * int(np.ceil(1e-4 / contact_step_limit(s) - 1e-9))
