"""The scenario contract: defaults, bounds, and errors that name the field (Python API and CLI)."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from pydantic import ValidationError

from sim import Scenario, ScenarioError, preflight, simulate


def error_fields(excinfo) -> list[str]:
    return [".".join(str(p) for p in e["loc"]) for e in excinfo.value.errors()]


def test_defaults_are_the_papers_baseline():
    s = Scenario()
    assert s.net.material.name == "kevlar"
    assert (s.net.knots_per_side, s.net.mesh_length, s.net.cable_diameter) == (11, 1.0, 1e-3)
    assert (s.bullets.mass, s.bullets.speed, s.bullets.shooting_angle) == (1.0, 10.0, 55.0)
    assert s.net.designed_area == 100.0
    assert s.net.cable_count == 220
    # SPEC 3: 220 cables of rho A l0 = 1440 * pi/4 * 1e-6 * 1 kg = 1.131e-3 kg -> 0.249 kg
    assert s.net.net_mass == pytest.approx(0.2488, abs=1e-4)


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"bullets": {"mass": -1.0}}, "bullets.mass"),
        ({"bullets": {"shooting_angle": 90.0}}, "bullets.shooting_angle"),
        ({"bullets": {"shooting_angle": 0.0}}, "bullets.shooting_angle"),
        ({"net": {"material": "unobtainium"}}, "net.material"),
        ({"net": {"knots_per_side": 500}}, "net.knots_per_side"),
        ({"net": {"knots_per_side": 41, "mesh_length": 9.0}}, "net"),
        ({"numerics": {"time_step": -1e-4}}, "numerics.time_step"),
        (
            {"net": {"material": {"name": "x", "youngs_modulus": 1e9, "density": 1000.0}}},
            "net.material.tensile_strength",
        ),
    ],
)
def test_bad_input_names_the_field(overrides, field):
    with pytest.raises(ValidationError) as excinfo:
        Scenario.model_validate(overrides)
    assert field in error_fields(excinfo)


def test_unknown_material_lists_the_allowed_names():
    with pytest.raises(ValidationError) as excinfo:
        Scenario.model_validate({"net": {"material": "steel"}})
    assert "kevlar" in str(excinfo.value) and "zylon" in str(excinfo.value)


def test_work_limit_names_the_inputs_to_reduce():
    with pytest.raises(ValidationError) as excinfo:
        Scenario.model_validate({"net": {"knots_per_side": 41, "segments_per_cable": 8}, "numerics": {"t_end": 60}})
    assert "core-seconds" in str(excinfo.value) and "net.knots_per_side" in str(excinfo.value)
    assert excinfo.value.errors()[0]["loc"] == ("net", "knots_per_side")


def test_material_by_name_or_custom_object():
    assert Scenario.model_validate({"net": {"material": "Zylon"}}).net.material.youngs_modulus == 180e9
    custom = {"name": "dyneema", "youngs_modulus": 1.1e11, "density": 975.0, "tensile_strength": 3.5e9,
              "elongation_at_break": 0.035}
    assert Scenario.model_validate({"net": {"material": custom}}).net.material.name == "dyneema"


def test_overrides_by_dotted_path():
    s = Scenario().with_overrides({"net.material": "zylon", "bullets.speed": 12})
    assert s.net.material.name == "zylon" and s.bullets.speed == 12.0
    with pytest.raises(ValueError, match="bullets.sped"):
        Scenario().with_overrides({"bullets.sped": 12})


def test_unstable_step_is_refused_before_running_without_auto_step():
    unstable = {"numerics": {"time_step": 5e-4, "auto_step": False}}
    with pytest.raises(ValidationError) as excinfo:
        Scenario.model_validate(unstable)
    assert error_fields(excinfo) == ["numerics.time_step"]
    assert "0.0005 s is above the rk4 stability limit" in str(excinfo.value)
    # A scenario built without validation still meets the check at start-up.
    with pytest.raises(ScenarioError) as raised:
        simulate(Scenario.model_construct(**{**dict(Scenario()), "numerics": Scenario().numerics.model_copy(
            update={"time_step": 5e-4, "auto_step": False})}))
    assert raised.value.field == "numerics.time_step"
    assert preflight(Scenario()) == Scenario()


def test_auto_step_shortens_an_unstable_step():
    from sim.massspring.engine import effective_time_step
    from sim.massspring.model import build_mass_spring, max_stable_step

    default = Scenario()
    # The baseline keeps its 1e-4 s (the accuracy rule allows it), inside 80 % of the stability limit.
    assert effective_time_step(default) == default.numerics.time_step
    assert effective_time_step(default) < 0.8 * max_stable_step(build_mass_spring(default))
    fine = Scenario.model_validate({"net": {"segments_per_cable": 3}})
    step = effective_time_step(fine)
    assert step <= 0.8 * max_stable_step(build_mass_spring(fine)) < default.numerics.time_step
    # The work estimate counts the shorter step.
    assert fine.node_steps() == pytest.approx(fine.node_count() * fine.numerics.t_end / step)


def test_refined_cables_keep_the_mass_and_the_deployment():
    """segments_per_cable splits each cable into point masses; the net's mass and, to within a few per cent,
    the deployment stay those of the paper's model."""
    base = simulate({"perturbations": {"gravity": False}})
    refined = simulate({"perturbations": {"gravity": False}, "net": {"segments_per_cable": 2}})
    assert refined.snapshots.shape[1] == 121 + 220
    assert refined.polylines.shape == (220, 3)
    for name in ("max_area", "deployment_time", "travelling_distance"):
        a, b = getattr(base.metrics, name), getattr(refined.metrics, name)
        assert abs(a - b) / a < 0.05, f"{name}: {a:.4g} vs {b:.4g}"


