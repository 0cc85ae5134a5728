"""Welding: vertices on the same grid node merged, pinches kept apart by a nudge, zero-area slivers flipped."""

import numpy as np

from ..graphs import connected_components

_NUDGE = 2.0**-40
"""Fraction of its edge (about 1e-12, at least 4 ulps) by which a vertex is moved off a node where merging
at the node would pinch."""


def weld(vertices, faces, keys, flags, nudge, n_nodes):
    """Merge vertices with equal keys and drop the triangles that collapse.

    Merging at a node is exact and usually harmless (caps at box edges, a plane through nodes). Where
    it would make the mesh non-manifold (a singular point on a node: two sheets sharing a vertex or an
    edge), the vertices of that node are kept apart instead, each moved ``_NUDGE`` of its edge off the
    node towards the edge's other end (a vertex error of about 1e-12 of the step).
    Returns (vertices, faces, flags, number of nudged vertices).
    """
    vertices = vertices.copy()
    keys = keys.copy()
    nudged = 0
    for _ in range(3):
        v, f, fl, bad, rep = _merge(vertices, faces, keys, flags, n_nodes)
        if not bad.size:
            break
        split = np.isin(rep, bad) & np.any(nudge != 0, axis=1)
        if not split.any():
            break
        step = nudge[split]
        floor = 4 * np.spacing(np.abs(vertices[split])) * np.sign(step)
        step = np.where(np.abs(_NUDGE * step) >= np.abs(floor), _NUDGE * step, floor)
        vertices[split] += step
        keys[split] = n_nodes + len(keys) + np.arange(int(split.sum()))  # unique, not on a node any more
        nudge = np.where(split[:, None], 0.0, nudge)
        nudged += int(split.sum())
    return v, f, fl, nudged


def _merge(vertices, faces, keys, flags, n_nodes):
    """One welding pass; also returns the merged groups (by representative vertex) that are not manifold.

    Only vertices on nodes (keys below ``n_nodes``) share keys, so only they are grouped (a small sort);
    every other vertex keeps its own id. Returns (vertices, faces, flags, bad representatives,
    rep (V,): each input vertex's representative input vertex).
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
