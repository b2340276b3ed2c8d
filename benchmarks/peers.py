"""shapeplan side by side with Crocoddyl (FDDP) on the same tracking tasks.

    python benchmarks/peers.py [--json] [--w-input W ...] [--repeats N] [--plan-repeats N] [--output FILE]

Tasks: the bundled ``cartpole3d`` and ``ballbot`` URDFs, the paper motions line, circle and
figure-8, dt = 0.01 s. For each task shapeplan plans (exact method) and Crocoddyl solves an
optimal-control problem over the same knots (the plan's time grid, pre- and post-actuation
included) from the plan's consistent initial state: FDDP, a cost on the output link's x/y
translation at every knot (weight ``--w-output``), a small input weight (``--w-input``; given
several, each task keeps the one whose solution has the lowest error) and a terminal balance
term (shape upright, shape at rest, external velocity that of the desired output at the end:
at rest for the line; the circle and figure-8 end moving). ``_peer_crocoddyl.py`` says exactly
how Crocoddyl models each robot: its own C++ forward dynamics where the System has no
coupling, a Python model of the reduced (coupled) dynamics through Pinocchio otherwise.

Crocoddyl 3.2.1 needs pin 4.0.0 (with pin 4.1.0 its forward dynamics silently drop gravity),
so it runs in its own virtual environment, built on the first run under
``$XDG_CACHE_HOME/shapeplan-peers/crocoddyl-3.2.1`` (default ``~/.cache``; ``--cache DIR``),
as a subprocess that imports nothing from the project: it gets the URDF path, the coupling
and actuation matrices and the task as arrays in an ``.npz`` file.

Both solutions are judged the same way, shapeplan's physical error: the solution's shape
trajectory ``q_s(t)`` with its time derivatives is put through the shape rows of the System's
dynamics (``M_sx q̈_x + M_ss q̈_s + h_s = 0``, the unactuated rows: they decide what the
output does), the output acceleration this produces is integrated twice from the desired
initial state, and the RMS distance to the desired output over the grid is the error [m].
For shapeplan that is the plan's own ``rmse_m`` (its true derivatives; the script checks that
its judgement reproduces it). Crocoddyl's solution is a sequence of knots, so its shape is
the quintic spline through its knot shapes, differentiated. Every row also checks that
Crocoddyl's accelerations at its knots equal the System's ``forward_dynamics`` at the same
states and inputs, and reports the error of Crocoddyl's own discrete state trajectory (what
its cost sees) beside the physical one. A last line measures what the Python model of the
coupled dynamics costs Crocoddyl: on cartpole3d line, where both of its models apply, the
solve with each and the largest difference between their solutions.

Times, in the same run, on one thread each (Crocoddyl's wheel has no multithreading; shapeplan
gets ``SHAPEPLAN_THREADS``, 1 unless set): shapeplan, the
median wall time of the ``plan()`` call over ``--plan-repeats`` runs after a warm-up;
Crocoddyl, the median wall time of building the problem and solving it over ``--repeats``
solves in its own process (the solve alone is shown too). The goal of the comparison:
shapeplan >= 10x faster at >= 50x lower error on every task. Exit code 0 when every task
meets it, 1 when one does not, 2 when Crocoddyl cannot be installed, 3 when its solve fails.
"""

from __future__ import annotations

import argparse
import builtins
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.interpolate import make_interp_spline

# One thread each unless SHAPEPLAN_THREADS says otherwise: the crocoddyl 3.2.1 wheel has no
# multithreading, and on a shared 2-core machine two threads are often slower than one.
os.environ.setdefault("SHAPEPLAN_THREADS", "1")
THREADS = int(os.environ["SHAPEPLAN_THREADS"])

import shapeplan  # noqa: E402 - reads SHAPEPLAN_THREADS when imported
from shapeplan.planning.planner import InitialStateWarning, evaluate_output, plan  # noqa: E402
from shapeplan.planning.trajectories import paper_motion  # noqa: E402
from machine import machine_facts  # noqa: E402  # benchmarks/machine.py (the script's folder is on sys.path)

