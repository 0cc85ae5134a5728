"""Meshing to a tolerance (polyprims.meshing.tolerance, issue 14): every point of every triangle within t.

The distance check here is independent of the mesher's certificate (Bernstein bounds on offset triangles)
and of its projections (Newton's method): samples inside every triangle, edge midpoints included, are
moved along straight lines (the exact gradient's direction at the sample, then the face normal) to the
nearest root of the primitive's restriction to that line, found by the certified univariate solver. The
distance to that root bounds the distance to the surface from above, so a sample is proven within t when
the bound is. At singular points no line need change sign (a cone's apex); there a sample is bounded by its
distance to the nearest corner of its triangle plus that corner's distance, shown by two points within
``t / 20`` of it (among the 26 around it) with opposite signs of ``f`` beyond rounding.
"""

import numpy as np
import pytest

import polyprims
from polyprims import presets
from polyprims.errors import PolyprimsError
from polyprims.roots import real_roots
from polyprims.shapes import CSG, Poly
from tests.mesher_helpers import ONE, X, Y, Z, sphere, tight, torus


def _cases():
    kummer = presets.get("KUMMER")
    return {
        "sphere": (Poly(sphere(), "quadric"), ((-1.2,) * 3, (1.2,) * 3), 0, 1),
        "torus": (Poly(torus(), "quartic"), ((-1.5,) * 3, (1.5,) * 3), 1, 1),
        "cylinder": (Poly(tight(X**2 + Z**2 - ONE * 0.25), "quadric"), ((-1.0,) * 3, (1.0,) * 3), 0, 1),
        "sextic": (Poly(tight(X**6 + Y**6 + Z**6 - ONE), "poly"), ((-1.2,) * 3, (1.2,) * 3), 0, 1),
        "kummer": (Poly(kummer.polynomial, "quartic"), kummer.bounds, None, None),  # nodes: no genus expected
        "csg": (
            CSG("difference", [Poly(sphere(), "quadric"), Poly(torus(), "quartic").rotated((90, 0, 0))]),
            ((-1.2,) * 3, (1.2,) * 3),
            0,
            1,
        ),
    }


CASES = _cases()
SMOOTH = ("sphere", "torus", "cylinder", "sextic")

# barycentric samples: the lattice i/6 without the corners (edge midpoints among them) for small meshes; edge
# midpoints, the centroid and six more interior points for large ones; edge midpoints and the centroid for
# the largest
_LATTICE = np.array([(i, j, 6 - i - j) for i in range(7) for j in range(7 - i)], float) / 6
_LATTICE = _LATTICE[(_LATTICE < 1).all(axis=1)]
_SPARSE = (
    np.array(
        [
            [3, 3, 0],
            [0, 3, 3],
            [3, 0, 3],
            [2, 2, 2],
            [4, 1, 1],
            [1, 4, 1],
            [1, 1, 4],
            [3, 1.5, 1.5],
            [1.5, 3, 1.5],
            [1.5, 1.5, 3],
        ]
    )
    / 6
)


