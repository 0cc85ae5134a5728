"""Triangle meshes of closed solids: the arrays the mesher returns, their measures, checks and file output.

A :class:`Mesh` holds float64 vertices, int64 triangles wound counter-clockwise seen from outside
(right-handed in the coordinates given, so :meth:`Mesh.volume` is positive for a solid), per-vertex
normals and, for each triangle, the index of the primitive it lies on (``-1`` for triangles lying on
the faces of the bounds box, the cut caps). It converts to and from :mod:`manifold3d` without losing
float64 precision and writes ``.ply``, ``.obj`` and ``.stl``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import PolyprimsError
from .graphs import connected_components

__all__ = ["Mesh"]


@dataclass
class Mesh:
    """A triangle mesh with provenance.

    Attributes
    ----------
    vertices : ndarray, shape (V, 3), float64
    faces : ndarray, shape (F, 3), int64
        Vertex indices, counter-clockwise seen from outside.
    normals : ndarray, shape (V, 3), float64
        Unit outward normals (never NaN).
    face_source : ndarray, shape (F,), int32
        Index into ``sources`` of the surface each triangle lies on, ``-1`` for cut caps on the box.
    sources : list
        The primitives (:class:`polyprims.shapes.Poly`) that ``face_source`` refers to.
    stats : Mapping
        What the mesher measured: a :class:`polyprims.meshing.stats.Stats` for the meshes of
        :func:`polyprims.mesh` (an empty dict for meshes made otherwise).
    crease_corner_index, crease_corner_normals : ndarray, shapes (C,) and (C, 3), optional
        :meth:`crease_corners`, when the producer computed them already (the CSG layer does); None computes
        them from the sources when needed.
    crease_edge_index : ndarray of int64, shape (H,), optional
        The edges between faces of different sources as half-edge ids ``3 * face + k`` (from corner ``k``
        to corner ``k + 1``; one or both halves of each edge), when the producer knows them (the CSG layer
        does): renderers need them marked sharp.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray = None  # type: ignore[assignment]  # None: area-weighted face normals (__post_init__)
    face_source: np.ndarray = None  # type: ignore[assignment]  # None: all zero (__post_init__)
    sources: list = field(default_factory=list)
    stats: Mapping[str, Any] = field(default_factory=dict)
    crease_corner_index: np.ndarray | None = None
    crease_corner_normals: np.ndarray | None = None
    crease_edge_index: np.ndarray | None = None

    def __post_init__(self) -> None:
        """Convert the arrays to their dtypes and fill the defaults."""
        self.vertices = np.ascontiguousarray(self.vertices, dtype=np.float64).reshape(-1, 3)
        self.faces = np.ascontiguousarray(self.faces, dtype=np.int64).reshape(-1, 3)
        if self.normals is None:
            self.normals = self.face_normals_at_vertices()
        self.normals = np.ascontiguousarray(self.normals, dtype=np.float64).reshape(-1, 3)
        if self.face_source is None:
            self.face_source = np.zeros(len(self.faces), dtype=np.int32)
        self.face_source = np.ascontiguousarray(self.face_source, dtype=np.int32).reshape(-1)
        if len(self.faces) and (np.min(self.faces) < 0 or np.max(self.faces) >= len(self.vertices)):
            raise PolyprimsError("faces refer to vertices that do not exist")
        if len(self.face_source) != len(self.faces) or len(self.normals) != len(self.vertices):
            raise PolyprimsError("face_source must have one entry per face and normals one row per vertex")
        index, corner_normals = self.crease_corner_index, self.crease_corner_normals
        if (index is None) != (corner_normals is None) or (
            index is not None and corner_normals is not None and np.shape(corner_normals) != (len(index), 3)
        ):
            raise PolyprimsError("crease_corner_index (C,) and crease_corner_normals (C, 3) go together")

    @classmethod
    def empty(cls, *, stats: Mapping[str, Any] | None = None) -> Mesh:
        """Return a mesh with no vertices and no faces."""
        return cls(
            np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3)), np.zeros(0, np.int32), [], dict(stats or {})
        )

    @classmethod
    def box(cls, lo: ArrayLike, hi: ArrayLike) -> Mesh:
        """Return the closed box ``[lo, hi]`` as 12 outward-wound triangles, all cut faces (``face_source`` -1)."""
        lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        # vertex index = 4*ix + 2*iy + iz; counter-clockwise seen from outside
        faces = np.array(
            [
                [0, 1, 3],
                [0, 3, 2],
                [4, 6, 7],
                [4, 7, 5],
                [0, 4, 5],
                [0, 5, 1],
                [2, 3, 7],
                [2, 7, 6],
                [0, 2, 6],
                [0, 6, 4],
                [1, 5, 7],
                [1, 7, 3],
            ],
            dtype=np.int64,
        )
        return cls(corners, faces, face_source=np.full(12, -1, np.int32))

    def transformed(self, matrix: ArrayLike) -> Mesh:
        """Return the mesh mapped by the 4x4 affine ``matrix`` (column vectors), sources and normals included.

        Normals go through the inverse transpose and are normalised again; a reflection (negative
        determinant) reverses every triangle, so the mesh stays wound outwards, and renumbers the crease
        corners and half-edges to match.

        Examples
        --------
        >>> cube = Mesh.box((0, 0, 0), (1, 1, 1))
        >>> moved = cube.transformed([[-2, 0, 0, 5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        >>> moved.vertices.min(axis=0).tolist(), round(moved.volume(), 12)
        ([3.0, 0.0, 0.0], 2.0)
        """
        m = np.asarray(matrix, dtype=np.float64).reshape(4, 4)
        a, t = m[:3, :3], m[:3, 3]
        inverse = np.linalg.inv(a)
        vertices = self.vertices @ a.T + t
        normals = _unit_or(self.normals @ inverse, np.array([0.0, 0.0, 1.0]))
        faces, corners, edges = self.faces, self.crease_corner_index, self.crease_edge_index
        if np.linalg.det(a) < 0:
            faces = faces[:, ::-1]
            if corners is not None:
                corners = corners - corners % 3 + (2 - corners % 3)  # corner k is now corner 2 - k
            if edges is not None:
                edges = edges - edges % 3 + np.array([1, 0, 2])[edges % 3]  # edge k->k+1 is now the same edge
        corner_normals = self.crease_corner_normals
        if corner_normals is not None:
            corner_normals = _unit_or(corner_normals @ inverse, np.array([0.0, 0.0, 1.0]))
        return Mesh(
            vertices=vertices,
            faces=faces,
            normals=normals,
            face_source=self.face_source,
            sources=[s.transformed(m) for s in self.sources],
            stats=self.stats,
            crease_corner_index=corners,
            crease_corner_normals=corner_normals,
            crease_edge_index=edges,
        )

    # ------------------------------------------------------------------ measures
    def _corners(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        v = self.vertices[self.faces]
        return v[:, 0], v[:, 1], v[:, 2]

    def face_areas(self) -> np.ndarray:
        """Triangle areas, shape (F,)."""
        a, b, c = self._corners()
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)

    def area(self) -> float:
        """Total surface area."""
        return float(self.face_areas().sum())

    def volume(self) -> float:
        """Signed enclosed volume (divergence theorem); positive for an outward-wound closed mesh.

        The vertices are centred on their mean first, which keeps the sum accurate for meshes far from
        the origin.
        """
        if not len(self.faces):
            return 0.0
        centre = self.vertices.mean(axis=0)
        v = self.vertices[self.faces] - centre
        return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0)

    def face_normals_at_vertices(self) -> np.ndarray:
        """Area-weighted vertex normals from the triangles, unit length; (0, 0, 1) for isolated vertices."""
        return _unit_or(area_weighted_normals(self.vertices, self.faces), np.array([0.0, 0.0, 1.0]))

    def crease_vertices(self) -> np.ndarray:
        """(V,) bool: vertices shared by faces of different sources (see :meth:`corner_normals`)."""
        if not len(self.faces) or self.face_source.min() == self.face_source.max():
            return np.zeros(len(self.vertices), bool)
        lo, hi, _ = vertex_sources(len(self.vertices), self.faces, self.face_source)
        return lo != hi

    def corner_normals(self) -> np.ndarray:
        """Return unit normals per triangle corner, shape (F, 3, 3): smooth within a surface, sharp across creases.

        A corner takes its vertex's normal, except at a *crease* vertex, one shared by faces of
        different sources (where two primitives of a CSG result meet, or a surface meets a cut face on
        the box): there each corner takes a normal of its own face's source, so neither surface is
        shaded with the other's normal: the exact gradient of that source there (oriented like those
        faces), or on cut faces and where the gradient vanishes the area-weighted normal of the faces
        around that vertex with that source. CSG results come with their crease corners computed
        (``crease_corner_index``); there a cut face keeps its own plane's normal, also on box edges.
        """
        out = self.normals[self.faces]
        index, normals = self.crease_corners()
        out.reshape(-1, 3)[index] = normals
        return out

    def crease_corners(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the corners whose normal differs from their vertex's (see :meth:`corner_normals`).

        Returns
        -------
        index : ndarray of int64, shape (C,)
            Flat corner indices ``3 * face + k``.
        normals : ndarray, shape (C, 3)
            Their unit normals.
        """
        if self.crease_corner_index is not None and self.crease_corner_normals is not None:
            return self.crease_corner_index, self.crease_corner_normals
        crease = self.crease_vertices()
        if not crease.any():
            return np.zeros(0, np.int64), np.zeros((0, 3))
        corner_v = self.faces.ravel()
        index = np.flatnonzero(crease[corner_v])
        v, src = corner_v[index], self.face_source[index // 3].astype(np.int64)
        tri = np.take(self.vertices, self.faces[index // 3], axis=0)
        fn = _cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        # one group per (vertex, source): its faces' summed area vectors orient that source's gradient there
        keys, first, group = np.unique(v * (int(np.max(src)) + 2) + (src + 1), return_index=True, return_inverse=True)
        group = group.ravel()
        acc = np.stack([np.bincount(group, weights=fn[:, k], minlength=len(keys)) for k in range(3)], axis=1)
        acc = _unit_or(acc, np.array([0.0, 0.0, 1.0]))
        return index, self._oriented_gradients(v[first], src[first], acc)[group]

    def _oriented_gradients(self, verts: np.ndarray, src: np.ndarray, fallback: np.ndarray) -> np.ndarray:
        """Return unit gradients of ``sources[src]`` at ``vertices[verts]``, turned to agree with ``fallback``.

        ``fallback`` is kept where the source is -1, has no gradient, or the gradient vanishes.
        """
        out = fallback.copy()
        for k in np.unique(src[src >= 0]).tolist():
            source: Any = self.sources[k] if k < len(self.sources) else None
            rows = np.flatnonzero(src == k)
            pts = np.take(self.vertices, verts[rows], axis=0)
            if hasattr(source, "world_value_gradient"):  # a Poly
                g = source.world_value_gradient(pts, value=False)[1]
            elif hasattr(source, "gradient"):  # a bare Polynomial
                g = source.gradient(pts).T
            else:
                continue
            length = np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
            good = length > 0
            g = g[:, good] / length[good]
            flip = np.einsum("ij,ji->i", fallback[rows[good]], g) < 0
            g[:, flip] *= -1
            out[rows[good]] = g.T
        return out

    def edges(self) -> np.ndarray:
        """Return unique undirected edges, shape (E, 2), smaller index first."""
        e = np.sort(self.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        return np.unique(e, axis=0)

    def euler(self) -> int:
        """Euler characteristic V - E + F of the vertices used by faces."""
        used = np.unique(self.faces)
        return int(len(used) - len(self.edges()) + len(self.faces))

    def component_labels(self) -> tuple[np.ndarray, int]:
        """Per-face label of the edge-connected part it belongs to, shape (F,), and the number of parts."""
        if not len(self.faces):
            return np.zeros(0, np.int64), 0
        nv, nf = len(self.vertices), len(self.faces)
        rows = np.repeat(np.arange(nf), 3)
        count, labels = connected_components(nf + nv, np.stack([rows, nf + self.faces.ravel()], axis=1))
        face_labels = labels[:nf]
        uniq, face_labels = np.unique(face_labels, return_inverse=True)
        return face_labels, len(uniq)

    def components(self) -> int:
        """Return the number of connected parts (through shared vertices)."""
        return self.component_labels()[1]

    def is_closed(self) -> bool:
        """Return True when every directed edge occurs once and its reverse once (closed and consistently oriented)."""
        if not len(self.faces):
            return True
        e = self.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        nv = np.int64(len(self.vertices))
        key = e[:, 0] * nv + e[:, 1]
        rkey = e[:, 1] * nv + e[:, 0]
        skey = np.sort(key)
        if np.any(skey[1:] == skey[:-1]):
            return False
        pos = np.searchsorted(skey, rkey)
        pos = np.minimum(pos, len(skey) - 1)
        return bool(np.all(skey[pos] == rkey))

    def degenerate_faces(self) -> np.ndarray:
        """Boolean mask of triangles with a repeated vertex index or zero area, shape (F,)."""
        f = self.faces
        repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
        return repeated | (self.face_areas() == 0)

    def genus(self) -> int | None:
        """Total genus (sum over parts) of a closed mesh, or None when the mesh is not closed.

        For closed orientable parts ``chi = 2 * parts - 2 * genus``.
        """
        if not self.is_closed():
            return None
        return (2 * self.components() - self.euler()) // 2

    # ------------------------------------------------------------------ manifold3d
    def to_manifold(self, *, source_offset: int = 0) -> Any:
        """Return this mesh as a :class:`manifold3d.Manifold` (float64 positions).

        Parameters
        ----------
        source_offset : int, keyword-only
            Added to ``face_source`` before storing it as manifold3d's ``face_id`` (as ``face_source + 1
            + source_offset`` for surface triangles, 0 for cut caps), so that meshes with different
            source lists can be combined and told apart afterwards.

        Returns
        -------
        manifold3d.Manifold
            Check ``status()``: an invalid mesh gives an empty manifold, not an exception.
        """
        import manifold3d

        face_id = np.where(self.face_source < 0, 0, self.face_source.astype(np.int64) + 1 + source_offset)
        mesh = manifold3d.Mesh64(
            vert_properties=np.ascontiguousarray(self.vertices, dtype=np.float64),
            tri_verts=np.ascontiguousarray(self.faces, dtype=np.uint64),
            face_id=np.ascontiguousarray(face_id, dtype=np.uint64),
        )
        return manifold3d.Manifold(mesh)

    @classmethod
    def from_manifold(
        cls,
        manifold: Any,
        *,
        sources: Sequence[Any] = (),
        stats: Mapping[str, Any] | None = None,
        normals: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    ) -> Mesh:
        """Return a mesh from a :class:`manifold3d.Manifold` in float64 (``to_mesh64``).

        Parameters
        ----------
        manifold : manifold3d.Manifold
        sources : sequence, keyword-only
            The primitives that ``face_id - 1`` indexes (``face_id`` 0 marks cut caps, see :meth:`to_manifold`).
        stats : dict, optional, keyword-only
        normals : callable, optional, keyword-only
            ``normals(vertices, face_source_per_vertex)``; the default uses area-weighted face normals.
        """
        m = manifold.to_mesh64()
        verts = np.asarray(m.vert_properties, dtype=np.float64)[:, :3]
        faces = np.asarray(m.tri_verts, dtype=np.int64).reshape(-1, 3)
        fid = np.asarray(m.face_id, dtype=np.int64).reshape(-1)
        if len(fid) != len(faces):
            fid = np.ones(len(faces), np.int64)
        out = cls(verts, faces, face_source=(fid - 1).astype(np.int32), sources=list(sources), stats=dict(stats or {}))
        if normals is not None:
            out.normals = normals(out.vertices, out.face_source)
        return out

    # ------------------------------------------------------------------ files
    def write(self, path: str | PathLike[str]) -> None:
        """Write the mesh to ``.ply``, ``.obj`` or ``.stl``.

        ``.ply`` is binary with float64 vertices, ``.obj`` text with the sharp crease corners of
        :meth:`corner_normals`, ``.stl`` binary.

        Parameters
        ----------
        path : str or os.PathLike
            The suffix picks the format; anything else raises PolyprimsError.
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix == ".ply":
            self._write_ply(path)
        elif suffix == ".obj":
            self._write_obj(path)
        elif suffix == ".stl":
            self._write_stl(path)
        else:
            raise PolyprimsError(f"{path}: unknown mesh format {suffix!r}; use .ply, .obj or .stl")

    def _write_ply(self, path: Path) -> None:
        header = (
            "ply\nformat binary_little_endian 1.0\ncomment polyprims\n"
            f"element vertex {len(self.vertices)}\nproperty double x\nproperty double y\nproperty double z\n"
            "property double nx\nproperty double ny\nproperty double nz\n"
            f"element face {len(self.faces)}\nproperty list uchar int vertex_indices\nend_header\n"
        )
        vdt = np.dtype([(c, "<f8") for c in ("x", "y", "z", "nx", "ny", "nz")])
        v = np.empty(len(self.vertices), vdt)
        for k, c in enumerate("xyz"):
            v[c] = self.vertices[:, k]
            v["n" + c] = self.normals[:, k]
        fdt = np.dtype([("n", "u1"), ("i", "<i4", (3,))])
        f = np.empty(len(self.faces), fdt)
        f["n"] = 3
        f["i"] = self.faces
        with open(path, "wb") as fh:
            fh.write(header.encode("ascii"))
            fh.write(v.tobytes())
            fh.write(f.tobytes())

    def _write_obj(self, path: Path) -> None:
        # vertex normals, then one more per crease corner (sharp creases, see corner_normals)
        crease, crease_normals = self.crease_corners()
        normal_index = self.faces.ravel().copy()
        normal_index[crease] = len(self.vertices) + np.arange(len(crease))
        with open(path, "w", encoding="ascii") as fh:
            fh.write("# polyprims\n")
            np.savetxt(fh, self.vertices, fmt="v %.17g %.17g %.17g")
            np.savetxt(fh, np.concatenate([self.normals, crease_normals]), fmt="vn %.17g %.17g %.17g")
            refs = np.stack([self.faces.ravel(), normal_index], axis=1).reshape(-1, 6) + 1
            np.savetxt(fh, refs, fmt="f %d//%d %d//%d %d//%d")

    def _write_stl(self, path: Path) -> None:
        a, b, c = self._corners()
        fn = _unit_or(np.cross(b - a, c - a), np.array([0.0, 0.0, 1.0]))
        dt = np.dtype([("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("attr", "<u2")])
        rec = np.zeros(len(self.faces), dt)
        rec["n"] = fn
        rec["v"] = self.vertices[self.faces]
        with open(path, "wb") as fh:
            fh.write(b"polyprims".ljust(80, b" "))
            fh.write(np.uint32(len(self.faces)).tobytes())
            fh.write(rec.tobytes())


def area_weighted_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per vertex, the sum of the cross products (twice the area vectors) of the faces around it.

    Parameters
    ----------
    vertices : ndarray, shape (V, 3)
    faces : ndarray of int, shape (F, 3)

    Returns
    -------
    ndarray, shape (V, 3)
        Not normalised; zero rows for vertices of no face (see :func:`_unit_or`).
    """
    tri = vertices[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    idx = faces.ravel()
    return np.stack(
        [np.bincount(idx, weights=np.repeat(fn[:, k], 3), minlength=len(vertices)) for k in range(3)], axis=1
    )


def vertex_owners(n_vertices: int, faces: np.ndarray, *, prefer: np.ndarray | None = None) -> np.ndarray:
    """One face per vertex (the last one listing it), shape (V,) int64; -1 for vertices of no face.

    ``prefer`` (F,) bool, optional: a vertex with any such face gets one of them.
    """
    faces = np.asarray(faces)
    corner = np.full(n_vertices, -3, dtype=np.int64)  # a corner 3 * face + k of each vertex, then its face
    if prefer is None or prefer.all() or not prefer.any():
        corner[faces.ravel()] = np.arange(faces.size)
    else:
        for part in (np.flatnonzero(~prefer), np.flatnonzero(prefer)):  # the preferred faces are written last
            corner[faces[part].ravel()] = (3 * part[:, None] + np.arange(3)).ravel()
    return corner // 3


def vertex_sources(
    n_vertices: int,
    faces: np.ndarray,
    face_source: np.ndarray,
    *,
    owner: np.ndarray | None = None,
    seams: bool = False,
    candidates: np.ndarray | None = None,
) -> tuple[np.ndarray, ...]:
    """Return the sources of the faces around each vertex, without a sort.

    Parameters
    ----------
    n_vertices : int
    faces : ndarray of int, shape (F, 3)
    face_source : ndarray of int, shape (F,)
    owner : ndarray of int, shape (V,), optional, keyword-only
        :func:`vertex_owners` of the faces, when the caller has it already.
    seams : bool, keyword-only
        Also return the corners whose face's source differs from their vertex owner's.
    candidates : ndarray of int, optional, keyword-only
        Indices of faces that include every face with such a corner (with ``owner``), when the caller knows
        them: the whole-mesh pass that finds those faces is skipped.

    Returns
    -------
    lo, hi : ndarray of int64, shape (V,)
        The smallest and largest of the (at most two counted) sources around each vertex; equal where
        all its faces have one source, -2 for unused vertices.
    third : ndarray of bool, shape (V,)
        Vertices with faces of a third source besides ``lo`` and ``hi``.
    seam : ndarray of int64, shape (C,), only with ``seams=True``
        Flat corner indices ``3 * face + k`` of those corners.
    """
    faces = np.asarray(faces)
    source = np.asarray(face_source)
    third = np.zeros(n_vertices, bool)
    if not len(faces):
        first = np.full(n_vertices, -2, dtype=np.int64)
        return (first, first.copy(), third) + ((np.zeros(0, np.int64),) if seams else ())
    owner = vertex_owners(n_vertices, faces) if owner is None else owner
    first = np.where(owner >= 0, source.take(owner), -2).astype(np.int64, copy=False)  # -1 wraps: masked
    # The owner's source, a second one from the corners that disagree with it, and whether any corner
    # disagrees with both.
    # column by column: NumPy's broadcasts over the short axis of an (F, 3) array are several times slower
    if candidates is None:
        mixed = np.flatnonzero(
            (first[faces[:, 0]] != source) | (first[faces[:, 1]] != source) | (first[faces[:, 2]] != source)
        )
    else:
        mixed = np.asarray(candidates, dtype=np.int64)
    rows, cols = np.nonzero(first[faces[mixed]] != source[mixed, None])
    other_v, other_s = faces[mixed[rows], cols], source[mixed[rows]]
    second = first.copy()
    second[other_v] = other_s
    third[other_v[other_s != second[other_v]]] = True
    out = np.minimum(first, second), np.maximum(first, second), third
    return out + (3 * mixed[rows] + cols,) if seams else out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of two (N, 3) arrays (column by column: np.cross is slow on short rows)."""
    return np.stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ],
        axis=1,
    )


def _unit_or(vectors: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length; rows of zero (or non-finite) length become ``fallback``."""
    norm = np.linalg.norm(vectors, axis=1)
    ok = np.isfinite(norm) & (norm > 0)
    out = np.empty_like(vectors, dtype=np.float64)
    out[ok] = vectors[ok] / norm[ok, None]
    out[~ok] = fallback
    return out
