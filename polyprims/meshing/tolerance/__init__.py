"""Meshes that meet an asked accuracy: every point of every triangle within ``tolerance`` of its surface.

:func:`mesh_to_tolerance` is what ``polyprims.mesh(shape, bounds=..., tolerance=t)`` runs: a uniform
exact-vertex mesh at a coarse start resolution (the leaf driver, or the tree layer for CSG), then
:func:`.refine.refine` (sizing from the exact Hessian, coarse anisotropic remeshing, level-wise subdivision,
certification and local fixes). Modules: :mod:`.surface` (what a face stands for, projection onto it),
:mod:`.sizing` (curvature metric, predicted deviation), :mod:`.edges` (half-edge tables: split, flip,
collapse, subdivision), :mod:`.remesh` (the coarse remeshing operations), :mod:`.refine` (the stages),
:mod:`.certify` (certificates), :mod:`.sampling` (sampled deviation, quality figures).
"""

from dataclasses import replace
from time import perf_counter

import numpy as np

from ...extents import extent
from ...limits import DEFAULT_MAX_NODES, check_tolerance
from ...meshdata import Mesh, _unit_or, area_weighted_normals
from ..boxes import root_bounds
from ..options import MeshOptions
from .. import csg
from ..stats import Message, merge_messages
from .edges import OpenMeshError
from .refine import check_start, refine

__all__ = ["mesh_to_tolerance", "default_start_resolution"]


_WIDEST = 16.0
"""Necks at nodes wider than this many tolerances after the subdivision send meshing back to a finer start."""

_FINEST_RETRY = 16
"""The finest start grid such a retry goes to (the mesher's hidden-crossing scan refines it at the nodes)."""

_RESOLVED = 2.0
"""A start is too coarse where the largest curvature times the mean edge length exceeds this (away from nodes)."""

_FINEST_UNRESOLVED = 64
"""The finest start grid a start too coarse for the surface goes to."""

_FINEST_TOPOLOGY = 32
"""The finest start grid a start of other parts or genus than the next finer one goes to (:func:`.check_start`)."""


