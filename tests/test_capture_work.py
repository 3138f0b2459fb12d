"""The work estimate of a run with a target counts the contact's finer step (sim.capture.work): it bounds the
steps the run takes, where the deployment-only count (t_end / step) fell short; a target the net cannot
reach before t_end adds nothing (tests/service/test_estimates_api.py: the endpoint)."""

from __future__ import annotations

import pytest

from sim import Scenario, ScenarioError, simulate
from sim.capture.contact import contact_step_limit
from sim.capture.work import capture_step_count, capture_steps, contact_refinement, earliest_near_time
from sim.engines import get_engine

SMALL_CAPTURE = {
    "net": {"knots_per_side": 5},
    "approach": {"target_distance": 6.0},
    "target": {"shape": "sphere", "radius": 0.5, "mass": 100.0},
    "numerics": {"t_end": 0.8, "snapshot_count": 0},
}
"""A 5 x 5 net reaching a sphere 6 m away at 0.56 s: about half the run at the contact step (1.5 s of wall)."""


def test_the_estimate_bounds_the_steps_of_a_capture_run():
    scenario = Scenario.model_validate(SMALL_CAPTURE)
    result = simulate(scenario)
    assert result.metrics.first_contact_time is not None, "the case must reach the contact step"
    step = result.stats.time_step  # the accuracy guarantee may have halved the engine's first step
    deployment_only = scenario.numerics.t_end / step
    assert result.stats.steps > deployment_only, "the case must take the contact step for part of the run"
    estimated = capture_step_count(scenario, step)
    assert result.stats.steps <= estimated, (result.stats.steps, estimated)
    # Not the crude bound of the whole run at the contact step: the flight before contact at the deployment's.
    assert estimated < contact_refinement(scenario, step) * deployment_only
    assert 0.0 < earliest_near_time(scenario) < result.metrics.first_contact_time

    engine = get_engine(scenario.engine)
    work = engine.work(scenario)
    assert work.time_step == step
    assert engine.node_count(scenario) * result.stats.steps <= work.node_steps
    assert work.node_steps == pytest.approx(engine.node_count(scenario) * capture_step_count(scenario, work.time_step))
    assert work.contact_time_step == pytest.approx(work.time_step / contact_refinement(scenario, work.time_step))
    assert work.contact_time_step <= contact_step_limit(scenario)


def test_the_core_seconds_of_a_capture_run_count_the_contact_steps_cost_and_the_companion_run():
    """The estimate's core-seconds: the steps at the deployment step, the steps at the contact step weighted by
    their cost (``CONTACT_STEP_COST``), and the companion run (``CAPTURE_COMPANION_SHARE``); its node-steps stay
    the count of steps; a deployment-only scenario's core-seconds are its node-steps at the measured cost."""
    from sim.massspring.engine import CAPTURE_COMPANION_SHARE, CONTACT_STEP_COST

    scenario = Scenario.model_validate(SMALL_CAPTURE)
    engine = get_engine(scenario.engine)
    work = engine.work(scenario)
    base, contact = capture_steps(scenario, work.time_step)
    assert base > 0 and contact > 0
    assert work.node_steps == pytest.approx(engine.node_count(scenario) * (base + contact))
    assert work.core_seconds == pytest.approx(engine.node_count(scenario) * engine.seconds_per_node_step(scenario) * (
        base + CONTACT_STEP_COST * contact) * (1 + CAPTURE_COMPANION_SHARE))
    assert CONTACT_STEP_COST > 1 and CAPTURE_COMPANION_SHARE > 0

    without = Scenario.model_validate({key: value for key, value in SMALL_CAPTURE.items() if key != "target"})
    plain = without.work()
    assert plain.core_seconds == pytest.approx(plain.node_steps * engine.seconds_per_node_step(without))


def test_a_target_out_of_reach_before_t_end_adds_no_work():
    far = Scenario.model_validate({**SMALL_CAPTURE, "approach": {"target_distance": 30.0}})
    without = Scenario.model_validate({key: value for key, value in SMALL_CAPTURE.items() if key != "target"})
    assert earliest_near_time(far) >= far.numerics.t_end
    assert far.work().node_steps == pytest.approx(without.work().node_steps)
    assert without.work().contact_time_step is None



BASELINE_CAPTURE = {"approach": {"target_distance": 4.5}, "target": {"shape": "sphere", "radius": 0.5, "mass": 1000.0}}


def test_a_work_limit_error_names_the_contact_stiffness_that_makes_the_contact_step_fine():
    """contact.stiffness 1e12 (50,000 times the default) refines the contact step 345-fold and puts the run above
    the library's work limit: the error is at contact.stiffness and says how much finer it makes the step (it
    was at net.knots_per_side, the baseline's own 11)."""
    from pydantic import ValidationError

    with pytest.raises(ValidationError) as raised:
        Scenario.model_validate({**BASELINE_CAPTURE, "contact": {"stiffness": 1e12}})
    (error,) = raised.value.errors()
    assert error["loc"] == ("contact", "stiffness"), error
    assert "contact.stiffness 1e+12 makes it" in error["msg"] and "times finer than at its default" in error["msg"]
    finer = float(error["msg"].split("makes it ")[1].split(" times")[0])
    # The step scales as K^-0.4 (omega ~ K^0.4): (1e12 / 2e7)^0.4 = 75.8.
    default = type(Scenario().contact)().stiffness
    assert finer == pytest.approx((1e12 / default) ** 0.4, rel=1e-3)


