"""Closed-form roots for degrees 2..4 (the fast path POV-Ray uses without ``sturm``), with an accuracy check.

All n complex roots of each row come from the textbook formulas evaluated in complex128
(stable quadratic formula, Cardano for the cubic, Ferrari with the resolvent cubic for the
quartic), then get three Newton steps on the polynomial itself.  A row is *accepted* only if
every one of its n roots passes the check below; every other row goes back to the Sturm path,
so the closed form is a pure speed-up, never a loss of correctness on what it rejects:

- each root z has a small Newton correction and a small conditioning error:
  ``max(|p(z)/p'(z)|, 2 (n+1) eps sum_j |a_j| |z|^j / |p'(z)|) <= 1e-9 * max(1, |z|)`` (that
  "correction" is used below), which rejects multiple and nearly multiple roots (``p'`` small);
- the n roots are pairwise separated by more than 1e3 times their corrections (so they are n
  distinct roots and none is missing);
- a root is real when ``|Im z| <= 1e-12 * max(1, |z|)`` and clearly complex when
  ``|Im z| >= 1e-6 * max(1, |z|)`` and its correction is below 1e-3 of ``|Im z|``; a root in
  between (a near-real complex pair, i.e. nearly a double real root) rejects the row;
- a real root within 1e3 corrections (plus 4 ulps) of ``lo`` or ``hi`` rejects the row, because
  whether it lies inside is then not decided by these formulas.

Inputs are the prepared rows of :mod:`polyprims.roots` (variable scaled so that the interval
is within [-1, 1], coefficients normalised), which keeps the formulas in range.

References
----------
W. H. Press et al., *Numerical Recipes*, 3rd ed., 2007, sec. 5.6 (the stable quadratic formula, Cardano).
N. J. Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM, 2002, ch. 5 (the bound
``2 (n+1) eps sum |a_j| |z|^j`` on the rounding error of ``p(z)``).
"""

import numpy as np

from .horner import horner
from .sturm import refine

__all__ = ["closed_form_roots", "complex_roots_2_4"]

_EPS = np.finfo(np.float64).eps


def _csqrt(z):
    return np.sqrt(z.astype(np.complex128))


def _quadratic(a, b, c):
    """Both roots of a z^2 + b z + c (complex arrays), stable form."""
    sq = _csqrt(b * b - 4 * a * c)
    sgn = np.where((np.conj(b) * sq).real >= 0, 1.0, -1.0)
    q = -0.5 * (b + sgn * sq)
    qs = np.where(q == 0, 1.0, q)
    r1 = np.where(q == 0, 0.0, q / a)
    r2 = np.where(q == 0, 0.0, c / qs)
    return r1, r2


def _cubic(a, b, c, d):
    """Return the three roots of a z^3 + b z^2 + c z + d (complex arrays), Cardano."""
    d0 = b * b - 3 * a * c
    d1 = 2 * b**3 - 9 * a * b * c + 27 * a * a * d
    sq = _csqrt(d1 * d1 - 4 * d0**3)
    s1, s2 = d1 + sq, d1 - sq
    big = np.where(np.abs(s1) >= np.abs(s2), s1, s2)
    C = (0.5 * big) ** (1.0 / 3.0)
    Cs = np.where(C == 0, 1.0, C)
    xi = np.exp(2j * np.pi / 3)
    out = []
    for kk in range(3):
        ck = Cs * xi**kk
        out.append(np.where(C == 0, -b / (3 * a), -(b + ck + d0 / ck) / (3 * a)))
    return out


def _quartic(a, b, c, d, e):
    """Return the four roots of a quartic (complex arrays), Ferrari via the resolvent cubic."""
    b, c, d, e = b / a, c / a, d / a, e / a
    p = c - 3 * b * b / 8
    q = d - b * c / 2 + b**3 / 8
    r = e - b * d / 4 + b * b * c / 16 - 3 * b**4 / 256
    ms = _cubic(np.full_like(p, 8.0), 8 * p, 2 * p * p - 8 * r, -q * q)
    m = ms[0]
    for mk in ms[1:]:
        m = np.where(np.abs(mk) > np.abs(m), mk, m)
    s = _csqrt(2 * m)
    ss = np.where(s == 0, 1.0, s)
    one = np.ones_like(p, dtype=np.complex128)
    y1, y2 = _quadratic(one, -s, p / 2 + m + q / (2 * ss))
    y3, y4 = _quadratic(one, s, p / 2 + m - q / (2 * ss))
    # biquadratic (q = 0, m = 0): y^2 = (-p +- sqrt(p^2 - 4r)) / 2
    w1, w2 = _quadratic(one, p.astype(np.complex128), r.astype(np.complex128))
    z1, z2 = _csqrt(w1), _csqrt(w2)
    zero = s == 0
    ys = [np.where(zero, z1, y1), np.where(zero, -z1, y2), np.where(zero, z2, y3), np.where(zero, -z2, y4)]
    return [y - b / 4 for y in ys]


