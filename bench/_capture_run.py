"""Timed capture runs in a fresh process, for bench/capture.py's comparison with an older tree.

    PYTHONPATH=TREE python bench/_capture_run.py INNER

imports ``sim`` from TREE (the current checkout or an exported older revision), compiles (or loads the numba
cache of) the kernels on short runs, then times ``INNER`` single runs (``sim.driver.run``, no companion) of the
baseline net against the sphere and the tumbling cylinder 4.5 m away for 3 s (``bench.capture``), in turn, and
prints JSON: per target the best CPU time per integration step [s] over the INNER runs (the steady figure on a
shared machine: the load only adds), the steps, and a digest of the series and metrics, to check that both
trees compute the same run.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from pathlib import Path

from sim.driver import run
from sim.engines import get_engine

sys.path.append(str(Path(__file__).resolve().parent.parent))  # bench.capture, after TREE's sim

from bench.capture import CYLINDER, SPHERE, capture_scenario  # noqa: E402


def _digest(result) -> str:
    digest = hashlib.sha256()
    for _, values in sorted(result.timeseries().items()):
        digest.update(values.tobytes())
    for name in ("max_area", "deployment_time", "travelling_distance", "effective_period", "first_contact_time",
                 "area_at_first_contact", "captured_time", "capture_outcome"):
        digest.update(repr(getattr(result.metrics, name)).encode())
    return digest.hexdigest()[:16]


def measure(inner: int) -> dict:
    scenarios = {"sphere": capture_scenario(4.5, SPHERE, t_end=3.0),
                 "cylinder": capture_scenario(4.5, CYLINDER, t_end=3.0)}
    engine = get_engine("mass_spring")
    for scenario in scenarios.values():
        run(scenario.with_overrides({"numerics.t_end": 0.05}), engine.stepper)
    best = dict.fromkeys(scenarios, float("inf"))
    last = {}
    for _ in range(inner):
        for name, scenario in scenarios.items():
            cpu = time.process_time()
            result = run(scenario, engine.stepper)
            best[name] = min(best[name], (time.process_time() - cpu) / result.stats.steps)
            last[name] = result
    return {
        name: {"cpu_per_step_s": best[name], "steps": last[name].stats.steps, "digest": _digest(last[name])}
        for name in scenarios
    } | {"load_average": os.getloadavg()[0]}


if __name__ == "__main__":
    print(json.dumps(measure(int(sys.argv[1]) if len(sys.argv) > 1 else 3)))
