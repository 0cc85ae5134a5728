"""Live boolean results of polyprim objects (``object.polyprim_boolean``) and applying them to plain meshes.

A result is a mesh object whose ``polyprim.kind`` is ``'CSG'``, with an operation and a list of
operand objects (leaves or other results). Its mesh is the core's CSG of the operands' solids
(each leaf cut to its own bounds box), placed relative to the result, so moving the result moves
nothing, and moving, editing or re-bounding an operand changes the result's hash and remeshes it
(and only it, and results that use it). Operands are parented to the result (keeping their place)
and hidden; they stay editable from the outliner.
"""

import bpy
from bpy.props import EnumProperty

from ..polyprims.limits import MAX_NESTING
from .object_shapes import MeshingError, object_hash, operand_objects
from .properties import KIND_NUMBER, OPERATION_ITEMS
from .remesh import remesh_object
from .session import SESSION

LABELS = {"UNION": "Union", "INTERSECT": "Intersection", "DIFFERENCE": "Difference", "MERGE": "Merge"}


def uses(result, obj, *, _depth=0):
    """Tell whether ``obj`` is an operand of ``result``, directly or through nested results."""
    if _depth > MAX_NESTING:
        return False
    for op in operand_objects(result):
        if op == obj or (op.polyprim.kind == "CSG" and uses(op, obj, _depth=_depth + 1)):
            return True
    return False


def make_result(context, operation, operands, *, name=None, hide=True, link_to=None):
    """Create a boolean result object of ``operands`` (first one first for a difference); not yet meshed."""
    mesh = bpy.data.meshes.new(name or LABELS[operation])
    result = bpy.data.objects.new(name or LABELS[operation], mesh)
    (link_to or context.collection).objects.link(result)
    result.matrix_world = operands[0].matrix_world.copy() if operands[0].parent is None else result.matrix_world
    result.scale = (1.0, 1.0, 1.0)
    result.rotation_euler = (0.0, 0.0, 0.0)
    context.view_layer.update()
    pg = result.polyprim
    pg.enabled = True
    pg["kind"] = KIND_NUMBER["CSG"]  # written raw: a boolean keeps no coefficients
    pg.operation = operation
    pg.resolution = max(o.polyprim.resolution for o in operands)
    for obj in operands:
        item = pg.operands.add()
        item.object = obj
        if obj.parent is None:
            world = obj.matrix_world.copy()
            obj.parent = result
            obj.matrix_parent_inverse = result.matrix_world.inverted()
            obj.matrix_world = world
        obj.hide_render = True
        if hide:
            try:
                obj.hide_set(True)
            except RuntimeError:  # not in the view layer
                obj.hide_viewport = True
    mat = next((o.active_material for o in operands if o.active_material is not None), None)
    if mat is not None:
        result.data.materials.append(mat)
    return result


def discard_result(result):
    """Undo :func:`make_result`: operands back in place, visible, unparented; the result removed."""
    for item in result.polyprim.operands:
        obj = item.object
        if obj is None:
            continue
        if obj.parent == result:
            world = obj.matrix_world.copy()
            obj.parent = None
            obj.matrix_world = world
        obj.hide_render = False
        obj.hide_viewport = False
        try:
            obj.hide_set(False)
        except RuntimeError:
            pass
    mesh = result.data
    bpy.data.objects.remove(result)
    if mesh is not None and mesh.users == 0:
        bpy.data.meshes.remove(mesh)


class OBJECT_OT_polyprim_boolean(bpy.types.Operator):
    """Combine the selected polyprim objects into a live boolean result (the active one first)."""

    bl_idname = "object.polyprim_boolean"
    bl_label = "Polyprim Boolean"
    bl_options = {"REGISTER", "UNDO"}

    operation: EnumProperty(name="Operation", items=OPERATION_ITEMS, default="UNION")

    def execute(self, context):
        """Make the result of the selection (refusing cycles), mesh it, or leave everything as it was."""
        selected = [o for o in context.selected_objects if o.polyprim.enabled]
        active = context.active_object
        if active is not None and active.polyprim.enabled:
            selected = [active] + [o for o in selected if o != active]
        if len(selected) < 2:
            self.report({"ERROR"}, "select at least two polyprim objects (the active one first for a difference)")
            return {"CANCELLED"}
        for a in selected:
            for b in selected:
                if a is not b and a.polyprim.kind == "CSG" and uses(a, b):
                    self.report({"ERROR"}, f"{b.name} is already inside {a.name}")
                    return {"CANCELLED"}
        result = None
        try:
            with SESSION.paused():
                result = make_result(context, self.operation, selected)
                remesh_object(result, reason="boolean")
        except Exception as exc:  # MeshingError, or anything else: never a traceback for users
            if result is not None:
                discard_result(result)
            self.report({"ERROR"}, str(exc) if isinstance(exc, MeshingError) else f"boolean failed: {exc}")
            return {"CANCELLED"}
        for obj in context.selected_objects:
            obj.select_set(False)
        result.select_set(True)
        context.view_layer.objects.active = result
        return {"FINISHED"}


class OBJECT_OT_polyprim_boolean_apply(bpy.types.Operator):
    """Make the active polyprim (boolean result or primitive) a plain mesh: no more live updates."""

    bl_idname = "object.polyprim_boolean_apply"
    bl_label = "Apply Polyprim"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        """Tell whether the active object is a polyprim."""
        return context.object is not None and context.object.polyprim.enabled

    def execute(self, context):
        """Release the operands (kept in place) and turn the polyprim off, unless it is an operand itself.

        An object not meshed yet (a hidden operand, or one whose mesh is out of date) is meshed first.
        """
        obj = context.object
        for other in bpy.data.objects:
            if other.polyprim.enabled and other.polyprim.kind == "CSG" and other != obj and uses(other, obj):
                self.report({"ERROR"}, f"{obj.name} is an operand of {other.name}; apply that first")
                return {"CANCELLED"}
        pg = obj.polyprim
        if pg.mesh_hash != object_hash(obj):
            try:
                with SESSION.paused():
                    remesh_object(obj, reason="apply")
            except Exception as exc:  # MeshingError, or anything else: never a traceback for users
                self.report({"ERROR"}, str(exc) if isinstance(exc, MeshingError) else f"{obj.name}: {exc}")
                return {"CANCELLED"}
        pg.packed = ""
        for item in pg.operands:
            child = item.object
            if child is not None and child.parent == obj:
                world = child.matrix_world.copy()
                child.parent = None
                child.matrix_world = world
        pg.operands.clear()
        pg.enabled = False
        return {"FINISHED"}


CLASSES = (OBJECT_OT_polyprim_boolean, OBJECT_OT_polyprim_boolean_apply)
