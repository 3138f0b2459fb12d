"""A job's life in SQL: claim a queued row, beat its lease while it runs, store its outcome.

Every write is a conditional ``UPDATE`` guarded by (status, attempts, worker), so that two deliveries
of the same job, a sweep and a cancellation can race without a row ever being run twice at once or a
finished row being overwritten.
"""

from __future__ import annotations

import logging
import os
import socket
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import timedelta

import numpy as np
from sqlalchemy import select, update
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session

from app.db import arrays
from app.db.models import METRIC_COLUMNS, Simulation, SimulationOutput, utcnow
from app.db.statuses import SIMULATION_FINISHED, SimulationStatus

log = logging.getLogger(__name__)


def worker_identity() -> str:
    """``host:pid`` of this process, stored in ``simulations.worker``."""
    return f"{socket.gethostname()}:{os.getpid()}"


def holder_is_dead(worker: str | None) -> bool:
    """True if ``worker`` names a process on this host that no longer exists."""
    if not worker or ":" not in worker:
        return False
    host, _, pid = worker.rpartition(":")
    if host != socket.gethostname() or not pid.isdigit():
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


@dataclass(frozen=True)
class Claim:
    simulation_id: str
    attempt: int
    worker: str
    scenario: dict


@dataclass(frozen=True)
class Skip:
    reason: str


def claimed_values(worker: str, now, lease_seconds: float, attempts) -> dict:
    """The columns of a row as ``worker`` claims it at ``now`` (``attempts``: the new count, a number or a
    column expression)."""
    return dict(
        status=SimulationStatus.running.value,
        attempts=attempts,
        worker=worker,
        progress=0.0,
        started_at=now,
        heartbeat_at=now,
        lease_expires_at=now + timedelta(seconds=lease_seconds),
        error=None,
        error_field=None,
    )


def claim(session: Session, simulation_id: str, lease_seconds: float, max_attempts: int) -> Claim | Skip:
    """Take the job for this process, or say why not (finished, running elsewhere, missing, given up)."""
    row = session.get(Simulation, simulation_id)
    if row is None:
        return Skip("no such simulation")
    if row.status in SIMULATION_FINISHED:
        return Skip(f"already {row.status}")
    now = utcnow()
    if row.status == SimulationStatus.running:
        live = row.lease_expires_at is not None and row.lease_expires_at > now
        if live and not holder_is_dead(row.worker):
            return Skip(f"running on {row.worker}")
    if row.attempts >= max_attempts:
        _give_up(session, row, max_attempts)
        return Skip("given up")
    me = worker_identity()
    result = session.execute(
        update(Simulation)
        .where(
            Simulation.id == simulation_id,
            Simulation.status == row.status,
            Simulation.attempts == row.attempts,
        )
        .values(**claimed_values(me, now, lease_seconds, row.attempts + 1))
        .execution_options(synchronize_session=False)
    )
    session.commit()
    if result.rowcount != 1:
        return Skip("taken by another delivery")
    return Claim(simulation_id, row.attempts + 1, me, dict(row.scenario))


def _give_up(session: Session, row: Simulation, max_attempts: int) -> None:
    session.execute(
        update(Simulation)
        .where(Simulation.id == row.id, Simulation.status == row.status, Simulation.attempts == row.attempts)
        .values(
            status=SimulationStatus.failed.value,
            finished_at=utcnow(),
            lease_expires_at=None,
            error=(
                f"gave up after {max_attempts} attempts: the worker running it was lost each time (killed, out "
                "of memory or over the hard time limit TETHERNET_TASK_TIME_LIMIT)"
            ),
        )
        .execution_options(synchronize_session=False)
    )
    session.commit()


def _mine(claim: Claim):
    return (
        Simulation.id == claim.simulation_id,
        Simulation.status == SimulationStatus.running.value,
        Simulation.attempts == claim.attempt,
        Simulation.worker == claim.worker,
    )


@contextmanager
def unless_database_away(session: Session, what: str) -> Iterator[None]:
    """Run a lease renewal, and let a running job go on if the database is away for it (``OperationalError``:
    a restart, a failover, a connection the server dropped): rolled back and logged, the next renewal tries
    again on a new connection. Raised out of the simulation, the error was taken for the run's own failure
    and stored as one once the database was back: an accepted job lost to a restart. The lease lapses only if
    the database stays away longer than it; then the sweeper sends the job again, and this run's result is
    discarded at its store (the row is no longer ours)."""
    try:
        yield
    except OperationalError as error:
        rollback_quietly(session)
        log.warning("%s: database unreachable, the job runs on (%s)", what, str(error).splitlines()[0])


def rollback_quietly(session: Session) -> None:
    """Roll ``session`` back, ignoring a database that is still away (its connection is discarded)."""
    try:
        session.rollback()
    except OperationalError:
        pass


def heartbeat(session: Session, claim: Claim, progress: float, lease_seconds: float) -> bool:
    """Write progress and extend the lease; False if the job is no longer ours (cancelled, or swept)."""
    now = utcnow()
    result = session.execute(
        update(Simulation)
        .where(*_mine(claim))
        .values(progress=progress, heartbeat_at=now, lease_expires_at=now + timedelta(seconds=lease_seconds))
        .execution_options(synchronize_session=False)
    )
    session.commit()
    return result.rowcount == 1


def status_of(session: Session, simulation_id: str) -> str | None:
    return session.execute(select(Simulation.status).where(Simulation.id == simulation_id)).scalar_one_or_none()


def store_success(session: Session, claim: Claim, result) -> bool:
    """Metrics, scalar columns, time series and snapshots in one transaction; False if no longer ours."""
    metrics = result.metrics.model_dump(mode="json")
    values = {name: metrics[name] for name in METRIC_COLUMNS}
    outcome = session.execute(
        update(Simulation)
        .where(*_mine(claim))
        .values(
            status=SimulationStatus.succeeded.value,
            progress=1.0,
            finished_at=utcnow(),
            lease_expires_at=None,
            metrics=metrics,
            wall_time=result.stats.spent_wall_time,
            steps=result.stats.steps,
            time_step=result.stats.time_step,
            **values,
        )
        .execution_options(synchronize_session=False)
    )
    if outcome.rowcount != 1:
        session.rollback()
        return False
    series = result.timeseries()
    snapshots = {
        "time": np.asarray(result.snapshot_time, dtype=np.float64),
        "points": np.asarray(result.snapshots, dtype=np.float32),
        "polylines": np.asarray(result.polylines, dtype=np.int32),
    }
    session.merge(
        SimulationOutput(
            simulation_id=claim.simulation_id,
            encoding=arrays.ENCODING,
            sample_count=int(len(series["time"])),
            snapshot_count=int(snapshots["time"].shape[0]),
            timeseries=arrays.encode(series),
            snapshots=arrays.encode(snapshots),
        )
    )
    session.commit()
    return True


def store_failure(session: Session, claim: Claim, message: str, field: str | None = None) -> bool:
    outcome = session.execute(
        update(Simulation)
        .where(*_mine(claim))
        .values(
            status=SimulationStatus.failed.value,
            finished_at=utcnow(),
            lease_expires_at=None,
            error=message,
            error_field=field,
        )
        .execution_options(synchronize_session=False)
    )
    session.commit()
    return outcome.rowcount == 1
