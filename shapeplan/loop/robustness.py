"""Monte Carlo robustness studies: a robot's closed loop under drawn model error, noise and pushes.

A study (:class:`Study`) is ``trials`` independent trials of one robot. Trial ``i`` runs the
paper motion ``motions[i % len(motions)]``; it plans the motion on the nominal model (once per
motion in each worker process, then reused), and simulates it with
:func:`~shapeplan.loop.simulation.simulate` on a plant that differs from what the controllers believe,
with three disturbances drawn at once from the trial's own seed:

- **model error**: three independent relative errors, uniform in ``[-mismatch, mismatch]``, on the
  plant's masses, rotational inertias and COM offsets (``simulate(..., mismatch=(mass, inertia, com))``);
- **sensor noise**: standard deviation uniform in ``[0, noise]`` [rad or m] on every measured
  coordinate (velocities get 10x, ``simulate``'s convention);
- **one push**: a horizontal impulse at the body's centre of mass, magnitude uniform in
  ``[PUSH_MIN_FRACTION * push_max, push_max]`` [m/s] x the robot's total mass [N s], direction
  uniform in the ground plane (a random sign for planar robots), at a time uniform in the push
  window (:func:`push_window`): inside the motion and at least :data:`PUSH_RECOVERY_S` before the
  window that ``tail_max_error_m`` measures, so that window judges the recovery.

Periodic motions run :data:`LAPS` laps (``tail_max_error_m`` is then the last lap); the others run
the whole plan with pre- and post-actuation. A trial succeeds when the robot stays balanced and
``tail_max_error_m`` <= the study's tolerance (:data:`SUCCESS_ERROR_M` unless given): the verdict
"tracked" of :func:`shapeplan.loop.rollout.verdict`, as ``simulate`` gives it. These are the definitions of
``benchmarks/robustness.py``, so its numbers and a study's are comparable.

Trial ``i`` of seed ``S`` draws from ``numpy.random.SeedSequence(S, spawn_key=(i,))`` (the ``i``-th
child of ``SeedSequence(S).spawn``): it is the same trial whatever the number of trials, the worker
count or the engine. Each finished trial is one JSON line (:func:`run_trial`), appended and flushed
as it completes, so an interrupted study loses only the trials in flight and ``resume`` continues it.

Two engines run the trials: worker processes on this machine (the default, one
:class:`concurrent.futures.ProcessPoolExecutor` of one process per worker, so that a worker that
dies or hangs costs only its own trial), or an existing Dask cluster (``scheduler="tcp://HOST:PORT"``;
``pip install 'shapeplan[dask]'``; its workers must be able to import shapeplan and read the robot).
A worker that dies, or a trial still running after ``trial_timeout``, becomes an error line and the
study goes on.

    >>> from shapeplan.loop.robustness import Study, run_study, summarize
    >>> records = run_study(Study("ballbot", trials=200, seed=0), "ballbot.jsonl")  # doctest: +SKIP
    >>> summarize(records)["success_rate"]  # doctest: +SKIP
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import sys
import time
from collections import Counter, deque
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from numbers import Integral, Real
from pathlib import Path

import numpy as np

from ..errors import InfrastructureError, InputError, ShapeplanError
from ..planning.shape_plan import saved_motion
from ..planning.trajectories import DEFAULT_MOTIONS
from .rollout import TRACKING_TOLERANCE_M

__all__ = [
    "MOTIONS",
    "MISMATCH",
    "NOISE_MAX",
    "PUSH_MAX",
    "PUSH_MIN_FRACTION",
    "PUSH_RECOVERY_S",
    "LAPS",
    "SUCCESS_ERROR_M",
    "TRIAL_TIMEOUT_S",
    "CONTROL_PERIOD_S",
    "MAX_TRIALS",
    "MAX_WORKERS",
    "MAX_TRIAL_TIMEOUT_S",
    "FALL_CAUSES",
    "ERROR_KINDS",
    "INFRASTRUCTURE_KINDS",
    "NO_WORKER_S",
    "is_infrastructure",
    "Study",
    "TrialInputs",
    "Nominal",
    "RobotSource",
    "loaded",
    "nominal",
    "study_plan",
    "nominal_plan",
    "prepare",
    "error_record",
    "draw",
    "trial_rng",
    "run_length",
    "push_window",
    "run_trial",
    "run_study",
    "read_records",
    "summarize",
    "summary_lines",
    "plot_study",
    "usable_cores",
    "ProgressBar",
]

#: The paper motions a study may run (the default: all of them, in turn).
MOTIONS = DEFAULT_MOTIONS
#: Default relative model error: each of (mass, inertia, COM) uniform in [-MISMATCH, MISMATCH].
MISMATCH = 0.2
#: Default largest sensor-noise standard deviation [rad or m].
NOISE_MAX = 1e-3
#: Default largest push per kilogram of the robot's total mass [m/s] (impulse = this x mass [N s]).
PUSH_MAX = 0.05
#: Pushes are drawn from [PUSH_MIN_FRACTION * push_max, push_max]: a real disturbance, never a nudge.
PUSH_MIN_FRACTION = 0.4
#: Pushes land at least this long before the judged window starts [s] (less in runs too short for it).
PUSH_RECOVERY_S = 5.0
#: Laps simulated for periodic motions.
LAPS = 2
#: A trial succeeds when it tracked (:func:`shapeplan.loop.rollout.verdict`): balanced, and ``tail_max_error_m``
#: at most this [m] (the default tolerance; ``Study.tolerance``), the same number as ``simulate``'s.
SUCCESS_ERROR_M = TRACKING_TOLERANCE_M
#: Control period of every trial [s] (``simulate``'s default).
CONTROL_PERIOD_S = 0.002
#: Default per-trial timeout [s]: far beyond the longest default trial (ballbot figure-8, about 20 s).
TRIAL_TIMEOUT_S = 600.0
#: Why a trial fell: lean past the limit, a non-finite state, or a plant whose inertia matrix broke.
FALL_CAUSES = ("lean", "non-finite", "singular-inertia")
#: Why a trial has no result: its worker died, it ran past the timeout, or it raised.
ERROR_KINDS = ("worker-died", "timeout", "exception")
#: Error kinds that are the infrastructure's, not the robot's: kept out of the success rate, and
#: run again by ``resume``. An ``"exception"`` is the infrastructure's too when it did not come
#: from the trial itself (a result that could not come back from its worker).
INFRASTRUCTURE_KINDS = ("worker-died", "timeout")
#: Seconds a Dask cluster may be without any worker (or its scheduler without an answer) before the
#: study stops, keeping what it finished.
NO_WORKER_S = 10.0
#: Longest wait between two looks at a Dask cluster's workers [s].
POLL_S = 1.0
#: Most trials in one study (about 11 days of ballbot trials on 2 cores).
MAX_TRIALS = 1_000_000
#: Most worker processes on this machine.
MAX_WORKERS = 256
#: Longest per-trial timeout accepted [s] (a week).
MAX_TRIAL_TIMEOUT_S = 604800.0
#: Time a new worker process may take to start, load the robot and plan, beyond the trial timeout [s].
WARM_UP_S = 60.0
#: Seconds to wait for the restart of a Dask worker stuck in a hung trial (the study goes on after them).
RESTART_TIMEOUT_S = 10.0
#: Seconds to wait for a Dask scheduler to answer, and for its first worker.
CONNECT_TIMEOUT_S = 10.0

_SCHEDULER = re.compile(r"^(tcp|tls)://[^\s/:]+:\d{1,5}$")


def _integer(value, option: str, least: int, most: int | None = None, advice: str = "") -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or value < least:
        raise InputError(f"{option} must be an integer >= {least}, got {value!r}", option=option)
    if most is not None and value > most:
        raise InputError(f"{option} must be at most {most:,}, got {value:,}{advice}", option=option)
    return int(value)


def _fraction(value, option: str, upper: float, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not (math.isfinite(value) and 0 <= value <= upper):
        raise InputError(f"{option} must be {what} in [0, {upper:g}], got {value!r}", option=option)
    return float(value) + 0.0  # -0.0 is 0.0


@dataclass(frozen=True)
class Study:
    """What a robustness study runs; every field is checked when it is made.

    Attributes:
        robot: A bundled robot name, ``erd:NAME`` or a URDF path (as :func:`shapeplan.load` takes).
        trials: Number of trials (1 to :data:`MAX_TRIALS`); trial ``i`` runs ``motions[i % len(motions)]``.
        seed: Seed of every draw (an integer >= 0).
        motions: Paper motions, from :data:`MOTIONS` (default all).
        mismatch: Largest relative model error, in [0, 0.9] (each error uniform in [-mismatch, mismatch]).
        noise: Largest sensor-noise standard deviation [rad or m], in [0, 0.1].
        push_max: Largest push per kilogram of total mass [m/s], in [0, 10]; 0 means no push.
        duration: Simulated time of every trial [s], or None for :data:`LAPS` laps of a periodic
            motion and the whole plan otherwise.

    Raises:
        InputError: A field is out of range; ``option`` names the field.
    """

    robot: str
    trials: int
    seed: int = 0
    motions: tuple[str, ...] = MOTIONS
    mismatch: float = MISMATCH
    noise: float = NOISE_MAX
    push_max: float = PUSH_MAX
    duration: float | None = None
    method: str = "exact"
    actuated: tuple[str, ...] | None = None
    spec: str | None = None
    lock: tuple[tuple[str, float], ...] = ()
    plan: str | None = None
    tolerance: float = SUCCESS_ERROR_M

    def __post_init__(self):
        if not isinstance(self.robot, (str, os.PathLike)) or not str(self.robot):
            raise InputError(f"robot must be a robot name or URDF path, got {self.robot!r}", option="robot")
        _integer(self.trials, "trials", 1, MAX_TRIALS, ": split the study into several seeds")
        _integer(self.seed, "seed", 0)
        from ..planners import get_planner

        get_planner(self.method)  # a registered planner, or InputError naming them
        source = RobotSource.of(self.robot, actuated=self.actuated, spec=self.spec, lock=self.lock)
        object.__setattr__(self, "robot", source.target)
        object.__setattr__(self, "actuated", source.actuated)
        object.__setattr__(self, "spec", source.spec)
        object.__setattr__(self, "lock", source.lock)
        motions = (self.motions,) if isinstance(self.motions, str) else tuple(self.motions)
        if self.plan is not None:
            if not isinstance(self.plan, (str, os.PathLike)) or not Path(self.plan).is_file():
                raise InputError(f"plan must be a saved plan file (`shapeplan plan ... --out FILE`), got "
                                 f"{self.plan!r}", option="plan")
            if motions != MOTIONS and motions != (saved_motion(self.plan),):
                raise InputError("a saved plan gives the study its motion; drop --motion", option="motion")
            object.__setattr__(self, "plan", str(self.plan))
            motions = (saved_motion(self.plan),)
        elif not motions:
            raise InputError(f"give at least one motion, from {', '.join(MOTIONS)}", option="motion")
        for motion in motions if self.plan is None else ():
            if motion not in MOTIONS:
                raise InputError(f"unknown motion {motion!r}; a study runs paper motions: {', '.join(MOTIONS)}",
                                 option="motion")
        object.__setattr__(self, "motions", motions)
        object.__setattr__(self, "mismatch", _fraction(self.mismatch, "mismatch", 0.9, "a relative error"))
        object.__setattr__(self, "noise", _fraction(self.noise, "noise", 0.1, "a standard deviation [rad or m]"))
        object.__setattr__(self, "push_max", _fraction(self.push_max, "push_max", 10.0, "a speed [m/s]"))
        from ..validation import positive_number

        object.__setattr__(self, "tolerance", positive_number(self.tolerance, "tolerance", "[m]"))
        if self.duration is not None:

            object.__setattr__(self, "duration", positive_number(self.duration, "duration", "[s]"))

    def motion(self, index: int) -> str:
        """The motion trial ``index`` runs."""
        return self.motions[index % len(self.motions)]

    @property
    def source(self) -> "RobotSource":
        """The robot and how it is loaded."""
        return RobotSource(self.robot, self.actuated, self.spec, self.lock)


@dataclass(frozen=True)
class RobotSource:
    """A robot and how it is loaded: the CLI's ROBOT with ``--actuated``, ``--spec`` and ``--lock``.

    Attributes:
        target: A bundled robot name, ``erd:NAME`` or a URDF path.
        actuated: Joints to actuate, or None for the file's own motors.
        spec: Sidecar file, or None for ``<stem>.shapeplan.toml`` beside the URDF.
        lock: ``(pattern, value)`` pairs [rad or m], sorted.
    """

    target: str
    actuated: tuple[str, ...] | None = None
    spec: str | None = None
    lock: tuple[tuple[str, float], ...] = ()

    @classmethod
    def of(cls, target, *, actuated=None, spec=None, lock=()) -> "RobotSource":
        """A source from :func:`shapeplan.load`'s arguments (a lock mapping, a name or a list of names)."""
        if isinstance(actuated, str):
            actuated = (actuated,)
        items = lock.items() if isinstance(lock, Mapping) else (lock or ())
        return cls(str(target), None if actuated is None else tuple(actuated), None if spec is None else str(spec),
                   tuple(sorted((str(k), float(v)) for k, v in items)))

    def load(self):
        """The System (:func:`shapeplan.load`)."""
        from ..model.loading import load

        return load(self.target, actuated=self.actuated, spec=self.spec, lock=dict(self.lock))


