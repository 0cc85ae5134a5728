"""Importing big and awkward scenes in headless Blender: packed trees, lazy operands, nothing left on failure.

- A generated scene with a union of 500 leaves nested four levels deep imports as one object (and its
  ground plane), meshed once; expanding it creates its operands hidden and unmeshed; showing one meshes
  it from the leaf meshes its result already has (no new leaf meshing); editing it remeshes it and the
  shown result, from the cache but for the edited leaf, and nothing else.
- A scene whose CSG nodes hold only objects the importer skips imports with warnings, POV-Ray's
  semantics for what is left, and no empty result.
- A fault injected half-way through the build (creating, or writing a mesh) leaves no data block behind
  and reports the construct and that it is a bug.
- Progress and Esc: the modal import driven by hand with a stand-in window manager (as the modal remesh
  test does): progress updates, Esc removes everything, a finished import writes its meshes.
"""

from types import SimpleNamespace

import numpy as np
from blender_fixtures import blender_arrays, needs_bpy, ok, run_addon, volume

pytestmark = needs_bpy

#: 50 pieces of 10 primitives in 5 rows: a ball, a hyperboloid neck between two planes, a capped cylinder, a
#: box, two beads (500 leaves of the import plan, 750 of the core's tree, where a box is six planes).
PIECE = """
#declare Piece = union {
    sphere { <0, 0.55, 0>, 0.3 }
    intersection { plane { y, 0.3 } quadric { <1, -1, 1>, 0, 0, -0.02 } plane { -y, 0 } }
    intersection { quadric { <1, 0, 1>, 0, 0, -0.09 } plane { y, 0 } plane { -y, 0.05 } }
    box { <-0.35, -0.1, -0.35>, <0.35, -0.05, 0.35> pigment { rgb <0.8, 0.2, 0.1> } }
    sphere { <0.2, 0.85, 0>, 0.06 }
    sphere { <-0.2, 0.85, 0>, 0.06 }
}
#declare Row = union { #for (I, 0, 9) object { Piece translate <I, 0, 0> } #end }
#declare Board = union { #for (J, 0, 4) object { Row translate <0, 0, J> } #end }
object { Board }
plane { y, -0.1 pigment { rgb <0.2, 0.6, 0.2> } }
"""


def write_scene(tmp_path, text, name="scene.pov"):
    path = tmp_path / name
    path.write_text(text)
    return path


def counts(*objs):
    return tuple(o.polyprim.remesh_count for o in objs)


def world_volume(obj):
    v, f, _ = blender_arrays(obj)
    w = np.array(obj.matrix_world, dtype=float)
    return volume(v @ w[:3, :3].T + w[:3, 3], f)


def test_big_tree_is_one_object_with_lazy_operands(tmp_path):
    run_addon(tmp_path, body_big_tree_is_one_object_with_lazy_operands, path=write_scene(tmp_path, PIECE), timeout=300)


