"""Batched float64 Sturm sequences: chains, sign-variation counts, bisection isolation, polishing.

Everything here works on one *group* of K polynomials of the same degree d >= 2, already
prepared by :mod:`polyprims.roots`: coefficients highest degree first, nonzero leading
coefficient, largest coefficient in [0.5, 1), and the search interval inside [-1, 1].  All loops run over
the degree or over bisection/Newton iterations; the batch dimension is always vectorised.

Failure detection (rows are *flagged* and handed to the exact path instead of being guessed):

- chain health: the sign-variation count only needs each computed triple to satisfy
  ``p_{k-1} = q_k p_k - p_{k+1}`` up to a residual smaller than ``|p_{k+1}|`` where ``p_k``
  vanishes (then the Sturm property holds for the computed chain, whatever the accumulated
  error).  We bound that local residual, relative to the new remainder's largest coefficient,
  by ``err = 2 (m+1) eps (1 + |q1| + |q0|) / ||r||`` and flag the row when
  ``err > CHAIN_TOL = 1e-9``: multiple roots (the remainder is rounding noise), tight
  clusters, abnormal chains whose degree drops by more than one (huge quotient).  The value
  was chosen from exact-count validation: the count disagreements seen with looser values
  (degree 7, triple clusters ~1e-7 apart) had ``err`` of 1.4e-8..2.5e-8; at 1e-9 about 0.2 %
  (degree 4) and 0.6 % (degree 7) of N(0, 1) random rows go exact;
- ambiguous signs: ``|p(x)|`` at an interval end below the a-priori Horner error bound
  ``beta = 2 (d+1) eps sum|a_j|`` (valid for |x| <= 1), except at x = 0 where ``p(0)`` is exact;
- isolation: an interval that still holds two or more roots (or one root without a certified
  sign change of ``p``) when it is only a few ulps wide.

Certificate for the rows that are not flagged: each reported root comes with a bracket on which
``p`` has a sign change certified against ``beta``, so it is a genuine root of odd multiplicity,
and it is polished inside that bracket.  That there are no *further* roots rests on the float
Sturm count, which is trusted only when the chain passed the health check above; that check is a
heuristic (the residual is bounded against coefficient norms, not against ``|p_{k+1}|`` at the
zeros of ``p_k``), validated against exact counts: no disagreement on tens of thousands of random
and clustered rows of degree <= 10 (pairs down to 1e-9 apart, triples to 1e-6); at degree >= 12
with root pairs closer than ~1e-8, a few rows per thousand disagreed with the exact count of the
rounded input when counted from the chain's end values alone.  Isolation catches those (its
sign-change certification flags them for the certified tiers), so ``roots.count_roots`` isolates from
degree 11 on; ``method="exact"`` remains the reference.

References
----------
C. Sturm, "Mémoire sur la résolution des équations numériques", 1829/1835.
N. J. Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM, 2002, ch. 5 (the Horner
error bound behind ``beta``).
W. H. Press et al., *Numerical Recipes*, 3rd ed., 2007, sec. 9.4 (``rtsafe``: Newton safeguarded by
bisection, as in :func:`polish`).
"""

import numpy as np

from .horner import comp_horner, horner

__all__ = ["build_chain", "chain_values", "variations", "sturm_counts", "isolate", "polish", "refine"]

EPS = np.finfo(np.float64).eps
CHAIN_TOL = 1e-9
MAX_BISECT = 200
MAX_POLISH = 200


