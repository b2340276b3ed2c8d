"""A two-wheeler's state in its URDF's terms and in its drive's coordinates in the plane: both ways.

A System whose wheels steer (``system.differential``, a
:class:`~shapeplan.model.differential.DifferentialDrive`) moves in the plane: its state is the
drive's Pinocchio configuration ``q`` (nq,) and velocity ``v`` (nv,) of ``drive.model``, whose
joints are ``plane_x``, ``plane_y`` [m] (the axle midpoint on the floor), ``heading`` [rad] (the
world heading is the joint's plus ``drive.heading_offset``), the pitch joint ``drive.lean``
[rad] and the two wheel joints [rad]. :func:`state_from_urdf` reads that state off what a
simulator or a robot knows in the URDF's terms, :func:`urdf_state` gives the file's view of it,
:func:`urdf_efforts` the wheel torques as the file's joint efforts, and :func:`drive_state` the
path follower's state ``X = (x, y, ψ, θ, s, ω, θ̇)`` (7,) of ``(q, v)``.

Conventions (those of :mod:`shapeplan.model.urdf_state`, for what they share):

* ``positions[name]``, ``velocities[name]``: a joint's angle [rad] or travel [m] and its rate,
  about or along its own axis, from its origin; a joint the mapping does not name is at 0,
  or where the System holds it if it locks it (a wheel-legged robot's crouched legs).
* ``root_pose``: the root link's pose in the world, a 4×4 homogeneous transform or
  ``(x, y, z, qx, qy, qz, qw)``; ``root_twist``: the root link origin's linear velocity and the
  root's angular velocity, both in world axes, (6,) [m/s, rad/s] (default at rest). The root
  link is the free body: the file's root, or where a file roots a ``world`` link with a
  ``floating`` joint (Drake's style), that joint's child.
* The world's z axis is up and the floor is ``z = 0`` where the model stands (its axle midpoint
  at the wheel radius above it, as the model was loaded).
* The heading ``ψ`` (the forward direction ``(cos ψ, sin ψ)``) is the turn about the vertical of
  the axle axis (the pitch joint's) from its direction at ``ψ = 0``: a coordinate, read within
  (−π, π]; a continuing heading's turns are the caller's to count. The pitch ``θ`` is the rotation about
  the axle from the model's own zero, so that the root's rotation is ``R = R_z(ψ) R_0 exp(θ [u_b])``
  (``R_0`` the root's rotation at ``ψ = θ = 0``, ``u_b`` the axle axis in the root's frame); the
  axle midpoint's horizontal position is ``(x, y)``.
* What the model cannot represent is measured, dropped within a tolerance and refused beyond
  it, with the value and the tolerance in the message: the axle's **roll** (its axis's tilt from
  the horizontal, ``asin(u_z)`` [rad], at most ``max_roll``) and the axle midpoint's **height**
  off where the model stands (at most ``max_height`` [m]). A simulator's soft contact tilts and
  sinks a little; a state off by more is not a two-wheeler on the floor. Their rates (a roll
  rate, a vertical velocity) are left out likewise. :func:`off_plane` reports both.
* Velocities: ``v``'s ``plane_x`` and ``plane_y`` entries are the axle midpoint's horizontal
  velocity (a side slip stays visible in them), ``heading`` the yaw rate ``ω`` (the rate of the
  axle axis's azimuth), ``lean`` the pitch rate ``θ̇ = (w − ω e_z)·u``, all from the root twist;
  each wheel's entry is the wheel joint's measured rate, so a wheel that slips is visible too.
  The independent velocities ``ν = (s, ω, θ̇)`` the controller uses come from the root twist
  alone: ``s = (ẋ, ẏ)·(cos ψ, sin ψ)`` (:func:`drive_state`).
* Joints the drive holds (a sidecar's locked legs, fixed joints) must be at the values the model
  holds them at: a link that the state puts elsewhere relative to the root than the model does
  is refused with the misfit and the link.
* ``urdf_efforts``: wheel ``j``'s torque ``τ_j`` [N m] (about the axle axis, forward positive, on
  the wheel against the body) is the effort ``wheel.sign × τ_j`` on its joint, in the joint's own
  axis and sign. It does not depend on the state.
* A continuous wheel joint's angle is its (cos, sin) in ``q``: :func:`urdf_state` reports it
  within (−π, π].
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from ..errors import InputError
from .differential import HEADING, PLANE_X, PLANE_Y
from .free_root import find_free_root
from .urdf_state import (ROUND_TRIP_TOL, UrdfState, _cross, _file, _file_links, _file_view, _Kinematics, _pose,
                         _vector,
                         check_joint_names)

__all__ = ["state_from_urdf", "urdf_state", "urdf_efforts", "drive_state", "off_plane", "MAX_ROLL", "MAX_HEIGHT"]

#: Default largest roll of the axle [rad] :func:`state_from_urdf` drops (0.05 rad ≈ 2.9°).
MAX_ROLL = 0.05
#: Default largest height of the axle midpoint off where the model stands [m] it drops.
MAX_HEIGHT = 0.01


class _Plane:
    """What the maps need of a drive, read once from its model at ``ψ = θ = 0``."""

    def __init__(self, system):
        drive = system.differential
        description = _file(system)
        free = find_free_root(description)
        self.drive, self.description = drive, description
        #: the free body: the file's root link, or the child of its ``floating`` joint from ``world``
        self.root = description.root if free is None else free.link
        #: links the drive does not have (a ``world`` link), and where the file's root is from the free body's pose
        self.removed = set(free.removed_links) if free is not None else set()
        self.root_offset = (pin.SE3(free.pose).inverse() if free is not None and free.removed_joints
                            else pin.SE3.Identity())
        model = drive.model
        self.index = {name: model.joints[model.getJointId(name)].idx_v
                      for name in (PLANE_X, PLANE_Y, HEADING, drive.lean, *drive.input_names)}
        self.iq = {name: model.joints[model.getJointId(name)].idx_q for name in (HEADING, drive.lean)}
        kin = _DriveKinematics(drive)
        rate = np.zeros(model.nv)
        rate[self.index[drive.lean]] = 1.0
        kin.at_full(drive.configuration(0.0, 0.0, 0.0, 0.0), rate)
        lean = model.getJointId(drive.lean)
        root = kin.pose(self.root)
        axle = kin.data.oMi[lean].rotation @ kin.data.v[lean].angular  # the pitch axis, world
        axle /= np.linalg.norm(axle)
        centre = kin.data.oMf[model.getFrameId(system.model.frames[system.output_frame].name)].translation
        self.R0, self.u_b = root.rotation.copy(), root.rotation.T @ axle
        self.azimuth0 = math.atan2(axle[1], axle[0])
        self.centre_in_root = root.actInv(centre)  # the axle midpoint is on the pitch axis: fixed in the root
        self.height0 = float(centre[2])
        turned = -drive.heading_offset  # the heading joint at ψ = 0
        c, s = math.cos(turned), math.sin(turned)
        #: the axle midpoint's horizontal offset from the plane joints' origin, in the heading joint's frame
        self.centre_in_heading = np.array([c * centre[0] + s * centre[1], -s * centre[0] + c * centre[1]])
        self.kin = kin


class _DriveKinematics(_Kinematics):
    """The drive model's link frames at one ``(q, v)`` (nq,), (nv,)."""

    def __init__(self, drive):
        self.model = drive.model
        self.data = self.model.createData()

    def at_full(self, q: np.ndarray, v: np.ndarray) -> None:
        self.q_full = q
        pin.forwardKinematics(self.model, self.data, q, v)
        pin.updateFramePlacements(self.model, self.data)


