"""Speed of the ANCF engine beside the mass-spring engine, measured in the same process.

For each engine: wall time of one default deployment (the paper's baseline, stopped after the first
expansion, as a user gets it) and the time per integration step, medians of ``repeats`` runs after a
short warm-up run that compiles the kernels. Also the ANCF Newton statistics (iterations and
factorisations per step) and the ratio ANCF / mass-spring. Targets (issue 3): under 1 ms per step and
under 10 s per deployment on one core; the paper reports 0.114 s per step for its ANCF net against
7.9 ms for its mass-spring net.

The ANCF engine is also compared with an older revision of ``sim/`` (``--baseline REV``, default
:data:`BASELINE_REVISION`, the code before the second round of issue 13's ANCF work), exported with
``git archive`` and run in a fresh process alternately with the current tree (``_ancf_run.py``), so that both see
the same machine load: ``ancf_against_baseline`` holds the medians of both, their ratios (new / old: wall
and CPU time per step, Newton iterations and factorisations per step), the metrics' relative differences and
the machine's 1-minute load average before and after. Issue 13's aim: at most 0.7 ms per step and 15 s per
deployment, the metrics within 0.1 %.

    python -m bench.ancf              # JSON of the timings
    python -m bench.ancf --repeats 1  # one deployment per engine (the ANCF one takes tens of seconds)
    python -m bench.ancf --t-end 0.2  # the ANCF comparison on a shortened run (no early stop), seconds each
    python -m bench.ancf --baseline REV  # compare with another revision (--baseline none: skip)
    python -m bench.ancf --baseline-only  # the full-run comparison alone, without the in-process timings
    python -m bench.ancf --sweep      # also the agreement table over the paper's sweeps
"""

from __future__ import annotations

import json
import statistics
import sys
import time

from bench._revision import alternate
from sim.ancf.engine import AncfStepper
from sim.driver import run
from sim.massspring.engine import MassSpringStepper
from sim.scenario import Scenario

PAPER_STEP_TIME = {"ancf": 0.114, "mass_spring": 7.9e-3}
"""Seconds per step the paper reports for the default net [s]."""

SWEEPS = [
    {}, {"bullets.speed": 19.0}, {"bullets.speed": 28.0}, {"bullets.shooting_angle": 35.0},
    {"bullets.shooting_angle": 70.0}, {"bullets.mass": 0.4}, {"bullets.mass": 2.2},
]
"""Both ends and the middle of the paper's sweeps of speed, angle and bullet mass (baseline: 10 m/s,
55 deg, 1 kg)."""

METRICS = ("max_area", "deployment_time", "travelling_distance", "effective_period")


def _deploy(engine: str, overrides: dict | None = None):
    holder = {}
    factory = AncfStepper if engine == "ancf" else MassSpringStepper

    def make(scenario, environment):
        holder["stepper"] = factory(scenario, environment)
        return holder["stepper"]

    scenario = Scenario(engine=engine).with_overrides(overrides or {})
    started = time.perf_counter()
    result = run(scenario, make)
    return time.perf_counter() - started, result, holder["stepper"]


def timings(repeats: int = 3) -> dict:
    report: dict = {}
    for engine in ("mass_spring", "ancf"):
        _deploy(engine, {"numerics.t_end": 0.01})  # compile
        walls, steps, stats = [], 0, {}
        for _ in range(repeats):
            wall, result, stepper = _deploy(engine)
            walls.append(wall)
            steps = result.stats.steps
            stats = getattr(stepper, "statistics", {})
        wall = statistics.median(walls)
        entry = {
            "deployment_wall_time_s": wall,
            "deployment_wall_times_s": walls,
            "steps": steps,
            "time_step_s": result.stats.time_step,
            "simulated_time_s": result.metrics.simulated_time,
            "time_per_step_s": wall / steps,
            "paper_time_per_step_s": PAPER_STEP_TIME[engine],
            "metrics": {name: getattr(result.metrics, name) for name in METRICS},
        }
        if stats:
            entry["newton_iterations_per_step"] = stats["newton_iterations"] / stats["steps"]
            entry["factorisations_per_step"] = stats["factorisations"] / stats["steps"]
            entry["unconverged_steps"] = stats["unconverged_steps"]
            entry["unconverged_step_fraction"] = stats["unconverged_steps"] / stats["steps"]
            entry["energy_balance_error"] = result.metrics.energy_balance_error
        report[engine] = entry
    report["ratio_ancf_to_mass_spring"] = {
        "time_per_step": report["ancf"]["time_per_step_s"] / report["mass_spring"]["time_per_step_s"],
        "deployment": report["ancf"]["deployment_wall_time_s"] / report["mass_spring"]["deployment_wall_time_s"],
    }
    report["targets"] = {
        "ancf_time_per_step_below_1ms": report["ancf"]["time_per_step_s"] < 1e-3,
        "ancf_deployment_below_10s": report["ancf"]["deployment_wall_time_s"] < 10.0,
    }
    return report


