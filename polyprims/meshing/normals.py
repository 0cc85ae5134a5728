"""Normals from exact gradients (face normals where they vanish and on box faces) and the vertex error figures."""

import numpy as np

from ..meshdata import _cross, _unit_or, area_weighted_normals, vertex_owners
from .records import VertexErrors


def normals_and_errors(mesh, parts, on_surface, size):
    """Set ``mesh.normals`` (and orient the faces outward); return the vertex error figures.

    Surface vertices (``on_surface``, (V,) bool) get the exact gradient direction of ``parts`` (a
    :class:`~.records.LeafParts`); cap vertices and vertices where the gradient vanishes (below 1e-9 of the
    coefficient scale: nodes, pinch points) get area-weighted face normals. ``size`` is the box's longest
    side (the scale of the ill-conditioning test). Returns a :class:`~.records.VertexErrors`.
    """
    polynomial, affine, sign = parts.polynomial, parts.affine, parts.sign
    normals = np.zeros_like(mesh.vertices)
    need = ~on_surface
    errors = VertexErrors(0.0, 0, 0)
    sel = np.flatnonzero(on_surface)
    if sel.size:
        a, b = np.ascontiguousarray(affine[:, :3]), affine[:, 3]
        obj = mesh.vertices[sel] @ np.ascontiguousarray(a.T) + b
        value, grad = polynomial.value_and_gradient(obj)
        grad = (grad @ a) * sign
        gnorm = np.linalg.norm(grad, axis=1)
        coeff_scale = np.abs(polynomial.coeffs).max()
        singular = ~(gnorm > 1e-9 * coeff_scale) | ~np.isfinite(gnorm)
        good = ~singular
        normals[sel[good]] = grad[good] / gnorm[good, None]
        need[sel[singular]] = True
        with np.errstate(divide="ignore", invalid="ignore"):
            err = np.where(value == 0, 0.0, np.abs(value) / gnorm)
            # float64 evaluation of f is uncertain by about eps * sum |terms|: where that alone moves the
            # root by more than 1e-12 of the box, the vertex is as exact as float64 allows (near singular
            # points) and is counted apart instead of in the error figure.
            ill = np.zeros(len(err), bool)
            check = np.flatnonzero(~(err <= 1e-12 * size))
            if check.size:
                magnitude = polynomial.value_and_gradient(obj[check], magnitude=True)[2]
                rounding = 16 * np.finfo(float).eps * magnitude
                ill[check] = (np.abs(value[check]) <= rounding) & ~(rounding / gnorm[check] <= 1e-12 * size)
        fine = err[~ill]
        errors = VertexErrors(float(fine.max()) if fine.size else 0.0, int(ill.sum()), int(singular.sum()))
    # Orientation: scikit-image winds triangles outward for this sign convention; check it against the
    # exact gradient on a sample of faces (cheaper than a volume) and flip everything if it ever is not.
    good_vertex = ~need
    sample = np.flatnonzero(good_vertex[mesh.faces[:, 0]])[:4096]
    if sample.size:
        v = mesh.vertices[mesh.faces[sample]]
        fn = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        if np.einsum("ij,ij->", fn, normals[mesh.faces[sample, 0]]) < 0:
            mesh.faces = mesh.faces[:, ::-1].copy()
    elif len(mesh.faces) and mesh.volume() < 0:
        mesh.faces = mesh.faces[:, ::-1].copy()
    if need.any():
        faces = mesh.faces[need[mesh.faces].any(axis=1)]
        normals[need] = _unit_or(area_weighted_normals(mesh.vertices, faces)[need], np.array([0.0, 0.0, 1.0]))
    mesh.normals = normals
    return errors


