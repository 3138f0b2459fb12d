"""``simulate``: run one scenario with the engine it names."""

from __future__ import annotations

from sim.driver import ProgressCallback, StepperFactory, run
from sim.result import SimulationResult
from sim.scenario import Scenario


def _stepper_factory(engine: str) -> StepperFactory:
    if engine == "mass_spring":
        from sim.massspring.engine import MassSpringStepper

        return MassSpringStepper
    if engine == "ancf":
        from sim.ancf.engine import AncfStepper

        return AncfStepper
    raise ValueError(f"unknown engine {engine!r}")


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
