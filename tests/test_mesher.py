"""The mesher against analytic truth: volumes, areas, topology, vertex accuracy, caps, options and errors."""

import math

import numpy as np
import pytest

from polyprims.errors import PolyprimsError
from polyprims.meshdata import Mesh
from polyprims.meshing.grid import estimate_bytes, grid_axes
from polyprims.meshing.leaf import mesh_leaf
from polyprims.polynomial import Polynomial
from polyprims.shapes import Poly

from mesher_helpers import ONE, X, box, check_valid, sphere, surface_error, tight, torus


def test_sphere_volume_area_converge_and_vertices_exact():
    p = sphere()
    errs = []
    for res in (31, 61):
        m = mesh_leaf(p, box(1.3), res)
        check_valid(m)
        assert m.components() == 1 and m.genus() == 0 and m.euler() == 2
        assert np.all(m.face_source == 0)  # the sphere does not touch the box
        ball, sphere_area = 4 / 3 * math.pi, 4 * math.pi
        errs.append((abs(m.volume() - ball) / ball, abs(m.area() - sphere_area) / sphere_area))
        assert surface_error(p, m) <= 1e-12
        assert m.stats["max_vertex_error"] <= 1e-12
        # vertices lie on their grid lines: two coordinates are node coordinates
        axes = grid_axes(box(1.3), res)
        on_node = np.stack([np.isin(m.vertices[:, a], axes[a]) for a in range(3)], axis=1)
        assert np.all(on_node.sum(axis=1) >= 2)
    assert errs[1][0] < errs[0][0] / 2 and errs[1][1] < errs[0][1] / 2
    assert errs[1][0] < 3e-3 and errs[1][1] < 3e-3


def test_torus_volume_area_genus():
    big, small = 1.0, 0.3
    m = mesh_leaf(torus(big, small), box(1.5), 101)
    check_valid(m)
    assert m.components() == 1 and m.genus() == 1 and m.euler() == 0
    assert m.volume() == pytest.approx(2 * math.pi**2 * big * small**2, rel=3e-3)
    assert m.area() == pytest.approx(4 * math.pi**2 * big * small, rel=3e-3)
    assert m.stats["max_vertex_error"] <= 1e-12
    assert m.to_manifold().genus() == 1


@pytest.mark.parametrize(
    "shift,scale", [((100.0, 0.0, 0.0), 1.0), ((0.0, 0.0, 0.0), 1000.0), ((3.0, -2.0, 7.0), 0.001)]
)
def test_moved_and_scaled_torus_stays_exact(shift, scale):
    poly = Poly(torus(1.0, 0.3)).scaled((scale, scale, scale)).translated(shift)
    c, h = np.array(shift), 1.4 * scale
    m = mesh_leaf(poly, (tuple(c - h), tuple(c + h)), 61)
    check_valid(m)
    assert m.components() == 1 and m.genus() == 1
    assert m.volume() == pytest.approx(2 * math.pi**2 * 0.09 * scale**3, rel=2e-2)
    assert m.stats["max_vertex_error"] <= 1e-12 * scale
    assert m.sources == [poly]


def test_box_cuts_the_sphere_with_exact_caps():
    bounds = ((-0.5, -2.0, -2.0), (0.5, 2.0, 2.0))
    m = mesh_leaf(sphere(), bounds, 81)
    check_valid(m)
    exact = math.pi * (1.0 - 1.0 / 12.0)  # slab |x| <= 0.5 of the unit ball
    assert m.volume() == pytest.approx(exact, rel=5e-3)
    caps = m.faces[m.face_source < 0]
    assert len(caps) > 0
    xs = m.vertices[caps][:, :, 0]
    assert np.all((xs == -0.5).all(axis=1) | (xs == 0.5).all(axis=1))
    cap_normals = m.normals[np.unique(caps)]
    assert np.isfinite(cap_normals).all()
    assert m.vertices[:, 0].min() == -0.5 and m.vertices[:, 0].max() == 0.5


