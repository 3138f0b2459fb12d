"""Shared fixtures. Scenarios are built from the public dotted-path contract."""

import asyncio
import concurrent.futures
import os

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


@pytest.fixture(scope="session")
def baseline() -> Scenario:
    return Scenario()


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


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``--dist loadgroup``): the tests that start servers, workers or a browser run one
    after the other on one process, as they were written to (shared ports, fault timings); every other module
    runs whole on whichever process is free, so that its module fixtures are computed once."""
    for item in items:
        if item.get_closest_marker("integration") or item.get_closest_marker("browser"):
            group = "services"
        else:
            group = item.module.__name__
        item.add_marker(pytest.mark.xdist_group(group))
