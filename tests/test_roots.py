"""Tests of the batched real-root solver (polyprims.roots) against exact references.

The reference for every polynomial is its exact value *as given in float64*: mpmath at 100
digits (roots of the exact rational coefficients) plus exact ``Fraction`` evaluation for roots
that sit on an interval end.  Where a test wants an exact multiple root, the polynomial is
written with integer (or dyadic) coefficients so that float64 holds it exactly.
"""

from fractions import Fraction

import mpmath
from mpmath.libmp.libhyper import NoConvergence
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from polyprims import roots as R
from polyprims.exact_roots import exact_real_roots

EPS = np.finfo(np.float64).eps
DPS = 100


def _exact_value(coeffs, x):
    x = Fraction(float(x))
    v = Fraction(0)
    for c in coeffs:
        v = v * x + Fraction(float(c))
    return v


def _prem(a, b):
    """Remainder of Fraction polynomials (highest first)."""
    a = list(a)
    while len(a) >= len(b):
        q = a[0] / b[0]
        for i in range(len(b)):
            a[i] -= q * b[i]
        a.pop(0)
    while a and a[0] == 0:
        a.pop(0)
    return a


def _pdiv(a, b):
    a, q = list(a), []
    while len(a) >= len(b):
        f = a[0] / b[0]
        q.append(f)
        for i in range(len(b)):
            a[i] -= f * b[i]
        a.pop(0)
    assert all(x == 0 for x in a)
    return q


def _gcd(a, b):
    while b:
        a, b = b, _prem(a, b)
    return [x / a[0] for x in a]


def _squarefree_factors(p):
    """Yun's algorithm over the rationals: [(f_i, i)] with p = c * prod f_i^i, f_i square-free."""
    n = len(p) - 1
    dp = [c * (n - i) for i, c in enumerate(p[:-1])]
    a = _gcd(p, dp)
    b = _pdiv(p, a)
    c = _pdiv(dp, a)
    out, i = [], 1
    while len(b) > 1:
        nb = len(b) - 1
        db = [x * (nb - j) for j, x in enumerate(b[:-1])]
        d = [x - y for x, y in zip(c, [0] * (len(c) - len(db)) + db, strict=True)] if len(c) >= len(db) else None
        d = _trim(d)
        a = _gcd(b, d) if d else b
        if len(a) > 1:
            out.append((a, i))
        b = _pdiv(b, a)
        c = _pdiv(d, a) if d else [Fraction(0)]
        i += 1
    return out


def _trim(a):
    a = list(a)
    while a and a[0] == 0:
        a.pop(0)
    return a


def reference(coeffs, lo, hi):
    """Distinct real roots of the exact float64 polynomial in [lo, hi], with multiplicities.

    mpmath at 100 digits on the exact rational coefficients; where that does not converge to
    1e-60 (multiple roots), an exact square-free factorisation over the rationals first (Yun,
    ``Fraction``) and mpmath on every square-free factor.  Returns a list of (root as mpf, multiplicity); None for
    the zero polynomial.
    """
    cs = _trim([Fraction(float(c)) for c in coeffs])
    if not cs:
        return None
    if len(cs) == 1:
        return []
    found = []
    with mpmath.workdps(DPS):
        factors = None
        try:  # square-free inputs converge directly; multiple roots do not (or with a large error): Yun
            fm = [mpmath.mpf(x.numerator) / x.denominator for x in cs[::-1]]
            zs, err = mpmath.polyroots(fm, maxsteps=80, extraprec=4 * DPS, asc=True, error=True)
            zl = zs if isinstance(zs, list) else [zs]
            close = any(abs(u - v) < mpmath.mpf(10) ** -40 for i, u in enumerate(zl) for v in zl[i + 1 :])
            if err < mpmath.mpf(10) ** -60 and not close:  # a multiple root can converge too, as a pair
                factors = [(None, 1)]
        except NoConvergence:
            pass
        for f, m in factors or _squarefree_factors(cs):
            if f is None:
                pass
            elif len(f) == 2:
                r = -f[1] / f[0]
                zs = [mpmath.mpf(r.numerator) / r.denominator]
            else:
                fm = [mpmath.mpf(x.numerator) / x.denominator for x in f[::-1]]
                try:
                    zs = mpmath.polyroots(fm, maxsteps=400, extraprec=4 * DPS, asc=True)
                except NoConvergence:  # roots of wildly different sizes (a leading 1e-300)
                    zs = mpmath.polyroots(fm, maxsteps=400, extraprec=40 * DPS, asc=True)
            for z in zs:
                z = mpmath.mpc(z)
                if abs(z.imag) > mpmath.mpf(10) ** -60 * max(1, abs(z)):
                    continue
                x = z.real
                for end in (lo, hi):
                    if abs(x - end) <= mpmath.mpf(10) ** -60 * max(1, abs(end)) and _exact_value(cs, end) == 0:
                        x = mpmath.mpf(end)
                if lo <= x <= hi:
                    found.append((x, m))
        return sorted(found)


