"""Rolling resistance in the System: a torque μ m g against the rolling, planned for, simulated, and agreed with MuJoCo.

The law (:mod:`shapeplan.model.rolling_resistance`) is checked against the torque on the ball or
wheel computed from Pinocchio's own Jacobians; a plan with it is exact within its model and pays
the resistance in its feed-forward; the plant and the controller's observer have the same law, so
the integral action has nothing left to absorb, on the project's plant and on MuJoCo's contact.
"""

from __future__ import annotations

import importlib.util
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import shapeplan
from shapeplan.cli import main
from shapeplan.errors import InputError
from shapeplan.loop.controller import Controller
from shapeplan.loop.plant import Plant
from shapeplan.loop.simulation import simulate
from shapeplan.model.rolling_resistance import SPEED_SCALE
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.planning.saved_plans import check_saved_plan
from shapeplan.planning.trajectories import paper_motion

PUBLISHED = Path(__file__).resolve().parent / "fixtures" / "published"
#: MuJoCo's default rolling friction [m], the coefficient used throughout.
MU = 1e-4
#: Robots that roll: load target, options, the link that rolls, its radius [m].
ROLLING = {
    "ballbot": ("ballbot", {}, "ball", 0.1058),
    "wheeled_pendulum": ("wheeled_pendulum", {}, "wheel", 0.08),
    "ballbot_pybullet": (str(PUBLISHED / "ballbot_pybullet.urdf"), {"actuated": ["ball_joint"]}, "ball", 0.1058),
}
needs_mujoco = pytest.mark.skipif(importlib.util.find_spec("mujoco") is None,
                                  reason="mujoco is not installed (pip install 'shapeplan[mujoco]')")


@lru_cache(maxsize=None)
def system(name, mu=0.0):
    target, options, _, _ = ROLLING[name]
    return shapeplan.load(target, rolling_resistance=mu, **options)


@lru_cache(maxsize=None)
def planned(name, motion, mu=0.0):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        return plan(system(name, mu), paper_motion(motion), motion=motion)


def test_without_a_coefficient_the_model_is_unchanged():
    s = shapeplan.load("ballbot")
    assert s.rolling_resistance == 0.0 and s.resistance is None
    assert s.with_rolling_resistance(0.0).resistance is None
    np.testing.assert_array_equal(s.resistance_force(np.ones((2, s.n))), np.zeros((2, s.n)))
    # a System loaded with rolling_resistance=0 plans bit for bit as one loaded without it
    a = planned("ballbot", "circle")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        b = plan(shapeplan.load("ballbot", rolling_resistance=0.0), paper_motion("circle"), motion="circle")
    np.testing.assert_array_equal(a.tau, b.tau)
    np.testing.assert_array_equal(a.q_s, b.q_s)
    assert "rolling_resistance" not in a.extra["system"]


@pytest.mark.parametrize("name", ROLLING)
def test_the_law_is_a_torque_mu_m_g_against_the_rolling(name):
    """The generalized force equals ``J_ωᵀ τ`` of the torque ``−μ N ω_t / |ω_t|`` (regularised) on the
    rolling link, from Pinocchio's Jacobian of that link, at random velocities."""
    s = system(name, MU)
    _, _, link, radius = ROLLING[name]
    law = s.resistance
    assert law.radius == pytest.approx(radius, rel=1e-12)
    assert law.normal_force == pytest.approx(pin.computeTotalMass(s.model) * 9.81, rel=1e-12)
    model, data = s.model, s.model.createData()
    q_full = s.configuration(np.zeros(s.n))
    pin.computeJointJacobians(model, data, q_full)
    J_w = pin.getFrameJacobian(model, data, model.getFrameId(link, pin.FrameType.BODY),
                               pin.LOCAL_WORLD_ALIGNED)[3:] @ s.P
    rng = np.random.default_rng(7)
    for dq in (*rng.uniform(-1.0, 1.0, (3, s.n)), 1e-4 * rng.uniform(-1.0, 1.0, s.n)):  # rolling, and near rest
        w = J_w @ dq
        w_t = w - np.array([0.0, 0.0, w[2]])  # the rolling: the part in the ground plane
        torque = -MU * law.normal_force * w_t / np.sqrt(w_t @ w_t + (SPEED_SCALE / radius) ** 2)
        np.testing.assert_allclose(s.resistance_force(dq)[0], J_w.T @ torque, rtol=0, atol=1e-12)
    # rolling at 1 m/s, the torque is μ m g times 1 / sqrt(1 + v_ε²) (0.99875)
    fast = np.linalg.lstsq(s.C, np.r_[1.0, np.zeros(s.C.shape[0] - 1)], rcond=None)[0]
    assert np.linalg.norm(law.force(s.C @ fast)) * radius == pytest.approx(
        MU * law.normal_force / np.sqrt(1.0 + SPEED_SCALE**2), rel=1e-12)