def build_chain(P):
    """Sturm chains of a batch of polynomials, built for all rows at once.

    Parameters
    ----------
    P : (K, d+1) float64
        Coefficients, highest degree first, nonzero leading coefficient, ``max |P|`` in [0.5, 1].

    Returns
    -------
    C : (d+1, K, d+1) float64
        ``C[j, m, k]`` is the coefficient of ``t^(d-j)`` in chain member ``k`` of row ``m``
        (member ``k`` has degree ``d-k``; its higher coefficients are zero).  The coefficient
        index comes first so that each Horner step reads a contiguous (K, d+1) slice.  Members
        are ``p, p', -rem(p, p'), ...``, each scaled by a positive factor to largest coefficient 1.
    bad : (K,) bool
        Rows whose chain failed the health check (see the module docstring).
    """
    K, n1 = P.shape
    d = n1 - 1
    C = np.zeros((n1, K, n1))
    a = P
    b = P[:, :-1] * np.arange(d, 0, -1, dtype=np.float64)
    b = b / np.abs(b).max(axis=1, keepdims=True)
    C[:, :, 0] = a.T
    C[1:, :, 1] = b.T
    bad = np.zeros(K, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(1, d):
            lb = b[:, 0]
            q1 = a[:, 0] / lb
            q0 = (a[:, 1] - q1 * b[:, 1]) / lb
            r = a[:, 2:].copy()
            r[:, :-1] -= q1[:, None] * b[:, 2:]
            r -= q0[:, None] * b[:, 1:]
            rn = np.abs(r).max(axis=1)
            qn = np.abs(q1) + np.abs(q0)
            err_r = (r.shape[1] + 1) * 2 * EPS * (1 + qn) / rn
            bad_k = ~(err_r <= CHAIN_TOL)  # also catches rn == 0, inf and nan
            bad |= bad_k
            rn = np.where(bad_k, 1.0, rn)
            nxt = -r / rn[:, None]
            nxt[bad_k] = 0.0
            nxt[bad_k, 0] = 1.0  # keep later steps finite; the row is discarded anyway
            C[k + 1 :, :, k + 1] = nxt.T
            a, b = b, nxt
    return C, bad


def chain_values(C, x):
    """Evaluate all chain members at ``x`` (K,) by Horner; returns (K, d+1)."""
    n1 = C.shape[0]
    if np.ndim(x) == 0:
        if x == 0:
            return C[n1 - 1].copy()
        if x == 1:
            return C.sum(axis=0)
    x = np.broadcast_to(np.asarray(x, dtype=np.float64), C.shape[1:2])[:, None]
    return horner(C, x)


def variations(v):
    """Sign variations of chain values (K, d+1), ignoring a zero value of ``p`` itself.

    A zero of an inner member is counted as negative: its neighbours have opposite signs (the
    Sturm property), so either choice gives the same count.
    """
    s = v > 0
    ch = s[:, 1:] != s[:, :-1]
    V = ch.sum(axis=1)
    V -= (v[:, 0] == 0) & ch[:, 0]
    return V


def sturm_counts(C, lo, hi, beta):
    """Sign variations and values of ``p`` at ``lo`` and ``hi``.

    Returns ``Vlo, Vhi, plo, phi, ambiguous`` where ``ambiguous`` marks rows whose ``p(lo)`` or
    ``p(hi)`` is within the rounding bound ``beta`` (and not exact because x = 0).
    """
    vlo = chain_values(C, lo)
    vhi = chain_values(C, hi)
    plo, phi = vlo[:, 0], vhi[:, 0]
    amb = ((np.abs(plo) <= beta) & (np.asarray(lo) != 0)) | ((np.abs(phi) <= beta) & (np.asarray(hi) != 0))
    return variations(vlo), variations(vhi), plo, phi, amb


def isolate(C, beta, lo, hi, Vlo, Vhi, plo, phi):
    """Isolate the roots in (lo, hi] of every row by bisection on Sturm counts.

    Parameters
    ----------
    C : (d+1, K, d+1) chains from :func:`build_chain`.
    beta : (K,) rounding bound for ``p`` on [-1, 1].
    lo, hi, Vlo, Vhi, plo, phi : (K,) arrays
        Interval ends, their sign variations and values of ``p`` (``plo == 0`` means exactly 0).

    Returns
    -------
    brackets : tuple (row, a, b, pa, pb) of arrays
        One bracket per root with a certified sign change ``sign(pa) != sign(pb)``.
    exact_roots : tuple (row, x)
        Roots found exactly at a bracket end (``p(x) == 0`` exactly, only possible at x = 0).
    flagged : (K,) bool
        Rows the float path could not decide.
    """
    K = C.shape[1]
    flagged = np.zeros(K, dtype=bool)
    row = np.arange(K)
    a, b, Va, Vb, pa, pb = lo.copy(), hi.copy(), Vlo, Vhi, plo, phi
    done = ([], [], [], [], [])
    ex_row, ex_x = [], []
    for _ in range(MAX_BISECT):
        c = Va - Vb
        keep = c > 0
        row, a, b, Va, Vb, pa, pb, c = (z[keep] for z in (row, a, b, Va, Vb, pa, pb, c))
        at_b = (c == 1) & (pb == 0)
        ok = (c == 1) & (pa != 0) & (pb != 0) & ((pa > 0) != (pb > 0))
        ex_row.append(row[at_b])
        ex_x.append(b[at_b])
        for lst, z in zip(done, (row, a, b, pa, pb), strict=True):
            lst.append(z[ok])
        go = ~(at_b | ok)
        row, a, b, Va, Vb, pa, pb = (z[go] for z in (row, a, b, Va, Vb, pa, pb))
        if row.size == 0:
            break
        tiny = (b - a) <= 4 * EPS * np.maximum(np.abs(a), np.abs(b)) + 1e-300
        flagged[row[tiny]] = True
        live = ~flagged[row]
        row, a, b, Va, Vb, pa, pb = (z[live] for z in (row, a, b, Va, Vb, pa, pb))
        if row.size == 0:
            break
        Cs = C[:, row]
        m = 0.5 * (a + b)
        v = chain_values(Cs, m)
        amb = np.abs(v[:, 0]) <= beta[row]
        if amb.any():
            m[amb] = a[amb] + 0.3125 * (b[amb] - a[amb])
            v[amb] = chain_values(Cs[:, amb], m[amb])
            amb2 = np.abs(v[:, 0]) <= beta[row]
            flagged[row[amb2]] = True
        Vm, pm = variations(v), v[:, 0]
        row = np.concatenate([row, row])
        a, b = np.concatenate([a, m]), np.concatenate([m, b])
        Va, Vb = np.concatenate([Va, Vm]), np.concatenate([Vm, Vb])
        pa, pb = np.concatenate([pa, pm]), np.concatenate([pm, pb])
        live = ~flagged[row]
        row, a, b, Va, Vb, pa, pb = (z[live] for z in (row, a, b, Va, Vb, pa, pb))
    else:
        flagged[row] = True
    brackets = tuple(np.concatenate(lst) for lst in done)
    keep = ~flagged[brackets[0]]
    brackets = tuple(z[keep] for z in brackets)
    ex_row, ex_x = np.concatenate(ex_row), np.concatenate(ex_x)
    keep = ~flagged[ex_row]
    return brackets, (ex_row[keep], ex_x[keep]), flagged


def polish(P, row, a, b, pa, pb, *, tol=0.0, compensated=False):
    """Polish bracketed simple roots by safeguarded Newton (bisection when Newton leaves the bracket).

    The start is the regula falsi point of the bracket.  Each step keeps the bracket, bisects
    when Newton leaves it or fails to halve the step every two iterations (as ``rtsafe``), and a
    root stops when the step is below ``max(tol, 2 ulp)``, the bracket is that narrow, or ``p``
    is exactly 0.  (Stopping early on a predicted error ``|p''/(2p')| step^2`` was tried and
    removed: where ``p''`` happens to vanish it accepts a point that is not a root.)

    Parameters
    ----------
    P : (K, d+1) coefficients, highest degree first.
    row, a, b, pa, pb : (R,) arrays
        Row of each root, its bracket and the (certified, opposite) signs of ``p`` there.
    tol : float or (R,) array
        Absolute tolerance; 0 means as close as float64 allows (steps below 2 ulp of x).
    compensated : bool
        Evaluate ``p`` by compensated Horner (:func:`polyprims.horner.comp_horner`): roots of ill-conditioned
        rows (clusters) then come out accurate to about ``cond * eps**2`` instead of ``cond * eps``.

    Returns
    -------
    x : (R,) float64 roots, each inside its bracket.
    """
    Q = np.ascontiguousarray(P[row].T)
    a, b = a.copy(), b.copy()
    tol = np.broadcast_to(np.asarray(tol, dtype=np.float64), a.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = a - pa * (b - a) / (pb - pa)
    x = np.where((x > a) & (x < b), x, 0.5 * (a + b))
    out = x.copy()
    idx = np.arange(row.size)
    sa = pa > 0
    tl = tol.copy()
    dx1 = dx2 = b - a
    for _ in range(MAX_POLISH):
        if idx.size == 0:
            break
        p, dp = comp_horner(Q, x) if compensated else horner(Q, x, derivative=True)
        right = (p > 0) == sa
        a = np.where(right, x, a)
        b = np.where(right, b, x)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = p / dp
        xn = x - newton
        # rtsafe-style safeguard: bisect when Newton leaves the bracket or does not halve every two steps
        bis = ~((xn > a) & (xn < b)) | (np.abs(newton) > 0.5 * np.abs(dx2))
        xn = np.where(bis, 0.5 * (a + b), xn)
        step = np.abs(xn - x)
        lim = np.maximum(tl, 2 * EPS * np.abs(xn))
        conv = (p == 0) | (step <= lim) | (b - a <= lim)
        out[idx] = np.where(p == 0, x, xn)
        dx2, dx1 = dx1, step
        live = ~conv
        if live.all():
            x = xn
            continue
        idx, x, a, b, dx1, dx2, sa, tl = (z[live] for z in (idx, xn, a, b, dx1, dx2, sa, tl))
        Q = Q[:, live]
    return out


def refine(P, row, x, a, b, *, steps=1):
    """Newton steps with compensated evaluation on polished roots, kept inside their brackets.

    Float Horner limits a simple root to about ``cond * eps``; one step on the doubly accurate
    value brings a root of a moderately ill-conditioned row (a pair 1e-5 apart, say) to about
    ``cond * eps**2``, i.e. to the last bits, for the price of ~4 Horner evaluations.
    """
    Q = np.ascontiguousarray(P[row].T)
    for _ in range(steps):
        p, dp = comp_horner(Q, x)
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = x - p / dp
        x = np.where(np.isfinite(xn) & (xn >= a) & (xn <= b), xn, x)
    return x
