"""The ``shapeplan`` command line.

Subcommands: ``robots``, ``check``, ``plan``, ``simulate``, ``robustness``. Exit codes: 0 success; 1 the
model is valid but a property fails (``check``), planning failed / the robot was refused (``plan``,
``simulate``, ``robustness``), the simulated robot fell (``simulate``), or a study trial did not
succeed (``robustness``);
2 unusable input (the message on stderr names the file, element or option at fault);
3 an internal error (a bug: please report it). ``--json`` prints one JSON object, also when the
robot is refused or planning fails. The properties and the planners are explained in the
docs (``docs/concepts.md``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from typing import Sequence

import numpy as np

from .validation import MAX_PLAN_SAMPLES, MAX_ROLLOUT_STEPS

__all__ = ["main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3

#: The command-line spelling of each Python parameter an InputError can name.
_FLAGS = {"dt": "--dt", "duration": "--duration", "control_period": "--control-period", "noise": "--noise",
          "mismatch": "--mismatch", "pushes": "--push", "torque_limit": "--torque-limit", "seed": "--seed",
          "method": "--method", "start": "--start", "trials": "--trials", "motion": "--motion",
          "push_max": "--push-max", "workers": "--workers", "scheduler": "--scheduler",
          "trial_timeout": "--trial-timeout", "resume": "--resume", "out": "--out", "plan": "--plan",
          "actuated": "--actuated", "spec": "--spec", "lock": "--lock", "robot": "ROBOT", "system": "ROBOT",
          "tolerance": "--tolerance", "engine": "--engine", "rolling_friction": "--rolling-friction",
          "rolling_resistance": "--rolling-resistance",
          "delay": "--delay"}


def _version() -> str:
    from . import __version__

    return __version__


def _q(value: float, unit: str = "") -> str:
    """A quantity for people: 3 significant digits, 0 below the numerical noise."""
    from .formatting import quantity

    return quantity(value, unit)


def _qs(*values: float, unit: str = "m") -> list[str]:
    """Related quantities for people, one noise floor for all (:func:`shapeplan.formatting.quantities`)."""
    from .formatting import quantities

    return quantities(values, unit)


def _terminal_width() -> int:
    """Columns to wrap tables to: the terminal's (``COLUMNS`` when set), 100 when not a terminal."""
    import shutil

    return max(60, min(shutil.get_terminal_size((100, 24)).columns, 200))


def _torque_unit(units: list[str]) -> str:
    return units[0] if len(set(units)) == 1 else "N·m or N"


def _failure(args, system, exc, key: str, motion=None) -> int:
    """A refused robot (PropertyError), a failed plan or a broken simulation: one line on stderr, or one JSON
    object; exit 1. ``motion``: what the JSON names as the motion (default ``args.motion``)."""
    from .errors import PropertyError

    refused = isinstance(exc, PropertyError)
    what = "simulation stopped" if isinstance(exc, np.linalg.LinAlgError) else "planning failed"
    reason = f"{system.name} refused: {exc}" if refused else f"{what}: {exc}"
    if args.json:
        record = {"robot": system.name, "motion": args.motion if motion is None else motion, "method": args.method,
                  key: False, "refused": refused, "message": reason}
        if refused:
            record["property"] = exc.property_id
        print(json.dumps(record))
    else:
        print(f"shapeplan: {reason}", file=sys.stderr)
    return EXIT_FAILED