BASELINE_REVISION = "9bf5631"
"""The revision of ``sim/`` the ANCF engine is compared with: main before the second round of issue 13's ANCF
work (held points in the Newton matrix, the predicted-update stop); 445faf9 was the code before the first."""



def _summary(runs: list[dict]) -> dict:
    steps = runs[-1]["steps"]
    newton = runs[-1]["newton"]
    wall = statistics.median(r["wall_time_s"] for r in runs)
    cpu = statistics.median(r["cpu_time_s"] for r in runs)
    return {
        "wall_time_s": wall,
        "wall_times_s": [r["wall_time_s"] for r in runs],
        "cpu_time_s": cpu,
        "steps": steps,
        "time_per_step_s": wall / steps,
        "cpu_time_per_step_s": cpu / steps,
        "newton_iterations_per_step": newton["newton_iterations"] / newton["steps"],
        "factorisations_per_step": newton["factorisations"] / newton["steps"],
        "unconverged_steps": newton["unconverged_steps"],
        "metrics": runs[-1]["metrics"],
        "energy_balance_error": runs[-1]["energy_balance_error"],
    }


def against_baseline(revision: str, repeats: int, t_end: float | None = None) -> dict:
    """The current tree's ANCF deployment against ``revision``'s, alternately in fresh processes."""
    overrides = {} if t_end is None else {"numerics.t_end": t_end, "numerics.stop_after_first_expansion": False}
    report, runs = alternate(revision, repeats, "_ancf_run.py", json.dumps(overrides), overrides=overrides)
    if runs is None:
        return report
    old, new = _summary(runs["baseline"]), _summary(runs["current"])
    report["baseline"], report["current"] = old, new
    report["ratio_current_to_baseline"] = {
        name: new[name] / old[name]
        for name in ("time_per_step_s", "cpu_time_per_step_s", "newton_iterations_per_step", "factorisations_per_step")
    }
    report["metric_relative_difference"] = {
        name: new["metrics"][name] / old["metrics"][name] - 1.0 if old["metrics"][name] else None for name in METRICS
    }
    report["targets"] = {
        "time_per_step_at_most_0.7ms": new["time_per_step_s"] <= 0.7e-3,
        "deployment_at_most_15s": t_end is None and new["wall_time_s"] <= 15.0,
        "metrics_within_0.1_percent": all(
            abs(d) <= 1e-3 for d in report["metric_relative_difference"].values() if d is not None
        ),
    }
    return report


def sweep() -> list[dict]:
    """The four metrics of both engines over :data:`SWEEPS`, with ANCF's relative differences [%]."""
    rows = []
    for overrides in SWEEPS:
        row: dict = {"overrides": overrides}
        for engine in ("mass_spring", "ancf"):
            wall, result, _ = _deploy(engine, overrides)
            row[engine] = {name: getattr(result.metrics, name) for name in METRICS} | {"wall_time_s": wall}
        row["difference_percent"] = {
            name: 100.0 * (row["ancf"][name] / row["mass_spring"][name] - 1.0) if row["mass_spring"][name] else None
            for name in METRICS
        }
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> dict:
    argv = [] if argv is None else argv
    repeats = int(argv[argv.index("--repeats") + 1]) if "--repeats" in argv else 3
    t_end = float(argv[argv.index("--t-end") + 1]) if "--t-end" in argv else None
    baseline = argv[argv.index("--baseline") + 1] if "--baseline" in argv else BASELINE_REVISION
    report = {} if t_end is not None or "--baseline-only" in argv else timings(repeats)
    if baseline != "none":
        report["ancf_against_baseline"] = against_baseline(baseline, repeats, t_end)
    if "--sweep" in argv:
        report["sweep"] = sweep()
    return report


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=2))
