"""Square-free parts of polynomials with repeated factors: exact, in the decimals written, or within rounding.

A squared factor has no sign change, so the mesher meshes the *square-free part* instead (the product of
the distinct factors). :func:`square_free_part` finds it three ways, cheapest first:

1. *Exact.* The float64 coefficients are exact rationals; python-flint factors them square-free.
2. *Decimal.* The shortest decimal of each coefficient (``repr``) is what a POV file carried:
   ``(x²+y²+z²−0.7)²`` typed as a ``quartic`` with −1.4 and 0.49 is an exact square of rationals,
   though the binary values of 1.4 and 0.49 are not.
3. *Numerical.* A square multiplied out in float64 (the square of a torus R = 1.2, r = 0.4) is no
   exact square of anything. On a few generic lines the restriction's roots show repeated factors as
   clusters (a root of multiplicity m perturbed by rounding ``u`` spreads to about ``u^(1/m)``); their
   sizes give the degrees of the factors of each multiplicity. The square-free part ``u1`` is then the
   cofactor of an approximate GCD of ``f`` and its gradient (the null vector of the linear map
   ``(u, w) -> f w_a - (df/da) u``), Yun's recursion gives the factors ``a_k`` of each multiplicity
   ``k``, and Gauss-Newton refines ``f ≈ c * prod a_k^k``.

Every answer is *checked*: ``r = f - c * prod a_k^k``, evaluated in float64 from the factors found, must
satisfy, for every coefficient,

    |r_i| <= 2 * N * u * M_i,   M_i = (|c| * prod |a_k|^k)_i,   u = 2^-53,

where ``|a|`` is ``a`` with its coefficients' absolute values and ``N = (sum_k k) * T`` with ``T`` the
largest number of terms of a factor. ``N * u * M_i`` is the standard forward-error bound (``gamma_N``)
for forming that coefficient of the product in floating point by any order of multiplications and
additions: whoever multiplied the factors out in float64 can have made an error that large, and no larger;
the factor 2 covers the evaluation of ``r`` itself. A polynomial merely close to a square (a thin shell
``g² − ε`` with ``ε`` above that bound) fails the check and keeps its own, thin solid.
"""

from fractions import Fraction
from functools import cache

import numpy as np

from ..polynomial import Polynomial
from .stats import Message

__all__ = ["square_free_part", "square_free_stage"]

_U = 2.0**-53
_CLUSTER = 1e-3  # roots closer than this fraction of the root scale form one cluster
_NOISE = 1e-11  # coefficients of an estimated factor below this fraction of its largest are noise
_MAX_COLUMNS = 1500  # size limit of the numerical path's linear systems (unknown coefficients)


# ---------------------------------------------------------------------------------------------- entry
def square_free_part(polynomial):
    """Find the polynomial to mesh when ``polynomial`` has repeated factors, exactly or within rounding.

    Parameters
    ----------
    polynomial : Polynomial

    Returns
    -------
    part : Polynomial or None
        ``sign(c) * prod g_i`` over the distinct factors ``g_i`` of ``f = c * prod g_i^m_i`` (each ``g_i``
        with a positive lex-leading coefficient, x before y before z), scaled by a power of two to
        coefficients of about 1; None when ``f`` has no repeated factor (within rounding).
    how : str or None
        ``'exact'``, ``'decimal'`` or ``'rounding'`` (which way found it), or a sentence saying why the
        question could not be decided (then ``part`` is None).
    multiplicities : list of int
        The multiplicities above 1 that were found.

    Examples
    --------
    >>> from polyprims.polynomial import Polynomial
    >>> f = Polynomial.from_terms({(2, 0, 0): 1, (1, 0, 0): -1.4, (0, 0, 0): 0.49})  # (x - 0.7)²
    >>> part, how, mults = square_free_part(f)
    >>> how, mults, part.degree
    ('decimal', [2], 1)
    """
    terms = polynomial.terms()
    if len(terms) < 2 or polynomial.degree < 2:
        return None, None, []
    found, how = _exact(terms, exact=True), "exact"
    if found is None:
        lines = _line_clusters(polynomial)
        if lines is None:
            return None, None, []  # some generic line has only simple roots: no repeated factor
        if any(Fraction(repr(c)) != Fraction(c) for c in terms.values()):
            found, how = _exact(terms, exact=False), "decimal"
            if found is not None and not _check(polynomial, *found):
                found = None  # the decimals factor, but the floats are not within rounding of them
        if found is None:
            found, how = _numerical(polynomial, max(lines, key=len)), "rounding"
            if isinstance(found, str):
                return None, found, []
    if found is None:
        return None, None, []
    factors, sign = found
    part = Polynomial.from_terms({(0, 0, 0): sign}, order=1)
    for a, _ in factors:
        part = part * a
    part = Polynomial(part.coeffs, max(part.degree, 1))
    big = np.abs(part.coeffs).max()
    part = Polynomial(np.ldexp(part.coeffs, -int(np.frexp(big)[1])), part.order)
    return part, how, sorted({m for _, m in factors if m > 1})


