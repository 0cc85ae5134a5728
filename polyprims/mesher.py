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

from fractions import Fraction
from math import comb
from time import perf_counter

import numpy as np

from . import roots as _roots
from .errors import PolyprimsError
from .graphs import connected_components
from .gridpoly import GridPolynomial
from .meshdata import Mesh, _unit_or, area_weighted_normals
from .polynomial import Polynomial

__all__ = ["mesh_leaf", "grid_axes", "estimate_bytes", "DEFAULT_MAX_BYTES", "DEFAULT_MAX_NODES", "SOLVERS"]

DEFAULT_MAX_BYTES = 3 << 30
"""Memory the mesher may plan to use for one grid (bytes)."""

DEFAULT_MAX_NODES = 1 << 24
"""Node budget that ``refine='auto'`` does not exceed (about 256³)."""

SOLVERS = ("auto", "sturm", "closed")
REFINE = ("auto", "off")
_SEGMENT = None  # edges per Bernstein segment along grid lines; None: 16 up to degree 4, else 8 (measured best)


# ---------------------------------------------------------------------------------------------- grid
def grid_axes(bounds, resolution):
    """Node coordinates of the grid for ``bounds`` and ``resolution``.

    Parameters
    ----------
    bounds : ((x0, y0, z0), (x1, y1, z1))
        Finite, with ``x0 < x1`` etc.
    resolution : int
        Nodes along the longest side, at least 2.

    Returns
    -------
    tuple of three ndarrays
        Ascending coordinates, the first and last exactly the box faces. Shorter sides get
        ``ceil(side / step) + 1`` nodes (at least 2), so their step is at most the longest side's.
    """
    lo, hi = _check_bounds(bounds)
    resolution = _check_resolution(resolution)
    size = hi - lo
    step = size.max() / (resolution - 1)
    counts = np.maximum(2, np.ceil(size / step - 1e-9).astype(np.int64) + 1)
    axes = []
    for a in range(3):
        n = int(counts[a])
        xs = lo[a] + size[a] * (np.arange(n) / (n - 1))
        xs[0], xs[-1] = lo[a], hi[a]
        axes.append(xs)
    return tuple(axes)


def estimate_bytes(shape):
    """Peak memory (bytes) the mesher plans for a grid of ``shape = (nx, ny, nz)`` nodes.

    The padded float32 class volume (4 bytes a node), one boolean class array and boolean temporaries
    (about 3 bytes a node), the evaluation chunk (64 MiB) and the surface arrays at 400 bytes per
    vertex for a surface of twice the box's area in grid cells (a surface far larger than that, such as
    a dense foam, can exceed the estimate).
    """
    nx, ny, nz = (int(v) for v in shape)
    nodes = nx * ny * nz
    padded = (nx + 2) * (ny + 2) * (nz + 2)
    surface_cells = 4 * (nx * ny + ny * nz + nz * nx)
    return 4 * padded + 3 * nodes + (64 << 20) + 400 * surface_cells


def _check_bounds(bounds):
    try:
        b = np.array(bounds, dtype=np.float64).reshape(2, 3)
    except (TypeError, ValueError):
        raise PolyprimsError(f"bounds must be ((x0, y0, z0), (x1, y1, z1)), got {bounds!r}") from None
    if not np.all(np.isfinite(b)):
        raise PolyprimsError(f"bounds must be finite numbers, got {b.tolist()}")
    if np.any(b[1] <= b[0]):
        raise PolyprimsError(f"bounds must have x0 < x1, y0 < y1 and z0 < z1, got {b.tolist()}")
    return b[0], b[1]


def _check_resolution(resolution):
    if isinstance(resolution, bool) or int(resolution) != resolution or resolution < 2:
        raise PolyprimsError(f"resolution must be an integer >= 2 (nodes along the longest side), got {resolution!r}")
    return int(resolution)


