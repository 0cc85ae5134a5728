"""Float, vector, colour and string expressions of POV-Ray's SDL, with POV-Ray's precedence and promotion.

As in POV-Ray, a bare float expression is additive (``+ -`` over ``* /`` over unary ``+ - !`` over
factors with ``.x``-style component access); relational (``< <= = != >= >``), logical (``& |``) and
conditional (``c ? a : b``) operators only appear inside parentheses. Values are Python floats,
float64 NumPy vectors of 2 to 5 components (colours are 5: r, g, b, filter, transmit) and strings. A
float meeting a vector is promoted to all components; a shorter vector is padded with zeros.
"""

import math

import numpy as np

from ..errors import PolyprimsError
from .lexer import EOF, ID, NUM, STR, SYM
from ..transforms import rotation
from .values import PovArray

__all__ = ["ExpressionParser", "CONSTANTS", "FUNCTIONS"]

EPSILON = 1e-10

CONSTANTS = {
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

_FLOAT1 = {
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
_FLOAT2 = {
    "atan2": math.atan2,
    "pow": math.pow,
    "mod": math.fmod,
    "div": lambda a, b: float(math.trunc(a / b)),
}
_COLOR_WORDS = {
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
}
_OTHER_FUNCS = {
    "max",
    "min",
    "select",
    "vlength",
    "vdot",
    "vcross",
    "vnormalize",
    "vrotate",
    "vaxis_rotate",
    "strlen",
    "strcmp",
    "val",
    "asc",
    "concat",
    "str",
    "chr",
    "substr",
    "strupr",
    "strlwr",
    "vstr",
    "seed",
    "rand",
    "defined",
    "dimensions",
    "dimension_size",
    "file_exists",
    "inside",
}
FUNCTIONS = set(_FLOAT1) | set(_FLOAT2) | _OTHER_FUNCS
_STRING_FUNCS = {"concat", "str", "chr", "substr", "strupr", "strlwr", "vstr"}
_COMPONENTS = {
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


def _promote(a, b):
    """Promote two float-or-vector values to a common shape (POV-Ray's Promote_Express)."""
    a_vec, b_vec = isinstance(a, np.ndarray), isinstance(b, np.ndarray)
    if not a_vec and not b_vec:
        return a, b
    if not a_vec:
        return np.full(len(b), a), b
    if not b_vec:
        return a, np.full(len(a), b)
    if len(a) < len(b):
        a = np.concatenate([a, np.zeros(len(b) - len(a))])
    elif len(b) < len(a):
        b = np.concatenate([b, np.zeros(len(a) - len(b))])
    return a, b


def _as_result(v):
    return float(v) if np.ndim(v) == 0 else np.asarray(v, dtype=np.float64)


class ExpressionParser:
    """Expression parsing; mixed into :class:`polyprims.pov.parser.Parser`."""

    # -- entry points -------------------------------------------------------------------------

    def parse_expression(self, first=None):
        """Full expression: ``c ? a : b`` over ``& |`` over relations over sums (as inside parentheses)."""
        cond = self._logical(first)
        if self.peek().is_sym("?"):
            q = self.tok()
            if not isinstance(cond, float):
                self.error("the condition of '?:' must be a float", q)
            a = self.parse_expression()
            self.expect_sym(":")
            b = self.parse_expression()
            return a if abs(cond) > EPSILON else b
        return cond

    def parse_float(self):
        """A float expression (POV-Ray's Parse_Float: a sum, no relations outside parentheses)."""
        tok = self.peek()
        value = self._additive()
        if not isinstance(value, float):
            self.error("expected a float, found a vector, colour or string expression", tok)
        return value

    def parse_int(self, what):
        tok = self.peek()
        value = self.parse_float()
        if not math.isfinite(value) or abs(value - round(value)) > 1e-9:
            self.error(f"{what} must be an integer, found {value:g}", tok)
        return int(round(value))

    def parse_vector(self, n=3, what="vector"):
        """A vector expression promoted to ``n`` components (a float fills all of them)."""
        tok = self.peek()
        value = self._additive()
        return self.to_vector(value, n, tok, what)

    def to_vector(self, value, n, tok, what="vector"):
        if isinstance(value, str):
            self.error(f"expected a {what}, found a string", tok)
        if isinstance(value, float):
            return np.full(n, value)
        if len(value) > n:
            self.error(f"expected a {what} of {n} components, found {len(value)}", tok)
        if len(value) < n:
            value = np.concatenate([value, np.zeros(n - len(value))])
        return value

    def parse_string(self):
        """A string: a literal, a string function, or an identifier holding a string."""
        tok = self.tok()
        if tok.kind == STR:
            return tok.value
        if tok.kind == ID:
            value = self._identifier_value(tok) if self.is_declared(tok.value) else None
            if isinstance(value, str):
                return value
            if value is None and tok.value in _STRING_FUNCS:
                return self._call(tok)
            if tok.value == "input_file_name":
                return self.main_name
        self.error(f"expected a string, found {tok.describe()}", tok)

    def starts_string(self, tok):
        if tok.kind == STR:
            return True
        if tok.kind != ID:
            return False
        if self.is_declared(tok.value):
            return isinstance(self.lookup(tok.value), str)
        return tok.value in _STRING_FUNCS or tok.value == "input_file_name"

    def starts_expression(self, tok):
        """True if ``tok`` can begin a float/vector/colour expression."""
        if tok.kind == NUM:
            return True
        if tok.kind == SYM:
            return tok.value in ("(", "<", "+", "-", "!")
        if tok.kind != ID:
            return False
        if self.is_declared(tok.value):
            return isinstance(self.lookup(tok.value), (float, np.ndarray, PovArray))
        return tok.value in CONSTANTS or tok.value in FUNCTIONS or tok.value in _COLOR_WORDS

    # -- precedence levels ----------------------------------------------------------------------

    def _logical(self, first=None):
        left = self._relation(first)
        while True:
            t = self.peek()
            if not (t.is_sym("&") or t.is_sym("|")):
                return left
            self.tok()
            right = self._relation()
            left, right = self._numeric_pair(left, right, t)
            a, b = np.abs(left) > EPSILON, np.abs(right) > EPSILON
            left = (
                _as_result((a & b) if t.value == "&" else (a | b)).astype(np.float64)
                if isinstance(left, np.ndarray)
                else float((a & b) if t.value == "&" else (a | b))
            )

    def _relation(self, first=None):
        left = self._additive(first)
        while True:
            t = self.peek()
            if not (t.kind == SYM and t.value in ("<", "<=", "=", "!=", ">=", ">")):
                return left
            self.tok()
            right = self._additive()
            if isinstance(left, str) and isinstance(right, str):
                c = (left > right) - (left < right)
                left = float({"<": c < 0, "<=": c <= 0, "=": c == 0, "!=": c != 0, ">=": c >= 0, ">": c > 0}[t.value])
                continue
            a, b = self._numeric_pair(left, right, t)
            with np.errstate(invalid="ignore"):
                r = {
                    "<": lambda: a < b,
                    "<=": lambda: a <= b,
                    "=": lambda: np.abs(a - b) < EPSILON,
                    "!=": lambda: np.abs(a - b) >= EPSILON,
                    ">=": lambda: a >= b,
                    ">": lambda: a > b,
                }[t.value]()
            left = np.asarray(r, dtype=np.float64) if isinstance(a, np.ndarray) else float(r)

    def _numeric_pair(self, a, b, tok):
        if isinstance(a, str) or isinstance(b, str):
            self.error(f"operator '{tok.value}' cannot take a string here", tok)
        return _promote(a, b)

    def _additive(self, first=None):
        left = self._term(first)
        while True:
            t = self.peek()
            if not (t.is_sym("+") or t.is_sym("-")):
                return left
            self.tok()
            right = self._term()
            a, b = self._numeric_pair(left, right, t)
            left = _as_result(a + b if t.value == "+" else a - b)

    def _term(self, first=None):
        left = self._unary(first)
        while True:
            t = self.peek()
            if not (t.is_sym("*") or t.is_sym("/")):
                return left
            self.tok()
            right = self._unary()
            a, b = self._numeric_pair(left, right, t)
            if t.value == "*":
                with np.errstate(over="ignore", invalid="ignore"):
                    left = _as_result(np.multiply(a, b))
            else:
                if np.any(np.asarray(b) == 0.0):
                    self.warn("division by zero", t)
                with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                    left = _as_result(np.where(np.asarray(b) == 0.0, np.inf, np.divide(a, np.where(b == 0.0, 1.0, b))))

    def _unary(self, first=None):
        if first is not None:
            return self._postfix(first)
        t = self.tok()
        if t.is_sym("-") or t.is_sym("+") or t.is_sym("!"):
            value = self._unary()
            if isinstance(value, str):
                self.error(f"operator '{t.value}' cannot take a string", t)
            if t.value == "-":
                return _as_result(-np.asarray(value)) if isinstance(value, np.ndarray) else -value
            if t.value == "!":
                return (
                    _as_result((np.abs(value) <= EPSILON).astype(np.float64))
                    if isinstance(value, np.ndarray)
                    else float(abs(value) <= EPSILON)
                )
            return value
        self.unget(t)
        return self._postfix(self._primary())

    def _postfix(self, value):
        while self.peek().is_sym("."):
            dot = self.tok()
            name = self.tok(expand=False)
            if not isinstance(value, np.ndarray):
                self.error("'.' component access needs a vector or colour", dot)
            if name.is_id("gray") or name.is_id("grey"):
                v = np.concatenate([value, np.zeros(3)])
                value = float(0.297 * v[0] + 0.589 * v[1] + 0.114 * v[2])
                continue
            if name.kind != ID or name.value not in _COMPONENTS:
                self.error(f"unknown vector component {name.describe()}", name)
            index = _COMPONENTS[name.value]
            if name.value == "t" and len(value) == 5:
                index = 4
            if index >= len(value):
                self.error(f"'.{name.value}' needs a vector of at least {index + 1} components", name)
            value = float(value[index])
        return value

    # -- factors --------------------------------------------------------------------------------

    def _primary(self):
        t = self.tok()
        if t.kind == NUM:
            return t.value
        if t.kind == STR:
            return t.value
        if t.is_sym("("):
            value = self.parse_expression()
            self.expect_sym(")")
            return value
        if t.is_sym("<"):
            return self._vector_literal(t)
        if t.kind == ID:
            if self.is_declared(t.value):
                value = self._identifier_value(t)
                if isinstance(value, (float, str)):
                    return value
                if isinstance(value, np.ndarray):
                    return value.copy()
                self.error(f"'{t.value}' is {_describe(value)}, not a float, vector, colour or string", t)
            if t.value in _COLOR_WORDS:
                self.unget(t)
                return self.parse_color()
            if t.value in CONSTANTS:
                value = CONSTANTS[t.value]
                return value.copy() if isinstance(value, np.ndarray) else value
            if t.value == "version":
                return float(self.version)
            if t.value == "input_file_name":
                return self.main_name
            if t.value in FUNCTIONS:
                return self._call(t)
            if t.value in self.reserved_words:
                self.error(f"expected an expression, found keyword '{t.value}'", t)
            self.error(f"undeclared identifier '{t.value}'", t)
        if t.kind == EOF:
            self.error("unexpected end of file in an expression", t)
        self.error(f"expected an expression, found {t.describe()}", t)

    def float_list(self, open_tok, unterminated):
        """Floats up to and including the closing ``>`` (commas optional); ``unterminated`` is the EOF error."""
        values = []
        while True:
            t = self.peek()
            if t.is_sym(">"):
                self.tok()
                return values
            if t.kind == EOF:
                self.error(unterminated, open_tok)
            values.append(self.parse_float())
            if self.peek().is_sym(","):
                self.tok()

    def _vector_literal(self, open_tok):
        values = self.float_list(open_tok, "unterminated vector '<'")
        if not 2 <= len(values) <= 5:
            self.error(f"a vector needs 2 to 5 components, found {len(values)}", open_tok)
        return np.array(values, dtype=np.float64)

    def _identifier_value(self, tok):
        """The value of a declared identifier, with array subscripts ``[i]`` applied."""
        value = self.lookup(tok.value)
        if isinstance(value, PovArray):
            indices = []
            while self._raw_next_is_sym("["):
                self.tok()
                indices.append(self.parse_int("an array index"))
                self.expect_sym("]")
            if not indices:
                return value
            try:
                element = value.data[value.flat_index(indices)]
            except IndexError as exc:
                self.error(f"{tok.value}: {exc}", tok)
            if element is None:
                self.error(f"array element {tok.value}{''.join(f'[{i}]' for i in indices)} is not initialised", tok)
            return element
        return value

    def parse_color(self):
        """A colour: ``color``/``rgb``/``rgbf``/``rgbt``/``rgbft``/``red``... items or a colour expression."""
        c = np.zeros(5)
        have = False
        while True:
            t = self.peek()
            if t.kind == ID and not self.is_declared(t.value) and t.value in _COLOR_WORDS:
                self.tok()
                w = t.value
                if w in ("color", "colour"):
                    continue
                if w in ("red", "green", "blue", "filter", "transmit"):
                    c[_COMPONENTS[w]] = self.parse_float()
                else:
                    srgb = w.startswith("s")
                    w = w[1:] if srgb else w
                    n = {"rgb": 3, "rgbf": 4, "rgbt": 4, "rgbft": 5}[w]
                    v = self.parse_vector(n, "colour")
                    if srgb:
                        rgb = v[:3]
                        linear = np.where(rgb <= 0.04045, rgb / 12.92, ((np.abs(rgb) + 0.055) / 1.055) ** 2.4)
                        v = np.concatenate([linear, v[3:]])
                    c[:3] = v[:3]
                    if w == "rgbf":
                        c[3] = v[3]
                    elif w == "rgbt":
                        c[4] = v[3]
                    elif w == "rgbft":
                        c[3:] = v[3:]
                have = True
            elif not have and self.starts_expression(t):
                value = self._additive()
                c = self.to_vector(value, 5, t, "colour")
                have = True
            else:
                if not have:
                    self.error(f"expected a colour, found {t.describe()}", t)
                return c

    # -- built-in functions -------------------------------------------------------------------

    max_string_length = 1_000_000

    def _string_result(self, text, tok):
        if len(text) > self.max_string_length:
            self.error(f"string longer than {self.max_string_length} characters", tok)
        return text

    def _args(self, name_tok, kinds):
        """Parse ``(a, b, ...)``; ``kinds`` has one letter per argument: 'f' float, 'v' vector, 's' string,
        'e' any expression; a trailing '*' lets the letter before it repeat (any number of times).
        """
        variadic = kinds.endswith("*")
        fixed = kinds.rstrip("*")
        self.expect_sym("(")
        values = []
        if self.peek().is_sym(")"):
            t = self.tok()
        else:
            while True:
                if len(values) < len(fixed):
                    kind = fixed[len(values)]
                elif variadic:
                    kind = fixed[-1]
                else:
                    self.error(f"too many arguments for {name_tok.value}()", self.peek())
                arg_tok = self.peek()
                if kind == "s":
                    values.append(self.parse_string())
                else:
                    value = self.parse_expression()
                    if kind == "f" and not isinstance(value, float):
                        self.error(f"{name_tok.value}() needs a float here", arg_tok)
                    if kind == "v":
                        value = self.to_vector(value, 3, arg_tok)
                    values.append(value)
                t = self.tok()
                if t.is_sym(")"):
                    break
                if not t.is_sym(","):
                    self.error(f"expected ',' or ')' in {name_tok.value}(), found {t.describe()}", t)
        needed = len(fixed) - (1 if variadic else 0)
        if len(values) < needed:
            self.error(f"too few arguments for {name_tok.value}()", t)
        return values

    def _call(self, t):
        name = t.value
        try:
            return self._call_inner(t, name)
        except PolyprimsError:
            raise
        except OverflowError as exc:
            if name in _FLOAT1 or name in _FLOAT2:
                self.warn(f"{name}(): overflow, the result is infinite", t)
                return math.inf
            self.error(f"{name}(): {exc}", t)
        except (ValueError, ZeroDivisionError) as exc:
            if name in _FLOAT1 or name in _FLOAT2:  # as C and POV-Ray: a domain error gives NaN
                self.warn(f"{name}(): {exc}; the result is NaN", t)
                return math.nan
            self.error(f"{name}(): {exc}", t)

    def _call_inner(self, t, name):
        if name in _FLOAT1:
            (a,) = self._args(t, "f")
            return float(_FLOAT1[name](a))
        if name in _FLOAT2:
            a, b = self._args(t, "ff")
            return float(_FLOAT2[name](a, b))
        if name in ("max", "min"):
            values = self._args(t, "f*")
            if not values:
                self.error(f"{name}() needs at least one argument", t)
            return float(max(values) if name == "max" else min(values))
        if name == "select":
            values = self._args(t, "fee*")
            if len(values) not in (3, 4):
                self.error("select() takes 3 or 4 arguments", t)
            a = values[0]
            if len(values) == 3:
                return values[1] if a < 0 else values[2]
            return values[1] if a < 0 else (values[2] if a == 0 else values[3])
        if name == "vlength":
            (a,) = self._args(t, "v")
            return float(np.linalg.norm(a))
        if name == "vdot":
            a, b = self._args(t, "vv")
            return float(a @ b)
        if name == "vcross":
            a, b = self._args(t, "vv")
            return np.cross(a, b).astype(np.float64)
        if name == "vnormalize":
            (a,) = self._args(t, "v")
            n = np.linalg.norm(a)
            if n == 0.0:
                self.error("vnormalize() of a zero vector", t)
            return a / n
        if name == "vrotate":
            a, b = self._args(t, "vv")
            return rotation(b)[:3, :3] @ a
        if name == "vaxis_rotate":
            a, axis, angle = self._args(t, "vvf")
            if np.linalg.norm(axis) == 0.0:
                self.error("vaxis_rotate() about a zero axis", t)
            return axis_rotation(axis, angle)[:3, :3] @ a
        if name == "strlen":
            (s,) = self._args(t, "s")
            return float(len(s))
        if name == "strcmp":
            a, b = self._args(t, "ss")
            return float((a > b) - (a < b))
        if name == "val":
            (s,) = self._args(t, "s")
            try:
                return float(s.strip() or "0")
            except ValueError:
                self.error(f'val(): "{s}" is not a number', t)
        if name == "asc":
            (s,) = self._args(t, "s")
            return float(ord(s[0])) if s else 0.0
        if name == "concat":
            return self._string_result("".join(self._args(t, "s*")), t)
        if name == "str":
            value, width, prec = self._args(t, "fff")
            return _format_float(value, width, prec)
        if name == "vstr":
            n, v, sep, width, prec = self._args(t, "fesff")
            v = self.to_vector(v, max(1, min(5, int(n))), t)
            return self._string_result(sep.join(_format_float(c, width, prec) for c in v), t)
        if name == "chr":
            (a,) = self._args(t, "f")
            return chr(int(a)) if 0 <= int(a) < 0x110000 else ""
        if name == "substr":
            s, p, n = self._args(t, "sff")
            p, n = int(p), int(n)
            if p < 1 or n < 0 or p - 1 + n > len(s):
                self.error(f"substr(): position {p} and length {n} do not fit a string of {len(s)}", t)
            return s[p - 1 : p - 1 + n]
        if name in ("strupr", "strlwr"):
            (s,) = self._args(t, "s")
            return s.upper() if name == "strupr" else s.lower()
        if name == "seed":
            (a,) = self._args(t, "f")
            self.rand_streams.append(np.random.default_rng(abs(int(a))))
            return float(len(self.rand_streams) - 1)
        if name == "rand":
            (a,) = self._args(t, "f")
            i = int(a)
            if not 0 <= i < len(self.rand_streams):
                self.error("rand() needs a stream made by seed()", t)
            return float(self.rand_streams[i].random())
        if name == "defined":
            return float(self._parse_defined(t))
        if name in ("dimensions", "dimension_size"):
            self.expect_sym("(")
            at = self.tok(expand=False)
            array = self.lookup(at.value) if at.kind == ID else None
            if not isinstance(array, PovArray):
                self.error(f"{name}() needs an array identifier", at)
            if name == "dimensions":
                self.expect_sym(")")
                return float(len(array.dims))
            self.expect_sym(",")
            d = self.parse_int("the dimension")
            self.expect_sym(")")
            if not 1 <= d <= len(array.dims):
                self.error(f"dimension_size(): dimension {d} out of range 1..{len(array.dims)}", t)
            return float(array.dims[d - 1])
        if name == "file_exists":
            (s,) = self._args(t, "s")
            return float(self._resolve_include(s, self.frames[-1].name) is not None)
        if name == "inside":
            return self._inside_call(t)
        self.error(f"function {name}() is not supported", t)


def axis_rotation(axis, degrees):
    """4x4 matrix turning ``degrees`` about the unit ``axis`` (3,), as POV-Ray's ``vaxis_rotate``."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    t = np.radians(degrees)
    c, s = np.cos(t), np.sin(t)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    m = np.eye(4)
    m[:3, :3] = c * np.eye(3) + s * k + (1.0 - c) * np.outer(a, a)
    return m


def _format_float(value, width, prec):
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


def _describe(value):
    kind = type(value).__name__
    return {
        "PovArray": "an array",
        "TransformValue": "a transform",
        "Pigment": "a pigment",
        "Texture": "a texture",
        "Opaque": f"a {getattr(value, 'kind', 'declared item')}",
        "SkippedObject": "an object",
        "MacroDef": "a macro",
    }.get(kind, "an object")
