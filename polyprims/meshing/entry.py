"""The public meshing entry point: one call for every shape, primitive or CSG tree.

:func:`mesh` resolves the bounds (the user's, cut down to the shape's finite bounds, or the finite
bounds alone), then sends a bare primitive to :func:`polyprims.meshing.leaf.mesh_leaf` and anything else
(CSG trees, primitives with ``clipped_by``) to :func:`polyprims.meshing.csg.mesh_tree`.
"""

from collections.abc import Callable
from typing import Any

from numpy.typing import ArrayLike

from ..limits import RESOLUTION_DEFAULT
from ..meshdata import Mesh
from ..shapes import Poly, Shape
from . import boxes, csg, leaf
from .options import MeshOptions


def mesh(
    shape: Shape,
    bounds: ArrayLike | None = None,
    resolution: int | None = None,
    *,
    tolerance: float | None = None,
    progress: Callable[[float, str], object] | None = None,
    **options: Any,
) -> Mesh:
    """Mesh a shape within bounds, on a grid of ``resolution`` or to a ``tolerance``.

    Parameters
    ----------
    shape : Shape
        A :class:`~polyprims.shapes.Poly` or :class:`~polyprims.shapes.CSG` tree.
    bounds : array_like, shape (2, 3), optional
        ``((x0, y0, z0), (x1, y1, z1))`` in POV coordinates. None takes the shape's own finite bounds
        (from ``clipped_by``, ``bounded_by``, known primitive boxes or finite CSG).
    resolution : int, optional
        Grid nodes along the longest side of ``bounds`` (3 to 4096, default 128); the grid step is the same
        for every primitive of a tree. With ``tolerance`` it only sets the start grid (by default chosen
        for the shape and the tolerance).
    tolerance : float, optional, keyword-only
        The largest distance (world units) from any point of any triangle to the surface it stands for
        (both surfaces along creases; cut caps lie on the box faces, their boundary on the surface): the
        mesh is refined adaptively and every triangle certified
        (:func:`polyprims.meshing.tolerance.mesh_to_tolerance`); ``stats["max_deviation"]`` is the certified
        bound, ``stats["max_deviation_sampled"]`` a sampled check.
    progress : callable, optional, keyword-only
        ``progress(fraction, message)``, called as the work goes on (with ``tolerance``; on a grid at the start,
        after each primitive of a tree and at the end). An exception it raises (a cancel) propagates out of this
        call unchanged.
    **options
        The mesher's options (:class:`~polyprims.meshing.options.MeshOptions`: ``solver``, ``refine``,
        ``max_bytes``, ``max_nodes``, ``square_free``, ``scan_hidden``), validated once; ``cache`` (a
        :class:`~polyprims.meshing.leafcache.LeafCache`, or False) selects the CSG leaf cache.

    Returns
    -------
    Mesh
        See :class:`polyprims.meshdata.Mesh`. ``stats`` is a :class:`~polyprims.meshing.stats.Stats` (the same
        fields for a primitive and a tree); ``stats["messages"]`` explains empty or degenerate results.

    Raises
    ------
    PolyprimsError
        When the shape is infinite and no bounds are given ("... is infinite ... pass bounds=..."), or the
        bounds or resolution are malformed.

    Examples
    --------
    >>> import polyprims
    >>> ball = polyprims.Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, 0, 0, 0, -1])
    >>> m = polyprims.mesh(ball, bounds=((-2, -2, -2), (2, 2, 2)), resolution=32)
    >>> bool(m.is_closed())
    True
    >>> fine = polyprims.mesh(ball, bounds=((-2, -2, -2), (2, 2, 2)), tolerance=1e-3)
    >>> fine.stats["max_deviation"]
    0.001
    """
    cache = options.pop("cache", None)
    opts = MeshOptions.from_keywords(**options)
    if tolerance is not None:
        from .tolerance import mesh_to_tolerance

        return mesh_to_tolerance(
            shape, bounds, tolerance, resolution=resolution, progress=progress, cache=cache, options=opts
        )
    if progress is not None:
        progress(0.0, "meshing")
    resolution = RESOLUTION_DEFAULT if resolution is None else resolution
    result = mesh_uniform(shape, bounds, resolution, cache, opts, progress=progress)
    if progress is not None:
        progress(1.0, f"done: {len(result.faces)} triangles")
    return result


def mesh_uniform(
    shape: Shape,
    bounds: ArrayLike | None,
    resolution: int,
    cache: Any,
    opts: MeshOptions,
    *,
    progress: Callable[[float, str], object] | None = None,
) -> Mesh:
    """Mesh on the grid: a bare primitive by the leaf driver, anything else by the tree layer.

    ``stats["bounds"]`` is the box meshed (the root box of a tree), ``sources`` the primitives.
    """
    if isinstance(shape, Poly) and not shape.clipped_by:
        box, step = boxes.root_bounds(shape, bounds, resolution)
        if not boxes.is_empty_box(box):
            return leaf.mesh_leaf(shape, (tuple(box[0]), tuple(box[1])), boxes.grid_resolution(box, step), options=opts)
    return csg.mesh_tree(shape, bounds, resolution, cache=cache, options=opts, progress=progress)
