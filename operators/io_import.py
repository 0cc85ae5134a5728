"""File ▸ Import ▸ POV-Ray polynomials (.pov, .inc), also by drag and drop (a ``FileHandler``).

An import has two stages. The core reads the file and plans what to create
(:func:`polyprims.importplan.plan_file`: parsing, bounds, names, exact coefficients, all in POV axes, no
Blender data); :func:`build` then creates one polyprim object per planned item, in one place, and
removes everything it made if any step fails, so a failed import leaves nothing behind. Every
``poly``-family primitive (``poly``, ``cubic``, ``quartic``, ``quadric``, ``plane``, ``polynomial``,
and the spheres, tori and boxes the core reads as such) becomes a leaf object, and every CSG tree a
live boolean result whose operands are kept, hidden and editable. POV axes become Blender axes
through :mod:`operators.axes` (transforms, bounds). Pigment colours become simple materials. Warnings
go to the report area. A parse error imports nothing and reports ``file:line:col``.
"""

import os

import bpy
from bpy.props import CollectionProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..polyprims.errors import PolyprimsError
from ..polyprims.importplan import LeafItem, plan_file
from ..polyprims.limits import RESOLUTION_MAX, RESOLUTION_MIN
from . import axes
from .add_menu import new_polyprim_object
from .boolean import make_result
from .object_shapes import OPS, MeshingError
from .properties import RESOLUTION_SOFT_MAX
from .remesh import remesh_object
from .session import SESSION

CSG_OPS = {op: name for name, op in OPS.items()}  # core operation -> Blender enum


# ---------------------------------------------------------------------------------------------- create
def material_for(pigment, cache):
    """Return a simple material for a POV pigment ``(r, g, b, filter, transmit)`` (one per distinct colour)."""
    key = tuple(round(float(v), 6) for v in pigment)
    if key in cache:
        return cache[key]
    r, g, b, f, t = key
    alpha = max(0.0, 1.0 - max(f, t))
    mat = bpy.data.materials.new(f"POV rgb {r:g} {g:g} {b:g}")
    mat.diffuse_color = (r, g, b, alpha)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = (r, g, b, 1.0)
        bsdf.inputs["Alpha"].default_value = alpha
    cache[key] = mat
    return mat


def build(context, plan, *, resolution, collection=None):
    """Create the planned objects (hidden operands, visible top level) and mesh them; return the top objects.

    The second stage of an import: the only place that creates Blender data for it. When anything
    fails, every object (and mesh) made so far is removed again and the exception propagates.
    """
    collection = collection or context.collection
    created = []
    materials = {}
    objects = [None] * len(plan.items)
    try:
        with SESSION.paused():
            _create(context, plan, objects, created, materials, collection, resolution)
            for obj in created:  # operands before the results that use them
                remesh_object(obj, reason="import")
    except Exception:
        for obj in created:
            mesh = obj.data
            bpy.data.objects.remove(obj)
            if mesh is not None and mesh.users == 0:
                bpy.data.meshes.remove(mesh)
        raise
    return [objects[i] for i in plan.top]


def _create(context, plan, objects, created, materials, collection, resolution):
    """Create the objects of ``plan`` in order (operands before results), appending them to ``created``."""
    import mathutils

    for index, item in enumerate(plan.items):
        if isinstance(item, LeafItem):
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
            collection.objects.link(obj)
            obj.matrix_world = mathutils.Matrix(axes.pov_to_blender_matrix(item.transform).tolist())
            created.append(obj)
        else:
            operands = [objects[c] for c in item.children]
            context.view_layer.update()
            obj = make_result(context, CSG_OPS[item.op], operands, name=item.name, link_to=collection)
            obj.polyprim.resolution = resolution
            created.append(obj)
        if item.pigment is not None:
            obj.data.materials.append(material_for(item.pigment, materials))
        objects[index] = obj
    context.view_layer.update()


def import_pov(context, filepath, *, resolution=64, include_path=()):
    """Import a POV file; return ``(top_objects, warnings)``. Raises PolyprimsError/OSError, creating nothing."""
    plan = plan_file(filepath, include_path=include_path)
    return build(context, plan, resolution=resolution), plan.warnings


