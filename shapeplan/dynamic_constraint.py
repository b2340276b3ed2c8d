"""The dynamic constraint (METHOD.md eq. 7, 18) written for the tracked output.

In decoupled coordinates the shape rows read ``M_sx q̈_x + M_ss q̈_s + h_s = 0``. With the
output ``y = C_x q_x + C_s q_s + y0`` (ground-plane position of ball, wheel or cart),
``q̈_x = C_x⁻¹ (ÿ − C_s q̈_s)`` and the constraint becomes

    B(q_s) ÿ + A(q_s) q̈_s + h_s(q_s, q̇_s) = 0,    B = M_sx C_x⁻¹,  A = M_ss − B C_s

so that the output acceleration a shape trajectory produces is

    ÿ = Γ'_y(q_s, q̇_s, q̈_s) = −B⁻¹ (A q̈_s + h_s)                       (18, for y)

This module is the one home of that form: the coefficients (:func:`output_coefficients`,
:func:`output_constraint`), the external variables a shape and an output imply
(:func:`external_from_output`), and the double integration of an output acceleration
(:func:`integrate_twice`, and its matrix form :func:`double_integration_operator`).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .errors import PlanningError
from .system import System

__all__ = [
    "OutputConstraint",
    "output_constraint",
    "OutputCoefficients",
    "output_coefficients",
    "external_from_output",
    "integrate_twice",
    "double_integration_operator",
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


def integrate_twice(t: np.ndarray, a: np.ndarray, y0: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integrate an acceleration twice on a grid (quintic spline, error ~dt^6).

    The not-a-knot quintic spline through the samples, integrated exactly. On a uniform grid
    (every plan's) the spline's collocation matrix is factored once per sample count and
    the two antiderivatives are evaluated as banded products (:func:`_unit_integrator`): the
    same spline as ``scipy.interpolate.make_interp_spline(t, a, k=5)`` at a fraction of the
    cost, which would otherwise be that of the plan's inverse dynamics.

    Args:
        t: Times [s], (N,), increasing.
        a: Acceleration samples, (N, p).
        y0, v0: Position and velocity at ``t[0]``, (p,).

    Returns:
        Position and velocity, each (N, p).
    """
    n = t.size
    span = float(t[-1] - t[0])
    uniform = n >= _MIN_UNIFORM and np.abs(np.diff(t) - span / (n - 1)).max() <= 1e-9 * span / (n - 1)
    if not uniform:
        return _integrate_twice_general(t, a, y0, v0)
    from scipy.linalg.lapack import dgbtrs  # loaded with the planners' scipy.interpolate: no import cost here

    lu, piv, dt5, dt6, E6, E7 = _unit_integrator(n)
    c, info = dgbtrs(lu, _K, _K, np.asarray(a, float), piv)
    c1, c2 = _antiderivative_coefficients(c, dt5, dt6)
    vel = span * (E6 @ c1) + v0
    pos = span**2 * (E7 @ c2) + y0 + (t - t[0])[:, None] * v0
    return pos, vel


#: Degree of the integration spline, and the fewest samples the factored path takes.
_K = 5
_MIN_UNIFORM = 4 * _K


