"""Run a campaign on this machine, on all cores.

Members are sent to a :class:`concurrent.futures.ProcessPoolExecutor` in chunks (several members per
task, so that process round trips and pickling are paid once per chunk, not per member). Each worker
rebuilds its members' scenarios from the base and the overrides; a member that fails (invalid at run time,
numerical blow-up) is recorded with its reason and the others go on. Rows come back in member order.
Each chunk goes through the campaign execution path that the service's worker uses too
(:mod:`sim.campaign.execution`): compatible mass-spring members (same net topology, integrator, step) run
together in SIMD lanes through :func:`sim.simulate_batch`, with the results :func:`sim.simulate` would give.
"""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

from sim.campaign.designs import CampaignLimits, CampaignSpec, Member
from sim.campaign.execution import chunk_size as default_chunk_size
from sim.campaign.execution import member_scenarios, run_members
from sim.campaign.results import member_row, outcome_of, table_columns
from sim.cores import usable_cores
from sim.warmup import warm_up

ProgressCallback = Callable[[int, int, int], None]
"""``progress(done, total, failed)``: members finished so far (succeeded or failed), of ``total``."""


@dataclass
class CampaignRun:
    """Outcome of :func:`run_local`: one row per member (see :mod:`sim.campaign.results`)."""

    spec: CampaignSpec
    members: list[Member]
    rows: list[dict[str, Any]]
    wall_time: float
    """Wall-clock time of the whole campaign, expansion excluded [s]."""
    workers: int
    chunk_size: int
    columns: list[str] = field(default_factory=list)

    @property
    def succeeded(self) -> int:
        return sum(row["status"] == "succeeded" for row in self.rows)

    @property
    def failed(self) -> int:
        return sum(row["status"] == "failed" for row in self.rows)

    @property
    def members_per_second(self) -> float:
        return len(self.rows) / self.wall_time if self.wall_time > 0 else float("nan")


class MemberOverTime(RuntimeError):
    """A member used up the per-member wall-time limit of :func:`run_local`."""


def run_chunk(
    base: dict[str, Any], chunk: list[tuple[int, dict[str, Any]]], member_time_limit: float | None = None
) -> list[tuple[int, dict[str, Any]]]:
    """Run members ``(index, overrides)`` on ``base`` (a scenario dict) through the campaign execution path
    (:func:`sim.campaign.execution.run_members`: compatible members together in SIMD lanes); a member whose
    charged wall time passes ``member_time_limit`` [s] is stopped and failed (:class:`MemberOverTime`).

    Returns ``(index, outcome)`` pairs in index order (see :func:`sim.campaign.results.outcome_of`); never
    raises for a failing member.
    """
    out: list[tuple[int, dict[str, Any]]] = []
    check = None
    if member_time_limit is not None:
        def check(running: dict[Any, float]) -> dict[Any, Exception]:
            over = MemberOverTime(f"stopped after the member time limit of {member_time_limit:g} s of wall time")
            return {key: over for key, seconds in running.items() if seconds > member_time_limit}
    run_members(member_scenarios(base, chunk), lambda index, result: out.append((index, outcome_of(result))),
                check)
    out.sort(key=lambda item: item[0])
    return out


def run_local(
    spec: CampaignSpec,
    workers: int | None = None,
    chunk_size: int | None = None,
    progress: ProgressCallback | None = None,
    limits: CampaignLimits | None = None,
    members: list[Member] | None = None,
    member_time_limit: float | None = None,
) -> CampaignRun:
    """Expand ``spec`` (checking its size) and run every member.

    Parameters
    ----------
    spec : the campaign
    workers : processes; default all cores. ``1`` runs in this process, without a pool.
    chunk_size : members per task; default :func:`sim.campaign.execution.chunk_size`
    progress : called as ``progress(done, total, failed)`` after each chunk
    limits : size limits (default :class:`CampaignLimits`)
    members : already expanded members of ``spec`` (skips the expansion)
    member_time_limit : wall time [s] after which a member is stopped and failed, as the service's
        ``TETHERNET_TASK_SOFT_TIME_LIMIT``; default none

    Raises
    ------
    sim.campaign.CampaignError
        The design does not expand (too many members, too much work, an invalid member).
    """
    if members is None:
        members = spec.expand(limits)
    workers = workers or usable_cores()
    total = len(members)
    chunk_size = chunk_size or default_chunk_size(total, workers)
    base = spec.base.model_dump(mode="json")
    chunks = [
        [(m.index, m.overrides) for m in members[start : start + chunk_size]]
        for start in range(0, total, chunk_size)
    ]
    outcomes: dict[int, dict[str, Any]] = {}
    failed = 0

    def record(results: list[tuple[int, dict[str, Any]]]) -> None:
        nonlocal failed
        for index, outcome in results:
            outcomes[index] = outcome
            failed += outcome["status"] == "failed"
        if progress is not None:
            progress(len(outcomes), total, failed)

    # The kernels are compiled, or loaded from numba's cache, before the first member: a member's time limit
    # counts its run, not the seconds (minutes without the cache) a kernel's first call takes in a fresh
    # process (0.3 s members were stopped by a 3 s limit at a load average of 3.6).
    engines = sorted({m.scenario.engine for m in members if m.scenario is not None} or {spec.base.engine})
    started = time.perf_counter()
    if progress is not None:
        progress(0, total, 0)
    if workers == 1:
        if member_time_limit is not None:
            warm_up(engines)
        for chunk in chunks:
            record(run_chunk(base, chunk, member_time_limit))
    else:
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(workers, len(chunks)) or 1, mp_context=context,
                                 initializer=warm_up, initargs=(engines,)) as pool:
            pending = {pool.submit(run_chunk, base, chunk, member_time_limit): chunk for chunk in chunks}
            try:
                while pending:
                    done, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for future in done:
                        chunk = pending.pop(future)
                        try:
                            record(future.result())
                        except BrokenProcessPool as error:
                            record([(i, _lost(f"a worker process died: {error}")) for i, _ in chunk])
                        except Exception as error:  # noqa: BLE001 - e.g. an unpicklable result
                            record([(i, _lost(f"{type(error).__name__}: {error}")) for i, _ in chunk])
            except BaseException:
                for future in pending:
                    future.cancel()
                raise
    wall_time = time.perf_counter() - started
    paths = spec.varied_paths()
    rows = [member_row(m, outcomes.get(m.index), paths) for m in members]
    return CampaignRun(spec, members, rows, wall_time, workers, chunk_size, table_columns(paths))


def _lost(reason: str) -> dict[str, Any]:
    return {"status": "failed", "outputs": {}, "error": reason, "wall_time": None}
