"""The records passed between the stages of the leaf mesher (see :mod:`polyprims.meshing.leaf`)."""

from typing import NamedTuple

import numpy as np

from ..meshdata import Mesh
from ..polynomial import Polynomial

__all__ = ["LeafParts", "VertexErrors", "HiddenScan", "GridResult"]


class LeafParts(NamedTuple):
    """What the mesher needs of a primitive: its object polynomial and how world points reach it."""

    polynomial: Polynomial  #: object-space polynomial (after the square-free step, the one meshed)
    affine: np.ndarray  #: (3, 4) world -> object map ``[A | b]`` (the inverse of the transform)
    sign: float  #: +1, or -1 for ``inverse`` (the solid is ``{sign * f < 0}``)
    sturm: bool  #: the shape asks for the Sturm solver


class VertexErrors(NamedTuple):
    """Vertex error figures (:func:`polyprims.meshing.normals.normals_and_errors`)."""

    max_vertex_error: float  #: largest ``|f| / |grad f|`` over well-conditioned surface vertices
    ill_conditioned_vertices: int  #: vertices whose error is rounding of ``f`` alone (next to singular points)
    singular_vertices: int  #: vertices with a vanishing gradient (face-normal fallback)


class HiddenScan(NamedTuple):
    """Result of the hidden-crossing scan (:func:`polyprims.meshing.hidden.hidden_crossings`); None when skipped."""

    hidden: int | None  #: extra root pairs that reach the other class
    detached: int | None  #: the significant ones: detached from the surface or deeper than a tenth of the step
    tangencies: int | None  #: extra roots that do not (touching, or closer than a 32nd of the step)
    where: np.ndarray  #: (K, 3) world midpoints of the significant crossings' edges

    @classmethod
    def skipped(cls):
        """Return the record of a scan that did not run."""
        return cls(None, None, None, np.zeros((0, 3)))


class GridResult(NamedTuple):
    """One pass of the mesher on a fixed grid (or a coarse pass with a local refinement spliced in)."""

    mesh: Mesh  #: closed, outward, with normals and ``face_source``
    errors: VertexErrors
    nudged_vertices: int  #: vertices kept apart at pinching nodes (:func:`polyprims.meshing.weld.weld`)
    flipped_slivers: int  #: zero-area triangles removed by edge flips
    scan: HiddenScan
    messages: tuple = ()  #: Messages of a local refinement
