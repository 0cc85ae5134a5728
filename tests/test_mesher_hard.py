"""The mesher on the hard cases of docs/HARD_CASES.md: singular surfaces, thin features, nodes and box faces."""

import numpy as np
import pytest

from polyprims import presets
from polyprims.meshing.leaf import mesh_leaf
from polyprims.meshing.squarefree import square_free_part
from polyprims.polynomial import pov_terms
from polyprims.shapes import Poly

from mesher_helpers import ONE, X, Y, Z, check_no_thin_triangles, tight, torus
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
    # which differs between the 3.11 and 3.13 environments; the test_weld_* tests below
    # check the merging per sheet and the nudging themselves.


def test_weld_merges_per_sheet_what_would_pinch():
    from polyprims.meshing.weld import weld

    # Two closed tetrahedra whose apexes (vertices 0 and 4) sit on the same grid node (key 0): merged per
    # sheet (they share no triangle), so each keeps its own vertex, both exactly at the node; no nudge.
    tet = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    verts = np.array(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0], [-1, 0, 0], [0, -1, 0], [0, 0, -1]], dtype=float
    )
    faces = np.concatenate([tet, tet + 4])
    keys = np.array([0, 11, 12, 13, 0, 15, 16, 17])
    nudge = np.zeros((8, 3))
    nudge[0], nudge[4] = [0.1, 0.1, 0.1], [-0.1, -0.1, -0.1]
    v, f, _, nudged = weld(verts, faces, keys, np.zeros(8, np.int8), nudge, 1)
    assert nudged == 0 and len(v) == 8 and len(f) == 8
    assert f[0, 0] != f[4, 0] and np.array_equal(v[f[0, 0]], v[f[4, 0]])
    # Without a pinch the shared node is merged: one tetrahedron's apex twice is one vertex.
    v1, f1, _, nudged1 = weld(verts[:4], tet, keys[:4], np.zeros(4, np.int8), nudge[:4], 1)
    assert nudged1 == 0 and len(v1) == 4