def square_free_stage(polynomial):
    """Return the polynomial the mesher meshes, and what it should tell the user.

    Parameters
    ----------
    polynomial : Polynomial
        The object-space polynomial of a leaf.

    Returns
    -------
    polynomial : Polynomial
        ``polynomial`` itself, or its square-free part (:func:`square_free_part`).
    found : Message or None
        Code ``square-free`` (exact repeated factors), ``square-free-decimal`` (in the decimals written) or
        ``square-free-rounding`` (within float64 rounding), with what that means for CSG; None when
        ``polynomial`` is meshed as it is.
    undecided : Message or None
        Code ``near-square-undecided`` where the question could not be decided (``polynomial`` is meshed).
    """
    part, how, mults = square_free_part(polynomial)
    if part is None:
        return polynomial, None, (None if how is None else Message("near-square-undecided", how))
    found = {
        "exact": f"the polynomial has repeated factors (multiplicities {mults})",
        "decimal": f"the polynomial has repeated factors in the decimals its coefficients are written with "
        f"(multiplicities {mults})",
        "rounding": f"the polynomial is within float64 rounding of one with repeated factors (multiplicities "
        f"{mults}: f - c g^m h is within the rounding bound of every coefficient, though no exact factor is left)",
    }[how]
    text = (
        f"{found}; its square-free part (degree {part.degree}) is meshed so that the surface shows. The true "
        "solid {f < 0} differs from this mesh by what only even-multiplicity factors enclose: use it in CSG "
        "with care"
    )
    code = {"exact": "square-free", "decimal": "square-free-decimal", "rounding": "square-free-rounding"}[how]
    return part, Message(code, text), None


# ---------------------------------------------------------------------------------------------- exact
def _exact(terms, *, exact):
    """Factor square-free over the rationals of the float coefficients (``exact``) or of their decimals.

    Returns ``([(Polynomial, multiplicity), ...], sign)``, or None without repeated factors.
    """
    try:
        import flint
    except ImportError:  # pragma: no cover - flint is a dependency here, optional elsewhere
        return None
    ctx = flint.fmpq_mpoly_ctx.get(("x", "y", "z"), "lex")
    exact_terms = {}
    for key, c in terms.items():
        fr = Fraction(c) if exact else Fraction(repr(float(c)))
        exact_terms[key] = flint.fmpq(fr.numerator, fr.denominator)
    const, factors = ctx.from_dict(exact_terms).factor_squarefree()
    if all(m == 1 for _, m in factors):
        return None
    out = []
    for g, m in factors:
        rows = {tuple(int(e) for e in key): float(Fraction(int(c.p), int(c.q))) for key, c in g.to_dict().items()}
        out.append((Polynomial.from_terms(rows).tight(), int(m)))
    # flint makes every factor monic (positive lex-leading coefficient): the constant carries the sign
    return out, (1.0 if const > 0 else -1.0)


# ---------------------------------------------------------------------------------------------- check
def _check(polynomial, factors, sign):
    """Tell whether ``f - c * prod a_k^k`` is within the rounding bound of the module docstring.

    ``c`` is the best scale in least squares; its sign must be ``sign``.
    """
    product, magnitude = _products(factors)
    f = _dense(polynomial, product.shape[0] - 1)
    if f.shape != product.shape:
        return False
    c = float(np.vdot(product, f) / np.vdot(product, product))
    if not (np.isfinite(c) and c != 0 and np.sign(c) == sign):
        return False
    r = f - c * product
    n_terms = max(np.count_nonzero(a.coeffs) for a, _ in factors)
    n_products = sum(m for _, m in factors)
    bound = 2 * n_products * n_terms * _U * abs(c) * magnitude
    return bool(np.all(np.abs(r) <= bound))


