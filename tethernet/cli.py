"""The ``tethernet`` command, the composition root: the one place that knows every layer (``sim``, ``app``,
``worker``). Each subcommand lives beside the code it drives and registers itself here.

``run`` is pure simulation (``sim.cli``); the service commands import the service lazily so that
``tethernet run`` starts fast.
"""

from __future__ import annotations

import argparse
import sys

from pydantic import ValidationError

from app import campaign_cli, keys_cli
from app import serve as serve_cli
from app.db import cli as db_cli
from sim import cli as sim_cli
from worker import cli as worker_cli


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tethernet", description="Tethered-net deployment simulation")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    sim_cli.register(subparsers)
    db_cli.register(subparsers)
    worker_cli.register(subparsers)
    serve_cli.register(subparsers)
    campaign_cli.register(subparsers)
    keys_cli.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except ValidationError as error:
        if error.title != "Settings":
            raise
        # The service's settings come from the environment: refused, they are the user's input as well.
        from app.core.config import describe_invalid  # the service's, installed with tethernet[service]

        print(f"error: invalid settings\n{describe_invalid(error)}", file=sys.stderr)
        return sim_cli.EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
