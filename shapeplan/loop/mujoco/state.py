"""MuJoCo's state in the System's coordinates, and back: what the robot's sensors would read.

The System's coordinates ``x = (q, q̇)`` (2n,) are recovered from kinematics, never from
MuJoCo's joint layout:

* a free body (:class:`FreeBodyReader`): the tracked output's ground-plane position (the site at
  the contact's centre, :attr:`~.scene.Scene.centre_site`) and the body's tilt (the world
  components, along the output's axes, of the body axis that is vertical upright) are ``2p``
  functions of ``q`` (``p = n/2`` outputs); Newton's method on the System's Pinocchio model
  solves them for ``q`` from where the last readings' velocity and acceleration take its answer
  (two iterations a period), and their rates, linear in ``q̇`` through the same Jacobian, give
  ``q̇``. The body's spin about the vertical, which the model does not have, changes neither;
* a rail (:class:`RailReader`): the joints are the file's, so ``q = P⁺ (u − u0)`` with ``u``
  MuJoCo's joint positions (a hinge's angle counts its turns) and ``q̇ = P⁺ v``.

:func:`write_state` puts a state ``(q, q̇)`` into MuJoCo: the body's pose and twist from the
model's kinematics, and a ball or wheel rolling without slip at that state.

Read after ``mj_forward`` (or ``mj_kinematics`` and ``mj_comVel``): right after ``mj_step`` the
positions MuJoCo reports are one step stale.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ...model.system import System
from . import require_mujoco
from .scene import Scene

__all__ = ["FreeBodyReader", "RailReader", "state_reader", "write_state"]

#: Newton's method stops after a step below this [rad or m]: converging quadratically, it then stands within about
#: the step's square of the answer, and the velocities, solved with that step's Jacobian, within 1e-9 of theirs.
NEWTON_TOL = 1e-9
#: Newton iterations allowed in one reading.
NEWTON_ITERATIONS = 8


def state_reader(system: System, scene: Scene, q_start: np.ndarray, period: float):
    """The reader of ``scene``'s state: :class:`RailReader` on a rail, else :class:`FreeBodyReader`.

    ``q_start`` (n,) is the first state read, ``period`` [s] the time between readings.
    """
    return RailReader(system, scene) if scene.kind == "rail" else FreeBodyReader(system, scene, q_start, period)


class RailReader:
    """``x = (q, q̇)`` of a rail robot from MuJoCo's joint positions and velocities."""

    def __init__(self, system: System, scene: Scene):
        model = system.model
        self._P_inv = np.linalg.pinv(system.P)
        self._u0 = pin.difference(model, pin.neutral(model), system.configuration(np.zeros(system.n)))
        self._qpos = np.array([scene.model.jnt_qposadr[scene.model.dof_jntid[i]] for i in scene.joint_velocity_index])
        self._qvel = scene.joint_velocity_index
        self.yaw = 0.0  # a rail does not turn

    def __call__(self, data) -> np.ndarray:
        """``x`` (2n,) of ``data`` (an ``mujoco.MjData`` after ``mj_forward``)."""
        u = data.qpos[self._qpos]
        return np.concatenate([self._P_inv @ (u - self._u0), self._P_inv @ data.qvel[self._qvel]])


