"""The paper's ballbot results (METHOD.md §5) next to this project's, as a markdown table.

For each of the four paper motions: the published RMSE / max error, then this project's
internal and physical errors for the paper method (tied maps, the default), the paper
method with free maps (as the paper writes it, to show the degeneracy) and the exact
method, with peak lean and median plan time. See benchmarks/README.md for what each
number means.

    python benchmarks/paper_table.py [--repeats N] [--dt S] [--figures DIR] [--output FILE]

``--figures DIR`` also writes paper-style figures (desired vs planned XY, lean angles vs
time, output error) for the exact and paper methods: DIR/ballbot_<motion>_<method>.png.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import warnings
from pathlib import Path

import numpy as np

import shapeplan
from shapeplan.planner import InitialStateWarning, plan
from shapeplan.trajectories import paper_motion

ROBOT = "ballbot"
MOTIONS = ("line", "circle", "figure8", "join-circle-leave")

#: Published RMSE and maximum error [m] of the paper's planned output (METHOD.md §5).
PAPER_ERRORS = {
    "line": (0.0147, 0.0238),
    "circle": (4.8e-4, 5.6e-4),
    "figure8": (0.0105, 0.0177),
    "join-circle-leave": (0.0167, 0.0286),
}

#: (row label, method, maps) for every row this project computes.
VARIANTS = (
    ("paper, tied maps", "paper", "tied"),
    ("paper, free maps", "paper", "free"),
    ("exact", "exact", "tied"),
)


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else what :mod:`platform` knows."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_facts() -> str:
    import pinocchio as pin

    cpus = os.cpu_count()
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else cpus
    return (
        f"Python {platform.python_version()}, pinocchio {pin.__version__}, numpy {np.__version__}, "
        f"{platform.system()} {platform.machine()} ({cpu_model()}), {cpus} CPUs ({usable} usable)"
    )


def run_plan(system, motion: str, method: str, maps: str, dt: float):
    # Circle and figure-8 start moving; the warning says so, and the table is about the open-loop plan.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        return plan(system, paper_motion(motion), method, dt=dt, maps=maps, motion=motion)


def measure(system, motion: str, method: str, maps: str, dt: float, repeats: int):
    """The plan and the median of its ``plan_time_s`` over ``repeats`` runs [s]."""
    runs = [run_plan(system, motion, method, maps, dt) for _ in range(repeats)]
    return runs[-1], statistics.median(r.plan_time_s for r in runs)


def fmt(x: float) -> str:
    return f"{x:.3g}"


def pair(rmse: float, max_error: float) -> str:
    return f"{fmt(rmse)} / {fmt(max_error)}"


def table(results) -> list[str]:
    rows = [
        "| motion | method | internal RMSE / max [m] | physical RMSE / max [m] | peak lean [deg] "
        "| median plan time [ms] | converged |",
        "|---|---|---|---|---|---|---|",
    ]
    for motion in MOTIONS:
        rows.append(f"| {motion} | published (paper, MATLAB) | {pair(*PAPER_ERRORS[motion])} | — | a few | < 1000 | — |")
        for label, method, maps in VARIANTS:
            p, median_s = results[motion, method, maps]
            rows.append(
                f"| {motion} | {label} | {pair(p.internal_rmse_m, p.internal_max_error_m)} "
                f"| {pair(p.rmse_m, p.max_error_m)} | {fmt(np.degrees(p.max_shape_rad))} "
                f"| {1e3 * median_s:.0f} | {'yes' if p.success else 'NO'} |"
            )
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="plans per row for the median plan time (default 5)")
    parser.add_argument("--dt", type=float, default=0.01, help="output sample period [s] (default 0.01)")
    parser.add_argument("--figures", type=Path, metavar="DIR", help="write ballbot_<motion>_<method>.png into DIR")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the table to FILE (markdown)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")

    system = shapeplan.load(ROBOT)
    run_plan(system, "line", "paper", "tied", args.dt)  # warm-up: property check and linearisation are cached
    results = {
        (motion, method, maps): measure(system, motion, method, maps, args.dt, args.repeats)
        for motion in MOTIONS
        for _, method, maps in VARIANTS
    }

    command = " ".join(["python", "benchmarks/paper_table.py", *(argv if argv is not None else sys.argv[1:])])
    lines = [
        "<!-- Generated by benchmarks/paper_table.py; do not edit by hand. -->",
        "",
        f"`{command}` — {machine_facts()}.",
        "",
        f"Ballbot, the paper's four motions (METHOD.md §5), dt = {args.dt:g} s; plan time is the median "
        f"`ShapePlan.plan_time_s` of {args.repeats} runs after one warm-up plan. The published row's "
        "error is the paper's own planned output, so it compares with the *internal* column; "
        "its lean and time are the paper's words (\"a few degrees\", \"under 1 s on a Core 2 Duo\").",
        "",
        *table(results),
        "",
        "Internal: the optimiser's planned output, eq. 18 with the shape derivatives its maps "
        "produce (K_q̇ x⁽³⁾, K_q̈ x⁽⁴⁾), integrated twice. Physical: the planned shape with its true "
        "time derivatives through eq. 18, integrated twice from the desired initial state. With tied "
        "maps (and for exact) the two are the same by construction. Exact errors include pre- and "
        "post-actuation time outside [0, duration].",
    ]
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.output:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(text, encoding="utf-8")

    if args.figures:
        write_figures(system, results, args.figures)
    return 0


def write_figures(system, results, folder: Path) -> None:
    import matplotlib

    if not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")  # this script only writes files; respect a backend the user chose
    import matplotlib.pyplot as plt

    from shapeplan.plots import plot_plan, save_figure

    for motion in MOTIONS:
        for method in ("exact", "paper"):
            p, _ = results[motion, method, "tied"]
            fig = plot_plan(p, system)
            path = save_figure(fig, folder / f"{ROBOT}_{motion}_{method}.png")
            plt.close(fig)
            print(f"wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
