"""``dumps`` of a scene built in code, as the Blender export builds it: declarations used again by name.

A leaf is ``intersection { primitive, box }`` sharing one placement, a boolean result is a CSG of the
very shapes declared before it, and the top-level objects are declared shapes too: the writer puts
``object { Name }`` where a declared shape is used again, keeps a placed box a ``box``, and POV-Ray
reads the text with the same ``inside()``.
"""

import shutil

import numpy as np
import pytest
from povray_oracle import POVRAY_SKIP_REASON, povray_inside
from test_pov_conformance import assert_same_tree

import polyprims
from polyprims import CSG, Poly, Scene, presets
from polyprims.pov.semantics import povray_safe
from polyprims.transforms import rotation, translation

needs_povray = pytest.mark.skipif(shutil.which("povray") is None, reason=POVRAY_SKIP_REASON)


def box(lo, hi):
    """Six planes in the order ``box { lo, hi }`` is read in (so that trees compare equal after reading)."""
    planes = []
    for axis, unit in enumerate(np.eye(3)):
        planes += [Poly.from_pov("plane", [*unit, hi[axis]]), Poly.from_pov("plane", [*-unit, -lo[axis]])]
    return CSG("intersection", planes, local_bounds=(lo, hi))


def boxed(shape, lo, hi, matrix, pigment=None):
    return CSG("intersection", [shape.transformed(matrix), box(lo, hi).transformed(matrix)], pigment=pigment)


def exported_scene():
    ball = Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, 0, 0, 0, -1])
    torus = Poly.from_pov("quartic", presets.get("TORUS").polynomial.padded(4).to_pov_vector())
    place = translation((0.8, 0.2, 0)) @ rotation((20, 10, 0))
    a = boxed(ball, (-1.2, -1.2, -1.2), (1.2, 1.2, 1.2), np.eye(4))
    b = boxed(torus, (-1.5, -0.5, -1.5), (1.5, 0.5, 1.5), place, pigment=(1, 0.25, 0, 0, 0))
    cut = CSG("difference", [a, b], pigment=(0.2, 0.4, 0.6, 0, 0))
    alone = boxed(ball, (-1, -1, -1), (1, 0.5, 1), translation((4, 0, 0)))
    declared = {"Ball": a, "Ring": b, "Cut_Ball": cut, "Alone": alone}
    return Scene(objects=[cut, alone], declared=declared)


def test_declared_shapes_are_used_again_by_name_and_read_back_the_same():
    scene = exported_scene()
    text = polyprims.dumps(scene)
    cut = text[text.index("#declare Cut_Ball =") : text.index("#declare Alone =")]
    assert "object { Ball }" in cut and "object { Ring }" in cut and "quartic" not in cut
    assert text.rstrip().endswith("object { Cut_Ball }\n\nobject { Alone }")
    assert text.count("box {") == 3 and text.count("plane {") == 0  # placed boxes stay boxes
    again = polyprims.loads(text, filename="exported.pov")
    assert list(again.declared) == list(scene.declared)
    for name, shape in scene.declared.items():
        assert_same_tree(povray_safe(shape), again.declared[name])
    assert [o.name for o in again.objects] == ["Cut_Ball", "Alone"]
    assert [c.name for c in again.declared["Cut_Ball"].children] == ["Ball", "Ring"]
    pts = np.random.default_rng(3).uniform(-2, 5, (4000, 3))
    for mine, read in zip(scene.objects, again.objects, strict=True):
        np.testing.assert_array_equal(read.inside(pts), mine.inside(pts))


def test_a_clipped_shape_is_written_in_full_where_it_is_used():
    clipped = Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, 0, 0, 0, -1])
    clipped.clipped_by = [Poly.from_pov("plane", [0, 1, 0, 0])]
    ball = Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, 0, 0, 0, -4])
    ball.bounded_by = box((-2, -2, -2), (2, 2, 2))
    diff = CSG("difference", [ball, clipped])
    scene = Scene(objects=[diff], declared={"Cap": clipped, "Hollow": diff})
    text = polyprims.dumps(scene)
    hollow = text[text.index("#declare Hollow =") : text.rindex("object { Hollow }")]
    assert "object { Cap" not in hollow and "-1.0" in hollow  # Cap in full (made POV-safe: complemented)
    assert text.rstrip().endswith("object { Hollow }")  # at the top level, a name is always enough
    again = polyprims.loads(text)
    pts = np.random.default_rng(4).uniform(-2.5, 2.5, (4000, 3))
    np.testing.assert_array_equal(again.objects[0].inside(pts), diff.inside(pts))


@needs_povray
def test_povray_reads_the_references_with_the_same_inside():
    scene = exported_scene()
    text = polyprims.dumps(scene)
    pts = np.random.default_rng(5).uniform(-2, 5, (3000, 3))
    got = povray_inside(["object { Cut_Ball }", "object { Alone }"], pts, prelude=text.split("\n", 2)[2])
    for mine, theirs in zip(scene.objects, got, strict=True):
        want = mine.inside(pts)
        near = np.zeros(len(pts), bool)
        for leaf in mine.leaves():
            w = leaf.world_polynomial()
            near |= np.abs(w(pts)) / np.maximum(np.linalg.norm(w.gradient(pts), axis=1), 1e-300) < 1e-6
        assert want.any() and np.array_equal(theirs[~near], want[~near])
