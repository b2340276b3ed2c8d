"""The Crocoddyl side of ``benchmarks/peers.py``: one output-tracking problem, built once, solved with FDDP.

Runs inside Crocoddyl's own virtual environment (crocoddyl 3.2.1, pin 4.0.0, numpy) and
imports neither shapeplan nor anything from the project: everything it knows comes from
the URDF and the task file the parent writes.

    python _peer_crocoddyl.py TASK.npz RESULT.npz

Task (``.npz``, arrays in SI units):

* ``urdf`` — path of the URDF, loaded with ``pinocchio.buildModelFromUrdf`` *without* mimic;
* ``q_ref`` (nq,), ``P`` (nv_full, n) — the robot's coordinates ``q`` (n,) as the project's
  System defines them: Pinocchio configuration ``q_full = q_ref + P q`` and velocity
  ``v_full = P q̇`` (every joint of these models is 1-DoF revolute or prismatic, so the map is
  linear; any other joint is refused). ``P`` carries the constant couplings (the ballbot's
  ``<mimic>`` rolling: ball angle = ball travel / radius) and the change of coordinates;
* ``F`` (n, m) — actuation: generalized force ``F u`` for inputs ``u`` (m,) [N m] or [N];
* ``frame``, ``axes`` — the output link's frame name and the world axes tracked (0 = x, 1 = y);
* ``dt`` [s]; ``targets`` (N − 1, p) [m], the output target of each running knot (the parent
  chooses them, see ``peers.py``); ``y_final`` (p,) [m], the terminal knot's; optionally
  ``other_targets`` (N − 1, p), solved once more after the rest with the last weights;
* ``x0`` (2n,) — initial state ``[q; q̇]``; ``x_terminal`` (2n,) — the reference's own end state;
* ``w_output`` [1/m²]; ``weights`` (K, 2) — pairs ``(w_input, w_terminal)``, each solved in
  turn on the same built problem (re-weighted); ``integrator`` (``"rk4"``:
  ``IntegratedActionModelRK`` with four stages, or ``"euler"``), the input held constant over
  each step either way; ``max_iter``, ``th_stop`` (FDDP's stopping threshold), ``repeats``
  (solves per weight pair);
* ``model`` — ``"auto"`` (C++ dynamics wherever they are exact, below) or ``"python"`` (the
  Python action model, to measure what it costs); ``passes`` — also time one ``calc`` and one
  ``calcDiff`` pass over the knots with the Python actuation and with ``ActuationModelFull``
  (every joint actuated: the same models, C++ throughout), and count the actuation callbacks
  in a pass and in a solve, which together price the callbacks a solve makes.

**Coordinates.** Crocoddyl works on Pinocchio's own joint coordinates. The joints that carry
a ``<mimic>`` tag are followers; the others, ``r``, are the solver's configuration:
``r = q_ref,r + P_r q`` (``P_r`` the leading rows of ``P`` that belong to them, square and
invertible), so ``v_full = G ṙ`` with ``G = P P_r⁻¹`` and the inputs act through
``F_r = P_r⁻ᵀ F``. Results are converted back to the System's ``q``.

**Dynamics, in C++ wherever Crocoddyl can hold them.**
``DifferentialActionModelFreeFwdDynamics`` (Pinocchio's ABA, in C++) on ``StateMultibody``:

* with no follower (``cartpole3d``), on the URDF's tree itself;
* with followers (the ballbot's rolling ball), on the tree with the followers locked
  (``pinocchio.buildReducedModel``), when the reduced dynamics ``Gᵀ M_full G``,
  ``Gᵀ h_full`` equal that tree's plus a constant diagonal inertia: then the difference is
  Crocoddyl's ``armature`` (C++ too: CRBA, Cholesky). On the ballbot it is: its ball is a
  uniform sphere centred on its joints, so the rolling adds ``I/r²`` = 1.554 kg to the ball's
  translation and nothing else (checked here at seeded random states to 1e-9, and by the parent
  against the System's forward dynamics at every knot of the solution).

Where that check fails the robot gets :class:`ReducedFwdDynamics`, a Python
``DifferentialActionModelAbstract`` on ``StateVector(2n)`` computing
``Gᵀ M_full G r̈ = F_r u − Gᵀ h_full`` with Pinocchio's ``crba``, ``nonLinearEffects`` and
``computeRNEADerivatives`` and the same costs by hand (Gauss–Newton Hessians, as Crocoddyl's
residual costs have them): exact, but every stage calls Python. ``model = "python"`` forces it.

**The actuation is Python on both robots**: Crocoddyl has no actuation class for a fixed-base
robot with fewer inputs than joints (``ActuationModelFloatingBase`` needs a free-flyer root),
so :class:`SelectedActuation` writes ``τ = F_r u`` in one callback per stage (its derivative,
constant, is set once). ``passes`` measures what that callback costs against the C++
``ActuationModelFull``.

**The problem.** ``N − 1`` running knots (step ``dt``) and a terminal knot. Running cost
``½ w_output |y(r) − target_k|² + ½ w_input |u|²`` integrated over the step by the
integrator, ``y`` the output frame's world translation on ``axes``
(``ResidualModelFrameTranslation``, ``ResidualModelControl``); terminal cost
``½ w_output |y − y_final|² + ½ w_terminal |x ⊖ x_terminal|²`` (``ResidualModelState``) on
the joint state. ``SolverFDDP`` from ``xs = x0`` at every knot and ``us = 0`` (the upright
equilibrium input), until its stopping criterion falls below ``th_stop`` or ``max_iter``.

**Timing.** The problem and the solver are built once (``build_s``). Then, for each weight
pair, ``repeats`` times: re-target — write the task's targets into every knot's residuals, as
a user re-planning on a built problem does (``retarget_times``) — and solve from the same cold
start (``solve_times``). Wall and process CPU time are both recorded, so the parent can show that
the solve runs on one thread (the 3.2.1 wheel is built without Crocoddyl's multithreading:
``ShootingProblem.nthreads`` reads 2 and setting it only warns; ``OMP_NUM_THREADS=1`` is set
for Pinocchio).

Result (``.npz``), one entry per weight pair: ``xs`` (K, N, 2n) and ``us`` (K, N − 1, m) in
the System's coordinates, ``accelerations`` (K, N − 1, n) (the model's q̈ at each running
knot), ``iterations``, ``converged`` (FDDP's stopping test met), ``stop``, ``cost`` (K,),
``retarget_times``, ``solve_times``, ``solve_cpu_times`` (K, repeats) [s]; once: ``build_s``,
``th_stop``, ``dynamics``, ``armature`` (n,), ``versions``; with ``other_targets`` the same
per-solution keys prefixed ``other_`` (one solution); with ``passes``: ``calc_s``,
``calc_full_s``, ``calcdiff_s``, ``calcdiff_full_s`` [s], ``pass_calls`` and ``solve_calls``
(2,): the actuation's ``calc`` and ``calcDiff`` callbacks in one pass of each and in the last solve.
"""

