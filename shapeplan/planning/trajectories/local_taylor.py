"""Degree-9 polynomial segments summed as local Taylor expansions, all derivative orders at once.

The rest-to-rest motion, the blend between two boundary states and the waypoint spline are
all degree-9 polynomials on each segment between knots. Each is evaluated here the same way
(:class:`_LocalTaylor`): from its derivatives 0..9 at the start, the middle and the end of
every segment, as a Taylor sum about the nearest of the three, every derivative order and
component in one matrix product. Before the first knot and after the last, the 4th-order
expansions of the end states continue the motion.

scipy's ``BPoly`` (for the blend between two states) is imported only when such a
polynomial is built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .trajectory import MAX_ORDER, _frozen

#: Degree of the polynomial that meets position and derivatives 1..4 at both ends.
_DEGREE = 2 * MAX_ORDER + 1


def _centre_derivatives(start: np.ndarray, goal: np.ndarray, T: float, centres: np.ndarray) -> np.ndarray:
    """Derivatives 0..9 at times ``centres`` [s] (0 first, T last) of the degree-9 polynomial
    from state ``start`` at 0 to ``goal`` at T (states (5, dim)), shape (len(centres), 10, dim).

    The polynomial is the Bernstein one in normalised time ``s = t / T`` whose control points
    the 10 conditions per component fix exactly, by a triangular recursion from each end
    (``BPoly.from_derivatives``); its derivatives come by de Casteljau's algorithm and
    ``d^k/dt^k = T^-k d^k/ds^k``. At the ends, rows 0..4 are the given states themselves, so
    they come back exactly.
    """
    # about the middle position, so that the control points' differences do not lose the
    # derivatives' digits to a large position
    middle = 0.5 * (start[0] + goal[0])
    offset = np.zeros_like(start)
    offset[0] = middle
    from scipy.interpolate import BPoly  # 0.65 s to import: only the motions that blend pay it

    scale = T ** np.arange(MAX_ORDER + 1)[:, None]
    poly = BPoly.from_derivatives([0.0, 1.0], [(start - offset) * scale, (goal - offset) * scale])
    out = np.stack([poly(centres / T, nu=k) / T**k for k in range(_DEGREE + 1)], axis=1)
    out[:, 0] += middle
    out[0, : MAX_ORDER + 1] = start
    out[-1, : MAX_ORDER + 1] = goal
    return out


def _taylor_table(derivs: np.ndarray, top: int) -> np.ndarray:
    """Coefficients of the Taylor expansion whose derivatives at its centre are ``derivs[:top]``.

    Entry ``[k * dim + d, j]`` multiplies ``tau^j`` in derivative k of component d: it is
    ``derivs[k + j, d] / j!`` (zero past ``top``). Trailing zero columns are dropped, so a
    state at rest is a table of one column: a hold costs no arithmetic.
    """
    table = np.zeros((MAX_ORDER + 1, derivs.shape[1], top))
    for k in range(min(top, MAX_ORDER + 1)):
        table[k, :, : top - k] = derivs[k:top].T
    table = table.reshape(-1, top) / [math.factorial(j) for j in range(top)]
    used = np.flatnonzero(np.any(table != 0.0, axis=0))
    return _frozen(np.ascontiguousarray(table[:, : int(used[-1]) + 1 if used.size else 1]))


def _powers(tau: np.ndarray, terms: int) -> np.ndarray:
    """``tau^j`` for j = 0..terms-1 at offsets tau (N,), shape (terms, N), by doubling blocks.

    With a table of :func:`_taylor_table`, ``table @ _powers(tau, table.shape[1])`` sums the
    expansion for every derivative order and component in one product; at ``tau = 0`` it
    is ``table[:, 0]`` exactly.
    """
    powers = np.empty((terms, tau.size))
    powers[0] = 1.0
    if terms > 1:
        powers[1] = tau
    done = 2
    while done < terms:  # powers[done:done + k] = powers[:k] tau^done
        k = min(done, terms - done)
        np.multiply(powers[done - 1], tau, out=powers[done])
        np.multiply(powers[1:k], powers[done], out=powers[done + 1 : done + k])
        done += k
    return powers


def _time_major(rows: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Rows ``(order * dim + component, N)`` copied into ``out`` of the contract's shape
    ``(orders, N, dim)``, and ``out``.

    One strided copy of whole rows per component: far cheaper than a transposing copy
    with an inner length of ``dim``.
    """
    orders, _, dim = out.shape
    by_order = rows[: orders * dim].reshape(orders, dim, -1)
    for d in range(dim):
        out[:, :, d] = by_order[:, d]
    return out


