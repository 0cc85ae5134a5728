"""The grid of a leaf: node coordinates for a box and a resolution, the memory a grid needs, cap faces."""

import numpy as np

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
