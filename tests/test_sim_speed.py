"""The fast closed loop against the reference loop it replaced (tests/reference_simulator.py).

Every bundled robot, on the circle, nominal and with sensor noise, a push, model error and
tight torque limits: the output to 1e-9 m, the state to 1e-9, the inputs to 1e-9 N·m (or N),
the saturation times and peak demands to rounding, and a fall at the same period.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from reference_simulator import ReferencePlant, reference_simulate
from test_simulate import ROBOTS, controllers, planned, system

from shapeplan.loop.plant import Plant
from shapeplan.loop.simulation import Push, simulate

#: Simulated time of each comparison [s]: long enough for the observer, pushes and saturation to act.
DURATION = 3.0


def total_mass(name: str) -> float:
    return float(sum(body.mass for body in system(name).model.inertias))


def cases(name: str) -> dict[str, dict]:
    p = system(name).C.shape[0]
    return {
        "nominal": {},
        "noise": {"noise": 1e-3, "seed": 5},
        "push": {"pushes": [Push(1.0, tuple([0.02 * total_mass(name)] + [-0.01 * total_mass(name)] * (p - 1)))]},
        "mismatch": {"mismatch": (0.2, -0.15, 0.1), "start": "rest"},
        "torque limits": {"torque_limit": 2.0, "start": "rest"},
    }


def assert_same(fast, ref):
    assert fast.t.shape == ref.t.shape and fast.message == ref.message and fast.fell_at == ref.fell_at
    np.testing.assert_allclose(fast.y, ref.y, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.q, ref.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.dq, ref.dq, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.tau, ref.tau, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.peak_demand, ref.peak_demand, rtol=1e-9)
    np.testing.assert_array_equal(fast.saturated_s, ref.saturated_s)
    assert fast.rmse_m == pytest.approx(ref.rmse_m, rel=1e-7, abs=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("case", ["nominal", "noise", "push", "mismatch", "torque limits"])
def test_fast_loop_equals_the_reference_loop(name, case):
    kwargs = dict(duration=DURATION, controllers=controllers(name), **cases(name)[case])
    fast = simulate(system(name), planned(name, "circle"), **kwargs)
    ref = reference_simulate(system(name), planned(name, "circle"), **kwargs)
    assert_same(fast, ref)
    if case == "torque limits":
        assert fast.saturated_s.max() > 0.0  # the limits did bind


def test_fall_is_detected_at_the_same_period():
    kwargs = dict(pushes=[Push(1.0, (2.0,))], duration=10.0, controllers=controllers("cartpole"))
    fast = simulate(system("cartpole"), planned("cartpole", "line"), **kwargs)
    ref = reference_simulate(system("cartpole"), planned("cartpole", "line"), **kwargs)
    assert not fast.balanced and "fell" in fast.message
    assert_same(fast, ref)


@pytest.mark.parametrize("name", ROBOTS)
def test_velocity_space_step_equals_the_reduced_step(name):
    # One Runge-Kutta step in Pinocchio's velocity space (ABA, or constrained dynamics with couplings)
    # against the same step on M(q) q̈ = F τ − h in the System's coordinates.
    s = system(name)
    rng = np.random.default_rng(2)
    for _ in range(5):
        q, dq, tau = rng.uniform(-0.3, 0.3, s.n), rng.uniform(-0.5, 0.5, s.n), rng.uniform(-1.0, 1.0, s.m)
        fast = Plant(s).step(q, dq, tau, 0.002)
        ref = ReferencePlant(s).step(q, dq, tau, 0.002)
        np.testing.assert_allclose(fast[0], ref[0], rtol=0, atol=1e-13)
        np.testing.assert_allclose(fast[1], ref[1], rtol=0, atol=1e-12)


def constrained_acceleration(s, q, dq, tau):
    """q̈ from Pinocchio's constrained forward dynamics on the full model (N v̇ = 0 with N P = 0)."""
    N = np.linalg.svd(s.P)[0][:, s.n :].T.copy()
    tau_full = np.linalg.pinv(s.P).T @ (s.F @ tau)
    a = pin.forwardDynamics(s.model, s.model.createData(), s.configuration(q), s.P @ dq, tau_full, N,
                            np.zeros(N.shape[0]), 0.0)
    return np.linalg.pinv(s.P) @ a


def test_rolling_ball_is_geared_into_one_aba():
    # The ballbot's ball turns with its carriage (θ̇ = 9.45 ẋ): locked, with c² I as armature, one ABA on
    # four joints gives the accelerations of the six coupled ones.
    s = system("ballbot")
    plant = Plant(s)
    assert s.model.nv == 6 and plant.sim_model.nv == 4
    assert plant.sim_model.armature[:2] == pytest.approx([1.5545, 1.5545], abs=1e-4)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, dq, tau = rng.uniform(-0.4, 0.4, 4), rng.uniform(-1.0, 1.0, 4), rng.uniform(-5.0, 5.0, 2)
        u, v = plant.sim_P @ q + plant.sim_u0, plant.sim_P @ dq
        geared = plant.sim_P_inv @ plant.full_acceleration(u, v, plant.tau_map @ tau)
        np.testing.assert_allclose(geared, constrained_acceleration(s, q, dq, tau), rtol=0, atol=1e-11)


@pytest.mark.parametrize("name, geared_joint", [("ballbot", "ball_rx"), ("wheeled_pendulum", "wheel")])
def test_gearing_is_refused_when_the_geared_body_is_not_constant(name, geared_joint):
    # A geared body whose inertia is not isotropic about its axis, or whose centre of mass is off it,
    # changes the kept joints' inertia as it turns: no armature stands for it, so the constrained
    # dynamics are used (on the wheeled pendulum, through the continuous wheel's (cos, sin) chart),
    # and the closed loop still equals the reference.
    s = system(name).perturbed()
    joint = s.model.getJointId(geared_joint)
    body = s.model.inertias[joint]
    s.model.inertias[joint] = pin.Inertia(body.mass, np.array([0.01, 0.0, 0.01]), np.diag([0.02, 0.01, 0.015]))
    plant = Plant(s)
    assert plant.sim_model.nv == s.model.nv > s.n
    rng = np.random.default_rng(4)
    q, dq, tau = rng.uniform(-0.4, 0.4, s.n), rng.uniform(-1.0, 1.0, s.n), rng.uniform(-5.0, 5.0, s.m)
    fast = plant.step(q, dq, tau, 0.002)
    ref = ReferencePlant(s).step(q, dq, tau, 0.002)
    np.testing.assert_allclose(fast[0], ref[0], rtol=0, atol=1e-13)
    np.testing.assert_allclose(fast[1], ref[1], rtol=0, atol=1e-12)
    kwargs = dict(duration=1.0, controllers=controllers(name), noise=1e-3, start="rest")
    assert_same(simulate(s, planned(name, "circle"), **kwargs), reference_simulate(s, planned(name, "circle"), **kwargs))
