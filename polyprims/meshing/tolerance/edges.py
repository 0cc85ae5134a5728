"""The edges of a closed triangle mesh, and the topological edits of tolerance meshing, in batched NumPy.

Half-edge ``h = 3 f + k`` runs from corner ``k`` of face ``f`` to corner ``k + 1``. :class:`Edges` pairs the two
half-edges of every edge (the mesh is closed and manifold: exactly two). The edits keep the winding of the faces
they replace, so a closed, outward-wound mesh stays so:

- :func:`subdivide`: every face into four at its edge midpoints (new vertex ``V + e`` on edge ``e``); the new
  edge table follows by index arithmetic, without a sort;
- :func:`split`: chosen edges at their midpoints; a face with one, two or three split edges becomes two, three
  or four faces (the conforming closure of a partial refinement), the edge table repaired around them only;
- :func:`longest_edge_closure`: the edges a partial refinement must split as well (Rivara), found locally;
- :func:`flip`: a set of edges that share no face, the edge table updated in place;
- :func:`collapse`: a set of edges whose neighbourhoods are disjoint, each removing one end vertex.
"""

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Edges",
    "build",
    "subdivide",
    "split",
    "longest_edge_closure",
    "flip",
    "collapse",
    "independent",
    "opposite",
    "next_half",
]


@dataclass
class Edges:
    """The edges of a closed mesh.

    Attributes
    ----------
    ends : ndarray (E, 2)
        End vertices of each edge (in no particular order).
    half : ndarray (E, 2)
        Its two half-edges ``3 f + k``.
    of_half : ndarray (3F,)
        Edge id of every half-edge.
    """

    ends: np.ndarray
    half: np.ndarray
    of_half: np.ndarray

    def __len__(self):
        """Return the number of edges."""
        return len(self.ends)

    @property
    def faces(self):
        """The two faces of every edge, (E, 2)."""
        return self.half // 3

    def lengths(self, vertices, rows=None):
        """Length of every edge (E,), or of the edges ``rows`` (any shape)."""
        ends = self.ends if rows is None else self.ends[rows]
        d = vertices[ends[..., 1]] - vertices[ends[..., 0]]
        return np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2])


class OpenMeshError(ValueError):
    """The mesh has an edge that does not have exactly two faces."""


def build(faces, n_vertices):
    """Return the :class:`Edges` of a closed manifold mesh.

    One sort of the half-edges by their undirected key, with the half-edge id packed into the low bits where
    that fits in 63 bits (a plain sort is several times faster than an argsort).

    Raises
    ------
    OpenMeshError
        When an edge does not have exactly two half-edges.
    """
    ends, half = _pair(faces, np.arange(faces.size, dtype=np.int64), n_vertices)
    of_half = np.empty(faces.size, np.int64)
    of_half[half[:, 0]] = of_half[half[:, 1]] = np.arange(len(half))
    return Edges(ends, half, of_half)


def _pair(faces, halves, n_vertices):
    """Pair the half-edges ``halves`` (ids ``3 f + k``) of ``faces`` by their ends: (ends (E, 2), half (E, 2))."""
    fl = faces.ravel()
    tail = fl[halves]
    head = fl[next_half(halves)]
    nh = len(halves)
    nv = np.int64(n_vertices)
    key = np.minimum(tail, head) * nv + np.maximum(tail, head)
    bits = max(int(nh - 1).bit_length(), 1)
    if float(nv) * float(nv) * 2.0**bits < 2.0**62:  # the position in the low bits: shifts, not divisions
        packed = (key << bits) | np.arange(nh, dtype=np.int64)
        packed.sort()
        sk, order = packed >> bits, packed & ((1 << bits) - 1)
    else:
        order = np.argsort(key, kind="stable")
        sk = key[order]
    if len(sk) % 2 or np.any(sk[0::2] != sk[1::2]) or np.any(sk[2::2] == sk[1:-1:2]):
        raise OpenMeshError("the mesh is not closed and manifold (an edge without exactly two faces)")
    half = order.reshape(-1, 2)
    return np.stack([tail[half[:, 0]], head[half[:, 0]]], axis=1), halves[half]


def next_half(h):
    """Return the half-edge after ``h`` in its face (one remainder, not two: they are slow on large arrays)."""
    return h + np.where(h % 3 == 2, -2, 1)


def opposite(faces, h):
    """Return the vertex of face ``h // 3`` opposite half-edge ``h`` (where the half-edge before it starts)."""
    return faces.ravel()[h + np.where(h % 3 == 0, 2, -1)]


