"""Where POV-Ray's ``inverse`` and ``difference`` differ from a plain complement, and how to bridge it.

:class:`~polyprims.shapes.Shape` gives ``inverse`` the meaning "complement, then apply my own
``clipped_by``", and ``difference { A B }`` the meaning A ∧ ¬B. POV-Ray instead *inverts* (its
``Invert``): a primitive toggles its flag but keeps its clipping, and a CSG node inverts its children
and swaps union and intersection (De Morgan); ``difference { A B }`` is ``intersection { A B-inverted }``.
The two agree unless a clipped shape sits below the inverted node or in a subtracted operand.

So the parser keeps the invariant that makes them agree: no CSG node with ``inverse`` has clipped
shapes below it, and no ``difference`` subtracts a clipped shape (:func:`povray_invert` and
:func:`povray_difference` restructure the tree exactly as POV-Ray evaluates it). For output,
:func:`povray_safe` rewrites any tree into an equivalent one with that invariant, using explicit
complements, so that POV-Ray reads ``dumps`` output with the meaning the tree had.
"""

from ..shapes import CSG

__all__ = ["has_clips", "povray_invert", "povray_difference", "complement", "povray_safe"]

_DE_MORGAN = {"union": "intersection", "merge": "intersection", "intersection": "union", "difference": "union"}


def has_clips(shape):
    """Tell whether ``shape`` or anything below it has ``clipped_by``."""
    return bool(shape.clipped_by) or (isinstance(shape, CSG) and any(has_clips(c) for c in shape.children))


def _children_have_clips(shape):
    return isinstance(shape, CSG) and any(has_clips(c) for c in shape.children)


def povray_invert(shape):
    """Apply POV-Ray's ``inverse`` to a tree that keeps the invariant (in place where it can); returns the result.

    An open cylinder or cone (a quadric clipped by its two end planes, marked ``pov_solid_clips = 2``) is a
    solid to POV-Ray's ``inside()``: its inverse is the complement of the closed solid, still cut by any
    ``clipped_by`` the scene added after those two planes.
    """
    solid = getattr(shape, "pov_solid_clips", 0)
    if solid:
        closed = shape.copy()
        closed.clipped_by = closed.clipped_by[:solid]
        closed.pov_solid_clips = 0
        inverted = complement(closed)
        inverted.clipped_by.extend(shape.clipped_by[solid:])
        return inverted
    if not _children_have_clips(shape):
        shape.inverse = not shape.inverse  # same as POV-Ray's Invert here
        return shape
    was = shape.op
    shape.op = _DE_MORGAN[was]
    count = 1 if was == "difference" else len(shape.children)
    for i in range(count):  # A - B - C inverted is A' + B + C (B, C are unclipped by the invariant)
        shape.children[i] = povray_invert(shape.children[i])
    return shape


def povray_difference(children):
    """Build ``difference { A B C ... }`` as POV-Ray evaluates it.

    That is a CSG difference, or, when a subtracted operand is clipped,
    ``intersection { A B-inverted C-inverted ... }``.
    """
    if any(has_clips(c) for c in children[1:]):
        return CSG("intersection", [children[0]] + [povray_invert(c) for c in children[1:]])
    return CSG("difference", children)


def complement(shape):
    """Return a new tree, keeping the invariant, that is inside exactly where ``shape`` (which keeps it) is not."""
    if shape.clipped_by:
        core = shape.copy()
        core.clipped_by = []
        if getattr(core, "pov_solid_clips", 0):
            core.pov_solid_clips = 0
        return CSG("union", [complement(core)] + [complement(c) for c in shape.clipped_by])
    if not _children_have_clips(shape) or shape.inverse:  # (the second only outside the invariant)
        new = shape.copy()
        new.inverse = not new.inverse
        return new
    if shape.op == "difference":  # not (A and not B and not C) = A' or B or C
        parts = [complement(shape.children[0])] + [c.copy() for c in shape.children[1:]]
    else:
        parts = [complement(c) for c in shape.children]
    return CSG(_DE_MORGAN[shape.op], parts, pigment=shape.pigment, name=shape.name)


def povray_safe(shape):
    """Return an equivalent copy of ``shape`` (same ``inside`` everywhere) that keeps the invariant."""
    s = shape.copy()
    s.clipped_by = [povray_safe(c) for c in s.clipped_by]
    if s.bounded_by is not None:
        s.bounded_by = povray_safe(s.bounded_by)
    if not isinstance(s, CSG):
        return s
    s.children = [povray_safe(c) for c in s.children]
    if s.op == "difference" and any(has_clips(c) for c in s.children[1:]):
        s.op = "intersection"
        s.children = [s.children[0]] + [complement(c) for c in s.children[1:]]
    if s.inverse and _children_have_clips(s):
        own = s.clipped_by
        s.inverse = False
        s.clipped_by = []
        new = complement(s)
        new.clipped_by = own  # Shape.inside: complement first, then the node's own clipping
        new.bounded_by, new.pigment, new.name, new.local_bounds = s.bounded_by, s.pigment, s.name, s.local_bounds
        return new
    return s
