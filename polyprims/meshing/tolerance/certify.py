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
times its side squared). A quadric needs neither: on a triangle its ``f`` is a quadratic patch, whose sign is
decided exactly in closed form (:func:`copositive`), so a face fails only where ``f`` truly lacks the sign.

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
``e_v`` of ``v`` at which ``f`` has opposite strict signs. The same holds for any point ``p`` so certified in
place of a vertex (a node found by Newton's method on the gradient): a triangle whose corners all lie within
``t - e_p`` of ``p`` is within ``t`` (:func:`certify_by_point`), which certifies the neck a manifold mesh must
keep at a node once it is narrow enough, and any small triangle about a surface point next to the centre of
its smallest enclosing ball (:func:`enclosing_centres`).

*Local rounding bound.* :func:`vertex_errors` bounds the rounding of each point with its own gradient bound and
coordinate error (:meth:`SourceBounds.local_constant`) instead of the box's: near the origin of a quartic the
box's bound exceeds what ``f`` grows within ``t / 4`` of a node (Kummer's inner nodes at 1e-5 of the box).
"""

from functools import cache
from itertools import product

import numpy as np

from .geometry import circumcentres, norm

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
        self._polynomial, self._affine = poly, affine

    def local_constant(self, world, coords):
        """Per-point rounding constants (N,): ``constant`` with the gradient bound and coordinate error of each point.

        ``world`` (3, N) are computed world points and ``coords`` (3, N) their computed object coordinates. The
        coordinate error ``delta`` (as for ``constant``, from the point's own sizes) and the gradient bound over
        the cube of half-side ``delta`` about it (:meth:`~polyprims.polynomial.Polynomial.gradient_bound`)
        replace the box's: near the origin of a polynomial of high degree they are orders of magnitude smaller
        (Kummer's inner nodes, where ``f`` grows only quadratically, need it to show its signs).
        """
        a = self._affine
        rows = np.abs(a[:, :3]).sum(axis=1).max()
        delta = 16 * EPS * (np.abs(coords).max(axis=0) + rows * np.abs(world).max(axis=0) + np.abs(a[:, 3]).max())
        grad = self._polynomial.gradient_bound(np.abs(coords) + delta).sum(axis=0)
        return np.minimum(2.0 * grad * delta * (1 + 1e-9), self.constant)


def _local(ids, n):
    """Return the used ids among ``0 .. n-1`` (sorted) and the map from every id to its position (-1 if unused)."""
    used = np.zeros(n, bool)
    used[ids.ravel()] = True
    where = np.cumsum(used) - 1
    return np.flatnonzero(used), where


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
    corners, edge_corners : ndarray
        Local vertex ids of the faces' corners (F, 3) and of the used edges' ends (E_s, 2).
    gather : ndarray (N, F)
        For each lattice point and face its row in the stacked values: the vertex points (V_s), then the edge
        points by step (``n - 1`` blocks of E_s), then the interior points by lattice point (I blocks of F);
        ``inner[p]`` is the interior block of lattice point ``p`` (-1 for points on the boundary), whose rows are
        the faces in order.
    """

    def __init__(self, faces, face_edges, edge_ends, n):
        idx, _, _ = tables(n)
        nf = len(faces)
        self.vertices, vmap = _local(faces, int(max(faces.max(), edge_ends.max())) + 1 if nf else 0)
        self.edges, emap = _local(face_edges, len(edge_ends))
        self.corners = vmap[faces]
        self.edge_corners = vmap[edge_ends[self.edges]]
        eloc = emap[face_edges]
        nv, ne = len(self.vertices), len(self.edges)
        forward = edge_ends[face_edges, 0] == faces  # the edge from corner k is stored from corner k
        inner = np.flatnonzero((idx > 0).all(axis=1))
        self.n, self.n_inner = n, len(inner)
        self.gather = np.zeros((len(idx), nf), np.int64)
        self.inner_block = np.full(len(idx), -1)
        self.inner_block[inner] = np.arange(len(inner))
        for p, (i, j, k) in enumerate(idx.tolist()):
            a = (i, j, k)
            zeros = [c for c in range(3) if a[c] == 0]
            if a.count(n) == 1:  # a corner
                self.gather[p] = self.corners[:, a.index(n)]
            elif len(zeros) == 1:  # on the edge opposite the zero corner: from corner z+1 to z+2
                c = (zeros[0] + 1) % 3  # the edge c -> c+1
                step = a[(c + 1) % 3]  # i/n of the way from corner c
                pos = np.where(forward[:, c], step, n - step) - 1
                self.gather[p] = nv + pos * ne + eloc[:, c]
        self.inner = idx[inner] / n  # (I, 3) barycentrics of the interior points

    @property
    def size(self):
        """Number of domain points of one side."""
        return len(self.vertices) + len(self.edges) * (self.n - 1) + len(self.corners) * self.n_inner

    def evaluate(self, polynomial, corner_points):
        """Values (size,) of ``polynomial`` at the domain points, in the order of ``gather``'s rows.

        ``corner_points`` (3, V_s) are the corners of one side in object space. The points are made and
        evaluated block by block, so that they stay in cache.
        """
        n, nv, ne, nf = self.n, len(self.vertices), len(self.edges), len(self.corners)
        out = np.empty(self.size)

        def value(x):
            return polynomial.at_coordinates(x, [0])[0]

        for c0 in range(0, nv, _POINTS):
            out[c0 : min(c0 + _POINTS, nv)] = value(corner_points[:, c0 : c0 + _POINTS])
        for c0 in range(0, ne, _POINTS):
            ends = self.edge_corners[c0 : c0 + _POINTS]
            a = np.take(corner_points, ends[:, 0], axis=1)  # np.take: several times faster than [:, idx]
            d = np.take(corner_points, ends[:, 1], axis=1) - a
            for i in range(1, n):
                start = nv + (i - 1) * ne + c0
                out[start : start + len(ends)] = value(a + d * (i / n))
        base = nv + ne * (n - 1)
        for c0 in range(0, nf if self.n_inner else 0, _POINTS):
            cor = self.corners[c0 : c0 + _POINTS]
            a = np.take(corner_points, cor[:, 0], axis=1)
            d1, d2 = (np.take(corner_points, cor[:, k], axis=1) - a for k in (1, 2))
            for j, w in enumerate(self.inner):
                start = base + j * nf + c0
                out[start : start + len(cor)] = value(a + d1 * w[1] + d2 * w[2])
        return out

    def values(self, flat, start, stop):
        """Values (N, stop - start) of faces ``start .. stop`` gathered from one side's values ``flat``."""
        nd = len(self.gather)
        out = np.empty((nd, stop - start))
        base = len(self.vertices) + len(self.edges) * (self.n - 1)
        nf = len(self.corners)
        for p in range(nd):
            j = self.inner_block[p]
            if j < 0:
                out[p] = flat[self.gather[p, start:stop]]
            else:
                out[p] = flat[base + j * nf + start : base + j * nf + stop]
        return out


def certify_faces(vertices, faces, face_edges, edge_ends, surfaces, s, bounds, t, *, levels=3):
    """Offset certificate (module docstring) of the faces of source ``s``: (F,) bool.

    The first pass shares domain points between faces and uses one rounding constant for the box; the faces it
    leaves are redone face by face with per-point rounding bounds and up to ``levels`` subdivisions, unless
    they fail with no rounding bound at all.
    """
    n = bounds.degree
    _, m, _ = tables(n)
    nd = m.shape[0]
    lay = Layout(faces, face_edges, edge_ends, n)
    p = vertices[lay.vertices].T.copy()
    _, g = surfaces.value_gradient(s, p)
    gl = np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
    offset = np.where(gl > 0, t * (1.0 - 64 * EPS) / np.where(gl > 0, gl, 1.0), 0.0) * g  # (3, V_s)
    poly = surfaces.sources[s].polynomial
    sides = [lay.evaluate(poly, surfaces.object_coordinates(s, p + sign * offset)) for sign in (1.0, -1.0)]
    nf = len(faces)
    ok = (gl[lay.corners] > 0).all(axis=1)
    row_norm = np.abs(m).sum(axis=1).max()
    hopeless = np.zeros(nf, bool)  # failing even where nothing is off: no rounding bound can certify them
    for c0 in range(0, nf, _BLOCK):  # blocks of faces that stay in cache
        c1 = min(c0 + _BLOCK, nf)
        v = np.empty((nd, 2, c1 - c0))
        v[:, 0], v[:, 1] = lay.values(sides[0], c0, c1), lay.values(sides[1], c0, c1)
        b = (m @ v.reshape(nd, -1)).reshape(nd, 2, -1)
        e = 2.0 * row_norm * (bounds.global_error + (nd + 2) * EPS * np.abs(v).max(axis=0))  # (2, C)
        good = _subdivided(b, e, levels)
        ok[c0:c1] &= good
        bad = np.flatnonzero(~good)
        hopeless[c0 + bad] = ~_subdivided(b[:, :, bad], np.zeros((2, len(bad))), levels)
    redo = np.flatnonzero(~ok & ~hopeless & (gl[lay.corners] > 0).all(axis=1))
    if redo.size:
        corners = vertices[faces[redo]]
        off = offset.T[lay.corners[redo]]
        for c0 in range(0, len(redo), _CHUNK):
            sl = slice(c0, c0 + _CHUNK)
            ok[redo[sl]] = _precise(surfaces, s, bounds, corners[sl] + off[sl], corners[sl] - off[sl], levels)
    return ok


_BLOCK = 1 << 14
"""Faces a block of the first pass."""

_POINTS = 1 << 13
"""Domain points made and evaluated at a time."""


def _subdivided(b, e, levels):
    """Sign test on Bernstein nets ``b`` (N, 2, F) with error bounds ``e`` (2, F), subdividing what is inconclusive.

    A face passes when its nets have the wanted signs (positive on side 0, negative on side 1) beyond their
    bounds, or, after up to ``levels`` subdivisions into four, every piece of each side does. The subdivision
    matrices' rows are convex combinations, so a child's coefficients are off by at most the parent's bound plus
    the rounding of the product, ``2 (N + 2) eps max |b|``. Each side is subdivided on its own (a convex part
    of the surface is close on one side only). A quadric's nets (six coefficients) are decided by
    :func:`copositive` instead, exactly.
    """
    nd = b.shape[0]
    if nd == 6:  # quadrics: an exact test, no subdivision
        return copositive(b[:, 0], e[0]) & copositive(-b[:, 1], e[1])
    ok = np.ones(b.shape[2], bool)
    stack = tables(_degree_of(nd))[2].reshape(4 * nd, nd)  # the four children's coefficients in one product
    for side, sign in ((0, 1.0), (1, -1.0)):
        net = b[:, side] * sign  # wanted: positive
        bound = e[side]
        fail = net.min(axis=0) <= bound
        owner = np.flatnonzero(fail)
        pb, pe = net[:, owner], bound[owner]
        for _ in range(levels):
            if not owner.size:
                break
            pe = pe + 2.0 * (nd + 2) * EPS * np.abs(pb).max(axis=0)
            kids = (stack @ pb).reshape(4, nd, -1)
            still = kids.min(axis=1) <= pe  # (4, P)
            which, cols = np.nonzero(still)
            pb, pe, owner = kids[which, :, cols].T, pe[cols], owner[cols]
        ok[owner] = False
    return ok


def copositive(net, bound):
    """Tell where quadratic Bezier triangles exceed ``bound`` everywhere: (F,) bool, exactly up to rounding.

    Parameters
    ----------
    net : ndarray (6, F)
        Bernstein coefficients of degree 2 in the order of ``tables(2)``: ``b200, b110, b101, b020, b011, b002``.
    bound : ndarray (F,)
        What each coefficient may be off by.

    Notes
    -----
    The patch is ``l^T B l`` on the simplex of barycentrics ``l``, ``B`` the symmetric matrix of the net
    (``B_ii`` the corner coefficients, ``B_ij`` the edge ones). Since the Bernstein basis sums to one, the patch
    exceeds ``bound`` everywhere when ``B - bound`` (every entry lowered) is strictly copositive, which for a 3x3
    matrix has a closed form (Hadeler 1983; Chang and Sederberg 1994): positive diagonal, ``c_ij = B_ij +
    sqrt(B_ii B_jj) > 0`` for every pair, and ``sqrt(B_00 B_11 B_22) + B_01 sqrt(B_22) + B_02 sqrt(B_11) +
    B_12 sqrt(B_00) + sqrt(2 c_01 c_02 c_12) > 0``. Each of these sums is asked to exceed its own rounding
    error, 16 eps times the sum of its terms' magnitudes (each term is a few roundings off). Unlike the sign of
    the net, the test is not pessimistic: a convex patch whose minimum lies inside the triangle passes without
    subdivision.

    Examples
    --------
    >>> import numpy as np
    >>> corners_one_edge_low = np.array([[1.0], [-0.9], [1.0], [1.0], [1.0], [1.0]])  # min 0.05 at the edge middle
    >>> copositive(corners_one_edge_low, np.zeros(1)), copositive(corners_one_edge_low, np.array([0.1]))
    (array([ True]), array([False]))
    """
    a = net - bound
    d0, o01, o02, d1, o12, d2 = a
    tol = 16 * EPS
    ok = (d0 > 0) & (d1 > 0) & (d2 > 0)
    r0, r1, r2 = (np.sqrt(np.maximum(d, 0.0)) for d in (d0, d1, d2))
    pairs = [(o01, r0 * r1), (o02, r0 * r2), (o12, r1 * r2)]
    c01, c02, c12 = (o + r for o, r in pairs)
    for (o, r), c in zip(pairs, (c01, c02, c12), strict=True):
        ok &= c > tol * (np.abs(o) + r)
    terms = [r0 * r1 * r2, o01 * r2, o02 * r1, o12 * r0, np.sqrt(2.0 * np.maximum(c01 * c02 * c12, 0.0))]
    ok &= sum(terms) > tol * sum(np.abs(x) for x in terms)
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
    eb = (2.0 * (ev @ mabs.T + (nd + 2) * EPS * (np.abs(v) @ mabs.T))).reshape(-1, 2, nd).max(axis=2)
    return _subdivided(b.transpose(2, 1, 0).copy(), eb.T.copy(), levels)


def vertex_errors(surfaces, s, bounds, points, radius):
    """Certify distance bounds (N,) from points (N, 3) to the surface of source ``s``.

    The bound is ``radius`` where two points within ``radius`` of a point have opposite strict signs of ``f``
    (beyond their rounding bounds), else ``inf``. The points tried are the 26 neighbours of a cube around the
    point and the two along the gradient: at a node (no gradient) a cone's two signs lie apart in some of them.
    """
    g = surfaces.value_gradient(s, points.T)[1].T
    gl = np.linalg.norm(g, axis=1, keepdims=True)
    gn = np.where(gl > 0, g / np.where(gl > 0, gl, 1.0), 0.0)
    cand = np.concatenate([_AROUND[None].repeat(len(points), 0), gn[:, None], -gn[:, None]], axis=1)  # (N, 28, 3)
    pts = (points[:, None, :] + radius[:, None, None] * cand).reshape(-1, 3).T
    coords = surfaces.object_coordinates(s, pts)
    vm = surfaces.sources[s].polynomial.at_coordinates(coords, [0], magnitude=True)
    v = vm[0].reshape(len(points), -1)
    e = (bounds.factor * vm[1] + bounds.local_constant(pts, coords)).reshape(len(points), -1)
    pos = np.any(v - e > 0, axis=1)
    neg = np.any(v + e < 0, axis=1)
    return np.where(pos & neg, radius, np.inf)


_AROUND = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if i or j or k], float)
_AROUND /= np.linalg.norm(_AROUND, axis=1, keepdims=True)


