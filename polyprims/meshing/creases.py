"""Creases of a boolean result: vertices moved onto every surface they lie on (with the triangles around them), edges.

manifold3d cuts one faceted surface with another, so a vertex where faces of two surfaces meet lies on
both meshes but on neither exact surface (off by up to the chordal error). :func:`snap_creases` moves every
vertex whose faces lie on two or more *surfaces* (primitives, clipping primitives, box planes) onto all
of them: Gauss-Newton steps of minimum norm on ``f_i(p) = 0`` for its surfaces (two surfaces: onto their
intersection curve; three: onto their common point), box planes exactly. The moves are about the
chordal error, but manifold3d's slivers along a crease are thinner than that, so a move can turn a
triangle over or leave it thinner than manifold3d's tolerance: such triangles are repaired locally, by
flipping an edge to a neighbour on the same surface or, where a vertex the faceted cut left lies beyond
the exact crease, by collapsing it into a neighbour on all its surfaces. Only where neither helps does a
vertex go back (and is counted); where two surfaces are tangent (their gradients parallel within 1e-6)
the crease is not determined and such vertices are counted as tangent.

:func:`crease_half_edges` finds the crease edges (between faces of different sources) for sharp shading.
"""

import numpy as np

__all__ = ["snap_creases", "crease_half_edges", "UNKNOWN"]

UNKNOWN = -(1 << 30)
"""Surface code of faces whose surface is not known (their vertices are not moved)."""

_SENTINEL = np.iinfo(np.int64).max


