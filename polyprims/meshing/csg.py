"""CSG of polyprims shapes: leaf solids from the mesher, combined by manifold3d booleans.

:func:`mesh_tree` walks a shape tree once. Every :class:`~polyprims.shapes.Poly` leaf is meshed, by
:func:`polyprims.meshing.leaf.mesh_leaf`, as the closed solid ``{f < 0}`` within a box, with the transforms of
all its ancestors composed into it; the tree is then applied with manifold3d: ``union`` and ``merge`` add,
``intersection`` intersects, ``difference`` subtracts all later children from the first, ``inverse`` is
the complement within the node's box, ``clipped_by`` intersects with the clipping solids and afterwards
drops the faces that came from them (an open surface, as POV-Ray renders it), and ``bounded_by`` only
limits the boxes (a bounded leaf is cut to its limit).

Planes need no grid: the planes of an intersection (or a lone plane leaf) are one exact convex polyhedron,
the leaf box cut by their half-spaces (every triple of planes solved, the hull of the feasible vertices,
each face given the plane it lies on), cut also to the limits of the intersection's bounded leaves, so a
``box { }`` is twelve triangles and a capped cylinder one boolean.

Boxes. The result is exact within the root box (the user's bounds, cut down to the tree's extent,
:func:`polyprims.extents.extent`, each side on its own). Every leaf is meshed on one lattice, anchored at
the user's lower corner with step = the longest side / (resolution - 1) (so a subtree meshed with the same
bounds and resolution gets the same leaf boxes, hence the same cached leaves), within its limit (the root
box cut down by the padded extents on its path) snapped outwards to the lattice and grown by one more
step. So each operand, subtracted and inverted ones included, covers the whole region it acts on and its
box faces lie strictly outside it; the faces beyond the root box are cut off by one final intersection
with the exact root box. Equal leaves under equal limits get the same box, hence (from the cache)
bit-identical meshes, which manifold3d resolves exactly: ``A ∪ A`` is ``A`` and ``A − A`` is empty,
without slivers.

Sources. manifold3d keeps, for every output triangle, the id of the input mesh it came from (we reserve
one per leaf) and its triangle index there, so each output face knows its leaf, hence its primitive
(``Mesh.face_source`` indexes ``Mesh.sources``; -1 marks faces lying on a box).

Normals are the exact gradients of each vertex's primitive (the vertices lie on the primitives'
surfaces to the mesher's float64 accuracy), flipped on subtracted operands; area-weighted face normals
on box faces and where the gradient vanishes. Where primitives meet, crease vertices are moved onto every
surface they join (:func:`~.creases.snap_creases`: both primitives on a crease, all three where two creases
meet, box faces exactly, clipping primitives along a cut's rim), with local edge flips and collapses where a
move would turn a sliver over; ``stats`` counts them and a ``crease-off`` message says how many could not be
placed, and where (tangent surfaces). The corners of the other side get their own primitive's normal (a cut
face its plane's), and the result lists those corners and the crease edges (``Mesh.crease_corner_index``,
``Mesh.crease_edge_index``) for renderers that need them sharp. A leaf meshed by its square-free part is
snapped to, and shaded by, the polynomial its mesh shows.

Limits. A clipped shape inside a union is the solid ``A ∩ S`` whose cut faces are dropped at the end, so
another operand's surface inside ``A ∩ S`` is not shown through the opening (POV-Ray would show it).
A squared factor (``(x²+y²+z²−1)²``) is meshed by its square-free part unless ``square_free=False``
is passed (see the mesher); the message says so, since ``{f < 0}`` is then empty.

Caching. Leaf solids are cached (:mod:`polyprims.meshing.leafcache`) by polynomial coefficients, transform,
inverse, box, resolution and :class:`~.options.MeshOptions`, so remeshing a tree after one leaf changed meshes only that
leaf again; the booleans are always redone (they are the cheap part).

Failures never escape as manifold3d exceptions: a degenerate leaf (zero polynomial, singular transform)
or one whose mesh manifold3d finds not manifold is treated as empty, empty results give an empty mesh,
and each such event (and every message of the mesher) adds a coded :class:`~.stats.Message` to
``mesh.stats["messages"]`` (the codes are listed in :mod:`polyprims.meshing.stats`).
Bad parameters and a grid over the mesher's memory budget still raise :class:`PolyprimsError`.
"""

from dataclasses import dataclass, replace
from itertools import combinations
from time import perf_counter
from typing import NamedTuple

import manifold3d
import numpy as np

from ..errors import PolyprimsError
from ..extents import extent, half_space
from ..limits import check_bounds, check_resolution
from ..meshdata import Mesh, vertex_owners, vertex_sources
from ..shapes import CSG, Poly
from . import leaf
from .boxes import PAD_STEPS, grid_resolution, grow, intersect, is_empty_box, make_box, root_bounds, shape_label
from .creases import UNKNOWN, crease_half_edges, snap_creases
from .leafcache import default_cache
from .normals import crease_corner_normals, output_normals
from .options import MeshOptions
from .stats import Message, Stats, merge_messages

