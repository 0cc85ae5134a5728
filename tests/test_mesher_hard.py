"""The mesher on the hard cases of docs/HARD_CASES.md: singular surfaces, thin features, nodes and box faces."""

import numpy as np
import pytest

from polyprims import presets
from polyprims.meshing.leaf import mesh_leaf

from mesher_helpers import ONE, X, Y, Z, tight, torus
from mesher_helpers import check_valid as check_mesh


def check_valid(m):
    """``check_mesh`` without the triangle count: manifold3d may collapse many slivers at singular points."""
    check_mesh(m, min_kept=0.0)


def chebyshev7(t):
    return t**7 * 64.0 - t**5 * 112.0 + t**3 * 56.0 - t * 7.0


def two_spheres(gap):
    c = 1.0 + gap / 2
    return tight(((X - ONE * c) ** 2 + Y**2 + Z**2 - ONE) * ((X + ONE * c) ** 2 + Y**2 + Z**2 - ONE))


CASES = {
    "kummer": (presets.get("KUMMER").polynomial, presets.get("KUMMER").bounds, None),
    "barth": (presets.get("BARTH").polynomial, presets.get("BARTH").bounds, None),
    "cayley": (presets.get("CAYLEY").polynomial, presets.get("CAYLEY").bounds, (5, 0)),
    "clebsch": (presets.get("CLEBSCH").polynomial, presets.get("CLEBSCH").bounds, (1, 3)),
    "roman": (presets.get("ROMAN").polynomial, presets.get("ROMAN").bounds, None),
    "chmutov7": (tight(chebyshev7(X) + chebyshev7(Y) + chebyshev7(Z) + ONE), ((-1.1,) * 3, (1.1,) * 3), None),
    "whitney": (tight(X**2 - Y**2 * Z), ((-1.0,) * 3, (1.0,) * 3), None),
    "heart": (presets.get("HEART").polynomial, presets.get("HEART").bounds, (1, 0)),
    "squared_sphere": (tight((X**2 + Y**2 + Z**2 - ONE) ** 2), ((-1.3,) * 3, (1.3,) * 3), (1, 0)),
}


@pytest.mark.parametrize("name", list(CASES))
def test_hard_surface_is_a_valid_manifold_on_the_surface(name):
    poly, bounds, topology = CASES[name]
    m = mesh_leaf(poly, bounds, 41, refine="off")
    check_valid(m)
    size = np.max(np.subtract(bounds[1], bounds[0]))
    assert m.stats["max_vertex_error"] <= 1e-12 * size
    if topology is not None:
        assert (m.components(), m.genus()) == topology
    # every vertex is within the box
    assert np.all(m.vertices >= np.array(bounds[0])) and np.all(m.vertices <= np.array(bounds[1]))


def test_singular_points_on_nodes_do_not_pinch():
    # Cayley's nodes (1, 1, 1) ... are grid nodes here (step 1/15): the vertices there are kept apart
    cayley = presets.get("CAYLEY").polynomial
    m = mesh_leaf(cayley, ((-2.0,) * 3, (2.0,) * 3), 61, refine="off")
    check_valid(m)
    assert m.components() == 5 and m.genus() == 0
    # Whether welding at those nodes would pinch depends on the triangulation scikit-image returns,
    # which differs between the 3.11 and 3.13 environments; test_weld_nudges_apart_what_would_pinch
    # checks the nudging itself.


def test_weld_nudges_apart_what_would_pinch():
    from polyprims.meshing.weld import weld

    # Two closed tetrahedra whose apexes (vertices 0 and 4) sit on the same grid node (key 0).
    tet = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    verts = np.array(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0], [-1, 0, 0], [0, -1, 0], [0, 0, -1]], dtype=float
    )
    faces = np.concatenate([tet, tet + 4])
    keys = np.array([0, 11, 12, 13, 0, 15, 16, 17])
    nudge = np.zeros((8, 3))
    nudge[0], nudge[4] = [0.1, 0.1, 0.1], [-0.1, -0.1, -0.1]
    v, f, _, nudged = weld(verts, faces, keys, np.zeros(8, np.int8), nudge, 1)
    assert nudged == 2 and len(v) == 8 and len(f) == 8
    assert not np.array_equal(v[f[0, 0]], v[f[4, 0]])
    # Without a pinch the shared node is merged: one tetrahedron's apex twice is one vertex.
    v1, f1, _, nudged1 = weld(verts[:4], tet, keys[:4], np.zeros(4, np.int8), nudge[:4], 1)
    assert nudged1 == 0 and len(v1) == 4