@pytest.mark.parametrize("motion", ["circle", "line"])
def test_a_plan_with_resistance_is_exact_within_its_model(motion):
    """Judged on the dynamics with the resistance, and tracked on the plant with it as closely as without."""
    with_, without = planned("ballbot", motion, MU), planned("ballbot", motion)
    assert with_.success and with_.max_error_m <= 1e-9, with_.message
    assert with_.extra["system"]["rolling_resistance"] == MU
    tails = [simulate(system("ballbot", mu), p, duration=6.0 if motion == "circle" else None).tail_max_error_m
             for mu, p in ((MU, with_), (0.0, without))]
    # measured: circle 7.5 µm with (7.4 µm without, 6 s), line 0.16 µm (0.16 µm)
    tolerance = {"circle": 2e-5, "line": 1e-6}[motion]
    assert tails[0] <= tolerance and tails[1] <= tolerance, tails


def test_the_feed_forward_pays_mu_m_g_against_the_motion():
    """On the circle the plan's inputs differ from the free-rolling plan's by the torque μ m g (its 0.9969 at
    0.63 m/s), turned with the velocity: ``Δτ = −C_xᵀ f(ẏ)`` to 0.3 % of μ m g (measured 0.1 %)."""
    s = system("ballbot", MU)
    with_, without = planned("ballbot", "circle", MU), planned("ballbot", "circle")
    expected = -(s.resistance.force(with_.dy_desired) @ s.C_x)
    scale = MU * s.resistance.normal_force
    np.testing.assert_allclose(np.linalg.norm(expected, axis=1), scale, rtol=4e-3)
    np.testing.assert_allclose(with_.tau - without.tau, expected, rtol=0, atol=3e-3 * scale)
    assert np.abs(with_.q_s - without.q_s).max() > 1e-4  # the body leans against it too


def test_the_plant_integrates_the_systems_forward_dynamics():
    """One step of the plant (its geared model, the resistance at each stage) against RK4 written here on
    ``System.forward_dynamics``; its acceleration is the System's."""
    s = system("ballbot", MU)
    plant = Plant(s)
    rng = np.random.default_rng(3)
    q, dq, tau = rng.uniform(-0.1, 0.1, s.n), rng.uniform(-0.5, 0.5, s.n), rng.uniform(-1.0, 1.0, s.m)
    np.testing.assert_allclose(plant.acceleration(q, dq, tau), s.forward_dynamics(q, dq, tau)[0], rtol=0, atol=1e-12)
    h = 0.002

    def f(x):
        return np.r_[x[s.n:], s.forward_dynamics(x[: s.n], x[s.n:], tau)[0]]

    x = np.r_[q, dq]
    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    expected = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(np.r_[plant.step(q, dq, tau, h)], expected, rtol=0, atol=1e-12)
    free = plant.step(q, dq, tau, h)[1] - Plant(system("ballbot")).step(q, dq, tau, h)[1]
    assert np.abs(free).max() > 1e-5  # the resistance did change the step


def _integral_torque(controller_system, plant_system, planned_motion, seconds=3.0, dt=0.002) -> np.ndarray:
    """The integral action's torque (norm over the inputs) [N m] at every period of a loop written here."""
    controller = Controller(controller_system, planned_motion, control_period=dt)
    plant = Plant(plant_system)
    q, dq, t = planned_motion.q[0].copy(), planned_motion.dq[0].copy(), float(planned_motion.t[0])
    out = []
    for _ in range(round(seconds / dt)):
        tau = controller.step_coordinates(t, q, dq)
        out.append(np.linalg.norm(controller.integral_action[0]))
        q, dq = plant.step(q, dq, tau, dt)
        t += dt
    return np.array(out)


def test_the_observer_absorbs_what_the_model_lacks_and_nothing_it_has():
    """On a resisting plant the free-rolling controller's integral action is the resistance (μ m g, to 15 %:
    measured 0.054 N m against 0.053); the controller whose model has it needs none (measured 1e-9 N m)."""
    resisting = system("ballbot", MU)
    scale = MU * resisting.resistance.normal_force
    lacking = _integral_torque(system("ballbot"), resisting, planned("ballbot", "circle"))
    having = _integral_torque(resisting, resisting, planned("ballbot", "circle", MU))
    assert abs(lacking[-250:].mean() - scale) <= 0.15 * scale, (lacking[-250:].mean(), scale)
    assert having.max() <= 1e-6, having.max()  # [N m]: a thousandth of a mN m


