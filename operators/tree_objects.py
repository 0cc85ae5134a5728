"""Objects from import plan records: leaves, packed results, and expanding a packed result into its operands.

An imported CSG tree becomes one object, a boolean result whose operands stay *packed* in it (the plan
records of its tree, :func:`polyprims.importplan.pack`), so that a 500-leaf union is one object in the
outliner and one meshing, not 700 objects meshed one by one. ``object.polyprim_expand`` turns a packed
result's direct operands (or the whole tree) into objects on request: leaves, and packed results for
the CSG operands, parented to the result, hidden and not meshed until they are shown (then they are
meshed as part of their top result, from the same cached leaf meshes: see
:mod:`operators.object_shapes`). The expanded tree gives the same core shape, bit for bit, so the
result keeps its mesh.

:class:`Created` lists every data block made on the way, so that an import (or an expansion) that
fails removes them all again.
"""

from dataclasses import replace

import bpy
import mathutils
import numpy as np
from bpy.props import BoolProperty

from ..polyprims import importplan
from ..polyprims.importplan import LeafItem
from . import axes
from .add_menu import new_polyprim_object
from .object_shapes import CSG_OPS, MeshingError, object_hash, owner, packed_items, placement_seen, transform_bounds
from .properties import KIND_NUMBER
from .session import SESSION


class ImportFailure(Exception):
    """An import that failed after parsing; the message names the construct (and asks for a bug report)."""


def bug(exc):
    """Return the text of an unexpected exception, as a bug to report."""
    return f"{type(exc).__name__}: {exc}; please report this as a bug"


class Created:
    """The data blocks an import or an expansion made: objects, meshes, materials, collections."""

    def __init__(self):
        self.objects, self.meshes, self.materials, self.collections = [], [], [], []
        self.by_colour = {}

    def object(self, obj):
        """Record ``obj`` and its mesh; return ``obj``."""
        self.objects.append(obj)
        if obj.data is not None:
            self.meshes.append(obj.data)
        return obj

    def remove(self):
        """Remove everything recorded (what the user deleted meanwhile is skipped)."""
        for kind, blocks in (
            (bpy.data.objects, self.objects),
            (bpy.data.meshes, self.meshes),
            (bpy.data.materials, self.materials),
            (bpy.data.collections, self.collections),
        ):
            for block in reversed(blocks):
                try:
                    kind.remove(block)
                except ReferenceError:  # already gone
                    pass
            blocks.clear()


def material_for(pigment, created):
    """Return a simple material for a POV pigment ``(r, g, b, filter, transmit)`` (one per distinct colour)."""
    key = tuple(round(float(v), 6) for v in pigment)
    if key in created.by_colour:
        return created.by_colour[key]
    r, g, b, f, t = key
    alpha = max(0.0, 1.0 - max(f, t))
    mat = bpy.data.materials.new(f"POV rgb {r:g} {g:g} {b:g}")
    created.materials.append(mat)
    mat.diffuse_color = (r, g, b, alpha)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = (r, g, b, 1.0)
        bsdf.inputs["Alpha"].default_value = alpha
    created.by_colour[key] = mat
    return mat


def leaf_object(context, item, *, resolution, collections, created):
    """Create the leaf object of a :class:`~polyprims.importplan.LeafItem` (not placed, not meshed)."""
    obj = new_polyprim_object(
        context,
        item.name,
        kind=item.kind.upper(),
        coefficients=item.coefficients,
        order=item.order,
        bounds_pov=item.bounds,
        link=False,
        settings={"resolution": resolution, "inverse": item.inverse, "sturm": item.sturm},
    )
    created.object(obj)
    for collection in collections:
        collection.objects.link(obj)
    if item.pigment is not None:
        obj.data.materials.append(material_for(item.pigment, created))
    return obj


def packed_object(context, items, *, resolution, collections, created):
    """Create a boolean result holding the tree ``items`` packed (children before parents, the root last)."""
    root = items[-1]
    obj = created.object(bpy.data.objects.new(root.name, bpy.data.meshes.new(root.name)))
    for collection in collections:
        collection.objects.link(obj)
    pg = obj.polyprim
    pg.enabled = True
    pg["kind"] = KIND_NUMBER["CSG"]  # written raw: a boolean keeps no coefficients
    pg.operation = CSG_OPS[root.op]
    pg.resolution = resolution
    pg.packed = importplan.pack(items)
    pigment = root.pigment or next((i.pigment for i in items if i.pigment is not None), None)
    if pigment is not None:
        obj.data.materials.append(material_for(pigment, created))
    return obj


def stored_bounds(bounds):
    """Return POV bounds as a leaf object stores them (float32, in Blender axes), so packed and expanded agree."""
    lo, hi = axes.pov_to_blender_bounds(*bounds)
    lo, hi = (np.asarray(v, dtype=np.float32).astype(np.float64) for v in (lo, hi))
    return axes.blender_to_pov_bounds(lo, hi)


