"""The controller of a two-wheeler's path in the plane: forward and pitch as on the line, heading and cross-track.

:class:`DifferentialController` steers a :class:`~shapeplan.model.differential.DifferentialDrive`
along a plan of :func:`~shapeplan.planning.differential_planner.plan_differential`. Its state is
``X = (x, y, ψ, θ, s, ω, θ̇)``: the axle midpoint [m], heading and pitch [rad], forward speed
[m/s], yaw and pitch rates [rad/s]. Every period it splits the robot's error in the frame of the
plan's reference point ``p_d(t)`` with heading ``ψ_d``: along the path ``e_∥ = (p − p_d)·t̂``,
across it ``e_⊥ = (p − p_d)·n̂`` (``n̂`` to the left), and in heading ``e_ψ = ψ − ψ_d``.

* **Forward and pitch**: the law of the line (:class:`~shapeplan.loop.controller.Controller`,
  from the planar System's controllers, :func:`~shapeplan.loop.control.design_controllers`) on
  the along-path coordinate ``σ_d + e_∥`` and the pitch: the LQR on the pitch and the speeds, the
  outer loop's lean compensation from the along-path error, and the disturbance estimate — fed
  the residual of the *constrained* dynamics' forward and pitch rows (turning included), so the
  turning terms the plan's feed-forward carries are not taken for a model error. Its input is the
  two wheels' total torque ``u``.
* **Heading and cross-track**: a PD on ``z = e_ψ + atan(k_⊥ e_⊥)`` (the heading that turns the robot
  back onto the path, as a Stanley-type path follower does: with the heading held, ``ė_⊥ = −s
  k_⊥ e_⊥``), through the yaw inertia, plus a disturbance estimate on the yaw row (the residual of
  its dynamics, filtered as the matched estimate is, at :data:`YAW_ESTIMATE_BANDWIDTH`): the yaw
  torque ``Y`` on top of the plan's.

The wheel torques are the ones that give ``u`` and ``Y`` (``B_ν``'s forward and yaw rows), each
saturated at its motor's rating.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from ..model.plane_state import drive_state
from ..model.system import System, require_system
from ..planning.shape_plan import ShapePlan, require_plan
from ..validation import positive_number, torque_limits as checked_limits
from .control import design_controllers

__all__ = ["DifferentialController", "HEADING_BANDWIDTH", "CROSS_TRACK_GAIN", "YAW_ESTIMATE_BANDWIDTH"]

#: Natural frequency [rad/s] of the heading loop (critically damped).
HEADING_BANDWIDTH = 6.0
#: Heading correction per cross-track error [rad/m] (``atan(k e)``: at most 90°).
CROSS_TRACK_GAIN = 3.0
#: Bandwidth [rad/s] of the yaw row's disturbance estimate. The yaw is driven directly (no
#: right-half-plane zero caps it, as the lean's does), so the estimate may be faster than the
#: heading loop: what limits it is the noise of the measured yaw acceleration. At the pitch's
#: matched bandwidth (4.6 rad/s on the segway) a wide wheel's scrub on MuJoCo, which flips with
#: the yaw rate, took the figure-8 5.3 mm off its path; at 15 rad/s, 0.6 mm.
YAW_ESTIMATE_BANDWIDTH = 15.0


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class DifferentialController:
    """The path follower of a two-wheeler's plan (module docstring).

    Args:
        system: The System (with ``system.differential``) the plan is for.
        plan: Its plan in the plane (``plan.extra["drive"] == "differential"``).
        control_period: Period [s] at which :meth:`step` is called.
        observer: Whether the disturbance estimates run.
        torque_limits: Saturation of each wheel [N m], a number or (2,); None: the motors' ratings.
        max_compensation: Limit on the lean compensation [rad].

    Attributes:
        unsaturated: The wheel torques the law asked for at the last step, (2,).
    """

    def __init__(self, system: System, plan: ShapePlan, *, control_period: float = 0.002, observer: bool = True,
                 torque_limits: float | Sequence[float] | None = None, max_compensation: float = 0.15):
        require_system(system, "DifferentialController")
        require_plan(plan, "DifferentialController")
        drive = system.differential
        if drive is None or plan.extra.get("drive") != "differential":
            raise InputError("DifferentialController steers a two-wheeler's plan in the plane: the System must have "
                             "a differential drive and the plan be one of it", option="plan")
        self.system, self.plan, self.drive = system, plan, drive
        self.control_period = positive_number(control_period, "control_period", "[s]")
        limits = checked_limits(torque_limits, 2, "torque_limits")
        self.torque_limits = np.asarray(drive.effort_limits if limits is None else limits, float).copy()
        self.max_compensation = positive_number(max_compensation, "max_compensation", "[rad]")
        self.balancing, self.tracking = design_controllers(system)
        self.observer = self.tracking.observer if observer else None
        coords = system.coordinates
        self._T, self._r_eq = coords.T, coords.r_eq
        self._T_inv_t = np.linalg.inv(coords.T).T
        self._C = system.C
        self.yaw_inertia = float(drive.mass(drive.theta_eq)[1, 1])
        w = HEADING_BANDWIDTH
        self.heading_gains = (w * w, 2.0 * w)
        self._split = np.linalg.inv(drive.B_nu[:2])  # (forward force, yaw torque) -> wheel torques
        self._yaw_filter = None
        if self.observer is not None:
            self._transition = self.observer.transition(control_period)
            wy = YAW_ESTIMATE_BANDWIDTH
            self._yaw_filter = np.array([[1 - 2 * wy * control_period, control_period],
                                         [-wy * wy * control_period, 1.0]]), \
                np.array([2 * wy * control_period, wy * wy * control_period])
        self.reset()

    @property
    def gains(self) -> dict[str, object]:
        """The gains: the line's (``K``, ``kp``, ``kd``, ``K0``, observer bandwidths) and the heading loop's."""
        obs = self.observer
        return {"K": self.balancing.K.copy(), "kp": self.tracking.kp, "kd": self.tracking.kd,
                "K0": self.tracking.K0.copy(),
                "observer_matched_bandwidth": None if obs is None else obs.matched_bandwidth,
                "observer_unmatched_bandwidth": None if obs is None else obs.unmatched_bandwidth,
                "heading_kp": self.heading_gains[0], "heading_kd": self.heading_gains[1],
                "cross_track_gain": CROSS_TRACK_GAIN, "yaw_inertia": self.yaw_inertia,
                "yaw_estimate_bandwidth": None if obs is None else YAW_ESTIMATE_BANDWIDTH,
                "max_compensation": self.max_compensation, "torque_limits": self.torque_limits.copy()}

    def reset(self, t0: float | None = None) -> None:
        """Forget the estimates and the last measurement."""
        self.t0 = float(self.plan.t[0] if t0 is None else t0)
        n = self.system.n
        self._estimate = np.zeros(4 * n)
        self._yaw_estimate = np.zeros(2)
        self._last: np.ndarray | None = None
        self._tau_prev = np.zeros(2)
        self._rows = np.empty((0, len(self.COLUMNS)))
        self.unsaturated = np.zeros(2)

    #: The columns of :meth:`references`.
    COLUMNS = ("x", "y", "dx", "dy", "sigma", "psi", "s", "omega", "theta", "dtheta", "tau_left", "tau_right")

    def references(self, times) -> np.ndarray:
        """The plan at ``times`` [s] (K,): (K, 12), the :data:`COLUMNS` (desired position [m] and velocity
        [m/s], arc length [m], heading [rad], speed [m/s], yaw rate [rad/s], pitch [rad] and rate
        [rad/s], the feed-forward wheel torques [N m]), by the plan's own interpolation (:meth:`ShapePlan.sample`)."""
        plan = self.plan
        times = np.atleast_1d(np.asarray(times, float))
        ref = plan.sample(times)
        if plan.periodic:
            tt = plan.t[0] + np.mod(times - plan.t[0], plan.duration)
            laps = np.floor((times - plan.t[0]) / plan.duration)
        else:
            tt, laps = times, np.zeros_like(times)
        sigma = np.interp(tt, plan.t, plan.q_x[:, 0]) + laps * float(plan.q_x[-1, 0] - plan.q_x[0, 0])
        psi = np.interp(tt, plan.t, plan.q_x[:, 1]) + laps * float(plan.q_x[-1, 1] - plan.q_x[0, 1])
        return np.column_stack([ref["y"], ref["dy"], sigma, psi, ref["dq_x"], ref["q_s"][:, 0], ref["dq_s"][:, 0],
                                ref["tau"]])

    def reference(self, t: float) -> dict[str, object]:
        """The plan at ``t`` [s], by name (:data:`COLUMNS`; ``p``, ``dp`` and ``tau`` as (2,) arrays)."""
        row = self._row(t)
        out = dict(zip(self.COLUMNS, row.tolist()))
        out.update(p=row[0:2], dp=row[2:4], tau=row[10:12])
        return out

    def _row(self, t: float) -> np.ndarray:
        """The plan's row at ``t``: from a table at the control period, computed a chunk at a time."""
        k = (t - self.t0) / self.control_period
        index = round(k)
        if abs(k - index) > 1e-6 or index < 0:
            return self.references([t])[0]
        if index >= self._rows.shape[0]:
            start = self._rows.shape[0]
            stop = max(index + 1, start + 4096)
            self._rows = np.vstack([self._rows, self.references(self.t0 + self.control_period * np.arange(start, stop))])
        return self._rows[index]

    def errors(self, t: float, X: np.ndarray) -> dict[str, float]:
        """The robot's errors at ``t`` from its state ``X`` (7,): along, across [m], heading [rad]."""
        ref = self.reference(t)
        e = X[:2] - ref["p"]
        c, s = math.cos(ref["psi"]), math.sin(ref["psi"])
        return {"along": float(e[0] * c + e[1] * s), "across": float(-e[0] * s + e[1] * c),
                "heading": _wrap(float(X[2]) - ref["psi"])}

    def step(self, t: float, X: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
        """The wheel torques (2,) [N m] to hold from ``t`` [s], from the measured state ``X`` (7,).

        ``step(t, q, v)`` takes the drive's Pinocchio configuration (nq,) and velocity (nv,) of
        ``system.differential.model`` instead (what ``system.state_from_urdf`` gives), read as
        ``X`` by :func:`~shapeplan.model.plane_state.drive_state`.
        """
        if v is not None:  # the drive's (q, v): converted, and the same law
            X = drive_state(self.drive, X, v)
        X = np.asarray(X, float)
        if X.shape != (7,):
            raise InputError(f"step() takes the state (x, y, psi, theta, s, omega, dtheta), (7,), got {X.shape}",
                             option="X")
        drive, dt = self.drive, self.control_period
        ref = self.reference(t)
        c, s_ = math.cos(ref["psi"]), math.sin(ref["psi"])
        e = X[:2] - ref["p"]
        along, across = e[0] * c + e[1] * s_, -e[0] * s_ + e[1] * c
        heading = _wrap(X[2] - ref["psi"])
        theta, speed, omega, dtheta = X[3], X[4], X[5], X[6]
        # forward and pitch: the line's law on (σ_d + e_∥, θ)
        r = np.array([ref["sigma"] + along, theta])
        dr = np.array([speed, dtheta])
        r_ref, dr_ref = np.array([ref["sigma"], ref["theta"]]), np.array([ref["s"], ref["dtheta"]])
        q, dq = self._T @ (r - self._r_eq), self._T @ dr
        q_ref, dq_ref = self._T @ (r_ref - self._r_eq), self._T @ dr_ref
        self._observe(theta, np.array([speed, omega, dtheta]))
        nx, n = self.system.n_x, self.system.n
        error_y = self._C @ (q_ref - q)
        error_dy = self._C @ (dq_ref - dq)
        comp = self.tracking.error_gain @ np.concatenate([error_y, error_dy])
        obs = self.observer
        estimate = self._estimate.reshape(4, n)
        if obs is not None:
            comp = comp + obs.lean_map @ estimate[2]
        comp = np.clip(comp, -self.max_compensation, self.max_compensation)
        z = np.concatenate([q[nx:] - q_ref[nx:] - comp, dq[:nx] - dq_ref[:nx], dq[nx:] - dq_ref[nx:]])
        tau_ref = ref["tau"]
        u = float(tau_ref.sum()) - float((self.balancing.K @ z)[0])
        if obs is not None:
            u -= float((obs.torque_map @ estimate[0])[0])
        # heading and cross-track
        dp = speed * np.array([math.cos(X[2]), math.sin(X[2])])
        d_across = float((dp - ref["dp"]) @ np.array([-s_, c])) - ref["omega"] * along
        kp, kd = self.heading_gains
        k = CROSS_TRACK_GAIN
        zeta = heading + math.atan(k * across)
        dzeta = (omega - ref["omega"]) + k * d_across / (1 + (k * across) ** 2)
        yaw = float(drive.B_nu[1] @ tau_ref) - self.yaw_inertia * (kp * zeta + kd * dzeta)
        if obs is not None:
            yaw -= self._yaw_estimate[0]
        tau = self._split @ np.array([u / drive.radius, yaw])
        self.unsaturated = tau
        applied = np.clip(tau, -self.torque_limits, self.torque_limits)
        self._tau_prev = applied
        return applied

    def step_state(self, t: float, X: np.ndarray) -> np.ndarray:
        """:meth:`step` from the state ``X = (x, y, ψ, θ, s, ω, θ̇)`` (7,) [m, rad, m/s, rad/s]."""
        return self.step(t, X)

    def _observe(self, theta: float, nu: np.ndarray) -> None:
        """Advance the estimates by the residual of the constrained dynamics over the last period."""
        last = self._last
        self._last = np.concatenate([[theta], nu])
        if self.observer is None or last is None:
            return
        dt = self.control_period
        mid_theta = 0.5 * (theta + last[0])
        mid_nu = 0.5 * (nu + last[1:])
        accel = (nu - last[1:]) / dt
        residual = self.drive.inverse_one(mid_theta, mid_nu, accel) - self.drive.B_nu @ self._tau_prev
        # forward and pitch rows: the generalized forces on the line's (ground, lean) coordinates
        forces = self._T_inv_t @ residual[[0, 2]]
        A, B = self._transition
        self._estimate = A @ self._estimate + B @ forces
        Ay, By = self._yaw_filter
        self._yaw_estimate = Ay @ self._yaw_estimate + By * residual[1]
