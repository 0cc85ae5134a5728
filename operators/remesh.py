"""Turn ``Object.polyprim`` into a Blender mesh: core shapes, meshing, mesh writing, live updates.

The only numerical work is done by ``polyprims.mesh``; this module builds the core shape of an
object (leaf or boolean result), converts axes through :mod:`operators.axes`, writes vertices,
triangles, exact custom normals (the core's gradient normals) and smooth shading into the object's
mesh, and records the figures of the run on the object.

Live updates: a ``depsgraph_update_post`` handler compares, for every live polyprim object, a
hash of everything its mesh depends on (coefficients, bounds and settings; for boolean results
also the operands' hashes and their placement relative to the result) with the hash of its last
mesh, and remeshes only the objects whose hash changed. Heavy objects are meshed in a worker
thread polled by a timer (``object.polyprim_remesh`` shows progress and Esc cancels).
"""

import functools
import hashlib
import threading
import time

import bpy
import numpy as np
from bpy.app.handlers import persistent

from .. import polyprims as core
from ..polyprims import transforms as core_transforms
from ..polyprims.meshdata import Mesh
from . import axes
from .bounds import sync_empties

#: Estimated grid cells above which meshing runs in the background (about 0.5 s of core time).
HEAVY_CELLS = 160**3

#: (object name, reason) of every remesh in this session, for tests and the benchmark.
REMESH_LOG = []


class MeshingError(Exception):
    """A user-facing failure while building or meshing an object (message is shown as it is)."""


# ---------------------------------------------------------------------------------------------- shapes
def pov_values(pg):
    """The ``values`` argument of ``polyprims.Poly.from_pov`` for the object's kind (exact copies)."""
    c = pg.coefficients
    if pg.kind == "PLANE":
        return [c[0], c[1], c[2], -c[3]]
    if pg.kind == "QUADRIC":
        abc, def_, ghi, j = pg.polynomial().to_quadric()
        return [*abc, *def_, *ghi, j]
    return c


def leaf_shape(obj):
    """The core ``Poly`` of a leaf object, in its own POV object axes (no transform)."""
    pg = obj.polyprim
    kind = pg.kind.lower()
    try:
        shape = core.Poly.from_pov(kind, pov_values(pg), order=pg.order if kind == "poly" else None)
    except ValueError as exc:
        raise MeshingError(f"{obj.name}: {exc}") from exc
    shape.inverse = bool(pg.inverse)
    shape.sturm = bool(pg.sturm)
    shape.name = obj.name
    return shape


def local_bounds_pov(obj):
    """The object's bounds box in POV object axes, ``((x0, y0, z0), (x1, y1, z1))``."""
    pg = obj.polyprim
    lo, hi = np.array(pg.bounds_min, float), np.array(pg.bounds_max, float)
    if np.any(hi <= lo):
        raise MeshingError(
            f"{obj.name}: bounds max must exceed bounds min on every axis "
            f"(min {tuple(np.round(lo, 4))}, max {tuple(np.round(hi, 4))})"
        )
    return axes.blender_to_pov_bounds(lo, hi)


@functools.lru_cache(maxsize=256)
def box_shape(bounds):
    """The box ``bounds`` (POV axes, a pair of 3-tuples) as a shape with finite bounds: six planes knowing
    their box.

    Used as ``bounded_by`` of operand leaves, which in the core limits the box a leaf is meshed in. Cached
    (the core never changes a shape it is given, and transforming one copies it): every remesh of a boolean
    asks for the boxes of all its operands again.
    """
    (x0, y0, z0), (x1, y1, z1) = bounds
    planes = [
        core.Poly.from_pov("plane", v)
        for v in ((-1, 0, 0, -x0), (1, 0, 0, x1), (0, -1, 0, -y0), (0, 1, 0, y1), (0, 0, -1, -z0), (0, 0, 1, z1))
    ]
    return core.CSG("intersection", planes, local_bounds=bounds)


