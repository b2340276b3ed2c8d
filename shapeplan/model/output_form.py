"""The dynamic constraint (METHOD.md eq. 7, 18) written for the tracked output.

In decoupled coordinates the shape rows read ``M_sx q̈_x + M_ss q̈_s + h_s = 0``. With the
output ``y = C_x q_x + C_s q_s + y0`` (ground-plane position of ball, wheel or cart),
``q̈_x = C_x⁻¹ (ÿ − C_s q̈_s)`` and the constraint becomes

    B(q_s) ÿ + A(q_s) q̈_s + h_s(q_s, q̇_s) = 0,    B = M_sx C_x⁻¹,  A = M_ss − B C_s

so that the output acceleration a shape trajectory produces is

    ÿ = Γ'_y(q_s, q̇_s, q̈_s) = −B⁻¹ (A q̈_s + h_s)                       (18, for y)

This module is the one home of that form: the coefficients (:func:`output_coefficients`,
:func:`output_constraint`), the external variables a shape and an output imply
(:func:`external_from_output`), and its linearisation at the origin (:func:`output_linearization`).
The double integration of an output acceleration is the planners' (:mod:`shapeplan.planning.integration`).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ..errors import PlanningError
from .system import System

__all__ = [
    "OutputConstraint",
    "output_constraint",
    "OutputCoefficients",
    "output_coefficients",
    "external_from_output",
    "Linearization",
    "linearize",
    "output_linearization",
    "solve_batched",
    "inverse_batched",
]

#: Linearisations already computed, per System (a System's model does not change after loading).
_LINEARIZATIONS: "weakref.WeakKeyDictionary[System, Linearization]" = weakref.WeakKeyDictionary()
#: Systems whose output :func:`check_output` accepted (the output map is fixed at loading).
_INVERTIBLE_OUTPUTS: "weakref.WeakSet[System]" = weakref.WeakSet()


@dataclass(frozen=True)
class OutputConstraint:
    """Batched terms of ``B ÿ + r = 0``: ``B`` (N, m, m) and ``r = A q̈_s + h_s`` (N, m)."""

    B: np.ndarray
    r: np.ndarray

    def output_acceleration(self) -> np.ndarray:
        """Γ'_y: the output acceleration [m/s^2] the shape trajectory produces, shape (N, m)."""
        return -solve_batched(self.B, self.r)

    def residual(self, ydd: np.ndarray) -> np.ndarray:
        """Constraint residual ``B ÿ + r`` for a given output acceleration (N, m), in [N m]-type units."""
        return np.einsum("nij,nj->ni", self.B, ydd) + self.r


