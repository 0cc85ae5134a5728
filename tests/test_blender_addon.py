"""The add-on in headless Blender: add every kind and preset, edit, live remesh, bounds Empty, save/reload.

Each test runs its body in a fresh bpy process (see ``blender_fixtures``) and drives the real operators.
Geometry is checked against the analytic surface: vertices not on the bounds box must satisfy
``|f| / |∇f| < grid step`` after mapping Blender axes back to POV axes, and meshes must be closed
with positive volume (the axis swap must flip the winding).
"""

import numpy as np
from blender_fixtures import blender_arrays, needs_bpy, ok, run_addon, select, volume

pytestmark = needs_bpy


def refused(op, **kwargs):
    """Return the error of an operator that reports one: bpy.ops raises RuntimeError("Error: ...") from scripts."""
    try:
        result = op(**kwargs)
    except RuntimeError as exc:
        return str(exc)
    raise AssertionError(f"operator was not refused: {result}")


def closed(f):
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return bool(np.all(counts == 2))


def surface_error(obj):
    """Return max |f| / |grad f| over vertices of faces on the surface (not on the bounds box), in POV axes."""
    from polyprims_addon.operators import axes

    v, f, src = blender_arrays(obj)
    on = np.unique(f[src >= 0])
    pts = axes.blender_to_pov_points(v[on])
    p = obj.polyprim.polynomial()
    g = np.linalg.norm(p.gradient(pts), axis=1)
    keep = g > 1e-6 * max(g.max(), 1e-300)
    return float(np.max(np.abs(p(pts[keep])) / g[keep])) if keep.any() else 0.0


def step(obj):
    ext = np.subtract(obj.polyprim.bounds_max, obj.polyprim.bounds_min)
    return float(ext.max()) / (obj.polyprim.resolution - 1)


def corner_normals(me):
    """Return the mesh's corner normals, (corners, 3)."""
    n = np.zeros(len(me.loops) * 3)
    me.corner_normals.foreach_get("vector", n)
    return n.reshape(-1, 3)


def test_add_every_kind_and_preset(tmp_path):
    run_addon(tmp_path, body_add_every_kind_and_preset)


def body_add_every_kind_and_preset():
    import bpy
    from polyprims_addon.polyprims import presets
    from polyprims_addon.polyprims.polynomial import term_count

    names = [("KIND", k) for k in ("PLANE", "QUADRIC", "CUBIC", "QUARTIC", "POLY")]
    names += [("PRESET", p) for p in presets.presets()]
    for what, name in names:
        if what == "KIND":
            ok(bpy.ops.mesh.primitive_polyprim_add(kind=name, preset="NONE", resolution=40))
        else:
            ok(bpy.ops.mesh.primitive_polyprim_add(preset=name, resolution=40))
        obj = bpy.context.active_object
        pg = obj.polyprim
        assert pg.enabled and pg.remesh_count == 1, (name, pg.remesh_count)
        if what == "KIND":
            assert pg.kind == name
        else:
            assert pg.kind == presets.get(name).kind
            assert pg.polynomial() == presets.get(name).polynomial, name
        assert len(pg.coefficients) == term_count(pg.order), name
        v, f, src = blender_arrays(obj)
        assert len(f) >= (12 if name == "PLANE" else 100), (name, len(f))  # a half-space: its box cut exactly
        assert closed(f), name
        assert volume(v, f) > 0, (name, volume(v, f))
        err = surface_error(obj)
        assert err < 0.5 * step(obj), (name, err, step(obj))
        assert obj.data.polygons[0].use_smooth and obj.data.has_custom_normals, name
    assert len(bpy.data.objects) == len(names)


def test_sphere_volume_axes_and_normals(tmp_path):
    run_addon(tmp_path, body_sphere_volume_axes_and_normals)


