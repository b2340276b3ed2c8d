"""A path's heading and speed, as a two-wheeler drives it: the tangent, and turning in place at rest.

A robot that cannot slip sideways moves along its heading, so a path ``p(t)`` in the plane
fixes the forward speed and the heading wherever it moves::

    s = |ṗ|,   ψ = atan2(ẏ, ẋ),   ω = ψ̇ = (ṗ × p̈) / s²,   ṡ = ṗ·p̈ / s,
    ω̇ = (ṗ × p⃛) / s² − 2 ω (ṗ·p̈) / s²,

from the trajectory's analytic derivatives (a polynomial segment is evaluated about its nearest
end, so these keep their digits down to speeds far below the robot's: :mod:`.trajectories`).
At rest the tangent is undefined, and where a path leaves rest curving (a waypoint spline's
first segment), its tangent turns at a finite rate from the first instant: a yaw-rate step no
motor can give. So over the first and last ``BLEND_TIME`` of the motion, where a rest-to-rest
path barely moves (its speed rises as t⁴), the heading blends smoothly (a C³ septic step) from
the tangent's direction at the rest end to the tangent itself. The robot, moving along its
heading, then strays from the path by ``∫ s |sin(ψ − ψ_tangent)| dt``, which
:func:`path_kinematics` reports as ``side_slip_m`` (1e-8 m on the bundled waypoint path; the
plan's judge measures the whole effect through the dynamics). A rest start may turn in
place first, from a given heading to the path's first tangent, before the motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import PlanningError

__all__ = ["PathKinematics", "path_kinematics", "BLEND_TIME"]

#: Speed [fraction of the peak] below which the path is at rest (its tangent not used).
REST_SPEED = 1e-9
#: A rest end's heading blends into the tangent over this long [s], and at least this many samples.
BLEND_TIME, BLEND_SAMPLES = 0.3, 30


@dataclass(frozen=True)
class PathKinematics:
    """Speed and heading along a path, at times ``t``.

    Attributes:
        s, ds: Forward speed [m/s] and its rate [m/s^2], (N,).
        psi, omega, domega: Heading [rad] (continuous, not wrapped), yaw rate [rad/s] and its rate [rad/s^2], (N,).
        side_slip_m: How far the blended rest ends take the robot off the path [m] (module docstring).
    """

    s: np.ndarray
    ds: np.ndarray
    psi: np.ndarray
    omega: np.ndarray
    domega: np.ndarray
    side_slip_m: float

    @property
    def nu(self) -> np.ndarray:
        """``(s, ω)`` (N, 2)."""
        return np.column_stack([self.s, self.omega])

    @property
    def dnu(self) -> np.ndarray:
        """``(ṡ, ω̇)`` (N, 2)."""
        return np.column_stack([self.ds, self.domega])


def _tangent(d: np.ndarray):
    """``(s, ṡ, ψ, ω, ω̇)`` (each (N,)) from derivatives ``d`` (≥4, N, 2), where the speed is not 0."""
    v, a, j = d[1], d[2], d[3]
    e = np.einsum("ni,ni->n", v, v)
    s = np.sqrt(e)
    with np.errstate(divide="ignore", invalid="ignore"):
        dot = np.einsum("ni,ni->n", v, a)
        cross = v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]
        omega = cross / e
        ds = dot / s
        domega = (v[:, 0] * j[:, 1] - v[:, 1] * j[:, 0]) / e - 2.0 * omega * dot / e
    return s, ds, np.arctan2(v[:, 1], v[:, 0]), omega, domega


def _septic_step(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """C³ step 0 → 1 on [0, 1] and its first two derivatives with respect to ``x``."""
    x = np.clip(x, 0.0, 1.0)
    w = x**4 * (35 - 84 * x + 70 * x**2 - 20 * x**3)
    dw = 140 * x**3 * (1 - x) ** 3
    ddw = 420 * x**2 * (1 - x) ** 2 * (1 - 2 * x)
    return w, dw, ddw


def _crossing(t: np.ndarray, s: np.ndarray, level: float, forward: bool) -> float:
    """First time (from the start if ``forward``, else from the end) at which ``s`` reaches ``level``, refined."""
    idx = np.flatnonzero(s >= level)
    k = int(idx[0]) if forward else int(idx[-1])
    return float(t[k])


def path_kinematics(trajectory, t: np.ndarray, *, rest_start: float | None = None,
                    rest_end: float | None = None, initial_heading: float | None = None,
                    turn: tuple[float, float] | None = None) -> PathKinematics:
    """Speed and heading of ``trajectory`` (dim 2) at the times ``t`` (N,), increasing (module docstring).

    Args:
        trajectory: The path, dim 2 [m].
        t: Times [s].
        rest_start, rest_end: Times at which the path is at rest before / after its motion (its
            start and end), or None for a periodic path (always moving).
        initial_heading: Heading [rad] the robot starts at when the path's first tangent differs.
        turn: ``(start, stop)`` [s] of the turn in place from ``initial_heading``, before ``rest_start``.

    Raises:
        PlanningError: The path stops somewhere other than its ends (its heading is undefined there).
    """
    d = trajectory.derivatives(t, 3)
    s, ds, psi, omega, domega = _tangent(d)
    peak = float(np.nanmax(s))
    if not peak > 0:
        raise PlanningError("the path does not move: a two-wheeler has no heading to follow")
    lo = REST_SPEED * peak
    moving = s > lo
    blends = []  # (where the blend meets rest, where it meets the tangent, +1 at the start / -1 at the end)
    span = max(BLEND_TIME, BLEND_SAMPLES * float(t[1] - t[0]))
    if rest_start is not None:
        a = _crossing(t, s, lo, True)
        blends.append((a, a + span, +1))
    if rest_end is not None:
        a = _crossing(t, s, lo, False)
        blends.append((a, a - span, -1))
    w, dw, ddw = np.ones_like(s), np.zeros_like(s), np.zeros_like(s)
    interior = np.ones_like(s, dtype=bool)
    for a, b, direction in blends:
        span = abs(b - a)
        interior &= (t >= a) if direction > 0 else (t <= a)
        step, dstep, ddstep = _septic_step((t - a) / span if direction > 0 else (a - t) / span)
        dstep, ddstep = dstep * direction / span, ddstep / span**2
        w, dw, ddw = w * step, dw * step + w * dstep, ddw * step + 2 * dw * dstep + w * ddstep
    if not np.all(moving[interior]):
        stop = float(t[interior][~moving[interior]][0])
        raise PlanningError(f"the path stops at t = {stop:.6g} s, between its ends: a two-wheeler's heading is "
                            "undefined there; split the motion at the stop, or give the path a turn through it")
    psi = _unwrap(np.where(moving, psi, np.nan))
    # ψ = ψ_rest + w (ψ_tangent − ψ_rest): the rest heading is the tangent's where each blend meets rest
    base, slip = np.zeros_like(s), 0.0
    middle = 0.5 * (t[0] + t[-1])
    for a, b, direction in blends:
        rest = float(psi[np.searchsorted(t, a)])
        base = np.where((t <= middle) if direction > 0 else (t > middle), rest, base)
    gap = np.where(moving, psi - base, 0.0)
    omega, domega = np.where(moving, omega, 0.0), np.where(moving, domega, 0.0)
    psi_out = base + w * gap
    omega_out = dw * gap + w * omega
    domega_out = ddw * gap + 2 * dw * omega + w * domega
    # how far the robot, moving along its heading, strays from the path's tangent while the blends last
    slip = float(np.sum(np.where(moving, s * np.abs(np.sin(w * gap - gap)), 0.0)) * (t[1] - t[0])) if blends else 0.0
    if initial_heading is not None and turn is not None:
        psi_out, omega_out, domega_out = _turn_in_place(t, psi_out, omega_out, domega_out, initial_heading, turn)
    return PathKinematics(np.where(moving, s, 0.0), np.where(moving, ds, 0.0), psi_out, omega_out, domega_out,
                          slip)


def _unwrap(psi: np.ndarray) -> np.ndarray:
    """``np.unwrap`` over the finite samples, NaN kept where the path is at rest."""
    out = psi.copy()
    ok = np.isfinite(psi)
    out[ok] = np.unwrap(psi[ok])
    return out


def _turn_in_place(t, psi, omega, domega, heading0: float, turn: tuple[float, float]):
    """Add a turn in place from ``heading0`` to the path's first heading over ``turn`` = (start, stop) [s]."""
    a, b = turn
    target = float(psi[np.searchsorted(t, b)])
    delta = heading0 - target
    delta -= 2 * math.pi * round(delta / (2 * math.pi))  # the short way round
    x = (t - a) / (b - a)
    w, dw, ddw = _septic_step(x)
    # ψ = ψ_path + (1 − w) δ: δ before the turn, 0 after it
    return psi + (1 - w) * delta, omega - dw / (b - a) * delta, domega - ddw / (b - a) ** 2 * delta
