"""Tolerance meshing through the add-on: the Max Deviation property, presets, booleans, save/reload, progress, Esc.

Each test drives the real operators in headless Blender (see ``blender_fixtures``). Deviations are checked
on the Blender mesh itself, independently of the core's figures: points inside every triangle (corners, edge
midpoints, interior barycentric points) are mapped back to POV axes and their exact distance to the analytic
surface (torus, spheres) must not exceed the asked tolerance (plus float32 rounding of Blender's positions).
Tolerances stay coarse (1e-3 of the box) so that the tests are quick; cancel uses a fine one on purpose.
"""

import numpy as np
from blender_fixtures import blender_arrays, needs_bpy, ok, run_addon, select

pytestmark = needs_bpy

#: Barycentric weights of the sample points in every triangle: corners, edge midpoints, interior points.
WEIGHTS = np.array(
    [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5], [1 / 3, 1 / 3, 1 / 3]]
    + [[0.6, 0.2, 0.2], [0.2, 0.6, 0.2], [0.2, 0.2, 0.6], [0.25, 0.25, 0.5], [0.1, 0.45, 0.45]]
)

#: Blender keeps positions in float32: what rounding adds to a distance on a box of size about 3.
FLOAT32_SLACK = 1e-6


def samples(obj, *, matrix=None):
    """Return sample points (N, 3) inside every surface triangle of ``obj``, in POV axes (local, or by ``matrix``)."""
    from polyprims_addon.operators import axes

    v, f, src = blender_arrays(obj)
    if matrix is not None:
        v = v @ np.asarray(matrix, float)[:3, :3].T + np.asarray(matrix, float)[:3, 3]
    tri = v[f[src >= 0]]
    return axes.blender_to_pov_points(np.einsum("sk,tkd->tsd", WEIGHTS, tri).reshape(-1, 3))


def torus_distance(p, big=1.0, small=0.35):
    """Exact distance of POV points (N, 3) to the torus around the y axis (the TORUS preset)."""
    ring = np.hypot(p[:, 0], p[:, 2]) - big
    return np.abs(np.hypot(ring, p[:, 1]) - small)


def sphere_distance(p, centre, radius=1.0):
    """Exact distance of points (N, 3) to a sphere."""
    return np.abs(np.linalg.norm(p - np.asarray(centre, float), axis=1) - radius)


def test_max_deviation_live_presets_save_reload(tmp_path):
    run_addon(tmp_path, body_max_deviation_live_presets_save_reload, path=tmp_path / "tolerance.blend")


