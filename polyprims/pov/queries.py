"""The SDL functions that ask an object something: ``trace``, ``inside``, ``min_extent``, ``max_extent``.

On objects polyprims models they are exact: ``trace`` and ``inside`` with POV-Ray's semantics
(:mod:`polyprims.pov.tracing`), the extents as POV-Ray's own bounding box (:mod:`polyprims.pov.bounds`).
On an object it does not model (a lathe, a text, a union holding a blob) the value is an
:class:`~polyprims.pov.values.Unknown`, with a located warning: an object that needs it is skipped,
a condition that needs it is an error.
"""

from __future__ import annotations

import numpy as np

from ..shapes import Shape
from .bounds import box_of
from .contract import ParserBase
from .lexer import ID, Token
from .tracing import trace
from .values import SkippedObject, Unknown, article

__all__ = ["QUERIES"]


def _object_argument(parser: ParserBase, tok: Token):
    """Read the object argument: the declared object itself (not a copy), or an object statement."""
    o = parser.tok()
    if not parser.starts_object(o):
        parser.error(f"{tok.value}() needs an object first, found {o.describe()}", o)
    if o.kind == ID and parser.is_declared(o.value) and not parser.next_is_sym("["):
        return parser.lookup(o.value)
    return parser.parse_object(o)


def _unknown_for(parser: ParserBase, obj, tok: Token) -> Unknown | None:
    """Return the Unknown that ``tok.value()`` of ``obj`` gives (with a located warning), or None if it is known."""
    if isinstance(obj, SkippedObject):
        what = obj.unknown.describe() if obj.unknown is not None else f"{article(obj.kind)} (defined at {obj.where})"
    elif getattr(obj, "pov_unknown", None) is not None:
        what = obj.pov_unknown.describe()
    elif isinstance(obj, Shape) and tok.value in ("min_extent", "max_extent") and box_of(obj) is None:
        what = "an object without a recorded bounding box"
    else:
        return None
    parser.warn(f"{tok.value}() of {what}: polyprims cannot compute it (objects that need it are skipped)", tok)
    return Unknown(f"{tok.value}() of {what}", tok.where())


def _comma(parser: ParserBase) -> None:
    if parser.peek().is_sym(","):
        parser.tok()


def _point(parser: ParserBase, tok: Token):
    at = parser.peek()
    value = parser.parse_sum()
    return value if type(value) is Unknown else parser.to_vector(value, 3, at)


def _trace(parser: ParserBase, tok: Token):
    """``trace(OBJECT, start, direction [, normal])``; writes the normal into the declared vector ``normal``."""
    parser.expect_sym("(")
    obj = _object_argument(parser, tok)
    _comma(parser)
    start = _point(parser, tok)
    _comma(parser)
    direction = _point(parser, tok)
    _comma(parser)
    normal_tok = None
    if not parser.peek().is_sym(")"):
        normal_tok = parser.tok(expand=False)
        if normal_tok.kind != ID or not isinstance(parser.lookup(normal_tok.value), np.ndarray | Unknown):
            parser.error(f"trace(): the normal goes into a declared vector, found {normal_tok.describe()}", normal_tok)
    parser.expect_sym(")")
    result = _unknown_for(parser, obj, tok)
    if result is None:
        result = next((v for v in (start, direction) if type(v) is Unknown), None)
    point: np.ndarray | Unknown
    normal: np.ndarray | Unknown
    if result is not None:
        point, normal = result, result
    else:
        hit = trace(obj, start, direction)
        point, normal = (np.zeros(3), np.zeros(3)) if hit is None else hit
    if normal_tok is not None:
        parser.assign_existing(normal_tok.value, normal)
    return point


def _inside(parser: ParserBase, tok: Token):
    parser.expect_sym("(")
    obj = _object_argument(parser, tok)
    _comma(parser)
    p = _point(parser, tok)
    parser.expect_sym(")")
    unknown = _unknown_for(parser, obj, tok)
    if unknown is not None:
        return unknown
    if type(p) is Unknown:
        return p
    return float(obj.inside(p[None, :])[0])


def _extent(parser: ParserBase, tok: Token):
    parser.expect_sym("(")
    t = parser.peek()
    if not parser.starts_object(t):  # as POV-Ray: anything but an object gives <0, 0, 0>
        parser.expect_sym(")")
        return np.zeros(3)
    obj = _object_argument(parser, tok)
    parser.expect_sym(")")
    unknown = _unknown_for(parser, obj, tok)
    if unknown is not None:
        return unknown
    box = box_of(obj)
    assert box is not None  # (_unknown_for answers for a shape without one)
    lo, hi = box.extents()
    return lo if tok.value == "min_extent" else hi


QUERIES = {"trace": _trace, "inside": _inside, "min_extent": _extent, "max_extent": _extent}
"""The object queries by name: ``handler(parser, name_token)`` reads the arguments after the name."""
