"""The paper's ballbot results (METHOD.md §5) next to this project's, as a markdown table.

For each of the four paper motions: the published RMSE / max error, then this project's
internal and physical errors for the paper method (tied maps, the default), the paper
method with free maps (as the paper writes it, to show the degeneracy) and the exact
method, with peak lean and median plan time. See benchmarks/README.md for what each
number means.

    python benchmarks/paper_table.py [--repeats N] [--dt S] [--figures DIR] [--output FILE]

**Converged figures.** The paper method fits its maps on a grid of its own, and its errors
move with that grid (join-circle-leave, tied maps: 0.0187 m on the default 185 nodes, 0.0183 m
on 150, 0.0173 m on 369, 0.0172 m from 737 on). Every paper-method row is therefore reported on a grid refined
until its figures stop moving, by one rule: start from the planner's default grid (tied maps:
nodes at most :data:`~shapeplan.planning.paper_method.FIT_STEP` = 0.25 s apart, at least 33;
free maps: 1 s quadrature panels of 4 Gauss nodes), halve its spacing (tied: n → 2n − 1
nodes, nested; free: twice the panels), and stop when the physical RMSE and max error both
move by less than :data:`CONVERGENCE` (1 %) from the previous grid; the row shows the last
grid's figures, the grid, and the default grid's RMSE beside them. A row still moving after
:data:`MAX_REFINEMENTS` halvings says so and gives the range its RMSE took. (The free maps'
internal errors, 1e-9 m, are the fit's residual floor and are not part of the rule.) The grid
is set through the planner module's grid constants for the duration of each plan and restored
after. The exact method has no fit grid: its figures are those of the integrator judging it.

``--figures DIR`` also writes paper-style figures (desired vs planned XY, lean angles vs
time, output error) for the exact and paper methods, of the plans on the default grids (what
``plan()`` gives): DIR/ballbot_<motion>_<method>.png.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import shapeplan
from shapeplan.planning import paper_method
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.planning.trajectories import paper_motion
from machine import emit, machine_facts  # benchmarks/machine.py (the script's folder is on sys.path)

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
#: Largest relative change of the physical RMSE and max error between two grids that counts as converged.
CONVERGENCE = 0.01
#: Most halvings of the paper method's fit grid (32 times the default resolution).
MAX_REFINEMENTS = 5


def run_plan(system, motion: str, method: str, maps: str, dt: float):
    # Circle and figure-8 start moving; the warning says so, and the table is about the open-loop plan.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)
        return plan(system, paper_motion(motion), method, dt=dt, motion=motion,
                    **({"maps": maps} if method == "paper" else {}))


def measure(system, motion: str, method: str, maps: str, dt: float, repeats: int):
    """The plan and the median of its ``plan_time_s`` over ``repeats`` runs [s]."""
    runs = [run_plan(system, motion, method, maps, dt) for _ in range(repeats)]
    return runs[-1], statistics.median(r.plan_time_s for r in runs)


def default_grid(maps: str, duration: float) -> int:
    """The paper method's default fit grid for a motion of ``duration`` [s]: tied nodes, or free panels."""
    if maps == "tied":
        return max(paper_method.MIN_FIT_NODES, int(np.ceil(duration / paper_method.FIT_STEP)) + 1)
    return max(4, int(np.ceil(duration / paper_method._PANEL)))


@contextmanager
def fit_grid(maps: str, size: int, duration: float):
    """Plan the paper method on ``size`` tied nodes (or free panels) over ``duration`` [s]; restored after."""
    saved = paper_method.FIT_STEP, paper_method.MIN_FIT_NODES, paper_method._PANEL
    try:
        if maps == "tied":
            paper_method.FIT_STEP, paper_method.MIN_FIT_NODES = np.inf, size  # exactly ``size`` nodes
        else:
            paper_method._PANEL = duration / size * (1 + 1e-12)  # ceil(duration / panel) = size
        yield
    finally:
        paper_method.FIT_STEP, paper_method.MIN_FIT_NODES, paper_method._PANEL = saved


@dataclass(frozen=True)
class Refinement:
    """A paper-method row on its refined grid.

    Attributes:
        plan: The plan on the last grid tried.
        grids: Grid sizes tried, from the default (tied: nodes; free: panels).
        rmse_m: Physical RMSE on each grid [m].
        max_m: Physical max error on each grid [m].
        converged: Whether the last grid moved both figures by less than :data:`CONVERGENCE`.
        plan_s: Wall time of the last grid's plan [s] (one run).
    """

    plan: object
    grids: tuple
    rmse_m: tuple
    max_m: tuple
    converged: bool
    plan_s: float


