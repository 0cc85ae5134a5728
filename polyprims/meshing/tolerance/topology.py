"""Batched topology of a closed (or bordered) triangle mesh: edges, edge splits and edge flips, in NumPy.

Half-edge ``h = 3 f + k`` runs from corner ``k`` of face ``f`` to corner ``k + 1``. :func:`edges` pairs the
half-edges of each undirected edge (one sort); :func:`flip` turns a set of edges that share no face, and
:func:`independent` picks such sets.
Every operation keeps the winding of the faces it replaces, so a closed, outward-wound mesh stays so.
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class Edges:
    """The undirected edges of a mesh.

    Attributes
    ----------
    a, b : ndarray (E,)
        End vertices (``a < b``).
    h0, h1 : ndarray (E,)
        Its half-edges (``h1`` is -1 on a border edge).
    of_half : ndarray (3F,)
        Edge id of every half-edge.
    key : ndarray (E,)
        ``a * V + b`` (ascending when built; :func:`flip` changes the keys of the edges it turns).
    """

    a: np.ndarray
    b: np.ndarray
    h0: np.ndarray
    h1: np.ndarray
    of_half: np.ndarray
    key: np.ndarray

    @property
    def f0(self):
        """Face of ``h0``."""
        return self.h0 // 3

    @property
    def f1(self):
        """Face of ``h1`` (-1 on border edges)."""
        return np.where(self.h1 >= 0, self.h1 // 3, -1)

    def exists(self, u, v, nv):
        """(N,) bool: whether the vertex pairs ``(u, v)`` are edges (or were, before a flip turned them)."""
        k = np.minimum(u, v) * np.int64(nv) + np.maximum(u, v)
        found = np.zeros(len(k), bool)
        for keys in (self._built, self._added):
            if keys is not None and len(keys):
                pos = np.minimum(np.searchsorted(keys, k), len(keys) - 1)
                found |= keys[pos] == k
        return found

    def __post_init__(self):  # noqa: D105
        self._built = self.key.copy()  # sorted as built; flips add their new keys to _added
        self._added = None


def edges(faces, nv):
    """Build the :class:`Edges` of ``faces`` (F, 3) over ``nv`` vertices (at most two faces an edge).

    One sort of the half-edges, with the half-edge id packed into the low digits of its edge key where that
    fits in 63 bits (a plain sort is several times faster than an argsort), else an argsort.
    """
    tail = faces.ravel()
    head = faces[:, [1, 2, 0]].ravel()
    nh = np.int64(len(tail))
    key = np.minimum(tail, head) * np.int64(nv) + np.maximum(tail, head)
    if float(nv) * float(nv) * float(max(nh, 1)) < 2.0**62:
        packed = key * nh + np.arange(nh)
        packed.sort()
        sk, order = np.divmod(packed, nh)
    else:
        order = np.argsort(key, kind="stable")
        sk = key[order]
    first = np.ones(len(sk), bool)
    first[1:] = sk[1:] != sk[:-1]
    starts = np.flatnonzero(first)
    of_half = np.empty(len(sk), np.int64)
    of_half[order] = np.cumsum(first) - 1
    h0 = order[starts]
    count = np.diff(np.append(starts, len(sk)))
    h1 = np.where(count >= 2, order[np.minimum(starts + 1, len(sk) - 1)], -1)
    ek = sk[starts]
    return Edges(ek // nv, ek % nv, h0, h1, of_half, ek)


def opposite(faces, h):
    """Return the vertex of face ``h // 3`` opposite half-edge ``h``."""
    return faces.ravel()[3 * (h // 3) + (h % 3 + 2) % 3]


def _rotated(rows, k):
    """Rows (N, 3) rotated left by ``k`` (N,): ``out[i] = rows[i, (k + [0, 1, 2]) % 3]``."""
    idx = (k[:, None] + np.arange(3)) % 3
    return np.take_along_axis(rows, idx, axis=1)


def flip(faces, et, chosen, nv):
    """Flip the chosen interior edges (no two may share a face): ``faces`` and the edge table ``et`` in place.

    The edge ``a -> b`` of face ``f0 = (a, b, c)`` and ``b -> a`` of ``f1 = (b, a, d)`` becomes ``c - d``: the
    faces ``(a, d, c)`` and ``(d, b, c)``, wound as before. The edge keeps its id; the four edges around it
    move to other half-edge slots, which ``et`` follows.
    """
    h0, h1 = et.h0[chosen], et.h1[chosen]
    f0, k0, f1, k1 = h0 // 3, h0 % 3, h1 // 3, h1 % 3
    fl = faces.ravel()
    a, b, c = fl[h0], fl[3 * f0 + (k0 + 1) % 3], fl[3 * f0 + (k0 + 2) % 3]
    d = fl[3 * f1 + (k1 + 2) % 3]
    # old slot -> new slot of the four outer edges: a->d, c->a (new f0), d->b, b->c (new f1)
    old = np.concatenate([3 * f1 + (k1 + 1) % 3, 3 * f0 + (k0 + 2) % 3, 3 * f1 + (k1 + 2) % 3, 3 * f0 + (k0 + 1) % 3])
    new = np.concatenate([3 * f0, 3 * f0 + 2, 3 * f1, 3 * f1 + 1])
    moved = et.of_half[old]
    faces[f0] = np.stack([a, d, c], 1)
    faces[f1] = np.stack([d, b, c], 1)
    et.of_half[new] = moved
    is0 = et.h0[moved] == old
    et.h0[moved[is0]] = new[is0]
    et.h1[moved[~is0]] = new[~is0]
    et.of_half[3 * f0 + 1] = chosen
    et.of_half[3 * f1 + 2] = chosen
    et.h0[chosen], et.h1[chosen] = 3 * f0 + 1, 3 * f1 + 2
    et.a[chosen], et.b[chosen] = np.minimum(c, d), np.maximum(c, d)
    et.key[chosen] = et.a[chosen] * np.int64(nv) + et.b[chosen]
    et._added = np.sort(et.key[chosen] if et._added is None else np.concatenate([et._added, et.key[chosen]]))


def independent(items_faces, priority, n_faces):
    """Choose items so that no two share a face.

    Each item touches the faces in its row of ``items_faces`` (-1 for none); it is taken where it has the
    highest priority at every face it touches. ``priority`` (N,) is positive; ties are broken by item index
    (the key is the priority quantised to 2**-38 of the largest, then the index).
    """
    n = len(priority)
    top = float(priority.max()) if n else 1.0
    q = np.floor(priority * (2.0**38 / (top if top > 0 else 1.0))).astype(np.int64)
    rank = q * np.int64(max(n, 1)) + np.arange(1, n + 1)
    best = np.zeros(n_faces + 1, np.int64)
    cols = np.where(items_faces >= 0, items_faces, n_faces)
    for j in range(cols.shape[1]):
        np.maximum.at(best, cols[:, j], rank)
    ok = np.ones(len(rank), bool)
    for j in range(cols.shape[1]):
        ok &= (cols[:, j] == n_faces) | (best[cols[:, j]] == rank)
    return ok
