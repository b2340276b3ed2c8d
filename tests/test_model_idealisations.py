"""The study of the ballbot model's idealisations (benchmarks/model_idealisations.py), on the circle.

The fixtures must be the bundled robot changed only where they say; the judges must reproduce the
library's own integrator and plan judge where they should; the body-fixed torques must match their
closed form; then one measured effect, the lean order's on the circle, lies in a stated band, while
the exact plan stays exact within each model.
"""

from __future__ import annotations

import importlib.util
import tomllib
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import shapeplan
from shapeplan.planning.planner import InitialStateWarning
from shapeplan.planning.trajectories import paper_motion

REPO = Path(__file__).resolve().parents[1]
BUNDLED = REPO / "robots" / "ballbot" / "ballbot.urdf"
FIXTURES = Path(__file__).resolve().parent / "fixtures" / "idealisations"
#: The joints each fixture rebuilds, and the massless links between them; every other joint and
#: every link with an inertia must be the bundled file's.
LEAN_CHAIN = {"lean_y", "lean_x", "yaw"}
LEAN_LINKS = {"lean_y_link", "lean_x_link", "yaw_link"}


@pytest.fixture(scope="module")
def study():
    spec = importlib.util.spec_from_file_location("model_idealisations", REPO / "benchmarks" / "model_idealisations.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def judges(study):
    return study.judges(shapeplan.load("ballbot"))


@pytest.fixture(scope="module")
def circle(judges):
    """The circle's exact plans on the bundled model and on the other lean order."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)  # the circle starts moving
        return {key: shapeplan.plan(judges[key].system, paper_motion("circle")) for key in ("bundled", "lean_xy")}


def _parts(path: Path) -> tuple[dict, dict]:
    """Links (name -> inertial as text) and joints (name -> element) of a URDF."""
    root = ET.parse(path).getroot()
    links = {link.get("name"): ET.tostring(link.find("inertial")) if link.find("inertial") is not None else None
             for link in root.iter("link")}
    return links, {joint.get("name"): joint for joint in root.iter("joint")}


def _same(a: ET.Element, b: ET.Element) -> bool:
    return ET.tostring(a) == ET.tostring(b)


#: Each fixture's lean chain: joint -> (parent link, child link).
CHAINS = {
    "ballbot_lean_xy": {"lean_x": ("ball_center", "lean_x_link"), "lean_y": ("lean_x_link", "body")},
    "ballbot_free_yaw": {"yaw": ("ball_center", "yaw_link"), "lean_y": ("yaw_link", "lean_y_link"),
                         "lean_x": ("lean_y_link", "body")},
}


@pytest.mark.parametrize("name", sorted(CHAINS))
def test_a_fixture_is_the_bundled_robot_but_its_lean_chain(name):
    links, joints = _parts(BUNDLED)
    variant_links, variant_joints = _parts(FIXTURES / f"{name}.urdf")
    assert {k: v for k, v in variant_links.items() if k not in LEAN_LINKS} == \
        {k: v for k, v in links.items() if k not in LEAN_LINKS}  # every other link, its inertia unchanged
    assert all(variant_links[k] is None for k in LEAN_LINKS & set(variant_links))
    for joint in set(joints) - LEAN_CHAIN:
        assert _same(variant_joints[joint], joints[joint]), joint
    for joint in ("lean_y", "lean_x"):  # the same axis and limits, wherever they sit in the tree
        for tag in ("axis", "limit", "origin"):
            assert _same(variant_joints[joint].find(tag), joints[joint].find(tag)), (joint, tag)
    chain = {joint: (variant_joints[joint].find("parent").get("link"), variant_joints[joint].find("child").get("link"))
             for joint in LEAN_CHAIN & set(variant_joints)}
    assert chain == CHAINS[name]
    if "yaw" in chain:
        assert variant_joints["yaw"].find("axis").get("xyz") == "0 0 1"
    bundled_motors = tomllib.loads((BUNDLED.with_suffix(".shapeplan.toml")).read_text())
    variant_motors = tomllib.loads((FIXTURES / f"{name}.shapeplan.toml").read_text())
    assert variant_motors == bundled_motors


def test_the_fixtures_turn_the_body_in_their_orders(study, judges):
    a, b = 0.3, -0.2  # lean_y, lean_x [rad]
    Ry, Rx = pin.utils.rotate("y", a), pin.utils.rotate("x", b)
    q = np.array([0.4, -0.1, a, b])  # the bundled model's coordinates: (q_x, lean_y, lean_x)
    expected = {"bundled": Ry @ Rx, "lean_xy": Rx @ Ry, "free_yaw": Ry @ Rx}
    for key, R in expected.items():
        judge = judges[key]
        np.testing.assert_allclose(study.body_rotation(judge.system, judge.into @ q), R, atol=1e-14)
    yaw = judges["free_yaw"]
    q_yaw = yaw.into @ q
    q_yaw[yaw.extra[0]] = 0.5
    np.testing.assert_allclose(study.body_rotation(yaw.system, q_yaw), pin.utils.rotate("z", 0.5) @ Ry @ Rx, atol=1e-14)


def test_the_free_yaw_held_still_is_the_bundled_model(judges):
    bundled, yaw = judges["bundled"], judges["free_yaw"]
    rng = np.random.default_rng(0)
    q, dq, ddq = rng.uniform(-0.2, 0.2, (3, 8, 4))
    forces = yaw.system.inverse_dynamics(q @ yaw.into.T, dq @ yaw.into.T, ddq @ yaw.into.T)
    np.testing.assert_allclose(forces @ yaw.back.T, bundled.system.inverse_dynamics(q, dq, ddq), atol=1e-11)


def test_body_fixed_torques_are_the_sidecars_upright_and_their_closed_form_leaning(study, judges):
    for key in ("body_fixed", "free_yaw_body_fixed"):
        judge = judges[key]
        np.testing.assert_allclose(judge.actuation(np.zeros(judge.system.n)), judge.system.F, atol=1e-15)
    a, b = 0.05, 0.04
    # motor_x about the body's y axis Ry(a) Rx(b) e_y, motor_y about its x axis Ry(a) e_x: on the lean
    # joints (axes e_y, Ry(a) e_x) they give (-cos b tau_x, -tau_y), on the ball's rolling axes (e_y, e_x)
    # (cos b tau_x, sin a sin b tau_x + cos a tau_y); q_x = ball angle - lean, q_s = lean sums the two
    expected = np.array([[np.cos(b), 0.0], [np.sin(a) * np.sin(b), np.cos(a)], [0.0, 0.0],
                         [np.sin(a) * np.sin(b), np.cos(a) - 1.0]])
    np.testing.assert_allclose(judges["body_fixed"].actuation(np.array([0.7, -0.3, a, b])), expected, atol=1e-15)


def test_the_judges_reproduce_the_librarys_integrator_and_plan_judge(study, judges, circle):
    plan = circle["bundled"]
    q, dq, tau = plan.q[50], plan.dq[50], plan.tau[50]
    for key in ("bundled", "lean_xy", "free_yaw"):  # Plant.step against the study's Runge-Kutta step
        judge = judges[key]
        state = judge.into @ q, judge.into @ dq
        by_plant = judge.step(*state, tau, 0.002)
        by_study = study.rk4(judge.acceleration, *state, np.broadcast_to(tau, (3, 2)), 0.002)
        np.testing.assert_allclose(np.concatenate(by_plant), np.concatenate(by_study), rtol=0, atol=1e-13)
    # the lean-following judge through the planning model is the planner's own physical error
    assert study.lean_following(judges["bundled"], plan) == pytest.approx(plan.max_error_m, rel=1e-6, abs=1e-13)
    assert study.lean_following(judges["free_yaw"], plan) is None  # a free yaw is not planned


@pytest.mark.parametrize("key", ["bundled", "lean_xy"])
def test_the_exact_plan_is_exact_within_each_lean_order(circle, key):
    assert circle[key].max_error_m < 1e-9


def test_the_lean_order_moves_the_circle_by_a_millimetre_a_lap(study, judges, circle):
    plan, other = circle["bundled"], circle["lean_xy"]
    # the same lean angles in the other order tilt the body as far but a little askew (third order in
    # the 1.3 deg lean): the output acceleration errs by up to 2e-5 m/s^2 (1e-4 of the centripetal),
    # and integrated from the exact start the ball drifts 1.0 mm over the lap (model_idealisations.md)
    assert 5e-4 < study.lean_following(judges["lean_xy"], plan) < 2e-3
    # open loop the difference grows at the pendulum's rate: 0.1 mm within 1 s, far above the
    # integrator's own 1e-11 m on the planning model
    windows = {key: study.open_loop(judges[key], plan, paper_motion("circle"), horizons=(1.0,))[1.0]
               for key in ("bundled", "lean_xy")}
    assert windows["bundled"] < 1e-9
    assert 5e-5 < windows["lean_xy"] < 5e-4
    # planned on each order, the exact plans tilt the body alike: the order is a choice of coordinates
    difference = study.plan_difference(judges["bundled"].system, plan, judges["lean_xy"], other)
    assert difference["tilt_rad"] < 2e-6 and difference["torque_Nm"] < 1e-5
    assert 1e-6 < difference["lean_rad"] < 1e-5  # the same tilt, other angles: third order in the lean


def test_the_no_yaw_constraint_holds_little_and_a_free_yaw_turns_by_the_cones_solid_angle(study, judges, circle):
    plan = circle["bundled"]
    # holding the yaw at 0 along the circle takes 3e-5 N m, with either torque axes (motors: 1.15 N m)
    for key in ("free_yaw", "free_yaw_body_fixed"):
        assert np.abs(study.yaw_drive_torque(judges[key], plan)).max() < 1e-4
    # free, with body-fixed axes (no torque about the body's own axis), the body's axis sweeps a cone of
    # half-angle L once a lap and its yaw turns by the cone's solid angle, 2 pi (1 - cos L), a lap
    run = study.closed_loop(judges["free_yaw_body_fixed"], judges["bundled"].system, plan, paper_motion("circle"),
                            study.design_controllers(judges["bundled"].system), laps=1)
    cone = 2 * np.pi * (1 - np.cos(plan.max_shape_rad))
    assert run["fell_at"] is None
    assert abs(run["yaw"][-1]) == pytest.approx(cone, rel=1e-3)  # measured: 2e-5