def _products(factors):
    """Dense coefficients of ``prod a_k^k`` and of ``prod |a_k|^k``."""
    product = magnitude = None
    for a, m in factors:
        c = a.coeffs if isinstance(a, Polynomial) else a
        for _ in range(m):
            product = c if product is None else _multiply(product, c)
            magnitude = np.abs(c) if magnitude is None else _multiply(magnitude, np.abs(c))
    return product, magnitude


def _multiply(a, b):
    """Product of two dense coefficient cubes (any sizes), as a cube of the summed size."""
    n = a.shape[0] + b.shape[0] - 1
    out = np.zeros((n, n, n))
    for (i, j, k), v in zip(np.argwhere(b != 0).tolist(), b[b != 0].tolist(), strict=True):
        out[i : i + a.shape[0], j : j + a.shape[1], k : k + a.shape[2]] += v * a
    return out


def _dense(polynomial, degree):
    """Return the coefficients as a cube of side ``degree + 1`` (empty if the polynomial does not fit)."""
    c = polynomial.coeffs
    if polynomial.degree > degree:
        return np.zeros((0, 0, 0))
    out = np.zeros((degree + 1,) * 3)
    m = min(c.shape[0], degree + 1)
    out[:m, :m, :m] = c[:m, :m, :m]
    return out


# ---------------------------------------------------------------------------------------------- numerical
@cache
def _monomials(degree):
    """Exponents (N, 3) of all monomials of total degree <= ``degree`` and the cube (d+1)³ of their indices."""
    d = degree
    e = np.array([(i, j, k) for i in range(d + 1) for j in range(d + 1 - i) for k in range(d + 1 - i - j)])
    index = np.full((degree + 1,) * 3, -1, np.int64)
    index[tuple(e.T)] = np.arange(len(e))
    e.setflags(write=False)
    index.setflags(write=False)
    return e, index


def _vector(coeffs, degree):
    """Coefficient vector in the basis of :func:`_monomials` (``degree``) of a dense cube."""
    e, _ = _monomials(degree)
    out = np.zeros(len(e))
    inside = (e < coeffs.shape[0]).all(axis=1)
    out[inside] = coeffs[tuple(e[inside].T)]
    return out


def _cube(vector, degree):
    e, _ = _monomials(degree)
    out = np.zeros((degree + 1,) * 3)
    out[tuple(e.T)] = vector
    return out


def _multiplication_matrix(coeffs, degree_in):
    """Matrix (N(d_p + degree_in), N(degree_in)) of ``q -> p q`` on coefficient vectors."""
    dp = coeffs.shape[0] - 1
    e_in, _ = _monomials(degree_in)
    _, index_out = _monomials(dp + degree_in)
    terms = np.argwhere(coeffs != 0)
    values = coeffs[tuple(terms.T)]
    rows = index_out[tuple((terms[:, None, :] + e_in[None, :, :]).reshape(-1, 3).T)]
    cols = np.tile(np.arange(len(e_in)), len(terms))
    out = np.zeros((int(index_out.max()) + 1, len(e_in)))
    np.add.at(out, (rows, cols), np.repeat(values, len(e_in)))
    return out


def _line_clusters(polynomial, *, lines=3):
    """Root cluster sizes of ``f`` on a few generic lines, or None as soon as one line shows none.

    Returns a list (one per line) of sorted cluster sizes; None when a line has only simple roots (then
    ``f`` has no repeated factor at all) or loses degree (not generic). The lines are fixed
    pseudo-random ones through the region of the roots, whose scale comes from the sizes of the
    homogeneous parts (a Fujiwara-type bound); roots closer than ``_CLUSTER`` of that scale cluster.
    """
    n = polynomial.degree
    scale = _root_scale(polynomial)
    rng = np.random.default_rng(20240613)
    origins = rng.normal(size=(lines, 3)) * (0.5 * scale)
    directions = rng.normal(size=(lines, 3))
    restricted = polynomial.restrict(origins, directions / np.linalg.norm(directions, axis=1, keepdims=True))
    out = []
    for line in restricted:
        line = line[-(n + 1) :]
        if line[0] == 0 or not np.all(np.isfinite(line)):
            return None
        roots = np.roots(line)
        close = np.abs(roots[:, None] - roots[None, :]) <= _CLUSTER * scale
        if np.count_nonzero(close) == n:
            return None
        reach = close.astype(np.int64)
        for _ in range(int(np.ceil(np.log2(n)))):  # single-linkage clusters: transitive closure by squaring
            reach = np.minimum(reach @ reach, 1)
        _, sizes = np.unique(reach, axis=0, return_counts=True)
        out.append(sorted(sizes.tolist()))
    return out


