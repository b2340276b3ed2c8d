"""Exact paths in the plane for a two-wheeler: the heading follows the tangent, the pitch is inverted.

For a :class:`~shapeplan.model.differential.DifferentialDrive`, a path ``p(t)`` fixes the forward
speed ``s`` and the heading ``ψ`` (:mod:`.heading`). What is left is the pitch ``θ(t)``: the row
of the constrained dynamics the motors cannot push (``n = (r, 0, 1)``, the wheel torques'
reaction on the body) is a second-order ODE in ``θ``, forced by ``ṡ``, ``ω`` and ``ω̇``,

    n · (M_ν(θ) ν̇ + b(θ, ν)) = 0,   ν = (s, ω, θ̇),

with the yaw rate's centrifugal term and the turning of the forward velocity in ``b``. Its
linearisation at rest is hyperbolic (rates ±λ), so, as for the other robots
(:mod:`.inversion`), the bounded solution is non-causal and is found on one window, periodic for
a periodic path and extended by ``ln(1/ε)/λ`` before and after a rest-to-rest one: spectral
derivatives, chord iterations with the linearised operator ``(−ω_k² a0 + g0)⁻¹``, each one
batched RNEA pass over the window. The two wheel torques then follow from the other two rows
(the forward force and the yaw torque): ``τ = B_ν⁺ (M_ν ν̇ + b)``.

The plan is judged as the others are, through the dynamics: the forward dynamics
``ν̇ = M_ν⁻¹ (B_ν τ − b)`` along the plan give the forward and yaw accelerations, integrated
(quintic spline) to speed, yaw rate, heading and the axle midpoint's position, compared with
the path.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy import fft as sfft

from ..errors import PlanningError
from ..model.differential import DifferentialDrive
from .heading import path_kinematics
from .integration import integrate_twice
from .inversion import EPSILON, next_fast_len
from .saved_plans import plan_fingerprint
from .shape_plan import PlanStatus, ShapePlan

__all__ = ["plan_differential", "pitch_linearization"]

#: Largest sample period [s] of the coarse grid the pitch is first solved on.
COARSE_STEP = 0.1
#: A turn in place takes this long [s] and ends this long [s] before the motion starts.
TURN_TIME, TURN_LEAD = 2.0, 0.5


def pitch_linearization(drive: DifferentialDrive, step: float = 1e-6) -> tuple[float, float, float]:
    """``(a0, g0, λ)``: the unactuated row's inertia and stiffness about the upright at rest, and its rate [1/s]."""
    n = drive.unactuated
    a0 = float(n @ drive.mass(drive.theta_eq)[:, 2])
    rest = np.zeros(3)
    g0 = float(n @ (drive.bias(drive.theta_eq + step, rest) - drive.bias(drive.theta_eq - step, rest))) / (2 * step)
    if not (a0 > 0 and g0 < 0):
        raise PlanningError(f"the pitch is not balancing upright: its row's inertia {a0:.3g} and stiffness {g0:.3g} "
                            "(a balancing robot has an unstable pitch: negative stiffness)")
    return a0, g0, math.sqrt(-g0 / a0)


