"""Alembic environment and versions: the only way the schema is made or changed."""
