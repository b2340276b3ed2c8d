"""``simulate``: a plan tracked by the balancing + tracking controllers on the full dynamics.

The plant is the System's full Pinocchio dynamics (``M(q) q̈ + h(q, q̇) = F τ``, with
couplings), integrated by classical Runge–Kutta at the control period with the inputs
held (zero-order hold), as on a real robot whose controller runs every ``control_period``.
The integration runs in Pinocchio's velocity space (``v = P q̇``): one ABA per stage (on a
model with geared joints locked into armature where that is exact), or Pinocchio's
constrained forward dynamics when other couplings tie velocities together; each
control period is two matrix products on one buffer (:class:`_ClosedLoop`), so a 60 s run
of the ballbot costs little more than a plain Python loop of ABA calls
(``benchmarks/sim_speed.py``).
Optionally the plant is a *perturbed* robot (masses, inertias, COM offsets scaled) while
the controllers and the plan use the nominal model; sensors may be noisy; pushes are
horizontal impulses on the body. A fall (lean past ``fall_lean`` or a non-finite state)
ends the run and is reported.

Inputs saturate at the URDF's effort limits by default (``System.effort_limits``), as a real
motor does; the rollout reports how long each input saturated and its peak demand. The
tracking loop's disturbance estimate (:class:`~shapeplan.loop.control.DisturbanceObserver`) is fed
the torques actually applied, so saturation does not wind it up.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

from ..errors import InputError
from ..formatting import quantity
from ..model.system import System, require_system
from ..planning.shape_plan import ShapePlan, require_plan
from ..validation import positive_number, simulation_steps, validate_pushes, validate_simulation_inputs
from .control import BalancingController, TrackingController, design_controllers
from .rollout import TRACKING_TOLERANCE_M, Rollout, verdict

__all__ = ["Push", "Plant", "simulate", "STARTS"]

STARTS = ("planned", "rest")
#: The error below which the output counts as settled [m].
SETTLE_TOLERANCE = 0.01


@dataclass(frozen=True)
class Push:
    """A horizontal impulse ``impulse`` (p,) [N s] on the body at ``time`` [s] of the plan's clock.

    The motion runs on [0, duration]; an exact plan's pre-actuation is at negative times.
    """

    time: float
    impulse: tuple[float, ...]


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
        """q̈ (n,) from q, q̇ (n,) and inputs τ (m,)."""
        M, h = self.mass_and_bias(q, dq)
        # LAPACK's Cholesky solve directly: numpy's solve costs 5x more at this size
        _, a, info = dposv(M, self.F @ tau - h)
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
            fast = P_inv @ pin.aba(model, data, qf, P @ dq, P_inv.T @ (self.F @ tau))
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
    is one matrix product on one buffer ``[x, (skip), a1, a2, a3, a4]``: per step four dynamics
    calls, four products and four copies (numpy's call overhead, not its arithmetic, is what a
    step of a small model costs).
    """

    def __init__(self, plant: Plant, h: float, buffer: np.ndarray | None = None, skip: int = 0,
                 then: np.ndarray | None = None):
        nv = plant.nv
        buffer = np.zeros(6 * nv + skip) if buffer is None else buffer
        width = buffer.size
        #: The state ``(u, v)`` (2 nv,), a view into the buffer: the step updates it in place.
        self.state = buffer[: 2 * nv]
        at = [2 * nv + skip + i * nv for i in range(5)]  # where a1..a4 start (and end)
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
        if then is not None:  # rows of the buffer wanted after the step, evaluated by the same product
            after = then.copy()
            after[:, : 2 * nv] = 0.0
            final = np.vstack([final, after + then[:, : 2 * nv] @ final])
        result = np.empty(final.shape[0])
        #: ``then`` applied to the buffer after the last step (empty without ``then``).
        self.then_out = result[2 * nv :]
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


def _reference(plan: ShapePlan, times: np.ndarray) -> dict[str, np.ndarray]:
    """The plan sampled at ``times`` (linear interpolation; periodic plans wrap, others hold their ends)."""
    t = times
    if plan.periodic:
        t = plan.t[0] + np.mod(times - plan.t[0], plan.duration)
    columns = {"q_s": plan.q_s, "dq_s": plan.dq_s, "dq_x": plan.dq_x, "tau": plan.tau,
               "y": plan.y_desired, "dy": plan.dy_desired}
    return {key: np.stack([np.interp(t, plan.t, arr[:, k]) for k in range(arr.shape[1])], axis=1)
            for key, arr in columns.items()}


