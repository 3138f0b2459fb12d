"""``tethernet campaign``: run a batch study locally on all cores, or through a tethernet server.

    tethernet campaign examples/paper-study.json                  # local, all cores
    tethernet campaign examples/paper-study.json --workers 2 --out results/
    tethernet campaign examples/paper-study.json --server http://localhost:8000

Writes ``results.csv`` (one row per member: varied inputs, every scalar output, status and error) and
``sensitivity.csv`` (SPEC section 8 dependency per material for one-at-a-time designs; standardised
regression coefficients and Spearman rank correlations for sampled designs) into ``--out`` and prints a
summary. A campaign of runs with a target also gets ``capture.json``: the capture probability per
``for_each`` group with its 95 % Wilson interval and member counts, the items of
``GET /v1/campaigns/{id}/capture`` (both modes write the same). The server mode uses the package's client
(:mod:`tethernet_client`), so this module, not ``sim``, owns it; its API key comes from ``--api-key`` or the
environment variable ``TETHERNET_API_KEY``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import time
from pathlib import Path
from typing import Any

EXIT_BAD_INPUT = 2
EXIT_FAILED = 3

POLL_INTERVAL = 1.0
"""Seconds between status requests in server mode."""


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "campaign",
        help="run a batch campaign (grid, one-at-a-time, Monte Carlo, Latin hypercube)",
        description="Run a campaign {name, base, design} locally on all cores or through a server, and write "
        "its results table and sensitivity table as CSV.",
    )
    parser.add_argument("spec", help="campaign JSON file: {\"name\", \"base\": SCENARIO, \"design\": DESIGN}")
    parser.add_argument("--server", metavar="URL", help="submit to this tethernet server instead of running here")
    parser.add_argument("--api-key", metavar="KEY", default=os.environ.get("TETHERNET_API_KEY"),
                        help="API key for --server (default: $TETHERNET_API_KEY)")
    parser.add_argument(
        "--out", metavar="DIR", help="directory for results.csv and sensitivity.csv (default: campaign-NAME)"
    )
    parser.add_argument("--workers", type=int, metavar="N", help="local processes (default: all cores)")
    parser.add_argument("--chunk-size", type=int, metavar="M", help="members per local task (default: automatic)")
    parser.add_argument(
        "--member-time-limit", type=float, metavar="SECONDS",
        help="local runs: wall time after which a member is stopped and recorded as failed, as the service's "
        "TETHERNET_TASK_SOFT_TIME_LIMIT does for its workers (default: none)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(handler=campaign_command)


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-") or "campaign"


def campaign_command(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from sim.campaign.designs import CampaignError, field_location, load_spec
    from sim.errors import validation_message
    from sim.json_file import read_json_file

    err = sys.stderr
    try:
        raw = read_json_file(args.spec)
        spec = load_spec(raw)
    except OSError as error:
        print(f"error: cannot read {args.spec}: {error}", file=err)
        return EXIT_BAD_INPUT
    except ValidationError as error:
        for item in error.errors():
            field = ".".join(str(p) for p in field_location(item["loc"])) or "campaign"
            print(f"error: {field}: {validation_message(item)}", file=err)
        return EXIT_BAD_INPUT
    except ValueError as error:  # not a JSON document (sim.json_file says why)
        print(f"error: {error}", file=err)
        return EXIT_BAD_INPUT
    if args.workers is not None and args.workers < 1:
        print("error: --workers: must be at least 1", file=err)
        return EXIT_BAD_INPUT
    if args.member_time_limit is not None:
        if args.server:
            print("error: --member-time-limit: applies to local runs; a server stops members at its own "
                  "TETHERNET_TASK_SOFT_TIME_LIMIT", file=err)
            return EXIT_BAD_INPUT
        if not args.member_time_limit > 0:
            print("error: --member-time-limit: must be a number of seconds above 0", file=err)
            return EXIT_BAD_INPUT
    out = Path(args.out or f"campaign-{_slug(spec.name)}")
    try:
        if args.server:
            summary = _run_remote(args.server, raw, out, quiet=args.quiet, api_key=args.api_key)
        else:
            summary = _run_here(spec, out, args.workers, args.chunk_size, quiet=args.quiet,
                                member_time_limit=args.member_time_limit)
    except CampaignError as error:
        print(f"error: {error}", file=err)
        return EXIT_BAD_INPUT
    except RemoteError as error:
        print(f"error: {error}", file=err)
        return EXIT_BAD_INPUT if error.status and 400 <= error.status < 500 else EXIT_FAILED
    _print_summary(summary)
    return 0 if summary["succeeded"] > 0 or summary["members"] == 0 else EXIT_FAILED


# ---------------------------------------------------------------------------------------------- local mode


def _progress_bar(quiet: bool):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[failed]} failed"),
        TimeRemainingColumn(),
        disable=quiet,
        transient=False,
    )


def _write_capture(out: Path, items: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``capture.json`` if some member ran with a target; the items to print (none without a target)."""
    if not any(item["counted"] for item in items):
        return []
    (out / "capture.json").write_text(json.dumps({"items": items}, indent=2) + "\n", encoding="utf-8")
    return items


