"""POV-Ray SDL output: :func:`dumps` writes shapes and scenes that POV-Ray parses and ``loads`` reads back.

Coefficients are written with Python's shortest round-trip ``repr``, transforms as POV-Ray's
``matrix`` (row-vector form, converted once), and written before ``clipped_by`` so the clipping
shapes, already in world space, are not transformed again on reading. A shape with known finite
bounds (a box, sphere, torus) gets a ``bounded_by { box }`` so the bounds survive the round trip.
Trees are first made POV-safe (:func:`polyprims.pov.semantics.povray_safe`), so that POV-Ray's own
meaning of ``inverse`` and ``difference`` gives the same solid.
"""

import copy as _copy
import re
from collections.abc import Iterable

import numpy as np

from .. import transforms
from ..errors import PolyprimsError
from ..polynomial import term_count
from ..shapes import CSG, Poly, Shape
from .scene import Scene
from .semantics import has_clips, povray_safe

__all__ = ["dumps", "sdl_vector"]

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _f(v):
    v = float(v)
    if not np.isfinite(v):
        raise PolyprimsError(f"cannot write a non-finite number ({v}) to POV-Ray SDL")
    return repr(v)


def sdl_vector(values):
    """Return ``<a, b, ...>`` with round-trip floats; :class:`PolyprimsError` for a NaN or an infinity."""
    return "<" + ", ".join(_f(v) for v in values) + ">"


def _matrix(m):
    # -0.0 becomes 0.0: composing with the identity on reading may flip the sign of a zero
    return "matrix " + sdl_vector([v + 0.0 for v in transforms.to_pov_matrix(m)])


def _poly_head(shape):
    values = shape.pov_values() if shape.kind != "polynomial" else None
    kind = shape.kind
    if kind == "poly":
        return f"poly {{ {shape.order}, {sdl_vector(values)}"
    if kind in ("cubic", "quartic"):
        return f"{kind} {{ {sdl_vector(values)}"
    if kind == "quadric":
        abc, def_, ghi = (sdl_vector(values[i : i + 3]) for i in (0, 3, 6))
        return f"quadric {{ {abc}, {def_}, {ghi}, {_f(values[9])}"
    if kind == "plane":
        return f"plane {{ {sdl_vector(values[:3])}, {_f(values[3])}"
    terms = shape.polynomial.terms()
    body = ", ".join(f"xyz({i},{j},{k}): {_f(c)}" for (i, j, k), c in sorted(terms.items(), reverse=True))
    return f"polynomial {{ {shape.order}" + (", " + body if body else "")


def _box_of(shape):
    """Return ``(lo, hi, transform)`` if ``shape`` is an axis-aligned box placed by one matrix, else None.

    That is six planes, as ``box {}`` gives, that share one transform and carry no modifiers.
    """
    if not (isinstance(shape, CSG) and shape.op == "intersection" and len(shape.children) == 6):
        return None
    transform = shape.children[0].transform
    lo, hi = np.full(3, np.nan), np.full(3, np.nan)
    for c in shape.children:
        if not (
            isinstance(c, Poly)
            and c.kind == "plane"
            and not c.inverse
            and not c.clipped_by
            and c.bounded_by is None
            and np.array_equal(c.transform, transform)
        ):
            return None
        normal, d = c.polynomial.to_plane()
        axis = int(np.argmax(np.abs(normal)))
        if np.count_nonzero(normal) != 1 or abs(normal[axis]) != 1.0:
            return None
        if normal[axis] > 0:
            hi[axis] = d
        else:
            lo[axis] = -d
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(hi <= lo):
        return None
    return lo, hi, transform


class _Reference(Shape):
    """``object { Name }``: a shape declared earlier in the scene, written again by its name."""


def _reference(shape, declared):
    """Return ``object { Name }`` for a shape declared earlier (``declared``: id -> (name, shape)), else None."""
    entry = declared.get(id(shape))
    return _Reference(name=entry[0]) if entry is not None and entry[1] is shape else None


def _by_reference(shape, declared):
    """Return ``shape`` with its CSG operands that are earlier declarations (by identity) as references.

    An operand with ``clipped_by`` anywhere in it is written in full: POV-Ray's ``inverse`` and
    ``difference`` treat clipped shapes differently, and :func:`polyprims.pov.semantics.povray_safe`
    must see the clipping to bridge that.
    """
    if not isinstance(shape, CSG):
        return shape
    children = [
        (None if has_clips(c) else _reference(c, declared)) or _by_reference(c, declared) for c in shape.children
    ]
    if all(a is b for a, b in zip(children, shape.children, strict=True)):
        return shape
    new = _copy.copy(shape)
    new.children = children
    return new


