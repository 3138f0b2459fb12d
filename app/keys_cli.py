"""``tethernet keys create|list|revoke``: API keys, on the configured database directly (like
``tethernet db``), so that the first admin key can be made before any key exists.

    tethernet keys create --team orbit-lab            # prints the key, once
    tethernet keys create --team ops --admin --note "CI"
    tethernet keys list [--all]
    tethernet keys revoke 3f9c2a1b7d0e
"""

from __future__ import annotations

import argparse
import sys

EXIT_BAD_INPUT = 2


def register(subparsers) -> None:
    parser = subparsers.add_parser("keys", help="API keys: create, list, revoke (on the database)")
    actions = parser.add_subparsers(dest="keys_command", required=True, metavar="ACTION")
    create = actions.add_parser("create", help="Make a key for a team and print it (shown once)")
    create.add_argument("--team", required=True, help="the team whose work the key sees and submits")
    create.add_argument("--admin", action="store_true", help="the key may also manage keys (/v1/keys)")
    create.add_argument("--note", help="who holds the key, what for (at most 200 characters)")
    listing = actions.add_parser("list", help="List keys (ids, teams, first characters; never the keys)")
    listing.add_argument("--all", action="store_true", help="include revoked keys")
    revoke = actions.add_parser("revoke", help="Revoke a key by its id (it is refused from then on)")
    revoke.add_argument("id")
    parser.set_defaults(handler=_handle)


def _handle(args: argparse.Namespace) -> int:
    from sqlalchemy.exc import OperationalError, ProgrammingError

    from app.core.config import get_settings

    try:
        return _act(args, get_settings().resolved_database_url)
    except (OperationalError, ProgrammingError) as error:
        print(f"error: the database is not reachable or not migrated (run `tethernet db upgrade`): "
              f"{type(error.orig).__name__}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _act(args: argparse.Namespace, url: str) -> int:
    from app.db.session import session_scope
    from app.services import keys

    with session_scope(url) as session:
        if args.keys_command == "create":
            try:
                made = keys.create(session, args.team, admin=args.admin, note=args.note)
            except ValueError as error:
                print(f"error: {error}", file=sys.stderr)
                return EXIT_BAD_INPUT
            kind = "admin key" if made.row.admin else "key"
            print(f"{kind} {made.row.id} for team {made.row.team} (shown once, stored only as a hash):",
                  file=sys.stderr)
            print(made.token)
        elif args.keys_command == "list":
            rows = keys.listing(session, include_revoked=args.all)
            print(f"{'id':<14}{'team':<24}{'admin':<7}{'key':<14}{'created':<27}{'revoked':<27}note")
            for row in rows:
                revoked = row.revoked_at.isoformat(timespec="seconds") if row.revoked_at else "-"
                print(f"{row.id:<14}{row.team:<24}{'yes' if row.admin else 'no':<7}{row.prefix + '...':<14}"
                      f"{row.created_at.isoformat(timespec='seconds'):<27}{revoked:<27}{row.note or ''}")
        else:
            row = keys.revoke(session, args.id)
            if row is None:
                print(f"error: no key {args.id} (see `tethernet keys list`)", file=sys.stderr)
                return EXIT_BAD_INPUT
            print(f"key {row.id} of team {row.team} revoked at {row.revoked_at.isoformat(timespec='seconds')}")
    return 0
