"""Shared fixtures. Scenarios are built from the public dotted-path contract."""

import asyncio
import concurrent.futures
import os
import time

import pytest

from sim import Scenario

# The test client's requests name the host "testserver"; the API answers only the hosts it is told to.
os.environ.setdefault("TETHERNET_ALLOWED_HOSTS", "localhost,127.0.0.1,testserver")

FREE_SPACE = {
    "perturbations.gravity": False,
    "perturbations.drag": False,
    "perturbations.srp": False,
}
"""No external force at all: the net alone."""


def pytest_sessionstart(session):
    """Before any test process starts (in pytest-xdist's controller, or the only process): compile every
    engine's kernels into numba's cache, or load them from it (seconds), one process per engine at once.
    On a fresh clone every test process, and the first worker of each service stack, compiled the same
    kernels at the same time otherwise: the fixture setups of the campaign and capture API tests took 172
    and 174 s on a cold cache, 13 and 17 s on a warm one. A warm-up that fails only costs that time again
    (each process then compiles what it uses), so it is reported, not raised. The warm-worker test keeps a
    cache of its own (empty), as a new worker has."""
    if hasattr(session.config, "workerinput"):  # an xdist worker: the controller has done it
        return
    from sim.warmup import compile_in_processes

    started = time.perf_counter()
    failed = compile_in_processes()
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line(f"kernels compiled or loaded from numba's cache in {time.perf_counter() - started:.0f} s"
                            + (f"; the warm-up of {', '.join(failed)} failed" if failed else ""))


@pytest.fixture(scope="session")
def baseline() -> Scenario:
    return Scenario()


@pytest.fixture
def lane_groups_of_four(monkeypatch):
    """Groups of four compatible mass-spring scenarios run in lanes, which are off by default
    (``sim.massspring.batch.MIN_GROUP``): the lane tests are built on groups of four, which cost what eight
    do in the lanes but half the scalar runs they are compared with."""
    from sim.engines import get_engine

    monkeypatch.setattr(get_engine("mass_spring"), "min_batch", 4)


@pytest.fixture
def recorded_runs(monkeypatch) -> list:
    """Every run ``sim.simulate`` makes from here on (the result, its companion, refinements), in order:
    ``sim.driver.run`` as ``sim.simulation`` calls it, recording each result."""
    import importlib

    module = importlib.import_module("sim.simulation")
    runs = []
    original = module.run

    def recording(scenario, make_stepper, progress=None):
        result = original(scenario, make_stepper, progress)
        runs.append(result)
        return result

    monkeypatch.setattr(module, "run", recording)
    return runs


@pytest.fixture
def damping_blind_step(monkeypatch):
    """The step rule of before (stability from stiffness and masses only), so that a strongly damped net
    shares the others' lanes and blows up in them, as no valid scenario does any more."""
    from sim.massspring import engine

    undamped = engine.stable_step_factor
    monkeypatch.setattr(engine, "stable_step_factor", lambda integrator, zeta_top: undamped(integrator, 0.0))


def run_coroutine(coroutine):
    """``asyncio.run`` in a thread of its own: the browser tests' Playwright leaves an event loop running in
    the main thread, where ``asyncio.run`` refuses to start."""
    with concurrent.futures.ThreadPoolExecutor(1) as thread:
        return thread.submit(asyncio.run, coroutine).result()


FAULT_MODULES = {"test_faults", "test_end_to_end", "test_delivery", "test_pool", "test_campaign_api"}
"""Service modules that kill, freeze or restart processes, or wait out a worker's time limit: one group of
their own, beside the other service tests."""


SERVER_FIXTURES = {"postgres_url", "fresh_postgres_url", "redis_url"}
"""Fixtures of ``tests/service/conftest.py`` that connect to the shared PostgreSQL or Redis server."""


def _needs_servers(item) -> bool:
    """Whether a collected test reaches a shared server: through one of ``SERVER_FIXTURES``, or as the
    ``postgresql`` case of a fixture parametrised over the databases."""
    parameters = getattr(getattr(item, "callspec", None), "params", {})
    return bool(SERVER_FIXTURES & set(getattr(item, "fixturenames", ()))) or "postgresql" in parameters.values()


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``--dist loadgroup``, three processes on two cores): the tests that start servers,
    workers or a browser run in three groups, each one test after another on one process, as they were
    written to (each stack on its own ports, database and queue): the browser's, the fault tests' and the
    other service tests'. Every other module runs whole on whichever process is free, so that its module
    fixtures are computed once."""
    unmarked = [item.nodeid for item in items if _needs_servers(item) and not item.get_closest_marker("integration")]
    if unmarked:
        raise pytest.UsageError(
            "tests that need PostgreSQL or Redis must be marked integration (make test-fast runs the others, "
            "with no servers): " + ", ".join(unmarked)
        )
    for item in items:
        module = item.module.__name__
        if item.get_closest_marker("browser"):
            group = "browser"
        elif item.get_closest_marker("integration"):
            group = "service-faults" if module.rsplit(".", 1)[-1] in FAULT_MODULES else "services"
        else:
            group = module
        item.add_marker(pytest.mark.xdist_group(group))
