"""URDFs written in the styles of published balancing robots, loaded as a user would (issue 9).

The files in ``tests/fixtures/wild/`` are the project's own, each in the habits of one kind of
published file (xacro-expanded ROS 2 balancer under base_footprint, Gazebo ballbot on a revolute
gimbal, CAD-exported wheel-legged biped with mesh wheels, gearbox joints, Drake two-wheeler,
cart-poles hanging or standing). Each is checked against an independent answer: a closed form,
or the same robot written in a form the project already reads.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan.errors import ModelError
from conftest import run_cli
from test_conventions import same_dynamics

WILD = Path(__file__).resolve().parent / "fixtures" / "wild"
TOL = 1e-10
G = 9.81


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _in_q(system: shapeplan.System, r, dr, M_r, h_r, G_r):
    """Closed-form M, h, G in independent coordinates ``r`` mapped to the system's ``q = T (r - r_eq)``."""
    Ti = np.linalg.inv(system.coordinates.T)
    q = system.coordinates.T @ (r - system.coordinates.r_eq)
    dq = system.coordinates.T @ dr
    return q, dq, Ti.T @ M_r @ Ti, Ti.T @ h_r, Ti.T @ G_r


# Two wheels on one axle, against the closed form of a wheeled inverted pendulum ------------------

def _segway():
    """segway_gearbox_caster.urdf lumped: body 15 kg (COM 0.6 m up, 1.8 kg m^2) with a 0.05 kg caster at (0.3, -0.2)."""
    mb = 15.05
    dx, dz = 0.05 * 0.3 / mb, (15 * 0.6 - 0.05 * 0.2) / mb
    Ib = 1.8 + 15 * (dx**2 + (0.6 - dz) ** 2) + 2e-6 + 0.05 * ((0.3 - dx) ** 2 + (0.2 + dz) ** 2)
    # wheels 2.5 kg, spin inertia izz = 0.072 in a frame turned by rpy="1.5708 0 0"; shafts 0.2 kg, iyy = 2e-4
    return mb, dx, dz, Ib, 2 * (2.5 + 0.2), 2 * (0.072 + 2e-4)


#: file, load options, wheel radius [m], body mass [kg], body COM ahead of and above the axle [m],
#: body pitch inertia about its COM [kg m^2], wheels' mass [kg], wheels' spin inertia [kg m^2],
#: input effort limit [N m]
TWO_WHEELERS = [
    ("ros2_balancer_footprint.urdf", {}, 0.1, 8.0, 0.0, 0.25, 0.18, 1.2, 0.006, 12.0),
    ("drake_floating_two_wheeler.urdf", {}, 0.15, 4.0, 0.0, 0.2, 0.05, 1.0, 0.0112, math.inf),
    ("segway_gearbox_caster.urdf", {"lock": {"*backlash*": 0.0}}, 0.24, *_segway(), 60.0),
]


@pytest.mark.parametrize("name, options, r, mb, dx, dz, Ib, mw, Iw, limit", TWO_WHEELERS,
                         ids=[t[0] for t in TWO_WHEELERS])
def test_two_wheeler_has_the_closed_form_dynamics(name, options, r, mb, dx, dz, Ib, mw, Iw, limit):
    system = shapeplan.load(WILD / name, **options)
    assert system.model_info.ground.radius_m == pytest.approx(r, abs=1e-12)
    assert system.F.shape == (2, 1)
    np.testing.assert_allclose(system.effort_limits, [limit])
    # upright: the COM over the axle
    assert system.coordinates.r_eq[1] == pytest.approx(-math.atan2(dx, dz), abs=1e-9)
    rng = np.random.default_rng(3)
    for x, th, dxdt, dth in rng.uniform(-0.5, 0.5, size=(4, 4)):
        # x: axle position along the heading [m]; th: lean about the axle, top toward +x [rad]
        arm, drop = dz * math.cos(th) - dx * math.sin(th), -dx * math.cos(th) - dz * math.sin(th)
        M_r = np.array([[mb + mw + Iw / r**2, mb * arm], [mb * arm, Ib + mb * (dx * dx + dz * dz)]])
        G_r = np.array([0.0, mb * G * drop])
        h_r = G_r + np.array([mb * drop * dth**2, 0.0])
        q, dq, M_q, h_q, G_q = _in_q(system, np.array([x, th]), np.array([dxdt, dth]), M_r, h_r, G_r)
        np.testing.assert_allclose(system.mass_matrix(q[None])[0], M_q, atol=TOL)
        np.testing.assert_allclose(system.gravity(q[None])[0], G_q, atol=TOL)
        np.testing.assert_allclose(system.bias(q[None], dq[None])[0], h_q, atol=TOL)


