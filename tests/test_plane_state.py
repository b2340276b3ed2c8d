"""A two-wheeler's own state and efforts against its drive's coordinates in the plane, and the loop through them.

Pinocchio's own kinematics and dynamics of the file judge: a free-flyer model built from the
file as the project reads it (``read_description(path).xml``: the file with Pinocchio's gaps
filled, its free body moved by the free flyer), which never sees the drive's model.
"""

from __future__ import annotations

import importlib.util
import math
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import shapeplan
from shapeplan.errors import InputError
from shapeplan.model.description import read_description
from shapeplan.model.free_root import find_free_root
from shapeplan.model.plane_state import MAX_HEIGHT, MAX_ROLL, drive_state, off_plane

FIXTURES = Path(__file__).parent / "fixtures"
#: The bundled two-wheeler and the published-style ones with a motor on each wheel (tests/test_differential.py).
TARGETS = ["segway", *(str(FIXTURES / f) for f in (
    "published/wheeled_pendulum_gazebo.urdf", "rounded/wheeled_pendulum_cad.urdf",
    "wild/ros2_balancer_footprint.urdf", "wild/drake_floating_two_wheeler.urdf",
    "wild/balancer_revolute_wheels_mesh.urdf", "wild/wheel_legged_mesh.urdf"))]
DT = 0.002


def _id(target: str) -> str:
    return Path(target).stem


@lru_cache(maxsize=None)
def system(target):
    s = shapeplan.load(target)
    assert s.differential is not None, target
    return s


def random_state(s, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A drive state anywhere on the floor, any heading, its velocity any (slipping wheels and side slip too)."""
    drive = s.differential
    rng = np.random.default_rng(seed)
    q = drive.configuration(*rng.uniform(-20.0, 20.0, 2), rng.uniform(-3.1, 3.1), rng.uniform(-0.4, 0.4),
                            rng.uniform(-3.0, 3.0, 2))
    return q, rng.uniform(-2.0, 2.0, drive.model.nv)


def rolling_state(s, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A drive state rolling without slip: ``v = G ν``."""
    drive = s.differential
    rng = np.random.default_rng(seed)
    x, y, psi, theta = rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0), rng.uniform(-3.0, 3.0), rng.uniform(-0.3, 0.3)
    nu = rng.uniform(-1.0, 1.0, 3)
    q = drive.configuration(x, y, psi, theta, rng.uniform(-3.0, 3.0, 2))
    return q, drive.joint_velocities(psi, nu)


class FreeFlyer:
    """Pinocchio's free-flyer model of the file, and the file's state (:class:`UrdfState`) on it."""

    def __init__(self, s):
        description = read_description(s.path)
        self.model = pin.buildModelFromXML(description.xml, pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        free = find_free_root(description)
        self.body = free.link  # what root_pose places: the free body
        self.removed = set(free.removed_links)  # a `world` link above a floating joint: not a body of the robot
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, pin.neutral(self.model))
        self.body_in_root = data.oMf[self.model.getFrameId(self.body, pin.BODY)]  # the free flyer's frame -> the body

    def state(self, urdf) -> tuple[np.ndarray, np.ndarray]:
        model = self.model
        q, v = pin.neutral(model), np.zeros(model.nv)
        root = pin.SE3(urdf.root_pose) * self.body_in_root.inverse()
        q[:3], q[3:7] = root.translation, pin.Quaternion(root.rotation).coeffs()
        R = urdf.root_pose[:3, :3]
        v[:6] = self.body_in_root.act(pin.Motion(R.T @ urdf.root_twist[:3], R.T @ urdf.root_twist[3:])).vector
        for name, value in urdf.positions.items():
            joint = model.joints[model.getJointId(name)]
            if joint.nq == 2:
                q[joint.idx_q : joint.idx_q + 2] = math.cos(value), math.sin(value)
            else:
                q[joint.idx_q] = value
            v[joint.idx_v] = urdf.velocities[name]
        return q, v

    def links(self):
        return [f.name for f in self.model.frames if f.type == pin.BODY and f.name not in self.removed]


@lru_cache(maxsize=None)
def free_flyer(target):
    return FreeFlyer(system(target))


# ----------------------------------------------------------------------------- the state, both ways


