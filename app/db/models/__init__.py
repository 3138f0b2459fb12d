"""The schema, a supported interface: dashboards may read these tables directly. One module per table group,
each importing only the declarative base (:mod:`app.db.base`), the shared column types
(:mod:`app.db.models.columns`), the status values (:mod:`app.db.statuses`; import them from there) and the
tables it references:

- :mod:`~app.db.models.simulations`: ``simulations`` and ``simulation_outputs``;
- :mod:`~app.db.models.campaigns`: ``campaigns`` (its members are ``simulations`` rows);
- :mod:`~app.db.models.delivery`: ``workers`` and ``idempotency_keys``;
- :mod:`~app.db.models.keys`: ``api_keys``.

Importing this package registers every table on ``Base.metadata`` (what Alembic compares against) and
re-exports the models, so callers write ``from app.db.models import Simulation, Campaign``.
"""

from app.db.models.campaigns import Campaign
from app.db.models.columns import UTCDateTime, new_id, utcnow
from app.db.models.delivery import IdempotencyKey, WorkerRow
from app.db.models.keys import ApiKey
from app.db.models.simulations import METRIC_COLUMNS, Simulation, SimulationOutput

__all__ = [
    "METRIC_COLUMNS",
    "ApiKey",
    "Campaign",
    "IdempotencyKey",
    "Simulation",
    "SimulationOutput",
    "UTCDateTime",
    "WorkerRow",
    "new_id",
    "utcnow",
]
