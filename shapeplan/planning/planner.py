"""``plan``: one planner entry point for every system that passes the checker.

Methods:

* ``"exact"`` (default): exact output tracking by stable inversion
  (:mod:`shapeplan.planning.inversion`), with pre- and post-actuation.
* ``"paper"``: the paper's constant-map planner (:mod:`shapeplan.planning.paper_method`).

Every plan is judged the same way (:func:`evaluate_output`): the planned shape, with its
*true* time derivatives, is put through the dynamic constraint (eq. 18), the output
acceleration it produces is integrated twice from the desired initial state, and the result
is compared with the desired output. That is the **physical** error. The paper method also
reports its **internal** error, the same computation with the derivatives its maps produce.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, PlanningError, PropertyError, TrajectoryError
from ..formatting import quantity
from ..model.output_form import (
    check_output,
    external_from_output,
    output_constraint,
    output_linearization,
    solve_batched,
)
from ..model.system import System, require_system
from ..planners import get_planner, solver_of
from ..properties import property_verdicts, required_properties
from ..validation import validate_plan_inputs
from .integration import integrate_twice, prepare_integration
from .inversion import solve_stable_inversion
from .paper_method import fit_paper_maps
from .resampling import resample_uniform
from .saved_plans import plan_fingerprint
from .shape_plan import PlanStatus, ShapePlan
from .trajectories import Trajectory

__all__ = ["plan", "evaluate_output", "require_properties", "solve_exact", "solve_paper", "PlannerResult", "PlanStatus",
           "InitialStateWarning"]

prepare_integration()

#: Spacing [s] of the nodes M_sx is evaluated on for the paper method's free maps (M_sx varies on the scale of seconds).
COUPLING_STEP = 0.1


class InitialStateWarning(UserWarning):
    """The plan starts from a state a robot at rest is not in; the message gives the expected error."""


def evaluate_output(t, ydd_planned, y_desired, ydot_desired) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Output a planned acceleration produces from the desired initial state, and its error.

    Returns:
        ``(y, ydot, rmse, max_error)``: positions and velocities (N, p), RMS and maximum of the
        Euclidean error ``|y − y_desired|`` over the grid [m].
    """
    y, ydot = integrate_twice(t, ydd_planned, y_desired[0], ydot_desired[0])
    err = np.linalg.norm(y - y_desired, axis=1)
    return y, ydot, float(np.sqrt(np.mean(err**2))), float(err.max())


def _through_dynamics(system: System, shape, M_sx, d) -> tuple[np.ndarray, np.ndarray]:
    """What a planned shape trajectory does: output acceleration and input torques at every sample.

    One batched inverse-dynamics pass (Pinocchio RNEA at every sample) along the state that
    follows the desired output with the planned shape gives the generalized forces
    ``f = [τ_d; f_s]``. The shape rows must vanish, so the external acceleration the shape
    really produces differs by ``δq̈_x = −M_sx⁻¹ f_s`` (eq. 18 is linear in q̈_x), and the
    torques by ``M_xx δq̈_x`` (M_xx constant, h independent of q̇_x: properties iv–v).

    Args:
        shape: Planned shape and its true first two time derivatives, (3, N, m).
        M_sx: M_sx along the plan, (N, m, m).
        d: Desired output and its first two derivatives, (3, N, p).

    Returns:
        ``(ÿ, τ)``: physical output acceleration [m/s^2] (N, p) and torques (N, m).
    """
    f = system.inverse_dynamics_along_output(d, shape)
    m = system.m
    delta = -solve_batched(M_sx, f[:, m:])
    return d[2] + delta @ system.C_x.T, f[:, :m] + delta @ system.M_xx.T


def require_properties(system: System, method: str) -> None:
    """Raise PropertyError naming the first property the ``method`` planner needs that ``system`` lacks."""
    verdicts = property_verdicts(system, required_properties(method))
    for pid, p in verdicts.items():
        if not p.holds:
            raise PropertyError(
                f"{system.name}: property ({pid}) — {p.title} — fails, and the {method} planner needs it: {p.reason}",
                property_id=pid,
                reason=p.reason,
            )