def test_inverse_is_the_complement_in_the_box():
    outside = Poly(sphere()).inverted()
    m = mesh_leaf(outside, box(1.5), 61)
    check_valid(m)
    assert m.components() == 2 and m.euler() == 4  # the box shell and the spherical hole
    assert m.volume() == pytest.approx(27.0 - 4 / 3 * math.pi, rel=2e-3)
    # normals of the sphere surface point into the hole (out of the solid)
    on_sphere = np.abs(np.linalg.norm(m.vertices, axis=1) - 1.0) < 1e-9
    assert np.all(np.einsum("ij,ij->i", m.normals[on_sphere], m.vertices[on_sphere]) < 0)


def test_normals_are_outward_gradients():
    m = mesh_leaf(sphere(), box(1.2), 41)
    r = np.linalg.norm(m.vertices, axis=1)
    assert np.allclose(m.normals, m.vertices / r[:, None], atol=1e-12)


def test_plane_through_nodes_is_exact_and_valid():
    p = tight(X - ONE * 0.5)  # x = 0.5 is a node plane at 41 nodes on [-1, 1]
    m = mesh_leaf(p, box(1.0), 41)
    check_valid(m)
    assert m.volume() == pytest.approx(1.5 * 4.0, rel=1e-12)
    assert m.area() == pytest.approx(2 * 1.5 * 2 + 2 * 1.5 * 2 + 4 + 4, rel=1e-12)
    assert m.stats["max_vertex_error"] == 0.0


def test_sphere_through_grid_nodes():
    # step 0.1: the nodes (±1, 0, 0), (0, ±1, 0), (0, 0, ±1) and (0.6, 0.8, 0) ... lie on the surface
    for poly, shells in ((Poly(sphere()), 1), (Poly(sphere()).inverted(), 2)):
        m = mesh_leaf(poly, box(1.2), 25)
        check_valid(m)
        assert m.components() == shells and m.genus() == 0
        assert m.stats["max_vertex_error"] <= 1e-12


def test_squared_sphere_shows_its_surface():
    p = tight(sphere() ** 2)
    assert np.all(p.evaluate(np.random.default_rng(0).uniform(-1.3, 1.3, (1000, 3))) >= 0)  # no inside at all
    m = mesh_leaf(p, box(1.3), 41)
    check_valid(m)
    assert m.stats["square_free"] and m.stats["square_free"].code == "square-free"
    assert m.volume() == pytest.approx(4 / 3 * math.pi, rel=1e-2)
    assert m.stats["max_vertex_error"] <= 1e-12
    empty = mesh_leaf(p, box(1.3), 41, square_free=False)
    assert len(empty.faces) == 0 and empty.stats["square_free"] is None


@pytest.mark.parametrize("solver", ["sturm", "closed"])
def test_solvers_agree(solver):
    base = mesh_leaf(torus(), box(1.5), 41)
    other = mesh_leaf(torus(), box(1.5), 41, solver=solver)
    assert other.stats["solver"] == solver
    assert np.array_equal(base.faces, other.faces)
    assert np.allclose(base.vertices, other.vertices, rtol=0, atol=1e-14)


def test_sturm_flag_is_honoured_in_auto_mode():
    poly = Poly(sphere(), sturm=True)
    assert mesh_leaf(poly, box(1.2), 21).stats["solver"] == "sturm"
    assert mesh_leaf(Poly(sphere()), box(1.2), 21).stats["solver"] == "auto"


def test_stats_report_stages_and_counts():
    m = mesh_leaf(sphere(), box(1.2), 31)
    st = m.stats
    for key in ("grid", "marching_cubes", "vertices", "weld_normals", "hidden", "total"):
        assert st["time"][key] >= 0
    assert st["vertices"] == len(m.vertices) and st["triangles"] == len(m.faces)
    assert st["grid"] == (31, 31, 31) and st["resolution"] == 31
    assert st["hidden_crossings"] == 0 and st["hidden_detached"] == 0 and st["messages"] == []


def test_hidden_scan_can_be_skipped_when_not_refining():
    scanned = mesh_leaf(torus(), box(1.5), 31, refine="off")
    quick = mesh_leaf(torus(), box(1.5), 31, refine="off", scan_hidden=False)
    assert np.array_equal(scanned.faces, quick.faces) and np.array_equal(scanned.vertices, quick.vertices)
    assert quick.stats["hidden_crossings"] is None and "hidden" not in quick.stats["time"]
    with pytest.raises(PolyprimsError, match="scan_hidden=False needs refine='off'"):
        mesh_leaf(torus(), box(1.5), 31, scan_hidden=False)