def certify_by_vertex(tri, verr, t):
    """Vertex certificate: (F,) bool for triangles (F, 3, 3) with vertex distance bounds ``verr`` (F, 3)."""
    ok = np.zeros(len(tri), bool)
    for k in range(3):
        far = np.maximum(norm(tri[:, (k + 1) % 3] - tri[:, k]), norm(tri[:, (k + 2) % 3] - tri[:, k]))
        ok |= far * (1 + 4 * EPS) + verr[:, k] <= t
    return ok


def certify_by_point(tri, points, perr, t):
    """Point certificate (module docstring): (F,) bool for triangles (F, 3, 3), points (F, 3) within ``perr`` (F,).

    The farthest point of a triangle from ``p`` is one of its corners.
    """
    far = norm(tri - points[:, None, :]).max(axis=1)
    return far * (1 + 4 * EPS) + perr <= t


def enclosing_centres(tri):
    """Centres (F, 3) of the smallest balls that hold triangles (F, 3, 3).

    The circumcentre of an acute triangle, the midpoint of the longest edge of the others (right, obtuse or
    degenerate).
    """
    cc = circumcentres(tri)
    side = norm(tri - tri[:, [1, 2, 0]])  # edge k -> k+1
    longest = np.argmax(side, axis=1)
    rows = np.arange(len(tri))
    mid = 0.5 * (tri[rows, longest] + tri[rows, (longest + 1) % 3])
    s2 = np.sort(side, axis=1) ** 2
    obtuse = s2[:, 2] >= s2[:, 0] + s2[:, 1]
    out = np.where(obtuse[:, None], mid, cc)
    return np.where(np.isfinite(out).all(axis=1)[:, None], out, tri.mean(axis=1))
