"""MuJoCo as a second plant: the robot compiled from its URDF, driven between the right bodies, by the same controller.

The MuJoCo tests are skipped when ``mujoco`` is not installed (``pip install 'shapeplan[mujoco]'``,
which the ``[test]`` extra includes); the tests of what happens without it run either way.
"""

from __future__ import annotations

import importlib.util
import json
import sys
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import shapeplan
from shapeplan.cli import main
from shapeplan.errors import InputError, ModelError
from shapeplan.model.description import read_description
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.planning.trajectories import paper_motion
from shapeplan.loop.simulation import Push, simulate

REPO = Path(__file__).resolve().parents[1]
PUBLISHED = REPO / "tests" / "fixtures" / "published"
ROBOTS = shapeplan.bundled_robots()
#: Every robot MuJoCo compiles here: the bundled ones and the free-root files written as published.
TARGETS = {**{name: (name, {}) for name in ROBOTS},
           "ballbot_pybullet": (str(PUBLISHED / "ballbot_pybullet.urdf"), {"actuated": ["ball_joint"]}),
           "wheeled_pendulum_gazebo": (str(PUBLISHED / "wheeled_pendulum_gazebo.urdf"), {"drive": "planar"})}
needs_mujoco = pytest.mark.skipif(importlib.util.find_spec("mujoco") is None,
                                  reason="mujoco is not installed (pip install 'shapeplan[mujoco]')")


@lru_cache(maxsize=None)
def system(name):
    target, options = TARGETS[name]
    return shapeplan.load(target, **options)


@lru_cache(maxsize=None)
def planned(name, motion, **params):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        return plan(system(name), paper_motion(motion, **params), motion=motion)


@lru_cache(maxsize=None)
def scene(name):
    from shapeplan.loop.mujoco.scene import build_scene

    return build_scene(system(name))


def _rotation(quat) -> np.ndarray:
    return pin.Quaternion(*map(float, quat)).toRotationMatrix()  # (w, x, y, z)


# ----------------------------------------------------------------------------- without mujoco


def test_without_mujoco_the_engine_says_how_to_install_it(monkeypatch):
    s = system("cartpole")
    p = planned("cartpole", "line")
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now raises ImportError
    with pytest.raises(InputError, match=r"pip install 'shapeplan\[mujoco\]'"):
        simulate(s, p, engine="mujoco", duration=0.1)


