"""How the kernels are compiled: the environment's scalar functions (``sim.orbit.forces``,
``sim.orbit.node_forces``) without LLVM's SLP vectoriser, before the mass-spring kernels that need it turn it
on. Which of the two a process got depended on whether the ANCF kernel had compiled them first: compiled as
callees of an SLP kernel, the default deployment's run took 0.147 s instead of 0.120 s and the lanes 1.18x
as long (same numbers either way; the figures are in ``compile_without_slp``'s docstring, measured with the
benchmarks, not here)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

CHECK = """
import numba
from sim.massspring.lane_ops import slp_vectorize
from sim.orbit import forces, node_forces

leaves = (forces.two_body, forces.j2, forces.drag, forces.in_shadow, forces.solar_radiation, node_forces.gravity_at)
assert not any(leaf.signatures for leaf in leaves), "compiled before any kernel ran"
with slp_vectorize():
    assert numba.config.SLP_VECTORIZE
    missing = [leaf.py_func.__name__ for leaf in leaves if not leaf.signatures]
    assert not missing, f"left to compile with SLP on: {missing}"
print("ok")
"""


def test_the_environment_is_compiled_before_slp_is_turned_on():
    done = subprocess.run([sys.executable, "-c", CHECK], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


# Runs a capture, a deployment, a lane group and an ANCF deployment from an empty cache, then lists every
# compiled function that numba built without its runtime (as a callee of a sample loop) and returns an array.
NO_RUNTIME = """
import sys
import numba
from numba.core.registry import CPUDispatcher
from sim import Scenario, simulate_batch
from sim.driver import run
from sim.engines import get_engine

stepper = get_engine("mass_spring").stepper
target = {"approach": {"target_distance": 4.5}, "target": {"shape": "cylinder", "radius": 0.5, "length": 1.0,
          "mass": 500.0, "angular_velocity": [0.2, 0.1, 0.5]}, "numerics": {"t_end": 0.05}}
run(Scenario.model_validate(target), stepper)
run(Scenario().with_overrides({"numerics.t_end": 0.02}), stepper)
get_engine("mass_spring").min_batch = 4  # the lanes, off by default (batch.MIN_GROUP), for these 8 scenarios
simulate_batch([Scenario().with_overrides({"numerics.t_end": 0.02, "bullets.speed": 10.0 + k}) for k in range(8)])
run(Scenario(engine="ancf").with_overrides({"numerics.t_end": 0.002}), get_engine("ancf").stepper)
arrays = []
checked = 0
built = set()
for name, module in list(sys.modules.items()):
    if not name.startswith("sim."):
        continue
    for attribute, value in vars(module).items():
        if isinstance(value, CPUDispatcher):
            for result in value.overloads.values():
                if not result.target_context.enable_nrt:
                    checked += 1
                    built.add(f"{name}.{attribute}")
                    types = [result.signature.return_type]
                    while types:
                        kind = types.pop()
                        if isinstance(kind, numba.types.Array):
                            arrays.append(f"{name}.{attribute}")
                        types.extend(getattr(kind, "types", ()))
assert checked > 20, checked
loops = {"sim.massspring.kernel._advance_samples", "sim.massspring.lane_kernel._advance_samples",
         "sim.ancf.kernel._advance_samples", "sim.ancf.kernel.controlled_step", "sim.ancf.element.add_tangent"}
assert loops <= built, sorted(loops - built)
print(sorted(set(arrays)))
"""


@pytest.mark.slow
def test_functions_built_without_the_runtime_return_no_array(tmp_path):
    """The sample loops (``_advance_samples`` of both engines and the lanes) are compiled without numba's
    reference counting, and so are
    the functions they call, and numba keeps that build for every later caller of the same signature. A
    function built so that returned an array (or a view) would hand its caller an array not counted for it:
    freed while still in use. Nothing compiled that way may return one."""
    done = subprocess.run(
        [sys.executable, "-c", NO_RUNTIME], cwd=ROOT, capture_output=True, text=True, timeout=600,
        env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")},  # empty: every function is built here
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"
