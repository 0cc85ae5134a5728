"""The recursive-descent SDL parser: top-level statements, declarations, and the public ``loads``/``load``.

The parser is assembled from three mixins: :class:`~polyprims.pov.directives.DirectiveEngine` (tokens
with directives applied), :class:`~polyprims.pov.expressions.ExpressionParser` and
:class:`~polyprims.pov.objects.ObjectParser`, which call each other only through the contract of
:class:`~polyprims.pov.contract.ParserBase`. Parsing either returns a complete
:class:`~polyprims.pov.scene.Scene` or raises one :class:`~polyprims.errors.PovSyntaxError`; nothing
half-built escapes.
"""

from __future__ import annotations

import gzip
import os
import sys
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ..errors import PolyprimsError, PovSyntaxError
from ..shapes import Shape
from .contract import Value
from .directives import DirectiveEngine, ParseProgress
from .expressions import CONSTANTS, FUNCTIONS, ExpressionParser
from .lexer import EOF, ID, Token
from .functions import parse_function
from .objects import MODELLED_OBJECTS, SKIPPED_OBJECTS, ObjectParser
from .scene import Scene
from .splines import SPLINE_KINDS, parse_spline
from .values import (
    FunctionValue,
    Opaque,
    Pigment,
    PovArray,
    SkippedObject,
    SplineValue,
    Texture,
    TransformValue,
    Unknown,
)

__all__ = ["Parser", "loads", "load"]

_EXPRESSION = object()  # "this right-hand side is an expression": parse_rvalue's helpers return it

_SKIPPED_STATEMENTS = {
    "camera",
    "background",
    "fog",
    "sky_sphere",
    "rainbow",
    "global_settings",
    "media",
    "photons",
    "radiosity",
}
_OPAQUE_BLOCKS = {
    "finish",
    "normal",
    "interior",
    "media",
    "density",
    "color_map",
    "colour_map",
    "pigment_map",
    "normal_map",
    "slope_map",
    "texture_map",
    "density_map",
    "material_map",
    "camera",
    "fog",
    "rainbow",
    "sky_sphere",
    "photons",
    "radiosity",
    "interior_texture",
    "background",
}
_PATTERNS = {
    "agate",
    "aoi",
    "average",
    "boxed",
    "bozo",
    "brick",
    "bumps",
    "cells",
    "checker",
    "crackle",
    "cylindrical",
    "density_file",
    "dents",
    "facets",
    "function",
    "gradient",
    "granite",
    "hexagon",
    "image_map",
    "image_pattern",
    "julia",
    "leopard",
    "magnet",
    "mandel",
    "marble",
    "onion",
    "pavement",
    "pigment_pattern",
    "planar",
    "quilted",
    "radial",
    "ripples",
    "slope",
    "spherical",
    "spiral1",
    "spiral2",
    "spotted",
    "square",
    "tiling",
    "triangular",
    "waves",
    "wood",
    "wrinkles",
    "object",
    "color_map",
    "colour_map",
    "pigment_map",
    "uv_mapping",
    "brick_size",
    "mortar",
}
_KEYWORDS = {
    "translate",
    "rotate",
    "scale",
    "matrix",
    "transform",
    "inverse",
    "sturm",
    "clipped_by",
    "bounded_by",
    "pigment",
    "texture",
    "material",
    "finish",
    "normal",
    "interior",
    "open",
    "hollow",
    "no_shadow",
    "no_image",
    "no_reflection",
    "double_illuminate",
    "array",
    "function",
    "xyz",
    "light_source",
    "color",
    "colour",
    "rgb",
    "rgbf",
    "rgbt",
    "rgbft",
    "srgb",
    "srgbf",
    "srgbt",
    "srgbft",
    "red",
    "green",
    "blue",
    "filter",
    "transmit",
    "version",
    "input_file_name",
    "optional",
    "default",
    "deprecated",
    "spline",
    "internal",
    "pattern",
    *SPLINE_KINDS,
}


