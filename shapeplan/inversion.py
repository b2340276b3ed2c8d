"""Exact output tracking by stable inversion (the ``"exact"`` planner).

Given the desired output acceleration ÿ_d(t), the shape trajectory must satisfy the
output-form dynamic constraint (:mod:`shapeplan.dynamic_constraint`)

    A(q_s) q̈_s + h_s(q_s, q̇_s) + B(q_s) ÿ_d(t) = 0,

a second-order ODE whose linearisation ``A0 q̈_s + G0 q_s = −B0 ÿ_d`` is hyperbolic for a
balancing system: rates ±λ. Integrating it forward diverges; the bounded solution is
non-causal (Devasia, Chen & Paden 1996): the robot leans *before* the motion starts
(pre-actuation) and settles *after* it ends (post-actuation). We solve it as a two-point
boundary-value problem on one window:

* periodic motions: periodic boundary conditions over one period;
* other motions: the window is extended by ``ln(1/ε)/λ_min`` on each side (ε = 1e-10) so
  that the bounded solution has decayed to ε of its size at both ends, where the
  boundary conditions "at rest on the equilibrium" then hold to ε. A motion that does not
  start or end at rest has its forcing faded out smoothly beyond the extension, which
  changes the solution inside the motion by less than ε.

Either way the window is periodic to ε, so q_s is represented by its samples on a
uniform grid and differentiated spectrally (FFT): q̇_s and q̈_s are the exact time
derivatives of the trigonometric interpolant of q_s. The nonlinear equation is solved by
chord iterations with the linearised operator, diagonal in frequency,
``(−ω² A0 + G0)⁻¹`` (invertible for every ω when G0 is negative definite: no resonance),
first on a coarse grid, then on the fine one starting from the Fourier-interpolated coarse
solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft as sfft

from .dynamic_constraint import Linearization, OutputConstraint, output_constraint
from .errors import PlanningError
from .system import System
from .trajectories import Trajectory

__all__ = ["InversionResult", "solve_stable_inversion", "EPSILON"]

#: Relative size of the bounded solution at the window ends (sets the pre/post windows).
EPSILON = 1e-10


@dataclass(frozen=True)
class InversionResult:
    """Solution of the stable-inversion problem on a uniform grid.

    Attributes:
        t: Grid times [s], shape (N,).
        qs, dqs, ddqs: Shape trajectory and its spectral derivatives, (N, m), in [rad], [rad/s], [rad/s^2].
        ydd: Desired output acceleration used as forcing [m/s^2], (N, m).
        constraint: The dynamic constraint evaluated at the solution (B, r on the grid).
        periodic: Whether periodic boundary conditions were used.
        iterations: Chord iterations (coarse + fine).
        converged: Whether the last update was below the tolerance.
        update: Size of the last update [rad].
        pre, post: Pre- and post-actuation windows [s].
    """

    t: np.ndarray
    qs: np.ndarray
    dqs: np.ndarray
    ddqs: np.ndarray
    ydd: np.ndarray
    constraint: OutputConstraint
    periodic: bool
    iterations: int
    converged: bool
    update: float
    pre: float
    post: float


def _is_periodic(trajectory: Trajectory) -> bool:
    period = trajectory.period
    if period is None:
        return False
    cycles = trajectory.duration / period
    return round(cycles) >= 1 and abs(cycles - round(cycles)) < 1e-9


def _at_rest(trajectory: Trajectory, t: float) -> bool:
    d = trajectory.derivatives(np.array([t]))[1:, 0, :]
    return bool(np.abs(d).max() < 1e-12)


def _fade(t: np.ndarray, start: float, stop: float, length: float) -> np.ndarray:
    """C^∞ window: 1 on [start, stop], 0 beyond ``length`` outside it."""

    def step(s):
        s = np.clip(s, 0.0, 1.0)
        a = np.where(s > 0, np.exp(-1.0 / np.maximum(s, 1e-300)), 0.0)
        b = np.where(s < 1, np.exp(-1.0 / np.maximum(1 - s, 1e-300)), 0.0)
        return a / (a + b)

    return step((t - (start - length)) / length) * step(((stop + length) - t) / length)


class _Spectral:
    """Spectral derivatives and the inverse linearised operator on a periodic grid of N samples."""

    def __init__(self, N: int, length: float, lin: Linearization):
        self.N = N
        w = 2 * np.pi * sfft.rfftfreq(N, d=length / N)
        self.iw = 1j * w
        if N % 2 == 0:
            self.iw[-1] = 0.0  # the Nyquist mode has no well-defined odd derivative
        self.w2 = w**2
        op = -self.w2[:, None, None] * lin.A0[None] + lin.G0[None]
        self.op_inv = np.linalg.inv(op)

    def derivatives(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        qh = sfft.rfft(q, axis=0)
        dq = sfft.irfft(self.iw[:, None] * qh, n=self.N, axis=0)
        ddq = sfft.irfft(-self.w2[:, None] * qh, n=self.N, axis=0)
        return dq, ddq

    def correction(self, residual: np.ndarray) -> np.ndarray:
        rh = sfft.rfft(residual, axis=0)
        return sfft.irfft(np.einsum("kij,kj->ki", self.op_inv, rh), n=self.N, axis=0)


def _chord(system, spectral: _Spectral, ydd, q, tol, max_iter):
    update = np.inf
    for k in range(1, max_iter + 1):
        dq, ddq = spectral.derivatives(q)
        c = output_constraint(system, q, dq, ddq)
        delta = spectral.correction(c.residual(ydd))
        q = q - delta
        update = float(np.abs(delta).max())
        if not np.isfinite(update) or update > 10.0:
            raise PlanningError(
                "stable inversion diverged: the motion asks for shape excursions far from upright "
                f"(update {update:.3g} rad at iteration {k}); slow the motion down or reduce its accelerations"
            )
        if update <= tol:
            return q, k, True, update
    return q, max_iter, False, update


def solve_stable_inversion(
    system: System,
    trajectory: Trajectory,
    lin: Linearization,
    dt: float,
    *,
    tol: float = 1e-13,
    max_iter: int = 60,
    coarse_dt: float | None = None,
) -> InversionResult:
    """Solve for the bounded shape trajectory that makes the output follow ``trajectory`` exactly.

    Args:
        system: The system (decoupled coordinates).
        trajectory: Desired output, dim m.
        lin: Linearisation at the origin (:func:`~shapeplan.dynamic_constraint.linearize`).
        dt: Output sample period [s].
        tol: Stop when the largest chord update is below this [rad].
        max_iter: Iteration limit per grid.
        coarse_dt: Sample period of the coarse pre-solve [s]; default from the zero-dynamics rate.
    """
    rates = lin.rates
    if np.any(rates <= 0):
        raise PlanningError(
            f"the zero dynamics are not unstable-hyperbolic (rates {rates}): stable inversion needs "
            "∂G_s/∂q_s negative definite at the origin (an upright balancing system)"
        )
    lam_min, lam_max = float(rates.min()), float(rates.max())
    periodic = _is_periodic(trajectory)
    if periodic:
        start, length = 0.0, float(trajectory.period)
        N = max(16, int(round(length / dt)))
        pre = post = 0.0
        fade = None
    else:
        pre = post = float(np.log(1.0 / EPSILON) / lam_min)
        taper = 0.0 if (_at_rest(trajectory, 0.0) and _at_rest(trajectory, trajectory.duration)) else pre
        start = -pre - taper
        N = sfft.next_fast_len(int(np.ceil((trajectory.duration + 2 * (pre + taper)) / dt)), real=True)
        length = N * dt
        post = length - trajectory.duration - pre - 2 * taper
        fade = (0.0 - pre, trajectory.duration + pre, taper) if taper > 0 else None
    t = start + np.arange(N) * (length / N)

    def forcing(times):
        ydd = trajectory.evaluate(times, 2)
        if fade is not None:
            ydd = ydd * _fade(times, *fade)[:, None]
        return ydd

    ydd = forcing(t)
    m = system.n_s
    # Coarse pre-solve: the residual is smooth in time, so most iterations run on few samples.
    coarse_dt = coarse_dt if coarse_dt is not None else min(0.05, 0.15 / lam_max)
    iterations = 0
    q = np.zeros((N, m))
    if coarse_dt > 1.5 * length / N:
        Nc = sfft.next_fast_len(max(16, int(np.ceil(length / coarse_dt))), real=True)
        tc = start + np.arange(Nc) * (length / Nc)
        coarse = _Spectral(Nc, length, lin)
        qc, it, _, _ = _chord(system, coarse, forcing(tc), np.zeros((Nc, m)), tol * 1e3, max_iter)
        iterations += it
        q = sfft.irfft(sfft.rfft(qc, axis=0), n=N, axis=0) * (N / Nc)
    fine = _Spectral(N, length, lin)
    q, it, converged, update = _chord(system, fine, ydd, q, tol, max_iter)
    iterations += it
    dq, ddq = fine.derivatives(q)
    constraint = output_constraint(system, q, dq, ddq)
    return InversionResult(t, q, dq, ddq, ydd, constraint, periodic, iterations, converged, update, pre, post)