def solve_batched(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``x`` with ``M[n] @ x[n] = b[n]`` for a batch of small systems: M (N, m, m), b (N, m) -> (N, m).

    One and two inputs (every bundled robot) in closed form: numpy's batched LU costs more
    than the inverse dynamics of the same samples at these sizes.
    """
    m = M.shape[-1]
    if m == 1:
        return b / M[:, 0]
    if m == 2:
        a, c, d, e = M[:, 0, 0], M[:, 0, 1], M[:, 1, 0], M[:, 1, 1]
        det = a * e - c * d
        return np.stack([(e * b[:, 0] - c * b[:, 1]) / det, (a * b[:, 1] - d * b[:, 0]) / det], axis=1)
    return np.linalg.solve(M, b[..., None])[..., 0]


def inverse_batched(M: np.ndarray) -> np.ndarray:
    """Inverses of a batch of small matrices, (N, m, m) -> (N, m, m); closed form for m <= 2 (see :func:`solve_batched`)."""
    m = M.shape[-1]
    if m == 1:
        return 1.0 / M
    if m == 2:
        det = M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] * M[:, 1, 0]
        out = np.empty_like(M)
        out[:, 0, 0], out[:, 1, 1] = M[:, 1, 1] / det, M[:, 0, 0] / det
        out[:, 0, 1], out[:, 1, 0] = -M[:, 0, 1] / det, -M[:, 1, 0] / det
        return out
    return np.linalg.inv(M)


def check_output(system: System) -> None:
    """Refuse systems whose output the planners cannot invert (checked once per System)."""
    if system in _INVERTIBLE_OUTPUTS:
        return
    if system.output_nonlinearity > 1e-9:
        raise PlanningError(
            f"the output (position of link '{system.output_link}') is not a linear function of the coordinates "
            f"(deviation {system.output_nonlinearity:.3g} m): the planners need y = C q + y0"
        )
    if system.C_x.shape[0] != system.C_x.shape[1] or np.linalg.matrix_rank(system.C_x) < system.C_x.shape[0]:
        raise PlanningError(
            f"the output (position of link '{system.output_link}') is not moved independently by the external "
            f"variables (C_x = {system.C_x.tolist()}): pick another output_link in the sidecar"
        )
    _INVERTIBLE_OUTPUTS.add(system)


def output_coupling(system: System, M_sx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``B = M_sx C_x⁻¹`` and ``B C_s`` for a batch ``M_sx`` (N, m, n_x); each (N, m, p), (N, m, m)."""
    B = M_sx @ system.C_x_inverse
    return B, B @ system.C_s


def output_constraint(system: System, qs, dqs, ddqs) -> OutputConstraint:
    """Evaluate the output-form dynamic constraint on a batch of shape states (each (N, m))."""
    M_sx, rest = system.shape_rows(qs, dqs, ddqs)
    B = output_coupling(system, M_sx)[0]
    r = rest - np.einsum("nij,jk,nk->ni", B, system.C_s, np.asarray(ddqs, float).reshape(len(B), -1))
    return OutputConstraint(B, r)


@dataclass(frozen=True)
class OutputCoefficients:
    """The coefficients of ``B ÿ + A q̈_s + h_s = 0`` at a batch of shape states.

    They depend on the shape state only (not on the accelerations), so planners evaluate
    them on a coarse grid and interpolate.

    Attributes:
        B: ``M_sx C_x⁻¹``, (N, m, p).
        A: ``M_ss − B C_s``, (N, m, m).
        h: ``h_s(q_s, q̇_s)``, (N, m).
        M_sx: The coupling block in the System's coordinates, (N, m, n_x).
    """

    B: np.ndarray
    A: np.ndarray
    h: np.ndarray
    M_sx: np.ndarray

    def residual(self, ddqs: np.ndarray, ydd: np.ndarray) -> np.ndarray:
        """``A q̈_s + h_s + B ÿ`` for shape and output accelerations (N, m), (N, p)."""
        return np.einsum("nij,nj->ni", self.A, ddqs) + self.h + np.einsum("nij,nj->ni", self.B, ydd)


def output_coefficients(system: System, qs, dqs) -> OutputCoefficients:
    """:class:`OutputCoefficients` at shape states ``qs``, ``dqs`` (each (N, m)); ``m + 1`` batched RNEA calls."""
    M_sx, M_ss, h = system.shape_coefficients(qs, dqs)
    B, BC_s = output_coupling(system, M_sx)
    return OutputCoefficients(B, M_ss - BC_s, h, M_sx)


def external_from_output(system: System, y: np.ndarray, qs: np.ndarray, *, position: bool = True) -> np.ndarray:
    """The external variables (or a derivative of them) that output ``y`` implies at shape ``qs``.

    ``q_x = C_x⁻¹ (y − y0 − C_s q_s)``; for velocities and accelerations (``position=False``)
    the offset ``y0`` drops out.

    Args:
        y: Output [m] (or [m/s], [m/s^2]), (N, p), or any batch (..., p).
        qs: Shape [rad] (or its derivative), (N, m), or the same batch (..., m).

    Returns:
        (N, n_x), or (..., n_x).
    """
    offset = y - system.y0 if position else y
    return (offset - qs @ system.C_s.T) @ system.C_x_inverse.T


@dataclass(frozen=True)
class Linearization:
    """The constraint linearised at the origin: ``B0 ÿ + A0 q̈_s + G0 q_s = 0``.

    Attributes:
        A0, B0, G0: (m, m) matrices; ``G0 = ∂G_s/∂q_s`` at the origin.
        K: ``∂Γ_y/∂q_s`` at the origin, output acceleration per shape [m/s^2 per rad].
        K0: ``K⁻¹``, the static shape per output acceleration [rad per m/s^2] (eq. 15, for y).
        rates: Zero-dynamics rates λ [1/s], shape (m,): sqrt of the eigenvalues of −A0⁻¹ G0
            (real and positive for a balancing system: the unstable zero dynamics).
    """

    A0: np.ndarray
    B0: np.ndarray
    G0: np.ndarray
    K: np.ndarray
    K0: np.ndarray
    rates: np.ndarray


def linearize(system: System) -> Linearization:
    """Linearise the output-form constraint at the origin (G0 from Pinocchio's gravity derivatives)."""
    m, nx = system.n_s, system.n_x
    zero = np.zeros((1, m))
    c = output_coefficients(system, zero, zero)
    B0, A0 = c.B[0], c.A[0]
    G0 = system.gravity_jacobian(np.zeros(system.n))[0][nx:, nx:]
    K = -np.linalg.solve(B0, G0)
    mu = np.linalg.eigvals(-np.linalg.solve(A0, G0))
    rates = np.sqrt(np.abs(mu.real)) * np.sign(mu.real)
    return Linearization(A0, B0, G0, K, np.linalg.inv(K), rates)


def output_linearization(system: System) -> Linearization:
    """:func:`linearize` for ``system``, computed once per System and then cached."""
    lin = _LINEARIZATIONS.get(system)
    if lin is None:
        lin = _LINEARIZATIONS[system] = linearize(system)
    return lin
