"""Bad input is rejected up front, with a message naming the file, the element and the value.

Every bad file is built in ``tmp_path`` from :data:`CARTPOLE`, a small valid cart-pole
with a wheel (for couplings), a massless tip frame (fixed joint) and a transmission.
Sections: URDF parser, sidecar, fuzzing, example-robot-data, and the CLI (last).
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from shapeplan.model.description import parse_urdf, read_description
from shapeplan.model.parsed_urdf import Description
from shapeplan.errors import ModelError, SpecError
from shapeplan.model.spec import Coupling, Spec, find_spec, load_spec, resolve_couplings
from conftest import ERD_ROBOTS, ERD_URDFS

CARTPOLE = """\
<?xml version="1.0"?>
<robot name="cartpole">
  <link name="rail"/>
  <link name="cart">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <link name="wheel">
    <inertial>
      <mass value="0.2"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <link name="pole">
    <inertial>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0083" ixy="0" ixz="0" iyy="0.0083" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <link name="tip"/>
  <joint name="slider" type="prismatic">
    <parent link="rail"/>
    <child link="cart"/>
    <axis xyz="2 0 0"/>
    <limit lower="-2" upper="2" effort="20" velocity="5"/>
  </joint>
  <joint name="wheel" type="continuous">
    <parent link="cart"/>
    <child link="wheel"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="hinge" type="revolute">
    <parent link="cart"/>
    <child link="pole"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="0" velocity="10"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="pole"/>
    <child link="tip"/>
    <origin xyz="0 0 1" rpy="0 0 0"/>
  </joint>
  <transmission name="slider_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="slider">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="slider_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
"""

SIDECAR = """\
output_link = "cart"

[[coupling]]
joint = "wheel"
follows = "slider"
multiplier = 10.0   # 1 / wheel radius [1/m]

