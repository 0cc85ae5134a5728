"""One round of each remeshing operation on an :class:`~polyprims.adaptive.state.AdaptiveMesh`.

- :func:`split_edges`: split the chosen edges at their midpoints projected onto the edge's supports (the
  surface of its faces, or the intersection of two supports at creases and cap boundaries); the sagittas of
  the children are predicted (a quarter of the parent's for halves and for inner edges parallel to a parent
  edge, unknown for the others);
- :func:`measure_sagittas`: project the midpoints of the edges whose sagitta is unknown;
- :func:`flip_edges`: Delaunay flips (sum of the opposite angles above pi) between faces of one support that
  turn no face over and create no existing edge;
- :func:`smooth`: tangential smoothing of the vertices that lie on one support only, towards the area-weighted
  centroid of their faces, re-projected onto the surface (kept in the plane inside caps); moves that turn a
  face over are undone.
"""

import numpy as np

from . import topology
from .geometry import cross, dot, norm, unit

_NAN = np.nan


def edge_supports(state, et):
    """Supports (s1, s2) of each edge's two faces (s2 = s1 on border edges)."""
    s1 = state.support[et.f0]
    f1 = et.f1
    s2 = np.where(f1 >= 0, state.support[np.maximum(f1, 0)], s1)
    return s1, s2


def project_midpoints(state, supports, et, rows):
    """Midpoints of edges ``rows`` projected onto their supports: (points (N, 3), ok (N,), distance (N,)).

    A projection counts only where it moved the midpoint by at most half the edge, and on one surface mostly
    across the edge's faces (:meth:`Supports.project`): near singular points Newton's method drifts along the
    surface towards the singular set, which would make slivers; and it must not land on a corner of either
    face (within a hundredth of the edge), which would make a zero-length edge.
    """
    a, b = state.vertices[et.a[rows]], state.vertices[et.b[rows]]
    mid = 0.5 * (a + b)
    s1, s2 = edge_supports(state, et)
    s1, s2 = s1[rows], s2[rows]
    lo, hi = np.minimum(s1, s2), np.maximum(s1, s2)
    n0 = state.face_normals(et.f0[rows])
    f1 = et.f1[rows]
    n1 = np.where((f1 >= 0)[:, None], state.face_normals(np.maximum(f1, 0)), n0)
    direction = unit(unit(n0) + unit(n1))
    reach = 0.5 * norm(b - a)
    out = mid.copy()
    ok = np.zeros(len(rows), bool)
    pair = lo * np.int64(1 << 20) + hi
    for key in np.unique(pair).tolist():
        sel = np.flatnonzero(pair == key)
        q, good = supports.project(int(lo[sel[0]]), int(hi[sel[0]]), mid[sel].T, direction[sel].T, reach[sel])
        out[sel] = q.T
        ok[sel] = good
    # a projection onto a singular point can land on a corner of the edge's faces (a zero-length edge)
    h1 = et.h1[rows]
    c = state.vertices[topology.opposite(state.faces, et.h0[rows])]
    d = state.vertices[topology.opposite(state.faces, np.where(h1 >= 0, h1, et.h0[rows]))]
    near = np.minimum(np.minimum(norm(out - a), norm(out - b)), np.minimum(norm(out - c), norm(out - d)))
    ok &= near > 0.02 * reach
    out[~ok] = mid[~ok]
    return out, ok, norm(out - mid)


def edge_lengths(state, et):
    """Length of every edge (E,)."""
    return norm(state.vertices[et.b] - state.vertices[et.a])


def measure_sagittas(state, supports, et):
    """Fill unknown sagittas (per half-edge) by projecting the midpoints; returns the edge sagittas (E,)."""
    hs = state.sagitta.ravel()
    s = np.full(len(et.a), _NAN)
    s0 = hs[et.h0]
    s1 = np.where(et.h1 >= 0, hs[np.maximum(et.h1, 0)], s0)
    s[:] = np.fmax(s0, s1)
    unknown = np.flatnonzero(np.isnan(s0) | np.isnan(s1))
    if unknown.size:
        _, ok, dist = project_midpoints(state, supports, et, unknown)
        s[unknown] = np.where(ok, dist, np.inf)
    hs[et.h0] = s
    hs[np.maximum(et.h1, 0)[et.h1 >= 0]] = s[et.h1 >= 0]
    return s


