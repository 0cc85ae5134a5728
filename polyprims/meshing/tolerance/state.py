"""The mutable state of an adaptive mesh: vertices, faces, what each face stands for, per-half-edge sagittas.

Vertices are only ever appended (splits) or moved (smoothing, collapses keep ids and leave unused rows that
:meth:`AdaptiveMesh.compact` drops), so vertex ids, and the sagittas recorded per half-edge, stay valid
across rounds.
"""

from dataclasses import dataclass

import numpy as np

from .geometry import cross


@dataclass
class AdaptiveMesh:
    """Arrays of an adaptive mesh.

    Attributes
    ----------
    vertices : ndarray (V, 3)
    faces : ndarray (F, 3)
    support : ndarray (F,)
        Support id per face (:class:`polyprims.adaptive.supports.Supports`).
    sagitta : ndarray (F, 3)
        Known or predicted sagitta of half-edge ``3 f + k`` (how far its midpoint is from the surface), NaN
        where unknown.
    certified : ndarray (F,)
        Faces already certified within the tolerance (cleared for faces that change).
    unprojected : int
        Vertices placed at chord midpoints because no projection was found (next to singular points).
    """

    vertices: np.ndarray
    faces: np.ndarray
    support: np.ndarray
    sagitta: np.ndarray
    certified: np.ndarray
    unprojected: int = 0

    @property
    def nv(self):
        """Number of vertex rows."""
        return len(self.vertices)

    def triangles(self, rows=None):
        """Corner coordinates (F, 3, 3) of all faces or of ``rows``."""
        f = self.faces if rows is None else self.faces[rows]
        return self.vertices[f]

    def face_normals(self, rows=None):
        """Unnormalised face normals (twice the area), (F, 3)."""
        t = self.triangles(rows)
        return cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])

    def compact(self):
        """Drop vertex rows no face uses; returns the old -> new id map (-1 for dropped)."""
        used = np.zeros(self.nv, bool)
        used[self.faces.ravel()] = True
        remap = np.cumsum(used) - 1
        remap[~used] = -1
        self.vertices = self.vertices[used]
        self.faces = remap[self.faces]
        return remap
