"""A robustness study's progress on a terminal, as :func:`~.run.run_study`'s ``progress`` callback."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

__all__ = ["ProgressBar"]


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
