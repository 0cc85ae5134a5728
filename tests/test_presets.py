"""The Add-menu presets (``polyprims.presets``): each polynomial checked against its defining equation."""

import math

import numpy as np
import pytest

from polyprims import presets
from polyprims.polynomial import term_count

PHI = (1 + math.sqrt(5)) / 2


def f(name, pts):
    return presets.get(name).polynomial(np.atleast_2d(np.asarray(pts, dtype=float)))


def test_every_preset_changes_sign_in_its_bounds_and_has_its_kind():
    for p in presets.presets().values():
        lo, hi = (np.asarray(b, float) for b in p.bounds)
        axes = [np.linspace(lo[a], hi[a], 24) for a in range(3)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        v = p.polynomial(grid)
        assert (v < 0).any() and (v > 0).any(), p.name
        assert p.kind == presets.kind_for_order(p.polynomial.order)
        assert p.polynomial.order == p.polynomial.degree, p.name  # declared with its true degree
        assert len(p.polynomial.to_pov_vector()) == term_count(p.polynomial.order)
        assert np.all(hi > lo)


def test_points_on_the_surfaces():
    rng = np.random.default_rng(0)
    t = rng.uniform(-1, 1, 50)
    u = rng.uniform(-1, 1, 50)
    zero = np.zeros_like(t)
    close = dict(atol=1e-12)
    assert np.allclose(f("SPHERE", np.c_[np.cos(t), np.sin(t), zero]), 0, **close)
    # torus around POV's y axis, R = 1, r = 0.35
    assert np.allclose(
        f("TORUS", np.c_[(1 + 0.35 * np.cos(t)) * np.cos(u), 0.35 * np.sin(t), (1 + 0.35 * np.cos(t)) * np.sin(u)]),
        0,
        **close,
    )
    assert np.allclose(f("ROMAN", np.c_[t, zero, zero]), 0)  # double line on the x axis
    assert np.allclose(f("MONKEY_SADDLE", np.c_[t, t**3 - 3 * t * u**2, u]), 0, **close)
    assert np.allclose(f("FOLIUM", [[1.5, 0.3, 1.5], [0, 0.7, 0]]), 0)
    assert np.allclose(f("LEMNISCATE", [[math.sqrt(2), 0, 0], [-math.sqrt(2), 0, 0], [0, 0, 0]]), 0, **close)
    assert np.allclose(f("PIRIFORM", [[1, 0, 0], [0, 0, 0]]), 0)
    assert np.allclose(f("WITCH", np.c_[t, 1 / (t**2 + u**2 + 1), u]), 0, **close)
    assert np.allclose(f("HEART", [[0, 1, 0], [0, -1, 0], [1, 0, 0]]), 0)
    # helicoid x sin(y) - z cos(y) = 0: points rho (cos y, ., sin y), Taylor error below 1e-2 on |y| <= pi/2
    y = np.linspace(-math.pi / 2, math.pi / 2, 41)
    assert np.max(np.abs(f("HELIX", np.c_[np.cos(y), y, np.sin(y)]))) < 1e-2


def test_singular_points():
    def grad(name, pts):
        return presets.get(name).polynomial.gradient(np.atleast_2d(np.asarray(pts, float)))

    cayley_nodes = [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]
    assert np.allclose(f("CAYLEY", cayley_nodes), 0) and np.allclose(grad("CAYLEY", cayley_nodes), 0)
    # Roman surface: the origin, where its three double lines meet, is singular
    assert np.allclose(grad("ROMAN", [[0, 0, 0]]), 0)
    # Barth sextic: f(0, 0, 0) = -(1 + 2 phi), and it is symmetric under cyclic permutations and sign changes
    pts = np.random.default_rng(1).uniform(-1.5, 1.5, (20, 3))
    b = presets.get("BARTH").polynomial
    assert np.isclose(b([[0, 0, 0]])[0], -(1 + 2 * PHI))
    assert np.allclose(b(pts), b(pts[:, [1, 2, 0]])) and np.allclose(b(pts), b(pts * [-1, 1, -1]))
    # nodes where two factors of the product vanish on the unit sphere: (x, phi x, phi² x), |p| = 1
    x = 1 / math.sqrt(1 + PHI**2 + PHI**4)
    node = np.array([[x, PHI * x, PHI**2 * x]])
    assert np.allclose(b(node), 0, atol=1e-12) and np.allclose(b.gradient(node), 0, atol=1e-12)
    # Clebsch cubic: symmetric in x, y, z
    c = presets.get("CLEBSCH").polynomial
    assert np.allclose(c(pts), c(pts[:, [1, 0, 2]])) and np.allclose(c(pts), c(pts[:, [2, 1, 0]]))
    # Kummer: (r² - mu²)² - lambda p q r s, even in x and in y; at the origin mu⁴ - lambda
    k = presets.get("KUMMER").polynomial
    lam = (3 * 1.3 - 1) / (3 - 1.3)
    assert np.isclose(k([[0, 0, 0]])[0], 1.3**2 - lam)
    assert np.allclose(k(pts), k(pts * [-1, 1, 1])) and np.allclose(k(pts), k(pts * [1, -1, 1]))


def test_default_polynomials_and_errors():
    for kind, order in (("PLANE", 1), ("QUADRIC", 2), ("CUBIC", 3), ("QUARTIC", 4), ("POLY", 5)):
        poly, bounds = presets.default_polynomial(kind)
        assert poly.order == order, kind
    assert presets.default_polynomial("POLY", 7)[0].order == 7
    with pytest.raises(KeyError, match="choose one of"):
        presets.get("NOPE")
    with pytest.raises(ValueError, match="kind must be one of"):
        presets.default_polynomial("BLOB")