class _ClosedLoop:
    """The control loop of :func:`simulate` as a few matrix products per period on one buffer.

    Everything the controllers compute between two dynamics calls is linear in the plant's
    state, the sensor noise, the plan's reference, the disturbance estimate, the last inputs
    and the residual's RNEA, except the two saturations (lean compensation and torques). So
    one buffer ``V`` holds all of them; a first product gives the fall test, the measured
    state and the residual's RNEA arguments, a second the new estimate, the inputs before
    saturation, their generalized force and how far each saturation is from binding; only
    when one binds do plain floats redo the inputs. The plant integrates in velocity space
    (:class:`_RungeKutta`, on the head of ``V``). The results equal the loop over the
    controllers' methods (tests/reference_simulator.py) to rounding: the terms are only
    grouped differently.
    """

    def __init__(self, plant: Plant, nominal: Plant, balancing: BalancingController, tracking: TrackingController,
                 ref: dict[str, np.ndarray], draws: np.ndarray, dt: float, max_compensation: float,
                 limit: np.ndarray):
        system = nominal.system
        n, m, nx, ns, nv = system.n, system.m, system.n_x, system.n_s, plant.nv
        self.plant, self.nominal, self.dt, self.max_compensation = plant, nominal, dt, max_compensation
        self.n, self.m, self.ns, self.nv, self.limit = n, m, ns, nv, limit
        P, P_inv, u0 = plant.sim_P, plant.sim_P_inv, plant.sim_u0  # the integration space
        P_full, u0_full, C, F = nominal.P, nominal.u0, system.C, system.F  # the residual's RNEA, on the full model
        K, K0, kp, kd = balancing.K, tracking.K0, tracking.kp, tracking.kd
        observer = tracking.observer
        self.observed = observer is not None
        # V: the record (u, v, τ, τ before saturation) | the estimate (4, n) | stage accelerations | this
        # period's reference row | measured (q, q̇) of the last period | the residual's RNEA | 1
        widths = {"u": nv, "v": nv, "tau": m, "raw": m, "est": 4 * n, "acc": 4 * nv, "ref": 2 * n + ns + m,
                  "xm": 2 * n, "rnea": nominal.model.nv, "one": 1}
        at, offset = {}, 0
        for key, width in widths.items():
            at[key] = np.arange(offset, offset + width)
            offset += width
        self.V = V = np.zeros(offset)
        self.record_width = 2 * nv + 2 * m
        ref_noise, ref_lean, ref_tau = at["ref"][: 2 * n], at["ref"][2 * n : 2 * n + ns], at["ref"][2 * n + ns :]

        # per period: the noise draws (2n), the lean reference K0 (kp (y_d - y0) + kd ẏ_d) (ns) and the
        # inputs' reference τ_ff + K z_d (m); the row k = steps only closes the record
        z_ref = np.hstack([ref["q_s"], ref["dq_x"], ref["dq_s"]])
        lean_ref = (kp * (ref["y"] - system.y0) + kd * ref["dy"]) @ K0.T
        self.rows = np.hstack([np.vstack([draws, np.zeros((1, 2 * n))]), lean_ref, ref["tau"] + z_ref @ K.T])

        # first product: Σ x (1), ±q_s (2 ns), measured (q, q̇) (2n), the residual RNEA's arguments (3 nv)
        xm = np.zeros((2 * n, offset))
        xm[:n, at["u"]] = P_inv
        xm[:n, at["one"]] = (-P_inv @ u0)[:, None]
        xm[n:, at["v"]] = P_inv
        xm[:, ref_noise] = np.eye(2 * n)
        lean = xm[nx:n].copy()
        lean[:, ref_noise] = 0.0  # the true lean, not the measured one
        total = np.zeros((1, offset))
        total[0, np.r_[at["u"], at["v"]]] = 1.0
        previous_q, previous_v = at["xm"][:n], at["xm"][n:]
        mid_u = 0.5 * P_full @ xm[:n]
        mid_u[:, previous_q] += 0.5 * P_full
        mid_u[:, at["one"]] += u0_full[:, None]
        mid_v = 0.5 * P_full @ xm[n:]
        mid_v[:, previous_v] += 0.5 * P_full
        accel = P_full @ xm[n:] / dt
        accel[:, previous_v] -= P_full / dt
        first = np.vstack([total, lean, -lean, xm, mid_u, mid_v, accel])
        # the plant's step evaluates the next period's first product with its own last product
        self.rk = _RungeKutta(plant, dt, V, skip=2 * m + 4 * n, then=first)
        out1 = self.rk.then_out
        o = 1 + 2 * ns
        self.head, self.x_meas = out1[:o], out1[o : o + 2 * n]
        nf = nominal.model.nv
        self.mid = tuple(out1[o + 2 * n + i * nf : o + 2 * n + (i + 1) * nf] for i in range(3))
        self.first = (first.dot, out1)

        # second product: τ before saturation twice (m, m: the record when nothing saturates), the new
        # estimate (4n), the lean compensation (ns), the generalized force of the first τ (nv), and the
        # margins ±q_s^c − cap, ±τ − limit (positive where a saturation binds; finite limits only)
        keep = np.zeros((4 * n, offset))
        keep[:, at["est"]] = np.eye(4 * n)
        if self.observed:
            residual = np.zeros((n, offset))  # Pᵀ RNEA(mid, mid, finite difference) − F τ_prev
            residual[:, at["rnea"]] = P_full.T
            residual[:, at["tau"]] = -F
            update = keep.copy()
            for block, w in ((0, observer.matched_bandwidth), (2, observer.unmatched_bandwidth)):
                d0, d1 = slice(block * n, (block + 1) * n), slice((block + 1) * n, (block + 2) * n)
                update[d0] += dt * (keep[d1] + 2.0 * w * (residual - keep[d0]))  # explicit Euler of each filter
                update[d1] += dt * w**2 * (residual - keep[d0])
            lean_map, torque_map = observer.lean_map, observer.torque_map
        else:
            update = keep
            lean_map, torque_map = np.zeros((ns, n)), np.zeros((m, n))
        meas = np.zeros((2 * n, offset))
        meas[:, at["xm"]] = np.eye(2 * n)
        Kx = np.zeros((m, 2 * n))  # K on z = (q_s, q̇_x, q̇_s) in x = (q, q̇)
        Kx[:, nx:n], Kx[:, n:] = K[:, :ns], K[:, ns:]
        gains = np.hstack([kp * K0 @ C, kd * K0 @ C])
        bounded = np.flatnonzero(np.isfinite(limit))
        one = np.zeros(offset)
        one[at["one"]] = 1.0

        def second(estimate: np.ndarray) -> tuple:
            comp = -gains @ meas + lean_map @ estimate[2 * n : 3 * n]
            comp[:, ref_lean] += np.eye(ns)
            tau = -Kx @ meas - torque_map @ estimate[:n] + K[:, :ns] @ comp
            tau[:, ref_tau] += np.eye(m)
            margins = [comp - max_compensation * one, -comp - max_compensation * one,
                       tau[bounded] - limit[bounded, None] * one, -tau[bounded] - limit[bounded, None] * one]
            return np.vstack([tau, tau, estimate, comp, plant.tau_map @ tau, *margins]).dot

        self.second_first = second(keep)  # no residual before the first period has passed
        self.second = second(update)
        out2 = np.empty(2 * m + 4 * n + ns + nv + 2 * ns + 2 * bounded.size)
        self.out2 = out2
        o = 2 * m + 4 * n
        self.written, self.comp, self.tau_full = out2[:o], out2[o : o + ns], out2[o + ns : o + ns + nv]
        self.margins = out2[o + ns + nv :]
        self.K_lean = K[:, :ns].tolist()
        self.slots = {key: V[idx[0] : idx[-1] + 1] for key, idx in at.items()}
        self.slots["taus"] = V[at["tau"][0] : at["raw"][-1] + 1]  # τ, τ before saturation
        self.slots["written"] = V[at["tau"][0] : at["est"][-1] + 1]  # τ, τ before saturation, estimate
        self.slots["record"] = V[: self.record_width]
        V[at["one"]] = 1.0
        self.tau_map = plant.tau_map.dot

    def coordinates(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇) (N, n) each, τ and τ before saturation (N, m) each, from records (N, 2 nv + 2 m)."""
        P_inv, nv, m = self.plant.sim_P_inv, self.nv, self.m
        return ((X[:, :nv] - self.plant.sim_u0) @ P_inv.T, X[:, nv : 2 * nv] @ P_inv.T, X[:, 2 * nv : 2 * nv + m],
                X[:, 2 * nv + m :])

    def run(self, q: np.ndarray, dq: np.ndarray, fall_lean: float, pending: list, t0: float):
        """Simulate from (q, q̇) (n,) each until the last period or a fall.

        Returns the records (k + 1, 2 nv + 2 m) of ``(u, v, τ, τ before saturation)``, the last
        period index k, and how it ended (``None``, ``"lean"`` or ``"non-finite"``).
        """
        plant, nominal, V, dt, slots = self.plant, self.nominal, self.V, self.dt, self.slots
        P, nv, ns, m = plant.sim_P, self.nv, self.ns, self.m
        steps = self.rows.shape[0] - 1
        (first, out1), head, x_meas = self.first, self.head, self.x_meas
        mid_u, mid_v, accel = self.mid
        out2, written, comp_view, margins, tau_fast = self.out2, self.written, self.comp, self.margins, self.tau_full
        state, step, tau_map, rnea = self.rk.state, self.rk.step, self.tau_map, pin.rnea
        ref_slot, xm_slot, rnea_slot = slots["ref"], slots["xm"], slots["rnea"]
        tau_slot, taus_slot, written_slot, record = slots["tau"], slots["taus"], slots["written"], slots["record"]
        model, data, neutral = nominal.model, nominal.data, pin.neutral(nominal.model)
        identity, integrate = nominal.chart(mid_u) is mid_u, pin.integrate
        cap, K_lean, observed, isfinite = self.max_compensation, self.K_lean, self.observed, math.isfinite
        lim = self.limit.tolist()
        tau_full = np.empty(nv)
        X = np.empty((steps + 1, self.record_width))
        state[:nv] = P @ q + plant.sim_u0
        state[nv:] = P @ dq
        second, regular = self.second_first, self.second
        fell, k, rows = None, 0, self.rows
        ref_slot[:] = rows[0]
        first(V, out=out1)  # then each step computes the next one
        for k in range(steps + 1):
            values = head.tolist()
            if not isfinite(values[0]) and not np.all(np.isfinite(state)):
                fell = "non-finite"
                break
            if max(values[1:]) > fall_lean:
                fell = "lean"
                break
            if k == steps:
                break
            before = None
            while pending and pending[0].time <= t0 + k * dt:
                before = state.copy() if before is None else before  # the record keeps the state before the push
                dqk = plant.push(*(c[0] for c in self.coordinates(record[None])[:2]),
                                 np.asarray(pending.pop(0).impulse, float))
                state[nv:] = P @ dqk
                first(V, out=out1)
            if observed and k:
                rnea_slot[:] = rnea(model, data, mid_u if identity else integrate(model, neutral, mid_u), mid_v, accel)
            xm_slot[:] = x_meas
            second(V, out=out2)
            second = regular
            written_slot[:] = written
            if max(margins.tolist()) > 0.0:  # a saturation binds: the inputs again, on plain floats
                comp = comp_view.tolist()
                raw = taus_slot.tolist()[m:]
                change = [min(max(c, -cap), cap) - c for c in comp]
                raw = [r + sum(g * c for g, c in zip(gains, change)) for r, gains in zip(raw, K_lean)]
                taus_slot[:] = [min(max(r, -b), b) for r, b in zip(raw, lim)] + raw
                tau_map(tau_slot, out=tau_full)
                X[k] = record
                ref_slot[:] = rows[k + 1]
                step(tau_full)
            else:
                X[k] = record
                ref_slot[:] = rows[k + 1]
                step(tau_fast)
            if before is not None:
                X[k, : 2 * nv] = before
        taus_slot[:] = 0.0  # no input at the last record, as before
        X[k] = record
        return X[: k + 1], k, fell


def simulate(
    system: System,
    plan: ShapePlan,
    *,
    start: str = "planned",
    duration: float | None = None,
    control_period: float = 0.002,
    torque_limit: float | Sequence[float] | None = None,
    noise: float = 0.0,
    pushes: Sequence[Push] = (),
    mismatch: float | tuple[float, float, float] = 0.0,
    fall_lean: float = 0.5,
    max_compensation: float = 0.15,
    seed: int = 0,
    controllers: tuple[BalancingController, TrackingController] | None = None,
    tolerance: float = TRACKING_TOLERANCE_M,
) -> Rollout:
    """Simulate ``plan`` tracked by the balancing and tracking controllers.

    Args:
        system: The nominal system (used by the controllers, and as the plant unless ``mismatch``).
        plan: A plan of ``system`` (:func:`shapeplan.plan`).
        start: ``"planned"`` (the plan's initial state) or ``"rest"`` (at rest, upright, at
            the motion's initial position, whatever its initial velocity).
        duration: Simulated time [s] from the plan's start; default three laps for periodic
            motions, the whole plan (with pre- and post-actuation) otherwise.
        control_period: Controller period [s]; inputs are held in between.
        torque_limit: Saturation of each input [N m or N], a number or (m,). None (the
            default) means the URDF's effort limits (``system.effort_limits``; inf where a
            joint gives none); ``float("inf")`` turns saturation off.
        noise: Standard deviation of the sensor noise on every measured coordinate [rad or
            m]; velocities get ``10 * noise`` [rad/s or m/s].
        pushes: Impulses on the body (:class:`Push`).
        mismatch: Relative model error of the plant: a number (masses, inertias and COM
            offsets all ``1 + mismatch`` times what the controllers believe) or a
            ``(mass, inertia, com)`` triple of relative errors, each in (-1, 10].
        fall_lean: Lean [rad] past which the robot has fallen.
        max_compensation: Limit on the tracking loop's lean compensation [rad].
        seed: Seed of the sensor noise.
        controllers: Pre-designed controllers (default: :func:`~shapeplan.loop.control.design_controllers`).
        tolerance: Largest error over the judged window [m] for the run to count as ``tracked``
            (:attr:`Rollout.verdict`).

    Raises:
        InputError: A value is unusable, a push lies outside the simulated window or has a
            number of components other than the output's, or the run would exceed
            :data:`~shapeplan.validation.MAX_ROLLOUT_STEPS` (:mod:`shapeplan.validation`).
    """
    require_system(system, "simulate")
    require_plan(plan, "simulate")
    checked = validate_simulation_inputs(duration=duration, control_period=control_period, noise=noise,
                                         mismatch=mismatch, torque_limit=torque_limit, seed=seed, fall_lean=fall_lean,
                                         max_compensation=max_compensation, start=start, starts=STARTS, m=system.m)
    tolerance = positive_number(tolerance, "tolerance", "[m]")
    if plan.robot != system.name:
        raise InputError(f"the plan is for robot {plan.robot!r}, not {system.name!r}", option="plan")
    balancing, tracking = controllers if controllers is not None else design_controllers(system)
    errors = checked["mismatch"]
    plant_system = system.perturbed(mass=1 + errors[0], inertia=1 + errors[1], com=1 + errors[2]) if any(errors) else system
    plant = Plant(plant_system)
    n, m, nx = system.n, system.m, system.n_x
    limit = checked["torque_limit"]
    if limit is None:  # the motors' ratings (inf where the URDF gives none)
        limit = np.asarray(system.effort_limits, float)
    t0 = float(plan.t[0])
    given = duration is not None
    if duration is None:
        duration = 3 * plan.duration if plan.periodic else float(plan.t[-1] - plan.t[0])
    steps = simulation_steps(duration, control_period, duration_given=given)
    ref = _reference(plan, t0 + control_period * np.arange(steps + 1))
    q = plan.q[0].copy()
    dq = plan.dq[0].copy()
    if start == "rest":
        q[nx:] = 0.0
        q[:nx] = np.linalg.solve(system.C_x, plan.y_desired[0] - system.y0)
        dq[:] = 0.0
    rng = np.random.default_rng(seed)
    # the same draws, in the same order, as one normal (n,) for q then one for q̇ per period
    draws = rng.standard_normal((steps, 2 * n)) if noise > 0 else np.zeros((steps, 2 * n))
    draws[:, :n] *= noise
    draws[:, n:] *= 10 * noise
    pending = validate_pushes(pushes, (t0, t0 + steps * control_period), system.output_axes)
    loop = _ClosedLoop(plant, Plant(system), balancing, tracking, ref, draws, control_period, max_compensation, limit)
    wall_start = _time.perf_counter()
    X, k_last, fell = loop.run(q, dq, fall_lean, pending, t0)
    sim_wall = _time.perf_counter() - wall_start
    T = t0 + control_period * np.arange(k_last + 1)
    Q, DQ, TAU, RAW = loop.coordinates(X)
    demand = np.abs(RAW).max(axis=0)
    saturated = (np.abs(RAW) > limit).sum(axis=0)
    YD = ref["y"][: k_last + 1]
    fell_at, message = None, "balanced throughout"
    if fell == "non-finite":
        fell_at, message = T[-1], f"the state became non-finite at t = {T[-1]:.3f} s"
        if k_last > 0:  # a plant whose inertia stopped being positive definite says so, as before
            plant.acceleration(Q[-2], DQ[-2], TAU[-2])
    elif fell == "lean":
        lean = float(np.abs(Q[-1, nx:]).max())
        fell_at = T[-1]
        message = (f"fell at t = {fell_at:.3f} s: lean {np.degrees(lean):.1f} deg past the "
                   f"{np.degrees(fall_lean):.1f} deg limit")
    return _rollout(system, plan, start, duration, control_period, T, Q, DQ, TAU, YD, fell_at, message,
                    limit, saturated, demand, sim_wall, errors, noise, pushes, tolerance)


def _rollout(system: System, plan: ShapePlan, start: str, duration: float, control_period: float, T: np.ndarray,
             Q: np.ndarray, DQ: np.ndarray, TAU: np.ndarray, YD: np.ndarray, fell_at: float | None, message: str,
             limit: np.ndarray, saturated: np.ndarray, demand: np.ndarray, sim_wall: float, errors, noise: float,
             pushes: Sequence[Push], tolerance: float = TRACKING_TOLERANCE_M) -> Rollout:
    """The Rollout of a run: its records (one row per period) and what is computed from them.

    The judged window is the last lap of a periodic motion run for at least a lap, else the
    last 20 % of the run; the verdict (:func:`shapeplan.loop.rollout.verdict`) reads its largest error.
    """
    nx = system.n_x
    Y = Q @ system.C.T + system.y0
    err = np.linalg.norm(Y - YD, axis=1)
    balanced = fell_at is None
    lap = plan.duration if plan.periodic else None
    t_end = T[-1]
    a_lap = lap is not None and t_end - T[0] >= lap * (1 - 1e-9)  # a run shorter than a lap has no last lap
    tail = T >= (t_end - lap if a_lap else T[0] + 0.8 * (t_end - T[0]))
    swing = lambda a: float(0.5 * (a.max(axis=0) - a.min(axis=0)).max(initial=0.0))
    lean_amplitude, output_amplitude = swing(Q[tail, nx:]), swing((Y - YD)[tail])
    tail_error = float(err[tail].max())
    if balanced:
        window = f"the {'last lap' if a_lap else 'last 20 %'}"
        if verdict(True, tail_error, tolerance) == "tracked":
            message = (f"tracked: balanced throughout, largest error over {window} {quantity(tail_error, 'm')} "
                       f"(tolerance {quantity(tolerance, 'm')})")
        else:
            message = (f"balanced but not tracking: the largest error over {window} is {quantity(tail_error, 'm')}, "
                       f"more than the {quantity(tolerance, 'm')} tolerance; there the lean swings "
                       f"±{quantity(np.degrees(lean_amplitude), 'deg')} and the output "
                       f"±{quantity(output_amplitude, 'm')}")
    above = np.flatnonzero(err >= SETTLE_TOLERANCE)
    if not balanced or (above.size and above[-1] == err.size - 1):
        settle = None
    else:
        settle = float(T[above[-1] + 1] - T[0]) if above.size else 0.0
    return Rollout(
        robot=system.name, motion=plan.motion, start=start, t=T, q=Q, dq=DQ, tau=TAU, y=Y, y_desired=YD,
        error=err, balanced=balanced, fell_at=fell_at, message=message,
        rmse_m=float(np.sqrt(np.mean(err**2))), max_error_m=float(err.max()),
        final_error_m=float(err[-1]), settle_time_s=settle,
        max_shape_rad=float(np.abs(Q[:, nx:]).max()), max_torque=float(np.abs(TAU).max()), lap=lap,
        tail_max_error_m=tail_error, tail_window_s=[float(T[tail][0]), float(t_end)],
        tail_window="last lap" if a_lap else "last 20 %", method=plan.method, duration_s=float(duration),
        sim_wall_s=float(sim_wall),
        torque_limit=limit.copy(), saturated_s=saturated * control_period, peak_demand=demand,
        extra={"mismatch": list(errors), "noise": noise, "control_period": control_period,
               "output_axes": list(system.output_axes),
               "pushes": [[p.time, list(np.atleast_1d(p.impulse))] for p in pushes]},
        tolerance_m=float(tolerance), tail_lean_amplitude_rad=lean_amplitude, tail_output_amplitude_m=output_amplitude,
    )
