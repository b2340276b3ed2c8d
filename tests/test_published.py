"""Published URDFs as they come: a free root stands on the ground (issue 9 §1).

Each bundled robot has a twin in ``tests/fixtures/published/`` written the way a pybullet, Gazebo
or Drake user publishes it (body as root on a spherical ball joint or two coaxial wheels, no
world, no sidecar; or Drake's and pybullet's world-rooted quirks). The twin must have the same
physics as the bundled robot after the coordinate map: the decoupled coordinates of both are
``q = T (r - r_eq)`` over corresponding independent coordinates, so the test checks that T,
r_eq, F and the output map agree, then compares M, h, G and the shape-row blocks at seeded
random states, K⁰, the zero-dynamics rates and a plan.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import shapeplan
from shapeplan.cli import main
from shapeplan.model import ground
from shapeplan.model.description import parse_urdf
from shapeplan.model.output_form import linearize
from shapeplan.errors import ModelError, SpecError
from shapeplan.planning.planner import plan
from shapeplan.planning.trajectories import paper_motion
from conftest import variant_file

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "published"
BALLBOT = FIXTURES / "ballbot_pybullet.urdf"
TWO_WHEELER = FIXTURES / "wheeled_pendulum_gazebo.urdf"

#: bundled robot, its published twin, load options
TWINS = [
    ("ballbot", BALLBOT, {"actuated": ["ball_joint"]}),
    ("wheeled_pendulum", TWO_WHEELER, {"drive": "planar"}),  # the bundled one lumps its wheels: along the heading
    ("cartpole", FIXTURES / "cartpole_drake.urdf", {}),
    ("cartpole3d", FIXTURES / "cartpole3d_pybullet.urdf", {}),
]
IDS = [t[0] for t in TWINS]
TOL = 1e-10


@pytest.fixture(scope="module", params=TWINS, ids=IDS)
def twins(request):
    bundled, path, options = request.param
    return shapeplan.load(bundled), shapeplan.load(path, **options)


def _close(a, b, what: str, tol: float = TOL) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (what, a.shape, b.shape)
    scale = max(1.0, float(np.abs(a).max(initial=0.0)))
    assert np.abs(a - b).max(initial=0.0) <= tol * scale, (what, np.abs(a - b).max())


def test_twin_has_the_bundled_coordinates_actuation_and_output(twins):
    a, b = twins
    assert (a.n, a.m, a.n_x, a.n_s) == (b.n, b.m, b.n_x, b.n_s)
    _close(a.coordinates.T, b.coordinates.T, "T")
    _close(a.coordinates.r_eq, b.coordinates.r_eq, "r_eq")
    _close(a.F, b.F, "F")
    _close(a.C, b.C, "C")
    _close(a.y0, b.y0, "y0")
    assert a.output_axes == b.output_axes


def test_twin_has_the_bundled_dynamics(twins):
    a, b = twins
    rng = np.random.default_rng(7)
    q = rng.uniform(-0.4, 0.4, size=(6, a.n))
    dq = rng.normal(size=(6, a.n))
    qs, dqs = q[:, a.n_x:], dq[:, a.n_x:]
    _close(a.mass_matrix(q), b.mass_matrix(q), "M")
    _close(a.bias(q, dq), b.bias(q, dq), "h")
    _close(a.gravity(q), b.gravity(q), "G")
    _close(a.M_xx, b.M_xx, "M_xx")
    _close(a.M_sx(qs), b.M_sx(qs), "M_sx")
    _close(a.M_ss(qs), b.M_ss(qs), "M_ss")
    _close(a.h_s(qs, dqs), b.h_s(qs, dqs), "h_s")
    _close(a.G_s(qs), b.G_s(qs), "G_s")
    _close(a.output(q), b.output(q), "y")


def test_twin_has_the_bundled_K0_and_zero_dynamics_rates(twins):
    a, b = twins
    la, lb = linearize(a), linearize(b)
    _close(la.K0, lb.K0, "K0")
    _close(la.rates, lb.rates, "rates")
    assert np.all(lb.rates > 0)  # hyperbolic zero dynamics: the balancing robot's unstable rate


def test_twin_plans_like_the_bundled(twins):
    a, b = twins
    line = paper_motion("line", duration=3.0)
    pa, pb = plan(a, line), plan(b, line)
    assert pa.success and pb.success
    assert abs(pa.rmse_m - pb.rmse_m) <= 1e-9
    assert np.abs(np.asarray(pa.y_planned) - np.asarray(pb.y_planned)).max() <= 1e-9


# --------------------------------------------------------------------------------------
# What the loader says about a free root
# --------------------------------------------------------------------------------------


def test_free_root_is_reported_with_its_ground_model():
    wheels = shapeplan.load(TWO_WHEELER, drive="planar")
    info = wheels.model_info
    assert info.root == "floating"
    assert (info.ground.kind, info.ground.radius_m) == ("wheel", 0.08)
    assert info.ground.links == ("left_wheel", "right_wheel")
    assert "cylinders" in info.ground.source
    assert any("yaw" in w for w in info.warnings)
    assert wheels.output_link == "axle_center" and wheels.coordinates.actuators == ("left_wheel_joint+right_wheel_joint",)
    ball = shapeplan.load(BALLBOT, actuated=["ball_joint"]).model_info
    assert (ball.root, ball.ground.kind, ball.ground.link, ball.ground.radius_m) == ("floating", "ball", "ball", 0.1058)


def test_check_json_and_table_carry_the_model(capsys):
    assert main(["check", str(TWO_WHEELER), "--json"]) == 0
    model = json.loads(capsys.readouterr().out)["model"]
    assert model["root"] == "floating"
    assert model["ground"] == {"link": "left_wheel", "kind": "wheel", "radius_m": 0.08, "drive": "differential",
                               "track_m": 0.36,
                               "source": "collision cylinders of links 'left_wheel', 'right_wheel'",
                               "links": ["left_wheel", "right_wheel"]}
    assert main(["check", "cartpole", "--json"]) == 0
    model = json.loads(capsys.readouterr().out)["model"]
    assert model["root"] == "world" and model["ground"] is None
    assert main(["check", str(BALLBOT), "--actuated", "ball_joint"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "root: floating" in out
    assert "ground: ball 'ball', radius 0.1058 m (collision sphere of link 'ball')" in out


def test_rerooted_text_keeps_every_link_and_is_what_the_system_holds():
    system = shapeplan.load(TWO_WHEELER)
    rerooted = shapeplan.model.description.parse_urdf(system.urdf_xml)
    original = shapeplan.model.description.parse_urdf(TWO_WHEELER)
    assert set(original.links) <= set(rerooted.links) and rerooted.root == "world"
    assert set(original.joints) <= set(rerooted.joints)
    assert rerooted.joints["left_wheel_joint"].parent == "base_link"  # wheels stay under the body
    assert system.urdf_xml.count("<collision>") == TWO_WHEELER.read_text().count("<collision>")



@pytest.mark.parametrize("urdf", [BALLBOT, TWO_WHEELER, FIXTURES.parent / "rounded" / "ballbot_cad.urdf",
                                  FIXTURES.parent / "wild" / "ballbot_arms_pybullet.urdf"], ids=lambda p: p.stem)
def test_rerooted_tree_is_validated_as_its_text_parses(urdf, monkeypatch):
    # the ground model validates its tree without parsing its text back: the same Description, lines included
    written = []
    validate = ground.validate_tree
    monkeypatch.setattr(ground, "validate_tree", lambda root, xml, **kw: written.append(xml) or validate(root, xml, **kw))
    original = parse_urdf(urdf)
    tree = ground.reroot(original).description
    text = parse_urdf(written[0], path=urdf)
    assert (tree.xml, tree.source_xml, tree.warnings, tree.root, tree.transmissions) == \
        (text.xml, text.source_xml, text.warnings, text.root, text.transmissions)
    assert [(j.name, j.type, j.parent, j.child, j.line, j.effort, j.mimic) for j in tree.joints.values()] == \
        [(j.name, j.type, j.parent, j.child, j.line, j.effort, j.mimic) for j in text.joints.values()]
    assert [(k.name, k.line, k.inertial is None) for k in tree.links.values()] == \
        [(k.name, k.line, k.inertial is None) for k in text.links.values()]
    assert all(j.line for j in tree.joints.values()) and "<!-- the ground model" in written[0]


# --------------------------------------------------------------------------------------
# Other ways files write a free root
# --------------------------------------------------------------------------------------


_variant = variant_file


def _same_mass_matrix(bundled: str, system) -> None:
    ref = shapeplan.load(bundled)
    q = np.random.default_rng(3).uniform(-0.4, 0.4, size=(4, ref.n))
    _close(ref.mass_matrix(q), system.mass_matrix(q), "M")
    _close(ref.gravity(q), system.gravity(q), "G")
    _close(ref.F, system.F, "F")


@pytest.mark.parametrize("root", [
    # world -floating-> body, the body placed anywhere
    '<link name="world"/><joint name="free" type="floating"><parent link="world"/><child link="base_link"/>'
    '<origin xyz="1.5 -2.0 0.18" rpy="0 0 0"/></joint>',
    # a massless base_footprint root fixed to the body (ROS)
    '<link name="base_footprint"/><joint name="footprint" type="fixed"><parent link="base_footprint"/>'
    '<child link="base_link"/><origin xyz="0 0 0.18" rpy="0 0 0"/></joint>',
], ids=["floating_joint", "base_footprint"])
def test_other_free_roots(tmp_path, root):
    head = '<robot name="wheeled_pendulum_gazebo">'
    system = shapeplan.load(_variant(tmp_path, TWO_WHEELER, (head, f"{head}\n  {root}")))
    assert system.model_info.root == "floating"
    _same_mass_matrix("wheeled_pendulum", system)


MESH = '<geometry><mesh filename="meshes/wheel.stl"/></geometry>'
CYLINDER = '<geometry><cylinder radius="0.08" length="0.03"/></geometry>'


def _mesh_wheels(tmp_path: Path, sidecar: str | None = None) -> Path:
    text = TWO_WHEELER.read_text().replace(CYLINDER, MESH)
    return _variant(tmp_path, TWO_WHEELER, (TWO_WHEELER.read_text(), text), name="mesh_wheels.urdf", sidecar=sidecar)


def test_mesh_wheels_load_with_a_ground_table(tmp_path):
    path = _mesh_wheels(tmp_path, '[ground]\nlink = "left_wheel"\nradius = 0.08\nkind = "wheel"\n')
    system = shapeplan.load(path)
    assert system.model_info.ground.links == ("left_wheel", "right_wheel")
    assert system.model_info.ground.source.startswith("sidecar [ground]")
    _same_mass_matrix("wheeled_pendulum", system)


KNEE = ('''  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>''', '''  <joint name="knee" type="revolute">
    <parent link="base_link"/>
    <child link="shank"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="20" velocity="5"/>
  </joint>
  <link name="shank"/>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="shank"/>''')


def test_joint_between_body_and_wheel_must_be_locked(tmp_path, capsys):
    path = _variant(tmp_path, TWO_WHEELER, KNEE, name="knee.urdf")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "joint 'knee'" in err and "--lock 'knee=VALUE'" in err
    assert shapeplan.load(path, lock={"knee": 0.0}).model_info.locked == {"knee": 0.0}


# --------------------------------------------------------------------------------------
# Bad input: exit 2 naming what to add or fix
# --------------------------------------------------------------------------------------


def _check_fails(capsys, path: Path, *needles: str, extra=()) -> None:
    assert main(["check", str(path), *extra]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)


def test_free_root_without_collision_names_the_ground_table(tmp_path, capsys):
    text = TWO_WHEELER.read_text()
    import re

    bare = re.sub(r"\s*<collision>.*?</collision>", "", text, flags=re.S)
    path = _variant(tmp_path, TWO_WHEELER, (text, bare))
    _check_fails(capsys, path, "no collision sphere or horizontal cylinder found",
                 'add [ground] link = "...", radius = ..., kind = "ball" | "wheel" to '
                 "wheeled_pendulum_gazebo.shapeplan.toml")
    with pytest.raises(ModelError, match=r"\(the file has no <collision>\)"):
        shapeplan.load(path)


def test_mesh_wheels_without_ground_table_exit_2(tmp_path, capsys):
    _check_fails(capsys, _mesh_wheels(tmp_path), "the lowest collision geometry is a collision box of link "
                 "'base_link'", "links with mesh collisions, whose shape is not read: left_wheel, right_wheel",
                 "[ground]", "(the file's <gazebo> plugin says wheel_diameter 0.16 [m]; the wheels' spin inertia needs a "
                 "radius of at least 0.05657 m, a uniform disc's would be 0.08 m: as a diameter: radius 0.08 m fits")


@pytest.mark.parametrize("table, needles", [
    ('kind = "skate"', ["[ground] kind", "'skate'", "'ball', 'wheel'"]),
    ("radius = -0.08", ["[ground] radius", "must be positive"]),
    ('link = "nosuch"', ["[ground] link", "'nosuch'", "left_wheel"]),
    ("diameter = 0.16", ["unknown key 'diameter'", "link, radius, kind"]),
    ('radius = "8 cm"', ["radius must be a number"]),
])
def test_bad_ground_table_exit_2(tmp_path, capsys, table, needles):
    path = _variant(tmp_path, TWO_WHEELER, ("<robot", "<robot"), sidecar=f"[ground]\n{table}\n")
    _check_fails(capsys, path, "wheeled_pendulum_gazebo.shapeplan.toml", *needles)


def test_mesh_ground_link_needs_radius_and_kind(tmp_path):
    path = _mesh_wheels(tmp_path, '[ground]\nlink = "left_wheel"\n')
    with pytest.raises(SpecError, match=r"\[ground\] link 'left_wheel' has no collision sphere or horizontal "
                                        r"cylinder to take the radius and kind from; add radius = \.\.\., kind"):
        shapeplan.load(path)


def test_ground_table_on_a_world_rooted_urdf_exit_2(tmp_path, capsys):
    source = FIXTURES / "cartpole_drake.urdf"
    path = _variant(tmp_path, source, ("<robot", "<robot"), sidecar='[ground]\nkind = "wheel"\n')
    _check_fails(capsys, path, "[ground] is for a URDF whose root is a free body", "remove [ground]")


def test_vertical_cylinder_is_not_a_wheel(tmp_path, capsys):
    edits = [(f'<origin xyz="0 0 0" rpy="1.5708 0 0"/>\n      {CYLINDER}', f'<origin xyz="0 0 0" rpy="0 0 0"/>\n      {CYLINDER}')]
    text = TWO_WHEELER.read_text()
    for old, new in edits:
        text = text.replace(old, new)  # both wheels' collisions stand on end
    path = _variant(tmp_path, TWO_WHEELER, (TWO_WHEELER.read_text(), text))
    _check_fails(capsys, path, "lowest collision geometry is a collision cylinder of link",
                 "not a wheel: a wheel's axis is horizontal", "[ground]")


def test_wheels_not_coaxial_exit_2(tmp_path, capsys):
    path = _variant(tmp_path, TWO_WHEELER, ('<origin xyz="0 -0.18 -0.1" rpy="0 0 0"/>',
                                            '<origin xyz="0.05 -0.18 -0.1" rpy="0 0 0"/>'))
    _check_fails(capsys, path, "wheel 'left_wheel' touches the ground and a horizontal collision cylinder of link "
                 "'right_wheel' touches it too, but they are not coaxial (0.05 m off the axle")


def test_ball_fixed_to_the_body_exit_2(tmp_path, capsys):
    path = _variant(tmp_path, BALLBOT, ('<joint name="ball_joint" type="spherical">', '<joint name="ball_joint" type="fixed">'),
                    ('<joint name="imu_joint" type="fixed">', '<joint name="imu_joint" type="continuous">'))
    _check_fails(capsys, path, "the ball 'ball' is not on a spherical joint below the body 'base_link' "
                 "(joints between them: 'ball_joint' (fixed))")


def test_sphere_on_a_continuous_joint_is_a_wheel(tmp_path):
    # Gazebo files give wheels sphere collisions for a point contact: a sphere that turns about one axis rolls as a wheel
    collision = f'<collision>\n      <origin xyz="0 0 0" rpy="1.5708 0 0"/>\n      {CYLINDER}'
    sphere = '<collision>\n      <geometry><sphere radius="0.08"/></geometry>'
    path = _variant(tmp_path, TWO_WHEELER, *[(collision, sphere)] * 2)
    system = shapeplan.load(path)
    assert (system.model_info.ground.kind, system.model_info.ground.links) == ("wheel", ("left_wheel", "right_wheel"))
    _same_mass_matrix("wheeled_pendulum", system)


# --------------------------------------------------------------------------------------
# More of what published files do: motors, roots, legs, CAD offsets, frames, footprints
# --------------------------------------------------------------------------------------


def test_one_named_wheel_is_the_axle_motor(tmp_path):
    # a unit torque on one wheel does the same work as a unit total torque on both
    system = shapeplan.load(TWO_WHEELER, actuated=["right_wheel_joint"])
    assert system.coordinates.actuators == ("right_wheel_joint",)
    _same_mass_matrix("wheeled_pendulum", system)


def test_wheel_transmissions_make_the_axle_motor(tmp_path):
    transmissions = "".join(
        f'<transmission name="{side}_trans"><type>transmission_interface/SimpleTransmission</type>'
        f'<joint name="{side}_wheel_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>'
        f'<actuator name="{side}_motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>'
        for side in ("left", "right"))
    text = TWO_WHEELER.read_text().replace('effort="10"', 'effort="0"')
    path = _variant(tmp_path, TWO_WHEELER, (TWO_WHEELER.read_text(), text.replace("</robot>", transmissions + "</robot>")))
    system = shapeplan.load(path)
    assert system.coordinates.actuators == ("left_wheel_joint+right_wheel_joint",)
    _same_mass_matrix("wheeled_pendulum", system)
    # effort 0 and no transmission: the <gazebo> diff-drive plugin that names the wheels still drives them (unrated)
    plugin = shapeplan.load(_variant(tmp_path, TWO_WHEELER, (TWO_WHEELER.read_text(), text), name="plugin.urdf"))
    assert plugin.m == 1 and np.isinf(plugin.effort_limits).all()
    unnamed = text.replace("<left_joint>left_wheel_joint</left_joint>", "").replace(
        "<right_joint>right_wheel_joint</right_joint>", "")
    assert unnamed != text
    assert shapeplan.load(_variant(tmp_path, TWO_WHEELER, (TWO_WHEELER.read_text(), unnamed), name="passive.urdf")).m == 0


def _link(name: str, mass: float, inertia: tuple, com: str = "0 0 0", rpy: str = "0 0 0", extra: str = "") -> str:
    """A link with a diagonal inertia (ixx, iyy, izz) [kg m^2], for the hand-written fixtures below."""
    ixx, iyy, izz = inertia
    return (f'<link name="{name}"><inertial><origin xyz="{com}" rpy="{rpy}"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>{extra}</link>\n')


def _joint(name: str, jtype: str, parent: str, child: str, xyz: str, limit: str) -> str:
    """A joint about y."""
    return (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}"/><axis xyz="0 1 0"/><limit {limit}/></joint>\n')


def _robot(name: str, *parts: str) -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + "".join(parts) + "</robot>\n"


SPHERE_BOT = _robot(
    "sphere_bot",
    _link("shell", 2.0, (0.05333333333333334,) * 3, extra='<collision><geometry><sphere radius="0.2"/></geometry></collision>'),
    _joint("pendulum_joint", "continuous", "shell", "pendulum", "0 0 0", 'effort="5" velocity="10"'),
    _link("pendulum", 1.0, (0.001,) * 3, com="0 0 -0.1"))


def test_ball_that_is_the_root_rolls_with_what_hangs_inside(tmp_path):
    path = tmp_path / "sphere_bot.urdf"
    path.write_text(SPHERE_BOT)
    system = shapeplan.load(path)
    info = system.model_info
    assert (info.root, info.ground.kind, info.ground.link, info.ground.radius_m) == ("floating", "ball", "shell", 0.2)
    c = system.coordinates
    assert set(c.independent) == {"ground_x", "ground_y", "pendulum_joint"}  # the shell's angles follow the roll
    # kinetic energy of a unit roll along x at the file's pose, the pendulum held relative to the shell:
    # the shell turns at 1/r, the pendulum's COM (d below the centre) moves at 1 - d/r
    dq = c.T[:, c.independent.index("ground_x")]
    kinetic = 0.5 * dq @ system.mass_matrix(-c.T @ c.r_eq)[0] @ dq
    r, d = 0.2, 0.1
    expected = 0.5 * (2.0 + 0.05333333333333334 / r**2 + 1.0 * (1 - d / r) ** 2 + 0.001 / r**2)
    assert abs(kinetic - expected) < 1e-12


def test_ball_joint_transmission_is_the_ball_drive(tmp_path):
    transmission = ('<transmission name="ball_trans"><type>transmission_interface/SimpleTransmission</type>'
                    '<joint name="ball_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>'
                    '<actuator name="ball_motor"/></transmission>\n</robot>')
    system = shapeplan.load(_variant(tmp_path, BALLBOT, ("</robot>", transmission)))
    assert system.coordinates.actuators == ("ball_joint_y", "ball_joint_x")
    _same_mass_matrix("ballbot", system)


def test_file_warnings_keep_their_lines_and_the_replaced_joint_has_none(tmp_path):
    tilt = ('  <joint name="imu_joint" type="fixed">',
            '  <joint name="imu_joint" type="revolute">\n    <axis xyz="0 1 0"/>')
    path = _variant(tmp_path, BALLBOT, tilt)
    line = next(i for i, text in enumerate(path.read_text().splitlines(), 1) if 'name="imu_joint"' in text)
    warnings = shapeplan.load(path, actuated=["ball_joint"], lock={"imu_joint": 0.0}).model_info.warnings
    assert any(w.startswith(f"joint 'imu_joint' (line {line}): revolute without <limit>") for w in warnings), warnings
    assert not any(w.startswith("joint 'ball_joint'") for w in warnings)


def test_reference_pose_agrees_with_pinocchio_kinematics(tmp_path):
    # the placements that find the contact, against Pinocchio's forward kinematics of the file's tree
    from shapeplan.model.description import parse_urdf
    from shapeplan.model.free_root import _placements, find_free_root

    for path, locked in [(BALLBOT, {}), (_variant(tmp_path, TWO_WHEELER, KNEE, name="knee.urdf"), {"knee": 0.3})]:
        description = parse_urdf(path)
        placements = _placements(description, find_free_root(description), locked)
        model = pin.buildModelFromXML(description.xml)  # the root link is Pinocchio's universe
        data = model.createData()
        q = pin.neutral(model)
        for name, value in locked.items():
            q[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, data, q)
        for link, T in placements.items():
            M = data.oMf[model.getFrameId(link, pin.BODY)]
            assert np.abs(M.homogeneous - T).max() < 1e-12, link


def test_ground_kind_alone_picks_the_lowest_of_that_kind(tmp_path):
    path = _variant(tmp_path, TWO_WHEELER, ("<robot", "<robot"), sidecar='[ground]\nkind = "wheel"\n')
    assert shapeplan.load(path).model_info.ground.links == ("left_wheel", "right_wheel")
    path = _variant(tmp_path, TWO_WHEELER, ("<robot", "<robot"), name="balls.urdf", sidecar='[ground]\nkind = "ball"\n')
    with pytest.raises(SpecError, match=r"\[ground\] kind = 'ball', but the free body 'base_link' has no collision "
                                        r"sphere; add link = \"\.\.\.\" and radius = \.\.\. to \[ground\]"):
        shapeplan.load(path)


WHEEL_COLLISION = '<collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="{r}" length="{w}"/></geometry></collision>'
BIPED = _robot("wheeled_biped", _link("base_link", 8.0, (0.1, 0.1, 0.05), com="0 0 0.1"), *[
    _joint(f"hip_{side}", "revolute", "base_link", f"thigh_{side}", f"0 {y} 0", 'lower="-1.5" upper="1.5" effort="30" velocity="10"')
    + _link(f"thigh_{side}", 0.5, (0.002, 0.002, 0.0005), com="0 0 -0.1")
    + _joint(f"knee_{side}", "revolute", f"thigh_{side}", f"shank_{side}", "0 0 -0.2", 'lower="-2.5" upper="0" effort="30" velocity="10"')
    + _link(f"shank_{side}", 0.4, (0.0015, 0.0015, 0.0004), com="0 0 -0.1")
    + _joint(f"wheel_{side}_joint", "continuous", f"shank_{side}", f"wheel_{side}", "0 0 -0.2", 'effort="8" velocity="30"')
    + _link(f"wheel_{side}", 0.6, (0.0009, 0.0009, 0.0015), rpy="1.5708 0 0", extra=WHEEL_COLLISION.format(r=0.07, w=0.03))
    for side, y in (("l", 0.15), ("r", -0.15))])


def test_wheeled_biped_stands_on_its_axle_with_its_legs_locked(tmp_path, capsys):
    path = tmp_path / "wheeled_biped.urdf"
    path.write_text(BIPED)
    # every joint between body and wheels in one message, with a --lock that works as it stands
    _check_fails(capsys, path, "joints 'hip_l' (revolute), 'knee_l' (revolute), 'hip_r' (revolute), 'knee_r' "
                 "(revolute) lie between the body and the ground contact 'wheel_l', 'wheel_r'",
                 "--lock 'hip_l,knee_l,hip_r,knee_r' holds them at 0")
    assert main(["check", str(path), "--lock", "hip_l,knee_l,hip_r,knee_r"]) == 0
    capsys.readouterr()
    # crouched: hips forward, knees back; the COM is off the axle, so the upright leans
    system = shapeplan.load(path, lock={"hip_*": 0.6, "knee_*": -1.2})
    assert system.coordinates.independent == ("ground_x", "lean")
    assert system.model_info.locked == {"hip_l": 0.6, "knee_l": -1.2, "hip_r": 0.6, "knee_r": -1.2}
    model, data = system.model, system.model.createData()
    q = system.to_configuration(np.zeros(system.n))[0]
    pin.framesForwardKinematics(model, data, q)
    axle = data.oMf[model.getFrameId("axle_center")].translation
    assert abs(pin.centerOfMass(model, data, q)[0] - axle[0]) < 1e-9 and abs(axle[2] - 0.07) < 1e-12
    # expected lean: the one that turns the zero-lean COM offset (dx, dz) from the axle to the vertical
    c = system.coordinates
    q = system.to_configuration(-c.T @ c.r_eq)[0]  # independent coordinates all zero
    pin.framesForwardKinematics(model, data, q)
    dx, _, dz = pin.centerOfMass(model, data, q) - data.oMf[model.getFrameId("axle_center")].translation
    assert abs(c.r_eq[1] - (-np.arctan2(dx, dz))) < 1e-9 and abs(c.r_eq[1]) > 0.01
    # one leg bent differently puts the wheels off one axle
    _check_fails(capsys, path, "wheel 'wheel_r' touches the ground and a horizontal collision cylinder of link "
                 "'wheel_l' is", "m above it, but they are not coaxial",
                 extra=["--lock", "hip_*=0.6,knee_*=-1.2", "--lock", "hip_l=0.3"])


UNICYCLE = _robot(
    "unicycle",
    _link("wheel", 1.5, (0.004, 0.004, 0.0075), rpy="1.5708 0 0", extra=WHEEL_COLLISION.format(r=0.1, w=0.04)),
    _joint("seat", "revolute", "wheel", "body", "0 0 0", 'lower="-1.5" upper="1.5" effort="10" velocity="10"'),
    _link("body", 5.0, (0.2, 0.2, 0.02), com="0 0 0.4"))


def test_wheel_that_is_the_root_rolls_with_what_hangs_from_it(tmp_path):
    path = tmp_path / "unicycle.urdf"
    path.write_text(UNICYCLE)
    system = shapeplan.load(path)
    assert (system.model_info.ground.kind, system.model_info.ground.link) == ("wheel", "wheel")
    c = system.coordinates
    assert set(c.independent) == {"ground_x", "seat"}
    # a unit roll with the seat held: the wheel turns at 1/r about y, the body's COM (d above) moves at 1 + d/r
    dq = c.T[:, c.independent.index("ground_x")]
    kinetic = 0.5 * dq @ system.mass_matrix(-c.T @ c.r_eq)[0] @ dq
    r, d = 0.1, 0.4
    assert abs(kinetic - 0.5 * (1.5 + 0.0075 / r**2 + 5.0 * (1 + d / r) ** 2 + 0.2 / r**2)) < 1e-9


WHEEL_COM = '<origin xyz="0 0 0" rpy="1.5708 0 0"/>\n      <mass value="0.5"/>'


@pytest.mark.parametrize("offset_mm, moved", [(1.5, True), (10.0, False)])
def test_wheel_com_off_the_axle(tmp_path, offset_mm, moved):
    # CAD exports put a wheel's COM a millimetre or two off its axle: taken on the axle, with a warning
    path = _variant(tmp_path, TWO_WHEELER, (WHEEL_COM, WHEEL_COM.replace('xyz="0 0 0"', f'xyz="{offset_mm / 1e3} 0 0"')))
    system = shapeplan.load(path)
    [line] = [w for w in system.model_info.warnings if w.startswith("wheel 'left_wheel': its COM")]
    assert f"{offset_mm:.3g} mm off its axle" in line
    if moved:
        assert "is taken on the axle" in line
        _same_mass_matrix("wheeled_pendulum", system)
    else:
        assert "kept as written" in line
        # gravity turns the wheel, so it pushes along the ground: dV/dx = m g d / r at the file's pose
        c = system.coordinates
        G_r = c.T.T @ system.gravity(-c.T @ c.r_eq)[0]  # in the independent coordinates, all zero
        expected = 0.5 * system.gravity_magnitude * offset_mm / 1e3 / 0.08
        assert abs(abs(G_r[c.independent.index("ground_x")]) - expected) < 1e-9 * expected


ARM = ('  <link name="imu_link"/>', _joint("arm_shoulder", "revolute", "base_link", "arm", "0.2 0 0.9",
                                         'lower="-3" upper="3" effort="15" velocity="5"')
       + _link("arm", 3.0, (0.03, 0.03, 0.003), com="0 0 -0.3") + '  <link name="imu_link"/>')


def test_ballbot_with_a_locked_arm_leans_to_put_its_com_over_the_ball(tmp_path):
    path = _variant(tmp_path, BALLBOT, ARM)
    system = shapeplan.load(path, actuated=["ball_joint"], lock={"arm_shoulder": -1.2})  # arm raised forward
    c = system.coordinates
    assert c.independent == ("ground_x", "ground_y", "lean_y", "lean_x") and system.m == 2
    model, data = system.model, system.model.createData()
    q = system.to_configuration(np.zeros(system.n))[0]  # the upright equilibrium
    pin.framesForwardKinematics(model, data, q)
    offset = pin.centerOfMass(model, data, q) - data.oMf[model.getFrameId("ball_center")].translation
    assert np.abs(offset[:2]).max() < 1e-9 and abs(c.r_eq[2]) > 0.01  # leans back about y, COM over the ball


def test_wheel_joint_frames_turned_as_turtlebot_files_do(tmp_path):
    # joint origin rpy turns the wheel frame so the joint axis is its z; inertial, visual and collision need no rpy
    right = TWO_WHEELER.read_text().split('<joint name="right_wheel_joint"')[1].split("</link>")[0]
    turned = (right.replace('rpy="0 0 0"/>\n    <axis xyz="0 -1 0"/>', 'rpy="1.5708 0 0"/>\n    <axis xyz="0 0 1"/>')
              .replace('rpy="1.5708 0 0"/>\n      <mass', 'rpy="0 0 0"/>\n      <mass')
              .replace('<origin xyz="0 0 0" rpy="1.5708 0 0"/>\n      <geometry>', '<origin xyz="0 0 0" rpy="0 0 0"/>\n      <geometry>'))
    assert turned.count('rpy="0 0 0"') == 3
    system = shapeplan.load(_variant(tmp_path, TWO_WHEELER, (right, turned)))
    assert system.model_info.ground.links == ("left_wheel", "right_wheel")
    _same_mass_matrix("wheeled_pendulum", system)


def test_cli_plans_and_plays_a_free_root(tmp_path, capsys):
    ref = [main(["plan", "wheeled_pendulum", "line", "--json"]), json.loads(capsys.readouterr().out)]
    assert main(["plan", str(TWO_WHEELER), "line", "--planar", "--json", "--html", str(tmp_path / "w.html")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert ref[0] == 0 and out["success"] and abs(out["rmse_m"] - ref[1]["rmse_m"]) <= 1e-9
    assert (tmp_path / "w.html").stat().st_size > 100_000  # the self-contained meshcat playback


FOOTPRINT = ('<robot name="wheeled_pendulum_gazebo">', '<robot name="wheeled_pendulum_gazebo">\n  <link name="base_footprint"/>'
             '<joint name="footprint" type="fixed"><parent link="base_footprint"/><child link="base_link"/>'
             '<origin xyz="0 0 0.18" rpy="0 0 0"/></joint>')


def test_mesh_wheels_under_a_base_footprint_take_their_radius_from_it(tmp_path):
    # ROS puts base_footprint on the ground (REP 120): the axle is 0.08 m above it
    text = _mesh_wheels(tmp_path).read_text()
    path = _variant(tmp_path, TWO_WHEELER, (TWO_WHEELER.read_text(), text), FOOTPRINT, name="footprint.urdf")
    system = shapeplan.load(path)
    g = system.model_info.ground
    assert (g.kind, g.links, g.source) == ("wheel", ("left_wheel", "right_wheel"),
                                           "axle height above 'base_footprint' (ROS puts base_footprint on the ground)")
    assert abs(g.radius_m - 0.08) < 1e-12
    _same_mass_matrix("wheeled_pendulum", system)
    named = _variant(tmp_path, path, ("<robot", "<robot"), name="named.urdf", sidecar='[ground]\nlink = "right_wheel"\n')
    assert shapeplan.load(named).model_info.ground.source.endswith("; sidecar [ground] link")


def test_several_feet_on_the_ground_exit_2(tmp_path, capsys):
    foot = ('  <link name="imu_link"/>', '  <link name="imu_link"/>\n'
            '  <joint name="foot_joint" type="fixed"><parent link="base_link"/><child link="foot"/>'
            '<origin xyz="0.4 0 -0.25"/></joint>\n'
            '  <link name="foot"><collision><geometry><sphere radius="0.1058"/></geometry></collision></link>')
    _check_fails(capsys, _variant(tmp_path, BALLBOT, foot), "several collision geometries touch the ground "
                 "(links 'foot', 'ball'); shapeplan models robots balancing on one ball or one axle, not legs or casters")


def test_ballbot_rooted_at_its_ball(tmp_path):
    # the same robot written ball-first: the body hangs above the ball on the spherical joint
    path = tmp_path / "ball_first.urdf"
    path.write_text(_robot(
        "ball_first",
        _link("ball", 2.44, (0.0174,) * 3, extra='<collision><geometry><sphere radius="0.1058"/></geometry></collision>'),
        '<joint name="ball_joint" type="spherical"><parent link="ball"/><child link="base_link"/>'
        '<origin xyz="0 0 0.25"/></joint>\n',
        _link("base_link", 51.66, (12.59, 12.59, 0.66), com="0 0 0.44")))
    system = shapeplan.load(path, actuated=["ball_joint"])
    assert system.model_info.ground.link == "ball"
    _same_mass_matrix("ballbot", system)