from __future__ import annotations

import os
import sys
import time
import xml.etree.ElementTree as ET

os.environ.setdefault("OMP_NUM_THREADS", "1")

import crocoddyl  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

#: Relative tolerance of the check that the followers fold into an armature.
FOLD_TOL = 1e-9


class Coordinates:
    """The solver's joint coordinates ``r`` (the joints without ``<mimic>``) and the System's ``q``."""

    def __init__(self, model, task):
        root = ET.parse(str(task["urdf"])).getroot()
        self.followers = [j.get("name") for j in root.iter("joint") if j.find("mimic") is not None]
        self.kept = [name for name in model.names[1:] if name not in self.followers]
        self.idx = np.array([model.joints[model.getJointId(name)].idx_v for name in self.kept])
        P = task["P"]
        self.n = P.shape[1]
        self.P_r = P[self.idx]
        if self.P_r.shape != (self.n, self.n) or np.linalg.matrix_rank(self.P_r) < self.n:
            raise ValueError(f"the joints without <mimic> ({', '.join(self.kept)}) do not determine the "
                             f"System's {self.n} coordinates")
        self.P_r_inv = np.linalg.inv(self.P_r)
        self.G = P @ self.P_r_inv
        self.q_ref = task["q_ref"]
        self.r_ref = task["q_ref"][self.idx]
        self.F_r = self.P_r_inv.T @ task["F"]

    def to_joint(self, x):
        """System state(s) ``[q; q̇]`` (..., 2n) to joint state(s) ``[r; ṙ]``."""
        q, v = x[..., : self.n], x[..., self.n :]
        return np.concatenate([self.r_ref + q @ self.P_r.T, v @ self.P_r.T], axis=-1)

    def to_system(self, x):
        r, v = x[..., : self.n], x[..., self.n :]
        return np.concatenate([(r - self.r_ref) @ self.P_r_inv.T, v @ self.P_r_inv.T], axis=-1)

    def full(self, r, v):
        """The full tree's configuration and velocity at joint state ``(r, ṙ)``."""
        return self.q_ref + self.G @ (r - self.r_ref), self.G @ v


