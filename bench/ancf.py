"""Speed of the ANCF engine beside the mass-spring engine, measured in the same process.

For each engine: wall time of one default deployment (the paper's baseline, stopped after the first
expansion, as a user gets it) and the time per integration step, medians of ``repeats`` runs after a
short warm-up run that compiles the kernels. Also the ANCF Newton statistics (iterations and
factorisations per step) and the ratio ANCF / mass-spring. Targets (issue 3): under 1 ms per step and
under 10 s per deployment on one core; the paper reports 0.114 s per step for its ANCF net against
7.9 ms for its mass-spring net.

    python -m bench.ancf              # JSON of the timings
    python -m bench.ancf --repeats 1  # one deployment per engine (the ANCF one takes tens of seconds)
    python -m bench.ancf --sweep      # also the agreement table over the paper's sweeps
"""

from __future__ import annotations

import json
import statistics
import sys
import time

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
    report = timings(repeats)
    if "--sweep" in argv:
        report["sweep"] = sweep()
    return report


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:]), indent=2))
