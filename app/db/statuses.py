"""The values of the ``status`` columns, defined once: a simulation's (``simulations.status``) and a
campaign's (``campaigns.status``, which adds ``completed``). Plain Python, no SQL: the API's schemas (shared
with :mod:`tethernet_client`) use the ``*Name`` literal types built from these enums.

Where a status is written to a row, or compared in SQL, the code uses ``.value`` (a plain ``str``)."""

from __future__ import annotations

import enum
from typing import Literal


class SimulationStatus(enum.StrEnum):
    """A simulation's, and a campaign member's, state: ``queued`` -> ``running`` -> one of the finished."""

    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    failed = "failed"
    cancelled = "cancelled"


SIMULATION_FINISHED = (SimulationStatus.succeeded, SimulationStatus.failed, SimulationStatus.cancelled)
"""A simulation in one of these states runs no more."""


class CampaignStatus(enum.StrEnum):
    """A campaign's state, from its members' (``app.db.campaign_status.status_from``; each value's meaning is
    in :mod:`app.db.models.campaigns`): ``completed`` is every member finished, some failed."""

    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    completed = "completed"
    failed = "failed"
    cancelled = "cancelled"


# Literal types of the same values for pydantic models and query parameters (same JSON schema as before:
# an inline enum of strings).
SimulationStatusName = Literal[tuple(status.value for status in SimulationStatus)]  # type: ignore[valid-type]
CampaignStatusName = Literal[tuple(status.value for status in CampaignStatus)]  # type: ignore[valid-type]
