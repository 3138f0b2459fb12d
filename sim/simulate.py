"""``simulate`` and ``simulate_batch``: run scenarios with the engines they name (:mod:`sim.engines`)."""

from __future__ import annotations

from sim.driver import ProgressCallback, run
from sim.engines import get_engine
from sim.result import SimulationResult
from sim.scenario import Scenario


def preflight(scenario: Scenario | dict) -> Scenario:
    """Validate a scenario and run the engine's cheap start-up checks (stability of the step) without
    integrating; returns the validated scenario.

    Raises ``pydantic.ValidationError`` or :class:`sim.ScenarioError`, each naming the field.
    """
    if not isinstance(scenario, Scenario):
        scenario = Scenario.model_validate(scenario)
    get_engine(scenario.engine).check(scenario)
    return scenario


def simulate(scenario: Scenario | dict, progress: ProgressCallback | None = None) -> SimulationResult:
    """Simulate one net deployment.

    Parameters
    ----------
    scenario : Scenario or dict
        The inputs; a dict is validated into a :class:`Scenario` (``pydantic.ValidationError`` names the
        offending field).
    progress : callable, optional
        Called with the fraction of ``numerics.t_end`` simulated so far, every 50 ms of simulated time.

    Raises
    ------
    sim.ScenarioError
        The scenario cannot be run as given (for example a step above the stability limit).
    sim.SimulationError
        The integration failed numerically.
    """
    if not isinstance(scenario, Scenario):
        scenario = Scenario.model_validate(scenario)
    return run(scenario, get_engine(scenario.engine).stepper, progress)


def simulate_batch(scenarios, progress=None) -> list:
    """Simulate many scenarios, integrating together those an engine can batch (the mass-spring SIMD lanes).

    Returns one entry per scenario, in order: its :class:`sim.SimulationResult`, or the exception that
    :func:`simulate` would have raised for it (``pydantic.ValidationError``, :class:`sim.ScenarioError`,
    :class:`sim.SimulationError`); a failing scenario never stops the others. Each result equals what
    :func:`simulate` gives for the scenario (same samples, same early stop, same metrics), except
    ``stats.wall_time``: a member's share of the batch's time.

    Scenarios are grouped by engine and the engine's ``batch_key``; groups of at least the engine's
    ``min_batch`` run through its ``run_batch``. Other scenarios (engines without batch capability, lone
    members) run with :func:`simulate`. ``progress`` is called with the fraction of scenarios finished.
    """
    total = len(scenarios)
    results: list = [None] * total
    finished = 0

    def report():
        nonlocal finished
        finished += 1
        if progress is not None:
            progress(finished / max(total, 1))

    groups: dict = {}
    alone = []
    for index, scenario in enumerate(scenarios):
        if not isinstance(scenario, Scenario):
            try:
                scenario = Scenario.model_validate(scenario)
            except Exception as error:  # noqa: BLE001 - reported for this scenario
                results[index] = error
                report()
                continue
        engine = get_engine(scenario.engine)
        key = engine.batch_key(scenario) if engine.min_batch else None
        if key is None:
            alone.append((index, scenario))
        else:
            groups.setdefault((engine.name, key), []).append((index, scenario))
    for (name, _), members in groups.items():
        engine = get_engine(name)
        if len(members) < engine.min_batch:
            alone.extend(members)
        else:
            alone.extend(engine.run_batch(members, results, report))
    for index, scenario in sorted(alone, key=lambda item: item[0]):
        try:
            results[index] = simulate(scenario)
        except Exception as error:  # noqa: BLE001 - reported for this scenario
            results[index] = error
        report()
    return results
