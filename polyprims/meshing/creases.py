"""Creases of a boolean result: vertices moved onto both exact surfaces, and the crease edges found."""

import numpy as np

from .normals import touches


def crease_half_edges(faces, face_source, owner, crease, seam):
    """Return the edges between faces of different sources, found from the faces with seam corners only.

    They are half-edge ids ``3 * face + k`` (the edge from corner ``k`` to corner ``k + 1``), one or both halves
    of each.

    Every such edge has a face with a seam corner (a corner whose face's source differs from the vertex
    owner's): at either end, one of its two faces disagrees with the owner. So the candidates are the
    half-edges of those faces between two crease vertices; a candidate's twin is either among them, or in
    a face without seam corners, whose source is then the owner's of the shared vertex.
    """
    if not len(seam):
        return np.zeros(0, np.int64)
    cand = np.unique(seam // 3)
    tail, head = faces[cand], faces[cand][:, [1, 2, 0]]
    rows, k = np.nonzero(crease[tail] & crease[head])
    f, a, b = cand[rows], tail[rows, k], head[rows, k]
    n = np.int64(len(crease))
    key = a * n + b
    order = np.argsort(key)
    pos = np.minimum(np.searchsorted(key[order], b * n + a), len(key) - 1)
    found = key[order][pos] == b * n + a
    other = np.where(found, face_source[f[order[pos]]], face_source[owner[a]])
    keep = other != face_source[f]
    return 3 * f[keep] + k[keep]


def snap_creases(vertices, faces, sources, lo, hi, third, *, max_move, iterations=4):
    """Move the vertices where two primitives' surfaces meet onto both surfaces, in place.

    manifold3d cuts one faceted surface with the other, so a crease vertex lies on both meshes but on
    neither exact surface (off by up to the chordal error), and the crease zigzags at the facet scale.
    Minimum-norm Gauss-Newton steps on ``(f1, f2) = 0`` move it onto the true intersection curve.
    A move is kept only where it converged (both ``|f|/|grad f|`` below 1e-9 of ``max_move``) and stayed
    shorter than ``max_move`` (a grid step) and turned no triangle over; vertices touching a box face
    or three sources are left. ``lo``, ``hi`` and ``third`` are :func:`polyprims.meshdata.vertex_sources`.

    Returns
    -------
    ndarray of int64
        The vertices that moved.
    """
    crease = np.flatnonzero((lo != hi) & (lo >= 0) & ~third)
    if not crease.size:
        return crease
    original = vertices.copy()
    moved = []
    for s1, s2 in np.unique(np.stack([lo[crease], hi[crease]], axis=1), axis=0).tolist():
        idx = crease[(lo[crease] == s1) & (hi[crease] == s2)]
        start = vertices[idx].T
        p = start.copy()  # (3, n), the layout world_value_gradient works in
        for step in range(iterations + 1):
            f1, g1 = sources[s1].world_value_gradient(p.T)
            f2, g2 = sources[s2].world_value_gradient(p.T)
            a, b, c = (np.einsum("ij,ij->j", u, v) for u, v in ((g1, g1), (g1, g2), (g2, g2)))
            tol = (1e-9 * max_move) ** 2
            converged = (f1 * f1 <= tol * a) & (f2 * f2 <= tol * c)
            if step == iterations or converged.all():
                break
            det = a * c - b * b
            ok = det > 1e-12 * a * c  # surfaces not tangent there
            inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
            p = p - ((c * f1 - b * f2) * inv) * g1 - ((a * f2 - b * f1) * inv) * g2
        good = converged & (np.linalg.norm(p - start, axis=0) < max_move) & np.isfinite(p).all(axis=0)
        vertices[idx[good]] = p[:, good].T
        moved.append(idx[good])
    moved = np.concatenate(moved)
    return moved[~_undo_flips(vertices, faces, original, moved)] if len(moved) else moved


def _undo_flips(vertices, faces, original, index):
    """Put back moved vertices (``index``) of triangles that a move turned over (slivers at a crease).

    Returns which of ``index`` went back.
    """
    moved = np.zeros(len(vertices), bool)
    moved[index] = True
    near = faces[touches(moved, faces)]  # only triangles with a moved corner can have turned over

    def normals(v):
        t = np.take(v, near, axis=0)
        return np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])

    before = normals(original)
    undone = np.zeros(len(vertices), bool)
    for _ in range(4):
        flipped = np.einsum("ij,ij->i", normals(vertices), before) <= 0
        back = np.unique(near[flipped])
        back = back[(vertices[back] != original[back]).any(axis=1)]
        if not len(back):
            break
        vertices[back] = original[back]
        undone[back] = True
    return undone[index]
