"""Plan an import: the polyprim objects a parsed POV-Ray scene becomes, decided before anything is created.

An import has two stages. This module is the first: it reads the file (:func:`plan_file`) and turns
the parsed scene into a :class:`Plan`, a flat list of records, children before parents:
:class:`LeafItem` for every primitive (kind, exact coefficients, a finite box, its transform, name,
settings, pigment) and :class:`CsgItem` for every CSG node (operation, children, name). The second
stage, in the Blender layer (``operators/io_import.py``), creates one object per item in a single
place that can roll back. Everything here is in POV axes; the Blender layer converts.

Bounds. A Blender polyprim always has a finite box. It comes from, in this order: a ``box``
``intersection``-ed with the primitive (how the exporter writes the box), its ``clipped_by`` and
``bounded_by`` shapes (taken to the primitive's own axes), its known local box (spheres, tori,
padded by 2 %), or the finite bounds of the enclosing CSG; failing all, a default cube with a warning.
A ``clipped_by`` that is not a box is replaced by its bounding box (with a warning): Blender meshes
are closed, cut by the box.

Names. An object is named after its ``#declare`` name where the file gives one: the shape's own name
(``object { Name }`` keeps it), a declaration whose SDL text is the same, or, for a primitive moved or
scaled, a declaration of the same primitive (from an include only when it is not a generic sphere, box
or torus, so a sphere is not called after ``shapes.inc``'s ``Ellipsoid``).
"""

import os
from dataclasses import dataclass

import numpy as np

from . import transforms
from .errors import PolyprimsError
from .pov.parser import load
from .pov.writer import dumps
from .shapes import CSG, Poly

__all__ = ["CsgItem", "LeafItem", "Plan", "leaf_box", "plan_file", "planes_box"]

#: Half size of the cube a primitive with no finite bounds is meshed in.
DEFAULT_HALF_SIZE = 2.0


@dataclass(frozen=True, eq=False)
class LeafItem:
    """One primitive object to create.

    Attributes
    ----------
    name : str
    kind : str
        'plane', 'quadric', 'cubic', 'quartic' or 'poly'.
    order : int
        1 for a plane, 2 for a quadric, 3 and 4 for cubic and quartic, 2..35 for a poly.
    coefficients : list of float
        The exact POV ``poly`` vector of ``order`` (for a plane ``[nx, ny, nz, -d]`` with a unit normal).
    bounds : ((x0, y0, z0), (x1, y1, z1))
        The finite box, in the primitive's own POV axes.
    transform : ndarray, shape (4, 4)
        POV object-to-world matrix.
    inverse, sturm : bool
    pigment : tuple of 5 floats or None
        ``(r, g, b, filter, transmit)``.
    """

    name: str
    kind: str
    order: int
    coefficients: list
    bounds: tuple
    transform: np.ndarray
    inverse: bool
    sturm: bool
    pigment: tuple | None


@dataclass(frozen=True, eq=False)
class CsgItem:
    """One CSG node to create: ``op`` ('union', 'intersection', 'difference', 'merge') of ``children``.

    ``children`` are indices into :attr:`Plan.items`, all smaller than this item's own index.
    """

    name: str
    op: str
    children: tuple
    pigment: tuple | None


def planes_box(shape):
    """Return ``(lo, hi)`` when ``shape`` is an intersection of axis-aligned planes bounding a box, else None.

    ``shape`` is in the frame the box should be read in (its leaves' transforms are applied here).

    Examples
    --------
    >>> from polyprims import loads
    >>> lo, hi = planes_box(loads("box { <0, 1, 2>, <3, 4, 5> }").objects[0])
    >>> lo.tolist(), hi.tolist()
    ([0.0, 1.0, 2.0], [3.0, 4.0, 5.0])
    >>> print(planes_box(loads("box { <0, 1, 2>, <3, 4, 5> rotate 30 * y }").objects[0]))
    None
    """
    if not (isinstance(shape, CSG) and shape.op == "intersection" and not shape.inverse and shape.children):
        return None
    lo, hi = np.full(3, -np.inf), np.full(3, np.inf)
    for c in shape.children:
        if not isinstance(c, Poly) or c.inverse or c.clipped_by or c.polynomial.degree != 1:
            return None
        w = c.world_polynomial().padded(1).coeffs
        n = np.array([w[1, 0, 0], w[0, 1, 0], w[0, 0, 1]])
        axis = int(np.argmax(np.abs(n)))
        if np.sum(np.abs(n)) - abs(n[axis]) > 1e-12 * abs(n[axis]):
            return None
        bound = -w[0, 0, 0] / n[axis]
        if n[axis] > 0:
            hi[axis] = min(hi[axis], bound)
        else:
            lo[axis] = max(lo[axis], bound)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        return None
    return lo, hi


