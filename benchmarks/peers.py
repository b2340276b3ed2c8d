"""shapeplan side by side with Crocoddyl (FDDP) on the same tracking tasks: solve time against solve time, one judge.

    python benchmarks/peers.py [--json] [--w-input W ...] [--w-terminal W ...] [--repeats N] [--plan-repeats N]
                               [--output FILE]

Tasks: the bundled ``cartpole3d`` and ``ballbot`` URDFs, the paper motions line, circle and
figure-8, dt = 0.01 s. For each task shapeplan plans (exact method) and Crocoddyl solves an
optimal-control problem over the same knots (the plan's time grid, pre- and post-actuation
included) from the plan's consistent initial state, set up as a Crocoddyl user at their best
would (``_peer_crocoddyl.py`` has every detail):

* RK4 knots (``IntegratedActionModelRK``, four stages), the input held over each step;
* a cost on the output link's x/y translation whose target per step is the desired output's
  mean over the step, less the lag RK4's stage quadrature leaves with a constant target
  (:func:`step_targets`: ``(dt²/12) ÿ_d``, 0.9–2.4 μm here, which is otherwise the whole of
  Crocoddyl's error; the error with the plain means is reported too);
* a terminal cost on the reference's own end state (the exact plan's: leaning on the circle and
  figure-8, at rest after the line);
* input and terminal weights chosen with the judge below: every pair of ``--w-input`` ×
  ``--w-terminal`` is solved once, the task keeps the pair of lowest rollout RMSE;
* FDDP's own stopping threshold (``--th-stop``, 1e-9) and at most ``--max-iter`` iterations;
  for reference, the same task on Euler knots (Crocoddyl's usual default, aimed at the knot
  values, its weights chosen the same way) is solved and judged too;
* C++ dynamics on both robots: ``DifferentialActionModelFreeFwdDynamics``; on the ballbot the
  rolling couplings are folded into the tree (the ball's joints locked, its rolling inertia as
  ``armature``: exact, checked at every knot). Only the actuation is a Python callback
  (Crocoddyl has no fixed-base underactuated class); what its callbacks cost a solve is priced
  against ``ActuationModelFull``, and what a Python action model of the coupled dynamics would
  cost is measured on the ballbot's line against the C++ one.

**Time, solve against solve.** shapeplan: the median wall time of the ``plan()`` call over
``--plan-repeats`` runs after a warm-up (property check, linearisation and first calls cached:
what re-planning a robot costs). Crocoddyl: the problem is built once per task
(``crocoddyl_build_s``, reported, not counted), then ``--repeats`` times re-targeted (every
knot's target written into the built problem) and solved from the same cold start; the
headline ``crocoddyl_s`` is the median of re-target + solve, ``crocoddyl_solve_s`` the solve
alone. Both run on one thread: shapeplan gets ``SHAPEPLAN_THREADS`` (1 unless set), Crocoddyl
``OMP_NUM_THREADS=1`` (the 3.2.1 wheel links OpenMP but is built without Crocoddyl's own
multithreading: ``ShootingProblem.nthreads`` reads 2 and setting it only warns); each side's
CPU time per wall time is reported.

**One judge for both: the rollout.** Each method gives its own state at every knot and its own
input: shapeplan its exact plan's state and its continuous feed-forward (the quintic spline
through its inputs at the knots), Crocoddyl its knot states and the input it holds over each
step. The System's continuous dynamics are restarted at every knot from that method's state
and run over the step with that input (RK4, ``SUBSTEPS`` = 10 sub-steps); the output at the
sub-samples is compared with the desired output there. Reported: the RMS and largest
distance [m] (``*_rollout_rmse_m``, ``*_rollout_max_m``) and the largest per-step defect,
the distance between where a step's rollout ends and the method's next knot output
(``*_max_defect_m``); ``"judge": "rollout"``. shapeplan's exact plans reproduce their own
published ``rmse_m`` through it (the report shows both). Like for like, shapeplan's input is
also held constant over each step (at its mean there) and judged the same way
(``shapeplan_held_*``): both then hold their input over the step, as a controller at dt would.

The goal: shapeplan >= 10x faster at >= 50x lower rollout error, each with its own input, on
every task; the report says where it is missed, and how the like-for-like comparison comes out.
Exit code 0 when every task meets it, 1 when one does not, 2 when Crocoddyl cannot be installed
or the robot does not fit its side, 3 when its solve fails.

Crocoddyl 3.2.1 needs pin 4.0.0 (with pin 4.1.0 its forward dynamics silently drop gravity),
so it runs in its own virtual environment, built on the first run under
``$XDG_CACHE_HOME/shapeplan-peers/crocoddyl-3.2.1`` (default ``~/.cache``; ``--cache DIR``),
as a subprocess that imports nothing from the project: it gets the URDF path, the coupling
and actuation matrices and the task as arrays in an ``.npz`` file. Every row checks that
Crocoddyl's accelerations at its knots equal the System's ``forward_dynamics`` at the same
states and inputs.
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
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import make_interp_spline

# One thread each unless SHAPEPLAN_THREADS says otherwise: on a shared 2-core machine two
# threads are often slower than one, and Crocoddyl's wheel runs on one.
os.environ.setdefault("SHAPEPLAN_THREADS", "1")
THREADS = int(os.environ["SHAPEPLAN_THREADS"])

import shapeplan  # noqa: E402 - reads SHAPEPLAN_THREADS when imported
from shapeplan.planning.planner import InitialStateWarning, plan  # noqa: E402
from shapeplan.planning.trajectories import paper_motion  # noqa: E402
from machine import machine_facts  # noqa: E402  # benchmarks/machine.py (the script's folder is on sys.path)

ROBOTS = ("cartpole3d", "ballbot")
MOTIONS = ("line", "circle", "figure8")
DT = 0.01
#: RK4 sub-steps of the rollout judge per knot step.
SUBSTEPS = 10
CROCODDYL = "crocoddyl==3.2.1"
PIN = "pin==4.0.0"
PEER_SCRIPT = Path(__file__).resolve().with_name("_peer_crocoddyl.py")
#: The goal: shapeplan at least this much faster, and with at least this much lower error.
TARGET_SPEEDUP = 10.0
TARGET_ERROR_RATIO = 50.0
#: Crocoddyl's input and terminal weights tried per task: every pair is solved once and the
#: pair of lowest rollout RMSE is kept.
W_INPUT = (1e-7, 1e-5, 1e-3)
W_TERMINAL = (1e2, 1e5, 1e8)


# ---------------------------------------------------------------------- the judge
@dataclass(frozen=True)
class Rollout:
    """What the rollout judge measured for one method on one task.

    Attributes:
        rmse_m, max_m: RMS and largest distance between the rollout's output and the desired
            output over every sub-sample [m].
        max_defect_m: Largest distance between the output where a step's rollout ends and the
            method's own output at the next knot [m].
    """

    rmse_m: float
    max_m: float
    max_defect_m: float


def rollout(system, t, q, dq, inputs, desired, substeps: int = SUBSTEPS) -> Rollout:
    """Judge a knot trajectory: restart the System's continuous dynamics at every knot, one step each.

    Args:
        system: The System (``forward_dynamics(q, dq, tau)`` batched, output ``C q + y0``).
        t: Knot times [s], (N,).
        q, dq: The method's own state at the knots, (N, n) [rad or m], [rad/s or m/s].
        inputs: ``inputs(s)`` gives the method's input at the fraction ``s`` ∈ [0, 1] of every
            step, (N − 1, m) [N m or N]: a held input ignores ``s``.
        desired: ``desired(times)`` gives the desired output at ``times`` (K,), (K, p) [m].
        substeps: RK4 sub-steps per knot step; the output is compared at their starts and at the end.

    Returns:
        The :class:`Rollout`. Each step starts from the method's knot, so an error does not
        carry from one step to the next: what is measured is how far the method's own state and
        input, put through the true dynamics, stay from the desired output within every step.
    """
    t = np.asarray(t, float)
    q, dq = np.asarray(q, float), np.asarray(dq, float)
    step = np.diff(t)[:, None]
    h = step / substeps

    def f(s, qk, vk):
        return vk, system.forward_dynamics(qk, vk, inputs(s))

    qk, vk = q[:-1].copy(), dq[:-1].copy()
    outputs, times = [], []
    for j in range(substeps):
        s0 = j / substeps
        outputs.append(qk @ system.C.T + system.y0)
        times.append(t[:-1] + s0 * step[:, 0])
        k1q, k1v = f(s0, qk, vk)
        k2q, k2v = f(s0 + 0.5 / substeps, qk + 0.5 * h * k1q, vk + 0.5 * h * k1v)
        k3q, k3v = f(s0 + 0.5 / substeps, qk + 0.5 * h * k2q, vk + 0.5 * h * k2v)
        k4q, k4v = f(s0 + 1.0 / substeps, qk + h * k3q, vk + h * k3v)
        qk = qk + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        vk = vk + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    end = qk @ system.C.T + system.y0
    outputs.append(end[-1:])
    times.append(t[-1:])
    y = np.concatenate([np.stack(outputs[:-1], axis=1).reshape(-1, end.shape[1]), outputs[-1]])
    ts = np.concatenate([np.stack(times[:-1], axis=1).ravel(), times[-1]])
    error = np.linalg.norm(y - desired(ts), axis=1)
    defect = np.linalg.norm(end - (q[1:] @ system.C.T + system.y0), axis=1)
    return Rollout(float(np.sqrt(np.mean(error**2))), float(error.max()), float(defect.max()))


def continuous_input(t, tau):
    """shapeplan's feed-forward between its knots: the quintic spline through ``tau`` (N, m) on ``t`` (N,).

    Returns ``inputs(s)`` for :func:`rollout`: the input at ``t_k + s (t_k+1 − t_k)``, (N − 1, m).
    """
    spline = make_interp_spline(t, tau, k=5)
    return lambda s: spline(t[:-1] + s * np.diff(t))


def held_mean_input(t, tau):
    """shapeplan's input held constant over each step at its mean there, (N − 1, m), as ``inputs(s)``."""
    integral = make_interp_spline(t, tau, k=5).antiderivative()(t)
    mean = np.diff(integral, axis=0) / np.diff(t)[:, None]
    return lambda s: mean


