"""The ``shapeplan`` command line.

Subcommands: ``robots``, ``check``, ``plan``, ``simulate``. Exit codes: 0 success; 1 the model is valid
but a property fails (``check``), planning failed / the robot was refused (``plan``,
``simulate``), or the simulated robot fell (``simulate``);
2 unusable input (the message on stderr names the file, element or option at fault);
3 an internal error (a bug: please report it).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Sequence

import numpy as np

__all__ = ["main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors with exit code 2 and no traceback (as argparse does)."""


def _csv(text: str) -> list[str]:
    items = [t.strip() for t in text.split(",")]
    if not all(items):
        raise argparse.ArgumentTypeError(f"'{text}' is not a comma-separated list of joint names")
    return items


def _add_lock_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--lock", action="append", default=[], metavar="PATTERN[=VALUE]",
                        help="hold the joints matching PATTERN (fnmatch, comma-separated) at VALUE [rad or m, "
                             "default 0], e.g. --lock 'JRA*,JLA*' --lock turret_pan=0.3 (repeatable; overrides "
                             "the sidecar's [lock] for the same pattern)")


def _load(args):
    """The System for ``args.target`` (with --actuated, --spec, --lock); its model warnings go to stderr."""
    from .loading import load
    from .locking import parse_lock_options

    system = load(args.target, actuated=args.actuated, spec=args.spec, lock=parse_lock_options(args.lock))
    for line in system.model_info.warnings:
        print(f"shapeplan: warning: {line}", file=sys.stderr)
    return system


def _package_dir(text: str) -> tuple[str, str]:
    """``--package-dir NAME=DIR`` -> (NAME, DIR), DIR an existing folder."""
    name, sep, folder = text.partition("=")
    name, folder = name.strip(), folder.strip()
    if not sep or not name or "/" in name or not folder:
        raise argparse.ArgumentTypeError(f"'{text}' is not NAME=DIR (the folder of package://NAME/...)")
    if not os.path.isdir(folder):
        raise argparse.ArgumentTypeError(f"'{text}': {folder} is not a directory")
    return name, folder