def body_sphere_volume_axes_and_normals():
    import bpy
    from polyprims_addon.operators import axes
    from polyprims_addon.polyprims.polynomial import Polynomial

    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", resolution=64))
    obj = bpy.context.active_object
    v, f, src = blender_arrays(obj)
    assert abs(volume(v, f) - 4 / 3 * np.pi) < 0.02, volume(v, f)
    # An off-centre ellipsoid in POV axes: (x-0.2)^2 + 4 (y-0.3)^2 + (z+0.1)^2 - 0.25; POV y is Blender z.
    x, y, z = (Polynomial.from_terms({e: 1.0}) for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1)))
    p = (x - 0.2) ** 2 + (y - 0.3) ** 2 * 4.0 + (z + 0.1) ** 2 - 0.25
    p = Polynomial(p.coeffs, 2)
    obj.polyprim.set_polynomial("QUADRIC", p.to_pov_vector())
    bpy.context.view_layer.update()
    assert obj.polyprim.remesh_count == 2
    v, f, src = blender_arrays(obj)
    centre = (v.min(axis=0) + v.max(axis=0)) / 2
    assert np.allclose(centre, [0.2, -0.1, 0.3], atol=0.01), centre
    assert np.allclose(v.max(axis=0) - v.min(axis=0), [1.0, 1.0, 0.5], atol=0.03)
    # custom normals are the core's gradient normals, converted to Blender axes
    me = obj.data
    n = corner_normals(me)
    li = np.zeros(len(me.loops), dtype=np.int32)
    me.loops.foreach_get("vertex_index", li)
    pts = axes.blender_to_pov_points(v[li])
    g = p.gradient(pts)
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    assert np.percentile(np.einsum("ij,ij->i", axes.pov_to_blender_points(g), n), 5) > 0.999


def test_cut_faces_are_shaded_flat_and_the_surface_smooth(tmp_path):
    run_addon(tmp_path, body_cut_faces_are_shaded_flat_and_the_surface_smooth)


def body_cut_faces_are_shaded_flat_and_the_surface_smooth():
    import bpy

    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", resolution=48))
    obj = bpy.context.active_object
    obj.polyprim.bounds_max = (1.2, 1.2, 0.5)  # Blender z: the POV y of the sphere
    bpy.context.view_layer.update()
    me = obj.data
    v, f, src = blender_arrays(obj)
    n = corner_normals(me).reshape(-1, 3, 3)  # (faces, corners, xyz): triangles only
    cap = src == -1
    assert cap.any() and (~cap).any()
    # every corner of a cut face on the plane z = 0.5, crease corners included, has the plane's normal
    assert np.allclose(n[cap], [0.0, 0.0, 1.0], atol=1e-5), np.abs(n[cap] - [0, 0, 1]).max()
    # surface corners, crease corners included, keep the sphere's radial normal
    pos = v[f[~cap]]
    radial = pos / np.linalg.norm(pos, axis=2, keepdims=True)
    assert np.einsum("fck,fck->fc", n[~cap], radial).min() > 0.99
    # The edges where the surface meets a cut face, and only those, are sharp: Cycles merges a vertex's
    # corners into one normal unless sharp edges separate them (a sawtooth along the rim otherwise).
    edge_verts = np.zeros(len(me.edges) * 2, np.int32)
    me.attributes[".edge_verts"].data.foreach_get("value", edge_verts)
    sharp = np.zeros(len(me.edges), bool)
    me.attributes["sharp_edge"].data.foreach_get("value", sharp)

    def keys(e):
        return np.sort(e, axis=1) @ np.array([len(v), 1])

    halves = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    half_src = np.concatenate([src, src, src])
    order = np.argsort(keys(halves), kind="stable")
    k = keys(halves)[order]
    assert np.all(k[0::2] == k[1::2])  # closed: every edge has two faces
    rim = k[0::2][half_src[order][0::2] != half_src[order][1::2]]
    marked = keys(edge_verts.reshape(-1, 2))[sharp]
    assert len(rim) > 20 and np.array_equal(np.sort(marked), np.sort(rim))


def test_coefficients_exact_save_reload_duplicate(tmp_path):
    run_addon(tmp_path, body_coefficients_exact_save_reload_duplicate, blend=tmp_path / "scene.blend")


