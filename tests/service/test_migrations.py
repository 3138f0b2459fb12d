"""Alembic: empty -> head -> empty on SQLite and PostgreSQL, and the models match the migrations."""

from __future__ import annotations

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import create_engine, inspect

from app.db import migrate
from app.db.base import Base
from app.db.models import Simulation
from tests.service.conftest import DATABASES

pytestmark = pytest.mark.integration

TABLES = {"simulations", "simulation_outputs"}


@pytest.fixture(params=DATABASES)
def database_url(request, tmp_path):
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'migrations.sqlite'}"
    return request.getfixturevalue("fresh_postgres_url")


def test_upgrade_to_head_and_downgrade_to_empty(database_url):
    engine = create_engine(database_url)
    try:
        assert not TABLES & set(inspect(engine).get_table_names())
        migrate.upgrade(database_url)
        assert migrate.current(database_url).endswith("(head)")
        inspector = inspect(engine)
        assert TABLES <= set(inspector.get_table_names())
        indexed = {column for index in inspector.get_indexes("simulations") for column in index["column_names"]}
        for column in ("engine", "material", "speed", "shooting_angle", "bullet_mass", "net_side", "status"):
            assert column in indexed
        for column in ("max_area", "deployment_time", "travelling_distance", "effective_period"):
            assert column in indexed

        with engine.connect() as connection:
            differences = compare_metadata(MigrationContext.configure(connection), Base.metadata)
        assert differences == [], "the models and the migrations disagree; add a migration"

        migrate.downgrade(database_url, "base")
        inspector = inspect(engine)
        assert not TABLES & set(inspector.get_table_names())
        assert migrate.current(database_url) == ""
        # And up again: the migrations are repeatable.
        migrate.upgrade(database_url)
        assert Simulation.__tablename__ in inspect(engine).get_table_names()
        migrate.downgrade(database_url, "base")
    finally:
        engine.dispose()
