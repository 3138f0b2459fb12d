"""The engine registry: one :class:`Engine` object per simulation engine, in the spirit of
``scipy.integrate``'s ``METHODS``.

An engine owns everything that differs between engines: its name, the start-up checks of a scenario
(stability of the step, reported at the field), its step selection, its work estimate (in estimated
core-seconds, so that limits mean the same for every engine), its stepper for :func:`sim.driver.run`, its
batch capability (scenarios it can integrate together) and its diagnostics. Nothing else branches on an
engine's name: the scenario validates ``engine`` against :data:`ENGINES`, :func:`sim.simulate` and
:func:`sim.simulate_batch` ask the registry.

A new engine is one module defining an :class:`Engine` subclass plus one line here (in ``_BUILT_IN``), or,
from outside the project, ``register_engine(MyEngine())`` before the scenarios naming it are validated.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # only for annotations: the engines import the scenario, not the other way round
    from sim.driver import Stepper
    from sim.environment import RunEnvironment
    from sim.result import SimulationResult
    from sim.scenario import Scenario


def beyond_work_limit(whose: str, limit: float) -> str:
    """The part of a work-limit message naming the limit (``whose``: the library's or a service's), so that a
    service can tell a run beyond the library's limit by its own (:func:`app.services.limits.explain_bounds`)."""
    return f"above {whose} of {limit:.3g}"


@dataclass(frozen=True)
class WorkEstimate:
    """How much a run of a scenario costs, before it runs.

    ``node_steps`` is the engine's own count (integrated nodes or coordinate vectors x steps up to
    ``numerics.t_end``) weighted to mass-spring node-step equivalents (a run with a target counts the
    contact's finer step from the earliest time the net can near it, :meth:`Engine.step_count`);
    ``core_seconds`` the wall time it is expected to take on one core, from the engine's measured cost per
    node-step [s]. Both are upper bounds: a run that stops after the first expansion, or once capture is
    decided, takes less.
    """

    node_steps: float
    core_seconds: float
    time_step: float
    """The integration step the engine will take [s]."""
    contact_time_step: float | None = None
    """With a target: the finer step taken where the net is near it [s] (:meth:`Engine.step_count`)."""


