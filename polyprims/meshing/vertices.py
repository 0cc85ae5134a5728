"""Vertex placement: each marching-cubes edge midpoint moved, in float64, onto the root of its edge polynomial."""

import numpy as np

from .. import roots as _roots

AT_NODE = 2.0**-40
"""Fraction of its edge within which a root counts as lying on the node at the edge's end (about 1e-12 of the
step: the vertex moved onto the node is at most that far off the surface)."""


def place_vertices(verts, axes, gp, lines, method):
    """Exact float64 vertex positions from marching-cubes midpoints (``verts`` in padded index units).

    Returns (vertices (V, 3), weld keys (V,) int64 (node index for vertices on a node, else unique),
    on_surface (V,) bool (False for cap vertices on edges into the padding), nudge (V, 3): for a surface
    vertex that landed on a node, the vector along its edge to the edge's other end, else zero).
    """
    shape = np.array([len(a) for a in axes])
    v2 = np.rint(verts * 2.0).astype(np.int64)
    odd = (v2 & 1).astype(bool)
    axis = np.argmax(odd, axis=1)
    node = (v2 - odd) // 2 - 1  # start node of the edge, unpadded (may be -1 on the edge axis)
    rows = np.arange(len(v2))
    start = node[rows, axis]
    cap_low = start < 0
    cap_high = start >= shape[axis] - 1
    on_surface = ~(cap_low | cap_high)
    idx = node.copy()
    idx[rows[cap_low], axis[cap_low]] = 0
    vertices = np.empty((len(v2), 3))
    for a in range(3):
        vertices[:, a] = axes[a][np.clip(idx[:, a], 0, shape[a] - 1)]
    at_node = ~on_surface
    nudge = np.zeros_like(vertices)
    sel = np.flatnonzero(on_surface)
    ax = axis[sel]
    i = idx[sel, ax]
    columns = np.empty((lines[0].shape[0], sel.size))  # edge polynomials, one column each
    lo, hi = np.empty(sel.size), np.empty(sel.size)
    for a in range(3):
        mine = np.flatnonzero(ax == a)
        others = [b for b in range(3) if b != a]
        columns[:, mine] = lines[a][:, idx[sel[mine], others[0]], idx[sel[mine], others[1]]]
        lo[mine], hi[mine] = gp.params[a][i[mine]], gp.params[a][i[mine] + 1]
    s = _edge_roots(columns, lo, hi, method)
    world = gp.centre[ax] + gp.half[ax] * s
    for a in range(3):
        mine = np.flatnonzero(ax == a)
        ia = i[mine]
        x0, x1 = axes[a][ia], axes[a][ia + 1]
        x = np.clip(world[mine], x0, x1)
        # A root within AT_NODE of its edge from a node is that node (a surface through grid nodes): the
        # vertices there weld instead of leaving triangles with an edge of a few ulps.
        near = AT_NODE * (x1 - x0)
        at_lo = (s[mine] <= lo[mine]) | (x - x0 <= near)
        at_hi = ~at_lo & ((s[mine] >= hi[mine]) | (x1 - x <= near))
        x[at_lo] = x0[at_lo]
        x[at_hi] = x1[at_hi]
        vertices[sel[mine], a] = x
        idx[sel[mine[at_hi]], a] += 1
        at_node[sel[mine[at_lo | at_hi]]] = True
        nudge[sel[mine[at_lo]], a] = x1[at_lo] - x0[at_lo]
        nudge[sel[mine[at_hi]], a] = x0[at_hi] - x1[at_hi]
    node_key = (idx[:, 0] * shape[1] + idx[:, 1]) * shape[2] + idx[:, 2]
    keys = np.where(at_node, node_key, shape.prod() + rows)
    return vertices, keys, on_surface, nudge


def _edge_roots(columns, lo, hi, method):
    """Return a root of each polynomial in [lo, hi] where the ends have opposite classes.

    ``columns`` (n+1, M) holds one polynomial per column, highest degree first. ``method`` 'sturm' /
    'closed' asks :func:`polyprims.roots.real_roots` and takes the first root in the edge; polynomials
    without one there (the node classes come from a separately rounded evaluation) and method 'auto'
    go to :func:`polyprims.roots.bracketed_roots`. Returns (M,) parameters in [lo, hi].
    """
    out = np.full(columns.shape[1], np.nan)
    if method in ("sturm", "closed"):
        r, off = _roots.real_roots(columns.T, lo, hi, method=method)
        has = off[1:] > off[:-1]
        out[has] = r[off[:-1][has]]
    todo = np.flatnonzero(np.isnan(out))
    if todo.size == out.size:
        return _roots.bracketed_roots(columns, lo, hi)
    if todo.size:
        out[todo] = _roots.bracketed_roots(columns[:, todo], lo[todo], hi[todo])
    return out
