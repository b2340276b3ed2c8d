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
from .loading import load
from .planner import plan
from .properties import PropertyReport, PropertyResult, check
from .robots import bundled_robots
from .rollout import Rollout
from .shape_plan import ShapePlan
from .simulation import Push, simulate
from .system import System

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