def test_sensor_link_of_1e5_kg_with_a_bad_inertia_is_massless():
    system = shapeplan.load(WILD / "ros2_balancer_footprint.urdf")
    assert "link 'imu_link' (line 84): mass 1e-05 kg is 1.09e-06 of the robot's 9.20001 kg (below 1e-05) and its " \
           "inertia is not positive semi-definite: taken as massless" in system.model_info.warnings


def test_drake_sphere_wheels_without_limits_are_motors_through_their_transmissions():
    system = shapeplan.load(WILD / "drake_floating_two_wheeler.urdf")
    info = system.model_info
    assert (info.root, info.ground.kind, info.ground.links) == ("floating", "wheel", ("left_wheel", "right_wheel"))
    assert system.coordinates.actuators == ("left_wheel_joint+right_wheel_joint",)


# A ballbot on a Gazebo gimbal (two revolute joints) is the ballbot on a spherical joint ----------


def _spherical_twin(text: str) -> str:
    """The gimbal ballbot with its two revolute joints and dummy written as one spherical joint."""
    start = text.index('  <joint name="ball_joint_x"')
    end = text.index('  <link name="ball_link">')
    sph = ('  <joint name="ball_joint" type="spherical">\n    <parent link="base_link"/>\n'
           '    <child link="ball_link"/>\n  </joint>\n')
    text = text[:start] + sph + text[end:]
    return text[:text.index("  <transmission")] + "</robot>\n"


def test_gimbal_ballbot_equals_its_spherical_twin(tmp_path):
    text = (WILD / "ballbot_dummy_links_gazebo.urdf").read_text()
    massless = text.replace('<inertial><mass value="0.001"/><inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" '
                            'izz="1e-9"/></inertial>', "")
    path = _write(tmp_path, "gimbal.urdf", massless)
    assert shapeplan.load(path).coordinates.actuators == ("ball_joint_x", "ball_joint_y")  # the transmissions
    # named about y, then x: the twin's order (its spherical joint's inputs about y, then x)
    gimbal = shapeplan.load(path, actuated=["ball_joint_y", "ball_joint_x"])
    twin = shapeplan.load(_write(tmp_path, "twin.urdf", _spherical_twin(text)), actuated=["ball_joint"])
    assert twin.coordinates.actuators == ("ball_joint_y", "ball_joint_x")
    assert same_dynamics(gimbal, twin) < TOL  # M, h, G and F


def test_gimbal_ballbot_as_published_says_its_dummy_rides_with_the_body():
    system = shapeplan.load(WILD / "ballbot_dummy_links_gazebo.urdf")
    info = system.model_info
    assert (info.ground.kind, info.ground.link, info.ground.radius_m) == ("ball", "ball_link", 0.1)
    assert "the gimbal's link(s) 'ball_dummy' (0.001 kg) between ball and body ride with the body" in info.warnings
    np.testing.assert_allclose(system.effort_limits, [40.0, 40.0])


def test_gimbal_joint_about_the_vertical_is_held_still(tmp_path):
    text = (WILD / "ballbot_dummy_links_gazebo.urdf").read_text()
    # a third, vertical joint (turntable) under the two horizontal ones, through another dummy
    text = text.replace('<child link="ball_link"/>\n    <axis xyz="0 1 0"/>',
                        '<child link="ball_dummy2"/>\n    <axis xyz="0 1 0"/>').replace(
        '  <link name="ball_link">',
        '  <link name="ball_dummy2"/>\n  <joint name="ball_joint_z" type="continuous">\n'
        '    <parent link="ball_dummy2"/><child link="ball_link"/><axis xyz="0 0 1"/>\n  </joint>\n'
        '  <link name="ball_link">')
    system = shapeplan.load(_write(tmp_path, "b.urdf", text))
    assert system.coordinates.actuators == ("ball_joint_x", "ball_joint_y")
    assert "joint 'ball_joint_z' turns about the vertical (a spin of ball or body, which the model does not have): it is " \
           "held still" in system.model_info.warnings


