"""Monte Carlo robustness of the closed loop: every bundled robot on every paper motion.

Each trial plans the motion on the nominal model (exact method), then simulates it with
:func:`shapeplan.simulation.simulate` on a plant that differs from what the controllers
believe, with three disturbances drawn at once:

- **model error**: three independent relative errors, uniform in [-0.2, 0.2], on the plant's
  masses, rotational inertias and COM offsets (``simulate(..., mismatch=(mass, inertia, com))``);
- **sensor noise**: standard deviation uniform in [0, 1e-3] rad or m on every measured
  coordinate (velocities get 10x, ``simulate``'s convention);
- **one push**: a horizontal impulse at the body's centre of mass, magnitude uniform in
  [0.02, 0.05] m/s x the robot's total mass [N s], direction uniform in the ground plane
  (a random sign for planar robots), at a time uniform in the motion but at least
  ``PUSH_RECOVERY_S`` before the window that ``tail_max_error_m`` measures, so that window
  judges the recovery rather than catching the push mid-flight.

Periodic motions (circle, figure-8) run for 2 laps (``tail_max_error_m`` is then the second
lap); the others run the whole plan with pre- and post-actuation. A trial succeeds when the
robot stays balanced and ``tail_max_error_m`` < 0.02 m. Target: >= 95 % of all trials.

Before the Monte Carlo, a calibration sweep pushes each nominal robot on the circle with
growing impulses to show what it survives, so the range above reads as "a real disturbance,
well inside what a healthy controller rejects".

    python benchmarks/robustness.py [--trials N] [--seed S] [--workers W] [--output FILE]

Trials are seeded per (robot, motion, trial) from ``--seed``, so results do not depend on
``--workers`` and the first N trials are the same for any ``--trials`` >= N. Exit code 0 when
the target is met, 1 when it is missed. The library is measured as it is.
"""

from __future__ import annotations

import argparse
import multiprocessing
import shlex
import statistics
import sys
import time
import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

import shapeplan
from shapeplan.control import design_controllers
from shapeplan.planner import InitialStateWarning, plan
from shapeplan.simulation import Push, simulate
from shapeplan.trajectories import paper_motion
from machine import emit, machine_facts  # benchmarks/machine.py (the script's folder is on sys.path)

MOTIONS = ("line", "circle", "figure8", "join-circle-leave")

#: Relative model error: uniform in [-MISMATCH, MISMATCH].
MISMATCH = 0.2
#: Sensor noise standard deviation: uniform in [0, NOISE_MAX] [rad or m].
NOISE_MAX = 1e-3
#: Push impulse per kilogram of the robot's total mass: uniform in this range [m/s].
PUSH_PER_KG = (0.02, 0.05)
#: Pushes land at least this long before the final-error window starts [s].
PUSH_RECOVERY_S = 5.0
#: Laps simulated for periodic motions.
LAPS = 2
#: A trial succeeds when balanced and final_error_m is below this [m].
SUCCESS_ERROR_M = 0.02
#: Fraction of all trials that must succeed.
TARGET = 0.95

#: Calibration: impulses per kilogram [m/s], push time [s] and run length [s] on the circle.
CALIBRATION_PER_KG = (0.05, 0.1, 0.2, 0.4)
CALIBRATION_PUSH_S = 5.0
CALIBRATION_DURATION_S = 15.0
#: The error below which a pushed robot counts as recovered [m] (simulate's settle tolerance).
RECOVERED_M = 0.01


# --- per-process cache: each worker loads, designs and plans once per robot and motion ---


@lru_cache(maxsize=None)
def robot(name: str):
    """(system, controllers, total mass [kg]) of bundled robot ``name``."""
    system = shapeplan.load(name)
    mass = sum(system.model.inertias[j].mass for j in range(1, system.model.njoints))
    return system, design_controllers(system), float(mass)


@lru_cache(maxsize=None)
def motion_plan(name: str, motion: str):
    """The exact plan of ``motion`` for robot ``name`` on the nominal model."""
    with warnings.catch_warnings():
        # circle and figure-8 start moving; the plan's initial state is what the run starts from
        warnings.simplefilter("ignore", InitialStateWarning)
        return plan(robot(name)[0], paper_motion(motion), motion=motion)


