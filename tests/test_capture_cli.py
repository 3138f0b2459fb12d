"""The capture outcome in ``tethernet run``'s table, the pointing error of the net gun, and the example study."""

import json
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from sim import Scenario, simulate
from sim.campaign.designs import CampaignSpec
from sim.cli import format_validation_error, metrics_table
from sim.net import bullet_velocities, folded_knot_positions, net_topology

ROOT = Path(__file__).resolve().parents[1]


def test_run_table_prints_the_capture_outcome_with_a_target():
    s = Scenario.model_validate({"approach": {"target_distance": 20.0}, "target": {"shape": "sphere", "radius": 0.5},
                                 "numerics": {"t_end": 0.05, "snapshot_count": 0}})
    table = metrics_table(simulate(s))
    assert "capture" in table and "undecided" in table and "first contact" in table
    assert "capture " not in metrics_table(simulate(Scenario().with_overrides({"numerics.t_end": 0.05})))


def test_pointing_error_turns_the_bullets_velocities():
    """1 deg in the orbit plane turns every bullet's velocity by 1 deg about LVLH z; speeds unchanged."""
    base = Scenario()
    turned = base.with_overrides({"approach.pointing_in_plane": 1.0})
    topology = net_topology(base.net.knots_per_side)
    v0 = bullet_velocities(base, topology, folded_knot_positions(base))
    v1 = bullet_velocities(turned, topology, folded_knot_positions(turned))
    c, s = np.cos(np.radians(1.0)), np.sin(np.radians(1.0))
    assert np.allclose(v1, v0 @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T, atol=1e-12)
    assert np.allclose(np.linalg.norm(v1, axis=1), 10.0)


def test_capture_study_example_expands_to_the_stated_members():
    spec = CampaignSpec.model_validate(json.loads((ROOT / "examples" / "capture-study.json").read_text()))
    members = spec.expand()
    assert len(members) == 4 * 385
    speeds = [m.overrides["bullets.speed"] for m in members]
    assert 9.5 <= min(speeds) and max(speeds) <= 10.5


@pytest.mark.parametrize(("target", "field"), [
    ({"shape": "cylinder", "radius": 0.5}, "length"), ({"shape": "box"}, "edges"), ({"shape": "sphere"}, "radius"),
])
def test_a_shape_without_its_dimension_is_refused_at_that_field(target, field):
    """The missing dimension is named as its own field (``target.length``), as pydantic names a missing field,
    in the Python API and at the CLI (where it used to read "target: Value error, target.length is ...")."""
    with pytest.raises(ValidationError) as caught:
        Scenario.model_validate({"approach": {"target_distance": 5.0}, "target": {"mass": 100.0, **target}})
    (item,) = caught.value.errors()
    assert item["loc"] == ("target", field) and item["type"] == "missing"
    assert format_validation_error(caught.value) == f"target.{field}: required for a {target['shape']}"


def test_the_cli_tells_a_whole_section_refused_without_pydantics_prefix():
    """Either field makes the net's side: the section is named, with the range of each for the other's value
    (it gave the limit of the side only); both suggested values are accepted."""
    with pytest.raises(ValidationError) as caught:
        Scenario.model_validate({"net": {"knots_per_side": 22, "mesh_length": 10.0}})
    told = format_validation_error(caught.value)
    assert told.startswith("net: the net's side") and "Value error" not in told
    assert told.endswith("allowed: knots_per_side at most 21 with mesh_length 10 m, or mesh_length at most 9.523 m "
                         "with knots_per_side 22"), told
    Scenario.model_validate({"net": {"knots_per_side": 21, "mesh_length": 10.0}})
    Scenario.model_validate({"net": {"knots_per_side": 22, "mesh_length": 9.523}})


@pytest.mark.parametrize(("inertia", "told"), [
    ((1.0, 1.0, 100.0), "J3 = 100 kg m^2 is above J1 + J2 = 2: no rigid body has these principal moments"),
    ((100.0, 100.0, 100.0), "J1 + J2 + J3 = 300 kg m^2 is above 2 M R^2 = 50 kg m^2"),
])
def test_principal_moments_no_body_has_are_refused_at_the_inertia(inertia, told):
    """Given moments are a rigid body's (each at most the sum of the other two, the triangle inequality of
    J_i = sum m (r^2 - r_i^2)) of the target's mass within its bounding sphere (J1 + J2 + J3 = 2 sum m r^2 <= 2 M
    R^2): refused at target.inertia. Accepted before, and integrated as given; a thin shell sphere's moments
    (2/3 M R^2 each, the sum at the bound) and a thin plate's (J3 = J1 + J2) are bodies, and accepted."""
    base = {"approach": {"target_distance": 6.0}, "target": {"shape": "sphere", "radius": 0.5, "mass": 100.0}}
    with pytest.raises(ValidationError) as caught:
        Scenario.model_validate({**base, "target": {**base["target"], "inertia": inertia}})
    (item,) = caught.value.errors()
    assert item["loc"] == ("target", "inertia"), item
    assert format_validation_error(caught.value).startswith(f"target.inertia: {told}")
    shell = 2.0 / 3.0 * 100.0 * 0.25
    for body in ((shell, shell, shell), (1.0, 2.0, 3.0)):
        Scenario.model_validate({**base, "target": {**base["target"], "inertia": body}})
