"""Capture: the baseline net against a stationary sphere of 0.5 m radius on its axis from 1 m to 30 m (the outcome,
first-contact time and area at first contact at each distance), and the speed of a capture run.

    python -m bench capture                       # both, JSON on stdout
    python -m bench.capture --distances 2 4.5 8   # a shorter table

Speed: wall time per simulated second of a 3 s capture run (sphere; tumbling cylinder) over that of the
deployment-only run of the same net for 3 s, medians of ``repeats`` runs in the same process.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from sim import Scenario, simulate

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
        })
    return rows


def _per_simulated_second(scenario: Scenario, repeats: int) -> tuple[float, float]:
    walls, simulated = [], 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        result = simulate(scenario)
        walls.append(time.perf_counter() - start)
        simulated = result.metrics.simulated_time
    return statistics.median(walls) / simulated, simulated


def speed(repeats: int = 3) -> dict:
    deployment = Scenario().with_overrides({"numerics.t_end": 3.0, "numerics.stop_after_first_expansion": False,
                                            "numerics.snapshot_count": 0})
    simulate(capture_scenario(4.5, t_end=0.01))  # compile outside the timings
    base, _ = _per_simulated_second(deployment, repeats)
    out = {"deployment_only_wall_per_simulated_s": base}
    for name, target in (("sphere", SPHERE), ("cylinder", CYLINDER)):
        wall, simulated = _per_simulated_second(capture_scenario(4.5, target, t_end=3.0), repeats)
        out[name] = {"wall_per_simulated_s": wall, "simulated_s": simulated, "ratio_to_deployment": wall / base}
    return out


def main(repeats: int = 3, distances=DISTANCES) -> dict:
    return {"speed": speed(repeats), "distance_table": distance_table(distances)}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--distances", type=float, nargs="*", default=list(DISTANCES))
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(json.dumps(main(args.repeats, args.distances), indent=2))
