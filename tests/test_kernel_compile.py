"""How the kernels are compiled: the environment's scalar functions (``sim.orbit.forces``,
``sim.orbit.node_forces``) without LLVM's SLP vectoriser, before the mass-spring kernels that need it turn it
on. Which of the two a process got depended on whether the ANCF kernel had compiled them first: compiled as
callees of an SLP kernel, the default deployment's run took 0.147 s instead of 0.120 s and the lanes 1.18x
as long (same numbers either way; the figures are in ``compile_without_slp``'s docstring, measured with the
benchmarks, not here)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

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
