"""Automatic structure: external/shape split, upright equilibrium, decoupling change of coordinates.

Works on the *independent* coordinates ``r`` of a model (after couplings), through callables
supplied by the loader (the methods of its :class:`~shapeplan.model.joint_space.JointSpaceDynamics`):
the inertia matrix ``M(r)`` and its derivatives, the gravity vector ``G(r)`` and its Jacobian, and
the potential energy ``V(r)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = [
    "SPLIT_TOLERANCE",
    "split_external_shape",
    "Equilibrium",
    "find_equilibrium",
    "decoupling_transform",
]

#: A coordinate is external when max ``|∂M/∂r_k|`` <= SPLIT_TOLERANCE * max ``|M|`` (per unit of r_k).
SPLIT_TOLERANCE = 1e-7
#: Gravity-function evaluations allowed per start of the equilibrium search.
_MAX_EVALUATIONS = 100


def split_external_shape(
    mass: Callable[[np.ndarray], np.ndarray],
    mass_derivatives: Callable[[np.ndarray], np.ndarray],
    samples: np.ndarray,
) -> tuple[list[int], list[int], np.ndarray, float]:
    """Split coordinates into external (M independent of them) and shape variables.

    Args:
        mass: ``r`` (n,) -> M (n, n).
        mass_derivatives: ``r`` (n,) -> ∂M/∂r (n, n, n) indexed [k, i, j] (analytic, from Pinocchio's
            RNEA derivatives: :meth:`shapeplan.model.joint_space.JointSpaceDynamics.mass_derivatives`).
        samples: Configurations to test, shape (S, n). ∂M/∂r_k ≡ 0 on an open set means
            everywhere for these analytic functions, so any spread of samples will do.

    Returns:
        ``(external, shape, max_dM, scale)``: index lists, the largest ``|∂M/∂r_k|`` found per
        coordinate (n,), and the scale max ``|M|`` the tolerance is relative to.
    """
    n = samples.shape[1]
    max_dM = np.zeros(n)
    scale = 0.0
    for r in samples:
        scale = max(scale, float(np.abs(mass(r)).max()))
        dM = mass_derivatives(r)
        max_dM = np.maximum(max_dM, np.abs(dM).reshape(n, -1).max(axis=1))
    tol = SPLIT_TOLERANCE * max(scale, 1e-12)
    external = [k for k in range(n) if max_dM[k] <= tol]
    shape = [k for k in range(n) if max_dM[k] > tol]
    return external, shape, max_dM, scale


@dataclass(frozen=True)
class Equilibrium:
    """The upright equilibrium found for the shape variables.

    Attributes:
        r: Equilibrium in the independent coordinates, shape (n,) (external ones at 0).
        residual: ``|Nᵀ G(r)|`` at the solution: gravity not balanced by the inputs [N or N m].
        potential: Potential energy there [J].
        candidates: Number of distinct equilibria found by the multi-start search.
        found: False when no start converged (``r`` is then the zero configuration).
    """

    r: np.ndarray
    residual: float
    potential: float
    candidates: int
    found: bool


def find_equilibrium(
    gravity: Callable[[np.ndarray], np.ndarray],
    potential: Callable[[np.ndarray], float],
    actuation: np.ndarray,
    shape: list[int],
    bounds: tuple[np.ndarray, np.ndarray],
    *,
    gravity_jacobian: Callable[[np.ndarray], np.ndarray] | None = None,
    starts: int = 16,
    seed: int = 0,
) -> Equilibrium:
    """Find the upright equilibrium: the shape configuration where the inputs can hold gravity.

    Solves ``Nᵀ G(r) = 0`` over the shape variables (external ones at 0), where the columns
    of ``N`` span the directions no input can push (``Nᵀ F = 0``). Of all solutions found
    from a seeded multi-start, the one of highest potential energy is "upright" (the
    balancing systems of this class are destabilised by gravity); ties go to the one nearest
    the zero configuration.

    Args:
        gravity: ``r`` (n,) -> G (n,).
        potential: ``r`` (n,) -> V in [J].
        actuation: Input matrix in ``r`` coordinates, shape (n, m).
        shape: Indices of the shape variables.
        bounds: Lower and upper search bounds for every coordinate, each shape (n,).
        gravity_jacobian: ``r`` (n,) -> ∂G/∂r (n, n); finite differences when ``None``.
    """
    n = actuation.shape[0]
    r0 = np.zeros(n)
    u, sv, _ = np.linalg.svd(actuation, full_matrices=True)
    rank = int(np.sum(sv > 1e-10 * max(sv.max(initial=0.0), 1e-300)))
    N = u[:, rank:]
    if not shape or N.shape[1] == 0:
        res = 0.0 if N.shape[1] == 0 else float(np.abs(N.T @ gravity(r0)).max(initial=0.0))
        return Equilibrium(r0, res, float(potential(r0)), 1, True)

    idx = np.array(shape)
    lo, hi = bounds[0][idx], bounds[1][idx]
    scale = max(float(np.abs(gravity(r0)).max()), 1e-9)
    for _ in range(3):
        probe = r0.copy()
        probe[idx] = np.random.default_rng(seed).uniform(lo, hi)
        scale = max(scale, float(np.abs(gravity(probe)).max()))

    def residual(z):
        r = r0.copy()
        r[idx] = z
        return N.T @ gravity(r)

    def jacobian(z):
        r = r0.copy()
        r[idx] = z
        return (N.T @ gravity_jacobian(r))[:, idx]

    jac = jacobian if gravity_jacobian is not None else _forward_difference(residual)
    rng = np.random.default_rng(seed)
    seeds = [np.clip(np.zeros(idx.size), lo, hi)] + list(rng.uniform(lo, hi, size=(starts, idx.size)))
    found: list[tuple[float, float, np.ndarray, float]] = []
    for z0 in seeds:
        z, fun = _bounded_least_squares(residual, jac, z0, lo, hi)
        res = float(np.abs(fun).max(initial=0.0))
        # A zero the projected steps walked onto the edge of the search box is where the box stopped
        # them (a gimbal's corner, say), not a pose; one at the start itself (a gripper at its limit) is.
        tiny = 1e-9 * (1.0 + np.abs(z))
        walked_to_edge = np.any((np.minimum(z - lo, hi - z) <= tiny) & (np.abs(z - z0) > tiny))
        if res <= 1e-9 * scale and not walked_to_edge:
            r = r0.copy()
            r[idx] = z
            found.append((float(potential(r)), float(np.linalg.norm(z)), r, res))
    if not found:
        return Equilibrium(r0, float(np.abs(residual(np.zeros(idx.size))).max()), float(potential(r0)), 0, False)
    top = max(v for v, *_ in found)
    tol = 1e-9 * max(abs(top), 1.0)
    upright = [f for f in found if f[0] >= top - tol]
    best = min(upright, key=lambda f: f[1])
    distinct = []
    for f in found:
        if all(np.abs(f[2] - g).max() > 1e-6 for g in distinct):
            distinct.append(f[2])
    return Equilibrium(best[2], best[3], best[0], len(distinct), True)


def _forward_difference(fun: Callable[[np.ndarray], np.ndarray]) -> Callable[[np.ndarray], np.ndarray]:
    """Jacobian of ``fun`` by forward differences (step ``sqrt(eps)`` relative to each coordinate)."""

    def jacobian(z: np.ndarray) -> np.ndarray:
        f0 = fun(z)
        out = np.empty((f0.size, z.size))
        for k in range(z.size):
            step = np.sqrt(np.finfo(float).eps) * max(1.0, abs(z[k]))
            e = z.copy()
            e[k] += step
            out[:, k] = (fun(e) - f0) / step
        return out

    return jacobian


def _bounded_least_squares(
    fun: Callable[[np.ndarray], np.ndarray],
    jac: Callable[[np.ndarray], np.ndarray],
    z0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """A zero of ``fun`` in the box ``[lo, hi]``: Levenberg–Marquardt with projected steps.

    Small and dependency-free (the checker runs it at every load, and scipy's optimiser costs
    more to import than the whole check): quadratic convergence near a regular zero, the
    damping takes over near singular Jacobians. At most :data:`_MAX_EVALUATIONS` evaluations
    of ``fun``.

    Returns:
        ``(z, fun(z))``: the best point found (shape of ``z0``) and its residual.
    """
    z = np.clip(np.asarray(z0, float), lo, hi)
    f = fun(z)
    cost = float(f @ f)
    damping = None
    evaluations = 1
    while evaluations < _MAX_EVALUATIONS and cost > 0.0:
        J = jac(z)
        H = J.T @ J
        g = J.T @ f
        if damping is None:
            damping = 1e-3 * max(float(np.diag(H).max(initial=0.0)), 1e-300)
        while evaluations < _MAX_EVALUATIONS:
            try:
                step = np.linalg.solve(H + damping * np.eye(z.size), -g)
            except np.linalg.LinAlgError:
                step = np.zeros_like(z)
            trial = np.clip(z + step, lo, hi)
            moved = float(np.abs(trial - z).max(initial=0.0))
            if moved <= 1e-15 * (1.0 + float(np.abs(z).max(initial=0.0))):
                return z, f  # no representable progress left: a zero, or a minimum of |f| on the box
            f_trial = fun(trial)
            evaluations += 1
            cost_trial = float(f_trial @ f_trial)
            if np.isfinite(cost_trial) and cost_trial < cost:
                z, f, cost = trial, f_trial, cost_trial
                damping = max(damping / 3.0, 1e-300)
                break
            damping *= 4.0
            if not np.isfinite(damping):
                return z, f
    return z, f


def decoupling_transform(
    actuation: np.ndarray, external: list[int], shape: list[int]
) -> tuple[np.ndarray, bool, float]:
    """The linear change of coordinates that removes input coupling (METHOD.md §5).

    With ``F`` the constant input matrix in ``r`` (n, m), ``q_x = Fᵀ r`` and ``q_s = r_shape``
    give ``F' = T^{-T} F = [I; 0]``. This needs as many inputs as external variables and the
    external rows ``F_x`` invertible; otherwise the coordinates are only reordered.

    Returns:
        ``(T, decoupled, cond)``: T (n, n) with ``q = T r``; whether the coupling was removed;
        the condition number of ``F_x`` (inf when not square).
    """
    n, m = actuation.shape
    order = list(external) + list(shape)
    select = np.eye(n)[order]
    if m == len(external) and m > 0:
        F_x = actuation[external]
        cond = float(np.linalg.cond(F_x))
        if np.isfinite(cond) and cond < 1e10:
            T = np.vstack([actuation.T, np.eye(n)[list(shape)]])
            return T, True, cond
        return select, False, cond
    return select, False, float("inf")
