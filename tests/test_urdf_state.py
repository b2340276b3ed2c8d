"""The robot's own state and efforts against the System's coordinates: both ways, to rounding."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import shapeplan
from shapeplan.errors import InputError
from shapeplan.model.urdf_state import state_from_urdf, urdf_state

PUBLISHED = ["tests/fixtures/published/ballbot_pybullet.urdf", "tests/fixtures/published/wheeled_pendulum_gazebo.urdf",
             "tests/fixtures/published/cartpole3d_pybullet.urdf", "tests/fixtures/published/cartpole_drake.urdf"]
TARGETS = shapeplan.bundled_robots() + PUBLISHED
_SYSTEMS: dict = {}


def system(target):
    if target not in _SYSTEMS:  # a two-wheeler along its heading: tests/test_plane_state.py steers it
        _SYSTEMS[target] = shapeplan.load(target, drive="planar")
    return _SYSTEMS[target]


def random_state(s, seed):
    rng = np.random.default_rng(seed)
    q, dq = rng.uniform(-0.3, 0.3, s.n), rng.uniform(-1.0, 1.0, s.n)
    q[: s.n_x] *= 40  # metres away: a wheel or ball many turns round
    return q, dq


@pytest.mark.parametrize("target", TARGETS)
def test_the_state_round_trips_through_the_urdfs_terms(target):
    s = system(target)
    for seed in range(3):
        q, dq = random_state(s, seed)
        state = urdf_state(s, q, dq)
        q_full, v_full = state_from_urdf(s, state.positions, state.velocities, root_pose=state.root_pose,
                                         root_twist=state.root_twist)
        np.testing.assert_allclose(q_full, s.configuration(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(v_full, s.P @ dq, rtol=0, atol=1e-12)


@pytest.mark.parametrize("target", TARGETS)
def test_the_urdfs_terms_are_pinocchios_kinematics(target):
    # every link where the file's joints put it is where the System's Pinocchio model has it
    from shapeplan.model.urdf_state import _file_links

    s = system(target)
    q, dq = random_state(s, 7)
    state = urdf_state(s, q, dq)
    description = shapeplan.model.description.read_description(s.path)
    links = _file_links(s, description, state.positions, state.velocities, state.root_pose, state.root_twist)
    data = s.model.createData()
    pin.forwardKinematics(s.model, data, s.configuration(q), s.P @ dq)
    pin.updateFramePlacements(s.model, data)
    for link, (pose, v, w) in links.items():
        if not s.model.existFrame(link, pin.BODY):
            continue
        fid = s.model.getFrameId(link, pin.BODY)
        twist = pin.getFrameVelocity(s.model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(pose.homogeneous, data.oMf[fid].homogeneous, rtol=0, atol=1e-12, err_msg=link)
        np.testing.assert_allclose(np.concatenate([v, w]), twist.vector, rtol=0, atol=1e-12, err_msg=link)


def test_a_ballbot_leaning_forward_is_read_as_its_lean_and_its_balls_position():
    s = system("tests/fixtures/published/ballbot_pybullet.urdf")
    upright = urdf_state(s, np.zeros(s.n), np.zeros(s.n)).root_pose
    lean = 0.1  # rad about the world y axis, about the ball's centre
    centre = np.array([1.5, -0.5, 0.0]) + upright[:3, 3] - np.array([0, 0, 0.25])  # the ball joint is 0.25 m below
    R = pin.rpy.rpyToMatrix(0.0, lean, 0.0)
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = R, centre + R @ np.array([0, 0, 0.25])
    q_full, v_full = state_from_urdf(s, {}, {}, root_pose=pose, root_twist=np.zeros(6))
    data = s.model.createData()
    pin.framesForwardKinematics(s.model, data, q_full)
    ball = data.oMf[s.model.getFrameId("ball", pin.BODY)].translation
    np.testing.assert_allclose(ball[:2], [1.5, -0.5], atol=1e-12)
    np.testing.assert_allclose(data.oMf[s.model.getFrameId("base_link", pin.BODY)].rotation, R, atol=1e-12)


def test_a_yawed_pose_is_refused_with_the_misfit():
    s = system("tests/fixtures/published/ballbot_pybullet.urdf")
    pose = urdf_state(s, np.zeros(s.n), np.zeros(s.n)).root_pose
    pose[:3, :3] = pin.rpy.rpyToMatrix(0.0, 0.0, 0.2)
    with pytest.raises(InputError, match=r"does not fit .* no yaw") as caught:
        state_from_urdf(s, {}, {}, root_pose=pose)
    assert caught.value.option == "root_pose"


@pytest.mark.parametrize("bad, match", [
    ({"not_a_joint": 0.0}, "does not have: not_a_joint"),
])
def test_unknown_joints_are_named(bad, match):
    with pytest.raises(InputError, match=match):
        state_from_urdf(system("cartpole"), bad)


def test_a_free_root_needs_its_pose():
    with pytest.raises(InputError, match="free root: give root_pose"):
        state_from_urdf(system("tests/fixtures/published/wheeled_pendulum_gazebo.urdf"), {})


@pytest.mark.parametrize("target", TARGETS)
def test_efforts_apply_the_inputs_generalized_force(target):
    # the efforts, applied as joint torques (and a ball drive's torque between ball and body), give the
    # System's inputs' generalized force on its independent coordinates: Pinocchio's Jacobians judge
    actuated = ["ball_joint"] if "ballbot_pybullet" in target else None
    s = shapeplan.load(target, actuated=actuated, drive="planar")
    rng = np.random.default_rng(1)
    q, tau = random_state(s, 3)[0], rng.uniform(-2.0, 2.0, s.m)
    efforts = s.urdf_efforts(tau, q)
    assert efforts, "every bundled robot's inputs act on some joint"
    data = s.model.createData()
    qf = s.configuration(q)
    pin.computeJointJacobians(s.model, data, qf)
    pin.updateFramePlacements(s.model, data)
    force = np.zeros(s.model.nv)
    description = shapeplan.model.description.read_description(s.path)
    for name, value in efforts.items():
        if s.model.existJointName(name):
            force[s.model.joints[s.model.getJointId(name)].idx_v] += value
            continue
        joint = description.joints[name]
        fid = lambda link: s.model.getFrameId(link, pin.BODY)  # noqa: E731
        J = (pin.getFrameJacobian(s.model, data, fid(joint.child), pin.LOCAL_WORLD_ALIGNED)[3:]
             - pin.getFrameJacobian(s.model, data, fid(joint.parent), pin.LOCAL_WORLD_ALIGNED)[3:])
        R_joint = data.oMf[fid(joint.parent)].rotation @ pin.rpy.rpyToMatrix(*joint.rpy)
        force += J.T @ (R_joint @ np.atleast_1d(value) if joint.type == "spherical" else R_joint @ joint.axis * value)
    rows = [s.model.joints[s.model.getJointId(n.split("[")[0])].idx_v for n in s.coordinates.independent]
    np.testing.assert_allclose(force[rows], (s.B_full @ tau)[rows], rtol=0, atol=1e-12)


def test_a_ball_drive_is_a_torque_between_ball_and_body_in_the_bodys_frame():
    s = shapeplan.load("tests/fixtures/published/ballbot_pybullet.urdf", actuated=["ball_joint"])
    upright = s.urdf_efforts([1.0, 2.0])["ball_joint"]
    np.testing.assert_allclose(upright, [2.0, 1.0, 0.0], atol=1e-12)  # inputs about y, then x
    far = s.urdf_efforts([1.0, 2.0], [3.0, -2.0, 0.0, 0.0])["ball_joint"]
    np.testing.assert_allclose(far, upright, atol=1e-12)  # where the ball is does not matter


@pytest.mark.parametrize("target", ["tests/fixtures/published/ballbot_pybullet.urdf",
                                    "tests/fixtures/published/wheeled_pendulum_gazebo.urdf"])
def test_a_turn_about_the_bodys_axis_is_dropped_when_asked(target):
    # a simulator's free body spins a little about its own axis; yaw='drop' reads the same System state
    s = system(target)
    q, dq = random_state(s, 11)
    state = urdf_state(s, q, dq)
    pose, twist = state.root_pose.copy(), state.root_twist.copy()
    z = pose[:3, 2]
    pose[:3, :3] = pose[:3, :3] @ pin.exp3(np.array([0.0, 0.0, 0.3]))  # 0.3 rad about the root's own z axis
    twist[3:] += 0.7 * z  # spinning at 0.7 rad/s about it (the root's origin is on that axis: it does not move)
    with pytest.raises(InputError, match="yaw='drop'"):
        state_from_urdf(s, state.positions, state.velocities, root_pose=pose, root_twist=twist)
    q_full, v_full = state_from_urdf(s, state.positions, state.velocities, root_pose=pose, root_twist=twist,
                                     yaw="drop")
    np.testing.assert_allclose(q_full, s.configuration(q), rtol=0, atol=1e-10)
    np.testing.assert_allclose(v_full, s.P @ dq, rtol=0, atol=1e-10)


@pytest.mark.parametrize("target", TARGETS)
def test_coordinates_of_inverts_the_configuration(target):
    s = system(target)
    q, dq = random_state(s, 5)
    q[: s.n_x] /= 40  # within half a turn of a continuous independent joint's zero
    back = s.coordinates_of(s.configuration(q), s.P @ dq)
    np.testing.assert_allclose(back[0], q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back[1], dq, rtol=0, atol=1e-12)
