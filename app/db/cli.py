"""``tethernet db upgrade|downgrade|current``: apply the Alembic migrations to the configured database."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    parser = subparsers.add_parser("db", help="Database migrations (Alembic)")
    actions = parser.add_subparsers(dest="db_command", required=True, metavar="ACTION")
    up = actions.add_parser("upgrade", help="Migrate to a revision (default: head)")
    up.add_argument("revision", nargs="?", default="head")
    down = actions.add_parser("downgrade", help="Migrate back to a revision (default: one step; 'base' = empty)")
    down.add_argument("revision", nargs="?", default="-1")
    actions.add_parser("current", help="Print the database's revision")
    parser.set_defaults(handler=_handle)


def _handle(args: argparse.Namespace) -> int:
    from sqlalchemy.engine import make_url

    from app.core.config import get_settings
    from app.db import migrate

    url = get_settings().resolved_database_url
    shown = make_url(url).render_as_string(hide_password=True)
    if args.db_command == "upgrade":
        migrate.upgrade(url, args.revision)
        print(f"{shown}: at revision {migrate.current(url) or 'base'}")
    elif args.db_command == "downgrade":
        migrate.downgrade(url, args.revision)
        print(f"{shown}: at revision {migrate.current(url) or 'base (empty)'}")
    else:
        print(migrate.current(url) or "(empty database: no revision)")
    return 0
