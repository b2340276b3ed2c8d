"""What a robustness study runs, and what each of its trials draws.

A :class:`Study` names the robot (:class:`RobotSource`), the number of trials, the seed, the
motions (:data:`MOTIONS` of the paper, or the study's own :data:`STUDY_MOTIONS`) and the ranges of
the three disturbances. Trial ``i`` draws its :class:`TrialInputs`
(:func:`draw`) from its own generator (:func:`trial_rng`), the ``i``-th child of the study's seed,
so it is the same trial whatever the number of trials, the worker count or the engine. How long a
trial runs (:func:`run_length`) and when its push may land (:func:`push_window`) follow from its
plan.

A two-wheeler that steers (a System with ``differential``, :mod:`shapeplan.model.differential`)
runs its motions in the plane: by default :data:`TWO_WHEELER_MOTIONS`, the figure-8 with 1 m
turns at 0.5 m/s that issue 18 measures, and its trials are also judged on the path follower's
cross-track error (``cross_track_max_m`` against ``Study.cross_track_tolerance``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from numbers import Integral, Real
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...planning.shape_plan import saved_motion
from ...planning.trajectories import DEFAULT_MOTIONS, paper_motion
from ...planning.trajectories.curves import FigureEight
from ..rollout import TRACKING_TOLERANCE_M

__all__ = [
    "MOTIONS",
    "STUDY_MOTIONS",
    "TWO_WHEELER_MOTIONS",
    "CROSS_TRACK_TOLERANCE_M",
    "study_motion",
    "is_two_wheeler",
    "MISMATCH",
    "NOISE_MAX",
    "PUSH_MAX",
    "PUSH_MIN_FRACTION",
    "PUSH_RECOVERY_S",
    "LAPS",
    "SUCCESS_ERROR_M",
    "CONTROL_PERIOD_S",
    "MAX_TRIALS",
    "Study",
    "RobotSource",
    "TrialInputs",
    "trial_rng",
    "draw",
    "run_length",
    "push_window",
]

#: The paper motions a study may run (the default: all of them, in turn, except for a two-wheeler).
MOTIONS = DEFAULT_MOTIONS
#: The study's own named motions, beside the paper's: name -> (builder of the trajectory, what it is).
#: They do not enter :func:`~shapeplan.planning.trajectories.paper_motion`'s registry.
STUDY_MOTIONS = {
    "figure8-turns": (lambda: FigureEight.with_turns(radius=1.0, speed=0.5),
                      "figure-8 whose tightest turns have a 1 m radius, peak speed 0.5 m/s, one 60 s lap "
                      "(FigureEight.with_turns(radius=1.0, speed=0.5))"),
}
#: The motions of a two-wheeler's study by default: the figure-8 of issue 18 (1 m turns, 0.5 m/s).
TWO_WHEELER_MOTIONS = ("figure8-turns",)
#: Default threshold on a two-wheeler trial's ``cross_track_max_m`` [m] (``Study.cross_track_tolerance``).
CROSS_TRACK_TOLERANCE_M = 0.05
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
#: Most trials in one study (about 11 days of ballbot trials on 2 cores).
MAX_TRIALS = 1_000_000


def checked_integer(value, option: str, least: int, most: int | None = None, advice: str = "") -> int:
    """``value`` as an int in ``[least, most]``, else InputError naming ``option`` (``advice`` ends the message)."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < least:
        raise InputError(f"{option} must be an integer >= {least}, got {value!r}", option=option)
    if most is not None and value > most:
        raise InputError(f"{option} must be at most {most:,}, got {value:,}{advice}", option=option)
    return int(value)


def study_motion(name: str):
    """The trajectory of motion ``name``: a paper motion (:data:`MOTIONS`) or one of :data:`STUDY_MOTIONS`."""
    if name in STUDY_MOTIONS:
        return STUDY_MOTIONS[name][0]()
    return paper_motion(name)


@lru_cache(maxsize=None)
def loaded_source(source: "RobotSource"):
    """The System of ``source``, loaded once per process (:func:`~.nominal.loaded` and the default motions use it)."""
    return source.load()