class _Spectral:
    """Spectral derivatives on a periodic grid of ``N`` samples over ``length`` [s]."""

    def __init__(self, N: int, length: float):
        self.N = N
        w = 2 * np.pi * sfft.rfftfreq(N, d=length / N)
        self.iw, self.w2 = 1j * w, w**2
        if N % 2 == 0:
            self.iw[-1] = 0.0  # the Nyquist mode has no well-defined odd derivative

    def derivatives(self, spectrum: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (sfft.irfft(spectrum, n=self.N), sfft.irfft(self.iw * spectrum, n=self.N),
                sfft.irfft(-self.w2 * spectrum, n=self.N))


class _Window(_Spectral):
    """The time grid the pitch is solved on: one period, or the motion with pre- and post-actuation.

    ``N = stride × N_c``: the chord iterations run on every ``stride``-th sample first (the
    coarse grid, :data:`COARSE_STEP` apart or the zero dynamics' time scale), then on all of them.
    """

    def __init__(self, trajectory, dt: float, rate: float, turn: float):
        target = max(1, int(min(COARSE_STEP, 0.6 / rate) / dt))
        if trajectory.periodic:
            length = float(trajectory.period)
            N = max(16, int(round(length / dt)))
            self.stride = max(c for c in range(1, target + 1) if N % c == 0)
            self.start, self.pre = 0.0, 0.0
        else:
            self.pre = float(np.log(1.0 / EPSILON) / rate) + turn  # the pitch's answer to a turn has decayed too
            span = trajectory.duration + 2 * self.pre
            self.stride = target
            N = target * next_fast_len(max(16, int(np.ceil(span / (target * dt)))))
            length = N * dt
            self.start = -self.pre
        super().__init__(N, length)
        self.length = length
        self.t = self.start + np.arange(N) * (length / N)
        self.coarse = _Spectral(N // self.stride, length)


def _rest_at(trajectory, t: float) -> bool:
    return bool(np.abs(trajectory.derivatives(np.array([t]))[1:]).max() < 1e-12)


def _chord(drive: DifferentialDrive, grid: _Spectral, kin: tuple, spectrum: np.ndarray, a0: float, g0: float,
           tol: float, max_iter: int):
    """Chord iterations ``θ ← θ − (−ω² a0 + g0)⁻¹ r(θ)`` on one grid, each one batched RNEA pass.

    ``kin`` is ``(s, ṡ, ω, ω̇)`` on the grid's samples. Stops at the first iterate whose next update
    is within ``tol`` and returns it unchanged with the generalized forces ``E`` (N, 3) evaluated
    there, so that the torques need no further pass: ``(spectrum, forces, iterations, remaining)``,
    ``remaining`` the size of the update not applied [rad].
    """
    n = drive.unactuated
    inverse_op = 1.0 / (-grid.w2 * a0 + g0)
    s, ds, omega, domega = kin
    nu = np.column_stack([s, omega, np.zeros(grid.N)])
    dnu = np.column_stack([ds, domega, np.zeros(grid.N)])
    update, remaining, k = np.inf, np.inf, 0
    while k < max_iter:
        k += 1
        q, dq, ddq = grid.derivatives(spectrum)
        nu[:, 2], dnu[:, 2] = dq, ddq
        forces = drive.inverse(drive.theta_eq + q, nu, dnu)
        delta = inverse_op * sfft.rfft(forces @ n)
        update = float(np.abs(sfft.irfft(delta, n=grid.N)).max())
        if not np.isfinite(update) or update > 10.0:
            raise PlanningError(f"stable inversion of the pitch diverged (update {update:.3g} rad at iteration {k}): "
                                "the path asks for more lean than the robot can give; slow it down or widen its turns")
        remaining = update
        if remaining <= tol:
            break
        spectrum = spectrum - delta
    return spectrum, forces, k, remaining


def _solve_pitch(drive: DifferentialDrive, window: _Window, kin, a0: float, g0: float, tol: float, max_iter: int):
    """The pitch on the window, coarse grid first: ``(θ, θ̇, θ̈, E, iterations, converged, remaining)``.

    The coarse solution's spectrum, extended by zeros, starts the chord iterations on the fine
    grid, which then only add what the coarse grid could not represent (a path's forcing is
    smooth: an iteration or two).
    """
    c = window.stride
    columns = (kin.s, kin.ds, kin.omega, kin.domega)
    spectrum = np.zeros(window.N // 2 + 1, complex)
    iterations = 0
    if c > 1:
        coarse, _, k, _ = _chord(drive, window.coarse, tuple(x[::c] for x in columns),
                              np.zeros(window.coarse.N // 2 + 1, complex), a0, g0, tol, max_iter)
        band = window.coarse.N // 2 if window.coarse.N % 2 == 0 else window.coarse.N // 2 + 1
        spectrum[:band] = coarse[:band] * c
        iterations += k
    spectrum, forces, k, remaining = _chord(drive, window, columns, spectrum, a0, g0, tol, max_iter)
    q, dq, ddq = window.derivatives(spectrum)
    return drive.theta_eq + q, dq, ddq, forces, iterations + k, remaining <= tol, remaining


def plan_differential(system, trajectory, dt: float = 0.01, *, initial_heading: float | None = None,
                      motion: str | None = None, tol: float = 1e-11, max_iter: int = 60) -> ShapePlan:
    """Plan a path in the plane for ``system``'s two-wheeler (module docstring).

    Args:
        system: A System with a differential drive (``system.differential``).
        trajectory: The axle midpoint's path, dim 2 [m]: periodic, or at rest at both ends.
        dt: Sample period [s].
        initial_heading: Heading [rad] the robot starts at, if not the path's first tangent: it
            turns in place to it during the pre-actuation (rest-to-rest paths).
        motion: Name recorded in the plan.
        tol: Stop when the estimated distance from the solution is below this [rad].

    Returns:
        A :class:`ShapePlan` with ``q_x = (arc length [m], heading [rad])``, ``q_s`` the pitch,
        ``tau`` the two wheel torques [N m] (left, right) and ``extra["drive"] = "differential"``.

    Raises:
        PlanningError: The path is neither periodic nor at rest at both ends, stops between its
            ends, or asks for more lean than the inversion can reach.
    """
    drive = system.differential
    started = time.perf_counter()
    if trajectory.dim != 2:
        raise PlanningError(f"a two-wheeler's path is in the plane: dim 2, got {trajectory.dim}")
    periodic = trajectory.periodic
    if not periodic and not (_rest_at(trajectory, 0.0) and _rest_at(trajectory, trajectory.duration)):
        raise PlanningError("a two-wheeler plans periodic paths and paths at rest at both ends; this one moves at an "
                            "end (its heading before or after it is not given)")
    a0, g0, rate = pitch_linearization(drive)
    turning = None if initial_heading is None or periodic else (-TURN_LEAD - TURN_TIME, -TURN_LEAD)
    window = _Window(trajectory, dt, rate, TURN_LEAD + TURN_TIME if turning else 0.0)
    t = window.t
    kin = path_kinematics(trajectory, t, rest_start=None if periodic else 0.0,
                          rest_end=None if periodic else trajectory.duration,
                          initial_heading=initial_heading if turning else None, turn=turning)
    theta, dtheta, ddtheta, forces, iterations, converged, remaining = _solve_pitch(drive, window, kin, a0, g0, tol,
                                                                                     max_iter)
    tau = drive.torques(forces)
    envelope = _check_envelope(drive, kin)
    desired = trajectory.derivatives(t, 2)
    if periodic:  # one period solved, repeated over the motion's laps
        laps = int(round(trajectory.duration / trajectory.period))
        idx = np.arange(laps * window.N + 1) % window.N
        t_out = np.arange(idx.size) * (window.length / window.N)
        desired = trajectory.derivatives(t_out, 2)
        lap_turn = 2 * np.pi * round((kin.psi[-1] - kin.psi[0]) / (2 * np.pi))  # a lap turns whole turns
        psi = kin.psi[idx] + lap_turn * (np.arange(idx.size) // window.N)
    else:  # the window up to the post-actuation's end (the rest is the FFT length's padding)
        idx = np.flatnonzero(t <= trajectory.duration + window.pre + 1e-9)
        t_out = t[idx]
        desired = desired[:, idx]
        psi = kin.psi[idx]
    columns = dict(theta=theta[idx], dtheta=dtheta[idx], ddtheta=ddtheta[idx], s=kin.s[idx], ds=kin.ds[idx],
                   omega=kin.omega[idx], domega=kin.domega[idx], tau=tau[idx], psi=psi, forces=forces[idx])
    y_planned, realised = _through_dynamics(drive, t_out, columns, desired)
    err = np.linalg.norm(y_planned - desired[0], axis=1)
    arc = integrate_twice(t_out, columns["ds"][:, None], np.zeros(1), columns["s"][:1])[0][:, 0]
    message = (f"pitch inversion converged in {iterations} chord iterations (estimated error left {remaining:.2g} rad)"
               if converged else f"pitch inversion stopped at {iterations} iterations (estimated error left "
               f"{remaining:.2g} rad)")
    extra = {"drive": "differential", "output_axes": ["x", "y"], "track_m": drive.track_m,
             "wheels": list(drive.input_names), "max_yaw_rate_rad_s": float(np.abs(columns["omega"]).max()),
             "max_wheel_torque_nm": np.abs(columns["tau"]).max(axis=0).tolist(),
             "side_slip_m": kin.side_slip_m, "realised_heading_error_rad": realised,
             "pre_s": window.pre, "initial_heading_rad": initial_heading, "options": {},
             "pitch_envelope": envelope, "system": plan_fingerprint(system)}
    return ShapePlan(
        robot=system.name, motion=motion or type(trajectory).__name__, method="exact", t=t_out,
        q_s=columns["theta"][:, None], dq_s=columns["dtheta"][:, None], ddq_s=columns["ddtheta"][:, None],
        q_x=np.column_stack([arc, psi]), dq_x=np.column_stack([columns["s"], columns["omega"]]),
        ddq_x=np.column_stack([columns["ds"], columns["domega"]]), y_desired=desired[0], dy_desired=desired[1],
        y_planned=y_planned, y_internal=y_planned, tau=columns["tau"], K=np.zeros((0, 1, 1)),
        rmse_m=float(np.sqrt(np.mean(err**2))), max_error_m=float(err.max()),
        internal_rmse_m=float(np.sqrt(np.mean(err**2))), internal_max_error_m=float(err.max()),
        max_shape_rad=float(np.abs(columns["theta"] - drive.theta_eq).max()),
        max_torque=float(np.abs(columns["tau"]).max()), success=bool(converged), message=message,
        status=0 if converged else 1, iterations=int(iterations), plan_time_s=time.perf_counter() - started,
        duration=float(trajectory.duration), periodic=bool(periodic), extra=extra,
        outcome=PlanStatus.CONVERGED if converged else PlanStatus.ITERATION_LIMIT,
    )


def _check_envelope(drive: DifferentialDrive, kin) -> dict:
    """The plan's peak speed and yaw rate against the envelope the checker found the pitch hyperbolic in.

    Within it (:data:`~shapeplan.properties.plane.SPEED_ENVELOPE`, ``YAW_RATE_ENVELOPE``), the
    checker's verdict covers the plan. Beyond it, the pitch's zero dynamics are checked at the plan's own
    corners (its peak speed with its peak yaw rate either way), and a plan that leaves them is refused.
    """
    from ..properties.plane import SPEED_ENVELOPE, YAW_RATE_ENVELOPE, steady_pitch

    speed, yaw_rate = float(np.abs(kin.s).max()), float(np.abs(kin.omega).max())
    out = {"peak_speed_m_s": speed, "peak_yaw_rate_rad_s": yaw_rate,
           "within_checked_envelope": speed <= SPEED_ENVELOPE and yaw_rate <= YAW_RATE_ENVELOPE}
    if out["within_checked_envelope"]:
        return out
    rates = [np.sort(steady_pitch(drive, speed, w)[1].real) for w in (-yaw_rate, yaw_rate)]
    slowest = float(min(np.abs(r).min() for r in rates))
    out["min_abs_real_rate"] = slowest
    if slowest <= 1e-6 or min(r.max() for r in rates) <= 1e-6:
        raise PlanningError(f"the path reaches {speed:.3g} m/s and {yaw_rate:.3g} rad/s, where the pitch's zero "
                            f"dynamics are not hyperbolic (a rate of real part {slowest:.3g} 1/s): slow it down")
    return out


def _through_dynamics(drive: DifferentialDrive, t: np.ndarray, c: dict, desired: np.ndarray):
    """The axle midpoint's path that the planned torques and pitch give through the forward dynamics.

    ``ν̇ = M_ν⁻¹ (B_ν τ − b)`` at every sample. With ``τ = B_ν⁺ E`` (``E = M_ν ν̇_plan + b``, the
    plan's generalized forces, ``c["forces"]``) this is ``ν̇_plan − M_ν⁻¹ m (m·E) / |m|²``, ``m``
    the unactuated direction: the plan's accelerations less what the pitch inversion left in the
    row the motors cannot push. ``M_ν⁻¹ m`` multiplies only that tiny residual, so it is taken on
    every 32nd sample and interpolated. The differences from the plan's forward and yaw
    accelerations are integrated (quintic spline, from the plan's initial state) onto the plan's
    own speed, yaw rate and heading, which are analytic, so that the quadrature's error scales
    with the differences, not with the path; the position follows the same way: the realised
    ``ẍ = ṡ cos ψ − s ω sin ψ`` (and ``ÿ``), less the path's own acceleration, integrated twice
    onto the path. Returns the positions (N, 2) and the largest heading difference [rad].
    """
    m = drive.unactuated
    stride = 32
    few = drive.masses(c["theta"][::stride])
    # M⁻¹ m at those samples, interpolated: it multiplies only the residual (N,)
    gain = np.linalg.solve(few, np.broadcast_to(m, (few.shape[0], 3))[..., None])[..., 0]
    gain = np.column_stack([np.interp(t, t[::stride], gain[:, i]) for i in range(3)])
    left = c["forces"] @ m / (m @ m)
    dnu = np.column_stack([c["ds"], c["domega"], c["ddtheta"]]) - gain * left[:, None]
    zero = np.zeros(2)
    # the yaw and forward accelerations' differences from the plan, integrated together: (ψ, s) and (ω, ṡ)
    position, rate = integrate_twice(t, np.column_stack([dnu[:, 1] - c["domega"], dnu[:, 0] - c["ds"]]), zero, zero)
    dpsi = position[:, :1]
    psi, omega, s = c["psi"] + dpsi[:, 0], c["omega"] + rate[:, 0], c["s"] + rate[:, 1]
    accel = np.column_stack([dnu[:, 0] * np.cos(psi) - s * omega * np.sin(psi),
                             dnu[:, 0] * np.sin(psi) + s * omega * np.cos(psi)])
    dy, _ = integrate_twice(t, accel - desired[2], np.zeros(2), np.zeros(2))
    return desired[0] + dy, float(np.abs(dpsi).max())
