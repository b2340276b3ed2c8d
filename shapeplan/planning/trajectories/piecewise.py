"""Trajectories one after another in time: :class:`Piecewise`, checked for continuity at every join."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Integral

import numpy as np

from ...errors import TrajectoryError
from .trajectory import DERIVATIVE_NAMES, MAX_ORDER, Trajectory, _as_times, _check_start_times, _frozen

__all__ = ["Piecewise", "JOIN_RTOL"]

#: Relative tolerance of the continuity check at a Piecewise join.
JOIN_RTOL = 1e-9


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
            _check_start_times(times, "Piecewise")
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

    _evaluate = Trajectory._one_order
