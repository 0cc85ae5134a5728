"""The square-free part of a polynomial with repeated factors (exact, python-flint), so that its surface shows."""

from fractions import Fraction

import numpy as np

from ..polynomial import Polynomial
from .stats import Message


def square_free_part(polynomial):
    """(polynomial to mesh, Message or None): the square-free part when ``f`` has repeated factors."""
    try:
        import flint
    except ImportError:  # pragma: no cover - flint is a dependency here, optional elsewhere
        return polynomial, None
    terms = polynomial.terms()
    if len(terms) < 2:
        return polynomial, None
    ctx = flint.fmpq_mpoly_ctx.get(("x", "y", "z"), "lex")
    exact = {}
    for key, c in terms.items():
        fr = Fraction(c)
        exact[key] = flint.fmpq(fr.numerator, fr.denominator)
    f = ctx.from_dict(exact)
    const, factors = f.factor_squarefree()
    if all(m == 1 for _, m in factors):
        return polynomial, None
    s = ctx.from_dict({(0, 0, 0): flint.fmpq(1 if const > 0 else -1)})
    for g, _ in factors:
        s = s * g
    out = {}
    for key, c in s.to_dict().items():
        out[tuple(int(e) for e in key)] = float(Fraction(int(c.p), int(c.q)))
    square_free = Polynomial.from_terms(out)
    # Normalise by a power of two so that its size is comparable to f's (exact scaling).
    big = np.abs(square_free.coeffs).max()
    square_free = Polynomial(np.ldexp(square_free.coeffs, -int(np.frexp(big)[1])), square_free.order)
    mults = sorted({int(m) for _, m in factors if m > 1})
    info = (
        f"the polynomial has repeated factors (multiplicities {mults}); its square-free part (degree "
        f"{square_free.degree}) is meshed so that the surface shows. The true solid {{f < 0}} differs from "
        "this mesh by what only even-multiplicity factors enclose: use it in CSG with care"
    )
    return square_free, Message("square-free", info)
