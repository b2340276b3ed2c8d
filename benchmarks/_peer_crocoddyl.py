"""The Crocoddyl side of ``benchmarks/peers.py``: one tracking problem solved with FDDP.

Runs inside Crocoddyl's own virtual environment (crocoddyl 3.2.1, pin 4.0.0, numpy) and
imports neither shapeplan nor anything from the project: everything it knows comes from
the task file the parent writes.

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
* ``dt`` [s], ``y_ref`` (N, p) [m] — desired output at the N knots ``t_k = t_0 + k dt``;
* ``x0`` (2n,) — initial state ``[q; q̇]``;
* ``x_terminal`` (2n,), ``w_terminal`` (2n,) — terminal balance reference and weights;
* ``w_output``, ``w_input`` — running weights; ``max_iter``, ``repeats``;
* ``reduced`` (optional) — use model 2 below even where model 1 applies (to measure its cost);

* ``integrator`` — ``"euler"`` (``IntegratedActionModelEuler``) or ``"rk4"``
  (``IntegratedActionModelRK``, four stages), the inputs held constant over each knot.

The dynamics are exactly the project's System, in its own coordinates, by one of two models:

1. **No coupling** (``P`` is the identity: ``cartpole3d``): Crocoddyl's own
   ``DifferentialActionModelFreeFwdDynamics`` (Pinocchio's ABA, in C++) on
   ``StateMultibody(model)``, with :class:`SelectedActuation`, a small
   ``ActuationModelAbstract`` whose joint torques are ``F u`` (Crocoddyl has no fixed-base
   underactuated actuation model). Costs are Crocoddyl's residuals:
   ``ResidualModelFrameTranslation`` weighted on ``axes``, ``ResidualModelControl``, and at
   the terminal knot ``ResidualModelState`` with ``ActivationModelWeightedQuad(w_terminal)``.
2. **Constant couplings** (``ballbot``: ``<mimic>`` rolling, sidecar actuators between ball
   and body): Pinocchio refuses ABA on a mimic model, and Crocoddyl's multibody state knows
   no couplings, so :class:`ReducedFwdDynamics`, a Python ``DifferentialActionModelAbstract``
   on ``StateVector(2n)`` (Euclidean: ``q`` is linear in the joints), computes the reduced
   system the way the project does,

       M(q) = Pᵀ M_full(q_full) P,   h(q, q̇) = Pᵀ h_full(q_full, P q̇),   q̈ = M⁻¹ (F u − h),

   through ``crba`` and ``nonLinearEffects`` on the full tree loaded without mimic, with
   derivatives ``∂q̈/∂x = −M⁻¹ Pᵀ [∂τ/∂q_full P, ∂τ/∂v_full P]`` from
   ``computeRNEADerivatives`` at ``(q_full, v_full, P q̈)`` and ``∂q̈/∂u = M⁻¹ F``, and the
   same costs computed by hand (output from ``framesForwardKinematics``, Gauss-Newton Hessian
   ``w Jᵀ J`` from ``getFrameJacobian`` as Crocoddyl's residual costs have it). Exact, not an
   approximation; on the cartpole the two models give the same solution to 1e-13.

Both are checked by the parent: the accelerations at the solution's knots are returned and
compared with the System's own forward dynamics.

The problem: ``N − 1`` running knots (inputs at the knots, step ``dt``) and one terminal
knot. Running cost ``½ w_output |y(q) − y_ref,k|² + ½ w_input |u|²``, ``y`` the output
frame's world translation on ``axes``; terminal cost the same output term plus
``½ Σ w_terminal,i (x_i − x_terminal,i)²`` (the balance term). ``SolverFDDP`` from
``xs = x0`` at every knot and ``us = 0`` (the upright equilibrium input), ``repeats`` times
from that same start; each time, the wall time of building the problem and the solver and
that of ``solve`` are recorded separately. (The crocoddyl 3.2.1 wheel is built without
multithreading: everything runs on one thread.)

Result (``.npz``): ``xs`` (N, 2n), ``us`` (N − 1, m), ``accelerations`` (N − 1, n) (the model's
q̈ at each running knot), ``build_times``, ``solve_times`` (repeats,) [s], ``iterations``,
``converged`` (FDDP's stopping test met), ``cost``, ``stop``, ``dynamics`` (which model),
``versions``.
"""

