"""The public meshing entry point: one call for every shape, primitive or CSG tree.

:func:`mesh` resolves the bounds (the user's, cut down to the shape's finite bounds, or the finite
bounds alone), then sends a bare primitive to :func:`polyprims.meshing.leaf.mesh_leaf` and anything else
(CSG trees, primitives with ``clipped_by``) to :func:`polyprims.meshing.csg.mesh_tree`.
"""

from typing import Any

from numpy.typing import ArrayLike

from ..limits import RESOLUTION_DEFAULT
from ..meshdata import Mesh
from ..shapes import Poly, Shape
from . import boxes, csg, leaf
from .options import MeshOptions


def mesh(shape: Shape, bounds: ArrayLike | None = None, resolution: int = RESOLUTION_DEFAULT, **options: Any) -> Mesh:
    """Mesh a shape within bounds.

    Parameters
    ----------
    shape : Shape
        A :class:`~polyprims.shapes.Poly` or :class:`~polyprims.shapes.CSG` tree.
    bounds : array_like, shape (2, 3), optional
        ``((x0, y0, z0), (x1, y1, z1))`` in POV coordinates. None takes the shape's own finite bounds
        (from ``clipped_by``, ``bounded_by``, known primitive boxes or finite CSG).
    resolution : int
        Grid nodes along the longest side of ``bounds`` (3 to 4096); the grid step is the same for every
        primitive of a tree.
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
    """
    cache = options.pop("cache", None)
    opts = MeshOptions.from_keywords(**options)
    if isinstance(shape, Poly) and not shape.clipped_by:
        box, step = boxes.root_bounds(shape, bounds, resolution)
        if not boxes.is_empty_box(box):
            return leaf.mesh_leaf(shape, (tuple(box[0]), tuple(box[1])), boxes.grid_resolution(box, step), options=opts)
    return csg.mesh_tree(shape, bounds, resolution, cache=cache, options=opts)
