"""Core meshes into Blender meshes: positions, triangles, exact custom normals, sharp creases, figures.

:func:`write_mesh` replaces an object's mesh data by a core ``Mesh`` (POV axes, converted through
:mod:`operators.axes`); :func:`store_mesh` does that and the bookkeeping that follows every remesh
(the figures shown by the panel, the hash of what was meshed, the session's count and log). This is
the only module that writes mesh data.
"""

import time

import numpy as np

from . import axes
from .properties import ACCURACY_SLOT
from .session import SESSION


def _set_attribute(me, name, values, *, key, data_type, domain):
    """Fast bulk write into a generic attribute (created when missing); False if Blender refuses."""
    attr = me.attributes.get(name)
    if attr is None:
        try:
            attr = me.attributes.new(name, data_type, domain)
        except (RuntimeError, TypeError):
            return False
    if attr.data_type != data_type or attr.domain != domain:
        return False
    attr.data.foreach_set(key, values)
    return True


def write_mesh(obj, m):
    """Replace ``obj``'s mesh data by the core mesh ``m`` (POV axes) with custom normals, smooth shading.

    Parameters
    ----------
    obj : bpy.types.Object, type 'MESH'
    m : polyprims Mesh
        vertices (V, 3), faces (F, 3), normals (V, 3), face_source (F,) in POV object axes.

    Notes
    -----
    Arrays go in through generic attributes (``position``, ``.corner_vert``), a memory copy, rather
    than ``MeshVertex.co`` collections. The normals are the core's gradient normals per corner
    (``Mesh.corner_normals``: sharp where two surfaces or a surface and a cut face meet; per vertex
    when the mesh has no such crease), written as Blender's free custom normals (a float vector
    ``custom_normal`` attribute, Blender 4.5+), or through ``normals_split_custom_set`` on older
    versions. Blender keeps positions and normals in float32.
    """
    me = obj.data
    verts = axes.pov_to_blender_points(m.vertices, np.float32)
    faces = axes.pov_to_blender_faces(m.faces, np.int32)
    # Per corner only where surfaces meet at creases (per vertex otherwise, which is cheaper): the vertex
    # normals gathered to the corners, then the crease corners patched; pov_to_blender_faces reverses
    # each triangle, so POV corner k of a face is Blender corner axes.CORNERS[k].
    normals = axes.pov_to_blender_points(m.normals, np.float32)
    crease, crease_normals = m.crease_corners()
    domain = "CORNER" if crease.size else "POINT"
    if crease.size:
        normals = np.take(normals, faces.ravel(), axis=0)  # several times faster than normals[...] here
        normals[crease - crease % 3 + np.take(axes.CORNERS, crease % 3)] = axes.pov_to_blender_points(crease_normals)
    n_v, n_f = len(verts), len(faces)
    me.clear_geometry()
    me.vertices.add(n_v)
    if not _set_attribute(me, "position", verts.ravel(), key="vector", data_type="FLOAT_VECTOR", domain="POINT"):
        me.vertices.foreach_set("co", verts.ravel())
    me.loops.add(3 * n_f)
    if not _set_attribute(me, ".corner_vert", faces.ravel(), key="value", data_type="INT", domain="CORNER"):
        me.loops.foreach_set("vertex_index", faces.ravel())
    me.polygons.add(n_f)
    # Face offsets are no raw array in RNA: each item is converted on its own, and from a list of ints that
    # is several times faster than from a NumPy array (whose items become NumPy scalars first).
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * n_f, 3).tolist())
    me.update(calc_edges=True)
    if n_f:
        me.shade_smooth()
        if not _set_attribute(
            me, "custom_normal", normals.ravel(), key="vector", data_type="FLOAT_VECTOR", domain=domain
        ):
            if domain == "CORNER":
                me.normals_split_custom_set(normals)
            else:
                me.normals_split_custom_set_from_vertices(normals)
        elif domain == "CORNER":
            _mark_creases_sharp(me, m.face_source, getattr(m, "crease_edge_index", None))
        _set_attribute(
            me,
            "polyprim_source",
            np.asarray(m.face_source, dtype=np.int32),
            key="value",
            data_type="INT",
            domain="FACE",
        )
    me.update()


