"""Figures of a :class:`~shapeplan.planning.shape_plan.ShapePlan`, in the style of the paper's figures 2–9.

matplotlib is optional (``pip install 'shapeplan[plot]'``) and imported only when a function
here is called, so ``import shapeplan.view.plots`` costs nothing. No function chooses a backend:
figures are made with :mod:`matplotlib.pyplot`, which uses whatever backend the caller has
(a script that only saves files may call ``matplotlib.use("Agg")`` first).

Conventions, as in the paper: desired dashed, planned solid. When the plan's time grid
extends beyond the motion window ``[0, duration]`` (pre- and post-actuation of the
``exact`` method) the time outside it is shaded lightly.

A two-wheeler's plan or rollout in the plane (``extra["drive"] == "differential"``) gets its own
figure from :func:`plot_plan` and :func:`plot_rollout`: the path in the plane, and against time
the heading, the pitch, the two wheel torques with their limits, and the output error (a plan)
or the cross-track error (a rollout).

    >>> from shapeplan.view.plots import plot_plan, save_figure
    >>> save_figure(plot_plan(p, system), "plan.png")  # doctest: +SKIP
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..model.plane_poses import in_plane
from ..planning.shape_plan import ShapePlan

__all__ = ["plot_xy", "plot_shape", "plot_error", "plot_plan", "plot_rollout", "save_figure", "DPI"]

#: Resolution of :func:`save_figure` [dots per inch].
DPI = 120

# Desired is drawn on top (zorder) so it stays visible where the plan tracks it exactly.
_DESIRED = {"color": "0.15", "linestyle": "--", "linewidth": 1.5, "zorder": 2.5}
_PLANNED = {"color": "C0", "linestyle": "-", "linewidth": 1.5}
_INTERNAL = {"color": "C3", "linestyle": ":", "linewidth": 1.5}
_OUTSIDE = {"color": "0.5", "alpha": 0.12, "linewidth": 0}
_WINDOW_TOL = 1e-9  # [s]: grid end points closer than this to 0 or duration are "on" the window
_LIMIT_IN_VIEW = 3.0  # a torque limit above this many times the peak torque is named, not drawn to scale


def _pyplot():
    try:
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise ImportError(
            "shapeplan.view.plots needs matplotlib, which is not installed; install it with: pip install 'shapeplan[plot]'"
        ) from exc
    return plt


def _check_plan(plan) -> ShapePlan:
    if not isinstance(plan, ShapePlan):
        raise TypeError(f"expected a shapeplan ShapePlan (from shapeplan.planning.planner.plan), got {type(plan).__name__}")
    return plan


def _new_axes(ax, figsize):
    """``ax`` and its figure, or a new figure with one axes."""
    if ax is not None:
        return ax.figure, ax
    fig, ax = _pyplot().subplots(figsize=figsize, layout="constrained")
    return fig, ax


def _has_internal(plan: ShapePlan) -> bool:
    """Whether the optimiser's own output differs from the physical one (paper method, free maps)."""
    return not np.array_equal(plan.y_internal, plan.y_planned)


def _extends_beyond_window(plan: ShapePlan) -> bool:
    return bool(plan.t[0] < -_WINDOW_TOL or plan.t[-1] > plan.duration + _WINDOW_TOL)


def _shade_outside_window(ax, plan: ShapePlan) -> None:
    """Shade the pre- and post-actuation time outside ``[0, duration]`` on a time axis."""
    if not _extends_beyond_window(plan):
        return
    label = "pre-/post-actuation"
    if plan.t[0] < -_WINDOW_TOL:
        ax.axvspan(plan.t[0], 0.0, label=label, **_OUTSIDE)
        label = None  # one legend entry for both spans
    if plan.t[-1] > plan.duration + _WINDOW_TOL:
        ax.axvspan(plan.duration, plan.t[-1], label=label, **_OUTSIDE)
    ax.set_xlim(plan.t[0], plan.t[-1])


