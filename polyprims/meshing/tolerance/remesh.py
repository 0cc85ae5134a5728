"""Isotropic remeshing of a coarse exact-vertex mesh towards a field of target edge lengths, on the exact surface.

Botsch and Kobbelt's loop (split long edges, collapse short ones, flip, smooth tangentially), with every new or
moved vertex put onto the exact surface (:class:`~.surface.Surfaces`) instead of a reference mesh, and the
target lengths graded as in Dunyach et al. Each operation is one batched pass:

- :func:`split_long`: edges longer than 4/3 in the metric, at their projected midpoints;
- :func:`collapse_short`: edges shorter than 4/5 in the metric, into the end that stays (so no vertex leaves the
  surface), when the link condition holds, no face turns over or becomes a sliver and no edge grows beyond 4/3;
  collapses run on disjoint one-rings;
- :func:`flip_delaunay`: Delaunay flips (angles measured in the metric) between faces of one support that turn
  no face over;
- :func:`smooth`: vertices of one support towards the density-weighted centroid of their faces (the metric's
  area density; a centroid does not depend on the metric otherwise), tangentially, then onto the surface;
  moves that turn a face over are undone.

Lengths are measured in a per-vertex metric ``M`` (3, 3) (an edge in the mean of its ends' metrics): a
unit-length equilateral triangle of the metric is the target triangle (:func:`.sizing.curvature_metric`), so
the triangles come out long along directions of low curvature.

Vertices of two supports (creases, cap boundaries) move only by collapses along their crease; vertices of
three or more (where creases meet a box face) never move.

References
----------
M. Botsch, L. Kobbelt, "A remeshing approach to multiresolution modeling", SGP 2004.
M. Dunyach, D. Vanderhaeghe, L. Barthe, M. Botsch, "Adaptive remeshing for real-time mesh deformation",
Eurographics 2013 (short papers).
"""

import numpy as np

from ...meshdata import vertex_sources
from . import edges as E
from .geometry import circumcentres, cross, dot, norm, unit

__all__ = ["Mesh", "split_long", "collapse_short", "flip_delaunay", "smooth", "project_midpoints"]


class Mesh:
    """The mutable arrays of a mesh being remeshed: vertices, faces, support per face, and its edge table."""

    def __init__(self, vertices, faces, support):
        self.vertices = vertices
        self.faces = faces
        self.support = support
        self.edges = E.build(faces, len(vertices))

    def rebuild(self):
        """Rebuild the edge table after an edit that does not keep it."""
        self.edges = E.build(self.faces, len(self.vertices))

    def face_normals(self, rows=None):
        """Unnormalised face normals (twice the area), (F, 3)."""
        t = self.vertices[self.faces if rows is None else self.faces[rows]]
        return cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])

    def classes(self):
        """Per vertex: 0 on one support, 1 on two (a crease or a cap boundary), 2 on three or more; and (lo, hi)."""
        lo, hi, third = vertex_sources(len(self.vertices), self.faces, self.support)
        cls = np.where(third, 2, np.where(lo != hi, 1, 0))
        return cls, lo, hi

    def compact(self):
        """Drop vertex rows no face uses; returns the old -> new id map (-1 for dropped)."""
        used = np.zeros(len(self.vertices), bool)
        used[self.faces.ravel()] = True
        remap = np.cumsum(used) - 1
        remap[~used] = -1
        self.vertices = self.vertices[used]
        self.faces = remap[self.faces]
        self.rebuild()
        return remap