def _run_here(spec, out: Path, workers: int | None, chunk_size: int | None, quiet: bool,
              member_time_limit: float | None = None) -> dict[str, Any]:
    from sim.campaign.capture import capture_summary
    from sim.campaign.local import run_local
    from sim.campaign.results import write_csv
    from sim.campaign.sensitivity import sensitivity_table
    from sim.cores import usable_cores

    members = spec.expand()  # size and every member checked before anything runs
    workers = workers or usable_cores()
    with _progress_bar(quiet) as bar:
        task = bar.add_task(spec.name, total=len(members), failed=0)

        def progress(done: int, total: int, failed: int) -> None:
            bar.update(task, completed=done, failed=failed)

        run = run_local(spec, workers=workers, chunk_size=chunk_size, progress=progress, members=members,
                        member_time_limit=member_time_limit)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(str(out / "results.csv"), run.rows, run.columns)
    table = sensitivity_table(spec, run.rows)
    write_csv(str(out / "sensitivity.csv"), table)
    capture = _write_capture(out, capture_summary(members, run.rows))
    return {
        "name": spec.name,
        "kind": spec.design.kind,
        "where": f"local, {workers} worker process(es), {run.chunk_size} member(s) per chunk",
        "members": len(run.rows),
        "succeeded": run.succeeded,
        "failed": run.failed,
        "wall_time": run.wall_time,
        "out": out,
        "sensitivity": table,
        "capture": capture,
        "errors": [(r["member"], r["error"]) for r in run.rows if r["status"] == "failed"],
    }


# --------------------------------------------------------------------------------------------- server mode


class RemoteError(RuntimeError):
    def __init__(self, message: str, status: int | None = None):
        super().__init__(message)
        self.status = status


def _run_remote(server: str, raw: dict[str, Any], out: Path, quiet: bool, api_key: str | None = None) -> dict[str, Any]:
    import httpx

    from tethernet_client import ApiError, Client

    base = server.rstrip("/")
    started = time.perf_counter()
    try:
        with Client(base, api_key=api_key) as tn, _progress_bar(quiet) as bar:
            submitted = tn.submit_campaign(raw)
            task = bar.add_task(f"{raw.get('name', 'campaign')} ({submitted.id})", total=submitted.members, failed=0)

            def progress(state) -> None:
                counts = state.counts
                bar.update(task, total=state.members, completed=counts.succeeded + counts.failed + counts.cancelled,
                           failed=counts.failed)

            state = tn.wait_campaign(submitted.id, interval=POLL_INTERVAL, progress=progress)
            out.mkdir(parents=True, exist_ok=True)
            (out / "results.csv").write_bytes(tn.campaign_results_csv(submitted.id))
            (out / "sensitivity.csv").write_bytes(tn.sensitivity_csv(submitted.id))
            sensitivity = tn.sensitivity(submitted.id)
            capture = _write_capture(out, tn.campaign_capture(submitted.id)["items"])
            rows = tn.campaign_rows(submitted.id)
    except ApiError as error:
        raise RemoteError(str(error), status=error.status) from None
    except httpx.TransportError as error:
        raise RemoteError(f"{base}: cannot reach the server: {error}") from None
    return {
        "name": raw.get("name"),
        "kind": raw.get("design", {}).get("kind"),
        "where": f"server {base}, campaign {submitted.id}, status {state.status}",
        "members": state.members,
        "succeeded": state.counts.succeeded,
        "failed": state.counts.failed,
        "wall_time": time.perf_counter() - started,
        "out": out,
        "sensitivity": sensitivity.get("items", []),
        "capture": capture,
        "errors": [(r.get("member"), r.get("error")) for r in rows if r.get("status") == "failed"],
    }


# ----------------------------------------------------------------------------------------------- summary

SUMMARY_OUTPUTS = ("max_area", "deployment_time", "travelling_distance", "effective_period", "captured")
SUMMARY_HEADERS = {
    "max_area": "max area",
    "deployment_time": "deploy time",
    "travelling_distance": "distance",
    "effective_period": "eff. period",
    "captured": "captured",
}


