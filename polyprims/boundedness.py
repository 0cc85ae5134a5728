"""A box around the solid ``{f <= 0}`` of a polynomial whose leading part grows in every direction.

A quartic such as ``x^4 + y^4 + z^4 - 1000`` (POV-Ray's ``bicube.pov``) or the piriform
``x^4 - x^3 + y^2 + z^2`` (``shapesq.inc``) has a bounded solid and needs no ``bounded_by``; without this
test the import takes it for an infinite object and meshes it in the scene's box, which may miss it.

The test is quasi-homogeneous. For integer weights ``w`` (one per axis), ``f = f_D + (terms of lower
weighted degree)``, where the weighted degree of ``x^i y^j z^k`` is ``w·(i, j, k)`` and ``f_D`` holds the
terms of the largest one, ``D``. With ``rho(p) = max_a |p_a|^(1/w_a)``, every point with ``rho = r`` is
``r^w ∘ u`` for a ``u`` on the surface of the cube ``[-1, 1]^3``, so

    ``f(p) >= m r^D - sum_d C_d r^d``,

where ``m`` is a lower bound of ``f_D`` on the cube's surface and ``C_d`` the sum of the magnitudes of the
coefficients of weighted degree ``d < D``. Where ``m > 0``, ``f > 0`` (outside) wherever ``r`` exceeds the one
positive root ``r*`` of the right-hand side (one sign change: Descartes), so the solid lies in the box
``|p_a| <= r*^(w_a)``. The lower bound ``m`` is the smallest Bernstein coefficient of ``f_D`` over a grid of
squares on each face of the cube (tensor-product Bernstein coefficients bound a polynomial on a box).

The weights tried are ``(1, 1, 1)`` (a positive definite leading form) and every other triple from 1 to 3;
the smallest box found wins. The box is conservative up to rounding in the last bits.
"""

import itertools
from functools import lru_cache

import numpy as np

from .bernstein import interval_matrix

__all__ = ["solid_box"]

_WEIGHTS = [w for w in itertools.product((1, 2, 3), repeat=3) if np.gcd.reduce(w) == 1]

_PIECES = 16
"""Squares per side of a face of the cube on which the Bernstein coefficients of ``f_D`` are taken."""


def solid_box(polynomial):
    """Return an object-space box ``(lo (3,), hi (3,))`` holding ``{f <= 0}``, or None when none is found.

    Parameters
    ----------
    polynomial : Polynomial
        ``f``; the solid is where it is negative (or zero).

    Returns
    -------
    tuple of two ndarray (3,) or None
        None where no weights make the leading part positive on the cube's surface (the solid may still be
        bounded: the test is sufficient, not necessary) and for constants and planes.

    Examples
    --------
    >>> from polyprims.polynomial import Polynomial
    >>> bicube = Polynomial.from_terms({(4, 0, 0): 1.0, (0, 4, 0): 1.0, (0, 0, 4): 1.0, (0, 0, 0): -1000.0})
    >>> lo, hi = solid_box(bicube)
    >>> bool(np.all(hi >= 1000 ** 0.25)), bool(np.all(hi < 6))
    (True, True)
    >>> solid_box(Polynomial.from_terms({(2, 0, 0): 1.0, (0, 0, 2): 1.0, (0, 1, 0): -1.0})) is None  # paraboloid
    True
    """
    if polynomial.degree < 2:
        return None
    box = _solid_box(polynomial.coeffs.tobytes(), polynomial.coeffs.shape[0])
    return None if box is None else (box[0].copy(), box[1].copy())


@lru_cache(maxsize=256)
def _solid_box(data, size):
    c = np.frombuffer(data, dtype=np.float64).reshape(size, size, size)
    exps = np.argwhere(c != 0)
    vals = c[tuple(exps.T)]
    best = None
    for w in _WEIGHTS:
        half = _half_widths(exps, vals, np.array(w))
        if half is not None and (best is None or np.prod(half) < np.prod(best)):
            best = half
    return None if best is None else _tightened(c, -best, best)