def snap_creases(vertices, faces, codes, surfaces, planes, *, max_move, size, owner=None, extent=None, iterations=8):
    """Move crease vertices onto all their surfaces, in place, and repair the triangles around them.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
        Moved in place.
    faces : ndarray of int64, shape (F, 3)
        Edge flips and collapses are written into it.
    codes : ndarray of int, shape (F,)
        The surface of each face: ``k >= 0`` for ``surfaces[k]``, ``-1 - p`` for ``planes[p]``,
        :data:`UNKNOWN` for none.
    surfaces : sequence
        Objects with ``world_value_gradient(points) -> (value (N,), gradient (3, N))`` (world
        coordinates; :class:`polyprims.shapes.Poly`).
    planes : ndarray, shape (P, 2)
        ``(axis, value)``: the plane ``p[axis] == value``.
    max_move : float
        Moves of this length or more are not made (a grid step).
    size : float
        The box size: a vertex is on a surface when ``|f| / |grad f| <= 2^-45 size`` (about 3e-14).
    owner : ndarray of int, shape (V,), optional
        A face of each vertex (:func:`polyprims.meshdata.vertex_owners`), when the caller has it.
    extent : float, optional
        A bound on the largest absolute coordinate (of the box the mesh lies in, say); by default the
        vertices' own. Triangles not thicker than 2e-12 of it (twice manifold3d's tolerance) count as thin.
    iterations : int

    Returns
    -------
    faces : ndarray of int64, shape (F', 3)
        The faces kept (``info['kept']``), in order, with the flipped and collapsed edges applied; a
        face keeps its surface. Vertices collapsed into others are no longer used.
    info : dict
        ``crease`` (vertices on two or more surfaces), ``snapped`` (indices moved onto all of them),
        ``off`` (indices left off one of them: not converged, too far, or put back), ``tangent``
        (those of ``off`` where two surfaces are tangent), ``distance`` (largest distance of an ``off``
        vertex to one of its surfaces), ``flips`` and ``collapses`` (edges flipped and collapsed),
        ``bad_triangles`` (triangles around moved vertices still turned over or thinner than the tolerance
        after all repairs), ``kept`` ((F,) bool: the input faces kept), ``changed`` (indices of the output
        faces that a flip or collapse rewrote), ``mixed`` (with ``owner`` given: sorted indices of the faces
        that can have a corner whose code differs from its owner's, the rewritten ones included; None after
        collapses: a caller that keeps each vertex's owner on a face of the same code, as an edge flip
        allows, can find the seams among them without a pass over all faces).
    """
    info = {"crease": 0, "snapped": np.zeros(0, np.int64), "off": np.zeros(0, np.int64)}
    info.update(tangent=np.zeros(0, np.int64), distance=0.0, flips=0, collapses=0, bad_triangles=0)
    info["kept"], info["changed"] = np.ones(len(faces), bool), np.zeros(0, np.int64)
    faces = np.ascontiguousarray(faces)
    verts, sets, info["mixed"] = _vertex_surfaces(len(vertices), faces, codes, owner)
    if not len(verts):
        return faces, info
    info["crease"] = len(verts)
    tol = 2.0**-45 * size
    unknown = (sets == UNKNOWN).any(axis=1)
    snapped, to, off = [np.zeros(0, np.int64)], [np.zeros((0, 3))], [verts[unknown]]
    tangent, dist = [np.zeros(0, np.int64)], [np.full(int(unknown.sum()), np.inf)]
    groups, group = _unique_rows(sets[~unknown])
    for g, row in enumerate(groups):
        idx = verts[~unknown][group == g]
        constraints = [int(c) for c in row if c != _SENTINEL]
        p, d, flat = _solve(vertices[idx], constraints, surfaces, planes, iterations, tol)
        good = (d <= tol) & (np.linalg.norm(p - vertices[idx], axis=1) < max_move)
        snapped.append(idx[good])
        to.append(p[good])
        off.append(idx[~good])
        tangent.append(idx[flat])
        dist.append(d[~good])
    snapped, to, off, dist = (np.concatenate(a) for a in (snapped, to, off, dist))
    # the triangles around the moved vertices (the one pass over all faces here) and their normals before
    is_moved = np.zeros(len(vertices), bool)
    is_moved[snapped] = True
    near = _touching(is_moved, faces)
    reference = _normals(vertices, faces[near])
    start = vertices[snapped]
    vertices[snapped] = to
    tolerance = 2e-12 * (_largest_coordinate(vertices) if extent is None else extent)
    faces, alive, flips, collapses, back, left, changed = _repair(
        vertices, faces, codes, (snapped, start, is_moved), near, reference, (verts, sets), tolerance
    )
    if len(back):
        returned = np.isin(snapped, back)
        off = np.concatenate([off, snapped[returned]])
        dist = np.concatenate(
            [dist, _distances(vertices[snapped[returned]], snapped[returned], verts, sets, surfaces, planes)]
        )
        snapped = snapped[~returned]
    if len(changed):
        info["mixed"] = np.union1d(info["mixed"], changed)
    if not alive.all():  # vertices collapsed into others are gone
        faces = faces[alive]
        changed = (np.cumsum(alive) - 1)[changed]
        info["mixed"] = None
        used = np.zeros(len(vertices), bool)
        used[faces.ravel()] = True
        snapped, off, dist = snapped[used[snapped]], off[used[off]], dist[used[off]]
        info["crease"] = int(used[verts].sum())
    info.update(snapped=snapped, off=off, flips=flips, collapses=collapses, kept=alive, bad_triangles=left)
    info["changed"] = changed
    info["tangent"] = np.intersect1d(np.concatenate(tangent), off)
    info["distance"] = float(dist.max()) if len(dist) else 0.0
    return faces, info


def _vertex_surfaces(n_vertices, faces, codes, owner=None):
    """Find the vertices on two or more surfaces (K,), their sorted surface codes (K, m) and the mixed faces.

    Without a sort over all corners: only faces with a corner whose owner face's surface differs from the
    face's own (the *mixed* faces, returned as sorted indices) can have such a vertex; the codes are
    padded with a sentinel. ``owner`` (V,): a face of each vertex (-1 for none), if known.
    """
    codes = codes.astype(np.int32, copy=False)  # codes lie in [UNKNOWN, -UNKNOWN]: half the bytes to gather
    if owner is None:
        first = np.full(n_vertices, UNKNOWN, np.int32)
        first[faces.ravel()] = np.repeat(codes, 3)
    else:
        first = codes.take(owner)  # an unused vertex (owner -1) takes some code: no face reads it
    corner = first[faces.ravel()].reshape(-1, 3)  # one gather over all corners, compared column by column
    mixed = np.flatnonzero((corner[:, 0] != codes) | (corner[:, 1] != codes) | (corner[:, 2] != codes))
    if not len(mixed):
        return np.zeros(0, np.int64), np.zeros((0, 1), np.int64), mixed
    v = faces[mixed].ravel()
    span = np.int64(2 * (-UNKNOWN) + 1)  # codes lie in [UNKNOWN, -UNKNOWN]
    own, other = np.repeat(codes[mixed], 3).astype(np.int64), first[v].astype(np.int64)
    key = np.unique(np.concatenate([v * span + (own - UNKNOWN), v * span + (other - UNKNOWN)]))
    vertex, code = key // span, key % span + UNKNOWN
    verts, start, count = np.unique(vertex, return_index=True, return_counts=True)
    width = int(count.max())
    sets = np.full((len(verts), width), _SENTINEL, np.int64)
    sets[np.repeat(np.arange(len(verts)), count), np.arange(len(key)) - np.repeat(start, count)] = code
    multi = count >= 2
    return verts[multi], sets[multi], mixed


