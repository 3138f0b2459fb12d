"""Campaign throughput, in members per second: the service (API + one ``tethernet worker --concurrency 2``,
embedded: SQLite database and broker) against ``tethernet campaign``'s local pool (``sim.campaign.run_local``,
2 processes, no database), and against the service of another revision (default ``bench._stack.BEFORE``: the
old path, the worker running members one by one), all in this one command, on two studies:

- ``paper_study``: the paper's 88-member one-at-a-time study (``examples/paper-study.json``);
- ``monte_carlo``: a Monte Carlo over shooting speed (10-28 m/s), angle (35-70 deg) and bullet mass
  (0.4-2.2 kg) on the default net, ``N`` members (``TETHERNET_BENCH_CAMPAIGN_MEMBERS``, default 1000).

The service clock runs from ``POST /v1/campaigns`` until every member finished (expansion, validation,
row inserts, queueing, broker latency, result storage included), after a warm-up campaign. The revision
compared against is exported with ``git archive`` into a temporary directory
(``TETHERNET_BENCH_CAMPAIGN_BASELINE_REF``, empty to skip). CPU per member counts every process of the
installation (start-up and warm-up included).

    python -m bench campaign
    TETHERNET_BENCH_CAMPAIGN_MEMBERS=100 python -m bench campaign
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import time

from bench._stack import BEFORE, ROOT, Service, export_tree, http

WORKERS = 2


def monte_carlo(members: int) -> dict:
    return {
        "name": f"bench-monte-carlo-{members}",
        "base": {"numerics": {"snapshot_count": 0}},
        "design": {
            "kind": "monte_carlo",
            "samples": members,
            "seed": 2017,
            "distributions": {
                "bullets.speed": {"uniform": {"low": 10, "high": 28}},
                "bullets.shooting_angle": {"uniform": {"low": 35, "high": 70}},
                "bullets.mass": {"uniform": {"low": 0.4, "high": 2.2}},
            },
        },
    }


def paper_study() -> dict:
    return json.loads((ROOT / "examples" / "paper-study.json").read_text())


def _children_cpu() -> float:
    """User + system CPU seconds of this process's terminated, waited-for children (and theirs)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _local(raw: dict) -> dict:
    from sim.campaign import load_spec, run_local

    spec = load_spec(raw)
    load, before = os.getloadavg()[0], _children_cpu()
    run = run_local(spec, workers=WORKERS)
    return {
        "members": len(run.rows),
        "failed": run.failed,
        "chunk_size": run.chunk_size,
        "wall_time_s": run.wall_time,
        "members_per_s": run.members_per_second,
        "cpu_s_per_member": (_children_cpu() - before) / len(run.rows),
        "load_average_1min_at_start": load,
    }


def _wait(base: str, campaign_id: str, timeout: float = 7200.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = http("GET", f"{base}/v1/campaigns/{campaign_id}")
        if status["counts"]["queued"] + status["counts"]["running"] == 0:
            return status
        time.sleep(0.2)
    raise RuntimeError(f"campaign {campaign_id} did not finish in {timeout:g} s")


def _service(tree, studies: dict[str, dict]) -> dict:
    """Every study through one installation of ``tree``; returns the figures per study."""
    cpu_before = _children_cpu()
    out: dict = {}
    with Service(tree, {"TETHERNET_WORKER_CONCURRENCY": str(WORKERS)}) as service:
        service.migrate()
        service.start_api()
        service.start("worker", "worker", "--concurrency", str(WORKERS), "--loglevel", "WARNING")
        # Warm the pool (compiled kernels in each process) outside the clock.
        warm = http("POST", f"{service.base}/v1/campaigns", {**monte_carlo(4 * WORKERS), "name": "warm-up"})
        _wait(service.base, warm["id"])
        for name, raw in studies.items():
            load = os.getloadavg()[0]
            started = time.perf_counter()
            submitted = http("POST", f"{service.base}/v1/campaigns", raw)
            accepted = time.perf_counter() - started
            status = _wait(service.base, submitted["id"])
            wall = time.perf_counter() - started
            out[name] = {
                "members": status["members"],
                "failed": status["counts"]["failed"],
                "chunk_size": status["chunk_size"],
                "submit_s": accepted,
                "wall_time_s": wall,
                "members_per_s": status["members"] / wall,
                "load_average_1min_at_start": load,
            }
    members = sum(r["members"] for r in out.values())
    out["cpu_s_per_member_including_startup"] = (_children_cpu() - cpu_before) / max(members, 1)
    return out


def main() -> dict:
    members = int(os.environ.get("TETHERNET_BENCH_CAMPAIGN_MEMBERS", "1000"))
    ref = os.environ.get("TETHERNET_BENCH_CAMPAIGN_BASELINE_REF", BEFORE)
    studies = {"paper_study": paper_study(), "monte_carlo": monte_carlo(members)}
    report: dict = {"workers": WORKERS, "cpu_count": os.cpu_count(), "monte_carlo_members": members,
                    "database": "sqlite (embedded), broker sqla+sqlite", "baseline_ref": ref or None}
    report["local"] = {name: _local(raw) for name, raw in studies.items()}
    report["service"] = _service(ROOT, studies)
    if ref:
        tree = export_tree(ref)
        try:
            report["service_before"] = _service(tree, studies)
        finally:
            shutil.rmtree(tree, ignore_errors=True)
    ratios: dict = {}
    for name in studies:
        rate = report["service"][name]["members_per_s"]
        ratios[name] = {"service_over_local": rate / report["local"][name]["members_per_s"]}
        if "service_before" in report:
            ratios[name]["service_over_service_before"] = rate / report["service_before"][name]["members_per_s"]
    report["ratios"] = ratios
    return report


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
