"""Undo and redo of polyprim edits in headless Blender.

Blender starts without an undo stack in background mode; ``bpy.ops.ed.undo_push`` creates it (the
documented exception for scripts, Blender issue #60934). After each operator the test pushes a step,
as the interface does after every operator with the ``UNDO`` flag, then steps back and forth with the
real ``ed.undo`` / ``ed.redo`` operators. Object references do not survive a memfile undo, so objects
are looked up by name after every step.
"""

from blender_fixtures import blender_arrays, needs_bpy, ok, run_addon, select

pytestmark = needs_bpy


def push(message):
    import bpy

    ok(bpy.ops.ed.undo_push(message=message))


def obj(name):
    import bpy

    return bpy.data.objects[name]


def extent(o):
    v, _f, _src = blender_arrays(o)
    return float(v[:, 0].max())


def state(name):
    """Return the exact coefficients, face count and extent of the mesh."""
    return obj(name).polyprim.coefficients, len(obj(name).data.polygons), extent(obj(name))


def remeshes_on_update():
    import bpy
    from polyprims_addon.operators.session import SESSION

    before = SESSION.remeshes
    bpy.context.view_layer.update()
    return SESSION.remeshes - before


def test_undo_redo_of_a_coefficient_edit_restores_equation_and_mesh(tmp_path):
    run_addon(tmp_path, body_undo_redo_of_a_coefficient_edit_restores_equation_and_mesh)


def body_undo_redo_of_a_coefficient_edit_restores_equation_and_mesh():
    import bpy

    push("start")
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", resolution=32))
    name = bpy.context.active_object.name
    push("add sphere")
    before = state(name)
    assert abs(before[2] - 1) < 0.01, before
    ok(bpy.ops.object.polyprim_term_set(i=0, j=0, k=0, value="-0.25"))  # radius 1 -> 0.5
    bpy.context.view_layer.update()
    push("edit constant term")
    edited = state(name)
    assert abs(edited[2] - 0.5) < 0.01 and obj(name).polyprim.remesh_count == 2, edited

    ok(bpy.ops.ed.undo())
    undone = state(name)
    assert undone == before, (undone, before)  # bit-identical coefficients, the same mesh
    assert obj(name).polyprim.remesh_count == 1
    assert remeshes_on_update() == 0  # the restored mesh matches the restored equation: nothing to redo

    ok(bpy.ops.ed.redo())
    assert state(name) == edited
    assert remeshes_on_update() == 0

    # live editing still works after undo and redo (the depsgraph handler survives the memfile reload)
    ok(bpy.ops.ed.undo())
    select(obj(name))
    ok(bpy.ops.object.polyprim_term_set(i=0, j=0, k=0, value="-0.0625"))  # radius 0.25
    bpy.context.view_layer.update()
    assert abs(extent(obj(name)) - 0.25) < 0.01, extent(obj(name))
    assert obj(name).polyprim.remesh_count == 2

    # undoing the add removes the object
    ok(bpy.ops.ed.undo())
    assert name not in bpy.data.objects, list(bpy.data.objects)


def test_undo_redo_of_a_boolean_and_of_an_operand_move(tmp_path):
    run_addon(tmp_path, body_undo_redo_of_a_boolean_and_of_an_operand_move)


def body_undo_redo_of_a_boolean_and_of_an_operand_move():
    import bpy

    push("start")
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", resolution=32))
    a = bpy.context.active_object.name
    ok(bpy.ops.mesh.primitive_polyprim_add(preset="SPHERE", resolution=32, location=(1.2, 0, 0)))
    b = bpy.context.active_object.name
    push("add spheres")
    select(obj(a), obj(b))
    ok(bpy.ops.object.polyprim_boolean(operation="INTERSECT"))
    result = bpy.context.active_object.name
    push("intersect")
    assert obj(a).hide_get() and obj(b).hide_get()
    lens = len(obj(result).data.polygons)
    assert lens > 0

    obj(b).location.x = 0.6  # a deeper lens: the live result updates
    bpy.context.view_layer.update()
    push("move operand")
    deeper = len(obj(result).data.polygons)
    assert deeper > lens and obj(result).polyprim.remesh_count == 2

    ok(bpy.ops.ed.undo())
    assert abs(obj(b).location.x - 1.2) < 1e-6
    assert len(obj(result).data.polygons) == lens and obj(result).polyprim.remesh_count == 1
    assert remeshes_on_update() == 0
    ok(bpy.ops.ed.redo())
    assert len(obj(result).data.polygons) == deeper and remeshes_on_update() == 0

    ok(bpy.ops.ed.undo())
    ok(bpy.ops.ed.undo())  # before the boolean: no result, operands shown again
    assert result not in bpy.data.objects
    assert not obj(a).hide_get() and not obj(b).hide_get()
    ok(bpy.ops.ed.redo())  # the boolean is back, with its operands, and still live
    assert obj(result).polyprim.operands[1].object == obj(b) and obj(a).hide_get()
    obj(b).location.x = 0.9
    bpy.context.view_layer.update()
    assert obj(result).polyprim.remesh_count == 2 and lens < len(obj(result).data.polygons) < deeper
