"""Double integration of an output acceleration on a time grid: the planners' ``y`` from ``ÿ``.

:func:`integrate_twice` integrates the not-a-knot quintic spline through the samples exactly
(error ~dt^6); :func:`double_integration_operator` is the same map as a matrix.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..errors import PlanningError

__all__ = ["integrate_twice", "double_integration_operator", "prepare_integration"]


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


def prepare_integration() -> None:
    """Build the tables every uniform grid's integrator is stretched from (about 1 ms, once).

    They depend on nothing but the spline's degree; the planners build them when they are
    imported, so that the first plan does not (the checker, which does not integrate, never does).
    """
    _reference()
    _unit_double_integration(_CARDINAL_SAMPLES)