def project_midpoints(mesh, surfaces, rows):
    """Midpoints of edges ``rows`` put onto their supports: (points (N, 3), ok (N,), signed sagitta (N,)).

    The sagitta is the move along the edge's mean face normal. A projection counts where it moved the midpoint
    by at most half the edge, on one surface mostly across the faces (:meth:`Surfaces.project`), and did not
    land within a fiftieth of the edge of either face's corners (next to singular points, where it would make
    a zero-length edge).
    """
    ed = mesh.edges
    a, b = mesh.vertices[ed.ends[rows, 0]], mesh.vertices[ed.ends[rows, 1]]
    mid = 0.5 * (a + b)
    f = ed.half[rows] // 3
    s1, s2 = mesh.support[f[:, 0]], mesh.support[f[:, 1]]
    lo, hi = np.minimum(s1, s2), np.maximum(s1, s2)
    if 2 * len(rows) > len(mesh.faces):  # many edges: each face's normal once
        fn = unit(mesh.face_normals())
        direction = unit(fn[f[:, 0]] + fn[f[:, 1]])
    else:
        direction = unit(unit(mesh.face_normals(f[:, 0])) + unit(mesh.face_normals(f[:, 1])))
    reach = 0.5 * norm(b - a)
    out = mid.copy()
    ok = np.zeros(len(rows), bool)
    pair = lo * np.int64(1 << 20) + hi
    for key in np.unique(pair).tolist():
        sel = np.flatnonzero(pair == key) if len(rows) and pair.min() != pair.max() else np.arange(len(rows))
        q, good = surfaces.project(int(lo[sel[0]]), int(hi[sel[0]]), mid[sel].T, direction[sel].T, reach[sel])
        out[sel] = q.T
        ok[sel] = good
    c = mesh.vertices[E.opposite(mesh.faces, ed.half[rows, 0])]
    d = mesh.vertices[E.opposite(mesh.faces, ed.half[rows, 1])]
    near = np.minimum(np.minimum(norm(out - a), norm(out - b)), np.minimum(norm(out - c), norm(out - d)))
    ok &= near > 0.04 * reach
    out[~ok] = mid[~ok]
    return out, ok, dot(out - mid, direction)


def split_at(mesh, rows, points):
    """Split edges ``rows`` at ``points`` (N, 3), the edge table updated.

    Returns (parent face (F,), the rows of the new faces, which of those are closures); see :func:`.edges.split`.
    """
    nv = len(mesh.vertices)
    new_vertex = np.full(len(mesh.edges), -1, np.int64)
    new_vertex[rows] = nv + np.arange(len(rows))
    mesh.vertices = np.concatenate([mesh.vertices, points])
    v = mesh.vertices

    def lengths2(u, w):
        d = v[u] - v[w]
        return dot(d, d)

    faces, parent, changed, closure = E.split(mesh.faces, mesh.edges, rows, new_vertex, lengths2, len(v))
    mesh.faces = faces
    mesh.support = np.concatenate([mesh.support, mesh.support[parent[len(mesh.support) :]]])
    return parent, changed, closure


def metric_lengths(vertices, a, b, metric):
    """Lengths (N,) of the segments from vertex ``a`` to ``b`` in the mean of their metrics (V, 3, 3)."""
    d = vertices[b] - vertices[a]
    m = metric[a] + metric[b]
    return np.sqrt(0.5 * np.maximum(np.einsum("ni,nij,nj->n", d, m, d), 0.0))


def split_long(mesh, surfaces, metric, *, frozen=None, factor=4.0 / 3.0):
    """Split the edges longer than ``factor`` in the metric (V, 3, 3), none at a ``frozen`` vertex.

    Returns the ends (N, 2) of the edges split, in the order of the new vertices.
    """
    ed = mesh.edges
    long = metric_lengths(mesh.vertices, ed.ends[:, 0], ed.ends[:, 1], metric) > factor
    if frozen is not None:
        long &= ~(frozen[ed.ends[:, 0]] | frozen[ed.ends[:, 1]])
    rows = np.flatnonzero(long)
    if not rows.size:
        return np.zeros((0, 2), np.int64)
    points, ok, _ = project_midpoints(mesh, surfaces, rows)
    rows, points = rows[ok], points[ok]
    ends = ed.ends[rows].copy()
    if rows.size:
        n_faces = len(mesh.faces)
        parent, changed, _ = split_at(mesh, rows, points)
        order = E.appended_order(n_faces, parent, changed)
        mesh.faces, mesh.support = mesh.faces[order], mesh.support[order]
        mesh.rebuild()
    return ends


