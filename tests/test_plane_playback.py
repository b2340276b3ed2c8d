"""Playback and plots of a two-wheeler in the plane: its own model, driving the path, both wheels rolling.

The answers are independent of the code under test: the axle midpoint of each configuration is
the plan's path (or the rollout's state) read back by Pinocchio's kinematics; the heading is the
yaw of the ``heading`` frame and the axle stands square to it; each wheel's joint angle is the
rolling law ``φ = sign ((σ − d ψ) / r − θ)`` written out here, with the rollout's arc length from
scipy's trapezoid rule; the HTML is read back by decoding meshcat's commands, and each wheel's
turn relative to the body, frame by frame, is that same law.
"""

from __future__ import annotations

import base64
import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import cumulative_trapezoid

import shapeplan

umsgpack = pytest.importorskip("umsgpack")  # meshcat's own msgpack, installed with it

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "published" / "wheeled_pendulum_gazebo.urdf"
DT = 0.01  # [s], the plans' sample period (the circle's: one lap in whole samples, near it)


@pytest.fixture(scope="module")
def system():
    return shapeplan.load(FIXTURE)


@pytest.fixture(scope="module")
def circle(system):
    return shapeplan.plan(system, shapeplan.paper_motion("circle", radius=1.0, omega=0.5, duration=4 * np.pi),
                          dt=DT, motion="circle")


@pytest.fixture(scope="module")
def line(system):
    return shapeplan.plan(system, shapeplan.paper_motion("line", duration=4.0), dt=DT, motion="line")


@pytest.fixture(scope="module")
def rollout(system, circle):
    return shapeplan.simulate(system, circle, duration=1.5, control_period=DT, mismatch=0.1,
                              pushes=[shapeplan.Push(0.5, (0.0, 2.0))])


@pytest.fixture(scope="module")
def mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    yield matplotlib
    plt.close("all")


def rolled(drive, sigma, psi, theta) -> np.ndarray:
    """The rolling law, (N, 2): each wheel's joint angle [rad] from arc length, heading and pitch."""
    return np.column_stack([w.sign * ((sigma - w.offset_m * psi) / drive.radius - theta) for w in drive.wheels])


def wrapped(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def poses(system, configurations):
    """Axle midpoint (N, 3), heading frame's yaw (N,), the axle's world direction (N, 3), wheel joint angles (N, 2)."""
    drive = system.differential
    model, data = drive.model, drive.model.createData()
    centre, heading = model.getFrameId(system.output_link), model.getFrameId("heading_frame")
    lean = model.getJointId(drive.lean)
    axis = model.joints[lean].extract().shortname()[-1].lower()  # RX / RY / RZ
    out = {"midpoint": [], "yaw": [], "axle": [], "wheels": []}
    for q in configurations:
        pin.framesForwardKinematics(model, data, q)
        out["midpoint"].append(data.oMf[centre].translation.copy())
        R = data.oMf[heading].rotation
        out["yaw"].append(math.atan2(R[1, 0], R[0, 0]))
        out["axle"].append(data.oMi[lean].rotation[:, "xyz".index(axis)].copy())
        angles = []
        for w in drive.wheels:
            j = model.joints[model.getJointId(w.joint)]
            c, s = q[j.idx_q : j.idx_q + 2] if j.nq == 2 else (math.cos(q[j.idx_q]), math.sin(q[j.idx_q]))
            angles.append(math.atan2(s, c))
        out["wheels"].append(angles)
    return {k: np.array(v) for k, v in out.items()}


# --------------------------------------------------------------------------- configurations
@pytest.mark.parametrize("which", ["circle", "line"])
def test_plan_configurations_drive_the_path_on_the_drive_model(request, system, which):
    plan = request.getfixturevalue(which)
    drive = system.differential
    assert plan.extra["drive"] == "differential"
    Q = plan.configurations(system)
    assert Q.shape == (plan.t.size, drive.model.nq)
    got = poses(system, Q)
    np.testing.assert_allclose(got["midpoint"][:, :2], plan.y_desired, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["midpoint"][:, 2], drive.radius, rtol=0, atol=1e-9)  # the axle at r on the floor
    psi = plan.q_x[:, 1]
    np.testing.assert_allclose(wrapped(got["yaw"] - (psi - drive.heading_offset)), 0.0, atol=1e-12)
    forward = np.column_stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)])
    np.testing.assert_allclose(np.sum(got["axle"] * forward, axis=1), 0.0, atol=1e-12)  # the axle square to ψ
    np.testing.assert_allclose(got["axle"][:, 2], 0.0, atol=1e-12)  # and level
    expected = rolled(drive, plan.q_x[:, 0], psi, plan.q_s[:, 0])
    np.testing.assert_allclose(wrapped(got["wheels"] - expected), 0.0, atol=1e-12)


