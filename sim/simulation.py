"""``simulate`` and ``simulate_batch``: run scenarios with the engines they name (:mod:`sim.engines`)."""

from __future__ import annotations

import math

from sim import limits
from sim.accuracy import (
    MAX_REFINEMENTS,
    SENSITIVITY_PROBE,
    relative_changes,
    same_capture,
    sampling_errors,
    within_limits,
)
from sim.driver import ProgressCallback, metric_definition, run
from sim.engines import get_engine
from sim.errors import SimulationError
from sim.result import SimulationResult
from sim.scenario import Scenario


def preflight(scenario: Scenario | dict) -> Scenario:
    """Validate a scenario and run the engine's cheap start-up checks (stability of the step; a folded net
    clear of the target, :meth:`sim.engines.Engine.check_run`) without integrating; returns the validated
    scenario.

    Raises ``pydantic.ValidationError`` or :class:`sim.ScenarioError`, each naming the field.
    """
    if not isinstance(scenario, Scenario):
        scenario = Scenario.model_validate(scenario)
    engine = get_engine(scenario.engine)
    engine.check(scenario)
    engine.check_run(scenario)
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
    return _outcome(_finish_alone(AccuracyPlan(scenario), progress))


def _outcome(outcome):
    if isinstance(outcome, Exception):
        raise outcome
    return outcome


def _at_step(scenario: Scenario, time_step: float) -> Scenario:
    numerics = scenario.numerics.model_copy(update={"time_step": time_step})
    return scenario.model_copy(update={"numerics": numerics})


def companion_scenario(scenario: Scenario, time_step: float) -> Scenario:
    """The companion run of ``scenario``: exactly ``time_step`` (the automatic step would move it back to the
    result's), no verification, and the bullets' speed perturbed by ``SENSITIVITY_PROBE`` (see
    :mod:`sim.accuracy`)."""
    numerics = scenario.numerics.model_copy(update={"time_step": time_step, "auto_step": False, "verify": False})
    bullets = scenario.bullets.model_copy(update={"speed": scenario.bullets.speed * (1.0 + SENSITIVITY_PROBE)})
    return scenario.model_copy(update={"numerics": numerics, "bullets": bullets})


def _companion(scenario: Scenario, engine, time_step: float):
    """The companion run of a result at ``time_step`` (:meth:`sim.engines.Engine.companion_step`), or None if
    the engine has none or it blew up. A coarse companion that blows up (it may run close to the stability
    limit) is replaced by one at half the step. A generator of the runs it needs (see :class:`AccuracyPlan`)."""
    step = engine.companion_step(scenario, time_step)
    if step is None:
        return None
    try:
        return (yield companion_scenario(scenario, step))
    except SimulationError:
        if step < time_step:
            return None
    try:
        return (yield companion_scenario(scenario, time_step / 2.0))
    except SimulationError:
        return None


