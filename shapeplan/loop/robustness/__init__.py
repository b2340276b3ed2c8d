"""Monte Carlo robustness studies: a robot's closed loop under drawn model error, noise and pushes.

A study (:class:`~.study.Study`) is ``trials`` independent trials of one robot. Trial ``i`` runs the
motion ``motions[i % len(motions)]`` (a paper motion, or one of the study's own
:data:`~.study.STUDY_MOTIONS`); it plans the motion on the nominal model (once per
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
  window (:func:`~.study.push_window`): inside the motion and at least :data:`~.study.PUSH_RECOVERY_S` before the
  window that ``tail_max_error_m`` measures, so that window judges the recovery.

Every trial may also run with the study's input delay (``Study.delay`` [s], ``simulate(..., delay=)``,
:mod:`shapeplan.loop.delay`), the same for all of them and recorded in each line as ``delay_s``.

**Two-wheelers that steer** (a System with ``differential``) plan and simulate in the plane (``simulate``
dispatches on the plan): their motion by default is ``"figure8-turns"`` (:data:`~.study.TWO_WHEELER_MOTIONS`,
the figure-8 with 1 m turns at 0.5 m/s of issue 18, ``FigureEight.with_turns(radius=1.0, speed=0.5)``),
their push is an impulse (x, y) in any direction of the ground plane, and each line adds the path
follower's ``cross_track_max_m``, ``cross_track_rmse_m``, ``cross_track_max_run_m`` and ``heading_rmse_rad``.
Besides the success rate, their summary counts the trials that stayed balanced with ``cross_track_max_m``
<= ``Study.cross_track_tolerance`` (:data:`~.study.CROSS_TRACK_TOLERANCE_M` unless given). Model error
scales the plant's COM offsets from each joint, so it scales the body's COM height above the axle.

Periodic motions run ``Study.laps`` laps (:data:`~.study.LAPS` unless given) (``tail_max_error_m`` is then the last lap); the others run
the whole plan with pre- and post-actuation. A trial succeeds when the robot stays balanced and
``tail_max_error_m`` <= the study's tolerance (:data:`~.study.SUCCESS_ERROR_M` unless given): the verdict
"tracked" of :func:`shapeplan.loop.rollout.verdict`, as ``simulate`` gives it. These are the definitions of
``benchmarks/robustness.py``, so its numbers and a study's are comparable.

Trial ``i`` of seed ``S`` draws from ``numpy.random.SeedSequence(S, spawn_key=(i,))`` (the ``i``-th
child of ``SeedSequence(S).spawn``): it is the same trial whatever the number of trials, the worker
count or the engine. Each finished trial is one JSON line (:func:`~.trials.run_trial`), appended and flushed
as it completes, so an interrupted study loses only the trials in flight and ``resume`` continues it.

Two engines run the trials: worker processes on this machine (the default, one
:class:`concurrent.futures.ProcessPoolExecutor` of one process per worker, so that a worker that
dies or hangs costs only its own trial), or an existing Dask cluster (``scheduler="tcp://HOST:PORT"``;
``pip install 'shapeplan[dask]'``; its workers must be able to import shapeplan and read the robot).
A worker that dies, or a trial still running after ``trial_timeout``, becomes an error line and the
study goes on.

The package, one module per concept (each imports only those above it in this list):

- :mod:`.study`: the study, its robot and the draws of each trial;
- :mod:`.nominal`: the nominal robot, its controllers and its plans, made once per process;
- :mod:`.trials`: one trial and its JSON line;
- :mod:`.engines`: worker processes on this machine, and a Dask cluster;
- :mod:`.records`: the study file, read back and reopened to resume;
- :mod:`.run`: :func:`~.run.run_study`, the trials a study file lacks, on an engine;
- :mod:`.summary`: what a study found; :mod:`.progress`: a progress bar on a terminal.

Its figure is :func:`shapeplan.view.study_plots.plot_study`, on the view floor.

    >>> from shapeplan.loop.robustness import Study, run_study, summarize
    >>> records = run_study(Study("ballbot", trials=200, seed=0), "ballbot.jsonl")  # doctest: +SKIP
    >>> summarize(records)["success_rate"]  # doctest: +SKIP
"""

from __future__ import annotations

from .engines import NO_WORKER_S, usable_cores
from .nominal import Nominal, loaded, nominal, nominal_plan, prepare, study_plan
from .progress import ProgressBar
from .records import read_records
from .run import MAX_TRIAL_TIMEOUT_S, MAX_WORKERS, TRIAL_TIMEOUT_S, run_study
from .study import (
    CONTROL_PERIOD_S,
    CROSS_TRACK_TOLERANCE_M,
    LAPS,
    MAX_TRIALS,
    MISMATCH,
    MOTIONS,
    NOISE_MAX,
    PUSH_MAX,
    PUSH_MIN_FRACTION,
    PUSH_RECOVERY_S,
    STUDY_MOTIONS,
    SUCCESS_ERROR_M,
    TWO_WHEELER_MOTIONS,
    RobotSource,
    Study,
    TrialInputs,
    draw,
    is_two_wheeler,
    push_window,
    run_length,
    study_motion,
    trial_rng,
)
from .summary import summarize, summary_lines
from .trials import (
    CROSS_TRACK_FIELDS,
    ERROR_KINDS,
    FALL_CAUSES,
    INFRASTRUCTURE_KINDS,
    error_record,
    is_infrastructure,
    run_trial,
)

__all__ = [
    "MOTIONS",
    "STUDY_MOTIONS",
    "TWO_WHEELER_MOTIONS",
    "CROSS_TRACK_TOLERANCE_M",
    "CROSS_TRACK_FIELDS",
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
    "study_motion",
    "is_two_wheeler",
    "trial_rng",
    "run_length",
    "push_window",
    "run_trial",
    "run_study",
    "read_records",
    "summarize",
    "summary_lines",
    "usable_cores",
    "ProgressBar",
]
