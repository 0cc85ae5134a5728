"""Tokenizer for POV-Ray's scene description language (SDL).

Turns SDL text into a list of :class:`Token` objects carrying their file, line and column, so that
every later error can name its location.  Handles ``//`` comments, nested ``/* */`` comments,
strings with POV-Ray's backslash escapes, numbers, identifiers and POV-Ray's operators.
"""

import re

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
    """

    __slots__ = ("kind", "value", "filename", "line", "col")

    def __init__(self, kind, value, filename, line, col):
        self.kind = kind
        self.value = value
        self.filename = filename
        self.line = line
        self.col = col

    def is_sym(self, symbol):
        return self.kind == SYM and self.value == symbol

    def is_id(self, name=None):
        return self.kind == ID and (name is None or self.value == name)

    def where(self):
        return f"{self.filename}:{self.line}:{self.col}"

    def describe(self):
        if self.kind == EOF:
            return "end of file"
        if self.kind == STR:
            return f'string "{self.value}"'
        return f"'{self.value}'"

    def __repr__(self):
        return f"Token({self.kind}, {self.value!r}, {self.where()})"


def tokenize(text, filename="<string>"):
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
    line_starts = [0] + [m.end() for m in re.finditer("\n", text)]
    line_index = 0
    n = len(text)
    pos = 0

    def position(offset):
        nonlocal line_index
        while line_index + 1 < len(line_starts) and line_starts[line_index + 1] <= offset:
            line_index += 1
        while line_starts[line_index] > offset:
            line_index -= 1
        return line_index + 1, offset - line_starts[line_index] + 1

    match = _TOKEN_RE.match
    while pos < n:
        m = match(text, pos)
        if m is None:
            line, col = position(pos)
            raise PovSyntaxError(f"unexpected character {text[pos]!r}", filename, line, col)
        kind = m.lastgroup
        if kind == "ws" or kind == "line":
            pos = m.end()
        elif kind == "block":
            depth, i = 1, m.end()
            while depth:
                j = text.find("*/", i)
                k = text.find("/*", i)
                if j < 0:
                    line, col = position(pos)
                    raise PovSyntaxError("unterminated /* comment", filename, line, col)
                if 0 <= k < j:
                    depth, i = depth + 1, k + 2
                else:
                    depth, i = depth - 1, j + 2
            pos = i
        elif kind == "str":
            line, col = position(pos)
            chars, i = [], m.end()
            while True:
                if i >= n or text[i] == "\n":
                    raise PovSyntaxError("unterminated string", filename, line, col)
                c = text[i]
                if c == '"':
                    i += 1
                    break
                if c == "\\" and i + 1 < n:
                    chars.append(_ESCAPES.get(text[i + 1], "\\" + text[i + 1]))
                    i += 2
                else:
                    chars.append(c)
                    i += 1
            tokens.append(Token(STR, "".join(chars), filename, line, col))
            pos = i
        else:
            line, col = position(pos)
            value = m.group()
            if kind == "num":
                tokens.append(Token(NUM, float(value), filename, line, col))
            elif kind == "id":
                tokens.append(Token(ID, value, filename, line, col))
            else:
                tokens.append(Token(SYM, value, filename, line, col))
            pos = m.end()
    line, col = position(n)
    tokens.append(Token(EOF, None, filename, line, col))
    return tokens
