"""Pins of the mass-spring engine's results to those of revision 9bf5631 (issue 13: faster kernels, same
numbers), for ``sim.simulate`` and ``sim.simulate_batch``.

Cases: the baseline ``Scenario()`` and the ends of the paper's three sweeps (examples/paper-study.json,
Kevlar: bullets.speed 10 and 28 m/s, bullets.shooting_angle 35 and 70 deg, bullets.mass 0.4 and 2.2 kg), each
at a fixed step (``numerics.auto_step`` false) equal to the step that 9bf5631's automatic step ended on for
it, so that the accuracy guarantee's refinements do not change the path. The batch runs the 7 scenarios in
one ``simulate_batch`` call (the five at 1e-4 s share one lane group; the other two run alone).

Tolerance: per case and quantity, the round-off floor measured on 9bf5631 (``floor`` in
tests/data/kernel-pins.json: the largest relative change that reordering the floating-point sums alone
makes, over three runs: the spring list reversed, the springs in a random order, the springs and the nodes
both in a random order, each against the run as built), times ``FLOOR_MARGIN`` (three samples bound the
floor loosely), at least 1e-12, and capped at 1e-6 (issue 13's bound). Step counts are exact. The cap holds
on the CPU type the pins were made on (``made_with.cpu``, or one found to give its bits:
``made_with.same_bits_on``, znver3 in the fifth session) and on a CPU type with pins of its own, made with
9bf5631 on it (``by_cpu``: an Intel Emerald Rapids in the twentieth session). On another, 9bf5631 itself
differs from the pins by round-off (tests/host_cpu.py), so there the tolerance is the floor's, uncapped, the
floor being the largest change among the reorderings and between the CPU types' pins: three reorderings
bound it loosely, and a CPU type's bits are one reordering more (on the Emerald Rapids, 9bf5631 moved
``peak_tension``, a maximum over the steps of a whipping cable, by 9.7 % at 35 deg, where the three
reorderings had moved it by 7.6e-6).

Measured floor (relative; the folded net amplifies round-off): max_area 1.3e-5 to 1.6e-4, deployment_time
1.2e-4 to 6.4e-4, travelling_distance the same, effective_period 1.5e-4 to 1.1e-3, peak_tension 7.6e-6 to
0.14, energy_balance_error 1.3e-2 to 0.53, com_speed 1.8e-14 to 2.6e-12, simulated_time 0 (whole samples). So
every metric but com_speed and simulated_time is above 1e-6 and pinned at the 1e-6 cap: a kernel passes only
if it keeps today's floating-point operations (or changes them by far less than one rounding per step);
a miss is reported with the case's floor, to tell "beyond 1e-6" from "beyond the floor".

Regenerate (only to pin a deliberate change of the physics, saying so in the commit)::

    git archive 9bf5631 sim | tar -x -C /tmp/pins-9bf5631
    PYTHONPATH=/tmp/pins-9bf5631 .venv/bin/python tests/test_kernel_pins.py --write

and to add the pins of this machine's CPU type (the same export; the cases' steps and floors kept)::

    PYTHONPATH=/tmp/pins-9bf5631 .venv/bin/python tests/test_kernel_pins.py --write-cpu
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

if __name__ == "__main__":  # run as a script on an exported sim/ (see above): find tests/ after it
    sys.path.append(str(Path(__file__).resolve().parents[1]))
from tests.host_cpu import host_cpu  # noqa: E402

DATA = Path(__file__).resolve().parent / "data" / "kernel-pins.json"
CAP = 1e-6
"""Issue 13: every metric within 1e-6 relative of the pinned value."""
SMALLEST = 1e-12
"""Tolerance where no reordering moved a quantity (relative)."""
FLOOR_MARGIN = 10.0
"""Tolerance over the largest change of three reorderings [-]: matters only below the cap (com_speed)."""
PINNED_REVISION = "9bf5631"

CASES = {
    "baseline": {},
    "speed_10": {"bullets.speed": 10.0, "numerics.snapshot_count": 0},
    "speed_28": {"bullets.speed": 28.0, "numerics.snapshot_count": 0},
    "angle_35": {"bullets.shooting_angle": 35.0, "numerics.snapshot_count": 0},
    "angle_70": {"bullets.shooting_angle": 70.0, "numerics.snapshot_count": 0},
    "mass_0.4": {"bullets.mass": 0.4, "numerics.snapshot_count": 0},
    "mass_2.2": {"bullets.mass": 2.2, "numerics.snapshot_count": 0},
}
"""The paper study's base is ``Scenario()`` with ``numerics.snapshot_count`` 0 (and Kevlar, the default)."""

