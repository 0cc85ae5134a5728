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
"""

from math import comb

import numpy as np

__all__ = ["bernstein_coefficients", "isolate"]

EPS = np.finfo(np.float64).eps
MAX_DEPTH = 40
MAX_INTERVALS = 64


def _basis_matrix(d):
    """(d+1, d+1) matrix T with b_i = sum_j T[i, j] q_j, q_j the coefficient of u^j."""
    T = np.zeros((d + 1, d + 1))
    for i in range(d + 1):
        for j in range(i + 1):
            T[i, j] = comb(i, j) / comb(d, j)
    return T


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
    T = _basis_matrix(d)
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
        s = B > 0
        V = (s[:, 1:] != s[:, :-1]).sum(axis=1)
        zero = allsure & (V == 0)
        one = allsure & (V == 1)
        for lst, z in zip(out, (row[one], a[one], b[one], B[one, 0], B[one, -1])):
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
