"""The fast path of :func:`~shapeplan.planning.integration.integrate_twice` on a uniform grid, in numpy alone.

It must equal the plain form, ``integration._integrate_twice_general`` (scipy's
``make_interp_spline(t, a, k=5)`` and its antiderivatives), to rounding: tests/test_plan_floor.py
holds it there (1e-14 of the result; measured at most 9.2e-15, on 6177 samples).

What it buys, measured by ``python benchmarks/integration_speed.py`` (every bundled robot, motion
and method at dt = 0.01 s, in one process; two shared cores):

* no scipy on the plan path. The plain banded form, the collocation matrix solved by
  ``scipy.linalg.solve_banded``, imports scipy.linalg: 0.35–0.48 s more for a process that has
  Pinocchio and numpy (scipy's spline, ``scipy.interpolate``: 0.66–0.93 s). ``shapeplan check``
  imports neither; ``shapeplan plan ballbot circle`` takes 1.12 times its time without them and
  1.56 times with scipy.linalg (the light start of ``benchmarks/plan_speed.py``, target 1.5);
* a warm integration 1.8 times faster than that banded form with its matrices kept per sample
  count (1.3–2.7 times), 6.7 times than scipy's spline: 8 % of a plan's time (at most 12 %)
  against 12–24 %, up to 0.25 batched RNEA passes of the ballbot's plans (README: within 3);
* a first integration at a new sample count 6.8 times cheaper than the banded form's (the
  designs stretched from one reference grid, the ends' correction shared by every long grid):
  a first plan about 1.5 times a warm one (``benchmarks/plan_speed.py``'s first-plan table:
  1.06–1.52).

How. On unit samples ``u_i = i / (n − 1)`` the spline's B-spline coefficients ``c`` solve the
collocation system ``A c = a``. Its rows are the quintic B-spline's values at the knots,
(1, 26, 66, 26, 1)/120, centred on the diagonal, except the first and last seven, where the
not-a-knot ends are: ``A = C + P D`` with ``C`` the circulant of that stencil and ``P`` the 14
end rows. By Woodbury, ``c = C⁻¹ (a − P z)`` with ``z = (I + D C⁻¹ P)⁻¹ D C⁻¹ a``, 14 numbers.
``C⁻¹`` is the circulant of the inverse stencil, which decays by 0.43 a sample (the quintic's
dominant pole): 97 samples of it are exact to rounding (0.43^48 < 1e-17), a correlation. The two
antiderivatives' coefficients are running sums of ``c`` (as scipy's ``splantider``), evaluated at
the samples by their design matrices, whose rows repeat inside the grid (:class:`_BandedDesign`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["integrate_uniform", "unit_double_integration", "prepare"]

#: Degree of the integration spline.
_K = 5
#: The quintic B-spline at its interior knots: an interior row of the collocation matrix.
_STENCIL = np.array([1.0, 26.0, 66.0, 26.0, 1.0]) / 120.0
#: The same, less the identity's row: ``C − I``.
_STENCIL_LESS_ONE = np.array([1.0, 26.0, -54.0, 26.0, 1.0]) / 120.0
#: Samples within which the inverse stencil decays below rounding (0.43^48 < 1e-17).
_HALF = 48
#: Rows at each end where the not-a-knot collocation matrix differs from the circulant, and the columns they reach.
_ENDS, _END_COLUMNS = 7, 9
#: The fewest samples on which C⁻¹ is a correlation with the inverse stencil (more than its 97 samples, which
#: then do not wrap around onto themselves); fewer, down to 20, are solved by FFT.
_MIN_CORRELATION = 2 * _HALF + 2


def integrate_uniform(t: np.ndarray, a: np.ndarray, y0: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~shapeplan.planning.integration.integrate_twice` on a uniform grid ``t`` (N,), N >= 20."""
    span = float(t[-1] - t[0])
    inverse, E6, E7, dt5, dt6 = _unit_integrator(t.size)
    c = inverse @ np.asarray(a, float)
    c1, c2 = _antiderivative_coefficients(c, dt5, dt6)
    vel = span * (E6 @ c1) + v0
    pos = span**2 * (E7 @ c2) + y0 + (t - t[0])[:, None] * v0
    return pos, vel