def bound(coeffs, x):
    """Accuracy we promise for a root x: 1e-12 relative, or the conditioning bound where larger."""
    with mpmath.workdps(30):
        cs = [mpmath.mpf(float(c)) for c in coeffs]
        n = len(cs) - 1
        s = sum(abs(c) * abs(x) ** (n - i) for i, c in enumerate(cs))
        dp = mpmath.polyval([c * (n - i) for i, c in enumerate(cs[:-1])][::-1], x, asc=True) if n else 0
        cond = float(s / abs(dp)) if dp != 0 else np.inf
    return max(1e-12 * max(abs(float(x)), 1e-300), 64 * EPS * cond)


def pad(rows):
    """Stack coefficient rows of different degrees (leading zeros)."""
    rows = [np.atleast_1d(np.asarray(r, dtype=np.float64)) for r in rows]
    n = max(len(r) for r in rows)
    return np.array([np.concatenate([np.zeros(n - len(r)), r]) for r in rows])


def check_rows(coeffs, lo, hi, *, method="sturm", expect_mult=False):
    coeffs = pad(coeffs) if isinstance(coeffs, list) else np.atleast_2d(np.asarray(coeffs, dtype=np.float64))
    lo_a = np.broadcast_to(lo, coeffs.shape[:1])
    hi_a = np.broadcast_to(hi, coeffs.shape[:1])
    roots, offsets, mult = R.real_roots(coeffs, lo, hi, method=method, return_multiplicity=True)
    count = R.count_roots(coeffs, lo, hi)
    assert offsets.shape == (len(coeffs) + 1,)
    for m, c in enumerate(coeffs):
        ref = reference(c, float(lo_a[m]), float(hi_a[m]))
        got = roots[offsets[m] : offsets[m + 1]]
        if ref is None:
            assert count[m] == -1 and got.size == 0
            continue
        assert count[m] == len(ref), (m, count[m], ref)
        assert got.size == len(ref), (m, got, ref)
        assert np.all(np.diff(got) > 0)
        assert np.all((got >= lo_a[m]) & (got <= hi_a[m]))
        for x, (r, k) in zip(got, ref, strict=True):
            assert abs(x - float(r)) <= bound(c, r) if k == 1 else abs(x - float(r)) <= 2 * EPS * abs(float(r)), (x, r)
        if expect_mult:
            assert list(mult[offsets[m] : offsets[m + 1]]) == [k for _, k in ref]
    return roots, offsets, mult


def poly(*rs):
    return np.poly(np.array(rs, dtype=np.float64))


# --- the hard cases of the issue -------------------------------------------------------------------


def test_clusters_1e3_rounded_and_exact():
    check_rows([poly(0.5, 0.501, 0.502, 0.503)], 0, 1)
    exact = np.polymul(np.polymul([1000, -500], [1000, -501]), np.polymul([1000, -502], [1000, -503]))
    r, o, _ = check_rows([exact], 0, 1)
    np.testing.assert_allclose(r, [0.5, 0.501, 0.502, 0.503], rtol=1e-15)


