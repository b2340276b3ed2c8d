"""The trajectory contract: :class:`Trajectory`, its evaluation, and the checks of its inputs.

A trajectory is a value ``x(t)`` in R^dim with analytic derivatives up to order
:data:`MAX_ORDER`; ``evaluate(t, order)`` returns shape ``(N, dim)`` and
``derivatives(t, max_order)`` shape ``(max_order + 1, N, dim)``. A subclass gives its
``dim`` and either one order at a time (``_evaluate``) or all orders at once
(``_evaluate_all``). :class:`Selection` restricts a trajectory to some components.

The checks here (times, orders, positive and finite numbers, points) are those every
trajectory applies to its arguments, so that all of them refuse bad input in the same words.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from numbers import Integral

import numpy as np

from ...errors import TrajectoryError
from ...validation import MAX_MAGNITUDE

__all__ = ["Trajectory", "Selection", "MAX_ORDER", "DERIVATIVE_NAMES"]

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


# ------------------------------------------------------------------- checks of the inputs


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


def _check_start_times(times: np.ndarray, owner: str) -> None:
    """Refuse start times (K,) [s] that do not begin at 0 or do not strictly increase; ``owner`` names the class."""
    if times[0] != 0.0:
        raise TrajectoryError(f"{owner} times must start at 0 s, got {times[0]} s")
    steps = np.diff(times)
    if (steps <= 0).any():
        k = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise TrajectoryError(f"{owner} times must be strictly increasing: times[{k}] = {times[k]} s")


# ------------------------------------------------------------------------ the contract


class Trajectory(ABC):
    """A desired output trajectory ``x(t)`` in R^dim with analytic derivatives up to the 4th.

    Attributes:
        duration: Length of the window of interest ``[0, duration]``, in [s].
        dim: Number of components ``m`` (2 for a ground-plane XY path).
        period: Period in [s] if the motion is periodic (the planner can then use
            periodic boundary conditions), else ``None``.

    Outside ``[0, duration]`` the trajectory continues naturally, as
    :mod:`shapeplan.planning.trajectories` describes for each kind.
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

        This is the boundary state a :class:`~.nonic.NonicBlend` takes.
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

    def _evaluate_all(self, t, max_order, out):
        full = np.empty((max_order + 1, t.size, self.trajectory.dim))
        out[...] = self.trajectory._evaluate_all(t, max_order, full)[:, :, list(self.indices)]
        return out

    _evaluate = Trajectory._one_order

