"""The engines of a robustness study: worker processes on this machine, or a Dask cluster.

Each engine yields one finished line per trial index, in the order the trials complete, and
turns a worker that dies, or a trial still running after its timeout, into an error line
(:func:`~.trials.error_record`) so that the study goes on:

- :func:`embedded_engine`: one :class:`concurrent.futures.ProcessPoolExecutor` of one process per
  worker (started with ``spawn``), so that a worker that dies or hangs costs only its own trial;
- :func:`dask_engine`: an existing Dask cluster (:func:`dask_client`; ``pip install
  'shapeplan[dask]'``), whose workers must be able to import shapeplan and read the robot. Its
  trial functions are pickled by reference, so they live at module level here.

Every worker plans and simulates on one thread (the workers are the parallelism) and plans the
study's motions before its first trial, so a trial's timeout is charged to the trial alone.
"""

from __future__ import annotations

import os
import signal
import time
from collections import deque
from collections.abc import Iterator, Sequence

from ...errors import InfrastructureError, InputError
from .nominal import prepare
from .study import Study
from .trials import error_record, run_trial

__all__ = [
    "NO_WORKER_S",
    "POLL_S",
    "WARM_UP_S",
    "RESTART_TIMEOUT_S",
    "CONNECT_TIMEOUT_S",
    "usable_cores",
    "embedded_engine",
    "import_distributed",
    "dask_client",
    "dask_engine",
]

#: Seconds a Dask cluster may be without any worker (or its scheduler without an answer) before the
#: study stops, keeping what it finished.
NO_WORKER_S = 10.0
#: Longest wait between two looks at a Dask cluster's workers [s].
POLL_S = 1.0
#: Time a new worker process may take to start, load the robot and plan, beyond the trial timeout [s].
WARM_UP_S = 60.0
#: Seconds to wait for the restart of a Dask worker stuck in a hung trial (the study goes on after them).
RESTART_TIMEOUT_S = 10.0
#: Seconds to wait for a Dask scheduler to answer, and for its first worker.
CONNECT_TIMEOUT_S = 10.0


def usable_cores() -> int:
    """CPU cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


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


def embedded_engine(study: Study, indices: Sequence[int], workers: int, timeout: float, inject) -> Iterator[dict]:
    """The lines of trials ``indices``, run by ``workers`` processes here, each trial stopped after ``timeout`` [s].

    ``inject``: faults for testing, as :func:`~.trials.run_trial` takes them.
    """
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


def import_distributed():
    """Dask's ``distributed`` module, or InputError (``option="scheduler"``) with the install command."""
    try:
        import distributed
    except ImportError as exc:
        raise InputError("--scheduler needs Dask's distributed package, which is not installed; install it with: "
                         "pip install 'shapeplan[dask]'", option="scheduler") from exc
    return distributed


def dask_client(distributed, address: str, study: Study):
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
        threads, why = 0, "its scheduler does not answer; start it again (`dask scheduler`) and its workers"
    else:
        why = "it has no worker left; start workers"
    now = time.monotonic()
    if threads > 0:
        since[0] = now
    elif now - since[0] >= NO_WORKER_S:
        raise InfrastructureError(f"the Dask cluster at {address} cannot run trials for {now - since[0]:.0f} s: "
                                  f"{why} with `dask worker {address}`")
    return threads


def dask_engine(study: Study, indices: Sequence[int], client, timeout: float, inject) -> Iterator[dict]:
    """The lines of trials ``indices``, run on the cluster of ``client`` (:func:`dask_client`), each trial
    stopped after ``timeout`` [s]; InfrastructureError once the cluster has had no worker for :data:`NO_WORKER_S`.
    """
    distributed = import_distributed()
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
