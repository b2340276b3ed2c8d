"""What the double integration of a plan costs, with the library's integrator and with plain forms of it.

Every plan is judged by integrating its output acceleration twice (the not-a-knot quintic
spline through the samples, :func:`shapeplan.planning.integration.integrate_twice`), and the
paper method's tied maps are fitted through the same map as a matrix
(:func:`~shapeplan.planning.integration.double_integration_operator`). For every bundled robot,
motion and method, at dt = 0.01 s, in one process, medians over ``--repeats`` runs after a
warm-up, the plans and the integrations interleaved run by run:

* **plan**: ``plan_time_s`` (one thread, ``SHAPEPLAN_THREADS=1``) and **floor**, one batched RNEA
  pass over the plan's samples (``benchmarks/plan_speed.py``'s floor);
* the integrations the plan made (recorded while it ran, then repeated on the same arrays) with
  **library**: the library's integrator (warm: its tables for that sample count built);
  **(a) scipy**: ``make_interp_spline(t, a, k=5)`` and its antiderivatives, the reference the
  library must equal; **(b) banded/call**: the collocation matrix and the antiderivatives'
  design matrices from ``BSpline.design_matrix``, ``scipy.linalg.solve_banded``, all per call;
  **(b) banded/cached**: the same with the matrices kept per sample count (one call's cost after
  the first);
* **first**: the library's and (b) cached at a sample count not in their tables (1 to 24 samples more
  than the plan's: the tables built in the call), what a plan pays in a fresh process;
* **plan / floor** with each: ``plan_time_s`` with the library's integration replaced by that
  form's, over the floor (the README's claim: every plan within 3 passes, ballbot rows).

Then the import each form adds to a process that has Pinocchio and numpy (``shapeplan check``
imports no scipy): ``python -c "import pinocchio, numpy[, MODULE]"``, runs interleaved.

    python benchmarks/integration_speed.py [--repeats N] [--robots NAME ...] [--output FILE]

Prints markdown. The library is measured as it is; a form is worth its lines where it changes
a plan's time by much (say > 10 %) or decides a README claim.
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import subprocess
import sys
import time
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np

import shapeplan
import shapeplan.planning.paper_method as paper_method
import shapeplan.planning.planner as planner
from shapeplan.planning.integration import _integrate_twice_general, double_integration_operator, integrate_twice
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.planning.trajectories import paper_motion
from machine import emit, machine_facts  # benchmarks/machine.py (the script's folder is on sys.path)
from plan_speed import batched_rnea_pass, threads_setting

ROBOTS = ("ballbot", "cartpole", "cartpole3d", "wheeled_pendulum")
MOTIONS = ("line", "circle", "figure8", "join-circle-leave", "waypoints")
METHODS = ("exact", "paper")
DT = 0.01
#: The README's claim on the ballbot's plans: plan_time_s within this many batched RNEA passes.
FLOOR_CLAIM = 3.0
#: Runs of each import command (interleaved).
IMPORT_RUNS = 11
IMPORTS = (("pinocchio, numpy", "import pinocchio, numpy"),
           ("+ scipy.linalg", "import pinocchio, numpy, scipy.linalg"),
           ("+ scipy.interpolate", "import pinocchio, numpy, scipy.interpolate"))


def _knots(n: int) -> tuple[np.ndarray, ...]:
    """Unit samples and the knots of the not-a-knot quintic spline through them and of its antiderivatives."""
    u = np.linspace(0.0, 1.0, n)
    t5 = np.r_[np.zeros(6), u[3:-3], np.ones(6)]
    return u, t5, np.r_[0.0, t5, 1.0], np.r_[0.0, 0.0, t5, 1.0, 1.0]


def _banded_matrices(n: int):
    """(b)'s matrices for ``n`` uniform samples: the collocation matrix in LAPACK band storage (5, 5), the
    design matrices of the two antiderivatives (sparse), and their knot-span weights (splantider)."""
    from scipy.interpolate import BSpline

    u, t5, t6, t7 = _knots(n)
    coo = BSpline.design_matrix(u, t5, 5).tocoo()
    ab = np.zeros((11, n))
    ab[5 + coo.row - coo.col, coo.col] = coo.data
    E6, E7 = BSpline.design_matrix(u, t6, 6).tocsr(), BSpline.design_matrix(u, t7, 7).tocsr()
    return ab, E6, E7, (t5[6:] - t5[:-6]) / 6, (t6[7:] - t6[:-7]) / 7


def _banded(matrices, t, a, y0, v0):
    from scipy.linalg import solve_banded

    ab, E6, E7, w5, w6 = matrices
    c = solve_banded((5, 5), ab, a, check_finite=False)
    c1 = np.vstack([np.zeros((1, c.shape[1])), np.cumsum(c * w5[:, None], axis=0)])  # splantider's coefficients
    c2 = np.vstack([np.zeros((1, c.shape[1])), np.cumsum(c1 * w6[:, None], axis=0)])
    span = float(t[-1] - t[0])
    return span**2 * (E7 @ c2) + y0 + (t - t[0])[:, None] * v0, span * (E6 @ c1) + v0


def banded_per_call(t, a, y0, v0):
    """(b): every matrix built in the call."""
    return _banded(_banded_matrices(t.size), t, a, y0, v0)


_cached_matrices = lru_cache(maxsize=16)(_banded_matrices)


def banded_cached(t, a, y0, v0):
    """(b) with the matrices kept per sample count."""
    return _banded(_cached_matrices(t.size), t, a, y0, v0)


def operator_from(integrate):
    """``double_integration_operator`` with ``integrate`` in place of the library's: W = integrate(t, I, 0, 0)."""
    return lambda t: integrate(t, np.eye(t.size), np.zeros(t.size), np.zeros(t.size))[0]