@dataclass(frozen=True)
class TrialInputs:
    """What one trial drew (:func:`draw`); the push time is a fraction of the push window.

    Attributes:
        mismatch: Relative errors of the plant's (mass, inertia, COM).
        noise: Sensor-noise standard deviation [rad or m].
        noise_seed: Seed of ``simulate``'s noise.
        push_fraction: Where in the push window the push lands, in [0, 1).
        push_per_kg: Push per kilogram of total mass [m/s].
        push_angle: Direction of the push in the ground plane [rad] (its cosine's sign for planar robots).
    """

    mismatch: tuple[float, float, float]
    noise: float
    noise_seed: int
    push_fraction: float
    push_per_kg: float
    push_angle: float


def trial_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of trial ``index`` of seed ``seed``: the ``index``-th child of ``SeedSequence(seed)``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


def draw(study: Study, index: int) -> TrialInputs:
    """The inputs of trial ``index``, from its own seed alone (same order of draws as the benchmark's)."""
    rng = trial_rng(study.seed, index)
    mismatch = tuple(float(v) for v in rng.uniform(-study.mismatch, study.mismatch, size=3))
    noise = float(rng.uniform(0.0, study.noise))
    push_fraction = float(rng.uniform())
    push_per_kg = float(rng.uniform(PUSH_MIN_FRACTION * study.push_max, study.push_max))
    push_angle = float(rng.uniform(0.0, 2 * np.pi))
    return TrialInputs(mismatch=mismatch, noise=noise, noise_seed=int(rng.integers(2**31)),
                       push_fraction=push_fraction, push_per_kg=push_per_kg, push_angle=push_angle)