def gradient_normals(vertices, faces, face_source, face_sign, sources, *, by_faces=(), owner=None, at=None):
    """Return unit vertex normals from the exact gradient of each vertex's source primitive.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
    faces : ndarray, shape (F, 3)
    face_source : ndarray, shape (F,)
        Index into ``sources`` per face, -1 for box faces (whose vertices get no gradient normal).
    face_sign : ndarray, shape (F,)
        +1 where the face is outward for the source's ``+grad f`` (object-space ``f``), -1 where the
        face was reversed (a subtracted operand) or the leaf is ``inverse``.
    sources : list of Poly
        World-space leaves (``transform`` maps object to world).
    by_faces : collection of int, keyword-only
        Sources whose gradient's sign is meaningless on the mesh (meshed by their square-free part): their
        normals take the gradient's direction and the face's orientation.
    owner : ndarray, shape (V,), optional, keyword-only
        :func:`polyprims.meshdata.vertex_owners` of the faces, when the caller has it already.
    at : (ndarray, ndarray), optional, keyword-only
        Vertex and face indices (N,) each: normals at those vertices from those faces' sources and
        orientation (crease corners), instead of every vertex's from its owner face.

    Returns
    -------
    normals : ndarray, shape (V, 3), or (N, 3) with ``at``
        Each vertex takes the source of one of its faces (at a crease, either surface's normal). Where the
        gradient is tiny (a squared factor, a singular point) its direction still counts, oriented by the
        face; zero rows where no gradient normal exists: no face, a box face, a zero gradient.
    """
    if at is None:
        verts, owner = None, vertex_owners(len(vertices), faces) if owner is None else owner
    else:
        verts, owner = at
    normals = np.zeros((len(owner), 3))
    columns = normals.T  # views of its three columns: scatters into them are the fastest way in
    vsrc = face_source.take(owner)
    if len(owner) and owner.min() < 0:  # no face: no source (take wrapped -1 round)
        vsrc[owner < 0] = -1
    # a few sources: one pass each finds their vertices; many: count them first and skip the absent
    present = range(len(sources)) if len(sources) <= 8 else np.flatnonzero(np.bincount(vsrc + 1)[1:])
    for s in present:
        sel = np.flatnonzero(vsrc == s)
        if not len(sel):
            continue
        _, g = sources[s].world_value_gradient(
            np.take(vertices, sel if verts is None else verts[sel], axis=0), value=False
        )
        gn = np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
        good = np.isfinite(gn) & (gn > 0)
        all_good = bool(good.all())
        sign = face_sign[owner[sel]]
        # On a squared factor (meshed square-free) the gradient's size vanishes and its sign is noise, as
        # near singular points: there, and only there, the owner face's orientation decides.
        if s in by_faces:
            tiny = good
        else:
            scale = gn.mean() if all_good else (gn[good].mean() if good.any() else 0.0)
            tiny = good & (gn < 1e-6 * scale)
        if tiny.any():
            tri = np.take(vertices, faces[owner[sel[tiny]]], axis=0)
            fn = _cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            sign[tiny] = np.where(np.einsum("ji,ij->i", g[:, tiny], fn) < 0, -1.0, 1.0)
        if not all_good:
            sel, g, sign, gn = sel[good], g[:, good], sign[good], gn[good]
        factor = sign / gn
        for k in range(3):  # column by column: a scatter of (3, N) rows transposed is several times slower
            columns[k][sel] = g[k] * factor
    return normals


def output_normals(vertices, faces, face_source, face_sign, sources, by_faces=(), owner=None):
    """Return unit vertex normals of a boolean result.

    They are the exact gradients (:func:`gradient_normals`), and area-weighted face normals on box faces and
    where the gradient vanishes.
    """
    normals = gradient_normals(vertices, faces, face_source, face_sign, sources, by_faces=by_faces, owner=owner)
    bad = ~(np.einsum("ij,ij->i", normals, normals) > 0.25)  # rows are unit or zero
    if bad.any():
        near = faces[touches(bad, faces)]
        normals[bad] = _unit_or(area_weighted_normals(vertices, near)[bad], np.array([0.0, 0.0, 1.0]))
    return normals


def crease_corner_normals(vertices, faces, face_source, face_sign, sources, corners, by_faces=()):
    """Return unit normals (C, 3) of the corners (flat indices 3 * face + k) given.

    Those are the corners whose face's source is not their vertex normal's: the exact gradient of the face's
    source (:func:`gradient_normals`), the face's own normal on box faces and where the gradient vanishes.
    """
    at = faces.ravel()[corners], corners // 3
    normals = gradient_normals(vertices, faces, face_source, face_sign, sources, by_faces=by_faces, at=at)
    bad = np.flatnonzero(~(np.einsum("ij,ij->i", normals, normals) > 0.25))
    if len(bad):
        tri = np.take(vertices, faces[at[1][bad]], axis=0)
        normals[bad] = _unit_or(_cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), np.array([0.0, 0.0, 1.0]))
    return normals


def touches(mask, faces):
    """(F,) bool: faces with a corner where the vertex mask (V,) is True."""
    return mask[faces[:, 0]] | mask[faces[:, 1]] | mask[faces[:, 2]]