def body_coefficients_exact_save_reload_duplicate(blend):
    import math

    import bpy

    ok(bpy.ops.mesh.primitive_polyprim_add(kind="QUARTIC", preset="NONE", resolution=32))
    obj = bpy.context.active_object
    vals = list(obj.polyprim.coefficients)
    vals[-1] = 0.1 + 1e-17 * 3  # not representable in float32
    vals[-2] = 1 / 3
    vals[-3] = math.pi * 1e-12
    obj.polyprim.coefficients = vals
    assert [a.hex() for a in obj.polyprim.coefficients] == [a.hex() for a in vals]
    obj.polyprim.inverse = True
    obj.polyprim.sturm = True
    obj.polyprim.bounds_min = (-1.6, -1.6, -0.5)
    bpy.context.view_layer.update()
    dup = obj.copy()
    dup.data = obj.data.copy()
    bpy.context.collection.objects.link(dup)
    assert list(dup.polyprim.coefficients) == vals
    saved_mesh, saved_name = blender_arrays(obj), obj.name
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    bpy.ops.wm.open_mainfile(filepath=blend)
    assert len(bpy.data.objects) == 2
    loaded = blender_arrays(bpy.data.objects[saved_name])
    assert all(np.array_equal(a, b) for a, b in zip(saved_mesh, loaded, strict=True))
    bpy.context.view_layer.update()
    assert bpy.data.objects[saved_name].polyprim.remesh_count == 2  # loading remeshes nothing
    for o in bpy.data.objects:
        pg = o.polyprim
        assert [a.hex() for a in pg.coefficients] == [a.hex() for a in vals]
        assert pg.kind == "QUARTIC" and pg.order == 4 and pg.inverse and pg.sturm
        assert tuple(round(b, 6) for b in pg.bounds_min) == (-1.6, -1.6, -0.5)
    # the handler survives loading: an edit after reload still remeshes, only that object
    a, b = bpy.data.objects
    before = (a.polyprim.remesh_count, b.polyprim.remesh_count)
    a.polyprim.set_term(0, 0, 0, 0.5)
    bpy.context.view_layer.update()
    assert (a.polyprim.remesh_count, b.polyprim.remesh_count) == (before[0] + 1, before[1])


def test_edit_terms_live_toggle_and_only_changed_objects(tmp_path):
    run_addon(tmp_path, body_edit_terms_live_toggle_and_only_changed_objects)


def body_edit_terms_live_toggle_and_only_changed_objects():
    import bpy

    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", resolution=40))
    sphere = bpy.context.active_object
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="TORUS", resolution=40))
    torus = bpy.context.active_object
    bpy.context.view_layer.objects.active = sphere
    # change the constant term through the term operator: radius 1 -> 0.5
    ok(bpy.ops.object.polyprim_term_set(i=0, j=0, k=0, value="-0.25"))
    bpy.context.view_layer.update()
    v, f, _ = blender_arrays(sphere)
    assert np.allclose(v.max(axis=0), 0.5, atol=0.01), v.max(axis=0)
    assert sphere.polyprim.remesh_count == 2 and torus.polyprim.remesh_count == 1
    # add a new term x*y (changes the shape), then remove it again
    ok(bpy.ops.object.polyprim_term_set(i=1, j=1, k=0, value="0.5"))
    bpy.context.view_layer.update()
    assert sphere.polyprim.remesh_count == 3
    ok(bpy.ops.object.polyprim_term_remove(i=1, j=1, k=0))
    bpy.context.view_layer.update()
    assert sphere.polyprim.remesh_count == 4
    # a term above the order of a quadric is refused with a message, no traceback
    msg = refused(bpy.ops.object.polyprim_term_set, i=3, j=0, k=0, value="1")
    assert "above order 2" in msg, msg
    # the term editor's text field reads and writes exact values
    pg = sphere.polyprim
    pg.term_i, pg.term_j, pg.term_k = 2, 0, 0
    assert pg.term_value == "1.0"
    pg.term_value = "0.1"
    assert pg.coefficients[0] == 0.1
    bpy.context.view_layer.update()
    assert sphere.polyprim.remesh_count == 5
    # moving an object does not remesh it (its mesh is in local axes)
    torus.location.x += 3
    bpy.context.view_layer.update()
    assert torus.polyprim.remesh_count == 1
    # live off: edits wait for the remesh operator
    torus.polyprim.live = False
    torus.polyprim.resolution = 30
    bpy.context.view_layer.update()
    assert torus.polyprim.remesh_count == 1
    select(torus)
    ok(bpy.ops.object.polyprim_remesh())
    assert torus.polyprim.remesh_count == 2
    assert sphere.polyprim.remesh_count == 5
    # Poly order grows when a higher term is set
    ok(bpy.ops.mesh.primitive_polyprim_add(kind="POLY", order=4, preset="NONE", resolution=24))
    poly = bpy.context.active_object
    ok(bpy.ops.object.polyprim_term_set(i=0, j=6, k=0, value="0.01"))
    assert poly.polyprim.order == 6 and poly.polyprim.polynomial().terms()[(0, 6, 0)] == 0.01
    # accuracy presets set tolerances (test_blender_tolerance meshes them); changing a setting by hand makes it Custom
    pg = torus.polyprim
    torus_terms = pg.polynomial().terms()
    pg.live = False
    pg.accuracy = "FINE"
    assert pg.deviation_mode == "RELATIVE" and np.isclose(pg.max_deviation_relative, 1e-5)
    pg.resolution = 100
    assert pg.accuracy == "CUSTOM"
    # changing the kind re-maps the vector by exponents (terms above the new order are dropped)
    pg.kind = "POLY"
    pg.order = 6
    assert len(pg.coefficients) == 84 and pg.polynomial().terms() == torus_terms
    pg.kind = "CUBIC"
    assert pg.order == 3 and pg.polynomial().terms() == {e: c for e, c in torus_terms.items() if sum(e) <= 3}
    pg.kind = "CSG"  # refused: booleans come from the boolean operator
    assert pg.kind == "CUBIC" and "polyprim_boolean" in pg.last_message


