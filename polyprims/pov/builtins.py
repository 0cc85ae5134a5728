"""POV-Ray's built-in SDL functions (``sqrt``, ``vrotate``, ``concat``, ``inside``...), as one dispatch table.

:data:`BUILTINS` maps each name to a :class:`Builtin`: the kinds of its arguments (read by
:func:`read_arguments`) and its implementation, called as ``run(parser, name_token, *arguments)``.
Functions that read their own arguments (``defined``, ``dimension_size``, ``inside``...) have
``kinds=None`` and get the parser right after the function name. The parser is used only through
:class:`~polyprims.pov.contract.ParserBase`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from ..errors import PolyprimsError
from ..transforms import rotation
from .contract import ParserBase, Value
from .lexer import ID, Token
from .queries import QUERIES
from .values import PovArray, Unknown

__all__ = [
    "Builtin",
    "BUILTINS",
    "COMPONENTS",
    "CONSTANTS",
    "STRING_FUNCTIONS",
    "MATH1",
    "MATH2",
    "call_builtin",
    "axis_rotation",
]

CONSTANTS: dict[str, float | np.ndarray] = {
    "pi": math.pi,
    "tau": 2 * math.pi,
    "true": 1.0,
    "yes": 1.0,
    "on": 1.0,
    "false": 0.0,
    "no": 0.0,
    "off": 0.0,
    "clock": 0.0,
    "clock_delta": 0.0,
    "clock_on": 0.0,
    "frame_number": 0.0,
    "initial_frame": 0.0,
    "final_frame": 0.0,
    "initial_clock": 0.0,
    "final_clock": 0.0,
    "image_width": 320.0,
    "image_height": 240.0,
    "now": 0.0,
    "x": np.array([1.0, 0.0, 0.0]),
    "y": np.array([0.0, 1.0, 0.0]),
    "z": np.array([0.0, 0.0, 1.0]),
    "t": np.array([0.0, 0.0, 0.0, 1.0]),
    "u": np.array([1.0, 0.0]),
    "v": np.array([0.0, 1.0]),
}
"""POV-Ray's predeclared constants (``clock`` and the image size as a still render of 320x240 sees them)."""

COMPONENTS = {
    "x": 0,
    "y": 1,
    "z": 2,
    "t": 3,
    "u": 0,
    "v": 1,
    "red": 0,
    "green": 1,
    "blue": 2,
    "filter": 3,
    "transmit": 4,
}
"""Vector and colour components by name (``V.x``, ``C.red``; ``.t`` of a 5-component colour is ``.transmit``)."""


class Builtin(NamedTuple):
    """One built-in function.

    Attributes
    ----------
    kinds : str or None
        One letter per argument: ``f`` float, ``v`` vector (promoted to 3), ``s`` string, ``e`` any
        expression; a trailing ``*`` lets the letter before it repeat. None: ``run`` reads its arguments.
    run : callable
        ``run(parser, name_token, *arguments)`` returns the value.
    math : bool
        A C math function: a domain error gives NaN, an overflow infinity (with a warning), as in POV-Ray.
    """

    kinds: str | None
    run: Callable[..., Value]
    math: bool = False


MATH1: dict[str, Callable[[float], float]] = {
    "abs": abs,
    "acos": math.acos,
    "acosh": math.acosh,
    "asin": math.asin,
    "asinh": math.asinh,
    "atan": math.atan,
    "atanh": math.atanh,
    "ceil": lambda a: float(math.ceil(a)),
    "cos": math.cos,
    "cosh": math.cosh,
    "degrees": math.degrees,
    "exp": math.exp,
    "floor": lambda a: float(math.floor(a)),
    "int": lambda a: float(math.trunc(a)),
    "ln": math.log,
    "log": math.log10,
    "radians": math.radians,
    "sin": math.sin,
    "sinh": math.sinh,
    "sqrt": math.sqrt,
    "tan": math.tan,
    "tanh": math.tanh,
}
"""Float functions of one float argument (C's math library; also used by the function language)."""

