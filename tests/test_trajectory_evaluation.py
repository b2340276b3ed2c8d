"""The all-orders evaluation of the trajectories against the formulas it replaced.

References, one derivative order at a time: the rest-to-rest blend as a scipy ``BPoly``
(de Casteljau), as Nonic evaluated it; a NonicBlend as the ``BPoly`` of its boundary
states with the 4th-order Taylor continuation outside (the Bernstein form its power form
was converted from; that power form was itself only good to ~1e-12 of the peak); scipy's
``BSpline`` for NonicSpline; ``sin(ωt + kπ/2)`` for the sinusoids; Piecewise dispatch per
piece. Agreement is asked to 1e-13 of each derivative's peak on dense grids that hold the
end points and joins exactly. Blends are also checked against the Hermite polynomial
solved and evaluated in exact rational arithmetic.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from scipy.interpolate import BPoly

from shapeplan.planning.trajectories import (
    MAX_ORDER,
    Circle,
    FigureEight,
    Nonic,
    NonicBlend,
    NonicSpline,
    Piecewise,
    join_circle_leave,
    paper_motion,
)
from shapeplan.planning.trajectories.local_taylor import _centre_derivatives, _LocalTaylor
from shapeplan.planning.trajectories.nonic_spline import _make_spline

RTOL = 1e-13

_BLEND = BPoly(np.repeat([0.0, 1.0], 5)[:, None], [0.0, 1.0])


def reference_nonic(traj: Nonic, t: np.ndarray, order: int) -> np.ndarray:
    move = traj.duration - traj.t0
    s = (t - traj.t0) / move
    b = (_BLEND.derivative(order) if order else _BLEND)(np.clip(s, 0.0, 1.0)) / move**order
    if order:
        b = np.where((s > 0.0) & (s < 1.0), b, 0.0)
    out = np.outer(b, traj.goal - traj.start)
    return out + traj.start if order == 0 else out


def reference_taylor(state: np.ndarray, tau: np.ndarray, order: int) -> np.ndarray:
    out = np.zeros((tau.size, state.shape[1]))
    for i in range(order, MAX_ORDER + 1):
        out += np.outer(tau ** (i - order) / math.factorial(i - order), state[i])
    return out


def reference_blend(traj: NonicBlend, t: np.ndarray, order: int) -> np.ndarray:
    T = traj.duration
    scale = T ** np.arange(MAX_ORDER + 1)[:, None]
    poly = BPoly.from_derivatives([0.0, 1.0], [traj.start * scale, traj.goal * scale])
    poly = poly.derivative(order) if order else poly
    out = (poly(np.clip(t, 0.0, T) / T) / T**order).reshape(t.size, traj.dim)
    before, after = t <= 0.0, t >= T
    out[before] = reference_taylor(traj.start, t[before], order)
    out[after] = reference_taylor(traj.goal, t[after] - T, order)
    return out


def reference_circle(traj: Circle, t: np.ndarray, order: int) -> np.ndarray:
    phase = traj.omega * t + order * math.pi / 2
    gain = traj.radius * traj.omega**order
    out = np.column_stack([gain * np.sin(phase), -gain * np.cos(phase)])
    return out + traj.center if order == 0 else out


def reference_figure8(traj: FigureEight, t: np.ndarray, order: int) -> np.ndarray:
    shift = order * math.pi / 2
    return np.column_stack([traj.ax * traj.wx**order * np.sin(traj.wx * t + shift),
                            traj.ay * traj.wy**order * np.sin(traj.wy * t + shift)])


def reference_spline(traj: NonicSpline, t: np.ndarray, order: int) -> np.ndarray:
    # scipy's spline of the same points, made about their middle (translation commutes with
    # interpolation) so that its derivatives keep their digits far from the origin
    middle = 0.5 * (traj.waypoints.max(axis=0) + traj.waypoints.min(axis=0))
    spline = _make_spline(traj.times, traj.waypoints - middle)
    out = spline(np.clip(t, 0.0, traj.duration), nu=order).reshape(t.size, traj.dim)
    if order > 0:  # at rest at the ends themselves too: zero by the end conditions, not up to rounding
        out[(t <= 0.0) | (t >= traj.duration)] = 0.0
    return out + middle if order == 0 else out


def reference(traj, t: np.ndarray, order: int) -> np.ndarray:
    if isinstance(traj, Piecewise):
        which = np.clip(np.searchsorted(traj.times, t, side="right") - 1, 0, len(traj.pieces) - 1)
        out = np.empty((t.size, traj.dim))
        for k in np.unique(which):
            mask = which == k
            out[mask] = reference(traj.pieces[k], t[mask] - traj.times[k], order)
        return out
    return {Nonic: reference_nonic, NonicBlend: reference_blend, Circle: reference_circle,
            FigureEight: reference_figure8, NonicSpline: reference_spline}[type(traj)](traj, t, order)


def dense_grid(traj, margin: float = 3.0, n: int = 4001) -> np.ndarray:
    """A grid over the window and beyond that holds the window's ends and every join exactly."""
    times = getattr(traj, "times", None)
    marks = [0.0, traj.duration] + ([] if times is None else list(times)) + [getattr(traj, "t0", 0.0)]
    grid = np.linspace(-margin, traj.duration + margin, n)
    return np.unique(np.concatenate([grid, marks, np.nextafter(marks, -np.inf), np.nextafter(marks, np.inf)]))


