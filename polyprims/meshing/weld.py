"""Welding: vertices on one grid node merged (per sheet where that pinches), pinches nudged apart, slivers flipped."""

import numpy as np

from ..graphs import connected_components

_NUDGE = 2.0**-40
"""Fraction of its edge (about 1e-12, at least 4 ulps) by which a vertex is moved off a node where merging
at the node would pinch."""


def weld(vertices, faces, keys, flags, nudge, n_nodes, *, reach=None):
    """Merge vertices with equal keys and drop the triangles that collapse.

    Merging at a node is exact and usually harmless (caps at box edges, a plane through nodes). Where
    it would make the mesh non-manifold (a singular point on a node: two sheets sharing a vertex or an
    edge), the node's vertices are merged per sheet instead: vertices that share a triangle (which
    collapses) go together, so each sheet keeps one vertex exactly at the node and no triangle spans
    two sheets. Only a sheet that would still pinch has its vertices kept apart, each moved ``reach``
    (world units; default ``_NUDGE`` of its edge) off the node towards the edge's other end. The mesher
    passes ``2^-30`` of the box: the triangles between those vertices then stay well above manifold3d's
    tolerance, and next to a singular point, where ``f`` grows quadratically, ``f`` there is still within
    float64 rounding of zero (such vertices count as ill-conditioned, not as errors).
    Returns (vertices, faces, flags, number of nudged vertices); nudged vertices get the flag 4.
    """
    vertices = vertices.copy()
    keys = keys.copy()
    nudged = 0
    per_sheet = False
    for _ in range(4):
        v, f, fl, bad, rep = _merge(vertices, faces, keys, flags, n_nodes)
        if not bad.size:
            break
        members = np.isin(rep, bad)
        if not per_sheet:
            per_sheet = True
            keys[members] = -1 - _sheets(faces, rep, members)[members]  # negative keys: shared, one per sheet
            continue
        split = members & np.any(nudge != 0, axis=1)
        if not split.any():
            break
        step = nudge[split]
        if reach is None:
            step = _NUDGE * step
        else:
            step = step * (reach / np.linalg.norm(step, axis=1))[:, None]
        floor = 4 * np.spacing(np.abs(vertices[split])) * np.sign(step)
        vertices[split] += np.where(np.abs(step) >= np.abs(floor), step, floor)
        keys[split] = n_nodes + len(keys) + np.arange(int(split.sum()))  # unique, not on a node any more
        nudge = np.where(split[:, None], 0.0, nudge)
        flags = np.where(split, flags | 4, flags).astype(flags.dtype)
        nudged += int(split.sum())
    return v, f, fl, nudged


def project_nudged(vertices, nudged, parts, reach, *, iterations=6):
    """Move nudged vertices (V,) bool back onto the surface, in place, by Newton steps along the gradient.

    A nudged vertex lies ``reach`` from its node along a grid edge; where the surface of ``parts`` (a
    :class:`~.records.LeafParts`) is regular there, it returns to the surface about ``reach`` from the node
    within its sheet. Next to a singular point (where ``f`` is float64 rounding at that distance) the steps
    do not converge and the vertex stays.
    """
    sel = np.flatnonzero(nudged)
    a, b = parts.affine[:, :3], parts.affine[:, 3]
    p = vertices[sel].copy()
    for _ in range(iterations):
        f, g = parts.polynomial.value_and_gradient(p @ a.T + b)
        g = g @ a
        gg = np.einsum("ij,ij->i", g, g)
        with np.errstate(divide="ignore", invalid="ignore"):
            p -= np.where(gg > 0, f / gg, 0.0)[:, None] * g
    f, g = parts.polynomial.value_and_gradient(p @ a.T + b)
    with np.errstate(divide="ignore", invalid="ignore"):
        on = np.abs(f) <= 2.0**-10 * reach * np.linalg.norm(g @ a, axis=1)
    good = on & np.isfinite(p).all(axis=1) & (np.linalg.norm(p - vertices[sel], axis=1) <= 2 * reach)
    vertices[sel[good]] = p[good]


def _sheets(faces, rep, members):
    """Label (V,) grouping the ``members`` (V,) bool of merge groups by the triangles they share.

    Two members of one group (same ``rep``) in one triangle are joined; labels of non-members are
    meaningless.
    """
    f = faces[members[faces].sum(axis=1) >= 2]
    pairs = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    pairs = pairs[members[pairs].all(axis=1) & (rep[pairs[:, 0]] == rep[pairs[:, 1]])]
    return connected_components(len(rep), pairs)[1]