def split_edges(state, supports, et, rows, *, unprojected=None):
    """Split edges ``rows`` at their projected midpoints.

    Returns (number of edges split, (F,) bool mask of the new faces from faces with one or two split edges,
    the irregular children that flips should look at).

    Edges whose midpoint cannot be projected are left as they are (their sagitta becomes infinite so that the
    refine phase does not try them again); those longer than ``unprojected`` (a length) are split at the plain
    midpoint of the chord instead (which changes no triangle's shape; the certificate phase uses it next to
    singular points, where no line through the midpoint may meet the surface nearby, so that refinement can
    still close in). The vertices so made are counted in ``state.unprojected``.
    """
    if not len(rows):
        return 0, np.zeros(len(state.faces), bool)
    pts, ok, _ = project_midpoints(state, supports, et, rows)
    if unprojected is not None:
        chord = ~ok & (norm(state.vertices[et.b[rows]] - state.vertices[et.a[rows]]) > unprojected)
        state.unprojected += int(chord.sum())
        ok |= chord
    bad = rows[~ok]
    if bad.size:
        hs = state.sagitta.ravel()
        hs[et.h0[bad]] = np.inf
        h1 = et.h1[bad]
        hs[h1[h1 >= 0]] = np.inf
    rows, pts = rows[ok], pts[ok]
    rows, pts = _apart(state, et, rows, pts)
    if not len(rows):
        return 0, np.zeros(len(state.faces), bool)
    nv = state.nv
    new_vertex = np.full(len(et.a), -1, np.int64)
    new_vertex[rows] = nv + np.arange(len(rows))
    state.vertices = np.concatenate([state.vertices, pts])
    verts = state.vertices

    def lengths(u, v):
        d = verts[u] - verts[v]
        return np.einsum("ij,ij->i", d, d)

    n_split = (new_vertex[et.of_half].reshape(-1, 3) >= 0).sum(axis=1)
    kept = n_split == 0
    faces, support, sag = _split_with_sagittas(state.faces, state.support, state.sagitta, et, new_vertex, lengths)
    certified = np.zeros(len(faces), bool)
    n0 = int(kept.sum())
    certified[:n0] = state.certified[kept]
    irregular = np.zeros(len(faces), bool)
    irregular[n0 : n0 + 2 * int((n_split == 1).sum()) + 3 * int((n_split == 2).sum())] = True
    state.faces, state.support, state.sagitta, state.certified = faces, support, sag, certified
    return len(rows), irregular


def _apart(state, et, rows, pts):
    """Drop new points that land on another new point of the same face.

    Two midpoints projected onto one singular point would make a zero-length edge: of two closer than a fifth
    of their shorter edge, the later one goes.
    """
    slot = np.full(len(et.a), -1)
    slot[rows] = np.arange(len(rows))
    idx = slot[et.of_half].reshape(-1, 3)
    length = norm(state.vertices[et.b[rows]] - state.vertices[et.a[rows]])
    drop = np.zeros(len(rows), bool)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        both = np.flatnonzero((idx[:, i] >= 0) & (idx[:, j] >= 0))
        p, q = idx[both, i], idx[both, j]
        close = norm(pts[p] - pts[q]) < 0.2 * np.minimum(length[p], length[q])
        drop[np.maximum(p, q)[close]] = True
    return rows[~drop], pts[~drop]


