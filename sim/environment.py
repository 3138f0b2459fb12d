"""The run's setting shared by both engines: the chaser's initial state and orbit, the LVLH frame, and the
constants of the perturbation models packed for the kernels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.constants import ASTRONOMICAL_UNIT, SOLAR_PRESSURE_1AU
from sim.orbit import node_forces as kernel
from sim.orbit.frames import elements_to_state, lvlh_frames, lvlh_to_eci_relative
from sim.orbit.reference import Ephemeris, reference_orbit
from sim.orbit.sun import sun_position
from sim.scenario import Scenario


@dataclass(frozen=True)
class RunEnvironment:
    chaser_position: np.ndarray
    """ECI position of the chaser at the shot [m]."""
    chaser_velocity: np.ndarray
    """ECI velocity of the chaser at the shot [m/s]."""
    ephemeris: Ephemeris
    env: np.ndarray
    """Perturbation switches and constants, layout of ``sim.massspring.kernel.ENV_*``."""
    rotating: bool
    """Whether the LVLH frame rotates (false in free space: the frame stays as at the shot)."""

    def frames(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Chaser state and LVLH frame at ``times``: (r (T,3), v (T,3), rotation (T,3,3), omega (T,3))."""
        r, v = self.ephemeris(times)
        if self.rotating:
            rotation, omega = lvlh_frames(r, v)
        else:
            rotation0, _ = lvlh_frames(self.chaser_position, self.chaser_velocity)
            rotation = np.repeat(rotation0[None], len(times), axis=0)
            omega = np.zeros((len(times), 3))
        return r, v, rotation, omega

    def to_relative_eci(self, r_lvlh: np.ndarray, v_lvlh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """LVLH positions and velocities relative to the chaser at the shot -> relative ECI."""
        _, _, rotation, omega = self.frames(np.zeros(1))
        return lvlh_to_eci_relative(rotation[0], omega[0], r_lvlh, v_lvlh)


def chaser_initial_state(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    orbit = scenario.orbit
    if orbit.state_vector is not None:
        return (
            np.array(orbit.state_vector.position, dtype=float),
            np.array(orbit.state_vector.velocity, dtype=float),
        )
    return elements_to_state(
        orbit.semi_major(),
        orbit.eccentricity,
        np.radians(orbit.inclination),
        np.radians(orbit.raan),
        np.radians(orbit.argument_of_perigee),
        np.radians(orbit.true_anomaly),
    )


def run_environment(scenario: Scenario) -> RunEnvironment:
    perturbations = scenario.perturbations
    position, velocity = chaser_initial_state(scenario)
    gravity = perturbations.gravity
    ephemeris = reference_orbit(
        position, velocity, scenario.numerics.t_end, gravity=gravity, j2=gravity and perturbations.j2
    )
    env = np.zeros(kernel.ENV_SIZE)
    env[kernel.ENV_GRAVITY] = float(gravity)
    env[kernel.ENV_J2] = float(gravity and perturbations.j2)
    env[kernel.ENV_DRAG] = float(perturbations.drag)
    env[kernel.ENV_SRP] = float(perturbations.srp)
    env[kernel.ENV_ECLIPSE] = float(perturbations.eclipse)
    env[kernel.ENV_CONST : kernel.ENV_CONST + 3] = perturbations.constant_acceleration
    sun = sun_position(scenario.orbit.epoch)
    sun_distance = float(np.linalg.norm(sun))
    # One Sun direction for the run (it moves ~1 deg a day); Earth-to-Sun and satellite-to-Sun differ by
    # ~5e-5 rad.
    env[kernel.ENV_SUN : kernel.ENV_SUN + 3] = sun / sun_distance
    env[kernel.ENV_SRP_PRESSURE] = SOLAR_PRESSURE_1AU * (ASTRONOMICAL_UNIT / sun_distance) ** 2
    return RunEnvironment(position, velocity, ephemeris, env, rotating=gravity)
