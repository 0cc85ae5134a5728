"""SDL splines: ``spline { }`` values and their evaluation ``S(t)``, as POV-Ray 3.7 computes them.

A spline holds entries (parameter, value) kept sorted by parameter (a repeated parameter replaces
the value), values of up to five components. Evaluation follows POV-Ray's ``Get_Spline_Val``:
outside the parameter range a linear, quadratic or natural spline returns its first or last value;
``cubic_spline`` is Catmull-Rom and is only defined from the second to the next-to-last entry
(it returns those entries' values beyond them, and the mean of the two values of a two-entry spline);
``natural_spline`` uses the second derivatives of the natural cubic through all entries.
"""

from __future__ import annotations

import bisect

import numpy as np

from .contract import ParserBase
from .lexer import ID, Token
from .values import SplineValue, Unknown

__all__ = ["SPLINE_KINDS", "parse_spline", "spline_value", "call_spline"]

SPLINE_KINDS = {
    "linear_spline": "linear",
    "quadratic_spline": "quadratic",
    "cubic_spline": "cubic",
    "natural_spline": "natural",
}
"""The spline type keywords of POV-Ray 3.7 and their kinds."""


def parse_spline(parser: ParserBase, tok: Token) -> SplineValue:
    """Read ``{ [S] [type] t0, v0 t1, v1 ... }`` after the word ``spline`` (``tok``)."""
    parser.expect_sym("{")
    spline = SplineValue("linear", [], [], 2)
    t = parser.tok()
    if t.kind == ID and isinstance(parser.lookup(t.value), SplineValue):
        spline = parser.lookup(t.value).copy()
        t = parser.tok()
    if t.kind == ID and t.value in SPLINE_KINDS:
        spline.kind = SPLINE_KINDS[t.value]
        t = parser.tok()
    parser.unget(t)
    vec = [0.0] * 5  # as POV-Ray: one buffer for all entries, so a shorter value keeps the earlier components
    while not parser.peek().is_sym("}"):
        par = parser.parse_float()
        _comma(parser)
        value_tok = parser.peek()
        value = parser.parse_sum()
        _comma(parser)
        parser.need_known(value, value_tok)
        if type(value) is float:
            terms, vec[:2] = 2, [value, value]
        elif isinstance(value, np.ndarray):
            terms, vec[: len(value)] = len(value), value.tolist()
        else:
            parser.error("a spline entry needs a float or vector value", value_tok)
        spline.terms = max(spline.terms, terms)
        _insert(spline, par, list(vec))
    parser.expect_sym("}")
    if not spline.pars:
        parser.error("spline must have at least one entry", tok)
    return spline


def _comma(parser: ParserBase) -> None:
    if parser.peek().is_sym(","):
        parser.tok()


def _insert(spline: SplineValue, par: float, vec: list[float]) -> None:
    """Insert an entry keeping the parameters sorted; an existing parameter gets the new value."""
    i = bisect.bisect_left(spline.pars, par)
    if i < len(spline.pars) and spline.pars[i] == par:
        spline.values[i] = vec
    else:
        spline.pars.insert(i, par)
        spline.values.insert(i, vec)
    spline.coeffs = None


def call_spline(parser: ParserBase, spline: SplineValue, tok: Token):
    """Read ``(t [, type])`` after a spline identifier and return its value (``terms`` components)."""
    t = parser.tok()
    if not t.is_sym("("):
        parser.error(f"expected '(' after the spline {tok.value}, found {t.describe()}", t)
    at = parser.peek()
    t = parser.parse_sum()
    kind = spline.kind
    if parser.peek().is_sym(","):
        parser.tok()
        kind_tok = parser.tok()
        if kind_tok.kind != ID or kind_tok.value not in SPLINE_KINDS:
            parser.error("linear_spline, quadratic_spline, natural_spline, or cubic_spline expected", kind_tok)
        kind = SPLINE_KINDS[kind_tok.value]
    parser.expect_sym(")")
    if type(t) is Unknown:
        return t
    if type(t) is not float:
        parser.error("a spline is called with a float", at)
    return spline_value(spline, t, kind)