def independent_deviation(mesh, t):
    """Bound the distance from the samples of the surface triangles to their surfaces (module docstring).

    Returns the largest bound (world units); ``inf`` where no root lies within ``2 t`` along either line.
    """
    weights = _LATTICE if len(mesh.faces) <= 20_000 else _SPARSE if len(mesh.faces) <= 300_000 else _SPARSE[:4]
    worst = 0.0
    for s in np.unique(mesh.face_source[mesh.face_source >= 0]).tolist():
        source = mesh.sources[s]
        tri = mesh.vertices[mesh.faces[mesh.face_source == s]]
        pts = np.einsum("pk,fkd->fpd", weights, tri).reshape(-1, 3)
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal = np.repeat(normal / np.linalg.norm(normal, axis=1, keepdims=True), len(weights), axis=0)
        gradient = source.world_value_gradient(pts, value=False)[1].T
        dist = np.full(len(pts), np.inf)
        for direction in (gradient, normal):
            todo = np.flatnonzero(dist > t)
            if not todo.size:
                break
            d = direction[todo] / np.linalg.norm(direction[todo], axis=1, keepdims=True)
            affine = source.world_to_object
            coeffs = source.polynomial.restrict(pts[todo] @ affine[:, :3].T + affine[:, 3], d @ affine[:, :3].T)
            roots, offsets = real_roots(coeffs, -2 * t, 2 * t)
            row = np.repeat(np.arange(len(todo)), np.diff(offsets))
            near = np.full(len(todo), np.inf)
            np.minimum.at(near, row, np.abs(roots))
            dist[todo] = np.minimum(dist[todo], near)
        lost = np.flatnonzero(dist > t)
        if lost.size:
            corner = tri[lost // len(weights)]
            gap = np.linalg.norm(corner - pts[lost, None, :], axis=2) + _corner_distance(source, corner, t / 20)
            dist[lost] = np.minimum(dist[lost], gap.min(axis=1))
        worst = max(worst, float(dist.max()))
    return worst


_AROUND = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if (i, j, k) != (0, 0, 0)])
_AROUND = _AROUND / np.linalg.norm(_AROUND, axis=1, keepdims=True)


def _corner_distance(source, corners, radius):
    """Bound the distance of corners (N, 3, 3) to the surface by ``radius``, else ``inf``.

    The bound holds where f changes sign (beyond 1e-12 of its magnitude) among 26 points at that distance.
    """
    pts = corners[:, :, None, :] + radius * _AROUND
    value = source.evaluate(pts.reshape(-1, 3)).reshape(pts.shape[:3])
    scale = np.abs(value).max(axis=2, keepdims=True)
    pos = (value > 1e-12 * scale).any(axis=2)
    neg = (value < -1e-12 * scale).any(axis=2)
    return np.where(pos & neg, radius, np.inf)


def _mesh(name, rel):
    shape, bounds, _, _ = CASES[name]
    size = float(np.max(np.subtract(bounds[1], bounds[0])))
    return polyprims.mesh(shape, bounds=bounds, tolerance=rel * size), rel * size


def _check(name, rel):
    m, t = _mesh(name, rel)
    st = m.stats
    assert st["uncertified_triangles"] == 0, [str(m) for m in st["messages"]]
    assert st["max_deviation"] == t
    assert st["max_deviation_sampled"] <= t
    assert independent_deviation(m, t) <= t
    # a valid solid: closed, manifold3d's own status, no zero-area triangle
    assert m.is_closed()
    assert m.to_manifold().status().name == "NoError"
    assert not m.degenerate_faces().any()
    assert np.isfinite(m.normals).all() and np.allclose(np.linalg.norm(m.normals, axis=1), 1.0)
    _, _, genus, parts = CASES[name]
    if genus is not None:
        assert m.genus() == genus
        assert m.components() == parts
    if name in SMOOTH:
        assert st["min_angle_20"] >= 0.99
    return m