def assert_matches_reference(traj, t):
    d = traj.derivatives(t)
    for order in range(MAX_ORDER + 1):
        ref = reference(traj, t, order)
        peak = np.abs(ref).max()
        err = np.abs(d[order] - ref).max()
        assert err <= RTOL * peak, f"order {order}: error {err:.3g} = {err / peak:.3g} of the peak {peak:.3g}"


def random_blend(seed: int, dim: int, T: float, scale: float = 1.0) -> NonicBlend:
    rng = np.random.default_rng(seed)
    return NonicBlend(scale * rng.normal(size=(5, dim)), scale * rng.normal(size=(5, dim)), T)


CASES = {
    "line": lambda: paper_motion("line"),
    "nonic-t0-3d": lambda: Nonic((1.0, -1.0, 0.5), (0.0, 2.0, 1.5), 8.0, t0=2.0),
    "nonic-far-short": lambda: Nonic((100.0, -50.0), (100.5, -49.0), 0.2),
    "blend": lambda: random_blend(1, 2, 3.0),
    "blend-long-3d": lambda: random_blend(2, 3, 60.0, 3.0),
    "blend-short": lambda: random_blend(3, 1, 0.05),
    "circle": lambda: paper_motion("circle"),
    "circle-shifted": lambda: Circle(1.5, -0.7, 9.0, np.array([2.0, -1.0])),
    "figure8": lambda: paper_motion("figure8"),
    "join-circle-leave": lambda: paper_motion("join-circle-leave"),
    "join-circle-leave-fast": lambda: join_circle_leave(radius=1.0, omega=-1.0, blend=2.0, revolutions=2.0),
    "waypoints": lambda: paper_motion("waypoints"),
    "spline-1d-timed": lambda: NonicSpline([0.0, 1.0, -0.5, 2.0, 2.5], times=[0.0, 2.0, 3.0, 6.0, 6.5]),
    "spline-3d-far": lambda: NonicSpline(np.array([(0, 0, 0), (1, 2, 0), (3, 2, 1), (4, 0, 2.0)]) + 500.0),
}


@pytest.mark.parametrize("name", list(CASES))
def test_all_orders_match_the_previous_formulas(name):
    traj = CASES[name]()
    assert_matches_reference(traj, dense_grid(traj))


