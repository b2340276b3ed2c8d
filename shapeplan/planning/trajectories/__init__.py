"""Desired output trajectories with analytic derivatives up to the 4th.

The planner (METHOD §4) needs the desired external trajectory ``q_x^d(t)`` and its
derivatives up to order four: ``q̈_x^d`` for ``q_s^p = K_q q̈_x^d``, the jerk for
``q̇_s^p`` and the snap for ``q̈_s^p``. Every trajectory here follows one evaluation
contract (as ``toppra``'s ``path(s, order)``), that of :class:`~.trajectory.Trajectory`:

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

- a rest-to-rest motion (:class:`~.nonic.Nonic`, :class:`~.nonic_spline.NonicSpline`)
  holds its end points with zero derivatives;
- :class:`~.nonic.NonicBlend` continues with the 4th-order Taylor polynomial of its
  boundary state (C⁴ at both ends; a hold when that end is at rest);
- analytic periodic motions (:class:`~.curves.Circle`, :class:`~.curves.FigureEight`) keep going;
- :class:`~.piecewise.Piecewise` uses its first piece before 0 and its last piece after the end.

The paper's motions (METHOD §5) are built by :func:`~.motions.paper_motion`.

The package owns, a module each: the contract and its input checks (:mod:`.trajectory`),
the degree-9 polynomial evaluation the nonic motions share (:mod:`.local_taylor`), the
rest-to-rest and state-to-state nonics (:mod:`.nonic`), the waypoint spline
(:mod:`.nonic_spline`), the composition in time (:mod:`.piecewise`), the paper's curves
(:mod:`.curves`) and the registry of named motions (:mod:`.motions`). Every public name is
imported from here: ``from shapeplan.planning.trajectories import paper_motion``.
"""

from __future__ import annotations

from .curves import Circle, FigureEight, join_circle_leave
from .motions import DEFAULT_MOTIONS, PAPER_MOTIONS, paper_motion
from .nonic import Nonic, NonicBlend
from .nonic_spline import NonicSpline
from .piecewise import JOIN_RTOL, Piecewise
from .trajectory import DERIVATIVE_NAMES, MAX_ORDER, Selection, Trajectory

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