@lru_cache(maxsize=16)
def unit_double_integration(n: int) -> np.ndarray:
    """W (n, n) with ``integrate_uniform(u, a, 0, 0)[0] == W @ a`` on ``n`` unit samples ``u`` of [0, 1] (read-only)."""
    if n <= _CARDINAL_SAMPLES:  # integrate_uniform of every unit sample at once, positions only
        inverse, _, E7, dt5, dt6 = _unit_integrator(n)
        W = E7 @ _antiderivative_coefficients(inverse @ np.eye(n), dt5, dt6)[1]
    else:  # a fifth of the cost of the above: 0.6 against 2.7 ms on 185 samples (a 46 s motion's fit nodes)
        W = _stretched_double_integration(n)
    W.setflags(write=False)
    return W


#: Samples within which a cardinal function of the spline decays below rounding (as the inverse stencil).
_CARDINAL_EDGE = _HALF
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
    R = unit_double_integration(ref) * ((ref - 1) / (n - 1)) ** 2  # spacing 1/(ref - 1) -> 1/(n - 1)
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


def prepare() -> None:
    """Build the tables every grid's integrator comes from (about 1 ms, once): the planners call it when imported,
    so that the first plan does not (the checker, which does not integrate, never does)."""
    _reference_designs()
    _end_correction(2 * _REACH)
    unit_double_integration(_CARDINAL_SAMPLES)