#: Each differential System's :class:`_Plane`, built once.
_PLANES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _plane(system) -> _Plane:
    if system.differential is None:
        raise InputError(f"{system.name} does not steer with its wheels (no differential drive): its state is the "
                         "System's own (shapeplan.model.urdf_state)", option="system")
    plane = _PLANES.get(system)
    if plane is None:
        plane = _PLANES[system] = _Plane(system)
    return plane


def _rotation_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _pose_on_floor(plane: _Plane, T: pin.SE3) -> tuple[float, float, float, float, float, float]:
    """``(x, y, ψ, θ, roll, height)`` of the root's pose ``T`` (module docstring)."""
    R = T.rotation
    u = R @ plane.u_b
    psi = math.remainder(math.atan2(u[1], u[0]) - plane.azimuth0, 2.0 * math.pi)
    A = (_rotation_z(psi) @ plane.R0).T @ R
    vee = np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])
    theta = math.atan2(0.5 * float(vee @ plane.u_b), 0.5 * (A[0, 0] + A[1, 1] + A[2, 2] - 1.0))
    centre = T.act(plane.centre_in_root)
    offset = _rotation_z(psi - plane.drive.heading_offset)[:2, :2] @ plane.centre_in_heading
    roll = math.asin(max(-1.0, min(1.0, float(u[2]))))
    return (float(centre[0] - offset[0]), float(centre[1] - offset[1]), psi, theta, roll,
            float(centre[2]) - plane.height0)


