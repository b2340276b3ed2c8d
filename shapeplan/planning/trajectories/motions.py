"""The paper's desired motions by name (METHOD §5): :func:`paper_motion` and its registry.

Each name is a builder with the paper's values as defaults; :data:`PAPER_MOTIONS` lists
the names and :data:`DEFAULT_MOTIONS` those built from their defaults alone.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass

from ...errors import TrajectoryError
from .curves import Circle, FigureEight, join_circle_leave
from .nonic import Nonic
from .nonic_spline import NonicSpline
from .trajectory import Trajectory

__all__ = ["paper_motion", "PAPER_MOTIONS", "DEFAULT_MOTIONS"]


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
