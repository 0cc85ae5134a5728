"""Bounds in the viewport: a box-display Empty, parented to the polyprim, whose box is the bounds.

``object.polyprim_bounds_empty`` creates (or re-places) the Empty. Moving or scaling it in the
viewport changes ``bounds_min``/``bounds_max`` (the depsgraph handler calls :func:`sync_empties`
before it looks for objects to remesh); typing bounds moves the Empty. The box is axis-aligned
in the object's local axes: the Empty's rotation is ignored.
"""

import bpy
import numpy as np

EPS = 1e-6


def empty_box(empty):
    """``(lo, hi)`` of the Empty's box in its parent's local axes (the Empty's location and scale)."""
    loc = np.array(empty.location, float)
    half = np.abs(np.array(empty.scale, float)) * float(empty.empty_display_size)
    return loc - half, loc + half


def place_empty(obj):
    """Move and scale ``obj``'s bounds Empty to match its bounds (no-op when it already does)."""
    pg = obj.polyprim
    empty = pg.bounds_empty
    if empty is None:
        return
    lo, hi = np.array(pg.bounds_min, float), np.array(pg.bounds_max, float)
    cur_lo, cur_hi = empty_box(empty)
    if np.allclose(cur_lo, lo, atol=EPS) and np.allclose(cur_hi, hi, atol=EPS):
        return
    empty.empty_display_size = 1.0
    empty.location = tuple((lo + hi) / 2)
    empty.scale = tuple(np.maximum((hi - lo) / 2, 1e-9))


def sync_empties():
    """Copy every bounds Empty's box into its polyprim's bounds where they differ; returns the objects changed."""
    changed = []
    for obj in bpy.data.objects:
        pg = obj.polyprim
        if not pg.enabled or pg.bounds_empty is None or obj.library is not None:
            continue
        lo, hi = empty_box(pg.bounds_empty)
        if np.allclose(lo, pg.bounds_min, atol=EPS) and np.allclose(hi, pg.bounds_max, atol=EPS):
            continue
        pg.bounds_min, pg.bounds_max = tuple(lo), tuple(hi)
        changed.append(obj)
    return changed


class OBJECT_OT_polyprim_bounds_empty(bpy.types.Operator):
    """Add a box Empty that sets this polyprim's bounds when moved or scaled in the viewport."""

    bl_idname = "object.polyprim_bounds_empty"
    bl_label = "Bounds Box in Viewport"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        """Tell whether the active object is a polyprim primitive (booleans have no bounds of their own)."""
        obj = context.object
        return obj is not None and obj.polyprim.enabled and obj.polyprim.kind != "CSG"

    def execute(self, context):
        """Create the Empty (or find it again) and fit it to the bounds."""
        obj = context.object
        pg = obj.polyprim
        empty = pg.bounds_empty
        if empty is None or empty.name not in bpy.data.objects:
            empty = bpy.data.objects.new(f"{obj.name} Bounds", None)
            empty.empty_display_type = "CUBE"
            for coll in obj.users_collection:
                coll.objects.link(empty)
            empty.parent = obj
            empty.matrix_parent_inverse.identity()
            empty.hide_render = True
            pg.bounds_empty = empty
        place_empty(obj)
        return {"FINISHED"}


CLASSES = (OBJECT_OT_polyprim_bounds_empty,)
