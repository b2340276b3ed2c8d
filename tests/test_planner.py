"""The planners against independent answers, with explicit tolerances.

* Constant acceleration: the static shape is atan(a/g) on the cart-pole (closed form), and
  the linearisation K0 agrees with it to first order; the ballbot's gain is the checker's.
* Exact method, every bundled robot x paper motion: the plan is pushed through dynamics
  evaluated here with Pinocchio directly (crba / nonLinearEffects), with derivatives taken
  here by a spline, integrated here; none of the planner's evaluation code is used.
* Paper method on the ballbot: errors against the paper's table, leans against K0 ÿ_d, and
  the degeneracy of the paper's three free maps.
* Robustness of the tied fit (grid, scale, translation, mirror), save/load, torques, refusals.

Systems and plans are cached at module level (``lru_cache``): the file runs in seconds.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings

import numpy as np
import pinocchio as pin
import pytest
from scipy.interpolate import make_interp_spline
from scipy.optimize import brentq, root

import shapeplan
from shapeplan import PropertyError, ShapeplanError
from shapeplan.model.output_form import linearize, output_constraint
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.planning.shape_plan import ShapePlan
from shapeplan.planning.trajectories import Circle, Nonic, Trajectory, paper_motion
from conftest import bundled_system

ROBOTS = ("ballbot", "cartpole", "cartpole3d", "wheeled_pendulum")
MOTIONS = ("line", "circle", "figure8", "join-circle-leave")
#: The paper's RMSE [m] (METHOD.md §5) for the motions we compare against.
PAPER_RMSE = {"line": 0.0147, "join-circle-leave": 0.0167}
#: Regression values (not the paper's): the tied-map plan's physical RMSE on the default fit grid [m],
#: as `benchmarks/paper_table.py` prints them; a change in the fit moves them.
TIED_RMSE = {"line": 0.017218, "join-circle-leave": 0.018679}
#: Ballbot ball radius [m] (robots/README.md).
BALL_RADIUS = 0.1058
#: Circle of the paper: radius [m] and rate [rad/s].
CIRCLE_R, CIRCLE_W = 2.0, math.pi / 10


system = bundled_system  # one load per robot for the whole session (conftest.py)


@functools.lru_cache(maxsize=None)
def cached_plan(robot: str, motion: str, method: str = "exact", maps: str = "tied", dt: float = 0.01) -> ShapePlan:
    with warnings.catch_warnings():
        # Periodic motions start moving; the warning has its own test below.
        warnings.simplefilter("ignore", InitialStateWarning)
        return plan(system(robot), paper_motion(motion), method, dt=dt, motion=motion,
                    **({"maps": maps} if method == "paper" else {}))


@functools.lru_cache(maxsize=None)
def paper_line(**kw) -> ShapePlan:
    """Tied paper plan on the ballbot for the line with ``paper_motion("line", **kw)``."""
    params = dict(kw)
    dt = params.pop("dt", 0.01)
    return plan(system("ballbot"), paper_motion("line", **params), "paper", dt=dt)


def _line_kw(**kw):
    """Hashable keyword form for :func:`paper_line` (tuples, not lists)."""
    return {k: tuple(v) if isinstance(v, (list, np.ndarray)) else v for k, v in kw.items()}


def _output_trajectory(sys_: shapeplan.System, trajectory: Trajectory) -> Trajectory:
    # Planar systems track the x component of the paper's ground-plane motions.
    return trajectory.select([0]) if trajectory.dim > sys_.C.shape[0] else trajectory


def peak_lean(q_s: np.ndarray) -> float:
    """Peak total lean max_t |q_s(t)|_2 [rad] (small-angle tilt magnitude)."""
    return float(np.linalg.norm(q_s, axis=1).max())


def independent_output(sys_: shapeplan.System, p: ShapePlan, trajectory: Trajectory, stride: int = 4):
    """The output a plan's shape produces, computed without the planner's evaluation code.

    q̇_s, q̈_s from a degree-7 interpolating spline of ``p.q_s`` (not ``p.dq_s``); the state
    along the *desired* output (q_x from y_d, q̇_x from ẏ_d, so h_s sees the real q̇_x);
    M = Pᵀ M_full P and h = Pᵀ h_full(P q̇) straight from Pinocchio; ÿ from the shape rows
    M_sx q̈_x + M_ss q̈_s + h_s = 0 with q̈_x = C_x⁻¹ (ÿ − C_s q̈_s), i.e.
    B ÿ + A q̈_s + h_s = 0, B = M_sx C_x⁻¹, A = M_ss − B C_s; integrated twice by the exact
    antiderivatives of a degree-7 spline of ÿ from the desired initial state.

    Returns:
        ``(ts, y, y_desired)``: sample times [s] (every ``stride``-th plan sample and the last),
        (N,); produced and desired outputs [m], (N, p).
    """
    traj = _output_trajectory(sys_, trajectory)
    shape_spline = make_interp_spline(p.t, p.q_s, k=7)
    ts = p.t[::stride]
    if ts[-1] != p.t[-1]:
        ts = np.append(ts, p.t[-1])
    qs, dqs, ddqs = shape_spline(ts), shape_spline(ts, 1), shape_spline(ts, 2)
    y_d, ydot_d = traj.evaluate(ts, 0), traj.evaluate(ts, 1)
    Cx_inv, Cs, nx = np.linalg.inv(sys_.C_x), sys_.C_s, sys_.n_x
    qx = (y_d - sys_.y0 - qs @ Cs.T) @ Cx_inv.T
    dqx = (ydot_d - dqs @ Cs.T) @ Cx_inv.T
    Q = sys_.to_configuration(np.hstack([qx, qs]))
    dq = np.hstack([dqx, dqs])
    model, data, P = sys_.model, sys_.model.createData(), sys_.P
    ydd = np.empty((ts.size, sys_.m))
    for i in range(ts.size):
        Mf = pin.crba(model, data, Q[i])
        Mf = np.triu(Mf) + np.triu(Mf, 1).T  # crba fills the upper triangle
        M = P.T @ Mf @ P
        h = P.T @ pin.nonLinearEffects(model, data, Q[i], P @ dq[i])
        B = M[nx:, :nx] @ Cx_inv
        A = M[nx:, nx:] - B @ Cs
        ydd[i] = -np.linalg.solve(B, A @ ddqs[i] + h[nx:])
    acc = make_interp_spline(ts, ydd, k=7)
    vel, pos = acc.antiderivative(1), acc.antiderivative(2)
    y0, v0 = traj.evaluate(ts[:1], 0)[0], traj.evaluate(ts[:1], 1)[0]
    dt0 = (ts - ts[0])[:, None]
    y = pos(ts) - pos(ts[0]) - dt0 * vel(ts[0]) + y0 + dt0 * v0
    return ts, y, y_d


def rmse(y, y_d) -> float:
    return float(np.sqrt(np.mean(np.sum((y - y_d) ** 2, axis=1))))


class ConstantAcceleration(Trajectory):
    """y = ½ a t² in every component, a [m/s^2]; dim components, window [0, duration] [s]."""

    def __init__(self, a: float, duration: float = 10.0, dim: int = 1):
        self.a = np.full(dim, float(a))
        self.duration = float(duration)
        self._dim = dim

    @property
    def dim(self) -> int:
        return self._dim

    def _evaluate(self, t, order):
        c = (0.5 * t**2, t, np.ones_like(t), np.zeros_like(t), np.zeros_like(t))[order]
        return np.outer(c, self.a)


# ---------------------------------------------------------------- 1. constant acceleration


def _static_shape_1d(sys_, a: float) -> float:
    """Γ⁻¹(a) by root finding on the static output constraint (q̇_s = q̈_s = 0)."""
    z = np.zeros((1, 1))

    def f(th):
        return output_constraint(sys_, np.array([[th]]), z, z).output_acceleration()[0, 0] - a

    return brentq(f, -1.4, 1.4, xtol=1e-15, rtol=4 * np.finfo(float).eps)


def _pole_tilt_sign(sys_) -> float:
    """+1 if a positive shape angle moves the pole's COM toward +x (from the Pinocchio model)."""
    model, data = sys_.model, sys_.model.createData()
    jid = model.getJointId("pole")
    x = []
    for th in (-0.1, 0.1):
        pin.forwardKinematics(model, data, sys_.to_configuration(np.array([0.0, th]))[0])
        x.append((data.oMi[jid].act(model.inertias[jid].lever))[0])
    return float(np.sign(x[1] - x[0]))


