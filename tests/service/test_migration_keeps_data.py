"""Upgrading a database that holds results keeps them: SQLite's batch table rebuilds must not cascade."""

from __future__ import annotations

import json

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


def test_the_confirmation_column_is_filled_from_the_stored_metrics(database_url):
    """0007 copies ``metrics.capture_outcome_confirmed`` to its new column where the stored metrics say it, and
    leaves None where they do not (results stored before the flag, runs without a target); over several of its
    batches (2,400 more capture rows)."""
    migrate.upgrade(database_url, "0006")
    engine = create_engine(database_url)
    stored = {"s-true": ("captured", {"capture_outcome": "captured", "capture_outcome_confirmed": True}),
              "s-false": ("bounced", {"capture_outcome": "bounced", "capture_outcome_confirmed": False}),
              "s-older": ("passed", {"capture_outcome": "passed"}),
              "s-free": (None, {"capture_outcome": None, "capture_outcome_confirmed": None})}
    stored |= {f"f{i:04d}": ("captured", {"capture_outcome": "captured", "capture_outcome_confirmed": i % 3 == 0})
               for i in range(2400)}
    try:
        with engine.begin() as connection:
            connection.execute(text(
                "INSERT INTO simulations (id, status, progress, created_at, attempts, scenario, engine, material, "
                "knots_per_side, mesh_length, net_side, cable_diameter, bullet_mass, speed, shooting_angle, "
                "t_end, node_steps, metrics, capture_outcome, send_count) VALUES (:id, 'succeeded', 1.0, "
                "CURRENT_TIMESTAMP, 1, '{}', 'mass_spring', 'kevlar', 11, 1.0, 10.0, 0.001, 1.0, 10.0, 55.0, 3.0, "
                "1e6, :metrics, :outcome, 0)"
            ), [{"id": row_id, "metrics": json.dumps(metrics), "outcome": outcome}
                for row_id, (outcome, metrics) in stored.items()])
        migrate.upgrade(database_url)
        with engine.connect() as connection:
            found = dict(connection.execute(text("SELECT id, capture_outcome_confirmed FROM simulations")).all())
        assert {row_id: None if value is None else bool(value) for row_id, value in found.items()} == {
            "s-true": True, "s-false": False, "s-older": None, "s-free": None,
            **{f"f{i:04d}": i % 3 == 0 for i in range(2400)}}
        migrate.downgrade(database_url, "0006")
        with engine.connect() as connection:
            assert connection.execute(text("SELECT count(*) FROM simulations")).scalar_one() == len(stored)
        migrate.downgrade(database_url, "base")
    finally:
        engine.dispose()