def relative_matrix(obj, frame):
    """POV 4x4 matrix taking ``obj``'s local POV axes to ``frame``'s local POV axes."""
    rel = np.array(frame.matrix_world.inverted() @ obj.matrix_world, dtype=np.float64)
    return axes.blender_to_pov_matrix(rel)


OPS = {"UNION": "union", "INTERSECT": "intersection", "DIFFERENCE": "difference", "MERGE": "merge"}


def operand_objects(obj):
    """The operand objects of a boolean result that still exist, in order."""
    return [item.object for item in obj.polyprim.operands if item.object is not None]


def solid_shape(obj, frame, *, _depth=0):
    """The solid an object shows, as a core shape in ``frame``'s local POV axes.

    A leaf shows ``{f < 0}`` cut to its bounds box: it becomes the ``Poly`` with that box as
    ``bounded_by``, which makes the core mesh it as a solid closed within the box (the core grows
    each operand's box by a quarter grid step per operand visited before it, so that box faces of
    different operands never coincide: cut faces may sit up to that far out). An inverse leaf is
    intersected with its box instead (see the comment in the code). A boolean result
    becomes the CSG of its operands' solids.

    Returns
    -------
    (shape, bounds) : the core shape and its finite box in ``frame``'s POV axes.
    """
    if _depth > 32:
        raise MeshingError(f"{obj.name}: booleans nested more than 32 deep (a cycle?)")
    pg = obj.polyprim
    matrix = relative_matrix(obj, frame)
    if pg.kind == "CSG":
        shape, bounds = boolean_shape(obj, _depth=_depth + 1)
    else:
        bounds = local_bounds_pov(obj)
        shape = leaf_shape(obj)
        if pg.inverse:
            # The core complements an inverse leaf within its node's box, not within bounded_by, so an
            # inverse operand is cut to its box by a real intersection (exact, but six plane leaves more).
            shape = core.CSG("intersection", [shape, box_shape(bounds)])
        else:
            shape.bounded_by = box_shape(bounds)
    shape.name = obj.name
    if not np.array_equal(matrix, np.eye(4)):
        shape = shape.transformed(matrix)
        bounds = transform_bounds(bounds, matrix)
    return shape, bounds


def boolean_shape(obj, *, _depth=0):
    """``(CSG of the operands' solids, its box)`` of a boolean result, in its own POV axes."""
    parts = [solid_shape(o, obj, _depth=_depth) for o in operand_objects(obj)]
    if not parts:
        raise MeshingError(f"{obj.name}: a boolean result needs at least one operand")
    shape = core.CSG(OPS[obj.polyprim.operation], [p for p, _ in parts])
    bounds = combine_bounds(obj.polyprim.operation, [b for _, b in parts])
    if bounds is None:
        raise MeshingError(
            f"{obj.name}: the operands' bounds do not overlap, so the {OPS[obj.polyprim.operation]} "
            "is empty; move the operands or enlarge their bounds"
        )
    return shape, bounds


def transform_bounds(bounds, matrix):
    """Axis-aligned box around the 8 corners of ``bounds`` mapped by the 4x4 ``matrix``, as two tuples."""
    lo, hi = core_transforms.transform_bounds(bounds, np.asarray(matrix, dtype=np.float64))
    return tuple(lo), tuple(hi)


def combine_bounds(operation, boxes):
    """The box that holds the result of ``operation`` on solids inside ``boxes``."""
    lo = np.array([b[0] for b in boxes], float)
    hi = np.array([b[1] for b in boxes], float)
    if operation == "INTERSECT":
        box = lo.max(axis=0), hi.min(axis=0)
    elif operation == "DIFFERENCE":
        box = lo[0], hi[0]
    else:
        box = lo.min(axis=0), hi.max(axis=0)
    if np.any(box[1] <= box[0]):
        return None
    return tuple(box[0]), tuple(box[1])


