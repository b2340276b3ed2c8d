"""``simulate``: a plan tracked by the balancing + tracking controllers on the full dynamics.

The plant (:class:`~shapeplan.loop.plant.Plant`) is the System's full Pinocchio dynamics
(``M(q) q̈ + h(q, q̇) = F τ``, with couplings), integrated by classical Runge–Kutta at the
control period with the inputs held (zero-order hold), as on a real robot whose controller
runs every ``control_period``. The controller is :class:`~shapeplan.loop.controller.Controller`,
stepped once a period exactly as a user's own loop would step it (``benchmarks/sim_speed.py``
measures what a run costs).
Optionally the plant is a *perturbed* robot (masses, inertias, COM offsets scaled) while
the controllers and the plan use the nominal model; sensors may be noisy; pushes are
horizontal impulses on the body. A fall (lean past ``fall_lean`` or a non-finite state)
ends the run and is reported.

Inputs saturate at the URDF's effort limits by default (``System.effort_limits``), as a real
motor does; the rollout reports how long each input saturated and its peak demand. The
tracking loop's disturbance estimate (:class:`~shapeplan.loop.control.DisturbanceObserver`) is fed
the torques actually applied, so saturation does not wind it up.

With ``engine="mujoco"`` the plant is MuJoCo's compile of the robot's URDF instead
(:mod:`shapeplan.loop.mujoco`): the same controller, stepped the same way, on a free body that
rolls on a floor by its contact (or a cart on its rail); the rollout's ``extra`` says what the
contact did (slip, drift, spin about the vertical).

With ``delay`` the command computed at each control instant t_k reaches the actuators at
t_k + delay (:class:`~shapeplan.loop.delay.DelayLine`, a transport delay the controller does not
know about); until the first arrives they hold the input the robot starts with. The applied input
switches at the arrival times exactly, on both engines: a period cut by a switch is integrated as
two Runge–Kutta steps, each with its input held (on MuJoCo, the one MuJoCo step the switch falls
in is split in two), so a delay need not be a multiple of any step.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from ..errors import InputError
from ..formatting import quantity
from ..model.system import System, require_system
from ..planning.shape_plan import ShapePlan, require_plan
from ..validation import PLANE_AXES, input_delay, positive_number, simulation_steps, validate_pushes, \
    validate_simulation_inputs
from .control import BalancingController, TrackingController
from .controller import Controller
from .delay import DelayLine
from .plant import Plant
from .rollout import TRACKING_TOLERANCE_M, Rollout, fallen, verdict

__all__ = ["Push", "simulate", "check_engine", "STARTS", "ENGINES"]

STARTS = ("planned", "rest")
#: The plants ``simulate`` runs on: the System's own dynamics, or MuJoCo's compile of its URDF.
ENGINES = ("pinocchio", "mujoco")
#: The error below which the output counts as settled [m].
SETTLE_TOLERANCE = 0.01


@dataclass(frozen=True)
class Push:
    """A horizontal impulse ``impulse`` (p,) [N s] on the body at ``time`` [s] of the plan's clock.

    The motion runs on [0, duration]; an exact plan's pre-actuation is at negative times.
    """

    time: float
    impulse: tuple[float, ...]


def _run(plant: Plant, controller: Controller, q: np.ndarray, dq: np.ndarray, draws: np.ndarray | None,
         fall_lean: float, pending: list, t0: float, steps: int, line: DelayLine):
    """Simulate from (q, q̇) (n,) each until the last period or a fall, the controller stepped every period.

    Each command goes through ``line`` to the actuators; a period its switch cuts is two
    Runge–Kutta steps, one per held input (:meth:`~shapeplan.loop.delay.DelayLine.schedule`).
    Returns the records (k + 1, 2n + 2m) of ``(q, q̇, τ applied from t_k on, τ the controller asked
    for before saturation)``, the last period index k, and how it ended (``None``, ``"lean"`` or
    ``"non-finite"``).
    """
    dt = controller.control_period
    rk = plant.stepper(dt)
    state, step, tau_map = rk.state, rk.step, plant.tau_map.dot
    runs = line.schedule(1, dt)
    split = [plant.stepper(length) for _, length, _ in runs] if len(runs) > 1 else None
    push = line.push
    P, nv, n, nx, m = plant.sim_P, plant.nv, plant.n, plant.system.n_x, plant.F.shape[1]
    # x = (q, q̇) of the plant's state (u, v): blockdiag(P⁺, P⁺) (u, v) − (P⁺ u0, 0)
    to_x = np.zeros((2 * n, 2 * nv))
    to_x[:n, :nv] = to_x[n:, nv:] = plant.sim_P_inv
    to_x, x_offset = to_x.dot, np.concatenate([plant.sim_P_inv @ plant.sim_u0, np.zeros(n)])
    law = controller.step_state
    X = np.empty((steps + 1, 2 * n + 2 * m))
    tau_full = np.empty(nv)
    state[:nv] = P @ q + plant.sim_u0
    state[nv:] = P @ dq
    fell, k = None, 0
    for k in range(steps + 1):
        x = X[k, : 2 * n]
        to_x(state, out=x)
        x -= x_offset
        fell = fallen(x, nx, fall_lean)
        if fell is not None or k == steps:
            break
        t = t0 + k * dt
        while pending and pending[0].time <= t:  # the record keeps the state before the push
            dq = plant.push(x[:n], x[n:], np.asarray(pending.pop(0).impulse, float))
            state[nv:] = P @ dq
            x = to_x(state) - x_offset
        held, arriving = push(law(t, x if draws is None else x + draws[k]))
        X[k, 2 * n + m :] = controller.unsaturated
        if split is None:
            X[k, 2 * n : 2 * n + m] = arriving
            tau_map(arriving, out=tau_full)
            step(tau_full)
            continue
        X[k, 2 * n : 2 * n + m] = held
        before, after = split
        before.state[:] = state
        before.step(tau_map(held))
        after.state[:] = before.state
        after.step(tau_map(arriving))
        state[:] = after.state
    X[k, 2 * n :] = 0.0  # no input at the last record
    return X[: k + 1], k, fell


def simulate(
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
    tolerance: float = TRACKING_TOLERANCE_M,
    engine: str = "pinocchio",
    rolling_friction: float | None = None,
    delay: float = 0.0,
) -> Rollout:
    """Simulate ``plan`` tracked by the balancing and tracking controllers.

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
        controllers: Pre-designed controllers (default: :func:`~shapeplan.loop.control.design_controllers`).
        tolerance: Largest error over the judged window [m] for the run to count as ``tracked``
            (:attr:`Rollout.verdict`).
        engine: The plant: ``"pinocchio"`` (the System's own dynamics, above) or ``"mujoco"``
            (MuJoCo's compile of the robot's URDF, a free body rolling on a floor by contact or a
            cart on its rail: :mod:`shapeplan.loop.mujoco`; ``pip install 'shapeplan[mujoco]'``).
            The MuJoCo rollout's ``extra`` adds what its contact did (:class:`~shapeplan.loop.mujoco.run.MujocoRun`).
        rolling_friction: With ``engine="mujoco"``, the contact's rolling-friction coefficient [m]
            (default: the System's ``rolling_resistance`` when it has one, so that MuJoCo's floor is the
            one the plan anticipated, else :data:`~shapeplan.loop.mujoco.scene.ROLLING_FRICTION_M`;
            0 rolls freely).
        delay: Input delay [s], in [0, :data:`~shapeplan.validation.MAX_DELAY_S`] and shorter than the run:
            the input computed at t_k acts from t_k + delay (module docstring). Until the first command
            arrives the actuators hold the plan's feed-forward at its first time (saturated) with
            ``start="planned"``, and zero (what holds the robot at rest upright) with ``start="rest"``.
            The rollout's ``tau`` is the input applied from each record's time on (the controller's
            command ``delay`` earlier); ``peak_demand`` and ``saturated_s`` are the controller's.

    Raises:
        InputError: A value is unusable, a push lies outside the simulated window or has a
            number of components other than the output's, or the run would exceed
            :data:`~shapeplan.validation.MAX_ROLLOUT_STEPS` (:mod:`shapeplan.validation`);
            ``engine="mujoco"`` without the mujoco package installed (the message says how to install it).
        ModelError: ``engine="mujoco"`` and MuJoCo cannot compile or stand the robot (:mod:`shapeplan.loop.mujoco`).
    """
    require_system(system, "simulate")
    require_plan(plan, "simulate")
    if engine == "mujoco" and rolling_friction is None and system.rolling_resistance:
        rolling_friction = system.rolling_resistance  # the floor the plan anticipated
    contact = check_engine(engine, rolling_friction)
    checked = validate_simulation_inputs(duration=duration, control_period=control_period, noise=noise,
                                         mismatch=mismatch, torque_limit=torque_limit, seed=seed, fall_lean=fall_lean,
                                         max_compensation=max_compensation, start=start, starts=STARTS,
                                         m=system.m if system.differential is None else 2,
                                         delay=delay)
    tolerance = positive_number(tolerance, "tolerance", "[m]")
    if plan.robot != system.name:
        raise InputError(f"the plan is for robot {plan.robot!r}, not {system.name!r}", option="plan")
    errors = checked["mismatch"]
    if system.differential is not None and plan.extra.get("drive") == "differential":
        return _in_plane(system, plan, engine, contact, checked, duration, control_period, pushes, errors, seed,
                         fall_lean, max_compensation, delay, tolerance, start, noise)
    controller = Controller(system, plan, control_period=control_period, torque_limits=checked["torque_limit"],
                            max_compensation=max_compensation, controllers=controllers)
    limit = controller.torque_limits
    n = system.n
    t0 = float(plan.t[0])
    given = duration is not None
    if duration is None:
        duration = 3 * plan.duration if plan.periodic else float(plan.t[-1] - plan.t[0])
    steps = simulation_steps(duration, control_period, duration_given=given)
    delay = input_delay(delay, duration)
    held = np.clip(plan.sample([t0])["tau"][0], -limit, limit) if start == "planned" else np.zeros(system.m)
    line = DelayLine(delay, control_period, held)
    q, dq = _initial_state(system, plan, start)
    draws = _sensor_noise(noise, seed, steps, n)
    pending = validate_pushes(pushes, (t0, t0 + steps * control_period), system.output_axes)
    X, k_last, fell, measures, sim_wall, plant = _on_engine(engine, contact, system, controller, q, dq, draws,
                                                            fall_lean, pending, t0, steps, errors, line)
    T = t0 + control_period * np.arange(k_last + 1)
    Q, DQ, TAU, RAW = np.split(X, [n, 2 * n, 2 * n + system.m], axis=1)
    demand = np.abs(RAW).max(axis=0)
    saturated = (np.abs(RAW) > limit).sum(axis=0)
    YD = plan.sample(T)["y"]
    fell_at, message = _ending(system, plant, fell, T, Q, DQ, TAU, fall_lean)
    rollout = _rollout(system, plan, start, duration, control_period, T, Q, DQ, TAU, YD, fell_at, message,
                       limit, saturated, demand, sim_wall, errors, noise, pushes, tolerance)
    rollout = replace(rollout, delay_s=delay)
    return replace(rollout, extra={**rollout.extra, **measures}) if measures else rollout


def _in_plane(system, plan, engine, contact, checked, duration, control_period, pushes, errors, seed, fall_lean,
              max_compensation, delay, tolerance, start, noise) -> Rollout:
    """:func:`simulate` for a two-wheeler's plan in the plane (:mod:`shapeplan.loop.differential_simulation`)."""
    from .differential_simulation import differential_rollout, simulate_differential

    given = duration is not None
    if duration is None:
        duration = 3 * plan.duration if plan.periodic else float(plan.t[-1] - plan.t[0])
    steps = simulation_steps(duration, control_period, duration_given=given)
    delay = input_delay(delay, duration)
    t0 = float(plan.t[0])
    pending = validate_pushes(pushes, (t0, t0 + steps * control_period), PLANE_AXES)
    limits = checked["torque_limit"]
    if engine == "mujoco":
        from .mujoco.differential import run_differential_on_mujoco

        T, X, TAU, RAW, fell, wall, controller, measures = run_differential_on_mujoco(
            system, plan, start=start, duration=steps * control_period, control_period=control_period,
            limits=limits, noise=noise, pushes=pending, errors=errors, seed=seed, fall_lean=fall_lean,
            max_compensation=max_compensation, delay=delay, contact=contact)
    else:
        T, X, TAU, RAW, fell, wall, controller = simulate_differential(
            system, plan, start=start, duration=steps * control_period, control_period=control_period, limits=limits,
            noise=noise, pushes=pending, errors=errors, seed=seed, fall_lean=fall_lean,
            max_compensation=max_compensation, delay=delay)
        measures = {}
    rollout = differential_rollout(system, plan, controller, T, X, TAU, RAW, fell, wall, start=start,
                                   duration=duration, control_period=control_period, limits=controller.torque_limits,
                                   errors=errors, noise=noise, pushes=pushes, tolerance=tolerance, delay=delay,
                                   fall_lean=fall_lean)
    return replace(rollout, extra={**rollout.extra, **measures, "engine": engine})


def _on_engine(engine: str, contact, system: System, controller: Controller, q, dq, draws, fall_lean: float,
               pending: list, t0: float, steps: int, errors, line: DelayLine) -> tuple:
    """Run the loop on the chosen plant: ``(records, last period, how it ended, the engine's measures, wall [s],
    the Pinocchio plant or None)``."""
    if engine == "mujoco":
        from .mujoco.run import run as run_on_mujoco

        done = run_on_mujoco(system, controller, q, dq, draws, fall_lean, pending, t0, steps, contact=contact,
                             mismatch=errors, line=line)
        return done.records, done.last, done.fell, done.measures, done.wall_s, None
    plant_system = system.perturbed(mass=1 + errors[0], inertia=1 + errors[1], com=1 + errors[2]) if any(errors) \
        else system
    plant = Plant(plant_system)
    wall_start = _time.perf_counter()
    X, k_last, fell = _run(plant, controller, q, dq, draws, fall_lean, pending, t0, steps, line)
    return X, k_last, fell, {}, _time.perf_counter() - wall_start, plant


def check_engine(engine: str, rolling_friction: float | None = None):
    """The floor contact (:class:`~shapeplan.loop.mujoco.scene.FloorContact`) of ``engine="mujoco"``; None otherwise.

    Raises:
        InputError: ``engine`` is not one of :data:`ENGINES`, mujoco is not installed (the message
            says ``pip install 'shapeplan[mujoco]'``), or ``rolling_friction`` is not a number >= 0
            or is given without ``engine="mujoco"``.
    """
    if engine not in ENGINES:
        raise InputError(f"engine must be one of {', '.join(repr(e) for e in ENGINES)}, got {engine!r}",
                         option="engine")
    if engine != "mujoco":
        if rolling_friction is not None:
            raise InputError("rolling_friction is a parameter of MuJoCo's contact: give it with engine='mujoco' "
                             "(--engine mujoco)", option="rolling_friction")
        return None
    from .mujoco import require_mujoco
    from .mujoco.scene import floor_contact

    require_mujoco()
    return floor_contact(rolling_friction)


def _initial_state(system: System, plan: ShapePlan, start: str) -> tuple[np.ndarray, np.ndarray]:
    """(q, q̇) (n,) each: the plan's first state, or at rest upright at the motion's initial position."""
    q, dq = plan.q[0].copy(), plan.dq[0].copy()
    if start == "rest":
        nx = system.n_x
        q[nx:] = 0.0
        q[:nx] = np.linalg.solve(system.C_x, plan.y_desired[0] - system.y0)
        dq[:] = 0.0
    return q, dq


def _sensor_noise(noise: float, seed: int, steps: int, n: int) -> np.ndarray | None:
    """Noise on the measured (q, q̇) of each period, (steps, 2n): one normal (n,) for q then one for q̇ per period."""
    if noise <= 0:
        return None
    draws = np.random.default_rng(seed).standard_normal((steps, 2 * n))
    draws[:, :n] *= noise
    draws[:, n:] *= 10 * noise
    return draws


def _ending(system: System, plant: Plant | None, fell: str | None, T: np.ndarray, Q: np.ndarray, DQ: np.ndarray,
            TAU: np.ndarray, fall_lean: float) -> tuple[float | None, str]:
    """(when it fell, what the run says) from how the run ended (``plant`` None: not the Pinocchio plant)."""
    if fell == "non-finite":
        if T.size > 1 and plant is not None:  # a plant whose inertia stopped being positive definite says so
            plant.acceleration(Q[-2], DQ[-2], TAU[-2])
        return T[-1], f"the state became non-finite at t = {T[-1]:.3f} s"
    if fell == "lean":
        lean = float(np.abs(Q[-1, system.n_x :]).max())
        return T[-1], (f"fell at t = {T[-1]:.3f} s: lean {np.degrees(lean):.1f} deg past the "
                       f"{np.degrees(fall_lean):.1f} deg limit")
    return None, "balanced throughout"


def _rollout(system: System, plan: ShapePlan, start: str, duration: float, control_period: float, T: np.ndarray,
             Q: np.ndarray, DQ: np.ndarray, TAU: np.ndarray, YD: np.ndarray, fell_at: float | None, message: str,
             limit: np.ndarray, saturated: np.ndarray, demand: np.ndarray, sim_wall: float, errors, noise: float,
             pushes: Sequence[Push], tolerance: float = TRACKING_TOLERANCE_M) -> Rollout:
    """The Rollout of a run: its records (one row per period) and what is computed from them.

    The judged window is the last lap of a periodic motion run for at least a lap, else the
    last 20 % of the run; the verdict (:func:`shapeplan.loop.rollout.verdict`) reads its largest error.
    """
    nx = system.n_x
    Y = Q @ system.C.T + system.y0
    err = np.linalg.norm(Y - YD, axis=1)
    balanced = fell_at is None
    lap = plan.duration if plan.periodic else None
    t_end = T[-1]
    a_lap = lap is not None and t_end - T[0] >= lap * (1 - 1e-9)  # a run shorter than a lap has no last lap
    tail = T >= (t_end - lap if a_lap else T[0] + 0.8 * (t_end - T[0]))
    swing = lambda a: float(0.5 * (a.max(axis=0) - a.min(axis=0)).max(initial=0.0))
    lean_amplitude, output_amplitude = swing(Q[tail, nx:]), swing((Y - YD)[tail])
    tail_error = float(err[tail].max())
    if balanced:
        window = f"the {'last lap' if a_lap else 'last 20 %'}"
        if verdict(True, tail_error, tolerance) == "tracked":
            message = (f"tracked: balanced throughout, largest error over {window} {quantity(tail_error, 'm')} "
                       f"(tolerance {quantity(tolerance, 'm')})")
        else:
            message = (f"balanced but not tracking: the largest error over {window} is {quantity(tail_error, 'm')}, "
                       f"more than the {quantity(tolerance, 'm')} tolerance; there the lean swings "
                       f"±{quantity(np.degrees(lean_amplitude), 'deg')} and the output "
                       f"±{quantity(output_amplitude, 'm')}")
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
        tail_max_error_m=tail_error, tail_window_s=[float(T[tail][0]), float(t_end)],
        tail_window="last lap" if a_lap else "last 20 %", method=plan.method, duration_s=float(duration),
        sim_wall_s=float(sim_wall),
        torque_limit=limit.copy(), saturated_s=saturated * control_period, peak_demand=demand,
        extra={"mismatch": list(errors), "noise": noise, "control_period": control_period,
               "output_axes": list(system.output_axes),
               "pushes": [[p.time, list(np.atleast_1d(p.impulse))] for p in pushes]},
        tolerance_m=float(tolerance), tail_lean_amplitude_rad=lean_amplitude, tail_output_amplitude_m=output_amplitude,
    )
