"""Benchmark: operator call to updated Blender mesh, against the core's meshing time alone.

For each case the same object is meshed alternately (side by side, in one run) by
``polyprims.mesh`` alone and by ``bpy.ops.object.polyprim_remesh()`` followed by a depsgraph
update (hash, core call, axis conversion, mesh writing, custom normals, sharp crease edges, stats). The
tolerance cases mesh to the Max Deviation of an accuracy preset (``polyprims.mesh(..., tolerance=t)``
on the core side, the same call ``MeshJob.run`` makes). The last case moves an operand of a live boolean
and times the depsgraph handler's update against ``polyprims.mesh`` for the same change (the moved leaf
is meshed again on both sides, the other comes from the leaf cache). The table gives medians and the
overhead of the Blender side relative to the core (target: at most 30 %).

Run: ``.venv/bin/python bench/bench_blender.py [--repeat N] [--quick]``; writes
``bench/results/bench_blender.png``. Not run by the tests.
"""

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load_addon():
    """Import the repository as the add-on package ``polyprims_addon`` and register it."""
    link_dir = tempfile.mkdtemp(prefix="polyprims_bench_")
    os.symlink(ROOT, os.path.join(link_dir, "polyprims_addon"))
    sys.path.insert(0, link_dir)
    import bpy  # noqa: F401
    import polyprims_addon

    polyprims_addon.register()
    return polyprims_addon


def make_cases(bpy, quick):
    """(label, object) pairs: primitives at several resolutions and a live boolean."""
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    cases = []

    def add(preset, resolution, accuracy=None, **kw):
        bpy.ops.mesh.primitive_polyprim_add(preset=preset, resolution=resolution, **kw)
        obj = bpy.context.active_object
        obj.polyprim.live = False
        if accuracy is not None:
            obj.polyprim.accuracy = accuracy
        return obj

    resolutions = (64, 128) if quick else (64, 128, 200)
    for res in resolutions:
        cases.append((f"torus r={res}", add("TORUS", res)))
    cases.append(("sphere r=128", add("SPHERE", 128)))
    if not quick:
        cases.append(("Barth sextic r=128", add("BARTH", 128)))
        cases.append(("heart r=128", add("HEART", 128)))
    for accuracy in ("DRAFT", "STANDARD") if quick else ("DRAFT", "STANDARD", "FINE"):
        cases.append((f"torus {accuracy.title()}", add("TORUS", 24, accuracy)))
    cases.append(("sphere Standard", add("SPHERE", 24, "STANDARD")))
    if not quick:
        cases.append(("heart Draft", add("HEART", 24, "DRAFT")))
    a = add("TORUS", 96)
    b = add("TORUS", 96, location=(0.6, 0.3, 0.1), rotation=(0.5, 0.2, 0.0))
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    a.select_set(True)
    b.select_set(True)
    bpy.context.view_layer.objects.active = a
    bpy.ops.object.polyprim_boolean(operation="UNION")
    res_obj = bpy.context.active_object
    res_obj.polyprim.live = False
    cases.append(("union of 2 tori r=96", res_obj))
    tol_obj = res_obj.copy()  # the same union to a tolerance (its operands are shared)
    bpy.context.collection.objects.link(tol_obj)
    tol_obj.data = res_obj.data.copy()
    tol_obj.polyprim.accuracy = "DRAFT"
    cases.append(("union of 2 tori Draft", tol_obj))
    cases.append(("union, an operand moved (live)", (res_obj, b)))
    return cases


def run_live_move(addon, bpy, result, operand, repeat):
    """Time a live boolean after one operand moved: the depsgraph handler's update against ``polyprims.mesh``.

    Both sides mesh the same change. Every run moves the operand somewhere new, so both mesh the moved leaf
    again (the core caches it by its placement) and take the other one from the cache.
    """
    from polyprims_addon.operators.object_shapes import mesh_job
    from polyprims_addon.operators.session import SESSION

    result.polyprim.live = True
    bpy.context.view_layer.update()
    assert not SESSION.jobs
    core_times, op_times, tris = [], [], 0
    for k in range(repeat):
        with SESSION.paused():  # the placement for the core side, without the handler meshing it first
            operand.location.x = 0.6 + 0.004 * (2 * k + 1)
            bpy.context.view_layer.update()
        job = mesh_job(result)
        t0 = time.perf_counter()
        m = job.run()
        core_times.append(time.perf_counter() - t0)
        operand.location.x = 0.6 + 0.004 * (2 * k + 2)
        count = result.polyprim.remesh_count
        t0 = time.perf_counter()
        bpy.context.view_layer.update()  # the handler remeshes the result for the new placement
        op_times.append(time.perf_counter() - t0)
        assert result.polyprim.remesh_count == count + 1
        tris = len(m.faces)
    result.polyprim.live = False
    return tris, core_times, op_times


