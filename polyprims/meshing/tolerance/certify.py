"""Certificates that every point of a triangle lies within ``t`` of the surface it stands for.

*Offset certificate.* For a triangle ``T`` with unit normal ``n``, if ``f`` has one strict sign on all of
``T + t n`` and the opposite strict sign on all of ``T - t n``, every segment ``p - t n .. p + t n``
(``p`` in ``T``) changes sign, so it meets the surface, and every point of ``T`` is within ``t`` of it.
``f`` restricted to a planar triangle is a bivariate polynomial of degree ``n`` (the source's degree); its
Bernstein-Bezier coefficients are a fixed linear map ``M`` of its values at the ``(n+1)(n+2)/2`` domain
points (the lattice ``i/n``), and all of one sign imply that sign on the whole triangle. Where the
coefficients are inconclusive, the triangle's polynomial is subdivided into four (exact de Casteljau
matrices) once or twice before giving up: the control net converges to the values quadratically.

*Rounding.* ``M`` and the subdivision matrices are computed exactly over the rationals (python-flint) and
rounded once. A first pass bounds every value's error by one constant for the box (``sum |c_t| R^|e_t|``
for the largest object-space coordinate ``R``) and every coefficient's by the row norm of ``|M|``; the
triangles it does not certify are redone with per-point bounds, as follows.

A value at a computed domain point differs from ``f`` at the exact one by its evaluation
error (at most ``2 (deg + terms + 4) eps`` times ``sum |c_t| |m_t|``, the magnitude row of
:meth:`polyprims.polynomial.Polynomial.at_coordinates`) plus ``G delta``: ``delta`` bounds the coordinate
error of the computed points and ``G`` the gradient of ``f`` over the box (from the coefficients'
magnitudes). Those bounds are carried through the matrix products (``|M| e + (N + 2) eps |M| |v|``,
doubled) and a coefficient counts only when its sign holds beyond its bound.

*Vertex certificate.* A tiny triangle near a singular point, where ``f`` has no strict sign on either
offset (a cone's other nappe), is within ``t`` when a vertex ``v`` is within ``e_v`` of the surface and every
point of the triangle within ``t - e_v`` of ``v`` (the longest edge from ``v``). ``e_v`` is certified by
two points within ``e_v`` of ``v`` at which ``f`` has opposite strict signs.
"""

from functools import cache
from itertools import product

import numpy as np

from .geometry import cross, norm

EPS = np.finfo(float).eps
_CHUNK = 1 << 13  # triangles a block: about 6 MiB of domain points at degree 4