MATH2: dict[str, Callable[[float, float], float]] = {
    "atan2": math.atan2,
    "pow": math.pow,
    "mod": math.fmod,
    "div": lambda a, b: float(math.trunc(a / b)),
}
"""Float functions of two float arguments."""


def read_arguments(parser: ParserBase, name_tok: Token, kinds: str) -> list[Value]:
    """Read ``(a, b, ...)`` after a function name; ``kinds`` as in :attr:`Builtin.kinds`."""
    variadic = kinds.endswith("*")
    fixed = kinds.rstrip("*")
    parser.expect_sym("(")
    values: list[Value] = []
    t = parser.peek()
    if t.is_sym(")"):
        parser.tok()
    else:
        while True:
            if len(values) < len(fixed):
                kind = fixed[len(values)]
            elif variadic:
                kind = fixed[-1]
            else:
                parser.error(f"too many arguments for {name_tok.value}()", parser.peek())
            values.append(_argument(parser, name_tok, kind))
            t = parser.tok()
            if t.is_sym(")"):
                break
            if not t.is_sym(","):
                parser.error(f"expected ',' or ')' in {name_tok.value}(), found {t.describe()}", t)
    needed = len(fixed) - (1 if variadic else 0)
    if len(values) < needed:
        parser.error(f"too few arguments for {name_tok.value}()", t)
    return values


def _argument(parser: ParserBase, name_tok: Token, kind: str) -> Value:
    arg_tok = parser.peek()
    if kind == "s":
        return parser.parse_string()
    value = parser.parse_expression()
    if type(value) is Unknown:
        return value
    if kind == "f" and not isinstance(value, float):
        parser.error(f"{name_tok.value}() needs a float here", arg_tok)
    if kind == "v":
        value = parser.to_vector(value, 3, arg_tok)
    return value


def call_builtin(parser: ParserBase, tok: Token) -> Value:
    """Read the arguments of built-in function ``tok`` (its name, already read) and return its value.

    A math function's domain error gives NaN and an overflow infinity, each with a located warning
    (as C and POV-Ray do); any other failure is a located error.
    """
    name = tok.value
    entry = BUILTINS[name]
    try:
        args = () if entry.kinds is None else read_arguments(parser, tok, entry.kinds)
        for a in args:
            if type(a) is Unknown:  # an unknown argument makes the result unknown
                return a
        return entry.run(parser, tok, *args)
    except PolyprimsError:
        raise
    except OverflowError as exc:
        if entry.math:
            parser.warn(f"{name}(): overflow, the result is infinite", tok)
            return math.inf
        parser.error(f"{name}(): {exc}", tok)
    except (ValueError, ZeroDivisionError) as exc:
        if entry.math:
            parser.warn(f"{name}(): {exc}; the result is NaN", tok)
            return math.nan
        parser.error(f"{name}(): {exc}", tok)


# -- float and vector functions -------------------------------------------------------------------


def _min_max(parser: ParserBase, tok: Token, *values: float) -> float:
    if not values:
        parser.error(f"{tok.value}() needs at least one argument", tok)
    return float(max(values) if tok.value == "max" else min(values))


def _select(parser: ParserBase, tok: Token, *values: Value) -> Value:
    if len(values) not in (3, 4):
        parser.error("select() takes 3 or 4 arguments", tok)
    a = values[0]
    if len(values) == 3:
        return values[1] if a < 0 else values[2]
    return values[1] if a < 0 else (values[2] if a == 0 else values[3])


