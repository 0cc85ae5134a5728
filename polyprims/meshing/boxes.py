"""Boxes of the CSG layer: the root box a shape is meshed in, its grid step and the lattice leaves share."""

import numpy as np

from ..errors import PolyprimsError
from ..extents import extent, finite_box
from ..limits import RESOLUTION_MIN, check_bounds, check_resolution

PAD_STEPS = 2.0  # finite bounds are padded by this many grid steps


def make_box(lo, hi):
    """Return the box ``[lo, hi]`` as a (2, 3) float64 array."""
    return np.array([lo, hi], dtype=np.float64)


def intersect(a, b):
    """Return the intersection of two boxes (empty when ``lo >= hi`` somewhere)."""
    return make_box(np.maximum(a[0], b[0]), np.minimum(a[1], b[1]))


def grow(box, d):
    """Return the box grown by ``d`` on every side (shrunk for negative ``d``)."""
    return make_box(box[0] - d, box[1] + d)


def is_empty_box(box):
    """Return True when the box (2, 3) has no volume."""
    return bool(np.any(box[1] <= box[0]))


def root_bounds(shape, bounds, resolution, *, memo=None):
    """Return the box a shape is meshed in, and the grid step.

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

    ``memo`` is :func:`polyprims.extents.extent`'s (the CSG walk shares it).
    """
    resolution = check_resolution(resolution)
    if bounds is None:
        fb = finite_box(shape, memo=memo)
        if fb is None:
            raise PolyprimsError(
                f"shape {shape_label(shape)} is infinite (no clipped_by, bounded_by or finite CSG): "
                f"pass bounds=((x0, y0, z0), (x1, y1, z1))"
            )
        fb = np.array(fb, dtype=np.float64)
        size = max(float(np.max(fb[1] - fb[0])), 1e-9)
        box = grow(fb, PAD_STEPS * size / max(resolution - 1 - 2 * PAD_STEPS, 1))
        return box, float(np.max(box[1] - box[0])) / (resolution - 1)
    box = check_bounds(bounds)
    step = float(np.max(box[1] - box[0])) / (resolution - 1)
    # each side on its own: an infinite end of the shape's extent leaves the user's side as it is
    ext = grow(extent(shape, memo=memo), PAD_STEPS * step)
    with np.errstate(invalid="ignore"):
        lo = np.where(np.isfinite(ext[0]), box[0] + np.floor((ext[0] - box[0]) / step + 1e-9) * step, box[0])
        hi = np.where(np.isfinite(ext[1]), box[0] + np.ceil((ext[1] - box[0]) / step - 1e-9) * step, box[1])
    return make_box(np.maximum(box[0], lo), np.minimum(box[1], hi)), step


def grid_resolution(box, step):
    """Grid nodes along the longest side of ``box`` for grid step ``step`` (at least ``RESOLUTION_MIN``)."""
    return max(RESOLUTION_MIN, int(np.rint(float(np.max(box[1] - box[0])) / step)) + 1)


def shape_label(shape):
    """Return a short label for messages: the kind and the name of a shape."""
    name = getattr(shape, "name", None)
    kind = getattr(shape, "op", None) or getattr(shape, "source", None) or getattr(shape, "kind", None)
    return f"{kind} {name!r}" if name else str(kind or type(shape).__name__)
