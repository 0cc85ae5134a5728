"""Local refinement: remesh the box around significant hidden crossings finer and splice it in."""

from dataclasses import replace

import numpy as np

from ..errors import PolyprimsError
from ..meshdata import Mesh
from .grid import grid_axes
from .normals import normals_and_errors
from .records import GridResult, HiddenScan
from .stats import Message

MAX_LOCAL_DEPTH = 3


def refine_locally(poly, axes, result, parts, *, options, depth):
    """Remesh the box around the significant hidden crossings finer and splice it into the coarse mesh.

    Used by ``refine='auto'`` when doubling the whole grid would exceed the budget. The box around the
    crossings (two coarse steps of margin, on coarse grid planes) is meshed by :func:`mesh_leaf` at twice
    the coarse resolution with ``refine='auto'`` (which may refine again, locally, inside it); the coarse
    solid minus that box and the fine solid are united by manifold3d. The coarse surface's vertices on the
    box faces are then moved onto the exact surface within their face plane.

    Parameters
    ----------
    poly : Poly or Polynomial
        The primitive (meshed again in the box).
    axes : tuple of three ndarrays
        The coarse grid.
    result : GridResult
        The coarse pass.
    parts : LeafParts
        The primitive's parts as meshed (after the square-free step).
    options : MeshOptions, keyword-only
    depth : int, keyword-only
        Nesting of local refinements so far.

    Returns
    -------
    GridResult or None
        The spliced mesh, with the fine box's hidden-crossing figures and a ``refined-locally`` message;
        None when the box would not fit the budget or manifold3d fails, so that the caller keeps the
        coarse mesh and warns.
    """
    import manifold3d

    from .leaf import mesh_leaf

    coarse = result.mesh
    where = result.scan.where
    steps = np.array([a[1] - a[0] if len(a) > 1 else 1.0 for a in axes])
    first = np.array([a[0] for a in axes])
    last = np.array([len(a) - 1 for a in axes])
    lo_i = np.clip(np.floor((where.min(axis=0) - first) / steps).astype(np.int64) - 2, 0, last)
    hi_i = np.clip(np.ceil((where.max(axis=0) - first) / steps).astype(np.int64) + 2, 0, last)
    hi_i = np.maximum(hi_i, np.minimum(lo_i + 1, last))
    lo = np.array([axes[a][lo_i[a]] for a in range(3)])
    hi = np.array([axes[a][hi_i[a]] for a in range(3)])
    if np.any(hi <= lo):
        return None
    sub_res = 2 * int((hi_i - lo_i).max()) + 1
    if np.prod([len(a) for a in grid_axes((lo, hi), sub_res)]) > options.max_nodes:
        return None
    try:
        fine = mesh_leaf(
            poly, (tuple(lo), tuple(hi)), sub_res, options=replace(options, refine="auto"), _depth=depth + 1
        )
    except PolyprimsError:  # over the memory budget: keep the coarse mesh (the caller warns)
        return None
    parts_out = [coarse.to_manifold(), Mesh.box(lo, hi).to_manifold(), fine.to_manifold()]
    if any(m.status() != manifold3d.Error.NoError for m in parts_out):
        return None
    joined = (parts_out[0] - parts_out[1]) + parts_out[2]
    if joined.status() != manifold3d.Error.NoError:
        return None
    mesh = Mesh.from_manifold(joined)
    mesh.vertices = mesh.vertices.copy()  # writable: the seam vertices move below
    on_surface = np.zeros(len(mesh.vertices), bool)
    on_surface[mesh.faces[mesh.face_source >= 0].ravel()] = True
    on_surface[mesh.faces[mesh.face_source < 0].ravel()] = False
    _snap_to_planes(mesh.vertices, on_surface, parts, (lo, hi), (first, first + steps * last), steps)
    errors = normals_and_errors(mesh, parts, on_surface, float(np.max(steps * last)))
    inside_box = np.all((where >= lo) & (where <= hi), axis=1)
    outside = int((~inside_box).sum())
    message = Message(
        "refined-locally",
        f"refined locally in the box {np.round(lo, 6).tolist()} to {np.round(hi, 6).tolist()} at "
        f"resolution {fine.stats['resolution']} (the whole grid at that step would exceed the budget)",
    )
    fs = fine.stats
    return GridResult(
        mesh,
        errors,
        result.nudged_vertices + fs["nudged_vertices"],
        result.flipped_slivers + fs["flipped_slivers"],
        HiddenScan(
            fs["hidden_crossings"] + outside,
            fs["hidden_detached"] + outside,
            result.scan.tangencies,
            where[~inside_box],
        ),
        (message, *fs["messages"]),
    )


def _snap_to_planes(vertices, on_surface, parts, box, bounds, steps, *, iterations=4):
    """Move surface vertices that lie on an inner face of ``box`` onto the surface within that face's plane."""
    polynomial, affine = parts.polynomial, parts.affine
    lo, hi = (np.asarray(b, dtype=np.float64) for b in box)
    outer_lo, outer_hi = bounds
    a, b = affine[:, :3], affine[:, 3]
    for axis in range(3):
        for plane, outer in ((lo[axis], outer_lo[axis]), (hi[axis], outer_hi[axis])):
            if abs(plane - outer) <= 1e-9 * steps[axis]:
                continue  # a face of the bounds: the caps there are exact already
            sel = np.flatnonzero(on_surface & (np.abs(vertices[:, axis] - plane) <= 1e-9 * steps[axis]))
            if not sel.size:
                continue
            p = vertices[sel].copy()
            for _ in range(iterations):
                obj = p @ a.T + b
                f, g = polynomial.value_and_gradient(obj)
                g = g @ a
                g[:, axis] = 0.0
                gg = np.einsum("ij,ij->i", g, g)
                ok = gg > 0
                p[ok] -= (f[ok] / gg[ok])[:, None] * g[ok]
            obj = p @ a.T + b
            f, g = polynomial.value_and_gradient(obj)
            g = g @ a
            good = (np.abs(f) <= 1e-12 * np.max(steps) * np.linalg.norm(g, axis=1)) & np.isfinite(p).all(axis=1)
            good &= np.linalg.norm(p - vertices[sel], axis=1) < np.max(steps)
            vertices[sel[good]] = p[good]
