"""File ▸ Export ▸ POV-Ray polynomials: the selected polyprim objects as POV SDL that re-imports identically.

The export builds a core :class:`~polyprims.Scene` (:func:`export_scene`) and the core's writer
(``polyprims.dumps``) writes it. Every exported object is declared under its (SDL-safe) name,
dependencies first, and each selected top-level object is then placed by name (``object { Name }``):

- a leaf is ``intersection { <its primitive> matrix <...> box { <its bounds> matrix <...> } }``, the
  solid Blender shows (``{f < 0}`` cut by the box), with its transform converted to POV axes by
  :mod:`operators.axes`, ``inverse``, ``sturm`` and the material colour as pigment;
- a boolean result is ``union``/``intersection``/``difference``/``merge`` of its operands' declared
  shapes, which the writer refers to as ``object { Operand }``; a packed result (an imported tree not
  expanded) writes its tree in full, its leaves as the leaves above.

Coefficients and matrices are written with round-trip ``repr`` floats, so importing the file back gives
the same coefficients bit for bit, the same names and the same trees.
"""

import re

import bpy
import numpy as np
from bpy.props import BoolProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..polyprims.errors import PolyprimsError
from ..polyprims.pov import Scene, dumps
from ..polyprims.shapes import CSG
from . import axes
from ..polyprims.importplan import LeafItem
from .object_shapes import (
    OPS,
    MeshingError,
    box_shape,
    check_nesting,
    leaf_shape,
    local_bounds_pov,
    operand_objects,
    packed_items,
    primitive,
)


def sdl_name(name, taken):
    """Return an SDL identifier for ``name``, unique among ``taken`` (which it is added to).

    Word characters only, not starting with a digit and not all lowercase (POV-Ray's keywords are).
    """
    base = re.sub(r"\W", "_", name, flags=re.ASCII) or "Object"
    if base[0].isdigit() or base == base.lower():
        base = "PP_" + base
    out, n = base, 1
    while out in taken:
        n += 1
        out = f"{base}_{n}"
    taken.add(out)
    return out


def pigment_of(obj):
    """Return ``(r, g, b, filter, transmit)`` of the object's first material, or None."""
    mat = obj.active_material
    if mat is None:
        return None
    r, g, b, a = mat.diffuse_color
    return (float(r), float(g), float(b), 0.0, float(1.0 - a))


def leaf_solid(obj):
    """Return the solid a leaf shows, in POV world axes: ``intersection { primitive, box }`` sharing one placement."""
    poly = leaf_shape(obj)
    poly.name = None
    matrix = axes.blender_to_pov_matrix(np.array(obj.matrix_world, dtype=np.float64))
    box = box_shape(local_bounds_pov(obj))
    return CSG("intersection", [poly.transformed(matrix), box.transformed(matrix)], pigment=pigment_of(obj))


def packed_solid(obj):
    """Return the CSG a packed result holds, in POV world axes, its leaves written as :func:`leaf_solid` writes them."""
    world = axes.blender_to_pov_matrix(np.array(obj.matrix_world, dtype=np.float64))
    built = []
    for item in packed_items(obj.polyprim):
        if isinstance(item, LeafItem):
            kind = item.kind.upper()
            poly = primitive(kind, item.coefficients, item.order, inverse=item.inverse, sturm=item.sturm, name=None)
            placement = world @ item.transform
            box = box_shape(item.bounds)
            shape = CSG("intersection", [poly.transformed(placement), box.transformed(placement)], pigment=item.pigment)
        else:
            shape = CSG(item.op, [built[c] for c in item.children], pigment=item.pigment)
        built.append(shape)
    root = built[-1]
    root.pigment = pigment_of(obj) or root.pigment
    return root


def export_scene(objects):
    """Return the core :class:`~polyprims.Scene` of ``objects`` (polyprim objects; operands are declared too).

    Every object is declared under its SDL name, operands before the results that use them; a boolean
    result is the CSG of its operands' declared shapes (the same objects, so the writer refers to them by
    name), and the top-level objects are the selected ones that are no operand of another.
    """
    shapes, taken = {}, set()
    declared = {}

    def visit(obj, depth=0):
        if obj in shapes:
            return
        check_nesting(obj, depth)
        if obj.polyprim.kind == "CSG" and obj.polyprim.packed:
            shape = packed_solid(obj)
        elif obj.polyprim.kind == "CSG":
            ops = operand_objects(obj)
            if not ops:
                raise MeshingError(f"{obj.name}: a boolean result without operands cannot be exported")
            for op in ops:
                visit(op, depth + 1)
            shape = CSG(OPS[obj.polyprim.operation], [shapes[o] for o in ops], pigment=pigment_of(obj))
        else:
            shape = leaf_solid(obj)
        shapes[obj] = shape
        declared[sdl_name(obj.name, taken)] = shape

    for obj in objects:
        visit(obj)
    inside = {o for r in shapes if r.polyprim.kind == "CSG" for o in operand_objects(r)}
    return Scene(objects=[shapes[o] for o in objects if o not in inside], declared=declared)


def export_text(objects):
    """Return POV SDL for ``objects`` (polyprim objects; boolean operands are declared automatically)."""
    return dumps(export_scene(objects))


class EXPORT_SCENE_OT_polyprims_pov(bpy.types.Operator, ExportHelper):
    """Export polyprim objects (primitives, transforms and boolean trees) to POV-Ray SDL."""

    bl_idname = "export_scene.polyprims_pov"
    bl_label = "Export POV-Ray Polynomials"
    bl_options = {"REGISTER", "PRESET"}

    filename_ext = ".pov"
    filter_glob: StringProperty(default="*.pov;*.inc", options={"HIDDEN"})
    use_selection: BoolProperty(
        name="Selected Only",
        default=True,
        description="Export the selected polyprim objects only (else all visible ones)",
    )

    def execute(self, context):
        """Write the selected (or all visible) polyprim objects to ``filepath``."""
        if self.use_selection:
            objs = [o for o in context.selected_objects if o.polyprim.enabled]
        else:
            objs = [o for o in context.view_layer.objects if o.polyprim.enabled and o.visible_get()]
        if not objs:
            self.report({"ERROR"}, "no polyprim objects to export (select some, or turn off Selected Only)")
            return {"CANCELLED"}
        try:
            text = export_text(objs)
            with open(self.filepath, "w", encoding="utf-8") as fh:
                fh.write(text)
        except (MeshingError, PolyprimsError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        except OSError as exc:
            self.report({"ERROR"}, f"cannot write {self.filepath}: {exc.strerror or exc}")
            return {"CANCELLED"}
        except Exception as exc:  # never a traceback for users
            self.report({"ERROR"}, f"export failed: {exc}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"exported {len(objs)} object{'s' if len(objs) != 1 else ''} to {self.filepath}")
        return {"FINISHED"}


def menu_export(self, context):
    """File ▸ Export entry."""
    self.layout.operator(EXPORT_SCENE_OT_polyprims_pov.bl_idname, text="POV-Ray Polynomials (.pov)")


CLASSES = (EXPORT_SCENE_OT_polyprims_pov,)


def register_menus():
    """Append to File ▸ Export."""
    bpy.types.TOPBAR_MT_file_export.append(menu_export)


def unregister_menus():
    """Remove from File ▸ Export."""
    bpy.types.TOPBAR_MT_file_export.remove(menu_export)
