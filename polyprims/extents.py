"""Boxes around shapes, axis by axis, and the box a scene's infinite objects are meshed in.

:meth:`Shape.finite_bounds <polyprims.shapes.Shape.finite_bounds>` knows a box only where a whole
subtree is finite (spheres, ellipsoids, boxes, ``clipped_by``, ``bounded_by``). Real scenes build finite
solids from infinite parts: a slab of two planes cut from a hyperboloid (a chess pawn's neck), a
bevelled frame of five planes, a cylinder capped by planes. :func:`extent` bounds every axis on its
own (an end may be infinite) and reads such intersections:

- the half-spaces (planes) of an intersection bound a convex polyhedron: its box is the box of its
  vertices, found by solving every triple of planes (with a far box closing the open directions, so an
  end reached only by the far box is infinite);
- a quadric ``{f < 0}`` whose quadratic part is positive definite along some axes ``I`` is, for fixed
  values of the other axes ``F``, an ellipsoid in the ``I`` axes whose centre moves linearly with them
  and whose size grows with a quadratic ``depth`` of them; within the ``F`` slab it is bounded by the
  extremes of the centre and of the depth (both exact on a box), so a capped cylinder or hyperboloid
  gets its true box.

:func:`scene_box` is the rule for infinite objects: the box of the scene's finite parts grown by a
margin on every side (or, when nothing is finite, of the camera's position and its feet on the
scene's planes), stretched until it reaches every plane of an infinite object. The import
(:mod:`polyprims.importplan`) and the command line both mesh infinite objects in it.

Every box is conservative: the solid lies inside it (up to rounding in the last bits); it may be
larger than the solid.
"""

import copy as _copy
import itertools
from dataclasses import dataclass

import numpy as np

from . import transforms
from .shapes import CSG, Poly

__all__ = ["SceneBox", "extent", "finite_box", "half_space", "scene_box"]

#: The margin of :func:`scene_box`, as a fraction of the largest side of the finite parts' box.
MARGIN = 0.1

#: Planes of one intersection beyond which the polyhedron is not solved (C(k, 3) triples).
MAX_PLANES = 40

_EVERYWHERE = np.array([[-np.inf] * 3, [np.inf] * 3])


def _box(lo, hi):
    return np.array([lo, hi], dtype=np.float64)


def _meet(a, b):
    return _box(np.maximum(a[0], b[0]), np.minimum(a[1], b[1]))


def _join(boxes):
    if not boxes:
        return _box([np.inf] * 3, [-np.inf] * 3)  # empty
    return _box(np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0))


def is_finite(box):
    """Return True when ``box`` (2, 3) is finite on every side."""
    return bool(np.all(np.isfinite(box)))


def finite_box(shape, *, memo=None):
    """Return the finite world box ``(lo, hi)`` of ``shape`` from :func:`extent`, or None when it is infinite.

    The drop-in for ``shape.finite_bounds()`` that also reads intersections of planes and quadrics.

    Examples
    --------
    >>> from polyprims import loads
    >>> neck = loads("intersection { quadric { <1, -1, 1>, 0, 0, -1 } plane { y, 2 } plane { -y, -1 } }")
    >>> lo, hi = finite_box(neck.objects[0])
    >>> print(neck.objects[0].finite_bounds(), lo.round(3).tolist(), hi.round(3).tolist())
    None [-2.236, 1.0, -2.236] [2.236, 2.0, 2.236]
    """
    box = extent(shape, memo=memo)
    return (box[0], box[1]) if is_finite(box) else None


def extent(shape, *, memo=None):
    """Return a box (2, 3) holding ``shape``'s solid, world axes; an infinite end is ``±inf``.

    Empty solids give ``lo > hi`` on some axis. ``memo``, a dict, keeps the box of every subtree (and the
    subtree itself, so that its ``id`` stays its own), so that asking again for nested subtrees costs nothing.
    """
    if memo is None:
        return _extent(shape, None)
    hit = memo.get(id(shape))
    if hit is None:
        hit = memo[id(shape)] = (shape, _extent(shape, memo))
    return hit[1]


