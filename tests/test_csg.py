"""CSG by manifold3d: analytic volumes and genus, coincident and degenerate operands, clipped_by, the leaf cache."""

import numpy as np
import pytest

import polyprims
from polyprims.meshing import csg, leaf
from polyprims.errors import PolyprimsError
from polyprims.meshing.leafcache import LeafCache
from polyprims.polynomial import Polynomial
from polyprims.shapes import CSG, Poly

from csg_helpers import boundary_edges, box, crease_distances, plane, rim_distances, sphere, torus, turned_over
from mesher_helpers import check_no_thin_triangles

BIG = ((-2.0, -2.0, -2.0), (2.0, 2.0, 2.0))
RES = 64
SPHERE = 4.0 / 3.0 * np.pi


def run(shape, bounds=BIG, resolution=RES, **options):
    m = csg.mesh_tree(shape, bounds, resolution, cache=LeafCache(), **options)
    assert m.stats["status"] == "NoError"
    return m


def check_solid(m, *, genus, volume, rtol):
    """Check that the mesh is closed, manifold, of the expected genus and volume, with unit normals."""
    assert m.is_closed()
    man = m.to_manifold()
    assert man.status().name == "NoError"
    assert man.genus() == genus
    assert m.stats["genus"] == genus
    assert m.volume() == pytest.approx(volume, rel=rtol)
    assert len(np.unique(m.vertices, axis=0)) == len(m.vertices), "vertices at the same position are merged"
    assert np.allclose(np.linalg.norm(m.normals, axis=1), 1.0)
    tri = m.vertices[m.faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    agree = np.einsum("ij,ij->i", fn, m.normals[m.faces].sum(axis=1)) > 0
    lo = np.full(len(m.vertices), np.iinfo(np.int32).max)
    hi = np.full(len(m.vertices), np.iinfo(np.int32).min)
    np.minimum.at(lo, m.faces.ravel(), np.repeat(m.face_source, 3))
    np.maximum.at(hi, m.faces.ravel(), np.repeat(m.face_source, 3))
    smooth = np.all(lo[m.faces] == hi[m.faces], axis=1)  # no corner on a crease between two surfaces
    assert agree[smooth].all(), "vertex normals point out, like the faces"


def lens(r, d):
    """Volume of the intersection of two balls of radius r whose centres are d apart."""
    return np.pi * (4 * r + d) * (2 * r - d) ** 2 / 12


def test_sphere_union_sphere_volume_and_genus():
    m = run(CSG("union", [sphere(), sphere(centre=(1, 0, 0))]))
    check_solid(m, genus=0, volume=2 * SPHERE - lens(1, 1), rtol=5e-3)
    assert m.components() == 1
    assert set(np.unique(m.face_source)) == {0, 1}


def test_volume_error_is_second_order_in_the_grid_step():
    shape = CSG("union", [sphere(), sphere(centre=(1, 0, 0))])
    exact = 2 * SPHERE - lens(1, 1)
    coarse, fine = (abs(run(shape, resolution=r).volume() / exact - 1) for r in (32, 64))
    assert fine < coarse / 3  # O(h^2): the inscribed facets, not the booleans, set the error


def test_sphere_intersection_sphere_is_the_lens():
    m = run(CSG("intersection", [sphere(), sphere(centre=(1, 0, 0))]))
    check_solid(m, genus=0, volume=lens(1, 1), rtol=5e-3)


@pytest.mark.parametrize(
    "lo, hi, fraction", [((0, 0, 0), (2, 2, 2), 1 / 8), ((0, 0, -2), (2, 2, 2), 1 / 4), ((0, -2, -2), (2, 2, 2), 1 / 2)]
)
def test_sphere_intersection_box(lo, hi, fraction):
    m = run(CSG("intersection", [sphere(), box(lo, hi)]))
    check_solid(m, genus=0, volume=fraction * SPHERE, rtol=5e-3)
    on_planes = m.face_source > 0
    assert on_planes.any()
    # faces from the box planes are flat on them: some coordinate is exactly 0 there
    centres = m.vertices[m.faces[on_planes]].mean(axis=1)
    assert np.all(np.min(np.abs(centres), axis=1) < 1e-9)


def test_box_minus_sphere_is_a_frame_of_genus_five():
    r = 1.2
    cap = np.pi * (r - 1) ** 2 * (3 * r - (r - 1)) / 3
    exact = 8 - (4 / 3 * np.pi * r**3 - 6 * cap)
    m = run(CSG("difference", [box((-1, -1, -1), (1, 1, 1)), sphere(r)]))
    check_solid(m, genus=5, volume=exact, rtol=1e-2)


def test_box_minus_inner_sphere_leaves_a_cavity():
    m = run(CSG("difference", [box((-1, -1, -1), (1, 1, 1)), sphere(0.5)]))
    check_solid(m, genus=-1, volume=8 - SPHERE / 8, rtol=5e-3)  # two surfaces: chi = 4
    assert m.components() == 2


@pytest.mark.parametrize("normal, genus", [((1, 0, 0), 0), ((0, 1, 0), 1)])
def test_torus_intersection_half_space(normal, genus):
    big, small = 1.0, 0.3
    m = run(CSG("intersection", [torus(big, small), plane(normal, 0.0)]), resolution=96)
    check_solid(m, genus=genus, volume=np.pi**2 * big * small**2, rtol=1e-2)


def test_transforms_at_every_level_scale_the_volume():
    inner = CSG("union", [sphere(), sphere(centre=(1, 0, 0))]).scaled((0.5, 1.0, 1.0))
    outer = CSG("union", [inner, sphere(0.25, centre=(0, 1.5, 0))]).translated((0.3, -0.2, 0.1))
    m = run(outer)
    expected = 0.5 * (2 * SPHERE - lens(1, 1)) + SPHERE * 0.25**3
    check_solid(m, genus=-1, volume=expected, rtol=1e-2)  # manifold3d's genus 1 - chi/2 over two balls
    assert m.components() == 2
    lo, hi = m.vertices.min(axis=0), m.vertices.max(axis=0)
    assert lo == pytest.approx([0.3 - 0.5, -1.2, -0.9], abs=0.03)
    assert hi == pytest.approx([0.3 + 1.0, 1.55, 1.1], abs=0.03)


def test_inverse_leaf_makes_a_shell():
    m = run(CSG("intersection", [sphere(1.5), sphere(1.0).inverted()]))
    check_solid(m, genus=-1, volume=SPHERE * (1.5**3 - 1), rtol=5e-3)


def test_inverse_csg_is_the_complement_within_the_bounds():
    pair = CSG("union", [sphere(0.5, centre=(-0.6, 0, 0)), sphere(0.5, centre=(0.6, 0, 0))], inverse=True)
    m = run(CSG("intersection", [sphere(1.5), pair]))
    check_solid(m, genus=-2, volume=SPHERE * (1.5**3 - 2 * 0.5**3), rtol=5e-3)


def test_root_inverse_fills_the_bounds_with_box_faces():
    m = run(CSG("union", [sphere()], inverse=True))
    check_solid(m, genus=-1, volume=64 - SPHERE, rtol=5e-3)
    assert set(np.unique(m.face_source)) == {-1, 0}
    on_box = m.vertices[m.faces[m.face_source == -1]]
    assert np.all(np.isclose(np.abs(on_box), 2.0).any(axis=2))


def test_difference_subtracts_all_later_children():
    shape = CSG("difference", [sphere(1.5), sphere(0.5, centre=(-0.7, 0, 0)), sphere(0.5, centre=(0.7, 0, 0))])
    m = run(shape)
    check_solid(m, genus=-2, volume=SPHERE * (1.5**3 - 2 * 0.5**3), rtol=5e-3)


def test_merge_is_a_union():
    parts = [sphere(), sphere(centre=(1, 0, 0))]
    a, b = run(CSG("union", parts)), run(CSG("merge", parts))
    assert a.volume() == pytest.approx(b.volume(), rel=1e-12)


def test_nested_tree_volume():
    ring = CSG("difference", [sphere(1.0), sphere(0.6)])
    cut = CSG("intersection", [ring, plane((0, 1, 0), 0.0)])
    tree = CSG("union", [cut, sphere(0.3, centre=(0, 0.8, 0))])
    m = run(tree)
    expected = SPHERE * (1 - 0.6**3) / 2 + SPHERE * 0.3**3
    check_solid(m, genus=-1, volume=expected, rtol=1e-2)
    assert m.components() == 2


def test_sources_and_materials_follow_the_faces():
    red, blue = (1, 0, 0, 0, 0), (0, 0, 1, 0, 0)
    a = sphere(pigment=red)
    b = sphere(centre=(1, 0, 0), pigment=blue)
    m = run(CSG("union", [a, b]))
    assert [s.pigment for s in m.sources] == [red, blue]
    for i, centre in enumerate([(0, 0, 0), (1, 0, 0)]):
        v = m.vertices[m.faces[m.face_source == i]]
        assert np.all(np.abs(np.linalg.norm(v - centre, axis=2) - 1.0) < 1e-2)
    # a child without pigment takes its parent's
    m = run(CSG("union", [sphere(), sphere(centre=(1, 0, 0), pigment=blue)], pigment=red))
    assert [s.pigment for s in m.sources] == [red, blue]


def test_normals_are_exact_gradients_pointing_out():
    m = run(CSG("difference", [sphere(1.0), sphere(0.5, centre=(1, 0, 0))]))
    on_a = np.zeros(len(m.vertices), bool)
    on_a[m.faces[m.face_source == 0].ravel()] = True
    on_a[m.faces[m.face_source == 1].ravel()] = False
    v = m.vertices[on_a]
    assert np.allclose(m.normals[on_a], v / np.linalg.norm(v, axis=1)[:, None], atol=1e-9)
    on_b = np.zeros(len(m.vertices), bool)
    on_b[m.faces[m.face_source == 1].ravel()] = True
    on_b[m.faces[m.face_source == 0].ravel()] = False
    w = m.vertices[on_b] - (1, 0, 0)
    assert np.allclose(m.normals[on_b], -w / np.linalg.norm(w, axis=1)[:, None], atol=1e-9)


# ------------------------------------------------------------------ coincident, empty, degenerate


def test_union_with_itself_is_the_shape():
    alone = run(CSG("union", [sphere()]))
    twice = run(CSG("union", [sphere(), sphere()]))
    assert twice.volume() == pytest.approx(alone.volume(), rel=1e-12)
    assert len(twice.faces) == len(alone.faces)
    assert any(msg.code == "leaf-coincident" for msg in twice.stats["messages"])


def test_difference_with_itself_is_empty_with_a_message():
    m = run(CSG("difference", [sphere(), sphere()]))
    assert len(m.faces) == 0 and len(m.vertices) == 0
    assert any(msg.code == "result-empty" for msg in m.stats["messages"])


def test_two_coincident_planes():
    both = CSG("intersection", [CSG("union", [plane((1, 0, 0), 0.25), plane((1, 0, 0), 0.25)]), sphere()])
    m = run(both)
    h = 0.75  # cap beyond x = 0.25 is removed: ball minus the cap of height 0.75
    check_solid(m, genus=0, volume=SPHERE - np.pi * h**2 * (3 - h) / 3, rtol=5e-3)


def test_boxes_sharing_faces_subtract_cleanly():
    # the second box shares four of its faces (same planes) with the first: the classic POV-Ray overlap
    m = run(CSG("difference", [box((-1, -1, -1), (1, 1, 1)), box((0, -1, -1), (1, 1, 1))]), resolution=32)
    check_solid(m, genus=0, volume=4.0, rtol=1e-12)
    assert m.area() == pytest.approx(16.0, rel=1e-12)  # no hidden double walls on the shared planes
    # each box's planes are meshed within that box (polyprims.extents), so the shared planes are the same
    # plane in two boxes, not one cached solid used twice: coplanar faces that manifold3d still resolves
    assert m.stats["leaves_meshed"] == 12


def test_nearly_coincident_faces_still_give_a_valid_mesh():
    m = run(
        CSG("difference", [box((-1, -1, -1), (1, 1, 1)), box((0, -1 - 1e-13, -1), (1, 1 + 1e-13, 1))]), resolution=32
    )
    check_solid(m, genus=0, volume=4.0, rtol=1e-9)
    assert m.area() == pytest.approx(16.0, rel=1e-9)


def test_disjoint_intersection_is_empty():
    m = run(CSG("intersection", [sphere(0.5, centre=(-1, 0, 0)), sphere(0.5, centre=(1, 0, 0))]))
    assert len(m.faces) == 0
    assert m.stats["messages"]


def test_disjoint_finite_tree_without_bounds_is_empty_not_an_error():
    m = polyprims.mesh(
        CSG("intersection", [sphere(0.5, centre=(-1, 0, 0)), sphere(0.5, centre=(1, 0, 0))]), resolution=16
    )
    assert len(m.faces) == 0 and m.stats["messages"]


def test_disjoint_union_has_two_parts():
    m = run(CSG("union", [sphere(0.5, centre=(-1, 0, 0)), sphere(0.5, centre=(1, 0, 0))]), resolution=96)
    check_solid(m, genus=-1, volume=2 * SPHERE / 8, rtol=5e-3)
    assert m.components() == 2


@pytest.mark.parametrize(
    "bad",
    [
        Polynomial(np.zeros((3, 3, 3))),
        Polynomial.from_terms({(2, 0, 0): 1, (0, 2, 0): 1, (0, 0, 2): 1, (0, 0, 0): -1}) ** 2,
        Polynomial.from_terms({(0, 0, 0): 1.0}, order=2),
    ],
)
def test_degenerate_operand_gives_a_valid_mesh_and_a_message(bad):
    m = run(CSG("union", [sphere(), Poly(bad, "poly")]), square_free=False, refine="off")
    check_solid(m, genus=0, volume=SPHERE, rtol=5e-3)
    assert m.stats["messages"]
    m = run(CSG("intersection", [sphere(), Poly(bad, "poly")]), square_free=False, refine="off")
    # {f < 0} is empty; a squared factor's rounding may leave specks of no volume, never an invalid mesh
    assert m.is_closed() and m.volume() == pytest.approx(0.0, abs=1e-9) and m.stats["messages"]


def test_squared_factor_is_meshed_square_free_with_a_message():
    squared = Poly(Polynomial.from_terms({(2, 0, 0): 1, (0, 2, 0): 1, (0, 0, 2): 1, (0, 0, 0): -0.25}) ** 2, "poly")
    m = run(CSG("intersection", [sphere(), squared]))
    check_solid(m, genus=0, volume=SPHERE / 8, rtol=1e-2)
    assert any(msg.code == "square-free" for msg in m.stats["messages"])


def test_a_leaf_and_a_tree_report_the_same_stats_and_repeated_messages_once():
    alone = polyprims.mesh(sphere(), bounds=BIG, resolution=24)
    tree = polyprims.mesh(
        CSG("union", [sphere(), Poly(Polynomial(np.zeros((3, 3, 3))), "poly")] * 2), bounds=BIG, resolution=24
    )
    assert list(alone.stats) == list(tree.stats) and alone.stats["messages"] == []
    assert tree.stats["leaves"] == 4 and tree.stats["hidden_detached"] == 0
    assert tree.stats["max_vertex_error"] <= 1e-12 and set(tree.stats["time"]) >= {"leaves", "boolean", "total"}
    degenerate = [msg for msg in tree.stats["messages"] if msg.code == "leaf-degenerate"]
    assert len(degenerate) == 1 and degenerate[0].count == 2


def test_empty_children_list():
    m = run(CSG("union", []))
    assert len(m.faces) == 0
    assert any(msg.code == "no-children" for msg in m.stats["messages"])


def test_bounds_missing_the_shape_give_an_empty_mesh():
    m = csg.mesh_tree(sphere(0.5, centre=(5, 5, 5)), BIG, 16, cache=False)
    assert len(m.faces) == 0 and m.stats["messages"]


def test_infinite_shape_without_bounds_is_an_error():
    with pytest.raises(PolyprimsError, match="infinite"):
        polyprims.mesh(CSG("union", [plane((1, 0, 0), 0), sphere()]))
    with pytest.raises(PolyprimsError, match="infinite"):
        polyprims.mesh(plane((0, 1, 0), 0))


@pytest.mark.parametrize(
    "bounds, match",
    [(((0, 0, 0), (1, 1)), "bounds"), (((0, 0, 0), (1, 0, 1)), "x0 < x1"), (((0, 0, 0), (np.inf, 1, 1)), "finite")],
)
def test_bad_bounds_are_reported(bounds, match):
    with pytest.raises(PolyprimsError, match=match):
        polyprims.mesh(CSG("union", [sphere()]), bounds=bounds)


@pytest.mark.parametrize("res", [2, 1.5, True, 10**6])
def test_bad_resolution_is_reported(res):
    with pytest.raises(PolyprimsError, match="resolution"):
        polyprims.mesh(CSG("union", [sphere()]), bounds=BIG, resolution=res)


def test_finite_tree_gets_its_own_bounds():
    m = polyprims.mesh(CSG("intersection", [plane((0, 1, 0), 0), sphere(0.5, centre=(3, 0, 0))]), resolution=48)
    assert m.volume() == pytest.approx(SPHERE * 0.125 / 2, rel=1e-2)
    lo, hi = np.array(m.stats["bounds"])
    assert lo[0] > 2.3 and hi[0] < 3.7


def test_bounded_by_limits_the_bounds():
    shape = CSG("union", [plane((0, 1, 0), 0)], bounded_by=sphere(1.0))
    m = polyprims.mesh(shape, resolution=40)
    assert m.is_closed()
    lo, hi = m.vertices.min(axis=0), m.vertices.max(axis=0)
    assert np.all(lo > -1.2) and np.all(hi < 1.2)
    assert hi[1] == pytest.approx(0.0, abs=1e-9)


# ------------------------------------------------------------------ clipped_by


def test_clipped_by_plane_is_open_with_its_boundary_on_the_plane():
    s = sphere()
    s.clipped_by = [plane((1, 0, 0), 0.3)]
    m = polyprims.mesh(s, bounds=BIG, resolution=RES)
    assert not m.is_closed()
    assert np.all(m.face_source == 0), "no faces from the clipping plane"
    edges = boundary_edges(m.faces)
    assert len(edges) > 20
    assert np.allclose(m.vertices[edges.ravel(), 0], 0.3, atol=1e-9)
    assert m.vertices[:, 0].max() <= 0.3 + 1e-9
    assert np.all(np.abs(np.linalg.norm(m.vertices, axis=1) - 1) < 2e-2)


def test_clipped_by_sphere_boundary_lies_on_the_clipping_sphere():
    clip = sphere(0.8, centre=(0.9, 0, 0))
    shape = CSG("union", [plane((0, 1, 0), 0.0)], clipped_by=[clip])
    m = polyprims.mesh(shape, resolution=RES)
    assert not m.is_closed()
    assert np.all(m.face_source == 0)
    assert np.allclose(m.vertices[:, 1], 0.0, atol=1e-9)  # only the plane's faces remain
    edges = boundary_edges(m.faces)
    d = np.linalg.norm(m.vertices[edges.ravel()] - (0.9, 0, 0), axis=1)
    step = max(m.stats["step"])
    assert np.all(np.abs(d - 0.8) < step**2)  # on the clipping sphere's mesh: within its sagitta
    assert np.pi * 0.8**2 == pytest.approx(m.area(), rel=1e-2)


def test_clipped_csg_drops_only_the_clip_faces():
    body = CSG("difference", [sphere(1.0), sphere(0.5)])
    body.clipped_by = [plane((0, 0, 1), 0.0)]
    m = polyprims.mesh(body, bounds=BIG, resolution=RES)
    assert not m.is_closed()
    assert set(np.unique(m.face_source)) == {0, 1}
    edges = boundary_edges(m.faces)
    assert np.allclose(m.vertices[edges.ravel(), 2], 0.0, atol=1e-9)
    area = 2 * np.pi * (1.0**2 + 0.5**2)  # two open hemispheres
    assert m.area() == pytest.approx(area, rel=1e-2)


# ------------------------------------------------------------------ leaf cache


def test_changing_one_leaf_remeshes_only_that_leaf(monkeypatch):
    calls = []
    real = leaf.mesh_leaf

    def counting(poly, bounds, resolution, **kw):
        calls.append(poly)
        return real(poly, bounds, resolution, **kw)

    monkeypatch.setattr(leaf, "mesh_leaf", counting)
    cache = LeafCache()
    leaves = [sphere(0.5, centre=(x, 0, 0)) for x in (-1, 0, 1)]
    tree = CSG("union", [CSG("difference", [leaves[0], leaves[1]]), leaves[2]])
    first = csg.mesh_tree(tree, BIG, 32, cache=cache)
    assert len(calls) == 3 and first.stats["leaves_meshed"] == 3
    again = csg.mesh_tree(tree, BIG, 32, cache=cache)
    assert len(calls) == 3 and again.stats["leaves_cached"] == 3
    assert np.array_equal(first.faces, again.faces) and np.array_equal(first.vertices, again.vertices)
    changed = CSG("union", [CSG("difference", [leaves[0], sphere(0.5, centre=(0, 0.1, 0))]), leaves[2]])
    third = csg.mesh_tree(changed, BIG, 32, cache=cache)
    assert len(calls) == 4, "only the changed leaf is meshed again"
    assert third.stats["leaves_meshed"] == 1 and third.stats["leaves_cached"] == 2
    csg.mesh_tree(tree, BIG, 40, cache=cache)  # a new resolution is a new key for every leaf
    assert len(calls) == 7


def test_leaf_cache_respects_its_byte_budget():
    cache = LeafCache(max_bytes=100)
    cache.put("a", 1, nbytes=60)
    cache.put("b", 2, nbytes=60)
    assert cache.get("a") is None and cache.get("b") == 2 and cache.nbytes == 60
    cache.put("huge", 3, nbytes=1000)
    assert cache.get("huge") is None and len(cache) == 1
    tiny = LeafCache(max_bytes=0)
    m = csg.mesh_tree(CSG("union", [sphere()]), BIG, 16, cache=tiny)
    assert len(m.faces) and len(tiny) == 0


# ------------------------------------------------------------------ the public dispatcher


def test_mesh_sends_a_bare_primitive_to_the_mesher_and_trees_to_csg(monkeypatch):
    seen = []
    real_leaf, real_tree = leaf.mesh_leaf, csg.mesh_tree
    monkeypatch.setattr(leaf, "mesh_leaf", lambda *a, **k: seen.append("leaf") or real_leaf(*a, **k))
    monkeypatch.setattr(csg, "mesh_tree", lambda *a, **k: seen.append("tree") or real_tree(*a, **k))
    m = polyprims.mesh(sphere(), resolution=40)  # finite: its own bounds
    assert seen == ["leaf"] and m.is_closed()
    assert m.volume() == pytest.approx(SPHERE, rel=5e-3)
    seen.clear()
    clipped = sphere()
    clipped.clipped_by = [plane((0, 1, 0), 0.0)]
    m = polyprims.mesh(clipped, resolution=40)
    assert seen[0] == "tree" and not m.is_closed()
    seen.clear()
    polyprims.mesh(CSG("union", [sphere()]), bounds=BIG, resolution=24)
    assert seen[0] == "tree"


def test_mesh_of_a_primitive_uses_the_step_of_the_user_bounds():
    m = polyprims.mesh(sphere(0.5), bounds=BIG, resolution=41)  # step 0.1, cut down to the sphere
    assert m.stats["step"] == pytest.approx((0.1, 0.1, 0.1))
    assert np.all(m.vertices.min(axis=0) > -0.6)


def test_a_leaf_manifold3d_rejects_is_reported_and_skipped(monkeypatch):
    real = leaf.mesh_leaf

    def open_mesh(poly, bounds, resolution, **kw):
        m = real(poly, bounds, resolution, **kw)
        if poly.evaluate([[1.6, 0.0, 0.0]])[0] < 0:  # break the small ball's solid: drop one triangle
            m.faces, m.face_source = m.faces[1:], m.face_source[1:]
        return m

    monkeypatch.setattr(leaf, "mesh_leaf", open_mesh)
    m = run(CSG("union", [sphere(), sphere(0.3, centre=(1.6, 0, 0))]), resolution=24)
    check_solid(m, genus=0, volume=SPHERE, rtol=3e-2)
    assert any(msg.code == "leaf-rejected" and "NotManifold" in msg.text for msg in m.stats["messages"])


def test_resource_errors_of_the_mesher_are_not_swallowed():
    with pytest.raises(PolyprimsError, match="max_bytes"):
        csg.mesh_tree(CSG("union", [sphere()]), BIG, 64, cache=False, max_bytes=1000)


# ---------------------------------------------------------------------------------------------- rounding level
POV_TORUS = Poly.from_pov(  # the issue's quartic: POV-Ray's torus { 1, 0.9 ... } written out, R² = 1.82, r² = ...
    "quartic",
    [
        1,
        0,
        0,
        0,
        2,
        0,
        0,
        2,
        0,
        -2.18,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
        1,
        0,
        0,
        2,
        0,
        1.82,
        0,
        0,
        0,
        0,
        1,
        0,
        -2.18,
        0,
        0.6561,
    ],
)
POV_SPHERE = Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, 0, 0, 0, -1.1])

