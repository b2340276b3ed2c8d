"""Published robots as MuJoCo compiles them: Drake's floating root, a massless sensor frame,
locked legs (and a locked spherical shoulder) and wheels whose collision meshes cannot be opened.

Each is the file as its authors wrote it (``tests/fixtures/wild``); the scene must hold what the
model holds (a locked joint at its value, a link taken as massless) and stand the robot on its
wheels, or the run measures nothing. Skipped when ``mujoco`` is not installed.
"""

from __future__ import annotations

import importlib.util
import math
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import shapeplan

WILD = Path(__file__).resolve().parent / "fixtures" / "wild"
pytestmark = pytest.mark.skipif(importlib.util.find_spec("mujoco") is None,
                                reason="mujoco is not installed (pip install 'shapeplan[mujoco]')")


def _load(name: str, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return shapeplan.load(WILD / name, **options)


def _figure8_on_mujoco(system, duration: float = 8.0):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plan = shapeplan.plan(system, shapeplan.paper_motion("figure8"))
        return shapeplan.simulate(system, plan, engine="mujoco", duration=duration)


@pytest.mark.parametrize("name", ["drake_floating_two_wheeler.urdf", "ros2_balancer_footprint.urdf"])
def test_a_published_two_wheeler_turns_on_mujoco_as_it_comes(name):
    """Drake's world link and floating joint, a 1e-5 kg IMU frame the model takes as massless."""
    system = _load(name)
    assert system.differential is not None
    r = _figure8_on_mujoco(system)
    assert r.balanced and r.message == "balanced throughout"
    assert r.extra["cross_track_max_run_m"] < 5e-3  # measured 0.52 and 1.2 mm over 20 s
    assert 1e-6 < r.extra["max_contact_depth_m"] < 1e-4  # it stands on its wheels


def test_locked_joints_are_held_where_the_model_holds_them():
    """The camera pan locked at 0.5 rad is a fixed joint at 0.5 rad in MuJoCo: the same link placement."""
    import mujoco

    from shapeplan.loop.mujoco.scene import build_scene

    system = _load("balance_bot_camera_pan.urdf", lock={"camera_pan_joint": 0.5})
    scene = build_scene(system)
    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    body, camera = scene.model.body("base_footprint").id, scene.model.body("camera_pan_link").id
    in_mujoco = data.xmat[body].reshape(3, 3).T @ (data.xpos[camera] - data.xpos[body])
    turned = data.xmat[body].reshape(3, 3).T @ data.xmat[camera].reshape(3, 3)
    model = system.model
    pdata = model.createData()
    pin.framesForwardKinematics(model, pdata, system.configuration(np.zeros(system.n)))
    root, cam = (pdata.oMf[model.getFrameId(n, pin.BODY)] for n in ("base_footprint", "camera_pan_link"))
    relative = root.actInv(cam)
    np.testing.assert_allclose(in_mujoco, relative.translation, atol=1e-12)
    np.testing.assert_allclose(turned, relative.rotation, atol=1e-12)
    assert math.atan2(turned[1, 0], turned[0, 0]) == pytest.approx(0.5, abs=1e-12)


def test_locked_legs_and_mesh_wheels_stand_on_the_models_cylinders():
    """A wheel-legged robot, legs locked by its sidecar, wheels with meshes that are not there."""
    from shapeplan.loop.mujoco.scene import ContactShapeWarning, build_scene

    system = _load("wheel_legged_mesh.urdf")
    assert system.model_info.locked and system.differential is not None
    with pytest.warns(ContactShapeWarning, match="cylinder of radius 0.065 m on 'l_wheel_link'"):
        scene = build_scene(system)
    assert len(scene.contact_geoms) == 2
    r = _figure8_on_mujoco(system)
    assert r.balanced and r.extra["cross_track_max_run_m"] < 5e-3  # measured 0.78 mm over 20 s
    assert 1e-6 < r.extra["max_contact_depth_m"] < 1e-4 and r.extra["max_roll_rad"] < 1e-3


def _arms_with_a_spherical_shoulder(tmp_path) -> Path:
    """The pybullet ballbot with arms, its right shoulder ``JRA1`` a spherical joint."""
    text = (WILD / "ballbot_arms_pybullet.urdf").read_text()
    start = text.index('name="JRA1"')
    kind = text.index('type="revolute"', start)
    path = tmp_path / "arms_spherical.urdf"
    path.write_text(text[:kind] + 'type="spherical"' + text[kind + len('type="revolute"'):])
    return path


def test_a_locked_spherical_joint_is_held_at_its_three_angles(tmp_path):
    """Every arm link where the model holds it, the spherical shoulder at 0.3 rad about each axis."""
    import mujoco

    from shapeplan.loop.mujoco.scene import build_scene

    system = _load(_arms_with_a_spherical_shoulder(tmp_path),
                   actuated=["Joint_Ball"], lock={"JRA*": 0.3, "JRF*": 0.02, "JLA*": 0.2, "JLF*": 0.01})
    scene = build_scene(system)
    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    model = system.model
    pdata = model.createData()
    pin.framesForwardKinematics(model, pdata, system.configuration(np.zeros(system.n)))
    body = scene.model.body("Link_Body").id
    R = data.xmat[body].reshape(3, 3)
    for link in ("Link_RA1", "Link_RA3", "Link_RF2", "Link_LF2"):
        k = scene.model.body(link).id
        relative = pdata.oMf[model.getFrameId("Link_Body", pin.BODY)].actInv(pdata.oMf[model.getFrameId(link, pin.BODY)])
        np.testing.assert_allclose(R.T @ (data.xpos[k] - data.xpos[body]), relative.translation, atol=1e-12)
        np.testing.assert_allclose(R.T @ data.xmat[k].reshape(3, 3), relative.rotation, atol=1e-12)


def test_a_spherical_joint_locked_by_one_axis_is_refused_on_mujoco(tmp_path):
    from shapeplan.errors import ModelError
    from shapeplan.loop.mujoco.scene import build_scene

    system = _load(_arms_with_a_spherical_shoulder(tmp_path), actuated=["Joint_Ball"],
                   lock={"JRA1_x": 0.3, "JRA2": 0.3, "JRA3": 0.3, "JRF*": 0.02, "JLA*": 0.2, "JLF*": 0.01})
    with pytest.raises(ModelError, match=r"spherical joint 'JRA1' is locked by JRA1_x only.*--lock JRA1=VALUE"):
        build_scene(system)


def test_the_command_line_says_what_mujoco_rolls_in_place_of_a_missing_mesh(capsys):
    from shapeplan.cli import main

    assert main(["simulate", str(WILD / "wheel_legged_mesh.urdf"), "line", "--engine", "mujoco", "--duration", "1"]) == 0
    err = capsys.readouterr().err
    assert "shapeplan: warning: MuJoCo has no collision shape it can open for l_wheel_link, r_wheel_link" in err
    assert "Traceback" not in err and "scene.py" not in err


def test_a_wheel_legged_robot_crouched_turns_on_mujoco():
    """SolidWorks-style legs (mirrored axes) locked crouched: the wheels' motors are found through the legs."""
    system = _load("wheel_legged_solidworks.urdf", lock={"left_hip_joint": 0.4, "right_hip_joint": -0.4,
                                                         "left_knee_joint": -0.8, "right_knee_joint": 0.8})
    assert system.differential is not None
    r = _figure8_on_mujoco(system)
    assert r.balanced and r.extra["cross_track_max_run_m"] < 5e-3  # measured 0.89 mm over 20 s
    assert 1e-6 < r.extra["max_contact_depth_m"] < 1e-4
