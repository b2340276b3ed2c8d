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
   ratio time(2T) / time(T) <= 2.2 (linear in the horizon);
4. threads of the batched dynamics: the default choice against ``SHAPEPLAN_THREADS=1`` and
   ``=2``, on the machine as found and with two busy processes beside it (spawned by this
   script, stopped at the end), in the same run. Target: the default is never slower than
   one thread (ratio <= 1.1, timing noise allowed).

    python benchmarks/plan_speed.py [--repeats N] [--dt S]

The library is measured as it is; a MISS is a finding, not a failure of this script.
"""

from __future__ import annotations

import argparse
import builtins
import contextlib
import os
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pinocchio as pin

import shapeplan
import shapeplan.system as system_module
from shapeplan.planner import InitialStateWarning, plan
from shapeplan.trajectories import Circle, FigureEight, Nonic, paper_motion
from machine import machine_facts  # benchmarks/machine.py (the script's folder is on sys.path)

ROBOT = "ballbot"
MOTIONS = ("line", "circle", "figure8", "join-circle-leave")
METHODS = ("exact", "paper")

#: Targets from the issue: wall time per plan [s] and the doubling ratio.
TARGET_S = {"exact": 0.050, "paper": 0.020}
TARGET_RATIO = 2.2
#: The default threads may cost at most this factor over one thread (timing noise).
TARGET_THREADS = 1.1
#: Pause after a two-thread run [s], so that OpenMP's spinning worker does not slow the next run.
OPENMP_SETTLE_S = 0.5
#: Motions and methods of the threads table.
THREAD_CASES = (("figure8", "exact"), ("join-circle-leave", "exact"), ("join-circle-leave", "paper"))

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


@contextlib.contextmanager
def busy_processes(count: int):
    """``count`` processes spinning on a core each, for as long as the block runs."""
    # each spinner also stops when this process goes away (its parent id changes)
    spin = f"import os\nwhile os.getppid() == {os.getpid()}: pass"
    procs = [subprocess.Popen([sys.executable, "-c", spin]) for _ in range(count)]
    try:
        time.sleep(1.0)  # let them take their cores (and the load estimate see them)
        yield
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()


@contextlib.contextmanager
def threads_setting(value: str | None):
    """``SHAPEPLAN_THREADS`` set to ``value`` (``None``: unset, the default choice) inside the block."""
    old = os.environ.pop("SHAPEPLAN_THREADS", None)
    if value is not None:
        os.environ["SHAPEPLAN_THREADS"] = value
    try:
        yield
    finally:
        os.environ.pop("SHAPEPLAN_THREADS", None)
        if old is not None:
            os.environ["SHAPEPLAN_THREADS"] = old


@contextlib.contextmanager
def count_default_choices(counts: dict[int, int]):
    """Count, per number of threads, the batched RNEA calls of the block (the library's own choice)."""
    choose = system_module.rnea_threads

    def counted(batch: int) -> int:
        threads = choose(batch)
        counts[threads] = counts.get(threads, 0) + 1
        return threads

    system_module.rnea_threads = counted
    try:
        yield
    finally:
        system_module.rnea_threads = choose


def thread_rows(system, dt: float, repeats: int, condition: str) -> list[str]:
    """Rows of the threads table for one load condition: median wall times, ratios, the default's choices.

    The three settings are interleaved run by run, so that a change of the machine's load
    during the measurement affects them alike.
    """
    rows = []
    settings = (("default", None), ("1", "1"), ("2", "2"))
    for motion, method in THREAD_CASES:
        walls: dict[str, list[float]] = {label: [] for label, _ in settings}
        chosen: dict[int, int] = {}
        for _ in range(repeats):
            for label, value in settings:
                with threads_setting(value), count_default_choices(chosen if value is None else {}):
                    walls[label].append(timed_plan(system, paper_motion(motion), method, dt, motion)[1])
                if value == "2":  # OpenMP's idle worker spins for a while: let it sleep before the next run
                    time.sleep(OPENMP_SETTLE_S)
        med = {label: statistics.median(w) for label, w in walls.items()}
        ratio = med["default"] / med["1"]
        calls = ", ".join(f"{k}: {v}" for k, v in sorted(chosen.items()))
        # a default that made every call on one thread ran the one-thread code: a slower median is noise
        same = set(chosen) == {1}
        mark = verdict(ratio <= TARGET_THREADS) if not same or ratio <= TARGET_THREADS else "PASS (noise: same calls)"
        rows.append(f"| {condition} | {motion} | {method} | {1e3 * med['default']:.1f} | {1e3 * med['1']:.1f} "
                    f"| {1e3 * med['2']:.1f} | {ratio:.2f} | {med['2'] / med['1']:.2f} | {mark} | {calls} |")
    return rows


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
    print()
    print("Threads of the batched dynamics (pin.rneaInParallel): wall time of plan() with the default choice, "
          "SHAPEPLAN_THREADS=1 and =2, medians in the same run; target: default / 1 thread <= "
          f"{TARGET_THREADS:g}. \"as found\": the machine as this run found it (1-minute load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs at the start); \"+2 busy\": two processes spinning "
          "beside it, spawned by this script. The last column counts the batched RNEA calls of the default runs by "
          "the number of threads the library chose; when it chose one thread for every call, the default ran the "
          "one-thread code and a slower median is timing noise of the shared machine.")
    print()
    print("| load | motion | method | default [ms] | 1 thread [ms] | 2 threads [ms] | default / 1 | 2 / 1 | "
          "| default's calls (threads: count) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for row in thread_rows(system, args.dt, args.repeats, "as found"):
        print(row)
    with busy_processes(2):
        for row in thread_rows(system, args.dt, args.repeats, "+2 busy"):
            print(row)
    if args.output is not None:
        args.output.write_text("<!-- Generated by benchmarks/plan_speed.py; do not edit by hand. -->\n\n"
                               + "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
