"""Balancing and tracking controllers (METHOD.md §6, the seed's Fig. 10), designed from a System.

Two loops, as on the CMU ballbot:

* **Balancing** (inner): LQR on the linearisation about upright of the state
  ``z = (q_s, q̇_x, q̇_s)`` — the external *position* does not enter the dynamics
  (kinetic symmetry, property iii), so it is left to the outer loop. It tracks the shape
  reference ``q_s^d = q_s^p + q_s^c`` and the planned velocities, on top of the plan's
  feed-forward torques. Weights follow Bryson's rule from physical scales (a lean of
  0.05 rad, a lean rate of 0.5 rad/s, an output speed of 0.2 m/s, the torque of a 1 m/s²
  acceleration), so nothing is tuned per robot.
* **Tracking** (outer): the output error ``e = y_d − y`` becomes the lean compensation
  ``q_s^c = K⁰ (k_p e + k_d ė)`` — the lean that, held still, would produce the output
  acceleration ``k_p e + k_d ė`` (eq. 15). The response of the output to the lean has a
  right-half-plane zero at the zero-dynamics rate λ (the robot must first move the wrong
  way to lean), which caps the outer bandwidth: with the lean tracked perfectly, a PD
  through K⁰ is unstable for *every* gain, and it is the inner loop's velocity feedback
  that makes the cascade work; too much derivative gain destabilises it. So the gains are
  chosen, not guessed: over a logarithmic grid of ``k_p ∈ λ²·[1e-3, 1]`` and
  ``k_d ∈ λ·[1e-3, 3]`` (refined twice), the pair that maximises the slowest decay rate of
  the linearised closed loop of both loops, among the pairs that keep it stable at half and
  at twice the gains (a gain margin of 2 each way; every eigenvalue checked).
* **Disturbance estimate** (the tracking loop's integral action): a PD leaves an offset
  wherever the robot differs from its model, and an integrator on the output error cannot
  remove it fast — it sits behind the same right-half-plane zero. So the residual of the
  nominal equations of motion, ``d = M(q) q̈ + h(q, q̇) − F τ`` (the model error as a
  generalized force, from measured velocities and the torques actually applied), is
  filtered twice, each by a second-order low pass (``ω²/(s² + 2ωs + ω²)``, which follows a
  ramp without lag): the *matched* part (what the inputs can apply, ``F⁺ d̂``) is subtracted
  from the torques at the bandwidth ``ω_m``; the *unmatched* part (shape rows) becomes a
  lean offset ``∂G_s/∂q_s⁻¹ d̂_s`` that restores the shape rows' balance, at the lower
  bandwidth ``ω_u``. A constant model error then leaves no steady offset, and a slowly
  varying one (the centripetal lean on a circle) a small one. The bandwidths are chosen,
  not guessed: the largest pair from ``ω_u ∈ λ·{1/4, 1/8, 1/16, 1/32}``,
  ``ω_m ∈ λ·{1, 1/2, 1/4}`` whose closed loop (robot, both controllers and both filters,
  linearised) is stable on the nominal robot at half and twice the outer gains and the
  bandwidths, and on every corner of ±20 % errors in mass, inertia and COM offset at half
  and twice the bandwidths — every eigenvalue checked. Because the estimate uses the
  torques applied after saturation, saturation cannot wind it up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are

from ..errors import PlanningError
from ..model.system import System

__all__ = ["LinearModel", "linear_model", "BalancingController", "TrackingController", "DisturbanceObserver",
           "design_controllers"]

#: Relative model errors (mass, inertia, COM offset) at whose corners the observer's loop is checked.
OBSERVER_CHECK_MISMATCH = 0.2
#: Candidate unmatched and matched bandwidths of the observer, as fractions of λ (largest first).
_UNMATCHED_FRACTIONS = (1 / 4, 1 / 8, 1 / 16, 1 / 32)
_MATCHED_FRACTIONS = (1.0, 1 / 2, 1 / 4)


@dataclass(frozen=True)
class LinearModel:
    """The system linearised at the upright equilibrium: ``M0 q̈ + K_G q = F τ``.

    Attributes:
        M0: Inertia at the origin, (n, n).
        K_G: ∂G/∂q at the origin, (n, n) (zero columns for the external variables).
        F: Actuation, (n, m).
        A, B: First-order form in ``x = (q, q̇)``: (2n, 2n), (2n, m).
    """

    M0: np.ndarray
    K_G: np.ndarray
    F: np.ndarray
    A: np.ndarray
    B: np.ndarray


def linear_model(system: System) -> LinearModel:
    """Linearise ``system`` at its origin (``K_G`` from Pinocchio's analytic gravity derivatives)."""
    n = system.n
    M0 = system.mass_matrix(np.zeros(n))[0]
    K_G = system.gravity_jacobian(np.zeros(n))[0]
    Minv = np.linalg.inv(M0)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K_G, np.zeros((n, n))]])
    B = np.vstack([np.zeros((n, system.m)), Minv @ system.F])
    return LinearModel(M0, K_G, system.F, A, B)


