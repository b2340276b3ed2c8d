"""Monte Carlo robustness of the closed loop: every bundled robot on every paper motion.

A thin caller of :mod:`shapeplan.loop.robustness` (``shapeplan robustness`` on the command line),
which defines the trials: each plans the motion on the nominal model (exact method), then
simulates it on a plant that differs from what the controllers believe, with model error
(independent relative errors uniform in [-0.2, 0.2] on masses, rotational inertias and COM
offsets), sensor noise (standard deviation uniform in [0, 1e-3] rad or m) and one push
(uniform in [0.02, 0.05] m/s x total mass, horizontal, at least 5 s before the judged window).
A trial succeeds when the robot stays balanced and ``tail_max_error_m`` < 0.02 m. Target:
>= 95 % of all trials.

Before the Monte Carlo, a calibration sweep pushes each nominal robot on the circle with
growing impulses to show what it survives, so the range above reads as "a real disturbance,
well inside what a healthy controller rejects".

    python benchmarks/robustness.py [--trials N] [--seed S] [--workers W] [--lines DIR] [--output FILE]

``--trials`` counts trials per robot and motion: each robot's study has N x (number of motions)
trials, trial i running motion i mod the number of motions, drawn from its own seed
(``shapeplan.loop.robustness.draw``), so results do not depend on ``--workers`` and the first trials
are the same for any larger N. ``--lines DIR`` keeps each robot's JSON lines in
``DIR/<robot>.jsonl`` (``--resume`` continues them). Exit code 0 when the target is met, 1 when
it is missed. The library is measured as it is.

A two-wheeler that steers (``segway``) drives in the plane and is judged on its cross-track error
as well: its study is ``benchmarks/robustness_two_wheeler.py``, not a row here.
"""

from __future__ import annotations

import argparse
import multiprocessing
import shlex
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import shapeplan
from shapeplan.loop.robustness import (
    LAPS,
    MISMATCH,
    MOTIONS,
    NOISE_MAX,
    PUSH_MAX,
    PUSH_MIN_FRACTION,
    PUSH_RECOVERY_S,
    SUCCESS_ERROR_M,
    Study,
    is_two_wheeler,
    loaded,
    nominal,
    nominal_plan,
    push_window,
    run_length,
    run_study,
    usable_cores,
)
from shapeplan.loop.simulation import SETTLE_TOLERANCE, Push, simulate
from machine import emit, machine_facts  # benchmarks/machine.py (the script's folder is on sys.path)

#: Fraction of all trials that must succeed.
TARGET = 0.95

#: Calibration: impulses per kilogram [m/s], push time [s] and run length [s] on the circle.
CALIBRATION_PER_KG = (0.05, 0.1, 0.2, 0.4)
CALIBRATION_PUSH_S = 5.0
CALIBRATION_DURATION_S = 15.0


def run_calibration(task: tuple[str, float]) -> dict:
    """Push the nominal robot on the circle at CALIBRATION_PUSH_S with ``per_kg`` x total mass, along +x."""
    name, per_kg = task
    robot = nominal(name)
    impulse = (per_kg * robot.mass,) + (0.0,) * (len(robot.system.output_axes) - 1)
    r = simulate(robot.system, nominal_plan(name, "circle"), duration=CALIBRATION_DURATION_S,
                 pushes=[Push(CALIBRATION_PUSH_S, impulse)], controllers=robot.controllers)
    after = r.t >= CALIBRATION_PUSH_S
    above = np.flatnonzero(r.error[after] >= SETTLE_TOLERANCE)
    if not r.balanced or (above.size and above[-1] == after.sum() - 1):
        recovery = None
    else:
        recovery = float(r.t[after][above[-1] + 1] - CALIBRATION_PUSH_S) if above.size else 0.0
    return {"robot": name, "per_kg": per_kg, "impulse": per_kg * robot.mass, "mass": robot.mass,
            "balanced": r.balanced, "lean_deg": float(np.degrees(r.max_shape_rad)), "max_error_m": r.max_error_m,
            "recovery_s": recovery, "message": r.message}


# --- report ---


def fmt(x: float | None) -> str:
    return "—" if x is None else f"{x:.2g}"


def rate(lines: list[dict]) -> str:
    ok = sum(r["success"] for r in lines)
    return f"{ok}/{len(lines)} ({100 * ok / len(lines):.0f} %)" if lines else "—"


def error_cells(lines: list[dict]) -> str:
    errors = [r["tail_max_error_m"] for r in lines if r["balanced"] and r["tail_max_error_m"] is not None]
    if not errors:
        return "— | —"
    return f"{fmt(statistics.median(errors))} | {fmt(max(errors))}"


