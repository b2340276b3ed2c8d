"""How many threads a batched RNEA runs on: the thread policy, measured, in one place.

``SHAPEPLAN_THREADS`` (a positive integer) fixes the number. By default one thread, unless the
batch is large and the cores this process may use are idle: two threads are about 1.8x faster
on an idle 2-core machine and 2.4x *slower* beside two busy processes (benchmarks/plan_speed.py,
its threads table), and CI and users' machines are rarely idle. The cores' load is read from
``/proc/stat`` deltas (the 1-minute load average on the first look, or without ``/proc``).
"""

from __future__ import annotations

import os
import time

import numpy as np

from ..errors import InputError

__all__ = ["rnea_threads", "POOL_SIZE"]

#: Cores this process may run on.
_CORES = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
#: Batches smaller than this always run on one thread. On an idle 2-core machine two threads
#: save about 0.25 µs a sample; on a busy one every parallel call waits for a time slice
#: (measured: 24 ms a call with the cores loaded, against 0.1–1.4 ms on one thread for
#: 64–1024 samples), so only large batches are worth the risk.
_PARALLEL_MIN = 4096
#: Busy fraction of the cores (from /proc/stat since the last look) above which one thread is used.
_BUSY_MAX = 0.25
#: How long a look at the cores' load is trusted [s].
_LOAD_TTL = 0.5


class _CoreLoad:
    """Cheap view of how busy the cores are: /proc/stat deltas, else the 1-minute load average."""

    def __init__(self):
        self._last: tuple[float, float, float] | None = None  # (time, busy ticks, total ticks)
        self._busy = 1.0
        self._checked = -np.inf

    @staticmethod
    def _ticks() -> tuple[float, float] | None:
        """(busy, total) ticks summed over the cores this process may use (not the whole host's)."""
        cpus = {f"cpu{i}" for i in os.sched_getaffinity(0)} if hasattr(os, "sched_getaffinity") else None
        busy = total = 0.0
        try:
            with open("/proc/stat", encoding="ascii") as f:
                for line in f:
                    name, *values = line.split()
                    if not (name.startswith("cpu") and name != "cpu" and (cpus is None or name in cpus)):
                        continue
                    fields = [float(x) for x in values]
                    idle = fields[3] + (fields[4] if len(fields) > 4 else 0.0)  # idle + iowait
                    busy, total = busy + sum(fields) - idle, total + sum(fields)
        except (OSError, ValueError, IndexError):
            return None
        return (busy, total) if total > 0 else None

    def busy_fraction(self) -> float:
        """Fraction of all cores' time spent busy recently, in [0, 1] (1 when unknown)."""
        now = time.monotonic()
        if now - self._checked < _LOAD_TTL:
            return self._busy
        self._checked = now
        ticks = self._ticks()
        if ticks is not None and self._last is not None and ticks[1] > self._last[2] and now - self._last[0] < 5.0:
            self._busy = (ticks[0] - self._last[1]) / (ticks[1] - self._last[2])
        else:  # first look (or no /proc/stat): the load average, per core
            try:
                self._busy = min(1.0, os.getloadavg()[0] / _CORES)
            except OSError:
                self._busy = 1.0
        if ticks is not None:
            self._last = (now, *ticks)
        return self._busy


_LOAD = _CoreLoad()


def rnea_threads(batch: int) -> int:
    """Threads for a batched RNEA of ``batch`` samples.

    ``SHAPEPLAN_THREADS`` (a positive integer) fixes the number. By default one thread,
    unless the batch is large (``>= _PARALLEL_MIN``) and the cores are idle (busy fraction
    below ``_BUSY_MAX``): then as many threads as cores, up to 2. So the default is never
    slower than one thread on a busy machine.
    """
    value = os.environ.get("SHAPEPLAN_THREADS", "").strip()
    if value:
        try:
            threads = int(value)
        except ValueError:
            threads = 0
        if threads < 1:
            raise InputError(f"SHAPEPLAN_THREADS must be a positive integer, got {value!r}; unset it for the default",
                             option="SHAPEPLAN_THREADS")
        return min(threads, POOL_SIZE)
    if batch < _PARALLEL_MIN or _CORES < 2:
        return 1
    return min(2, _CORES) if _LOAD.busy_fraction() < _BUSY_MAX else 1


#: Model copies in each System's pool (an upper bound on the threads).
POOL_SIZE = max(2, _CORES)