def _antiderivative_coefficients(c: np.ndarray, dt5: np.ndarray, dt6: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """B-spline coefficients (n + 1, p), (n + 2, p) of the first two antiderivatives of the spline with
    coefficients ``c`` (n, p), as scipy's ``splantider``, in units of the span (knot-span weights of
    :func:`_unit_integrator`)."""
    c1 = np.zeros((c.shape[0] + 1, c.shape[1]))
    np.cumsum(c * (dt5[:, None] / (_K + 1)), axis=0, out=c1[1:])
    c2 = np.zeros((c.shape[0] + 2, c.shape[1]))
    np.cumsum(c1 * (dt6[:, None] / (_K + 2)), axis=0, out=c2[1:])
    return c1, c2


def _integrate_twice_general(t, a, y0, v0):
    """:func:`integrate_twice` on any increasing grid, through scipy's spline objects."""
    from scipy.interpolate import make_interp_spline  # planning only: the checker does not pay its import

    spline = make_interp_spline(t, a, k=_K)
    v = spline.antiderivative(1)
    y = spline.antiderivative(2)
    vel = v(t) - v(t[0]) + v0
    pos = y(t) - y(t[0]) - (t - t[0])[:, None] * v(t[0]) + y0 + (t - t[0])[:, None] * v0
    return pos, vel


def _bspline_rows(x: np.ndarray, knots: np.ndarray, k: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """The non-zero B-splines of every degree up to ``k`` at each of ``x`` (de Boor's triangular recurrence).

    Returns:
        ``(mu, values)``: the knot span of each point (rows,), and for each degree j ≤ k the
        ``j + 1`` B-splines of degree j on these knots that are non-zero there, from index
        ``mu − j`` (rows, j + 1), as in scipy's ``BSpline.design_matrix``.
    """
    # knot span of each point in [t_k, t_{-k-1}]; the right end belongs to the last non-empty span
    mu = np.searchsorted(knots[k : knots.size - k - 1], x, side="right") - 1 + k
    # every knot the recurrence reads, less x: d[:, k - 1 + o] = t[mu + o] - x for o = 1 - k .. k
    d = knots[mu[:, None] + np.arange(1 - k, k + 1)] - x[:, None]
    values = [np.ones((x.size, 1))]
    for j in range(1, k + 1):
        right, left = d[:, k : k + j], d[:, k - j : k]  # t[mu + 1 + r] - x and t[mu + 1 - j + r] - x, r < j
        temp = values[-1] / (right - left)
        new = np.empty((x.size, j + 1))
        new[:, :j] = right * temp
        new[:, j] = 0.0
        new[:, 1:] -= left * temp
        values.append(new)
    return mu, values


class _BandedDesign:
    """A B-spline design matrix at uniform samples: row i holds ``k + 1`` values from column ``start[i]``.

    Only the rows near the ends are computed (:func:`_bspline_rows`) and kept, as two small
    dense blocks; inside, the knots are uniform and every row is the last left end row
    shifted by one more column. So a design of any length is its end rows (stretching one is
    O(1)), and a product with it is the two blocks plus ``k + 1`` shifted slices inside.
    """

    #: Rows computed at each end; beyond them the rows repeat (the not-a-knot ends reach 2k + 2, and the
    #: factors of the collocation matrix need 30 rows to reach their fixed point: :func:`_stretched_factors`).
    EDGE = 8 * _K

    def __init__(self, u: np.ndarray, knots: np.ndarray, k: int):
        mu, values = _bspline_rows(u[self.end_rows(u.size)], knots, k)
        self._set(u.size, mu - k, values[k], knots.size - k - 1)

    @classmethod
    def end_rows(cls, n: int) -> np.ndarray:
        """The rows computed for ``n`` samples: ``EDGE`` at each end (all of them on short grids)."""
        edge = min(cls.EDGE, (n + 1) // 2)
        return np.concatenate([np.arange(edge), np.arange(n - edge, n)])

    @classmethod
    def from_rows(cls, n: int, first: np.ndarray, values: np.ndarray, width: int) -> "_BandedDesign":
        """The design of ``n`` samples from its :meth:`end_rows`: first columns and values, and its column count."""
        out = object.__new__(cls)
        out._set(n, first, values, width)
        return out

    def _set(self, n: int, first: np.ndarray, values: np.ndarray, width: int) -> None:
        self.n, self.width, self.edge = n, width, first.size // 2
        self._first, self._values = first, values  # the end rows, left then right
        edge, k1 = self.edge, values.shape[1]
        # the end rows as two dense blocks, over the columns they reach
        self._left_columns = int(first[edge - 1]) + k1
        self._right_start = int(first[edge])
        self._left = self._block(slice(0, edge), 0, self._left_columns)
        self._right = self._block(slice(edge, None), self._right_start, width)

    def _block(self, rows: slice, first_column: int, stop: int) -> np.ndarray:
        first, values = self._first[rows], self._values[rows]
        block = np.zeros((first.size, stop - first_column))
        block[np.arange(first.size)[:, None], first[:, None] - first_column + np.arange(values.shape[1])] = values
        return block

    @property
    def start(self) -> np.ndarray:
        """First column of every row, (n,)."""
        edge, n = self.edge, self.n
        out = np.empty(n, dtype=int)
        out[:edge], out[n - edge :] = self._first[:edge], self._first[edge:]
        out[edge : n - edge] = self._first[edge - 1] + np.arange(1, n - 2 * edge + 1)
        return out

    @property
    def values(self) -> np.ndarray:
        """The non-zero values of every row, (n, k + 1)."""
        edge, n = self.edge, self.n
        out = np.empty((n, self._values.shape[1]))
        out[:edge], out[n - edge :] = self._values[:edge], self._values[edge:]
        out[edge : n - edge] = self._values[edge - 1]
        return out

    @property
    def columns(self) -> np.ndarray:
        """Column of every entry, (n, k + 1)."""
        return self.start[:, None] + np.arange(self._values.shape[1])

    def stretched(self, n: int) -> "_BandedDesign":
        """The same design for ``n`` uniform samples (this one having ``2 EDGE`` rows or more, ``n`` at least
        :data:`_MIN_STRETCH`): B-spline values on uniform knots do not depend on the spacing, so the end rows
        are this one's (fewer of them on a shorter grid), the right ones shifted by the extra (or fewer) columns."""
        extra, edge = n - self.n, min(self.edge, (n + 1) // 2)
        assert self.n >= 2 * self.EDGE and n >= _MIN_STRETCH, "stretch a design with uniform rows inside"
        out = object.__new__(_BandedDesign)
        out.n, out.width, out.edge = n, self.width + extra, edge
        # a shorter grid than two of these edges keeps the outer end rows, and the parts of the blocks they reach
        left, right = slice(0, edge), slice(2 * self.edge - edge, 2 * self.edge)
        out._first = np.concatenate([self._first[left], self._first[right] + extra])
        out._values = np.concatenate([self._values[left], self._values[right]])
        out._left_columns = int(out._first[edge - 1]) + self._values.shape[1]
        out._left = self._left[:edge, : out._left_columns]
        skipped = int(self._first[right.start]) - self._right_start  # columns before the kept right rows
        out._right = self._right[self.edge - edge :, skipped:]
        out._right_start = self._right_start + skipped + extra
        return out

    def __matmul__(self, c: np.ndarray) -> np.ndarray:
        """The matrix times coefficients ``c`` (columns, p) -> (n, p)."""
        n, edge = self.n, self.edge
        out = np.empty((n, c.shape[1]))
        out[:edge] = self._left @ c[: self._left_columns]
        out[n - edge :] = self._right @ c[self._right_start :]
        inner = n - 2 * edge
        if inner > 0:  # the same row, shifted: a correlation of each column of c with it
            s, v = int(self._first[edge - 1]) + 1, self._values[edge - 1]
            for col in range(c.shape[1]):
                out[edge : n - edge, col] = np.correlate(c[s : s + inner + v.size - 1, col], v, mode="valid")
        return out

    def toarray(self) -> np.ndarray:
        """The dense matrix, (n, columns)."""
        dense = np.zeros((self.n, self.width))
        dense[np.arange(self.n)[:, None], self.columns] = self.values
        return dense


#: Sample count of the designs and factors that longer grids stretch (:meth:`_BandedDesign.stretched`).
_REFERENCE_SAMPLES = 4 * _BandedDesign.EDGE
#: The fewest samples whose designs are stretched ones: the rows that see the repeated end knots are
#: the first and last 10 (degree 7), and stretching keeps at least half of the grid's rows at each end.
_MIN_STRETCH = 48


def _designs(n: int) -> tuple[_BandedDesign, ...]:
    """Design matrices of the quintic not-a-knot spline through ``n`` uniform samples of [0, 1] and
    of its first two antiderivatives, at the samples: (n, n), (n, n + 1), (n, n + 2)."""
    if n >= _MIN_STRETCH and n != _REFERENCE_SAMPLES:
        return tuple(d.stretched(n) for d in _reference()[0])
    u = np.linspace(0.0, 1.0, n)
    t5, t6 = _knots(n)
    t7 = np.r_[t6[0], t6, t6[-1]]
    # one recurrence on the knots of the second antiderivative gives all three: the B-splines of
    # degree k and k + 1 on them are those on t5 and t6 (same knots, the extra end ones unused)
    mu, values = _bspline_rows(u[_BandedDesign.end_rows(n)], t7, _K + 2)
    first = mu - (_K + 2)
    return tuple(_BandedDesign.from_rows(n, first, values[k], knots.size - k - 1)
                 for k, knots in ((_K, t5), (_K + 1, t6), (_K + 2, t7)))


def _knots(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Knots of the quintic not-a-knot spline through ``n`` uniform samples of [0, 1] (n + 6,), and of its antiderivative."""
    u = np.linspace(0.0, 1.0, n)
    h = (_K + 1) // 2  # not-a-knot: the samples nearest each end are not knots
    t5 = np.concatenate([np.zeros(_K + 1), u[h:-h], np.ones(_K + 1)])
    return t5, np.concatenate([[0.0], t5, [1.0]])


def _factors(design: _BandedDesign) -> tuple[np.ndarray, np.ndarray]:
    """LU factors (LAPACK band storage) and pivots of a collocation matrix."""
    from scipy.linalg.lapack import dgbtrf

    n = design.n
    # LAPACK band storage ab[2k + i - j, j] = A[i, j], filled through its flat (column-major) view
    ab = np.zeros((3 * _K + 1, n), order="F")
    columns = design.columns
    flat = columns * (3 * _K + 1) + 2 * _K + np.arange(n)[:, None] - columns
    ab.reshape(-1, order="F")[flat.ravel()] = design.values.ravel()
    lu, piv, info = dgbtrf(ab, _K, _K)
    if info != 0:
        raise PlanningError(f"the quintic spline through {n} samples is singular (LAPACK info {info})")
    return lu, piv


@lru_cache(maxsize=1)
def _reference() -> tuple[tuple[_BandedDesign, ...], tuple[np.ndarray, np.ndarray]]:
    """The designs and the collocation factors of :data:`_REFERENCE_SAMPLES` samples, which longer grids stretch."""
    designs = _designs(_REFERENCE_SAMPLES)
    return designs, _factors(designs[0])


def _stretched_factors(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The collocation factors for ``n > _REFERENCE_SAMPLES`` samples, from the reference's.

    Elimination runs down the band: the factors of the first columns see only the first rows,
    which are the same for every n, and inside they reach a fixed point (to the last bit
    within 30 columns, diagonally dominant rows: no row exchanges); the last columns see the
    fixed point and the last rows, the same again. So the factors are the reference's first
    and last ``EDGE`` columns with its fixed point in between, pivots shifted.
    """
    lu0, piv0 = _reference()[1]
    edge, extra = _BandedDesign.EDGE, n - _REFERENCE_SAMPLES
    lu = np.empty((lu0.shape[0], n), order="F")
    lu[:, :edge], lu[:, n - edge :] = lu0[:, :edge], lu0[:, -edge:]
    lu[:, edge : n - edge] = lu0[:, edge - 1 : edge]
    piv = np.r_[piv0[:edge], np.arange(edge, n - edge, dtype=piv0.dtype), piv0[-edge:] + extra]
    return lu, piv


@lru_cache(maxsize=16)
def _unit_integrator(n: int):
    """The quintic not-a-knot spline through ``n`` uniform samples of [0, 1], ready to integrate.

    Returns the LU factors of its collocation matrix (LAPACK band storage) and pivots, the
    knot-span weights of its first and second antiderivatives ((n,), (n + 1,)), and the
    matrices evaluating those antiderivatives at the samples (:class:`_BandedDesign`,
    (n, n + 1) and (n, n + 2)). O(n) numpy work beyond the reference grid's, built once.
    """
    if n > _REFERENCE_SAMPLES:
        E6, E7 = (d.stretched(n) for d in _reference()[0][1:])
        lu, piv = _stretched_factors(n)
    elif n == _REFERENCE_SAMPLES:
        (A, E6, E7), (lu, piv) = _reference()
    else:
        A, E6, E7 = _designs(n)
        lu, piv = _factors(A)
    # knot spans of the antiderivatives' knot vectors (uniform inside, shorter at the repeated ends)
    t5, t6 = _knots(n)
    return lu, piv, t5[_K + 1 :] - t5[: -_K - 1], t6[_K + 2 :] - t6[: -_K - 2], E6, E7


def double_integration_operator(t: np.ndarray) -> np.ndarray:
    """W (N, N) with ``integrate_twice(t, a, 0, 0)[0] == W @ a`` on a uniform grid ``t``.

    The same quintic spline as :func:`integrate_twice`, which is linear in ``a``. Spline
    interpolation commutes with scaling time, so W is ``T²`` times the operator of the unit
    interval, which depends on N only and is computed once per N.
    """
    return (t[-1] - t[0]) ** 2 * _unit_double_integration(t.size)


@lru_cache(maxsize=16)
def _unit_double_integration(n: int) -> np.ndarray:
    if n < _MIN_UNIFORM:
        s = np.linspace(0.0, 1.0, n)
        W = _integrate_twice_general(s, np.eye(n), np.zeros(n), np.zeros(n))[0]
    elif n <= _CARDINAL_SAMPLES:
        W = _factored_double_integration(n)
    else:
        W = _stretched_double_integration(n)
    W.setflags(write=False)
    return W


def _factored_double_integration(n: int) -> np.ndarray:
    """:func:`integrate_twice` of every unit sample of [0, 1] at once, (n, n)."""
    from scipy.linalg.lapack import dgbtrs

    lu, piv, dt5, dt6, E6, E7 = _unit_integrator(n)
    return E7 @ _antiderivative_coefficients(dgbtrs(lu, _K, _K, np.eye(n), piv)[0], dt5, dt6)[1]


#: Samples within which a cardinal function of the spline decays below rounding (0.43 a sample, the
#: quintic's dominant pole: 0.43^48 < 1e-17).
_CARDINAL_EDGE = 48
#: The grid whose double-integration operator longer grids stretch: its middle column is that far from both ends.
_CARDINAL_SAMPLES = 2 * _CARDINAL_EDGE + 1


def _stretched_double_integration(n: int) -> np.ndarray:
    """The double-integration operator of ``n > _CARDINAL_SAMPLES`` unit samples, from the reference grid's.

    Column j is the double integral of the cardinal function of sample j (the spline through
    the unit sample there). In units of the sample spacing, a cardinal function at least
    ``_CARDINAL_EDGE`` samples from both ends is the same function shifted, and it vanishes
    (below rounding) farther than that from its sample: its double integral is zero before
    the band, the reference's middle column inside it, and a straight line after it. The
    first and last ``_CARDINAL_EDGE`` columns are the reference's, the first ones continued
    by their straight lines, the last ones shifted.
    """
    edge, ref = _CARDINAL_EDGE, _CARDINAL_SAMPLES
    R = _unit_double_integration(ref) * ((ref - 1) / (n - 1)) ** 2  # spacing 1/(ref - 1) -> 1/(n - 1)
    middle = R[:, edge]
    # g[d + n - 1] = W[i, j] for an inside column at d = i - j in [-(n - 1), n - 1]
    g = np.zeros(2 * n - 1)
    g[n - 1 - edge : n + edge] = middle
    after = np.arange(1, n - edge)
    g[n + edge :] = middle[-1] + after * (middle[-1] - middle[-2])
    out = np.lib.stride_tricks.sliding_window_view(g, n)[:, ::-1].copy()  # out[i, j] = g[i - j + n - 1]
    out[:ref, :edge] = R[:, :edge]
    out[ref:, :edge] = R[-1, :edge] + np.arange(1, n - ref + 1)[:, None] * (R[-1, :edge] - R[-2, :edge])
    out[n - ref :, n - edge :] = R[:, ref - edge :]
    return out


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


def prepare_integration() -> None:
    """Build the tables every uniform grid's integrator is stretched from (about 1 ms, once).

    They depend on nothing but the spline's degree; the planners build them when they are
    imported, so that the first plan does not (the checker, which does not integrate, never does).
    """
    _reference()
    _unit_double_integration(_CARDINAL_SAMPLES)