def _vnormalize(parser: ParserBase, tok: Token, a: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(a)
    if n == 0.0:  # POV-Ray 3.7: a warning, and the zero vector
        parser.warn("vnormalize() of a zero vector gives <0, 0, 0>", tok)
        return np.zeros(3)
    return a / n


def _vaxis_rotate(parser: ParserBase, tok: Token, a: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    if np.linalg.norm(axis) == 0.0:
        parser.error("vaxis_rotate() about a zero axis", tok)
    return axis_rotation(axis, angle)[:3, :3] @ a


def axis_rotation(axis: np.ndarray, degrees: float) -> np.ndarray:
    """4x4 matrix turning ``degrees`` about the unit ``axis`` (3,), as POV-Ray's ``vaxis_rotate``."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    t = np.radians(degrees)
    c, s = np.cos(t), np.sin(t)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    m = np.eye(4)
    m[:3, :3] = c * np.eye(3) + s * k + (1.0 - c) * np.outer(a, a)
    return m


def _seed(parser: ParserBase, tok: Token, a: float) -> float:
    """``seed(n)``: a new stream of POV-Ray's generator, numbered from 0."""
    if parser.rand_unknown is not None:  # a skipped construct may have made streams: the numbering is unknown
        return parser.rand_unknown
    parser.rand_streams.append(int(a) & 0xFFFFFFFF)  # C's (unsigned int)(int)n
    return float(len(parser.rand_streams) - 1)


def _rand(parser: ParserBase, tok: Token, a: float) -> float:
    """``rand(stream)``: POV-Ray's own linear congruential generator, so scenes place objects as POV-Ray does."""
    if parser.rand_unknown is not None:  # a skipped construct may have drawn from the streams
        return parser.rand_unknown
    streams = parser.rand_streams
    i = int(a)
    if not 0 <= i < len(streams):
        parser.error("rand() needs a stream made by seed()", tok)
    streams[i] = (streams[i] * 1812433253 + 12345) & 0xFFFFFFFF
    return streams[i] / 0xFFFFFFFF


# -- strings ----------------------------------------------------------------------------------------


def _string_result(parser: ParserBase, tok: Token, text: str) -> str:
    if len(text) > parser.max_string_length:
        parser.error(f"string longer than {parser.max_string_length} characters", tok)
    return text


def format_float(value: float, width: float, prec: float) -> str:
    """``str(value, width, prec)`` as POV-Ray writes it (a negative width pads with zeros)."""
    width = int(max(-1000.0, min(1000.0, width))) if math.isfinite(width) else 0
    prec = int(max(-1.0, min(60.0, prec))) if math.isfinite(prec) else 6
    if prec < 0:
        prec = 6
    text = f"{value:.{prec}f}"
    if width < 0:
        text = text.rjust(-width, "0") if value >= 0 else "-" + text[1:].rjust(-width - 1, "0")
    elif width > 0:
        text = text.rjust(width)
    return text


def _val(parser: ParserBase, tok: Token, s: str) -> float:
    try:
        return float(s.strip() or "0")
    except ValueError:
        parser.error(f'val(): "{s}" is not a number', tok)


def _vstr(parser: ParserBase, tok: Token, n: float, v: Value, sep: str, width: float, prec: float) -> str:
    v = parser.to_vector(v, max(1, min(5, int(n))), tok)
    return _string_result(parser, tok, sep.join(format_float(c, width, prec) for c in v))


def _substr(parser: ParserBase, tok: Token, s: str, p: float, n: float) -> str:
    p, n = int(p), int(n)
    if p < 1 or n < 0 or p - 1 + n > len(s):
        parser.error(f"substr(): position {p} and length {n} do not fit a string of {len(s)}", tok)
    return s[p - 1 : p - 1 + n]


# -- functions that read their own arguments ----------------------------------------------------


def _defined(parser: ParserBase, tok: Token):
    defined = parser.parse_defined(tok)
    return defined if type(defined) is Unknown else float(defined)


def _array_dimensions(parser: ParserBase, tok: Token) -> float:
    name = tok.value
    parser.expect_sym("(")
    at = parser.tok(expand=False)
    array = parser.lookup(at.value) if at.kind == ID else None
    if not isinstance(array, PovArray):
        parser.error(f"{name}() needs an array identifier", at)
    if name == "dimensions":
        parser.expect_sym(")")
        return float(len(array.dims))
    parser.expect_sym(",")
    d = parser.parse_int("the dimension")
    parser.expect_sym(")")
    if not 1 <= d <= len(array.dims):
        parser.error(f"dimension_size(): dimension {d} out of range 1..{len(array.dims)}", tok)
    return float(array.dims[d - 1])


def _file_exists(parser: ParserBase, tok: Token, s: str) -> float:
    return float(parser.resolve_include(s, tok.filename) is not None)


def _vturbulence(parser: ParserBase, tok: Token, lam: float, omega: float, octaves: float, p: np.ndarray):
    """``vturbulence()``: POV-Ray's noise, which polyprims does not reproduce; the value is Unknown."""
    parser.warn("vturbulence(): POV-Ray's noise is not computed by polyprims (objects that need it are skipped)", tok)
    return Unknown("vturbulence() (POV-Ray's noise)", tok.where())


def _bitwise(parser: ParserBase, tok: Token, *values: float) -> float:
    if not values:
        parser.error(f"{tok.value}() needs at least one argument", tok)
    result = int(values[0])
    for v in values[1:]:
        if tok.value == "bitwise_and":
            result &= int(v)
        elif tok.value == "bitwise_or":
            result |= int(v)
        else:
            result ^= int(v)
    return float(result)


def _math1(fn: Callable[[float], float]) -> Builtin:
    return Builtin("f", lambda parser, tok, a: float(fn(a)), math=True)


def _math2(fn: Callable[[float, float], float]) -> Builtin:
    return Builtin("ff", lambda parser, tok, a, b: float(fn(a, b)), math=True)


BUILTINS: dict[str, Builtin] = {
    **{name: _math1(fn) for name, fn in MATH1.items()},
    **{name: _math2(fn) for name, fn in MATH2.items()},
    "max": Builtin("f*", _min_max),
    "min": Builtin("f*", _min_max),
    "select": Builtin("fee*", _select),
    "vlength": Builtin("v", lambda parser, tok, a: float(np.linalg.norm(a))),
    "vdot": Builtin("vv", lambda parser, tok, a, b: float(a @ b)),
    "vcross": Builtin("vv", lambda parser, tok, a, b: np.cross(a, b).astype(np.float64)),
    "vnormalize": Builtin("v", _vnormalize),
    "vrotate": Builtin("vv", lambda parser, tok, a, b: rotation(b)[:3, :3] @ a),
    "vaxis_rotate": Builtin("vvf", _vaxis_rotate),
    "strlen": Builtin("s", lambda parser, tok, s: float(len(s))),
    "strcmp": Builtin("ss", lambda parser, tok, a, b: float((a > b) - (a < b))),
    "val": Builtin("s", _val),
    "asc": Builtin("s", lambda parser, tok, s: float(ord(s[0])) if s else 0.0),
    "concat": Builtin("s*", lambda parser, tok, *parts: _string_result(parser, tok, "".join(parts))),
    "str": Builtin("fff", lambda parser, tok, value, width, prec: format_float(value, width, prec)),
    "vstr": Builtin("fesff", _vstr),
    "chr": Builtin("f", lambda parser, tok, a: chr(int(a)) if 0 <= int(a) < 0x110000 else ""),
    "substr": Builtin("sff", _substr),
    "strupr": Builtin("s", lambda parser, tok, s: s.upper()),
    "strlwr": Builtin("s", lambda parser, tok, s: s.lower()),
    "seed": Builtin("f", _seed),
    "rand": Builtin("f", _rand),
    "defined": Builtin(None, _defined),
    "dimensions": Builtin(None, _array_dimensions),
    "dimension_size": Builtin(None, _array_dimensions),
    "file_exists": Builtin("s", _file_exists),
    "vturbulence": Builtin("fffv", _vturbulence),
    "sqr": Builtin("f", lambda parser, tok, a: a * a, math=True),
    "bitwise_and": Builtin("f*", _bitwise),
    "bitwise_or": Builtin("f*", _bitwise),
    "bitwise_xor": Builtin("f*", _bitwise),
    **{name: Builtin(None, handler) for name, handler in QUERIES.items()},
}
"""Every built-in function of SDL expressions, by name."""

STRING_FUNCTIONS = frozenset({"concat", "str", "chr", "substr", "strupr", "strlwr", "vstr"})
"""The built-ins whose value is a string."""
