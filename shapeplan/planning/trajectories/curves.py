"""The paper's curves: :class:`Circle` and :class:`FigureEight`, and :func:`join_circle_leave`.

The circle and the figure-8 are analytic and periodic: sinusoids whose derivatives of every
order come from one sine and one cosine per frequency, and which keep going outside their
window. :func:`join_circle_leave` blends from rest onto a circle and back to rest (a
:class:`~.piecewise.Piecewise` of two :class:`~.nonic.NonicBlend` and a :class:`Circle`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ...errors import TrajectoryError
from .nonic import NonicBlend
from .piecewise import Piecewise
from .trajectory import MAX_ORDER, Trajectory, _finite, _point, _positive

__all__ = ["Circle", "FigureEight", "join_circle_leave"]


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

    _evaluate = Trajectory._one_order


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

    _evaluate = Trajectory._one_order

    @classmethod
    def with_turns(cls, radius: float = 1.0, speed: float = 0.5, laps: int = 1) -> "FigureEight":
        """A figure-8 whose tightest turn has ``radius`` [m] and whose peak speed is ``speed`` [m/s].

        ``x = 4 a sin(w t)``, ``y = a sin(2 w t)``: with this aspect the turns at the lobes are the
        tightest, their radius ``0.9316 a`` (measured on the curve, below) and the peak speed, at
        the crossing, ``√20 a w``. A two-wheeler's figure-8 (it turns through every point of it).
        """
        radius, speed = _positive(radius, "radius", "[m]"), _positive(speed, "speed", "[m/s]")
        u = np.linspace(0.0, 2.0 * math.pi, 100_001)  # unit amplitude and frequency
        vx, vy, ax_, ay_ = 4 * np.cos(u), 2 * np.cos(2 * u), -4 * np.sin(u), -4 * np.sin(2 * u)
        curvature = np.abs(vx * ay_ - vy * ax_) / np.hypot(vx, vy) ** 3
        tightest = 1.0 / float(curvature.max())
        a = radius / tightest
        w = speed / (math.sqrt(20.0) * a)
        return cls(4 * a, a, w, 2 * w, laps * 2 * math.pi / w)


# ---------------------------------------------------------- onto a circle and off it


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
        A :class:`~.piecewise.Piecewise` of 3 pieces, dim 2, duration ``2 blend + revolutions 2π/|ω|``.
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