def test_ball_on_one_revolute_joint_is_a_wheel(tmp_path):
    text = (WILD / "ballbot_dummy_links_gazebo.urdf").read_text()
    # the x joint welded: a sphere on one revolute joint through its centre is a point-contact wheel
    text = text.replace('<joint name="ball_joint_x" type="revolute">', '<joint name="ball_joint_x" type="fixed">')
    system = shapeplan.load(_write(tmp_path, "b.urdf", text))
    assert (system.model_info.ground.kind, system.n) == ("wheel", 2)


# Locked gearbox joints, mesh wheels ------------------------------------------------------------


def test_wheel_behind_a_locked_gearbox_joint_turns_with_its_motor(tmp_path):
    text = (WILD / "segway_gearbox_caster.urdf").read_text()
    locked = shapeplan.load(WILD / "segway_gearbox_caster.urdf", lock={"*backlash*": 0.0})
    welded = text
    for side in ("left", "right"):
        welded = welded.replace(f'<joint name="{side}_backlash_joint" type="revolute">',
                                f'<joint name="{side}_backlash_joint" type="fixed">')
    fixed = shapeplan.load(_write(tmp_path, "segway.urdf", welded))
    assert locked.model_info.ground.links == ("left_wheel", "right_wheel")  # not the caster
    assert locked.model_info.ground.radius_m == 0.24
    assert locked.coordinates.actuators == ("left_motor_joint+right_motor_joint",)
    np.testing.assert_allclose(locked.effort_limits, [60.0])
    assert same_dynamics(locked, fixed) < TOL


def test_gearbox_joint_left_free_is_named():
    # the wheels turn on short-range backlash joints behind their motors: locking those is the fix
    with pytest.raises(ModelError, match=r"joints 'left_motor_joint' \(continuous\), 'right_motor_joint' "
                                         r"\(continuous\) lie between the body and the ground contact 'left_wheel', "
                                         r"'right_wheel'.*lock those \(--lock 'left_backlash_joint,right_backlash_joint'"):
        shapeplan.load(WILD / "segway_gearbox_caster.urdf")


def test_mesh_wheels_take_the_lowest_axle_from_a_ground_radius_alone(tmp_path):
    mesh = shapeplan.load(WILD / "wheel_legged_mesh.urdf")
    ground = mesh.model_info.ground
    assert (ground.kind, ground.links, ground.radius_m) == ("wheel", ("l_wheel_link", "r_wheel_link"), 0.065)
    assert ground.source == "lowest wheel-joint axle; sidecar [ground] radius"
    # the same robot with cylinder collisions on its wheels needs no radius
    text = (WILD / "wheel_legged_mesh.urdf").read_text()
    for side in ("l", "r"):
        text = text.replace(f'<collision><geometry><mesh filename="package://wheel_legged/meshes/{side}_wheel_link.STL"/>'
                            '</geometry></collision>',
                            '<collision><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.065" '
                            'length="0.03"/></geometry></collision>')
    _write(tmp_path, "wl.shapeplan.toml", '[lock]\n"*_hip_joint" = 0.0\n"*_knee_joint" = 0.0\n')
    cylinders = shapeplan.load(_write(tmp_path, "wl.urdf", text))
    assert cylinders.model_info.ground.source.startswith("collision cylinders of links")
    assert same_dynamics(mesh, cylinders) < TOL
    # the body COM 3 cm ahead of the hips: the upright leans back, atan(m_b d / sum m_i z_i)
    heights = 5.2 * (0.05 + 0.36) + 2 * 0.6 * 0.27 + 2 * 0.4 * 0.09
    assert mesh.coordinates.r_eq[1] == pytest.approx(-math.atan2(5.2 * 0.03, heights), abs=1e-9)


# Cart-poles and a pendulum-driven sphere ---------------------------------------------------------