def _fit_trajectory(system: System, trajectory: Trajectory) -> Trajectory:
    p = system.C.shape[0]
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"trajectory must be a shapeplan.planning.trajectories.Trajectory (e.g. paper_motion('line') or "
                         f"NonicSpline(points)), got {type(trajectory).__name__}", option="trajectory")
    if trajectory.dim == p:
        return trajectory
    if trajectory.dim == 2 and p == 1:  # a planar system tracks the ground path's component along its output axis
        return trajectory.select(["xy".index(axis) for axis in system.output_axes])
    raise TrajectoryError(
        f"{system.name} tracks a {p}-dimensional output ({', '.join(system.output_axes)}) on the ground, but the "
        f"trajectory has {trajectory.dim} component(s): give {'x, y' if p == 2 else 'x (or x, y)'} waypoints [m]"
    )


def _warn_initial_state(t0: float, ydot0: np.ndarray, qs0: np.ndarray, dqs0: np.ndarray, method: str) -> None:
    speed = float(np.linalg.norm(ydot0))
    lean = float(np.abs(qs0).max())
    if speed > 1e-9 or lean > 1e-6 or float(np.abs(dqs0).max()) > 1e-6:
        warnings.warn(
            f"the {method} plan starts at t = {t0:.3g} s from a moving state (output speed {speed:.3g} m/s, "
            f"lean {quantity(np.degrees(lean), 'deg')}): the errors reported assume the robot is already in that "
            "state. "
            f"A robot starting at rest there misses by about {speed:.3g} m per second of the motion until "
            "feedback corrects it.",
            InitialStateWarning,
            stacklevel=3,
        )


@dataclass(frozen=True)
class PlannerResult:
    """What a planning method produces, before it is judged: the same type for both methods.

    Attributes:
        t: Time grid [s], (N,).
        qs, dqs, ddqs: Planned shape and its true time derivatives, (N, m).
        M_sx: The coupling block along the plan, (N, m, n_x).
        desired: Desired output and its first two derivatives on the grid, (3, N, p).
        K: The paper's maps, (3, m, m); (0, m, m) for ``exact``.
        a_internal: The optimiser's own output acceleration (free maps), (N, p), else ``None``.
        periodic: Whether the plan repeats with the motion.
        status: How the method ended (:class:`PlanStatus`).
        code: The solver's own status code.
        message: The solver's message.
        iterations: Chord iterations (exact) or coefficient passes / evaluations (paper).
        raw: The solver's own result (:class:`~shapeplan.planning.inversion.InversionResult` or
            :class:`~shapeplan.planning.paper_method.PaperFit`).
    """

    t: np.ndarray
    qs: np.ndarray
    dqs: np.ndarray
    ddqs: np.ndarray
    M_sx: np.ndarray
    desired: np.ndarray
    K: np.ndarray
    a_internal: np.ndarray | None
    periodic: bool
    status: PlanStatus
    code: int
    message: str
    iterations: int
    raw: object


def solve_exact(system: System, trajectory: Trajectory, lin, dt: float) -> PlannerResult:
    """The planner ``"exact"`` (:mod:`shapeplan.planners`): stable inversion on one window, cut to the plan
    (or one period repeated over the motion's cycles)."""
    res = solve_stable_inversion(system, trajectory, lin, dt)
    if res.periodic:  # one period solved, repeated over the motion's cycles
        cycles = int(round(trajectory.duration / trajectory.period))
        N = res.t.size
        t = np.arange(cycles * N + 1) * (res.t[1] - res.t[0])
        idx = np.arange(t.size) % N
    else:
        idx = np.flatnonzero((res.t >= -res.pre - 1e-9) & (res.t <= trajectory.duration + res.post + 1e-9))
        t = res.t[idx]
    d = res.desired[:, idx]
    if res.periodic:  # later cycles: same derivatives, positions from the trajectory itself
        d = d.copy()
        d[0] = trajectory.evaluate(t, 0)
    message = (f"stable inversion converged (last update {res.update:.2g} rad, estimated error left "
               f"{res.remaining:.2g} rad)" if res.converged
               else f"stable inversion stopped at the iteration limit (last update {res.update:.2g} rad)")
    return PlannerResult(
        t=t, qs=res.qs[idx], dqs=res.dqs[idx], ddqs=res.ddqs[idx], M_sx=res.M_sx[idx], desired=d,
        K=np.zeros((0, system.m, system.m)), a_internal=None, periodic=res.periodic,
        status=PlanStatus.CONVERGED if res.converged else PlanStatus.ITERATION_LIMIT,
        code=0 if res.converged else 1, message=message, iterations=res.iterations, raw=res,
    )


