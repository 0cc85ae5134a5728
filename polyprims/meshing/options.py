"""The meshing options as one frozen, validated record (:class:`MeshOptions`), passed down the pipeline.

``polyprims.mesh(shape, bounds=..., resolution=..., **options)`` and
:func:`polyprims.meshing.leaf.mesh_leaf` take the options as keywords and build one
:class:`MeshOptions`; every stage below reads it, and the CSG leaf cache uses it (hashable) in its key.
"""

from dataclasses import dataclass, fields, replace

from ..errors import PolyprimsError
from ..limits import DEFAULT_MAX_BYTES, DEFAULT_MAX_NODES, check_budget

__all__ = ["MeshOptions", "SOLVERS", "REFINE"]

SOLVERS = ("auto", "sturm", "closed")
"""How vertices are placed on their grid edges (:class:`MeshOptions`)."""

REFINE = ("auto", "off")
"""Automatic refinement on or off (:class:`MeshOptions`)."""


@dataclass(frozen=True)
class MeshOptions:
    """Options of the mesher, validated once.

    Parameters
    ----------
    solver : {'auto', 'sturm', 'closed'}
        How vertices are placed on their edges: 'sturm' and 'closed' ask
        :func:`polyprims.roots.real_roots`, 'auto' a certified bracketed Newton iteration
        (:func:`polyprims.roots.bracketed_roots`) unless the shape asks for ``sturm``. All give the root to
        float64 precision for a simple root; they differ in speed and in how they treat clustered roots.
    refine : {'auto', 'off'}
        'auto' doubles the resolution (nested grids) while significant hidden crossings remain, within
        ``max_nodes`` and ``max_bytes``, then refines locally around what is left; 'off' meshes the grid as
        asked.
    max_bytes : int
        Memory budget of one grid; a grid whose planned memory exceeds it is refused before anything is
        allocated.
    max_nodes : int
        Node budget of automatic refinement (the requested resolution itself is bounded by ``max_bytes``).
    square_free : bool
        Mesh the square-free part when ``f`` has repeated factors (needs python-flint).
    scan_hidden : bool
        Look for hidden crossings. False saves that time (about a quarter of the total at 151³ for a
        quartic) and reports None for the hidden-crossing figures; it needs ``refine='off'``.

    Raises
    ------
    PolyprimsError
        An option out of its range, or ``scan_hidden=False`` with ``refine='auto'``.

    Examples
    --------
    >>> MeshOptions(refine="off", scan_hidden=False).solver
    'auto'
    >>> MeshOptions.from_keywords(solver="newton")
    Traceback (most recent call last):
    ...
    polyprims.errors.PolyprimsError: solver must be one of ('auto', 'sturm', 'closed'), got 'newton'
    """

    solver: str = "auto"
    refine: str = "auto"
    max_bytes: int = DEFAULT_MAX_BYTES
    max_nodes: int = DEFAULT_MAX_NODES
    square_free: bool = True
    scan_hidden: bool = True

    def __post_init__(self):
        """Validate every field (once, when the record is made)."""
        if self.solver not in SOLVERS:
            raise PolyprimsError(f"solver must be one of {SOLVERS}, got {self.solver!r}")
        if self.refine not in REFINE:
            raise PolyprimsError(f"refine must be one of {REFINE}, got {self.refine!r}")
        object.__setattr__(self, "max_bytes", check_budget(self.max_bytes, "max_bytes"))
        object.__setattr__(self, "max_nodes", check_budget(self.max_nodes, "max_nodes"))
        object.__setattr__(self, "square_free", bool(self.square_free))
        object.__setattr__(self, "scan_hidden", bool(self.scan_hidden))
        if not self.scan_hidden and self.refine == "auto":
            raise PolyprimsError("scan_hidden=False needs refine='off': automatic refinement acts on hidden crossings")

    @classmethod
    def from_keywords(cls, options=None, **keywords):
        """``options`` (default: the defaults) with the given keywords replaced; unknown keywords are an error."""
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(keywords) - set(names))
        if unknown:
            raise PolyprimsError(f"unknown meshing option(s) {', '.join(unknown)}; expected {', '.join(names)}")
        if options is None:
            return cls(**keywords)
        return replace(options, **keywords) if keywords else options
