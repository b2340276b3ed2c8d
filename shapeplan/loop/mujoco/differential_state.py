"""A two-wheeler's state on MuJoCo in the :class:`~shapeplan.model.differential.DifferentialDrive`'s coordinates, and back.

The drive's pose is the axle midpoint ``(x, y)`` [m], the heading ``ψ`` and the pitch ``θ``
[rad]; its velocities ``ν = (s, ω, θ̇)``. On the drive's Pinocchio model, the body's rotation is

    R(ψ, θ) = R_z(ψ) R_0 exp(θ [u_b]),

with ``R_0`` the body's rotation at ``ψ = θ = 0`` and ``u_b`` the pitch joint's axis in the
body's frame (the pitch turns the body about the axle, the heading turns the axle about the
vertical). :class:`DifferentialReader` inverts that on MuJoCo's free body, after ``mj_forward``:

* ``(x, y)``: the scene's site at the axle midpoint (:attr:`~.scene.Scene.centre_site`, the
  System's output frame fixed in the body);
* ``ψ``: the azimuth of the axle axis ``u = R u_b`` (world) from its azimuth at ``ψ = 0``
  (``R_z(ψ)`` turns ``u``, the pitch does not), continued across ±π from the last reading;
* ``θ``: the angle of ``exp(θ [u_b]) = (R_z(ψ) R_0)ᵀ R`` about ``u_b``
  (``atan2(½ vee(A − Aᵀ)·u_b, (tr A − 1)/2)``);
* ``ω = ψ̇``: from ``u̇ = ω_b × u`` (``ω_b`` the body's angular velocity): the rate of ``u``'s azimuth;
* ``θ̇ = (ω_b − ψ̇ e_z)·u``;
* ``s``: the axle midpoint's velocity along the heading ``(cos ψ, sin ψ)``.

On a state the drive can take (both wheels on the floor, the axle level) every one is exact;
MuJoCo's soft contact tilts the axle by micro-radians, which :attr:`DifferentialReader.roll`
reports. The arc length ``σ`` is not a pose: the loop integrates ``s``.

:func:`write_differential_state` puts a drive state into MuJoCo: the body's pose and twist and
the wheels' angles and rates from the drive's kinematics (rolling without slip or side slip).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from . import require_mujoco
from .scene import Scene

__all__ = ["DifferentialReader", "write_differential_state"]


def _pose_frame(drive, scene: Scene) -> int:
    return drive.model.getFrameId(scene.body_frame, pin.FrameType.BODY)


class DifferentialReader:
    """The drive's state ``(x, y, ψ, θ, s, ω, θ̇)`` (7,) of MuJoCo's two-wheeler (module docstring).

    Args:
        drive: The :class:`~shapeplan.model.differential.DifferentialDrive`.
        scene: Its MuJoCo scene (:func:`~.scene.build_scene` of the System).
        psi_start: The heading [rad] the first reading is continued from (its ±π branch).

    Attributes:
        psi: The heading at the last reading [rad], continuous.
        roll: The axle axis's tilt from the horizontal at the last reading [rad] (0 on the drive's states).
    """

    def __init__(self, drive, scene: Scene, psi_start: float = 0.0):
        self.scene = scene
        model = drive.model
        data = model.createData()
        lean = model.getJointId(drive.lean)
        rate = np.zeros(model.nv)
        rate[model.joints[lean].idx_v] = 1.0
        pin.forwardKinematics(model, data, drive.configuration(0.0, 0.0, 0.0, 0.0), rate)
        pin.updateFramePlacements(model, data)
        R0 = data.oMf[_pose_frame(drive, scene)].rotation.copy()
        u0 = data.oMi[lean].rotation @ data.v[lean].angular  # the pitch axis, world
        u0 /= np.linalg.norm(u0)
        self._R0, self._u_b = R0, R0.T @ u0
        self._azimuth0 = math.atan2(u0[1], u0[0])
        self.psi, self.roll = float(psi_start), 0.0
        self._velocity = np.empty(6)

    def __call__(self, data) -> np.ndarray:
        """The state (7,) of ``data`` (an ``mujoco.MjData`` after ``mj_forward``)."""
        mujoco = require_mujoco()
        scene, u_b = self.scene, self._u_b
        R = data.xmat[scene.body].reshape(3, 3)
        u = R @ u_b
        psi = math.atan2(u[1], u[0]) - self._azimuth0
        psi = self.psi + math.remainder(psi - self.psi, 2.0 * math.pi)
        c, s = math.cos(psi), math.sin(psi)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        A = (Rz @ self._R0).T @ R
        vee = np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])
        theta = math.atan2(0.5 * float(vee @ u_b), 0.5 * (A[0, 0] + A[1, 1] + A[2, 2] - 1.0))
        mujoco.mj_objectVelocity(scene.model, data, mujoco.mjtObj.mjOBJ_SITE, scene.centre_site, self._velocity, 0)
        w, v = self._velocity[:3], self._velocity[3:]
        du = np.cross(w, u)
        horizontal = u[0] * u[0] + u[1] * u[1]
        omega = (u[0] * du[1] - u[1] * du[0]) / horizontal
        dtheta = float((w - np.array([0.0, 0.0, omega])) @ u)
        self.psi, self.roll = psi, math.asin(max(-1.0, min(1.0, float(u[2]))))
        x, y = data.site_xpos[scene.centre_site][:2]
        return np.array([x, y, psi, theta, v[0] * c + v[1] * s, omega, dtheta])


def write_differential_state(drive, scene: Scene, data, state: np.ndarray, wheel_angles=(0.0, 0.0)) -> None:
    """Set ``data`` (an ``mujoco.MjData``) to the drive's state ``(x, y, ψ, θ, s, ω, θ̇)`` (7,); ``mj_forward`` it.

    The free joint takes the body's pose and twist of the drive's model at that state, each wheel
    joint its angle ``wheel_angles`` (2,) [rad] (left, right) and its rate of rolling without slip.
    """
    mujoco = require_mujoco()
    state = np.asarray(state, float)
    x, y, psi, theta = state[:4]
    model, mj = drive.model, scene.model
    pdata = model.createData()
    q = drive.configuration(x, y, psi, theta, wheel_angles)
    v = drive.joint_velocities(psi, state[4:7])
    pin.forwardKinematics(model, pdata, q, v)
    frame = _pose_frame(drive, scene)
    pose = pin.updateFramePlacement(model, pdata, frame)
    twist = pin.getFrameVelocity(model, pdata, frame, pin.LOCAL_WORLD_ALIGNED)
    mujoco.mj_resetData(mj, data)
    free = mj.body_jntadr[scene.body]
    a, d = mj.jnt_qposadr[free], mj.jnt_dofadr[free]
    quat = pin.Quaternion(pose.rotation)
    data.qpos[a : a + 7] = [*pose.translation, quat.w, quat.x, quat.y, quat.z]
    data.qvel[d : d + 3] = twist.linear  # a free joint: the origin's velocity in the world, the rotation's in the body
    data.qvel[d + 3 : d + 6] = pose.rotation.T @ twist.angular
    for wheel, angle in zip(drive.wheels, wheel_angles):
        joint = mj.joint(wheel.joint).id
        data.qpos[mj.jnt_qposadr[joint]] = angle
        data.qvel[mj.jnt_dofadr[joint]] = v[model.joints[model.getJointId(wheel.joint)].idx_v]
    mujoco.mj_forward(mj, data)
