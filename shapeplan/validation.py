"""Validation of the numbers a caller gives: time grids, durations, periods, impulses, parameters.

The one home for these checks, used by :func:`shapeplan.plan`, :func:`shapeplan.simulate`
and the command line alike. Every refusal is an :class:`~shapeplan.errors.InputError`
whose ``option`` names the parameter (``"dt"``, ``"control_period"``, ...) and whose
message says what was given and what to do.

Work that would take too long or too much memory is refused before it starts. The limits
come from measurements on a 2-core machine (ballbot, the heaviest bundled robot):

* planning costs about :data:`PLAN_SECONDS_PER_SAMPLE` per sample of the motion (the exact
  planner's pre- and post-actuation included; 257 606 grid samples, dt = 1e-4 s on the
  10 s line, took 3.9 s and 380 MB);
* a closed-loop step costs about :data:`ROLLOUT_SECONDS_PER_STEP` (24–29 µs measured for the
  bundled robots by ``benchmarks/sim_speed.py`` on an idle machine, about twice that under load).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from numbers import Integral, Real

import numpy as np

from .errors import InputError

__all__ = [
    "MAX_PLAN_SAMPLES",
    "MAX_ROLLOUT_STEPS",
    "PLAN_SECONDS_PER_SAMPLE",
    "ROLLOUT_SECONDS_PER_STEP",
    "MIN_SAMPLES_PER_MOTION",
    "MAX_IMPULSE",
    "MAX_MAGNITUDE",
    "MAX_NOISE",
    "positive_number",
    "validate_plan_inputs",
    "validate_simulation_inputs",
    "validate_pushes",
    "simulation_steps",
    "torque_limits",
    "MAX_DELAY_S",
    "input_delay",
]

#: Most samples of the motion ``duration / dt`` a plan may have (about 4 s of planning).
MAX_PLAN_SAMPLES = 100_000
#: Most control periods a rollout may have (10 simulated minutes at 2 ms; about 15 s of simulation).
MAX_ROLLOUT_STEPS = 300_000
#: Measured planning cost per sample of the motion [s] (exact planner, ballbot, worst case).
PLAN_SECONDS_PER_SAMPLE = 4e-5
#: Measured cost of one closed-loop control period [s] (ballbot, machine under load).
ROLLOUT_SECONDS_PER_STEP = 5e-5
#: Fewest samples a motion (or one period of a periodic motion) may be resolved with.
MIN_SAMPLES_PER_MOTION = 8
#: Largest relative model error accepted by ``mismatch`` (the plant 11 times the model).
MAX_MISMATCH = 10.0
#: Largest magnitude of a motion parameter (a length [m], rate [rad/s] or time [s]): far beyond any
#: ground motion, and far below where squares and products of them overflow to inf.
MAX_MAGNITUDE = 1e12
#: Largest sensor-noise standard deviation [rad or m]: beyond it the state estimate means nothing.
MAX_NOISE = 1.0
#: Largest push impulse [N s] (a 100 kg robot kicked to 100 m/s).
MAX_IMPULSE = 1e4
#: Longest input delay [s]: a balancing robot left a second without new input has fallen long
#: before (its lean doubles in a fraction of a second), so a longer delay tests nothing.
MAX_DELAY_S = 1.0


def _number(value, option: str, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (Real, np.number)):
        raise InputError(f"{option} must be {what}, got {value!r}", option=option)
    return float(value)


def positive_number(value, option: str, unit: str) -> float:
    """``value`` as a float if it is finite and positive, else an InputError naming ``option``."""
    x = _number(value, option, f"a positive number in {unit}")
    if not (math.isfinite(x) and x > 0.0):
        raise InputError(f"{option} must be a positive finite number in {unit}, got {value!r}", option=option)
    return x


def _choice(value, option: str, choices: Sequence[str]) -> str:
    if value not in choices:
        raise InputError(f"{option} must be one of {', '.join(choices)}; got {value!r}", option=option)
    return value


def _seconds(estimate: float) -> str:
    return f"{estimate:.2g} s" if estimate < 120 else f"{estimate / 60:.3g} min" if estimate < 7200 else \
        f"{estimate / 3600:.3g} h"


def validate_plan_inputs(trajectory, dt) -> float:
    """Check the trajectory and sample period of :func:`shapeplan.plan` before any work; returns ``dt`` as a float.

    (The method and its options are the planner registry's to check: :mod:`shapeplan.planners`.)

    Args:
        trajectory: The desired motion (a :class:`~shapeplan.planning.trajectories.trajectory.Trajectory`).
        dt: Output sample period [s].

    Raises:
        InputError: ``dt`` is not a positive number, resolves the motion (or one period of
            it) with fewer than :data:`MIN_SAMPLES_PER_MOTION` samples, or asks for more
            than :data:`MAX_PLAN_SAMPLES` samples.
    """
    dt = positive_number(dt, "dt", "[s]")
    if not hasattr(trajectory, "duration") or not hasattr(trajectory, "period"):
        raise InputError(f"trajectory must be a shapeplan.planning.trajectories.Trajectory (e.g. paper_motion('line') or "
                         f"NonicSpline(points)), got {type(trajectory).__name__}", option="trajectory")
    duration = float(trajectory.duration)
    if dt > duration / MIN_SAMPLES_PER_MOTION:
        raise InputError(f"dt = {dt:g} s is too coarse for a {duration:g} s motion: use dt <= "
                         f"{duration / MIN_SAMPLES_PER_MOTION:.3g} s (at least {MIN_SAMPLES_PER_MOTION} samples)",
                         option="dt")
    period = trajectory.period
    if period is not None and dt > period / MIN_SAMPLES_PER_MOTION:
        raise InputError(f"dt = {dt:g} s is too coarse for the motion's {period:.3g} s period: use dt <= "
                         f"{period / MIN_SAMPLES_PER_MOTION:.3g} s, or a slower motion", option="dt")
    _refuse_large(f"dt = {dt:g} s over the {duration:g} s motion", duration / dt, MAX_PLAN_SAMPLES, "samples",
                  PLAN_SECONDS_PER_SAMPLE, "planning", f"use dt >= {duration / MAX_PLAN_SAMPLES:.2g} s or a shorter motion",
                  "dt")
    return dt


def _refuse_large(what: str, count: float, limit: int, unit: str, seconds_each: float, work: str, advice: str,
                  option: str) -> None:
    """An InputError with the estimate when ``count`` items of work exceed ``limit``."""
    if count > limit:
        raise InputError(f"{what} is {count:,.0f} {unit} (about {_seconds(count * seconds_each)} of {work}); "
                         f"the limit is {limit:,} {unit}: {advice}", option=option)


#: ``simulate``'s default control period [s].
DEFAULT_CONTROL_PERIOD = 0.002


def simulation_steps(duration: float, control_period: float, *, duration_given: bool = True) -> int:
    """Control periods in ``duration`` [s]; refuses more than :data:`MAX_ROLLOUT_STEPS` (InputError).

    The error names the value the caller gave wrongly: ``duration`` when it was given with the
    default control period, ``control_period`` when it was given (or the duration was the
    default one).
    """
    steps = duration / control_period
    period_given = control_period != DEFAULT_CONTROL_PERIOD
    blame = "duration" if duration_given and not period_given else "control_period"
    advice = "shorten the duration" if blame == "duration" else "lengthen the control period (a few milliseconds)"
    _refuse_large(f"duration {duration:g} s at control_period {control_period:g} s", steps, MAX_ROLLOUT_STEPS,
                  "steps", ROLLOUT_SECONDS_PER_STEP, "simulation", advice, blame)
    if steps < 1:
        if blame == "duration":
            raise InputError(f"duration {duration:g} s is shorter than one control period ({control_period:g} s): "
                             "simulate at least a few periods", option="duration")
        raise InputError(f"control_period {control_period:g} s is longer than the {duration:g} s simulated: "
                         "use a period of a few milliseconds", option="control_period")
    return int(round(steps))


def input_delay(delay, duration: float | None = None) -> float:
    """The input delay [s] (:mod:`shapeplan.loop.delay`) as a float in ``[0, MAX_DELAY_S]``, shorter than ``duration``.

    Args:
        delay: Time [s] from a command's computation to the actuators.
        duration: Simulated time [s], or None when it is not known yet.

    Raises:
        InputError: ``delay`` is not a finite number >= 0, is longer than :data:`MAX_DELAY_S`, or
            is not shorter than ``duration`` (no command would reach the robot); ``option="delay"``.
    """
    x = _number(delay, "delay", "a time in [s] (e.g. 0.005 for 5 ms)")
    if not (math.isfinite(x) and x >= 0):
        raise InputError(f"delay must be a finite time >= 0 [s] (e.g. 0.005 for 5 ms), got {delay!r}", option="delay")
    if x > MAX_DELAY_S:
        raise InputError(f"delay = {x:g} s is longer than {MAX_DELAY_S:g} s: a balancing robot without new input for "
                         "that long has fallen; give an actuator's delay of a few milliseconds, e.g. 0.005",
                         option="delay")
    if duration is not None and x > 0 and x >= duration:
        raise InputError(f"delay = {x:g} s is not shorter than the {duration:g} s simulated: no command would reach "
                         "the actuators; give a shorter delay (e.g. 0.005) or simulate longer", option="delay")
    return x + 0.0  # -0.0 is 0.0


def _mismatch(mismatch) -> tuple[float, float, float]:
    errors = (mismatch,) * 3 if np.ndim(mismatch) == 0 else tuple(np.ravel(np.asarray(mismatch, dtype=object)))
    ok = len(errors) == 3 and all(
        not isinstance(e, bool) and isinstance(e, (Real, np.number)) and math.isfinite(e) and -1 < e <= MAX_MISMATCH
        for e in errors)
    if not ok:
        raise InputError(f"mismatch must be a relative error in (-1, {MAX_MISMATCH:g}], or a (mass, inertia, com) "
                         f"triple of them, e.g. 0.2; got {mismatch!r}", option="mismatch")
    return tuple(float(e) for e in errors)


def torque_limits(torque_limit, m: int | None, option: str = "torque_limit"):
    """A saturation of each input [N·m or N]: None, or a positive number or ``m`` numbers, as an (m,) array."""
    if torque_limit is None:
        return None
    try:
        limit = np.asarray(torque_limit, dtype=float)
    except (TypeError, ValueError):
        limit = np.array([np.nan])
    if np.isnan(limit).any() or (limit <= 0).any() or limit.ndim > 1 or (
            m is not None and limit.ndim == 1 and limit.size != m):
        size = "a number" if m in (None, 1) else f"a number or {m} numbers"
        raise InputError(f"{option} must be {size}, each positive [N·m or N] (inf: no limit), or None for the "
                         f"URDF's effort limits; got {torque_limit!r}", option=option)
    return limit if m is None else np.broadcast_to(limit, (m,))


def validate_simulation_inputs(*, duration=None, control_period=0.002, noise=0.0, mismatch=0.0, torque_limit=None,
                               seed=0, fall_lean=0.5, max_compensation=0.15, start="planned",
                               starts: Sequence[str] = ("planned", "rest"), m: int | None = None, delay=0.0) -> dict:
    """Check the numeric arguments of :func:`shapeplan.simulate` (those that need no plan).

    Args:
        duration: Simulated time [s], or None for the default.
        control_period: Controller period [s].
        noise: Sensor noise standard deviation [rad or m], >= 0.
        mismatch: Relative model error, a number or a (mass, inertia, com) triple, each in (-1, 10].
        torque_limit: Positive saturation [N·m or N], scalar or (m,), or None.
        seed: Seed of the sensor noise, a non-negative integer.
        fall_lean: Lean past which the robot has fallen [rad], in (0, π].
        max_compensation: Limit on the tracking loop's lean compensation [rad], > 0.
        start, starts: The start asked for, and the valid ones.
        m: Number of inputs (checks the length of a vector ``torque_limit``), or None.
        delay: Input delay [s] (:func:`input_delay`; against ``duration`` when it is given).

    Returns:
        The values normalised: ``duration`` (float or None), ``control_period``, ``noise``,
        ``mismatch`` (a triple), ``torque_limit`` ((m,) array or None), ``seed`` (int),
        ``fall_lean``, ``max_compensation``, ``delay``.

    Raises:
        InputError: A value is not usable; ``option`` names it.
    """
    _choice(start, "start", starts)
    control_period = positive_number(control_period, "control_period", "[s]")
    if duration is not None:
        duration = positive_number(duration, "duration", "[s]")
        simulation_steps(duration, control_period)
    noise = _number(noise, "noise", "a standard deviation in [rad or m]")
    if not (math.isfinite(noise) and noise >= 0):
        raise InputError(f"noise must be a non-negative finite standard deviation [rad or m], got {noise!r}",
                         option="noise")
    if noise > MAX_NOISE:
        raise InputError(f"noise = {noise:g} is a standard deviation of more than {MAX_NOISE:g} rad or m on every "
                         "sensor: no estimate is left to balance on; give a sensor's noise, e.g. 1e-3", option="noise")
    if isinstance(seed, bool) or not isinstance(seed, (Integral, np.integer)) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}", option="seed")
    fall_lean = positive_number(fall_lean, "fall_lean", "[rad]")
    if fall_lean > math.pi:
        raise InputError(f"fall_lean must be at most π rad, got {fall_lean!r}", option="fall_lean")
    return {
        "duration": duration, "control_period": control_period, "noise": noise, "mismatch": _mismatch(mismatch),
        "torque_limit": torque_limits(torque_limit, m), "seed": int(seed), "fall_lean": fall_lean,
        "max_compensation": positive_number(max_compensation, "max_compensation", "[rad]"),
        "delay": input_delay(delay, duration),
    }


#: The axes of a push on a robot that moves in the plane (a two-wheeler that steers): world x and y.
PLANE_AXES = ("x", "y")


def validate_pushes(pushes, window: tuple[float, float], axes: Sequence[str]) -> list:
    """Check pushes against the simulated window and the robot's output axes; returns them sorted by time.

    Args:
        pushes: :class:`~shapeplan.loop.simulation.Push` values (``time`` [s], ``impulse`` [N s]).
        window: First and last simulated time [s] on the plan's clock.
        axes: The output axes the impulse components act along, e.g. ``("x", "y")`` or ``("y",)``.

    Raises:
        InputError: A push is not finite, lies outside ``window``, or has a number of impulse
            components other than ``len(axes)`` (``option="pushes"``).
    """
    t0, t1 = window
    checked = []
    if isinstance(pushes, (str, bytes)) or not isinstance(pushes, Iterable):
        raise InputError(f"pushes must be a list of Push(time [s], impulse [N s]), got {pushes!r}", option="pushes")
    for k, push in enumerate(pushes):
        if not (hasattr(push, "time") and hasattr(push, "impulse")):
            raise InputError(f"pushes[{k}] = {push!r} is not a Push: give shapeplan.loop.simulation.Push(time [s], "
                             "impulse [N s]), e.g. Push(3.0, (0.5,)) for a planar robot", option="pushes")
        time = _number(push.time, "pushes", "a Push(time [s], impulse [N s])")
        try:
            impulse = np.atleast_1d(np.asarray(push.impulse, dtype=float))
        except (TypeError, ValueError):
            impulse = np.array([np.nan])
        if not (math.isfinite(time) and np.isfinite(impulse).all()) or impulse.ndim != 1:
            raise InputError(f"push {k} (t = {time:g} s, impulse {push.impulse!r}): time and impulse must be finite "
                             "numbers [s], [N s]", option="pushes")
        if np.abs(impulse).max(initial=0.0) > MAX_IMPULSE:
            raise InputError(f"push {k} at t = {time:g} s: an impulse of {np.abs(impulse).max():g} N s is beyond "
                             f"{MAX_IMPULSE:g} N s, the range a balancing robot's model is meant for", option="pushes")
        if impulse.size != len(axes):
            raise InputError(
                f"push {k} at t = {time:g} s has {impulse.size} impulse component(s) but the robot's output moves "
                f"along {len(axes)} {'axis' if len(axes) == 1 else 'axes'} ({', '.join(axes)}): give "
                f"{len(axes)} component{'s' if len(axes) != 1 else ''} [N s]", option="pushes")
        if not (t0 <= time <= t1):
            raise InputError(f"push {k} at t = {time:g} s lies outside the simulated window [{t0:.4g}, {t1:.4g}] s: "
                             "it would never happen; push within the window or simulate longer", option="pushes")
        checked.append(push)
    return sorted(checked, key=lambda p: p.time)
