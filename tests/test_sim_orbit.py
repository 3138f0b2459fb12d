"""Orbit and perturbation models against analytic solutions and hand-computed values."""

import math
from datetime import UTC, datetime

import numpy as np
import pytest

from sim import Scenario
from sim.constants import MU_EARTH, R_EARTH
from sim.environment import run_environment
from sim.massspring.engine import MassSpringStepper
from sim.massspring.model import MassSpringModel
from sim.orbit import forces
from sim.orbit.atmosphere import density
from sim.orbit.frames import eci_relative_to_lvlh, lvlh_frames, lvlh_to_eci_relative
from sim.orbit.kepler import kepler_propagate
from sim.orbit.sun import sun_position


def free_points(position_lvlh, velocity_lvlh) -> MassSpringModel:
    """Point masses of 1 kg with no cables between them."""
    n = len(position_lvlh)
    return MassSpringModel(
        mass=np.ones(n),
        springs=np.zeros((0, 2), dtype=np.int64),
        rest_length=np.zeros(0),
        stiffness=np.zeros(0),
        damping=np.zeros(0),
        ballistic=np.zeros(n),
        reflective=np.zeros(n),
        bullets=np.zeros(4, dtype=np.int64),
        polylines=np.zeros((0, 2), dtype=np.int64),
        position=np.asarray(position_lvlh, dtype=float),
        velocity=np.asarray(velocity_lvlh, dtype=float),
        axial_rigidity=1.0,
    )


def propagate(scenario: Scenario, model: MassSpringModel, duration: float, interval=None, steps_per_sample=None):
    """Run the engine's own stepper over ``duration`` [s]; returns (relative ECI states, environment).

    ``interval`` [s] and ``steps_per_sample`` may go beyond what a net scenario accepts (a lone point
    mass needs no 1e-4 s step over 30 minutes)."""
    environment = run_environment(scenario)
    stepper = MassSpringStepper(scenario, environment, model=model)
    interval = interval or scenario.numerics.output_interval
    if steps_per_sample:
        stepper.steps_per_sample = steps_per_sample
    samples = round(duration / interval)
    times = np.arange(samples + 1) * interval
    chaser_r, chaser_v = environment.ephemeris(times)
    _, completed = stepper.advance(chaser_r, chaser_v, interval)
    assert completed == samples
    return stepper.position, stepper.velocity, environment


KEPLER_ONLY = {"perturbations.j2": False, "perturbations.drag": False, "perturbations.srp": False}


def test_free_node_follows_its_kepler_orbit_within_a_micrometre(baseline):
    """SPEC 2: a node with no cable forces follows its own Kepler orbit to 1e-6 m over the run (1.6 s at the
    default step), here for nodes as far out as the net's corners and a bullet's speed."""
    scenario = baseline.with_overrides(KEPLER_ONLY)
    start = np.array([[5.0, 0.0, 5.0], [-0.5, 0.2, 0.5], [0.0, 0.0, 0.0]])
    speed = np.array([[5.7, 8.2, 0.0], [0.0, 0.0, -8.0], [0.0, 10.0, 0.0]])
    duration = 1.6
    rho, rho_dot, environment = propagate(scenario, free_points(start, speed), duration)
    chaser_r, _ = environment.ephemeris(np.array([duration]))
    rho0, rho0_dot = environment.to_relative_eci(start, speed)
    for k in range(len(start)):
        expected, _ = kepler_propagate(
            environment.chaser_position + rho0[k], environment.chaser_velocity + rho0_dot[k], np.array([duration])
        )
        # Compare relative to the chaser: both absolute positions carry the same 7e6 m offset.
        error = np.linalg.norm((chaser_r[0] + rho[k]) - expected[0])
        assert error < 1e-6, f"node {k}: {error:.2e} m from its Kepler orbit"


def clohessy_wiltshire(r0, v0, n, t):
    """Analytic CW solution, x radial, y along-track, z normal (Vallado eq. 6-66)."""
    x0, y0, z0 = r0
    vx, vy, vz = v0
    s, c = math.sin(n * t), math.cos(n * t)
    x = (4 - 3 * c) * x0 + s / n * vx + 2 / n * (1 - c) * vy
    y = 6 * (s - n * t) * x0 + y0 - 2 / n * (1 - c) * vx + (4 * s - 3 * n * t) / n * vy
    z = c * z0 + s / n * vz
    return np.array([x, y, z])


