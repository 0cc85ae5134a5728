"""Certified float64 root isolation by Bernstein coefficients (Descartes' rule), for rows Sturm flags.

The float64 Sturm path hands over rows whose chain it does not trust.  Most of them have nothing
wrong near the interval (a nearly double *complex* pair elsewhere is enough to make a remainder
small), and python-flint costs 0.1..0.5 ms a row, so this middle tier tries first:

For a subinterval [a, b] the Bernstein coefficients ``b_i`` of ``p(a + (b - a) u)``, u in [0, 1],
are computed by a Taylor shift and a fixed positive matrix, together with a rigorous bound on
their rounding error (the same computation on absolute values times ``gamma = 4 (d + 2) eps``,
Higham's bound for sums of products).  When every ``b_i`` is farther from 0 than its bound, the
number ``V`` of sign changes in them is exact, and Descartes' rule in the Bernstein basis says
that the number of roots in (a, b) is ``V`` minus an even number: ``V = 0`` proves no root and
``V = 1`` proves exactly one (simple) root, with ``p(a) = b_0`` and ``p(b) = b_d`` of opposite
signs.  Otherwise the interval is split (slightly off-centre, so that dyadic roots like 0.5
do not land on a split point), up to a depth limit; rows that still hold an
undecided interval (multiple roots, clusters, roots on an end) go to the exact path.

Everything is vectorised over (row, interval) pairs; loops run over degree and depth.

References
----------
J. M. Lane, R. F. Riesenfeld, "Bounds on a polynomial", BIT 21 (1981) (sign variations of the Bernstein
coefficients bound the roots in the interval: Descartes' rule of signs in the Bernstein basis).
F. Rouillier, P. Zimmermann, "Efficient isolation of polynomial's real roots", J. Comput. Appl. Math. 162
(2004) (subdivision with de Casteljau's algorithm).
N. J. Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM, 2002, ch. 3 (the
``gamma_n`` bound of sums of products used for ``err``).
"""

from functools import lru_cache
from math import comb

import numpy as np

__all__ = ["bernstein_coefficients", "isolate", "basis_matrix", "interval_matrix", "variations", "halve"]

EPS = np.finfo(np.float64).eps
MAX_DEPTH = 40
MAX_INTERVALS = 64


@lru_cache(maxsize=64)
def basis_matrix(d):
    """Return the (d+1, d+1) matrix T with ``b_i = sum_j T[i, j] q_j``: power coefficients on [0, 1] to Bernstein ones.

    ``q_j`` is the coefficient of ``u^j`` (lowest first), ``b_i`` the i-th Bernstein coefficient of degree d;
    ``T[i, j] = C(i, j) / C(d, j)`` for ``j <= i``. Read-only (cached).

    Examples
    --------
    >>> basis_matrix(2)
    array([[1. , 0. , 0. ],
           [1. , 0.5, 0. ],
           [1. , 1. , 1. ]])
    """
    T = np.zeros((d + 1, d + 1))
    for i in range(d + 1):
        for j in range(i + 1):
            T[i, j] = comb(i, j) / comb(d, j)
    T.flags.writeable = False
    return T


def interval_matrix(n, a, b):
    """Matrices mapping power coefficients (highest first) to Bernstein coefficients on [a, b].

    Parameters
    ----------
    n : int
        Degree.
    a, b : float or ndarray, shape (S,)
        Interval ends.

    Returns
    -------
    ndarray, shape (n+1, n+1), or (S, n+1, n+1) for arrays
        ``M @ c`` are the Bernstein coefficients on [a, b] of the polynomial with coefficients ``c``
        (highest degree first). Plain float64 products, without error bounds (see
        :func:`bernstein_coefficients` for certified ones).

    Examples
    --------
    >>> interval_matrix(2, 0.0, 1.0) @ np.array([1.0, 0.0, -0.25])  # u² - 1/4 on [0, 1]
    array([-0.25, -0.25,  0.75])
    """
    a = np.asarray(a, dtype=np.float64)
    w = np.asarray(b, dtype=np.float64) - a
    k = np.arange(n + 1)
    binom = np.array([[comb(int(kk), int(mm)) for kk in k] for mm in k], dtype=np.float64)  # [m, k] = C(k, m)
    expo = np.clip(k[None, :] - k[:, None], 0, None)  # k - m where >= 0
    # q(u) = p(a + w u): d_m = sum_k c_k C(k, m) a^(k-m) w^m   (c lowest first)
    shift = binom * a[..., None, None] ** expo * w[..., None, None] ** k[:, None]
    return (basis_matrix(n) @ shift)[..., ::-1]


