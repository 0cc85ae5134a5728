"""CSG meshes against real POV-Ray: POV-Ray's ``inside()`` and containment in our mesh agree away from surfaces.

Scenes are parsed by ``polyprims.loads`` (the importer) and meshed by ``polyprims.mesh``; random points
(half uniform around the mesh, half a few grid steps off its surface on either side) are classified by
POV-Ray and by ray-crossing parity against our closed output mesh.
Points within two grid steps of any primitive's surface (a sign change of its polynomial within that
distance, or a first-order distance estimate below it) or of the bounds are not compared. Finite shapes
are meshed in their own bounds, infinite ones in ``BOUNDS``.
"""

from pathlib import Path

import numpy as np
import pytest

import polyprims
from polyprims.shapes import CSG, Poly

from csg_helpers import parity_inside, torus
from povray_oracle import POVRAY_SKIP_REASON, povray_available, povray_inside

pytestmark = pytest.mark.skipif(not povray_available(), reason=POVRAY_SKIP_REASON)

DATA = Path(__file__).parent / "data" / "pov"
BOUNDS = np.array([[-2.2, -2.2, -2.2], [2.2, 2.2, 2.2]])
RESOLUTION = 40
N_POINTS = 1000

OWN = {
    "Two_Balls": "union { sphere { 0, 1 } sphere { <1, 0, 0>, 1 } }",
    "Frame": "difference { box { -1, 1 } sphere { 0, 1.2 } }",
    "Half_Torus": "intersection { torus { 1, 0.3 } plane { x, 0 } rotate <30, 0, 20> translate <0.2, 0, 0> }",
    "Shell": "intersection { sphere { 0, 1.5 } sphere { 0, 1 inverse } }",
    "Ground_Dent": "difference { plane { y, 0.2 } sphere { <0, 0.5, 0>, 1 } }",
    "Nested": "difference { union { sphere { 0, 1 } torus { 1.2, 0.3 } scale <1, 0.6, 1> } "
    "box { <-2, -0.1, -0.3>, <2, 0.1, 0.3> } rotate <20, 10, 5> translate <0.1, 0.2, 0> }",
    "Merge_Inverse": "intersection { merge { sphere { <-0.5, 0, 0>, 0.8 } sphere { <0.5, 0, 0>, 0.8 } inverse } "
    "sphere { 0, 1.8 } }",
    "Poly_Csg": "difference { quartic { <"
    + ", ".join(repr(v) for v in torus(1.0, 0.4).polynomial.to_pov_vector())
    + "> sturm rotate <90, 0, 0> } quadric { <1, 1, 1>, <0, 0, 0>, <0, 0, 0>, -0.8 } translate <0, 0, 0.3> }",
}
FROM_FILE = ["Diff_Many", "Nested_Inverse", "Intersection_3"]


def leaves_with_clips(shape):
    found = [shape] if isinstance(shape, Poly) else [leaf for c in shape.children for leaf in leaves_with_clips(c)]
    return found + [leaf for c in shape.clipped_by for leaf in leaves_with_clips(c)]


def near_any_surface(shape, points, distance):
    """Return which points lie within ``distance`` of a leaf surface.

    A sign change of the leaf's value at one of 26 probes at that distance, or ``|f| / |grad f| < distance``.
    """
    probes = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if i or j or k], float)
    probes *= distance / np.linalg.norm(probes, axis=1)[:, None]
    near = np.zeros(len(points), dtype=bool)
    for leaf in leaves_with_clips(shape):
        f0 = leaf.evaluate(points)
        shifted = leaf.evaluate((points[:, None, :] + probes[None]).reshape(-1, 3)).reshape(len(points), -1)
        near |= np.any(np.sign(shifted) != np.sign(f0)[:, None], axis=1)
        world = leaf.world_polynomial()
        grad = np.linalg.norm(world.gradient(points), axis=1)
        near |= np.abs(f0) < distance * grad * (1 + 1e-9)
    return near


@pytest.fixture(scope="module")
def scenes():
    text = "\n".join(f"#declare {name} = {sdl}" for name, sdl in OWN.items())
    own = polyprims.loads(text)
    files = polyprims.load(DATA / "csg.pov")
    shapes = {name: own.declared[name] for name in OWN}
    shapes.update({name: files.declared[name] for name in FROM_FILE})
    prelude = "\n".join(f"#declare {name} = {body}" for name, body in OWN.items()) + '\n#include "csg.pov"\n'
    return shapes, prelude


