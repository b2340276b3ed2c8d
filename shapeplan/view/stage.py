"""The model a plan or a rollout is played on, and how the record's coordinates become its configurations.

Most records are played on the System's own model: the record's coordinates ``q`` (N, n) are
interpolated between samples and mapped by :meth:`~shapeplan.model.system.System.to_configuration`.
A two-wheeler's record in the plane (``extra["drive"] == "differential"``) is played on its
drive's model (``system.differential.model``: the file's tree on the floor, with ``plane_x``,
``plane_y`` and ``heading`` above it): its coordinates are the poses ``(x, y, ψ, θ, σ)``
(:mod:`shapeplan.model.plane_poses`), interpolated the same way, and each frame's wheel angles
follow from the interpolated arc length, heading and pitch, so both wheels spin at their own
rates. The drive's model keeps the file's link and frame names, so the robot's shapes, read for
the System's model, are moved onto it by name.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..model.plane_poses import in_plane, plan_poses, plane_configurations, rollout_poses
from ..model.system import System
from ..planning.shape_plan import ShapePlan

__all__: list[str] = []


@dataclass(frozen=True)
class _Stage:
    """Where and how a record is played.

    Attributes:
        model: The Pinocchio model the robot is drawn on.
        q: The record's coordinates at its samples, (N, k), interpolated linearly between them.
        to_configuration: Coordinates (F, k) -> configurations of ``model`` (F, model.nq).
        output_axes: World axis (``"x"`` or ``"y"``) of each output component.
        in_plane: Whether this is a two-wheeler's record in the plane (its own wheels roll; no ball does).
    """

    model: pin.Model
    q: np.ndarray
    to_configuration: Callable[[np.ndarray], np.ndarray]
    output_axes: tuple
    in_plane: bool


def _stage(system: System, record) -> _Stage:
    """The :class:`_Stage` of ``record`` for ``system``; ValueError if the record's arrays do not fit."""
    kind = type(record).__name__
    if not in_plane(record):
        q = np.asarray(record.q, dtype=float)
        if q.ndim != 2 or q.shape[1] != system.n:
            raise ValueError(f"the {kind}'s q has shape {q.shape}; expected (N, {system.n})")
        return _Stage(system.model, q, system.to_configuration, tuple(system.output_axes), False)
    drive = system.differential
    if drive is None:
        raise ValueError(f"the {kind} is of a two-wheeler in the plane (extra['drive'] == 'differential') but "
                         f"{system.name} was loaded with the planar model: load it without drive 'planar'")
    if isinstance(record, ShapePlan):
        arrays = {"q_x": (record.q_x, 2), "q_s": (record.q_s, 1), "y_desired": (record.y_desired, 2)}
    else:
        arrays = {"q": (record.q, 4), "dq": (record.dq, 3)}
    n = np.asarray(record.t).size
    for name, (value, width) in arrays.items():
        if np.shape(value) != (n, width):
            raise ValueError(f"the {kind}'s {name} has shape {np.shape(value)}; a two-wheeler's in the plane is "
                             f"({n}, {width})")
    poses = (plan_poses(record.y_desired, record.q_x, record.q_s) if isinstance(record, ShapePlan)
             else rollout_poses(record.t, record.q, record.dq))
    return _Stage(drive.model, poses, lambda p: plane_configurations(drive, p), ("x", "y"), True)


def _on_model(drawables: list, source: pin.Model, target: pin.Model) -> list:
    """The drawables read for ``source`` fixed to the frames of the same names in ``target``."""
    if target is source:
        return drawables
    out = []
    for d in drawables:
        frame = source.frames[d.frame]
        found = target.getFrameId(frame.name, frame.type) if target.existFrame(frame.name, frame.type) else (
            target.getFrameId(frame.name) if target.existFrame(frame.name) else None)
        if found is None:
            raise ValueError(f"frame '{frame.name}' of link '{d.link}' is not in the model the record plays on")
        out.append(dataclasses.replace(d, frame=found))
    return out