def variations(b, axis=-1):
    """Sign variations of Bernstein coefficients along ``axis`` (Descartes' rule: a bound on the roots).

    A zero counts as positive; for a bound that can only add variations, so it stays safe.

    Examples
    --------
    >>> int(variations(np.array([-0.25, -0.25, 0.75])))
    1
    """
    neg = b < 0
    return np.diff(neg, axis=axis).sum(axis=axis, dtype=np.int16)  # (degree < 2**15)


def halve(b):
    """De Casteljau split at the midpoint: Bernstein coefficients (P, n+1) to those of the left and right halves."""
    n = b.shape[1] - 1
    left = np.empty_like(b)
    right = np.empty_like(b)
    work = b.copy()
    left[:, 0], right[:, n] = work[:, 0], work[:, n]
    for k in range(1, n + 1):
        work = 0.5 * (work[:, :-1] + work[:, 1:])
        left[:, k], right[:, n - k] = work[:, 0], work[:, -1]
    return left, right


def bernstein_coefficients(P, a, b):
    """Bernstein coefficients of each row's polynomial on its interval, with error bounds.

    Parameters
    ----------
    P : (K, d+1) float64, highest degree first.
    a, b : (K,) float64 interval ends.

    Returns
    -------
    B : (K, d+1) Bernstein coefficients on [a, a + h], h = b - a rounded up (so the interval
        covers [a, b]); ``B[:, 0] ~ p(a)`` and ``B[:, -1] ~ p(a + h)``.
    err : (K, d+1) rigorous bounds on ``|B - exact|`` (exact = for the same P, a, h).
    """
    d = P.shape[1] - 1
    c = P.copy()
    ca = np.abs(P)
    aa = np.abs(a)
    for i in range(d):
        for j in range(1, d + 1 - i):
            c[:, j] += a * c[:, j - 1]
            ca[:, j] += aa * ca[:, j - 1]
    h = np.nextafter(b - a, np.inf)  # rounded up so that [a, a + h] covers [a, b]
    h = np.where(b == a, 0.0, h)
    q = c[:, ::-1].copy()
    qa = ca[:, ::-1].copy()
    hp = np.ones_like(h)
    for j in range(1, d + 1):
        hp = hp * h
        q[:, j] *= hp
        qa[:, j] *= np.abs(hp)
    T = basis_matrix(d)
    B = q @ T.T
    err = 4 * (d + 2) * EPS * (qa @ T.T) * (1 + 1e-6)
    return B, err


def isolate(P, lo, hi):
    """Certified isolation of the roots in [lo, hi] of each row, or give up on the row.

    Parameters
    ----------
    P : (K, d+1) float64, highest degree first, nonzero leading coefficient.
    lo, hi : (K,) interval ends with ``lo < hi``.

    Returns
    -------
    brackets : tuple (row, a, b, pa, pb)
        One bracket per root, with certified opposite signs ``pa``, ``pb`` of ``p`` at its ends.
    resolved : (K,) bool
        Rows whose every root in [lo, hi] is in ``brackets``; the others need the exact path.
    """
    K = P.shape[0]
    resolved = np.ones(K, dtype=bool)
    row = np.arange(K)
    a, b = lo.astype(np.float64), hi.astype(np.float64)
    out = ([], [], [], [], [])
    for _ in range(MAX_DEPTH):
        if row.size == 0:
            break
        B, err = bernstein_coefficients(P[row], a, b)
        sure = np.abs(B) > err
        # an original end with an uncertain sign cannot be decided here
        end_bad = (~sure[:, 0] & (a == lo[row])) | (~sure[:, -1] & (b == hi[row]))
        resolved[row[end_bad]] = False
        allsure = sure.all(axis=1)
        V = variations(B)  # every coefficient is nonzero where it counts (allsure)
        zero = allsure & (V == 0)
        one = allsure & (V == 1)
        for lst, z in zip(out, (row[one], a[one], b[one], B[one, 0], B[one, -1]), strict=True):
            lst.append(z)
        split = ~(zero | one) & resolved[row]
        tiny = (b - a) <= 8 * EPS * np.maximum(np.abs(a), np.abs(b)) + 1e-300
        resolved[row[split & tiny]] = False
        split &= ~tiny
        row, a, b = row[split], a[split], b[split]
        m = a + 0.4921875 * (b - a)  # off-centre: dyadic roots such as 0.5 would sit on every split
        row = np.concatenate([row, row])
        a, b = np.concatenate([a, m]), np.concatenate([m, b])
        many = np.bincount(row, minlength=K) > MAX_INTERVALS
        resolved[many] = False
        keep = resolved[row]
        row, a, b = row[keep], a[keep], b[keep]
    resolved[row] = False
    brackets = tuple(np.concatenate(z) for z in out)
    keep = resolved[brackets[0]]
    return tuple(z[keep] for z in brackets), resolved
