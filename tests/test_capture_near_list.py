"""The contact pass's near list (``sim.capture.contact.contact_forces``): a step that tests only the nodes and
segments listed near the body finds what a scan of the whole net finds, to the bit, and a point that comes
from beyond the list's skin into contact is found."""

import numpy as np
import pytest

from sim import Scenario
from sim.capture import coupling
from sim.capture.contact import NEAR_SKIN, P_BOUND, contact_forces
from sim.capture.rigid_body import BODY_POS
from sim.environment import run_environment
from sim.massspring.engine import MassSpringStepper

SHAPES = {
    "sphere": {"shape": "sphere", "radius": 0.5, "mass": 50.0},
    "cylinder": {"shape": "cylinder", "radius": 0.4, "length": 1.2, "mass": 50.0, "angular_velocity": (0.3, 0.2, 1.0)},
    "box": {"shape": "box", "edges": (1.0, 0.7, 0.5), "mass": 50.0, "angular_velocity": (0.5, -0.4, 0.2)},
}


def _stepper(target: dict) -> MassSpringStepper:
    scenario = Scenario.model_validate({"target": target, "approach": {"target_distance": 4.0}})
    return MassSpringStepper(scenario, run_environment(scenario))


def _net_around_body(stepper, rng):
    """The default net's knots spread over a 3 m square through the body's centre, each within a few
    centimetres of the plane, moving at up to 20 m/s: some cables cross the body, most of the net is far."""
    body = stepper.target[coupling.T_BODY]
    n = stepper.position.shape[0]
    side = int(round(np.sqrt(n - 4)))
    grid = np.linspace(-1.5, 1.5, side)
    plane = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    pos = np.empty((n, 3))
    pos[: side * side, 0] = plane[:, 0]
    pos[: side * side, 1] = plane[:, 1]
    pos[: side * side, 2] = rng.uniform(-0.05, 0.05, side * side)
    pos[side * side:] = rng.uniform(-2.0, 2.0, (n - side * side, 3))
    pos = pos[:n] + body[BODY_POS:BODY_POS + 3] + rng.uniform(-0.3, 0.3, 3)
    vel = body[3:6] + rng.uniform(-20.0, 20.0, (n, 3))
    return np.ascontiguousarray(pos), np.ascontiguousarray(vel)


def _evaluate(stepper, target, pos, vel):
    """One start-of-step contact pass (scan and update); everything it writes that the run reads later."""
    force = np.zeros_like(pos)
    sums = contact_forces(
        pos, vel, target[coupling.T_CONTACT_MASS], stepper.model.springs, target[coupling.T_RADIUS],
        target[coupling.T_NODE_STIFFNESS], target[coupling.T_PARAMS], target[coupling.T_BODY],
        target[coupling.T_NODE_MEMORY], target[coupling.T_SPRING_MEMORY], True, force, target[coupling.T_FORCE],
        target[coupling.T_TORQUE], target[coupling.T_OUTCODE], target[coupling.T_NODE_ENERGY],
        target[coupling.T_SPRING_ENERGY], True, target[coupling.T_CANDIDATES], target[coupling.T_SPRING_CANDIDATES],
        target[coupling.T_CANDIDATE_COUNT], target[coupling.T_NEAR], target[coupling.T_NEAR_SPRINGS],
        target[coupling.T_NEAR_COUNT], target[coupling.T_ORIGIN], target[coupling.T_NEAR_SKIN],
    )
    counts = target[coupling.T_CANDIDATE_COUNT]
    return (sums, force.copy(), target[coupling.T_FORCE].copy(), target[coupling.T_TORQUE].copy(),
            target[coupling.T_NODE_MEMORY].copy(), target[coupling.T_SPRING_MEMORY].copy(),
            target[coupling.T_NODE_ENERGY].copy(), target[coupling.T_SPRING_ENERGY].copy(),
            target[coupling.T_CANDIDATES][: counts[0]].copy(), target[coupling.T_SPRING_CANDIDATES][: counts[1]].copy())


def _same(a, b):
    assert a[0] == b[0]
    for x, y in zip(a[1:], b[1:], strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_a_step_on_the_near_list_finds_what_a_scan_of_the_whole_net_finds(shape):
    """Two copies of the same contact state: one steps on the near list made at the first step, the other
    scans the whole net at every step. 40 random nets around the body, each moved over 12 steps by less than
    the skin in all: every force, reaction, memory, stored energy and candidate list is the same to the bit."""
    stepper = _stepper(SHAPES[shape])
    rng = np.random.default_rng(11)
    touched = listed = 0
    for _ in range(40):
        pos, vel = _net_around_body(stepper, rng)
        on_list = tuple(a.copy() for a in stepper.target)
        full = tuple(a.copy() for a in stepper.target)
        for step in range(12):
            full[coupling.T_NEAR_SKIN][0] = -1.0  # no list: the whole net is tested
            near = _evaluate(stepper, on_list, pos, vel)
            scanned = _evaluate(stepper, full, pos, vel)
            _same(near, scanned)
            touched += near[0][3]
            if step == 0:
                made = on_list[coupling.T_ORIGIN].copy()
            else:  # the list made at the first step served them all
                np.testing.assert_array_equal(on_list[coupling.T_ORIGIN], made)
                listed += int(on_list[coupling.T_NEAR_COUNT].sum())
            pos = pos + rng.uniform(-1.0, 1.0, pos.shape) * 0.1 * NEAR_SKIN / 12
    assert touched > 100  # the nets did touch the body
    assert 0 < listed < 40 * 11 * (stepper.position.shape[0] + stepper.model.springs.shape[0]) / 4


@pytest.mark.parametrize("moving", ["knot", "body"])
def test_a_point_from_beyond_the_skin_is_found_when_it_touches(moving):
    """The list is made with the whole net far from the body; then one knot jumps into the body, or the body
    onto one knot (farther than the skin in one step): the pass must scan again and find the contact, as a
    full scan does."""
    stepper = _stepper(SHAPES["sphere"])
    target = tuple(a.copy() for a in stepper.target)
    body = target[coupling.T_BODY]
    centre = body[BODY_POS:BODY_POS + 3].copy()
    bound = target[coupling.T_PARAMS][P_BOUND]
    pos = np.ascontiguousarray(centre + np.array([0.0, 0.0, bound + 1.0]) + stepper.position - stepper.position.mean(0))
    vel = np.ascontiguousarray(np.broadcast_to(body[3:6], pos.shape))
    first = _evaluate(stepper, target, pos, vel)
    assert first[0][3] == 0 and target[coupling.T_NEAR_COUNT].sum() == 0
    knot = 60
    inside = np.array([0.0, 0.0, bound - 1e-3])  # 1 mm inside the sphere
    if moving == "knot":
        pos[knot] = centre + inside
    else:
        body[BODY_POS:BODY_POS + 3] = pos[knot] - inside
    full = tuple(a.copy() for a in target)
    full[coupling.T_NEAR_SKIN][0] = -1.0
    found = _evaluate(stepper, target, pos, vel)
    _same(found, _evaluate(stepper, full, pos, vel))
    assert found[0][3] >= 1 and np.linalg.norm(found[1][knot]) > 0.0
