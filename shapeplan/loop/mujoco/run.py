"""The closed loop on MuJoCo: the controller stepped once a period, MuJoCo stepped in between.

Each control period: ``mj_forward`` (the kinematics of the current state; after ``mj_step``
they are one step stale), the state read in the System's coordinates (:mod:`.state`), the
contact sampled (:mod:`.slip`), ``τ = controller.step_state(t, x)``, the inputs set as the
actuators' controls and held over ``control_period / timestep`` calls of ``mj_step``. With an input
delay (:class:`~shapeplan.loop.delay.DelayLine`) the controls switch where the delayed command
arrives: on a step boundary, or inside one step, which is then taken as two shorter steps
(``model.opt.timestep`` set to each piece for its call), so the switch is exact whatever the delay.
:func:`run` returns the same records as the Pinocchio plant's loop in
:mod:`shapeplan.loop.simulation`, which builds the :class:`~shapeplan.loop.rollout.Rollout`.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from ...errors import InputError
from ...model.system import System
from ..controller import Controller
from ..delay import DelayLine
from ..rollout import fallen
from . import require_mujoco
from .scene import FloorContact, Scene, build_scene
from .slip import SlipMeter
from .state import state_reader, write_state

__all__ = ["MAX_TIMESTEP", "MujocoRun", "run", "substeps", "timestep_for"]

#: Longest MuJoCo step [s]: 1 ms, at most a quarter of the contact's default time constant.
MAX_TIMESTEP = 0.001


@dataclass(frozen=True, eq=False)
class MujocoRun:
    """What a run on MuJoCo recorded.

    Attributes:
        records: ``(q, q̇, τ, τ before saturation)`` each period, (k + 1, 2n + 2m).
        last: Index k of the last period recorded.
        fell: ``None``, ``"lean"`` or ``"non-finite"`` (MuJoCo's accelerations diverged, or the state).
        scene: The compiled model.
        wall_s: Wall time of the loop alone [s] (the compile excluded).
        measures: The contact's and the body's behaviour beyond the model, for ``Rollout.extra``:
            ``engine``, ``timestep_s``, ``contact`` (its parameters, None on a rail),
            ``max_slip_speed_m_s`` [m/s], ``drift_m`` [m], ``max_contact_depth_m`` [m],
            ``max_yaw_rad`` [rad] (:mod:`.slip`, :class:`~.state.FreeBodyReader`); the slip values
            are None on a rail.
    """

    records: np.ndarray
    last: int
    fell: str | None
    scene: Scene
    wall_s: float = 0.0
    measures: dict = field(default_factory=dict)


def timestep_for(control_period: float) -> float:
    """MuJoCo's step [s]: the control period [s] split into the fewest equal steps of at most :data:`MAX_TIMESTEP`."""
    return control_period / math.ceil(control_period / MAX_TIMESTEP - 1e-9)


def substeps(control_period: float, timestep: float) -> int:
    """MuJoCo steps per control period; InputError unless ``timestep`` [s] divides ``control_period`` [s]."""
    count = round(control_period / timestep)
    if count < 1 or abs(count * timestep - control_period) > 1e-9 * control_period:
        raise InputError(f"the MuJoCo timestep {timestep:g} s must divide the control period {control_period:g} s "
                         "(e.g. 0.001 s for 0.002 s)", option="timestep")
    return count


def run(system: System, controller: Controller, q: np.ndarray, dq: np.ndarray, draws: np.ndarray | None,
        fall_lean: float, pending: list, t0: float, steps: int, *, timestep: float | None = None,
        contact: FloorContact | None = None, mismatch=(0.0, 0.0, 0.0), line: DelayLine | None = None) -> MujocoRun:
    """Run ``controller`` on MuJoCo's compile of ``system``'s robot from (q, q̇) (n,) each.

    Args:
        system: The System (the controller's model, and the robot MuJoCo compiles).
        controller: Reset at the plan's start; stepped every ``controller.control_period`` [s].
        q, dq: Initial state in the System's coordinates [rad or m, per s].
        draws: Sensor noise added to the state read each period, (steps, 2n), or None.
        fall_lean: Lean [rad] past which the robot has fallen.
        pending: Pushes (:class:`~shapeplan.loop.simulation.Push`) in time order, consumed as they come;
            each a force on the body's centre of mass over one MuJoCo step.
        t0: Time of the first period on the plan's clock [s].
        steps: Control periods to run.
        timestep: MuJoCo's step [s], dividing the control period; default :func:`timestep_for` it.
        contact: The floor contact (:class:`~.scene.FloorContact`).
        mismatch: ``(mass, inertia, com)`` relative errors of every MuJoCo body against the file.
        line: The delay between the controller and the actuators (its period ``controller.control_period``);
            None: no delay.

    Returns:
        The :class:`MujocoRun`: the records as :func:`shapeplan.loop.simulation.simulate` reads
        them, how the run ended, and what the contact did.

    Raises:
        InputError: mujoco is not installed, ``timestep`` does not divide the control period, or a
            push is asked of a robot with no body its shape variables move.
        ModelError: MuJoCo cannot compile or stand the robot (:func:`~.scene.build_scene`).
    """
    mujoco = require_mujoco()
    dt = controller.control_period
    timestep = timestep_for(dt) if timestep is None else float(timestep)
    count = substeps(dt, timestep)
    line = DelayLine(0.0, dt, np.zeros(system.m)) if line is None else line
    runs = line.schedule(count, timestep)
    scene = build_scene(system, timestep=timestep, contact=contact)
    model = scene.model
    data = mujoco.MjData(model)
    if any(mismatch):
        _perturb(mujoco, model, data, mismatch)
    write_state(system, scene, data, q, dq)
    read = state_reader(system, scene, q, dt)
    meter = SlipMeter(scene)
    pushed = _pushed_body(system, scene) if pending else -1
    n, m, nx = system.n, system.m, system.n_x
    law, actuated = controller.step_state, scene.actuator_input
    bad_acceleration = data.warning[mujoco.mjtWarning.mjWARN_BADQACC]
    X = np.empty((steps + 1, 2 * n + 2 * m))
    fell, k, max_yaw = None, 0, 0.0
    wall_start = time.perf_counter()
    for k in range(steps + 1):
        if k:
            mujoco.mj_forward(model, data)
        x = read(data)
        X[k, : 2 * n] = x
        meter.record(data, dt)
        max_yaw = max(max_yaw, abs(read.yaw))
        fell = "non-finite" if bad_acceleration.number else fallen(x, nx, fall_lean)
        if fell is not None or k == steps:
            break
        t = t0 + k * dt
        inputs = line.push(law(t, x if draws is None else x + draws[k]))
        X[k, 2 * n : 2 * n + m] = inputs[runs[0][2]]  # the input from t on
        X[k, 2 * n + m :] = controller.unsaturated
        if pending and pending[0].time <= t:  # the record keeps the state before the push
            data.xfrc_applied[pushed, :3] = _impulse(pending, t, system.output_axes) / timestep
            _period(mujoco, model, data, runs, inputs, actuated, timestep, pushed)
        elif len(runs) == 1:
            data.ctrl[:] = inputs[1][actuated]
            mujoco.mj_step(model, data, count)
        else:
            _period(mujoco, model, data, runs, inputs, actuated, timestep)
    X[k, 2 * n :] = 0.0  # no input at the last record
    wall = time.perf_counter() - wall_start
    rail = scene.kind == "rail"
    measures = {
        "engine": "mujoco", "timestep_s": float(timestep), "contact": None if rail else asdict(scene.contact),
        "max_slip_speed_m_s": None if rail else meter.max_speed_m_s, "drift_m": None if rail else meter.drift_m,
        "max_contact_depth_m": None if rail else meter.max_depth_m, "max_yaw_rad": max_yaw,
    }
    return MujocoRun(records=X[: k + 1], last=k, fell=fell, scene=scene, wall_s=wall, measures=measures)


def _period(mujoco, model, data, runs, inputs, actuated, timestep: float, pushed: int | None = None) -> None:
    """One control period: each run ``(count, length [s], which)`` of :meth:`DelayLine.schedule` as ``count``
    steps of ``length`` with the controls ``inputs[which][actuated]``; a push's force (already set on body
    ``pushed``) acts over the period's first ``timestep`` [s] and is then removed."""
    left = timestep if pushed is not None else 0.0  # of the push's force
    for count, length, which in runs:
        data.ctrl[:] = inputs[which][actuated]
        model.opt.timestep = length
        while count and left > 0.0:  # step by step until the push is over
            mujoco.mj_step(model, data)
            count, left = count - 1, left - length
            if left <= 1e-9 * timestep:
                data.xfrc_applied[pushed, :3] = 0.0
                left = 0.0
        if count:
            mujoco.mj_step(model, data, count)
    model.opt.timestep = timestep


def _impulse(pending: list, t: float, axes) -> np.ndarray:
    """The summed impulse (3,) [N s] of the pushes due by ``t`` [s], taken off ``pending`` (on the output's axes)."""
    impulse = np.zeros(3)
    while pending and pending[0].time <= t:
        for value, axis in zip(np.atleast_1d(pending.pop(0).impulse), axes):
            impulse["xy".index(axis)] += value
    return impulse


def _pushed_body(system: System, scene: Scene) -> int:
    """The body a push acts on: the free body, or on a rail the heaviest body its shape joints move."""
    if scene.kind != "rail":
        return scene.body
    model, shape = scene.model, {name.split("[")[0] for name in system.coordinates.shape_names}
    moved = []
    for body in range(1, model.nbody):
        b = body
        while b > 0 and not any(model.joint(j).name in shape
                                for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])):
            b = model.body_parentid[b]
        if b > 0:
            moved.append(body)
    if not moved:
        raise InputError(f"{system.name} has no body moved by its shape variables to push", option="pushes")
    return max(moved, key=lambda b: model.body_mass[b])


def _perturb(mujoco, model, data, mismatch) -> None:
    """Every body's mass, principal inertias and centre-of-mass offset scaled by ``1 + mismatch`` (in that order)."""
    mass, inertia, com = (1.0 + float(e) for e in mismatch)
    model.body_mass[1:] *= mass
    model.body_inertia[1:] *= inertia
    model.body_ipos[1:] *= com
    mujoco.mj_setConst(model, data)
