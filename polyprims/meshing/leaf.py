"""The leaf mesher: a closed, exact triangle mesh of one primitive's solid ``{f < 0}`` inside a box.

:func:`mesh_leaf` is the driver: it validates the options once (:class:`~.options.MeshOptions`), takes the
primitive apart (:class:`~.records.LeafParts`), meshes one grid after another through the stages below
(:func:`mesh_grid`, which returns a :class:`~.records.GridResult`) and builds the one
:class:`~.stats.Stats` record. Each stage is a module of this package:

1. *Grid* (:mod:`.grid`). ``resolution`` nodes along the longest side of the box, the same step (as near as
   the box allows) along the others, nodes exactly on the box faces. The object-space polynomial is composed
   with the grid's centred coordinates once (:class:`polyprims.gridpoly.GridPolynomial`), so a torus moved to
   (100, 0, 0) by its transform is as accurate as one at the origin.
2. *Signs* (:mod:`.grid`). Node values give a class per node: inside where ``f < 0``; ``f == 0`` counts as
   outside (so a plane through grid nodes is seen consistently). The class volume, padded by one layer of
   outside nodes so that the solid closes at the box, goes to scikit-image's classic marching cubes as values
   -1 / +1: topology from the signs only (consistent, watertight tables) and every vertex at an edge midpoint,
   which names its grid edge without ambiguity. It runs on the index box of the inside nodes grown by one
   layer only (cells outside it have no inside corner and give no triangles).
3. *Exact vertices* (:mod:`.vertices`). Each vertex moves, in float64, to the root of the edge's univariate
   polynomial inside the edge (the bracket is certified by the node signs). ``solver='sturm'`` or ``'closed'``
   asks :func:`polyprims.roots.real_roots`; ``'auto'`` uses a certified bracketed Newton iteration
   (:func:`polyprims.roots.bracketed_roots`), which needs only the sign change, unless the shape asks for
   ``sturm``. Vertices on edges into the padding lie exactly on the box faces (the caps).
4. *Weld and clean* (:mod:`.weld`). Vertices that land on the same node (caps at box edges and corners, a
   surface through a node; a root within 2^-40 of its edge from a node counts as on it) are merged and the
   triangles that collapse are dropped, so no triangle is left with an edge of a few ulps. Where merging
   would make the mesh non-manifold (a singular point exactly on a node), that node's vertices are merged
   per sheet (one vertex per sheet, all exactly at the node); a sheet that still pinches has its vertices
   kept apart, each moved 2^-30 of the box along its edge and back onto the surface by Newton steps where
   the surface is regular there; triangles left with three collinear corners are removed by edge flips. No
   triangle is thinner than manifold3d's tolerance (1e-12 of the largest coordinate), which would collapse
   it.
5. *Hidden crossings* (:mod:`.hidden`, refinement in :mod:`.refine`). Grid edges whose ends have the same
   class can still hold roots (thin sheets, thin tubes, tangencies). The sign variations of Bernstein
   coefficients bound the roots of every grid line cheaply (whole line, then segments of 16 edges, then de
   Casteljau halving down to the edge and below it); pieces still in doubt after 24 halvings are counted by
   :func:`polyprims.roots.count_roots`. An extra root pair on an edge is a *hidden crossing* when the edge
   polynomial reaches the other class at one of 33 samples, else a *tangency* (touching, or roots closer than
   a 32nd of a step; at rounding level the count itself depends on rounding). A hidden crossing is
   *significant* when no node of the other class is adjacent to its edge (a missed part or gap) or its sliver
   reaches deeper than a tenth of the step (a tube or sheet thinner than the grid resolves); smooth surfaces
   grazed by a grid line give shallow, attached slivers of depth at most ``step² / (8 R)``. ``refine='auto'``
   doubles the resolution (nested grids) while significant crossings remain and ``max_nodes`` / ``max_bytes``
   allow; where doubling the whole grid would not fit, only the box around those crossings is remeshed finer
   and spliced in with manifold3d (local refinement, nested up to three deep); the stats and messages say what
   is left.
6. *Normals and errors* (:mod:`.normals`). Normals from the exact gradient; where it vanishes (nodes, pinch
   points) and on the caps, the area-weighted face normal. ``stats['max_vertex_error']`` is the largest
   ``|f| / |grad f|`` over surface vertices, evaluated independently in object space; vertices where float64
   rounding of ``f`` alone moves the root by more than 1e-12 of the box (next to singular points) are counted
   in ``stats['ill_conditioned_vertices']`` instead.

Squared factors (:mod:`.squarefree`): if ``f = c * prod g_i ** m_i`` with some ``m_i > 1``, exactly
(python-flint factors the exact rationals of the float64 coefficients), in the decimals the coefficients
were written with, or within float64 rounding (a checked approximate factorisation), the mesher meshes
``sign(c) * prod g_i`` instead, so that surfaces without a sign change (``(x²+y²+z²−1)²``) are still shown;
a message (code ``square-free``, ``square-free-decimal`` or ``square-free-rounding``) says so, since for
CSG the true solid ``{f < 0}`` differs by the regions enclosed only by the even-multiplicity factors, and
``stats['square_free_polynomial']`` is the polynomial meshed.

References
----------
W. E. Lorensen, H. E. Cline, "Marching cubes: a high resolution 3D surface construction algorithm",
SIGGRAPH 1987 (the topology tables, here scikit-image's ``method="lorensen"``).
J. M. Lane, R. F. Riesenfeld, "Bounds on a polynomial", BIT 21 (1981) (sign variations of Bernstein
coefficients bound the roots on an interval: the Descartes rule in the Bernstein basis).
"""

