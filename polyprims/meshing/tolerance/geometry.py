"""Vector helpers: row-wise for (N, 3) arrays, and the column-wise dot product of (3, N) arrays.

The row-wise ones work column by column: NumPy's cross and norm are slow on short rows.
"""

import numpy as np


def cross(a, b):
    """Row-wise cross product of (N, 3) arrays."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def dot(a, b):
    """Row-wise dot product (N,)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def norm(a):
    """Row-wise length (N,)."""
    return np.sqrt(dot(a, a))


def unit(a):
    """Rows scaled to unit length (zero rows stay zero)."""
    n = norm(a)
    return a / np.where(n > 0, n, 1.0)[..., None]


def column_dot(a, b):
    """Column-wise dot product of (3, N) arrays (N,)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def circumcentres(tri):
    """Circumcentres (F, 3) of triangles (F, 3, 3); the centroid for degenerate ones."""
    a, b = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    n = cross(a, b)
    nn = dot(n, n)
    ok = nn > 0
    num = cross(n, a) * dot(b, b)[:, None] + cross(b, n) * dot(a, a)[:, None]
    cc = tri[:, 0] + num / (2.0 * np.where(ok, nn, 1.0))[:, None]
    return np.where(ok[:, None], cc, tri.mean(axis=1))