# --- the nominal robot and its plans: loaded once per process, reused by every trial ---


@dataclass(frozen=True)
class Nominal:
    """A robot as the controllers believe it is: its System, its controllers and its total mass [kg]."""

    system: object
    controllers: tuple
    mass: float


def _source(robot) -> RobotSource:
    return robot if isinstance(robot, RobotSource) else RobotSource.of(robot)


def loaded(robot: "str | RobotSource"):
    """The nominal robot's System, loaded once per process (what :func:`nominal` and the plans use)."""
    return _system(_source(robot))


@lru_cache(maxsize=None)
def _system(source: RobotSource):
    return source.load()


def nominal(robot: "str | RobotSource") -> Nominal:
    """The nominal robot (a name or path as :func:`shapeplan.load` takes, or a :class:`RobotSource`),
    loaded once per process, with its controllers."""
    return _nominal(_source(robot))


@lru_cache(maxsize=None)
def _nominal(source: RobotSource) -> Nominal:
    from .control import design_controllers
    from ..planning.planner import require_properties

    system = _system(source)
    require_properties(system, "exact")  # the controllers need (i)-(xi) as the planner does: refuse first
    model = system.model
    mass = sum(model.inertias[j].mass for j in range(1, model.njoints))
    return Nominal(system, design_controllers(system), float(mass))


def nominal_plan(robot: "str | RobotSource", motion: str, method: str = "exact", saved: str | None = None):
    """The plan of paper motion ``motion`` on the nominal robot, made once per process.

    ``saved``: the path of a saved plan to use instead (checked against the robot).
    """
    return _nominal_plan(_source(robot), motion, method, saved)


@lru_cache(maxsize=None)
def _nominal_plan(source: RobotSource, motion: str, method: str, saved: str | None):
    import warnings

    from ..planning.planner import InitialStateWarning, check_saved_plan, plan
    from ..planning.shape_plan import ShapePlan
    from ..planning.trajectories import paper_motion

    system = _system(source)
    if saved is not None:
        return check_saved_plan(system, ShapePlan.load(saved), saved)
    with warnings.catch_warnings():
        # circle and figure-8 start moving; the plan's initial state is what the run starts from
        warnings.simplefilter("ignore", InitialStateWarning)
        return plan(system, paper_motion(motion), method, motion=motion)


def study_plan(study: Study, index: int):
    """The plan trial ``index`` of ``study`` runs."""
    return nominal_plan(study.source, study.motion(index), study.method, study.plan)


def run_length(plan, duration: float | None = None) -> float:
    """Simulated time [s]: ``duration``, else :data:`LAPS` laps of a periodic plan, else the whole plan."""
    if duration is not None:
        return float(duration)
    return LAPS * plan.duration if plan.periodic else float(plan.t[-1] - plan.t[0])