class Parser(DirectiveEngine, ExpressionParser, ObjectParser):
    """Parses one SDL text (and what it includes) into a :class:`Scene`. Use :func:`loads`."""

    reserved_words = (
        _KEYWORDS
        | MODELLED_OBJECTS
        | SKIPPED_OBJECTS
        | _SKIPPED_STATEMENTS
        | _OPAQUE_BLOCKS
        | set(CONSTANTS)
        | FUNCTIONS
    ) - {"clock", "now"}
    pattern_words = _PATTERNS

    def __init__(self, text, filename=None, include_path=(), constants=None):
        self._init_stream(text, filename or "<string>", include_path)
        self.rand_streams = []
        for name, value in (constants or {}).items():
            self.scopes[0][name] = float(value) if np.ndim(value) == 0 else np.asarray(value, dtype=np.float64)

    # -- top level ----------------------------------------------------------------------------

    def parse_scene(self) -> Scene:
        """Read the whole text; the scene, or a located :class:`~polyprims.errors.PovSyntaxError`."""
        objects = []
        while True:
            t = self.tok()
            if t.kind == EOF:
                break
            if t.is_sym(";"):
                continue
            if self.starts_object(t):
                obj = self.use_object(self.parse_object(t), t, "")
                if obj is not None:
                    objects.append(obj)
            elif t.kind == ID and t.value in _SKIPPED_STATEMENTS:
                self.warn(f"skipped {t.value}", t)
                self.skip_block()
            elif t.is_id("default"):  # the old statement form of #default
                self.skip_block()
            elif t.kind == ID and not self.is_declared(t.value) and t.value not in self.reserved_words:
                self.error(f"undeclared identifier '{t.value}'", t)
            else:
                self.error(f"expected an object or a directive, found {t.describe()}", t)
        declared = {name: value for name, value in self.scopes[0].items() if isinstance(value, Shape)}
        files = {name: self.declared_in[name] for name in declared if name in self.declared_in}
        return Scene(objects, declared, list(self.warnings), files)

    # -- declarations -------------------------------------------------------------------------

    def parse_rvalue(self, name: str | None) -> Value:
        """Read the right-hand side of ``#declare``/``#local`` or a macro argument."""
        t = self.tok()
        if t.kind == EOF:
            self.error("unexpected end of file: a value is missing", t)
        if self.starts_string(t):
            self.unget(t)
            return self.parse_string()
        if t.kind == ID:
            value = self._declared_rvalue(t) if self.is_declared(t.value) else self._keyword_rvalue(t, name)
            if value is not _EXPRESSION:
                return value
        self.unget(t)
        return self.parse_sum()

    def _declared_rvalue(self, t):
        """Return what a declared identifier gives as a right-hand side (_EXPRESSION: an expression starts)."""
        value = self.lookup(t.value)
        if isinstance(value, Shape):
            return value.copy()
        if isinstance(value, (Pigment, Opaque, SkippedObject, TransformValue)):
            return value
        if isinstance(value, (FunctionValue, SplineValue)) and not self.next_is_sym("("):
            return value  # a lone function or spline identifier: the function itself
        if isinstance(value, PovArray):
            element = self.identifier_value(t)
            if isinstance(element, (float, np.ndarray, Unknown)):
                return self.parse_sum(first=element)
            if element is value:
                copy = PovArray(value.dims)
                copy.data = list(value.data)
                return copy
            return element.copy() if isinstance(element, Shape) else element
        return _EXPRESSION

    def _keyword_rvalue(self, t, name):
        """Return the right-hand side starting with keyword ``t`` (_EXPRESSION: an expression starts)."""
        w = t.value
        if w in MODELLED_OBJECTS or w in SKIPPED_OBJECTS:
            return self.parse_object(t)
        if w == "pigment":
            return Pigment(self.parse_pigment_block())
        if w in ("texture", "material"):
            color = self.parse_texture_block()
            while w == "texture" and self.next_is_id("texture"):  # layered textures
                self.tok()
                layer = self.parse_texture_block()
                color = color if color is not None else layer
            return Texture(color)
        if w == "transform":
            return TransformValue(self.parse_transform())
        if w == "array":
            return self._parse_array(t)
        if w == "function":
            return parse_function(self, t, name)
        if w == "spline":
            return parse_spline(self, t)
        if w in _OPAQUE_BLOCKS:
            self.skip_block()
            return Opaque(w)
        return _EXPRESSION

    def _parse_array(self, tok):
        if self.peek().is_id("mixed"):
            self.tok()
        dims = []
        while self.next_is_sym("["):
            self.tok()
            dims.append(self.parse_index("an array size"))
            self.expect_sym("]")
        if not dims:
            self.error("array needs a size, as in array[4]", tok)
        size = 1
        for d in dims:
            if d < 1:
                self.error(f"array sizes must be at least 1, found {d}", tok)
            size *= d
        if size > 1_000_000:
            self.error(f"array of {size} elements is too large", tok)
        array = PovArray(dims)
        if self.next_is_sym("{"):
            array.data = self._array_init(dims, tok)
        return array

    def _array_init(self, dims, tok):
        open_tok = self.expect_sym("{")
        items = []
        while True:
            t = self.peek()
            if t.is_sym("}"):
                self.tok()
                break
            if t.kind == EOF:
                self.error(f"missing '}}' in the array initialiser opened at {open_tok.where()}", t)
            if len(dims) > 1:
                items.extend(self._array_init(dims[1:], tok))
            else:
                items.append(self.parse_rvalue(None))
            if self.peek().is_sym(","):
                self.tok()
        expected = int(np.prod(dims[1:])) * dims[0] if len(dims) > 1 else dims[0]
        if len(items) != expected:
            self.error(f"array initialiser has {len(items)} elements, the array has {expected}", open_tok)
        return items

    # -- helpers ----------------------------------------------------------------------------------

    def skip_block(self, opened: bool = False) -> None:
        """Skip a ``{ ... }`` block (``opened``: the '{' was read already), running directives inside."""
        open_tok = self.peek() if opened else self.expect_sym("{")
        outer, self.object_depth = self.object_depth, 0  # skipped text: no object in it is being parsed
        try:
            self.skip_balanced("{", "}", f"missing '}}' to close the block opened at {open_tok.where()}")
        finally:
            self.object_depth = outer