def _extent(shape, memo):
    if isinstance(shape, Poly):
        box = _leaf_extent(shape)
    elif shape.local_bounds is not None and not shape.inverse:  # a box: its corners' box is exact
        box = _box(*shape.local_bounds)
    elif shape.inverse:
        box = _EVERYWHERE.copy()
    elif shape.op in ("union", "merge"):
        box = _join([extent(c, memo=memo) for c in shape.children])
    elif shape.op == "intersection":
        box = _intersection_extent(shape.children, [], memo)
    else:  # difference: inside the first child and outside the others (a subtracted leaf is its complement)
        first, rest = (shape.children[:1], shape.children[1:])
        box = _intersection_extent(first, [c for c in rest if isinstance(c, Poly)], memo) if first else _join([])
    for clip in shape.clipped_by:
        box = _meet(box, extent(clip, memo=memo))
    if shape.bounded_by is not None:
        box = _meet(box, extent(shape.bounded_by, memo=memo))
    return box


def _leaf_extent(leaf):
    """Box of a leaf: its own finite bounds, or a half-space's side; clipped_by and bounded_by come later."""
    own = leaf.finite_bounds()  # spheres, tori, ellipsoids (clipped_by and bounded_by are met again later)
    if own is not None:
        return _box(*own)
    plane = _half_space(leaf, complement=False)
    box = _EVERYWHERE.copy()
    if plane is not None:
        n, d = plane
        axis = int(np.argmax(np.abs(n)))
        if np.sum(np.abs(n)) - abs(n[axis]) <= 1e-12 * abs(n[axis]):  # n_a x_a <= d (rounding aside)
            box[1 if n[axis] > 0 else 0, axis] = d / n[axis]
    return box


def _world_to_object(leaf):
    """Return ``(A, b)`` with object point ``A p + b`` for world point ``p``."""
    inv = transforms.affine_inverse(leaf.transform)
    return inv[:3, :3], inv[:3, 3]


def half_space(leaf):
    """Return ``(n, d)`` with the solid of a plane leaf (``inverse`` included) ``{n·p <= d}``, world axes.

    The normal is the world gradient, not normalised. None for a leaf that is not a plane.
    """
    return _half_space(leaf, complement=False)


def _half_space(leaf, *, complement):
    """Return ``(n, d)`` with the leaf's solid (or its complement) ``{n·p <= d}``, for a plane leaf; else None."""
    if leaf.polynomial.degree != 1:
        return None
    c = leaf.polynomial.padded(1).coeffs
    a, b = _world_to_object(leaf)
    n_obj = np.array([c[1, 0, 0], c[0, 1, 0], c[0, 0, 1]])
    n, d = a.T @ n_obj, -(c[0, 0, 0] + n_obj @ b)
    flip = leaf.inverse != complement
    return (-n, -d) if flip else (n, d)


def _quadric(leaf, *, complement):
    """Return ``(Q, g, c)`` with the solid ``{p·Qp + g·p + c < 0}`` of a degree-2 leaf (or its complement)."""
    if leaf.polynomial.degree != 2:
        return None
    w = leaf.polynomial.padded(2).coeffs
    q = np.array(
        [
            [w[2, 0, 0], w[1, 1, 0] / 2, w[1, 0, 1] / 2],
            [w[1, 1, 0] / 2, w[0, 2, 0], w[0, 1, 1] / 2],
            [w[1, 0, 1] / 2, w[0, 1, 1] / 2, w[0, 0, 2]],
        ]
    )
    g, c = np.array([w[1, 0, 0], w[0, 1, 0], w[0, 0, 1]]), w[0, 0, 0]
    a, b = _world_to_object(leaf)  # f(A p + b) in world points p
    q, g, c = a.T @ q @ a, a.T @ (2 * q @ b + g), b @ q @ b + g @ b + c
    flip = leaf.inverse != complement
    return (-q, -g, -c) if flip else (q, g, c)


def _intersection_extent(members, subtracted, memo):
    """Box of the intersection of ``members`` and of the complements of the leaves ``subtracted``."""
    box = _EVERYWHERE.copy()
    for c in members:
        box = _meet(box, extent(c, memo=memo))
    # a clipped member is a subset of its leaf's solid; a clipped subtracted leaf's complement is not
    leaves = [(c, False) for c in members if isinstance(c, Poly)]
    leaves += [(c, True) for c in subtracted if not c.clipped_by]
    planes = [p for p in (_half_space(c, complement=k) for c, k in leaves) if p is not None]
    quadrics = [(c, k) for c, k in leaves if c.polynomial.degree == 2]
    cut = any(c.polynomial.degree == 1 for c in subtracted)  # a subtracted plane cuts even a finite box
    box = _slab_box(planes, [_quadric(c, complement=k) for c, k in quadrics], box, cut=cut)
    # A quadric turned off the axes (a lamp shade: a cylinder between two planes, all rotated together) is
    # bounded in its own axes: the planes taken there, the box found there, its corners taken back.
    for leaf, k in quadrics:
        if is_finite(box) or np.any(box[1] < box[0]) or not 1 <= len(planes) <= MAX_PLANES:
            break
        m = leaf.transform
        local_planes = [(m[:3, :3].T @ n, d - n @ m[:3, 3]) for n, d in planes]
        q, g, c = _quadric(_with_transform(leaf, np.eye(4)), complement=k)
        local = _slab_box(local_planes, [(q, g, c)], _EVERYWHERE.copy(), cut=False)
        if is_finite(local) and np.all(local[1] >= local[0]):
            box = _meet(box, _box(*transforms.transform_bounds(local, m)))
    return box


