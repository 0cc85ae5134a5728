"""POV-Ray's bounding boxes, as ``min_extent``/``max_extent`` and ``trace`` see them.

POV-Ray keeps one axis-aligned box per object in single precision (``BBOX_VAL`` is a float): a
lower-left corner and the lengths. Each primitive computes its own (a sphere from its centre and
radius, a box from its corners, a cylinder, cone or torus as the box of its unit shape under its
transform, a plane or poly as the huge box of 2e10 a side, a quadric by a case analysis of its
coefficients); a transform either recomputes it from the primitive's data or maps the old box's eight
corners (``Recompute_BBox``), depending on the primitive and the transform, exactly as POV-Ray 3.7's
``Translate``/``Rotate``/``Scale``/``Transform`` methods do; a union takes the union of its
children's boxes, an intersection the intersection of its non-inverted children's (with planes as
half-spaces and quadrics confined to the box found so far); ``clipped_by`` and ``bounded_by`` replace
the box by their own when that is smaller. The parser records this state on every shape it builds
(:func:`attach` and the functions below), so the values agree with POV-Ray's to the last bit
wherever both compute the same float products.

The state lives in three attributes of a parsed :class:`~polyprims.shapes.Shape`: ``pov_box`` (a
:class:`Box`), ``pov_prim`` (the primitive's own data, None for CSG and the poly family) and
``pov_inverted`` (POV-Ray's inverted flag, which an intersection's box ignores).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Box", "HUGE", "attach", "box_of", "transformed", "inverted", "clipped", "finish_modifiers", "csg_box"]

HUGE = 2.0e10  # POV-Ray's BOUND_HUGE
EPSILON = 1.0e-10
CRITICAL_LENGTH = 1.0e6  # a quadric box longer than this is made huge
_F32 = np.float32


class Box(NamedTuple):
    """A POV-Ray bounding box: single-precision lower-left corner and lengths, each (3,) float32."""

    ll: np.ndarray
    lengths: np.ndarray

    @classmethod
    def make(cls, ll, lengths) -> Box:
        """``Make_BBox``: the corner and lengths rounded to single precision."""
        return cls(np.asarray(ll, dtype=np.float64).astype(_F32), np.asarray(lengths, dtype=np.float64).astype(_F32))

    @classmethod
    def from_min_max(cls, lo, hi) -> Box:
        """``Make_BBox_from_min_max``: lengths computed in double precision, then rounded."""
        lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        return cls.make(lo, hi - lo)

    def min_max(self) -> tuple[np.ndarray, np.ndarray]:
        """``Make_min_max_from_BBox``: the corners in double precision."""
        lo = self.ll.astype(np.float64)
        return lo, lo + self.lengths.astype(np.float64)

    def extents(self) -> tuple[np.ndarray, np.ndarray]:
        """``min_extent`` and ``max_extent`` as the SDL returns them (the sum in single precision)."""
        return self.ll.astype(np.float64), (self.ll + self.lengths).astype(np.float64)

    def volume(self) -> float:
        """``BOUNDS_VOLUME``: the product of the lengths in single precision."""
        return float(self.lengths[0] * self.lengths[1] * self.lengths[2])


INFINITE = Box.make([-HUGE / 2] * 3, [HUGE] * 3)


def recompute(box: Box, m: np.ndarray) -> Box:
    """``Recompute_BBox``: the box of the eight corners of ``box`` under ``m`` (4x4, column vectors)."""
    lo, hi = box.min_max()
    corners = np.array([[(hi if (i >> a) & 1 else lo)[a] for a in range(3)] for i in range(8)])
    world = corners @ m[:3, :3].T + m[:3, 3]
    mins = np.maximum(world.min(axis=0), -HUGE / 2)
    maxs = np.minimum(world.max(axis=0), HUGE / 2)
    return Box.from_min_max(mins, maxs)


# -- primitive data --------------------------------------------------------------------------------------


class _Sphere(NamedTuple):
    center: np.ndarray
    radius: float
    trans: np.ndarray | None


class _Corners(NamedTuple):  # a box primitive
    lo: np.ndarray
    hi: np.ndarray
    trans: np.ndarray | None


class _Unit(NamedTuple):  # cylinder, cone, torus: a fixed object-space box under a transform
    local: Box
    trans: np.ndarray


class _Plane(NamedTuple):
    normal: np.ndarray
    distance: float  # POV-Ray's Distance: the plane is normal . p + distance = 0
    trans: np.ndarray | None


class _Quadric(NamedTuple):  # the world coefficients are the shape's own; only the kind matters here
    pass


def _prim_box(prim) -> Box:
    if isinstance(prim, _Sphere):
        box = Box.make(prim.center - prim.radius, np.full(3, 2.0 * prim.radius))
        return box if prim.trans is None else recompute(box, prim.trans)
    if isinstance(prim, _Corners):
        box = Box.make(prim.lo, prim.hi - prim.lo)
        return box if prim.trans is None else recompute(box, prim.trans)
    if isinstance(prim, _Unit):
        return recompute(prim.local, prim.trans)
    return INFINITE


def attach(shape, kind: str, **data):
    """Record the POV-Ray box state of a primitive just parsed; returns ``shape``.

    ``kind`` and ``data``: ``"sphere"`` (center, radius), ``"box"`` (lo, hi, as POV-Ray sorts them),
    ``"cylinder"``/``"cone"`` (base, base_radius, apex, apex_radius), ``"torus"`` (major, minor),
    ``"plane"`` (normal, distance as written), ``"quadric"`` (coefficients A..J), ``"poly"``.
    """
    prim: _Sphere | _Corners | _Unit | _Plane | None
    if kind == "sphere":
        prim = _Sphere(np.asarray(data["center"], dtype=np.float64), float(data["radius"]), None)
    elif kind == "box":
        prim = _Corners(np.asarray(data["lo"], dtype=np.float64), np.asarray(data["hi"], dtype=np.float64), None)
    elif kind in ("cylinder", "cone"):
        trans, dist = cone_frame(data["base"], data["base_radius"], data["apex"], data["apex_radius"])
        prim = _Unit(Box.make([-1.0, -1.0, dist], [2.0, 2.0, 1.0 - dist]), trans)
    elif kind == "torus":
        r1, r2 = data["minor"], data["major"] + data["minor"]
        prim = _Unit(Box.make([-r2, -r1, -r2], [2.0 * r2, 2.0 * r1, 2.0 * r2]), np.eye(4))
    elif kind == "plane":
        n = np.asarray(data["normal"], dtype=np.float64)
        n = n / np.sqrt(n @ n)
        prim = _Plane(n, -float(data["distance"]), None)
    elif kind == "quadric":
        shape.pov_prim, shape.pov_inverted = _Quadric(), False
        lo, hi = np.full(3, -HUGE), np.full(3, HUGE)
        shape.pov_box = quadric_box(np.asarray(data["coefficients"], dtype=np.float64), lo, hi, INFINITE)
        return shape
    else:
        prim = None
    shape.pov_prim, shape.pov_inverted = prim, False
    shape.pov_box = _prim_box(prim)
    return shape


def box_of(shape) -> Box | None:
    """Return the POV-Ray box recorded on ``shape``, or None for a shape the parser did not build."""
    return getattr(shape, "pov_box", None)


def cone_frame(base, base_radius, apex, apex_radius) -> tuple[np.ndarray, float]:
    """POV-Ray's transform of a cylinder or cone (4x4, column vectors) and its ``dist``.

    The unit shape lies along +z from ``dist`` to 1 with radius 1 at z = 1 (``Compute_Cone_Data`` and
    ``Compute_Coordinate_Transform``: scale, then turn +z onto the axis about (-a_y, a_x, 0), then move).
    """
    base, apex = np.asarray(base, dtype=np.float64), np.asarray(apex, dtype=np.float64)
    r0, r1 = float(base_radius), float(apex_radius)
    axis = apex - base
    length = float(np.sqrt(axis @ axis))
    axis = axis / length
    if abs(r1 - r0) < EPSILON:
        return _coordinate_transform(base, axis, r1, length), 0.0
    if r1 < r0:  # the bigger end at the top
        base, apex, r0, r1, axis = apex, base, r1, r0, -axis
    tmp = r0 * length / (r1 - r0)
    origin = base - axis * tmp
    total = tmp + length
    if (r1 - r0) * length / total < EPSILON:
        return _coordinate_transform(base, axis, r1, length), 0.0
    return _coordinate_transform(origin, axis, r1, total), tmp / total


def _coordinate_transform(origin, up, radius, length):
    m = np.diag([radius, radius, length, 1.0])
    up = up.copy()
    if abs(up[2]) > 1.0 - EPSILON:
        pivot = np.array([1.0, 0.0, 0.0])
        up[2] = -1.0 if up[2] < 0.0 else 1.0
    else:
        pivot = np.array([-up[1], up[0], 0.0])
    m = _axis_rotation(pivot, np.arccos(up[2])) @ m
    t = np.eye(4)
    t[:3, 3] = origin
    return t @ m


def _axis_rotation(axis, angle):
    """POV-Ray's ``Compute_Axis_Rotation_Transform`` (4x4, column vectors)."""
    v = axis / np.sqrt(axis @ axis)
    c, s = np.cos(angle), np.sin(angle)
    x, y, z = v
    row = np.array(  # POV-Ray's row-vector matrix
        [
            [x * x + c * (1.0 - x * x), x * y * (1.0 - c) + z * s, x * z * (1.0 - c) - y * s],
            [x * y * (1.0 - c) - z * s, y * y + c * (1.0 - y * y), y * z * (1.0 - c) + x * s],
            [x * z * (1.0 - c) + y * s, y * z * (1.0 - c) - x * s, z * z + c * (1.0 - z * z)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = row.T
    return m


# -- transforms ------------------------------------------------------------------------------------------


def transformed(shape, kind: str, vector, m: np.ndarray) -> None:
    """Update the box state of ``shape`` (and its clipping and bounding shapes) after a transform.

    ``kind`` is ``"translate"``, ``"rotate"``, ``"scale"`` (with its ``vector``) or ``"transform"``;
    ``m`` is the 4x4 matrix (column vectors). A CSG transforms its children and maps its own box.
    """
    if box_of(shape) is None:
        return
    for other in [*shape.clipped_by, *([shape.bounded_by] if shape.bounded_by is not None else [])]:
        transformed(other, kind, vector, m)
    prim = shape.pov_prim
    if prim is None and hasattr(shape, "children"):  # a CSG: its children, then its own box mapped
        for c in shape.children:
            transformed(c, kind, vector, m)
        shape.pov_box = recompute(shape.pov_box, m)
    elif isinstance(prim, _Quadric):
        shape.pov_box = recompute(shape.pov_box, m)
    elif prim is not None:  # (the poly family stays huge)
        shape.pov_prim = _transformed_prim(prim, kind, np.asarray(vector, dtype=np.float64), m)
        shape.pov_box = _prim_box(shape.pov_prim)


def _compose(trans, m):
    return m.copy() if trans is None else m @ trans


def _transformed_prim(prim, kind, v, m):
    if isinstance(prim, _Sphere):
        if prim.trans is None and kind == "translate":
            return _Sphere(prim.center + v, prim.radius, None)
        if prim.trans is None and kind == "rotate":
            return _Sphere(m[:3, :3] @ prim.center, prim.radius, None)
        if prim.trans is None and kind == "scale" and v[0] == v[1] == v[2]:
            return _Sphere(prim.center * v[0], prim.radius * abs(v[0]), None)
        return _Sphere(prim.center, prim.radius, _compose(prim.trans, m))
    if isinstance(prim, _Corners):
        if prim.trans is None and kind == "translate":
            return _Corners(prim.lo + v, prim.hi + v, None)
        if prim.trans is None and kind == "scale":
            a, b = prim.lo * v, prim.hi * v
            return _Corners(np.minimum(a, b), np.maximum(a, b), None)
        return _Corners(prim.lo, prim.hi, _compose(prim.trans, m))
    if isinstance(prim, _Unit):
        return _Unit(prim.local, m @ prim.trans)
    if isinstance(prim, _Plane):
        if prim.trans is None and kind == "translate":
            return _Plane(prim.normal, prim.distance - float(prim.normal @ v), None)
        if prim.trans is None and kind == "rotate":
            return _Plane(m[:3, :3] @ prim.normal, prim.distance, None)
        if prim.trans is None and kind == "scale":
            n = prim.normal / v
            length = float(np.sqrt(n @ n))
            return _Plane(n / length, prim.distance / length, None)
        return _Plane(prim.normal, prim.distance, _compose(prim.trans, m))
    return prim


def inverted(shape) -> None:
    """Toggle POV-Ray's inverted flag (a plane instead turns its normal round, as POV-Ray does)."""
    if box_of(shape) is None:
        return
    if isinstance(shape.pov_prim, _Plane):
        p = shape.pov_prim
        shape.pov_prim = _Plane(-p.normal, -p.distance, p.trans)
    else:
        shape.pov_inverted = not shape.pov_inverted


def clipped(shape) -> None:
    """After ``clipped_by`` on a quadric: POV-Ray computes its box again, confined to the clipping boxes."""
    if box_of(shape) is not None and isinstance(shape.pov_prim, _Quadric):
        shape.pov_box = _quadric_own_box(shape, np.full(3, -HUGE), np.full(3, HUGE))


def _quadric_own_box(shape, lo, hi) -> Box:
    """Return a quadric's ``Compute_BBox(lo, hi)``: the box narrowed by its own clipping shapes first."""
    for c in shape.clipped_by:
        b = box_of(c)
        if b is None or c.pov_inverted:
            continue
        clo, chi = _plane_min_max(c.pov_prim) if isinstance(c.pov_prim, _Plane) else b.min_max()
        lo, hi = np.maximum(lo, clo), np.minimum(hi, chi)
    return quadric_box(_world_quadric(shape), lo, hi, shape.pov_box)


def finish_modifiers(shape) -> None:
    """After an object's modifiers: its ``bounded_by`` box, then its ``clipped_by`` box, if smaller."""
    if box_of(shape) is None:
        return
    groups = [[shape.bounded_by] if shape.bounded_by is not None else [], shape.clipped_by]
    for group in groups:
        known = [box_of(s) for s in group]
        if not group or any(b is None for b in known):
            continue
        lo, hi = np.full(3, -HUGE), np.full(3, HUGE)
        for s, b in zip(group, known, strict=True):
            if b is not None and not s.pov_inverted:
                blo, bhi = b.min_max()
                lo, hi = np.maximum(lo, blo), np.minimum(hi, bhi)
        box = Box.from_min_max(lo, hi)
        if box.volume() < shape.pov_box.volume():
            shape.pov_box = box


# -- CSG -------------------------------------------------------------------------------------------------


def csg_box(op: str, children: list) -> Box | None:
    """``CSG::Compute_BBox`` for a new CSG node over ``children``; None when a child has no recorded box.

    ``op`` is ``"union"``, ``"merge"``, ``"intersection"`` or ``"difference"`` (an intersection whose
    later operands are inverted, as POV-Ray builds it).
    """
    if any(box_of(c) is None for c in children):
        return None
    toggles = [op == "difference" and i > 0 for i in range(len(children))]
    if op in ("union", "merge"):
        lo, hi = np.full(3, HUGE), np.full(3, -HUGE)
        for c in children:
            clo, chi = c.pov_box.min_max()
            lo, hi = np.minimum(lo, clo), np.maximum(hi, chi)
    else:
        lo, hi = np.full(3, -HUGE), np.full(3, HUGE)
        quadrics = []
        for c, toggle in zip(children, toggles, strict=True):
            prim = c.pov_prim
            if isinstance(prim, _Plane):  # an inverted plane turns round instead of taking the flag
                if toggle:
                    prim = _Plane(-prim.normal, -prim.distance, prim.trans)
                clo, chi = _plane_min_max(prim)
            elif c.pov_inverted != toggle:
                continue
            elif isinstance(prim, _Quadric):
                quadrics.append(c)
                continue
            else:
                clo, chi = c.pov_box.min_max()
            lo, hi = np.maximum(lo, clo), np.minimum(hi, chi)
        for q in quadrics:  # last, confined to the box found so far (and the quadric keeps its new box)
            q.pov_box = _quadric_own_box(q, lo.copy(), hi.copy())
            qlo, qhi = q.pov_box.min_max()
            lo, hi = np.maximum(lo, qlo), np.minimum(hi, qhi)
    if np.any(lo > hi):
        return INFINITE  # POV-Ray keeps its initial (huge) box for a degenerate CSG box
    return Box.from_min_max(lo, hi)


def _plane_min_max(prim: _Plane):
    """``Compute_Plane_Min_Max``: an axis-aligned plane bounds one side (POV-Ray's formula for a transformed one)."""
    if prim.trans is None:
        n, d = prim.normal, -prim.distance
    else:
        a = prim.trans[:3, :3]
        n = a.T @ prim.normal  # MInvTransNormal (as POV-Ray writes it)
        inv = np.linalg.inv(prim.trans)
        p = inv[:3, :3] @ n + inv[:3, 3]
        d = -prim.distance - float(p @ n) + 1.0
    lo, hi = np.full(3, -HUGE / 2), np.full(3, HUGE / 2)
    for axis in range(3):
        others = [i for i in range(3) if i != axis]
        if abs(n[others[0]]) < EPSILON and abs(n[others[1]]) < EPSILON:
            if n[axis] > 0.0:
                hi[axis] = d
            else:
                lo[axis] = -d
    return lo, hi


def _world_quadric(shape) -> np.ndarray:
    """Return the world coefficients A..J (POV-Ray's quadric order) of a quadric leaf.

    As POV-Ray's ``Quadric::Transform``: the symmetric 4x4 form conjugated by the inverse transform (no
    error on overflow; an infinite coefficient simply gives the clip box).
    """
    c = shape.polynomial.padded(max(shape.polynomial.order, 2)).coeffs  # inverse: only a flag in POV-Ray
    form = np.array(
        [
            [c[2, 0, 0], c[1, 1, 0] / 2, c[1, 0, 1] / 2, c[1, 0, 0] / 2],
            [c[1, 1, 0] / 2, c[0, 2, 0], c[0, 1, 1] / 2, c[0, 1, 0] / 2],
            [c[1, 0, 1] / 2, c[0, 1, 1] / 2, c[0, 0, 2], c[0, 0, 1] / 2],
            [c[1, 0, 0] / 2, c[0, 1, 0] / 2, c[0, 0, 1] / 2, c[0, 0, 0]],
        ]
    )
    inv = np.linalg.inv(shape.transform)
    w = inv.T @ form @ inv
    return np.array(
        [
            w[0, 0],
            w[1, 1],
            w[2, 2],
            2 * w[0, 1],
            2 * w[0, 2],
            2 * w[1, 2],
            2 * w[0, 3],
            2 * w[1, 3],
            2 * w[2, 3],
            w[3, 3],
        ]
    )


def quadric_box(q: np.ndarray, clip_min: np.ndarray, clip_max: np.ndarray, old: Box) -> Box:
    """``Quadric::Compute_BBox(ClipMin, ClipMax)``: the box of a quadric in normal form, confined to a clip box.

    ``q`` holds A, B, C (squares), D, E, F (xy, xz, yz), G, H, I (x, y, z), J. A quadric with mixed terms,
    or one that is none of the recognised forms, gets the clip box; the result replaces ``old`` only if
    it is smaller.
    """
    sq = np.where(np.abs(q[0:3]) < EPSILON, 0.0, q[0:3])
    mixed = np.where(np.abs(q[3:6] / 2.0) < EPSILON, 0.0, q[3:6] / 2.0)
    lin = np.where(np.abs(q[6:9] / 2.0) < EPSILON, 0.0, q[6:9] / 2.0)
    j = 0.0 if abs(q[9]) < EPSILON else float(q[9])
    clip_min, clip_max = clip_min.astype(np.float64), clip_max.astype(np.float64)
    if np.any(mixed != 0.0):
        if float(np.prod(clip_max - clip_min)) < old.volume():
            return Box.from_min_max(clip_min, clip_max)
        return old
    shift = np.zeros(3)
    if np.any(lin != 0.0):
        for a in range(3):  # complete the squares (a linear-only axis: the vertex shifts by J / 2D)
            if sq[a] != 0.0:
                shift[a] = -lin[a] / sq[a]
            elif lin[a] != 0.0:
                shift[a] = j / (2.0 * lin[a])
        lin = lin + sq * shift
        j -= float(np.sum(shift * (sq * shift + 2.0 * lin)))
    lo, hi = np.full(3, -HUGE / 2), np.full(3, HUGE / 2)
    clip_min, clip_max = clip_min - shift, clip_max - shift
    if sq[0] < 0.0:  # make A non-negative
        sq, lin, j = -sq, -lin, -j
    _quadric_forms(sq, lin, j, clip_min, clip_max, lo, hi)
    lo, hi = np.maximum(lo, clip_min), np.minimum(hi, clip_max)
    if float(np.prod(hi - lo)) < old.volume():
        box = Box.from_min_max(lo + shift, hi + shift)
        if np.any(box.lengths > CRITICAL_LENGTH):
            return INFINITE
        return box
    return old


def _quadric_forms(sq, lin, j, cmin, cmax, lo, hi):
    """Narrow ``lo``/``hi`` (in place) for the quadric forms POV-Ray recognises (ellipsoids, cylinders, cones...)."""
    a, e, h = sq
    if a > 0.0 and e > 0.0 and h > 0.0 and j < 0.0:  # ellipsoid
        r = np.sqrt(-j / sq)
        lo[:], hi[:] = -r, r
    for axis in range(3):
        u, w = [i for i in range(3) if i != axis]
        s = sq
        if s[axis] == 0.0 and s[u] > 0.0 and s[w] > 0.0 and j < 0.0:  # cylinder along the axis
            for k in (u, w):
                lo[k], hi[k] = -np.sqrt(-j / s[k]), np.sqrt(-j / s[k])
    _cones_and_hyperboloids(sq, j, cmin, cmax, lo, hi)
    _paraboloids(sq, lin, j, cmin, cmax, lo, hi)


def _cones_and_hyperboloids(sq, j, cmin, cmax, lo, hi):
    """Narrow the box for cones (J = 0) and hyperboloids about each axis, confined along that axis."""
    for axis in range(3):
        u, w = [i for i in range(3) if i != axis]
        s = sq
        # the axis term has the sign opposite to the two others: a cone (J = 0) or a hyperboloid
        if axis == 0:
            signs_ok = s[0] > 0.0 and s[1] < 0.0 and s[2] < 0.0
        else:
            signs_ok = s[0] > 0.0 and s[axis] < 0.0 and s[3 - axis] > 0.0
        if not signs_ok:
            continue
        ends = (cmin[axis], cmax[axis])
        if j == 0.0:  # cone: radius grows linearly along the axis
            if axis == 0:
                scale = [np.sqrt(-1.0 / s[k]) / np.sqrt(1.0 / s[0]) for k in (u, w)]
            else:
                scale = [np.sqrt(1.0 / s[k]) / np.sqrt(-1.0 / s[axis]) for k in (u, w)]
            for k, f in zip((u, w), scale, strict=True):
                r = max(abs(ends[0] * f), abs(ends[1] * f))
                lo[k], hi[k] = -r, r
        elif (axis == 0 and j > 0.0) or (axis != 0 and j < 0.0):  # hyperboloid: radius from the axis coordinate
            for k in (u, w):
                if axis == 0:
                    r = max(np.sqrt(-(1.0 + s[0] * t * t) / s[k]) for t in ends)
                else:
                    r = max(np.sqrt((1.0 - s[axis] * t * t) / s[k]) for t in ends)
                lo[k], hi[k] = -r, r


def _paraboloids(sq, lin, j, cmin, cmax, lo, hi):
    """Paraboloids along each axis (no square term on it, a linear one, J = 0), confined along the axis."""
    for axis in range(3):
        u, w = [i for i in range(3) if i != axis]
        d = lin[axis]
        if not (sq[axis] == 0.0 and d != 0.0 and sq[u] * sq[w] > 0.0 and j == 0.0):
            continue
        s0 = sq[u]
        if axis == 0:
            low_end = max(0.0, cmin[0]) if d * s0 < 0 else cmin[0]
            high_end = min(0.0, cmax[0]) if d * s0 > 0 else cmax[0]
            keep_low, keep_high = d * s0 < 0, d * s0 > 0
        elif axis == 1:
            low_end = cmin[1] if d > 0 else max(0.0, cmin[1])
            high_end = cmax[1] if d < 0 else min(0.0, cmax[1])
            keep_low, keep_high = d < 0, d > 0
        else:
            low_end = max(cmin[2], 0.0) if d < 0 else cmin[2]
            high_end = min(0.0, cmax[2]) if d > 0 else cmax[2]
            keep_low, keep_high = d < 0, d > 0
        for k in (u, w):
            r = max(np.sqrt(abs(2.0 * d * t / sq[k])) for t in (low_end, high_end))
            lo[k], hi[k] = -r, r
        if keep_low:
            lo[axis] = max(0.0, cmin[axis])
        if keep_high:
            hi[axis] = min(0.0, cmax[axis])