def _reduced_indices(n_x: int, n: int) -> np.ndarray:
    """Indices of z = (q_s, q̇_x, q̇_s) in x = (q_x, q_s, q̇_x, q̇_s)."""
    return np.r_[n_x:n, n : 2 * n]


@dataclass(frozen=True)
class BalancingController:
    """LQR on ``z = (q_s − q_s^d, q̇_x − q̇_x^d, q̇_s − q̇_s^d)``: ``τ = τ_ff − K z``.

    Attributes:
        K: Gain, (m, 3m), in [N m / rad], [N m s / rad] (or [N], [N s / m] for carts).
        Q, R: The LQR weights used (Bryson's rule), (3m, 3m) and (m, m).
        eigenvalues: Closed-loop eigenvalues of the balancing loop on z [1/s], (3m,).
    """

    K: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    eigenvalues: np.ndarray

    def torque(self, tau_ff: np.ndarray, z_error: np.ndarray) -> np.ndarray:
        """Input torques (m,) from the feed-forward (m,) and the state error z (3m,)."""
        return tau_ff - self.K @ z_error


@dataclass(frozen=True)
class DisturbanceObserver:
    """Estimate of the model error as a generalized force, and what cancels it (module docstring).

    The state (4, n) holds ``d̂_m, d/dt d̂_m, d̂_u, d/dt d̂_u``: the residual
    ``M q̈ + h − F τ`` [N m or N per coordinate] filtered at the matched and the unmatched
    bandwidth.

    Attributes:
        matched_bandwidth: ω_m [rad/s] of the estimate cancelled by the torques.
        unmatched_bandwidth: ω_u [rad/s] of the estimate turned into lean.
        torque_map: ``F⁺``, (m, n): torque per generalized force.
        lean_map: (n_s, n): lean offset [rad] per generalized force (``∂G_s/∂q_s⁻¹`` on the
            shape rows of ``(I − F F⁺)``).
        decay_rate: Slowest decay rate [1/s] over every checked loop (nominal and perturbed).
    """

    matched_bandwidth: float
    unmatched_bandwidth: float
    torque_map: np.ndarray
    lean_map: np.ndarray
    decay_rate: float

    def initial_state(self) -> np.ndarray:
        """No estimated error yet, (4, n)."""
        return np.zeros((4, self.torque_map.shape[1]))

    def transition(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The filters over ``dt`` [s] as an affine map: ``state' = A state + B residual`` (explicit Euler).

        Returns ``A`` (4n, 4n) and ``B`` (4n, n) on the state flattened row by row (:meth:`initial_state`).
        Each filter ``(d̂, d/dt d̂)`` at bandwidth ω: ``d̂' = d̂ + dt (d/dt d̂ + 2ω (r − d̂))``,
        ``(d/dt d̂)' = d/dt d̂ + dt ω² (r − d̂)``.
        """
        n = self.torque_map.shape[1]
        eye = np.eye(n)
        A, B = np.eye(4 * n), np.zeros((4 * n, n))
        for block, w in ((0, self.matched_bandwidth), (2, self.unmatched_bandwidth)):
            d, rate = slice(block * n, (block + 1) * n), slice((block + 1) * n, (block + 2) * n)
            A[d, d] -= dt * 2.0 * w * eye
            A[d, rate] += dt * eye
            A[rate, d] -= dt * w**2 * eye
            B[d], B[rate] = dt * 2.0 * w * eye, dt * w**2 * eye
        return A, B

    def update(self, state: np.ndarray, residual: np.ndarray, dt: float) -> np.ndarray:
        """The state (4, n) after ``dt`` [s] with the measured residual (n,) held (:meth:`transition`)."""
        A, B = self.transition(dt)
        return (A @ state.ravel() + B @ residual).reshape(state.shape)

    def torque(self, state: np.ndarray) -> np.ndarray:
        """Input correction [N m or N], (m,), that cancels the matched estimate."""
        return -self.torque_map @ state[0]

    def lean(self, state: np.ndarray) -> np.ndarray:
        """Lean offset [rad], (n_s,), that balances the unmatched estimate."""
        return self.lean_map @ state[2]


@dataclass(frozen=True)
class TrackingController:
    """Outer PD on the output error through K⁰: ``q_s^c = K⁰ (k_p e + k_d ė)``.

    Attributes:
        kp, kd: Gains in [1/s^2] and [1/s].
        K0: Static lean per output acceleration [rad per m/s^2], (m, m).
        omega: sqrt(kp), the outer loop's natural frequency [rad/s]; ``fraction`` = omega / λ.
        zero_rate: λ, the right-half-plane zero of lean → output [1/s].
        gain_margin: Largest factor on (kp, kd) found to keep both loops stable (≥ 2 by design,
            checked up to 8); the loop is also stable at half the gains.
        eigenvalues: Closed-loop eigenvalues of both loops together [1/s], (2n,).
        decay_rate: Slowest closed-loop decay rate −max Re λ [1/s].
        observer: The disturbance estimate (its integral action), or None if no checked
            bandwidth kept the loop stable (then model error leaves an offset).
    """

    kp: float
    kd: float
    K0: np.ndarray
    omega: float
    fraction: float
    zero_rate: float
    gain_margin: float
    eigenvalues: np.ndarray
    decay_rate: float
    observer: DisturbanceObserver | None = None

    @property
    def error_gain(self) -> np.ndarray:
        """``[k_p K⁰, k_d K⁰]`` (m, 2p): lean compensation [rad] per output error and error rate (m, m/s)."""
        return np.hstack([self.kp * self.K0, self.kd * self.K0])

    def compensation(self, error: np.ndarray, error_rate: np.ndarray) -> np.ndarray:
        """Lean compensation q_s^c [rad], (m,), from the output error [m] and its rate [m/s]."""
        return self.error_gain @ np.concatenate([error, error_rate])


def _closed_loop(lin: LinearModel, system: System, K: np.ndarray, K0: np.ndarray, kp: float, kd: float) -> np.ndarray:
    """Linear closed loop of both controllers regulating to the origin, (2n, 2n)."""
    n, nx = system.n, system.n_x
    idx = _reduced_indices(nx, n)
    C = np.hstack([system.C, np.zeros_like(system.C)])  # y = C q
    Cdot = np.hstack([np.zeros_like(system.C), system.C])  # ẏ = C q̇
    # q_s^d = K0 (kp (0 - y) + kd (0 - ẏ));  z = S x - [q_s^d; 0; 0]
    S = np.eye(2 * n)[idx]
    shape_ref = np.zeros((len(idx), 2 * n))
    shape_ref[: system.n_s] = -K0 @ (kp * C + kd * Cdot)
    return lin.A - lin.B @ K @ (S - shape_ref)


def _observer_loop(nominal: LinearModel, plant: LinearModel, system: System, K: np.ndarray, K0: np.ndarray,
                   kp: float, kd: float, torque_map: np.ndarray, lean_map: np.ndarray, wm: float, wu: float) -> np.ndarray:
    """Linear closed loop with the observer, regulating to the origin, on a (possibly perturbed) plant, (6n, 6n).

    State ``(q, q̇, d̂_m, d/dt d̂_m, d̂_u, d/dt d̂_u)``; the residual is computed with the nominal model.
    """
    n, nx = system.n, system.n_x
    Iq, Idq, Im, Imd, Iu, Iud = np.split(np.eye(6 * n), 6)
    shape_ref = -K0 @ (kp * system.C @ Iq + kd * system.C @ Idq) + lean_map @ Iu
    z = np.vstack([Iq[nx:] - shape_ref, Idq[:nx], Idq[nx:]])
    u = -K @ z - torque_map @ Im
    ddq = np.linalg.solve(plant.M0, system.F @ u - plant.K_G @ Iq)
    d = nominal.M0 @ ddq + nominal.K_G @ Iq - system.F @ u
    return np.vstack([Idq, ddq, Imd + 2 * wm * (d - Im), wm**2 * (d - Im), Iud + 2 * wu * (d - Iu), wu**2 * (d - Iu)])


def _design_observer(system: System, lin: LinearModel, K: np.ndarray, K0: np.ndarray, kp: float, kd: float,
                     lam: float) -> DisturbanceObserver | None:
    """The largest checked observer bandwidths (module docstring), or None if none is stable."""
    nx = system.n_x
    torque_map = np.linalg.pinv(system.F)
    unmatched = np.eye(system.n) - system.F @ torque_map
    lean_map = np.linalg.solve(lin.K_G[nx:, nx:], unmatched[nx:])
    e = OBSERVER_CHECK_MISMATCH
    corners = [linear_model(system.perturbed(mass=1 + a, inertia=1 + b, com=1 + c))
               for a in (-e, 0.0, e) for b in (-e, 0.0, e) for c in (-e, 0.0, e) if (a, b, c) != (0.0, 0.0, 0.0)]

    def slowest(wm, wu):
        """Slowest decay rate [1/s] over every checked loop; <= 0 if one is unstable."""
        worst = -np.inf
        for f in (0.5, 1.0, 2.0):
            cases = [(lin, g) for g in (0.5, 1.0, 2.0)] + [(plant, 1.0) for plant in corners]
            for plant, g in cases:
                loop = _observer_loop(lin, plant, system, K, K0, g * kp, g * kd, torque_map, lean_map, f * wm, f * wu)
                worst = max(worst, np.linalg.eigvals(loop).real.max())
                if worst >= 0:
                    return -worst
        return -worst

    for fu in _UNMATCHED_FRACTIONS:
        for fm in _MATCHED_FRACTIONS:
            rate = slowest(fm * lam, fu * lam)
            if rate > 0:
                return DisturbanceObserver(fm * lam, fu * lam, torque_map, lean_map, float(rate))
    return None


def design_controllers(
    system: System,
    *,
    lean_scale: float = 0.05,
    rate_scale: float = 0.5,
    speed_scale: float = 0.2,
) -> tuple[BalancingController, TrackingController]:
    """Design both loops from the System (see module docstring for the choices).

    Args:
        lean_scale: Acceptable lean [rad] (Bryson weight on q_s).
        rate_scale: Acceptable lean rate [rad/s].
        speed_scale: Acceptable output speed error [m/s].
    """
    from ..model.output_form import check_output, output_linearization

    check_output(system)
    lin = linear_model(system)
    n, nx, m = system.n, system.n_x, system.m
    idx = _reduced_indices(nx, n)
    A_r, B_r = lin.A[np.ix_(idx, idx)], lin.B[idx]
    # q̇_x scale from the output speed scale: y = C_x q_x + ...
    qdx_scale = speed_scale / np.abs(system.C_x).max(axis=0)
    # torque scale: what accelerates the output at 1 m/s^2 from rest with the shape held
    acc = np.zeros((m, n))
    acc[:, :nx] = np.linalg.inv(system.C_x)
    tau_scale = max(float(np.abs(system.inverse_dynamics(np.zeros((m, n)), np.zeros((m, n)), acc)[:, :m]).max()), 1e-6)
    Q = np.diag(np.r_[np.full(system.n_s, lean_scale**-2), qdx_scale**-2, np.full(system.n_s, rate_scale**-2)])
    R = np.eye(m) * tau_scale**-2
    P = solve_continuous_are(A_r, B_r, Q, R)
    K = np.linalg.solve(R, B_r.T @ P)
    eig_inner = np.linalg.eigvals(A_r - B_r @ K)
    if not np.all(eig_inner.real < 0):
        raise PlanningError(f"the balancing LQR did not stabilise {system.name}: eigenvalues {eig_inner}")
    balancing = BalancingController(K, Q, R, eig_inner)

    olin = output_linearization(system)
    K0, lam = olin.K0, float(olin.rates.min())

    def decay(kp, kd):
        """Slowest closed-loop decay rate [1/s] if stable at 0.5x, 1x and 2x the gains, else -inf."""
        rates = []
        for factor in (0.5, 1.0, 2.0):
            re = np.linalg.eigvals(_closed_loop(lin, system, K, K0, factor * kp, factor * kd)).real.max()
            if re >= 0:
                return -np.inf
            rates.append(-re)
        return rates[1]

    best = (-np.inf, None, None)
    for kp in lam**2 * np.geomspace(1e-3, 1.0, 16):
        for kd in lam * np.geomspace(1e-3, 3.0, 16):
            best = max(best, (decay(kp, kd), kp, kd), key=lambda b: b[0])
    if not np.isfinite(best[0]):
        raise PlanningError(f"no outer tracking gains keep {system.name} stable with a gain margin of 2")
    for _ in range(2):  # refine around the best grid point
        _, kp0, kd0 = best
        for kp in kp0 * np.geomspace(0.6, 1.6, 7):
            for kd in kd0 * np.geomspace(0.6, 1.6, 7):
                best = max(best, (decay(kp, kd), kp, kd), key=lambda b: b[0])
    rate, kp, kd = best
    margin = 2.0
    for factor in (3.0, 4.0, 6.0, 8.0):
        if np.linalg.eigvals(_closed_loop(lin, system, K, K0, factor * kp, factor * kd)).real.max() < 0:
            margin = factor
        else:
            break
    eig = np.linalg.eigvals(_closed_loop(lin, system, K, K0, kp, kd))
    observer = _design_observer(system, lin, K, K0, kp, kd, lam)
    return balancing, TrackingController(kp, kd, K0, float(np.sqrt(kp)), float(np.sqrt(kp) / lam), lam, margin, eig,
                                         float(rate), observer)