def test_bad_coefficients_are_refused():
    for value in (-1e-4, float("nan"), float("inf"), True, "1e-4x"):
        with pytest.raises(InputError, match="rolling_resistance must be a finite number >= 0"):
            shapeplan.load("ballbot", rolling_resistance=value)
    with pytest.raises(InputError, match="less than the rolling radius 0.1058 m"):
        system("ballbot").with_rolling_resistance(0.2)
    with pytest.raises(InputError, match="cartpole has no ball or wheel rolling") as caught:
        shapeplan.load("cartpole", rolling_resistance=MU)
    assert caught.value.option == "rolling_resistance"
    assert shapeplan.load("cartpole", rolling_resistance=0.0).resistance is None


def test_a_saved_plan_names_the_floor_it_anticipated(tmp_path, capsys):
    saved = planned("ballbot", "circle", MU)
    with pytest.raises(InputError, match="rolling resistance 0.0001 m"):
        check_saved_plan(system("ballbot"), saved)
    assert check_saved_plan(system("ballbot", MU), saved) is saved
    path = tmp_path / "circle.npz"
    assert main(["plan", "ballbot", "circle", "--rolling-resistance", "1e-4", "--out", str(path)]) == 0
    assert main(["simulate", "ballbot", "--plan", str(path), "--duration", "0.2"]) == 2
    assert "--rolling-resistance 0.0001" in capsys.readouterr().err
    assert main(["simulate", "ballbot", "--plan", str(path), "--duration", "0.2", "--rolling-resistance", "1e-4"]) == 0
    assert main(["plan", "cartpole", "line", "--rolling-resistance", "1e-4"]) == 2
    assert "--rolling-resistance" in capsys.readouterr().err


@needs_mujoco
def test_mujoco_rolls_on_the_floor_the_plan_anticipated():
    """MuJoCo's rolling friction follows the System's coefficient unless given; the integral action it then
    needs falls from μ m g (measured 0.054 N m) to almost nothing (measured 0.17 mN m)."""
    from shapeplan.loop.mujoco.run import run

    s = system("ballbot", 2 * MU)
    r = simulate(s, planned("ballbot", "circle", 2 * MU), engine="mujoco", duration=0.1)
    assert r.extra["contact"]["rolling"] == 2 * MU
    r = simulate(s, planned("ballbot", "circle", 2 * MU), engine="mujoco", duration=0.1, rolling_friction=0.0)
    assert r.extra["contact"]["rolling"] == 0.0
    torque, tails = {}, {}
    for mu in (0.0, MU):
        s, p = system("ballbot", mu), planned("ballbot", "circle", mu)
        controller = Controller(s, p)
        law, seen = controller.step_state, []

        def recorded(t, x, law=law, controller=controller, seen=seen):
            tau = law(t, x)
            seen.append(np.linalg.norm(controller.integral_action[0]))
            return tau

        controller.step_state = recorded
        done = run(s, controller, p.q[0].copy(), p.dq[0].copy(), None, 0.5, [], float(p.t[0]), 1500)
        T = p.t[0] + 0.002 * np.arange(done.last + 1)
        error = np.linalg.norm(done.records[:, : s.n] @ s.C.T + s.y0 - p.sample(T)["y"], axis=1)
        torque[mu], tails[mu] = np.mean(seen[-500:]), error[-500:].max()
    scale = MU * system("ballbot", MU).resistance.normal_force
    assert abs(torque[0.0] - scale) <= 0.15 * scale, torque
    assert torque[MU] <= 0.05 * scale, torque
    assert tails[MU] <= 0.5 * tails[0.0], tails  # measured 0.098 mm against 0.34 mm over the third second


def test_a_robustness_study_runs_on_the_floor_it_is_given(tmp_path):
    """``robustness --rolling-resistance``: the study's robot, its plans and its plants all have the floor."""
    from shapeplan.loop.robustness import Study, nominal_plan

    study = Study("ballbot", trials=1, motions=("circle",), rolling_resistance=MU)
    assert study.source.load().rolling_resistance == MU
    assert nominal_plan(study.source, "circle").extra["system"]["rolling_resistance"] == MU
    with pytest.raises(InputError, match="rolling_resistance"):
        Study("ballbot", trials=1, rolling_resistance=-1.0)
    with pytest.raises(InputError, match="no rolling resistance"):
        Study("cartpole", trials=1, rolling_resistance=MU).source.load()
    out = tmp_path / "floor.jsonl"
    assert main(["robustness", "ballbot", "--motion", "circle", "--rolling-resistance", str(MU), "--trials", "1",
                 "--duration", "2", "--workers", "1", "--out", str(out)]) in (0, 1)
    assert main(["robustness", "cartpole", "--rolling-resistance", str(MU), "--trials", "1",
                 "--out", str(tmp_path / "cart.jsonl")]) == 2