def test_result_has_series_and_snapshots():
    result = simulate({"numerics": {"snapshot_count": 12}, "perturbations": {"gravity": False}})
    assert result.snapshots.shape == (12, 121, 3)
    assert result.polylines.shape == (220, 2)
    assert result.snapshot_time[0] == 0.0 and result.snapshot_time[-1] == result.time[-1]
    assert result.bullets.shape == (result.time.size, 4, 3)
    columns = result.timeseries()
    assert {"time", "area", "com_y", "tension", "energy_kinetic"} <= set(columns)
    # The folded net starts as a 1 m x 1 m square (compression 0.1 of a 10 m net).
    assert result.area[0] == pytest.approx(1.0, rel=1e-12)


def test_progress_is_reported_and_monotonic():
    seen = []
    simulate({"perturbations": {"gravity": False}}, progress=seen.append)
    assert len(seen) > 5
    assert seen == sorted(seen) and 0.0 < seen[0] and seen[-1] <= 1.0


def tethernet(*args):
    return subprocess.run(
        [sys.executable, "-m", "tethernet", *args], capture_output=True, text=True, timeout=300
    )


def test_cli_run_json_matches_the_python_api(tmp_path):
    scenario = {"net": {"material": "zylon"}, "perturbations": {"gravity": False}}
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(scenario))
    done = tethernet("run", str(path), "--set", "bullets.speed=12", "--json", "--plot", str(tmp_path / "a.png"))
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    expected = simulate(Scenario.model_validate(scenario).with_overrides({"bullets.speed": 12})).metrics
    for name in ("max_area", "deployment_time", "travelling_distance", "effective_period"):
        assert out["metrics"][name] == pytest.approx(getattr(expected, name), rel=1e-12)
    assert (tmp_path / "a.png").stat().st_size > 10_000


def test_cli_table_and_bad_input():
    done = tethernet("run", "examples/paper-baseline.json", "--quiet")
    assert done.returncode == 0, done.stderr
    assert "maximum area" in done.stdout and "effective period" in done.stdout
    bad = tethernet("run", "--set", "bullets.shooting_angle=120", "--set", "net.material=steel")
    assert bad.returncode == 2
    assert "bullets.shooting_angle" in bad.stderr and "net.material" in bad.stderr


def test_the_scenario_reference_is_current():
    """docs/scenario.md documents every knob; it is generated from the model and must match it."""
    from pathlib import Path

    from sim.docs import markdown

    path = Path(__file__).resolve().parents[1] / "docs" / "scenario.md"
    assert path.read_text() == markdown(), "run: python -m sim.docs > docs/scenario.md"


