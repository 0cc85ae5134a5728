"""File ▸ Import ▸ POV-Ray polynomials (.pov, .inc), also by drag and drop (a ``FileHandler``).

The core parses the file (``polyprims.pov.load``); this module turns its shapes into polyprim objects:
every ``poly``-family primitive (``poly``, ``cubic``, ``quartic``, ``quadric``, ``plane``,
``polynomial``, and the spheres, tori and boxes the core reads as such) becomes a leaf object, and
every CSG tree a live boolean result whose operands are kept, hidden and editable. POV axes become
Blender axes through :mod:`operators.axes` (transforms, bounds). Objects are named after their
``#declare`` name where the file gives one. Pigment colours become simple materials. Warnings go
to the report area. A parse error imports nothing and reports ``file:line:col``.

Bounds. A Blender polyprim always has a finite box. It comes from, in this order: a ``box``
``intersection``-ed with the primitive (how the exporter writes the box), its ``clipped_by`` and
``bounded_by`` shapes (taken to the primitive's own axes), its known local box (spheres, tori,
padded by 2 %), or the finite bounds of the enclosing CSG; failing all, a default cube with a warning.
A ``clipped_by`` that is not a box is replaced by its bounding box (with a warning): Blender meshes
are closed, cut by the box.
"""

import os

import bpy
import numpy as np
from bpy.props import CollectionProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..polyprims import pov as pov_io
from ..polyprims.errors import PolyprimsError
from ..polyprims.limits import RESOLUTION_MAX, RESOLUTION_MIN
from ..polyprims.shapes import CSG, Poly
from . import axes
from .add_menu import new_polyprim_object
from .boolean import make_result
from .object_shapes import OPS, MeshingError, transform_bounds
from .properties import RESOLUTION_SOFT_MAX
from .remesh import remesh_object
from .session import SESSION

POV_INCLUDE_DIRS = ("/usr/share/povray-3.7/include", "/usr/share/povray/include", "/usr/local/share/povray/include")
DEFAULT_HALF_SIZE = 2.0
KINDS = {
    "poly": "POLY",
    "cubic": "CUBIC",
    "quartic": "QUARTIC",
    "quadric": "QUADRIC",
    "plane": "PLANE",
    "polynomial": "POLY",
}
CSG_OPS = {op: name for name, op in OPS.items()}  # core operation -> Blender enum


# ---------------------------------------------------------------------------------------------- boxes
def planes_box(shape):
    """``(lo, hi)`` when ``shape`` is an intersection of axis-aligned planes bounding a box, else None.

    ``shape`` is in the frame the box should be read in (its leaves' transforms are applied here).
    """
    if not (isinstance(shape, CSG) and shape.op == "intersection" and not shape.inverse and shape.children):
        return None
    lo, hi = np.full(3, -np.inf), np.full(3, np.inf)
    for c in shape.children:
        if not isinstance(c, Poly) or c.inverse or c.clipped_by or c.polynomial.degree != 1:
            return None
        w = c.world_polynomial().padded(1).coeffs
        n = np.array([w[1, 0, 0], w[0, 1, 0], w[0, 0, 1]])
        axis = int(np.argmax(np.abs(n)))
        if np.sum(np.abs(n)) - abs(n[axis]) > 1e-12 * abs(n[axis]):
            return None
        bound = -w[0, 0, 0] / n[axis]
        if n[axis] > 0:
            hi[axis] = min(hi[axis], bound)
        else:
            lo[axis] = max(lo[axis], bound)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        return None
    return lo, hi


def _intersect(a, b):
    if a is None:
        return b
    if b is None:
        return a
    return np.maximum(a[0], b[0]), np.minimum(a[1], b[1])


def _local(shape, inv):
    return shape.transformed(inv)


def leaf_box(leaf, *, extra=(), warnings, label):
    """Bounds of a leaf in its own POV object axes, or None (see the module docstring for the order)."""
    inv = np.linalg.inv(leaf.transform)
    box = None
    for c in list(extra) + list(leaf.clipped_by) + ([leaf.bounded_by] if leaf.bounded_by is not None else []):
        local = _local(c, inv)
        b = planes_box(local)
        if b is None:
            fb = local.finite_bounds()
            if fb is not None:
                b = (np.asarray(fb[0], float), np.asarray(fb[1], float))
                if c in leaf.clipped_by:
                    warnings.append(f"{label}: clipped_by is not a box; its bounding box becomes the bounds")
        box = _intersect(box, b)
    if box is None and leaf.local_bounds is not None and not leaf.inverse:
        lo, hi = (np.asarray(v, float) for v in leaf.local_bounds)
        pad = 0.02 * (hi - lo)
        box = lo - pad, hi + pad
    return box


