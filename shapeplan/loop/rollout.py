"""``Rollout``: a closed-loop simulation's record, saved to and loaded from ``.npz``."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.plane_poses import in_plane, plane_configurations, rollout_poses
from ..planning.record_file import load_record, save_record

__all__ = ["Rollout", "TRACKING_TOLERANCE_M", "VERDICTS", "verdict"]

#: Default tolerance of the "tracked" verdict [m]: the largest error over the judged window (the
#: robustness study's success threshold, the same number).
TRACKING_TOLERANCE_M = 0.02
#: What a closed-loop run did, in the order of how well.
VERDICTS = ("tracked", "balanced but not tracking", "fell")


def verdict(balanced: bool, tail_max_error_m: float | None, tolerance_m: float = TRACKING_TOLERANCE_M) -> str:
    """One of :data:`VERDICTS`: fell; balanced with the judged error within ``tolerance_m`` [m]; or not."""
    if not balanced:
        return "fell"
    ok = tail_max_error_m is not None and math.isfinite(tail_max_error_m) and tail_max_error_m <= tolerance_m
    return "tracked" if ok else "balanced but not tracking"


def fallen(x: np.ndarray, n_x: int, fall_lean: float) -> str | None:
    """How a state ``x = (q, q̇)`` (2n,) ends a run: ``"non-finite"``, ``"lean"`` (a shape past
    ``fall_lean`` [rad]) or None (it goes on). The one fall test of every plant's loop."""
    values = x.tolist()
    lean = max(map(abs, values[n_x : len(values) // 2]))
    if not (math.isfinite(lean) and math.isfinite(sum(values))):
        return "non-finite"
    return "lean" if lean > fall_lean else None


#: What a two-wheeler's run in the plane adds to :meth:`Rollout.summary` (errors over the judged window, and
#: ``cross_track_max_run_m`` over the whole run, pushes included).
PLANE_SUMMARY = ("drive", "cross_track_rmse_m", "cross_track_max_m", "heading_rmse_rad", "along_track_rmse_m",
                 "along_track_max_m", "cross_track_max_run_m", "max_yaw_rate_rad_s")

_ARRAYS = ("t", "q", "dq", "tau", "y", "y_desired", "error", "torque_limit", "saturated_s", "peak_demand")


@dataclass(frozen=True, eq=False)
class Rollout:
    """What the simulated robot did.

    Attributes:
        robot, motion, start: Robot name, motion name, ``"planned"`` or ``"rest"``.
        t: Times [s], (N,), one per control period.
        q, dq: State in the System's coordinates, (N, n).
        tau: Applied inputs (after saturation), (N, m): the input acting from each time on (with
            :attr:`delay_s`, the controller's command of ``delay_s`` earlier).
        y, y_desired: Actual and desired output [m], (N, p).
        error: ``|y − y_desired|`` [m], (N,).
        balanced: False if the robot fell (lean past the limit or a non-finite state).
        fell_at: Time of the fall [s], or None.
        message: What happened, in words.
        rmse_m, max_error_m: Output error over the run [m].
        final_error_m: Error at the end of the run [m].
        settle_time_s: Time after which the error stays below 1 cm [s], or None.
        max_shape_rad: Peak ``|q_s|`` [rad].
        max_torque: Peak ``|tau|`` [N·m] (or [N] for a force input).
        lap: Period of the motion [s] (None if not periodic).
        tail_max_error_m: Largest error over :attr:`tail_window_s` [m].
        tail_window_s: ``[t0, t1]`` [s]: the last lap (periodic motions) or the last 20 % of the run.
        tail_window: ``"last lap"`` or ``"last 20 %"``, what :attr:`tail_window_s` is.
        method: The planner of the plan tracked (``"exact"`` or ``"paper"``).
        duration_s: Simulated time asked for [s] (a fall ends the run earlier, at :attr:`fell_at`).
        sim_wall_s: Wall time of the simulation loop alone [s].
        torque_limit: Saturation used for each input [N·m or N], (m,); inf where none.
        saturated_s: Time each input spent at its limit [s], (m,).
        peak_demand: Largest ``|tau|`` each input's controllers asked for, before saturation
            [N·m or N], (m,).
        tolerance_m: The judged error the ``tracked`` verdict allows [m].
        tail_lean_amplitude_rad: Half the peak-to-peak swing of the largest shape variable over
            the judged window [rad] (a limit cycle shows here).
        tail_output_amplitude_m: Half the peak-to-peak swing of the output error over the judged
            window [m], along its widest axis.
        delay_s: The input delay [s]: each command reached the actuators this long after it was
            computed (:mod:`shapeplan.loop.delay`).
    """

    robot: str
    motion: str
    start: str
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    y: np.ndarray
    y_desired: np.ndarray
    error: np.ndarray
    balanced: bool
    fell_at: float | None
    message: str
    rmse_m: float
    max_error_m: float
    final_error_m: float
    settle_time_s: float | None
    max_shape_rad: float
    max_torque: float
    lap: float | None = None
    tail_max_error_m: float | None = None
    tail_window_s: list | None = None
    tail_window: str = ""
    method: str = ""
    duration_s: float | None = None
    sim_wall_s: float | None = None
    torque_limit: np.ndarray = field(default_factory=lambda: np.zeros(0))
    saturated_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    peak_demand: np.ndarray = field(default_factory=lambda: np.zeros(0))
    extra: dict = field(default_factory=dict)
    tolerance_m: float = TRACKING_TOLERANCE_M
    tail_lean_amplitude_rad: float | None = None
    tail_output_amplitude_m: float | None = None
    delay_s: float = 0.0

    @property
    def verdict(self) -> str:
        """``"tracked"``, ``"balanced but not tracking"`` or ``"fell"`` (:func:`verdict`)."""
        return verdict(self.balanced, self.tail_max_error_m, self.tolerance_m)

    @property
    def tracked(self) -> bool:
        """Balanced, with the largest error over the judged window within :attr:`tolerance_m`."""
        return self.verdict == "tracked"

    def configurations(self, system) -> np.ndarray:
        """Pinocchio joint configurations for playback, (N, nq).

        A two-wheeler's run in the plane (``extra["drive"] == "differential"``) gives those of
        ``system.differential.model``, the wheels rolled (:mod:`shapeplan.model.plane_poses`).
        """
        if in_plane(self):
            return plane_configurations(system.differential, rollout_poses(self.t, self.q, self.dq))
        return system.to_configuration(self.q)

    def summary(self) -> dict:
        """The CLI's JSON record: the verdict, what happened (``message``, ``fell_at_s``), the errors and the costs."""
        return {
            "robot": self.robot, "motion": self.motion, "method": self.method, "start": self.start,
            "balanced": self.balanced, "tracked": self.tracked, "verdict": self.verdict,
            "tolerance_m": self.tolerance_m, "message": self.message, "fell_at_s": self.fell_at,
            "duration_s": self.duration_s, "rmse_m": self.rmse_m, "max_error_m": self.max_error_m,
            "final_error_m": self.final_error_m, "tail_max_error_m": self.tail_max_error_m,
            "tail_window_s": self.tail_window_s, "tail_window": self.tail_window,
            "settle_time_s": self.settle_time_s, "max_shape_rad": self.max_shape_rad, "max_torque": self.max_torque,
            "sim_wall_s": self.sim_wall_s,
            "torque_limit": [float(x) if np.isfinite(x) else None for x in self.torque_limit],
            "saturated_s": [float(x) for x in self.saturated_s], "peak_demand": [float(x) for x in self.peak_demand],
            "tail_lean_amplitude_rad": self.tail_lean_amplitude_rad,
            "tail_output_amplitude_m": self.tail_output_amplitude_m, "delay_s": self.delay_s,
            **{key: self.extra[key] for key in PLANE_SUMMARY if key in self.extra},
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write the rollout to ``path`` (``.npz``); returns the path written."""
        return save_record(self, path, _ARRAYS)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Rollout":
        """Read a rollout written by :meth:`save`."""
        return load_record(cls, path, _ARRAYS)
