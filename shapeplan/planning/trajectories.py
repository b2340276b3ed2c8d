"""Desired output trajectories with analytic derivatives up to the 4th.

The planner (METHOD §4) needs the desired external trajectory ``q_x^d(t)`` and its
derivatives up to order four: ``q̈_x^d`` for ``q_s^p = K_q q̈_x^d``, the jerk for
``q̇_s^p`` and the snap for ``q̈_s^p``. Every trajectory here follows one evaluation
contract (as ``toppra``'s ``path(s, order)``):

- ``duration``: length of the time window ``[0, duration]`` of interest, in [s];
- ``dim``: number of components ``m`` (2 for a ground-plane XY path);
- ``period``: period in [s] of a periodic motion (circle, figure-8), else ``None``;
- ``evaluate(t, order=0)``: the ``order``-th time derivative at times ``t`` (shape
  ``(N,)``, a scalar is ``N = 1``), shape ``(N, dim)``, in [m/s^order];
- ``derivatives(t, max_order=4)``: orders ``0..max_order`` stacked, shape
  ``(max_order + 1, N, dim)``;
- ``select(indices)`` (alias ``component``): the trajectory restricted to some
  components, e.g. ``traj.select([0])`` for a planar system that tracks x only.

Outside ``[0, duration]`` every trajectory continues naturally, because the planner
evaluates before 0 and after the end for pre- and post-actuation:

- a rest-to-rest motion (:class:`Nonic`, :class:`NonicSpline`) holds its end points
  with zero derivatives;
- :class:`NonicBlend` continues with the 4th-order Taylor polynomial of its boundary
  state (C⁴ at both ends; a hold when that end is at rest);
- analytic periodic motions (:class:`Circle`, :class:`FigureEight`) keep going;
- :class:`Piecewise` uses its first piece before 0 and its last piece after the end.

The paper's motions (METHOD §5) are built by :func:`paper_motion`.
"""

from __future__ import annotations

import functools
import inspect
import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from numbers import Integral

import numpy as np

from ..errors import TrajectoryError
from ..validation import MAX_MAGNITUDE

__all__ = [
    "Trajectory",
    "Selection",
    "Nonic",
    "NonicBlend",
    "Circle",
    "FigureEight",
    "Piecewise",
    "NonicSpline",
    "join_circle_leave",
    "paper_motion",
    "PAPER_MOTIONS",
    "DEFAULT_MOTIONS",
    "MAX_ORDER",
    "DERIVATIVE_NAMES",
    "JOIN_RTOL",
]

#: Highest derivative order every trajectory provides analytically.
MAX_ORDER = 4

#: Human-readable name of each derivative order, used in error messages.
DERIVATIVE_NAMES = (
    "position (0th derivative)",
    "1st derivative (velocity)",
    "2nd derivative (acceleration)",
    "3rd derivative (jerk)",
    "4th derivative (snap)",
)

#: Relative tolerance of the continuity check at a Piecewise join.
JOIN_RTOL = 1e-9


# --------------------------------------------------------------------------- helpers


