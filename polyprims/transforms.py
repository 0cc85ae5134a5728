"""4×4 affine matrices for POV-Ray's transforms, in column-vector form (world = M @ [p, 1]).

POV-Ray writes matrices for row vectors (p' = p M); :func:`from_pov_matrix` converts its
``matrix <...12 values...>``. Rotations follow POV-Ray: ``rotate <a, b, c>`` turns about x by a, then
about y by b, then about z by c degrees, with the usual matrices in POV's own (left-handed)
coordinates, so ``rotate <90, 0, 0>`` takes +y to +z.
"""

import numpy as np

from .errors import PolyprimsError


def _vec3(v, what):
    a = np.asarray(v, dtype=np.float64).ravel()
    if a.size == 1:
        a = np.repeat(a, 3)
    if a.size != 3 or not np.all(np.isfinite(a)):
        raise PolyprimsError(f"{what} needs a finite 3-vector, got {v!r}")
    return a


def translation(v):
    """Matrix of ``translate v``."""
    m = np.eye(4)
    m[:3, 3] = _vec3(v, "translate")
    return m


def scaling(v):
    """Matrix of ``scale v`` (a scalar scales uniformly); a zero factor is an error, as in POV-Ray."""
    s = _vec3(v, "scale")
    if np.any(s == 0):
        raise PolyprimsError(f"scale factors must be nonzero, got <{s[0]:g}, {s[1]:g}, {s[2]:g}>")
    return np.diag([s[0], s[1], s[2], 1.0])


def _axis_rotation(axis, degrees):
    t = np.radians(degrees)
    c, s = np.cos(t), np.sin(t)
    a, b = [(1, 2), (2, 0), (0, 1)][axis]
    m = np.eye(4)
    m[a, a], m[a, b], m[b, a], m[b, b] = c, -s, s, c
    return m


def rotation(degrees):
    """Matrix of ``rotate <a, b, c>``: about x, then y, then z, in degrees."""
    a = _vec3(degrees, "rotate")
    return _axis_rotation(2, a[2]) @ _axis_rotation(1, a[1]) @ _axis_rotation(0, a[0])


def from_pov_matrix(values):
    """Matrix of POV's ``matrix <v00, v01, v02, v10, ..., v30, v31, v32>`` (12 values, row-vector form)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size != 12:
        raise PolyprimsError(f"matrix needs 12 values, got {v.size}")
    rows = v.reshape(4, 3)
    m = np.eye(4)
    m[:3, :3] = rows[:3].T
    m[:3, 3] = rows[3]
    if abs(np.linalg.det(m)) < 1e-300:
        raise PolyprimsError("matrix is singular (its 3×3 part has zero determinant)")
    return m


def to_pov_matrix(m):
    """Return the 12 POV ``matrix`` values of a 4×4 column-vector affine matrix."""
    m = np.asarray(m, dtype=np.float64).reshape(4, 4)
    return np.vstack([m[:3, :3].T, m[:3, 3]]).ravel().tolist()


_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=bool)


def transform_bounds(bounds, m):
    """Axis-aligned box around the image of a box under an affine matrix (its 8 corners)."""
    lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
    world = np.where(_CORNERS, hi, lo) @ m[:3, :3].T + m[:3, 3]
    return world.min(axis=0), world.max(axis=0)


def affine_inverse(m):
    """Return the inverse of a 4x4 affine matrix by its 3x3 cofactors (no LAPACK call: cheaper for one matrix).

    Examples
    --------
    >>> m = translation((1, 2, 3)) @ rotation((10, 20, 30)) @ scaling((1, 2, -3))
    >>> bool(np.allclose(affine_inverse(m) @ m, np.eye(4)))
    True
    """
    m = np.asarray(m, dtype=np.float64)
    (a, b, c), (d, e, f), (g, h, i) = m[:3, :3].tolist()
    cof = np.array(
        [
            [e * i - f * h, c * h - b * i, b * f - c * e],
            [f * g - d * i, a * i - c * g, c * d - a * f],
            [d * h - e * g, b * g - a * h, a * e - b * d],
        ]
    )
    out = np.eye(4)
    out[:3, :3] = cof / (a * cof[0, 0] + b * cof[1, 0] + c * cof[2, 0])
    out[:3, 3] = -out[:3, :3] @ m[:3, 3]
    return out