def _shape_labels(plan: ShapePlan, system) -> list[str]:
    m = plan.q_s.shape[1]
    if system is not None:
        names = list(system.coordinates.shape_names)
        if len(names) != m:
            raise ValueError(
                f"system {system.name!r} has {len(names)} shape joint(s) ({', '.join(names)}) but the plan has {m}"
            )
        return names
    return [f"q_s[{i}]" for i in range(m)]


def _output_axis(record) -> str:
    """World axis of a one-dimensional output, ``"x"`` or ``"y"`` (recorded by the planner and simulator)."""
    return (record.extra.get("output_axes") or ["x"])[0]


def _title(plan: ShapePlan) -> str:
    maps = plan.extra.get("maps") if isinstance(plan.extra, dict) else None
    method = f"{plan.method} ({maps} maps)" if maps else plan.method
    return f"{plan.robot}: {plan.motion}, {method}"


def plot_xy(plan: ShapePlan, ax=None):
    """Desired against planned output: the XY path (paper figs. 2, 4, 6, 8), or x against t.

    A two-dimensional output (ballbot) is drawn as the path in the ground plane with equal
    axes; a planar system's one-dimensional output (x or y, its output axis) [m] against
    t [s]. Desired dashed,
    planned (physical: :attr:`ShapePlan.y_planned`) solid, and the optimiser's internal
    output dotted when it differs from the physical one. On the XY path the positions at
    ``t = 0`` and ``t = duration`` are marked when the plan extends beyond that window.

    Args:
        plan: The plan to draw.
        ax: Axes to draw into; ``None`` makes a new figure.

    Returns:
        The :class:`matplotlib.figure.Figure` holding the axes.
    """
    plan = _check_plan(plan)
    p = plan.y_desired.shape[1]
    fig, ax = _new_axes(ax, (5.5, 5.0) if p >= 2 else (7.0, 3.5))
    series = [(plan.y_desired, "desired", _DESIRED), (plan.y_planned, "planned", _PLANNED)]
    if _has_internal(plan):
        series.append((plan.y_internal, "planned, internal (eq. 18 with the maps' derivatives)", _INTERNAL))
    if p >= 2:
        for y, label, style in series:
            ax.plot(y[:, 0], y[:, 1], label=label, **style)
        if _extends_beyond_window(plan):
            for when, marker in ((0.0, "o"), (plan.duration, "s")):
                i = int(np.argmin(np.abs(plan.t - when)))
                ax.scatter(*plan.y_planned[i, :2], marker=marker, s=25, color="C0", zorder=3,
                           label=f"planned at t = {when:g} s")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
    else:
        _shade_outside_window(ax, plan)
        for y, label, style in series:
            ax.plot(plan.t, y[:, 0], label=label, **style)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{_output_axis(plan)} [m]")
    ax.set_title(_title(plan))
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return fig


def plot_shape(plan: ShapePlan, system=None, ax=None):
    """Planned shape (lean) angles against time in [deg] (paper figs. 3, 5, 7, 9).

    Args:
        plan: The plan to draw.
        system: The :class:`~shapeplan.model.system.System` planned for; its shape joint names
            label the lines (``None``: ``q_s[i]``).
        ax: Axes to draw into; ``None`` makes a new figure.

    Returns:
        The :class:`matplotlib.figure.Figure` holding the axes; one line per shape variable.
    """
    plan = _check_plan(plan)
    fig, ax = _new_axes(ax, (7.0, 3.5))
    _shade_outside_window(ax, plan)
    for i, name in enumerate(_shape_labels(plan, system)):
        ax.plot(plan.t, np.degrees(plan.q_s[:, i]), label=name, color=f"C{i}", linewidth=1.5)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("planned shape angle [deg]")
    ax.set_title(f"{_title(plan)}: planned shape, peak {np.degrees(plan.max_shape_rad):.3g} deg")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    return fig