def test_cluster_1e6():
    check_rows([poly(0.5, 0.5 + 1e-6, 0.5 + 2e-6), poly(0.5, 0.5 + 1e-6)], 0, 1)
    exact = np.polymul([1e6, -500000.0], [1e6, -500001.0])
    r, o, _ = check_rows([exact], 0, 1)
    np.testing.assert_allclose(r, [0.5, 0.500001], rtol=1e-15)


def test_degree7_roots_01_to_07():
    r, o, _ = check_rows([poly(0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)], 0, 1)
    np.testing.assert_allclose(r, np.arange(1, 8) / 10, rtol=1e-12)


def test_triple_root_dyadic():
    c = np.polymul(np.polymul([1, -0.5], [1, -0.5]), np.polymul([1, -0.5], [1, 1]))
    r, o, m = check_rows([c], -2, 2, expect_mult=True)
    assert list(r) == [-1.0, 0.5] and list(m) == [1, 3]


def test_double_root_integer_form():
    # (t - 0.3)^2 (t - 0.7)(t + 0.1) times 10^4: integer coefficients, so the double root is exact
    c = np.polymul(np.polymul([10, -3], [10, -3]), np.polymul([10, -7], [10, 1])).astype(np.float64)
    r, o, m = check_rows([c], -1, 1, expect_mult=True)
    np.testing.assert_allclose(r, [-0.1, 0.3, 0.7], rtol=1e-15)
    assert list(m) == [1, 2, 1]
    assert R.count_roots(c, 0, 1)[0] == 2


def test_double_root_rounded_is_exact_for_the_input():
    # rounded coefficients split the double root into two close roots or none; the answer must be the exact one
    check_rows([poly(0.3, 0.3, 0.7, -0.1), poly(0.5, 0.5, 0.5, -1)], -1, 1)


def test_roots_at_interval_ends():
    c = [poly(0, 0.5, 1), poly(0.25, 0.75, 3), poly(0.5, 1, 2)]
    r, o, _ = check_rows(c, [0.0, 0.25, 0.5], [1.0, 0.75, 1.0])
    assert list(r) == [0.0, 0.5, 1.0, 0.25, 0.75, 0.5, 1.0]
    # just outside: the end is not a root
    r, o, _ = check_rows([poly(0.25, 0.75)], np.nextafter(0.25, 1), np.nextafter(0.75, 0))
    assert r.size == 0
    # degenerate interval lo == hi
    assert list(R.count_roots([poly(0.5, 2), poly(0.5, 2)], [0.5, 0.4], [0.5, 0.4])) == [1, 0]


def test_vanishing_leading_coefficient():
    rows = [[0, 0, 1, -1.5, 0.5], [1e-300, 1, -1.5, 0.5], [0, 1e-300, 1, -1.5, 0.5], [0, 0, 0, 2, -1]]
    r, o, _ = check_rows(rows, 0, 1)
    assert list(r) == [0.5, 1.0, 0.5, 1.0, 0.5, 1.0, 0.5]


@pytest.mark.parametrize("scale", [1e-150, 1e150, 2.0**-500, 2.0**500])
def test_coefficient_scales(scale):
    base = pad([poly(0.2, 0.5, 0.9), poly(0.1, 0.7, 1.5, -0.3), [1, 0, 1]])
    check_rows(base * scale, 0, 1)
    r0, o0 = R.real_roots(base, 0, 1)
    r1, o1 = R.real_roots(base * scale, 0, 1)
    if np.log2(scale) == round(np.log2(scale)):
        assert np.array_equal(r0, r1) and np.array_equal(o0, o1)  # power-of-two scaling is exact


def test_zero_polynomial():
    rows = [[0, 0, 0], [1, -1, 0], [0, 0, 0]]
    assert list(R.count_roots(rows, 0, 1)) == [-1, 2, -1]
    r, o = R.real_roots(rows, 0, 1)
    assert list(o) == [0, 0, 2, 2] and list(r) == [0.0, 1.0]
    assert list(R.first_root(rows, 0.25, 1)) == [0.25, 1.0, 0.25]
    assert np.isnan(R.first_root([[1, 0, 1]], 0, 1)[0])


