"""CSG of polyprims shapes: leaf solids from the mesher, combined by manifold3d booleans.

:func:`mesh_tree` walks a shape tree once. Every :class:`~polyprims.shapes.Poly` leaf is meshed, by
:func:`polyprims.mesher.mesh_leaf`, as the closed solid ``{f < 0}`` within a box, with the transforms of
all its ancestors composed into it; the tree is then applied with manifold3d: ``union`` and ``merge`` add,
``intersection`` intersects, ``difference`` subtracts all later children from the first, ``inverse`` is
the complement within the node's box, ``clipped_by`` intersects with the clipping solids and afterwards
drops the faces that came from them (an open surface, as POV-Ray renders it), and ``bounded_by`` only
limits the boxes.

Boxes. The result is exact within the root box (the user's bounds, cut down to the tree's finite bounds).
Every leaf is meshed on one lattice, the root box's grid (step = its longest side / (resolution - 1)),
within its limit (the root box cut down by the padded finite bounds on its path) snapped outwards to the
lattice and grown by one more step. So each operand, subtracted and inverted ones included, covers the
whole region it acts on and its box faces lie strictly outside it; the faces beyond the root box are cut
off by one final intersection with the exact root box. Equal leaves under equal limits get the same box,
hence (from the cache) bit-identical meshes, which manifold3d resolves exactly: ``A ∪ A`` is ``A`` and
``A − A`` is empty, without slivers.

Sources. manifold3d keeps, for every output triangle, the id of the input mesh it came from (we reserve
one per leaf) and its triangle index there, so each output face knows its leaf, hence its primitive
(``Mesh.face_source`` indexes ``Mesh.sources``; -1 marks faces lying on a box).

Normals are the exact gradients of each vertex's primitive (the vertices lie on the primitives'
surfaces to the mesher's float64 accuracy), flipped on subtracted operands; area-weighted face normals
on box faces and where the gradient vanishes. Where primitives meet, crease vertices are moved onto both
exact surfaces, the corners of the other side get their own primitive's normal (a cut face its plane's),
and the result lists those corners and the crease edges (``Mesh.crease_corner_index``,
``Mesh.crease_edge_index``) for renderers that need them sharp.

Limits. A clipped shape inside a union is the solid ``A ∩ S`` whose cut faces are dropped at the end, so
another operand's surface inside ``A ∩ S`` is not shown through the opening (POV-Ray would show it).
A squared factor (``(x²+y²+z²−1)²``) is meshed by its square-free part unless ``square_free=False``
is passed (see the mesher); the message says so, since ``{f < 0}`` is then empty.

Caching. Leaf solids are cached (:mod:`polyprims.leafcache`) by polynomial coefficients, transform,
inverse, box, resolution and mesher options, so remeshing a tree after one leaf changed meshes only that
leaf again; the booleans are always redone (they are the cheap part).

Failures never escape as manifold3d exceptions: a degenerate leaf (zero polynomial, singular transform)
or one whose mesh manifold3d finds not manifold is treated as empty, empty results give an empty mesh,
and each such event (and every warning of the mesher) adds a sentence to ``mesh.stats["messages"]``.
Bad parameters and a grid over the mesher's memory budget still raise :class:`PolyprimsError`.
"""

from dataclasses import dataclass
from time import perf_counter

import manifold3d
import numpy as np

from .errors import PolyprimsError
from .leafcache import default_cache
from .meshdata import Mesh, _cross, _unit_or, area_weighted_normals, vertex_owners, vertex_sources
from .shapes import CSG, Poly

_OK = manifold3d.Error.NoError
_PAD_STEPS = 2.0  # finite bounds are padded by this many grid steps


@dataclass
class _Use:
    """One leaf occurrence in the tree walk."""

    poly: object  # world-space Poly (ancestor transforms composed in), or None for a box
    mesh: object  # its leaf Mesh, or None for a box
    clip: bool  # inside a clipped_by: its faces are dropped from the output
    source: int  # index into the output sources, -1 for boxes and clipping leaves
    label: str


@dataclass
class _LeafEntry:
    """A cached leaf: the mesher's Mesh, its Manifold and the manifold3d original id of its triangles."""

    mesh: object
    manifold: object
    original_id: int
    status: str


