"""Connected components of an undirected graph in plain NumPy (no SciPy needed inside Blender).

Hooking and pointer jumping (Shiloach–Vishkin style): every edge hooks the larger of its two roots
onto the smaller, then every label jumps to its root; a handful of vectorised rounds for mesh graphs.
"""

import numpy as np


def connected_components(n, edges):
    """Label the connected parts of a graph.

    Parameters
    ----------
    n : int
        Number of nodes, ``0 .. n-1``.
    edges : array_like of int, shape (E, 2)
        Undirected edges (self loops and repeats are fine).

    Returns
    -------
    count : int
        Number of parts (isolated nodes count as parts).
    labels : ndarray of int64, shape (n,)
        Part of each node, numbered ``0 .. count-1`` in order of each part's smallest node.

    Examples
    --------
    >>> connected_components(5, [[0, 1], [3, 4]])
    (3, array([0, 0, 1, 2, 2]))
    """
    parent = np.arange(n, dtype=np.int64)
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    while len(e):
        pa, pb = parent[e[:, 0]], parent[e[:, 1]]
        keep = pa != pb
        if not keep.any():
            break
        e, pa, pb = e[keep], pa[keep], pb[keep]
        np.minimum.at(parent, np.maximum(pa, pb), np.minimum(pa, pb))
        while True:
            jumped = parent[parent]
            if np.array_equal(jumped, parent):
                break
            parent = jumped
    roots, labels = np.unique(parent, return_inverse=True)
    return len(roots), labels.ravel().astype(np.int64)
