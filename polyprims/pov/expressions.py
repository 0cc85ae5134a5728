"""Float, vector, colour and string expressions of POV-Ray's SDL, with POV-Ray's precedence and promotion.

As in POV-Ray, a bare float expression is additive (``+ -`` over ``* /`` over unary ``+ - !`` over
factors with ``.x``-style component access); relational (``< <= = != >= >``), logical (``& |``) and
conditional (``c ? a : b``) operators only appear inside parentheses. Values are Python floats,
float64 NumPy vectors of 2 to 5 components (colours are 5: r, g, b, filter, transmit) and strings. A
float meeting a vector is promoted to all components; a shorter vector is padded with zeros.
"""

import math

import numpy as np

from ..errors import PovSyntaxError
from .builtins import BUILTINS, COMPONENTS, CONSTANTS, STRING_FUNCTIONS, call_builtin
from .contract import ParserBase, Value
from .lexer import EOF, ID, NUM, STR, SYM, Token
from .functions import call_function
from .splines import call_spline
from .values import FunctionValue, PovArray, SplineValue, Unknown

__all__ = ["ExpressionParser", "CONSTANTS", "FUNCTIONS", "UnknownValueError"]


class UnknownValueError(PovSyntaxError):
    """A value polyprims cannot compute (an :class:`~polyprims.pov.values.Unknown`) is needed here."""

    def __init__(self, message, filename=None, line=0, col=0, *, unknown=None):
        super().__init__(message, filename, line, col)
        self.unknown = unknown

    def __reduce__(self):
        """Pickle as a plain PovSyntaxError (the Unknown stays behind)."""
        return (PovSyntaxError, (self.message, self.filename, self.line, self.col))


EPSILON = 1e-10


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
FUNCTIONS = frozenset(BUILTINS)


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


_PRECEDENCE = {"&": 1, "|": 1, "<": 2, "<=": 2, "=": 2, "!=": 2, ">=": 2, ">": 2, "+": 3, "-": 3, "*": 4, "/": 4}
_RELATIONS = {
    "<": np.less,
    "<=": np.less_equal,
    "=": lambda a, b: np.abs(a - b) < EPSILON,
    "!=": lambda a, b: np.abs(a - b) >= EPSILON,
    ">=": np.greater_equal,
    ">": np.greater,
}