def test_weld_nudges_apart_what_pinches_per_sheet_too():
    from polyprims.meshing.weld import weld

    # Nodes A (vertices 0, 1) and B (2, 3); each pair shares a triangle, so each node is one sheet, but
    # merging both would use the edge A -> B twice: the four vertices are moved ``reach`` along their edges.
    faces = np.array([[0, 2, 4], [2, 0, 5], [1, 3, 6], [3, 1, 7], [0, 1, 8], [3, 2, 9]])
    keys = np.array([0, 0, 1, 1, 14, 15, 16, 17, 18, 19])
    verts = np.array(
        [[0, 0, 0]] * 2
        + [[1, 0, 0]] * 2
        + [[0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1], [0.5, 0, -1]]
        + [[0, 1, 1], [1, 1, 1]]
    )
    nudge = np.zeros((10, 3))
    nudge[[0, 2]], nudge[[1, 3]] = [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]
    v, f, flags, nudged = weld(verts, faces, keys, np.zeros(10, np.int8), nudge, 2, reach=1e-9)
    assert nudged == 4 and len(v) == 10 and np.array_equal(flags[:4] & 4, [4] * 4)
    np.testing.assert_allclose(np.linalg.norm(v[:4] - verts[:4], axis=1), 1e-9, rtol=1e-6)
    edges = f[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    assert len(np.unique(edges, axis=0)) == len(edges)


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


# ---------------------------------------------------------------------------------------------- rounding level
def _distance_to_factors(points, factors):
    """Distance estimate |g| / |grad g| of points (N, 3) to the nearest of the exact factors' surfaces."""
    out = np.full(len(points), np.inf)
    for g in factors:
        value, grad = (
            g.evaluate(points),
            (g.world_polynomial().gradient(points) if isinstance(g, Poly) else g.gradient(points)),
        )
        out = np.minimum(out, np.abs(value) / np.linalg.norm(grad, axis=1))
    return out


def _surface_vertices(m):
    on = np.zeros(len(m.vertices), bool)
    on[m.faces[m.face_source >= 0].ravel()] = True
    on[m.faces[m.face_source < 0].ravel()] = False
    return m.vertices[on]


def _quartic(terms):
    """POV's quartic vector (35 values) of sparse terms {(i, j, k): c}."""
    return [terms.get(tuple(e), 0.0) for e in pov_terms(4).tolist()]


def _torus(big, small, centre=(0.0, 0.0, 0.0)):
    x, y, z = X - ONE * centre[0], Y - ONE * centre[1], Z - ONE * centre[2]
    return tight((x**2 + y**2 + z**2 + ONE * (big**2 - small**2)) ** 2 - (x**2 + z**2) * (4 * big**2))


def _sphere(r, centre=(0.0, 0.0, 0.0)):
    x, y, z = X - ONE * centre[0], Y - ONE * centre[1], Z - ONE * centre[2]
    return tight(x**2 + y**2 + z**2 - ONE * (r * r))


def test_a_square_written_in_decimals_is_meshed_square_free():
    # (x² + y² + z² − 0.7)² as a POV file carries it: −1.4 and 0.49 are not the binary squares of anything
    terms = {(4, 0, 0): 1, (0, 4, 0): 1, (0, 0, 4): 1, (2, 2, 0): 2, (2, 0, 2): 2, (0, 2, 2): 2}
    terms.update({(2, 0, 0): -1.4, (0, 2, 0): -1.4, (0, 0, 2): -1.4, (0, 0, 0): 0.49})
    poly = Poly.from_pov("quartic", _quartic(terms))
    assert square_free_part(poly.polynomial)[1] == "decimal"  # the float rationals have no repeated factor
    m = mesh_leaf(poly, ((-1.0,) * 3, (1.0,) * 3), 61)
    check_valid(m)
    check_no_thin_triangles(m)  # the sphere r² = 0.7 passes through grid nodes at this step (1/30)
    assert m.stats["square_free"].code == "square-free-decimal" and (m.components(), m.genus()) == (1, 0)
    assert m.volume() == pytest.approx(4 / 3 * np.pi * 0.7**1.5, rel=2e-3)
    assert _distance_to_factors(_surface_vertices(m), [_sphere(0.7**0.5)]).max() <= 1e-12


ROUNDED = {
    # name: (f multiplied out in float64, its exact factors, bounds, (parts, genus), volume of the factors' solid)
    "torus squared": (
        _torus(1.2, 0.4) ** 2,
        [_torus(1.2, 0.4)],
        ((-1.8, -0.6, -1.8), (1.8, 0.6, 1.8)),
        (1, 1),
        2 * np.pi**2 * 1.2 * 0.16,
    ),
    "torus squared, expanded off the origin": (
        _torus(1.2, 0.4, (0.3, -0.2, 0.1)) ** 2,
        [_torus(1.2, 0.4, (0.3, -0.2, 0.1))],
        ((-1.6, -0.8, -1.8), (2.2, 0.4, 2.0)),
        (1, 1),
        2 * np.pi**2 * 1.2 * 0.16,
    ),
    "sphere cubed": (
        _sphere(0.8, (0.1, 0.2, 0.3)) ** 3,
        [_sphere(0.8, (0.1, 0.2, 0.3))],
        ((-1.0,) * 3, (1.2,) * 3),
        (1, 0),
        4 / 3 * np.pi * 0.512,
    ),
    "sphere squared times a torus": (
        _sphere(0.5) ** 2 * _torus(1.2, 0.4),
        [_sphere(0.5), _torus(1.2, 0.4)],
        ((-1.8, -0.6, -1.8), (1.8, 0.6, 1.8)),
        (2, 1),
        None,  # sign(c) * g * h: inside the torus or inside the ball, not both (they are disjoint)
    ),
}


@pytest.mark.parametrize("name", list(ROUNDED))
def test_squares_known_only_to_rounding_are_meshed_square_free(name):
    f, factors, bounds, topology, volume = ROUNDED[name]
    f = tight(f)
    part, how, mults = square_free_part(f)
    assert how == "rounding" and part.degree == sum(g.degree for g in factors)
    m = mesh_leaf(f, bounds, 61)
    check_valid(m)
    check_no_thin_triangles(m)
    assert m.stats["square_free"].code == "square-free-rounding"
    assert (m.components(), m.genus()) == topology
    if volume is not None:
        assert m.volume() == pytest.approx(volume, rel=5e-3)
    size = np.max(np.subtract(bounds[1], bounds[0]))
    # within about 1e-7 is all a double root determines; the square-free part does far better
    assert _distance_to_factors(_surface_vertices(m), factors).max() <= 1e-10 * size


def test_a_rounded_square_moved_by_a_transform():
    f = tight(_torus(1.2, 0.4) ** 2)
    poly = Poly(f).rotated([30, 20, 10]).translated([0.2, 0.1, 0.0])
    m = mesh_leaf(poly, ((-2.0,) * 3, (2.0,) * 3), 61)
    check_valid(m)
    check_no_thin_triangles(m)
    assert m.stats["square_free"] and (m.components(), m.genus()) == (1, 1)
    torus = Poly(_torus(1.2, 0.4)).rotated([30, 20, 10]).translated([0.2, 0.1, 0.0])
    assert _distance_to_factors(_surface_vertices(m), [torus]).max() <= 1e-10 * 4.0


@pytest.mark.parametrize("relative", [1e-14, 1e-13])
def test_a_thin_shell_just_above_rounding_keeps_its_own_solid(relative):
    # g² − ε with ε a little above the rounding bound of the constant term (2 N u g0² = 16 u g0² ≈ 1.8e-15 g0²
    # here): not a square within rounding, so the thin shell |g| < sqrt(ε) is the solid, as POV-Ray sees it
    g = _sphere(0.8)
    shell = tight(g**2 - ONE * (relative * 0.64**2))
    assert square_free_part(shell) == (None, None, [])
    m = mesh_leaf(shell, ((-1.0,) * 3, (1.0,) * 3), 41, refine="off")
    assert m.stats["square_free"] is None and not any(msg.code.startswith("square-free") for msg in m.stats["messages"])
    inside = shell.evaluate(np.array([[0.8, 0.0, 0.0], [0.0, 0.0, 0.0], [0.9, 0.0, 0.0]])) < 0
    assert inside.tolist() == [True, False, False]  # the true solid: a shell about 1e-7 thick


THROUGH_NODES = {
    # the torus: 292 zero-area triangles before (vertices a few ulps from nodes they lie on)
    "torus at 151 nodes": (torus(1.0, 0.3), ((-1.5,) * 3, (1.5,) * 3), 151),
    "sphere r² = 0.7 at step 1/30": (_sphere(0.7**0.5), ((-1.0,) * 3, (1.0,) * 3), 61),
    "unit sphere at step 0.1": (_sphere(1.0), ((-1.2,) * 3, (1.2,) * 3), 25),
    "Cayley's nodes on grid nodes": (presets.get("CAYLEY").polynomial, ((-2.0,) * 3, (2.0,) * 3), 61),
    "Whitney's double line on grid nodes": (tight(X**2 - Y**2 * Z), ((-1.0,) * 3, (1.0,) * 3), 41),
}


@pytest.mark.parametrize("name", list(THROUGH_NODES))
def test_surfaces_through_grid_nodes_leave_no_thin_triangles(name):
    poly, bounds, res = THROUGH_NODES[name]
    m = mesh_leaf(poly, bounds, res, refine="off")
    check_valid(m)
    check_no_thin_triangles(m)
    size = np.max(np.subtract(bounds[1], bounds[0]))
    assert m.stats["max_vertex_error"] <= 1e-12 * size
