"""How fast the ballbot plans, against the issue's targets and a naive dynamics loop.

Three measurements, all in one process, medians over ``--repeats`` runs after a warm-up:

1. per paper motion and method (exact; paper with tied maps), at dt = 0.01 s: the plan's own
   ``plan_time_s`` and the wall time of the whole ``plan()`` call (which adds input
   validation and the initial-state check). Targets: exact <= 50 ms, paper <= 20 ms,
   judged on the wall time;
2. the same against a baseline: a plain Python loop calling ``pin.rnea`` once per sample of
   the plan's own grid (the cost of evaluating the dynamics once, naively);
3. scaling when the horizon doubles: circle 20 s vs 40 s (one vs two revolutions), line
   10 s vs 20 s with twice the distance, figure-8 40 s vs 80 s. Target: wall time
   ratio time(2T) / time(T) <= 2.2 (linear in the horizon).

    python benchmarks/plan_speed.py [--repeats N] [--dt S]

The library is measured as it is; a MISS is a finding, not a failure of this script.
"""

from __future__ import annotations

import argparse
import builtins
import statistics
import sys
import time
import warnings
from pathlib import Path

import pinocchio as pin

import shapeplan
from shapeplan.planner import InitialStateWarning, plan
from shapeplan.trajectories import Circle, FigureEight, Nonic, paper_motion
from machine import machine_facts  # benchmarks/machine.py (the script's folder is on sys.path)

ROBOT = "ballbot"
MOTIONS = ("line", "circle", "figure8", "join-circle-leave")
METHODS = ("exact", "paper")

#: Targets from the issue: wall time per plan [s] and the doubling ratio.
TARGET_S = {"exact": 0.050, "paper": 0.020}
TARGET_RATIO = 2.2

#: Horizon doubling: (name, trajectory over T, trajectory over 2T).
DOUBLINGS = (
    ("circle 20 s -> 40 s", Circle(duration=20.0), Circle(duration=40.0)),
    ("line 10 s -> 20 s, 2x distance", Nonic((0.0, 0.0), (2.0, 2.0), 10.0), Nonic((0.0, 0.0), (4.0, 4.0), 20.0)),
    ("figure-8 40 s -> 80 s", FigureEight(duration=40.0), FigureEight(duration=80.0)),
)


def timed_plan(system, trajectory, method: str, dt: float, motion: str):
    """One plan and the wall time of the ``plan()`` call [s]."""
    # Circle and figure-8 start moving; the warning says so and costs nothing to ignore here.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        start = time.perf_counter()
        p = plan(system, trajectory, method, dt=dt, motion=motion)
        wall = time.perf_counter() - start
    return p, wall


def measure(system, trajectory, method: str, dt: float, repeats: int, motion: str):
    """Last plan, median ``plan_time_s`` [s], median and minimum wall time [s]."""
    runs = [timed_plan(system, trajectory, method, dt, motion) for _ in range(repeats)]
    walls = [w for _, w in runs]
    return runs[-1][0], statistics.median(p.plan_time_s for p, _ in runs), statistics.median(walls), min(walls)


def naive_rnea_loop(system, p, repeats: int) -> float:
    """Median time [s] of a Python loop calling ``pin.rnea`` once per sample of the plan's grid."""
    model = system.model
    data = model.createData()
    Q = system.to_configuration(p.q)
    V = p.dq @ system.P.T  # velocities and accelerations in Pinocchio's joint space
    A = p.ddq @ system.P.T
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for i in range(Q.shape[0]):
            pin.rnea(model, data, Q[i], V[i], A[i])
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per measurement for the median (default 5)")
    parser.add_argument("--dt", type=float, default=0.01, help="output sample period [s] (default 0.01)")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the tables to FILE (markdown)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    lines: list[str] = []

    def print(text: str = "") -> None:  # noqa: A001 - the tables go to stdout and, with --output, to a file
        builtins.print(text, flush=True)
        lines.append(text)

    system = shapeplan.load(ROBOT)
    for method in METHODS:  # warm-up: property check, linearisation and first-call costs
        timed_plan(system, paper_motion("line"), method, args.dt, "line")

    command = " ".join(["python", "benchmarks/plan_speed.py", *(argv if argv is not None else sys.argv[1:])])
    print(f"`{command}` — {machine_facts()}.")
    print()
    print(f"Ballbot, dt = {args.dt:g} s, medians of {args.repeats} runs after a warm-up (minimum in brackets); "
          "targets judged on the median wall time of plan(). plan / naive = plan_time_s over the time of one "
          "Python-loop pin.rnea per sample of the same grid.")
    print()
    print("| motion | method | samples | plan_time_s [ms] | wall (min) [ms] | target [ms] | | naive rnea loop [ms] "
          "| plan / naive |")
    print("|---|---|---|---|---|---|---|---|---|")
    for motion in MOTIONS:
        for method in METHODS:
            p, plan_s, wall_s, best_s = measure(system, paper_motion(motion), method, args.dt, args.repeats, motion)
            naive_s = naive_rnea_loop(system, p, args.repeats)
            target = TARGET_S[method]
            print(f"| {motion} | {method} | {p.t.size} | {1e3 * plan_s:.1f} | {1e3 * wall_s:.1f} ({1e3 * best_s:.1f}) "
                  f"| <= {1e3 * target:.0f} | {verdict(wall_s <= target)} | {1e3 * naive_s:.1f} | {plan_s / naive_s:.1f} |")
    print()
    print("Horizon doubling: wall time ratio time(2T) / time(T), target <= "
          f"{TARGET_RATIO:g}; samples ratio for reference (exact adds fixed pre-/post-actuation).")
    print()
    print("| horizon | method | wall T [ms] | wall 2T [ms] | samples 2T / T | time 2T / T | |")
    print("|---|---|---|---|---|---|---|")
    for name, short, long in DOUBLINGS:
        for method in METHODS:
            p1, _, w1, _ = measure(system, short, method, args.dt, args.repeats, name)
            p2, _, w2, _ = measure(system, long, method, args.dt, args.repeats, name)
            ratio = w2 / w1
            print(f"| {name} | {method} | {1e3 * w1:.1f} | {1e3 * w2:.1f} | {p2.t.size / p1.t.size:.2f} "
                  f"| {ratio:.2f} | {verdict(ratio <= TARGET_RATIO)} |")
    if args.output is not None:
        args.output.write_text("<!-- Generated by benchmarks/plan_speed.py; do not edit by hand. -->\n\n"
                               + "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
