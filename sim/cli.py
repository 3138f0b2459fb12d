"""``tethernet run``: simulate one scenario from the command line.

    tethernet run examples/paper-baseline.json --set net.material=zylon --set bullets.speed=12
    tethernet run examples/paper-baseline.json --json > result.json
    tethernet run examples/paper-baseline.json --plot area.png
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from pydantic import ValidationError

from sim.accuracy import METRIC_LIMITS
from sim.errors import ScenarioError, SimulationError, validation_message
from sim.json_file import read_json_file
from sim.result import SimulationResult
from sim.scenario import Scenario

PROGRESS_DELAY = 1.0
"""Wall time [s] after which a progress bar appears."""

EXIT_BAD_INPUT = 2
EXIT_FAILED_RUN = 3


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "run",
        help="simulate one net deployment",
        description="Simulate one net deployment and print its four metrics.",
    )
    parser.add_argument("scenario", nargs="?", help="scenario JSON file (default: the paper's baseline)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="override an input by dotted path, e.g. --set bullets.speed=12 (VALUE is JSON, or a plain string)",
    )
    parser.add_argument("--json", action="store_true", help="print the whole result as JSON on stdout")
    parser.add_argument("--plot", metavar="PNG", help="write a plot of area against time with the metrics marked")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(handler=run_command)


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``["a.b=1", "c=zylon"]`` -> ``{"a.b": 1, "c": "zylon"}``; values are JSON when they parse as JSON."""
    overrides: dict[str, Any] = {}
    for item in items:
        path, sep, raw = item.partition("=")
        if not sep or not path:
            raise ValueError(f"--set {item!r}: expected PATH=VALUE, e.g. bullets.speed=12")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        except RecursionError:
            raise ValueError(f"--set {path.strip()}: the value is nested too deeply to be read as JSON") from None
        overrides[path.strip()] = value
    return overrides


def format_validation_error(error: ValidationError) -> str:
    lines = []
    for item in error.errors():
        field = ".".join(str(part) for part in item["loc"]) or "scenario"
        lines.append(f"{field}: {validation_message(item)}")
    return "\n".join(lines)


def load_scenario(path: str | None, override_items: list[str]) -> Scenario:
    data = read_json_file(path) if path else {}
    scenario = Scenario.model_validate(data)
    overrides = parse_overrides(override_items)
    return scenario.with_overrides(overrides) if overrides else scenario