def subdivide(faces, edges, n_vertices):
    """Split every face into four at the midpoints of its edges (the midpoint of edge ``e`` is vertex ``V + e``).

    Child ``4 f + c`` of face ``f = (v0, v1, v2)`` is the corner face ``(v_c, m_c, m_{c-1})`` for ``c`` < 3 and
    the middle face ``(m0, m1, m2)`` for ``c = 3``, ``m_k`` the midpoint of the edge from corner ``k`` to ``k + 1``.
    Edge ``e = (a, b)`` becomes the edges ``2 e = (a, m)`` and ``2 e + 1 = (m, b)``; the middle face's edges are
    ``2 E + 3 f + j``.

    Returns
    -------
    faces : ndarray (4F, 3)
    edges : Edges
    """
    nf, ne = len(faces), len(edges)
    m = n_vertices + edges.of_half.reshape(nf, 3)
    v = faces
    out = np.empty((nf, 4, 3), np.int64)
    for c in range(3):
        out[:, c, 0] = v[:, c]
        out[:, c, 1] = m[:, c]
        out[:, c, 2] = m[:, (c + 2) % 3]
    out[:, 3] = m
    # the halves of old edge e: the part at the tail of half-edge 3 f + k is corner child k's local 0; the part
    # at its head is corner child k + 1's local 2
    h = edges.half
    f, k = h // 3, h % 3
    tail_part = 3 * (4 * f + k)
    head_part = 3 * (4 * f + (k + 1) % 3) + 2
    tail_is_a = faces.ravel()[h] == edges.ends[:, :1]  # (E, 2): the half-edge starts at ends[:, 0]
    half = np.empty((2 * ne + 3 * nf, 2), np.int64)
    # child 2e holds end a: a half-edge starting at a contributes its tail part, one ending at a its head part
    half[0 : 2 * ne : 2] = np.where(tail_is_a, tail_part, head_part)
    half[1 : 2 * ne : 2] = np.where(tail_is_a, head_part, tail_part)
    j = np.arange(3)
    fi = np.arange(nf)[:, None]
    half[2 * ne :, 0] = (3 * (4 * fi + 3) + j).ravel()
    half[2 * ne :, 1] = (3 * (4 * fi + (j + 1) % 3) + 1).ravel()
    ends = np.empty((2 * ne + 3 * nf, 2), np.int64)
    mid = n_vertices + np.arange(ne)
    ends[0 : 2 * ne : 2, 0] = edges.ends[:, 0]
    ends[0 : 2 * ne : 2, 1] = mid
    ends[1 : 2 * ne : 2, 0] = mid
    ends[1 : 2 * ne : 2, 1] = edges.ends[:, 1]
    ends[2 * ne :, 0] = m.ravel()
    ends[2 * ne :, 1] = m[:, [1, 2, 0]].ravel()
    of_half = np.empty(12 * nf, np.int64)
    ids = np.arange(len(half))
    of_half[half[:, 0]] = ids
    of_half[half[:, 1]] = ids
    return out.reshape(-1, 3), Edges(ends, half, of_half)


def _rotated(rows, k):
    """Rows (N, 3) rotated left by ``k`` (N,): ``out[i] = rows[i, (k + [0, 1, 2]) % 3]``."""
    idx = (k[:, None] + np.arange(3)) % 3
    return np.take_along_axis(rows, idx, axis=1)