@pytest.mark.parametrize("a", [0.5, 2.0, 5.0, -3.0])
def test_cartpole_static_shape_is_atan_a_over_g(a):
    s = system("cartpole")
    g = s.gravity_magnitude
    sign = _pole_tilt_sign(s)
    assert sign == 1.0  # README: a positive pole angle tilts the top toward +x
    # Pendulum on an accelerating cart, at rest relative to it: m l cos θ a = m g l sin θ.
    expected = sign * math.atan(a / g)
    # 1e-9 rad: root finder to 1e-15; the rest is RNEA rounding (~1e-15).
    assert abs(_static_shape_1d(s, a) - expected) <= 1e-9


@pytest.mark.parametrize("a", [0.5, 2.0])
def test_cartpole_exact_plan_of_constant_acceleration_leans_constantly(a):
    s = system("cartpole")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)  # it is moving at the window start
        p = plan(s, ConstantAcceleration(a))
    inside = (p.t >= 0.0) & (p.t <= p.duration)
    # 1e-9 rad: the window tails are ε = 1e-10 of the solution's size (measured 7e-15).
    np.testing.assert_allclose(p.q_s[inside, 0], math.atan(a / s.gravity_magnitude), rtol=0, atol=1e-9)
    # 1e-6 m over a ~270 m motion: tracking exact to the window tails (measured 4.5e-9 m at a = 2).
    assert p.rmse_m <= 1e-6


