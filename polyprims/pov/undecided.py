"""What a directive whose condition is unknown could have done: the effects of the text it skips.

When an ``#if``, ``#while``, ``#switch`` or ``#for`` depends on an
:class:`~polyprims.pov.values.Unknown` (a ``trace()`` of a height field, the extent of a text...),
polyprims cannot tell which of its branches POV-Ray ran, nor how often. It skips the whole
construct and makes unknown everything the construct could have changed: every identifier it (or a
macro it calls) could ``#declare``, ``#local`` or ``#undef``, every lone identifier it passes to a
macro (passed by reference), and the random streams when it calls ``rand()`` or ``seed()``. Objects
it would have made are skipped with a warning. :func:`scan` finds those effects in the raw tokens,
looking into the bodies of the macros called (transitively); it cannot look into an ``#include``,
which is therefore an error.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .lexer import ID, Token
from .values import MacroDef

__all__ = ["Effects", "scan"]

OBJECT_WORDS = frozenset(
    {"object", "union", "intersection", "difference", "merge", "sphere", "box", "cylinder", "cone", "torus"}
    | {"plane", "poly", "cubic", "quartic", "quadric", "polynomial", "blob", "mesh", "mesh2", "text", "lathe"}
    | {"sor", "prism", "isosurface", "height_field", "superellipsoid", "sphere_sweep", "triangle", "disc"}
)


@dataclass
class Effects:
    """What a skipped construct could have changed.

    Attributes
    ----------
    declared : set of str
        Names a ``#declare`` (in the construct or a macro it calls) or ``#undef`` could have set.
    local : set of str
        Names a ``#local`` of the construct itself could have set.
    arrays : set of str
        Arrays an element assignment (``#declare A[i] = ...``) could have changed.
    random : bool
        ``rand()`` or ``seed()`` could have run.
    objects : Token or None
        The first object statement it could have made.
    include : Token or None
        An ``#include`` in it (its effects cannot be known).
    """

    declared: set[str] = field(default_factory=set)
    local: set[str] = field(default_factory=set)
    arrays: set[str] = field(default_factory=set)
    random: bool = False
    objects: Token | None = None
    include: Token | None = None


def scan(tokens: list[Token], start: int, end: int, lookup) -> Effects:
    """Return the effects of ``tokens[start:end]``; ``lookup(name)`` gives an identifier's current value."""
    effects = Effects()
    _Scanner(lookup, effects).run(tokens, start, end, top=True, params=())
    return effects


class _Scanner:
    """One scan: the effects found so far and, per macro, which of its parameters it writes."""

    def __init__(self, lookup, effects):
        self.lookup = lookup
        self.effects = effects
        self.scanned = set()
        self.writes = {}  # macro name -> indices of the parameters it #declares (writes the caller's variable)

    def run(self, tokens, start, end, *, top, params):
        """Scan ``tokens[start:end]``; return the indices of ``params`` written there."""
        written = set()
        i = start
        while i < end:
            t = tokens[i]
            if t.sym == "#" and i + 1 < end and tokens[i + 1].kind == ID:
                i = self._directive(tokens, i + 1, end, top=top, params=params, written=written)
                continue
            if t.kind == ID:
                if t.value in ("rand", "seed"):
                    self.effects.random = True
                elif t.value in OBJECT_WORDS and self.effects.objects is None:
                    self.effects.objects = t
                macro = self.lookup(t.value)
                if isinstance(macro, MacroDef):
                    self._call(tokens, i + 1, end, macro, params, written)
            i += 1
        return written

    def _directive(self, tokens, i, end, *, top, params, written):
        """Record one directive's effect; return the index after its name (and target)."""
        name = tokens[i].value
        j = i + 1
        if name in ("declare", "local"):
            while j < end and (tokens[j].is_id("deprecated") or tokens[j].is_id("once") or tokens[j].kind == "string"):
                j += 1
            if j < end and tokens[j].kind == ID:
                target = tokens[j].value
                if j + 1 < end and tokens[j + 1].is_sym("["):
                    self.effects.arrays.add(target)
                elif target in params:  # writes the caller's variable (a parameter passed by reference)
                    written.add(params.index(target))
                elif name == "local":
                    if top:
                        self.effects.local.add(target)
                else:
                    self.effects.declared.add(target)
                j += 1
        elif name == "undef" and j < end and tokens[j].kind == ID:
            self.effects.declared.add(tokens[j].value)
            j += 1
        elif name == "include" and self.effects.include is None:
            self.effects.include = tokens[i]
        return j

    def _call(self, tokens, i, end, macro, params, written):
        """Scan a call of ``macro`` with '(' at ``i``: its body's effects and its writes through lone arguments."""
        if macro.name not in self.writes:
            self.writes[macro.name] = set()  # (a recursive call sees no writes: its first scan finds them)
            self.writes[macro.name] = self.run(macro.tokens, macro.start, macro.end, top=False, params=macro.params)
        args = _arguments(tokens, i, end)
        if args is None:
            return
        if len(args) != len(macro.params):  # arguments without commas: assume every lone one is written
            targets = [a for a in args if a is not None]
        else:
            targets = [args[k] for k in self.writes[macro.name] if args[k] is not None]
        for name in targets:
            if name in params:
                written.add(params.index(name))
            else:
                self.effects.declared.add(name)


def _arguments(tokens, i, end):
    """Return the arguments of a call whose '(' is at ``i``: each a lone identifier's name or None; None if no call."""
    if i >= end or not tokens[i].is_sym("("):
        return None
    args, current, depth, k = [], [], 0, i
    while k < end:
        t = tokens[k]
        if t.sym in ("(", "[", "{"):
            depth += 1
            if depth == 1:
                k += 1
                continue
        elif t.sym in (")", "]", "}"):
            depth -= 1
            if depth == 0:
                break
        if depth == 1 and t.sym == ",":
            args.append(current)
            current = []
        else:
            current.append(t)
        k += 1
    if current or args:
        args.append(current)
    return [a[0].value if len(a) == 1 and a[0].kind == ID else None for a in args]
