"""Poses of a two-wheeler in the plane along a motion, as configurations of its own model.

A plan or a rollout of a :class:`~shapeplan.model.differential.DifferentialDrive` holds the
axle midpoint, the heading, the pitch and (a plan) the arc length driven; the wheels' angles
are not coordinates of their own but follow from rolling without slip. A *pose* is the row

    (x [m], y [m], ψ [rad], θ [rad], σ [m]),

the first five entries of the plant's state (:mod:`shapeplan.loop.differential_simulation`):
the axle midpoint, the world heading, the pitch joint and the arc length. Each wheel's joint
angle is then

    φ_j = σ_j ((σ − d_j ψ) / r − θ),

with ``σ_j = ±1`` its axis along or against the axle, ``d_j`` [m] its offset along the axle and
``r`` [m] the wheel radius: integrating ``φ̇_j = σ_j ((s − d_j ω) / r − θ̇)`` from a start with
every angle zero. The configuration of ``drive.model`` (the file's tree on the floor) is
:meth:`~shapeplan.model.differential.DifferentialDrive.configuration` of those values.

The layout of the two records (:func:`plan_poses`, :func:`rollout_poses`) is the one the
differential planner and simulator write.
"""

from __future__ import annotations

import numpy as np

__all__ = ["POSE_COLUMNS", "in_plane", "arc_length", "wheel_angles", "plan_poses", "rollout_poses",
           "plane_configurations"]

#: The columns of a pose, with their units.
POSE_COLUMNS = ("x [m]", "y [m]", "psi [rad]", "theta [rad]", "sigma [m]")


def in_plane(record) -> bool:
    """Whether a plan or rollout is a two-wheeler's in the plane: its ``extra["drive"]`` is ``"differential"``."""
    extra = getattr(record, "extra", None)
    return isinstance(extra, dict) and extra.get("drive") == "differential"


def arc_length(t: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Arc length driven [m], (N,): the forward speed ``s`` [m/s] (N,) integrated over ``t`` [s] (N,)
    by the trapezoid rule, from 0 at ``t[0]``."""
    t, s = np.asarray(t, float), np.asarray(s, float)
    return np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(t))])


def wheel_angles(drive, poses: np.ndarray) -> np.ndarray:
    """The wheel joints' angles [rad], (N, 2) (left, right), of ``poses`` (N, 5) (module docstring)."""
    poses = np.asarray(poses, float)
    return drive.wheel_angles(poses[:, 4], poses[:, 2], poses[:, 3])


def plan_poses(y_desired: np.ndarray, q_x: np.ndarray, q_s: np.ndarray) -> np.ndarray:
    """Poses (N, 5) of a differential plan: the path ``y_desired`` (N, 2) [m], ``q_x = (σ, ψ)`` (N, 2)
    [m, rad], ``q_s = θ`` (N, 1) [rad]. The axle midpoint is put on the path itself (the plan's
    heading and arc length are that path's)."""
    y_desired, q_x, q_s = (np.asarray(a, float) for a in (y_desired, q_x, q_s))
    return np.column_stack([y_desired[:, 0], y_desired[:, 1], q_x[:, 1], q_s[:, 0], q_x[:, 0]])


def rollout_poses(t: np.ndarray, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Poses (N, 5) of a differential rollout: ``q = (x, y, ψ, θ)`` (N, 4) and ``dq = (s, ω, θ̇)``
    (N, 3) at times ``t`` [s] (N,); the arc length is :func:`arc_length` of ``s``."""
    q, dq = np.asarray(q, float), np.asarray(dq, float)
    return np.column_stack([q[:, :4], arc_length(t, dq[:, 0])])


def plane_configurations(drive, poses: np.ndarray) -> np.ndarray:
    """Pinocchio configurations (N, drive.model.nq) of ``poses`` (N, 5), the wheels rolled (module docstring).

    Args:
        drive: The robot's :class:`~shapeplan.model.differential.DifferentialDrive` (``system.differential``).
        poses: Rows ``(x, y, ψ, θ, σ)`` [m, m, rad, rad, m].

    Raises:
        ValueError: ``drive`` is None (a System loaded with the planar model) or ``poses`` is not (N, 5).
    """
    if drive is None:
        raise ValueError("the record is of a two-wheeler in the plane (extra['drive'] == 'differential') but the "
                         "System has no differential drive: load the robot without drive 'planar' (or with "
                         "[ground] drive = \"differential\")")
    poses = np.asarray(poses, float)
    if poses.ndim != 2 or poses.shape[1] != len(POSE_COLUMNS):
        raise ValueError(f"poses have shape {poses.shape}; expected (N, {len(POSE_COLUMNS)}): "
                         + ", ".join(POSE_COLUMNS))
    wheels = wheel_angles(drive, poses)
    return np.array([drive.configuration(x, y, psi, theta, phi) for (x, y, psi, theta, _), phi in zip(poses, wheels)])
