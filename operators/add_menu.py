"""Add ▸ Mesh ▸ POV Polynomial: new polyprim objects of every kind and from the named presets."""

import bpy
from bpy.props import EnumProperty, IntProperty
from bpy_extras import object_utils

from ..polyprims import presets as preset_lib
from ..polyprims.limits import MAX_ORDER, RESOLUTION_MAX, RESOLUTION_MIN
from . import axes
from .jobs import HEAVY_CELLS, WatchedJobs, start_job
from .object_shapes import MeshingError, estimated_cells
from .properties import FIXED_ORDER, KIND_ITEMS, NEW_ACCURACY_ITEMS, RESOLUTION_SOFT_MAX
from .remesh import remesh_object

ADD_KINDS = [item for item in KIND_ITEMS if item[0] != "CSG"]


_PRESET_ITEMS = None


def preset_items(self, context):
    """Enum items of the presets (built once and kept alive in a module global, as Blender requires)."""
    global _PRESET_ITEMS
    if _PRESET_ITEMS is None:
        items = [("NONE", "None", "Use the kind's default polynomial")]
        items += [(p.name, p.label, p.description) for p in preset_lib.presets().values()]
        _PRESET_ITEMS = [(*item, n) for n, item in enumerate(items)]
    return _PRESET_ITEMS


def vector_for(kind, polynomial):
    """Return the stored POV vector of ``polynomial`` for ``kind`` and its order (1 for a plane)."""
    order = FIXED_ORDER.get(kind, polynomial.order)
    return polynomial.padded(order).to_pov_vector(), order


def new_polyprim_object(
    context, name, *, kind, coefficients, order, bounds_pov, operator=None, link=True, settings=None
):
    """Create a mesh object carrying a polyprim (not yet meshed).

    Parameters
    ----------
    context : bpy.types.Context
    name : str
    kind : str
        'PLANE', 'QUADRIC', 'CUBIC', 'QUARTIC' or 'POLY'.
    coefficients : sequence of float
        The full POV vector of ``order`` (exact).
    order : int
    bounds_pov : ((x0, y0, z0), (x1, y1, z1))
        The bounds box in POV object axes (converted here).
    operator : bpy.types.Operator, optional
        When given, placement (location, rotation, align) follows ``object_utils.object_data_add``.
    link : bool
        Link to the active collection (ignored with ``operator``, which always links).
    settings : dict, optional
        Extra attribute values for ``Object.polyprim`` (resolution, sturm, inverse, ...).
    """
    mesh = bpy.data.meshes.new(name)
    if operator is not None:
        obj = object_utils.object_data_add(context, mesh, operator=operator)
    else:
        obj = bpy.data.objects.new(name, mesh)
        if link:
            context.collection.objects.link(obj)
    pg = obj.polyprim
    pg.enabled = True
    pg.set_polynomial(kind, coefficients, order)
    lo, hi = axes.pov_to_blender_bounds(*bounds_pov)
    pg.bounds_min, pg.bounds_max = lo, hi
    for key, value in (settings or {}).items():
        setattr(pg, key, value)
    return obj


def in_background(context, obj):
    """Tell whether the new ``obj`` is meshed in the background: heavy, and there is a window to wait in."""
    return context.window is not None and not bpy.app.background and estimated_cells(obj) > HEAVY_CELLS