@lru_cache(maxsize=16)
def _banded_unit_operator(n: int) -> np.ndarray:
    return operator_from(banded_cached)(np.linspace(0.0, 1.0, n))


def banded_cached_operator(t):
    """(b) cached's operator: T² times the unit grid's, kept per sample count (as the library's)."""
    return (t[-1] - t[0]) ** 2 * _banded_unit_operator(t.size)


#: Each form: its integrate_twice and its double_integration_operator.
FORMS = {"library": (integrate_twice, double_integration_operator),
         "(a) scipy": (_integrate_twice_general, operator_from(_integrate_twice_general)),
         "(b) banded/call": (banded_per_call, operator_from(banded_per_call)),
         "(b) banded/cached": (banded_cached, banded_cached_operator)}
#: Sample counts added to reach one not in any form's tables: cycling through more of them than the
#: library and (b) cached keep (16 sample counts each), so that every one is built again.
_SHIFTS = 24
_UNSEEN = itertools.count()


def recorded_integrations(system, trajectory, method):
    """The plan, and the integrations it made: ``[("twice", t, a, y0, v0) | ("operator", t)]``."""
    calls = []
    twice, operator = planner.integrate_twice, paper_method.double_integration_operator

    def record_twice(t, a, y0, v0):
        calls.append(("twice", t, np.array(a), np.array(y0), np.array(v0)))
        return twice(t, a, y0, v0)

    def record_operator(t):
        calls.append(("operator", np.array(t)))
        return operator(t)

    planner.integrate_twice, paper_method.double_integration_operator = record_twice, record_operator
    try:
        p = plan(system, trajectory, method, dt=DT)
    finally:
        planner.integrate_twice, paper_method.double_integration_operator = twice, operator
    return p, calls


def run_calls(form, calls, shift: int = 0) -> float:
    """Wall time [s] of ``calls`` made with ``form``, on grids of ``shift`` more samples than recorded."""
    twice, operator = FORMS[form]
    if shift:
        calls = [(c[0], np.linspace(c[1][0], c[1][-1], c[1].size + shift), *(
            (np.resize(c[2], (c[1].size + shift, c[2].shape[1])), c[3], c[4]) if c[0] == "twice" else ()))
            for c in calls]
    start = time.perf_counter()
    for call in calls:
        if call[0] == "twice":
            twice(*call[1:])
        else:
            operator(call[1])
    return time.perf_counter() - start


def row(system, robot, motion, method, repeats):
    trajectory = paper_motion(motion)
    p, calls = recorded_integrations(system, trajectory, method)
    rnea = batched_rnea_pass(system, p)
    for form in FORMS:
        run_calls(form, calls)  # warm: each form's tables for these sample counts
    plans, floors, forms = [], [], {form: [] for form in FORMS}
    firsts = {"library": [], "(b) banded/cached": []}
    for r in range(repeats):
        with threads_setting("1"):
            plans.append(plan(system, trajectory, method, dt=DT).plan_time_s)
        start = time.perf_counter()
        rnea()
        floors.append(time.perf_counter() - start)
        for form in FORMS:
            forms[form].append(run_calls(form, calls))
        shift = 1 + next(_UNSEEN) % _SHIFTS
        for form in firsts:
            firsts[form].append(run_calls(form, calls, shift=shift))
    out = {"robot": robot, "motion": motion, "method": method, "samples": int(p.t.size),
           "plan_s": statistics.median(plans), "floor_s": statistics.median(floors),
           "forms_s": {form: statistics.median(times) for form, times in forms.items()},
           "first_s": {form: statistics.median(times) for form, times in firsts.items()}}
    return out


