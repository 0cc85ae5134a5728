"""Meshing ``clipped_by`` results to a tolerance: the closed solid refined, then its clipping faces dropped.

The distance check is the independent one of ``tests/test_tolerance.py`` (samples inside every triangle moved
along lines to the nearest root of the primitive, by the certified univariate solver); the rim is checked
against the clipping surfaces' exact distance functions (a plane, a sphere), the areas against closed forms
(a sphere cap's ``2 pi R h``) or a fine uniform mesh.
"""

import numpy as np
import pytest

import polyprims
from polyprims.meshing import csg
from polyprims.shapes import CSG, Poly
from tests.mesher_helpers import ONE, X, Y, Z, sphere, tight, torus
from tests.test_tolerance import independent_deviation


def _clipped(shape, *clippers):
    shape.clipped_by = list(clippers)
    return shape


def _ball_by_plane():
    """Return the unit sphere clipped by y < 0.3 (a cap of height 1.3) and its bounds."""
    return _clipped(Poly(sphere(), "quadric"), Poly(tight(Y - ONE * 0.3), "plane")), ((-1.2,) * 3, (1.2,) * 3)


def _torus_by_sphere():
    """Return POV's torus (R = 1, r = 0.3) clipped by the unit sphere about (1, 0, 0) and its bounds."""
    return _clipped(Poly(torus(), "quartic"), Poly(sphere(1.0, (1, 0, 0)), "quadric")), ((-1.5,) * 3, (1.5,) * 3)


# name -> (shape and bounds, signed distance to the clipping surface (< 0 inside))
CASES = {
    "ball-plane": (_ball_by_plane, lambda p: p[:, 1] - 0.3),
    "torus-sphere": (_torus_by_sphere, lambda p: np.linalg.norm(p - [1.0, 0.0, 0.0], axis=1) - 1.0),
}


def _area(m):
    tri = m.vertices[m.faces]
    return 0.5 * float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())


