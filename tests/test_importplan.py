"""The import plan without Blender: which objects a POV file becomes, their boxes, names and exact coefficients.

``tests/test_blender_io.py`` drives the import operator on the same files; this checks the first stage of
that import (``polyprims.importplan``) on its own: boxes in the primitive's own axes, the order they are
taken in, names from ``#declare``, and the warnings for what a Blender polyprim cannot hold.
"""

import os

import numpy as np
import pytest

from polyprims import Poly, loads
from polyprims.importplan import CsgItem, LeafItem, Plan, leaf_box, plan_file, planes_box
from polyprims.polynomial import term_count

SCENES = "/usr/share/povray-3.7/scenes/objects/quartic"


def plan(text, **kwargs):
    return Plan(loads(text), **kwargs)


def top_names(p):
    return [p.items[i].name for i in p.top]


def test_planes_box_reads_boxes_in_any_frame_and_refuses_the_rest():
    box = loads("box { <-1, -2, -3>, <4, 5, 6> }").objects[0]
    lo, hi = planes_box(box)
    assert lo.tolist() == [-1, -2, -3] and hi.tolist() == [4, 5, 6]
    moved = box.translated((1, 0, 0)).scaled((2, 1, 1))
    lo, hi = planes_box(moved)
    assert lo.tolist() == [0, -2, -3] and hi.tolist() == [10, 5, 6]
    assert planes_box(box.rotated((0, 30, 0))) is None  # no longer axis-aligned
    assert planes_box(loads("intersection { plane { x, 1 } plane { -x, 1 } }").objects[0]) is None  # open
    assert planes_box(loads("sphere { 0, 1 }").objects[0]) is None


def test_leaf_box_order_box_then_clips_then_bounded_by_then_own_box():
    warnings = []
    sphere = loads("sphere { 0, 1 }").objects[0]
    lo, hi = leaf_box(sphere, warnings=warnings, label="s")  # its own box, padded by 2 %
    assert np.allclose(lo, -1.04) and np.allclose(hi, 1.04)
    (clipped,) = loads("sphere { 0, 1 clipped_by { box { <-2, -2, -2>, <2, 0.5, 2> } } }").objects
    lo, hi = leaf_box(clipped, warnings=warnings, label="s")
    assert lo.tolist() == [-2, -2, -2] and hi.tolist() == [2, 0.5, 2]  # a clipping box replaces the own box
    (both,) = loads(
        "sphere { 0, 1 clipped_by { box { -2, 2 } } bounded_by { box { <-3, -1, -3>, <3, 1.5, 3> } } }"
    ).objects
    lo, hi = leaf_box(both, warnings=warnings, label="s")
    assert lo.tolist() == [-2, -1, -2] and hi.tolist() == [2, 1.5, 2]  # both, intersected
    assert warnings == []
    (round_clip,) = loads("sphere { 0, 1 clipped_by { sphere { <0.5, 0, 0>, 0.25 } } }").objects
    lo, hi = leaf_box(round_clip, warnings=warnings, label="ball")
    assert np.allclose(lo, [0.25, -0.25, -0.25]) and np.allclose(hi, [0.75, 0.25, 0.25])
    assert warnings == ["ball: clipped_by is not a box; its bounding box becomes the bounds"]
    # in the primitive's own axes: a moved sphere keeps its unit box
    lo, hi = leaf_box(sphere.translated((5, 0, 0)), warnings=warnings, label="s")
    assert np.allclose(lo, -1.04) and np.allclose(hi, 1.04)


def test_boxed_leaf_is_one_leaf_with_the_box_as_bounds():
    p = plan(
        "intersection { quartic { <1,0,0,0,0,0,0,0,0,0, 0,0,0,0,0,0,0,0,0,0, 0,0,0,0,0,0,0,0,0,0, 0,0,0,0,-1> }"
        " box { <-1, -0.5, -1>, <1, 0.5, 1> } translate <0, 2, 0> pigment { rgb <1, 0, 0> } }"
    )
    (leaf,) = p.items
    assert isinstance(leaf, LeafItem) and leaf.kind == "quartic" and leaf.order == 4
    assert leaf.bounds == ((-1.0, -0.5, -1.0), (1.0, 0.5, 1.0))
    assert np.array_equal(leaf.transform[:3, 3], [0, 2, 0])
    assert leaf.pigment == (1.0, 0.0, 0.0, 0.0, 0.0)
    (box,) = plan("intersection { box { <0, 0, 0>, <1, 2, 3> } }").items  # a bare box: a plane cut by itself
    assert box.kind == "plane" and box.name == "Box" and box.bounds == ((0.0, 0.0, 0.0), (1.0, 2.0, 3.0))


