"""The seed's Fig. 11: the ballbot tracks the circle starting from rest, nominal and with model error.

The paper's circle (radius 2 m, 20 s per lap; METHOD.md §5) is planned on the nominal
model (exact method), then tracked in closed loop (METHOD.md §6: balancing controller on
the planned shape plus the tracking loop's compensation) starting at rest, upright, on the
circle's first point, i.e. with the wrong initial velocity. The output must converge to the
circle (Fig. 11). Two runs of 3 laps each: the nominal plant, and a plant whose masses,
inertias and COM offsets are all 20 % larger than the controllers believe.

    python benchmarks/fig11.py [--mismatch 0.2] [--laps 3] [--figures DIR]

Prints, for both runs: balanced, the time after which the output error stays below 1 cm
(``Rollout.settle_time_s``), the largest error over the last lap (``tail_max_error_m``), RMSE,
peak lean and peak torque. Writes DIR/ballbot_circle_from_rest.png and
DIR/ballbot_circle_from_rest_mismatch.png (default DIR: docs/figures) with
``shapeplan.plots.plot_rollout``. Exit code 0 when both runs stay balanced, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import platform
import shlex
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

import shapeplan
from shapeplan.control import design_controllers
from shapeplan.planner import InitialStateWarning, plan
from shapeplan.simulation import simulate
from shapeplan.trajectories import paper_motion

ROBOT = "ballbot"
MOTION = "circle"
FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"


def machine_facts() -> str:
    cpus = os.cpu_count()
    return f"Python {platform.python_version()}, pinocchio {pin.__version__}, numpy {np.__version__}, {cpus} CPUs"


def row(label: str, r, wall_s: float) -> str:
    settle = "never" if r.settle_time_s is None else f"{r.settle_time_s:.2f}"
    return (f"| {label} | {'yes' if r.balanced else 'NO: ' + r.message} | {settle} | {r.tail_max_error_m:.2g} "
            f"| {r.rmse_m:.2g} | {r.max_error_m:.2g} | {np.degrees(r.max_shape_rad):.3g} | {r.max_torque:.3g} "
            f"| {wall_s:.1f} |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mismatch", type=float, default=0.2, help="relative model error of the second run (default 0.2)")
    parser.add_argument("--laps", type=int, default=3, help="laps of the circle to simulate (default 3)")
    parser.add_argument("--figures", type=Path, default=FIGURES, metavar="DIR",
                        help="folder for the two PNG figures (default docs/figures)")
    args = parser.parse_args(argv)
    if args.laps < 1:
        parser.error("--laps must be at least 1")
    if not (np.isfinite(args.mismatch) and args.mismatch > -1):
        parser.error("--mismatch must be a number above -1")

    system = shapeplan.load(ROBOT)
    controllers = design_controllers(system)
    with warnings.catch_warnings():
        # the circle starts moving; starting from rest is the point of this figure
        warnings.simplefilter("ignore", InitialStateWarning)
        p = plan(system, paper_motion(MOTION), motion=MOTION)
    runs = {}
    for label, mismatch in (("nominal", 0.0), (f"mismatch {args.mismatch:+g}", args.mismatch)):
        start = time.perf_counter()
        r = simulate(system, p, start="rest", duration=args.laps * p.duration, mismatch=mismatch,
                     controllers=controllers)
        runs[label] = (r, time.perf_counter() - start)

    command = shlex.join(["python", "benchmarks/fig11.py", *(argv if argv is not None else sys.argv[1:])])
    lines = [
        f"`{command}` — {machine_facts()}.",
        "",
        f"Ballbot, paper circle (radius 2 m, {p.duration:g} s per lap), exact plan, closed loop from rest, "
        f"{args.laps} laps ({args.laps * p.duration:g} s), RK4 at 2 ms.",
        "",
        "| run | balanced | below 1 cm after [s] | final error, last lap [m] | RMSE [m] | max error [m] "
        "| peak lean [deg] | peak torque | wall [s] |",
        "|---|---|---|---|---|---|---|---|---|",
        *(row(label, r, wall) for label, (r, wall) in runs.items()),
    ]
    print("\n".join(lines))

    import matplotlib

    if not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")  # this script only writes files; respect a backend the user chose
    import matplotlib.pyplot as plt

    from shapeplan.plots import plot_rollout, save_figure

    names = ("ballbot_circle_from_rest.png", "ballbot_circle_from_rest_mismatch.png")
    for (label, (r, _)), name in zip(runs.items(), names):
        fig = plot_rollout(r, system)
        fig.suptitle(f"{fig.get_suptitle()} ({label} plant)")  # the two figures differ only in the plant
        path = save_figure(fig, args.figures / name)
        plt.close(fig)
        print(f"wrote {path}", file=sys.stderr)
    return 0 if all(r.balanced for r, _ in runs.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
