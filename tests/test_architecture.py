"""The package's imports flow one way: no cycle, and the System depends on nothing above it."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "shapeplan"
MODULES = sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem not in ("__init__", "__main__"))
#: What system.py may import from the package: modules that import nothing of it themselves.
SYSTEM_MAY_IMPORT = {"errors", "model_info", "threads"}


def package_imports(module: str) -> set[str]:
    """Modules of shapeplan that ``module`` imports anywhere in its source (lazy imports included)."""
    tree = ast.parse((PACKAGE / f"{module}.py").read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1 and node.module:
                found.add(node.module.split(".")[0])
            elif node.level == 1:  # from . import plots
                found.update(alias.name for alias in node.names)
            elif node.module and node.module.split(".")[0] == "shapeplan" and "." in node.module:
                found.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            found.update(a.name.split(".")[1] for a in node.names if a.name.startswith("shapeplan."))
    return found & set(MODULES)


GRAPH = {m: package_imports(m) for m in MODULES}


@pytest.mark.parametrize("module", MODULES)
def test_every_module_imports(module):
    assert importlib.import_module(f"shapeplan.{module}").__name__ == f"shapeplan.{module}"


def test_import_graph_is_acyclic():
    state: dict[str, int] = {}  # 1 on the current path, 2 finished

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for dep in sorted(GRAPH[module]):
            if state.get(dep) == 1:
                pytest.fail("import cycle: " + " -> ".join(path[path.index(dep):] + [module, dep]
                                                           if dep in path else [module, dep]))
            if dep not in state:
                visit(dep, path + [module])
        state[module] = 2

    for module in MODULES:
        if module not in state:
            visit(module, [])
    assert set(state) == set(MODULES)


def test_system_imports_no_module_above_it():
    assert GRAPH["system"] <= SYSTEM_MAY_IMPORT, GRAPH["system"]
    assert GRAPH["model_info"] | GRAPH["errors"] | GRAPH["threads"] <= {"errors"}


def test_the_graph_sees_lazy_imports():
    # cli imports most of the package inside its command functions
    assert {"planner", "properties", "plots", "visualize"} <= GRAPH["cli"]


#: Names under which modules hold a System.
SYSTEM_NAMES = ("system", "robot", "nominal")


def private_system_reads(source: str) -> list[str]:
    """``name._field`` accesses in ``source`` where ``name`` (or ``x.name``) holds a System."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            owner = node.value
            name = owner.id if isinstance(owner, ast.Name) else owner.attr if isinstance(owner, ast.Attribute) else ""
            if name in SYSTEM_NAMES:
                found.append(f"{node.lineno}: {name}.{node.attr}")
    return found


def test_no_module_reads_a_systems_private_fields():
    # Plant, controllers, checker and planners use the System's public methods only
    offending = {m: found for m in MODULES if m != "system"
                 and (found := private_system_reads((PACKAGE / f"{m}.py").read_text(encoding="utf-8")))}
    assert not offending, offending
    assert private_system_reads("u = self.system._u0\nq = system._chart.single(u)") == ["1: system._u0", "2: system._chart"]