_OK = manifold3d.Error.NoError


class ClosedTree(NamedTuple):
    """What :func:`mesh_tree` returns with ``closed=True``: a clipped result as the closed solid it is cut from.

    ``mesh`` is the solid ``A ∩ S`` (closed where manifold3d's result is); its ``sources`` are the output sources
    (``mesh_tree``'s usual ones) followed by the clipping solids' surfaces (square-free where their leaves were
    meshed so; clipping planes as degree-1 primitives), and ``face_source`` indexes them (-1 on box planes).
    ``dropped`` (F,) bool marks the faces of the clipping solids (their surface faces and their caps), which
    the open result leaves out; ``n_sources`` is how many of ``mesh.sources`` the open result keeps. Its
    ``stats`` are the closed solid's (``genus`` included).
    """

    mesh: Mesh
    dropped: np.ndarray
    n_sources: int


@dataclass
class _Use:
    """One leaf occurrence in the tree walk."""

    poly: object  # world-space Poly (ancestor transforms composed in), or None for a box
    mesh: object  # its leaf Mesh, or None for a box
    clip: bool  # inside a clipped_by: its faces are dropped from the output
    source: int  # index into the output sources, -1 for boxes and clipping leaves
    label: str
    box: object = None  # (2, 3): the box its cap faces lie on (a leaf's box, or the box itself)


@dataclass
class _LeafEntry:
    """A cached leaf: the mesher's Mesh, its Manifold and the manifold3d original id of its triangles."""

    mesh: object
    manifold: object
    original_id: int
    status: str


def _float_key(a):
    return np.ascontiguousarray(a, dtype=np.float64).tobytes()


def _to_manifold(vertices, faces):
    """Return (Manifold, original id, status name) of one leaf mesh, with an original id of its own."""
    if len(faces) == 0:
        return manifold3d.Manifold(), -1, "NoError"
    oid = manifold3d.Manifold.reserve_ids(1)
    tri = np.ascontiguousarray(faces, dtype=np.uint64)
    mesh = manifold3d.Mesh64(
        np.ascontiguousarray(vertices, dtype=np.float64),
        tri,
        run_index=np.array([0, tri.size], dtype=np.uint64),
        run_original_id=np.array([oid], dtype=np.uint32),
        face_id=np.arange(len(tri), dtype=np.uint64),
    )
    man = manifold3d.Manifold(mesh)
    if man.status() != _OK and mesh.merge():
        man = manifold3d.Manifold(mesh)
    return man, oid, man.status().name


def _box_manifold(box):
    cube = Mesh.box(*box)
    man, oid, _ = _to_manifold(cube.vertices, cube.faces)
    return man, oid


