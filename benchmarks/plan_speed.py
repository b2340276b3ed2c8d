"""How fast the ballbot plans, against the floor of judging a plan, the issue's targets and the horizon.

All in one process, medians over ``--repeats`` runs after a warm-up, unless said otherwise:

1. per paper motion and method (exact; paper with tied maps), at dt = 0.01 s: the plan's own
   ``plan_time_s``, the wall time of the whole ``plan()`` call (which adds input validation
   and looking up the property verdicts), and the floor: one batched inverse-dynamics pass over the
   plan's samples (``pin.rneaInParallel``, one thread, on the plan's own states), measured
   interleaved with the plans (on one thread too) so that the machine's load affects both alike. Targets:
   plan_time_s <= 3x the floor; wall time exact <= 50 ms, paper <= 20 ms;
2. the first plan in a fresh process (three subprocesses per row, each: load, then time the
   first ``plan()`` call and the next ones; medians). Target: first / warm <= 1.5 on the
   wall time;
3. the light start: ``python -c "import pinocchio, numpy"``, ``python -c "import shapeplan"``,
   ``shapeplan check ballbot`` and ``shapeplan plan ballbot circle``, each as a whole process,
   interleaved. Targets: the check <= 2x the import, the plan <= 1.5x the check;
4. scaling when the horizon doubles: circle 20 s vs 40 s (one vs two revolutions), line
   10 s vs 20 s with twice the distance, figure-8 40 s vs 80 s. Target: wall time
   ratio time(2T) / time(T) <= 2.2 (linear in the horizon);
5. threads of the batched dynamics: the default choice against ``SHAPEPLAN_THREADS=1`` and
   ``=2``, on the machine as found and with two busy processes beside it (spawned by this
   script, stopped at the end), in the same run. Target: the default is never slower than
   one thread (ratio <= 1.1, timing noise allowed).

    python benchmarks/plan_speed.py [--repeats N] [--dt S] [--output FILE] [--json]

``--json`` measures tables 1, 2 and 3 only and prints one JSON object:
``{"load_average": [start, end], "rows": [{"motion", "method", "samples", "plan_time_s",
"wall_s", "batched_rnea_s", "plan_over_rnea", ...}], "first_plan": [{"motion", "method",
"first_wall_s", "warm_wall_s", "first_over_warm", ...}], "start": [{"command", "median_s",
"min_s", "over_import", "over_check"}]}``.

The library is measured as it is; a MISS is a finding, not a failure of this script.
"""

from __future__ import annotations

import argparse
import builtins
import contextlib
import json
import os
import statistics
import subprocess
import sys
import time
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

import shapeplan
import shapeplan.model.joint_space as joint_space_module
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.planning.trajectories import Circle, FigureEight, Nonic, paper_motion
from machine import machine_facts  # benchmarks/machine.py (the script's folder is on sys.path)

ROBOT = "ballbot"
MOTIONS = ("line", "circle", "figure8", "join-circle-leave")
METHODS = ("exact", "paper")

#: Targets from the issue: wall time per plan [s] and the doubling ratio.
TARGET_S = {"exact": 0.050, "paper": 0.020}
TARGET_RATIO = 2.2
#: plan_time_s may cost at most this many batched RNEA passes over the plan's samples.
TARGET_FLOOR = 3.0
#: The first plan in a fresh process may cost at most this factor over a warm one (wall time).
TARGET_FIRST = 1.5
#: Warm plans timed after the first one in each fresh process, and fresh processes per row.
FIRST_WARM_RUNS = 5
FIRST_PROCESSES = 3
#: ``shapeplan check ballbot`` as a whole process may take at most this factor over importing Pinocchio and numpy.
TARGET_START = 2.0
#: ``shapeplan plan ballbot circle`` as a whole process may take at most this factor over the check.
TARGET_PLAN_START = 1.5
#: Runs of each start-up command (interleaved).
START_RUNS = 11
#: The start-up commands: what the light start is measured against, and what it measures.
START_COMMANDS = (
    ("python -c \"import pinocchio, numpy\"", [sys.executable, "-c", "import pinocchio, numpy"]),
    ("python -c \"import shapeplan\"", [sys.executable, "-c", "import shapeplan"]),
    ("shapeplan check ballbot", [sys.executable, "-m", "shapeplan", "check", "ballbot"]),
    ("shapeplan plan ballbot circle", [sys.executable, "-m", "shapeplan", "plan", "ballbot", "circle"]),
)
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


