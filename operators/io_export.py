"""File ▸ Export ▸ POV-Ray polynomials: the selected polyprim objects as POV SDL that re-imports identically.

Every exported object is ``#declare``'d under its (SDL-safe) name, dependencies first, and each
selected top-level object is then placed with ``object { Name }``:

- a leaf is ``intersection { <its primitive> matrix <...> <its bounds box> }``, the solid Blender
  shows (``{f < 0}`` cut by the box), with its transform converted to POV axes by
  :mod:`operators.axes`, ``inverse``, ``sturm`` and the material colour as pigment;
- a boolean result is ``union``/``intersection``/``difference``/``merge`` of ``object { Operand }``.

Coefficients and matrices are written by the core's writer with round-trip ``repr`` floats, so
importing the file back gives the same coefficients bit for bit, the same names and the same trees.
"""

import re

import bpy
import numpy as np
from bpy.props import BoolProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..polyprims import pov as pov_io
from ..polyprims import transforms
from ..polyprims.errors import PolyprimsError
from ..polyprims.limits import MAX_NESTING
from ..polyprims.pov.writer import sdl_vector as _vec
from . import axes
from .object_shapes import OPS, MeshingError, leaf_shape, local_bounds_pov, operand_objects


def sdl_name(name, taken):
    """An SDL identifier for ``name``: word characters only, not starting with a digit, not all lowercase
    (POV-Ray's keywords are lowercase), unique among ``taken`` (which it is added to).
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
    """``(r, g, b, filter, transmit)`` of the object's first material, or None."""
    mat = obj.active_material
    if mat is None:
        return None
    r, g, b, a = mat.diffuse_color
    return (float(r), float(g), float(b), 0.0, float(1.0 - a))


def _body(shape):
    """SDL of one shape from the core writer, without its file header."""
    lines = pov_io.dumps(shape).splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("#version")) + 1
    return "\n".join(line for line in lines[start:] if line.strip())


def leaf_text(obj):
    """SDL of a leaf in POV world axes: ``intersection { primitive box }`` sharing one ``matrix``."""
    poly = leaf_shape(obj)
    poly.name = None
    matrix = axes.blender_to_pov_matrix(np.array(obj.matrix_world, dtype=np.float64))
    lo, hi = local_bounds_pov(obj)
    body = ["intersection {", "  " + _body(poly.transformed(matrix)).replace("\n", "\n  ")]
    box = f"  box {{ {_vec(lo)}, {_vec(hi)}"
    if not np.array_equal(matrix, np.eye(4)):
        box += " matrix " + _vec(transforms.to_pov_matrix(matrix))
    body.append(box + " }")
    pigment = pigment_of(obj)
    if pigment is not None:
        body.append(f"  pigment {{ color rgbft {_vec(pigment)} }}")
    body.append("}")
    return "\n".join(body)


def export_text(objects):
    """POV SDL for ``objects`` (polyprim objects; boolean operands are declared automatically)."""
    names, taken, order = {}, set(), []

    def visit(obj, depth=0):
        if obj in names:
            return
        if depth > MAX_NESTING:
            raise MeshingError(f"{obj.name}: booleans nested more than {MAX_NESTING} deep (a cycle?)")
        if obj.polyprim.kind == "CSG":
            for op in operand_objects(obj):
                visit(op, depth + 1)
        names[obj] = sdl_name(obj.name, taken)
        order.append(obj)

    for obj in objects:
        visit(obj)
    out = ["// POV-Ray polynomials exported from Blender by polyprims", "#version 3.7;", ""]
    for obj in order:
        pg = obj.polyprim
        if pg.kind == "CSG":
            ops = operand_objects(obj)
            if not ops:
                raise MeshingError(f"{obj.name}: a boolean result without operands cannot be exported")
            body = [OPS[pg.operation] + " {"] + [f"  object {{ {names[o]} }}" for o in ops]
            pigment = pigment_of(obj)
            if pigment is not None:
                body.append(f"  pigment {{ color rgbft {_vec(pigment)} }}")
            body.append("}")
            text = "\n".join(body)
        else:
            text = leaf_text(obj)
        out.append(f"#declare {names[obj]} =")
        out.append(text)
        out.append("")
    inside = {o for r in order if r.polyprim.kind == "CSG" for o in operand_objects(r)}
    for obj in objects:
        if obj not in inside:
            out.append(f"object {{ {names[obj]} }}")
    out.append("")
    return "\n".join(out)


class EXPORT_SCENE_OT_polyprims_pov(bpy.types.Operator, ExportHelper):
    """Export polyprim objects (primitives, transforms and boolean trees) to POV-Ray SDL"""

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
