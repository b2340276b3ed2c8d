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
        spec.loader.exec_module(module)
        return module
    finally:
        sys.path.remove(str(BENCHMARKS))


@pytest.mark.parametrize("motion", ["line", "figure8"])
def test_physical_rmse_reproduces_the_plans_own_error(peers, motion):
    system = shapeplan.load("cartpole3d")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        p = plan(system, paper_motion(motion), "exact", dt=0.01)
    judged = peers.physical_rmse(system, p.t, p.q_s, p.dq_s, p.ddq_s, p.y_desired, p.dy_desired)
    assert judged == pytest.approx(p.rmse_m, rel=1e-6, abs=1e-13)  # roundoff: the plan is exact to ~1e-14 m
    # a shape held 5 ms late: the judgement sees it (the error grows by orders of magnitude)
    late = np.interp(p.t - 0.005, p.t, p.q_s[:, 0])
    qs = np.column_stack([late, p.q_s[:, 1]])
    worse = peers.physical_rmse(system, p.t, *peers.spline_shape(p.t, qs), p.y_desired, p.dy_desired)
    assert worse > 1e3 * max(p.rmse_m, 1e-12)


def test_spline_shape_is_exact_on_a_quintic(peers):
    t = np.linspace(0.0, 2.0, 201)
    q = np.column_stack([t**5 - 2 * t**2, 3 * t**3])
    value, first, second = peers.spline_shape(t, q)
    np.testing.assert_allclose(value, q, atol=1e-12)
    np.testing.assert_allclose(first, np.column_stack([5 * t**4 - 4 * t, 9 * t**2]), atol=1e-9)
    np.testing.assert_allclose(second, np.column_stack([20 * t**3 - 4, 18 * t]), atol=1e-7)


def test_terminal_reference_is_upright_at_the_desired_velocity(peers):
    system = shapeplan.load("ballbot")
    x_ref, weights = peers.terminal_reference(system, [0.3, -0.2])
    n, n_x = system.n, system.n_x
    dq = x_ref[n:]
    np.testing.assert_allclose(system.C @ dq, [0.3, -0.2], atol=1e-12)  # output velocity as desired
    np.testing.assert_array_equal(x_ref[:n], 0.0)  # upright; q_x unweighted
    np.testing.assert_array_equal(dq[n_x:], 0.0)  # shape at rest
    np.testing.assert_array_equal(weights, np.r_[np.zeros(n_x), np.ones(n - n_x), np.ones(n)])
