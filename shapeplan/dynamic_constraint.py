"""The dynamic constraint (METHOD.md eq. 7, 18) written for the tracked output.

In decoupled coordinates the shape rows read ``M_sx q̈_x + M_ss q̈_s + h_s = 0``. With the
output ``y = C_x q_x + C_s q_s + y0`` (ground-plane position of ball, wheel or cart),
``q̈_x = C_x⁻¹ (ÿ − C_s q̈_s)`` and the constraint becomes

    B(q_s) ÿ + A(q_s) q̈_s + h_s(q_s, q̇_s) = 0,    B = M_sx C_x⁻¹,  A = M_ss − B C_s

so that the output acceleration a shape trajectory produces is

    ÿ = Γ'_y(q_s, q̇_s, q̈_s) = −B⁻¹ (A q̈_s + h_s)                       (18, for y)
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from .errors import PlanningError
from .system import System

__all__ = ["OutputConstraint", "output_constraint", "Linearization", "linearize", "output_linearization"]

#: Linearisations already computed, per System (a System's model does not change after loading).
_LINEARIZATIONS: "weakref.WeakKeyDictionary[System, Linearization]" = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class OutputConstraint:
    """Batched terms of ``B ÿ + r = 0``: ``B`` (N, m, m) and ``r = A q̈_s + h_s`` (N, m)."""

    B: np.ndarray
    r: np.ndarray

    def output_acceleration(self) -> np.ndarray:
        """Γ'_y: the output acceleration [m/s^2] the shape trajectory produces, shape (N, m)."""
        return -np.linalg.solve(self.B, self.r[..., None])[..., 0]

    def residual(self, ydd: np.ndarray) -> np.ndarray:
        """Constraint residual ``B ÿ + r`` for a given output acceleration (N, m), in [N m]-type units."""
        return np.einsum("nij,nj->ni", self.B, ydd) + self.r


def check_output(system: System) -> None:
    """Refuse systems whose output the planners cannot invert."""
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


def output_constraint(system: System, qs, dqs, ddqs) -> OutputConstraint:
    """Evaluate the output-form dynamic constraint on a batch of shape states (each (N, m))."""
    M_sx, rest = system.shape_rows(qs, dqs, ddqs)
    Cx_inv = np.linalg.inv(system.C_x)
    B = M_sx @ Cx_inv
    r = rest - np.einsum("nij,jk,nk->ni", B, system.C_s, np.asarray(ddqs, float).reshape(len(B), -1))
    return OutputConstraint(B, r)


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


def linearize(system: System, step: float = 1e-6) -> Linearization:
    """Linearise the output-form constraint at the origin (central differences of G_s)."""
    m = system.n_s
    zero = np.zeros((1, m))
    c = output_constraint(system, zero, zero, zero)
    B0 = c.B[0]
    M_ss0 = system.M_ss(zero)[0]
    A0 = M_ss0 - B0 @ system.C_s
    E = np.eye(m) * step
    G0 = ((system.G_s(E) - system.G_s(-E)) / (2 * step)).T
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