def _paper_status(fit) -> PlanStatus:
    if fit.success:
        return PlanStatus.CONVERGED
    # scipy: 0 = evaluation limit; < 0 = improper input; a tied fit not settled has status 0
    return PlanStatus.FAILED if fit.status < 0 else PlanStatus.ITERATION_LIMIT


def solve_paper(system: System, trajectory: Trajectory, lin, dt: float, maps: str = "tied") -> PlannerResult:
    """The planner ``"paper"`` (:mod:`shapeplan.planners`): the paper's constant maps, evaluated on the output grid."""
    fit = fit_paper_maps(system, trajectory, lin, maps=maps)
    t = np.linspace(0.0, trajectory.duration, int(round(trajectory.duration / dt)) + 1)
    d = trajectory.derivatives(t)
    Kq, Kv, Ka = fit.K
    qs, dqs, ddqs = d[2:] @ Kq.T  # q_s = K_q ÿ_d and its true derivatives
    if fit.coupling is not None:  # M_sx at the fit's (uniform) nodes, from its last pass
        nodes, coupling = fit.nodes, fit.coupling
    else:  # the free maps' fit has no such nodes: M_sx from Pinocchio every COUPLING_STEP along the plan
        nodes = np.linspace(0.0, trajectory.duration, int(np.ceil(trajectory.duration / COUPLING_STEP)) + 1)
        coupling = system.coupling(trajectory.evaluate(nodes, 2) @ Kq.T)
    M_sx = resample_uniform(nodes[0], nodes[1] - nodes[0], coupling, t)
    a_internal = None
    if maps == "free":  # the paper's own number: the maps' derivatives, not the true ones
        a_internal = output_constraint(system, qs, d[3] @ Kv.T, d[4] @ Ka.T).output_acceleration()
    return PlannerResult(
        t=t, qs=qs, dqs=dqs, ddqs=ddqs, M_sx=M_sx, desired=d[:3], K=fit.K, a_internal=a_internal,
        periodic=trajectory.periodic,  # q_s = K_q ÿ_d repeats with the motion
        status=_paper_status(fit), code=fit.status, message=fit.message, iterations=fit.iterations, raw=fit,
    )


def _judge(system: System, trajectory: Trajectory, result: PlannerResult, *, method: str, options: dict,
           motion: str, start: float) -> ShapePlan:
    """Put the planned shape through the dynamics and measure what it does (module docstring)."""
    qs, dqs, ddqs, d, t = result.qs, result.dqs, result.ddqs, result.desired, result.t
    y_des, ydot_des = d[0], d[1]
    shape = np.stack([qs, dqs, ddqs])
    a_phys, tau = _through_dynamics(system, shape, result.M_sx, d)
    y_p, ydot_p, rmse, max_err = evaluate_output(t, a_phys, y_des, ydot_des)
    if result.a_internal is None:
        y_i, irmse, imax = y_p, rmse, max_err
    else:
        y_i, _, irmse, imax = evaluate_output(t, result.a_internal, y_des, ydot_des)
    # the external variables the planned output implies, with their derivatives, in one product
    planned = np.stack([y_p - system.y0, ydot_p, a_phys])
    q_x, dq_x, ddq_x = external_from_output(system, planned, shape, position=False)
    elapsed = time.perf_counter() - start
    _warn_initial_state(float(t[0]), ydot_des[0], qs[0], dqs[0], method)
    if not np.all(np.isfinite(y_p)):
        raise PlanningError(f"the {method} plan is not finite")
    return ShapePlan(
        robot=system.name, motion=motion, method=method, t=t, q_s=qs, dq_s=dqs, ddq_s=ddqs,
        q_x=q_x, dq_x=dq_x, ddq_x=ddq_x, y_desired=y_des, dy_desired=ydot_des, y_planned=y_p, y_internal=y_i,
        tau=tau, K=result.K, rmse_m=rmse, max_error_m=max_err, internal_rmse_m=irmse, internal_max_error_m=imax,
        max_shape_rad=float(np.abs(qs).max()), max_torque=float(np.abs(tau).max()),
        success=result.status is PlanStatus.CONVERGED, message=result.message, status=int(result.code),
        iterations=int(result.iterations), plan_time_s=float(elapsed), duration=float(trajectory.duration),
        periodic=bool(result.periodic), extra={**options, "options": dict(options),
                                               "output_axes": list(system.output_axes),
                                               "system": plan_fingerprint(system)}, outcome=result.status,
    )


