"""shapeplan: shape-trajectory planning for underactuated balancing robots from their URDF.

Implements the dynamic-constraint planner of Nagarajan (RSS 2010) and exact output
tracking by stable inversion, on models loaded with Pinocchio.

    >>> import shapeplan
    >>> system = shapeplan.load("ballbot")
    >>> report = shapeplan.check(system)
    >>> report.holds
    True
    >>> from shapeplan.trajectories import paper_motion
    >>> p = shapeplan.plan(system, paper_motion("line"))
    >>> p.rmse_m < 1e-5
    True
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .errors import (
    ActuationError,
    InputError,
    ModelError,
    PlanningError,
    PropertyError,
    ShapeplanError,
    SpecError,
    TrajectoryError,
)

if TYPE_CHECKING:  # for static tools; at run time these load on first use (``__getattr__`` below)
    from .loading import load
    from .planner import plan
    from .properties import PropertyReport, PropertyResult, check
    from .robots import bundled_robots
    from .rollout import Rollout
    from .shape_plan import ShapePlan
    from .simulation import Push, simulate
    from .system import System

#: Public names defined in submodules, imported on first use: ``import shapeplan`` stays as
#: light as Pinocchio itself, and scipy's optimiser, matplotlib, meshcat and yourdfpy load only
#: with the module that needs them.
_LAZY = {
    "load": "loading",
    "plan": "planner",
    "PropertyReport": "properties",
    "PropertyResult": "properties",
    "check": "properties",
    "bundled_robots": "robots",
    "Rollout": "rollout",
    "ShapePlan": "shape_plan",
    "Push": "simulation",
    "simulate": "simulation",
    "System": "system",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'shapeplan' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__version__ = "0.1.0"

__all__ = [
    "ActuationError",
    "InputError",
    "ModelError",
    "PlanningError",
    "PropertyError",
    "PropertyReport",
    "PropertyResult",
    "Push",
    "Rollout",
    "ShapePlan",
    "ShapeplanError",
    "SpecError",
    "System",
    "TrajectoryError",
    "__version__",
    "bundled_robots",
    "check",
    "load",
    "plan",
    "simulate",
]