def body_max_deviation_live_presets_save_reload(path):
    import bpy
    from polyprims_addon.operators import object_shapes, panel
    from polyprims_addon.operators.session import SESSION

    ok(bpy.ops.mesh.primitive_polyprim_add(preset="TORUS", resolution=24))
    torus = bpy.context.active_object
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", resolution=24))
    sphere = bpy.context.active_object
    pg = torus.polyprim
    assert pg.deviation_mode == "GRID" and pg.accuracy == "CUSTOM" and pg.stat_tolerance < 0
    grid_hash = pg.mesh_hash
    size = 2.9  # the TORUS preset's box: 2.9 x 0.9 x 2.9

    # presets set tolerances (no meshing while the object is not live)
    pg.live = False
    for name, relative in (("STANDARD", 1e-4), ("FINE", 1e-5), ("DRAFT", 1e-3)):
        pg.accuracy = name
        assert pg.deviation_mode == "RELATIVE" and np.isclose(pg.max_deviation_relative, relative), name
        assert pg.accuracy == name
    assert pg.remesh_count == 1
    # live again: the Draft tolerance meshes this object only
    pg.live = True
    bpy.context.view_layer.update()
    assert pg.remesh_count == 2 and sphere.polyprim.remesh_count == 1
    t = 1e-3 * size
    assert np.isclose(pg.stat_tolerance, t, rtol=1e-6), pg.stat_tolerance
    assert 0 < pg.stat_deviation <= t * (1 + 1e-6) and 0 < pg.stat_deviation_sampled <= t * (1 + 1e-6)
    assert pg.stat_warning == "" and pg.stat_triangles == len(torus.data.polygons)
    dist = torus_distance(samples(torus))
    assert dist.max() <= t + FLOAT32_SLACK, (dist.max(), t)
    assert dist.max() > 0.2 * t  # the mesh uses its allowance: it is not a grid mesh far finer than asked
    # what the preset took is kept per preset and shown next to the buttons
    assert pg.preset_ms[0] > 0 and pg.preset_triangles[0] == pg.stat_triangles
    assert list(pg.preset_ms[1:]) == [-1.0, -1.0]
    assert panel.preset_figure(pg, "DRAFT").endswith("tris") and panel.preset_figure(pg, "FINE") == "not run"

    # a hand-set max deviation is Custom, remeshes live, and only this object
    pg.max_deviation_relative = 3e-3
    bpy.context.view_layer.update()
    assert pg.accuracy == "CUSTOM" and pg.remesh_count == 3 and sphere.polyprim.remesh_count == 1
    assert np.isclose(pg.stat_tolerance, 3e-3 * size, rtol=1e-6)
    assert pg.preset_ms[0] > 0  # Custom records no preset time
    # set by hand to a preset's value, the run counts for that preset (choosing it then remeshes nothing)
    pg.max_deviation_relative = 1e-4
    bpy.context.view_layer.update()
    assert pg.accuracy == "CUSTOM" and pg.preset_ms[1] > 0 and pg.preset_triangles[1] == pg.stat_triangles
    count = pg.remesh_count
    pg.accuracy = "STANDARD"
    bpy.context.view_layer.update()
    assert pg.remesh_count == count and panel.preset_figure(pg, "STANDARD").endswith("tris")
    pg.max_deviation_relative = 3e-3
    bpy.context.view_layer.update()
    assert pg.remesh_count == count + 1
    # absolute, in the object's units (a reflection between the axes: no scale)
    pg.deviation_mode = "ABSOLUTE"
    pg.max_deviation = 0.004
    bpy.context.view_layer.update()
    assert pg.remesh_count == count + 2, pg.remesh_count
    count = pg.remesh_count
    t = float(np.float32(0.004))
    assert np.isclose(pg.stat_tolerance, t) and pg.stat_deviation <= t * (1 + 1e-6)
    dist = torus_distance(samples(torus))
    assert dist.max() <= t + FLOAT32_SLACK, (dist.max(), t)
    # moving the object changes nothing it depends on
    torus.location = (3.0, 0.0, 0.0)
    bpy.context.view_layer.update()
    assert pg.remesh_count == count
    # back to the grid: the grid's hash, as before tolerance meshing existed
    pg.deviation_mode = "GRID"
    assert object_shapes.object_hash(torus) == grid_hash
    pg.deviation_mode = "ABSOLUTE"
    bpy.context.view_layer.update()
    assert pg.remesh_count == count  # the same settings as the mesh's: nothing to do

    # save and reload: values and mesh unchanged, nothing remeshes
    v0, f0, _ = blender_arrays(torus)
    figures = (pg.stat_deviation, pg.stat_deviation_sampled, pg.stat_tolerance, tuple(pg.preset_ms))
    name = torus.name
    # a file from before tolerance meshing: a grid preset stored (raw 2 was 'Exact'), no meshing mode
    sphere.polyprim["accuracy"] = 2
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", resolution=16))
    chosen = bpy.context.active_object  # and one whose preset was chosen with tolerance meshing
    chosen.polyprim.live = False
    chosen.polyprim.accuracy = "FINE"
    names = sphere.name, chosen.name
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=path)
    remeshes = SESSION.remeshes
    bpy.context.view_layer.update()
    torus = bpy.data.objects[name]
    pg = torus.polyprim
    assert SESSION.remeshes == remeshes and pg.remesh_count == count
    assert pg.deviation_mode == "ABSOLUTE" and pg.max_deviation == np.float32(0.004)
    assert (pg.stat_deviation, pg.stat_deviation_sampled, pg.stat_tolerance, tuple(pg.preset_ms)) == figures
    assert object_shapes.object_hash(torus) == pg.mesh_hash
    v1, f1, _ = blender_arrays(torus)
    assert np.array_equal(v0, v1) and np.array_equal(f0, f1)
    sphere, chosen = (bpy.data.objects[n] for n in names)
    assert sphere.polyprim.accuracy == "CUSTOM" and sphere.polyprim.deviation_mode == "GRID"
    assert chosen.polyprim.accuracy == "FINE" and chosen.polyprim.deviation_mode == "RELATIVE"


def test_boolean_result_to_a_tolerance(tmp_path):
    run_addon(tmp_path, body_boolean_result_to_a_tolerance)


