"""Shapes and mesh checks shared by the CSG tests: analytic primitives and a NumPy containment test."""

import numpy as np

from polyprims.polynomial import Polynomial
from polyprims.shapes import CSG, Poly


def sphere(radius=1.0, centre=(0.0, 0.0, 0.0), **modifiers):
    """x² + y² + z² − r² as a quadric, translated to ``centre``."""
    p = Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, 0, 0, 0, -radius * radius], **modifiers)
    return p.translated(centre)


def plane(normal, d, **modifiers):
    """POV's ``plane { normal, d }``: inside where n̂·p < d."""
    return Poly.from_pov("plane", [*normal, d], **modifiers)


def box(lo, hi, **modifiers):
    """Return a box as the intersection of six planes (inside where every plane is negative)."""
    faces = [
        plane((-1, 0, 0), -lo[0]),
        plane((1, 0, 0), hi[0]),
        plane((0, -1, 0), -lo[1]),
        plane((0, 1, 0), hi[1]),
        plane((0, 0, -1), -lo[2]),
        plane((0, 0, 1), hi[2]),
    ]
    return CSG("intersection", faces, **modifiers)


def torus(major=1.0, minor=0.3, **modifiers):
    """POV's torus (in the xz plane, axis y): (x²+y²+z²+R²−r²)² − 4R²(x²+z²)."""
    s = Polynomial.from_terms({(2, 0, 0): 1, (0, 2, 0): 1, (0, 0, 2): 1, (0, 0, 0): major**2 - minor**2})
    q = Polynomial.from_terms({(2, 0, 0): 4 * major**2, (0, 0, 2): 4 * major**2})
    return Poly(s * s - q, "quartic", **modifiers)


def boundary_edges(faces):
    """Directed edges (E, 2) whose reverse does not occur: the boundary of an open oriented mesh."""
    e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).astype(np.int64)
    n = np.int64(e.max() + 1) if len(e) else np.int64(1)
    return e[~np.isin(e[:, 1] * n + e[:, 0], e[:, 0] * n + e[:, 1])]


