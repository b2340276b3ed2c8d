"""Locking joints (--lock, [lock], load(lock=...)) and couplings that follow several joints.

Locked models are compared with the same robot written with those joints ``fixed`` (M, h, G
to 1e-12); the relative-wheel two-wheeler with ``follows = { base_x = 12.5, lean = -1.0 }``
is compared with the bundled wheeled_pendulum, and the one-leader trap is shown to pass every
property with a wrong K0.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import shapeplan
from shapeplan.model.description import read_description
from shapeplan.errors import InputError, SpecError
from shapeplan.model.locking import parse_lock_options, reduce_couplings, resolve_locks
from shapeplan.model.spec import Coupling, Spec, resolve_couplings
from test_conventions import run_cli
from test_conventions import same_dynamics as max_dynamics_difference

REPO = Path(__file__).resolve().parents[1]
FIXTURES = REPO / "tests" / "fixtures" / "conventions"
TWO_WHEELER = FIXTURES / "gazebo_two_wheeler.urdf"
TOL = 1e-12


def copy_two_wheeler(tmp_path: Path, text: str | None = None, sidecar: str | None = None) -> Path:
    urdf = tmp_path / "gazebo_two_wheeler.urdf"
    urdf.write_text(text if text is not None else TWO_WHEELER.read_text())
    toml = (FIXTURES / "gazebo_two_wheeler.shapeplan.toml").read_text()
    (tmp_path / "gazebo_two_wheeler.shapeplan.toml").write_text(toml + (sidecar or ""))
    return urdf


# --lock parsing -----------------------------------------------------------------------------


def test_parse_lock_options():
    assert parse_lock_options(["JRA*,JLA*", "turret_pan=0.3", " tilt = -1e-2 "]) == {
        "JRA*": 0.0, "JLA*": 0.0, "turret_pan": 0.3, "tilt": -0.01}
    assert parse_lock_options(["a=1", "a=2"]) == {"a": 2.0}  # the later entry wins
    assert parse_lock_options([]) == {}


@pytest.mark.parametrize("entry, said", [
    ("turret=abc", "value 'abc' is not a finite number"),
    ("turret=nan", "value 'nan' is not a finite number"),
    ("turret=", "value '' is not a finite number"),
    ("a,,b", "has an empty item"),
    ("=0.3", "has no joint pattern before '='"),
])
def test_parse_lock_options_bad(entry, said):
    with pytest.raises(InputError, match=said) as info:
        parse_lock_options([entry])
    assert info.value.option == "--lock"


# resolve_locks ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def two_wheeler():
    return read_description(TWO_WHEELER)


def test_resolve_patterns(two_wheeler):
    assert resolve_locks(two_wheeler, {"arm_*": 0.0}) == {"arm_shoulder": 0.0, "arm_elbow": 0.0}
    # An exact name beats a wildcard, whatever the order.
    assert resolve_locks(two_wheeler, {"arm_elbow": 0.5, "arm_*": 0.1}) == {"arm_shoulder": 0.1, "arm_elbow": 0.5}


def test_resolve_pattern_matching_nothing_names_it(two_wheeler):
    with pytest.raises(InputError, match=r"lock 'JRA\*' matches no joint of robot 'gazebo_two_wheeler'; "
                                         r"movable joints: base_x, lean, wheel_joint, arm_shoulder, arm_elbow"):
        resolve_locks(two_wheeler, {"JRA*": 0.0}, option="lock")


def test_resolve_fixed_joint_cannot_be_locked():
    d = read_description(FIXTURES / "pybullet_cartpole.urdf")
    with pytest.raises(InputError, match=r"'imu\*' matches only joints that cannot be locked: 'imu_joint' \(fixed\)"):
        resolve_locks(d, {"imu*": 0.0})


def test_resolve_value_outside_limits(two_wheeler):
    with pytest.raises(InputError, match=r"value 3\.5 rad for joint 'arm_shoulder' is outside its limits \[-3, 3\] rad"):
        resolve_locks(two_wheeler, {"arm_shoulder": 3.5})


@pytest.mark.parametrize("value", [float("nan"), float("inf"), True, "0.3"])
def test_resolve_value_not_a_number(two_wheeler, value):
    with pytest.raises(InputError, match=r"'arm_elbow': value .* is not a finite number"):
        resolve_locks(two_wheeler, {"arm_elbow": value})


def test_resolve_disagreeing_wildcards(two_wheeler):
    with pytest.raises(InputError, match=r"patterns 'arm_\*' and '\*_elbow' both lock joint 'arm_elbow', at 0 and 0\.2"):
        resolve_locks(two_wheeler, {"arm_*": 0.0, "*_elbow": 0.2})


def test_resolve_locking_all_leaders_locks_the_follower(two_wheeler):
    couplings = {"wheel_joint": ({"base_x": 12.5, "lean": -1.0}, 0.25)}
    locked = resolve_locks(two_wheeler, {"base_x": 0.1, "lean": 0.2}, couplings=couplings)
    assert locked == {"base_x": 0.1, "lean": 0.2, "wheel_joint": pytest.approx(12.5 * 0.1 - 0.2 + 0.25, abs=1e-15)}


def test_resolve_locking_a_follower_of_a_free_joint_is_refused(two_wheeler):
    couplings = {"wheel_joint": ({"base_x": 12.5, "lean": -1.0}, 0.0)}
    with pytest.raises(InputError, match=r"joint 'wheel_joint' follows 'base_x', 'lean' .* and base_x is not locked; "
                                         r"lock the joint\(s\) it follows instead"):
        resolve_locks(two_wheeler, {"wheel_joint": 0.0, "lean": 0.0}, couplings=couplings)


def test_resolve_follower_given_a_contradicting_exact_value(two_wheeler):
    couplings = {"wheel_joint": ({"lean": 2.0}, 0.0)}
    with pytest.raises(InputError, match=r"joint 'wheel_joint' follows 'lean', which are locked, so it is held at 0\.6, not 1"):
        resolve_locks(two_wheeler, {"lean": 0.3, "wheel_joint": 1.0}, couplings=couplings)


def test_reduce_couplings_moves_locked_leaders_into_the_offset():
    couplings = {"w": ({"x": 12.5, "lean": -1.0}, 0.5), "v": ({"x": 2.0}, 0.0)}
    assert reduce_couplings(couplings, {"lean": 0.2}) == {"w": ({"x": 12.5}, 0.5 - 0.2), "v": ({"x": 2.0}, 0.0)}


# load(lock=...) and the sidecar's [lock] ------------------------------------------------------


def test_locked_arm_equals_the_arm_written_fixed(tmp_path):
    locked = shapeplan.load(TWO_WHEELER, lock={"arm_*": 0.0})
    text = TWO_WHEELER.read_text()
    for name in ("arm_shoulder", "arm_elbow"):
        text = text.replace(f'<joint name="{name}" type="revolute">', f'<joint name="{name}" type="fixed">')
    fixed = shapeplan.load(copy_two_wheeler(tmp_path, text))
    assert locked.coordinates.independent == fixed.coordinates.independent == ("base_x", "lean")
    assert max_dynamics_difference(locked, fixed) < TOL
    assert locked.model_info.locked == {"arm_shoulder": 0.0, "arm_elbow": 0.0}
    assert locked.model_info.warnings == (
        "<transmission> of joint 'arm_shoulder' dropped: the joint is locked",
        "<transmission> of joint 'arm_elbow' dropped: the joint is locked",
    )
    assert shapeplan.check(locked).holds


def test_lock_at_a_pose_moves_the_mass(tmp_path):
    # The elbow held at 0.4 rad is the same arm written fixed with rpy="0 0.4 0".
    locked = shapeplan.load(TWO_WHEELER, lock={"arm_shoulder": 0.0, "arm_elbow": 0.4})
    text = TWO_WHEELER.read_text().replace('<joint name="arm_shoulder" type="revolute">',
                                           '<joint name="arm_shoulder" type="fixed">')
    text = text.replace('<joint name="arm_elbow" type="revolute">', '<joint name="arm_elbow" type="fixed">')
    text = text.replace('<origin xyz="0 0 -0.2"/>', '<origin xyz="0 0 -0.2" rpy="0 0.4 0"/>')
    fixed = shapeplan.load(copy_two_wheeler(tmp_path, text))
    assert max_dynamics_difference(locked, fixed) < TOL


def test_property_ii_names_the_joints_that_could_be_locked():
    report = shapeplan.check(shapeplan.load(TWO_WHEELER))
    ii = report["ii"]
    assert not ii.holds
    assert ii.reason.endswith("2 shape variables too many: lock the joints that are not part of the balancing "
                              "problem (--lock PATTERN[=VALUE] or the sidecar's [lock]); joints that could be "
                              "locked: lean, arm_shoulder, arm_elbow")


def test_sidecar_lock_table_and_override(tmp_path):
    urdf = copy_two_wheeler(tmp_path, sidecar='\n[lock]\n"arm_*" = 0.0\narm_elbow = 0.4\n')
    s = shapeplan.load(urdf)
    assert s.model_info.locked == {"arm_shoulder": 0.0, "arm_elbow": 0.4}
    s = shapeplan.load(urdf, lock={"arm_elbow": -0.4})  # the caller's entry replaces the sidecar's
    assert s.model_info.locked == {"arm_shoulder": 0.0, "arm_elbow": -0.4}


@pytest.mark.parametrize("table, said", [
    ('"arm_*" = "zero"', r"\[lock\]: value of 'arm_\*' \(the joint position in rad or m\) must be a number, got 'zero'"),
    ('"arm_*" = true', r"\[lock\]: value of 'arm_\*' .* must be a number, got True"),
    ('"JRA*" = 0.0', r"\[lock\] 'JRA\*' matches no joint of robot 'gazebo_two_wheeler'; movable joints: base_x"),
])
def test_sidecar_lock_table_bad(tmp_path, table, said):
    urdf = copy_two_wheeler(tmp_path, sidecar=f"\n[lock]\n{table}\n")
    with pytest.raises(SpecError, match=r"gazebo_two_wheeler\.shapeplan\.toml:\d+: " + said):
        shapeplan.load(urdf)


def test_actuating_a_locked_joint_is_an_error():
    with pytest.raises(shapeplan.ActuationError, match=r"names joint 'arm_elbow', which is locked"):
        shapeplan.load(TWO_WHEELER, lock={"arm_*": 0.0}, actuated=["wheel_joint", "arm_elbow"])


def test_actuator_on_a_locked_joint_is_dropped(tmp_path):
    urdf = copy_two_wheeler(tmp_path, sidecar='\n[[actuator]]\nname = "arm"\njoints = { arm_elbow = 1.0 }\n'
                                              '\n[[actuator]]\nname = "drive"\njoints = { wheel_joint = 1.0, arm_shoulder = 0.5 }\n')
    s = shapeplan.load(urdf, lock={"arm_*": 0.0})
    assert s.coordinates.actuators == ("drive", "wheel_joint")  # sidecar actuators, then transmissions
    assert s.model_info.warnings[-2:] == ("actuator 'arm' dropped: it acts only on locked joint(s) arm_elbow",
                                          "actuator 'drive': its terms on locked joint(s) arm_shoulder dropped")


# CLI ------------------------------------------------------------------------------------------


def test_cli_lock():
    result = run_cli("check", str(TWO_WHEELER), "--lock", "arm_shoulder,arm_elbow", "--json")
    assert result.returncode == 0, result.stderr
    assert result.stderr.count("shapeplan: warning: <transmission> of joint") == 2


def test_cli_lock_matching_nothing_exits_2():
    result = run_cli("check", str(TWO_WHEELER), "--lock", "arm_*", "--lock", "turret_pan=0.3")
    assert result.returncode == 2
    assert "lock 'turret_pan' matches no joint" in result.stderr and "movable joints: base_x" in result.stderr
    assert "Traceback" not in result.stderr


def test_cli_lock_bad_value_exits_2():
    result = run_cli("plan", str(TWO_WHEELER), "line", "--lock", "arm_*=straight")
    assert result.returncode == 2
    assert "--lock 'arm_*=straight': value 'straight' is not a finite number" in result.stderr


def test_cli_without_lock_fails_ii_with_the_hint():
    result = run_cli("check", str(TWO_WHEELER))
    assert result.returncode == 1
    report = json.loads(run_cli("check", str(TWO_WHEELER), "--json").stdout)
    (ii,) = [p for p in report["properties"] if p["id"] == "ii"]
    assert ii["reason"].endswith("joints that could be locked: lean, arm_shoulder, arm_elbow")


# several-leader couplings -----------------------------------------------------------------------


def test_relative_wheel_equals_bundled_wheeled_pendulum():
    right = shapeplan.load(FIXTURES / "wheel_on_body.urdf")
    bundled = shapeplan.load("wheeled_pendulum")
    assert right.coordinates.independent == bundled.coordinates.independent == ("base_x", "lean")
    assert max_dynamics_difference(right, bundled) < TOL


def test_one_leader_trap_passes_every_property_with_a_wrong_K0():
    bundled = shapeplan.check(shapeplan.load("wheeled_pendulum"))
    right = shapeplan.check(shapeplan.load(FIXTURES / "wheel_on_body.urdf"))
    trap = shapeplan.check(shapeplan.load(FIXTURES / "wheel_on_body.urdf",
                                          spec=FIXTURES / "wheel_on_body_trap.shapeplan.toml"))
    assert bundled.holds and right.holds and trap.holds
    K0 = {name: r["viii"].evidence["K0"][0][0] for name, r in
          (("bundled", bundled), ("right", right), ("trap", trap))}
    assert abs(K0["right"] - K0["bundled"]) < 1e-12
    # Closed form of the error is not needed: the trap is off by more than 20 %.
    assert abs(K0["trap"] - K0["bundled"]) / K0["bundled"] > 0.2
    assert K0["bundled"] == pytest.approx(0.0108733, abs=1e-7)
    assert K0["trap"] == pytest.approx(0.0083362, abs=1e-7)


def test_resolve_several_leaders_through_a_chain(tmp_path):
    d = read_description(FIXTURES / "wheel_on_body.urdf")
    spec = Spec(couplings=(Coupling("wheel", {"base_x": 12.5, "lean": -1.0}, offset=0.1),))
    assert resolve_couplings(d, spec) == {"wheel": ({"base_x": 12.5, "lean": -1.0}, 0.1)}
    # lean itself following base_x (a made-up chain): wheel = 12.5 x - (2 x + 0.3) + 0.1.
    spec = Spec(couplings=(Coupling("wheel", {"base_x": 12.5, "lean": -1.0}, offset=0.1),
                           Coupling("lean", "base_x", 2.0, 0.3)))
    wheel = resolve_couplings(d, spec)["wheel"]
    assert wheel[0] == {"base_x": pytest.approx(10.5)} and wheel[1] == pytest.approx(-0.2)


def test_several_leaders_cycle_is_named():
    d = read_description(FIXTURES / "wheel_on_body.urdf")
    spec = Spec(couplings=(Coupling("wheel", {"base_x": 12.5, "lean": -1.0}), Coupling("lean", "wheel")))
    with pytest.raises(SpecError, match=r"couplings form a cycle: wheel -> lean -> wheel"):
        resolve_couplings(d, spec)


@pytest.mark.parametrize("follows, said", [
    ("{ base_x = 12.5, tilt = -1.0 }", r"follows joint 'tilt', which is not in wheel_on_body\.urdf; 1-DoF joints are: base_x, lean, wheel"),
    ('{ base_x = 12.5, lean = "minus one" }', r"coefficient of joint 'lean' in 'follows' must be a number, got 'minus one'"),
    ("{ base_x = 12.5, wheel = 1.0 }", r"joint 'wheel' follows itself"),
    ("{ base_x = 0.0 }", r"all coefficients in 'follows' are 0"),
    ("{}", r"'follows' is an empty table"),
    ("12.5", r"'follows' must be a joint name or a table \{ joint = coefficient \}, got 12\.5"),
])
def test_follows_table_bad(tmp_path, follows, said):
    urdf = tmp_path / "wheel_on_body.urdf"
    urdf.write_text((FIXTURES / "wheel_on_body.urdf").read_text())
    (tmp_path / "wheel_on_body.shapeplan.toml").write_text(f'[[coupling]]\njoint = "wheel"\nfollows = {follows}\n')
    result = run_cli("check", str(urdf))
    assert result.returncode == 2, result.stderr
    assert "wheel_on_body.shapeplan.toml:1: coupling #1 (joint 'wheel')" in result.stderr
    assert re.search(said, result.stderr), result.stderr


def test_follows_table_with_multiplier_is_refused(tmp_path):
    urdf = tmp_path / "wheel_on_body.urdf"
    urdf.write_text((FIXTURES / "wheel_on_body.urdf").read_text())
    (tmp_path / "wheel_on_body.shapeplan.toml").write_text(
        '[[coupling]]\njoint = "wheel"\nfollows = { base_x = 12.5 }\nmultiplier = 2.0\n')
    with pytest.raises(SpecError, match=r"'multiplier' does not go with a table 'follows'"):
        shapeplan.load(urdf)


def test_cli_plan_with_locked_arm():
    result = run_cli("plan", str(TWO_WHEELER), "line", "--param", "goal=1,0", "--param", "duration=5",
                     "--lock", "arm_*", "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["success"] and summary["rmse_m"] < 1e-6
    assert result.stderr.count("shapeplan: warning: ") == 2


def test_continuous_joint_locked_at_an_angle_moves_the_centre_of_mass():
    # The pybullet cart-pole's pole (continuous, nq = 2) held at 0.3 rad: closed-form COM.
    import numpy as np
    import pinocchio as pin

    from shapeplan.model.locking import lock_model

    d = read_description(FIXTURES / "pybullet_cartpole.urdf")
    model = lock_model(pin.buildModelFromXML(d.xml), resolve_locks(d, {"cart_to_pole": 0.3}))
    assert list(model.names) == ["universe", "slider_to_cart"]
    com = pin.centerOfMass(model, model.createData(), pin.neutral(model))
    expected = (1.0 * np.array([0.0, 0.0, 0.05])
                + 0.1 * np.array([0.5 * np.sin(0.3), 0.0, 0.10 + 0.5 * np.cos(0.3)])) / 1.1
    np.testing.assert_allclose(com, expected, atol=1e-14)


def test_cli_sidecar_lock_not_a_number_exits_2(tmp_path):
    urdf = copy_two_wheeler(tmp_path, sidecar='\n[lock]\n"arm_*" = "level"\n')
    result = run_cli("check", str(urdf))
    assert result.returncode == 2, result.stderr
    assert "gazebo_two_wheeler.shapeplan.toml:8: [lock]: value of 'arm_*'" in result.stderr
    assert "must be a number, got 'level'" in result.stderr and "Traceback" not in result.stderr


def test_locking_every_shape_joint_gives_a_verdict_not_a_crash():
    # one coordinate left: Pinocchio returns (6,) frame Jacobians for nv = 1
    result = run_cli("check", "cartpole", "--lock", "pole", "--json")
    assert result.returncode == 1, result.stderr
    report = json.loads(result.stdout)
    ii = next(p for p in report["properties"] if p["id"] == "ii")
    assert not ii["holds"]
    assert "1 coordinate with 1 input:" in ii["reason"]
    assert report["model"]["locked"] == {"pole": 0.0}
