"""Exact output tracking by stable inversion (the ``"exact"`` planner).

Given the desired output acceleration ÿ_d(t), the shape trajectory must satisfy the
output-form dynamic constraint (:mod:`shapeplan.model.output_form`)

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
each evaluating the residual by one batched RNEA pass on a coarse grid; the fine grid adds
the linear response to the forcing above the coarse grid's band
(:func:`solve_stable_inversion`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy import fft as sfft  # numpy's pocketfft: scipy.fft is the same transform at 0.3 s more import

from ..errors import PlanningError
from ..model.output_form import Linearization, inverse_batched
from ..model.system import System
from .resampling import resample_uniform
from .trajectories import Trajectory

__all__ = ["InversionResult", "solve_stable_inversion", "EPSILON"]

#: Relative size of the bounded solution at the window ends (sets the pre/post windows).
EPSILON = 1e-10
#: Largest part of the shape [rad] the coarse grid cannot represent that is added as a linear
#: response; a larger one goes on with chord iterations on the fine grid.
FINE_STEP_MAX = 1e-6


def next_fast_len(n: int) -> int:
    """The smallest 5-smooth integer (2^a 3^b 5^c) >= ``n``: a length the real FFT transforms fast.

    scipy.fft.next_fast_len(n, real=True) gives the same numbers; it is not imported for this alone.
    """
    best = 2 * n
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            p = p35
            while p < n:
                p *= 2
            best = min(best, p)
            p35 *= 3
        p5 *= 5
    return best


@dataclass(frozen=True)
class InversionResult:
    """Solution of the stable-inversion problem on a uniform grid.

    Attributes:
        t: Grid times [s], shape (N,).
        qs, dqs, ddqs: Shape trajectory and its spectral derivatives, (N, m), in [rad], [rad/s], [rad/s^2].
        desired: Desired output and its first two derivatives on the grid, (3, N, m), in
            [m], [m/s], [m/s^2] (the forcing is ``desired[2]``, faded outside the plan when
            the motion does not start and end at rest).
        M_sx: The coupling block M_sx(q_s(t)) along the solution, (N, m, m) (from the coarse
            grid, interpolated by :func:`~shapeplan.planning.resampling.resample_uniform`; it
            multiplies only tiny residuals downstream).
        periodic: Whether periodic boundary conditions were used.
        iterations: Chord iterations (coarse, and fine if the fine grid needed them).
        converged: Whether the estimated distance from the solution after the last update
            was within the tolerance.
        update: Size of the last update [rad].
        pre, post: Pre- and post-actuation windows [s].
        coarse_step: Sample period of the grid the dynamics were evaluated on [s].
        fine_step: Largest size of the shape's part the coarse grid cannot represent [rad],
            added on the fine grid as a linear response (0 when the grids coincide).
        remaining: Estimated distance from the solution after the last update [rad]
            (:func:`remaining_error`).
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
    fine_step: float
    remaining: float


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


