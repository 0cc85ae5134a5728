"""The scene tree: polynomial primitives (:class:`Poly`) and CSG (:class:`CSG`) with POV-Ray semantics.

Every shape carries what POV-Ray's object modifiers give it: a transform (a 4×4 object-to-world
matrix, column vectors), ``inverse``, ``sturm``, ``clipped_by`` (a list of world-space shapes),
``bounded_by``, a pigment colour and the ``#declare`` name it came from. Inside is ``f < 0``:

- a :class:`Poly` is inside where its object-space polynomial, at the point mapped back to object
  space, is negative; ``inverse`` flips that;
- ``union``/``merge`` is inside any child, ``intersection`` inside all, ``difference`` inside the
  first and outside all others;
- ``clipped_by`` removes every point outside any clipping shape (as POV-Ray's ``Inside_Object``);
- ``bounded_by`` changes no geometry; it only supplies finite bounds.

Transforming a CSG transforms its children (as POV-Ray does), so CSG nodes keep the identity and the
leaves hold the complete object-to-world matrices.
"""

import copy as _copy

import numpy as np

from . import transforms
from .boundedness import solid_box
from .errors import PolyprimsError
from .polynomial import Polynomial, term_count

POLY_KINDS = ("poly", "cubic", "quartic", "quadric", "plane", "polynomial")
CSG_OPS = ("union", "intersection", "difference", "merge")
_KIND_ORDER = {"cubic": 3, "quartic": 4, "quadric": 2, "plane": 1}


def _intersect_boxes(boxes):
    boxes = [b for b in boxes if b is not None]
    if not boxes:
        return None
    lo = np.max([b[0] for b in boxes], axis=0)
    hi = np.min([b[1] for b in boxes], axis=0)
    return lo, np.maximum(hi, lo)


def _as_box(bounds):
    lo, hi = (np.asarray(b, dtype=np.float64).reshape(3) for b in bounds)
    return lo, hi