def _intersect(a, b):
    if a is None:
        return b
    if b is None:
        return a
    return np.maximum(a[0], b[0]), np.minimum(a[1], b[1])


def leaf_box(leaf, *, extra=(), warnings, label):
    """Return the bounds of a leaf in its own POV object axes, or None (see the module docstring for the order).

    Parameters
    ----------
    leaf : Poly
    extra : sequence of Shape
        Boxes the leaf is intersected with (world axes), read first.
    warnings : list of str
        Receives a warning for a ``clipped_by`` that is not a box.
    label : str
        Names the leaf in warnings.
    """
    inv = np.linalg.inv(leaf.transform)
    box = None
    for c in list(extra) + list(leaf.clipped_by) + ([leaf.bounded_by] if leaf.bounded_by is not None else []):
        local = c.transformed(inv)
        b = planes_box(local)
        if b is None:
            fb = local.finite_bounds()
            if fb is not None:
                b = (np.asarray(fb[0], float), np.asarray(fb[1], float))
                if c in leaf.clipped_by:
                    warnings.append(f"{label}: clipped_by is not a box; its bounding box becomes the bounds")
        box = _intersect(box, b)
    if box is None and leaf.local_bounds is not None and not leaf.inverse:
        lo, hi = (np.asarray(v, float) for v in leaf.local_bounds)
        pad = 0.02 * (hi - lo)
        box = lo - pad, hi + pad
    return box


def _is_box(shape):
    """Tell whether ``shape`` is an intersection of planes (as ``box { }`` is read), however placed."""
    return (
        isinstance(shape, CSG)
        and shape.op == "intersection"
        and not shape.inverse
        and not shape.clipped_by
        and bool(shape.children)
        and all(
            isinstance(p, Poly) and p.polynomial.degree == 1 and not p.inverse and not p.clipped_by
            for p in shape.children
        )
    )


def boxed_leaf(shape):
    """Return ``(leaf, box)`` when ``shape`` is ``intersection { primitive, box or planes }``, else None.

    That is one primitive and planes closing a box in the primitive's axes (a bare box counts, with its
    first plane as the primitive). Such a solid is exactly one polyprim leaf with bounds.
    """
    if shape.op != "intersection" or shape.inverse or not shape.children:
        return None
    bare = [c for c in shape.children if isinstance(c, Poly)]
    boxes = [c for c in shape.children if _is_box(c)]
    if len(bare) + len(boxes) != len(shape.children):
        return None
    candidates = sorted(bare, key=lambda c: c.polynomial.degree == 1)  # a non-plane primitive first
    if not bare and len(boxes) == 1:
        candidates = [boxes[0].children[0]]  # a bare box: its first plane, cut by the box itself
    for leaf in candidates:
        planes = [p for b in boxes for p in b.children] + [p for p in bare if p is not leaf]
        if not planes or any(p.polynomial.degree != 1 or p.inverse or p.clipped_by for p in planes):
            continue
        box = CSG("intersection", [p.copy() for p in planes])
        if planes_box(box.transformed(np.linalg.inv(leaf.transform))) is None:
            continue
        leaf = leaf.copy()
        leaf.clipped_by = leaf.clipped_by + shape.clipped_by
        leaf.pigment = leaf.pigment or shape.pigment
        if not bare:
            leaf.source = "box"
        return leaf, box
    return None


def stored_vector(leaf):
    """Return ``(kind, order, coefficients)`` of a leaf as a polyprim object stores them (see :class:`LeafItem`)."""
    kind = "poly" if leaf.kind == "polynomial" else leaf.kind  # the sparse form is stored as a poly
    poly = leaf.polynomial
    if kind == "plane":
        normal, d = poly.to_plane()
        return kind, 1, [*normal, -d]
    if kind == "quadric" or (kind == "poly" and poly.order < 2):
        return kind, 2, poly.padded(2).to_pov_vector()
    return kind, poly.order, poly.to_pov_vector()