class Engine:
    """One simulation engine. Subclasses set :attr:`name` and implement :meth:`time_step`,
    :meth:`node_count` and :meth:`stepper`; the rest has working defaults (no start-up checks beyond the
    step, no batch capability, no diagnostics)."""

    name: str = ""
    """The value of ``Scenario.engine`` that selects this engine."""
    description: str = ""
    """One line for documentation and dashboards."""
    node_step_weight: float = 1.0
    """Cost of one of this engine's unit-steps (see :meth:`node_count`) in mass-spring node-steps [-], so that
    ``WorkEstimate.node_steps`` counts the same for every engine."""
    work_fields: tuple[str, ...] = ("numerics.t_end",)
    """Scenario fields that reduce this engine's work, the most effective first (named in limit messages)."""

    # -- validation -------------------------------------------------------------------------------------
    def check(self, scenario: Scenario) -> None:
        """Cheap start-up checks (no integration): raise :class:`sim.ScenarioError` naming the field if a run
        of ``scenario`` would not start. Called when the scenario is validated and by
        :func:`sim.preflight`."""
        self.time_step(scenario)

    def check_run(self, scenario: Scenario) -> None:
        """Start-up checks that need the net as built for a run (e.g. a folded net inside the target): raise
        :class:`sim.ScenarioError` naming the field. Called by :func:`sim.preflight` and when a run starts, not
        while validating (tests drive point sets of their own beside bodies the folded net would overlap)."""

    # -- step selection ---------------------------------------------------------------------------------
    def time_step(self, scenario: Scenario) -> float:
        """The integration step [s] a run of ``scenario`` will take; raises :class:`sim.ScenarioError` if no
        acceptable step exists."""
        raise NotImplementedError

    # -- work -------------------------------------------------------------------------------------------
    def node_count(self, scenario: Scenario) -> int:
        """Integrated unknowns: point masses, or coordinate 3-vectors [-]."""
        raise NotImplementedError

    def seconds_per_node_step(self, scenario: Scenario) -> float:
        """Measured wall time of one step of one unknown on one core [s] (bench/simulation.py, bench/ancf.py)."""
        return 1.4e-7

    def work(self, scenario: Scenario) -> WorkEstimate:
        """The work estimate of a run up to ``numerics.t_end`` (see :class:`WorkEstimate`)."""
        from sim.errors import ScenarioError

        try:
            step = self.time_step(scenario)
        except ScenarioError:  # an unrunnable step is reported by check(); count the requested one
            step = scenario.numerics.time_step
        steps, contact_step = self.step_count(scenario, step)
        unit_steps = self.node_count(scenario) * steps
        return WorkEstimate(
            node_steps=unit_steps * self.node_step_weight,
            core_seconds=unit_steps * self.seconds_per_node_step(scenario),
            time_step=step,
            contact_time_step=contact_step,
        )

    def step_count(self, scenario: Scenario, time_step: float) -> tuple[float, float | None]:
        """(steps up to ``numerics.t_end`` [-], the finer step near a target [s] or None) at ``time_step`` [s];
        an engine that steps contact more finely (``has_contact``) counts it here."""
        return scenario.numerics.t_end / time_step, None

    def work_fields_for(self, scenario: Scenario) -> tuple[str, ...]:
        """The fields that reduce the work of a run of ``scenario``, the most effective first (the first is
        where a work-limit error points); :attr:`work_fields` unless the scenario says otherwise."""
        return self.work_fields

    def work_advice(self, scenario: Scenario) -> str:
        """What to change to reduce the work of a run of ``scenario``, for limit messages."""
        return "reduce " + ", ".join(self.work_fields_for(scenario))

    def check_work(self, scenario: Scenario, limit: float, whose: str = "the limit") -> None:
        """Raise :class:`sim.ScenarioError` at this engine's most effective work field if a run of
        ``scenario`` is estimated above ``limit`` core-seconds (``whose``: the library's or a service's limit,
        for the message)."""
        from sim.errors import ScenarioError

        work = self.work(scenario)
        if work.core_seconds > limit:
            raise ScenarioError(
                self.work_fields_for(scenario)[0],
                f"the run needs an estimated {work.core_seconds:.3g} core-seconds ({self.name} engine, up to "
                f"numerics.t_end), {beyond_work_limit(whose, limit)}: {self.work_advice(scenario)}",
            )

    # -- running ----------------------------------------------------------------------------------------
    def stepper(self, scenario: Scenario, environment: RunEnvironment) -> Stepper:
        """A :class:`sim.driver.Stepper` for one run."""
        raise NotImplementedError

    def judge(self, result: SimulationResult) -> bool | None:
        """Pre-check of the accuracy guarantee (:class:`sim.simulation.AccuracyPlan`): True (worth comparing
        with a companion run), False (halve the step first), None (this engine cannot establish it; the
        result says not converged unless ``numerics.verify`` does)."""
        return None

    def companion_step(self, scenario: Scenario, time_step: float) -> float | None:
        """The step [s] of the run a result at ``time_step`` is compared with: coarser when that is stable
        (cheaper), else finer; None if this engine has no such comparison."""
        return None

    def order(self, scenario: Scenario) -> int:
        """Order of accuracy of the integrator the scenario uses [-]."""
        return 2

    def diagnostics(self, stepper: Stepper) -> dict[str, Any]:
        """Engine-specific figures of a finished run (``SimulationResult.diagnostics``)."""
        return {}

    has_contact: bool = False
    """Whether the engine models net-target contact (``target`` in the scenario, :mod:`sim.capture`)."""

    # -- batches ----------------------------------------------------------------------------------------
    min_batch: int = 0
    """Smallest group worth running together; 0: this engine has no batch capability."""

    def batch_key(self, scenario: Scenario) -> tuple | None:
        """What scenarios must share to be integrated together, or None if this one cannot be."""
        return None

    def run_batch(self, members: list, outcomes) -> list:
        """Run ``members`` [(index, scenario)] of one batch key together; ``outcomes`` (a
        :class:`sim.simulation.BatchOutcomes`) takes each member's result or exception by ``record(index,
        outcome)`` as soon as it is known, and says between chunks of steps which runs to stop
        (``stops(running)``; ``take_stopped(index)`` before starting one). Returns the members to run alone."""
        return list(members)


class EngineRegistry(Mapping[str, Engine]):
    """Name -> :class:`Engine`. Built-in engines are imported on first use (their modules import the
    scenario, which validates names against this registry)."""

    def __init__(self, lazy: dict[str, str]):
        self._lazy = dict(lazy)
        self._engines: dict[str, Engine] = {}

    def __getitem__(self, name: str) -> Engine:
        if name not in self._engines:
            if name not in self._lazy:
                raise KeyError(name)
            module_name, attribute = self._lazy[name].split(":")
            engine = getattr(importlib.import_module(module_name), attribute)
            self._engines[name] = engine
        return self._engines[name]

    def __iter__(self) -> Iterator[str]:
        return iter(dict.fromkeys([*self._lazy, *self._engines]))

    def __len__(self) -> int:
        return len(set(self._lazy) | set(self._engines))

    def __contains__(self, name: object) -> bool:
        return name in self._lazy or name in self._engines

    def register(self, engine: Engine) -> Engine:
        if not engine.name:
            raise ValueError("an engine needs a name")
        self._lazy.pop(engine.name, None)
        self._engines[engine.name] = engine
        return engine

    def unregister(self, name: str) -> None:
        self._lazy.pop(name, None)
        self._engines.pop(name, None)


_BUILT_IN = {
    "mass_spring": "sim.massspring.engine:ENGINE",
    "ancf": "sim.ancf.engine:ENGINE",
}

ENGINES = EngineRegistry(_BUILT_IN)
"""Every engine by name."""


def register_engine(engine: Engine) -> Engine:
    """Add (or replace) ``engine`` under ``engine.name``; returns it, so it can decorate an instance."""
    return ENGINES.register(engine)


def get_engine(name: str) -> Engine:
    """The engine called ``name``; ``ValueError`` listing the known names otherwise."""
    try:
        return ENGINES[name]
    except KeyError:
        raise ValueError(f"unknown engine {name!r}; known: {', '.join(ENGINES)}") from None