def _boundary_edges(m):
    """Edges (E, 2) used by one face only."""
    e = np.sort(m.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    edges, count = np.unique(e, axis=0, return_counts=True)
    return edges[count == 1]


def _mesh(name, rel):
    build, _ = CASES[name]
    shape, bounds = build()
    t = rel * float(np.max(np.subtract(bounds[1], bounds[0])))
    return shape, polyprims.mesh(shape, bounds=bounds, tolerance=t), t


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("rel", [1e-3, 1e-4, pytest.param(1e-5, marks=pytest.mark.slow)])
def test_clipped_tolerance_is_met(name, rel):
    shape, m, t = _mesh(name, rel)
    _, clip_distance = CASES[name]
    st = m.stats
    codes = [msg.code for msg in st["messages"]]
    assert "tolerance-open" not in codes, codes
    assert st["uncertified_triangles"] == 0, codes
    assert st["max_deviation"] == t
    assert st["max_deviation_sampled"] <= t
    assert st["genus"] is None and st["triangles"] == len(m.faces)
    # every face on the clipped primitive (the only source), every sample within t of it: none of the clipping
    # solid's faces is left
    assert len(m.sources) == 1 and np.all(m.face_source == 0)
    assert independent_deviation(m, t) <= t
    # open, the boundary exactly the rim: every boundary vertex on both surfaces, the boundary edges within t
    # of the clipping surface
    assert not m.is_closed()
    rim = _boundary_edges(m)
    assert len(rim) > 20
    ends = m.vertices[np.unique(rim)]
    value, grad = m.sources[0].world_value_gradient(ends)
    size = t / rel
    assert np.max(np.abs(value) / np.linalg.norm(grad, axis=0)) <= 1e-12 * size
    assert np.max(np.abs(clip_distance(ends))) <= 1e-12 * size
    w = np.linspace(0.0, 1.0, 9)[:, None, None]
    along = (1 - w) * m.vertices[rim[:, 0]] + w * m.vertices[rim[:, 1]]
    assert np.max(np.abs(clip_distance(along.reshape(-1, 3)))) <= t
    # none of the primitive's faces outside the clipping solid: centroids inside it, within t
    assert np.all(clip_distance(m.vertices[m.faces].mean(axis=1)) <= t)
    assert st["zero_area_triangles"] == 0 and not m.degenerate_faces().any()
    assert np.isfinite(m.normals).all() and np.allclose(np.linalg.norm(m.normals, axis=1), 1.0)


@pytest.mark.parametrize("rel", [1e-3, 1e-4])
def test_sphere_cap_area(rel):
    """A cap of height h of the unit sphere has area 2 pi h; a mesh within t of it, within 2 t of that relatively."""
    _, m, t = _mesh("ball-plane", rel)
    exact = 2 * np.pi * 1.3
    assert abs(_area(m) - exact) <= 2 * t * exact


def test_clipped_torus_area_agrees_with_a_fine_uniform_mesh():
    shape, m, t = _mesh("torus-sphere", 1e-4)
    _, bounds = _torus_by_sphere()
    uniform = polyprims.mesh(shape, bounds=bounds, resolution=384)
    assert not uniform.is_closed()
    assert abs(_area(m) - _area(uniform)) <= t / 0.3 * _area(uniform)


def _check_open(shape, bounds, rel, n_sources):
    t = rel * float(np.max(np.subtract(bounds[1], bounds[0])))
    m = polyprims.mesh(shape, bounds=bounds, tolerance=t)
    codes = [msg.code for msg in m.stats["messages"]]
    assert "tolerance-open" not in codes, codes
    assert m.stats["max_deviation"] == t, codes
    assert independent_deviation(m, t) <= t
    assert len(m.sources) == n_sources and m.face_source.max() == n_sources - 1
    assert not m.is_closed() and m.stats["genus"] is None
    assert not m.degenerate_faces().any()
    return m, t


def test_clipped_operand_inside_a_union():
    """A clipped sphere in a union with a torus: both refined, the sphere's cut open, nothing of its clipping plane."""
    part = _clipped(Poly(sphere(0.8, (0, 0.5, 0)), "quadric"), Poly(tight(Y - ONE * 0.6), "plane"))
    m, t = _check_open(CSG("union", [part, Poly(torus(), "quartic")]), ((-1.5,) * 3, (1.5,) * 3), 1e-3, 2)
    on_sphere = m.vertices[m.faces[m.face_source == 0]].mean(axis=1)
    assert on_sphere[:, 1].max() <= 0.6 + t


def test_nested_clipped_by():
    """The unit sphere clipped by (a sphere about (0.8, 0, 0) clipped by z < 0.2): cut by both clipping surfaces."""
    inner = _clipped(Poly(sphere(1.0, (0.8, 0, 0)), "quadric"), Poly(tight(Z - ONE * 0.2), "plane"))
    m, t = _check_open(_clipped(Poly(sphere(), "quadric"), inner), ((-1.5,) * 3, (1.5,) * 3), 1e-3, 1)
    c = m.vertices[m.faces].mean(axis=1)
    assert c[:, 2].max() <= 0.2 + t
    assert (np.linalg.norm(c - [0.8, 0, 0], axis=1) - 1.0).max() <= t
    # the cap of the unit sphere inside the clipping sphere: x > 0.4 (where the two spheres meet)
    assert c[:, 0].min() >= 0.4 - t


def test_clipped_csg_and_caps_on_the_box():
    """A cylinder cut by the box and clipped by a slanted plane: its caps on the box are kept (and stay in plane)."""
    cylinder = Poly(tight(X**2 + Z**2 - ONE * 0.25), "quadric")
    m, t = _check_open(_clipped(cylinder, Poly(tight(X + Y - ONE * 0.2), "plane")), ((-1,) * 3, (1,) * 3), 1e-3, 1)
    caps = m.vertices[m.faces[m.face_source < 0]]
    assert len(caps) and np.all(caps[:, :, 1] == -1.0)
    c = m.vertices[m.faces].mean(axis=1)
    assert (c[:, 0] + c[:, 1]).max() <= 0.2 + t


def test_clipped_by_a_csg_of_planes():
    """A sphere clipped by an intersection of three half-spaces (planes_solid): its faces have no polynomial source."""
    planes = [
        Poly(tight(X - ONE * 0.5), "plane"),
        Poly(tight(-X - ONE * 0.5), "plane"),
        Poly(tight(Y - ONE * 0.5), "plane"),
    ]
    m, t = _check_open(
        _clipped(Poly(sphere(), "quadric"), CSG("intersection", planes)), ((-1.5,) * 3, (1.5,) * 3), 1e-3, 1
    )
    c = m.vertices[m.faces].mean(axis=1)
    assert np.abs(c[:, 0]).max() <= 0.5 + t and c[:, 1].max() <= 0.5 + t


def test_open_closed_solid_falls_back(monkeypatch):
    """Where the solid a clipped result is cut from is not closed, the uniform open mesh comes back, unrefined."""
    real = csg.mesh_tree

    def holed(*args, closed=False, **kwargs):
        out = real(*args, closed=closed, **kwargs)
        if closed:
            out.mesh.faces = out.mesh.faces[1:]
            out.mesh.face_source = out.mesh.face_source[1:]
        return out

    monkeypatch.setattr(csg, "mesh_tree", holed)
    shape, bounds = _ball_by_plane()
    m = polyprims.mesh(shape, bounds=bounds, tolerance=1e-3)
    assert "tolerance-open" in [msg.code for msg in m.stats["messages"]]
    assert m.stats["max_deviation"] is None and m.stats["tolerance"] == 1e-3
    assert len(m.faces) == len(real(shape, bounds, 8).faces)


def test_closed_corner_of_two_planes_and_a_sphere():
    """Sphere ∩ |x| < 1/2 ∩ y < 1/2 (closed): where two planes meet the sphere no face bulges out of the solid.

    At the coarse start a sphere face can lie flat in a plane with all its corners on creases; refined onto the
    sphere it would leave the solid (faces out to |x| = 0.85 before the fix).
    """
    planes = [
        Poly(tight(X - ONE * 0.5), "plane"),
        Poly(tight(-X - ONE * 0.5), "plane"),
        Poly(tight(Y - ONE * 0.5), "plane"),
    ]
    shape = CSG("intersection", [Poly(sphere(), "quadric"), *planes])
    bounds = ((-1.5,) * 3, (1.5,) * 3)
    t = 3e-3
    m = polyprims.mesh(shape, bounds=bounds, tolerance=t)
    assert m.stats["max_deviation"] == t and m.is_closed()
    c = m.vertices[m.faces].mean(axis=1)
    assert np.abs(c[:, 0]).max() <= 0.5 and c[:, 1].max() <= 0.5
    uniform = polyprims.mesh(shape, bounds=bounds, resolution=256)
    assert abs(m.volume() - uniform.volume()) <= t * _area(m)


def test_small_primitive_beside_a_large_one_is_not_lost():
    """A sphere of radius 0.2 beside the unit sphere in a 3-wide box: the 8-node start grid missed it entirely."""
    shape = CSG("union", [Poly(sphere(), "quadric"), Poly(sphere(0.2, (0, 1.2, 0)), "quadric")])
    t = 3e-3
    m = polyprims.mesh(shape, bounds=((-1.5,) * 3, (1.5,) * 3), tolerance=t)
    assert "leaf-empty" not in [msg.code for msg in m.stats["messages"]]
    assert m.stats["max_deviation"] == t and m.components() == 2
    assert independent_deviation(m, t) <= t
    assert abs(m.volume() - 4 / 3 * np.pi * (1 + 0.2**3)) <= t * _area(m)


def test_clipped_csg_with_a_corner_of_three_curved_surfaces():
    """(Unit sphere − a sphere about (0, 1, 0)) clipped by a sphere about (0.6, 0, 0): the rim meets the crease.

    At the 12-node start the booleans miss the short crease between the first two spheres (its crease vertices
    join the wrong surfaces): the start is refused and meshing starts again finer.
    """
    body = CSG("difference", [Poly(sphere(), "quadric"), Poly(sphere(0.5, (0, 1, 0)), "quadric")])
    _check_open(_clipped(body, Poly(sphere(0.9, (0.6, 0, 0)), "quadric")), ((-1.5,) * 3, (1.5,) * 3), 1e-3, 2)


@pytest.mark.parametrize("rel", [1e-3, 1e-4])
def test_closed_csg_with_corners_of_three_curved_surfaces(rel):
    """The same three spheres intersected (a solid): certified, crease vertices on all their surfaces."""
    body = CSG("difference", [Poly(sphere(), "quadric"), Poly(sphere(0.5, (0, 1, 0)), "quadric")])
    shape = CSG("intersection", [body, Poly(sphere(0.9, (0.6, 0, 0)), "quadric")])
    t = rel * 3.0
    m = polyprims.mesh(shape, bounds=((-1.5,) * 3, (1.5,) * 3), tolerance=t)
    assert m.stats["max_deviation"] == t and m.stats["crease_vertices_off"] == 0
    assert "crease-off" not in [msg.code for msg in m.stats["messages"]]
    assert m.is_closed() and (m.genus(), m.components()) == (0, 1)
    assert independent_deviation(m, t) <= t