def _total_degrees(n):
    return np.add.outer(np.add.outer(np.arange(n + 1), np.arange(n + 1)), np.arange(n + 1))


def _root_scale(polynomial):
    """Estimate the size of the region where the roots of ``f`` lie (a Fujiwara-type bound).

    ``max_j (|f_j| / |f_n|)^(1 / (n - j))`` over the homogeneous parts ``f_j`` (sums of absolute coefficients).
    """
    n = polynomial.degree
    c = np.abs(polynomial.coeffs[: n + 1, : n + 1, : n + 1])
    size = np.bincount(_total_degrees(n).ravel(), weights=c.ravel(), minlength=3 * n + 1)[: n + 1]
    ratios = [(size[j] / size[n]) ** (1.0 / (n - j)) for j in range(n) if size[j] > 0]
    scale = max(ratios) if ratios and size[n] > 0 else 1.0
    return scale if np.isfinite(scale) and scale > 0 else 1.0


def _null_vector(matrix):
    """Return the null vector of a tall matrix, largest entry 1, after scaling its columns to unit length.

    It is the right singular vector of the smallest singular value.
    """
    norms = np.linalg.norm(matrix, axis=0)
    norms[norms == 0] = 1.0
    _, _, vt = np.linalg.svd(matrix / norms, full_matrices=False)
    v = vt[-1] / norms
    return v / np.abs(v).max()


def _square_free_cofactor(coeffs, degree_u):
    """Return the square-free part (dense cube of degree ``degree_u``) of the polynomial with dense ``coeffs``.

    It is the cofactor ``u = f / gcd(f, grad f)``, from the null vector of ``(u, w) -> f w_a - (df/da) u``.
    """
    n = coeffs.shape[0] - 1
    blocks = []
    p_f = _multiplication_matrix(coeffs, degree_u - 1)
    n_u, n_w = len(_monomials(degree_u)[0]), len(_monomials(degree_u - 1)[0])
    for axis in range(3):
        d = np.moveaxis(np.moveaxis(coeffs, axis, 0)[1:] * np.arange(1, n + 1)[:, None, None], 0, axis)
        d = d[:n, :n, :n]
        if not d.any():
            continue
        p_d = _multiplication_matrix(d, degree_u)  # rows: degree n - 1 + degree_u
        block = np.zeros((p_f.shape[0], n_u + 3 * n_w))
        block[: p_d.shape[0], :n_u] = -p_d
        block[:, n_u + axis * n_w : n_u + (axis + 1) * n_w] = p_f
        blocks.append(block)
    v = _null_vector(np.concatenate(blocks))
    return _cube(v[:n_u], degree_u)


def _divide(numerator, denominator, degree_q):
    """Least-squares quotient (dense cube of degree ``degree_q``) of two dense cubes."""
    a = _multiplication_matrix(denominator, degree_q)
    b = _vector(numerator, denominator.shape[0] - 1 + degree_q)
    q = np.linalg.lstsq(a, b, rcond=None)[0]
    return _cube(q, degree_q)


