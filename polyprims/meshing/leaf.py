"""The mesher: a closed, exact triangle mesh of one primitive's solid ``{f < 0}`` inside a box.

Pipeline (:func:`mesh_leaf`):

1. *Grid.* ``resolution`` nodes along the longest side of the box, the same step (as near as the box
   allows) along the others, nodes exactly on the box faces. The object-space polynomial is composed
   with the grid's centred coordinates once (:class:`polyprims.gridpoly.GridPolynomial`), so a torus
   moved to (100, 0, 0) by its transform is as accurate as one at the origin.
2. *Signs.* Node values give a class per node: inside where ``f < 0``; ``f == 0`` counts as outside
   (so a plane through grid nodes is seen consistently). The class volume, padded by one layer of
   outside nodes so that the solid closes at the box, goes to scikit-image's classic marching cubes as
   values -1 / +1: topology from the signs only (consistent, watertight tables) and every vertex at an
   edge midpoint, which names its grid edge without ambiguity. It runs on the index box of the inside
   nodes grown by one layer only (cells outside it have no inside corner and give no triangles).
3. *Exact vertices.* Each vertex moves, in float64, to the root of the edge's univariate polynomial
   inside the edge (the bracket is certified by the node signs). ``solver='sturm'`` or ``'closed'`` asks
   :func:`polyprims.roots.real_roots`; ``'auto'`` uses a safeguarded bracketed iteration (Newton with
   bisection), which needs only the sign change, unless the shape asks for ``sturm``. Vertices on
   edges into the padding lie exactly on the box faces (the caps).
4. *Weld and clean.* Vertices that land on the same node (caps at box edges and corners, a surface
   through a node) are merged and the triangles that collapse are dropped. Where merging would make
   the mesh non-manifold (a singular point exactly on a node), that node's vertices are kept apart,
   each moved about 1e-12 of its edge off the node; triangles left with three collinear corners are
   removed by edge flips.
5. *Hidden crossings.* Grid edges whose ends have the same class can still hold roots (thin sheets,
   thin tubes, tangencies). The sign variations of Bernstein coefficients bound the roots of every
   grid line cheaply (whole line, then segments of 16 edges, then de Casteljau halving down to the
   edge and below it); pieces still in doubt after 24 halvings are counted by
   :func:`polyprims.roots.count_roots`. An extra root pair on an edge is a *hidden crossing* when the
   edge polynomial reaches the other class at one of 33 samples, else a *tangency* (touching, or
   roots closer than a 32nd of a step; at rounding level the count itself depends on rounding). A
   hidden crossing is *significant* when no node of the other class is adjacent to its edge
   (a missed part or gap) or its sliver reaches deeper than a tenth of the step (a tube or sheet
   thinner than the grid resolves); smooth surfaces grazed by a grid line give shallow, attached
   slivers of depth at most ``step² / (8 R)``. ``refine='auto'`` doubles the resolution (nested grids)
   while significant crossings remain and ``max_nodes`` / ``max_bytes`` allow; where doubling the
   whole grid would not fit, only the box around those crossings is remeshed finer and spliced in with
   manifold3d (local refinement, nested up to three deep); the stats and warnings say what is left.
6. *Normals and errors.* Normals from the exact gradient; where it vanishes (nodes, pinch points)
   and on the caps, the area-weighted face normal. ``stats['max_vertex_error']`` is the largest
   ``|f| / |grad f|`` over surface vertices, evaluated independently in object space; vertices where
   float64 rounding of ``f`` alone moves the root by more than 1e-12 of the box (next to singular
   points) are counted in ``stats['ill_conditioned_vertices']`` instead.

Squared factors: when python-flint is available the object polynomial is factored square-free over the
rationals (its float64 coefficients are exact rationals). If ``f = c * prod g_i ** m_i`` with some
``m_i > 1`` the mesher meshes ``sign(c) * prod g_i`` instead, so that surfaces without a sign change
(``(x²+y²+z²−1)²``) are still shown; ``stats['square_free']`` says so, since for CSG the true solid
``{f < 0}`` differs by the regions enclosed only by the even-multiplicity factors.
"""

from time import perf_counter

import numpy as np

