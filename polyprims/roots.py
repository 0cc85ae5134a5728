"""Batched, certified real roots of univariate polynomials on an interval.

This is what the mesher asks for every grid line: "how many distinct roots has ``f(o + t d)`` in
``[lo, hi]``" (:func:`count_roots`) and "where are they" (:func:`real_roots`), for 1e5..1e6 rows
at a time.  Coefficients are (M, n+1) float64, **highest degree first** (as ``numpy.roots`` and
POV-Ray), n up to 35 (higher works, only slower).

Pipeline (all vectorised over rows; loops run over degree or iterations only):

1. *Preparation*.  The variable is scaled by a power of two so that the interval lies in
   [-1, 1] and each row is scaled by a power of two so that its largest coefficient is in
   [0.5, 1); both are exact in binary floating point (and make 1e-150 / 1e150 coefficients or
   huge intervals harmless).  Leading coefficients below ``2**-60`` of the largest (after that
   scaling, i.e. contributing less than one rounding of the evaluation anywhere on the interval)
   are dropped: this is how a leading 0 or 1e-300 is handled.  All-zero rows are the *zero
   polynomial*: :func:`count_roots` reports -1 for them and :func:`real_roots` gives no roots.
2. *Degree 1* is solved directly (the quotient is correctly rounded); a root that lands exactly
   on ``lo`` or ``hi`` is re-checked exactly.
3. *Sturm path* (:mod:`polyprims.sturm`), per degree group: chains built for all rows at once,
   sign variations at ``lo`` and ``hi`` (a root exactly at ``lo`` is added when ``p(lo)`` is
   exactly zero; that is decided exactly when lo = 0, otherwise an ambiguous sign is flagged),
   bisection on sign-variation counts until each interval holds one root with a certified sign
   change, then safeguarded Newton and one Newton step on a compensated (doubly accurate)
   value of ``p``.  Rows whose chain or signs are numerically doubtful are *flagged*.
4. *Bernstein tier* (:mod:`polyprims.bernstein`) for the flagged rows: certified isolation by
   Descartes' rule on Bernstein coefficients with rigorous error bounds (most flagged rows owe
   their flag to something harmless, such as a nearly double complex pair), polished with
   compensated Horner.
5. *Exact path* (:mod:`polyprims.exact_roots`, python-flint) for what neither decides: multiple
   roots, clusters below float64 resolution, roots on an interval end.  It is exact for the
   float64 input and gives multiplicities.
6. Optional *closed form* for degrees 2..4 (``method="closed"``, :mod:`polyprims.closed_form`)
   with an accuracy check that sends ill-conditioned rows to the Sturm path.  In this NumPy
   implementation it is *not* faster than the Sturm path on [0, 1] (complex arithmetic for all
   n roots, where Sturm works only where roots are) and only ~20 % faster on [-2, 2], where
   most rows have roots; it is offered for POV-Ray parity.

Accuracy: thanks to the compensated final step, a simple root is accurate to about
``eps * (1 + eps * cond)`` with ``cond = sum_j |a_j| |x|^j / |x p'(x)|``: the largest error
against the exact roots over the validation batches (random and clustered, degrees 2..35) was
2e-15; the tests assert the looser
``max(1e-12 |x|, 64 eps cond)`` against mpmath.  Roots from the exact path are within 1 ulp.
Multiplicities are 1 on the float tiers (a multiple root never passes their checks).

Exactness: counts are exact for the float64 input (after the documented degree drop) on every
row the exact path handles, and on the float path wherever its chain check holds; see
:mod:`polyprims.sturm` for what that check does and does not prove and for the validated range.
Note that rounding matters: ``np.poly([0.3, 0.3, ...])`` does not hold a double root, and the
exact answer for it is two roots ~1e-8 apart or none.  Write such inputs with integer or dyadic
coefficients when a true multiple root is meant.

Speed (``bench/bench_roots.py``, 100k N(0, 1) rows, measured side by side with companion
matrix + batched ``np.linalg.eigvals`` + real-root selection; see ``bench/results/roots.md``):
``real_roots`` took 0.35..0.5x of that baseline's time on [0, 1] and 0.8..1.1x on [-2, 2] for
degrees 4 and 7 (zero count errors, max root error 9e-16); ``count_roots`` 0.2..0.25x.
Surfaces that make *every* line degenerate, such as a squared sphere, send all lines that meet
them to the exact path (0.1..0.5 ms a row; 0.13 ms a row on average over grid lines through a
box around a squared sphere), and so do rows of high degree with clustered roots (milliseconds
a row at degree 20..35).

References
----------
C. Sturm, "Mémoire sur la résolution des équations numériques", 1829/1835 (sign variations of the chain
count the distinct real roots in an interval).
J. M. Lane, R. F. Riesenfeld, "Bounds on a polynomial", BIT 21 (1981); F. Rouillier, P. Zimmermann,
"Efficient isolation of polynomial's real roots", J. Comput. Appl. Math. 162 (2004) (Descartes' rule of
signs in the Bernstein basis).
N. J. Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM, 2002 (rounding error of
Horner's rule and of sums of products, the ``gamma_n`` bounds used throughout).
S. Graillat, Ph. Langlois, N. Louvet, "Compensated Horner scheme", 2005 (the final compensated step).
"""