def refine(system, motion: str, maps: str, dt: float) -> Refinement:
    """The paper method's plan on grids halved from the default until its physical figures settle (module docstring)."""
    duration = paper_motion(motion).duration
    size = default_grid(maps, duration)
    grids, rmse, worst, converged = [], [], [], False
    for _ in range(MAX_REFINEMENTS + 1):
        with fit_grid(maps, size, duration):
            start = time.perf_counter()
            p = run_plan(system, motion, "paper", maps, dt)
            plan_s = time.perf_counter() - start
        grids.append(size)
        rmse.append(p.rmse_m)
        worst.append(p.max_error_m)
        if len(grids) > 1 and all(abs(v[-1] - v[-2]) < CONVERGENCE * abs(v[-2]) for v in (rmse, worst)):
            converged = True
            break
        size = 2 * size - 1 if maps == "tied" else 2 * size
    return Refinement(p, tuple(grids), tuple(rmse), tuple(worst), converged, plan_s)


def fmt(x: float) -> str:
    return f"{x:.3g}"


def pair(rmse: float, max_error: float) -> str:
    return f"{fmt(rmse)} / {fmt(max_error)}"


def grid_cell(maps: str, r: Refinement) -> str:
    unit = "nodes" if maps == "tied" else "panels"
    if r.converged:
        return f"{r.grids[-1]} {unit}, {1e3 * r.plan_s:.0f} ms (default {r.grids[0]})"
    return (f"still moving at {r.grids[-1]} {unit} (default {r.grids[0]}): RMSE "
            f"{fmt(min(r.rmse_m))}–{fmt(max(r.rmse_m))}")


def table(results, refined) -> list[str]:
    rows = [
        "| motion | method | internal RMSE / max [m] | physical RMSE / max [m] | fit grid | physical RMSE, "
        "default grid [m] | peak lean [deg] | median plan time [ms] | planner converged |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for motion in MOTIONS:
        rows.append(f"| {motion} | published (paper, MATLAB) | {pair(*PAPER_ERRORS[motion])} | — | — | — | a few "
                    "| < 1000 | — |")
        for label, method, maps in VARIANTS:
            p, median_s = results[motion, method, maps]
            grid, default = "— (none)", "—"
            if method == "paper":
                r = refined[motion, maps]
                p, grid, default = r.plan, grid_cell(maps, r), fmt(r.rmse_m[0])
            rows.append(
                f"| {motion} | {label} | {pair(p.internal_rmse_m, p.internal_max_error_m)} "
                f"| {pair(p.rmse_m, p.max_error_m)} | {grid} | {default} | {fmt(np.degrees(p.max_shape_rad))} "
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
    refined = {(motion, maps): refine(system, motion, maps, args.dt)
               for motion in MOTIONS for _, method, maps in VARIANTS if method == "paper"}

    command = " ".join(["python", "benchmarks/paper_table.py", *(argv if argv is not None else sys.argv[1:])])
    lines = [
        "<!-- Generated by benchmarks/paper_table.py; do not edit by hand. -->",
        "",
        f"`{command}` — {machine_facts()}.",
        "",
        f"Ballbot, the paper's four motions (its §5, see docs/concepts.md), dt = {args.dt:g} s; plan time is the median "
        f"`ShapePlan.plan_time_s` of {args.repeats} runs on the default grid after one warm-up plan. The published "
        "row's error is the paper's own planned output, so it compares with the *internal* column; "
        "its lean and time are the paper's words (\"a few degrees\", \"under 1 s on a Core 2 Duo\").",
        "",
        "Every paper-method row is converged in its fit grid: from the planner's default grid (tied maps: nodes "
        f"at most {paper_method.FIT_STEP:g} s apart, at least {paper_method.MIN_FIT_NODES}; free maps: "
        f"{paper_method._PANEL:g} s quadrature panels), the spacing is halved until the physical RMSE and max "
        f"error both move by less than {CONVERGENCE:.0%}, at most {MAX_REFINEMENTS} times; the row shows the last "
        "grid's figures with the time of one plan there, and the default grid's RMSE beside them.",
        "",
        *table(results, refined),
        "",
        "Internal: the optimiser's planned output, eq. 18 with the shape derivatives its maps "
        "produce (K_q̇ x⁽³⁾, K_q̈ x⁽⁴⁾), integrated twice. Physical: the planned shape with its true "
        "time derivatives through eq. 18, integrated twice from the desired initial state. With tied "
        "maps (and for exact) the two are the same by construction. Exact errors include pre- and "
        "post-actuation time outside [0, duration]. The free maps' physical error is where Levenberg–Marquardt "
        "stops in the degenerate cost's valley, so a finer quadrature can move it without settling.",
    ]
    emit(lines, args.output)

    if args.figures:
        write_figures(system, results, args.figures)
    return 0


def write_figures(system, results, folder: Path) -> None:
    import matplotlib

    if not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")  # this script only writes files; respect a backend the user chose
    import matplotlib.pyplot as plt

    from shapeplan.view.plots import plot_plan, save_figure

    for motion in MOTIONS:
        for method in ("exact", "paper"):
            p, _ = results[motion, method, "tied"]
            fig = plot_plan(p, system)
            path = save_figure(fig, folder / f"{ROBOT}_{motion}_{method}.png")
            plt.close(fig)
            print(f"wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
