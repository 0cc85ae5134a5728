"""Benchmark: importing CSG-heavy POV-Ray scenes into Blender, against the core's load plus mesh of the same objects.

For each scene, side by side in one Blender process and alternating (the machine is shared, so each
pair is measured back to back and the spread of the ratios is reported):

- core: ``polyprims.load`` and ``polyprims.mesh`` of every top-level object at the same resolution (the
  scene box of :func:`polyprims.extents.scene_box` for the infinite ones), the leaf cache cleared first;
- import: ``bpy.ops.import_scene.polyprims_pov`` into an empty file (parse, plan, create the objects,
  mesh the shown ones, write the meshes), the leaf cache cleared first;

the two in turn, which one runs first alternating from pair to pair.

Scenes: POV-Ray's CSG-heavy distribution scenes that the parser reads (``advanced/chess2.pov``, a
510-leaf union of pieces; ``advanced/lamppost.pov``; ``incdemo/woods/woods2.pov``) and a generated
scene, a union of 500 primitives nested four levels deep (``tests/test_blender_import.py``'s). Target:
the import at most 1.3x the core.

``--before DIR`` also times ``mesh_tree`` on chess2's union of pieces with the tree in ``DIR`` (an
exported older commit) against this one, alternating, each in its own process.

Run: ``.venv/bin/python bench/bench_import.py [--repeat N] [--resolution R] [--quick] [--before DIR]``;
writes ``bench/results/import.md``. Not run by the tests.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENES = Path("/usr/share/povray-3.7/scenes")
DISTRIBUTION = ("advanced/chess2.pov", "advanced/lamppost.pov", "incdemo/woods/woods2.pov")


def load_addon():
    """Import the repository as the add-on package ``polyprims_addon`` and register it."""
    link_dir = tempfile.mkdtemp(prefix="polyprims_bench_")
    os.symlink(ROOT, os.path.join(link_dir, "polyprims_addon"))
    sys.path.insert(0, link_dir)
    sys.path.insert(0, str(ROOT / "tests"))
    import bpy  # noqa: F401
    import polyprims_addon

    bpy.ops.wm.read_homefile(use_empty=True)
    polyprims_addon.register()
    return polyprims_addon


def generated_scene(folder):
    """Write the generated 500-primitive scene and return its path."""
    from test_blender_import import PIECE

    path = Path(folder) / "generated_500.pov"
    path.write_text(PIECE)
    return path


def time_core(path, resolution):
    """Seconds for the core's load and mesh of every top-level object of ``path`` (cold leaf cache)."""
    from polyprims_addon import polyprims as core
    from polyprims_addon.polyprims.extents import finite_box, scene_box
    from polyprims_addon.polyprims.meshing.leafcache import default_cache

    default_cache.clear()
    t0 = time.perf_counter()
    scene = core.load(path)
    box = scene_box(scene.objects)
    for shape in scene.objects:
        bounds = None if finite_box(shape) is not None else (box.lo, box.hi)
        core.mesh(shape, bounds=bounds, resolution=resolution)
    return time.perf_counter() - t0


def time_import(path, resolution):
    """Seconds for the import operator on an empty file (cold leaf cache); also the objects it made."""
    import bpy
    from polyprims_addon.polyprims.meshing.leafcache import default_cache

    for blocks in (bpy.data.objects, bpy.data.meshes, bpy.data.materials):
        for block in list(blocks):
            blocks.remove(block)
    default_cache.clear()
    t0 = time.perf_counter()
    result = bpy.ops.import_scene.polyprims_pov(filepath=str(path), resolution=resolution)
    seconds = time.perf_counter() - t0
    assert result == {"FINISHED"}, result
    shown = sum(not o.hide_get() for o in bpy.data.objects)
    return seconds, len(bpy.data.objects), shown


def run_cases(cases, resolution, repeat):
    from polyprims_addon.polyprims.importplan import LeafItem, plan_file

    rows = []
    for label, path in cases:
        plan = plan_file(path)
        leaves = sum(isinstance(i, LeafItem) for i in plan.items)
        core_s, import_s, ratios = [], [], []
        for k in range(repeat):  # the order alternates too: neither side always runs first
            if k % 2:
                b, n_objects, shown = time_import(path, resolution)
                c = time_core(path, resolution)
            else:
                c = time_core(path, resolution)
                b, n_objects, shown = time_import(path, resolution)
            core_s.append(c)
            import_s.append(b)
            ratios.append(b / c)
        row = dict(
            label=label,
            leaves=leaves,
            top=len(plan.top),
            objects=n_objects,
            shown=shown,
            core=statistics.median(core_s),
            imp=statistics.median(import_s),
            ratio=statistics.median(ratios),
            lo=min(ratios),
            hi=max(ratios),
        )
        print(
            f"{label:28s} leaves {leaves:4d} objects {n_objects:3d}  core {row['core']:6.2f} s"
            f"  import {row['imp']:6.2f} s  ratio {row['ratio']:.2f} ({row['lo']:.2f}-{row['hi']:.2f})",
            flush=True,
        )
        rows.append(row)
    return rows


