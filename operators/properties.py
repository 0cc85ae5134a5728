"""``Object.polyprim``: what makes a Blender object a polynomial primitive, saved in the .blend file.

The coefficients are kept exactly: Blender's ``FloatProperty`` is float32, so the full POV vector
lives in an ID property double array (``coefficients_exact``) and is exposed as the Python
sequence property ``coefficients`` (read and written as a list of floats, bit-identical). ID
properties are saved with the file and follow duplication, linking, undo and redo like any other
object data.

Coefficient layout, for every kind, is POV-Ray's ``poly`` term order for the stored ``order``
(x^n first ... constant last). A ``PLANE`` keeps order 1, ``[nx, ny, nz, -d]`` of
``plane { <nx, ny, nz>, d }`` with the normal normalised as POV-Ray does (see :func:`plane_fixed_point`). A
``QUADRIC`` keeps order 2 in poly order (a pure permutation of POV's quadric A..J).

Bounds are in the object's local Blender axes; the coefficients are in POV's object axes
(``operators.axes`` converts).
"""

import hashlib

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    IntVectorProperty,
    PointerProperty,
    StringProperty,
)

from ..polyprims.limits import MAX_ORDER, RESOLUTION_MAX, RESOLUTION_MIN, TOLERANCE_MIN_RELATIVE
from ..polyprims.polynomial import Polynomial, pov_terms, term_count
from .bounds import place_empty
from .object_shapes import ACCURACY

KIND_ITEMS = [
    ("PLANE", "Plane", "plane { <A, B, C>, D }: the half-space below a plane", "MESH_PLANE", 0),
    ("QUADRIC", "Quadric", "quadric: a surface of order 2", "MESH_UVSPHERE", 1),
    ("CUBIC", "Cubic", "cubic: a surface of order 3 (20 coefficients)", "MESH_ICOSPHERE", 2),
    ("QUARTIC", "Quartic", "quartic: a surface of order 4 (35 coefficients)", "MESH_TORUS", 3),
    ("POLY", "Poly", f"poly: a surface of any order from 2 to {MAX_ORDER}", "MESH_MONKEY", 4),
    ("CSG", "Boolean", "a boolean (CSG) result of other polyprim objects", "MOD_BOOLEAN", 5),
]
KIND_NUMBER = {item[0]: item[4] for item in KIND_ITEMS}  # the raw value of each kind (for self["kind"] = ...)
FIXED_ORDER = {"PLANE": 1, "QUADRIC": 2, "CUBIC": 3, "QUARTIC": 4}
FIXED_KIND = {v: k for k, v in FIXED_ORDER.items()}

OPERATION_ITEMS = [
    ("UNION", "Union", "Everything inside any operand"),
    ("INTERSECT", "Intersect", "What is inside every operand"),
    ("DIFFERENCE", "Difference", "The first operand minus the others"),
    ("MERGE", "Merge", "A union without inner surfaces (the same solid as a union)"),
]

REFINE_ITEMS = [
    ("AUTO", "Auto", "Double the grid while crossings detached from the mesh stay hidden between nodes"),
    ("OFF", "Off", "Never refine (fastest; thin features may be missing)"),
]

DEVIATION_ITEMS = [
    ("GRID", "Grid", "Mesh on a grid of Resolution nodes (exact vertices; triangles as far off as marching cubes')"),
    ("RELATIVE", "Relative", "Max deviation as a fraction of the longest side of the bounds (certified)"),
    ("ABSOLUTE", "Absolute", "Max deviation in the object's units (certified)"),
]

#: The accuracy presets (:data:`operators.object_shapes.ACCURACY` holds their max deviations), in the order of
#: the slots of ``preset_ms``.
ACCURACY_ITEMS = [
    ("DRAFT", "Draft", "Max deviation 1/1000 of the bounds: live editing"),
    ("STANDARD", "Standard", "Max deviation 1/10000 of the bounds"),
    ("FINE", "Fine", "Max deviation 1/100000 of the bounds: final meshes (slow)"),
    ("CUSTOM", "Custom", "Settings chosen by hand"),
]
ACCURACY_NUMBER = {item[0]: n for n, item in enumerate(ACCURACY_ITEMS)}  # raw values, as KIND_NUMBER
#: What the add and import operators offer: the grid, or one of the tolerance presets.
NEW_ACCURACY_ITEMS = [("GRID", "Grid", "Mesh on a grid of Resolution nodes")] + ACCURACY_ITEMS[:-1]
ACCURACY_SLOT = {name: n for n, name in enumerate(ACCURACY)}  # index in preset_ms and preset_triangles