def body_boolean_result_to_a_tolerance():
    import bpy
    from polyprims_addon.operators import object_shapes

    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", accuracy="DRAFT"))  # added to a tolerance
    a = bpy.context.active_object
    assert a.polyprim.accuracy == "DRAFT" and a.polyprim.remesh_count == 1 and a.polyprim.preset_ms[0] > 0
    assert np.isclose(a.polyprim.stat_tolerance, 1e-3 * 2.4) and a.polyprim.stat_deviation > 0
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", resolution=24))
    b = bpy.context.active_object
    b.location = (1.0, 0.0, 0.0)  # Blender x is POV x
    bpy.context.view_layer.update()
    select(a, b)  # the result takes its first operand's tolerance
    ok(bpy.ops.object.polyprim_boolean(operation="UNION"))
    result = bpy.context.active_object
    pg = result.polyprim
    assert pg.accuracy == "DRAFT" and pg.deviation_mode == "RELATIVE" and pg.stat_tolerance > 0
    count = pg.remesh_count
    job = object_shapes.mesh_job(result)
    size = float(np.max(np.subtract(job.bounds[1], job.bounds[0])))
    t = job.tolerance
    assert 1e-3 * size * 0.99 < t < 1e-3 * size, (t, size)  # 1e-3 of the operands' box (before padding)
    assert np.isclose(pg.stat_tolerance, t) and 0 < pg.stat_deviation <= t * (1 + 1e-6), pg.stat_deviation
    assert pg.preset_ms[0] > 0 and pg.stat_warning == ""
    # independently: every sample lies within t of one of the two spheres (result axes = world, POV swapped)
    p = samples(result, matrix=np.array(result.matrix_world))
    dist = np.minimum(sphere_distance(p, (0, 0, 0)), sphere_distance(p, (1, 0, 0)))
    assert dist.max() <= t + FLOAT32_SLACK, (dist.max(), t)
    # and nothing of it is inside the other sphere (the union's inner parts are gone)
    inside = (np.linalg.norm(p, axis=1) < 1 - 2 * t) | (np.linalg.norm(p - (1, 0, 0), axis=1) < 1 - 2 * t)
    assert not inside.any()
    # editing an operand remeshes the result to its tolerance
    a.polyprim.bounds_max = (1.0, 1.0, 0.5)
    bpy.context.view_layer.update()
    assert pg.remesh_count == count + 1 and np.isclose(pg.stat_tolerance, t)
    # an operand shown inside the result follows the result's accuracy, and its changes
    a.hide_set(False)
    bpy.context.view_layer.update()
    t = object_shapes.mesh_job(result).tolerance
    own = object_shapes.own_job(a).tolerance
    assert not np.isclose(own, t) and np.isclose(a.polyprim.stat_tolerance, t), (own, t)
    assert a.polyprim.stat_deviation <= t * (1 + 1e-6)
    shown = a.polyprim.remesh_count
    pg.accuracy = "CUSTOM"
    pg.max_deviation_relative = 2e-3
    bpy.context.view_layer.update()
    assert a.polyprim.remesh_count == shown + 1 and np.isclose(a.polyprim.stat_tolerance, 2 * t, rtol=1e-6)


SCENE = """
difference { sphere { <0, 0, 0>, 1 } sphere { <0.8, 0, 0>, 0.5 } }
quadric { <1, 1, 1>, <0, 0, 0>, <0, 0, 0>, -1 translate <4, 0, 0> }
"""


def test_import_to_a_tolerance(tmp_path):
    path = tmp_path / "scene.pov"
    path.write_text(SCENE)
    run_addon(tmp_path, body_import_to_a_tolerance, path=path)


def body_import_to_a_tolerance(path):
    import bpy
    from polyprims_addon.operators import object_shapes

    ok(bpy.ops.import_scene.polyprims_pov(filepath=path, accuracy="DRAFT"))
    tops = [o for o in bpy.data.objects if o.parent is None]
    assert len(tops) == 2, [o.name for o in bpy.data.objects]
    for obj in tops:
        pg = obj.polyprim
        t = object_shapes.mesh_job(obj).tolerance
        assert pg.accuracy == "DRAFT" and pg.remesh_count == 1 and np.isclose(pg.stat_tolerance, t), obj.name
        assert 0 < pg.stat_deviation <= t * (1 + 1e-6) and pg.preset_ms[0] > 0, obj.name
        p = samples(obj, matrix=np.array(obj.matrix_world))
        if pg.kind == "CSG":
            dist = np.minimum(sphere_distance(p, (0, 0, 0)), sphere_distance(p, (0.8, 0, 0), 0.5))
        else:
            dist = sphere_distance(p, (4, 0, 0))
        assert dist.max() <= t + FLOAT32_SLACK, (obj.name, dist.max(), t)


