"""Meshes that meet an asked accuracy: every point of every triangle within ``tolerance`` of its surface.

:func:`mesh_to_tolerance` is what ``polyprims.mesh(shape, bounds=..., tolerance=t)`` runs: a uniform
exact-vertex mesh at a start resolution (the leaf driver, or the tree layer for CSG), then
:func:`polyprims.meshing.tolerance.driver.refine`. Modules: :mod:`.supports` (what a face stands for,
projection), :mod:`.topology` (edges, flips), :mod:`.operations` (split, flip, smoothing rounds),
:mod:`.certify` (certificates), :mod:`.driver` (the loop), :mod:`.sampling` (sampled deviation, quality).
"""

from dataclasses import replace
from time import perf_counter

import numpy as np

from ...limits import check_tolerance
from ...meshdata import Mesh, _unit_or, area_weighted_normals
from ..boxes import root_bounds
from ..stats import Message, merge_messages
from .driver import refine
from .supports import Supports

__all__ = ["mesh_to_tolerance", "default_start_resolution"]

_RETRY_RESOLUTION = 48
"""Start grid of the second attempt when the tolerance-based start left triangles uncertified."""


def default_start_resolution(tolerance, size):
    """Choose the start grid (nodes along the longest side) for ``tolerance`` without ``resolution``.

    About a third of ``sqrt(size / tolerance)``, from 28 to 48: coarser than the uniform grid that meets the
    tolerance (whose step falls with its square root), so that refinement adds triangles only where the
    surface bends, and fine enough for the topology (the mesher's hidden-crossing scan refines it further
    where thin parts need it).
    """
    return int(np.clip(round(0.35 * np.sqrt(size / tolerance)) + 1, 28, 48))


def mesh_to_tolerance(shape, bounds, tolerance, *, resolution=None, progress=None, cache=None, options=None):
    """Mesh ``shape`` so that every point of every triangle is within ``tolerance`` of the surface it stands for.

    Parameters
    ----------
    shape : Shape
    bounds : array_like (2, 3) or None
        As for :func:`polyprims.mesh`.
    tolerance : float
        World (POV) units.
    resolution : int, optional
        Start grid (default :func:`default_start_resolution`); hidden-crossing refinement as usual.
    progress : callable, optional
        ``progress(fraction, message)``, called as the work goes on.
    cache : LeafCache, False or None
        The tree layer's leaf cache (for the start mesh).
    options : MeshOptions, optional
        The mesher's options for the start mesh.

    Returns
    -------
    Mesh
        ``stats`` a :class:`~polyprims.meshing.stats.Stats` with the tolerance fields filled (see there).
        Open results (``clipped_by``) come back unrefined, with a ``tolerance-open`` message.

    Notes
    -----
    With ``resolution`` None the start grid follows the tolerance (:func:`default_start_resolution`); when
    that leaves triangles uncertified (a coarse grid can join parts at singular points differently) the
    mesh is made again from 48 nodes a side and the better result kept.

    Examples
    --------
    >>> import polyprims
    >>> ball = polyprims.Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, 0, 0, 0, -1])
    >>> m = mesh_to_tolerance(ball, ((-2, -2, -2), (2, 2, 2)), 1e-3)
    >>> m.stats["max_deviation"], m.stats["uncertified_triangles"]
    (0.001, 0)
    """
    from .sampling import quality, sampled_deviation

    t0 = perf_counter()
    report = progress or (lambda fraction, message: None)
    if resolution is None:
        box0, _ = root_bounds(shape, bounds, _RETRY_RESOLUTION)
        size0 = float(np.max(box0[1] - box0[0]))
        res = default_start_resolution(check_tolerance(tolerance, size0), size0) if size0 > 0 else _RETRY_RESOLUTION
    else:
        res = resolution
    attempt = _start_and_refine(shape, bounds, tolerance, res, report, cache, options)
    if resolution is None and res < _RETRY_RESOLUTION and attempt[0] is not None and attempt[0][3]["uncertified"]:
        # a coarse start can join parts at singular points differently; the finer start is the safe one
        again = _start_and_refine(shape, bounds, tolerance, _RETRY_RESOLUTION, report, cache, options)
        if again[0] is not None and again[0][3]["uncertified"] < attempt[0][3]["uncertified"]:
            attempt = again
    result, start, t = attempt
    if result is None:
        return start
    vertices, faces, face_source, info = result
    t1 = perf_counter()
    sources = start.sources
    normals = _normals(vertices, faces, face_source, sources)
    m = Mesh(vertices, faces, normals, face_source, list(sources))
    size = float(np.max(np.subtract(*start.stats["bounds"][::-1])))
    sampled = sampled_deviation(m, Supports(sources, (), size).value_gradient)
    times = dict(info["time"])
    times["start"] = start.stats["time"].get("total", 0.0)
    times["output"] = perf_counter() - t1
    times["total"] = perf_counter() - t0
    messages = list(start.stats["messages"]) + info["messages"]
    m.stats = replace(
        start.stats,
        time=times,
        vertices=len(vertices),
        triangles=len(faces),
        messages=merge_messages(messages),
        tolerance=t,
        max_deviation=None if info["uncertified"] else t,
        max_deviation_sampled=sampled,
        uncertified_triangles=info["uncertified"],
        uncertified_box=info["uncertified_box"],
        certified_by_vertex=info["by_vertex"],
        start_triangles=len(start.faces),
        rounds=info["rounds"],
        **quality(m),
    )
    report(1.0, f"done: {len(faces)} triangles")
    return m


def _start_and_refine(shape, bounds, tolerance, res, report, cache, options):
    """Mesh the start at ``res`` and refine it: (refine's result or None, start mesh, t)."""
    from ..entry import mesh_uniform

    start = mesh_uniform(shape, bounds, res, cache, options)
    box = np.asarray(start.stats["bounds"] or root_bounds(shape, bounds, res)[0], dtype=np.float64)
    t = check_tolerance(tolerance, float(np.max(box[1] - box[0])))
    report(0.05, f"start mesh: {len(start.faces)} triangles")
    if not len(start.faces) or not start.is_closed():
        messages = list(start.stats["messages"])
        if len(start.faces):
            messages.append(Message("tolerance-open", "open results (clipped_by) are not refined to a tolerance"))
        start.stats = replace(start.stats, tolerance=t, messages=merge_messages(messages))
        return None, start, t
    result = refine(start, start.sources, box, t, progress=lambda f, m: report(0.05 + 0.9 * f, m))
    return result, start, t


def _normals(vertices, faces, face_source, sources):
    """Compute unit vertex normals from the exact gradient of one surface each vertex lies on.

    Oriented like the vertex's faces; area-weighted face normals on caps and where the gradient vanishes.
    """
    fallback = _unit_or(area_weighted_normals(vertices, faces), np.array([0.0, 0.0, 1.0]))
    normals = fallback.copy()
    owner = np.full(len(vertices), -1)
    surf = np.flatnonzero(face_source >= 0)
    owner[faces[surf].ravel()] = np.repeat(face_source[surf], 3)
    for s in np.unique(owner[owner >= 0]).tolist():
        idx = np.flatnonzero(owner == s)
        g = sources[s].world_value_gradient(vertices[idx], value=False)[1].T
        gl = np.linalg.norm(g, axis=1)
        scale = np.median(gl) if len(gl) else 0.0
        good = gl > 1e-6 * scale
        g = g[good] / gl[good, None]
        flip = np.einsum("ij,ij->i", g, fallback[idx[good]]) < 0
        g[flip] *= -1
        normals[idx[good]] = g
    return normals
