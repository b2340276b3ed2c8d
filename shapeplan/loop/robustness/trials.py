"""One trial of a robustness study and its JSON line.

:func:`run_trial` simulates trial ``i`` of a study: the study's plan of its motion, tracked by the
nominal robot's controllers, on a plant perturbed by what the trial drew (:func:`~.study.draw`).
Its line holds the trial's identity, its draws and what the simulation found (for a two-wheeler
that steers, also its path follower's cross-track and heading errors, :data:`CROSS_TRACK_FIELDS`); a trial that
produced no result has an error line instead (:func:`error_record`), which says whether the
infrastructure, not the robot, lost it (:func:`is_infrastructure`).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Mapping

import numpy as np

from .nominal import nominal, study_plan
from .study import CONTROL_PERIOD_S, Study, TrialInputs, draw, push_window, run_length

__all__ = ["FALL_CAUSES", "ERROR_KINDS", "INFRASTRUCTURE_KINDS", "CROSS_TRACK_FIELDS", "run_trial", "error_record",
           "is_infrastructure"]

#: Why a trial fell: lean past the limit, a non-finite state, or a plant whose inertia matrix broke.
FALL_CAUSES = ("lean", "non-finite", "singular-inertia")
#: Why a trial has no result: its worker died, it ran past the timeout, or it raised.
ERROR_KINDS = ("worker-died", "timeout", "exception")
#: Error kinds that are the infrastructure's, not the robot's: kept out of the success rate, and
#: run again by ``resume``. An ``"exception"`` is the infrastructure's too when it did not come
#: from the trial itself (a result that could not come back from its worker).
INFRASTRUCTURE_KINDS = ("worker-died", "timeout")
#: What a two-wheeler's line adds from its rollout's ``extra``: cross-track RMS and largest [m] over the
#: judged window, largest over the whole run [m], heading RMS over the judged window [rad].
CROSS_TRACK_FIELDS = ("cross_track_max_m", "cross_track_rmse_m", "cross_track_max_run_m", "heading_rmse_rad")


def _in_plane(plan) -> bool:
    """Whether ``plan`` is a two-wheeler's path in the plane (``simulate`` runs it on the constrained plant)."""
    return plan.extra.get("drive") == "differential"


def _impulse(inputs: TrialInputs, mass: float, axes: int) -> tuple[float, ...]:
    """A horizontal impulse [N s] of the drawn size and direction; planar robots keep the cosine's sign.

    ``axes``: 1 for a robot moving along a line, 2 for one moving in the plane (a two-wheeler that
    steers included: its impulse is world (x, y), any direction).
    """
    magnitude = inputs.push_per_kg * mass
    if axes == 1:
        return (magnitude if np.cos(inputs.push_angle) >= 0 else -magnitude,)
    return (magnitude * np.cos(inputs.push_angle), magnitude * np.sin(inputs.push_angle))


def _trial_setup(study: Study, index: int) -> tuple[TrialInputs, object, float, float | None, tuple[float, ...] | None]:
    """(inputs, plan, run length [s], push time [s] or None, impulse [N s] or None) of trial ``index``."""
    robot = nominal(study.source)
    p = study_plan(study, index)
    inputs = draw(study, index)
    run = run_length(p, study.duration, study.laps)
    if study.push_max == 0:
        return inputs, p, run, None, None
    lo, hi = push_window(p, run)
    impulse = _impulse(inputs, robot.mass, 2 if _in_plane(p) else len(robot.system.output_axes))
    return inputs, p, run, lo + inputs.push_fraction * (hi - lo), impulse


def _finite(x) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def _record(study: Study, index: int, inputs: TrialInputs, push_time, impulse, **result) -> dict:
    """One JSON line: the trial's identity and what it drew, then ``result``."""
    if any(field in result for field in CROSS_TRACK_FIELDS):
        result = {"cross_track_tolerance_m": study.cross_track_tolerance, **result}
    return {
        "id": index, "robot": study.robot, "motion": study.motion(index), "method": study.method, "seed": study.seed,
        "tolerance_m": study.tolerance, "delay_s": study.delay, "laps": study.laps,
        "inputs": {"mismatch": list(inputs.mismatch), "noise": inputs.noise, "noise_seed": inputs.noise_seed,
                   "push_per_kg": inputs.push_per_kg, "push_time_s": push_time,
                   "impulse": None if impulse is None else [float(v) for v in impulse]},
        **result,
    }


_NO_RESULT = {"balanced": None, "success": False, "tail_max_error_m": None, "max_error_m": None, "rmse_m": None,
              "final_error_m": None, "max_shape_rad": None, "fall": None}