from time import perf_counter

import numpy as np

from ..errors import PolyprimsError
from ..limits import RESOLUTION_MAX, check_bounds, check_resolution
from ..meshdata import Mesh
from ..polynomial import Polynomial
from .grid import box_face_source, contour, estimate_bytes, grid_axes, node_classes
from .hidden import hidden_crossings
from .normals import normals_and_errors
from .options import MeshOptions
from .records import GridResult, HiddenScan, LeafParts, VertexErrors
from .refine import MAX_LOCAL_DEPTH, refine_locally
from .squarefree import square_free_stage
from .stats import Message, Stats, merge_messages
from .vertices import place_vertices
from .weld import flip_slivers, project_nudged, weld

__all__ = ["mesh_leaf", "mesh_grid", "leaf_parts"]


def mesh_leaf(poly, bounds, resolution, *, options=None, _depth=0, **keywords):
    """Mesh the closed solid ``{f < 0} ∩ box`` of one primitive.

    Parameters
    ----------
    poly : polyprims.shapes.Poly or polyprims.polynomial.Polynomial
        The primitive (its ``transform``, ``inverse`` and ``sturm`` are honoured; ``clipped_by`` is the
        CSG layer's business). A bare Polynomial is taken with the identity transform.
    bounds : ((x0, y0, z0), (x1, y1, z1))
        The box, in world (POV) coordinates.
    resolution : int
        Grid nodes along the longest side of the box (:data:`polyprims.limits.RESOLUTION_MIN` to ``MAX``).
    options : MeshOptions, optional, keyword-only
        The options as a record; keywords given as well replace its fields.
    **keywords
        The fields of :class:`~polyprims.meshing.options.MeshOptions` (``solver``, ``refine``,
        ``max_bytes``, ``max_nodes``, ``square_free``, ``scan_hidden``).

    Returns
    -------
    Mesh
        Closed and outward-wound (positive volume) unless empty; ``face_source`` is 0 on the surface and
        -1 on the box faces; ``sources == [poly]``; ``stats`` a :class:`~polyprims.meshing.stats.Stats`.

    Raises
    ------
    PolyprimsError
        Bad bounds, resolution or option; a grid over the memory budget; a zero polynomial.
    """
    options = MeshOptions.from_keywords(options, **keywords)
    t_start = perf_counter()
    parts = leaf_parts(poly)
    if parts.polynomial.is_zero:
        raise PolyprimsError("the polynomial is zero everywhere: its surface is all of space, nothing to mesh")
    resolution = check_resolution(resolution)
    box = check_bounds(bounds)
    square_free = undecided = None
    if options.square_free:
        polynomial, square_free, undecided = square_free_stage(parts.polynomial)
        parts = parts._replace(polynomial=polynomial)
    method = "sturm" if (options.solver == "auto" and parts.sturm) else options.solver
    times = {"square_free": perf_counter() - t_start}
    result, resolution, axes, refinements, messages = _mesh_refined(
        poly, parts, bounds, resolution, method, options, times, _depth
    )
    if result.scan.detached:
        messages.append(
            Message(
                "hidden-detached",
                f"{result.scan.detached} grid edges hold roots their end signs miss and that matter "
                "(detached from the meshed surface or deeper than a tenth of the step: thin parts or "
                f"gaps the grid does not resolve; {result.scan.hidden} hidden crossings in all)",
            )
        )
    times["total"] = perf_counter() - t_start
    mesh = result.mesh
    mesh.sources = [poly]
    mesh.stats = Stats(
        resolution=resolution,
        grid=tuple(len(a) for a in axes),
        step=tuple(float(a[1] - a[0]) for a in axes),
        bounds=tuple(map(tuple, box.tolist())),
        solver=method,
        time=times,
        vertices=len(mesh.vertices),
        triangles=len(mesh.faces),
        **result.errors._asdict(),
        nudged_vertices=result.nudged_vertices,
        flipped_slivers=result.flipped_slivers,
        hidden_crossings=result.scan.hidden,
        hidden_detached=result.scan.detached,
        hidden_tangencies=result.scan.tangencies,
        refinements=refinements,
        square_free=square_free,
        square_free_polynomial=parts.polynomial if square_free else None,
        messages=merge_messages([m for m in (square_free, undecided) if m] + messages),
    )
    return mesh


