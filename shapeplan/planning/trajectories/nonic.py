"""Rest-to-rest and state-to-state degree-9 motions: :class:`Nonic` and :class:`NonicBlend`.

Both are one polynomial that meets position and derivatives 1..4 at each end, so the
planner gets the C⁴ motion it needs; both are evaluated as local Taylor sums
(:mod:`.local_taylor`). A :class:`Nonic` holds its end points outside its move; a
:class:`NonicBlend` continues with the 4th-order Taylor polynomial of its boundary states.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import TrajectoryError
from .local_taylor import _LocalTaylor
from .trajectory import MAX_ORDER, Trajectory, _finite, _frozen, _point, _positive

__all__ = ["Nonic", "NonicBlend"]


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

    _evaluate = Trajectory._one_order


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

    _evaluate = Trajectory._one_order