def plot_error(plan: ShapePlan, ax=None):
    """Output error ``|y − y_desired|`` [m] against time, on a log scale.

    The physical error (the planned shape with its true derivatives pushed through the
    dynamics) solid; the optimiser's internal error dotted when it differs. Samples where an
    error is exactly zero (the first one: both start from the desired state) are not drawn.

    Args:
        plan: The plan to draw.
        ax: Axes to draw into; ``None`` makes a new figure.

    Returns:
        The :class:`matplotlib.figure.Figure` holding the axes.
    """
    plan = _check_plan(plan)
    fig, ax = _new_axes(ax, (7.0, 3.5))
    _shade_outside_window(ax, plan)
    err = np.linalg.norm(plan.y_planned - plan.y_desired, axis=1)
    ax.plot(plan.t, err, label=f"physical (RMSE {plan.rmse_m:.3g} m, max {plan.max_error_m:.3g} m)", **_PLANNED)
    if _has_internal(plan):
        err_i = np.linalg.norm(plan.y_internal - plan.y_desired, axis=1)
        ax.plot(plan.t, err_i, label=f"internal (RMSE {plan.internal_rmse_m:.3g} m, "
                                     f"max {plan.internal_max_error_m:.3g} m)", **_INTERNAL)
    ax.set_yscale("log", nonpositive="mask")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("output error |y − y_d| [m]")
    ax.set_title(f"{_title(plan)}: output error")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, which="both", alpha=0.3)
    return fig


def _three_panels():
    """A figure with the output path on the left, shape and error against time on the right."""
    fig = _pyplot().figure(figsize=(13.0, 6.0), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.25))
    ax_xy = fig.add_subplot(grid[:, 0])
    ax_shape = fig.add_subplot(grid[0, 1])
    ax_err = fig.add_subplot(grid[1, 1], sharex=ax_shape)
    return fig, (ax_xy, ax_shape, ax_err)


def plot_plan(plan: ShapePlan, system=None):
    """One figure with three panels: output (:func:`plot_xy`), shape (:func:`plot_shape`), error (:func:`plot_error`).

    Args:
        plan: The plan to draw.
        system: The system planned for, for the shape joint names (optional).

    A two-wheeler's plan in the plane gets five panels instead: the path (desired and
    planned) in the plane, the heading [deg], the pitch [deg], the two wheel torques [N m] with
    their ratings (from ``system``) and the output error [m], against time.

    Returns:
        The :class:`matplotlib.figure.Figure`; its axes are ``[output, shape, error]``, or for a
        two-wheeler in the plane ``[path, heading, pitch, wheel torques, error]``.
    """
    plan = _check_plan(plan)
    if in_plane(plan):
        return _plane_plan(plan, system)
    fig, (ax_xy, ax_shape, ax_err) = _three_panels()
    plot_xy(plan, ax=ax_xy)
    plot_shape(plan, system, ax=ax_shape)
    plot_error(plan, ax=ax_err)
    # One title for the figure; the panels say what they show.
    ax_xy.set_title("output: desired vs planned")
    ax_shape.set_title(f"planned shape (peak {np.degrees(plan.max_shape_rad):.3g} deg)")
    ax_err.set_title("output error")
    status = "converged" if plan.success else "NOT converged"
    fig.suptitle(f"{_title(plan)}, {status}; plan time {1e3 * plan.plan_time_s:.0f} ms")
    return fig


