"""Boxes of shapes side by side (``polyprims.extents``) against analytic truth, and the scene box rule.

Exact cases: a hyperboloid cut by a slab (a chess pawn's neck), a capped cylinder, a bevelled frame
piece of five planes, a box minus a half-space. Conservative everywhere: random CSG of planes and
quadrics never has an inside point outside its box.
"""

import numpy as np
import pytest

from polyprims import Poly, loads
from polyprims.extents import MARGIN, extent, finite_box, scene_box


def one(text):
    return loads(text).objects[0]


def test_hyperboloid_neck_between_two_planes_is_finite_and_exact():
    neck = one("intersection { plane { y, 5.5 } quadric { <1, -1, 1>, 0, 0, -1 } plane { -y, -2.5 } }")
    assert neck.finite_bounds() is None  # no child is finite on its own
    lo, hi = finite_box(neck)
    r = np.sqrt(1 + 5.5**2)  # the widest section, at y = 5.5
    assert np.allclose(lo, [-r, 2.5, -r]) and np.allclose(hi, [r, 5.5, r])
    moved = finite_box(neck.scaled((0.5, 1, 2)).translated((3, 0, -1)))
    assert np.allclose(moved[0], [3 - r / 2, 2.5, -1 - 2 * r]) and np.allclose(moved[1], [3 + r / 2, 5.5, -1 + 2 * r])


def test_capped_cylinder_and_open_ends():
    cap = one("intersection { quadric { <1, 0, 1>, 0, 0, -4 } plane { y, 3 } plane { -y, 0 } }")
    assert np.allclose(extent(cap), [[-2, 0, -2], [2, 3, 2]])
    # only one cap: y has its end at 3, the others stay bounded by the cylinder
    half = extent(one("intersection { quadric { <1, 0, 1>, 0, 0, -4 } plane { y, 3 } }"))
    assert np.allclose(half, [[-2, -np.inf, -2], [2, 3, 2]])
    # an inverse cylinder bounds nothing; the sphere bounds the intersection
    hole = extent(one("intersection { sphere { 0, 3 } quadric { <1, 0, 1>, 0, 0, -1 inverse } }"))
    assert np.allclose(hole, [[-3, -3, -3], [3, 3, 3]])


def test_bevelled_frame_piece_of_planes():
    piece = one(
        "intersection { plane { y, -0.15 } plane { -y, 3 } plane { -z, 35 }"
        " plane { <-1, 0, 1>, 0 } plane { <1, 0, 1>, 0 } }"
    )
    assert np.allclose(extent(piece), [[-35, -3, -35], [35, -0.15, 0]])
    tilted = one("intersection { plane { y, 1 rotate 30 * z } plane { -y, 1 rotate 30 * z } }")
    assert np.all(np.isinf(extent(tilted)))  # a tilted slab is unbounded on every axis
    assert finite_box(one("intersection { plane { x, 0 } plane { -x, -1 } }")) is None
    empty = extent(one("intersection { plane { x, 0 } plane { -x, -1 } sphere { 0, 5 } }"))  # x <= 0 and x >= 1
    assert np.any(empty[1] < empty[0])


def test_difference_subtracts_half_spaces():
    cut = extent(one("difference { box { -1, 1 } plane { -x, -0.25 } }"))  # minus x >= 0.25
    assert np.allclose(cut, [[-1, -1, -1], [0.25, 1, 1]])
    unions = extent(one("union { sphere { 0, 1 } sphere { <4, 0, 0>, 0.5 } }"))
    assert np.allclose(unions, [[-1, -1, -1], [4.5, 1, 1]])
    half = extent(one("union { sphere { 0, 1 } plane { y, 0 } }"))  # below y = 0, or in the ball
    assert np.allclose(half, [[-np.inf] * 3, [np.inf, 1, np.inf]])