def _box(lo, hi):
    return np.array([lo, hi], dtype=np.float64)


def _intersect(a, b):
    return _box(np.maximum(a[0], b[0]), np.minimum(a[1], b[1]))


def _grow(box, d):
    return _box(box[0] - d, box[1] + d)


def is_empty_box(box):
    """True when the box (2, 3) has no volume."""
    return bool(np.any(box[1] <= box[0]))


def check_bounds(bounds, what="bounds"):
    """Validate user bounds and return them as a (2, 3) float64 array ``[lo, hi]``.

    Raises
    ------
    PolyprimsError
        When ``bounds`` is not two finite 3-vectors with ``lo < hi`` on every axis.
    """
    try:
        b = np.array(bounds, dtype=np.float64)
    except (TypeError, ValueError):
        raise PolyprimsError(f"{what} must be ((x0, y0, z0), (x1, y1, z1)), got {bounds!r}") from None
    if b.shape != (2, 3) or not np.all(np.isfinite(b)):
        raise PolyprimsError(f"{what} must be ((x0, y0, z0), (x1, y1, z1)) with finite numbers, got {bounds!r}")
    if np.any(b[1] <= b[0]):
        raise PolyprimsError(f"{what} must have x0 < x1, y0 < y1 and z0 < z1, got {b.tolist()}")
    return b


def check_resolution(resolution):
    """Validate ``resolution`` (grid nodes along the longest side) and return it as an int."""
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or not 3 <= resolution <= 4096:
        raise PolyprimsError(
            f"resolution must be an integer from 3 to 4096 (grid nodes along the longest side of "
            f"the bounds), got {resolution!r}"
        )
    return int(resolution)


def root_bounds(shape, bounds, resolution):
    """The box a shape is meshed in, and the grid step.

    Parameters
    ----------
    shape : Shape
    bounds : array_like, shape (2, 3), or None
        User bounds; None takes the shape's own finite bounds, padded by two grid steps so that the
        surface never touches the box.
    resolution : int
        Grid nodes along the longest side of ``bounds`` (of the padded finite bounds when None).

    Returns
    -------
    box : ndarray, shape (2, 3)
        ``[lo, hi]``: the user's bounds cut down to the shape's finite bounds (padded by two steps and
        snapped outwards to the grid of the user's bounds). Empty (``lo >= hi`` on some axis) when the
        bounds miss the shape.
    step : float
        ``longest side of bounds / (resolution - 1)``, the grid step of every leaf.

    Raises
    ------
    PolyprimsError
        When ``bounds`` is None and the shape is infinite, or the bounds or resolution are malformed.
    """
    resolution = check_resolution(resolution)
    fb = shape.finite_bounds()
    if bounds is None:
        if fb is None:
            raise PolyprimsError(
                f"shape {_label(shape)} is infinite (no clipped_by, bounded_by or finite CSG): "
                f"pass bounds=((x0, y0, z0), (x1, y1, z1))"
            )
        fb = np.array(fb, dtype=np.float64)
        size = max(float(np.max(fb[1] - fb[0])), 1e-9)
        box = _grow(fb, _PAD_STEPS * size / max(resolution - 1 - 2 * _PAD_STEPS, 1))
        return box, float(np.max(box[1] - box[0])) / (resolution - 1)
    box = check_bounds(bounds)
    step = float(np.max(box[1] - box[0])) / (resolution - 1)
    if fb is not None:
        fb = _grow(np.array(fb, dtype=np.float64), _PAD_STEPS * step)
        lo = box[0] + np.floor((fb[0] - box[0]) / step + 1e-9) * step
        hi = box[0] + np.ceil((fb[1] - box[0]) / step - 1e-9) * step
        box = _box(np.maximum(box[0], lo), np.minimum(box[1], hi))
    return box, step


def grid_resolution(box, step):
    """Grid nodes along the longest side of ``box`` for grid step ``step`` (at least 3)."""
    return max(3, int(np.rint(float(np.max(box[1] - box[0])) / step)) + 1)


def _label(shape):
    name = getattr(shape, "name", None)
    kind = getattr(shape, "op", None) or getattr(shape, "source", None) or getattr(shape, "kind", None)
    return f"{kind} {name!r}" if name else str(kind or type(shape).__name__)