from collections.abc import Iterator
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from . import bernstein, sturm
from .exact_roots import exact_real_roots
from .horner import horner

__all__ = ["real_roots", "count_roots", "first_root", "bracketed_roots"]

_DROP = 2.0**-60
_METHODS = ("sturm", "closed", "exact")


class Prepared(NamedTuple):
    """Rows validated and scaled for the solvers (module docstring, step 1)."""

    c: np.ndarray  #: (M, n+1) the coefficients as given, highest degree first
    s: np.ndarray  #: (M, n+1) scaled: variable by 2**-k, row to largest coefficient in [0.5, 1)
    lo: np.ndarray  #: (M,) interval ends, original variable
    hi: np.ndarray
    k: np.ndarray  #: (M,) the variable's scale exponents (t = 2**k u)
    deg: np.ndarray  #: (M,) degrees after dropping negligible leading coefficients; -1 for the zero polynomial


class GroupChain(NamedTuple):
    """Sturm chains of one degree group of prepared rows and their counts at the interval ends."""

    P: np.ndarray  #: (K, d+1) the group's scaled coefficients
    C: np.ndarray  #: (d+1, K, d+1) chains (:func:`polyprims.sturm.build_chain`)
    beta: np.ndarray  #: (K,) rounding bound of p on [-1, 1]
    a: np.ndarray  #: (K,) scaled interval ends
    b: np.ndarray
    Vlo: np.ndarray  #: (K,) sign variations at a and b
    Vhi: np.ndarray
    plo: np.ndarray  #: (K,) p(a), p(b)
    phi: np.ndarray
    flag: np.ndarray  #: (K,) rows the float chain cannot decide (bad chain or ambiguous end sign)