def complex_roots_2_4(P):
    """All complex roots of a batch of polynomials of one degree 2..4.

    Parameters
    ----------
    P : (K, d+1) float64, highest degree first, nonzero leading coefficient, d in {2, 3, 4}.

    Returns
    -------
    (K, d) complex128, unpolished formula values.
    """
    cols = [P[:, j].astype(np.complex128) for j in range(P.shape[1])]
    d = P.shape[1] - 1
    with np.errstate(all="ignore"):
        if d == 2:
            zs = _quadratic(*cols)
        elif d == 3:
            zs = _cubic(*cols)
        elif d == 4:
            zs = _quartic(*cols)
        else:
            raise ValueError(f"closed form is for degrees 2..4, got {d}")
    return np.stack(zs, axis=1)


def _newton(P, z, steps):
    d = P.shape[1] - 1
    c = P.T[:, :, None]  # (d+1, K, 1): coefficient k of every row, against the (K, d) roots
    corr = np.zeros(z.shape)
    for _ in range(steps):
        p, dp = horner(c, z, derivative=True)
        step = p / dp
        z = z - step
        corr = np.abs(step)
    # rounding-error bound of p at z over |p'(z)|: how far float64 can place a simple root
    err = 2 * (d + 1) * _EPS * horner(np.abs(c), np.abs(z)) / np.abs(dp)
    return z, corr, err


def closed_form_roots(prep, rows):
    """Closed-form roots of the given rows (degrees 2..4) with the accuracy check.

    Parameters
    ----------
    prep : polyprims.roots.Prepared
        The prepared rows (scaled coefficients, degrees, interval, variable scale exponents).
    rows : (K,) int
        Rows to try (degree 2..4).

    Returns
    -------
    ok : (K,) bool
        Rows accepted; the others must go to the Sturm path.
    root_rows, roots : (R,) arrays
        Row index and root of every real root in [lo, hi] of the accepted rows (original variable).
    """
    s, lo, hi, k, deg = prep.s, prep.lo, prep.hi, prep.k, prep.deg
    ok = np.zeros(rows.size, dtype=bool)
    out_r, out_x = [], []
    n1 = s.shape[1]
    for d in (2, 3, 4):
        sel = np.flatnonzero(deg[rows] == d)
        if sel.size == 0:
            continue
        rr = rows[sel]
        P = s[rr, n1 - 1 - d :]
        with np.errstate(all="ignore"):
            z = complex_roots_2_4(P)
            z, corr, err = _newton(P, z, 3)
            corr = np.maximum(corr, err)
            mag = np.maximum(1.0, np.abs(z))
            im = np.abs(z.imag)
            good = np.isfinite(z).all(axis=1) & (corr <= 1e-9 * mag).all(axis=1)
            real = im <= 1e-12 * mag
            cplx = (im >= 1e-6 * mag) & (corr <= 1e-3 * im)
            good &= (real | cplx).all(axis=1)
            for i in range(d):
                for j in range(i + 1, d):
                    good &= np.abs(z[:, i] - z[:, j]) > 1e3 * np.maximum(corr[:, i], corr[:, j]) + 8 * _EPS * mag[:, i]
            x = z.real
            a = np.ldexp(lo[rr], -k[rr])[:, None]
            b = np.ldexp(hi[rr], -k[rr])[:, None]
            margin = 1e3 * corr + 4 * _EPS * np.maximum(1.0, np.abs(x))
            near = real & ((np.abs(x - a) <= margin) | (np.abs(x - b) <= margin))
            good &= ~near.any(axis=1)
        ok[sel] = good
        inside = real & (x >= a) & (x <= b) & good[:, None]
        ri, ci = np.nonzero(inside)
        xi = x[ri, ci]
        # one Newton step on the compensated value: the last bits, as on the Sturm path
        xr = refine(P, ri, xi, xi - margin[ri, ci], xi + margin[ri, ci])
        xr = np.clip(xr, a[ri, 0], b[ri, 0])
        out_r.append(rr[ri])
        out_x.append(np.ldexp(xr, k[rr[ri]]))
    if not out_r:
        return ok, np.zeros(0, dtype=np.int64), np.zeros(0)
    return ok, np.concatenate(out_r), np.concatenate(out_x)
