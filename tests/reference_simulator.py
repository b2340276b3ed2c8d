"""Today's closed loop, kept verbatim as the reference the fast simulator is tested against.

This is ``shapeplan.simulation`` as it was before the simulator was rewritten for speed: a
Python loop over control periods, the plant's acceleration from ``Pᵀ M P`` and ``Pᵀ h`` with
a Cholesky solve at every Runge–Kutta stage, the controllers evaluated through their methods.
The controller formulas are written out here (not called) so that this file stays what it
was whatever happens to ``shapeplan.control``. Do not optimise it: it is slow on purpose.
"""

from __future__ import annotations

import time as _time
from typing import Sequence

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from shapeplan.control import BalancingController, DisturbanceObserver, TrackingController, design_controllers
from shapeplan.errors import InputError
from shapeplan.rollout import Rollout
from shapeplan.shape_plan import ShapePlan
from shapeplan.simulation import Push
from shapeplan.system import System
from shapeplan.validation import simulation_steps, validate_pushes, validate_simulation_inputs

STARTS = ("planned", "rest")
SETTLE_TOLERANCE = 0.01


def _observer_update(observer: DisturbanceObserver, state: np.ndarray, residual: np.ndarray, dt: float) -> np.ndarray:
    """The disturbance estimate after ``dt`` [s] with ``residual`` held (explicit Euler), as it was."""
    w = np.array([[observer.matched_bandwidth], [observer.unmatched_bandwidth]])
    innovation = residual - state[0::2]
    new = np.empty_like(state)
    new[0::2] = state[0::2] + dt * (state[1::2] + 2.0 * w * innovation)
    new[1::2] = state[1::2] + dt * w**2 * innovation
    return new


