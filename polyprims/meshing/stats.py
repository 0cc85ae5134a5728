"""What a meshing run reports: :class:`Stats` (``Mesh.stats``, one type for a leaf and a tree) and :class:`Message`.

``polyprims.mesh`` returns the same fields for a bare primitive and for a CSG tree; :class:`Stats` is a
read-only mapping (``m.stats["max_vertex_error"]``) whose keys are its fields, listed below. Every message
carries a stable ``code`` next to its text (scripts and tests compare codes, never the English text), and
repeated messages appear once, with a count.

Message codes
-------------

========================= ==========================================================================================
code                      meaning
========================= ==========================================================================================
``square-free``           the polynomial has repeated factors; its square-free part was meshed (for CSG the solid
                          ``{f < 0}`` differs by what only even-multiplicity factors enclose)
``square-free-decimal``   the same, for repeated factors in the decimals the coefficients are written with
                          (``(x²+y²+z²−0.7)²`` typed with −1.4 and 0.49)
``square-free-rounding``  the same, for a polynomial within float64 rounding of one with repeated factors (a square
                          multiplied out in float64; checked coefficient by coefficient)
``near-square-undecided`` the polynomial looks like one with repeated factors within rounding, but is too large to
                          decide: meshed as it is
``hidden-detached``       grid edges hold roots that the node signs miss and that matter (thin parts or gaps the
                          grid does not resolve): ``hidden_detached`` counts them
``refine-stopped``        automatic refinement stopped: the next grid would exceed ``max_nodes``, ``max_bytes`` or
                          the largest resolution
``refined-locally``       the box around the hidden crossings was remeshed finer and spliced in
``leaf-degenerate``       a CSG operand has no solid (a zero polynomial, a singular transform): treated as empty
``leaf-rejected``         manifold3d rejected an operand's mesh (not manifold): treated as empty
``leaf-coincident``       an operand is the same solid as an earlier one (coincident surfaces)
``leaf-empty``            an operand is empty within its box
``no-children``           a CSG node without children: empty
``bounds-miss``           the bounds do not meet the shape's finite bounds: empty result
``boolean-failed``        manifold3d raised or failed on the booleans: empty result
``result-empty``          the result is empty (disjoint, cancelling or empty operands)
``crease-off``            crease vertices left off one of their surfaces (``crease_vertices_off``; tangent surfaces,
                          ``crease_vertices_tangent``) or triangles next to them left turned over or thin
                          (``crease_bad_triangles``): how many, how far, and where
``tolerance-unmet``       tolerance meshing: some triangles could not be certified within ``tolerance`` (next to
                          singular points, or the budget ran out): ``uncertified_triangles`` counts them,
                          ``uncertified_box`` says where, ``max_deviation`` is None
``tolerance-budget``      tolerance meshing stopped at :data:`polyprims.limits.TOLERANCE_MAX_FACES` triangles or
                          :data:`polyprims.limits.TOLERANCE_MAX_ROUNDS` rounds
``tolerance-open``        tolerance meshing: an open result (``clipped_by``) whose closed solid could not be refined
                          (not closed) is returned as the uniform mesher made it, not refined
========================= ==========================================================================================

Fields
------
resolution : int
    Grid nodes along the longest side (for a leaf after automatic refinement).
grid : tuple of 3 int
    Nodes per axis of that grid (for a tree, of the root box's lattice).
step : tuple of 3 float
    Grid step per axis (world units).
bounds : tuple
    The box meshed, ``((x0, y0, z0), (x1, y1, z1))``.
solver : str
    The vertex solver used ('auto', 'sturm' or 'closed'; a leaf with ``sturm`` set uses 'sturm').
time : dict
    Seconds per stage and ``total``: ``square_free``, ``grid``, ``marching_cubes``, ``vertices``,
    ``weld_normals``, ``hidden`` for a leaf (``hidden`` absent without the scan); ``leaves``, ``boolean``,
    ``output`` for a tree.
vertices, triangles : int
    Sizes of the result.
max_vertex_error : float
    Largest ``|f| / |grad f|`` over surface vertices, world units (a tree: over its leaf meshes; crease
    vertices are moved onto both surfaces afterwards, see ``crease_vertices_snapped``).
ill_conditioned_vertices : int
    Vertices where float64 rounding of ``f`` alone moves the root by more than 1e-12 of the box (next to
    singular points); they are left out of ``max_vertex_error``.
singular_vertices : int
    Vertices where the gradient vanishes (normal from the faces).
nudged_vertices, flipped_slivers : int
    Vertices kept apart at pinching nodes, zero-area triangles removed by edge flips.
hidden_crossings, hidden_detached, hidden_tangencies : int or None
    Roots on grid edges beyond what the node classes show: all hidden crossings, the significant ones
    (detached or deep) and tangencies. None when the scan was off (``scan_hidden=False``). A tree sums its
    leaves.
refinements : int
    Grid doublings and local refinements (a tree sums its leaves).
square_free : Message or None
    The message when the square-free part was meshed (code ``square-free``, ``square-free-decimal`` or
    ``square-free-rounding``; a tree: that of its first such leaf).
square_free_polynomial : Polynomial or None
    The object-space polynomial meshed instead (the square-free part), or None (a tree: that of the leaf
    ``square_free`` comes from).
leaves, leaves_meshed, leaves_cached : int
    Primitives in the tree, how many were meshed and how many came from the leaf cache (a leaf: 1, 1, 0).
crease_vertices, crease_vertices_snapped, crease_vertices_off, crease_vertices_tangent : int
    The crease stage of a tree (:func:`polyprims.meshing.creases.snap_creases`). Crease vertices are the
    vertices where faces of two or more surfaces meet (primitives, clipping primitives, box faces); those
    moved onto all of them (within 2^-45 of the box), those left off one of them (``crease-off`` says how far
    and where) and, of those, the ones where two of the surfaces are tangent (the crease is not determined).
    A leaf has no crease stage and reports 0: the vertices where its surface meets a box face are placed on
    both by construction (their error is in ``max_vertex_error``).
crease_flips, crease_collapses, crease_bad_triangles : int
    Edges flipped and collapsed by the crease stage to keep the triangles around moved vertices facing out
    and thicker than manifold3d's tolerance, and triangles there left turned over or thin (``crease-off``);
    0 for a leaf.
genus : int or None
    manifold3d's genus of a CSG result (``1 - χ/2`` over all parts); None for an open result and for a
    leaf (:meth:`polyprims.meshdata.Mesh.genus` computes it).
status : str
    manifold3d's status of the boolean result ('NoError' for a leaf).
messages : list of Message
    What the user should know, deduplicated (see the codes above).

Tolerance meshing (``polyprims.mesh(..., tolerance=t)``) fills the fields below, for a leaf and a tree
alike (a tree is refined as one surface after its booleans); without ``tolerance`` they are None (counts 0).
The fields above then describe the start mesh (``resolution``, ``grid``, ``step``, the hidden crossings),
except ``vertices``, ``triangles``, ``max_vertex_error`` and ``time``, which are the result's.

tolerance : float or None
    The asked tolerance, world units.
max_deviation : float or None
    The certified bound: every point of every triangle lies within it of the surface the triangle stands
    for (both surfaces along creases; cap triangles lie in their box plane). It is ``tolerance`` when every
    triangle was certified, else None (see ``tolerance-unmet``).
max_deviation_sampled : float or None
    An independent sampled figure: the largest distance to the surface found at every edge midpoint and at
    one interior point of every surface triangle (second order accurate), world units.
uncertified_triangles : int
    Triangles no certificate passed.
uncertified_box : tuple or None
    The box ``((x0, y0, z0), (x1, y1, z1))`` around them.
certified_by_vertex : int
    Triangles certified through an on-surface vertex (tiny triangles at singular points).
min_angle_20 : float or None
    The fraction of triangles whose smallest angle is at least 20 degrees.
min_angle : float or None
    The smallest angle of any triangle, degrees.
zero_area_triangles : int
    Triangles of zero area (always 0 for tolerance meshing; counted, not assumed).
start_triangles : int
    Triangles of the start mesh.
rounds : int
    Refinement and certification rounds.

Examples
--------
>>> s = Stats(messages=merge_messages([Message("leaf-empty", "empty within its box", "root.union[0]")] * 2))
>>> s["messages"][0].count, str(s["messages"][0])
(2, 'root.union[0]: empty within its box (2 times)')
>>> s["hidden_crossings"], "time" in s, s.get("nonsense") is None
(0, True, True)
"""

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace

