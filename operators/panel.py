"""Object properties ▸ Polyprim: the equation, term editing, bounds, settings and the last meshing figures."""

import bpy
from bpy.props import IntProperty

from ..polyprims.limits import MAX_ORDER
from ..polyprims.polynomial import monomial as _monomial
from ..polyprims.polynomial import pov_terms
from ..polyprims.importplan import LeafItem
from .object_shapes import packed_items
from .properties import ACCURACY
from .remesh import OBJECT_OT_polyprim_remesh, remesh_object

MAX_LISTED_TERMS = 60

#: The fix for hidden crossings grows the grid up to this resolution, no further (time and memory).
FIX_MAX_RESOLUTION = 1024


def monomial(i, j, k):
    """'x²yz³' for exponents (2, 1, 3); '1' for the constant."""
    return _monomial(i, j, k) or "1"


def _active_polyprim(context, *, report=None):
    """Return the active object when it is a polyprim, else None (after an error through ``report`` when given)."""
    obj = context.object
    if obj is not None and obj.polyprim.enabled:
        return obj
    if report is not None:
        report({"ERROR"}, "the active object is not a polyprim")
    return None


class OBJECT_OT_polyprim_term_pick(bpy.types.Operator):
    """Choose this term for editing."""

    bl_idname = "object.polyprim_term_pick"
    bl_label = "Pick Term"
    bl_options = {"INTERNAL"}

    i: IntProperty()
    j: IntProperty()
    k: IntProperty()

    def execute(self, context):
        """Make the term the one the term editor shows."""
        obj = _active_polyprim(context)
        if obj is None:
            return {"CANCELLED"}
        pg = obj.polyprim
        pg.term_i, pg.term_j, pg.term_k = self.i, self.j, self.k
        return {"FINISHED"}


class OBJECT_OT_polyprim_term_remove(bpy.types.Operator):
    """Remove a term (set its coefficient to zero)."""

    bl_idname = "object.polyprim_term_remove"
    bl_label = "Remove Term"
    bl_options = {"REGISTER", "UNDO"}

    i: IntProperty()
    j: IntProperty()
    k: IntProperty()

    def execute(self, context):
        """Set the term's coefficient to zero."""
        obj = _active_polyprim(context, report=self.report)
        if obj is None:
            return {"CANCELLED"}
        pg = obj.polyprim
        if self.i + self.j + self.k > pg.order:
            self.report({"ERROR"}, f"{obj.name} has no term {monomial(self.i, self.j, self.k)}")
            return {"CANCELLED"}
        pg.set_term(self.i, self.j, self.k, 0.0)
        return {"FINISHED"}


class OBJECT_OT_polyprim_term_set(bpy.types.Operator):
    """Add or change a term: set the coefficient of x^i y^j z^k (a Poly grows its order when needed)."""

    bl_idname = "object.polyprim_term_set"
    bl_label = "Set Term"
    bl_options = {"REGISTER", "UNDO"}

    i: IntProperty(name="x^", min=0, max=MAX_ORDER)
    j: IntProperty(name="y^", min=0, max=MAX_ORDER)
    k: IntProperty(name="z^", min=0, max=MAX_ORDER)
    value: bpy.props.StringProperty(
        name="Coefficient", default="1.0", description="Exact decimal value (parsed as a float64)"
    )

    def execute(self, context):
        """Set the term's coefficient (a Poly grows its order, other kinds report)."""
        obj = _active_polyprim(context, report=self.report)
        if obj is None:
            return {"CANCELLED"}
        try:
            value = float(self.value)
        except ValueError:
            self.report({"ERROR"}, f"coefficient must be a number, got {self.value!r}")
            return {"CANCELLED"}
        pg = obj.polyprim
        if not pg.set_term(self.i, self.j, self.k, value):
            self.report({"ERROR"}, pg.last_message)
            return {"CANCELLED"}
        return {"FINISHED"}


