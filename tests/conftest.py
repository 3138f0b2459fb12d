"""Shared fixtures. Scenarios are built from the public dotted-path contract."""

import pytest

from sim import Scenario

FREE_SPACE = {
    "perturbations.gravity": False,
    "perturbations.drag": False,
    "perturbations.srp": False,
}
"""No external force at all: the net alone."""


@pytest.fixture(scope="session")
def baseline() -> Scenario:
    return Scenario()