def _accuracy_runs(scenario: Scenario):
    """The first run of ``scenario`` and the accuracy guarantee (:mod:`sim.accuracy`) as a generator: it
    yields each scenario to run (the first run, companions, refinements, the verification rerun), is sent
    its result or thrown the exception its run raised, and returns the final result.

    With ``numerics.auto_step``: the engine's pre-check (:meth:`sim.engines.Engine.judge`) either declines
    (None: not converged, no rerun), asks for a finer step (False), or lets the run be compared with a
    companion run (:func:`companion_scenario`) at another step (:meth:`sim.engines.Engine.companion_step`,
    coarser if the stability limit allows, else half the step): each metric's
    estimated error (``estimated_errors``) must be within ``METRIC_LIMITS``; else the step is halved (at most
    ``MAX_REFINEMENTS`` times, within the library's work limit) and the new result gets a companion of its
    own, and must be within the limits of the run it refines too (a second sample of the net's sensitivity,
    at no cost). With ``numerics.verify``: a rerun at half the step, each metric's relative change stored.
    Sets ``metrics.converged``, ``metrics.estimated_error`` (the final result's comparisons),
    ``metrics.step_refinements`` and ``metrics.numerical_error``."""
    engine = get_engine(scenario.engine)
    result = yield scenario
    verdict = engine.judge(result) if scenario.numerics.auto_step else None
    refinements = 0
    previous = None
    estimates = None
    confirmed = None  # whether the runs compared with the result reached its capture outcome (None: none compared)
    while verdict is not None:
        if verdict is True:
            companion = yield from _companion(scenario, engine, result.stats.time_step)
            if companion is None:
                verdict = None
                break
            others = [other for other in (companion, previous) if other is not None]
            estimates = _largest([estimated_errors(result, other, engine.order(scenario)) for other in others])
            confirmed = all(same_capture(result.metrics, other.metrics) for other in others)
            # Every comparison within the limits is the largest within them (a non-finite one wins).
            if within_limits(estimates) and confirmed:
                break
            verdict = False
        if refinements >= MAX_REFINEMENTS:
            break
        finer = _at_step(scenario, result.stats.time_step / 2.0)
        if engine.work(finer).core_seconds > limits.MAX_CORE_SECONDS:
            break
        previous, result = result, (yield finer)
        estimates = confirmed = None
        refinements += 1
        verdict = engine.judge(result)
    if scenario.numerics.verify:
        half = yield _at_step(scenario, result.stats.time_step / 2.0)
        changes = relative_changes(result.metrics.model_dump(), half.metrics.model_dump())
        result.metrics.numerical_error = changes
        confirmed = confirmed is not False and same_capture(result.metrics, half.metrics)
        verdict = within_limits(changes) and confirmed and verdict is not False
    # The samples the metrics are read from must resolve them too: no step change shows their error (sim.accuracy).
    # Read for the final result alone: 1.0 ms on 3,000 samples, beside 0.4 ms for the metrics themselves.
    result.metrics.sampling_error = sampling_errors(result.time, result.area, result.area_rate, result.com,
                                                    result.com_velocity, result.metrics, **metric_definition(scenario))
    result.metrics.sampling_resolved = within_limits(result.metrics.sampling_error)
    result.metrics.converged = verdict is True and result.metrics.sampling_resolved
    result.metrics.capture_outcome_confirmed = confirmed if result.metrics.capture_outcome is not None else None
    result.metrics.estimated_error = estimates
    result.metrics.step_refinements = refinements
    result.scenario = scenario
    return result


class AccuracyPlan:
    """The runs one scenario's result takes (:func:`_accuracy_runs`), one at a time: :attr:`request` is the
    scenario to run next, :meth:`give` takes its outcome. Whoever runs the requests (one by one, or in an
    engine's batch beside other plans' requests) gets the same final outcome, since each run's result is
    that of :func:`sim.driver.run` of its scenario."""

    def __init__(self, scenario: Scenario):
        self._runs = _accuracy_runs(scenario)
        self.request: Scenario = next(self._runs)
        """The scenario to run next (the first run to begin with)."""
        self.outcome = None
        """The final outcome once :meth:`give` returned True: the result, or the exception."""
        self._wall_time = 0.0
        self._run_count = 0

    def give(self, outcome) -> bool:
        """The outcome of :attr:`request` (a result, or the exception its run raised); True if the plan now
        has its final outcome, else :attr:`request` is the next run. The final result's ``stats`` get the
        wall time and the count of every run given (``total_wall_time``, ``runs``)."""
        self._run_count += 1
        if isinstance(outcome, SimulationResult):
            self._wall_time += outcome.stats.wall_time
        if self._decide(outcome):
            if isinstance(self.outcome, SimulationResult):
                self.outcome.stats.total_wall_time = self._wall_time
                self.outcome.stats.runs = self._run_count
                self.outcome = _finite(self.outcome)
            return True
        return False

    def _decide(self, outcome) -> bool:
        try:
            if isinstance(outcome, BaseException):
                self.request = self._runs.throw(outcome)
            else:
                self.request = self._runs.send(outcome)
        except StopIteration as done:
            self.outcome = done.value
            return True
        except Exception as error:  # noqa: BLE001 - the outcome simulate() raises
            self.outcome = error
            return True
        return False


