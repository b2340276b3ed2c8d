"""shapeplan: shape-trajectory planning for underactuated balancing robots from their URDF.

Implements the dynamic-constraint planner of Nagarajan (RSS 2010) and exact output
tracking by stable inversion, on models loaded with Pinocchio.

    >>> import shapeplan
    >>> system = shapeplan.load("ballbot")
    >>> report = shapeplan.check(system)
    >>> report.holds
    True
    >>> p = shapeplan.plan(system, shapeplan.paper_motion("line"))
    >>> p.rmse_m < 1e-5
    True

The package is laid out as the walk a robot takes, one folder per floor, each importing only
the floors below it:

* :mod:`shapeplan.model`: the URDF read, stood on the ground, as a System;
* :mod:`shapeplan.properties`: the checker, properties (i)–(xi) with evidence;
* :mod:`shapeplan.planning`: trajectories, the planners and their :class:`ShapePlan`;
* :mod:`shapeplan.loop`: controllers, the simulated plant, rollouts and robustness studies;
* :mod:`shapeplan.view`: meshcat playback and plots.

Shared by every floor: :mod:`shapeplan.errors`, :mod:`shapeplan.formatting` (text),
:mod:`shapeplan.validation` (the caller's numbers) and :mod:`shapeplan.planners` (the planner
registry, read by the checker and the planner alike). On top: :mod:`shapeplan.cli` and this module.
"""

import importlib as _importlib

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

#: Public names defined in the floors, imported on first use: ``import shapeplan`` stays as
#: light as Pinocchio itself, and scipy's optimiser, matplotlib, meshcat and yourdfpy load only
#: with the module that needs them.
_LAZY = {
    "System": "model.system",
    "bundled_robots": "model.robots",
    "PropertyReport": "properties",
    "PropertyResult": "properties",
    "check": "properties",
    "plan": "planning.planner",
    "ShapePlan": "planning.shape_plan",
    "paper_motion": "planning.trajectories",
    "NonicSpline": "planning.trajectories",
    "register_planner": "planners",
    "Planner": "planners",
    "Controller": "loop.controller",
    "DifferentialController": "loop.differential_controller",
    "simulate": "loop.simulation",
    "Push": "loop.simulation",
    "Rollout": "loop.rollout",
    "write_html": "view.visualize",
    "plot_plan": "view.plots",
    "plot_rollout": "view.plots",
}


def load(target, *, actuated=None, spec=None, seed: int = 0, lock=None, rolling_resistance: float = 0.0,
         drive: str | None = None):
    """Load a robot as a :class:`~shapeplan.model.system.System`, ready to check and plan.

    :func:`shapeplan.model.loading.load` (the arguments are its), and then the verdicts the
    planners need decided and cached on the System, so that no plan pays for them;
    :func:`shapeplan.check` reports them with the rest.

    Args:
        target: A bundled robot name (see ``shapeplan robots``) or a URDF path.
        actuated: Joint names to actuate, overriding transmissions and the sidecar.
        spec: Sidecar file; by default ``<stem>.shapeplan.toml`` beside the URDF, if present.
        seed: Seed of the samples used to find the structure.
        lock: Joints to hold still, ``{pattern: value}`` [rad or m].
        rolling_resistance: Rolling-resistance coefficient of the floor [m] (a torque
            ``rolling_resistance × m g`` against the rolling), which plans then anticipate; 0 rolls freely.
        drive: Two wheel motors: ``"differential"`` (they steer; the default when a robot can) or
            ``"planar"`` (they act as one, along the heading).

    Raises:
        ModelError: The file, a link, a joint, the sidecar or the actuation is unusable.
        InputError: An option is unusable.
    """
    from .model.loading import load as load_system
    from .planners import planner_names
    from .properties import property_verdicts, required_properties

    system = load_system(target, actuated=actuated, spec=spec, seed=seed, lock=lock,
                         rolling_resistance=rolling_resistance, drive=drive)
    needed = dict.fromkeys(pid for name in planner_names() for pid in required_properties(name))
    property_verdicts(system, tuple(needed))
    return system


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'shapeplan' has no attribute {name!r}")
    value = getattr(_importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__version__ = "0.1.0"

__all__ = sorted([
    "ActuationError", "InputError", "ModelError", "PlanningError", "PropertyError", "ShapeplanError",
    "SpecError", "TrajectoryError", "__version__", "load", *_LAZY,
])