def test_cli_table_shows_the_quality_flags_and_error_bars():
    done = tethernet("run", "--set", "net.knots_per_side=5", "--set", "numerics.verify=true", "--quiet")
    assert done.returncode == 0, done.stderr
    lines = {line.split("  ")[0]: line for line in done.stdout.splitlines()}
    assert "+/-" in lines["maximum area"] and "%" in lines["effective period"]
    assert lines["converged"].split()[1] in ("yes", "no")
    assert "effective period complete" in lines and "peak found" in lines
    cut = tethernet("run", "--set", "net.knots_per_side=5", "--set", "numerics.t_end=0.3", "--quiet")
    assert cut.returncode == 0, cut.stderr
    flags = {line.split()[0] + " " + line.split()[1]: line for line in cut.stdout.splitlines() if len(line.split()) > 1}
    assert flags["converged no"] and "lower bound" in flags["effective period"]
    assert "+/-" not in cut.stdout and "estimated error" not in cut.stdout  # no peak: no comparison made
    plain = tethernet("run", "--set", "net.knots_per_side=5", "--quiet")
    assert plain.returncode == 0, plain.stderr
    assert "estimated error" in {line.split("  ")[0]: line for line in plain.stdout.splitlines()}["effective period"]


@pytest.mark.parametrize("segments", [2, 3])
def test_segmented_cables_are_laid_out_in_runs_of_the_kernel(segments):
    """With a cable's interior points numbered cable by cable, no two consecutive springs had the same end
    offset: each of a 5 x 5 net's 120 springs (3 segments) took a run of its own, padded to 8 lanes (1,320
    spring slots), and a step cost 6.6 times that of the unsegmented net. Segment-major, the springs fill
    at most 2.5 times their number of slots (2.15 with 2 segments, 1.4 with 3), and the net is the same:
    each cable's polyline joins its two knots through its own interior points, evenly spaced, and the
    springs are its segments."""
    from sim.massspring.kernel import cable_layout
    from sim.massspring.model import build_mass_spring
    from sim.net import net_topology

    scenario = Scenario.model_validate({"net": {"knots_per_side": 5, "segments_per_cable": segments}})
    model = build_mass_spring(scenario)
    runs, params, _ = cable_layout(model.springs, model.rest_length, model.stiffness, model.damping,
                                   model.mass.size)
    assert params.shape[1] <= 2.5 * model.springs.shape[0]
    cables = net_topology(5).cables
    assert np.array_equal(model.polylines[:, 0], cables[:, 0]) and np.array_equal(model.polylines[:, -1], cables[:, 1])
    interior = model.polylines[:, 1:-1].ravel()
    assert sorted(interior) == list(range(25, 25 + interior.size))  # every interior point in one cable
    along = model.position[model.polylines]  # (C, segments + 1, 3): evenly spaced from knot to knot
    assert np.allclose(np.diff(along, axis=1), (along[:, -1:] - along[:, :1]) / segments)
    segment_pairs = {frozenset(pair) for line in model.polylines for pair in zip(line[:-1], line[1:], strict=True)}
    assert {frozenset(pair) for pair in model.springs.tolist()} == segment_pairs
    assert len(segment_pairs) == model.springs.shape[0]


@pytest.mark.parametrize(
    ("data", "field", "allowed"),
    [
        ({"bullets": {"speed": -1}}, "bullets.speed", "allowed: (0, 200] m/s"),
        ({"bullets": {"mass": 1000}}, "bullets.mass", "allowed: [0.001, 100] kg"),
        ({"net": {"knots_per_side": 1}}, "net.knots_per_side", "allowed: 2 to 41"),
        ({"orbit": {"eccentricity": 0.95}}, "orbit.eccentricity", "allowed: [0, 0.9)"),
        ({"orbit": {"state_vector": {"position": [1e10, 0, 0], "velocity": [0, 0, 7500]}}},
         "orbit.state_vector.position.0", "allowed: [-1e+09, 1e+09] m"),
        ({"approach": {"target_distance": 5}, "target": {"shape": "sphere", "radius": -1}}, "target.radius",
         "allowed: (0, 20] m"),
    ],
)
def test_a_crossed_bound_names_the_allowed_range(data, field, allowed):
    """pydantic names only the bound crossed ("Input should be greater than 0"); the message adds the whole
    range and the unit, read from the field (sim.field_range), the error's type and location kept."""
    with pytest.raises(ValidationError) as excinfo:
        Scenario.model_validate(data)
    (item,) = [item for item in excinfo.value.errors() if ".".join(map(str, item["loc"])) == field]
    assert item["msg"].endswith(allowed) and item["type"].startswith(("greater_than", "less_than"))