def plot_rollout(rollout, system=None):
    """A closed-loop run in the style of the seed's Fig. 11: desired vs actual output, lean, error.

    Args:
        rollout: A :class:`~shapeplan.loop.rollout.Rollout` (from :func:`shapeplan.loop.simulation.simulate`).
        system: The system simulated, for the shape joint names (optional).

    Pushes are marked where they land: a dotted vertical line at each push time on the
    time axes, and a triangle at the robot's position on an XY path. Control periods in
    which an input sat at its torque limit are shaded on the shape and error axes.

    A two-wheeler's run in the plane gets five panels instead: the path (desired and actual)
    in the plane, the heading [deg], the pitch [deg], the two wheel torques [N m] with their
    limits, and the cross-track error [m] (the error across the desired path's direction),
    against time.

    Returns:
        The :class:`matplotlib.figure.Figure`; its axes are ``[output, shape, error]``, or for a
        two-wheeler in the plane ``[path, heading, pitch, wheel torques, cross-track error]``.
    """
    if in_plane(rollout):
        return _plane_rollout(rollout, system)
    fig, (ax_xy, ax_shape, ax_err) = _three_panels()
    y, yd = rollout.y, rollout.y_desired
    push_times = [float(p[0]) for p in rollout.extra.get("pushes", [])]
    if y.shape[1] >= 2:
        ax_xy.plot(yd[:, 0], yd[:, 1], label="desired", **_DESIRED)
        ax_xy.plot(y[:, 0], y[:, 1], label="actual", **_PLANNED)
        ax_xy.plot(y[0, 0], y[0, 1], "o", color="C0", label="start")
        for k, when in enumerate(push_times):
            i = int(np.argmin(np.abs(rollout.t - when)))
            ax_xy.plot(y[i, 0], y[i, 1], "^", color="C1", markersize=8, label="push" if k == 0 else None)
        ax_xy.set_xlabel("x [m]")
        ax_xy.set_ylabel("y [m]")
        ax_xy.set_aspect("equal", adjustable="datalim")
    else:
        ax_xy.plot(rollout.t, yd[:, 0], label="desired", **_DESIRED)
        ax_xy.plot(rollout.t, y[:, 0], label="actual", **_PLANNED)
        for k, when in enumerate(push_times):
            ax_xy.axvline(when, color="C1", linestyle=":", label="push" if k == 0 else None)
        ax_xy.set_xlabel("t [s]")
        ax_xy.set_ylabel(f"{_output_axis(rollout)} [m]")
    ax_xy.legend()
    ax_xy.grid(True, alpha=0.3)
    ax_xy.set_title("output: desired vs actual")
    n_s = rollout.q.shape[1] - y.shape[1] if system is None else system.n_s
    names = list(system.coordinates.shape_names) if system is not None else [f"q_s[{i}]" for i in range(n_s)]
    for i, name in enumerate(names):
        ax_shape.plot(rollout.t, np.degrees(rollout.q[:, -n_s + i]), label=name)
    ax_shape.set_ylabel("lean [deg]")
    ax_shape.legend()
    ax_shape.grid(True, alpha=0.3)
    ax_shape.set_title(f"shape (peak {np.degrees(rollout.max_shape_rad):.3g} deg)")
    ax_err.semilogy(rollout.t, np.maximum(rollout.error, 1e-12), color="C3", label="|y - y_d|")
    ax_err.axhline(0.01, color="0.5", linestyle=":", label="1 cm")
    for k, when in enumerate(push_times):
        ax_shape.axvline(when, color="C1", linestyle=":")
        ax_err.axvline(when, color="C1", linestyle=":", label="push" if k == 0 else None)
    for k, (t0, t1) in enumerate(_saturated_spans(rollout)):
        ax_shape.axvspan(t0, t1, color="C3", alpha=0.15, linewidth=0)
        ax_err.axvspan(t0, t1, color="C3", alpha=0.15, linewidth=0, label="at torque limit" if k == 0 else None)
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("|y - y_d| [m]")
    ax_err.legend()
    ax_err.grid(True, which="both", alpha=0.3)
    ax_err.set_title("output error")
    state = getattr(rollout, "verdict", "balanced" if rollout.balanced else "fell")
    fig.suptitle(f"{rollout.robot}: {rollout.motion} from {rollout.start}, closed loop, {state}; "
                 f"final error {rollout.final_error_m:.2g} m")
    return fig


def _saturated_spans(rollout) -> list[tuple[float, float]]:
    """Time intervals [s] in which some input was held at its torque limit."""
    limit = np.asarray(getattr(rollout, "torque_limit", ()), float)
    if limit.size != rollout.tau.shape[1] or not np.isfinite(limit).any():
        return []
    at = (np.abs(rollout.tau) >= limit * (1 - 1e-12)).any(axis=1)
    edges = np.flatnonzero(np.diff(np.r_[0, at.astype(int), 0]))
    dt = float(rollout.t[1] - rollout.t[0]) if rollout.t.size > 1 else 0.0
    return [(float(rollout.t[a]), float(rollout.t[b - 1]) + dt) for a, b in zip(edges[::2], edges[1::2])]


