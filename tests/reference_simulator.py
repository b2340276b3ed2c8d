"""The plain closed loop the fast simulator is tested against.

A Python loop over control periods, the plant's acceleration from ``Pᵀ M P`` and ``Pᵀ h`` with a
Cholesky solve at every Runge–Kutta stage in the System's coordinates, the observer's residual
from ``M`` and ``h`` at the midpoint. The law is the controllers' own (their methods, called
one formula at a time: ``TrackingController.compensation``, ``BalancingController.torque``,
``DisturbanceObserver.update``/``lean``/``torque``), where :class:`shapeplan.loop.controller.Controller`
evaluates the same objects as stacked matrices. Do not optimise it: it is slow on purpose.
"""

from __future__ import annotations

import time as _time
from typing import Sequence

import numpy as np

from shapeplan.loop.control import BalancingController, TrackingController, design_controllers
from shapeplan.errors import InputError
from shapeplan.loop.rollout import Rollout
from shapeplan.planning.shape_plan import ShapePlan
from shapeplan.loop.plant import Plant
from shapeplan.loop.simulation import STARTS, Push, _rollout
from shapeplan.model.system import System
from shapeplan.validation import simulation_steps, validate_pushes, validate_simulation_inputs



class ReferencePlant(Plant):
    """The plant as it was: Runge–Kutta in the System's coordinates, a Cholesky solve per stage.

    Its accelerations (``Pᵀ M P q̈ = F τ − Pᵀ h``), pushes and inertia are :class:`Plant`'s,
    which the rewrite left as they were; only the step is the old one.
    """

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
    """:func:`shapeplan.loop.simulation.simulate`, one formula at a time (same arguments, same Rollout)."""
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
    ref = plan.sample(t0 + control_period * np.arange(steps + 1))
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
    fell_at, message = None, "balanced throughout"
    k_last = steps
    wall_start = _time.perf_counter()
    for k in range(steps + 1):
        t = t0 + k * control_period
        T[k], Q[k], DQ[k] = t, q, dq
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
        comp = tracking.compensation(ref["y"][k] - y, ref["dy"][k] - dy)
        if observer is not None and previous is not None:
            # residual of the nominal dynamics over the last period, at its midpoint
            q_prev, dq_prev, tau_prev = previous
            M_mid, h_mid = model_plant.mass_and_bias(0.5 * (q_meas + q_prev), 0.5 * (dq_meas + dq_prev))
            residual = M_mid @ ((dq_meas - dq_prev) / control_period) + h_mid - system.F @ tau_prev
            estimate = observer.update(estimate, residual, control_period)
        if observer is not None:
            comp = comp + observer.lean(estimate)
        comp = np.clip(comp, -max_compensation, max_compensation)
        z = np.concatenate([q_meas[nx:] - (ref["q_s"][k] + comp), dq_meas[:nx] - ref["dq_x"][k],
                            dq_meas[nx:] - ref["dq_s"][k]])
        tau = balancing.torque(ref["tau"][k], z)
        if observer is not None:
            tau = tau + observer.torque(estimate)
        demand = np.maximum(demand, np.abs(tau))
        saturated += np.abs(tau) > limit
        tau = np.clip(tau, -limit, limit)
        TAU[k] = tau
        previous = (q_meas, dq_meas, tau)
        q, dq = plant.step(q, dq, tau, control_period)
    sim_wall = _time.perf_counter() - wall_start
    sl = slice(0, k_last + 1)
    # the summary (errors, settling, the Rollout) is the simulator's own, which the rewrite left as it was
    return _rollout(system, plan, start, duration, control_period, T[sl], Q[sl], DQ[sl], TAU[sl], ref["y"][sl],
                    fell_at, message, limit, saturated, demand, sim_wall, errors, noise, pushes)
