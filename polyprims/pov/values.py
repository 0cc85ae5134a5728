"""Values that SDL identifiers can hold besides floats, vectors (NumPy arrays) and strings."""

import numpy as np

__all__ = [
    "Pigment",
    "Texture",
    "Opaque",
    "SkippedObject",
    "TransformValue",
    "PovArray",
    "MacroDef",
    "Unknown",
    "article",
]


class Pigment:
    """A declared pigment; ``color`` is its plain colour (r, g, b, filter, transmit) or None for a pattern."""

    __slots__ = ("color",)

    def __init__(self, color=None):
        self.color = color


class Texture(Pigment):
    """A declared texture (or material); ``color`` is the colour of its plain pigment, if any."""

    __slots__ = ()


class Opaque:
    """A declared item that is read and ignored (finish, normal, camera, function, spline...)."""

    __slots__ = ("kind",)

    def __init__(self, kind):
        self.kind = kind


class SkippedObject:
    """An object polyprims does not model: a blob, mesh, text..., or one that depends on an :class:`Unknown`.

    ``where`` is file:line:col; ``unknown`` is the Unknown it depends on, if that is why it is skipped.
    """

    __slots__ = ("kind", "where", "unknown")

    def __init__(self, kind, where, unknown=None):
        self.kind = kind
        self.where = where
        self.unknown = unknown


class TransformValue:
    """A declared ``transform {}``: ``matrix`` is 4x4, column convention."""

    __slots__ = ("matrix",)

    def __init__(self, matrix):
        self.matrix = np.asarray(matrix, dtype=np.float64)


class PovArray:
    """An SDL ``array[n1][n2]...``: ``dims`` the sizes, ``data`` a flat list (None where undefined)."""

    __slots__ = ("dims", "data")

    def __init__(self, dims):
        self.dims = list(dims)
        size = 1
        for d in self.dims:
            size *= d
        self.data = [None] * size

    def flat_index(self, indices):
        """Return the position in ``data`` of the element at ``indices`` (IndexError if out of range)."""
        if len(indices) != len(self.dims):
            raise IndexError(f"array has {len(self.dims)} dimension(s), {len(indices)} index(es) given")
        flat = 0
        for i, d in zip(indices, self.dims, strict=True):
            if not 0 <= i < d:
                raise IndexError(f"array index {i} out of range 0..{d - 1}")
            flat = flat * d + i
        return flat


class MacroDef:
    """A ``#macro``: its parameters and where its body lies in its file's tokens."""

    __slots__ = ("name", "params", "optional", "tokens", "start", "end", "where")

    def __init__(self, name, params, optional, tokens, start, end, where):
        self.name = name
        self.params = params
        self.optional = optional
        self.tokens = tokens
        self.start = start
        self.end = end
        self.where = where


def article(word: str) -> str:
    """Return ``word`` with "a" or "an" before it (as messages name an object kind)."""
    return f"{'an' if word[:1] in 'aeiou' else 'a'} {word}"


class Unknown:
    """A value polyprims cannot compute (``trace()`` of a lathe, the extent of a text, a pattern function...).

    It spreads through arithmetic, vectors and function calls; where a kept object (its parameters,
    coefficients, transform) or a condition needs it, the parse stops with a located error naming
    ``reason`` and ``where``.

    Attributes
    ----------
    reason : str
        What could not be computed, e.g. ``"trace() of a lathe"``.
    where : str
        ``file:line:col`` of that construct.
    """

    __slots__ = ("reason", "where", "maybe_undefined")

    def __init__(self, reason, where, maybe_undefined=False):
        self.reason = reason
        self.where = where
        self.maybe_undefined = maybe_undefined  # set by a skipped construct that might have created it

    def describe(self):
        """Return ``reason at where``, as messages name it."""
        return f"{self.reason} at {self.where}"


class FunctionValue:
    """A declared ``function { }``: evaluated by :func:`polyprims.pov.functions.evaluate`.

    Attributes
    ----------
    kind : str
        ``"float"`` (an expression), ``"transform"`` (a 3-vector: the transformed point),
        ``"spline"`` (the spline's value at the first argument), ``"pigment"`` (a colour),
        ``"pattern"`` or ``"internal"`` (POV-Ray's built-in ``f_*`` functions); the last three are
        renderer functions whose values polyprims does not compute (they evaluate to Unknown).
    params : tuple of str
        Parameter names (``x, y, z`` by default); None where any number of arguments is taken.
    size : int
        Components of the result: 0 for a float, else 3 or 5 or the spline's.
    code : callable or None
        For a float function: ``code(args)`` with a list of floats returns the float.
    data : object
        The transform matrix (4x4), the spline, or the internal function's number.
    where : str
        ``file:line:col`` of the definition.
    """

    __slots__ = ("kind", "params", "size", "code", "data", "where")

    def __init__(self, kind, params, size, code, data, where):
        self.kind = kind
        self.params = params
        self.size = size
        self.code = code
        self.data = data
        self.where = where


class SplineValue:
    """A ``spline { }``: ``kind`` (linear, quadratic, cubic, natural), sorted ``pars`` (N,), ``values`` (N, 5).

    ``terms`` is the number of components its values have (2 to 5), as POV-Ray keeps it.
    """

    __slots__ = ("kind", "pars", "values", "terms", "coeffs")

    def __init__(self, kind, pars, values, terms):
        self.kind = kind
        self.pars = pars
        self.values = values
        self.terms = terms
        self.coeffs = None  # the natural spline's second derivatives, computed on first use

    def copy(self):
        """Return an independent copy (``spline { S ... }`` extends a copy)."""
        return SplineValue(self.kind, list(self.pars), [list(v) for v in self.values], self.terms)
