"""Remesh polyprim objects now: :func:`remesh_object` (synchronous) and the operator ``object.polyprim_remesh``.

Every part of the add-on that meshes on request (adding, booleans, import, the fix for hidden crossings)
calls :func:`remesh_object`; the operator meshes heavy objects in the background instead
(:mod:`operators.jobs`), with progress in the status bar, and Esc cancels.
"""

import time

import bpy

from .jobs import HEAVY_CELLS, WatchedJobs, start_job
from .mesh_writer import store_mesh
from .object_shapes import MeshingError, estimated_cells, mesh_job, object_hash


def remesh_object(obj, *, reason="operator"):
    """Mesh ``obj`` now (synchronously) and write the result; raises :class:`MeshingError` for users.

    Returns
    -------
    dict with ``core_ms`` and ``total_ms``.
    """
    t0 = time.perf_counter()
    if obj.type != "MESH":
        raise MeshingError(f"{obj.name}: a polyprim object must be a mesh object, not {obj.type.lower()}")
    digest = object_hash(obj)
    job = mesh_job(obj)
    t1 = time.perf_counter()
    try:
        m = job.run()
    except ValueError as exc:  # PolyprimsError is a ValueError
        raise MeshingError(f"{obj.name}: {exc}") from exc
    core_ms = 1000 * (time.perf_counter() - t1)
    store_mesh(obj, m, digest, t0=t0, core_ms=core_ms, reason=reason, accuracy=job.accuracy)
    return {"core_ms": core_ms, "total_ms": 1000 * (time.perf_counter() - t0)}


def _targets(context):
    objs = [o for o in (context.selected_objects or []) if o.polyprim.enabled]
    active = context.active_object
    if active is not None and active.polyprim.enabled and active not in objs:
        objs.insert(0, active)
    return objs


class OBJECT_OT_polyprim_remesh(WatchedJobs, bpy.types.Operator):
    """Remesh the selected polyprim objects now (heavy ones in the background: Esc cancels)."""

    bl_idname = "object.polyprim_remesh"
    bl_label = "Remesh Polyprim"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        """Tell whether a polyprim object is selected or active."""
        return bool(_targets(context))

    def execute(self, context):
        """Mesh the targets now, leaves before booleans; stop at the first error."""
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
        """Mesh heavy targets in the background with progress (Esc cancels); light ones, or headless, now."""
        objs = _targets(context)
        if not objs or sum(estimated_cells(o) for o in objs) <= HEAVY_CELLS or context.window is None:
            return self.execute(context)
        try:
            names = [start_job(o, "operator").name for o in objs]
        except MeshingError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self.watch(context, names, f"Meshing {', '.join(names)} … Esc to cancel")


CLASSES = (OBJECT_OT_polyprim_remesh,)