def test_degree35_well_separated():
    rs = 1.5 * np.cos(np.pi * (2 * np.arange(35) + 1) / 70)
    c = np.poly(rs)
    r, o, _ = check_rows([c], -1, 1)  # against the exact roots of the rounded coefficients
    # rounding the monomial coefficients alone moves these roots by up to ~2e-5 (Wilkinson)
    np.testing.assert_allclose(r, np.sort(rs[np.abs(rs) <= 1]), rtol=1e-4)
    # coefficients exact: a product of (t - k/8) for dyadic roots far apart, exact up to degree 12 here
    ks = np.arange(-6, 6) / 8 + 1 / 16
    cd = np.poly(ks)
    r, o, _ = check_rows([cd], -1, 1)
    np.testing.assert_allclose(r, ks, rtol=1e-14)


def test_large_and_shifted_intervals():
    c = poly(1e5, 1e5 + 1, -3e7)
    check_rows([c], -1e8, 1e8)
    check_rows([c], 1e5, 2e5)
    check_rows([poly(1e-9, 3e-9, 0.5)], 0, 1e-8)


# --- batches, methods, options ---------------------------------------------------------------------


def random_batch(rng, n, m, *, real_fraction=0.5):
    out = rng.standard_normal((m, n + 1))
    k = int(m * real_fraction)
    if k == 0:
        return out
    rs = rng.uniform(-0.2, 1.2, (k, n))
    rs[: k // 2, 1] = rs[: k // 2, 0] + 10.0 ** rng.uniform(-9, -2, k // 2)
    out[:k] = np.array([np.poly(r) for r in rs])
    return out


@pytest.mark.parametrize("n, real_fraction", [(2, 0.5), (3, 0.5), (4, 0.5), (7, 0.5), (10, 0.5), (20, 0.0), (35, 0.0)])
def test_random_batches_match_exact_counts(n, real_fraction):
    # clustered real roots (pairs down to 1e-9 apart) for the mesher's degrees; N(0, 1) coefficients up to 35
    rng = np.random.default_rng(100 + n)
    m_rows = 600 if n <= 10 else 200
    c = random_batch(rng, n, m_rows, real_fraction=real_fraction)
    count = R.count_roots(c, 0, 1)
    roots, offsets = R.real_roots(c, 0, 1)
    exact = [exact_real_roots(row, 0.0, 1.0) for row in c]
    assert np.array_equal(count, [e[0] for e in exact])
    assert np.array_equal(np.diff(offsets), [len(e[1]) for e in exact])
    # accuracy against mpmath on a sample
    for m in range(0, m_rows, 40 if n <= 10 else 100):
        ref = reference(c[m], 0.0, 1.0)
        got = roots[offsets[m] : offsets[m + 1]]
        assert got.size == len(ref)
        for x, (r, _k) in zip(got, ref, strict=True):
            assert abs(x - float(r)) <= bound(c[m], r)


@pytest.mark.parametrize("n, seed, rows", [(12, 19, 500), (16, 23, 260)])
def test_counts_of_close_pairs_at_high_degree_are_exact(n, seed, rows):
    # every root real and in places 1e-9 apart: batches where the chain's two end evaluations alone
    # miscounted rows (3, 179, 461, 490 of the first; 120, 179, 239, 251 of the second)
    c = random_batch(np.random.default_rng(seed), n, 1500, real_fraction=1.0)[:rows]
    np.testing.assert_array_equal(R.count_roots(c, 0, 1), R.count_roots(c, 0, 1, method="exact"))


@pytest.mark.parametrize("n", [2, 3, 4])
def test_closed_form_matches_sturm(n):
    rng = np.random.default_rng(7 + n)
    c = random_batch(rng, n, 2000)
    r0, o0 = R.real_roots(c, 0, 1)
    r1, o1 = R.real_roots(c, 0, 1, method="closed")
    assert np.array_equal(o0, o1)
    assert np.all(np.abs(r0 - r1) <= 1e-9 * np.maximum(1, np.abs(r0)))
    for m in range(0, 2000, 100):
        ref = reference(c[m], 0.0, 1.0)
        for x, (r, _k) in zip(r1[o1[m] : o1[m + 1]], ref, strict=False):
            assert abs(x - float(r)) <= bound(c[m], r)


def test_closed_form_rejects_ill_conditioned_rows():
    from polyprims.closed_form import closed_form_roots

    rows = np.array(
        [
            poly(0.5, 0.5, 0.5, -1),
            poly(0.3, 0.3 + 1e-9, 0.7, 0.9),
            poly(0.5, 0.501, 0.502, 0.503),
            [0, 1, -1.5, 0.5, 0],
            poly(0.2, 0.6, 0.9, 3),
            [1, -2, 1 + 1e-14, 0, 0],
        ]
    )
    ok, _, _ = closed_form_roots(R._prepare(rows, 0, 1), np.arange(len(rows)))
    assert list(ok) == [False, False, False, False, True, False]
    check_rows(rows, 0, 1, method="closed")


def test_methods_agree_and_exact_method():
    rng = np.random.default_rng(3)
    c = random_batch(rng, 5, 200)
    a = R.real_roots(c, -1, 1, return_multiplicity=True)
    b = R.real_roots(c, -1, 1, method="exact", return_multiplicity=True)
    assert np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2])
    assert np.all(np.abs(a[0] - b[0]) <= 1e-8)


