"""The contract the parser's parts share: what each mixin of :class:`~polyprims.pov.parser.Parser` offers the others.

The SDL parser is one object assembled from four parts, each in its own module:

=========================================================  ==========================================
:class:`~polyprims.pov.directives.DirectiveEngine`         the token stream with directives applied
:class:`~polyprims.pov.expressions.ExpressionParser`       float, vector, colour and string expressions
:class:`~polyprims.pov.objects.ObjectParser`               objects, CSG, modifiers, transforms
:class:`~polyprims.pov.parser.Parser`                      top-level statements and right-hand sides
=========================================================  ==========================================

A part calls another only through the methods declared here (abstract in :class:`ParserBase`,
implemented by the part named in each docstring); everything else in a part is private to it. The
built-in functions of :mod:`polyprims.pov.builtins` and the function language of
:mod:`polyprims.pov.functions` use the same contract.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, NoReturn

if TYPE_CHECKING:
    import numpy as np

    from .lexer import Token

__all__ = ["ParserBase", "Value"]

Value = Any
"""An SDL value: float, float64 vector (2 to 5 components), str, a Shape, or one of :mod:`polyprims.pov.values`."""


class ParserBase(ABC):
    """The methods the parts of the parser call on each other (see the module docstring).

    Attributes
    ----------
    scopes : list of dict
        Symbol tables, global first; a macro call or an include file pushes one.
    warnings : list of str
        ``"file:line:col: message"``, in the order they were found.
    version : float
        The scene's ``#version``.
    main_name : str
        The name of the file being parsed (``input_file_name``).
    reserved_words, pattern_words : set of str
        Words that cannot be declared; pigment pattern names.
    rand_streams : list of int
        The states (unsigned 32-bit) of the random streams made by ``seed()``, by number.
    max_string_length : int
        Longest string an expression may build.
    brace_depth : int
        ``{`` read minus ``}`` read so far (directives and skipped text not counted).
    object_depth : int
        Objects being parsed, innermost last (an unknown condition inside one skips it).
    rand_unknown : Unknown or None
        Set when a skipped construct may have drawn random numbers: ``rand()`` is unknown from then on.
    """

    scopes: list[dict[str, Value]]
    warnings: list[str]
    version: float
    main_name: str
    reserved_words: frozenset[str] | set[str]
    pattern_words: frozenset[str] | set[str]
    rand_streams: list[int]
    max_string_length: int
    brace_depth: int
    object_depth: int
    rand_unknown: Any

    # -- the token stream (DirectiveEngine) --------------------------------------------------------

    @abstractmethod
    def tok(self, expand: bool = True) -> Token:
        """Return the next token, running directives and (if ``expand``) macro calls on the way."""

    @abstractmethod
    def peek(self) -> Token:
        """Return the next token without consuming it (directives before it do run)."""

    @abstractmethod
    def unget(self, tok: Token) -> None:
        """Put ``tok`` back so that the next :meth:`tok` returns it again."""

    @abstractmethod
    def expect_sym(self, symbol: str) -> Token:
        """Read the symbol ``symbol`` or raise a located error."""

    @abstractmethod
    def next_is_sym(self, symbol: str) -> bool:
        """Tell whether the next token is ``symbol``, looking without running directives."""

    @abstractmethod
    def next_is_id(self, name: str) -> bool:
        """Tell whether the next token is the identifier ``name``, looking without running directives."""

    @abstractmethod
    def skip_balanced(self, opening: str, closing: str, message: str, *, at: Token | None = None) -> None:
        """Read tokens up to the ``closing`` symbol that balances an ``opening`` one already read."""

    @abstractmethod
    def skip_parens(self, tok: Token) -> None:
        """Read ``( ... )`` (balanced) after ``tok``, running directives inside."""

    @abstractmethod
    def parse_defined(self, tok: Token) -> Any:
        """Read ``(NAME)`` or ``(NAME[i]...)`` without expanding it; True if it is defined (or an Unknown)."""

    @abstractmethod
    def resolve_include(self, name: str, including: str) -> str | None:
        """Return the path ``#include "name"`` would open from file ``including``, or None."""

    @abstractmethod
    def error(self, message: str, token: Token) -> NoReturn:
        """Raise a :class:`~polyprims.errors.PovSyntaxError` located at ``token``."""

    @abstractmethod
    def macro_context(self) -> str:
        """Return `` (in macro M called at file:line:col)`` for the innermost running macro, or ``""``."""

    @abstractmethod
    def warn(self, message: str, token: Token) -> None:
        """Record a warning ``file:line:col: message`` (once per location and message)."""

    @abstractmethod
    def lookup(self, name: str) -> Value:
        """Return the value of identifier ``name`` (innermost scope first), or None."""

    @abstractmethod
    def assign_existing(self, name: str, value: Value) -> None:
        """Write ``value`` into the declared identifier ``name`` where it is found (``#declare``'s rule)."""

    @abstractmethod
    def is_declared(self, name: str) -> bool:
        """Tell whether ``name`` is declared in any scope."""

    # -- expressions (ExpressionParser) ------------------------------------------------------------

    @abstractmethod
    def parse_expression(self, first: Value = None) -> Value:
        """Read a full expression (``?:``, logic, relations: as inside parentheses)."""

    @abstractmethod
    def parse_sum(self, first: Value = None) -> Value:
        """Read a sum (POV-Ray's bare expression level: no relations outside parentheses)."""

    @abstractmethod
    def parse_float(self) -> float:
        """Read a float expression."""

    @abstractmethod
    def parse_int(self, what: str) -> int:
        """Read a float expression that must be an integer; ``what`` names it in the error."""

    @abstractmethod
    def parse_index(self, what: str) -> int:
        """Read a float truncated to an integer (array subscripts and sizes, as POV-Ray reads them)."""

    @abstractmethod
    def parse_vector(self, n: int = 3, what: str = "vector") -> np.ndarray:
        """Read a vector expression promoted to ``n`` components."""

    @abstractmethod
    def to_vector(self, value: Value, n: int, tok: Token, what: str = "vector") -> np.ndarray:
        """Promote a float or vector ``value`` to ``n`` components (error at ``tok`` otherwise)."""

    @abstractmethod
    def parse_string(self) -> str:
        """Read a string expression."""

    @abstractmethod
    def parse_color(self) -> np.ndarray:
        """Read a colour, as (5,) r, g, b, filter, transmit."""

    @abstractmethod
    def float_list(self, open_tok: Token, unterminated: str) -> list:
        """Read floats (or Unknown values) up to and including ``>`` (commas optional)."""

    @abstractmethod
    def need_known(self, value: Value, tok: Token) -> None:
        """Raise a located error if ``value`` is Unknown (a kept object or a condition needs it)."""

    @abstractmethod
    def starts_expression(self, tok: Token) -> bool:
        """Tell whether ``tok`` can begin a float, vector or colour expression."""

    @abstractmethod
    def starts_string(self, tok: Token) -> bool:
        """Tell whether ``tok`` can begin a string expression."""

    @abstractmethod
    def identifier_value(self, tok: Token) -> Value:
        """Return the value of the declared identifier ``tok``, with array subscripts ``[i]`` read and applied."""

    # -- objects (ObjectParser) --------------------------------------------------------------------

    @abstractmethod
    def starts_object(self, tok: Token) -> bool:
        """Tell whether ``tok`` begins an object statement."""

    @abstractmethod
    def parse_object(self, tok: Token) -> Value:
        """Read the object that starts with ``tok`` (already read): a Shape or a skipped object."""

    @abstractmethod
    def use_object(self, value: Value, tok: Token, context: str) -> Value:
        """Return a parsed object as an operand: the Shape, or None (with a warning) for a skipped one."""

    @abstractmethod
    def parse_transform(self) -> np.ndarray:
        """Read what follows ``transform``; the 4x4 matrix."""

    @abstractmethod
    def parse_pigment_block(self) -> np.ndarray | None:
        """Read ``{ ... }`` of a pigment; its plain colour or None."""

    @abstractmethod
    def parse_texture_block(self) -> np.ndarray | None:
        """Read ``{ ... }`` of a texture or material; the colour of its plain pigment or None."""

    # -- statements (Parser) -----------------------------------------------------------------------

    @abstractmethod
    def parse_rvalue(self, name: str | None) -> Value:
        """Read the right-hand side of ``#declare``/``#local`` or a macro argument."""

    @abstractmethod
    def skip_to_depth(self, depth: int) -> None:
        """Read tokens until only ``depth`` braces are open (``brace_depth``: braces opened and not closed)."""

    @abstractmethod
    def skip_block(self, opened: bool = False) -> None:
        """Read a ``{ ... }`` block (``opened``: its '{' was read already), running directives inside."""
