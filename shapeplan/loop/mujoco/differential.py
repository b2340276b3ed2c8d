"""A two-wheeler's plan in the plane on MuJoCo: both wheels on the floor, a motor each, the path follower stepped.

The scene is :func:`~.scene.build_scene`'s: the robot's free-root file compiled by MuJoCo, a
floor, the two wheel cylinders in soft contact with friction (:class:`~.scene.FloorContact`) and
a motor on each wheel joint, acting between the body and its wheel. The wheels' motors get the
gear ``σ_j`` of :class:`~shapeplan.model.differential.Wheel`, so a control ``τ_j`` [N m] is the
drive's wheel torque about the axle axis (the joint's torque is ``σ_j τ_j``).

Each control period, as the MuJoCo loop of the line does (:mod:`shapeplan.loop.mujoco.run`): ``mj_forward``, the state
read in the drive's coordinates (:mod:`.differential_state`) with ``σ`` the trapezoid integral of
``s``, the contact sampled (:mod:`.slip`), the fall test, sensor noise drawn as
:func:`~shapeplan.loop.differential_simulation.simulate_differential` draws it,
:meth:`~shapeplan.loop.differential_controller.DifferentialController.step`, and the torques held
over the period's MuJoCo steps, cut where a delayed command arrives
(:class:`~shapeplan.loop.delay.DelayLine`). A push is a horizontal force on the free body's centre
of mass over one MuJoCo step; a mismatch scales every MuJoCo body's mass, inertias and centre of
mass offset (the controller keeps the nominal model).
"""

from __future__ import annotations

import time
from dataclasses import asdict

import numpy as np

from ...errors import ModelError
from ..delay import DelayLine
from ..differential_controller import DifferentialController
from . import require_mujoco
from .differential_state import DifferentialReader, write_differential_state
from .run import _impulse, _period, _perturb, substeps, timestep_for
from .scene import FloorContact, Scene, build_scene
from .slip import SlipMeter

__all__ = ["run_differential_on_mujoco", "wheel_motors"]


def wheel_motors(drive, scene: Scene) -> np.ndarray:
    """Give each wheel's motor the gear ``σ_j`` (a control is the wheel torque about the axle [N m]).

    Returns:
        For each MuJoCo actuator, the wheel (0 left, 1 right) whose torque it applies, (nu,).

    Raises:
        ModelError: An actuator does not drive one of the two wheel joints, or a wheel has none.
    """
    mujoco = require_mujoco()
    model = scene.model
    wheel_of = {w.joint: k for k, w in enumerate(drive.wheels)}
    which = []
    for a in range(model.nu):
        joint = model.joint(int(model.actuator_trnid[a, 0])).name \
            if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT else None
        if joint not in wheel_of:
            raise ModelError(f"MuJoCo actuator '{model.actuator(a).name}' does not drive a wheel joint of "
                             f"{', '.join(wheel_of)}: a two-wheeler on MuJoCo has a motor on each wheel")
        model.actuator_gear[a, :] = 0.0
        model.actuator_gear[a, 0] = drive.wheels[wheel_of[joint]].sign
        which.append(wheel_of[joint])
    if sorted(which) != [0, 1]:
        raise ModelError(f"MuJoCo's compile has motors on wheels {sorted(which)}, not one on each of "
                         f"{', '.join(wheel_of)}")
    return np.array(which, int)


