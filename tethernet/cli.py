"""The ``tethernet`` command, the composition root: the one place that knows every layer (``sim``, ``app``,
``worker``). Each subcommand lives beside the code it drives and registers itself here.

``run`` is pure simulation (``sim.cli``); the service commands import the service lazily so that
``tethernet run`` starts fast.
"""

from __future__ import annotations

import argparse
import sys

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
    return int(args.handler(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