CREASE_TREES = {
    # name: (shape, bounds, resolution); 96 of the first one's crease vertices were 2e-4 off a surface before
    "issue: torus quartic ∩ sphere quadric": (CSG("intersection", [POV_TORUS, POV_SPHERE]), None, 128),
    "the same, operands swapped": (CSG("intersection", [POV_SPHERE, POV_TORUS]), None, 128),
    "difference cut by the bounds": (
        CSG("difference", [POV_TORUS, POV_SPHERE]),
        ((-1.5, -0.25, -1.5), (1.5,) * 3),
        100,
    ),
    "union with caps on two box faces": (
        CSG("union", [torus(), sphere(0.5, centre=(1, 0, 0))]),
        ((-1.6, -0.25, -1.6), (1.6, 1.6, 0.3)),
        64,
    ),
    "three spheres (triple points)": (
        CSG("intersection", [sphere(1.0), sphere(1.0, centre=(0.8, 0, 0)), sphere(1.0, centre=(0.4, 0.7, 0))]),
        None,
        64,
    ),
    "box minus sphere (planes, edges, corners)": (
        CSG("difference", [box((-1, -1, -1), (1, 1, 1)), sphere(1.2)]),
        ((-1.5,) * 3, (1.5,) * 3),
        64,
    ),
    "inverse operand": (CSG("intersection", [sphere(1.0), sphere(0.6, centre=(0.7, 0, 0)).inverted()]), None, 64),
    "three deep, rotated": (
        CSG(
            "difference",
            [
                CSG("union", [sphere(1.0), sphere(0.8, centre=(0.9, 0.2, 0))]),
                CSG("intersection", [torus(0.9, 0.3).rotated([90, 0, 0]), sphere(1.4)]),
            ],
        ),
        None,
        80,
    ),
    "shallow angle (centres 1e-4 apart)": (
        CSG("difference", [sphere(1.0), sphere(1.0, centre=(1e-4, 0, 0))]),
        ((-1.5,) * 3, (1.5,) * 3),
        48,
    ),
    "torus through grid nodes at 151, unioned": (
        CSG("union", [torus(), sphere(0.4, centre=(1.0, 0.3, 0.0))]),
        ((-1.5,) * 3, (1.5,) * 3),
        151,
    ),
}


