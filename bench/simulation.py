"""Speed of the mass-spring engine: one default deployment, time per step, and batch throughput.

Figures are medians of repeated runs; ratios are against baselines measured in the same process:
the paper's 7.9 ms per step, and one process running the same batch serially.
"""

from __future__ import annotations

import json
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from sim import Scenario, simulate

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


def _time(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        out.append(time.perf_counter() - start)
    return out


def main(repeats: int = 7, batch: int = int(os.environ.get("TETHERNET_BENCH_BATCH", "100"))) -> dict:
    simulate(Scenario())  # compile (or load the numba cache) outside the timings
    results = {}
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
    results["batch"] = {
        "scenarios": batch,
        "workers": workers,
        "scenarios_per_s": batch / parallel,
        "serial_scenarios_per_s_same_command": serial_rate,
        "ratio_parallel_to_serial": (batch / parallel) / serial_rate,
    }
    return results


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
