"""POV-Ray import and export through the real operators in headless Blender.

Import: POV-Ray's own sample scenes give the expected object counts and names; axes are checked by
classifying random POV points with the core (``Shape.inside``, POV semantics) and the same points,
converted to Blender axes, against the imported Blender mesh (nearest-face side test). Export then
import gives bit-identical coefficients, the same names, trees, transforms, bounds and settings. A
bad file imports nothing and reports ``file:line:col``. The exported file is rendered by POV-Ray
where it is installed. The import plan alone (no Blender) is tested in ``test_importplan.py``.
"""

import os
import shutil
import subprocess

import numpy as np
import pytest
from blender_fixtures import clear_scene, needs_bpy, ok, run_addon, select

pytestmark = needs_bpy

SCENES = "/usr/share/povray-3.7/scenes/objects/quartic"


def mesh_inside(obj, pts_blender_world):
    """Return the side of the nearest face, in world axes: True inside the closed mesh."""
    import bpy
    import mathutils
    from mathutils.bvhtree import BVHTree

    dg = bpy.context.evaluated_depsgraph_get()
    tree = BVHTree.FromObject(obj, dg)
    inv = obj.matrix_world.inverted()
    out = []
    for p in pts_blender_world:
        q = inv @ mathutils.Vector(p)
        loc, normal, _i, _d = tree.find_nearest(q)
        out.append((q - loc).dot(normal) < 0)
    return np.array(out)


def surface_distance(shape, pts):
    """Return |f| / |grad f| of a single-leaf shape at world points (POV axes)."""
    w = shape.world_polynomial()
    return np.abs(w(pts)) / np.maximum(np.linalg.norm(w.gradient(pts), axis=1), 1e-300)


@pytest.mark.skipif(not os.path.isdir(SCENES), reason="POV-Ray sample scenes not installed")
def test_import_sample_scenes_counts_names_axes(tmp_path):
    run_addon(tmp_path, body_import_sample_scenes_counts_names_axes, timeout=180)


def body_import_sample_scenes_counts_names_axes():
    import bpy
    from polyprims_addon.operators import axes
    from polyprims_addon.polyprims import pov as pov_io

    expected = {
        "torus.pov": ["Quartic"],
        "steiner.pov": ["Steiner_Surface", "Axes"],
        "piriform.pov": ["Quartic"],
        "quarpara.pov": ["Quartic"],  # intersection of a quartic and a box: one leaf
        "lemnisc2.pov": ["Union"],
    }
    for fname, names in expected.items():
        clear_scene()
        ok(bpy.ops.import_scene.polyprims_pov(filepath=f"{SCENES}/" + fname, resolution=48))
        top = [o for o in bpy.data.objects if not o.hide_get()]
        assert sorted(o.name for o in top) == sorted(names), (fname, [o.name for o in top])
        assert all(o.polyprim.enabled for o in bpy.data.objects), fname
        bpy.context.view_layer.update()
        # each shown object meshed once; hidden operands not at all (until they are shown)
        assert all(o.polyprim.remesh_count == (0 if o.hide_get() else 1) for o in bpy.data.objects), fname
        assert all(len(o.data.polygons) > 0 for o in top), [(o.name, len(o.data.polygons)) for o in top]
    # lemnisc2: a union of two quartics -> a boolean result with two hidden operands (a small tree: expanded)
    res = bpy.data.objects["Union"]
    assert res.polyprim.kind == "CSG" and res.polyprim.operation == "UNION" and not res.polyprim.packed
    assert len(res.polyprim.operands) == 2 and all(i.object.hide_get() for i in res.polyprim.operands)

    # axes: POV inside() of the parsed shape against the Blender mesh, at converted points
    clear_scene()
    path = f"{SCENES}/torus.pov"
    scene = pov_io.load(path, include_path=["/usr/share/povray-3.7/include", SCENES])
    shape = scene.objects[0]
    ok(bpy.ops.import_scene.polyprims_pov(filepath=path, resolution=64))
    obj = bpy.data.objects["Quartic"]
    lo, hi = (np.array(b) for b in shape.finite_bounds())
    rng = np.random.default_rng(0)
    pts = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), (3000, 3))
    step = float(np.max(hi - lo)) / 63
    far = surface_distance(shape, pts) > 2 * step
    pts = pts[far]
    want = shape.inside(pts)
    # inside the Blender object's bounds box only (the POV torus is finite: its box holds it)
    got = mesh_inside(obj, axes.pov_to_blender_points(pts))
    assert want.sum() > 100 and (~want).sum() > 100
    assert np.mean(got == want) == 1.0, np.mean(got == want)