@pytest.mark.parametrize("name", list(CREASE_TREES))
def test_every_crease_vertex_lies_on_all_its_surfaces(name):
    shape, bounds, resolution = CREASE_TREES[name]
    m = run(shape, bounds, resolution)
    size = float(np.max(np.diff(np.array(m.stats["bounds"]), axis=0)))
    verts, distance, surfaces = crease_distances(m)
    assert len(verts) == m.stats["crease_vertices"] > 0
    assert distance.max() <= 1e-12 * size, f"{np.sum(distance > 1e-12 * size)} of {len(verts)} off"
    assert m.stats["crease_vertices_off"] == 0 and not any(msg.code == "crease-off" for msg in m.stats["messages"])
    if name.startswith(("three", "box", "union with caps")):
        assert (surfaces >= 3).any()  # where creases meet, on all three
    # the moves turned no triangle over, left none thinner than manifold3d's tolerance, kept the mesh closed
    assert not turned_over(m).any()
    check_no_thin_triangles(m)
    assert m.is_closed()


def test_the_issue_creases_needed_edge_flips():
    m = run(*CREASE_TREES["issue: torus quartic ∩ sphere quadric"])
    assert m.stats["crease_flips"] > 0  # the slivers that once sent 96 vertices back
    assert m.stats["crease_vertices_snapped"] == m.stats["crease_vertices"]