def mesh_job(obj):
    """Everything ``polyprims.mesh`` needs for this object: ``(shape, bounds, resolution, options)``.

    For a leaf the shape is its bare ``Poly`` meshed in its bounds (the mesher closes the solid at
    the box); for a boolean result the shape is the CSG of its operands' solids (see :func:`solid_shape`).
    """
    pg = obj.polyprim
    if pg.kind == "CSG":
        shape, bounds = boolean_shape(obj)
        resolution = int(pg.resolution)  # one grid step for the whole tree (set from the operands at creation)
        if bounds is None:
            return shape, None, resolution, {}
        # Pad so that no operand's box face lies exactly on the meshing box.
        pad = 1e-3 * float(np.max(np.subtract(bounds[1], bounds[0])))
        bounds = (tuple(np.subtract(bounds[0], pad)), tuple(np.add(bounds[1], pad)))
        return shape, bounds, resolution, {}
    return leaf_shape(obj), local_bounds_pov(obj), int(pg.resolution), mesh_options(pg)


def mesh_options(pg):
    """Mesher options for ``polyprims.mesh`` from the settings."""
    return {"solver": "sturm" if pg.sturm else "auto", "refine": "off" if pg.refine == "OFF" else "auto"}


def run_core(shape, bounds, resolution, options):
    """Call ``polyprims.mesh`` (the only place the add-on meshes)."""
    return core.mesh(shape, bounds=bounds, resolution=resolution, **options)


# ---------------------------------------------------------------------------------------------- hashes
def object_hash(obj, *, _depth=0):
    """Hex digest of everything the mesh of ``obj`` depends on (for a leaf: not its own transform)."""
    pg = obj.polyprim
    if pg.kind != "CSG":
        return pg.settings_key()
    h = hashlib.sha1(f"CSG|{pg.operation}|{pg.resolution}".encode())
    if _depth > 32:
        return h.hexdigest()
    for o in operand_objects(obj):
        h.update(o.name.encode())
        h.update(object_hash(o, _depth=_depth + 1).encode())
        h.update(np.array(obj.matrix_world.inverted() @ o.matrix_world, dtype=np.float64).tobytes())
    return h.hexdigest()


# ---------------------------------------------------------------------------------------------- writing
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


def remesh_object(obj, *, reason="operator"):
    """Mesh ``obj`` now (synchronously) and write the result; raises :class:`MeshingError` for users.

    Returns
    -------
    dict with ``core_ms`` and ``total_ms``.
    """
    t0 = time.perf_counter()
    pg = obj.polyprim
    if obj.type != "MESH":
        raise MeshingError(f"{obj.name}: a polyprim object must be a mesh object, not {obj.type.lower()}")
    digest = object_hash(obj)
    shape, bounds, resolution, options = mesh_job(obj)
    if bounds is None and pg.kind == "CSG":
        m = Mesh.empty()
        core_ms = 0.0
    else:
        t1 = time.perf_counter()
        try:
            m = run_core(shape, bounds, resolution, options)
        except ValueError as exc:  # PolyprimsError is a ValueError
            raise MeshingError(f"{obj.name}: {exc}") from exc
        core_ms = 1000 * (time.perf_counter() - t1)
    write_mesh(obj, m)
    finish(obj, m, digest, t0=t0, core_ms=core_ms, reason=reason)
    return {"core_ms": core_ms, "total_ms": 1000 * (time.perf_counter() - t0)}


def finish(obj, m, digest, *, t0, core_ms, reason):
    """Bookkeeping after a mesh was written: stats, hash, counters."""
    pg = obj.polyprim
    record_stats(pg, m, total_ms=1000 * (time.perf_counter() - t0), core_ms=core_ms)
    pg.mesh_hash = digest
    pg.remesh_count += 1
    REMESH_LOG.append((obj.name, reason))


def estimated_cells(obj):
    """Rough cost of meshing ``obj``: grid cells times the number of leaves."""
    pg = obj.polyprim
    if pg.kind == "CSG":
        ops = operand_objects(obj)
        return sum(estimated_cells(o) for o in ops) if ops else 0
    lo, hi = np.array(pg.bounds_min, float), np.array(pg.bounds_max, float)
    ext = np.maximum(hi - lo, 1e-12)
    cells = np.maximum(np.round(ext / ext.max() * pg.resolution), 1)
    return float(np.prod(cells))


