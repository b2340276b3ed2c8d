"""A two-wheeler's plan tracked in the plane, on its full constrained dynamics.

The plant is the :class:`~shapeplan.model.differential.DifferentialDrive`'s constrained dynamics
(``M_ν(θ) ν̇ + b(θ, ν) = B_ν τ``, Pinocchio's CRBA and RNEA on the file's tree) with the rolling
constraints' kinematics ``ẋ = s cos ψ``, ``ẏ = s sin ψ``, ``ψ̇ = ω``, integrated by classical
Runge–Kutta at the control period with the wheel torques held; the wheels' angles follow from the
arc length driven, the heading and the pitch. A mismatched plant scales the model's masses,
inertias and COM offsets; sensors may be noisy; pushes are horizontal impulses on the body's
centre of mass; an input delay holds each command back (:class:`~shapeplan.loop.delay.DelayLine`).
The controller is :class:`~shapeplan.loop.differential_controller.DifferentialController`.

The rollout is :func:`~shapeplan.loop.simulation.simulate`'s, with the state
``q = (x, y, ψ, θ)``, ``dq = (s, ω, θ̇)``, the two wheel torques, and in ``extra`` the path
follower's errors: ``cross_track_rmse_m``, ``cross_track_max_m``, ``heading_rmse_rad`` (over the
judged window) and the along-track ones.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np
import pinocchio as pin

from .delay import DelayLine
from .differential_controller import DifferentialController
from .rollout import Rollout, fallen

__all__ = ["simulate_differential", "DifferentialPlant"]


class DifferentialPlant:
    """The constrained dynamics of a two-wheeler as a first-order system on ``X = (x, y, ψ, θ, σ, s, ω, θ̇)``.

    ``σ`` [m] is the arc length driven (the wheels' angles follow from it).
    """

    def __init__(self, drive):
        self.drive = drive
        self._body = self._heaviest_body()

    def derivative(self, X: np.ndarray, tau: np.ndarray) -> np.ndarray:
        psi, theta, nu = X[2], X[3], X[5:8]
        dnu = self.drive.forward(theta, nu, tau)
        return np.array([nu[0] * math.cos(psi), nu[0] * math.sin(psi), nu[1], nu[2], nu[0], *dnu])

    def step(self, X: np.ndarray, tau: np.ndarray, h: float) -> np.ndarray:
        """One classical Runge–Kutta step of ``h`` [s] with ``tau`` (2,) held."""
        f = self.derivative
        k1 = f(X, tau)
        k2 = f(X + 0.5 * h * k1, tau)
        k3 = f(X + 0.5 * h * k2, tau)
        k4 = f(X + h * k3, tau)
        return X + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)

    def _heaviest_body(self):
        model = self.drive.model
        lean = model.getJointId(self.drive.lean)
        wheels = {model.getJointId(w.joint) for w in self.drive.wheels}
        moved = [j for j in model.subtrees[lean] if j not in wheels and not set(model.supports[j]) & wheels]
        return max(moved, key=lambda j: model.inertias[j].mass)

    def push(self, X: np.ndarray, impulse: np.ndarray) -> np.ndarray:
        """The state after a horizontal impulse ``impulse`` (2,) [N s, world x and y] at the body's centre of mass."""
        drive, model = self.drive, self.drive.model
        data = model.createData()
        q = drive.configuration(X[0], X[1], X[2], X[3])
        pin.computeJointJacobians(model, data, q)
        jid = self._body
        J = pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)
        lever = data.oMi[jid].rotation @ model.inertias[jid].lever
        Jc = J[:3] - pin.skew(lever) @ J[3:]  # the body COM's velocity Jacobian
        G = drive.velocity_map(X[2] - drive.heading_offset)
        F = np.array([impulse[0], impulse[1], 0.0])
        out = X.copy()
        out[5:8] = X[5:8] + np.linalg.solve(drive.mass(X[3]), G.T @ Jc.T @ F)
        return out


def simulate_differential(system, plan, *, start: str, duration: float, control_period: float, limits,
                          noise: float, pushes: list, errors, seed: int, fall_lean: float, max_compensation: float,
                          delay: float, observer: bool = True) -> tuple:
    """Run the loop; returns ``(T, X (K, 8), TAU (K, 2), RAW (K, 2), fell, wall [s], controller)``.

    Args mirror :func:`~shapeplan.loop.simulation.simulate`'s, already validated; ``pushes`` sorted
    by time, ``errors`` the (mass, inertia, COM) relative errors of the plant.
    """
    drive = system.differential
    plant_drive = drive.scaled(mass=1 + errors[0], inertia=1 + errors[1], com=1 + errors[2]) if any(errors) else drive
    plant = DifferentialPlant(plant_drive)
    controller = DifferentialController(system, plan, control_period=control_period, torque_limits=limits,
                                        max_compensation=max_compensation, observer=observer)
    t0 = float(plan.t[0])
    steps = int(round(duration / control_period))
    ref = controller.reference(t0)
    X = np.zeros(8)
    X[:2] = ref["p"]
    X[2], X[3] = ref["psi"], ref["theta"] if start == "planned" else drive.theta_eq
    if start == "planned":
        X[5:8] = ref["s"], ref["omega"], ref["dtheta"]
    held = np.clip(ref["tau"], -controller.torque_limits, controller.torque_limits) if start == "planned" \
        else np.zeros(2)
    line = DelayLine(delay, control_period, held)
    runs = line.schedule(1, control_period)
    rng = np.random.default_rng(seed) if noise > 0 else None
    records = np.empty((steps + 1, 8))
    TAU, RAW = np.zeros((steps + 1, 2)), np.zeros((steps + 1, 2))
    pending = list(pushes)
    fell, k = None, 0
    wall = _time.perf_counter()
    for k in range(steps + 1):
        t = t0 + k * control_period
        records[k] = X
        # the one fall test of every loop, on (x, y, ψ | θ − θ_eq) and its rates
        fell = fallen(np.array([X[0], X[1], X[2], X[3] - drive.theta_eq, X[4], X[5], X[6], X[7]]), 3, fall_lean)
        if fell is not None or k == steps:
            break
        while pending and pending[0].time <= t + 1e-12:
            X = plant.push(X, np.asarray(pending.pop(0).impulse, float))
        measured = np.concatenate([X[:4], X[5:8]])
        if rng is not None:
            draw = rng.standard_normal(7)
            measured = measured + np.concatenate([noise * draw[:4], 10 * noise * draw[4:]])
        command = controller.step(t, measured)
        RAW[k] = controller.unsaturated
        held, arriving = line.push(command)
        TAU[k] = arriving if len(runs) == 1 else held  # the input acting from t_k on (simulate's convention)
        for count, length, which in runs:
            for _ in range(count):
                X = plant.step(X, (held, arriving)[which], length)
    wall = _time.perf_counter() - wall
    T = t0 + control_period * np.arange(k + 1)
    return T, records[: k + 1], TAU[: k + 1], RAW[: k + 1], fell, wall, controller