def test_thin_torus_auto_refines_to_one_part_of_genus_one():
    poly = torus(1.0, 0.01)
    bounds = ((-1.05, -0.05, -1.05), (1.05, 0.05, 1.05))  # step 0.05 at 43 nodes
    coarse = mesh_leaf(poly, bounds, 43, refine="off")
    assert coarse.stats["hidden_detached"] > 0
    assert any(w.code == "hidden-detached" for w in coarse.stats["messages"])
    m = mesh_leaf(poly, bounds, 43)
    check_valid(m)
    assert m.stats["refinements"] >= 1 and m.stats["hidden_detached"] == 0
    assert (m.components(), m.genus()) == (1, 1)
    assert m.stats["max_vertex_error"] <= 1e-12


def test_refinement_respects_the_node_budget():
    poly = torus(1.0, 0.01)
    bounds = ((-1.05, -0.05, -1.05), (1.05, 0.05, 1.05))
    m = mesh_leaf(poly, bounds, 43, max_nodes=100_000)
    assert m.stats["resolution"] == 85 and m.stats["hidden_detached"] > 0
    assert any(w.code == "refine-stopped" for w in m.stats["messages"])


def test_two_spheres_a_hair_apart():
    poly = two_spheres(1e-3)
    # the node plane x = 0 lies in the gap: two parts
    m = mesh_leaf(poly, ((-2.1, -1.1, -1.1), (2.1, 1.1, 1.1)), 43, refine="off")
    check_valid(m)
    assert m.components() == 2 and m.genus() == 0
    # shifted grid: no node in the gap, the parts fuse on the grid and the mesher says so
    m = mesh_leaf(poly, ((-2.1, -1.1, -1.1), (2.13, 1.1, 1.1)), 43, refine="off")
    check_valid(m)
    assert m.stats["hidden_crossings"] > 0 and m.stats["hidden_detached"] > 0
    assert any(w.code == "hidden-detached" for w in m.stats["messages"])


def test_two_spheres_a_hair_apart_separate_in_auto_mode():
    poly = two_spheres(1e-3)
    bounds = ((-2.1, -1.1, -1.1), (2.13, 1.1, 1.1))  # no node plane in the gap
    # Doubling the whole grid until the gap is resolved fits the default budget ...
    m = mesh_leaf(poly, bounds, 43)
    check_valid(m)
    assert (m.components(), m.genus(), m.stats["hidden_detached"]) == (2, 0, 0)
    assert m.stats["max_vertex_error"] <= 1e-12
    # ... and under a small node budget the box around the gap is refined locally instead.
    m = mesh_leaf(poly, bounds, 43, max_nodes=2_000_000)
    check_valid(m)
    assert (m.components(), m.genus(), m.stats["hidden_detached"]) == (2, 0, 0)
    assert any(w.code == "refined-locally" for w in m.stats["messages"])
    assert m.stats["max_vertex_error"] <= 1e-12  # seam vertices too
    assert m.volume() == pytest.approx(2 * 4 / 3 * np.pi, rel=5e-3)


def test_surface_on_a_box_face_and_tangent_to_node_planes():
    full = mesh_leaf(tight(X - ONE), ((-1.0,) * 3, (1.0,) * 3), 21)  # x = 1 is the box face
    check_valid(full)
    assert full.volume() == pytest.approx(8.0, rel=1e-12)
    # y = ±0.3 node planes are tangent to this torus along whole circles
    m = mesh_leaf(torus(1.0, 0.3), ((-1.5,) * 3, (1.5,) * 3), 151, refine="off")
    check_valid(m)
    assert (m.components(), m.genus()) == (1, 1)
    assert m.stats["hidden_tangencies"] > 0 and m.stats["hidden_detached"] == 0