def test_a_campaign_names_the_allowed_range_of_its_design_and_its_base():
    from sim.campaign.designs import CampaignSpec

    design = {"kind": "monte_carlo", "samples": 0, "seed": 1,
              "distributions": {"bullets.speed": {"normal": {"mean": 10, "std": 1}}}}
    with pytest.raises(ValidationError) as excinfo:
        CampaignSpec.model_validate({"name": "x", "base": {"bullets": {"speed": 0}}, "design": design})
    messages = {".".join(map(str, item["loc"])): item["msg"] for item in excinfo.value.errors()}
    assert messages["base.bullets.speed"].endswith("allowed: (0, 200] m/s")
    assert messages["design.monte_carlo.samples"].endswith("allowed: 1 to 20000")


def test_cli_bad_input_names_the_allowed_range():
    bad = tethernet("run", "--set", "bullets.speed=-1", "--quiet")
    assert bad.returncode == 2
    assert "bullets.speed: Input should be greater than 0; allowed: (0, 200] m/s" in bad.stderr


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"numerics": {"time_step": 5e-324, "auto_step": False, "t_end": 5e-324, "output_interval": 1e-3}},
         "numerics.time_step"),
        ({"numerics": {"output_interval": 5e-324}}, "numerics.output_interval"),
        ({"engine": "ancf", "net": {"knots_per_side": 3}, "ancf": {"max_time_step": 5e-324},
          "numerics": {"t_end": 1e-3}}, "ancf.max_time_step"),
    ],
)
def test_a_vanishing_step_is_refused_at_its_field(data, field):
    """A step or output interval of a denormal size passed `gt=0` and the run failed as an internal error
    (OverflowError: the run loop's chunk of 50 ms divided by it); now the field refuses it with its range."""
    with pytest.raises(ValidationError) as excinfo:
        simulate(data)
    assert field in error_fields(excinfo) and "allowed: [1e-0" in str(excinfo.value)


def test_cli_names_a_malformed_file_and_lists_the_fields_of_a_misspelt_path(tmp_path):
    broken = tmp_path / "broken.json"
    broken.write_text('{"net": {')
    done = tethernet("run", str(broken))
    assert done.returncode == 2 and f"{broken} is not JSON" in done.stderr and "Traceback" not in done.stderr
    done = tethernet("run", "--set", "bullets.sped=3")
    assert done.returncode == 2
    assert "bullets has no field 'sped'; its fields: mass, speed, shooting_angle" in done.stderr


def test_a_target_around_the_folded_net_is_refused_at_its_distance():
    """A 20 m sphere 1 mm from the net gun ran and failed as a numerical blow-up (the net started inside the
    body); now the run is refused at its start, naming the field, before it integrates."""
    from sim import ScenarioError

    with pytest.raises(ScenarioError) as excinfo:
        simulate({"target": {"shape": "sphere", "radius": 20.0}, "approach": {"target_distance": 0.001}})
    assert excinfo.value.field == "approach.target_distance"
    assert "the folded net starts inside the target: 121 of its 121 knots" in excinfo.value.message
    # sim.preflight (the service's submission check) refuses it too, without integrating.
    from sim import preflight

    with pytest.raises(ScenarioError) as excinfo:
        preflight({"target": {"shape": "sphere", "radius": 20.0}, "approach": {"target_distance": 0.001}})
    assert excinfo.value.field == "approach.target_distance"
    # A box across the shot: the knots inside it, not its bounding sphere, decide (0.45 m short of its face).
    box = {"shape": "box", "edges": (4.0, 0.2, 4.0), "mass": 100.0}  # thin along the shot (LVLH y)
    with pytest.raises(ScenarioError):
        simulate({"target": box, "approach": {"target_distance": 0.1}})
    result = simulate({"target": box, "approach": {"target_distance": 0.55},
                       "numerics": {"t_end": 0.01, "auto_step": False}})
    assert result.metrics.simulated_time > 0


