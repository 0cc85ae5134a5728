"""File ▸ Import ▸ POV-Ray polynomials (.pov, .inc), also by drag and drop (a ``FileHandler``).

An import has two stages. The core reads the file and plans what to create
(:func:`polyprims.importplan.plan_file`: parsing, bounds, names, exact coefficients, all in POV axes, no
Blender data); :func:`build` then creates one object per top-level item of the scene and meshes it.
Every ``poly``-family primitive (``poly``, ``cubic``, ``quartic``, ``quadric``, ``plane``, ``polynomial``,
and the spheres, tori and boxes the core reads as such) becomes a leaf object, and every CSG tree one
live boolean result that holds its operands packed (:mod:`operators.tree_objects`): one object and one
meshing per tree, whatever its size; ``object.polyprim_expand`` turns its operands into objects on
request (trees of at most ``expand_limit`` leaves are expanded at once), hidden and meshed only when
shown. POV axes become Blender axes through :mod:`operators.axes`. Pigment colours become simple
materials. Warnings go to the report area.

Nothing is left half-imported: any failure, in parsing (``file:line:col``), in building or in meshing,
removes every object, mesh, material and collection the import made and reports one message; an
internal error is reported as a bug naming the construct it happened at. Heavy imports mesh in the
background with the window manager's progress bar, and Esc cancels them (leaving nothing).
"""

import os

import bpy
from bpy.props import CollectionProperty, EnumProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from ..polyprims.errors import PolyprimsError
from ..polyprims.importplan import plan_file
from ..polyprims.limits import RESOLUTION_MAX, RESOLUTION_MIN
from .jobs import HEAVY_CELLS, WatchedJobs, start_job
from .object_shapes import MeshingError, estimated_cells
from .properties import NEW_ACCURACY_ITEMS, RESOLUTION_SOFT_MAX
from .remesh import remesh_object
from .session import SESSION
from .tree_objects import Created, ImportFailure, bug, top_objects

#: Trees of at most this many leaves have their operands expanded into objects at import.
EXPAND_LIMIT = 8


def build(
    context,
    plan,
    *,
    resolution,
    accuracy="GRID",
    collection=None,
    expand_limit=EXPAND_LIMIT,
    created=None,
    mesh=True,
):
    """Create the top-level objects of ``plan`` and mesh them (unless ``mesh`` is False); return them.

    ``accuracy`` is 'GRID' (mesh on a grid of ``resolution``) or an accuracy preset ('DRAFT', 'STANDARD',
    'FINE'), given to every top-level object; operands follow their top result.

    The second stage of an import: the only place that creates Blender data for it. When anything
    fails, everything made so far is removed again (``created``, a :class:`Created`, lists it) and the
    exception propagates: :class:`MeshingError` as it is, anything unexpected as an
    :class:`ImportFailure` naming the object and the construct of the scene it came from.
    """
    collection = collection or context.collection
    created = Created() if created is None else created
    try:
        with SESSION.paused():
            tops = top_objects(
                context, plan, resolution=resolution, collection=collection, created=created, expand_limit=expand_limit
            )
            if accuracy != "GRID":
                for obj in tops:
                    obj.polyprim.accuracy = accuracy
            if mesh:
                for obj, index in zip(tops, plan.top, strict=True):
                    mesh_top(obj, plan.items[index])
    except BaseException:
        created.remove()
        raise
    return tops


def mesh_top(obj, item):
    """Mesh one top-level object of an import; an unexpected error becomes an :class:`ImportFailure`."""
    try:
        remesh_object(obj, reason="import")
    except MeshingError:
        raise
    except Exception as exc:
        raise ImportFailure(f"internal error while meshing {obj.name} ({item.label or item.name}): {bug(exc)}") from exc


def import_pov(context, filepath, *, resolution=64, accuracy="GRID", include_path=(), expand_limit=EXPAND_LIMIT):
    """Import a POV file; return ``(top_objects, warnings)``. Raises PolyprimsError/OSError, creating nothing."""
    plan = plan_file(filepath, include_path=include_path)
    return build(context, plan, resolution=resolution, accuracy=accuracy, expand_limit=expand_limit), plan.warnings


def failure_message(path, exc):
    """Return the one message an import that failed with ``exc`` reports (always ending '(nothing imported)')."""
    if isinstance(exc, PolyprimsError):  # a syntax error names file:line:col itself
        text = str(exc)
    elif isinstance(exc, OSError):
        text = f"cannot read {path}: {exc.strerror or exc}"
    elif isinstance(exc, (MeshingError, ImportFailure)):
        text = f"{path}: {exc}"
    else:
        text = f"{path}: internal error: {bug(exc)}"
    return f"{text} (nothing imported)"