def falls(lines: list[dict]) -> int:
    return sum(r["balanced"] is False for r in lines)


def calibration_table(rows: list[dict]) -> list[str]:
    lines = [
        "| robot | total mass [kg] | impulse / mass [m/s] | impulse [N s] | balanced | peak lean [deg] "
        "| peak error [m] | back below 1 cm after [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in rows:
        recovered = "—" if c["recovery_s"] is None else f"{c['recovery_s']:.1f}"
        state = "yes" if c["balanced"] else f"NO ({c['message']})"
        lines.append(f"| {c['robot']} | {c['mass']:.3g} | {c['per_kg']:g} | {c['impulse']:.3g} | {state} "
                     f"| {c['lean_deg']:.3g} | {fmt(c['max_error_m'])} | {recovered} |")
    return lines


def results_tables(lines_of: dict[str, list[dict]], motions: list[str]) -> list[str]:
    lines = [
        "| robot | trials | success rate | median final error [m] | max final error [m] | falls | trial wall time, median [s] |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, mine in lines_of.items():
        wall = statistics.median(r["wall_s"] for r in mine)
        lines.append(f"| {name} | {len(mine)} | {rate(mine)} | {error_cells(mine)} | {falls(mine)} | {wall:.2g} |")
    lines += [
        "",
        "Per motion:",
        "",
        "| robot | motion | simulated [s] | push window [s] | trials | success rate "
        "| median final error [m] | max final error [m] | falls |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, mine in lines_of.items():
        for motion in motions:
            cell = [r for r in mine if r["motion"] == motion]
            p = nominal_plan(name, motion)
            lo, hi = push_window(p, run_length(p))
            length = f"{run_length(p):.1f}" + (f" ({LAPS} laps)" if p.periodic else " (whole plan)")
            lines.append(f"| {name} | {motion} | {length} | [{lo:.1f}, {hi:.1f}] | {len(cell)} | {rate(cell)} "
                         f"| {error_cells(cell)} | {falls(cell)} |")
    return lines


def failures(lines_of: dict[str, list[dict]]) -> list[str]:
    failed = [r for mine in lines_of.values() for r in mine if not r["success"]]
    if not failed:
        return ["No trial failed."]
    lines = [
        "| robot | motion | trial | mismatch (mass, inertia, com) | noise | push time [s] | impulse [N s] "
        "| final error [m] | cause |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in failed:
        x = r["inputs"]
        if r["error"]:
            cause = f"no result: {r['error']['message']}"
        elif not r["balanced"]:
            cause = r["message"]
        else:
            cause = f"balanced, but final error {fmt(r['tail_max_error_m'])} m >= {SUCCESS_ERROR_M} m"
        push = "—" if x["push_time_s"] is None else f"{x['push_time_s']:.2f}"
        impulse = "—" if x["impulse"] is None else f"{float(np.linalg.norm(x['impulse'])):.3g}"
        lines.append(f"| {r['robot']} | {r['motion']} | {r['id']} | {', '.join(f'{e:+.3f}' for e in x['mismatch'])} "
                     f"| {x['noise']:.2g} | {push} | {impulse} | {fmt(r['tail_max_error_m'])} | {cause} |")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=4, help="trials per robot and motion (default 4)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every draw (default 0)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--robots", nargs="+", metavar="NAME", help="bundled robots to run (default all)")
    parser.add_argument("--motions", nargs="+", metavar="NAME", choices=MOTIONS, help="paper motions (default all)")
    parser.add_argument("--no-calibration", action="store_true", help="skip the push calibration sweep")
    parser.add_argument("--lines", type=Path, metavar="DIR",
                        help="keep each robot's trial lines in DIR/<robot>.jsonl (default: a temporary folder)")
    parser.add_argument("--resume", action="store_true", help="with --lines: keep the trials already there")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the report to FILE (markdown)")
    args = parser.parse_args(argv)
    if args.trials < 1:
        parser.error("--trials must be at least 1")
    if args.workers < 1:
        parser.error("--workers must be at least 1")
    if args.resume and args.lines is None:
        parser.error("--resume needs --lines DIR")
    steering = [name for name in shapeplan.bundled_robots() if is_two_wheeler(loaded(name))]
    bundled = [name for name in shapeplan.bundled_robots() if name not in steering]
    robots = args.robots or bundled
    if set(robots) & set(steering):
        parser.error(f"{', '.join(sorted(set(robots) & set(steering)))}: a two-wheeler that steers; its study is "
                     "benchmarks/robustness_two_wheeler.py")
    unknown = sorted(set(robots) - set(bundled))
    if unknown:
        parser.error(f"unknown robot(s) {', '.join(unknown)}; bundled: {', '.join(bundled)}")
    motions = args.motions or list(MOTIONS)

    started = time.perf_counter()
    calibration_tasks = [] if args.no_calibration else [(name, k) for name in robots for k in CALIBRATION_PER_KG]
    with multiprocessing.get_context("spawn").Pool(min(args.workers, usable_cores())) as pool:
        calibration = pool.map(run_calibration, calibration_tasks, chunksize=1)
    lines_of = {}
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.lines or Path(scratch)
        for name in robots:
            study = Study(name, trials=args.trials * len(motions), seed=args.seed, motions=tuple(motions))

            def progress(r, done, total, name=name):
                mark = "ok" if r["success"] else f"FAILED: {r['message']}"
                print(f"[{done}/{total}] {name} {r['motion']} #{r['id']}: final error {fmt(r['tail_max_error_m'])} m, "
                      f"{r['wall_s']:.1f} s, {mark}", file=sys.stderr, flush=True)

            lines_of[name] = run_study(study, folder / f"{name}.jsonl", workers=args.workers, resume=args.resume,
                                       force=not args.resume, progress=progress)
    wall = time.perf_counter() - started

    every = [r for mine in lines_of.values() for r in mine]
    share = sum(r["success"] for r in every) / len(every)
    verdict = "PASS" if share >= TARGET else "MISS"
    argv_shown = argv if argv is not None else sys.argv[1:]
    command = shlex.join(["python", "benchmarks/robustness.py", *argv_shown])
    cpu_s = sum(r["wall_s"] for r in every)
    report = [
        "<!-- Generated by benchmarks/robustness.py; do not edit by hand. -->",
        "",
        "# Closed-loop robustness (Monte Carlo)",
        "",
        f"`{command}` — seed {args.seed}, {args.workers} workers — {machine_facts()}.",
        f"Wall time {wall:.0f} s ({cpu_s:.0f} s of trials summed over workers). The same study for one robot: "
        f"`shapeplan robustness ROBOT --trials {args.trials * len(motions)} --seed {args.seed} --out FILE.jsonl`.",
        "",
        "Every trial (`shapeplan.loop.robustness`): the exact plan of the nominal model, tracked by the controllers "
        "designed from the nominal model (`design_controllers`), on a perturbed plant (`simulate`, RK4 at 2 ms), "
        "with",
        "",
        f"- **model error**: independent relative errors uniform in [{-MISMATCH:g}, {MISMATCH:g}] on the masses, "
        "the rotational inertias and the COM offsets of every body (`mismatch=(mass, inertia, com)`);",
        f"- **sensor noise** sigma uniform in [0, {NOISE_MAX:g}] rad or m on every coordinate, 10 sigma on velocities;",
        f"- **one push** at the body's centre of mass, |impulse| uniform in [{PUSH_MIN_FRACTION * PUSH_MAX:g}, "
        f"{PUSH_MAX:g}] m/s x total mass, random horizontal direction (random sign for planar robots), at a time "
        f"uniform in the push window: inside the motion and at least {PUSH_RECOVERY_S:g} s before the final-error "
        "window.",
        "",
        f"Each trial draws these from its own seed (`SeedSequence(seed).spawn`'s i-th child); trial i of a robot runs "
        f"motion i mod {len(motions)}. Periodic motions (circle, figure-8) are simulated for {LAPS} laps, not the "
        "default 3, to save time: `tail_max_error_m` is the largest error over the last lap. Other motions run the "
        "whole plan (with pre- and post-actuation): `tail_max_error_m` is the largest error over the last 20 % of the "
        f"run. **Success** = balanced and `tail_max_error_m` < {SUCCESS_ERROR_M:g} m.",
        "",
    ]
    if calibration:
        calibration.sort(key=lambda c: (robots.index(c["robot"]), c["per_kg"]))
        report += [
            "## Push calibration",
            "",
            f"Nominal plant, no noise, circle, one push along +x at t = {CALIBRATION_PUSH_S:g} s, "
            f"{CALIBRATION_DURATION_S:g} s run. The Monte Carlo draws at most {PUSH_MAX:g} m/s x mass.",
            "",
            *calibration_table(calibration),
            "",
        ]
    report += [
        "## Results",
        "",
        *results_tables(lines_of, motions),
        "",
        f"**Overall: {rate(every)} succeeded; target >= {100 * TARGET:.0f} %: {verdict}.**",
        "",
        "## Failed trials",
        "",
        *failures(lines_of),
    ]
    emit(report, args.output)
    return 0 if verdict == "PASS" else 1


if __name__ == "__main__":
    sys.exit(main())