def spline_value(spline: SplineValue, t: float, kind: str | None = None) -> np.ndarray:
    """Return the value of ``spline`` at ``t`` (``terms`` components), with POV-Ray's ``Get_Spline_Val`` rules.

    Parameters
    ----------
    spline : SplineValue
    t : float
    kind : str, optional
        Evaluate as this kind instead of the spline's own (``S(t, linear_spline)``).
    """
    kind = kind or spline.kind
    p = np.asarray(spline.pars, dtype=np.float64)
    v = np.asarray(spline.values, dtype=np.float64)
    last = len(p) - 1
    if last == 0:
        return v[0, : spline.terms].copy()
    i = _find(spline.pars, t)  # the entry that ends the segment holding t (0: before, N: after)
    if kind == "cubic":
        if last == 1:
            out = (v[0] + v[1]) / 2.0
        elif i < 2:
            out = v[1]
        elif i >= last:
            out = v[last - 1]
        else:
            out = _catmull_rom(p, v, i - 1, t)
    elif i == 0:
        out = v[0]
    elif i > last:
        out = v[last]
    elif kind == "linear" or (kind == "quadratic" and last == 1):
        out = _linear(p, v, i - 1, t)
    elif kind == "quadratic":
        out = _quadratic(p, v, i - 1 if i > 1 else i, t)
    else:
        if spline.coeffs is None:
            spline.coeffs = _natural_coefficients(p, v)
        out = _natural(p, v, spline.coeffs, i - 1, t)
    return np.array(out[: spline.terms], dtype=np.float64)


def _find(pars: list[float], t: float) -> int:
    """Return POV-Ray's ``findt``: 0 up to the first parameter, N from the last, else the segment's end."""
    if t <= pars[0]:
        return 0
    if t >= pars[-1]:
        return len(pars)
    return bisect.bisect_left(pars, t)


def _linear(p, v, i, t):
    return (t - p[i]) * (v[i + 1] - v[i]) / (p[i + 1] - p[i]) + v[i]


def _quadratic(p, v, i, t):
    """Return the parabola through entries i-1, i, i+1 at ``t`` (POV-Ray's coefficient formulas)."""
    p1, p2, p3 = p[i - 1], p[i], p[i + 1]
    v1, v2, v3 = v[i - 1], v[i], v[i + 1]
    n = (p2 - p1) * (p3 - p1) * (p3 - p2)
    a = (-p2 * v1 + p3 * v1 + p1 * v2 - p3 * v2 - p1 * v3 + p2 * v3) / n
    b = (p2 * p2 * v1 - p3 * p3 * v1 - p1 * p1 * v2 + p3 * p3 * v2 + p1 * p1 * v3 - p2 * p2 * v3) / n
    c = (
        -p2 * p2 * p3 * v1
        + p2 * p3 * p3 * v1
        + p1 * p1 * p3 * v2
        - p1 * p3 * p3 * v2
        - p1 * p1 * p2 * v3
        + p1 * p2 * p2 * v3
    ) / n
    return (a * t + b) * t + c


def _catmull_rom(p, v, i, t):
    dt = p[i + 1] - p[i]
    u = (t - p[i]) / dt
    dp0 = ((v[i] - v[i - 1]) / (p[i] - p[i - 1]) + (v[i + 1] - v[i]) / (p[i + 1] - p[i])) / 2.0 * dt
    dp1 = ((v[i + 2] - v[i + 1]) / (p[i + 2] - p[i + 1]) + (v[i + 1] - v[i]) / (p[i + 1] - p[i])) / 2.0 * dt
    return (
        v[i] * (2 * u * u * u - 3 * u * u + 1)
        + v[i + 1] * (3 * u * u - 2 * u * u * u)
        + dp0 * (u * u * u - 2 * u * u + u)
        + dp1 * (u * u * u - u * u)
    )


def _natural_coefficients(p, v):
    """Return the second derivatives (N, 5) of the natural cubic spline through the entries (zero at both ends)."""
    n = len(p)
    h = np.diff(p)
    b = np.diff(v, axis=0) / h[:, None]
    coeff = np.zeros_like(v)
    if n < 3:
        return coeff
    u = np.zeros(n)
    w = np.zeros((n, v.shape[1]))
    u[1] = 2 * (h[0] + h[1])
    w[1] = 6 * (b[1] - b[0])
    for i in range(2, n - 1):  # the tridiagonal sweep (one entry after another, as POV-Ray)
        u[i] = 2 * (h[i] + h[i - 1]) - h[i - 1] * h[i - 1] / u[i - 1]
        w[i] = 6 * (b[i] - b[i - 1]) - h[i - 1] * w[i - 1] / u[i - 1]
    for i in range(n - 2, 0, -1):
        coeff[i] = (w[i] - h[i] * coeff[i + 1]) / u[i]
    return coeff


def _natural(p, v, c, i, t):
    h = p[i + 1] - p[i]
    tmp = c[i] / 2.0 + ((t - p[i]) * (c[i + 1] - c[i])) / (6.0 * h)
    tmp = -(h / 6.0) * (c[i + 1] + 2.0 * c[i]) + (v[i + 1] - v[i]) / h + (t - p[i]) * tmp
    return v[i] + (t - p[i]) * tmp
