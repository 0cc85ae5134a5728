"""POV-Ray's float-function language: ``function { }`` definitions, compiled once, and their calls.

A ``function [(a, b, ...)] { expression }`` is read with POV-Ray 3.7's function grammar (its
precedence, lowest first: ``|``, ``&``, comparisons, ``+ -``, ``* /``, unary ``+ -``; no ``?:``, no
``!``; ``select()`` instead) into nested Python closures over a list of argument values. Declared
floats are constants taken when the function is defined, as in POV-Ray; parameters default to
``x, y, z``. The built-ins are those of POV-Ray's function VM (``sin`` ... ``atan2``, ``pow``, ``mod``,
``div``, ``min``, ``max``, ``select``, ``sum``, ``prod``, ``sqr``...), with IEEE results where C's
library gives them (a division by zero is infinite, ``ln(0)`` is -inf, ``sqrt(-1)`` is NaN: POV-Ray
3.7's VM reports nothing there either). User functions call user functions; vector functions
(``function { transform { } }``, ``function { spline { } }``) give components with ``.x`` etc.

The renderer's own functions (the ``internal(n)`` ``f_*`` of ``functions.inc``, ``pigment`` and
``pattern`` functions) are not evaluated: a call gives an :class:`~polyprims.pov.values.Unknown`,
which only an object or a condition that needs it turns into an error.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .builtins import COMPONENTS, CONSTANTS
from .contract import ParserBase
from .lexer import EOF, ID, NUM, Token
from .splines import parse_spline, spline_value
from .values import FunctionValue, SplineValue, TransformValue, Unknown

__all__ = ["parse_function", "call_function", "evaluate", "MAX_PARAMETERS"]

MAX_PARAMETERS = 56  # POV-Ray's MAX_PARAMETER_LIST

Code = Callable[[list], float]  # (numpy's math returns its own float64: a float too)

_MATH1: dict[str, Callable] = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "asin": np.arcsin,
    "acos": np.arccos,
    "atan": np.arctan,
    "sinh": np.sinh,
    "cosh": np.cosh,
    "tanh": np.tanh,
    "asinh": np.arcsinh,
    "acosh": np.arccosh,
    "atanh": np.arctanh,
    "abs": abs,
    "int": np.trunc,
    "floor": np.floor,
    "ceil": np.ceil,
    "sqrt": np.sqrt,
    "exp": np.exp,
    "ln": np.log,
    "log": np.log10,
    "radians": lambda a: a * (math.pi / 180.0),
    "degrees": lambda a: a * (180.0 / math.pi),
}
_MATH2: dict[str, Callable] = {
    "atan2": np.arctan2,
    "pow": np.power,
    "mod": np.fmod,
    "div": lambda a, b: np.trunc(np.divide(a, b)),
}
_RELATIONS: dict[str, Callable[[float, float], bool]] = {
    "=": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
}


class _UnknownResult(Exception):
    """Raised inside an evaluation that reaches a function polyprims does not compute."""

    def __init__(self, unknown):
        super().__init__(unknown.reason)
        self.unknown = unknown


# -- definitions --------------------------------------------------------------------------------------


def parse_function(parser: ParserBase, tok: Token, name: str | None = None) -> FunctionValue:
    """Read ``[(params)] { body }`` after the word ``function`` (``tok``); ``name`` is the declared name, if any."""
    params = _parameters(parser)
    open_tok = parser.expect_sym("{")
    first = parser.tok()
    label = name or "function"
    where = tok.where()
    if first.is_id("internal"):
        parser.expect_sym("(")
        number = parser.parse_int("the internal function number")
        parser.expect_sym(")")
        fn = FunctionValue("internal", None, 0, None, (label, number), where)
    elif first.is_id("transform"):
        fn = FunctionValue("transform", ("x", "y", "z"), 3, None, parser.parse_transform(), where)
    elif first.is_id("spline"):
        spline = parse_spline(parser, first)
        fn = FunctionValue("spline", ("x",), spline.terms, None, spline, where)
    elif first.is_id("pigment") or first.is_id("pattern"):
        parser.skip_block()
        kind = first.value
        fn = FunctionValue(kind, ("x", "y", "z"), 5 if kind == "pigment" else 0, None, label, where)
    else:
        parser.unget(first)
        names = params or ("x", "y", "z")
        compiler = _Compiler(parser, names)
        code = compiler.expression()
        fn = FunctionValue("float", names, 0, code, compiler.slots, where)
    t = parser.tok()
    if not t.is_sym("}"):
        parser.error(f"expected '}}' to close the function opened at {open_tok.where()}, found {t.describe()}", t)
    return fn


def _parameters(parser: ParserBase) -> tuple[str, ...] | None:
    """Read ``(a, b, ...)`` after ``function``; None if there is none (the default ``x, y, z``)."""
    if not parser.peek().is_sym("("):
        return None
    parser.tok()
    names: list[str] = []
    while True:
        t = parser.tok(expand=False)
        if t.is_sym(")") and names:
            return tuple(names)
        if t.kind != ID:
            parser.error(f"expected a function parameter name, found {t.describe()}", t)
        if len(names) == MAX_PARAMETERS:
            parser.error(f"a function takes at most {MAX_PARAMETERS} parameters", t)
        names.append(t.value)
        if parser.peek().is_sym(","):
            parser.tok()


# -- calls ---------------------------------------------------------------------------------------------


def call_function(parser: ParserBase, fn: FunctionValue, tok: Token):
    """Read ``(a, b, ...)`` after the function identifier ``tok`` and return the value.

    A float, a vector (``size`` components) or an Unknown. Arguments are floats (commas between them
    optional), exactly as many as parameters.
    """
    t = parser.tok()
    if not t.is_sym("("):
        parser.error(f"expected '(' after the function {tok.value}, found {t.describe()}", t)
    args: list = []
    while True:
        t = parser.peek()
        if t.is_sym(")") and (fn.params is None or len(args) == len(fn.params)):
            parser.tok()
            break
        if fn.params is not None and len(args) == len(fn.params):
            parser.error(f"{tok.value}() takes {len(fn.params)} argument(s), found {t.describe()}", t)
        if t.kind == EOF:
            parser.error(f"unterminated call of {tok.value}()", tok)
        value = parser.parse_sum()
        if type(value) is not float and type(value) is not Unknown:
            parser.error(f"{tok.value}() needs float arguments", t)
        args.append(value)
        if parser.peek().is_sym(","):
            parser.tok()
    for a in args:
        if type(a) is Unknown:
            return a
    return evaluate(fn, args, tok.where(), tok.value)


def evaluate(fn: FunctionValue, args: list, where: str = "", name: str = "function"):
    """Return the value of ``fn`` at ``args`` (floats): a float, a (size,) vector, or an Unknown."""
    if fn.kind == "float":
        env = list(args) + [0.0] * (fn.data - len(args))
        try:
            return float(fn.code(env))
        except _UnknownResult as exc:
            return exc.unknown
    if fn.kind == "transform":
        return (fn.data @ np.array([*args[:3], 1.0]))[:3]
    if fn.kind == "spline":
        return spline_value(fn.data, args[0])
    return _renderer_unknown(fn, where, name)


def _renderer_unknown(fn: FunctionValue, where: str, name: str) -> Unknown:
    if fn.kind == "internal":
        label, number = fn.data
        return Unknown(f"{label}(), internal function {number} of POV-Ray's renderer", where)
    return Unknown(f"{name}(), a {fn.kind} function (a renderer pattern)", where)


# -- the compiler --------------------------------------------------------------------------------------


class _Compiler:
    """Read one function body into a closure ``code(env) -> float`` (env: argument values, then loop variables)."""

    def __init__(self, parser: ParserBase, params: tuple[str, ...]):
        self.parser = parser
        self.names = {n: i for i, n in enumerate(params)}
        self.slots = len(params)

    def expression(self) -> Code:
        return self._binary_level(0)

    # precedence levels, lowest first: | & relations +- */
    _LEVELS = (("|",), ("&",), tuple(_RELATIONS), ("+", "-"), ("*", "/"))

    def _binary_level(self, level: int) -> Code:
        if level == len(self._LEVELS):
            return self._unary()
        left = self._binary_level(level + 1)
        ops = self._LEVELS[level]
        while True:
            op = self.parser.peek().sym
            if op not in ops:
                return left
            self.parser.tok()
            right = self._binary_level(level + 1)
            left = _combine(op, left, right)

    def _unary(self) -> Code:
        t = self.parser.tok()
        if t.sym == "+":
            return self._unary()
        if t.sym == "-":
            inner = self._unary()
            return lambda env: -inner(env)
        if t.sym == "!":
            self.parser.error("'!' is not part of POV-Ray's function language (use select() or 1 - a)", t)
        return self._operand(t)

    def _operand(self, t: Token) -> Code:
        p = self.parser
        if t.kind == NUM:
            value = t.value
            return lambda env: value
        if t.sym == "(":
            inner = self.expression()
            p.expect_sym(")")
            return inner
        if t.kind != ID:
            p.error(f"expected an operand in the function, found {t.describe()}", t)
        return self._identifier(t)

    def _identifier(self, t: Token) -> Code:
        p, name = self.parser, t.value
        if name in self.names:
            index = self.names[name]
            return lambda env: env[index]
        value = p.lookup(name)
        if value is not None:
            return self._declared(t, value)
        if name in _MATH1 or name in _MATH2 or name in ("min", "max", "select", "sum", "prod"):
            return self._builtin(t)
        if type(CONSTANTS.get(name)) is float:  # pi, clock, true, image_width...
            constant = float(CONSTANTS[name])
            return lambda env: constant
        p.error(f"'{name}' is not a parameter of this function, nor a declared float or function", t)

    def _declared(self, t: Token, value) -> Code:
        p = self.parser
        if type(value) is float:
            return lambda env: value
        if isinstance(value, np.ndarray):  # a declared vector: only its components make floats
            index = self._member(t, len(value))
            component = float(value[index]) if index >= 0 else _gray(value)
            return lambda env: component
        if type(value) is Unknown:
            unknown = value

            def fail(env):
                raise _UnknownResult(unknown)

            return fail
        if isinstance(value, FunctionValue):
            return self._user_call(t, value)
        if isinstance(value, TransformValue | SplineValue):
            p.error(f"'{t.value}' cannot be used in a function (declare a function of it)", t)
        p.error(f"'{t.value}' is not a float or a function", t)

    def _member(self, t: Token, size: int) -> int:
        """Read ``.x`` (and the like) after a vector; the component index, -1 for ``.gray``."""
        p = self.parser
        dot = p.tok()
        if not dot.is_sym("."):
            p.error(f"'{t.value}' is a vector: a function can only use its components ('.x' ...)", dot)
        m = p.tok(expand=False)
        if m.is_id("gray") or m.is_id("grey"):
            return -1
        if m.kind != ID or m.value not in COMPONENTS:
            p.error(f"unknown vector component {m.describe()}", m)
        index = COMPONENTS[m.value]
        if m.value == "t" and size == 5:
            index = 4
        if index >= size:
            p.error(f"'.{m.value}' needs a vector of at least {index + 1} components", m)
        return index

    def _arguments(self, t: Token) -> list[Code]:
        p = self.parser
        p.expect_sym("(")
        args = [self.expression()]
        while p.peek().is_sym(","):
            p.tok()
            args.append(self.expression())
        p.expect_sym(")")
        return args

    def _user_call(self, t: Token, fn: FunctionValue) -> Code:
        args = self._arguments(t)
        if fn.params is not None and len(args) != len(fn.params):
            self.parser.error(f"{t.value}() takes {len(fn.params)} argument(s), {len(args)} given", t)
        where, name = t.where(), t.value
        if fn.kind == "float":
            code, slots = fn.code, fn.data

            def call(env):
                inner = [a(env) for a in args]
                inner.extend([0.0] * (slots - len(inner)))
                return code(inner)

            return call
        if fn.size == 0:  # a pattern or internal function: a float the renderer computes

            def unknown_float(env):
                raise _UnknownResult(_renderer_unknown(fn, where, name))

            return unknown_float
        index = self._member(t, fn.size)

        def component(env):
            value = evaluate(fn, [a(env) for a in args], where, name)
            if type(value) is Unknown:
                raise _UnknownResult(value)
            return float(value[index]) if index >= 0 else _gray(value)

        return component

    def _builtin(self, t: Token) -> Code:
        name = t.value
        if name in ("sum", "prod"):
            return self._sum_prod(t)
        args = self._arguments(t)
        count = {**dict.fromkeys(_MATH1, 1), **dict.fromkeys(_MATH2, 2)}.get(name)
        if count is not None and len(args) != count:
            self.parser.error(f"{name}() takes {count} argument(s) in a function, {len(args)} given", t)
        if name in _MATH1:
            f, (a,) = _MATH1[name], args
            return lambda env: f(a(env))
        if name in _MATH2:
            f, (a, b) = _MATH2[name], args
            return lambda env: f(a(env), b(env))
        if name in ("min", "max"):
            if len(args) < 2:
                self.parser.error(f"{name}() needs at least two arguments in a function", t)
            pick = min if name == "min" else max
            return lambda env: pick(a(env) for a in args)
        if len(args) not in (3, 4):
            self.parser.error("select() takes 3 or 4 arguments", t)
        return _select(args)

    def _sum_prod(self, t: Token) -> Code:
        """``sum(i, from, to, expression)`` and ``prod(...)``: i runs from ``from`` to ``to`` in steps of 1."""
        p = self.parser
        p.expect_sym("(")
        var = p.tok(expand=False)
        if var.kind != ID:
            p.error(f"expected the loop variable of {t.value}(), found {var.describe()}", var)
        p.expect_sym(",")
        lo = self.expression()
        p.expect_sym(",")
        hi = self.expression()
        p.expect_sym(",")
        slot = self.slots
        self.slots += 1
        shadowed = self.names.get(var.value)
        self.names[var.value] = slot
        body = self.expression()
        if shadowed is None:
            del self.names[var.value]
        else:
            self.names[var.value] = shadowed
        p.expect_sym(")")
        is_sum = t.value == "sum"

        def loop(env):
            total = 0.0 if is_sum else 1.0
            i, stop = lo(env), hi(env)
            while i <= stop:
                env[slot] = i
                total = total + body(env) if is_sum else total * body(env)
                i += 1.0
            return total

        return loop


def _combine(op: str, left: Code, right: Code) -> Code:
    if op == "+":
        return lambda env: left(env) + right(env)
    if op == "-":
        return lambda env: left(env) - right(env)
    if op == "*":
        return lambda env: left(env) * right(env)
    if op == "/":
        return lambda env: np.divide(left(env), right(env))
    if op == "&":
        return lambda env: float(left(env) != 0.0 and right(env) != 0.0)
    if op == "|":
        return lambda env: float(left(env) != 0.0 or right(env) != 0.0)
    rel = _RELATIONS[op]
    return lambda env: float(rel(left(env), right(env)))


def _select(args: list[Code]) -> Code:
    if len(args) == 3:
        a, neg, rest = args
        return lambda env: neg(env) if a(env) < 0.0 else rest(env)
    a, neg, zero, pos = args

    def pick(env):
        value = a(env)
        return neg(env) if value < 0.0 else (zero(env) if value == 0.0 else pos(env))

    return pick


def _gray(value) -> float:
    v = np.concatenate([np.asarray(value, dtype=np.float64), np.zeros(3)])
    return float(0.297 * v[0] + 0.589 * v[1] + 0.114 * v[2])