def interval_means(trajectory, t) -> np.ndarray:
    """The desired output's mean over every step ``[t_k, t_k+1]``, (N − 1, p) [m] (Gauss–Legendre, 4 nodes)."""
    nodes, weights = np.polynomial.legendre.leggauss(4)
    mid, half = 0.5 * (t[1:] + t[:-1]), 0.5 * np.diff(t)
    times = (mid[:, None] + half[:, None] * nodes[None]).ravel()
    values = trajectory.evaluate(times, 0).reshape(t.size - 1, nodes.size, -1)
    return 0.5 * np.einsum("j,kjp->kp", weights, values)


def step_targets(trajectory, t) -> np.ndarray:
    """Constant targets per step whose RK4 cost is least on the desired output itself, (N − 1, p) [m].

    RK4's cost weighs a step's stages as Simpson's rule does, so it is ``∫ |y − c_k|²`` over the
    step. With ``c_k`` the step mean ``ȳ_k``, its minimiser is not ``y_d`` but ``y_d + (dt²/12) ÿ_d``
    (the cross term ``∫ (y_d − ȳ_k) δy`` keeps ``δẏ ẏ_d dt³/12`` per step; integrated by parts,
    ``−(dt²/12) ∫ δy ÿ_d``): 0.9–2.4 μm of lag at dt = 0.01 s on these motions, the whole error
    of a Crocoddyl solution aimed at the step means. ``c_k = ȳ_k − (dt/12)(ẏ_d(t_k+1) − ẏ_d(t_k))``
    (the step's mean ÿ_d) cancels it.
    """
    dy = trajectory.evaluate(t, 1)
    return interval_means(trajectory, t) - np.diff(t)[:, None] / 12 * np.diff(dy, axis=0)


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