def _numerical(polynomial, sizes):
    """Factors within rounding as ``([(Polynomial, k), ...], sign)``, None, or a sentence (undecided).

    ``sizes``: the root cluster sizes on a generic line (a chance merge of two roots only lowers their
    count, so the caller passes the line with the most clusters).
    """
    n = polynomial.degree
    columns = len(_monomials(len(sizes))[0]) + 3 * len(_monomials(len(sizes) - 1)[0])
    if columns > _MAX_COLUMNS:
        return (
            f"the polynomial (degree {n}) looks like one with repeated factors within rounding, but it is too "
            "large to decide: meshed as it is"
        )
    # x = 2^e x': balanced coefficients for the linear algebra (exact: powers of two), undone at the end
    e = int(np.round(np.log2(_root_scale(polynomial))))
    f = np.ldexp(polynomial.coeffs[: n + 1, : n + 1, : n + 1], e * _total_degrees(n))
    top = max(sizes)
    degrees = [sum(1 for s in sizes if s >= k) for k in range(1, top + 1)]  # deg u_k: factors of multiplicity >= k
    # Yun's recursion: u_1 = sqf(f), d_1 = f / u_1, u_2 = sqf(d_1), ...; a_k = u_k / u_(k+1)
    us, d = [], f
    for k, s in enumerate(degrees):
        deg_d = d.shape[0] - 1
        u = d if s == deg_d else _square_free_cofactor(d, s)
        us.append(u)
        if k + 1 < len(degrees):
            d = _divide(d, u, deg_d - s)
    factors = []
    for k in range(len(us)):
        a = us[k] if k + 1 == len(us) else _divide(us[k], us[k + 1], degrees[k] - degrees[k + 1])
        if degrees[k] - (degrees[k + 1] if k + 1 < len(us) else 0) > 0:
            factors.append([a, k + 1])
    factors, _ = _refine(f, factors)
    out = [(Polynomial(_lex_positive(np.ldexp(a, -e * _total_degrees(a.shape[0] - 1)))).tight(), m) for a, m in factors]
    product, _ = _products(out)
    sign = 1.0 if np.vdot(product, _dense(polynomial, product.shape[0] - 1)) > 0 else -1.0
    return (out, sign) if _check(polynomial, out, sign) else None


def _lex_positive(a):
    """Scale ``a`` to a largest coefficient of 1 and a positive lex-leading significant coefficient."""
    a = a / np.abs(a).max()
    idx = np.argwhere(np.abs(a) > 1e-9)
    lead = tuple(idx[np.lexsort(idx.T[::-1])[-1]])
    return a if a[lead] > 0 else -a


def _refine(f, factors, *, iterations=4):
    """Refine ``f ≈ c * prod a_k^k`` by Gauss-Newton on the factors' supports.

    Residuals are weighted by the rounding bound's magnitudes (floored at 2^-20 of the largest).

    ``factors`` is a list of ``[cube, k]``; coefficients below ``_NOISE`` of their factor's largest are
    rounding noise of the estimate and become exact zeros. Returns the refined list and the scale ``c``.
    """
    n = f.shape[0] - 1
    fv = _vector(f, n)
    support = []
    for item in factors:
        a = item[0]
        item[0] = np.where(np.abs(a) > _NOISE * np.abs(a).max(), a, 0.0)
        support.append(np.flatnonzero(_vector(item[0], a.shape[0] - 1)))
    c = 1.0
    for _ in range(iterations + 1):
        product, magnitude = _products(factors)
        c = float(np.vdot(product, f) / np.vdot(product, product))
        pv, mv = _vector(product, n), abs(c) * _vector(magnitude, n)
        r = fv - c * pv
        w = 1.0 / (mv + 2.0**-20 * mv.max())
        blocks = [pv[:, None]]
        for k, (a, m) in enumerate(factors):
            rest = np.full((1, 1, 1), c * m)
            for j, (b, mj) in enumerate(factors):
                for _ in range(mj - (1 if j == k else 0)):
                    rest = _multiply(rest, b)
            blocks.append(_multiplication_matrix(rest, a.shape[0] - 1)[:, support[k]])
        jac = np.concatenate(blocks, axis=1) * w[:, None]
        norms = np.linalg.norm(jac, axis=0)
        norms[norms == 0] = 1.0
        step = np.linalg.lstsq(jac / norms, r * w, rcond=None)[0] / norms
        if not np.all(np.isfinite(step)):
            break
        offset = 1
        for k, (a, _) in enumerate(factors):
            v = _vector(a, a.shape[0] - 1)
            v[support[k]] += step[offset : offset + len(support[k])]
            factors[k][0] = _cube(v, a.shape[0] - 1)
            offset += len(support[k])
    return factors, c
