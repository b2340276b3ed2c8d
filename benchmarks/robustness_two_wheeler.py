"""Monte Carlo robustness of a two-wheeler that steers: the segway's figure-8 under model error and an input delay.

Issue 18 §3's figure: 1000 trials of the bundled ``segway`` (a differential drive,
:mod:`shapeplan.model.differential`) on the figure-8 with 1 m turns at 0.5 m/s (the study's motion
``"figure8-turns"``, ``FigureEight.with_turns(radius=1.0, speed=0.5)``, one 60 s lap), tracked by the
path follower on the full constrained plant (``simulate``, RK4 at 2 ms) with a 5 ms input delay.
Each trial is a trial of :mod:`shapeplan.loop.robustness`:

- **model error**: independent relative errors uniform in [-0.1, 0.1] (``mismatch=0.1``) on the
  plant's masses, rotational inertias and COM offsets; the COM offsets are measured from each
  joint, so the body's is its COM height above the axle;
- **sensor noise** sigma uniform in [0, 1e-3] rad or m, 10 sigma on velocities (the study's default);
- **one push** at the body's centre of mass, |impulse| uniform in [0.02, 0.05] m/s x total mass,
  its direction uniform in the ground plane, in the first half of the lap (the study's default);
- every input reaches the wheels 5 ms after it is computed (``delay=0.005``).

One lap runs (``laps=1``). Its plan's lap is a little longer than a whole number of control periods,
so the judged window is the last 20 % of the run (``simulate``'s rule for a run shorter than a lap):
the push lands at least 18 s before it. Target: >= 95 % of the trials stay balanced with the
cross-track max (the largest distance of the axle midpoint from the path over the judged window,
``cross_track_max_m``) <= 50 mm. The table also shows the success rate of every study (balanced
and the largest 2D position error over the judged window <= 0.02 m) and the cross-track max over
the whole run, push included (``cross_track_max_run_m``).

    python benchmarks/robustness_two_wheeler.py [--trials N] [--seed S] [--workers W] [--lines FILE.jsonl [--resume]] [--output FILE]

The README's table: ``python benchmarks/robustness_two_wheeler.py --trials 1000 --lines segway_figure8.jsonl
--output benchmarks/robustness_two_wheeler.md`` (about 8 s of one core per trial on an idle machine;
``--resume`` continues an interrupted study file). Trial i draws from its own seed, so the first N
trials of a larger study are this study's N. Exit code 0 when the target is met, 1 when it is missed.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from shapeplan.loop.robustness import (
    CROSS_TRACK_TOLERANCE_M,
    NOISE_MAX,
    PUSH_MAX,
    PUSH_MIN_FRACTION,
    STUDY_MOTIONS,
    Study,
    nominal_plan,
    push_window,
    run_length,
    run_study,
    summarize,
)
from machine import emit, machine_facts  # benchmarks/machine.py (the script's folder is on sys.path)

#: Fraction of the trials that must keep the cross-track max within the threshold.
TARGET = 0.95
ROBOT, MOTION = "segway", "figure8-turns"
MISMATCH, DELAY_S, LAPS = 0.1, 0.005, 1


def mm(x: float | None) -> str:
    return "—" if x is None else f"{1e3 * x:.3g}"


def share(count: int, total: int) -> str:
    return f"{count}/{total} ({100 * count / total:.1f} %)" if total else "—"


def percentile_mm(values: list[float], q: float) -> str:
    return mm(float(np.percentile(values, q))) if values else "—"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=1000, help="number of trials (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every draw (default 0)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--lines", type=Path, metavar="FILE.jsonl",
                        help="keep the trial lines in this study file (default: a temporary one)")
    parser.add_argument("--resume", action="store_true", help="with --lines: keep the trials already there")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the report to FILE (markdown)")
    args = parser.parse_args(argv)
    if args.trials < 1:
        parser.error("--trials must be at least 1")
    if args.resume and args.lines is None:
        parser.error("--resume needs --lines FILE.jsonl")

    study = Study(ROBOT, trials=args.trials, seed=args.seed, motions=(MOTION,), mismatch=MISMATCH, delay=DELAY_S,
                  laps=LAPS)
    started = time.perf_counter()

    def progress(r, done, total):
        print(f"[{done}/{total}] {ROBOT} #{r['id']}: cross-track max {mm(r.get('cross_track_max_m'))} mm, "
              f"{r['wall_s']:.1f} s{'' if r['balanced'] else ', FELL: ' + r['message']}", file=sys.stderr, flush=True)

    with tempfile.TemporaryDirectory() as scratch:
        path = args.lines or Path(scratch) / f"{ROBOT}.jsonl"
        records = run_study(study, path, workers=args.workers, resume=args.resume, force=not args.resume,
                            progress=progress)
    wall = time.perf_counter() - started
    s = summarize(records, CROSS_TRACK_TOLERANCE_M)
    judged = s["trials"] - s["infrastructure"]
    balanced = [r for r in records if r["balanced"]]
    run_max = [r["cross_track_max_run_m"] for r in balanced if r.get("cross_track_max_run_m") is not None]
    heading = [r["heading_rmse_rad"] for r in balanced if r.get("heading_rmse_rad") is not None]
    verdict = "PASS" if s["cross_track_rate"] is not None and s["cross_track_rate"] >= TARGET else "MISS"
    p = nominal_plan(ROBOT, MOTION)
    run = run_length(p, None, LAPS)
    lo, hi = push_window(p, run)
    c, rms = s["cross_track_max_m"], s["cross_track_rmse_m"]
    argv_shown = argv if argv is not None else sys.argv[1:]
    command = shlex.join(["python", "benchmarks/robustness_two_wheeler.py", *argv_shown])
    cli = (f"shapeplan robustness {ROBOT} --motion {MOTION} --trials {args.trials} --seed {args.seed} "
           f"--mismatch {MISMATCH:g} --delay {DELAY_S:g} --laps {LAPS} --out FILE.jsonl")
    w = s["trial_wall_s"]
    report = [
        "<!-- Generated by benchmarks/robustness_two_wheeler.py; do not edit by hand. -->",
        "",
        "# Closed-loop robustness of a two-wheeler that steers (Monte Carlo)",
        "",
        f"`{command}` — seed {args.seed}, {args.workers} workers — {machine_facts()}.",
        f"This run took {wall:.0f} s (trials already in a resumed study file not counted); one trial "
        f"{w['median']:.3g} s median, {w['total']:.0f} s summed over the trials. The same study: `{cli}`.",
        "",
        f"The bundled `{ROBOT}` on `{MOTION}`: {STUDY_MOTIONS[MOTION][1]}; {run:.1f} s simulated, planned exactly "
        "in the plane on the nominal model and tracked by the path follower on the full constrained plant, with",
        "",
        f"- **model error**: independent relative errors uniform in [{-MISMATCH:g}, {MISMATCH:g}] on the masses, "
        "the rotational inertias and the COM offsets of every body (the body's COM offset is its COM height above "
        "the axle);",
        f"- a **{1e3 * DELAY_S:g} ms input delay** on both wheel torques;",
        f"- **sensor noise** sigma uniform in [0, {NOISE_MAX:g}] rad or m, 10 sigma on velocities;",
        f"- **one push** at the body's centre of mass, |impulse| uniform in [{PUSH_MIN_FRACTION * PUSH_MAX:g}, "
        f"{PUSH_MAX:g}] m/s x total mass, direction uniform in the ground plane, at a time uniform in "
        f"[{lo:.1f}, {hi:.1f}] s.",
        "",
        "**Cross-track max**: the largest distance of the axle midpoint from the path over the judged window "
        "(the last 20 % of the run: the lap is a fraction of a control period longer than the run); "
        "**whole run**: the same over the whole lap, the push included. **Tracked**: balanced and the largest "
        f"2D position error over the judged window <= {s['success_error_m']:g} m (every study's success).",
        "",
        f"| trials | cross-track max <= {mm(s['cross_track_tolerance_m'])} mm | tracked | falls "
        "| cross-track max [mm]: median / p99 / max | whole run <= the same | whole run [mm]: median / max "
        "| cross-track RMS [mm]: median | heading RMS [deg]: median |",
        "|---|---|---|---|---|---|---|---|---|",
        f"| {judged} | {share(s['cross_track_within'], judged)} | {share(s['succeeded'], judged)} "
        f"| {sum(s['falls'].values())} | {mm(c['p50'])} / {mm(c['p99'])} / {mm(c['max'])} "
        f"| {share(sum(x <= s['cross_track_tolerance_m'] for x in run_max), judged)} "
        f"| {percentile_mm(run_max, 50)} / {mm(max(run_max, default=None))} | {mm(rms['p50'])} "
        f"| {'—' if not heading else f'{np.degrees(np.median(heading)):.2g}'} |",
        "",
        f"**{share(s['cross_track_within'], judged)} kept the cross-track max <= "
        f"{mm(s['cross_track_tolerance_m'])} mm; target >= {100 * TARGET:.0f} %: {verdict}.**"
        + (f" {s['infrastructure']} trials have no result because of the infrastructure." if s["infrastructure"]
           else ""),
    ]
    emit(report, args.output)
    return 0 if verdict == "PASS" else 1


if __name__ == "__main__":
    sys.exit(main())