[[actuator]]
name = "motor"
joints = { slider = 1.0 }
"""



def variant(*replacements: tuple[str, str], base: str = CARTPOLE) -> str:
    """``base`` with each ``(old, new)`` applied; ``old`` must occur exactly once."""
    text = base
    for old, new in replacements:
        assert text.count(old) == 1, f"{old!r} occurs {text.count(old)} times"
        text = text.replace(old, new)
    return text


def write(tmp_path: Path, text: str, name: str = "cartpole.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def bad_urdf(tmp_path: Path, *replacements: tuple[str, str]) -> Path:
    return write(tmp_path, variant(*replacements))


# A joint inserted before </robot>, for structural variants.
def with_joint(xml_joint: str, base: str = CARTPOLE) -> str:
    return base.replace("</robot>", xml_joint + "\n</robot>")


# ======================================================================================
# URDF parser: bad files, one raise-and-match each
# ======================================================================================

#: (what is wrong, the edit of the valid cart-pole (old, new), the message it must raise): one raise-and-match
#: each, every message naming the file, line and element at fault.
BAD_EDITS = [
    ("overflowing_number_is_not_finite", ('<mass value="0.1"/>', '<mass value="1e400"/>'),
     r"link 'pole': <mass value=\"1e400\"> is not finite"),
    ("robot_without_name", ('<robot name="cartpole">', "<robot>"),
     r"cartpole\.urdf:2: <robot> has no 'name'"),
    ("link_without_name", ('<link name="rail"/>', "<link/>"),
     r"cartpole\.urdf:3: a <link> has no 'name'"),
    ("duplicate_link", ('<link name="tip"/>', '<link name="cart"/>'),
     r"cartpole\.urdf:\d+: link 'cart': duplicate link name 'cart' \(first defined at line 4\)"),
    ("duplicate_joint", ('<joint name="hinge"', '<joint name="wheel"'),
     r"cartpole\.urdf:\d+: joint 'wheel': duplicate joint name 'wheel'"),
    ("joint_without_name", ('<joint name="hinge" type="revolute">', '<joint type="revolute">'),
     r"cartpole\.urdf:\d+: a <joint> has no 'name'"),
    ("joint_without_type", ('<joint name="hinge" type="revolute">', '<joint name="hinge">'),
     r"joint 'hinge': has no 'type' attribute; valid types are: revolute, continuous"),
    ("unknown_joint_type", ('type="revolute"', 'type="hinged"'),
     r"cartpole\.urdf:\d+: joint 'hinge': unknown joint type 'hinged'; valid types are: "
        r"revolute, continuous, prismatic, fixed, floating, planar"),
    ("parent_without_link_attribute", ('<parent link="cart"/>\n    <child link="pole"/>',
                                       '<parent/>\n    <child link="pole"/>'),
     r"joint 'hinge': <parent> has no 'link' attribute"),
    ("missing_child_link", ('<child link="pole"/>', '<child link="foo"/>'),
     r"cartpole\.urdf:\d+: joint 'hinge' names child link 'foo', which is not defined"),
    ("missing_parent_link", ('<parent link="cart"/>\n    <child link="pole"/>',
                                       '<parent link="kart"/>\n    <child link="pole"/>'),
     r"joint 'hinge' names parent link 'kart', which is not defined"),
    ("joint_with_same_parent_and_child", ('<child link="pole"/>', '<child link="cart"/>'),
     r"joint 'hinge': link 'cart' is both its parent and its child"),
    ("limit_lower_above_upper", ('lower="-3" upper="3"', 'lower="3" upper="-3"'),
     r"joint 'hinge': <limit> has lower 3 > upper -3"),
    ("zero_length_axis", ('<axis xyz="2 0 0"/>', '<axis xyz="0 0 0"/>'),
     r"cartpole\.urdf:\d+: joint 'slider': <axis xyz=\"0 0 0\"> has zero length"),
    ("zero_mass", ('<mass value="0.1"/>', '<mass value="0"/>'),
     r"cartpole\.urdf:\d+: link 'pole': mass must be positive, got 0 \[kg\]"),
    ("negative_mass", ('<mass value="0.1"/>', '<mass value="-0.1"/>'),
     r"cartpole\.urdf:\d+: link 'pole': mass must be positive, got -0\.1 \[kg\]"),
    ("missing_mass", ('<mass value="0.1"/>', ""),
     r"link 'pole': <inertial> has no <mass> element"),
    ("mass_without_value", ('<mass value="0.1"/>', "<mass/>"),
     r"link 'pole': <mass> has no 'value' attribute"),
    ("missing_inertia", ('<inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0005"/>', ""),
     r"link 'wheel': <inertial> has no <inertia"),
    ("inertia_attribute_missing", ('iyy="0.001" iyz="0"', 'iyy="0.001"'),
     r"link 'wheel': <inertia> has no 'iyz' attribute"),
    ("inertia_not_positive_definite", ('ixx="0.0083"', 'ixx="-0.0083"'),
     r"cartpole\.urdf:\d+: link 'pole': inertia is not positive definite: eigenvalues \[-0\.0083, 0\.0001, 0\.0083\]"),
    ("transmission_naming_missing_joint", ('<joint name="slider">\n      <hardware', '<joint name="slide">\n      <hardware'),
     r"cartpole\.urdf:\d+: transmission 'slider_trans' names joint 'slide', which is not defined"),
]


@pytest.mark.parametrize("edit, message", [c[1:] for c in BAD_EDITS], ids=[c[0] for c in BAD_EDITS])
def test_a_bad_file_raises_a_model_error_naming_what_is_wrong(tmp_path, edit, message):
    with pytest.raises(ModelError, match=message):
        parse_urdf(bad_urdf(tmp_path, edit))


# ======================================================================================
# URDF parser: the valid file
# ======================================================================================

def test_valid_cartpole_parses(tmp_path):
    path = write(tmp_path, CARTPOLE)
    d = read_description(path)
    assert isinstance(d, Description)
    assert d.path == path and d.name == "cartpole" and d.root == "rail"
    assert list(d.links) == ["rail", "cart", "wheel", "pole", "tip"]
    assert list(d.joints) == ["slider", "wheel", "hinge", "tip_joint"]
    assert d.links["rail"].inertial is None and d.links["tip"].inertial is None
    pole = d.links["pole"].inertial
    assert pole.mass == 0.1
    np.testing.assert_array_equal(pole.com, [0.0, 0.0, 0.5])
    np.testing.assert_array_equal(pole.inertia, np.diag([0.0083, 0.0083, 0.0001]))
    slider = d.joints["slider"]
    np.testing.assert_array_equal(slider.axis, [1.0, 0.0, 0.0])  # normalised from "2 0 0"
    assert (slider.lower, slider.upper, slider.effort) == (-2.0, 2.0, 20.0)
    assert d.joints["wheel"].lower is None and d.joints["wheel"].effort is None
    assert not d.joints["tip_joint"].movable
    assert [j.name for j in d.movable_joints()] == ["slider", "wheel", "hinge"]
    assert d.transmissions == ("slider",)
    assert d.xml == CARTPOLE
    assert slider.line == CARTPOLE.splitlines().index('  <joint name="slider" type="prismatic">') + 1
    assert d.links["cart"].line == 4


def test_string_and_file_give_the_same_description(tmp_path):
    from_file = parse_urdf(write(tmp_path, CARTPOLE))
    from_text = parse_urdf(CARTPOLE)
    assert from_text.path is None
    assert list(from_text.joints) == list(from_file.joints)
    assert from_text.xml == from_file.xml


def test_errors_carry_path_line_and_element(tmp_path):
    path = bad_urdf(tmp_path, ('<mass value="0.1"/>', '<mass value="0"/>'))
    with pytest.raises(ModelError) as info:
        parse_urdf(path)
    err = info.value
    assert err.path == path and err.element == "link 'pole'"
    assert err.line == CARTPOLE.splitlines().index('      <mass value="0.1"/>') + 1
    assert isinstance(err, ValueError)


def test_text_source_named_by_path_keyword():
    with pytest.raises(ModelError, match=r"^mine\.urdf:1: not well-formed XML"):
        parse_urdf("<robot", path="mine.urdf")


def test_floating_and_planar_joints_are_accepted():
    text = variant(('type="prismatic"', 'type="floating"'))
    assert parse_urdf(text).joints["slider"].type == "floating"
    text = variant(('type="prismatic"', 'type="planar"'))
    assert parse_urdf(text).joints["slider"].type == "planar"


def test_mimic_is_read():
    text = variant(('<axis xyz="0 1 0"/>\n  </joint>\n  <joint name="hinge"',
                    '<axis xyz="0 1 0"/>\n    <mimic joint="slider" multiplier="10" offset="0.5"/>\n'
                    '  </joint>\n  <joint name="hinge"'))
    mimic = parse_urdf(text).joints["wheel"].mimic
    assert (mimic.joint, mimic.multiplier, mimic.offset) == ("slider", 10.0, 0.5)


def test_mimic_on_fixed_joint_is_ignored_as_urdfdom_does():
    # talos_reduced.urdf has these: the gripper is fixed but keeps its <mimic>.
    text = variant(('<origin xyz="0 0 1" rpy="0 0 0"/>\n  </joint>',
                    '<origin xyz="0 0 1" rpy="0 0 0"/>\n    <mimic joint="hinge"/>\n  </joint>'))
    assert parse_urdf(text).joints["tip_joint"].mimic is None


def test_parsing_a_100_link_chain_takes_milliseconds():
    links = "".join(
        f'<link name="l{i}"><inertial><mass value="1"/>'
        f'<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>\n'
        for i in range(101)
    )
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/>'
        f'<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>\n'
        for i in range(100)
    )
    text = f'<robot name="chain">\n{links}{joints}</robot>\n'
    assert len(parse_urdf(text).joints) == 100
    elapsed = []
    for _ in range(5):  # best of 5: other processes share these machines
        t0 = time.perf_counter()
        parse_urdf(text)
        elapsed.append(time.perf_counter() - t0)
    assert min(elapsed) < 0.1, f"{min(elapsed) * 1e3:.1f} ms"  # about 12 ms measured


# ======================================================================================
# URDF parser: the file itself
# ======================================================================================


def test_missing_file(tmp_path):
    with pytest.raises(ModelError, match=r"nosuch\.urdf: file does not exist"):
        parse_urdf(tmp_path / "nosuch.urdf")


def test_missing_file_given_as_string(tmp_path):
    with pytest.raises(ModelError, match=r"nosuch\.urdf: file does not exist"):
        read_description(str(tmp_path / "nosuch.urdf"))


def test_path_with_nul_byte():
    with pytest.raises(ModelError, match=r"file does not exist"):
        parse_urdf("robot\x00.urdf")


def test_directory(tmp_path):
    with pytest.raises(ModelError, match="is a directory"):
        parse_urdf(tmp_path)


def test_empty_file(tmp_path):
    with pytest.raises(ModelError, match=r"cartpole\.urdf: file is empty"):
        parse_urdf(write(tmp_path, "  \n"))


def test_not_xml(tmp_path):
    with pytest.raises(ModelError, match=r"cartpole\.urdf:1: not well-formed XML.*line 1, column 1"):
        parse_urdf(write(tmp_path, "this is not xml\n"))


def test_truncated_xml(tmp_path):
    path = write(tmp_path, CARTPOLE[: CARTPOLE.index("<joint name=\"hinge\"")])
    with pytest.raises(ModelError, match=r"cartpole\.urdf:\d+: not well-formed XML"):
        parse_urdf(path)


def test_not_utf8(tmp_path):
    path = tmp_path / "cartpole.urdf"
    path.write_bytes(CARTPOLE.replace("cartpole", "cart\xe9pole").encode("latin-1"))
    with pytest.raises(ModelError, match=r"cartpole\.urdf:2: not well-formed XML"):
        parse_urdf(path)


def test_root_not_robot(tmp_path):
    with pytest.raises(ModelError, match=r"cartpole\.urdf:1: root element is <sdf>, expected <robot>"):
        parse_urdf(write(tmp_path, '<sdf version="1.6"><model name="m"/></sdf>'))


def test_xacro_is_recognised(tmp_path):
    text = variant(('<link name="tip"/>', '<xacro:property name="r" value="0.1"/>\n  <link name="tip"/>'))
    with pytest.raises(ModelError, match=r"cartpole\.urdf:\d+: contains <xacro:property>: this is a xacro file"):
        parse_urdf(write(tmp_path, text))


# ======================================================================================
# URDF parser: links and joints
# ======================================================================================


@pytest.mark.parametrize("end", ["parent", "child"])
def test_missing_parent_or_child_element(tmp_path, end):
    old = '<parent link="cart"/>\n    <child link="pole"/>'
    new = '<child link="pole"/>' if end == "parent" else '<parent link="cart"/>'
    with pytest.raises(ModelError, match=rf"cartpole\.urdf:\d+: joint 'hinge': has no <{end} link=\.\.\.> element"):
        parse_urdf(bad_urdf(tmp_path, (old, new)))


def test_link_child_of_two_joints(tmp_path):
    text = with_joint('<joint name="extra" type="fixed"><parent link="rail"/><child link="pole"/></joint>')
    with pytest.raises(ModelError, match=r"joint 'extra': link 'pole' is the child of two joints, 'hinge' .* and 'extra'"):
        parse_urdf(write(tmp_path, text))


def test_two_root_links(tmp_path):
    text = variant(('<link name="tip"/>', '<link name="tip"/>\n  <link name="stray"/>'))
    with pytest.raises(ModelError, match=r"cartpole\.urdf:\d+: more than one root link .*'rail', 'stray'"):
        parse_urdf(write(tmp_path, text))


def test_no_root_link(tmp_path):
    text = with_joint('<joint name="loop" type="fixed"><parent link="tip"/><child link="rail"/></joint>')
    with pytest.raises(ModelError, match=r"cartpole\.urdf:\d+: no root link: .*cycle"):
        parse_urdf(write(tmp_path, text))


def test_joint_cycle_beside_a_root(tmp_path):
    text = variant(('<link name="tip"/>', '<link name="tip"/>\n  <link name="a"/>\n  <link name="b"/>'))
    text = with_joint('<joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>\n'
                      '<joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint>', base=text)
    with pytest.raises(ModelError, match=r"cartpole\.urdf:\d+: joint '(ab|ba)': joints form a cycle: (ab -> ba -> ab|ba -> ab -> ba)"):
        parse_urdf(write(tmp_path, text))


def test_revolute_without_limit_is_unbounded_with_a_warning(tmp_path):
    # Drake writes revolute joints without <limit>: accepted, unbounded, no motor, one warning.
    d = parse_urdf(bad_urdf(tmp_path, ('<limit lower="-3" upper="3" effort="0" velocity="10"/>', "")))
    hinge = d.joints["hinge"]
    assert (hinge.lower, hinge.upper, hinge.effort) == (None, None, None)
    assert [w for w in d.warnings if "'hinge'" in w] == [
        f"joint 'hinge' (line {hinge.line}): revolute without <limit>: taken as unbounded, with no motor unless named"]
    assert '<limit lower="-1e+06" upper="1e+06" effort="0" velocity="0"' in d.xml


def test_prismatic_without_limit_is_unbounded_with_a_warning(tmp_path):
    d = parse_urdf(bad_urdf(tmp_path, ('<limit lower="-2" upper="2" effort="20" velocity="5"/>', "")))
    assert d.joints["slider"].effort is None
    assert any(w.startswith("joint 'slider'") and "prismatic without <limit>" in w for w in d.warnings)


def test_limit_without_effort_is_passive_with_a_warning(tmp_path):
    d = parse_urdf(bad_urdf(tmp_path, ('effort="0" velocity="10"', 'velocity="10"')))
    assert d.joints["hinge"].effort is None
    assert any("joint 'hinge'" in w and "<limit> with no 'effort'" in w for w in d.warnings)


@pytest.mark.parametrize(
    "old, new, culprit",
    [
        ('<axis xyz="2 0 0"/>', '<axis xyz="1 zero 0"/>', r"joint 'slider': <axis xyz=\"1 zero 0\"> is not a number \('zero'\)"),
        ('<axis xyz="2 0 0"/>', '<axis xyz="1 0"/>', r"joint 'slider': <axis xyz=\"1 0\"> must have 3 numbers, got 2"),
        ('<origin xyz="0 0 -0.1" rpy="0 0 0"/>', '<origin xyz="0 0 -0.1m" rpy="0 0 0"/>', r"joint 'wheel': <origin xyz=\"0 0 -0\.1m\"> is not a number"),
        ('<origin xyz="0 0 -0.1" rpy="0 0 0"/>', '<origin xyz="0 0 -0.1" rpy="0 0 pi"/>', r"joint 'wheel': <origin rpy=\"0 0 pi\"> is not a number \('pi'\)"),
        ('lower="-3"', 'lower="-3,0"', r"joint 'hinge': <limit lower=\"-3,0\"> is not a number"),
        ('effort="20"', 'effort="lots"', r"joint 'slider': <limit effort=\"lots\"> is not a number"),
        ('velocity="5"', 'velocity="inf"', r"joint 'slider': <limit velocity=\"inf\"> is not finite"),
        ('<mass value="0.1"/>', '<mass value="heavy"/>', r"link 'pole': <mass value=\"heavy\"> is not a number \('heavy'\)"),
        ('<mass value="0.1"/>', '<mass value="1_0"/>', r"link 'pole': <mass value=\"1_0\"> is not a number"),
        ('<mass value="0.1"/>', '<mass value="nan"/>', r"link 'pole': <mass value=\"nan\"> is not finite"),
        ('<mass value="0.1"/>', '<mass value="inf"/>', r"link 'pole': <mass value=\"inf\"> is not finite"),
        ('ixx="0.0083"', 'ixx="0.0083kg"', r"link 'pole': <inertia ixx=\"0\.0083kg\"> is not a number"),
        ('<origin xyz="0 0 0.5" rpy="0 0 0"/>', '<origin xyz="0 0 half" rpy="0 0 0"/>', r"link 'pole': <origin xyz=\"0 0 half\"> is not a number"),
    ],
)
def test_non_numeric_values(tmp_path, old, new, culprit):
    with pytest.raises(ModelError, match=r"cartpole\.urdf:\d+: " + culprit):
        parse_urdf(bad_urdf(tmp_path, (old, new)))


# ======================================================================================
# URDF parser: inertia
# ======================================================================================


def test_rank_deficient_and_point_mass_inertias_are_accepted(tmp_path):
    # go1.urdf's base (every entry 1e-6, rank 1) and baxter's point-mass grippers are
    # idealisations Pinocchio handles; they must get a verdict, not a rejection.
    for inertia in ('ixx="1e-6" ixy="1e-6" ixz="1e-6" iyy="1e-6" iyz="1e-6" izz="1e-6"',
                    'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'):
        d = parse_urdf(variant(('ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"', inertia)))
        assert d.links["cart"].inertial is not None and d.links["cart"].inertial.mass > 0


def test_zero_mass_with_zero_inertia_is_a_massless_frame():
    # ROS files write frames such as ee_link as an all-zero <inertial>.
    zero = '<mass value="0"/>'
    text = variant(('<mass value="1.0"/>', zero), ('ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"',
                                                   'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'))
    assert parse_urdf(text).links["cart"].inertial is None


def test_inertia_breaking_triangle_inequality_is_accepted():
    # pr2's sensor_mount_link has moments 0.001, 0.001, 0.01: unphysical for a rigid body,
    # but harmless to the dynamics; real robots ship such values and still need a verdict.
    parse_urdf(variant(('ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"',
                        'ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.01"')))


def test_flat_plate_meets_triangle_inequality_with_equality():
    # Thin square plate, side 1 m, mass 12 kg: moments 1, 1, 2 (I1 + I2 = I3).
    plate = 'ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="2"'
    parse_urdf(variant(('ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"', plate)))


def test_rotated_inertia_is_checked_by_eigenvalues():
    # A positive-definite inertia with products of inertia (a rotated box) is accepted.
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    inertia = q @ np.diag([0.02, 0.03, 0.04]) @ q.T
    attrs = " ".join(f'{k}="{float(inertia[i, j])!r}"' for k, (i, j) in zip(
        ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))))
    d = parse_urdf(variant(('ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"', attrs)))
    np.testing.assert_allclose(np.linalg.eigvalsh(d.links["cart"].inertial.inertia), [0.02, 0.03, 0.04], rtol=1e-12)


# ======================================================================================
# URDF parser: mimic and transmissions
# ======================================================================================

_WHEEL_END = '<axis xyz="0 1 0"/>\n  </joint>\n  <joint name="hinge"'


def with_wheel_mimic(mimic: str) -> str:
    return variant((_WHEEL_END, f'<axis xyz="0 1 0"/>\n    {mimic}\n  </joint>\n  <joint name="hinge"'))


def test_mimic_naming_missing_joint(tmp_path):
    path = write(tmp_path, with_wheel_mimic('<mimic joint="nosuch" multiplier="10"/>'))
    with pytest.raises(ModelError, match=r"cartpole\.urdf:\d+: joint 'wheel': <mimic> names joint 'nosuch', which is not defined"):
        parse_urdf(path)


def test_mimic_of_itself(tmp_path):
    with pytest.raises(ModelError, match=r"joint 'wheel': <mimic> names the joint itself"):
        parse_urdf(write(tmp_path, with_wheel_mimic('<mimic joint="wheel"/>')))


def test_mimic_without_joint_attribute(tmp_path):
    with pytest.raises(ModelError, match=r"joint 'wheel': <mimic> has no 'joint' attribute"):
        parse_urdf(write(tmp_path, with_wheel_mimic('<mimic multiplier="2"/>')))


def test_mimic_non_numeric_multiplier(tmp_path):
    with pytest.raises(ModelError, match=r"joint 'wheel': <mimic multiplier=\"ten\"> is not a number"):
        parse_urdf(write(tmp_path, with_wheel_mimic('<mimic joint="slider" multiplier="ten"/>')))


def test_mimic_non_numeric_offset(tmp_path):
    with pytest.raises(ModelError, match=r"joint 'wheel': <mimic offset=\"\"> is not a number"):
        parse_urdf(write(tmp_path, with_wheel_mimic('<mimic joint="slider" offset=""/>')))


def test_mimic_on_multi_dof_joint(tmp_path):
    text = variant(('type="continuous"', 'type="planar"'), base=with_wheel_mimic('<mimic joint="slider"/>'))
    with pytest.raises(ModelError, match=r"joint 'wheel': <mimic> on a planar joint; only 1-DoF joints"):
        parse_urdf(write(tmp_path, text))


def test_mimic_of_fixed_joint(tmp_path):
    with pytest.raises(ModelError, match=r"joint 'wheel': <mimic> names fixed joint 'tip_joint'"):
        parse_urdf(write(tmp_path, with_wheel_mimic('<mimic joint="tip_joint"/>')))


def test_mimic_cycle(tmp_path):
    text = with_wheel_mimic('<mimic joint="hinge"/>')
    text = variant(('<limit lower="-3"', '<mimic joint="wheel"/>\n    <limit lower="-3"'), base=text)
    with pytest.raises(ModelError, match=r"<mimic> elements form a cycle: (wheel -> hinge -> wheel|hinge -> wheel -> hinge)"):
        parse_urdf(write(tmp_path, text))


def test_transmission_old_text_form_and_duplicates():
    old = ('<transmission name="hinge_trans"><joint>hinge</joint></transmission>\n'
           '<transmission name="again"><joint name="slider"/></transmission>\n'
           '<transmission><joint>  hinge </joint></transmission>')
    d = parse_urdf(CARTPOLE.replace("</robot>", old + "\n</robot>"))
    assert d.transmissions == ("slider", "hinge")


def test_transmission_text_form_naming_missing_joint(tmp_path):
    text = CARTPOLE.replace("</robot>", "<transmission><joint>elbow</joint></transmission>\n</robot>")
    with pytest.raises(ModelError, match=r"transmission #2 names joint 'elbow', which is not defined"):
        parse_urdf(write(tmp_path, text))


def test_no_movable_joint(tmp_path):
    text = variant(
        ('type="prismatic"', 'type="fixed"'), ('type="continuous"', 'type="fixed"'), ('type="revolute"', 'type="fixed"')
    )
    with pytest.raises(ModelError, match=r"cartpole\.urdf:2: robot 'cartpole' has no movable joint: nothing to plan"):
        parse_urdf(write(tmp_path, text))


def test_single_link_has_no_movable_joint(tmp_path):
    path = write(tmp_path, '<robot name="brick"><link name="b"/></robot>')
    with pytest.raises(ModelError, match=r"cartpole\.urdf:1: robot 'brick' has no movable joint"):
        parse_urdf(path)


def test_robot_without_links(tmp_path):
    with pytest.raises(ModelError, match=r"cartpole\.urdf:1: <robot> defines no <link>"):
        parse_urdf(write(tmp_path, '<robot name="void"/>'))


# ======================================================================================
# Sidecar (*.shapeplan.toml)
# ======================================================================================


@pytest.fixture
def cartpole(tmp_path) -> Description:
    return parse_urdf(write(tmp_path, CARTPOLE))


def sidecar(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "cartpole.shapeplan.toml"
    path.write_text(text)
    return path


def test_find_spec(tmp_path):
    urdf = write(tmp_path, CARTPOLE)
    assert find_spec(urdf) is None
    path = sidecar(tmp_path, SIDECAR)
    assert find_spec(urdf) == path
    assert find_spec(str(urdf)) == path
    assert find_spec(tmp_path / "other.urdf") is None


def test_valid_sidecar(tmp_path, cartpole):
    spec = load_spec(sidecar(tmp_path, SIDECAR), cartpole)
    assert spec.output_link == "cart"
    assert spec.couplings == (Coupling(joint="wheel", follows="slider", multiplier=10.0, offset=0.0),)
    assert [(a.name, a.joints) for a in spec.actuators] == [("motor", {"slider": 1.0})]
    assert resolve_couplings(cartpole, spec) == {"wheel": ({"slider": 10.0}, 0.0)}


def test_empty_sidecar_is_valid(tmp_path, cartpole):
    assert load_spec(sidecar(tmp_path, ""), cartpole) == Spec(path=tmp_path / "cartpole.shapeplan.toml")


def test_sidecar_missing(tmp_path, cartpole):
    with pytest.raises(SpecError, match=r"nosuch\.shapeplan\.toml: sidecar file does not exist"):
        load_spec(tmp_path / "nosuch.shapeplan.toml", cartpole)


def test_sidecar_toml_syntax_error(tmp_path, cartpole):
    path = sidecar(tmp_path, SIDECAR.replace("multiplier = 10.0", "multiplier = = 10.0"))
    with pytest.raises(SpecError, match=r"cartpole\.shapeplan\.toml:6: TOML syntax error") as info:
        load_spec(path, cartpole)
    assert info.value.line == 6


@pytest.mark.parametrize(
    "text, culprit",
    [
        ('output_links = "cart"\n', r": unknown top-level key 'output_links'; allowed keys are: output_link, coupling, actuator"),
        ('[[coupling]]\njoint = "wheel"\nfollows = "slider"\nratio = 2\n', r":1: coupling #1 \(joint 'wheel'\): unknown key 'ratio'; allowed keys are: joint, follows, multiplier, offset"),
        ('[[actuator]]\nname = "m"\njoints = { slider = 1 }\ngear = 3\n', r":1: actuator 'm': unknown key 'gear'; allowed keys are: name, joints"),
    ],
)
def test_sidecar_unknown_keys(tmp_path, cartpole, text, culprit):
    with pytest.raises(SpecError, match=r"cartpole\.shapeplan\.toml" + culprit):
        load_spec(sidecar(tmp_path, text), cartpole)


@pytest.mark.parametrize(
    "text, culprit",
    [
        ("output_link = 3\n", r"output_link must be a string, got 3"),
        ('[coupling]\njoint = "wheel"\n', r"'coupling' must be an array of tables: write each entry under \[\[coupling\]\]"),
        ('[[coupling]]\njoint = 1\nfollows = "slider"\n', r"coupling #1: 'joint' must be a non-empty string, got 1"),
        ('[[coupling]]\njoint = "wheel"\n', r"coupling #1 \(joint 'wheel'\): missing 'follows'"),
        ('[[coupling]]\njoint = "wheel"\nfollows = "slider"\nmultiplier = "10"\n', r"coupling #1 \(joint 'wheel'\): multiplier must be a number, got '10'"),
        ('[[coupling]]\njoint = "wheel"\nfollows = "slider"\nmultiplier = true\n', r"coupling #1 \(joint 'wheel'\): multiplier must be a number, got True"),
        ('[[coupling]]\njoint = "wheel"\nfollows = "slider"\noffset = [0]\n', r"coupling #1 \(joint 'wheel'\): offset must be a number, got \[0\]"),
        ('[[actuator]]\njoints = { slider = 1 }\n', r"actuator #1: missing 'name'"),
        ('[[actuator]]\nname = "m"\n', r"actuator 'm': missing 'joints'"),
        ('[[actuator]]\nname = "m"\njoints = ["slider"]\n', r"actuator 'm': 'joints' must be a table"),
        ('[[actuator]]\nname = "m"\njoints = { slider = "1" }\n', r"actuator 'm': coefficient of joint 'slider' must be a number"),
    ],
)
def test_sidecar_wrong_types(tmp_path, cartpole, text, culprit):
    with pytest.raises(SpecError, match=r"cartpole\.shapeplan\.toml(:\d+)?: " + culprit):
        load_spec(sidecar(tmp_path, text), cartpole)


def coupling(joint="wheel", follows="slider", extra=""):
    return f'[[coupling]]\njoint = "{joint}"\nfollows = "{follows}"\n{extra}\n'


@pytest.mark.parametrize("value", ["inf", "-inf", "nan"])
def test_sidecar_non_finite_multiplier(tmp_path, cartpole, value):
    with pytest.raises(SpecError, match=r"cartpole\.shapeplan\.toml:1: coupling #1 \(joint 'wheel'\): multiplier must be finite"):
        load_spec(sidecar(tmp_path, coupling(extra=f"multiplier = {value}")), cartpole)


def test_sidecar_zero_multiplier(tmp_path, cartpole):
    with pytest.raises(SpecError, match=r"coupling #1 \(joint 'wheel'\): multiplier is 0"):
        load_spec(sidecar(tmp_path, coupling(extra="multiplier = 0")), cartpole)


def test_sidecar_non_finite_offset(tmp_path, cartpole):
    with pytest.raises(SpecError, match=r"coupling #1 \(joint 'wheel'\): offset must be finite"):
        load_spec(sidecar(tmp_path, coupling(extra="offset = nan")), cartpole)


def test_sidecar_coupling_to_itself(tmp_path, cartpole):
    with pytest.raises(SpecError, match=r"coupling #1 \(joint 'wheel'\): joint 'wheel' follows itself"):
        load_spec(sidecar(tmp_path, coupling(follows="wheel")), cartpole)


def test_sidecar_coupling_unknown_joint(tmp_path, cartpole):
    with pytest.raises(
        SpecError,
        match=r"cartpole\.shapeplan\.toml:1: coupling #1 \(joint 'wheel'\) follows joint 'base_x', which is not in "
        r"cartpole\.urdf; 1-DoF joints are: slider, wheel, hinge",
    ):
        load_spec(sidecar(tmp_path, coupling(follows="base_x")), cartpole)


def test_sidecar_coupled_joint_is_fixed(tmp_path, cartpole):
    with pytest.raises(SpecError, match=r"coupling #1 \(joint 'tip_joint'\) names joint 'tip_joint', which is a fixed joint; a coupled joint must be 1-DoF"):
        load_spec(sidecar(tmp_path, coupling(joint="tip_joint")), cartpole)


def test_sidecar_follows_multi_dof_joint(tmp_path):
    d = parse_urdf(write(tmp_path, variant(('type="prismatic"', 'type="floating"'))))
    with pytest.raises(SpecError, match=r"follows joint 'slider', which is a floating joint; the joint it follows must be 1-DoF"):
        load_spec(sidecar(tmp_path, coupling()), d)


def test_sidecar_joint_coupled_twice(tmp_path, cartpole):
    text = coupling() + coupling(follows="hinge")
    with pytest.raises(SpecError, match=r"cartpole\.shapeplan\.toml:5: coupling #2 \(joint 'wheel'\): joint 'wheel' is coupled twice \(also coupling #1\)"):
        load_spec(sidecar(tmp_path, text), cartpole)


def test_sidecar_coupling_of_mimicked_joint(tmp_path):
    d = parse_urdf(write(tmp_path, with_wheel_mimic('<mimic joint="hinge"/>')))
    with pytest.raises(SpecError, match=r"joint 'wheel' already has <mimic joint='hinge'> in cartpole\.urdf; couple it in one place only"):
        load_spec(sidecar(tmp_path, coupling()), d)


def test_sidecar_coupling_cycle(tmp_path, cartpole):
    text = coupling("wheel", "hinge") + coupling("hinge", "wheel")
    with pytest.raises(SpecError, match=r"cartpole\.shapeplan\.toml: .*couplings form a cycle: (wheel -> hinge -> wheel|hinge -> wheel -> hinge)"):
        load_spec(sidecar(tmp_path, text), cartpole)


def test_sidecar_cycle_through_a_mimic(tmp_path):
    d = parse_urdf(write(tmp_path, with_wheel_mimic('<mimic joint="hinge"/>')))
    with pytest.raises(SpecError, match=r"couplings form a cycle: .*hinge.*wheel|couplings form a cycle: .*wheel.*hinge"):
        load_spec(sidecar(tmp_path, coupling("hinge", "wheel")), d)


def actuator(name="motor", joints="{ slider = 1.0 }"):
    return f'[[actuator]]\nname = "{name}"\njoints = {joints}\n'


def test_sidecar_actuator_unknown_joint(tmp_path, cartpole):
    with pytest.raises(
        SpecError,
        match=r"cartpole\.shapeplan\.toml:1: actuator 'motor_x' names joint 'lean_z', which is not in cartpole\.urdf; "
        r"1-DoF joints are: slider, wheel, hinge",
    ):
        load_spec(sidecar(tmp_path, actuator("motor_x", "{ lean_z = 1.0 }")), cartpole)


def test_sidecar_actuator_without_joints(tmp_path, cartpole):
    with pytest.raises(SpecError, match=r"cartpole\.shapeplan\.toml:1: actuator 'motor': has no joints"):
        load_spec(sidecar(tmp_path, actuator(joints="{}")), cartpole)


def test_sidecar_actuator_zero_coefficients(tmp_path, cartpole):
    with pytest.raises(SpecError, match=r"actuator 'motor': all its joint coefficients are 0"):
        load_spec(sidecar(tmp_path, actuator(joints="{ slider = 0, hinge = 0.0 }")), cartpole)


def test_sidecar_actuator_non_finite_coefficient(tmp_path, cartpole):
    with pytest.raises(SpecError, match=r"actuator 'motor': coefficient of joint 'slider' must be finite"):
        load_spec(sidecar(tmp_path, actuator(joints="{ slider = inf }")), cartpole)


def test_sidecar_duplicate_actuator(tmp_path, cartpole):
    text = actuator() + "\n" + actuator(joints="{ hinge = 1.0 }")
    with pytest.raises(SpecError, match=r"cartpole\.shapeplan\.toml:5: actuator 'motor': duplicate actuator name 'motor'"):
        load_spec(sidecar(tmp_path, text), cartpole)


def test_sidecar_actuator_on_fixed_joint(tmp_path, cartpole):
    with pytest.raises(SpecError, match=r"actuator 'motor' names joint 'tip_joint', which is a fixed joint"):
        load_spec(sidecar(tmp_path, actuator(joints="{ slider = 1, tip_joint = 1 }")), cartpole)


def test_sidecar_output_link_not_a_link(tmp_path, cartpole):
    with pytest.raises(
        SpecError,
        match=r"cartpole\.shapeplan\.toml:1: output_link 'axle' is not a link of cartpole\.urdf; links are: rail, cart, wheel, pole, tip",
    ):
        load_spec(sidecar(tmp_path, 'output_link = "axle"\n'), cartpole)


def test_sidecar_output_link_given_a_joint_name(tmp_path, cartpole):
    with pytest.raises(SpecError, match=r"output_link 'slider' is not a link"):
        load_spec(sidecar(tmp_path, 'output_link = "slider"\n'), cartpole)


# resolve_couplings: closed-form answers


def test_resolve_chain_transitively(tmp_path):
    # hinge mimics wheel (k1, o1) in the URDF; wheel follows slider (k2, o2) in the sidecar.
    text = variant(('<limit lower="-3"', '<mimic joint="wheel" multiplier="-0.5" offset="0.25"/>\n    <limit lower="-3"'))
    d = parse_urdf(write(tmp_path, text))
    spec = load_spec(sidecar(tmp_path, coupling(extra="multiplier = 10.0\noffset = 0.1")), d)
    k1, o1, k2, o2 = -0.5, 0.25, 10.0, 0.1
    resolved = resolve_couplings(d, spec)
    assert resolved == {"hinge": ({"slider": pytest.approx(k1 * k2)}, pytest.approx(k1 * o2 + o1)),
                        "wheel": ({"slider": 10.0}, 0.1)}
    # q_hinge computed both ways at a sample slider position.
    x = 0.37
    assert resolved["hinge"][0]["slider"] * x + resolved["hinge"][1] == pytest.approx(k1 * (k2 * x + o2) + o1)


def test_resolve_without_spec_uses_mimic_only(tmp_path):
    d = parse_urdf(write(tmp_path, with_wheel_mimic('<mimic joint="slider" multiplier="4" offset="1"/>')))
    assert resolve_couplings(d) == {"wheel": ({"slider": 4.0}, 1.0)}
    assert resolve_couplings(d, None) == resolve_couplings(d, Spec())


def test_resolve_rejects_cycle_in_hand_built_spec(cartpole):
    spec = Spec(couplings=(Coupling("wheel", "hinge", 2.0), Coupling("hinge", "slider"), Coupling("slider", "wheel")))
    with pytest.raises(SpecError, match=r"couplings form a cycle: wheel -> hinge -> slider -> wheel"):
        resolve_couplings(cartpole, spec)


def test_resolve_rejects_joint_coupled_twice_in_hand_built_spec(cartpole):
    spec = Spec(couplings=(Coupling("wheel", "hinge"), Coupling("wheel", "slider")))
    with pytest.raises(SpecError, match=r"joint 'wheel' is coupled twice"):
        resolve_couplings(cartpole, spec)


# ======================================================================================
# Fuzzing: no input makes the parser raise anything but ModelError
# ======================================================================================


def _parse_or_model_error(text) -> bool:
    try:
        parse_urdf(text, path="fuzz.urdf")
    except ModelError as err:
        assert str(err).startswith("fuzz.urdf"), str(err)
        return False
    return True


def test_fuzz_truncations():
    results = [_parse_or_model_error(CARTPOLE[:n]) for n in range(0, len(CARTPOLE), 7)]
    assert not any(results)  # every truncation loses </robot>
    assert _parse_or_model_error(CARTPOLE)


def test_fuzz_mutations():
    rng = np.random.default_rng(20240611)
    lines = CARTPOLE.splitlines(keepends=True)
    alphabet = list('<>/="\' x0-1.e\nabc&;') + ["nan", "inf", "-1", "0", "1e400", "robot", "link", "joint"]
    numbers = [m.span() for m in re.finditer(r"-?\d+(\.\d+)?", CARTPOLE)]
    for _ in range(600):
        kind = rng.integers(6)
        if kind == 0:  # delete a character
            i = rng.integers(len(CARTPOLE))
            text = CARTPOLE[:i] + CARTPOLE[i + 1:]
        elif kind == 1:  # replace a character with a token
            i = rng.integers(len(CARTPOLE))
            text = CARTPOLE[:i] + alphabet[rng.integers(len(alphabet))] + CARTPOLE[i + 1:]
        elif kind == 2:  # delete a line
            i = rng.integers(len(lines))
            text = "".join(lines[:i] + lines[i + 1:])
        elif kind == 3:  # duplicate a line
            i = rng.integers(len(lines))
            text = "".join(lines[: i + 1] + lines[i:])
        elif kind == 4:  # change a number
            a, b = numbers[rng.integers(len(numbers))]
            text = CARTPOLE[:a] + alphabet[rng.integers(len(alphabet))] + CARTPOLE[b:]
        else:  # swap two lines
            i, j = rng.integers(len(lines), size=2)
            swapped = list(lines)
            swapped[i], swapped[j] = swapped[j], swapped[i]
            text = "".join(swapped)
        _parse_or_model_error(text)
        _parse_or_model_error(text.encode("utf-8", errors="surrogatepass"))


def test_fuzz_odd_inputs():
    for text in ["", " ", "<", "<robot/>", "<robot name=''/>", "\x00", "<robot name='r'><link/></robot>",
                 '<!DOCTYPE r [<!ENTITY a "aaaa">]><robot name="&a;"><link name="&a;"/></robot>',
                 "<robot name='r'><link name='a'/><joint/></robot>", b"\xff\xfe<\x00r\x00", b"\x80\x81"]:
        assert not _parse_or_model_error(text)


# ======================================================================================
# example-robot-data: every shipped URDF gets a verdict
# ======================================================================================

_NV = {"revolute": 1, "continuous": 1, "prismatic": 1, "floating": 6, "planar": 3, "fixed": 0}


@pytest.mark.parametrize("path", ERD_URDFS, ids=lambda p: p.relative_to(ERD_ROBOTS).as_posix())
def test_erd_urdf_parses_or_raises_model_error(path):
    try:
        d = parse_urdf(path)
    except ModelError as err:
        assert path.name in str(err)
        return
    # Cross-check with Pinocchio's own parser (kinematics only, no meshes).
    import pinocchio as pin

    model = pin.buildModelFromXML(d.xml)
    assert model.nv == sum(_NV[j.type] for j in d.joints.values())


@pytest.mark.parametrize(
    "relpath, reason",
    [
        ("ur_description/urdf/ur3.urdf", r"<robot> has no 'name' attribute"),  # urdfdom refuses it too
        ("hector_description/robots/quadrotor_base.urdf", r"robot 'hector' has no movable joint"),
    ],
)
def test_erd_known_rejections(relpath, reason):
    path = ERD_ROBOTS / relpath
    assert path.is_file(), f"{relpath} is not in this example-robot-data"
    with pytest.raises(ModelError, match=re.escape(path.name) + r":\d+: " + reason):
        parse_urdf(path)


# ======================================================================================
# CLI: `shapeplan check TARGET` exits 2 with a one-line reason, no traceback (run in-process;
# tests/test_cli_contract.py runs the real entry point)
# ======================================================================================

needs_cli = pytest.mark.skipif(importlib.util.find_spec("shapeplan.cli") is None, reason="shapeplan.cli not written yet")


def run_check(*args: str) -> subprocess.CompletedProcess:
    """``shapeplan check ARGS`` in-process, its output captured as a process's would be."""
    from conftest import run_cli

    return run_cli("check", *args)