class OBJECT_OT_polyprim_fix_hidden(bpy.types.Operator):
    """Mesh again so that no surface crossing stays hidden between grid nodes (refine, then a finer grid)."""

    bl_idname = "object.polyprim_fix_hidden"
    bl_label = "Fix Hidden Crossings"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        """Refine, then double the grid, up to three times, until no detached crossing is left."""
        obj = _active_polyprim(context, report=self.report)
        if obj is None:
            return {"CANCELLED"}
        pg = obj.polyprim
        for _attempt in range(3):
            if pg.refine != "AUTO":
                pg.refine = "AUTO"
            else:
                pg.resolution = min(2 * pg.resolution - 1, FIX_MAX_RESOLUTION)
            try:
                remesh_object(obj, reason="fix")
            except Exception as exc:  # MeshingError or anything else: never a traceback
                self.report({"ERROR"}, str(exc))
                return {"CANCELLED"}
            if pg.stat_detached <= 0:
                break
        if pg.stat_detached > 0:
            self.report(
                {"WARNING"}, f"{pg.stat_detached} detached hidden crossings remain at resolution {pg.stat_resolution}"
            )
        return {"FINISHED"}


class OBJECT_PT_polyprim(bpy.types.Panel):
    """Object properties ▸ POV Polynomial."""

    bl_idname = "OBJECT_PT_polyprim"
    bl_label = "POV Polynomial"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        """Tell whether the active object is a polyprim."""
        return _active_polyprim(context) is not None

    def draw(self, context):
        """Draw kind, remesh button, equation, terms, bounds, settings and the last figures."""
        layout = self.layout
        obj = context.object
        pg = obj.polyprim
        row = layout.row(align=True)
        if pg.kind == "CSG":
            row.label(text="Boolean result", icon="MOD_BOOLEAN")
        else:
            row.prop(pg, "kind", text="")
        if pg.kind == "POLY":
            row.prop(pg, "order")
        row.prop(pg, "live", toggle=True, icon="FILE_REFRESH")
        layout.operator(OBJECT_OT_polyprim_remesh.bl_idname, icon="FILE_REFRESH")
        if pg.kind == "CSG":
            self.draw_boolean(layout, pg)
        else:
            self.draw_equation(layout, pg)
            self.draw_terms(layout, pg)
            box = layout.box()
            box.label(text="Bounds (local axes)")
            row = box.row()
            row.column().prop(pg, "bounds_min", text="")
            row.column().prop(pg, "bounds_max", text="")
            box.operator("object.polyprim_bounds_empty", icon="CUBE")
        self.draw_settings(layout, pg)
        self.draw_stats(layout, pg)

    def draw_equation(self, layout, pg):
        """Draw the equation, wrapped over several labels."""
        box = layout.box()
        box.label(text="Equation (POV axes: y up)")
        try:
            text = pg.polynomial().equation(digits=5)
        except ValueError as exc:
            text = f"invalid: {exc}"
        col = box.column(align=True)
        while text:  # wrap long equations over several labels
            cut = len(text) if len(text) <= 70 else text.rfind(" ", 0, 70)
            cut = 70 if cut <= 0 else cut
            col.label(text=text[:cut])
            text = text[cut:].lstrip()

    def draw_terms(self, layout, pg):
        """Nonzero terms (pick to edit, X to remove) and the term editor."""
        box = layout.box()
        box.label(text="Terms")
        coeffs = pg.coefficients
        listed = 0
        for (i, j, k), c in zip(pov_terms(pg.order).tolist(), coeffs, strict=False):
            if c == 0.0:
                continue
            listed += 1
            if listed > MAX_LISTED_TERMS:
                box.label(text=f"… {sum(1 for v in coeffs if v != 0) - MAX_LISTED_TERMS} more")
                break
            row = box.row(align=True)
            op = row.operator(
                OBJECT_OT_polyprim_term_pick.bl_idname,
                text=f"{c:.6g} {monomial(i, j, k)}",
                emboss=(i, j, k) == (pg.term_i, pg.term_j, pg.term_k),
            )
            op.i, op.j, op.k = i, j, k
            op = row.operator(OBJECT_OT_polyprim_term_remove.bl_idname, text="", icon="X")
            op.i, op.j, op.k = i, j, k
        row = box.row(align=True)
        row.prop(pg, "term_i")
        row.prop(pg, "term_j")
        row.prop(pg, "term_k")
        box.prop(pg, "term_value", text=monomial(pg.term_i, pg.term_j, pg.term_k))

    def draw_boolean(self, layout, pg):
        """Operation and operands of a boolean result (or how many are packed in it, and Expand)."""
        box = layout.box()
        box.prop(pg, "operation")
        if pg.packed:
            items = packed_items(pg)
            leaves = sum(isinstance(i, LeafItem) for i in items)
            box.label(text=f"{len(items[-1].children)} operands packed ({leaves} primitives)", icon="PACKAGE")
            row = box.row(align=True)
            row.operator("object.polyprim_expand", icon="OUTLINER").all_levels = False
            row.operator("object.polyprim_expand", text="Expand All Levels").all_levels = True
        for item in pg.operands:
            box.label(text=item.object.name if item.object else "(missing)", icon="OBJECT_DATA")
        box.operator("object.polyprim_boolean_apply", icon="CHECKMARK")

    def draw_settings(self, layout, pg):
        """Accuracy presets with time estimates, resolution and solver settings."""
        box = layout.box()
        box.prop(pg, "accuracy", expand=True)
        if pg.stat_core_ms > 0 and pg.resolution > 0:
            col = box.column(align=True)
            for name, values in ACCURACY.items():
                est = pg.stat_core_ms * (values["resolution"] / pg.resolution) ** 2
                col.label(text=f"{name.title()}: ≈ {est:.0f} ms (from the last run)")
        box.prop(pg, "resolution")
        if pg.kind != "CSG":
            row = box.row()
            row.prop(pg, "sturm")
            row.prop(pg, "inverse")
            box.prop(pg, "refine")

    def draw_stats(self, layout, pg):
        """Figures of the last meshing and the hidden-crossings warning with its fix."""
        box = layout.box()
        box.label(text="Last meshing")
        if pg.remesh_count == 0:
            box.label(text="not meshed yet (hidden operands are meshed when shown)")
            return
        col = box.column(align=True)
        col.label(text=f"Time {pg.stat_time_ms:.1f} ms (core {pg.stat_core_ms:.1f} ms)")
        col.label(text=f"{pg.stat_triangles} triangles, {pg.stat_vertices} vertices")
        if pg.stat_error >= 0:
            col.label(text=f"Vertex error ≤ {pg.stat_error:.2e}")
        if pg.stat_resolution and pg.stat_resolution != pg.resolution:
            col.label(text=f"Refined to resolution {pg.stat_resolution}")
        if pg.stat_detached > 0:
            warn = box.column()
            warn.alert = True
            warn.label(text=f"{pg.stat_detached} hidden crossings left (parts may be missing)", icon="ERROR")
            warn.operator(OBJECT_OT_polyprim_fix_hidden.bl_idname, icon="MODIFIER")
        elif pg.stat_hidden > 0:
            col.label(text=f"{pg.stat_hidden} hidden crossings next to the mesh (slivers under one step)")
        elif pg.stat_hidden == 0:
            col.label(text="No hidden crossings", icon="CHECKMARK")
        if pg.last_message:
            box.label(text=pg.last_message[:120], icon="INFO")


CLASSES = (
    OBJECT_OT_polyprim_term_pick,
    OBJECT_OT_polyprim_term_remove,
    OBJECT_OT_polyprim_term_set,
    OBJECT_OT_polyprim_fix_hidden,
    OBJECT_PT_polyprim,
)