class _Walk:
    """State of one :func:`mesh_tree` call: boxes, leaf uses, messages and timings."""

    def __init__(self, root, step, cache, options, *, anchor, extents, progress=None, leaves=1):
        self.root = root
        self.step = step
        self.origin = anchor  # the lattice: the same for every tree meshed with the same bounds and resolution
        self.pad = PAD_STEPS * self.step
        self.cache = cache
        self.options = options  # a MeshOptions: hashable, part of every leaf's cache key
        self.uses = {}  # manifold3d original id -> _Use
        self.sources = []
        self.messages = []
        self.meshed = 0
        self.reused = 0
        self.seen_keys = set()
        self.time_leaves = 0.0
        self.extents = extents  # extents.extent's memo of the tree's subtrees
        self.progress = progress  # progress(fraction, message) after each leaf, or None
        self.leaves = max(int(leaves), 1)

    def leaf_box(self, limit):
        """Return the box the leaves under ``limit`` are meshed in.

        That is ``limit`` snapped outwards to the grid lattice of the root box, plus one grid step, so that its
        faces lie strictly outside ``limit``.
        """
        lo = self.origin + (np.floor((limit[0] - self.origin) / self.step + 1e-9) - 1) * self.step
        hi = self.origin + (np.ceil((limit[1] - self.origin) / self.step - 1e-9) + 1) * self.step
        return make_box(lo, hi)

    def inverse_box(self, limit):
        """Return the box an inverse is the complement within: half a step inside the leaves' boxes."""
        return grow(self.leaf_box(limit), -0.5 * self.step)

    def box_solid(self, box):
        man, oid = _box_manifold(box)
        self.uses[oid] = _Use(None, None, False, -1, "box", box)
        return man

    # -------------------------------------------------------------- leaves
    def leaf(self, poly, box, *, clip, label):
        res = grid_resolution(box, self.step)
        key = (
            poly.polynomial.key(),
            _float_key(poly.transform),
            bool(poly.inverse),
            bool(getattr(poly, "sturm", 0)),
            _float_key(box),
            res,
            self.options,
        )
        entry = self.cache.get(key) if self.cache is not None else None
        if entry is None:
            entry = self._mesh_leaf(poly, box, res, label)
            if self.cache is not None:
                size = sum(np.asarray(a).nbytes for a in (entry.mesh.vertices, entry.mesh.faces, entry.mesh.normals))
                self.cache.put(key, entry, nbytes=3 * size)
            self.meshed += 1
        else:
            self.reused += 1
        if self.progress is not None:
            done = self.meshed + self.reused
            self.progress(0.9 * min(done / self.leaves, 1.0), f"primitive {done} of about {self.leaves}")
        self.messages.extend(replace(m, where=label) for m in entry.mesh.stats.get("messages", ()))
        if entry.status != "NoError":
            self.messages.append(
                Message("leaf-rejected", f"manifold3d rejected its mesh ({entry.status}); treated as empty", label)
            )
            return manifold3d.Manifold()
        man, oid = entry.manifold, entry.original_id
        if key in self.seen_keys:
            self.messages.append(
                Message("leaf-coincident", "the same solid as an earlier operand (coincident surfaces)", label)
            )
        self.seen_keys.add(key)
        if oid in self.uses:  # the same cached solid twice in one tree: give this use its own id
            man, oid, _ = _to_manifold(entry.mesh.vertices, entry.mesh.faces)
        source = -1
        if not clip:
            source = len(self.sources)
            self.sources.append(poly)
        self.uses[oid] = _Use(poly, entry.mesh, clip, source, label, box)
        if man.is_empty():
            self.messages.append(Message("leaf-empty", "empty within its box", label))
        return man

    def _mesh_leaf(self, poly, box, res, label):
        t0 = perf_counter()
        degenerate = _degenerate(poly)
        if degenerate:  # kept in the cache entry, so that every use repeats the message
            stats = Stats(messages=[Message("leaf-degenerate", f"{degenerate}; treated as empty")])
            return _LeafEntry(Mesh.empty(stats=stats), manifold3d.Manifold(), -1, "NoError")
        mesh = leaf.mesh_leaf(poly, (tuple(box[0]), tuple(box[1])), res, options=self.options)
        man, oid, status = _to_manifold(mesh.vertices, mesh.faces)
        self.time_leaves += perf_counter() - t0
        return _LeafEntry(mesh, man, oid, status)

    def planes_solid(self, planes, limit, *, clip, labels, cut=None):
        """Return the exact convex polyhedron where every plane leaf (world) is inside, within the leaf box.

        Half-spaces need no grid: the vertices of the box cut by the planes are solved for, their hull is
        the solid, and each face is given the plane it lies on (faces on the leaf box are cut faces, -1).
        ``cut``, a box, cuts it further (without planes, the solid is that box).
        """
        t0 = perf_counter()
        box = self.leaf_box(limit) if cut is None else intersect(self.leaf_box(limit), cut)
        if not planes:
            return self.box_solid(box)
        for p in planes:  # a bounded leaf is cut to its limit (solid() below); planes exactly to the bounds
            if p.bounded_by is not None:
                box = intersect(box, extent(p.bounded_by, memo=self.extents))
        self.meshed += len(planes)
        for plane, label in zip(planes, labels, strict=True):
            degenerate = _degenerate(plane)
            if degenerate:
                self.messages.append(Message("leaf-degenerate", f"{degenerate}; treated as empty", label))
                return manifold3d.Manifold()
        spaces = [half_space(p) for p in planes]  # inside where n·p < d
        normals, offsets = np.array([n for n, _ in spaces]).reshape(-1, 3), np.array([d for _, d in spaces])
        eye = np.eye(3)
        normals = np.vstack([normals, -eye, eye])
        offsets = np.concatenate([offsets, -box[0], box[1]])
        scale = np.linalg.norm(normals, axis=1)
        normals, offsets = normals / scale[:, None], offsets / scale
        size = float(np.max(box[1] - box[0]))
        vertices = _polyhedron_vertices(normals, offsets, 1e-12 * size)
        man = manifold3d.Manifold()
        if len(vertices) >= 4:
            man = self._polyhedron(vertices, normals, offsets, planes, clip, labels, 1e-9 * size, box)
        if man.is_empty():
            self.messages.append(Message("leaf-empty", "empty within its box", labels[0]))
        self.time_leaves += perf_counter() - t0
        return man

    def _polyhedron(self, vertices, normals, offsets, planes, clip, labels, tol, box):
        """Manifold of the hull of ``vertices``, one run (original id) per plane its faces lie on, one for the box."""
        hull = manifold3d.Manifold.hull_points(vertices).to_mesh64()
        verts = np.array(np.asarray(hull.vert_properties)[:, :3], dtype=np.float64)  # a writable copy
        tri = np.array(hull.tri_verts, dtype=np.int64).reshape(-1, 3)
        if not len(tri):
            return manifold3d.Manifold()
        residual = np.abs(verts[tri] @ normals.T - offsets).max(axis=1)  # (F, planes + 6)
        on = residual <= tol
        # the first plane a face lies on; planes beyond len(planes) are the box's faces (cut faces)
        which = np.where(on[:, : len(planes)].any(axis=1), np.argmax(on[:, : len(planes)], axis=1), len(planes))
        order = np.argsort(which, kind="stable")
        tri, which = tri[order], which[order]
        runs = np.flatnonzero(np.r_[True, which[1:] != which[:-1]])
        ids = manifold3d.Manifold.reserve_ids(len(runs))
        for oid, start in zip(range(ids, ids + len(runs)), runs, strict=True):
            j = int(which[start])
            if j == len(planes):
                self.uses[oid] = _Use(None, None, False, -1, "box", box)
                continue
            source = -1
            if not clip:
                source = len(self.sources)
                self.sources.append(planes[j])
            error = float(np.max(residual[which == j, j]))
            self.uses[oid] = _Use(planes[j], Mesh.empty(stats=Stats(max_vertex_error=error)), clip, source, labels[j])
        mesh = manifold3d.Mesh64(
            verts,
            np.ascontiguousarray(tri, dtype=np.uint64),
            run_index=np.array([*(3 * runs), 3 * len(tri)], dtype=np.uint64),
            run_original_id=np.arange(ids, ids + len(runs), dtype=np.uint32),
            face_id=np.arange(len(tri), dtype=np.uint64),
        )
        man = manifold3d.Manifold(mesh)
        if man.status() != _OK:
            self.messages.append(
                Message("leaf-rejected", f"manifold3d rejected the planes' solid ({man.status().name})", labels[0])
            )
            return manifold3d.Manifold()
        return man

    # -------------------------------------------------------------- tree
    def solid(self, shape, matrix, limit, *, clip, path, pigment=None, cut=True):
        """Manifold equal to ``shape``'s solid within ``limit`` (``shape`` in the frame ``matrix`` maps to world).

        ``limit`` is the root box cut down by the (padded) finite bounds on the path from the root. With
        ``bounded_by``, the solid is cut to its limit, unless ``cut`` is False (the caller cuts it).
        """
        label = f"{path} ({shape_label(shape)})"
        world = shape if np.array_equal(matrix, np.eye(4)) else shape.transformed(matrix)
        # each end of each axis on its own: a slab of planes around a hyperboloid bounds it, though no
        # child is finite; the memo keeps every subtree's box (the shapes live as long as the walk)
        limit = intersect(limit, grow(extent(world, memo=self.extents), self.pad))
        if is_empty_box(limit):
            if isinstance(shape, CSG) and not shape.children:
                self.messages.append(Message("no-children", "no children; empty", label))
            return manifold3d.Manifold()
        pigment = shape.pigment if getattr(shape, "pigment", None) is not None else pigment
        if isinstance(shape, Poly) and _is_plane(world):
            result = self.planes_solid([world], limit, clip=clip, labels=[label])
        elif isinstance(shape, Poly):
            bare = world.copy()
            bare.clipped_by = []
            bare.bounded_by = None
            if bare.pigment is None:
                bare.pigment = pigment
            result = self.leaf(bare, self.leaf_box(limit), clip=clip, label=label)
        elif isinstance(shape, CSG):
            inner = matrix @ np.asarray(shape.transform, dtype=np.float64)
            paths = [f"{path}.{shape.op}[{i}]" for i in range(len(shape.children))]
            parts, rest = [], list(range(len(shape.children)))
            bounded = set()
            if shape.op == "intersection":
                # Its planes together are one exact convex polyhedron, and the cuts of its bounded leaves to
                # their limits are one more cut of that polyhedron (an intersection of intersections), not a
                # boolean each.
                world = [c if np.array_equal(inner, np.eye(4)) else c.transformed(inner) for c in shape.children]
                flat = [i for i in rest if _is_plane(world[i])]
                bounded = {i for i in rest if i not in flat and _is_bounded_leaf(world[i])}
                if flat or bounded:
                    cut_box = limit
                    for i in bounded:
                        cut_box = intersect(cut_box, grow(extent(world[i], memo=self.extents), self.pad))
                    labels = [f"{paths[i]} ({shape_label(shape.children[i])})" for i in flat]
                    parts.append(
                        self.planes_solid([world[i] for i in flat], limit, clip=clip, labels=labels, cut=cut_box)
                    )
                    rest = [i for i in rest if i not in flat]
            parts += [
                self.solid(
                    shape.children[i], inner, limit, clip=clip, path=paths[i], pigment=pigment, cut=i not in bounded
                )
                for i in rest
            ]
            result = _combine(shape.op, parts)
            if not parts:
                self.messages.append(Message("no-children", "no children; empty", label))
            if shape.inverse:
                result = self.box_solid(self.inverse_box(limit)) - result
        else:
            raise PolyprimsError(f"{label}: cannot mesh a {type(shape).__name__}; expected Poly or CSG")
        for i, clipper in enumerate(getattr(shape, "clipped_by", None) or ()):
            result = result ^ self.solid(clipper, matrix, limit, clip=True, path=f"{path}.clipped_by[{i}]")
        if cut and getattr(shape, "bounded_by", None) is not None and not _inside(result, limit):
            result = result ^ self.box_solid(limit)
        return result


