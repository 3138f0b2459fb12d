"""The library installs alone (issue 11): ``sim`` imports none of the service's or plotting's packages,
which come with the extras ``[service]`` and ``[plot]``; and the pins that make run/make test install from."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

EXTRA_ONLY = ("fastapi", "starlette", "uvicorn", "celery", "kombu", "sqlalchemy", "alembic", "redis", "psycopg",
              "pyarrow", "pydantic_settings", "matplotlib", "rich", "httpx")

BLOCK = f"""
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {EXTRA_ONLY!r}:
            raise ImportError("not installed: " + name)
sys.meta_path.insert(0, Block())
"""


def run_blocked(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCK + code], capture_output=True, text=True, cwd=ROOT,
                          timeout=300)


def test_sim_imports_without_the_extras():
    code = f"""
import sim, sim.campaign, sim.cli, sim.docs, tethernet.cli
scenario = sim.Scenario.model_validate({{"net": {{"knots_per_side": 3}}, "numerics": {{"t_end": 0.01}}}})
sim.preflight(scenario)
loaded = sorted({{m.split(".")[0] for m in sys.modules}} & set({EXTRA_ONLY!r}))
print("loaded:", loaded)
assert not loaded, loaded
"""
    result = run_blocked(code)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "loaded: []" in result.stdout


def test_the_blocker_blocks():
    """The check above could not pass by accident: with the blocker, a service module does not import."""
    result = run_blocked("import app.api.main")
    assert result.returncode != 0 and "not installed" in result.stderr


def test_core_dependencies_are_the_librarys_and_the_rest_are_extras():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    names = lambda specs: {spec.split("[")[0].split(">")[0].split("=")[0].strip().lower() for spec in specs}  # noqa: E731
    assert names(project["dependencies"]) == {"numpy", "scipy", "pydantic", "numba"}
    extras = project["optional-dependencies"]
    assert {"fastapi", "uvicorn", "celery", "sqlalchemy", "psycopg", "pyarrow", "pydantic-settings"} <= names(
        extras["service"]
    )
    assert names(extras["plot"]) == {"matplotlib"}


def test_every_dependency_is_pinned_and_make_installs_from_the_pins():
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, _, version = line.partition("==")
            assert version, f"not pinned: {line}"
            pins[name.lower().replace("_", "-")] = version
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = project["optional-dependencies"].values()
    wanted = [*project["dependencies"], *(spec for specs in extras for spec in specs)]
    for spec in wanted:
        name = spec.split("[")[0].split(">")[0].split("=")[0].strip().lower()
        if name == project["name"]:
            continue  # dev includes the service and plot extras
        assert name in pins, f"{name} has no pin in constraints.txt"
    makefile = (ROOT / "Makefile").read_text()
    assert "-c constraints.txt" in makefile and "service,plot,dev" in makefile and "\nlock:" in makefile
