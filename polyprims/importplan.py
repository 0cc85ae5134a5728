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
padded by 2 %), or the box of the enclosing CSG (:func:`polyprims.extents.extent`, side by side, padded
by 2 %: a slab of planes around a hyperboloid is finite). What is still infinite (a ground plane, a
table leg going down for ever) is meshed in the scene's box (:func:`polyprims.extents.scene_box`: the
box of the finite objects with a margin, reaching the planes), with a warning that states the box.
A ``clipped_by`` that is not a box is replaced by its bounding box (with a warning): Blender meshes
are closed, cut by the box.

Skipped objects. The parser skips what is not a polynomial object (triangles, meshes, blobs...). A CSG
node whose operands were all skipped stands for objects we cannot read, like a skipped object, and is
dropped with a warning; its parent then follows POV-Ray for the operands that are left: a union or
merge keeps the others, an intersection keeps the others (its result is larger than POV-Ray's), a
difference whose first operand is gone is dropped too, and one that loses a subtracted operand keeps
the rest (larger than POV-Ray's).

Names. An object is named after its ``#declare`` name where the file gives one: the shape's own name
(``object { Name }`` keeps it), a declaration whose SDL text is the same, or, for a primitive moved or
scaled, a declaration of the same primitive (from an include only when it is not a generic sphere, box
or torus, so a sphere is not called after ``shapes.inc``'s ``Ellipsoid``).
"""

import json
import os
from dataclasses import dataclass, replace

import numpy as np

from . import transforms
from .errors import PolyprimsError
from .extents import extent, half_space, is_finite, scene_box
from .pov.parser import load
from .pov.writer import dumps
from .shapes import CSG, Poly

__all__ = ["CsgItem", "LeafItem", "Plan", "leaf_box", "pack", "plan_file", "planes_box", "subtree", "unpack"]

#: The padding of a leaf's own box and of the box of its enclosing CSG, as a fraction of their size.
PAD = 0.02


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
    label : str
        Where the item is in the scene, as a path of names (``"Pieces/NearSide/WPawn/sphere"``), for messages.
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
    label: str = ""


@dataclass(frozen=True, eq=False)
class CsgItem:
    """One CSG node to create: ``op`` ('union', 'intersection', 'difference', 'merge') of ``children``.

    ``children`` are indices into :attr:`Plan.items`, all smaller than this item's own index; ``label`` as
    for :class:`LeafItem`.
    """

    name: str
    op: str
    children: tuple
    pigment: tuple | None
    label: str = ""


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
        n, d = half_space(c)
        axis = int(np.argmax(np.abs(n)))
        if np.sum(np.abs(n)) - abs(n[axis]) > 1e-12 * abs(n[axis]):
            return None
        bound = d / n[axis]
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
    inv = transforms.affine_inverse(leaf.transform)
    box = None
    for c in list(extra) + list(leaf.clipped_by) + ([leaf.bounded_by] if leaf.bounded_by is not None else []):
        local = c.transformed(inv)
        b = planes_box(local)
        if b is None:
            e = extent(local)
            if is_finite(e):
                b = (e[0], e[1])
                if c in leaf.clipped_by:
                    warnings.append(f"{label}: clipped_by is not a box; its bounding box becomes the bounds")
        box = _intersect(box, b)
    if box is None and leaf.local_bounds is not None and not leaf.inverse:
        lo, hi = (np.asarray(v, float) for v in leaf.local_bounds)
        pad = PAD * (hi - lo)
        box = lo - pad, hi + pad
    return box


def _padded(box):
    """Return ``box`` (2, 3), ends may be infinite, grown by ``PAD`` of its largest finite side on its finite ends."""
    sides = box[1] - box[0]
    finite = sides[np.isfinite(sides)]
    pad = PAD * float(finite.max()) if finite.size else 0.0
    return np.array([box[0] - pad, box[1] + pad])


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
        if len(planes) < 6 or any(p.polynomial.degree != 1 or p.inverse or p.clipped_by for p in planes):
            continue  # a box takes six planes
        box = CSG("intersection", [p.copy() for p in planes])
        if planes_box(box.transformed(transforms.affine_inverse(leaf.transform))) is None:
            continue
        leaf = leaf.copy()
        leaf.clipped_by = leaf.clipped_by + shape.clipped_by
        leaf.pigment = leaf.pigment or shape.pigment
        if not bare:
            leaf.source = "box"
        return leaf, box
    return None


_DUAL = {"union": "intersection", "merge": "intersection", "intersection": "union", "difference": "union"}


def complement(shape):
    """Return an inverse CSG node as the same solid without ``inverse`` on the node (De Morgan's laws).

    A Blender boolean result has no ``inverse``, its leaves have: the complement of a union is the
    intersection of the complements, of an intersection the union, and of ``A - B - C`` (``A ∩ ¬B ∩ ¬C``)
    the union ``¬A ∪ B ∪ C``. Children that are CSG nodes carry the toggled ``inverse`` on and are turned
    the same way when they are planned.

    Examples
    --------
    >>> from polyprims import loads
    >>> notch = loads("union { sphere { 0, 1 } sphere { x, 1 } inverse }").objects[0]
    >>> flipped = complement(notch)
    >>> flipped.op, flipped.inverse, [c.inverse for c in flipped.children]
    ('intersection', False, [True, True])
    """
    if shape.op == "difference":
        children = [shape.children[0].inverted(), *(c.copy() for c in shape.children[1:])]
    else:
        children = [c.inverted() for c in shape.children]
    flipped = CSG(_DUAL[shape.op], children, pigment=shape.pigment, name=shape.name)
    flipped.clipped_by = [c.copy() for c in shape.clipped_by]
    flipped.bounded_by = None if shape.bounded_by is None else shape.bounded_by.copy()
    return flipped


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
        self._texts = {}  # declared name -> its SDL text, written when first compared
        self._extents = {}
        labels = [_label(shape) for shape in scene.objects]
        self.scene_box = scene_box(
            scene.objects, camera=getattr(scene, "camera", None), labels=labels, memo=self._extents
        )
        world = np.array([self.scene_box.lo, self.scene_box.hi])
        self.top = []
        for shape, label in zip(scene.objects, labels, strict=True):
            index = self.add(shape, outer_box=world, path=[])
            if index is None:
                continue
            self.top.append(index)
            if not is_finite(extent(shape, memo=self._extents)):
                self.warnings.append(
                    f"{label}: infinite; meshed within {self.scene_box.describe()} "
                    "(edit Bounds in the object's POV Polynomial panel)"
                )

    @staticmethod
    def _signatures(declared):
        """Return the declared names by loose signature (kind, polynomial, inverse of every leaf), in order."""
        loose = {}
        for name, shape in declared.items():
            loose.setdefault(Plan._loose(shape), []).append((name, shape))
        return loose

    @staticmethod
    def _loose(shape):
        leaves = [shape] if isinstance(shape, Poly) else shape.leaves()
        return tuple((leaf.kind, leaf.polynomial.key(), leaf.inverse) for leaf in leaves)

    def name_of(self, shape, fallback):
        """Return the object name for ``shape``: its own, a matching ``#declare`` name, or ``fallback``."""
        if shape.name:
            return shape.name
        # A declaration with the same SDL text has the same leaves: only those are written out and compared.
        candidates = self._declared.get(self._loose(shape), [])
        if not candidates:
            return fallback
        text = _text(shape)
        for name, declared in candidates:
            if name not in self._texts:
                self._texts[name] = _text(declared)
            if text is not None and self._texts[name] == text:
                return name
        # The same primitive moved or scaled: named after a declaration of this file, or of an include
        # when it is no generic primitive (so a sphere is not called after shapes.inc's Ellipsoid).
        name = candidates[0][0]
        generic = getattr(shape, "source", None) is not None
        if name in self.local_names or not generic:
            return name
        return fallback

    def add(self, shape, *, outer_box, path):
        """Plan ``shape`` (world axes) and what it holds; return the index of its item, or None when dropped.

        ``outer_box`` (world, finite) is the box the enclosing CSG and the scene leave for it.
        """
        label = "/".join([*path, _label(shape)])
        if isinstance(shape, CSG) and shape.inverse:
            shape = complement(shape)
        own = _padded(extent(shape, memo=self._extents))
        if isinstance(shape, Poly):  # a plane's half-space does not cut its own box at its own surface
            outer = _intersect(outer_box, own) if is_finite(own) else outer_box
            return self.add_leaf(shape, extra=(), outer_box=outer, label=label)
        outer = _intersect(outer_box, own)
        if np.any(outer[1] <= outer[0]):  # an empty solid (disjoint operands): its operands keep the box
            outer = outer_box
        leafy = boxed_leaf(shape)
        if leafy is not None:
            leaf, box = leafy
            return self.add_leaf(leaf, extra=(box,), outer_box=outer, label=label, naming=shape)
        if shape.clipped_by:
            self.warnings.append(f"{label}: clipped_by on a CSG is ignored (its operands keep their bounds)")
        children = [self.add(c, outer_box=outer, path=label.split("/")) for c in shape.children]
        kept = self._kept(shape.op, children, label)
        if kept is None:
            return None
        self.items.append(CsgItem(self.name_of(shape, shape.op.title()), shape.op, kept, shape.pigment, label))
        return len(self.items) - 1

    def _kept(self, op, children, label):
        """Return the operands left after the skipped ones, or None when the node is dropped (module docstring)."""
        kept = tuple(c for c in children if c is not None)
        lost = len(children) - len(kept)
        if not kept or (op == "difference" and children[0] is None):
            what = "all its operands were skipped" if not kept else "its first operand was skipped"
            self.warnings.append(f"{label}: {what} (not polynomial objects); dropped")
            return None
        if lost and op in ("intersection", "difference"):
            self.warnings.append(
                f"{label}: {lost} operand(s) skipped (not polynomial objects); the {op} is larger than in POV-Ray"
            )
        return kept

    def add_leaf(self, leaf, *, extra, outer_box, label, naming=None):
        """Plan one leaf object (bounds, kind, exact coefficients, transform); return its index."""
        box = leaf_box(leaf, extra=extra, warnings=self.warnings, label=label)
        if box is None:
            box = transforms.transform_bounds(outer_box, transforms.affine_inverse(leaf.transform))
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
                label=label,
            )
        )
        return len(self.items) - 1


def subtree(items, index):
    """Return the items of the tree under ``items[index]``, renumbered, children before parents, the root last.

    Examples
    --------
    >>> from polyprims import loads
    >>> plan = Plan(loads("union { sphere { 0, 1 } intersection { sphere { x, 1 } sphere { y, 1 } } }"))
    >>> [(type(i).__name__, getattr(i, "children", None)) for i in subtree(plan.items, 3)]
    [('LeafItem', None), ('LeafItem', None), ('CsgItem', (0, 1))]
    """
    out, number = [], {}

    def visit(i):
        item = items[i]
        if isinstance(item, CsgItem):
            for c in item.children:
                visit(c)
            item = replace(item, children=tuple(number[c] for c in item.children))
        number[i] = len(out)
        out.append(item)

    visit(index)
    return out


def pack(items):
    """Return the items of a tree (children before parents) as JSON text; floats round-trip bit for bit."""
    rows = []
    for item in items:
        if isinstance(item, LeafItem):
            row = {f: getattr(item, f) for f in ("name", "kind", "order", "coefficients", "inverse", "sturm", "label")}
            row.update(bounds=[list(item.bounds[0]), list(item.bounds[1])], transform=item.transform.tolist())
        else:
            row = {"name": item.name, "op": item.op, "children": list(item.children), "label": item.label}
        row["pigment"] = None if item.pigment is None else list(item.pigment)
        rows.append(row)
    return json.dumps({"version": 1, "items": rows}, separators=(",", ":"))


def unpack(text):
    """Return the items :func:`pack` wrote (raises ValueError for text it did not write)."""
    data = json.loads(text)
    if not isinstance(data, dict) or data.get("version") != 1:
        raise ValueError("not a packed polyprim tree (version 1)")
    items = []
    for row in data["items"]:
        pigment = None if row["pigment"] is None else tuple(row["pigment"])
        if "op" in row:
            items.append(CsgItem(row["name"], row["op"], tuple(row["children"]), pigment, row["label"]))
            continue
        bounds = (tuple(row["bounds"][0]), tuple(row["bounds"][1]))
        transform = np.array(row["transform"], dtype=np.float64)
        fields = {k: row[k] for k in ("name", "kind", "order", "coefficients", "inverse", "sturm", "label")}
        items.append(LeafItem(bounds=bounds, transform=transform, pigment=pigment, **fields))
    return items


def _label(shape):
    """Return a shape's name in messages: its own, or its operation or kind."""
    return shape.name or getattr(shape, "op", None) or shape.kind


def _text(shape):
    """Return the SDL text of ``shape`` (None when the writer cannot write it)."""
    try:
        return dumps(shape)
    except PolyprimsError:
        return None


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