def run_differential_on_mujoco(system, plan, *, start: str, duration: float, control_period: float, limits,
                               noise: float, pushes: list, errors, seed: int, fall_lean: float,
                               max_compensation: float, delay: float, contact: FloorContact | None = None,
                               timestep: float | None = None) -> tuple:
    """Track a two-wheeler's plan in the plane on MuJoCo (module docstring).

    Args mirror :func:`~shapeplan.loop.differential_simulation.simulate_differential`'s, already
    validated (``pushes`` sorted by time, each (2,) [N s] in the world's x and y; ``errors`` the
    plant's (mass, inertia, COM) relative errors; ``duration`` a whole number of periods [s]);
    ``contact`` is the floor contact (default :class:`~.scene.FloorContact`), ``timestep`` MuJoCo's
    step [s] dividing the period (default :func:`~.run.timestep_for` it).

    Returns:
        ``(T (K,), X (K, 8), TAU (K, 2), RAW (K, 2), fell, wall [s], controller, measures)``: the
        times [s], the states ``(x, y, ψ, θ, σ, s, ω, θ̇)``, the wheel torques applied from each
        time on and the controller's before saturation [N m] (zero at the last record), ``None``,
        ``"lean"`` or ``"non-finite"``, the loop's wall time (the compile excluded), the
        :class:`~shapeplan.loop.differential_controller.DifferentialController`, and for the
        rollout's ``extra``: ``engine``, ``timestep_s``, ``contact``, ``max_slip_speed_m_s``
        [m/s], ``drift_m`` [m], ``max_contact_depth_m`` [m] (:mod:`.slip`) and ``max_roll_rad``
        [rad], the axle's largest tilt from level.

    Raises:
        InputError: mujoco is not installed, or ``timestep`` does not divide the period.
        ModelError: MuJoCo cannot compile or stand the robot, or its motors are not one on each wheel.
    """
    mujoco = require_mujoco()
    drive = system.differential
    dt = float(control_period)
    timestep = timestep_for(dt) if timestep is None else float(timestep)
    count = substeps(dt, timestep)
    scene = build_scene(system, timestep=timestep, contact=contact)
    model = scene.model
    data = mujoco.MjData(model)
    actuated = wheel_motors(drive, scene)
    if any(errors):
        _perturb(mujoco, model, data, errors)
    controller = DifferentialController(system, plan, control_period=dt, torque_limits=limits,
                                        max_compensation=max_compensation)
    t0 = float(plan.t[0])
    steps = int(round(duration / dt))
    ref = controller.reference(t0)
    planned = start == "planned"
    X0 = np.array([*ref["p"], ref["psi"], ref["theta"] if planned else drive.theta_eq,
                   *((ref["s"], ref["omega"], ref["dtheta"]) if planned else (0.0, 0.0, 0.0))])
    write_differential_state(drive, scene, data, X0)
    held = np.clip(ref["tau"], -controller.torque_limits, controller.torque_limits) if planned else np.zeros(2)
    line = DelayLine(delay, dt, held)
    runs = line.schedule(count, timestep)
    read = DifferentialReader(drive, scene, psi_start=X0[2])
    meter = SlipMeter(scene)
    rng = np.random.default_rng(seed) if noise > 0 else None
    pending = list(pushes)
    bad_acceleration = data.warning[mujoco.mjtWarning.mjWARN_BADQACC]
    records = np.empty((steps + 1, 8))
    TAU, RAW = np.zeros((steps + 1, 2)), np.zeros((steps + 1, 2))
    fell, k, sigma, s_last, max_roll = None, 0, 0.0, None, 0.0  # σ from 0, as the Pinocchio plant
    wall = time.perf_counter()
    for k in range(steps + 1):
        if k:
            mujoco.mj_forward(model, data)
        state = read(data)
        sigma += 0.0 if s_last is None else 0.5 * dt * (s_last + state[4])
        s_last = state[4]
        records[k] = [*state[:4], sigma, *state[4:]]
        meter.record(data, dt)
        max_roll = max(max_roll, abs(read.roll))
        if bad_acceleration.number or not np.all(np.isfinite(state)):
            fell = "non-finite"
        elif abs(state[3] - drive.theta_eq) > fall_lean:
            fell = "lean"
        if fell is not None or k == steps:
            break
        t = t0 + k * dt
        measured = state
        if rng is not None:
            draw = rng.standard_normal(7)
            measured = state + np.concatenate([noise * draw[:4], 10 * noise * draw[4:]])
        inputs = line.push(controller.step(t, measured))
        RAW[k] = controller.unsaturated
        TAU[k] = inputs[runs[0][2]]  # the torques from t on
        if pending and pending[0].time <= t + 1e-12:  # the record keeps the state before the push
            data.xfrc_applied[scene.body, :3] = _impulse(pending, t + 1e-12, "xy") / timestep
            _period(mujoco, model, data, runs, inputs, actuated, timestep, scene.body)
        elif len(runs) == 1:
            data.ctrl[:] = inputs[1][actuated]
            mujoco.mj_step(model, data, count)
        else:
            _period(mujoco, model, data, runs, inputs, actuated, timestep)
    wall = time.perf_counter() - wall
    T = t0 + dt * np.arange(k + 1)
    measures = {"engine": "mujoco", "timestep_s": float(timestep), "contact": asdict(scene.contact),
                "max_slip_speed_m_s": meter.max_speed_m_s, "drift_m": meter.drift_m,
                "max_contact_depth_m": meter.max_depth_m, "max_roll_rad": max_roll}
    return T, records[: k + 1], TAU[: k + 1], RAW[: k + 1], fell, wall, controller, measures