def _add_motion_options(parser: argparse.ArgumentParser, record: str) -> None:
    """Options shared by ``plan`` and ``simulate``; ``record`` names what --out/--html save."""
    parser.add_argument("target", metavar="ROBOT", help="a bundled robot name or a URDF path")
    parser.add_argument("motion", metavar="MOTION", help="line, circle, figure8, join-circle-leave or waypoints")
    parser.add_argument("--method", choices=("exact", "paper"), default="exact", help="planner (default: exact)")
    parser.add_argument("--points", metavar="X,Y;X,Y;...", help="waypoints for MOTION=waypoints [m]")
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                        help="override a motion parameter, e.g. radius=1.5, duration=30, goal=3,1 (repeatable)")
    parser.add_argument("--dt", type=float, default=0.01, help="plan sample period [s] (default 0.01)")
    parser.add_argument("--actuated", type=_csv, metavar="J,...",
                        help="actuated joints (overrides transmissions and sidecar)")
    parser.add_argument("--spec", metavar="FILE", help="sidecar file (default: <stem>.shapeplan.toml beside the URDF)")
    _add_lock_option(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    parser.add_argument("--out", metavar="FILE", help=f"save the {record} (.npz)")
    parser.add_argument("--plot", metavar="FILE", help=f"save a figure of the {record} (PNG; needs matplotlib)")
    parser.add_argument("--html", metavar="FILE", help=f"save a self-contained HTML playback of the {record} (meshcat)")
    parser.add_argument("--view", action="store_true",
                        help=f"play the {record} in a local meshcat viewer after the summary (until Ctrl-C)")
    parser.add_argument("--force", action="store_true", help="overwrite existing --out/--plot/--html files")
    parser.add_argument("--package-dir", type=_package_dir, action="append", default=[], metavar="NAME=DIR",
                        help="folder of package NAME for package://NAME/... meshes in --html/--view (repeatable; "
                             "ROS_PACKAGE_PATH is searched too)")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="shapeplan", description="Shape-trajectory planning for underactuated balancing robots.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sub.add_parser("robots", help="list the bundled robots, one name per line")

    check = sub.add_parser("check", help="check properties (i)-(xi) of a robot",
                           description="Check kinetic symmetry and properties (i)-(xi) of METHOD.md for a robot. "
                                       "Exit 0 when all hold, 1 when one fails, 2 when the input is unusable.")
    check.add_argument("target", metavar="TARGET", help="a bundled robot name or a URDF path")
    check.add_argument("--actuated", type=_csv, metavar="J,...", help="actuated joints (overrides transmissions and sidecar)")
    check.add_argument("--spec", metavar="FILE", help="sidecar file (default: <stem>.shapeplan.toml beside the URDF)")
    _add_lock_option(check)
    check.add_argument("--json", action="store_true", help="print one JSON object instead of a table")

    plan = sub.add_parser("plan", help="plan a shape trajectory for a motion",
                          description="Plan the shape trajectory that makes a robot's ground-plane output follow a "
                                      "motion. Exit 0 on success, 1 when planning fails or the robot is refused, "
                                      "2 on bad input.")
    _add_motion_options(plan, "plan")

    sim = sub.add_parser("simulate", help="simulate a plan under balancing + tracking control",
                         description="Plan a motion, then simulate the robot tracking it with the balancing and "
                                     "tracking controllers on the full dynamics. Exit 0 when it stays balanced, 1 when "
                                     "it falls or planning fails, 2 on bad input.")
    _add_motion_options(sim, "rollout")
    sim.add_argument("--start", choices=("planned", "rest"), default="planned",
                     help="start in the plan's initial state, or at rest at the motion's initial position")
    sim.add_argument("--mismatch", type=float, default=0.0, metavar="F",
                     help="the simulated robot's masses, inertias and COM offsets are (1+F) times the model's")
    sim.add_argument("--noise", type=float, default=0.0, metavar="SIGMA", help="sensor noise std [rad or m]")
    sim.add_argument("--push", action="append", default=[], metavar="T,IMPULSE",
                     help="horizontal impulse on the body at time T [s]: IMPULSE [N s] (x) or IX,IY (repeatable)")
    sim.add_argument("--duration", type=float, metavar="S", help="simulated time [s] (default: three laps / the plan)")
    sim.add_argument("--control-period", type=float, default=0.002, metavar="S", help="controller period [s]")
    sim.add_argument("--torque-limit", type=float, metavar="TAU", help="saturation of every input")
    sim.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    return parser


def _cmd_robots(args) -> int:
    from .robots import bundled_robots

    for name in bundled_robots():
        print(name)
    return EXIT_OK


def _cmd_check(args) -> int:
    from .properties import check

    system = _load(args)
    report = check(system)
    if args.json:  # "model": what the loader did to the file (root, ground contact, locks, warnings)
        print(json.dumps({**report.to_dict(), "model": system.model_info.to_dict()}))
    else:
        print(report.table())
        print("\n".join(system.model_info.lines()))
    return EXIT_OK if report.holds else EXIT_FAILED


def _number_or_vector(name: str, text: str):
    from .errors import ShapeplanError

    try:
        if ";" in text:
            return [[float(v) for v in row.split(",")] for row in text.split(";") if row.strip()]
        if "," in text:
            return [float(v) for v in text.split(",")]
        return float(text)
    except ValueError:
        raise ShapeplanError(f"--param {name}={text}: not a number, an 'x,y' pair or an 'x,y;x,y' list") from None


def _motion_params(args) -> dict:
    from .errors import ShapeplanError

    params = {}
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ShapeplanError(f"--param {item!r}: expected NAME=VALUE")
        params[name.strip()] = _number_or_vector(name, value.strip())
    if args.points is not None:
        if args.motion != "waypoints":
            raise ShapeplanError("--points is only for MOTION=waypoints")
        params["points"] = _number_or_vector("points", args.points + (";" if ";" not in args.points else ""))
    return params


def _refuse_overwrite(paths, force: bool) -> None:
    from .errors import ShapeplanError

    for path in paths:
        if path and os.path.exists(path) and not force:
            raise ShapeplanError(f"{path} exists; pass --force to overwrite it")
        if path and os.path.dirname(path):
            os.makedirs(os.path.dirname(path), exist_ok=True)


def _play(call, args, system, record, *extra) -> None:
    """``write_html`` or ``serve`` with ``--package-dir``; warnings (unread meshes) go to stderr as they come."""
    import warnings

    from .visualize import MeshWarning

    with warnings.catch_warnings():
        warnings.simplefilter("always", MeshWarning)
        warnings.showwarning = lambda message, *_, **__: print(f"shapeplan: warning: {message}", file=sys.stderr)
        call(system, record, *extra, package_dirs=dict(args.package_dir))


def _write_outputs(args, system, record, figure: str) -> None:
    """``--out`` (the record), ``--plot`` (``shapeplan.plots.<figure>``) and ``--html`` (playback)."""
    if args.out:
        record.save(args.out)
    if args.plot:
        from . import plots

        plots.save_figure(getattr(plots, figure)(record, system), args.plot)
    if args.html:
        from .visualize import write_html

        _play(write_html, args, system, record, args.html)


def _cmd_plan(args) -> int:
    import warnings

    from .errors import PlanningError, PropertyError
    from .planner import InitialStateWarning, plan
    from .trajectories import paper_motion

    _refuse_overwrite([args.out, args.plot, args.html], args.force)
    trajectory = paper_motion(args.motion, **_motion_params(args))
    system = _load(args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", InitialStateWarning)
        try:
            result = plan(system, trajectory, args.method, dt=args.dt, motion=args.motion)
        except (PropertyError, PlanningError) as exc:
            print(f"shapeplan: {system.name} refused: {exc}" if isinstance(exc, PropertyError)
                  else f"shapeplan: planning failed: {exc}", file=sys.stderr)
            return EXIT_FAILED
    for w in caught:
        print(f"shapeplan: warning: {w.message}", file=sys.stderr)
    _write_outputs(args, system, result, "plot_plan")
    if args.json:
        print(json.dumps(result.summary()))
    else:
        s = result.summary()
        print(f"{s['robot']} {s['motion']} ({s['method']}): {'success' if s['success'] else 'FAILED'}")
        print(f"  physical error  RMSE {s['rmse_m']:.3g} m, max {s['max_error_m']:.3g} m")
        print(f"  internal error  RMSE {s['internal_rmse_m']:.3g} m, max {s['internal_max_error_m']:.3g} m")
        print(f"  peak lean {np.degrees(s['max_shape_rad']):.3g} deg, peak torque {s['max_torque']:.3g}, "
              f"plan time {1e3 * s['plan_time_s']:.1f} ms, {s['iterations']} iterations")
        for path, what in ((args.out, "plan"), (args.plot, "figure"), (args.html, "playback")):
            if path:
                print(f"  {what} written to {path}")
    if args.view:
        from .visualize import serve

        sys.stdout.flush()
        _play(serve, args, system, result)
    return EXIT_OK if result.success else EXIT_FAILED


def _pushes(items):
    from .errors import ShapeplanError
    from .simulation import Push

    pushes = []
    for item in items:
        try:
            values = [float(v) for v in item.split(",")]
        except ValueError:
            values = []
        if len(values) < 2:
            raise ShapeplanError(f"--push {item!r}: expected T,IMPULSE or T,IX,IY (time [s], impulse [N s])")
        pushes.append(Push(values[0], tuple(values[1:])))
    return pushes


def _cmd_simulate(args) -> int:
    import warnings

    from .errors import PlanningError, PropertyError, ShapeplanError
    from .planner import InitialStateWarning, plan
    from .simulation import simulate
    from .trajectories import paper_motion

    _refuse_overwrite([args.out, args.plot, args.html], args.force)
    if not (np.isfinite(args.mismatch) and -1 < args.mismatch < 1):
        raise ShapeplanError(f"--mismatch {args.mismatch}: expected a relative error in (-1, 1), e.g. 0.2")
    if not (np.isfinite(args.noise) and args.noise >= 0):
        raise ShapeplanError(f"--noise {args.noise}: expected a non-negative standard deviation")
    trajectory = paper_motion(args.motion, **_motion_params(args))
    pushes = _pushes(args.push)
    system = _load(args)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", InitialStateWarning)  # the start option decides the initial state
            planned = plan(system, trajectory, args.method, dt=args.dt, motion=args.motion)
        rollout = simulate(system, planned, start=args.start, duration=args.duration, mismatch=args.mismatch,
                           noise=args.noise, pushes=pushes, control_period=args.control_period,
                           torque_limit=args.torque_limit, seed=args.seed)
    except (PropertyError, PlanningError) as exc:
        print(f"shapeplan: {system.name} refused: {exc}" if isinstance(exc, PropertyError)
              else f"shapeplan: failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    _write_outputs(args, system, rollout, "plot_rollout")
    s = rollout.summary()
    if args.json:
        print(json.dumps(s))
    else:
        print(f"{s['robot']} {s['motion']} from {s['start']}: {rollout.message}")
        settle = "never" if s["settle_time_s"] is None else f"{s['settle_time_s']:.3g} s"
        print(f"  output error RMSE {s['rmse_m']:.3g} m, max {s['max_error_m']:.3g} m, "
              f"final {s['final_error_m']:.3g} m; below 1 cm after {settle}")
        print(f"  peak lean {np.degrees(s['max_shape_rad']):.3g} deg, peak torque {s['max_torque']:.3g}")
    if args.view:
        from .visualize import serve

        sys.stdout.flush()
        _play(serve, args, system, rollout)
    return EXIT_OK if rollout.balanced else EXIT_FAILED


_COMMANDS = {"robots": _cmd_robots, "check": _cmd_check, "plan": _cmd_plan, "simulate": _cmd_simulate}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    args = _parser().parse_args(argv)
    from .errors import ShapeplanError

    try:
        return _COMMANDS[args.command](args)
    except ShapeplanError as exc:
        print(f"shapeplan: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"shapeplan: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # a bug, not bad input: say so, keep the trace behind a switch
        if os.environ.get("SHAPEPLAN_DEBUG"):
            raise
        print(f"shapeplan: internal error: {type(exc).__name__}: {exc} "
              "(this is a bug; rerun with SHAPEPLAN_DEBUG=1 for the traceback and report it)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
