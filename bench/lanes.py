"""Speed of the mass-spring lanes (``sim.massspring.batch.run_lanes``, what ``simulate_batch`` runs for a
group) against an older revision of ``sim/``, in one command.

    python -m bench lanes                              # against BASELINE_REVISION, 5 repeats
    python -m bench.lanes --baseline REV --repeats 7 --members 24 --t-end 0.4

Both trees run the same group of varied members in fresh processes, alternately (``_lanes_run.py``):
medians and all values of wall and CPU time [s], their ratio current / baseline, the load average, and
whether both trees computed the same samples and metrics (a digest of each run's numbers).
"""

from __future__ import annotations

import json
import statistics
import sys

from bench._revision import alternate

BASELINE_REVISION = "6326a91"
"""main before the lanes shared the scalar force functions (issue 12's split of ``batch.py``)."""



def against_baseline(revision: str, repeats: int, members: int, t_end: float) -> dict:
    report, runs = alternate(revision, repeats, "_lanes_run.py", str(members), str(t_end), members=members,
                             t_end_s=t_end)
    if runs is None:
        return report
    for label, values in runs.items():
        report[label] = {
            "wall_time_median_s": statistics.median(r["wall_time_s"] for r in values),
            "cpu_time_median_s": statistics.median(r["cpu_time_s"] for r in values),
            "wall_times_s": [round(r["wall_time_s"], 4) for r in values],
            "cpu_times_s": [round(r["cpu_time_s"], 4) for r in values],
            "lane_steps": values[-1]["lane_steps"],
            "scalar_cpu_time_per_step_median_s": statistics.median(r["scalar_cpu_time_per_step_s"] for r in values),
        }
    ratios = ("wall_time_median_s", "cpu_time_median_s", "scalar_cpu_time_per_step_median_s")
    report["ratio_current_to_baseline"] = {name: report["current"][name] / report["baseline"][name] for name in ratios}
    report["same_numbers"] = len({r["digest"] for group in runs.values() for r in group}) == 1
    return report


def main(argv: list[str] | None = None) -> dict:
    argv = [] if argv is None else argv

    def option(name: str, default):
        return type(default)(argv[argv.index(name) + 1]) if name in argv else default

    return against_baseline(option("--baseline", BASELINE_REVISION), option("--repeats", 5),
                            option("--members", 24), option("--t-end", 0.4))


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=2))
