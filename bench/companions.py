"""Speed of ``sim.simulate_batch`` with the accuracy guarantee's companion runs in lanes, against an older
revision of ``sim/`` (companions one by one in the scalar kernel), in one command.

    python -m bench companions                          # against BASELINE_REVISION
    python -m bench.companions --baseline REV --repeats 5 --members 48

Both trees run the same paper-study members in fresh processes, alternately (``_companions_run.py``):
medians and all values of wall time, CPU time and members/s, the ratio current / baseline, the load
average, and whether both trees gave the same metrics and flags (a digest).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys

from bench._revision import alternate

BASELINE_REVISION = "46ae863"
"""main before the companion runs went into lanes."""


def against_baseline(revision: str, repeats: int, members: int) -> dict:
    report, runs = alternate(revision, repeats, "_companions_run.py", str(members), members=members)
    if runs is None:
        return report
    for label, values in runs.items():
        report[label] = {
            "members_per_s_median": statistics.median(r["members_per_s"] for r in values),
            "wall_time_median_s": statistics.median(r["wall_time_s"] for r in values),
            "cpu_time_median_s": statistics.median(r["cpu_time_s"] for r in values),
            "wall_times_s": [round(r["wall_time_s"], 3) for r in values],
            "cpu_times_s": [round(r["cpu_time_s"], 3) for r in values],
            "failed": values[0]["failed"],
            "converged": values[0]["converged"],
        }
    report["members_per_s_ratio"] = (report["current"]["members_per_s_median"]
                                     / report["baseline"]["members_per_s_median"])
    report["cpu_time_ratio"] = report["current"]["cpu_time_median_s"] / report["baseline"]["cpu_time_median_s"]
    digests = {r["digest"] for values in runs.values() for r in values}
    report["same_metrics_and_flags"] = len(digests) == 1
    return report


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--baseline", default=BASELINE_REVISION)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--members", type=int, default=48)
    arguments = parser.parse_args(argv or [])
    return against_baseline(arguments.baseline, arguments.repeats, arguments.members)


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=2))