def _csr(keys, n):
    """Order and row starts grouping the indices of ``keys`` (ints in 0 .. n-1) by key."""
    order = np.argsort(keys, kind="stable")
    starts = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(keys, minlength=n), out=starts[1:])
    return order, starts


def _expand(starts, rows):
    """For each of ``rows`` its range ``starts[r] .. starts[r + 1]``: (owner position, index into the order)."""
    counts = starts[rows + 1] - starts[rows]
    owner = np.repeat(np.arange(len(rows)), counts)
    offset = np.arange(owner.size) - np.repeat(np.cumsum(counts) - counts, counts)
    return owner, starts[rows][owner] + offset


def collapse_short(mesh, metric, *, frozen=None, factor=0.8, grow=4.0 / 3.0, min_quality=0.05):
    """Collapse the edges shorter than ``factor`` in the metric (V, 3, 3) (module docstring); returns how many.

    No edge at a ``frozen`` vertex collapses.
    """
    ed = mesh.edges
    v, faces = mesh.vertices, mesh.faces
    length = metric_lengths(v, ed.ends[:, 0], ed.ends[:, 1], metric)
    short = length < factor
    if frozen is not None:
        short &= ~(frozen[ed.ends[:, 0]] | frozen[ed.ends[:, 1]])
    cand = np.flatnonzero(short)
    if not cand.size:
        return 0
    cls, lo, hi = mesh.classes()
    a, b = ed.ends[cand, 0], ed.ends[cand, 1]
    crease_edge = mesh.support[ed.half[cand, 0] // 3] != mesh.support[ed.half[cand, 1] // 3]

    def allowed(x, y):
        same_pair = (lo[x] == lo[y]) & (hi[x] == hi[y])
        along = crease_edge & ((cls[y] == 2) | ((cls[y] == 1) & same_pair))
        return (cls[x] == 0) | ((cls[x] == 1) & along)

    a_goes = allowed(a, b)
    b_goes = ~a_goes & allowed(b, a)
    keep = a_goes | b_goes
    cand, a, b, a_goes = cand[keep], a[keep], b[keep], a_goes[keep]
    x = np.where(a_goes, a, b)  # removed
    y = np.where(a_goes, b, a)  # stays
    nv = len(v)
    # link condition: x and y share exactly the two vertices opposite the edge
    nbr_order, nbr_starts = _csr(np.concatenate([ed.ends[:, 0], ed.ends[:, 1]]), nv)
    nbr = np.concatenate([ed.ends[:, 1], ed.ends[:, 0]])[nbr_order]
    key_sorted = np.sort(np.minimum(ed.ends[:, 0], ed.ends[:, 1]) * nv + np.maximum(ed.ends[:, 0], ed.ends[:, 1]))
    owner, idx = _expand(nbr_starts, x)
    w = nbr[idx]
    k = np.minimum(w, y[owner]) * nv + np.maximum(w, y[owner])
    pos = np.minimum(np.searchsorted(key_sorted, k), len(key_sorted) - 1)
    common = np.bincount(owner, weights=(key_sorted[pos] == k), minlength=len(x))
    ok = common == 2
    # faces around x: none may turn over or become a sliver, no new edge may grow too long
    face_order, face_starts = _csr(faces.ravel(), nv)
    owner, idx = _expand(face_starts, x)
    fid = face_order[idx] // 3
    tri = faces[fid]
    has_y = (tri == y[owner, None]).any(axis=1)
    owner, fid, tri = owner[~has_y], fid[~has_y], tri[~has_y]
    old = v[tri]
    new = old.copy()
    at_x = tri == x[owner, None]
    new[at_x] = v[y[owner]]
    n_old = cross(old[:, 1] - old[:, 0], old[:, 2] - old[:, 0])
    n_new = cross(new[:, 1] - new[:, 0], new[:, 2] - new[:, 0])
    e2 = np.maximum.reduce([dot(d, d) for d in (new[:, 1] - new[:, 0], new[:, 2] - new[:, 1], new[:, 0] - new[:, 2])])
    area2 = norm(n_new)
    good = (dot(n_new, n_old) > 0.3 * area2 * norm(n_old)) & (area2 > min_quality * e2)
    others = tri[~at_x].reshape(-1, 2)  # the two corners of each face besides x
    yy = y[owner]
    good &= metric_lengths(v, yy, others[:, 0], metric) < grow
    good &= metric_lengths(v, yy, others[:, 1], metric) < grow
    ok &= np.bincount(owner, weights=~good, minlength=len(x)) == 0
    cand, x, y = cand[ok], x[ok], y[ok]
    if not cand.size:
        return 0
    # disjoint closed one-rings of the removed vertices: each claims the corners of the faces around it
    owner, idx = _expand(face_starts, x)
    claimed = faces[face_order[idx] // 3].ravel()
    owner3 = np.repeat(owner, 3)
    priority = 1.0 - length[cand]
    win = _greedy(claimed, owner3, priority, nv)
    chosen, y = cand[win], y[win]
    keep_end = (ed.ends[chosen, 1] == y).astype(np.int64)
    mesh.faces, alive = E.collapse(faces, ed, chosen, keep_end)
    mesh.support = mesh.support[alive]
    mesh.rebuild()
    return len(chosen)


def _greedy(claimed, owner, priority, n, *, passes=4):
    """Items with pairwise disjoint claims, chosen by priority: (N,) bool.

    Item ``owner[i]`` claims resource ``claimed[i]``. Each pass takes the items that are the best at every
    resource they claim among the items still open, then closes the items that claim a resource taken.
    """
    count = len(priority)
    rank = np.empty(count, np.int64)
    rank[np.argsort(-priority, kind="stable")] = np.arange(count)  # 0 is the best
    chosen = np.zeros(count, bool)
    open_ = np.ones(count, bool)
    taken = np.zeros(n, bool)
    for _ in range(passes):
        live = open_[owner]
        if not live.any():
            break
        best = np.full(n, count, np.int64)
        np.minimum.at(best, claimed[live], rank[owner[live]])
        lost = np.bincount(owner[live], weights=best[claimed[live]] != rank[owner[live]], minlength=count)
        win = open_ & (lost == 0)
        chosen |= win
        taken[claimed[win[owner]]] = True
        open_ &= ~win
        open_ &= np.bincount(owner, weights=taken[claimed], minlength=count) == 0
    return chosen


def flip_delaunay(
    mesh, *, metric=None, surfaces=None, deviation=0.0, rounds=4, candidates=None, max_turn=0.8, flipped=None
):
    """Delaunay flips between faces of one support whose normals differ by less than ``arccos(max_turn)``.

    The angles are measured in ``metric`` (V, 3, 3; the mean of the quad's four corners), Euclidean without.
    With ``surfaces``, a flip must also keep the two faces' predicted deviation within ``deviation`` or the old
    faces' (:func:`_no_worse`): on a fine mesh without a metric, that keeps flips from turning long triangles
    across a direction of high curvature. ``candidates`` (edge ids) limits the first round (later rounds look at
    the edges of the faces just changed). ``flipped`` (F,) bool, if given, is set where a face changed. Returns
    the number of flips.
    """
    total = 0
    faces, ed, v = mesh.faces, mesh.edges, mesh.vertices
    nv = np.int64(len(v))
    for _ in range(rounds):
        rows = np.arange(len(ed)) if candidates is None else np.asarray(candidates, dtype=np.int64)
        h0, h1 = ed.half[rows, 0], ed.half[rows, 1]
        same = mesh.support[h0 // 3] == mesh.support[h1 // 3]
        rows, h0, h1 = rows[same], h0[same], h1[same]
        if not rows.size:
            break
        fl = faces.ravel()
        a, b = fl[h0], fl[E.next_half(h0)]
        c, d = E.opposite(faces, h0), E.opposite(faces, h1)
        va, vb, vc, vd = v[a], v[b], v[c], v[d]
        u, w, p, z = va - vc, vb - vc, va - vd, vb - vd
        if metric is None:
            uu, ww, uw, pp, zz, pz = dot(u, u), dot(w, w), dot(u, w), dot(p, p), dot(z, z), dot(p, z)
        else:
            m = metric[a] + metric[b] + metric[c] + metric[d]
            mu, mw = np.einsum("nij,nj->ni", m, u), np.einsum("nij,nj->ni", m, w)
            mp, mz = np.einsum("nij,nj->ni", m, p), np.einsum("nij,nj->ni", m, z)
            uu, ww, uw, pp, zz, pz = dot(u, mu), dot(w, mw), dot(u, mw), dot(p, mp), dot(z, mz), dot(p, mz)
        sc = np.sqrt(np.maximum(uu * ww - uw * uw, 0.0))
        sd = np.sqrt(np.maximum(pp * zz - pz * pz, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            gain = -(sc * pz + uw * sd) / np.sqrt(uu * ww * pp * zz)
        keep = np.isfinite(gain) & (gain > 1e-9) & (c != d)
        rows, gain, a, b, c, d = rows[keep], gain[keep], a[keep], b[keep], c[keep], d[keep]
        va, vb, vc, vd = va[keep], vb[keep], vc[keep], vd[keep]
        n0, n1 = unit(cross(vb - va, vc - va)), unit(cross(va - vb, vd - vb))
        m0, m1 = cross(vd - va, vc - va), cross(vb - vd, vc - vd)
        u0, u1 = unit(m0), unit(m1)
        mean = n0 + n1
        ok = (dot(n0, n1) > max_turn) & (dot(u0, mean) > 0) & (dot(u1, mean) > 0) & (dot(u0, u1) > max_turn)
        ok &= (dot(m0, m0) > 0) & (dot(m1, m1) > 0)
        rows, gain, c, d = rows[ok], gain[ok], c[ok], d[ok]
        if surfaces is not None and rows.size:
            keep = _no_worse(mesh, surfaces, rows, c, d, deviation)
            rows, gain, c, d = rows[keep], gain[keep], c[keep], d[keep]
        if not rows.size:
            break
        # the new edge c-d must not exist already: look among the edges at the c's
        at_c = np.zeros(len(v), bool)
        at_c[c] = True
        near = ed.ends[at_c[ed.ends[:, 0]] | at_c[ed.ends[:, 1]]]
        keys = np.sort(np.minimum(near[:, 0], near[:, 1]) * nv + np.maximum(near[:, 0], near[:, 1]))
        k = np.minimum(c, d) * nv + np.maximum(c, d)
        pos = np.minimum(np.searchsorted(keys, k), len(keys) - 1)
        fresh = keys[pos] != k
        rows, gain, k = rows[fresh], gain[fresh], k[fresh]
        take = E.independent(ed.half[rows] // 3, gain, len(faces))
        rows, k = rows[take], k[take]
        _, first = np.unique(k, return_index=True)  # two flips making the same edge: keep one
        rows = rows[np.sort(first)]
        if not rows.size:
            break
        E.flip(faces, ed, rows)
        total += len(rows)
        touched = ed.half[rows].ravel() // 3
        if flipped is not None:
            flipped[touched] = True
        candidates = np.unique(ed.of_half.reshape(-1, 3)[touched].ravel())
    return total


def _crease_moves(mesh, surfaces, cls, weight):
    """Move crease vertices (two supports) along their crease: returns (vertices (N,), new points (N, 3)).

    A vertex with exactly two crease edges moves towards the midpoint of its two crease neighbours and onto both
    supports; the others stay.
    """
    ed = mesh.edges
    sup = mesh.support[ed.half // 3]
    crease = np.flatnonzero(sup[:, 0] != sup[:, 1])
    if not crease.size:
        return np.zeros(0, np.int64), np.zeros((0, 3))
    ends = ed.ends[crease]
    nv = len(mesh.vertices)
    count = np.bincount(ends.ravel(), minlength=nv)
    v = mesh.vertices
    acc = np.zeros((nv, 3))
    for k in range(3):
        acc[:, k] = np.bincount(ends[:, 0], weights=v[ends[:, 1], k], minlength=nv) + np.bincount(
            ends[:, 1], weights=v[ends[:, 0], k], minlength=nv
        )
    idx = np.flatnonzero((cls == 1) & (count == 2))
    if not idx.size:
        return idx, np.zeros((0, 3))
    start = v[idx] + weight * (0.5 * acc[idx] - v[idx])
    reach = 2.0 * norm(start - v[idx]) + 1e-9 * surfaces.size
    lo = np.minimum(sup[:, 0], sup[:, 1])
    hi = np.maximum(sup[:, 0], sup[:, 1])
    pair_lo = np.zeros(nv, np.int64)
    pair_hi = np.zeros(nv, np.int64)
    pair_lo[ends.ravel()] = np.repeat(lo[crease], 2)
    pair_hi[ends.ravel()] = np.repeat(hi[crease], 2)
    out = start.copy()
    ok = np.zeros(len(idx), bool)
    key = pair_lo[idx] * np.int64(1 << 20) + pair_hi[idx]
    for k in np.unique(key).tolist():
        sel = np.flatnonzero(key == k)
        a, b = int(pair_lo[idx[sel[0]]]), int(pair_hi[idx[sel[0]]])
        q, good = surfaces.project(a, b, start[sel].T, np.zeros((3, len(sel))), reach[sel])
        out[sel] = q.T
        ok[sel] = good
    return idx[ok], out[ok]


def _no_worse(mesh, surfaces, rows, c, d, limit):
    """(N,) bool: flipping edges ``rows`` to ``c - d`` keeps the two faces' predicted deviation within ``limit``.

    Or within the old faces' (:func:`.sizing.deviation_from_sagittas` from the sagittas of the five edges).
    """
    from .sizing import deviation_from_sagittas

    ed = mesh.edges
    h0, h1 = ed.half[rows, 0], ed.half[rows, 1]
    nxt = E.next_half
    bc, ca = ed.of_half[nxt(h0)], ed.of_half[nxt(nxt(h0))]
    ad, db = ed.of_half[nxt(h1)], ed.of_half[nxt(nxt(h1))]
    outer = np.unique(np.concatenate([bc, ca, ad, db, rows]))
    _, ok, sag = project_midpoints(mesh, surfaces, outer)
    sag = np.where(ok, sag, _HUGE)
    at = lambda e: sag[np.searchsorted(outer, e)]  # noqa: E731
    v = mesh.vertices
    mid = 0.5 * (v[c] + v[d])
    s = mesh.support[h0 // 3]
    new = np.full(len(rows), _HUGE)
    for sup in np.unique(s).tolist():
        sel = np.flatnonzero(s == sup)
        if sup >= surfaces.n_sources:
            new[sel] = 0.0
            continue
        direction = unit(unit(mesh.face_normals(h0[sel] // 3)) + unit(mesh.face_normals(h1[sel] // 3)))
        q, good = surfaces.project(sup, sup, mid[sel].T, direction.T, 0.5 * norm(v[c[sel]] - v[d[sel]]))
        new[sel] = np.where(good, dot(q.T - mid[sel], direction), _HUGE)
    old_dev = np.maximum(
        deviation_from_sagittas(np.stack([at(rows), at(bc), at(ca)], 1)),
        deviation_from_sagittas(np.stack([at(rows), at(ad), at(db)], 1)),
    )
    new_dev = np.maximum(
        deviation_from_sagittas(np.stack([at(ad), new, at(ca)], 1)),
        deviation_from_sagittas(np.stack([at(db), at(bc), new], 1)),
    )
    return (new_dev < _HUGE) & (new_dev <= np.maximum(np.where(old_dev < _HUGE, old_dev, 0.0), limit))


_HUGE = 1e30
"""Stands for the sagitta of an edge whose midpoint could not be projected."""


def smooth(mesh, surfaces, density, *, weight=0.5, odt=False, frozen=None, face_weight=None):
    """One round of tangential smoothing with projection (module docstring); returns the number of vertices moved.

    ``density`` (V,) weights the faces' centroids (with their areas): the metric's area density. ``odt`` moves
    towards the weighted mean of the faces' circumcentres instead (optimal Delaunay triangulation smoothing,
    which shapes the triangles themselves). ``frozen`` vertices stay. ``face_weight`` (F,) multiplies the
    faces' weights (larger ones pull harder, so shrink).
    """
    v, faces = mesh.vertices, mesh.faces
    nv = len(v)
    cls, lo, _ = mesh.classes()
    tri = v[faces]
    fn = cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = norm(fn)
    w = area * density[faces].mean(axis=1)
    w = np.repeat(w if face_weight is None else w * face_weight, 3)
    fv = faces.ravel()
    cen = circumcentres(tri) if odt else tri.mean(axis=1)
    wsum = np.bincount(fv, weights=w, minlength=nv)
    free = (cls == 0) & (wsum > 0)
    if frozen is not None:
        cls = np.where(frozen, 3, cls)
        free &= ~frozen
    free = np.flatnonzero(free)
    if not free.size:
        return 0
    acc = np.stack([np.bincount(fv, weights=w * np.repeat(cen[:, k], 3), minlength=nv)[free] for k in range(3)], 1)
    normal = unit(np.stack([np.bincount(fv, weights=np.repeat(fn[:, k], 3), minlength=nv)[free] for k in range(3)], 1))
    step = acc / wsum[free, None] - v[free]
    step -= dot(step, normal)[:, None] * normal
    start = v[free] + weight * step
    moved = start.copy()
    ok = np.zeros(len(free), bool)
    reach = 2.0 * norm(step) + 1e-9 * surfaces.size
    own = lo[free]
    for s in np.unique(own).tolist():
        sel = np.flatnonzero(own == s) if own.min() != own.max() else np.arange(len(free))
        if s >= surfaces.n_sources:  # inside a cap: the plane holds the moved point exactly
            axis, value = surfaces.planes[s - surfaces.n_sources]
            moved[sel, int(axis)] = value
            ok[sel] = True
            continue
        q, good = surfaces.project(s, s, start[sel].T, normal[sel].T, reach[sel])
        moved[sel] = q.T
        ok[sel] = good
    free, moved = free[ok], moved[ok]
    along, target = _crease_moves(mesh, surfaces, cls, weight)
    free, moved = np.concatenate([free, along]), np.concatenate([moved, target])
    old = v[free].copy()
    v[free] = moved
    for _ in range(3):  # undo moves that turned a face over or made a sliver
        t2 = v[faces]
        n2 = cross(t2[:, 1] - t2[:, 0], t2[:, 2] - t2[:, 0])
        bad = dot(n2, fn) <= 0.2 * norm(n2) * area
        if not bad.any():
            break
        touch = np.zeros(nv, bool)
        touch[faces[bad].ravel()] = True
        back = touch[free]
        if not back.any():
            break
        v[free[back]] = old[back]
    return int(np.any(v[free] != old, axis=1).sum())
