"""Tests of shapeplan.planning.trajectories against closed forms, finite differences and boundary conditions."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from shapeplan.errors import TrajectoryError
from shapeplan.planning.trajectories import (
    PAPER_MOTIONS,
    Circle,
    FigureEight,
    Nonic,
    NonicBlend,
    NonicSpline,
    Piecewise,
    Trajectory,
    join_circle_leave,
    paper_motion,
)
from shapeplan.planning import trajectories as trajectories_module

OMEGA = math.pi / 10


def random_state(rng, dim=2, scale=1.0):
    return scale * rng.normal(size=(5, dim))


def all_trajectories():
    """One of each kind, with a label; the FD test walks them all."""
    rng = np.random.default_rng(7)
    blend = NonicBlend(random_state(rng), random_state(rng), 3.0)
    a = NonicBlend(random_state(rng), random_state(rng), 2.0)
    b = NonicBlend(a.goal, random_state(rng), 4.0)
    return {
        "nonic": Nonic((0.0, 0.0), (2.0, 2.0), 10.0),
        "nonic-t0": Nonic((1.0, -1.0, 0.5), (0.0, 2.0, 1.5), 8.0, t0=2.0),
        "blend": blend,
        "circle": Circle(),
        "figure8": FigureEight(),
        "piecewise": Piecewise([a, b]),
        "join-circle-leave": join_circle_leave(),
        "spline": NonicSpline([(0.0, 0.0), (2.0, 0.0), (3.0, 1.0), (3.0, 3.0), (1.0, 2.5)]),
        "spline-1d": NonicSpline([0.0, 1.0, -0.5, 2.0], times=[0.0, 2.0, 3.0, 6.0]),
        "selection": FigureEight().select([1]),
    }


# ------------------------------------------------------------------------ contract


@pytest.mark.parametrize("name", list(all_trajectories()))
def test_contract_shapes(name):
    traj = all_trajectories()[name]
    assert isinstance(traj, Trajectory)
    t = np.linspace(-1.0, traj.duration + 1.0, 7)
    for order in range(5):
        assert traj.evaluate(t, order).shape == (7, traj.dim)
    assert traj.evaluate(0.5).shape == (1, traj.dim)
    assert traj.derivatives(t).shape == (5, 7, traj.dim)
    assert traj.derivatives(t, max_order=2).shape == (3, 7, traj.dim)
    np.testing.assert_array_equal(traj.derivatives(t)[3], traj.evaluate(t, 3))


@pytest.mark.parametrize("name", list(all_trajectories()))
def test_analytic_derivatives_match_finite_differences(name):
    """d/dt of order k-1 by central differences (step 1e-4 s) equals order k, to 1e-6 relative."""
    traj = all_trajectories()[name]
    h = 1e-4
    rng = np.random.default_rng(3)
    # Inside the window, and a little outside to cover the natural continuation.
    t = np.concatenate([rng.uniform(0.0, traj.duration, 40), [-0.5, traj.duration + 0.5]])
    for order in range(1, 5):
        fd = (traj.evaluate(t + h, order - 1) - traj.evaluate(t - h, order - 1)) / (2 * h)
        exact = traj.evaluate(t, order)
        tol = 1e-6 * max(1.0, np.abs(exact).max())
        np.testing.assert_allclose(fd, exact, rtol=0, atol=tol, err_msg=f"{name} order {order}")


def test_bad_times_and_orders_are_refused():
    traj = Circle()
    with pytest.raises(TrajectoryError, match="finite"):
        traj.evaluate([0.0, np.nan])
    with pytest.raises(TrajectoryError, match="shape"):
        traj.evaluate(np.zeros((2, 2)))
    for order in (5, -1, 1.5, True):
        with pytest.raises(TrajectoryError, match="order"):
            traj.evaluate(0.0, order)
    with pytest.raises(TrajectoryError, match="max_order"):
        traj.derivatives(0.0, max_order=5)


def test_select_restricts_components():
    traj = Nonic((1.0, 2.0, 3.0), (4.0, 5.0, 6.0), 5.0)
    t = np.linspace(0.0, 5.0, 11)
    x = traj.select([0])
    assert x.dim == 1 and x.duration == 5.0 and x.period is None
    np.testing.assert_array_equal(x.evaluate(t, 2), traj.evaluate(t, 2)[:, [0]])
    np.testing.assert_array_equal(traj.component([2, 0]).evaluate(t), traj.evaluate(t)[:, [2, 0]])
    assert traj.select(1).dim == 1
    assert Circle().select([0]).period == pytest.approx(20.0)
    with pytest.raises(TrajectoryError, match="0..2"):
        traj.select([3])
    with pytest.raises(TrajectoryError, match="at least one"):
        traj.select([])


def test_frozen():
    traj = Nonic((0.0,), (1.0,), 1.0)
    with pytest.raises(AttributeError):
        traj.duration = 2.0
    with pytest.raises(ValueError):
        traj.start[0] = 3.0


# ---------------------------------------------------------------------- polynomials


def test_nonic_boundary_conditions():
    start, goal, T = np.array([0.5, -1.0]), np.array([2.0, 3.0]), 7.0
    traj = Nonic(start, goal, T)
    d = traj.derivatives([0.0, T])
    np.testing.assert_allclose(d[0, 0], start, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d[0, 1], goal, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d[1:], 0.0, rtol=0, atol=1e-12)
    # Closed form of the blend at the midpoint: b(1/2) = 1/2, b'(1/2) = 315/128.
    np.testing.assert_allclose(traj.evaluate(T / 2)[0], (start + goal) / 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(T / 2, 1)[0], (goal - start) * 315 / 128 / T, rtol=1e-12)


def test_nonic_t0_rests_then_moves_and_holds_outside():
    traj = Nonic((1.0,), (3.0,), 10.0, t0=4.0)
    t = np.array([-2.0, 0.0, 3.9, 4.0, 7.0, 10.0, 12.0])
    x = traj.evaluate(t)[:, 0]
    np.testing.assert_allclose(x, [1, 1, 1, 1, 2, 3, 3], rtol=0, atol=1e-12)
    for order in range(1, 5):
        np.testing.assert_array_equal(traj.evaluate([-2.0, 2.0, 11.0], order), 0.0)
    with pytest.raises(TrajectoryError, match="t0"):
        Nonic((0.0,), (1.0,), 2.0, t0=2.0)
    with pytest.raises(TrajectoryError, match="same shape"):
        Nonic((0.0, 0.0), (1.0,), 2.0)
    with pytest.raises(TrajectoryError, match="duration"):
        Nonic((0.0,), (1.0,), 0.0)


def test_nonic_blend_matches_boundary_states():
    rng = np.random.default_rng(11)
    for dim, T in ((1, 0.5), (2, 15.0), (3, 60.0)):
        start, goal = random_state(rng, dim, 3.0), random_state(rng, dim, 3.0)
        traj = NonicBlend(start, goal, T)
        d = traj.derivatives([0.0, T])
        for k in range(5):
            np.testing.assert_allclose(d[k, 0], start[k], rtol=1e-12, atol=1e-12 * np.abs(start[k]).max())
            np.testing.assert_allclose(d[k, 1], goal[k], rtol=1e-12, atol=1e-12 * np.abs(goal[k]).max())


def test_short_blends_far_from_origin_join_exactly():
    """Given boundary states come back exactly at the ends, so a chain of short blends is C⁴."""
    rng = np.random.default_rng(4)
    states = [random_state(rng) for _ in range(4)]
    for state in states:
        state[0] += (100.0, -50.0)
    pieces = [NonicBlend(a, b, 0.1) for a, b in zip(states[:-1], states[1:])]
    traj = Piecewise(pieces)
    assert traj.continuity == 4
    np.testing.assert_array_equal(traj.derivatives(0.1)[:, 0], states[1])


def test_nonic_blend_between_rest_states_is_the_nonic():
    a, b = np.zeros((5, 2)), np.zeros((5, 2))
    b[0] = (2.0, 2.0)
    t = np.linspace(0.0, 10.0, 21)
    np.testing.assert_allclose(
        NonicBlend(a, b, 10.0).derivatives(t), Nonic((0.0, 0.0), (2.0, 2.0), 10.0).derivatives(t), rtol=0, atol=1e-12
    )


def test_nonic_blend_continues_with_taylor_polynomial():
    rng = np.random.default_rng(5)
    start, goal = random_state(rng), random_state(rng)
    traj = NonicBlend(start, goal, 2.0)
    tau = 0.7
    expected = sum(goal[i] * tau**i / math.factorial(i) for i in range(5))
    np.testing.assert_allclose(traj.evaluate(2.0 + tau)[0], expected, rtol=1e-13)
    np.testing.assert_allclose(traj.evaluate(-tau, 4)[0], start[4], rtol=1e-13)


def test_nonic_blend_bad_shapes():
    with pytest.raises(TrajectoryError, match=r"\(5, dim\)"):
        NonicBlend(np.zeros((4, 2)), np.zeros((4, 2)), 1.0)
    with pytest.raises(TrajectoryError, match="same shape"):
        NonicBlend(np.zeros((5, 2)), np.zeros((5, 3)), 1.0)


# ----------------------------------------------------------------- periodic motions


def test_circle_formula_period_and_continuation():
    traj = Circle()
    assert traj.dim == 2 and traj.duration == 20.0
    assert traj.period == pytest.approx(20.0, rel=1e-15)
    t = np.linspace(-10.0, 50.0, 61)  # beyond the window on both sides
    R, w = 2.0, OMEGA
    expected = np.column_stack([R * np.sin(w * t), R * (1 - np.cos(w * t))])
    np.testing.assert_allclose(traj.evaluate(t), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(t, 2), -w**2 * (expected - (0.0, R)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(t + traj.period), traj.evaluate(t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(0.0, 1)[0], (R * w, 0.0), rtol=0, atol=1e-15)
    shifted = Circle(1.0, -2.0, 3.0, center=(5.0, 6.0))
    np.testing.assert_allclose(shifted.evaluate(0.0)[0], (5.0, 5.0), atol=1e-15)
    assert shifted.period == pytest.approx(math.pi)
    with pytest.raises(TrajectoryError, match="radius"):
        Circle(radius=-1.0)
    with pytest.raises(TrajectoryError, match="omega"):
        Circle(omega=0.0)


def test_figure_eight_formula_and_period():
    traj = FigureEight()
    t = np.linspace(-5.0, 45.0, 51)
    np.testing.assert_allclose(
        traj.evaluate(t), np.column_stack([4 * np.sin(np.pi * t / 20), 4 * np.sin(np.pi * t / 10)]), atol=1e-12
    )
    np.testing.assert_allclose(
        traj.evaluate(t, 3),
        np.column_stack([-4 * (np.pi / 20) ** 3 * np.cos(np.pi * t / 20), -4 * (np.pi / 10) ** 3 * np.cos(np.pi * t / 10)]),
        atol=1e-12,
    )
    assert traj.period == pytest.approx(40.0, rel=1e-12)
    np.testing.assert_allclose(traj.evaluate(t + 40.0, 2), traj.evaluate(t, 2), atol=1e-12)
    assert FigureEight(wx=2.0, wy=3.0).period == pytest.approx(2 * math.pi)
    assert FigureEight(wx=1.0, wy=math.sqrt(2.0)).period is None


# --------------------------------------------------------------------- composition


def test_join_circle_leave_paper_numbers():
    traj = join_circle_leave()
    assert traj.duration == pytest.approx(46.0, rel=1e-14)
    assert traj.continuity == 4
    np.testing.assert_allclose(traj.times, [0.0, 8.0, 38.0], rtol=1e-14)
    a = traj.pieces[1].center[0]  # the approach: rest points on the tangents, `a` from the circle
    assert 0.39 * 2 * OMEGA * 8.0 < a < 0.45 * 2 * OMEGA * 8.0  # inside the window of monotone speed
    np.testing.assert_allclose(traj.evaluate(0.0)[0], (0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(8.0)[0], (a, 0.0), atol=1e-12)  # join: the lowest point
    np.testing.assert_allclose(traj.evaluate(8.0, 1)[0], (2 * OMEGA, 0.0), atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(38.0)[0], (a, 4.0), atol=1e-12)  # leave: diametrically opposite
    np.testing.assert_allclose(traj.evaluate(38.0, 1)[0], (-2 * OMEGA, 0.0), atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(46.0)[0], (0.0, 4.0), atol=1e-12)  # back along the top tangent
    np.testing.assert_allclose(traj.derivatives(46.0)[1:], 0.0, atol=1e-12)
    np.testing.assert_allclose(traj.derivatives(0.0)[1:], 0.0, atol=1e-12)
    # On the circle (1.5 revolutions): x = a + 2 sin ωt, y = 2 - 2 cos ωt in circle time.
    t = np.linspace(8.0, 38.0, 31)
    tc = t - 8.0
    np.testing.assert_allclose(
        traj.evaluate(t), np.column_stack([a + 2 * np.sin(OMEGA * tc), 2 - 2 * np.cos(OMEGA * tc)]), atol=1e-12
    )
    # At rest before 0 and after 46 s.
    np.testing.assert_allclose(traj.derivatives([-5.0, 70.0])[0], [(0.0, 0.0), (0.0, 4.0)], atol=1e-12)
    np.testing.assert_allclose(traj.derivatives([-5.0, 70.0])[1:], 0.0, atol=1e-12)


@pytest.mark.parametrize("params", [{}, {"omega": -OMEGA}, {"radius": 1.0, "omega": 0.5, "blend": 5.0},
                                    {"revolutions": 1.0}])
def test_join_circle_leave_blends_run_along_the_tangents_without_loops(params):
    traj = join_circle_leave(**params)
    circle = traj.pieces[1]
    a, speed = abs(circle.center[0]), circle.radius * abs(circle.omega)
    for k, (t0, t1) in enumerate([(0.0, traj.times[1]), (traj.times[2], traj.duration)]):
        t = np.linspace(t0, t1, 8001)
        v = np.linalg.norm(traj.evaluate(t, 1), axis=1)
        rises = np.diff(v) if k == 0 else -np.diff(v)
        assert rises.min() >= -1e-12 * speed, (k, rises.min())  # speed 0 -> R|ω| (join), R|ω| -> 0 (leave)
        rest, end = traj.evaluate([t0 if k == 0 else t1, t1 if k == 0 else t0])
        tangent = traj.evaluate(t1 if k == 0 else t0, 1)[0] / speed
        np.testing.assert_allclose(rest, end - (1 if k == 0 else -1) * a * tangent, atol=1e-12)  # on the tangent
        # No loop: along the tangent the path moves forward only, between the rest point and the circle ...
        along = (traj.evaluate(t) - end) @ tangent
        lo, hi = (-a, 0.0) if k == 0 else (0.0, a)
        assert along.min() >= lo - 1e-9 and along.max() <= hi + 1e-9
        assert np.diff(along).min() >= -1e-12
        # ... and bends onto the circle on its inner side, never crossing the tangent line.
        across = (traj.evaluate(t) - end) @ np.array([-tangent[1], tangent[0]]) * np.sign(circle.omega)
        assert across.min() >= -1e-9 and across.max() < 0.25 * circle.radius


def test_join_circle_leave_is_c4_at_every_join():
    traj = join_circle_leave()
    for k, tj in enumerate(traj.times[1:], start=1):
        left = traj.pieces[k - 1].derivatives(tj - traj.times[k - 1])
        right = traj.pieces[k].derivatives(0.0)
        np.testing.assert_allclose(left, right, rtol=0, atol=1e-9)
        # Through the composite itself, just either side of the join.
        eps = 1e-10
        np.testing.assert_allclose(traj.derivatives(tj - eps), traj.derivatives(tj + eps), rtol=0, atol=1e-9)


def test_join_circle_leave_general_geometry():
    traj = join_circle_leave(radius=1.0, omega=0.5, blend=6.0, revolutions=2.5, approach=0.5)
    T_circle = 2.5 * 2 * math.pi / 0.5
    assert traj.duration == pytest.approx(12.0 + T_circle)
    np.testing.assert_allclose(traj.evaluate(0.0)[0], (0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(6.0)[0], (0.5, 0.0), atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(6.0 + T_circle)[0], (0.5, 2.0), atol=1e-12)
    np.testing.assert_allclose(traj.evaluate(traj.duration)[0], (0.0, 2.0), atol=1e-12)
    # A whole number of turns leaves at the bottom and rests further along +x.
    one = join_circle_leave(revolutions=1.0)
    a = one.pieces[1].center[0]
    np.testing.assert_allclose(one.evaluate(one.duration)[0], (2 * a, 0.0), atol=1e-12)
    with pytest.raises(TrajectoryError, match="approach must be positive"):
        join_circle_leave(approach=-1.0)


def _blends_sharing_up_to(order):
    """Two NonicBlends whose join agrees in derivatives 0..order only."""
    rng = np.random.default_rng(2)
    mid = random_state(rng)
    first = NonicBlend(np.zeros((5, 2)), mid, 2.0)
    mid2 = mid.copy()
    mid2[order + 1] += 0.3
    second = NonicBlend(mid2, np.zeros((5, 2)), 3.0)
    return first, second


def test_piecewise_c3_join_refused_unless_accepted():
    a, b = _blends_sharing_up_to(3)
    with pytest.raises(TrajectoryError, match=r"join 1 at t = 2 s.*4th") as info:
        Piecewise([a, b])
    assert "min_continuity=3" in str(info.value) and "0.3" in str(info.value)
    traj = Piecewise([a, b], min_continuity=3)
    assert traj.continuity == 3 and traj.duration == pytest.approx(5.0)


def test_piecewise_c2_join_needs_min_continuity_2():
    a, b = _blends_sharing_up_to(2)
    with pytest.raises(TrajectoryError, match=r"join 1.*3rd derivative \(jerk\).*min_continuity=2"):
        Piecewise([a, b])
    with pytest.raises(TrajectoryError, match="jerk"):
        Piecewise([a, b], min_continuity=3)
    assert Piecewise([a, b], min_continuity=2).continuity == 2


def test_piecewise_c1_join_always_refused():
    a, b = _blends_sharing_up_to(1)
    with pytest.raises(TrajectoryError, match=r"join 1.*2nd derivative \(acceleration\).*cannot be accepted"):
        Piecewise([a, b], min_continuity=2)
    with pytest.raises(TrajectoryError, match="min_continuity must be"):
        Piecewise([a, a], min_continuity=1)


def test_piecewise_explicit_times_and_validation():
    hold = Nonic((0.0, 0.0), (0.0, 0.0), 1.0)
    move = Nonic((0.0, 0.0), (1.0, 2.0), 4.0)
    # The hold piece is only 1 s long; it keeps holding in its 3 s slot.
    traj = Piecewise([hold, move], times=[0.0, 3.0])
    assert traj.duration == pytest.approx(7.0)
    np.testing.assert_allclose(traj.evaluate([2.0, 5.0, 9.0]), [(0, 0), (0.5, 1.0), (1.0, 2.0)], atol=1e-12)
    with pytest.raises(TrajectoryError, match="start at 0"):
        Piecewise([hold, move], times=[1.0, 3.0])
    with pytest.raises(TrajectoryError, match="strictly increasing"):
        Piecewise([hold, move], times=[0.0, 0.0])
    with pytest.raises(TrajectoryError, match="one dim"):
        Piecewise([hold, Nonic((0.0,), (1.0,), 1.0)])
    with pytest.raises(TrajectoryError, match="position"):
        Piecewise([hold, Nonic((1.0, 0.0), (1.0, 0.0), 1.0)])


# -------------------------------------------------------------------- nonic spline

POINTS = np.array([(0.0, 0.0), (2.0, 0.0), (3.0, 1.0), (3.0, 3.0), (1.0, 2.5)])


def _peaks(traj, n=20001):
    t = np.linspace(0.0, traj.duration, n)
    return np.linalg.norm(traj.evaluate(t, 1), axis=1).max(), np.linalg.norm(traj.evaluate(t, 2), axis=1).max()


def test_spline_interpolates_and_rests_at_ends():
    traj = NonicSpline(POINTS)
    assert traj.times[0] == 0.0 and np.all(np.diff(traj.times) > 0)
    np.testing.assert_allclose(traj.evaluate(traj.times), POINTS, rtol=0, atol=1e-9)
    np.testing.assert_allclose(traj.derivatives([0.0, traj.duration])[1:], 0.0, rtol=0, atol=1e-9)
    # Holds its ends outside the window.
    np.testing.assert_allclose(traj.evaluate([-3.0, traj.duration + 3.0]), POINTS[[0, -1]], atol=1e-9)
    # Chord-length allocation: knot intervals proportional to the distances.
    chords = np.linalg.norm(np.diff(POINTS, axis=0), axis=1)
    np.testing.assert_allclose(np.diff(traj.times) / chords, traj.times[1] / chords[0], rtol=1e-12)


def test_spline_is_c4_at_interior_knots():
    traj = NonicSpline(POINTS)
    eps = 1e-9
    for tk in traj.times[1:-1]:
        left, right = traj.derivatives(tk - eps), traj.derivatives(tk + eps)
        np.testing.assert_allclose(left, right, rtol=0, atol=1e-6 * max(1.0, np.abs(left).max()))


@pytest.mark.parametrize(("max_speed", "max_acceleration"), [(0.5, 0.5), (2.0, 0.05), (0.1, 10.0)])
def test_spline_respects_limits_with_one_active(max_speed, max_acceleration):
    traj = NonicSpline(POINTS, max_speed=max_speed, max_acceleration=max_acceleration)
    v, a = _peaks(traj)
    assert v <= max_speed * (1 + 1e-9)
    assert a <= max_acceleration * (1 + 1e-9)
    assert v >= 0.98 * max_speed or a >= 0.98 * max_acceleration
    assert traj.peak_speed == pytest.approx(v, rel=1e-6)
    assert traj.peak_acceleration == pytest.approx(a, rel=1e-6)


def test_two_point_spline_is_the_nonic():
    t = np.linspace(0.0, 10.0, 41)
    spline = NonicSpline([(0.0, 0.0), (2.0, 2.0)], times=[0.0, 10.0])
    np.testing.assert_allclose(spline.derivatives(t), Nonic((0.0, 0.0), (2.0, 2.0), 10.0).derivatives(t), atol=1e-10)


def test_spline_bad_inputs_are_refused():
    with pytest.raises(TrajectoryError, match="at least 2"):
        NonicSpline([(0.0, 0.0)])
    with pytest.raises(TrajectoryError, match="waypoint 1 is not finite"):
        NonicSpline([(0.0, 0.0), (np.inf, 0.0), (1.0, 1.0)])
    with pytest.raises(TrajectoryError, match="waypoints 1 and 2 are identical"):
        NonicSpline([(0.0, 0.0), (1.0, 1.0), (1.0, 1.0), (2.0, 0.0)])
    with pytest.raises(TrajectoryError, match="waypoints 0 and 1 are identical"):
        NonicSpline([(1.0, 1.0), (1.0, 1.0)], times=[0.0, 1.0])
    with pytest.raises(TrajectoryError, match="strictly increasing"):
        NonicSpline(POINTS[:3], times=[0.0, 2.0, 2.0])
    with pytest.raises(TrajectoryError, match="start at 0"):
        NonicSpline(POINTS[:3], times=[1.0, 2.0, 3.0])
    with pytest.raises(TrajectoryError, match="one entry per waypoint"):
        NonicSpline(POINTS[:3], times=[0.0, 2.0])
    with pytest.raises(TrajectoryError, match="max_speed"):
        NonicSpline(POINTS, max_speed=0.0)
    with pytest.raises(TrajectoryError, match=r"shape \(K\+1, dim\)"):
        NonicSpline(np.zeros((2, 2, 2)))


# ----------------------------------------------------------------------- registry


def test_registry_names_and_every_entry_builds():
    assert PAPER_MOTIONS == ("line", "circle", "figure8", "join-circle-leave", "waypoints")
    durations = {"line": 10.0, "circle": 20.0, "figure8": 40.0, "join-circle-leave": 46.0}
    for name in PAPER_MOTIONS:
        traj = paper_motion(name)
        assert isinstance(traj, Trajectory) and traj.dim == 2
        if name in durations:
            assert traj.duration == pytest.approx(durations[name], rel=1e-12)


def test_registry_defaults_and_params():
    line = paper_motion("line")
    np.testing.assert_allclose(line.evaluate(10.0)[0], (2.0, 2.0), atol=1e-12)
    np.testing.assert_allclose(line.evaluate(0.0)[0], (0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(paper_motion("line", goal=(1.0, 0.0), duration=4.0).evaluate(4.0)[0], (1.0, 0.0))
    assert paper_motion("circle", radius=1.0).radius == 1.0
    assert paper_motion("waypoints", points=[(0.0, 0.0), (1.0, 0.0)], max_speed=0.2).peak_speed <= 0.2 + 1e-9


def test_registry_refuses_unknown_names_and_params():
    with pytest.raises(TrajectoryError, match="unknown motion 'square'.*line, circle, figure8"):
        paper_motion("square")
    with pytest.raises(TrajectoryError, match="no parameter 'radius'.*start, goal, duration"):
        paper_motion("line", radius=1.0)


def test_public_names_documented():
    """Every public callable is documented, and every init parameter of a trajectory class is named in its docstring."""
    for name in trajectories_module.__all__:
        obj = getattr(trajectories_module, name)
        if callable(obj):
            assert inspect.getdoc(obj), name
        if inspect.isclass(obj) and issubclass(obj, Trajectory) and obj is not Trajectory:
            doc = inspect.getdoc(obj)
            for param in inspect.signature(obj).parameters:
                assert param in doc, f"{name}.{param} undocumented"
