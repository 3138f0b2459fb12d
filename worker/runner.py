"""Run one simulation row: claim it, simulate with progress and lease heartbeats, store the outcome.

Independent of Celery (the task in :mod:`worker.tasks` is a thin wrapper), so it can be called from any
process that can reach the database.
"""

from __future__ import annotations

import logging
import time

from pydantic import ValidationError
from sqlalchemy.exc import OperationalError

from app.core.config import Settings
from app.db.session import session_factory
from sim import Scenario, ScenarioError, SimulationError, simulate
from worker import jobs

log = logging.getLogger(__name__)


class JobLost(Exception):
    """The row stopped being ours while running: cancelled, or taken over after a lost lease."""


class ProgressReporter:
    """The ``progress`` callback of :func:`sim.simulate`: writes progress and renews the lease, at most
    once per ``interval`` of wall time; aborts the run (raises :class:`JobLost`) when the row is no
    longer ours, which is how cancellation reaches a running job."""

    def __init__(self, session, claim: jobs.Claim, lease_seconds: float):
        self.session = session
        self.claim = claim
        self.lease_seconds = lease_seconds
        self.interval = min(1.0, lease_seconds / 5.0)
        self.last = time.monotonic()

    def __call__(self, fraction: float) -> None:
        now = time.monotonic()
        if now - self.last < self.interval:
            return
        self.last = now
        mine = True
        with jobs.unless_database_away(self.session, f"simulation {self.claim.simulation_id}: heartbeat"):
            mine = jobs.heartbeat(self.session, self.claim, float(fraction), self.lease_seconds)
        if not mine:
            raise JobLost(self.claim.simulation_id)


SOFT_LIMIT_MESSAGE = (
    "stopped after the soft time limit of {seconds:g} s of wall time (TETHERNET_TASK_SOFT_TIME_LIMIT); reduce "
    "the work (numerics.t_end, net.knots_per_side)"
)


def failure_of(error: Exception) -> tuple[str, str | None] | None:
    """What to store for a run that raised ``error``: ``(message, field)`` for the failures of the run
    itself (invalid scenario, not runnable, numerical blow-up); None for anything else (an internal error)."""
    if isinstance(error, ScenarioError):
        return error.message, error.field
    if isinstance(error, ValidationError):
        first = error.errors()[0]
        return f"invalid scenario: {first['msg']}", ".".join(str(part) for part in first["loc"])
    if isinstance(error, SimulationError):
        return str(error), None
    return None


def execute(simulation_id: str, settings: Settings, soft_limit_error: type[BaseException] | None = None) -> str:
    """Run the job; returns what happened (for logs). ``soft_limit_error`` is Celery's
    ``SoftTimeLimitExceeded`` when called from the task."""
    session = session_factory(settings.resolved_database_url)()
    try:
        outcome = jobs.claim(session, simulation_id, settings.lease_seconds, settings.max_attempts)
        if isinstance(outcome, jobs.Skip):
            log.info("simulation %s skipped: %s", simulation_id, outcome.reason)
            return f"skipped: {outcome.reason}"
        claim = outcome
        log.info("simulation %s started (attempt %d)", simulation_id, claim.attempt)
        try:
            scenario = Scenario.model_validate(claim.scenario)
            result = simulate(scenario, progress=ProgressReporter(session, claim, settings.lease_seconds))
        except JobLost:
            status = jobs.status_of(session, simulation_id)
            log.info("simulation %s stopped: now %s", simulation_id, status)
            return f"stopped: {status}"
        except (ScenarioError, ValidationError, SimulationError) as error:
            jobs.store_failure(session, claim, *failure_of(error))
            return "failed"
        except BaseException as error:
            if soft_limit_error is not None and isinstance(error, soft_limit_error):
                jobs.store_failure(session, claim, SOFT_LIMIT_MESSAGE.format(seconds=settings.task_soft_time_limit))
                return "failed"
            if not isinstance(error, Exception):
                raise
            if isinstance(error, OperationalError):
                # The database, not the run: never stored as the run's failure (the task is retried, or the
                # sweeper sends the job again once its lease lapses).
                jobs.rollback_quietly(session)
                raise
            log.exception("simulation %s: internal error", simulation_id)
            session.rollback()
            jobs.store_failure(session, claim, f"internal error: {type(error).__name__}: {error}")
            return "failed"
        if jobs.store_success(session, claim, result):
            log.info("simulation %s succeeded in %.2f s", simulation_id, result.stats.spent_wall_time)
            return "succeeded"
        return f"result discarded: now {jobs.status_of(session, simulation_id)}"
    finally:
        session.close()