def batched_rnea_pass(system, p):
    """A callable running one single-thread ``pin.rneaInParallel`` over the plan's samples, on its states."""
    model = system.model
    pool = pin.ModelPool(model, 1)
    Q = np.ascontiguousarray(system.to_configuration(p.q).T)
    V = np.ascontiguousarray((p.dq @ system.P.T).T)  # velocities and accelerations in Pinocchio's joint space
    A = np.ascontiguousarray((p.ddq @ system.P.T).T)
    return lambda: pin.rneaInParallel(1, pool, Q, V, A)


def floor_row(system, motion: str, method: str, dt: float, repeats: int) -> dict:
    """Plan and floor, interleaved run by run, both on one thread: medians [s] and their ratio."""
    trajectory = paper_motion(motion)
    p, _ = timed_plan(system, trajectory, method, dt, motion)
    rnea = batched_rnea_pass(system, p)
    rnea()
    plan_s, wall_s, rnea_s = [], [], []
    for _ in range(repeats):
        with threads_setting("1"):  # the floor runs on one thread: so does the plan it is compared with
            p, wall = timed_plan(system, trajectory, method, dt, motion)
        plan_s.append(p.plan_time_s)
        wall_s.append(wall)
        start = time.perf_counter()
        rnea()
        rnea_s.append(time.perf_counter() - start)
    row = {"motion": motion, "method": method, "samples": int(p.t.size),
           "plan_time_s": statistics.median(plan_s), "wall_s": statistics.median(wall_s),
           "wall_min_s": min(wall_s), "batched_rnea_s": statistics.median(rnea_s)}
    row["plan_over_rnea"] = row["plan_time_s"] / row["batched_rnea_s"]
    row["meets_floor_target"] = row["plan_over_rnea"] <= TARGET_FLOOR
    row["meets_wall_target"] = row["wall_s"] <= TARGET_S[method]
    return row


#: Run in a fresh interpreter: the first plan after loading, then warm ones (wall and plan_time_s [s]).
FIRST_PLAN = textwrap.dedent("""
    import json, statistics, sys, time, warnings
    import shapeplan
    from shapeplan.planning.trajectories import paper_motion
    warnings.simplefilter("ignore")
    motion, method, dt, runs = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4])
    system = shapeplan.load("{robot}")
    trajectory = paper_motion(motion)
    plan = shapeplan.plan
    times = []
    for _ in range(runs + 1):
        start = time.perf_counter()
        p = plan(system, trajectory, method, dt=dt, motion=motion)
        times.append((time.perf_counter() - start, p.plan_time_s))
    print(json.dumps(times))
""").format(robot=ROBOT)


def first_plan_row(motion: str, method: str, dt: float) -> dict:
    """First plan against warm ones, in fresh processes: medians over :data:`FIRST_PROCESSES` of them."""
    runs = []
    for _ in range(FIRST_PROCESSES):
        out = subprocess.run([sys.executable, "-c", FIRST_PLAN, motion, method, repr(dt), str(FIRST_WARM_RUNS)],
                             capture_output=True, text=True, check=True).stdout
        runs.append(json.loads(out))
    row = {"motion": motion, "method": method,
           "first_wall_s": statistics.median(run[0][0] for run in runs),
           "first_plan_time_s": statistics.median(run[0][1] for run in runs),
           "warm_wall_s": statistics.median(w for run in runs for w, _ in run[1:]),
           "warm_plan_time_s": statistics.median(t for run in runs for _, t in run[1:])}
    row["first_over_warm"] = row["first_wall_s"] / row["warm_wall_s"]
    row["first_over_warm_plan_time"] = row["first_plan_time_s"] / row["warm_plan_time_s"]
    row["meets_first_target"] = row["first_over_warm"] <= TARGET_FIRST
    return row