def assert_bad_input(result: subprocess.CompletedProcess, *culprits: str) -> None:
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    for culprit in culprits:
        assert culprit in result.stderr, (culprit, result.stderr)


@needs_cli
@pytest.mark.parametrize(
    "old, new, culprits",
    [
        (CARTPOLE, "this is not xml\n", ["cartpole.urdf", "not well-formed XML"]),
        ('<child link="pole"/>', '<child link="foo"/>', ["cartpole.urdf", "joint 'hinge' names child link 'foo'"]),
        ('type="revolute"', 'type="hinged"', ["cartpole.urdf", "joint 'hinge'", "hinged"]),
        ('<mass value="0.1"/>', '<mass value="heavy"/>', ["cartpole.urdf", "link 'pole'", "heavy"]),
        ('<mass value="0.1"/>', '<mass value="0"/>', ["cartpole.urdf", "link 'pole'", "mass must be positive"]),
        ('<mass value="0.1"/>', '<mass value="-1"/>', ["cartpole.urdf", "link 'pole'", "-1"]),
        ('ixx="0.0083"', 'ixx="-0.0083"', ["cartpole.urdf", "link 'pole'", "not positive definite"]),
        ('<joint name="wheel"', '<joint name="hinge"', ["cartpole.urdf", "duplicate joint name 'hinge'"]),
        ('<joint name="slider">\n      <hardware', '<joint name="slide">\n      <hardware', ["cartpole.urdf", "transmission 'slider_trans'", "'slide'"]),
        (_WHEEL_END, '<axis xyz="0 1 0"/><mimic joint="nosuch"/></joint>\n  <joint name="hinge"', ["cartpole.urdf", "joint 'wheel'", "'nosuch'"]),
    ],
)
def test_cli_check_bad_urdf(tmp_path, old, new, culprits):
    path = write(tmp_path, CARTPOLE.replace(old, new, 1))
    assert_bad_input(run_check(str(path)), *culprits)


