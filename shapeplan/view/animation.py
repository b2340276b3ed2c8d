"""A plan or a rollout turned into the frames the viewer plays, before any viewer exists.

The record is validated and resampled at the frame rate; every frame places each of the
robot's shapes (:mod:`.robot_geometry`) in the world, a rolling ball turning as rolling
without slip turns it, a two-wheeler in the plane driven on its drive's model (:mod:`.stage`); the desired and the planned or simulated output are drawn on the
floor; the camera frames it all (:mod:`.camera`). The result, :class:`_Playback`, is
everything the viewer is sent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..loop.rollout import Rollout
from ..model.system import System
from ..planning.shape_plan import ShapePlan
from .camera import _camera, _extent
from .robot_geometry import _drawables, _package_dirs
from .stage import _on_model, _Stage, _stage

__all__ = ["DESIRED_Z", "TRACE_Z", "MAX_FPS"]

#: Height of the desired path above the floor [m] (clear of the grid, below the trace).
DESIRED_Z = 0.002
#: Height of the planned or simulated output trace above the floor [m].
TRACE_Z = 0.004
#: Largest accepted frame rate [1/s].
MAX_FPS = 240.0

_DESIRED_COLOR = 0xF2F2F2  # near white: the reference
_TRACE_COLOR = 0xFF7F0E  # orange: what the plan or the robot did
_MAX_LINE_POINTS = 4000  # per path; finer than any screen, keeps the HTML small


@dataclass(frozen=True)
class _Playback:
    """Everything the viewer is sent, computed before any server is started.

    Attributes:
        root: Root node of the robot in the viewer.
        t: Record time of each frame [s], (F,), at ``fps`` from the record's first sample.
        drawables: The robot's shapes, (G,) :class:`~.robot_geometry._Drawable`.
        placements: World placement of each shape at each frame, (F, G, 4, 4).
        paths: Node name -> (points (K, 3) in [m], colour).
        centre: World point the camera orbits [m], (3,).
        camera: Camera position relative to ``centre`` in meshcat's Y-up camera frame [m], (3,).
        fps: Frames per second of the animation [1/s].
    """

    root: str
    t: np.ndarray
    drawables: tuple
    placements: np.ndarray
    paths: dict
    centre: np.ndarray
    camera: np.ndarray
    fps: float


def _record_arrays(system, record, fps) -> tuple[_Stage, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validate the inputs; return the stage (:mod:`.stage`), ``t`` (N,), its coordinates ``q`` (N, k),
    ``y_desired`` and the trace (N, p)."""
    if not isinstance(system, System):
        raise TypeError(f"system must be a shapeplan System (from shapeplan.load), got {type(system).__name__}")
    if not isinstance(record, (ShapePlan, Rollout)):
        raise TypeError(
            "record must be a ShapePlan (from shapeplan.planning.planner.plan) or a Rollout "
            f"(from shapeplan.loop.simulation.simulate), got {type(record).__name__}"
        )
    kind = type(record).__name__
    if record.robot != system.name:
        raise ValueError(f"the {kind} is for robot {record.robot!r}, not {system.name!r}")
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not (0 < fps <= MAX_FPS):
        raise ValueError(f"fps must be a number of frames per second in (0, {MAX_FPS:g}], got {fps!r}")
    if system.path is None and not system.urdf_xml:
        raise ValueError(f"{system.name} has no URDF text or file to read its visual geometry from")
    t = np.asarray(record.t, dtype=float)
    stage = _stage(system, record)
    q = stage.q
    y_desired = np.asarray(record.y_desired, dtype=float)
    trace = np.asarray(record.y_planned if isinstance(record, ShapePlan) else record.y, dtype=float)
    p = len(stage.output_axes)
    if t.ndim != 1 or q.shape[0] != t.size:
        raise ValueError(f"the {kind}'s t and q have shapes {t.shape} and {q.shape}; expected (N,) and "
                         f"(N, {q.shape[1]})")
    for name, y in (("y_desired", y_desired), ("output trace", trace)):
        if y.shape != (t.size, p):
            raise ValueError(f"the {kind}'s {name} has shape {y.shape}; expected ({t.size}, {p})")
    # a rollout that fell may end in a non-finite state: play it up to its last finite one
    finite = np.all(np.isfinite(q), axis=1) & np.isfinite(t)
    n_ok = t.size if finite.all() else int(np.argmin(finite))
    if n_ok < 2:
        raise ValueError(f"the {kind} has {n_ok} finite sample(s); at least 2 are needed to play it")
    t, q, y_desired, trace = t[:n_ok], q[:n_ok], y_desired[:n_ok], trace[:n_ok]
    if np.any(np.diff(t) <= 0):
        raise ValueError(f"the {kind}'s times are not strictly increasing")
    return stage, t, q, y_desired, trace