def body_big_tree_is_one_object_with_lazy_operands(path):
    import bpy
    from polyprims_addon import polyprims as core
    from polyprims_addon.operators import axes
    from polyprims_addon.polyprims.meshing.leafcache import default_cache

    ok(bpy.ops.import_scene.polyprims_pov(filepath=path, resolution=96))
    board, ground = bpy.data.objects["Board"], bpy.data.objects["Plane"]
    assert len(bpy.data.objects) == 2 and board.polyprim.packed and not board.polyprim.operands
    assert counts(board, ground) == (1, 1)
    # the union's solid: its volume against the core's inside() of the parsed scene
    shape = core.load(path).objects[0]
    rng = np.random.default_rng(0)
    lo, hi = np.array([-0.5, -0.15, -0.5]), np.array([9.5, 0.9, 4.5])
    pts = rng.uniform(lo, hi, (400000, 3))
    expect = shape.inside(pts).mean() * np.prod(hi - lo)
    assert abs(world_volume(board) - expect) < 0.05 * expect, (world_volume(board), expect)  # 10 steps a ball
    # the ground plane is meshed in the scene's box, which its surface crosses
    gv, _, _ = blender_arrays(ground)
    assert np.isclose(gv[:, 2].max(), -0.1) and gv[:, 0].min() < -0.5 and gv[:, 0].max() > 9.5

    # expanding one level: five packed rows, hidden, not meshed; the union keeps its mesh
    bpy.context.view_layer.objects.active = board
    ok(bpy.ops.object.polyprim_expand())
    bpy.context.view_layer.update()
    rows = [i.object for i in board.polyprim.operands]
    assert len(rows) == 5 and all(r.polyprim.packed and r.hide_get() for r in rows)
    assert counts(board, *rows) == (1,) + (0,) * 5
    bpy.context.view_layer.objects.active = rows[2]
    ok(bpy.ops.object.polyprim_expand(all_levels=True))
    bpy.context.view_layer.update()
    # 10 pieces, each a ball, a neck (a result of 3), a foot (a result of 3), a box (a result of 6), two beads
    assert len(bpy.data.objects) == 2 + 5 + 10 + 10 * 18
    assert all(o.polyprim.remesh_count == 0 for o in bpy.data.objects if o not in (board, ground))
    assert counts(board) == (1,)

    # showing a leaf meshes it at once, from the leaf meshes the union already has
    piece = rows[2].polyprim.operands[3].object
    ball = piece.polyprim.operands[0].object
    assert ball.polyprim.kind == "QUADRIC" and ball.hide_get()
    hits, misses = default_cache.hits, default_cache.misses
    ball.hide_set(False)
    bpy.context.view_layer.update()
    assert counts(board, ball, piece, rows[2]) == (1, 1, 0, 0)
    assert default_cache.misses == misses and default_cache.hits > hits
    v, f, _ = blender_arrays(ball)  # on the ball's own surface (its own axes), and in its place in the world
    err = np.abs(ball.polyprim.polynomial()(axes.blender_to_pov_points(v)))
    assert len(f) > 50 and err.max() < 1e-6, (len(f), err.max())
    w = np.array(ball.matrix_world, dtype=float)
    radius = np.linalg.norm(v @ w[:3, :3].T + w[:3, 3] - [3, 2, 0.55], axis=1)  # POV <3, 0.55, 2>
    assert np.abs(radius - 0.3).max() < 1e-5, np.abs(radius - 0.3).max()

    # editing it remeshes it and the shown union, from the cache but for the edited leaf; the hidden
    # piece and row in between are not meshed
    before = world_volume(board)
    hits, misses = default_cache.hits, default_cache.misses
    assert ball.polyprim.polynomial().equation() == "x² + y² + z² − 1 = 0"  # POV's sphere: a unit ball, scaled
    ball.polyprim.set_term(0, 0, 0, -((2 / 3) ** 2))  # radius 0.3 -> 0.2
    bpy.context.view_layer.update()
    assert counts(board, ball, piece, rows[2], rows[0]) == (2, 2, 0, 0, 0)
    assert default_cache.misses == misses + 1, default_cache.misses - misses
    shrink = 4 / 3 * np.pi * (0.3**3 - 0.2**3)
    assert abs(before - world_volume(board) - shrink) < 0.25 * shrink, (before - world_volume(board), shrink)


def test_nodes_of_skipped_objects_are_dropped_with_warnings(tmp_path):
    text = """
    #declare Tri = triangle { <0, 0, 0>, <1, 0, 0>, <0, 1, 0> }
    union { object { Tri } triangle { <0, 0, 1>, <1, 0, 1>, <0, 1, 1> } }
    intersection { sphere { 0, 1 } union { object { Tri } } }
    difference { union { object { Tri } } sphere { 0, 0.5 } }
    difference { sphere { <3, 0, 0>, 1 } union { object { Tri } } }
    sphere { <0, 3, 0>, 0.5 }
    """
    run_addon(tmp_path, body_nodes_of_skipped_objects_are_dropped_with_warnings, path=write_scene(tmp_path, text))


def body_nodes_of_skipped_objects_are_dropped_with_warnings(path):
    import bpy
    from polyprims_addon.operators import io_import
    from polyprims_addon.polyprims.importplan import plan_file

    plan = plan_file(path)
    dropped = [w for w in plan.warnings if "all its operands were skipped" in w]
    assert len(dropped) == 4, plan.warnings  # the first union and the three unions inside the others
    assert sum("its first operand was skipped" in w for w in plan.warnings) == 1
    assert sum("is larger than in POV-Ray" in w for w in plan.warnings) == 2
    ok(bpy.ops.import_scene.polyprims_pov(filepath=path, resolution=32))
    shown = sorted(o.name.split(".")[0] for o in bpy.data.objects if not o.hide_get())
    assert shown == ["Difference", "Intersection", "Sphere"], shown  # no empty Union, no dropped difference
    for name in ("Difference", "Intersection"):
        obj = bpy.data.objects[name]
        assert len(obj.polyprim.operands) == 1 and len(obj.data.polygons) > 100, name
    assert len(io_import.plan_file(path).top) == 3