def test_bounds_empty_and_errors(tmp_path):
    run_addon(tmp_path, body_bounds_empty_and_errors)


def body_bounds_empty_and_errors():
    import bpy

    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", resolution=40))
    obj = bpy.context.active_object
    ok(bpy.ops.object.polyprim_bounds_empty())
    empty = obj.polyprim.bounds_empty
    assert empty is not None and empty.empty_display_type == "CUBE" and empty.parent == obj
    assert np.allclose(empty.scale, 1.2) and np.allclose(empty.location, 0)
    # shrink the box in the viewport: the sphere is cut at z = 0.5 (Blender axes)
    empty.scale.z = 0.25
    empty.location.z = 0.25
    bpy.context.view_layer.update()
    assert np.allclose(obj.polyprim.bounds_max, (1.2, 1.2, 0.5), atol=1e-6)
    assert np.allclose(obj.polyprim.bounds_min, (-1.2, -1.2, 0.0), atol=1e-6)
    v, f, src = blender_arrays(obj)
    assert abs(v[:, 2].max() - 0.5) < 1e-6 and abs(v[:, 2].min()) < 1e-6
    assert (src == -1).any()  # cap faces on the box
    # typing bounds moves the Empty
    obj.polyprim.bounds_max = (1.2, 1.2, 1.2)
    assert np.allclose(empty.location.z, 0.6) and np.allclose(empty.scale.z, 0.6)
    # bad bounds: the remesh operator reports, returns CANCELLED, and the old mesh stays
    n_before = len(obj.data.polygons)
    obj.polyprim.live = False
    obj.polyprim.bounds_min = (0, 0, 2)
    select(obj)
    msg = refused(bpy.ops.object.polyprim_remesh)
    assert "bounds max must exceed bounds min" in msg, msg
    assert len(obj.data.polygons) == n_before
    # the live handler never raises: the message lands on the object
    obj.polyprim.live = True
    bpy.context.view_layer.update()
    assert "bounds max must exceed" in obj.polyprim.last_message
    # a zero plane normal is reported
    ok(bpy.ops.mesh.primitive_polyprim_add(kind="PLANE", preset="NONE", resolution=16))
    plane = bpy.context.active_object
    plane.polyprim.live = False
    plane.polyprim.coefficients = [0, 0, 0, 1]
    msg = refused(bpy.ops.object.polyprim_remesh)
    assert "degenerate plane normal" in msg, msg


def test_linked_objects_keep_exact_coefficients(tmp_path):
    run_addon(tmp_path, body_linked_objects_keep_exact_coefficients, lib=tmp_path / "library.blend")


def body_linked_objects_keep_exact_coefficients(lib):
    import bpy

    ok(bpy.ops.mesh.primitive_polyprim_add(preset="KUMMER", resolution=24))
    obj = bpy.context.active_object
    vals = obj.polyprim.coefficients
    bpy.ops.wm.save_as_mainfile(filepath=lib)
    bpy.ops.wm.read_homefile(use_empty=True)
    with bpy.data.libraries.load(lib, link=True) as (_src, dst):
        dst.objects = ["Kummer Quartic"]
    linked = dst.objects[0]
    bpy.context.scene.collection.objects.link(linked)
    bpy.context.view_layer.update()  # the live handler must leave linked data alone
    assert linked.library is not None
    assert [v.hex() for v in linked.polyprim.coefficients] == [v.hex() for v in vals]
    assert len(linked.data.polygons) > 0