def run(repeat, quick):
    """Measure every case; returns rows (label, triangles, core and operator medians, core and operator minima)."""
    addon = load_addon()
    import bpy
    from polyprims_addon.operators.object_shapes import mesh_job

    rows = []
    for label, obj in make_cases(bpy, quick):
        if isinstance(obj, tuple):
            tris, core_times, op_times = run_live_move(addon, bpy, *obj, repeat)
            rows.append(
                (
                    label,
                    tris,
                    statistics.median(core_times),
                    statistics.median(op_times),
                    min(core_times),
                    min(op_times),
                )
            )
            continue
        job = mesh_job(obj)  # run() is the core call alone: polyprims.mesh with the job's grid or tolerance
        core_times, op_times = [], []
        for o in bpy.context.view_layer.objects:
            o.select_set(False)
        obj.hide_set(False)
        obj.select_set(True)
        bpy.context.view_layer.objects.active = obj
        for _ in range(repeat):
            t0 = time.perf_counter()
            m = job.run()
            core_times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            result = bpy.ops.object.polyprim_remesh()
            bpy.context.view_layer.update()
            op_times.append(time.perf_counter() - t0)
            assert result == {"FINISHED"}, result
        rows.append(
            (
                label,
                len(m.faces),
                statistics.median(core_times),
                statistics.median(op_times),
                min(core_times),
                min(op_times),
            )
        )
    return rows


def report(rows, out_png):
    """Print the table, write it as Markdown next to the plot, and write a bar chart of the overhead."""
    md = [
        "| case | triangles | core ms (median) | operator ms (median) | Blender adds (median) | adds (min) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for label, tris, core, op, core_min, op_min in rows:
        md.append(
            f"| {label} | {tris} | {1000 * core:.1f} | {1000 * op:.1f} | {100 * (op / core - 1):.1f}% | "
            f"{100 * (op_min / core_min - 1):.1f}% |"
        )
    out_png.parent.mkdir(parents=True, exist_ok=True)
    out_png.with_suffix(".md").write_text("# Blender side vs core meshing time\n\n" + "\n".join(md) + "\n")
    print("medians and minima of alternating runs; 'adds' = operator time / core time - 1")
    print(
        f"{'case':26s} {'triangles':>10s} {'core ms':>9s} {'operator ms':>12s} {'adds (median)':>14s} "
        f"{'adds (min)':>11s}"
    )
    for label, tris, core, op, core_min, op_min in rows:
        print(
            f"{label:26s} {tris:10d} {1000 * core:9.1f} {1000 * op:12.1f} {100 * (op / core - 1):13.1f}% "
            f"{100 * (op_min / core_min - 1):10.1f}%"
        )
    worst = max(r[3] / r[2] - 1 for r in rows)
    worst_min = max(r[5] / r[4] - 1 for r in rows)
    print(f"worst overhead {100 * worst:.1f}% by medians, {100 * worst_min:.1f}% by minima (target <= 30%)")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(8, 4))
    labels = [r[0] for r in rows]
    x = range(len(rows))
    ax.bar([i - 0.2 for i in x], [100 * (r[3] / r[2] - 1) for r in rows], width=0.4, label="medians")
    ax.bar([i + 0.2 for i in x], [100 * (r[5] / r[4] - 1) for r in rows], width=0.4, label="minima")
    ax.set_xticks(list(x), labels)
    ax.axhline(30, color="tab:red", linestyle="--", label="target 30 %")
    ax.set_ylabel("Blender side adds (% of core time)")
    ax.set_title("operator call to updated mesh vs polyprims.mesh alone")
    ax.legend()
    plt.setp(ax.get_xticklabels(), rotation=25, ha="right")
    fig.tight_layout()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=120)
    print(f"wrote {out_png}")


def main(argv=None):
    """Command line entry: run the cases and report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="runs per case and side (median reported)")
    parser.add_argument("--quick", action="store_true", help="fewer, smaller cases")
    args = parser.parse_args(argv)
    rows = run(args.repeat, args.quick)
    report(rows, ROOT / "bench" / "results" / "bench_blender.png")


if __name__ == "__main__":
    main()