def test_without_mujoco_the_cli_exits_2_with_the_install_command(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    assert main(["simulate", "cartpole", "line", "--engine", "mujoco"]) == 2
    assert "pip install 'shapeplan[mujoco]'" in capsys.readouterr().err


def test_engine_options_are_checked():
    s, p = system("cartpole"), planned("cartpole", "line")
    with pytest.raises(InputError, match="engine must be one of 'pinocchio', 'mujoco'"):
        simulate(s, p, engine="bullet")
    with pytest.raises(InputError, match="rolling_friction is a parameter of MuJoCo's contact"):
        simulate(s, p, rolling_friction=1e-4)


@needs_mujoco
@pytest.mark.parametrize("value", [-1e-4, float("nan"), "rough", True])
def test_rolling_friction_must_be_a_number_at_least_zero(value):
    with pytest.raises(InputError, match="rolling_friction must be a finite number >= 0"):
        simulate(system("cartpole"), planned("cartpole", "line"), engine="mujoco", rolling_friction=value)


# ----------------------------------------------------------------------------- the compiled robot


@needs_mujoco
@pytest.mark.parametrize("name", TARGETS)
def test_compiled_masses_and_inertias_are_the_urdfs(name):
    """Every link MuJoCo compiled has the file's mass, centre of mass and inertia (about it, in the link frame)."""
    model, links = scene(name).model, read_description(system(name).path).links
    compared = 0
    for body in range(1, model.nbody):
        link = links.get(model.body(body).name)
        if link is None:
            continue
        if link.inertial is None:
            assert model.body_mass[body] <= 1e-12 and np.abs(model.body_inertia[body]).max() <= 1e-12
            continue
        R = _rotation(model.body_iquat[body])
        R_file = pin.rpy.rpyToMatrix(*map(float, link.inertial.rpy))
        assert abs(model.body_mass[body] - link.inertial.mass) <= 1e-12
        np.testing.assert_allclose(model.body_ipos[body], link.inertial.com, rtol=0, atol=1e-12)
        np.testing.assert_allclose(R @ np.diag(model.body_inertia[body]) @ R.T,
                                   R_file @ link.inertial.inertia @ R_file.T, rtol=0, atol=1e-12)
        compared += 1
    assert compared == sum(link.inertial is not None for link in links.values())


@needs_mujoco
@pytest.mark.parametrize("name, kind, free", [("ballbot", "ball", "body"), ("wheeled_pendulum", "wheel", "body"),
                                              ("cartpole", "rail", ""), ("cartpole3d", "rail", ""),
                                              ("ballbot_pybullet", "ball", "base_link"),
                                              ("wheeled_pendulum_gazebo", "wheel", "base_link")])
def test_each_robot_is_a_free_body_on_its_contact_or_a_cart_on_its_rail(name, kind, free):
    sc = scene(name)
    model = sc.model
    assert (sc.kind, sc.body_frame) == (kind, free)
    if kind == "rail":  # the rail's prismatic joint to the world, and no floor
        assert model.jnt_type[model.joint("cart_x").id] == 2 and model.body_parentid[model.joint("cart_x").bodyid] == 0
        assert model.ngeom == 0 or "shapeplan_floor" not in [model.geom(g).name for g in range(model.ngeom)]
        return
    assert model.jnt_type[model.body_jntadr[sc.body]] == 0  # a free joint on the body
    contacts = set(sc.contact_bodies)
    floor = model.geom("shapeplan_floor").id
    for g in range(model.ngeom):  # only the ball or wheels meet the floor, with rolling friction
        if model.geom_bodyid[g] in contacts and g in sc.contact_geoms:
            assert model.geom_condim[g] == 6 and model.geom_priority[g] == 1
            np.testing.assert_allclose(model.geom_friction[g], [1.0, 0.005, 1e-4])
        elif g != floor:
            assert model.geom_contype[g] == 0  # meets the floor only when it falls, never the robot itself
    assert sc.radius_m == pytest.approx(0.1058 if kind == "ball" else 0.08, rel=1e-12)


@needs_mujoco
def test_rolling_friction_past_the_contacts_radius_is_refused(capsys):
    assert main(["simulate", "ballbot", "circle", "--engine", "mujoco", "--rolling-friction", "0.2"]) == 2
    assert "rolling_friction 0.2 m must be less than the radius 0.1058 m of ball" in capsys.readouterr().err


@needs_mujoco
def test_rolling_friction_sets_the_contacts_coefficient():
    from shapeplan.loop.mujoco.scene import build_scene, floor_contact

    model = build_scene(system("ballbot"), contact=floor_contact(0.0)).model
    assert model.geom_friction[model.geom("shapeplan_floor").id][2] == 0.0
    assert all(model.geom_friction[g][2] == 0.0 for g in scene("ballbot").contact_geoms)


@needs_mujoco
def test_a_coupling_that_rolls_at_another_radius_than_the_collision_shape_is_refused(tmp_path):
    from shapeplan.loop.mujoco.free_body import free_body

    text = (REPO / "robots" / "wheeled_pendulum" / "wheeled_pendulum.urdf").read_text()
    path = tmp_path / "wheeled_pendulum.urdf"
    path.write_text(text.replace('<cylinder radius="0.08" length="0.03"/>', '<cylinder radius="0.09" length="0.03"/>'))
    (tmp_path / "wheeled_pendulum.shapeplan.toml").write_text(
        (REPO / "robots" / "wheeled_pendulum" / "wheeled_pendulum.shapeplan.toml").read_text())
    with pytest.raises(ModelError, match=r"link 'wheel' rolls at radius 0.08 m .* collision shape has radius 0.09 m"):
        free_body(shapeplan.load(path))


# ----------------------------------------------------------------------------- the drives


@needs_mujoco
def test_the_ball_drive_is_a_torque_between_ball_and_body_about_the_bodys_axes():
    """In free fall, off the floor: the ball gains τ ∫ (body's y axis) dt of angular momentum, the robot none."""
    import mujoco

    from shapeplan.loop.mujoco.state import write_state

    s, sc = system("ballbot"), scene("ballbot")
    model = sc.model
    data = mujoco.MjData(model)
    write_state(s, sc, data, np.array([0.0, 0.0, 0.1, 0.25]), np.zeros(4))  # leaning about y, then x
    data.qpos[2] += 1.0  # a metre above the floor
    gravity = model.opt.gravity.copy()
    model.opt.gravity[:] = 0.0
    try:
        mujoco.mj_forward(model, data)
        ball, torque, steps = sc.contact_bodies[0], 3.0, 200
        data.ctrl[:] = [torque, 0.0]  # motor_x: about the body's y axis
        expected = np.zeros(3)
        for _ in range(steps):
            axis_before = data.xmat[sc.body].reshape(3, 3)[:, 1].copy()
            mujoco.mj_step(model, data)
            mujoco.mj_forward(model, data)
            expected += 0.5 * model.opt.timestep * torque * (axis_before + data.xmat[sc.body].reshape(3, 3)[:, 1])
        mujoco.mj_subtreeVel(model, data)
        ball_momentum, total = data.subtree_angmom[ball], data.subtree_angmom[sc.body]
    finally:
        model.opt.gravity[:] = gravity
    assert np.linalg.norm(expected) == pytest.approx(torque * steps * model.opt.timestep, rel=1e-6)
    np.testing.assert_allclose(ball_momentum, expected, rtol=0, atol=1e-6 * np.linalg.norm(expected))
    np.testing.assert_allclose(total, 0.0, atol=1e-9)  # internal: the body took the opposite


@needs_mujoco
@pytest.mark.parametrize("name", ["ballbot_pybullet", "wheeled_pendulum_gazebo"])
def test_the_drives_act_as_the_systems_urdf_efforts(name):
    """The actuators' gears are the file's joint efforts of a unit input (System.urdf_efforts, found independently)."""
    s, sc = system(name), scene(name)
    model = sc.model
    for k in range(s.m):
        tau = np.zeros(s.m)
        tau[k] = 1.0
        efforts = s.urdf_efforts(tau)
        for a in np.flatnonzero(sc.actuator_input == k):
            gear = model.actuator_gear[a]
            if model.actuator_trntype[a] == 0:  # a wheel joint's motor
                joint = model.joint(model.actuator_trnid[a][0]).name
                assert gear[0] == pytest.approx(efforts[joint], abs=1e-12)
            else:  # a torque on the ball about the body's axes: the spherical joint's effort, in its (the body's) frame
                np.testing.assert_allclose(gear[3:], efforts["ball_joint"], atol=1e-12)


# ----------------------------------------------------------------------------- the state, both ways


@needs_mujoco
@pytest.mark.parametrize("name", TARGETS)
def test_the_state_written_into_mujoco_reads_back(name):
    import mujoco

    from shapeplan.loop.mujoco.slip import SlipMeter
    from shapeplan.loop.mujoco.state import state_reader, write_state

    s, sc = system(name), scene(name)
    rng = np.random.default_rng(7)
    q, dq = rng.uniform(-0.3, 0.3, s.n), rng.uniform(-1.0, 1.0, s.n)
    data = mujoco.MjData(sc.model)
    write_state(s, sc, data, q, dq)
    x = state_reader(s, sc, np.zeros(s.n), 0.002)(data)
    np.testing.assert_allclose(x, np.concatenate([q, dq]), rtol=0, atol=1e-12)
    meter = SlipMeter(sc)
    meter.record(data, 0.0)
    assert meter.max_speed_m_s <= 1e-12  # written rolling without slip


@needs_mujoco
def test_the_state_read_is_the_one_state_from_urdf_fits():
    """The reader's Newton on tilt and position against the System's Gauss-Newton on every link's pose."""
    import mujoco

    from shapeplan.loop.mujoco.state import state_reader, write_state

    s, sc = system("ballbot_pybullet"), scene("ballbot_pybullet")
    data = mujoco.MjData(sc.model)
    write_state(s, sc, data, np.array([3.0, -2.0, 0.2, -0.1]), np.array([0.5, 0.3, -0.2, 0.4]))
    x = state_reader(s, sc, np.zeros(s.n), 0.002)(data)
    model, ball = sc.model, sc.contact_bodies[0]
    quat = data.qpos[model.jnt_qposadr[model.body_jntadr[ball]]:][:4]  # (w, x, y, z)
    velocity = np.empty(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, sc.body, velocity, 0)  # at its frame origin
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = data.xmat[sc.body].reshape(3, 3), data.xpos[sc.body]
    q_full, v_full = s.state_from_urdf({"ball_joint": np.array([*quat[1:], quat[0]])}, {}, root_pose=pose,
                                       root_twist=np.concatenate([velocity[3:], velocity[:3]]))
    np.testing.assert_allclose(q_full, s.configuration(x[: s.n]), atol=1e-9)
    np.testing.assert_allclose(v_full, s.P @ x[s.n :], atol=1e-9)


# ----------------------------------------------------------------------------- the closed loop

#: Every bundled robot on MuJoCo with the default contact and the integral action, for a few seconds:
#: (motion, its parameters, simulated time [s] (None: the whole plan), the largest error allowed over
#: the judged window [m]: the issue's targets for the full runs, 0.5 mm on the ballbot, 0.2 mm on the
#: others). Measured (mujoco 4.2): 0.34, 0.14, 0.0002 and 0.0076 mm; the full runs' in docs/api/mujoco.md.
SHORT_RUNS = {
    "ballbot": ("circle", {}, 3.0, 5e-4),
    "wheeled_pendulum": ("line", {"duration": 4.0}, None, 2e-4),
    "cartpole": ("line", {"duration": 3.0}, None, 2e-4),
    "cartpole3d": ("circle", {}, 3.0, 2e-4),
    "segway": ("line", {"duration": 4.0}, None, 5e-4),  # steering in the plane: tests/test_mujoco_differential.py
}


@needs_mujoco
@pytest.mark.parametrize("name", ROBOTS)
def test_every_bundled_robot_balances_and_tracks_on_mujoco(name):
    motion, params, duration, tolerance = SHORT_RUNS[name]
    r = simulate(system(name), planned(name, motion, **params), engine="mujoco", duration=duration)
    assert r.balanced, r.message
    assert r.tail_max_error_m <= tolerance, (r.tail_max_error_m, r.message)
    assert r.extra["engine"] == "mujoco" and r.extra["timestep_s"] == 0.001
    if name.startswith("cartpole"):
        assert r.extra["max_slip_speed_m_s"] is None  # a rail: no contact
    else:
        assert 0.0 <= r.extra["max_slip_speed_m_s"] < 0.05 and r.extra["drift_m"] < 1e-3  # soft contact: it creeps


@needs_mujoco
@pytest.mark.parametrize("name, motion, params", [("cartpole", "line", {"duration": 3.0}),
                                                  ("cartpole3d", "circle", {})])
def test_on_a_rail_mujoco_is_the_pinocchio_plant(name, motion, params):
    """No contact, RK4 on both: MuJoCo's compile of the URDF and the System's dynamics give one rollout."""
    p = planned(name, motion, **params)
    a, b = (simulate(system(name), p, engine=engine, duration=2.0) for engine in ("mujoco", "pinocchio"))
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-9)