def _with_transform(leaf, matrix):
    """Return a shallow copy of a leaf with another transform (its polynomial shared)."""
    out = _copy.copy(leaf)
    out.transform = matrix
    return out


def _slab_box(planes, quadrics, box, *, cut):
    """Refine ``box`` by the polyhedron of ``planes`` and the quadrics' sections, alternately (twice)."""
    for _ in range(2):  # the planes bound the quadrics' slabs, which bound the polyhedron's open sides
        if np.any(box[1] < box[0]) or (is_finite(box) and not cut):
            break
        if 1 <= len(planes) <= MAX_PLANES:
            box = _meet(box, _polyhedron_box(planes, box))
        for q in quadrics:
            box = _meet(box, _quadric_box(*q, box))
        cut = False
    return box


def _polyhedron_box(planes, box):
    """Box of ``{n·p <= d for all planes} ∩ box``: the box of its vertices.

    The open sides of ``box`` are closed by a far box, twice (at two distances): an end that moves with
    the far box is infinite.
    """
    finite = box[np.isfinite(box)]
    scale = max([1.0, *np.abs(finite).tolist(), *(abs(d) for _, d in planes)])
    near, far = (_vertex_box(planes, box, 1e6 * scale * f, scale) for f in (1.0, 2.0))
    if np.any(near[1] < near[0]):
        return near
    tol = 1e-6 * scale
    near[0][np.abs(near[0] - far[0]) > tol] = -np.inf
    near[1][np.abs(near[1] - far[1]) > tol] = np.inf
    return near


def _vertex_box(planes, box, far, scale):
    """Box of the vertices of ``{n·p <= d} ∩ box``, the open sides of ``box`` closed at ``±far``."""
    closed = np.where(np.isfinite(box), box, np.array([[-far] * 3, [far] * 3]))
    eye = np.eye(3)
    normals = np.array([n for n, _ in planes] + [-eye[a] for a in range(3)] + [eye[a] for a in range(3)])
    offsets = np.array([d for _, d in planes] + [-closed[0, a] for a in range(3)] + [closed[1, a] for a in range(3)])
    triples = np.array(list(itertools.combinations(range(len(normals)), 3)))
    a = normals[triples]
    det = np.linalg.det(a)
    ok = np.abs(det) > 1e-12 * np.prod(np.linalg.norm(a, axis=2), axis=1)
    vertices = np.linalg.solve(a[ok], offsets[triples[ok]][..., None])[..., 0]
    vertices = vertices[np.all(vertices @ normals.T <= offsets + 1e-9 * max(scale, far * 1e-6), axis=1)]
    if len(vertices) == 0:
        return _join([])
    return _box(vertices.min(axis=0), vertices.max(axis=0))


def _quadric_box(q, g, c, box):
    """Box of ``{p·Qp + g·p + c < 0} ∩ box`` along the axes where it is an ellipsoid (see the module docstring)."""
    out = _EVERYWHERE.copy()
    bounded = np.all(np.isfinite(box), axis=0)
    for size in (3, 2, 1):
        for axes in itertools.combinations(range(3), size):
            inner = list(axes)
            outer = [a for a in range(3) if a not in axes]
            if np.all(np.isfinite(out[:, inner])) or np.all(bounded[inner]):
                continue  # these axes are bounded already
            a = q[np.ix_(inner, inner)]
            if not _positive_definite(a):
                continue
            found = _ellipsoid_section(q, g, c, inner, outer, box, bounded)
            if found is None:
                continue
            if found is False:
                return _join([])  # empty within the slab
            lo, hi = found
            out[0, inner] = np.maximum(out[0, inner], lo)
            out[1, inner] = np.minimum(out[1, inner], hi)
    return out


