"""SDL ``trace(OBJECT, start, direction [, normal])`` on modelled objects, with POV-Ray 3.7's semantics.

POV-Ray's ``Find_Intersection``: the ray (direction normalised) must meet the object's bounding box
and its ``bounded_by`` objects (or start inside them); every primitive reports its intersections
beyond its own depth tolerance and inside its ``clipped_by`` objects; a union reports all of its
children's, an intersection those inside all other children, a merge those inside no other child
(a difference is an intersection with its later operands inverted, and ``inverse`` turns a union or
merge into an intersection of inverted children, an intersection into a merge); the nearest at a
depth of at least 1e-4 wins. The normal is the primitive's outward normal there, turned round when
the primitive is inverted.

The intersections come from the restriction of each leaf's polynomial to the ray: planes and
quadrics (spheres, cylinders, cones, boxes) in closed form with a certified discriminant sign
(:func:`polyprims.roots.real_roots` decides the doubtful cases), higher orders from
:func:`~polyprims.roots.real_roots` itself. Everything is scalar Python per ray: scenes call trace
hundreds of thousands of times, one ray at a time.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from ..roots import real_roots
from ..shapes import CSG, Poly, Shape
from .bounds import box_of

__all__ = ["trace", "MIN_ISECT_DEPTH"]

MIN_ISECT_DEPTH = 1.0e-4  # POV-Ray: the nearest accepted intersection
MAX_DISTANCE = 1.0e7
_EPS = np.finfo(np.float64).eps
_DEPTH_TOLERANCE = {  # POV-Ray's per primitive (object space); 1e-6 for the rest
    **dict.fromkeys(("poly", "cubic", "quartic", "polynomial", "torus"), 1e-4),
    **dict.fromkeys(("cylinder", "cone"), 1e-9),
}
_MORPH = {"union": "intersection", "merge": "intersection", "intersection": "merge"}
_VIEWS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # traced shape -> its POV-Ray view (shapes a
# scene names are not changed after their declaration: modifiers work on copies)


def trace(shape: Shape, origin, direction):
    """Return POV-Ray's ``trace()`` of ``shape``: ``(point, normal)`` (two (3,) arrays), or None for a miss.

    Parameters
    ----------
    shape : Shape
        A parsed object (its POV-Ray bounding box, if recorded, is tested first, as POV-Ray does).
    origin, direction : array_like, shape (3,)
        The ray; the direction is normalised (a zero direction misses).
    """
    o = [float(v) for v in origin]
    vector = np.asarray(direction, dtype=np.float64)
    length = math.sqrt(float(vector @ vector))
    if not length > 0.0 or not math.isfinite(length):
        return None
    d = [float(v) / length for v in vector]
    view = _VIEWS.get(shape)
    if view is None:
        view = _VIEWS[shape] = _view(shape)
    hit = _find(view, o, d)
    if hit is None:
        return None
    t, leaf = hit
    p = [o[i] + t * d[i] for i in range(3)]
    return np.array(p), leaf.normal(p)


def _find(node, o, d):
    """``Find_Intersection``: the nearest hit (t, leaf) at depth >= MIN_ISECT_DEPTH, or None."""
    if node.box is not None and not _slab(node.box, o, d):
        return None
    if node.bound is not None and not _ray_in_bound(node.bound, o, d):
        return None
    best = None
    for t, leaf in node.hits(o, d):
        if t >= MIN_ISECT_DEPTH and (best is None or t < best[0]):
            best = (t, leaf)
    return best


def _reach(shape):
    """Return a world box (lo, hi) holding the surface of ``shape`` (padded), or None when it is unbounded."""
    box = shape.finite_bounds()
    if box is None:
        return None
    lo, hi = (np.asarray(b, dtype=np.float64) for b in box)
    pad = 1e-9 * (1.0 + float(np.max(np.abs(np.concatenate([lo, hi])))))
    return (lo - pad).tolist(), (hi + pad).tolist()


def _slab_reach(reach, o, d) -> bool:
    """Tell whether the ray (from ``o``, at any depth beyond 0) meets the box ``reach`` (a conservative test)."""
    lo, hi = reach
    tmin, tmax = 0.0, math.inf
    for a in range(3):
        if d[a] == 0.0:
            if o[a] < lo[a] or o[a] > hi[a]:
                return False
            continue
        t0, t1 = (lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]
        if t0 > t1:
            t0, t1 = t1, t0
        tmin, tmax = max(tmin, t0), min(tmax, t1)
        if tmin > tmax:
            return False
    return True


def _ray_in_bound(bound, o, d) -> bool:
    return _find(bound, o, d) is not None or bound.inside(o)


def _slab(box, o, d) -> bool:
    """``Intersect_BBox``: does the ray meet the box beyond MIN_ISECT_DEPTH (the box in double precision)."""
    lo, hi = box.min_max()
    tmin, tmax = -math.inf, math.inf
    for a in range(3):
        if d[a] == 0.0:  # 1/0 is infinite: the slab holds the whole ray or none of it (NaN: POV-Ray's test fails)
            if lo[a] == o[a] or hi[a] == o[a]:
                continue
            t0, t1 = (-math.inf, math.inf) if lo[a] < o[a] < hi[a] else (math.inf, math.inf)
        else:
            inv = 1.0 / d[a]
            t0, t1 = (lo[a] - o[a]) * inv, (hi[a] - o[a]) * inv
            if inv < 0.0:
                t0, t1 = t1, t0
        if tmin > t1 or t0 > tmax:
            return False
        tmin, tmax = max(tmin, t0), min(tmax, t1)
    return bool(tmax > MIN_ISECT_DEPTH)


# -- POV-Ray's view of a shape tree ------------------------------------------------------------------------


def _view(shape: Shape, flip: bool = False):
    """Return the tree as POV-Ray holds it: inversions pushed down (De Morgan), differences as intersections.

    ``flip``: POV-Ray inverted this shape (its inside is the complement of ours, before its own clipping).
    """
    if isinstance(shape, Poly):
        return _Leaf(shape, flip)
    assert isinstance(shape, CSG)
    return _Node(shape, flip)


class _Common:
    def _setup(self, shape, flip):
        self.flip = flip
        self.clips = [_view(c) for c in shape.clipped_by]
        self.bound = None if shape.bounded_by is None else _view(shape.bounded_by)
        self.box = box_of(shape) if not flip else None

    def clip_ok(self, p) -> bool:
        return all(c.inside(p) for c in self.clips)


class _Node(_Common):
    """A CSG node in POV-Ray's form: ``op`` union, merge or intersection over children views."""

    def __init__(self, shape: CSG, flip: bool):
        self._setup(shape, flip)
        inv = shape.inverse != flip
        flips = [inv != (shape.op == "difference" and i > 0) for i in range(len(shape.children))]
        op = "intersection" if shape.op == "difference" else shape.op
        self.op = _MORPH[op] if inv else op
        self.children = [_view(c, f) for c, f in zip(shape.children, flips, strict=True)]
        self.others = [[c for c in self.children if c is not child] for child in self.children]
        # a box holding each child's surface (or None): a ray that misses it has no hits there
        self.reach = [None if f else _reach(c) for c, f in zip(shape.children, flips, strict=True)]

    def inside(self, p) -> bool:
        if self.op == "intersection":
            ok = all(c.inside(p) for c in self.children)
        else:
            ok = any(c.inside(p) for c in self.children)
        return ok and self.clip_ok(p)

    def hits(self, o, d):
        found = []
        for child, others, reach in zip(self.children, self.others, self.reach, strict=True):
            if reach is not None and not _slab_reach(reach, o, d):
                continue
            if child.bound is not None and not _ray_in_bound(child.bound, o, d):
                continue
            for t, leaf in child.hits(o, d):
                p = [o[i] + t * d[i] for i in range(3)]
                if self.op == "intersection" and not all(c.inside(p) for c in others):
                    continue
                if self.op == "merge" and any(c.inside(p) for c in others):
                    continue
                if self.clip_ok(p):
                    found.append((t, leaf))
        return found