def _finite(result: SimulationResult):
    """``result``, or the :class:`SimulationError` it is if a metric is not a finite number: a NaN is no
    result to report (nor one that JSON, PostgreSQL's included, can store)."""
    bad = result.metrics.non_finite()
    if not bad:
        return result
    return SimulationError(f"the run gave a non-finite {', '.join(bad)} (not a result; please report the scenario)")


def _finish_alone(plan: AccuracyPlan, progress: ProgressCallback | None = None):
    """Run ``plan``'s requests one by one; its final outcome (a result or an exception).

    Every run reports to ``progress``, the fraction never going back: a later run (companion, refinement,
    verification) reports the fraction already reached until it passes it, so a worker keeps renewing its
    job's lease while a user's progress bar does not restart."""
    if progress is not None:
        progress = _never_back(progress)
    while True:
        try:
            outcome = run(plan.request, get_engine(plan.request.engine).stepper, progress)
        except Exception as error:  # noqa: BLE001 - given to the plan, which may go on (a companion blew up)
            outcome = error
        if plan.give(outcome):
            return plan.outcome


def _never_back(progress: ProgressCallback) -> ProgressCallback:
    reached = 0.0

    def report(fraction: float) -> None:
        nonlocal reached
        reached = max(reached, fraction)
        progress(reached)

    return report


def _largest(comparisons: list[dict[str, float]]) -> dict[str, float]:
    """Each metric's largest estimated error over ``comparisons`` (``estimated_errors`` against the runs a
    result is compared with), a non-finite one winning: what ``metrics.estimated_error`` reports [-]. A capture
    figure that only some comparisons have (a contact in one run only) takes the largest of those."""
    names = dict.fromkeys(name for errors in comparisons for name in errors)
    return {name: max((errors[name] for errors in comparisons if name in errors),
                      key=lambda value: value if math.isfinite(value) else math.inf) for name in names}


def estimated_errors(result: SimulationResult, companion: SimulationResult, order: int) -> dict[str, float]:
    """Each metric's (and figure's without a limit, :data:`sim.accuracy.PEAK_FIGURES` and
    :data:`sim.accuracy.CAPTURE_FIGURES`) relative error in ``result``
    [-], from its relative change to ``companion`` at another
    step (Richardson, p the integrator's order): the change over ``r^p - 1`` with ``r`` = companion step /
    result step for a coarser companion, times ``R^p / (R^p - 1)`` with ``R`` = result step / companion step
    for a finer one; but never below the change itself. The companion differs from the result also by the
    sensitivity probe (:mod:`sim.accuracy`), and a change that does not come from the step is not reduced
    by the ratio of the steps."""
    ratio = companion.stats.time_step / result.stats.time_step
    if ratio > 1.0:
        scale = 1.0 / max(ratio**order - 1.0, 1e-12)
    else:
        power = (1.0 / ratio) ** order
        scale = power / max(power - 1.0, 1e-12)
    changes = relative_changes(companion.metrics.model_dump(), result.metrics.model_dump())
    return {name: value * max(1.0, scale) for name, value in changes.items()}