def test_axes_transformed_leaf_and_pigment(tmp_path):
    pov = tmp_path / "moved.pov"
    pov.write_text("""
    #declare Egg = quadric { <1, 4, 2>, <0.5, 0, 0>, <0, 0, 0>, -1
        bounded_by { box { <-1.5, -1, -1>, <1.5, 1, 1> } }
        pigment { color rgb <0.2, 0.4, 0.6> }
        sturm
    }
    object { Egg scale <1, 2, 1> rotate <30, 20, 10> translate <1, 2, 3> }
    """)
    run_addon(tmp_path, body_axes_transformed_leaf_and_pigment, path=pov)


def body_axes_transformed_leaf_and_pigment(path):
    import bpy
    from polyprims_addon.operators import axes
    from polyprims_addon.polyprims import pov as pov_io

    scene = pov_io.load(path)
    shape = scene.objects[0]
    ok(bpy.ops.import_scene.polyprims_pov(filepath=path, resolution=64))
    assert [o.name for o in bpy.data.objects if o.polyprim.enabled] == ["Egg"]
    obj = bpy.data.objects["Egg"]
    assert obj.polyprim.kind == "QUADRIC" and obj.polyprim.sturm
    # Blender's matrix is the POV one with y and z swapped: POV (x, y, z) -> Blender (x, z, y)
    pov_m = shape.transform
    assert np.allclose(np.array(obj.matrix_world), axes.SWAP @ pov_m @ axes.SWAP, atol=1e-6)
    assert np.allclose(obj.matrix_world.translation, (1, 3, 2), atol=1e-6)
    rng = np.random.default_rng(1)
    # points around the object's box, in its own axes, mapped to POV world axes
    local = rng.uniform([-1.7, -1.2, -1.2], [1.7, 1.2, 1.2], (6000, 3))
    pts = (pov_m @ np.c_[local, np.ones(len(local))].T).T[:, :3]
    far = surface_distance(shape, pts) > 0.05
    pts, local = pts[far][:2500], local[far][:2500]
    want = shape.inside(pts)
    inbox = np.all((local > [-1.5, -1, -1]) & (local < [1.5, 1, 1]), axis=1)
    got = mesh_inside(obj, axes.pov_to_blender_points(pts))
    assert (want & inbox).sum() > 50
    assert np.array_equal(got, want & inbox), np.mean(got == (want & inbox))
    mat = obj.active_material
    assert mat is not None and np.allclose(mat.diffuse_color[:3], (0.2, 0.4, 0.6))


def snapshot():
    """Return what the export must keep of every object, by name."""
    import bpy

    snap = {}
    for o in bpy.data.objects:
        pg = o.polyprim
        snap[o.name] = dict(
            kind=pg.kind,
            order=pg.order,
            coefficients=[v.hex() for v in pg.coefficients] if pg.kind != "CSG" else None,
            operation=pg.operation if pg.kind == "CSG" else None,
            operands=[i.object.name for i in pg.operands],
            matrix=np.array(o.matrix_world).round(6).tolist(),
            bounds=(np.round(pg.bounds_min, 6).tolist(), np.round(pg.bounds_max, 6).tolist()),
            inverse=pg.inverse,
            sturm=pg.sturm,
            hidden=o.hide_get(),
            color=tuple(np.round(o.active_material.diffuse_color, 6)) if o.active_material else None,
        )
    return snap


