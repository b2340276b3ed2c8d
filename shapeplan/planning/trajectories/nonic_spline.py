"""The waypoint spline: :class:`NonicSpline`, degree 9 through waypoints, at rest at both ends.

The spline is scipy's interpolant (``make_interp_spline``, ``k=9``), with knot times given
or allocated to speed and acceleration limits; it is then evaluated segment by segment as
local Taylor sums (:mod:`.local_taylor`). scipy's ``interpolate`` and ``optimize`` are
imported only when a spline is built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...errors import TrajectoryError
from .local_taylor import _DEGREE, _LocalTaylor
from .trajectory import MAX_ORDER, Trajectory, _as_times, _bounded, _check_start_times, _frozen, _positive

__all__ = ["NonicSpline"]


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
    segment is evaluated like a :class:`~.nonic.NonicBlend`, all derivative orders in one pass.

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
            _check_start_times(times, "NonicSpline")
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

    _evaluate = Trajectory._one_order