def test_the_circle_turns_and_the_wheels_roll_at_their_own_rates(system, circle):
    drive = system.differential
    assert circle.q_x[-1, 1] - circle.q_x[0, 1] == pytest.approx(2 * np.pi, rel=1e-9)  # one whole turn
    rates = np.diff(rolled(drive, circle.q_x[:, 0], circle.q_x[:, 1], circle.q_s[:, 0]), axis=0) / DT
    inner, outer = np.abs(rates).mean(axis=0)  # the left wheel is inside a left turn
    s, omega = 0.5, 0.5
    assert inner / outer == pytest.approx((s - drive.track_m / 2 * omega) / (s + drive.track_m / 2 * omega), rel=1e-3)


def test_rollout_configurations_follow_the_simulated_state(system, rollout):
    drive = system.differential
    assert rollout.extra["drive"] == "differential" and rollout.balanced
    got = poses(system, rollout.configurations(system))
    np.testing.assert_allclose(got["midpoint"][:, :2], rollout.q[:, :2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(wrapped(got["yaw"] - (rollout.q[:, 2] - drive.heading_offset)), 0.0, atol=1e-12)
    sigma = cumulative_trapezoid(rollout.dq[:, 0], rollout.t, initial=0.0)
    expected = rolled(drive, sigma, rollout.q[:, 2], rollout.q[:, 3])
    np.testing.assert_allclose(wrapped(got["wheels"] - expected), 0.0, atol=1e-12)


def test_a_plane_record_needs_the_differential_model(circle):
    planar = shapeplan.load(FIXTURE, drive="planar")
    assert planar.differential is None
    with pytest.raises(ValueError, match="differential drive"):
        circle.configurations(planar)
    with pytest.raises(ValueError, match="planar model"):
        shapeplan.write_html(planar, circle, "unused.html")


# --------------------------------------------------------------------------- the HTML
def commands(html: str) -> list[dict]:
    """meshcat's drawing commands embedded in a static page, decoded."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def animation(cmds) -> dict:
    """node path -> {"position": (F, 3), "rotation": (F, 3, 3)}."""
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    out = {}
    for item in anim["animations"]:
        tracks = {t["name"]: t for t in item["clip"]["tracks"]}
        quaternions = [k["value"] for k in tracks[".quaternion"]["keys"]]  # x, y, z, w
        out[item["path"]] = {
            "position": np.array([k["value"] for k in tracks[".position"]["keys"]]),
            "rotation": np.array([pin.Quaternion(w, x, y, z).toRotationMatrix() for x, y, z, w in quaternions]),
        }
    return out


def test_html_plays_the_robot_driving_the_circle_offline(system, circle, tmp_path):
    fps = (circle.t.size - 1) / (circle.t[-1] - circle.t[0])  # one lap in whole samples: 1 / fps is near DT
    path = shapeplan.write_html(system, circle, tmp_path / "circle.html", fps=fps)
    html = path.read_text(encoding="utf-8")
    assert not re.search(r"""(src|href)\s*=\s*["']?https?://""", html)  # nothing fetched from the network
    assert not re.search(r"""(fetch|import)\s*\(\s*["']https?://""", html)
    cmds = commands(html)
    nodes = animation(cmds)
    drive = system.differential
    n = circle.t.size
    assert {len(v["position"]) for v in nodes.values()} == {n}  # one frame per sample
    lines = {c["path"].rsplit("/", 1)[-1]: c for c in cmds if c["type"] == "set_object" and "/paths/" in c["path"]}
    assert {"desired", "planned"} <= set(lines)
    body, = (v for k, v in nodes.items() if k.endswith("/visuals/base_link_0"))
    wheels = [next(v for k, v in nodes.items() if k.endswith(f"/visuals/{name}_0")) for name in ("left_wheel", "right_wheel")]
    # the body box's centre 0.2 m above the axle along the body, which stands upright on the path
    upright = body["rotation"][:, :, 2]
    np.testing.assert_allclose(body["position"][:, :2] - 0.2 * upright[:, :2], circle.y_desired, atol=1e-5)
    # each wheel turns relative to the body by its rolling angle, frame by frame
    expected = rolled(drive, circle.q_x[:, 0], circle.q_x[:, 1], circle.q_s[:, 0])
    for k, wheel in enumerate(wheels):
        relative = np.einsum("fji,fjk->fik", body["rotation"], wheel["rotation"])
        turned = np.einsum("ji,fjk->fik", relative[0], relative)  # from the first frame
        angle = np.arccos(np.clip((np.trace(turned, axis1=1, axis2=2) - 1) / 2, -1, 1))
        np.testing.assert_allclose(angle, np.abs(wrapped(expected[:, k] - expected[0, k])), atol=1e-4)


def test_html_of_a_rollout_draws_the_simulated_path(system, rollout, tmp_path):
    path = shapeplan.write_html(system, rollout, tmp_path / "rollout.html", fps=1 / DT)
    cmds = commands(path.read_text(encoding="utf-8"))
    assert {len(v["position"]) for v in animation(cmds).values()} == {rollout.t.size}
    (simulated,) = [c for c in cmds if c["type"] == "set_object" and c["path"].endswith("/paths/simulated")]
    raw = simulated["object"]["geometries"][0]["data"]["attributes"]["position"]["array"]
    points = np.frombuffer(raw.data if hasattr(raw, "data") else raw, dtype=np.float32).reshape(-1, 3)
    np.testing.assert_allclose(points[:, :2], rollout.y, atol=1e-6)


# --------------------------------------------------------------------------- plots
def units(label: str) -> str:
    return label[label.index("[") :] if "[" in label else ""


def test_plot_plan_shows_path_heading_pitch_torques_and_error(mpl, system, circle):
    from shapeplan.view.plots import plot_plan

    fig = plot_plan(circle, system)
    path, heading, pitch, torques, error = fig.axes
    assert (path.get_xlabel(), path.get_ylabel()) == ("x [m]", "y [m]")
    assert [line.get_label() for line in path.get_lines()][:2] == ["desired", "planned"]
    assert heading.get_title() == "heading" and units(heading.get_ylabel()) == "[deg]"
    assert pitch.get_title().startswith("pitch") and units(pitch.get_ylabel()) == "[deg]"
    assert torques.get_title() == "wheel torques" and units(torques.get_ylabel()) == "[N m]"
    labels = [line.get_label() for line in torques.get_lines()]
    assert [w for w in labels if w in system.differential.input_names] == list(system.differential.input_names)
    assert sum("limit" in label for label in labels) == 2
    assert error.get_title() == "output error" and units(error.get_ylabel()) == "[m]"
    for ax in fig.axes[1:]:
        assert units(ax.get_xlabel()) == "[s]"
    np.testing.assert_allclose(heading.get_lines()[0].get_ydata(), np.degrees(circle.q_x[:, 1]))


def test_plot_rollout_shows_the_cross_track_error(mpl, system, rollout):
    from shapeplan.view.plots import plot_rollout

    fig = plot_rollout(rollout, system)
    path, heading, pitch, torques, cross = fig.axes
    assert [line.get_label() for line in path.get_lines()][:2] == ["desired", "actual"]
    assert units(heading.get_ylabel()) == units(pitch.get_ylabel()) == "[deg]"
    assert units(torques.get_ylabel()) == "[N m]"
    assert cross.get_title().startswith("cross-track") and units(cross.get_ylabel()) == "[mm]"
    assert all(units(ax.get_xlabel()) == "[s]" for ax in fig.axes[1:])
    across = cross.get_lines()[0].get_ydata() * 1e-3
    assert np.abs(across).max() > 1e-3  # the push moves it off the path
    # the path follower's own cross-track error over the whole run, from the controller's references
    assert np.abs(across).max() == pytest.approx(rollout.extra["cross_track_max_run_m"], rel=1e-2)