from ..polynomial import Polynomial

__all__ = ["Message", "Stats", "merge_messages", "CODES"]

CODES = (
    "square-free",
    "square-free-decimal",
    "square-free-rounding",
    "near-square-undecided",
    "hidden-detached",
    "refine-stopped",
    "refined-locally",
    "leaf-degenerate",
    "leaf-rejected",
    "leaf-coincident",
    "leaf-empty",
    "no-children",
    "bounds-miss",
    "boolean-failed",
    "result-empty",
    "crease-off",
    "tolerance-unmet",
    "tolerance-budget",
    "tolerance-open",
)
"""Every message code (the table in the module docstring says what each means)."""


@dataclass(frozen=True)
class Message:
    """A message of a meshing run: a stable ``code`` (see :data:`CODES`), its text, where it applies.

    Parameters
    ----------
    code : str
        One of :data:`CODES`.
    text : str
        What happened, in words.
    where : str or None
        The CSG path of the operand it concerns (``root.union[1] (poly)``), None for the whole result.
    count : int
        How many times it occurred (repeats are merged by :func:`merge_messages`).
    """

    code: str
    text: str
    where: str | None = None
    count: int = 1

    def __post_init__(self):
        """Refuse an unknown code."""
        if self.code not in CODES:
            raise ValueError(f"unknown message code {self.code!r}; expected one of {', '.join(CODES)}")

    def __str__(self):
        """Return the text, prefixed by ``where`` and followed by the count when it repeated."""
        text = f"{self.where}: {self.text}" if self.where else self.text
        return text if self.count == 1 else f"{text} ({self.count} times)"