TREE_TIMER = """
import sys, time
sys.path.insert(0, {root!r})
import polyprims
from polyprims.meshing import csg
shape = polyprims.load("{chess}").objects[0]
t0 = time.perf_counter()
m = csg.mesh_tree(shape, ((-32, -3.5, -33), (32, 13.5, 33)), {res}, cache=False)
print(time.perf_counter() - t0, m.stats["time"]["leaves"], len(m.faces))
"""


def tree_before_after(before, resolution, repeat):
    """Median seconds (total, leaves) of mesh_tree on chess2's pieces with the tree in ``before``, then this one."""
    out = {}
    for _ in range(repeat):
        for name, root in (("before", before), ("after", ROOT)):
            code = TREE_TIMER.format(root=str(root), chess=SCENES / DISTRIBUTION[0], res=resolution)
            proc = subprocess.run(
                [sys.executable, "-c", code],
                capture_output=True,
                text=True,
                check=True,
                env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"},
            )
            total, leaves, faces = proc.stdout.split()
            out.setdefault(name, []).append((float(total), float(leaves), int(faces)))
    return {k: tuple(statistics.median(v[i] for v in runs) for i in range(3)) for k, runs in out.items()}


def write_report(rows, resolution, repeat, tree, path):
    lines = [
        "# Import into Blender against the core",
        "",
        f"`bench/bench_import.py --repeat {repeat} --resolution {resolution}`: POV-Ray scenes imported with "
        "`bpy.ops.import_scene.polyprims_pov` into an empty file, against `polyprims.load` plus `polyprims.mesh` "
        "of every top-level object at the same resolution, the two alternating in one process, the leaf cache "
        "cleared before each, which runs first alternating; medians, and the range of the per-pair ratios "
        "(the machine is shared: "
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the end). Target: at most 1.3x.",
        "",
        "| scene | primitives (plan leaves) | top-level | objects made (shown) | core | import "
        "| import / core (range) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['label']} | {r['leaves']} | {r['top']} | {r['objects']} ({r['shown']}) | {r['core']:.2f} s "
            f"| {r['imp']:.2f} s | {r['ratio']:.2f}x ({r['lo']:.2f}-{r['hi']:.2f}) |"
        )
    if tree:
        (bt, bl, bf), (at, al, af) = tree["before"], tree["after"]
        lines += [
            "",
            f"`mesh_tree` on chess2's union of 510 pieces' primitives at resolution {resolution} (bounds "
            "<-32, -3.5, -33> to <32, 13.5, 33>, no cache), the older tree (`--before`, each in its own "
            "process) and this one alternating:",
            "",
            "| tree | total | of which leaves | triangles |",
            "| --- | ---: | ---: | ---: |",
            f"| before | {bt:.2f} s | {bl:.2f} s | {bf} |",
            f"| after | {at:.2f} s | {al:.2f} s | {af} |",
        ]
    path.write_text("\n".join(lines) + "\n")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--resolution", type=int, default=64)
    p.add_argument("--quick", action="store_true", help="one repeat, the generated scene and chess2 only")
    p.add_argument("--before", type=Path, help="an older tree for the mesh_tree comparison")
    args = p.parse_args(argv)
    repeat = 1 if args.quick else args.repeat
    load_addon()
    folder = tempfile.mkdtemp(prefix="polyprims_bench_import_")
    cases = [("generated, 500 primitives", generated_scene(folder))]
    for rel in DISTRIBUTION[: 1 if args.quick else None]:
        if (SCENES / rel).is_file():
            cases.append((rel, SCENES / rel))
    rows = run_cases(cases, args.resolution, repeat)
    tree = tree_before_after(args.before, args.resolution, repeat) if args.before else None
    if tree:
        print("mesh_tree before / after:", tree)
    out = ROOT / "bench" / "results" / "import.md"
    write_report(rows, args.resolution, repeat, tree, out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