def test_batch_equals_rows_and_per_row_intervals():
    rng = np.random.default_rng(5)
    c = random_batch(rng, 4, 50)
    lo = rng.uniform(-1, 0.5, 50)
    hi = lo + rng.uniform(0, 1, 50)
    r, o = R.real_roots(c, lo, hi)
    for m in range(50):
        rm, om = R.real_roots(c[m], lo[m], hi[m])
        assert np.array_equal(rm, r[o[m] : o[m + 1]])
    assert np.array_equal(R.count_roots(c, lo, hi), np.diff(o))


def test_mixed_degrees_in_one_batch():
    rows = np.zeros((6, 8))
    rows[0, -3:] = [1, -1.5, 0.5]
    rows[1, -2:] = [2, -1]
    rows[2, -1:] = [3]
    rows[3] = poly(0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
    rows[4, -4:] = poly(0.25, 0.5, 0.75)
    check_rows(rows, 0, 1)


def test_tol_option():
    c = poly(1 / 3, 0.6, 0.9)
    r, o = R.real_roots(c, 0, 1, tol=1e-4)
    assert np.all(np.abs(r - [1 / 3, 0.6, 0.9]) <= 1e-4)


def test_bad_input_messages():
    with pytest.raises(ValueError, match="lo must be <= hi"):
        R.real_roots([[1, 0, -1]], 1, 0)
    with pytest.raises(ValueError, match="finite"):
        R.count_roots([[1, np.nan, -1]], 0, 1)
    with pytest.raises(ValueError, match="shape"):
        R.count_roots(np.zeros((2, 2, 2)), 0, 1)
    with pytest.raises(ValueError, match="method"):
        R.real_roots([[1, 0, -1]], 0, 1, method="eig")
    with pytest.raises(ValueError, match="tol"):
        R.real_roots([[1, 0, -1]], 0, 1, tol=-1)


# --- property tests --------------------------------------------------------------------------------


def _separated(rs, gap):
    s = np.sort(rs)
    return np.all(np.diff(s) > gap)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-1, 1, allow_nan=False).map(lambda x: round(x, 6)), min_size=1, max_size=8),
    st.floats(0.5, 4.0),
    st.sampled_from(["sturm", "closed"]),
)
def test_property_roots_come_back(rs, scale, method):
    rs = np.array(rs)
    if not _separated(rs, 1e-3) or np.any(np.abs(np.abs(rs) - 1.5) < 1e-3):
        return
    c = np.poly(rs) * scale
    r, o, _ = check_rows([c], -1.5, 1.5, method=method)
    assert r.size == rs.size
    np.testing.assert_allclose(r, np.sort(rs), atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(-64, 64), min_size=1, max_size=7), st.lists(st.integers(1, 3), min_size=7, max_size=7))
