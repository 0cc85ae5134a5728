"""The token stream of the SDL parser, with POV-Ray's language directives applied as tokens are read.

Like POV-Ray's own parser, directives are executed while tokens are fetched: ``#include`` pushes a
file, a macro call pushes the macro's body with a new local symbol table, ``#if``/``#while``/
``#for``/``#switch`` skip or rewind tokens, ``#declare``/``#local`` call back into the parser for
their right-hand side. Loops, macro recursion and include nesting are bounded so that no input can
hang the parser; every error is a :class:`~polyprims.errors.PovSyntaxError` naming file:line:col.
"""

from __future__ import annotations

import os
import time
from typing import NamedTuple, NoReturn

from ..errors import PovSyntaxError
from ..shapes import Shape
from . import undecided
from .builtins import call_builtin
from .contract import ParserBase, Value
from .expressions import UnknownValueError
from .lexer import EOF, ID, SYM, Token, tokenize
from .values import FunctionValue, MacroDef, Opaque, PovArray, Unknown

__all__ = ["DirectiveEngine", "DEFAULT_INCLUDE_DIRS", "ParseProgress", "Reference"]

DEFAULT_INCLUDE_DIRS = (
    "/usr/share/povray-3.7/include",
    "/usr/share/povray-3.8/include",
    "/usr/local/share/povray-3.7/include",
    "/usr/share/povray/include",
    "/usr/local/share/povray/include",
)

_OPENERS = {"if", "ifdef", "ifndef", "while", "for", "switch", "macro"}
_DIRECTIVES = _OPENERS | {
    "else",
    "elseif",
    "end",
    "case",
    "range",
    "break",
    "declare",
    "local",
    "undef",
    "include",
    "version",
    "default",
    "debug",
    "warning",
    "error",
    "fopen",
    "fclose",
    "write",
    "read",
    "render",
    "statistics",
}


class ParseProgress(NamedTuple):
    """What a progress callback of :func:`polyprims.loads` receives, every few ten thousand tokens.

    Attributes
    ----------
    seconds : float
        Processor time the parse has used (this thread's, so a busy machine does not count against it).
    tokens : int
        Tokens read so far (directives, macro bodies and loop repetitions included).
    filename : str
        File being read.
    line : int
        Line being read.
    """

    seconds: float
    tokens: int
    filename: str
    line: int


SIDE_EFFECTS = frozenset({"rand", "seed", "trace"})  # calls that change state: evaluated even in skipped text
BY_VALUE = (MacroDef, FunctionValue)  # what a lone identifier argument passes by value (POV-Ray: functions)


class Reference:
    """A macro parameter passed by reference: the argument was a lone identifier (as in POV-Ray).

    Reading the parameter reads ``table[name]``; ``#declare`` of the parameter writes there.
    """

    __slots__ = ("table", "name")

    def __init__(self, table, name):
        self.table = table
        self.name = name


class _Frame:
    """One source of tokens: a file or a running macro body."""

    __slots__ = ("tokens", "pos", "end", "kind", "name", "scoped", "call")

    def __init__(self, tokens, pos, end, kind, name, scoped, call=None):
        self.tokens = tokens
        self.pos = pos
        self.end = end
        self.kind = kind
        self.name = name
        self.scoped = scoped
        self.call = call


class _Cond:
    """An open conditional or loop on the directive stack."""

    __slots__ = ("kind", "frame", "token", "pos", "count", "var", "stop", "step", "value")

    def __init__(self, kind, frame, token, pos=0, var=None, stop=0.0, step=1.0, value=0.0):
        self.kind = kind
        self.frame = frame
        self.token = token
        self.pos = pos
        self.count = 0
        self.var = var
        self.stop = stop
        self.step = step
        self.value = value