QUANTITIES = (
    "max_area", "deployment_time", "travelling_distance", "effective_period", "peak_tension",
    "energy_balance_error", "com_speed", "simulated_time",
)


def quantities(result) -> dict:
    """The pinned numbers of one result: the issue's four metrics and a few more (``metrics.*``), and the
    step count."""
    out = {name: float(getattr(result.metrics, name)) for name in QUANTITIES}
    out["steps"] = int(result.stats.steps)
    return out


def pinned_scenarios(data: dict) -> dict:
    from sim import Scenario

    return {
        name: Scenario().with_overrides({
            **overrides, "numerics.auto_step": False, "numerics.time_step": data["cases"][name]["time_step"],
        })
        for name, overrides in CASES.items()
    }


def _relative(got: float, reference: float) -> float:
    return abs(got - reference) / max(abs(reference), 1e-300)


def pinned_on_this_cpu(data: dict) -> bool:
    """Whether the pins hold this CPU type's bits: made on it, found to give its bits, or pinned for it."""
    made_with = data["made_with"]
    return host_cpu() in (made_with["cpu"], *made_with.get("same_bits_on", ()), *data.get("by_cpu", {}))


def expected(data: dict, name: str, kind: str) -> dict:
    """The pinned quantities of case ``name`` from ``kind`` (``simulate`` or ``simulate_batch``): this CPU
    type's own where it has them, else those of the CPU type the pins were made on."""
    own = data.get("by_cpu", {}).get(host_cpu())
    return (own["cases"] if own else data["cases"])[name][kind]


def floor(data: dict, name: str, quantity: str) -> float:
    """The round-off floor of ``quantity`` in case ``name`` (relative): the largest change among the
    reorderings and between the pins of the CPU types."""
    case = data["cases"][name]
    changes = [case["floor"][quantity]]
    for pins in data.get("by_cpu", {}).values():
        for kind in ("simulate", "simulate_batch"):
            changes.append(_relative(pins["cases"][name][kind][quantity], case[kind][quantity]))
    return max(changes)


def tolerance(data: dict, name: str, quantity: str) -> float:
    allowed = max(SMALLEST, FLOOR_MARGIN * floor(data, name, quantity))
    return min(CAP, allowed) if pinned_on_this_cpu(data) else allowed


def compare(name: str, got: dict, pinned: dict, data: dict) -> list[str]:
    misses = []
    for quantity in QUANTITIES:
        reference = pinned[quantity]
        change = _relative(got[quantity], reference)
        if change > tolerance(data, name, quantity):
            misses.append(f"{name}.{quantity}: {got[quantity]!r} against {reference!r} ({change:.2e} relative, "
                          f"allowed {tolerance(data, name, quantity):.1e}, round-off floor "
                          f"{floor(data, name, quantity):.1e}; CPU {host_cpu()}, pins made on "
                          f"{data['made_with']['cpu']}, pinned on {sorted(data.get('by_cpu', {})) or 'no other'})")
    if got["steps"] != pinned["steps"]:
        misses.append(f"{name}.steps: {got['steps']} against {pinned['steps']}")
    return misses


@pytest.fixture(scope="module")
def data() -> dict:
    return json.loads(DATA.read_text())


def test_simulate_is_pinned(data):
    from sim import simulate

    misses = []
    for name, scenario in pinned_scenarios(data).items():
        misses += compare(name, quantities(simulate(scenario)), expected(data, name, "simulate"), data)
    assert not misses, "\n".join(misses)


def test_simulate_batch_is_pinned(data, lane_groups_of_four):
    from sim import simulate_batch

    scenarios = pinned_scenarios(data)
    results = simulate_batch(list(scenarios.values()))
    misses = []
    for name, result in zip(scenarios, results, strict=True):
        assert not isinstance(result, Exception), f"{name}: {result!r}"
        misses += compare(name, quantities(result), expected(data, name, "simulate_batch"), data)
    assert not misses, "\n".join(misses)