SUMMARY_WIDTH = 200
"""Columns of the printed summary when the output is not a terminal [-]."""


def _print_summary(summary: dict[str, Any]) -> None:
    from rich.console import Console
    from rich.table import Table

    from sim.campaign.sensitivity import TABLE_FIELDS

    # Piped or redirected, rich would fold the tables to 80 columns and cut numbers ("100…"): print them whole.
    console = Console()
    if not console.is_terminal:
        console = Console(width=SUMMARY_WIDTH)
    rate = summary["members"] / summary["wall_time"] if summary["wall_time"] > 0 else float("nan")
    console.print(
        f"[bold]{summary['name']}[/bold] ({summary['kind']}): {summary['members']} members, "
        f"{summary['succeeded']} succeeded, {summary['failed']} failed in {summary['wall_time']:.1f} s "
        f"({rate:.2f} members/s; {summary['where']})"
    )
    for member, error in summary["errors"][:5]:
        console.print(f"  member {member} failed: {error}")
    if len(summary["errors"]) > 5:
        console.print(f"  ... and {len(summary['errors']) - 5} more failures (see results.csv)")
    rows = [r for r in summary["sensitivity"] if r.get("output") in SUMMARY_OUTPUTS]
    outputs = [o for o in SUMMARY_OUTPUTS if any(r["output"] == o for r in rows)]  # captured: runs with a target
    if rows:
        # The server's rows carry every field of the table (None where unused): the design decides the method.
        oat = summary["kind"] == "one_at_a_time"
        title = "dependency D = (dO/O1)/(dI/I1) between the sweep's ends, %" if oat else (
            "standardised regression coefficient (Spearman rank correlation)"
        )
        group_paths = list(dict.fromkeys(k for r in rows for k in r if k not in TABLE_FIELDS))
        table = Table(title=title)
        table.add_column("material", no_wrap=True)
        for path in group_paths:
            table.add_column(path, no_wrap=True)
        table.add_column("input", no_wrap=True)
        for output in outputs:
            table.add_column(SUMMARY_HEADERS[output], justify="right")
        cells: dict[tuple, dict[str, str]] = {}
        for r in rows:
            key = (str(r.get("material")), *(str(r.get(path, "")) for path in group_paths), r["input"])
            if oat:
                text = "-" if r["dependency"] is None else f"{100 * r['dependency']:+.2f}"
            else:
                src = "-" if r.get("src") is None else f"{r['src']:+.3f}"
                rho = "-" if r.get("spearman") is None else f"{r['spearman']:+.3f}"
                text = f"{src} ({rho})"
            cells.setdefault(key, {})[r["output"]] = text
        for key, values in cells.items():
            table.add_row(*key, *(values.get(o, "") for o in outputs))
        console.print(table)
    if summary["capture"]:
        table = Table(title="capture probability per group (k of n, 95 % Wilson interval)")
        for name in ("group", "members", "n", "k", "probability", "95 % interval", "undecided", "confirmed",
                     "not counted"):
            table.add_column(name, justify="left" if name == "group" else "right", no_wrap=name == "group")
        for item in summary["capture"]:
            group = ", ".join(f"{k} = {v}" for k, v in item["group"].items()) or "all members"
            p, interval = item["probability"], item["interval"]
            table.add_row(group, str(item["members"]), str(item["counted"]), str(item["captured"]),
                          "-" if p is None else f"{100 * p:.1f} %",
                          "-" if interval is None else f"{100 * interval[0]:.1f} - {100 * interval[1]:.1f} %",
                          str(item.get("undecided", 0)), str(item.get("confirmed", 0)), str(item["not_counted"]))
        console.print(table)
        unconfirmed = sum(item["counted"] - item.get("confirmed", 0) for item in summary["capture"])
        if unconfirmed:
            console.print("confirmed: of n, outcomes every run of the member's accuracy guarantee reached; "
                          f"{unconfirmed} rest on one run or on runs that disagreed "
                          "(metrics.capture_outcome_confirmed)")
        if any(item.get("undecided") for item in summary["capture"]):
            console.print("undecided: not decided by numerics.t_end, counted as not captured (the probability is "
                          "that of a capture by t_end); raise numerics.t_end to decide them")
    written = ["results.csv", "sensitivity.csv", *(["capture.json"] if summary["capture"] else [])]
    console.print(f"wrote {', '.join(str(summary['out'] / name) for name in written)}")
