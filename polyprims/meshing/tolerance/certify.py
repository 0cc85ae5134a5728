"""Certificates that every point of a triangle lies within ``t`` of the surface it stands for.

*Offset certificate.* Let ``N_i`` be the unit normals (exact unit gradients of ``f``) at the corners ``v_i`` of a
triangle ``T``, and ``T+``, ``T-`` the triangles with corners ``v_i + t N_i`` and ``v_i - t N_i``. The point of
``T`` at barycentric ``l`` and the points of ``T+`` and ``T-`` at the same ``l`` are ``p`` and ``p +- t n(l)``
with ``n(l) = sum l_i N_i``, ``|n(l)| <= 1``. If ``f > 0`` on all of ``T+`` and ``f < 0`` on all of ``T-``, the
segment between them crosses the surface, so ``p`` is within ``t |n(l)| <= t`` of it. ``f`` on ``T+-``, as a
function of ``l``, is a bivariate polynomial of degree ``n`` (the source's degree); its Bernstein-Bezier
coefficients are a fixed linear map ``M`` of its values at the ``(n+1)(n+2)/2`` domain points (the lattice
``l = (i, j, k) / n``), and all of one sign imply that sign on the whole triangle. Neighbouring triangles share
the corners and edges of ``T+-`` (the normals are per vertex), so the values at vertex and edge domain points
are computed once and gathered per face: 4 evaluations a triangle for a quadric instead of 12, 16 for a quartic
instead of 30. Where the coefficients are inconclusive, the polynomial (not the mesh) is subdivided into four
by exact de Casteljau matrices once or twice: the control net converges to the values quadratically (one
level takes a quadric triangle from ``h < 4 t`` to ``h < 5.3 t`` of the exact ``h < 6 t``, ``h`` its curvature
times its side squared).

*Rounding.* ``M`` and the subdivision matrices are computed exactly over the rationals (python-flint) and
rounded once. A first pass bounds every value's error by one constant for the box (``sum |c_t| R^|e_t|`` for
the largest object-space coordinate ``R``) and every coefficient's by the row norm of ``|M|``; the triangles it
does not certify are redone with per-point bounds: a value at a computed domain point differs from ``f`` at
the exact one by its evaluation error (at most ``2 (deg + terms + 4) eps`` times ``sum |c_t| |m_t|``, the
magnitude row of :meth:`polyprims.polynomial.Polynomial.at_coordinates`) plus ``G delta``, ``delta`` bounding
the coordinate error of the computed points and ``G`` the gradient of ``f`` over the box. Those bounds are
carried through the matrix products (``|M| e + (N + 2) eps |M| |v|``, doubled) and a coefficient counts only
when its sign holds beyond its bound. The offset used is ``t (1 - 64 eps)``, which covers the rounding of the
corners ``v_i +- t N_i`` and of ``|N_i|``.

*Vertex certificate.* A tiny triangle near a singular point, where ``f`` has no strict sign on either offset (a
cone's other nappe), is within ``t`` when a vertex ``v`` is within ``e_v`` of the surface and every point of the
triangle within ``t - e_v`` of ``v`` (the longest edge from ``v``). ``e_v`` is certified by two points within
``e_v`` of ``v`` at which ``f`` has opposite strict signs.
"""

from functools import cache
from itertools import product

import numpy as np

from .geometry import norm

EPS = np.finfo(float).eps
_CHUNK = 1 << 14  # faces a block of the precise pass