def _ellipsoid_section(q, g, c, inner, outer, box, bounded):
    """Extremes of the ``inner`` coordinates over the ellipsoids cut at every ``outer`` point of ``box``.

    Returns ``(lo, hi)``, False when the quadric's solid misses the slab, or None when an ``outer`` axis is
    unbounded and the section depends on it.
    """
    a_inv = _small_inverse(q[np.ix_(inner, inner)])
    q_io = q[np.ix_(inner, outer)]
    g_i, g_o = g[inner], g[outer]
    # centre(p_o) = c0 + C p_o;  depth(p_o) = p_o·M p_o + m·p_o + k  (the section is (x - centre)·A(x - centre) < depth)
    c0 = -0.5 * a_inv @ g_i
    cm = -a_inv @ q_io
    mm = q_io.T @ a_inv @ q_io - q[np.ix_(outer, outer)]
    mv = q_io.T @ a_inv @ g_i - g_o
    k = 0.25 * g_i @ a_inv @ g_i - c
    free = [j for j, axis in enumerate(outer) if not bounded[axis]]
    tol = 1e-12 * max(1.0, float(np.abs(mm).max(initial=0)), float(np.abs(cm).max(initial=0)))
    if free and (np.abs(mm[free]).max() > tol or np.abs(mv[free]).max() > tol or np.abs(cm[:, free]).max() > tol):
        return None
    fixed = [j for j in range(len(outer)) if j not in free]
    lo_o, hi_o = box[0, outer][fixed], box[1, outer][fixed]
    mm, mv, cm = mm[np.ix_(fixed, fixed)], mv[fixed], cm[:, fixed]
    depth = _max_quadratic(mm, mv, k, lo_o, hi_o)
    if depth <= 0:
        return False
    corners = np.array(list(itertools.product(*zip(lo_o, hi_o, strict=True))), dtype=np.float64)
    corners = corners.reshape(len(corners), len(fixed))
    centres = c0 + corners @ cm.T
    half = np.sqrt(depth * np.diag(a_inv))
    return centres.min(axis=0) - half, centres.max(axis=0) + half


def _max_quadratic(m, v, k, lo, hi):
    """Maximum of ``p·Mp + v·p + k`` over the box ``[lo, hi]`` (few dimensions): its stationary points on every face."""
    d = len(lo)
    best = -np.inf
    for size in range(d + 1):
        for free in itertools.combinations(range(d), size):
            free = list(free)
            fixed = [j for j in range(d) if j not in free]
            for values in itertools.product(*[(lo[j], hi[j]) for j in fixed]):
                p = np.zeros(d)
                p[fixed] = values
                if free:
                    a = 2 * m[np.ix_(free, free)]
                    rhs = -(v[free] + 2 * m[np.ix_(free, fixed)] @ p[fixed])
                    if abs(_small_det(a)) <= 1e-14 * max(1.0, float(np.abs(a).max())) ** len(free):
                        continue
                    p[free] = _small_inverse(a) @ rhs
                    if np.any(p[free] < lo[free]) or np.any(p[free] > hi[free]):
                        continue
                best = max(best, float(p @ m @ p + v @ p + k))
    return best


def _small_det(a):
    """Return the determinant of a 1x1, 2x2 or 3x3 matrix in closed form (a LAPACK call costs more here)."""
    n = len(a)
    if n == 1:
        return float(a[0, 0])
    if n == 2:
        return float(a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0])
    return float(np.dot(a[0], np.cross(a[1], a[2])))


def _small_inverse(a):
    """Return the inverse of a nonsingular 1x1, 2x2 or 3x3 matrix by cofactors."""
    n = len(a)
    if n == 1:
        return np.array([[1.0 / a[0, 0]]])
    if n == 2:
        return np.array([[a[1, 1], -a[0, 1]], [-a[1, 0], a[0, 0]]]) / _small_det(a)
    return np.array([np.cross(a[1], a[2]), np.cross(a[2], a[0]), np.cross(a[0], a[1])]).T / _small_det(a)


def _positive_definite(a):
    """Tell whether a symmetric 1x1..3x3 matrix is positive definite, beyond rounding.

    Its smallest eigenvalue must exceed 1e-10 of its largest: a rank-deficient block (a cylinder's, turned
    off the axes) has rounding-level eigenvalues that a determinant test would take for positive.
    """
    n = len(a)
    if n == 1:
        return a[0, 0] > 0
    if n == 2:
        big = 0.5 * (a[0, 0] + a[1, 1]) + np.hypot(0.5 * (a[0, 0] - a[1, 1]), a[0, 1])
        return big > 0 and _small_det(a) / big > 1e-10 * big
    values = np.linalg.eigvalsh(a)
    return values[-1] > 0 and values[0] > 1e-10 * values[-1]