def _merge(vertices, faces, keys, flags, n_nodes):
    """One welding pass; also returns the merged groups (by representative vertex) that are not manifold.

    Only vertices on nodes (keys below ``n_nodes``, negative ones for nodes merged per sheet) share keys,
    so only they are grouped (a small sort); every other vertex keeps its own id. Returns (vertices, faces,
    flags, bad representatives, rep (V,): each input vertex's representative input vertex).
    """
    nv = len(keys)
    rep = np.arange(nv)
    shared = np.flatnonzero(keys < n_nodes)
    uk, first, inverse = np.unique(keys[shared], return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    counts = np.bincount(inverse, minlength=len(uk))
    rep[shared] = shared[first][inverse]
    bad = np.zeros(0, np.int64)
    if np.all(counts == 1):
        return vertices, faces, flags, bad, rep
    member = np.zeros(nv, bool)  # vertices of groups with more than one member
    member[shared[counts[inverse] > 1]] = True
    touch = member[faces].any(axis=1)
    local = rep[faces[touch]]
    local = local[(local[:, 0] != local[:, 1]) & (local[:, 1] != local[:, 2]) & (local[:, 2] != local[:, 0])]
    local = _drop_opposite_pairs(local)
    merged = np.zeros(nv, bool)
    merged[shared[first][counts > 1]] = True
    bad = _non_manifold_vertices(local, merged, nv) if len(local) else bad
    f = np.concatenate([faces[~touch], local])
    used = np.zeros(nv, bool)
    used[f.ravel()] = True
    remap = np.cumsum(used) - 1
    return vertices[used], remap[f], flags[used], bad, rep


def _non_manifold_vertices(faces, candidate, nv):
    """Candidate vertices on a directed edge used twice or whose link is not one cycle (a pinch)."""
    bad = np.zeros(nv, bool)
    e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    key = e[:, 0] * nv + e[:, 1]
    order = np.sort(key)
    dup = order[1:][order[1:] == order[:-1]]
    if dup.size:
        bad[dup // nv] = True
        bad[dup % nv] = True
    # link of each candidate vertex: for a face (v, b, c) the link edge b-c; one cycle when manifold
    corners = np.concatenate([faces, faces[:, [1, 2, 0]], faces[:, [2, 0, 1]]])
    corners = corners[candidate[corners[:, 0]]]
    if corners.size:
        ends = np.concatenate([corners[:, 0] * nv + corners[:, 1], corners[:, 0] * nv + corners[:, 2]])
        ids, inv = np.unique(ends, return_inverse=True)
        inv = inv.ravel()
        m = len(corners)
        _, label = connected_components(len(ids), np.stack([inv[:m], inv[m:]], axis=1))
        owner = ids // nv
        pairs = np.unique(np.stack([owner, label], axis=1), axis=0)
        parts = np.bincount(pairs[:, 0], minlength=nv)
        bad |= parts > 1
    return np.flatnonzero(bad & candidate)


def flip_slivers(vertices, faces, at_node, *, rounds=4):
    """Remove zero-area triangles (three vertices on one grid line, after a nudge) by edge flips.

    A sliver (u, w, m) whose middle vertex m lies on its longest edge u-w is flipped with the triangle
    across u-w, (w, u, c), into (u, c, m) and (c, w, m); skipped where the edge m-c already exists.
    Slivers are rare (singular points on nodes) and only triangles with a corner that was on a node
    (``at_node``, (V,) bool) can be one, so the loop runs over them only.
    Returns (faces, number of flips).
    """
    flips = 0
    for _ in range(rounds):
        near = np.flatnonzero(at_node[faces].any(axis=1))  # only these can have collinear corners
        v = vertices[faces[near]]
        area2 = np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
        slivers = near[area2 == 0]
        if not slivers.size:
            break
        faces = faces.copy()
        nv = len(vertices)
        e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        lookup = dict(zip((e[:, 0] * nv + e[:, 1]).tolist(), np.repeat(np.arange(len(faces)), 3).tolist(), strict=True))
        done = set()
        for t in slivers.tolist():
            if t in done:
                continue
            tri = faces[t]
            length = [np.linalg.norm(vertices[tri[(k + 1) % 3]] - vertices[tri[k]]) for k in range(3)]
            k = int(np.argmax(length))
            u, w, m = int(tri[k]), int(tri[(k + 1) % 3]), int(tri[(k + 2) % 3])
            t2 = lookup.get(w * nv + u)
            if t2 is None or t2 in done:
                continue
            c = [int(q) for q in faces[t2] if q not in (u, w)]
            if len(c) != 1 or (m * nv + c[0]) in lookup or (c[0] * nv + m) in lookup:
                continue
            c = c[0]
            faces[t] = (u, c, m)
            faces[t2] = (c, w, m)
            done.update((t, t2))
            flips += 1
        if not done:
            break
    return faces, flips


def _drop_opposite_pairs(faces):
    """Remove pairs of triangles on the same three vertices (welding can fold a fin onto itself)."""
    if not len(faces):
        return faces
    s = np.sort(faces, axis=1)
    _, inv, counts = np.unique(s, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    dup = counts[inv] > 1
    if not dup.any():
        return faces
    return faces[~dup]
