"""The trivariate polynomial model: one dense representation for every POV-Ray polynomial form.

A :class:`Polynomial` of order ``n`` holds ``coeffs[i, j, k]``, the coefficient of ``x^i y^j z^k``,
in a dense ``(n+1, n+1, n+1)`` float64 array that is zero where ``i + j + k > n``. It converts
exactly (bit-identical coefficients both ways, since only positions change) from and to POV-Ray's
``poly``/``cubic``/``quartic`` vectors, ``quadric`` and ``plane`` parameters and the sparse
``polynomial { n, xyz(i,j,k): c }`` terms, and it offers what the solver and mesher need:
evaluation and exact gradients at points, fast evaluation on regular grids, restriction to lines
and exact affine changes of variables (POV transforms).

Numerical caveats: evaluation is in the monomial basis, so a polynomial whose coefficients were
expanded far from its interesting region (a torus written out at x = 100) loses about
``log10(max|c| * |p|^n / |f|)`` digits. Keep transforms separate (as :class:`polyprims.shapes.Poly`
does) and evaluate in object space: :meth:`Polynomial.evaluate_grid` and :meth:`Polynomial.restrict`
take lines in object space with a centred parameter for that reason.
"""

from __future__ import annotations

from functools import cached_property, cache
from math import comb

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from .errors import PolyprimsError
from .limits import MAX_ORDER


_SUPERSCRIPTS = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def monomial(i: int, j: int, k: int) -> str:
    """Return the monomial x^i y^j z^k as text: ``'x²yz³'`` for (2, 1, 3), ``''`` for the constant."""
    return "".join(
        name + (str(e).translate(_SUPERSCRIPTS) if e > 1 else "") for name, e in (("x", i), ("y", j), ("z", k)) if e
    )


def term_count(order: int) -> int:
    """Return the number of coefficients of a POV ``poly`` of this order: (n+1)(n+2)(n+3)/6."""
    return (order + 1) * (order + 2) * (order + 3) // 6


def pov_terms(order: int) -> np.ndarray:
    """Exponents of POV-Ray's poly term order.

    Parameters
    ----------
    order : int
        Polynomial order ``n``.

    Returns
    -------
    ndarray, shape (T, 3), int
        Row ``t`` holds ``(i, j, k)`` of ``a[t] * x^i y^j z^k``, with ``T = (n+1)(n+2)(n+3)/6``:
        for i = n..0, j = n-i..0, k = n-i-j..0.

    Examples
    --------
    >>> pov_terms(2).tolist()[:4]
    [[2, 0, 0], [1, 1, 0], [1, 0, 1], [1, 0, 0]]
    """
    rows = [
        (i, j, k) for i in range(order, -1, -1) for j in range(order - i, -1, -1) for k in range(order - i - j, -1, -1)
    ]
    return np.array(rows, dtype=np.int64).reshape(-1, 3)


def _check_order(order: int, what: str = "order") -> int:
    if not isinstance(order, (int, np.integer)) or isinstance(order, bool) or not 0 <= order <= MAX_ORDER:
        raise PolyprimsError(f"{what} must be an integer from 0 to {MAX_ORDER}, got {order!r}")
    return int(order)


@cache
def _above_order(order: int) -> np.ndarray:
    """(n+1, n+1, n+1) bool mask of the exponents with ``i + j + k > order``."""
    i, j, k = np.indices((order + 1,) * 3)
    mask = i + j + k > order
    mask.setflags(write=False)
    return mask


def _as_points(points: ArrayLike) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise PolyprimsError(f"points must have shape (N, 3), got {pts.shape}")
    return pts