def run_length(p) -> float:
    """Simulated time [s]: LAPS laps of a periodic plan, else the whole plan."""
    return LAPS * p.duration if p.periodic else float(p.t[-1] - p.t[0])


def push_window(p) -> tuple[float, float]:
    """Times [s] a push may land: inside the motion, PUSH_RECOVERY_S before the final window."""
    t0 = float(p.t[0])
    end = t0 + run_length(p)
    # the window tail_max_error_m covers (simulate.py): the last lap, or the last 20 % of the run
    final_start = end - p.duration if p.periodic else t0 + 0.8 * (end - t0)
    return 0.0, min(p.duration, final_start - PUSH_RECOVERY_S)


def impulse_vector(magnitude: float, angle: float, axes: int) -> tuple[float, ...]:
    """A horizontal impulse [N s] of ``magnitude`` along ``angle`` [rad]; planar robots keep the sign."""
    if axes == 1:
        return (magnitude if np.cos(angle) >= 0 else -magnitude,)
    return (magnitude * np.cos(angle), magnitude * np.sin(angle))


@dataclass(frozen=True)
class Trial:
    """One Monte Carlo draw; the push time is a fraction of the motion's push window."""

    robot: str
    motion: str
    index: int
    mismatch: tuple[float, float, float]
    noise: float
    push_fraction: float
    push_per_kg: float
    push_angle: float
    seed: int


@dataclass(frozen=True)
class Outcome:
    trial: Trial
    push_time: float
    impulse: tuple[float, ...]
    balanced: bool
    final_error_m: float
    max_error_m: float
    max_shape_rad: float
    message: str
    wall_s: float

    @property
    def success(self) -> bool:
        return self.balanced and self.final_error_m < SUCCESS_ERROR_M


def draw(seed: int, robot_index: int, motion_index: int, index: int, name: str, motion: str) -> Trial:
    rng = np.random.default_rng((seed, robot_index, motion_index, index))
    return Trial(
        robot=name, motion=motion, index=index,
        mismatch=tuple(float(v) for v in rng.uniform(-MISMATCH, MISMATCH, size=3)),
        noise=float(rng.uniform(0.0, NOISE_MAX)),
        push_fraction=float(rng.uniform()),
        push_per_kg=float(rng.uniform(*PUSH_PER_KG)),
        push_angle=float(rng.uniform(0.0, 2 * np.pi)),
        seed=int(rng.integers(2**31)),
    )


def run_trial(trial: Trial) -> Outcome:
    start = time.perf_counter()
    system, controllers, mass = robot(trial.robot)
    p = motion_plan(trial.robot, trial.motion)
    lo, hi = push_window(p)
    push_time = lo + trial.push_fraction * (hi - lo)
    impulse = impulse_vector(trial.push_per_kg * mass, trial.push_angle, len(system.output_axes))
    try:
        r = simulate(system, p, duration=run_length(p), noise=trial.noise, pushes=[Push(push_time, impulse)],
                     mismatch=trial.mismatch, seed=trial.seed, controllers=controllers)
    except np.linalg.LinAlgError as exc:  # the plant's own check; record it as a failed trial
        return Outcome(trial, push_time, impulse, False, float("inf"), float("inf"), float("nan"),
                       f"simulation stopped: {exc}", time.perf_counter() - start)
    return Outcome(trial, push_time, impulse, r.balanced, r.tail_max_error_m, r.max_error_m, r.max_shape_rad,
                   r.message, time.perf_counter() - start)


def run_calibration(task: tuple[str, float]) -> dict:
    """Push the nominal robot on the circle at CALIBRATION_PUSH_S with ``per_kg`` x total mass."""
    name, per_kg = task
    system, controllers, mass = robot(name)
    impulse = impulse_vector(per_kg * mass, 0.0, len(system.output_axes))
    r = simulate(system, motion_plan(name, "circle"), duration=CALIBRATION_DURATION_S,
                 pushes=[Push(CALIBRATION_PUSH_S, impulse)], controllers=controllers)
    after = r.t >= CALIBRATION_PUSH_S
    above = np.flatnonzero(r.error[after] >= RECOVERED_M)
    if not r.balanced or (above.size and above[-1] == after.sum() - 1):
        recovery = None
    else:
        recovery = float(r.t[after][above[-1] + 1] - CALIBRATION_PUSH_S) if above.size else 0.0
    return {"robot": name, "per_kg": per_kg, "impulse": per_kg * mass, "mass": mass, "balanced": r.balanced,
            "lean_deg": float(np.degrees(r.max_shape_rad)), "max_error_m": r.max_error_m,
            "recovery_s": recovery, "message": r.message}