def test_cartpole_K0_is_the_first_order_static_map():
    s = system("cartpole")
    g = s.gravity_magnitude
    K0 = float(linearize(s).K0[0, 0])
    rel = {}
    for a in (0.01, 0.1):
        exact = _static_shape_1d(s, a)
        rel[a] = abs(K0 * a - exact) / abs(exact)
        # atan(x) = x − x³/3 + …: relative difference (a/g)²/3 to 1e-3 (next term ~(a/g)² / 5 of it).
        assert rel[a] == pytest.approx((a / g) ** 2 / 3, rel=1e-3)
    # Quadratic: 10× the acceleration, 100× the relative difference (measured 100.0).
    assert 90 <= rel[0.1] / rel[0.01] <= 110


def test_ballbot_gain_is_ball_radius_times_checker_gain():
    s = system("ballbot")
    K_check = np.array(shapeplan.check(s)["viii"].evidence["K_qs_to_qddx"])
    # Closed form m_b g l / ((m_w + m_b) r² + I_w + m_b r l) = 79.58 rad/s² of the decoupled ball angle per rad
    # of lean, to its 4 digits.
    np.testing.assert_allclose(np.abs(np.diag(K_check)), 79.58, atol=5e-3)
    K = linearize(s).K
    # Static shape: ÿ = C_x q̈_x, so K_y = C_x K_qx exactly; C_x = r diag(1, −1) carries the axis signs.
    np.testing.assert_allclose(K, s.C_x @ K_check, rtol=1e-6, atol=1e-6 * np.abs(K).max())
    np.testing.assert_allclose(np.abs(K), BALL_RADIUS * np.abs(K_check), rtol=1e-6, atol=1e-6 * np.abs(K).max())