class ReferencePlant:
    """Single-state forward dynamics of a System, fast enough for a control loop."""

    def __init__(self, system: System):
        self.system = system
        self.model = system.model
        self.data = system.model.createData()
        self.P = system.P
        self.F = system.F
        self.n = system.n
        self._body = self._heaviest_shape_body()

    def configuration(self, q: np.ndarray) -> np.ndarray:
        return self.system.configuration(q)

    def mass_and_bias(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """M(q) (n, n) and h(q, q̇) (n,) for one state."""
        qf = self.configuration(q)
        M = self.P.T @ pin.crba(self.model, self.data, qf) @ self.P
        h = self.P.T @ pin.nonLinearEffects(self.model, self.data, qf, self.P @ dq)
        return M, h

    def acceleration(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ (n,) from q, q̇ (n,) and inputs τ (m,)."""
        M, h = self.mass_and_bias(q, dq)
        # LAPACK's Cholesky solve directly: numpy's solve costs 5x more at this size
        _, a, info = dposv(M, self.F @ tau - h)
        if info != 0:
            raise np.linalg.LinAlgError(f"the inertia matrix of {self.system.name} is not positive definite here")
        return a

    def step(self, q, dq, tau, h):
        """One classical Runge–Kutta step of length ``h`` [s] with ``tau`` held."""
        a1 = self.acceleration(q, dq, tau)
        q2, v2 = q + 0.5 * h * dq, dq + 0.5 * h * a1
        a2 = self.acceleration(q2, v2, tau)
        q3, v3 = q + 0.5 * h * v2, dq + 0.5 * h * a2
        a3 = self.acceleration(q3, v3, tau)
        q4, v4 = q + h * v3, dq + h * a3
        a4 = self.acceleration(q4, v4, tau)
        return (q + h / 6 * (dq + 2 * v2 + 2 * v3 + v4), dq + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4))

    def energy(self, q, dq) -> float:
        return float(self.system.energy(q, dq)[0])

    def _heaviest_shape_body(self) -> tuple[int, np.ndarray] | None:
        names = self.system.coordinates.shape_names
        ids = [self.model.getJointId(n.split("[")[0]) for n in names if self.model.existJointName(n.split("[")[0])]
        moved = {j for i in ids for j in self.model.subtrees[i]}
        if not moved:
            return None
        body = max(moved, key=lambda j: self.model.inertias[j].mass)
        return body, np.array(self.model.inertias[body].lever)

    def push(self, q, dq, impulse: np.ndarray) -> np.ndarray:
        """Velocity after a horizontal impulse [N s] at the body's centre of mass."""
        if self._body is None:
            raise InputError(f"{self.system.name} has no body moved by its shape variables to push", option="pushes")
        jid, lever = self._body
        qf = self.configuration(q)
        pin.computeJointJacobians(self.model, self.data, qf)
        J = pin.getJointJacobian(self.model, self.data, jid, pin.LOCAL_WORLD_ALIGNED)
        r = self.data.oMi[jid].rotation @ lever
        J_point = J[:3] - pin.skew(r) @ J[3:]
        force = np.zeros(3)
        axes = {"x": 0, "y": 1}
        for value, axis in zip(np.atleast_1d(impulse), self.system.output_axes):
            force[axes[axis]] = value
        generalized = (J_point @ self.P).T @ force
        qf_M = self.P.T @ pin.crba(self.model, self.data, qf) @ self.P
        return dq + np.linalg.solve(qf_M, generalized)


def _reference(plan: ShapePlan, times: np.ndarray) -> dict[str, np.ndarray]:
    """The plan sampled at ``times`` (linear interpolation; periodic plans wrap, others hold their ends)."""
    t = times
    if plan.periodic:
        t = plan.t[0] + np.mod(times - plan.t[0], plan.duration)
    columns = {"q_s": plan.q_s, "dq_s": plan.dq_s, "dq_x": plan.dq_x, "tau": plan.tau,
               "y": plan.y_desired, "dy": plan.dy_desired}
    return {key: np.stack([np.interp(t, plan.t, arr[:, k]) for k in range(arr.shape[1])], axis=1)
            for key, arr in columns.items()}


def reference_simulate(
    system: System,
    plan: ShapePlan,
    *,
    start: str = "planned",
    duration: float | None = None,
    control_period: float = 0.002,
    torque_limit: float | Sequence[float] | None = None,
    noise: float = 0.0,
    pushes: Sequence[Push] = (),
    mismatch: float | tuple[float, float, float] = 0.0,
    fall_lean: float = 0.5,
    max_compensation: float = 0.15,
    seed: int = 0,
    controllers: tuple[BalancingController, TrackingController] | None = None,
) -> Rollout:
    """Today's :func:`shapeplan.simulation.simulate`, kept as it was (same arguments, same Rollout).

    Args:
        system: The nominal system (used by the controllers, and as the plant unless ``mismatch``).
        plan: A plan of ``system`` (:func:`shapeplan.plan`).
        start: ``"planned"`` (the plan's initial state) or ``"rest"`` (at rest, upright, at
            the motion's initial position, whatever its initial velocity).
        duration: Simulated time [s] from the plan's start; default three laps for periodic
            motions, the whole plan (with pre- and post-actuation) otherwise.
        control_period: Controller period [s]; inputs are held in between.
        torque_limit: Saturation of each input [N m or N], a number or (m,). None (the
            default) means the URDF's effort limits (``system.effort_limits``; inf where a
            joint gives none); ``float("inf")`` turns saturation off.
        noise: Standard deviation of the sensor noise on every measured coordinate [rad or
            m]; velocities get ``10 * noise`` [rad/s or m/s].
        pushes: Impulses on the body (:class:`Push`).
        mismatch: Relative model error of the plant: a number (masses, inertias and COM
            offsets all ``1 + mismatch`` times what the controllers believe) or a
            ``(mass, inertia, com)`` triple of relative errors, each in (-1, 10].
        fall_lean: Lean [rad] past which the robot has fallen.
        max_compensation: Limit on the tracking loop's lean compensation [rad].
        seed: Seed of the sensor noise.
        controllers: Pre-designed controllers (default: :func:`~shapeplan.control.design_controllers`).

    Raises:
        InputError: A value is unusable, a push lies outside the simulated window or has a
            number of components other than the output's, or the run would exceed
            :data:`~shapeplan.validation.MAX_ROLLOUT_STEPS` (:mod:`shapeplan.validation`).
    """
    checked = validate_simulation_inputs(duration=duration, control_period=control_period, noise=noise,
                                         mismatch=mismatch, torque_limit=torque_limit, seed=seed, fall_lean=fall_lean,
                                         max_compensation=max_compensation, start=start, starts=STARTS, m=system.m)
    if plan.robot != system.name:
        raise InputError(f"the plan is for robot {plan.robot!r}, not {system.name!r}", option="plan")
    balancing, tracking = controllers if controllers is not None else design_controllers(system)
    errors = checked["mismatch"]
    plant_system = system.perturbed(mass=1 + errors[0], inertia=1 + errors[1], com=1 + errors[2]) if any(errors) else system
    plant = ReferencePlant(plant_system)
    n, m, nx = system.n, system.m, system.n_x
    limit = checked["torque_limit"]
    if limit is None:  # the motors' ratings; a System built without them has none
        limit = np.asarray(getattr(system, "effort_limits", np.full(m, np.inf)), float)
    observer = tracking.observer
    model_plant = ReferencePlant(system) if observer is not None else None  # the controllers' model of the robot
    estimate = np.zeros((4, n)) if observer is not None else None
    previous = None
    t0 = float(plan.t[0])
    if duration is None:
        duration = 3 * plan.duration if plan.periodic else float(plan.t[-1] - plan.t[0])
    steps = simulation_steps(duration, control_period)
    ref = _reference(plan, t0 + control_period * np.arange(steps + 1))
    q = plan.q[0].copy()
    dq = plan.dq[0].copy()
    if start == "rest":
        q[nx:] = 0.0
        q[:nx] = np.linalg.solve(system.C_x, plan.y_desired[0] - system.y0)
        dq[:] = 0.0
    rng = np.random.default_rng(seed)
    pending = validate_pushes(pushes, (t0, t0 + steps * control_period), system.output_axes)
    T = np.empty(steps + 1)
    Q = np.empty((steps + 1, n))
    DQ = np.empty((steps + 1, n))
    TAU = np.zeros((steps + 1, m))
    demand = np.zeros(m)
    saturated = np.zeros(m, dtype=int)
    Y = np.empty((steps + 1, system.C.shape[0]))
    fell_at, message = None, "balanced throughout"
    k_last = steps
    wall_start = _time.perf_counter()
    for k in range(steps + 1):
        t = t0 + k * control_period
        T[k], Q[k], DQ[k] = t, q, dq
        Y[k] = system.C @ q + system.y0
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            fell_at, message, k_last = t, f"the state became non-finite at t = {t:.3f} s", k
            break
        lean = float(np.abs(q[nx:]).max())
        if lean > fall_lean:
            fell_at, k_last = t, k
            message = f"fell at t = {t:.3f} s: lean {np.degrees(lean):.1f} deg past the {np.degrees(fall_lean):.1f} deg limit"
            break
        if k == steps:
            break
        while pending and pending[0].time <= t:
            dq = plant.push(q, dq, np.asarray(pending.pop(0).impulse, float))
        q_meas = q + (rng.normal(0.0, noise, n) if noise > 0 else 0.0)
        dq_meas = dq + (rng.normal(0.0, 10 * noise, n) if noise > 0 else 0.0)
        y = system.C @ q_meas + system.y0
        dy = system.C @ dq_meas
        comp = tracking.K0 @ (tracking.kp * (ref["y"][k] - y) + tracking.kd * (ref["dy"][k] - dy))
        if observer is not None and previous is not None:
            # residual of the nominal dynamics over the last period, at its midpoint
            q_prev, dq_prev, tau_prev = previous
            M_mid, h_mid = model_plant.mass_and_bias(0.5 * (q_meas + q_prev), 0.5 * (dq_meas + dq_prev))
            residual = M_mid @ ((dq_meas - dq_prev) / control_period) + h_mid - system.F @ tau_prev
            estimate = _observer_update(observer, estimate, residual, control_period)
        if observer is not None:
            comp = comp + observer.lean_map @ estimate[2]
        comp = np.clip(comp, -max_compensation, max_compensation)
        z = np.concatenate([q_meas[nx:] - (ref["q_s"][k] + comp), dq_meas[:nx] - ref["dq_x"][k],
                            dq_meas[nx:] - ref["dq_s"][k]])
        tau = ref["tau"][k] - balancing.K @ z
        if observer is not None:
            tau = tau - observer.torque_map @ estimate[0]
        demand = np.maximum(demand, np.abs(tau))
        saturated += np.abs(tau) > limit
        tau = np.clip(tau, -limit, limit)
        TAU[k] = tau
        previous = (q_meas, dq_meas, tau)
        q, dq = plant.step(q, dq, tau, control_period)
    sim_wall = _time.perf_counter() - wall_start
    sl = slice(0, k_last + 1)
    T, Q, DQ, TAU, Y, YD = T[sl], Q[sl], DQ[sl], TAU[sl], Y[sl], ref["y"][sl]
    err = np.linalg.norm(Y - YD, axis=1)
    balanced = fell_at is None
    lap = plan.duration if plan.periodic else None
    t_end = T[-1]
    tail = T >= (t_end - lap if lap is not None else T[0] + 0.8 * (t_end - T[0]))
    above = np.flatnonzero(err >= SETTLE_TOLERANCE)
    if not balanced or (above.size and above[-1] == err.size - 1):
        settle = None
    else:
        settle = float(T[above[-1] + 1] - T[0]) if above.size else 0.0
    return Rollout(
        robot=system.name, motion=plan.motion, start=start, t=T, q=Q, dq=DQ, tau=TAU, y=Y, y_desired=YD,
        error=err, balanced=balanced, fell_at=fell_at, message=message,
        rmse_m=float(np.sqrt(np.mean(err**2))), max_error_m=float(err.max()),
        final_error_m=float(err[-1]), settle_time_s=settle,
        max_shape_rad=float(np.abs(Q[:, nx:]).max()), max_torque=float(np.abs(TAU).max()), lap=lap,
        tail_max_error_m=float(err[tail].max()), tail_window_s=[float(T[tail][0]), float(t_end)],
        tail_window="last lap" if lap is not None else "last 20 %", method=plan.method, duration_s=float(duration),
        sim_wall_s=float(sim_wall),
        torque_limit=limit.copy(), saturated_s=saturated * control_period, peak_demand=demand,
        extra={"mismatch": list(errors), "noise": noise, "control_period": control_period,
               "output_axes": list(system.output_axes),
               "pushes": [[p.time, list(np.atleast_1d(p.impulse))] for p in pushes]},
    )