def test_clipped_rims_lie_on_the_clipping_surface():
    clip = sphere(1.1)
    m = run(Poly(torus().polynomial, "quartic", clipped_by=[clip]), ((-1.5,) * 3, (1.5,) * 3), 64)
    rim, distance = rim_distances(m, clip)
    assert len(rim) > 50 and distance.max() <= 1e-12 * 3.0
    # inside a union: the rim, and the crease with the other operand
    shape = CSG("union", [Poly(torus().polynomial, "quartic", clipped_by=[clip]), sphere(0.45, centre=(0.8, 0, 0.6))])
    m = run(shape, ((-1.5,) * 3, (1.5,) * 3), 64)
    rim, distance = rim_distances(m, clip)
    assert len(rim) > 50 and distance.max() <= 1e-12 * 3.0
    verts, distance, _ = crease_distances(m)
    assert len(verts) > 20 and distance.max() <= 1e-12 * 3.0


def test_tangent_surfaces_are_counted_and_located():
    # two unit spheres 1e-9 apart: their normals agree within about 1e-9 rad along the crease, which the
    # faceted meshes cross far from where the exact surfaces do; what cannot be placed is counted and located
    m = run(CSG("union", [sphere(1.0), sphere(1.0, centre=(1e-9, 5e-10, 0))]), ((-1.5,) * 3, (1.5,) * 3), 48)
    off, tangent = m.stats["crease_vertices_off"], m.stats["crease_vertices_tangent"]
    verts, distance, _ = crease_distances(m)
    assert 0 < off == tangent == int(np.sum(distance > 1e-12 * 3.0))
    message = next(msg.text for msg in m.stats["messages"] if msg.code == "crease-off")
    assert f"{off} of {m.stats['crease_vertices']} crease vertices" in message and "tangent" in message
    assert "e.g. at (" in message
    check_no_thin_triangles(m)
    assert m.is_closed()


