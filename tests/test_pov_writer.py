"""``dumps``: random shape trees are written and read back to identical coefficients, transforms and CSG."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import polyprims
from polyprims.errors import PolyprimsError
from polyprims.polynomial import term_count
from polyprims.pov.semantics import povray_safe
from polyprims.shapes import CSG, Poly

from test_pov_conformance import assert_same_tree

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
nice = st.floats(-10, 10, allow_nan=False)


@st.composite
def affine(draw):
    m = np.eye(4)
    m[:3, :4] = np.array(draw(st.lists(nice, min_size=12, max_size=12))).reshape(3, 4)
    if abs(np.linalg.det(m[:3, :3])) < 1e-6:
        m[:3, :3] += 3 * np.eye(3)
    return m


@st.composite
def leaf(draw):
    kind = draw(st.sampled_from(["poly", "cubic", "quartic", "quadric", "plane", "polynomial"]))
    if kind == "plane":
        normal = draw(st.lists(nice, min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 1e-6))
        shape = Poly.from_pov("plane", [*normal, draw(finite)])
    elif kind == "polynomial":
        order = draw(st.integers(1, 6))
        exps = st.tuples(st.integers(0, order), st.integers(0, order), st.integers(0, order)).filter(
            lambda e: sum(e) <= order
        )
        shape = Poly.from_terms(draw(st.dictionaries(exps, finite, max_size=6)), order=order)
    else:
        order = {"cubic": 3, "quartic": 4, "quadric": 2}.get(kind) or draw(st.integers(2, 6))
        count = 10 if kind == "quadric" else term_count(order)
        values = draw(st.lists(finite, min_size=count, max_size=count))
        shape = Poly.from_pov(kind, values, order=order if kind == "poly" else None)
    shape.sturm = draw(st.booleans())
    return shape


@st.composite
def tree(draw, depth=2):
    if depth == 0 or draw(st.booleans()):
        shape = draw(leaf())
    else:
        op = draw(st.sampled_from(["union", "intersection", "difference", "merge"]))
        shape = CSG(op, draw(st.lists(tree(depth=depth - 1), min_size=1, max_size=3)))
    if draw(st.booleans()):
        shape = shape.transformed(draw(affine()))
    shape.inverse = draw(st.booleans())
    if draw(st.integers(0, 3)) == 0:
        shape.clipped_by = [draw(leaf())]
    if draw(st.integers(0, 3)) == 0:
        shape.pigment = tuple(draw(st.lists(st.floats(0, 1), min_size=5, max_size=5)))
    return shape


@settings(max_examples=80, deadline=None)
@given(tree())
def test_random_trees_round_trip(shape):
    text = polyprims.dumps(shape)
    again = polyprims.loads(text, filename="dumped.pov")
    assert len(again.objects) == 1
    safe = povray_safe(shape)  # inverse/difference over clipped shapes made explicit, as POV-Ray reads them
    assert_same_tree(safe, again.objects[0])
    pts = np.random.default_rng(0).uniform(-3, 3, (2000, 3))
    np.testing.assert_array_equal(again.objects[0].inside(pts), shape.inside(pts))  # the same solid
    if not any(leaf.kind == "plane" for leaf in _all_leaves(shape)):  # planes are renormalised on reading
        assert polyprims.dumps(again.objects[0]) == text


def _all_leaves(shape):
    found = [shape] if isinstance(shape, Poly) else [leaf for c in shape.children for leaf in _all_leaves(c)]
    return found + [leaf for c in shape.clipped_by for leaf in _all_leaves(c)]


def test_scene_with_declared_objects_round_trips():
    scene = polyprims.loads(
        "#declare Ring = torus { 1, 0.25 translate y }\nobject { Ring rotate 30*x }\nbox { -1, 1 }\n"
    )
    again = polyprims.loads(polyprims.dumps(scene))
    assert list(again.declared) == ["Ring"] and len(again.objects) == 2
    assert_same_tree(scene.declared["Ring"], again.declared["Ring"])
    for a, b in zip(scene.objects, again.objects, strict=False):
        assert_same_tree(a, b)
    assert "box { <-1.0, -1.0, -1.0>, <1.0, 1.0, 1.0>" in polyprims.dumps(scene)  # boxes stay boxes


def test_bounds_survive_the_round_trip():
    torus = polyprims.loads("torus { 2, 0.5 translate <1, 2, 3> }").objects[0]
    again = polyprims.loads(polyprims.dumps(torus)).objects[0]
    np.testing.assert_allclose(again.finite_bounds(), torus.finite_bounds())


def test_unwritable_input_is_a_clear_error():
    with pytest.raises(PolyprimsError, match="not an SDL identifier"):
        polyprims.dumps(polyprims.Scene([], {"bad name": Poly.from_pov("plane", [0, 1, 0, 0])}, []))
    with pytest.raises(PolyprimsError, match="cannot write"):
        polyprims.dumps(["not a shape"])