def push_window(plan, run: float) -> tuple[float, float]:
    """Times [s] on the plan's clock a push may land in a run of ``run`` [s] from the plan's start.

    The judged window is the last lap (periodic motions) or the last 20 % of the run, as
    ``simulate`` measures ``tail_max_error_m``. A push lands inside the motion (from t = 0) and
    :data:`PUSH_RECOVERY_S` before the judged window; in runs too short for that, the recovery
    time shrinks to half of what is left, and when the judged window is the whole run (a
    periodic run shorter than a lap) the push lands in the first half of the run.
    """
    t0 = float(plan.t[0])
    end = t0 + run
    tail_start = max(end - plan.duration if plan.periodic else t0 + 0.8 * run, t0)
    lo = 0.0 if 0.0 < tail_start else t0
    recovery = min(PUSH_RECOVERY_S, 0.5 * (tail_start - lo))
    hi = min(float(plan.duration), tail_start - recovery)
    if hi <= lo:
        hi = lo + 0.5 * (end - lo)
    return lo, hi


def _impulse(inputs: TrialInputs, mass: float, axes: int) -> tuple[float, ...]:
    """A horizontal impulse [N s] of the drawn size and direction; planar robots keep the cosine's sign."""
    magnitude = inputs.push_per_kg * mass
    if axes == 1:
        return (magnitude if np.cos(inputs.push_angle) >= 0 else -magnitude,)
    return (magnitude * np.cos(inputs.push_angle), magnitude * np.sin(inputs.push_angle))


def _trial_setup(study: Study, index: int) -> tuple[TrialInputs, object, float, float | None, tuple[float, ...] | None]:
    """(inputs, plan, run length [s], push time [s] or None, impulse [N s] or None) of trial ``index``."""
    robot = nominal(study.source)
    p = study_plan(study, index)
    inputs = draw(study, index)
    run = run_length(p, study.duration)
    if study.push_max == 0:
        return inputs, p, run, None, None
    lo, hi = push_window(p, run)
    impulse = _impulse(inputs, robot.mass, len(robot.system.output_axes))
    return inputs, p, run, lo + inputs.push_fraction * (hi - lo), impulse


def _finite(x) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def _record(study: Study, index: int, inputs: TrialInputs, push_time, impulse, **result) -> dict:
    """One JSON line: the trial's identity and what it drew, then ``result``."""
    return {
        "id": index, "robot": study.robot, "motion": study.motion(index), "method": study.method, "seed": study.seed,
        "tolerance_m": study.tolerance,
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
    inputs, _, _, push_time, impulse = _trial_setup(study, index)
    infrastructure = kind in INFRASTRUCTURE_KINDS if infrastructure is None else bool(infrastructure)
    return _record(study, index, inputs, push_time, impulse, **_NO_RESULT, message=message,
                   error={"kind": kind, "message": message}, infrastructure=infrastructure, wall_s=wall_s)


def is_infrastructure(record: Mapping) -> bool:
    """Whether a trial line has no result because of the infrastructure (lines of older files: by their kind)."""
    if "infrastructure" in record:
        return bool(record["infrastructure"])
    return bool(record.get("error")) and record["error"].get("kind") in INFRASTRUCTURE_KINDS


def _init_worker(pid=None) -> None:
    """Each worker plans and simulates on one thread: the workers are the parallelism.

    ``pid``: a shared ``multiprocessing.Value`` that learns this process's id (the parent stops hung
    trials with it; a process pool has no public way to end one of its processes). Given, the
    worker also ends itself when its parent is gone (killed without the chance to stop it).
    """
    os.environ["SHAPEPLAN_THREADS"] = "1"
    if pid is not None:
        pid.value = os.getpid()
        import threading

        threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()


def _exit_with_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)


def run_trial(study: Study, index: int, inject: Mapping[int, str] | None = None) -> dict:
    """Run trial ``index`` of ``study`` and return its JSON line (a dict).

    The line holds ``id``, ``robot``, ``motion``, ``seed``, ``inputs`` (the drawn ``mismatch``,
    ``noise`` [rad or m], ``noise_seed``, ``push_per_kg`` [m/s], ``push_time_s`` [s] and ``impulse``
    [N s], both None without a push), ``balanced``, ``success``, the output errors
    ``tail_max_error_m``, ``max_error_m``, ``rmse_m``, ``final_error_m`` [m], ``max_shape_rad``,
    ``fall`` (None, or ``{"cause": one of FALL_CAUSES, "t_s": time [s] or None}``), ``message``,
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
    from .simulation import Push, simulate

    robot = nominal(study.source)
    inputs, p, run, push_time, impulse = _trial_setup(study, index)
    pushes = [] if impulse is None else [Push(push_time, impulse)]
    try:
        r = simulate(robot.system, p, duration=run, control_period=CONTROL_PERIOD_S, noise=inputs.noise,
                     pushes=pushes, mismatch=inputs.mismatch, seed=inputs.noise_seed, controllers=robot.controllers,
                     tolerance=study.tolerance)
    except np.linalg.LinAlgError as exc:  # the perturbed plant's own check: a fall, not a bug
        message = f"simulation stopped: {exc}"
        return _record(study, index, inputs, push_time, impulse, **{**_NO_RESULT, "balanced": False},
                       fall={"cause": "singular-inertia", "t_s": None}, message=message, error=None,
                       infrastructure=False, wall_s=time.perf_counter() - start)
    fall = None
    if not r.balanced:
        finite = bool(np.all(np.isfinite(r.q[-1])) and np.all(np.isfinite(r.dq[-1])))
        fall = {"cause": "lean" if finite else "non-finite", "t_s": _finite(r.fell_at)}
    tail = _finite(r.tail_max_error_m)
    return _record(study, index, inputs, push_time, impulse, balanced=bool(r.balanced), verdict=r.verdict,
                   success=r.tracked,
                   tail_max_error_m=tail, max_error_m=_finite(r.max_error_m), rmse_m=_finite(r.rmse_m),
                   final_error_m=_finite(r.final_error_m), max_shape_rad=_finite(r.max_shape_rad), fall=fall,
                   message=r.message, error=None, infrastructure=False, wall_s=time.perf_counter() - start)


def prepare(study: Study) -> None:
    """Load the robot and plan every motion of ``study`` here, before any worker starts.

    Raises:
        ModelError, PropertyError, PlanningError: The robot cannot be loaded, is refused, or a motion
            cannot be planned (every trial would fail the same way).
        InputError: A trial would simulate more than ``MAX_ROLLOUT_STEPS`` control periods.
    """
    from ..validation import simulation_steps

    for index in range(len(study.motions)):  # a refused robot or a failed plan stops here, before any controller
        simulation_steps(run_length(study_plan(study, index), study.duration), CONTROL_PERIOD_S)
    nominal(study.source)


# --- engines: each yields one finished line per trial index, in the order they complete ---


def usable_cores() -> int:
    """CPU cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _warm_up(study: Study) -> None:
    """Load the robot and plan the study's motions in this worker before its first trial."""
    try:
        prepare(study)
    except Exception:  # the trial that needs it records the error
        pass