def _as_times(t) -> np.ndarray:
    """Validated sample times, shape (N,), in [s]."""
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"times must be real numbers in [s], got {t!r}") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise TrajectoryError(f"times must be a scalar or shape (N,), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        bad = ~np.isfinite(arr)
        first = int(np.flatnonzero(bad)[0])
        raise TrajectoryError(
            f"times must be finite: {int(bad.sum())} of {arr.size} are not (first at index {first}: {arr[first]})"
        )
    return arr


def _check_order(order, max_order: int = MAX_ORDER, what: str = "order") -> int:
    if isinstance(order, bool) or not isinstance(order, Integral) or not 0 <= order <= max_order:
        raise TrajectoryError(f"{what} must be an integer in 0..{max_order}, got {order!r}")
    return int(order)


def _positive(value, name: str, unit: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{name} must be a positive number in {unit}, got {value!r}") from exc
    if not (math.isfinite(x) and x > 0.0):
        raise TrajectoryError(f"{name} must be positive and finite in {unit}, got {value!r}")
    if x < 1.0 / MAX_MAGNITUDE:
        raise TrajectoryError(f"{name} must be at least {1.0 / MAX_MAGNITUDE:g} in {unit}, got {value!r}")
    return _bounded(x, name, unit)


def _finite(value, name: str, unit: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{name} must be a number in {unit}, got {value!r}") from exc
    if not math.isfinite(x):
        raise TrajectoryError(f"{name} must be finite in {unit}, got {value!r}")
    return _bounded(x, name, unit)


def _bounded(x, name: str, unit: str):
    """``x`` (a number or an array) if its magnitude is at most MAX_MAGNITUDE, else a TrajectoryError."""
    if np.max(np.abs(x), initial=0.0) > MAX_MAGNITUDE:
        raise TrajectoryError(f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude in {unit}, got {x!r}")
    return x


def _point(value, name: str) -> np.ndarray:
    """A point as a read-only float array of shape (dim,); a scalar is dim 1."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{name} must be an array of numbers in [m], got {value!r}") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1 or arr.size == 0:
        raise TrajectoryError(f"{name} must have shape (dim,) with dim >= 1, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise TrajectoryError(f"{name} must be finite, got {arr}")
    _bounded(arr, name, "[m]")
    arr.setflags(write=False)
    return arr


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


# ------------------------------------------------------------------------ the contract


class Trajectory(ABC):
    """A desired output trajectory ``x(t)`` in R^dim with analytic derivatives up to the 4th.

    Attributes:
        duration: Length of the window of interest ``[0, duration]``, in [s].
        dim: Number of components ``m`` (2 for a ground-plane XY path).
        period: Period in [s] if the motion is periodic (the planner can then use
            periodic boundary conditions), else ``None``.

    Outside ``[0, duration]`` the trajectory continues naturally; see the module docstring.
    """

    duration: float

    @property
    @abstractmethod
    def dim(self) -> int:
        """Number of components m."""

    @property
    def period(self) -> float | None:
        """Period in [s], or ``None`` for a non-periodic motion."""
        return None

    @property
    def periodic(self) -> bool:
        """Whether the window ``[0, duration]`` holds a whole number (at least one) of periods."""
        period = self.period
        if period is None:
            return False
        cycles = self.duration / period
        return round(cycles) >= 1 and abs(cycles - round(cycles)) < 1e-9

    @abstractmethod
    def _evaluate(self, t: np.ndarray, order: int) -> np.ndarray:
        """The ``order``-th derivative at validated times t (N,), shape (N, dim)."""

    def evaluate(self, t, order: int = 0) -> np.ndarray:
        """The ``order``-th time derivative of the trajectory.

        Args:
            t: Times in [s], scalar or shape (N,), finite; may lie outside ``[0, duration]``.
            order: 0 (position [m]), 1 (velocity [m/s]), 2 (acceleration [m/s^2]),
                3 (jerk [m/s^3]) or 4 (snap [m/s^4]).

        Returns:
            Shape (N, dim); N = 1 for a scalar ``t``.
        """
        order = _check_order(order)
        return self._evaluate(_as_times(t), order)

    def derivatives(self, t, max_order: int = MAX_ORDER) -> np.ndarray:
        """Derivatives of orders ``0..max_order`` at times ``t`` [s] (scalar or (N,)).

        Returns:
            Shape (max_order + 1, N, dim); entry ``[k]`` is ``evaluate(t, k)``.
        """
        max_order = _check_order(max_order, what="max_order")
        return self._all_orders(_as_times(t), max_order)

    def _all_orders(self, t: np.ndarray, max_order: int) -> np.ndarray:
        """Orders 0..max_order at validated times t (N,) in any order, shape (max_order + 1, N, dim)."""
        out = np.empty((max_order + 1, t.size, self.dim))
        if t.size > 1 and not (t[1:] >= t[:-1]).all():
            order = np.argsort(t, kind="stable")
            out[:, order] = self._evaluate_all(t[order], max_order, np.empty_like(out))
            return out
        return self._evaluate_all(t, max_order, out)

    def _evaluate_all(self, t: np.ndarray, max_order: int, out: np.ndarray) -> np.ndarray:
        """Fill ``out`` (max_order + 1, N, dim) with orders 0..max_order at validated times t (N,),
        non-decreasing, and return it.

        A trajectory that shares work between orders overrides this, and has its
        ``_evaluate`` be :meth:`_one_order` (entry ``[k]`` of all orders, bit for bit).
        """
        for k in range(max_order + 1):
            out[k] = self._evaluate(t, k)
        return out

    def _one_order(self, t: np.ndarray, order: int) -> np.ndarray:
        """Order ``order`` at validated times t (N,), from :meth:`_evaluate_all`, shape (N, dim)."""
        return self._all_orders(t, order)[order]

    def state(self, t: float) -> np.ndarray:
        """Position and derivatives 1..4 at one time ``t`` [s], shape (5, dim).

        This is the boundary state a :class:`NonicBlend` takes.
        """
        times = _as_times(t)
        if times.size != 1:
            raise TrajectoryError(f"state() takes one time, got {times.size}")
        return self.derivatives(times)[:, 0, :]

    def select(self, indices) -> Selection:
        """The trajectory restricted to components ``indices`` (int or sequence of ints).

        ``traj.select([0])`` is the x component only, dim 1.
        """
        return Selection(self, indices)

    def component(self, indices) -> Selection:
        """Alias of :meth:`select`."""
        return self.select(indices)


@dataclass(frozen=True, eq=False)
class Selection(Trajectory):
    """Some components of another trajectory, in the order given.

    Attributes:
        trajectory: The full trajectory.
        indices: Component indices, each in ``0..trajectory.dim - 1``.
    """

    trajectory: Trajectory
    indices: tuple[int, ...]

    def __post_init__(self):
        if not isinstance(self.trajectory, Trajectory):
            raise TrajectoryError(f"Selection needs a Trajectory, got {type(self.trajectory).__name__}")
        raw = self.indices
        items = [raw] if isinstance(raw, Integral) else list(np.ravel(np.asarray(raw, dtype=object)))
        if not items:
            raise TrajectoryError("select() needs at least one component index")
        n = self.trajectory.dim
        for i in items:
            if isinstance(i, bool) or not isinstance(i, Integral) or not 0 <= i < n:
                raise TrajectoryError(f"component index {i!r} is not an integer in 0..{n - 1} (dim = {n})")
        object.__setattr__(self, "indices", tuple(int(i) for i in items))

    @property
    def duration(self) -> float:
        return self.trajectory.duration

    @property
    def dim(self) -> int:
        return len(self.indices)

    @property
    def period(self) -> float | None:
        return self.trajectory.period

    def _evaluate(self, t, order):
        return self.trajectory._evaluate(t, order)[:, list(self.indices)]

    def _evaluate_all(self, t, max_order, out):
        full = np.empty((max_order + 1, t.size, self.trajectory.dim))
        out[...] = self.trajectory._evaluate_all(t, max_order, full)[:, :, list(self.indices)]
        return out


# ------------------------------------------------------------------------- polynomials

#: Degree of the polynomial that meets position and derivatives 1..4 at both ends.
_DEGREE = 2 * MAX_ORDER + 1


def _centre_derivatives(start: np.ndarray, goal: np.ndarray, T: float, centres: np.ndarray) -> np.ndarray:
    """Derivatives 0..9 at times ``centres`` [s] (0 first, T last) of the degree-9 polynomial
    from state ``start`` at 0 to ``goal`` at T (states (5, dim)), shape (len(centres), 10, dim).

    The polynomial is the Bernstein one in normalised time ``s = t / T`` whose control points
    the 10 conditions per component fix exactly, by a triangular recursion from each end
    (``BPoly.from_derivatives``); its derivatives come by de Casteljau's algorithm and
    ``d^k/dt^k = T^-k d^k/ds^k``. At the ends, rows 0..4 are the given states themselves, so
    they come back exactly.
    """
    # about the middle position, so that the control points' differences do not lose the
    # derivatives' digits to a large position
    middle = 0.5 * (start[0] + goal[0])
    offset = np.zeros_like(start)
    offset[0] = middle
    from scipy.interpolate import BPoly  # 0.65 s to import: only the motions that blend pay it

    scale = T ** np.arange(MAX_ORDER + 1)[:, None]
    poly = BPoly.from_derivatives([0.0, 1.0], [(start - offset) * scale, (goal - offset) * scale])
    out = np.stack([poly(centres / T, nu=k) / T**k for k in range(_DEGREE + 1)], axis=1)
    out[:, 0] += middle
    out[0, : MAX_ORDER + 1] = start
    out[-1, : MAX_ORDER + 1] = goal
    return out


def _taylor_table(derivs: np.ndarray, top: int) -> np.ndarray:
    """Coefficients of the Taylor expansion whose derivatives at its centre are ``derivs[:top]``.

    Entry ``[k * dim + d, j]`` multiplies ``tau^j`` in derivative k of component d: it is
    ``derivs[k + j, d] / j!`` (zero past ``top``). Trailing zero columns are dropped, so a
    state at rest is a table of one column: a hold costs no arithmetic.
    """
    table = np.zeros((MAX_ORDER + 1, derivs.shape[1], top))
    for k in range(min(top, MAX_ORDER + 1)):
        table[k, :, : top - k] = derivs[k:top].T
    table = table.reshape(-1, top) / [math.factorial(j) for j in range(top)]
    used = np.flatnonzero(np.any(table != 0.0, axis=0))
    return _frozen(np.ascontiguousarray(table[:, : int(used[-1]) + 1 if used.size else 1]))


def _powers(tau: np.ndarray, terms: int) -> np.ndarray:
    """``tau^j`` for j = 0..terms-1 at offsets tau (N,), shape (terms, N), by doubling blocks.

    With a table of :func:`_taylor_table`, ``table @ _powers(tau, table.shape[1])`` sums the
    expansion for every derivative order and component in one product; at ``tau = 0`` it
    is ``table[:, 0]`` exactly.
    """
    powers = np.empty((terms, tau.size))
    powers[0] = 1.0
    if terms > 1:
        powers[1] = tau
    done = 2
    while done < terms:  # powers[done:done + k] = powers[:k] tau^done
        k = min(done, terms - done)
        np.multiply(powers[done - 1], tau, out=powers[done])
        np.multiply(powers[1:k], powers[done], out=powers[done + 1 : done + k])
        done += k
    return powers


def _time_major(rows: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Rows ``(order * dim + component, N)`` copied into ``out`` of the contract's shape
    ``(orders, N, dim)``, and ``out``.

    One strided copy of whole rows per component: far cheaper than a transposing copy
    with an inner length of ``dim``.
    """
    orders, _, dim = out.shape
    by_order = rows[: orders * dim].reshape(orders, dim, -1)
    for d in range(dim):
        out[:, :, d] = by_order[:, d]
    return out


@dataclass(frozen=True, eq=False)
class _LocalTaylor:
    """Degree-9 polynomial segments between knots, each summed about the nearest of its start,
    middle and end, all derivative orders at once.

    Each centre serves the times within a quarter of its segment, so ``tau`` stays small and
    the power sum never cancels the way one power form over a whole segment does near its
    far end. The end expansions start from the given states: a state at rest makes the
    leading terms exactly zero (``s^5`` relative precision for a rest-to-rest move, whose
    symmetry ``b(1 - s) = 1 - b(s)`` is then kept to rounding), and at either end the given
    state returns exactly. Before the first knot and after the last the 4th-order
    expansions of the end states continue it (a hold, exactly, for a state at rest).

    Attributes:
        dim: Number of components.
        edges: Upper ends in [s] of the regions of time but the last, shape (3 K + 1,) for K
            segments: the first knot (the times up to it take the 4th-order expansion about
            it), then those each centre serves; the times after the last knot take the
            4th-order expansion about it.
        around: Expansion centre in [s] of each region, 3 K + 2 of them.
        tables: Coefficient table of each region (see :func:`_taylor_table`).
    """

    dim: int
    edges: np.ndarray
    around: tuple[float, ...]
    tables: tuple[np.ndarray, ...]

    @classmethod
    def between(cls, start: np.ndarray, goal: np.ndarray, duration: float) -> _LocalTaylor:
        """The polynomial from state ``start`` at 0 to ``goal`` at ``duration`` [s], states (5, dim)."""
        centres = np.array([0.0, 0.5 * duration, duration])
        return cls.of_segments(np.array([0.0, duration]), _centre_derivatives(start, goal, duration, centres)[None])

    @classmethod
    def of_segments(cls, knots: np.ndarray, derivs: np.ndarray) -> _LocalTaylor:
        """Segments between ``knots`` (K + 1,) [s], increasing, from their derivatives 0..9 at
        their start, middle and end, ``derivs`` of shape (K, 3, 10, dim)."""
        edges, around = [knots[0]], [knots[0]]
        tables = [_taylor_table(derivs[0, 0], MAX_ORDER + 1)]
        for (a, b), segment in zip(zip(knots[:-1], knots[1:]), derivs):
            middle = 0.5 * (a + b)
            for centre, bound, d in zip((a, middle, b), (0.5 * (a + middle), 0.5 * (middle + b), b), segment):
                edges.append(bound)
                around.append(centre)
                tables.append(_taylor_table(d, _DEGREE + 1))
        around.append(knots[-1])
        tables.append(_taylor_table(derivs[-1, -1], MAX_ORDER + 1))
        return cls(derivs.shape[-1], _frozen(np.array(edges, dtype=float)), tuple(map(float, around)), tuple(tables))

    def __call__(self, t: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Fill ``out`` (orders, N, dim) with orders 0..orders-1 at times t (N,) [s], non-decreasing."""
        # before 0 | about each centre | after the end, for times in increasing order; a time
        # on a bound gets the same value from either side (to rounding; exactly at the ends)
        cuts = [0, *np.searchsorted(t, self.edges, side="right").tolist(), t.size]
        moving = [k for k, table in enumerate(self.tables) if table.shape[1] > 1 and cuts[k] < cuts[k + 1]]
        if moving:
            # offsets and powers once, over the span of the regions that are not holds
            first, last = cuts[moving[0]], cuts[moving[-1] + 1]
            tau = t[first:last].copy()
            for k in moving:
                if self.around[k]:
                    tau[cuts[k] - first : cuts[k + 1] - first] -= self.around[k]
            powers = _powers(tau, max(self.tables[k].shape[1] for k in moving))
            # filled as (order, component) rows along time, then turned time-major per component;
            # every order is computed whatever is asked, so that evaluate(t, k) is derivatives(t)[k] bit for bit
            rows = np.empty((self.tables[0].shape[0], last - first))
            for k in moving:
                table = self.tables[k]
                a, b = cuts[k] - first, cuts[k + 1] - first
                np.matmul(table, powers[: table.shape[1], a:b], out=rows[:, a:b])
            _time_major(rows, out[:, first:last])
        # then the holds (a table of one column), straight into out
        orders, _, dim = out.shape
        for k, table in enumerate(self.tables):
            if k not in moving and cuts[k] < cuts[k + 1]:
                for d in range(dim):
                    out[:, cuts[k] : cuts[k + 1], d] = table[d : orders * dim : dim]
        return out


def _at_rest(point: np.ndarray) -> np.ndarray:
    """The state (5, dim) at rest at ``point`` (dim,)."""
    state = np.zeros((MAX_ORDER + 1, point.size))
    state[0] = point
    return state


@dataclass(frozen=True, eq=False)
class Nonic(Trajectory):
    """Rest-to-rest degree-9 motion from ``start`` to ``goal``; derivatives 1..4 zero at both ends.

    ``x(t) = start + (goal - start) b(s)``, ``s = (t - t0) / (duration - t0)``, with the
    blend ``b(s) = 126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9``. At rest at ``start``
    before ``t0`` and at ``goal`` after ``duration`` (exactly, derivatives exactly zero).
    Evaluated as a :class:`NonicBlend` between the two rests, about the nearest of the
    move's start, middle and end, so small ``s`` keeps relative precision and ``s`` near 1
    keeps the blend's symmetry ``b(1 - s) = 1 - b(s)``.

    Attributes:
        start: Start point, shape (dim,), in [m] (a scalar is dim 1).
        goal: Goal point, same shape, in [m].
        duration: End of the motion and of the window ``[0, duration]``, in [s].
        t0: Time the motion starts, in [s], ``0 <= t0 < duration``; the robot rests at
            ``start`` during ``[0, t0]`` (room for pre-actuation inside the window).
            The move itself lasts ``duration - t0``.
    """

    start: np.ndarray
    goal: np.ndarray
    duration: float
    t0: float = 0.0
    _poly: _LocalTaylor = field(init=False, repr=False)

    def __post_init__(self):
        start, goal = _point(self.start, "Nonic start"), _point(self.goal, "Nonic goal")
        if start.shape != goal.shape:
            raise TrajectoryError(f"Nonic start and goal must have the same shape, got {start.shape} and {goal.shape}")
        duration = _positive(self.duration, "Nonic duration", "[s]")
        t0 = _finite(self.t0, "Nonic t0", "[s]")
        if not 0.0 <= t0 < duration:
            raise TrajectoryError(f"Nonic t0 must satisfy 0 <= t0 < duration = {duration} s, got {t0} s")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "t0", t0)
        object.__setattr__(self, "_poly", _LocalTaylor.between(_at_rest(start), _at_rest(goal), duration - t0))

    @property
    def dim(self) -> int:
        return self.start.size

    def _evaluate_all(self, t, max_order, out):
        return self._poly(t - self.t0 if self.t0 else t, out)

    def _evaluate(self, t, order):
        return self._one_order(t, order)


@dataclass(frozen=True, eq=False)
class NonicBlend(Trajectory):
    """Degree-9 polynomial between two full boundary states (position and derivatives 1..4).

    The 10 conditions per component fix the 10 Bernstein control points in normalised
    time exactly, by a triangular recursion from each end
    (``scipy.interpolate.BPoly.from_derivatives``); de Casteljau's algorithm gives the
    derivatives 0..9 at the start, the middle and the end once. The polynomial is then
    evaluated as a Taylor sum about the nearest of those three, all derivative orders in
    one matrix product: it agrees with the Bernstein sum to ~1e-14 of each derivative's
    peak at a fraction of the cost. At ``t = 0`` and ``t = duration`` the given states are
    returned exactly.
    Outside ``[0, duration]`` the motion continues with the 4th-order Taylor
    polynomial of the boundary state at that end, so it stays C⁴ there and holds
    still when that end is at rest.

    Attributes:
        start: State at t = 0, shape (5, dim): rows are position [m], velocity [m/s],
            acceleration [m/s^2], jerk [m/s^3], snap [m/s^4].
        goal: State at t = duration, shape (5, dim), same rows.
        duration: Duration in [s].
    """

    start: np.ndarray
    goal: np.ndarray
    duration: float
    _poly: _LocalTaylor = field(init=False, repr=False)

    def __post_init__(self):
        states = []
        for name in ("start", "goal"):
            try:
                arr = np.array(getattr(self, name), dtype=float)
            except (TypeError, ValueError) as exc:
                raise TrajectoryError(f"NonicBlend {name} must be an array of numbers, shape (5, dim)") from exc
            if arr.ndim != 2 or arr.shape[0] != MAX_ORDER + 1 or arr.shape[1] == 0:
                raise TrajectoryError(
                    f"NonicBlend {name} must have shape (5, dim): position and derivatives 1..4, got {arr.shape}"
                )
            if not np.isfinite(arr).all():
                raise TrajectoryError(f"NonicBlend {name} must be finite, got\n{arr}")
            states.append(_frozen(arr))
        start, goal = states
        if start.shape != goal.shape:
            raise TrajectoryError(f"NonicBlend start and goal must have the same shape, got {start.shape} and {goal.shape}")
        T = _positive(self.duration, "NonicBlend duration", "[s]")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "duration", T)
        object.__setattr__(self, "_poly", _LocalTaylor.between(start, goal, T))

    @property
    def dim(self) -> int:
        return self.start.shape[1]

    def _evaluate_all(self, t, max_order, out):
        return self._poly(t, out)

    def _evaluate(self, t, order):
        return self._one_order(t, order)


# ------------------------------------------------------------------- periodic motions


@dataclass(frozen=True, eq=False)
class Circle(Trajectory):
    """Circle ``x = cx + R sin ωt``, ``y = cy − R cos ωt``; starts at its lowest point moving +x.

    With the default centre ``(0, R)`` this is the paper's ``x = R sin ωt``,
    ``y = R (1 − cos ωt)``, starting at the origin. Counter-clockwise seen from above
    for ω > 0. Defined for all t (keeps going outside the window).

    Attributes:
        radius: R in [m], > 0.
        omega: ω in [rad/s], nonzero (negative is clockwise).
        duration: Window in [s].
        center: Centre (cx, cy) in [m], shape (2,); ``None`` means ``(0, radius)``.
    """

    radius: float = 2.0
    omega: float = math.pi / 10
    duration: float = 20.0
    center: np.ndarray | None = None

    def __post_init__(self):
        radius = _positive(self.radius, "Circle radius", "[m]")
        omega = _finite(self.omega, "Circle omega", "[rad/s]")
        if omega == 0.0:
            raise TrajectoryError("Circle omega must be nonzero in [rad/s]")
        center = _point((0.0, radius) if self.center is None else self.center, "Circle center")
        if center.shape != (2,):
            raise TrajectoryError(f"Circle center must have shape (2,), got {center.shape}")
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "omega", omega)
        object.__setattr__(self, "duration", _positive(self.duration, "Circle duration", "[s]"))
        object.__setattr__(self, "center", center)

    @property
    def dim(self) -> int:
        return 2

    @property
    def period(self) -> float:
        return 2.0 * math.pi / abs(self.omega)

    def _evaluate_all(self, t, max_order, out):
        table = _sinusoid_table(((self.radius, self.omega, 0, 0), (-self.radius, self.omega, 1, 0)))
        _sinusoids(table, (self.omega * t,), out)
        out[0] += self.center
        return out

    def _evaluate(self, t, order):
        return self._one_order(t, order)


@functools.lru_cache(maxsize=256)
def _sinusoid_table(components: tuple[tuple[float, float, int, int], ...]) -> tuple[tuple[int, float], ...]:
    """Which of ``sin`` and ``cos`` of which phase, times what, is each derivative of some sinusoids.

    Component d is ``amplitude sin(phase_p + quarter π/2)`` with ``phase_p = ω t``, given as
    ``(amplitude, ω, quarter, p)``. Since ``d^k/dt^k sin(ωt) = ω^k sin(ωt + kπ/2)``, the
    derivatives cycle through sin, cos, -sin, -cos of the one phase. Entry ``k * dim + d`` is
    ``(i, factor)``: the k-th derivative of component d is ``factor`` times entry i of
    ``(sin phase_0, cos phase_0, sin phase_1, ...)``.
    """
    table = []
    for k in range(MAX_ORDER + 1):
        for amplitude, omega, quarter, p in components:
            step = (k + quarter) % 4
            table.append((2 * p + step % 2, (1.0 if step < 2 else -1.0) * amplitude * omega**k))
    return tuple(table)


def _sinusoids(table: tuple[tuple[int, float], ...], phases: tuple[np.ndarray, ...], out: np.ndarray) -> np.ndarray:
    """Fill ``out`` (orders, N, dim) with the sinusoids of :func:`_sinusoid_table` at ``phases`` (N,) [rad].

    One sin and one cos per phase serve every order.
    """
    basis = [f(phase) for phase in phases for f in (np.sin, np.cos)]
    dim = out.shape[2]
    for k in range(out.shape[0]):
        for d in range(dim):
            i, factor = table[k * dim + d]
            np.multiply(basis[i], factor, out=out[k, :, d])
    return out


def _common_period(w1: float, w2: float, max_denominator: int = 12) -> float | None:
    """Smallest common period [s] of frequencies w1, w2 [rad/s], if their ratio is a small rational."""
    a, b = abs(w1), abs(w2)
    ratio = Fraction(b / a).limit_denominator(max_denominator)
    if abs(float(ratio) - b / a) > 1e-9 * (b / a):
        return None
    # w1 = q g and w2 = p g with p / q = ratio; the common period is 2π / g.
    return 2.0 * math.pi * ratio.denominator / a


@dataclass(frozen=True, eq=False)
class FigureEight(Trajectory):
    """Lissajous figure ``x = ax sin(wx t)``, ``y = ay sin(wy t)``; the paper's figure-8 by default.

    Attributes:
        ax: x amplitude in [m].
        ay: y amplitude in [m].
        wx: x frequency in [rad/s], nonzero.
        wy: y frequency in [rad/s], nonzero.
        duration: Window in [s].

    ``period`` is ``2π / g`` with g the greatest common frequency when ``wy / wx`` is a
    rational of denominator <= 12 (40 s for the defaults), else ``None``.
    """

    ax: float = 4.0
    ay: float = 4.0
    wx: float = math.pi / 20
    wy: float = math.pi / 10
    duration: float = 40.0

    def __post_init__(self):
        for name, unit in (("ax", "[m]"), ("ay", "[m]"), ("wx", "[rad/s]"), ("wy", "[rad/s]")):
            object.__setattr__(self, name, _finite(getattr(self, name), f"FigureEight {name}", unit))
        if self.wx == 0.0 or self.wy == 0.0:
            raise TrajectoryError(f"FigureEight frequencies must be nonzero, got wx={self.wx}, wy={self.wy} rad/s")
        object.__setattr__(self, "duration", _positive(self.duration, "FigureEight duration", "[s]"))

    @property
    def dim(self) -> int:
        return 2

    @property
    def period(self) -> float | None:
        return _common_period(self.wx, self.wy)

    def _evaluate_all(self, t, max_order, out):
        table = _sinusoid_table(((self.ax, self.wx, 0, 0), (self.ay, self.wy, 0, 1)))
        return _sinusoids(table, (self.wx * t, self.wy * t), out)

    def _evaluate(self, t, order):
        return self._one_order(t, order)


# ------------------------------------------------------------------------- composition


@dataclass(frozen=True, eq=False)
class Piecewise(Trajectory):
    """Pieces one after another in time, checked for continuity at every join.

    Piece k is evaluated in its own local time ``t - times[k]`` on
    ``[times[k], times[k+1])``; before 0 the first piece and after the end the last
    piece continue naturally. A piece shorter than its slot continues naturally
    into the gap; a longer one is cut.

    At every join, derivatives 0..4 from the left and right must agree to
    ``1e-9 × max(1, |value|)``. A jump in position, velocity or acceleration is always
    refused (the planner needs at least C²); a jump in jerk or snap is refused unless
    accepted with ``min_continuity``.

    Attributes:
        pieces: The pieces, all of the same dim.
        times: Start time of each piece in [s], shape (K,), ``times[0] == 0``, strictly
            increasing; ``None`` means each piece starts when the previous one ends.
        min_continuity: Lowest accepted continuity class: 4 (default, C⁴), 3 (accept a
            snap jump) or 2 (accept a jerk or snap jump).
        continuity: Actual continuity class of the joins (4 if all are C⁴ or there is one piece).
    """

    pieces: tuple[Trajectory, ...]
    times: np.ndarray | None = None
    min_continuity: int = 4
    continuity: int = field(init=False)

    def __post_init__(self):
        pieces = tuple(self.pieces)
        if not pieces:
            raise TrajectoryError("Piecewise needs at least one piece")
        for k, p in enumerate(pieces):
            if not isinstance(p, Trajectory):
                raise TrajectoryError(f"Piecewise piece {k} is a {type(p).__name__}, not a Trajectory")
        dims = {p.dim for p in pieces}
        if len(dims) != 1:
            raise TrajectoryError(f"Piecewise pieces must share one dim, got dims {[p.dim for p in pieces]}")
        mc = self.min_continuity
        if isinstance(mc, bool) or not isinstance(mc, Integral) or mc not in (2, 3, 4):
            raise TrajectoryError(
                f"min_continuity must be 2, 3 or 4 (C², C³, C⁴), got {self.min_continuity!r}; "
                "position, velocity and acceleration must always be continuous"
            )
        if self.times is None:
            times = np.concatenate([[0.0], np.cumsum([p.duration for p in pieces[:-1]])])
        else:
            times = _as_times(self.times).copy()
            if times.size != len(pieces):
                raise TrajectoryError(f"Piecewise times must give one start time per piece ({len(pieces)}), got {times.size}")
            if times[0] != 0.0:
                raise TrajectoryError(f"Piecewise times must start at 0 s, got {times[0]} s")
            steps = np.diff(times)
            if (steps <= 0).any():
                k = int(np.flatnonzero(steps <= 0)[0]) + 1
                raise TrajectoryError(f"Piecewise times must be strictly increasing: times[{k}] = {times[k]} s")
        object.__setattr__(self, "pieces", pieces)
        object.__setattr__(self, "times", _frozen(times))
        object.__setattr__(self, "continuity", self._check_joins())

    def _check_joins(self) -> int:
        continuity = MAX_ORDER
        for k in range(1, len(self.pieces)):
            tj = self.times[k]
            t_left = tj - self.times[k - 1]
            end = self.pieces[k - 1].duration
            # A slot equal to the left piece's duration up to rounding ends at that piece's
            # own end, where a blend returns its boundary state exactly.
            if math.isclose(t_left, end, rel_tol=1e-12):
                t_left = end
            left = self.pieces[k - 1].derivatives(t_left)[:, 0, :]
            right = self.pieces[k].derivatives(0.0)[:, 0, :]
            for order in range(MAX_ORDER + 1):
                jump = float(np.max(np.abs(left[order] - right[order])))
                scale = max(1.0, float(np.max(np.abs(left[order]))), float(np.max(np.abs(right[order]))))
                if jump <= JOIN_RTOL * scale:
                    continue
                where = (
                    f"Piecewise join {k} at t = {tj:g} s (piece {k - 1} -> piece {k}): "
                    f"the {DERIVATIVE_NAMES[order]} jumps by {jump:.3g} "
                    f"(left {np.array2string(left[order], precision=6)}, "
                    f"right {np.array2string(right[order], precision=6)}, tolerance {JOIN_RTOL * scale:.1g})"
                )
                if order <= 2:
                    raise TrajectoryError(
                        where + "; the planner needs position, velocity and acceleration continuous (C²) "
                        "and this cannot be accepted: blend the pieces, e.g. with NonicBlend"
                    )
                if order - 1 < self.min_continuity:
                    raise TrajectoryError(
                        where + f"; the planner wants C⁴. Pass min_continuity={order - 1} to accept this "
                        f"{DERIVATIVE_NAMES[order].split(' (')[0]} jump explicitly, or blend with NonicBlend"
                    )
                continuity = min(continuity, order - 1)
                break
        return continuity

    @property
    def duration(self) -> float:
        return float(self.times[-1] + self.pieces[-1].duration)

    @property
    def dim(self) -> int:
        return self.pieces[0].dim

    def _evaluate_all(self, t, max_order, out):
        # piece k takes the run [times[k], times[k + 1]) of the increasing times; the first
        # piece also what comes before 0 and the last what comes after its start
        cuts = [0, *np.searchsorted(t, self.times[1:]).tolist(), t.size]
        for k, piece in enumerate(self.pieces):
            a, b = cuts[k], cuts[k + 1]
            if a < b:
                piece._evaluate_all(t[a:b] - self.times[k], max_order, out[:, a:b])
        return out

    def _evaluate(self, t, order):
        return self._one_order(t, order)


def join_circle_leave(
    radius: float = 2.0,
    omega: float = math.pi / 10,
    blend: float = 8.0,
    revolutions: float = 1.5,
    *,
    approach: float | None = None,
) -> Piecewise:
    """The paper's join-circle-leave motion: rest, nonic blend onto a circle, revolutions, blend off, rest.

    The rest points lie on the circle's tangent lines, so each blend runs along the
    direction of motion at its end of the circle and neither swings out nor loops. The
    motion starts at rest at the origin, blends in ``blend`` seconds onto the circle at
    its lowest point ``(±approach, 0)`` (``+`` for ω > 0: counter-clockwise seen from above,
    moving +x there), matching position and derivatives 1..4, goes ``revolutions`` times
    around the circle of centre ``(±approach, radius)``, and blends in ``blend`` seconds to
    rest ``approach`` metres further along the tangent at the leave point. For half-integer
    revolutions the leave point is the top, diametrically opposite the join, and the
    motion ends at rest at ``(0, 2 radius)``.

    Each blend also has to bend the path from straight to the circle's curvature (it matches
    the centripetal acceleration, jerk and snap), so it bulges inwards from the tangent line
    by an amount that grows with ``|ω| blend``, and the speed rises monotonically only for
    approaches in a window around ``0.4 R |ω| blend``; the default ``approach`` is the middle
    of that window (:func:`_monotone_approach`), and the window closes near
    ``|ω| blend = 3`` rad. The default 8 s blends (``|ω| blend = 2.5`` rad) keep the bulge to
    0.42 m and the planners' error close to the paper's.

    Defaults: rest at (0, 0) → join (2.06, 0) at 8 s → 1.5 revolutions (30 s) → leave
    (2.06, 4) at 38 s → rest at (0, 4) at 46 s. C⁴ everywhere.

    Args:
        radius: Circle radius in [m].
        omega: Angular rate on the circle in [rad/s], nonzero.
        blend: Duration of each blend in [s].
        revolutions: Turns around the circle, > 0.
        approach: Distance in [m] along the tangent between each rest point and the circle,
            > 0; ``None`` for the middle of the window of monotone speed.

    Returns:
        A :class:`Piecewise` of 3 pieces, dim 2, duration ``2 blend + revolutions 2π/|ω|``.
    """
    radius = _positive(radius, "radius", "[m]")
    blend = _positive(blend, "blend", "[s]")
    revolutions = _positive(revolutions, "revolutions", "[1]")
    omega = _finite(omega, "omega", "[rad/s]")
    if omega == 0.0:
        raise TrajectoryError("omega must be nonzero in [rad/s]")
    circle = Circle(radius, omega, revolutions * 2.0 * math.pi / abs(omega))
    if approach is None:
        approach = _monotone_approach(circle, blend)
    approach = _positive(approach, "approach", "[m]")
    # the join is the circle's lowest point, moving ±x: put it `approach` ahead of the origin
    circle = Circle(radius, omega, circle.duration, np.array([math.copysign(approach, omega), radius]))
    on, off = circle.state(0.0), circle.state(circle.duration)
    rest_start = np.zeros((MAX_ORDER + 1, 2))
    rest_goal = np.zeros((MAX_ORDER + 1, 2))
    rest_goal[0] = off[0] + approach * off[1] / np.linalg.norm(off[1])  # further along the leave tangent
    return Piecewise((NonicBlend(rest_start, on, blend), circle, NonicBlend(off, rest_goal, blend)))


def _speed_excess(circle: Circle, blend: float, approach: float, samples: int = 401) -> float:
    """How far the join blend is from a monotone run-up along the tangent [m/s]: the speed's total
    variation minus its rise, plus how far x leaves [0, approach] per second of blend."""
    sign = math.copysign(1.0, circle.omega)
    shifted = Circle(circle.radius, circle.omega, circle.duration, np.array([sign * approach, circle.radius]))
    path = NonicBlend(np.zeros((MAX_ORDER + 1, 2)), shifted.state(0.0), blend)
    t = np.linspace(0.0, blend, samples)
    speed = np.linalg.norm(path.evaluate(t, 1), axis=1)
    along = sign * path.evaluate(t, 0)[:, 0]
    outside = max(0.0, -along.min(), along.max() - approach)
    return float(np.abs(np.diff(speed)).sum() - (speed[-1] - speed[0]) + outside / blend)


@functools.lru_cache(maxsize=64)
def _monotone_fraction(radius: float, omega: float, blend: float) -> float:
    """:func:`_monotone_approach` divided by ``R |ω| blend`` (computed once per geometry)."""
    circle = Circle(radius, omega, 2.0 * math.pi / abs(omega))
    scale = radius * abs(omega) * blend
    fractions = np.linspace(0.2, 0.8, 41)
    excess = np.array([_speed_excess(circle, blend, f * scale) for f in fractions])
    flat = np.flatnonzero(excess <= 1e-9 * radius * abs(omega))
    if flat.size == 0:
        return float(fractions[int(np.argmin(excess))])
    # the contiguous run of monotone fractions around the first one found
    lo = hi = int(flat[0])
    while hi + 1 in flat:
        hi += 1
    return float(0.5 * (fractions[lo] + fractions[hi]))


def _monotone_approach(circle: Circle, blend: float) -> float:
    """The middle of the window of approach distances [m] whose join blend has a monotone speed.

    The window is searched over ``[0.2, 0.8] R |ω| blend`` (and x kept between the rest point
    and the join); if it is empty (a long blend on a fast circle), the approach of the least
    non-monotone speed. By symmetry the leave blend then has a monotone falling speed too.
    """
    return _monotone_fraction(circle.radius, circle.omega, blend) * circle.radius * abs(circle.omega) * blend


# ---------------------------------------------------------------------- nonic splines


def _peak_norm(spline, times: np.ndarray, order: int, samples_per_segment: int = 256) -> float:
    """Peak over [times[0], times[-1]] of |d^order x/dt^order| (Euclidean norm), sampled then refined."""
    grid = np.unique(
        np.concatenate([np.linspace(a, b, samples_per_segment + 1) for a, b in zip(times[:-1], times[1:])])
    )
    values = np.linalg.norm(spline(grid, nu=order), axis=1)
    i = int(np.argmax(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    from scipy.optimize import minimize_scalar

    # The sampled peak underestimates the true one by O(h²); polish it locally.
    res = minimize_scalar(
        lambda s: -np.linalg.norm(spline(s, nu=order)),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-12 * max(1.0, times[-1])},
    )
    return max(float(values[i]), float(-res.fun))


def _make_spline(times: np.ndarray, points: np.ndarray):
    from scipy.interpolate import make_interp_spline

    rest = [(k, np.zeros(points.shape[1])) for k in range(1, MAX_ORDER + 1)]
    return make_interp_spline(times, points, k=9, bc_type=(rest, rest))


def _spline_segments(times: np.ndarray, points: np.ndarray) -> _LocalTaylor:
    """The segments of the spline through ``points`` (K + 1, dim) [m] at ``times`` (K + 1,) [s]
    as local Taylor sums.

    The spline is built about the points' middle, so that its coefficients' differences (its
    derivatives) do not lose digits to a large position. Derivatives 0..8 are continuous at
    the knots, so the spline gives them there whichever side it evaluates; the 9th is
    constant on a segment, taken at its middle. At both ends the spline is at rest
    (derivatives 1..4 zero up to rounding, made exactly zero), so it holds its end points
    outside ``[0, duration]``.
    """
    middle = 0.5 * (points.max(axis=0) + points.min(axis=0))
    spline = _make_spline(times, points - middle)
    centres = np.stack([times[:-1], 0.5 * (times[:-1] + times[1:]), times[1:]], axis=1).ravel()
    derivs = np.stack([spline(centres, nu=k) for k in range(_DEGREE + 1)], axis=1)
    derivs = derivs.reshape(times.size - 1, 3, _DEGREE + 1, -1)
    derivs[:, :, 0] += middle
    derivs[:, :, _DEGREE] = derivs[:, 1:2, _DEGREE]
    derivs[0, 0, 1 : MAX_ORDER + 1] = 0.0
    derivs[-1, -1, 1 : MAX_ORDER + 1] = 0.0
    return _LocalTaylor.of_segments(times, derivs)


@dataclass(frozen=True, eq=False)
class NonicSpline(Trajectory):
    """Degree-9 interpolating spline through waypoints, at rest (derivatives 1..4 zero) at both ends.

    It is the interpolant minimising ∫|x⁽⁵⁾|² dt with those end conditions
    (``scipy.interpolate.make_interp_spline`` with ``k=9``); C⁸ at interior knots, so
    C⁴ as the planner needs. Outside ``[0, duration]`` it holds its end points. Each
    segment is evaluated like a :class:`NonicBlend`, all derivative orders in one pass.

    Time allocation when ``times`` is None: knot times proportional to chord length
    (cumulative distance between waypoints), then the whole time axis scaled uniformly
    (speed scales as 1/α, acceleration as 1/α²) so that the peak speed is at most
    ``max_speed`` and the peak acceleration at most ``max_acceleration``, one of the
    two being active. Peaks are Euclidean norms, sampled and refined locally.

    Attributes:
        waypoints: Points, shape (K+1, dim), K+1 >= 2, in [m]; a 1-D array is dim 1.
        times: Knot times in [s], shape (K+1,), 0 first, strictly increasing; ``None``
            to allocate them as above (the allocated times are stored here).
        max_speed: Speed limit in [m/s] used when ``times`` is None.
        max_acceleration: Acceleration limit in [m/s^2] used when ``times`` is None.
        peak_speed: Peak speed of the result in [m/s].
        peak_acceleration: Peak acceleration of the result in [m/s^2].
    """

    waypoints: np.ndarray
    times: np.ndarray | None = None
    max_speed: float = 0.5
    max_acceleration: float = 0.5
    peak_speed: float = field(init=False)
    peak_acceleration: float = field(init=False)
    _poly: _LocalTaylor = field(init=False, repr=False)

    def __post_init__(self):
        try:
            points = np.array(self.waypoints, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TrajectoryError("NonicSpline waypoints must be an array of numbers, shape (K+1, dim)") from exc
        if points.ndim == 1:
            points = points[:, None]
        if points.ndim != 2 or points.shape[1] == 0:
            raise TrajectoryError(f"NonicSpline waypoints must have shape (K+1, dim), got {points.shape}")
        if points.shape[0] < 2:
            raise TrajectoryError(f"NonicSpline needs at least 2 waypoints, got {points.shape[0]}")
        bad = ~np.isfinite(points).all(axis=1)
        if bad.any():
            raise TrajectoryError(f"NonicSpline waypoint {int(np.flatnonzero(bad)[0])} is not finite")
        _bounded(points, "NonicSpline waypoints", "[m]")
        max_speed = _positive(self.max_speed, "NonicSpline max_speed", "[m/s]")
        max_acc = _positive(self.max_acceleration, "NonicSpline max_acceleration", "[m/s^2]")
        chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
        if (chords == 0.0).any():
            # A repeated point is no dwell (the spline would loop through it) and leaves
            # chord-length allocation a zero-length segment.
            k = int(np.flatnonzero(chords == 0.0)[0])
            raise TrajectoryError(
                f"NonicSpline waypoints {k} and {k + 1} are identical ({points[k]}); remove the duplicate "
                "(for a stop there, join two splines with Piecewise)"
            )
        if self.times is None:
            nominal = np.concatenate([[0.0], np.cumsum(chords)])
            spline = _make_spline(nominal, points)
            v0, a0 = _peak_norm(spline, nominal, 1), _peak_norm(spline, nominal, 2)
            alpha = max(v0 / max_speed, math.sqrt(a0 / max_acc))
            times = nominal * alpha
            peak_speed, peak_acc = v0 / alpha, a0 / alpha**2
        else:
            times = _as_times(self.times).copy()
            if times.size != points.shape[0]:
                raise TrajectoryError(
                    f"NonicSpline times must have one entry per waypoint ({points.shape[0]}), got {times.size}"
                )
            if times[0] != 0.0:
                raise TrajectoryError(f"NonicSpline times must start at 0 s, got {times[0]} s")
            steps = np.diff(times)
            if (steps <= 0).any():
                k = int(np.flatnonzero(steps <= 0)[0]) + 1
                raise TrajectoryError(f"NonicSpline times must be strictly increasing: times[{k}] = {times[k]} s")
            spline = _make_spline(times, points)
            peak_speed, peak_acc = _peak_norm(spline, times, 1), _peak_norm(spline, times, 2)
        object.__setattr__(self, "waypoints", _frozen(points))
        object.__setattr__(self, "times", _frozen(times))
        object.__setattr__(self, "max_speed", max_speed)
        object.__setattr__(self, "max_acceleration", max_acc)
        object.__setattr__(self, "peak_speed", peak_speed)
        object.__setattr__(self, "peak_acceleration", peak_acc)
        object.__setattr__(self, "_poly", _spline_segments(times, points))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def dim(self) -> int:
        return self.waypoints.shape[1]

    def _evaluate_all(self, t, max_order, out):
        return self._poly(t, out)

    def _evaluate(self, t, order):
        return self._one_order(t, order)


# ----------------------------------------------------------------- the paper's motions


def _line(start=(0.0, 0.0), goal=(2.0, 2.0), duration: float = 10.0) -> Nonic:
    return Nonic(start, goal, duration)


def _circle(radius: float = 2.0, omega: float = math.pi / 10, duration: float = 20.0, center=None) -> Circle:
    return Circle(radius, omega, duration, center)


def _figure8(ax=4.0, ay=4.0, wx=math.pi / 20, wy=math.pi / 10, duration=40.0) -> FigureEight:
    return FigureEight(ax, ay, wx, wy, duration)


#: Default waypoints of the "waypoints" motion [m]: a path around a corner, as a global planner gives.
_DEFAULT_WAYPOINTS = ((0.0, 0.0), (2.0, 0.0), (3.0, 1.0), (3.0, 3.0))


def _waypoints(points=_DEFAULT_WAYPOINTS, times=None, max_speed: float = 0.5, max_acceleration: float = 0.5):
    return NonicSpline(points, times, max_speed=max_speed, max_acceleration=max_acceleration)


@dataclass(frozen=True)
class _Motion:
    name: str
    build: Callable[..., Trajectory]
    summary: str
    needs: tuple[str, ...] = ()  # parameters without a default (waypoints' points)


_MOTIONS = {
    m.name: m
    for m in (
        _Motion("line", _line, "rest-to-rest nonic (0, 0) -> (2, 2) in 10 s"),
        _Motion("circle", _circle, "x = R sin ωt, y = R (1 - cos ωt), R = 2 m, ω = π/10 rad/s, 20 s"),
        _Motion("figure8", _figure8, "x = 4 sin(πt/20), y = 4 sin(πt/10), 40 s"),
        _Motion("join-circle-leave", join_circle_leave, "rest, tangent blend onto a circle, 1.5 revolutions, tangent blend off, rest; 46 s"),
        _Motion("waypoints", _waypoints, "nonic spline through waypoints, at rest at both ends", ("points",)),
    )
}

#: Names accepted by :func:`paper_motion`.
PAPER_MOTIONS = tuple(_MOTIONS)
#: The paper's four motions: those :func:`paper_motion` makes from its defaults alone (not waypoints).
DEFAULT_MOTIONS = tuple(name for name, m in _MOTIONS.items() if not m.needs)


def paper_motion(name: str, /, **params) -> Trajectory:
    """One of the paper's desired ball-centre motions (METHOD §5), dim 2.

    Args:
        name: One of :data:`PAPER_MOTIONS`:
            ``"line"`` (params ``start``, ``goal`` [m], ``duration`` [s]),
            ``"circle"`` (``radius`` [m], ``omega`` [rad/s], ``duration`` [s], ``center`` [m]),
            ``"figure8"`` (``ax``, ``ay`` [m], ``wx``, ``wy`` [rad/s], ``duration`` [s]),
            ``"join-circle-leave"`` (``radius`` [m], ``omega`` [rad/s], ``blend`` [s],
            ``revolutions``, ``approach`` [m]),
            ``"waypoints"`` (``points`` (K+1, 2) [m], ``times`` [s], ``max_speed`` [m/s],
            ``max_acceleration`` [m/s^2]).
        **params: Overrides of the defaults, which give the paper's motions.

    Raises:
        TrajectoryError: Unknown name or parameter (the message lists the valid ones).
    """
    motion = _MOTIONS.get(name)
    if motion is None:
        raise TrajectoryError(f"unknown motion {name!r}; valid names: {', '.join(PAPER_MOTIONS)}")
    valid = list(inspect.signature(motion.build).parameters)
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise TrajectoryError(
            f"motion {name!r} has no parameter {', '.join(map(repr, unknown))}; valid parameters: {', '.join(valid)}"
        )
    return motion.build(**params)
