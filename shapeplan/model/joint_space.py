"""A Pinocchio model in linear coordinates of its joint space: every call to Pinocchio's dynamics.

:class:`JointSpaceDynamics` holds the model and a constant map ``v_full = P ċ`` (with
``u = P c + u0`` the full velocity-space point, the configuration its :class:`Chart`) and gives the
inertia, gravity, generalized forces, their derivatives, the potential energy and a frame's
position and Jacobian in the coordinates ``c``, one configuration at a time or batched.

The loader builds it in the independent coordinates ``r`` (``P = Gc``, the constant coupling of
mimic joints and rolling contacts) and decides the structure on it (:mod:`shapeplan.model.structure`:
the external/shape split, the upright equilibrium). The :class:`~shapeplan.model.system.System`
holds the same dynamics after the decoupling change of coordinates ``r = r_eq + T⁻¹ q``
(:meth:`JointSpaceDynamics.in_coordinates`: ``P = Gc T⁻¹``, ``u0 = Gc r_eq + offset``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .threads import POOL_SIZE, rnea_threads

__all__ = ["Chart", "JointSpaceDynamics"]


class Chart:
    """Map from a full velocity-space vector ``u`` (nv_full,) to Pinocchio's ``q`` (nq,).

    ``q = integrate(model, neutral, u)``: additive for revolute and prismatic joints,
    ``(cos, sin)`` for continuous joints, the exponential map for multi-DoF joints
    (floating, planar, spherical) — a chart about the neutral configuration.
    """

    def __init__(self, model: pin.Model):
        self.model = model
        self.neutral = pin.neutral(model)
        lin_q, lin_v, cont_q, cont_v = [], [], [], []
        self.general = False
        for joint in model.joints[1:]:
            if joint.nq == 1 and joint.nv == 1:
                lin_q.append(joint.idx_q)
                lin_v.append(joint.idx_v)
            elif joint.nq == 2 and joint.nv == 1:
                cont_q.append(joint.idx_q)
                cont_v.append(joint.idx_v)
            elif joint.nv > 0:
                self.general = True
        self._lin = (np.array(lin_q, int), np.array(lin_v, int))
        self._cont = (np.array(cont_q, int), np.array(cont_v, int))
        #: Every joint additive, in order (q = neutral + u): the common case, taken without indexing.
        self.additive = (not self.general and not cont_q and model.nq == model.nv
                         and lin_q == list(range(model.nq)) and lin_v == lin_q)

    def single(self, u: np.ndarray) -> np.ndarray:
        """``u`` (nv_full,) -> ``q`` (nq,), without batch overhead (for control loops)."""
        if self.general:
            return pin.integrate(self.model, self.neutral, u)
        if self.additive:
            return self.neutral + u
        q = self.neutral.copy()
        lq, lv = self._lin
        q[lq] += u[lv]
        cq, cv = self._cont
        q[cq] = np.cos(u[cv])
        q[cq + 1] = np.sin(u[cv])
        return q

    def tangent_map(self, u: np.ndarray, P: np.ndarray) -> np.ndarray:
        """``∂(tangent of q)/∂(coordinates)`` (nv_full, n) at ``u`` (nv_full,), for ``u = P r + u0``."""
        if not self.general:  # additive chart: d integrate(neutral, u)/du = I
            return P
        return pin.dIntegrate(self.model, self.neutral, u, pin.ARG1) @ P

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """``u`` (N, nv_full) -> ``q`` (N, nq)."""
        N = u.shape[0]
        if self.general:
            return np.stack([pin.integrate(self.model, self.neutral, u[i]) for i in range(N)])
        if self.additive:
            return self.neutral + u
        q = np.tile(self.neutral, (N, 1))
        lq, lv = self._lin
        q[:, lq] = self.neutral[lq] + u[:, lv]
        cq, cv = self._cont
        if cq.size:
            q[:, cq] = np.cos(u[:, cv])
            q[:, cq + 1] = np.sin(u[:, cv])
        return q


class JointSpaceDynamics:
    """Dynamics and kinematics of ``model`` in coordinates ``c`` (n,) with ``v_full = P ċ``.

    Single-configuration methods take ``c`` (n,); batched ones take Pinocchio configurations
    ``Qf`` (N, nq) (from :meth:`configurations` or :attr:`chart`) and full joint-space arrays
    (N, nv), and return forces over the full velocity space for the caller to project.
    Inputs are not validated here (the :class:`~shapeplan.model.system.System` validates them).

    Args:
        model: The Pinocchio model (built without mimic: couplings come through ``P``).
        P: Velocity map, ``v_full = P ċ``, shape (nv, n).
        u0: Full coordinates at ``c = 0``, ``u = P c + u0``, shape (nv,).
    """

    def __init__(self, model: pin.Model, P: np.ndarray, u0: np.ndarray):
        self.model, self.P, self.u0 = model, P, u0
        #: The chart ``u`` (N, nv) -> Pinocchio configuration (N, nq) (:class:`Chart`).
        self.chart = Chart(model)
        self._data = model.createData()
        self._pool = pin.ModelPool(model, POOL_SIZE)
        self._weightless_pool = None  # built on first use: the structure's dynamics never needs it

    def in_coordinates(self, A: np.ndarray, c0: np.ndarray) -> "JointSpaceDynamics":
        """The same dynamics in coordinates ``c'`` with ``c = c0 + A c'``: ``P' = P A``, ``u0' = P c0 + u0``.

        Args:
            A: Change of coordinates, shape (n, n') (the System's ``T⁻¹``).
            c0: Origin of the new coordinates in the current ones, shape (n,) (the upright ``r_eq``).
        """
        return JointSpaceDynamics(self.model, self.P @ A, self.P @ c0 + self.u0)

    def scaled(self, *, mass: float, inertia: float, com: float) -> "JointSpaceDynamics":
        """The same coordinates on a copy of the model with every body's mass, rotational inertia and
        COM offset scaled by the given (dimensionless, positive) factors."""
        model = pin.Model(self.model)
        for j in range(1, model.njoints):
            body = model.inertias[j]
            model.inertias[j] = pin.Inertia(body.mass * mass, body.lever * com, body.inertia * inertia)
        return JointSpaceDynamics(model, self.P, self.u0)

    # ------------------------------------------------------------------ configurations
    def configuration(self, c: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (nq,) of one point ``c`` (n,), without batch overhead."""
        return self.chart.single(self.P @ c + self.u0)

    def configurations(self, C: np.ndarray) -> np.ndarray:
        """Pinocchio configurations (N, nq) of the points ``C`` (N, n)."""
        return self.chart(C @ self.P.T + self.u0)

    # ------------------------------------------------------------------ one configuration
    def _crba(self, qf: np.ndarray) -> np.ndarray:
        """``Pᵀ M_full P`` at one configuration ``qf`` (nq,), shape (n, n), before symmetrizing."""
        return self.P.T @ pin.crba(self.model, self._data, qf) @ self.P

    def mass(self, c: np.ndarray) -> np.ndarray:
        """M(c), shape (n, n), symmetric [kg, kg m, kg m^2]."""
        M = self._crba(self.configuration(c))
        return 0.5 * (M + M.T)

    def gravity(self, c: np.ndarray) -> np.ndarray:
        """G(c) = ∂V/∂c, shape (n,) [N or N m]."""
        return self.P.T @ pin.computeGeneralizedGravity(self.model, self._data, self.configuration(c))

    def potential(self, c: np.ndarray) -> float:
        """V(c) [J]."""
        return self._potential_at(self.configuration(c))

    def _potential_at(self, qf: np.ndarray) -> float:
        return float(pin.computePotentialEnergy(self.model, self._data, qf))

    def gravity_jacobian(self, c: np.ndarray) -> np.ndarray:
        """∂G/∂c, shape (n, n), [i, k] = ∂G_i/∂c_k, from Pinocchio's analytic gravity derivatives."""
        u = self.P @ c + self.u0
        return self._gravity_jacobian_at(self.chart.single(u), u)

    def _gravity_jacobian_at(self, qf: np.ndarray, u: np.ndarray) -> np.ndarray:
        dG = pin.computeGeneralizedGravityDerivatives(self.model, self._data, qf)
        return self.P.T @ np.asarray(dG).reshape(self.model.nv, self.model.nv) @ self.chart.tangent_map(u, self.P)

    def mass_derivatives(self, c: np.ndarray) -> np.ndarray:
        """∂M/∂c, shape (n, n, n), [k, i, j] = ∂M_ij/∂c_k, from Pinocchio's analytic RNEA derivatives.

        Column j of M is the RNEA at zero velocity and unit acceleration e_j minus gravity, so
        ``∂(M e_j)/∂c = ∂RNEA(q, 0, e_j)/∂c − ∂G/∂c`` (Pinocchio has no binding for ∂M/∂q).
        """
        u = self.P @ c + self.u0
        return self._mass_derivatives_at(self.chart.single(u), u)

    def _mass_derivatives_at(self, qf: np.ndarray, u: np.ndarray) -> np.ndarray:
        P = self.P
        D = self.chart.tangent_map(u, P)  # ∂(tangent of q)/∂c (nv, n)
        nv, n = P.shape
        zero = np.zeros(nv)
        dG = pin.computeGeneralizedGravityDerivatives(self.model, self._data, qf).copy()  # views into data: copy
        dMP = np.empty((n, nv, n))  # [k, :, j]: ∂(M_full P e_j)/∂c_k
        for j in range(n):
            dtau = pin.computeRNEADerivatives(self.model, self._data, qf, zero, P[:, j].copy())[0]
            dMP[:, :, j] = ((np.asarray(dtau).reshape(nv, nv) - dG.reshape(nv, nv)) @ D).T
        return np.einsum("ai,kaj->kij", P, dMP)

    def frame_jacobian(self, u: np.ndarray, frame: int) -> np.ndarray:
        """∂(world position [m] of ``frame``)/∂c at the full coordinates ``u`` (nv,), shape (3, n):
        Pinocchio's frame Jacobian (LOCAL_WORLD_ALIGNED), chain-ruled through the chart and ``P``."""
        qf = self.chart.single(u)
        J = pin.computeFrameJacobian(self.model, self._data, qf, frame, pin.LOCAL_WORLD_ALIGNED)
        J = np.asarray(J).reshape(6, self.model.nv)  # Eigen gives (6,) when nv = 1
        return J[:3] @ self.chart.tangent_map(u, self.P)

    # ------------------------------------------------------------------ batched
    def mass_matrices(self, Qf: np.ndarray) -> np.ndarray:
        """M at each configuration of ``Qf`` (N, nq), shape (N, n, n), symmetric.

        One sample by Pinocchio's CRBA; a batch by one weightless batched RNEA whose column j
        at each sample is the acceleration ``P e_j`` (the same matrix, to rounding).
        """
        if Qf.shape[0] == 1:
            out = self._crba(Qf[0])[None]
        else:
            out = self.inertia_columns(Qf, self.P)
        return 0.5 * (out + out.transpose(0, 2, 1))

    def rnea(self, Qf: np.ndarray, V: np.ndarray, A: np.ndarray) -> np.ndarray:
        """Batched RNEA: full generalized forces (N, nv) at configurations (N, nq), joint velocities and
        accelerations (N, nv) each, on the threads :func:`shapeplan.model.threads.rnea_threads` chooses."""
        N = Qf.shape[0]
        tau = pin.rneaInParallel(rnea_threads(N), self._pool, Qf.T, V.T, A.T)
        # Eigen returns a vector when one dimension is 1: restore (nv, N) before transposing
        return np.asarray(tau).reshape(self.model.nv, N).T

    def inertia_columns(self, Qf: np.ndarray, columns: np.ndarray) -> np.ndarray:
        """``Pᵀ M_full a`` for each joint-space acceleration ``a`` of ``columns`` (nv, k) at every
        configuration of ``Qf`` (N, nq): (N, n, k), from one weightless RNEA over the k N pairs."""
        N, k = Qf.shape[0], columns.shape[1]
        forces = self._inertia_times(np.tile(Qf.T, (1, k)), np.repeat(columns, N, axis=1))
        return (self.P.T @ forces).reshape(self.P.shape[1], k, N).transpose(2, 0, 1)

    def _inertia_times(self, Q: np.ndarray, A: np.ndarray) -> np.ndarray:
        """``M_full(q) a`` for joint-major arrays (nq, N), (nv, N) -> (nv, N): batched RNEA without gravity."""
        if self._weightless_pool is None:
            weightless = pin.Model(self.model)
            weightless.gravity = pin.Motion.Zero()
            self._weightless_pool = pin.ModelPool(weightless, POOL_SIZE)
        N = Q.shape[1]
        tau = pin.rneaInParallel(rnea_threads(N), self._weightless_pool, Q, np.zeros_like(A), A)
        return np.asarray(tau).reshape(self.model.nv, N)

    def gravity_jacobian_batch(self, C: np.ndarray) -> np.ndarray:
        """:meth:`gravity_jacobian` at each point of ``C`` (N, n), shape (N, n, n)."""
        U = C @ self.P.T + self.u0
        Qf = self.chart(U)
        n = self.P.shape[1]
        out = np.empty((C.shape[0], n, n))
        for i, qf in enumerate(Qf):
            out[i] = self._gravity_jacobian_at(qf, U[i])
        return out

    def mass_derivatives_batch(self, C: np.ndarray) -> np.ndarray:
        """:meth:`mass_derivatives` at each point of ``C`` (N, n), shape (N, n, n, n)."""
        U = C @ self.P.T + self.u0
        Qf = self.chart(U)
        n = self.P.shape[1]
        out = np.empty((C.shape[0], n, n, n))
        for i, qf in enumerate(Qf):
            out[i] = self._mass_derivatives_at(qf, U[i])
        return out

    def potentials(self, Qf: np.ndarray) -> np.ndarray:
        """Potential energy [J] at each configuration of ``Qf`` (N, nq), shape (N,)."""
        return np.array([self._potential_at(qf) for qf in Qf])

    def frame_positions(self, Qf: np.ndarray, frame: int) -> np.ndarray:
        """World position [m] of ``frame`` at each configuration of ``Qf`` (N, nq), shape (N, 3)."""
        out = np.empty((Qf.shape[0], 3))
        for i, qf in enumerate(Qf):
            pin.framesForwardKinematics(self.model, self._data, qf)
            out[i] = self._data.oMf[frame].translation
        return out
