"""The worker's pool: Celery's prefork pool, made safe against an idle pool process being killed.

Why a pool process killed while idle wedged the embedded worker for good (issue 10, reproduction 4):
kombu's SQL transport cannot be watched by an event loop, so Celery runs it with its *blocking* pool
(``billiard.pool.Pool``, threads in the main process) instead of the asynchronous one. In that pool all
child processes read jobs from one shared pipe guarded by one process-shared lock, and an idle child
waits for its next job inside ``SimpleQueue.get_payload()`` *holding that lock* (it blocks in
``recv_bytes`` under ``with self._rlock``). SIGKILL it there and the lock is never released: the pool
starts a replacement process, which blocks for ever on the lock, so no job runs again; at SIGTERM the
warm shutdown waits for children that can never read their stop sentinel, and hangs. (With Redis, Celery
uses the asynchronous pool, where each child has its own pipe, and a killed child is simply replaced.)

The lock is anonymous and shared, and which child holds it cannot be told from outside, so the only safe
recovery is a fresh pool: when a pool process that was not running a job dies by a signal, the worker
kills its other pool processes and re-executes itself (same pid, same arguments). The jobs lost with it
are recovered as any lost job is (their leases expire; their rows are sent again by the sweepers). A pool
process killed while running a job never held the lock and is replaced as before.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading

from billiard.pool import RUN
from billiard.pool import Pool as BlockingPool
from celery import signals
from celery.concurrency.prefork import TaskPool as PreforkTaskPool

log = logging.getLogger(__name__)

EX_POOL_LOST = 75
"""Exit status if re-executing the worker fails (EX_TEMPFAIL: a supervisor should start it again)."""


class GuardedBlockingPool(BlockingPool):
    def process_flush_queues(self, worker):
        super().process_flush_queues(worker)
        exitcode = worker.exitcode
        if self._state != RUN or exitcode is None or exitcode >= 0:
            return
        if getattr(worker, "_controlled_termination", False):
            return
        if -exitcode in (signal.SIGTERM, signal.SIGINT, signal.SIGQUIT):
            _STOPPING.wait(2.0)  # e.g. the whole process group told to stop: let the main process see it too
        if _shutting_down():
            return
        busy = any(worker.pid in (job.worker_pids() or ()) for job in list(self._cache.values()))
        if busy:
            return  # it was running a job: it held no lock, the pool replaces it
        log.critical(
            "pool process %d was killed by signal %d while waiting for a job; it may hold the pool's shared job "
            "queue lock for good, so this worker restarts itself with a fresh pool", worker.pid, -exitcode,
        )
        restart_worker(self, worker.pid)


_STOPPING = threading.Event()


@signals.worker_shutting_down.connect
def _stopping(**_kwargs) -> None:
    _STOPPING.set()


def _shutting_down() -> bool:
    from celery.worker import state

    return _STOPPING.is_set() or bool(state.should_stop or state.should_terminate)


_POOLS: list = []
"""The pools of this process (one), for :func:`restart_this_worker`."""


def restart_this_worker() -> None:
    """Restart this worker with a fresh pool and broker connection (called by the sweeper's consumer
    watch); nothing if it is stopping anyway."""
    if _shutting_down():
        return
    if _POOLS:
        restart_worker(_POOLS[-1], None)
    else:
        restart_worker(None, None)


def restart_worker(pool, dead_pid: int | None) -> None:
    for other in list(getattr(pool, "_pool", ())):
        if other.pid and other.pid != dead_pid:
            try:
                os.kill(other.pid, signal.SIGKILL)
                os.waitpid(other.pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
    for handler in logging.getLogger().handlers:
        try:
            handler.flush()
        except Exception:  # noqa: BLE001 - best effort before exec
            pass
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        os.execv(sys.executable, list(sys.orig_argv))
    except OSError:
        log.exception("could not re-execute the worker; exiting so that its supervisor starts it again")
    os._exit(EX_POOL_LOST)


class TaskPool(PreforkTaskPool):
    """``worker_pool = "worker.pool:TaskPool"``: Celery's prefork pool with the guard above."""

    BlockingPool = GuardedBlockingPool

    def on_start(self):
        super().on_start()
        if self._pool not in _POOLS:
            _POOLS.append(self._pool)
