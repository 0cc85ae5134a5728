"""A polynomial on a regular grid: every node value and the polynomial of every grid line, cheaply.

The grid's world coordinates are centred and scaled to parameters in [-1, 1] along each axis and
the object-space polynomial is composed with that map once (an exact change of variables). Then

    h(s, u, v) = sum_abc h[a, b, c] s^a u^b v^c

is separable: contracting the v and u axes with their Vandermonde matrices gives, for every x-line
(j, k), the univariate polynomial in s of that line, and one matrix product with the s Vandermonde
matrix gives all node values. The mesher uses the same line polynomials to place vertices exactly on
grid edges and to count roots that the node signs miss. Cost per node: about 2 (n+1) flops.

Numerical caveat: centring keeps the expansion local to the grid, so a torus far from the origin
(through its transform) is as accurate as one at the origin; a polynomial whose own coefficients
describe a far-away surface is not improved by this.
"""

import numpy as np

from .errors import PolyprimsError


def _axis_param(values):
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size == 0 or not np.all(np.isfinite(v)):
        raise PolyprimsError("grid coordinates must be a non-empty sequence of finite numbers")
    centre = 0.5 * (v[0] + v[-1])
    half = 0.5 * (v[-1] - v[0])
    half = half if half != 0 else 1.0
    return centre, half, (v - centre) / half


class GridPolynomial:
    """A polynomial composed with a grid's centred, scaled coordinates.

    Parameters
    ----------
    poly : Polynomial
        Object-space polynomial.
    xs, ys, zs : array_like
        World coordinates of the grid nodes along each axis.
    affine : array_like, shape (3, 4), optional, keyword-only
        ``[A | b]`` mapping world points to object space (the inverse of the object's transform).

    Attributes
    ----------
    centre, half : ndarray, shape (3,)
        World coordinate of a node is ``centre[a] + half[a] * params[a][i]``.
    params : tuple of three ndarrays
        Node parameters in [-1, 1] along x, y and z.
    local : Polynomial
        ``h(s, u, v)``: the polynomial in those parameters.
    """

    def __init__(self, poly, xs, ys, zs, *, affine=None):
        cx, hx, sx = _axis_param(xs)
        cy, hy, sy = _axis_param(ys)
        cz, hz, sz = _axis_param(zs)
        self.centre = np.array([cx, cy, cz])
        self.half = np.array([hx, hy, hz])
        self.params = (sx, sy, sz)
        aff = np.eye(3, 4) if affine is None else np.asarray(affine, dtype=np.float64).reshape(3, 4)
        a, b = aff[:, :3], aff[:, 3]
        self.local = poly.compose_affine(a * self.half, a @ self.centre + b)
        self.order = poly.order

    def _vander(self, axis):
        return self.params[axis][:, None] ** np.arange(self.order + 1)

    def line_coeffs(self, axis):
        """Univariate polynomials of all grid lines along ``axis``.

        Returns
        -------
        ndarray, shape (n+1, N1, N2)
            Highest degree first in the parameter along ``axis``; (N1, N2) are the node counts of the
            other two axes in increasing axis order (for axis 1: x then z).
        """
        h = np.moveaxis(self.local.coeffs, axis, 0)
        others = [a for a in range(3) if a != axis]
        v1, v2 = self._vander(others[0]), self._vander(others[1])
        lines = np.einsum("abc,kc->abk", h, v2)
        lines = np.einsum("jb,abk->ajk", v1, lines)
        return lines[::-1]

    def values(self, *, out=None, max_bytes=64 << 20):
        """Node values, shape (nx, ny, nz); ``out`` may be any float array view of that shape."""
        nx, ny, nz = (len(p) for p in self.params)
        if out is None:
            out = np.empty((nx, ny, nz))
        elif out.shape != (nx, ny, nz):
            raise PolyprimsError(f"out has shape {out.shape}, expected {(nx, ny, nz)}")
        lines = self.line_coeffs(0)[::-1].reshape(self.order + 1, ny * nz)
        vx = self._vander(0)
        rows = max(1, int(max_bytes // (8 * ny * nz)))
        for i0 in range(0, nx, rows):
            out[i0 : i0 + rows] = (vx[i0 : i0 + rows] @ lines).reshape(-1, ny, nz)
        return out