class PeerError(RuntimeError):
    """Crocoddyl's side failed; ``code`` is its exit code (2: the robot does not fit it)."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code


def run_crocoddyl(python: Path, task: dict) -> dict:
    with tempfile.TemporaryDirectory(prefix="shapeplan-peers-") as tmp:
        task_file, result_file = Path(tmp) / "task.npz", Path(tmp) / "result.npz"
        np.savez(task_file, **task)
        env = {**os.environ, "OMP_NUM_THREADS": "1"}
        done = subprocess.run([str(python), str(PEER_SCRIPT), str(task_file), str(result_file)],
                              capture_output=True, text=True, env=env)
        if done.returncode != 0:
            raise PeerError(f"the Crocoddyl solve failed (exit {done.returncode}):\n{done.stderr.strip()[-2000:]}",
                            done.returncode)
        with np.load(result_file) as result:
            return {k: result[k] for k in result.files}


# ---------------------------------------------------------------------- one task
def timed_plan(system, motion: str):
    """shapeplan's exact plan of a paper motion and the wall and CPU time of the ``plan()`` call [s]."""
    with warnings.catch_warnings():  # circle and figure-8 start moving: the plan's own state is the task's
        warnings.simplefilter("ignore", InitialStateWarning)
        start, cpu = time.perf_counter(), time.process_time()
        p = plan(system, paper_motion(motion), "exact", dt=DT, motion=motion)
        return p, time.perf_counter() - start, time.process_time() - cpu