def _is_plane(shape):
    """Tell whether ``shape`` is a plane leaf without clipped_by: a half-space, cut to its limit when bounded_by."""
    return isinstance(shape, Poly) and shape.polynomial.degree == 1 and not shape.clipped_by


def _is_bounded_leaf(shape):
    """Tell whether ``shape`` is a leaf with ``bounded_by`` and no clipped_by (its cut is a box)."""
    return isinstance(shape, Poly) and shape.bounded_by is not None and not shape.clipped_by


def _polyhedron_vertices(normals, offsets, tol):
    """Return the vertices of ``{n·p <= d}`` (unit normals, rows): every triple of planes solved, the feasible kept."""
    triples = np.array(list(combinations(range(len(normals)), 3)))
    a = normals[triples]
    det = np.linalg.det(a)
    ok = np.abs(det) > 1e-12
    points = np.linalg.solve(a[ok], offsets[triples[ok]][..., None])[..., 0]
    return points[np.all(points @ normals.T <= offsets + tol, axis=1)]


def _degenerate(poly):
    """Why a leaf has no solid to mesh (a zero polynomial, a singular transform), or None."""
    if poly.polynomial.is_zero:
        return "the polynomial is zero everywhere (no inside, f < 0 nowhere)"
    m = np.asarray(poly.transform, dtype=np.float64)
    det = np.linalg.det(m[:3, :3])
    if not np.isfinite(det) or abs(det) <= 1e-300:
        return "its transform is singular (a zero scale?)"
    return None