def _mesh_refined(poly, parts, bounds, resolution, method, options, times, depth):
    """Mesh grids of growing resolution while ``refine='auto'`` finds significant hidden crossings.

    Returns (GridResult, resolution and axes of the last grid, refinements, messages).
    """
    refinements = 0
    messages = []
    while True:
        axes = grid_axes(bounds, resolution)
        shape = tuple(len(a) for a in axes)
        need = estimate_bytes(shape)
        if need > options.max_bytes:  # only the requested grid can get here: refinement checks before it grows
            raise PolyprimsError(
                f"resolution {resolution} needs about {need / 2**30:.2f} GiB for {shape[0]}x{shape[1]}x{shape[2]} "
                f"nodes, over the limit max_bytes={options.max_bytes / 2**30:.2f} GiB; lower the resolution or "
                "raise max_bytes"
            )
        result = mesh_grid(parts, axes, method, times, scan_hidden=options.scan_hidden)
        if options.refine == "off" or not result.scan.detached:
            return result, resolution, axes, refinements, messages
        nxt = 2 * (resolution - 1) + 1
        nxt_shape = [len(a) for a in grid_axes(bounds, min(nxt, RESOLUTION_MAX))]
        if (
            nxt <= RESOLUTION_MAX
            and np.prod(nxt_shape) <= options.max_nodes
            and (estimate_bytes(nxt_shape) <= options.max_bytes)
        ):
            resolution = nxt
            refinements += 1
            continue
        local = None
        if depth < MAX_LOCAL_DEPTH and len(result.scan.where):
            local = refine_locally(poly, axes, result, parts, options=options, depth=depth)
        if local is not None:
            messages.extend(local.messages)
            return local, resolution, axes, refinements + 1, messages
        messages.append(
            Message(
                "refine-stopped",
                f"refinement stopped at resolution {resolution}: resolution {nxt} would exceed "
                f"max_nodes={options.max_nodes} or max_bytes={options.max_bytes} (or {RESOLUTION_MAX} nodes a side)",
            )
        )
        return result, resolution, axes, refinements, messages


