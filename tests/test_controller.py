"""The public Controller: a loop written against it on the project's own plant is ``simulate``."""

from __future__ import annotations

import numpy as np
import pytest
from test_simulate import ROBOTS, controllers, planned, system

from shapeplan.errors import InputError
from shapeplan.loop.controller import Controller
from shapeplan.loop.plant import Plant
from shapeplan.loop.simulation import simulate

DT = 0.002


def user_loop(name: str, motion: str, steps: int, **options) -> tuple[np.ndarray, np.ndarray]:
    """What a user writes: read the Pinocchio state, step the controller, apply, advance."""
    s, p = system(name), planned(name, motion)
    ctrl = Controller(s, p, control_period=DT, controllers=controllers(name), **options)
    ctrl.reset(t0=p.t[0])
    plant = Plant(s)
    q, dq = p.q[0].copy(), p.dq[0].copy()
    Q, TAU = [q], []
    for k in range(steps):
        t = p.t[0] + k * DT
        tau = ctrl.step(t, s.configuration(q), s.P @ dq)  # the System's Pinocchio configuration and velocity
        TAU.append(tau)
        q, dq = plant.step(q, dq, tau, DT)
        Q.append(q)
    return np.array(Q), np.array(TAU)


@pytest.mark.parametrize("name", ROBOTS)
def test_a_users_loop_reproduces_simulate(name):
    motion = "line" if name == "cartpole" else "circle"
    rollout = simulate(system(name), planned(name, motion), duration=3.0, controllers=controllers(name))
    Q, TAU = user_loop(name, motion, rollout.t.size - 1)
    np.testing.assert_allclose(Q, rollout.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(TAU, rollout.tau[:-1], rtol=0, atol=1e-9)


def test_torque_limits_saturate_the_step_and_unsaturated_says_what_was_asked():
    s, p = system("ballbot"), planned("ballbot", "circle")
    ctrl = Controller(s, p, torque_limits=0.5, controllers=controllers("ballbot"))
    q, dq = p.q[0].copy(), p.dq[0].copy()
    q[s.n_x:] += 0.05  # leaning 3 deg beyond the plan: the law asks for more than 0.5 N m
    tau = ctrl.step(p.t[0], s.configuration(q), s.P @ dq)
    assert np.abs(ctrl.unsaturated).max() > 0.5
    np.testing.assert_allclose(tau, np.clip(ctrl.unsaturated, -0.5, 0.5), rtol=0, atol=0)


def test_between_periods_the_plan_is_interpolated_not_rounded():
    # the reference at t off the control grid is the plan's own linear interpolation at t
    s, p = system("cartpole"), planned("cartpole", "line")
    on_grid, between = (Controller(s, p, observer=False, controllers=controllers("cartpole")) for _ in range(2))
    k = round((2.0 - p.t[0]) / DT)  # mid-motion, two seconds in
    t = p.t[0] + (k + 0.5) * DT
    x_planned = (s.configuration(p.q[0]), s.P @ p.dq[0])
    row = on_grid._references(np.array([t]))[0]
    assert between._row(t) == pytest.approx(row, abs=1e-15)
    assert not np.allclose(between._row(t), on_grid._row(p.t[0] + k * DT), rtol=1e-6, atol=0)
    assert np.all(np.isfinite(between.step(t, *x_planned)))


def test_gains_are_named_with_their_shapes():
    s = system("ballbot")
    gains = Controller(s, planned("ballbot", "circle"), controllers=controllers("ballbot")).gains
    balancing, tracking = controllers("ballbot")
    assert gains["K"].shape == (s.m, 3 * s.m) and np.array_equal(gains["K"], balancing.K)
    assert gains["kp"] == tracking.kp and gains["kd"] == tracking.kd
    assert gains["observer_matched_bandwidth"] == tracking.observer.matched_bandwidth
    assert gains["observer_lean_map"].shape == (s.n_s, s.n)
    assert np.all(np.isinf(gains["torque_limits"])) or gains["torque_limits"].shape == (s.m,)
    without = Controller(s, planned("ballbot", "circle"), observer=False, controllers=controllers("ballbot")).gains
    assert without["observer_matched_bandwidth"] is None


@pytest.mark.parametrize("kwargs, option", [
    ({"control_period": 0.0}, "control_period"), ({"torque_limits": -1.0}, "torque_limits"),
    ({"observer": "yes"}, "observer"), ({"max_compensation": float("nan")}, "max_compensation"),
])
def test_bad_arguments_name_the_option(kwargs, option):
    with pytest.raises(InputError) as caught:
        Controller(system("cartpole"), planned("cartpole", "line"), controllers=controllers("cartpole"), **kwargs)
    assert caught.value.option == option


def test_step_refuses_a_state_of_the_wrong_shape():
    s, p = system("ballbot"), planned("ballbot", "circle")
    ctrl = Controller(s, p, controllers=controllers("ballbot"))
    with pytest.raises(InputError, match=r"Pinocchio configuration \(6,\) and velocity \(6,\)"):
        ctrl.step(0.0, np.zeros(4), np.zeros(4))