def _unique_rows(sets):
    """Return the distinct rows of ``sets`` (K, m) and each row's index among them (K,).

    Pairs of codes (the usual case: vertices on two surfaces) by one integer key each, which NumPy
    sorts several times faster than rows.
    """
    if sets.shape[1] != 2:
        groups, group = np.unique(sets, axis=0, return_inverse=True)
        return groups, group.ravel()
    span = np.int64(2 * (-UNKNOWN) + 1)  # the codes lie in [UNKNOWN, -UNKNOWN]: the key fits in int64
    key = (sets[:, 0] - UNKNOWN) * span + (sets[:, 1] - UNKNOWN)
    _, first, group = np.unique(key, return_index=True, return_inverse=True)
    return sets[first], group.ravel()


def _constraint_values(points, constraints, surfaces, planes):
    """Values (k, N) and gradients (k, N, 3) of the constraints at points (N, 3)."""
    values = np.empty((len(constraints), len(points)))
    grads = np.zeros((len(constraints), len(points), 3))
    for i, c in enumerate(constraints):
        if c >= 0:
            f, g = surfaces[c].world_value_gradient(points)
            values[i], grads[i] = f, g.T
        else:
            axis, value = planes[-1 - c]
            values[i] = points[:, int(axis)] - value
            grads[i, :, int(axis)] = 1.0
    return values, grads


def _solve(points, constraints, surfaces, planes, iterations, tol):
    """Gauss-Newton (minimum-norm steps) onto all constraints; returns (points, distance (N,), tangent (N,)).

    The distance is the largest ``|f| / |grad f|`` over the constraints; tangent where the unit gradients'
    Gram determinant at the starting point is below 1e-12 (two gradients within about 1e-6 of parallel:
    the crease is not determined there to better than the chordal error over that angle). Points stop
    once they are within ``tol`` of every constraint.
    """
    p = points.copy()
    on_plane = [(int(planes[-1 - c][0]), planes[-1 - c][1]) for c in constraints if c < 0]
    for axis, value in on_plane:
        p[:, axis] = value
    k = len(constraints)
    d = np.full(len(p), np.inf)
    flat = np.zeros(len(p), bool)
    active = np.arange(len(p))
    for step in range(iterations + 1):
        f, g = _constraint_values(p[active], constraints, surfaces, planes)
        gn = np.linalg.norm(g, axis=2)
        with np.errstate(divide="ignore", invalid="ignore"):
            d[active] = np.where(f == 0, 0.0, np.abs(f) / gn).max(axis=0)
        go = ~(d[active] <= tol)
        if step == 0 and k == 2:  # tangent surfaces where the vertex starts out
            with np.errstate(divide="ignore", invalid="ignore"):
                cos = np.einsum("ij,ij->i", g[0], g[1]) / (gn[0] * gn[1])
            flat = ~(1.0 - cos * cos >= 1e-12)  # a zero gradient counts as tangent
        elif step == 0 and k > 2:
            unit = np.moveaxis(g / np.where(gn > 0, gn, 1.0)[..., None], 0, 1)
            flat = np.linalg.det(unit @ np.swapaxes(unit, 1, 2)) < 1e-12
        if step == iterations or not go.any():
            break
        active, f, g = active[go], f[:, go], g[:, go]
        move = _min_norm_step(f, g)
        p[active] -= np.where(np.isfinite(move), move, 0.0)
        for axis, value in on_plane:
            p[active, axis] = value
    return p, np.where(np.isfinite(d), d, np.inf), flat