def test_empty_and_full_boxes():
    far = mesh_leaf(sphere(c=(10.0, 0.0, 0.0)), box(1.0), 11)
    assert len(far.faces) == 0 and far.volume() == 0.0
    full = mesh_leaf(sphere(r=10.0), box(1.0), 11)
    check_valid(full)
    assert full.volume() == pytest.approx(8.0, rel=1e-12)
    assert np.all(full.face_source == -1)


def test_anisotropic_box_keeps_the_step():
    axes = grid_axes(((0.0, 0.0, 0.0), (2.0, 0.5, 1.0)), 41)
    assert [len(a) for a in axes] == [41, 11, 21]
    assert all(a[0] == lo and a[-1] == hi for a, lo, hi in zip(axes, (0, 0, 0), (2.0, 0.5, 1.0), strict=True))


def test_bad_input_messages():
    with pytest.raises(PolyprimsError, match="resolution"):
        mesh_leaf(sphere(), box(1), 1)
    with pytest.raises(PolyprimsError, match="bounds"):
        mesh_leaf(sphere(), ((0, 0, 0), (1, -1, 1)), 11)
    with pytest.raises(PolyprimsError, match="bounds"):
        mesh_leaf(sphere(), ((0, 0, 0), (1, np.inf, 1)), 11)
    with pytest.raises(PolyprimsError, match="solver"):
        mesh_leaf(sphere(), box(1), 11, solver="newton")
    with pytest.raises(PolyprimsError, match="refine"):
        mesh_leaf(sphere(), box(1), 11, refine="yes")
    with pytest.raises(PolyprimsError, match="zero"):
        mesh_leaf(Polynomial.from_terms({}, order=2), box(1), 11)


def test_memory_budget_refuses_before_allocating():
    need = estimate_bytes((2001, 2001, 2001))
    with pytest.raises(PolyprimsError, match=r"resolution 2001 needs about .* GiB .* max_bytes=1\.00 GiB"):
        mesh_leaf(sphere(), box(1), 2001, max_bytes=1 << 30)
    assert need > 8 * 2001**3 * 0.5


def test_mesh_files_and_manifold_round_trip(tmp_path):
    m = mesh_leaf(sphere(), ((-0.5, -2.0, -2.0), (0.5, 2.0, 2.0)), 21)
    for suffix in (".ply", ".obj", ".stl"):
        path = tmp_path / f"m{suffix}"
        m.write(path)
        assert path.stat().st_size > 0
    text = (tmp_path / "m.obj").read_text().splitlines()
    assert sum(line.startswith("v ") for line in text) == len(m.vertices)
    assert sum(line.startswith("f ") for line in text) == len(m.faces)
    head = (tmp_path / "m.ply").read_bytes()[:400].decode("ascii", "replace")
    assert f"element vertex {len(m.vertices)}" in head and f"element face {len(m.faces)}" in head
    assert (tmp_path / "m.stl").stat().st_size == 84 + 50 * len(m.faces)
    with pytest.raises(PolyprimsError, match="unknown mesh format"):
        m.write(tmp_path / "m.xyz")
    back = Mesh.from_manifold(m.to_manifold(), sources=m.sources)
    assert back.volume() == pytest.approx(m.volume(), rel=1e-12)
    assert set(np.unique(back.face_source)) == {-1, 0}
    assert back.area() == pytest.approx(m.area(), rel=1e-12)


def test_mesh_measures_on_a_cube():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    f = np.array(
        [
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ]
    )
    m = Mesh(v * 2 + 100.0, f)
    assert m.volume() == pytest.approx(8.0, rel=1e-12)
    assert m.area() == pytest.approx(24.0, rel=1e-12)
    assert m.is_closed() and m.euler() == 2 and m.genus() == 0 and m.components() == 1
    opened = Mesh(v, f[:-1])
    assert not opened.is_closed() and opened.genus() is None
    assert np.isfinite(m.normals).all()
