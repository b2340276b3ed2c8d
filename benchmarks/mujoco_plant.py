"""What MuJoCo adds to the model: the tail error of ``simulate(..., engine="mujoco")`` per robot, motion and effect.

Every bundled robot on the paper motions it is documented with (exact plans, ``dt = 0.01`` s),
run three ways by :func:`shapeplan.loop.simulation.simulate` with its defaults (2 ms control,
the integral action on, the URDF's torque limits, three laps of a periodic motion, the whole
plan otherwise): on MuJoCo with the default contact (``FloorContact``), on MuJoCo with the
default contact and the robot loaded with ``rolling_resistance`` equal to its rolling friction
(the plan anticipates the resistance, the controller's model has it), on MuJoCo with
``rolling_friction=0``, and on the Pinocchio plant. Each cell is ``Rollout.tail_max_error_m``,
the largest output error over the last lap (periodic motions) or the last 20 % of the run;
the last column is the contact's ``max_slip_speed_m_s`` and ``drift_m`` from the rollout's
``extra``. A second table gives, for the robots on a contact, how much integral action the
loop needs on MuJoCo without and with the coefficient: the RMS and the peak over the same window
of ``Controller.integral_action``, its torque (the norm over the inputs) and its lean.

The effects, one at a time: rolling resistance is the table's first two columns; the others
change what ``simulate`` cannot set, MuJoCo's step and the contact's other ``FloorContact``
fields. Those runs call :func:`shapeplan.loop.mujoco.run.run` (``timestep=``, ``contact=``) with
the controller ``simulate`` builds (:class:`shapeplan.loop.controller.Controller`) from the plan's
first state, and judge the same window the same way. Not measured here, because no
public option reaches them: MuJoCo's RK4 for a free body, the commands turned back by the
measured heading, reading without ``mj_forward``, and drives about other axes.

    python benchmarks/mujoco_plant.py [--quick] [--fine] [--output FILE]

The default run (every row of the table at three laps, the effects on the ballbot) takes
about 6.5 minutes on a loaded 2-core machine. ``--quick`` keeps the ballbot circle and the
two-wheeler's line and runs one lap (a check in about 1.5 minutes; its numbers are one lap's,
not the committed ones); ``--fine`` adds rolling resistance measured at 0.25 ms steps, several
minutes more. Below the table, the published files the two free-body robots are twins of
(``tests/fixtures/published/``) run on MuJoCo as their twins do.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np

import shapeplan
from shapeplan.loop.controller import Controller
from shapeplan.loop.control import design_controllers
from shapeplan.loop.mujoco.run import run
from shapeplan.loop.mujoco.scene import ROLLING_FRICTION_M, FloorContact
from shapeplan.loop.simulation import simulate
from shapeplan.planning.planner import InitialStateWarning, plan
from shapeplan.planning.trajectories import paper_motion
from shapeplan.validation import simulation_steps
from machine import emit, machine_facts  # benchmarks/machine.py (the script's folder is on sys.path)

#: The table's rows: robot, motion.
ROWS = [("ballbot", "circle"), ("ballbot", "figure8"), ("wheeled_pendulum", "line"), ("cartpole", "line"),
        ("cartpole3d", "line"), ("cartpole3d", "circle")]
QUICK_ROWS = [("ballbot", "circle"), ("wheeled_pendulum", "line")]
#: The published files the bundled free-body robots are twins of: file, load options, the twin, its motion.
PUBLISHED = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "published"
TWINS = [(PUBLISHED / "ballbot_pybullet.urdf", {"actuated": ["ball_joint"]}, "ballbot", "circle"),
         (PUBLISHED / "wheeled_pendulum_gazebo.urdf", {}, "wheeled_pendulum", "line")]
CONTROL_PERIOD = 0.002


class Cases:
    """Robots, controllers and plans, each made once (per rolling-resistance coefficient [m])."""

    def __init__(self):
        self._systems, self._plans = {}, {}

    def system(self, name: str, rolling_resistance: float = 0.0, **options):
        """The System of a bundled robot or a file (``shapeplan.load``'s options), and its controllers."""
        if (name, rolling_resistance) not in self._systems:
            system = shapeplan.load(name, rolling_resistance=rolling_resistance, **options)
            self._systems[name, rolling_resistance] = (system, design_controllers(system))
        return self._systems[name, rolling_resistance]

    def plan(self, name: str, motion: str, rolling_resistance: float = 0.0):
        """The exact plan of ``motion`` for the robot ``system(name, rolling_resistance)`` loaded."""
        key = (name, motion, rolling_resistance)
        if key not in self._plans:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", InitialStateWarning)  # the circle starts moving, by design
                self._plans[key] = plan(self.system(name, rolling_resistance)[0], paper_motion(motion), motion=motion)
        return self._plans[key]


def on_simulate(cases: Cases, name: str, motion: str, laps: int, rolling_resistance: float = 0.0, **options) -> dict:
    """``simulate``'s tail error [m] and its contact measures for one robot and motion."""
    system, controllers = cases.system(name, rolling_resistance)
    planned = cases.plan(name, motion, rolling_resistance)
    duration = laps * planned.duration if planned.periodic else None
    rollout = simulate(system, planned, duration=duration, controllers=controllers, **options)
    return {"tail_m": rollout.tail_max_error_m, "balanced": rollout.balanced, **rollout.extra}


class RecordingController(Controller):
    """The controller ``simulate`` builds, keeping :attr:`Controller.integral_action` at every step."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.torques, self.leans = [], []

    def step_state(self, t, x):
        tau = super().step_state(t, x)
        torque, lean = self.integral_action
        self.torques.append(torque.copy())
        self.leans.append(lean.copy())
        return tau


def on_run(cases: Cases, name: str, motion: str, laps: int, *, timestep: float | None = None,
           contact: FloorContact | None = None, rolling_resistance: float = 0.0) -> dict:
    """The tail error [m] of the MuJoCo loop with ``timestep`` [s] and ``contact``, judged as ``simulate`` judges it,
    and the integral action over the same window: RMS and peak of its torque [N m] and of its lean [rad]."""
    system, controllers = cases.system(name, rolling_resistance)
    planned = cases.plan(name, motion, rolling_resistance)
    controller = RecordingController(system, planned, control_period=CONTROL_PERIOD, controllers=controllers)
    duration = laps * planned.duration if planned.periodic else float(planned.t[-1] - planned.t[0])
    steps = simulation_steps(duration, CONTROL_PERIOD)
    t0 = float(planned.t[0])
    done = run(system, controller, planned.q[0].copy(), planned.dq[0].copy(), None, 0.5, [], t0, steps,
               timestep=timestep, contact=contact)
    n = system.n
    T = t0 + CONTROL_PERIOD * np.arange(done.last + 1)
    error = np.linalg.norm(done.records[:, :n] @ system.C.T + system.y0 - planned.sample(T)["y"], axis=1)
    # the window of Rollout.tail_max_error_m: the last lap, else the last 20 % of the run
    start = T[-1] - planned.duration if planned.periodic else T[0] + 0.8 * (T[-1] - T[0])
    window = T[: len(controller.torques)] >= start  # the controller steps at every record but the last
    torque = np.linalg.norm(np.array(controller.torques)[window], axis=1)
    lean = np.linalg.norm(np.array(controller.leans)[window], axis=1)
    action = {"torque_rms": float(np.sqrt(np.mean(torque**2))), "torque_peak": float(torque.max()),
              "lean_rms": float(np.sqrt(np.mean(lean**2))), "lean_peak": float(lean.max())}
    return {"tail_m": float(error[T >= start].max()), "balanced": done.fell is None, "integral_action": action,
            **done.measures}


def mm(value: float) -> str:
    """A length [m] in millimetres, two significant digits (three below 1 µm, kept readable)."""
    return f"{value * 1e3:.2g} mm"


def table(cases: Cases, rows, laps: int) -> tuple[list[str], dict]:
    """The table's lines and its cells (robot, motion) → {"mujoco", "anticipated", "free", "pinocchio"}."""
    lines = ["| robot, motion | MuJoCo | MuJoCo, `rolling_resistance=1e-4` | `rolling_friction=0` "
             "| the Pinocchio plant | largest contact-point speed, drift | MuJoCo step |",
             "|---|---|---|---|---|---|---|"]
    cells = {}
    for name, motion in rows:
        mj = on_simulate(cases, name, motion, laps, engine="mujoco")
        rail = mj["contact"] is None
        anticipated = None if rail else on_simulate(cases, name, motion, laps, ROLLING_FRICTION_M, engine="mujoco")
        free = None if rail else on_simulate(cases, name, motion, laps, engine="mujoco", rolling_friction=0.0)
        pin_ = on_simulate(cases, name, motion, laps)
        cells[name, motion] = {"mujoco": mj, "anticipated": anticipated, "free": free, "pinocchio": pin_}
        planned = cases.plan(name, motion)
        label = f"{name} {motion}" + (f" ({laps} lap{'s' if laps > 1 else ''})" if planned.periodic else "")
        contact = ("(a rail: no contact)" if rail else
                   f"{mj['max_slip_speed_m_s'] * 1e3:.2g} mm/s, {mm(mj['drift_m'])}")
        lines.append(f"| {label} | {mm(mj['tail_m'])} | {'—' if rail else mm(anticipated['tail_m'])} "
                     f"| {'—' if rail else mm(free['tail_m'])} "
                     f"| {mm(pin_['tail_m'])} | {contact} | {mj['timestep_s'] * 1e3:g} ms"
                     f"{' (RK4)' if rail else ''} |")
    return lines, cells


def integral_action(cases: Cases, cells: dict, laps: int) -> list[str]:
    """Two rows per robot on a contact: the integral action on MuJoCo without and with the coefficient."""
    lines = ["| robot, motion | the System's `rolling_resistance` | tail error | integral-action torque, RMS "
             "(peak) | integral-action lean, RMS (peak) |", "|---|---|---|---|---|"]
    for (name, motion), c in cells.items():
        if c["free"] is None:
            continue
        for mu in (0.0, ROLLING_FRICTION_M):
            done = on_run(cases, name, motion, laps, contact=FloorContact(), rolling_resistance=mu)
            a = done["integral_action"]
            lines.append(f"| {name} {motion} | {mu:g} m | {mm(done['tail_m'])} "
                         f"| {a['torque_rms'] * 1e3:.2g} mN·m ({a['torque_peak'] * 1e3:.2g} mN·m) "
                         f"| {a['lean_rms'] * 1e3:.2g} mrad ({a['lean_peak'] * 1e3:.2g} mrad) |")
    return lines


def twins(cases: Cases, cells: dict, laps: int) -> str:
    """A line: each published file's MuJoCo tail error next to its bundled twin's."""
    parts = []
    for path, options, twin, motion in TWINS:
        if (twin, motion) not in cells:
            continue
        cases.system(str(path), **options)
        mine = on_simulate(cases, str(path), motion, laps, engine="mujoco")
        parts.append(f"`{path.relative_to(PUBLISHED.parents[2])}` {motion} {mm(mine['tail_m'])} "
                     f"(the bundled {twin}: {mm(cells[twin, motion]['mujoco']['tail_m'])})")
    return "The published files, on MuJoCo with the default contact: " + "; ".join(parts) + "." if parts else ""


def effects(cases: Cases, cells: dict, laps: int, fine: bool) -> list[str]:
    """One row per effect: the run it changes, what changed, the tail error and the difference."""
    free = FloorContact(rolling=0.0)
    default = FloorContact()
    circle, figure8 = ("ballbot", "circle"), ("ballbot", "figure8")
    base = cells[circle]["free"]["tail_m"]
    lines = ["| effect | run | tail error | against |", "|---|---|---|---|"]

    def row(effect: str, case, what: str, result: dict, against: float, against_label: str):
        lines.append(f"| {effect} | {case[0]} {case[1]}, {what} | {mm(result['tail_m'])} "
                     f"| {against_label} {mm(against)} ({(result['tail_m'] - against) * 1e3:+.2g} mm) |")

    # rolling resistance: the table's two MuJoCo columns
    for case, c in cells.items():
        if c["free"] is not None:
            row("rolling resistance", case, "rolling 1e-4 m, 1 ms", c["mujoco"], c["free"]["tail_m"], "rolling 0:")
    for case, c in cells.items():  # the same, planned for and modelled by the controller
        if c["free"] is not None:
            row("rolling resistance, anticipated", case, "rolling 1e-4 m, `rolling_resistance=1e-4`, 1 ms",
                c["anticipated"], c["free"]["tail_m"], "rolling 0:")
    # the step: semi-implicit Euler, first order
    for h in (0.0005, 0.00025):
        row("the step", circle, f"rolling 0, {h * 1e3:g} ms", on_run(cases, *circle, laps, timestep=h, contact=free),
            base, "1 ms:")
    row("the step, with rolling resistance", circle, "rolling 1e-4 m, 0.5 ms",
        on_run(cases, *circle, laps, timestep=0.0005, contact=default), cells[circle]["mujoco"]["tail_m"], "1 ms:")
    if fine:  # rolling resistance where the step's own error is a quarter of 1 ms's
        for case in (c for c in cells if cells[c]["free"] is not None):
            rolls = on_run(cases, *case, laps, timestep=0.00025, contact=free)
            row("rolling resistance", case, "rolling 1e-4 m, 0.25 ms",
                on_run(cases, *case, laps, timestep=0.00025, contact=default), rolls["tail_m"], "rolling 0, 0.25 ms:")
    if figure8 in cells:
        row("a softer friction constraint", figure8, "rolling 1e-4 m, `impratio` 1",
            on_run(cases, *figure8, laps, contact=replace(default, impratio=1.0)), cells[figure8]["mujoco"]["tail_m"],
            "`impratio` 10:")
    row("a stiffer contact", circle, "rolling 0, `solref` 2 ms",
        on_run(cases, *circle, laps, contact=replace(free, timeconst=0.002)), base, "4 ms:")
    lines.append("")
    depth = [f"{name} {motion}: sinks {c['mujoco']['max_contact_depth_m'] * 1e3:.2g} mm, turns about the vertical "
             f"up to {np.degrees(c['mujoco']['max_yaw_rad']):.2g}°"
             for (name, motion), c in cells.items() if c["free"] is not None]
    lines.append("Contact depth and spin, default contact: " + "; ".join(depth) + ".")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="the ballbot circle and the two-wheeler's line only, one lap (about 1.5 minutes)")
    parser.add_argument("--fine", action="store_true",
                        help="add rolling resistance measured at 0.25 ms steps (several minutes more)")
    parser.add_argument("--output", type=Path, metavar="FILE", help="also write the report to FILE (markdown)")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    laps = 1 if args.quick else 3
    start = time.perf_counter()
    cases = Cases()
    table_lines, cells = table(cases, QUICK_ROWS if args.quick else ROWS, laps)
    twin_line = twins(cases, cells, laps)
    action_lines = integral_action(cases, cells, laps)
    effect_lines = effects(cases, cells, laps, args.fine)
    wall = time.perf_counter() - start
    argv_text = shlex.join(argv if argv is not None else sys.argv[1:])
    lines = [
        "<!-- Generated by benchmarks/mujoco_plant.py; do not edit by hand. -->",
        "",
        f"`python benchmarks/mujoco_plant.py {argv_text}`".replace(" `", "`") + f" — mujoco {mujoco.__version__}, "
        f"{machine_facts()}; 1-minute load average {load:.2f} at the start; {wall:.0f} s.",
        "",
        "Exact plans, `simulate` with its defaults (2 ms control, the integral action on, the URDF's torque limits), "
        f"{laps} lap{'s' if laps > 1 else ''} of a periodic motion, the whole plan otherwise. Each error is "
        "`Rollout.tail_max_error_m`: the largest output error over the last lap, or the last 20 % of the run. "
        "MuJoCo's default contact: `FloorContact()` (friction 1, torsional 0.005 m, rolling 1e-4 m, `solref` 4 ms, "
        "`impratio` 10).",
        "",
        *table_lines,
        "",
        *([twin_line, ""] if twin_line else []),
        "How much integral action the loop needs on MuJoCo's default contact, without and with the coefficient "
        f"in the System (`shapeplan.load(..., rolling_resistance={ROLLING_FRICTION_M:g})`: the plan anticipates the "
        "resistance and the controller's model has it), over the same window (`Controller.integral_action`: its "
        "torque, the norm over the inputs, and its lean offset):",
        "",
        *action_lines,
        "",
        "What each effect costs, one at a time (`shapeplan.loop.mujoco.run.run` with `timestep=` and `contact=`):",
        "",
        *effect_lines,
    ]
    emit(lines, args.output)
    balanced = all(r["balanced"] for c in cells.values() for r in c.values() if r is not None)
    return 0 if balanced else 1


if __name__ == "__main__":
    sys.exit(main())