def sample_points(mesh, rng):
    """Half uniform in the mesh's box (grown by 3 steps), half 2.5 to 6 steps off the surface on either side."""
    step = float(np.max(mesh.stats["step"]))
    lo = mesh.vertices.min(axis=0) - 3 * step
    hi = mesh.vertices.max(axis=0) + 3 * step
    uniform = rng.uniform(lo, hi, (N_POINTS // 2, 3))
    pick = rng.integers(0, len(mesh.vertices), N_POINTS - len(uniform))
    offset = rng.uniform(2.5, 6.0, len(pick)) * step * rng.choice([-1.0, 1.0], len(pick))
    return np.concatenate([uniform, mesh.vertices[pick] + offset[:, None] * mesh.normals[pick]])


@pytest.mark.parametrize("name", list(OWN) + FROM_FILE)
def test_mesh_containment_matches_povray_inside(scenes, name):
    shapes, prelude = scenes
    shape = shapes[name]
    finite = shape.finite_bounds() is not None
    mesh = polyprims.mesh(shape, bounds=None if finite else BOUNDS, resolution=RESOLUTION)
    assert mesh.is_closed(), mesh.stats.get("messages")
    points = sample_points(mesh, np.random.default_rng(sum(map(ord, name))))
    step = float(np.max(mesh.stats["step"]))
    box = np.array(mesh.stats["bounds"])
    if finite:  # the shape is empty outside its finite bounds: points there are outside
        box = np.array([[-np.inf] * 3, [np.inf] * 3])
    away_from_box = np.all((points > box[0] + 2 * step) & (points < box[1] - 2 * step), axis=1)
    keep = ~near_any_surface(shape, points, 2 * step) & away_from_box
    assert keep.sum() > N_POINTS // 8, "too few points away from the surfaces to test anything"
    ref = povray_inside(f"object {{ {name} }}", points[keep], include_path=[DATA], prelude=prelude)
    assert 0 < ref.sum() < len(ref), "the points must fall both inside and outside"
    ours = parity_inside(mesh, points[keep])
    bad = np.flatnonzero(ours != ref)
    assert bad.size == 0, (
        f"{name}: {bad.size} of {keep.sum()} points disagree with POV-Ray, first at "
        f"{points[keep][bad[0]]} (POV-Ray says inside={ref[bad[0]]})"
    )


@pytest.mark.parametrize("name", ["Clipped_Torus", "Clipped_Bounded"])
def test_clipped_surface_separates_povray_inside_from_outside(scenes, name):
    """Just off each face of our open clipped surface, POV-Ray's inside() differs between the two sides."""
    shapes, prelude = scenes
    files = polyprims.load(DATA / "csg.pov")
    shape = files.declared[name]
    mesh = polyprims.mesh(shape, resolution=RESOLUTION)
    assert not mesh.is_closed() and len(mesh.faces) > 100
    step = float(np.max(mesh.stats["step"]))
    tri = mesh.vertices[mesh.faces]
    centre = tri.mean(axis=1)
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    fn /= np.linalg.norm(fn, axis=1)[:, None]
    # faces away from the clipping surfaces, so that both probes stay inside the clipping solids
    clips = [leaf for c in shape.clipped_by for leaf in leaves_with_clips(c)]
    probes = np.concatenate([centre + 0.5 * step * fn, centre - 0.5 * step * fn])
    interior = ~near_any_surface(CSG("union", clips), probes, 1.5 * step)
    pick = np.flatnonzero(interior[: len(centre)] & interior[len(centre) :])
    pick = pick[np.random.default_rng(3).permutation(len(pick))[:300]]
    assert len(pick) > 50
    ref = povray_inside(
        f"object {{ {name} }}",
        np.concatenate([probes[pick], probes[len(centre) + pick]]),
        include_path=[DATA],
        prelude=prelude,
    )
    outside, inside = ref[: len(pick)], ref[len(pick) :]
    assert not outside.any() and inside.all(), f"{name}: {np.sum(outside) + np.sum(~inside)} probes on the wrong side"
