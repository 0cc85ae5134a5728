"""Values that SDL identifiers can hold besides floats, vectors (NumPy arrays) and strings."""

import numpy as np

__all__ = ["Pigment", "Texture", "Opaque", "SkippedObject", "TransformValue", "PovArray", "MacroDef", "Unknown"]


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
    """A declared object of a type polyprims does not model (blob, mesh, text...); ``where`` is file:line:col."""

    __slots__ = ("kind", "where")

    def __init__(self, kind, where):
        self.kind = kind
        self.where = where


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

    __slots__ = ("reason", "where")

    def __init__(self, reason, where):
        self.reason = reason
        self.where = where

    def describe(self):
        """Return ``reason at where``, as messages name it."""
        return f"{self.reason} at {self.where}"