@pytest.mark.parametrize("name", [n for n in CASES if n != "kummer"])
@pytest.mark.parametrize("rel", [1e-3, 1e-4])
def test_tolerance_is_met(name, rel):
    _check(name, rel)


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in CASES if n != "kummer"])
def test_tolerance_is_met_fine(name):
    _check(name, 1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("rel", [1e-3, 1e-4, 1e-5])
def test_tolerance_kummer(rel):
    """Kummer's 16 nodes (the start grid may be refined by the uniform mesher's hidden-crossing scan there)."""
    _check("kummer", rel)


@pytest.mark.slow
def test_torus_target_count():
    """The issue's reference case: torus R = 1, r = 0.3 in [-1.5, 1.5]³ at 1e-5 of the box, at most 650 k."""
    m, t = _mesh("torus", 1e-5)
    assert m.stats["uncertified_triangles"] == 0
    assert len(m.faces) <= 650_000


def test_same_topology_as_uniform():
    """Parts and genus of smooth surfaces agree with the uniform mesh."""
    for name in ("torus", "sextic"):
        shape, bounds, _, _ = CASES[name]
        uniform = polyprims.mesh(shape, bounds=bounds, resolution=128)
        m, _ = _mesh(name, 1e-3)
        assert (m.genus(), m.components()) == (uniform.genus(), uniform.components())


def test_crease_vertices_lie_on_both_surfaces():
    """CSG: vertices shared by faces of two sources are on both surfaces (to about 1e-12 of the box)."""
    m, t = _mesh("csg", 1e-4)
    crease = m.crease_vertices()
    f = m.face_source
    both = np.zeros(len(m.vertices), np.int64)
    for s in range(len(m.sources)):
        on = np.zeros(len(m.vertices), bool)
        on[m.faces[f == s].ravel()] = True
        both += on
    sel = np.flatnonzero(crease & (both >= 2))
    assert sel.size
    for source in m.sources:
        value, grad = source.world_value_gradient(m.vertices[sel])
        assert np.max(np.abs(value) / np.linalg.norm(grad, axis=0)) <= 1e-12 * 2.4


def test_progress_and_errors():
    calls = []
    shape, bounds, _, _ = CASES["sphere"]
    m = polyprims.mesh(shape, bounds=bounds, tolerance=1e-3, progress=lambda f, msg: calls.append((f, msg)))
    assert calls and calls[-1][0] == 1.0 and all(0 <= f <= 1 for f, _ in calls)
    assert m.stats["max_deviation"] == 1e-3
    for bad in (0, -1, float("nan"), "x", 1e-12):
        with pytest.raises(PolyprimsError, match="tolerance"):
            polyprims.mesh(shape, bounds=bounds, tolerance=bad)


def test_singular_surface_terminates_and_reports():
    """Steiner's Roman surface (double lines): refinement stops within its budget and says where t is not met."""
    roman = presets.get("ROMAN")
    m = polyprims.mesh(Poly(roman.polynomial, "quartic"), bounds=roman.bounds, tolerance=1e-3 * 1.2)
    st = m.stats
    assert m.is_closed()
    if st["uncertified_triangles"]:
        assert st["max_deviation"] is None
        assert "tolerance-unmet" in [msg.code for msg in st["messages"]]
        assert st["uncertified_box"] is not None


#: POV-Ray's Bicorn (shapesq.inc): cusps along two lines, where hidden crossings never go away.
BICORN = [1, 0, 0, 0, 1, 0, 4, 2, 0, -2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 3, 0, 4, 0, -4, 1, 0, -2, 0, 1]


def test_start_beyond_its_grid_budget_refines_locally():
    """Bicorn's cusps: a start over 200 k triangles is made again, its grid doubled only to 64³ nodes, then local.

    With the mesher's own budget the start went to 225³ nodes and 635 k triangles, and meshing ran for minutes.
    Certification, which cannot succeed at the cusps, then stops within budget and says where.
    """
    shape = Poly.from_pov("quartic", BICORN)
    m = polyprims.mesh(shape, bounds=((-1.0,) * 3, (1.0,) * 3), tolerance=2e-3)
    st = m.stats
    assert st["start_triangles"] < 60_000 and st["resolution"] <= 64
    assert m.is_closed() and st["zero_area_triangles"] == 0
    assert st["uncertified_triangles"] and st["max_deviation"] is None and st["uncertified_box"] is not None
    assert "tolerance-unmet" in [msg.code for msg in st["messages"]]


def test_surface_between_the_start_nodes_is_found():
    """A surface smaller than the start grid's step: meshing starts again finer (it came back empty, unsaid).

    POV-Ray's piriform.pov: a 1.25-unit quartic (in a bounded_by sphere of radius 2.5), meshed in a 16-unit box.
    """
    scene = polyprims.loads(
        "quartic { <4, 0, 0, -4, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, "
        "0, 0, 1, 0, 0> bounded_by { sphere { 0, 2 } } scale 1.25 rotate <0, -30, 0> translate <-0.5, 0, 2> }"
    )
    shape, bounds = scene.objects[0], ((-8.0, -8.0, -6.0), (8.0, 8.0, 10.0))
    assert not len(polyprims.mesh(shape, bounds=bounds, resolution=8).faces)
    m = polyprims.mesh(shape, bounds=bounds, tolerance=5e-3)
    assert m.is_closed() and len(m.faces) and m.stats["resolution"] > 8
    assert m.stats["max_deviation"] == 5e-3 and independent_deviation(m, 5e-3) <= 5e-3
    # where no start finds a surface (a speck between the nodes of every grid up to 64) the result is empty, and
    # says so
    speck = Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, -0.62, -0.62, -0.62, 3 * 0.31**2 - 0.004**2])
    empty = polyprims.mesh(speck, bounds=((-1.0,) * 3, (1.0,) * 3), tolerance=1e-3)
    assert not len(empty.faces) and "result-empty" in [msg.code for msg in empty.stats["messages"]]