@needs_cli
def test_cli_check_no_movable_joint(tmp_path):
    text = variant(('type="prismatic"', 'type="fixed"'), ('type="continuous"', 'type="fixed"'), ('type="revolute"', 'type="fixed"'))
    assert_bad_input(run_check(str(write(tmp_path, text))), "cartpole.urdf", "no movable joint")


@needs_cli
def test_cli_check_missing_file(tmp_path):
    assert_bad_input(run_check(str(tmp_path / "nosuch.urdf")), "nosuch.urdf")


@needs_cli
def test_cli_check_bad_sidecar(tmp_path):
    path = write(tmp_path, CARTPOLE)
    sidecar(tmp_path, actuator("motor_x", "{ lean_z = 1.0 }"))
    assert_bad_input(run_check(str(path)), "cartpole.shapeplan.toml", "actuator 'motor_x'", "'lean_z'")


@needs_cli
def test_cli_check_sidecar_syntax_error(tmp_path):
    path = write(tmp_path, CARTPOLE)
    sidecar(tmp_path, "[[coupling]\n")
    assert_bad_input(run_check(str(path)), "cartpole.shapeplan.toml", "TOML syntax error")


@needs_cli
def test_cli_check_actuated_unknown_joint(tmp_path):
    path = write(tmp_path, CARTPOLE)
    assert_bad_input(run_check(str(path), "--actuated", "nosuchjoint"), "nosuchjoint")


