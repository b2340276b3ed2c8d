"""The package's imports flow one way: floor by floor, no cycle, and the System depends on nothing above it."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "shapeplan"
#: The floors of the walk, bottom first; a module may import its own floor and the ones below.
#: ``shared`` are the top-level modules every floor uses; ``top`` is the command line and the API.
FLOORS = ("shared", "model", "properties", "planning", "loop", "view", "top")
SHARED = {"errors", "formatting", "validation", "planners"}
TOP = {"cli", "__init__", "__main__"}


def module_name(path: Path) -> str:
    """Dotted name under ``shapeplan`` ("model.system", "properties", "cli")."""
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" and len(parts) > 1 else parts)


PATHS = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
MODULES = sorted(m for m in PATHS if m not in ("__init__", "__main__"))


def floor_of(module: str) -> str:
    head = module.split(".")[0]
    if head in SHARED:
        return "shared"
    if head in TOP:
        return "top"
    return head


def _resolve(importer: str, level: int, module: str | None) -> str:
    """The dotted name (under shapeplan) a relative import in ``importer`` refers to."""
    is_package = PATHS[importer].name == "__init__.py"
    base = importer.split(".") if is_package else importer.split(".")[:-1]
    if importer == "__init__":
        base = []
    base = base[: len(base) - (level - 1)] if level > 1 else base
    return ".".join([*base, *(module.split(".") if module else [])])


def _known(name: str) -> str | None:
    """``name`` or its longest prefix that is a module of the package."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in PATHS:
            return ".".join(parts[:k])
    return None


def package_imports(module: str) -> set[str]:
    """Modules of shapeplan that ``module`` imports anywhere in its source (lazy imports included)."""
    tree = ast.parse(PATHS[module].read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.ImportFrom):
            if node.level:
                target = _resolve(module, node.level, node.module)
            elif node.module and node.module.split(".")[0] == "shapeplan":
                target = node.module.partition(".")[2]
            else:
                continue
            names = [f"{target}.{a.name}".lstrip(".") for a in node.names] + [target]
        elif isinstance(node, ast.Import):
            names = [a.name.partition(".")[2] for a in node.names if a.name.startswith("shapeplan.")]
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant)):
            names = [node.args[0].value.lstrip(".")]
        for name in names:
            known = _known(name) if name else None
            if known is not None and known != module:
                found.add(known)
    return found


GRAPH = {m: package_imports(m) for m in PATHS}


@pytest.mark.parametrize("module", MODULES)
def test_every_module_imports(module):
    assert importlib.import_module(f"shapeplan.{module}").__name__ == f"shapeplan.{module}"


def test_every_floor_is_a_documented_folder():
    for floor in FLOORS:
        if floor in ("shared", "top"):
            continue
        init = PACKAGE / floor / "__init__.py"
        doc = ast.get_docstring(ast.parse(init.read_text(encoding="utf-8")))
        assert doc and "May import" in doc, f"{floor}/__init__.py must say what the floor owns and may import"
    assert {floor_of(m) for m in MODULES} <= set(FLOORS)


def test_no_module_imports_a_floor_above_its_own():
    offending = [f"{m} ({floor_of(m)}) imports {d} ({floor_of(d)})" for m in PATHS for d in GRAPH[m]
                 if FLOORS.index(floor_of(d)) > FLOORS.index(floor_of(m))]
    assert not offending, offending


def test_shared_modules_import_only_shared_ones():
    assert all(GRAPH[m] <= SHARED for m in SHARED), {m: GRAPH[m] for m in SHARED}


def test_import_graph_is_acyclic():
    state: dict[str, int] = {}  # 1 on the current path, 2 finished

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for dep in sorted(GRAPH[module]):
            if state.get(dep) == 1:
                pytest.fail("import cycle: " + " -> ".join([*path[path.index(dep):], module, dep]
                                                           if dep in path else [module, dep]))
            if dep not in state:
                visit(dep, [*path, module])
        state[module] = 2

    for module in PATHS:
        if module not in state:
            visit(module, [])
    assert set(state) == set(PATHS)


def test_system_imports_no_module_above_it():
    assert GRAPH["model.system"] <= {"errors", "model.joint_space", "model.model_info", "model.threads",
                                     "model.urdf_state", "model.plane_state", "model.rolling_resistance"}, \
        GRAPH["model.system"]
    # a two-wheeler's state in the plane: the drive's model and the file's description, nothing that loads
    assert GRAPH["model.plane_state"] <= {"errors", "model.urdf_state", "model.differential", "model.free_root"}, \
        GRAPH["model.plane_state"]
    # the floor's resistance is a law of the velocity alone: it builds nothing
    assert GRAPH["model.rolling_resistance"] <= {"errors"}, GRAPH["model.rolling_resistance"]
    # the System's state in the URDF's terms reads the file's description, and nothing that builds a System
    assert GRAPH["model.urdf_state"] <= {"errors", "model.description", "model.parsed_urdf"}, GRAPH["model.urdf_state"]
    assert GRAPH["model.joint_space"] <= {"model.threads"}, GRAPH["model.joint_space"]
    assert GRAPH["model.model_info"] | GRAPH["errors"] | GRAPH["model.threads"] <= {"errors"}


def test_the_graph_sees_lazy_imports():
    # cli imports most of the package inside its command functions; the API imports its names lazily
    assert {"planning.planner", "properties", "view.plots", "view.visualize"} <= GRAPH["cli"]
    assert {"model.loading", "planners", "properties"} <= GRAPH["__init__"]
    assert _resolve("model.ground", 2, "errors") == "errors"
    assert _resolve("properties", 1, "check") == "properties.check"


def test_import_shapeplan_exports_the_readme_names_and_nothing_by_accident():
    import shapeplan

    assert {"load", "check", "plan", "simulate", "Controller", "DifferentialController", "paper_motion", "NonicSpline",
            "write_html"} <= set(shapeplan.__all__)
    assert set(dir(shapeplan)) == set(shapeplan.__all__)
    for leak in ("TYPE_CHECKING", "annotations", "importlib"):
        assert not hasattr(shapeplan, leak), leak
    for name in shapeplan.__all__:
        assert getattr(shapeplan, name) is not None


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
    offending = {m: found for m in MODULES if m != "model.system"
                 and (found := private_system_reads(PATHS[m].read_text(encoding="utf-8")))}
    assert not offending, offending
    assert private_system_reads("u = self.system._u0\nq = system._chart.single(u)") == ["1: system._u0", "2: system._chart"]