def test_kinds_orders_and_exact_coefficients():
    tenths = ", ".join(["0.1"] * term_count(5))
    p = plan(
        "plane { <0, 3, 4>, 2 }\n"
        "quadric { <1, 2, 3>, <0, 0, 0>, <0, 0, 0>, -1 }\n"
        f"poly {{ 5, <{tenths}> sturm }}\n"
        "polynomial { 1, xyz(1, 0, 0): 0.1 }\n"
    )
    plane, quadric, poly, linear = p.items
    assert (plane.kind, plane.order) == ("plane", 1)
    assert plane.coefficients == pytest.approx([0.0, 0.6, 0.8, -2.0])
    assert (quadric.kind, quadric.order, len(quadric.coefficients)) == ("quadric", 2, 10)
    assert quadric.coefficients[0] == 1 and quadric.coefficients[4] == 2 and quadric.coefficients[7] == 3
    assert (poly.kind, poly.order, poly.sturm) == ("poly", 5, True)
    assert poly.coefficients == [0.1] * term_count(5)  # bit for bit
    assert (linear.kind, linear.order, linear.coefficients[3]) == ("poly", 2, 0.1)  # padded to order 2
    # an ellipsoid has its own box (padded by 2 %); the others are infinite: the scene's box, stated in a warning
    lo, hi = quadric.bounds
    assert np.allclose(hi, np.array([1, 2**-0.5, 3**-0.5]) + 0.04) and np.allclose(lo, np.negative(hi))
    assert plane.bounds == (p.scene_box.lo, p.scene_box.hi) == poly.bounds
    assert sum("infinite; meshed within <" in w for w in p.warnings) == 3


def test_csg_children_first_with_the_enclosing_box_and_warnings():
    p = plan(
        """
        #declare Lens = intersection { sphere { 0, 1 } plane { x, 0.5 inverse } clipped_by { box { -2, 2 } } }
        object { Lens }
        union { plane { y, 0 } sphere { <0, 2, 0>, 1 } inverse }
        """
    )
    lens = p.items[p.top[0]]
    assert isinstance(lens, CsgItem) and lens.name == "Lens" and lens.op == "intersection"
    assert all(c < p.top[0] for c in lens.children)
    half_space = p.items[lens.children[1]]
    assert half_space.inverse  # the lens's box: the sphere's, cut at x = 0.5 (x >= 0.5 is inside), padded by 2 %
    assert np.allclose(half_space.bounds, ((0.46, -1.04, -1.04), (1.04, 1.04, 1.04)))
    assert any("Lens: clipped_by on a CSG is ignored" in w for w in p.warnings)
    # inverse on a CSG: the dual operation on the toggled operands (De Morgan), the same solid
    (plane, ball, complemented) = p.items[3:]
    assert complemented.op == "intersection" and complemented.children == (3, 4)
    assert plane.inverse and ball.inverse and top_names(p) == ["Lens", "Intersection"]


def test_names_from_declarations_moved_copies_and_includes(tmp_path):
    (tmp_path / "lib.inc").write_text(
        "#declare Ball = sphere { 0, 1 }\n"
        "#declare Cross = quartic { <1,0,0,0,0,0,0,0,0,0, 0,0,0,0,0,0,0,0,0,0, 0,0,0,0,0,0,0,0,0,0, 0,0,0,0,-1> }\n"
    )
    main = tmp_path / "main.pov"
    main.write_text(
        '#include "lib.inc"\n'
        "#declare Egg = sphere { 0, 1 scale <1, 2, 1> }\n"
        "object { Egg translate x }\n"  # its own name
        "sphere { 0, 1 scale <1, 2, 1> }\n"  # the same text as a local declaration
        "sphere { 0, 1 translate 3 * x }\n"  # a generic sphere like the include's Ball: not named after it
        "quartic { <1,0,0,0,0,0,0,0,0,0, 0,0,0,0,0,0,0,0,0,0, 0,0,0,0,0,0,0,0,0,0, 0,0,0,0,-1> translate y }\n"
    )
    p = plan_file(main)
    assert top_names(p) == ["Egg", "Egg", "Sphere", "Cross"]
    assert isinstance(p.items[0], LeafItem) and p.items[0].kind == "quadric"


@pytest.mark.skipif(not os.path.isdir(SCENES), reason="POV-Ray sample scenes not installed")
def test_sample_scenes_top_level_names_and_trees():
    expected = {
        "torus.pov": ["Quartic"],
        "steiner.pov": ["Steiner_Surface", "Axes"],
        "piriform.pov": ["Quartic"],
        "quarpara.pov": ["Quartic"],  # intersection of a quartic and a box: one leaf
        "lemnisc2.pov": ["Union"],
    }
    for fname, names in expected.items():
        p = plan_file(os.path.join(SCENES, fname))
        assert top_names(p) == names, (fname, top_names(p))
        assert all(np.all(np.subtract(i.bounds[1], i.bounds[0]) > 0) for i in p.items if isinstance(i, LeafItem))
    quarpara = plan_file(os.path.join(SCENES, "quarpara.pov"))
    assert len(quarpara.items) == 1 and quarpara.items[0].bounds == ((-1.0,) * 3, (1.0,) * 3)
    lemniscate = plan_file(os.path.join(SCENES, "lemnisc2.pov"))
    union = lemniscate.items[lemniscate.top[0]]
    assert union.op == "union" and len(union.children) == 2
    assert all(isinstance(lemniscate.items[c], LeafItem) for c in union.children)
    # the planned leaf is the parsed primitive: same polynomial, same placement
    torus = plan_file(os.path.join(SCENES, "torus.pov"))
    (leaf,) = torus.items
    (shape,) = loads(open(os.path.join(SCENES, "torus.pov")).read(), filename=os.path.join(SCENES, "torus.pov")).objects
    assert Poly.from_pov("quartic", leaf.coefficients).polynomial == shape.polynomial
    assert np.array_equal(leaf.transform, shape.transform)