class ExpressionParser(ParserBase):
    """Expression parsing; mixed into :class:`polyprims.pov.parser.Parser` (see :mod:`polyprims.pov.contract`)."""

    max_string_length = 1_000_000

    # -- entry points -------------------------------------------------------------------------

    def parse_expression(self, first: Value = None) -> Value:
        """Read a full expression: ``c ? a : b`` over ``& |`` over relations over sums (as inside parentheses)."""
        cond = self._logical(first)
        if self.peek().sym == "?":
            q = self.tok()
            if type(cond) is not Unknown and not isinstance(cond, float):
                self.error("the condition of '?:' must be a float", q)
            a = self.parse_expression()
            self.expect_sym(":")
            b = self.parse_expression()
            if isinstance(cond, Unknown):
                return cond
            return a if abs(cond) > EPSILON else b
        return cond

    def parse_float(self) -> float:
        """Read a float expression (POV-Ray's Parse_Float: a sum, no relations outside parentheses)."""
        tok = self.peek()
        value = self.parse_sum()
        if type(value) is not float:
            self.need_known(value, tok)
            self.error("expected a float, found a vector, colour or string expression", tok)
        return value

    def parse_int(self, what: str) -> int:
        """Read a float expression that must be an integer; ``what`` names it in the error."""
        tok = self.peek()
        value = self.parse_float()
        if not math.isfinite(value) or abs(value - round(value)) > 1e-9:
            self.error(f"{what} must be an integer, found {value:g}", tok)
        return int(round(value))

    def parse_index(self, what: str) -> int:
        """Read a float and truncate it to an integer, as POV-Ray reads array subscripts and sizes."""
        tok = self.peek()
        value = self.parse_float()
        if not math.isfinite(value) or value < -EPSILON:
            self.error(f"{what} must not be negative, found {value:g}", tok)
        return int(value + EPSILON)

    def parse_vector(self, n: int = 3, what: str = "vector") -> np.ndarray:
        """Read a vector expression promoted to ``n`` components (a float fills all of them)."""
        tok = self.peek()
        value = self.parse_sum()
        return self.to_vector(value, n, tok, what)

    def to_vector(self, value: Value, n: int, tok: Token, what: str = "vector") -> np.ndarray:
        """Promote a float or vector ``value`` to ``n`` components (zeros pad a shorter vector)."""
        if type(value) is float:
            return np.full(n, value)
        if not isinstance(value, np.ndarray):
            self.need_known(value, tok)
            self.error(f"expected a {what}, found {_describe(value)}", tok)
        if len(value) > n:
            self.error(f"expected a {what} of {n} components, found {len(value)}", tok)
        if len(value) < n:
            value = np.concatenate([value, np.zeros(n - len(value))])
        return value

    def need_known(self, value: Value, tok: Token) -> None:
        """Raise :class:`UnknownValueError` (located) if ``value`` is Unknown (something needs its value).

        Inside an object, the object parser turns it into a skipped object; elsewhere it is the error.
        """
        if type(value) is Unknown:
            message = f"this value depends on {value.describe()}, which polyprims cannot compute{self.macro_context()}"
            raise UnknownValueError(message, tok.filename, tok.line, tok.col, unknown=value)

    def parse_string(self) -> str:
        """Read a string: a literal, a string function, or an identifier holding a string."""
        tok = self.tok()
        if tok.kind == STR:
            return tok.value
        if tok.kind == ID:
            value = self.identifier_value(tok) if self.is_declared(tok.value) else None
            if isinstance(value, str):
                return value
            if value is None and tok.value in STRING_FUNCTIONS:
                return call_builtin(self, tok)
            if tok.value == "input_file_name":
                return self.main_name
        self.error(f"expected a string, found {tok.describe()}", tok)

    def starts_string(self, tok: Token) -> bool:
        """Tell whether ``tok`` can begin a string expression."""
        if tok.kind == STR:
            return True
        if tok.kind != ID:
            return False
        if self.is_declared(tok.value):
            return isinstance(self.lookup(tok.value), str)
        return tok.value in STRING_FUNCTIONS or tok.value == "input_file_name"

    def starts_expression(self, tok: Token) -> bool:
        """Tell whether ``tok`` can begin a float/vector/colour expression."""
        if tok.kind == NUM:
            return True
        if tok.kind == SYM:
            return tok.value in ("(", "<", "+", "-", "!")
        if tok.kind != ID:
            return False
        if self.is_declared(tok.value):
            return isinstance(
                self.lookup(tok.value), (float, np.ndarray, PovArray, FunctionValue, SplineValue, Unknown)
            )
        return tok.value in CONSTANTS or tok.value in FUNCTIONS or tok.value in _COLOR_WORDS

    # -- precedence levels ----------------------------------------------------------------------

    def _logical(self, first=None):
        return self._binary(1, first)

    def parse_sum(self, first: Value = None) -> Value:
        """Read a sum, POV-Ray's bare expression level (no relations outside parentheses)."""
        return self._binary(3, first)

    def _binary(self, level, first=None):
        """Operators of precedence ``level`` and above, by precedence climbing (one look at each operator)."""
        left = self._unary(first)
        while True:
            t = self.peek()
            prec = _PRECEDENCE.get(t.sym)
            if prec is None or prec < level:
                return left
            self.tok()
            right = self._binary(prec + 1)
            op = t.sym
            if type(left) is float and type(right) is float:
                if op == "+":
                    left = left + right
                    continue
                if op == "-":
                    left = left - right
                    continue
                if op == "*":
                    left = left * right
                    continue
                if op == "/" and right != 0.0:
                    left = left / right
                    continue
            if prec == 1:
                left = self._logic(t, left, right)
            elif prec == 2:
                left = self._compare(t, left, right)
            else:
                left = self._arithmetic(t, left, right)

    def _logic(self, t, left, right):
        if type(left) is float and type(right) is float:
            a, b = abs(left) > EPSILON, abs(right) > EPSILON
            return float((a and b) if t.sym == "&" else (a or b))
        left, right = self._numeric_pair(left, right, t)
        if type(left) is Unknown:
            return left
        a, b = np.abs(left) > EPSILON, np.abs(right) > EPSILON
        return _as_result(((a & b) if t.sym == "&" else (a | b)).astype(np.float64))

    def _compare(self, t, left, right):
        op = t.sym
        if isinstance(left, str) and isinstance(right, str):
            c = (left > right) - (left < right)
            return float({"<": c < 0, "<=": c <= 0, "=": c == 0, "!=": c != 0, ">=": c >= 0, ">": c > 0}[op])
        a, b = self._numeric_pair(left, right, t)
        if type(a) is Unknown:
            return a
        r = _RELATIONS[op](a, b)
        return np.asarray(r, dtype=np.float64) if isinstance(a, np.ndarray) else float(r)

    def _arithmetic(self, t, left, right):
        op = t.sym
        if type(left) is np.ndarray and type(right) is np.ndarray and len(left) == len(right) and op != "/":
            return left + right if op == "+" else (left - right if op == "-" else left * right)
        a, b = self._numeric_pair(left, right, t)
        if type(a) is Unknown:
            return a
        if op == "+":
            return _as_result(a + b)
        if op == "-":
            return _as_result(a - b)
        if op == "*":
            return _as_result(np.multiply(a, b))
        if np.any(np.asarray(b) == 0.0):
            self.warn("division by zero", t)
        return _as_result(np.where(np.asarray(b) == 0.0, np.inf, np.divide(a, np.where(b == 0.0, 1.0, b))))

    def _numeric_pair(self, a, b, tok):
        """Promote two operands to a common shape; an Unknown operand makes both that Unknown."""
        if type(a) is Unknown or type(b) is Unknown:
            u = a if type(a) is Unknown else b
            if isinstance(a, str) or isinstance(b, str):
                self.error(f"operator '{tok.value}' cannot take a string here", tok)
            return u, u
        if not isinstance(a, (float, np.ndarray)) or not isinstance(b, (float, np.ndarray)):
            if isinstance(a, str) or isinstance(b, str):
                self.error(f"operator '{tok.value}' cannot take a string here", tok)
            bad = a if not isinstance(a, (float, np.ndarray)) else b
            self.error(f"operator '{tok.value}' cannot take {_describe(bad)}", tok)
        return _promote(a, b)

    def _unary(self, first=None):
        if first is not None:
            return self._postfix(first) if self.peek().sym == "." else first
        t = self.tok()
        op = t.sym
        if op == "-" or op == "+" or op == "!":
            value = self._unary()
            if type(value) is float:
                return -value if op == "-" else (value if op == "+" else float(abs(value) <= EPSILON))
            if isinstance(value, str):
                self.error(f"operator '{t.value}' cannot take a string", t)
            if type(value) is Unknown or op == "+":
                return value
            if not isinstance(value, np.ndarray):
                self.error(f"operator '{t.value}' cannot take {_describe(value)}", t)
            if op == "-":
                return -value
            return (np.abs(value) <= EPSILON).astype(np.float64)
        if t.kind == NUM:
            return t.value
        if t.kind == ID:  # the common case, without the detour through _primary
            value = self.lookup(t.value)
            if type(value) is float:
                return value if self.peek().sym != "." else self._postfix(value)
            if type(value) is np.ndarray and not self.next_is_sym("["):
                return value.copy() if self.peek().sym != "." else self._postfix(value)
            value = self._identifier_primary(t)
        else:
            self.unget(t)
            value = self._primary()
        return self._postfix(value) if self.peek().sym == "." else value

    def _postfix(self, value):
        while self.peek().sym == ".":
            dot = self.tok()
            name = self.tok(expand=False)
            if type(value) is Unknown:
                continue
            if not isinstance(value, np.ndarray):
                self.error("'.' component access needs a vector or colour", dot)
            if name.is_id("gray") or name.is_id("grey"):
                v = np.concatenate([value, np.zeros(3)])
                value = float(0.297 * v[0] + 0.589 * v[1] + 0.114 * v[2])
                continue
            if name.kind != ID or name.value not in COMPONENTS:
                self.error(f"unknown vector component {name.describe()}", name)
            index = COMPONENTS[name.value]
            if name.value == "t" and len(value) == 5:
                index = 4
            if index >= len(value):
                self.error(f"'.{name.value}' needs a vector of at least {index + 1} components", name)
            value = float(value[index])
        return value

    # -- factors --------------------------------------------------------------------------------

    def _primary(self):
        t = self.tok()
        if t.kind == NUM or t.kind == STR:
            return t.value
        if t.is_sym("("):
            value = self.parse_expression()
            self.expect_sym(")")
            return value
        if t.is_sym("<"):
            return self._vector_literal(t)
        if t.kind == ID:
            return self._identifier_primary(t)
        if t.kind == EOF:
            self.error("unexpected end of file in an expression", t)
        self.error(f"expected an expression, found {t.describe()}", t)

    def _identifier_primary(self, t):
        """Return the value of an identifier starting a factor: declared, a colour, a constant or a built-in call."""
        value = self.lookup(t.value)
        if value is not None:
            if type(value) is PovArray:
                value = self.identifier_value(t)
            if type(value) is float or type(value) is str or type(value) is Unknown:
                return value
            if type(value) is np.ndarray:
                return value.copy()
            return self.value_of_identifier(value, t)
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
            return call_builtin(self, t)
        if t.value in self.reserved_words:
            self.error(f"expected an expression, found keyword '{t.value}'", t)
        self.error(f"undeclared identifier '{t.value}'", t)

    def value_of_identifier(self, value: Value, t: Token) -> Value:
        """Return what a declared identifier holding ``value`` (not a float, vector or string) gives in an expression.

        A function or spline is called (``F(x, y, z)``, ``S(t)``); anything else is an error.
        """
        if type(value) is FunctionValue:
            return call_function(self, value, t)
        if type(value) is SplineValue:
            return call_spline(self, value, t)
        self.error(f"'{t.value}' is {_describe(value)}, not a float, vector, colour or string", t)

    def float_list(self, open_tok: Token, unterminated: str) -> list:
        """Read floats up to and including the closing ``>`` (commas optional); ``unterminated``: the EOF error.

        An element may be :class:`~polyprims.pov.values.Unknown`; the caller decides what that means.
        """
        values: list = []
        while True:
            t = self.peek()
            if t.sym == ">":
                self.tok()
                return values
            if t.kind == EOF:
                self.error(unterminated, open_tok)
            value = self.parse_sum()
            if type(value) is not float and type(value) is not Unknown:
                self.error("expected a float, found a vector, colour or string expression", t)
            values.append(value)
            if self.peek().sym == ",":
                self.tok()

    def _vector_literal(self, open_tok):
        values = self.float_list(open_tok, "unterminated vector '<'")
        if not 2 <= len(values) <= 5:
            self.error(f"a vector needs 2 to 5 components, found {len(values)}", open_tok)
        for v in values:
            if type(v) is Unknown:
                return v
        return np.array(values, dtype=np.float64)

    def identifier_value(self, tok: Token) -> Value:
        """Return the value of a declared identifier, with array subscripts ``[i]`` read and applied."""
        value = self.lookup(tok.value)
        if isinstance(value, PovArray):
            indices = []
            while self.next_is_sym("["):
                self.tok()
                indices.append(self.parse_index("an array index"))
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

    def parse_color(self) -> np.ndarray:
        """Read a colour: ``color``/``rgb``/``rgbf``/``rgbt``/``rgbft``/``red``... items or a colour expression."""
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
                    c[COMPONENTS[w]] = self.parse_float()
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
                value = self.parse_sum()
                c = self.to_vector(value, 5, t, "colour")
                have = True
            else:
                if not have:
                    self.error(f"expected a colour, found {t.describe()}", t)
                return c


def _describe(value):
    """Return what an error message calls ``value`` ("a string", "a transform"...)."""
    kind = type(value).__name__
    return {
        "str": "a string",
        "float": "a float",
        "ndarray": "a vector",
        "FunctionValue": "a function",
        "SplineValue": "a spline",
        "PovArray": "an array",
        "TransformValue": "a transform",
        "Pigment": "a pigment",
        "Texture": "a texture",
        "Opaque": f"a {getattr(value, 'kind', 'declared item')}",
        "SkippedObject": "an object",
        "MacroDef": "a macro",
    }.get(kind, "an object")