def test_a_fault_half_way_leaves_nothing(tmp_path):
    text = "".join(f"sphere {{ <{3 * i}, 0, 0>, 1 pigment {{ rgb <{i / 4}, 0.5, 0.5> }} }}\n" for i in range(4))
    text += "union { sphere { <0, 5, 0>, 1 } torus { 1, 0.3 translate <0, 5, 0> } pigment { rgb 1 } }\n"
    text += PIECE
    run_addon(tmp_path, body_a_fault_half_way_leaves_nothing, path=write_scene(tmp_path, text), timeout=300)


def body_a_fault_half_way_leaves_nothing(path):
    import bpy
    from polyprims_addon.operators import mesh_writer, tree_objects

    def blocks():
        return {k: len(getattr(bpy.data, k)) for k in ("objects", "meshes", "materials", "collections")}

    empty = blocks()

    def failing(real, at):
        calls = []

        def fake(*args, **kwargs):
            calls.append(1)
            if len(calls) == at:
                raise RuntimeError("injected fault")
            return real(*args, **kwargs)

        return fake

    for module, name, at, construct in (
        (tree_objects, "material_for", 5, "while creating union:"),
        (mesh_writer, "write_mesh", 5, "while meshing Union"),
        (mesh_writer, "write_mesh", 7, "while meshing Plane"),
    ):
        real = getattr(module, name)
        setattr(module, name, failing(real, at))
        try:
            bpy.ops.import_scene.polyprims_pov(filepath=path, resolution=24)
            raise AssertionError("the import did not fail")
        except RuntimeError as exc:
            msg = str(exc)
        finally:
            setattr(module, name, real)
        assert "internal error" in msg and "injected fault" in msg and "bug" in msg, msg
        assert construct in msg and "nothing imported" in msg and "Traceback" not in msg, msg
        assert blocks() == empty, (name, at, blocks(), empty)
    ok(bpy.ops.import_scene.polyprims_pov(filepath=path, resolution=24))  # and without the fault, it imports
    assert len(bpy.data.objects) == 4 + 3 + 2, blocks()  # the union of two is expanded at once


class WindowManager:
    """Stands in for Blender's window manager in the modal loop (Blender's own needs a window)."""

    def __init__(self):
        self.progress, self.ended, self.handlers = [], False, []

    def event_timer_add(self, step, window=None):
        return object()

    def event_timer_remove(self, timer):
        pass

    def progress_begin(self, lo, hi):
        pass

    def progress_update(self, value):
        self.progress.append(value)

    def progress_end(self):
        self.ended = True

    def modal_handler_add(self, op):
        self.handlers.append(op)


def test_progress_and_escape(tmp_path):
    run_addon(tmp_path, body_progress_and_escape, path=write_scene(tmp_path, PIECE), timeout=300)


