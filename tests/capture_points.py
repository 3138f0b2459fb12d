"""Runs of the mass-spring engine on arbitrary point sets against a target, for the capture tests."""

import numpy as np

from sim import Scenario
from sim.driver import run
from sim.environment import run_environment
from sim.massspring.engine import MassSpringStepper
from sim.massspring.model import MassSpringModel

FREE_SPACE = {"gravity": False, "drag": False, "srp": False}


def scenario(target: dict, contact: dict | None = None, numerics: dict | None = None, distance: float = 1.0,
             perturbations: dict | None = None) -> Scenario:
    return Scenario.model_validate({
        "approach": {"target_distance": distance}, "target": target, "contact": contact or {},
        "perturbations": {**FREE_SPACE, **(perturbations or {})},
        "numerics": {"output_interval": 1e-3, **(numerics or {})},
    })


def point_model(mass, position, velocity, springs=(), rest=(), stiffness=(), bullets=None) -> MassSpringModel:
    """Point masses [kg] at LVLH ``position`` [m] with ``velocity`` [m/s], joined by undamped tension-only
    springs; ``bullets`` (4 indices) default to node 0 four times."""
    n = len(mass)
    springs = np.array(springs, dtype=np.int64).reshape(-1, 2)
    return MassSpringModel(
        mass=np.array(mass, float), springs=springs, rest_length=np.array(rest, float),
        stiffness=np.array(stiffness, float), damping=np.zeros(len(springs)), ballistic=np.zeros(n),
        reflective=np.zeros(n), bullets=np.array(bullets if bullets is not None else [0, 0, 0, 0]),
        polylines=springs.copy(), position=np.array(position, float), velocity=np.array(velocity, float),
        axial_rigidity=1.0,
    )


def run_points(s: Scenario, model: MassSpringModel):
    """(result, stepper) of ``s`` with the net replaced by ``model``."""
    made = []

    def factory(sc, env):
        made.append(MassSpringStepper(sc, env, model))
        return made[0]

    return run(s, factory), made[0]


def lvlh_to_eci(s: Scenario) -> np.ndarray:
    """The LVLH-to-ECI rotation at the shot (constant in free space)."""
    return run_environment(s).frames(np.zeros(1))[2][0]