def _head(shape, pad, box):
    """Return the opening lines of ``shape``: its keyword and what belongs to it before the modifiers."""
    if isinstance(shape, _Reference):
        return [pad + f"object {{ {shape.name}"]
    if box is not None:
        lines = [pad + f"box {{ {sdl_vector(box[0])}, {sdl_vector(box[1])}"]
        transform = box[2]
    elif isinstance(shape, Poly):
        if shape.kind in ("poly", "cubic", "quartic") and len(shape.pov_values()) != term_count(shape.order):
            raise PolyprimsError("poly coefficient count does not match its order")
        lines = [pad + _poly_head(shape)]
        if shape.sturm:
            lines.append(pad + "  sturm")
        transform = shape.transform
    elif isinstance(shape, CSG):
        lines = [pad + shape.op + " {"]
        for child in shape.children:
            lines.extend(_shape(child, len(pad) + 2))
        transform = shape.transform
    else:
        raise PolyprimsError(f"cannot write {type(shape).__name__} to POV-Ray SDL")
    if not np.array_equal(transform, np.eye(4)):
        lines.append(pad + "  " + _matrix(transform))
    return lines


def _shape(shape, indent):
    pad = " " * indent
    box = _box_of(shape)
    lines = _head(shape, pad, box)
    if shape.inverse:
        lines.append(pad + "  inverse")
    if shape.clipped_by:
        lines.append(pad + "  clipped_by {")
        for clip in shape.clipped_by:
            lines.extend(_shape(clip, indent + 4))
        lines.append(pad + "  }")
    lines += _bounded_by(shape, box, indent)
    if shape.pigment is not None:
        lines.append(pad + f"  pigment {{ color rgbft {sdl_vector(shape.pigment)} }}")
    if len(lines) == 1 and isinstance(shape, _Reference):
        return [lines[0] + " }"]
    lines.append(pad + "}")
    return lines


def _bounded_by(shape, box, indent):
    """Return the ``bounded_by`` lines of ``shape``: its own, or a box for known finite ``local_bounds``."""
    pad = " " * indent
    if shape.bounded_by is not None:
        return [pad + "  bounded_by {", *_shape(shape.bounded_by, indent + 4), pad + "  }"]
    if shape.local_bounds is None or box is not None:
        return []
    lo, hi = shape.local_bounds
    if isinstance(shape, Poly):
        lo, hi = transforms.transform_bounds((lo, hi), shape.transform)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        return []
    return [pad + "  bounded_by {", pad + f"    box {{ {sdl_vector(lo)}, {sdl_vector(hi)}", pad + "    }", pad + "  }"]


def dumps(obj: Shape | Scene | Iterable[Shape]) -> str:
    """Write POV-Ray SDL text for a shape, a list of shapes, or a :class:`Scene`.

    Parameters
    ----------
    obj : Shape, list of Shape, or Scene
        For a Scene, every declared object is written as ``#declare NAME = ...`` and then every
        top-level object. Where a top-level object, or an operand of a CSG, is the very object (by
        identity) of an earlier declaration, it is written as ``object { NAME }``; a parsed scene has
        no such sharing (``object { NAME }`` reads as a copy), a scene built in code may.

    Returns
    -------
    str
        SDL text starting with ``#version 3.7;``.

    Raises
    ------
    PolyprimsError
        For a non-finite coefficient or a declared name that is not an SDL identifier.
    """
    lines = ["// written by polyprims", "#version 3.7;", ""]
    if isinstance(obj, Scene):
        declared = {}
        for name, shape in obj.declared.items():
            if not _IDENT.match(name):
                raise PolyprimsError(f"declared name {name!r} is not an SDL identifier")
            body = _shape(povray_safe(_by_reference(shape, declared)), 0)
            lines.append(f"#declare {name} =")
            lines.extend(body)
            lines.append("")
            declared[id(shape)] = (name, shape)
        shapes = [_reference(shape, declared) or _by_reference(shape, declared) for shape in obj.objects]
    elif isinstance(obj, Shape):
        shapes = [obj]
    else:
        shapes = list(obj)
    for shape in shapes:
        if not isinstance(shape, Shape):
            raise PolyprimsError(f"cannot write {type(shape).__name__} to POV-Ray SDL")
        lines.extend(_shape(povray_safe(shape), 0))
        lines.append("")
    return "\n".join(lines)
