"""The planner's fast paths against the slow ways of computing the same things."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from shapeplan.model.output_form import inverse_batched, solve_batched
from shapeplan.planning.integration import _integrate_twice_general, double_integration_operator, integrate_twice
from shapeplan.planning.resampling import resample_uniform
from shapeplan.planning.uniform_integration import (
    _MIN_CORRELATION,
    _REFERENCE_SAMPLES,
    _BandedDesign,
    _CollocationInverse,
    _designs,
)


@pytest.mark.parametrize("n, start, span", [(20, 0.0, 1.0), (30, 0.0, 1.0), (97, 0.0, 2.0), (98, 0.0, 2.0),
                                            (114, 0.3, 2.0), (1001, 0.0, 10.0), (2577, -8.3, 25.76),
                                            (6177, -8.3, 61.76)])
def test_uniform_integration_is_scipys_spline(n, start, span):
    # the fast path against the plain form: solved by FFT (n < 98) and by correlation, on the
    # sample counts of the plans (2577: a length with a large prime factor, 6177: the longest README plan)
    rng = np.random.default_rng(n)
    t = start + np.arange(n) * (span / (n - 1))
    a = np.sin(np.outer(t, [0.3, 0.7])) + 0.01 * rng.normal(size=(n, 2))
    y0, v0 = np.array([0.1, -0.2]), np.array([0.3, 0.05])
    pos, vel = integrate_twice(t, a, y0, v0)
    ref_pos, ref_vel = _integrate_twice_general(t, a, y0, v0)
    # rounding only, in the running sums: measured <= 9.2e-15 of the result (6177 samples)
    np.testing.assert_allclose(pos, ref_pos, rtol=0, atol=1e-14 * np.abs(ref_pos).max())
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


def _scipys_designs(n: int) -> list[np.ndarray]:
    """The not-a-knot quintic's design matrix at ``n`` unit samples and its two antiderivatives', from scipy."""
    from scipy.interpolate import BSpline

    u = np.linspace(0.0, 1.0, n)
    knots = np.r_[np.zeros(6), u[3:-3], np.ones(6)]
    return [BSpline.design_matrix(u, np.r_[np.zeros(j), knots, np.ones(j)], 5 + j).toarray() for j in range(3)]


@pytest.mark.parametrize("n", [20, 30, 41, 48, 63, 64, 100, _REFERENCE_SAMPLES, 300, 1001])
def test_integration_designs_are_scipys_design_matrices(n):
    # computed in one recurrence (short grids), the reference's, or the reference's stretched or shrunk
    for design, expected in zip(_designs(n), _scipys_designs(n)):
        np.testing.assert_allclose(design.toarray(), expected, rtol=0, atol=1e-13)
    if not 2 * _BandedDesign.EDGE <= n <= 300:
        return  # too short to have rows on uniform knots inside (nothing to stretch from), or long enough
    # a longer grid from the same end rows
    for design, expected in zip(_designs(n), _scipys_designs(3 * n)):
        np.testing.assert_allclose(design.stretched(3 * n).toarray(), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("n", [20, 47, 48, _MIN_CORRELATION - 1, _MIN_CORRELATION, 113, 114, 115, 160, 400])
def test_collocation_inverse_solves_the_collocation_system(n):
    # Woodbury through the circulant (by FFT below 98 samples) against LAPACK's dense solve of the same matrix
    rng = np.random.default_rng(n)
    A = _designs(n)[0]
    a = rng.normal(size=(n, 3))
    c = _CollocationInverse(n) @ a
    np.testing.assert_allclose(c, np.linalg.solve(A.toarray(), a), rtol=0, atol=1e-13 * np.abs(c).max())
    # and the collocation matrix is what it is said to be: the circulant of the quintic B-spline at its
    # knots but for the first and last seven rows (the not-a-knot ends)
    circulant = np.zeros((n, n))
    for offset, value in zip(range(-2, 3), np.array([1.0, 26.0, 66.0, 26.0, 1.0]) / 120.0):
        circulant[np.arange(n), (np.arange(n) + offset) % n] = value
    differs = np.flatnonzero(np.abs(A.toarray() - circulant).max(axis=1) > 1e-15)
    assert set(differs) == set(range(7)) | set(range(n - 7, n))


@pytest.mark.parametrize("n", [20, 81, 97, 98, 185, 401])
def test_double_integration_operator_is_scipys_spline(n):
    # W (computed, or stretched from 97 samples) against the quintic spline through the unit samples,
    # integrated twice by scipy
    from scipy.interpolate import make_interp_spline

    s = np.linspace(0.0, 1.0, n)
    spline = make_interp_spline(s, np.eye(n), k=5)
    v, y = spline.antiderivative(1), spline.antiderivative(2)
    expected = y(s) - y(0.0) - s[:, None] * v(0.0)[None, :]
    T = 7.5
    W = double_integration_operator(T * s)
    # rounding only: the two integrals are running sums over the n samples
    np.testing.assert_allclose(W, T**2 * expected, rtol=0, atol=n * np.finfo(float).eps * T**2 * np.abs(expected).max())


def _modules_loaded_by(code: str) -> list[str]:
    probe = (f"import sys, json\n{code}\n"
             "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy')))\n")
    return json.loads(subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120,
                                     check=True).stdout.splitlines()[-1])


def test_the_uniform_integration_imports_no_scipy():
    # numpy alone; y = t^2 / 2 exactly for a constant acceleration, to rounding
    loaded = _modules_loaded_by(
        "import numpy as np\n"
        "from shapeplan.planning.integration import integrate_twice\n"
        "t = np.linspace(0.0, 40.0, 4001)\n"
        "pos, vel = integrate_twice(t, np.ones((t.size, 1)), np.zeros(1), np.zeros(1))\n"
        "assert np.abs(pos[:, 0] - t**2 / 2).max() < 1e-10")
    assert loaded == []


def test_exact_and_tied_paper_plans_import_no_scipy():
    # the plan command's start: scipy.linalg alone would add 0.2-0.4 s to it (benchmarks/integration_speed.py)
    loaded = _modules_loaded_by(
        "import warnings; warnings.simplefilter('ignore')\n"
        "import shapeplan\n"
        "s = shapeplan.load('ballbot')\n"
        "for method in ('exact', 'paper'):\n"
        "    assert shapeplan.plan(s, shapeplan.paper_motion('circle'), method).success")
    assert loaded == []


def test_resampling_is_exact_for_cubics_and_fourth_order_otherwise():
    # cubic Lagrange interpolation reproduces a cubic to rounding, and a smooth function with error O(step^4)
    start, step = -1.3, 0.2
    nodes = start + step * np.arange(21)
    t = np.linspace(nodes[0], nodes[-1], 301)
    cubic = lambda x: np.stack([1.0 - 2.0 * x + 0.5 * x**3, x**2], axis=1)  # noqa: E731
    np.testing.assert_allclose(resample_uniform(start, step, cubic(nodes), t), cubic(t), rtol=0, atol=1e-13)
    errors = []
    for h in (0.2, 0.1):
        nodes = start + h * np.arange(int(round(4.0 / h)) + 1)
        errors.append(np.abs(resample_uniform(start, h, np.sin(nodes), t) - np.sin(t)).max())
    assert 12.0 < errors[0] / errors[1] < 20.0  # halving the step: 16 times smaller


def test_resampled_coupling_is_the_coupling_along_the_plan(bundled):
    # M_sx resampled from the exact method's coarse grid against Pinocchio at every fine sample
    from shapeplan.model.output_form import output_linearization
    from shapeplan.planning.inversion import solve_stable_inversion
    from shapeplan.planning.trajectories import paper_motion

    ballbot = bundled("ballbot")
    res = solve_stable_inversion(ballbot, paper_motion("join-circle-leave"), output_linearization(ballbot), 0.01)
    direct = ballbot.coupling(res.qs)
    # cubic from 0.2 s apart: measured 8.9e-8 of M_sx (line 5.4e-8); it multiplies only the shape rows'
    # residual, so the plan's errors move by less than 1e-14 m against a spectral resampling (1e-9)
    np.testing.assert_allclose(res.M_sx, direct, rtol=0, atol=1e-6 * np.abs(direct).max())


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
