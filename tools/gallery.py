"""The README gallery: Cycles renders of polyprims presets and of one boolean result, made with the add-on.

Run with ``make gallery`` (or ``.venv/bin/python tools/gallery.py``). In headless Blender (the bpy module)
it registers the add-on from this repository, adds each preset with the add-on's own operator
``bpy.ops.mesh.primitive_polyprim_add(preset=...)``, makes a sphere minus a torus with
``bpy.ops.object.polyprim_boolean(operation='DIFFERENCE')``, and renders every object on its own with
Cycles on the CPU to ``docs/gallery/<name>.png``: one Principled BSDF colour per object, a camera
fitted to the object's vertices, the lights of ``tools/demo.py`` and a neutral grey world and floor.

It prints what each picture cost (adding and meshing, rendering, triangles, file size) and, at the end, a
markdown table of the pictures with the presets' equations (``Polynomial.equation()``) for README.md.
Options: ``--width``/``--height``, ``--samples``, ``--resolution`` (meshing), ``--out``, ``--only NAME``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

from demo import ROOT, mesh_figures, register_addon, setup_scene

#: (file name, preset id or None for the boolean, base colour (linear RGB), caption, options): options may
#: hold ``inverse`` (render the complement, as POV's ``inverse``), ``ball`` (intersect with a ball of this radius),
#: ``view`` (overrides :data:`VIEW`) and ``note`` (added to the README caption).
ITEMS = (
    ("torus", "TORUS", (0.80, 0.32, 0.10), "Torus", {}),
    ("roman", "ROMAN", (0.12, 0.38, 0.80), "Steiner's Roman surface", {}),
    ("kummer", "KUMMER", (0.55, 0.12, 0.60), "Kummer quartic (16 nodes)", {}),
    (
        "barth",
        "BARTH",
        (0.10, 0.55, 0.45),
        "Barth sextic (65 nodes)",
        {"inverse": True, "note": "inverse: the bounded solid where the polynomial is positive"},
    ),
    (
        "clebsch",
        "CLEBSCH",
        (0.85, 0.62, 0.10),
        "Clebsch diagonal cubic",
        {"inverse": True, "ball": 1.1, "note": "inverse, intersected with a ball of radius 1.1 (`polyprim_boolean`)"},
    ),
    ("heart", "HEART", (0.75, 0.04, 0.08), "Taubin's heart", {}),
    ("csg", None, (0.30, 0.45, 0.70), "Sphere minus torus", {}),
)

#: Direction from the object's centre to the camera, in Blender axes (z up): front right, a little above.
VIEW = (0.62, -1.0, 0.75)

#: Grey of the world and the floor (linear RGB).
NEUTRAL = (0.42, 0.42, 0.42, 1.0)


def principled_material(bpy, name, colour, *, roughness=0.35):
    """Make a node material with a Principled BSDF of base colour ``colour`` (linear RGB)."""
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:  # Blender < 5 makes materials without nodes
        mat.use_nodes = True
    bsdf = mat.node_tree.nodes.get("Principled BSDF")
    bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    mat.diffuse_color = (*colour, 1.0)
    return mat


def add_preset(bpy, preset, *, resolution):
    """Add ``preset`` with the add-on's operator; returns the new (meshed) object."""
    before = set(bpy.data.objects)
    result = bpy.ops.mesh.primitive_polyprim_add(preset=preset, resolution=resolution)
    if result != {"FINISHED"}:
        raise SystemExit(f"gallery: adding preset {preset} returned {result}")
    (obj,) = set(bpy.data.objects) - before
    return obj


def boolean(bpy, first, second, operation):
    """``first`` (operation) ``second`` with ``object.polyprim_boolean``, ``first`` active; returns the result."""
    bpy.context.view_layer.update()
    before = set(bpy.data.objects)
    with bpy.context.temp_override(active_object=first, selected_objects=[first, second]):
        result = bpy.ops.object.polyprim_boolean(operation=operation)
    if result != {"FINISHED"}:
        raise SystemExit(f"gallery: the boolean {operation} returned {result}")
    (obj,) = set(bpy.data.objects) - before
    return obj


def add_item(bpy, preset, options, *, resolution, remesh):
    """Add the object of one gallery item: a preset, optionally inverted or cut to a ball, or the sphere minus torus."""
    if preset is None:
        sphere = add_preset(bpy, "SPHERE", resolution=resolution)
        torus = add_preset(bpy, "TORUS", resolution=resolution)
        torus.rotation_euler = (math.radians(90.0), 0.0, math.radians(-30.0))  # a vertical groove, facing us
        return boolean(bpy, sphere, torus, "DIFFERENCE")
    obj = add_preset(bpy, preset, resolution=resolution)
    if options.get("inverse"):
        obj.polyprim.inverse = True
        remesh.remesh_object(obj, reason="gallery")
    if "ball" in options:
        ball = add_preset(bpy, "SPHERE", resolution=resolution)
        ball.scale = (options["ball"],) * 3
        obj = boolean(bpy, obj, ball, "INTERSECT")
    return obj


def world_points(obj):
    """Return the object's vertices in world coordinates, as one flat list (what ``camera_fit_coords`` takes)."""
    import numpy as np

    me = obj.data
    co = np.empty(len(me.vertices) * 3, dtype=np.float64)
    me.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    m = np.array(obj.matrix_world)
    return co @ m[:3, :3].T + m[:3, 3]