def symmetric(M):
    return np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle


def folded_model(model, coords: Coordinates):
    """The tree with the followers locked and the armature that makes it exact, or ``None``."""
    if not coords.followers:
        return model, np.zeros(coords.n)
    locked = pin.buildReducedModel(model, [model.getJointId(n) for n in coords.followers], coords.q_ref)
    if list(locked.names[1:]) != coords.kept:
        return None
    full_data, locked_data = model.createData(), locked.createData()
    rng = np.random.default_rng(0)
    armatures = []
    for _ in range(5):
        r, v = coords.r_ref + rng.normal(size=coords.n), rng.normal(size=coords.n)
        qf, vf = coords.full(r, v)
        M = coords.G.T @ symmetric(pin.crba(model, full_data, qf)) @ coords.G
        M_locked = symmetric(pin.crba(locked, locked_data, r))
        h = coords.G.T @ pin.nonLinearEffects(model, full_data, qf, vf)
        h_locked = pin.nonLinearEffects(locked, locked_data, r, v)
        extra = M - M_locked
        scale = np.abs(M).max()
        if (np.abs(extra - np.diag(np.diag(extra))).max() > FOLD_TOL * scale
                or np.abs(h - h_locked).max() > FOLD_TOL * max(np.abs(h).max(), 1.0)):
            return None
        armatures.append(np.diag(extra))
    armature = np.mean(armatures, axis=0)
    if np.abs(np.array(armatures) - armature).max() > FOLD_TOL * np.abs(armature).max():
        return None  # not constant
    return locked, armature


class SelectedActuation(crocoddyl.ActuationModelAbstract):
    """Fixed-base underactuation: joint torques ``F u`` for a constant matrix ``F`` (nv, m).

    ``∂τ/∂u = F`` is written once into each data; ``calcDiff`` then has nothing to do. ``calls``
    counts the callbacks (``calc``, ``calcDiff``), to price them.
    """

    def __init__(self, state, F):
        crocoddyl.ActuationModelAbstract.__init__(self, state, F.shape[1])
        self.F = np.ascontiguousarray(F)
        self.calls = np.zeros(2, dtype=int)

    def calc(self, data, x, u=None):
        self.calls[0] += 1
        if u is not None:
            data.tau[:] = self.F @ u

    def calcDiff(self, data, x, u=None):
        self.calls[1] += 1

    def createData(self):
        data = crocoddyl.ActuationModelAbstract.createData(self)
        data.dtau_du[:] = self.F
        return data