def test_relative_motion_matches_clohessy_wiltshire():
    r_ref = 6778.137e3
    r0, v0, duration = (45.0, 37.0, 12.0), (0.08, 0.03, 0.01), 1800.0
    n = math.sqrt(MU_EARTH / r_ref**3)
    cw = clohessy_wiltshire(r0, v0, n, duration)
    # The reference values pin the frame conventions of the analytic solution.
    assert cw == pytest.approx([380.6450080, -543.7424675, 2.5095476], abs=1e-6)

    scenario = Scenario().with_overrides({**KEPLER_ONLY, "orbit.altitude": r_ref - R_EARTH})
    rho, rho_dot, environment = propagate(
        scenario, free_points([r0], [v0]), duration, interval=10.0, steps_per_sample=20
    )
    _, _, rotation, omega = environment.frames(np.array([duration]))
    r_lvlh, _ = eci_relative_to_lvlh(rotation, omega, rho[None, :1], rho_dot[None, :1])
    # Linearisation error: second order in |rho| / r_ref ~ 1e-4, growing secularly with n t (~2 rad here):
    # bound it by 3 (n t) |rho|^2 / r_ref = 0.37 m for |rho| <= 660 m.
    rho_max = 660.0
    tolerance = 3 * n * duration * rho_max**2 / r_ref
    error = np.linalg.norm(r_lvlh[0, 0] - cw)
    assert error < tolerance, f"{error:.3f} m from CW (tolerance {tolerance:.3f} m)"
    # And it is a real nonlinear propagation, not the CW formula itself: the difference is not zero.
    assert error > 1e-4


def test_lvlh_round_trip_and_axes():
    r = np.array([7000e3, 100e3, -50e3])
    v = np.array([-10.0, 7500.0, 300.0])
    rotation, omega = lvlh_frames(r, v)
    assert rotation @ np.array([1.0, 0, 0]) == pytest.approx(r / np.linalg.norm(r))
    assert rotation.T @ rotation == pytest.approx(np.eye(3), abs=1e-15)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    p, q = np.array([[1.0, 2.0, 3.0]]), np.array([[0.1, -0.2, 0.3]])
    rho, rho_dot = lvlh_to_eci_relative(rotation, omega, p, q)
    back, back_dot = eci_relative_to_lvlh(rotation[None], omega[None], rho[None], rho_dot[None])
    assert back[0] == pytest.approx(p, abs=1e-12)
    assert back_dot[0] == pytest.approx(q, abs=1e-12)


def test_j2_acceleration_on_the_equator():
    assert forces.j2(7000e3, 0.0, 0.0) == pytest.approx((-1.096739e-2, 0.0, 0.0), rel=1e-6, abs=1e-15)


def test_two_body_acceleration():
    ax, ay, az = forces.two_body(0.0, 7000e3, 0.0)
    assert ay == pytest.approx(-MU_EARTH / 7000e3**2, rel=1e-15)
    assert ax == 0.0 and az == 0.0


def test_exponential_atmosphere_table_values():
    assert density(400e3) == pytest.approx(3.725e-12, rel=1e-12)
    # 425 km: 3.725e-12 * exp(-25 / 58.515) = 2.4218e-12 (hand-computed)
    assert density(425e3) == pytest.approx(2.4218e-12, rel=1e-4)


def test_drag_against_a_hand_computed_value():
    # Node at 400 km on the x axis moving along +y at 7670 m/s. The air co-rotates:
    # v_rel = 7670 - 7.2921159e-5 * 6778137 = 7175.7329 m/s.
    # a = -1/2 * 3.725e-12 kg/m^3 * (2.2 * 1e-3 m^2 / 1 kg) * 7175.7329^2 = -2.10976e-7 m/s^2 along y.
    r = R_EARTH + 400e3
    ax, ay, az = forces.drag(r, 0.0, 0.0, 0.0, 7670.0, 0.0, 2.2e-3, density(400e3))
    assert ay == pytest.approx(-2.10976e-7, rel=1e-4)
    assert ax == 0.0 and az == 0.0


def test_srp_against_a_hand_computed_value_and_shadow():
    # Cr A / m = 1.3 * 1e-3 m^2 / 1 kg; a = 4.56e-6 * 1.3e-3 = 5.928e-9 m/s^2, away from the Sun.
    sun = (1.0, 0.0, 0.0)
    assert forces.solar_radiation(*sun, 4.56e-6, 1.3e-3) == pytest.approx((-5.928e-9, 0.0, 0.0), rel=1e-12)
    assert forces.in_shadow(-7000e3, 0.0, 0.0, *sun)
    assert not forces.in_shadow(7000e3, 0.0, 0.0, *sun)
    assert not forces.in_shadow(-7000e3, 6400e3, 0.0, *sun)


def test_sun_direction_on_new_year():
    # On 1 January the Sun's declination is about -23.0 deg and its distance 0.9833 AU.
    sun = sun_position(datetime(2026, 1, 1, tzinfo=UTC))
    declination = math.degrees(math.asin(sun[2] / np.linalg.norm(sun)))
    assert declination == pytest.approx(-23.0, abs=0.15)
    assert np.linalg.norm(sun) / 1.495978707e11 == pytest.approx(0.9833, abs=5e-4)