class DirectiveEngine(ParserBase):
    """Token fetching with directives; mixed into :class:`polyprims.pov.parser.Parser`.

    It implements the token-stream part of :class:`~polyprims.pov.contract.ParserBase` and calls back
    ``parse_float``, ``parse_expression``, ``parse_string``, ``parse_rvalue`` and ``skip_block``.
    """

    max_loop_iterations: int | None = None  # no cap by default (POV-Ray has none): the time limit stops runaways
    max_macro_depth = 200
    max_include_depth = 32
    time_limit: float | None = 600.0  # seconds of processor time; loads(time_limit=...) sets it per parse
    progress_every = 1 << 16  # tokens between two looks at the clock (and progress reports)

    def _init_stream(self, text, filename, include_path):
        if isinstance(include_path, (str, os.PathLike)):
            include_path = [include_path]
        self.include_path = tuple(os.fspath(p) for p in include_path)
        self.frames = []
        self.conds = []
        self.scopes = [{}]
        self.declared_in = {}  # name -> file of its last #declare/#local as an object
        self.warnings = []
        self._warned = set()
        self._file_cache = {}
        self._last = None
        self.pushback = []
        self.token_count = 0
        self.macro_depth = 0
        self.version = 3.7
        self.macro_names = set()  # every name ever bound to a macro: tok() looks further only for these
        self.progress = None
        self.brace_depth = 0
        self.object_depth = 0  # objects being parsed (a construct with an unknown condition skips the innermost)
        self.rand_unknown = None  # the random streams are unknown from here on (a skipped construct drew)
        self.testing = None  # the loop whose condition is being read
        self.started = time.thread_time()
        self.next_tick = self.progress_every
        main = tokenize(text, filename)
        self.main_name = filename
        self.frames.append(_Frame(main, 0, len(main) - 1, "file", filename, False))

    # -- errors and warnings ------------------------------------------------------------------

    def error(self, message: str, token: Token) -> NoReturn:
        """Raise a PovSyntaxError located at ``token`` (naming the macro call it happened in, if any)."""
        raise PovSyntaxError(message + self.macro_context(), token.filename, token.line, token.col)

    def macro_context(self) -> str:
        """Return `` (in macro M called at file:line:col)`` for the innermost running macro, or ``""``."""
        for frame in reversed(self.frames):
            if frame.kind == "macro":
                return f" (in macro {frame.name} called at {frame.call.where()})"
        return ""

    def warn(self, message: str, token: Token) -> None:
        """Record a warning ``file:line:col: message`` once per location and message."""
        key = (token.filename, token.line, token.col, message)
        if key not in self._warned:
            self._warned.add(key)
            self.warnings.append(f"{token.where()}: {message}")

    # -- symbol tables ------------------------------------------------------------------------

    def lookup(self, name: str) -> Value:
        """Return the value of identifier ``name`` (innermost scope first), or None."""
        for scope in reversed(self.scopes):
            if name in scope:
                value = scope[name]
                while type(value) is Reference:  # a macro parameter passed by reference
                    value = value.table.get(value.name)
                return value
        return None

    def is_declared(self, name: str) -> bool:
        """Tell whether ``name`` is declared in any scope."""
        for scope in self.scopes:
            if name in scope:
                return True
        return False

    # -- raw token access -----------------------------------------------------------------------

    def _raw(self):
        frame = self.frames[-1]
        tok = frame.tokens[frame.pos]
        if frame.pos < frame.end:
            frame.pos += 1
        return tok

    def tok(self, expand: bool = True) -> Token:
        """Return the next token, executing directives and expanding macro calls on the way."""
        if self.pushback:
            tok = self.pushback.pop()
            if tok.sym == "{" or tok.sym == "}":
                self.brace_depth += 1 if tok.sym == "{" else -1
            return tok
        while True:
            frame = self.frames[-1]
            pos = frame.pos
            if pos >= frame.end:  # the end of a macro body, or an end of file
                if len(self.frames) == 1:
                    self._check_conds_closed(frame)
                    return frame.tokens[frame.end]
                self._end_frame(frame)
                continue
            tok = frame.tokens[pos]
            frame.pos = pos + 1
            self.token_count += 1
            if self.token_count >= self.next_tick:
                self._tick(tok)
            if tok.sym == "#":
                self._directive(tok)
                continue
            if expand and tok.kind == ID and tok.value in self.macro_names:
                value = self.lookup(tok.value)
                if isinstance(value, MacroDef):
                    self._invoke_macro(value, tok)
                    continue
            elif tok.sym == "{":
                self.brace_depth += 1
            elif tok.sym == "}":
                self.brace_depth -= 1
            self._last = (tok, frame, pos)
            return tok

    def unget(self, tok: Token) -> None:
        """Put ``tok`` back so that the next :meth:`tok` returns it again."""
        if tok.sym == "{" or tok.sym == "}":
            self.brace_depth -= 1 if tok.sym == "{" else -1
        last = self._last
        if last is not None and last[0] is tok and self.frames[-1] is last[1] and last[1].pos == last[2] + 1:
            last[1].pos = last[2]
            self._last = None
        else:
            self.pushback.append(tok)

    def peek(self) -> Token:
        """Return the next token without consuming it (directives before it do run)."""
        if self.pushback:
            return self.pushback[-1]
        frame = self.frames[-1]
        if frame.pos < frame.end:  # the common case: a plain token, nothing to run before it
            tok = frame.tokens[frame.pos]
            if tok.sym != "#" and not (tok.kind == ID and tok.value in self.macro_names):
                return tok
        tok = self.tok()
        self.unget(tok)
        return tok

    def _tick(self, tok):
        """Every ``progress_every`` tokens: stop at the time limit, report progress."""
        self.next_tick = self.token_count + self.progress_every
        elapsed = time.thread_time() - self.started
        if self.progress is not None:
            self.progress(ParseProgress(elapsed, self.token_count, tok.filename, tok.line))
        if self.time_limit is not None and elapsed > self.time_limit:
            loops = [c for c in [*self.conds, self.testing] if c is not None and c.kind in ("while", "for")]
            running = f" (in the #{loops[-1].kind} loop at {loops[-1].token.where()})" if loops else ""
            self.error(
                f"parsing used more than its time limit of {self.time_limit:g} s of processor time{running}; "
                "a longer limit can be given (time_limit=... in polyprims.loads/load)",
                tok,
            )

    def _end_frame(self, frame):
        self._check_conds_closed(frame)
        self.frames.pop()
        if frame.scoped:
            self.scopes.pop()
        if frame.kind == "macro":
            self.macro_depth -= 1

    def _check_conds_closed(self, frame):
        if self.conds and self.conds[-1].frame is frame:
            cond = self.conds[-1]
            self.error(f"#{cond.kind if cond.kind != 'case' else 'switch'} has no matching #end", cond.token)

    # -- skipping -----------------------------------------------------------------------------

    def _skip(self, stop_at, opener):
        """Skip raw tokens to a directive in ``stop_at`` at nesting depth 0; return its name and token.

        ``#end`` always stops. Raises at end of file or macro body.
        """
        self.pushback.clear()
        frame = self.frames[-1]
        depth = 0
        tokens = frame.tokens
        while True:
            if frame.pos >= frame.end:
                self.error(f"#{opener.value if opener.kind == ID else 'if'} has no matching #end", opener)
            tok = tokens[frame.pos]
            frame.pos += 1
            if not (tok.kind == SYM and tok.value == "#"):
                continue
            name_tok = tokens[frame.pos]
            if name_tok.kind != ID:
                continue
            name = name_tok.value
            if name in _OPENERS:
                depth += 1
                frame.pos += 1
            elif name == "end":
                frame.pos += 1
                if depth == 0:
                    return "end", name_tok
                depth -= 1
            elif depth == 0 and name in stop_at:
                frame.pos += 1
                return name, name_tok

    def _skip_ends(self, count, opener):
        """Skip raw tokens past ``count`` unmatched ``#end`` directives."""
        for _ in range(count):
            self._skip((), opener)

    # -- directives ---------------------------------------------------------------------------

    def _directive(self, hash_tok):
        frame = self.frames[-1]
        name_tok = frame.tokens[frame.pos]
        if name_tok.kind == ID and name_tok.value in _DIRECTIVES:
            frame.pos += 1
            getattr(self, "_d_" + name_tok.value)(name_tok)
        elif name_tok.kind == EOF or (name_tok.kind == ID and not self.is_declared(name_tok.value)):
            self.error(
                f"unknown directive #{name_tok.value if name_tok.kind == ID else ''}".rstrip(),
                name_tok if name_tok.kind != EOF else hash_tok,
            )
        # else: as in POV-Ray, a '#' before anything that is not a directive is dropped (`look_at 0#`, `#Macro()`)

    def _cond_top(self):
        frame = self.frames[-1]
        if self.conds and self.conds[-1].frame is frame:
            return self.conds[-1]
        return None

    def _truth(self, value, tok):
        if type(value) is Unknown:
            self.error(f"this value depends on {value.describe()}, which polyprims cannot compute", tok)
        if not isinstance(value, float):
            self.error("condition must be a float", tok)
        return abs(value) > 1e-10

    def _paren_float(self):
        """``( expression )``, as POV-Ray reads directive parameters: nothing after ')' is looked at."""
        open_tok = self.expect_sym("(")
        value = self.parse_expression()
        self.expect_sym(")")
        if type(value) is not Unknown and not isinstance(value, float):
            self.error("expected a float in the directive's parentheses", open_tok)
        return value

    def _parse_condition(self, tok):
        """Read ``(condition)``: True or False, or None when it is unknown (the construct is then skipped)."""
        value = self._paren_float()
        if type(value) is Unknown:
            self._undecidable(value, tok)
            return None
        return self._truth(value, tok)

    def _undecidable(self, value, tok):
        """Skip the rest of the construct whose condition ``value`` is unknown, and make its effects unknown.

        The raw tokens up to the construct's ``#end`` are skipped; every name it could set becomes an
        Unknown (see :mod:`polyprims.pov.undecided`), and so do the random streams if it could draw.
        Inside an object, the object itself depends on the construct: it is skipped.
        """
        frame = self.frames[-1]
        start = frame.pos
        self._skip((), tok)
        effects = undecided.scan(frame.tokens, start, frame.pos, self.lookup)
        if effects.include is not None:
            self.error(
                f"#include under a condition that depends on {value.describe()}: its effects cannot be known",
                effects.include,
            )
        through = Unknown(f"{value.reason} (through the #{tok.value} at {tok.where()})", value.where)
        for name in effects.declared:
            self._assign(name, self._unknown_for(name, through), local=False, tok=tok)
        for name in effects.local:
            self._assign(name, self._unknown_for(name, through), local=True, tok=tok)
        for name in effects.arrays:
            array = self.lookup(name)
            if isinstance(array, PovArray):
                array.data = [through] * len(array.data)
        if effects.random:
            self.rand_unknown = through
        if self.object_depth:
            message = f"this object depends on {value.describe()}, which polyprims cannot compute"
            raise UnknownValueError(message, tok.filename, tok.line, tok.col, unknown=value)
        if effects.objects is not None:
            self.warn(
                f"skipped the objects of this #{tok.value}: its condition depends on {value.describe()}, "
                "which polyprims cannot compute",
                tok,
            )

    def _unknown_for(self, name, through):
        """Return the Unknown a name gets from a skipped construct (if it did not exist, it may still not)."""
        return through if self.is_declared(name) else Unknown(through.reason, through.where, maybe_undefined=True)

    def _d_if(self, tok):
        condition = self._parse_condition(tok)
        if condition:
            self.conds.append(_Cond("if", self.frames[-1], tok))
        elif condition is not None:
            self._else_chain(tok)

    def _else_chain(self, tok):
        """After a false condition: find a true #elseif, an #else, or the #end."""
        while True:
            name, at = self._skip(("else", "elseif"), tok)
            if name == "end":
                return
            if name == "else":
                self.conds.append(_Cond("else", self.frames[-1], tok))
                return
            condition = self._parse_condition(at)
            if condition:
                self.conds.append(_Cond("if", self.frames[-1], tok))
            if condition is None or condition:
                return

    def _d_ifdef(self, tok, negate=False):
        defined = self.parse_defined(tok)
        if type(defined) is Unknown:
            self._undecidable(defined, tok)
        elif defined != negate:
            self.conds.append(_Cond("if", self.frames[-1], tok))
        else:
            self._else_chain(tok)

    def _d_ifndef(self, tok):
        self._d_ifdef(tok, negate=True)

    def parse_defined(self, tok: Token) -> bool | Unknown:
        """Read ``(NAME)`` or ``(NAME[i]...)`` without expanding it; True if it is defined.

        An Unknown when ``NAME`` was made unknown by a skipped construct that may have created it.
        """
        self.expect_sym("(")
        name_tok = self.tok(expand=False)
        if name_tok.kind != ID:
            self.error(f"expected an identifier, found {name_tok.describe()}", name_tok)
        defined = self.is_declared(name_tok.value)
        indices = []
        while self.peek().is_sym("["):
            self.tok()
            indices.append(self.parse_index("an array index"))
            self.expect_sym("]")
        self.expect_sym(")")
        if indices:
            array = self.lookup(name_tok.value)
            if not isinstance(array, PovArray):
                return False
            try:
                element = array.data[array.flat_index(indices)]
            except IndexError as exc:
                self.error(str(exc), name_tok)
            return element if type(element) is Unknown else element is not None
        value = self.lookup(name_tok.value)
        if type(value) is Unknown and value.maybe_undefined:
            return value
        return defined

    def _d_else(self, tok):
        cond = self._cond_top()
        if cond is None:
            self.error("#else without #if or #switch", tok)
        if cond.kind == "case":
            return
        if cond.kind != "if":
            self.error(f"#else inside #{cond.kind} without #if", tok)
        self.conds.pop()
        self._skip((), tok)

    def _d_elseif(self, tok):
        cond = self._cond_top()
        if cond is None or cond.kind != "if":
            self.error("#elseif without #if", tok)
        self.conds.pop()
        self._skip((), tok)

    def _d_while(self, tok):
        frame = self.frames[-1]
        cond = _Cond("while", frame, tok, pos=frame.pos)
        self._while_test(cond)

    def _while_test(self, cond):
        self.testing = cond  # (named by the time-limit error while its condition is read)
        condition = self._parse_condition(cond.token)
        self.testing = None
        if condition is None:
            return
        if condition:
            cond.count += 1
            if self.max_loop_iterations is not None and cond.count > self.max_loop_iterations:
                self.error(f"#while loop ran more than {self.max_loop_iterations} times", cond.token)
            self.conds.append(cond)
        else:
            self._skip((), cond.token)

    def _d_for(self, tok):
        self.expect_sym("(")
        var_tok = self.tok(expand=False)
        if var_tok.kind != ID:
            self.error(f"expected the loop variable, found {var_tok.describe()}", var_tok)
        self.expect_sym(",")
        start = self._loop_bound()
        self.expect_sym(",")
        stop = self._loop_bound()
        step = 1.0
        if self.peek().is_sym(","):
            self.tok()
            step = self._loop_bound()
        self.expect_sym(")")
        unknown = next((v for v in (start, stop, step) if type(v) is Unknown), None)
        if unknown is not None:
            self._assign(var_tok.value, unknown, local=True, tok=var_tok)
            self._undecidable(unknown, tok)
            return
        if step == 0.0:
            self.error("#for step must not be zero", tok)
        frame = self.frames[-1]
        cond = _Cond("for", frame, tok, pos=frame.pos, var=var_tok.value, stop=stop, step=step, value=start)
        self._for_test(cond)

    def _loop_bound(self):
        tok = self.peek()
        value = self.parse_sum()
        if type(value) is not Unknown and type(value) is not float:
            self.error("expected a float, found a vector, colour or string expression", tok)
        return value

    def _for_test(self, cond):
        if (cond.step > 0 and cond.value <= cond.stop + 1e-10) or (cond.step < 0 and cond.value >= cond.stop - 1e-10):
            cond.count += 1
            if self.max_loop_iterations is not None and cond.count > self.max_loop_iterations:
                self.error(f"#for loop ran more than {self.max_loop_iterations} times", cond.token)
            self._assign(cond.var, float(cond.value), local=True, tok=cond.token)  # local, as POV-Ray
            self.conds.append(cond)
        else:
            self._skip((), cond.token)

    def _d_switch(self, tok):
        value = self._paren_float()
        if type(value) is Unknown:
            self._undecidable(value, tok)
            return
        cond = _Cond("case", self.frames[-1], tok, value=value)
        frame = self.frames[-1]
        # Only #case/#range/#else (or #end) may follow a #switch.
        while True:
            nxt = frame.tokens[frame.pos]
            after = frame.tokens[min(frame.pos + 1, len(frame.tokens) - 1)]
            if not (nxt.is_sym("#") and after.kind == ID and after.value in ("case", "range", "else", "end")):
                self.error("#switch must be followed by #case, #range, #else or #end", nxt)
            frame.pos += 2
            if after.value == "end":
                return
            if after.value == "else" or self._case_matches(after, value):
                self.conds.append(cond)
                return
            name, at = self._skip(("case", "range", "else"), tok)
            if name == "end":
                return
            frame.pos -= 2  # look at the directive again

    def _case_matches(self, tok, value):
        lo, hi = self._case_values(tok)
        if tok.value == "range":
            return lo <= value <= hi
        return abs(lo - value) < 1e-10

    def _case_values(self, tok):
        self.expect_sym("(")
        lo = hi = self._float_of(self.parse_expression(), tok)
        if tok.value == "range":
            self.expect_sym(",")
            hi = self._float_of(self.parse_expression(), tok)
        self.expect_sym(")")
        return lo, hi

    def _float_of(self, value, tok):
        if type(value) is Unknown:
            self._truth(value, tok)
        if not isinstance(value, float):
            self.error(f"#{tok.value} needs a float", tok)
        return value

    def _d_case(self, tok):
        cond = self._cond_top()
        if cond is None or cond.kind != "case":
            self.error(f"#{tok.value} outside #switch", tok)
        self._case_values(tok)  # falling through from a matched case: read and ignore the value

    _d_range = _d_case

    def _d_break(self, tok):
        frame = self.frames[-1]
        levels = 0
        for cond in reversed(self.conds):
            if cond.frame is not frame:
                break
            levels += 1
            if cond.kind in ("case", "while", "for"):
                del self.conds[len(self.conds) - levels :]
                self._skip_ends(levels, tok)
                return
        self.error("#break outside #switch or loop", tok)

    def _d_end(self, tok):
        cond = self._cond_top()
        if cond is None:
            self.error("#end without #if, #while, #for, #switch or #macro", tok)
        self.conds.pop()
        if cond.kind == "while":
            cond.frame.pos = cond.pos
            self.pushback.clear()
            self._while_test(cond)
        elif cond.kind == "for":
            cond.value += cond.step
            cond.frame.pos = cond.pos
            self.pushback.clear()
            self._for_test(cond)

    def _d_declare(self, tok, local=False):
        name_tok = self.tok(expand=False)
        if name_tok.is_id("deprecated"):  # `#declare deprecated [once] "message" Name = ...` (glass_old.inc)
            if self.peek().is_id("once"):
                self.tok()
            self.parse_string()
            name_tok = self.tok(expand=False)
        if name_tok.kind != ID:
            self.error(f"expected an identifier after #{tok.value}, found {name_tok.describe()}", name_tok)
        if name_tok.value in self.reserved_words:
            self.error(f"'{name_tok.value}' is a reserved word and cannot be declared", name_tok)
        indices = []
        while self.peek().is_sym("["):
            self.tok()
            indices.append(self.parse_index("an array index"))
            self.expect_sym("]")
        self.expect_sym("=")
        tables = len(self.scopes)  # the target table is fixed here (a macro in the value may push and pop tables)
        value = self.parse_rvalue(name_tok.value)
        self._take_semicolon()
        if indices:
            target = self.lookup(name_tok.value)
            if not isinstance(target, PovArray):
                self.error(f"'{name_tok.value}' is not an array", name_tok)
            try:
                target.data[target.flat_index(indices)] = value
            except IndexError as exc:
                self.error(str(exc), name_tok)
            return
        self._assign(name_tok.value, value, local=local, tok=name_tok, tables=tables)

    def _take_semicolon(self):
        """Consume a ';' if it comes next, without running a directive that may follow instead."""
        if self.pushback:
            if self.pushback[-1].is_sym(";"):
                self.pushback.pop()
            return
        frame = self.frames[-1]
        if frame.pos < frame.end and frame.tokens[frame.pos].is_sym(";"):
            frame.pos += 1
            self._last = None

    def _raw_peek(self):
        """Return the next token, looking without running directives; None at the end of the current frame."""
        if self.pushback:
            return self.pushback[-1]
        frame = self.frames[-1]
        return frame.tokens[frame.pos] if frame.pos < frame.end else None

    def next_is_id(self, name: str) -> bool:
        """Tell whether the next token is the identifier ``name``, looking without running directives."""
        t = self._raw_peek()
        return t is not None and t.is_id(name)

    def next_is_sym(self, symbol: str) -> bool:
        """Tell whether the next token is ``symbol``, looking without running directives."""
        t = self._raw_peek()
        return t is not None and t.is_sym(symbol)

    def _d_local(self, tok):
        self._d_declare(tok, local=True)

    def _assign(self, name, value, *, local, tok, tables=None):
        """Store ``value`` under ``name``, as POV-Ray's Parse_Declare.

        ``#local`` writes the innermost table; ``#declare`` overwrites the identifier where it is found
        (the innermost table that has it) or creates it in the global table; either writes through a
        parameter passed by reference found in that table. ``tables``: how many tables were open when
        the declaration began (the innermost of those is the local one).
        """
        scopes = self.scopes if tables is None else self.scopes[:tables]
        scope = scopes[-1] if local else scopes[0]
        if not local:
            for table in reversed(scopes):
                if name in table:
                    scope = table
                    break
        # a parameter passed by reference (in the table written): POV-Ray writes the caller's variable,
        # for #local too, since the parameter's entry is in the macro's own table
        while type(scope.get(name)) is Reference:
            ref = scope[name]
            scope, name = ref.table, ref.name
        if isinstance(value, MacroDef):
            self.macro_names.add(name)
        if isinstance(value, Shape):
            value.name = name
            self.declared_in[name] = tok.filename
        scope[name] = value

    def assign_existing(self, name: str, value: Value) -> None:
        """Write ``value`` into the declared identifier ``name`` where it is found (``#declare``'s rule)."""
        self._assign(name, value, local=False, tok=None)

    def _d_undef(self, tok):
        name_tok = self.tok(expand=False)
        if name_tok.kind != ID:
            self.error(f"expected an identifier after #undef, found {name_tok.describe()}", name_tok)
        for scope in reversed(self.scopes):
            if name_tok.value in scope:
                del scope[name_tok.value]
                return
        self.warn(f"#undef of undeclared '{name_tok.value}'", name_tok)

    def _d_version(self, tok):
        self.version = self.parse_float()
        self._take_semicolon()

    def _d_default(self, tok):
        self.skip_block()

    def _message(self, tok):
        text = self.parse_string()
        if type(text) is Unknown:
            return f"(text that depends on {text.describe()})"
        return text.strip()

    def _d_debug(self, tok):
        text = self._message(tok)
        if text:
            self.warn(f"#debug: {text}", tok)

    def _d_warning(self, tok):
        self.warn(f"#warning: {self._message(tok)}", tok)

    def _d_error(self, tok):
        self.error(f"#error: {self._message(tok)}", tok)

    def _d_render(self, tok):
        self._message(tok)

    _d_statistics = _d_render

    def _d_fopen(self, tok):
        name_tok = self.tok(expand=False)
        if name_tok.kind != ID:
            self.error(f"expected a file identifier after #fopen, found {name_tok.describe()}", name_tok)
        self.parse_string()
        mode = self.tok()
        if not mode.is_id() or mode.value not in ("read", "write", "append"):
            self.error("#fopen mode must be read, write or append", mode)
        self.warn("#fopen skipped: polyprims does no file I/O", tok)
        self.scopes[0][name_tok.value] = Opaque("file")

    def _d_fclose(self, tok):
        self.tok(expand=False)

    def _d_write(self, tok):
        self.skip_parens(tok)

    def _d_read(self, tok):
        self.warn("#read skipped: polyprims does no file I/O", tok)
        self.skip_parens(tok)

    def skip_parens(self, tok: Token) -> None:
        """Read ``( ... )`` (balanced) after ``tok``, running directives inside."""
        self.expect_sym("(")
        self.skip_balanced("(", ")", f"unbalanced parentheses in #{tok.value}", at=tok)

    def skip_balanced(self, opening: str, closing: str, message: str, *, at: Token | None = None) -> None:
        """Read tokens (running directives) up to the ``closing`` symbol that balances an ``opening`` one.

        The ``opening`` symbol was read already; at the end of the input raise ``message`` at ``at``
        (by default the end).
        """
        depth = 1
        while depth:
            depth = self._skip_plain(opening, closing, depth)
            if not depth:
                return
            t = self.tok()
            if t.kind == EOF:
                self.error(message, at or t)
            if t.kind == ID and t.value in SIDE_EFFECTS and self.next_is_sym("("):
                call_builtin(self, t)  # POV-Ray evaluates the skipped text: its random draws and traces count
                continue
            if t.sym == opening:
                depth += 1
            elif t.sym == closing:
                depth -= 1

    def skip_to_depth(self, depth: int) -> None:
        """Read tokens (running directives) until only ``depth`` braces are open.

        The text is skipped, not parsed as objects: a condition that is unknown in it skips its own
        construct only (:meth:`_undecidable`), whatever objects enclose it.
        """
        outer, self.object_depth = self.object_depth, 0
        try:
            while self.brace_depth > depth:
                self.skip_balanced("{", "}", "missing '}' at the end of the input")
        finally:
            self.object_depth = outer

    def _skip_plain(self, opening, closing, depth):
        """Skip raw tokens of the current frame up to the next directive or macro call; the new depth.

        The fast path of :meth:`skip_balanced` (long skipped blocks such as generated meshes): it stops
        before anything :meth:`tok` would have to run, and where the depth reaches 0.
        """
        if self.pushback:
            return depth
        frame = self.frames[-1]
        tokens, pos, end, macros = frame.tokens, frame.pos, frame.end, self.macro_names
        start, braces = pos, 0
        while pos < end:
            t = tokens[pos]
            sym = t.sym
            if sym == "#" or (sym is None and t.kind == ID and (t.value in macros or t.value in SIDE_EFFECTS)):
                break
            pos += 1
            if sym == "{":
                braces += 1
            elif sym == "}":
                braces -= 1
            if sym == opening:
                depth += 1
            elif sym == closing:
                depth -= 1
                if not depth:
                    break
        frame.pos = pos
        self.brace_depth += braces
        self.token_count += pos - start
        if self.token_count >= self.next_tick:
            self._tick(tokens[pos - 1] if pos > start else tokens[pos])
        return depth

    def _d_include(self, tok):
        name = self.parse_string()
        including = self.frames[-1].tokens[0].filename
        path = self.resolve_include(name, including)
        if path is None:
            self.error(f'cannot find include file "{name}"', tok)
        files = [f.name for f in self.frames if f.kind == "file"]
        if len(files) > self.max_include_depth:
            chain = " -> ".join(os.path.basename(f) for f in files[-4:])
            self.error(f"include loop or nesting deeper than {self.max_include_depth}: {chain}", tok)
        tokens = self._file_cache.get(path)
        if tokens is None:
            try:
                with open(path, encoding="utf-8", errors="replace") as fh:
                    text = fh.read()
            except OSError as exc:
                self.error(f'cannot read include file "{name}": {exc.strerror}', tok)
            tokens = tokenize(text, path)
            self._file_cache[path] = tokens
        self.scopes.append({})
        self.frames.append(_Frame(tokens, 0, len(tokens) - 1, "file", path, True))

    def resolve_include(self, name: str, including: str) -> str | None:
        """Return the path ``#include "name"`` opens from file ``including``, or None if there is none."""
        dirs = []
        if including and including != "<string>":
            dirs.append(os.path.dirname(os.path.abspath(including)))
        else:
            dirs.append(os.getcwd())
        dirs.extend(self.include_path)
        dirs.extend(d for d in DEFAULT_INCLUDE_DIRS if os.path.isdir(d))
        if os.path.isabs(name):
            return name if os.path.isfile(name) else None
        for d in dirs:
            path = os.path.join(d, name)
            if os.path.isfile(path):
                return os.path.normpath(path)
            if "." not in os.path.basename(name):
                for ext in (".inc", ".pov"):
                    if os.path.isfile(path + ext):
                        return os.path.normpath(path + ext)
        return None

    def _d_macro(self, tok):
        frame = self.frames[-1]
        name_tok = self._raw()
        if name_tok.kind != ID:
            self.error(f"expected the macro name, found {name_tok.describe()}", name_tok)
        if name_tok.value in self.reserved_words:
            self.error(f"'{name_tok.value}' is a reserved word and cannot name a macro", name_tok)
        if not self._raw().is_sym("("):
            self.error("expected '(' after the macro name", name_tok)
        params, optional = [], []
        while True:
            t = self._raw()
            if t.is_sym(")"):
                break
            opt = False
            if t.is_id("optional"):
                opt, t = True, self._raw()
            if t.kind != ID:
                self.error(f"expected a macro parameter name, found {t.describe()}", t)
            params.append(t.value)
            optional.append(opt)
            t = self._raw()
            if t.is_sym(")"):
                break
            if not t.is_sym(","):
                self.error(f"expected ',' or ')' in the macro parameters, found {t.describe()}", t)
        start = frame.pos
        self._skip((), tok)
        end = frame.pos - 2  # index of the '#' of the closing #end
        self.scopes[0][name_tok.value] = MacroDef(
            name_tok.value, params, optional, frame.tokens, start, end, tok.where()
        )
        self.macro_names.add(name_tok.value)

    def _invoke_macro(self, macro, tok):
        """Read the arguments of a macro call and push the macro's body (as POV-Ray's Invoke_Macro).

        Each parameter takes one right-hand side; commas between arguments are optional, a missing
        optional argument leaves its parameter undefined, and a lone identifier is passed by reference.
        """
        if self.macro_depth >= self.max_macro_depth:
            self.error(f"macro recursion deeper than {self.max_macro_depth} (in {macro.name})", tok)
        open_tok = self.tok()
        if not open_tok.is_sym("("):
            self.error(f"expected '(' after macro name {macro.name}", open_tok)
        scope = {}
        for name, optional in zip(macro.params, macro.optional, strict=True):
            t = self.peek()
            if t.is_sym(",") or t.is_sym(")"):
                if not optional:
                    self.error(f"macro {macro.name}: missing argument '{name}'", tok if t.is_sym(")") else t)
            else:
                scope[name] = self._macro_argument()
            if self.peek().is_sym(","):
                self.tok()
        t = self.tok()
        if not t.is_sym(")"):
            self.error(
                f"expected ')' after the {len(macro.params)} argument(s) of macro {macro.name}, found {t.describe()}", t
            )
        self.scopes.append(scope)
        self.macro_depth += 1
        self.frames.append(_Frame(macro.tokens, macro.start, macro.end, "macro", macro.name, True, tok))

    def _macro_argument(self):
        """One macro argument: a :class:`Reference` for a lone declared identifier, else its value."""
        t = self.tok()
        if t.kind == ID and (self.next_is_sym(",") or self.next_is_sym(")")):
            for table in reversed(self.scopes):
                if t.value in table:
                    value = table[t.value]
                    if type(value) is Reference:
                        return value
                    if not isinstance(value, BY_VALUE):
                        return Reference(table, t.value)
                    break
        self.unget(t)
        return self.parse_rvalue(None)

    # -- small helpers used everywhere ------------------------------------------------------------

    def expect_sym(self, symbol: str) -> Token:
        """Read the symbol ``symbol`` or raise a located error."""
        t = self.tok()
        if not t.is_sym(symbol):
            self.error(f"expected '{symbol}', found {t.describe()}", t)
        return t