def _combine(op, parts):
    if not parts:
        return manifold3d.Manifold()
    if len(parts) == 1:
        return parts[0]
    if op in ("union", "merge"):
        return manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Add)
    if op == "intersection":
        return manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Intersect)
    if op == "difference":
        return manifold3d.Manifold.batch_boolean(parts, manifold3d.OpType.Subtract)
    raise PolyprimsError(f"unknown CSG operation {op!r}; expected union, intersection, difference or merge")


def _inside(man, box):
    """Return True when the manifold's bounding box (which may be larger than the manifold) lies in the box."""
    if man.is_empty():
        return True
    bb = np.array(man.bounding_box(), dtype=np.float64).reshape(2, 3)
    return bool(np.all(bb[0] >= box[0]) and np.all(bb[1] <= box[1]))


def _within(points, box):
    """Return True when every point (N, 3) lies in the box (2, 3)."""
    # column by column: NumPy's reductions along the short axis of an (N, 3) array are several times slower
    return (
        all(points[:, k].min() >= box[0, k] and points[:, k].max() <= box[1, k] for k in range(3))
        if len(points)
        else True
    )


def mesh_tree(shape, bounds, resolution=128, *, cache=None, options=None, progress=None, closed=False, **keywords):
    """Mesh a shape tree (CSG, or a Poly with clipped_by) with manifold3d booleans.

    Parameters
    ----------
    shape : Shape
        Any shape; ``Poly`` leaves, ``CSG`` nodes with transforms, ``inverse``, ``clipped_by`` and
        ``bounded_by`` at any level.
    bounds : array_like, shape (2, 3), or None
        Root box ``((x0, y0, z0), (x1, y1, z1))``; it is cut down to the tree's finite bounds. None takes
        the finite bounds (an infinite tree then raises).
    resolution : int
        Grid nodes along the longest side of the root box; every leaf is meshed with that grid step.
    cache : LeafCache, False or None, keyword-only
        Leaf cache; None uses the module-wide :data:`polyprims.meshing.leafcache.default_cache`, False none.
    options : MeshOptions, optional, keyword-only
        The mesher's options for every leaf (part of the cache key); keywords given as well replace its fields.
    progress : callable, optional, keyword-only
        ``progress(fraction, message)``, called after each primitive is meshed or taken from the cache (the
        fraction counts primitives); an exception it raises (a cancel) propagates unchanged.
    closed : bool, keyword-only
        Internal (tolerance meshing of ``clipped_by`` results): return a :class:`ClosedTree`, the solid before
        the faces of clipping solids are dropped, instead of the Mesh.
    **keywords
        The fields of :class:`~polyprims.meshing.options.MeshOptions`.

    Returns
    -------
    Mesh or ClosedTree
        Closed where no ``clipped_by`` is involved; ``face_source`` indexes ``sources`` (the world-space
        leaves, clipping solids excluded), -1 for faces on the root box or an inverse's box. Vertices are
        shared between faces. ``stats`` is a :class:`~polyprims.meshing.stats.Stats`, as for a leaf: the leaf
        figures summed (maximum for the vertex error) over the leaves, the tree's own (``leaves_meshed``,
        ``leaves_cached``, ``genus``, ``status``, the ``crease_*`` figures, messages about operands).

    Notes
    -----
    The accuracy is the mesher's: boolean cuts are straight within each triangle, so intersection
    curves lie within the leaf meshes' deviation from their surfaces between crease vertices, and the
    crease vertices themselves on all the surfaces they join.
    """
    options = MeshOptions.from_keywords(options, **keywords)
    resolution = check_resolution(resolution)
    memo = {}  # extents of the tree's subtrees, for the root box and the walk
    root, step = root_bounds(shape, bounds, resolution, memo=memo)
    cache = default_cache if cache is None else (None if cache is False else cache)
    t0 = perf_counter()
    # the lattice is anchored at the user's corner, not at the cut-down root: an operand meshed on its own
    # with its result's bounds then gets the very same leaf boxes, hence the same cached leaf meshes
    anchor = root[0] if bounds is None else check_bounds(bounds)[0]
    walk = _Walk(
        root, step, cache, options, anchor=anchor, extents=memo, progress=progress, leaves=_count_leaves(shape)
    )
    if is_empty_box(root):
        result = manifold3d.Manifold()
        walk.messages.append(Message("bounds-miss", "the bounds do not meet the shape's finite bounds; empty result"))
    else:
        result = walk.solid(shape, np.eye(4), root, clip=False, path="root")
    try:
        status = result.status()
        out = result.to_mesh64()
        # manifold3d's bounding_box() of a lazy boolean can be larger than the result, so the extent is
        # read off the vertices: the trim by the root box runs only where something really sticks out.
        vertices = np.array(np.asarray(out.vert_properties)[:, :3], dtype=np.float64)  # a writable copy
        if status == _OK and not (_inside(result, root) or _within(vertices, root)):
            result = result ^ walk.box_solid(root)
            status = result.status()
            out = result.to_mesh64()
            vertices = np.array(np.asarray(out.vert_properties)[:, :3], dtype=np.float64)
    except RuntimeError as exc:  # manifold3d's C++ errors arrive as RuntimeError
        walk.messages.append(Message("boolean-failed", f"manifold3d raised {exc}; empty result"))
        status, result = manifold3d.Error.InvalidConstruction, manifold3d.Manifold()
    t1 = perf_counter()
    if status != _OK:
        walk.messages.append(Message("boolean-failed", f"manifold3d failed ({status.name}); empty result"))
        result = manifold3d.Manifold()
        out = result.to_mesh64()
        vertices = np.zeros((0, 3))
    faces = np.array(out.tri_verts, dtype=np.int64).reshape(-1, 3)
    face_source, face_sign, keep = _face_sources(out, walk.uses, len(faces))
    genus = int(result.genus()) if len(faces) else 0
    by_faces = {u.source for u in walk.uses.values() if u.source >= 0 and u.mesh.stats.get("square_free")}
    # A vertex's normal comes from one of its faces, a primitive's where it has one; the corners of its
    # other faces (crease corners) get their own normals.
    owner = vertex_owners(len(vertices), faces, prefer=face_source >= 0)
    codes, surfaces, planes = _face_surfaces(out, walk, vertices, faces, face_source, keep)
    size, extent = float(np.max(root[1] - root[0])), float(np.max(np.abs(root)))
    faces, creases = snap_creases(
        vertices, faces, codes, surfaces, planes, max_move=walk.step, size=size, owner=owner, extent=extent
    )
    if len(creases["off"]) or creases["bad_triangles"]:
        walk.messages.append(_crease_message(vertices, creases))
    if not creases["kept"].all():  # edges collapsed: fewer faces, unused vertices
        face_source, face_sign, keep = (a[creases["kept"]] for a in (face_source, face_sign, keep))
        vertices, _, faces = _compact(vertices, vertices, faces)
        owner = vertex_owners(len(vertices), faces, prefer=face_source >= 0)
    elif len(creases["changed"]):  # edges flipped: a vertex's owner face may not hold it any more
        _refresh_owners(owner, faces, creases["changed"], codes)
    # the seams lie among the faces snap_creases found mixed (owners keep their codes, so their sources)
    lo, hi, third, seam = vertex_sources(
        len(vertices), faces, face_source, owner=owner, seams=True, candidates=creases["mixed"]
    )
    shown = surfaces[: len(walk.sources)]  # square-free leaves by the polynomial meshed: its gradient is clean
    normals = output_normals(vertices, faces, face_source, face_sign, shown, by_faces, owner=owner)
    sources = walk.sources
    if closed:  # every face kept: those of the clipping solids lie on their (square-free) surfaces, after sources
        codes = codes[creases["kept"]]
        face_source = np.where(codes >= 0, codes, -1).astype(np.int32)
        sources = walk.sources + surfaces[len(walk.sources) :]
        corners = (None, None, None)
    elif keep.all():
        corners = (
            seam,
            crease_corner_normals(vertices, faces, face_source, face_sign, shown, seam, by_faces),
            crease_half_edges(faces, face_source, owner, lo != hi, seam),
        )
    else:  # dropping the faces of clipping solids changes where the creases are: Mesh finds them itself
        faces = faces[keep]
        face_source = face_source[keep]
        vertices, normals, faces = _compact(vertices, normals, faces)
        genus = None  # an open surface
        corners = (None, None, None)
    if len(faces) == 0 and not any(m.code in ("bounds-miss", "boolean-failed") for m in walk.messages):
        walk.messages.append(Message("result-empty", "the result is empty (disjoint, cancelling or empty operands)"))
    t2 = perf_counter()
    times = {"leaves": walk.time_leaves, "boolean": t1 - t0 - walk.time_leaves, "output": t2 - t1, "total": t2 - t0}
    stats = _tree_stats(walk, root, resolution, times, len(vertices), len(faces), genus, status.name, creases)
    mesh = Mesh(
        vertices=vertices,
        faces=faces,
        normals=normals,
        face_source=face_source,
        sources=sources,
        stats=stats,
        crease_corner_index=corners[0],
        crease_corner_normals=corners[1],
        crease_edge_index=corners[2],
    )
    return ClosedTree(mesh, ~keep, len(walk.sources)) if closed else mesh