def _prepare(coeffs: ArrayLike, lo: ArrayLike, hi: ArrayLike) -> Prepared:
    """Validate, scale and split rows; see the module docstring (step 1). Returns a :class:`Prepared`."""
    c = np.asarray(coeffs, dtype=np.float64)
    if c.ndim == 1:
        c = c[None, :]
    if c.ndim != 2 or c.shape[1] < 1:
        raise ValueError(f"coeffs must have shape (M, n+1) with n >= 0, got shape {np.shape(coeffs)}")
    if not np.isfinite(c).all():
        raise ValueError("coeffs must be finite (found inf or nan)")
    M, n1 = c.shape
    lo = np.broadcast_to(np.asarray(lo, dtype=np.float64), (M,)).copy()
    hi = np.broadcast_to(np.asarray(hi, dtype=np.float64), (M,)).copy()
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise ValueError("lo and hi must be finite")
    if (lo > hi).any():
        raise ValueError("lo must be <= hi for every row")
    _, k = np.frexp(np.maximum(np.abs(lo), np.abs(hi)))
    powers = np.arange(n1 - 1, -1, -1)
    mc, ec = np.frexp(c)
    e = ec + k[:, None] * powers
    e = np.where(c != 0, e, np.iinfo(np.int32).min // 2)
    emax = e.max(axis=1)
    zero = (c == 0).all(axis=1)
    emax[zero] = 0
    s = np.ldexp(mc, np.clip(e - emax[:, None], -2000, 0))
    signif = np.abs(s) >= _DROP
    first = np.where(zero, n1 - 1, signif.argmax(axis=1))
    deg = np.where(zero, -1, n1 - 1 - first)
    return Prepared(c, s, lo, hi, k, deg)


def _exact_rows(
    c: np.ndarray, deg: np.ndarray, lo: np.ndarray, hi: np.ndarray, rows: np.ndarray
) -> tuple[np.ndarray, list[int], list[float], list[int]]:
    """Exact path for the given rows; returns counts and flat (row, root, mult) lists."""
    n1 = c.shape[1]
    counts, rr, xx, mm = [], [], [], []
    for r in rows.tolist():
        cnt, xs, ms = exact_real_roots(c[r, n1 - 1 - deg[r] :], lo[r], hi[r])
        counts.append(cnt)
        rr.extend([r] * len(xs))
        xx.extend(xs)
        mm.extend(ms)
    return np.array(counts, dtype=np.int64), rr, xx, mm


def _groups(deg: np.ndarray) -> Iterator[tuple[int, np.ndarray]]:
    """Yield (degree, rows) for every degree >= 2 present."""
    for d in np.unique(deg[deg >= 2]).tolist():
        yield d, np.flatnonzero(deg == d)


def _group_chain(s: np.ndarray, lo_s: np.ndarray, hi_s: np.ndarray, d: int, rows: np.ndarray) -> GroupChain:
    """Chains and end counts of the rows of degree ``d`` (a :class:`GroupChain`)."""
    P = s[rows, s.shape[1] - 1 - d :]
    C, bad = sturm.build_chain(P)
    beta = 2 * (d + 1) * sturm.EPS * np.abs(P).sum(axis=1)
    a = lo_s[rows]
    b = hi_s[rows]
    a0 = a[0] if (a == a[0]).all() else a
    b0 = b[0] if (b == b[0]).all() else b
    Vlo, Vhi, plo, phi, amb = sturm.sturm_counts(C, a0, b0, beta)
    return GroupChain(P, C, beta, a, b, Vlo, Vhi, plo, phi, bad | amb)


def _linear(
    c: np.ndarray, deg: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Degree-1 rows: root -c1/c0 (correctly rounded); returns rows, roots, rows to re-check exactly."""
    rows = np.flatnonzero(deg == 1)
    n1 = c.shape[1]
    a = c[rows, n1 - 2]
    b = c[rows, n1 - 1]
    x = -b / a
    inside = (x > lo[rows]) & (x < hi[rows])
    edge = (x == lo[rows]) | (x == hi[rows])
    return rows[inside], x[inside], rows[edge]


#: Highest degree counted from the Sturm chain's two end evaluations alone (see count_roots).
_COUNT_BY_CHAIN = 10


def count_roots(coeffs: ArrayLike, lo: ArrayLike, hi: ArrayLike, *, method: str = "sturm") -> np.ndarray:
    """Return the number of distinct real roots of each polynomial in the closed interval [lo, hi].

    Parameters
    ----------
    coeffs : (M, n+1) array_like of float
        Coefficients, highest degree first (a 1-D array is one polynomial).
    lo, hi : float or (M,) array_like
        Interval ends, finite, ``lo <= hi``.
    method : {"sturm", "exact"}
        "sturm" (default): float64 Sturm counts, exact fallback for the rows it flags.
        "exact": every row through python-flint (slow; for certainty or as a reference).

    Returns
    -------
    (M,) int64
        Distinct roots in [lo, hi] (a multiple root counts once); **-1 for the zero polynomial**
        (every t is a root).  Rows the float64 Sturm count flags are counted by the certified
        Bernstein tier, and what that cannot decide exactly (python-flint).

    Notes
    -----
    Up to degree 10 no root location is done: one chain per row and two chain evaluations.  From
    degree 11 on the roots are isolated (as :func:`real_roots` does, without polishing them) and
    counted: there the two evaluations alone miscounted about 1 row in 300 with roots closer than
    1e-8, which isolation detects and sends to the certified tiers.  The count is exact for the input
    except for leading coefficients dropped as negligible (module docstring).
    """
    if method not in ("sturm", "exact"):
        raise ValueError(f"method must be 'sturm' or 'exact', got {method!r}")
    c, s, lo, hi, k, deg = _prepare(coeffs, lo, hi)
    count = np.zeros(c.shape[0], dtype=np.int64)
    count[deg < 0] = -1
    if method == "exact":
        ex = np.flatnonzero(deg >= 1)
        count[ex] = _exact_rows(c, deg, lo, hi, ex)[0]
        return count
    high = np.flatnonzero(deg > _COUNT_BY_CHAIN)
    if high.size:
        span = float(np.max(hi[high] - lo[high]))  # any point of an isolating bracket will do
        count[high] = np.diff(real_roots(c[high], lo[high], hi[high], tol=span)[1])
        deg = np.where(deg > _COUNT_BY_CHAIN, -1, deg)
    lin_rows, _, lin_edge = _linear(c, deg, lo, hi)
    count[lin_rows] = 1
    exact = [lin_edge]
    lo_s, hi_s = np.ldexp(lo, -k), np.ldexp(hi, -k)
    for d, rows in _groups(deg):
        g = _group_chain(s, lo_s, hi_s, d, rows)
        count[rows] = g.Vlo - g.Vhi + (g.plo == 0)
        f = np.flatnonzero(g.flag)
        if f.size:
            (br, *_), resolved = bernstein.isolate(g.P[f], g.a[f], g.b[f])
            count[rows[f]] = np.bincount(br, minlength=f.size)
            exact.append(rows[f[~resolved]])
    ex = np.concatenate(exact)
    if ex.size:
        count[ex] = _exact_rows(c, deg, lo, hi, ex)[0]
    return count


def real_roots(
    coeffs: ArrayLike,
    lo: ArrayLike,
    hi: ArrayLike,
    *,
    tol: float | None = None,
    method: str = "sturm",
    return_multiplicity: bool = False,
) -> tuple[np.ndarray, ...]:
    """Distinct real roots of each polynomial in [lo, hi], sorted, in one flat array.

    Parameters
    ----------
    coeffs : (M, n+1) array_like of float
        Coefficients, highest degree first (a 1-D array is one polynomial).
    lo, hi : float or (M,) array_like
        Interval ends, finite, ``lo <= hi``; roots exactly at an end are included.
    tol : float, optional
        Absolute tolerance on the roots; None (default) polishes as far as float64 allows.
    method : {"sturm", "closed", "exact"}
        "sturm": float64 Sturm with exact fallback for flagged rows.  "closed": closed-form
        formulas for degrees 2..4 where their accuracy check passes, Sturm for the rest.
        "exact": every row through python-flint (slow; a reference).
    return_multiplicity : bool
        Also return the multiplicity of every root.

    Returns
    -------
    roots : (R,) float64
        Roots of row m are ``roots[offsets[m]:offsets[m+1]]``, ascending.
    offsets : (M+1,) int64
    mult : (R,) int64, only with ``return_multiplicity=True``.

    Notes
    -----
    The zero polynomial gives no roots here; use :func:`count_roots` (-1) to tell it apart.
    Roots of the exact path that round to the same float64 are merged (multiplicities added).
    """
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    if tol is not None and not (np.isfinite(tol) and tol >= 0):
        raise ValueError(f"tol must be a finite number >= 0 or None, got {tol!r}")
    prep = _prepare(coeffs, lo, hi)
    c, s, lo, hi, k, deg = prep
    M = c.shape[0]
    out_row, out_x, out_m = [], [], []

    def emit(r: ArrayLike, x: ArrayLike, m: ArrayLike | None = None) -> None:
        out_row.append(np.asarray(r, dtype=np.int64))
        out_x.append(np.asarray(x, dtype=np.float64))
        out_m.append(np.ones(len(out_row[-1]), dtype=np.int64) if m is None else np.asarray(m, dtype=np.int64))

    if method == "exact":
        exact = [np.flatnonzero(deg >= 1)]
        todo = np.zeros(M, dtype=bool)
    else:
        lin_rows, lin_x, lin_edge = _linear(c, deg, lo, hi)
        emit(lin_rows, lin_x)
        exact = [lin_edge]
        todo = deg >= 2
    if method == "closed":
        from .closed_form import closed_form_roots

        cf = todo & (deg <= 4)
        rows = np.flatnonzero(cf)
        if rows.size:
            ok, r, x = closed_form_roots(prep, rows)
            emit(r, x)
            todo[rows[ok]] = False
    lo_s, hi_s = np.ldexp(lo, -k), np.ldexp(hi, -k)
    scale = np.ldexp(1.0, k)
    tol_s = 0.0 if tol is None else tol
    for d, rows in _groups(np.where(todo, deg, -1)):
        P, C, beta, a, b, Vlo, Vhi, plo, phi, flag = _group_chain(s, lo_s, hi_s, d, rows)
        g = np.flatnonzero(~flag)
        brackets, (erow, ex), flagged = sturm.isolate(C[:, g], beta[g], a[g], b[g], Vlo[g], Vhi[g], plo[g], phi[g])
        # rows the Sturm path flagged: certified Bernstein isolation first, exact for what it cannot decide
        f = np.concatenate([np.flatnonzero(flag), g[flagged]])
        if f.size:
            (fr, fa, fb, fpa, fpb), resolved = bernstein.isolate(P[f], a[f], b[f])
            exact.append(rows[f[~resolved]])
            if fr.size:
                rr = rows[f[fr]]
                x = sturm.polish(P, f[fr], fa, fb, fpa, fpb, tol=tol_s / scale[rr], compensated=True)
                emit(rr, np.clip(x * scale[rr], lo[rr], hi[rr]))
        at_lo = g[(plo[g] == 0) & ~flagged]
        emit(rows[at_lo], lo[rows[at_lo]])
        emit(rows[g[erow]], np.clip(ex * scale[rows[g[erow]]], lo[rows[g[erow]]], hi[rows[g[erow]]]))
        br, ba, bb, pa, pb = brackets
        if br.size:
            rr = rows[g[br]]
            x = sturm.polish(P, g[br], ba, bb, pa, pb, tol=tol_s / scale[rr])
            if tol is None:
                x = sturm.refine(P, g[br], x, ba, bb)
            emit(rr, np.clip(x * scale[rr], lo[rr], hi[rr]))
    ex_rows = np.concatenate(exact) if exact else np.zeros(0, dtype=np.int64)
    if ex_rows.size:
        _, rr, xx, mm = _exact_rows(c, deg, lo, hi, ex_rows)
        emit(rr, xx, mm)
    row = np.concatenate(out_row) if out_row else np.zeros(0, dtype=np.int64)
    xs = np.concatenate(out_x) if out_x else np.zeros(0)
    ms = np.concatenate(out_m) if out_m else np.zeros(0, dtype=np.int64)
    order = np.lexsort((xs, row))
    row, xs, ms = row[order], xs[order], ms[order]
    offsets = np.zeros(M + 1, dtype=np.int64)
    np.cumsum(np.bincount(row, minlength=M), out=offsets[1:])
    if return_multiplicity:
        return xs, offsets, ms
    return xs, offsets


def first_root(coeffs: ArrayLike, lo: ArrayLike, hi: ArrayLike) -> np.ndarray:
    """Smallest root of each polynomial in [lo, hi], NaN where there is none.

    Parameters are those of :func:`real_roots`.  The zero polynomial gives ``lo``.

    Returns
    -------
    (M,) float64
    """
    roots, offsets = real_roots(coeffs, lo, hi)
    M = offsets.size - 1
    out = np.full(M, np.nan)
    has = offsets[1:] > offsets[:-1]
    out[has] = roots[offsets[:-1][has]]
    c = np.asarray(coeffs, dtype=np.float64).reshape(M, -1)
    zero = (c == 0).all(axis=1)
    out[zero] = np.broadcast_to(np.asarray(lo, dtype=np.float64), (M,))[zero]
    return out


def bracketed_roots(coeffs: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Return a root of each polynomial in its bracket [lo, hi], where the end values have opposite signs.

    The mesher's ``solver='auto'``: the node signs at the ends of a grid edge certify a sign change, so no
    root count is needed. A few Newton steps from the regula-falsi point, accepted where a sign change at
    the neighbouring floats certifies the result (:func:`_fast_newton`); the rest by Newton's method
    safeguarded by bisection (:func:`_bracketed_newton`). The rest are mostly nearly double roots (grid lines
    tangent to the surface), where Newton converges linearly: :func:`polyprims.sturm.polish`, whose
    ``rtsafe`` rule bisects whenever a step does not halve the previous one, took twice the time on them.

    Parameters
    ----------
    coeffs : ndarray, shape (n+1, M)
        One polynomial a column, highest degree first (this layout keeps Horner's rule fast).
    lo, hi : ndarray, shape (M,)
        The brackets.

    Returns
    -------
    ndarray, shape (M,)
        A root in each bracket, to float64 precision for a simple root. Where the polynomial's own end
        values do not have opposite signs (a root within rounding of an end), the end with the smaller
        magnitude.

    Examples
    --------
    >>> x = bracketed_roots(np.array([[1.0], [0.0], [-2.0]]), np.array([1.0]), np.array([2.0]))  # x² - 2 on [1, 2]
    >>> bool(abs(x[0] - 2**0.5) <= 2 * np.spacing(2**0.5))
    True
    """
    x, ok = _fast_newton(coeffs, lo, hi)
    todo = np.flatnonzero(~ok)
    if todo.size:
        x[todo] = _bracketed_newton(coeffs[:, todo], lo[todo], hi[todo])
    return x


def _fast_newton(ct: np.ndarray, lo: np.ndarray, hi: np.ndarray, *, steps: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Take a few plain Newton steps from the regula-falsi point, then a check.

    A row is accepted when the ends bracket a root, its last Newton step is within four ulps and the
    polynomial changes sign across the result (at the neighbouring floats), or when the value is exactly
    zero; the others go to :func:`_bracketed_newton`. ``ct`` is (n+1, M), one polynomial a column
    (contiguous rows keep Horner's rule fast).
    Returns (x (M,), accepted (M,) bool).
    """
    n = ct.shape[0] - 1
    dct = ct[:-1] * np.arange(n, 0, -1)[:, None]
    fa, fb = horner(ct, lo), horner(ct, hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (lo * fb - hi * fa) / (fb - fa)
        x = np.where(np.isfinite(x), np.clip(x, lo, hi), 0.5 * (lo + hi))
        for _ in range(steps):
            x = np.clip(x - horner(ct, x) / horner(dct, x), lo, hi)
        fx = horner(ct, x)
        step = fx / horner(dct, x)
    small = np.abs(step) <= 4 * np.spacing(np.abs(x))
    # Converged inside the edge and certified by a sign change at the neighbouring floats (a root within
    # one ulp); the rest (noisy values next to singular points) go to the bracketed iteration.
    fl, fh = horner(ct, np.nextafter(x, lo)), horner(ct, np.nextafter(x, hi))
    certified = (np.sign(fl) * np.sign(fh) <= 0) | (np.sign(fl) * np.sign(fx) <= 0)
    ok = ((small & (x >= lo) & (x <= hi) & certified) | (fx == 0)) & (np.sign(fa) * np.sign(fb) < 0) & np.isfinite(x)
    return x, ok


def _bracketed_newton(c: np.ndarray, a: np.ndarray, b: np.ndarray, *, iterations: int = 100) -> np.ndarray:
    """Return a root of each column's polynomial in its bracket [a, b], by Newton's method safeguarded by bisection.

    ``c`` is (n+1, M), one polynomial a column, highest degree first.

    The bracket shrinks with the sign of every new value, a Newton step that leaves it is replaced by
    bisection, and a row stops when its Newton step is within two ulps (or the bracket is one ulp
    wide, or a value is exactly zero). Where the polynomial's own end values do not bracket a root (a
    root within rounding of an end), the end with the smaller magnitude is returned. Vectorised.
    """
    n = c.shape[0] - 1
    dc = c[:-1] * np.arange(n, 0, -1)[:, None]
    a = np.array(a, dtype=np.float64)
    b = np.array(b, dtype=np.float64)
    fa, fb = horner(c, a), horner(c, b)
    out = np.where(np.abs(fa) <= np.abs(fb), a, b)
    active = np.flatnonzero(np.sign(fa) * np.sign(fb) < 0)
    a, b, fa, fb, c, dc = a[active], b[active], fa[active], fb[active], c[:, active], dc[:, active]
    x = (a * fb - b * fa) / (fb - fa)
    x = np.where((x > a) & (x < b), x, a + 0.5 * (b - a))
    for _ in range(iterations):
        if not active.size:
            break
        fx, dfx = horner(c, x), horner(dc, x)
        left = np.sign(fx) == np.sign(fa)
        a, fa = np.where(left, x, a), np.where(left, fx, fa)
        b, fb = np.where(left, b, x), np.where(left, fb, fx)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - fx / dfx
        ok = np.isfinite(newton) & (newton >= a) & (newton <= b)
        xn = np.where(ok, newton, a + 0.5 * (b - a))
        done = (
            (fx == 0)
            | (ok & (np.abs(xn - x) <= 2 * np.spacing(np.abs(x) + np.spacing(1.0))))
            | (np.nextafter(a, b) >= b)
        )
        xn = np.where(fx == 0, x, xn)
        if done.any():
            out[active[done]] = np.clip(xn[done], a[done], b[done])
            keep = ~done
            active, a, b, fa, fb, xn = (v[keep] for v in (active, a, b, fa, fb, xn))
            c, dc = c[:, keep], dc[:, keep]
        x = xn
    if active.size:
        out[active] = a + 0.5 * (b - a)
    return out
