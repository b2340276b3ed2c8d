"""The dynamics in a model's independent coordinates ``r``, before the decoupling change of coordinates.

The loader decides the structure (:mod:`shapeplan.model.structure`: the external/shape split, the
upright equilibrium) on these: Pinocchio's inertia, gravity and their derivatives through the
constant coupling ``v_full = Gc ṙ`` and the chart of the configuration space (continuous joints'
cos/sin), one configuration at a time. The :class:`~shapeplan.model.system.System` built from the
result works in the decoupled coordinates ``q = T (r - r_eq)``, batched.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .system import Chart, mass_derivatives_at

__all__ = ["JointSpaceDynamics"]


class JointSpaceDynamics:
    """Inertia, gravity and potential of ``model`` in independent coordinates ``r`` (n,).

    Args:
        model: The Pinocchio model (built without mimic: couplings come through ``Gc``).
        Gc: Coupling matrix, ``v_full = Gc ṙ``, shape (nv, n).
        offset: Full coordinates at ``r = 0``, ``u = Gc r + offset``, shape (nv,).
    """

    def __init__(self, model: pin.Model, Gc: np.ndarray, offset: np.ndarray):
        self.model, self.Gc, self.offset = model, Gc, offset
        self._chart = Chart(model)
        self._data = model.createData()

    def _configuration(self, r: np.ndarray) -> np.ndarray:
        return self._chart((self.Gc @ r + self.offset)[None])[0]

    def mass(self, r: np.ndarray) -> np.ndarray:
        """M(r), shape (n, n), symmetric [kg, kg m, kg m^2]."""
        M = self.Gc.T @ pin.crba(self.model, self._data, self._configuration(r)) @ self.Gc
        return 0.5 * (M + M.T)

    def gravity(self, r: np.ndarray) -> np.ndarray:
        """G(r) = ∂V/∂r, shape (n,) [N or N m]."""
        return self.Gc.T @ pin.computeGeneralizedGravity(self.model, self._data, self._configuration(r))

    def gravity_jacobian(self, r: np.ndarray) -> np.ndarray:
        """∂G/∂r, shape (n, n), from Pinocchio's gravity derivatives."""
        u = self.Gc @ r + self.offset
        dG = pin.computeGeneralizedGravityDerivatives(self.model, self._data, self._chart.single(u))
        return self.Gc.T @ np.array(dG).reshape(self.model.nv, self.model.nv) @ self._chart.tangent_map(u, self.Gc)

    def mass_derivatives(self, r: np.ndarray) -> np.ndarray:
        """∂M/∂r, shape (n, n, n) indexed [k, i, j] (:func:`shapeplan.model.system.mass_derivatives_at`)."""
        u = self.Gc @ r + self.offset
        return mass_derivatives_at(self.model, self._data, self._chart.single(u), self._chart.tangent_map(u, self.Gc),
                                   self.Gc)

    def potential(self, r: np.ndarray) -> float:
        """V(r) [J]."""
        return float(pin.computePotentialEnergy(self.model, self._data, self._configuration(r)))