def off_plane(system, root_pose) -> tuple[float, float]:
    """``(roll [rad], height [m])`` of the root's pose (4×4 or (7,)): what the drive cannot represent."""
    _, _, _, _, roll, height = _pose_on_floor(_plane(system), _pose(root_pose))
    return roll, height


def _rate(joint: str, value) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InputError(f"joint '{joint}''s value must be a number [rad or rad/s], got {value!r}"[:300],
                         option="positions") from None
    if not math.isfinite(out):
        raise InputError(f"joint '{joint}''s value must be finite, got {out}", option="positions")
    return out


def state_from_urdf(system, positions: Mapping, velocities: Mapping | None = None, *, root_pose=None,
                    root_twist=None, max_roll: float = MAX_ROLL,
                    max_height: float = MAX_HEIGHT) -> tuple[np.ndarray, np.ndarray]:
    """The drive's Pinocchio configuration (nq,) and velocity (nv,) of a state the file's way (module docstring).

    Args:
        positions: Joint name -> angle [rad] or travel [m]: the wheel joints' angles, and any held joint's.
        velocities: Joint name -> rate [rad/s or m/s]: the wheel joints' measured rates.
        root_pose: The root link's pose in the world, 4×4 or ``(x, y, z, qx, qy, qz, qw)``.
        root_twist: The root link origin's linear velocity and the root's angular velocity, world axes (6,).
        max_roll: Largest roll of the axle [rad] dropped; a larger one is refused.
        max_height: Largest height of the axle midpoint off the floor's [m] dropped; a larger one is refused.

    Raises:
        InputError: A name is not a joint of the file, a value has the wrong form, the roll or the
            height exceeds its tolerance (the message gives both), or a joint the model holds is
            not at its value (the message names the link and the misfit).
    """
    plane = _plane(system)
    drive, description = plane.drive, plane.description
    velocities = {} if velocities is None else velocities
    check_joint_names(description, positions, velocities)
    for option, limit in (("max_roll", max_roll), ("max_height", max_height)):
        if not isinstance(limit, (int, float)) or not limit >= 0:
            raise InputError(f"{option} must be a non-negative number, got {limit!r}", option=option)
    links = _file_links(system, description, positions, velocities, *_file_root(plane, root_pose, root_twist))
    T, v_o, w = links[plane.root]
    x, y, psi, theta, roll, height = _pose_on_floor(plane, T)
    if abs(roll) > max_roll or abs(height) > max_height:
        raise InputError(
            f"the state is not {system.name} on the floor: its axle rolls {roll:.3g} rad (at most {max_roll:g} rad "
            f"dropped) and its midpoint is {height:.3g} m above where the model stands (at most {max_height:g} m "
            "dropped). Give the root's pose with the floor at z = 0, or pass max_roll / max_height", option="root_pose")
    wheels = [_rate(wheel.joint, positions.get(wheel.joint, 0.0)) for wheel in drive.wheels]
    q = drive.configuration(x, y, psi, theta, wheels)
    # the velocities, from the root twist: the axle midpoint's, the axle axis's azimuth rate, the pitch rate
    u = T.rotation @ plane.u_b
    du = _cross(w, u)
    omega = (u[0] * du[1] - u[1] * du[0]) / (u[0] * u[0] + u[1] * u[1])
    centre = T.act(plane.centre_in_root)
    v_centre = v_o + _cross(w, centre - T.translation)
    offset = _rotation_z(psi - drive.heading_offset)[:2, :2] @ plane.centre_in_heading
    i = plane.index
    v = np.zeros(drive.model.nv)
    v[i[PLANE_X]] = v_centre[0] + omega * offset[1]  # the plane joints' origin: the midpoint less the turned offset
    v[i[PLANE_Y]] = v_centre[1] - omega * offset[0]
    v[i[HEADING]] = omega
    v[i[drive.lean]] = float((w - np.array([0.0, 0.0, omega])) @ u)
    for wheel in drive.wheels:
        v[i[wheel.joint]] = _rate(wheel.joint, velocities.get(wheel.joint, 0.0))
    _check_held(system, plane, links, q, velocities)
    return q, v