@dataclass(frozen=True, eq=False)
class _LocalTaylor:
    """Degree-9 polynomial segments between knots, each summed about the nearest of its start,
    middle and end, all derivative orders at once.

    Each centre serves the times within a quarter of its segment, so ``tau`` stays small and
    the power sum never cancels the way one power form over a whole segment does near its
    far end. The end expansions start from the given states: a state at rest makes the
    leading terms exactly zero (``s^5`` relative precision for a rest-to-rest move, whose
    symmetry ``b(1 - s) = 1 - b(s)`` is then kept to rounding), and at either end the given
    state returns exactly. Before the first knot and after the last the 4th-order
    expansions of the end states continue it (a hold, exactly, for a state at rest).

    Attributes:
        dim: Number of components.
        edges: Upper ends in [s] of the regions of time but the last, shape (3 K + 1,) for K
            segments: the first knot (the times up to it take the 4th-order expansion about
            it), then those each centre serves; the times after the last knot take the
            4th-order expansion about it.
        around: Expansion centre in [s] of each region, 3 K + 2 of them.
        tables: Coefficient table of each region (see :func:`_taylor_table`).
    """

    dim: int
    edges: np.ndarray
    around: tuple[float, ...]
    tables: tuple[np.ndarray, ...]

    @classmethod
    def between(cls, start: np.ndarray, goal: np.ndarray, duration: float) -> _LocalTaylor:
        """The polynomial from state ``start`` at 0 to ``goal`` at ``duration`` [s], states (5, dim)."""
        centres = np.array([0.0, 0.5 * duration, duration])
        return cls.of_segments(np.array([0.0, duration]), _centre_derivatives(start, goal, duration, centres)[None])

    @classmethod
    def of_segments(cls, knots: np.ndarray, derivs: np.ndarray) -> _LocalTaylor:
        """Segments between ``knots`` (K + 1,) [s], increasing, from their derivatives 0..9 at
        their start, middle and end, ``derivs`` of shape (K, 3, 10, dim)."""
        edges, around = [knots[0]], [knots[0]]
        tables = [_taylor_table(derivs[0, 0], MAX_ORDER + 1)]
        for (a, b), segment in zip(zip(knots[:-1], knots[1:]), derivs):
            middle = 0.5 * (a + b)
            for centre, bound, d in zip((a, middle, b), (0.5 * (a + middle), 0.5 * (middle + b), b), segment):
                edges.append(bound)
                around.append(centre)
                tables.append(_taylor_table(d, _DEGREE + 1))
        around.append(knots[-1])
        tables.append(_taylor_table(derivs[-1, -1], MAX_ORDER + 1))
        return cls(derivs.shape[-1], _frozen(np.array(edges, dtype=float)), tuple(map(float, around)), tuple(tables))

    def __call__(self, t: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Fill ``out`` (orders, N, dim) with orders 0..orders-1 at times t (N,) [s], non-decreasing."""
        # before 0 | about each centre | after the end, for times in increasing order; a time
        # on a bound gets the same value from either side (to rounding; exactly at the ends)
        cuts = [0, *np.searchsorted(t, self.edges, side="right").tolist(), t.size]
        moving = [k for k, table in enumerate(self.tables) if table.shape[1] > 1 and cuts[k] < cuts[k + 1]]
        if moving:
            # offsets and powers once, over the span of the regions that are not holds
            first, last = cuts[moving[0]], cuts[moving[-1] + 1]
            tau = t[first:last].copy()
            for k in moving:
                if self.around[k]:
                    tau[cuts[k] - first : cuts[k + 1] - first] -= self.around[k]
            powers = _powers(tau, max(self.tables[k].shape[1] for k in moving))
            # filled as (order, component) rows along time, then turned time-major per component;
            # every order is computed whatever is asked, so that evaluate(t, k) is derivatives(t)[k] bit for bit
            rows = np.empty((self.tables[0].shape[0], last - first))
            for k in moving:
                table = self.tables[k]
                a, b = cuts[k] - first, cuts[k + 1] - first
                np.matmul(table, powers[: table.shape[1], a:b], out=rows[:, a:b])
            _time_major(rows, out[:, first:last])
        # then the holds (a table of one column), straight into out
        orders, _, dim = out.shape
        for k, table in enumerate(self.tables):
            if k not in moving and cuts[k] < cuts[k + 1]:
                for d in range(dim):
                    out[:, cuts[k] : cuts[k + 1], d] = table[d : orders * dim : dim]
        return out