def _half_widths(exps, vals, w):
    """Half widths (3,) of the box for weights ``w`` (module docstring), or None where ``m <= 0``."""
    weighted = exps @ w
    top = weighted.max()
    lead = weighted == top
    if not (lead & (exps.sum(axis=1) > 0)).any():
        return None
    pure = lead & ((exps > 0).sum(axis=1) == 1)  # f_D at the centre of a face is its pure power's coefficient
    axes = exps[pure].argmax(axis=1)
    if not all(((axes == a) & (vals[pure] > 0) & (exps[pure, a] % 2 == 0)).any() for a in range(3)):
        return None
    m = _face_minimum(exps[lead], vals[lead])
    if not m > 0:
        return None
    lower = np.zeros(top + 1)  # g(r) = m r^D - sum_d C_d r^d, highest power last
    np.add.at(lower, weighted[~lead], np.abs(vals[~lead]))
    g = -lower
    g[top] = m
    roots = np.roots(g[::-1])
    real = roots.real[(np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots))) & (roots.real > 0)]
    r = float(real.max()) * (1.0 + 1e-9) if real.size else 0.0
    r = max(r, 1e-300)
    return r ** w.astype(np.float64)


def _face_minimum(exps, vals):
    """Lower bound of the polynomial ``sum vals x^exps`` over the surface of the cube ``[-1, 1]^3``.

    On the face ``x_a = ±1`` it is a polynomial in the other two coordinates, whose tensor-product Bernstein
    coefficients on ``_PIECES``² squares bound it from below.
    """
    n = int(exps.max())
    edges = np.linspace(-1.0, 1.0, _PIECES + 1)
    mats = interval_matrix(n, edges[:-1], edges[1:])  # (P, n+1, n+1), power coefficients highest first
    m = np.inf
    for a in range(3):
        u, v = [b for b in range(3) if b != a]
        for side in (-1.0, 1.0):
            grid = np.zeros((n + 1, n + 1))  # [power of u, power of v], highest first
            np.add.at(grid, (n - exps[:, u], n - exps[:, v]), vals * side ** exps[:, a])
            bern = (mats @ grid)[:, None] @ mats.transpose(0, 2, 1)[None]  # (P, P, n+1, n+1)
            m = min(m, float(bern.min()) - 1e-12 * float(np.abs(bern).max()))
    return m


def _tightened(coeffs, lo, hi, *, rounds=8):
    """Shrink the box ``lo, hi`` around ``{f <= 0}``: cells of a grid over it where ``f > 0`` are dropped.

    Each round cuts the box into ``P³`` cells (8 a side, 4 for orders above 15) and keeps the box of the cells
    whose smallest tensor-product Bernstein coefficient is not positive (beyond rounding).
    """
    n = coeffs.shape[0] - 1
    pieces = 8 if n <= 15 else 4
    c = coeffs[::-1, ::-1, ::-1]  # highest powers first, as interval_matrix takes them
    for _ in range(rounds):
        mats = [interval_matrix(n, *_cuts(lo[a], hi[a], pieces)) for a in range(3)]
        b = np.einsum("pia,abc->pibc", mats[0], c)
        b = np.einsum("qjb,pibc->pqijc", mats[1], b)
        b = np.einsum("rkc,pqijc->pqrijk", mats[2], b).reshape(pieces, pieces, pieces, -1)
        keep = b.min(axis=3) <= 1e-12 * np.abs(b).max(axis=3)
        if not keep.any() or keep.all():
            break
        idx = np.argwhere(keep)
        width = (hi - lo) / pieces
        lo, hi = lo + idx.min(axis=0) * width, lo + (idx.max(axis=0) + 1) * width
    return lo, hi


def _cuts(lo, hi, pieces):
    edges = np.linspace(lo, hi, pieces + 1)
    return edges[:-1], edges[1:]
