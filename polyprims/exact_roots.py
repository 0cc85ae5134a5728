"""Exact real-root isolation for the rows float64 cannot decide (python-flint).

The float64 Sturm path in :mod:`polyprims.sturm` flags a row when its chain is numerically
degenerate (multiple or tightly clustered roots), when the sign of ``p`` at an interval end is
below the rounding-error bound, or when bisection cannot separate roots; the certified Bernstein
tier (:mod:`polyprims.bernstein`) then settles most of them.  Only what is left comes here.

Why python-flint: every float64 coefficient is a dyadic rational, so scaling a row by a power of
two gives an *integer* polynomial that is exactly the input.  FLINT then does everything exactly
or with certified balls: ``fmpz_poly.factor_squarefree`` (exact, gives the multiplicities) and
``fmpz_poly.complex_roots`` (Arb ball arithmetic, certified isolation; real roots are returned
with an imaginary part that is exactly zero).  Whether a root lies in ``[lo, hi]`` is decided by
an exact rational evaluation at the ends and by refining the balls until they exclude the ends.
python-flint has wheels for every platform Blender runs on.  Pure-Python ``fractions`` Sturm
sequences would also be exact, but coefficient growth makes them milliseconds to seconds per row
at degree 20..35, while FLINT takes tens of microseconds.

The answer is exact for the polynomial *as given in float64*: a double root whose coefficients
were rounded (say (t - 0.3)^2 ...) generally becomes two real roots about 1e-8 apart, or none.

References
----------
The FLINT team, *FLINT: Fast Library for Number Theory* (``fmpz_poly`` square-free factorisation);
F. Johansson, "Arb: efficient arbitrary-precision midpoint-radius interval arithmetic", IEEE Trans.
Comput. 66 (2017) (the certified complex root isolation).
"""

import flint

__all__ = ["exact_real_roots"]


def _to_fmpz_poly(coeffs):
    """Integer polynomial equal to the float row times a power of two (lowest degree first for FLINT)."""
    ratios = [float(c).as_integer_ratio() for c in coeffs[::-1]]
    den = max(d for _, d in ratios)
    return flint.fmpz_poly([n * (den // d) for n, d in ratios])


def _isolate_factor(f, lo_q, hi_q, lo, hi):
    """Distinct real roots of the square-free integer polynomial ``f`` in [lo, hi], as floats."""
    at_lo = f(lo_q) == 0
    at_hi = f(hi_q) == 0
    old = flint.ctx.prec
    try:
        # a cheap low-precision isolation first: often no real root is anywhere near [lo, hi]
        flint.ctx.prec = 24
        balls = [r.real for r, _ in f.complex_roots() if r.imag.is_zero()]
        if not (at_lo or at_hi) and all(x < lo_q or x > hi_q for x in balls):
            return []
        prec = 64
        while True:
            flint.ctx.prec = prec
            balls = [r.real for r, _ in f.complex_roots() if r.imag.is_zero()]
            out = []
            ok = True
            for x in balls:
                if not (x > lo_q or x < lo_q):
                    if at_lo:
                        out.append(lo)
                        continue
                    ok = False
                    break
                if not (x > hi_q or x < hi_q):
                    if at_hi:
                        out.append(hi)
                        continue
                    ok = False
                    break
                if x > lo_q and x < hi_q:
                    mid = float(x.mid())
                    if float(x.rad()) > 2.0**-60 * abs(mid):
                        ok = False
                        break
                    out.append(min(max(mid, lo), hi))
            if ok:
                return out
            prec *= 2
            if prec > 1 << 16:
                raise RuntimeError("exact root isolation did not converge")  # pragma: no cover
    finally:
        flint.ctx.prec = old


def exact_real_roots(coeffs, lo, hi):
    """Exact distinct real roots of one polynomial in [lo, hi].

    Parameters
    ----------
    coeffs : sequence of float, length n+1
        Coefficients, highest degree first; the leading one must be nonzero (not all zero).
    lo, hi : float
        Interval ends, ``lo <= hi``.

    Returns
    -------
    count : int
        Number of distinct real roots in [lo, hi] of the exact polynomial.
    roots : list of float
        Those roots rounded to float64, ascending; roots that round to the same float64 are merged.
    mults : list of int
        Their multiplicities (summed where merged).
    """
    p = _to_fmpz_poly(coeffs)
    lo_q = flint.fmpq(*float(lo).as_integer_ratio())
    hi_q = flint.fmpq(*float(hi).as_integer_ratio())
    found = []
    if p.degree() >= 1:
        for f, m in p.factor_squarefree()[1]:
            found.extend((x, int(m)) for x in _isolate_factor(f, lo_q, hi_q, float(lo), float(hi)))
    found.sort()
    roots, mults = [], []
    for x, m in found:
        if roots and roots[-1] == x:
            mults[-1] += m
        else:
            roots.append(x)
            mults.append(m)
    return len(found), roots, mults