def _crease_message(vertices, creases):
    """Return the ``crease-off`` message: how many crease vertices are off a surface, why, how far, where."""
    off, tangent, bad = creases["off"], creases["tangent"], creases["bad_triangles"]
    where = "; ".join(f"({', '.join(f'{c:.6g}' for c in vertices[v])})" for v in off[:3])
    parts = []
    if len(off):
        parts.append(
            f"{len(off)} of {creases['crease']} crease vertices are not on all the surfaces they join "
            f"({len(tangent)} where two of them are tangent within 1e-6 rad, the others not converged, too far "
            f"or put back where no edge flip or collapse kept the triangles around them facing out; at most "
            f"{creases['distance']:.3g} off), e.g. at {where}"
        )
    if bad:
        parts.append(f"{bad} triangles next to crease vertices are turned over or thinner than manifold3d's tolerance")
    return Message("crease-off", "; ".join(parts))


def _face_surfaces(out, walk, vertices, faces, face_source, keep):
    """Return the surface of every output face, for :func:`~.creases.snap_creases`.

    Returns ``codes`` (F,): ``k`` for ``surfaces[k]``, ``-1 - p`` for ``planes[p]``; ``surfaces``: the
    output sources, then the clipping leaves (square-free leaves by the polynomial their mesh shows);
    ``planes`` (P, 2): the ``(axis, value)`` of the box faces that cap faces lie on. A face without a
    source (a cap, a box's face, or a clipping leaf's face) lying on a face of its use's box within 1e-9 of
    a step is a cap on that plane. ``walk`` is the :class:`_Walk` (its uses, sources and step).
    """
    codes = face_source.astype(np.int32)
    uses, step = walk.uses, walk.step
    surfaces = list(walk.sources)
    for u in uses.values():
        if u.source >= 0:
            surfaces[u.source] = _shown(u.poly, u.mesh)
    caps = np.flatnonzero(face_source < 0)  # caps, box faces and the faces of clipping leaves
    if not len(caps):
        return codes, surfaces, np.zeros((0, 2))
    split = np.searchsorted(caps, np.asarray(out.run_index, dtype=np.int64) // 3)
    cap_rows, cap_boxes, clips = [], [], {}
    for r, oid in enumerate(np.asarray(out.run_original_id, dtype=np.int64).tolist()):
        use = uses.get(oid)
        rows = caps[split[r] : split[r + 1]]
        if use is None or not len(rows):
            continue
        if use.clip:
            if oid not in clips:
                clips[oid] = len(surfaces)
                surfaces.append(_shown(use.poly, use.mesh))
            codes[rows] = clips[oid]  # its surface faces; the caps among them follow below
        if use.box is not None:
            cap_rows.append(rows)
            cap_boxes.append(np.broadcast_to(np.asarray(use.box, dtype=np.float64), (len(rows), 2, 3)))
    codes[caps[keep[caps]]] = UNKNOWN
    if not cap_rows:
        return codes, surfaces, np.zeros((0, 2))
    rows, boxes = np.concatenate(cap_rows), np.concatenate(cap_boxes)
    tri = vertices[faces[rows]]
    spread = tri.max(axis=1) - tri.min(axis=1)
    axis = np.argmin(spread, axis=1)
    pick = np.arange(len(rows))
    c = tri[pick, 0, axis]
    lo, hi = boxes[pick, 0, axis], boxes[pick, 1, axis]
    value = np.where(np.abs(c - lo) <= np.abs(c - hi), lo, hi)
    fits = (spread[pick, axis] <= 1e-9 * step) & (np.abs(c - value) <= 1e-9 * step)
    planes, index = np.unique(np.stack([axis[fits], value[fits]], axis=1), axis=0, return_inverse=True)
    codes[rows[fits]] = -1 - index.ravel()
    return codes, surfaces, planes


def _count_leaves(shape):
    """Return how many primitives a tree holds, clipping ones included (what its progress counts)."""
    children = getattr(shape, "children", None) or ()
    return (0 if children else 1) + sum(_count_leaves(c) for c in (*children, *shape.clipped_by))


def _shown(poly, mesh):
    """Return the primitive whose surface a leaf mesh shows: ``poly``, or its square-free part (same transform)."""
    part = mesh.stats.get("square_free_polynomial") if mesh is not None else None
    if part is None:
        return poly
    shown = poly.copy()
    shown.polynomial = part
    return shown


def _refresh_owners(owner, faces, changed, codes):
    """Give vertices of the rewritten faces ``changed`` whose owner face no longer holds them one of those.

    ``owner`` (V,) is updated in place; a vertex takes a face with its old owner's surface code (``codes``,
    (F,)): an edge flip rewrites two faces of one code and leaves each of their vertices in one of them at
    least, so every vertex keeps the surface, hence the source, of its owner.
    """
    v, f = faces[changed].ravel(), np.repeat(changed, 3)
    stale = ~(faces[owner[v]] == v[:, None]).any(axis=1) & (codes[f] == codes[owner[v]])
    owner[v[stale]] = f[stale]


def _face_sources(out, uses, n_faces):
    """Return, per output face, the source index, the gradient sign and whether it is kept.

    The source is -1 for boxes, the sign is that of :func:`~.normals.gradient_normals`, and faces of
    clipping solids are not kept.
    """
    face_source = np.full(n_faces, -1, dtype=np.int32)
    face_sign = np.ones(n_faces)
    keep = np.ones(n_faces, dtype=bool)
    if n_faces == 0:
        return face_source, face_sign, keep
    starts = np.asarray(out.run_index, dtype=np.int64) // 3
    ids = np.asarray(out.run_original_id, dtype=np.int64)
    backside = np.asarray(out.run_flags, dtype=np.int64) & 1
    face_id = None  # fetched only when a leaf has cap faces: reading it costs about as much as to_mesh64
    for r, oid in enumerate(ids):
        lo, hi = starts[r], starts[r + 1]
        use = uses.get(int(oid))
        if use is None or use.mesh is None:
            continue
        if use.clip:
            keep[lo:hi] = False
            continue
        local_source = np.asarray(use.mesh.face_source)
        if np.any(local_source < 0):
            if face_id is None:
                face_id = np.asarray(out.face_id)
            face_source[lo:hi] = np.where(local_source[face_id[lo:hi]] >= 0, use.source, -1)
        else:
            face_source[lo:hi] = use.source
        face_sign[lo:hi] = (-1.0 if backside[r] else 1.0) * (-1.0 if use.poly.inverse else 1.0)
    return face_source, face_sign, keep


def _compact(vertices, normals, faces):
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.ravel()] = True
    remap = np.cumsum(used) - 1
    return vertices[used], normals[used], remap[faces]


