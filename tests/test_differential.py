"""Two-wheelers that steer: the constrained dynamics against a symbolic model, exact paths, the loop.

The symbolic model (:mod:`twip_symbolic`) is derived here from the bodies' energies and the
Lagrange–d'Alembert projection, independently of Pinocchio; the URDFs are written from its
parameters in the style of a published ROS file (the body frame above the axle, wheels on
``continuous`` joints with effort limits, cylinder collisions turned by rpy).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan.cli import main
from shapeplan.errors import PropertyError
from shapeplan.planning.trajectories.curves import FigureEight
from twip_symbolic import GENERAL_EXAMPLE, SYMMETRIC_EXAMPLE, TwipModel

FIXTURES = Path(__file__).parent / "fixtures"
#: Published-style two-wheelers with a motor on each wheel (each loads as a differential drive).
TWO_MOTOR_FIXTURES = [
    "published/wheeled_pendulum_gazebo.urdf", "rounded/wheeled_pendulum_cad.urdf",
    "wild/ros2_balancer_footprint.urdf", "wild/drake_floating_two_wheeler.urdf", "wild/wheel_legged_mesh.urdf",
    "wild/balancer_revolute_wheels_mesh.urdf", "wild/ros2_control_balancer.urdf",
]
#: The body frame of the written URDFs sits this far above the axle [m], as published files put it.
BODY_ABOVE_AXLE = 0.12


def _twip_urdf(p, name: str, flange: float = 0.0) -> str:
    """A URDF of the symbolic model's robot (parameters ``p``), published style.

    ``flange`` [m]: each wheel joint sits this far inboard of its tyre (the frame at the motor's
    flange, the tyre's mass and collision outboard of it): the same robot, written differently.
    """
    h = BODY_ABOVE_AXLE
    (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = p.I_B
    cx, cy, cz = p.c

    def wheel(side: str, y: float) -> str:
        out = math.copysign(flange, y)
        return f"""
  <joint name="{side}_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="{side}_wheel"/>
    <origin xyz="0 {y - out!r} {-h!r}" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit effort="20" velocity="40"/>
  </joint>
  <link name="{side}_wheel">
    <inertial><origin xyz="0 {out!r} 0" rpy="0 0 0"/><mass value="{p.m_w!r}"/>
      <inertia ixx="{p.I_t!r}" ixy="0" ixz="0" iyy="{p.I_a!r}" iyz="0" izz="{p.I_t!r}"/></inertial>
    <collision><origin xyz="0 {out!r} 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="{p.r!r}" length="0.04"/></geometry></collision>
  </link>"""

    return f"""<?xml version="1.0"?>
<robot name="{name}">
  <link name="base_link">
    <inertial><origin xyz="{cx!r} {cy!r} {cz - h!r}" rpy="0 0 0"/><mass value="{p.m_b!r}"/>
      <inertia ixx="{ixx!r}" ixy="{ixy!r}" ixz="{ixz!r}" iyy="{iyy!r}" iyz="{iyz!r}" izz="{izz!r}"/></inertial>
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.3 0.4"/></geometry></collision>
  </link>{wheel("left", p.b / 2)}{wheel("right", -p.b / 2)}
</robot>
"""


@pytest.fixture(scope="module", params=["symmetric", "general"])
def twin(request, tmp_path_factory):
    """(Pinocchio-side System, symbolic model) of one parameter set."""
    base = SYMMETRIC_EXAMPLE if request.param == "symmetric" else GENERAL_EXAMPLE
    path = tmp_path_factory.mktemp("twip") / f"twip_{request.param}.urdf"
    path.write_text(_twip_urdf(base, f"twip_{request.param}"))
    system = shapeplan.load(path)
    params = dataclasses.replace(base, g=system.gravity_magnitude)
    return system, TwipModel(params)


def _assert_matches_the_symbolic_model(drive, model, *, seed: int, samples: int) -> None:
    """``M_ν``, ``b`` at random pitches and velocities within 1e-10 of their size, ``B_ν`` within 1e-12."""
    rng = np.random.default_rng(seed)
    worst = 0.0
    for theta in rng.uniform(-0.6, 0.6, samples):
        nu = rng.uniform(-2.0, 2.0, 3)
        M, M_ref = drive.mass(theta), model.mass(theta)
        b, b_ref = drive.bias(theta, nu), model.bias(theta, nu)
        worst = max(worst, np.abs(M - M_ref).max() / np.abs(M_ref).max(), np.abs(b - b_ref).max() / np.abs(b_ref).max())
    assert worst <= 1e-10
    assert np.abs(drive.B_nu - model.input_matrix(0.0)).max() <= 1e-12


def test_the_constrained_dynamics_match_the_symbolic_model(twin):
    """M_ν(θ), b(θ, ν) and B_ν against Lagrange–d'Alembert's projection, to 1e-10 (relative to their size)."""
    system, model = twin
    drive = system.differential
    assert drive is not None
    _assert_matches_the_symbolic_model(drive, model, seed=3, samples=12)


def test_a_tyre_outboard_of_its_joint_rolls_where_it_touches_the_floor(tmp_path):
    """Wheel joints 3 cm inboard of their tyres (a motor-flange frame): the track is the tyres'.

    The same robot as the symbolic model's, so the same constrained dynamics to 1e-10: a wheel
    that rolled at its joint's origin would see a track 6 cm short and turn its wheels too slowly
    in a turn.
    """
    p = GENERAL_EXAMPLE
    path = tmp_path / "twip_flange.urdf"
    path.write_text(_twip_urdf(p, "twip_flange", flange=0.03))
    system = shapeplan.load(path)
    model = TwipModel(dataclasses.replace(p, g=system.gravity_magnitude))
    drive = system.differential
    assert drive.track_m == pytest.approx(p.b, abs=1e-12)
    _assert_matches_the_symbolic_model(drive, model, seed=4, samples=8)


def test_yaw_and_pitch_couple_as_the_symbolic_model_says(twin):
    """The yaw rate's centrifugal term in the pitch row, and the yaw inertia changing with pitch."""
    system, model = twin
    drive = system.differential
    theta, omega = 0.25, 1.5
    turning = drive.bias(theta, np.array([0.0, omega, 0.0])) - drive.bias(theta, np.zeros(3))
    expected = model.bias(theta, np.array([0.0, omega, 0.0])) - model.bias(theta, np.zeros(3))
    assert abs(turning[2]) > 1e-3  # a real term, not rounding
    assert turning[2] == pytest.approx(expected[2], rel=1e-9)
    change = drive.mass(0.4)[1, 1] - drive.mass(0.0)[1, 1]
    assert abs(change) > 1e-3 * drive.mass(0.0)[1, 1]
    assert change == pytest.approx(model.mass(0.4)[1, 1] - model.mass(0.0)[1, 1], rel=1e-9)


def test_a_rest_to_rest_line_plans_exactly_in_the_plane(twin):
    system, _ = twin
    plan = shapeplan.plan(system, shapeplan.paper_motion("line", goal=(1.5, 1.0), duration=8.0))
    assert plan.success and plan.max_error_m <= 1e-6
    assert plan.extra["drive"] == "differential"


@pytest.fixture(scope="module")
def segway():
    return shapeplan.load("segway")


def test_the_bundled_segway_steers(segway):
    drive = segway.differential
    assert drive.track_m == pytest.approx(0.4, abs=1e-12)
    assert [w.joint for w in drive.wheels] == ["left_wheel_joint", "right_wheel_joint"]
    ground = segway.model_info.to_dict()["ground"]
    assert ground["drive"] == "differential" and ground["track_m"] == pytest.approx(0.4, abs=1e-12)
    assert not any("yaw" in w and "not modelled" in w for w in segway.model_info.warnings)
    planar = shapeplan.load("segway", drive="planar")
    assert planar.differential is None and planar.model_info.ground.drive == "planar"


@pytest.mark.parametrize("name", ["line", "circle", "figure8", "join-circle-leave", "waypoints"])
def test_every_motion_plans_to_a_micrometre_in_the_plane(segway, name):
    """The bundled motions, judged through the forward constrained dynamics (2D axle midpoint)."""
    params = {"points": ((0.0, 0.0), (2.0, 0.0), (3.0, 1.0), (3.0, 3.0))} if name == "waypoints" else {}
    plan = shapeplan.plan(segway, shapeplan.paper_motion(name, **params), motion=name)
    assert plan.success
    assert plan.max_error_m <= 1e-6
    extra = plan.extra
    assert len(extra["max_wheel_torque_nm"]) == 2 and max(extra["max_wheel_torque_nm"]) < 18.0
    assert plan.tau.shape == (plan.t.size, 2)
    # the heading follows the tangent where the path moves
    speed = np.linalg.norm(plan.dy_desired, axis=1)
    moving = speed > 1e-3 * speed.max()
    tangent = np.arctan2(plan.dy_desired[moving, 1], plan.dy_desired[moving, 0])
    gap = (plan.q_x[moving, 1] - tangent + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(gap).max() <= 1e-9


def test_a_rest_start_turns_in_place_first(segway):
    line = shapeplan.paper_motion("line", start=(0.0, 0.0), goal=(0.0, 2.0), duration=8.0)  # heading +y
    plan = shapeplan.plan(segway, line, initial_heading=0.0)
    assert plan.max_error_m <= 1e-6
    assert plan.q_x[0, 1] == pytest.approx(0.0, abs=1e-12)
    at_start = np.searchsorted(plan.t, 0.0)
    assert plan.q_x[at_start, 1] == pytest.approx(math.pi / 2, abs=1e-9)
    assert np.abs(plan.y_desired[: at_start + 1] - plan.y_desired[0]).max() <= 1e-12  # it turned where it stood


@pytest.mark.parametrize("fixture", TWO_MOTOR_FIXTURES)
def test_every_published_style_two_wheeler_plans_a_circle_and_a_figure8(fixture):
    system = shapeplan.load(FIXTURES / fixture)
    assert system.differential is not None
    for motion in ("circle", "figure8"):
        plan = shapeplan.plan(system, shapeplan.paper_motion(motion))
        assert plan.success and plan.max_error_m <= 1e-6, (fixture, motion, plan.max_error_m)


def test_the_paper_planner_is_refused_with_its_reason(segway):
    with pytest.raises(PropertyError, match="heading"):
        shapeplan.plan(segway, shapeplan.paper_motion("circle"), method="paper")


def _figure8(speed: float) -> FigureEight:
    return FigureEight.with_turns(radius=1.0, speed=speed)


def test_the_figure8_with_one_metre_turns_is_what_it_says():
    f = _figure8(0.5)
    t = np.linspace(0.0, f.duration, 200_001)
    d = f.derivatives(t, 2)
    speed = np.linalg.norm(d[1], axis=1)
    curvature = np.abs(d[1][:, 0] * d[2][:, 1] - d[1][:, 1] * d[2][:, 0]) / speed**3
    assert speed.max() == pytest.approx(0.5, rel=1e-9)
    assert 1.0 / curvature.max() == pytest.approx(1.0, rel=1e-6)


def test_the_figure8_is_tracked_with_ten_percent_mismatch(segway):
    """§3: cross-track RMS <= 10 mm, max <= 25 mm, heading RMS <= 1 deg, within the motors' ratings."""
    plan = shapeplan.plan(segway, _figure8(0.5))
    run = shapeplan.simulate(segway, plan, mismatch=0.1, duration=plan.duration)
    e = run.extra
    assert run.balanced
    assert e["cross_track_rmse_m"] <= 0.010 and e["cross_track_max_run_m"] <= 0.025  # the max over the whole lap
    assert math.degrees(e["heading_rmse_rad"]) <= 1.0
    assert np.all(run.saturated_s == 0.0) and np.all(run.peak_demand < 18.0)


def test_the_figure8_at_one_metre_per_second_stays_balanced(segway):
    plan = shapeplan.plan(segway, _figure8(1.0))
    run = shapeplan.simulate(segway, plan, mismatch=0.1, duration=plan.duration)
    assert run.balanced and run.extra["cross_track_max_run_m"] <= 0.050


def test_the_loop_recovers_from_a_push_and_reports_the_path_errors(segway):
    """A push along the heading throws the robot off its plan and the loop brings it back; one across the
    heading is taken by the wheels, which cannot slip sideways (it moves the robot far less)."""
    plan = shapeplan.plan(segway, shapeplan.paper_motion("line", goal=(2.0, 0.0), duration=8.0))
    calm = shapeplan.simulate(segway, plan)
    along = shapeplan.simulate(segway, plan, pushes=[shapeplan.Push(time=2.0, impulse=(3.0, 0.0))])
    across = shapeplan.simulate(segway, plan, pushes=[shapeplan.Push(time=2.0, impulse=(0.0, 3.0))])
    assert along.balanced and across.balanced
    assert along.max_error_m > 100 * calm.max_error_m + 1e-3
    assert along.final_error_m <= 1e-4
    assert across.max_error_m < 0.1 * along.max_error_m


def test_check_json_says_the_drive_the_track_and_what_applies(capsys):
    """The plane's properties with evidence, and why the paper's planner does not apply."""
    code = main(["check", "segway", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["model"]["ground"]["drive"] == "differential"
    assert out["model"]["ground"]["track_m"] == pytest.approx(0.4, abs=1e-12)
    props = {p["id"]: p for p in out["properties"]}
    assert props["plane_symmetry"]["holds"] and props["plane_symmetry"]["evidence"]["max_deviation"] <= 1e-9
    hyperbolic = props["pitch_hyperbolic"]
    assert hyperbolic["holds"] and hyperbolic["evidence"]["min_unstable_rate"] > 1.0
    assert "heading" in out["not_applicable"]["paper"]
    assert code == 0 and out["holds"]


def test_a_yaw_rate_moves_the_steady_pitch_and_its_rate(segway):
    from shapeplan.properties.plane import steady_pitch

    drive = segway.differential
    rest, rest_roots = steady_pitch(drive, 0.0, 0.0)
    turning, roots = steady_pitch(drive, 0.0, 2.0)
    assert rest == pytest.approx(drive.theta_eq, abs=1e-10)
    assert abs(turning - rest) > 1e-4  # the yaw rate's centrifugal term leans the body
    assert abs(roots.real.max() - rest_roots.real.max()) > 1e-4
    assert roots.real.max() > 0 > roots.real.min()


def test_the_properties_of_the_plane_are_not_reported_for_other_robots():
    ids = [p.id for p in shapeplan.check(shapeplan.load("ballbot")).properties]
    assert "plane_symmetry" not in ids and "pitch_hyperbolic" not in ids


def test_both_wheels_on_one_input_keep_the_planar_model(tmp_path):
    """A sidecar motor on both wheels at once cannot steer: the robot is planned along its heading."""
    urdf = tmp_path / "one_motor.urdf"
    urdf.write_text(_twip_urdf(SYMMETRIC_EXAMPLE, "one_motor"))
    (tmp_path / "one_motor.shapeplan.toml").write_text(
        '[[actuator]]\nname = "both"\njoints = { left_wheel_joint = 0.5, right_wheel_joint = 0.5 }\n')
    system = shapeplan.load(urdf)
    assert system.differential is None and system.model_info.ground.drive == "planar"
    with pytest.raises(shapeplan.ModelError, match="acting on both wheels as one"):
        shapeplan.load(urdf, drive="differential")


def test_a_two_wheeler_without_torque_falls_and_says_so(segway):
    plan = shapeplan.plan(segway, shapeplan.paper_motion("line", goal=(1.0, 0.0), duration=4.0))
    run = shapeplan.simulate(segway, plan, torque_limit=0.01, pushes=[shapeplan.Push(time=0.0, impulse=(5.0, 0.0))])
    assert not run.balanced and run.message.startswith("fell at t = ")
    assert abs(run.q[-1, 3] - segway.differential.theta_eq) > 0.5 and run.verdict == "fell"


def test_each_wheel_keeps_its_own_motors_rating(tmp_path):
    text = _twip_urdf(SYMMETRIC_EXAMPLE, "unequal").replace('effort="20"', 'effort="12"', 1)  # the left wheel's
    path = tmp_path / "unequal.urdf"
    path.write_text(text)
    drive = shapeplan.load(path).differential
    assert [w.joint for w in drive.wheels] == ["left_wheel_joint", "right_wheel_joint"]
    assert drive.effort_limits.tolist() == [12.0, 20.0]


CAMERA_PAN = FIXTURES / "wild" / "balance_bot_camera_pan.urdf"


def test_a_joint_the_balancing_does_not_use_is_named_with_the_lock_that_lets_it_steer(capsys):
    """A camera pan on its own servo: planar as it comes, and every message says what to lock."""
    system = shapeplan.load(CAMERA_PAN)
    assert system.differential is None
    said = next(w for w in system.model_info.warnings if "act as one" in w)
    assert "do not steer" in said and "--lock camera_pan_joint" in said
    ii = next(p for p in shapeplan.check(system).properties if p.id == "ii")
    assert not ii.holds
    assert "'camera_pan_joint' is a joint of the file that the balancing does not use" in ii.reason
    assert "--lock camera_pan_joint" in ii.reason
    assert main(["check", str(CAMERA_PAN)]) == 1
    locked = shapeplan.load(CAMERA_PAN, lock={"camera_pan_joint": 0.0})
    assert locked.differential is not None
    assert locked.differential.track_m == pytest.approx(0.19, abs=1e-12)
    for motion in ("circle", "figure8"):
        plan = shapeplan.plan(locked, shapeplan.paper_motion(motion))
        assert plan.success and plan.max_error_m <= 1e-6, (motion, plan.max_error_m)


def test_a_joint_no_input_drives_is_named_as_such(tmp_path):
    """The same camera pan without its servo (a passive swivel): (ii) says no input drives it."""
    text = CAMERA_PAN.read_text().replace('<limit effort="0.3" lower="-1.57" upper="1.57" velocity="2.0"/>',
                                          '<limit effort="0" lower="-1.57" upper="1.57" velocity="2.0"/>')
    path = tmp_path / "passive_pan.urdf"
    path.write_text(text)
    system = shapeplan.load(path)
    report = shapeplan.check(system)
    ii = next(p for p in report.properties if p.id == "ii")
    assert system.m == 1 and not ii.holds
    assert "no input drives 'camera_pan_joint'" in ii.reason and "--lock camera_pan_joint" in ii.reason


def test_a_wheel_inertia_written_for_a_cylinder_along_z_is_made_symmetric_about_the_axle(tmp_path):
    """The segway's wheels with their inertia tensors in the link frame (spin moment on z, the axle on y).

    Rolling straight feels only the moment about the axle; turning feels the moments across it,
    which would change with the wheel angle. The loader keeps the moment about the axle, takes
    the two across it as their mean and says so, naming the axis the tensor was written for.
    """
    text = (Path(shapeplan.__file__).parent.parent / "robots" / "segway" / "segway.urdf").read_text()
    text = text.replace('<origin xyz="0 0 0" rpy="1.5708 0 0"/>\n      <mass', '<origin xyz="0 0 0" rpy="0 0 0"/>\n      <mass')
    path = tmp_path / "segway_inertia_along_z.urdf"
    path.write_text(text)
    system = shapeplan.load(path)
    said = [w for w in system.model_info.warnings if "across the axle differ" in w]
    assert len(said) == 2 and all("symmetric about the link's z axis" in w for w in said)
    assert "taken as their mean 0.00381667 kg m^2" in said[0]
    report = shapeplan.check(system)
    symmetry = next(p for p in report.properties if p.id == "plane_symmetry")
    assert symmetry.holds
    drive = system.differential
    wheel = drive.model.inertias[drive.model.getJointId("left_wheel_joint")]
    axle = np.array([0.0, 1.0, 0.0])
    across = np.eye(3) - np.outer(axle, axle)
    assert float(axle @ wheel.inertia @ axle) == pytest.approx(0.00263333, abs=1e-12)  # the file's moment about y
    assert np.allclose(across @ wheel.inertia @ across, 0.5 * (0.00263333 + 0.005) * across, atol=1e-12)
    plan = shapeplan.plan(system, shapeplan.paper_motion("figure8"))
    assert plan.max_error_m <= 1e-6


def test_a_push_on_the_command_line_is_a_horizontal_impulse_x_y(capsys):
    """``--push T,IX,IY`` for a two-wheeler that steers; one component is refused naming both axes."""
    assert main(["simulate", "segway", "circle", "--duration", "2", "--push", "1,0.5,-0.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["balanced"] and out["cross_track_max_run_m"] > 1e-4  # the push took it off the path
    assert main(["simulate", "segway", "circle", "--duration", "2", "--push", "1,0.5"]) == 2
    assert "moves along 2 axes (x, y): give 2 components" in capsys.readouterr().err


# The floor's rolling resistance in the plane -----------------------------------------------------

def test_each_wheel_carries_its_share_of_the_weight_and_meets_its_own_resistance(tmp_path):
    """The lever rule on the COM's offset along the axle; the law's force at each contact's speed."""
    p = GENERAL_EXAMPLE  # the body's COM 2 cm to the right
    path = tmp_path / "twip_general.urdf"
    path.write_text(_twip_urdf(p, "twip_general"))
    mu = 1e-4
    drive = shapeplan.load(path, rolling_resistance=mu).differential
    weight = (p.m_b + 2 * p.m_w) * drive.model.gravity.linear[2] * -1.0
    across = p.m_b * p.c[1] / (p.m_b + 2 * p.m_w)
    expected = weight * np.array([across + p.b / 2, p.b / 2 - across]) / p.b
    np.testing.assert_allclose(drive.wheel_loads(), expected, rtol=1e-12)
    eps = drive.resistance[0].speed_scale
    sat = lambda v: v / math.sqrt(v * v + eps * eps)  # noqa: E731
    k = mu * expected / p.r  # each wheel's force scale [N]
    rng = np.random.default_rng(5)
    for nu in [np.array([0.7, 0.0, 0.3]), np.array([0.0, 1.2, 0.0]), *rng.uniform(-1.5, 1.5, (4, 3))]:
        v = nu[0] - np.array([p.b / 2, -p.b / 2]) * nu[1]  # the contacts' forward speeds, left and right
        f = -k * np.array([sat(x) for x in v])
        Q = drive.resistance_force(nu)[0]
        np.testing.assert_allclose(Q, [f.sum(), -(p.b / 2) * (f[0] - f[1]), 0.0], atol=1e-15)
        assert Q @ nu == pytest.approx(f @ v, rel=1e-12) and Q @ nu <= 0.0  # it only takes power
        np.testing.assert_allclose(drive._resistance_one(nu), Q, atol=1e-15)
        free = shapeplan.load(path).differential
        np.testing.assert_allclose(drive.inverse(0.1, nu, np.zeros(3))[0], free.inverse(0.1, nu, np.zeros(3))[0] - Q,
                                   atol=1e-12)


def test_a_plan_on_a_resisting_floor_pays_each_wheels_share_and_tracks_on_it():
    """The segway's figure-8 on a floor of 1e-4 m: exact in its model, each wheel torque μ N_j more."""
    free = shapeplan.load("segway")
    floor = shapeplan.load("segway", rolling_resistance=1e-4)
    assert floor.rolling_resistance == 1e-4 and len(floor.differential.resistance) == 2
    assert next(p for p in shapeplan.check(floor).properties if p.id == "plane_symmetry").holds
    planned = {name: shapeplan.plan(system, shapeplan.paper_motion("figure8"))
               for name, system in (("free", free), ("floor", floor))}
    assert planned["floor"].max_error_m <= 1e-6
    extra = planned["floor"].tau - planned["free"].tau  # the wheels push against the floor's torque μ N_j
    share = 1e-4 * floor.differential.wheel_loads()
    assert np.all(extra.mean(axis=0) == pytest.approx(share, rel=0.02))  # measured 0.4 % under (smooth through rest)
    tracked = {name: shapeplan.simulate(floor, plan, duration=20.0) for name, plan in planned.items()}
    assert all(r.balanced for r in tracked.values())
    # measured 5.8 µm against 131 µm: the free-rolling plan leaves the controller the floor's torque to find
    assert tracked["floor"].extra["cross_track_max_run_m"] < 2e-5 < tracked["free"].extra["cross_track_max_run_m"]


def test_a_world_rooted_robot_is_not_told_to_lock_its_own_rail(tmp_path):
    """The cart-pole with a pan joint no input drives: the hint names the pan, never the driven rail."""
    cartpole = Path(shapeplan.__file__).resolve().parent.parent / "robots" / "cartpole" / "cartpole.urdf"
    text = cartpole.read_text()
    root = text.index("</robot>")
    pan = """
  <link name="pan_disc"><inertial><mass value="0.2"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.002"/></inertial></link>
  <joint name="pan" type="continuous"><parent link="cart"/><child link="pan_disc"/><axis xyz="0 0 1"/></joint>
"""
    path = tmp_path / "cartpole_pan.urdf"
    path.write_text(text[:root] + pan + text[root:])
    ii = next(p for p in shapeplan.check(shapeplan.load(path)).properties if p.id == "ii")
    assert not ii.holds and "no input drives 'pan'" in ii.reason and "--lock pan " in ii.reason
    assert "cart_x" not in ii.reason.split("too many")[1]


def test_a_floor_resistance_is_refused_for_a_robot_whose_weight_is_outside_its_track(tmp_path):
    text = (Path(shapeplan.__file__).resolve().parent.parent / "robots" / "segway" / "segway.urdf").read_text()
    path = tmp_path / "segway_side_heavy.urdf"
    path.write_text(text.replace('<origin xyz="0.01 0 -0.02" rpy="0 0 0"/>', '<origin xyz="0.01 0.3 -0.02" rpy="0 0 0"/>'))
    system = shapeplan.load(path)
    assert system.differential.wheel_loads().min() < 0.0
    with pytest.raises(shapeplan.InputError, match="centre of mass lies outside its track"):
        system.with_rolling_resistance(1e-4)


def test_ros2_control_command_interfaces_are_the_motors_and_their_range_the_ratings(tmp_path):
    """ROS 2 declares motors in <ros2_control>, not <transmission>: an effort interface's min/max is the rating."""
    path = FIXTURES / "wild" / "ros2_control_balancer.urdf"
    system = shapeplan.load(path)
    assert system.differential is not None
    np.testing.assert_array_equal(system.differential.effort_limits, [2.0, 2.0])
    assert system.model_info.input_sources == ("the ground drive, from a <ros2_control> command interface",)
    said = [w for w in system.model_info.warnings if "effort command interface ranges to ±2" in w]
    assert len(said) == 2
    # diff_drive_controller's velocity interfaces: still the motors, with no rating the file gives
    velocity = tmp_path / "ros2_velocity.urdf"
    velocity.write_text(path.read_text().replace('<command_interface name="effort">', '<command_interface name="velocity">'))
    steered = shapeplan.load(velocity).differential
    assert steered is not None and np.all(np.isinf(steered.effort_limits))
    # state interfaces alone measure a joint, they do not drive it
    measured = tmp_path / "ros2_state_only.urdf"
    text = path.read_text()
    start, end = text.index("<ros2_control"), text.index("</ros2_control>")
    block = text[start:end]
    while "<command_interface" in block:
        a = block.index("<command_interface")
        block = block[:a] + block[block.index("</command_interface>", a) + len("</command_interface>"):]
    measured.write_text(text[:start] + block + text[end:])
    assert shapeplan.load(measured).differential is None
    assert main(["check", str(measured)]) == 1


def test_a_two_wheeler_whose_body_hangs_below_the_axle_is_told_it_swings(tmp_path, capsys):
    text = (Path(shapeplan.__file__).resolve().parent.parent / "robots" / "segway" / "segway.urdf").read_text()
    path = tmp_path / "segway_hanging.urdf"
    path.write_text(text.replace('<origin xyz="0.01 0 -0.02" rpy="0 0 0"/>', '<origin xyz="0.0 0 -0.45" rpy="0 0 0"/>'))
    hyperbolic = next(p for p in shapeplan.check(shapeplan.load(path)).properties if p.id == "pitch_hyperbolic")
    assert not hyperbolic.holds and max(hyperbolic.evidence["rates_at_rest"]) <= 1e-6
    assert "centre of mass hangs below the axle, so it swings rather than balances" in hyperbolic.reason
    assert main(["plan", str(path), "circle"]) == 1
    assert "hangs below the axle" in capsys.readouterr().err


def test_a_drive_plugins_wheel_separation_that_is_not_the_track_is_said(tmp_path):
    source = FIXTURES / "wild" / "ros2_balancer_footprint.urdf"
    assert not [w for w in shapeplan.load(source).model_info.warnings if "apart" in w]  # 0.38 m, as the wheels
    path = tmp_path / "ros2_separation.urdf"
    path.write_text(source.read_text().replace("<wheel_separation>0.38</wheel_separation>",
                                               "<wheel_separation>0.34</wheel_separation>"))
    [said] = [w for w in shapeplan.load(path).model_info.warnings if "apart" in w]
    assert "says <wheel_separation>0.34</wheel_separation>, but the wheels touch the floor 0.38 m apart" in said
    assert "gets 0.895 times the yaw rate it asks for" in said


def test_a_two_wheeler_on_a_caster_is_told_it_stands_by_itself(tmp_path, capsys):
    """A TurtleBot-style caster sphere on the floor behind the axle: not a balancing robot, said as such (exit 2)."""
    text = (FIXTURES / "wild" / "ros2_control_balancer.urdf").read_text()
    caster = """  <joint name="caster_back_joint" type="fixed">
    <parent link="base_link"/><child link="caster_back_link"/><origin xyz="-0.08 0 -0.0625"/>
  </joint>
  <link name="caster_back_link">
    <collision><geometry><sphere radius="0.02"/></geometry></collision>
    <inertial><mass value="0.005"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
"""
    path = tmp_path / "caster_bot.urdf"
    path.write_text(text.replace("  <ros2_control", caster + "  <ros2_control", 1))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "a collision sphere of link 'caster_back_link' both touch the ground" in err
    assert "a caster or a skid, on which the robot stands by itself and does not balance" in err