@cache
def tables(n):
    """Bernstein tables for degree ``n``.

    Returns
    -------
    idx : ndarray (N, 3) of int
        The lattice ``(i, j, k)``, ``i + j + k = n`` (barycentric domain points ``idx / n``).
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
        return flint.fmpq_mat(
            [
                [
                    flint.fmpq(fact[n], fact[i] * fact[j] * fact[k]) * lam[0] ** i * lam[1] ** j * lam[2] ** k
                    for i, j, k in idx
                ]
                for lam in points
            ]
        )

    dom = [tuple(flint.fmpq(c, n) for c in e) for e in idx]
    m = basis_matrix(dom).inv()
    half = flint.fmpq(1, 2)
    corners = [[flint.fmpq(int(a == c)) for a in range(3)] for c in range(3)]
    mids = [[(half if a in (p, q) else flint.fmpq(0)) for a in range(3)] for p, q in ((0, 1), (1, 2), (2, 0))]
    # children in parent barycentrics: corner triangles at v0, v1, v2 and the middle one
    kids = [
        (corners[0], mids[0], mids[2]),
        (mids[0], corners[1], mids[1]),
        (mids[2], mids[1], corners[2]),
        (mids[0], mids[1], mids[2]),
    ]
    subs = []
    for k0, k1, k2 in kids:
        pts = [tuple(lam[0] * k0[a] + lam[1] * k1[a] + lam[2] * k2[a] for a in range(3)) for lam in dom]
        subs.append(_to_float(m * basis_matrix(pts)))
    return np.array(idx, dtype=np.int64), _to_float(m), np.stack(subs)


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


class Layout:
    """Where each domain point of the faces of one support comes from: a shared vertex, edge or the face itself.

    Parameters
    ----------
    faces : ndarray (F, 3)
        The faces (global vertex ids).
    face_edges : ndarray (F, 3)
        Edge id of each face's edge ``k -> k+1``.
    edge_ends : ndarray (E, 2)
        Ends of every edge (global ids).
    n : int
        The degree.

    Attributes
    ----------
    vertices, edges : ndarray
        The global vertex and edge ids used (local ids are positions in these).
    gather : ndarray (F, N)
        For each face and lattice point its row in the stacked values ``[vertex points, edge points (E_s, n-1),
        interior points (F, I)]``.
    """

    def __init__(self, faces, face_edges, edge_ends, n):
        idx, _, _ = tables(n)
        nf = len(faces)
        self.vertices, vloc = np.unique(faces.ravel(), return_inverse=True)
        vloc = vloc.reshape(nf, 3)
        self.edges, eloc = np.unique(face_edges.ravel(), return_inverse=True)
        eloc = eloc.reshape(nf, 3)
        nv, ne = len(self.vertices), len(self.edges)
        forward = edge_ends[face_edges, 0] == faces  # the edge from corner k is stored from corner k
        inner = np.flatnonzero((idx > 0).all(axis=1))
        self.n, self.n_inner = n, len(inner)
        gather = np.empty((nf, len(idx)), np.int64)
        for p, (i, j, k) in enumerate(idx.tolist()):
            a = (i, j, k)
            zeros = [c for c in range(3) if a[c] == 0]
            if a.count(n) == 1:  # a corner
                gather[:, p] = vloc[:, a.index(n)]
            elif len(zeros) == 1:  # on the edge opposite the zero corner: from corner z+1 to z+2
                c = (zeros[0] + 1) % 3  # the edge c -> c+1
                step = a[(c + 1) % 3]  # i/n of the way from corner c
                pos = np.where(forward[:, c], step, n - step) - 1
                gather[:, p] = nv + eloc[:, c] * (n - 1) + pos
            else:
                gather[:, p] = nv + ne * (n - 1) + np.arange(nf) * len(inner) + int(np.searchsorted(inner, p))
        self.gather = gather
        self.inner = idx[inner] / n  # (I, 3) barycentrics of the interior points

    def points(self, corner_points, edge_ends_local, face_corners):
        """Domain points (3, R) in the order of ``gather``'s rows, for one offset side.

        ``corner_points`` (V_s, 3) per used vertex; ``edge_ends_local`` (E_s, 2) local vertex ids of the used
        edges; ``face_corners`` (F, 3) local vertex ids of the faces.
        """
        n = self.n
        u = np.arange(1, n) / n
        a, b = corner_points[edge_ends_local[:, 0]], corner_points[edge_ends_local[:, 1]]
        on_edges = (a[:, None, :] * (1.0 - u)[None, :, None] + b[:, None, :] * u[None, :, None]).reshape(-1, 3)
        parts = [corner_points, on_edges]
        if self.n_inner:
            c = corner_points[face_corners]  # (F, 3, 3)
            parts.append(np.einsum("ik,fkd->fid", self.inner, c).reshape(-1, 3))
        return np.concatenate(parts).T


def certify_faces(vertices, faces, face_edges, edge_ends, surfaces, s, bounds, t, *, levels=3):
    """Offset certificate (module docstring) of the faces of source ``s``: (F,) bool.

    The first pass shares domain points between faces and uses one rounding constant for the box; the faces it
    leaves are redone face by face with per-point rounding bounds and up to ``levels`` subdivisions.
    """
    n = bounds.degree
    _, m, _ = tables(n)
    nd = m.shape[0]
    lay = Layout(faces, face_edges, edge_ends, n)
    vloc = np.searchsorted(lay.vertices, faces)
    eloc_ends = np.searchsorted(lay.vertices, edge_ends[lay.edges])
    p = vertices[lay.vertices].T.copy()
    _, g = surfaces.value_gradient(s, p)
    gl = np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
    offset = np.where(gl > 0, t * (1.0 - 64 * EPS) / np.where(gl > 0, gl, 1.0), 0.0) * g  # (3, V_s)
    plus = lay.points((p + offset).T, eloc_ends, vloc)
    minus = lay.points((p - offset).T, eloc_ends, vloc)
    rows = plus.shape[1]
    values = surfaces.value(s, np.concatenate([plus, minus], axis=1))
    v = np.stack([values[:rows][lay.gather], values[rows:][lay.gather]])  # (2, F, N)
    b = (v @ m.T).transpose(1, 0, 2)  # (F, 2, N)
    row_norm = np.abs(m).sum(axis=1).max()
    eb = 2.0 * row_norm * (bounds.global_error + (nd + 2) * EPS * np.abs(v).max(axis=2))  # (2, F)
    eb = np.broadcast_to(eb.T[:, :, None], b.shape)
    good = (gl[vloc] > 0).all(axis=1)
    ok = good & _subdivided(b, eb, levels)
    redo = np.flatnonzero(~ok & good)
    if redo.size:
        corners = vertices[faces[redo]]
        off = offset.T[vloc[redo]]
        for c0 in range(0, len(redo), _CHUNK):
            sl = slice(c0, c0 + _CHUNK)
            ok[redo[sl]] = _precise(surfaces, s, bounds, corners[sl] + off[sl], corners[sl] - off[sl], levels)
    return ok


_WANT = np.array([1.0, -1.0])[None, :, None]  # f > 0 on T+, f < 0 on T-


def _subdivided(b, eb, levels):
    """Sign test on Bernstein nets ``b`` (F, 2, N) with error bounds ``eb``, subdividing what is inconclusive.

    A face passes when its nets have the wanted signs beyond their bounds, or, after up to ``levels``
    subdivisions into four, every piece does (the values at the domain points must have the wanted signs for
    a subdivision to be tried: otherwise the sign is wrong, not unproven).
    """
    nd = b.shape[2]
    ok = _signed(b, eb, _WANT)
    subs = tables(_degree_of(nd))[2]
    owner = np.flatnonzero(~ok)
    if not owner.size or not levels:
        return ok
    candidates = owner
    pb, pe = b[owner], eb[owner]
    s_all = subs.transpose(2, 0, 1).reshape(nd, 4 * nd)  # the four children's coefficients in one product
    sa_all = np.abs(s_all)
    for _ in range(levels):
        if not owner.size:
            break
        count = len(owner)
        b2, e2 = pb.reshape(-1, nd), pe.reshape(-1, nd)
        pe = 2.0 * (e2 @ sa_all + (nd + 2) * EPS * (np.abs(b2) @ sa_all))
        pb = b2 @ s_all
        pb = pb.reshape(count, 2, 4, nd).transpose(0, 2, 1, 3).reshape(-1, 2, nd)
        pe = pe.reshape(count, 2, 4, nd).transpose(0, 2, 1, 3).reshape(-1, 2, nd)
        owner = np.repeat(owner, 4)
        still = ~_signed(pb, pe, _WANT)
        pb, pe, owner = pb[still], pe[still], owner[still]
    passed = np.ones(len(b), bool)
    passed[owner] = False
    ok[candidates] = passed[candidates]
    return ok


def _degree_of(nd):
    """Return the degree ``n`` that has ``(n + 1)(n + 2) / 2 = nd`` domain points."""
    return int(round((np.sqrt(8 * nd + 1) - 3) / 2))


def _precise(surfaces, s, bounds, plus, minus, levels):
    """Per-face certificate with per-point rounding bounds and subdivision: (F,) bool for corners (F, 3, 3)."""
    idx, m, _ = tables(bounds.degree)
    nd = len(idx)
    lam = idx / bounds.degree
    pts = np.stack([np.einsum("pk,fkd->fpd", lam, c) for c in (plus, minus)])  # (2, F, N, 3)
    coords = surfaces.object_coordinates(s, pts.reshape(-1, 3).T)
    vm = surfaces.sources[s].polynomial.at_coordinates(coords, [0], magnitude=True)
    nf = plus.shape[0]
    v = vm[0].reshape(2, nf, nd).transpose(1, 0, 2).reshape(-1, nd)  # (face, side) rows
    ev = (bounds.factor * vm[1] + bounds.constant).reshape(2, nf, nd).transpose(1, 0, 2).reshape(-1, nd)
    mabs = np.abs(m)
    b = (v @ m.T).reshape(-1, 2, nd)
    eb = (2.0 * (ev @ mabs.T + (nd + 2) * EPS * (np.abs(v) @ mabs.T))).reshape(-1, 2, nd)
    return _subdivided(b, eb, levels)


def _signed(b, eb, want):
    return np.all(b * want - eb > 0, axis=(1, 2))


def vertex_errors(surfaces, s, bounds, points, radius):
    """Certify distance bounds (N,) from points (N, 3) to the surface of source ``s``.

    The bound is ``radius`` where two points within ``radius`` of a point have opposite strict signs of ``f``,
    else ``inf``.
    """
    dirs = np.concatenate([np.eye(3), -np.eye(3)])
    g = surfaces.value_gradient(s, points.T)[1].T
    gl = np.linalg.norm(g, axis=1, keepdims=True)
    gn = np.where(gl > 0, g / np.where(gl > 0, gl, 1.0), 0.0)
    cand = np.concatenate([dirs[None].repeat(len(points), 0), gn[:, None], -gn[:, None]], axis=1)  # (N, 8, 3)
    pts = points[:, None, :] + radius[:, None, None] * cand
    coords = surfaces.object_coordinates(s, pts.reshape(-1, 3).T)
    vm = surfaces.sources[s].polynomial.at_coordinates(coords, [0], magnitude=True)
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