def test_a_refinement_defect_returns_the_start_mesh_said(monkeypatch):
    """Where refinement meets a non-manifold edge, the start mesh comes back, said so (not a traceback).

    Seen next to Bicorn's singular circle in grafbic.pov: a ``tolerance-unmet`` message, every surface triangle
    counted uncertified.
    """
    from polyprims.meshing import tolerance
    from polyprims.meshing.tolerance.edges import OpenMeshError

    def broken(*args, **kwargs):
        raise OpenMeshError("the mesh is not closed and manifold (an edge without exactly two faces)")

    monkeypatch.setattr(tolerance, "refine", broken)
    m = polyprims.mesh(Poly(torus(), "quartic"), bounds=((-1.5,) * 3, (1.5,) * 3), tolerance=3e-3)
    st = m.stats
    assert m.is_closed() and st["max_deviation"] is None and st["uncertified_triangles"] == len(m.faces) > 0
    unmet = [str(msg) for msg in st["messages"] if msg.code == "tolerance-unmet"]
    assert len(unmet) == 1 and "not closed and manifold" in unmet[0] and "resolution 8" in unmet[0]


def test_sampled_deviation_next_to_a_thin_tubes_axis():
    """A tube of radius 0.01 meshed to t = 0.02: triangles cross its axis, where the gradient vanishes.

    The sampled figure there once took a Newton step out of the tube and reported 9 t (the Axes of POV-Ray's
    steiner.pov: 5.9 against t = 0.024); it now agrees with the independent bound, about the radius.
    """
    tube = Poly.from_pov("quadric", [0, 1, 1, 0, 0, 0, 0, 0, 0, -1e-4])
    m = polyprims.mesh(tube, bounds=((-1.0,) * 3, (1.0,) * 3), tolerance=0.02, resolution=9)
    assert m.stats["max_deviation"] == 0.02
    assert 0.005 < m.stats["max_deviation_sampled"] <= 0.01 + 1e-12  # about the radius: triangles cross the axis
    assert independent_deviation(m, 0.02) <= 0.01 + 1e-12


def test_cli_tolerance(tmp_path):
    from polyprims.cli import main

    pov = tmp_path / "ball.pov"
    pov.write_text("quadric { <1, 1, 1>, <0, 0, 0>, <0, 0, 0>, -1 }\n")
    out, err = tmp_path / "out.txt", tmp_path / "err.txt"
    with open(out, "w") as o, open(err, "w") as e:
        code = main(
            [
                "mesh",
                str(pov),
                "--bounds",
                "-2",
                "-2",
                "-2",
                "2",
                "2",
                "2",
                "--tolerance",
                "1e-3",
                "-o",
                str(tmp_path / "b.ply"),
            ],
            stdout=o,
            stderr=e,
        )
    assert code == 0
    assert "certified <= 0.001" in out.read_text()
    with open(err, "w") as e:
        assert main(["mesh", str(pov), "--tolerance", "-1", "-o", str(tmp_path / "b.ply")], stdout=e, stderr=e) == 2


