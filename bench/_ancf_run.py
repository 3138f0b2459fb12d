"""One timed ANCF deployment in a fresh process, for bench/ancf.py's comparison with an older tree.

    PYTHONPATH=TREE python bench/_ancf_run.py '{"numerics.t_end": 0.2}'

imports ``sim`` from TREE (the current checkout or an exported older revision), compiles the kernels on a
short run, times one deployment with the given overrides and prints JSON: wall and CPU time [s], steps,
the time step [s], the Newton statistics and the four metrics. Only the stepper's public constructor and
``statistics`` are used, so every revision since the ANCF engine runs it.
"""

from __future__ import annotations

import json
import sys
import time

import sim
from sim.ancf.engine import AncfStepper
from sim.driver import run
from sim.scenario import Scenario

METRICS = ("max_area", "deployment_time", "travelling_distance", "effective_period")


def deploy(overrides: dict) -> dict:
    holder = {}

    def make(scenario, environment):
        holder["stepper"] = AncfStepper(scenario, environment)
        return holder["stepper"]

    run(Scenario(engine="ancf").with_overrides({"numerics.t_end": 0.01}), make)  # compile
    scenario = Scenario(engine="ancf").with_overrides(overrides)
    wall, cpu = time.perf_counter(), time.process_time()
    result = run(scenario, make)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "steps": result.stats.steps,
        "time_step_s": result.stats.time_step,
        "simulated_time_s": result.metrics.simulated_time,
        "newton": holder["stepper"].statistics,
        "metrics": {name: getattr(result.metrics, name) for name in METRICS},
        "energy_balance_error": result.metrics.energy_balance_error,
        "sim_imported_from": str(sim.__file__),
    }


if __name__ == "__main__":
    print(json.dumps(deploy(json.loads(sys.argv[1]) if len(sys.argv) > 1 else {})))