def _min_norm_step(f, g):
    """Return the minimum-norm step (N, 3) that zeroes the linearised constraints: values (k, N), gradients (k, N, 3).

    ``J^T (J J^T + e I)^-1 f`` with the Gram matrix regularised by 1e-15 of its mean diagonal (tangent
    surfaces); two constraints (a crease, the usual case) in closed form.
    """
    k = len(f)
    if k == 2:
        a, b, c = (np.einsum("ij,ij->i", u, w) for u, w in ((g[0], g[0]), (g[0], g[1]), (g[1], g[1])))
        e = 1e-30 + 0.5e-15 * (a + c)
        a, c = a + e, c + e
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / (a * c - b * b)
        return ((c * f[0] - b * f[1]) * inv)[:, None] * g[0] + ((a * f[1] - b * f[0]) * inv)[:, None] * g[1]
    jac = np.moveaxis(g, 0, 1)  # (N, k, 3)
    gram = jac @ np.swapaxes(jac, 1, 2)  # (N, k, k)
    gram += (1e-30 + 1e-15 * np.trace(gram, axis1=1, axis2=2) / k)[:, None, None] * np.eye(k)
    return (np.swapaxes(jac, 1, 2) @ np.linalg.solve(gram, f.T[:, :, None]))[:, :, 0]


def _distances(points, idx, verts, sets, surfaces, planes):
    """Largest distance of the vertices ``idx`` at ``points`` to their surfaces."""
    out = np.zeros(len(idx))
    row = np.searchsorted(verts, idx)
    for r in np.unique(row):
        constraints = [int(c) for c in sets[r] if c != _SENTINEL]
        sel = np.flatnonzero(row == r)
        f, g = _constraint_values(points[sel], constraints, surfaces, planes)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[sel] = np.where(f == 0, 0.0, np.abs(f) / np.linalg.norm(g, axis=2)).max(axis=0)
    return out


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


# ---------------------------------------------------------------------------------------------- repair
def _normals(vertices, tri):
    """Cross products (twice the area vectors) of triangles (T, 3), column by column (np.cross is slow here)."""
    return _geometry(vertices, tri)[0]


def _geometry(vertices, tri):
    """Return the cross products (T, 3) of triangles (T, 3) and the squares of their longest edges (T,)."""
    a, b, c = (vertices[tri[:, k]] for k in range(3))
    u, w = b - a, c - a
    n = np.stack(
        [
            u[:, 1] * w[:, 2] - u[:, 2] * w[:, 1],
            u[:, 2] * w[:, 0] - u[:, 0] * w[:, 2],
            u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0],
        ],
        axis=1,
    )
    return n, np.maximum(np.maximum(_sq(u), _sq(w)), _sq(c - b))


def _thickness(vertices, tri):
    """Smallest height of each triangle (T, 3): twice its area over its longest edge."""
    n, longest2 = _geometry(vertices, tri)
    return _height(n, longest2)


def _height(n, longest2):
    return np.sqrt(_sq(n)) / np.maximum(np.sqrt(longest2), 1e-300)


def _sq(v):
    return np.einsum("ij,ij->i", v, v)


def _bad(vertices, tri, reference, tolerance):
    """Triangles turned over against ``reference`` (T, 3) or not thicker than ``tolerance``."""
    n, longest2 = _geometry(vertices, tri)
    return (np.einsum("ij,ij->i", n, reference) <= 0) | (_height(n, longest2) <= tolerance)


def _largest_coordinate(vertices):
    """Return the largest absolute coordinate (manifold3d's tolerance is 1e-12 of it; twice that keeps a margin)."""
    return max(-float(vertices.min()), float(vertices.max()))


def _touching(mask, faces):
    """Return the sorted indices of the faces (F, 3), C-contiguous, with a corner where ``mask`` (V,) is True.

    One gather over all corners (no (F, 3) reduction along its short axis, which NumPy does slowly).
    """
    hit = np.flatnonzero(mask[faces.ravel()]) // 3
    return hit[np.concatenate([[True], hit[1:] != hit[:-1]])] if len(hit) else hit