# --- report ---


def fmt(x: float) -> str:
    return f"{x:.2g}"


def rate(outcomes) -> str:
    ok = sum(o.success for o in outcomes)
    return f"{ok}/{len(outcomes)} ({100 * ok / len(outcomes):.0f} %)"


def error_cells(outcomes) -> str:
    errors = [o.final_error_m for o in outcomes if o.balanced]
    if not errors:
        return "— | —"
    return f"{fmt(statistics.median(errors))} | {fmt(max(errors))}"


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


def results_tables(outcomes: list[Outcome], robots: list[str], motions: list[str]) -> list[str]:
    lines = [
        "| robot | trials | success rate | median final error [m] | max final error [m] | falls |",
        "|---|---|---|---|---|---|",
    ]
    for name in robots:
        mine = [o for o in outcomes if o.trial.robot == name]
        lines.append(f"| {name} | {len(mine)} | {rate(mine)} | {error_cells(mine)} "
                     f"| {sum(not o.balanced for o in mine)} |")
    lines += [
        "",
        "Per motion:",
        "",
        "| robot | motion | simulated [s] | push window [s] | trials | success rate "
        "| median final error [m] | max final error [m] | falls |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name in robots:
        for motion in motions:
            mine = [o for o in outcomes if o.trial.robot == name and o.trial.motion == motion]
            p = motion_plan(name, motion)
            lo, hi = push_window(p)
            length = f"{run_length(p):.1f}" + (f" ({LAPS} laps)" if p.periodic else " (whole plan)")
            lines.append(f"| {name} | {motion} | {length} | [{lo:.1f}, {hi:.1f}] | {len(mine)} | {rate(mine)} "
                         f"| {error_cells(mine)} | {sum(not o.balanced for o in mine)} |")
    return lines


def failures(outcomes: list[Outcome]) -> list[str]:
    failed = [o for o in outcomes if not o.success]
    if not failed:
        return ["No trial failed."]
    lines = [
        "| robot | motion | trial | mismatch (mass, inertia, com) | noise | push time [s] | impulse [N s] | final error [m] | cause |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for o in failed:
        t = o.trial
        cause = o.message if not o.balanced else f"balanced, but final error {fmt(o.final_error_m)} m >= {SUCCESS_ERROR_M} m"
        lines.append(f"| {t.robot} | {t.motion} | {t.index} | {', '.join(f'{e:+.3f}' for e in t.mismatch)} | {t.noise:.2g} | {o.push_time:.2f} "
                     f"| {float(np.linalg.norm(o.impulse)):.3g} | {fmt(o.final_error_m)} | {cause} |")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=4, help="trials per robot and motion (default 4)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every draw (default 0)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--robots", nargs="+", metavar="NAME", help="bundled robots to run (default all)")
    parser.add_argument("--motions", nargs="+", metavar="NAME", choices=MOTIONS, help="paper motions (default all)")
    parser.add_argument("--no-calibration", action="store_true", help="skip the push calibration sweep")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the report to FILE (markdown)")
    args = parser.parse_args(argv)
    if args.trials < 1:
        parser.error("--trials must be at least 1")
    if args.workers < 1:
        parser.error("--workers must be at least 1")
    bundled = shapeplan.bundled_robots()
    robots = args.robots or bundled
    unknown = sorted(set(robots) - set(bundled))
    if unknown:
        parser.error(f"unknown robot(s) {', '.join(unknown)}; bundled: {', '.join(bundled)}")
    motions = args.motions or list(MOTIONS)

    started = time.perf_counter()
    trials = [draw(args.seed, bundled.index(name), MOTIONS.index(motion), k, name, motion)
              for name in robots for motion in motions for k in range(args.trials)]
    # Longest runs first, so the last task does not leave a worker idle for a minute.
    cost = {"figure8": 0, "join-circle-leave": 1, "circle": 2, "line": 3}
    trials.sort(key=lambda t: cost[t.motion])
    calibration_tasks = [] if args.no_calibration else [(name, k) for name in robots for k in CALIBRATION_PER_KG]
    with multiprocessing.Pool(args.workers) as pool:
        calibration = pool.map(run_calibration, calibration_tasks, chunksize=1)
        outcomes = []
        for i, o in enumerate(pool.imap_unordered(run_trial, trials, chunksize=1), 1):
            outcomes.append(o)
            mark = "ok" if o.success else f"FAILED: {o.message}"
            print(f"[{i}/{len(trials)}] {o.trial.robot} {o.trial.motion} #{o.trial.index}: final error "
                  f"{fmt(o.final_error_m)} m, {o.wall_s:.1f} s, {mark}", file=sys.stderr, flush=True)
    outcomes.sort(key=lambda o: (robots.index(o.trial.robot), motions.index(o.trial.motion), o.trial.index))
    wall = time.perf_counter() - started

    ok = sum(o.success for o in outcomes)
    share = ok / len(outcomes)
    verdict = "PASS" if share >= TARGET else "MISS"
    argv_shown = argv if argv is not None else sys.argv[1:]
    command = shlex.join(["python", "benchmarks/robustness.py", *argv_shown])
    cpu_s = sum(o.wall_s for o in outcomes)
    lines = [
        "<!-- Generated by benchmarks/robustness.py; do not edit by hand. -->",
        "",
        "# Closed-loop robustness (Monte Carlo)",
        "",
        f"`{command}` — seed {args.seed}, {args.workers} workers — {machine_facts()}.",
        f"Wall time {wall:.0f} s ({cpu_s:.0f} s of simulation summed over trials).",
        "",
        "Every trial: the exact plan of the nominal model, tracked by the controllers designed from "
        "the nominal model (`design_controllers`), on a perturbed plant (`simulate`, RK4 at 2 ms), with",
        "",
        f"- **model error**: independent relative errors uniform in [{-MISMATCH:g}, {MISMATCH:g}] on the masses, "
        "the rotational inertias and the COM offsets of every body (`mismatch=(mass, inertia, com)`);",
        f"- **sensor noise** sigma uniform in [0, {NOISE_MAX:g}] rad or m on every coordinate, 10 sigma on velocities;",
        f"- **one push** at the body's centre of mass, |impulse| uniform in [{PUSH_PER_KG[0]:g}, {PUSH_PER_KG[1]:g}] "
        "m/s x total mass, random horizontal direction (random sign for planar robots), at a time uniform in "
        f"the push window: inside the motion and at least {PUSH_RECOVERY_S:g} s before the final-error window.",
        "",
        f"Periodic motions (circle, figure-8) are simulated for {LAPS} laps, not the default 3, to save time: "
        "`tail_max_error_m` is the largest error over the last lap. Other motions run the whole plan (with pre- and "
        "post-actuation): `tail_max_error_m` is the largest error over the last 20 % of the run. "
        f"**Success** = balanced and `tail_max_error_m` < {SUCCESS_ERROR_M:g} m.",
        "",
    ]
    if calibration:
        calibration.sort(key=lambda c: (robots.index(c["robot"]), c["per_kg"]))
        lines += [
            "## Push calibration",
            "",
            f"Nominal plant, no noise, circle, one push along +x at t = {CALIBRATION_PUSH_S:g} s, "
            f"{CALIBRATION_DURATION_S:g} s run. The Monte Carlo draws at most {PUSH_PER_KG[1]:g} m/s x mass.",
            "",
            *calibration_table(calibration),
            "",
        ]
    lines += [
        "## Results",
        "",
        *results_tables(outcomes, robots, motions),
        "",
        f"**Overall: {rate(outcomes)} succeeded; target >= {100 * TARGET:.0f} %: {verdict}.**",
        "",
        "## Failed trials",
        "",
        *failures(outcomes),
    ]
    emit(lines, args.output)
    return 0 if verdict == "PASS" else 1


if __name__ == "__main__":
    sys.exit(main())