def loads(
    text: str,
    filename: str | None = None,
    include_path: Sequence[str | os.PathLike[str]] | str | os.PathLike[str] = (),
    *,
    constants: Mapping[str, float | Sequence[float]] | None = None,
    time_limit: float | None = 600.0,
    progress: Callable[[ParseProgress], None] | None = None,
) -> Scene:
    """Parse POV-Ray SDL text.

    Parameters
    ----------
    text : str
        The scene description.
    filename : str, optional
        Name used in messages and as the folder searched first by ``#include``.
    include_path : sequence of str
        More folders for ``#include``; POV-Ray's installed include folder is searched last.
    constants : dict, optional, keyword-only
        Extra predeclared floats or vectors, such as ``{"frame_number": 5}`` (default built-ins:
        ``clock = 0``, ``frame_number = 0``, ``image_width = 320``, ``image_height = 240``).
    time_limit : float or None, optional, keyword-only
        Seconds of processor time the parse may use (default 600) before it stops with a located
        error, the guard against runaway loops; None: no limit. (Processor time of the parsing
        thread: other work on the machine does not count against it.)
    progress : callable, optional, keyword-only
        Called with a :class:`~polyprims.pov.directives.ParseProgress` (seconds, tokens, file, line)
        every 65,536 tokens, for long parses.

    Returns
    -------
    Scene
        ``objects`` (top-level shapes in file order), ``declared`` (every object in the global
        symbol table at the end, by name) and ``warnings`` (``"file:line:col: message"``).

    Raises
    ------
    PovSyntaxError
        For any error in the text, located at file:line:col.
    """
    if not isinstance(text, str):
        raise PolyprimsError(f"text must be a str, got {type(text).__name__}")
    parser = None
    old_limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old_limit, 20000))
    try:
        with np.errstate(all="ignore"):  # SDL arithmetic is IEEE: inf and NaN where C gives them
            parser = Parser(text, filename, include_path, constants)
            parser.time_limit = time_limit
            parser.progress = progress
            scene = parser.parse_scene()
    except RecursionError:
        tok = _current_token(parser)
        raise PovSyntaxError("expressions or objects nested too deeply", tok.filename, tok.line, tok.col) from None
    except PovSyntaxError:
        raise
    except PolyprimsError as exc:
        tok = _current_token(parser)
        raise PovSyntaxError(str(exc), tok.filename, tok.line, tok.col) from None
    finally:
        sys.setrecursionlimit(old_limit)
    return scene


def _current_token(parser):
    if parser is None or not parser.frames:
        return Token(EOF, None, "<string>", 0, 0)
    frame = parser.frames[-1]
    return frame.tokens[max(0, min(frame.pos, len(frame.tokens)) - 1)]


def load(
    path: str | os.PathLike[str],
    include_path: Sequence[str | os.PathLike[str]] | str | os.PathLike[str] = (),
    *,
    constants: Mapping[str, float | Sequence[float]] | None = None,
    time_limit: float | None = 600.0,
    progress: Callable[[ParseProgress], None] | None = None,
) -> Scene:
    """Parse a POV-Ray scene file (``.gz`` too); see :func:`loads`. An unreadable file is a PovSyntaxError at 0:0."""
    path = os.fspath(path)
    try:
        if path.endswith(".gz"):  # Debian ships some sample scenes gzipped
            with gzip.open(path, "rt", encoding="utf-8", errors="replace") as fh:
                text = fh.read()
        else:
            with open(path, encoding="utf-8", errors="replace") as fh:
                text = fh.read()
    except (OSError, EOFError) as exc:
        raise PovSyntaxError(f"cannot read file: {getattr(exc, 'strerror', None) or exc}", path, 0, 0) from None
    return loads(
        text, filename=path, include_path=include_path, constants=constants, time_limit=time_limit, progress=progress
    )
