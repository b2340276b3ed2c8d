"""The controller of a plan, stepped at its control period: the one closed-loop law of shapeplan.

:class:`Controller` holds the balancing and tracking controllers of a System
(:func:`~shapeplan.loop.control.design_controllers`), the disturbance estimate, and the plan
sampled at the control period. Every period it reads the measured state and returns the inputs
to hold until the next one. :func:`~shapeplan.loop.simulation.simulate` runs on it, and so can
any other loop — another simulator's, or a robot's::

    ctrl = Controller(system, plan, control_period=0.002)
    ctrl.reset(t0=plan.t[0])
    t = plan.t[0]
    while running:
        q, v = read_state()          # the System's Pinocchio configuration (nq,) and velocity (nv,)
        tau = ctrl.step(t, q, v)     # the inputs (m,), in the System's order and units
        apply(tau)                   # held over the period
        advance(0.002); t += 0.002

Read the state *before* the step it is used for. A simulator whose kinematics (positions,
frames) are updated inside its step call may report, right after that call, the velocities of
the new time with positions one step stale; read both after they are consistent (e.g. after a
forward-kinematics call) or the controller sees a state that never existed.

The law (METHOD.md §6), stated once, in matrices assembled from the controllers
(:mod:`shapeplan.loop.control`): with ``x = (q, q̇)`` (2n,) measured and the plan's row at the
period,

    q_s^c = clip(c_ref − G x + L d̂_u, ±max_compensation)      G = [k_p K⁰ C, k_d K⁰ C]
    τ_raw = τ_ref − K_x x − F⁺ d̂_m + K_s q_s^c                 K_x = K on z = (q_s, q̇_x, q̇_s)
    τ     = clip(τ_raw, ±torque_limits)

where ``c_ref = K⁰ (k_p (y_d − y0) + k_d ẏ_d)`` and ``τ_ref = τ_ff + K z_d`` come from the plan,
and the disturbance estimate ``d̂`` follows the residual of the nominal dynamics over the last
period, ``r = Pᵀ RNEA(q_mid, v_mid, Δv / dt) − Q_r(q̇_mid) − F τ_prev`` (``d̂' = A d̂ + B r``, the
observer's transition; ``Q_r`` the System's rolling resistance, zero without it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..model.system import System, require_system
from ..model.urdf_state import independent_reader
from ..planning.shape_plan import ShapePlan, require_plan
from ..validation import positive_number, torque_limits as checked_limits
from .control import BalancingController, TrackingController, design_controllers
from .plant import Plant

__all__ = ["Controller"]

#: Control periods of plan rows computed at once when the controller runs past its table.
_TABLE_CHUNK = 4096
#: How close to a period boundary [periods] a time must be to use the table's row.
_ON_GRID = 1e-6


class Controller:
    """The balancing + tracking controllers of ``plan`` on ``system``, with their state.

    A two-wheeler's plan in the plane (``plan.extra["drive"] == "differential"``) gets its path
    follower: ``Controller(system, plan, ...)`` returns a
    :class:`~shapeplan.loop.differential_controller.DifferentialController` (the same options but
    ``controllers``), whose ``step(t, q, v)`` takes the drive's Pinocchio state
    (``system.state_from_urdf`` of a steering System) and returns the two wheel torques (2,)
    [N m], and ``step_state(t, X)`` its state ``X = (x, y, ψ, θ, s, ω, θ̇)`` (7,).

    Args:
        system: The System the plan is for (the controllers' model of the robot).
        plan: A plan of ``system`` (:func:`shapeplan.plan` or :meth:`ShapePlan.load`).
        control_period: Period [s] at which :meth:`step` is called; the inputs are held in between.
        observer: Whether the disturbance estimate (the tracking loop's integral action) runs.
        torque_limits: Saturation of each input [N m or N], a number or (m,). None: the URDF's
            effort limits (``system.effort_limits``, inf where a joint gives none).
        max_compensation: Limit on the tracking loop's lean compensation [rad].
        controllers: Pre-designed ``(balancing, tracking)``; default
            :func:`~shapeplan.loop.control.design_controllers` of ``system``.

    Attributes:
        unsaturated: The inputs the law asked for at the last step, before saturation, (m,).
    """

    def __new__(cls, system: System | None = None, plan: ShapePlan | None = None, *args, **options):
        if cls is Controller and isinstance(plan, ShapePlan) and plan.extra.get("drive") == "differential":
            from .differential_controller import DifferentialController

            require_system(system, "Controller")
            if plan.robot != system.name:
                raise InputError(f"the plan is for robot {plan.robot!r}, not {system.name!r}", option="plan")
            if args or "controllers" in options:
                raise InputError("a two-wheeler's path follower designs its own controllers and takes its options "
                                 "by name: control_period, observer, torque_limits, max_compensation",
                                 option="controllers")
            return DifferentialController(system, plan, **options)
        return super().__new__(cls)

    def __init__(self, system: System, plan: ShapePlan, *, control_period: float = 0.002, observer: bool = True,
                 torque_limits: float | Sequence[float] | None = None, max_compensation: float = 0.15,
                 controllers: tuple[BalancingController, TrackingController] | None = None):
        require_system(system, "Controller")
        require_plan(plan, "Controller")
        if plan.robot != system.name:
            raise InputError(f"the plan is for robot {plan.robot!r}, not {system.name!r}", option="plan")
        if not isinstance(observer, bool):
            raise InputError(f"observer must be True or False, got {observer!r}", option="observer")
        self.system, self.plan = system, plan
        self.control_period = positive_number(control_period, "control_period", "[s]")
        limits = checked_limits(torque_limits, system.m, "torque_limits")
        self.torque_limits = np.asarray(system.effort_limits if limits is None else limits, float).copy()
        self.max_compensation = positive_number(max_compensation, "max_compensation", "[rad]")
        self.balancing, self.tracking = controllers if controllers is not None else design_controllers(system)
        self.observer = self.tracking.observer if observer else None
        self._nominal = Plant(system)
        self._model, self._data, self._cap = self._nominal.model, self._nominal.data, self.max_compensation
        self._read_independent = independent_reader(system)
        #: The rolling resistance on Pinocchio's joints, ``v ↦`` its generalized force (nv,); None without it.
        self._resisting = (None if system.resistance is None
                           else system.resistance.in_velocity_space(system.C, self._nominal.P_inv))
        self._assemble()
        self.reset()

    def _assemble(self) -> None:
        """The law (module docstring) as two products on one buffer, from the controllers' matrices.

        The buffer ``V`` holds the measured state x (2n), the plan's row (m + m), the estimate (4n),
        the last state's part of the residual's RNEA arguments (3 nv), the last inputs τ_prev (m),
        the residual's RNEA (nv) and 1. A step copies x and the row in, evaluates the RNEA at
        ``W_rnea V`` (when the estimate runs), and then one product gives the new estimate, the
        next RNEA part, the compensation, the inputs with and without the lean compensation, and
        how far each saturation is from binding; only when one binds are the inputs clipped.
        """
        system, balancing, tracking, observer = self.system, self.balancing, self.tracking, self.observer
        n, nx, ns, m = system.n, system.n_x, system.n_s, system.m
        nominal, dt = self._nominal, self.control_period
        P, nv = nominal.P, nominal.model.nv
        widths = {"x": 2 * n, "row": ns + m, "est": 4 * n, "carry": 3 * nv, "tau": m, "f": nv, "one": 1}
        at, offset = {}, 0
        for key, width in widths.items():
            at[key] = slice(offset, offset + width)
            offset += width
        self._at, self._V = at, np.zeros(offset)
        self._V[at["one"]] = 1.0
        K = balancing.K
        K_x = np.zeros((m, 2 * n))  # K on z = (q_s, q̇_x, q̇_s) in x = (q, q̇)
        K_x[:, nx:n], K_x[:, n:] = K[:, :ns], K[:, ns:]
        C = system.C
        G = tracking.error_gain @ np.block([[C, np.zeros_like(C)], [np.zeros_like(C), C]])
        # the residual's RNEA arguments (u_mid, v_mid, Δv / dt) = now x + carry, carry = before x_prev + (u0, 0, 0)
        now, before = np.zeros((3 * nv, 2 * n)), np.zeros((3 * nv, 2 * n))
        for out in (now, before):
            out[:nv, :n] = out[nv : 2 * nv, n:] = 0.5 * P
        now[2 * nv :, n:], before[2 * nv :, n:] = P / dt, -P / dt
        self._W_rnea = np.zeros((3 * nv, offset))
        self._W_rnea[:, at["x"]], self._W_rnea[:, at["carry"]] = now, np.eye(3 * nv)

        def law(update: bool) -> np.ndarray:
            """Rows (new estimate, next carry, comp, τ, τ without comp, margins) on V."""
            est = np.zeros((4 * n, offset))
            est[:, at["est"]] = np.eye(4 * n)
            if observer is not None and update:
                A, B = observer.transition(dt)
                est[:, at["est"]] = A
                est[:, at["f"]] = B @ P.T
                est[:, at["tau"]] = -B @ system.F
            carry = np.zeros((3 * nv, offset))
            carry[:, at["x"]] = before
            carry[:nv, at["one"]] = nominal.u0[:, None]
            comp = np.zeros((ns, offset))
            comp[:, at["row"]][:, :ns] = np.eye(ns)
            comp[:, at["x"]] -= G
            bare = np.zeros((m, offset))
            bare[:, at["row"]] = np.hstack([np.zeros((m, ns)), np.eye(m)])
            bare[:, at["x"]] -= K_x
            if observer is not None:
                comp += observer.lean_map @ est[2 * n : 3 * n]
                bare -= observer.torque_map @ est[:n]
            tau = bare + K[:, :ns] @ comp
            one = np.zeros(offset)
            one[at["one"]] = 1.0
            bounded = np.flatnonzero(np.isfinite(self.torque_limits))
            limits = self.torque_limits[bounded, None] * one
            margins = [comp - self._cap * one, -comp - self._cap * one, tau[bounded] - limits, -tau[bounded] - limits]
            return np.vstack([est, carry, comp, tau, bare, *margins])

        self._W_first, self._W = law(update=False), law(update=True)
        self._out = np.empty(self._W.shape[0])
        o = 4 * n + 3 * nv
        self._written = self._out[:o]
        self._comp, self._tau, self._bare = (self._out[o : o + ns], self._out[o + ns : o + ns + m],
                                             self._out[o + ns + m : o + ns + 2 * m])
        self._margins = self._out[o + ns + 2 * m :]
        self._K_s = np.ascontiguousarray(K[:, :ns])
        self._rnea_args = np.empty(3 * nv)
        self._rnea_views = (self._rnea_args[:nv], self._rnea_args[nv : 2 * nv], self._rnea_args[2 * nv :])
        V = self._V  # views of the buffer's slots, bound once
        self._V_x, self._V_row, self._V_f, self._V_tau = V[at["x"]], V[at["row"]], V[at["f"]], V[at["tau"]]
        self._V_written = V[at["est"].start : at["carry"].stop]

    @property
    def gains(self) -> dict[str, object]:
        """Every gain of the law, by name, with its shape and units.

        ``K`` (m, 3m): balancing LQR on ``z = (q_s − q_s^d, q̇_x − q̇_x^d, q̇_s − q̇_s^d)``
        [N m per rad, per rad/s] (or [N per m]); ``kp`` [1/s²], ``kd`` [1/s] and ``K0`` (m, m)
        [rad per m/s²]: the tracking loop's lean ``K⁰ (k_p e + k_d ė)``; ``observer_matched_bandwidth``
        and ``observer_unmatched_bandwidth`` [rad/s], ``observer_torque_map`` (m, n) and
        ``observer_lean_map`` (m, n) [rad per N m]: the disturbance estimate (None without it);
        ``max_compensation`` [rad] and ``torque_limits`` (m,) [N m or N]: the saturations.
        """
        observer = self.observer
        return {
            "K": self.balancing.K.copy(), "kp": self.tracking.kp, "kd": self.tracking.kd, "K0": self.tracking.K0.copy(),
            "observer_matched_bandwidth": None if observer is None else observer.matched_bandwidth,
            "observer_unmatched_bandwidth": None if observer is None else observer.unmatched_bandwidth,
            "observer_torque_map": None if observer is None else observer.torque_map.copy(),
            "observer_lean_map": None if observer is None else observer.lean_map.copy(),
            "max_compensation": self.max_compensation, "torque_limits": self.torque_limits.copy(),
        }

    @property
    def integral_action(self) -> tuple[np.ndarray, np.ndarray]:
        """What the disturbance estimate adds at the last step: ``(torque, lean)``.

        ``torque`` (m,) [N m or N] is ``−F⁺ d̂_m`` (``observer_torque_map @ d̂_m``, negated), added
        to the inputs; ``lean`` (n_s,) [rad] is ``L d̂_u``, added to the lean reference. Both are
        zero without the observer and before the second step.
        """
        n, ns, m = self.system.n, self.system.n_s, self.system.m
        if self.observer is None:
            return np.zeros(m), np.zeros(ns)
        estimate = self._V[self._at["est"]]
        return -self.observer.torque_map @ estimate[:n], self.observer.lean_map @ estimate[2 * n : 3 * n]

    def reset(self, t0: float | None = None) -> None:
        """Forget the estimate and the last measurement; the plan's rows start at ``t0`` [s] (default its start)."""
        self.t0 = float(self.plan.t[0] if t0 is None else t0)
        if not math.isfinite(self.t0):
            raise InputError(f"t0 must be a finite time [s], got {t0!r}", option="t0")
        self._V[: self._at["one"].start] = 0.0  # no estimate, no last state, no last input
        self._first = True
        self._u: np.ndarray | None = None  # the last configuration step() read, as u = P q + u0 (nv,)
        self._rows = np.empty((0, self.system.n_s + self.system.m))
        self.unsaturated = np.zeros(self.system.m)

    def _references(self, times: np.ndarray) -> np.ndarray:
        """``(c_ref, τ_ref)`` (K, m + m) of the plan at ``times`` (module docstring)."""
        system, K = self.system, self.balancing.K
        ref = self.plan.sample(times)
        lean = np.hstack([ref["y"] - system.y0, ref["dy"]]) @ self.tracking.error_gain.T
        z = np.hstack([ref["q_s"], ref["dq_x"], ref["dq_s"]])
        return np.hstack([lean, ref["tau"] + z @ K.T])

    def _row(self, t: float) -> np.ndarray:
        """The plan's row at ``t``: the table's at a period boundary, interpolated in between."""
        k = (t - self.t0) / self.control_period
        index = round(k)
        if abs(k - index) > _ON_GRID or index < 0:
            return self._references(np.array([t]))[0]
        if index >= self._rows.shape[0]:
            start = self._rows.shape[0]
            stop = max(index + 1, start + _TABLE_CHUNK)
            new = self._references(self.t0 + self.control_period * np.arange(start, stop))
            self._rows = np.vstack([self._rows, new])
        return self._rows[index]

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The inputs (m,) [N m or N] to hold from ``t`` [s], from the measured state.

        Args:
            t: Time on the plan's clock [s] (an exact plan's pre-actuation is at t < 0).
            q: The System's Pinocchio configuration (``system.model``), (nq,). A continuous
                joint's (cos, sin) does not say how many turns it made: the controller counts them
                from one step to the next (less than half a turn per period), starting from the
                plan's configuration at the first step after :meth:`reset`.
            v: Its velocity, (nv,).
        """
        q_full, v_full = np.asarray(q, float), np.asarray(v, float)
        model = self._model
        if q_full.shape != (model.nq,) or v_full.shape != (model.nv,):
            raise InputError(f"step() takes the System's Pinocchio configuration ({model.nq},) and velocity "
                             f"({model.nv},), got {q_full.shape} and {v_full.shape}", option="q")
        nominal = self._nominal
        if self._u is None:  # a continuous joint's turns: counted from the plan's configuration at t
            plan = self.plan
            q_planned = np.array([np.interp(t, plan.t, column) for column in plan.q.T])
            self._u = nominal.P @ q_planned + nominal.u0
        # the increment from the last measured configuration: exact for every joint of a System,
        # and it keeps count of a continuous joint's turns, which its (cos, sin) forgets
        self._u = self._u + pin.difference(model, nominal.chart(self._u), q_full)
        read = self._read_independent
        return self.step_state(t, np.concatenate([read @ (self._u - nominal.u0), read @ v_full]))

    def step_coordinates(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """:meth:`step` with the state in the System's coordinates: ``q``, ``q̇`` (n,) each [rad or m, per s]."""
        return self.step_state(t, np.concatenate([q, dq]))

    def step_state(self, t: float, x: np.ndarray) -> np.ndarray:
        """:meth:`step` with the state ``x = (q, q̇)`` (2n,) in the System's coordinates."""
        V, out = self._V, self._out
        self._V_x[:] = x
        self._V_row[:] = self._row(t)
        if self._first:
            self._W_first.dot(V, out=out)
            self._first = False
        else:
            if self.observer is not None:
                self._W_rnea.dot(V, out=self._rnea_args)
                u, v, a = self._rnea_views
                self._V_f[:] = pin.rnea(self._model, self._data, self._nominal.chart(u), v, a)
                if self._resisting is not None:  # the model's own rolling resistance is no disturbance
                    self._V_f -= self._resisting(v)
            self._W.dot(V, out=out)
        self._V_written[:] = self._written
        if max(self._margins.tolist(), default=0.0) > 0.0:  # a saturation binds
            cap = self._cap
            tau = self._bare + self._K_s @ np.clip(self._comp, -cap, cap)
            applied = np.clip(tau, -self.torque_limits, self.torque_limits)
        else:
            tau = applied = self._tau.copy()
        self.unsaturated = tau
        self._V_tau[:] = applied
        return applied