def _five_panels():
    """A figure with the path in the plane on the left, four time axes stacked on the right."""
    fig = _pyplot().figure(figsize=(13.0, 8.0), layout="constrained")
    grid = fig.add_gridspec(4, 2, width_ratios=(1.0, 1.25))
    ax_xy = fig.add_subplot(grid[:, 0])
    ax_heading = fig.add_subplot(grid[0, 1])
    rest = [fig.add_subplot(grid[k, 1], sharex=ax_heading) for k in (1, 2, 3)]
    return fig, (ax_xy, ax_heading, *rest)


def _wheel_names(record, system) -> list[str]:
    if system is not None and system.differential is not None:
        names = list(system.differential.input_names)
    else:
        names = list(record.extra.get("wheels") or [])
    return names if len(names) == 2 else ["left wheel", "right wheel"]


def _plane_path(ax, desired, actual, label: str) -> None:
    """Desired and planned (or actual) paths of the axle midpoint in the plane, equal axes."""
    ax.plot(desired[:, 0], desired[:, 1], label="desired", **_DESIRED)
    ax.plot(actual[:, 0], actual[:, 1], label=label, **_PLANNED)
    ax.plot(actual[0, 0], actual[0, 1], "o", color="C0", label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"axle midpoint: desired vs {label}")


def _plane_time_axes(axes, t, psi, theta, tau, limits, names, label: str, peak: float) -> None:
    """Heading, pitch (its peak lean from upright ``peak`` [rad]) and wheel torques against time, in ``axes``."""
    ax_heading, ax_pitch, ax_tau = axes
    ax_heading.plot(t, np.degrees(psi), color="C0", label=f"heading ψ ({label})")
    ax_heading.set_ylabel("heading ψ [deg]")
    ax_heading.set_title("heading")
    ax_pitch.plot(t, np.degrees(theta), color="C0", label=f"pitch θ ({label})")
    ax_pitch.set_ylabel("pitch θ [deg]")
    ax_pitch.set_title(f"pitch (peak lean {np.degrees(peak):.3g} deg)")
    for k, name in enumerate(names):
        ax_tau.plot(t, tau[:, k], color=f"C{k}", label=name)
    peak = float(np.abs(tau).max(initial=0.0))
    shown = ax_tau.get_ylim()
    off_scale = False
    for k, name in enumerate(names):
        if limits is not None and np.isfinite(limits[k]):
            far = limits[k] > _LIMIT_IN_VIEW * peak  # torques far below their ratings stay readable
            off_scale |= far
            for sign in (1, -1):
                ax_tau.axhline(sign * limits[k], color=f"C{k}", linestyle=":", linewidth=1,
                               label=f"{name} limit ±{limits[k]:.3g} N m{' (off scale)' if far else ''}"
                               if sign > 0 else None)
    if off_scale:
        ax_tau.set_ylim(shown)
    ax_tau.set_ylabel("wheel torque [N m]")
    ax_tau.set_title("wheel torques")
    for ax in axes:
        ax.set_xlabel("t [s]")
        ax.legend(loc="best", fontsize="small")
        ax.grid(True, alpha=0.3)


def _plane_plan(plan: ShapePlan, system):
    """:func:`plot_plan` of a two-wheeler's plan in the plane."""
    fig, (ax_xy, ax_heading, ax_pitch, ax_tau, ax_err) = _five_panels()
    _plane_path(ax_xy, plan.y_desired, plan.y_planned, "planned")
    ax_xy.legend(loc="best", fontsize="small")
    ax_xy.grid(True, alpha=0.3)
    limits = None if system is None or system.differential is None else system.differential.effort_limits
    _plane_time_axes((ax_heading, ax_pitch, ax_tau), plan.t, plan.q_x[:, 1], plan.q_s[:, 0], plan.tau, limits,
                     _wheel_names(plan, system), "planned", plan.max_shape_rad)
    err = np.linalg.norm(plan.y_planned - plan.y_desired, axis=1)
    ax_err.plot(plan.t, err, label=f"physical (RMSE {plan.rmse_m:.3g} m, max {plan.max_error_m:.3g} m)", **_PLANNED)
    ax_err.set_yscale("log", nonpositive="mask")
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("output error |y − y_d| [m]")
    ax_err.set_title("output error")
    ax_err.legend(loc="best", fontsize="small")
    ax_err.grid(True, which="both", alpha=0.3)
    for ax in (ax_heading, ax_pitch, ax_tau, ax_err):
        _shade_outside_window(ax, plan)
    status = "converged" if plan.success else "NOT converged"
    fig.suptitle(f"{_title(plan)} in the plane, {status}; plan time {1e3 * plan.plan_time_s:.0f} ms")
    return fig