def _repair(vertices, faces, codes, moves, near, reference, crease, tolerance, *, rounds=12):
    """Repair the triangles around moved vertices: none turned over or thinner than manifold3d's tolerance.

    Two local operations, in rounds, on the bad triangles (a moved corner; turned over against their
    normal before the moves, or thinner than the tolerance):

    - an *edge flip*: ``(u, w, p)`` and its neighbour ``(w, u, q)`` on the same surface become
      ``(p, u, q)``, ``(p, q, w)`` where both are good and the edge ``p q`` is new (a sliver whose corner
      moved past its opposite edge);
    - where no flip helps, an *edge collapse* of a corner ``x`` into a neighbour ``y`` that lies on every
      surface ``x`` lies on (usually a vertex on the wrong side of the exact crease, which the faceted cut
      left; a crease vertex into the next one along the crease), where the two triangles on ``x y`` are
      the only ones their neighbourhoods share (the mesh stays manifold) and every triangle left around
      ``x`` is good.

    Of several operations on one triangle the one with the thickest result wins; the others wait for the
    next round. Moved vertices of triangles still bad after the last round are put back.

    ``moves`` is (the moved vertices, their positions before, a (V,) mask of them); ``near`` the sorted
    faces around them and ``reference`` (len(near), 3) those faces' normals before the moves. The patch
    worked on is the faces around the vertices of ``near`` (one more pass over all faces, only where some
    triangle is bad): operations involve only those vertices, whose triangles all lie in the patch.

    Returns (faces, alive (F,) bool: the faces kept, flips, collapses, vertices put back, bad triangles left,
    the indices of the faces rewritten).
    """
    alive = np.ones(len(faces), bool)
    if not _bad(vertices, faces[near], reference, tolerance).any():
        return faces, alive, 0, 0, np.zeros(0, np.int64), 0, np.zeros(0, np.int64)  # the usual case
    moved, start, is_moved = moves
    interior = np.zeros(len(vertices), bool)
    interior[faces[near]] = True
    patch = _touching(interior, faces)
    # the patch with its own vertex numbering: small arrays for everything the rounds do
    ids, local = np.unique(faces[patch], return_inverse=True)
    local = local.reshape(-1, 3)
    points = vertices[ids]
    original = points.copy()
    original[np.searchsorted(ids, moved)] = start  # every moved vertex lies in the patch
    crease_verts, crease_sets = crease
    mine = np.flatnonzero(np.isin(crease_verts, ids, assume_unique=True))
    local_crease = np.searchsorted(ids, crease_verts[mine]), crease_sets[mine]
    local_alive = np.ones(len(patch), bool)
    changed = np.zeros(len(patch), bool)
    flips, collapses, back, left = _repair_patch(
        points,
        local,
        codes[patch],
        local_alive,
        changed,
        original,
        is_moved[ids],
        interior[ids],
        local_crease,
        rounds,
        tolerance,
    )
    vertices[ids] = points  # put back where nothing repaired
    faces[patch], alive[patch] = ids[local], local_alive  # in place: the caller's faces
    return faces, alive, flips, collapses, ids[back], left, patch[changed & local_alive]


def _repair_patch(vertices, faces, codes, alive, changed, original, is_moved, interior, crease, rounds, tolerance):
    """:func:`_repair` on a patch of faces (changed in place); returns (flips, collapses, put back, bad left).

    ``changed`` (F,) bool is set where a face was rewritten.
    """
    watch = is_moved[faces[:, 0]] | is_moved[faces[:, 1]] | is_moved[faces[:, 2]]  # a moved corner, or changed
    reference = np.zeros((len(faces), 3))  # their normals before the moves
    reference[watch] = _normals(original, faces[watch])
    flips = collapses = 0

    def bad_faces():
        near = np.flatnonzero(watch & alive)
        return near[_bad(vertices, faces[near], reference[near], tolerance)]

    for _ in range(rounds):
        bad = bad_faces()
        if not len(bad):
            return flips, collapses, np.zeros(0, np.int64), 0
        done = _flip_round(vertices, faces, codes, alive, bad, watch, reference, tolerance, interior, changed)
        flips += done
        if not done:
            done = _collapse_round(
                vertices, faces, codes, alive, bad, watch, reference, tolerance, interior, crease, changed
            )
            collapses += done
        if not done:
            break
    back = np.zeros(0, np.int64)
    for _ in range(12):  # put back what nothing repaired: the farthest moved corner of each bad triangle first
        bad = bad_faces()
        move = np.linalg.norm(vertices[faces[bad]] - original[faces[bad]], axis=2)
        if not len(bad):
            break
        if (move > 0).any():
            corners = np.unique(faces[bad, np.argmax(move, axis=1)][move.max(axis=1) > 0])
            vertices[corners] = original[corners]
            back = np.union1d(back, corners)
            bad = bad_faces()
        # a flip or collapse made for the moved positions may need undoing now: repair again
        done = len(bad) and _flip_round(
            vertices, faces, codes, alive, bad, watch, reference, tolerance, interior, changed
        )
        flips += done
        if len(bad) and not done:
            done = _collapse_round(
                vertices, faces, codes, alive, bad, watch, reference, tolerance, interior, crease, changed
            )
            collapses += done
        if not done and not (move > 0).any():
            break
    return flips, collapses, back, len(bad_faces())