def test_kepler_propagation_closes_the_orbit():
    from sim.orbit.frames import elements_to_state

    a = 8000e3
    r, v = elements_to_state(a, 0.3, math.radians(30), 1.0, 2.0, 3.0)
    period = 2 * math.pi * math.sqrt(a**3 / MU_EARTH)
    rr, vv = kepler_propagate(r, v, np.array([period]))
    assert np.linalg.norm(rr[0] - r) < 1e-6 * a
    energy = lambda p, q: 0.5 * q @ q - MU_EARTH / np.linalg.norm(p)  # noqa: E731
    rr, vv = kepler_propagate(r, v, np.array([1234.5]))
    assert energy(rr[0], vv[0]) == pytest.approx(energy(r, v), rel=1e-12)


def test_j2_ephemeris_up_to_a_time_does_not_depend_on_t_end():
    """DOP853 integrated over [0, t_end]: its steps, and so the chaser's state at the same times to ~1e-13,
    changed with t_end, and the folded net amplified it (below). Integrated in fixed segments from the shot, the
    ephemeris is the same to the last bit whatever t_end; within the first segment it is the single
    integration over the default t_end, as before."""
    from sim.orbit.reference import EPHEMERIS_SEGMENT, reference_orbit

    r0, v0 = np.array([7.0e6, 1.0e3, -2.0e3]), np.array([10.0, 7.5e3, 1.0e3])
    times = np.linspace(0.0, 0.99, 100)
    short = reference_orbit(r0, v0, 1.0, gravity=True, j2=True)(times)
    for t_end in (1.3, EPHEMERIS_SEGMENT, 7.0):
        longer = reference_orbit(r0, v0, t_end, gravity=True, j2=True)(times)
        assert np.array_equal(short[0], longer[0]) and np.array_equal(short[1], longer[1]), t_end
    # Across a segment's end the orbit stays the integrated one (J2 moves it by metres in 7 s; this is mm).
    across = np.linspace(2.5, 3.5, 11)
    one = reference_orbit(r0, v0, 7.0, gravity=True, j2=True)(across)
    from scipy.integrate import solve_ivp

    from sim.orbit.reference import _two_body_j2_rhs

    whole = solve_ivp(_two_body_j2_rhs, (0.0, 3.5), np.concatenate([r0, v0]), method="DOP853", rtol=1e-13,
                      atol=1e-7, dense_output=True).sol(across).T
    assert np.max(np.abs(one[0] - whole[:, :3])) < 1e-5 and np.max(np.abs(one[1] - whole[:, 3:])) < 1e-8


def test_a_capture_run_up_to_a_time_does_not_depend_on_t_end():
    """The user-facing defect: a capture run of a 5 x 5 net against a sphere 3 m away, run to t_end 1.0 and
    1.3 s, differed from 0.313 s on (the net's centre of mass by 3.5 mm by 1 s), so that raising t_end to decide
    an undecided capture replayed another run (a study member at 8 m bounced at 6.35 s with t_end 10 s, and
    was still wrapped around its cylinder at 7.8 s with t_end 8 s). The capture rule is kept from deciding, so
    that both runs go to their t_end."""
    import sim.capture.outcome as outcome
    from sim import simulate

    scenario = Scenario.model_validate({
        "net": {"knots_per_side": 5}, "approach": {"target_distance": 3.0},
        "target": {"shape": "sphere", "radius": 0.5, "mass": 100.0},
        "numerics": {"snapshot_count": 0, "auto_step": False},
    })
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(outcome.CaptureTracker, "_check", lambda self, *args: None)
        short, longer = (simulate(scenario.with_overrides({"numerics.t_end": t_end})) for t_end in (1.0, 1.3))
    count = short.time.size
    assert longer.time.size > count and short.metrics.first_contact_time is not None
    assert np.array_equal(short.com, longer.com[:count])
    assert np.array_equal(short.target["position"], longer.target["position"][:count])


def test_the_j2_orbit_of_a_state_is_integrated_once_and_its_readings_answered_alike():
    """Runs from one chaser state (a run's companion and refinements, a campaign's members) share its J2 orbit,
    and a reading of the same times is answered again from what was kept: the same bits as a fresh orbit's, in
    arrays of the caller's own (writing into one answer changes no later one)."""
    from sim.orbit.reference import _J2Orbit, reference_orbit

    r0, v0 = np.array([6.9e6, -2.0e3, 1.0e3]), np.array([-5.0, 7.6e3, 0.8e3])
    first = reference_orbit(r0, v0, 3.0, gravity=True, j2=True)
    assert reference_orbit(r0.copy(), v0.copy(), 2.5, gravity=True, j2=True) is first
    assert reference_orbit(r0, v0, 4.0, gravity=True, j2=True) is not first  # two segments: another orbit
    times = np.linspace(0.4, 0.42, 21)
    position, velocity = first(times)
    position[:] = 0.0
    velocity[:] = 0.0
    again = first(times.copy())
    fresh = _J2Orbit(r0, v0, 1)(times)
    for kept, new in zip(again, fresh, strict=True):
        assert np.array_equal(kept, new) and np.all(np.abs(kept) > 0.0)
