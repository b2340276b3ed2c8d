"""The simulated robot: a System's full Pinocchio dynamics, one state at a time, integrated by classical Runge–Kutta.

:class:`Plant` integrates in Pinocchio's velocity space (``v = P q̇``): one ABA per stage (on a
model with geared joints locked into armature where that is exact, :func:`_geared_model`), or
Pinocchio's constrained forward dynamics when other couplings tie velocities together. Each
Runge–Kutta step is four dynamics calls and four matrix products on one buffer
(:class:`_RungeKutta`), so a control loop around it costs little more than its ABA calls
(``benchmarks/sim_speed.py``).

A System with rolling resistance (:mod:`shapeplan.model.rolling_resistance`) adds its
generalized force, a function of the velocity, to the inputs' at every stage.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from ..errors import InputError
from ..model.system import System

__all__ = ["Plant"]


class Plant:
    """Single-state forward dynamics of a System, fast enough for a control loop.

    Two forms of the same dynamics. :meth:`acceleration` works in the System's coordinates
    (``Pᵀ M P q̈ = F τ − Pᵀ h``, a Cholesky solve). :meth:`step` and the closed loop integrate in
    a Pinocchio velocity space instead, ``v = sim_P q̇`` with the configuration the chart of
    ``u = sim_P q + sim_u0``: with ``P`` square the acceleration is one ABA (``τ_full = P⁻ᵀ F τ``).
    With couplings (``nv > n``) that only gear idle bodies (a ball rolling with its carriage, a
    wheel with its axle), a
    smaller model with those joints locked and their inertia as armature gives the same
    accelerations with one ABA (:func:`_geared_model`, checked against the exact ones before
    use); other couplings use Pinocchio's constrained forward dynamics with the constant
    constraint ``N v̇ = 0`` (``N P = 0``), the same reduced equations in one call.
    """

    def __init__(self, system: System):
        self.system = system
        self.model = system.model
        self.data = system.model.createData()
        self.P = system.P
        #: Left inverse of ``P`` (n, nv): q̇ = P⁺ v in the System's full model.
        self.P_inv = np.linalg.pinv(system.P)
        self.F = system.F
        self.n = system.n
        self._body = self._heaviest_shape_body()
        model, nv, n = self.model, self.model.nv, system.n
        self._neutral = pin.neutral(model)
        #: ``u`` of the System's origin (nv,): ``q_full = chart(P q + u0)``.
        self.u0 = pin.difference(model, self._neutral, system.configuration(np.zeros(n)))
        # revolute and prismatic joints only: the chart is the identity (their neutral is 0)
        self._identity_chart = all(j.nq == 1 and j.nv == 1 for j in model.joints[1:]) and not self._neutral.any()
        if nv > n:
            left = np.linalg.svd(self.P)[0]
            self._constraint = np.ascontiguousarray(left[:, n:].T)  # N (nv - n, nv), N P = 0
            self._drift = np.zeros(nv - n)
        else:
            self._constraint = None
        # the space the step integrates in: Pinocchio's, or a smaller model where it is exact (_geared_model)
        self.sim_model, self.sim_P, self.sim_u0 = model, self.P, self.u0
        self._sim_identity = self._identity_chart
        geared = _geared_model(model, self.P, self.u0) if self._constraint is not None else None
        if geared is not None and self._geared_matches(*geared):
            self.sim_model, self.sim_P, self.sim_u0, self._sim_identity = geared
            self._constraint = None
        self.sim_data = self.sim_model.createData()
        self.nv = self.sim_model.nv
        #: Left inverse of ``sim_P`` (n, nv): q̇ = P⁺ v.
        self.sim_P_inv = np.linalg.pinv(self.sim_P)
        #: Generalized force in the integration space per input (nv, m): ``Pᵀ (P⁺ᵀ F) = F``.
        self.tau_map = self.sim_P_inv.T @ self.F
        resistance = system.resistance
        #: The rolling resistance in the integration space, ``v ↦`` its generalized force (nv,); None without it.
        self.resistance = None if resistance is None else resistance.in_velocity_space(system.C, self.sim_P_inv)
        self._rk4 = {}

    def configuration(self, q: np.ndarray) -> np.ndarray:
        return self.system.configuration(q)

    def chart(self, u: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) of a velocity-space point ``u`` (nv,)."""
        return u if self._identity_chart else pin.integrate(self.model, self._neutral, u)

    def full_acceleration(self, u: np.ndarray, v: np.ndarray, tau_full: np.ndarray) -> np.ndarray:
        """``v̇ = P q̈`` (nv,) at ``u``, ``v = P q̇`` (nv,) of the integration space (``sim_P``), under
        generalized forces ``tau_full`` (nv,)."""
        call, extra = self.dynamics_call()
        return call(self.sim_model, self.sim_data, u, v, tau_full, *extra)

    def dynamics_call(self) -> tuple:
        """``(f, extra)``: ``f(model, data, u, v, tau_full, *extra)`` is :meth:`full_acceleration`, one call."""
        if self._constraint is None:
            call, extra = pin.aba, ()
        else:
            call, extra = pin.forwardDynamics, (self._constraint, self._drift, 0.0)
        if self.resistance is not None:  # the velocity's own force, at every stage
            conservative, resisting = call, self.resistance
            call = lambda model, data, u, v, tau, *rest: conservative(model, data, u, v, tau + resisting(v), *rest)
        if self._sim_identity:
            return call, extra
        neutral = pin.neutral(self.sim_model)
        return (lambda model, data, u, v, tau, *rest: call(model, data, pin.integrate(model, neutral, u), v, tau, *rest),
                extra)

    def mass_and_bias(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """M(q) (n, n) and h(q, q̇) (n,) for one state."""
        qf = self.configuration(q)
        M = self.P.T @ pin.crba(self.model, self.data, qf) @ self.P
        h = self.P.T @ pin.nonLinearEffects(self.model, self.data, qf, self.P @ dq)
        return M, h

    def acceleration(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ (n,) from q, q̇ (n,) and inputs τ (m,) (with the rolling resistance, if any)."""
        M, h = self.mass_and_bias(q, dq)
        force = self.F @ tau - h
        if self.system.resistance is not None:
            force = force + self.system.resistance.generalized_force(self.system.C, dq)
        # LAPACK's Cholesky solve directly: numpy's solve costs 5x more at this size
        _, a, info = dposv(M, force)
        if info != 0:
            raise np.linalg.LinAlgError(f"the inertia matrix of {self.system.name} is not positive definite here")
        return a

    def stepper(self, h: float) -> "_RungeKutta":
        """The classical Runge–Kutta step of length ``h`` [s] in velocity space (built once per ``h``)."""
        if h not in self._rk4:
            self._rk4[h] = _RungeKutta(self, h)
        return self._rk4[h]

    def step(self, q, dq, tau, h):
        """One classical Runge–Kutta step of length ``h`` [s] with ``tau`` (m,) held; returns (q, q̇)."""
        rk = self.stepper(h)
        rk.state[: self.nv] = self.sim_P @ q + self.sim_u0
        rk.state[self.nv :] = self.sim_P @ dq
        rk.step(self.tau_map @ np.asarray(tau, float))
        return self.sim_P_inv @ (rk.state[: self.nv] - self.sim_u0), self.sim_P_inv @ rk.state[self.nv :]

    def _geared_matches(self, model: pin.Model, P: np.ndarray, u0: np.ndarray, identity: bool) -> bool:
        """Whether ABA on the geared model gives the coupled accelerations (to 1e-12) at random states."""
        rng = np.random.default_rng(0)
        data, P_inv = model.createData(), np.linalg.pinv(P)
        neutral = pin.neutral(model)
        for _ in range(6):
            q, dq, tau = rng.uniform(-0.5, 0.5, self.n), rng.uniform(-1, 1, self.n), rng.uniform(-1, 1, self.F.shape[1])
            u = P @ q + u0
            qf = u if identity else pin.integrate(model, neutral, u)
            force = self.F @ tau + self.system.resistance_force(dq)[0]
            fast = P_inv @ pin.aba(model, data, qf, P @ dq, P_inv.T @ force)
            try:
                exact = self.acceleration(q, dq, tau)
            except np.linalg.LinAlgError:
                return False
            if not np.all(np.abs(fast - exact) <= 1e-12 * max(1.0, float(np.abs(exact).max()))):
                return False
        return True

    def energy(self, q, dq) -> float:
        return float(self.system.energy(q, dq)[0])

    def _heaviest_shape_body(self) -> tuple[int, np.ndarray] | None:
        names = self.system.coordinates.shape_names
        ids = [self.model.getJointId(n.split("[")[0]) for n in names if self.model.existJointName(n.split("[")[0])]
        moved = {j for i in ids for j in self.model.subtrees[i]}
        if not moved:
            return None
        body = max(moved, key=lambda j: self.model.inertias[j].mass)
        return body, np.array(self.model.inertias[body].lever)

    def push(self, q, dq, impulse: np.ndarray) -> np.ndarray:
        """Velocity after a horizontal impulse [N s] at the body's centre of mass."""
        if self._body is None:
            raise InputError(f"{self.system.name} has no body moved by its shape variables to push", option="pushes")
        jid, lever = self._body
        qf = self.configuration(q)
        pin.computeJointJacobians(self.model, self.data, qf)
        J = pin.getJointJacobian(self.model, self.data, jid, pin.LOCAL_WORLD_ALIGNED)
        r = self.data.oMi[jid].rotation @ lever
        J_point = J[:3] - pin.skew(r) @ J[3:]
        force = np.zeros(3)
        axes = {"x": 0, "y": 1}
        for value, axis in zip(np.atleast_1d(impulse), self.system.output_axes):
            force[axes[axis]] = value
        generalized = (J_point @ self.P).T @ force
        qf_M = self.P.T @ pin.crba(self.model, self.data, qf) @ self.P
        return dq + np.linalg.solve(qf_M, generalized)




def _geared_model(model: pin.Model, P: np.ndarray, u0: np.ndarray):
    """A smaller Pinocchio model with the same dynamics, when couplings only gear idle bodies.

    A coupled joint whose velocity is a constant multiple ``c`` of a kept joint's (a ball rolling
    with its carriage: ``θ̇ = x / r``), with nothing but such joints below it and a subtree
    whose inertia matrix is constant, adds only ``c² I`` to the kept joint's inertia: lock it
    and add that as the kept joint's armature, and one ABA replaces constrained dynamics.
    ``P`` (nv, n) and ``u0`` (nv,) map the System's coordinates to the model's velocities and
    configuration. Returns ``(model, P, u0, identity_chart)`` of the locked model, or None when the coupling
    is of another kind; :meth:`Plant._geared_matches` then checks it against the exact
    accelerations before it is used.
    """
    if any(j.nv != 1 for j in model.joints[1:]):
        return None
    rows = np.asarray(P)
    kept, slaves = [], {}  # joint id -> row; slave joint id -> (kept joint id, ratio)
    for jid in range(1, model.njoints):
        row = rows[model.joints[jid].idx_v]
        basis = np.array([rows[model.joints[k].idx_v] for k in kept] + [row])
        if np.linalg.matrix_rank(basis, tol=1e-12 * max(1.0, np.abs(rows).max())) == len(kept) + 1:
            kept.append(jid)
            continue
        for k in kept:
            base = rows[model.joints[k].idx_v]
            ratio = float(row @ base / (base @ base)) if base @ base > 0 else 0.0
            if np.abs(row - ratio * base).max() <= 1e-12 * max(1.0, np.abs(row).max()):
                slaves[jid] = (k, ratio)
                break
        else:
            return None
    if not slaves or len(kept) != rows.shape[1] or any(model.joints[k].nq != 1 for k in kept):
        return None  # (a geared joint may be continuous; the kept ones keep an additive chart)
    if any(j not in slaves for s in slaves for j in model.subtrees[s]):
        return None  # a kept joint below a geared one: its motion depends on the gear's angle
    data = model.createData()
    rng = np.random.default_rng(1)
    armature = None
    for _ in range(3):  # the geared block, seen by the kept joints, must be constant and diagonal
        q = pin.integrate(model, pin.neutral(model), rng.uniform(-1.0, 1.0, model.nv))
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        G = np.zeros((model.nv, model.nv))  # v = G v_kept, in the full model's joint order
        for k in kept:
            G[model.joints[k].idx_v, model.joints[k].idx_v] = 1.0
        for s, (k, ratio) in slaves.items():
            G[model.joints[s].idx_v, model.joints[k].idx_v] = ratio
        S = np.zeros(model.nv, bool)
        S[[model.joints[s].idx_v for s in slaves]] = True
        extra = G.T @ M @ G - G[~S].T @ M[np.ix_(~S, ~S)] @ G[~S]
        extra = extra[np.ix_(~S, ~S)]
        if armature is None:
            armature = extra
        if not np.allclose(extra, armature, rtol=0, atol=1e-12 * max(1.0, np.abs(M).max())):
            return None
    if np.abs(armature - np.diag(np.diag(armature))).max() > 1e-12 * max(1.0, np.abs(armature).max()):
        return None
    locked = pin.buildReducedModel(model, sorted(slaves), pin.neutral(model))
    names = [model.names[k] for k in kept]
    order = [names.index(locked.names[j]) for j in range(1, locked.njoints)]
    kept_rows = np.array([rows[model.joints[kept[i]].idx_v] for i in order])
    kept_u0 = np.array([u0[model.joints[kept[i]].idx_v] for i in order])
    full_armature = np.asarray(locked.armature, float).copy()
    full_armature += np.diag(armature)[order]
    locked.armature = full_armature
    identity = not pin.neutral(locked).any()
    return locked, kept_rows, kept_u0, identity


class _RungeKutta:
    """Classical Runge–Kutta on ``x = (u, v)`` (2 nv,) with the generalized force held, in few numpy calls.

    The stage states are linear in ``(x, a1, a2, a3)`` and the result in ``(x, a1..a4)``, so each
    is one matrix product on one buffer ``[x, a1, a2, a3, a4]``: per step four dynamics
    calls, four products and four copies (numpy's call overhead, not its arithmetic, is what a
    step of a small model costs).
    """

    def __init__(self, plant: Plant, h: float):
        nv = plant.nv
        buffer = np.zeros(6 * nv)
        width = buffer.size
        #: The state ``(u, v)`` (2 nv,), a view into the buffer: the step updates it in place.
        self.state = buffer[: 2 * nv]
        at = [2 * nv + i * nv for i in range(5)]  # where a1..a4 start (and end)
        half, sixth = 0.5 * h, h / 6

        def rows(u_v: float, u_a, v_a) -> np.ndarray:
            """(2 nv, width): u' = u + u_v v + Σ u_a[i] a_i, v' = v + Σ v_a[i] a_i."""
            eye = np.eye(nv)
            out = np.zeros((2 * nv, width))
            out[:nv, :nv] = eye
            out[:nv, nv : 2 * nv] = u_v * eye
            out[nv:, nv : 2 * nv] = eye
            for i, (cu, cv) in enumerate(zip(u_a, v_a)):
                out[:nv, at[i] : at[i + 1]] = cu * eye
                out[nv:, at[i] : at[i + 1]] = cv * eye
            return out

        # x2 = x + h/2 k1, x3 = x + h/2 k2, x4 = x + h k3 with k_i = (v_i, a_i), written out in (x, a)
        stages = (rows(half, (0, 0, 0, 0), (half, 0, 0, 0)), rows(half, (half * half, 0, 0, 0), (0, half, 0, 0)),
                  rows(h, (0, h * half, 0, 0), (0, 0, h, 0)))
        # u + h/6 (v1 + 2 v2 + 2 v3 + v4) and v + h/6 (a1 + 2 a2 + 2 a3 + a4)
        final = rows(h, (sixth * 2 * half, sixth * 2 * half, sixth * h, 0), (sixth, 2 * sixth, 2 * sixth, sixth))
        result = np.empty(final.shape[0])
        stage = np.empty(2 * nv)
        f, extra = plant.dynamics_call()
        a1, a2, a3, a4 = (buffer[at[i] : at[i + 1]] for i in range(4))

        def step(tau_full: np.ndarray, f=f, model=plant.sim_model, data=plant.sim_data, extra=extra, u=buffer[:nv],
                 v=buffer[nv : 2 * nv], a1=a1, a2=a2, a3=a3, a4=a4, su=stage[:nv], sv=stage[nv:],
                 s2=stages[0].dot, s3=stages[1].dot, s4=stages[2].dot, final=final.dot, buffer=buffer, stage=stage,
                 result=result, new=result[: 2 * nv], state=self.state) -> None:
            """Advance :attr:`state` by one step with ``tau_full`` (nv,) held."""
            # everything bound as a default argument: local lookups only, the step is called 30 000 times a minute
            a1[:] = f(model, data, u, v, tau_full, *extra)
            s2(buffer, out=stage)
            a2[:] = f(model, data, su, sv, tau_full, *extra)
            s3(buffer, out=stage)
            a3[:] = f(model, data, su, sv, tau_full, *extra)
            s4(buffer, out=stage)
            a4[:] = f(model, data, su, sv, tau_full, *extra)
            final(buffer, out=result)
            state[:] = new

        self.step = step