class BatchOutcomes:
    """Where a batch's outcomes go: ``results[index]``, the ``on_result`` hook as soon as a scenario has its
    outcome, the progress fraction; and the ``check`` hook, asked between chunks of steps which scenarios
    to stop (an engine's ``run_batch`` calls :meth:`record` and :meth:`stops`).

    A scenario with an :class:`AccuracyPlan` in :attr:`plans` has its final outcome only once its plan has:
    each run's outcome goes to the plan, and a further run it asks for (a companion, a refinement) waits in
    :attr:`waiting` for the next batch of its key."""

    def __init__(self, total: int, progress=None, on_result=None, check=None, member_progress=None):
        self.results: list = [None] * total
        self.progress = progress
        self.member_progress = member_progress
        self.on_result = on_result
        self.check = check
        self.plans: dict[int, AccuracyPlan] = {}
        """Index -> the plan of a scenario without its final outcome yet."""
        self.waiting: dict[int, tuple | None] = {}
        """Index -> batch key (engine name, the engine's ``batch_key``; None: not batchable) of the plan's next
        run, in the order the runs were asked for."""
        self.charged: dict[int, float] = {}
        """Index -> wall time of the scenario's runs finished so far [s] (a lane's share, or alone)."""
        self.quiet: set[int] = set()
        """Scenarios whose first run finished in a batch: their further runs report no progress, so that
        ``member_progress`` rises once to 1 (their runs alone, in :func:`simulate`, each report from 0)."""
        self.stopped: dict = {}
        """Scenarios asked to stop before they started: index -> their outcome, recorded at their turn."""
        self.finished = 0

    def plan(self, index: int, scenario: Scenario) -> None:
        """Scenario ``index`` gets the accuracy guarantee: its first run waits for its batch."""
        self.plans[index] = AccuracyPlan(scenario)
        self._wait(index)

    def _wait(self, index: int) -> None:
        request = self.plans[index].request
        engine = get_engine(request.engine)
        key = engine.batch_key(request) if engine.min_batch else None
        self.waiting[index] = None if key is None else (engine.name, key)

    def record(self, index: int, outcome) -> None:
        """Scenario ``index``'s run in a lane has its outcome (a result or an exception): its plan's next run
        waits, or the scenario has its final outcome."""
        plan = self.plans.get(index)
        if plan is None:
            self.store(index, outcome)
            return
        if isinstance(outcome, SimulationResult):
            self.charge(index, outcome.stats.wall_time)
        if plan.give(outcome):
            self.store(index, plan.outcome)
        else:
            self.quiet.add(index)
            self._wait(index)

    def charge(self, index: int, seconds: float) -> None:
        self.charged[index] = self.charged.get(index, 0.0) + seconds

    def store(self, index: int, outcome) -> None:
        """Scenario ``index`` has its final outcome (a result or an exception)."""
        self.plans.pop(index, None)
        self.waiting.pop(index, None)
        self.results[index] = outcome
        self.finished += 1
        if self.on_result is not None:
            self.on_result(index, outcome)
        if self.progress is not None:
            self.progress(self.finished / max(len(self.results), 1))

    def advanced(self, index: int, fraction: float) -> None:
        """Scenario ``index`` has simulated ``fraction`` of its ``numerics.t_end`` (in a lane or alone)."""
        if self.member_progress is not None and index not in self.quiet:
            self.member_progress(index, fraction)

    def take_stopped(self, index: int) -> bool:
        """If scenario ``index`` was asked to stop before it started, record that outcome now (True)."""
        if index not in self.stopped:
            return False
        self.store(index, self.stopped.pop(index))
        return True

    def stops(self, running: dict) -> dict:
        """Ask ``check`` which scenarios to stop (``running``: index -> wall time of the run going on so far
        [s], to which the scenario's finished runs are added, :attr:`charged`); returns
        those among ``running``, and keeps the others (not started yet) in :attr:`stopped`."""
        if self.check is None:
            return {}
        stops = dict(self.check({index: self.charged.get(index, 0.0) + seconds
                                 for index, seconds in running.items()}) or {})
        for index, error in stops.items():
            if index not in running and self.results[index] is None:
                self.stopped.setdefault(index, error)
        return {index: error for index, error in stops.items() if index in running}


