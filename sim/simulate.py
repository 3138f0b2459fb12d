"""``simulate``: run one scenario with the engine it names."""

from __future__ import annotations

from sim.driver import ProgressCallback, StepperFactory, run
from sim.result import SimulationResult
from sim.scenario import Scenario


def _engine_module(engine: str):
    if engine == "mass_spring":
        from sim.massspring import engine as module
    elif engine == "ancf":
        from sim.ancf import engine as module
    else:
        raise ValueError(f"unknown engine {engine!r}")
    return module


def _stepper_factory(engine: str) -> StepperFactory:
    module = _engine_module(engine)
    return module.MassSpringStepper if engine == "mass_spring" else module.AncfStepper


def preflight(scenario: Scenario | dict) -> Scenario:
    """Validate a scenario and run the engine's cheap start-up checks (stability of the step) without
    integrating; returns the validated scenario.

    Raises ``pydantic.ValidationError`` or :class:`sim.ScenarioError`, each naming the field.
    """
    if not isinstance(scenario, Scenario):
        scenario = Scenario.model_validate(scenario)
    check = getattr(_engine_module(scenario.engine), "preflight", None)
    if check is not None:
        check(scenario)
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
    return run(scenario, _stepper_factory(scenario.engine), progress)
