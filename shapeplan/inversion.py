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

from .dynamic_constraint import Linearization, OutputCoefficients, inverse_batched, output_coefficients
from .errors import PlanningError
from .system import System
from .trajectories import Trajectory

__all__ = ["InversionResult", "solve_stable_inversion", "EPSILON"]

#: Relative size of the bounded solution at the window ends (sets the pre/post windows).
EPSILON = 1e-10
#: Largest fine-grid step [rad] taken with the coarse grid's coefficients; a larger one goes on
#: with chord iterations on the fine grid.
FINE_STEP_MAX = 1e-6


@dataclass(frozen=True)
class InversionResult:
    """Solution of the stable-inversion problem on a uniform grid.

    Attributes:
        t: Grid times [s], shape (N,).
        qs, dqs, ddqs: Shape trajectory and its spectral derivatives, (N, m), in [rad], [rad/s], [rad/s^2].
        desired: Desired output and its first two derivatives on the grid, (3, N, m), in
            [m], [m/s], [m/s^2] (the forcing is ``desired[2]``, faded outside the plan when
            the motion does not start and end at rest).
        M_sx: The coupling block M_sx(q_s(t)) along the solution, (N, m, m) (spectrally
            interpolated from the coarse grid; it multiplies only tiny residuals downstream).
        periodic: Whether periodic boundary conditions were used.
        iterations: Chord iterations (coarse + fine).
        converged: Whether the last update was below the tolerance.
        update: Size of the last update [rad].
        pre, post: Pre- and post-actuation windows [s].
        coarse_step: Sample period of the grid the dynamics were evaluated on [s].
    """

    t: np.ndarray
    qs: np.ndarray
    dqs: np.ndarray
    ddqs: np.ndarray
    desired: np.ndarray
    M_sx: np.ndarray
    periodic: bool
    iterations: int
    converged: bool
    update: float
    pre: float
    post: float
    coarse_step: float


def _is_periodic(trajectory: Trajectory) -> bool:
    period = trajectory.period
    if period is None:
        return False
    cycles = trajectory.duration / period
    return round(cycles) >= 1 and abs(cycles - round(cycles)) < 1e-9


def _at_rest(trajectory: Trajectory, *t: float) -> bool:
    """Whether the output is at rest (every derivative zero) at each of the times ``t`` [s]."""
    d = trajectory.derivatives(np.array(t))[1:]
    return bool(np.abs(d).max() < 1e-12)


def _fade(t: np.ndarray, start: float, stop: float, length: float) -> np.ndarray:
    """C^∞ window: 1 on [start, stop], 0 beyond ``length`` outside it."""

    def step(s):
        s = np.clip(s, 0.0, 1.0)
        a = np.where(s > 0, np.exp(-1.0 / np.maximum(s, 1e-300)), 0.0)
        b = np.where(s < 1, np.exp(-1.0 / np.maximum(1 - s, 1e-300)), 0.0)
        return a / (a + b)

    return step((t - (start - length)) / length) * step(((stop + length) - t) / length)


def _resample(x: np.ndarray, n: int) -> np.ndarray:
    """Trigonometric interpolation of periodic samples ``x`` (N, ...) onto ``n`` samples."""
    return sfft.irfft(sfft.rfft(x, axis=0), n=n, axis=0) * (n / x.shape[0])