@needs_mujoco
@pytest.mark.parametrize("bundled, published", [("ballbot", "ballbot_pybullet"),
                                                ("wheeled_pendulum", "wheeled_pendulum_gazebo")])
def test_the_bundled_robots_twin_runs_as_its_published_file(bundled, published):
    """The free body written from the world-rooted model, and the free-root file written by hand: one robot."""
    motion = "circle" if bundled == "ballbot" else "line"
    a = simulate(system(bundled), planned(bundled, motion), engine="mujoco", duration=1.0)
    b = simulate(system(published), planned(published, motion), engine="mujoco", duration=1.0)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-8)
    np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-6)


@needs_mujoco
def test_pushes_noise_and_mismatch_run_on_mujoco():
    s, p = system("ballbot"), planned("ballbot", "circle")
    r = simulate(s, p, engine="mujoco", duration=1.5, pushes=[Push(0.5, (5.0, -5.0))], noise=1e-5, mismatch=0.05)
    assert r.balanced and r.max_error_m > 1e-3  # the push moved it
    assert r.extra["mismatch"] == [0.05, 0.05, 0.05] and r.extra["pushes"] == [[0.5, [5.0, -5.0]]]


@needs_mujoco
def test_cli_json_names_the_engine_and_the_contacts_slip(capsys):
    code = main(["simulate", "ballbot", "circle", "--engine", "mujoco", "--duration", "1", "--json"])
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0 and out["engine"] == "mujoco" and out["balanced"]
    assert out["rolling_friction_m"] == 1e-4 and out["timestep_s"] == 0.001
    assert out["max_slip_speed_m_s"] >= 0 and out["drift_m"] >= 0 and out["max_yaw_rad"] >= 0
    code = main(["simulate", "ballbot", "circle", "--engine", "mujoco", "--duration", "1", "--rolling-friction", "0"])
    assert code == 0 and "rolling friction 0 m" in capsys.readouterr().out
