"""The campaign chunk task: the members of one chunk run as one batch through the campaign execution path
that ``tethernet campaign`` uses locally (:func:`sim.campaign.execution.run_members`: compatible members
integrated together in SIMD lanes, the others one by one), so the service runs at the batch engine's speed.

The rows' life is that of single simulations (:mod:`worker.jobs`), for many at once:

- **claim**: the batch's rows are claimed in one conditional ``UPDATE`` (:func:`worker.batch_claims.claim_many`);
  a row finished, cancelled or running elsewhere is skipped, so a chunk delivered twice runs nothing twice;
- **lease**: between chunks of steps the batch renews the lease of every claimed row still waiting or
  running, in one statement, at most every ``min(1 s, lease / 5)``; a row missing from the renewal's answer
  was cancelled (or swept and taken over) and its lane is stopped there;
- **time limit**: a member whose charged wall time (its share of the lanes' time, for its first run and
  the accuracy guarantee's companion runs) passes ``TETHERNET_TASK_SOFT_TIME_LIMIT`` is stopped and
  failed; the others go on;
- **progress**: each running member's fraction of ``numerics.t_end`` is written with the lease renewal (one
  statement), as a single run's is with its heartbeat;
- **outcome**: each member's outcome is stored as soon as it is final (after its companion's lane), so a
  worker killed mid-batch loses only what was in flight: those rows' leases run out and the sweeper of any
  live worker re-sends each one alone, as it does for a lost single simulation.
"""

from __future__ import annotations

import logging
import time

from sqlalchemy.exc import OperationalError

from app.core.config import Settings, get_settings
from app.core.tasks import RUN_CAMPAIGN_CHUNK
from app.db.campaign_status import refresh_status_by_id
from app.db.session import session_factory
from sim.campaign.execution import run_members
from worker import batch_claims, jobs
from worker.celery_app import celery_app
from worker.runner import SOFT_LIMIT_MESSAGE, failure_of

log = logging.getLogger(__name__)


class MemberLost(Exception):
    """The row stopped being ours while its batch ran: cancelled, or taken over after a lost lease."""


class MemberOverTime(Exception):
    """The member used up the per-run soft time limit."""


class Batch:
    """The claimed rows of one chunk while it runs: leases, stop decisions, outcomes as they come."""

    def __init__(self, session, settings: Settings, claims: list[jobs.Claim]):
        self.session = session
        self.settings = settings
        self.claims = {claim.simulation_id: claim for claim in claims}
        self.open = dict(self.claims)
        """Claimed rows without a stored outcome yet."""
        self.progress: dict[str, float] = {}
        """Fraction of ``numerics.t_end`` each running member has simulated, written with the next renewal."""
        self.interval = min(1.0, settings.lease_seconds / 5.0)
        self.last_beat = time.monotonic()
        self.tally: dict[str, int] = {}

    def count(self, what: str) -> None:
        self.tally[what] = self.tally.get(what, 0) + 1

    def advanced(self, simulation_id: str, fraction: float) -> None:
        """A member's progress, as a single run's (:class:`worker.runner.ProgressReporter`) but written with the
        batch's lease renewal."""
        self.progress[simulation_id] = fraction

    def check(self, running: dict[str, float]) -> dict[str, Exception]:
        """Between chunks of steps: renew the leases (throttled), stop the lost and the overdue members."""
        stops: dict[str, Exception] = {}
        limit = self.settings.task_soft_time_limit
        for simulation_id, seconds in running.items():
            if seconds > limit:
                stops[simulation_id] = MemberOverTime(SOFT_LIMIT_MESSAGE.format(seconds=limit))
        now = time.monotonic()
        if now - self.last_beat >= self.interval and self.open:
            self.last_beat = now
            mine = set(self.open)  # the database away for this renewal: every member runs on
            with jobs.unless_database_away(self.session, f"batch of {len(self.open)}: heartbeat"):
                mine = batch_claims.heartbeat_many(self.session, list(self.open.values()),
                                                   self.settings.lease_seconds, self.progress)
            for simulation_id in self.open:
                if simulation_id not in mine:
                    stops[simulation_id] = MemberLost(simulation_id)
        return stops

    def store(self, simulation_id: str, outcome) -> None:
        """Store one member's outcome (a result, or the exception it stopped with) on its row."""
        claim = self.open.pop(simulation_id)
        self.progress.pop(simulation_id, None)
        session = self.session
        if isinstance(outcome, MemberLost):
            log.info("simulation %s stopped: now %s", simulation_id, jobs.status_of(session, simulation_id))
            self.count("stopped")
            return
        if isinstance(outcome, MemberOverTime):
            jobs.store_failure(session, claim, str(outcome))
            self.count("failed")
            return
        if isinstance(outcome, Exception):
            described = failure_of(outcome)
            if described is None:
                log.error("simulation %s: internal error", simulation_id, exc_info=outcome)
                session.rollback()
                described = (f"internal error: {type(outcome).__name__}: {outcome}", None)
            jobs.store_failure(session, claim, *described)
            self.count("failed")
            return
        if jobs.store_success(session, claim, outcome):
            self.count("succeeded")
        else:
            self.count("discarded")


def run_chunk(campaign_id: str, simulation_ids: list[str]) -> dict[str, int]:
    """Claim the chunk's rows and run them as one batch; returns how many ended each way (for logs)."""
    settings = get_settings()
    session = session_factory(settings.resolved_database_url)()
    batch = Batch(session, settings, [])
    try:
        claims = batch_claims.claim_many(session, simulation_ids, settings.lease_seconds, settings.max_attempts)
        batch = Batch(session, settings, claims)
        skipped = len(simulation_ids) - len(claims)
        if skipped:
            batch.tally["skipped"] = skipped
        if claims:
            try:
                run_members([(c.simulation_id, c.scenario) for c in claims], batch.store, batch.check,
                            batch.advanced)
            finally:
                # Rows still open here were not run (e.g. the whole task hit Celery's limits): their leases
                # run out and the sweeper sends them again, one by one.
                if batch.open:
                    log.warning("campaign %s: %d members left unfinished by this chunk", campaign_id, len(batch.open))
        refresh_status_by_id(session, campaign_id)
    finally:
        session.close()
    log.info("campaign %s: chunk of %d members: %s", campaign_id, len(simulation_ids), batch.tally)
    return batch.tally


@celery_app.task(
    name=RUN_CAMPAIGN_CHUNK,
    bind=True,
    acks_late=True,
    reject_on_worker_lost=True,
    autoretry_for=(OperationalError,),
    retry_backoff=2,
    retry_backoff_max=60,
    max_retries=30,
)
def run_campaign_chunk(self, campaign_id: str, simulation_ids: list[str]) -> dict[str, int]:
    """Run the campaign members ``simulation_ids`` as one batch (idempotent: finished ones are skipped)."""
    return run_chunk(campaign_id, simulation_ids)
