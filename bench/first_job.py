"""First-job latency of a freshly started worker with an empty numba cache: the paper baseline submitted once
the worker reports ready, timed from ``POST /v1/simulations`` to ``succeeded`` (polled every 10 ms), beside
the same job on the then warm worker (median of ``REPEATS``), on the embedded installation (SQLite database
and broker), API + ``tethernet worker --concurrency 1``. Also: how long the worker took to be ready (the
warm-up compiling every kernel), and the run time stored for each job (``stats.wall_time``).

The same is measured for another revision (``TETHERNET_BENCH_FIRST_JOB_BASELINE_REF``, default
``bench._stack.BEFORE``, exported with ``git archive``; empty to skip), whose worker reports ready
(Celery's ``ready.``) before compiling anything.

    python -m bench first_job
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from bench._stack import BEFORE, ROOT, Service, export_tree, http

REPEATS = 5
BASELINE = json.loads((ROOT / "examples" / "paper-baseline.json").read_text())


def _job(service: Service) -> dict:
    started = time.perf_counter()
    submitted = http("POST", f"{service.base}/v1/simulations", BASELINE)

    def finished():
        body = http("GET", f"{service.base}/v1/simulations/{submitted['id']}")
        return body if body["status"] in ("succeeded", "failed", "cancelled") else None

    body = service.wait(finished, 600, "the job", interval=0.01)
    return {"latency_s": time.perf_counter() - started, "status": body["status"],
            "stored_wall_time_s": body["stats"]["wall_time"]}


def _measure(tree: Path) -> dict:
    cache = Path(tempfile.mkdtemp(prefix="tethernet-numba-"))
    try:
        with Service(tree, {"NUMBA_CACHE_DIR": str(cache)}) as service:
            service.migrate()
            service.start_api()
            load = os.getloadavg()[0]
            started = service.start("worker", "worker", "--concurrency", "1")
            marker = "worker ready" if tree == ROOT else "ready."
            service.wait(lambda: marker in service.log("worker"), 900, "the worker to be ready", interval=0.05)
            ready = time.perf_counter() - started
            first = _job(service)
            warm = [_job(service) for _ in range(REPEATS)]
        return {
            "load_average_1min_at_start": load,
            "worker_ready_s": ready,
            "first_job": first,
            "warm_job_latency_median_s": statistics.median(w["latency_s"] for w in warm),
            "warm_job_stored_wall_time_median_s": statistics.median(w["stored_wall_time_s"] for w in warm),
        }
    finally:
        shutil.rmtree(cache, ignore_errors=True)


def main() -> dict:
    ref = os.environ.get("TETHERNET_BENCH_FIRST_JOB_BASELINE_REF", BEFORE)
    report: dict = {"scenario": "examples/paper-baseline.json", "numba_cache": "empty at worker start",
                    "database": "sqlite (embedded), broker sqla+sqlite", "this_tree": _measure(ROOT)}
    if ref:
        tree = export_tree(ref)
        try:
            report[f"before ({ref})"] = _measure(tree)
        finally:
            shutil.rmtree(tree, ignore_errors=True)
        first, before = report["this_tree"]["first_job"], report[f"before ({ref})"]["first_job"]
        report["first_job_latency_ratio_before_over_now"] = before["latency_s"] / first["latency_s"]
    return report


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
