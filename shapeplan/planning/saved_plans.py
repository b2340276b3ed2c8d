"""What a saved plan records of the robot it was planned for, and the check that it is run on that robot.

A plan is planned on one System: its coordinates and inputs, its masses and locks, its floor and,
for a two-wheeler that steers, its drive. :func:`plan_fingerprint` is what the plan keeps of it
(``extra["system"]``, written with the plan by :meth:`~shapeplan.planning.shape_plan.ShapePlan.save`);
:func:`check_saved_plan` refuses the plan on any other robot or loading, saying what differs and
what to do.
"""

from __future__ import annotations

import numpy as np

from ..model.system import System

__all__ = ["plan_fingerprint", "check_saved_plan"]


def plan_fingerprint(system: System) -> dict:
    """What a saved plan records of the robot it was planned for (see :func:`check_saved_plan`).

    Its coordinates and inputs by name, and the inertia matrix and gravity at the System's
    origin (``q = 0``), which differ for any other robot or loading (other masses, locks, motors);
    its rolling-resistance coefficient [m] when it has one; and for a two-wheeler that steers, its
    drive: the wheel motors, the track [m] and ``M_ν`` upright (3, 3).
    """
    zero = np.zeros((1, system.n))
    fingerprint = {"robot": system.name, "independent": list(system.coordinates.independent),
                   "external": list(system.coordinates.external_names), "shape": list(system.coordinates.shape_names),
                   "actuators": list(system.coordinates.actuators), "M0": system.mass_matrix(zero)[0].tolist(),
                   "G0": system.gravity(zero)[0].tolist()}
    if system.rolling_resistance:
        fingerprint["rolling_resistance"] = system.rolling_resistance
    drive = system.differential
    if drive is not None:  # a two-wheeler that steers: its drive's inputs and inertia upright, and its track
        fingerprint.update(drive="differential", wheels=list(drive.input_names), track_m=drive.track_m,
                           M_nu0=drive.mass(drive.theta_eq).tolist())
    return fingerprint


def check_saved_plan(system: System, saved, path=None):
    """``saved`` (a :class:`~shapeplan.planning.shape_plan.ShapePlan`) if it was planned for ``system``; else InputError.

    The plan must name the same coordinates and inputs, the robot's inertia matrix and
    gravity at the origin must match the ones it was planned on to 1e-9 (relative), and its
    rolling-resistance coefficient must be the one the plan anticipated. A two-wheeler's plan in
    the plane needs the robot loaded with its wheels steering (and a plan along the heading, the
    planar model), the same wheel motors, track and drive inertia upright.

    Raises:
        InputError: The plan is for another robot, or another loading of it (``option="plan"``).
    """
    from ..errors import InputError

    where = f"{path}: " if path is not None else ""
    stored = (saved.extra or {}).get("system")
    if stored is None:
        raise InputError(f"{where}this plan was saved without the robot it was planned for; plan it again with "
                         "`shapeplan plan ... --out FILE`", option="plan")
    mine = plan_fingerprint(system)
    planned_in_plane, steers = stored.get("drive") == "differential", mine.get("drive") == "differential"
    if planned_in_plane != steers:
        said = ("a path in the plane, for its wheels steering" if planned_in_plane else
                "along the heading alone, for the planar model (drive 'planar')")
        redo = "without --planar (drive='differential')" if planned_in_plane else "with --planar (drive='planar')"
        because = next((w.split("the wheels do not steer because ", 1)[1] for w in system.model_info.warnings
                        if "the wheels do not steer because " in w), None)
        raise InputError(f"{where}planned {said}, but {system.name!r} as loaded "
                         f"{'does not steer' if planned_in_plane else 'steers'}"
                         f"{f' ({because})' if planned_in_plane and because else ''}: load it {redo}, or plan it "
                         "again", option="plan")
    for key in ("independent", "external", "shape", "actuators", "wheels"):
        if stored.get(key) != mine.get(key):
            raise InputError(f"{where}planned for {stored.get('robot')!r} with {key} {stored.get(key)}, but "
                             f"{system.name!r} as loaded has {key} {mine[key]}: give the robot and the loading "
                             "options (--actuated, --lock, --spec) it was planned with", option="plan")
    for key in ("track_m", "M0", "G0", "M_nu0"):
        if key not in mine:
            continue
        if key not in stored:
            raise InputError(f"{where}the plan's record of its robot has no {key!r}: it was not written by "
                             "`shapeplan plan ... --out FILE`; plan it again", option="plan")
        a, b = np.asarray(stored[key], dtype=float), np.asarray(mine[key], dtype=float)
        if a.shape != b.shape or np.abs(a - b).max(initial=0.0) > 1e-9 * max(1.0, np.abs(b).max(initial=0.0)):
            what, why = (("track", "the wheels or tyres placed otherwise") if key == "track_m" else
                         ("gravity", "other masses or locks") if key == "G0" else
                         ("inertia", "other masses, inertias or locks"))
            raise InputError(f"{where}planned for {stored.get('robot')!r}, whose {what} differs from "
                             f"{system.name!r} as loaded ({why}): plan it again for this robot", option="plan")
    planned_on, here = float(stored.get("rolling_resistance", 0.0)), system.rolling_resistance
    if planned_on != here:
        raise InputError(f"{where}planned for a floor with rolling resistance {planned_on:g} m, but {system.name!r} "
                         f"as loaded has {here:g} m: load it with rolling_resistance={planned_on:g} "
                         f"(--rolling-resistance {planned_on:g}) or plan it again", option="plan")
    return saved