ROBOTS = ("cartpole3d", "ballbot")
MOTIONS = ("line", "circle", "figure8")
DT = 0.01
CROCODDYL = "crocoddyl==3.2.1"
PIN = "pin==4.0.0"
PEER_SCRIPT = Path(__file__).resolve().with_name("_peer_crocoddyl.py")
#: The goal: shapeplan at least this much faster, and with at least this much lower error.
TARGET_SPEEDUP = 10.0
TARGET_ERROR_RATIO = 50.0


# ---------------------------------------------------------------------- judgement
def physical_rmse(system, t, qs, dqs, ddqs, y_desired, dy_desired) -> float:
    """RMS output error [m] that a shape trajectory produces through the System's dynamics.

    The planner's judgement (``ShapePlan.rmse_m``) computed from the shape alone: the shape
    rows ``M_sx q̈_x + M_ss q̈_s + h_s = 0`` give the external acceleration (``M_sx`` is square
    and invertible, ``h_s`` does not depend on ``q̇_x``: properties iv–v), ``ÿ = C_x q̈_x + C_s q̈_s``
    is integrated twice from ``(y_desired[0], dy_desired[0])``.

    Args:
        system: The System.
        t: Time grid [s], (N,).
        qs, dqs, ddqs: Shape trajectory and its time derivatives, (N, n_s) [rad], [rad/s], [rad/s^2].
        y_desired, dy_desired: Desired output and its velocity on ``t``, (N, p) [m], [m/s].
    """
    M_sx, M_ss, h_s = system.shape_coefficients(qs, dqs)
    rest = np.einsum("nij,nj->ni", M_ss, ddqs) + h_s
    ddqx = -np.linalg.solve(M_sx, rest[..., None])[..., 0]
    ydd = ddqx @ system.C_x.T + ddqs @ system.C_s.T
    return evaluate_output(t, ydd, y_desired, dy_desired)[2]