class ReducedFwdDynamics(crocoddyl.DifferentialActionModelAbstract):
    """Forward dynamics of ``v_full = G ṙ`` on the full tree, with the same costs, in Python."""

    def __init__(self, model, coords: Coordinates, task, target, terminal=False):
        self.n = coords.n
        self.m = coords.F_r.shape[1]
        crocoddyl.DifferentialActionModelAbstract.__init__(self, crocoddyl.StateVector(2 * self.n), self.m, 0)
        self.model = model
        self.coords = coords
        self.frame = model.getFrameId(str(task["frame"]))
        self.axes = task["axes"].astype(int)
        self.target = np.asarray(target, float)
        self.w_y = float(task["w_output"])
        self.terminal = terminal
        self.w_u = 0.0  # set by Problem.reweight
        self.w_T = 0.0
        self.x_T = coords.to_joint(task["x_terminal"])

    def createData(self):
        data = crocoddyl.DifferentialActionModelAbstract.createData(self)
        data.pin = self.model.createData()
        return data

    def calc(self, data, x, u=None):
        if u is None or self.terminal:
            u = np.zeros(self.m)
        G = self.coords.G
        qf, vf = self.coords.full(x[: self.n], x[self.n :])
        M = G.T @ symmetric(pin.crba(self.model, data.pin, qf)) @ G
        h = G.T @ pin.nonLinearEffects(self.model, data.pin, qf, vf)
        data.M_red = M
        data.xout[:] = np.linalg.solve(M, self.coords.F_r @ u - h)
        pin.framesForwardKinematics(self.model, data.pin, qf)
        e = data.pin.oMf[self.frame].translation[self.axes] - self.target
        dx = x - self.x_T
        data.e = e
        data.cost = 0.5 * self.w_y * float(e @ e) + 0.5 * self.w_u * float(u @ u) + 0.5 * self.w_T * float(dx @ dx)

    def calcDiff(self, data, x, u=None):
        if u is None or self.terminal:
            u = np.zeros(self.m)
        n, G = self.n, self.coords.G  # Crocoddyl calls calc at (x, u) first: data.xout, M_red, e are current
        qf, vf = self.coords.full(x[:n], x[n:])
        dq, dv, _ = pin.computeRNEADerivatives(self.model, data.pin, qf, vf, G @ data.xout)
        Minv = np.linalg.inv(data.M_red)
        data.Fx[:, :n] = -Minv @ (G.T @ dq @ G)
        data.Fx[:, n:] = -Minv @ (G.T @ dv @ G)
        data.Fu[:] = Minv @ self.coords.F_r
        pin.computeJointJacobians(self.model, data.pin, qf)
        J = pin.getFrameJacobian(self.model, data.pin, self.frame, pin.LOCAL_WORLD_ALIGNED)[:3][self.axes] @ G
        Lx = self.w_T * (x - self.x_T)
        Lx[:n] += self.w_y * (J.T @ data.e)
        data.Lx[:] = Lx
        Lxx = self.w_T * np.eye(2 * n)
        Lxx[:n, :n] += self.w_y * (J.T @ J)
        data.Lxx[:] = Lxx
        data.Lu[:] = self.w_u * u
        data.Luu[:] = self.w_u * np.eye(self.m)
        data.Lxu[:] = 0.0