def test_property_exact_multiplicities(ks, ms):
    # dyadic roots k/64 with multiplicities, kept only where float64 holds the coefficients exactly
    ks = sorted(set(ks))[:4]
    ms = ms[: len(ks)]
    c = np.array([1.0])
    exact = [Fraction(1)]
    for k, m in zip(ks, ms, strict=True):
        for _ in range(m):
            c = np.polymul(c, [1.0, -k / 64])
            exact = [a - Fraction(k, 64) * b for a, b in zip(exact + [Fraction(0)], [Fraction(0)] + exact, strict=True)]
    assume(all(Fraction(float(x)) == e for x, e in zip(c, exact, strict=True)))
    r, o, mult = R.real_roots(c, -1, 1, return_multiplicity=True)
    assert list(mult) == ms
    for x, k, m in zip(r, ks, ms, strict=True):
        if m > 1:
            assert x == k / 64  # exact path: correctly rounded, and k/64 is a float
        else:
            assert abs(x - k / 64) <= bound(c, mpmath.mpf(k) / 64)
    assert R.count_roots(c, -1, 1)[0] == len(ks)


def test_count_roots_exact_method_matches():
    rng = np.random.default_rng(9)
    c = random_batch(rng, 6, 300)
    c[5] = 0
    assert np.array_equal(R.count_roots(c, -1, 1), R.count_roots(c, -1, 1, method="exact"))
    with pytest.raises(ValueError, match="method"):
        R.count_roots(c, 0, 1, method="closed")


# --- the certified Bernstein tier and regressions ------------------------------------------------


def test_bernstein_error_bound_is_rigorous():
    from polyprims.bernstein import bernstein_coefficients

    rng = np.random.default_rng(11)
    for d in (2, 4, 7):
        P = rng.standard_normal((40, d + 1))
        a = rng.uniform(-1, 0.5, 40)
        b = a + rng.uniform(0, 0.5, 40)
        B, err = bernstein_coefficients(P, a, b)
        for m in range(40):
            h = Fraction(float(np.nextafter(b[m] - a[m], np.inf)))
            # exact Bernstein coefficients of p(a + h u) via the exact Taylor coefficients
            cs = [Fraction(float(x)) for x in P[m]]
            q = []
            for j in range(d + 1):  # q_j = p^(j)(a) / j! * h^j
                dj = cs
                for _ in range(j):
                    n = len(dj) - 1
                    dj = [c * (n - i) for i, c in enumerate(dj[:-1])]
                fact = 1
                for t in range(2, j + 1):
                    fact *= t
                q.append(_exact_value(dj, a[m]) / fact * h**j if dj else Fraction(0))
            from math import comb

            for i in range(d + 1):
                exact = sum(Fraction(comb(i, j), comb(d, j)) * q[j] for j in range(i + 1))
                assert abs(Fraction(float(B[m, i])) - exact) <= Fraction(float(err[m, i]))


def test_bernstein_isolation_certifies_or_gives_up():
    from polyprims import bernstein

    rows = pad([poly(0.2, 0.5, 0.9), poly(0.5, 0.5, 0.9), [1, 0, 1], poly(0.25, 0.75)])
    (br, ba, bb, pa, pb), resolved = bernstein.isolate(rows, np.array([0.0, 0, 0, 0.25]), np.ones(4))
    assert list(resolved) == [True, False, True, False]  # a double root, a root on the end: undecided
    assert list(br) == [0, 0, 0]
    assert np.all(((pa > 0) != (pb > 0)) & (ba < bb))
    assert np.all((ba <= [0.2, 0.5, 0.9]) & (bb >= [0.2, 0.5, 0.9]))


def test_triple_cluster_regression():
    # a float Sturm chain whose local residuals look fine (~2e-8) but whose count was wrong
    rs = [0.63805053, 0.81068677, 0.87438488, 0.87610931, 0.87610934, 0.87611049, 0.90622294]
    check_rows(
        [poly(*rs), poly(0.64549746, 0.6454975, 0.7316046, 0.97463842, 0.99940669, 1.01069026, 1.05099445)], 0, 1
    )