@needs_cli
def test_cli_check_bad_input_json(tmp_path):
    path = write(tmp_path, CARTPOLE.replace('<mass value="0.1"/>', '<mass value="0"/>'))
    assert_bad_input(run_check(str(path), "--json"), "cartpole.urdf", "link 'pole'")


# ======================================================================================
# Caller values (shapeplan.validation): InputError naming the option, before any work
# ======================================================================================


def _input_error(call, option: str, pattern: str):
    from shapeplan.errors import InputError

    with pytest.raises(InputError, match=pattern) as info:
        call()
    assert info.value.option == option
    assert isinstance(info.value, ValueError)  # callers that only know ValueError still catch it


@pytest.mark.parametrize("dt, pattern", [
    (0.0, r"dt must be a positive finite number in \[s\], got 0.0"),
    (float("nan"), r"got nan"),
    (-0.01, r"got -0.01"),
    ("0.01", r"dt must be a positive number in \[s\], got '0.01'"),
    (5.0, r"dt = 5 s is too coarse for a 10 s motion: use dt <= 1.25 s"),
    (1e-5, r"1,000,000 samples \(about 40 s of planning\); the limit is 100,000 samples: use dt >= 0.0001 s"),
])
def test_plan_time_grid_is_validated(dt, pattern):
    from shapeplan.planning.trajectories import paper_motion
    from shapeplan.validation import validate_plan_inputs

    _input_error(lambda: validate_plan_inputs(paper_motion("line"), dt), "dt", pattern)