def spline_shape(t, qs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quintic spline through knot shapes ``qs`` (N, n_s) on ``t`` (N,): values, first and second derivatives."""
    spline = make_interp_spline(t, qs, k=5)
    return spline(t), spline(t, 1), spline(t, 2)


def terminal_reference(system, dy_end) -> tuple[np.ndarray, np.ndarray]:
    """Terminal balance term of the Crocoddyl problem: reference and weights on ``x = [q; q̇]``, each (2n,).

    Upright (``q_s = 0``), shape at rest (``q̇_s = 0``), external velocity that of the desired
    output at the end (``q̇_x = C_x⁻¹ ẏ_d(T)``, with ``q̇_s = 0``); ``q_x`` is free (the output
    cost tracks the position).
    """
    n, n_x = system.n, system.n_x
    x_ref = np.zeros(2 * n)
    x_ref[n : n + n_x] = np.linalg.solve(system.C_x, np.asarray(dy_end, float))
    weights = np.r_[np.zeros(n_x), np.ones(n - n_x), np.ones(n)]
    return x_ref, weights


# ---------------------------------------------------------------------- the peer's environment
def cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "shapeplan-peers"


def peer_python(cache: Path) -> Path:
    """The Python of Crocoddyl's virtual environment, created and filled on first use."""
    venv = cache / "crocoddyl-3.2.1"
    python = venv / "bin" / "python"
    probe = [str(python), "-c", "import crocoddyl, pinocchio; print(crocoddyl.__version__, pinocchio.__version__)"]
    if python.exists():
        found = subprocess.run(probe, capture_output=True, text=True)
        if found.returncode == 0 and found.stdout.split() == ["3.2.1", "4.0.0"]:
            return python
    print(f"building Crocoddyl's environment in {venv} (first run: a few minutes) ...", file=sys.stderr, flush=True)
    try:
        venv.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RuntimeError(f"cannot create {venv.parent} ({exc.strerror}); pass --cache DIR to build it elsewhere.")
    steps = ([sys.executable, "-m", "venv", "--clear", str(venv)],
             [str(python), "-m", "pip", "install", "-q", CROCODDYL, PIN, "numpy"], probe)
    for step in steps:
        done = subprocess.run(step, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"`{' '.join(step)}` failed:\n{done.stderr.strip()[-2000:]}\n"
                               f"Remove {venv} and rerun, or pass --cache DIR to build it elsewhere.")
    return python


# ---------------------------------------------------------------------- one task
def timed_plan(system, motion: str):
    """shapeplan's exact plan of a paper motion and the wall time of the ``plan()`` call [s]."""
    with warnings.catch_warnings():  # circle and figure-8 start moving: the plan's own state is the task's
        warnings.simplefilter("ignore", InitialStateWarning)
        start = time.perf_counter()
        p = plan(system, paper_motion(motion), "exact", dt=DT, motion=motion)
        return p, time.perf_counter() - start


def crocoddyl_task(system, p, args, w_input: float) -> dict:
    """The arrays ``_peer_crocoddyl.py`` reads (see its docstring)."""
    x_T, w_T = terminal_reference(system, p.dy_desired[-1])
    return dict(
        urdf=str(system.path), q_ref=system.to_configuration(np.zeros(system.n))[0], P=system.P, F=system.F,
        frame=system.output_link, axes=np.array(["xy".index(a) for a in system.output_axes]), dt=DT,
        y_ref=p.y_desired, x0=np.r_[p.q[0], p.dq[0]], x_terminal=x_T, w_terminal=w_T,
        w_output=args.w_output, w_input=w_input, integrator=args.integrator, max_iter=args.max_iter,
        repeats=args.repeats,
    )


def run_crocoddyl(python: Path, task: dict) -> dict:
    with tempfile.TemporaryDirectory(prefix="shapeplan-peers-") as tmp:
        task_file, result_file = Path(tmp) / "task.npz", Path(tmp) / "result.npz"
        np.savez(task_file, **task)
        done = subprocess.run([str(python), str(PEER_SCRIPT), str(task_file), str(result_file)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"the Crocoddyl solve failed (exit {done.returncode}):\n{done.stderr.strip()[-2000:]}")
        with np.load(result_file) as result:
            return {k: result[k] for k in result.files}


def measure(system, motion: str, python: Path, args) -> dict:
    """One task: shapeplan's plan and Crocoddyl's best solution over ``--w-input``, judged alike."""
    runs = [timed_plan(system, motion) for _ in range(args.plan_repeats)]
    p = runs[-1][0]
    shapeplan_s = statistics.median(w for _, w in runs)
    n = system.n
    best = None
    for w_input in args.w_input:
        croc = run_crocoddyl(python, crocoddyl_task(system, p, args, w_input))
        xs, us = croc["xs"], croc["us"]
        rmse = physical_rmse(system, p.t, *spline_shape(p.t, xs[:, system.n_x : n]), p.y_desired, p.dy_desired)
        if best is None or rmse < best[0]:
            best = (rmse, w_input, croc)
    rmse, w_input, croc = best
    xs, us = croc["xs"], croc["us"]
    ours = system.forward_dynamics(xs[:-1, :n], xs[:-1, n:], us)
    own = np.linalg.norm(xs[:, :n] @ system.C.T + system.y0 - p.y_desired, axis=1)
    return {
        "robot": system.name,
        "motion": motion,
        "shapeplan_s": shapeplan_s,
        "crocoddyl_s": float(np.median(croc["build_times"] + croc["solve_times"])),
        "shapeplan_rmse_m": p.rmse_m,
        "crocoddyl_rmse_m": rmse,
        "knots": int(p.t.size),
        "crocoddyl_solve_s": float(np.median(croc["solve_times"])),
        "crocoddyl_w_input": w_input,
        "crocoddyl_iterations": int(croc["iterations"]),
        "crocoddyl_converged": bool(croc["converged"]),
        "crocoddyl_dynamics": str(croc["dynamics"]),
        "crocoddyl_own_rmse_m": float(np.sqrt(np.mean(own**2))),
        "shapeplan_judged_rmse_m": physical_rmse(system, p.t, p.q_s, p.dq_s, p.ddq_s, p.y_desired, p.dy_desired),
        "dynamics_mismatch": float(np.abs(ours - croc["accelerations"]).max()),
        "crocoddyl_versions": str(croc["versions"]),
    }


def python_model_cost(python: Path, args) -> dict:
    """Crocoddyl's two models of the same robot (cartpole3d line): solve times [s] and largest state difference."""
    system = shapeplan.load("cartpole3d")
    p, _ = timed_plan(system, "line")
    task = crocoddyl_task(system, p, args, args.w_input[0])
    native = run_crocoddyl(python, task)
    reduced = run_crocoddyl(python, {**task, "reduced": True})
    return {
        "robot": "cartpole3d", "motion": "line",
        "native_solve_s": float(np.median(native["solve_times"])),
        "python_solve_s": float(np.median(reduced["solve_times"])),
        "max_state_difference": float(np.abs(native["xs"] - reduced["xs"]).max()),
    }


def meets_goal(row: dict) -> bool:
    return (row["crocoddyl_s"] >= TARGET_SPEEDUP * row["shapeplan_s"]
            and row["crocoddyl_rmse_m"] >= TARGET_ERROR_RATIO * row["shapeplan_rmse_m"])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    parser.add_argument("--repeats", type=int, default=3, help="Crocoddyl solves per task for the median (default 3)")
    parser.add_argument("--plan-repeats", type=int, default=10,
                        help="shapeplan plans per task for the median (default 10)")
    parser.add_argument("--max-iter", type=int, default=100, help="FDDP iteration limit (default 100)")
    parser.add_argument("--w-output", type=float, default=1e4, help="Crocoddyl's output weight [1/m^2] (default 1e4)")
    parser.add_argument("--w-input", type=float, nargs="+", default=[1e-3],
                        help="Crocoddyl's input weight; with several, each task keeps the one of lowest error "
                             "(default 1e-3)")
    parser.add_argument("--integrator", choices=("euler", "rk4"), default="euler",
                        help="Crocoddyl's integrator per knot (default euler, Crocoddyl's usual choice)")
    parser.add_argument("--robots", nargs="+", choices=ROBOTS, default=list(ROBOTS), help="robots (default both)")
    parser.add_argument("--motions", nargs="+", choices=MOTIONS, default=list(MOTIONS), help="motions (default all)")
    parser.add_argument("--cache", type=Path, default=None, help="folder of the peer's environment")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the table to FILE (markdown)")
    args = parser.parse_args(argv)
    for option, value in (("--repeats", args.repeats), ("--plan-repeats", args.plan_repeats),
                          ("--max-iter", args.max_iter)):
        if value < 1:
            parser.error(f"{option} must be at least 1")
    for option, values in (("--w-output", [args.w_output]), ("--w-input", args.w_input)):
        if not all(np.isfinite(v) and v > 0 for v in values):
            parser.error(f"{option} must be positive numbers")
    try:
        python = peer_python(args.cache or cache_root())
    except RuntimeError as exc:
        builtins.print(f"error: {exc}", file=sys.stderr)
        return 2
    rows = []
    for robot in args.robots:
        system = shapeplan.load(robot)
        timed_plan(system, "line")  # warm-up: property check, linearisation and first-call costs
        for motion in args.motions:
            try:
                rows.append(measure(system, motion, python, args))
            except RuntimeError as exc:  # the peer's own failure, with its stderr
                builtins.print(f"error: {robot} {motion}: {exc}", file=sys.stderr)
                return 3
            builtins.print(f"{robot} {motion}: done", file=sys.stderr, flush=True)
    try:
        overhead = python_model_cost(python, args)
    except RuntimeError as exc:
        builtins.print(f"error: cartpole3d line, Python model: {exc}", file=sys.stderr)
        return 3
    ok = all(meets_goal(r) for r in rows)
    if args.json:
        builtins.print(json.dumps({"tasks": rows, "python_model_cost": overhead}, indent=1))
        return 0 if ok else 1
    lines: list[str] = []

    def print(text: str = "") -> None:  # noqa: A001 - the table goes to stdout and, with --output, to a file
        builtins.print(text, flush=True)
        lines.append(text)

    command = " ".join(["python", "benchmarks/peers.py", *(argv if argv is not None else sys.argv[1:])])
    print(f"`{command}` — {machine_facts()}; peer: {rows[0]['crocoddyl_versions']}.")
    print()
    print(f"dt = {DT:g} s; shapeplan on {THREADS} thread(s), Crocoddyl on 1. shapeplan: exact plan, median wall "
          f"time of {args.plan_repeats} plan() calls. Crocoddyl: "
          f"FDDP ({args.integrator} knots, output weight {args.w_output:g}, at most {args.max_iter} iterations), "
          f"median of {args.repeats} builds + solves (solve alone in brackets); the input weight of lowest error "
          f"among {', '.join(f'{w:g}' for w in args.w_input)}. RMSE: the physical output error of each solution's "
          f"shape through the System's dynamics. Goal: >= {TARGET_SPEEDUP:g}x faster at >= "
          f"{TARGET_ERROR_RATIO:g}x lower error.")
    print()
    print("| robot | motion | knots | shapeplan [ms] | Crocoddyl [s] | speed-up | shapeplan RMSE [m] "
          "| Crocoddyl RMSE [m] | error ratio | input weight | FDDP iterations | |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        iters = f"{r['crocoddyl_iterations']}" + ("" if r["crocoddyl_converged"] else " (not converged)")
        print(f"| {r['robot']} | {r['motion']} | {r['knots']} | {1e3 * r['shapeplan_s']:.0f} "
              f"| {r['crocoddyl_s']:.2f} ({r['crocoddyl_solve_s']:.2f}) | {r['crocoddyl_s'] / r['shapeplan_s']:.0f}x "
              f"| {r['shapeplan_rmse_m']:.2g} | {r['crocoddyl_rmse_m']:.2g} "
              f"| {r['crocoddyl_rmse_m'] / r['shapeplan_rmse_m']:.2g}x | {r['crocoddyl_w_input']:g} | {iters} "
              f"| {'PASS' if meets_goal(r) else 'MISS'} |")
    print()
    models = sorted({f"{r['robot']}: {r['crocoddyl_dynamics']}" for r in rows})
    print(f"Crocoddyl models: {'; '.join(models)}. Checks over the rows: largest |q̈| difference between "
          "Crocoddyl's knots and the System's forward_dynamics at the same states and inputs "
          f"{max(r['dynamics_mismatch'] for r in rows):.1g} (rad/s^2 or m/s^2); largest difference between "
          "shapeplan's plan judged by this script and its own rmse_m "
          f"{max(abs(r['shapeplan_judged_rmse_m'] - r['shapeplan_rmse_m']) for r in rows):.1g} m. "
          "Crocoddyl's error on its own discrete state trajectory (what its cost sees) [m]: "
          + ", ".join(f"{r['robot']} {r['motion']} {r['crocoddyl_own_rmse_m']:.2g}" for r in rows) + ".")
    print()
    print(f"Cost of the Python model: on cartpole3d line, where both apply, FDDP solves in "
          f"{overhead['python_solve_s']:.2f} s with ReducedFwdDynamics against {overhead['native_solve_s']:.2f} s "
          f"with Crocoddyl's own DifferentialActionModelFreeFwdDynamics "
          f"({overhead['python_solve_s'] / overhead['native_solve_s']:.1f}x), for the same solution (states within "
          f"{overhead['max_state_difference']:.0e}).")
    if args.output is not None:
        args.output.write_text("<!-- Generated by benchmarks/peers.py; do not edit by hand. -->\n\n"
                               + "\n".join(lines) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