#: Resolutions above this need the slider's field typed in (the hard limits are the core's, polyprims.limits).
RESOLUTION_SOFT_MAX = 512


def plane_fixed_point(values):
    """``[nx, ny, nz, -d]`` with the normal replaced by a unit vector that the core's normalisation keeps.

    POV normalises plane normals; storing a vector that ``Polynomial.from_plane`` maps to itself (found by
    repeating the normalisation, which settles in one to three steps for 99.7 % of vectors) makes
    export and re-import bit-identical. A zero normal is kept as it is (meshing reports it).
    """
    normal, minus_d = [float(v) for v in values[:3]], float(values[3])
    for _ in range(8):
        try:
            n, _d = Polynomial.from_plane(normal, 0.0).to_plane()
        except ValueError:
            break
        n = [float(v) for v in n]
        if n == normal:
            break
        normal = n
    return [*normal, minus_d]


def _tag(self, context=None):
    """Any edit: tag the object so the depsgraph handler looks at it (the hash decides what remeshes)."""
    obj = self.id_data
    if obj is not None:
        obj.update_tag()


def _bounds_update(self, context):
    obj = self.id_data
    if obj is not None and self.bounds_empty is not None:
        place_empty(obj)  # the Empty follows typed bounds
    _tag(self)


def _remap(values, old_order, new_order):
    """Move a POV vector of ``old_order`` to ``new_order`` by exponents, dropping terms above the new order."""
    old = pov_terms(old_order)
    new = {tuple(e): t for t, e in enumerate(pov_terms(new_order).tolist())}
    out = [0.0] * term_count(new_order)
    for (i, j, k), v in zip(old.tolist(), values, strict=False):
        t = new.get((i, j, k))
        if t is not None:
            out[t] = float(v)
    return out


def _order_update(self, context):
    stored = int(self.get("coefficients_order", self.order))
    if stored != self.order:
        self._store(_remap(self.coefficients, stored, self.order), self.order)
    _tag(self)


def _kind_update(self, context):
    if self.kind == "CSG":
        if not self.operands:  # a primitive cannot become a boolean by hand: back to its natural kind
            self.last_message = "use Polyprim Boolean (object.polyprim_boolean) to make a boolean result"
            self["kind"] = KIND_NUMBER[FIXED_KIND.get(self.order, "POLY")]
        _tag(self)
        return
    if "coefficients_exact" not in self:  # a boolean result turned into a primitive: start from zero
        self._store([0.0] * term_count(self.order), self.order)
    fixed = FIXED_ORDER.get(self.kind)
    if fixed is not None and self.order != fixed:
        self.order = fixed  # runs _order_update
    elif self.kind == "POLY" and self.order < 2:
        self.order = 2
    _tag(self)


def _accuracy_update(self, context):
    relative = ACCURACY.get(self.accuracy)
    if relative is None:
        return
    self["_applying_accuracy"] = True
    try:
        self.deviation_mode = "RELATIVE"
        self.max_deviation_relative = relative
    finally:
        self["_applying_accuracy"] = False
    _tag(self)


def _setting_update(self, context):
    if not self.get("_applying_accuracy", False) and self.accuracy != "CUSTOM":
        self["accuracy"] = ACCURACY_NUMBER["CUSTOM"]  # written raw so _accuracy_update does not run
    _tag(self)


def term_position(order, i, j, k):
    """Index of x^i y^j z^k in the POV vector of ``order`` (i + j + k <= order)."""
    return pov_terms(order).tolist().index([i, j, k])


def _term_index(self):
    i, j, k = self.term_i, self.term_j, self.term_k
    if i + j + k > self.order:
        return None
    return term_position(self.order, i, j, k)


def _get_term_value(self):
    t = _term_index(self)
    return "0" if t is None else repr(self.coefficients[t])


def _set_term_value(self, text):
    try:
        value = float(text)
    except ValueError:
        self.last_message = f"not a number: {text!r}"
        return
    self.set_term(self.term_i, self.term_j, self.term_k, value)


class PolyprimOperand(bpy.types.PropertyGroup):
    """One operand of a boolean result: another object carrying ``Object.polyprim``."""

    object: PointerProperty(type=bpy.types.Object, name="Operand", update=_tag)


