"""Target edge lengths from the exact curvature, and the number of subdivision levels per face.

A triangle with its corners on a surface of principal curvatures ``k1``, ``k2`` (``|k2| <= |k1|``) deviates from
it, to second order, by ``e(l) = 1/2 sum_{i<j} l_i l_j h_ij`` at barycentric ``l``, with ``h_ij = d_ij^T K d_ij``
for the edge vectors ``d_ij`` in the tangent plane and ``K`` the second fundamental form. The largest ``|e|`` of
an equilateral triangle of side ``L`` over all its orientations is ``c(k2 / k1) |k1| L^2``: ``1/6`` on a sphere,
``1/8`` on a cylinder (an edge across the axis), ``1/8`` on saddles. So the side that meets a deviation ``e`` is
``sqrt(e / (c |k1|))`` (the issue's ``sqrt(6 t / k)`` on a sphere).

A face whose edge midpoints, projected onto the surface, moved by ``s_ij`` has ``h_ij = 8 s_ij`` (signed along
the face normal); its predicted deviation is the largest ``|e|`` over the face, and each subdivision into four
divides it by four.
"""

from functools import cache

import numpy as np

__all__ = ["principal_curvatures", "curvature_metric", "deviation_from_sagittas"]


def _lattice(n):
    return np.array([(i, j, n - i - j) for i in range(n + 1) for j in range(n + 1 - i)], dtype=np.float64) / n


def principal_curvatures(gradient, hessian):
    """Principal curvatures and directions at surface points from the exact gradient (3, N) and Hessian (3, 3, N).

    Returns ``k1``, ``k2`` (N,) with ``|k2| <= |k1|`` and the unit tangent directions ``d1``, ``d2`` (3, N) of
    each; zero curvatures where the gradient vanishes (the caller treats those points as singular).
    """
    g = gradient
    gl = np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
    ok = gl > 0
    n = g / np.where(ok, gl, 1.0)
    # a tangent basis: the axis least aligned with n, crossed with n
    pick = np.argmin(np.abs(n), axis=0)
    axis = np.zeros_like(n)
    axis[pick, np.arange(n.shape[1])] = 1.0
    t1 = np.cross(n.T, axis.T).T
    t1 /= np.maximum(np.sqrt((t1 * t1).sum(axis=0)), 1e-300)
    t2 = np.cross(n.T, t1.T).T
    inv = np.where(ok, 1.0 / np.where(ok, gl, 1.0), 0.0)
    a = (t1 * np.einsum("ijn,jn->in", hessian, t1)).sum(axis=0) * inv
    b = (t1 * np.einsum("ijn,jn->in", hessian, t2)).sum(axis=0) * inv
    c = (t2 * np.einsum("ijn,jn->in", hessian, t2)).sum(axis=0) * inv
    mean, gap = 0.5 * (a + c), np.sqrt(0.25 * (a - c) ** 2 + b * b)
    hi, lo = mean + gap, mean - gap
    first = np.abs(hi) >= np.abs(lo)
    k1, k2 = np.where(first, hi, lo), np.where(first, lo, hi)
    # eigenvector of [[a, b], [b, c]] for k1: (b, k1 - a) or (k1 - c, b), whichever is longer
    u1, v1 = b, k1 - a
    u2, v2 = k1 - c, b
    use2 = u2 * u2 + v2 * v2 > u1 * u1 + v1 * v1
    u, v = np.where(use2, u2, u1), np.where(use2, v2, v1)
    r = np.sqrt(u * u + v * v)
    round_ = r <= 1e-12 * (np.abs(a) + np.abs(c) + np.abs(b) + 1e-300)  # umbilic: any direction
    u, v = np.where(round_, 1.0, u / np.where(round_, 1.0, r)), np.where(round_, 0.0, v / np.where(round_, 1.0, r))
    d1 = u * t1 + v * t2
    d2 = -v * t1 + u * t2
    return k1, k2, d1, d2


def curvature_metric(k1, k2, d1, d2, deviation, stretch):
    """Metric tensors (3, 3, N) whose unit-length equilateral triangles deviate by at most ``deviation``.

    ``M = |k1| / (6 e) d1 d1^T + max(|k2| / (6 e), |k1| / (6 e) / stretch^2) d2 d2^T``: the second fundamental
    form, made positive (a saddle's deviation is bounded by its absolute value's) and at most ``stretch``
    times longer along ``d2`` than along ``d1`` (so that the triangles keep their angles).
    """
    m1 = np.abs(k1) / (6.0 * deviation)
    m2 = np.maximum(np.abs(k2) / (6.0 * deviation), m1 / (stretch * stretch))
    return m1 * d1[:, None] * d1[None] + m2 * d2[:, None] * d2[None]


@cache
def _prediction_pairs(n=12):
    lam = _lattice(n)
    lam = lam[(lam < 1).all(axis=1)]
    return (0.5 * lam[:, [0, 1, 2]] * lam[:, [1, 2, 0]]).T.copy()  # (3, P)


def deviation_from_sagittas(sagitta):
    """Predicted largest deviation (F,) of faces from the signed sagittas (F, 3) of their edges ``k -> k+1``.

    ``h_ij = 8 s_ij``; the maximum of ``|e|`` over a lattice of the face (module docstring).
    """
    return np.abs((8.0 * sagitta) @ _prediction_pairs()).max(axis=1)
