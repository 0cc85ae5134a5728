"""Live polyprim booleans in headless Blender: results update when an operand changes, and only those.

Remeshes are counted (``Object.polyprim.remesh_count``) to show that unrelated objects are left
alone; geometry is checked against the analytic solids by sampling points.
"""

import numpy as np
from blender_fixtures import blender_arrays, needs_bpy, ok, run_addon, select, volume

pytestmark = needs_bpy


def add(preset, location=(0, 0, 0), resolution=40):
    import bpy

    ok(bpy.ops.mesh.primitive_polyprim_add(preset=preset, resolution=resolution, location=location))
    return bpy.context.active_object


def counts(*objs):
    return tuple(o.polyprim.remesh_count for o in objs)


def mesh_volume(obj):
    v, f, _src = blender_arrays(obj)
    w = np.array(obj.matrix_world, dtype=float)
    return volume(v @ w[:3, :3].T + w[:3, 3], f)


def edge_keys(v, pairs):
    return np.unique(np.sort(pairs, axis=1) @ np.array([len(v), 1]))


def sharp_edges(obj):
    me = obj.data
    v, _f, _src = blender_arrays(obj)
    ev = np.zeros(len(me.edges) * 2, np.int32)
    me.attributes[".edge_verts"].data.foreach_get("value", ev)
    sharp = np.zeros(len(me.edges), bool)
    me.attributes["sharp_edge"].data.foreach_get("value", sharp)
    return edge_keys(v, ev.reshape(-1, 2)[sharp])


def source_boundary_edges(obj):
    v, f, src = blender_arrays(obj)
    halves = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    keys = np.sort(halves, axis=1) @ np.array([len(v), 1])
    order = np.argsort(keys, kind="stable")
    k, s = keys[order], np.tile(src, 3)[order]
    assert np.all(k[0::2] == k[1::2])
    return np.unique(k[0::2][s[0::2] != s[1::2]])


def inside_leaf(obj, pts_world):
    """Return the analytic inside of a leaf (f < 0 within its bounds box), points in Blender world axes."""
    from polyprims_addon.operators import axes

    w = np.array(obj.matrix_world.inverted(), dtype=float)
    local = pts_world @ w[:3, :3].T + w[:3, 3]
    pg = obj.polyprim
    inbox = np.all((local >= np.array(pg.bounds_min)) & (local <= np.array(pg.bounds_max)), axis=1)
    f = pg.polynomial()(axes.blender_to_pov_points(local))
    return inbox & ((f > 0) if pg.inverse else (f < 0))


def test_boolean_updates_only_dependent_results(tmp_path):
    run_addon(tmp_path, body_boolean_updates_only_dependent_results)


def body_boolean_updates_only_dependent_results():
    import bpy

    a = add("SPHERE")
    b = add("TORUS", location=(0.9, 0, 0))
    c = add("SPHERE", location=(5, 0, 0))  # unrelated
    d = add("SPHERE", location=(0, 5, 0))
    e = add("SPHERE", location=(0.5, 5, 0))
    select(a, b, active=a)
    ok(bpy.ops.object.polyprim_boolean(operation="DIFFERENCE"))
    r1 = bpy.context.active_object
    assert r1.polyprim.remesh_count == 1  # meshed once by the operator, not again by the live handler
    bpy.context.view_layer.update()
    assert r1.polyprim.remesh_count == 1
    assert r1.polyprim.kind == "CSG" and [i.object for i in r1.polyprim.operands] == [a, b]
    assert b.hide_get() and b.hide_render and b.parent == r1
    select(d, e, active=d)
    ok(bpy.ops.object.polyprim_boolean(operation="UNION"))
    r2 = bpy.context.active_object
    # geometry: A minus B, checked by sampling the analytic solids
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1.3, 1.3, (200000, 3))
    frac = np.mean(inside_leaf(a, pts) & ~inside_leaf(b, pts))
    expect = frac * 2.6**3
    assert abs(mesh_volume(r1) - expect) < 0.03 * expect + 0.02, (mesh_volume(r1), expect)
    base = counts(a, b, c, d, e, r1, r2)
    # move an operand: only r1 remeshes
    b.location.x = 0.6
    bpy.context.view_layer.update()
    now = counts(a, b, c, d, e, r1, r2)
    assert now == base[:5] + (base[5] + 1, base[6]), (base, now)
    frac = np.mean(inside_leaf(a, pts) & ~inside_leaf(b, pts))
    assert abs(mesh_volume(r1) - frac * 2.6**3) < 0.03 * frac * 2.6**3 + 0.02
    # edit a (hidden) operand's coefficient and its bounds: r1 again, r2 untouched
    b.hide_set(True)
    b.polyprim.set_term(0, 0, 0, 0.5)  # thinner tube
    bpy.context.view_layer.update()
    b.polyprim.bounds_max = (1.45, 1.45, 0.2)
    bpy.context.view_layer.update()
    now2 = counts(a, b, c, d, e, r1, r2)
    assert now2[5] == now[5] + 2 and now2[6] == now[6] and now2[2] == now[2], (now, now2)
    # moving the result itself moves its operands with it: nothing to remesh
    r1.location.z += 2
    bpy.context.view_layer.update()
    assert counts(r1, r2) == now2[5:]
    assert abs(b.matrix_world.translation.z - 2) < 1e-6
    # a result as operand of a further boolean; editing a leaf deep inside updates both levels
    select(r1, c, active=r1)
    ok(bpy.ops.object.polyprim_boolean(operation="UNION"))
    r3 = bpy.context.active_object
    base3 = counts(r1, r2, r3)
    a.polyprim.set_term(0, 0, 0, -0.81)
    bpy.context.view_layer.update()
    # r1 is hidden now (an operand of r3): not meshed until it is shown, then meshed as part of r3
    assert counts(r1, r2, r3) == (base3[0], base3[1], base3[2] + 1), (base3, counts(r1, r2, r3))
    r1.hide_set(False)
    bpy.context.view_layer.update()
    assert counts(r1, r2, r3) == (base3[0] + 1, base3[1], base3[2] + 1), (base3, counts(r1, r2, r3))
    # r1 and c are disjoint: the union's volume is the sum (r3's grid is coarser: its box is wider)
    assert abs(mesh_volume(r3) - mesh_volume(r1) - mesh_volume(c)) < 0.05 * mesh_volume(r3), (
        mesh_volume(r3),
        mesh_volume(r1),
        mesh_volume(c),
    )
    # a cycle is refused
    select(r1, r3, active=r1)
    msg = ""
    try:
        bpy.ops.object.polyprim_boolean(operation="UNION")
    except RuntimeError as exc:
        msg = str(exc)
    assert "already inside" in msg, msg
    # apply: a plain mesh that no longer follows its operands
    select(r3)
    ok(bpy.ops.object.polyprim_boolean_apply())
    n = len(r3.data.polygons)
    c.polyprim.set_term(0, 0, 0, -0.25)
    bpy.context.view_layer.update()
    assert not r3.polyprim.enabled and len(r3.data.polygons) == n
    # a boolean that cannot be meshed is refused and leaves its operands as they were
    x = add("SPHERE", location=(9, 9, 9))
    y = add("SPHERE", location=(9, 9, 10))
    y.polyprim.live = False
    y.polyprim.bounds_min = (0, 0, 5)  # above bounds_max: invalid
    n_objects = len(bpy.data.objects)
    select(x, y, active=x)
    try:
        bpy.ops.object.polyprim_boolean(operation="UNION")
        raise AssertionError("not refused")
    except RuntimeError as exc:
        assert "bounds max must exceed" in str(exc), str(exc)
    assert len(bpy.data.objects) == n_objects
    assert x.parent is None and y.parent is None and not x.hide_get() and not y.hide_render