def world_to_local_box(box, transform):
    """Axis-aligned box, in a leaf's object axes, around a world box."""
    if box is None:
        return None
    return transform_bounds((tuple(box[0]), tuple(box[1])), np.linalg.inv(transform))


# ---------------------------------------------------------------------------------------------- plan
class Plan:
    """What an import will create, computed before any Blender data is touched."""

    def __init__(self, scene, *, filename, local_names=()):
        self.warnings = list(scene.warnings)
        self.items = []  # ("leaf", spec) or ("csg", spec), children before parents
        self.top = []
        self.filename = filename
        self.local_names = set(local_names)
        self._declared = self._signatures(scene.declared)
        for shape in scene.objects:
            self.top.append(self.add(shape, outer_box=None, path=[]))

    @staticmethod
    def _signatures(declared):
        exact, loose = {}, {}
        for name, shape in declared.items():
            try:
                exact.setdefault(pov_io.dumps(shape), name)
            except PolyprimsError:
                pass
            loose.setdefault(Plan._loose(shape), name)
        return exact, loose

    @staticmethod
    def _loose(shape):
        leaves = [shape] if isinstance(shape, Poly) else shape.leaves()
        return tuple((leaf.kind, leaf.polynomial.key(), leaf.inverse) for leaf in leaves)

    def name_of(self, shape, fallback):
        """The object name for ``shape``: its own, a matching ``#declare`` name, or ``fallback``."""
        if shape.name:
            return shape.name
        exact, loose = self._declared
        try:
            text = pov_io.dumps(shape)
        except PolyprimsError:
            text = None
        if text in exact:
            return exact[text]
        # The same primitive moved or scaled: named after a declaration of this file, or of an include
        # when it is no generic primitive (so a sphere is not called after shapes.inc's Ellipsoid).
        name = loose.get(self._loose(shape))
        generic = getattr(shape, "source", None) is not None
        if name is not None and (name in self.local_names or not generic):
            return name
        return fallback

    def add(self, shape, *, outer_box, path):
        """Plan ``shape`` (world axes); returns the index of its item."""
        label = "/".join(path + [shape.name or type(shape).__name__.lower()])
        fb = shape.finite_bounds()
        own = None if fb is None else (np.asarray(fb[0], float), np.asarray(fb[1], float))
        outer = _intersect(outer_box, own) if own is not None else outer_box
        if isinstance(shape, Poly):
            return self.add_leaf(shape, extra=(), outer_box=outer, label=label)
        leafy = self.boxed_leaf(shape)
        if leafy is not None:
            leaf, box_shape_ = leafy
            return self.add_leaf(leaf, extra=(box_shape_,), outer_box=outer, label=label, naming=shape)
        if shape.clipped_by:
            self.warnings.append(f"{label}: clipped_by on a CSG is ignored (its operands keep their bounds)")
        if shape.inverse:
            self.warnings.append(f"{label}: inverse on a CSG is not supported; imported without it")
        children = [self.add(c, outer_box=outer, path=path + [shape.op]) for c in shape.children]
        name = self.name_of(shape, shape.op.title())
        self.items.append(
            ("csg", {"op": CSG_OPS[shape.op], "children": children, "name": name, "pigment": shape.pigment})
        )
        return len(self.items) - 1

    @staticmethod
    def boxed_leaf(shape):
        """``(leaf, box)`` when ``shape`` is ``intersection { primitive, box or planes }`` (one primitive and
        planes closing a box in the primitive's axes; a bare box counts with its first plane as primitive),
        else None. Such a solid is exactly one polyprim leaf with bounds.
        """
        if shape.op != "intersection" or shape.inverse or not shape.children:
            return None

        def is_box(c):
            return (
                isinstance(c, CSG)
                and c.op == "intersection"
                and not c.inverse
                and not c.clipped_by
                and c.children
                and all(
                    isinstance(p, Poly) and p.polynomial.degree == 1 and not p.inverse and not p.clipped_by
                    for p in c.children
                )
            )

        bare = [c for c in shape.children if isinstance(c, Poly)]
        boxes = [c for c in shape.children if is_box(c)]
        if len(bare) + len(boxes) != len(shape.children):
            return None
        candidates = sorted(bare, key=lambda c: c.polynomial.degree == 1)  # a non-plane primitive first
        if not bare and len(boxes) == 1:
            candidates = [boxes[0].children[0]]  # a bare box: its first plane, cut by the box itself
        for leaf in candidates:
            planes = [p for b in boxes for p in b.children] + [p for p in bare if p is not leaf]
            if not planes or any(p.polynomial.degree != 1 or p.inverse or p.clipped_by for p in planes):
                continue
            box = CSG("intersection", [p.copy() for p in planes])
            if planes_box(box.transformed(np.linalg.inv(leaf.transform))) is None:
                continue
            leaf = leaf.copy()
            leaf.clipped_by = leaf.clipped_by + shape.clipped_by
            leaf.pigment = leaf.pigment or shape.pigment
            if not bare:
                leaf.source = "box"
            return leaf, box
        return None

    def add_leaf(self, leaf, *, extra, outer_box, label, naming=None):
        """Plan one leaf object (bounds, kind, exact coefficients, Blender matrix); returns its index."""
        box = leaf_box(leaf, extra=extra, warnings=self.warnings, label=label)
        if box is None and outer_box is not None:
            box = world_to_local_box(outer_box, leaf.transform)
        if box is None:
            h = DEFAULT_HALF_SIZE
            box = (np.full(3, -h), np.full(3, h))
            self.warnings.append(
                f"{label}: no finite bounds in the file; meshed in a cube of half size {h:g} "
                f"(edit Bounds in the object's POV Polynomial panel)"
            )
        kind = KINDS[leaf.kind]
        if kind == "PLANE":
            normal, d = leaf.polynomial.to_plane()
            coefficients, order = [*normal, -d], 1
        elif kind == "QUADRIC":
            coefficients, order = leaf.polynomial.padded(2).to_pov_vector(), 2
        else:
            coefficients, order = leaf.polynomial.to_pov_vector(), leaf.polynomial.order
            if kind == "POLY" and order < 2:
                coefficients, order = leaf.polynomial.padded(2).to_pov_vector(), 2
        name = self.name_of(naming or leaf, (leaf.source or leaf.kind).title())
        self.items.append(
            (
                "leaf",
                {
                    "kind": kind,
                    "order": order,
                    "coefficients": coefficients,
                    "name": name,
                    "bounds": (tuple(float(v) for v in box[0]), tuple(float(v) for v in box[1])),
                    "matrix": axes.pov_to_blender_matrix(leaf.transform),
                    "inverse": leaf.inverse,
                    "sturm": leaf.sturm,
                    "pigment": leaf.pigment,
                },
            )
        )
        return len(self.items) - 1