def _monomial_values(coords: np.ndarray, monos: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Fill ``out`` (M, N) with the monomials ``monos`` (M, 3) at points ``coords`` (3, N).

    Power tables by successive products (within a few ulps of pow() for n <= 35), then one product a monomial.
    """
    n = max(int(monos.max()) if monos.size else 0, 1)
    pw = np.empty((3, n + 1, coords.shape[1]))
    pw[:, 0] = 1.0
    pw[:, 1] = coords
    for e in range(2, n + 1):
        np.multiply(pw[:, e - 1], pw[:, 1], out=pw[:, e])
    for t, mono in enumerate(monos.tolist()):
        parts = [pw[axis, e] for axis, e in enumerate(mono) if e]
        if not parts:
            out[t] = 1.0
        elif len(parts) == 1:
            out[t] = parts[0]
        else:
            np.multiply(parts[0], parts[1], out=out[t])
            if len(parts) == 3:
                out[t] *= parts[2]
    return out


class Polynomial:
    """An immutable polynomial in x, y, z of a declared order (1..35).

    Parameters
    ----------
    coeffs : array_like, shape (n+1, n+1, n+1)
        ``coeffs[i, j, k]`` multiplies ``x^i y^j z^k``. Entries with ``i + j + k > n`` must be zero.
    order : int, optional
        Declared order, at least the true degree; defaults to ``n``. It is kept so that a ``poly``
        written back has the order it was read with, even if its leading terms are all zero.

    Examples
    --------
    >>> p = Polynomial.from_terms({(2, 0, 0): 1, (0, 2, 0): 1, (0, 0, 2): 1, (0, 0, 0): -1})
    >>> p([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]).tolist()
    [0.0, -1.0]
    >>> p.equation()
    'x² + y² + z² − 1 = 0'
    """

    __slots__ = ("_coeffs", "_order", "__dict__")

    def __init__(self, coeffs: ArrayLike, order: int | None = None) -> None:
        c = np.array(coeffs, dtype=np.float64)
        if c.ndim != 3 or not (c.shape[0] == c.shape[1] == c.shape[2]) or c.shape[0] < 1:
            raise PolyprimsError(f"coefficients must be a cube (n+1, n+1, n+1), got shape {c.shape}")
        n = c.shape[0] - 1
        order = n if order is None else _check_order(order)
        if order < n:
            if np.any(c[order + 1 :]) or np.any(c[:, order + 1 :]) or np.any(c[:, :, order + 1 :]):
                raise PolyprimsError(f"order {order} is below the polynomial's size {n}")
            c = c[: order + 1, : order + 1, : order + 1]
        elif order > n:
            c = np.pad(c, [(0, order - n)] * 3)
        if np.any(c[_above_order(order)]):
            raise PolyprimsError(f"coefficients of total degree above the order {order} must be zero")
        if not np.all(np.isfinite(c)):
            raise PolyprimsError("coefficients must be finite numbers (no inf or NaN)")
        c.setflags(write=False)
        self._coeffs = c
        self._order = order

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_terms(cls, terms: Mapping[tuple[int, int, int], float], order: int | None = None) -> Polynomial:
        """Build from a sparse mapping ``{(i, j, k): c}``; unset terms are zero.

        ``order`` defaults to the highest ``i + j + k`` among the terms (at least 1).
        """
        keys = []
        for key in terms:
            if len(key) != 3 or any(int(e) != e or e < 0 for e in key):
                raise PolyprimsError(f"term exponents must be three non-negative integers, got {key!r}")
            keys.append((int(key[0]), int(key[1]), int(key[2])))
        top = max((sum(key) for key in keys), default=1)
        order = max(top, 1) if order is None else _check_order(order)
        if top > order:
            raise PolyprimsError(f"term of degree {top} exceeds the order {order}")
        _check_order(order)
        c = np.zeros((order + 1,) * 3)
        for key, value in zip(keys, terms.values(), strict=True):
            c[key] = float(value)
        return cls(c, order)

    @classmethod
    def from_pov_vector(cls, values: Sequence[float], order: int) -> Polynomial:
        """Build from POV-Ray's ``poly { order, <a0, ..., aT-1> }`` vector (see :func:`pov_terms`)."""
        order = _check_order(order)
        if order < 1:
            raise PolyprimsError(f"poly order must be from 1 to {MAX_ORDER}, got {order}")
        vals = np.asarray(values, dtype=np.float64).ravel()
        need = term_count(order)
        if vals.size != need:
            raise PolyprimsError(f"a poly of order {order} needs {need} coefficients, got {vals.size}")
        c = np.zeros((order + 1,) * 3)
        t = pov_terms(order)
        c[t[:, 0], t[:, 1], t[:, 2]] = vals
        return cls(c, order)

    @classmethod
    def from_quadric(cls, abc: Sequence[float], def_: Sequence[float], ghi: Sequence[float], j: float) -> Polynomial:
        """Build from ``quadric { <A,B,C>, <D,E,F>, <G,H,I>, J }``.

        That is ``A x² + B y² + C z² + D xy + E xz + F yz + G x + H y + I z + J``.
        """
        (a, b, cc), (d, e, f), (g, h, i) = (np.asarray(v, dtype=np.float64).reshape(3) for v in (abc, def_, ghi))
        c = np.zeros((3, 3, 3))
        c[2, 0, 0], c[0, 2, 0], c[0, 0, 2] = a, b, cc
        c[1, 1, 0], c[1, 0, 1], c[0, 1, 1] = d, e, f
        c[1, 0, 0], c[0, 1, 0], c[0, 0, 1] = g, h, i
        c[0, 0, 0] = float(j)
        return cls(c, 2)

    @classmethod
    def from_plane(cls, normal: Sequence[float], d: float) -> Polynomial:
        """Build ``n̂·p − d`` from ``plane { normal, d }``; the normal is normalised as POV-Ray does.

        Raises
        ------
        PolyprimsError
            "degenerate plane normal" when the normal is zero (or not finite).
        """
        nrm = np.asarray(normal, dtype=np.float64).reshape(3)
        big = float(np.abs(nrm).max())
        if not np.isfinite(big) or big == 0.0:
            raise PolyprimsError(f"degenerate plane normal <{nrm[0]:g}, {nrm[1]:g}, {nrm[2]:g}>")
        scaled = nrm / big  # avoids underflow of the squared length for normals such as <0, 0, 1e-178>
        nrm = scaled / float(np.sqrt(scaled @ scaled))
        c = np.zeros((2, 2, 2))
        c[1, 0, 0], c[0, 1, 0], c[0, 0, 1] = nrm
        c[0, 0, 0] = -float(d)
        return cls(c, 1)

    # ------------------------------------------------------------------ conversion back
    def to_pov_vector(self) -> list[float]:
        """Return the POV ``poly`` vector of the declared order, as a list of Python floats."""
        t = pov_terms(self._order)
        return self._coeffs[t[:, 0], t[:, 1], t[:, 2]].tolist()

    def to_quadric(
        self,
    ) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float], float]:
        """``(<A,B,C>, <D,E,F>, <G,H,I>, J)`` as tuples; raises unless the degree is at most 2."""
        if self.degree > 2:
            raise PolyprimsError(f"a quadric has degree at most 2, this polynomial has degree {self.degree}")
        c = self.padded(2)._coeffs
        return (
            (c[2, 0, 0], c[0, 2, 0], c[0, 0, 2]),
            (c[1, 1, 0], c[1, 0, 1], c[0, 1, 1]),
            (c[1, 0, 0], c[0, 1, 0], c[0, 0, 1]),
            c[0, 0, 0],
        )

    def to_plane(self) -> tuple[tuple[float, float, float], float]:
        """Return ``(normal, d)`` of a degree-1 polynomial ``n·p − d`` (the normal as stored)."""
        if self.degree > 1:
            raise PolyprimsError(f"a plane has degree 1, this polynomial has degree {self.degree}")
        c = self.padded(1)._coeffs
        return (c[1, 0, 0], c[0, 1, 0], c[0, 0, 1]), -c[0, 0, 0]

    def terms(self) -> dict[tuple[int, int, int], float]:
        """Nonzero terms as ``{(i, j, k): c}`` in POV term order."""
        t = pov_terms(self._order)
        vals = self._coeffs[t[:, 0], t[:, 1], t[:, 2]]
        keep = vals != 0
        return {(i, j, k): float(v) for (i, j, k), v in zip(t[keep].tolist(), vals[keep], strict=True)}

    def padded(self, order: int) -> Polynomial:
        """Return the same polynomial with a declared order raised to ``order``."""
        if order == self._order:
            return self
        return Polynomial(self._coeffs, order)

    def tight(self) -> Polynomial:
        """Return the same polynomial declared with its true degree as its order (at least 1).

        A sum keeps the larger declared order even where terms cancel; this lowers the order to what the
        terms need.

        Examples
        --------
        >>> x = Polynomial.from_terms({(1, 0, 0): 1.0})
        >>> p = (x * x + 1.0) - x * x
        >>> p.order, p.tight().order
        (2, 1)
        """
        order = max(self.degree, 1)
        return self if order == self._order else Polynomial(self._coeffs, order)

    # ------------------------------------------------------------------ properties
    @property
    def order(self) -> int:
        """Declared order ``n``."""
        return self._order

    @property
    def coeffs(self) -> np.ndarray:
        """Read-only dense coefficient cube, shape (n+1, n+1, n+1)."""
        return self._coeffs

    @cached_property
    def degree(self) -> int:
        """True total degree; -1 for the zero polynomial."""
        i, j, k = np.nonzero(self._coeffs)
        return int(np.max(i + j + k)) if i.size else -1

    @property
    def is_zero(self) -> bool:
        """True when every coefficient is zero."""
        return self.degree < 0

    @cached_property
    def _sparse(self) -> tuple[np.ndarray, np.ndarray]:
        """Exponents (T, 3) and values (T,) of the nonzero terms."""
        idx = np.argwhere(self._coeffs != 0)
        return idx, self._coeffs[tuple(idx.T)]

    def key(self) -> bytes:
        """Bytes that identify the polynomial exactly (for caches); independent of the declared order."""
        d = max(self.degree, 0)
        return self._coeffs[: d + 1, : d + 1, : d + 1].tobytes() + bytes([d])

    def __eq__(self, other: object) -> bool:
        """Compare exactly, independently of the declared orders."""
        if not isinstance(other, Polynomial):
            return NotImplemented
        return self.key() == other.key()

    def __hash__(self) -> int:
        """Hash consistent with ``==``."""
        return hash(self.key())

    def __repr__(self) -> str:
        """Return the order and the equation."""
        return f"Polynomial(order={self._order}, {self.equation()!r})"

    # ------------------------------------------------------------------ evaluation
    @cached_property
    def _point_tables(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the monomials (M, 3) that evaluation at points needs, and the (4, M) matrix of their weights.

        The matrix maps the monomials' values to the value (row 0) and the gradient (rows 1..3): the nonzero
        terms first, then the further monomials of the three partial derivatives.
        """
        exps, vals = self._sparse
        rows = {tuple(e): [float(v), 0.0, 0.0, 0.0] for e, v in zip(exps.tolist(), vals, strict=True)}
        for (i, j, k), c in zip(exps.tolist(), vals.tolist(), strict=True):
            for axis, e in enumerate((i, j, k)):
                if e:
                    mono = [i, j, k]
                    mono[axis] -= 1
                    rows.setdefault(tuple(mono), [0.0, 0.0, 0.0, 0.0])[axis + 1] += c * e
        monos = np.array(list(rows), dtype=np.int64).reshape(-1, 3)
        return monos, np.array(list(rows.values()), dtype=np.float64).reshape(-1, 4).T

    def _rows_tables(self, rows: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Return the monomials and the matrix of :attr:`_point_tables` that the rows ``rows`` use (kept per rows)."""
        kept = self.__dict__.setdefault("_rows_cache", {})
        if rows not in kept:
            monos, matrix = self._point_tables
            used = np.flatnonzero(np.any(matrix[list(rows)] != 0, axis=0))
            kept[rows] = (monos[used], matrix[np.ix_(np.asarray(rows), used)])
        return kept[rows]

    def at_coordinates(
        self, coords: np.ndarray, rows: Sequence[int], *, magnitude: bool = False, chunk: int | None = None
    ) -> np.ndarray:
        """Value and gradient rows at points given as coordinate rows, the layout that is fastest in NumPy.

        Parameters
        ----------
        coords : ndarray, shape (3, N)
            x, y and z of the points (any strides, e.g. ``points.T``).
        rows : sequence of int
            Which rows to return: 0 the value, 1..3 the partial derivatives along x, y and z.
        magnitude : bool, keyword-only
            Append the row ``sum |c_t| |monomial_t|``, the scale of the value's rounding error (needs row 0).
        chunk : int, optional, keyword-only
            Points per block; by default at most 8192 and about 1 MiB of monomial table, which stays in cache.

        Returns
        -------
        ndarray, shape (len(rows) + magnitude, N)
        """
        monos, matrix = self._rows_tables(tuple(rows))
        n_points = coords.shape[1]
        out = np.zeros((len(rows) + magnitude, n_points))
        chunk = chunk or max(1 << 10, min(1 << 13, (1 << 17) // max(len(monos), 1)))
        table = np.empty((len(monos), min(chunk, n_points)))
        with np.errstate(over="ignore", invalid="ignore"):  # huge points or coefficients give inf, as pow() would
            for s in range(0, n_points, chunk):
                t = _monomial_values(coords[:, s : s + chunk], monos, table[:, : min(chunk, n_points - s)])
                out[: len(rows), s : s + chunk] = matrix @ t
                if magnitude:
                    out[-1, s : s + chunk] = np.abs(matrix[0]) @ np.abs(t)
        return out

    def gradient_bound(self, coords: np.ndarray) -> np.ndarray:
        """Bounds on the partial derivatives' sizes wherever each coordinate is at most that of ``coords`` in size.

        Parameters
        ----------
        coords : ndarray, shape (3, N)
            x, y and z of the points.

        Returns
        -------
        ndarray, shape (3, N)
            ``sum |c_t| |monomial_t|`` over the terms of each partial derivative at ``|coords|``: every monomial
            grows with the size of each coordinate, so this bounds ``|df/dx_i|`` at every point ``q`` with
            ``|q_k| <= |coords_k|`` (up to the rounding of these sums, a few ulps).
        """
        monos, matrix = self._rows_tables((1, 2, 3))
        coords = np.abs(coords)
        table = np.empty((len(monos), coords.shape[1]))
        with np.errstate(over="ignore", invalid="ignore"):
            return np.abs(matrix) @ _monomial_values(coords, monos, table)

    def evaluate(self, points: ArrayLike, *, chunk: int | None = None) -> np.ndarray:
        """Values at points.

        Parameters
        ----------
        points : array_like, shape (N, 3)
        chunk : int, optional, keyword-only
            Points per block (see :meth:`at_coordinates`).

        Returns
        -------
        ndarray, shape (N,)

        Notes
        -----
        Sparse: about two multiplications and one addition a point per nonzero term.
        """
        return self.at_coordinates(_as_points(points).T, [0], chunk=chunk)[0]

    __call__ = evaluate

    def derivative(self, axis: int) -> Polynomial:
        """Partial derivative along axis 0 (x), 1 (y) or 2 (z), of the same declared order."""
        c = np.moveaxis(self._coeffs, axis, 0)
        d = np.zeros_like(c)
        d[:-1] = c[1:] * np.arange(1, self._order + 1)[:, None, None]
        return Polynomial(np.moveaxis(d, 0, axis), self._order)

    def gradient(self, points: ArrayLike, *, chunk: int | None = None) -> np.ndarray:
        """Return the exact gradient at points, shape (N, 3).

        The partial derivatives share one table of their monomials.
        """
        return self.at_coordinates(_as_points(points).T, [1, 2, 3], chunk=chunk).T

    def value_and_gradient(
        self, points: ArrayLike, *, magnitude: bool = False, chunk: int | None = None
    ) -> tuple[np.ndarray, ...]:
        """Value (N,) and gradient (N, 3) at points (N, 3), from one table of monomials.

        With ``magnitude=True`` also ``sum |c_t| |monomial_t|`` (N,), the scale of the rounding error of
        the value.
        """
        out = self.at_coordinates(_as_points(points).T, [0, 1, 2, 3], magnitude=magnitude, chunk=chunk)
        return (out[0], out[1:4].T, out[4]) if magnitude else (out[0], out[1:4].T)

    # ------------------------------------------------------------------ lines
    @cached_property
    def _line_tables(self) -> tuple[np.ndarray, ...]:
        """Return the index tables of :meth:`restrict`.

        For every term and every split of its exponents between origin and direction: the positions in the
        per-line power tables and the weight.
        """
        n = self._order
        exps, vals = self._sparse
        rows = []
        for (i, j, k), c in zip(exps.tolist(), vals.tolist(), strict=True):
            a1, a2, a3 = (
                g.ravel() for g in np.meshgrid(np.arange(i + 1), np.arange(j + 1), np.arange(k + 1), indexing="ij")
            )
            w = c * np.array([comb(i, a) for a in range(i + 1)])[a1]
            w = w * np.array([comb(j, a) for a in range(j + 1)])[a2] * np.array([comb(k, a) for a in range(k + 1)])[a3]
            rows.append(
                np.stack(
                    [(i - a1) * (n + 1) + a1, (j - a2) * (n + 1) + a2, (k - a3) * (n + 1) + a3, a1 + a2 + a3, w], axis=1
                )
            )
        table = np.concatenate(rows) if rows else np.zeros((0, 5))
        ex, ey, ez, deg = (table[:, a].astype(np.int64) for a in range(4))
        weights = np.zeros((len(table), n + 1))
        weights[np.arange(len(table)), n - deg] = table[:, 4]
        return ex, ey, ez, weights

    def restrict(self, origins: ArrayLike, directions: ArrayLike, *, chunk_bytes: int = 64 << 20) -> np.ndarray:
        """Univariate coefficients of ``t -> f(o + t d)`` for many lines at once.

        Parameters
        ----------
        origins, directions : array_like, shape (M, 3)
        chunk_bytes : int, keyword-only
            Bound on the temporary memory.

        Returns
        -------
        ndarray, shape (M, n+1)
            Highest degree first (``numpy.polyval`` and :mod:`polyprims.roots` layout), length set by the
            declared order, so leading entries may be zero.

        Notes
        -----
        Exact up to float64 rounding: each coefficient is the sum over terms of binomially expanded
        products of origin and direction powers, evaluated as one matrix product per chunk.
        """
        o = _as_points(origins)
        d = _as_points(directions)
        if o.shape != d.shape:
            raise PolyprimsError(f"origins {o.shape} and directions {d.shape} must have the same shape")
        n = self._order
        table_size = int(np.prod(self._sparse[0] + 1, axis=1).sum())
        if table_size > 4 * term_count(n) * (n + 1):
            return self._restrict_horner(o, d)
        ex, ey, ez, weights = self._line_tables
        out = np.zeros((len(o), n + 1))
        if not len(ex):
            return out
        e = np.arange(n + 1)
        chunk = max(1, int(chunk_bytes // (8 * (len(ex) + 3 * (n + 1) ** 2))))
        for s in range(0, len(o), chunk):
            tabs = [
                ((o[s : s + chunk, a, None] ** e)[:, :, None] * (d[s : s + chunk, a, None] ** e)[:, None, :]).reshape(
                    -1, (n + 1) ** 2
                )
                for a in range(3)
            ]
            out[s : s + chunk] = (tabs[0][:, ex] * tabs[1][:, ey] * tabs[2][:, ez]) @ weights
        return out

    def _restrict_horner(self, o: np.ndarray, d: np.ndarray) -> np.ndarray:
        """:meth:`restrict` for dense high-order polynomials: nested Horner in univariate polynomials of t."""
        n = self._order
        c = self._coeffs

        def times_linear(poly: np.ndarray, axis: int) -> np.ndarray:
            res = o[:, axis, None] * poly
            res[:, 1:] += d[:, axis, None] * poly[:, :-1]
            return res

        f = np.zeros((len(o), n + 1))
        for i in range(n, -1, -1):
            g = np.zeros_like(f)
            for j in range(n - i, -1, -1):
                h = np.zeros_like(f)
                for k in range(n - i - j, -1, -1):
                    h = times_linear(h, 2)
                    h[:, 0] += c[i, j, k]
                g = times_linear(g, 1) + h
            f = times_linear(f, 0) + g
        return f[:, ::-1].copy()

    def evaluate_grid(
        self,
        xs: ArrayLike,
        ys: ArrayLike,
        zs: ArrayLike,
        *,
        affine: ArrayLike | None = None,
        out: np.ndarray | None = None,
        max_bytes: int = 64 << 20,
    ) -> np.ndarray:
        """Values on the grid ``xs × ys × zs`` (after an optional affine map), far cheaper than per point.

        Parameters
        ----------
        xs, ys, zs : array_like, shapes (nx,), (ny,), (nz,)
            Grid coordinates (any finite values; usually evenly spaced).
        affine : array_like, shape (3, 4), optional, keyword-only
            ``[A | b]``: the polynomial is evaluated at ``A @ (x, y, z) + b`` (for example the inverse of
            an object's transform, so that the polynomial stays in object space where it is accurate).
        out : ndarray, shape (nx, ny, nz), optional, keyword-only
            Where to write (float32 or float64, any strides); allocated as float64 when omitted.
        max_bytes : int, keyword-only
            Bound on temporary memory besides ``out``.

        Returns
        -------
        ndarray, shape (nx, ny, nz)

        See Also
        --------
        polyprims.gridpoly.GridPolynomial : the method, which also gives the polynomial of every grid line.
        """
        from .gridpoly import GridPolynomial

        return GridPolynomial(self, xs, ys, zs, affine=affine).values(out=out, max_bytes=max_bytes)

    # ------------------------------------------------------------------ change of variables
    def compose_affine(self, a: ArrayLike, b: ArrayLike) -> Polynomial:
        """Return the polynomial ``g(p) = f(A p + b)``: an exact change of variables.

        Parameters
        ----------
        a : array_like, shape (3, 3)
        b : array_like, shape (3,)

        Notes
        -----
        Nested Horner in x, y, z where every step multiplies by a linear form in the new variables;
        cost about ``T`` multiplications of ``(n+1)^3`` arrays for ``T`` terms (milliseconds up to order
        10, a second or two at order 35).
        """
        a = np.asarray(a, dtype=np.float64).reshape(3, 3)
        b = np.asarray(b, dtype=np.float64).reshape(3)
        n = self._order
        c = self._coeffs

        def times_linear(poly: np.ndarray, row: int) -> np.ndarray:
            res = b[row] * poly
            res[1:] += a[row, 0] * poly[:-1]
            res[:, 1:] += a[row, 1] * poly[:, :-1]
            res[:, :, 1:] += a[row, 2] * poly[:, :, :-1]
            return res

        zero = np.zeros((n + 1,) * 3)
        f = zero.copy()
        for i in range(n, -1, -1):
            g = zero.copy()
            for j in range(n - i, -1, -1):
                h = zero.copy()
                for k in range(n - i - j, -1, -1):
                    h = times_linear(h, 2)
                    h[0, 0, 0] += c[i, j, k]
                g = times_linear(g, 1) + h
            f = times_linear(f, 0) + g
        ii, jj, kk = np.indices(f.shape)
        f[ii + jj + kk > n] = 0.0
        return Polynomial(f, n)

    def transformed(self, matrix: ArrayLike) -> Polynomial:
        """``f ∘ M⁻¹`` for a 4×4 object-to-world matrix ``M`` (column vectors): the world-space polynomial."""
        m = np.asarray(matrix, dtype=np.float64).reshape(4, 4)
        inv = np.linalg.inv(m)
        return self.compose_affine(inv[:3, :3], inv[:3, 3])

    # ------------------------------------------------------------------ arithmetic
    def _binary_order(self, other: Polynomial, order: int) -> int:
        if order > MAX_ORDER:
            raise PolyprimsError(f"result order {order} exceeds the maximum {MAX_ORDER}")
        return order

    def __add__(self, other: Polynomial | float) -> Polynomial:
        """Return the sum (a number is a constant term)."""
        if not isinstance(other, Polynomial):
            other = Polynomial.from_terms({(0, 0, 0): float(other)}, order=1)
        n = max(self._order, other._order)
        return Polynomial(self.padded(n)._coeffs + other.padded(n)._coeffs, n)

    __radd__ = __add__

    def __neg__(self) -> Polynomial:
        """Return the negation."""
        return Polynomial(-self._coeffs, self._order)

    def __sub__(self, other: Polynomial | float) -> Polynomial:
        """Return the difference."""
        return self + (-other)

    def __rsub__(self, other: Polynomial | float) -> Polynomial:
        """Return ``other - self``."""
        return (-self) + other

    def __mul__(self, other: Polynomial | float) -> Polynomial:
        """Return the product (by a number or a polynomial; order: the sum of the degrees)."""
        if not isinstance(other, Polynomial):
            return Polynomial(self._coeffs * float(other), self._order)
        da, db = max(self.degree, 0), max(other.degree, 0)
        n = self._binary_order(other, max(da + db, 1))
        res = np.zeros((n + 1,) * 3)
        m = da + 1
        mine = self._coeffs[:m, :m, :m]
        for (i, j, k), v in zip(*other._sparse, strict=True):
            res[i : i + m, j : j + m, k : k + m] += v * mine
        return Polynomial(res, n)

    __rmul__ = __mul__

    def __pow__(self, k: int) -> Polynomial:
        """Return the ``k``-th power (``k`` a non-negative integer)."""
        if not isinstance(k, (int, np.integer)) or k < 0:
            raise PolyprimsError(f"polynomial power must be a non-negative integer, got {k!r}")
        result = Polynomial.from_terms({(0, 0, 0): 1.0}, order=1)
        for _ in range(int(k)):
            result = result * self
        return result

    # ------------------------------------------------------------------ text
    def equation(self, *, digits: int = 6) -> str:
        """Return a readable equation such as ``'x⁴ + 2x²y² − 3 = 0'`` (highest degree first)."""
        exps, vals = self._sparse
        if not len(vals):
            return "0 = 0"
        order = np.lexsort((-exps[:, 2], -exps[:, 1], -exps[:, 0], -exps.sum(axis=1)))
        parts = []
        for (i, j, k), v in zip(exps[order].tolist(), vals[order].tolist(), strict=True):
            mono = monomial(i, j, k)
            mag = f"{abs(v):.{digits}g}"
            text = mono if (mag == "1" and mono) else mag + mono
            sign = "−" if v < 0 else "+"
            parts.append((sign, text))
        first_sign, first = parts[0]
        head = ("−" if first_sign == "−" else "") + first
        return " ".join([head] + [f"{s} {t}" for s, t in parts[1:]]) + " = 0"