def frame_camera(bpy, cam, points, *, view=VIEW, margin=1.3):
    """Aim ``cam`` along ``view`` at the points' centre and move it so all of them fit with ``margin``."""
    from mathutils import Vector

    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = (lo + hi) / 2
    direction = -Vector(view).normalized()
    cam.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    bpy.context.view_layer.update()
    padded = centre + (points - centre) * margin
    depsgraph = bpy.context.evaluated_depsgraph_get()
    location, _scale = cam.camera_fit_coords(depsgraph, padded.ravel().tolist())
    cam.location = location
    return lo, hi


def neutral_world_and_floor(bpy):
    """Grey world light and a large grey floor plane (moved under each object before its render)."""
    world = bpy.context.scene.world
    background = world.node_tree.nodes.get("Background")
    background.inputs["Color"].default_value = NEUTRAL
    background.inputs["Strength"].default_value = 0.8
    me = bpy.data.meshes.new("Floor")
    s = 60.0
    me.from_pydata([(-s, -s, 0.0), (s, -s, 0.0), (s, s, 0.0), (-s, s, 0.0)], [], [(0, 1, 2, 3)])
    floor = bpy.data.objects.new("Floor", me)
    floor.data.materials.append(principled_material(bpy, "Floor", NEUTRAL[:3], roughness=0.8))
    bpy.context.scene.collection.objects.link(floor)
    return floor


def markdown(items, presets_module):
    """Return the README table: picture, surface and its equation (``Polynomial.equation()``) per row."""
    lines = ["| | Surface | Equation (POV axes, inside where negative) |", "|---|---|---|"]
    for name, preset, _colour, caption, options in items:
        img = f'<img src="docs/gallery/{name}.png" width="240" alt="{caption}">'
        if preset is None:
            eq = (
                "x² + y² + z² − 1 = 0 minus the torus above turned 90° about x: "
                "`object.polyprim_boolean(operation='DIFFERENCE')`, meshed by manifold3d"
            )
            lines.append(f"| {img} | **{caption}** (presets `SPHERE`, `TORUS`) | {eq} |")
        else:
            p = presets_module.get(preset)
            note = f"<br>({options['note']})" if "note" in options else ""
            lines.append(f"| {img} | **{caption}** (preset `{preset}`) | {p.polynomial.equation(digits=4)}{note} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Render the README gallery to docs/gallery/*.png.")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "gallery")
    parser.add_argument("--width", type=int, default=400)
    parser.add_argument("--height", type=int, default=300)
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--resolution", type=int, default=96, help="meshing resolution of the add operator")
    parser.add_argument("--only", action="append", default=None, help="render only this item (repeatable)")
    args = parser.parse_args(argv)
    items = [it for it in ITEMS if args.only is None or it[0] in args.only]
    if not items:
        raise SystemExit(f"gallery: --only must name some of {', '.join(it[0] for it in ITEMS)}")
    args.out.mkdir(parents=True, exist_ok=True)

    t_start = time.perf_counter()
    os.environ.setdefault("BLENDER_USER_RESOURCES", str((ROOT / "out" / "blender_user").resolve()))
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon = register_addon()
    presets_module = sys.modules[addon.__name__ + ".polyprims.presets"]
    remesh = sys.modules[addon.__name__ + ".operators.remesh"]
    setup_scene(bpy, width=args.width, height=args.height, samples=args.samples)
    scene = bpy.context.scene
    scene.cycles.use_adaptive_sampling = False  # a fixed, small count: the denoiser does the rest
    floor = neutral_world_and_floor(bpy)
    print(
        f"gallery: Blender {bpy.app.version_string}, set-up {time.perf_counter() - t_start:.2f} s, "
        f"denoising {'on' if scene.cycles.use_denoising else 'off'}",
        flush=True,
    )

    made = []
    for name, preset, colour, _caption, options in items:
        t0 = time.perf_counter()
        obj = add_item(bpy, preset, options, resolution=args.resolution, remesh=remesh)
        obj.data.materials.clear()
        obj.data.materials.append(principled_material(bpy, name, colour))
        t_mesh = time.perf_counter() - t0
        made.append(obj)
        for other in made:
            other.hide_render = other is not obj
        lo, hi = frame_camera(bpy, scene.camera, world_points(obj), view=options.get("view", VIEW))
        floor.location = (0.0, 0.0, lo[2])
        png = (args.out / f"{name}.png").resolve()
        scene.render.filepath = str(png)
        t1 = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        t_render = time.perf_counter() - t1
        verts, tris = mesh_figures([obj])
        print(
            f"gallery: {name:8s} add+mesh {t_mesh:6.2f} s  render {t_render:6.2f} s  "
            f"{tris:7d} triangles  {png.stat().st_size / 1024:6.1f} KB  {png}",
            flush=True,
        )

    print(
        f"\ngallery: {len(items)} picture(s) in {time.perf_counter() - t_start:.1f} s "
        f"({args.width}x{args.height}, {args.samples} samples)\n"
    )
    print(markdown(items, presets_module))
    return 0


if __name__ == "__main__":
    sys.exit(main())