def test_background_tolerance_progress_and_escape(tmp_path):
    run_addon(tmp_path, body_background_tolerance_progress_and_escape, timeout=300)


def body_background_tolerance_progress_and_escape():
    import time
    from types import SimpleNamespace

    import bpy
    from polyprims_addon.operators import jobs, object_shapes, remesh
    from polyprims_addon.operators.session import SESSION
    from test_blender_addon import WindowManager

    Op = remesh.OBJECT_OT_polyprim_remesh
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="TORUS", resolution=24))
    obj = bpy.context.active_object
    pg = obj.polyprim
    pg.live = False
    pg.accuracy = "DRAFT"
    # before any tolerance run the cost is a prior; after one, that run's time scaled by the tolerances
    assert object_shapes.estimated_cells(obj) < jobs.HEAVY_CELLS
    select(obj)
    ok(bpy.ops.object.polyprim_remesh())
    assert pg.stat_tolerance > 0 and pg.remesh_count == 2
    assert object_shapes.estimated_cells(obj) < jobs.HEAVY_CELLS
    pg.accuracy = "FINE"
    assert object_shapes.estimated_cells(obj) > jobs.HEAVY_CELLS  # 100 times finer: in the background

    statuses = []

    def modal_run():
        reports = []
        op = jobs.WatchedJobs()  # the operator's job watching, without Blender's operator machinery
        op._names, op.report = (obj.name,), lambda kind, msg: reports.append((kind, msg))
        context = SimpleNamespace(
            window_manager=WindowManager(), workspace=SimpleNamespace(status_text_set=statuses.append)
        )
        return op, context, reports

    timer, esc = (SimpleNamespace(type=t) for t in ("TIMER", "ESC"))
    # a finished background job at a coarse tolerance: progress is the core's, the mesh is written
    pg.max_deviation_relative = 2e-3
    op, context, reports = modal_run()
    job = jobs.start_job(obj, "operator")
    job.done.wait(60)
    assert job.reported is not None and job.reported[1].startswith("done"), job.reported
    assert Op.modal(op, context, timer) == {"RUNNING_MODAL"}  # not yet written: the timer does that
    assert context.window_manager.progress[-1] == 99 and statuses[-1].startswith(f"Meshing {obj.name}: done")
    jobs.poll_jobs()
    assert Op.modal(op, context, timer) == {"FINISHED"} and not reports
    assert pg.remesh_count == 3 and np.isclose(pg.stat_tolerance, 2e-3 * 2.9, rtol=1e-6)

    # Fine in the background, Esc while it runs: the core stops at its next report, the old mesh stays
    pg.accuracy = "FINE"
    n = len(obj.data.polygons)
    op, context, reports = modal_run()
    job = jobs.start_job(obj, "operator")
    t0 = time.perf_counter()
    while job.reported is None and not job.done.is_set() and time.perf_counter() - t0 < 60:
        time.sleep(0.02)
    assert Op.modal(op, context, timer) == {"RUNNING_MODAL"}
    assert 0 < context.window_manager.progress[-1] < 99
    assert Op.modal(op, context, esc) == {"CANCELLED"} and reports[0][0] == {"WARNING"}
    assert job.done.wait(60)
    assert isinstance(job.error, jobs.Cancelled) and job.result is None, (job.error, job.reported)
    jobs.poll_jobs()
    assert pg.remesh_count == 3 and len(obj.data.polygons) == n and not SESSION.jobs
    assert list(pg.preset_ms[2:]) == [-1.0]  # a cancelled run records no time


def test_panel_shows_the_figures_and_the_unmet_warning(tmp_path):
    run_addon(tmp_path, body_panel_shows_the_figures_and_the_unmet_warning)


