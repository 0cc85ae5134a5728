"""The polynomial model against the POV-Ray forms and against direct evaluation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from polyprims import Poly, Polynomial
from polyprims.errors import PolyprimsError
from polyprims.gridpoly import GridPolynomial
from polyprims.polynomial import pov_terms, term_count
from polyprims.transforms import rotation, scaling, translation

RNG = np.random.default_rng(1234)


def torus_formula(p, major=1.0, minor=0.3):
    x, y, z = p.T
    s = x * x + y * y + z * z + major * major - minor * minor
    return s * s - 4 * major * major * (x * x + z * z)


def torus(major=1.0, minor=0.3):
    x, y, z = (Polynomial.from_terms({e: 1.0}) for e in [(1, 0, 0), (0, 1, 0), (0, 0, 1)])
    return (x**2 + y**2 + z**2 + (major**2 - minor**2)) ** 2 - 4 * major**2 * (x**2 + z**2)


def random_poly(order, rng=RNG):
    return Polynomial.from_pov_vector(rng.normal(size=term_count(order)), order)


def term_by_term(poly, p):
    x, y, z = p.T
    return sum(c * x**i * y**j * z**k for (i, j, k), c in poly.terms().items())


@pytest.mark.parametrize("order", range(2, 8))
def test_term_order_matches_the_design_enumeration(order):
    expected = []
    for i in range(order, -1, -1):
        for j in range(order - i, -1, -1):
            for k in range(order - i - j, -1, -1):
                expected.append((i, j, k))
    assert [tuple(t) for t in pov_terms(order).tolist()] == expected
    assert len(expected) == term_count(order) == [10, 20, 35, 56, 84, 120][order - 2]
    # Coefficient number t multiplies exactly the t-th monomial.
    for t, (i, j, k) in enumerate(expected):
        vals = np.zeros(len(expected))
        vals[t] = 1.0
        assert Polynomial.from_pov_vector(vals, order).terms() == {(i, j, k): 1.0}


def test_order_two_enumeration_is_the_documented_one():
    names = ["x²", "xy", "xz", "x", "y²", "yz", "y", "z²", "z", "1"]
    for t, name in enumerate(names):
        vals = np.zeros(10)
        vals[t] = 1.0
        eq = Polynomial.from_pov_vector(vals, 2).equation()
        assert eq == (f"{name} = 0" if name != "1" else "1 = 0")


def test_classic_cubic_is_x_plus_y_cubed():
    s = Poly.from_pov("cubic", [1, 3, 0, 0, 3, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    p = RNG.normal(size=(200, 3))
    np.testing.assert_allclose(s.evaluate(p), (p[:, 0] + p[:, 1]) ** 3, rtol=1e-13, atol=1e-13)


def test_classic_quadric_sphere_and_cone():
    sphere = Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, -6, -6, -6, 18])
    p = RNG.normal(size=(300, 3)) * 4 + 3
    np.testing.assert_allclose(sphere.evaluate(p), ((p - 3) ** 2).sum(axis=1) - 9, atol=1e-12)
    assert sphere.inside([[3, 3, 3], [3, 3, 6.001], [3, 5.999, 3]]).tolist() == [True, False, True]
    lo, hi = sphere.finite_bounds()
    np.testing.assert_allclose(lo, [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(hi, [6, 6, 6], atol=1e-12)
    cone = Poly.from_pov("quadric", [1, -1, -1, 0, 0, 0, 0, 0, 0, 0])
    assert cone.polynomial.equation() == "x² − y² − z² = 0"
    # Outside the double cone around x means |x| > sqrt(y²+z²): f > 0 there.
    assert cone.inside([[2, 1, 1], [0.5, 1, 1]]).tolist() == [False, True]
    assert cone.finite_bounds() is None


def test_quadric_mapping_of_every_coefficient():
    vals = RNG.normal(size=10)
    q = Poly.from_pov("quadric", vals)
    a, b, c, d, e, f, g, h, i, j = vals
    p = RNG.normal(size=(100, 3))
    x, y, z = p.T
    expected = a * x * x + b * y * y + c * z * z + d * x * y + e * x * z + f * y * z + g * x + h * y + i * z + j
    np.testing.assert_allclose(q.evaluate(p), expected, rtol=1e-13, atol=1e-13)
    assert q.pov_values() == vals.tolist()


def test_plane_is_normalised():
    for values in ([0, 1, 0, 3], [0, 2, 0, 3]):
        plane = Poly.from_pov("plane", values)
        assert plane.pov_values() == [0.0, 1.0, 0.0, 3.0]
        assert plane.inside([[5, 2.999, -7], [5, 3.001, -7]]).tolist() == [True, False]
    tilted = Poly.from_pov("plane", [1, 1, 0, 2])
    np.testing.assert_allclose(tilted.evaluate([[1, 1, 0]]), [np.sqrt(2) - 2])
    with pytest.raises(PolyprimsError, match="degenerate plane normal"):
        Poly.from_pov("plane", [0, 0, 0, 1])


@pytest.mark.parametrize("kind,order", [("poly", 2), ("cubic", 3), ("quartic", 4), ("poly", 5), ("poly", 7)])
def test_round_trip_is_bit_identical(kind, order):
    vals = RNG.normal(size=term_count(order)) * 10.0 ** RNG.integers(-150, 150, size=term_count(order))
    shape = Poly.from_pov(kind, vals, order=order if kind == "poly" else None)
    assert shape.pov_values() == vals.tolist()
    back = Polynomial.from_pov_vector(shape.pov_values(), order)
    assert back.coeffs.tobytes() == shape.polynomial.coeffs.tobytes()
    terms = shape.polynomial.terms()
    assert Polynomial.from_terms(terms, order).to_pov_vector() == vals.tolist()


def test_sparse_form_and_declared_order_are_kept():
    p = Polynomial.from_terms({(2, 0, 0): 1.5, (0, 0, 0): -1.0}, order=4)
    assert p.order == 4 and p.degree == 2
    assert len(p.to_pov_vector()) == 35
    assert Polynomial.from_terms({}).is_zero
    with pytest.raises(PolyprimsError, match="exceeds the order"):
        Polynomial.from_terms({(3, 0, 0): 1.0}, order=2)


def test_bad_sizes_and_orders_are_clear():
    with pytest.raises(PolyprimsError, match="needs 35 coefficients, got 34"):
        Poly.from_pov("quartic", np.ones(34))
    with pytest.raises(PolyprimsError, match="from 0 to 35"):
        Polynomial.from_pov_vector(np.ones(10), 36)
    with pytest.raises(PolyprimsError, match="finite"):
        Polynomial.from_pov_vector([np.nan] + [0] * 9, 2)


def test_gradient_is_exact():
    t = torus()
    p = RNG.normal(size=(100, 3))
    x, y, z = p.T
    s = x * x + y * y + z * z + 1 - 0.09
    expected = np.stack([4 * x * s - 8 * x, 4 * y * s, 4 * z * s - 8 * z], axis=1)
    np.testing.assert_allclose(t.gradient(p), expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("order", [0, 1, 2, 4, 7, 12])
def test_point_evaluation_matches_the_term_by_term_sum(order):
    rng = np.random.default_rng(order)
    c = rng.normal(size=(order + 1,) * 3)
    i, j, k = np.indices(c.shape)
    c[i + j + k > order] = 0
    c[rng.random(c.shape) < 0.3] = 0  # sparse, and some monomials only the derivatives need
    p = Polynomial(c)
    pts = rng.uniform(-1.5, 1.5, size=(300, 3))
    terms = [(e, v) for e, v in np.ndenumerate(c) if v]
    value = sum(v * pts[:, 0] ** a * pts[:, 1] ** b * pts[:, 2] ** d for (a, b, d), v in terms) + 0 * pts[:, 0]
    size = sum(abs(v) * np.abs(pts[:, 0] ** a * pts[:, 1] ** b * pts[:, 2] ** d) for (a, b, d), v in terms)
    grad = np.stack([p.derivative(axis).evaluate(pts) for axis in range(3)], axis=1)
    tol = 1e-13 * (1 + np.asarray(size))
    np.testing.assert_allclose(p.evaluate(pts, chunk=64), value, rtol=0, atol=tol.max())
    v2, g2, mag = p.value_and_gradient(pts, magnitude=True, chunk=100)
    np.testing.assert_allclose(v2, value, rtol=0, atol=tol.max())
    np.testing.assert_allclose(mag, size + 0 * pts[:, 0], rtol=1e-13)
    np.testing.assert_allclose(p.gradient(pts), g2, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(g2, grad, rtol=0, atol=1e-12 * (1 + np.max(size)))
    if order:
        h = 1e-6
        fd = np.stack([(p.evaluate(pts + h * e) - p.evaluate(pts - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
        np.testing.assert_allclose(g2, fd, rtol=1e-5, atol=1e-5 * (1 + size.max()))


def test_transformed_torus_evaluates_like_the_formula_on_transformed_points():
    m = translation([0.5, -2, 3]) @ rotation([30, -45, 70]) @ scaling([2, 0.5, 1.5])
    shape = Poly(torus(), "quartic").transformed(m)
    world = RNG.normal(size=(200, 3)) * 3
    obj = np.c_[world, np.ones(len(world))] @ np.linalg.inv(m).T
    np.testing.assert_allclose(shape.evaluate(world), torus_formula(obj[:, :3]), rtol=1e-10, atol=1e-10)
    composed = shape.world_polynomial()
    np.testing.assert_allclose(composed(world), torus_formula(obj[:, :3]), rtol=1e-9, atol=1e-9)
    # Composition order: rotate then translate is not translate then rotate.
    a = Poly(torus()).rotated([0, 0, 90]).translated([2, 0, 0])
    b = Poly(torus()).translated([2, 0, 0]).rotated([0, 0, 90])
    assert a.inside([[2, 1, 0]]).tolist() == [True]
    assert b.inside([[0, 3, 0]]).tolist() == [True]


def test_compose_affine_inverts():
    p = random_poly(5)
    a = rotation([10, 20, 30])[:3, :3] * 1.7
    b = np.array([0.3, -0.2, 0.9])
    q = p.compose_affine(a, b)
    ainv = np.linalg.inv(a)
    back = q.compose_affine(ainv, -ainv @ b)
    np.testing.assert_allclose(back.coeffs, p.coeffs, atol=1e-10)


@settings(max_examples=30, deadline=None)
@given(order=st.integers(1, 7), seed=st.integers(0, 2**32 - 1))
def test_restriction_matches_direct_evaluation(order, seed):
    rng = np.random.default_rng(seed)
    p = random_poly(order, rng)
    o, d = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    coef = p.restrict(o, d)
    assert coef.shape == (50, order + 1)
    t = rng.uniform(-2, 2, size=50)
    along = np.array([np.polyval(c, s) for c, s in zip(coef, t, strict=True)])
    direct = term_by_term(p, o + t[:, None] * d)
    scale = np.abs(list(p.terms().values())).sum() * (1 + np.abs(o + t[:, None] * d).max()) ** order
    np.testing.assert_allclose(along, direct, atol=1e-12 * scale)


@settings(max_examples=30, deadline=None)
@given(order=st.integers(1, 7), seed=st.integers(0, 2**32 - 1), affine=st.booleans())
def test_grid_evaluation_matches_point_evaluation(order, seed, affine):
    rng = np.random.default_rng(seed)
    p = random_poly(order, rng)
    xs, ys, zs = np.linspace(-1, 1.5, 9), np.linspace(-2, 0.5, 7), np.linspace(0.2, 1.1, 5)
    aff = rotation(rng.uniform(0, 90, 3))[:3] * 0.8 if affine else None
    grid = p.evaluate_grid(xs, ys, zs, affine=aff)
    pts = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    if aff is not None:
        pts = pts @ aff[:, :3].T + aff[:, 3]
    direct = term_by_term(p, pts).reshape(grid.shape)
    scale = np.abs(list(p.terms().values())).sum() * (1 + np.abs(pts).max()) ** order
    np.testing.assert_allclose(grid, direct, atol=1e-12 * scale)


def test_grid_line_polynomials_give_the_node_values():
    p = random_poly(4)
    xs, ys, zs = np.linspace(-1, 1, 6), np.linspace(0, 2, 5), np.linspace(-3, -1, 4)
    gp = GridPolynomial(p, xs, ys, zs)
    values = gp.values()
    for axis in range(3):
        lines = gp.line_coeffs(axis)
        s = gp.params[axis]
        along = np.stack([np.polyval(lines[:, None, :, :], s[i]) for i in range(len(s))])[:, 0]
        np.testing.assert_allclose(np.moveaxis(along, 0, axis), values, rtol=1e-12, atol=1e-10)


def test_grid_stays_accurate_far_from_the_origin():
    shape = Poly(torus()).translated([100, 0, 0])
    xs = np.linspace(98.5, 101.5, 31)
    ys = zs = np.linspace(-1.5, 1.5, 31)
    grid = shape.polynomial.evaluate_grid(xs, ys, zs, affine=shape.world_to_object)
    pts = np.stack(np.meshgrid(xs - 100, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
    np.testing.assert_allclose(grid.ravel(), torus_formula(pts), atol=1e-12)


def test_arithmetic_and_equation_text():
    x, y = Polynomial.from_terms({(1, 0, 0): 1}), Polynomial.from_terms({(0, 1, 0): 1})
    p = x**4 + 2 * x**2 * y**2 - 3
    assert p.equation() == "x⁴ + 2x²y² − 3 = 0"
    assert p.order == 4
    assert (-(x - y)).equation() == "−x + y = 0"
    assert Polynomial.from_terms({(0, 0, 2): 0.5}).equation() == "0.5z² = 0"
    assert p == Polynomial.from_terms({(4, 0, 0): 1, (2, 2, 0): 2, (0, 0, 0): -3}, order=6)


def test_gradient_bound_holds_wherever_coordinates_are_smaller():
    """``gradient_bound`` at a point bounds every partial derivative at every point no larger in any coordinate."""
    coeffs = np.zeros((5, 5, 5))
    coeffs[4, 0, 0] = coeffs[0, 4, 0] = coeffs[0, 0, 4] = 1.0
    coeffs[2, 2, 0], coeffs[1, 1, 1], coeffs[0, 0, 0] = -3.0, 2.5, -0.7
    f = Polynomial(coeffs, 4)
    corner = RNG.uniform(-2, 2, size=(50, 3))
    bound = f.gradient_bound(corner.T)  # (3, N)
    inside = corner[:, None, :] * RNG.uniform(-1, 1, size=(50, 20, 3))
    grad = np.abs(f.gradient(inside.reshape(-1, 3))).reshape(50, 20, 3)
    assert np.all(grad <= bound.T[:, None, :] * (1 + 1e-12))
    # tight at the point itself where all terms of a partial have one sign (x^4 alone: 4 |x|^3)
    quartic = np.zeros((5, 5, 5))
    quartic[4, 0, 0] = 1.0
    g = Polynomial(quartic, 4).gradient_bound(np.array([[-1.5], [0.3], [2.0]]))
    assert np.allclose(g[:, 0], [4 * 1.5**3, 0, 0])
