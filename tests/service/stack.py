"""Start and stop the real service: migrations, the API (``tethernet serve``) and Celery workers
(``tethernet worker``) as subprocesses of the venv's python, in one temporary data directory.

Every process is started in its own session so that a test can SIGKILL a worker with its pool children,
and every process is stopped (TERM, then KILL) when the stack closes.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import httpx

from tethernet_client import Client

ROOT = Path(__file__).resolve().parents[2]
BASELINE = ROOT / "examples" / "paper-baseline.json"

LONG_RUN = {
    "numerics": {"t_end": 20.0, "stop_after_first_expansion": False, "snapshot_count": 4},
}
"""A default net simulated for 20 s without the early stop: several seconds of work, to act on mid-run."""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(predicate, timeout: float, interval: float = 0.2, what: str = "condition"):
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        last = predicate()
        if last:
            return last
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what} (last: {last!r})")


class Stack:
    """One service installation: settings as environment variables, its processes, its HTTP client."""

    def __init__(self, data_dir: Path, database_url: str | None = None, broker_url: str | None = None):
        self.data_dir = data_dir
        self.queue = f"tethernet-test-{uuid.uuid4().hex[:10]}"
        self.env = {k: v for k, v in os.environ.items() if not k.startswith("TETHERNET_")}
        self.env.update(
            TETHERNET_DATA_DIR=str(data_dir),
            TETHERNET_QUEUE=self.queue,
            TETHERNET_LEASE_SECONDS="4",
            TETHERNET_SWEEP_INTERVAL="1.5",
            PYTHONUNBUFFERED="1",
        )
        if database_url:
            self.env["TETHERNET_DATABASE_URL"] = database_url
        if broker_url:
            self.env["TETHERNET_BROKER_URL"] = broker_url
        self.processes: dict[str, subprocess.Popen] = {}
        self.port = free_port()
        self.base_url = f"http://127.0.0.1:{self.port}"
        self.client = httpx.Client(base_url=self.base_url, timeout=30.0)
        self.tn = Client(self.base_url, timeout=30.0)
        """The package's client (typed answers); ``client`` is plain httpx for requests it does not model."""

    # processes -----------------------------------------------------------------------------------
    def cli(self, *args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "tethernet", *args],
            env=self.env,
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=timeout,
            check=True,
        )

    def _start(self, name: str, *args: str) -> subprocess.Popen:
        log = open(self.data_dir / f"{name}.log", "w")  # noqa: SIM115 - closed with the process
        process = subprocess.Popen(
            [sys.executable, "-m", "tethernet", *args],
            env=self.env,
            cwd=ROOT,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        process.log_file = log  # type: ignore[attr-defined]
        self.processes[name] = process
        return process

    def start_api(self, require_ok: bool = True) -> None:
        """Start the API and wait for ``/v1/health`` to answer (200, or with ``require_ok=False`` any answer:
        a 503 naming a part down, e.g. no live worker while jobs are queued)."""
        self._start("api", "serve", "--host", "127.0.0.1", "--port", str(self.port), "--log-level", "warning")
        wait_until(lambda: self._healthy(require_ok), timeout=60, what="the API's /v1/health")

    def _healthy(self, require_ok: bool = True) -> bool:
        try:
            status = self.client.get("/v1/health").status_code
        except httpx.TransportError:
            return False
        return status == 200 or (not require_ok and status == 503)

    def start_worker(self, name: str, concurrency: int = 1) -> subprocess.Popen:
        process = self._start(name, "worker", "--name", f"{name}@%h", "--concurrency", str(concurrency))
        # A worker compiles every kernel before it is ready: a second with numba's cache, a minute or more
        # on a fresh clone of a busy machine.
        wait_until(lambda: "ready." in self.log(name), timeout=300, what=f"worker {name} to be ready")
        return process

    def log(self, name: str) -> str:
        return (self.data_dir / f"{name}.log").read_text(errors="replace")

    def kill(self, name: str) -> None:
        """SIGKILL a process and its children (a worker with its pool): no chance to clean up."""
        process = self.processes.pop(name)
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=10)
        process.log_file.close()

    def stop(self, name: str) -> None:
        process = self.processes.pop(name)
        if process.poll() is None:
            try:
                os.killpg(process.pid, signal.SIGTERM)
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(timeout=10)
            except ProcessLookupError:
                pass
        process.log_file.close()

    def close(self) -> None:
        self.client.close()
        self.tn.close()
        for name in list(self.processes):
            self.stop(name)

    def pid_of_worker_child(self, worker_field: str) -> int:
        return int(worker_field.rpartition(":")[2])

    def worker_holding(self, pid: int) -> str:
        """Name of the started worker whose process group contains ``pid``."""
        group = os.getpgid(pid)
        for name, process in self.processes.items():
            if process.pid == group:
                return name
        raise AssertionError(f"pid {pid} belongs to none of {list(self.processes)}")

    # API helpers ---------------------------------------------------------------------------------
    def submit(self, scenario: dict) -> str:
        submitted = self.tn.submit(scenario)
        assert submitted.location == f"/v1/simulations/{submitted.id}"
        return submitted.id

    def get(self, simulation_id: str) -> dict:
        return self.tn.simulation(simulation_id).model_dump(mode="json")

    def wait_status(self, simulation_id: str, statuses: tuple[str, ...], timeout: float = 90.0) -> dict:
        def reached():
            body = self.get(simulation_id)
            return body if body["status"] in statuses else None

        return wait_until(reached, timeout=timeout, interval=0.25, what=f"{simulation_id} to be {statuses}")

    def total(self) -> int:
        return self.tn.simulations(limit=1, include_members=True).total


def start_stack(data_dir: Path, workers: tuple[str, ...], before_api=None, **urls) -> Stack:
    """Migrate, call ``before_api(stack)`` if given (e.g. to make API keys), start the API and the workers."""
    stack = Stack(data_dir, **urls)
    try:
        stack.cli("db", "upgrade")
        if before_api is not None:
            before_api(stack)
        stack.start_api()
        for name in workers:
            stack.start_worker(name)
    except BaseException:
        stack.close()
        raise
    return stack