class Shape:
    """Base of the scene tree. Use :class:`Poly` and :class:`CSG`.

    Parameters (keyword-only)
    -------------------------
    transform : array_like (4, 4), optional
        Object-to-world matrix; identity by default.
    inverse, sturm : bool
    clipped_by : list of Shape, optional
    bounded_by : Shape, optional
    pigment : tuple of 5 floats (r, g, b, filter, transmit), optional
    name : str, optional
    local_bounds : ((x0, y0, z0), (x1, y1, z1)), optional
        A known finite box around the solid in object space (set for spheres, tori, boxes...).
    """

    def __init__(
        self,
        *,
        transform=None,
        inverse=False,
        sturm=False,
        clipped_by=None,
        bounded_by=None,
        pigment=None,
        name=None,
        local_bounds=None,
    ):
        self.transform = np.eye(4) if transform is None else np.array(transform, dtype=np.float64).reshape(4, 4)
        self.inverse = bool(inverse)
        self.sturm = bool(sturm)
        self.clipped_by = list(clipped_by or [])
        self.bounded_by = bounded_by
        self.pigment = None if pigment is None else tuple(float(v) for v in pigment)
        self.name = name
        self.local_bounds = None if local_bounds is None else _as_box(local_bounds)

    # ---------------------------------------------------------------- semantics
    def _inside_raw(self, points):
        raise NotImplementedError

    def inside(self, points):
        """POV-Ray's ``inside()`` for many points.

        Parameters
        ----------
        points : array_like, shape (N, 3)
            World (POV) coordinates.

        Returns
        -------
        ndarray of bool, shape (N,)
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise PolyprimsError(f"points must have shape (N, 3), got {pts.shape}")
        result = self._inside_raw(pts) ^ self.inverse
        for clip in self.clipped_by:
            result &= clip.inside(pts)
        return result

    # ---------------------------------------------------------------- transforms
    def copy(self):
        """Return a deep copy of the tree (polynomials are immutable and shared)."""
        return _copy.deepcopy(self)

    def __deepcopy__(self, memo):
        """Return a deep copy that shares the (immutable) polynomials."""
        new = _copy.copy(self)
        new.transform = self.transform.copy()
        new.clipped_by = [c.copy() for c in self.clipped_by]
        new.bounded_by = None if self.bounded_by is None else self.bounded_by.copy()
        if isinstance(self, CSG):
            new.children = [c.copy() for c in self.children]
        return new

    def _apply(self, m):
        self.transform = m @ self.transform
        for c in self.clipped_by:
            c._apply(m)
        if self.bounded_by is not None:
            self.bounded_by._apply(m)

    def transformed(self, matrix):
        """Return a copy with ``matrix`` (4×4) applied after the shape's own transform, clipping and bounds included."""
        m = np.asarray(matrix, dtype=np.float64).reshape(4, 4)
        new = self.copy()
        new._apply(m)
        return new

    def translated(self, v):
        """Return a copy after ``translate v``."""
        return self.transformed(transforms.translation(v))

    def scaled(self, v):
        """Return a copy after ``scale v``."""
        return self.transformed(transforms.scaling(v))

    def rotated(self, degrees):
        """Return a copy after ``rotate <a, b, c>`` (degrees, x then y then z)."""
        return self.transformed(transforms.rotation(degrees))

    def inverted(self):
        """Return a copy with ``inverse`` toggled."""
        new = self.copy()
        new.inverse = not new.inverse
        return new

    # ---------------------------------------------------------------- bounds and traversal
    def _own_bounds(self):
        return None

    def finite_bounds(self):
        """World box ``(lo, hi)`` known to hold the shape, or None when the shape is infinite.

        Comes from ``local_bounds`` (spheres, tori, boxes), bounded quadrics (ellipsoids), polynomials whose
        leading part grows in every direction (:func:`polyprims.boundedness.solid_box`), finite CSG,
        ``clipped_by`` and ``bounded_by``. An inverted shape is infinite unless clipped or bounded.
        """
        own = None if self.inverse else self._own_bounds()
        extra = [c.finite_bounds() for c in self.clipped_by]
        if self.bounded_by is not None:
            extra.append(self.bounded_by.finite_bounds())
        return _intersect_boxes([own] + extra)

    def leaves(self):
        """Return the :class:`Poly` leaves under this shape, in order (clipping shapes not included)."""
        return []


