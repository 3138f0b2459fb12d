"""Servers of a test's own, for fault injection: a ``redis-server`` on a free port and a PostgreSQL
cluster made with ``initdb`` in a temporary directory. Each is started in its own session and stopped,
frozen (SIGSTOP) or thawed by its own PIDs only; the shared servers of the machine are never touched."""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

from tests.service.stack import free_port, wait_until


def _alive(process: subprocess.Popen | None) -> bool:
    return process is not None and process.poll() is None


class RedisServer:
    """``redis-server`` without persistence (no RDB, no AOF) unless ``appendonly``."""

    def __init__(self, directory: Path, appendonly: bool = False):
        self.directory = directory
        self.port = free_port()
        self.appendonly = appendonly
        self.process: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        self.directory.mkdir(parents=True, exist_ok=True)
        self.process = subprocess.Popen(
            ["redis-server", "--port", str(self.port), "--bind", "127.0.0.1", "--save", "", "--dir",
             str(self.directory), "--appendonly", "yes" if self.appendonly else "no"],
            stdout=open(self.directory / "redis.log", "a"),  # noqa: SIM115 - closed with the process
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        wait_until(self._pong, timeout=20, what="redis-server to answer")

    def _pong(self) -> bool:
        import redis

        try:
            return redis.Redis(port=self.port, socket_timeout=0.5).ping()
        except redis.RedisError:
            return False

    def kill(self) -> None:
        """SIGKILL: everything in memory is gone."""
        if _alive(self.process):
            os.kill(self.process.pid, signal.SIGKILL)
            self.process.wait(timeout=10)

    def restart(self) -> None:
        self.kill()
        self.start()

    def freeze(self) -> None:
        os.kill(self.process.pid, signal.SIGSTOP)

    def thaw(self) -> None:
        os.kill(self.process.pid, signal.SIGCONT)

    def close(self) -> None:
        if _alive(self.process):
            self.thaw()
            self.kill()


def _pg_bin(name: str) -> str:
    found = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    if not found:
        raise RuntimeError(f"no PostgreSQL {name} under /usr/lib/postgresql/*/bin")
    return found[-1]


class PostgresServer:
    """A throw-away cluster (trust authentication) on a free port, run as the ``postgres`` user when the
    tests run as root (``initdb`` refuses root)."""

    def __init__(self):
        self.directory = Path(tempfile.mkdtemp(prefix="tethernet-faults-pg-"))
        self.data = self.directory / "data"
        self.port = free_port()
        self.process: subprocess.Popen | None = None
        self.user = None
        if os.geteuid() == 0:
            self.user = "postgres"
            entry = pwd.getpwnam(self.user)
            os.chown(self.directory, entry.pw_uid, entry.pw_gid)
        subprocess.run([_pg_bin("initdb"), "-D", str(self.data), "-U", "postgres", "--auth=trust", "-E", "UTF8"],
                       check=True, capture_output=True, user=self.user)

    @property
    def url(self) -> str:
        return f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/postgres"

    def start(self) -> None:
        self.process = subprocess.Popen(
            [_pg_bin("postgres"), "-D", str(self.data), "-p", str(self.port), "-h", "127.0.0.1", "-k",
             str(self.directory), "-c", "fsync=off", "-c", "max_connections=200"],
            stdout=subprocess.DEVNULL,
            stderr=open(self.directory / "postgres.log", "a"),  # noqa: SIM115 - closed with the process
            start_new_session=True,
            user=self.user,
        )
        wait_until(self._ready, timeout=30, what="postgres to accept connections")

    def _ready(self) -> bool:
        result = subprocess.run([_pg_bin("pg_isready"), "-h", "127.0.0.1", "-p", str(self.port)],
                                capture_output=True)
        return result.returncode == 0

    def stop(self) -> None:
        """Fast shutdown (SIGINT to the postmaster): every session is closed."""
        if _alive(self.process):
            os.kill(self.process.pid, signal.SIGINT)
            self.process.wait(timeout=30)

    def restart(self) -> None:
        self.stop()
        time.sleep(0.5)
        self.start()

    def _family(self) -> list[int]:
        """The postmaster and its children (each backend calls setsid(): it is not in the postmaster's
        process group, so ``killpg`` would miss it)."""
        children = subprocess.run(["pgrep", "-P", str(self.process.pid)], capture_output=True, text=True).stdout
        return [self.process.pid, *(int(pid) for pid in children.split())]

    def freeze(self) -> None:
        """SIGSTOP the postmaster (first: no new backend) and every backend."""
        for pid in self._family():
            os.kill(pid, signal.SIGSTOP)

    def thaw(self) -> None:
        for pid in reversed(self._family()):
            os.kill(pid, signal.SIGCONT)

    def close(self) -> None:
        if _alive(self.process):
            self.thaw()
            os.kill(self.process.pid, signal.SIGQUIT)
            try:
                self.process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                for pid in self._family():
                    os.kill(pid, signal.SIGKILL)
                self.process.wait(timeout=10)
        shutil.rmtree(self.directory, ignore_errors=True)