def leaf_parts(poly):
    """Return the :class:`~.records.LeafParts` of a Poly (or of a bare Polynomial, with the identity transform)."""
    if isinstance(poly, Polynomial):
        return LeafParts(poly, np.eye(3, 4), 1.0, False)
    try:
        polynomial = poly.polynomial
        transform = np.asarray(poly.transform, dtype=np.float64).reshape(4, 4)
    except AttributeError:
        raise PolyprimsError(f"mesh_leaf needs a Poly or a Polynomial, got {type(poly).__name__}") from None
    if not np.all(np.isfinite(transform)) or abs(np.linalg.det(transform[:3, :3])) == 0:
        raise PolyprimsError("the primitive's transform is singular (a zero scale?); it has no finite inverse")
    affine = np.linalg.inv(transform)[:3]
    return LeafParts(
        polynomial, affine, -1.0 if getattr(poly, "inverse", False) else 1.0, bool(getattr(poly, "sturm", False))
    )


class _Stopwatch:
    """Adds the seconds since the last call to ``times[stage]``."""

    def __init__(self, times):
        self.times = times
        self.t = perf_counter()

    def __call__(self, stage):
        now = perf_counter()
        self.times[stage] = self.times.get(stage, 0.0) + now - self.t
        self.t = now


def mesh_grid(parts, axes, method, times, *, scan_hidden=True):
    """One pass of the stages on a fixed grid: signs, marching cubes, vertices, weld, normals, hidden scan.

    Parameters
    ----------
    parts : LeafParts
    axes : tuple of three ndarrays
        Node coordinates (:func:`~.grid.grid_axes`).
    method : {'auto', 'sturm', 'closed'}
        The vertex solver.
    times : dict
        Seconds per stage, added to.
    scan_hidden : bool, keyword-only
        Run the hidden-crossing scan.

    Returns
    -------
    GridResult
    """
    lap = _Stopwatch(times)
    gp, inside = node_classes(parts, axes)
    lap("grid")
    if not inside.any():
        scan = hidden_crossings(gp, inside) if scan_hidden else HiddenScan.skipped()
        if scan_hidden:
            lap("hidden")
        return GridResult(Mesh.empty(), VertexErrors(0.0, 0, 0), 0, 0, scan)
    verts, faces = contour(inside)
    lap("marching_cubes")
    lines = [gp.line_coeffs(a) for a in range(3)]
    vertices, keys, on_surface, nudge = place_vertices(verts, axes, gp, lines, method)
    lap("vertices")
    n_nodes = int(np.prod([len(a) for a in axes]))
    flags = on_surface.astype(np.int8) | (keys < n_nodes).astype(np.int8) << 1
    box = np.array([[a[0] for a in axes], [a[-1] for a in axes]])
    reach = 2.0**-30 * float(np.max(box[1] - box[0]))
    vertices, faces, flags, nudged = weld(vertices, faces.astype(np.int64), keys, flags, nudge, n_nodes, reach=reach)
    if nudged:
        project_nudged(vertices, (flags & 4).astype(bool), parts, reach)
    on_surface, at_node = (flags & 1).astype(bool), (flags & 2).astype(bool)
    faces, flipped = flip_slivers(vertices, faces, at_node)
    mesh = Mesh(vertices, faces, np.zeros_like(vertices), box_face_source(vertices, faces, box))
    errors = normals_and_errors(mesh, parts, on_surface, float(np.max(box[1] - box[0])))
    lap("weld_normals")
    scan = hidden_crossings(gp, inside) if scan_hidden else HiddenScan.skipped()
    if scan_hidden:
        lap("hidden")
    return GridResult(mesh, errors, nudged, flipped, scan)