# --- generation (run on the pinned revision; see the module docstring) ---------------------------------------


def _permuted(model, spring_order, node_order):
    """``model`` with its springs in ``spring_order`` and its nodes in ``node_order`` (new node j is old node
    ``node_order[j]``): the same net, the floating-point sums taken in another order."""
    from dataclasses import replace

    new_index = np.empty_like(node_order)
    new_index[node_order] = np.arange(node_order.size)
    return replace(
        model,
        mass=model.mass[node_order], ballistic=model.ballistic[node_order], reflective=model.reflective[node_order],
        position=model.position[node_order], velocity=model.velocity[node_order],
        springs=np.ascontiguousarray(new_index[model.springs[spring_order]]),
        rest_length=model.rest_length[spring_order], stiffness=model.stiffness[spring_order],
        damping=model.damping[spring_order], bullets=new_index[model.bullets], polylines=new_index[model.polylines],
    )


def reordered_runs(scenario) -> dict:
    """The run of ``scenario`` with its springs reversed, in a random order, and with springs and nodes in a
    random order (``sim.driver.run`` with the permuted model)."""
    from sim.driver import run
    from sim.massspring.engine import MassSpringStepper
    from sim.massspring.model import build_mass_spring

    model = build_mass_spring(scenario)
    springs, nodes = model.springs.shape[0], model.mass.size
    rng = np.random.default_rng(13)
    orders = {
        "springs_reversed": (np.arange(springs)[::-1], np.arange(nodes)),
        "springs_random": (rng.permutation(springs), np.arange(nodes)),
        "springs_and_nodes_random": (rng.permutation(springs), rng.permutation(nodes)),
    }
    out = {}
    for label, (spring_order, node_order) in orders.items():
        permuted = _permuted(model, spring_order, node_order)
        result = run(scenario, lambda s, environment, m=permuted: MassSpringStepper(s, environment, model=m))
        out[label] = quantities(result)
    return out


def write() -> None:
    import sim
    from sim import Scenario, simulate, simulate_batch

    data = {"cases": {}}
    for name, overrides in CASES.items():
        data["cases"][name] = {"overrides": overrides,
                               "time_step": simulate(Scenario().with_overrides(overrides)).stats.time_step}
    scenarios = pinned_scenarios(data)
    for name, scenario in scenarios.items():
        case = data["cases"][name]
        case["simulate"] = quantities(simulate(scenario))
        case["reordered"] = reordered_runs(scenario)
        case["floor"] = {
            quantity: max(abs(run[quantity] - case["simulate"][quantity]) / max(abs(case["simulate"][quantity]),
                                                                                1e-300)
                          for run in case["reordered"].values())
            for quantity in QUANTITIES
        }
        print(name, case["time_step"], case["floor"], file=sys.stderr)
    for name, result in zip(scenarios, simulate_batch(list(scenarios.values())), strict=True):
        data["cases"][name]["simulate_batch"] = quantities(result)
    data["made_with"] = {"revision": PINNED_REVISION, "sim": str(Path(sim.__file__).parent),
                         "numpy": np.__version__, "numba": __import__("numba").__version__, "cpu": host_cpu()}
    DATA.write_text(json.dumps(data, indent=1) + "\n")


def write_cpu() -> None:
    """Add this CPU type's pins (``by_cpu``), computed by the exported revision at the cases' pinned steps."""
    from sim import simulate, simulate_batch

    data = json.loads(DATA.read_text())
    scenarios = pinned_scenarios(data)
    cases = {name: {"simulate": quantities(simulate(scenario))} for name, scenario in scenarios.items()}
    for name, result in zip(scenarios, simulate_batch(list(scenarios.values())), strict=True):
        cases[name]["simulate_batch"] = quantities(result)
    data.setdefault("by_cpu", {})[host_cpu()] = {
        "revision": PINNED_REVISION, "numpy": np.__version__, "numba": __import__("numba").__version__,
        "cases": cases,
    }
    DATA.write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        write()
    elif sys.argv[1:] == ["--write-cpu"]:
        write_cpu()
    else:
        sys.exit("usage: PYTHONPATH=<exported sim> python tests/test_kernel_pins.py --write | --write-cpu")