def _float_key(a):
    return np.ascontiguousarray(a, dtype=np.float64).tobytes()


def _to_manifold(vertices, faces):
    """A Manifold of one leaf mesh with its own original id; returns (manifold, id, status name)."""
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

    def __init__(self, root, step, cache, options):
        from . import mesher  # imported here: the mesher may be patched by tests that count its calls

        self.mesher = mesher
        self.root = root
        self.step = step
        self.origin = root[0]
        self.pad = _PAD_STEPS * self.step
        self.cache = cache
        self.options = options
        self.options_key = repr(sorted(options.items()))
        self.uses = {}  # manifold3d original id -> _Use
        self.sources = []
        self.messages = []
        self.meshed = 0
        self.reused = 0
        self.seen_keys = set()
        self.time_leaves = 0.0

    def leaf_box(self, limit):
        """The box leaves under ``limit`` are meshed in: ``limit`` snapped outwards to the grid lattice of
        the root box, plus one grid step, so that its faces lie strictly outside ``limit``.
        """
        lo = self.origin + (np.floor((limit[0] - self.origin) / self.step + 1e-9) - 1) * self.step
        hi = self.origin + (np.ceil((limit[1] - self.origin) / self.step - 1e-9) + 1) * self.step
        return _box(lo, hi)

    def inverse_box(self, limit):
        """The box an inverse is the complement within: half a step inside the leaves' boxes."""
        return _grow(self.leaf_box(limit), -0.5 * self.step)

    @staticmethod
    def _empty(**stats):
        return Mesh.empty(stats=stats)

    def box_solid(self, box):
        man, oid = _box_manifold(box)
        self.uses[oid] = _Use(None, None, False, -1, "box")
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
            self.options_key,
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
        for warning in entry.mesh.stats.get("warnings", ()):
            self.messages.append(f"{label}: {warning}")
        if entry.status != "NoError":
            self.messages.append(f"{label}: manifold3d rejected its mesh ({entry.status}); treated as empty")
            return manifold3d.Manifold()
        man, oid = entry.manifold, entry.original_id
        if key in self.seen_keys:
            self.messages.append(f"{label}: the same solid as an earlier operand (coincident surfaces)")
        self.seen_keys.add(key)
        if oid in self.uses:  # the same cached solid twice in one tree: give this use its own id
            man, oid, _ = _to_manifold(entry.mesh.vertices, entry.mesh.faces)
        source = -1
        if not clip:
            source = len(self.sources)
            self.sources.append(poly)
        self.uses[oid] = _Use(poly, entry.mesh, clip, source, label)
        if man.is_empty():
            self.messages.append(f"{label}: empty within its box")
        return man

    def _mesh_leaf(self, poly, box, res, label):
        t0 = perf_counter()
        degenerate = _degenerate(poly)
        if degenerate:  # kept in the cache entry, so that every use repeats the message
            return _LeafEntry(
                self._empty(warnings=[f"{degenerate}; treated as empty"]), manifold3d.Manifold(), -1, "NoError"
            )
        mesh = self.mesher.mesh_leaf(poly, (tuple(box[0]), tuple(box[1])), res, **self.options)
        man, oid, status = _to_manifold(mesh.vertices, mesh.faces)
        self.time_leaves += perf_counter() - t0
        return _LeafEntry(mesh, man, oid, status)

    # -------------------------------------------------------------- tree
    def solid(self, shape, matrix, limit, *, clip, path, pigment=None):
        """Manifold equal to ``shape``'s solid within ``limit`` (``shape`` in the frame ``matrix`` maps to world).

        ``limit`` is the root box cut down by the (padded) finite bounds on the path from the root.
        """
        label = f"{path} ({_label(shape)})"
        world = shape if np.array_equal(matrix, np.eye(4)) else shape.transformed(matrix)
        fb = world.finite_bounds()
        if fb is not None:
            limit = _intersect(limit, _grow(np.array(fb, dtype=np.float64), self.pad))
        if is_empty_box(limit):
            return manifold3d.Manifold()
        pigment = shape.pigment if getattr(shape, "pigment", None) is not None else pigment
        if isinstance(shape, Poly):
            leaf = world.copy()
            leaf.clipped_by = []
            leaf.bounded_by = None
            if leaf.pigment is None:
                leaf.pigment = pigment
            result = self.leaf(leaf, self.leaf_box(limit), clip=clip, label=label)
        elif isinstance(shape, CSG):
            inner = matrix @ np.asarray(shape.transform, dtype=np.float64)
            parts = [
                self.solid(child, inner, limit, clip=clip, path=f"{path}.{shape.op}[{i}]", pigment=pigment)
                for i, child in enumerate(shape.children)
            ]
            result = _combine(shape.op, parts)
            if not parts:
                self.messages.append(f"{label}: no children; empty")
            if shape.inverse:
                result = self.box_solid(self.inverse_box(limit)) - result
        else:
            raise PolyprimsError(f"{label}: cannot mesh a {type(shape).__name__}; expected Poly or CSG")
        for i, clipper in enumerate(getattr(shape, "clipped_by", None) or ()):
            result = result ^ self.solid(clipper, matrix, limit, clip=True, path=f"{path}.clipped_by[{i}]")
        if getattr(shape, "bounded_by", None) is not None and not _inside(result, limit):
            result = result ^ self.box_solid(limit)
        return result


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
    """True when the manifold's bounding box (which may be larger than the manifold) lies in the box."""
    if man.is_empty():
        return True
    bb = np.array(man.bounding_box(), dtype=np.float64).reshape(2, 3)
    return bool(np.all(bb[0] >= box[0]) and np.all(bb[1] <= box[1]))