def crocoddyl_task(system, p, motion: str, args, weights, integrator: str = "rk4", **extra) -> dict:
    """The arrays ``_peer_crocoddyl.py`` reads (see its docstring); ``weights`` (K, 2) pairs ``(w_input, w_terminal)``.

    RK4 knots aim at :func:`step_targets`, Euler knots (whose cost is the knot's alone) at the
    desired output at the knot.
    """
    trajectory = paper_motion(motion)
    targets = step_targets(trajectory, p.t) if integrator == "rk4" else p.y_desired[:-1]
    task = dict(
        urdf=str(system.path), q_ref=system.to_configuration(np.zeros(system.n))[0], P=system.P, F=system.F,
        frame=system.output_link, axes=np.array(["xy".index(a) for a in system.output_axes]), dt=DT,
        targets=targets, y_final=p.y_desired[-1], x0=np.r_[p.q[0], p.dq[0]], x_terminal=np.r_[p.q[-1], p.dq[-1]],
        w_output=args.w_output, weights=np.atleast_2d(np.asarray(weights, float)), integrator=integrator,
        max_iter=args.max_iter, th_stop=args.th_stop, repeats=1, model="auto", passes=False,
    )
    task.update(extra)
    return task


def judge_crocoddyl(system, p, motion: str, xs, us) -> Rollout:
    """The rollout judge on a Crocoddyl solution: knot states ``xs`` (N, 2n), held inputs ``us`` (N − 1, m)."""
    n = system.n
    return rollout(system, p.t, xs[:, :n], xs[:, n:], lambda s: us, lambda ts: paper_motion(motion).evaluate(ts, 0))


def weight_search(system, p, motion: str, python: Path, args, integrator: str):
    found = run_crocoddyl(python, crocoddyl_task(system, p, motion, args, pairs, integrator))  # a solve per pair
    pairs = [(w_i, w_t) for w_i in args.w_input for w_t in args.w_terminal]
    found = run_crocoddyl(python, crocoddyl_task(system, p, motion, args, pairs, integrator))
    search = [(judge_crocoddyl(system, p, motion, xs, us).rmse_m, pair, int(it))
              for xs, us, pair, it in zip(found["xs"], found["us"], pairs, found["iterations"])]
    return search, min(search)[1]


def measure(system, motion: str, python: Path, args) -> dict:
    """One task: shapeplan's plan and Crocoddyl's best solution over the weight pairs, judged alike."""
    runs = [timed_plan(system, motion) for _ in range(args.plan_repeats)]
    p = runs[-1][0]
    shapeplan_s = statistics.median(r[1] for r in runs)
    desired = lambda ts: paper_motion(motion).evaluate(ts, 0)  # noqa: E731
    ours = rollout(system, p.t, p.q, p.dq, continuous_input(p.t, p.tau), desired)
    held = rollout(system, p.t, p.q, p.dq, held_mean_input(p.t, p.tau), desired)
    search, best = weight_search(system, p, motion, python, args, "rk4")
    other = {"other_targets": interval_means(paper_motion(motion), p.t)}
    croc = run_crocoddyl(python, crocoddyl_task(system, p, motion, args, [best], repeats=args.repeats, passes=True,
                                                **other))
    xs, us = croc["xs"][0], croc["us"][0]
    judged = judge_crocoddyl(system, p, motion, xs, us)
    plain = judge_crocoddyl(system, p, motion, croc["other_xs"], croc["other_us"])
    _, euler_best = weight_search(system, p, motion, python, args, "euler")
    euler = run_crocoddyl(python, crocoddyl_task(system, p, motion, args, [euler_best], "euler", repeats=args.repeats))
    euler_judged = judge_crocoddyl(system, p, motion, euler["xs"][0], euler["us"][0])
    n = system.n
    mismatch = system.forward_dynamics(xs[:-1, :n], xs[:-1, n:], us) - croc["accelerations"][0]
    knot_error = np.linalg.norm(xs[:, :n] @ system.C.T + system.y0 - p.y_desired, axis=1)
    retarget, solve, cpu = croc["retarget_times"][0], croc["solve_times"][0], croc["solve_cpu_times"][0]
    return {
        "robot": system.name,
        "motion": motion,
        "knots": int(p.t.size),
        "dt_s": DT,
        "judge": "rollout",
        "judge_substeps": SUBSTEPS,
        "shapeplan_s": shapeplan_s,
        "shapeplan_threads": THREADS,
        "shapeplan_cpu_per_wall": statistics.median(r[2] / r[1] for r in runs),
        "crocoddyl_s": float(np.median(retarget + solve)),
        "crocoddyl_solve_s": float(np.median(solve)),
        "crocoddyl_retarget_s": float(np.median(retarget)),
        "crocoddyl_build_s": float(croc["build_s"]),
        "crocoddyl_threads": 1,
        "crocoddyl_cpu_per_wall": float(np.median(cpu / solve)),
        "shapeplan_rmse_m": p.rmse_m,
        "shapeplan_rollout_rmse_m": ours.rmse_m,
        "shapeplan_rollout_max_m": ours.max_m,
        "shapeplan_max_defect_m": ours.max_defect_m,
        "shapeplan_held_rollout_rmse_m": held.rmse_m,
        "shapeplan_held_rollout_max_m": held.max_m,
        "shapeplan_held_max_defect_m": held.max_defect_m,
        "crocoddyl_rollout_rmse_m": judged.rmse_m,
        "crocoddyl_rollout_max_m": judged.max_m,
        "crocoddyl_max_defect_m": judged.max_defect_m,
        "crocoddyl_knot_rmse_m": float(np.sqrt(np.mean(knot_error**2))),
        "crocoddyl_step_mean_rollout_rmse_m": plain.rmse_m,
        "crocoddyl_integrator": "rk4",
        "crocoddyl_targets": "step mean less (dt^2/12) mean acceleration",
        "crocoddyl_w_output": args.w_output,
        "crocoddyl_w_input": best[0],
        "crocoddyl_w_terminal": best[1],
        "crocoddyl_weight_search": [{"w_input": w[0], "w_terminal": w[1], "rollout_rmse_m": e, "iterations": i}
                                    for e, w, i in search],
        "crocoddyl_iterations": int(croc["iterations"][0]),
        "crocoddyl_max_iter": args.max_iter,
        "crocoddyl_converged": bool(croc["converged"][0]),
        "crocoddyl_stop": float(croc["stop"][0]),
        "crocoddyl_th_stop": float(croc["th_stop"]),
        "crocoddyl_dynamics": str(croc["dynamics"]),
        "crocoddyl_actuation": "SelectedActuation (Python callback)",
        "crocoddyl_calc_s": float(croc["calc_s"]),
        "crocoddyl_calc_full_actuation_s": float(croc["calc_full_s"]),
        "crocoddyl_calcdiff_s": float(croc["calcdiff_s"]),
        "crocoddyl_calcdiff_full_actuation_s": float(croc["calcdiff_full_s"]),
        "crocoddyl_actuation_callbacks_s": actuation_callbacks(croc),
        "crocoddyl_euler_s": float(np.median(euler["retarget_times"][0] + euler["solve_times"][0])),
        "crocoddyl_euler_rollout_rmse_m": euler_judged.rmse_m,
        "crocoddyl_euler_max_defect_m": euler_judged.max_defect_m,
        "crocoddyl_euler_w_input": euler_best[0],
        "crocoddyl_euler_w_terminal": euler_best[1],
        "dynamics_mismatch": float(np.abs(mismatch).max()),
        "crocoddyl_versions": str(croc["versions"]),
    }