def test_ballbot_K0_is_the_first_order_static_map():
    s = system("ballbot")
    K0 = linearize(s).K0
    z = np.zeros((1, 2))
    rel = {}
    for a in (0.01, 0.1):
        acc = np.array([a, 0.5 * a])  # both axes at once, unequal
        sol = root(lambda q: output_constraint(s, q[None], z, z).output_acceleration()[0] - acc, K0 @ acc, tol=1e-14)
        # The static shape solves the constraint to rounding (measured 1e-17 m/s²).
        assert np.abs(output_constraint(s, sol.x[None], z, z).output_acceleration()[0] - acc).max() <= 1e-12
        rel[a] = np.linalg.norm(K0 @ acc - sol.x) / np.linalg.norm(sol.x)
    # First order: the relative difference is O(a²) (measured 4.1e-7 and 4.1e-5, ratio 100.0).
    assert rel[0.01] <= 1e-6
    assert 90 <= rel[0.1] / rel[0.01] <= 110


# ----------------------------------------------------- 2. exact method, independently judged


@pytest.mark.parametrize("motion", MOTIONS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_exact_plan_tracks_through_independent_dynamics(robot, motion):
    s = system(robot)
    p = cached_plan(robot, motion)
    ts, y, y_d = independent_output(s, p, paper_motion(motion))
    mine = rmse(y, y_d)
    # 1e-5 m: exact tracking; measured ≤ 1.1e-8 m (spline derivatives and integration on a 0.04 s grid).
    assert mine <= 1e-5
    assert p.rmse_m <= 1e-5
    assert abs(p.rmse_m - mine) <= 1e-5
    assert p.success
    if p.periodic:
        # Periodic motions are planned on whole periods starting at 0.
        assert p.t[0] == 0.0
        assert p.t[-1] == pytest.approx(p.duration, abs=1e-9)
    else:
        # Rest-to-rest: pre- and post-actuation windows, decayed to ε at both ends (measured ~1e-12 rad).
        assert p.t[0] < 0.0 and p.t[-1] > p.duration
        assert np.abs(p.q_s[[0, -1]]).max() <= 1e-8
        # Non-causal: the robot leans before the motion starts (measured ≥ 2.5e-5 rad).
        assert np.abs(p.q_s[p.t < 0]).max() > 1e-5


def test_exact_ballbot_line_leans_before_it_moves():
    p = cached_plan("ballbot", "line")
    # Pre-actuation: measured 3.6e-4 rad of lean at t < 0, while the output is still at rest.
    assert np.abs(p.q_s[p.t < 0]).max() > 1e-4
    np.testing.assert_array_equal(p.y_desired[p.t < 0], 0.0)


def test_independent_evaluator_reproduces_a_nonzero_error():
    """The judge above is not blind: on the paper plan (error ~2 cm) it agrees with the planner's."""
    s = system("ballbot")
    p = cached_plan("ballbot", "line", "paper")
    ts, y, y_d = independent_output(s, p, paper_motion("line"))
    # 1 %: the two RMSEs sample the same error on grids of 0.04 s and 0.01 s (measured 1e-3 relative).
    assert rmse(y, y_d) == pytest.approx(p.rmse_m, rel=1e-2)


NOT_AT_REST = Circle(duration=15.0)  # not whole periods, moving at both ends: the faded-forcing path


def test_exact_plan_of_a_motion_not_at_rest_is_exact_inside_the_motion():
    s = system("ballbot")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        p = plan(s, NOT_AT_REST)
    assert not p.periodic
    ts, y, y_d = independent_output(s, p, NOT_AT_REST)
    err = np.linalg.norm(y - y_d, axis=1)
    # 1e-8 m over pre-actuation and the motion (measured 6e-12 m here; the plan's own 4e-14 m).
    assert err[ts <= p.duration].max() <= 1e-8


def test_exact_plan_of_a_motion_not_at_rest_is_exact_over_its_whole_window():
    s = system("ballbot")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        p = plan(s, NOT_AT_REST)
    ts, y, y_d = independent_output(s, p, NOT_AT_REST)
    # Every sample the plan returns is claimed exact: 1e-8 m, as for the other exact plans.
    assert np.linalg.norm(y - y_d, axis=1).max() <= 1e-8
    assert p.max_error_m <= 1e-8


# ---------------------------------------------------------- 3. the paper method, ballbot


@pytest.mark.parametrize("motion", sorted(PAPER_RMSE))
def test_paper_tied_error_is_the_papers(motion):
    p = cached_plan("ballbot", motion, "paper")
    paper = PAPER_RMSE[motion]
    # The paper's method, on the paper's robot and motions, lands within 20 % above the paper's table
    # (17 % on the line, 12 % on join-circle-leave): the same constant maps fitted to the same cost; the
    # paper's MATLAB model and fit grid are not published, and this error is the physical one.
    assert paper <= p.rmse_m <= 1.2 * paper
    assert p.rmse_m == pytest.approx(TIED_RMSE[motion], rel=1e-4)  # regression value, see TIED_RMSE
    # Tied maps: one map, so the internal error is the physical one.
    np.testing.assert_array_equal(p.K[0], p.K[1])
    np.testing.assert_array_equal(p.K[0], p.K[2])
    assert p.internal_rmse_m == p.rmse_m


def test_paper_circle_leans_as_the_constant_lean():
    K0 = linearize(system("ballbot")).K0
    # On the circle |ÿ_d| = R ω² always: the constant lean |K0 ÿ_d| ≈ 1.34°.
    expected = np.linalg.norm(K0 @ np.array([CIRCLE_R * CIRCLE_W**2, 0.0]))
    p = cached_plan("ballbot", "circle", "paper")
    # 10 %: the physics is K0 R ω² to first order (measured 1.328° against 1.343°).
    assert peak_lean(p.q_s) == pytest.approx(expected, rel=0.1)
    assert math.degrees(expected) == pytest.approx(1.33, abs=0.02)


def test_paper_figure8_peak_lean_is_K0_times_peak_acceleration():
    K0 = linearize(system("ballbot")).K0
    p = cached_plan("ballbot", "figure8", "paper")
    expected = peak_lean(paper_motion("figure8").evaluate(p.t, 2) @ K0.T)
    # 10 % (measured 2.697° against 2.729°).
    assert peak_lean(p.q_s) == pytest.approx(expected, rel=0.1)


@pytest.mark.parametrize("motion", ["circle", "figure8"])
def test_paper_peak_lean_matches_exact(motion):
    paper = cached_plan("ballbot", motion, "paper")
    exact = cached_plan("ballbot", motion)
    # 10 % (measured: circle 1.3279° vs 1.3278°, figure-8 2.697° vs 2.697°).
    assert peak_lean(paper.q_s) == pytest.approx(peak_lean(exact.q_s), rel=0.1)


def test_paper_free_maps_are_degenerate_on_the_circle():
    """The paper as written: three free maps fit cost (22) with derivatives the shape does not have."""
    traj = paper_motion("circle")
    free = cached_plan("ballbot", "circle", "paper", maps="free")
    tied = cached_plan("ballbot", "circle", "paper")
    # Internal error far below physical (measured 1.7e-9 m against 0.226 m; factor 1e8).
    assert free.internal_rmse_m < free.rmse_m / 1000
    # The physical plan is far worse than the tied one (measured 0.226 m against 1.9e-5 m).
    assert free.rmse_m > 100 * tied.rmse_m
    # Why: the free map's shape velocity K_q̇ y⁽³⁾ is not the time derivative of q_s = K_q ÿ
    # (measured: off by 530 % of its size).
    claimed = traj.evaluate(free.t, 3) @ free.K[1].T
    assert np.abs(claimed - free.dq_s).max() > 0.5 * np.abs(free.dq_s).max()
    # Whereas the plan's own dq_s is the true derivative of q_s (spline check, measured ~1e-12 relative).
    true = make_interp_spline(free.t, free.q_s, k=7)(free.t, 1)
    np.testing.assert_allclose(free.dq_s, true, rtol=0, atol=1e-8 * np.abs(free.dq_s).max())


# ------------------------------------------------------ 4. no optimiser accidents (tied)


def _rel(A, B) -> float:
    return float(np.abs(np.asarray(A) - B).max() / np.abs(B).max())


def test_paper_tied_fit_does_not_depend_on_output_sample_period():
    base, coarse = paper_line(), paper_line(dt=0.02)
    # The map is fitted on its own grid: < 1e-3 relative (measured 0: identical).
    assert _rel(coarse.K[0], base.K[0]) < 1e-3
    # The RMSE only changes by the sampling of the same error (measured 3e-4 relative).
    assert coarse.rmse_m == pytest.approx(base.rmse_m, rel=1e-2)


@pytest.mark.filterwarnings("ignore::shapeplan.planning.planner.InitialStateWarning")  # the circle starts moving
@pytest.mark.parametrize("motion", ["line", "circle"])
def test_paper_tied_fit_does_not_depend_on_its_grid(motion, monkeypatch):
    # The squared position error is summed by the trapezoid rule: the default grid (41 nodes on the
    # line, 81 on the circle) and one of 257 nodes give the same plan. With equal weights, ends
    # included, the line's error moved by 4e-5 of itself between 64 and 256 nodes.
    import shapeplan.planning.paper_method as paper_method

    s = system("ballbot")
    default = plan(s, paper_motion(motion), "paper")
    monkeypatch.setattr(paper_method, "MIN_FIT_NODES", 257)
    fine = plan(s, paper_motion(motion), "paper")
    # measured 4e-8 (line) and 3e-8 (circle) relative; the maps 3e-7 and 1e-10
    assert fine.rmse_m == pytest.approx(default.rmse_m, rel=1e-6)
    assert _rel(fine.K[0], default.K[0]) < 3e-6


@pytest.mark.parametrize("scale", [0.5, 2.0])
def test_paper_tied_fit_is_units_invariant(scale):
    base = paper_line()
    p = paper_line(**_line_kw(goal=(2.0 * scale, 2.0 * scale)))
    # K barely moves when the motion is scaled (measured 7.7e-5 at 0.5, 3.1e-4 at 2).
    assert _rel(p.K[0], base.K[0]) < 1e-3
    # The error scales with the motion, to 1 % (measured 0.02 % and 0.08 %: the lean is ~1°, nearly linear).
    assert p.rmse_m / scale == pytest.approx(base.rmse_m, rel=1e-2)


def test_paper_tied_fit_is_translation_invariant():
    base = paper_line()
    p = paper_line(**_line_kw(start=(1.0, 1.0), goal=(3.0, 3.0)))
    # Kinetic symmetry: the dynamics do not see where the robot is (measured 2.3e-6 and 1e-12 relative).
    assert _rel(p.K[0], base.K[0]) < 1e-4
    assert p.rmse_m == pytest.approx(base.rmse_m, rel=1e-6)


def test_paper_tied_fit_respects_the_mirror_symmetry():
    base = paper_line()
    p = paper_line(**_line_kw(goal=(2.0, -2.0)))
    # Mirroring y → −y flips lean_x: K' = D K D, D = diag(1, −1) (measured 2.3e-6 relative).
    D = np.diag([1.0, -1.0])
    assert _rel(p.K[0], D @ base.K[0] @ D) < 1e-4
    assert p.rmse_m == pytest.approx(base.rmse_m, rel=1e-6)


# ---------------------------------------------------------------------- 5. save / load


SUMMARY_KEYS = {
    "robot", "motion", "method", "success", "rmse_m", "max_error_m", "internal_rmse_m",
    "internal_max_error_m", "max_shape_rad", "max_torque", "plan_time_s", "iterations", "message", "duration_s",
}


@pytest.mark.parametrize("which", [("ballbot", "line", "exact", "tied"), ("ballbot", "circle", "paper", "free")])
def test_shape_plan_save_load_round_trip_is_exact(tmp_path, which):
    robot, motion, method, maps = which
    p = cached_plan(robot, motion, method, maps)
    q = ShapePlan.load(p.save(tmp_path / "plan.npz"))
    for f in dataclasses.fields(ShapePlan):
        a, b = getattr(p, f.name), getattr(q, f.name)
        if isinstance(a, np.ndarray):
            assert b.shape == a.shape and b.dtype == a.dtype, f.name
            assert np.array_equal(a, b), f.name
        else:
            assert type(b) is type(a) and b == a, f.name
    assert q.summary() == p.summary()
    assert set(p.summary()) == SUMMARY_KEYS


# --------------------------------------------------------------------------- 6. torques


@pytest.mark.parametrize("robot", ROBOTS)
def test_exact_plan_torques_are_inverse_dynamics_and_shape_rows_vanish(robot):
    s = system(robot)
    p = cached_plan(robot, "circle")
    m = s.m
    # (i): the inputs are the external rows' generalized forces.
    np.testing.assert_array_equal(s.actuation, np.vstack([np.eye(m), np.zeros((s.n - m, m))]))
    scale = np.abs(p.tau).max()
    gen = s.inverse_dynamics(p.q, p.dq, p.ddq)
    # Same function the planner uses: equal to rounding.
    np.testing.assert_allclose(p.tau, gen[:, :m], rtol=0, atol=1e-12 * scale)
    # Zero generalized force on the unactuated shape rows: 1e-6 of the torque (measured ≤ 2e-14).
    assert np.abs(gen[:, m:]).max() <= 1e-6 * scale
    # Independently, Pinocchio's RNEA in the full coordinates mapped by P: Pᵀ rnea(q, P q̇, P q̈).
    model, data, P = s.model, s.model.createData(), s.P
    Q = s.to_configuration(p.q)
    idx = np.arange(0, p.t.size, 10)
    direct = np.array([P.T @ pin.rnea(model, data, Q[i], P @ p.dq[i], P @ p.ddq[i]) for i in idx])
    np.testing.assert_allclose(p.tau[idx], direct[:, :m], rtol=0, atol=1e-9 * scale)
    assert np.abs(direct[:, m:]).max() <= 1e-6 * scale


# -------------------------------------------------------------------------- 7. refusals


def test_wrong_actuation_is_refused_naming_the_property():
    s = shapeplan.load("cartpole", actuated=["pole"])  # the pole pushed, the cart passive: (i) fails
    with pytest.raises(PropertyError, match=r"property \(i\)") as info:
        plan(s, paper_motion("line"))
    assert info.value.property_id == "i"


def test_trajectory_of_wrong_dimension_is_refused():
    with pytest.raises(ShapeplanError, match="2-dimensional"):
        plan(system("ballbot"), Nonic(0.0, 1.0, 10.0))


def test_unknown_method_is_refused_naming_the_valid_ones():
    with pytest.raises(ValueError, match=r"exact.*paper"):
        plan(system("ballbot"), paper_motion("line"), method="nope")


@pytest.mark.parametrize("method", ["exact", "paper"])
def test_circle_warns_that_it_starts_moving(method):
    with pytest.warns(InitialStateWarning, match="moving"):
        plan(system("ballbot"), paper_motion("circle"), method)


@pytest.mark.parametrize("method", ["exact", "paper"])
def test_rest_to_rest_line_does_not_warn(method):
    with warnings.catch_warnings():
        warnings.simplefilter("error", InitialStateWarning)
        plan(system("ballbot"), paper_motion("line"), method)


def test_paper_fit_integration_operator_matches_the_judging_integrator():
    # The fit's cached unit-interval operator, scaled by T², must be the same linear map as
    # integrate_twice, which judges every plan (quintic spline; agreement to rounding).
    from shapeplan.planning.integration import double_integration_operator as _double_integration_operator
    from shapeplan.planning.integration import integrate_twice

    rng = np.random.default_rng(3)
    for duration, n in ((10.0, 64), (37.3, 150)):
        t = np.linspace(0.0, duration, n)
        a = rng.standard_normal((n, 2))
        expected = integrate_twice(t, a, np.zeros(2), np.zeros(2))[0]
        np.testing.assert_allclose(_double_integration_operator(t) @ a, expected, atol=1e-10 * np.abs(expected).max())