class FreeBodyReader:
    """``x = (q, q̇)`` of a free body from its tilt and the contact's centre (module docstring).

    Each reading starts Newton's method where the last two readings' velocity and acceleration take
    the last answer over ``period`` [s] (the first, at ``q_start``), a few micrometres from this one's.

    Attributes:
        yaw: The body's heading at the last reading [rad]: how far it spun about the vertical,
            which the model does not do (the heading of its x axis, from the start's).
    """

    def __init__(self, system: System, scene: Scene, q_start: np.ndarray, period: float):
        self.system, self.scene, self._period = system, scene, float(period)
        model = system.model
        self._model, self._data = model, model.createData()
        self._body = model.getFrameId(scene.body_frame, pin.FrameType.BODY)
        axes = [("x", "y").index(a) for a in system.output_axes]
        self._axes = np.array(axes)
        self._P = system.P
        self.q = np.asarray(q_start, float).copy()
        self.dq = self._dq_before = np.zeros(system.n)
        self._dt = 0.0
        pin.framesForwardKinematics(model, self._data, system.configuration(np.zeros(system.n)))
        upright = self._data.oMf[self._body].rotation
        self._up = upright.T @ np.array([0.0, 0.0, 1.0])  # the body axis that is vertical upright, body frame
        self._forward = upright.T @ np.array([1.0, 0.0, 0.0])
        self._heading0: float | None = None
        self.yaw = 0.0
        self._velocity = np.empty(6)

    def _features(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Output position and body tilt along the output's axes (2p,) at ``q``, and their Jacobian (2p, n)."""
        model, data, system, axes = self._model, self._data, self.system, self._axes
        pin.computeJointJacobians(model, data, system.configuration(q))
        pin.updateFramePlacements(model, data)
        up = data.oMf[self._body].rotation @ self._up
        J_out = pin.getFrameJacobian(model, data, system.output_frame, pin.LOCAL_WORLD_ALIGNED)
        J_turn = pin.getFrameJacobian(model, data, self._body, pin.LOCAL_WORLD_ALIGNED)
        J = np.vstack([J_out[axes], (pin.skew(up) @ J_turn[3:])[axes]])  # d(up)/dt = ω × up = −up × ω
        J[len(axes):] *= -1.0
        f = np.concatenate([data.oMf[system.output_frame].translation[axes], up[axes]])
        return f, J @ self._P

    def __call__(self, data) -> np.ndarray:
        """``x`` (2n,) of ``data`` (an ``mujoco.MjData`` after ``mj_forward``); nan if Newton's method fails."""
        mujoco = require_mujoco()
        scene, axes = self.scene, self._axes
        R = data.xmat[scene.body].reshape(3, 3)
        up = R @ self._up
        measured = np.concatenate([data.site_xpos[scene.centre_site][axes], up[axes]])
        # where the last readings' velocity and acceleration took it: micrometres away
        q = self.q + self._dt * (1.5 * self.dq - 0.5 * self._dq_before)
        for _ in range(NEWTON_ITERATIONS):
            f, J = self._features(q)
            step = np.linalg.solve(J, f - measured)
            q = q - step
            if np.abs(step).max() <= NEWTON_TOL:
                break
        else:  # the pose has left the model's reach (the robot lies on the floor): a state that is no number
            return np.full(2 * self.system.n, np.nan)
        mujoco.mj_objectVelocity(scene.model, data, mujoco.mjtObj.mjOBJ_SITE, scene.centre_site, self._velocity, 0)
        w, v = self._velocity[:3], self._velocity[3:]
        turning = np.array([w[1] * up[2] - w[2] * up[1], w[2] * up[0] - w[0] * up[2]])  # (ω × up)[:2]
        # J from before the last step, at most NEWTON_TOL from q: the velocities' relative error is of that order
        dq = np.linalg.solve(J, np.concatenate([v[axes], turning[axes]]))
        self._dq_before = self.dq if self._dt else dq
        self.q, self.dq, self._dt = q, dq, self._period
        forward = R @ self._forward
        heading = math.atan2(forward[1], forward[0])
        if self._heading0 is None:
            self._heading0 = heading
        self.yaw = math.remainder(heading - self._heading0, 2 * math.pi)
        return np.concatenate([q, self.dq])


def write_state(system: System, scene: Scene, data, q: np.ndarray, dq: np.ndarray) -> None:
    """Set ``data`` (an ``mujoco.MjData``) to the System's state ``q``, ``q̇`` (n,) each; refresh it (``mj_forward``).

    A free body takes the model's pose and twist of its body; its ball or wheels the joint
    positions of the file's reference pose and the velocities of rolling without slip. A rail
    robot takes the joints' positions and velocities.
    """
    mujoco = require_mujoco()
    model, mj = system.model, scene.model
    qf, v = system.configuration(np.asarray(q, float)), system.P @ np.asarray(dq, float)
    mujoco.mj_resetData(mj, data)
    if scene.kind == "rail":
        u = pin.difference(model, pin.neutral(model), qf)
        for i, dof in enumerate(scene.joint_velocity_index):
            data.qpos[mj.jnt_qposadr[mj.dof_jntid[dof]]] = u[i]
            data.qvel[dof] = v[i]
        mujoco.mj_forward(mj, data)
        return
    pdata = model.createData()
    pin.forwardKinematics(model, pdata, qf, v)
    pin.updateFramePlacements(model, pdata)
    frame = model.getFrameId(scene.body_frame, pin.FrameType.BODY)
    pose = pdata.oMf[frame]
    twist = pin.getFrameVelocity(model, pdata, frame, pin.LOCAL_WORLD_ALIGNED)
    free = mj.body_jntadr[scene.body]
    a = mj.jnt_qposadr[free]
    quat = pin.Quaternion(pose.rotation)
    data.qpos[a : a + 7] = [*pose.translation, quat.w, quat.x, quat.y, quat.z]
    mujoco.mj_forward(mj, data)
    # the body's twist, and each contact turning as it rolls: ω = e_z × v_centre / r
    rows, targets = [], []
    jacp, jacr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
    mujoco.mj_jacBody(mj, data, jacp, jacr, scene.body)
    rows += [jacp.copy(), jacr.copy()]
    targets += [twist.linear, twist.angular]
    for body in scene.contact_bodies:
        centre = pin.getFrameVelocity(model, pdata, model.getFrameId(mj.body(body).name, pin.FrameType.BODY),
                                      pin.LOCAL_WORLD_ALIGNED).linear
        mujoco.mj_jacBody(mj, data, jacp, jacr, body)
        rows.append(jacr.copy())
        targets.append(np.cross([0.0, 0.0, 1.0], centre) / scene.radius_m)
    data.qvel[:] = np.linalg.lstsq(np.vstack(rows), np.concatenate(targets), rcond=None)[0]
    mujoco.mj_forward(mj, data)