@pytest.mark.parametrize("name, upright, rate", [
    # Drake's pole hangs at 0 (COM 0.5 m below the pin, no rotational inertia): upright at -pi, sqrt(g / l)
    ("cartpole_drake_hanging.urdf", -math.pi, math.sqrt(G / 0.5)),
    # pole 0.2 kg at 0.5 m, 0.0167 kg m^2 about its COM: sqrt(m g l / (I + m l^2))
    ("cartpole_gazebo_rail.urdf", 0.0, math.sqrt(0.2 * G * 0.5 / (0.0167 + 0.2 * 0.25))),
])
def test_cartpole_upright_and_unstable_rate(name, upright, rate):
    import json
    result = run_cli("check", str(WILD / name), "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    system = shapeplan.load(WILD / name)
    angle = system.coordinates.r_eq[-1]  # -pi and pi are the same upright
    assert (math.cos(angle), math.sin(angle)) == pytest.approx((math.cos(upright), math.sin(upright)), abs=1e-9)
    hyperbolic = next(p for p in report["properties"] if p["id"] == "hyperbolic")
    assert hyperbolic["evidence"]["rates"] == pytest.approx([rate], rel=1e-6)


def test_pendulum_driven_sphere_is_told_it_hangs():
    result = run_cli("check", str(WILD / "pendulum_sphere_gazebo.urdf"))
    assert result.returncode == 1
    assert "warning: the 3 kg inside ball 'shell_link' hangs 120 mm below its centre at the reference pose: a " \
           "pendulum-driven sphere, which the ball model (a body balanced above the ball on a spherical joint) does " \
           "not describe" in result.stderr


@pytest.mark.parametrize("value", ["0", "1", "1e308"])
def test_locking_a_wheel_joint_is_refused_naming_it(value):
    result = run_cli("check", str(WILD / "ros2_balancer_footprint.urdf"), "--lock", f"wheel_left_joint={value}")
    assert result.returncode == 2
    assert "ros2_balancer_footprint.urdf:36: wheel link 'wheel_left_link' turns only on locked joint(s) " \
           "'wheel_left_joint'; a wheel on the ground must turn: leave its motor joint unlocked" in result.stderr


def test_locking_gearbox_and_motor_names_both():
    with pytest.raises(ModelError, match=r"wheel link 'left_wheel' turns only on locked joint\(s\) "
                                         r"'left_backlash_joint', 'left_motor_joint'"):
        shapeplan.load(WILD / "segway_gearbox_caster.urdf", lock={"*backlash*": 0.0, "left_motor_joint": 0.0})


def test_wheel_joints_a_cad_export_put_apart_are_moved_onto_one_axle(tmp_path):
    text = (WILD / "ros2_balancer_footprint.urdf").read_text()
    right = '<origin xyz="0 -0.19 0" rpy="-1.5708 0 0"/>'
    # the right wheel's joint 0.8 mm above the left's: each is 0.4 mm off their common axle
    apart = shapeplan.load(_write(tmp_path, "apart.urdf", text.replace(right, right.replace("0 -0.19 0", "0 -0.19 0.0008"))))
    both = text.replace(right, right.replace("0 -0.19 0", "0 -0.19 0.0004")).replace(
        '<origin xyz="0 0.19 0" rpy="-1.5708 0 0"/>', '<origin xyz="0 0.19 0.0004" rpy="-1.5708 0 0"/>')
    aligned = shapeplan.load(_write(tmp_path, "aligned.urdf", both))
    assert "joint 'wheel_right_joint' of wheel 'wheel_right_link' is 0.4 mm off the common axle of " \
           "'wheel_left_link', 'wheel_right_link' (a CAD export's offset): moved onto it" in apart.model_info.warnings
    assert apart.coordinates.external_names == ["ground_x"]
    assert same_dynamics(apart, aligned) < TOL


def test_mesh_ball_takes_the_spherical_joints_child_from_a_ground_radius_alone(tmp_path):
    text = (WILD / "ballbot_arms_pybullet.urdf").read_text()
    mesh = text.replace('<collision><geometry><sphere radius="0.125"/></geometry></collision>',
                        '<collision><geometry><mesh filename="meshes/ball.stl"/></geometry></collision>')
    _write(tmp_path, "mesh.shapeplan.toml", '[ground]\nradius = 0.125\n')
    lock = {"J?A*": 0.0, "J?F*": 0.0}
    from_mesh = shapeplan.load(_write(tmp_path, "mesh.urdf", mesh), actuated=["Joint_Ball"], lock=lock)
    sphere = shapeplan.load(WILD / "ballbot_arms_pybullet.urdf", actuated=["Joint_Ball"], lock=lock)
    ground = from_mesh.model_info.ground
    assert (ground.kind, ground.link, ground.radius_m) == ("ball", "Link_Ball", 0.125)
    assert ground.source == "child of spherical joint 'Joint_Ball'; sidecar [ground] radius"
    assert same_dynamics(from_mesh, sphere) < TOL


def test_wheels_with_pybullet_unlimited_effort_say_what_to_name(tmp_path):
    text = (WILD / "ros2_balancer_footprint.urdf").read_text().replace(
        '<limit effort="6.0" velocity="30.0"/>', '<limit effort="-1" velocity="-1"/>')
    # the drive plugin's wheel torque stands in for the missing effort limits: motors of 6 N m each
    plugin = shapeplan.load(_write(tmp_path, "p.urdf", text))
    assert plugin.m == 1 and plugin.effort_limits.tolist() == [12.0]
    # without the plugin's torque, the <ros2_control> effort commands still make them motors, without a rating
    unrated = shapeplan.load(_write(tmp_path, "u.urdf", text.replace("<max_wheel_torque>6</max_wheel_torque>", "")))
    assert unrated.m == 1 and np.isinf(unrated.effort_limits).all()
    text = text.replace("<max_wheel_torque>6</max_wheel_torque>", "").replace('<command_interface name="effort"/>', "")
    # nor the <ros2_control> block: the drive plugin that names the wheels makes them motors, unrated
    plugin_only = shapeplan.load(_write(tmp_path, "d.urdf", text))
    assert plugin_only.m == 1 and np.isinf(plugin_only.effort_limits).all()
    assert sum("drives it and gives no torque: taken as a motor without a rating" in w
               for w in plugin_only.model_info.warnings) == 2
    text = text.replace("<left_joint>wheel_left_joint</left_joint>", "").replace(
        "<right_joint>wheel_right_joint</right_joint>", "")
    path = _write(tmp_path, "b.urdf", text)
    idle = shapeplan.load(path)
    assert idle.m == 0
    assert "no motor drives the wheel: joint(s) wheel_left_joint, wheel_right_joint have no <limit effort> > 0 and " \
           "no <transmission> or <ros2_control> command interface; name them with --actuated " \
           "wheel_left_joint,wheel_right_joint (or [[actuator]] in the sidecar)" in idle.model_info.warnings
    named = shapeplan.load(path, actuated=["wheel_left_joint", "wheel_right_joint"])
    assert named.m == 1 and not any(w.startswith("no motor") for w in named.model_info.warnings)
    assert same_dynamics(named, shapeplan.load(WILD / "ros2_balancer_footprint.urdf")) < TOL


@pytest.mark.parametrize("footprint", ["root", "child"])
def test_mesh_wheels_take_their_radius_from_a_base_footprint_root_or_child(tmp_path, footprint):
    text = (WILD / "ros2_balancer_footprint.urdf").read_text()
    text = text.replace('<collision>\n      <geometry><cylinder radius="0.1" length="0.04"/></geometry>\n    </collision>',
                        '<collision><geometry><mesh filename="package://balancer/meshes/wheel.dae"/></geometry></collision>')
    if footprint == "child":  # base_link the root, the footprint fixed 0.1 m below it
        text = text.replace('<parent link="base_footprint"/>\n    <child link="base_link"/>\n    <origin xyz="0 0 0.1"',
                            '<parent link="base_link"/>\n    <child link="base_footprint"/>\n    <origin xyz="0 0 -0.1"')
    mesh = shapeplan.load(_write(tmp_path, "b.urdf", text))
    ground = mesh.model_info.ground
    assert (ground.kind, ground.links, ground.radius_m) == ("wheel", ("wheel_left_link", "wheel_right_link"), 0.1)
    assert ground.source == "axle height above 'base_footprint' (ROS puts base_footprint on the ground)"
    assert same_dynamics(mesh, shapeplan.load(WILD / "ros2_balancer_footprint.urdf")) < TOL


RIGHT_WHEEL = '''    <child link="wheel_right_link"/>
    <origin xyz="0 -0.19 0" rpy="-1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="6.0" velocity="30.0"/>'''


def test_wheel_mimic_that_agrees_with_the_rolling_is_dropped(tmp_path):
    text = (WILD / "ros2_balancer_footprint.urdf").read_text()
    mimic = text.replace(RIGHT_WHEEL, RIGHT_WHEEL + '\n    <mimic joint="wheel_left_joint" multiplier="1" offset="0"/>')
    system = shapeplan.load(_write(tmp_path, "m.urdf", mimic))
    assert "joint 'wheel_right_joint': its <mimic> of wheel joint 'wheel_left_joint' agrees with the rolling, which " \
           "couples both wheels already: dropped" in system.model_info.warnings
    assert system.coordinates.actuators == ("wheel_left_joint+wheel_right_joint",)
    assert same_dynamics(system, shapeplan.load(WILD / "ros2_balancer_footprint.urdf")) < TOL


def test_wheel_mimic_that_contradicts_the_rolling_exit_2(tmp_path):
    text = (WILD / "ros2_balancer_footprint.urdf").read_text()
    mimic = text.replace(RIGHT_WHEEL, RIGHT_WHEEL + '\n    <mimic joint="wheel_left_joint" multiplier="-1"/>')
    result = run_cli("check", str(_write(tmp_path, "m.urdf", mimic)))
    assert result.returncode == 2
    assert "m.urdf:57: joint 'wheel_right_joint' turns a wheel on the ground, so its angle follows the rolling, but " \
           "its <mimic> makes it follow joint 'wheel_left_joint' with multiplier -1, offset 0 (rolling gives " \
           "multiplier 1, offset 0); remove the <mimic>" in result.stderr


def _right_wheel_radius(radius: str) -> str:
    text = (WILD / "ros2_balancer_footprint.urdf").read_text()
    i = text.index('<link name="wheel_right_link">')
    return text[:i] + text[i:].replace('radius="0.1"', f'radius="{radius}"', 2)


def test_coaxial_wheels_of_different_radii_ask_for_one(tmp_path):
    result = run_cli("check", str(_write(tmp_path, "b.urdf", _right_wheel_radius("0.103"))))
    assert result.returncode == 2
    assert "wheels 'wheel_right_link' and 'wheel_left_link' are on one axle but their radii differ (0.103 m and " \
           "0.1 m, more than 2%); give [ground] radius = ... in b.shapeplan.toml to roll both on one radius" \
           in result.stderr


def test_coaxial_wheels_of_different_radii_roll_on_the_ground_radius(tmp_path):
    _write(tmp_path, "b.shapeplan.toml", "[ground]\nradius = 0.1\n")
    system = shapeplan.load(_write(tmp_path, "b.urdf", _right_wheel_radius("0.103")))
    assert system.model_info.ground.links == ("wheel_right_link", "wheel_left_link")
    assert system.model_info.ground.radius_m == 0.1
    assert same_dynamics(system, shapeplan.load(WILD / "ros2_balancer_footprint.urdf")) < TOL


def _raw(system: shapeplan.System, r: np.ndarray, dr: np.ndarray):
    """M, h, G and the input matrix in independent coordinates ``r``, from ``q = T (r - r_eq)``."""
    T = system.coordinates.T
    q, dq = T @ (r - system.coordinates.r_eq), T @ dr
    return (T.T @ system.mass_matrix(q[None])[0] @ T, T.T @ system.bias(q[None], dq[None])[0],
            T.T @ system.gravity(q[None])[0], T.T @ system.F)


def test_body_on_a_gimbal_above_a_root_ball_is_the_same_ballbot(tmp_path):
    text = (WILD / "ballbot_dummy_links_gazebo.urdf").read_text().replace(
        '<inertial><mass value="0.001"/><inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/></inertial>', "")
    # the ball as the root: ball -ball_joint_y-> dummy -ball_joint_x-> body
    root_ball = text.replace('<parent link="base_link"/>\n    <child link="ball_dummy"/>',
                             '<parent link="ball_dummy"/>\n    <child link="base_link"/>').replace(
        '<parent link="ball_dummy"/>\n    <child link="ball_link"/>', '<parent link="ball_link"/>\n    <child link="ball_dummy"/>')
    order = ["ball_joint_y", "ball_joint_x"]
    above = shapeplan.load(_write(tmp_path, "root_ball.urdf", root_ball), actuated=order)
    below = shapeplan.load(_write(tmp_path, "body_root.urdf", text), actuated=order)
    assert above.model_info.ground.link == "ball_link" and above.coordinates.actuators == tuple(order)
    assert "the gimbal's link(s) 'ball_dummy' (massless) between ball and body ride with the body" \
        in above.model_info.warnings
    rng = np.random.default_rng(7)
    for r, dr in zip(rng.uniform(-0.5, 0.5, size=(4, 4)), rng.uniform(-1.0, 1.0, size=(4, 4))):
        M_a, h_a, G_a, B_a = _raw(above, r, dr)
        M_b, h_b, G_b, B_b = _raw(below, r, dr)
        np.testing.assert_allclose(M_a, M_b, atol=TOL)
        np.testing.assert_allclose(h_a, h_b, atol=TOL)
        np.testing.assert_allclose(G_a, G_b, atol=TOL)
        # a joint's torque acts on its child: the body here, the ball below a body-rooted gimbal
        np.testing.assert_allclose(B_a, -B_b, atol=TOL)


def test_infinite_wheel_limits_are_unbounded(tmp_path):
    text = (WILD / "ros2_balancer_footprint.urdf").read_text().replace('type="continuous"', 'type="revolute"').replace(
        '<limit effort="6.0" velocity="30.0"/>', '<limit lower="-inf" upper="inf" effort="6.0" velocity="30.0"/>')
    system = shapeplan.load(_write(tmp_path, "b.urdf", text))
    assert "joint 'wheel_left_joint' (line 41): revolute <limit lower=\"-inf\" upper=\"inf\">: taken as unbounded" \
        in system.model_info.warnings
    assert same_dynamics(system, shapeplan.load(WILD / "ros2_balancer_footprint.urdf")) < TOL


def test_infinite_limit_the_wrong_way_round_exit_2(tmp_path):
    text = (WILD / "cartpole_gazebo_rail.urdf").read_text().replace('lower="-15"', 'lower="inf"')
    result = run_cli("check", str(_write(tmp_path, "c.urdf", text)))
    assert result.returncode == 2
    assert "joint 'slider_to_cart': <limit lower=\"inf\"> is not finite ('inf')" in result.stderr


def test_sphere_written_from_its_yoke_has_the_closed_form_zero_dynamics_rate():
    system = shapeplan.load(WILD / "sphere_yoke_root.urdf")
    assert (system.model_info.ground.kind, system.model_info.ground.radius_m) == ("wheel", 0.2)
    report = shapeplan.check(system)
    hyperbolic = next(p for p in report.properties if p.id == "hyperbolic")
    m, l, I, r = 3.0, -0.12, 0.006, 0.2  # yoke mass [kg], COM height [m], pitch inertia [kg m^2]; shell radius [m]
    assert hyperbolic.evidence["rates"] == pytest.approx([math.sqrt(m * G * l / (I + m * l * l + r * m * l))],
                                                         rel=1e-9)
    assert hyperbolic.evidence["com_height_m"] == pytest.approx(m * l / (m + 1.5), abs=1e-12)  # with the shell


def test_the_lock_hint_offers_only_the_files_joints_not_the_ground_models():
    arms = shapeplan.load(WILD / "ballbot_arms_pybullet.urdf", actuated=["Joint_Ball"])
    assert set(arms.model_info.ground_joints) >= {"ground_x", "ground_y", "lean_y", "lean_x"}
    ii = next(p for p in shapeplan.check(arms).properties if p.id == "ii")
    assert not ii.holds
    assert ii.reason.endswith("10 shape variables too many: lock the joints that are not part of the balancing "
                              "problem (--lock PATTERN[=VALUE] or the sidecar's [lock]); joints that could be "
                              "locked: JLA1, JLA2, JLA3, JLF1, JLF2, JRA1, JRA2, JRA3, JRF1, JRF2")