class MESH_OT_primitive_polyprim_add(WatchedJobs, bpy.types.Operator, object_utils.AddObjectHelper):
    """Add a POV-Ray polynomial primitive (plane, quadric, cubic, quartic, poly or a named surface).

    Meshing estimated to take more than about a second (a fine tolerance, a singular surface) runs in the
    background: from the menu with progress in the status bar and Esc to cancel (which adds nothing), from the
    redo panel or a script with a window without (the mesh appears when done); headless, at once.
    """

    bl_idname = "mesh.primitive_polyprim_add"
    bl_label = "Add POV Polynomial"
    bl_options = {"REGISTER", "UNDO"}

    kind: EnumProperty(name="Kind", items=ADD_KINDS, default="QUARTIC")
    preset: EnumProperty(name="Preset", items=preset_items)
    order: IntProperty(name="Order", min=2, max=MAX_ORDER, soft_max=7, default=5, description="Order of a Poly")
    resolution: IntProperty(
        name="Resolution", min=RESOLUTION_MIN, max=RESOLUTION_MAX, soft_max=RESOLUTION_SOFT_MAX, default=96
    )
    accuracy: EnumProperty(
        name="Accuracy",
        items=NEW_ACCURACY_ITEMS,
        default="GRID",
        description="Mesh on a grid, or to the max deviation of an accuracy preset",
    )

    def draw(self, context):
        """Draw the redo panel: the preset, or the kind (and order of a Poly), then placement."""
        layout = self.layout
        layout.prop(self, "preset")
        if self.preset == "NONE":
            layout.prop(self, "kind")
            if self.kind == "POLY":
                layout.prop(self, "order")
        layout.prop(self, "accuracy")
        if self.accuracy == "GRID":
            layout.prop(self, "resolution")
        layout.prop(self, "align")
        layout.prop(self, "location")
        layout.prop(self, "rotation")

    cancel_text = "adding cancelled (nothing added)"
    _added = ""

    def invoke(self, context, event):
        """Add as :meth:`execute` does, watching background meshing (progress, Esc)."""
        return self.execute(context, watch=True)

    def execute(self, context, *, watch=False):
        """Create the object from the preset or the kind's default polynomial and mesh it (heavy: in the background)."""
        try:
            if self.preset != "NONE":
                preset = preset_lib.get(self.preset)
                kind, poly, bounds, name = preset.kind, preset.polynomial, preset.bounds, preset.label
            else:
                kind = self.kind
                poly, bounds = preset_lib.default_polynomial(kind, self.order if kind == "POLY" else None)
                name = dict((k, label) for k, label, *_ in ADD_KINDS)[kind]
            vector, order = vector_for(kind, poly)
            obj = new_polyprim_object(
                context,
                name,
                kind=kind,
                coefficients=vector,
                order=order,
                bounds_pov=bounds,
                operator=self,
                settings={"resolution": self.resolution, "preset": "" if self.preset == "NONE" else self.preset}
                | ({} if self.accuracy == "GRID" else {"accuracy": self.accuracy}),
            )
            if in_background(context, obj):
                self._added = start_job(obj, "add").name
                if watch:
                    return self.watch(context, [self._added], f"Meshing {self._added} … Esc to cancel")
                self.report({"INFO"}, f"{self._added}: meshing in the background")
                return {"FINISHED"}
            remesh_object(obj, reason="add")
        except (MeshingError, ValueError, KeyError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        except Exception as exc:  # never a traceback for users
            self.report({"ERROR"}, f"adding the polyprim failed: {exc}")
            return {"CANCELLED"}
        return {"FINISHED"}

    def on_cancel(self, context):
        """Remove the object whose meshing was cancelled."""
        obj = bpy.data.objects.get(self._added)
        if obj is not None:
            mesh = obj.data
            bpy.data.objects.remove(obj)
            if mesh is not None and mesh.users == 0:
                bpy.data.meshes.remove(mesh)


class VIEW3D_MT_polyprim_presets(bpy.types.Menu):
    """Named polynomial surfaces."""

    bl_idname = "VIEW3D_MT_polyprim_presets"
    bl_label = "Presets"

    def draw(self, context):
        """List the presets."""
        for preset in preset_lib.presets().values():
            op = self.layout.operator(MESH_OT_primitive_polyprim_add.bl_idname, text=preset.label)
            op.preset = preset.name


class VIEW3D_MT_polyprim_add(bpy.types.Menu):
    """Add a POV-Ray polynomial primitive."""

    bl_idname = "VIEW3D_MT_polyprim_add"
    bl_label = "POV Polynomial"

    def draw(self, context):
        """List the kinds, then the presets submenu."""
        layout = self.layout
        for kind, label, _desc, icon, _n in ADD_KINDS:
            op = layout.operator(MESH_OT_primitive_polyprim_add.bl_idname, text=label, icon=icon)
            op.kind = kind
            op.preset = "NONE"
        layout.separator()
        layout.menu(VIEW3D_MT_polyprim_presets.bl_idname)


def menu_func(self, context):
    """Add ▸ Mesh entry."""
    self.layout.menu(VIEW3D_MT_polyprim_add.bl_idname, icon="MESH_TORUS")


CLASSES = (MESH_OT_primitive_polyprim_add, VIEW3D_MT_polyprim_presets, VIEW3D_MT_polyprim_add)


def register_menus():
    """Append the submenu to Add ▸ Mesh."""
    bpy.types.VIEW3D_MT_mesh_add.append(menu_func)


def unregister_menus():
    """Remove the submenu from Add ▸ Mesh."""
    bpy.types.VIEW3D_MT_mesh_add.remove(menu_func)
