"""One timed ``sim.simulate_batch`` of paper-study members in a fresh process, for bench/companions.py's
comparison with an older tree.

    PYTHONPATH=TREE python bench/_companions_run.py MEMBERS

imports ``sim`` from TREE, compiles (or loads) the kernels on a small batch, then times ``simulate_batch`` on
``MEMBERS`` members spread evenly over examples/paper-study.json (all four materials and sweeps; each with
its accuracy guarantee's companion runs); prints JSON: wall and CPU time [s], members/s, and a digest of
every member's metrics (flags included), to check that both trees give the same results.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from pathlib import Path

import sim
from sim import Scenario, simulate_batch
from sim.campaign import load_spec

STUDY = Path(__file__).resolve().parent.parent / "examples" / "paper-study.json"


def members(count: int) -> list[Scenario]:
    expanded = load_spec(json.loads(STUDY.read_text())).expand()
    return [expanded[k * len(expanded) // count].scenario for k in range(count)]


def main(count: int) -> dict:
    warm = {"net.knots_per_side": 3, "numerics.t_end": 0.3, "numerics.output_interval": 0.01}
    simulate_batch([Scenario().with_overrides({**warm, "bullets.speed": 10.0 + k}) for k in range(5)])
    scenarios = members(count)
    wall, cpu = time.perf_counter(), time.process_time()
    results = simulate_batch(scenarios)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    digest = hashlib.sha256()
    for result in results:
        digest.update(json.dumps(result.metrics.model_dump(mode="json"), sort_keys=True).encode())
    return {
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "members_per_s": count / wall,
        "failed": sum(isinstance(r, Exception) for r in results),
        "converged": sum(r.metrics.converged for r in results if not isinstance(r, Exception)),
        "digest": digest.hexdigest(),
        "sim": str(Path(sim.__file__).parent),
    }


if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1]))))
