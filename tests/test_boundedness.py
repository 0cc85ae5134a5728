"""Boxes around the solids of polynomials whose leading part grows in every direction (polyprims.boundedness)."""

import numpy as np
import pytest

import polyprims
from polyprims import presets
from polyprims.boundedness import solid_box
from polyprims.extents import finite_box
from polyprims.polynomial import Polynomial


def _poly(terms):
    return Polynomial.from_terms({tuple(k): float(v) for k, v in terms.items()})


def _solid_points(p, lo, hi, n=81):
    """Grid points of the box ``lo, hi`` where ``p`` is negative (N, 3)."""
    axes = [np.linspace(lo[a], hi[a], n) for a in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return pts[p.evaluate(pts) < 0]


def test_bicube_box_is_the_solid_box():
    """``x^4 + y^4 + z^4 <= 1000`` (bicube.pov) is the box ``±1000^(1/4)``: found within an eighth of a cell."""
    lo, hi = solid_box(_poly({(4, 0, 0): 1, (0, 4, 0): 1, (0, 0, 4): 1, (0, 0, 0): -1000}))
    r = 1000**0.25
    assert np.all(hi >= r) and np.all(lo <= -r)
    assert np.all(hi < 1.02 * r) and np.all(lo > -1.02 * r)


def test_piriform_needs_weights():
    """``4x^4 - 4x^3 + y^2 + z^2``: its leading form ``4x^4`` is not definite; with weights (1, 2, 2) it is.

    The solid is ``0 <= x <= 1``, ``y^2 + z^2 <= 4x^3 (1 - x)``, largest at ``x = 3/4``: ``|y| <= sqrt(27/64)``.
    """
    lo, hi = solid_box(_poly({(4, 0, 0): 4, (3, 0, 0): -4, (0, 2, 0): 1, (0, 0, 2): 1}))
    side = np.sqrt(27 / 64)
    assert lo[0] <= 0 and hi[0] >= 1 and np.all(hi[1:] >= side) and np.all(lo[1:] <= -side)
    assert hi[0] < 1.2 and lo[0] > -0.2 and np.all(hi[1:] < 1.25 * side)


@pytest.mark.parametrize(
    "terms",
    [
        {(2, 0, 0): 1, (0, 0, 2): 1, (0, 1, 0): -1},  # paraboloid
        {(2, 0, 0): 1, (0, 2, 0): -1, (0, 0, 2): 1, (0, 0, 0): -1},  # hyperboloid
        {(1, 0, 0): 1},  # plane
        {(4, 0, 0): -1, (0, 4, 0): -1, (0, 0, 4): -1, (0, 0, 0): 1},  # the outside of a bicube
        {(4, 0, 0): 1, (0, 4, 0): 1, (0, 0, 0): -1},  # a square tube along z
        {(3, 0, 0): 1, (0, 3, 0): 1, (0, 0, 3): 1, (0, 0, 0): -1},  # odd leading form: unbounded
    ],
)
def test_unbounded_solids_get_no_box(terms):
    assert solid_box(_poly(terms)) is None


@pytest.mark.parametrize("name", [n for n, p in presets.presets().items() if solid_box(p.polynomial) is not None])
def test_preset_solids_lie_in_their_boxes(name):
    """Every grid point of the solid in a box four times the preset's lies in the box found."""
    p = presets.get(name).polynomial
    lo, hi = solid_box(p)
    plo, phi = (np.asarray(b, dtype=np.float64) for b in presets.get(name).bounds)
    centre, half = 0.5 * (plo + phi), 2.0 * (phi - plo)
    pts = _solid_points(p, centre - half, centre + half)
    assert len(pts)
    assert np.all(pts >= lo) and np.all(pts <= hi)


def test_random_coercive_quartics_lie_in_their_boxes():
    """Positive definite leading part plus random lower terms: no solid point outside the box."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        terms = {(4, 0, 0): 1 + rng.random(), (0, 4, 0): 1 + rng.random(), (0, 0, 4): 1 + rng.random()}
        for e in [(2, 2, 0), (0, 2, 2), (2, 0, 2), (1, 1, 2), (3, 1, 0)]:
            terms[e] = 0.3 * rng.standard_normal()
        for e in [(3, 0, 0), (0, 0, 3), (1, 1, 0), (2, 0, 0), (0, 1, 0), (0, 0, 0)]:
            terms[e] = 3 * rng.standard_normal()
        terms[(0, 0, 0)] = -abs(terms[(0, 0, 0)]) - 1
        p = _poly(terms)
        box = solid_box(p)
        assert box is not None
        lo, hi = box
        pts = _solid_points(p, lo - 2 * (hi - lo), hi + 2 * (hi - lo))
        assert np.all(pts >= lo) and np.all(pts <= hi)


def test_scene_object_without_bounded_by_is_finite():
    """bicube.pov's quartic, rotated, scaled and moved, with no bounded_by: its world box holds its surface."""
    scene = polyprims.loads(
        "quartic { <1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, "
        "1, 0, 0, 0, -1000> rotate <20, 40, 30> scale 1.25 rotate -45 * x translate <0, 0, 20> }"
    )
    shape = scene.objects[0]
    box = finite_box(shape)
    assert box is not None
    m = polyprims.mesh(shape, resolution=48)
    assert m.is_closed() and m.genus() == 0
    assert np.all(m.vertices >= box[0] - 1e-9) and np.all(m.vertices <= box[1] + 1e-9)
    assert np.all(np.asarray(box[1]) - np.asarray(box[0]) < 2 * 1.25 * 1000**0.25 * np.sqrt(3))