def simulate_batch(scenarios, progress=None, on_result=None, check=None, member_progress=None) -> list:
    """Simulate many scenarios, integrating together those an engine can batch (the mass-spring SIMD lanes).

    Returns one entry per scenario, in order: its :class:`sim.SimulationResult`, or the exception that
    :func:`simulate` would have raised for it (``pydantic.ValidationError``, :class:`sim.ScenarioError`,
    :class:`sim.SimulationError`); a failing scenario never stops the others. Each result equals what
    :func:`simulate` gives for the scenario (same samples, same early stop, same metrics), except
    ``stats.wall_time``: a member's share of the batch's time.

    Scenarios are grouped by engine and the engine's ``batch_key``; groups of at least the engine's
    ``min_batch`` run through its ``run_batch``. The further runs of their accuracy guarantee (companions,
    refinements, verification: :class:`AccuracyPlan`) are grouped the same way once asked for, and run in
    later batches (a member's final outcome comes after its companion's lane). Other scenarios (engines
    without batch capability, lone members, runs whose group stays too small) run one by one, the rest of
    their plan too.

    Hooks (all optional):

    - ``progress(fraction)``: the fraction of scenarios finished (0 to 1);
    - ``on_result(index, outcome)``: called once per scenario as soon as it has its outcome (the result or
      the exception), while the others are still running;
    - ``member_progress(index, fraction)``: the fraction of scenario ``index``'s ``numerics.t_end`` simulated
      so far, after each chunk of steps (what ``simulate``'s ``progress`` gets for a single run);
    - ``check(running) -> {index: exception}``: called between chunks of steps with the scenarios running
      now (index -> wall time charged to each so far [s]: its finished runs and the one going on); every scenario it
      names is stopped (or, not started yet, skipped) with that exception as its outcome.
    """
    outcomes = BatchOutcomes(len(scenarios), progress, on_result, check, member_progress=member_progress)
    for index, scenario in enumerate(scenarios):
        if not isinstance(scenario, Scenario):
            try:
                scenario = Scenario.model_validate(scenario)
            except Exception as error:  # noqa: BLE001 - reported for this scenario
                outcomes.store(index, error)
                continue
        outcomes.plan(index, scenario)
    alone = []
    while outcomes.waiting:
        groups: dict = {}
        for index, key in outcomes.waiting.items():
            groups.setdefault(key, []).append(index)
        alone.extend(groups.pop(None, []))
        for index in alone:
            outcomes.waiting.pop(index, None)
        # The group asked for first, with all the runs of its key waiting now: the lane members' companions
        # run in lanes after the first runs of their group (and with the first runs of another group at
        # their step).
        ready = [(key, members) for key, members in groups.items() if len(members) >= get_engine(key[0]).min_batch]
        if not ready:
            alone.extend(index for members in groups.values() for index in members)
            outcomes.waiting.clear()
            break
        (name, _), members = ready[0]
        for index in members:
            del outcomes.waiting[index]
        requests = [(index, outcomes.plans[index].request) for index in members]
        alone.extend(index for index, _ in get_engine(name).run_batch(requests, outcomes))
    for index in sorted(alone):
        if not outcomes.take_stopped(index):
            outcomes.store(index, _run_alone(index, outcomes))
    return outcomes.results


def _run_alone(index: int, outcomes: BatchOutcomes):
    """The rest of scenario ``index``'s plan, its runs one by one, with ``check`` asked and the progress
    reported after each chunk of steps; its final outcome."""
    import time as wallclock

    started = wallclock.perf_counter()

    def between_chunks(fraction: float) -> None:
        outcomes.advanced(index, fraction)
        stops = outcomes.stops({index: wallclock.perf_counter() - started})
        if index in stops:
            raise stops[index]

    hooked = outcomes.check is not None or outcomes.member_progress is not None
    return _finish_alone(outcomes.plans[index], progress=between_chunks if hooked else None)