def test_a_target_too_light_to_resolve_is_refused_at_its_mass():
    """A 1e-30 kg sphere: the contact step resolves a net point and the body together (their reduced mass), which
    puts the run far above the library's work limit: refused at target.mass, saying how much finer the mass makes
    the step, without advising a lighter target. Failed before: it validated, and every run failed at 1 ms with
    "numerical blow-up ... reduce numerics.time_step" (the radiation pressure on so light a body)."""
    from pydantic import ValidationError

    with pytest.raises(ValidationError) as raised:
        Scenario.model_validate({**BASELINE_CAPTURE, "target": {"shape": "sphere", "radius": 0.5, "mass": 1e-30}})
    (error,) = raised.value.errors()
    assert error["loc"] == ("target", "mass"), error
    assert "target.mass 1e-30 kg makes it" in error["msg"] and "times finer than at its default 1000 kg" in error["msg"]
    assert "reduce numerics.t_end" in error["msg"] and "reduce target.mass" not in error["msg"]


@pytest.mark.parametrize("target_mass", [1000.0, 500.0])
def test_a_capture_run_beyond_a_work_limit_at_the_default_contact_is_told_to_shorten_t_end(target_mass):
    """At the default contact the contact intervals run to numerics.t_end: that is the field named first, and the
    message says what share of the estimate the contact step is. A 500 kg target makes the contact step finer by
    3e-4 only (the net's point, not the body, sets the reduced mass): it was named first, "target.mass 500 kg
    makes it 1 times finer than at its default 1000 kg"."""
    target = {**BASELINE_CAPTURE["target"], "mass": target_mass}
    scenario = Scenario.model_validate({**BASELINE_CAPTURE, "target": target, "numerics": {"t_end": 30.0}})
    engine = get_engine(scenario.engine)
    limit = engine.work(scenario).core_seconds / 2
    with pytest.raises(ScenarioError) as raised:
        engine.check_work(scenario, limit)
    assert raised.value.field == "numerics.t_end"
    assert "contact step near the target" in raised.value.message and "times finer" not in raised.value.message


@pytest.mark.parametrize(("cable_factor", "bullet_factor"), [(100.0, 1000.0), (1000.0, 100.0)])
def test_the_stiffness_that_refines_the_contact_step_most_is_named_first(cable_factor, bullet_factor):
    """With both contact stiffnesses raised, the work fields name the one that makes the contact step finer
    first, whichever it is, then t_end and the net; each refines the step by its factor to the power 0.4
    (omega ~ K^0.4) within 1 %: the two defaults allow steps 0.4 % apart."""
    engine = get_engine("mass_spring")
    defaults = type(Scenario().contact)()
    scenario = Scenario.model_validate({**BASELINE_CAPTURE, "contact": {
        "stiffness": defaults.stiffness * cable_factor, "bullet_stiffness": defaults.bullet_stiffness * bullet_factor}})
    fields = engine.work_fields_for(scenario)
    stiffer, other = ("contact.bullet_stiffness", "contact.stiffness") if bullet_factor > cable_factor else (
        "contact.stiffness", "contact.bullet_stiffness")
    assert fields == (stiffer, other, "numerics.t_end", "net.knots_per_side", "net.segments_per_cable")
    advice = engine.work_advice(scenario)
    assert advice.startswith(f"reduce {stiffer}, {other}, numerics.t_end")
    for field, factor in (("contact.stiffness", cable_factor), ("contact.bullet_stiffness", bullet_factor)):
        finer = float(advice.split(f"; {field} ")[1].split("makes it ")[1].split(" times")[0])
        assert finer == pytest.approx(factor**0.4, rel=1e-2), (field, advice)


def test_a_light_target_is_named_among_the_stiffnesses_by_how_much_finer_it_makes_the_step_and_not_advised():
    """A 0.05 kg sphere with the bullets' stiffness 1000 times its default: the bullets' stiffness refines the step
    most (15.8x), the light target next (3.4x, named where it falls), the cables' stiffness (100x its default) last
    among them; the advice never tells to reduce the target's mass."""
    engine = get_engine("mass_spring")
    defaults = type(Scenario().contact)()
    scenario = Scenario.model_validate({
        **BASELINE_CAPTURE, "target": {**BASELINE_CAPTURE["target"], "mass": 0.05},
        "contact": {"stiffness": defaults.stiffness * 100, "bullet_stiffness": defaults.bullet_stiffness * 1000}})
    assert engine.work_fields_for(scenario)[:3] == ("contact.bullet_stiffness", "target.mass", "contact.stiffness")
    advice = engine.work_advice(scenario)
    assert advice.startswith("reduce contact.bullet_stiffness, contact.stiffness, numerics.t_end")
    assert "reduce target.mass" not in advice and "target.mass 0.05 kg makes it" in advice
