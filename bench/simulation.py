"""Speed of the mass-spring engine: one default deployment, time per step, and batch throughput.

Figures are medians of repeated runs; ratios are against baselines measured in the same process:
the paper's 7.9 ms per step, and one process running the same batch serially. The batch is run three ways:
``simulate`` per scenario on a process pool, and the batched engine (``simulate_batch``, 8 scenarios per
SIMD lane set) in one process and on a pool (one ``simulate_batch`` call per chunk).
"""

from __future__ import annotations

import json
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from sim import Scenario, simulate, simulate_batch
from sim.massspring import batch as sim_batch

PAPER_STEP_TIME = 7.9e-3
"""The paper's mass-spring implementation: seconds per step for the default net."""

FULL_DEPLOYMENT = {"numerics.t_end": 1.6, "numerics.stop_after_first_expansion": False}


def varied_scenarios(count: int, seed: int = 7) -> list[dict]:
    rng = np.random.default_rng(seed)
    materials = ["spectra", "kevlar", "zylon", "carbon_fibre"]
    return [
        Scenario().with_overrides({
            "net.material": materials[k % 4],
            "bullets.speed": float(rng.uniform(10, 28)),
            "bullets.shooting_angle": float(rng.uniform(35, 70)),
            "bullets.mass": float(rng.uniform(0.4, 2.2)),
        }).model_dump(mode="json")
        for k in range(count)
    ]


def _run(data: dict) -> float:
    return simulate(Scenario.model_validate(data)).metrics.max_area


def _run_batch(datas: list[dict]) -> list[float]:
    return [r.metrics.max_area for r in simulate_batch([Scenario.model_validate(d) for d in datas])]


def _time(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        out.append(time.perf_counter() - start)
    return out


OLD_DEFAULT_STEP = {"numerics.time_step": 1e-4, "numerics.auto_step": False}
"""Today's path before the accuracy guarantee: the fixed 1e-4 s step (stable for the baseline), no
refinement."""


def default_step_cost(repeats: int) -> dict:
    """Wall time of a whole ``simulate`` call (refinements included) with the automatic, accuracy-guaranteed
    step against the old fixed 1e-4 s step, medians of ``repeats`` runs in the same command."""
    out = {}
    for label, overrides in {"baseline": {}, "undamped_zeta_0": {"net.damping_ratio": 0.0}}.items():
        new, old = Scenario().with_overrides(overrides), Scenario().with_overrides({**overrides, **OLD_DEFAULT_STEP})
        walls = {"new": [], "old": []}
        for _ in range(repeats):
            for key, scenario in (("new", new), ("old", old)):
                start = time.perf_counter()
                result = simulate(scenario)
                walls[key].append(time.perf_counter() - start)
                out.setdefault(label, {})[f"{key}_time_step_s"] = result.stats.time_step
                out[label][f"{key}_converged"] = result.metrics.converged
                out[label][f"{key}_max_area_m2"] = result.metrics.max_area
        out[label]["new_wall_median_s"] = statistics.median(walls["new"])
        out[label]["old_wall_median_s"] = statistics.median(walls["old"])
        out[label]["ratio_new_to_old"] = out[label]["new_wall_median_s"] / out[label]["old_wall_median_s"]
    out["baseline"]["within_2x"] = out["baseline"]["ratio_new_to_old"] <= 2.0
    return out


def main(repeats: int = 7, batch: int = int(os.environ.get("TETHERNET_BENCH_BATCH", "100"))) -> dict:
    simulate(Scenario())  # compile (or load the numba cache) outside the timings
    results = {"default_step_cost": default_step_cost(repeats)}
    for label, overrides in {
        "default_run": {},
        "full_1.6s": FULL_DEPLOYMENT,
        "full_1.6s_free_space": {**FULL_DEPLOYMENT, "perturbations.gravity": False},
        "full_1.6s_verlet_2.5e-5": {**FULL_DEPLOYMENT, "numerics.integrator": "verlet", "numerics.time_step": 2.5e-5},
    }.items():
        scenario = Scenario().with_overrides(overrides)
        walls, steps = [], []
        for _ in range(repeats):
            result = simulate(scenario)
            walls.append(result.stats.wall_time)
            steps.append(result.stats.steps)
        wall = statistics.median(walls)
        per_step = wall / steps[0]
        results[label] = {
            "simulated_time_s": float(result.time[-1]),
            "integrator": scenario.numerics.integrator,
            "time_step_s": result.stats.time_step,
            "steps": steps[0],
            "wall_time_median_s": wall,
            "time_per_step_median_s": per_step,
            "speedup_vs_paper_per_step": PAPER_STEP_TIME / per_step,
            "max_area_m2": result.metrics.max_area,
        }

    scenarios = varied_scenarios(batch)
    serial = statistics.median(_time(lambda: [_run(s) for s in scenarios[: max(10, batch // 5)]], 1))
    serial_rate = max(10, batch // 5) / serial
    workers = os.cpu_count() or 1
    with ProcessPoolExecutor(max_workers=workers) as pool:
        list(pool.map(_run, scenarios[:workers]))  # warm the workers (numba cache load)
        parallel = statistics.median(_time(lambda: list(pool.map(_run, scenarios, chunksize=4)), 1))
    # The batched engine: one process (median of repeats), then a pool with one chunk per worker call.
    batched_runs = []
    walls = []
    for _ in range(max(1, repeats // 3)):
        start = time.perf_counter()
        batched_runs = simulate_batch(scenarios)
        walls.append(time.perf_counter() - start)
    batched = statistics.median(walls)
    succeeded = [r for r in batched_runs if not isinstance(r, Exception)]
    lane_steps = sum(r.stats.steps for r in succeeded)
    chunk = max(1, -(-batch // (2 * workers)))
    chunks = [scenarios[k : k + chunk] for k in range(0, batch, chunk)]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        list(pool.map(_run_batch, [scenarios[k : k + 2] for k in range(0, 2 * workers, 2)]))  # warm the workers
        batched_parallel = statistics.median(_time(lambda: list(pool.map(_run_batch, chunks)), 1))
    results["batch"] = {
        "scenarios": batch,
        "workers": workers,
        "scenarios_per_s": batch / parallel,
        "serial_scenarios_per_s_same_command": serial_rate,
        "ratio_parallel_to_serial": (batch / parallel) / serial_rate,
        "batched_lanes": sim_batch.LANES,
        "batched_1_process_scenarios_per_s": batch / batched,
        "ratio_batched_1_process_to_serial": (batch / batched) / serial_rate,
        "batched_pool_chunk": chunk,
        "batched_pool_scenarios_per_s": batch / batched_parallel,
        "ratio_batched_pool_to_serial": (batch / batched_parallel) / serial_rate,
        "batched_time_per_lane_step_s": sum(r.stats.wall_time for r in succeeded) / lane_steps,
        "serial_time_per_step_s": results["default_run"]["time_per_step_median_s"],
        "batched_failures": len(batched_runs) - len(succeeded),
    }
    return results


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