class IMPORT_SCENE_OT_polyprims_pov(WatchedJobs, bpy.types.Operator, ImportHelper):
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
    accuracy: EnumProperty(
        name="Accuracy",
        items=NEW_ACCURACY_ITEMS,
        default="GRID",
        description="Mesh the imported objects on a grid, or to the max deviation of an accuracy preset",
    )

    expand_limit: IntProperty(
        name="Expand Up To",
        min=0,
        default=EXPAND_LIMIT,
        description="CSG trees with at most this many primitives get their operands as objects at once "
        "(larger ones keep them packed in the result: Expand Operands)",
    )

    def paths(self):
        """Return the chosen files (several from the file browser, one from drag and drop)."""
        paths = [os.path.join(self.directory, f.name) for f in self.files if f.name] if self.files else []
        return paths or [self.filepath]

    def _create(self, context, *, mesh):
        """Plan and create every file's objects (meshed now when ``mesh``); return ``(created, tops, warnings)``.

        Raises what the first failing file raised, with its path, after removing everything.
        """
        created, tops, warnings = Created(), [], []
        for path in self.paths():
            try:
                plan = plan_file(path)
                objs = build(
                    context,
                    plan,
                    resolution=self.resolution,
                    accuracy=self.accuracy,
                    expand_limit=self.expand_limit,
                    created=created,
                    mesh=mesh,
                )
            except Exception as exc:
                created.remove()
                raise _Failed(failure_message(path, exc)) from exc
            tops.extend(zip(objs, [plan.items[i] for i in plan.top], strict=True))
            warnings.extend(plan.warnings)
        return created, tops, warnings

    def _finish(self, context, tops, warnings):
        for w in warnings:
            self.report({"WARNING"}, w)
        objs = [obj for obj, _ in tops]
        if not objs:
            self.report({"WARNING"}, "no polynomial objects found")
            return {"FINISHED"}
        for o in context.selected_objects:
            o.select_set(False)
        for o in objs:
            o.select_set(True)
        context.view_layer.objects.active = objs[0]
        self.report({"INFO"}, f"imported {len(objs)} object{'s' if len(objs) != 1 else ''}")
        return {"FINISHED"}

    def execute(self, context):
        """Import every chosen file: in the background with progress where there is a window (:meth:`start`)."""
        return self.start(context)

    def run_now(self, context):
        """Import every chosen file now; a failure anywhere imports nothing and stops with one message."""
        try:
            _created, tops, warnings = self._create(context, mesh=True)
        except _Failed as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self._finish(context, tops, warnings)

    def invoke(self, context, event):
        """Import a dropped file at once, else open the file browser."""
        if self.filepath and not self.files:  # drag and drop gives the path
            return self.start(context)
        return ImportHelper.invoke(self, context, event)

    def start(self, context):
        """Create the objects, mesh the light ones now and the heavy ones in the background (Esc cancels)."""
        if context.window is None:  # headless: no modal handler can exist
            return self.run_now(context)
        try:
            self._created, tops, self._warnings = self._create(context, mesh=False)
            self._tops = tops
            heavy = []
            with SESSION.paused():
                for obj, item in tops:
                    if estimated_cells(obj) > HEAVY_CELLS:
                        heavy.append(start_job(obj, "import").name)
                    else:
                        mesh_top(obj, item)
        except _Failed as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        except Exception as exc:
            self._abort()
            self.report({"ERROR"}, failure_message(self.paths()[0], exc))
            return {"CANCELLED"}
        if not heavy:
            return self._finish(context, tops, self._warnings)
        return self.watch(context, heavy, f"Importing: meshing {', '.join(heavy)} … Esc to cancel")

    def _abort(self):
        self.cancel_jobs()
        self._created.remove()

    def modal(self, context, event):
        """Update the progress on the timer; Esc removes everything; report when the meshes are written."""
        if event.type == "ESC":
            self._abort()
            self.unwatch(context)
            self.report({"WARNING"}, "import cancelled (nothing imported)")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        if self.slowest(context) is not None:
            return {"RUNNING_MODAL"}
        self.unwatch(context)
        errors = self.job_errors()
        if errors:
            self._names = ()
            self._created.remove()
            self.report({"ERROR"}, f"{self.paths()[0]}: {'; '.join(errors)} (nothing imported)")
            return {"CANCELLED"}
        return self._finish(context, self._tops, self._warnings)


class _Failed(Exception):
    """An import that failed; the message is the one to report."""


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
