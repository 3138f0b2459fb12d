"""The one campaign execution path, used by the local pool (:mod:`sim.campaign.local`) and by the service's
worker (``worker.campaign_tasks``): a chunk of members goes to :func:`sim.simulate_batch`, which groups them
into SIMD lanes by the engine's batch capability (the mass-spring lanes; other members run alone), delivers
each member's outcome as soon as it has one, and asks the caller between chunks of steps which members to
stop (the worker: cancelled, lease lost, over the per-member time limit).

Also the one rule for how many members make a chunk (:func:`chunk_size`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Mapping, Sequence
from typing import Any, TypeVar

from sim.massspring.batch import LANES
from sim.scenario import Scenario
from sim.simulation import simulate_batch

Key = TypeVar("Key", bound=Hashable)

ResultHook = Callable[[Any, Any], None]
"""``on_result(key, outcome)``: the member's :class:`sim.SimulationResult`, or the exception it failed with."""

ProgressHook = Callable[[Any, float], None]
"""``on_progress(key, fraction)``: the fraction of the member's ``numerics.t_end`` simulated so far [-]."""

StopCheck = Callable[[dict[Any, float]], Mapping[Any, Exception]]
"""``check(running) -> {key: exception}``: ``running`` maps the members integrating now to the wall time
charged to each so far [s]; the members returned (running or not started yet) are stopped with that
exception as their outcome."""

TASKS_PER_WORKER = 4
"""Chunks per worker process a campaign is cut into, so that the last chunks even the load out [-]."""

MAX_LANE_SETS_PER_CHUNK = 6
"""Largest chunk, in sets of ``LANES`` members: a chunk's lanes refill as members finish, so longer chunks
waste fewer lanes at their end, but the last chunk of a campaign is what the other workers wait for [-]."""


def chunk_size(members: int, workers: int) -> int:
    """Members per chunk (a local task, or a worker's message): about ``TASKS_PER_WORKER`` chunks per worker
    process, rounded up to whole sets of ``LANES`` (so that compatible members fill the SIMD lanes), at
    most ``MAX_LANE_SETS_PER_CHUNK`` sets."""
    per_chunk = math.ceil(members / (TASKS_PER_WORKER * max(1, workers)))
    lane_sets = min(MAX_LANE_SETS_PER_CHUNK, max(1, math.ceil(per_chunk / LANES)))
    return max(1, min(members, lane_sets * LANES))


def run_members(
    members: Sequence[tuple[Key, Scenario | dict | Exception]],
    on_result: ResultHook,
    check: StopCheck | None = None,
    on_progress: ProgressHook | None = None,
) -> None:
    """Run ``members`` (key, scenario) and hand each outcome to ``on_result(key, outcome)`` as soon as it is
    known, and each running member's progress to ``on_progress(key, fraction)`` after its chunks of steps;
    a member given as an exception (e.g. its overrides did not validate) is reported as failed at once.
    Never raises for a failing member."""
    runnable: list[tuple[Key, Scenario | dict]] = []
    for key, scenario in members:
        if isinstance(scenario, Exception):
            on_result(key, scenario)
        else:
            runnable.append((key, scenario))
    if not runnable:
        return
    keys = [key for key, _ in runnable]
    positions = {key: position for position, key in enumerate(keys)}

    def delivered(position: int, outcome) -> None:
        on_result(keys[position], outcome)

    def stops(running: dict[int, float]) -> dict[int, Exception]:
        asked = check({keys[position]: seconds for position, seconds in running.items()})
        return {positions[key]: error for key, error in (asked or {}).items() if key in positions}

    def advanced(position: int, fraction: float) -> None:
        on_progress(keys[position], fraction)

    simulate_batch([scenario for _, scenario in runnable], on_result=delivered,
                   check=stops if check is not None else None,
                   member_progress=advanced if on_progress is not None else None)


def member_scenarios(base: Scenario | dict, overrides: Sequence[tuple[Key, dict[str, Any]]]) -> list:
    """``(key, scenario)`` for each member's overrides on ``base``; ``(key, exception)`` for overrides that do
    not make a valid scenario (reported as that member's failure by :func:`run_members`)."""
    base_scenario = base if isinstance(base, Scenario) else Scenario.model_validate(base)
    out: list = []
    for key, values in overrides:
        try:
            out.append((key, base_scenario.with_overrides(values)))
        except Exception as error:  # noqa: BLE001 - recorded per member
            out.append((key, error))
    return out