def _split_with_sagittas(faces, support, sagitta, et, new_vertex, lengths):
    """:func:`topology.split` plus the predicted sagittas of the children's half-edges."""
    mid = new_vertex[et.of_half].reshape(-1, 3)
    has = mid >= 0
    n = has.sum(axis=1)
    q = sagitta / 4.0
    out_f, out_s, out_sup = [faces[n == 0]], [sagitta[n == 0]], [support[n == 0]]
    f1 = np.flatnonzero(n == 1)
    if f1.size:
        k = np.argmax(has[f1], axis=1)
        v, m = topology._rotated(faces[f1], k), mid[f1, k]
        s, qq = topology._rotated(sagitta[f1], k), topology._rotated(q[f1], k)
        nan = np.full(len(f1), _NAN)
        out_f.append(
            np.stack([np.stack([v[:, 0], m, v[:, 2]], 1), np.stack([m, v[:, 1], v[:, 2]], 1)], 1).reshape(-1, 3)
        )
        out_s.append(
            np.stack([np.stack([qq[:, 0], nan, s[:, 2]], 1), np.stack([qq[:, 0], s[:, 1], nan], 1)], 1).reshape(-1, 3)
        )
        out_sup.append(np.repeat(support[f1], 2))
    f2 = np.flatnonzero(n == 2)
    if f2.size:
        k = (np.argmin(has[f2], axis=1) + 1) % 3
        v, mm = topology._rotated(faces[f2], k), topology._rotated(mid[f2], k)
        s, qq = topology._rotated(sagitta[f2], k), topology._rotated(q[f2], k)
        m0, m1 = mm[:, 0], mm[:, 1]
        nan = np.full(len(f2), _NAN)
        use_a = lengths(v[:, 0], m1) <= lengths(m0, v[:, 2])
        corner_f = np.stack([m0, v[:, 1], m1], 1)
        corner_s = np.stack([qq[:, 0], qq[:, 1], qq[:, 2]], 1)
        qa_f = [np.stack([v[:, 0], m0, m1], 1), np.stack([v[:, 0], m1, v[:, 2]], 1)]
        qa_s = [np.stack([qq[:, 0], qq[:, 2], nan], 1), np.stack([nan, qq[:, 1], s[:, 2]], 1)]
        qb_f = [np.stack([v[:, 0], m0, v[:, 2]], 1), np.stack([m0, m1, v[:, 2]], 1)]
        qb_s = [np.stack([qq[:, 0], nan, s[:, 2]], 1), np.stack([qq[:, 2], qq[:, 1], nan], 1)]
        w = use_a[:, None]
        kids_f = [corner_f] + [np.where(w, a, b) for a, b in zip(qa_f, qb_f, strict=True)]
        kids_s = [corner_s] + [np.where(w, a, b) for a, b in zip(qa_s, qb_s, strict=True)]
        out_f.append(np.stack(kids_f, 1).reshape(-1, 3))
        out_s.append(np.stack(kids_s, 1).reshape(-1, 3))
        out_sup.append(np.repeat(support[f2], 3))
    f3 = np.flatnonzero(n == 3)
    if f3.size:
        v, m, qq = faces[f3], mid[f3], q[f3]
        kids_f = [
            np.stack([v[:, 0], m[:, 0], m[:, 2]], 1),
            np.stack([m[:, 0], v[:, 1], m[:, 1]], 1),
            np.stack([m[:, 2], m[:, 1], v[:, 2]], 1),
            np.stack([m[:, 0], m[:, 1], m[:, 2]], 1),
        ]
        kids_s = [
            np.stack([qq[:, 0], qq[:, 1], qq[:, 2]], 1),
            np.stack([qq[:, 0], qq[:, 1], qq[:, 2]], 1),
            np.stack([qq[:, 0], qq[:, 1], qq[:, 2]], 1),
            np.stack([qq[:, 2], qq[:, 0], qq[:, 1]], 1),
        ]
        out_f.append(np.stack(kids_f, 1).reshape(-1, 3))
        out_s.append(np.stack(kids_s, 1).reshape(-1, 3))
        out_sup.append(np.repeat(support[f3], 4))
    return np.concatenate(out_f), np.concatenate(out_sup), np.concatenate(out_s)