def _tree_stats(walk, root, resolution, times, n_vertices, n_faces, genus, status, creases):
    """Return the :class:`Stats` of a tree: its leaves' figures summed (the vertex error: maximum), and its own."""
    leaf_stats = [u.mesh.stats for u in walk.uses.values() if u.mesh is not None and not u.clip]
    leaf_stats = [s for s in leaf_stats if isinstance(s, Stats)]

    def total(key):
        values = [s[key] for s in leaf_stats]
        return None if any(v is None for v in values) else int(sum(values))

    counts = np.maximum(np.rint((root[1] - root[0]) / walk.step).astype(np.int64) + 1, 2)
    first = next((s for s in leaf_stats if s.square_free is not None), None)
    return Stats(
        resolution=resolution,
        grid=tuple(int(n) for n in counts),
        step=(walk.step,) * 3,
        bounds=tuple(map(tuple, root.tolist())),
        solver=walk.options.solver,
        time=times,
        vertices=n_vertices,
        triangles=n_faces,
        max_vertex_error=max((s.max_vertex_error for s in leaf_stats), default=0.0),
        **{
            key: total(key)
            for key in (
                "ill_conditioned_vertices",
                "singular_vertices",
                "nudged_vertices",
                "flipped_slivers",
                "hidden_crossings",
                "hidden_detached",
                "hidden_tangencies",
                "refinements",
            )
        },
        square_free=first.square_free if first else None,
        square_free_polynomial=first.square_free_polynomial if first else None,
        leaves=walk.meshed + walk.reused,
        leaves_meshed=walk.meshed,
        leaves_cached=walk.reused,
        crease_vertices=creases["crease"],
        crease_vertices_snapped=len(creases["snapped"]),
        crease_vertices_off=len(creases["off"]),
        crease_vertices_tangent=len(creases["tangent"]),
        crease_flips=creases["flips"],
        crease_collapses=creases["collapses"],
        crease_bad_triangles=creases["bad_triangles"],
        genus=genus,
        status=status,
        messages=merge_messages(walk.messages),
    )
