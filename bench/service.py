"""The service under load, on loopback, in both modes (embedded SQLite + SQLAlchemy broker, and
PostgreSQL + Redis):

- submission latency: median and p99 of ``POST /v1/simulations`` from 50 concurrent clients;
- read latency: median and p99 of ``GET /v1/simulations/{id}`` from 50 concurrent clients;
- throughput: 200 default runs with 2 worker processes, from the first start to the last finish
  (``started_at`` / ``finished_at`` in SQL) and from submission to the last finish.

Every loop is bounded; the processes (API, workers) are real, started with this interpreter, and always
stopped (:class:`bench._stack.Service`). PostgreSQL runs in a database created for the benchmark and dropped
afterwards, Redis as a redis-server of the benchmark's own (:mod:`bench._stack`).
"""

from __future__ import annotations

import asyncio
import json
import os
import statistics
import time
import uuid

from bench._stack import ROOT, RedisServer, Service, postgres_database
from tethernet_client import Client

CLIENTS = 50
POSTS = 200
GETS = 2000
RUNS = POSTS
WORKERS = 2
TIMEOUT = 900.0
"""Longest wait for the runs of one mode [s]."""


def _percentiles(samples: list[float]) -> dict:
    ordered = sorted(samples)
    p99 = ordered[min(len(ordered) - 1, int(round(0.99 * (len(ordered) - 1))))]
    return {"median_ms": statistics.median(ordered) * 1e3, "p99_ms": p99 * 1e3, "count": len(ordered)}


async def _request(reader, writer, method: str, path: str, body: bytes) -> tuple[int, bytes]:
    """One HTTP/1.1 request on a kept-alive connection (a minimal client: httpx's own overhead with 50
    connections would dominate the measurement on a 2-core machine)."""
    head = (
        f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
        f"Content-Length: {len(body)}\r\n\r\n"
    )
    writer.write(head.encode() + body)
    await writer.drain()
    status = int((await reader.readline()).split()[1])
    length = 0
    while True:
        line = await reader.readline()
        if line in (b"\r\n", b""):
            break
        name, _, value = line.decode("latin-1").partition(":")
        if name.lower() == "content-length":
            length = int(value)
    return status, await reader.readexactly(length)


async def _load(
    port: int, requests: list[tuple[str, str, dict | None]], clients: int = CLIENTS
) -> tuple[list[float], list]:
    """Send ``requests`` from CLIENTS concurrent keep-alive connections; latencies [s] and JSON bodies."""
    latencies: list[float] = []
    bodies: list = []
    pending = list(reversed(requests))

    async def one_client() -> None:
        reader, writer = await asyncio.open_connection("127.0.0.1", port)
        try:
            while pending:
                method, path, body = pending.pop()
                payload = b"" if body is None else json.dumps(body).encode()
                started = time.perf_counter()
                status, data = await asyncio.wait_for(_request(reader, writer, method, path, payload), 120)
                latencies.append(time.perf_counter() - started)
                if status >= 400:
                    raise RuntimeError(f"{method} {path}: {status} {data[:200]!r}")
                bodies.append(json.loads(data))
        finally:
            writer.close()

    await asyncio.gather(*(one_client() for _ in range(clients)))
    return latencies, bodies


def _span(database_url: str, ids: list[str]) -> dict:
    from sqlalchemy import create_engine, func, select

    from app.db.models import Simulation

    engine = create_engine(database_url)
    try:
        with engine.connect() as connection:
            first, last, created, count = connection.execute(
                select(
                    func.min(Simulation.started_at),
                    func.max(Simulation.finished_at),
                    func.min(Simulation.created_at),
                    func.count(),
                ).where(Simulation.id.in_(ids), Simulation.status == "succeeded")
            ).one()
    finally:
        engine.dispose()
    if isinstance(first, str):  # SQLite without the model's type decorator
        from datetime import datetime

        first, last, created = (datetime.fromisoformat(v) for v in (first, last, created))
    return {"first_start": first, "last_finish": last, "first_created": created, "succeeded": count}


def bench_mode(env: dict[str, str], database_url: str | None) -> dict:
    with Service(env=env) as service:
        service.migrate()
        service.start_api()
        scenario = json.loads((ROOT / "examples" / "paper-baseline.json").read_text())
        # 1. Submissions, with no worker running (the API alone on the CPU).
        # 0. One client alone, for reference (these runs are cancelled before the workers start).
        single_post, extra = asyncio.run(_load(service.port, [("POST", "/v1/simulations", scenario)] * 20, 1))
        asyncio.run(_load(service.port, [("DELETE", f"/v1/simulations/{b['id']}", None) for b in extra], 1))
        single_get, _ = asyncio.run(_load(service.port, [("GET", f"/v1/simulations/{extra[0]['id']}", None)] * 50, 1))
        post_latency, submitted = asyncio.run(_load(service.port, [("POST", "/v1/simulations", scenario)] * POSTS))
        ids = [body["id"] for body in submitted]
        # 2. Reads of single simulations.
        gets = [("GET", f"/v1/simulations/{ids[i % len(ids)]}", None) for i in range(GETS)]
        get_latency, _ = asyncio.run(_load(service.port, gets))
        # 3. The queued runs, with two worker processes.
        started = time.monotonic()
        for k in range(WORKERS):
            name = f"bench{k}"
            service.start(name, "worker", "--name", f"{name}@%h", "--concurrency", "1", "--loglevel", "WARNING")

        def all_done() -> bool:
            for process, _log in service.processes.values():
                if process.poll() is not None:
                    raise RuntimeError(f"a service process exited early (see {service.data_dir})")
            with Client(service.base, timeout=30) as tn:
                page = tn.simulations(status="succeeded", limit=1)
                failed = tn.simulations(status="failed", limit=1)
            if failed.total:
                raise RuntimeError(f"{failed.total} runs failed: {failed.items[0].error}")
            return page.total >= RUNS

        service.wait(all_done, TIMEOUT, f"{RUNS} runs", interval=0.2)
        wall = time.monotonic() - started
        span = _span(database_url or f"sqlite:///{service.data_dir / 'tethernet.sqlite'}", ids)
        busy = (span["last_finish"] - span["first_start"]).total_seconds()
        return {
            "post_one_client": _percentiles(single_post),
            "get_one_client": _percentiles(single_get),
            "post": _percentiles(post_latency),
            "get": _percentiles(get_latency),
            "runs": span["succeeded"],
            "workers": WORKERS,
            "throughput_runs_per_s": span["succeeded"] / busy,
            "first_start_to_last_finish_s": busy,
            "wall_s_including_worker_start": wall,
        }


def main() -> dict:
    report: dict = {
        "clients": CLIENTS,
        "posts": POSTS,
        "gets": GETS,
        "runs": RUNS,
        "worker_processes": WORKERS,
        "cpu_count": os.cpu_count(),
    }
    queue = f"tethernet-bench-{uuid.uuid4().hex[:8]}"
    report["embedded"] = bench_mode({"TETHERNET_QUEUE": queue}, None)
    with postgres_database() as url, RedisServer() as redis:
        report["postgres_redis"] = bench_mode(
            {"TETHERNET_QUEUE": queue, "TETHERNET_DATABASE_URL": url, "TETHERNET_BROKER_URL": redis.url}, url
        )
    return report


if __name__ == "__main__":
    print(json.dumps(main(), indent=2, default=str))