def flip_edges(state, et, *, edge_mask=None, faces_mask=None, rounds=3, outside=None):
    """Delaunay flips between faces of the same support, updating ``et``; returns the number of flips.

    ``edge_mask`` (E,) or ``faces_mask`` (F,) bool limit the first round's candidates (to those edges, or the
    edges of those faces; all edges when neither is given); later rounds look at the edges of the faces the
    previous round changed. ``outside`` (V,) bool marks vertices that faces beyond ``state`` also use (a
    submesh): an edge between two of them may exist there, so no flip makes one.
    """
    total = 0
    if outside is not None and len(outside) < state.nv:  # vertices added since are inside
        outside = np.concatenate([outside, np.zeros(state.nv - len(outside), bool)])
    for _ in range(rounds):
        h1_all = et.h1
        f0 = et.h0 // 3
        f1 = np.where(h1_all >= 0, h1_all, 0) // 3
        cand = (h1_all >= 0) & (state.support[f0] == state.support[f1])
        if faces_mask is not None:
            cand &= faces_mask[f0] | faces_mask[f1]
        elif edge_mask is not None:
            cand &= edge_mask
            edge_mask = None
        rows = np.flatnonzero(cand)
        if not rows.size:
            break
        h0, h1 = et.h0[rows], h1_all[rows]
        fl = state.faces.ravel()
        a = fl[h0]
        b = fl[3 * (h0 // 3) + (h0 % 3 + 1) % 3]
        c, d = topology.opposite(state.faces, h0), topology.opposite(state.faces, h1)
        va, vb, vc, vd = (state.vertices[x] for x in (a, b, c, d))
        # Delaunay: flip when the angles at c and d sum to more than pi, i.e. sin(alpha_c + alpha_d) < 0,
        # from dot products alone: |u x v| = sqrt(|u|^2 |v|^2 - (u.v)^2)
        u, v, w, z = va - vc, vb - vc, va - vd, vb - vd
        uu, vv, uv, ww, zz, wz = dot(u, u), dot(v, v), dot(u, v), dot(w, w), dot(z, z), dot(w, z)
        sc = np.sqrt(np.maximum(uu * vv - uv * uv, 0.0))
        sd = np.sqrt(np.maximum(ww * zz - wz * wz, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            gain = -(sc * wz + uv * sd) / np.sqrt(uu * vv * ww * zz)
        keep = (gain > 1e-9) & (c != d)
        rows, gain, a, b, c, d = rows[keep], gain[keep], a[keep], b[keep], c[keep], d[keep]
        va, vb, vc, vd = va[keep], vb[keep], vc[keep], vd[keep]
        n_old = unit(cross(vb - va, vc - va)) + unit(cross(va - vb, vd - vb))
        n1 = cross(vd - va, vc - va)
        n2 = cross(vb - vd, vc - vd)
        u1, u2 = unit(n1), unit(n2)
        ok = (dot(u1, n_old) > 0) & (dot(u2, n_old) > 0) & (dot(u1, u2) > 0.5)
        ok &= (dot(n1, n1) > 0) & (dot(n2, n2) > 0)
        rows, gain, c, d = rows[ok], gain[ok], c[ok], d[ok]
        ok = ~et.exists(c, d, state.nv)
        if outside is not None:
            ok &= ~(outside[c] & outside[d])
        rows, gain, c, d = rows[ok], gain[ok], c[ok], d[ok]
        if not rows.size:
            break
        take = topology.independent(np.stack([f0[rows], f1[rows]], 1), gain, len(state.faces))
        rows, c, d = rows[take], c[take], d[take]
        # two flips creating the same new edge: keep one
        key = np.minimum(c, d) * np.int64(state.nv) + np.maximum(c, d)
        _, first = np.unique(key, return_index=True)
        rows = rows[np.sort(first)]
        f0, f1 = _apply_flips(state, et, rows)
        total += len(rows)
        faces_mask = np.zeros(len(state.faces), bool)
        faces_mask[f0] = faces_mask[f1] = True
    return total


def new_edges(state, et):
    """(E,) bool: edges with an unknown sagitta on either half (made by irregular splits or flips)."""
    hs = state.sagitta.ravel()
    h1 = et.h1
    return np.isnan(hs[et.h0]) | ((h1 >= 0) & np.isnan(hs[np.maximum(h1, 0)]))


def _apply_flips(state, et, rows):
    h0, h1 = et.h0[rows], et.h1[rows]
    f0, k0, f1, k1 = h0 // 3, h0 % 3, h1 // 3, h1 % 3
    s = state.sagitta
    s_new0 = np.stack([s[f1, (k1 + 1) % 3], np.full(len(rows), _NAN), s[f0, (k0 + 2) % 3]], 1)
    s_new1 = np.stack([s[f1, (k1 + 2) % 3], s[f0, (k0 + 1) % 3], np.full(len(rows), _NAN)], 1)
    topology.flip(state.faces, et, rows, state.nv)
    s[f0], s[f1] = s_new0, s_new1
    state.certified[f0] = False
    state.certified[f1] = False
    return f0, f1


def vertex_support(state):
    """Per vertex: the support of its faces where they all share one, else -1 (creases, cap boundaries)."""
    nv = state.nv
    fv = state.faces.ravel()
    sup = np.repeat(state.support, 3)
    lo = np.full(nv, np.iinfo(np.int64).max)
    hi = np.full(nv, -1)
    np.minimum.at(lo, fv, sup)
    np.maximum.at(hi, fv, sup)
    return np.where(lo == hi, lo, -1)


def smooth(state, supports, *, weight=0.5):
    """One round of tangential smoothing with re-projection; returns the number of vertices moved."""
    v = state.vertices
    own = vertex_support(state)
    free = own >= 0
    tri = v[state.faces]
    cen = tri.mean(axis=1)
    fn = cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = norm(fn)
    fv = state.faces.ravel()
    w = np.repeat(area, 3)
    acc = np.zeros((state.nv, 3))
    for k in range(3):
        acc[:, k] = np.bincount(fv, weights=w * np.repeat(cen[:, k], 3), minlength=state.nv)
    wsum = np.bincount(fv, weights=w, minlength=state.nv)
    idx = np.flatnonzero(free & (wsum > 0))
    if not idx.size:
        return 0
    target = acc[idx] / wsum[idx, None]
    normal = np.zeros((state.nv, 3))
    for k in range(3):
        normal[:, k] = np.bincount(fv, weights=np.repeat(fn[:, k], 3), minlength=state.nv)
    n = unit(normal[idx])
    step = target - v[idx]
    step -= dot(step, n)[:, None] * n
    start = v[idx] + weight * step
    moved = np.zeros((len(idx), 3))
    ok = np.zeros(len(idx), bool)
    reach = norm(step) + 1e-300
    for s in np.unique(own[idx]).tolist():
        sel = np.flatnonzero(own[idx] == s)
        if s >= supports.n_sources:  # inside a cap: move within its plane, which keeps it exactly
            axis, value = supports.planes[s - supports.n_sources]
            moved[sel] = start[sel]
            moved[sel, int(axis)] = value
            ok[sel] = True
            continue
        q, good = supports.project(s, s, start[sel].T, n[sel].T, 4 * reach[sel] + 1e-9 * supports.size)
        moved[sel] = q.T
        ok[sel] = good
    idx, moved = idx[ok], moved[ok]
    old = v[idx].copy()
    v[idx] = moved
    # undo moves that turned a face over (compared with the face's normal before)
    for _ in range(3):
        tri2 = v[state.faces]
        fn2 = cross(tri2[:, 1] - tri2[:, 0], tri2[:, 2] - tri2[:, 0])
        bad = dot(fn2, fn) <= 0.1 * norm(fn2) * area
        if not bad.any():
            break
        touch = np.zeros(state.nv, bool)
        touch[state.faces[bad].ravel()] = True
        back = touch[idx]
        if not back.any():
            break
        v[idx[back]] = old[back]
    changed = np.zeros(state.nv, bool)
    changed[idx] = np.any(v[idx] != old, axis=1)
    touched = changed[state.faces].any(axis=1)
    state.sagitta[touched] = _NAN
    state.certified[touched] = False
    return int(changed.sum())