def path_errors(X: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Along-path and cross-track errors [m] and heading error [rad], each (K,), of states (K, ≥3)
    against the controller's references (K, 12) (:meth:`DifferentialController.references`)."""
    e = X[:, :2] - ref[:, :2]
    c, s = np.cos(ref[:, 5]), np.sin(ref[:, 5])
    heading = (X[:, 2] - ref[:, 5] + np.pi) % (2 * np.pi) - np.pi
    return e[:, 0] * c + e[:, 1] * s, -e[:, 0] * s + e[:, 1] * c, heading


def differential_rollout(system, plan, controller, T, X, TAU, RAW, fell, wall, *, start, duration, control_period,
                         limits, errors, noise, pushes, tolerance, delay, fall_lean) -> Rollout:
    """The Rollout of a two-wheeler's run: output errors, and the path follower's (module docstring)."""
    ref = controller.references(T)
    along, across, heading = path_errors(X, ref)
    Y = X[:, :2]
    YD = plan.sample(T)["y"]
    err = np.linalg.norm(Y - YD, axis=1)
    lap = plan.duration if plan.periodic else None
    a_lap = lap is not None and T[-1] - T[0] >= lap * (1 - 1e-9)
    tail = T >= (T[-1] - lap if a_lap else T[0] + 0.8 * (T[-1] - T[0]))
    balanced = fell is None
    if fell == "lean":
        message = (f"fell at t = {T[-1]:.3f} s: pitch {np.degrees(abs(X[-1, 3])):.1f} deg past the "
                   f"{np.degrees(fall_lean):.1f} deg limit")
    elif fell == "non-finite":
        message = f"the state became non-finite at t = {T[-1]:.3f} s"
    else:
        message = "balanced throughout"
    settle = None
    above = np.flatnonzero(err > 0.01)
    if balanced:
        settle = float(T[0]) if above.size == 0 else (float(T[above[-1] + 1]) if above[-1] + 1 < T.size else None)
    rms = lambda a: float(np.sqrt(np.mean(a**2))) if a.size else None  # noqa: E731
    dt = control_period
    extra = {"drive": "differential", "cross_track_rmse_m": rms(across[tail]),
             "cross_track_max_m": float(np.abs(across[tail]).max()), "heading_rmse_rad": rms(heading[tail]),
             "along_track_rmse_m": rms(along[tail]), "along_track_max_m": float(np.abs(along[tail]).max()),
             "cross_track_max_run_m": float(np.abs(across).max()),
             "max_yaw_rate_rad_s": float(np.abs(X[:, 6]).max())}
    return Rollout(
        robot=system.name, motion=plan.motion, start=start, t=T, q=X[:, :4], dq=X[:, 5:8], tau=TAU, y=Y,
        y_desired=YD, error=err, balanced=balanced, fell_at=None if balanced else float(T[-1]), message=message,
        rmse_m=float(np.sqrt(np.mean(err**2))), max_error_m=float(err.max()), final_error_m=float(err[-1]),
        settle_time_s=settle, max_shape_rad=float(np.abs(X[:, 3] - system.differential.theta_eq).max()),
        max_torque=float(np.abs(TAU).max()), lap=lap, tail_max_error_m=float(err[tail].max()),
        tail_window_s=[float(T[tail][0]), float(T[-1])], tail_window="last lap" if a_lap else "last 20 %",
        method=plan.method, duration_s=float(duration), sim_wall_s=float(wall), torque_limit=np.asarray(limits),
        saturated_s=(np.abs(RAW) > np.asarray(limits)).sum(axis=0) * dt, peak_demand=np.abs(RAW).max(axis=0),
        extra=extra, tolerance_m=tolerance,
        tail_lean_amplitude_rad=float(0.5 * (X[tail, 3].max() - X[tail, 3].min())),
        tail_output_amplitude_m=float(0.5 * np.ptp(Y[tail] - YD[tail], axis=0).max()), delay_s=float(delay),
    )