def actuation_callbacks(croc: dict) -> float:
    """What the Python actuation callbacks cost one solve [s]: its callbacks at the price per callback of a pass.

    The price of a ``calc`` (``calcDiff``) callback is the difference between a pass with the
    Python actuation and one with the C++ ``ActuationModelFull`` over the callbacks in the pass.
    """
    extra = np.maximum([croc["calc_s"] - croc["calc_full_s"], croc["calcdiff_s"] - croc["calcdiff_full_s"]], 0.0)
    return float(np.sum(croc["solve_calls"] * extra / np.maximum(croc["pass_calls"], 1)))


def python_model_cost(python: Path, args, weights) -> dict:
    """Crocoddyl's two models of the ballbot (line): solve times [s], iterations, largest state difference."""
    system = shapeplan.load("ballbot")
    p, _, _ = timed_plan(system, "line")
    task = crocoddyl_task(system, p, "line", args, [weights], repeats=args.repeats)
    native = run_crocoddyl(python, task)
    reduced = run_crocoddyl(python, {**task, "model": "python", "repeats": 1})
    return {
        "robot": "ballbot", "motion": "line", "w_input": weights[0], "w_terminal": weights[1],
        "native_dynamics": str(native["dynamics"]), "python_dynamics": str(reduced["dynamics"]),
        "native_solve_s": float(np.median(native["solve_times"])),
        "python_solve_s": float(np.median(reduced["solve_times"])),
        "native_iterations": int(native["iterations"][0]), "python_iterations": int(reduced["iterations"][0]),
        "max_state_difference": float(np.abs(native["xs"] - reduced["xs"]).max()),
    }


def error_ratio(row: dict, ours: str = "shapeplan_rollout_rmse_m") -> float:
    return row["crocoddyl_rollout_rmse_m"] / row[ours]


def meets_goal(row: dict) -> bool:
    """The goal on a task: >= TARGET_SPEEDUP faster at >= TARGET_ERROR_RATIO lower rollout error, own inputs."""
    return row["crocoddyl_s"] >= TARGET_SPEEDUP * row["shapeplan_s"] and error_ratio(row) >= TARGET_ERROR_RATIO