def _file_root(plane: _Plane, root_pose, root_twist) -> tuple:
    """The pose and twist of the file's root link from the free body's (the same where the root is the body)."""
    if root_pose is None or plane.root == plane.description.root:
        return root_pose, root_twist
    body = _pose(root_pose)
    root = body * plane.root_offset
    if root_twist is None:
        return root.homogeneous, None
    twist = _vector(root_twist, 6, "root_twist")
    linear = twist[:3] + _cross(twist[3:], root.translation - body.translation)
    return root.homogeneous, np.concatenate([linear, twist[3:]])


def _check_held(system, plane: _Plane, links: dict, q: np.ndarray, velocities: Mapping) -> None:
    """Refuse a state whose links, relative to the root, are not where the drive's model holds them."""
    kin = plane.kin
    kin.at_full(q, np.zeros(plane.drive.model.nv))
    T_root = kin.pose(plane.root)
    file_root = links[plane.root][0]
    worst, where = 0.0, None
    for link, (T_link, _, _) in links.items():
        if link == plane.root or link in plane.removed or not kin.model.existFrame(link, pin.BODY):
            continue
        model_relative = T_root.actInv(kin.pose(link))
        file_relative = file_root.actInv(T_link)
        misfit = float(np.abs(pin.log6(model_relative.actInv(file_relative)).vector).max())
        if misfit > worst:
            worst, where = misfit, link
    if worst > ROUND_TRIP_TOL:
        raise InputError(f"the state does not fit {system.name}: link '{where}' is {worst:.3g} (m or rad) from where "
                         f"the model holds it relative to link '{plane.root}' (a locked or fixed joint is not at its "
                         "value)", option="positions")
    moving = {name for name in (w.joint for w in plane.drive.wheels)}
    held = sorted(name for name, rate in velocities.items()
                  if name not in moving and np.abs(np.asarray(rate, float)).max(initial=0.0) > ROUND_TRIP_TOL)
    if held:
        raise InputError(f"joint(s) {', '.join(held)} of {system.name} are held by its model (locked or fixed): "
                         "their rates must be 0", option="velocities")


def urdf_state(system, q, v) -> UrdfState:
    """The file's view of the drive's state ``q`` (nq,), ``v`` (nv,): joint values and rates, root pose and twist."""
    plane = _plane(system)
    model = plane.drive.model
    q, v = _vector(q, model.nq, "q"), _vector(v, model.nv, "v")
    kin = plane.kin
    kin.at_full(q, v)
    return _file_view(kin, plane.description, floating=True, root=plane.root)


def urdf_efforts(system, tau, q=None) -> dict[str, float]:
    """The wheel torques ``tau`` (2,) [N m] (left, right) as efforts on the wheel joints: ``{joint: sign τ_j}``.

    ``q`` is accepted for the planar map's signature and not used: the efforts do not depend on the state.
    """
    drive = _plane(system).drive
    tau = _vector(tau, 2, "tau")
    return {wheel.joint: float(wheel.sign * t) for wheel, t in zip(drive.wheels, tau)}


def drive_state(drive, q, v) -> np.ndarray:
    """The path follower's state ``X = (x, y, ψ, θ, s, ω, θ̇)`` (7,) of the drive's ``q`` (nq,), ``v`` (nv,).

    ``x, y`` [m] the plane joints, ``ψ`` the world heading and ``θ`` the pitch [rad] from ``q``;
    ``s = (ẋ, ẏ)·(cos ψ, sin ψ)`` [m/s], ``ω`` the heading joint's rate and ``θ̇`` the pitch
    joint's [rad/s] from ``v`` (the wheels' rates are not used: they follow from ``ν`` when rolling).
    """
    model = drive.model
    q, v = _vector(q, model.nq, "q"), _vector(v, model.nv, "v")
    index = _INDICES.get(drive)
    if index is None:
        index = _INDICES[drive] = _state_index(drive)
    (ix, iy, ih, il), (qx, qy, qh, ql) = index
    psi = float(q[qh]) + drive.heading_offset
    c, s = math.cos(psi), math.sin(psi)
    return np.array([q[qx], q[qy], psi, q[ql], v[ix] * c + v[iy] * s, v[ih], v[il]])


#: Each drive's (velocity, configuration) indices of its plane, heading and pitch joints.
_INDICES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _state_index(drive) -> tuple[tuple[int, ...], tuple[int, ...]]:
    model = drive.model
    joints = [model.joints[model.getJointId(name)] for name in (PLANE_X, PLANE_Y, HEADING, drive.lean)]
    if any(j.nq != 1 or j.nv != 1 for j in joints):
        raise InputError("the drive's plane, heading and pitch joints must be one-coordinate joints", option="q")
    return tuple(j.idx_v for j in joints), tuple(j.idx_q for j in joints)