def test_a_square_known_only_to_rounding_in_a_tree():
    # the torus R = 1.2, r = 0.4 squared in float64: meshed by its square-free part, creases on the factor
    x, y, z, one = (Polynomial.from_terms({e: 1.0}) for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 0)))
    factor = (x**2 + y**2 + z**2 + one * (1.44 - 0.16)) ** 2 - (x**2 + z**2) * 5.76
    squared = Poly(factor * factor, "poly")
    m = run(CSG("intersection", [squared, sphere(1.3)]), ((-2.0,) * 3, (2.0,) * 3), 64)
    assert any(
        msg.code == "square-free-rounding" and msg.where == "root.intersection[0] (poly)" for msg in m.stats["messages"]
    )
    exact = Poly(factor, "quartic")
    verts, distance, _ = crease_distances(m, shown={0: exact})
    assert len(verts) > 50 and distance.max() <= 1e-10 * 4.0
    check_solid(m, genus=1, volume=2 * np.pi**2 * 1.2 * 0.16 * 0.5, rtol=0.2)  # roughly half the torus
    check_no_thin_triangles(m)


def test_vertices_the_faceted_cut_left_beyond_the_crease_are_collapsed():
    # unit spheres 1e-7 apart: the faceted meshes cross where the exact surfaces do not, leaving vertices on
    # the far side of the exact crease; edge collapses remove them, and every crease vertex is on both
    m = run(CSG("union", [sphere(1.0), sphere(1.0, centre=(1e-7, 0, 0))]), ((-1.5,) * 3, (1.5,) * 3), 48)
    assert m.stats["crease_collapses"] > 0 and m.stats["crease_vertices_off"] == 0
    verts, distance, _ = crease_distances(m)
    assert len(verts) == m.stats["crease_vertices"] > 100 and distance.max() <= 1e-12 * 3.0
    assert not turned_over(m).any() and m.is_closed()
    check_no_thin_triangles(m)
