"""No import cycles in the service's packages (issue 12, "the layers as drawn"): each module's imports, read
from its source (module level and inside functions alike: a deferred import still ties two modules), form
a graph without cycles. Before the ORM models became one package, ``app.db.models`` and
``app.db.campaign_models`` (and the delivery and key models) imported each other."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("app", "worker", "tethernet", "tethernet_client")


def module_names(package: str) -> dict[str, Path]:
    names = {}
    for path in (ROOT / package).rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        names[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return names


MODULES = {name: path for package in PACKAGES for name, path in module_names(package).items()}


def imported(name: str, path: Path) -> set[str]:
    """First-party modules that ``name`` imports (``from package import submodule`` names the submodule)."""
    targets = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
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
    within = [cycle for cycle in cycles(graph) if cycle[0].split(".")[0] == package]
    assert within == [], f"modules that import each other: {within}"
