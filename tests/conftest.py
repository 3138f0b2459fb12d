"""Shared fixtures. Scenarios are built from the public dotted-path contract."""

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
