"""Exceptions raised by shapeplan.

Every error derives from :class:`ShapeplanError`; each leaf also subclasses the
matching builtin so that callers who only know ``ValueError`` still catch it.
Messages name the file, element, joint or property at fault and say what to do.
"""

from __future__ import annotations

__all__ = [
    "ShapeplanError",
    "ModelError",
    "SpecError",
    "ActuationError",
    "PropertyError",
    "TrajectoryError",
    "PlanningError",
    "InputError",
    "InfrastructureError",
]


class ShapeplanError(Exception):
    """Root of every error raised by shapeplan."""


class ModelError(ShapeplanError, ValueError):
    """A robot description (URDF) cannot be used: bad XML, bad element, bad value.

    Attributes:
        path: File the error is about, or ``None`` for in-memory input.
        element: The element at fault, e.g. ``"link 'pole'"`` or ``"joint 'x'"``.
        line: 1-based line number in ``path`` when known.
    """

    def __init__(self, message: str, *, path=None, element: str | None = None, line: int | None = None):
        self.path = path
        self.element = element
        self.line = line
        where = ""
        if path is not None:
            where = f"{path}"
            if line is not None:
                where += f":{line}"
            where += ": "
        super().__init__(where + message)


class SpecError(ModelError):
    """The shapeplan sidecar file (``*.shapeplan.toml``) is malformed or inconsistent."""


class ActuationError(ModelError):
    """The actuation of a model cannot be built (unknown joint, empty set, ...)."""


class PropertyError(ShapeplanError, ValueError):
    """A system lacks a property that the requested operation needs.

    Attributes:
        property_id: The property, ``"kinetic_symmetry"`` or ``"i"`` … ``"xi"``.
        reason: The checker's one-sentence reason.
    """

    def __init__(self, message: str, *, property_id: str | None = None, reason: str = ""):
        self.property_id = property_id
        self.reason = reason
        super().__init__(message)


class PlanningError(ShapeplanError, RuntimeError):
    """A planner could not produce a plan."""


class InputError(ShapeplanError, ValueError):
    """A value given by the caller is unusable: a time step, duration, period, impulse or parameter.

    Attributes:
        option: The parameter or CLI option at fault, e.g. ``"dt"`` or ``"--duration"``.
    """

    def __init__(self, message: str, *, option: str | None = None):
        self.option = option
        super().__init__(message)


class TrajectoryError(InputError):
    """A desired trajectory is malformed or not smooth enough (names where and which derivative).

    An :class:`InputError`: the trajectory is a value the caller gave.
    """


class InfrastructureError(ShapeplanError, RuntimeError):
    """What runs the work is gone: a Dask cluster with no worker left, or a scheduler that stopped answering.

    Not the robot's doing: a robustness study stops with what it finished kept in its file.
    """