def parity_inside(mesh, points, *, rays=3, seed=0, chunk=256):
    """Points inside a closed triangle mesh, by the parity of ray crossings (majority of ``rays`` directions).

    Each direction is +z after a random rotation of mesh and points, so rays are in general position
    with respect to the grid-aligned mesh; a bounding-box prefilter keeps the work near O(N + F + hits).

    Parameters
    ----------
    mesh : Mesh
        Closed.
    points : ndarray, shape (N, 3)

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    rng = np.random.default_rng(seed)
    votes = np.zeros(len(points), dtype=np.int64)
    for _ in range(rays):
        rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        tri = (mesh.vertices @ rot.T)[mesh.faces]
        pts = points @ rot.T
        lo, hi = tri.min(axis=1), tri.max(axis=1)
        count = np.zeros(len(pts), dtype=np.int64)
        for s in range(0, len(pts), chunk):
            p = pts[s : s + chunk]
            mask = (
                (p[:, None, 0] >= lo[None, :, 0])
                & (p[:, None, 0] <= hi[None, :, 0])
                & (p[:, None, 1] >= lo[None, :, 1])
                & (p[:, None, 1] <= hi[None, :, 1])
                & (p[:, None, 2] < hi[None, :, 2])
            )
            pi, fi = np.nonzero(mask)
            a, b, c = tri[fi, 0], tri[fi, 1], tri[fi, 2]
            q = p[pi]
            d = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
            with np.errstate(divide="ignore", invalid="ignore"):
                l1 = ((b[:, 1] - c[:, 1]) * (q[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (q[:, 1] - c[:, 1])) / d
                l2 = ((c[:, 1] - a[:, 1]) * (q[:, 0] - c[:, 0]) + (a[:, 0] - c[:, 0]) * (q[:, 1] - c[:, 1])) / d
            l3 = 1.0 - l1 - l2
            z = l1 * a[:, 2] + l2 * b[:, 2] + l3 * c[:, 2]
            hit = (d != 0) & (l1 >= 0) & (l2 >= 0) & (l3 >= 0) & (z > q[:, 2])
            count[s : s + chunk] = np.bincount(pi[hit], minlength=len(p))
        votes += count % 2
    return 2 * votes > rays


def _distance(poly, points):
    """Return |f| / |grad f| of a world-space Poly at points (N, 3), from its world polynomial.

    That is independent of the transform-per-point path the mesher and the CSG layer use.
    """
    return np.abs(poly.evaluate(points)) / np.linalg.norm(poly.world_polynomial().gradient(points), axis=1)


def face_surfaces(m):
    """Per face a surface id: its source (>= 0), or for faces on a box -1 - p with ``planes[p] = (axis, value)``.

    A box face's plane is the axis along which its corners' coordinates spread least, at their median.
    """
    sid = m.face_source.astype(np.int64).copy()
    cap = np.flatnonzero(sid < 0)
    tri = m.vertices[m.faces[cap]]
    axis = np.argmin(tri.max(axis=1) - tri.min(axis=1), axis=1)
    value = np.median(tri[np.arange(len(cap)), :, axis], axis=1)
    planes, index = np.unique(np.stack([axis, value], axis=1), axis=0, return_inverse=True)
    sid[cap] = -1 - index.ravel()
    return sid, planes


def crease_distances(m, *, shown=None):
    """Every vertex on two or more surfaces, with its largest distance to them and its number of surfaces.

    ``shown`` maps source indices to the Poly to measure instead (the exact factor of a squared one).
    Returns (vertices (K,), distance (K,), surfaces (K,)).
    """
    sid, planes = face_surfaces(m)
    pairs = np.unique(np.stack([m.faces.ravel(), np.repeat(sid, 3)], axis=1), axis=0)
    count = np.bincount(pairs[:, 0], minlength=len(m.vertices))
    pairs = pairs[count[pairs[:, 0]] >= 2]
    dist = np.zeros(len(pairs))
    for s in np.unique(pairs[:, 1]):
        rows = np.flatnonzero(pairs[:, 1] == s)
        p = m.vertices[pairs[rows, 0]]
        if s >= 0:
            dist[rows] = _distance((shown or {}).get(int(s), m.sources[s]), p)
        else:
            axis, value = planes[-1 - s]
            dist[rows] = np.abs(p[:, int(axis)] - value)
    verts = np.flatnonzero(count >= 2)
    worst = np.zeros(len(m.vertices))
    np.maximum.at(worst, pairs[:, 0], dist)
    return verts, worst[verts], count[verts]


def rim_distances(m, clip):
    """Return the rim vertices of a clipped result and their largest distances to the clip and their faces' surfaces."""
    rim = np.unique(boundary_edges(m.faces))
    out = _distance(clip, m.vertices[rim])
    for k, source in enumerate(m.sources):
        on = np.zeros(len(m.vertices), bool)
        on[m.faces[m.face_source == k].ravel()] = True
        sel = np.flatnonzero(on[rim])
        out[sel] = np.maximum(out[sel], _distance(source, m.vertices[rim[sel]]))
    return rim, out


def turned_over(m):
    """Mark the surface triangles facing against their surface's gradient (more than 60 degrees off it).

    Per source the majority's orientation counts as outward (a subtracted operand faces the other way).
    Slivers standing on edge across the surface (where it is tangent to a grid plane, or along a crease at
    a shallow angle) are not turned over: their normals are about perpendicular to the gradient.
    """
    tri = m.vertices[m.faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = tri.mean(axis=1)
    out = np.zeros(len(m.faces), bool)
    for k, source in enumerate(m.sources):
        sel = np.flatnonzero(m.face_source == k)
        g = source.world_polynomial().gradient(centre[sel])
        cos = np.einsum("ij,ij->i", normal[sel], g) / (np.linalg.norm(normal[sel], axis=1) * np.linalg.norm(g, axis=1))
        out[sel] = cos * np.sign(np.sign(cos).sum()) < -0.5
    return out