def top_objects(context, plan, *, resolution, collection, created, expand_limit):
    """Create the objects of a plan's top-level items (not meshed); return them in file order.

    A leaf becomes a leaf object placed by its transform; a CSG tree a packed result, placed at its
    box's centre, expanded into objects at once when it has at most ``expand_limit`` leaves. An unexpected
    error becomes an :class:`ImportFailure` naming the item.
    """
    tops = []
    for index in plan.top:
        item = plan.items[index]
        try:
            tops.append(_top_object(context, plan, index, resolution, collection, created, expand_limit))
        except MeshingError:
            raise
        except Exception as exc:
            raise ImportFailure(f"internal error while creating {item.label or item.name}: {bug(exc)}") from exc
    return tops


def _top_object(context, plan, index, resolution, collection, created, expand_limit):
    item = plan.items[index]
    if isinstance(item, LeafItem):
        obj = leaf_object(context, item, resolution=resolution, collections=[collection], created=created)
        obj.matrix_world = mathutils.Matrix(axes.pov_to_blender_matrix(item.transform).tolist())
        return obj
    tree = importplan.subtree(plan.items, index)
    centre = _centre(tree)
    frame, shift = np.eye(4), np.eye(4)
    frame[:3, 3], shift[:3, 3] = centre, -centre
    tree = [
        replace(i, transform=shift @ i.transform, bounds=stored_bounds(i.bounds)) if isinstance(i, LeafItem) else i
        for i in tree
    ]
    obj = packed_object(context, tree, resolution=resolution, collections=[collection], created=created)
    obj.matrix_world = mathutils.Matrix(axes.pov_to_blender_matrix(frame).tolist())
    if sum(isinstance(i, LeafItem) for i in tree) <= expand_limit:
        expand(context, obj, created=created, all_levels=True)
    return obj


def _centre(items):
    """Return the centre of a tree's leaf boxes (POV world), rounded to float32 so that it places exactly."""
    boxes = np.array([transform_bounds(i.bounds, i.transform) for i in items if isinstance(i, LeafItem)])
    centre = 0.5 * (boxes[:, 0].min(axis=0) + boxes[:, 1].max(axis=0))
    return centre.astype(np.float32).astype(np.float64)


def expand(context, result, *, created, all_levels=False):
    """Turn the packed operands of ``result`` into objects (hidden, not meshed); return them.

    Leaves become leaf objects, CSG operands packed results (expanded in turn with ``all_levels``). Each is
    parented to ``result`` with its exact placement (:func:`operators.object_shapes.relative_matrix`):
    a leaf through its parent inverse (any affine matrix, shears included), a CSG operand in the result's
    own frame. The result keeps its mesh: the expanded tree is the same shape.
    """
    pg = result.polyprim
    items = packed_items(pg)
    chain = [result]
    while (up := owner(chain[-1])) is not None:
        chain.append(up)
    current = [o for o in chain if o.polyprim.mesh_hash == object_hash(o)]
    collections = list(result.users_collection)
    operands = []
    for child in items[-1].children:
        tree = importplan.subtree(items, child)
        if isinstance(tree[-1], LeafItem):
            obj = leaf_object(context, tree[-1], resolution=pg.resolution, collections=collections, created=created)
            placement = tree[-1].transform
        else:
            obj = packed_object(context, tree, resolution=pg.resolution, collections=collections, created=created)
            placement = np.eye(4)
        obj.parent = result
        obj.matrix_parent_inverse = mathutils.Matrix(axes.pov_to_blender_matrix(placement).tolist())
        obj.polyprim["exact_placement"] = [float(v) for v in np.asarray(placement, dtype=np.float64).ravel()]
        obj.polyprim["exact_seen"] = placement_seen(obj)
        obj.hide_render = True
        try:
            obj.hide_set(True)
        except RuntimeError:  # not in the view layer
            obj.hide_viewport = True
        operands.append(obj)
    pg.packed = ""
    for obj in operands:
        pg.operands.add().object = obj
    if all_levels:
        for obj in operands:
            if obj.polyprim.packed:
                expand(context, obj, created=created, all_levels=True)
    for obj in current:  # the same shapes: the meshes of the result and of the results using it stay valid
        obj.polyprim.mesh_hash = object_hash(obj)
    return operands


class OBJECT_OT_polyprim_expand(bpy.types.Operator):
    """Expand the operands packed in the active boolean result into objects (hidden until shown)."""

    bl_idname = "object.polyprim_expand"
    bl_label = "Expand Operands"
    bl_options = {"REGISTER", "UNDO"}

    all_levels: BoolProperty(
        name="All Levels", default=False, description="Expand the whole tree, not only the direct operands"
    )

    @classmethod
    def poll(cls, context):
        """Tell whether the active object is a result with packed operands."""
        obj = context.object
        return obj is not None and obj.polyprim.enabled and bool(obj.polyprim.packed)

    def execute(self, context):
        """Create the operand objects, or nothing when that fails."""
        created = Created()
        result = context.object
        text = result.polyprim.packed
        try:
            with SESSION.paused():
                operands = expand(context, result, created=created, all_levels=self.all_levels)
        except Exception as exc:  # never a traceback for users; nothing half-made
            created.remove()
            result.polyprim.operands.clear()
            result.polyprim.packed = text
            self.report({"ERROR"}, f"{result.name}: expanding the operands failed: {exc}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"{len(operands)} operand{'s' if len(operands) != 1 else ''} (hidden until shown)")
        return {"FINISHED"}


CLASSES = (OBJECT_OT_polyprim_expand,)
