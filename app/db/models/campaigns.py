"""The ``campaigns`` table: one row per submitted batch study. Its members are ``simulations`` rows with
``campaign_id`` set (and ``campaign_member``, the member's index in the design's order,
``campaign_sweep``, the swept path of a one-at-a-time member, ``campaign_inputs``, the member's value of
every varied input by dotted path; see :mod:`app.db.models.simulations`).

A campaign is complete when its rows are; ``status`` is kept up to date by the workers after each chunk
and by the API when it is read:

- ``queued``: no member has started;
- ``running``: some members are queued or running;
- ``succeeded``: every member succeeded; ``completed``: every member finished, some failed;
  ``failed``: every member failed;
- ``cancelled``: cancelled by request (members that had not started are ``cancelled``).

A dashboard reading SQL can count a campaign's members by status with
``SELECT status, count(*) FROM simulations WHERE campaign_id = ? GROUP BY status``.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, Float, Index, Integer, String, Text
from sqlalchemy.orm import Mapped, mapped_column

from app.db.base import Base
from app.db.models.columns import UTCDateTime, new_id, utcnow
from app.db.models.simulations import Simulation
from app.db.statuses import CampaignStatus


class Campaign(Base):
    __tablename__ = "campaigns"

    id: Mapped[str] = mapped_column(String(36), primary_key=True, default=new_id)
    name: Mapped[str] = mapped_column(String(200), index=True)
    description: Mapped[str | None] = mapped_column(Text)
    kind: Mapped[str] = mapped_column(
        String(32), index=True, doc="Design kind: grid, one_at_a_time, monte_carlo, latin_hypercube"
    )
    status: Mapped[str] = mapped_column(String(16), index=True, default=CampaignStatus.queued.value)
    spec: Mapped[dict[str, Any]] = mapped_column(JSON, doc="The request {name, base, design}, as validated")
    varied_paths: Mapped[list[str]] = mapped_column(JSON, doc="Dotted paths the design varies, in column order")
    member_count: Mapped[int] = mapped_column(Integer, doc="Members (simulations rows) [-]")
    chunk_size: Mapped[int] = mapped_column(Integer, doc="Members per worker task [-]")
    node_steps: Mapped[float | None] = mapped_column(Float, doc="Total work estimate, sum over members [-]")
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), index=True, default=utcnow)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), doc="When the last member finished")
    cancelled_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    team: Mapped[str | None] = mapped_column(
        String(100), index=True, doc="Team of the API key that submitted it (NULL: submitted to an open service)"
    )


# Members of a campaign in order: the results table's query.
Index(
    "ix_simulations_campaign_id_campaign_member",
    Simulation.campaign_id,
    Simulation.campaign_member,
    unique=True,
)