def split(faces, edges, rows, new_vertex, lengths2, n_vertices):
    """Split edges ``rows`` at new vertices, closing the faces around them conformingly; ``edges`` in place.

    A face with three split edges becomes four (as :func:`subdivide`), with two split edges three (the
    quadrilateral left beside the corner face is cut from the midpoint of the longer split edge, as longest-edge
    bisection would), with one two. With :func:`longest_edge_closure` applied first, every face with a split
    edge has its longest edge split, and the children keep at least about half of the face's smallest angle.

    The work is proportional to the faces split, not to the mesh: a split face's first child takes its row, the
    other children are appended, and only the edges of the split faces are paired again (their rows in
    ``edges`` are reused, the further new edges appended).

    Parameters
    ----------
    faces : ndarray (F, 3)
    edges : Edges
        Updated to the new faces.
    rows : ndarray (N,) of int
        The edges to split, each once.
    new_vertex : ndarray (E,)
        The id of the vertex on each split edge (read at ``rows``; -1 elsewhere).
    lengths2 : callable
        ``lengths2(u, v)``: squared distances between vertex rows ``u`` and ``v`` (N,), for the diagonals.
    n_vertices : int
        The number of vertices, new ones included.

    Returns
    -------
    faces : ndarray (F', 3)
        The old rows (split faces replaced by their first child), then the other children.
    parent : ndarray (F',)
        The face each row comes from.
    changed : ndarray of int
        The rows of the children (the replaced rows, then ``F .. F' - 1``).
    closure : ndarray of bool (len(changed),)
        Which of them are children of faces with one or two split edges (their shapes are worse: flips should
        look at them).
    """
    nf = len(faces)
    hit = np.unique(edges.half[rows].ravel() // 3)
    mid = new_vertex[edges.of_half.reshape(-1, 3)[hit]]
    has = mid >= 0
    n = has.sum(axis=1)
    kids, owners = [], []
    f1 = np.flatnonzero(n == 1)
    if f1.size:
        k = np.argmax(has[f1], axis=1)
        v, m = _rotated(faces[hit[f1]], k), mid[f1, k]
        kids.append(np.stack([np.stack([v[:, 0], m, v[:, 2]], 1), np.stack([m, v[:, 1], v[:, 2]], 1)], 1))
        owners.append(f1)
    f2 = np.flatnonzero(n == 2)
    if f2.size:
        k = (np.argmin(has[f2], axis=1) + 1) % 3  # the corner between the two split edges is v[:, 1]
        v, mm = _rotated(faces[hit[f2]], k), _rotated(mid[f2], k)
        m0, m1 = mm[:, 0], mm[:, 1]
        # the quadrilateral beside the corner face is cut from the midpoint of the longer split edge
        use_a = (lengths2(v[:, 1], v[:, 2]) >= lengths2(v[:, 0], v[:, 1]))[:, None]
        corner = np.stack([m0, v[:, 1], m1], 1)
        first = np.where(use_a, np.stack([v[:, 0], m0, m1], 1), np.stack([v[:, 0], m0, v[:, 2]], 1))
        second = np.where(use_a, np.stack([v[:, 0], m1, v[:, 2]], 1), np.stack([m0, m1, v[:, 2]], 1))
        kids.append(np.stack([corner, first, second], 1))
        owners.append(f2)
    f3 = np.flatnonzero(n == 3)
    if f3.size:
        v, m = faces[hit[f3]], mid[f3]
        corners = [
            np.stack([v[:, 0], m[:, 0], m[:, 2]], 1),
            np.stack([m[:, 0], v[:, 1], m[:, 1]], 1),
            np.stack([m[:, 2], m[:, 1], v[:, 2]], 1),
            m,
        ]
        kids.append(np.stack(corners, 1))
        owners.append(f3)
    if not kids:
        return faces, np.arange(nf), np.zeros(0, np.int64), np.zeros(0, bool)
    first_rows = hit[np.concatenate(owners)]
    extra_parent = [np.repeat(hit[o], k.shape[1] - 1) for o, k in zip(owners, kids, strict=True)]
    out = np.concatenate([faces, *(k[:, 1:].reshape(-1, 3) for k in kids)])
    out[first_rows] = np.concatenate([k[:, 0] for k in kids])
    parent = np.concatenate([np.arange(nf), *extra_parent])
    changed = np.concatenate([first_rows, np.arange(nf, len(out))])
    split_edges = np.zeros(nf, np.int64)
    split_edges[hit] = n
    closure = split_edges[parent[changed]] < 3  # children of faces with one or two split edges
    _repair(edges, out, nf, first_rows, n_vertices)
    return out, parent, changed, closure


def appended_order(n_faces, parent, changed):
    """Return an order (F',) of :func:`split`'s rows as if every child had been appended.

    The faces left whole come first, then the children of faces with one, two and three split edges, each
    split face's together, by face. ``parent`` and ``changed`` are :func:`split`'s; ``n_faces`` the number of
    faces before it. Remeshing decides ties by row order, so on a small mesh where that order matters this
    keeps its results independent of where :func:`split` puts the children.
    """
    whole = np.ones(n_faces, bool)
    whole[changed[changed < n_faces]] = False
    owner = parent[changed]
    kids = changed[np.lexsort((owner, np.bincount(owner, minlength=n_faces)[owner]))]
    return np.concatenate([np.flatnonzero(whole), kids])


def _repair(edges, faces, n_old, replaced, n_vertices):
    """Update ``edges`` in place after faces ``replaced`` (< ``n_old``) changed and faces from ``n_old`` on came.

    The edges of the replaced faces are dropped; their half-edges in other faces, and all half-edges of the
    replaced and new faces, are paired again. The new edges take the dropped edges' rows, then are appended.
    """
    gone = np.unique(edges.of_half.reshape(-1, 3)[replaced].ravel())
    is_replaced = np.zeros(len(faces), bool)
    is_replaced[replaced] = True
    other = edges.half[gone].ravel()
    other = other[~is_replaced[other // 3]]
    fresh = np.concatenate([(3 * replaced[:, None] + np.arange(3)).ravel(), np.arange(3 * n_old, faces.size)])
    ends, half = _pair(faces, np.concatenate([other, fresh]), n_vertices)
    ids = np.concatenate([gone, len(edges.ends) + np.arange(len(ends) - len(gone))])
    edges.ends = np.concatenate([edges.ends, ends[len(gone) :]])
    edges.half = np.concatenate([edges.half, half[len(gone) :]])
    edges.ends[gone], edges.half[gone] = ends[: len(gone)], half[: len(gone)]
    edges.of_half = np.concatenate([edges.of_half, np.empty(faces.size - 3 * n_old, np.int64)])
    edges.of_half[half[:, 0]] = ids
    edges.of_half[half[:, 1]] = ids


def longest_edge_closure(edges, vertices, rows):
    """Grow the edges to split ``rows`` until every face with a split edge has its longest edge split.

    Rivara's rule; returns the rows (sorted). Terminates: each pass adds edges longer than the ones that caused
    them. The work is proportional to the faces reached, not to the mesh.
    """
    face_edges = edges.of_half.reshape(-1, 3)
    split = np.zeros(len(edges), bool)
    split[rows] = True
    frontier = np.asarray(rows, dtype=np.int64)
    while frontier.size:
        fe = face_edges[np.unique(edges.half[frontier].ravel() // 3)]
        longest = fe[np.arange(len(fe)), np.argmax(edges.lengths(vertices, fe), axis=1)]
        frontier = np.unique(longest[~split[longest]])
        split[frontier] = True
    return np.flatnonzero(split)


def independent(items, priority, n):
    """Choose items so that no two share a resource.

    Each item uses the resources in its row of ``items`` (ints in ``0 .. n-1``, -1 for none); it is taken
    where it has the highest priority at every resource it uses. ``priority`` (N,) is non-negative; ties go to
    the lower index.
    """
    count = len(priority)
    if not count:
        return np.zeros(0, bool)
    top = float(priority.max())
    q = np.floor(priority * (2.0**30 / (top if top > 0 else 1.0))).astype(np.int64)
    rank = q * np.int64(count) + (count - np.arange(count))
    best = np.zeros(n + 1, np.int64)
    cols = np.where(items >= 0, items, n)
    for j in range(cols.shape[1]):
        np.maximum.at(best, cols[:, j], rank)
    ok = np.ones(count, bool)
    for j in range(cols.shape[1]):
        ok &= (cols[:, j] == n) | (best[cols[:, j]] == rank)
    return ok


def flip(faces, edges, chosen):
    """Flip the chosen edges (no two may share a face): ``faces`` and ``edges`` in place.

    The edge ``a -> b`` of face ``f0 = (a, b, c)`` and ``b -> a`` of ``f1 = (b, a, d)`` becomes ``c - d``: the
    faces ``(a, d, c)`` and ``(d, b, c)``, wound as before. The edge keeps its id; the four edges around it
    move to other half-edge slots, which ``edges`` follows.
    """
    h0, h1 = edges.half[chosen, 0], edges.half[chosen, 1]
    f0, k0, f1, k1 = h0 // 3, h0 % 3, h1 // 3, h1 % 3
    fl = faces.ravel()
    a, b, c = fl[h0], fl[3 * f0 + (k0 + 1) % 3], fl[3 * f0 + (k0 + 2) % 3]
    d = fl[3 * f1 + (k1 + 2) % 3]
    # old slot -> new slot of the four outer edges: a->d, c->a (new f0), d->b, b->c (new f1)
    old = np.concatenate([3 * f1 + (k1 + 1) % 3, 3 * f0 + (k0 + 2) % 3, 3 * f1 + (k1 + 2) % 3, 3 * f0 + (k0 + 1) % 3])
    new = np.concatenate([3 * f0, 3 * f0 + 2, 3 * f1, 3 * f1 + 1])
    moved = edges.of_half[old]
    faces[f0] = np.stack([a, d, c], 1)
    faces[f1] = np.stack([d, b, c], 1)
    edges.of_half[new] = moved
    side = (edges.half[moved, 1] == old).astype(np.int64)
    edges.half[moved, side] = new
    edges.of_half[3 * f0 + 1] = chosen
    edges.of_half[3 * f1 + 2] = chosen
    edges.half[chosen, 0], edges.half[chosen, 1] = 3 * f0 + 1, 3 * f1 + 2
    edges.ends[chosen, 0], edges.ends[chosen, 1] = d, c


def collapse(faces, edges, chosen, keep_end):
    """Collapse the chosen edges: the end ``1 - keep_end`` goes into the end ``keep_end`` (which stays put).

    The chosen edges' one-rings must be disjoint (see :func:`independent`) and each collapse valid (link
    condition: the two ends share exactly the two opposite vertices). Returns the faces without the two faces
    of every collapsed edge and the mask of the faces kept (the edge table is not updated: rebuild it).
    """
    gone = edges.ends[chosen, 1 - keep_end]
    stay = edges.ends[chosen, keep_end]
    remap = np.arange(int(faces.max()) + 1 if len(faces) else 0)
    remap[gone] = stay
    alive = np.ones(len(faces), bool)
    alive[edges.half[chosen].ravel() // 3] = False
    return remap[faces[alive]], alive
