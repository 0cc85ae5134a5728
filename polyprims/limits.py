"""The limits every caller shares: one place that states and checks resolution, bounds and budgets.

The core (:func:`polyprims.mesh`, the mesher, the CSG layer), the command line and the Blender
properties all take their ranges from here, so that a value one of them accepts is accepted by all.
"""

import numpy as np

from .errors import PolyprimsError

MAX_ORDER = 35
"""Highest polynomial order (POV-Ray's own limit for ``poly``)."""

RESOLUTION_MIN = 3
"""Fewest grid nodes along the longest side of the bounds."""

RESOLUTION_MAX = 4096
"""Most grid nodes along the longest side of the bounds (the memory budget usually binds first)."""

RESOLUTION_DEFAULT = 128
"""Grid nodes along the longest side when the caller gives none."""

MAX_NESTING = 32
"""Deepest nesting of boolean results (in Blender) and CSG trees walked recursively."""

DEFAULT_MAX_BYTES = 3 << 30
"""Memory the mesher may plan to use for one grid (bytes)."""

DEFAULT_MAX_NODES = 1 << 24
"""Node budget that automatic refinement does not exceed (about 256³)."""

TOLERANCE_MIN_RELATIVE = 1e-9
"""Smallest tolerance, as a fraction of the box's longest side (float64 geometry certifies no less)."""

TOLERANCE_MAX_FACES = 4_000_000
"""Triangle budget of tolerance meshing: refinement stops (and says so) before it would exceed it."""

TOLERANCE_MAX_ROUNDS = 60
"""Round budget of tolerance meshing's certification (next to singular sets failures may not shrink)."""


def check_resolution(resolution):
    """Validate ``resolution`` (grid nodes along the longest side) and return it as an int.

    Raises
    ------
    PolyprimsError
        When it is not an integer from :data:`RESOLUTION_MIN` to :data:`RESOLUTION_MAX`.
    """
    if (
        isinstance(resolution, bool)
        or not isinstance(resolution, (int, np.integer))
        or not RESOLUTION_MIN <= resolution <= RESOLUTION_MAX
    ):
        raise PolyprimsError(
            f"resolution must be an integer from {RESOLUTION_MIN} to {RESOLUTION_MAX} (grid nodes along the longest "
            f"side of the bounds), got {resolution!r}"
        )
    return int(resolution)


def check_bounds(bounds, what="bounds"):
    """Validate bounds and return them as a (2, 3) float64 array ``[lo, hi]``.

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


def check_tolerance(tolerance, size):
    """Validate ``tolerance`` (world units) for a box whose longest side is ``size``; return it as a float.

    Raises
    ------
    PolyprimsError
        When it is not a positive finite number, or below :data:`TOLERANCE_MIN_RELATIVE` of ``size``.

    Examples
    --------
    >>> check_tolerance(1e-3, 2.0)
    0.001
    """
    try:
        t = float(tolerance)
    except (TypeError, ValueError):
        raise PolyprimsError(f"tolerance must be a positive number (world units), got {tolerance!r}") from None
    if isinstance(tolerance, bool) or not np.isfinite(t) or t <= 0:
        raise PolyprimsError(f"tolerance must be a positive finite number (world units), got {tolerance!r}")
    if t < TOLERANCE_MIN_RELATIVE * size:
        raise PolyprimsError(
            f"tolerance {t:g} is below {TOLERANCE_MIN_RELATIVE:g} of the box size {size:g}: float64 geometry "
            "cannot certify it"
        )
    return t


def check_budget(value, name):
    """Validate a budget (``max_bytes``, ``max_nodes``) and return it as an int.

    Raises
    ------
    PolyprimsError
        When it is not a positive integer.

    Examples
    --------
    >>> check_budget(1 << 20, "max_nodes")
    1048576
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
        raise PolyprimsError(f"{name} must be a positive integer, got {value!r}")
    return int(value)
