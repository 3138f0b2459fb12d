"""One timed run of the mass-spring lanes in a fresh process, for bench/lanes.py's comparison with an older
tree.

    PYTHONPATH=TREE python bench/_lanes_run.py MEMBERS T_END

imports ``sim`` from TREE (the current checkout or an exported older revision), compiles the lane kernels on
a short group, then times :func:`sim.massspring.batch.run_lanes` on ``MEMBERS`` varied scenarios (two
materials that share a step, speeds, angles, bullet masses; RK4 and the automatic step, without the
accuracy guarantee's companion runs, which are scalar), and the scalar kernel on two of them; prints JSON:
wall and CPU time [s], lane steps, the scalar CPU time per step [s], and a digest of every member's samples,
to check that both trees compute the same numbers.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time

import numpy as np

import sim
from sim.driver import run
from sim.engines import get_engine
from sim.massspring import batch
from sim.scenario import Scenario

try:
    from sim.simulation import BatchOutcomes
except ImportError:  # an exported tree from before the module was renamed from sim.simulate
    from sim.simulate import BatchOutcomes


def members(count: int, t_end: float) -> list[Scenario]:
    rng = np.random.default_rng(11)
    return [
        Scenario().with_overrides({
            "net.material": ("kevlar", "spectra")[k % 2],
            "bullets.speed": float(rng.uniform(10, 28)),
            "bullets.shooting_angle": float(rng.uniform(35, 70)),
            "bullets.mass": float(rng.uniform(0.4, 2.2)),
            "numerics.t_end": t_end,
            "numerics.stop_after_first_expansion": False,
        })
        for k in range(count)
    ]


def run_group(scenarios: list[Scenario]) -> list:
    keys = {batch.group_key(s) for s in scenarios}
    assert len(keys) == 1, keys  # one lane group: the timing is the lanes'
    outcomes = BatchOutcomes(len(scenarios))
    alone = batch.run_lanes(list(enumerate(scenarios)), outcomes)
    assert not alone
    return outcomes.results


def run_scalar(scenario: Scenario):
    return run(scenario, get_engine(scenario.engine).stepper)


def main(count: int, t_end: float) -> dict:
    run_group(members(8, 0.01))  # compile, or load the numba cache
    run_scalar(members(1, 0.01)[0])
    scenarios = members(count, t_end)
    wall, cpu = time.perf_counter(), time.process_time()
    results = run_group(scenarios)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    # The scalar kernel, which shares the force functions: two of the members run alone.
    scalar_cpu = time.process_time()
    scalar_steps = sum(run_scalar(s).stats.steps for s in scenarios[:2])
    scalar_cpu = time.process_time() - scalar_cpu
    digest = hashlib.sha256()
    for result in results:
        digest.update(np.ascontiguousarray(result.bullets).tobytes())
        digest.update(np.ascontiguousarray(result.tension).tobytes())
        digest.update(json.dumps(result.metrics.model_dump(mode="json"), sort_keys=True).encode())
    return {
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "lane_steps": sum(r.stats.steps for r in results),
        "scalar_cpu_time_per_step_s": scalar_cpu / scalar_steps,
        "digest": digest.hexdigest(),
        "sim_imported_from": str(sim.__file__),
    }


if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1]), float(sys.argv[2]))))