@pytest.mark.parametrize("target", TARGETS, ids=_id)
def test_the_drives_state_round_trips_through_the_urdfs_terms(target):
    s = system(target)
    for seed in range(3):
        q, v = random_state(s, seed)
        state = s.urdf_state(q, v)
        back = s.state_from_urdf(state.positions, state.velocities, root_pose=state.root_pose,
                                 root_twist=state.root_twist)
        np.testing.assert_allclose(back[0], q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(back[1], v, rtol=0, atol=1e-12)
        # the pose as (x, y, z, qx, qy, qz, qw) reads the same
        pose = pin.SE3(state.root_pose)
        seven = np.concatenate([pose.translation, pin.Quaternion(pose.rotation).coeffs()])
        np.testing.assert_allclose(s.state_from_urdf(state.positions, state.velocities, root_pose=seven,
                                                     root_twist=state.root_twist)[0], q, rtol=0, atol=1e-12)


@pytest.mark.parametrize("target", TARGETS, ids=_id)
def test_the_urdfs_terms_are_pinocchios_kinematics_of_the_file(target):
    # every link of the file, placed by Pinocchio's free-flyer model of the file from the URDF state, is where the
    # drive's model has it, moving as it does
    s, ff = system(target), free_flyer(target)
    drive = s.differential
    q, v = random_state(s, 7)
    qf, vf = ff.state(s.urdf_state(q, v))
    pin.forwardKinematics(ff.model, ff.data, qf, vf)
    pin.updateFramePlacements(ff.model, ff.data)
    data = drive.model.createData()
    pin.forwardKinematics(drive.model, data, q, v)
    pin.updateFramePlacements(drive.model, data)
    compared = 0
    for link in ff.links():
        if not drive.model.existFrame(link, pin.BODY):
            continue
        a, b = ff.model.getFrameId(link, pin.BODY), drive.model.getFrameId(link, pin.BODY)
        np.testing.assert_allclose(ff.data.oMf[a].homogeneous, data.oMf[b].homogeneous, rtol=0, atol=1e-12,
                                   err_msg=link)
        np.testing.assert_allclose(pin.getFrameVelocity(ff.model, ff.data, a, pin.LOCAL_WORLD_ALIGNED).vector,
                                   pin.getFrameVelocity(drive.model, data, b, pin.LOCAL_WORLD_ALIGNED).vector,
                                   rtol=0, atol=1e-12, err_msg=link)
        compared += 1
    assert compared >= 3  # the body and both wheels at least


def test_the_heading_is_a_coordinate_and_the_pitch_the_turn_about_the_axle():
    s = system("segway")
    drive = s.differential
    upright = s.urdf_state(drive.configuration(0.0, 0.0, 0.0, 0.0), np.zeros(drive.model.nv)).root_pose
    psi, theta = 2.5, 0.2  # turned 2.5 rad about the vertical through the axle midpoint, pitched 0.2 rad forward
    axle = upright[:3, :3] @ np.array([0.0, 1.0, 0.0])  # the segway's wheels turn about the body's y axis
    turn = pin.SE3(pin.exp3(np.array([0.0, 0.0, psi])), np.array([1.0, -2.0, 0.0]))
    centre = np.array([0.0, 0.0, drive.radius])
    pitch = pin.SE3(pin.exp3(theta * axle), centre - pin.exp3(theta * axle) @ centre)
    pose = (turn * pitch * pin.SE3(upright)).homogeneous
    q, v = s.state_from_urdf({}, {}, root_pose=pose)
    np.testing.assert_allclose(drive_state(drive, q, v), [1.0, -2.0, psi, theta, 0.0, 0.0, 0.0], rtol=0, atol=1e-12)


def test_the_wheel_rates_are_measured_and_the_independent_velocities_come_from_the_root():
    # a wheel spinning on the spot while the robot stands still: v shows the slip, X does not move
    s = system("segway")
    drive = s.differential
    q, v = rolling_state(s, 3)
    state = s.urdf_state(q, v)
    spinning = dict(state.velocities)
    spinning[drive.wheels[0].joint] += 5.0
    q2, v2 = s.state_from_urdf(state.positions, spinning, root_pose=state.root_pose, root_twist=state.root_twist)
    wheel = drive.model.joints[drive.model.getJointId(drive.wheels[0].joint)].idx_v
    assert v2[wheel] == pytest.approx(v[wheel] + 5.0, abs=1e-12)
    np.testing.assert_allclose(drive_state(drive, q2, v2), drive_state(drive, q, v), rtol=0, atol=1e-12)


def test_a_side_slip_stays_in_the_plane_joints_and_out_of_the_forward_speed():
    s = system("segway")
    drive = s.differential
    q, v = rolling_state(s, 4)
    state = s.urdf_state(q, v)
    psi = drive_state(drive, q, v)[2]
    twist = state.root_twist.copy()
    twist[:2] += 0.3 * np.array([-math.sin(psi), math.cos(psi)])  # sliding sideways at 0.3 m/s
    q2, v2 = s.state_from_urdf(state.positions, state.velocities, root_pose=state.root_pose, root_twist=twist)
    planar = [drive.model.joints[drive.model.getJointId(name)].idx_v for name in ("plane_x", "plane_y")]
    np.testing.assert_allclose(v2[planar] - v[planar], 0.3 * np.array([-math.sin(psi), math.cos(psi)]), atol=1e-12)
    np.testing.assert_allclose(drive_state(drive, q2, v2), drive_state(drive, q, v), rtol=0, atol=1e-12)


def _rolled(s, angle: float, lift: float) -> np.ndarray:
    """The upright pose rolled by ``angle`` [rad] about the forward axis through the contact, lifted by ``lift`` [m]."""
    drive = s.differential
    pose = pin.SE3(s.urdf_state(drive.configuration(0.0, 0.0, 0.0, 0.0), np.zeros(drive.model.nv)).root_pose)
    roll = pin.SE3(pin.exp3(np.array([angle, 0.0, 0.0])), np.array([0.0, 0.0, lift]))
    return (roll * pose).homogeneous


def test_a_small_roll_and_sink_are_measured_and_dropped():
    s = system("segway")
    pose = _rolled(s, 1e-3, -2e-3)  # a simulator's soft contact
    roll, height = off_plane(s, pose)
    assert roll == pytest.approx(1e-3, rel=1e-6)
    assert abs(height) < 3e-3
    q, v = s.state_from_urdf({}, {}, root_pose=pose)
    X = drive_state(s.differential, q, v)
    assert abs(X[2]) < 1e-12 and abs(X[3]) < 1e-5


@pytest.mark.parametrize("angle, lift, match", [
    (0.2, 0.0, rf"axle rolls 0.2 rad \(at most {MAX_ROLL:g} rad dropped\)"),
    (0.0, 0.05, rf"0.05 m above where the model stands \(at most {MAX_HEIGHT:g} m dropped\)"),
])
def test_a_roll_or_height_the_drive_cannot_represent_is_refused_with_the_value_and_tolerance(angle, lift, match):
    s = system("segway")
    with pytest.raises(InputError, match=match) as caught:
        s.state_from_urdf({}, {}, root_pose=_rolled(s, angle, lift))
    assert caught.value.option == "root_pose"
    s.state_from_urdf({}, {}, root_pose=_rolled(s, angle, lift), max_roll=0.3, max_height=0.1)  # when allowed


def test_a_locked_leg_off_its_value_is_refused_naming_the_link():
    s = system(str(FIXTURES / "wild/wheel_legged_mesh.urdf"))
    q, v = rolling_state(s, 2)
    state = s.urdf_state(q, v)
    assert state.positions["l_knee_joint"] == pytest.approx(0.0, abs=1e-12)  # the sidecar's lock
    bent = {**state.positions, "l_knee_joint": 0.1}
    with pytest.raises(InputError, match=r"link '.*' is 0.1 .* locked or fixed joint is not at its value"):
        s.state_from_urdf(bent, state.velocities, root_pose=state.root_pose, root_twist=state.root_twist)
    with pytest.raises(InputError, match=r"l_knee_joint .* held by its model"):
        s.state_from_urdf(state.positions, {**state.velocities, "l_knee_joint": 1.0}, root_pose=state.root_pose,
                          root_twist=state.root_twist)


def test_the_free_root_needs_its_pose_and_unknown_joints_are_named():
    s = system("segway")
    with pytest.raises(InputError, match="free root: give root_pose"):
        s.state_from_urdf({})
    with pytest.raises(InputError, match="does not have: not_a_joint"):
        s.state_from_urdf({"not_a_joint": 0.0}, root_pose=np.eye(4))


# ----------------------------------------------------------------------------- efforts


@pytest.mark.parametrize("target", TARGETS, ids=_id)
def test_the_efforts_are_the_wheel_torques_in_each_joints_sign(target):
    s = system(target)
    efforts = s.urdf_efforts([1.5, -0.5])
    assert efforts == {w.joint: w.sign * t for w, t in zip(s.differential.wheels, (1.5, -0.5))}
    with pytest.raises(InputError, match="tau must be 2"):
        s.urdf_efforts([1.0])


def _free_flyer_velocities(s, ff, q, V) -> np.ndarray:
    """The free flyer's velocities (nv_ff, k) of the drive's velocities V (nv, k) at q (linear in each column)."""
    return np.column_stack([ff.state(s.urdf_state(q, column))[1] for column in V.T])


def _efforts_vector(ff, efforts) -> np.ndarray:
    tau = np.zeros(ff.model.nv)
    for name, value in efforts.items():
        tau[ff.model.joints[ff.model.getJointId(name)].idx_v] = value
    return tau


@pytest.mark.parametrize("target", TARGETS, ids=_id)
def test_the_efforts_on_the_files_joints_are_the_drives_generalized_forces(target):
    # projected on the rolling motions (G_ff = ∂v_ff/∂ν), the efforts on the free-flyer model's wheel joints do the
    # work the drive's B_ν τ does
    s, ff = system(target), free_flyer(target)
    drive = s.differential
    q, v = rolling_state(s, 5)
    tau = np.array([0.8, -1.3])
    G_ff = _free_flyer_velocities(s, ff, q, drive.velocity_map(float(q[2])))
    np.testing.assert_allclose(G_ff.T @ _efforts_vector(ff, s.urdf_efforts(tau)), drive.B_nu @ tau, rtol=0,
                               atol=1e-12)


@pytest.mark.parametrize("target", ["segway", str(FIXTURES / "published/wheeled_pendulum_gazebo.urdf")], ids=_id)
def test_the_efforts_drive_the_files_free_flyer_as_the_drives_forward_dynamics(target):
    # d'Alembert on Pinocchio's free-flyer model of the file: with the drive's forward-dynamics accelerations
    # (ν̇ from the efforts' torques, v̇ = G ν̇ + Ġ ν), RNEA(q, v, a) − efforts is the contact's generalized force,
    # which does no work on a rolling motion: G_ffᵀ (RNEA − τ_ff) = 0. Compared: those three generalized forces.
    s, ff = system(target), free_flyer(target)
    drive = s.differential
    q, v = rolling_state(s, 6)
    X = drive_state(drive, q, v)
    nu, tau = X[4:7], np.array([0.7, 1.9])
    dnu = drive.forward(X[3], nu, tau)
    psi_joint = X[2] - drive.heading_offset
    a = drive.velocity_map(psi_joint) @ dnu + drive.velocity_bias(psi_joint, nu)
    data = drive.model.createData()
    pin.forwardKinematics(drive.model, data, q, v, a)
    pin.updateFramePlacements(drive.model, data)
    qf, vf = ff.state(s.urdf_state(q, v))
    af = ff.state(s.urdf_state(q, a))[1]  # the joints' accelerations (the wheels') as velocities map them
    body = drive.model.getFrameId(ff.body, pin.BODY)
    af[:6] = ff.body_in_root.act(pin.getFrameAcceleration(drive.model, data, body, pin.LOCAL)).vector
    force = pin.rnea(ff.model, ff.data, qf, vf, af) - _efforts_vector(ff, s.urdf_efforts(tau))
    G_ff = _free_flyer_velocities(s, ff, q, drive.velocity_map(psi_joint))
    assert np.abs(force).max() > 1.0  # the contact carries the weight
    np.testing.assert_allclose(G_ff.T @ force, 0.0, rtol=0, atol=1e-9)


# ----------------------------------------------------------------------------- the loop


@lru_cache(maxsize=None)
def planned(motion):
    return shapeplan.plan(system("segway"), shapeplan.paper_motion(motion), motion=motion)


def test_controller_is_the_path_follower_for_a_plan_in_the_plane():
    s, p = system("segway"), planned("circle")
    ctrl = shapeplan.Controller(s, p, control_period=DT)
    assert isinstance(ctrl, shapeplan.DifferentialController)
    assert {"K", "heading_kp", "cross_track_gain", "torque_limits"} <= set(ctrl.gains)
    ref = ctrl.reference(p.t[0])
    X = np.array([*ref["p"], ref["psi"], ref["theta"], ref["s"], ref["omega"], ref["dtheta"]])
    q = s.differential.configuration(*X[:4])
    v = s.differential.joint_velocities(X[2], X[4:7])
    tau = ctrl.step(p.t[0], q, v)
    assert tau.shape == (2,) and ctrl.unsaturated.shape == (2,)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.step_state(p.t[0], X), tau)
    with pytest.raises(InputError, match="designs its own controllers"):
        shapeplan.Controller(s, p, controllers=None)


