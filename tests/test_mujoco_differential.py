"""A two-wheeler's plan in the plane on MuJoCo: the state read back, the wheel motors, the closed loop on a real contact.

Skipped when ``mujoco`` is not installed (``pip install 'shapeplan[mujoco]'``, in the ``[test]`` extra).

The figure-8 has 1 m turns at 0.5 m/s: ``x = a_x sin(w t)``, ``y = a_y sin(2 w t)`` with
``a_x = 4 m``, ``a_y = 1.2 m`` and ``w = 0.5 / max|ṗ|`` (0.107187 rad/s, a lap of 58.62 s): its
peak speed is 0.5 m/s (at the crossing) and its tightest turn has radius 1.0063 m (computed
below from the curve, not assumed).
"""

from __future__ import annotations

import importlib.util
import math
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan.loop.simulation import Push

PUBLISHED = Path(__file__).resolve().parent / "fixtures" / "published"
needs_mujoco = pytest.mark.skipif(importlib.util.find_spec("mujoco") is None,
                                  reason="mujoco is not installed (pip install 'shapeplan[mujoco]')")
pytestmark = needs_mujoco

#: The figure-8's half-widths [m] (module docstring).
AX, AY = 4.0, 1.2


def figure8_rate(ax: float = AX, ay: float = AY, speed: float = 0.5) -> float:
    """``w`` [rad/s] of ``x = ax sin(w t), y = ay sin(2 w t)`` whose peak speed is ``speed`` [m/s]."""
    t = np.linspace(0.0, 2.0 * math.pi, 200_001)
    return speed / float(np.hypot(ax * np.cos(t), 2 * ay * np.cos(2 * t)).max())


def tightest_radius(ax: float = AX, ay: float = AY) -> float:
    """Smallest radius of curvature [m] of the figure-8 (independent of ``w``)."""
    t = np.linspace(0.0, 2.0 * math.pi, 200_001)
    dx, dy = ax * np.cos(t), 2 * ay * np.cos(2 * t)
    ddx, ddy = -ax * np.sin(t), -4 * ay * np.sin(2 * t)
    return 1.0 / float((np.abs(dx * ddy - dy * ddx) / np.hypot(dx, dy) ** 3).max())


#: The two-wheelers: the published-style fixture (symmetric body, the right wheel's axis reversed) and the
#: bundled segway (its COM ahead of the axle, so it stands pitched).
ROBOTS = {"gazebo": str(PUBLISHED / "wheeled_pendulum_gazebo.urdf"), "segway": "segway"}


@lru_cache(maxsize=None)
def robot(name: str = "gazebo"):
    return shapeplan.load(ROBOTS[name])


