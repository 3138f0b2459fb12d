"""Issue 13's mass-spring figures, this tree beside revision 9bf5631 (before issue 13) in one command.

    python -m bench kernel_speed
    python -m bench.kernel_speed --baseline REV --repeats 5 --batch 1000 --batch-repeats 3 --workers 2

Each measurement runs in fresh processes (``_kernel_speed_run.py``), the baseline tree and this one in
turn (:func:`bench._revision.alternate`): the default deployment on one core (the run's own
``stats.wall_time`` and steps, and the whole ``simulate()`` call with its companion run; each process the
median of 3 calls), and a batch of varied scenarios (``bench.simulation.varied_scenarios``) in
``simulate_batch`` chunks on a pool of ``--workers`` processes. Reports medians (and all values), ratios
current / baseline, the load averages, whether both trees gave the same metrics (a digest), and issue 13's
targets (default deployment <= 60 ms, >= 60 scenarios/s for 1,000 scenarios on 2 processes).

The 1,000-scenario batch takes about a minute per run, so it is repeated ``--batch-repeats`` times (3 by
default, fewer than the 5 of the default deployment); ``TETHERNET_BENCH_KERNEL_BATCH`` and
``TETHERNET_BENCH_KERNEL_BATCH_REPEATS`` set its size and repetitions under ``make bench``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys

from bench._revision import alternate

BASELINE_REVISION = "9bf5631"
"""main when issue 13 (speed, stage two) started."""
TARGET_DEFAULT_S = 0.060
TARGET_SCENARIOS_PER_S = 60.0


def _summary(runs: dict, names: tuple[str, ...]) -> dict:
    out = {}
    for label, values in runs.items():
        out[label] = {f"{name}_median": statistics.median(r[name] for r in values) for name in names}
        out[label].update({f"{name}_all": [float(f"{r[name]:.4g}") for r in values] for name in names})
    out["ratio_current_to_baseline"] = {
        name: out["current"][f"{name}_median"] / out["baseline"][f"{name}_median"] for name in names
    }
    out["same_metrics"] = len({r["digest"] for values in runs.values() for r in values}) == 1
    out["load_average_in_runs"] = [round(r["load_average" if "load_average" in r else "load_average_at_start"], 2)
                                   for values in runs.values() for r in values]
    return out


def default_deployment(revision: str, repeats: int) -> dict:
    report, runs = alternate(revision, repeats, "_kernel_speed_run.py", "default", "3", processes_per_tree=repeats,
                             inner_calls_per_process=3)
    if runs is None:
        return report
    report.update(_summary(runs, ("run_wall_time_s", "run_cpu_time_s", "run_time_per_step_s",
                                  "simulate_call_wall_s", "simulate_call_cpu_s")))
    report["steps"] = runs["current"][0]["steps"]
    report["time_step_s"] = runs["current"][0]["time_step_s"]
    report["target_run_wall_time_s"] = TARGET_DEFAULT_S
    report["target_met"] = report["current"]["run_wall_time_s_median"] <= TARGET_DEFAULT_S
    report["target_met_on_cpu_time"] = report["current"]["run_cpu_time_s_median"] <= TARGET_DEFAULT_S
    return report


def segmented_net(revision: str, repeats: int) -> dict:
    """The default net with 3 springs per cable (``_kernel_speed_run.SEGMENTS``): time per RK4 step. Its
    springs are numbered segment-major since 2026-12-22 (``sim.massspring.model``), which changes the order
    of the cable forces' sums on each node: the metrics differ from the baseline's by that round-off
    (``largest_metric_difference``), not by a bit-identical digest."""
    report, runs = alternate(revision, repeats, "_kernel_speed_run.py", "segmented", "3",
                             processes_per_tree=repeats, inner_calls_per_process=3)
    if runs is None:
        return report
    report.update(_summary(runs, ("run_time_per_step_s", "run_cpu_time_per_step_s")))
    report["steps"] = runs["current"][0]["steps"]
    report["time_step_s"] = runs["current"][0]["time_step_s"]
    baseline, current = runs["baseline"][0]["metrics"], runs["current"][0]["metrics"]
    report["largest_metric_difference"] = max(abs(current[name] - value) / abs(value)
                                              for name, value in baseline.items() if value)
    return report


def batch(revision: str, repeats: int, count: int, workers: int) -> dict:
    report, runs = alternate(revision, repeats, "_kernel_speed_run.py", "batch", str(count), str(workers),
                             scenarios=count, workers=workers, processes_per_tree=repeats)
    if runs is None:
        return report
    report.update(_summary(runs, ("scenarios_per_s", "wall_time_s", "workers_cpu_time_s")))
    report["failed"] = runs["current"][0]["failed"]
    report["target_scenarios_per_s"] = TARGET_SCENARIOS_PER_S
    report["target_met"] = report["current"]["scenarios_per_s_median"] >= TARGET_SCENARIOS_PER_S
    return report


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--baseline", default=BASELINE_REVISION)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch", type=int, default=int(os.environ.get("TETHERNET_BENCH_KERNEL_BATCH", "1000")))
    parser.add_argument("--batch-repeats", type=int,
                        default=int(os.environ.get("TETHERNET_BENCH_KERNEL_BATCH_REPEATS", "3")))
    parser.add_argument("--workers", type=int, default=2)
    arguments = parser.parse_args(argv or [])
    report = {"default_deployment": default_deployment(arguments.baseline, arguments.repeats),
              "segmented_net": segmented_net(arguments.baseline, arguments.repeats)}
    if arguments.batch > 0:
        report["batch"] = batch(arguments.baseline, arguments.batch_repeats, arguments.batch, arguments.workers)
    return report


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=2))