# ---------------------------------------------------------------------------------------------- public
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
    resolution = _check_resolution(resolution)
    _check_bounds(bounds)
    warnings = []
    sq_info = None
    if square_free:
        polynomial, sq_info = _square_free(polynomial)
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
        nxt_shape = [len(a) for a in grid_axes(bounds, nxt)]
        if np.prod(nxt_shape) > max_nodes or estimate_bytes(nxt_shape) > max_bytes:
            local = None
            if _depth < _MAX_LOCAL_DEPTH and len(result["where"]):
                local = _refine_locally(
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


# ---------------------------------------------------------------------------------------------- local refinement
_MAX_LOCAL_DEPTH = 3


def _refine_locally(poly, axes, result, parts, *, solver, max_nodes, max_bytes, square_free, depth):
    """Remesh the box around the significant hidden crossings finer and splice it into the coarse mesh.

    Used by ``refine='auto'`` when doubling the whole grid would exceed the budget. The box around the
    crossings (two coarse steps of margin, on coarse grid planes) is meshed by :func:`mesh_leaf` at twice
    the coarse resolution with ``refine='auto'`` (which may refine again, locally, inside it); the coarse
    solid minus that box and the fine solid are united by manifold3d. The coarse surface's vertices on the
    box faces are then moved onto the exact surface within their face plane. Returns None when the box
    would not fit the budget or manifold3d fails, so that the caller keeps the coarse mesh and warns.
    """
    import manifold3d

    coarse = result["mesh"]
    where = result["where"]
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
    if np.prod([len(a) for a in grid_axes((lo, hi), sub_res)]) > max_nodes:
        return None
    try:
        fine = mesh_leaf(
            poly,
            (tuple(lo), tuple(hi)),
            sub_res,
            solver=solver,
            refine="auto",
            max_nodes=max_nodes,
            max_bytes=max_bytes,
            square_free=square_free,
            _depth=depth + 1,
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
    polynomial, affine, sign = parts
    on_surface = np.zeros(len(mesh.vertices), bool)
    on_surface[mesh.faces[mesh.face_source >= 0].ravel()] = True
    on_surface[mesh.faces[mesh.face_source < 0].ravel()] = False
    _snap_to_planes(mesh.vertices, on_surface, polynomial, affine, (lo, hi), (first, first + steps * last), steps)
    size = float(np.max(steps * last))
    errors = _normals_and_errors(mesh, polynomial, affine, sign, on_surface, size)
    mesh.stats.update(errors)
    mesh.stats.update(
        nudged_vertices=coarse.stats.get("nudged_vertices", 0) + fine.stats.get("nudged_vertices", 0),
        flipped_slivers=coarse.stats.get("flipped_slivers", 0) + fine.stats.get("flipped_slivers", 0),
    )
    inside_box = np.all((where >= lo) & (where <= hi), axis=1)
    outside = int((~inside_box).sum())
    message = (
        f"refined locally in the box {np.round(lo, 6).tolist()} to {np.round(hi, 6).tolist()} at "
        f"resolution {fine.stats['resolution']} (the whole grid at that step would exceed the budget)"
    )
    return {
        "mesh": mesh,
        "hidden": fine.stats["hidden_crossings"] + outside,
        "detached": fine.stats["hidden_detached"] + outside,
        "tangencies": result["tangencies"],
        "where": where[~inside_box],
        "warnings": [message] + list(fine.stats.get("warnings", ())),
    }


def _snap_to_planes(vertices, on_surface, polynomial, affine, box, bounds, steps, *, iterations=4):
    """Move surface vertices that lie on an inner face of ``box`` onto the surface within that face's plane."""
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


# ---------------------------------------------------------------------------------------------- pieces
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


def _square_free(polynomial):
    """(polynomial to mesh, description or None): the square-free part when ``f`` has repeated factors."""
    try:
        import flint
    except ImportError:  # pragma: no cover - flint is a dependency here, optional elsewhere
        return polynomial, None
    terms = polynomial.terms()
    if len(terms) < 2:
        return polynomial, None
    ctx = flint.fmpq_mpoly_ctx.get(("x", "y", "z"), "lex")
    exact = {}
    for key, c in terms.items():
        fr = Fraction(c)
        exact[key] = flint.fmpq(fr.numerator, fr.denominator)
    f = ctx.from_dict(exact)
    const, factors = f.factor_squarefree()
    if all(m == 1 for _, m in factors):
        return polynomial, None
    s = ctx.from_dict({(0, 0, 0): flint.fmpq(1 if const > 0 else -1)})
    for g, _ in factors:
        s = s * g
    out = {}
    for key, c in s.to_dict().items():
        out[tuple(int(e) for e in key)] = float(Fraction(int(c.p), int(c.q)))
    square_free = Polynomial.from_terms(out)
    # Normalise by a power of two so that its size is comparable to f's (exact scaling).
    big = np.abs(square_free.coeffs).max()
    square_free = Polynomial(np.ldexp(square_free.coeffs, -int(np.frexp(big)[1])), square_free.order)
    mults = sorted({int(m) for _, m in factors if m > 1})
    info = (
        f"the polynomial has repeated factors (multiplicities {mults}); its square-free part (degree "
        f"{square_free.degree}) is meshed so that the surface shows. The true solid {{f < 0}} differs from "
        "this mesh by what only even-multiplicity factors enclose: use it in CSG with care"
    )
    return square_free, info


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
        hidden, detached, tangencies, where = _hidden_crossings(gp, inside, times) if scan_hidden else (None,) * 4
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
    vertices, keys, on_surface, nudge = _place_vertices(verts, axes, gp, lines, method)
    t3 = perf_counter()
    times["vertices"] = times.get("vertices", 0.0) + t3 - t2
    n_nodes = int(np.prod([len(a) for a in axes]))
    flags = on_surface.astype(np.int8) | (keys < n_nodes).astype(np.int8) << 1
    vertices, faces, flags, nudged = _weld(vertices, faces.astype(np.int64), keys, flags, nudge, n_nodes)
    on_surface, at_node = (flags & 1).astype(bool), (flags & 2).astype(bool)
    faces, flipped = _flip_slivers(vertices, faces, at_node)
    box = np.array([[a[0] for a in axes], [a[-1] for a in axes]])
    face_source = _face_source(vertices, faces, box)
    mesh = Mesh(vertices, faces, np.zeros_like(vertices), face_source)
    errors = _normals_and_errors(mesh, polynomial, affine, sign, on_surface, float(np.max(box[1] - box[0])))
    errors["nudged_vertices"] = nudged
    errors["flipped_slivers"] = flipped
    t4 = perf_counter()
    times["weld_normals"] = times.get("weld_normals", 0.0) + t4 - t3
    hidden, detached, tangencies, where = _hidden_crossings(gp, inside, times) if scan_hidden else (None,) * 4
    mesh.stats.update(errors)
    return {"mesh": mesh, "hidden": hidden, "detached": detached, "tangencies": tangencies, "where": where}


def _place_vertices(verts, axes, gp, lines, method):
    """Exact float64 vertex positions from marching-cubes midpoints (``verts`` in padded index units).

    Returns (vertices (V, 3), weld keys (V,) int64 (node index for vertices on a node, else unique),
    on_surface (V,) bool (False for cap vertices on edges into the padding), nudge (V, 3): for a surface
    vertex that landed on a node, the vector along its edge to the edge's other end, else zero).
    """
    shape = np.array([len(a) for a in axes])
    v2 = np.rint(verts * 2.0).astype(np.int64)
    odd = (v2 & 1).astype(bool)
    axis = np.argmax(odd, axis=1)
    node = (v2 - odd) // 2 - 1  # start node of the edge, unpadded (may be -1 on the edge axis)
    rows = np.arange(len(v2))
    start = node[rows, axis]
    cap_low = start < 0
    cap_high = start >= shape[axis] - 1
    on_surface = ~(cap_low | cap_high)
    idx = node.copy()
    idx[rows[cap_low], axis[cap_low]] = 0
    vertices = np.empty((len(v2), 3))
    for a in range(3):
        vertices[:, a] = axes[a][np.clip(idx[:, a], 0, shape[a] - 1)]
    at_node = ~on_surface
    nudge = np.zeros_like(vertices)
    sel = np.flatnonzero(on_surface)
    ax = axis[sel]
    i = idx[sel, ax]
    columns = np.empty((lines[0].shape[0], sel.size))  # edge polynomials, one column each
    lo, hi = np.empty(sel.size), np.empty(sel.size)
    for a in range(3):
        mine = np.flatnonzero(ax == a)
        others = [b for b in range(3) if b != a]
        columns[:, mine] = lines[a][:, idx[sel[mine], others[0]], idx[sel[mine], others[1]]]
        lo[mine], hi[mine] = gp.params[a][i[mine]], gp.params[a][i[mine] + 1]
    s = _edge_roots(columns, lo, hi, method)
    world = gp.centre[ax] + gp.half[ax] * s
    for a in range(3):
        mine = np.flatnonzero(ax == a)
        ia = i[mine]
        x0, x1 = axes[a][ia], axes[a][ia + 1]
        x = np.clip(world[mine], x0, x1)
        at_lo = (s[mine] <= lo[mine]) | (x == x0)
        at_hi = ~at_lo & ((s[mine] >= hi[mine]) | (x == x1))
        x[at_lo] = x0[at_lo]
        x[at_hi] = x1[at_hi]
        vertices[sel[mine], a] = x
        idx[sel[mine[at_hi]], a] += 1
        at_node[sel[mine[at_lo | at_hi]]] = True
        nudge[sel[mine[at_lo]], a] = x1[at_lo] - x0[at_lo]
        nudge[sel[mine[at_hi]], a] = x0[at_hi] - x1[at_hi]
    node_key = (idx[:, 0] * shape[1] + idx[:, 1]) * shape[2] + idx[:, 2]
    keys = np.where(at_node, node_key, shape.prod() + rows)
    return vertices, keys, on_surface, nudge


def _horner(c, x):
    out = c[:, 0].copy()
    for k in range(1, c.shape[1]):
        out = out * x + c[:, k]
    return out


def _edge_roots(columns, lo, hi, method, *, iterations=100):
    """A root of each polynomial in [lo, hi] where the ends have opposite classes.

    ``columns`` (n+1, M) holds one polynomial per column, highest degree first. ``method`` 'sturm' /
    'closed' asks :func:`polyprims.roots.real_roots` and takes the first root in the edge; polynomials
    without one there (the node classes come from a separately rounded evaluation) and method 'auto'
    use Newton steps with a certificate, then a bracketed Newton iteration for the rest. Returns (M,)
    parameters in [lo, hi].
    """
    out = np.full(columns.shape[1], np.nan)
    if method in ("sturm", "closed"):
        r, off = _roots.real_roots(columns.T, lo, hi, method=method)
        has = off[1:] > off[:-1]
        out[has] = r[off[:-1][has]]
    todo = np.flatnonzero(np.isnan(out))
    if todo.size == out.size:
        x, ok = _fast_newton(columns, lo, hi)
        out[ok] = x[ok]
        todo = np.flatnonzero(~ok)
    elif todo.size:
        x, ok = _fast_newton(columns[:, todo], lo[todo], hi[todo])
        out[todo[ok]] = x[ok]
        todo = todo[~ok]
    if todo.size:
        out[todo] = _bracketed_newton(columns[:, todo].T, lo[todo], hi[todo], iterations=iterations)
    return out


def _fast_newton(ct, lo, hi, *, steps=3):
    """A few plain Newton steps from the regula-falsi point, then a check.

    A row is accepted when the ends bracket a root, its last Newton step is within four ulps and the
    polynomial changes sign across the result (at the neighbouring floats), or when the value is exactly
    zero; the others go to :func:`_bracketed_newton`. ``ct`` is (n+1, M), one polynomial a column
    (contiguous rows keep Horner's rule fast).
    Returns (x (M,), accepted (M,) bool).
    """
    n = ct.shape[0] - 1
    dct = ct[:-1] * np.arange(n, 0, -1)[:, None]

    def horner(t, x):
        out = t[0].copy()
        for k in range(1, len(t)):
            out *= x
            out += t[k]
        return out

    fa, fb = horner(ct, lo), horner(ct, hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (lo * fb - hi * fa) / (fb - fa)
        x = np.where(np.isfinite(x), np.clip(x, lo, hi), 0.5 * (lo + hi))
        for _ in range(steps):
            x = np.clip(x - horner(ct, x) / horner(dct, x), lo, hi)
        fx = horner(ct, x)
        step = fx / horner(dct, x)
    small = np.abs(step) <= 4 * np.spacing(np.abs(x))
    # Converged inside the edge and certified by a sign change at the neighbouring floats (a root within
    # one ulp); the rest (noisy values next to singular points) go to the bracketed iteration.
    fl, fh = horner(ct, np.nextafter(x, lo)), horner(ct, np.nextafter(x, hi))
    certified = (np.sign(fl) * np.sign(fh) <= 0) | (np.sign(fl) * np.sign(fx) <= 0)
    ok = ((small & (x >= lo) & (x <= hi) & certified) | (fx == 0)) & (np.sign(fa) * np.sign(fb) < 0) & np.isfinite(x)
    return x, ok


def _bracketed_newton(c, a, b, *, iterations=100):
    """Root of each row's polynomial in its bracket [a, b] by Newton's method safeguarded by bisection.

    The bracket shrinks with the sign of every new value, a Newton step that leaves it is replaced by
    bisection, and a row stops when its Newton step is within two ulps (or the bracket is one ulp
    wide, or a value is exactly zero). Where the polynomial's own end values do not bracket a root (a
    root within rounding of an end), the end with the smaller magnitude is returned. Vectorised.
    """
    n = c.shape[1] - 1
    dc = c[:, :-1] * np.arange(n, 0, -1)
    a = np.array(a, dtype=np.float64)
    b = np.array(b, dtype=np.float64)
    fa, fb = _horner(c, a), _horner(c, b)
    out = np.where(np.abs(fa) <= np.abs(fb), a, b)
    active = np.flatnonzero(np.sign(fa) * np.sign(fb) < 0)
    a, b, fa, fb, c, dc = a[active], b[active], fa[active], fb[active], c[active], dc[active]
    x = (a * fb - b * fa) / (fb - fa)
    x = np.where((x > a) & (x < b), x, a + 0.5 * (b - a))
    for _ in range(iterations):
        if not active.size:
            break
        fx, dfx = _horner(c, x), _horner(dc, x)
        left = np.sign(fx) == np.sign(fa)
        a, fa = np.where(left, x, a), np.where(left, fx, fa)
        b, fb = np.where(left, b, x), np.where(left, fb, fx)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - fx / dfx
        ok = np.isfinite(newton) & (newton >= a) & (newton <= b)
        xn = np.where(ok, newton, a + 0.5 * (b - a))
        done = (
            (fx == 0)
            | (ok & (np.abs(xn - x) <= 2 * np.spacing(np.abs(x) + np.spacing(1.0))))
            | (np.nextafter(a, b) >= b)
        )
        xn = np.where(fx == 0, x, xn)
        if done.any():
            out[active[done]] = np.clip(xn[done], a[done], b[done])
            keep = ~done
            active, a, b, fa, fb, c, dc, xn = (v[keep] for v in (active, a, b, fa, fb, c, dc, xn))
        x = xn
    if active.size:
        out[active] = a + 0.5 * (b - a)
    return out


_NUDGE = 2.0**-40
"""Fraction of its edge (about 1e-12, at least 4 ulps) by which a vertex is moved off a node where merging
at the node would pinch."""


def _weld(vertices, faces, keys, flags, nudge, n_nodes):
    """Merge vertices with equal keys and drop the triangles that collapse.

    Merging at a node is exact and usually harmless (caps at box edges, a plane through nodes). Where
    it would make the mesh non-manifold (a singular point on a node: two sheets sharing a vertex or an
    edge), the vertices of that node are kept apart instead, each moved ``_NUDGE`` of its edge off the
    node towards the edge's other end (a vertex error of about 1e-12 of the step).
    Returns (vertices, faces, flags, number of nudged vertices).
    """
    vertices = vertices.copy()
    keys = keys.copy()
    nudged = 0
    for _ in range(3):
        v, f, fl, bad, rep = _merge(vertices, faces, keys, flags, n_nodes)
        if not bad.size:
            break
        split = np.isin(rep, bad) & np.any(nudge != 0, axis=1)
        if not split.any():
            break
        step = nudge[split]
        floor = 4 * np.spacing(np.abs(vertices[split])) * np.sign(step)
        step = np.where(np.abs(_NUDGE * step) >= np.abs(floor), _NUDGE * step, floor)
        vertices[split] += step
        keys[split] = n_nodes + len(keys) + np.arange(int(split.sum()))  # unique, not on a node any more
        nudge = np.where(split[:, None], 0.0, nudge)
        nudged += int(split.sum())
    return v, f, fl, nudged


def _merge(vertices, faces, keys, flags, n_nodes):
    """One welding pass; also returns the merged groups (by representative vertex) that are not manifold.

    Only vertices on nodes (keys below ``n_nodes``) share keys, so only they are grouped (a small sort);
    every other vertex keeps its own id. Returns (vertices, faces, flags, bad representatives,
    rep (V,): each input vertex's representative input vertex).
    """
    nv = len(keys)
    rep = np.arange(nv)
    shared = np.flatnonzero(keys < n_nodes)
    uk, first, inverse = np.unique(keys[shared], return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    counts = np.bincount(inverse, minlength=len(uk))
    rep[shared] = shared[first][inverse]
    bad = np.zeros(0, np.int64)
    if np.all(counts == 1):
        return vertices, faces, flags, bad, rep
    member = np.zeros(nv, bool)  # vertices of groups with more than one member
    member[shared[counts[inverse] > 1]] = True
    touch = member[faces].any(axis=1)
    local = rep[faces[touch]]
    local = local[(local[:, 0] != local[:, 1]) & (local[:, 1] != local[:, 2]) & (local[:, 2] != local[:, 0])]
    local = _drop_opposite_pairs(local)
    merged = np.zeros(nv, bool)
    merged[shared[first][counts > 1]] = True
    bad = _non_manifold_vertices(local, merged, nv) if len(local) else bad
    f = np.concatenate([faces[~touch], local])
    used = np.zeros(nv, bool)
    used[f.ravel()] = True
    remap = np.cumsum(used) - 1
    return vertices[used], remap[f], flags[used], bad, rep


def _non_manifold_vertices(faces, candidate, nv):
    """Candidate vertices on a directed edge used twice or whose link is not one cycle (a pinch)."""
    bad = np.zeros(nv, bool)
    e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    key = e[:, 0] * nv + e[:, 1]
    order = np.sort(key)
    dup = order[1:][order[1:] == order[:-1]]
    if dup.size:
        bad[dup // nv] = True
        bad[dup % nv] = True
    # link of each candidate vertex: for a face (v, b, c) the link edge b-c; one cycle when manifold
    corners = np.concatenate([faces, faces[:, [1, 2, 0]], faces[:, [2, 0, 1]]])
    corners = corners[candidate[corners[:, 0]]]
    if corners.size:
        ends = np.concatenate([corners[:, 0] * nv + corners[:, 1], corners[:, 0] * nv + corners[:, 2]])
        ids, inv = np.unique(ends, return_inverse=True)
        inv = inv.ravel()
        m = len(corners)
        _, label = connected_components(len(ids), np.stack([inv[:m], inv[m:]], axis=1))
        owner = ids // nv
        pairs = np.unique(np.stack([owner, label], axis=1), axis=0)
        parts = np.bincount(pairs[:, 0], minlength=nv)
        bad |= parts > 1
    return np.flatnonzero(bad & candidate)


def _flip_slivers(vertices, faces, at_node, *, rounds=4):
    """Remove zero-area triangles (three vertices on one grid line, after a nudge) by edge flips.

    A sliver (u, w, m) whose middle vertex m lies on its longest edge u-w is flipped with the triangle
    across u-w, (w, u, c), into (u, c, m) and (c, w, m); skipped where the edge m-c already exists.
    Slivers are rare (singular points on nodes) and only triangles with a corner that was on a node
    (``at_node``, (V,) bool) can be one, so the loop runs over them only.
    Returns (faces, number of flips).
    """
    flips = 0
    for _ in range(rounds):
        near = np.flatnonzero(at_node[faces].any(axis=1))  # only these can have collinear corners
        v = vertices[faces[near]]
        area2 = np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
        slivers = near[area2 == 0]
        if not slivers.size:
            break
        faces = faces.copy()
        nv = len(vertices)
        e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        lookup = dict(zip((e[:, 0] * nv + e[:, 1]).tolist(), np.repeat(np.arange(len(faces)), 3).tolist()))
        done = set()
        for t in slivers.tolist():
            if t in done:
                continue
            tri = faces[t]
            length = [np.linalg.norm(vertices[tri[(k + 1) % 3]] - vertices[tri[k]]) for k in range(3)]
            k = int(np.argmax(length))
            u, w, m = int(tri[k]), int(tri[(k + 1) % 3]), int(tri[(k + 2) % 3])
            t2 = lookup.get(w * nv + u)
            if t2 is None or t2 in done:
                continue
            c = [int(q) for q in faces[t2] if q not in (u, w)]
            if len(c) != 1 or (m * nv + c[0]) in lookup or (c[0] * nv + m) in lookup:
                continue
            c = c[0]
            faces[t] = (u, c, m)
            faces[t2] = (c, w, m)
            done.update((t, t2))
            flips += 1
        if not done:
            break
    return faces, flips


def _drop_opposite_pairs(faces):
    """Remove pairs of triangles on the same three vertices (welding can fold a fin onto itself)."""
    if not len(faces):
        return faces
    s = np.sort(faces, axis=1)
    _, inv, counts = np.unique(s, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    dup = counts[inv] > 1
    if not dup.any():
        return faces
    return faces[~dup]


def _face_source(vertices, faces, box):
    """0 for surface triangles, -1 for triangles lying in one face of the box."""
    bits = np.zeros(len(vertices), np.uint8)
    for a in range(3):
        for side in range(2):
            bits |= (vertices[:, a] == box[side, a]).astype(np.uint8) << (2 * a + side)
    cap = (bits[faces[:, 0]] & bits[faces[:, 1]] & bits[faces[:, 2]]) != 0
    return np.where(cap, -1, 0).astype(np.int32)


def _normals_and_errors(mesh, polynomial, affine, sign, on_surface, size):
    """Set ``mesh.normals``; return the vertex error statistics.

    Surface vertices get the exact gradient direction; cap vertices and vertices where the gradient
    vanishes (below 1e-9 of the coefficient scale: nodes, pinch points) get area-weighted face normals.
    """
    normals = np.zeros_like(mesh.vertices)
    need = ~on_surface
    stats = {"max_vertex_error": 0.0, "ill_conditioned_vertices": 0, "singular_vertices": 0}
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
        stats["max_vertex_error"] = float(fine.max()) if fine.size else 0.0
        stats["ill_conditioned_vertices"] = int(ill.sum())
        stats["singular_vertices"] = int(singular.sum())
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
    return stats


# ---------------------------------------------------------------------------------------------- hidden roots
def _bernstein_matrix(n, a, b):
    """Matrices mapping monomial coefficients (highest first) on s to Bernstein coefficients on [a, b].

    ``a`` and ``b`` may be arrays (S,) (then the result is (S, n+1, n+1)) or scalars ((n+1, n+1)).
    """
    a = np.asarray(a, dtype=np.float64)
    w = np.asarray(b, dtype=np.float64) - a
    k = np.arange(n + 1)
    binom = np.array([[comb(int(kk), int(mm)) for kk in k] for mm in k], dtype=np.float64)  # [m, k] = C(k, m)
    expo = np.clip(k[None, :] - k[:, None], 0, None)  # k - m where >= 0
    # q(u) = p(a + w u): d_m = sum_k c_k C(k, m) a^(k-m) w^m   (c lowest first)
    shift = binom * a[..., None, None] ** expo * w[..., None, None] ** k[:, None]
    bern = np.array([[comb(int(i), int(m)) / comb(n, int(m)) if m <= i else 0.0 for m in k] for i in k])
    return (bern @ shift)[..., ::-1]


def _variations(b, axis=-1):
    """Sign variations of Bernstein coefficients along ``axis``.

    A zero counts as positive, as node classes do; that can only add variations (a safe bound).
    """
    neg = b < 0
    d = np.diff(neg, axis=axis)
    return np.count_nonzero(d, axis=axis)


def _halve(b):
    """De Casteljau split at the midpoint: Bernstein coefficients (P, n+1) -> left, right (P, n+1)."""
    n = b.shape[1] - 1
    left = np.empty_like(b)
    right = np.empty_like(b)
    work = b.copy()
    left[:, 0], right[:, n] = work[:, 0], work[:, n]
    for k in range(1, n + 1):
        work = 0.5 * (work[:, :-1] + work[:, 1:])
        left[:, k], right[:, n - k] = work[:, 0], work[:, -1]
    return left, right


def _hidden_crossings(gp, inside, times, *, levels=24, deep_fraction=0.1):
    """(hidden, significant, tangencies, where): roots on grid edges beyond what the node classes show.

    *hidden*: extra roots on edges where the polynomial reaches the other class at one of 33 samples
    (a sliver at least about a 32nd of the step wide); *tangencies*: the others (touching, or roots
    closer than that, often at rounding level, where the count itself depends on rounding);
    *significant*: hidden crossings whose edge has no neighbouring node of the other class
    (*detached*) or whose sliver reaches deeper than ``deep_fraction`` of the step (a thin tube, a
    narrow gap): these are what ``refine='auto'`` acts on; *where* (K, 3) holds the world midpoints of
    their edges.

    Every grid line is cut into segments of 16 edges (8 above degree 4); the sign variations of the Bernstein
    coefficients on a segment bound its roots. Segments whose bound exceeds the class changes are
    split (de Casteljau) down to single edges, and edges still in doubt further, until every piece has
    at most one variation (0 or 1 certified roots) or ``levels`` halvings are spent; pieces left in doubt
    are counted by :func:`polyprims.roots.count_roots`. Roots within 1e-9 of a step from a node belong
    to the node (its class decides them) and are not hidden.
    """
    t0 = perf_counter()
    n = gp.local.order
    shape = inside.shape
    hidden = detached = tangencies = 0
    where = []
    seg_len = _SEGMENT or (16 if n <= 4 else 8)
    split = int(np.log2(seg_len))
    step = float(np.max(2 * gp.half / (np.array(shape) - 1)))
    flat = inside.ravel()
    strides = np.array([shape[1] * shape[2], shape[2], 1])
    sub = np.arange(seg_len)
    for axis in range(3):
        m = shape[axis]
        others = [b for b in range(3) if b != axis]
        coeffs = np.ascontiguousarray(gp.line_coeffs(axis).reshape(n + 1, -1))  # (n+1, L), highest first
        params = gp.params[axis]
        ds = (params[-1] - params[0]) / (m - 1)
        starts = np.arange(0, m - 1, seg_len)
        mats = _bernstein_matrix(n, params[0] + starts * ds, params[0] + (starts + seg_len) * ds)
        # Bernstein coefficients of every line on every segment, one matrix product: (S, n+1, L). A
        # segment with at most one sign variation has at most one root, which its end classes then show,
        # so only segments with two or more variations can hold a hidden crossing.
        bern = (np.ascontiguousarray(mats.reshape(-1, n + 1)) @ coeffs).reshape(len(starts), n + 1, -1)
        neg = bern < 0
        var = (neg[:, 1:] != neg[:, :-1]).sum(axis=1, dtype=np.int16)
        seg, line = np.nonzero(var >= 2)
        if not seg.size:
            continue
        pieces = bern[seg, :, line]
        # classes of the nodes of those segments only
        j, k = np.divmod(line, shape[others[1]])
        base = j * strides[others[0]] + k * strides[others[1]]
        nodes = starts[seg][:, None] + np.arange(seg_len + 1)
        valid = nodes[:, 1:] <= m - 1
        cls = flat[base[:, None] + np.minimum(nodes, m - 1) * strides[axis]]
        ch_edges = (cls[:, 1:] != cls[:, :-1]) & valid  # (P, seg_len)
        sus = _variations(pieces) > ch_edges.sum(axis=1)
        if not sus.any():
            continue
        pieces, seg, line, ch_edges, valid, cls = pieces[sus], seg[sus], line[sus], ch_edges[sus], valid[sus], cls[sus]
        for _ in range(split):
            left, right = _halve(pieces)
            pieces = np.stack([left, right], axis=1).reshape(-1, n + 1)
        edge = (starts[seg][:, None] + sub).ravel()
        line = np.repeat(line, seg_len)
        real = valid.ravel()
        pieces, edge, line, ch = pieces[real], edge[real], line[real], ch_edges.ravel()[real]
        # The node classes are the authority at the ends (their values were rounded separately).
        for end, c in ((0, cls[:, :-1].ravel()[real]), (n, cls[:, 1:].ravel()[real])):
            pieces[:, end] = np.where(c, -np.abs(pieces[:, end]) - 1e-300, np.abs(pieces[:, end]))
        doubt = _variations(pieces) > ch
        pieces, edge, line, ch = pieces[doubt], edge[doubt], line[doubt], ch[doubt]
        if not len(edge):
            continue
        count = np.zeros(len(edge), np.int64)
        owner = np.arange(len(edge))
        lo = params[0] + edge * ds
        width = np.full(len(edge), ds)
        tol = 1e-9 * ds
        # A piece whose coefficients are all within rounding of zero cannot be decided in float64: it
        # counts as a root pair here, and the depth test below calls it a tangency.
        noise = 64 * np.finfo(float).eps * np.abs(coeffs[:, line]).sum(axis=0)
        for _ in range(levels):
            v = _variations(pieces)
            flat_piece = np.abs(pieces).max(axis=1) <= noise[owner]
            v = np.where(flat_piece & (v > 1), 2, v)
            done = (v <= 1) | flat_piece
            count += np.bincount(owner[done], weights=v[done], minlength=len(edge)).astype(np.int64)
            keep = ~done
            pieces, owner, lo, width = pieces[keep], owner[keep], lo[keep], width[keep]
            if not len(owner):
                break
            left, right = _halve(pieces)
            pieces = np.concatenate([left, right])
            owner = np.concatenate([owner, owner])
            width = np.concatenate([0.5 * width, 0.5 * width])
            lo = np.concatenate([lo, lo + width[: len(lo)]])
        if len(owner):
            a = np.maximum(lo, params[0] + edge[owner] * ds + tol)
            b = np.minimum(lo + width, params[0] + (edge[owner] + 1) * ds - tol)
            ok = a <= b
            c = np.maximum(_roots.count_roots(coeffs[:, line[owner[ok]]].T, a[ok], b[ok]), 0)
            count += np.bincount(owner[ok], weights=c, minlength=len(edge)).astype(np.int64)
        # a root at a node shows in the Bernstein end coefficient; the node's class already accounts for it
        extra = count - ch
        mask = extra > 0
        if not mask.any():
            continue
        det = _detached(inside, axis, line[mask], edge[mask], shape)
        depth = _depth(
            gp,
            axis,
            coeffs[:, line[mask]].T,
            params[0] + edge[mask] * ds,
            ds,
            ch_end_inside=flat_inside_at(flat, strides, axis, others, shape, line[mask], edge[mask]),
            line=line[mask],
        )
        wide = depth > 1e-9 * step
        hidden += int(extra[mask][wide].sum())
        tangencies += int(extra[mask][~wide].sum())
        significant = det | (depth > deep_fraction * step)
        detached += int(significant.sum())
        if significant.any():
            j, k = np.divmod(line[mask][significant], shape[others[1]])
            node = np.empty((len(j), 3))
            node[:, axis] = params[0] + (edge[mask][significant] + 0.5) * ds
            node[:, others[0]] = gp.params[others[0]][j]
            node[:, others[1]] = gp.params[others[1]][k]
            where.append(gp.centre + gp.half * node)
    times["hidden"] = times.get("hidden", 0.0) + perf_counter() - t0
    return hidden, detached, tangencies, (np.concatenate(where) if where else np.zeros((0, 3)))


def _detached(inside, axis, line_index, edge, shape):
    """Which of the given edges have no node of the other class among their side neighbours."""
    others = [b for b in range(3) if b != axis]
    j, k = np.unravel_index(line_index, (shape[others[0]], shape[others[1]]))
    idx = np.zeros((len(edge), 3), np.int64)
    idx[:, axis] = edge
    idx[:, others[0]] = j
    idx[:, others[1]] = k
    own = inside[idx[:, 0], idx[:, 1], idx[:, 2]]
    attached = np.zeros(len(edge), bool)
    for step in (0, 1):
        for b in others:
            for d in (-1, 1):
                q = idx.copy()
                q[:, axis] += step
                q[:, b] += d
                ok = (q[:, b] >= 0) & (q[:, b] < shape[b])
                qq = np.clip(q, 0, np.array(shape) - 1)
                attached |= ok & (inside[qq[:, 0], qq[:, 1], qq[:, 2]] != own)
    return ~attached


def flat_inside_at(flat, strides, axis, others, shape, line, edge):
    """Class of the start node of each (line, edge) along ``axis``."""
    j, k = np.divmod(line, shape[others[1]])
    return flat[j * strides[others[0]] + k * strides[others[1]] + edge * strides[axis]]


def _depth(gp, axis, coeffs, lo, ds, *, ch_end_inside, line, samples=33):
    """How far (world units) the hidden part of each edge reaches into the other class.

    The edge polynomial is sampled at ``samples`` points; at the sample most of the other class the
    first-order distance ``|f| / |grad f|`` (exact gradient of the grid polynomial) is the estimate.
    Zero where no sample is of the other class (a sliver thinner than a 32nd of the step).
    """
    t = lo[:, None] + ds * np.linspace(0.0, 1.0, samples)[None, :]
    vals = np.zeros_like(t)
    for k in range(coeffs.shape[1]):
        vals = vals * t + coeffs[:, k : k + 1]
    signed = np.where(ch_end_inside[:, None], vals, -vals)  # > 0 means the other class
    best = np.argmax(signed, axis=1)
    rows = np.arange(len(t))
    depth = np.zeros(len(t))
    other = signed[rows, best] > 0
    if other.any():
        others = [b for b in range(3) if b != axis]
        j, k = np.divmod(line[other], len(gp.params[others[1]]))
        pts = np.empty((int(other.sum()), 3))
        pts[:, axis] = t[rows[other], best[other]]
        pts[:, others[0]] = gp.params[others[0]][j]
        pts[:, others[1]] = gp.params[others[1]][k]
        value, grad = gp.local.value_and_gradient(pts)
        gnorm = np.linalg.norm(grad / gp.half, axis=1)
        depth[other] = np.abs(value) / np.where(gnorm > 0, gnorm, np.inf)
    return depth
