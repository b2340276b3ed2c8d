"""The property checker against closed forms and against models built to fail."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan.errors import ModelError
from shapeplan.properties import PROPERTY_IDS, applicable_properties
from conftest import ERD_ROBOTS, ERD_URDFS, REPO


CARTPOLE = """<?xml version="1.0"?>
<robot name="testcart">
  <link name="world"/>
  <joint name="cart_x" type="prismatic">
    <parent link="world"/><child link="cart"/><axis xyz="{slide}"/>
    <limit lower="-100" upper="100" effort="10" velocity="10"/>
  </joint>
  <link name="cart"><inertial><mass value="1.0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="pole" type="revolute">
    <parent link="cart"/><child link="pole"/><axis xyz="{hinge}"/>
    <limit lower="-4" upper="4" effort="0" velocity="10"/>
  </joint>
  <link name="pole"><inertial><origin xyz="0 0 {com}"/><mass value="0.1"/>
    <inertia ixx="0.008333" ixy="0" ixz="0" iyy="0.008333" iyz="0" izz="0.00001"/></inertial></link>
</robot>
"""


def cartpole(tmp_path, slide="1 0 0", hinge="0 1 0", com="0.5", name="testcart.urdf") -> Path:
    path = tmp_path / name
    path.write_text(CARTPOLE.format(slide=slide, hinge=hinge, com=com))
    return path


@pytest.mark.parametrize("name", shapeplan.bundled_robots())
def test_every_bundled_robot_passes_every_property(name):
    system = shapeplan.load(name)
    report = shapeplan.check(system)
    assert [p.id for p in report.properties] == list(applicable_properties(system))
    assert report.holds, report.table()
    assert all(p.reason == "" for p in report.properties)


@pytest.mark.parametrize("name", shapeplan.bundled_robots())
def test_inertia_derivatives_from_christoffel_symbols_are_pinocchios(name):
    # the checker's dM/dq (one batched RNEA over velocities e_j, e_j + e_k) against Pinocchio's RNEA derivatives,
    # and its gravity against the System's
    from shapeplan.properties.registry import Neighbourhood

    system = shapeplan.load(name)
    nb = Neighbourhood(system, samples=24, radius=0.1, seed=0)
    Q = np.vstack([np.zeros(system.n), nb.Q[:8]])
    scale = nb.scale_M
    np.testing.assert_allclose(nb.all_inertia_derivatives, system.mass_derivatives(Q), rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(nb.gravity_terms[0], system.gravity(Q[:7]), rtol=0, atol=1e-13 * nb.scale_G)
    np.testing.assert_allclose(nb.inertia, system.mass_matrix(np.vstack([np.zeros(system.n), nb.Q])), rtol=0,
                               atol=1e-14 * scale)


def test_properties_use_only_verdicts_registered_before_them():
    from shapeplan.properties import REGISTRY, register

    order = list(PROPERTY_IDS)
    for pid, prop in REGISTRY.items():
        assert all(order.index(u) < order.index(pid) for u in prop.uses), pid
    assert REGISTRY["viii"].uses == ("vi",) and REGISTRY["hyperbolic"].uses == ("ix", "vii")
    with pytest.raises(ValueError, match="uses later_one, not registered before it"):
        register("early_one", "a property using one not registered yet", uses=("later_one",))(lambda nb: None)
    assert "early_one" not in REGISTRY


def test_verdicts_decide_what_is_asked_and_what_it_uses_once():
    # loading decides the planners' verdicts, and what they use; the whole report later adds the
    # rest: the same verdicts as check(), each decided once
    from shapeplan.properties.check import _NEIGHBOURHOODS, property_report, property_verdicts, required_properties

    system = shapeplan.load("ballbot")
    decided = _NEIGHBOURHOODS[system].results
    # (the two-wheeler's properties do not apply to a ballbot: neither decided nor reported)
    applies = set(applicable_properties(system))
    assert set(decided) == (set(required_properties("paper")) | {"ix", "hyperbolic"}) & applies  # hyperbolic uses ix
    paper = property_verdicts(system, required_properties("paper"))
    assert list(paper) == [pid for pid in required_properties("paper") if pid in applies]
    assert paper["viii"] is decided["viii"]  # cached by the loader, not decided again
    exact = property_verdicts(system, ["hyperbolic"])
    reference = shapeplan.check(system)
    assert exact["hyperbolic"].to_dict() == reference["hyperbolic"].to_dict()
    assert property_report(system).to_dict() == reference.to_dict()
    with pytest.raises(KeyError, match="no property 'xii'; valid: kinetic_symmetry"):
        property_verdicts(system, ["xii"])


def test_ballbot_static_gain_matches_closed_form():
    # METHOD eq. 14: K = m_b g l / ((m_w + m_b) r^2 + I_w + m_b r l), robots/README.md parameters.
    m_w, I_w, r, m_b, l, g = 2.44, 0.0174, 0.1058, 51.66, 0.69, 9.81
    closed = m_b * g * l / ((m_w + m_b) * r**2 + I_w + m_b * r * l)
    assert closed == pytest.approx(79.58, abs=0.01)
    evidence = shapeplan.check(shapeplan.load("ballbot"))["viii"].evidence
    K = np.array(evidence["K_qs_to_qddx"])
    K0 = np.array(evidence["K0"])
    # Diagonal up to the sign convention of the axes; finite differences: 1e-7 relative.
    np.testing.assert_allclose(np.abs(np.diag(K)), closed, rtol=1e-7)
    assert np.abs(K - np.diag(np.diag(K))).max() < 1e-7 * closed
    np.testing.assert_allclose(np.abs(np.diag(K0)), 1 / closed, rtol=1e-7)
    assert 1 / closed == pytest.approx(0.01257, abs=1e-5)


def test_ballbot_coordinates_remove_input_coupling():
    system = shapeplan.load("ballbot")
    np.testing.assert_allclose(system.F, np.vstack([np.eye(2), np.zeros((2, 2))]), atol=1e-12)
    assert system.coordinates.external_names == ["ball_x", "ball_y"]
    assert system.coordinates.shape_names == ["lean_y", "lean_x"]
    # The output is the ball centre r*theta, not the motor angle: y = r (q_x + q_s) per axis.
    np.testing.assert_allclose(np.abs(system.C), 0.1058 * np.array([[1, 0, 1, 0], [0, 1, 0, 1]]), atol=1e-9)


def test_equilibrium_is_found_not_assumed(tmp_path):
    # Pole modelled hanging down at q = 0: upright is pole = ±π, and everything holds there.
    system = shapeplan.load(cartpole(tmp_path, com="-0.5"))
    report = shapeplan.check(system)
    assert abs(abs(report.origin["pole"]) - np.pi) < 1e-9
    assert report.holds, report.table()


def test_inclined_track_fails_iii_only(tmp_path):
    # A track rising along x: gravity depends on the external variable.
    report = shapeplan.check(shapeplan.load(cartpole(tmp_path, slide="1 0 0.3")))
    failing = [p.id for p in report.failing()]
    assert "iii" in failing
    assert "gravity acts on the external variable 'cart_x'" in report["iii"].reason


def test_vertical_hinge_fails_gravity_properties(tmp_path):
    # Pole turning about the vertical: gravity never acts on the shape variable.
    report = shapeplan.check(shapeplan.load(cartpole(tmp_path, hinge="0 0 1", com="0.5")))
    if report.shape:  # the inertia depends on the pole angle only through an offset COM
        assert not report["vii"].holds
        assert "gravity does not act on the shape variables" in report["vii"].reason
    else:
        assert not report.holds


def test_actuated_pole_fails_i(tmp_path):
    report = shapeplan.check(shapeplan.load("cartpole", actuated=["pole"]))
    assert not report["i"].holds
    assert "'pole'" in report["i"].reason or "(pole)" in report["i"].reason


def _erd(relpath: str) -> Path:
    path = ERD_ROBOTS / relpath
    assert path.is_file(), f"{relpath} is not in this example-robot-data"
    return path


def test_erd_double_pendulum_fails_with_reasons(tmp_path):
    free = _erd("double_pendulum_description/urdf/double_pendulum.urdf")
    with pytest.raises(ModelError, match=r"root link 'base_link' has mass.*\[ground\].*fixed joint from it to 'base_link'"):
        shapeplan.load(free)  # its root is a free body with nothing to roll on
    path = tmp_path / "double_pendulum.urdf"  # bolted to the world, as the file means it
    path.write_text(free.read_text().replace("<link", '<link name="world"/><joint name="bolt" type="fixed">'
                    '<parent link="world"/><child link="base_link"/></joint>\n  <link', 1))
    report = shapeplan.check(shapeplan.load(path))  # both efforts are 0: no input at all
    assert not report["i"].holds and not report["ii"].holds
    assert "0 inputs" in report["i"].reason
    acrobot = shapeplan.check(shapeplan.load(path, actuated=["joint2"]))
    assert not acrobot["iii"].holds  # gravity depends on the first (external) joint
    assert not acrobot["i"].holds  # the input acts on the shape variable
    assert all(p.reason for p in acrobot.failing())


def test_erd_fixed_base_arm_fails_with_reasons():
    report = shapeplan.check(shapeplan.load(_erd("ur_description/urdf/ur5_robot.urdf")))
    assert not report["i"].holds and not report["ii"].holds
    assert "6 inputs" in report["i"].reason
    assert all(p.reason for p in report.failing())


def test_every_erd_urdf_gets_a_verdict():
    assert ERD_URDFS, "example-robot-data's robots were not found"
    verdicts = {}
    for path in ERD_URDFS:
        try:
            verdicts[path.name] = int(not shapeplan.check(shapeplan.load(path)).holds)
        except ModelError as exc:
            assert path.name in str(exc)
            verdicts[path.name] = 2
    assert set(verdicts.values()) <= {1, 2}  # none of them is a balancing robot
    # the world-rooted ones are valid models; a free root with no ball or axle to stand on exits 2
    assert list(verdicts.values()).count(1) >= 10


def run_cli(*args):
    from conftest import run_cli as run

    return run(*args)  # in-process


def test_cli_check_ballbot_json():
    result = run_cli("check", "ballbot", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert set(data) == {"robot", "holds", "external", "shape", "properties", "model"}
    assert data["model"]["root"] == "world" and data["model"]["ground"] is None
    assert data["holds"] is True and data["external"] == ["ball_x", "ball_y"]
    assert [p["id"] for p in data["properties"]] == list(applicable_properties(shapeplan.load("ballbot")))
    for p in data["properties"]:
        assert set(p) == {"id", "holds", "evidence", "reason", "needed_by"} and "tolerance" in p["evidence"]


def test_cli_check_exit_1_for_valid_model_of_another_class():
    result = run_cli("check", str(_erd("ur_description/urdf/ur5_robot.urdf")))
    assert result.returncode == 1, result.stderr
    assert "FAILS" in result.stdout and "Traceback" not in result.stderr


def test_cli_robots_lists_bundled():
    result = run_cli("robots")
    assert result.returncode == 0
    assert result.stdout.split() == ["ballbot", "cartpole", "cartpole3d", "segway", "wheeled_pendulum"]


def test_cli_plan_json_and_refuses_overwrite(tmp_path):
    out = tmp_path / "plan.npz"
    result = run_cli("plan", "cartpole", "line", "--json", "--out", str(out))
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert set(data) == {"robot", "motion", "method", "success", "message", "duration_s", "rmse_m", "max_error_m",
                         "internal_rmse_m", "internal_max_error_m", "max_shape_rad", "max_torque", "torque_units",
                         "plan_time_s", "iterations"}
    assert data["message"].startswith("stable inversion converged") and data["torque_units"] == ["N"]
    assert data["rmse_m"] < 1e-5
    before = out.read_bytes()
    again = run_cli("plan", "cartpole", "line", "--out", str(out))
    assert again.returncode == 2 and "--force" in again.stderr
    assert out.read_bytes() == before


def test_cli_plan_refused_robot_exit_1():
    result = run_cli("plan", "cartpole", "line", "--actuated", "pole")
    assert result.returncode == 1
    assert "property (i)" in result.stderr and "Traceback" not in result.stderr


def test_cli_plan_bad_motion_exit_2():
    result = run_cli("plan", "ballbot", "spiral")
    assert result.returncode == 2
    assert "spiral" in result.stderr and "line" in result.stderr
