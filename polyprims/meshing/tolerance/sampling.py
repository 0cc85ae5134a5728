"""Figures of a finished mesh: sampled distance to the surfaces and triangle quality.

The sampled deviation is measured at every edge midpoint and at an interior point of every triangle (halfway
between the centroid and one corner, which cycles from face to face). A Newton step
along the exact gradient moves a sample ``p`` to ``q`` near the surface; the closest point is then taken on
the surface's linearisation at ``q`` (the foot of ``p`` on the tangent plane at ``q``, moved along the gradient
onto the linearised surface), and the figure is the distance from ``p`` to it (second-order accurate; one
Newton step alone overestimates by about ``d |grad^2 f| / |grad f|`` relatively). Where the gradient changes
much between ``p`` and ``q`` (next to a thin tube's axis, where it vanishes) that figure is capped by the
distance to the nearest root of ``f`` along the gradient line at ``p`` (:func:`polyprims.roots.real_roots`) and
by the nearest sign change on a 9³ grid about ``p`` within that figure (next to a node, where the nearest surface
point lies along no line the gradient shows).
Cap faces lie in their planes and are skipped.
"""

import numpy as np

from .geometry import column_dot, cross, dot, norm


def sample_points(mesh):
    """Return (points (3, N), source (N,)): the sample points of the surface faces (see module docstring)."""
    surf = np.flatnonzero(mesh.face_source >= 0)
    f = mesh.faces[surf]
    src = mesh.face_source[surf]
    v = mesh.vertices.T.copy()  # (3, V): gathers of whole coordinate rows (np.take: several times faster)
    # edge midpoints, each edge once (from its half-edge with the smaller vertex first)
    tail, head = f.ravel(), f[:, [1, 2, 0]].ravel()
    own = tail < head
    mids = 0.5 * (np.take(v, tail[own], axis=1) + np.take(v, head[own], axis=1))
    # one interior point a face, halfway between the centroid and a corner (the corner cycles): barycentric
    # (4, 1, 1) / 6 rotated
    corner = f[np.arange(len(f)), np.arange(len(f)) % 3]
    inner = sum(np.take(v, f[:, k], axis=1) for k in range(3)) / 6.0 + 0.5 * np.take(v, corner, axis=1)
    return np.concatenate([mids, inner], axis=1), np.concatenate([np.repeat(src, 3)[own], src])


def sampled_deviation(mesh, *, chunk=1 << 16):
    """Largest distance (world units) from the sample points to their surfaces (module docstring)."""

    def value_gradient(s, p):
        return mesh.sources[s].world_value_gradient(p.T)

    pts, src = sample_points(mesh)
    worst = 0.0
    for s in np.unique(src).tolist():
        mine = pts[:, src == s]
        for start in range(0, mine.shape[1], chunk):
            p = mine[:, start : start + chunk]
            f, g = value_gradient(s, p)
            with np.errstate(divide="ignore", invalid="ignore"):
                q = p - (f / column_dot(g, g)) * g
                f2, g2 = value_gradient(s, q)
                gg2 = column_dot(g2, g2)
                # the foot of p on the tangent plane at q, moved along the gradient onto the linearised surface
                foot = p - (column_dot(p - q, g2) / gg2) * g2
                closest = foot - ((f2 + column_dot(g2, foot - q)) / gg2) * g2
                d = column_dot(closest - p, closest - p)
                # where the gradient turns or shrinks between p and q (p next to a thin tube's axis, where it
                # vanishes) the linearisation means nothing: the nearest root along the gradient line at p
                # bounds the distance from above
                dg = g2 - g
                odd = np.flatnonzero(column_dot(dg, dg) > _TURN**2 * column_dot(g, g))
            if odd.size:
                d[odd] = np.minimum(d[odd], _along_gradient(mesh.sources[s], p[:, odd], g[:, odd], d[odd]))
                d[odd] = np.minimum(d[odd], _in_ball(mesh.sources[s], p[:, odd], d[odd]))
            d = d[np.isfinite(d)]
            worst = max(worst, float(np.sqrt(d.max())) if d.size else 0.0)
    return worst


_TURN = 0.1
"""The gradient may change by this fraction between a sample and its Newton step before the root is looked for."""