def _within(points, box):
    """True when every point (N, 3) lies in the box (2, 3)."""
    # column by column: NumPy's reductions along the short axis of an (N, 3) array are several times slower
    return (
        all(points[:, k].min() >= box[0, k] and points[:, k].max() <= box[1, k] for k in range(3))
        if len(points)
        else True
    )


def gradient_normals(vertices, faces, face_source, face_sign, sources, *, by_faces=(), owner=None, at=None):
    """Unit vertex normals from the exact gradient of each vertex's source primitive.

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
    vsrc = np.where(owner >= 0, face_source[np.maximum(owner, 0)], -1)
    present = np.flatnonzero(np.bincount(vsrc + 1, minlength=len(sources) + 1)[1:])
    for s in present:
        sel = np.flatnonzero(vsrc == s)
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
        if all_good:
            normals[sel] = (g * (sign / gn)).T
        else:
            normals[sel[good]] = (g[:, good] * (sign[good] / gn[good])).T
    return normals


def _output_normals(vertices, faces, face_source, face_sign, sources, by_faces=(), owner=None):
    """Unit vertex normals of the boolean result: exact gradients (:func:`gradient_normals`), and
    area-weighted face normals on box faces and where the gradient vanishes.
    """
    normals = gradient_normals(vertices, faces, face_source, face_sign, sources, by_faces=by_faces, owner=owner)
    bad = ~(np.einsum("ij,ij->i", normals, normals) > 0.25)  # rows are unit or zero
    if bad.any():
        near = faces[_touches(bad, faces)]
        normals[bad] = _unit_or(area_weighted_normals(vertices, near)[bad], np.array([0.0, 0.0, 1.0]))
    return normals


def _crease_corner_normals(vertices, faces, face_source, face_sign, sources, corners, by_faces=()):
    """Unit normals (C, 3) of the corners (flat indices 3 * face + k) whose face's source is not their vertex
    normal's: the exact gradient of the face's source (:func:`gradient_normals`), the face's own normal
    on box faces and where the gradient vanishes.
    """
    at = faces.ravel()[corners], corners // 3
    normals = gradient_normals(vertices, faces, face_source, face_sign, sources, by_faces=by_faces, at=at)
    bad = np.flatnonzero(~(np.einsum("ij,ij->i", normals, normals) > 0.25))
    if len(bad):
        tri = np.take(vertices, faces[at[1][bad]], axis=0)
        normals[bad] = _unit_or(_cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), np.array([0.0, 0.0, 1.0]))
    return normals


def _crease_half_edges(faces, face_source, owner, crease, seam):
    """The edges between faces of different sources, as half-edge ids ``3 * face + k`` (the edge from corner
    ``k`` to corner ``k + 1``), one or both halves of each; from the faces with seam corners only.

    Every such edge has a face with a seam corner (a corner whose face's source differs from the vertex
    owner's): at either end, one of its two faces disagrees with the owner. So the candidates are the
    half-edges of those faces between two crease vertices; a candidate's twin is either among them, or in
    a face without seam corners, whose source is then the owner's of the shared vertex.
    """
    if not len(seam):
        return np.zeros(0, np.int64)
    cand = np.unique(seam // 3)
    tail, head = faces[cand], faces[cand][:, [1, 2, 0]]
    rows, k = np.nonzero(crease[tail] & crease[head])
    f, a, b = cand[rows], tail[rows, k], head[rows, k]
    n = np.int64(len(crease))
    key = a * n + b
    order = np.argsort(key)
    pos = np.minimum(np.searchsorted(key[order], b * n + a), len(key) - 1)
    found = key[order][pos] == b * n + a
    other = np.where(found, face_source[f[order[pos]]], face_source[owner[a]])
    keep = other != face_source[f]
    return 3 * f[keep] + k[keep]


def mesh_tree(shape, bounds, resolution=128, *, cache=None, **options):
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
        Leaf cache; None uses the module-wide :data:`polyprims.leafcache.default_cache`, False none.
    **options
        Passed on to :func:`polyprims.mesher.mesh_leaf` (and part of the cache key).

    Returns
    -------
    Mesh
        Closed where no ``clipped_by`` is involved; ``face_source`` indexes ``sources`` (the world-space
        leaves, clipping solids excluded), -1 for faces on the root box or an inverse's box. Vertices are
        shared between faces. ``stats`` has ``messages`` (list of str: empty results, rejected or
        coincident operands, the mesher's warnings), ``leaves``, ``leaves_meshed``, ``leaves_cached``,
        ``time_leaves``, ``time_boolean``, ``time_output`` (seconds), ``genus`` (manifold3d's, ``1 - χ/2``
        over all parts; None for an open result), ``status`` (manifold3d's), ``bounds`` (the root box),
        ``resolution`` and ``step``.

    Notes
    -----
    The accuracy is the mesher's: boolean cuts are straight within each triangle, so intersection
    curves are accurate to the leaf meshes' deviation from their surfaces.
    """
    resolution = check_resolution(resolution)
    root, step = root_bounds(shape, bounds, resolution)
    cache = default_cache if cache is None else (None if cache is False else cache)
    t0 = perf_counter()
    walk = _Walk(root, step, cache, options)
    if is_empty_box(root):
        result = manifold3d.Manifold()
        walk.messages.append("the bounds do not meet the shape's finite bounds; empty result")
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
        walk.messages.append(f"manifold3d raised {exc}; empty result")
        status, result = manifold3d.Error.InvalidConstruction, manifold3d.Manifold()
    t1 = perf_counter()
    if status != _OK:
        walk.messages.append(f"manifold3d failed ({status.name}); empty result")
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
    lo, hi, third, seam = vertex_sources(len(vertices), faces, face_source, owner=owner, seams=True)
    snapped = _snap_creases(vertices, faces, walk.sources, lo, hi, third, max_move=walk.step)
    normals = _output_normals(vertices, faces, face_source, face_sign, walk.sources, by_faces, owner=owner)
    if keep.all():
        corners = (
            seam,
            _crease_corner_normals(vertices, faces, face_source, face_sign, walk.sources, seam, by_faces),
            _crease_half_edges(faces, face_source, owner, lo != hi, seam),
        )
    else:  # dropping the faces of clipping solids changes where the creases are: Mesh finds them itself
        faces = faces[keep]
        face_source = face_source[keep]
        vertices, normals, faces = _compact(vertices, normals, faces)
        genus = None  # an open surface
        corners = (None, None, None)
    if len(faces) == 0 and not any(m.endswith("empty result") for m in walk.messages):
        walk.messages.append("the result is empty (disjoint, cancelling or empty operands); empty result")
    t2 = perf_counter()
    stats = {
        "messages": walk.messages,
        "leaves": walk.meshed + walk.reused,
        "leaves_meshed": walk.meshed,
        "leaves_cached": walk.reused,
        "time_leaves": walk.time_leaves,
        "time_boolean": t1 - t0 - walk.time_leaves,
        "time_output": t2 - t1,
        "genus": genus,
        "status": status.name,
        "bounds": root.tolist(),
        "resolution": resolution,
        "step": walk.step,
        "crease_vertices_snapped": len(snapped),
    }
    return Mesh(
        vertices=vertices,
        faces=faces,
        normals=normals,
        face_source=face_source,
        sources=walk.sources,
        stats=stats,
        crease_corner_index=corners[0],
        crease_corner_normals=corners[1],
        crease_edge_index=corners[2],
    )


def _snap_creases(vertices, faces, sources, lo, hi, third, *, max_move, iterations=4):
    """Move the vertices where two primitives' surfaces meet onto both surfaces, in place.

    manifold3d cuts one faceted surface with the other, so a crease vertex lies on both meshes but on
    neither exact surface (off by up to the chordal error), and the crease zigzags at the facet scale.
    Minimum-norm Gauss-Newton steps on ``(f1, f2) = 0`` move it onto the true intersection curve.
    A move is kept only where it converged (both ``|f|/|grad f|`` below 1e-9 of ``max_move``) and stayed
    shorter than ``max_move`` (a grid step) and turned no triangle over; vertices touching a box face
    or three sources are left. ``lo``, ``hi`` and ``third`` are :func:`polyprims.meshdata.vertex_sources`.

    Returns
    -------
    ndarray of int64
        The vertices that moved.
    """
    crease = np.flatnonzero((lo != hi) & (lo >= 0) & ~third)
    if not crease.size:
        return crease
    original = vertices.copy()
    moved = []
    for s1, s2 in np.unique(np.stack([lo[crease], hi[crease]], axis=1), axis=0).tolist():
        idx = crease[(lo[crease] == s1) & (hi[crease] == s2)]
        start = vertices[idx].T
        p = start.copy()  # (3, n), the layout world_value_gradient works in
        for step in range(iterations + 1):
            f1, g1 = sources[s1].world_value_gradient(p.T)
            f2, g2 = sources[s2].world_value_gradient(p.T)
            a, b, c = (np.einsum("ij,ij->j", u, v) for u, v in ((g1, g1), (g1, g2), (g2, g2)))
            tol = (1e-9 * max_move) ** 2
            converged = (f1 * f1 <= tol * a) & (f2 * f2 <= tol * c)
            if step == iterations or converged.all():
                break
            det = a * c - b * b
            ok = det > 1e-12 * a * c  # surfaces not tangent there
            inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
            p = p - ((c * f1 - b * f2) * inv) * g1 - ((a * f2 - b * f1) * inv) * g2
        good = converged & (np.linalg.norm(p - start, axis=0) < max_move) & np.isfinite(p).all(axis=0)
        vertices[idx[good]] = p[:, good].T
        moved.append(idx[good])
    moved = np.concatenate(moved)
    return moved[~_undo_flips(vertices, faces, original, moved)] if len(moved) else moved


def _undo_flips(vertices, faces, original, index):
    """Put back moved vertices (``index``) of triangles that a move turned over (slivers at a crease);
    returns which of ``index`` went back.
    """
    moved = np.zeros(len(vertices), bool)
    moved[index] = True
    near = faces[_touches(moved, faces)]  # only triangles with a moved corner can have turned over

    def normals(v):
        t = np.take(v, near, axis=0)
        return np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])

    before = normals(original)
    undone = np.zeros(len(vertices), bool)
    for _ in range(4):
        flipped = np.einsum("ij,ij->i", normals(vertices), before) <= 0
        back = np.unique(near[flipped])
        back = back[(vertices[back] != original[back]).any(axis=1)]
        if not len(back):
            break
        vertices[back] = original[back]
        undone[back] = True
    return undone[index]


def _touches(mask, faces):
    """(F,) bool: faces with a corner where the vertex mask (V,) is True."""
    return mask[faces[:, 0]] | mask[faces[:, 1]] | mask[faces[:, 2]]


def _face_sources(out, uses, n_faces):
    """Per output face: source index (-1 for boxes), gradient sign (see :func:`gradient_normals`) and
    whether it is kept (False for faces of clipping solids).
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
