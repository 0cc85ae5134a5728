"""The polyprims demo: import the example POV-Ray scene(s) into headless Blender, save a .blend, render it.

Run with ``make demo`` (or ``.venv/bin/python tools/demo.py``). Stages:

1. start Blender (the bpy module) and register the add-on from this repository;
2. import ``examples/*.pov`` with the add-on's own operator ``bpy.ops.import_scene.polyprims_pov``, which
   parses the files and meshes every primitive and CSG result;
3. add a camera (POV's camera of the showcase, converted to Blender axes), lights and a world colour;
4. save ``out/demo.blend``;
5. render ``out/demo.png`` with Cycles on the CPU (small size and sample count: seconds, not minutes).

It prints where the files are and what each stage cost. Options: ``--width``, ``--samples``, ``--resolution``
(meshing resolution, passed to the import operator when it has that option), ``--out``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: The showcase's POV camera (location, look_at, horizontal angle in degrees), in POV coordinates.
POV_CAMERA = ((0.0, 3.4, -7.6), (0.0, 0.1, 0.3), 58.0)


class Stages:
    """Collects (stage, seconds, note) rows and prints them as a table."""

    def __init__(self):
        self.rows = []
        self._t = time.perf_counter()

    def done(self, name: str, note: str = "") -> None:
        now = time.perf_counter()
        self.rows.append((name, now - self._t, note))
        print(f"demo: {name}: {now - self._t:.2f} s {note}".rstrip(), flush=True)
        self._t = now

    def table(self) -> str:
        width = max(len(r[0]) for r in self.rows)
        lines = [f"  {name:<{width}}  {sec:7.2f} s  {note}".rstrip() for name, sec, note in self.rows]
        lines.append(f"  {'total':<{width}}  {sum(r[1] for r in self.rows):7.2f} s")
        return "\n".join(lines)


def register_addon():
    """Import this repository as a Blender add-on package and register it; returns the package.

    The repository folder may have any name, so it is reached through a symlink with a fixed package name
    (``polyprims_addon``), the way Blender would import it under ``bl_ext.<repo>.polyprims``.
    """
    import importlib

    link_dir = Path(tempfile.mkdtemp(prefix="polyprims-demo-"))
    (link_dir / "polyprims_addon").symlink_to(ROOT, target_is_directory=True)
    sys.path.insert(0, str(link_dir))
    addon = importlib.import_module("polyprims_addon")
    addon.register()
    return addon


def pov_to_blender(point):
    """Convert a POV point to Blender axes with the add-on's own conversion (``operators/axes.py``).

    POV-Ray is left-handed with y up, Blender right-handed with z up; the add-on maps POV (x, y, z) to
    Blender (x, z, y) in that one module. Needs :func:`register_addon` first.
    """
    from mathutils import Vector
    from polyprims_addon.operators import axes

    return Vector(axes.pov_to_blender_points(point).tolist())


def import_examples(bpy, files, *, resolution):
    """Run the add-on's import operator on each file; returns the objects it created."""
    if not hasattr(bpy.types, "IMPORT_SCENE_OT_polyprims_pov"):
        raise SystemExit("demo: the add-on has no import operator (bpy.ops.import_scene.polyprims_pov) yet")
    props = {p.identifier for p in bpy.ops.import_scene.polyprims_pov.get_rna_type().properties}
    before = set(bpy.data.objects)
    for path in files:
        kwargs = {"filepath": str(path)}
        if resolution is not None and "resolution" in props:
            kwargs["resolution"] = resolution
        result = bpy.ops.import_scene.polyprims_pov(**kwargs)
        if result != {"FINISHED"}:
            raise SystemExit(f"demo: importing {path} returned {result}")
    return [ob for ob in bpy.data.objects if ob not in before]