# ---------------------------------------------------------------------------------------------- create
def material_for(pigment, cache):
    """A simple material of a POV pigment ``(r, g, b, filter, transmit)`` (one per distinct colour)."""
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
    """Create the planned objects (hidden operands, visible top level) and mesh them; returns the top objects."""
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

    for index, (what, spec) in enumerate(plan.items):
        if what == "leaf":
            obj = new_polyprim_object(
                context,
                spec["name"],
                kind=spec["kind"],
                coefficients=spec["coefficients"],
                order=spec["order"],
                bounds_pov=spec["bounds"],
                link=False,
                settings={"resolution": resolution, "inverse": spec["inverse"], "sturm": spec["sturm"]},
            )
            collection.objects.link(obj)
            obj.matrix_world = mathutils.Matrix(spec["matrix"].tolist())
            created.append(obj)
        else:
            operands = [objects[c] for c in spec["children"]]
            context.view_layer.update()
            obj = make_result(context, spec["op"], operands, name=spec["name"], link_to=collection)
            obj.polyprim.resolution = resolution
            created.append(obj)
        if spec["pigment"] is not None:
            obj.data.materials.append(material_for(spec["pigment"], materials))
        objects[index] = obj
    context.view_layer.update()


def import_pov(context, filepath, *, resolution=64, include_path=()):
    """Import a POV file; returns ``(top_objects, warnings)``. Raises PolyprimsError/OSError, creating nothing."""
    dirs = [os.path.dirname(os.path.abspath(filepath)), *include_path]
    dirs += [d for d in POV_INCLUDE_DIRS if os.path.isdir(d)]
    scene = pov_io.load(filepath, include_path=dirs)
    here = os.path.abspath(filepath)
    local_names = [name for name, path in scene.declared_in.items() if os.path.abspath(path) == here]
    plan = Plan(scene, filename=filepath, local_names=local_names)
    return build(context, plan, resolution=resolution), plan.warnings


class IMPORT_SCENE_OT_polyprims_pov(bpy.types.Operator, ImportHelper):
    """Import POV-Ray polynomial primitives (poly, cubic, quartic, quadric, plane, polynomial) and their CSG"""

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