class _Worker:
    """One worker process (a one-process ProcessPoolExecutor) running one trial at a time.

    A trial's timeout runs from when it was submitted or the worker finished warming up,
    whichever is later, so that starting a process and planning are not charged to a trial.
    """

    def __init__(self, context, study: Study):
        self._context = context
        self._study = study
        self._start_process()

    def _start_process(self) -> None:
        from concurrent.futures import ProcessPoolExecutor

        self._pid = self._context.Value("q", 0)
        self.pool = ProcessPoolExecutor(1, mp_context=self._context, initializer=_init_worker, initargs=(self._pid,))
        self.created = time.monotonic()
        self.ready_at: float | None = None
        self.warm = self.pool.submit(_warm_up, self._study)
        self.warm.add_done_callback(lambda _: setattr(self, "ready_at", time.monotonic()))
        self.future = None
        self.index = None
        self.submitted = 0.0

    def submit(self, index: int, inject) -> None:
        self.index, self.submitted = index, time.monotonic()
        self.future = self.pool.submit(run_trial, self._study, index, inject)

    def deadline(self, timeout: float) -> float:
        """When the running trial (or the warm-up before it) is overdue [s, monotonic clock]."""
        ready = self.ready_at
        if ready is None:
            return self.created + WARM_UP_S + timeout
        return max(self.submitted, ready) + timeout

    def collect(self) -> dict:
        """The finished trial's line; a worker that died gives an error line and is replaced."""
        from concurrent.futures.process import BrokenProcessPool

        index, wall = self.index, time.monotonic() - self.submitted
        try:
            record = self.future.result()
        except BrokenProcessPool:
            self._restart()
            return error_record(self._study, index, "worker-died", "the worker process running this trial exited",
                                wall)
        except Exception as exc:  # the line could not come back (e.g. unpicklable): record it, go on
            record = error_record(self._study, index, "exception", f"{type(exc).__name__}: {exc}", wall,
                                  infrastructure=True)
        self.future = None
        return record

    def stop(self, timeout: float) -> dict:
        """End the hung trial's process; its error line. A new process takes its place."""
        index, wall = self.index, time.monotonic() - self.submitted
        self._kill()
        self._restart()
        return error_record(self._study, index, "timeout",
                            f"no result after {timeout:g} s; its worker process was stopped", wall)

    def _kill(self) -> None:
        if self._pid.value:
            try:
                os.kill(self._pid.value, signal.SIGKILL)
            except ProcessLookupError:
                pass  # already gone

    def _restart(self) -> None:
        # without waiting: a process that could not be stopped must not stall the study
        self.pool.shutdown(wait=False, cancel_futures=True)
        self._start_process()

    def close(self, kill: bool) -> None:
        if kill and self.future is not None and not self.future.done():
            self._kill()
        self.pool.shutdown(wait=True, cancel_futures=True)


def _embedded(study: Study, indices: Sequence[int], workers: int, timeout: float, inject) -> Iterator[dict]:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED
    from concurrent.futures import wait as wait_futures

    # spawn, not fork: the parent has Pinocchio (and its OpenMP runtime) loaded, which a fork may not inherit safely
    context = multiprocessing.get_context("spawn")
    pool = [_Worker(context, study) for _ in range(min(workers, len(indices)))]
    pending = deque(indices)
    finished = False
    try:
        while pending or any(w.future is not None for w in pool):
            for w in pool:
                if w.future is None and pending:
                    w.submit(pending.popleft(), inject)
            busy = [w for w in pool if w.future is not None]
            waiting = [w.future for w in busy] + [w.warm for w in busy if w.ready_at is None]
            deadline = min(w.deadline(timeout) for w in busy)
            wait_futures(waiting, timeout=max(0.0, deadline - time.monotonic()), return_when=FIRST_COMPLETED)
            for w in busy:
                if w.future.done():
                    yield w.collect()
                elif time.monotonic() >= w.deadline(timeout):
                    yield w.stop(timeout)
        finished = True
    finally:
        for w in pool:
            w.close(kill=not finished)


def _distributed():
    try:
        import distributed
    except ImportError as exc:
        raise InputError("--scheduler needs Dask's distributed package, which is not installed; install it with: "
                         "pip install 'shapeplan[dask]'", option="scheduler") from exc
    return distributed


def _connect(distributed, address: str, study: Study):
    """A client of the scheduler at ``address`` whose workers have planned ``study`` (InputError otherwise)."""
    try:
        client = distributed.Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"no Dask scheduler answers at {address} ({exc}); start one with `dask scheduler` and "
                         f"workers with `dask worker {address}`", option="scheduler") from None
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError):
        client.close()
        raise InputError(f"the Dask scheduler at {address} has no worker; start some with `dask worker {address}`",
                         option="scheduler") from None
    try:  # every worker plans once before its first trial, so a trial's timeout is charged to the trial alone
        client.run(_init_worker)
        client.run(_warm_up, study)
    except Exception as exc:  # e.g. workers without shapeplan: what they said, and the fix
        client.close()
        raise InputError(f"the Dask workers at {address} cannot run shapeplan ({type(exc).__name__}: {exc}); "
                         "install shapeplan where they run", option="scheduler") from None
    return client


def _dask_trial(study: Study, index: int, inject) -> dict:
    """:func:`run_trial` in a Dask worker, on one thread like the embedded engine's workers."""
    _init_worker()
    return run_trial(study, index, inject)