class _Leaf(_Common):
    """A polynomial primitive: its polynomial along rays, its inside and its normal (object space)."""

    def __init__(self, shape: Poly, flip: bool):
        self._setup(shape, flip)
        self.inverted = shape.inverse != flip  # POV-Ray's flag: inside is f >= 0, the normal turns round
        inv = np.linalg.inv(shape.transform)
        self.a, self.b = inv[:3, :3], inv[:3, 3]
        self.rows = inv[:3, :3].tolist()
        self.shift = inv[:3, 3].tolist()
        self.poly = shape.polynomial
        self.degree = self.poly.degree
        self.tol = _DEPTH_TOLERANCE.get(shape.source or shape.kind, 1.0e-6)
        if self.degree <= 2:
            c = self.poly.padded(max(self.poly.order, 2)).coeffs
            self.q = [float(v) for v in (c[2, 0, 0], c[0, 2, 0], c[0, 0, 2], c[1, 1, 0], c[1, 0, 1], c[0, 1, 1])]
            self.g = [float(v) for v in (c[1, 0, 0], c[0, 1, 0], c[0, 0, 1])]
            self.k = float(c[0, 0, 0])

    def _object(self, p, linear_only=False):
        r = self.rows
        out = [r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] for i in range(3)]
        if not linear_only:
            out = [out[i] + self.shift[i] for i in range(3)]
        return out

    def value(self, p) -> float:
        x, y, z = self._object(p)
        if self.degree <= 2:
            q, g = self.q, self.g
            return (q[0] * x * x + q[1] * y * y + q[2] * z * z + q[3] * x * y + q[4] * x * z + q[5] * y * z) + (
                g[0] * x + g[1] * y + g[2] * z + self.k
            )
        return float(self.poly.evaluate(np.array([[x, y, z]]))[0])

    def inside(self, p) -> bool:
        return ((self.value(p) < 0.0) != self.inverted) and self.clip_ok(p)

    def normal(self, p) -> np.ndarray:
        x = self._object(p)
        if self.degree <= 2:
            q, g = self.q, self.g
            grad = np.array(
                [
                    2.0 * q[0] * x[0] + q[3] * x[1] + q[4] * x[2] + g[0],
                    2.0 * q[1] * x[1] + q[3] * x[0] + q[5] * x[2] + g[1],
                    2.0 * q[2] * x[2] + q[4] * x[0] + q[5] * x[1] + g[2],
                ]
            )
        else:
            grad = self.poly.gradient(np.array([x]))[0]
        world = self.a.T @ grad  # the gradient of f(M^-1 p) in world space
        n = float(np.sqrt(world @ world))
        world = world / n if n > 0.0 else world
        return -world if self.inverted else world

    def hits(self, o, d):
        oo = self._object(o)
        dd = self._object(d, linear_only=True)
        scale = math.sqrt(dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2])  # object units per world unit
        roots = self._roots(oo, dd)
        found = []
        for t in roots:
            if t * scale > self.tol and t < MAX_DISTANCE:
                p = [o[i] + t * d[i] for i in range(3)]
                if self.clip_ok(p):
                    found.append((t, self))
        return found

    def _roots(self, o, d):
        if self.degree > 2:
            coeffs = self.poly.restrict(np.array([o]), np.array([d]))
            roots, _ = real_roots(coeffs, 0.0, MAX_DISTANCE, method="closed")
            return roots.tolist()
        q, g = self.q, self.g
        ox, oy, oz = o
        dx, dy, dz = d
        a = q[0] * dx * dx + q[1] * dy * dy + q[2] * dz * dz + q[3] * dx * dy + q[4] * dx * dz + q[5] * dy * dz
        b = (
            2.0 * (q[0] * ox * dx + q[1] * oy * dy + q[2] * oz * dz)
            + q[3] * (ox * dy + oy * dx)
            + q[4] * (ox * dz + oz * dx)
            + q[5] * (oy * dz + oz * dy)
            + g[0] * dx
            + g[1] * dy
            + g[2] * dz
        )
        c = self.value_object(o)
        return _quadratic_roots(a, b, c)

    def value_object(self, x) -> float:
        q, g = self.q, self.g
        return (
            q[0] * x[0] * x[0]
            + q[1] * x[1] * x[1]
            + q[2] * x[2] * x[2]
            + q[3] * x[0] * x[1]
            + q[4] * x[0] * x[2]
            + q[5] * x[1] * x[2]
            + g[0] * x[0]
            + g[1] * x[1]
            + g[2] * x[2]
            + self.k
        )


def _quadratic_roots(a: float, b: float, c: float) -> list[float]:
    """Real roots of a t^2 + b t + c in [0, MAX_DISTANCE], the discriminant's sign certified by its rounding bound.

    Where the sign is in doubt (a ray grazing the surface) the certified solver decides.
    """
    scale = max(abs(a), abs(b), abs(c))
    if scale == 0.0:
        return []
    if abs(a) <= 4.0 * _EPS * scale:  # (nearly) linear along this ray
        if abs(a) == 0.0:
            return [-c / b] if b != 0.0 else []
        return real_roots(np.array([a, b, c]), 0.0, MAX_DISTANCE)[0].tolist()
    disc = b * b - 4.0 * a * c
    bound = 8.0 * _EPS * (b * b + 4.0 * abs(a * c))
    if disc < -bound:
        return []
    if disc <= bound:
        return real_roots(np.array([a, b, c]), 0.0, MAX_DISTANCE)[0].tolist()
    s = math.sqrt(disc)
    h = -0.5 * (b + math.copysign(s, b))
    return sorted((h / a, c / h))