def plan(
    system: System,
    trajectory: Trajectory,
    method: str = "exact",
    *,
    dt: float = 0.01,
    motion: str | None = None,
    **options,
) -> ShapePlan:
    """Plan the shape trajectory that makes ``system``'s output follow ``trajectory``.

    Three steps: validate (inputs, the properties the method needs, the output), dispatch
    (the registered planner's solver, :mod:`shapeplan.planners`), judge (the planned shape
    through the dynamics, alike for every planner).

    Args:
        system: A system that passes the properties the method needs (see :func:`shapeplan.check`
            and :func:`shapeplan.properties.required_properties`).
        trajectory: Desired ground-plane output; a planar system uses its component along its
            output axis (``system.output_axes``).
        method: A registered planner: ``"exact"`` (stable inversion) or ``"paper"`` (constant
            maps, METHOD.md §4), or one added with :func:`shapeplan.planners.register_planner`.
        dt: Output sample period [s].
        motion: Name recorded in the plan (defaults to the trajectory's class name).
        **options: The planner's own options (:attr:`shapeplan.planners.Planner.options`), e.g.
            ``maps="tied"`` (K_q = K_q̇ = K_q̈, physical) or ``"free"`` (as written) for ``"paper"``.

    Raises:
        InputError: ``dt``, ``method`` or an option is unusable, or the plan would be too large
            (:func:`shapeplan.validation.validate_plan_inputs`).
        PropertyError: The system lacks a property the planner needs (names it and why).
        PlanningError: The planner failed (diverged, or the output cannot be inverted).
    """
    # validate
    require_system(system, "plan")
    planner = get_planner(method)
    dt = validate_plan_inputs(trajectory, dt)
    if system.differential is not None:  # a two-wheeler that steers: its path in the plane
        return _plan_in_plane(system, trajectory, method, dt, motion, options)
    options = _planner_options(planner, options)
    require_properties(system, method)
    check_output(system)
    trajectory = _fit_trajectory(system, trajectory)
    # dispatch
    start = time.perf_counter()
    result = solver_of(planner)(system, trajectory, output_linearization(system), dt, **options)
    # judge
    return _judge(system, trajectory, result, method=method, options=options,
                  motion=motion or type(trajectory).__name__, start=start)


def _plan_in_plane(system: System, trajectory: Trajectory, method: str, dt: float, motion, options: dict):
    """:func:`~shapeplan.planning.differential_planner.plan_differential`, for the exact method only (says why)."""
    from .differential_planner import plan_differential

    if method != "exact":
        from ..properties.plane import paper_method_reason

        reason = paper_method_reason(system)
        raise PropertyError(f"the {method} planner does not apply to a two-wheeler that steers: {reason}; or load the "
                            "robot with drive='planar' to plan along its heading alone", reason=reason)
    for pid, verdict in property_verdicts(system, ("plane_symmetry", "pitch_hyperbolic")).items():
        if not verdict.holds:
            raise PropertyError(f"property {pid} ({verdict.title}) fails: {verdict.reason}", property_id=pid,
                                reason=verdict.reason)
    unknown = sorted(set(options) - {"initial_heading"})
    if unknown:
        raise InputError(f"the exact planner of a two-wheeler takes no option {unknown[0]!r} (its options: "
                         "initial_heading)", option=unknown[0])
    trajectory = _fit_planar_path(trajectory)
    return plan_differential(system, trajectory, dt, motion=motion or type(trajectory).__name__,
                             initial_heading=options.get("initial_heading"))


def _fit_planar_path(trajectory: Trajectory) -> Trajectory:
    if trajectory.dim != 2:
        raise TrajectoryError(f"a two-wheeler that steers follows a path in the plane (dim 2), got dim {trajectory.dim}")
    return trajectory


def _planner_options(planner, given: dict) -> dict:
    """The planner's options, its defaults filled in; InputError naming an option it does not take or a bad value."""
    unknown = [name for name in given if name not in planner.options]
    if unknown:
        takes = ", ".join(planner.options) or "none"
        raise InputError(f"the {planner.name} planner takes no option {unknown[0]!r} (its options: {takes})",
                         option=unknown[0])
    out = {}
    for name, (default, choices) in planner.options.items():
        value = given.get(name, default)
        if choices is not None and value not in choices:
            raise InputError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}", option=name)
        out[name] = value
    return out
