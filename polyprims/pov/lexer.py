"""Tokenizer for POV-Ray's scene description language (SDL).

Turns SDL text into a list of :class:`Token` objects carrying their file, line and column, so that
every later error can name its location.  Handles ``//`` comments, nested ``/* */`` comments,
strings with POV-Ray's backslash escapes, numbers, identifiers and POV-Ray's operators.
"""

from __future__ import annotations

import re
from typing import NoReturn

from ..errors import PovSyntaxError

__all__ = ["Token", "tokenize"]

NUM, STR, ID, SYM, EOF = "number", "string", "identifier", "symbol", "end of file"

_TOKEN_RE = re.compile(
    r"""
    (?P<ws>[ \t\r\n\f\v]+)
  | (?P<line>//[^\n]*)
  | (?P<block>/\*)
  | (?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<id>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<str>")
  | (?P<sym><=|>=|!=|[{}()\[\]<>,;=+\-*/!?:&|.\#])
    """,
    re.VERBOSE,
)

_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", "a": "\a", "b": "\b", "f": "\f", "v": "\v", "\\": "\\", '"': '"', "'": "'"}


class Token:
    """One lexical token.

    Attributes
    ----------
    kind : str
        One of ``"number"``, ``"string"``, ``"identifier"``, ``"symbol"``, ``"end of file"``.
    value : float or str
        The number's value, the string's decoded text, the identifier's name or the symbol.
    filename : str
        Name of the file the token came from (``"<string>"`` for text without a file).
    line, col : int
        1-based position of the token's first character.
    sym : str or None
        The symbol for a symbol token, None for any other (one comparison tells a symbol in hot loops).
    """

    __slots__ = ("kind", "value", "filename", "line", "col", "sym")

    def __init__(self, kind, value, filename, line, col):
        self.kind = kind
        self.value = value
        self.filename = filename
        self.line = line
        self.col = col
        self.sym = value if kind == SYM else None

    def is_sym(self, symbol: str) -> bool:
        """Tell whether this is the symbol ``symbol``."""
        return self.sym == symbol

    def is_id(self, name: str | None = None) -> bool:
        """Tell whether this is an identifier (named ``name``, if given)."""
        return self.kind == ID and (name is None or self.value == name)

    def where(self) -> str:
        """Return ``file:line:col``."""
        return f"{self.filename}:{self.line}:{self.col}"

    def describe(self) -> str:
        """Return the token as an error message names it."""
        if self.kind == EOF:
            return "end of file"
        if self.kind == STR:
            return f'string "{self.value}"'
        return f"'{self.value}'"

    def __repr__(self):
        """Show kind, value and position."""
        return f"Token({self.kind}, {self.value!r}, {self.where()})"


def tokenize(text: str, filename: str = "<string>") -> list[Token]:
    """Split SDL text into tokens.

    Parameters
    ----------
    text : str
        The scene description.
    filename : str
        Used in token positions and error messages.

    Returns
    -------
    list of Token
        The tokens, ending with one ``"end of file"`` token.

    Raises
    ------
    PovSyntaxError
        For an unterminated string or comment, or a character that is not part of POV-Ray's SDL.
    """
    if text.startswith("\ufeff"):  # a UTF-8 byte order mark
        text = " " + text[1:]
    tokens = []
    where = _Positions(text, filename)
    n = len(text)
    pos = 0
    match = _TOKEN_RE.match
    while pos < n:
        m = match(text, pos)
        if m is None:
            where.error(f"unexpected character {text[pos]!r}", pos)
        kind = m.lastgroup
        if kind == "ws" or kind == "line":
            pos = m.end()
        elif kind == "block":
            pos = _block_comment_end(text, pos, m.end(), where)
        elif kind == "str":
            value, end = _string(text, pos, m.end(), where)
            tokens.append(Token(STR, value, filename, *where(pos)))
            pos = end
        else:
            value = m.group()
            if kind == "num":
                tokens.append(Token(NUM, float(value), filename, *where(pos)))
            else:
                tokens.append(Token(ID if kind == "id" else SYM, value, filename, *where(pos)))
            pos = m.end()
    tokens.append(Token(EOF, None, filename, *where(n)))
    return tokens


class _Positions:
    """Line and column of text offsets, for offsets that mostly increase (a moving line index)."""

    def __init__(self, text, filename):
        self.starts = [0] + [m.end() for m in re.finditer("\n", text)]
        self.index = 0
        self.filename = filename

    def __call__(self, offset):
        starts = self.starts
        while self.index + 1 < len(starts) and starts[self.index + 1] <= offset:
            self.index += 1
        while starts[self.index] > offset:
            self.index -= 1
        return self.index + 1, offset - starts[self.index] + 1

    def error(self, message: str, offset: int) -> NoReturn:
        raise PovSyntaxError(message, self.filename, *self(offset))


def _block_comment_end(text, start, pos, where):
    """Return the offset past the ``*/`` closing the (nestable) comment opened at ``start`` (``pos``: past ``/*``)."""
    depth = 1
    while depth:
        j = text.find("*/", pos)
        k = text.find("/*", pos)
        if j < 0:
            where.error("unterminated /* comment", start)
        if 0 <= k < j:
            depth, pos = depth + 1, k + 2
        else:
            depth, pos = depth - 1, j + 2
    return pos


def _string(text, start, pos, where):
    """Return the decoded string opened by the quote at ``start`` and the offset past its closing quote."""
    chars, n = [], len(text)
    while True:
        if pos >= n or text[pos] == "\n":
            where.error("unterminated string", start)
        c = text[pos]
        if c == '"':
            return "".join(chars), pos + 1
        if c == "\\" and pos + 1 < n:
            chars.append(_ESCAPES.get(text[pos + 1], "\\" + text[pos + 1]))
            pos += 2
        else:
            chars.append(c)
            pos += 1
