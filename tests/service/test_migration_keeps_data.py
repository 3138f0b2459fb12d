"""Upgrading a database that holds results keeps them: SQLite's batch table rebuilds must not cascade."""

from __future__ import annotations

import pytest
from sqlalchemy import create_engine, text

from app.db import migrate
from tests.service.conftest import DATABASES

pytestmark = pytest.mark.integration


@pytest.fixture(params=DATABASES)
def database_url(request, tmp_path):
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'upgrade.sqlite'}"
    return request.getfixturevalue("fresh_postgres_url")


def test_upgrade_from_the_first_revision_keeps_simulations_and_outputs(database_url):
    migrate.upgrade(database_url, "0001")
    engine = create_engine(database_url)
    try:
        with engine.begin() as connection:
            connection.execute(text(
                "INSERT INTO simulations (id, status, progress, created_at, attempts, scenario, engine, material, "
                "knots_per_side, mesh_length, net_side, cable_diameter, bullet_mass, speed, shooting_angle, t_end, "
                "node_steps) VALUES ('s1', 'succeeded', 1.0, CURRENT_TIMESTAMP, 1, '{}', 'mass_spring', 'kevlar', "
                "11, 1.0, 10.0, 0.001, 1.0, 10.0, 55.0, 3.0, 1e6)"
            ))
            connection.execute(
                text(
                    "INSERT INTO simulation_outputs (simulation_id, encoding, sample_count, snapshot_count, "
                    "timeseries, snapshots) VALUES ('s1', 'test', 1, 1, :blob, :blob)"
                ),
                {"blob": b"\x00\x01"},
            )
        migrate.upgrade(database_url)
        with engine.connect() as connection:
            assert connection.execute(text("SELECT count(*) FROM simulations")).scalar_one() == 1
            assert connection.execute(text("SELECT count(*) FROM simulation_outputs")).scalar_one() == 1
            if engine.dialect.name == "sqlite":
                # Foreign keys are enforced again on the migration's connection afterwards, and intact.
                assert connection.execute(text("PRAGMA foreign_key_check")).fetchall() == []
        migrate.downgrade(database_url, "base")
    finally:
        engine.dispose()