def test_boolean_operations_volumes(tmp_path):
    run_addon(tmp_path, body_boolean_operations_volumes)


def body_boolean_operations_volumes():
    import bpy

    rng = np.random.default_rng(2)
    pts = rng.uniform(-1.5, 2.0, (300000, 3))  # holds both spheres (b reaches x = 1.7)
    box = 3.5**3
    for op in ("UNION", "INTERSECT", "DIFFERENCE", "MERGE"):
        a = add("SPHERE", resolution=48)
        b = add("SPHERE", location=(0.7, 0.2, 0.1), resolution=48)
        b.polyprim.inverse = op == "MERGE"  # an inverse operand too
        bpy.context.view_layer.update()
        select(b, a, active=b)  # the active object comes first
        ok(bpy.ops.object.polyprim_boolean(operation=op))
        r = bpy.context.active_object
        ia, ib = inside_leaf(a, pts), inside_leaf(b, pts)
        want = {"UNION": ia | ib, "MERGE": ia | ib, "INTERSECT": ia & ib, "DIFFERENCE": ib & ~ia}[op]
        expect = want.mean() * box
        got = mesh_volume(r)
        assert abs(got - expect) < 0.02 * expect + 0.02, (op, got, expect)
        # the edges between the operands' surfaces (and the cut faces), and only those, are sharp
        assert np.array_equal(sharp_edges(r), source_boundary_edges(r)) and len(sharp_edges(r)) > 20
        if op == "DIFFERENCE":  # two unit spheres at distance d: lens volume pi (4 + d) (2 - d)^2 / 12
            dist = np.linalg.norm([0.7, 0.2, 0.1])
            assert abs(got - (4 / 3 * np.pi - np.pi * (4 + dist) * (2 - dist) ** 2 / 12)) < 0.02, got
        for o in (a, b, r):
            bpy.data.objects.remove(o)


def test_disjoint_intersection_is_reported_not_crashed(tmp_path):
    run_addon(tmp_path, body_disjoint_intersection_is_reported_not_crashed)


def body_disjoint_intersection_is_reported_not_crashed():
    import bpy

    a = add("SPHERE")
    b = add("SPHERE", location=(10, 0, 0))
    select(a, b, active=a)
    try:
        bpy.ops.object.polyprim_boolean(operation="INTERSECT")
    except RuntimeError as exc:  # headless Blender raises an operator's error report
        assert "bounds do not overlap, so the intersection is empty" in str(exc), exc
    else:
        raise AssertionError("a disjoint intersection was not reported")
    # Nothing half-made: the two operands are still there, visible, and no result object was left.
    assert {o.name for o in bpy.data.objects} == {a.name, b.name}
    assert not a.hide_get() and not b.hide_get()
