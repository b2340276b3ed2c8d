"""Double integration of an output acceleration on a time grid: the planners' ``y`` from ``ÿ``.

:func:`integrate_twice` integrates the not-a-knot quintic spline through the samples exactly
(error ~dt^6); :func:`double_integration_operator` is the same map as a matrix. The plain form
is scipy's spline (``_integrate_twice_general``); on a uniform grid, every plan's, the same
numbers come from :mod:`.uniform_integration`, in numpy alone (its docstring gives what that buys).
"""

from __future__ import annotations

import numpy as np

from .uniform_integration import integrate_uniform, prepare, unit_double_integration

__all__ = ["integrate_twice", "double_integration_operator", "prepare_integration"]

#: The fewest samples the uniform-grid path takes; fewer go through scipy's spline.
_MIN_UNIFORM = 20


def integrate_twice(t: np.ndarray, a: np.ndarray, y0: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integrate an acceleration twice on a grid (quintic spline, error ~dt^6).

    The not-a-knot quintic spline through the samples, integrated exactly: on a uniform grid by
    :func:`~shapeplan.planning.uniform_integration.integrate_uniform`, elsewhere by scipy's
    ``make_interp_spline(t, a, k=5)`` and its antiderivatives.

    Args:
        t: Times [s], (N,), increasing.
        a: Acceleration samples, (N, p).
        y0, v0: Position and velocity at ``t[0]``, (p,).

    Returns:
        Position and velocity, each (N, p).
    """
    if _is_uniform(t):
        return integrate_uniform(t, a, y0, v0)
    return _integrate_twice_general(t, a, y0, v0)


def double_integration_operator(t: np.ndarray) -> np.ndarray:
    """W (N, N) with ``integrate_twice(t, a, 0, 0)[0] == W @ a`` on a uniform grid ``t``.

    The same quintic spline as :func:`integrate_twice`, which is linear in ``a``. Spline
    interpolation commutes with scaling time, so W is ``T²`` times the operator of the unit
    interval, which depends on N only and is computed once per N.
    """
    n = t.size
    if n < _MIN_UNIFORM:
        s = np.linspace(0.0, 1.0, n)
        return (t[-1] - t[0]) ** 2 * _integrate_twice_general(s, np.eye(n), np.zeros(n), np.zeros(n))[0]
    return (t[-1] - t[0]) ** 2 * unit_double_integration(n)


def prepare_integration() -> None:
    """Build the tables every uniform grid's integrator comes from (about 1 ms, once).

    They depend on nothing but the spline's degree; the planners build them when they are
    imported, so that the first plan does not (the checker, which does not integrate, never does).
    """
    prepare()


def _is_uniform(t: np.ndarray) -> bool:
    n = t.size
    if n < _MIN_UNIFORM:
        return False
    step = float(t[-1] - t[0]) / (n - 1)
    return bool(np.abs(np.diff(t) - step).max() <= 1e-9 * step)


def _integrate_twice_general(t, a, y0, v0):
    """:func:`integrate_twice` on any increasing grid, through scipy's spline objects: the plain form."""
    from scipy.interpolate import make_interp_spline  # 0.65 s to import: non-uniform grids only

    spline = make_interp_spline(t, a, k=5)
    v = spline.antiderivative(1)
    y = spline.antiderivative(2)
    vel = v(t) - v(t[0]) + v0
    pos = y(t) - y(t[0]) - (t - t[0])[:, None] * v(t[0]) + y0 + (t - t[0])[:, None] * v0
    return pos, vel
