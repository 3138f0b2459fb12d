"""numba's on-disk cache is kept per version of the package's source (``sim.jit``): a compiled kernel holds the
code of the functions it calls, and numba re-reads a cached function only when its own file changes, so a
callee changed in another module kept running its old code from the caller's cache."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import sim
from sim.jit import cache_directory, source_digest

PACKAGE = Path(sim.__file__).resolve().parent

# chaser_gravity (sim/orbit/node_forces.py) calls two_body (sim/orbit/forces.py) through gravity_at.
GRAVITY = (
    "from sim.orbit.node_forces import chaser_gravity\n"
    "print(repr(chaser_gravity(7.0e6, 0.0, 0.0, True, False)[0]))\n"
)
TWO_BODY_RETURN = "    return factor * x, factor * y, factor * z\n"


def _copy_package(tmp_path: Path) -> Path:
    tree = tmp_path / "tree"
    shutil.copytree(PACKAGE, tree / "sim", ignore=shutil.ignore_patterns("__pycache__"))
    return tree


def _run(tree: Path, cache: Path, code: str) -> str:
    env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": str(cache)}
    done = subprocess.run(  # not from the checkout: "-c" puts the working directory first on sys.path
        [sys.executable, "-c", code], env=env, cwd=cache.parent, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_a_callee_changed_in_another_module_is_compiled_again(tmp_path):
    tree = _copy_package(tmp_path)
    cache = tmp_path / "cache"
    before = float(_run(tree, cache, GRAVITY))  # compiles chaser_gravity with two_body inside, and caches it
    forces = tree / "sim" / "orbit" / "forces.py"
    source = forces.read_text()
    assert TWO_BODY_RETURN in source
    forces.write_text(source.replace(TWO_BODY_RETURN, TWO_BODY_RETURN.replace("return ", "return 2.0 * ")))
    after = float(_run(tree, cache, GRAVITY))
    assert after == 2.0 * before, "the caller ran its callee's old code from the cache"


def test_every_source_file_keys_the_cache(tmp_path):
    tree = _copy_package(tmp_path) / "sim"
    first = source_digest(tree)
    assert source_digest(tree) == first
    (tree / "scenario.py").write_text((tree / "scenario.py").read_text() + "\n")
    edited = source_digest(tree)
    assert edited != first
    (tree / "orbit" / "extra.py").write_text("")
    assert source_digest(tree) not in (first, edited)
    assert cache_directory(edited, tmp_path).name.endswith(edited)


def test_the_cache_directory_is_under_numba_cache_dir_when_set(tmp_path):
    code = "import numba, sim.orbit.forces\nprint(numba.config.CACHE_DIR)\n"
    shown = _run(PACKAGE.parent, tmp_path / "base", code)
    assert Path(shown) == tmp_path / "base" / f"tethernet-{source_digest()}"