class PolyprimSettings(bpy.types.PropertyGroup):
    """The polynomial primitive carried by an object (see the module docstring for the layout)."""

    enabled: BoolProperty(name="Polyprim", default=False, description="This object is a polynomial primitive")
    kind: EnumProperty(name="Kind", items=KIND_ITEMS, default="QUARTIC", update=_kind_update)
    order: IntProperty(
        name="Order",
        min=1,
        max=MAX_ORDER,
        default=4,
        update=_order_update,
        description=f"Order of the polynomial (Poly: 2..{MAX_ORDER})",
    )
    bounds_min: FloatVectorProperty(
        name="Bounds Min",
        size=3,
        subtype="XYZ",
        default=(-1.0, -1.0, -1.0),
        update=_bounds_update,
        description="Lower corner of the meshed box (local axes)",
    )
    bounds_max: FloatVectorProperty(
        name="Bounds Max",
        size=3,
        subtype="XYZ",
        default=(1.0, 1.0, 1.0),
        update=_bounds_update,
        description="Upper corner of the meshed box (local axes)",
    )
    resolution: IntProperty(
        name="Resolution",
        min=RESOLUTION_MIN,
        max=RESOLUTION_MAX,
        soft_max=RESOLUTION_SOFT_MAX,
        default=96,
        update=_setting_update,
        description="Grid nodes along the longest side of the bounds",
    )
    sturm: BoolProperty(
        name="Sturm",
        default=False,
        update=_setting_update,
        description="Use the slower, exact Sturm root isolation (POV's sturm keyword)",
    )
    refine: EnumProperty(name="Refine", items=REFINE_ITEMS, default="AUTO", update=_setting_update)
    deviation_mode: EnumProperty(
        name="Meshing",
        items=DEVIATION_ITEMS,
        default="GRID",
        update=_setting_update,
        description="Mesh on a grid, or to a max deviation from the exact surface (relative or absolute)",
    )
    max_deviation: FloatProperty(
        name="Max Deviation",
        min=1e-12,
        soft_min=1e-6,
        default=1e-3,
        precision=6,
        step=0.01,
        subtype="DISTANCE",
        update=_setting_update,
        description="Largest distance from any point of the mesh to the exact surface (object units)",
    )
    max_deviation_relative: FloatProperty(
        name="Max Deviation (Fraction)",
        min=TOLERANCE_MIN_RELATIVE,
        max=0.1,
        soft_min=1e-6,
        default=1e-4,
        precision=6,
        step=0.001,
        update=_setting_update,
        description="Largest distance from any point of the mesh to the exact surface, as a fraction of the "
        "longest side of the bounds",
    )
    inverse: BoolProperty(
        name="Inverse", default=False, update=_tag, description="Swap inside and outside (POV's inverse keyword)"
    )
    live: BoolProperty(
        name="Live",
        default=True,
        update=_tag,
        description="Remesh automatically whenever something this object depends on changes",
    )
    accuracy: EnumProperty(
        name="Accuracy",
        items=ACCURACY_ITEMS,
        default="CUSTOM",  # new objects mesh on their grid (README: why tolerance is not the default yet)
        update=_accuracy_update,
    )
    operation: EnumProperty(name="Operation", items=OPERATION_ITEMS, default="UNION", update=_tag)
    operands: CollectionProperty(type=PolyprimOperand)
    packed: StringProperty(
        name="Packed Operands",
        default="",
        options={"HIDDEN"},
        description="An imported tree kept in the result until its operands are expanded into objects (JSON)",
    )
    bounds_empty: PointerProperty(
        type=bpy.types.Object,
        name="Bounds Empty",
        description="Box-display empty whose box sets the bounds in the viewport",
    )
    preset: StringProperty(name="Preset", default="")

    # Term editor: the term chosen by its exponents, its value as exact text.
    term_i: IntProperty(name="x^", min=0, max=MAX_ORDER, default=0)
    term_j: IntProperty(name="y^", min=0, max=MAX_ORDER, default=0)
    term_k: IntProperty(name="z^", min=0, max=MAX_ORDER, default=0)
    term_value: StringProperty(
        name="Coefficient",
        get=_get_term_value,
        set=_set_term_value,
        description="Coefficient of the chosen term (exact decimal)",
    )

    # Figures of the last meshing.
    mesh_hash: StringProperty(default="", options={"HIDDEN"})
    remesh_count: IntProperty(default=0, options={"HIDDEN"})
    stat_time_ms: FloatProperty(name="Time (ms)", default=0.0)
    stat_core_ms: FloatProperty(name="Core time (ms)", default=0.0)
    stat_vertices: IntProperty(name="Vertices", default=0)
    stat_triangles: IntProperty(name="Triangles", default=0)
    stat_error: FloatProperty(name="Vertex error", default=0.0, precision=6)
    stat_hidden: IntProperty(name="Hidden crossings", default=-1)
    stat_detached: IntProperty(name="Detached hidden crossings", default=-1)
    stat_resolution: IntProperty(name="Final resolution", default=0)
    stat_tolerance: FloatProperty(name="Asked max deviation", default=-1.0)
    stat_deviation: FloatProperty(name="Certified max deviation", default=-1.0)
    stat_deviation_sampled: FloatProperty(name="Sampled max deviation", default=-1.0)
    stat_uncertified: IntProperty(name="Uncertified triangles", default=0)
    stat_warning: StringProperty(name="Tolerance warning", default="")
    # What each accuracy preset last took on this object (slots in ACCURACY's order; -1 never meshed).
    preset_ms: FloatVectorProperty(name="Preset times (ms)", size=3, default=(-1.0, -1.0, -1.0))
    preset_triangles: IntVectorProperty(name="Preset triangles", size=3, default=(-1, -1, -1))
    last_message: StringProperty(name="Message", default="")

    # ------------------------------------------------------------------ exact coefficients
    def _store(self, values, order):
        if self.kind == "PLANE" and order == 1:
            values = plane_fixed_point(values)
        self["coefficients_exact"] = [float(v) for v in values]
        self["coefficients_order"] = int(order)

    def _get_coefficients(self):
        data = self.get("coefficients_exact")
        return [] if data is None else list(data)

    def _set_coefficients(self, values):
        vals = [float(v) for v in values]
        need = term_count(self.order)
        if len(vals) != need:
            raise ValueError(f"a {self.kind.lower()} of order {self.order} needs {need} coefficients, got {len(vals)}")
        self._store(vals, self.order)
        _tag(self)

    coefficients = property(
        _get_coefficients,
        _set_coefficients,
        doc="The full POV vector (poly term order of ``order``) as exact float64 values.",
    )

    def set_polynomial(self, kind, coefficients, order=None):
        """Set kind, order and the full POV vector at once (exact).

        Parameters
        ----------
        kind : {'PLANE', 'QUADRIC', 'CUBIC', 'QUARTIC', 'POLY'}
        coefficients : sequence of float, length (n+1)(n+2)(n+3)/6
        order : int, optional
            Needed for 'POLY' only.
        """
        order = FIXED_ORDER.get(kind, order)
        if order is None:
            raise ValueError("a POLY needs its order")
        vals = [float(v) for v in coefficients]
        if len(vals) != term_count(order):
            raise ValueError(
                f"a {kind.lower()} of order {order} needs {term_count(order)} coefficients, got {len(vals)}"
            )
        self["kind"] = KIND_NUMBER[kind]  # raw: the kind update would remap
        self._store(vals, order)
        self.order = order
        _tag(self)

    def polynomial(self):
        """Return the :class:`Polynomial` in POV object axes (for a plane: the raw ``n·p − d``, not normalised)."""
        return Polynomial.from_pov_vector(self.coefficients, self.order)

    def set_term(self, i, j, k, value):
        """Set the coefficient of x^i y^j z^k (a POLY grows its order when needed; others report)."""
        i, j, k = int(i), int(j), int(k)
        if i + j + k > self.order:
            if self.kind != "POLY":
                self.last_message = f"x^{i} y^{j} z^{k} is above order {self.order}; make it a Poly first"
                return False
            self.order = i + j + k
        vals = self.coefficients
        vals[term_position(self.order, i, j, k)] = float(value)
        self._store(vals, self.order)
        _tag(self)
        return True

    def settings_key(self):
        """Bytes identifying everything the mesh of this leaf depends on (not its transform)."""
        parts = [
            self.kind,
            str(self.order),
            repr(self.coefficients),
            repr(tuple(self.bounds_min)),
            repr(tuple(self.bounds_max)),
            self.accuracy_key(),
            str(self.sturm),
            self.refine,
            str(self.inverse),
        ]
        return hashlib.sha1("|".join(parts).encode()).hexdigest()

    def accuracy_key(self):
        """Text identifying how finely the object is meshed: the resolution, or the max deviation asked.

        A grid keeps the key it always had (files saved before tolerance meshing do not remesh on load);
        to a tolerance the resolution does not matter (the core chooses its start grid).
        """
        if self.deviation_mode == "GRID":
            return str(self.resolution)
        value = self.max_deviation if self.deviation_mode == "ABSOLUTE" else self.max_deviation_relative
        return f"{self.deviation_mode}:{value!r}"


CLASSES = (PolyprimOperand, PolyprimSettings)


def register_properties():
    """Attach ``Object.polyprim`` (called after the classes are registered)."""
    bpy.types.Object.polyprim = PointerProperty(type=PolyprimSettings, name="Polyprim")


def unregister_properties():
    """Remove ``Object.polyprim``."""
    del bpy.types.Object.polyprim
