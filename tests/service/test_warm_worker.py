"""Warm workers: a worker started with an empty numba cache compiles every kernel before it takes a job and
then says ``worker ready``; the first job it runs is not charged the compile (its stored run time is a
fraction of the warm-up's), and the Docker image ships the compiled cache for its unprivileged user."""

from __future__ import annotations

import json
import re

import pytest

from tests.service.stack import BASELINE, ROOT, Stack, wait_until
from worker.cli import READY_LINE

pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.timeout(600)]


def test_a_fresh_worker_compiles_before_its_first_job(tmp_path):
    stack = Stack(tmp_path / "data")
    (tmp_path / "data").mkdir()
    stack.env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba-cache")  # empty: everything is compiled
    try:
        stack.cli("db", "upgrade")
        stack.start_api()
        stack._start("w1", "worker", "--name", "w1@%h", "--concurrency", "1")
        ready = wait_until(lambda: re.search(rf"{READY_LINE}: .* in ([0-9.]+) s", stack.log("w1")), timeout=480,
                           interval=0.5, what="the worker to report ready")
        warm_up_seconds = float(ready.group(1))
        assert warm_up_seconds > 1.0  # compiled, not loaded: the cache was empty
        simulation_id = stack.submit(json.loads(BASELINE.read_text()))
        body = stack.wait_status(simulation_id, ("succeeded", "failed"), timeout=120)
        assert body["status"] == "succeeded"
        # The run time shown is the run's: nothing was left to compile (a cold run costs the warm-up's time).
        assert body["stats"]["wall_time"] < warm_up_seconds / 4
        log = stack.log("w1")
        assert log.index(READY_LINE) < log.index(f"simulation {simulation_id} started")
        # While it compiles, the worker has said why a first job waits (a fresh machine: minutes, silent before).
        assert log.index("compiling or loading the engines' kernels before taking jobs") < log.index(READY_LINE)
    finally:
        stack.close()


def test_the_image_ships_the_kernel_cache_for_its_user():
    dockerfile = (ROOT / "Dockerfile").read_text()
    cache = re.search(r"ENV NUMBA_CACHE_DIR=(\S+)", dockerfile)
    assert cache, "the image sets NUMBA_CACHE_DIR for build and run time"
    build = dockerfile[cache.end():dockerfile.index("USER tethernet")]
    assert "python -m sim.warmup" in build and 'chmod -R a+rX "$NUMBA_CACHE_DIR"' in build
    assert "cd / &&" in build  # the installed package is warmed up, not the copied sources