def times(x: float) -> str:
    """A ratio for people: ``"30x"``, ``"4.2x"``, ``"0.12x"``."""
    return f"{x:.0f}x" if x >= 10 else f"{x:.2g}x"


def span(values, fmt=".2g", unit: str = "") -> str:
    """``min–max`` of ``values`` (one value if they agree at this precision); ``fmt`` a format spec or a function."""
    show = fmt if callable(fmt) else (lambda v: format(v, fmt))
    low, high = show(min(values)), show(max(values))
    return (low if low == high else f"{low}–{high}") + unit


def report(rows: list[dict], overhead: dict, args, command: str) -> list[str]:
    """The markdown report: settings, the table, what it says, the checks."""
    r0 = rows[0]
    lines = [
        f"`{command}` — {machine_facts()}; peer: {r0['crocoddyl_versions']}.",
        "",
        "What each is for: shapeplan computes the exact output-tracking inverse of a shape-accelerated system "
        "(stable inversion); Crocoddyl is a general optimal-control solver that also takes constraints, contacts "
        f"and any cost. Same URDFs, knots (dt = {DT:g} s) and initial state, one thread each (CPU time per wall "
        f"time: shapeplan {span([r['shapeplan_cpu_per_wall'] for r in rows])}, Crocoddyl "
        f"{span([r['crocoddyl_cpu_per_wall'] for r in rows])}).",
        "",
        f"- **shapeplan**: exact plan; median wall time of {args.plan_repeats} warm `plan()` calls.",
        "- **Crocoddyl**: FDDP on RK4 knots, the input held over each step; C++ dynamics "
        "(`DifferentialActionModelFreeFwdDynamics`; the ballbot's rolling folded into armature), the actuation a "
        f"Python callback. Cost: output weight {args.w_output:g} on per-step targets (the step's mean, less the "
        "dt²/12 ÿ lag RK4's quadrature would leave), the reference's own end state in the terminal cost; input and "
        "terminal weights, from "
        f"{{{', '.join(f'{w:g}' for w in args.w_input)}}} × {{{', '.join(f'{w:g}' for w in args.w_terminal)}}}, "
        f"the pair of lowest rollout RMSE. Stopping threshold {args.th_stop:g}, at most {args.max_iter} iterations. "
        f"Time: median of {args.repeats} re-targets + solves of a problem built once (the build, in brackets, "
        "is not counted).",
        f"- **Judge**, the same for both: from each method's own state at every knot, the System's continuous "
        f"dynamics over the step with that method's own input ({SUBSTEPS} RK4 sub-steps), the output against the "
        "desired at every sub-sample. shapeplan's input is its continuous feed-forward; *both held*: shapeplan's "
        "held over each step too (its mean there), as Crocoddyl's is.",
        "",
        "| robot | motion | knots | shapeplan [ms] | Crocoddyl [s] (build) | speed-up | shapeplan RMSE [m] "
        "| Crocoddyl RMSE [m] | error ratio | both held: shapeplan RMSE [m] | both held: ratio "
        "| Crocoddyl weights (input, terminal) | FDDP iterations | goal |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        iters = f"{r['crocoddyl_iterations']}" + ("" if r["crocoddyl_converged"] else " (not converged)")
        lines.append(
            f"| {r['robot']} | {r['motion']} | {r['knots']} | {1e3 * r['shapeplan_s']:.1f} "
            f"| {r['crocoddyl_s']:.2f} ({r['crocoddyl_build_s']:.2f}) | {times(r['crocoddyl_s'] / r['shapeplan_s'])} "
            f"| {r['shapeplan_rollout_rmse_m']:.2g} | {r['crocoddyl_rollout_rmse_m']:.2g} | {times(error_ratio(r))} "
            f"| {r['shapeplan_held_rollout_rmse_m']:.2g} | {times(error_ratio(r, 'shapeplan_held_rollout_rmse_m'))} "
            f"| {r['crocoddyl_w_input']:g}, {r['crocoddyl_w_terminal']:g} | {iters} "
            f"| {'met' if meets_goal(r) else 'MISSED'} |")
    speedups = [r["crocoddyl_s"] / r["shapeplan_s"] for r in rows]
    ratios = [error_ratio(r) for r in rows]
    held = [error_ratio(r, "shapeplan_held_rollout_rmse_m") for r in rows]
    missed = [r for r in rows if not meets_goal(r)]
    share = [r["crocoddyl_actuation_callbacks_s"] / r["crocoddyl_solve_s"] for r in rows]
    cpp = [(r["crocoddyl_s"] - r["crocoddyl_actuation_callbacks_s"]) / r["shapeplan_s"] for r in rows]
    lines += [
        "",
        f"**What it says.** Solve against solve, shapeplan is {span(speedups, times)} faster "
        f"({span(cpp, times)} without the Python actuation's callbacks, {span(share, '.0%')} of Crocoddyl's "
        "solve). With "
        f"each method's own input its rollout error is {span(ratios, times)} lower: shapeplan's plans are "
        f"exact ({span([r['shapeplan_rollout_rmse_m'] for r in rows])} m), Crocoddyl's solutions hit their knots "
        f"({span([r['crocoddyl_knot_rmse_m'] for r in rows])} m RMS) and miss between them, where the input it "
        f"holds over a step cannot follow the motion ({span([r['crocoddyl_rollout_rmse_m'] for r in rows])} m). "
        + (f"When both hold their input over each step, Crocoddyl, which optimises that held input, is the more "
           f"accurate: shapeplan's error is then {span([1 / h for h in held], times)} Crocoddyl's "
           f"({span([r['shapeplan_held_rollout_rmse_m'] for r in rows])} m against "
           f"{span([r['crocoddyl_rollout_rmse_m'] for r in rows])} m)."
           if max(held) < 1 else
           f"When both hold their input over each step, shapeplan's error is {span(held, times)} lower "
           f"({span([r['shapeplan_held_rollout_rmse_m'] for r in rows])} m).")
        + f" The goal (>= {TARGET_SPEEDUP:g}x faster at >= {TARGET_ERROR_RATIO:g}x lower error) "
        + ("is met on every task." if not missed else
           "is missed on " + ", ".join(f"{r['robot']} {r['motion']} ({times(error_ratio(r))} lower error)"
                                       for r in missed) + "."),
        "",
        "**Checks.** shapeplan's plans through the judge, against their own published `rmse_m`: "
        + ", ".join(f"{r['robot']} {r['motion']} {r['shapeplan_rollout_rmse_m']:.2g} ({r['shapeplan_rmse_m']:.2g})"
                    for r in rows)
        + f" m. Largest per-step defect: shapeplan {max(r['shapeplan_max_defect_m'] for r in rows):.1g} m, held "
        f"{max(r['shapeplan_held_max_defect_m'] for r in rows):.1g} m, Crocoddyl "
        f"{max(r['crocoddyl_max_defect_m'] for r in rows):.1g} m. Crocoddyl's accelerations at its knots against "
        f"the System's `forward_dynamics` at the same states and inputs: within "
        f"{max(r['dynamics_mismatch'] for r in rows):.1g} (rad/s^2 or m/s^2). FDDP's stopping criterion at the "
        f"end: {span([r['crocoddyl_stop'] for r in rows], '.0e')}"
        f" (threshold {args.th_stop:g}). Re-targeting the built problem: "
        f"{span([1e3 * r['crocoddyl_retarget_s'] for r in rows], '.0f', ' ms')} of the Crocoddyl times. "
        + f"Aimed at the plain step means instead, Crocoddyl's error is "
        f"{span([r['crocoddyl_step_mean_rollout_rmse_m'] for r in rows])} m, the dt²/12 ÿ lag. On Euler knots "
        f"(aimed at the knot values, weights chosen the same way) Crocoddyl solves in "
        f"{span([r['crocoddyl_euler_s'] for r in rows], '.2f', ' s')} (shapeplan "
        f"{span([r['crocoddyl_euler_s'] / r['shapeplan_s'] for r in rows], times)} faster) at "
        f"{span([r['crocoddyl_euler_rollout_rmse_m'] for r in rows])} m: Euler's knots do not follow the "
        f"continuous dynamics (per-step defect up to {max(r['crocoddyl_euler_max_defect_m'] for r in rows):.1g} m). "
        + f"The weight pairs tried ({len(rows[0]['crocoddyl_weight_search'])} per task, every one in `--json`) span "
        + ", ".join(f"{r['robot']} {r['motion']} {span([s['rollout_rmse_m'] for s in r['crocoddyl_weight_search']])}"
                    for r in rows)
        + " m of rollout RMSE.",
        "",
        "**Crocoddyl's models.** " + "; ".join(sorted({f"{r['robot']}: {r['crocoddyl_dynamics']}" for r in rows}))
        + ". The actuation is a Python callback on both robots (no Crocoddyl class expresses a fixed-base robot "
        "with fewer inputs than joints), priced by the difference it makes to a pass over the knots against the C++ "
        "`ActuationModelFull` (every joint actuated, otherwise the same models), times the callbacks a solve makes: "
        + ", ".join(f"{r['robot']} {r['motion']} {1e3 * r['crocoddyl_actuation_callbacks_s']:.0f} ms of "
                    f"{1e3 * r['crocoddyl_solve_s']:.0f} (a calc pass {1e3 * r['crocoddyl_calc_s']:.0f} ms against "
                    f"{1e3 * r['crocoddyl_calc_full_actuation_s']:.0f}, calcDiff {1e3 * r['crocoddyl_calcdiff_s']:.0f} "
                    f"against {1e3 * r['crocoddyl_calcdiff_full_actuation_s']:.0f})" for r in rows)
        + f". A Python action model of the ballbot's coupled dynamics (ReducedFwdDynamics, what the rolling "
        f"needs when it cannot be folded) on the ballbot's line: FDDP solves in {overhead['python_solve_s']:.2f} s "
        f"against {overhead['native_solve_s']:.2f} s with the folded C++ model "
        f"({overhead['python_solve_s'] / overhead['native_solve_s']:.1f}x; {overhead['python_iterations']} and "
        f"{overhead['native_iterations']} iterations), states within {overhead['max_state_difference']:.0e}.",
    ]
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    parser.add_argument("--repeats", type=int, default=5,
                        help="Crocoddyl re-targets + solves per task for the median (default 5)")
    parser.add_argument("--plan-repeats", type=int, default=21,
                        help="shapeplan plans per task for the median (default 21)")
    parser.add_argument("--max-iter", type=int, default=100, help="FDDP iteration limit (default 100)")
    parser.add_argument("--th-stop", type=float, default=1e-9,
                        help="FDDP's stopping threshold (default 1e-9, Crocoddyl's own)")
    parser.add_argument("--w-output", type=float, default=1e4, help="Crocoddyl's output weight [1/m^2] (default 1e4)")
    parser.add_argument("--w-input", type=float, nargs="+", default=list(W_INPUT),
                        help="Crocoddyl's input weights; with --w-terminal, each task keeps the pair of lowest "
                             f"rollout error (default {' '.join(f'{w:g}' for w in W_INPUT)})")
    parser.add_argument("--w-terminal", type=float, nargs="+", default=list(W_TERMINAL),
                        help="Crocoddyl's weights on the reference's end state "
                             f"(default {' '.join(f'{w:g}' for w in W_TERMINAL)})")
    parser.add_argument("--robots", nargs="+", choices=ROBOTS, default=list(ROBOTS), help="robots (default both)")
    parser.add_argument("--motions", nargs="+", choices=MOTIONS, default=list(MOTIONS), help="motions (default all)")
    parser.add_argument("--cache", type=Path, default=None, help="folder of the peer's environment")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the table to FILE (markdown)")
    args = parser.parse_args(argv)
    for option, value in (("--repeats", args.repeats), ("--plan-repeats", args.plan_repeats),
                          ("--max-iter", args.max_iter)):
        if value < 1:
            parser.error(f"{option} must be at least 1")
    for option, values in (("--w-output", [args.w_output]), ("--w-input", args.w_input),
                           ("--w-terminal", args.w_terminal), ("--th-stop", [args.th_stop])):
        if not all(np.isfinite(v) and v > 0 for v in values):
            parser.error(f"{option} must be positive numbers")
    try:
        python = peer_python(args.cache or cache_root())
    except RuntimeError as exc:
        builtins.print(f"error: {exc}", file=sys.stderr)
        return 2
    rows = []
    try:
        for robot in args.robots:
            system = shapeplan.load(robot)
            timed_plan(system, "line")  # warm-up: property check, linearisation and first-call costs
            for motion in args.motions:
                rows.append(measure(system, motion, python, args))
                builtins.print(f"{robot} {motion}: done", file=sys.stderr, flush=True)
        ballbot_line = [r for r in rows if r["robot"] == "ballbot" and r["motion"] == "line"]
        overhead = python_model_cost(python, args, (ballbot_line[0]["crocoddyl_w_input"],
                                                    ballbot_line[0]["crocoddyl_w_terminal"]) if ballbot_line
                                     else (args.w_input[0], args.w_terminal[-1]))
    except PeerError as exc:  # the peer's own failure, with its stderr
        builtins.print(f"error: {exc}", file=sys.stderr)
        return 2 if exc.code == 2 else 3
    ok = all(meets_goal(r) for r in rows)
    if args.json:
        builtins.print(json.dumps({"tasks": rows, "python_model_cost": overhead}, indent=1))
        return 0 if ok else 1
    command = " ".join(["python", "benchmarks/peers.py", *(argv if argv is not None else sys.argv[1:])])
    lines = report(rows, overhead, args, command)
    builtins.print("\n".join(lines), flush=True)
    if args.output is not None:
        args.output.write_text("<!-- Generated by benchmarks/peers.py; do not edit by hand. -->\n\n"
                               + "\n".join(lines) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
