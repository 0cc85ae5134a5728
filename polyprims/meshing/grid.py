"""The grid of a leaf: node coordinates, the memory a grid needs, node classes, marching cubes, cap faces."""

import numpy as np

from ..gridpoly import GridPolynomial
from ..polynomial import Polynomial

from ..limits import check_bounds, check_resolution


def grid_axes(bounds, resolution):
    """Node coordinates of the grid for ``bounds`` and ``resolution``.

    Parameters
    ----------
    bounds : ((x0, y0, z0), (x1, y1, z1))
        Finite, with ``x0 < x1`` etc.
    resolution : int
        Nodes along the longest side (:data:`polyprims.limits.RESOLUTION_MIN` to ``RESOLUTION_MAX``).

    Returns
    -------
    tuple of three ndarrays
        Ascending coordinates, the first and last exactly the box faces. Shorter sides get
        ``ceil(side / step) + 1`` nodes (at least 2), so their step is at most the longest side's.
    """
    lo, hi = check_bounds(bounds)
    resolution = check_resolution(resolution)
    size = hi - lo
    step = size.max() / (resolution - 1)
    counts = np.maximum(2, np.ceil(size / step - 1e-9).astype(np.int64) + 1)
    axes = []
    for a in range(3):
        n = int(counts[a])
        xs = lo[a] + size[a] * (np.arange(n) / (n - 1))
        xs[0], xs[-1] = lo[a], hi[a]
        axes.append(xs)
    return tuple(axes)


def estimate_bytes(shape):
    """Peak memory (bytes) the mesher plans for a grid of ``shape = (nx, ny, nz)`` nodes.

    The padded float32 class volume (4 bytes a node), one boolean class array and boolean temporaries
    (about 3 bytes a node), the evaluation chunk (64 MiB) and the surface arrays at 400 bytes per
    vertex for a surface of twice the box's area in grid cells (a surface far larger than that, such as
    a dense foam, can exceed the estimate).
    """
    nx, ny, nz = (int(v) for v in shape)
    nodes = nx * ny * nz
    padded = (nx + 2) * (ny + 2) * (nz + 2)
    surface_cells = 4 * (nx * ny + ny * nz + nz * nx)
    return 4 * padded + 3 * nodes + (64 << 20) + 400 * surface_cells


def box_face_source(vertices, faces, box):
    """0 for surface triangles, -1 for triangles lying in one face of the box."""
    bits = np.zeros(len(vertices), np.uint8)
    for a in range(3):
        for side in range(2):
            bits |= (vertices[:, a] == box[side, a]).astype(np.uint8) << (2 * a + side)
    cap = (bits[faces[:, 0]] & bits[faces[:, 1]] & bits[faces[:, 2]]) != 0
    return np.where(cap, -1, 0).astype(np.int32)


def node_classes(parts, axes):
    """Return the grid polynomial and the class of every node: inside where ``sign * f < 0``.

    Parameters
    ----------
    parts : LeafParts
    axes : tuple of three ndarrays
        Node coordinates.

    Returns
    -------
    gp : GridPolynomial
        The polynomial in the grid's centred parameters, scaled by a power of two (and by ``sign``) so that its
        coefficients are O(1): float32 node values neither overflow nor underflow, and the scaling is exact.
    inside : ndarray of bool, shape (nx, ny, nz)
        ``f == 0`` counts as outside.
    """
    gp = GridPolynomial(parts.polynomial, *axes, affine=parts.affine)
    big = np.abs(gp.local.coeffs).max()
    scale = parts.sign * np.ldexp(1.0, -int(np.frexp(big)[1]))
    gp.local = Polynomial(gp.local.coeffs * scale, gp.local.order)
    values = np.empty(tuple(len(a) for a in axes), np.float32)
    gp.values(out=values)
    return gp, values < 0


def contour(inside):
    """Marching cubes (Lorensen and Cline's tables, from scikit-image) on the node classes.

    Cells with no inside corner give no triangles, so it runs only on the index box of the inside nodes grown
    by one layer, padded with outside values where that box reaches the bounds (the solid closes there).

    Returns
    -------
    verts : ndarray, shape (V, 3)
        Edge midpoints in padded index units of the full grid (index + 1; a half-integer coordinate names the
        edge's axis).
    faces : ndarray, shape (F, 3)
    """
    from skimage.measure import marching_cubes

    proj = inside.any(axis=2)
    xs, ys = np.flatnonzero(proj.any(axis=1)), np.flatnonzero(proj.any(axis=0))
    x0, x1, y0, y1 = xs[0], xs[-1] + 1, ys[0], ys[-1] + 1
    zs = np.flatnonzero(inside[x0:x1, y0:y1].any(axis=(0, 1)))
    z0, z1 = zs[0], zs[-1] + 1
    lo = np.maximum(np.array([x0, y0, z0]) - 1, 0)
    hi = np.minimum(np.array([x1, y1, z1]) + 1, inside.shape)
    vol = np.ones(tuple(hi - lo + 2), np.float32)
    vol[1:-1, 1:-1, 1:-1][inside[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]] = -1.0
    verts, faces, _, _ = marching_cubes(vol, 0.0, method="lorensen", allow_degenerate=True)
    return verts.astype(np.float64) + lo, faces