@dataclass(frozen=True)
class SceneBox:
    """The box infinite objects of a scene are meshed in (world POV axes), and how it was found.

    Attributes
    ----------
    lo, hi : tuple of 3 floats
    margin : float
        Added on every side of the box of the finite parts (``MARGIN`` of its largest side).
    source : str
        What the box was grown from: ``"the scene's finite objects"`` or ``"the camera position"``.
    reached : tuple of str
        Labels of the planes the box was stretched to reach.
    """

    lo: tuple
    hi: tuple
    margin: float
    source: str
    reached: tuple = ()

    def describe(self):
        """Return the rule in words, for a warning."""
        lo = ", ".join(f"{v:.4g}" for v in self.lo)
        hi = ", ".join(f"{v:.4g}" for v in self.hi)
        text = (
            f"<{lo}> to <{hi}>: the box of {self.source} grown by {self.margin:.4g} ({MARGIN:.0%} of its largest side)"
        )
        if self.reached:
            text += f" on every side and stretched to reach the plane of {', '.join(self.reached)}"
        return text


def scene_box(objects, *, camera=None, labels=None, memo=None):
    """Return the :class:`SceneBox` for the infinite objects among ``objects`` (top-level shapes, world axes).

    Parameters
    ----------
    objects : sequence of Shape
    camera : array_like of 3 floats, optional
        The camera position; used only when nothing in the scene is finite (POV-Ray's default camera,
        the origin, when None).
    labels : sequence of str, optional
        Names of ``objects`` for :attr:`SceneBox.reached`.
    memo : dict, optional
        :func:`extent`'s memo, to share with the caller.

    Notes
    -----
    The finite parts are the largest finite subtrees (unions are split into their members, a difference
    is its first member). When there are none, the points are the camera and its feet on every plane of
    the scene. The box is grown by ``MARGIN`` of its largest side (1 for a single point), then stretched
    along the dominant axis of every plane of an infinite object that it does not meet, to one margin
    beyond the plane.
    """
    if labels is None:
        labels = [o.name or getattr(o, "op", None) or getattr(o, "kind", "object") for o in objects]
    memo = {} if memo is None else memo
    parts = [b for o in objects for b in _finite_parts(o, memo)]
    infinite = [(o, label) for o, label in zip(objects, labels, strict=True) if not is_finite(extent(o, memo=memo))]
    planes = [(leaf, label) for o, label in infinite for leaf in _planes(o)]
    if parts:
        box, source = _join(parts), "the scene's finite objects"
    else:
        eye = np.zeros(3) if camera is None else np.asarray(camera, dtype=np.float64).reshape(3)
        feet = [
            eye - (n @ eye - d) / (n @ n) * n for n, d in (_half_space(leaf, complement=False) for leaf, _ in planes)
        ]
        box, source = _join([_box(p, p) for p in [eye, *feet]]), "the camera position"
    side = float(np.max(box[1] - box[0]))
    margin = MARGIN * side if side > 0 else 1.0
    box = _box(box[0] - margin, box[1] + margin)
    reached = []
    for leaf, label in planes:
        n, d = _half_space(leaf, complement=False)
        corners = np.array(list(itertools.product(*zip(box[0], box[1], strict=True))))
        side_of = corners @ n - d
        if side_of.min() < 0 < side_of.max():
            continue
        axis = int(np.argmax(np.abs(n)))
        centre = box.mean(axis=0)
        at = centre[axis] + (d - n @ centre) / n[axis]  # where the axis through the centre meets the plane
        box[0, axis] = min(box[0, axis], at - margin)
        box[1, axis] = max(box[1, axis], at + margin)
        if label not in reached:
            reached.append(label)
    return SceneBox(tuple(box[0].tolist()), tuple(box[1].tolist()), margin, source, tuple(reached))


def _finite_parts(shape, memo):
    """Boxes of the largest finite subtrees of ``shape`` (see :func:`scene_box`)."""
    box = extent(shape, memo=memo)
    if is_finite(box):
        return [box] if np.all(box[1] >= box[0]) else []
    if isinstance(shape, CSG) and not shape.inverse and shape.op != "intersection":
        members = shape.children if shape.op in ("union", "merge") else shape.children[:1]
        return [b for c in members for b in _finite_parts(c, memo)]
    return []


def _planes(shape):
    """Return the plane leaves of ``shape`` (clipping shapes excluded)."""
    return [leaf for leaf in shape.leaves() if leaf.polynomial.degree == 1]
