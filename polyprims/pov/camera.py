"""The ``camera { }`` statement: where the camera is, found as POV-Ray 3.7's ``Parse_Camera`` finds it.

Only the location is kept (the scene box of infinite objects grows from it when nothing is finite);
every other item (the camera type, ``angle``, ``look_at``, ``right``, ``up``, ``sky``, focal blur,
``normal { }``, ``mesh_camera { }``...) is read with the expression parser, so that the directives,
macros and random draws in it run, and ignored. POV-Ray's rules for the location:

- From ``#version 3.5`` on (the default), every camera statement starts from the default camera (at
  the origin), so the last one wins; ``location`` sets the location (the last one counts) and the
  transformations (``translate``, ``rotate``, ``scale``, ``matrix``, ``transform``) are gathered and
  applied after it, wherever they are written; ``look_at`` moves nothing. ``camera { C ... }`` with a
  declared camera ``C`` starts from C's location and allows only transformations after it.
- Before 3.5, a camera statement goes on from the previous camera (or the declared one it names), and
  each item applies where it is written: a transformation moves the location set so far.
"""

from __future__ import annotations

import numpy as np

from .contract import ParserBase
from .expressions import UnknownValueError
from .lexer import EOF, ID, Token
from .values import CameraValue, Unknown

__all__ = ["parse_camera"]

_TYPES = {"perspective", "orthographic", "fisheye", "ultra_wide_angle", "omnimax", "panoramic", "spherical"}
_VALUED = {"location", "look_at", "direction", "up", "right", "sky", "focal_point", "aperture", "confidence"}
_VALUED |= {"variance", "cylinder"}
_BLOCKS = {"normal", "bokeh"}


def parse_camera(parser: ParserBase, tok: Token, previous=None) -> CameraValue:
    """Read ``{ ... }`` after the word ``camera`` (``tok``); the camera, its location known or Unknown.

    ``previous`` is the location a camera statement before ``#version 3.5`` goes on from (the previous
    camera's); None: the origin. A value polyprims cannot compute in a transformation, or a condition
    inside that depends on one, makes the location Unknown (the rest of the block is skipped, its
    directives still running); an unknown ``location`` does too, unless a later one replaces it.
    """
    parser.expect_sym("{")
    depth = parser.brace_depth
    parser.object_depth += 1  # an unknown condition inside raises UnknownValueError, as in an object
    try:
        return CameraValue(_items(parser, tok, previous))
    except UnknownValueError as exc:
        parser.skip_to_depth(depth - 1)
        return CameraValue(exc.unknown)
    finally:
        parser.object_depth -= 1


def _items(parser, tok, previous):
    """Read the camera's items up to its '}'; return its location (array or Unknown)."""
    old_style = parser.version < 3.5
    location = np.zeros(3) if previous is None else previous
    first = parser.peek()
    value = parser.lookup(first.value) if first.kind == ID else None
    declared = isinstance(value, CameraValue) or type(value) is Unknown  # (made unknown by a skipped construct)
    if declared:
        parser.tok()
        location = value.location if isinstance(value, CameraValue) else value
    moves = np.eye(4)  # 3.5 on: the transformations, applied after the location
    while True:
        t = parser.tok()
        if t.is_sym("}"):
            return _moved(moves, location)
        if t.kind == EOF:
            parser.error(f"missing '}}' to close camera {{ opened at {tok.where()}", t)
        m = parser.parse_transform_item(t)
        if m is not None:
            if old_style:
                location = _moved(m, location)
            else:
                moves = m @ moves
        elif declared and not old_style:
            parser.error(f"only transformations can follow a declared camera, found {t.describe()}", t)
        elif t.is_id("location"):
            value = parser.parse_sum()
            location = value if type(value) is Unknown else parser.to_vector(value, 3, t)
        else:
            _ignored(parser, t)


def _ignored(parser, t):
    """Read the item ``t`` starts (not a location or transformation): its values are evaluated and dropped."""
    w = t.value if t.kind == ID else None
    if w in _VALUED:
        parser.parse_sum()
    elif w in ("angle", "blur_samples"):  # a float (none: orthographic), an optional comma, an optional float
        if parser.starts_expression(parser.peek()):
            parser.parse_sum()
            if parser.next_is_sym(","):
                parser.tok()
            if parser.starts_expression(parser.peek()):
                parser.parse_sum()
    elif w in _BLOCKS:
        parser.skip_block()
    elif w == "mesh_camera":
        _mesh_camera(parser)
    elif w not in _TYPES:
        parser.error(f"expected a camera item or '}}', found {t.describe()}", t)


def _mesh_camera(parser):
    """Read ``{ rays distribution [max_distance] mesh {...}... [smooth] }``."""
    parser.expect_sym("{")
    while parser.starts_expression(parser.peek()):
        parser.parse_sum()
        if parser.next_is_sym(","):
            parser.tok()
    while True:
        t = parser.tok()
        if t.is_sym("}"):
            return
        if parser.starts_object(t):
            parser.parse_object(t)  # a mesh: skipped, not a scene object
        elif not t.is_id("smooth"):
            parser.error(f"expected a mesh, 'smooth' or '}}' in mesh_camera, found {t.describe()}", t)


def _moved(m, location):
    """Return ``location`` moved by the 4x4 matrix ``m`` (an Unknown stays unknown)."""
    if type(location) is Unknown:
        return location
    return m[:3, :3] @ location + m[:3, 3]
