"""The one place where POV-Ray axes become Blender axes and back.

POV-Ray is left-handed with y up; Blender is right-handed with z up. POV ``(x, y, z)`` maps to
Blender ``(x, z, y)``: a swap of the last two axes, which is a reflection, so it turns the
left-handed frame into a right-handed one, and it is its own inverse. Because it is a reflection
it also reverses the orientation of triangles, so face winding is flipped with it.

Every conversion in the add-on goes through this module (points, normals, bounds, 4x4 matrices,
face winding); nothing else in ``operators`` swaps axes by hand.
"""

import numpy as np

#: Axis permutation POV -> Blender (and Blender -> POV, it is an involution).
PERMUTATION = (0, 2, 1)

#: The 4x4 homogeneous matrix of the swap; ``SWAP @ SWAP`` is the identity.
SWAP = np.eye(4)[[0, 2, 1, 3]]

#: POV units per Blender object unit: the swap is a reflection, no scale (lengths go through
#: :func:`blender_to_pov_length`, so that a scale entering here reaches tolerances too).
POV_PER_BLENDER_UNIT = 1.0


def blender_to_pov_length(length):
    """Convert a length (a max deviation) from Blender object units to POV units.

    >>> blender_to_pov_length(0.25)
    0.25
    """
    return float(length) * POV_PER_BLENDER_UNIT


def pov_to_blender_points(points, dtype=np.float64):
    """Convert points or vectors (normals too) from POV to Blender axes.

    Parameters
    ----------
    points : array_like, shape (..., 3)
    dtype : numpy dtype, optional
        Of the result; float32 is what Blender stores.

    Returns
    -------
    ndarray, shape (..., 3)
        A new array; the conversion is an exact permutation (no rounding beyond ``dtype``'s).
    """
    return np.asarray(points)[..., PERMUTATION].astype(dtype, copy=False)


def blender_to_pov_points(points):
    """Convert points or vectors from Blender to POV axes (shape (..., 3) -> (..., 3), exact)."""
    return np.asarray(points, dtype=np.float64)[..., PERMUTATION].copy()


def pov_to_blender_matrix(matrix):
    """Convert a 4x4 POV object->world matrix (column vectors) into the Blender one.

    Parameters
    ----------
    matrix : array_like, shape (4, 4)

    Returns
    -------
    ndarray, shape (4, 4)
        ``SWAP @ matrix @ SWAP``: rows and columns permuted, exact.
    """
    return SWAP @ np.asarray(matrix, dtype=np.float64) @ SWAP


def blender_to_pov_matrix(matrix):
    """Convert a 4x4 Blender object->world matrix into the POV one (exact permutation)."""
    return SWAP @ np.asarray(matrix, dtype=np.float64) @ SWAP


#: Corner order of a triangle in Blender for POV corners 0, 1, 2: the winding reversed by swapping the last two.
CORNERS = (0, 2, 1)

#: The Blender corner whose edge (to the next Blender corner) is POV edge k, from POV corner k to k + 1.
EDGE_CORNERS = (2, 1, 0)


def pov_to_blender_faces(faces, dtype=None):
    """Reverse the winding of triangles, as the reflection between the frames requires.

    Parameters
    ----------
    faces : array_like, shape (F, 3), integer
    dtype : numpy dtype, optional
        Of the result (int32 is what Blender stores); by default the input's.

    Returns
    -------
    ndarray, shape (F, 3), C-contiguous
        Blender corner ``k`` of a face is POV corner ``CORNERS[k]`` (and the other way round).
    """
    faces = np.asarray(faces)
    out = faces.astype(dtype or faces.dtype)  # a contiguous copy, then two columns swapped in place
    out[:, 1], out[:, 2] = faces[:, 2], faces[:, 1]
    return out


def blender_to_pov_bounds(bounds_min, bounds_max):
    """Blender box corners -> POV box corners ``((x0, y0, z0), (x1, y1, z1))`` as tuples of floats."""
    lo = blender_to_pov_points(bounds_min)
    hi = blender_to_pov_points(bounds_max)
    return tuple(float(v) for v in lo), tuple(float(v) for v in hi)


def pov_to_blender_bounds(bounds_min, bounds_max):
    """POV box corners -> Blender box corners (a permutation keeps min below max)."""
    lo = pov_to_blender_points(bounds_min)
    hi = pov_to_blender_points(bounds_max)
    return tuple(float(v) for v in lo), tuple(float(v) for v in hi)