def _cluster_threads(client, address: str, since: list) -> int:
    """The cluster's worker threads; InfrastructureError once it has had none for :data:`NO_WORKER_S`.

    ``since``: a one-item list holding when the cluster was last seen with a worker [s, monotonic
    clock], updated here. A scheduler that does not answer within :data:`POLL_S` counts as no worker.
    """
    try:
        threads = sum(client.nthreads(callback_timeout=max(POLL_S, 1.0)).values())
    except (OSError, TimeoutError, RuntimeError):  # the scheduler is gone or not answering
        threads, why = 0, f"its scheduler does not answer; start it again (`dask scheduler`) and its workers"
    else:
        why = "it has no worker left; start workers"
    now = time.monotonic()
    if threads > 0:
        since[0] = now
    elif now - since[0] >= NO_WORKER_S:
        raise InfrastructureError(f"the Dask cluster at {address} cannot run trials for {now - since[0]:.0f} s: "
                                  f"{why} with `dask worker {address}`")
    return threads


def _dask(study: Study, indices: Sequence[int], client, timeout: float, inject) -> Iterator[dict]:
    distributed = _distributed()
    address = client.scheduler.address
    running: dict = {}  # future -> (trial index, submitted at)
    seen = [time.monotonic()]
    try:
        pending = deque(indices)
        while pending or running:
            # no more trials in flight than threads, so a trial starts when it is submitted and its timeout is fair
            threads = _cluster_threads(client, address, seen)
            while pending and len(running) < threads:
                index = pending.popleft()
                running[client.submit(_dask_trial, study, index, inject, pure=False)] = (index, time.monotonic())
            if not running:
                time.sleep(POLL_S)
                continue
            deadline = min(started for _, started in running.values()) + timeout
            try:
                with client.as_current():
                    distributed.wait(list(running), timeout=max(0.01, min(POLL_S, deadline - time.monotonic())),
                                     return_when="FIRST_COMPLETED")
            except TimeoutError:
                pass
            if threads == 0:  # a trial waiting for a worker is not running: its timeout clock holds still
                now = time.monotonic()
                running = {f: (i, t if f.done() else max(t, now - POLL_S)) for f, (i, t) in running.items()}
            for future in list(running):
                index, started = running[future]
                if future.done():
                    del running[future]
                    yield _dask_result(distributed, study, future, index, time.monotonic() - started)
                elif time.monotonic() >= started + timeout:
                    del running[future]
                    restarted = _stop_dask_trial(client, future)
                    yield error_record(study, index, "timeout",
                                       f"no result after {timeout:g} s; "
                                       + ("its Dask worker was restarted" if restarted else "no Dask worker held it"),
                                       time.monotonic() - started)
    finally:
        if running:
            client.cancel(list(running))


def _dask_result(distributed, study: Study, future, index: int, wall: float) -> dict:
    if future.status not in ("finished", "error"):  # cancelled or lost with its worker: result() would wait forever
        return error_record(study, index, "worker-died", f"the Dask cluster lost this trial ({future.status})", wall)
    try:
        return future.result(timeout=CONNECT_TIMEOUT_S)
    except distributed.KilledWorker:
        return error_record(study, index, "worker-died", "the Dask workers running this trial died", wall)
    except Exception as exc:  # e.g. a worker that cannot import shapeplan: recorded, the study goes on
        return error_record(study, index, "exception", f"{type(exc).__name__}: {exc}", wall, infrastructure=True)


def _stop_dask_trial(client, future) -> bool:
    """Cancel a hung trial and restart the worker running it (its thread cannot be stopped otherwise).

    Returns whether a worker held it (and was restarted).
    """
    key = future.key
    holders = [worker for worker, keys in client.processing().items() if key in keys]
    client.cancel(future)
    if holders:
        client.restart_workers(holders, timeout=RESTART_TIMEOUT_S, raise_for_error=False)
    return bool(holders)


# --- the study file ---


def read_records(path: str | os.PathLike) -> list[dict]:
    """The JSON lines of a study file (a partly written last line, from an interrupted run, is skipped).

    Raises:
        InputError: A complete line is not a trial record (``option="out"``).
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    if not text.endswith("\n"):
        lines = lines[:-1]  # the trial in flight when the study stopped
    records = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            record = None
        if not isinstance(record, dict) or not isinstance(record.get("id"), int) or "inputs" not in record:
            raise InputError(f"{path}:{number} is not a trial line of a robustness study; give another --out",
                             option="out")
        records.append(record)
    return records


def _check_same_study(study: Study, records: Iterable[dict], path) -> None:
    """Refuse to resume a file written by another study (robot, seed, motions or ranges differ)."""
    for record in records:
        index = record["id"]
        if index >= study.trials:
            continue
        inputs = draw(study, index)
        stored = record["inputs"]
        same = (record.get("robot") == study.robot and record.get("seed") == study.seed
                and record.get("method", "exact") == study.method
                and record.get("tolerance_m", SUCCESS_ERROR_M) == study.tolerance
                and record.get("motion") == study.motion(index) and stored.get("mismatch") == list(inputs.mismatch)
                and stored.get("noise") == inputs.noise and (stored.get("impulse") is None) == (study.push_max == 0)
                and (study.push_max == 0 or stored.get("push_per_kg") == inputs.push_per_kg))
        if not same:
            raise InputError(f"{path} holds trial {index} of another study ({record.get('robot')} "
                             f"{record.get('motion')}, seed {record.get('seed')}, other draws); resume it with the "
                             "options it was started with, or write to another --out", option="resume")


def _open_out(path: Path, study: Study, resume: bool, force: bool) -> tuple[list[dict], object]:
    """The records already in ``path`` (on resume) and the file, opened for appending."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not (resume and path.exists()):
        return [], path.open("w", encoding="utf-8")
    records = read_records(path)
    _check_same_study(study, records, path)
    with path.open("r+", encoding="utf-8") as fh:  # drop a partly written last line
        text = fh.read()
        if text and not text.endswith("\n"):
            fh.seek(0)
            fh.truncate(len(text.encode("utf-8")) - len(text.rsplit("\n", 1)[-1].encode("utf-8")))
    return records, path.open("a", encoding="utf-8")