def _mark_creases_sharp(me, face_source, half_edges=None):
    """Mark the edges between faces of different sources sharp (``sharp_edge``).

    Blender itself shades with the per-corner custom normals as they are, but Cycles merges the corners of
    a vertex that are not separated by a sharp edge into one normal; without this a surface would take the
    other surface's normal at the crease, which renders as a sawtooth along it. ``half_edges`` (POV
    half-edge ids, ``Mesh.crease_edge_index``) are used when the core found them; else every edge's two
    faces are compared.
    """
    corner_edge = np.empty(len(me.loops), dtype=np.int32)
    me.attributes[".corner_edge"].data.foreach_get("value", corner_edge)
    sharp = np.zeros(len(me.edges), dtype=bool)
    if half_edges is not None:
        half_edges = np.asarray(half_edges, dtype=np.int64)
        sharp[corner_edge[half_edges - half_edges % 3 + np.take(axes.EDGE_CORNERS, half_edges % 3)]] = True
    else:
        corner_source = np.repeat(np.asarray(face_source, dtype=np.int32), 3)
        edge_source = np.empty(len(me.edges), dtype=np.int32)
        edge_source[corner_edge] = corner_source  # one of the two faces' sources; the other differs at a crease
        sharp[corner_edge[corner_source != edge_source[corner_edge]]] = True
    _set_attribute(me, "sharp_edge", sharp, key="value", data_type="BOOLEAN", domain="EDGE")


def record_stats(pg, m, *, total_ms, core_ms):
    """Store the figures of the last meshing on the settings (shown by the panel)."""
    stats = dict(getattr(m, "stats", {}) or {})
    pg.stat_time_ms = float(total_ms)
    pg.stat_core_ms = float(core_ms)
    pg.stat_vertices = len(m.vertices)
    pg.stat_triangles = len(m.faces)
    err = stats.get("max_vertex_error")
    pg.stat_error = float(err) if err is not None else -1.0
    pg.stat_hidden = -1 if stats.get("hidden_crossings") is None else int(stats["hidden_crossings"])
    pg.stat_detached = -1 if stats.get("hidden_detached") is None else int(stats["hidden_detached"])
    pg.stat_resolution = int(stats.get("resolution", 0) or 0)
    pg.last_message = "; ".join(str(msg) for msg in stats.get("messages") or [])[:500]
    pg.stat_tolerance = _figure(stats.get("tolerance"))
    pg.stat_deviation = _figure(stats.get("max_deviation"))
    pg.stat_deviation_sampled = _figure(stats.get("max_deviation_sampled"))
    pg.stat_uncertified = int(stats.get("uncertified_triangles") or 0)
    unmet = [str(msg) for msg in stats.get("messages") or [] if msg.code in TOLERANCE_WARNINGS]
    pg.stat_warning = "; ".join(unmet)[:500]


#: Message codes that say a tolerance was not met (shown as the panel's warning line).
TOLERANCE_WARNINGS = ("tolerance-unmet", "tolerance-budget", "tolerance-open")


def _figure(value):
    """Return a figure as the settings store it: the float, or -1 for None (not measured, not certified)."""
    return -1.0 if value is None else float(value)


def record_preset(pg, accuracy, *, core_ms, triangles):
    """Remember what the accuracy preset ``accuracy`` took on this object ('' records nothing)."""
    slot = ACCURACY_SLOT.get(accuracy)
    if slot is not None:
        pg.preset_ms[slot] = float(core_ms)
        pg.preset_triangles[slot] = int(triangles)


def store_mesh(obj, m, digest, *, t0, core_ms, reason, accuracy=""):
    """Write ``m`` into ``obj`` and record the run: stats, the hash it was meshed for, counters, the log.

    Parameters
    ----------
    obj : bpy.types.Object
    m : polyprims Mesh
    digest : str
        :func:`operators.object_shapes.object_hash` of ``obj`` when its mesh job was made.
    t0 : float
        ``time.perf_counter()`` when the remesh started (for the total time).
    core_ms : float
        Time spent in ``polyprims.mesh``.
    reason : str
        Why it was meshed ('live', 'operator', 'import', ...), for the session log.
    accuracy : str, optional
        The accuracy preset the mesh was made for (``MeshJob.accuracy``): its time is recorded per preset.
    """
    write_mesh(obj, m)
    pg = obj.polyprim
    record_stats(pg, m, total_ms=1000 * (time.perf_counter() - t0), core_ms=core_ms)
    record_preset(pg, accuracy, core_ms=core_ms, triangles=len(m.faces))
    pg.mesh_hash = digest
    pg.remesh_count += 1
    SESSION.record(obj.name, reason)
