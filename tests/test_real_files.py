"""What real files contain around the contact: rounding, hubs, revolute wheels, sliding balls, messages.

Each test reads a file the way published robots are written (``tests/fixtures/wild/``) or a
variant of one, and holds the result to an independent answer: the bundled robot the file
mirrors, the same file written without the quirk, or the exact words a user needs. Every
accepted quirk sits beside its refusal: the case that must still stop with a reason.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan.cli import main
from shapeplan.model.description import parse_urdf
from shapeplan.model.output_form import linearize
from shapeplan.errors import ModelError, SpecError
from shapeplan.planning.planner import plan
from shapeplan.planning.trajectories import paper_motion
from conftest import variant_file
from test_conventions import same_dynamics

FIXTURES = Path(__file__).resolve().parent / "fixtures"
WILD = FIXTURES / "wild"
TWO_WHEELER = FIXTURES / "published" / "wheeled_pendulum_gazebo.urdf"
SOLIDWORKS = WILD / "wheel_legged_solidworks.urdf"
LEGS = "left_hip_joint,left_knee_joint,right_hip_joint,right_knee_joint"
REVOLUTE_MESH = WILD / "balancer_revolute_wheels_mesh.urdf"
TOL = 1e-10


_variant = variant_file


def _linear_twins(a: shapeplan.System, b: shapeplan.System) -> None:
    """K⁰, the zero-dynamics rates and a line's plan of ``b`` equal ``a``'s."""
    la, lb = linearize(a), linearize(b)
    np.testing.assert_allclose(lb.K0, la.K0, rtol=0, atol=1e-12 * np.abs(la.K0).max())
    np.testing.assert_allclose(lb.rates, la.rates, rtol=1e-12)
    line = paper_motion("line", duration=3.0)
    pa, pb = plan(a, line), plan(b, line)
    assert pa.success and pb.success and pb.rmse_m <= 1e-8
    assert np.abs(np.asarray(pa.y_planned) - np.asarray(pb.y_planned)).max() <= 1e-9


# 1. Angles rounded by exporters ------------------------------------------------------------------

def test_wheel_axes_microradians_apart_are_snapped_onto_one_axle(tmp_path):
    # an axis written as a vector a little off the axle (no rpy to read as exact)
    path = _variant(tmp_path, TWO_WHEELER, ('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0.00005"/>'))
    system = shapeplan.load(path)
    assert system.coordinates.external_names == ["ground_x"]
    assert "wheel joint(s) 'left_wheel_joint' turn about axes up to 5e-05 rad off their common axle (angles " \
           "rounded by the exporter, such as 1.5708 for pi/2): snapped onto it" in system.model_info.warnings
    assert same_dynamics(system, shapeplan.load(TWO_WHEELER)) < TOL


def test_wheel_axis_far_off_the_axle_is_refused(tmp_path, capsys):
    # 10 mrad is a wheel mounted askew, not rounding: its joint does not turn it about its cylinder's axis
    path = _variant(tmp_path, TWO_WHEELER, ('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0.01"/>'))
    assert main(["check", str(path)]) == 2
    assert "joint 'left_wheel_joint' turns wheel 'left_wheel' about" in capsys.readouterr().err


def test_the_split_ignores_what_rounding_leaves_and_says_what_was_read_as_exact(tmp_path):
    # the exporter's frames: every wheel joint turned by rpy="+-1.5708 0 0" and spinning about its z axis
    edits = [('<origin xyz="0 0.18 -0.1" rpy="0 0 0"/>\n    <axis xyz="0 1 0"/>',
              '<origin xyz="0 0.18 -0.1" rpy="-1.5708 0 0"/>\n    <axis xyz="0 0 1"/>'),
             ('<origin xyz="0 -0.18 -0.1" rpy="0 0 0"/>\n    <axis xyz="0 -1 0"/>',
              '<origin xyz="0 -0.18 -0.1" rpy="1.5708 0 0"/>\n    <axis xyz="0 0 1"/>')]
    text = TWO_WHEELER.read_text()
    for old, new in edits:
        text = text.replace(old, new)
    # the wheels' inertials and cylinders were written for the unturned frame: now they are in the joint's
    text = text.replace('<origin xyz="0 0 0" rpy="1.5708 0 0"/>', '<origin xyz="0 0 0" rpy="0 0 0"/>')
    path = tmp_path / "cad.urdf"
    path.write_text(text)
    system = shapeplan.load(path, drive="planar")  # the twin of the bundled one, whose wheels act as one
    [said] = [w for w in system.model_info.warnings if "multiple of pi/2" in w]
    assert said.startswith("2 angle(s) within 0.002 rad of a multiple of pi/2") and "3.7e-06 rad" in said
    assert shapeplan.check(system).holds
    _linear_twins(shapeplan.load("wheeled_pendulum"), system)


# 2. Cylinders beside the wheel ------------------------------------------------------------------

def test_solidworks_wheel_legged_robot_locks_its_legs_from_one_message(capsys):
    assert main(["check", str(SOLIDWORKS)]) == 2
    err = capsys.readouterr().err
    assert "joints 'left_hip_joint' (revolute), 'left_knee_joint' (revolute), 'right_hip_joint' (revolute), " \
           "'right_knee_joint' (revolute) lie between the body and the ground contact 'left_wheel_link', " \
           "'right_wheel_link'" in err
    lock = re.search(r"--lock '([^']*)' holds them at 0", err).group(1)
    assert lock == LEGS
    assert main(["check", str(SOLIDWORKS), "--lock", lock]) == 0
    capsys.readouterr()
    assert main(["plan", str(SOLIDWORKS), "line", "--lock", lock, "--planar", "--json"]) == 0
    import json

    result = json.loads(capsys.readouterr().out)
    assert result["success"] and result["rmse_m"] < 1e-9


def test_hubs_and_stators_beside_the_wheel_are_mass_not_contact(tmp_path):
    system = shapeplan.load(SOLIDWORKS, lock={"*_hip_joint": 0.0, "*_knee_joint": 0.0})
    ground = system.model_info.ground
    assert (ground.kind, ground.radius_m, ground.links) == ("wheel", 0.06, ("left_wheel_link", "right_wheel_link"))
    assert "coaxial cylinders of links 'left_shank_link', 'right_shank_link' do not reach the ground" in ground.source
    # the same robot without its hub and stator cylinders: the collisions change nothing
    bare = re.sub(r"<collision>\s*<origin[^>]*/>\s*<geometry><cylinder radius=\"0\.0(25|35)\"[^>]*/></geometry>\s*"
                  r"</collision>", "", SOLIDWORKS.read_text())
    assert bare.count("<cylinder") == 2
    path = tmp_path / "bare.urdf"
    path.write_text(bare)
    assert same_dynamics(system, shapeplan.load(path, lock={"*_hip_joint": 0.0, "*_knee_joint": 0.0})) < TOL


def test_coaxial_wheels_of_genuinely_different_radii_stay_refused(tmp_path, capsys):
    # the right tyre 8 % smaller on its own wheel joint is a second wheel, not a hub
    text = SOLIDWORKS.read_text()
    i = text.index('<link name="right_wheel_link">')
    path = tmp_path / "unequal.urdf"
    path.write_text(text[:i] + text[i:].replace('radius="0.06"', 'radius="0.055"', 1))
    assert main(["check", str(path), "--lock", LEGS]) == 2
    assert "are on one axle but their radii differ (0.06 m and 0.055 m" in capsys.readouterr().err


# 3. Wheels as files write them ------------------------------------------------------------------

def test_mesh_wheels_on_revolute_joints_roll_on_a_ground_radius_alone(tmp_path):
    system = shapeplan.load(REVOLUTE_MESH)
    info = system.model_info
    assert (info.ground.kind, info.ground.radius_m) == ("wheel", 0.095)
    assert info.ground.source == "lowest wheel-joint axle; sidecar [ground] radius"
    assert "revolute wheel joint(s) 'left_wheel_joint' ([-62832, 62832] rad), 'right_wheel_joint' (none): rolling " \
           "turns a wheel past any limit, so they are taken as continuous and their position limits dropped" \
           in info.warnings
    assert parse_urdf(system.urdf_xml).joints["left_wheel_joint"].type == "continuous"
    # the same robot written with continuous joints and cylinder collisions
    text = REVOLUTE_MESH.read_text().replace('type="revolute"', 'type="continuous"').replace(
        '<limit lower="-62832" upper="62832" effort="8" velocity="40"/>', '<limit effort="8" velocity="40"/>')
    text = re.sub(r'<collision><geometry><mesh filename="package://balancer/meshes/wheel.stl"/></geometry></collision>',
                  '<collision><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.095" '
                  'length="0.04"/></geometry></collision>', text)
    path = tmp_path / "continuous.urdf"
    path.write_text(text)
    twin = shapeplan.load(path)
    assert twin.model_info.ground.source.startswith("collision cylinders")
    assert same_dynamics(system, twin) < TOL


def test_mesh_wheels_without_their_radius_or_without_wheel_joints_are_refused(tmp_path, capsys):
    bare = _variant(tmp_path, REVOLUTE_MESH, ("<robot", "<robot"))  # no sidecar beside it
    assert main(["check", str(bare)]) == 2
    assert "no collision sphere or horizontal cylinder found to stand on" in capsys.readouterr().err
    welded = REVOLUTE_MESH.read_text().replace('type="revolute"', 'type="fixed"')
    welded = welded.replace('name="chassis">', 'name="chassis">', 1)
    path = tmp_path / "welded.urdf"
    path.write_text(welded.replace("</robot>", '<joint name="tilt" type="revolute"><parent link="chassis"/>'
                                   '<child link="mast"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" '
                                   'velocity="1"/></joint><link name="mast"><inertial><mass value="0.1"/><inertia '
                                   'ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>'
                                   "</robot>"))
    path.with_name("welded.shapeplan.toml").write_text("[ground]\nradius = 0.095\n")
    with pytest.raises(SpecError, match=r"\[ground\] radius = 0\.095 was read, but no collision sphere or horizontal "
                                        r"cylinder is in the file.*no wheel joint.*add link = \"\.\.\.\" to \[ground\]"):
        shapeplan.load(path)


def test_float_max_effort_is_a_motor_without_a_limit(tmp_path):
    path = _variant(tmp_path, REVOLUTE_MESH, ('effort="8"', 'effort="3.4028235e+38"'), name="fmax.urdf",
                    sidecar="[ground]\nradius = 0.095\n")
    system = shapeplan.load(path)
    assert system.m == 1 and system.effort_limits.tolist() == [math.inf]
    assert any('<limit effort="3.4028235e+38"> (a float\'s largest value, several exporters\' "no limit"): a motor '
               "without a torque limit" in w for w in system.model_info.warnings)


def test_a_plane_collision_on_world_is_said_once(tmp_path, capsys):
    source = FIXTURES / "published" / "cartpole_drake.urdf"
    path = _variant(tmp_path, source, ('<link name="world"/>', '<link name="world"><collision><geometry>'
                                                               '<plane normal="0 0 1"/></geometry></collision></link>'))
    assert main(["check", str(path)]) == 0
    err = capsys.readouterr().err
    assert err.count("<plane> collision (a floor, not URDF geometry): ignored") == 1


def test_a_radius_below_what_the_wheel_inertia_allows_is_said(tmp_path):
    # a spin inertia of 0.0036 kg m^2 on 0.8 kg needs r >= 0.067 m: 0.04 m is impossible for any wheel
    path = _variant(tmp_path, REVOLUTE_MESH, ("<robot", "<robot"), name="small.urdf", sidecar="[ground]\nradius = 0.04\n")
    warnings = shapeplan.load(path).model_info.warnings
    assert any(w.startswith("wheel 'left_wheel': its spin inertia 0.0036 kg m^2 is more than any wheel (its mass on "
                            "the rim) of mass 0.8 kg and radius 0.04 m can have (0.00128 kg m^2)") and
               "(at least 0.06708 m: a diameter read as a radius?)" in w for w in warnings), warnings
    assert not any("spin inertia" in w for w in shapeplan.load(REVOLUTE_MESH).model_info.warnings)


# 4. A ball (or wheel) that only slides -----------------------------------------------------------

@pytest.mark.filterwarnings("ignore::shapeplan.planning.planner.InitialStateWarning")  # the circle starts moving
@pytest.mark.parametrize("bundled, file", [("ballbot", "ballbot_mpc_sliding.urdf"),
                                           ("wheeled_pendulum", "wheeled_pendulum_mpc_sliding.urdf")])
def test_a_contact_that_only_slides_rolls_like_the_bundled_robot(bundled, file):
    system = shapeplan.load(WILD / file)
    kind = "ball" if bundled == "ballbot" else "wheel"
    assert system.model_info.ground.kind == kind
    assert system.model_info.ground.source.startswith("visual ")
    assert any("a force at the centre of" in w and "are ignored" in w for w in system.model_info.warnings)
    assert any("the file only slides it" in w for w in system.model_info.warnings)
    ref = shapeplan.load(bundled)
    assert system.coordinates.external_names == ["ground_x", "ground_y"][: ref.n_x]
    _linear_twins(ref, system)
    circle = paper_motion("circle")
    assert abs(plan(system, circle).rmse_m - plan(ref, circle).rmse_m) < 1e-12


def test_a_sliding_ball_off_the_ground_is_refused_unless_ground_says_so(tmp_path, capsys):
    # the ball centre at the world origin: not one radius above the ground, so it is not recognised
    path = _variant(tmp_path, WILD / "ballbot_mpc_sliding.urdf", ('<origin xyz="0 0 0.1058" rpy="0 0 0"/>',
                                                                  '<origin xyz="0 0 0" rpy="0 0 0"/>'))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "link 'ball' (ball, radius 0.1058 m) slides on prismatic joint(s) 'base_x', 'base_y' from the world" in err
    assert 'add [ground] link = "ball" to ballbot_mpc_sliding.shapeplan.toml' in err
    path.with_name("ballbot_mpc_sliding.shapeplan.toml").write_text('[ground]\nlink = "ball"\n')
    _linear_twins(shapeplan.load("ballbot"), shapeplan.load(path))


def test_a_ground_table_on_a_world_rooted_file_with_nothing_sliding_is_refused(tmp_path, capsys):
    path = _variant(tmp_path, FIXTURES / "published" / "cartpole_drake.urdf", ("<robot", "<robot"),
                    sidecar='[ground]\nkind = "wheel"\n')
    assert main(["check", str(path)]) == 2
    assert "nothing slides on it like a ball or wheel; remove [ground]" in capsys.readouterr().err


# 5. Messages that finish the job ----------------------------------------------------------------

def test_over_actuation_says_where_each_input_comes_from_and_what_to_name(tmp_path):
    transmission = ('<transmission name="pole_trans"><type>transmission_interface/SimpleTransmission</type>'
                    '<joint name="theta"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>'
                    '<actuator name="pole_motor"/></transmission>\n</robot>')
    path = _variant(tmp_path, FIXTURES / "published" / "cartpole_drake.urdf", ("</robot>", transmission))
    reason = shapeplan.check(shapeplan.load(path))["ii"].reason
    assert reason.endswith("1 input too many: the inputs are 'x' (a <transmission>), 'theta' (a <transmission>); a "
                           "balancing robot's shape joints are passive, so if the file declares a motor the robot "
                           "does not have (a dummy transmission, an effort on a passive joint), name the real motors: "
                           "--actuated x")
    assert shapeplan.check(shapeplan.load(path, actuated=["x"])).holds


def test_gains_and_rates_say_their_units_and_what_is_held():
    report = shapeplan.check(shapeplan.load("wheeled_pendulum"))
    assert report["viii"].evidence["K0_units"] == ["lean [rad] per rad/s^2 of q_x[0] (conjugate to input 'motor')"]
    assert "zero dynamics with q_x held" in report.table()
    assert "per s (zero dynamics with the output, link 'axle', held)" in report.table()
    cart = shapeplan.check(shapeplan.load("cartpole"))
    assert cart["viii"].evidence["K0_units"][0].endswith("per m/s^2 of q_x[0] (conjugate to input 'cart_x')")


def test_the_report_never_prints_an_upright_it_did_not_find(tmp_path):
    # the pole's range excludes the upright: no pose in it where the cart's force holds gravity
    path = _variant(tmp_path, FIXTURES / "published" / "cartpole_drake.urdf",
                    ('<axis xyz="0 1 0"/>\n  </joint>', '<axis xyz="0 1 0"/>\n    <limit lower="0.4" upper="1.0" '
                     'effort="0" velocity="1"/>\n  </joint>'))
    system = shapeplan.load(path)
    assert not system.equilibrium.found
    table = shapeplan.check(system).table()
    assert "origin (upright equilibrium)" not in table
    assert "origin: no upright equilibrium found in the joints' ranges" in table


def test_a_gimbal_with_effort_limits_is_the_ball_drive_without_naming_it(tmp_path):
    # the README's rule: a joint with an effort limit is a motor, a ball's gimbal joints too
    text = re.sub(r"\s*<transmission.*?</transmission>", "", (WILD / "ballbot_dummy_links_gazebo.urdf").read_text(),
                  flags=re.S)
    path = tmp_path / "gimbal.urdf"
    path.write_text(text.replace('effort="40"', 'effort="15"'))
    system = shapeplan.load(path)
    assert system.coordinates.actuators == ("ball_joint_x", "ball_joint_y")
    np.testing.assert_allclose(system.effort_limits, [15.0, 15.0])
    assert not any(w.startswith("no motor drives") for w in system.model_info.warnings)
    assert system.model_info.input_sources == ('the ground drive, from <limit effort="15">',) * 2