@pytest.mark.parametrize("motion", ["circle", "figure8"])
def test_a_users_loop_through_the_urdfs_terms_reproduces_simulate(motion):
    """What a user writes: each period the URDF's own state -> the drive's (q, v) -> Controller.step -> efforts."""
    from shapeplan.loop.differential_simulation import DifferentialPlant

    s, p = system("segway"), planned(motion)
    rollout = shapeplan.simulate(s, p, duration=3.0)
    drive = s.differential
    ctrl = shapeplan.Controller(s, p, control_period=DT)
    ctrl.reset(t0=p.t[0])
    plant = DifferentialPlant(drive)
    ref = ctrl.reference(p.t[0])  # start where the plan starts, as simulate does
    X = np.array([*ref["p"], ref["psi"], ref["theta"], 0.0, ref["s"], ref["omega"], ref["dtheta"]])
    Q, TAU = [X[:4]], []
    for k in range(rollout.t.size - 1):
        t = p.t[0] + k * DT
        # the robot's own state, as a simulator reports it: the wheel joints and the body's pose and twist
        wheels = drive.wheel_angles(X[4], X[2], X[3])[0]
        urdf = s.urdf_state(drive.configuration(*X[:4], wheels), drive.joint_velocities(X[2], X[5:8]))
        q, v = s.state_from_urdf(urdf.positions, urdf.velocities, root_pose=urdf.root_pose,
                                 root_twist=urdf.root_twist)
        tau = ctrl.step(t, q, v)
        efforts = s.urdf_efforts(tau)  # what goes on the wheel joints
        TAU.append([efforts[w.joint] * w.sign for w in drive.wheels])
        X = plant.step(X, tau, DT)
        Q.append(X[:4])
    np.testing.assert_allclose(np.array(Q), rollout.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.array(TAU), rollout.tau[:-1], rtol=0, atol=1e-9)