from ..errors import PolyprimsError
from ..gridpoly import GridPolynomial
from ..meshdata import Mesh
from ..polynomial import Polynomial
from ..limits import DEFAULT_MAX_BYTES, DEFAULT_MAX_NODES, RESOLUTION_MAX, check_bounds, check_resolution
from .grid import box_face_source, estimate_bytes, grid_axes
from .hidden import hidden_crossings
from .normals import normals_and_errors
from .refine import MAX_LOCAL_DEPTH, refine_locally
from .squarefree import square_free_part
from .vertices import place_vertices
from .weld import flip_slivers, weld

__all__ = ["mesh_leaf", "SOLVERS"]

SOLVERS = ("auto", "sturm", "closed")
REFINE = ("auto", "off")


def mesh_leaf(
    poly,
    bounds,
    resolution,
    *,
    solver="auto",
    refine="auto",
    max_bytes=DEFAULT_MAX_BYTES,
    max_nodes=DEFAULT_MAX_NODES,
    square_free=True,
    scan_hidden=True,
    _depth=0,
):
    """Mesh the closed solid ``{f < 0} ∩ box`` of one primitive.

    Parameters
    ----------
    poly : polyprims.shapes.Poly or polyprims.polynomial.Polynomial
        The primitive (its ``transform``, ``inverse`` and ``sturm`` are honoured; ``clipped_by`` is the
        CSG layer's business). A bare Polynomial is taken with the identity transform.
    bounds : ((x0, y0, z0), (x1, y1, z1))
        The box, in world (POV) coordinates.
    resolution : int
        Grid nodes along the longest side of the box (>= 2).
    solver : {'auto', 'sturm', 'closed'}, keyword-only
        How vertices are placed on their edges (module docstring). All give the root to float64
        precision for a simple root; they differ in speed and in how they treat clustered roots.
    refine : {'auto', 'off'}, keyword-only
        'auto' doubles the resolution (nested grids) while significant hidden crossings remain (module
        docstring, step 5), within ``max_nodes`` and ``max_bytes``, then refines locally around what is
        left; 'off' meshes the grid as asked.
    max_bytes : int, keyword-only
        Memory budget; a grid whose planned memory exceeds it is refused before anything is allocated.
    max_nodes : int, keyword-only
        Node budget for ``refine='auto'`` (the requested resolution itself is bounded by ``max_bytes``).
    square_free : bool, keyword-only
        Mesh the square-free part when ``f`` has repeated factors (needs python-flint; module docstring).
    scan_hidden : bool, keyword-only
        Look for hidden crossings (step 5 of the module docstring). ``False`` saves that time (about a
        quarter of the total at 151³ for a quartic) and reports ``None`` for the hidden-crossing
        figures; it is not allowed with ``refine='auto'``, which needs them.

    Returns
    -------
    Mesh
        Closed and outward-wound (positive volume) unless empty; ``face_source`` is 0 on the surface and
        -1 on the box faces; ``sources == [poly]``. ``stats`` holds: ``resolution`` (final), ``grid``
        (nodes per axis), ``step``, ``solver``, ``time`` (seconds per stage and ``total``), ``vertices``,
        ``triangles``, ``max_vertex_error`` (world units), ``ill_conditioned_vertices``,
        ``singular_vertices`` (gradient below 1e-9 of the coefficients: face-normal fallback),
        ``nudged_vertices``, ``flipped_slivers``, ``hidden_crossings``, ``hidden_detached`` (the
        significant ones: detached or deep), ``hidden_tangencies``, ``refinements``, ``square_free``
        (None, or what meshing the square-free part means for CSG) and ``warnings`` (list of str).

    Raises
    ------
    PolyprimsError
        Bad bounds, resolution or option; a grid over the memory budget; a zero polynomial.
    """
    if solver not in SOLVERS:
        raise PolyprimsError(f"solver must be one of {SOLVERS}, got {solver!r}")
    if refine not in REFINE:
        raise PolyprimsError(f"refine must be one of {REFINE}, got {refine!r}")
    if not scan_hidden and refine == "auto":
        raise PolyprimsError("scan_hidden=False needs refine='off': automatic refinement acts on hidden crossings")
    t_start = perf_counter()
    polynomial, affine, sign, wants_sturm = _leaf_parts(poly)
    if polynomial.is_zero:
        raise PolyprimsError("the polynomial is zero everywhere: its surface is all of space, nothing to mesh")
    resolution = check_resolution(resolution)
    check_bounds(bounds)
    warnings = []
    sq_info = None
    if square_free:
        polynomial, sq_info = square_free_part(polynomial)
        if sq_info is not None:
            warnings.append(sq_info)
    method = "sturm" if (solver == "auto" and wants_sturm) else solver
    refinements = 0
    times = {"square_free": perf_counter() - t_start}
    while True:
        axes = grid_axes(bounds, resolution)
        shape = tuple(len(a) for a in axes)
        need = estimate_bytes(shape)
        if need > max_bytes:  # only the requested grid can get here: refinement checks before it grows
            raise PolyprimsError(
                f"resolution {resolution} needs about {need / 2**30:.2f} GiB for {shape[0]}x{shape[1]}x{shape[2]} "
                f"nodes, over the limit max_bytes={max_bytes / 2**30:.2f} GiB; lower the resolution or raise max_bytes"
            )
        result = _mesh_grid(polynomial, affine, sign, axes, method, times, scan_hidden)
        if refine == "off" or not result["detached"]:
            break
        nxt = 2 * (resolution - 1) + 1
        nxt_shape = [len(a) for a in grid_axes(bounds, min(nxt, RESOLUTION_MAX))]
        if nxt > RESOLUTION_MAX or np.prod(nxt_shape) > max_nodes or estimate_bytes(nxt_shape) > max_bytes:
            local = None
            if _depth < MAX_LOCAL_DEPTH and len(result["where"]):
                local = refine_locally(
                    poly,
                    axes,
                    result,
                    (polynomial, affine, sign),
                    solver=solver,
                    max_nodes=max_nodes,
                    max_bytes=max_bytes,
                    square_free=square_free,
                    depth=_depth,
                )
            if local is not None:
                result = local
                refinements += 1
                warnings.extend(w for w in result.pop("warnings") if w not in warnings)
                break
            warnings.append(
                f"refinement stopped at resolution {resolution}: resolution {nxt} would exceed "
                f"max_nodes={max_nodes} or max_bytes={max_bytes}"
            )
            break
        resolution = nxt
        refinements += 1
    mesh = result["mesh"]
    if result["detached"]:
        warnings.append(
            f"{result['detached']} grid edges hold roots their end signs miss and that matter "
            "(detached from the meshed surface or deeper than a tenth of the step: thin parts or "
            f"gaps the grid does not resolve; {result['hidden']} hidden crossings in all)"
        )
    times["total"] = perf_counter() - t_start
    mesh.sources = [poly]
    mesh.stats.update(
        {
            "resolution": resolution,
            "grid": tuple(len(a) for a in axes),
            "step": tuple(float(a[1] - a[0]) for a in axes),
            "solver": method,
            "time": times,
            "vertices": len(mesh.vertices),
            "triangles": len(mesh.faces),
            "hidden_crossings": result["hidden"],
            "hidden_detached": result["detached"],
            "hidden_tangencies": result["tangencies"],
            "refinements": refinements,
            "square_free": sq_info,
            "warnings": warnings,
        }
    )
    return mesh


