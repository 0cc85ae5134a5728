"""Live updates: after every depsgraph update, remesh the polyprim objects whose mesh is out of date.

A ``depsgraph_update_post`` handler compares, for every live polyprim object that is visible, a hash
of everything its mesh depends on (:func:`operators.object_shapes.object_hash`: coefficients, bounds
and settings; for boolean results also the operands' hashes and their placement relative to the
result) with the hash of its last mesh, and remeshes only the objects whose hash changed; heavy ones
in the background (:mod:`operators.jobs`). Hidden objects are not meshed (a result's hidden operands
are part of the result's mesh, not meshes of their own) until they are shown: then their hash differs
from their last mesh's and they are meshed at once. The handler is ``persistent``, so it survives loading files and
memfile undo, which restore meshes and hashes together: nothing remeshes after an undo.
"""

import bpy
from bpy.app.handlers import persistent

from .bounds import sync_empties
from .jobs import HEAVY_CELLS, start_job
from .object_shapes import MeshingError, estimated_cells, object_hash
from .remesh import remesh_object
from .session import SESSION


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
        if not pg.live or obj.name in SESSION.jobs or not obj.visible_get():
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
    if SESSION.busy:
        return
    # Hidden operands may be missing from depsgraph.updates, so every polyprim is checked: hashing a
    # few coefficient vectors costs microseconds, and only objects whose hash changed remesh.
    with SESSION.paused():
        sync_empties()
        sync()


def register_handlers():
    """Install the live-update handler (once)."""
    if on_depsgraph_update not in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.append(on_depsgraph_update)


def unregister_handlers():
    """Remove the live-update handler."""
    while on_depsgraph_update in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(on_depsgraph_update)
