"""Campaign throughput: members per second of a default-net mass-spring campaign run by the service with
two worker processes, against the same members run one by one with ``sim.simulate`` in one process.

The campaign is a Latin hypercube over shooting speed (10-28 m/s), shooting angle (35-70 deg) and bullet
mass (0.4-2.2 kg) on the default Kevlar net (everything else at the paper's baseline), ``N`` members
(``TETHERNET_BENCH_CAMPAIGN_MEMBERS``, default 1000; each run is about 0.3 s, so the default takes about
five minutes per configuration on two free cores). Three figures:

- ``serial``: ``sim.simulate`` on every member in this process, after a warm-up run (numba compiled);
- ``service``: an embedded installation (SQLite database and broker) in a temporary directory, migrated,
  with the API and one ``tethernet worker --concurrency 2``; the clock runs from ``POST /v1/campaigns``
  until the campaign's status says every member finished (expansion, validation, row inserts, queueing,
  broker latency, result storage all included);
- ``local``: ``sim.campaign.run_local`` with two processes (no database), unless
  ``TETHERNET_BENCH_CAMPAIGN_LOCAL=0``.

    python -m bench campaign
    TETHERNET_BENCH_CAMPAIGN_MEMBERS=100 python -m bench campaign
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

from tethernet_client import Client

ROOT = Path(__file__).resolve().parents[1]
WORKERS = 2


def spec(members: int) -> dict:
    return {
        "name": f"bench-{members}",
        "base": {},
        "design": {
            "kind": "latin_hypercube",
            "samples": members,
            "seed": 2017,
            "ranges": {"bullets.speed": [10, 28], "bullets.shooting_angle": [35, 70], "bullets.mass": [0.4, 2.2]},
        },
    }


def _serial(campaign) -> dict:
    from sim import Scenario, simulate

    simulate(Scenario())  # compile, or load numba's cache, outside the clock
    members = campaign.expand()
    load = os.getloadavg()[0]
    started, cpu = time.perf_counter(), time.process_time()
    failed = 0
    for member in members:
        try:
            simulate(member.scenario)
        except Exception:  # noqa: BLE001 - counted
            failed += 1
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    return {"members": len(members), "failed": failed, "wall_time_s": wall, "members_per_s": len(members) / wall,
            "cpu_s_per_member": cpu / len(members), "load_average_1min_at_start": load}


def _local(campaign) -> dict:
    from sim.campaign import run_local

    load, before = os.getloadavg()[0], _children_cpu()
    run = run_local(campaign, workers=WORKERS)
    return {
        "cpu_s_per_member": (_children_cpu() - before) / len(run.rows),
        "load_average_1min_at_start": load,
        "members": len(run.rows),
        "failed": run.failed,
        "workers": WORKERS,
        "chunk_size": run.chunk_size,
        "wall_time_s": run.wall_time,
        "members_per_s": run.members_per_second,
    }


def _children_cpu() -> float:
    """User + system CPU seconds of this process's terminated, waited-for children (and theirs)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _service(raw: dict) -> dict:
    data_dir = Path(tempfile.mkdtemp(prefix="tethernet-bench-"))
    env = {k: v for k, v in os.environ.items() if not k.startswith("TETHERNET_")}
    env.update(TETHERNET_DATA_DIR=str(data_dir), TETHERNET_QUEUE="bench", PYTHONUNBUFFERED="1")
    port = _free_port()
    base = f"http://127.0.0.1:{port}"
    command = [sys.executable, "-m", "tethernet"]
    subprocess.run([*command, "db", "upgrade"], env=env, cwd=ROOT, check=True, capture_output=True)
    processes = []
    cpu_before = _children_cpu()
    result: dict = {}
    tn = Client(base, timeout=120)
    try:
        for name, args in (
            ("api", ["serve", "--host", "127.0.0.1", "--port", str(port), "--log-level", "warning"]),
            ("worker", ["worker", "--concurrency", str(WORKERS), "--loglevel", "WARNING"]),
        ):
            log = open(data_dir / f"{name}.log", "w")  # noqa: SIM115 - closed below
            processes.append((subprocess.Popen([*command, *args], env=env, cwd=ROOT, stdout=log,
                                               stderr=subprocess.STDOUT, start_new_session=True), log))
        deadline = time.monotonic() + 90
        while True:
            try:
                tn.health()
                break
            except httpx.TransportError:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"the API did not start; see {data_dir / 'api.log'}") from None
                time.sleep(0.3)
        # Warm the workers (numba cache load in each pool process) outside the clock.
        warm = tn.submit_campaign({**spec(2 * WORKERS), "name": "warm-up"})
        _wait(tn, warm.id)

        load = os.getloadavg()[0]
        started = time.perf_counter()
        submitted = tn.submit_campaign(raw)
        accepted = time.perf_counter() - started
        status = _wait(tn, submitted.id)
        wall = time.perf_counter() - started
        result = {
            "load_average_1min_at_start": load,
            "members": status.members,
            "failed": status.counts.failed,
            "workers": WORKERS,
            "chunk_size": status.chunk_size,
            "submit_s": accepted,
            "wall_time_s": wall,
            "members_per_s": status.members / wall,
            "server_members_per_s_first_start_to_last_finish": status.timing.members_per_second,
            "database": "sqlite (embedded), broker sqla+sqlite",
        }
    finally:
        tn.close()
        for process, log in processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
                try:
                    process.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    os.killpg(process.pid, signal.SIGKILL)
                    process.wait()
            log.close()
        if result:  # keep the logs of a failed run for inspection
            shutil.rmtree(data_dir, ignore_errors=True)
    # API and worker processes (with the pool), start-up and the warm-up campaign included.
    result["cpu_s_per_member_including_startup"] = (_children_cpu() - cpu_before) / max(result.get("members", 1), 1)
    return result


def _wait(tn: Client, campaign_id: str, timeout: float = 7200.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = tn.campaign(campaign_id)
        if status.counts.queued + status.counts.running == 0:
            return status
        time.sleep(0.5)
    raise RuntimeError(f"campaign {campaign_id} did not finish in {timeout:g} s")


def main() -> dict:
    from sim.campaign import load_spec

    members = int(os.environ.get("TETHERNET_BENCH_CAMPAIGN_MEMBERS", "1000"))
    raw = spec(members)
    campaign = load_spec(raw)
    report: dict = {"members": members, "design": "latin_hypercube over speed, angle, bullet mass; default net",
                    "cpu_count": os.cpu_count()}
    report["serial"] = _serial(campaign)
    report["service"] = _service(raw)
    report["service_over_serial"] = report["service"]["members_per_s"] / report["serial"]["members_per_s"]
    if os.environ.get("TETHERNET_BENCH_CAMPAIGN_LOCAL", "1") != "0":
        report["local"] = _local(campaign)
        report["local_over_serial"] = report["local"]["members_per_s"] / report["serial"]["members_per_s"]
    return report


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