class _Spectral:
    """Spectral derivatives and the inverse linearised operator on a periodic grid of N samples.

    Attributes:
        N: Samples.
        iw, w2: ``iω`` and ``ω²`` of the real FFT's frequencies, (N // 2 + 1,) [1/s], [1/s^2].
        op_inv: ``(−ω² A0 + G0)⁻¹`` at each frequency, (N // 2 + 1, m, m).
    """

    def __init__(self, N: int, length: float, lin: Linearization):
        self.N = N
        w = 2 * np.pi * sfft.rfftfreq(N, d=length / N)
        self.iw = 1j * w
        if N % 2 == 0:
            self.iw[-1] = 0.0  # the Nyquist mode has no well-defined odd derivative
        self.w2 = w**2
        self.B0 = lin.B0
        op = -self.w2[:, None, None] * lin.A0[None] + lin.G0[None]
        self.op_inv = inverse_batched(op)

    def from_spectrum(self, qh: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Samples of the trigonometric polynomial with real-FFT coefficients ``qh`` and of its two derivatives."""
        q = sfft.irfft(qh, n=self.N, axis=0)
        dq = sfft.irfft(self.iw[:, None] * qh, n=self.N, axis=0)
        ddq = sfft.irfft(-self.w2[:, None] * qh, n=self.N, axis=0)
        return q, dq, ddq

    def linear_response(self, forcing_h: np.ndarray) -> np.ndarray:
        """Spectrum of the bounded solution of the linearised constraint ``A0 q̈ + G0 q = −B0 ÿ``, from ``ÿ``'s spectrum."""
        return -np.einsum("kij,jl,kl->ki", self.op_inv, self.B0, forcing_h)

    def correction(self, residual: np.ndarray) -> np.ndarray:
        """Spectrum of ``(−ω² A0 + G0)⁻¹ r`` for residual samples ``r`` (N, m)."""
        return np.einsum("kij,kj->ki", self.op_inv, sfft.rfft(residual, axis=0))


def _residual(system: System, desired: np.ndarray, q, dq, ddq) -> np.ndarray:
    """The constraint's residual ``B ÿ + A q̈_s + h_s`` at every sample, from one batched RNEA pass.

    It is the shape rows of the generalized forces along the state that follows the desired
    output with shape ``q`` (:mod:`shapeplan.model.output_form`): ``q̈_x`` from the output
    and the shape, and the same for positions and velocities (which the shape rows do not
    depend on when properties (iv)–(v) hold, but which make a true state of the robot).

    Args:
        desired: Output and its first two derivatives at the samples, (3, N, p).
        q, dq, ddq: Shape and its derivatives, (N, m).
    """
    f = system.inverse_dynamics_along_output(desired, np.stack([q, dq, ddq]))
    return f[:, system.n_x:]


def _check_update(update: float, k: int) -> None:
    if not np.isfinite(update) or update > 10.0:
        raise PlanningError(
            "stable inversion diverged: the motion asks for shape excursions far from upright "
            f"(update {update:.3g} rad at iteration {k}); slow the motion down or reduce its accelerations"
        )


def remaining_error(update: float, previous: float) -> float:
    """Estimated distance [rad] from the solution after a chord update, from the last two updates.

    The chord iteration converges linearly; with the contraction ``θ`` measured as the ratio of
    the last two updates, the error left after an update ``Δ`` is about ``θ / (1 − θ) |Δ|``
    (Hairer & Wanner, *Solving ODEs II*, §IV.8). Without a measured contraction, ``|Δ|`` itself.
    """
    theta = update / previous if np.isfinite(previous) and previous > 0 else 1.0
    return theta / (1.0 - theta) * update if theta < 0.5 else update


def _chord(system, spectral: _Spectral, desired: np.ndarray, tol: float, max_iter: int, qh=None):
    """Chord iterations ``q ← q − (−ω² A0 + G0)⁻¹ r(q)`` on one grid, each from one batched RNEA pass.

    From rest (``qh`` None) the first iterate is the linear solution: the residual at rest is
    ``B0 ÿ``, so it needs no dynamics evaluation.

    Args:
        desired: Output and its first two derivatives on the grid, (3, N, p); ``desired[2]`` is the forcing.
        qh: Spectrum of the starting shape, (N // 2 + 1, m), or ``None`` to start from rest.

    Returns:
        ``(qh, iterations, converged, update, remaining)``: the solution's spectrum, the
        iterations, whether the estimated remaining error is within ``tol``, the last update
        and that estimate [rad].
    """
    k, update = 0, np.inf
    if qh is None:
        qh = spectral.linear_response(sfft.rfft(desired[2], axis=0))
        k, update = 1, float(np.abs(sfft.irfft(qh, n=spectral.N, axis=0)).max())
        _check_update(update, k)
        if update <= tol:
            return qh, k, True, update, update
    remaining = update
    while k < max_iter:
        k += 1
        q, dq, ddq = spectral.from_spectrum(qh)
        delta = spectral.correction(_residual(system, desired, q, dq, ddq))
        qh = qh - delta
        previous, update = update, float(np.abs(sfft.irfft(delta, n=spectral.N, axis=0)).max())
        _check_update(update, k)
        remaining = remaining_error(update, previous)
        if remaining <= tol:
            return qh, k, True, update, remaining
    return qh, k, False, update, remaining


def _grid(trajectory: Trajectory, lin: Linearization, dt: float, coarse_dt: float | None):
    """Window start, length, fine sample count N, stride c (N = c * Nc), pre/post, fade."""
    lam_min, lam_max = float(lin.rates.min()), float(lin.rates.max())
    coarse_dt = coarse_dt if coarse_dt is not None else min(0.2, 0.6 / lam_max)
    target = max(1, int(coarse_dt / dt))
    if trajectory.periodic:
        length = float(trajectory.period)
        N = max(16, int(round(length / dt)))
        stride = max(c for c in range(1, target + 1) if N % c == 0)
        return 0.0, length, N, stride, 0.0, 0.0, None
    pre = float(np.log(1.0 / EPSILON) / lam_min)
    taper = 0.0 if _at_rest(trajectory, 0.0, trajectory.duration) else pre
    span = trajectory.duration + 2 * (pre + taper)
    Nc = next_fast_len(max(16, int(np.ceil(span / (target * dt)))))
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

    Two grids. The whole nonlinear problem is solved on a coarse grid (every ``c``-th sample
    of the fine one) by chord iterations, each one batched RNEA pass over the coarse samples,
    forced by the desired output acceleration low-passed to the coarse grid's band. The fine
    grid adds, above that band, the linear response to the rest of the forcing: the shape's
    fast part, which is small (its size is ``fine_step``) and on which the nonlinear terms act
    only at second order. When it is not small (above :data:`FINE_STEP_MAX`), chord iterations
    go on over the fine samples.

    Args:
        system: The system (decoupled coordinates).
        trajectory: Desired output, dim m.
        lin: Linearisation at the origin (:func:`~shapeplan.model.output_form.linearize`).
        dt: Output sample period [s].
        tol: Stop when the estimated distance from the solution is below this [rad]
            (:func:`remaining_error`).
        max_iter: Iteration limit per grid.
        coarse_dt: Sample period of the coarse grid [s]; default min(0.2, 0.6/λ_max): the
            nonlinear terms vary on the zero-dynamics time scale 1/λ or slower.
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
    fine = _Spectral(N, length, lin)
    forcing_h = sfft.rfft(ydd, axis=0)
    Nc = N // stride
    # The whole problem on the coarse grid, forced by the fine forcing low-passed (the positions
    # and velocities only place the state, which the shape rows do not depend on).
    coarse = _Spectral(Nc, length, lin)
    coarse_desired = np.stack([desired[0][::stride], desired[1][::stride],
                               sfft.irfft(forcing_h[: Nc // 2 + 1], n=Nc, axis=0) / stride])
    qh_c, iterations, converged, update, remaining = _chord(system, coarse, coarse_desired, tol, max_iter)
    qh, fine_step = qh_c, 0.0
    if stride > 1:
        # The fine grid adds the linear response to the forcing the coarse grid cannot represent:
        # the shape's fast part, small, on which the nonlinear terms act only at second order.
        band = Nc // 2 if Nc % 2 == 0 else Nc // 2 + 1  # the coarse Nyquist mode goes to the fine grid
        qh = fine.linear_response(forcing_h)
        fine_step = float(np.abs(sfft.irfft(np.r_[np.zeros((band, qh.shape[1])), qh[band:]], n=N, axis=0)).max())
        qh[:band] = qh_c[:band] * stride
        # not small, or a rolling resistance, whose force along the output the coarse grid aliases
        # where the motion starts or stops: chord iterations on the fine grid
        if fine_step > FINE_STEP_MAX or system.resistance is not None:
            qh, it, converged, update, remaining = _chord(system, fine, np.stack([desired[0], desired[1], ydd]), tol,
                                                          max_iter, qh=qh)
            iterations += it
    q, dq, ddq = fine.from_spectrum(qh)
    # M_sx depends on the shape alone, smoothly: from the coarse solution, interpolated (the window is
    # periodic, so the first coarse sample closes the grid at its end)
    if stride == 1:
        M_sx = system.coupling(q)
    else:
        coarse_M = system.coupling(sfft.irfft(qh_c, n=Nc, axis=0))
        M_sx = resample_uniform(t[0], length / Nc, np.concatenate([coarse_M, coarse_M[:1]]), t)
    return InversionResult(t, q, dq, ddq, desired, M_sx, trajectory.periodic, iterations, converged, update,
                           pre, post, length / N * stride, fine_step, remaining)