def test_an_orbit_whose_perigee_is_below_100_km_is_refused_at_its_eccentricity_with_its_range():
    """770 km circular altitude with e = 0.5: the perigee would be 2,804 km below ground. Refused at
    orbit.eccentricity with the range this semi-major axis allows, 1 - (R_E + 100 km) / a = 0.09373; it was told
    at orbit (the whole section, as "Value error, perigee altitude ... is below the limit of 100 km") with no
    range. The bound itself is accepted."""
    from sim.cli import format_validation_error

    with pytest.raises(ValidationError) as caught:
        Scenario.model_validate({"orbit": {"eccentricity": 0.5}})
    (item,) = caught.value.errors()
    assert item["loc"] == ("orbit", "eccentricity"), item
    assert format_validation_error(caught.value) == (
        "orbit.eccentricity: puts the perigee at -2804.1 km, below the limit of 100 km; allowed with a semi-major "
        "axis of 7148.1 km: [0, 0.09373]"
    )
    Scenario.model_validate({"orbit": {"eccentricity": 0.0937}})


@pytest.mark.parametrize(("velocity", "told"), [
    ((0.0, 0.0, 0.0), "the velocity is radial or zero: no orbital plane"),
    ((100.0, 0.0, 0.0), "the velocity is radial or zero: no orbital plane"),
    # Below the circular speed r is the apogee: r_p = r / (2 mu / (r v^2) - 1) = 4,785 km, 1,593 km underground.
    ((0.0, 6800.0, 0.0), "perigee at -1593.2 km; allowed: at least 100 km up"),
    ((0.0, 11000.0, 0.0), "eccentricity 1.125; allowed: below 0.9"),
])
def test_a_state_vector_is_held_to_the_orbits_the_elements_allow(velocity, told):
    """An audit's finding: a zero or radial velocity (no orbital plane: the LVLH frame divided by zero) and orbits
    whose perigee is in the atmosphere were accepted, and the run failed blaming numerics.time_step ("numerical
    blow-up", "energy balance drifted by 298 %"). They are refused at the velocity now, with the allowed range; a
    7,000 km orbit at 7.5 km/s runs as before."""
    data = {"orbit": {"state_vector": {"position": [7e6, 0.0, 0.0], "velocity": list(velocity)}}}
    with pytest.raises(ValidationError) as caught:
        Scenario.model_validate(data)
    (item,) = caught.value.errors()
    assert item["loc"] == ("orbit", "state_vector", "velocity") and told in item["msg"], item
    Scenario.model_validate({"orbit": {"state_vector": {"position": [7e6, 0.0, 0.0], "velocity": [0.0, 7500.0, 0.0]}}})


@pytest.mark.parametrize("value", [0, 1, "true", "no", 1.0])
@pytest.mark.parametrize("path", ["ancf.tension_only", "numerics.verify", "perturbations.drag"])
def test_a_boolean_takes_only_true_or_false(path, value):
    """Found by the fuzzer (CI, twenty-sixth session): ``"tension_only": 0`` was read as false (pydantic's lax
    booleans take 0, 1 and words), against the OpenAPI document's boolean. As a number refuses a boolean."""
    section, name = path.split(".")
    with pytest.raises(ValidationError) as caught:
        Scenario.model_validate({section: {name: value}})
    (item,) = caught.value.errors()
    assert item["loc"] == (section, name) and item["type"] == "bool_type", item
    assert getattr(getattr(Scenario.model_validate({section: {name: False}}), section), name) is False


def test_a_run_ends_within_t_end():
    """t_end is the upper bound of simulated time. An audit's finding: the last sample was the first whole interval
    at or past it, so a t_end of 0.3333 s ran to 0.334 s and one of 0.05 s with 0.1 s samples to 0.1 s (and gave
    that as its deployment time); an interval above t_end is refused at its field now."""
    result = simulate({"net": {"knots_per_side": 3}, "numerics": {"t_end": 0.3333, "auto_step": False,
                                                                  "stop_after_first_expansion": False}})
    assert result.time[-1] == pytest.approx(0.333) and result.metrics.simulated_time <= 0.3333
    with pytest.raises(ValidationError) as caught:
        Scenario.model_validate({"numerics": {"t_end": 0.05, "output_interval": 0.1}})
    (item,) = caught.value.errors()
    assert item["loc"] == ("numerics", "output_interval") and "at most numerics.t_end (0.05 s)" in item["msg"]