from __future__ import annotations

import sys
import time

import crocoddyl
import numpy as np
import pinocchio as pin


class ReducedFwdDynamics(crocoddyl.DifferentialActionModelAbstract):
    """Forward dynamics of ``v_full = P q̇`` on a Pinocchio tree, with the output-tracking cost."""

    def __init__(self, model, task, y_ref, terminal=False):
        P = task["P"]
        self.n = P.shape[1]
        self.m = task["F"].shape[1]
        crocoddyl.DifferentialActionModelAbstract.__init__(self, crocoddyl.StateVector(2 * self.n), self.m, 0)
        self.model = model
        self.P = P
        self.F = task["F"]
        self.q_ref = task["q_ref"]
        self.frame = model.getFrameId(str(task["frame"]))
        self.axes = task["axes"].astype(int)
        self.y_ref = y_ref
        self.w_y = float(task["w_output"])
        self.w_u = 0.0 if terminal else float(task["w_input"])
        self.terminal = terminal
        self.x_T = task["x_terminal"]
        self.w_T = task["w_terminal"] if terminal else np.zeros(2 * self.n)

    def createData(self):
        data = crocoddyl.DifferentialActionModelAbstract.createData(self)
        data.pin = self.model.createData()
        return data

    def _full(self, x):
        q, v = x[: self.n], x[self.n :]
        return self.q_ref + self.P @ q, self.P @ v

    def calc(self, data, x, u=None):
        if u is None or self.terminal:
            u = np.zeros(self.m)
        qf, vf = self._full(x)
        M = self.P.T @ pin.crba(self.model, data.pin, qf) @ self.P
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        h = self.P.T @ pin.nonLinearEffects(self.model, data.pin, qf, vf)
        data.M_red = M
        data.xout[:] = np.linalg.solve(M, self.F @ u - h)
        pin.framesForwardKinematics(self.model, data.pin, qf)
        e = data.pin.oMf[self.frame].translation[self.axes] - self.y_ref
        dx = x - self.x_T
        data.e = e
        data.cost = 0.5 * self.w_y * float(e @ e) + 0.5 * self.w_u * float(u @ u) + 0.5 * float(self.w_T @ (dx * dx))

    def calcDiff(self, data, x, u=None):
        if u is None or self.terminal:
            u = np.zeros(self.m)
        n = self.n  # Crocoddyl calls calc at (x, u) first: data.xout, data.M_red and data.e are current
        qf, vf = self._full(x)
        dq, dv, _ = pin.computeRNEADerivatives(self.model, data.pin, qf, vf, self.P @ data.xout)
        Minv = np.linalg.inv(data.M_red)
        data.Fx[:, :n] = -Minv @ (self.P.T @ dq @ self.P)
        data.Fx[:, n:] = -Minv @ (self.P.T @ dv @ self.P)
        data.Fu[:] = Minv @ self.F
        pin.computeJointJacobians(self.model, data.pin, qf)
        J = pin.getFrameJacobian(self.model, data.pin, self.frame, pin.LOCAL_WORLD_ALIGNED)[:3][self.axes] @ self.P
        dx = x - self.x_T
        Lx = self.w_T * dx
        Lx[:n] += self.w_y * (J.T @ data.e)
        data.Lx[:] = Lx
        Lxx = np.diag(self.w_T)
        Lxx[:n, :n] += self.w_y * (J.T @ J)
        data.Lxx[:] = Lxx
        data.Lu[:] = self.w_u * u
        data.Luu[:] = self.w_u * np.eye(self.m)
        data.Lxu[:] = 0.0


class SelectedActuation(crocoddyl.ActuationModelAbstract):
    """Fixed-base underactuation: joint torques ``F u`` for a constant selection matrix ``F`` (nv, m)."""

    def __init__(self, state, F):
        crocoddyl.ActuationModelAbstract.__init__(self, state, F.shape[1])
        self.F = F
        self.F_pinv = np.linalg.pinv(F)

    def calc(self, data, x, u=None):
        data.tau[:] = self.F @ (np.zeros(self.nu) if u is None else u)

    def calcDiff(self, data, x, u=None):
        data.dtau_du[:] = self.F

    def commands(self, data, x, tau):
        data.u[:] = self.F_pinv @ tau