# ---------------------------------------------------------------------------------------------- background jobs
class Job:
    """A meshing run in a worker thread; the main thread writes its result if still wanted."""

    def __init__(self, obj, reason):
        self.name = obj.name
        self.reason = reason
        self.digest = object_hash(obj)
        self.args = mesh_job(obj)
        self.t0 = time.perf_counter()
        self.expected_s = max(estimated_cells(obj) / 4e6, 0.05)
        self.result = None
        self.error = None
        self.core_ms = 0.0
        self.cancelled = False
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        t1 = time.perf_counter()
        try:
            shape, bounds, resolution, options = self.args
            self.result = run_core(shape, bounds, resolution, options)
        except Exception as exc:  # reported to the user by the main thread
            self.error = exc
        self.core_ms = 1000 * (time.perf_counter() - t1)
        self.done.set()

    def progress(self):
        """Fraction 0..0.99 from elapsed versus expected time (the core reports no progress itself)."""
        return min((time.perf_counter() - self.t0) / self.expected_s, 0.99)

    def apply(self):
        """Write the result into the object when it is still current; returns a message or None."""
        obj = bpy.data.objects.get(self.name)
        if self.cancelled or obj is None:
            return None
        if self.error is not None:
            return f"{self.name}: {self.error}"
        if object_hash(obj) != self.digest:
            return None  # the object changed meanwhile; a newer job takes over
        write_mesh(obj, self.result)
        finish(obj, self.result, self.digest, t0=self.t0, core_ms=self.core_ms, reason=self.reason)
        return None


JOBS = {}
#: object name -> error message of its last background job that failed (read by the modal operator).
JOB_ERRORS = {}


def start_job(obj, reason="background"):
    """Start (or restart) meshing ``obj`` in the background; the timer writes the result."""
    old = JOBS.get(obj.name)
    if old is not None:
        old.cancelled = True
    job = Job(obj, reason)
    JOBS[obj.name] = job
    JOB_ERRORS.pop(obj.name, None)
    if not bpy.app.timers.is_registered(_poll_jobs):
        bpy.app.timers.register(_poll_jobs, first_interval=0.05)
    return job


def cancel_job(name):
    """Cancel the background meshing of object ``name`` (its result will be discarded)."""
    job = JOBS.pop(name, None)
    if job is not None:
        job.cancelled = True
    return job is not None


def _poll_jobs():
    for name, job in list(JOBS.items()):
        if job.done.is_set():
            JOBS.pop(name, None)
            try:
                msg = job.apply()
            except Exception as exc:  # never let a traceback escape a timer
                msg = f"{name}: writing the mesh failed: {exc}"
            if msg:
                JOB_ERRORS[name] = msg
                obj = bpy.data.objects.get(name)
                if obj is not None and obj.library is None:
                    obj.polyprim.last_message = msg
    return 0.1 if JOBS else None


def wait_jobs(timeout=60.0):
    """Block until all background jobs finished and were applied (for scripts and tests)."""
    end = time.perf_counter() + timeout
    for job in list(JOBS.values()):
        job.done.wait(max(end - time.perf_counter(), 0))
    _poll_jobs()


# ---------------------------------------------------------------------------------------------- live updates
_BUSY = [False]


class paused:
    """Context manager: the live handler does nothing inside (operators that mesh explicitly use it)."""

    def __enter__(self):
        self._was = _BUSY[0]
        _BUSY[0] = True
        return self

    def __exit__(self, *exc):
        _BUSY[0] = self._was
        return False


def polyprim_objects():
    """All local objects carrying an enabled polyprim, leaves first, then boolean results.

    Objects linked from a library are left out: their meshes come with the library and cannot be written.
    """
    objs = [o for o in bpy.data.objects if o.polyprim.enabled and o.library is None]
    return sorted(objs, key=lambda o: o.polyprim.kind == "CSG")


