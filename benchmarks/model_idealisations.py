"""How much the bundled ballbot model's idealisations matter for the bundled motions.

An exact plan (``shapeplan plan ballbot circle``: physical error ~1e-11 m) is exact *within the
model* of robots/ballbot, whose idealisations are

(a) the motor torques act about the gimbal's axes (motor_x about world y, the lean_y axis;
    motor_y about the once-rotated x, the lean_x axis), where a real ballbot's drive turns the
    ball about axes fixed in the body;
(b) the lean is two revolute joints, y then x (x then y is an equally valid model);
(c) the body cannot yaw.

Every motion is planned exactly on the bundled model, and the plan is run through *judges*,
models that each lift one idealisation (the plan's coordinates go to a judge's by joint name:
the same joint values, a free yaw starting at 0):

* ``(b) lean x then y``: tests/fixtures/idealisations/ballbot_lean_xy.urdf, the bundled file with
  the two lean joints swapped, and the bundled sidecar;
* ``(a) body-fixed axes``: the bundled model, each motor a couple between ball and body about the
  body axis its lean joint has upright (:class:`BodyFixedTorques`);
* ``(c) free yaw``: tests/fixtures/idealisations/ballbot_free_yaw.urdf, a free bearing about the
  vertical between the ball centre and the lean, the torques as the sidecar declares them;
* ``(a)+(c) free yaw, body-fixed axes``: the same bearing with the torques about body-fixed axes,
  which then turn the yaw too: a ballbot without a yaw drive.

The numbers (:func:`measure`), per motion:

* **plan difference** (b): the exact plans on the two lean orders compared sample by sample: the
  largest difference of the lean joints' angles [rad], of the body's tilt (the angle between the
  two bodies' z axes, which place the centre of mass) [rad], of its orientation (tilt and yaw)
  [rad] and of the feed-forward torques [N m]; both plans' physical errors;
* **lean-following** [m] (:func:`lean_following`): the plan's lean, with its true derivatives,
  imposed on the judge, which then gives the external acceleration and the torques at every
  sample; the output acceleration integrated twice from the desired initial state; the largest
  ``|y - y_d|`` over the plan. Through the bundled model this is the planner's own physical error;
* **open loop T s** [m] (:func:`open_loop`): the judge integrated (classical Runge-Kutta, 2 ms, the
  planned torques interpolated at every stage) for T seconds under the planned feed-forward
  torques alone, from the plan's state every 2 s along the plan; the largest
  ``|y - y_d|`` over all windows. The body is an inverted pendulum: any difference grows like
  ``e^(p t)``, p the open-loop rate (printed), so the windows are short;
* **closed loop** [m] (:func:`closed_loop`): the plan tracked by its Controller (designed on the
  bundled model, which reads the lean joints and knows no yaw) with the judge as the plant, RK4 at
  the 2 ms control period with the inputs held, from the plan's initial state over two laps of a
  periodic motion or the whole plan; the largest distance from the same run on the bundled model,
  whose own tracking error (the loop's discretisation) is the baseline;
* **yaw**: the largest yaw angle the closed loop reaches on a free-yaw judge [deg], and the torque
  a drive on the free yaw must apply to hold it at 0 along the plan [N m] (:func:`yaw_drive_torque`):
  what the bundled model's no-yaw constraint supplies.

    python benchmarks/model_idealisations.py [--motions circle line] [--output FILE] [--json]

Exit code 0 when every exact plan is exact within its own model (physical error < 1e-9 m on both
lean orders), 1 otherwise; a judge on which the closed loop falls is a result, reported as such.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline
from scipy.linalg.lapack import dposv

import shapeplan
from shapeplan.loop.control import design_controllers
from shapeplan.loop.controller import Controller
from shapeplan.loop.plant import Plant
from shapeplan.model.system import System
from shapeplan.planning.planner import InitialStateWarning, evaluate_output
from shapeplan.planning.shape_plan import ShapePlan
from shapeplan.planning.trajectories import Trajectory, paper_motion

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures" / "idealisations"
#: The bundled ballbot with the lean in the other order, x then y (idealisation b).
LEAN_XY = FIXTURES / "ballbot_lean_xy.urdf"
#: The bundled ballbot with a free yaw bearing between the ball centre and the lean (idealisation c).
FREE_YAW = FIXTURES / "ballbot_free_yaw.urdf"
#: The bundled motions, in the order of the report.
MOTIONS = ("circle", "figure8", "join-circle-leave", "line", "waypoints")
#: Control period and open-loop step [s].
CONTROL_PERIOD = 0.002
#: Open-loop windows [s], and the spacing of their starts along the plan [s].
OPEN_LOOP_HORIZONS = (1.0, 2.0)
OPEN_LOOP_SPACING = 2.0
#: Laps of a periodic motion in the closed loop.
LAPS = 2
#: The link the lean turns and the ball the motors drive.
BODY, BALL = "body", "ball"
#: Largest physical error [m] an exact plan may have within its own model.
EXACT_M = 1e-9


def coordinate_map(source: System, target: System) -> np.ndarray:
    """``L`` (n_target, n_source) with ``q_target = L q_source`` for the same joint values.

    Independent coordinates are matched by joint name; a coordinate the source does not have
    (a free yaw) is 0, one the target does not have is dropped. Both Systems must have their
    upright equilibrium at the zero configuration (the bundled ballbot and its variants do).
    """
    for system in (source, target):
        if np.abs(system.coordinates.r_eq).max(initial=0.0) > 0:
            raise ValueError(f"{system.name}: the equilibrium is not at the zero configuration")
    names_s, names_t = source.coordinates.independent, target.coordinates.independent
    S = np.array([[float(a == b) for b in names_s] for a in names_t])
    return target.coordinates.T @ S @ np.linalg.inv(source.coordinates.T)


class BodyFixedTorques:
    """The actuation ``F(q)`` (n, m) of a System whose motors turn the ball about axes fixed in the body.

    Motor j is a couple between ball and body about the unit axis ``u_j`` fixed in the body: the
    axis its lean joint has at the upright pose, read from the System's own actuation there. On the
    body, ``-τ_j R(q) u_j`` acts through the body's angular Jacobian; on the ball, ``+τ_j R(q) u_j``
    acts through rolling, whose angular velocity ``(-ẏ/r, ẋ/r, 0)`` is the ball's angular Jacobian at
    the upright pose (the model's ball rotation is a surrogate away from it, its kinetic energy is
    not). The couple's vertical part on the ball, a spin, is outside the model. Upright, ``F`` is
    the System's own (``System.F``). Leaning, the body's axes leave the gimbal's by the lean
    angles: the generalized forces on the lean and the ball change at second order in the lean,
    and the couple on the body gains a first-order part about the gimbal's yaw axis, which the
    no-yaw constraint (or a free yaw's inertia) takes.

    Args:
        system: A System whose actuation acts between the ball and the body's lean joints.
        body, ball: Names of the body's and the ball's links.
    """

    def __init__(self, system: System, body: str = BODY, ball: str = BALL):
        self.system = system
        model = system.model
        self._model, self._data = model, model.createData()
        self._body = model.getFrameId(body)
        upright = system.configuration(np.zeros(system.n))
        J_body, R = self._body_jacobian(upright)
        ball_data = model.createData()
        #: The rolling ball's angular velocity per joint velocity, (3, nv).
        self.ball_jacobian = pin.computeFrameJacobian(model, ball_data, upright, model.getFrameId(ball),
                                                      pin.LOCAL_WORLD_ALIGNED)[3:].copy()
        axes = -J_body @ system.B_full  # the input's torque on the body is -u_j per unit input
        norms = np.linalg.norm(axes, axis=0)
        if not np.allclose(norms, 1.0, atol=1e-12):
            raise ValueError(f"{system.name}: the inputs are not unit torques about axes of {body} ({norms})")
        #: The motors' axes in the body's frame, (3, m).
        self.axes = R.T @ axes

    def _body_jacobian(self, configuration: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The body's angular Jacobian (3, nv) in world axes and its rotation (3, 3)."""
        J = pin.computeFrameJacobian(self._model, self._data, configuration, self._body, pin.LOCAL_WORLD_ALIGNED)
        return J[3:], pin.updateFramePlacement(self._model, self._data, self._body).rotation

    def world_axes(self, q: np.ndarray) -> np.ndarray:
        """The motors' axes in world axes at ``q`` (n,), (3, m)."""
        return self._body_jacobian(self.system.configuration(q))[1] @ self.axes

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """``F(q)`` (n, m) at the state ``q`` (n,): generalized force per input."""
        J_body, R = self._body_jacobian(self.system.configuration(q))
        return self.system.P.T @ ((self.ball_jacobian - J_body).T @ (R @ self.axes))


class Judge:
    """A model a plan of the bundled ballbot is run through.

    Args:
        key: Its name in :func:`judges` and the JSON output.
        label: How the report names it.
        system: Its System.
        plan_system: The System the plans are made on (the bundled ballbot).
        actuation: ``q -> F(q)`` (n_judge, m) in the judge's coordinates; None for the System's own
            constant ``F`` (then :meth:`step` is :meth:`Plant.step <shapeplan.loop.plant.Plant.step>`).
    """

    def __init__(self, key: str, label: str, system: System, plan_system: System,
                 actuation: Callable[[np.ndarray], np.ndarray] | None = None):
        self.key, self.label, self.system, self.actuation = key, label, system, actuation
        #: Plan coordinates to the judge's, (n_judge, n), and back, (n, n_judge).
        self.into, self.back = coordinate_map(plan_system, system), coordinate_map(system, plan_system)
        self.plant = Plant(system)
        #: Indices of the judge's coordinates the plan does not have (a free yaw).
        self.extra = tuple(int(i) for i in np.flatnonzero(np.abs(self.into).sum(axis=1) == 0))
        #: Indices of the judge's lean coordinates (its shape variables but a free yaw).
        self.lean = tuple(i for i in range(system.n_x, system.n) if i not in self.extra)

    def acceleration(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``q̈`` (n_judge,) at the judge's state ``q``, ``q̇`` (n_judge,) under the inputs ``tau`` (m,)."""
        if self.actuation is None:
            return self.plant.acceleration(q, dq, tau)
        M, h = self.plant.mass_and_bias(q, dq)
        # LAPACK's Cholesky solve directly, as Plant.acceleration: numpy's solve costs more than the dynamics
        _, acceleration, info = dposv(M, self.actuation(q) @ tau - h)
        if info != 0:
            raise np.linalg.LinAlgError(f"the inertia matrix of {self.system.name} is not positive definite here")
        return acceleration

    def step(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """One classical Runge-Kutta step of ``h`` [s] with ``tau`` (m,) held, in the judge's coordinates."""
        if self.actuation is None:
            return self.plant.step(q, dq, tau, h)
        return rk4(self.acceleration, q, dq, np.broadcast_to(tau, (3, tau.size)), h)


def rk4(acceleration, q, dq, tau: np.ndarray, h: float):
    """One classical Runge-Kutta step of ``h`` [s] of ``q̈ = acceleration(q, q̇, τ)``; returns ``(q, q̇)``.

    ``tau`` (3, m) holds the inputs at the step's start, middle and end (the same row three times
    for inputs held over the step).
    """
    k1v, k1a = dq, acceleration(q, dq, tau[0])
    k2v = dq + 0.5 * h * k1a
    k2a = acceleration(q + 0.5 * h * k1v, k2v, tau[1])
    k3v = dq + 0.5 * h * k2a
    k3a = acceleration(q + 0.5 * h * k2v, k3v, tau[1])
    k4v = dq + h * k3a
    k4a = acceleration(q + h * k3v, k4v, tau[2])
    return (q + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v), dq + h / 6 * (k1a + 2 * k2a + 2 * k3a + k4a))


def judges(system: System) -> dict[str, Judge]:
    """The judges of the report by key, the bundled model itself (the baseline) first."""
    lean_xy, free_yaw = shapeplan.load(LEAN_XY), shapeplan.load(FREE_YAW)
    return {judge.key: judge for judge in (
        Judge("bundled", "bundled model (baseline)", system, system),
        Judge("lean_xy", "(b) lean x then y", lean_xy, system),
        Judge("body_fixed", "(a) body-fixed axes", system, system, BodyFixedTorques(system)),
        Judge("free_yaw", "(c) free yaw", free_yaw, system),
        Judge("free_yaw_body_fixed", "(a)+(c) free yaw, body-fixed axes", free_yaw, system,
              BodyFixedTorques(free_yaw)),
    )}


def exact_plan(system: System, trajectory: Trajectory) -> ShapePlan:
    """The exact plan (a moving start is the motion's, not a fault here)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        return shapeplan.plan(system, trajectory)


def torque_spline(plan: ShapePlan) -> Callable[[np.ndarray], np.ndarray]:
    """The planned torques (K, m) at times (K,) [s] of the plan, a cubic spline of its grid (periodic: wrapped)."""
    if plan.periodic:
        spline = CubicSpline(plan.t, plan.tau, bc_type="periodic")
        t0, lap = float(plan.t[0]), plan.duration
        return lambda t: spline(t0 + (t - t0) % lap)
    return CubicSpline(plan.t, plan.tau)


# ------------------------------------------------------------------ the measures
def body_rotation(system: System, q: np.ndarray, data=None) -> np.ndarray:
    """The body's orientation (3, 3) in world axes at the state ``q`` (n,)."""
    model = system.model
    data = model.createData() if data is None else data
    fid = model.getFrameId(BODY)
    pin.forwardKinematics(model, data, system.configuration(q))
    return pin.updateFramePlacement(model, data, fid).rotation.copy()


def plan_difference(system: System, plan: ShapePlan, judge: Judge, other: ShapePlan) -> dict:
    """The exact plans on ``system`` (``plan``) and on the judge's model (``other``), sample by sample.

    Returns the largest differences over the common grid: ``lean_rad``, of the lean joints' angles;
    ``tilt_rad``, of the body's z axis (its tilt, which places the centre of mass); ``rotation_rad``,
    of the body's orientation (its tilt and its yaw); ``torque_Nm``, of the feed-forward torques.
    """
    if plan.t.shape != other.t.shape or np.abs(plan.t - other.t).max() > 1e-9:
        raise ValueError("the two plans have different time grids")
    nx = system.n_x
    lean = np.abs(other.q @ judge.back.T - plan.q)[:, nx:].max()
    data, data_j = system.model.createData(), judge.system.model.createData()
    tilt = rotation = 0.0
    for q, q_j in zip(plan.q, other.q):
        R, R_j = body_rotation(system, q, data), body_rotation(judge.system, q_j, data_j)
        tilt = max(tilt, float(np.arccos(np.clip(R[:, 2] @ R_j[:, 2], -1.0, 1.0))))
        rotation = max(rotation, float(np.linalg.norm(pin.log3(R.T @ R_j))))
    return {"lean_rad": float(lean), "tilt_rad": tilt, "rotation_rad": rotation,
            "torque_Nm": float(np.abs(other.tau - plan.tau).max())}


def lean_following(judge: Judge, plan: ShapePlan) -> float | None:
    """Largest ``|y - y_d|`` [m] over the plan when its lean is imposed on the judge.

    At every sample the plan's shape, with its true derivatives, is put into the judge's equations
    of motion ``M q̈ + h = F τ``, whose unknowns are then the external acceleration and the torques
    (n equations, n_x + m = n unknowns); the output acceleration ``C_x q̈_x + C_s q̈_s`` is integrated
    twice from the desired initial state, as the planner judges its own plans
    (:func:`~shapeplan.planning.planner.evaluate_output`). None for a judge with coordinates the
    plan does not have (a free yaw, which is not planned).
    """
    if judge.extra:
        return None
    system, nx = judge.system, judge.system.n_x
    q, dq, ddq = (plan.q @ judge.into.T, plan.dq @ judge.into.T, plan.ddq @ judge.into.T)
    M, h = system.mass_matrix(q), system.bias(q, dq)
    F = np.broadcast_to(system.F, (q.shape[0], *system.F.shape)) if judge.actuation is None \
        else np.stack([judge.actuation(row) for row in q])
    lhs = np.concatenate([M[:, :, :nx], -F], axis=2)
    rhs = -(np.einsum("nij,nj->ni", M[:, :, nx:], ddq[:, nx:]) + h)
    ddq_x = np.linalg.solve(lhs, rhs[..., None])[:, :nx, 0]
    acceleration = ddq_x @ system.C_x.T + ddq[:, nx:] @ system.C_s.T
    return evaluate_output(plan.t, acceleration, plan.y_desired, plan.dy_desired)[3]


def open_loop(judge: Judge, plan: ShapePlan, trajectory: Trajectory, horizons=OPEN_LOOP_HORIZONS,
              spacing: float = OPEN_LOOP_SPACING, h: float = CONTROL_PERIOD) -> dict[float, float]:
    """Largest ``|y - y_d|`` [m] within each horizon [s] of open-loop runs under the planned torques.

    A run starts from the plan's state at every ``spacing`` [s] of its grid (over one lap of a
    periodic plan; while the longest horizon fits in any other) and integrates the judge by
    classical Runge-Kutta with the step ``h`` [s], the planned torques (:func:`torque_spline`) at
    every stage's own time. Returns ``{horizon: largest error over all runs}``; inf once a run
    is no longer finite.
    """
    tau_at = torque_spline(plan)
    grid = float(plan.t[1] - plan.t[0])
    stride = max(1, int(round(spacing / grid)))
    longest = max(horizons)
    end = plan.t[0] + plan.duration - 1e-9 if plan.periodic else plan.t[-1] - longest + 1e-9
    starts = [i for i in range(0, plan.t.size, stride) if plan.t[i] <= end]
    steps = int(round(longest / h))
    worst = dict.fromkeys(horizons, 0.0)
    for i in starts:
        q, dq, t = judge.into @ plan.q[i], judge.into @ plan.dq[i], float(plan.t[i])
        tau = tau_at(t + 0.5 * h * np.arange(2 * steps + 1))  # at every step's start, middle and end
        Q = np.empty((steps + 1, q.size))
        Q[0] = q
        for k in range(steps):
            q, dq = rk4(judge.acceleration, q, dq, tau[2 * k : 2 * k + 3], h)
            if not np.all(np.isfinite(q)) or np.abs(q[list(judge.lean)]).max() > np.pi / 2:
                Q[k + 1 :] = np.nan  # fallen past the lean joints' limits: the run is over
                break
            Q[k + 1] = q
        times = t + h * np.arange(steps + 1)
        finite = np.all(np.isfinite(Q), axis=1)
        error = np.full(steps + 1, np.inf)
        error[finite] = np.linalg.norm(judge.system.output(Q[finite]) - trajectory.evaluate(times[finite], 0), axis=1)
        for horizon in horizons:
            worst[horizon] = max(worst[horizon], float(error[: int(round(horizon / h)) + 1].max()))
    return worst


def closed_loop(judge: Judge, plan_system: System, plan: ShapePlan, trajectory: Trajectory, controllers,
                laps: int = LAPS, dt: float = CONTROL_PERIOD, fall_lean: float = 0.5) -> dict:
    """The plan tracked by its Controller with the judge as the plant, from the plan's initial state.

    The Controller (of ``plan_system``, with ``controllers``) reads the plan's coordinates of the
    judge's state (by joint name: a free yaw is not read) every ``dt`` [s]; its inputs are held
    over the period. The run covers ``laps`` laps of a periodic plan, the whole plan otherwise,
    and ends early when a lean passes ``fall_lean`` [rad].

    Returns ``t`` (K,) [s], ``y`` (K, p) the output [m], ``error`` (K,) ``|y - y_d|`` [m],
    ``yaw`` (K,) the free coordinate [rad] (zeros without one) and ``fell_at`` (the time [s] of the
    fall, None when it stayed balanced).
    """
    controller = Controller(plan_system, plan, control_period=dt, controllers=controllers)
    controller.reset(float(plan.t[0]))
    duration = laps * plan.duration if plan.periodic else float(plan.t[-1] - plan.t[0])
    steps = int(round(duration / dt))
    q, dq = judge.into @ plan.q[0], judge.into @ plan.dq[0]
    Q = np.empty((steps + 1, q.size))
    times = float(plan.t[0]) + dt * np.arange(steps + 1)
    balanced, k = True, 0
    for k in range(steps + 1):
        Q[k] = q
        if not np.all(np.isfinite(q)) or np.abs(q[list(judge.lean)]).max() > fall_lean:
            balanced = False
            break
        if k == steps:
            break
        tau = controller.step_coordinates(times[k], judge.back @ q, judge.back @ dq)
        q, dq = judge.step(q, dq, tau, dt)
    Q, times = Q[: k + 1], times[: k + 1]
    finite = np.all(np.isfinite(Q), axis=1)
    y = np.full((Q.shape[0], judge.system.C.shape[0]), np.nan)
    y[finite] = judge.system.output(Q[finite])
    yaw = Q[:, judge.extra[0]] if judge.extra else np.zeros(times.size)
    return {"t": times, "y": y, "error": np.linalg.norm(y - trajectory.evaluate(times, 0), axis=1),
            "yaw": yaw, "fell_at": None if balanced else float(times[-1])}


def yaw_drive_torque(judge: Judge, plan: ShapePlan) -> np.ndarray:
    """The torque [N m] a drive on the judge's free yaw must apply to hold it at 0 along the plan, (N,).

    The judge's equations of motion at the planned state and acceleration (its yaw at rest at 0):
    what they need on the yaw coordinate, less what the torques give it (nothing with the
    sidecar's torques; their vertical part with body-fixed ones). That is the torque the bundled
    model's no-yaw constraint supplies in the judge's terms. Needs a judge with one free coordinate.
    """
    if len(judge.extra) != 1:
        raise ValueError(f"{judge.label}: needs one free coordinate (a yaw), has {len(judge.extra)}")
    system, (yaw,) = judge.system, judge.extra
    q, dq, ddq = (plan.q @ judge.into.T, plan.dq @ judge.into.T, plan.ddq @ judge.into.T)
    needed = system.inverse_dynamics(q, dq, ddq)[:, yaw]
    F = np.broadcast_to(system.F, (q.shape[0], *system.F.shape)) if judge.actuation is None \
        else np.stack([judge.actuation(row) for row in q])
    return needed - np.einsum("nm,nm->n", F[:, yaw, :], plan.tau)


def open_loop_rate(system: System, step: float = 1e-6) -> float:
    """The fastest open-loop rate [1/s] at the upright equilibrium, torques held at zero (finite differences)."""
    plant, n = Plant(system), system.n
    columns = []
    for i in range(2 * n):
        e = np.zeros(2 * n)
        e[i] = step
        plus = plant.acceleration(e[:n], e[n:], np.zeros(system.m))
        minus = plant.acceleration(-e[:n], -e[n:], np.zeros(system.m))
        columns.append((plus - minus) / (2 * step))
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:] = np.array(columns).T
    return float(np.linalg.eigvals(A).real.max())


def measure(motion: str, system: System, judge_set: dict[str, Judge], controllers) -> dict:
    """Every number of the report for one motion (module docstring), as a JSON-ready dict."""
    trajectory = paper_motion(motion)
    plan = exact_plan(system, trajectory)
    lean_xy = judge_set["lean_xy"]
    other = exact_plan(lean_xy.system, trajectory)
    runs, rows = {}, []
    for key, judge in judge_set.items():
        start = time.perf_counter()
        runs[key] = run = closed_loop(judge, system, plan, trajectory, controllers)
        reference = runs["bundled"]
        n = min(run["t"].size, reference["t"].size)
        rows.append({
            "judge": key, "label": judge.label,
            "lean_following_m": lean_following(judge, plan),
            "open_loop_m": {str(h): e for h, e in open_loop(judge, plan, trajectory).items()},
            "closed_loop_error_m": float(run["error"].max()),
            "closed_loop_deviation_m": float(np.linalg.norm(run["y"][:n] - reference["y"][:n], axis=1).max()),
            "yaw_deg": float(np.degrees(np.nanmax(np.abs(run["yaw"])))) if judge.extra else None,
            "fell_at_s": run["fell_at"],
            "wall_s": time.perf_counter() - start,
        })
    return {
        "motion": motion,
        "plan": {"lean_deg": float(np.degrees(plan.max_shape_rad)), "torque_Nm": plan.max_torque,
                 "physical_error_m": plan.max_error_m, "lean_xy_physical_error_m": other.max_error_m,
                 "closed_loop_s": float(runs["bundled"]["t"][-1] - runs["bundled"]["t"][0])},
        "plan_difference": plan_difference(system, plan, lean_xy, other),
        "yaw_drive_Nm": {key: float(np.abs(yaw_drive_torque(judge_set[key], plan)).max())
                         for key in ("free_yaw", "free_yaw_body_fixed")},
        "judges": rows,
    }


# ------------------------------------------------------------------ the report
def _g(value, digits: int = 2) -> str:
    if value is None:
        return "—"
    return "inf" if not np.isfinite(value) else f"{value:.{digits}g}"


def report(results: list[dict], command: str, facts: str, rate: float, wall_s: float) -> list[str]:
    """The report's markdown lines."""
    horizons = [str(h) for h in OPEN_LOOP_HORIZONS]
    lines = ["<!-- Generated by benchmarks/model_idealisations.py; do not edit by hand. -->", "",
             f"`{command}` — {facts}; {wall_s:.0f} s.", "",
             "Each bundled motion is planned exactly on the bundled ballbot and judged through models that each "
             "lift one of its idealisations (the script's docstring defines every column). Open-loop rate of the "
             f"bundled model, upright, torques held: p = {rate:.3f} 1/s (a difference grows e-fold every "
             f"{1 / rate:.2f} s in open loop).", "",
             "### Exact within each model, and the plans of the two lean orders compared", "",
             "| motion | peak lean [deg] | peak torque [N m] | physical error, bundled [m] "
             "| physical error, lean x then y [m] | Δ lean angles [rad] | Δ body tilt [rad] "
             "| Δ body orientation [rad] | Δ feed-forward torque [N m] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        p, d = r["plan"], r["plan_difference"]
        lines.append(f"| {r['motion']} | {p['lean_deg']:.3g} | {p['torque_Nm']:.3g} | {_g(p['physical_error_m'])} "
                     f"| {_g(p['lean_xy_physical_error_m'])} | {_g(d['lean_rad'])} | {_g(d['tilt_rad'])} "
                     f"| {_g(d['rotation_rad'])} | {_g(d['torque_Nm'])} |")
    lines += ["", "### The bundled plan through each judge", "",
              "Lean-following: the plan's lean imposed, output integrated twice [m]. Open loop: the planned torques "
              "alone, largest error within the horizon over runs started every 2 s along the plan [m]. Closed "
              "loop: the plan's controller on the judge, largest distance from the same run on the bundled model "
              "[m] (baseline row: the bundled run's own tracking error).", "",
              "| motion | judge | lean-following [m] | " + " | ".join(f"open loop {h} s [m]" for h in horizons)
              + " | closed loop [m] | peak yaw [deg] | balanced |",
              "|---|---|---|" + "---|" * len(horizons) + "---|---|---|"]
    for r in results:
        for row in r["judges"]:
            closed = row["closed_loop_error_m"] if row["judge"] == "bundled" else row["closed_loop_deviation_m"]
            lines.append(f"| {r['motion']} | {row['label']} | {_g(row['lean_following_m'])} | "
                         + " | ".join(_g(row["open_loop_m"][h]) for h in horizons)
                         + f" | {_g(closed)} | {_g(row['yaw_deg'], 3)} | "
                         + ("yes |" if row["fell_at_s"] is None else f"fell at t = {row['fell_at_s']:.1f} s |"))
    lines += ["", "### What the no-yaw constraint holds", "",
              "The largest torque a drive on the free yaw must apply to hold it at 0 along the plan (the torque the "
              "bundled model's no-yaw constraint supplies), with the sidecar's torques and with the same torques "
              "about body-fixed axes.", "",
              "| motion | peak motor torque [N m] | yaw drive, sidecar torques [N m] "
              "| yaw drive, body-fixed axes [N m] |",
              "|---|---|---|---|"]
    for r in results:
        y = r["yaw_drive_Nm"]
        lines.append(f"| {r['motion']} | {r['plan']['torque_Nm']:.3g} | {_g(y['free_yaw'])} "
                     f"| {_g(y['free_yaw_body_fixed'])} |")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--motions", nargs="+", default=list(MOTIONS), choices=MOTIONS, metavar="MOTION",
                        help=f"motions to measure (default: all of {', '.join(MOTIONS)})")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the report to FILE (markdown)")
    parser.add_argument("--json", action="store_true", help="print the measurements as JSON instead")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from machine import emit, machine_facts  # benchmarks/machine.py

    start = time.perf_counter()
    system = shapeplan.load("ballbot")
    judge_set = judges(system)
    controllers = design_controllers(system)
    results = [measure(motion, system, judge_set, controllers) for motion in args.motions]
    rate = open_loop_rate(system)
    wall = time.perf_counter() - start
    ok = all(r["plan"]["physical_error_m"] < EXACT_M and r["plan"]["lean_xy_physical_error_m"] < EXACT_M
             for r in results)
    if args.json:
        print(json.dumps({"open_loop_rate": rate, "motions": results}, indent=1))
    else:
        command = shlex.join(["python", "benchmarks/model_idealisations.py",
                              *(argv if argv is not None else sys.argv[1:])])
        emit(report(results, command, machine_facts(), rate, wall), args.output)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