def _leaf_parts(poly):
    """(object polynomial, world->object affine (3, 4), sign (+1 or -1 for inverse), sturm flag)."""
    if isinstance(poly, Polynomial):
        return poly, np.eye(3, 4), 1.0, False
    try:
        polynomial = poly.polynomial
        transform = np.asarray(poly.transform, dtype=np.float64).reshape(4, 4)
    except AttributeError:
        raise PolyprimsError(f"mesh_leaf needs a Poly or a Polynomial, got {type(poly).__name__}") from None
    if not np.all(np.isfinite(transform)) or abs(np.linalg.det(transform[:3, :3])) == 0:
        raise PolyprimsError("the primitive's transform is singular (a zero scale?); it has no finite inverse")
    affine = np.linalg.inv(transform)[:3]
    return polynomial, affine, (-1.0 if getattr(poly, "inverse", False) else 1.0), bool(getattr(poly, "sturm", False))


def _mesh_grid(polynomial, affine, sign, axes, method, times, scan_hidden=True):
    """One marching-cubes pass on a fixed grid; returns dict(mesh=Mesh, hidden=int, detached=int)."""
    from skimage.measure import marching_cubes

    t0 = perf_counter()
    nx, ny, nz = (len(a) for a in axes)
    # Scale by a power of two so that the local polynomial's coefficients are O(1) (exact) and float32
    # node values neither overflow nor underflow to zero.
    gp = GridPolynomial(polynomial, *axes, affine=affine)
    big = np.abs(gp.local.coeffs).max()
    scale = sign * np.ldexp(1.0, -int(np.frexp(big)[1]))
    gp.local = Polynomial(gp.local.coeffs * scale, gp.local.order)
    values = np.empty((nx, ny, nz), np.float32)
    gp.values(out=values)
    inside = values < 0
    del values
    t1 = perf_counter()
    times["grid"] = times.get("grid", 0.0) + t1 - t0
    if not inside.any():
        mesh = Mesh.empty()
        hidden, detached, tangencies, where = hidden_crossings(gp, inside, times) if scan_hidden else (None,) * 4
        mesh.stats.update(
            max_vertex_error=0.0, ill_conditioned_vertices=0, singular_vertices=0, nudged_vertices=0, flipped_slivers=0
        )
        return {"mesh": mesh, "hidden": hidden, "detached": detached, "tangencies": tangencies, "where": where}
    # Cells with no inside corner give no triangles: marching cubes runs only on the index box of the
    # inside nodes grown by one layer, padded with outside values where that box reaches the bounds.
    proj = inside.any(axis=2)
    xs, ys = np.flatnonzero(proj.any(axis=1)), np.flatnonzero(proj.any(axis=0))
    x0, x1, y0, y1 = xs[0], xs[-1] + 1, ys[0], ys[-1] + 1
    zs = np.flatnonzero(inside[x0:x1, y0:y1].any(axis=(0, 1)))
    z0, z1 = zs[0], zs[-1] + 1
    lo = np.maximum(np.array([x0, y0, z0]) - 1, 0)
    hi = np.minimum(np.array([x1, y1, z1]) + 1, [nx, ny, nz])
    vol = np.ones(tuple(hi - lo + 2), np.float32)
    block = inside[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
    vol[1:-1, 1:-1, 1:-1][block] = -1.0
    verts, faces, _, _ = marching_cubes(vol, 0.0, method="lorensen", allow_degenerate=True)
    verts = verts.astype(np.float64) + lo  # padded index units of the full grid
    del vol, block
    t2 = perf_counter()
    times["marching_cubes"] = times.get("marching_cubes", 0.0) + t2 - t1
    lines = [gp.line_coeffs(a) for a in range(3)]
    vertices, keys, on_surface, nudge = place_vertices(verts, axes, gp, lines, method)
    t3 = perf_counter()
    times["vertices"] = times.get("vertices", 0.0) + t3 - t2
    n_nodes = int(np.prod([len(a) for a in axes]))
    flags = on_surface.astype(np.int8) | (keys < n_nodes).astype(np.int8) << 1
    vertices, faces, flags, nudged = weld(vertices, faces.astype(np.int64), keys, flags, nudge, n_nodes)
    on_surface, at_node = (flags & 1).astype(bool), (flags & 2).astype(bool)
    faces, flipped = flip_slivers(vertices, faces, at_node)
    box = np.array([[a[0] for a in axes], [a[-1] for a in axes]])
    face_source = box_face_source(vertices, faces, box)
    mesh = Mesh(vertices, faces, np.zeros_like(vertices), face_source)
    errors = normals_and_errors(mesh, polynomial, affine, sign, on_surface, float(np.max(box[1] - box[0])))
    errors["nudged_vertices"] = nudged
    errors["flipped_slivers"] = flipped
    t4 = perf_counter()
    times["weld_normals"] = times.get("weld_normals", 0.0) + t4 - t3
    hidden, detached, tangencies, where = hidden_crossings(gp, inside, times) if scan_hidden else (None,) * 4
    mesh.stats.update(errors)
    return {"mesh": mesh, "hidden": hidden, "detached": detached, "tangencies": tangencies, "where": where}
