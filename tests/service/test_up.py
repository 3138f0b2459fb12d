"""``tethernet up`` (what ``make run`` starts): its worker runs a process per core; stopping it stops its worker,
on SIGTERM as on Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import httpx
import pytest

from sim.cores import usable_cores
from tests.service.stack import ROOT, free_port, wait_until

pytestmark = pytest.mark.integration


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as stat:  # a zombie has ended; only its parent has not reaped it yet
        return stat.read().rsplit(")", 1)[1].split()[0] != "Z"


def _live_workers(port: int) -> dict[str, int] | None:
    workers = httpx.get(f"http://127.0.0.1:{port}/v1/health", timeout=5).json()["workers"]
    return {"live": workers["live"], "processes": workers.get("processes")} if workers["live"] else None


@pytest.mark.parametrize("stop_signal", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_stopping_up_stops_its_worker(tmp_path, stop_signal):
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("TETHERNET_")}
    env.update(TETHERNET_DATA_DIR=str(tmp_path), TETHERNET_QUEUE=f"up-{port}")
    up = subprocess.Popen(
        [sys.executable, "-m", "tethernet", "up", "--port", str(port), "--log-level", "warning"],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, start_new_session=True,
    )
    worker_pid = None
    try:
        for line in up.stdout:
            if "worker pid" in line:
                worker_pid = int(line.split("worker pid", 1)[1].split(";")[0])
                break
        assert worker_pid is not None, "tethernet up never said its worker's pid"

        def answers():
            try:
                return httpx.get(f"http://127.0.0.1:{port}/v1/health", timeout=2).status_code
            except httpx.HTTPError:
                return None

        wait_until(answers, 60, what="the API to answer")
        assert _alive(worker_pid)
        if stop_signal == signal.SIGTERM:
            # make run's worker runs a job per core, as `tethernet campaign` does locally (it ran one).
            workers = wait_until(lambda: _live_workers(port), 120, what="the worker to beat its heartbeat")
            assert workers == {"live": 1, "processes": usable_cores()}
        up.send_signal(stop_signal)
        up.wait(timeout=40)
        deadline = time.monotonic() + 10
        while _alive(worker_pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(worker_pid), f"the worker (pid {worker_pid}) outlived tethernet up"
    finally:
        for pid in (up.pid, worker_pid):
            if pid is not None and _alive(pid):
                os.kill(pid, signal.SIGKILL)
        up.wait(timeout=10)


@pytest.mark.parametrize(
    ("command", "environment", "message"),
    [
        ("serve", {"TETHERNET_AUTH": "required", "TETHERNET_ADMIN_KEY": "short"},
         "TETHERNET_ADMIN_KEY: should have at least 20 characters"),
        ("worker", {"TETHERNET_WORKER_CONCURRENCY": "abc"},
         "TETHERNET_WORKER_CONCURRENCY: Input should be a valid integer"),
        ("up", {"TETHERNET_WORKER_CONCURRENCY": "100"},
         "TETHERNET_WORKER_CONCURRENCY: Input should be less than or equal to 64; allowed: 1 to 64"),
    ],
)
def test_an_invalid_setting_is_named_without_a_traceback(tmp_path, command, environment, message):
    """Settings are read from the environment: a refused one is the user's input, told like a bad scenario
    (exit 2, the variable and its allowed range), not a pydantic traceback; a key's value is not echoed."""
    env = {**os.environ, "TETHERNET_DATA_DIR": str(tmp_path), **environment}
    done = subprocess.run([sys.executable, "-m", "tethernet", command, "--port", str(free_port())]
                          if command != "worker" else [sys.executable, "-m", "tethernet", command],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert message in done.stderr and "Traceback" not in done.stderr
    assert "short" not in done.stderr.replace("should", "")