def body_panel_shows_the_figures_and_the_unmet_warning():
    from types import SimpleNamespace

    import bpy
    from polyprims_addon.operators import mesh_writer, panel
    from polyprims_addon.polyprims.meshing.stats import Message, Stats
    from test_blender_addon import Layout

    class Labels(Layout):
        """The add-on test's layout stand-in, also keeping the label texts and whether they are alerts."""

        def __getattr__(self, name):
            call = super().__getattr__(name)

            def record(*args, **kwargs):
                if name == "label":
                    self.log.append(("text", kwargs.get("text", ""), kwargs.get("icon")))
                call(*args, **kwargs)
                return Labels(self.log)

            return record

        def __setattr__(self, name, value):
            if name == "alert":
                self.log.append(("alert", value, None))
            object.__setattr__(self, name, value)

    def texts(obj):
        log = []
        p = type(
            "PanelStandIn", (), {k: v for k, v in vars(panel.OBJECT_PT_polyprim).items() if k.startswith("draw")}
        )()
        p.layout = Labels(log)
        p.draw(SimpleNamespace(object=obj))
        return [entry[1] for entry in log if entry[0] == "text"], log

    ok(bpy.ops.mesh.primitive_polyprim_add(preset="TORUS", resolution=24))
    obj = bpy.context.active_object
    pg = obj.polyprim
    pg.accuracy = "DRAFT"
    bpy.context.view_layer.update()
    lines, _ = texts(obj)
    assert any(line.startswith("Max deviation ≤ ") and "(asked 2.90e-03)" in line for line in lines), lines
    assert any(line.startswith("Sampled deviation ") for line in lines), lines
    assert panel.preset_figure(pg, "DRAFT") in lines and lines.count("not run") == 2, lines
    assert not pg.stat_warning and not any("Refined to resolution" in line for line in lines)
    # a run that did not meet its tolerance: the coded message becomes the warning line, 'not certified'
    unmet = Message("tolerance-unmet", "12 triangles not certified within 0.0029 near (0, 0, 0)")
    stats = Stats(
        tolerance=2.9e-3, max_deviation=None, max_deviation_sampled=4e-3, uncertified_triangles=12, messages=[unmet]
    )
    m = SimpleNamespace(stats=stats, vertices=[], faces=[])
    mesh_writer.record_stats(pg, m, total_ms=1.0, core_ms=1.0)
    assert pg.stat_warning == str(unmet) and pg.stat_deviation == -1.0
    lines, log = texts(obj)
    assert "Max deviation not certified: 12 triangles (asked 2.90e-03)" in lines and str(unmet) in lines, lines
    at = next(i for i, entry in enumerate(log) if entry[1] == str(unmet))
    assert ("alert", True, None) in log[:at] and log[at][2] == "ERROR"


def test_heavy_add_meshes_in_the_background(tmp_path):
    run_addon(tmp_path, body_heavy_add_meshes_in_the_background, timeout=300)


def body_heavy_add_meshes_in_the_background():
    from types import SimpleNamespace

    import bpy
    from polyprims_addon.operators import add_menu, jobs
    from polyprims_addon.operators.session import SESSION
    from test_blender_addon import WindowManager

    # headless Blender has no window to wait in: pretend it has one, so the operator takes its background path
    add_menu.in_background = lambda context, obj: True
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="TORUS", accuracy="DRAFT"))
    obj = bpy.context.active_object
    assert obj.name in SESSION.jobs and len(obj.data.polygons) == 0  # added at once, meshed later
    jobs.wait_jobs(120)
    assert len(obj.data.polygons) > 0 and obj.polyprim.stat_tolerance > 0 and not SESSION.jobs

    # from the menu the operator watches its job; Esc cancels it and removes the object (nothing added)
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="TORUS", accuracy="FINE"))
    obj = bpy.context.active_object
    name, mesh_name = obj.name, obj.data.name
    op = add_menu.MESH_OT_primitive_polyprim_add
    watcher = type("Watcher", (jobs.WatchedJobs,), {"on_cancel": op.on_cancel, "cancel_text": op.cancel_text})()
    reports = []
    watcher._names, watcher._added = (name,), name
    watcher.report = lambda kind, msg: reports.append((kind, msg))
    context = SimpleNamespace(window_manager=WindowManager(), workspace=SimpleNamespace(status_text_set=print))
    assert watcher.modal(context, SimpleNamespace(type="ESC")) == {"CANCELLED"}
    assert reports == [({"WARNING"}, "adding cancelled (nothing added)")]
    assert name not in bpy.data.objects and mesh_name not in bpy.data.meshes and name not in SESSION.jobs
    jobs.wait_jobs(60)
    assert name not in bpy.data.objects  # the cancelled job writes nothing
    assert not jobs._RUNNING  # and its worker has ended (one left running aborts Python 3.13 at exit)
