"""Running a robustness study: the trials its file lacks, on an engine, one line appended per trial.

:func:`run_study` checks its options, loads the robot and plans every motion here
(:func:`~.nominal.prepare`), connects to the Dask scheduler when one is given, then opens the study
file (:func:`~.records.open_study_file`) and writes each trial's line as its engine
(:mod:`~shapeplan.loop.robustness.engines`) yields it.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable, Mapping
from pathlib import Path

from ...errors import InfrastructureError, InputError, ShapeplanError
from .engines import dask_client, dask_engine, embedded_engine, import_distributed, usable_cores
from .nominal import prepare
from .records import open_study_file
from .study import Study, checked_integer
from .trials import is_infrastructure

__all__ = ["TRIAL_TIMEOUT_S", "MAX_WORKERS", "MAX_TRIAL_TIMEOUT_S", "run_study"]

#: Default per-trial timeout [s]: far beyond the longest default trial (ballbot figure-8, about 20 s).
TRIAL_TIMEOUT_S = 600.0
#: Most worker processes on this machine.
MAX_WORKERS = 256
#: Longest per-trial timeout accepted [s] (a week).
MAX_TRIAL_TIMEOUT_S = 604800.0

_SCHEDULER = re.compile(r"^(tcp|tls)://[^\s/:]+:\d{1,5}$")


def _checked_engine_options(workers, trial_timeout, scheduler) -> tuple[int, float]:
    """``(workers, trial_timeout [s])`` checked, ``workers`` defaulting to the usable cores; the scheduler
    address checked too (InputError naming the option)."""
    workers = usable_cores() if workers is None else checked_integer(
        workers, "workers", 1, MAX_WORKERS, f": this machine has {usable_cores()} usable cores; use --scheduler for more")
    from ...validation import positive_number

    trial_timeout = positive_number(trial_timeout, "trial_timeout", "[s]")
    if trial_timeout > MAX_TRIAL_TIMEOUT_S:
        raise InputError(f"trial_timeout must be at most {MAX_TRIAL_TIMEOUT_S:g} s (a week), got {trial_timeout:g}",
                         option="trial_timeout")
    if scheduler is not None and not (isinstance(scheduler, str) and _SCHEDULER.match(scheduler)):
        raise InputError(f"scheduler must be a Dask scheduler address tcp://HOST:PORT, got {scheduler!r}",
                         option="scheduler")
    return workers, trial_timeout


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
        inject: Faults to inject, for testing (see :func:`~.trials.run_trial`).

    Returns:
        Every trial line of the study in ``out``, sorted by id (the earlier ones included on resume).

    Raises:
        InputError: A bad option, an unreachable scheduler, or ``out`` holds another study.
        ShapeplanError: ``out`` exists and neither ``resume`` nor ``force`` is given; the robot
            cannot be loaded or a motion cannot be planned (:func:`~.nominal.prepare`).
    """
    if not isinstance(study, Study):
        raise TypeError(f"study must be a shapeplan.loop.robustness.Study, got {type(study).__name__}")
    workers, trial_timeout = _checked_engine_options(workers, trial_timeout, scheduler)
    path = Path(out)
    if path.is_dir():
        raise InputError(f"{path} is a folder; give a file name for the study's lines", option="out")
    if path.exists() and not (resume or force):
        raise ShapeplanError(f"{path} exists; pass --resume to continue its study or --force to start it over")
    prepare(study)
    # the cluster is reached before the file is touched
    client = dask_client(import_distributed(), scheduler, study) if scheduler is not None else None
    try:
        records, fh = open_study_file(path, study, resume)
        with fh:
            done = {r["id"] for r in records if not is_infrastructure(r)}  # resume reruns what the infrastructure lost
            todo = [i for i in range(study.trials) if i not in done]
            engine = (dask_engine(study, todo, client, trial_timeout, inject) if client is not None
                      else embedded_engine(study, todo, workers, trial_timeout, inject))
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