def merge_messages(messages):
    """Messages in first-seen order with repeats (same code and text) merged into one, counted.

    The first occurrence's ``where`` is kept.
    """
    out = {}
    for m in messages:
        key = (m.code, m.text)
        out[key] = replace(out[key], count=out[key].count + m.count) if key in out else m
    return list(out.values())


@dataclass(frozen=True, eq=False)
class Stats(Mapping):
    """The figures of one meshing run, as a read-only mapping (fields in the module docstring)."""

    resolution: int = 0
    grid: tuple = (0, 0, 0)
    step: tuple = (0.0, 0.0, 0.0)
    bounds: tuple | None = None
    solver: str = "auto"
    time: dict = field(default_factory=dict)
    vertices: int = 0
    triangles: int = 0
    max_vertex_error: float = 0.0
    ill_conditioned_vertices: int = 0
    singular_vertices: int = 0
    nudged_vertices: int = 0
    flipped_slivers: int = 0
    hidden_crossings: int | None = 0
    hidden_detached: int | None = 0
    hidden_tangencies: int | None = 0
    refinements: int = 0
    square_free: Message | None = None
    square_free_polynomial: Polynomial | None = None
    leaves: int = 1
    leaves_meshed: int = 1
    leaves_cached: int = 0
    crease_vertices: int = 0
    crease_vertices_snapped: int = 0
    crease_vertices_off: int = 0
    crease_vertices_tangent: int = 0
    crease_flips: int = 0
    crease_collapses: int = 0
    crease_bad_triangles: int = 0
    genus: int | None = None
    status: str = "NoError"
    messages: list = field(default_factory=list)
    tolerance: float | None = None
    max_deviation: float | None = None
    max_deviation_sampled: float | None = None
    uncertified_triangles: int = 0
    uncertified_box: tuple | None = None
    certified_by_vertex: int = 0
    min_angle_20: float | None = None
    min_angle: float | None = None
    zero_area_triangles: int = 0
    start_triangles: int = 0
    rounds: int = 0

    def __getitem__(self, key):
        """Return the field ``key``; KeyError for anything else."""
        if key not in _FIELDS:
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self):
        """Return the field names, in the documented order."""
        return iter(_FIELDS)

    def __len__(self):
        """Return the number of fields."""
        return len(_FIELDS)


_FIELDS = tuple(f.name for f in fields(Stats))