class Plan:
    """What an import will create, computed before any Blender data is touched.

    Parameters
    ----------
    scene : polyprims.Scene
        The parsed file.
    local_names : iterable of str
        The declared names that the file itself declares (not its includes).

    Attributes
    ----------
    items : list of LeafItem or CsgItem
        Children before parents.
    top : list of int
        Indices into ``items`` of the scene's top-level objects, in file order.
    warnings : list of str
        The parser's warnings, then the plan's (bounds made up, modifiers dropped).
    """

    def __init__(self, scene, *, local_names=()):
        self.warnings = list(scene.warnings)
        self.items = []
        self.local_names = set(local_names)
        self._declared = self._signatures(scene.declared)
        self.top = [self.add(shape, outer_box=None, path=[]) for shape in scene.objects]

    @staticmethod
    def _signatures(declared):
        exact, loose = {}, {}
        for name, shape in declared.items():
            try:
                exact.setdefault(dumps(shape), name)
            except PolyprimsError:
                pass
            loose.setdefault(Plan._loose(shape), name)
        return exact, loose

    @staticmethod
    def _loose(shape):
        leaves = [shape] if isinstance(shape, Poly) else shape.leaves()
        return tuple((leaf.kind, leaf.polynomial.key(), leaf.inverse) for leaf in leaves)

    def name_of(self, shape, fallback):
        """Return the object name for ``shape``: its own, a matching ``#declare`` name, or ``fallback``."""
        if shape.name:
            return shape.name
        exact, loose = self._declared
        try:
            text = dumps(shape)
        except PolyprimsError:
            text = None
        if text in exact:
            return exact[text]
        # The same primitive moved or scaled: named after a declaration of this file, or of an include
        # when it is no generic primitive (so a sphere is not called after shapes.inc's Ellipsoid).
        name = loose.get(self._loose(shape))
        generic = getattr(shape, "source", None) is not None
        if name is not None and (name in self.local_names or not generic):
            return name
        return fallback

    def add(self, shape, *, outer_box, path):
        """Plan ``shape`` (world axes) and what it holds; return the index of its item."""
        label = "/".join(path + [shape.name or type(shape).__name__.lower()])
        fb = shape.finite_bounds()
        own = None if fb is None else (np.asarray(fb[0], float), np.asarray(fb[1], float))
        outer = _intersect(outer_box, own) if own is not None else outer_box
        if isinstance(shape, Poly):
            return self.add_leaf(shape, extra=(), outer_box=outer, label=label)
        leafy = boxed_leaf(shape)
        if leafy is not None:
            leaf, box = leafy
            return self.add_leaf(leaf, extra=(box,), outer_box=outer, label=label, naming=shape)
        if shape.clipped_by:
            self.warnings.append(f"{label}: clipped_by on a CSG is ignored (its operands keep their bounds)")
        if shape.inverse:
            self.warnings.append(f"{label}: inverse on a CSG is not supported; imported without it")
        children = tuple(self.add(c, outer_box=outer, path=path + [shape.op]) for c in shape.children)
        self.items.append(CsgItem(self.name_of(shape, shape.op.title()), shape.op, children, shape.pigment))
        return len(self.items) - 1

    def add_leaf(self, leaf, *, extra, outer_box, label, naming=None):
        """Plan one leaf object (bounds, kind, exact coefficients, transform); return its index."""
        box = leaf_box(leaf, extra=extra, warnings=self.warnings, label=label)
        if box is None and outer_box is not None:
            box = transforms.transform_bounds(outer_box, np.linalg.inv(leaf.transform))
        if box is None:
            h = DEFAULT_HALF_SIZE
            box = (np.full(3, -h), np.full(3, h))
            self.warnings.append(
                f"{label}: no finite bounds in the file; meshed in a cube of half size {h:g} "
                f"(edit Bounds in the object's POV Polynomial panel)"
            )
        kind, order, coefficients = stored_vector(leaf)
        self.items.append(
            LeafItem(
                name=self.name_of(naming or leaf, (leaf.source or leaf.kind).title()),
                kind=kind,
                order=order,
                coefficients=coefficients,
                bounds=(tuple(float(v) for v in box[0]), tuple(float(v) for v in box[1])),
                transform=leaf.transform.copy(),
                inverse=leaf.inverse,
                sturm=leaf.sturm,
                pigment=leaf.pigment,
            )
        )
        return len(self.items) - 1


def plan_file(path, *, include_path=()):
    """Read a POV-Ray file and plan its import (the first stage of an import; nothing is created).

    Parameters
    ----------
    path : str or os.PathLike
    include_path : sequence of str
        Searched for ``#include`` files after the file's own folder (POV-Ray's standard include
        folders, :data:`polyprims.pov.directives.DEFAULT_INCLUDE_DIRS`, come last).

    Returns
    -------
    Plan

    Raises
    ------
    PolyprimsError
        For a syntax error (``file:line:col``) or an unreadable file.
    """
    here = os.path.abspath(path)
    scene = load(path, include_path=[os.path.dirname(here), *include_path])
    local_names = [name for name, where in scene.declared_in.items() if os.path.abspath(where) == here]
    return Plan(scene, local_names=local_names)