def _antiderivative_coefficients(c: np.ndarray, dt5: np.ndarray, dt6: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """B-spline coefficients (n + 1, p), (n + 2, p) of the first two antiderivatives of the spline with
    coefficients ``c`` (n, p), as scipy's ``splantider``, in units of the span (knot-span weights of
    :func:`_unit_integrator`)."""
    c1 = np.zeros((c.shape[0] + 1, c.shape[1]))
    np.cumsum(c * (dt5[:, None] / (_K + 1)), axis=0, out=c1[1:])
    c2 = np.zeros((c.shape[0] + 2, c.shape[1]))
    np.cumsum(c1 * (dt6[:, None] / (_K + 2)), axis=0, out=c2[1:])
    return c1, c2


@lru_cache(maxsize=16)
def _unit_integrator(n: int):
    """The quintic not-a-knot spline through ``n`` uniform samples of [0, 1], ready to integrate.

    Returns its collocation matrix's inverse (:class:`_CollocationInverse`), the matrices
    evaluating its first two antiderivatives at the samples (:class:`_BandedDesign`, (n, n + 1)
    and (n, n + 2)) and their knot-span weights ((n,), (n + 1,)). O(1) work beyond the reference
    grid's, but for the (n,) knot vectors.
    """
    _, E6, E7 = _designs(n)
    t5, t6 = _knots(n)
    return _CollocationInverse(n), E6, E7, t5[_K + 1 :] - t5[: -_K - 1], t6[_K + 2 :] - t6[: -_K - 2]


class _CollocationInverse:
    """``A⁻¹`` of the not-a-knot quintic collocation matrix ``A`` on ``n`` uniform samples, as a product.

    ``A = C + P D`` solved by Woodbury through the circulant ``C`` (module docstring). ``C⁻¹`` is
    applied as a correlation with the inverse stencil from :data:`_MIN_CORRELATION` samples on, and
    by FFT below.
    """

    def __init__(self, n: int):
        self.n = n
        self._ends = np.r_[np.arange(_ENDS), np.arange(n - _ENDS, n)]
        self._window = np.arange(n) if n <= 2 * _REACH else np.r_[np.arange(_REACH), np.arange(n - _REACH, n)]
        self._Y = _end_correction(min(n, 2 * _REACH))

    def __matmul__(self, a: np.ndarray) -> np.ndarray:
        """The spline's coefficients for samples ``a`` (n, p) -> (n, p)."""
        b = a.copy()
        b[self._ends] -= self._Y @ a[self._window]
        if self.n < _MIN_CORRELATION:
            return np.fft.irfft(np.fft.rfft(b, axis=0) / _spectrum(self.n)[:, None], n=self.n, axis=0)
        # C⁻¹ b = b − C⁻¹ (C − I) b, circular correlations: (C − I) b is small where b is smooth, and the
        # inverse stencil (which sums to 1 from terms of up to 7.5 times that) loses its digits only on it
        padded = np.concatenate([b[-_HALF - 2 :], b, b[: _HALF + 2]])
        inverse = _inverse_stencil()
        for col in range(b.shape[1]):
            b[:, col] -= np.correlate(np.correlate(padded[:, col], _STENCIL_LESS_ONE, mode="valid"), inverse,
                                      mode="valid")
        return b


#: Samples from either end that C⁻¹'s rows at the end columns reach.
_REACH = _END_COLUMNS + _HALF


@lru_cache(maxsize=16)
def _end_correction(n: int) -> np.ndarray:
    """``Y`` with ``z = Y a[window]``, Woodbury's 14 values (:class:`_CollocationInverse`), on ``n`` samples.

    From ``2 _REACH`` samples on it is the same for every grid, its window the first and last
    ``_REACH`` samples: what couples the two ends goes round the circle, the same way on all of them.
    """
    ends = np.r_[np.arange(_ENDS), np.arange(n - _ENDS, n)]
    columns = np.r_[np.arange(_END_COLUMNS), np.arange(n - _END_COLUMNS, n)]
    window = np.arange(n) if n <= 2 * _REACH else np.r_[np.arange(_REACH), np.arange(n - _REACH, n)]
    D = _designs(n)[0].end_entries(_ENDS, columns) - _stencil_column(n)[(columns[None, :] - ends[:, None]) % n]
    if n >= _MIN_CORRELATION:  # C⁻¹'s first column: the inverse stencil, on the offsets −48..48
        inverse = np.zeros(n)
        inverse[np.arange(-_HALF, _HALF + 1)] = _inverse_stencil()
    else:
        inverse = np.fft.irfft(1.0 / _spectrum(n), n=n)
    # (I + D C⁻¹ P)⁻¹ D C⁻¹: D is zero off its columns, and C⁻¹'s rows there are zero off the window
    S = np.eye(ends.size) + D @ inverse[(ends[None, :] - columns[:, None]) % n]
    return np.linalg.solve(S, D @ inverse[(window[None, :] - columns[:, None]) % n])


def _stencil_column(n: int) -> np.ndarray:
    """The first column of ``C`` on ``n`` samples (n,): the stencil on the offsets −2..2."""
    column = np.zeros(n)
    column[[-2, -1, 0, 1, 2]] = _STENCIL
    return column


@lru_cache(maxsize=16)
def _spectrum(n: int) -> np.ndarray:
    """``C``'s eigenvalues on ``n`` samples, as ``numpy.fft.rfft`` orders them (n // 2 + 1,), all at least 2/15."""
    return np.fft.rfft(_stencil_column(n)).real  # C is symmetric: a real spectrum


@lru_cache(maxsize=1)
def _inverse_stencil() -> np.ndarray:
    """The inverse of the collocation stencil's circulant on offsets −48..48 (97,): the same for every grid of
    97 samples or more, to rounding (on a period of 192 the wrapped-around part is 0.43^144 of it)."""
    m = 4 * _HALF
    inverse = np.fft.irfft(1.0 / _spectrum(m), n=m)
    out = np.r_[inverse[-_HALF:], inverse[: _HALF + 1]]
    out.setflags(write=False)
    return out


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

    #: Rows computed at each end; beyond them the rows repeat (the not-a-knot ends reach 2k + 2 rows in).
    EDGE = 8 * _K

    @classmethod
    def end_rows(cls, n: int) -> np.ndarray:
        """The rows computed for ``n`` samples: ``EDGE`` at each end (all of them on short grids)."""
        edge = min(cls.EDGE, (n + 1) // 2)
        return np.concatenate([np.arange(edge), np.arange(n - edge, n)])

    def __init__(self, n: int, first: np.ndarray, values: np.ndarray, width: int):
        """The design of ``n`` samples from its :meth:`end_rows`: their first columns and values, and its column count."""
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

    def end_entries(self, count: int, columns: np.ndarray) -> np.ndarray:
        """The first and last ``count`` rows on ``columns``, which hold all their non-zeros: (2 count, columns.size)."""
        first = np.r_[self._first[:count], self._first[-count:]]
        values = np.concatenate([self._values[:count], self._values[-count:]])
        out = np.zeros((first.size, columns.size))
        out[np.arange(first.size)[:, None], np.searchsorted(columns, first[:, None] + np.arange(values.shape[1]))] = values
        return out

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
        if inner <= 0:
            return out
        s, v = int(self._first[edge - 1]) + 1, self._values[edge - 1]
        if c.shape[1] <= 8:  # the same row, shifted: a correlation of each column of c with it
            for col in range(c.shape[1]):
                out[edge : n - edge, col] = np.correlate(c[s : s + inner + v.size - 1, col], v, mode="valid")
        else:  # many columns (an operator as a matrix): k + 1 shifted slices, each across all of them
            out[edge : n - edge] = v[0] * c[s : s + inner]
            for j in range(1, v.size):
                out[edge : n - edge] += v[j] * c[s + j : s + j + inner]
        return out

    def toarray(self) -> np.ndarray:
        """The dense matrix, (n, columns)."""
        edge, n, k1 = self.edge, self.n, self._values.shape[1]
        start = np.empty(n, dtype=int)
        start[:edge], start[n - edge :] = self._first[:edge], self._first[edge:]
        start[edge : n - edge] = self._first[edge - 1] + np.arange(1, n - 2 * edge + 1)
        values = np.empty((n, k1))
        values[:edge], values[n - edge :] = self._values[:edge], self._values[edge:]
        values[edge : n - edge] = self._values[edge - 1]
        dense = np.zeros((n, self.width))
        dense[np.arange(n)[:, None], start[:, None] + np.arange(k1)] = values
        return dense


#: Sample count of the designs that longer grids stretch (:meth:`_BandedDesign.stretched`).
_REFERENCE_SAMPLES = 4 * _BandedDesign.EDGE
#: The fewest samples whose designs are stretched ones: the rows that see the repeated end knots are
#: the first and last 10 (degree 7), and stretching keeps at least half of the grid's rows at each end.
_MIN_STRETCH = 48


@lru_cache(maxsize=16)
def _designs(n: int) -> tuple[_BandedDesign, ...]:
    """Design matrices of the quintic not-a-knot spline through ``n`` uniform samples of [0, 1] and
    of its first two antiderivatives, at the samples: (n, n), (n, n + 1), (n, n + 2)."""
    if n >= _MIN_STRETCH and n != _REFERENCE_SAMPLES:
        return tuple(d.stretched(n) for d in _reference_designs())
    u = np.linspace(0.0, 1.0, n)
    t5, t6 = _knots(n)
    t7 = np.r_[t6[0], t6, t6[-1]]
    # one recurrence on the knots of the second antiderivative gives all three: the B-splines of
    # degree k and k + 1 on them are those on t5 and t6 (same knots, the extra end ones unused)
    mu, values = _bspline_rows(u[_BandedDesign.end_rows(n)], t7, _K + 2)
    first = mu - (_K + 2)
    return tuple(_BandedDesign(n, first, values[k], knots.size - k - 1)
                 for k, knots in ((_K, t5), (_K + 1, t6), (_K + 2, t7)))


@lru_cache(maxsize=1)
def _reference_designs() -> tuple[_BandedDesign, ...]:
    """The designs of :data:`_REFERENCE_SAMPLES` samples, which other grids stretch."""
    return _designs(_REFERENCE_SAMPLES)


def _knots(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Knots of the quintic not-a-knot spline through ``n`` uniform samples of [0, 1] (n + 6,), and of its antiderivative."""
    u = np.linspace(0.0, 1.0, n)
    h = (_K + 1) // 2  # not-a-knot: the samples nearest each end are not knots
    t5 = np.concatenate([np.zeros(_K + 1), u[h:-h], np.ones(_K + 1)])
    return t5, np.concatenate([[0.0], t5, [1.0]])