def _contains(sorted_keys, wanted):
    """Tell for each ``wanted`` key (N,) whether it is among the ``sorted_keys`` (M,)."""
    pos = np.minimum(np.searchsorted(sorted_keys, wanted), len(sorted_keys) - 1)
    return sorted_keys[pos] == wanted


def _ranks(quality):
    """Distinct ranks (floats) in the order of ``quality``: a strict order, so no two winners tie."""
    out = np.empty(len(quality))
    out[np.argsort(quality, kind="stable")] = np.arange(len(quality))
    return out


def _ragged(sorted_keys, wanted):
    """For each ``wanted`` key, the positions of its equal entries in ``sorted_keys``: (owner, position)."""
    lo = np.searchsorted(sorted_keys, wanted, "left")
    count = np.searchsorted(sorted_keys, wanted, "right") - lo
    owner = np.repeat(np.arange(len(wanted)), count)
    return owner, np.repeat(lo - np.cumsum(count) + count, count) + np.arange(int(count.sum()))


def _collapse_round(vertices, faces, codes, alive, bad, watch, reference, tolerance, interior, crease, changed):
    """One round of edge collapses for the bad triangles (see :func:`_repair`); returns how many were made."""
    crease_verts, crease_sets = crease
    n = np.int64(len(vertices))
    t = np.repeat(bad, 6)
    order = np.tile(np.array([[0, 1], [1, 0], [1, 2], [2, 1], [2, 0], [0, 2]]), (len(bad), 1))
    x, y = faces[t, order[:, 0]], faces[t, order[:, 1]]

    def surface_sets(v, tri):
        pos = np.minimum(np.searchsorted(crease_verts, v), len(crease_verts) - 1)
        on = crease_verts[pos] == v
        out = np.full((len(v), crease_sets.shape[1]), _SENTINEL, np.int64)
        out[on] = crease_sets[pos[on]]
        out[~on, 0] = codes[tri[~on]]
        return out

    sx, sy = surface_sets(x, t), surface_sets(y, t)
    ok = ((sx[:, :, None] == sy[:, None, :]).any(axis=2) | (sx == _SENTINEL)).all(axis=1)  # x's surfaces ⊆ y's
    ok &= interior[x] & interior[y]
    x, y, t = x[ok], y[ok], t[ok]
    if not len(x):
        return 0
    # incidences of the faces around the candidates' vertices
    mark = np.zeros(len(vertices), bool)
    mark[x] = mark[y] = True
    ring = np.flatnonzero(alive & (mark[faces[:, 0]] | mark[faces[:, 1]] | mark[faces[:, 2]]))
    corner_v = faces[ring].ravel()
    corner_f = np.repeat(ring, 3)
    corner_next = faces[ring][:, [1, 2, 0]].ravel()
    by_v = np.argsort(corner_v, kind="stable")
    sorted_v = corner_v[by_v]
    # link condition: x and y share exactly two neighbours (the far corners of the two triangles on x y)
    cx, px = _ragged(sorted_v, x)
    cy, py = _ragged(sorted_v, y)
    key_x = np.unique(cx * n + corner_next[by_v][px])
    key_y = np.unique(cy * n + corner_next[by_v][py])
    common = np.bincount(np.intersect1d(key_x, key_y) // n, minlength=len(x))
    # the triangles around x that stay (with y for x) must be good; those on x y go
    rows_f = corner_f[by_v][px]
    stays = ~(faces[rows_f] == y[cx, None]).any(axis=1)
    new = np.where(faces[rows_f] == x[cx, None], y[cx, None], faces[rows_f])
    ref = np.where(watch[rows_f][:, None], reference[rows_f], _normals(vertices, faces[rows_f]))
    good_row = ~_bad(vertices, new, ref, tolerance) | ~stays
    valid = (common == 2) & (np.bincount(cx, weights=~good_row, minlength=len(x)) == 0)
    valid &= np.bincount(cx, weights=~stays, minlength=len(x)) == 2
    if not valid.any():
        return 0
    thick = np.where(stays, _thickness(vertices, new), np.inf)
    quality = np.full(len(x), np.inf)
    np.minimum.at(quality, cx, thick)
    quality = np.where(valid, _ranks(quality), -np.inf)
    # each face around x or y goes to at most one collapse
    claim_c = np.concatenate([cx, cy])
    claim_f = np.concatenate([corner_f[by_v][px], corner_f[by_v][py]])
    best = np.full(len(faces), -np.inf)
    np.maximum.at(best, claim_f, quality[claim_c])
    won = np.ones(len(x), bool)
    np.logical_and.at(won, claim_c, best[claim_f] == quality[claim_c])
    won &= valid
    if not won.any():
        return 0
    sel = won[cx]
    faces[rows_f[sel & stays]] = new[sel & stays]
    watch[rows_f[sel & stays]] = changed[rows_f[sel & stays]] = True
    reference[rows_f[sel & stays]] = ref[sel & stays]
    alive[rows_f[sel & ~stays]] = False
    return int(won.sum())


def _flip_round(vertices, faces, codes, alive, bad, watch, reference, tolerance, interior, changed):
    """One round of edge flips for the bad triangles; returns how many were made.

    ``faces``, ``watch`` and ``reference`` (see :func:`_repair`) are updated in place.
    """
    mark = np.zeros(len(vertices), bool)
    mark[faces[bad]] = True
    ring = np.flatnonzero(alive & (mark[faces[:, 0]] | mark[faces[:, 1]] | mark[faces[:, 2]]))
    n = np.int64(len(vertices))
    key = faces[ring].ravel() * n + faces[ring][:, [1, 2, 0]].ravel()
    order = np.argsort(key)
    sorted_key = key[order]
    owner = np.repeat(ring, 3)[order]
    # candidates: every edge of every bad triangle
    t1 = np.repeat(bad, 3)
    k = np.tile(np.arange(3), len(bad))
    u, w, p = faces[t1, k], faces[t1, (k + 1) % 3], faces[t1, (k + 2) % 3]
    pos = np.minimum(np.searchsorted(sorted_key, w * n + u), len(sorted_key) - 1)
    t2 = owner[pos]
    ok = (sorted_key[pos] == w * n + u) & (codes[t2] == codes[t1]) & (t2 != t1)
    q = faces[t2].sum(axis=1) - u - w
    # their stars lie in the patch (the new edge p q is looked for in p's; q's star is needed only by later
    # operations on the new faces, which check it then)
    ok &= interior[u] & interior[w] & interior[p]
    ok &= ~(_contains(sorted_key, p * n + q) | _contains(sorted_key, q * n + p) | (p == q))
    new_a = np.stack([p, u, q], axis=1)
    new_b = np.stack([p, q, w], axis=1)
    ref2 = np.where(watch[t2][:, None], reference[t2], _normals(vertices, faces[t2]))  # unmoved: as it is
    ref = reference[t1] + ref2
    ok &= ~_bad(vertices, new_a, ref, tolerance) & ~_bad(vertices, new_b, ref, tolerance)
    if not ok.any():
        return 0
    cand = np.flatnonzero(ok)
    quality = _ranks(np.minimum(_thickness(vertices, new_a[cand]), _thickness(vertices, new_b[cand])))
    best = np.full(len(faces), -np.inf)
    np.maximum.at(best, t1[cand], quality)
    np.maximum.at(best, t2[cand], quality)
    win = cand[(best[t1[cand]] == quality) & (best[t2[cand]] == quality)]
    # two flips must not make the same new edge: of those that would, the best goes
    edge = np.minimum(p[win], q[win]) * n + np.maximum(p[win], q[win])
    rank = quality[np.searchsorted(cand, win)]
    first = np.unique(edge[np.argsort(-rank)], return_index=True)[1]
    win = win[np.argsort(-rank)][first]
    faces[t1[win]] = new_a[win]
    faces[t2[win]] = new_b[win]
    watch[t1[win]] = watch[t2[win]] = changed[t1[win]] = changed[t2[win]] = True
    reference[t1[win]] = reference[t2[win]] = ref[win]
    return len(win)