class Poly(Shape):
    """A polynomial primitive: ``poly``, ``cubic``, ``quartic``, ``quadric``, ``plane`` or ``polynomial``.

    Parameters
    ----------
    polynomial : Polynomial
        The object-space polynomial; inside where it is negative.
    kind : str
        The POV form it is written back as (one of ``POLY_KINDS``).
    source : str, optional, keyword-only
        The POV primitive it was made from (``'sphere'``, ``'torus'``, ...), if any.
    **modifiers
        See :class:`Shape`.

    Examples
    --------
    >>> s = Poly.from_pov("quadric", [1, 1, 1, 0, 0, 0, -6, -6, -6, 18])
    >>> s.inside([[3, 3, 3], [0, 0, 0]]).tolist()
    [True, False]
    """

    def __init__(self, polynomial, kind="poly", *, source=None, **modifiers):
        super().__init__(**modifiers)
        if kind not in POLY_KINDS:
            raise PolyprimsError(f"kind must be one of {', '.join(POLY_KINDS)}, got {kind!r}")
        if not isinstance(polynomial, Polynomial):
            raise PolyprimsError("polynomial must be a polyprims.Polynomial")
        self.polynomial = polynomial
        self.kind = kind
        self.source = source

    @property
    def order(self):
        """Declared order of the polynomial."""
        return self.polynomial.order

    @classmethod
    def from_terms(cls, terms, order=None, **modifiers):
        """Return a ``polynomial { n, xyz(i,j,k): c, ... }`` primitive from ``{(i, j, k): c}``."""
        return cls(Polynomial.from_terms(terms, order), "polynomial", **modifiers)

    @classmethod
    def from_pov(cls, kind, values, order=None, **modifiers):
        """Return a primitive from its POV parameters, flattened.

        Parameters
        ----------
        kind : {'poly', 'cubic', 'quartic', 'quadric', 'plane'}
        values : sequence of float
            ``poly``: the full vector (needs ``order``); ``cubic``: 20; ``quartic``: 35;
            ``quadric``: A..J (10); ``plane``: (nx, ny, nz, d).
        order : int, optional
            Required for ``poly``; checked against the kind otherwise.
        """
        vals = np.asarray(values, dtype=np.float64).ravel()
        if kind == "quadric":
            if vals.size != 10:
                raise PolyprimsError(f"quadric needs 10 values (A..J), got {vals.size}")
            poly = Polynomial.from_quadric(vals[0:3], vals[3:6], vals[6:9], vals[9])
        elif kind == "plane":
            if vals.size != 4:
                raise PolyprimsError(f"plane needs a normal and a distance (4 values), got {vals.size}")
            poly = Polynomial.from_plane(vals[:3], vals[3])
        elif kind in ("poly", "cubic", "quartic"):
            if kind == "poly":
                if order is None:
                    raise PolyprimsError("poly needs its order (2 to 35)")
            elif order is not None and order != _KIND_ORDER[kind]:
                raise PolyprimsError(f"{kind} has order {_KIND_ORDER[kind]}, got order={order}")
            n = _KIND_ORDER.get(kind, order)
            if vals.size != term_count(n):
                raise PolyprimsError(f"{kind} of order {n} needs {term_count(n)} coefficients, got {vals.size}")
            poly = Polynomial.from_pov_vector(vals, n)
        else:
            raise PolyprimsError(f"kind must be poly, cubic, quartic, quadric or plane, got {kind!r}")
        return cls(poly, kind, **modifiers)

    def pov_values(self):
        """Return the POV parameters back, bit-identical to what :meth:`from_pov` was given (planes normalised)."""
        p = self.polynomial
        if self.kind == "quadric":
            abc, def_, ghi, j = p.to_quadric()
            return [float(v) for v in (*abc, *def_, *ghi, j)]
        if self.kind == "plane":
            normal, d = p.to_plane()
            return [float(v) for v in (*normal, d)]
        return p.to_pov_vector()

    # ---------------------------------------------------------------- evaluation
    @property
    def world_to_object(self):
        """The (3, 4) affine ``[A | b]`` mapping world points to object space."""
        key = self.transform.tobytes()
        cached = self.__dict__.get("_inverse_cache")
        if cached is None or cached[0] != key:
            cached = (key, np.linalg.inv(self.transform)[:3])
            self._inverse_cache = cached
        return cached[1]

    def world_polynomial(self):
        """Return the world-space polynomial ``±f ∘ M⁻¹`` (negated when ``inverse``): inside where negative."""
        w = self.polynomial.transformed(self.transform)
        return -w if self.inverse else w

    def to_object(self, points):
        """World points (N, 3) mapped to object space."""
        aff = self.world_to_object
        return np.asarray(points, dtype=np.float64) @ aff[:, :3].T + aff[:, 3]

    def world_value_gradient(self, points, *, value=True):
        """Return the value ``f(M⁻¹ p)`` (N,) and its world gradient (3, N) at world points (N, 3).

        The value is None unless ``value``; the sign of ``f`` is as written (``inverse`` is ignored).

        Column layout throughout: NumPy's broadcasts and small matrix products are several times faster on
        (3, N) than on (N, 3).
        """
        affine = self.world_to_object
        coords = affine[:, :3] @ np.asarray(points, dtype=np.float64).T
        coords += affine[:, 3:]
        out = self.polynomial.at_coordinates(coords, [0, 1, 2, 3] if value else [1, 2, 3])
        return (out[0] if value else None), affine[:, :3].T @ out[-3:]

    def evaluate(self, points):
        """Signed world value at points (N, 3): ``f(M⁻¹ p)``, negated when ``inverse``."""
        v = self.polynomial.evaluate(self.to_object(points))
        return -v if self.inverse else v

    def _inside_raw(self, points):
        return self.polynomial.evaluate(self.to_object(points)) < 0

    def _own_bounds(self):
        local = self.local_bounds
        if local is None:
            local = self._ellipsoid_bounds() if self.polynomial.degree == 2 else solid_box(self.polynomial)
        return None if local is None else transforms.transform_bounds(local, self.transform)

    def _ellipsoid_bounds(self):
        """Object-space box of a bounded quadric (an ellipsoid), else None."""
        p = self.polynomial
        if p.degree != 2:
            return None
        c = p.padded(max(p.order, 2)).coeffs
        q = np.array(
            [
                [c[2, 0, 0], c[1, 1, 0] / 2, c[1, 0, 1] / 2],
                [c[1, 1, 0] / 2, c[0, 2, 0], c[0, 1, 1] / 2],
                [c[1, 0, 1] / 2, c[0, 1, 1] / 2, c[0, 0, 2]],
            ]
        )
        g = np.array([c[1, 0, 0], c[0, 1, 0], c[0, 0, 1]])
        if np.linalg.eigvalsh(q).min() <= 0:
            return None
        centre = -0.5 * np.linalg.solve(q, g)
        depth = -(p.evaluate(centre[None])[0])
        if depth <= 0:
            return centre, centre
        half = np.sqrt(depth * np.diag(np.linalg.inv(q)))
        return centre - half, centre + half

    def leaves(self):
        """Return the :class:`Poly` leaves under this shape, in order (clipping shapes not included)."""
        return [self]

    def __repr__(self):
        """Return a short description."""
        return f"Poly({self.kind}, {self.polynomial.equation()!r}{', inverse' if self.inverse else ''})"