def test_plan_grid_must_resolve_a_period():
    from shapeplan.planning.trajectories import Circle
    from shapeplan.validation import validate_plan_inputs

    # ω = 100 rad/s: a 0.0628 s period, under 8 samples of 0.01 s
    _input_error(lambda: validate_plan_inputs(Circle(omega=100.0), 0.01), "dt", r"0.0628 s period: use dt <= 0.00785 s")


@pytest.mark.parametrize("kwargs, option, pattern", [
    (dict(duration=-5.0), "duration", r"duration must be a positive finite number in \[s\], got -5.0"),
    (dict(duration=1e9), "duration", r"500,000,000,000 steps \(about 6.94e\+03 h of simulation\); the limit is 300,000"),
    (dict(control_period=0.0), "control_period", r"control_period must be a positive finite number"),
    (dict(duration=1.0, control_period=2.0), "control_period", r"longer than the 1 s simulated"),
    (dict(noise=-1e-3), "noise", r"non-negative finite standard deviation"),
    (dict(mismatch=-1.0), "mismatch", r"relative error in \(-1, 10\]"),
    (dict(mismatch=(0.1, 0.2)), "mismatch", r"triple"),
    (dict(seed=-1), "seed", r"non-negative integer, got -1"),
    (dict(seed=1.5), "seed", r"got 1.5"),
    (dict(torque_limit=0.0, m=2), "torque_limit", r"a number or 2 numbers, each positive"),
    (dict(torque_limit=(1.0, 2.0, 3.0), m=2), "torque_limit", r"got \(1.0, 2.0, 3.0\)"),
    (dict(start="moving"), "start", r"start must be one of planned, rest; got 'moving'"),
])
def test_simulation_values_are_validated(kwargs, option, pattern):
    from shapeplan.validation import validate_simulation_inputs

    _input_error(lambda: validate_simulation_inputs(**kwargs), option, pattern)