def run_study(
    study: Study,
    out: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    force: bool = False,
    trial_timeout: float = TRIAL_TIMEOUT_S,
    progress: Callable[[dict, int, int], None] | None = None,
    inject: Mapping[int, str] | None = None,
) -> list[dict]:
    """Run the trials of ``study`` that ``out`` lacks, appending one JSON line per trial as it ends.

    Args:
        study: The study.
        out: The study file (JSON lines). It must not exist unless ``resume`` (keep its trials,
            run the missing ones) or ``force`` (start over).
        workers: Worker processes on this machine (default: the usable cores; at most :data:`MAX_WORKERS`);
            ignored with ``scheduler``.
        scheduler: Address ``tcp://HOST:PORT`` of a running Dask scheduler to run the trials on instead.
        resume: Skip the trial ids already in ``out`` (which must come from the same study).
        force: Overwrite an existing ``out``.
        trial_timeout: Wall time [s] after which a trial is stopped and recorded as an error.
        progress: Called as ``progress(line, done, total)`` with each new line as it is written, the
            number of the study's trials in ``out`` and ``study.trials``.
        inject: Faults to inject, for testing (see :func:`run_trial`).

    Returns:
        Every trial line of the study in ``out``, sorted by id (the earlier ones included on resume).

    Raises:
        InputError: A bad option, an unreachable scheduler, or ``out`` holds another study.
        ShapeplanError: ``out`` exists and neither ``resume`` nor ``force`` is given; the robot
            cannot be loaded or a motion cannot be planned (:func:`prepare`).
    """
    if not isinstance(study, Study):
        raise TypeError(f"study must be a shapeplan.loop.robustness.Study, got {type(study).__name__}")
    workers = usable_cores() if workers is None else _integer(
        workers, "workers", 1, MAX_WORKERS, f": this machine has {usable_cores()} usable cores; use --scheduler for more")
    from ..validation import positive_number

    trial_timeout = positive_number(trial_timeout, "trial_timeout", "[s]")
    if trial_timeout > MAX_TRIAL_TIMEOUT_S:
        raise InputError(f"trial_timeout must be at most {MAX_TRIAL_TIMEOUT_S:g} s (a week), got {trial_timeout:g}",
                         option="trial_timeout")
    if scheduler is not None and not (isinstance(scheduler, str) and _SCHEDULER.match(scheduler)):
        raise InputError(f"scheduler must be a Dask scheduler address tcp://HOST:PORT, got {scheduler!r}",
                         option="scheduler")
    path = Path(out)
    if path.is_dir():
        raise InputError(f"{path} is a folder; give a file name for the study's lines", option="out")
    if path.exists() and not (resume or force):
        raise ShapeplanError(f"{path} exists; pass --resume to continue its study or --force to start it over")
    prepare(study)
    client = _connect(_distributed(), scheduler, study) if scheduler is not None else None  # before touching the file
    try:
        records, fh = _open_out(path, study, resume, force)
        with fh:
            done = {r["id"] for r in records if not is_infrastructure(r)}  # resume reruns what the infrastructure lost
            todo = [i for i in range(study.trials) if i not in done]
            engine = (_dask(study, todo, client, trial_timeout, inject) if client is not None
                      else _embedded(study, todo, workers, trial_timeout, inject))
            try:
                for record in engine if todo else ():
                    fh.write(json.dumps(record, allow_nan=False) + "\n")
                    fh.flush()
                    records.append(record)
                    done.add(record["id"])
                    if progress is not None:
                        progress(record, len(done), study.trials)
            except InfrastructureError as exc:
                finished = len({r["id"] for r in records if r["id"] < study.trials and not is_infrastructure(r)})
                raise InfrastructureError(f"{exc}; the {finished} of {study.trials} trials finished are in {path}: "
                                          "continue with --resume") from None
    finally:
        if client is not None:
            client.close()
    unique = {r["id"]: r for r in records if r["id"] < study.trials}  # one line per trial, if a file repeats one
    return [unique[i] for i in sorted(unique)]


# --- what a study found ---


def _percentiles(values: Sequence[float]) -> dict:
    if not values:
        return {"p50": None, "p90": None, "p99": None, "max": None}
    p50, p90, p99 = np.percentile(values, [50, 90, 99])
    return {"p50": float(p50), "p90": float(p90), "p99": float(p99), "max": float(max(values))}


def _tally(records: Sequence[dict]) -> dict:
    succeeded = sum(bool(r["success"]) for r in records)
    lost = sum(is_infrastructure(r) for r in records)
    judged = len(records) - lost
    errors = [r["tail_max_error_m"] for r in records if r["balanced"] and r["tail_max_error_m"] is not None]
    return {
        "trials": len(records), "succeeded": succeeded, "infrastructure": lost,
        "success_rate": succeeded / judged if judged else None,
        "tail_error_m": _percentiles(errors),
        "falls": dict(Counter(r["fall"]["cause"] for r in records if r["fall"])),
        "missed": sum(bool(r["balanced"]) and not r["success"] for r in records),
        "errors": dict(Counter(r["error"]["kind"] for r in records if r["error"])),
    }


def summarize(records: Sequence[dict]) -> dict:
    """What the trials found, as one JSON-ready dict.

    Keys: ``trials``, ``succeeded``, ``infrastructure`` (trials without a result because of the
    infrastructure, :func:`is_infrastructure`: run them again with ``resume``), ``success_rate``
    (over the other trials, a trial that raised counted as not succeeded), ``tail_error_m`` (``p50``, ``p90``, ``p99``, ``max`` of ``tail_max_error_m`` over
    the balanced trials [m]), ``falls`` (count per cause of :data:`FALL_CAUSES`), ``missed``
    (balanced, but ``tail_max_error_m`` above the tolerance), ``errors`` (count per kind of
    :data:`ERROR_KINDS`), ``success_error_m`` (the success threshold [m]), ``trial_wall_s``
    (``median``, ``max`` and ``total`` wall time of one trial [s]) and ``by_motion`` (the same
    counts per motion).
    """
    walls = [float(r["wall_s"]) for r in records]
    named = dict.fromkeys(r["motion"] for r in records)
    motions = [m for m in MOTIONS if m in named] + [m for m in named if m not in MOTIONS]
    return {
        **_tally(records),
        "success_error_m": records[0].get("tolerance_m", SUCCESS_ERROR_M) if records else SUCCESS_ERROR_M,
        "trial_wall_s": {"median": float(np.median(walls)) if walls else None, "max": max(walls, default=None),
                         "total": float(sum(walls))},
        "by_motion": {m: _tally([r for r in records if r["motion"] == m]) for m in motions},
    }