class IMPORT_SCENE_OT_polyprims_pov(bpy.types.Operator, ImportHelper):
    """Import POV-Ray polynomial primitives (poly, cubic, quartic, quadric, plane, polynomial) and their CSG."""

    bl_idname = "import_scene.polyprims_pov"
    bl_label = "Import POV-Ray Polynomials"
    bl_options = {"REGISTER", "UNDO", "PRESET"}

    filename_ext = ".pov"
    filter_glob: StringProperty(default="*.pov;*.inc", options={"HIDDEN"})
    files: CollectionProperty(type=bpy.types.OperatorFileListElement, options={"HIDDEN", "SKIP_SAVE"})
    directory: StringProperty(subtype="DIR_PATH", options={"HIDDEN", "SKIP_SAVE"})
    resolution: IntProperty(
        name="Resolution",
        min=RESOLUTION_MIN,
        max=RESOLUTION_MAX,
        soft_max=RESOLUTION_SOFT_MAX,
        default=64,
        description="Grid resolution of the imported objects",
    )

    def execute(self, context):
        """Import every chosen file; a file that fails imports nothing and stops with its message."""
        paths = [os.path.join(self.directory, f.name) for f in self.files if f.name] if self.files else []
        paths = paths or [self.filepath]
        total = 0
        for path in paths:
            try:
                objs, warnings = import_pov(context, path, resolution=self.resolution)
            except PolyprimsError as exc:
                self.report({"ERROR"}, f"{exc} (nothing imported)")
                return {"CANCELLED"}
            except OSError as exc:
                self.report({"ERROR"}, f"cannot read {path}: {exc.strerror or exc} (nothing imported)")
                return {"CANCELLED"}
            except MeshingError as exc:
                self.report({"ERROR"}, f"{path}: {exc} (nothing imported)")
                return {"CANCELLED"}
            except Exception as exc:  # never a traceback for users
                self.report({"ERROR"}, f"{path}: import failed: {exc} (nothing imported)")
                return {"CANCELLED"}
            for w in warnings:
                self.report({"WARNING"}, w)
            total += len(objs)
            if objs:
                for o in context.selected_objects:
                    o.select_set(False)
                for o in objs:
                    o.select_set(True)
                context.view_layer.objects.active = objs[0]
        if total == 0:
            self.report({"WARNING"}, "no polynomial objects found")
        else:
            self.report({"INFO"}, f"imported {total} object{'s' if total != 1 else ''}")
        return {"FINISHED"}

    def invoke(self, context, event):
        """Import a dropped file at once, else open the file browser."""
        if self.filepath and not self.files:  # drag and drop gives the path
            return self.execute(context)
        return ImportHelper.invoke(self, context, event)


class IO_FH_polyprims_pov(bpy.types.FileHandler):
    """Drag and drop of .pov and .inc files into the 3D viewport or outliner."""

    bl_idname = "IO_FH_polyprims_pov"
    bl_label = "POV-Ray polynomials"
    bl_import_operator = IMPORT_SCENE_OT_polyprims_pov.bl_idname
    bl_file_extensions = ".pov;.inc"

    @classmethod
    def poll_drop(cls, context):
        """Accept drops on the 3D viewport and the outliner."""
        return context.area is not None and context.area.type in {"VIEW_3D", "OUTLINER"}


def menu_import(self, context):
    """File ▸ Import entry."""
    self.layout.operator(IMPORT_SCENE_OT_polyprims_pov.bl_idname, text="POV-Ray Polynomials (.pov, .inc)")


CLASSES = (IMPORT_SCENE_OT_polyprims_pov, IO_FH_polyprims_pov)


def register_menus():
    """Append to File ▸ Import."""
    bpy.types.TOPBAR_MT_file_import.append(menu_import)


def unregister_menus():
    """Remove from File ▸ Import."""
    bpy.types.TOPBAR_MT_file_import.remove(menu_import)
