"""What published URDFs contain: each convention loads with one warning line and the right dynamics.

The fixtures in ``tests/fixtures/conventions`` are the bundled robots written the way Drake,
pybullet and Gazebo users write them. Where a fixture is a bundled robot in disguise, its
M, h and G must equal the bundled robot's to 1e-12 at random states; what leaves the model
ambiguous must still be an error naming the culprit (exit 2 on the CLI).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import shapeplan
from shapeplan.model.description import parse_urdf, read_description
from shapeplan.errors import ModelError

REPO = Path(__file__).resolve().parents[1]
FIXTURES = REPO / "tests" / "fixtures" / "conventions"
TOL = 1e-12


def same_dynamics(a: shapeplan.System, b: shapeplan.System, seed: int = 0, samples: int = 8) -> float:
    """Largest difference of M, h and G between two systems at the same random states."""
    assert a.coordinates.T.shape == b.coordinates.T.shape
    np.testing.assert_allclose(a.coordinates.T, b.coordinates.T, atol=TOL)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-0.6, 0.6, size=(samples, a.n))
    dq = rng.uniform(-1.0, 1.0, size=(samples, a.n))
    return max(float(np.abs(a.mass_matrix(q) - b.mass_matrix(q)).max()),
               float(np.abs(a.bias(q, dq) - b.bias(q, dq)).max()),
               float(np.abs(a.gravity(q) - b.gravity(q)).max()),
               float(np.abs(a.F - b.F).max()))


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "shapeplan", *args], capture_output=True, text=True,
                          cwd=REPO, timeout=120)


# Drake: default namespace, no <limit> -------------------------------------------------


def test_drake_cartpole_warnings_name_each_element():
    d = read_description(FIXTURES / "drake_cartpole.urdf")
    assert d.warnings == (
        '<robot> (line 4): default XML namespace xmlns="http://drake.mit.edu" ignored (read as plain URDF)',
        "joint 'x' (line 30): prismatic without <limit>: taken as unbounded, with no motor unless named",
        "joint 'theta' (line 36): revolute without <limit>: taken as unbounded, with no motor unless named",
    )
    assert d.joints["theta"].lower is None and d.joints["theta"].upper is None
    assert d.source_xml.count('xmlns="http://drake.mit.edu"') == 1
    assert 'xmlns="http://drake.mit.edu"' not in d.xml  # the normalised text Pinocchio gets
    assert d.transmissions == ("x",)


def test_drake_cartpole_equals_bundled_cartpole():
    drake = shapeplan.load(FIXTURES / "drake_cartpole.urdf")
    bundled = shapeplan.load("cartpole")
    assert drake.coordinates.independent == ("x", "theta")
    assert same_dynamics(drake, bundled) < TOL
    assert drake.model_info.warnings == read_description(FIXTURES / "drake_cartpole.urdf").warnings
    assert shapeplan.check(drake).holds


# pybullet: static mass-0 root, effort="-1", negligible sensor link -------------------------


def test_pybullet_cartpole_warnings():
    d = read_description(FIXTURES / "pybullet_cartpole.urdf")
    assert len(d.warnings) == 3
    assert d.warnings[0].startswith("joint 'slider_to_cart' (line 29): <limit> with effort=\"-1\" and velocity=\"-1\"")
    assert "link 'slideBar' (line 10): root link with mass 0" in d.warnings[1]
    assert d.warnings[2].startswith("link 'imu' (line 46): mass 1e-08 kg is 9.09e-09 of the robot's 1.1 kg (below 1e-05)")
    assert d.links["slideBar"].inertial is None and d.links["imu"].inertial is None
    assert d.joints["slider_to_cart"].effort is None  # no effort limit: passive unless named
    assert d.root == "slideBar"


def test_pybullet_cartpole_equals_bundled_cartpole():
    pyb = shapeplan.load(FIXTURES / "pybullet_cartpole.urdf", actuated=["slider_to_cart"])
    assert same_dynamics(pyb, shapeplan.load("cartpole")) < TOL


def test_pybullet_cartpole_without_a_named_motor_has_no_input():
    # effort="-1" is no effort limit, so no joint is a motor until one is named.
    assert shapeplan.load(FIXTURES / "pybullet_cartpole.urdf").m == 0


def test_light_link_with_valid_inertia_is_kept(tmp_path):
    text = (FIXTURES / "pybullet_cartpole.urdf").read_text().replace('iyy="-1e-9"', 'iyy="1e-9"')
    d = parse_urdf(text, path=tmp_path / "p.urdf")
    assert d.links["imu"].inertial is not None and d.links["imu"].inertial.mass == 1e-8
    assert not any("imu" in w for w in d.warnings)


def test_heavy_link_with_invalid_inertia_is_an_error(tmp_path):
    # 1 g is not negligible against 1.1 kg: a bad inertia there is a real error.
    text = (FIXTURES / "pybullet_cartpole.urdf").read_text().replace('<mass value="1e-8"/>', '<mass value="1e-3"/>')
    with pytest.raises(ModelError, match=r"p\.urdf:\d+: link 'imu': inertia is not positive definite"):
        parse_urdf(text, path=tmp_path / "p.urdf")


def test_light_but_not_negligible_link_says_the_threshold(tmp_path):
    text = (FIXTURES / "pybullet_cartpole.urdf").read_text().replace('<mass value="1e-8"/>', '<mass value="1e-4"/>')
    with pytest.raises(ModelError, match=r"link 'imu': inertia is not positive definite.*\[link of 0.0001 kg: only links "
                                         r"lighter than 1e-05 of the robot's 1.1001 kg are taken as massless"):
        parse_urdf(text, path=tmp_path / "p.urdf")


def test_mass_zero_frame_on_a_fixed_joint_is_massless(tmp_path):
    # Feet and sensor frames written with mass 0 and a small inertia (as in legged robots' files).
    text = (FIXTURES / "pybullet_cartpole.urdf").read_text().replace('<mass value="1e-8"/>', '<mass value="0"/>')
    path = tmp_path / "p.urdf"
    path.write_text(text)
    d = read_description(path)
    assert d.links["imu"].inertial is None
    assert "link 'imu' (line 46): mass 0 with a non-zero inertia, on fixed joint 'imu_joint': taken as a massless " \
           "frame (its inertia is dropped)" in d.warnings
    pyb = shapeplan.load(path, actuated=["slider_to_cart"])
    assert same_dynamics(pyb, shapeplan.load("cartpole")) < TOL


def test_mass_zero_is_still_an_error_below_the_root(tmp_path):
    text = (FIXTURES / "pybullet_cartpole.urdf").read_text().replace('<mass value="0.1"/>', '<mass value="0"/>')
    with pytest.raises(ModelError, match=r"link 'pole': mass must be positive, got 0"):
        parse_urdf(text, path=tmp_path / "p.urdf")


# spherical joints -------------------------------------------------------------------------

EXPLICIT_HINGE = """  <joint name="hinge_x" type="revolute">
    <parent link="cart"/><child link="hx"/><origin xyz="0 0 0.05"/><axis xyz="1 0 0"/>
    <limit lower="-9" upper="9" effort="0" velocity="1"/>
  </joint>
  <link name="hx"/>
  <joint name="hinge_y" type="revolute">
    <parent link="hx"/><child link="hy"/><axis xyz="0 1 0"/><limit lower="-9" upper="9" effort="0" velocity="1"/>
  </joint>
  <link name="hy"/>
  <joint name="hinge_z" type="revolute">
    <parent link="hy"/><child link="pole"/><axis xyz="0 0 1"/><limit lower="-9" upper="9" effort="0" velocity="1"/>
  </joint>
