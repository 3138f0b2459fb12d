"""One timed measurement of the mass-spring engine in a fresh process, for bench/kernel_speed.py's comparison
with an older tree (issue 13's figures).

    PYTHONPATH=TREE python bench/_kernel_speed_run.py default INNER
    PYTHONPATH=TREE python bench/_kernel_speed_run.py batch COUNT WORKERS
    PYTHONPATH=TREE python bench/_kernel_speed_run.py segmented INNER

imports ``sim`` from TREE (the current checkout or an exported older revision) and compiles (or loads the
numba cache of) the kernels outside the timings. ``default``: ``INNER`` runs of ``simulate(Scenario())``,
each giving the deployment's own run (``result.stats.wall_time``, ``stats.steps``) and the whole call with
its accuracy guarantee's companion run (wall and CPU time [s]), and the CPU time of the deployment's run
alone (``sim.driver.run``, what ``stats.wall_time`` times, without the load's inflation); prints the medians
over the INNER runs.
``segmented``: ``INNER`` runs (``sim.driver.run``, no companion) of the default net with its cables cut into
``SEGMENTS`` springs each, for ``SEGMENTED_T_END``; prints the median time per RK4 step and the four metrics.
``batch``: ``COUNT`` varied scenarios (``bench.simulation.varied_scenarios``) in chunks of one
``simulate_batch`` call on a pool of ``WORKERS`` processes (the pool warmed first), timed once; prints wall
time [s], scenarios/s, the workers' CPU time [s]. Both print the load average and a digest of every
result's metrics, to check that both trees compute the same numbers.
"""

from __future__ import annotations

import hashlib
import json
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import sim
from sim import Scenario, simulate, simulate_batch

sys.path.append(str(Path(__file__).resolve().parent.parent))  # bench.simulation, after TREE's sim


NEWER_FIELDS = {"estimated_error"}
"""Metrics fields added after the baseline revision: left out of the digest, which compares the numbers both
trees compute."""


def _metrics(result) -> str:
    return json.dumps(result.metrics.model_dump(mode="json", exclude=NEWER_FIELDS), sort_keys=True)


def default(inner: int) -> dict:
    from sim.driver import run
    from sim.engines import get_engine

    simulate(Scenario())  # compile or load the cache
    runs, run_cpus, walls, cpus, digests = [], [], [], [], set()
    for _ in range(inner):
        cpu = time.process_time()
        alone = run(Scenario(), get_engine("mass_spring").stepper)  # the deployment's run, no companion
        run_cpus.append(time.process_time() - cpu)
        wall, cpu = time.perf_counter(), time.process_time()
        result = simulate(Scenario())
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
        runs.append(result.stats.wall_time)
        digests.add(hashlib.sha256((_metrics(result) + str(alone.metrics.max_area)).encode()).hexdigest())
    return {
        "run_wall_time_s": statistics.median(runs),
        "run_cpu_time_s": statistics.median(run_cpus),
        "steps": result.stats.steps,
        "time_step_s": result.stats.time_step,
        "run_time_per_step_s": statistics.median(runs) / result.stats.steps,
        "simulate_call_wall_s": statistics.median(walls),
        "simulate_call_cpu_s": statistics.median(cpus),
        "digest": digests.pop() if len(digests) == 1 else "differs between runs",
        "load_average": os.getloadavg()[0],
        "sim": str(Path(sim.__file__).parent),
    }


SEGMENTS = 3
"""``net.segments_per_cable`` of the segmented measurement [-]: 661 nodes and 660 springs."""
SEGMENTED_T_END = 0.3
"""Simulated time of the segmented measurement [s]: ~10,000 steps at its automatic step (~3e-5 s)."""


def segmented(inner: int) -> dict:
    from sim.driver import run
    from sim.engines import get_engine

    scenario = Scenario().with_overrides({"net.segments_per_cable": SEGMENTS, "numerics.t_end": SEGMENTED_T_END,
                                          "numerics.snapshot_count": 0})
    run(scenario, get_engine("mass_spring").stepper)  # compile or load the cache
    per_step, cpus = [], []
    for _ in range(inner):
        cpu = time.process_time()
        result = run(scenario, get_engine("mass_spring").stepper)
        cpus.append(time.process_time() - cpu)
        per_step.append(result.stats.wall_time / result.stats.steps)
    metrics = result.metrics.model_dump(mode="json")
    return {
        "run_time_per_step_s": statistics.median(per_step),
        "run_cpu_time_per_step_s": statistics.median(cpus) / result.stats.steps,
        "steps": result.stats.steps, "time_step_s": result.stats.time_step,
        "metrics": {name: metrics[name] for name in ("max_area", "deployment_time", "travelling_distance")},
        "digest": hashlib.sha256(_metrics(result).encode()).hexdigest(),
        "load_average": os.getloadavg()[0], "sim": str(Path(sim.__file__).parent),
    }


def _chunk(datas: list[dict]) -> tuple[list[str], float]:
    cpu = time.process_time()
    results = simulate_batch([Scenario.model_validate(d) for d in datas])
    return [repr(r) if isinstance(r, Exception) else _metrics(r) for r in results], time.process_time() - cpu


def _warm(datas: list[dict]) -> None:
    _chunk(datas)
    time.sleep(1.0)  # busy, so that the pool's next warm-up goes to another worker


def batch(count: int, workers: int) -> dict:
    from bench.simulation import varied_scenarios

    scenarios = varied_scenarios(count)
    chunk = max(1, -(-count // (2 * workers)))
    chunks = [scenarios[k : k + chunk] for k in range(0, count, chunk)]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        # Warm every worker (numba cache load, scalar and lane kernels) with a lane group of its own: one
        # material and bullet mass, so one step; short runs.
        warm = [Scenario().with_overrides({"bullets.speed": 10.0 + k, "numerics.t_end": 0.05}).model_dump(mode="json")
                for k in range(8)]
        list(pool.map(_warm, [warm] * workers))
        wall = time.perf_counter()
        load = os.getloadavg()[0]
        done = list(pool.map(_chunk, chunks))
        wall = time.perf_counter() - wall
    digest = hashlib.sha256()
    for metrics, _ in done:
        for entry in metrics:
            digest.update(entry.encode())
    failed = sum(entry.startswith(("ScenarioError", "SimulationError", "ValidationError")) for m, _ in done
                 for entry in m)
    return {
        "scenarios": count, "workers": workers, "chunk": chunk, "wall_time_s": wall,
        "scenarios_per_s": count / wall, "workers_cpu_time_s": sum(c for _, c in done), "failed": failed,
        "digest": digest.hexdigest(), "load_average_at_start": load, "load_average_at_end": os.getloadavg()[0],
        "sim": str(Path(sim.__file__).parent),
    }


if __name__ == "__main__":
    if sys.argv[1] == "default":
        print(json.dumps(default(int(sys.argv[2]))))
    elif sys.argv[1] == "segmented":
        print(json.dumps(segmented(int(sys.argv[2]))))
    else:
        print(json.dumps(batch(int(sys.argv[2]), int(sys.argv[3]))))