class _Spectral:
    """Spectral derivatives and the inverse linearised operator on a periodic grid of N samples."""

    def __init__(self, N: int, length: float, lin: Linearization):
        self.N = N
        w = 2 * np.pi * sfft.rfftfreq(N, d=length / N)
        self.iw = 1j * w
        if N % 2 == 0:
            self.iw[-1] = 0.0  # the Nyquist mode has no well-defined odd derivative
        self.w2 = w**2
        self.G0, self.B0 = lin.G0, lin.B0
        op = -self.w2[:, None, None] * lin.A0[None] + lin.G0[None]
        self.op_inv = inverse_batched(op)

    def derivatives(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        qh = sfft.rfft(q, axis=0)
        dq = sfft.irfft(self.iw[:, None] * qh, n=self.N, axis=0)
        ddq = sfft.irfft(-self.w2[:, None] * qh, n=self.N, axis=0)
        return dq, ddq

    def correction(self, residual: np.ndarray) -> np.ndarray:
        rh = sfft.rfft(residual, axis=0)
        return sfft.irfft(np.einsum("kij,kj->ki", self.op_inv, rh), n=self.N, axis=0)


def _interpolated(c: OutputCoefficients, q_at: np.ndarray, q: np.ndarray, G0: np.ndarray) -> OutputCoefficients:
    """Coefficients ``c`` evaluated at shapes ``q_at`` (n, m), interpolated spectrally onto the grid of ``q`` (N, m).

    Gravity's part that is linear in the shape, ``G0 q_s``, is taken out of ``h_s`` before
    interpolating and added back with the fine shape: it carries the kinks of the desired
    motion (the shape is only finitely smooth where a rest-to-rest motion starts and stops),
    which a coarse interpolant would smear (3e-8 m on the ballbot's line at 0.2 s), while the
    remainder is second order in the shape (the inertia's dependence on the shape is too, at
    an upright equilibrium).
    """
    n, N = q_at.shape[0], q.shape[0]
    h_rest = c.h - q_at @ G0.T
    fine = _resample(np.concatenate([c.B.reshape(n, -1), c.A.reshape(n, -1), h_rest], axis=1), N)
    nb, na = c.B[0].size, c.A[0].size
    return OutputCoefficients(fine[:, :nb].reshape(N, *c.B.shape[1:]), fine[:, nb:nb + na].reshape(N, *c.A.shape[1:]),
                              fine[:, nb + na:] + q @ G0.T, c.M_sx)


def _check_update(update: float, k: int) -> None:
    if not np.isfinite(update) or update > 10.0:
        raise PlanningError(
            "stable inversion diverged: the motion asks for shape excursions far from upright "
            f"(update {update:.3g} rad at iteration {k}); slow the motion down or reduce its accelerations"
        )


def _remaining(update: float, previous: float) -> float:
    """Estimated distance [rad] from the solution after a chord update, from the last two updates.

    The chord iteration converges linearly; with the contraction ``θ`` measured as the ratio of
    the last two updates, the error left after an update ``Δ`` is about ``θ / (1 − θ) |Δ|``
    (Hairer & Wanner, *Solving ODEs II*, §IV.8). Without a measured contraction, ``|Δ|`` itself.
    """
    theta = update / previous if np.isfinite(previous) and previous > 0 else 1.0
    return theta / (1.0 - theta) * update if theta < 0.5 else update


def _chord(system, spectral: _Spectral, ydd, tol, max_iter, q=None, stride: int = 1):
    """Chord iterations; the coefficients are evaluated every ``stride`` samples and interpolated.

    From rest (``q`` None) the first iterate is the linear solution: the coefficients at the
    origin are those of the linearisation, so it needs no dynamics evaluation.

    Returns ``(q, c, q_at, iterations, converged, update)``: the solution, the coefficients of
    the last evaluation (on the evaluation samples) and the shapes they were evaluated at.
    """
    k, c, q_at, update = 0, None, None, np.inf
    if q is None:
        q = -spectral.correction(ydd @ spectral.B0.T)  # the residual at rest is B0 ÿ
        k, update = 1, float(np.abs(q).max())
        _check_update(update, k)
        if update <= tol:
            return q, c, q_at, k, True, update
    while k < max_iter:
        k += 1
        dq, ddq = spectral.derivatives(q)
        q_at = q[::stride]
        c = output_coefficients(system, q_at, dq[::stride])
        fine = c if stride == 1 else _interpolated(c, q_at, q, spectral.G0)
        delta = spectral.correction(fine.residual(ddq, ydd))
        q = q - delta
        previous, update = update, float(np.abs(delta).max())
        _check_update(update, k)
        if _remaining(update, previous) <= tol:
            return q, c, q_at, k, True, update
    return q, c, q_at, k, False, update


def _grid(trajectory: Trajectory, lin: Linearization, dt: float, coarse_dt: float | None):
    """Window start, length, fine sample count N, stride c (N = c * Nc), pre/post, fade."""
    lam_min, lam_max = float(lin.rates.min()), float(lin.rates.max())
    coarse_dt = coarse_dt if coarse_dt is not None else min(0.2, 0.6 / lam_max)
    target = max(1, int(coarse_dt / dt))
    if _is_periodic(trajectory):
        length = float(trajectory.period)
        N = max(16, int(round(length / dt)))
        stride = max(c for c in range(1, target + 1) if N % c == 0)
        return 0.0, length, N, stride, 0.0, 0.0, None
    pre = float(np.log(1.0 / EPSILON) / lam_min)
    taper = 0.0 if _at_rest(trajectory, 0.0, trajectory.duration) else pre
    span = trajectory.duration + 2 * (pre + taper)
    Nc = sfft.next_fast_len(max(16, int(np.ceil(span / (target * dt)))), real=True)
    N = target * Nc
    length = N * dt
    # The window is rounded up to a fast FFT length; the extra time lies beyond the fade,
    # where the forcing is zero, and is not part of the plan (post-actuation stays = pre).
    fade = (-pre, trajectory.duration + pre, taper) if taper > 0 else None
    return -pre - taper, length, N, target, pre, pre, fade


def solve_stable_inversion(
    system: System,
    trajectory: Trajectory,
    lin: Linearization,
    dt: float,
    *,
    tol: float = 1e-11,
    max_iter: int = 60,
    coarse_dt: float | None = None,
) -> InversionResult:
    """Solve for the bounded shape trajectory that makes the output follow ``trajectory`` exactly.

    The dynamics are evaluated with Pinocchio on a coarse grid (stride ``c`` samples of the
    fine one): first the whole problem is solved there, then on the fine grid with the
    constraint's coefficients (smooth in time) evaluated on the coarse samples and
    interpolated spectrally, while the accelerations, which carry the desired motion's
    kinks, stay on the fine grid.

    Args:
        system: The system (decoupled coordinates).
        trajectory: Desired output, dim m.
        lin: Linearisation at the origin (:func:`~shapeplan.dynamic_constraint.linearize`).
        dt: Output sample period [s].
        tol: Stop when the largest chord update is below this [rad].
        max_iter: Iteration limit per grid.
        coarse_dt: Sample period of the coarse grid [s]; default min(0.2, 0.6/λ_max): the
            constraint's coefficients vary on the zero-dynamics time scale 1/λ or slower.
    """
    rates = lin.rates
    if np.any(rates <= 0):
        raise PlanningError(
            f"the zero dynamics are not unstable-hyperbolic (rates {rates}): stable inversion needs "
            "∂G_s/∂q_s negative definite at the origin (an upright balancing system)"
        )
    start, length, N, stride, pre, post, fade = _grid(trajectory, lin, dt, coarse_dt)
    t = start + np.arange(N) * (length / N)
    desired = trajectory.derivatives(t, 2)
    ydd = desired[2] if fade is None else desired[2] * _fade(t, *fade)[:, None]
    m = system.n_s
    fine = _Spectral(N, length, lin)
    if stride == 1:
        q, c, _, iterations, converged, update = _chord(system, fine, ydd, tol, max_iter)
        M_sx = c.M_sx if c is not None else np.broadcast_to(lin.B0 @ system.C_x, (N, m, system.n_x))
    else:
        # The whole problem on the coarse grid, with the coarse forcing the fine one low-passed: its
        # solution is the fine one's smooth part.
        coarse = _Spectral(N // stride, length, lin)
        qc, c, q_at, iterations, converged, update = _chord(system, coarse, _resample(ydd, N // stride), tol, max_iter)
        q = _resample(qc, N)
        if c is None:  # a linear problem: the coefficients at rest
            rest = output_coefficients(system, np.zeros((1, m)), np.zeros((1, m)))
            c = OutputCoefficients(*(np.repeat(x, N // stride, axis=0) for x in (rest.B, rest.A, rest.h, rest.M_sx)))
            q_at = np.zeros((N // stride, m))
        # The fine grid adds what the coarse one cannot represent: a chord step with the coarse
        # coefficients, interpolated (evaluated within ``tol`` of the coarse solution). The step is
        # small, and the coefficients depend on it only at second order; a larger one goes on
        # with chord iterations on the fine grid.
        dq, ddq = fine.derivatives(q)
        delta = fine.correction(_interpolated(c, q_at, q, lin.G0).residual(ddq, ydd))
        q = q - delta
        fine_update = float(np.abs(delta).max())
        iterations += 1
        if fine_update > FINE_STEP_MAX:
            q, c, _, it, converged, update = _chord(system, fine, ydd, tol, max_iter, q=q, stride=stride)
            iterations += it
        M_sx = _resample(c.M_sx, N)
    dq, ddq = fine.derivatives(q)
    return InversionResult(t, q, dq, ddq, desired, M_sx, _is_periodic(trajectory), iterations, converged, update,
                           pre, post, length / N * stride)
