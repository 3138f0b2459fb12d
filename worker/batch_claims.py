"""Claims and leases of a batch of rows (a campaign chunk run in SIMD lanes): :func:`worker.jobs.claim` and
:func:`worker.jobs.heartbeat` for many rows, each one conditional ``UPDATE ... RETURNING`` over the batch's
ids, so that a batch costs one statement per lease renewal however many members it holds.

The guards are those of :mod:`worker.jobs`: a row is claimed only if it is ``queued``, or ``running`` with
its lease past or its holder dead, and below ``max_attempts``; a lease is renewed only on the rows that are
still ``running`` for this process at the attempt it claimed. A claimed row's outcome is then stored with
:func:`worker.jobs.store_success` / :func:`worker.jobs.store_failure`, per member, as it comes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from datetime import timedelta

from sqlalchemy import and_, case, or_, select, tuple_, update
from sqlalchemy.orm import Session

from app.db.models import Simulation, utcnow
from app.db.statuses import SIMULATION_FINISHED, SimulationStatus
from worker import jobs

STATEMENT_ROWS = 500
"""Ids per statement (well below every backend's limit on bound parameters) [-]."""


def _slices(items: Sequence, size: int = STATEMENT_ROWS):
    for start in range(0, len(items), size):
        yield items[start : start + size]


def claim_many(session: Session, simulation_ids: Sequence[str], lease_seconds: float,
               max_attempts: int) -> list[jobs.Claim]:
    """Take every row of the batch that can be taken, in one ``UPDATE`` (per ``STATEMENT_ROWS`` ids); rows
    that used up their attempts are failed (:func:`worker.jobs._give_up`). Returns the claims, in the
    order of ``simulation_ids``."""
    ids = list(dict.fromkeys(simulation_ids))
    now = utcnow()
    me = jobs.worker_identity()
    claimed: dict[str, jobs.Claim] = {}
    for part in _slices(ids):
        rows = session.execute(
            select(Simulation.id, Simulation.status, Simulation.attempts, Simulation.worker,
                   Simulation.lease_expires_at).where(Simulation.id.in_(part))
        ).all()
        running = SimulationStatus.running.value
        dead = sorted({r.worker for r in rows if r.status == running and jobs.holder_is_dead(r.worker)})
        takeable = [
            r for r in rows
            if r.status not in SIMULATION_FINISHED
            and (r.status == SimulationStatus.queued.value or r.worker in dead
                 or r.lease_expires_at is None or r.lease_expires_at <= now)
        ]
        for row in takeable:
            if row.attempts >= max_attempts:
                jobs._give_up(session, row, max_attempts)
        statement = (
            update(Simulation)
            .where(
                Simulation.id.in_([r.id for r in takeable if r.attempts < max_attempts]),
                Simulation.attempts < max_attempts,
                or_(
                    Simulation.status == SimulationStatus.queued.value,
                    and_(
                        Simulation.status == SimulationStatus.running.value,
                        or_(Simulation.lease_expires_at.is_(None), Simulation.lease_expires_at <= now,
                            Simulation.worker.in_(dead)),
                    ),
                ),
            )
            .values(**jobs.claimed_values(me, now, lease_seconds, Simulation.attempts + 1))
            .returning(Simulation.id, Simulation.attempts, Simulation.scenario)
            .execution_options(synchronize_session=False)
        )
        for simulation_id, attempt, scenario in session.execute(statement).all():
            claimed[simulation_id] = jobs.Claim(simulation_id, attempt, me, dict(scenario))
        session.commit()
    return [claimed[i] for i in ids if i in claimed]


def heartbeat_many(session: Session, claims: Sequence[jobs.Claim], lease_seconds: float,
                   progress: Mapping[str, float] | None = None) -> set[str]:
    """Extend the lease of the batch's rows that are still ours, and write the ``progress`` given for some
    of them (id -> fraction of ``numerics.t_end``); returns their ids (a claim missing from the answer was
    cancelled, or swept and taken over)."""
    now = utcnow()
    mine: set[str] = set()
    for part in _slices(list(claims)):
        if not part:
            continue
        values = {"heartbeat_at": now, "lease_expires_at": now + timedelta(seconds=lease_seconds)}
        fractions = {c.simulation_id: float(progress[c.simulation_id]) for c in part
                     if progress and c.simulation_id in progress}
        if fractions:
            values["progress"] = case(fractions, value=Simulation.id, else_=Simulation.progress)
        statement = (
            update(Simulation)
            .where(
                tuple_(Simulation.id, Simulation.attempts).in_([(c.simulation_id, c.attempt) for c in part]),
                Simulation.status == SimulationStatus.running.value,
                Simulation.worker == part[0].worker,
            )
            .values(**values)
            .returning(Simulation.id)
            .execution_options(synchronize_session=False)
        )
        mine.update(session.execute(statement).scalars().all())
        session.commit()
    return mine
