"""The planner's fast paths against the slow ways of computing the same things."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from shapeplan.model.output_form import inverse_batched, solve_batched
from shapeplan.planning.integration import (
    _REFERENCE_SAMPLES,
    _BandedDesign,
    _designs,
    _factors,
    _integrate_twice_general,
    _stretched_factors,
    double_integration_operator,
    integrate_twice,
)


@pytest.mark.parametrize("n, start, span", [(30, 0.0, 1.0), (1001, 0.0, 10.0), (6177, -8.3, 61.76)])
def test_factored_double_integration_is_scipys_spline(n, start, span):
    rng = np.random.default_rng(n)
    t = start + np.arange(n) * (span / (n - 1))
    a = np.sin(np.outer(t, [0.3, 0.7])) + 0.01 * rng.normal(size=(n, 2))
    y0, v0 = np.array([0.1, -0.2]), np.array([0.3, 0.05])
    pos, vel = integrate_twice(t, a, y0, v0)
    ref_pos, ref_vel = _integrate_twice_general(t, a, y0, v0)
    scale = np.abs(ref_pos).max()
    np.testing.assert_allclose(pos, ref_pos, rtol=0, atol=1e-14 * scale)
    np.testing.assert_allclose(vel, ref_vel, rtol=0, atol=1e-14 * np.abs(ref_vel).max())


def test_double_integration_of_a_cosine():
    # y'' = -cos t, y(0) = 1, y'(0) = 0: y = cos t, y' = -sin t; the quintic spline's error is ~dt^6
    t = np.linspace(0.0, 20.0, 2001)
    pos, vel = integrate_twice(t, -np.cos(t)[:, None], np.array([1.0]), np.array([0.0]))
    np.testing.assert_allclose(pos[:, 0], np.cos(t), rtol=0, atol=1e-10)
    np.testing.assert_allclose(vel[:, 0], -np.sin(t), rtol=0, atol=1e-10)


def test_a_non_uniform_grid_takes_the_general_path():
    t = np.linspace(0.0, 1.0, 200) ** 2
    a = np.ones((200, 1))
    pos, vel = integrate_twice(t, a, np.zeros(1), np.zeros(1))  # y = t^2 / 2, exactly for a polynomial
    np.testing.assert_allclose(pos[:, 0], t**2 / 2, rtol=0, atol=1e-13)
    np.testing.assert_allclose(vel[:, 0], t, rtol=0, atol=1e-13)


@pytest.mark.parametrize("n", [20, 41, 100, 300])
@pytest.mark.parametrize("extra", [0, 1, 2])
def test_banded_design_is_scipys_design_matrix(n, extra):
    from scipy.interpolate import BSpline

    u = np.linspace(0.0, 1.0, n)
    knots = np.r_[np.zeros(6 + extra), u[3:-3], np.ones(6 + extra)]
    full = BSpline.design_matrix(u, knots, 5 + extra).toarray()
    design = _BandedDesign(u, knots, 5 + extra)
    np.testing.assert_allclose(design.toarray(), full, rtol=0, atol=1e-13)
    if n < 2 * _BandedDesign.EDGE:
        return  # too short to have rows on uniform knots inside: nothing to stretch
    # a longer grid from the same end rows
    longer = design.stretched(3 * n)
    u3 = np.linspace(0.0, 1.0, 3 * n)
    knots3 = np.r_[np.zeros(6 + extra), u3[3:-3], np.ones(6 + extra)]
    np.testing.assert_allclose(longer.toarray(), BSpline.design_matrix(u3, knots3, 5 + extra).toarray(),
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("n", [30, 48, 63, 64, 100, _REFERENCE_SAMPLES, 1001])
def test_integration_designs_are_scipys_design_matrices(n):
    # computed in one recurrence (short grids), the reference's, or the reference's stretched or shrunk
    from scipy.interpolate import BSpline

    u = np.linspace(0.0, 1.0, n)
    knots = np.r_[np.zeros(6), u[3:-3], np.ones(6)]
    for k, design in enumerate(_designs(n), start=5):
        expected = BSpline.design_matrix(u, knots, k).toarray()
        np.testing.assert_allclose(design.toarray(), expected, rtol=0, atol=1e-13)
        knots = np.r_[0.0, knots, 1.0]


@pytest.mark.parametrize("n", [_REFERENCE_SAMPLES + 1, 1001, 6177])
def test_stretched_collocation_factors_are_lapacks(n):
    # the reference grid's LU factors, stretched, against LAPACK's banded LU of the whole collocation matrix
    lu, piv = _stretched_factors(n)
    direct_lu, direct_piv = _factors(_designs(n)[0])
    np.testing.assert_array_equal(piv, direct_piv)
    np.testing.assert_allclose(lu, direct_lu, rtol=0, atol=1e-15 * np.abs(direct_lu).max())


@pytest.mark.parametrize("n", [20, 81, 185, 401])
def test_double_integration_operator_is_scipys_spline(n):
    # W from the factored path against the quintic spline through the unit samples, integrated twice by scipy
    from scipy.interpolate import make_interp_spline

    s = np.linspace(0.0, 1.0, n)
    spline = make_interp_spline(s, np.eye(n), k=5)
    v, y = spline.antiderivative(1), spline.antiderivative(2)
    expected = y(s) - y(0.0) - s[:, None] * v(0.0)[None, :]
    T = 7.5
    W = double_integration_operator(T * s)
    # rounding only: the two integrals are running sums over the n samples
    np.testing.assert_allclose(W, T**2 * expected, rtol=0, atol=n * np.finfo(float).eps * T**2 * np.abs(expected).max())


def test_the_factored_integration_builds_no_scipy_spline_or_sparse_matrix():
    # the first integration on a uniform grid in a fresh process: numpy and LAPACK's banded LU only
    probe = ("import sys, json, numpy as np\n"
             "from shapeplan.planning.integration import integrate_twice\n"
             "t = np.linspace(0.0, 40.0, 4001)\n"
             "pos, vel = integrate_twice(t, np.ones((t.size, 1)), np.zeros(1), np.zeros(1))\n"
             "print(json.dumps({'loaded': [m for m in ('scipy.sparse', 'scipy.interpolate') if m in sys.modules],\n"
             "                  'error': float(np.abs(pos[:, 0] - t**2 / 2).max())}))\n")
    out = json.loads(subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60,
                                    check=True).stdout)
    assert out["loaded"] == []
    assert out["error"] < 1e-10  # y = t^2 / 2 exactly for a constant acceleration, to rounding


@pytest.mark.parametrize("m", [1, 2, 3])
def test_batched_solve_and_inverse_are_numpys(m):
    rng = np.random.default_rng(m)
    M = rng.normal(size=(50, m, m)) + 3 * np.eye(m)
    b = rng.normal(size=(50, m))
    np.testing.assert_allclose(solve_batched(M, b), np.linalg.solve(M, b[..., None])[..., 0], rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(inverse_batched(M), np.linalg.inv(M), rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("name", ["ballbot", "cartpole", "cartpole3d"])
def test_shape_coefficients_are_the_mass_matrix_rows(bundled, name):
    # m + 1 weightless/gravity RNEA passes against crba and the bias of the full dynamics
    system = bundled(name)
    rng = np.random.default_rng(1)
    qs = rng.uniform(-0.2, 0.2, size=(7, system.n_s))
    dqs = rng.uniform(-1.0, 1.0, size=(7, system.n_s))
    M_sx, M_ss, h_s = system.shape_coefficients(qs, dqs)
    n_x = system.n_x
    # the reference is Pinocchio's crba on the full model, mapped to the System's coordinates by its
    # velocity map v = P q̇ (P = Gc T^-1; these robots have no continuous joint: the chart is the identity)
    q = np.hstack([np.zeros((7, n_x)), qs])
    data = system.model.createData()
    M = np.array([system.P.T @ pin.crba(system.model, data, qf) @ system.P for qf in system.to_configuration(q)])
    np.testing.assert_allclose(M_sx, M[:, n_x:, :n_x], rtol=0, atol=1e-12 * np.abs(M).max())
    np.testing.assert_allclose(M_ss, M[:, n_x:, n_x:], rtol=0, atol=1e-12 * np.abs(M).max())
    np.testing.assert_allclose(h_s, system.h_s(qs, dqs), rtol=0, atol=1e-12 * max(1.0, np.abs(h_s).max()))