class _UsageError(Exception):
    """A command line argparse refused: its message and the option it names, if any."""

    def __init__(self, message: str, usage: str, prog: str):
        super().__init__(message)
        self.usage, self.prog = usage, prog
        named = re.match(r"argument (\S+?)(/\S+)?: ", message)
        self.option = named.group(1) if named else None


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors with exit code 2 and no traceback (as argparse does).

    The error is raised as :class:`_UsageError` so that ``main`` can also print it as JSON.
    """

    def error(self, message):
        raise _UsageError(message, self.format_usage(), self.prog)


def _csv(text: str) -> list[str]:
    items = [t.strip() for t in text.split(",")]
    if not all(items):
        raise argparse.ArgumentTypeError(f"'{text}' is not a comma-separated list of joint names")
    return items


#: The options that say which robot a command works on and how it is loaded: every command that
#: takes a ROBOT takes all of them (tests/test_cli_contract.py walks the subcommands).
ROBOT_OPTIONS = ("--actuated", "--spec", "--lock", "--package-dir", "--planar")


def _add_robot_options(parser: argparse.ArgumentParser, metavar: str = "ROBOT") -> None:
    """The ROBOT argument and :data:`ROBOT_OPTIONS`: one definition for every command."""
    parser.add_argument("target", metavar=metavar,
                        help="a bundled robot name, erd:NAME (an example-robot-data robot, see robots --erd) or a "
                             "URDF path")
    parser.add_argument("--actuated", type=_csv, metavar="J,...",
                        help="actuated joints (overrides transmissions and sidecar)")
    parser.add_argument("--spec", metavar="FILE", help="sidecar file (default: <stem>.shapeplan.toml beside the URDF)")
    parser.add_argument("--lock", action="append", default=[], metavar="PATTERN[=VALUE]",
                        help="hold the joints matching PATTERN (fnmatch, comma-separated) at VALUE [rad or m, "
                             "default 0], e.g. --lock 'JRA*,JLA*' --lock turret_pan=0.3 (repeatable; overrides "
                             "the sidecar's [lock] for the same pattern)")
    parser.add_argument("--package-dir", type=_package_dir, action="append", default=[], metavar="NAME=DIR",
                        help="folder of package NAME for package://NAME/... paths (meshes in --html/--view; "
                             "repeatable; ROS_PACKAGE_PATH is searched too)")
    parser.add_argument("--planar", action="store_true",
                        help="a two-wheeler with a motor on each wheel: model it along its heading only, the wheels "
                             "acting as one (default: they steer, and it moves in the plane)")


def _load(args, *, say_warnings: bool = True):
    """The System for ``args.target`` (with --actuated, --spec, --lock); its model warnings go to stderr."""
    from . import load
    from .model.locking import parse_lock_options

    resistance = getattr(args, "rolling_resistance", None)  # plan and simulate take it
    system = load(args.target, actuated=args.actuated, spec=args.spec, lock=parse_lock_options(args.lock),
                  rolling_resistance=resistance or 0.0, drive="planar" if args.planar else None)
    if say_warnings:
        _say_warnings(system)
    if resistance is None and getattr(args, "engine", None) == "mujoco" and not getattr(args, "plan_file", None):
        system = _on_mujocos_floor(system, args.rolling_friction)
    return system


def _on_mujocos_floor(system, rolling_friction):
    """The System planned for MuJoCo's floor: its rolling friction as the rolling resistance, unless it does not roll.

    ``simulate --engine mujoco`` without ``--rolling-resistance`` plans for the floor it will roll on
    (``--rolling-friction``, default MuJoCo's 1e-4 m); ``--rolling-resistance 0`` plans for a free-rolling one.
    A cart on a rail does not roll.
    """
    from .errors import InputError
    from .loop.mujoco.scene import ROLLING_FRICTION_M

    floor = ROLLING_FRICTION_M if rolling_friction is None else rolling_friction
    if not floor:
        return system
    try:
        planned = system.with_rolling_resistance(floor)
    except InputError:  # no rolling contact: a cart on its rail
        return system
    print(f"shapeplan: note: the plan anticipates MuJoCo's rolling friction, {floor:g} m "
          "(--rolling-resistance 0 plans for a floor that rolls freely)", file=sys.stderr)
    return planned


def _input_units(system, record) -> list[str]:
    """The unit of each input of a plan or rollout: the System's, or a two-wheeler's two wheel torques in the plane."""
    if record.extra.get("drive") == "differential":
        return ["N·m", "N·m"]
    return system.input_units


def _say_warnings(system) -> None:
    for line in system.model_info.warnings:
        print(f"shapeplan: warning: {line}", file=sys.stderr)


def _package_dir(text: str) -> tuple[str, str]:
    """``--package-dir NAME=DIR`` -> (NAME, DIR), DIR an existing folder."""
    name, sep, folder = text.partition("=")
    name, folder = name.strip(), folder.strip()
    if not sep or not name or "/" in name or not folder:
        raise argparse.ArgumentTypeError(f"'{text}' is not NAME=DIR (the folder of package://NAME/...)")
    if not os.path.isdir(folder):
        raise argparse.ArgumentTypeError(f"'{text}': {folder} is not a directory")
    return name, folder


def _add_motion_options(parser: argparse.ArgumentParser, record: str, *, saved_plan: bool = False) -> None:
    """Options shared by ``plan`` and ``simulate``; ``record`` names what --out/--html save.

    ``saved_plan``: MOTION may be left out when ``--plan FILE`` gives a saved plan instead.
    """
    _add_robot_options(parser)
    parser.add_argument("--rolling-resistance", type=float, default=None, metavar="M",
                        help="the floor resists the rolling of the ball or wheels with a torque M × m g [m] (1e-4 is "
                             "a hard floor's and MuJoCo's default): the plan anticipates it, the Pinocchio plant has it "
                             "and --engine mujoco rolls on the same floor (default 0: rolls freely; with --engine "
                             "mujoco, MuJoCo's rolling friction)")
    parser.add_argument("motion", metavar="MOTION", nargs="?" if saved_plan else None,
                        help="line, circle, figure8, join-circle-leave or waypoints"
                             + (" (not with --plan)" if saved_plan else ""))
    if saved_plan:
        parser.add_argument("--plan", metavar="FILE", dest="plan_file",
                            help="simulate this saved plan (a `plan --out` file, checked against ROBOT) instead of "
                                 "planning MOTION")
    _add_method_option(parser)
    parser.add_argument("--points", metavar="X,Y;X,Y;...", help="waypoints for MOTION=waypoints [m]")
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                        help="override a motion parameter, e.g. radius=1.5, duration=30, goal=3,1 (repeatable)")
    parser.add_argument("--dt", type=float, default=0.01,
                        help=f"plan sample period [s] (default 0.01; at most {MAX_PLAN_SAMPLES:,} samples of the motion)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    parser.add_argument("--out", metavar="FILE", help=f"save the {record} (.npz)")
    parser.add_argument("--plot", metavar="FILE", help=f"save a figure of the {record} (PNG; needs matplotlib)")
    parser.add_argument("--html", metavar="FILE", help=f"save a self-contained HTML playback of the {record} (meshcat)")
    parser.add_argument("--view", action="store_true",
                        help=f"play the {record} in a local meshcat viewer after the summary (until Ctrl-C)")
    parser.add_argument("--force", action="store_true", help="overwrite existing --out/--plot/--html files")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="shapeplan", description="Shape-trajectory planning for underactuated balancing robots.",
                     epilog="Exit codes: 0 success, 1 a property or plan failed or the robot fell, 2 unusable input, "
                            "3 a bug. The properties, planners and controllers are explained in docs/concepts.md; "
                            "tutorials in docs/tutorials/.")
    parser.add_argument("--version", action="version", version=f"shapeplan {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    robots = sub.add_parser("robots", help="list the bundled robots, one name per line")
    robots.add_argument("--erd", action="store_true",
                        help="list the example-robot-data robots instead (name and URDF path; check them as erd:NAME)")

    check = sub.add_parser("check", help="check properties (i)-(xi) of a robot",
                           description="Check kinetic symmetry and properties (i)-(xi) for a robot (explained in "
                                       "docs/concepts.md). Exit 0 when all hold, 1 when one fails, 2 when the input "
                                       "is unusable.")
    _add_robot_options(check, "TARGET")
    check.add_argument("--json", action="store_true", help="print one JSON object instead of a table")

    plan = sub.add_parser("plan", help="plan a shape trajectory for a motion",
                          description="Plan the shape trajectory that makes a robot's ground-plane output follow a "
                                      "motion. Exit 0 on success, 1 when planning fails or the robot is refused, "
                                      "2 on bad input.")
    _add_motion_options(plan, "plan")
    plan.add_argument("--table", metavar="FILE.csv",
                      help="write the plan as a CSV table (one header row with units): t, the desired output and its "
                           "velocity, the shape and its rate, the external rates, the feed-forward inputs and each "
                           "URDF joint's effort, every --table-dt seconds")
    plan.add_argument("--table-dt", type=float, default=0.002, metavar="S",
                      help="the table's sample period [s] (default 0.002, the control period)")

    sim = sub.add_parser("simulate", help="simulate a plan under balancing + tracking control",
                         description="Plan a motion, then simulate the robot tracking it with the balancing and "
                                     "tracking controllers on the full dynamics. Exit 0 when it stays balanced, 1 when "
                                     "it falls or planning fails, 2 on bad input.")
    _add_motion_options(sim, "rollout", saved_plan=True)
    sim.add_argument("--start", choices=("planned", "rest"), default="planned",
                     help="start in the plan's initial state, or at rest at the motion's initial position")
    sim.add_argument("--mismatch", type=float, default=0.0, metavar="F",
                     help="the simulated robot's masses, inertias and COM offsets are (1+F) times the model's")
    sim.add_argument("--noise", type=float, default=0.0, metavar="SIGMA", help="sensor noise std [rad or m]")
    sim.add_argument("--push", action="append", default=[], metavar="T,IMPULSE",
                     help="horizontal impulse on the body at time T [s] of the plan's clock: IMPULSE [N s] along the "
                          "output axis of a planar robot, IX,IY for one moving in the plane (repeatable; a "
                          "negative time, during pre-actuation, as --push=-3,0.05)")
    sim.add_argument("--duration", type=float, metavar="S",
                     help=f"simulated time [s] (default: three laps of a periodic motion, else the whole plan; at most "
                          f"{MAX_ROLLOUT_STEPS:,} control periods)")
    sim.add_argument("--control-period", type=float, default=0.002, metavar="S", help="controller period [s]")
    limits = sim.add_mutually_exclusive_group()
    limits.add_argument("--torque-limit", type=float, metavar="TAU",
                        help="saturation of every input [N·m, or N for a force] (default: the URDF's effort limits)")
    limits.add_argument("--no-torque-limits", action="store_true", help="do not saturate the inputs at all")
    _add_tolerance_option(sim)
    sim.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    sim.add_argument("--engine", choices=("pinocchio", "mujoco"), default="pinocchio",
                     help="the simulated plant: the model's own dynamics (default), or MuJoCo's compile of the URDF, "
                          "rolling on a floor by its contact (pip install 'shapeplan[mujoco]')")
    sim.add_argument("--rolling-friction", type=float, metavar="M",
                     help="with --engine mujoco: the contact's rolling-friction coefficient [m] (rolling-resistance "
                          "torque per newton of load; default 1e-4, 0 rolls freely as the model does)")
    _add_delay_option(sim)
    _add_robustness_parser(sub)
    return parser


def _add_method_option(parser: argparse.ArgumentParser) -> None:
    """``--method``: every registered planner (:mod:`shapeplan.planners`)."""
    from .planners import PLANNERS

    parser.add_argument("--method", choices=tuple(PLANNERS), default="exact",
                        help="planner (default: exact): " + "; ".join(f"{p.name}: {p.summary}" if p.summary else p.name
                                                                      for p in PLANNERS.values()))


def _add_tolerance_option(parser: argparse.ArgumentParser) -> None:
    from .loop.rollout import TRACKING_TOLERANCE_M

    parser.add_argument("--tolerance", type=float, default=TRACKING_TOLERANCE_M, metavar="M",
                        help="the run tracked when it stayed balanced and its largest error over the judged window "
                             f"(the last lap, or the last 20 %%) is at most M [m] (default {TRACKING_TOLERANCE_M:g})")


def _add_delay_option(parser: argparse.ArgumentParser) -> None:
    from .validation import MAX_DELAY_S

    parser.add_argument("--delay", type=float, default=0.0, metavar="S",
                        help="input delay [s]: each input the controller computes reaches the actuators S seconds "
                             f"later, which hold the robot's starting input until then (default 0; at most "
                             f"{MAX_DELAY_S:g} s, e.g. 0.005)")


def _add_robustness_parser(sub) -> None:
    from .loop.robustness import (CROSS_TRACK_TOLERANCE_M, LAPS, MISMATCH, MOTIONS, NOISE_MAX, PUSH_MAX,
                                  PUSH_MIN_FRACTION, STUDY_MOTIONS, SUCCESS_ERROR_M, TRIAL_TIMEOUT_S,
                                  TWO_WHEELER_MOTIONS)

    study = sub.add_parser(
        "robustness", help="Monte Carlo study of the closed loop under model error, noise and pushes",
        description="Run TRIALS closed-loop trials of a robot, each planned on the nominal model and simulated on a "
                    "plant with drawn mass, inertia and COM errors, sensor noise and one push, all from the trial's "
                    "own seed; one JSON line per trial is appended to --out as it finishes. A trial succeeds when the "
                    f"robot stays balanced and its largest error over the judged window is at most --tolerance (default {SUCCESS_ERROR_M:g} m) "
                    "(definitions in shapeplan/loop/robustness/study.py). Exit 0 when every trial succeeded, 1 when one did not "
                    "(fell, missed, or has no result) or planning failed, 2 on bad input.")
    _add_robot_options(study)
    study.add_argument("--rolling-resistance", type=float, default=0.0, metavar="M",
                       help="the floor resists the rolling of the ball or wheels with a torque M × m g [m]: every "
                            "trial's plan anticipates it and its plant has it (default 0: rolls freely)")
    study.add_argument("--motion", action="append", metavar="M",
                       help=f"motion to run, repeatable: a paper motion ({', '.join(MOTIONS)}) or "
                            + ", ".join(f"{name} ({what})" for name, (_, what) in STUDY_MOTIONS.items())
                            + f"; default all the paper motions, and {', '.join(TWO_WHEELER_MOTIONS)} for a "
                            "two-wheeler that steers; trial i runs motion i mod their number")
    _add_method_option(study)
    study.add_argument("--plan", metavar="FILE", dest="plan_file",
                       help="run every trial on this saved plan (a `plan --out` file, checked against ROBOT) instead "
                            "of planning the motions")
    study.add_argument("--trials", type=int, required=True, metavar="N", help="number of trials")
    study.add_argument("--seed", type=int, default=0, metavar="S",
                       help="seed of the study; trial i draws from SeedSequence(S).spawn's i-th child (default 0)")
    study.add_argument("--out", required=True, metavar="FILE.jsonl", help="the study file, one JSON line per trial")
    study.add_argument("--mismatch", type=float, default=MISMATCH, metavar="F",
                       help=f"relative mass, inertia and COM errors each uniform in [-F, F] (default {MISMATCH:g})")
    study.add_argument("--noise", type=float, default=NOISE_MAX, metavar="SIGMA",
                       help=f"sensor-noise standard deviation uniform in [0, SIGMA] [rad or m] (default {NOISE_MAX:g})")
    study.add_argument("--push-max", type=float, default=PUSH_MAX, metavar="V",
                       help=f"push impulse uniform in [{PUSH_MIN_FRACTION:g} V, V] x total mass [m/s x kg = N s] "
                            f"(default {PUSH_MAX:g}; 0: no push)")
    study.add_argument("--duration", type=float, metavar="S",
                       help="simulated time of each trial [s] (default: --laps laps of a periodic motion, else the "
                            "whole plan)")
    study.add_argument("--laps", type=int, default=LAPS, metavar="N",
                       help=f"laps of a periodic motion in each trial, without --duration (default {LAPS})")
    study.add_argument("--cross-track-tolerance", type=float, default=CROSS_TRACK_TOLERANCE_M, metavar="M",
                       help="a two-wheeler that steers: the summary also counts the trials that stay balanced with "
                            "the largest distance from the path over the judged window at most M [m] (default "
                            f"{CROSS_TRACK_TOLERANCE_M:g})")
    study.add_argument("--workers", type=int, metavar="K", help="worker processes on this machine (default: usable cores)")
    study.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="run the trials on this Dask scheduler's workers instead (pip install 'shapeplan[dask]')")
    study.add_argument("--trial-timeout", type=float, default=TRIAL_TIMEOUT_S, metavar="S",
                       help=f"a trial still running after S seconds is stopped and recorded as an error "
                            f"(default {TRIAL_TIMEOUT_S:g})")
    study.add_argument("--resume", action="store_true", help="keep the trials already in --out and run the others")
    study.add_argument("--force", action="store_true", help="overwrite an existing --out or --plot")
    study.add_argument("--plot", metavar="FILE",
                       help="save a figure: success rate and error against model-error magnitude (PNG; needs matplotlib)")
    _add_tolerance_option(study)
    _add_delay_option(study)
    study.add_argument("--json", action="store_true", help="print the summary as one JSON object")


def _cmd_robots(args) -> int:
    from .model.robots import bundled_robots, erd_robots

    if args.erd:
        robots = erd_robots()
        if not robots:
            print("shapeplan: example-robot-data is not installed (pip install example-robot-data)", file=sys.stderr)
            return EXIT_FAILED
        width = max(map(len, robots))
        for name, path in robots.items():
            print(f"{name:<{width}}  {path}")
        return EXIT_OK
    for name in bundled_robots():
        print(name)
    return EXIT_OK


def _cmd_check(args) -> int:
    from .properties import check

    system = _load(args)  # the warnings go to stderr, once: the table counts them
    report = check(system)
    if args.json:  # "model": what the loader did to the file (root, ground contact, locks, warnings)
        print(json.dumps({**report.to_dict(), "model": system.model_info.to_dict()}))
    else:
        width = _terminal_width()
        print(report.table(width))
        print("\n".join(system.model_info.lines(width, warnings=False)))
    return EXIT_OK if report.holds else EXIT_FAILED


def _number_or_vector(name: str, text: str):
    from .errors import InputError

    try:
        if ";" in text:
            return [[float(v) for v in row.split(",")] for row in text.split(";") if row.strip()]
        if "," in text:
            return [float(v) for v in text.split(",")]
        return float(text)
    except ValueError:
        raise InputError(f"--param {name}={text}: not a number, an 'x,y' pair or an 'x,y;x,y' list",
                         option="--param") from None


def _motion_params(args) -> dict:
    from .errors import InputError

    params = {}
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise InputError(f"--param {item!r}: expected NAME=VALUE", option="--param")
        params[name.strip()] = _number_or_vector(name, value.strip())
    if args.points is not None:
        if args.motion != "waypoints":
            raise InputError("--points is only for MOTION=waypoints", option="--points")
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

    from .view.visualize import MeshWarning

    with warnings.catch_warnings():
        warnings.simplefilter("always", MeshWarning)
        warnings.showwarning = lambda message, *_, **__: print(f"shapeplan: warning: {message}", file=sys.stderr)
        call(system, record, *extra, package_dirs=dict(args.package_dir))


def _write_outputs(args, system, record, figure: str) -> None:
    """``--out`` (the record), ``--plot`` (``shapeplan.view.plots.<figure>``) and ``--html`` (playback)."""
    if args.out:
        record.save(args.out)
    if args.plot:
        from .view import plots

        plots.save_figure(getattr(plots, figure)(record, system), args.plot)
    if args.html:
        from .view.visualize import write_html

        _play(write_html, args, system, record, args.html)


def _cmd_plan(args) -> int:
    import warnings

    from .errors import PlanningError, PropertyError
    from .planning.planner import InitialStateWarning, plan
    from .planning.trajectories import paper_motion
    from .validation import positive_number, validate_plan_inputs

    _refuse_overwrite([args.out, args.plot, args.html, args.table], args.force)
    if args.table is not None:
        positive_number(args.table_dt, "--table-dt", "[s]")
    trajectory = paper_motion(args.motion, **_motion_params(args))
    validate_plan_inputs(trajectory, args.dt)  # before loading: plan() checks again, with the system
    system = _load(args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", InitialStateWarning)
        try:
            result = plan(system, trajectory, args.method, dt=args.dt, motion=args.motion)
        except (PropertyError, PlanningError) as exc:
            return _failure(args, system, exc, "success")
    for w in caught:
        print(f"shapeplan: warning: {w.message}", file=sys.stderr)
    _write_outputs(args, system, result, "plot_plan")
    if args.table:
        result.write_table(args.table, args.table_dt, system)
    units = _input_units(system, result)
    s = {**result.summary(), "torque_units": units}
    if args.json:
        print(json.dumps(s))
    else:
        print(f"{s['robot']} {s['motion']} ({s['method']}, {_q(s['duration_s'], 's')}): "
              f"{'success' if s['success'] else 'FAILED'}: {s['message']}")
        print("  physical error  RMSE {}, max {}".format(*_qs(s["rmse_m"], s["max_error_m"])))
        print("  internal error  RMSE {}, max {}".format(*_qs(s["internal_rmse_m"], s["internal_max_error_m"])))
        print(f"  peak lean {_q(np.degrees(s['max_shape_rad']), 'deg')}, peak torque "
              f"{_q(s['max_torque'], _torque_unit(units))}, plan time {1e3 * s['plan_time_s']:.1f} ms, "
              f"{s['iterations']} iteration{'' if s['iterations'] == 1 else 's'}")
        for path, what in ((args.out, "plan"), (args.plot, "figure"), (args.html, "playback"), (args.table, "table")):
            if path:
                print(f"  {what} written to {path}")
    if args.view:
        from .view.visualize import serve

        sys.stdout.flush()
        _play(serve, args, system, result)
    return EXIT_OK if result.success else EXIT_FAILED


def _pushes(items):
    from .errors import InputError
    from .loop.simulation import Push

    pushes = []
    for item in items:
        try:
            values = [float(v) for v in item.split(",")]
        except ValueError:
            values = []
        if len(values) < 2:
            raise InputError(f"--push {item!r}: expected T,IMPULSE or T,IX,IY (time [s], impulse [N s])",
                             option="--push")
        pushes.append(Push(values[0], tuple(values[1:])))
    return pushes


def _cmd_simulate(args) -> int:
    import warnings

    from .errors import PlanningError, PropertyError
    from .planning.planner import InitialStateWarning, plan
    from .loop.simulation import check_engine, simulate
    from .planning.trajectories import paper_motion
    from .validation import PLANE_AXES, positive_number, validate_plan_inputs, validate_pushes, \
        validate_simulation_inputs

    _refuse_overwrite([args.out, args.plot, args.html], args.force)
    # the numbers that need no plan are refused before any loading or planning
    validate_simulation_inputs(duration=args.duration, control_period=args.control_period, noise=args.noise,
                               mismatch=args.mismatch, torque_limit=args.torque_limit, seed=args.seed,
                               delay=args.delay)
    positive_number(args.tolerance, "tolerance", "[m]")
    check_engine(args.engine, args.rolling_friction)  # mujoco installed, before the robot is loaded
    saved = _saved_plan(args)
    if saved is None:
        trajectory = paper_motion(args.motion, **_motion_params(args))
        validate_plan_inputs(trajectory, args.dt)
    pushes = _pushes(args.push)
    system = _load(args)
    axes = PLANE_AXES if system.differential is not None else system.output_axes  # a two-wheeler's pushes: x, y
    validate_pushes(pushes, (-np.inf, np.inf), axes)  # finite, one component per axis; the window
    # is checked by simulate(), once the plan says where it starts
    try:
        if saved is not None:
            from .planning.saved_plans import check_saved_plan

            planned = check_saved_plan(system, saved, args.plan_file)
            args.motion, args.method = planned.motion, planned.method
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", InitialStateWarning)  # the start option decides the initial state
                planned = plan(system, trajectory, args.method, dt=args.dt, motion=args.motion)
        with warnings.catch_warnings():  # what the MuJoCo scene reads as meant, said as the loader says it
            warnings.showwarning = lambda message, *_, **__: print(f"shapeplan: warning: {message}", file=sys.stderr)
            rollout = simulate(system, planned, start=args.start, duration=args.duration, mismatch=args.mismatch,
                               noise=args.noise, pushes=pushes, control_period=args.control_period,
                               torque_limit=float("inf") if args.no_torque_limits else args.torque_limit,
                               seed=args.seed, tolerance=args.tolerance, engine=args.engine,
                               rolling_friction=args.rolling_friction, delay=args.delay)
    except (PropertyError, PlanningError, np.linalg.LinAlgError) as exc:  # LinAlgError: the plant's state broke
        return _failure(args, system, exc, "balanced")
    _write_outputs(args, system, rollout, "plot_rollout")
    units = _input_units(system, rollout)
    s = {**rollout.summary(), "torque_units": units}
    if args.engine == "mujoco":
        s.update(_mujoco_summary(rollout))
    if args.json:
        print(json.dumps(s))
    else:
        print(f"{s['robot']} {s['motion']} ({s['method']} plan) from {s['start']}, {_q(s['duration_s'], 's')}: "
              f"{s['message']}")
        settle = ("not below 1 cm at the end" if s["settle_time_s"] is None
                  else f"below 1 cm after {_q(s['settle_time_s'], 's')}")
        t0, t1 = s["tail_window_s"]
        print("  output error RMSE {}, max {}, final {}".format(*_qs(s["rmse_m"], s["max_error_m"], s["final_error_m"]))
              + f"; {settle}")
        print(f"  largest error over the {s['tail_window']} (t = {t0:.4g} to {t1:.4g} s): "
              f"{_q(s['tail_max_error_m'], 'm')}")
        print(f"  peak lean {_q(np.degrees(s['max_shape_rad']), 'deg')}, peak torque "
              f"{_q(s['max_torque'], _torque_unit(units))}; simulation loop {s['sim_wall_s']:.2f} s")
        if s["delay_s"]:
            print(f"  every input reached the actuators {_q(1e3 * s['delay_s'], 'ms')} after it was computed")
        if s.get("drive") == "differential":
            print(f"  cross-track RMS {_q(s['cross_track_rmse_m'], 'm')}, max {_q(s['cross_track_max_m'], 'm')}, "
                  f"heading RMS {_q(np.degrees(s['heading_rmse_rad']), 'deg')} over the {s['tail_window']}; "
                  f"cross-track max over the run {_q(s['cross_track_max_run_m'], 'm')}")
        names = system.differential.input_names if s.get("drive") == "differential" else system.coordinates.actuators
        for name, unit, limit, busy, peak in zip(names, units, s["torque_limit"], s["saturated_s"],
                                                 s["peak_demand"]):
            rating = "no limit" if limit is None else f"limit {_q(limit, unit)}, saturated {_q(busy, 's')}"
            print(f"  input {name}: {rating}, peak demand {_q(peak, unit)}")
        if args.engine == "mujoco":
            print("  MuJoCo, " + ("a rail: no floor contact" if s["max_slip_speed_m_s"] is None else
                                  f"rolling friction {s['rolling_friction_m']:g} m: largest contact-point speed "
                                  f"{_q(s['max_slip_speed_m_s'], 'm/s')}, drift {_q(s['drift_m'], 'm')}, largest depth "
                                  f"{_q(s['max_contact_depth_m'], 'm')}, " + (
                                      f"axle roll up to {_q(np.degrees(s['max_roll_rad']), 'deg')}"
                                      if "max_roll_rad" in s else
                                      f"spin about the vertical up to {_q(np.degrees(s['max_yaw_rad']), 'deg')}")))
    if args.view:
        from .view.visualize import serve

        sys.stdout.flush()
        _play(serve, args, system, rollout)
    return EXIT_OK if rollout.tracked else EXIT_FAILED


def _mujoco_summary(rollout) -> dict:
    """What ``--engine mujoco`` adds to the JSON: the engine, its step, and what the contact did (None on a rail)."""
    extra = rollout.extra
    contact = extra.get("contact")
    return {"engine": "mujoco", "timestep_s": extra["timestep_s"],
            "rolling_friction_m": None if contact is None else contact["rolling"],
            "max_slip_speed_m_s": extra["max_slip_speed_m_s"], "drift_m": extra["drift_m"],
            "max_contact_depth_m": extra["max_contact_depth_m"],
            **({"max_roll_rad": extra["max_roll_rad"]} if "max_roll_rad" in extra  # a two-wheeler: its heading is a
               else {"max_yaw_rad": extra["max_yaw_rad"]})}                        # coordinate, its axle's roll is not


def _saved_plan(args):
    """The ShapePlan of ``--plan FILE`` (MOTION must then be left out), or None to plan MOTION."""
    from .errors import InputError

    if args.plan_file is None:
        if args.motion is None:
            raise InputError("give a MOTION to plan, or --plan FILE (a saved plan) to simulate", option="MOTION")
        return None
    if args.motion is not None:
        raise InputError(f"--plan {args.plan_file} gives the motion; drop MOTION ({args.motion})", option="--plan")
    from .planning.shape_plan import ShapePlan, saved_motion

    saved_motion(args.plan_file)  # a clear error for a file that is not a saved plan
    return ShapePlan.load(args.plan_file)


def _cmd_robustness(args) -> int:
    import contextlib
    import signal
    import time

    from .errors import PlanningError, PropertyError
    from .model.locking import parse_lock_options
    from .loop.robustness import ProgressBar, Study, loaded, run_study, summarize, summary_lines
    from .view.study_plots import plot_study

    study = Study(args.target, trials=args.trials, seed=args.seed, motions=tuple(args.motion) if args.motion else None,
                  mismatch=args.mismatch, noise=args.noise, push_max=args.push_max, duration=args.duration,
                  method=args.method, actuated=args.actuated, spec=args.spec, lock=parse_lock_options(args.lock),
                  drive="planar" if args.planar else None, rolling_resistance=args.rolling_resistance,
                  plan=args.plan_file, tolerance=args.tolerance, delay=args.delay, laps=args.laps,
                  cross_track_tolerance=args.cross_track_tolerance)
    _refuse_overwrite([args.plot], args.force)
    system = loaded(study.source)  # the study's own System: loaded once, its warnings said once
    _say_warnings(system)
    started = time.perf_counter()
    bar = ProgressBar() if sys.stderr.isatty() else None
    stop = signal.getsignal(signal.SIGTERM)
    with contextlib.suppress(ValueError):  # (not in the main thread: no handler, default termination)
        signal.signal(signal.SIGTERM, signal.default_int_handler)  # `kill` stops the workers too, as Ctrl-C does
    try:
        records = run_study(study, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                            force=args.force, trial_timeout=args.trial_timeout, progress=bar)
    except KeyboardInterrupt:  # every finished trial is in the file already
        print(f"\nshapeplan: interrupted; the finished trials are in {args.out}: continue with --resume",
              file=sys.stderr)
        return 130
    except (PropertyError, PlanningError) as exc:  # on the nominal model, before any worker starts
        return _failure(args, system, exc, "success", motion=list(study.motions))
    finally:
        with contextlib.suppress(ValueError):
            signal.signal(signal.SIGTERM, stop)
    summary = summarize(records, study.cross_track_tolerance)
    if args.plot:
        from .view.plots import save_figure

        save_figure(plot_study(records), args.plot)
    if args.json:
        print(json.dumps({"robot": study.robot, "seed": study.seed, "out": str(args.out), **summary}))
    else:
        print(f"{study.robot}, seed {study.seed}: {args.out}")
        print("\n".join(summary_lines(summary, time.perf_counter() - started)))
        if args.plot:
            print(f"  figure written to {args.plot}")
    return EXIT_OK if summary["succeeded"] == study.trials else EXIT_FAILED


def _bad_input(message: str, as_json: bool, *, option: str | None = None, file: str | None = None,
               prog: str = "shapeplan") -> int:
    """Exit 2: the message on stderr, and with ``--json`` one object ``{"error": {"message", "option" | "file"}}``."""
    print(f"{prog}: error: {message}", file=sys.stderr)
    if as_json:
        error = {"message": message}
        if option:
            error["option"] = option
        if file:
            error["file"] = file
        print(json.dumps({"error": error}))
    return EXIT_BAD_INPUT


_COMMANDS = {"robots": _cmd_robots, "check": _cmd_check, "plan": _cmd_plan, "simulate": _cmd_simulate,
             "robustness": _cmd_robustness}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (argparse's own, 0 or 2, for --help, --version and usage errors)."""
    words = list(sys.argv[1:] if argv is None else argv)
    as_json = "--json" in words  # bad input is one JSON object too, for a script that parses the output
    try:
        args = _parser().parse_args(words)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    except _UsageError as exc:
        print(exc.usage, end="", file=sys.stderr)
        return _bad_input(f"{exc}", as_json, option=exc.option, prog=exc.prog)
    from .errors import InputError, ModelError, ShapeplanError

    try:
        code = _COMMANDS[args.command](args)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return code
    except BrokenPipeError:  # the reader went away (`| head`): stop quietly, as cat does
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_OK
    except ShapeplanError as exc:
        flag = _FLAGS.get(exc.option, exc.option) if isinstance(exc, InputError) and exc.option else None
        where = f"{flag}: " if flag and not str(exc).startswith(flag) else ""
        path = getattr(exc, "path", None) if isinstance(exc, ModelError) else None
        return _bad_input(f"{where}{exc}", as_json, option=flag, file=None if path is None else str(path))
    except OSError as exc:
        return _bad_input(f"{exc.filename or ''}: {exc.strerror or exc}", as_json,
                          file=None if exc.filename is None else str(exc.filename))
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