"""


def _explicit_spherical_text() -> str:
    text = (FIXTURES / "spherical_cartpole.urdf").read_text()
    start = text.index('  <joint name="hinge" type="spherical">')
    end = text.index("</joint>", start) + len("</joint>\n")
    return text[:start] + EXPLICIT_HINGE + text[end:]


def test_spherical_joint_is_kept_declared_and_expanded_for_pinocchio():
    d = read_description(FIXTURES / "spherical_cartpole.urdf")
    assert d.joints["hinge"].type == "spherical" and d.joints["hinge"].movable
    assert d.warnings == ("joint 'hinge' (line 25): spherical (pybullet's extension, which Pinocchio does not "
                          "read): modelled as revolute joints hinge_x, hinge_y, hinge_z about x, y, z through "
                          "massless links",)
    model = pin.buildModelFromXML(d.xml)
    assert list(model.names) == ["universe", "cart_x", "cart_y", "hinge_x", "hinge_y", "hinge_z"]
    assert 'type="spherical"' in d.source_xml and 'type="spherical"' not in d.xml


def test_spherical_joint_has_the_dynamics_of_three_revolute_joints(tmp_path):
    explicit = tmp_path / "explicit.urdf"
    explicit.write_text(_explicit_spherical_text())
    a = shapeplan.load(FIXTURES / "spherical_cartpole.urdf")
    b = shapeplan.load(explicit)
    assert a.coordinates.independent == b.coordinates.independent == ("cart_x", "cart_y", "hinge_x", "hinge_y", "hinge_z")
    assert same_dynamics(a, b) < TOL


def test_spherical_joint_locked_about_the_vertical_is_a_two_axis_hinge():
    s = shapeplan.load(FIXTURES / "spherical_cartpole.urdf", lock={"hinge_z": 0.0})
    assert s.coordinates.independent == ("cart_x", "cart_y", "hinge_x", "hinge_y")
    assert s.model_info.locked == {"hinge_z": 0.0}
    assert shapeplan.check(s).holds
    # Tilting about y alone is the bundled cartpole3d's pole_y (its chain is y then x).
    ref = shapeplan.load("cartpole3d")
    q = np.array([[0.2, -0.1, 0.0, 0.3]])
    q_ref = np.array([[0.2, -0.1, 0.3, 0.0]])  # cartpole3d order: cart_x, cart_y, pole_y, pole_x
    assert abs(s.gravity(q)[0, 3] - ref.gravity(q_ref)[0, 2]) < TOL
    assert abs(s.mass_matrix(q)[0, 3, 3] - ref.mass_matrix(q_ref)[0, 2, 2]) < TOL


def test_drake_ball_joint_is_spherical(tmp_path):
    text = (FIXTURES / "spherical_cartpole.urdf").read_text().replace('type="spherical"', 'type="ball"')
    d = parse_urdf(text, path=tmp_path / "b.urdf")
    assert d.joints["hinge"].type == "spherical"
    assert d.warnings[0] == "joint 'hinge' (line 25): type 'ball' (Drake) read as 'spherical'"
    assert "hinge_x, hinge_y, hinge_z" in d.warnings[1]


def test_spherical_joint_locked_whole():
    s = shapeplan.load(FIXTURES / "spherical_cartpole.urdf", lock={"hinge": 0.0})
    assert s.coordinates.independent == ("cart_x", "cart_y")
    assert s.model_info.locked == {"hinge": 0.0}


def test_spherical_axis_can_be_actuated_the_whole_joint_cannot():
    s = shapeplan.load(FIXTURES / "spherical_cartpole.urdf", actuated=["cart_x", "hinge_x"], lock={"hinge_z": 0.0})
    assert s.coordinates.actuators == ("cart_x", "hinge_x")
    result = run_cli("check", str(FIXTURES / "spherical_cartpole.urdf"), "--actuated", "hinge")
    assert result.returncode == 2, result.stderr
    assert "names spherical joint 'hinge', which is modelled as hinge_x, hinge_y, hinge_z (3 DoF)" in result.stderr


def test_spherical_expansion_name_clash_is_an_error(tmp_path):
    text = (FIXTURES / "spherical_cartpole.urdf").read_text().replace('<link name="cart_x_link"/>', '<link name="hinge_link_x"/>')
    text = text.replace('<child link="cart_x_link"/>', '<child link="hinge_link_x"/>')
    text = text.replace('<parent link="cart_x_link"/>', '<parent link="hinge_link_x"/>')
    with pytest.raises(ModelError, match=r"joint 'hinge': spherical joints are expanded .* but 'hinge_link_x' already exists"):
        parse_urdf(text, path=tmp_path / "s.urdf")


# limits -----------------------------------------------------------------------------------


def test_drake_joint_extension_is_an_error_naming_it(tmp_path):
    text = (FIXTURES / "drake_cartpole.urdf").read_text().replace(
        "</robot>", '  <drake:joint name="slide" type="planar"><drake:parent link="world"/>'
                    '<drake:child link="cart"/></drake:joint>\n</robot>')
    with pytest.raises(ModelError, match=r"d\.urdf:\d+: <drake:joint name=\"slide\"> is a Drake extension that changes "
                                         r"the kinematics \(a planar or ball joint between two links\)"):
        parse_urdf(text, path=tmp_path / "d.urdf")


def test_revolute_limit_without_lower_and_upper_is_unbounded(tmp_path):
    text = (FIXTURES / "drake_cartpole.urdf").read_text().replace(
        '<dynamics damping="0"/>', '<limit effort="2" velocity="5"/>')
    d = parse_urdf(text, path=tmp_path / "d.urdf")
    theta = d.joints["theta"]
    assert (theta.lower, theta.upper, theta.effort) == (None, None, 2.0)
    assert any("joint 'theta'" in w and "without lower and upper: taken as unbounded" in w for w in d.warnings)
    model = pin.buildModelFromXML(d.xml)
    assert model.upperPositionLimit[model.joints[model.getJointId("theta")].idx_q] == 1e6


def test_limit_without_velocity(tmp_path):
    text = (FIXTURES / "drake_cartpole.urdf").read_text().replace(
        '<dynamics damping="0"/>', '<limit lower="-1" upper="1" effort="2"/>')
    d = parse_urdf(text, path=tmp_path / "d.urdf")
    assert d.joints["theta"].effort == 2.0
    assert any("joint 'theta'" in w and "no 'velocity'" in w for w in d.warnings)
    pin.buildModelFromXML(d.xml)  # Pinocchio accepts the filled-in limit


def test_empty_robot_name_is_the_file_stem(tmp_path):
    text = (FIXTURES / "pybullet_cartpole.urdf").read_text().replace('<robot name="physics">', '<robot name="">')
    d = parse_urdf(text, path=tmp_path / "humanoid.urdf")
    assert d.name == "humanoid"
    assert "<robot> (line 5): empty name: called 'humanoid' after the file" in d.warnings


def test_drake_unnamed_visual_materials_keep_their_visuals():
    d = read_description(FIXTURES / "drake_cartpole.urdf")
    model = pin.buildModelFromXML(d.xml)
    visuals = pin.buildGeomFromUrdfString(model, d.xml, pin.GeometryType.VISUAL)
    assert visuals.ngeoms == 2  # urdfdom drops a visual whose <material> has no name
    assert '<material name="cart_visual_0">' in d.xml


def test_plain_file_is_handed_to_pinocchio_as_written():
    d = read_description(REPO / "robots" / "cartpole" / "cartpole.urdf")
    assert d.warnings == () and d.xml == d.source_xml


# what stays ambiguous: exit 2 with the culprit named ---------------------------------------


@pytest.mark.parametrize("old, new, culprit", [
    ('<joint name="theta"', '<joint name="x"', "duplicate joint name 'x'"),
    ('<parent link="cart"/>', '<parent link="trolley"/>', "names parent link 'trolley', which is not defined"),
    ('<parent link="world"/>', '<parent link="pole"/>', "joints form a cycle"),
])
def test_ambiguous_files_exit_2(tmp_path, old, new, culprit):
    path = tmp_path / "drake_cartpole.urdf"
    path.write_text((FIXTURES / "drake_cartpole.urdf").read_text().replace(old, new, 1))
    result = run_cli("check", str(path))
    assert result.returncode == 2, result.stderr
    assert culprit in result.stderr and "Traceback" not in result.stderr


def test_check_json_model_carries_warnings_and_locks():
    result = run_cli("check", str(FIXTURES / "spherical_cartpole.urdf"), "--lock", "hinge_z", "--json")
    assert result.returncode == 0, result.stderr
    model = json.loads(result.stdout)["model"]
    assert model["locked"] == {"hinge_z": 0.0}
    assert model["warnings"] == list(read_description(FIXTURES / "spherical_cartpole.urdf").warnings)
    assert model["root"] == "world" and model["ground"] is None


def test_cli_prints_each_warning_on_stderr():
    result = run_cli("check", str(FIXTURES / "drake_cartpole.urdf"))
    assert result.returncode == 0, result.stderr
    lines = [l for l in result.stderr.splitlines() if l.startswith("shapeplan: warning: ")]
    assert lines == ["shapeplan: warning: " + w for w in read_description(FIXTURES / "drake_cartpole.urdf").warnings]
