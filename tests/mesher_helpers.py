"""Polynomials and mesh checks shared by the mesher tests: analytic surfaces, validity and surface error."""

import numpy as np
import pytest

from polyprims.polynomial import Polynomial
from polyprims.shapes import Poly

X = Polynomial.from_terms({(1, 0, 0): 1.0})
Y = Polynomial.from_terms({(0, 1, 0): 1.0})
Z = Polynomial.from_terms({(0, 0, 1): 1.0})
ONE = Polynomial.from_terms({(0, 0, 0): 1.0})


tight = Polynomial.tight  # the declared order lowered to the true degree (at least 1)


def sphere(r=1.0, c=(0.0, 0.0, 0.0)):
    return tight((X - ONE * c[0]) ** 2 + (Y - ONE * c[1]) ** 2 + (Z - ONE * c[2]) ** 2 - ONE * (r * r))


def torus(big=1.0, small=0.3):
    """POV's torus: around the y axis."""
    return tight((X**2 + Y**2 + Z**2 + ONE * (big**2 - small**2)) ** 2 - (X**2 + Z**2) * (4 * big**2))


def box(h):
    """Return the cube [-h, h]³ as bounds."""
    return ((-h, -h, -h), (h, h, h))


def check_valid(m, *, min_kept=0.99):
    """Check that the mesh is closed, outward, manifold3d-valid, no NaN, no degenerate triangle.

    manifold3d may collapse a few slivers within its tolerance: at least the fraction ``min_kept`` of the
    faces must survive (at singular points it may collapse many, so the hard cases pass 0).
    """
    assert len(m.faces) > 0
    assert m.is_closed()
    assert m.volume() > 0
    assert np.isfinite(m.vertices).all() and np.isfinite(m.normals).all()
    assert np.allclose(np.linalg.norm(m.normals, axis=1), 1.0)
    assert not m.degenerate_faces().any()
    man = m.to_manifold()
    assert man.status().name == "NoError"
    assert man.num_tri() >= min_kept * len(m.faces)
    assert man.volume() == pytest.approx(m.volume(), rel=1e-9)


def surface_error(poly, m):
    """Max |f| / |grad f| over surface vertices (not on the box), world units."""
    on = np.ones(len(m.vertices), bool)
    on[np.unique(m.faces[m.face_source < 0].ravel())] = False
    pts = m.vertices[on]
    if isinstance(poly, Poly):
        value, grad = poly.evaluate(pts), poly.world_polynomial().gradient(pts)
    else:
        value, grad = poly.evaluate(pts), poly.gradient(pts)
    return np.max(np.abs(value) / np.linalg.norm(grad, axis=1))


def thin_triangles(m):
    """Triangles of zero area or thinner than manifold3d's tolerance, as a boolean mask (F,).

    Near-zero means: the triangle's smallest height is at most manifold3d's tolerance for the mesh (1e-12 of
    its largest coordinate). manifold3d collapses such triangles, so a boolean would change the mesh; and it
    is the scale of the vertices' own float64 rounding and accuracy (1e-12 of the box), below which a
    triangle's normal and orientation are rounding noise.
    """
    tri = m.vertices[m.faces]
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    longest = np.linalg.norm(tri[:, [1, 2, 0]] - tri, axis=2).max(axis=1)
    tolerance = m.to_manifold().get_tolerance()
    assert tolerance == pytest.approx(1e-12 * np.abs(m.vertices).max(), rel=1e-6)
    return (area2 == 0) | (area2 <= tolerance * longest)


def check_no_thin_triangles(m):
    """No zero-area or near-zero triangle (:func:`thin_triangles`); manifold3d keeps every triangle."""
    assert not m.degenerate_faces().any()
    assert not thin_triangles(m).any()
    man = m.to_manifold()
    assert man.status().name == "NoError" and man.num_tri() == len(m.faces)