@pytest.mark.parametrize("name", list(CASES))
def test_orders_agree_bit_for_bit_whatever_is_asked(name):
    """evaluate(t, k), derivatives(t)[k], derivatives(t, m)[k] and shuffled times give one value."""
    traj = CASES[name]()
    t = dense_grid(traj, n=301)
    d = traj.derivatives(t)
    assert d.shape == (5, t.size, traj.dim) and d.flags.c_contiguous
    for m in range(MAX_ORDER + 1):
        np.testing.assert_array_equal(traj.derivatives(t, m), d[: m + 1])
        np.testing.assert_array_equal(traj.evaluate(t, m), d[m])
    perm = np.random.default_rng(0).permutation(t.size)
    np.testing.assert_array_equal(traj.derivatives(t[perm]), d[:, perm])
    for i in (0, t.size // 3, t.size - 1):
        np.testing.assert_allclose(traj.derivatives(t[i])[:, 0], d[:, i], rtol=1e-14, atol=1e-14 * np.abs(d).max())


@pytest.mark.parametrize("t0", [0.0, 2.5])
def test_nonic_holds_exactly_outside_the_move(t0):
    start, goal = np.array([0.3, -1.7]), np.array([2.1, 0.9])
    traj = Nonic(start, goal, 10.0, t0=t0)
    before = np.array([-5.0, -1e-9, 0.0, t0])
    after = np.array([10.0, 10.0 + 1e-9, 12.0, 1e6])
    d_before, d_after = traj.derivatives(before), traj.derivatives(after)
    np.testing.assert_array_equal(d_before[0], np.tile(start, (4, 1)))
    np.testing.assert_array_equal(d_after[0], np.tile(goal, (4, 1)))
    np.testing.assert_array_equal(d_before[1:], 0.0)
    np.testing.assert_array_equal(d_after[1:], 0.0)


def test_nonic_keeps_relative_precision_near_both_ends():
    """b(s) ~ 126 s^5 for small s; near s = 1 the symmetry b(1 - s) = 1 - b(s) holds to rounding.

    The offsets are powers of two, so that 1 - s is exact.
    """
    traj = Nonic((0.0,), (1.0,), 1.0)
    s = 2.0 ** np.array([-20, -14, -7, -3])
    d_near, d_far = traj.derivatives(s)[:, :, 0], traj.derivatives(1.0 - s)[:, :, 0]
    blend = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
    for k in range(MAX_ORDER + 1):
        exact = blend.deriv(k)(s) if k else blend(s)  # no cancellation at these s
        np.testing.assert_allclose(d_near[k], exact, rtol=1e-14, err_msg=f"order {k} near s = 0")
        if k == 0:  # 1 - b(s) rounded once
            np.testing.assert_allclose(d_far[0], 1.0 - exact, rtol=0, atol=np.finfo(float).eps)
        else:  # b^(k)(1 - s) = (-1)^(k+1) b^(k)(s), with relative precision
            np.testing.assert_allclose(d_far[k], (-1) ** (k + 1) * exact, rtol=1e-14, err_msg=f"order {k} near s = 1")


def test_blend_returns_its_boundary_states_exactly():
    rng = np.random.default_rng(8)
    for dim, T in ((1, 0.05), (2, 8.0), (3, 60.0)):
        start, goal = rng.normal(size=(5, dim)) * 5, rng.normal(size=(5, dim)) * 5
        start[0] += 1e3
        traj = NonicBlend(start, goal, T)
        d = traj.derivatives([0.0, T])
        np.testing.assert_array_equal(d[:, 0], start)
        np.testing.assert_array_equal(d[:, 1], goal)


def exact_blend_derivatives(start: np.ndarray, goal: np.ndarray, T: float, t: np.ndarray) -> np.ndarray:
    """Derivatives 0..4 of the degree-9 Hermite polynomial, in exact rational arithmetic, (5, N, dim)."""
    Tq = Fraction(T)
    out = np.empty((MAX_ORDER + 1, t.size, start.shape[1]))
    for d in range(start.shape[1]):
        c = [Fraction(float(x)) for x in start[:, d]]  # c_i = x^(i)(0); unknown c_5..c_9 from the goal
        rows = [[Tq ** (j - k) / math.factorial(j - k) for j in range(5, 10)] for k in range(5)]
        rhs = [Fraction(float(goal[k, d])) - sum(c[i] * Tq ** (i - k) / math.factorial(i - k) for i in range(k, 5))
               for k in range(5)]
        for col in range(5):  # Gauss-Jordan, exact
            pivot = next(r for r in range(col, 5) if rows[r][col] != 0)
            rows[col], rows[pivot], rhs[col], rhs[pivot] = rows[pivot], rows[col], rhs[pivot], rhs[col]
            for r in range(5):
                if r != col and rows[r][col] != 0:
                    f = rows[r][col] / rows[col][col]
                    rows[r] = [a - f * b for a, b in zip(rows[r], rows[col])]
                    rhs[r] -= f * rhs[col]
        c += [rhs[i] / rows[i][i] for i in range(5)]
        for n, tn in enumerate(t):
            tq = Fraction(float(tn))
            for k in range(MAX_ORDER + 1):
                out[k, n, d] = float(sum(c[i] * tq ** (i - k) / math.factorial(i - k) for i in range(k, 10)))
    return out


@pytest.mark.parametrize(("seed", "T", "offset"), [(21, 3.0, 0.0), (22, 60.0, 0.0), (23, 0.1, 250.0)])
def test_blend_matches_exact_rational_arithmetic(seed, T, offset):
    """Against the Hermite polynomial solved and evaluated in fractions: 3e-14 of each derivative's peak."""
    rng = np.random.default_rng(seed)
    start, goal = 3.0 * rng.normal(size=(5, 2)), 3.0 * rng.normal(size=(5, 2))
    start[0] += offset
    goal[0] += offset
    traj = NonicBlend(start, goal, T)
    t = np.concatenate([np.linspace(0.0, T, 41), rng.uniform(0.0, T, 20)])
    exact = exact_blend_derivatives(start, goal, T, t)
    d = traj.derivatives(t)
    for k in range(MAX_ORDER + 1):
        peak = np.abs(exact[k]).max()
        assert np.abs(d[k] - exact[k]).max() <= 3e-14 * peak, f"order {k}"


def test_a_hold_between_moving_segments_is_kept():
    """Segments move, hold, move: the hold in the middle is exact and the moves are the nonics."""
    rest = [np.zeros((5, 1)) for _ in range(3)]
    for state, x in zip(rest, (0.0, 1.0, -0.5)):
        state[0] = x
    pairs = ((rest[0], rest[1]), (rest[1], rest[1]), (rest[1], rest[2]))
    derivs = np.stack([_centre_derivatives(a, b, 2.0, np.array([0.0, 1.0, 2.0])) for a, b in pairs])
    poly = _LocalTaylor.of_segments(np.array([0.0, 2.0, 4.0, 6.0]), derivs)
    t = np.linspace(-1.0, 7.0, 801)
    out = poly(t, np.empty((5, t.size, 1)))
    hold = (t >= 2.0) & (t <= 4.0)
    np.testing.assert_array_equal(out[0, hold], 1.0)
    np.testing.assert_array_equal(out[1:, hold], 0.0)
    moves = Piecewise([Nonic(0.0, 1.0, 2.0), Nonic(1.0, 1.0, 2.0), Nonic(1.0, -0.5, 2.0)])
    expected = moves.derivatives(t)
    for k in range(MAX_ORDER + 1):
        np.testing.assert_allclose(out[k], expected[k], rtol=0, atol=1e-14 * np.abs(expected[k]).max())