def import_times(runs: int) -> dict[str, float]:
    times: dict[str, list[float]] = {label: [] for label, _ in IMPORTS}
    for _ in range(runs):
        for label, code in IMPORTS:
            start = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], check=True)
            times[label].append(time.perf_counter() - start)
    return {label: statistics.median(t) for label, t in times.items()}


def check_agreement() -> float:
    """Largest relative difference of every form from (a), on a 6177-sample grid (they are one spline)."""
    t = np.linspace(-8.3, 53.46, 6177)
    a = np.sin(np.outer(t, [0.3, 0.7]))
    y0, v0 = np.array([0.1, -0.2]), np.array([0.3, 0.05])
    ref = _integrate_twice_general(t, a, y0, v0)
    worst = 0.0
    for twice, _ in FORMS.values():
        pos, vel = twice(t, a, y0, v0)
        worst = max(worst, np.abs(pos - ref[0]).max() / np.abs(ref[0]).max(),
                    np.abs(vel - ref[1]).max() / np.abs(ref[1]).max())
    return worst


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=21, help="runs per measurement for the median (default 21)")
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS), choices=ROBOTS, metavar="NAME")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the tables to FILE (markdown)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    warnings.simplefilter("ignore", InitialStateWarning)
    command = " ".join(["python", "benchmarks/integration_speed.py", *(argv if argv is not None else sys.argv[1:])])
    lines = [f"`{command}` — {machine_facts()}; 1-minute load average {os.getloadavg()[0]:.2f} at the start.", "",
             f"Every form equals (a) to {check_agreement():.1e} (relative, 6177 samples).", "",
             f"dt = {DT:g} s, medians of {args.repeats} runs. Integration [ms] and its share of plan_time_s; "
             "first: at a sample count not seen before; plan / floor: plan_time_s with that form's integration, "
             f"over one batched RNEA pass (README claim: <= {FLOOR_CLAIM:g} on the ballbot).", "",
             "| robot | motion | method | N | plan [ms] | floor [ms] | library | (a) scipy | (b) banded/call "
             "| (b) banded/cached | first: library | first: (b) cached | plan / floor: library, (a), (b) call, "
             "(b) cached |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    rows = []
    for robot in args.robots:
        system = shapeplan.load(robot)
        for method in METHODS:  # warm-up: property verdicts, linearisation, first-call costs
            plan(system, paper_motion("line"), method, dt=DT)
        for motion in MOTIONS:
            for method in METHODS:
                r = row(system, robot, motion, method, args.repeats)
                rows.append(r)
                lib = r["forms_s"]["library"]
                cells = [f"{1e3 * s:.3f} ({100 * s / r['plan_s']:.1f} %)" for s in r["forms_s"].values()]
                passes = [(r["plan_s"] - lib + s) / r["floor_s"] for s in r["forms_s"].values()]
                lines.append(f"| {robot} | {motion} | {method} | {r['samples']} | {1e3 * r['plan_s']:.2f} "
                             f"| {1e3 * r['floor_s']:.2f} | " + " | ".join(cells)
                             + f" | {1e3 * r['first_s']['library']:.3f} | {1e3 * r['first_s']['(b) banded/cached']:.3f}"
                             + " | " + ", ".join(f"{x:.2f}" for x in passes) + " |")
                print(lines[-1], file=sys.stderr, flush=True)
    lines += ["", "Ratios over the library (median over the rows; min – max):", "",
              "| form | warm | first call |", "|---|---|---|"]
    for form in FORMS:
        warm = [r["forms_s"][form] / r["forms_s"]["library"] for r in rows]
        first = [r["first_s"][form] / r["first_s"]["library"] for r in rows] if form in rows[0]["first_s"] else None
        lines.append(f"| {form} | {statistics.median(warm):.2f} ({min(warm):.2f} – {max(warm):.2f}) | "
                     + (f"{statistics.median(first):.2f} ({min(first):.2f} – {max(first):.2f})" if first else "")
                     + " |")
    shares = [r["forms_s"]["library"] / r["plan_s"] for r in rows]
    lines += ["", f"The library's integration: {100 * statistics.median(shares):.1f} % of plan_time_s (median), "
              f"{100 * max(shares):.1f} % at most.", ""]
    imports = import_times(IMPORT_RUNS)
    base = imports[IMPORTS[0][0]]
    lines += [f"Import, whole process, {IMPORT_RUNS} runs interleaved, median:", "",
              "| python -c \"import ...\" | wall [s] | added [s] |", "|---|---|---|"]
    lines += [f"| {label} | {s:.3f} | {s - base:+.3f} |" for label, s in imports.items()]
    emit(lines, args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