def sync(*, reason="live", background=True):
    """Remesh every live polyprim object whose hash differs from its last mesh's; returns their names."""
    done = []
    for obj in polyprim_objects():
        pg = obj.polyprim
        if not pg.live or obj.name in JOBS:
            continue
        try:
            digest = object_hash(obj)
            if digest == pg.mesh_hash:
                continue
            if background and estimated_cells(obj) > HEAVY_CELLS and not bpy.app.background:
                start_job(obj, reason)
            else:
                remesh_object(obj, reason=reason)
            done.append(obj.name)
        except MeshingError as exc:
            pg.last_message = str(exc)
            pg.mesh_hash = object_hash(obj)  # do not retry until something changes
        except Exception as exc:  # never let a traceback escape a handler
            pg.last_message = f"{obj.name}: meshing failed: {exc}"
            pg.mesh_hash = object_hash(obj)
    return done


@persistent
def on_depsgraph_update(scene, depsgraph):
    """``depsgraph_update_post`` handler: remesh what changed (see :func:`sync`)."""
    if _BUSY[0]:
        return
    # Hidden operands may be missing from depsgraph.updates, so every polyprim is checked: hashing a
    # few coefficient vectors costs microseconds, and only objects whose hash changed remesh.
    _BUSY[0] = True
    try:
        sync_empties()
        sync()
    finally:
        _BUSY[0] = False


def register_handlers():
    """Install the live-update handler (once)."""
    if on_depsgraph_update not in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.append(on_depsgraph_update)


def unregister_handlers():
    """Remove the live-update handler and cancel background jobs."""
    while on_depsgraph_update in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(on_depsgraph_update)
    for name in list(JOBS):
        cancel_job(name)
    if bpy.app.timers.is_registered(_poll_jobs):
        bpy.app.timers.unregister(_poll_jobs)


# ---------------------------------------------------------------------------------------------- operator
def _targets(context):
    objs = [o for o in (context.selected_objects or []) if o.polyprim.enabled]
    active = context.active_object
    if active is not None and active.polyprim.enabled and active not in objs:
        objs.insert(0, active)
    return objs


class OBJECT_OT_polyprim_remesh(bpy.types.Operator):
    """Remesh the selected polyprim objects now (heavy ones in the background: Esc cancels)"""

    bl_idname = "object.polyprim_remesh"
    bl_label = "Remesh Polyprim"
    bl_options = {"REGISTER", "UNDO"}

    _timer = None
    _names = ()

    @classmethod
    def poll(cls, context):
        return bool(_targets(context))

    def execute(self, context):
        objs = _targets(context)
        if not objs:
            self.report({"ERROR"}, "select a polyprim object to remesh")
            return {"CANCELLED"}
        for obj in sorted(objs, key=lambda o: o.polyprim.kind == "CSG"):
            try:
                remesh_object(obj, reason="operator")
            except MeshingError as exc:
                self.report({"ERROR"}, str(exc))
                return {"CANCELLED"}
            except Exception as exc:  # never a traceback for users
                self.report({"ERROR"}, f"{obj.name}: meshing failed: {exc}")
                return {"CANCELLED"}
        return {"FINISHED"}

    def invoke(self, context, event):
        objs = _targets(context)
        if not objs or sum(estimated_cells(o) for o in objs) <= HEAVY_CELLS or context.window is None:
            return self.execute(context)
        try:
            self._names = tuple(start_job(o, "operator").name for o in objs)
        except MeshingError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.progress_begin(0, 100)
        context.workspace.status_text_set(f"Meshing {', '.join(self._names)} … Esc to cancel")
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _end(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        if event.type == "ESC":
            for name in self._names:
                cancel_job(name)
            self._end(context)
            self.report({"WARNING"}, "meshing cancelled; the previous mesh is kept")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        jobs = [JOBS[n] for n in self._names if n in JOBS]
        if jobs:
            context.window_manager.progress_update(int(100 * min(j.progress() for j in jobs)))
            return {"RUNNING_MODAL"}
        self._end(context)
        errors = [JOB_ERRORS.pop(n) for n in self._names if n in JOB_ERRORS]
        if errors:
            self.report({"ERROR"}, "; ".join(errors))
            return {"CANCELLED"}
        return {"FINISHED"}


CLASSES = (OBJECT_OT_polyprim_remesh,)