def test_grid_lines_through_hard_surfaces_match_exact():
    # what the mesher asks: lines along x through a box, t in [0, 1]; counts exact, roots to a few ulps
    from polyprims.polynomial import Polynomial

    r2 = {(2, 0, 0): 1.0, (0, 2, 0): 1.0, (0, 0, 2): 1.0}
    q = Polynomial.from_terms({**r2, (0, 0, 0): 1 - 0.09})
    torus = q * q - Polynomial.from_terms({(2, 0, 0): 4.0, (0, 0, 2): 4.0})
    cayley = Polynomial.from_terms({**r2, (1, 1, 1): -2.0, (0, 0, 0): -1.0})
    steiner = Polynomial.from_terms({(2, 2, 0): 1.0, (0, 2, 2): 1.0, (2, 0, 2): 1.0, (1, 1, 1): -1.0})
    rng = np.random.default_rng(21)
    for f in (torus, cayley, steiner):
        o = rng.uniform(-1.5, 1.5, (400, 3))
        o[:, 0] = -1.5
        o[:50, 1:] = np.round(o[:50, 1:] * 8) / 8  # grid-like nodes, some on the surfaces' special lines
        d = np.zeros((400, 3))
        d[:, 0] = 3.0
        c = f.restrict(o, d)
        count = R.count_roots(c, 0, 1)
        roots, offsets, mult = R.real_roots(c, 0, 1, return_multiplicity=True)
        for m in range(400):
            n, xs, ms = exact_real_roots(c[m], 0.0, 1.0)
            assert count[m] == n
            got = roots[offsets[m] : offsets[m + 1]]
            assert got.size == len(xs) and list(mult[offsets[m] : offsets[m + 1]]) == ms
            assert np.all(np.abs(got - xs) <= 8 * EPS * np.maximum(1.0, np.abs(got)))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.integers(-3, 3), min_size=2, max_size=9), st.sampled_from([(0.0, 1.0), (-1.0, 1.0), (0.5, 2.0)]))
def test_property_small_integer_polynomials(cs, interval):
    # small integer coefficients: full of degenerate cases (roots at 0, +-1, 1/2, multiple roots, zero polynomial)
    lo, hi = interval
    c = np.array(cs, dtype=np.float64)
    count = R.count_roots(c, lo, hi)[0]
    roots, offsets, mult = R.real_roots(c, lo, hi, return_multiplicity=True)
    if not c.any():
        assert count == -1 and roots.size == 0
        return
    ref = reference(c, lo, hi)  # mpmath + exact square-free factorisation, independent of flint
    assert count == len(ref) and list(mult) == [m for _, m in ref]
    xs = np.array([float(x) for x, _ in ref])
    assert np.all(np.abs(roots - xs) <= 8 * EPS * np.maximum(1.0, np.abs(roots)))


def test_small_integer_batch_against_mpmath():
    # sparse small-integer rows: zero coefficients, roots at 0 / +-1 / ends, multiple roots, zero rows
    rng = np.random.default_rng(77)
    c = rng.integers(-3, 4, (60, 9)).astype(np.float64)
    c[rng.random(c.shape) < 0.3] = 0
    c[0] = [3, -3, -1, -3, -1, 0, 0, -2, -1]  # regression: p'' = 0 at the first Newton point fooled a stop rule
    for lo, hi in ((0.0, 1.0), (-1.0, 1.0), (0.5, 2.0)):
        refs = [reference(row, lo, hi) for row in c]
        for method in ("sturm", "closed"):
            roots, offsets, mult = R.real_roots(c, lo, hi, method=method, return_multiplicity=True)
            count = R.count_roots(c, lo, hi)
            for m in range(len(c)):
                ref = refs[m]
                if ref is None:
                    assert count[m] == -1 and offsets[m] == offsets[m + 1]
                    continue
                xs = np.array([float(x) for x, _ in ref])
                got = roots[offsets[m] : offsets[m + 1]]
                assert count[m] == len(ref) and got.size == len(ref), (m, c[m], got, ref)
                assert list(mult[offsets[m] : offsets[m + 1]]) == [k for _, k in ref]
                assert np.all(np.abs(got - xs) <= 8 * EPS * np.maximum(1.0, np.abs(xs)))