def test_the_lowest_semi_major_axis_documented_is_accepted():
    """An audit's finding: the documented minimum 6,478 km was below R_E + 100 km (6,478.137 km), so it was refused
    at the eccentricity ("allowed ... [0, 0]", the eccentricity being 0 already); the bound is R_E + 100 km now."""
    assert Scenario.model_validate({"orbit": {"semi_major_axis": 6478137.0}}).orbit.semi_major() == 6478137.0
    with pytest.raises(ValidationError) as caught:
        Scenario.model_validate({"orbit": {"semi_major_axis": 6478136.0}})
    assert [item["loc"] for item in caught.value.errors()] == [("orbit", "semi_major_axis")]


@pytest.mark.parametrize(("data", "loc", "told"), [
    ({"numerics": {"time_step": 1e-3, "output_interval": 1e-4, "auto_step": False}}, ("numerics", "output_interval"),
     "numerics.output_interval: must be at least numerics.time_step (0.001 s)"),
    ({"orbit": {"state_vector": {"position": [1e6, 0, 0], "velocity": [0, 7000, 0]}}},
     ("orbit", "state_vector", "position"),
     "orbit.state_vector.position: is inside the Earth: |r| = 1000000 m is below R_E = 6378137 m"),
])
def test_a_check_across_fields_is_told_at_the_field_to_change(data, loc, told):
    """An output interval below the step, a state vector inside the Earth: told at that field, where they were
    told at the section (numerics, orbit.state_vector) as "Value error, ..."."""
    from sim.cli import format_validation_error

    with pytest.raises(ValidationError) as caught:
        Scenario.model_validate(data)
    (item,) = caught.value.errors()
    assert item["loc"] == loc, item
    assert format_validation_error(caught.value) == told


@pytest.mark.parametrize(("data", "told"), [
    ({"bullets": {"speed": True}}, "bullets.speed: must be a number, not true"),
    ({"net": {"segments_per_cable": True}}, "net.segments_per_cable: must be an integer, not true"),
    ({"approach": {"target_distance": 6}, "target": {"shape": "sphere", "radius": True}},
     "target.radius: must be a number, not true"),
    ({"approach": {"target_distance": 6}, "target": {"shape": "sphere", "radius": 0.5, "offset": [math.nan, 0, 0]}},
     "target.offset.0: Input should be a finite number"),
    # Found by the fuzzer (CI, twenty-sixth session): a vector's boolean was read as 0 or 1, a number's string as
    # its number, against the OpenAPI document's number; a custom material's too.
    ({"perturbations": {"constant_acceleration": [0, 0, False]}},
     "perturbations.constant_acceleration.2: must be a number, not false"),
    ({"bullets": {"speed": "20"}}, "bullets.speed: must be a number, not a string ('20')"),
    ({"orbit": {"state_vector": {"position": [7e6, 0, True], "velocity": [0, 7500, 0]}}},
     "orbit.state_vector.position.2: must be a number, not true"),
    ({"net": {"material": {"name": "x", "youngs_modulus": "1e9", "density": 1000.0, "tensile_strength": 1e9,
                           "elongation_at_break": 0.1}}},
     "net.material.youngs_modulus: must be a number, not a string ('1e9')"),
    ({"orbit": {"epoch": 0}}, 'orbit.epoch: must be an ISO 8601 date-time, e.g. "2026-01-01T00:00:00Z", not a number'),
    # An audit's finding: a NaN (a JSON file may hold one) was told "finite number" without the field's range.
    ({"bullets": {"speed": math.nan}}, "bullets.speed: Input should be a finite number; allowed: (0, 200] m/s"),
])
def test_a_boolean_or_a_nan_where_a_number_is_expected_is_refused_at_the_field(data, told):
    """pydantic read ``true`` as 1: the speed ran at 1 m/s and a cable of one segment was built. The target's
    sections did not refuse NaN as the others do: an offset of NaN failed as "Value error, cannot convert float
    NaN to integer" at the scenario (the CLI reads NaN from a JSON file). A switch stays a boolean."""
    from sim.cli import format_validation_error

    with pytest.raises(ValidationError) as caught:
        Scenario.model_validate(data)
    assert format_validation_error(caught.value) == told
    assert Scenario.model_validate({"perturbations": {"drag": True}}).perturbations.drag is True