class Problem:
    """The shooting problem of one task, with the handles to re-target it."""

    def __init__(self, model, coords: Coordinates, task, python: bool, actuation: str = "selected"):
        self.task = task
        self.coords = coords
        dt = float(task["dt"])
        targets, y_final = task["targets"], task["y_final"]
        self.axes = task["axes"].astype(int)
        folded = None if python else folded_model(model, coords)
        self.armature = np.zeros(coords.n)
        if folded is None:
            self.dynamics = "ReducedFwdDynamics (Python action model)"
            self.native = False

            def knot(target, terminal=False):
                return ReducedFwdDynamics(model, coords, task, target, terminal)
        else:
            tree, self.armature = folded
            self.native = True
            armature = np.array2string(self.armature, precision=4)
            self.dynamics = "DifferentialActionModelFreeFwdDynamics (C++)" + (
                f", followers {' '.join(coords.followers)} locked, armature {armature}" if coords.followers else "")
            self.state = crocoddyl.StateMultibody(tree)
            if actuation == "full":
                act = crocoddyl.ActuationModelFull(self.state)
            else:
                act = SelectedActuation(self.state, coords.F_r)
            self.actuation = act
            frame = tree.getFrameId(str(task["frame"]))
            x_T = coords.to_joint(task["x_terminal"])
            nu = act.nu

            def knot(target, terminal=False):
                state = self.state
                costs = crocoddyl.CostModelSum(state, nu)
                weights = np.zeros(3)
                weights[self.axes] = 1.0
                output = crocoddyl.ResidualModelFrameTranslation(state, frame, self.point(target), nu)
                costs.addCost("output", crocoddyl.CostModelResidual(
                    state, crocoddyl.ActivationModelWeightedQuad(weights), output), float(task["w_output"]))
                if terminal:
                    costs.addCost("state", crocoddyl.CostModelResidual(
                        state, crocoddyl.ResidualModelState(state, x_T, nu)), 1.0)  # weights: Problem.reweight
                else:
                    costs.addCost("input", crocoddyl.CostModelResidual(
                        state, crocoddyl.ResidualModelControl(state, nu)), 1.0)
                dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, act, costs)
                if np.any(self.armature):
                    dam.armature = self.armature
                return dam
        if str(task["integrator"]) == "rk4":
            def integrated(dam, step):
                return crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, step)
        else:
            integrated = crocoddyl.IntegratedActionModelEuler
        self.running = [integrated(knot(y), dt) for y in targets]
        self.terminal = integrated(knot(y_final, terminal=True), 0.0)
        self.problem = crocoddyl.ShootingProblem(coords.to_joint(task["x0"]), self.running, self.terminal)
        self.solver = crocoddyl.SolverFDDP(self.problem)
        self.solver.th_stop = float(task["th_stop"])
        self.outputs = [m.differential.costs.costs["output"].cost.residual for m in self.running] if self.native \
            else [m.differential for m in self.running]

    def point(self, target):
        p = np.zeros(3)
        p[self.axes] = target
        return p

    def retarget(self, targets, y_final, x_terminal):
        """Write new targets into the built problem (what re-planning on it costs)."""
        if self.native:
            for residual, y in zip(self.outputs, targets):
                residual.reference = self.point(y)
            costs = self.terminal.differential.costs.costs
            costs["output"].cost.residual.reference = self.point(y_final)
            costs["state"].cost.residual.reference = self.coords.to_joint(x_terminal)
        else:
            for dam, y in zip(self.outputs, targets):
                dam.target = np.asarray(y, float)
            self.terminal.differential.target = np.asarray(y_final, float)
            self.terminal.differential.x_T = self.coords.to_joint(x_terminal)

    def reweight(self, w_input, w_terminal):
        """Set the input and terminal weights of the built problem."""
        if self.native:
            for model in self.running:
                model.differential.costs.costs["input"].weight = float(w_input)
            self.terminal.differential.costs.costs["state"].weight = float(w_terminal)
        else:
            for dam in self.outputs:
                dam.w_u = float(w_input)
            self.terminal.differential.w_T = float(w_terminal)

    def solve(self):
        N = len(self.running) + 1
        x0 = self.problem.x0
        xs = [x0.copy() for _ in range(N)]
        us = [np.zeros(self.running[0].nu) for _ in range(N - 1)]
        return self.solver.solve(xs, us, int(self.task["max_iter"]), False)


def pass_time(problem, xs, us) -> tuple[float, float]:
    """Wall times of one ``calc`` and then one ``calcDiff`` over every knot [s]."""
    start = time.perf_counter()
    problem.calc(xs, us)
    middle = time.perf_counter()
    problem.calcDiff(xs, us)
    return middle - start, time.perf_counter() - middle


def pass_prices(built: "Problem", full: "Problem", xs, us, repeats: int = 7) -> dict:
    """Best pass times with the Python actuation and with ``ActuationModelFull``, measured in turn [s].

    Alternating the two keeps a load that comes and goes from landing on one of them only.
    """
    us_full = [built.coords.F_r @ u for u in us]
    calls = built.actuation.calls.copy()
    pass_time(built.problem, xs, us)
    pass_calls = built.actuation.calls - calls  # (calc, calcDiff) callbacks in one pass of each
    ours, theirs = [], []
    for _ in range(repeats):
        ours.append(pass_time(built.problem, xs, us))
        theirs.append(pass_time(full.problem, xs, us_full))
    (calc, diff), (calc_full, diff_full) = np.min(ours, axis=0), np.min(theirs, axis=0)
    return {"calc_s": calc, "calcdiff_s": diff, "calc_full_s": calc_full, "calcdiff_full_s": diff_full,
            "pass_calls": pass_calls}