@pytest.mark.skipif(importlib.util.find_spec("mujoco") is None, reason="mujoco is not installed")
@pytest.mark.parametrize("target", ["segway", str(FIXTURES / "published/wheeled_pendulum_gazebo.urdf")], ids=_id)
def test_mujocos_own_state_read_through_the_urdfs_terms_is_the_projects_reader(target):
    # MuJoCo's free body and wheel joints, read as a user reads them, give the drive's state that the project's
    # MuJoCo reader (which never goes through the URDF's terms) reads
    import mujoco

    from shapeplan.loop.mujoco.differential_state import DifferentialReader, write_differential_state
    from shapeplan.loop.mujoco.scene import build_scene

    s = system(target)
    drive, scene = s.differential, build_scene(s)
    model, data = scene.model, mujoco.MjData(scene.model)
    X = np.array([1.2, -0.7, 2.0, 0.15, 0.4, -0.6, 0.3])
    write_differential_state(drive, scene, data, X, wheel_angles=(0.4, -1.1))
    free = next(j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE)
    body, va = model.jnt_bodyid[free], model.jnt_dofadr[free]
    R = data.xmat[body].reshape(3, 3)
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = R, data.xpos[body]
    twist = np.concatenate([data.qvel[va : va + 3], R @ data.qvel[va + 3 : va + 6]])
    names = [w.joint for w in drive.wheels]  # MuJoCo keeps the URDF's joint names
    q, v = s.state_from_urdf({n: data.joint(n).qpos[0] for n in names}, {n: data.joint(n).qvel[0] for n in names},
                             root_pose=pose, root_twist=twist)
    np.testing.assert_allclose(drive_state(drive, q, v), DifferentialReader(drive, scene, X[2])(data), rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(drive_state(drive, q, v), X, rtol=0, atol=1e-12)
    np.testing.assert_allclose([data.joint(w.joint).qpos[0] for w in drive.wheels],
                               [s.urdf_state(q, v).positions[w.joint] for w in drive.wheels], rtol=0, atol=1e-12)


def test_locked_legs_the_mapping_leaves_out_are_where_the_system_holds_them():
    """A simulator whose legs are fixed crouched reports the wheels alone; the legs are at their lock values."""
    lock = {"left_hip_joint": 0.4, "right_hip_joint": -0.4, "left_knee_joint": -0.8, "right_knee_joint": 0.8}
    s = shapeplan.load(FIXTURES / "wild" / "wheel_legged_solidworks.urdf", lock=lock)
    q, v = random_state(s, 4)
    state = s.urdf_state(q, v)
    assert {name: state.positions[name] for name in lock} == pytest.approx(lock, abs=1e-12)
    wheels = {name: state.positions[name] for name in s.differential.input_names}
    rates = {name: state.velocities[name] for name in s.differential.input_names}
    back = s.state_from_urdf(wheels, rates, root_pose=state.root_pose, root_twist=state.root_twist)
    np.testing.assert_allclose(back[0], q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back[1], v, rtol=0, atol=1e-12)