@lru_cache(maxsize=None)
def planned(motion: str, name: str = "gazebo"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if motion == "figure8":
            w = figure8_rate()
            trajectory = shapeplan.paper_motion("figure8", ax=AX, ay=AY, wx=w, wy=2 * w, duration=2 * math.pi / w)
        else:
            trajectory = shapeplan.paper_motion(motion)
        return shapeplan.plan(robot(name), trajectory, motion=motion)


@lru_cache(maxsize=None)
def rollout(motion: str, engine: str, duration: float, name: str = "gazebo"):
    return shapeplan.simulate(robot(name), planned(motion, name), duration=duration, engine=engine)


def test_the_figure8_has_one_metre_turns_at_half_a_metre_per_second():
    w = figure8_rate()
    assert tightest_radius() == pytest.approx(1.0, abs=0.01)
    sample = planned("figure8").sample(np.linspace(0.0, 2 * math.pi / w, 4001))
    assert np.linalg.norm(sample["dy"], axis=1).max() == pytest.approx(0.5, abs=1e-3)


@pytest.mark.parametrize("name", ROBOTS)
def test_a_state_of_the_plan_reads_back_from_mujoco(name):
    import mujoco

    from shapeplan.loop.differential_controller import DifferentialController
    from shapeplan.loop.mujoco.differential_state import DifferentialReader, write_differential_state
    from shapeplan.loop.mujoco.scene import build_scene
    from shapeplan.loop.mujoco.slip import SlipMeter

    system = robot(name)
    drive, plan = system.differential, planned("figure8", name)
    scene = build_scene(system)
    data = mujoco.MjData(scene.model)
    controller = DifferentialController(system, plan)
    lap = plan.duration
    headings = []
    for t in (3.1, 14.0, 27.5, 41.0, 52.0, lap + 9.0):  # turning both ways, the heading past ±π, a second lap
        ref = controller.reference(t)
        X = np.array([*ref["p"], ref["psi"], ref["theta"], ref["s"], ref["omega"], ref["dtheta"]])
        assert abs(X[4]) > 0.2 and abs(X[6]) > 1e-4  # moving, pitching
        write_differential_state(drive, scene, data, X, wheel_angles=(0.7, -2.1))
        read = DifferentialReader(drive, scene, psi_start=X[2] + 0.4)
        np.testing.assert_allclose(read(data), X, rtol=0.0, atol=1e-9)
        assert abs(read.roll) < 1e-12
        headings.append(X[2])
        # MuJoCo's own compile of the file: the wheels' centres on the axle, at the radius above the floor
        normal = np.array([-math.sin(X[2]), math.cos(X[2])])
        for wheel, body in zip(drive.wheels, scene.contact_bodies):
            centre = data.xpos[body]
            np.testing.assert_allclose(centre[:2], X[:2] + wheel.offset_m * normal, atol=1e-12)
            assert centre[2] == pytest.approx(drive.radius, abs=1e-12)
        meter = SlipMeter(scene)  # rolling without slip: the contact points stand still
        meter.record(data, 0.0)
        assert meter.max_speed_m_s < 1e-12
    assert max(headings) - min(headings) > math.pi


def test_the_wheel_motors_apply_the_drive_torques():
    import mujoco

    from shapeplan.loop.mujoco.differential import wheel_motors
    from shapeplan.loop.mujoco.scene import build_scene

    system = robot()
    drive = system.differential
    scene = build_scene(system)
    which = wheel_motors(drive, scene)
    data = mujoco.MjData(scene.model)
    tau = np.array([0.8, -0.3])  # [N m] about the axle axis, forward positive
    data.ctrl[:] = tau[which]
    mujoco.mj_forward(scene.model, data)
    for wheel, torque in zip(drive.wheels, tau):
        dof = scene.model.jnt_dofadr[scene.model.joint(wheel.joint).id]
        assert data.qfrc_actuator[dof] == pytest.approx(wheel.sign * torque, abs=1e-15)


def test_the_line_on_mujoco_tracks_to_half_a_millimetre():
    r = rollout("line", "mujoco", None)
    assert r.balanced and r.extra["engine"] == "mujoco"
    assert r.max_error_m < 5e-4 and r.final_error_m < 2e-5  # measured 0.32 mm, 4.6 µm
    assert r.extra["cross_track_max_run_m"] < 1e-9  # a straight line: nothing turns it
    assert r.max_torque < 0.1 and r.extra["max_slip_speed_m_s"] < 1e-4


def test_the_figure8_on_mujoco_stays_within_three_millimetres_of_the_path():
    r = rollout("figure8", "mujoco", 6.0)
    pinocchio = rollout("figure8", "pinocchio", 6.0)
    assert r.balanced and pinocchio.balanced
    # measured: cross-track 2.91 mm at most (the first seconds, while the yaw estimate learns the wheels'
    # scrub), heading RMS 2.8 mrad over the last 20 %; the Pinocchio plant 0.4 µm and 0.2 µrad
    assert r.extra["cross_track_max_run_m"] < 4e-3
    assert r.extra["heading_rmse_rad"] < 4e-3
    assert np.abs(r.y - pinocchio.y).max() < 4e-3
    assert np.abs(r.q[:, 3] - pinocchio.q[:, 3]).max() < 2e-3  # the pitch [rad]
    assert r.max_torque < 0.4 and r.max_shape_rad < 0.03
    assert r.extra["max_roll_rad"] < 1e-4 and r.extra["max_contact_depth_m"] < 5e-5
    assert 1e-3 < r.extra["max_slip_speed_m_s"] < 0.05  # the scrub of the wheels' width as they turn


def test_mismatch_delay_and_a_push_on_mujoco():
    system = robot()
    r = shapeplan.simulate(system, planned("figure8"), duration=3.0, engine="mujoco", mismatch=0.1, delay=0.005,
                           pushes=[Push(1.0, (0.0, 2.0))])
    assert r.balanced and r.delay_s == 0.005
    assert r.extra["cross_track_max_run_m"] < 0.01  # measured 4.6 mm: the push slides the wheels sideways
    assert r.max_shape_rad < 0.2 and r.max_torque < 2.0
    first = planned("figure8").sample([r.t[0]])["tau"][0]
    np.testing.assert_allclose(r.tau[:2], [first, first], atol=1e-12)  # held until the first command arrives


def test_the_segway_on_mujoco_turns_within_five_millimetres_of_the_path():
    r = rollout("figure8", "mujoco", 6.0, "segway")
    assert r.balanced and r.message == "balanced throughout"
    # measured 4.16 mm (the first seconds; 4.7 mm at most over two laps, benchmarks/mujoco_differential.md)
    assert r.extra["cross_track_max_run_m"] < 5e-3
    assert r.max_torque < 1.0 and r.extra["max_roll_rad"] < 1e-4


def test_simulate_on_mujoco_reports_the_axle_roll_of_a_two_wheeler(capsys):
    """The CLI's MuJoCo summary of a two-wheeler: its axle's roll (the heading is a coordinate, not a spin)."""
    import json

    from shapeplan.cli import main

    code = main(["simulate", str(PUBLISHED / "wheeled_pendulum_gazebo.urdf"), "line", "--engine", "mujoco",
                 "--duration", "1.0", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["engine"] == "mujoco" and out["drive"] == "differential"
    assert "max_yaw_rad" not in out and 0.0 <= out["max_roll_rad"] < 1e-4
    assert out["max_contact_depth_m"] < 5e-5
    main(["simulate", str(PUBLISHED / "wheeled_pendulum_gazebo.urdf"), "line", "--engine", "mujoco",
          "--duration", "1.0"])
    assert "axle roll up to" in capsys.readouterr().out