def solution(built: Problem, coords: Coordinates) -> dict:
    """The solver's current solution in the System's coordinates, with the model's q̈ at its knots."""
    solver, problem = built.solver, built.problem
    xs, us = list(solver.xs), list(solver.us)
    problem.calc(xs, us)  # the datas then hold the solution, not a line-search trial
    # Euler keeps one differential data per knot, RK one per stage (the first is at the knot)
    stages = [d.differential if hasattr(d.differential, "xout") else d.differential[0] for d in problem.runningDatas]
    return {
        "xs": coords.to_system(np.array(xs)),
        "us": np.array(us),
        "accelerations": np.array([d.xout for d in stages]) @ coords.P_r_inv.T,
        "iterations": solver.iter,
        "converged": bool(solver.stop <= solver.th_stop),
        "stop": solver.stop,
        "cost": solver.cost,
    }


def main(argv) -> int:
    task_path, result_path = argv
    task = dict(np.load(task_path, allow_pickle=False))
    model = pin.buildModelFromUrdf(str(task["urdf"]))
    if model.nq != model.nv or any(j.nq != 1 for j in model.joints[1:]):
        print(f"{task['urdf']}: only 1-DoF revolute and prismatic joints are supported here", file=sys.stderr)
        return 2
    if task["P"].shape[0] != model.nv or task["q_ref"].shape != (model.nq,):
        print(f"{task['urdf']}: the task's coordinates (P {task['P'].shape}, q_ref {task['q_ref'].shape}) do not "
              f"fit this model (nq = {model.nq}, nv = {model.nv})", file=sys.stderr)
        return 2
    try:
        coords = Coordinates(model, task)
    except ValueError as exc:
        print(f"{task['urdf']}: {exc}", file=sys.stderr)
        return 2
    weights = np.atleast_2d(task["weights"])
    start = time.perf_counter()
    built = Problem(model, coords, task, python=str(task["model"]) == "python")
    build_s = time.perf_counter() - start
    retarget_times, solve_times, cpu_times, solutions = [], [], [], []
    for w_input, w_terminal in weights:
        built.reweight(w_input, w_terminal)
        times = []
        for _ in range(int(task["repeats"])):
            start = time.perf_counter()
            built.retarget(task["targets"], task["y_final"], task["x_terminal"])
            retargeted = time.perf_counter()
            cpu = time.process_time()
            calls = built.actuation.calls.copy() if built.native else None
            built.solve()
            times.append((retargeted - start, time.perf_counter() - retargeted, time.process_time() - cpu))
            if built.native:
                solve_calls = built.actuation.calls - calls
        retarget_times.append([t[0] for t in times])
        solve_times.append([t[1] for t in times])
        cpu_times.append([t[2] for t in times])
        solutions.append(solution(built, coords))
    result = {key: np.array([s[key] for s in solutions]) for key in solutions[0]}
    if bool(task["passes"]) and built.native:  # at the last solution
        full = Problem(model, coords, task, python=False, actuation="full")
        full.reweight(*weights[-1])
        result.update(pass_prices(built, full, list(built.solver.xs), list(built.solver.us)))
        result["solve_calls"] = solve_calls  # in the last solve
    if "other_targets" in task:  # the last weights again, on other targets
        built.retarget(task["other_targets"], task["y_final"], task["x_terminal"])
        built.solve()
        result.update({f"other_{key}": value for key, value in solution(built, coords).items()})
    np.savez(
        result_path,
        build_s=build_s,
        retarget_times=np.array(retarget_times),
        solve_times=np.array(solve_times),
        solve_cpu_times=np.array(cpu_times),
        th_stop=built.solver.th_stop,
        dynamics=built.dynamics,
        armature=built.armature,
        versions=f"crocoddyl {crocoddyl.__version__}, pinocchio {pin.__version__}, numpy {np.__version__}",
        **result,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