def native_applies(model, task) -> bool:
    """Whether Crocoddyl's own forward dynamics are the System's: no coupling, no change of coordinates."""
    P = task["P"]
    return P.shape == (model.nv, model.nv) and np.array_equal(P, np.eye(model.nv))


def native_knot(state, actuation, task, y, terminal):
    """``DifferentialActionModelFreeFwdDynamics`` (ABA in C++) with the same costs as :class:`ReducedFwdDynamics`."""
    model = state.pinocchio
    nu = actuation.nu
    costs = crocoddyl.CostModelSum(state, nu)
    frame = model.getFrameId(str(task["frame"]))
    weights = np.zeros(3)
    weights[task["axes"].astype(int)] = 1.0
    target = np.zeros(3)
    target[task["axes"].astype(int)] = y
    output = crocoddyl.ResidualModelFrameTranslation(state, frame, target, nu)
    costs.addCost("output", crocoddyl.CostModelResidual(state, crocoddyl.ActivationModelWeightedQuad(weights), output),
                  float(task["w_output"]))
    if terminal:
        balance = crocoddyl.ResidualModelState(state, task["x_terminal"], nu)
        costs.addCost("balance", crocoddyl.CostModelResidual(
            state, crocoddyl.ActivationModelWeightedQuad(task["w_terminal"].astype(float)), balance), 1.0)
    else:
        costs.addCost("input", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu)),
                      float(task["w_input"]))
    return crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, costs)


def build_problem(model, task, native=None):
    """The shooting problem; ``native`` picks Crocoddyl's C++ forward dynamics (default: where exact)."""
    y_ref, dt = task["y_ref"], float(task["dt"])
    if native is None:
        native = native_applies(model, task)
    if native:
        state = crocoddyl.StateMultibody(model)
        actuation = SelectedActuation(state, task["F"])

        def knot(y, terminal=False):
            return native_knot(state, actuation, task, y, terminal)
    else:
        def knot(y, terminal=False):
            return ReducedFwdDynamics(model, task, y, terminal=terminal)
    if str(task["integrator"]) == "rk4":
        def integrated(dam, step):
            return crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, step)
    else:
        integrated = crocoddyl.IntegratedActionModelEuler
    running = [integrated(knot(y), dt) for y in y_ref[:-1]]
    terminal = integrated(knot(y_ref[-1], terminal=True), 0.0)
    return crocoddyl.ShootingProblem(task["x0"], running, terminal)


def solve(model, task, native=None):
    """Build and solve once; returns the solver and the wall times of building and solving [s]."""
    start = time.perf_counter()
    problem = build_problem(model, task, native)
    solver = crocoddyl.SolverFDDP(problem)
    built = time.perf_counter()
    N = len(task["y_ref"])
    xs = [task["x0"].copy() for _ in range(N)]
    us = [np.zeros(problem.runningModels[0].nu) for _ in range(N - 1)]
    solver.solve(xs, us, int(task["max_iter"]), False)
    return solver, built - start, time.perf_counter() - built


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
    native = native_applies(model, task) and not bool(task.get("reduced", False))
    build_times, solve_times = [], []
    for _ in range(int(task["repeats"])):
        solver, build_s, solve_s = solve(model, task, native)
        build_times.append(build_s)
        solve_times.append(solve_s)
    problem = solver.problem
    problem.calc(solver.xs, solver.us)  # the datas then hold the solution, not a line-search trial
    # Euler keeps one differential data per knot, RK one per stage (the first is at the knot)
    stages = [d.differential if hasattr(d.differential, "xout") else d.differential[0] for d in problem.runningDatas]
    np.savez(
        result_path,
        xs=np.array(solver.xs),
        us=np.array(solver.us),
        accelerations=np.array([d.xout for d in stages]),
        build_times=np.array(build_times),
        solve_times=np.array(solve_times),
        iterations=solver.iter,
        converged=bool(solver.stop <= solver.th_stop),
        cost=solver.cost,
        stop=solver.stop,
        dynamics="DifferentialActionModelFreeFwdDynamics" if native else "ReducedFwdDynamics",
        versions=f"crocoddyl {crocoddyl.__version__}, pinocchio {pin.__version__}, numpy {np.__version__}",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
