"""Capture: the baseline net against a stationary sphere of 0.5 m radius on its axis from 1 m to 30 m (the outcome,
first-contact time and area at first contact at each distance), and the speed of a capture run.

    python -m bench capture                       # both, JSON on stdout
    python -m bench.capture --distances 2 4.5 8   # a shorter table
    python -m bench.capture --distances           # the speed alone

Speed: wall time per simulated second of a 3 s capture run (sphere; tumbling cylinder) over that of the
deployment-only run of the same net for 3 s, medians of ``repeats`` (5) runs in the same process, read two
ways: ``simulate`` with its accuracy guarantee (each run with its companion and any refinement: what a user
waits for), and the first run alone (``sim.driver.run``: one integration, no companion), with the steps each
took, so that the ratio splits into runs, steps per simulated second and cost per step.

    python -m bench.capture --baseline REV --rounds 6     # this tree's capture step against REV's

Against a revision: the sphere's and the cylinder's first run alone in fresh processes, REV's ``sim/`` and this
tree's in turn (``bench._revision.alternate``, ``_capture_run.py``), each process the best of 3 runs' CPU time
per step; the ratio is taken per round (the two processes of a round ran under the same load) and its median
reported, with whether both trees ran the same steps and series (a digest). Within one process the ratio to
the deployment-only run could not resolve a 7 % change of the capture step (its own CPU per simulated second
varied 1.3x between rounds, eighteenth session); these rounds did (docs/simulation.md, near list).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from bench._revision import alternate
from sim import Scenario, simulate
from sim.driver import run
from sim.engines import get_engine

DISTANCES = (1, 2, 3, 4, 4.5, 5, 6, 7, 8, 10, 12, 15, 20, 25, 30)
"""Target distances of the table [m]."""

SPHERE = {"shape": "sphere", "radius": 0.5, "mass": 1000.0}
"""A sphere of 0.5 m radius (as large as a mesh: it cannot slip through one), heavy enough to stay put."""

CYLINDER = {"shape": "cylinder", "radius": 0.5, "length": 1.0, "mass": 500.0,
            "angular_velocity": (0.2, 0.1, 0.5), "euler_angles": (0.0, 90.0, 0.0)}
"""A 1 m cylinder (1 m long, 0.5 m radius) lying across the shot and tumbling [rad/s]."""


def capture_scenario(distance: float, target: dict = SPHERE, t_end: float | None = None) -> Scenario:
    """The baseline net shot at ``target`` ``distance`` [m] ahead; by default long enough to decide."""
    return Scenario.model_validate({
        "approach": {"target_distance": distance}, "target": target,
        "numerics": {"t_end": t_end if t_end is not None else min(60.0, distance / 5.0 + 3.0), "snapshot_count": 0},
    })


def distance_table(distances=DISTANCES) -> list[dict]:
    rows = []
    for distance in distances:
        result = simulate(capture_scenario(distance))
        m = result.metrics
        rows.append({
            "distance": distance, "outcome": m.capture_outcome, "captured_time": m.captured_time,
            "first_contact_time": m.first_contact_time, "area_at_first_contact": m.area_at_first_contact,
            "contact_points_max": m.contact_points_max, "peak_contact_force": m.peak_contact_force,
            "target_delta_v": m.target_delta_v, "simulated_time": m.simulated_time,
            "energy_balance_error": m.energy_balance_error, "time_step": result.stats.time_step,
            "converged": m.converged, "capture_outcome_confirmed": m.capture_outcome_confirmed,
        })
    return rows


def speed(repeats: int = 5) -> dict:
    """Wall (and process CPU) time per simulated second of ``simulate`` (each with its accuracy guarantee's
    companion run, as the deployment-only run has one too) and of the first run alone, medians of
    ``repeats``, the runs taken in turn in each round so that the machine's load weighs on them alike (the
    CPU time is the steadier figure on a shared machine)."""
    scenarios = {
        "deployment_only": Scenario().with_overrides({"numerics.t_end": 3.0,
                                                      "numerics.stop_after_first_expansion": False,
                                                      "numerics.snapshot_count": 0}),
        "sphere": capture_scenario(4.5, SPHERE, t_end=3.0),
        "cylinder": capture_scenario(4.5, CYLINDER, t_end=3.0),
    }
    for scenario in scenarios.values():  # compile (with and without a target) outside the timings
        simulate(scenario.with_overrides({"numerics.t_end": 0.01}))
    ways = {"simulate": simulate,
            "single_run": lambda scenario: run(scenario, get_engine(scenario.engine).stepper)}
    walls = {(way, name): [] for way in ways for name in scenarios}
    cpus = {key: [] for key in walls}
    last = {}
    for _ in range(repeats):
        for way, call in ways.items():
            for name, scenario in scenarios.items():
                start, cpu = time.perf_counter(), time.process_time()
                result = call(scenario)
                walls[way, name].append(time.perf_counter() - start)
                cpus[way, name].append(time.process_time() - cpu)
                last[way, name] = result
    out = {"repeats": repeats}
    for way in ways:
        base = _per_simulated_second(walls, cpus, last, way, "deployment_only")
        figures = {"deployment_only": base}
        for name in ("sphere", "cylinder"):
            figures[name] = _per_simulated_second(walls, cpus, last, way, name)
            figures[name]["ratio_to_deployment"] = figures[name]["wall_per_simulated_s"] / base["wall_per_simulated_s"]
            figures[name]["cpu_ratio_to_deployment"] = (figures[name]["cpu_per_simulated_s"]
                                                        / base["cpu_per_simulated_s"])
            figures[name]["steps_ratio_to_deployment"] = (figures[name]["steps_per_simulated_s"]
                                                          / base["steps_per_simulated_s"])
        out[way] = figures
    return out


def _per_simulated_second(walls, cpus, last, way: str, name: str) -> dict:
    result = last[way, name]
    simulated = result.metrics.simulated_time
    return {"wall_per_simulated_s": statistics.median(walls[way, name]) / simulated,
            "cpu_per_simulated_s": statistics.median(cpus[way, name]) / simulated,
            "simulated_s": simulated, "time_step": result.stats.time_step,
            "steps_per_simulated_s": result.stats.steps / simulated,
            "outcome": result.metrics.capture_outcome, "captured_time": result.metrics.captured_time,
            "step_refinements": result.metrics.step_refinements}


def against(revision: str, rounds: int = 6) -> dict:
    """This tree's capture step against ``revision``'s, in ``rounds`` rounds of fresh processes (module docstring)."""
    report, runs = alternate(revision, rounds, "_capture_run.py", "3", processes_per_tree=rounds,
                             runs_per_process=3)
    if runs is None:
        return report
    for name in ("sphere", "cylinder"):
        baseline = [r[name]["cpu_per_step_s"] for r in runs["baseline"]]
        current = [r[name]["cpu_per_step_s"] for r in runs["current"]]
        ratios = [now / before for before, now in zip(baseline, current, strict=True)]
        report[name] = {
            "baseline_cpu_per_step_s_median": statistics.median(baseline),
            "current_cpu_per_step_s_median": statistics.median(current),
            "ratio_per_round": [round(ratio, 4) for ratio in ratios],
            "ratio_median": statistics.median(ratios),
            "steps": {label: values[0][name]["steps"] for label, values in runs.items()},
            "same_run": len({r[name]["digest"] for values in runs.values() for r in values}) == 1,
        }
    report["load_average_in_runs"] = [round(r["load_average"], 2) for values in runs.values() for r in values]
    return report


def main(repeats: int = 5, distances=DISTANCES) -> dict:
    return {"speed": speed(repeats), "distance_table": distance_table(distances)}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--distances", type=float, nargs="*", default=list(DISTANCES))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--baseline", help="compare the capture step with this revision's instead")
    parser.add_argument("--rounds", type=int, default=6, help="rounds of fresh processes with --baseline")
    args = parser.parse_args()
    if args.baseline:
        print(json.dumps(against(args.baseline, args.rounds), indent=2))
    else:
        print(json.dumps(main(args.repeats, args.distances), indent=2))
