"""How fast the closed loop simulates, against the floor: a plain Python loop of ``pin.aba`` RK4 steps.

For every bundled robot, the paper circle planned on the nominal model (exact method) and
simulated for ``--duration`` seconds (default 60 s: three laps) by
:func:`shapeplan.loop.simulation.simulate` with its defaults (RK4 at 2 ms, zero-order hold, both
controllers and the disturbance estimate, the URDF's torque limits). Its ``sim_wall_s`` (the
simulation loop alone) is compared with the floor measured in the same run: a plain Python
loop of classical RK4 steps on the robot's Pinocchio model, four ``pin.aba`` calls per step
plus the stage arithmetic in numpy, as many steps as the simulation, each started from the
simulated state and inputs of that period (so the floor sees the same states, and no
controller, no coupling and no recording). On the ballbot and the wheeled pendulum, whose
ball or wheel turns with its carriage, the floor runs ABA on all of Pinocchio's joints and
ignores the coupling; the simulator runs ABA on the model with that body locked into
armature (``shapeplan.loop.plant._geared_model``), one joint per coordinate.

    python benchmarks/sim_speed.py [--repeats N] [--duration S] [--output FILE]

Medians over ``--repeats`` runs, the simulator and the floor interleaved run by run so that a
change of the machine's load affects both alike; the real-time factor is simulated time over
wall time. Target (issue 10 §1): the ballbot's 60 s circle in at most 1.2 s of loop. The
library is measured as it is; a MISS is a finding, not a failure of this script.
"""

from __future__ import annotations

import argparse
import os
import shlex
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

import shapeplan
from shapeplan.loop.control import design_controllers
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.loop.simulation import simulate
from shapeplan.planning.trajectories import paper_motion
from machine import emit, machine_facts  # benchmarks/machine.py (the script's folder is on sys.path)

MOTION = "circle"
#: The issue's target: the ballbot's 60 s circle within this loop wall time [s].
TARGET_ROBOT, TARGET_S = "ballbot", 1.2


def aba_floor(system, rollout, h: float) -> float:
    """Wall time [s] of a plain Python loop of RK4 steps, four ``pin.aba`` each, along ``rollout``."""
    model = system.model
    data = model.createData()
    Q = system.to_configuration(rollout.q[:-1])
    V = rollout.dq[:-1] @ system.P.T
    TAU = rollout.tau[:-1] @ (np.linalg.pinv(system.P).T @ system.F).T  # generalized forces, Pᵀ τ_full = F τ
    aba = pin.aba
    if model.nq == model.nv:
        def add(q, dv):
            return q + dv
    else:  # continuous joints: (cos, sin) configurations
        def add(q, dv):
            return pin.integrate(model, q, dv)
    start = time.perf_counter()
    for q, v, tau in zip(Q, V, TAU):
        a1 = aba(model, data, q, v, tau)
        v2 = v + 0.5 * h * a1
        a2 = aba(model, data, add(q, 0.5 * h * v), v2, tau)
        v3 = v + 0.5 * h * a2
        a3 = aba(model, data, add(q, 0.5 * h * v2), v3, tau)
        v4 = v + h * a3
        a4 = aba(model, data, add(q, h * v3), v4, tau)
        add(q, h / 6 * (v + 2 * v2 + 2 * v3 + v4))
        v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return time.perf_counter() - start


def measure(name: str, duration: float, repeats: int) -> dict:
    """Median loop wall times [s] of simulate() and of the ABA floor, interleaved run by run."""
    system = shapeplan.load(name)
    controllers = design_controllers(system)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InitialStateWarning)  # the circle starts moving, by design
        planned = plan(system, paper_motion(MOTION), motion=MOTION)
    h = 0.002
    sims, floors = [], []
    for _ in range(repeats):
        rollout = simulate(system, planned, duration=duration, control_period=h, controllers=controllers)
        sims.append(rollout.sim_wall_s)
        floors.append(aba_floor(system, rollout, h))
    return {"robot": name, "steps": rollout.t.size - 1, "sim_s": statistics.median(sims),
            "floor_s": statistics.median(floors), "balanced": rollout.balanced, "nv": system.model.nv, "n": system.n}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per measurement for the median (default 5)")
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time [s] (default 60: three laps)")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the table to FILE (markdown)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    if not args.duration > 0:
        parser.error("--duration must be positive")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    # a two-wheeler that steers runs its own plant in the plane (no ABA floor of one model): benchmarks/two_wheeler.py
    planar = [name for name in shapeplan.bundled_robots() if shapeplan.load(name).differential is None]
    rows = [measure(name, args.duration, args.repeats) for name in planar]
    argv_text = shlex.join(argv if argv is not None else sys.argv[1:])
    lines = [
        "<!-- Generated by benchmarks/sim_speed.py; do not edit by hand. -->",
        "",
        f"`python benchmarks/sim_speed.py {argv_text}`".replace(" `", "`") + f" — {machine_facts()}; "
        f"1-minute load average {load:.2f} at the start.",
        "",
        f"Paper circle, {args.duration:g} s simulated, RK4 at 2 ms with zero-order hold, both controllers and the "
        f"disturbance estimate; medians of {args.repeats} runs, simulator and floor interleaved. Real-time factor = "
        "simulated time / loop wall time. Floor: a plain Python loop of four `pin.aba` calls and numpy stage "
        "arithmetic per RK4 step along the same states.",
        "",
        "| robot | Pinocchio nv / coordinates | steps | `simulate` loop [s] | real-time factor | ABA floor [s] "
        "| floor's real-time factor | simulate / floor | target |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    missed = False
    for r in rows:
        target = "—"
        if r["robot"] == TARGET_ROBOT and abs(args.duration - 60.0) < 1e-9:
            ok = r["sim_s"] <= TARGET_S
            missed |= not ok
            target = f"{'PASS' if ok else 'MISS'} (≤ {TARGET_S:g} s)"
        lines.append(f"| {r['robot']} | {r['nv']} / {r['n']} | {r['steps']} | {r['sim_s']:.2f} "
                     f"| {args.duration / r['sim_s']:.0f}× | {r['floor_s']:.2f} | {args.duration / r['floor_s']:.0f}× "
                     f"| {r['sim_s'] / r['floor_s']:.2f} | {target} |")
    emit(lines, args.output)
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