def test_valid_simulation_values_are_normalised():
    from shapeplan.validation import validate_simulation_inputs

    checked = validate_simulation_inputs(duration=2, control_period=0.002, mismatch=0.2, torque_limit=5, m=2,
                                         seed=np.int64(3))
    assert checked["mismatch"] == (0.2, 0.2, 0.2) and checked["seed"] == 3
    np.testing.assert_array_equal(checked["torque_limit"], [5.0, 5.0])
    assert validate_simulation_inputs(torque_limit=float("inf"), m=1)["torque_limit"][0] == np.inf  # no saturation


@pytest.mark.parametrize("push, axes, pattern", [
    ((12.0, (1.0,)), ("x",), r"push 0 at t = 12 s lies outside the simulated window \[-6, 10\] s"),
    ((1.0, (1.0, 0.5)), ("x",), r"2 impulse component\(s\) but the robot's output moves along 1 axis \(x\)"),
    ((1.0, (1.0,)), ("x", "y"), r"1 impulse component\(s\) .* along 2 axes \(x, y\): give 2 components"),
    ((float("nan"), (1.0,)), ("x",), r"time and impulse must be finite"),
    ((1.0, (float("inf"),)), ("x",), r"time and impulse must be finite"),
])
def test_pushes_are_validated(push, axes, pattern):
    from shapeplan.loop.simulation import Push
    from shapeplan.validation import validate_pushes

    _input_error(lambda: validate_pushes([Push(*push)], (-6.0, 10.0), axes), "pushes", pattern)