def test_export_reimport_identical(tmp_path):
    out = tmp_path / "out.pov"
    run_addon(tmp_path, body_export_reimport_identical, out=out)
    if shutil.which("povray") is None:
        pytest.skip("povray is not installed: the exported file was re-imported but not rendered")
    scene = tmp_path / "render.pov"
    scene.write_text(
        f'#include "{out.name}"\ncamera {{ location <0, 3, -9> look_at <0, 0, 0> }}\n'
        "light_source { <5, 10, -10> color rgb 1 }\n"
    )
    proc = subprocess.run(
        ["povray", "+W32", "+H24", "-D", "-GA", f"+I{scene.name}", "+Orender.png"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / "render.png").stat().st_size > 0


def body_export_reimport_identical(out):
    import bpy

    def add(preset, **kw):
        ok(bpy.ops.mesh.primitive_polyprim_add(preset=preset, resolution=32, **kw))
        return bpy.context.active_object

    a = add("SPHERE")
    b = add("TORUS", location=(0.8, 0, 0.2), rotation=(0.3, 0.2, 0.1))
    c = add("HEART", location=(3, 0, 0))
    p = add("CAYLEY", location=(0, 4, 0))
    p.polyprim.coefficients = [v + 1e-13 if v else v for v in p.polyprim.coefficients]
    p.polyprim.inverse = True
    ok(bpy.ops.mesh.primitive_polyprim_add(kind="PLANE", preset="NONE", resolution=16, location=(0, -4, 0)))
    plane = bpy.context.active_object
    plane.polyprim.coefficients = [0.0, 2.0, 1.0, -0.5]
    mat = bpy.data.materials.new("Red")
    mat.diffuse_color = (1.0, 0.25, 0.0, 1.0)
    c.data.materials.append(mat)
    select(a, b)
    ok(bpy.ops.object.polyprim_boolean(operation="DIFFERENCE"))
    r = bpy.context.active_object
    r.name = "Cut Ball"
    for o in (c, p, plane):
        o.select_set(True)
    bpy.context.view_layer.update()

    before = snapshot()
    ok(bpy.ops.export_scene.polyprims_pov(filepath=out))
    clear_scene()
    ok(bpy.ops.import_scene.polyprims_pov(filepath=out, resolution=32))
    after = snapshot()
    # the result's name was SDL-sanitised; everything else identical
    before = {n.replace(" ", "_"): v for n, v in before.items()}
    for value in before.values():
        value["operands"] = [n.replace(" ", "_") for n in value["operands"]]
    if before["Cut_Ball"]["color"] is None:
        after["Cut_Ball"]["color"] = None
    assert sorted(before) == sorted(after), (sorted(before), sorted(after))
    for name in before:
        for key in before[name]:
            if before[name]["kind"] == "CSG" and key == "matrix":
                continue  # a result's own placement is not part of POV's CSG
            if before[name]["kind"] == "CSG" and key in ("order", "bounds", "inverse", "sturm"):
                continue
            assert before[name][key] == after[name][key], (name, key, before[name][key], after[name][key])


def test_bad_file_imports_nothing(tmp_path):
    bad = tmp_path / "bad.pov"
    bad.write_text("quartic { <1, 0, 0> }\nsphere { <0, 0, 0>, 1 }\n")
    late = tmp_path / "late.pov"
    late.write_text("sphere { <0, 0, 0>, 1 }\ntorus { 1, 0.2 }\npoly { 4, <1, 2, 3> }\n")
    run_addon(tmp_path, body_bad_file_imports_nothing, bad=bad, late=late, folder=tmp_path)


def body_bad_file_imports_nothing(bad, late, folder):
    import bpy

    n_meshes = len(bpy.data.meshes)
    for path, where in ((bad, "bad.pov:1:"), (late, "late.pov:3:")):
        try:
            bpy.ops.import_scene.polyprims_pov(filepath=path)
            raise AssertionError("the import did not fail")
        except RuntimeError as exc:
            msg = str(exc)
        assert where in msg and "error" in msg and "nothing imported" in msg, msg
        assert "Traceback" not in msg, msg
        assert len(bpy.data.objects) == 0 and len(bpy.data.meshes) == n_meshes
    try:
        bpy.ops.import_scene.polyprims_pov(filepath=os.path.join(folder, "missing.pov"))
        raise AssertionError("no error for a missing file")
    except RuntimeError as exc:
        assert "missing.pov" in str(exc) and "Traceback" not in str(exc), str(exc)
    # a file with no polynomial objects: a warning, not an error
    empty = os.path.join(folder, "empty.pov")
    with open(empty, "w") as fh:
        fh.write("camera { location <0, 0, -5> look_at 0 }\n")
    ok(bpy.ops.import_scene.polyprims_pov(filepath=empty))
    assert len(bpy.data.objects) == 0