def test_background_job_and_cancel(tmp_path):
    run_addon(tmp_path, body_background_job_and_cancel)


def body_background_job_and_cancel():
    import bpy
    from polyprims_addon.operators import jobs
    from polyprims_addon.operators.session import SESSION

    ok(bpy.ops.mesh.primitive_polyprim_add(preset="TORUS", resolution=32))
    obj = bpy.context.active_object
    n0 = len(obj.data.polygons)
    obj.polyprim.live = False
    obj.polyprim.resolution = 80
    job = jobs.start_job(obj, "test")
    jobs.wait_jobs(timeout=60)
    assert obj.polyprim.remesh_count == 2 and len(obj.data.polygons) > 2 * n0
    assert job.progress() == 0.99 or job.done.is_set()
    # a cancelled job leaves the mesh as it was
    n1 = len(obj.data.polygons)
    obj.polyprim.resolution = 40
    job = jobs.start_job(obj, "test")
    assert jobs.cancel_job(obj.name)
    job.done.wait(60)
    jobs.poll_jobs()
    assert obj.polyprim.remesh_count == 2 and len(obj.data.polygons) == n1
    # a job whose object changed meanwhile is discarded (a newer one takes over)
    job = jobs.start_job(obj, "test")
    obj.polyprim.resolution = 41
    jobs.wait_jobs(timeout=60)
    assert obj.polyprim.remesh_count == 2
    # a core error in the worker thread becomes a message, not a traceback
    obj.polyprim.coefficients = [0.0] * 35
    jobs.start_job(obj, "test")
    jobs.wait_jobs(timeout=60)
    assert "zero" in SESSION.job_errors.get(obj.name, ""), SESSION.job_errors
    assert "zero" in obj.polyprim.last_message and obj.polyprim.remesh_count == 2


class Layout:
    """Records what a draw() asks for and checks that its property and operator names exist."""

    def __init__(self, log):
        self.log = log

    def __getattr__(self, name):
        import bpy

        def call(*args, **kwargs):
            if name == "prop":
                data, prop = args[0], args[1]
                assert prop in data.bl_rna.properties, prop
            if name == "operator":
                mod, op = args[0].split(".")
                assert hasattr(getattr(bpy.ops, mod), op), args[0]
                getattr(getattr(bpy.ops, mod), op).get_rna_type()
            if name == "menu":
                assert hasattr(bpy.types, args[0]), args[0]
            self.log.append((name, args[1:] if name == "prop" else args))
            return Layout(self.log)

        return call


def test_panel_and_menus_draw_and_register_cycle(tmp_path):
    run_addon(tmp_path, body_panel_and_menus_draw_and_register_cycle)


def body_panel_and_menus_draw_and_register_cycle():
    from types import SimpleNamespace

    import bpy
    import polyprims_addon as addon
    from polyprims_addon.operators import add_menu, live, panel

    ok(bpy.ops.mesh.primitive_polyprim_add(preset="HEART", resolution=24))
    heart = bpy.context.active_object
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", resolution=24, location=(3, 0, 0)))
    ball = bpy.context.active_object
    heart.select_set(True)
    ok(bpy.ops.object.polyprim_boolean(operation="UNION"))
    result = bpy.context.active_object
    heart.polyprim.stat_detached = 3  # shows the warning and the one-click fix
    for obj in (heart, ball, result):
        log = []
        ctx = SimpleNamespace(object=obj)
        methods = {k: v for k, v in vars(panel.OBJECT_PT_polyprim).items() if k.startswith("draw")}
        p = type("PanelStandIn", (), methods)()
        p.layout = Layout(log)
        assert panel.OBJECT_PT_polyprim.poll(ctx)
        p.draw(ctx)
        ops = [a[0] for n, a in log if n == "operator"]
        if obj is heart:
            assert "object.polyprim_fix_hidden" in ops and "object.polyprim_term_remove" in ops, ops
        if obj is result:
            assert "object.polyprim_boolean_apply" in ops
    for menu in (add_menu.VIEW3D_MT_polyprim_add, add_menu.VIEW3D_MT_polyprim_presets):
        log = []
        menu.draw(SimpleNamespace(layout=Layout(log)), None)
        assert len(log) >= 5
    # the fix operator itself
    bpy.context.view_layer.objects.active = heart
    before = heart.polyprim.remesh_count
    heart.polyprim.refine = "OFF"
    ok(bpy.ops.object.polyprim_fix_hidden())
    pg = heart.polyprim
    assert pg.refine == "AUTO" and pg.remesh_count > before and pg.stat_detached >= 0
    assert pg.stat_detached == 0 or pg.resolution > 24  # it refines, then grows the grid while crossings remain
    # unregister and register again
    addon.unregister()
    assert not hasattr(bpy.types.Object, "polyprim") and not hasattr(bpy.types, "OBJECT_PT_polyprim")
    assert live.on_depsgraph_update not in bpy.app.handlers.depsgraph_update_post
    addon.register()
    assert hasattr(bpy.types, "IO_FH_polyprims_pov")
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="TORUS", resolution=24))