def _frames(stage: _Stage, t: np.ndarray, q: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Frame times [s] (F,) at ``fps`` over the record, and configurations (F, nq).

    The record's coordinates are interpolated linearly, then mapped to Pinocchio's
    configurations by the stage (the System's map, so continuous joints stay on their circle).
    """
    n_frames = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    tf = t[0] + np.arange(n_frames) / fps
    qf = np.column_stack([np.interp(tf, t, q[:, k]) for k in range(q.shape[1])])
    return tf, stage.to_configuration(qf)


def _joint_placements(model: pin.Model, configurations: np.ndarray) -> np.ndarray:
    """World placement of every joint at every configuration, (F, njoints, 4, 4)."""
    data = model.createData()
    out = np.empty((configurations.shape[0], model.njoints, 4, 4))
    for i, qf in enumerate(configurations):
        pin.forwardKinematics(model, data, qf)
        for j in range(model.njoints):
            out[i, j] = data.oMi[j].homogeneous
    return out


@dataclass(frozen=True)
class _Rolling:
    """A ball that rolls on the floor without slipping: the joint that carries it and its radius [m]."""

    joint: int
    radius: float


def _rolling_ball(system: System) -> _Rolling | None:
    """The joint of a ball whose angular velocity is the no-slip rolling ``ω = ẑ × v / r``, if any.

    A model can only hold the ball's orientation as joint angles (the bundled ballbot: a
    rotation about y by x/r, then about x by -y/r), which is right at the origin and turns
    about the wrong axes away from it: rolling is not integrable. The ball is recognised by
    its angular velocity at the origin, ``ẑ × v / r`` with ``v`` the output velocity (two
    ground-plane components), and its displayed orientation is then integrated from the
    rolling itself (:func:`_roll`).
    """
    if len(system.output_axes) != 2:
        return None  # a planar robot's wheel turns about one fixed axis: its joint angle is exact
    model, data = system.model, system.model.createData()
    pin.computeJointJacobians(model, data, system.to_configuration(np.zeros(system.n))[0])
    C = system.C
    target = np.vstack([-C[1], C[0], np.zeros(system.n)])  # ẑ × (v_x, v_y, 0) per unit radius
    scale = float(np.sum(target * target))
    found = None
    for j in range(1, model.njoints):
        W = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[3:] @ system.P
        k = float(np.sum(W * target)) / scale  # 1 / r
        if k > 0 and np.linalg.norm(W - k * target) <= 1e-9 * k * math.sqrt(scale):
            found = _Rolling(j, 1.0 / k)
    return found


def _roll(system: System, rolling: _Rolling, t: np.ndarray, q: np.ndarray, tf: np.ndarray,
          joints: np.ndarray) -> None:
    """Replace the ball joint's orientation in ``joints`` (F, njoints, 4, 4) by the rolled one.

    From the record's first sample, each step of the centre ``Δc`` turns the ball by
    ``exp(ẑ × Δc / r)`` (no slip, no spin about the vertical), exact for a centre moving on
    straight segments between samples; a frame between two samples turns on from the earlier.
    """
    model, data, j, r = system.model, system.model.createData(), rolling.joint, rolling.radius
    centres = np.empty((t.size, 3))
    for i, qi in enumerate(system.to_configuration(q)):
        pin.forwardKinematics(model, data, qi)
        centres[i] = data.oMi[j].translation
        if i == 0:
            start = data.oMi[j].rotation.copy()
    up = np.array([0.0, 0.0, 1.0])
    R = np.empty((t.size, 3, 3))
    R[0] = start
    for i in range(1, t.size):
        R[i] = pin.exp3(np.cross(up, centres[i] - centres[i - 1]) / r) @ R[i - 1]
    before = np.clip(np.searchsorted(t, tf, side="right") - 1, 0, t.size - 1)
    for f, i in enumerate(before):
        joints[f, j, :3, :3] = pin.exp3(np.cross(up, joints[f, j, :3, 3] - centres[i]) / r) @ R[i]


def _placements(model: pin.Model, drawables: list, joints: np.ndarray) -> np.ndarray:
    """World placement of every drawable at every frame, (F, G, 4, 4), from the joints' (F, njoints, 4, 4)."""
    out = np.empty((joints.shape[0], len(drawables), 4, 4))
    for g, d in enumerate(drawables):
        frame = model.frames[d.frame]
        out[:, g] = joints[:, frame.parentJoint] @ (frame.placement.homogeneous @ d.local)
    return out


def _on_floor(axes: tuple, y: np.ndarray, off_axis: np.ndarray, z: float) -> np.ndarray:
    """Ground-plane output (N, p) along world ``axes`` (p,) -> points (N, 3) [m] at height ``z``.

    Components the output does not track (y of a planar robot) are taken from ``off_axis``.
    """
    points = np.tile(np.asarray(off_axis, dtype=float), (y.shape[0], 1))
    for i, axis in enumerate(axes):
        points[:, "xy".index(axis)] = y[:, i]
    points[:, 2] = z
    step = max(1, math.ceil(y.shape[0] / _MAX_LINE_POINTS))
    return points[np.r_[np.arange(0, y.shape[0], step), y.shape[0] - 1]] if step > 1 else points


def _playback(system, record, fps, package_dirs) -> _Playback:
    """The :class:`_Playback` of ``record`` for ``system`` at ``fps`` [1/s]; ``package_dirs`` as for
    :func:`~.visualize.playback_html`."""
    stage, t, q, y_desired, trace = _record_arrays(system, record, fps)
    model = stage.model
    drawables = _on_model(_drawables(system, _package_dirs(package_dirs)), system.model, model)
    tf, configurations = _frames(stage, t, q, fps)
    joints = _joint_placements(model, configurations)
    rolling = None if stage.in_plane else _rolling_ball(system)
    if rolling is not None:
        _roll(system, rolling, t, q, tf, joints)
    placements = _placements(model, drawables, joints)
    data = model.createData()
    pin.framesForwardKinematics(model, data, configurations[0])
    off_axis = data.oMf[model.getFrameId(system.output_link)].translation
    trace_name = "planned" if isinstance(record, ShapePlan) else "simulated"
    paths = {
        "desired": (_on_floor(stage.output_axes, y_desired, off_axis, DESIRED_Z), _DESIRED_COLOR),
        trace_name: (_on_floor(stage.output_axes, trace, off_axis, TRACE_Z), _TRACE_COLOR),
    }
    centre, camera = _camera(np.concatenate([_extent(drawables, placements), *(pts for pts, _ in paths.values())]))
    root = system.name.replace("/", "_") or "robot"
    return _Playback(root=root, t=tf, drawables=tuple(drawables), placements=placements, paths=paths,
                     centre=centre, camera=camera, fps=float(fps))