def test_pushes_come_back_sorted_by_time():
    from shapeplan.loop.simulation import Push
    from shapeplan.validation import validate_pushes

    late, early = Push(2.0, (0.1,)), Push(-1.0, (0.2,))
    assert validate_pushes([late, early], (-6.0, 10.0), ("y",)) == [early, late]


@pytest.mark.parametrize("build, pattern", [
    (lambda: __import__("shapeplan.planning.trajectories").planning.trajectories.Circle(radius=1e300), r"at most 1e\+12 in magnitude"),
    (lambda: __import__("shapeplan.planning.trajectories").planning.trajectories.paper_motion("waypoints", max_speed=1e-300),
     r"max_speed must be at least 1e-12"),
    (lambda: __import__("shapeplan.planning.trajectories").planning.trajectories.paper_motion("waypoints", points=[[0, 0], [1e300, 1]]),
     r"at most 1e\+12 in magnitude"),
])
def test_motion_parameters_beyond_any_ground_motion_are_refused(build, pattern):
    from shapeplan.errors import TrajectoryError

    with pytest.raises(TrajectoryError, match=pattern):
        build()


@pytest.mark.parametrize("option, value, says", [
    ("--noise", "1e308", "more than 1 rad or m"),
    ("--noise", "2", "more than 1 rad or m"),
    ("--push=-5,1e308", None, "beyond 10000 N s"),
])
def test_absurd_noise_and_impulses_are_refused_before_simulating(option, value, says):
    from conftest import run_cli

    argv = ["simulate", "cartpole", "line", "--duration", "3", option] + ([value] if value else [])
    result = run_cli(*argv)
    assert result.returncode == 2, result.stderr
    assert says in result.stderr
    assert "RuntimeWarning" not in result.stderr