@pytest.mark.parametrize("seed", range(6))
def test_random_trees_are_inside_their_boxes(seed):
    rng = np.random.default_rng(seed)

    def leaf():
        if rng.random() < 0.5:
            s = Poly.from_pov("plane", [*rng.normal(size=3), rng.normal()])
            if rng.random() < 0.5:  # an axis-aligned plane, as boxes and slabs are
                s = Poly.from_pov("plane", [*np.eye(3)[rng.integers(3)] * rng.choice([-1, 1]), rng.uniform(-1, 1)])
        else:
            diag = rng.choice([1.0, 1.0, 0.0, -0.3], size=3)
            s = Poly.from_pov("quadric", [*diag, 0, 0, 0, *rng.normal(scale=0.3, size=3), -rng.uniform(0.3, 1.5)])
        s = s.rotated(rng.choice([0, 90], size=3)).translated(rng.normal(scale=0.5, size=3))
        s.inverse = bool(rng.random() < 0.15)
        return s

    from polyprims.shapes import CSG

    def tree(depth):
        if depth == 0 or rng.random() < 0.3:
            return leaf()
        op = rng.choice(["union", "intersection", "intersection", "difference"])
        return CSG(str(op), [tree(depth - 1) for _ in range(rng.integers(2, 5))])

    for _ in range(20):
        shape = tree(3)
        box = extent(shape)
        pts = rng.uniform(-6, 6, size=(20000, 3))
        inside = pts[shape.inside(pts)]
        slack = 1e-9 * 6
        assert np.all(inside >= box[0] - slack) and np.all(inside <= box[1] + slack), (shape, box)


def test_scene_box_grows_by_the_margin_and_reaches_the_ground():
    scene = loads(
        "sphere { <0, 1, 0>, 1 } box { <2, 0, -1>, <4, 3, 1> } plane { y, -20 } intersection { plane { y, -1 } "
        "quadric { <1, -1, 1>, 0, 0, -1 } }"
    )
    sb = scene_box(scene.objects, labels=["Ball", "Box", "Ground", "Leg"])
    finite = np.array([[-1, 0, -1], [4, 3, 1]])
    m = MARGIN * 5
    assert sb.margin == pytest.approx(m) and sb.source == "the scene's finite objects"
    assert np.allclose(sb.lo, [-1 - m, -20 - m, -1 - m]) and np.allclose(sb.hi, finite[1] + m)
    assert sb.reached == ("Ground",)
    text = sb.describe()
    assert "grown by 0.5 (10% of its largest side)" in text and "reach the plane of Ground" in text


def test_scene_box_without_finite_objects_uses_the_camera_and_the_planes():
    scene = loads("plane { y, 0 } plane { x, 10 }")
    sb = scene_box(scene.objects, camera=(0, 5, -10), labels=["Ground", "Wall"])
    # the camera and its feet on both planes: (0, 0, -10) and (10, 5, -10); grown by 10 % of the largest side
    assert sb.source == "the camera position" and sb.margin == pytest.approx(1.0)
    assert np.allclose(sb.lo, [-1, -1, -11]) and np.allclose(sb.hi, [11, 6, -9])
    lo, hi = np.array(sb.lo), np.array(sb.hi)
    for plane in scene.objects:  # both planes cross the box
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(3, -1).T
        values = plane.evaluate(corners)
        assert values.min() < 0 < values.max()


def test_a_cylinder_between_planes_turned_off_the_axes():
    # a desk lamp's shade: a cylinder along x capped by two planes, all turned 35 degrees about y
    shade = one(
        "intersection { quadric { <0, 1, 1>, 0, 0, -100 } plane { x, 30 } plane { -x, 30 } rotate 35 * y "
        "translate <5, 0, 0> }"
    )
    u = np.array([np.cos(np.radians(35)), 0, -np.sin(np.radians(35))])  # the axis, POV's rotate (left-handed)
    half = 30 * np.abs(u) + 10 * np.sqrt(1 - u**2)  # the exact box of the capped cylinder
    lo, hi = finite_box(shade)
    assert np.allclose(lo, np.array([5, 0, 0]) - half) and np.allclose(hi, np.array([5, 0, 0]) + half)
    # a turned cylinder with no caps stays infinite (its rank-1 cross-section is no ellipse)
    assert finite_box(one("quadric { <0, 1, 1>, 0, 0, -1 rotate 35 * y }")) is None