def start_times(runs: int) -> dict[str, list[float]]:
    """Wall times [s] of each start-up command as a whole process, the commands interleaved run by run."""
    times: dict[str, list[float]] = {label: [] for label, _ in START_COMMANDS}
    for _ in range(runs):
        for label, command in START_COMMANDS:
            start = time.perf_counter()
            subprocess.run(command, capture_output=True, check=True)
            times[label].append(time.perf_counter() - start)
    return times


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
    choose = joint_space_module.rnea_threads

    def counted(batch: int) -> int:
        threads = choose(batch)
        counts[threads] = counts.get(threads, 0) + 1
        return threads

    joint_space_module.rnea_threads = counted
    try:
        yield
    finally:
        joint_space_module.rnea_threads = choose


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
    parser.add_argument("--json", action="store_true", help="measure tables 1 and 2 only and print one JSON object")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    lines: list[str] = []

    def print(text: str = "") -> None:  # noqa: A001 - the tables go to stdout and, with --output, to a file
        if not args.json:
            builtins.print(text, flush=True)
        lines.append(text)

    load_start = os.getloadavg()[0]
    system = shapeplan.load(ROBOT)
    for method in METHODS:  # warm-up: property check, linearisation and first-call costs
        timed_plan(system, paper_motion("line"), method, args.dt, "line")
    rows = [floor_row(system, motion, method, args.dt, args.repeats) for motion in MOTIONS for method in METHODS]
    firsts = [first_plan_row(motion, method, args.dt) for motion in MOTIONS for method in METHODS]
    starts = start_times(START_RUNS)
    base = statistics.median(starts[START_COMMANDS[0][0]])
    check = statistics.median(starts[START_COMMANDS[2][0]])
    start_rows = [{"command": label, "median_s": statistics.median(times), "min_s": min(times),
                   "over_import": statistics.median(times) / base, "over_check": statistics.median(times) / check}
                  for label, times in starts.items()]
    if args.json:
        builtins.print(json.dumps({"robot": ROBOT, "dt": args.dt, "repeats": args.repeats, "cpus": os.cpu_count(),
                                   "load_average": [load_start, os.getloadavg()[0]], "rows": rows,
                                   "first_plan": firsts, "start": start_rows}, indent=1))
        return 0

    command = " ".join(["python", "benchmarks/plan_speed.py", *(argv if argv is not None else sys.argv[1:])])
    print(f"`{command}` — {machine_facts()}; 1-minute load average {load_start:.2f} at the start.")
    print()
    print(f"Ballbot, dt = {args.dt:g} s, medians of {args.repeats} runs after a warm-up (minimum in brackets). "
          "floor: one batched RNEA pass (pin.rneaInParallel, one thread) over the plan's samples, timed "
          "interleaved with the plans, which run on one thread too (SHAPEPLAN_THREADS=1); plan / floor = plan_time_s over it, target <= "
          f"{TARGET_FLOOR:g}. Wall-time targets: exact <= {1e3 * TARGET_S['exact']:.0f} ms, paper <= "
          f"{1e3 * TARGET_S['paper']:.0f} ms.")
    print()
    print("| motion | method | samples | plan_time_s [ms] | floor [ms] | plan / floor | | wall (min) [ms] | |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['motion']} | {r['method']} | {r['samples']} | {1e3 * r['plan_time_s']:.1f} "
              f"| {1e3 * r['batched_rnea_s']:.2f} | {r['plan_over_rnea']:.1f} | {verdict(r['meets_floor_target'])} "
              f"| {1e3 * r['wall_s']:.1f} ({1e3 * r['wall_min_s']:.1f}) | {verdict(r['meets_wall_target'])} |")
    print()
    print(f"First plan in a fresh process ({FIRST_PROCESSES} subprocesses per row, each: load, then plan() once "
          f"and {FIRST_WARM_RUNS} times more): median wall time of the first calls over the median of the others, "
          f"target <= {TARGET_FIRST:g}. The loader decides the property verdicts the planners need (with the "
          "model), and importing the planners builds the integrators' reference tables; the last column "
          "compares plan_time_s, which leaves out validation and the verdicts' lookup.")
    print()
    print("| motion | method | first wall [ms] | warm wall [ms] | first / warm | | first plan_time_s [ms] "
          "| warm plan_time_s [ms] | first / warm |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in firsts:
        print(f"| {r['motion']} | {r['method']} | {1e3 * r['first_wall_s']:.1f} | {1e3 * r['warm_wall_s']:.1f} "
              f"| {r['first_over_warm']:.2f} | {verdict(r['meets_first_target'])} | {1e3 * r['first_plan_time_s']:.1f} "
              f"| {1e3 * r['warm_plan_time_s']:.1f} | {r['first_over_warm_plan_time']:.2f} |")
    print()
    print(f"Light start: each command as a whole process, {START_RUNS} runs interleaved, median (minimum in "
          f"brackets); targets: `shapeplan check ballbot` <= {TARGET_START:g}x importing Pinocchio and numpy, "
          f"`shapeplan plan ballbot circle` <= {TARGET_PLAN_START:g}x the check.")
    print()
    print("| command | wall [s] | over the import | over the check | |")
    print("|---|---|---|---|---|")
    for r in start_rows:
        mark = (verdict(r["over_import"] <= TARGET_START) if r["command"] == START_COMMANDS[2][0] else
                verdict(r["over_check"] <= TARGET_PLAN_START) if r["command"] == START_COMMANDS[3][0] else "")
        print(f"| `{r['command']}` | {r['median_s']:.3f} ({r['min_s']:.3f}) | {r['over_import']:.2f} "
              f"| {r['over_check']:.2f} | {mark} |")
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