def body_progress_and_escape(path):
    import bpy
    from polyprims_addon.operators import io_import, jobs
    from polyprims_addon.operators.session import SESSION

    Op = io_import.IMPORT_SCENE_OT_polyprims_pov
    io_import.HEAVY_CELLS = 0  # everything in the background

    def modal_run():
        reports = []
        op = jobs.WatchedJobs()  # the operator's job watching, without Blender's operator machinery
        op.__dict__.update(filepath=str(path), files=[], directory="", resolution=40, accuracy="GRID", expand_limit=8)
        op.report = lambda kind, msg: reports.append((kind, msg))
        for name in ("paths", "_create", "_finish", "_abort", "run_now"):
            setattr(op, name, getattr(Op, name).__get__(op))
        context = SimpleNamespace(
            window=object(),
            window_manager=WindowManager(),
            workspace=SimpleNamespace(status_text_set=lambda text: None),
            collection=bpy.context.collection,
            view_layer=bpy.context.view_layer,
            selected_objects=[],
        )
        return op, context, reports

    timer, esc, mouse = (SimpleNamespace(type=t) for t in ("TIMER", "ESC", "MOUSEMOVE"))
    # Esc while the meshes are computed: everything the import made is removed
    op, context, reports = modal_run()
    assert Op.start(op, context) == {"RUNNING_MODAL"} and context.window_manager.handlers == [op]
    assert set(op._names) == {"Board", "Plane"} and len(bpy.data.objects) == 2
    assert Op.modal(op, context, mouse) == {"PASS_THROUGH"}
    assert Op.modal(op, context, esc) == {"CANCELLED"} and context.window_manager.ended
    assert reports == [({"WARNING"}, "import cancelled (nothing imported)")]
    assert len(bpy.data.objects) == 0 and len(bpy.data.meshes) == 0 and len(bpy.data.materials) == 0
    jobs.wait_jobs()  # the cancelled jobs' results are dropped
    assert len(bpy.data.objects) == 0 and not SESSION.jobs

    # left to finish: progress on the timer, then the meshes are written and the import reports
    op, context, reports = modal_run()
    assert Op.start(op, context) == {"RUNNING_MODAL"}
    assert Op.modal(op, context, timer) == {"RUNNING_MODAL"}
    assert 0 <= context.window_manager.progress[-1] <= 99
    for job in list(SESSION.jobs.values()):
        job.done.wait(120)
    jobs.poll_jobs()
    assert Op.modal(op, context, timer) == {"FINISHED"} and context.window_manager.ended
    assert ({"INFO"}, "imported 2 objects") in reports
    board = bpy.data.objects["Board"]
    assert board.polyprim.remesh_count == 1 and len(board.data.polygons) > 1000


def test_a_packed_result_exports_its_tree(tmp_path):
    run_addon(
        tmp_path,
        body_a_packed_result_exports_its_tree,
        path=write_scene(tmp_path, PIECE),
        out=tmp_path / "out.pov",
        timeout=300,
    )


def body_a_packed_result_exports_its_tree(path, out):
    import bpy
    from polyprims_addon.operators.object_shapes import packed_items
    from polyprims_addon.polyprims.importplan import LeafItem

    def leaves(obj):
        return [i for i in packed_items(obj.polyprim) if isinstance(i, LeafItem)]

    ok(bpy.ops.import_scene.polyprims_pov(filepath=path, resolution=40))
    board = bpy.data.objects["Board"]
    board.location.x += 2  # a result moved as a whole
    bpy.context.view_layer.update()
    before, n = world_volume(board), len(leaves(board))
    for o in bpy.data.objects:
        o.select_set(o == board)
    ok(bpy.ops.export_scene.polyprims_pov(filepath=out))
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    ok(bpy.ops.import_scene.polyprims_pov(filepath=out, resolution=40))
    (again,) = bpy.data.objects
    assert again.polyprim.packed and len(leaves(again)) == n
    assert abs(world_volume(again) - before) < 0.01 * before, (world_volume(again), before)
    v, _, _ = blender_arrays(again)
    w = np.array(again.matrix_world, dtype=float)
    assert np.isclose((v @ w[:3, :3].T + w[:3, 3])[:, 0].min(), 2 - 0.35, atol=1e-5)  # the first box, moved


def test_bounded_quartic_without_bounded_by_gets_its_own_box(tmp_path):
    """bicube.pov: ``x^4 + y^4 + z^4 = 1000`` far from the camera, no bounded_by: it was meshed about the camera."""
    text = """
    camera { location <0, 2, -5> look_at <0, 0, 20> }
    quartic {
      <1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, -1000>
      rotate <20, 40, 30> scale 1.25 rotate -45 * x translate <0, 0, 20>
    }
    """
    run_addon(tmp_path, body_bounded_quartic_without_bounded_by_gets_its_own_box, path=write_scene(tmp_path, text))


def body_bounded_quartic_without_bounded_by_gets_its_own_box(path):
    import bpy
    import numpy as np

    ok(bpy.ops.import_scene.polyprims_pov(filepath=path, resolution=32))
    (obj,) = [o for o in bpy.data.objects if o.type == "MESH" and not o.hide_get()]
    assert len(obj.data.polygons) > 500
    v = np.array([obj.matrix_world @ p.co for p in obj.data.vertices])
    # Blender's y is POV's z: the solid sits about z = 20, within 1.25 * 1000^(1/4) * sqrt(3) of it
    assert np.allclose(v.mean(axis=0), (0.0, 20.0, 0.0), atol=1.0)
    assert np.linalg.norm(v - (0.0, 20.0, 0.0), axis=1).max() < 1.25 * 1000**0.25 * np.sqrt(3)
