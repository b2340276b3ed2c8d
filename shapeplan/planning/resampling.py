"""Resampling a smooth function of time from a uniform grid: how the planners carry M_sx between grids.

The coupling block ``M_sx(q_s)`` is smooth in time and multiplies only the shape rows'
residual when a plan is judged (:func:`~shapeplan.planning.planner.evaluate_output`), so every
planner evaluates it with Pinocchio on a coarse uniform grid and resamples it onto the plan's:
the exact method from its coarse grid, the paper method from its fit's nodes (tied maps) or
from nodes 0.1 s apart (free maps). :func:`resample_uniform` is that resampling, for all three.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["resample_uniform", "POINTS"]

#: Samples each interpolated value uses: cubic. On every bundled robot's paper motions the judged errors
#: move by at most 4e-15 m against a spectral resampling (exact method, whose M_sx it leaves within 1e-7
#: of Pinocchio's) and by 7e-9 of themselves against a quintic spline (free maps); the tied maps' by
#: 4e-8 of themselves against a degree-7 stencil (ballbot).
POINTS = 4


def resample_uniform(start: float, step: float, values: np.ndarray, t: np.ndarray, points: int = POINTS) -> np.ndarray:
    """Local Lagrange interpolation of samples on a uniform grid: degree ``points − 1``, error O(step^points).

    Each time uses the ``points`` nodes around it (shifted inwards at the ends), so the cost
    is O(N points) numpy work and no spline has to be built.

    Args:
        start, step: First node and node spacing [s] (n nodes).
        values: Samples at the nodes, (n, ...), n >= ``points``.
        t: Times to interpolate at [s], (N,), within [start, start + (n − 1) step].

    Returns:
        (N, ...).
    """
    n = values.shape[0]
    u = (np.asarray(t, float) - start) / step
    first = np.minimum(np.maximum(np.floor(u).astype(int) - (points // 2 - 1), 0), n - points)
    s = u - first  # position within the stencil, in node spacings
    # Lagrange basis polynomials in power form: L_j(s) = Σ_d C[d, j] s^d (inverse Vandermonde)
    powers = np.empty((s.size, points))
    powers[:, 0] = 1.0
    for d in range(1, points):
        powers[:, d] = powers[:, d - 1] * s
    weights = powers @ _lagrange_power_basis(points)
    flat = values.reshape(n, -1)
    out = weights[:, :1] * np.take(flat, first, axis=0)
    for j in range(1, points):
        out += weights[:, j : j + 1] * np.take(flat, first + j, axis=0)
    return out.reshape(s.size, *values.shape[1:])


@lru_cache(maxsize=4)
def _lagrange_power_basis(points: int) -> np.ndarray:
    """Coefficients ``C[d, j]`` of the Lagrange basis on nodes 0..points−1: ``L_j(s) = Σ_d C[d, j] s^d``."""
    return np.linalg.inv(np.vander(np.arange(points, dtype=float), points, increasing=True))