def _g(x) -> str:
    return "—" if x is None else f"{x:.2g}"


def _counts(counts: Mapping[str, int], names: Sequence[str]) -> str:
    return ", ".join(f"{counts.get(n, 0)} {n}" for n in names)


def summary_lines(summary: dict, wall_s: float | None = None) -> list[str]:
    """The summary for people: success rate, error percentiles, falls by cause, then one line per motion."""
    rate = summary["success_rate"]
    e = summary["tail_error_m"]
    lost = summary.get("infrastructure", 0)
    judged = summary["trials"] - lost
    lines = [
        f"{summary['succeeded']}/{judged} trials succeeded"
        + ("" if rate is None else f" ({100 * rate:.1f} %)")
        + f": tracked (balanced, largest error over the judged window <= {summary['success_error_m']:g} m)"
        + (f"; {lost} more without a result because of the infrastructure (run them again with --resume)"
           if lost else ""),
        f"  judged error [m] (balanced trials): median {_g(e['p50'])}, p90 {_g(e['p90'])}, p99 {_g(e['p99'])}, "
        f"max {_g(e['max'])}",
        f"  falls: {_counts(summary['falls'], FALL_CAUSES)}; balanced but not tracking (off by > {summary['success_error_m']:g} m): "
        f"{summary['missed']}",
        f"  trials without a result: {_counts(summary['errors'], ERROR_KINDS)}",
    ]
    for motion, t in summary["by_motion"].items():
        falls = sum(t["falls"].values())
        lines.append(f"  {motion:<18} {t['succeeded']}/{t['trials']} succeeded, median error "
                     f"{_g(t['tail_error_m']['p50'])} m, max {_g(t['tail_error_m']['max'])} m, {falls} fell")
    w = summary["trial_wall_s"]
    timing = f"  one trial: median {_g(w['median'])} s, max {_g(w['max'])} s; {w['total']:.0f} s summed"
    if wall_s is not None:
        timing += f"; this run took {wall_s:.0f} s"
    lines.append(timing)
    return lines


def plot_study(records: Sequence[dict], bins: int = 8):
    """A figure of the study: success rate (top) and judged error (bottom) against model-error magnitude.

    The magnitude of a trial's model error is its largest relative error, ``max |mismatch|``.
    Falls are marked at the top of the error panel. Needs matplotlib (``pip install 'shapeplan[plot]'``).

    Args:
        records: Trial lines (:func:`run_study` or :func:`read_records`).
        bins: Number of magnitude bins of the success-rate panel.

    Returns:
        The matplotlib figure.
    """
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise ImportError("plot_study needs matplotlib, which is not installed; install it with: "
                          "pip install 'shapeplan[plot]'") from exc
    judged = [r for r in records if r["error"] is None]
    size = np.array([max(abs(v) for v in r["inputs"]["mismatch"]) for r in judged])
    ok = np.array([bool(r["success"]) for r in judged])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, layout="constrained")
    edges = np.linspace(0.0, max(size.max(initial=0.0), 1e-9), bins + 1)
    which = np.clip(np.digitize(size, edges, right=True) - 1, 0, bins - 1)  # bins (lo, hi]
    centres = 0.5 * (edges[:-1] + edges[1:])
    counts = np.bincount(which, minlength=bins)
    rates = np.bincount(which, weights=ok, minlength=bins) / np.maximum(counts, 1)
    top.bar(centres[counts > 0], 100 * rates[counts > 0], width=0.9 * (edges[1] - edges[0]), color="C0")
    for x, rate, n in zip(centres, rates, counts):
        if n:
            top.annotate(f"{n}", (x, 100 * rate), ha="center", va="bottom", fontsize=8)
    top.set_ylim(0, 110)
    top.set_ylabel("success rate [%]")
    top.set_title(f"{len(judged)} trials (number per bin on the bars)")
    balanced = np.array([bool(r["balanced"]) and r["tail_max_error_m"] is not None for r in judged], dtype=bool)
    for motion in MOTIONS:
        mine = balanced & np.array([r["motion"] == motion for r in judged], dtype=bool)
        if mine.any():
            bottom.scatter(size[mine], [judged[i]["tail_max_error_m"] for i in np.flatnonzero(mine)], s=10,
                           label=motion)
    bottom.axhline(SUCCESS_ERROR_M, color="0.3", linestyle="--", linewidth=1, label="success threshold")
    fell = ~np.array([bool(r["balanced"]) for r in judged], dtype=bool)
    if fell.any():
        bottom.scatter(size[fell], np.full(fell.sum(), 2 * SUCCESS_ERROR_M), marker="x", color="C3", label="fell")
    bottom.set_yscale("log")
    bottom.set_xlabel("model error magnitude max |relative error| [-]")
    bottom.set_ylabel("largest error over the judged window [m]")
    bottom.legend(fontsize=8)
    return fig


@dataclass
class ProgressBar:
    """A one-line progress bar on ``stream`` (a terminal): trials done, failures so far, time left.

    Pass it as ``run_study(..., progress=ProgressBar())``.
    """

    stream: object = field(default_factory=lambda: sys.stderr)
    started: float = field(default_factory=time.monotonic)
    failed: int = 0
    new: int = 0

    def __call__(self, record: dict, done: int, total: int) -> None:
        self.new += 1
        self.failed += not record["success"]
        left = (time.monotonic() - self.started) / self.new * (total - done)
        filled = int(30 * done / total)
        self.stream.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {done}/{total} trials, "
                          f"{self.failed} not succeeded, {left:.0f} s left ")
        if done == total:
            self.stream.write("\n")
        self.stream.flush()