@cache
def tables(n):
    """Bernstein tables for degree ``n``.

    Returns
    -------
    lam : ndarray (N, 3)
        Barycentric domain points ``(i, j, k) / n``.
    m : ndarray (N, N)
        Values at the domain points -> Bernstein coefficients.
    subdivide : ndarray (4, N, N)
        Coefficients of the triangle -> coefficients of its four midpoint children.
    """
    import flint

    idx = [(i, j, n - i - j) for i in range(n, -1, -1) for j in range(n - i, -1, -1)]
    fact = [1]
    for k in range(1, n + 1):
        fact.append(fact[-1] * k)

    def basis_matrix(points):
        rows = []
        for lam in points:
            rows.append(
                [
                    flint.fmpq(fact[n], fact[i] * fact[j] * fact[k]) * lam[0] ** i * lam[1] ** j * lam[2] ** k
                    for i, j, k in idx
                ]
            )
        return flint.fmpq_mat(rows)

    dom = [tuple(flint.fmpq(c, n) for c in e) for e in idx]
    m = basis_matrix(dom).inv()
    half = flint.fmpq(1, 2)
    corners = [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    mids = [[(half if a in (p, q) else 0) for a in range(3)] for p, q in ((0, 1), (1, 2), (2, 0))]
    # children in parent barycentrics: corner triangles at v0, v1, v2 and the middle one
    kids = [
        ([flint.fmpq(c) for c in corners[0]], mids[0], mids[2]),
        (mids[0], [flint.fmpq(c) for c in corners[1]], mids[1]),
        (mids[2], mids[1], [flint.fmpq(c) for c in corners[2]]),
        (mids[0], mids[1], mids[2]),
    ]
    subs = []
    for k0, k1, k2 in kids:
        pts = [tuple(lam[0] * k0[a] + lam[1] * k1[a] + lam[2] * k2[a] for a in range(3)) for lam in dom]
        subs.append(_to_float(m * basis_matrix(pts)))
    lam = np.array(idx, dtype=np.float64) / n
    return lam, _to_float(m), np.stack(subs)


def _to_float(mat):
    return np.array(
        [[int(mat[r, c].p) / int(mat[r, c].q) for c in range(mat.ncols())] for r in range(mat.nrows())],
        dtype=np.float64,
    )


class SourceBounds:
    """Constants of the rounding margin of one source within a world box: see the module docstring."""

    def __init__(self, source, box, reach):
        poly = source.polynomial
        affine = source.world_to_object
        corners = np.array(list(product(*zip(box[0] - reach, box[1] + reach, strict=True))))
        obj = corners @ affine[:, :3].T + affine[:, 3]
        radius = float(np.abs(obj).max()) * (1 + 1e-9) + 1e-300
        exps, vals = poly._sparse
        deg = exps.sum(axis=1)
        self.terms = len(vals)
        self.degree = max(int(deg.max()) if len(deg) else 1, 1)
        grad_bound = float(np.sum(np.abs(vals) * deg * radius ** np.maximum(deg - 1, 0))) * np.sqrt(3.0)
        world = float(np.abs(np.asarray(box)).max()) + reach
        delta = 16 * EPS * (radius + np.abs(affine[:, :3]).sum(axis=1).max() * world)
        self.constant = 2.0 * grad_bound * delta
        self.factor = 2.0 * (self.degree + self.terms + 4) * EPS
        # the evaluation error bound anywhere in the box: sum |c_t| R^|e_t| in place of the magnitude row
        self.global_error = self.factor * float(np.sum(np.abs(vals) * radius**deg)) + self.constant


def certify_offset(source, bounds, tri, t, *, levels=2):
    """Offset certificate for triangles of one source.

    Parameters
    ----------
    source : Poly
    bounds : SourceBounds
    tri : ndarray (F, 3, 3)
        Corner coordinates.
    t : float
        The tolerance (offset distance).
    levels : int
        Subdivisions tried on inconclusive triangles.

    Returns
    -------
    ndarray of bool (F,)
    """
    out = np.zeros(len(tri), bool)
    for s in range(0, len(tri), _CHUNK):
        part = tri[s : s + _CHUNK]
        ok = _certify_chunk(source, bounds, part, t, 0, precise=False)
        redo = np.flatnonzero(~ok)
        if redo.size:
            ok[redo] = _certify_chunk(source, bounds, part[redo], t, levels, precise=True)
        out[s : s + _CHUNK] = ok
    return out


def _offset_coordinates(source, tri, t, lam):
    """Compute the object-space domain points of ``T + t n`` and ``T - t n``.

    Returns them as (3, 2 * F * N) (side, face, point) and whether each face has a normal.
    """
    normal = cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = norm(normal)
    good = length > 0
    tn = normal * (t / np.where(good, length, 1.0))[:, None]
    affine = source.world_to_object
    a3 = affine[:, :3]
    nd = len(lam)
    coords = np.empty((3, 2, len(tri), nd))
    for i in range(3):
        corners = a3[i, 0] * tri[:, :, 0] + a3[i, 1] * tri[:, :, 1] + a3[i, 2] * tri[:, :, 2]  # (F, 3)
        base = corners @ lam.T + affine[i, 3]  # (F, N)
        shift = (a3[i, 0] * tn[:, 0] + a3[i, 1] * tn[:, 1] + a3[i, 2] * tn[:, 2])[:, None]
        np.add(base, shift, out=coords[i, 0])
        np.subtract(base, shift, out=coords[i, 1])
    return coords.reshape(3, -1), good


def _certify_chunk(source, bounds, tri, t, levels, *, precise):
    lam, m, subs = tables(bounds.degree)
    nd = len(lam)
    coords, good = _offset_coordinates(source, tri, t, lam)
    if not precise:
        v = source.polynomial.at_coordinates(coords, [0])[0].reshape(2 * len(tri), nd)
        b = (v @ m.T).reshape(2, len(tri), nd)
        row_norm = np.abs(m).sum(axis=1).max()
        eb = (2.0 * row_norm * (bounds.global_error + (nd + 2) * EPS * np.abs(v).max(axis=1))).reshape(2, -1, 1)
        sign = np.where(b[0, :, :1] > 0, 1.0, -1.0)  # the plus side's sign; the minus side must have the other
        return np.all(b[0] * sign > eb[0], axis=1) & np.all(b[1] * sign < -eb[1], axis=1) & good
    vm = source.polynomial.at_coordinates(coords, [0], magnitude=True)
    v = vm[0].reshape(2, len(tri), nd).transpose(1, 0, 2).reshape(-1, nd)  # (face, side) rows
    ev = bounds.factor * vm[1].reshape(2, len(tri), nd).transpose(1, 0, 2).reshape(-1, nd) + bounds.constant
    mabs = np.abs(m)
    b = (v @ m.T).reshape(-1, 2, nd)
    eb = (2.0 * (ev @ mabs.T + (nd + 2) * EPS * (np.abs(v) @ mabs.T))).reshape(-1, 2, nd)
    v, ev = v.reshape(-1, 2, nd), ev.reshape(-1, 2, nd)
    sign = np.where(b[:, 0, 0] > 0, 1.0, -1.0)  # the plus side's sign to test; the minus side must have the other
    want = np.stack([sign, -sign], axis=1)[:, :, None]
    ok = _signed(b, eb, want) & good
    # Inconclusive triangles whose values at the domain points have the wanted signs: subdivide the
    # polynomial (not the mesh) and certify the pieces; a triangle passes when no piece is left open.
    owner = np.flatnonzero(~ok & good & _signed(v, ev, want))
    candidates = owner
    pb, pe, pw = b[owner], eb[owner], want[owner]
    # the four children's coefficients from the parent's in one product: (P * 2, N) @ (N, 4 N)
    s_all = subs.transpose(2, 0, 1).reshape(nd, 4 * nd)
    sa_all = np.abs(s_all)
    for _ in range(levels):
        if not owner.size:
            break
        rows = len(owner)
        b2, e2 = pb.reshape(-1, nd), pe.reshape(-1, nd)
        pe = 2.0 * (e2 @ sa_all + (nd + 2) * EPS * (np.abs(b2) @ sa_all))
        pb = b2 @ s_all
        # (P, 2, 4, N) -> (P, 4, 2, N) -> pieces (4 P, 2, N)
        pb = pb.reshape(rows, 2, 4, nd).transpose(0, 2, 1, 3).reshape(-1, 2, nd)
        pe = pe.reshape(rows, 2, 4, nd).transpose(0, 2, 1, 3).reshape(-1, 2, nd)
        owner, pw = np.repeat(owner, 4), np.repeat(pw, 4, axis=0)
        still = ~_signed(pb, pe, pw)
        pb, pe, pw, owner = pb[still], pe[still], pw[still], owner[still]
    passed = np.ones(len(tri), bool)
    passed[owner] = False
    ok[candidates] = passed[candidates]
    return ok


def _signed(b, eb, want):
    return np.all(b * want - eb > 0, axis=(1, 2))


def vertex_errors(source, bounds, points, radius):
    """Certify distance bounds (N,) from points (N, 3) to the source's surface.

    The bound is ``radius`` where two points within ``radius`` of a point have opposite strict signs of ``f``,
    else ``inf``.
    """
    dirs = np.concatenate([np.eye(3), -np.eye(3)])
    g = source.world_value_gradient(points, value=False)[1].T
    gl = np.linalg.norm(g, axis=1, keepdims=True)
    gn = np.where(gl > 0, g / np.where(gl > 0, gl, 1.0), 0.0)
    cand = np.concatenate([dirs[None].repeat(len(points), 0), gn[:, None], -gn[:, None]], axis=1)  # (N, 8, 3)
    pts = points[:, None, :] + radius[:, None, None] * cand
    affine = source.world_to_object
    coords = affine[:, :3] @ pts.reshape(-1, 3).T + affine[:, 3:]
    vm = source.polynomial.at_coordinates(coords, [0], magnitude=True)
    v = vm[0].reshape(len(points), -1)
    e = (bounds.factor * vm[1] + bounds.constant).reshape(len(points), -1)
    pos = np.any(v - e > 0, axis=1)
    neg = np.any(v + e < 0, axis=1)
    return np.where(pos & neg, radius, np.inf)


def certify_by_vertex(tri, verr, t):
    """Vertex certificate: (F,) bool for triangles (F, 3, 3) with vertex distance bounds ``verr`` (F, 3)."""
    ok = np.zeros(len(tri), bool)
    for k in range(3):
        far = np.maximum(norm(tri[:, (k + 1) % 3] - tri[:, k]), norm(tri[:, (k + 2) % 3] - tri[:, k]))
        ok |= far * (1 + 4 * EPS) + verr[:, k] <= t
    return ok
