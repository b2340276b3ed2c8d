"""The pure helpers of benchmarks/peers.py (the benchmark itself, with Crocoddyl, is not run here)."""

from __future__ import annotations

import importlib.util
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import shapeplan
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.planning.trajectories import paper_motion

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def peers():
    sys.path.insert(0, str(BENCHMARKS))  # peers.py imports its sibling machine.py
    try:
        spec = importlib.util.spec_from_file_location("peers", BENCHMARKS / "peers.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules["peers"] = module  # its dataclass looks its module up while it is defined
        spec.loader.exec_module(module)
        return module
    finally:
        sys.modules.pop("peers", None)
        sys.path.remove(str(BENCHMARKS))


class DoubleIntegrators:
    """Two unit masses, q̈ = u, output y = q: the judge's closed-form test system."""

    n = m = 2
    C = np.eye(2)
    y0 = np.zeros(2)

    def forward_dynamics(self, q, dq, tau):
        return np.broadcast_to(tau, np.shape(q)).copy()


class Cubic:
    """y = (t³, −2 t²) as a trajectory (``evaluate(t, order)`` like the project's)."""

    def evaluate(self, t, order):
        t = np.asarray(t, float)
        return [np.column_stack([t**3, -2 * t**2]), np.column_stack([3 * t**2, -4 * t]),
                np.column_stack([6 * t, np.full_like(t, -4.0)])][order]


def test_rollout_of_a_held_input_on_a_ramp_has_the_closed_form_defect(peers):
    # the desired motion is driven by u = a t; holding u(t_k) over a step leaves a t³/6 per step behind
    system, a, dt = DoubleIntegrators(), 0.3, 0.01
    t = np.arange(0.0, 1.0 + dt / 2, dt)
    q = np.column_stack([a * t**3 / 6, -a * t**3 / 6])
    dq = np.column_stack([a * t**2 / 2, -a * t**2 / 2])
    desired = lambda ts: np.column_stack([a * ts**3 / 6, -a * ts**3 / 6])  # noqa: E731
    u = np.column_stack([a * t, -a * t])
    exact = peers.rollout(system, t, q, dq, lambda s: u[:-1] + s * np.diff(u, axis=0), desired)
    assert exact.rmse_m < 1e-15 and exact.max_defect_m < 1e-15  # RK4 is exact on a cubic
    held = peers.rollout(system, t, q, dq, lambda s: u[:-1], desired)
    assert held.max_defect_m == pytest.approx(np.sqrt(2) * a * dt**3 / 6, rel=1e-9)
    # τ into a step the held input's error is a τ³/6 on each axis; the RMS over the sub-samples, the end included
    tau = np.arange(peers.SUBSTEPS) / peers.SUBSTEPS * dt
    per_step, end = np.sqrt(2) * a * tau**3 / 6, np.sqrt(2) * a * dt**3 / 6
    steps = t.size - 1
    expected = np.sqrt((steps * np.sum(per_step**2) + end**2) / (steps * peers.SUBSTEPS + 1))
    assert held.rmse_m == pytest.approx(expected, rel=1e-9)


def test_rollout_restarts_at_every_knot(peers):
    # a knot 1 mm off the desired motion counts there and in its own step only
    system, dt = DoubleIntegrators(), 0.01
    t = np.arange(0.0, 0.5 + dt / 2, dt)
    q, dq = np.zeros((t.size, 2)), np.zeros((t.size, 2))
    q[20, 0] = 1e-3
    judged = peers.rollout(system, t, q, dq, lambda s: np.zeros((t.size - 1, 2)), lambda ts: np.zeros((ts.size, 2)))
    assert judged.max_m == pytest.approx(1e-3, rel=1e-12)
    assert judged.max_defect_m == pytest.approx(1e-3, rel=1e-12)  # step 19 ends 1 mm from knot 20 (and 20 from 21)
    assert judged.rmse_m == pytest.approx(1e-3 * np.sqrt(peers.SUBSTEPS / ((t.size - 1) * peers.SUBSTEPS + 1)))


@pytest.mark.parametrize("motion", ["line", "figure8"])
def test_the_rollout_judge_reproduces_the_plans_own_error(peers, motion):
    system = shapeplan.load("cartpole3d")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        p = plan(system, paper_motion(motion), "exact", dt=0.01)
    desired = lambda ts: paper_motion(motion).evaluate(ts, 0)  # noqa: E731
    judged = peers.rollout(system, p.t, p.q, p.dq, peers.continuous_input(p.t, p.tau), desired)
    assert judged.rmse_m == pytest.approx(p.rmse_m, rel=1e-3)
    assert judged.max_defect_m < 1e-13
    # its input held over each step: what a controller at dt would add, three orders of magnitude above
    held = peers.rollout(system, p.t, p.q, p.dq, peers.held_mean_input(p.t, p.tau), desired)
    assert 1e-9 < held.rmse_m < 1e-8
    # a shape 5 ms late: the judge sees it in every step (where the state it restarts from leads)
    late = p.q.copy()
    late[:, system.n_x:] = np.stack([np.interp(p.t - 0.005, p.t, c) for c in p.q_s.T], axis=1)
    worse = peers.rollout(system, p.t, late, p.dq, peers.continuous_input(p.t, p.tau), desired)
    assert worse.rmse_m > 10 * p.rmse_m and worse.max_defect_m > 1e4 * judged.max_defect_m


def test_continuous_and_held_inputs_are_exact_on_a_quintic(peers):
    t = np.linspace(0.0, 2.0, 201)
    tau = np.column_stack([t**5 - 2 * t**2, 3 * t**3])
    s = 0.37
    inside = t[:-1] + s * np.diff(t)
    np.testing.assert_allclose(peers.continuous_input(t, tau)(s),
                               np.column_stack([inside**5 - 2 * inside**2, 3 * inside**3]), atol=1e-10)
    mean = peers.held_mean_input(t, tau)(s)
    a, b = t[:-1], t[1:]
    expected = np.column_stack([(b**6 - a**6) / 6 - 2 * (b**3 - a**3) / 3, 3 * (b**4 - a**4) / 4]) / np.diff(t)[:, None]
    np.testing.assert_allclose(mean, expected, atol=1e-10)


def test_step_targets_are_the_step_means_less_the_rk4_lag(peers):
    t = np.linspace(0.0, 1.0, 11)
    a, b, dt = t[:-1], t[1:], 0.1
    means = np.column_stack([(b**4 - a**4) / 4, -2 * (b**3 - a**3) / 3]) / dt
    np.testing.assert_allclose(peers.interval_means(Cubic(), t), means, atol=1e-14)
    mean_acceleration = np.column_stack([3 * (b**2 - a**2), np.full_like(a, -4.0 * dt)]) / dt
    np.testing.assert_allclose(peers.step_targets(Cubic(), t), means - dt**2 / 12 * mean_acceleration, atol=1e-14)


def test_span_and_the_goal(peers):
    assert peers.span([3.0, 3.04], ".2g") == "3"
    assert peers.span([1e-10, 2.5e-9], ".2g", " m") == "1e-10–2.5e-09 m"
    assert peers.span([150.4, 4.2], peers.times) == "4.2x–150x"
    row = {"shapeplan_s": 0.01, "crocoddyl_s": 0.2, "shapeplan_rollout_rmse_m": 1e-11,
           "crocoddyl_rollout_rmse_m": 1e-9}
    assert peers.meets_goal(row)
    assert not peers.meets_goal({**row, "crocoddyl_rollout_rmse_m": 4e-10})  # 40x lower error only
    assert not peers.meets_goal({**row, "crocoddyl_s": 0.05})  # 5x faster only