class CSG(Shape):
    """A CSG node: ``union``, ``intersection``, ``difference`` (first minus the others) or ``merge``.

    Its own transform stays the identity: transforming a CSG transforms its children.
    """

    def __init__(self, op, children, **modifiers):
        transform = modifiers.pop("transform", None)
        super().__init__(**modifiers)
        if op not in CSG_OPS:
            raise PolyprimsError(f"CSG operation must be one of {', '.join(CSG_OPS)}, got {op!r}")
        self.op = op
        self.children = list(children)
        if not all(isinstance(c, Shape) for c in self.children):
            raise PolyprimsError("CSG children must be shapes")
        if transform is not None:
            self._apply(np.asarray(transform, dtype=np.float64).reshape(4, 4))

    def _apply(self, m):
        for c in self.children:
            c._apply(m)
        for c in self.clipped_by:
            c._apply(m)
        if self.bounded_by is not None:
            self.bounded_by._apply(m)
        if self.local_bounds is not None:
            self.local_bounds = transforms.transform_bounds(self.local_bounds, m)

    def _inside_raw(self, points):
        if not self.children:
            return np.zeros(len(points), dtype=bool)
        parts = [c.inside(points) for c in self.children]
        if self.op in ("union", "merge"):
            return np.logical_or.reduce(parts)
        if self.op == "intersection":
            return np.logical_and.reduce(parts)
        return parts[0] & ~np.logical_or.reduce(parts[1:]) if len(parts) > 1 else parts[0]

    def _own_bounds(self):
        if self.local_bounds is not None:
            return self.local_bounds
        child = [c.finite_bounds() for c in self.children]
        if not child:
            return None
        if self.op in ("union", "merge"):
            if any(b is None for b in child):
                return None
            return np.min([b[0] for b in child], axis=0), np.max([b[1] for b in child], axis=0)
        if self.op == "intersection":
            return _intersect_boxes(child)
        return child[0]

    def leaves(self):
        """Return the :class:`Poly` leaves under this shape, in order (clipping shapes not included)."""
        return [leaf for c in self.children for leaf in c.leaves()]

    def __repr__(self):
        """Return a short description."""
        return f"CSG({self.op}, {self.children!r}{', inverse' if self.inverse else ''})"