class _DelayedProgress:
    """A progress bar on stderr that shows itself only once a run has taken longer than PROGRESS_DELAY."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.started = time.perf_counter()
        self.bar = None
        self.task = None

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            if time.perf_counter() - self.started < PROGRESS_DELAY:
                return
            try:
                from rich.progress import BarColumn, Progress, TimeElapsedColumn
            except ImportError:  # the library installed without tethernet[service]: no bar
                self.enabled = False
                return

            self.bar = Progress(
                "simulating", BarColumn(), "{task.percentage:>3.0f}% of t_end", TimeElapsedColumn(),
                transient=True,
            )
            self.bar.start()
            self.task = self.bar.add_task("run", total=1.0)
        self.bar.update(self.task, completed=fraction)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


def metrics_table(result: SimulationResult) -> str:
    m = result.metrics

    def bar(name: str) -> str:
        return error_bar(m, name)

    rows = [
        ("maximum area", f"{m.max_area:.3f}", f"m^2 {bar('max_area')}"),
        ("deployment time", f"{m.deployment_time:.4f}", f"s {bar('deployment_time')}"),
        ("travelling distance", f"{m.travelling_distance:.3f}", f"m {bar('travelling_distance')}"),
        ("effective period", f"{m.effective_period:.4f}", f"s {bar('effective_period')}"),
        ("peak tension", f"{m.peak_tension:.1f}", f"N {bar('peak_tension')}"),
        ("peak strain", f"{m.peak_strain * 100:.3f}", f"% {bar('peak_strain')}"),
        ("cable broken", "yes" if m.cable_broken else "no", ""),
        ("energy balance error", f"{m.energy_balance_error:.2e}", "-"),
        ("converged", "yes" if m.converged else "no", "(within 0.5 % / 1 % of a 4x smaller step"
         + ("; the same capture outcome" if m.capture_outcome is not None else "") + ")"
         if m.converged else "(accuracy not established: see docs/simulation.md, or set numerics.verify)"),
        ("effective period complete", "yes" if m.effective_period_complete else "no",
         "" if m.effective_period_complete else "(window still open at t_end: a lower bound; raise numerics.t_end)"),
        ("peak found", "yes" if m.peak_found else "no", ""),
    ]
    if m.capture_time is not None or result.scenario.approach.target_distance is not None:
        window = {True: "inside", False: "outside", None: "undecided, window cut by t_end:"}[m.capture_in_window]
        when = "not reached" if m.capture_time is None else f"{m.capture_time:.4f} s ({window} the effective period)"
        rows.append(("reaches the target", when, ""))
    if m.capture_outcome is not None:
        rows += capture_rows(m)
    if not m.peak_found:
        rows.append(("warning", "the run ended before the area peaked: raise numerics.t_end", ""))
    unresolved = {name: e for name, e in (m.sampling_error or {}).items() if e > METRIC_LIMITS[name]}
    if unresolved:
        name, e = max(unresolved.items(), key=lambda item: item[1] / METRIC_LIMITS[item[0]])
        rows.append(("warning", f"the samples do not resolve the metrics (the {name.replace('_', ' ')} moves "
                     f"{100 * e:.2g} % read from every other sample): reduce numerics.output_interval", ""))
    width = max(len(r[0]) for r in rows)
    lines = [f"{label:<{width}}  {value:>12} {unit}".rstrip() for label, value, unit in rows]
    lines.append(
        f"({result.stats.engine}, {result.stats.steps} steps of {result.stats.time_step:.3g} s"
        + (f" after {m.step_refinements} halving(s) of the step" if m.step_refinements else "")
        + f", {result.stats.spent_wall_time:.2f} s wall"
        + (f" for {result.stats.runs} runs: the result and the accuracy guarantee's)" if result.stats.runs > 1 else ")")
    )
    return "\n".join(lines)


def error_bar(m, name: str) -> str:
    """numerics.verify: the change of ``name`` on halving the step; else the accuracy guarantee's estimated
    error, against the limit of one of the four metrics (the largest tension and strain and the capture figures
    have none: see sim.accuracy)."""
    error = m.numerical_error or {}
    estimated = m.estimated_error or {}
    if name in error:
        return f"+/- {100 * error[name]:.2f} %"
    if name not in estimated:
        return ""
    if name in METRIC_LIMITS:
        return f"(estimated error {100 * estimated[name]:.2f} % of {100 * METRIC_LIMITS[name]:g} %)"
    return f"(estimated error {100 * estimated[name]:.2f} %, no limit)"


def capture_rows(m) -> list[tuple[str, str, str]]:
    """The capture outcome of a run with a target (sim.capture.outcome), as table rows, each figure with its
    estimated error from the accuracy guarantee's comparisons (or its change on verification)."""
    def number(value, form):
        return "-" if value is None else format(value, form)

    def unit(name, symbol):
        return f"{symbol} {error_bar(m, name)}".strip() if getattr(m, name) is not None else error_bar(m, name)

    confirmation = {True: "(confirmed by the runs compared with it)", False: "(NOT confirmed: a run compared with it "
                    "reached another outcome)"}.get(m.capture_outcome_confirmed, "(not confirmed: no run compared)")
    rows = [("capture", m.capture_outcome, confirmation)]
    if m.captured:
        rows.append(("captured at", number(m.captured_time, ".3f"), unit("captured_time", "s")))
    rows += [
        ("first contact", number(m.first_contact_time, ".4f"), unit("first_contact_time", "s")),
        ("area at first contact", number(m.area_at_first_contact, ".3f"), unit("area_at_first_contact", "m^2")),
        ("contact points (max)", number(m.contact_points_max, "d"), unit("contact_points_max", "")),
        ("peak contact force", number(m.peak_contact_force, ".1f"), unit("peak_contact_force", "N")),
        ("target delta-v", number(m.target_delta_v, ".4f"), unit("target_delta_v", "m/s")),
        ("target final spin", number(m.target_spin_final, ".4f"), unit("target_spin_final", "rad/s")),
    ]
    return rows


def run_command(args: argparse.Namespace) -> int:
    from sim.simulation import simulate

    try:
        scenario = load_scenario(args.scenario, args.overrides)
    except ValidationError as error:
        print(f"error: invalid scenario\n{format_validation_error(error)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (ValueError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT

    progress = _DelayedProgress(enabled=not args.quiet)
    try:
        result = simulate(scenario, progress=progress)
    except ScenarioError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationError as error:
        print(f"error: the run failed: {error}", file=sys.stderr)
        return EXIT_FAILED_RUN
    finally:
        progress.close()

    if args.plot:
        from sim.plot import plot_area

        plot_area(result, args.plot)
    if args.json:
        json.dump(result.to_dict(), sys.stdout)
        sys.stdout.write("\n")
    else:
        print(metrics_table(result))
        if args.plot:
            print(f"plot written to {args.plot}")
    return 0