def _along_gradient(source, p, g, reach2):
    """Squared distances (N,) from ``p`` (3, N) to the nearest root of f along the gradient ``g`` at each point.

    Roots are looked for within ``sqrt(reach2)`` (N,) either way; inf where there is none (or no gradient).
    """
    from ...roots import real_roots

    out = np.full(p.shape[1], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = g / np.sqrt(column_dot(g, g))
        reach = np.sqrt(reach2)
    use = np.flatnonzero(np.isfinite(u).all(axis=0) & np.isfinite(reach) & (reach > 0))
    if not use.size:
        return out
    affine = source.world_to_object
    origins = p[:, use].T @ affine[:, :3].T + affine[:, 3]
    coeffs = source.polynomial.restrict(origins, u[:, use].T @ affine[:, :3].T)
    roots, offsets = real_roots(coeffs, -reach[use], reach[use])
    near = np.full(len(use), np.inf)
    np.minimum.at(near, np.repeat(np.arange(len(use)), np.diff(offsets)), np.abs(roots))
    out[use] = near**2
    return out


_BALL = np.stack(np.meshgrid(*[np.linspace(-1.0, 1.0, 9)] * 3, indexing="ij"), axis=0).reshape(3, -1)
_BALL_R = np.sqrt(column_dot(_BALL, _BALL)).reshape(9, 9, 9)


def _in_ball(source, p, reach2, *, chunk=1024):
    """Squared distance bounds (N,) from ``p`` (3, N) to the surface, by a grid of 9³ nodes over a cube.

    The cube is ``±sqrt(reach2)`` about each point; a grid edge inside the ball of that radius whose ends have
    opposite signs holds a surface point no farther than its farther end (next to a node, where the nearest
    surface point lies along no line the gradient shows). inf where no edge qualifies.
    """
    out = np.full(p.shape[1], np.inf)
    reach = np.sqrt(np.where(np.isfinite(reach2), reach2, 0.0))
    for c0 in range(0, p.shape[1], chunk):
        r = reach[c0 : c0 + chunk]
        pts = p[:, c0 : c0 + chunk, None] + r[None, :, None] * _BALL[:, None, :]
        value = source.evaluate(pts.reshape(3, -1).T).reshape(-1, 9, 9, 9)
        best = np.full(len(r), np.inf)
        for axis in (1, 2, 3):
            lo, hi = [slice(None)] * 4, [slice(None)] * 4
            lo[axis], hi[axis] = slice(None, -1), slice(1, None)
            far = np.maximum(_BALL_R[tuple(lo[1:])], _BALL_R[tuple(hi[1:])])
            change = (value[tuple(lo)] * value[tuple(hi)] < 0) & (far <= 1.0)
            best = np.minimum(best, np.where(change, far, np.inf).reshape(len(r), -1).min(axis=1))
        out[c0 : c0 + chunk] = np.where(r > 0, (best * r) ** 2, np.inf)
    return out


def min_angles(vertices, faces):
    """Smallest angle of every triangle ``faces`` (F, 3) of ``vertices`` (V, 3), degrees (F,).

    Every corner's angle is ``arctan2(|e0 x e1|, cos part)`` with the same first argument (twice the area), so
    the smallest is the one with the largest dot product.
    """
    p = [vertices[faces[:, k]] for k in range(3)]
    e = [p[(k + 1) % 3] - p[k] for k in range(3)]  # edge k runs from corner k to corner k + 1
    largest = np.maximum.reduce([-dot(e[k], e[k - 1]) for k in range(3)])
    return np.degrees(np.arctan2(norm(cross(e[0], e[1])), largest))


def quality(mesh):
    """Measure ``min_angle_20``, ``min_angle`` (degrees) and ``zero_area_triangles``.

    ``min_angle_20`` is the fraction of triangles with every angle at least 20 degrees.
    """
    if not len(mesh.faces):
        return {"min_angle_20": 1.0, "min_angle": None, "zero_area_triangles": 0}
    a = min_angles(mesh.vertices, mesh.faces)
    return {
        "min_angle_20": float(np.mean(a >= 20.0)),
        "min_angle": float(a.min()),
        "zero_area_triangles": int(np.count_nonzero(a == 0)),
    }
