"""Two-wheelers steering on MuJoCo: the figure-8 with 1 m turns at 0.5 m/s, on a real contact and on the model.

Each published-style two-wheeler (the free-root fixture ``wheeled_pendulum_gazebo``, the
bundled ``segway``, and four files of ``tests/fixtures/wild`` as they come: see ``ROBOTS``) plans the figure-8 with 1 m turns at 0.5 m/s,
``FigureEight.with_turns(radius=1.0, speed=0.5)`` (``x = 4a sin(w t)``, ``y = a sin(2 w t)``:
tightest turn 1 m, peak speed 0.5 m/s, a lap of 60.3 s; the curve is measured below), and
:func:`shapeplan.loop.simulation.simulate` tracks it with its defaults (2 ms control, the motors'
ratings) for two laps, with ``engine="mujoco"`` (both wheel cylinders on a floor, MuJoCo's
default contact ``FloorContact()``) and on the Pinocchio plant. The errors are the rollout's
``extra``: ``cross_track_max_m``, ``cross_track_rmse_m`` and ``heading_rmse_rad`` over the last
lap, ``cross_track_max_run_m`` over the whole run (the start included); the contact's largest
contact-point speed ``max_slip_speed_m_s``; the loop's wall time ``Rollout.sim_wall_s`` (the
compile excluded).

    python benchmarks/mujoco_differential.py [--quick] [--output FILE]

About 6 minutes on a loaded 2-core machine; ``--quick`` runs one lap on MuJoCo alone.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time
import warnings
from pathlib import Path

import mujoco
import numpy as np

import shapeplan
from shapeplan.planning.trajectories.curves import FigureEight
from machine import emit, machine_facts  # benchmarks/machine.py (the script's folder is on sys.path)

FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "fixtures"
#: The robots: label, what ``shapeplan.load`` takes. The wild fixtures as they come: Drake's world link and
#: floating joint with sphere wheels; a ROS 2 base_footprint with a massless IMU frame; legs locked by the
#: sidecar and wheels whose collision meshes are not there (MuJoCo rolls the model's cylinders); ROS 2's
#: <ros2_control> motors, rated by their effort interfaces.
ROBOTS = [("wheeled_pendulum_gazebo (fixture)", str(FIXTURES / "published" / "wheeled_pendulum_gazebo.urdf")),
          ("segway", "segway"),
          ("drake_floating_two_wheeler (fixture)", str(FIXTURES / "wild" / "drake_floating_two_wheeler.urdf")),
          ("ros2_balancer_footprint (fixture)", str(FIXTURES / "wild" / "ros2_balancer_footprint.urdf")),
          ("wheel_legged_mesh (fixture, legs locked)", str(FIXTURES / "wild" / "wheel_legged_mesh.urdf")),
          ("ros2_control_balancer (fixture)", str(FIXTURES / "wild" / "ros2_control_balancer.urdf"))]
#: The figure-8's tightest turn [m] and peak speed [m/s].
RADIUS, SPEED = 1.0, 0.5
#: The issue's target on MuJoCo: cross-track max [m].
TARGET_M = 0.005


def figure8() -> tuple[FigureEight, float, float]:
    """The figure-8, and its tightest radius of curvature [m] and peak speed [m/s] measured on 200 001 samples."""
    path = FigureEight.with_turns(radius=RADIUS, speed=SPEED)
    d = path.derivatives(np.linspace(0.0, path.duration, 200_001), 2)
    speed = np.linalg.norm(d[1], axis=1)
    radius = 1.0 / float((np.abs(d[1][:, 0] * d[2][:, 1] - d[1][:, 1] * d[2][:, 0]) / speed**3).max())
    return path, radius, float(speed.max())


def mm(value) -> str:
    return "—" if value is None else f"{1e3 * value:.2g} mm" if value < 1e-3 else f"{1e3 * value:.3g} mm"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="one lap, on MuJoCo alone")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the report to FILE (markdown)")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    laps = 1 if args.quick else 2
    engines = ("mujoco",) if args.quick else ("mujoco", "pinocchio")
    path, radius, peak = figure8()
    start = time.perf_counter()
    rows, ok = [], True
    for label, target in ROBOTS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # what the loader and the scene read as meant: said in the fixtures
            system = shapeplan.load(target)
            plan = shapeplan.plan(system, path, motion="figure-8, 1 m turns, 0.5 m/s")
        for engine in engines:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r = shapeplan.simulate(system, plan, duration=laps * plan.duration, engine=engine)
            x = r.extra
            ok &= r.balanced and (engine != "mujoco" or x["cross_track_max_run_m"] <= TARGET_M)
            slip = "—" if engine != "mujoco" else f"{1e3 * x['max_slip_speed_m_s']:.3g} mm/s"
            rows.append(f"| {label} | {'MuJoCo' if engine == 'mujoco' else 'Pinocchio plant'} | "
                        f"{'yes' if r.balanced else 'no: ' + r.message} | {mm(x['cross_track_max_m'])} | "
                        f"{mm(x['cross_track_max_run_m'])} | {mm(x['cross_track_rmse_m'])} | "
                        f"{math.degrees(x['heading_rmse_rad']):.2g}° | {r.max_torque:.3g} N m | {slip} | "
                        f"{r.sim_wall_s:.1f} s |")
    wall = time.perf_counter() - start
    argv_text = shlex.join(argv if argv is not None else sys.argv[1:])
    lines = [
        "<!-- Generated by benchmarks/mujoco_differential.py; do not edit by hand. -->",
        "",
        f"`python benchmarks/mujoco_differential.py {argv_text}`".replace(" `", "`") + f" — mujoco "
        f"{mujoco.__version__}, {machine_facts()}; 1-minute load average {load:.2f} at the start; {wall:.0f} s.",
        "",
        f"The figure-8 `FigureEight.with_turns(radius={RADIUS:g}, speed={SPEED:g})` (ax={path.ax:.4g}, ay={path.ay:.4g}, "
        f"wx={path.wx:.6g} rad/s, lap {path.duration:.4g} s): peak speed {peak:.4g} m/s, tightest turn {radius:.4g} m. "
        "`simulate` "
        f"with its defaults (2 ms control, the motors' ratings), {laps} lap{'s' if laps > 1 else ''}; MuJoCo's "
        "default contact `FloorContact()` (friction 1, torsional 0.005 m, rolling 1e-4 m, `solref` 4 ms, "
        "`impratio` 10, 1 ms steps). Last lap: the rollout's `cross_track_max_m`, `cross_track_rmse_m`, "
        "`heading_rmse_rad`; whole run: `cross_track_max_run_m`.",
        "",
        "| robot | plant | balanced | cross-track max, last lap | cross-track max, run | cross-track RMS | "
        "heading RMS | peak wheel torque | largest contact-point speed | loop wall time |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"Target on MuJoCo (issue 18 §3): balanced, cross-track max ≤ {1e3 * TARGET_M:g} mm over the whole run: "
        f"{'met' if ok else 'NOT met'}.",
    ]
    emit(lines, args.output)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