def error_record(study: Study, index: int, kind: str, message: str, wall_s: float,
                 infrastructure: bool | None = None) -> dict:
    """The line of a trial that produced no result: ``kind`` from :data:`ERROR_KINDS`.

    ``infrastructure``: whether the infrastructure, not the robot, lost the result (default: the
    kind is one of :data:`INFRASTRUCTURE_KINDS`); such a line is kept out of the success rate and
    run again by ``resume``.
    """
    inputs, p, _, push_time, impulse = _trial_setup(study, index)
    infrastructure = kind in INFRASTRUCTURE_KINDS if infrastructure is None else bool(infrastructure)
    planar = dict.fromkeys(CROSS_TRACK_FIELDS) if _in_plane(p) else {}
    return _record(study, index, inputs, push_time, impulse, **_NO_RESULT, **planar, message=message,
                   error={"kind": kind, "message": message}, infrastructure=infrastructure, wall_s=wall_s)


def is_infrastructure(record: Mapping) -> bool:
    """Whether a trial line has no result because of the infrastructure (lines of older files: by their kind)."""
    if "infrastructure" in record:
        return bool(record["infrastructure"])
    return bool(record.get("error")) and record["error"].get("kind") in INFRASTRUCTURE_KINDS


def run_trial(study: Study, index: int, inject: Mapping[int, str] | None = None) -> dict:
    """Run trial ``index`` of ``study`` and return its JSON line (a dict).

    The line holds ``id``, ``robot``, ``motion``, ``seed``, ``tolerance_m``, ``delay_s`` (the study's input
    delay [s]), ``laps`` (of a periodic motion, without ``duration``), ``inputs`` (the drawn ``mismatch``,
    ``noise`` [rad or m], ``noise_seed``, ``push_per_kg`` [m/s], ``push_time_s`` [s] and ``impulse``
    [N s], both None without a push), ``balanced``, ``success``, the output errors
    ``tail_max_error_m``, ``max_error_m``, ``rmse_m``, ``final_error_m`` [m], ``max_shape_rad``,
    ``fall`` (None, or ``{"cause": one of FALL_CAUSES, "t_s": time [s] or None}``), for a two-wheeler
    that steers ``cross_track_tolerance_m`` (the study's threshold [m]) and :data:`CROSS_TRACK_FIELDS`
    (None where the run has none), ``message``,
    ``error`` (None here; see :func:`error_record`) and ``wall_s`` (the trial's wall time [s],
    planning included when this process had not planned the motion yet). An exception other
    than a fall becomes an ``"exception"`` error line, so one trial cannot stop a study.

    Args:
        inject: Faults to inject, for testing the engines: ``{index: "exit"}`` ends the worker
            process (``os._exit``) in that trial, ``{index: "hang"}`` makes it sleep forever.
    """
    start = time.perf_counter()
    fault = (inject or {}).get(index)
    if fault == "exit":
        os._exit(70)
    if fault == "hang":
        while True:
            time.sleep(60)
    try:
        return _simulate_trial(study, index, start)
    except Exception as exc:  # one broken trial is recorded, the study goes on
        return error_record(study, index, "exception", f"{type(exc).__name__}: {exc}", time.perf_counter() - start)


def _simulate_trial(study: Study, index: int, start: float) -> dict:
    from ..simulation import Push, simulate

    robot = nominal(study.source)
    inputs, p, run, push_time, impulse = _trial_setup(study, index)
    pushes = [] if impulse is None else [Push(push_time, impulse)]
    try:
        r = simulate(robot.system, p, duration=run, control_period=CONTROL_PERIOD_S, noise=inputs.noise,
                     pushes=pushes, mismatch=inputs.mismatch, seed=inputs.noise_seed, controllers=robot.controllers,
                     tolerance=study.tolerance, delay=study.delay)
    except np.linalg.LinAlgError as exc:  # the perturbed plant's own check: a fall, not a bug
        message = f"simulation stopped: {exc}"
        planar = dict.fromkeys(CROSS_TRACK_FIELDS) if _in_plane(p) else {}
        return _record(study, index, inputs, push_time, impulse, **{**_NO_RESULT, "balanced": False}, **planar,
                       fall={"cause": "singular-inertia", "t_s": None}, message=message, error=None,
                       infrastructure=False, wall_s=time.perf_counter() - start)
    fall = None
    if not r.balanced:
        finite = bool(np.all(np.isfinite(r.q[-1])) and np.all(np.isfinite(r.dq[-1])))
        fall = {"cause": "lean" if finite else "non-finite", "t_s": _finite(r.fell_at)}
    tail = _finite(r.tail_max_error_m)
    planar = {f: _finite(r.extra.get(f)) for f in CROSS_TRACK_FIELDS} if _in_plane(p) else {}
    return _record(study, index, inputs, push_time, impulse, balanced=bool(r.balanced), verdict=r.verdict,
                   success=r.tracked,
                   tail_max_error_m=tail, max_error_m=_finite(r.max_error_m), rmse_m=_finite(r.rmse_m),
                   final_error_m=_finite(r.final_error_m), max_shape_rad=_finite(r.max_shape_rad), fall=fall,
                   **planar, message=r.message, error=None, infrastructure=False, wall_s=time.perf_counter() - start)