def is_two_wheeler(system) -> bool:
    """Whether ``system`` is a two-wheeler that steers (its plans and rollouts live in the plane)."""
    return getattr(system, "differential", None) is not None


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
        motions: Motions by name, from :data:`MOTIONS` (the paper's) or :data:`STUDY_MOTIONS`; None
            (the default) means :data:`TWO_WHEELER_MOTIONS` for a two-wheeler that steers (which loads
            the robot here, once per process) and all of :data:`MOTIONS` for any other robot.
        mismatch: Largest relative model error, in [0, 0.9] (each error uniform in [-mismatch, mismatch]).
        noise: Largest sensor-noise standard deviation [rad or m], in [0, 0.1].
        push_max: Largest push per kilogram of total mass [m/s], in [0, 10]; 0 means no push.
        duration: Simulated time of every trial [s], or None for ``laps`` laps of a periodic
            motion and the whole plan otherwise.
        method: The planner of every motion (a registered planner's name).
        actuated: Joints to actuate, or None for the file's own motors (:class:`RobotSource`).
        spec: Sidecar file, or None for ``<stem>.shapeplan.toml`` beside the URDF.
        lock: ``(pattern, value)`` pairs [rad or m] of joints held fixed, sorted.
        drive: A two-wheeler's drive, ``"planar"`` to keep it along its heading, or None (:class:`RobotSource`).
        rolling_resistance: The floor's rolling-resistance coefficient [m], in every trial's plan and plant.
        plan: A saved plan file to run instead of planning; it gives the study its motion.
        tolerance: The success threshold on ``tail_max_error_m`` [m].
        delay: Input delay of every trial [s] (``simulate(..., delay=)``, :mod:`shapeplan.loop.delay`),
            in [0, :data:`~shapeplan.validation.MAX_DELAY_S`] and shorter than ``duration`` when it is given.
        laps: Laps of a periodic motion each trial runs when ``duration`` is None (1 to 100, default
            :data:`LAPS`; the judged window is the last lap when the run holds a whole one: one lap whose
            length is not a whole number of control periods may round to a run just short of it, judged on
            its last 20 %, as ``simulate`` does).
        cross_track_tolerance: A two-wheeler's threshold on ``cross_track_max_m`` [m] (the path follower's
            largest distance from the path over the judged window): the summary counts the trials within it.
            Other robots ignore it.

    Raises:
        InputError: A field is out of range; ``option`` names the field.
    """

    robot: str
    trials: int
    seed: int = 0
    motions: tuple[str, ...] | None = None
    mismatch: float = MISMATCH
    noise: float = NOISE_MAX
    push_max: float = PUSH_MAX
    duration: float | None = None
    method: str = "exact"
    actuated: tuple[str, ...] | None = None
    spec: str | None = None
    lock: tuple[tuple[str, float], ...] = ()
    drive: str | None = None
    rolling_resistance: float = 0.0
    plan: str | None = None
    tolerance: float = SUCCESS_ERROR_M
    delay: float = 0.0
    cross_track_tolerance: float = CROSS_TRACK_TOLERANCE_M
    laps: int = LAPS

    def __post_init__(self):
        if not isinstance(self.robot, (str, os.PathLike)) or not str(self.robot):
            raise InputError(f"robot must be a robot name or URDF path, got {self.robot!r}", option="robot")
        checked_integer(self.trials, "trials", 1, MAX_TRIALS, ": split the study into several seeds")
        checked_integer(self.seed, "seed", 0)
        from ...planners import get_planner

        get_planner(self.method)  # a registered planner, or InputError naming them
        from ...model.rolling_resistance import checked_coefficient

        object.__setattr__(self, "rolling_resistance", checked_coefficient(self.rolling_resistance))
        source = RobotSource.of(self.robot, actuated=self.actuated, spec=self.spec, lock=self.lock, drive=self.drive,
                                rolling_resistance=self.rolling_resistance)
        object.__setattr__(self, "robot", source.target)
        object.__setattr__(self, "actuated", source.actuated)
        object.__setattr__(self, "spec", source.spec)
        object.__setattr__(self, "lock", source.lock)
        given = self.motions is not None and tuple(self.motions) != MOTIONS
        motions = (self.motions,) if isinstance(self.motions, str) else tuple(self.motions or MOTIONS)
        if self.plan is not None:
            if not isinstance(self.plan, (str, os.PathLike)) or not Path(self.plan).is_file():
                raise InputError(f"plan must be a saved plan file (`shapeplan plan ... --out FILE`), got "
                                 f"{self.plan!r}", option="plan")
            if given and motions != (saved_motion(self.plan),):
                raise InputError("a saved plan gives the study its motion; drop --motion", option="motion")
            object.__setattr__(self, "plan", str(self.plan))
            motions = (saved_motion(self.plan),)
        elif self.motions is not None and not motions:
            raise InputError(f"give at least one motion, from {', '.join((*MOTIONS, *STUDY_MOTIONS))}",
                             option="motion")
        elif self.motions is None and is_two_wheeler(loaded_source(self.source)):
            motions = TWO_WHEELER_MOTIONS
        for motion in motions if self.plan is None else ():
            if motion not in MOTIONS and motion not in STUDY_MOTIONS:
                raise InputError(f"unknown motion {motion!r}; a study runs paper motions ({', '.join(MOTIONS)}) "
                                 f"or its own ({', '.join(STUDY_MOTIONS)})", option="motion")
        object.__setattr__(self, "motions", motions)
        object.__setattr__(self, "mismatch", _fraction(self.mismatch, "mismatch", 0.9, "a relative error"))
        object.__setattr__(self, "noise", _fraction(self.noise, "noise", 0.1, "a standard deviation [rad or m]"))
        object.__setattr__(self, "push_max", _fraction(self.push_max, "push_max", 10.0, "a speed [m/s]"))
        from ...validation import input_delay, positive_number

        object.__setattr__(self, "tolerance", positive_number(self.tolerance, "tolerance", "[m]"))
        if self.duration is not None:
            object.__setattr__(self, "duration", positive_number(self.duration, "duration", "[s]"))
        object.__setattr__(self, "delay", input_delay(self.delay, self.duration))
        object.__setattr__(self, "laps", checked_integer(self.laps, "laps", 1, 100))
        object.__setattr__(self, "cross_track_tolerance",
                           positive_number(self.cross_track_tolerance, "cross_track_tolerance", "[m]"))

    def motion(self, index: int) -> str:
        """The motion trial ``index`` runs."""
        return self.motions[index % len(self.motions)]

    @property
    def source(self) -> "RobotSource":
        """The robot and how it is loaded."""
        return RobotSource(self.robot, self.actuated, self.spec, self.lock, self.drive, self.rolling_resistance)


@dataclass(frozen=True)
class RobotSource:
    """A robot and how it is loaded: the CLI's ROBOT with ``--actuated``, ``--spec``, ``--lock`` and ``--planar``.

    Attributes:
        target: A bundled robot name, ``erd:NAME`` or a URDF path.
        actuated: Joints to actuate, or None for the file's own motors.
        spec: Sidecar file, or None for ``<stem>.shapeplan.toml`` beside the URDF.
        lock: ``(pattern, value)`` pairs [rad or m], sorted.
        drive: A two-wheeler's drive, ``"differential"`` or ``"planar"`` (``--planar``), or None
            (the file's and its sidecar's choice: :func:`shapeplan.load`'s ``drive``).
        rolling_resistance: The floor's rolling-resistance coefficient [m] (:func:`shapeplan.load`'s).
    """

    target: str
    actuated: tuple[str, ...] | None = None
    spec: str | None = None
    lock: tuple[tuple[str, float], ...] = ()
    drive: str | None = None
    rolling_resistance: float = 0.0

    @classmethod
    def of(cls, target, *, actuated=None, spec=None, lock=(), drive=None, rolling_resistance=0.0) -> "RobotSource":
        """A source from :func:`shapeplan.load`'s arguments (a lock mapping, a name or a list of names)."""
        if isinstance(actuated, str):
            actuated = (actuated,)
        items = lock.items() if isinstance(lock, Mapping) else (lock or ())
        return cls(str(target), None if actuated is None else tuple(actuated), None if spec is None else str(spec),
                   tuple(sorted((str(k), float(v)) for k, v in items)), drive, rolling_resistance)

    def load(self):
        """The System (:func:`shapeplan.load`)."""
        from ...model.loading import load

        return load(self.target, actuated=self.actuated, spec=self.spec, lock=dict(self.lock), drive=self.drive,
                    rolling_resistance=self.rolling_resistance)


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


def run_length(plan, duration: float | None = None, laps: int = LAPS) -> float:
    """Simulated time [s]: ``duration``, else ``laps`` laps of a periodic plan, else the whole plan."""
    if duration is not None:
        return float(duration)
    return laps * plan.duration if plan.periodic else float(plan.t[-1] - plan.t[0])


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
