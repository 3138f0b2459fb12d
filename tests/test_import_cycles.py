"""No import cycles in the library and the service's packages (issue 12, "the layers as drawn"): each
module's imports, read from its source (module level and inside functions alike: a deferred import still
ties two modules; not those under ``if TYPE_CHECKING:``, which never run), form a graph without cycles.
Before the ORM models became one package, ``app.db.models`` and ``app.db.campaign_models`` (and the delivery
and key models) imported each other; in ``sim``, the scenario, the engine registry and the driver did
(through imports inside functions), and the lanes' scheduler and the mass-spring engine."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("sim", "app", "worker", "tethernet", "tethernet_client")


def module_names(package: str) -> dict[str, Path]:
    names = {}
    for path in (ROOT / package).rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        names[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return names


MODULES = {name: path for package in PACKAGES for name, path in module_names(package).items()}


def _runtime_nodes(node: ast.AST):
    """Every node under ``node`` except the bodies of ``if TYPE_CHECKING:`` (imports for annotations only,
    never run)."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
            for other in child.orelse:
                yield other
                yield from _runtime_nodes(other)
            continue
        yield child
        yield from _runtime_nodes(child)


def imported(name: str, path: Path) -> set[str]:
    """First-party modules that ``name`` imports (``from package import submodule`` names the submodule),
    at module level or inside functions."""
    targets = set()
    for node in _runtime_nodes(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                submodule = f"{node.module}.{alias.name}"
                targets.add(submodule if submodule in MODULES else node.module)
    return {target for target in targets if target in MODULES and target != name}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    found, state = [], {}

    def visit(module: str, stack: list[str]) -> None:
        state[module] = "open"
        stack.append(module)
        for target in sorted(graph[module]):
            if state.get(target) == "open":
                found.append([*stack[stack.index(target):], target])
            elif target not in state:
                visit(target, stack)
        stack.pop()
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module, [])
    return found


def test_the_checker_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c", "a"]]
    assert cycles({"a": {"b"}, "b": set(), "c": {"a", "b"}}) == []


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_cycles(package):
    graph = {name: imported(name, path) for name, path in MODULES.items()}
    assert "app.db.campaign_status" in graph and "app.db.models" in graph["app.db.campaign_status"]
    assert "sim.net" in graph["sim.capture.coupling"]  # imported inside a function only: still an edge
    assert graph["sim.engines"] == {"sim.errors"}  # its imports for annotations (TYPE_CHECKING) never run
    within = [cycle for cycle in cycles(graph) if cycle[0].split(".")[0] == package]
    assert within == [], f"modules that import each other: {within}"


def test_commands_that_run_no_simulation_do_not_import_the_kernels():
    """``tethernet keys list`` took 1.2 s, half of it importing numba and scipy.integrate: ``sim`` and
    ``sim.campaign`` imported their runners eagerly, and the service's settings import both. Now the runners
    are imported on first use; the package's names still resolve to them."""
    code = (
        "import sys, sim, sim.campaign, tethernet.cli; "
        "loaded = sorted(name for name in ('numba', 'scipy.integrate', 'sim.simulation') if name in sys.modules); "
        "print(loaded); "
        "from sim import simulate; from sim.campaign import run_local; import sim.simulation; "
        "assert simulate is sim.simulation.simulate and sim.simulate is simulate and callable(run_local)"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_the_service_processes_do_not_import_scipy_solvers_at_start():
    """An API process (``app.api.main``) and a worker (``worker.tasks``) imported scipy.integrate and
    scipy.optimize at start through ``sim.driver``: 2.71 s of CPU per API start, 1.83 s without (medians of 7,
    sixteenth session), in every API, worker and test stack started. They are imported where a run first
    needs them (the J2 orbit's integration, an area crossing's root)."""
    code = (
        "import sys, app.api.main, worker.tasks; "
        "print(sorted(name for name in ('scipy.integrate', 'scipy.optimize') if name in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"