def setup_scene(bpy, *, width, height, samples):
    """Camera from the POV scene, a sun and an area light, a sky-coloured world, Cycles on the CPU."""
    from mathutils import Vector

    scene = bpy.context.scene
    location, look_at, angle = POV_CAMERA
    cam_data = bpy.data.cameras.new("Camera")
    cam_data.sensor_fit = "HORIZONTAL"
    cam_data.angle = math.radians(angle)
    cam = bpy.data.objects.new("Camera", cam_data)
    scene.collection.objects.link(cam)
    cam.location = pov_to_blender(location)
    direction = pov_to_blender(look_at) - cam.location
    cam.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam

    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", type="SUN"))
    sun.data.energy = 2.2
    sun.data.angle = math.radians(8.0)
    sun.rotation_euler = (math.radians(40.0), math.radians(-25.0), math.radians(-30.0))
    scene.collection.objects.link(sun)
    fill = bpy.data.objects.new("Fill", bpy.data.lights.new("Fill", type="AREA"))
    fill.data.energy = 250.0
    fill.data.size = 4.0
    fill.location = (7.0, -4.0, 5.0)
    fill.rotation_euler = (Vector((0.0, 0.0, 0.0)) - fill.location).to_track_quat("-Z", "Y").to_euler()
    scene.collection.objects.link(fill)

    world = bpy.data.worlds.new("World")
    if world.node_tree is None:  # Blender < 5 makes worlds without nodes; 5.x always has them
        world.use_nodes = True
    background = world.node_tree.nodes.get("Background")
    if background is not None:
        background.inputs["Color"].default_value = (0.58, 0.66, 0.80, 1.0)
        background.inputs["Strength"].default_value = 0.5
    scene.world = world

    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_adaptive_sampling = True
    scene.cycles.max_bounces = 4
    scene.render.resolution_x = width
    scene.render.resolution_y = height
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    try:
        scene.view_settings.look = "AgX - Punchy"
    except TypeError:  # older colour management without AgX looks
        pass
    try:
        scene.cycles.use_denoising = True
        scene.cycles.denoiser = "OPENIMAGEDENOISE"
    except (AttributeError, TypeError):
        scene.cycles.use_denoising = False


def mesh_figures(objects):
    """Vertex and triangle counts of the rendered mesh objects among ``objects`` (hidden CSG operands left out)."""
    verts = tris = 0
    for ob in objects:
        if ob.type == "MESH" and not ob.hide_render:
            verts += len(ob.data.vertices)
            tris += sum(len(p.vertices) - 2 for p in ob.data.polygons)
    return verts, tris


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Import examples/*.pov, save a .blend and render it.")
    parser.add_argument("--out", type=Path, default=ROOT / "out")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--samples", type=int, default=24)
    parser.add_argument("--resolution", type=int, default=None, help="meshing resolution for the importer")
    parser.add_argument("--no-render", action="store_true")
    parser.add_argument("files", nargs="*", type=Path, help="POV files (default: examples/*.pov)")
    args = parser.parse_args(argv)
    files = args.files or sorted((ROOT / "examples").glob("*.pov"))
    args.out.mkdir(parents=True, exist_ok=True)
    blend = (args.out / "demo.blend").resolve()
    png = (args.out / "demo.png").resolve()

    stages = Stages()
    # Keep the demo away from the user's own Blender preferences and extensions.
    os.environ.setdefault("BLENDER_USER_RESOURCES", str((args.out / "blender_user").resolve()))
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    register_addon()
    stages.done("start Blender + register add-on", f"(Blender {bpy.app.version_string})")

    objects = import_examples(bpy, files, resolution=args.resolution)
    verts, tris = mesh_figures(objects)
    shown = sum(1 for ob in objects if not ob.hide_render)
    stages.done(
        "import + mesh",
        f"({len(files)} file(s), {len(objects)} objects of which {shown} rendered: {tris} triangles, {verts} vertices)",
    )

    height = round(args.width * 9 / 16)
    setup_scene(bpy, width=args.width, height=height, samples=args.samples)
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    stages.done("scene set-up + save .blend")

    if not args.no_render:
        bpy.context.scene.render.filepath = str(png)
        bpy.ops.render.render(write_still=True)
        stages.done("render (Cycles, CPU)", f"({args.width}x{height}, {args.samples} samples)")

    print("\ndemo: stages\n" + stages.table())
    print(f"\ndemo: files\n  {blend}" + ("" if args.no_render else f"\n  {png}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