def test_caps_stay_in_their_planes():
    """Cap faces stay exactly in their box plane through refinement (their deviation is zero)."""
    m, _ = _mesh("cylinder", 1e-4)
    y = m.vertices[m.faces[m.face_source < 0]][:, :, 1]
    assert np.all((y == -1.0) | (y == 1.0))


@pytest.mark.parametrize("fraction", [0.0, 0.01, 0.2, 1.0])
def test_partial_split_repairs_the_edge_table(fraction):
    """A split with its closure leaves the edge table a full rebuild gives; faces conform, none is lost or flat."""
    from polyprims.meshing.tolerance import edges as E

    m = polyprims.mesh(Poly(torus(), "quartic"), bounds=((-1.5,) * 3, (1.5,) * 3), resolution=24)
    faces, v0 = np.asarray(m.faces, np.int64), np.asarray(m.vertices)
    ed = E.build(faces, len(v0))
    rows = np.flatnonzero(np.random.default_rng(7).random(len(ed)) < fraction)
    rows = E.longest_edge_closure(ed, v0, rows)
    split_faces = np.unique(ed.half[rows].ravel() // 3)
    new_vertex = np.full(len(ed), -1)
    new_vertex[rows] = len(v0) + np.arange(len(rows))
    v = np.concatenate([v0, 0.5 * (v0[ed.ends[rows, 0]] + v0[ed.ends[rows, 1]])])
    out, parent, changed, _ = E.split(faces, ed, rows, new_vertex, lambda a, b: ((v[a] - v[b]) ** 2).sum(1), len(v))
    full = E.build(out, len(v))  # raises if the faces do not close up

    def canonical(e):
        ends, half = np.sort(e.ends, axis=1), np.sort(e.half, axis=1)
        order = np.lexsort((ends[:, 1], ends[:, 0]))
        return ends[order], half[order]

    for a, b in zip(canonical(ed), canonical(full), strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(ed.of_half[ed.half], np.repeat(np.arange(len(ed)), 2).reshape(-1, 2))
    assert len(out) == len(faces) + 2 * len(rows)  # a face with k split edges becomes k + 1
    assert np.array_equal(np.unique(parent[changed]), split_faces)

    def areas(f, p):
        return np.linalg.norm(np.cross(p[f][:, 1] - p[f][:, 0], p[f][:, 2] - p[f][:, 0]), axis=1)

    assert np.isclose(areas(out, v).sum(), areas(faces, v0).sum(), rtol=1e-13)
    assert np.all(areas(out, v) > 0)


def test_start_with_wide_necks_is_given_up_before_remeshing():
    """The node probe runs on the start mesh: Cayley's nodes show there, a torus has none."""
    from polyprims.meshing.entry import mesh_uniform
    from polyprims.meshing.tolerance.refine import check_start

    cayley = presets.get("CAYLEY")
    cases = [
        (Poly(cayley.polynomial, "cubic"), cayley.bounds, True),
        (Poly(torus(), "quartic"), ((-1.5,) * 3, (1.5,) * 3), False),
    ]
    for shape, bounds, wide in cases:
        start = mesh_uniform(shape, bounds, 8, None, None)
        box = np.asarray(start.stats["bounds"], dtype=np.float64)
        assert check_start(start, box, 1e-3 * float(np.max(box[1] - box[0])), widest=16.0) == (
            "necks" if wide else None
        )


def test_handle_the_start_grid_misses():
    """A handle finer than the start grid: the start is refused as too coarse for the surface's curvature.

    Clebsch's cubic at 8 and 16 nodes has one handle less than a fine uniform mesh; the certified mesh has them all.
    """
    from polyprims.meshing.entry import mesh_uniform
    from polyprims.meshing.tolerance.refine import check_start

    clebsch = presets.get("CLEBSCH")
    shape, bounds = Poly(clebsch.polynomial, "cubic"), clebsch.bounds
    start = mesh_uniform(shape, bounds, 8, None, None)
    box = np.asarray(start.stats["bounds"], dtype=np.float64)
    size = float(np.max(box[1] - box[0]))
    assert check_start(start, box, 1e-3 * size, resolved=2.0) == "coarse"
    assert start.genus() == 2
    uniform = polyprims.mesh(shape, bounds=bounds, resolution=96)
    m = polyprims.mesh(shape, bounds=bounds, tolerance=1e-3 * size)
    assert m.stats["uncertified_triangles"] == 0 and m.stats["min_angle_20"] >= 0.99
    assert (m.genus(), m.components()) == (uniform.genus(), uniform.components()) == (3, 1)


def test_hole_the_start_grid_closes_over():
    """torus.pov's torus (R = sqrt(40), r = sqrt(12), tilted 45°) in the box of its bounded_by sphere.

    At 8 nodes the start has the hole closed over (genus 0): no refinement opens it, and the faces across it
    stayed 3.4 (120 t) from the surface, uncertified. The start at 16 nodes has genus 1, so meshing starts there.
    """
    from polyprims.meshing.entry import mesh_uniform
    from polyprims.meshing.tolerance.refine import check_start

    scene = polyprims.loads(
        "quartic { <1, 0, 0, 0, 2, 0, 0, 2, 0, -104, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, "
        "1, 0, 0, 2, 0, 56, 0, 0, 0, 0, 1, 0, -104, 0, 784> "
        "bounded_by { sphere { 0, 10 } } rotate -45 * x translate 20 * z }"
    )
    shape = scene.objects[0]
    bounds = ((-10.0, -10 * np.sqrt(2), 20 - 10 * np.sqrt(2)), (10.0, 10 * np.sqrt(2), 20 + 10 * np.sqrt(2)))
    start = mesh_uniform(shape, bounds, 8, None, None)
    box = np.asarray(start.stats["bounds"], dtype=np.float64)
    t = 1e-3 * float(np.max(box[1] - box[0]))
    assert start.genus() == 0
    assert check_start(start, box, t, finer=lambda: mesh_uniform(shape, bounds, 16, None, None)) == "topology"
    m = polyprims.mesh(shape, bounds=bounds, tolerance=t)
    assert m.stats["uncertified_triangles"] == 0
    assert (m.genus(), m.components()) == (1, 1)
    assert independent_deviation(m, t) <= t


def test_node_near_the_origin_is_certified_at_a_quarter_of_t():
    """Kummer's inner nodes at 1e-5 of the box: ``f`` grows less within ``t / 4`` than the box's rounding bound.

    The per-point bound (the point's own gradient bound and coordinate error) shows the signs; the box's does not.
    """
    from polyprims.meshing.tolerance import certify
    from polyprims.meshing.tolerance.surface import Surfaces

    kummer = presets.get("KUMMER")
    shape = Poly(kummer.polynomial, "quartic")
    box = np.asarray(kummer.bounds, dtype=np.float64)
    t = 1e-5 * float(np.max(box[1] - box[0]))
    bounds = certify.SourceBounds(shape, box, 2 * t)
    node = np.array([[-0.15 * np.sqrt(2.0), 0.0, -0.15]])
    assert np.linalg.norm(shape.polynomial.gradient(node)) < 1e-12  # a singular point of the surface
    surfaces = Surfaces([shape], np.zeros((0, 2)), float(np.max(box[1] - box[0])))
    assert certify.vertex_errors(surfaces, 0, bounds, node, np.array([0.25 * t]))[0] == 0.25 * t
    pts = (node + 0.25 * t * certify._AROUND).T
    value = shape.polynomial.at_coordinates(pts, [0])[0]
    assert value.min() > -bounds.constant  # with the box's bound alone no point shows f < 0
    local = bounds.local_constant(pts, pts)
    assert np.all(local <= bounds.constant) and np.all(local > 0)


def test_enclosing_centres():
    """The smallest ball around a triangle: its circumcentre if acute, else the middle of its longest edge."""
    from polyprims.meshing.tolerance.certify import enclosing_centres

    rng = np.random.default_rng(5)
    tri = rng.normal(size=(500, 3, 3))
    centre = enclosing_centres(tri)
    radius = np.linalg.norm(tri - centre[:, None, :], axis=2)
    side = np.sort(np.linalg.norm(tri - tri[:, [1, 2, 0]], axis=2), axis=1)
    acute = side[:, 2] ** 2 < side[:, 0] ** 2 + side[:, 1] ** 2
    assert np.allclose(radius[acute], radius[acute, :1])  # equidistant: the circumcentre
    assert np.allclose(radius[~acute].max(axis=1), side[~acute, 2] / 2)  # half the longest edge
    # no ball of the triangle is smaller than half its longest edge, nor than its circumradius if acute
    assert np.all(radius.max(axis=1) >= side[:, 2] / 2 * (1 - 1e-12))
    assert np.isfinite(enclosing_centres(np.zeros((1, 3, 3)))).all()


def _exact_patch_minimum(net):
    """Minimum of quadratic Bezier triangles (6, F) over the simplex: corners, edge and interior stationary points."""
    b200, b110, b101, b020, b011, b002 = net
    mat = np.array([[b200, b110, b101], [b110, b020, b011], [b101, b011, b002]]).transpose(2, 0, 1)  # (F, 3, 3)
    lows = [mat[:, k, k] for k in range(3)]
    for i, j in ((0, 1), (0, 2), (1, 2)):  # q(s) on edge i-j, l_i = 1 - s, l_j = s
        a, c, d = mat[:, i, i], mat[:, j, j], mat[:, i, j]
        curv = a + c - 2 * d
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.clip((a - d) / curv, 0.0, 1.0)
        s = np.where(curv > 0, s, 0.0)
        lows.append(a * (1 - s) ** 2 + 2 * d * s * (1 - s) + c * s**2)
    # interior: B l = mu 1 with sum l = 1
    kkt = np.zeros((len(mat), 4, 4))
    kkt[:, :3, :3], kkt[:, :3, 3], kkt[:, 3, :3] = mat, -1.0, 1.0
    rhs = np.broadcast_to(np.array([0.0, 0.0, 0.0, 1.0]), (len(mat), 4))
    lam = np.linalg.solve(kkt, rhs[..., None])[..., 0][:, :3]
    inside = (lam >= 0).all(axis=1)
    lows.append(np.where(inside, np.einsum("fi,fij,fj->f", lam, mat, lam), np.inf))
    return np.min(lows, axis=0)


def test_copositive_decides_a_quadratic_patch_exactly():
    """The quadric certificate's test (Hadeler's criterion) against the minimum found by enumeration."""
    from polyprims.meshing.tolerance.certify import copositive

    rng = np.random.default_rng(11)
    net = rng.normal(size=(6, 20000)) + rng.uniform(0, 2, size=20000)
    bound = rng.uniform(0, 0.5, size=20000)
    low = _exact_patch_minimum(net)
    ok = copositive(net, bound)
    clear = np.abs(low - bound) > 1e-9
    assert np.array_equal(ok[clear], (low > bound)[clear])
    assert 0.2 < ok.mean() < 0.8  # both answers occur, often
    # a convex patch whose minimum lies inside: every coefficient of its net is below the minimum
    inner = np.array([1.0, -0.2, -0.2, 1.0, -0.2, 1.0])[:, None]
    assert inner.min() < 0 < _exact_patch_minimum(inner)[0] and copositive(inner, np.zeros(1))[0]