def _cross_track(rollout) -> np.ndarray:
    """The error across the desired path [m], (N,), of a two-wheeler's rollout: left of the path positive.

    The error ``y − y_desired`` projected on the left normal of the desired path's direction
    (the tangent of ``y_desired``, by central differences; held from the nearest sample where
    the path moves while it stands still; the robot's heading if it never moves).
    """
    t, y, yd = np.asarray(rollout.t, float), np.asarray(rollout.y, float), np.asarray(rollout.y_desired, float)
    velocity = np.gradient(yd, t, axis=0) if t.size > 1 else np.zeros_like(yd)
    speed = np.linalg.norm(velocity, axis=1)
    moving = np.flatnonzero(speed > 1e-6 * max(1.0, float(speed.max(initial=0.0))))
    if moving.size == 0:
        heading = np.asarray(rollout.q, float)[:, 2]
    else:
        nearest = moving[np.clip(np.searchsorted(moving, np.arange(t.size)), 0, moving.size - 1)]
        heading = np.arctan2(velocity[nearest, 1], velocity[nearest, 0])
    e = y - yd
    return -e[:, 0] * np.sin(heading) + e[:, 1] * np.cos(heading)


def _plane_rollout(rollout, system):
    """:func:`plot_rollout` of a two-wheeler's run in the plane."""
    fig, (ax_xy, ax_heading, ax_pitch, ax_tau, ax_cross) = _five_panels()
    _plane_path(ax_xy, rollout.y_desired, rollout.y, "actual")
    ax_xy.legend(loc="best", fontsize="small")
    ax_xy.grid(True, alpha=0.3)
    limits = np.asarray(rollout.torque_limit, float)
    _plane_time_axes((ax_heading, ax_pitch, ax_tau), rollout.t, rollout.q[:, 2], rollout.q[:, 3], rollout.tau,
                     limits if limits.size == 2 else None, _wheel_names(rollout, system), "actual",
                     rollout.max_shape_rad)
    for k, (t0, t1) in enumerate(_saturated_spans(rollout)):
        ax_tau.axvspan(t0, t1, color="C3", alpha=0.15, linewidth=0, label="at torque limit" if k == 0 else None)
    across = _cross_track(rollout)
    ax_cross.plot(rollout.t, 1e3 * across, color="C3",
                  label=f"cross-track (max |·| {1e3 * np.abs(across).max():.3g} mm)")
    ax_cross.axhline(0.0, color="0.5", linewidth=0.8)
    ax_cross.set_xlabel("t [s]")
    ax_cross.set_ylabel("cross-track error [mm]")
    ax_cross.set_title("cross-track error (left of the desired path positive)")
    ax_cross.legend(loc="best", fontsize="small")
    ax_cross.grid(True, alpha=0.3)
    if ax_tau.get_legend() is not None:
        ax_tau.legend(loc="best", fontsize="small")
    state = getattr(rollout, "verdict", "balanced" if rollout.balanced else "fell")
    fig.suptitle(f"{rollout.robot}: {rollout.motion} in the plane from {rollout.start}, closed loop, {state}; "
                 f"final error {rollout.final_error_m:.2g} m")
    return fig


def save_figure(fig, path: str | os.PathLike) -> Path:
    """Write ``fig`` to ``path`` as PNG at :data:`DPI` dots per inch; returns the path written.

    The parent folder is created if missing. Works with any backend, including none chosen
    (matplotlib renders PNG with Agg).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, format="png")
    return path
