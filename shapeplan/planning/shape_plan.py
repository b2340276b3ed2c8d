"""``ShapePlan``: the result of a planner, with its errors, saved to and loaded from ``.npz``."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..model.plane_poses import in_plane, plan_poses, plane_configurations
from .record_file import load_record, save_record

__all__ = ["ShapePlan", "PlanStatus", "saved_motion", "require_plan"]

#: What a two-wheeler's plan in the plane adds to :meth:`ShapePlan.summary`.
PLANE_SUMMARY = ("drive", "track_m", "wheels", "max_wheel_torque_nm", "max_yaw_rate_rad_s", "side_slip_m")

_ARRAYS = ("t", "q_s", "dq_s", "ddq_s", "q_x", "dq_x", "ddq_x", "y_desired", "dy_desired", "y_planned", "y_internal", "tau", "K")


class PlanStatus(str, Enum):
    """How a planner ended (the same for both methods; its own status code stays in ``status``)."""

    #: The planner met its tolerance.
    CONVERGED = "converged"
    #: It stopped at its iteration limit (chord iterations, coefficient passes or evaluations).
    ITERATION_LIMIT = "iteration_limit"
    #: The solver reported a failure of another kind.
    FAILED = "failed"


@dataclass(frozen=True, eq=False)
class ShapePlan:
    """A planned shape trajectory and what it does to the robot.

    Arrays are time-major: N samples of the plan's time grid.

    Attributes:
        robot: Robot name.
        motion: Name of the desired motion.
        method: ``"exact"`` or ``"paper"``.
        t: Time grid [s], (N,). Includes pre- and post-actuation for ``exact`` (t < 0, t > duration).
        q_s, dq_s, ddq_s: Planned shape and its true time derivatives, (N, m), [rad], [rad/s], [rad/s^2].
        q_x, dq_x, ddq_x: External variables produced by the planned shape (decoupled coordinates), (N, m).
        y_desired: Desired output [m], (N, p).
        dy_desired: Desired output velocity [m/s], (N, p).
        y_planned: Output the planned shape produces through the dynamics (eq. 18 with the true
            derivatives, integrated twice from the desired initial state) [m], (N, p): the physical plan.
        y_internal: The optimiser's own planned output (eq. 18 with the maps' derivatives) [m], (N, p).
        tau: Input torques from inverse dynamics along the plan [N m] (or [N]), (N, m).
        K: The paper's maps (K_q, K_q̇, K_q̈), (3, m, m); empty for ``exact``.
        rmse_m, max_error_m: Physical error ``|y_planned − y_desired|``: RMS and max over the grid [m].
        internal_rmse_m, internal_max_error_m: Same for y_internal (the paper's reported number) [m].
        max_shape_rad: Peak ``|q_s|`` [rad].
        max_torque: Peak ``|tau|`` [N m] (or [N]).
        success: Whether the planner converged.
        message: Solver message.
        status: The solver's own status code (scipy's for ``paper``; 0/1 for ``exact``).
        iterations: Iterations (chord iterations or function evaluations).
        plan_time_s: Wall time of planning [s].
        duration: Duration of the desired motion [s]; it runs on [0, duration].
        periodic: Whether the plan is periodic.
        outcome: How the planner ended (:class:`PlanStatus`); plans saved before it existed
            load with the outcome their ``success`` implies.
    """

    robot: str
    motion: str
    method: str
    t: np.ndarray
    q_s: np.ndarray
    dq_s: np.ndarray
    ddq_s: np.ndarray
    q_x: np.ndarray
    dq_x: np.ndarray
    ddq_x: np.ndarray
    y_desired: np.ndarray
    dy_desired: np.ndarray
    y_planned: np.ndarray
    y_internal: np.ndarray
    tau: np.ndarray
    K: np.ndarray
    rmse_m: float
    max_error_m: float
    internal_rmse_m: float
    internal_max_error_m: float
    max_shape_rad: float
    max_torque: float
    success: bool
    message: str
    status: int
    iterations: int
    plan_time_s: float
    duration: float
    periodic: bool
    extra: dict = field(default_factory=dict)
    outcome: PlanStatus | None = None

    def __post_init__(self):
        outcome = self.outcome
        if outcome is None:
            outcome = PlanStatus.CONVERGED if self.success else PlanStatus.ITERATION_LIMIT
        object.__setattr__(self, "outcome", PlanStatus(outcome))  # a file stores its value

    @property
    def q(self) -> np.ndarray:
        """Full planned state in the System's coordinates ``[q_x, q_s]``, (N, n)."""
        return np.hstack([self.q_x, self.q_s])

    @property
    def dq(self) -> np.ndarray:
        return np.hstack([self.dq_x, self.dq_s])

    @property
    def ddq(self) -> np.ndarray:
        return np.hstack([self.ddq_x, self.ddq_s])

    #: What :meth:`sample` returns: the columns a controller follows.
    SAMPLED = ("q_s", "dq_s", "dq_x", "tau", "y", "dy")

    def sample(self, times) -> dict[str, np.ndarray]:
        """The plan at ``times`` [s] (K,), by linear interpolation of its grid.

        A periodic plan wraps around its lap; any other holds its first and last samples outside
        its grid. Returns ``{"q_s", "dq_s", "dq_x", "tau", "y", "dy"}``: the planned shape [rad],
        its rate [rad/s], the external rates, the feed-forward inputs [N m or N], and the desired
        output [m] and its velocity [m/s], each (K, columns).
        """
        t = np.asarray(times, float)
        if self.periodic:
            t = self.t[0] + np.mod(t - self.t[0], self.duration)
        columns = (self.q_s, self.dq_s, self.dq_x, self.tau, self.y_desired, self.dy_desired)
        return {key: np.stack([np.interp(t, self.t, arr[:, k]) for k in range(arr.shape[1])], axis=1)
                for key, arr in zip(self.SAMPLED, columns)}

    def table(self, dt: float = 0.002, system=None) -> dict[str, np.ndarray]:
        """The plan at the period ``dt`` [s] (default the control period) over its whole grid, by column.

        The values are :meth:`sample`'s: the plan's own interpolation, the one the
        :class:`~shapeplan.loop.controller.Controller` follows, so a controller fed this table sees
        what ``simulate`` does. Columns, each (K,), named with their unit: ``t [s]``, the desired
        output ``y_x [m]``… and its velocity ``dy_x [m/s]``…, the planned shape and its rate, the
        external rates, the feed-forward inputs; with ``system`` (the plan's System) the shape and
        external columns carry their coordinates' names and units, and each URDF joint an input
        acts on gets its effort column (:meth:`~shapeplan.model.system.System.urdf_efforts`, at
        the planned state of each row).
        """
        from ..validation import positive_number

        dt = positive_number(dt, "dt", "[s]")
        steps = int(np.floor((self.t[-1] - self.t[0]) / dt * (1 + 1e-12)))
        times = self.t[0] + dt * np.arange(steps + 1)
        ref = self.sample(times)
        axes = list(self.extra.get("output_axes", [])) or [str(k) for k in range(ref["y"].shape[1])]
        shape, external, inputs, units = _plan_names(self, system)
        columns = {"t [s]": times}
        columns.update({f"y_{a} [m]": ref["y"][:, k] for k, a in enumerate(axes)})
        columns.update({f"dy_{a} [m/s]": ref["dy"][:, k] for k, a in enumerate(axes)})
        columns.update({f"{name} [{unit}]": ref["q_s"][:, k] for k, (name, unit) in enumerate(shape)})
        columns.update({f"d{name} [{unit}/s]": ref["dq_s"][:, k] for k, (name, unit) in enumerate(shape)})
        columns.update({f"d{name} [{unit}/s]": ref["dq_x"][:, k] for k, (name, unit) in enumerate(external)})
        columns.update({f"tau_{name} [{unit}]": ref["tau"][:, k] for k, (name, unit) in enumerate(zip(inputs, units))})
        if system is not None:
            columns.update(_effort_columns(self, system, times, ref["tau"]))
        return columns

    def write_table(self, path: str | os.PathLike, dt: float = 0.002, system=None) -> Path:
        """Write :meth:`table` as CSV (one header row with the units); returns the path written."""
        import csv

        columns = self.table(dt, system)
        path = Path(path)
        with path.open("w", newline="", encoding="utf-8") as out:
            writer = csv.writer(out)
            writer.writerow(list(columns))
            writer.writerows(np.column_stack(list(columns.values())).tolist())
        return path

    def configurations(self, system) -> np.ndarray:
        """Pinocchio joint configurations along the plan for playback, (N, nq).

        A two-wheeler's plan in the plane (``extra["drive"] == "differential"``) gives those of
        ``system.differential.model``, the wheels rolled (:mod:`shapeplan.model.plane_poses`).
        """
        if in_plane(self):
            return plane_configurations(system.differential, plan_poses(self.y_desired, self.q_x, self.q_s))
        return system.to_configuration(self.q)

    def summary(self) -> dict:
        """The CLI's JSON record: the planner's verdict and ``message``, the errors, the costs."""
        return {
            "robot": self.robot,
            "motion": self.motion,
            "method": self.method,
            "success": self.success,
            "message": self.message,
            "duration_s": self.duration,
            "rmse_m": self.rmse_m,
            "max_error_m": self.max_error_m,
            "internal_rmse_m": self.internal_rmse_m,
            "internal_max_error_m": self.internal_max_error_m,
            "max_shape_rad": self.max_shape_rad,
            "max_torque": self.max_torque,
            "plan_time_s": self.plan_time_s,
            "iterations": self.iterations,
            **{key: self.extra[key] for key in PLANE_SUMMARY if key in self.extra},
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write the plan to ``path`` (``.npz``); returns the path written."""
        return save_record(self, path, _ARRAYS)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "ShapePlan":
        """Read a plan written by :meth:`save`."""
        return load_record(cls, path, _ARRAYS)


def saved_motion(path) -> str:
    """The motion name stored in a saved plan file (:meth:`ShapePlan.save`), without loading its arrays.

    Raises:
        InputError: ``path`` is not a saved plan (``option="plan"``).
    """
    import json

    try:
        with np.load(path, allow_pickle=False) as data:
            return str(json.loads(str(data["meta"]))["motion"])
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"{path} is not a saved plan ({type(exc).__name__}: {exc}); save one with `shapeplan plan "
                         "... --out FILE.npz`", option="plan") from None


def require_plan(plan, function: str) -> None:
    """InputError (``option="plan"``) unless ``plan`` is a :class:`~shapeplan.planning.shape_plan.ShapePlan`."""
    if not isinstance(plan, ShapePlan):
        raise InputError(f"{function}() takes a ShapePlan (shapeplan.plan(system, trajectory), or ShapePlan.load(path)) "
                         f"as its plan, got {type(plan).__name__}", option="plan")


def _plan_names(plan: ShapePlan, system) -> tuple[list, list, list, list]:
    """(name, unit) of each shape and external coordinate, and the inputs' names and units."""
    m = plan.q_s.shape[1]
    if plan.extra.get("drive") == "differential":  # a two-wheeler's plan in the plane: q_x = (σ, ψ), two wheels
        wheels = list(system.differential.input_names) if system is not None else list(plan.extra.get("wheels", []))
        return [("pitch", "rad")], [("arc_length", "m"), ("heading", "rad")], wheels, ["N m"] * len(wheels)
    if system is None:
        return ([(f"shape_{k}", "rad") for k in range(m)], [(f"external_{k}", "m") for k in range(plan.dq_x.shape[1])],
                [str(k) for k in range(plan.tau.shape[1])], ["N m"] * plan.tau.shape[1])
    unit = lambda name: "m" if system.is_length(name) else "rad"  # noqa: E731
    names = system.coordinates
    return ([(n, unit(n)) for n in names.shape_names], [(n, unit(n)) for n in names.external_names],
            list(names.actuators), [u.replace("·", " ") for u in system.input_units])


def _effort_columns(plan: ShapePlan, system, times: np.ndarray, tau: np.ndarray) -> dict[str, np.ndarray]:
    """Per URDF joint effort columns along the table's rows."""
    q = np.column_stack([np.interp(times, plan.t, column) for column in plan.q.T])
    rows = [system.urdf_efforts(tau[k], q[k]) for k in range(times.size)]
    columns: dict[str, np.ndarray] = {}
    for name, value in rows[0].items():
        if np.ndim(value):
            for i, axis in enumerate("xyz"):
                columns[f"effort_{name}_{axis} [N m]"] = np.array([row[name][i] for row in rows])
        else:
            joint = system.model.getJointId(name) if system.model.existJointName(name) else None
            linear = joint is not None and system.is_length(name)
            columns[f"effort_{name} [{'N' if linear else 'N m'}]"] = np.array([row[name] for row in rows])
    return columns