def default_start_resolution(tolerance, size):
    """Choose the start grid (nodes along the longest side) when ``resolution`` is not given.

    The coarse remeshing sets the sizes from the curvature, so the start only has to show the topology: 8
    nodes (the mesher's hidden-crossing scan refines it where thin parts need it). Where the necks of the
    start mesh at nodes are too wide to pull in (:func:`.refine.check_start` on the start itself, or the
    certification later, :func:`.refine.refine`'s ``widest``), :func:`mesh_to_tolerance` starts again from twice
    the resolution, up to 16 (finer starts explode at the nodes: the hidden-crossing scan); where the grid is
    too coarse for the surface's curvature away from nodes (a handle it cannot see), up to 64; where a tree's
    start has crease vertices off their surfaces (a short crease the coarse booleans missed), up to 64.
    """
    del tolerance, size
    return 8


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
        Open results (``clipped_by``) are refined as the closed solid they are cut from (the clipping surfaces
        as supports, so the rim lies on both surfaces), whose clipping faces are then dropped; the figures are
        those of the faces kept, ``genus`` is None. Where that solid is not closed, the uniform open mesh
        comes back unrefined, with a ``tolerance-open`` message.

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
    retry = resolution is None
    if retry:
        box0, _ = root_bounds(shape, bounds, 16)
        size0 = float(np.max(box0[1] - box0[0]))
        resolution = default_start_resolution(check_tolerance(tolerance, size0) if size0 > 0 else tolerance, size0)
        resolution = max(resolution, _smallest_primitive_resolution(shape, box0))
    abandoned = 0.0  # seconds spent on starts given up
    starts = _Starts(shape, bounds, cache, options)
    while True:
        t_start = perf_counter()
        start, clipped = starts.at(resolution)
        options = starts.options
        box = np.asarray(start.stats["bounds"] or root_bounds(shape, bounds, resolution)[0], dtype=np.float64)
        t = check_tolerance(tolerance, float(np.max(box[1] - box[0])))
        report(0.05, f"start mesh: {len(start.faces)} triangles")
        if not len(start.faces) and retry and 2 * resolution <= _FINEST_UNRESOLVED:
            abandoned += perf_counter() - t_start  # a surface smaller than the step can fall between the nodes
            resolution *= 2
            report(0.05, f"no surface at the start grid: starting again from resolution {resolution}")
            continue
        if not len(start.faces) or not start.is_closed() or (clipped is not None and clipped.dropped.all()):
            return _unrefined(start, clipped, shape, bounds, resolution, cache, options, t)
        start.face_source = _in_planes(start, float(np.max(box[1] - box[0])))
        if clipped is not None:  # a surface face is dropped where its source is a clipping one (moved or not)
            fs = start.face_source
            clipped = clipped._replace(dropped=np.where(fs >= 0, fs >= clipped.n_sources, clipped.dropped))
        t1 = perf_counter()
        again = retry and 2 * resolution <= _FINEST_RETRY
        try:
            why = check_start(
                start,
                box,
                t,
                widest=_WIDEST if again else None,
                resolved=_RESOLVED if retry and 2 * resolution <= _FINEST_UNRESOLVED else None,
                finer=starts.finer(resolution) if retry and 2 * resolution <= _FINEST_TOPOLOGY else None,
            )
            if why is None and retry and 2 * resolution <= _FINEST_CREASES and _creases_off(start):
                why = "creases"
            if why is None:
                vertices, faces, face_source, info = refine(
                    start,
                    box,
                    t,
                    progress=lambda f, m: report(0.05 + 0.9 * f, m),
                    widest=_WIDEST if again else None,
                    dropped=None if clipped is None else clipped.dropped,
                )
                if not info["too_wide"]:
                    break
        except OpenMeshError as exc:  # a defect, not the user's input: the start mesh, said so, not a traceback
            return _unrefined(start, clipped, shape, bounds, resolution, cache, options, t, failed=str(exc))
        abandoned += perf_counter() - t_start
        resolution *= 2  # a finer start: where the necks at nodes are too wide, or the grid too coarse
        what = {
            "coarse": "the start grid is too coarse for the surface",
            "topology": "the start grid misses part of the surface (a finer one has other parts or genus)",
            "creases": "crease vertices of the start left off their surfaces",
        }.get(why, "necks at singular points too wide")
        report(0.05, f"{what}: starting again from resolution {resolution}")
    t2 = perf_counter()
    sources = start.sources
    genus = start.stats["genus"]
    if clipped is not None:  # the clipping solids' faces go: an open surface on the output sources
        kept = ~info["dropped"]
        vertices, _, faces = csg._compact(vertices, vertices, faces[kept])
        face_source = face_source[kept]
        sources, genus = sources[: clipped.n_sources], None
    normals = _normals(vertices, faces, face_source, sources)
    m = Mesh(vertices, faces, normals, face_source, list(sources))
    sampled = sampled_deviation(m)
    times = {"abandoned": abandoned, "start": t1 - t_start, **info["time"], "output": perf_counter() - t2}
    times["total"] = perf_counter() - t0
    m.stats = replace(
        start.stats,
        time=times,
        vertices=len(vertices),
        triangles=len(faces),
        genus=genus,
        messages=merge_messages(list(start.stats["messages"]) + info["messages"]),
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


_FINEST_CREASES = 64
"""The finest start grid a start with crease vertices off their surfaces goes to (a tree's start only)."""


def _creases_off(start):
    """Tell whether the tree layer left crease vertices of ``start`` off a surface they join, tangencies aside.

    At a coarse grid the booleans of the leaf meshes can miss a short crease next to a point where three
    surfaces meet (a crease vertex then joins the wrong surfaces and cannot be put on them): refinement keeps
    such a start's faces there uncertified, and a finer start has the crease. Where two surfaces are tangent
    no start resolves the crease.
    """
    st = start.stats
    return st["crease_vertices_off"] > st["crease_vertices_tangent"] or st["crease_bad_triangles"] > 0


_PRIMITIVE_STEPS = 4
"""At the start grid, the smallest primitive of a tree spans at least this many steps (its middle side)."""

_PRIMITIVE_START_MAX = 64
"""The finest start grid that rule asks for (tinier primitives still go unseen: a ``leaf-empty`` message)."""


def _smallest_primitive_resolution(shape, box):
    """Return the start resolution at which the smallest primitive of a tree spans ``_PRIMITIVE_STEPS`` steps.

    Primitives much smaller than the box (a scene's objects beside its floor) fall between the nodes of the
    8-node start grid, and the hidden-crossing scan finds nothing along grid lines that miss them: their leaf
    is empty. A primitive is missed when two of its sides fit between grid lines, so its middle side counts
    (of its extent within ``box``). 0 for a bare primitive.
    """
    if not getattr(shape, "children", None) and not shape.clipped_by:
        return 0
    sides = []
    _primitive_sides(shape, np.eye(4), np.asarray(box, dtype=np.float64), sides)
    size = float(np.max(box[1] - box[0]))
    smallest = min((s for s in sides if s > 0), default=size)
    return min(_PRIMITIVE_START_MAX, int(np.ceil(_PRIMITIVE_STEPS * size / smallest)) + 1)


def _primitive_sides(shape, matrix, box, sides):
    """Append the middle side of the extent within ``box`` of every primitive under ``shape`` (in frame ``matrix``).

    The frames follow :class:`~..csg._Walk`: children in their parent's frame times its transform, clipping
    shapes in the frame of the shape they clip.
    """
    children = getattr(shape, "children", None)
    if children:
        inner = matrix @ np.asarray(shape.transform, dtype=np.float64)
        for child in children:
            _primitive_sides(child, inner, box, sides)
    else:
        world = shape if np.array_equal(matrix, np.eye(4)) else shape.transformed(matrix)
        lo, hi = extent(world)
        side = np.minimum(hi, box[1]) - np.maximum(lo, box[0])
        sides.append(float(np.sort(side)[1]) if np.all(side > 0) else 0.0)
    for clipper in shape.clipped_by:
        _primitive_sides(clipper, matrix, box, sides)


_START_FACES = 200_000
"""A start mesh with more triangles is made again with automatic refinement within ``_START_NODES``."""

_START_NODES = 1 << 18
"""Such a start's grid is doubled as a whole up to this many nodes (64³), then refined locally.

Where hidden crossings never go away (Bicorn's and Sinsurf's cusps along lines), doubling the whole grid up to the
mesher's own budget makes a start of a million triangles, many times finer than the tolerance needs away from
the cusps, which the coarse remeshing cannot thin out (a round removes a few percent of the vertices). Where
refinement does resolve the surface (hyptorus.pov: 253 nodes, 109 k triangles) the whole grid is kept: a start
refined locally there leaves hidden crossings, and triangles next to them uncertified.
"""


class _Starts:
    """The start meshes made, by resolution: one made to compare with (:func:`.check_start`) is the next start."""

    def __init__(self, shape, bounds, cache, options):
        self.shape, self.bounds, self.cache, self.options = shape, bounds, cache, options
        self.budget = options.max_nodes if options is not None else DEFAULT_MAX_NODES
        self.capped = MeshOptions.from_keywords(options, max_nodes=min(self.budget, _START_NODES))
        self.made = {}

    def _make(self, resolution):
        return _start_mesh(self.shape, self.bounds, resolution, self.cache, self.options)

    def at(self, resolution):
        """Return the start (mesh, clipped) at ``resolution``; over ``_START_FACES`` triangles, within the cap.

        The cap is checked on a start :meth:`finer` made too (it does not cap).
        """
        start = self.made.get(resolution) or self._make(resolution)
        if (
            len(start[0].faces) > _START_FACES
            and self.options is not self.capped
            and self.capped.max_nodes < self.budget
        ):
            self.options = self.capped  # see _START_NODES
            self.made.clear()
            start = self._make(resolution)
        self.made[resolution] = start
        return start

    def finer(self, resolution):
        """Return a callable giving the start mesh at twice ``resolution``, or None where it would be capped."""
        if self.options is self.capped:
            return None

        def make():
            res = 2 * resolution
            if res not in self.made:
                self.made[res] = self._make(res)
            if len(self.made[res][0].faces) > _START_FACES:
                return None
            return self.made[res][0]

        return make


def _start_mesh(shape, bounds, resolution, cache, options):
    """Return the start mesh and, for a shape with ``clipped_by``, its :class:`~..csg.ClosedTree` (else None).

    A clipped result starts as the closed solid it is cut from (:func:`~..csg.mesh_tree` with ``closed=True``):
    the start mesh is then ``ClosedTree.mesh``.
    """
    from ..entry import mesh_uniform

    if not _has_clipping(shape):
        return mesh_uniform(shape, bounds, resolution, cache, options), None
    clipped = csg.mesh_tree(shape, bounds, resolution, cache=cache, options=options, closed=True)
    return clipped.mesh, clipped


def _has_clipping(shape):
    """Tell whether ``shape`` or any shape in its tree has ``clipped_by``."""
    return bool(shape.clipped_by) or any(_has_clipping(c) for c in getattr(shape, "children", None) or ())


def _unrefined(start, clipped, shape, bounds, resolution, cache, options, t, *, failed=None):
    """Return what is not refined: an empty result, or the uniform open mesh with a ``tolerance-open`` message.

    ``failed``: refinement of a closed start failed (the half-edge table found a non-manifold edge): the start
    mesh comes back with a ``tolerance-unmet`` message saying so.
    """
    why = "the start mesh is not closed"
    if clipped is not None:  # the open result as the tree layer makes it (empty where only clipping faces were)
        start = csg.mesh_tree(shape, bounds, resolution, cache=cache, options=options)
        why = "the solid it is cut from is not closed"
    messages = list(start.stats["messages"])
    if failed is not None:
        messages.append(
            Message(
                "tolerance-unmet",
                f"not refined to tolerance {t:g} ({failed}): the mesh at the start resolution {resolution} "
                "is returned, its triangles as far off as a grid's",
            )
        )
    elif len(start.faces):
        messages.append(Message("tolerance-open", f"an open result, not refined to a tolerance: {why}"))
    elif not messages:
        messages.append(
            Message(
                "result-empty",
                f"no surface found in the bounds at resolution {resolution} (a part smaller than the grid step "
                "can fall between its nodes: give bounds closer to it, or a resolution)",
            )
        )
    unmet = int(np.count_nonzero(np.asarray(start.face_source) >= 0)) if failed is not None else 0
    start.stats = replace(start.stats, tolerance=t, uncertified_triangles=unmet, messages=merge_messages(messages))
    return start


def _in_planes(start, size):
    """Return ``start.face_source``, the faces of curved sources lying in the plane of a plane source moved to it.

    At a coarse start, where two planes and a curved surface meet, the tree layer can leave a face of the
    curved surface whose corners are all crease vertices on one plane: flat in that plane, it stands for
    the plane's face (splitting it onto the curved surface would bulge out of the solid).
    """
    face_source = np.array(start.face_source)
    flat = [k for k, source in enumerate(start.sources) if source.polynomial.degree == 1]
    curved = (face_source >= 0) & ~np.isin(face_source, flat)
    for k in flat:
        value, grad = start.sources[k].world_value_gradient(start.vertices)
        on = np.abs(value) <= _ON_PLANE * size * np.linalg.norm(grad, axis=0)
        face_source[curved & on[start.faces].all(axis=1)] = k
    return face_source


_ON_PLANE = 1e-12
"""A vertex lies in a plane within this fraction of the box (crease vertices are snapped to about 3e-14)."""


def _normals(vertices, faces, face_source, sources):
    """Compute unit vertex normals from the exact gradient of one surface each vertex lies on.

    Oriented like one of the vertex's faces on that surface; area-weighted face normals on caps and where the
    gradient vanishes.
    """
    tri = np.take(vertices, faces, axis=0)
    face_normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals = np.zeros_like(vertices)
    owner = np.full(len(vertices), -1)
    surf = np.flatnonzero(face_source >= 0)
    owner[faces[surf].ravel()] = np.repeat(surf, 3)
    known = np.zeros(len(vertices), bool)
    source = np.where(owner >= 0, face_source[owner], -1)
    for s in np.unique(source[source >= 0]).tolist():
        idx = np.flatnonzero(source == s)
        g = sources[s].world_value_gradient(vertices[idx], value=False)[1].T
        gl = np.linalg.norm(g, axis=1)
        scale = np.median(gl) if len(gl) else 0.0
        good = gl > 1e-6 * scale
        g = g[good] / gl[good, None]
        flip = np.einsum("ij,ij->i", g, face_normals[owner[idx[good]]]) < 0
        g[flip] *= -1
        normals[idx[good]] = g
        known[idx[good]] = True
    if not known.all():
        rest = _unit_or(area_weighted_normals(vertices, faces)[~known], np.array([0.0, 0.0, 1.0]))
        normals[~known] = rest
    return normals