class WindowManager:
    """Stands in for Blender's window manager in the modal loop (Blender's own needs a window)."""

    def __init__(self):
        self.progress, self.ended = [], False

    def progress_update(self, value):
        self.progress.append(value)

    def event_timer_remove(self, timer):
        pass

    def progress_end(self):
        self.ended = True


def test_modal_remesh_progress_cancel_and_errors(tmp_path):
    run_addon(tmp_path, body_modal_remesh_progress_cancel_and_errors)


def body_modal_remesh_progress_cancel_and_errors():
    from types import SimpleNamespace

    import bpy
    from polyprims_addon.operators import jobs, object_shapes, remesh
    from polyprims_addon.operators.session import SESSION

    Op = remesh.OBJECT_OT_polyprim_remesh
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="TORUS", resolution=32))
    obj = bpy.context.active_object
    obj.polyprim.live = False
    obj.polyprim.resolution = 256  # above the background threshold
    assert object_shapes.estimated_cells(obj) > jobs.HEAVY_CELLS
    # Headless there is no window, so no modal handler can exist: invoking meshes synchronously.
    ok(bpy.ops.object.polyprim_remesh("INVOKE_DEFAULT"))
    assert obj.polyprim.remesh_count == 2 and not SESSION.jobs

    # The modal loop, driven by hand with a stand-in for the window manager.
    def modal_run():
        reports = []
        op = jobs.WatchedJobs()  # the operator's job watching, without Blender's operator machinery
        op._names, op.report = (obj.name,), lambda kind, msg: reports.append((kind, msg))
        context = SimpleNamespace(
            window_manager=WindowManager(), workspace=SimpleNamespace(status_text_set=lambda text: None)
        )
        return op, context, reports

    timer, esc, mouse = (SimpleNamespace(type=t) for t in ("TIMER", "ESC", "MOUSEMOVE"))
    op, context, reports = modal_run()
    obj.polyprim.resolution = 120
    job = jobs.start_job(obj, "operator")
    assert Op.modal(op, context, mouse) == {"PASS_THROUGH"}
    assert Op.modal(op, context, timer) == {"RUNNING_MODAL"}  # the timer has not written the result yet
    assert 0 <= context.window_manager.progress[-1] <= 99
    job.done.wait(60)
    jobs.poll_jobs()
    assert Op.modal(op, context, timer) == {"FINISHED"} and context.window_manager.ended and not reports
    assert obj.polyprim.remesh_count == 3

    # Esc cancels: the job's result is dropped and the previous mesh stays
    n = len(obj.data.polygons)
    op, context, reports = modal_run()
    obj.polyprim.resolution = 100
    job = jobs.start_job(obj, "operator")
    assert Op.modal(op, context, esc) == {"CANCELLED"} and reports[0][0] == {"WARNING"}
    job.done.wait(60)
    jobs.poll_jobs()
    assert obj.polyprim.remesh_count == 3 and len(obj.data.polygons) == n

    # an error in the worker ends the modal operator with the message
    op, context, reports = modal_run()
    obj.polyprim.coefficients = [0.0] * 35
    job = jobs.start_job(obj, "operator")
    job.done.wait(60)
    jobs.poll_jobs()
    assert Op.modal(op, context, timer) == {"CANCELLED"}
    assert reports[0][0] == {"ERROR"} and "zero" in reports[0][1], reports
