"""A service installation for the benchmarks: an embedded (SQLite database and broker) data directory, the
API and one ``tethernet worker`` started from a source tree (this checkout, or another revision exported
with :func:`export_tree` for a before/after comparison in the same command), stopped at the end; and the
servers of the production case for it: a PostgreSQL database of its own on the shared server
(:func:`postgres_database`) and a redis-server of its own (:class:`RedisServer`)."""

from __future__ import annotations

import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tarfile
import tempfile
import time
import urllib.request
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PG_ADMIN_URL = os.environ.get("TETHERNET_BENCH_PG_ADMIN", "postgresql://postgres@127.0.0.1:5432/test")
"""The PostgreSQL server's administrative URL, on which each benchmark creates and drops a database of its own."""

BEFORE = "df75dc9"
"""The revision compared against by default: the service as it was before the campaign path was shared (its
worker ran campaign members one by one, and compiled the kernels during its first job)."""


def export_tree(ref: str) -> Path:
    """The files of git revision ``ref`` of this repository in a new temporary directory (``git archive``);
    nothing in the checkout is touched."""
    target = Path(tempfile.mkdtemp(prefix=f"tethernet-{ref.replace('/', '-')}-"))
    archive = subprocess.run(["git", "archive", "--format=tar", ref], cwd=ROOT, check=True, capture_output=True)
    with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
        tar.extractall(target, filter="data")
    return target


def command_of(tree: Path) -> list[str]:
    """How to run the ``tethernet`` command of ``tree`` (its composition root moved from ``app.cli``)."""
    module = "tethernet" if (tree / "tethernet" / "cli.py").exists() else "app.cli"
    return [sys.executable, "-m", module]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def http(method: str, url: str, body: dict | None = None, headers: dict[str, str] | None = None) -> dict:
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(url, data=data, method=method,
                                     headers={"Content-Type": "application/json", **(headers or {})})
    with urllib.request.urlopen(request, timeout=120) as response:
        return json.loads(response.read())


class Service:
    """API + worker of ``tree`` on a fresh embedded installation; ``env`` adds settings."""

    def __init__(self, tree: Path = ROOT, env: dict[str, str] | None = None):
        self.tree = tree
        self.data_dir = Path(tempfile.mkdtemp(prefix="tethernet-bench-"))
        self.env = {k: v for k, v in os.environ.items() if not k.startswith("TETHERNET_")}
        self.env.update(TETHERNET_DATA_DIR=str(self.data_dir), TETHERNET_QUEUE="bench", PYTHONUNBUFFERED="1",
                        PYTHONDONTWRITEBYTECODE="1")
        self.env.update(env or {})
        self.command = command_of(tree)
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.processes: dict[str, tuple[subprocess.Popen, object]] = {}
        self.keep_logs = False

    def migrate(self) -> None:
        self.command_output("db", "upgrade")

    def command_output(self, *args: str) -> str:
        """The standard output of ``tethernet ARGS`` on this installation (``keys create ...``)."""
        return subprocess.run([*self.command, *args], env=self.env, cwd=self.tree, check=True, capture_output=True,
                              text=True).stdout

    def start(self, name: str, *args: str) -> float:
        """Start a process; returns when it was started (``time.perf_counter()``)."""
        log = open(self.data_dir / f"{name}.log", "w")  # noqa: SIM115 - closed in close()
        started = time.perf_counter()
        process = subprocess.Popen([*self.command, *args], env=self.env, cwd=self.tree, stdout=log,
                                   stderr=subprocess.STDOUT, start_new_session=True)
        self.processes[name] = (process, log)
        return started

    def start_api(self, workers: int = 1) -> None:
        self.start("api", "serve", "--host", "127.0.0.1", "--port", str(self.port), "--log-level", "warning",
                   *(["--workers", str(workers)] if workers != 1 else []))
        self.wait(lambda: self._healthy(), 90, "the API")

    def _healthy(self) -> bool:
        try:
            http("GET", f"{self.base}/v1/health")
            return True
        except OSError:
            return False

    def log(self, name: str) -> str:
        return (self.data_dir / f"{name}.log").read_text(errors="replace")

    def wait(self, predicate, timeout: float, what: str, interval: float = 0.02):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = predicate()
            if value:
                return value
            time.sleep(interval)
        self.keep_logs = True
        raise RuntimeError(f"timed out waiting for {what}; logs in {self.data_dir}")

    def close(self) -> None:
        for process, log in self.processes.values():
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
                try:
                    process.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    os.killpg(process.pid, signal.SIGKILL)
                    process.wait()
            log.close()
        if not self.keep_logs:
            shutil.rmtree(self.data_dir, ignore_errors=True)

    def __enter__(self) -> Service:
        return self

    def __exit__(self, kind, *_exc) -> None:
        if kind is not None:
            self.keep_logs = True
        self.close()


@contextmanager
def postgres_database() -> Iterator[str]:
    """The SQLAlchemy URL of a new database on the server of ``PG_ADMIN_URL``, dropped afterwards."""
    import psycopg

    name = f"tethernet_bench_{os.getpid()}_{uuid.uuid4().hex[:6]}"
    with psycopg.connect(PG_ADMIN_URL, autocommit=True) as admin:
        admin.execute(f'CREATE DATABASE "{name}"')
    base = PG_ADMIN_URL.rsplit("/", 1)[0].replace("postgresql://", "postgresql+psycopg://", 1)
    try:
        yield f"{base}/{name}"
    finally:
        with psycopg.connect(PG_ADMIN_URL, autocommit=True) as admin:
            admin.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


class RedisServer:
    """A redis-server of the benchmark's own (no persistence) on a free port, stopped by its PID; nothing of the
    shared one is touched, so nothing is left to clean there."""

    def __init__(self):
        self.port = free_port()
        self.url = f"redis://127.0.0.1:{self.port}/0"
        self.process = subprocess.Popen(
            ["redis-server", "--port", str(self.port), "--bind", "127.0.0.1", "--save", "", "--appendonly", "no"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        import redis

        deadline = time.monotonic() + 20
        while True:
            try:
                redis.Redis(port=self.port).ping()
                return
            except redis.ConnectionError:
                if time.monotonic() > deadline:
                    self.close()
                    raise
                time.sleep(0.05)

    def close(self) -> None:
        if self.process.poll() is None:
            os.kill(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.kill(self.process.pid, signal.SIGKILL)
                self.process.wait()

    def __enter__(self) -> RedisServer:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()
