"""Object statements of POV-Ray's SDL: the polynomial family, the primitives that are polynomial solids, CSG.

``poly``, ``cubic``, ``quartic``, ``quadric``, ``polynomial`` and ``plane`` become :class:`~polyprims.shapes.Poly`
leaves as written. ``sphere`` and ``torus`` become a unit quadric/quartic with a transform (which keeps
their coefficients well scaled wherever they are), ``box`` an intersection of six planes, ``cylinder`` and
``cone`` a quadric intersected with two planes (or, when ``open``, clipped by them so the ends stay open;
such a leaf is marked ``pov_solid_clips = 2`` because POV-Ray's ``inside()`` still sees the closed solid).
``inverse`` and ``difference`` follow POV-Ray exactly, also over clipped shapes (see
:mod:`polyprims.pov.semantics`). Other object types (blob, mesh, text...) are skipped with a warning naming
their location.
"""

from __future__ import annotations

import numpy as np

from .. import transforms
from ..errors import PolyprimsError
from ..limits import MAX_ORDER
from ..polynomial import Polynomial, term_count
from ..shapes import CSG, Poly, Shape
from .contract import ParserBase, Value
from .lexer import EOF, ID, Token
from . import bounds
from .semantics import povray_difference, povray_invert
from .expressions import UnknownValueError
from .values import Pigment, PovArray, SkippedObject, Texture, TransformValue, Unknown, article

__all__ = ["ObjectParser", "MODELLED_OBJECTS", "SKIPPED_OBJECTS"]

MODELLED_OBJECTS = {
    "poly",
    "cubic",
    "quartic",
    "quadric",
    "polynomial",
    "plane",
    "sphere",
    "box",
    "cylinder",
    "cone",
    "torus",
    "union",
    "intersection",
    "difference",
    "merge",
    "object",
}
SKIPPED_OBJECTS = {
    "bicubic_patch",
    "blob",
    "disc",
    "height_field",
    "isosurface",
    "julia_fractal",
    "lathe",
    "mesh",
    "mesh2",
    "parametric",
    "polygon",
    "prism",
    "smooth_triangle",
    "sor",
    "sphere_sweep",
    "superellipsoid",
    "text",
    "triangle",
    "light_group",
    "lemon",
    "ovus",
    "light_source",
}
_FLAG_MODS = {
    "hollow",
    "no_shadow",
    "no_image",
    "no_reflection",
    "double_illuminate",
    "no_radiosity",
    "cutaway_textures",
    "uv_mapping",
    "split_union",
}
_BLOCK_MODS = {"finish", "normal", "interior", "photons", "radiosity"}
_MODIFIERS = {  # modifier word -> ObjectParser method applying it
    "inverse": "_m_inverse",
    "sturm": "_m_sturm",
    "clipped_by": "_m_clipped_by",
    "bounded_by": "_m_bounded_by",
    "pigment": "_m_pigment",
    "texture": "_m_texture",
    "material": "_m_texture",
    "interior_texture": "_m_texture",
}


def _y_to(axis):
    """4x4 rotation taking +y to the unit vector ``axis``."""
    a = axis / np.linalg.norm(axis)
    cos = float(np.clip(a[1], -1.0, 1.0))
    m = np.eye(4)
    if cos > 1.0 - 1e-15:
        return m
    if cos < -1.0 + 1e-15:
        m[1, 1] = m[2, 2] = -1.0
        return m
    k = np.cross([0.0, 1.0, 0.0], a)
    s = np.linalg.norm(k)
    k = k / s
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    m[:3, :3] = np.eye(3) + s * kx + (1.0 - cos) * (kx @ kx)
    return m


def _unit(n):
    return np.eye(3)[n]


def _skipped_unknown(skipped, context):
    """Return the Unknown that a shape holding the skipped object ``skipped`` (in ``context``) stands for."""
    if skipped.unknown is not None:
        return skipped.unknown
    return Unknown(f"{article(context)} holding {article(skipped.kind)} (not modelled by polyprims)", skipped.where)


def _carry_state(old, new):
    """Give ``new`` (a restructured ``old``) the parse-time state recorded on ``old`` (POV-Ray box, unknowns)."""
    for name in ("pov_box", "pov_prim", "pov_inverted", "pov_unknown"):
        if name in old.__dict__:
            setattr(new, name, getattr(old, name))


class ObjectParser(ParserBase):
    """Object parsing; mixed into :class:`polyprims.pov.parser.Parser` (see :mod:`polyprims.pov.contract`)."""

    def starts_object(self, tok: Token) -> bool:
        """Tell whether ``tok`` begins an object statement (a keyword, or a declared object)."""
        if tok.kind != ID:
            return False
        if self.is_declared(tok.value):
            value = self.lookup(tok.value)
            if isinstance(value, PovArray):  # an array element may be an object
                return self.next_is_sym("[") and any(isinstance(v, (Shape, SkippedObject, Unknown)) for v in value.data)
            return isinstance(value, (Shape, SkippedObject, Unknown))
        return tok.value in MODELLED_OBJECTS or tok.value in SKIPPED_OBJECTS

    def parse_object(self, tok: Token) -> Value:
        """Read the object that starts with ``tok`` (already read); a Shape or a SkippedObject."""
        kw = tok.value
        if self.is_declared(kw):
            value = self.identifier_value(tok)
            if type(value) is Unknown:  # made unknown by a construct whose condition is unknown
                return SkippedObject("object", tok.where(), unknown=value)
            if not isinstance(value, (Shape, SkippedObject)):
                self.error(f"'{kw}' is not an object", tok)
            return value.copy() if isinstance(value, Shape) else value
        if kw in SKIPPED_OBJECTS:
            self.skip_block()
            return SkippedObject(kw, tok.where())
        self.expect_sym("{")
        depth = self.brace_depth
        self.object_depth += 1
        try:
            if kw in ("union", "intersection", "difference", "merge"):
                return self._csg(kw, tok)
            if kw == "object":
                return self._object_statement(tok)
            try:
                shape = getattr(self, "_p_" + kw)(tok)
            except UnknownValueError:
                raise
            except PolyprimsError as exc:
                if hasattr(exc, "col"):
                    raise
                self.error(f"{kw}: {exc}", tok)
            return self._modifiers(shape, tok)
        except UnknownValueError as exc:  # the object depends on a value polyprims cannot compute: skip it
            self.skip_to_depth(depth - 1)
            return SkippedObject(kw, tok.where(), unknown=exc.unknown)
        finally:
            self.object_depth -= 1

    def use_object(self, value: Value, tok: Token, context: str) -> Value:
        """Return a parsed child or operand: the Shape, or None (with a warning) for a skipped object."""
        if isinstance(value, SkippedObject):
            origin = "" if value.where == tok.where() else f" (defined at {value.where})"
            if value.unknown is not None:
                why = f": it depends on {value.unknown.describe()}, which polyprims cannot compute"
            else:
                why = "" if value.kind == "light_source" else ": not a polynomial object"
            self.warn(f"skipped {value.kind}{origin}{context}{why}", tok)
            return None
        return value

    # -- the polynomial family ------------------------------------------------------------------

    def _coefficients(self, what, count):
        open_tok = self.expect_sym("<")
        values = self.float_list(open_tok, f"unterminated coefficient list of {what}")
        for v in values:
            self.need_known(v, open_tok)
        if len(values) != count:
            self.error(f"{what} needs {count} coefficients, found {len(values)}", open_tok)
        return self._finite(values, open_tok)

    def _finite(self, values, tok):
        values = np.asarray(values, dtype=np.float64)
        if not np.all(np.isfinite(values)):
            self.error("coefficients must be finite", tok)
        return values

    def _comma(self):
        if self.peek().is_sym(","):
            self.tok()

    def _order(self, lo, what):
        t = self.peek()
        n = self.parse_int(f"the order of {what}")
        if not lo <= n <= MAX_ORDER:
            self.error(f"the order of {what} must be {lo} to {MAX_ORDER}, found {n}", t)
        self._comma()
        return n

    def _p_poly(self, tok):
        n = self._order(2, "poly")
        values = self._coefficients(f"poly of order {n}", term_count(n))
        return bounds.attach(Poly.from_pov("poly", values, order=n), "poly")

    def _p_cubic(self, tok):
        return bounds.attach(Poly.from_pov("cubic", self._coefficients("cubic", 20)), "poly")

    def _p_quartic(self, tok):
        return bounds.attach(Poly.from_pov("quartic", self._coefficients("quartic", 35)), "poly")

    def _p_quadric(self, tok):
        abc = self.parse_vector()
        self._comma()
        def_ = self.parse_vector()
        self._comma()
        ghi = self.parse_vector()
        self._comma()
        j = self.parse_float()
        values = self._finite([*abc, *def_, *ghi, j], tok)
        return bounds.attach(Poly.from_pov("quadric", values), "quadric", coefficients=values)

    def _p_polynomial(self, tok):
        n = self._order(1, "polynomial")
        terms = {}
        while self.peek().is_id("xyz"):
            at = self.tok()
            self.expect_sym("(")
            i = self.parse_int("an exponent")
            self._comma()
            j = self.parse_int("an exponent")
            self._comma()
            k = self.parse_int("an exponent")
            self.expect_sym(")")
            self.expect_sym(":")
            c = self.parse_float()
            if min(i, j, k) < 0 or i + j + k > n:
                self.error(f"term xyz({i},{j},{k}) does not fit a polynomial of order {n}", at)
            terms[(i, j, k)] = float(self._finite([c], at)[0])
            self._comma()
        return bounds.attach(Poly.from_terms(terms, order=n), "poly")

    def _p_plane(self, tok):
        normal = self.parse_vector()
        self._comma()
        d = self.parse_float()
        values = self._finite([*normal, d], tok)
        if not np.any(values[:3]):
            self.error("degenerate plane normal <0, 0, 0>", tok)
        return bounds.attach(Poly.from_pov("plane", values), "plane", normal=values[:3], distance=values[3])

    # -- primitives that are polynomial solids ------------------------------------------------

    def _p_sphere(self, tok):
        centre = self.parse_vector()
        self._comma()
        r = self.parse_float()
        self._finite([*centre, r], tok)
        if r == 0.0:
            self.error("sphere radius must be nonzero", tok)
        unit = Poly.from_pov(
            "quadric", [1, 1, 1, 0, 0, 0, 0, 0, 0, -1], source="sphere", local_bounds=((-1, -1, -1), (1, 1, 1))
        )
        shape = unit.transformed(transforms.translation(centre) @ transforms.scaling(abs(r)))
        return bounds.attach(shape, "sphere", center=centre, radius=r)

    def _p_torus(self, tok):
        big = self.parse_float()
        self._comma()
        small = self.parse_float()
        self._finite([big, small], tok)
        if big <= 0.0 or small <= 0.0:
            self.error(f"torus radii must be positive, found {big:g} and {small:g}", tok)
        r = small / big  # a torus of major radius 1, scaled: keeps the coefficients near 1
        x, y, z = (Polynomial.from_terms({e: 1.0}, order=1) for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1)))
        s = x * x + y * y + z * z + (1.0 - r * r)
        f = (s * s - (x * x + z * z) * 4.0).padded(4)
        unit = Poly(f, "quartic", source="torus", local_bounds=((-1 - r, -r, -1 - r), (1 + r, r, 1 + r)))
        return bounds.attach(unit.transformed(transforms.scaling(big)), "torus", major=big, minor=small)

    def _p_box(self, tok):
        a = self.parse_vector()
        self._comma()
        b = self.parse_vector()
        self._finite([*a, *b], tok)
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        planes = []
        for axis in range(3):
            planes.append(Poly.from_pov("plane", [*_unit(axis), hi[axis]]))
            planes.append(Poly.from_pov("plane", [*(-_unit(axis)), -lo[axis]]))
        return bounds.attach(CSG("intersection", planes, local_bounds=(lo, hi)), "box", lo=lo, hi=hi)

    def _p_cylinder(self, tok):
        base = self.parse_vector()
        self._comma()
        cap = self.parse_vector()
        self._comma()
        r = self.parse_float()
        self._finite([*base, *cap, r], tok)
        if r == 0.0:
            self.error("cylinder radius must be nonzero", tok)
        shape = self._cone_like(base, abs(r), cap, abs(r), tok, "cylinder")
        # POV-Ray names the first point the apex, the second the base
        return bounds.attach(shape, "cylinder", base=cap, base_radius=r, apex=base, apex_radius=r)

    def _p_cone(self, tok):
        base = self.parse_vector()
        self._comma()
        r1 = self.parse_float()
        self._comma()
        cap = self.parse_vector()
        self._comma()
        r2 = self.parse_float()
        self._finite([*base, r1, *cap, r2], tok)
        if r1 == 0.0 and r2 == 0.0:
            self.error("cone radii must not both be zero", tok)
        shape = self._cone_like(base, abs(r1), cap, abs(r2), tok, "cone")
        return bounds.attach(shape, "cone", base=cap, base_radius=r2, apex=base, apex_radius=r1)

    def _cone_like(self, base, r1, cap, r2, tok, kind):
        axis = cap - base
        length = float(np.linalg.norm(axis))
        if length == 0.0:
            self.error(f"degenerate {kind}: its two end points coincide", tok)
        is_open = False
        if self.peek().is_id("open"):
            self.tok()
            is_open = True
        k = r2 - r1  # radius r1 + k*y for y in [0, 1] along the axis
        side = Poly.from_pov("quadric", [1, -k * k, 1, 0, 0, 0, 0, -2 * r1 * k, 0, -r1 * r1], source=kind)
        top = Poly.from_pov("plane", [0, 1, 0, 1])
        bottom = Poly.from_pov("plane", [0, -1, 0, 0])
        m = transforms.translation(base) @ _y_to(axis) @ transforms.scaling([1.0, length, 1.0])
        rmax = max(r1, r2)
        a = axis / length
        ext = np.sqrt(np.clip(1.0 - a * a, 0.0, 1.0))
        lo = np.minimum(base - r1 * ext, cap - r2 * ext)
        hi = np.maximum(base + r1 * ext, cap + r2 * ext)
        if is_open:
            side.clipped_by = [top, bottom]
            side.pov_solid_clips = 2  # to POV-Ray's inside() it is still the closed solid
            side.local_bounds = (np.array([-rmax, 0.0, -rmax]), np.array([rmax, 1.0, rmax]))
            return side.transformed(m)
        solid = CSG("intersection", [side, top, bottom]).transformed(m)
        solid.local_bounds = (lo, hi)
        return solid

    # -- CSG and object { } ---------------------------------------------------------------------

    def _csg(self, op, open_tok):
        children = []
        skipped_first = False
        unknown = None
        while True:
            t = self.tok()
            if self.starts_object(t):
                parsed = self.parse_object(t)
                child = self.use_object(parsed, t, f" in {op}")
                if child is None:
                    if parsed.kind != "light_source":
                        unknown = unknown or _skipped_unknown(parsed, op)
                    skipped_first = skipped_first or not children
                    if op == "intersection":
                        self.warn("intersection operand skipped: the result is larger than in POV-Ray", t)
                    continue
                children.append(child)
                continue
            self.unget(t)
            break
        if op == "difference" and skipped_first and children:
            self.warn("difference: its first operand was skipped, so the whole difference is skipped", open_tok)
            self._modifiers(CSG("union", []), open_tok)
            return SkippedObject("difference", open_tok.where())
        unknown = unknown or next((c.pov_unknown for c in children if getattr(c, "pov_unknown", None)), None)
        box = None if unknown else bounds.csg_box(op, children)
        node = povray_difference(children) if op == "difference" and children else CSG(op, children)
        node.pov_box, node.pov_prim, node.pov_inverted = box, None, False
        if unknown is not None:
            node.pov_unknown = unknown
        return self._modifiers(node, open_tok)

    def _object_statement(self, open_tok):
        t = self.tok()
        if not self.starts_object(t):
            if t.kind == ID and not self.is_declared(t.value):
                self.error(f"undeclared object identifier '{t.value}'", t)
            self.error(f"expected an object inside object {{ }}, found {t.describe()}", t)
        inner = self.parse_object(t)
        if isinstance(inner, SkippedObject):
            self._modifiers(CSG("union", []), open_tok)
            return inner
        return self._modifiers(inner, open_tok)

    # -- modifiers ----------------------------------------------------------------------------

    def _modifiers(self, shape, open_tok):
        """Read object modifiers up to the closing '}' and apply them to ``shape`` (a fresh copy)."""
        while True:
            t = self.tok()
            if t.is_sym("}"):
                bounds.finish_modifiers(shape)
                return shape
            if t.kind == EOF:
                self.error(f"missing '}}' to close {open_tok.value} {{ opened at {open_tok.where()}", t)
            shape = self._modifier(shape, t)

    def parse_transform_item(self, t: Token) -> np.ndarray | None:
        """Read one transformation item starting with ``t``: its 4x4 matrix, or None if ``t`` is not one."""
        item = self._transform_item(t)
        return None if item is None else item[2]

    def _transform_item(self, t):
        """``(kind, vector, matrix)`` of the transformation item starting with ``t`` (kind as POV-Ray applies it)."""
        if not t.kind == ID:
            return None
        w = t.value
        if self.is_declared(w) and isinstance(self.lookup(w), TransformValue):
            return "transform", None, self.lookup(w).matrix.copy()
        if w == "translate":
            v = self.parse_vector()
            return w, v, transforms.translation(v)
        if w == "rotate":
            v = self.parse_vector()
            return w, v, transforms.rotation(v)
        if w == "scale":
            v = self.parse_vector()
            if np.any(v == 0.0):
                self.warn("scale by 0 changed to 1 (as POV-Ray does)", t)
                v = np.where(v == 0.0, 1.0, v)
            return w, v, transforms.scaling(v)
        if w == "matrix":
            return "transform", None, transforms.from_pov_matrix(self._coefficients("matrix", 12))
        if w == "transform":
            return "transform", None, self.parse_transform()
        return None

    def parse_transform(self) -> np.ndarray:
        """Read what follows ``transform`` (``{ items [inverse] }`` or a declared transform); the 4x4 matrix."""
        t = self.tok()
        if t.kind == ID and isinstance(self.lookup(t.value), TransformValue):
            m = self.lookup(t.value).matrix.copy()
            if self.peek().is_id("inverse"):
                self.tok()
                m = np.linalg.inv(m)
            return m
        if not t.is_sym("{"):
            self.error(f"expected '{{' or a transform identifier after transform, found {t.describe()}", t)
        m = np.eye(4)
        invert = False
        while True:
            item = self.tok()
            if item.is_sym("}"):
                break
            if item.kind == EOF:
                self.error("missing '}' to close transform {", t)
            if item.is_id("inverse"):
                invert = not invert
                continue
            step = self.parse_transform_item(item)
            if step is None:
                self.error(f"expected a transformation in transform {{ }}, found {item.describe()}", item)
            m = step @ m
        return np.linalg.inv(m) if invert else m

    def _optional_bool(self):
        if self.starts_expression(self.peek()):
            return abs(self.parse_float()) > 1e-10
        return True

    def _modifier(self, shape, t):
        try:
            item = self._transform_item(t)
        except PolyprimsError as exc:
            if hasattr(exc, "col"):
                raise
            self.error(str(exc), t)
        if item is not None:
            kind, vector, m = item
            shape = shape.transformed(m)
            bounds.transformed(shape, kind, vector, m)
            return shape
        w = t.value if t.kind == ID else None
        if w in _MODIFIERS:
            return getattr(self, _MODIFIERS[w])(shape, t)
        if w in _BLOCK_MODS:
            self.skip_block()
        elif w in _FLAG_MODS:
            self._optional_bool()
        elif w == "open":
            self.error("'open' must come right after the parameters of a cylinder or cone", t)
        else:
            if self.starts_object(t):
                self.error(f"an object cannot go here: {t.describe()} (only CSG holds several objects)", t)
            self.error(f"expected an object modifier or '}}', found {t.describe()}", t)
        return shape

    def _m_inverse(self, shape, t):
        result = povray_invert(shape)
        if result is not shape:
            _carry_state(shape, result)
        bounds.inverted(result)
        return result

    def _m_sturm(self, shape, t):
        flag = self._optional_bool()
        for leaf in [shape] if isinstance(shape, Poly) else shape.leaves():
            leaf.sturm = flag
        return shape

    def _m_clipped_by(self, shape, t):
        shape.clipped_by.extend(self._object_block("clipped_by", t, shape))
        bounds.clipped(shape)
        return shape

    def _m_bounded_by(self, shape, t):
        found = self._object_block("bounded_by", t, shape)
        if found:
            shape.bounded_by = found[0] if len(found) == 1 else CSG("intersection", found)
        return shape

    def _m_pigment(self, shape, t):
        color = self.parse_pigment_block()
        if color is not None:
            shape.pigment = tuple(float(c) for c in color)
        return shape

    def _m_texture(self, shape, t):
        color = self.parse_texture_block()
        if color is not None and t.value != "interior_texture":
            shape.pigment = tuple(float(c) for c in color)
        return shape

    def _object_block(self, what, t, shape):
        """``{ objects }`` of clipped_by/bounded_by (or ``{ bounded_by }`` / ``{ clipped_by }``)."""
        open_tok = self.expect_sym("{")
        found = []
        while True:
            c = self.tok()
            if c.is_sym("}"):
                return found
            if c.kind == EOF:
                self.error(f"missing '}}' to close {what} {{ opened at {open_tok.where()}", c)
            if what == "clipped_by" and c.is_id("bounded_by"):
                if shape.bounded_by is not None:
                    found.append(shape.bounded_by.copy())
                continue
            if what == "bounded_by" and c.is_id("clipped_by"):
                found.extend(s.copy() for s in shape.clipped_by)
                continue
            if not self.starts_object(c):
                self.error(f"expected an object in {what} {{ }}, found {c.describe()}", c)
            parsed = self.parse_object(c)
            obj = self.use_object(parsed, c, f" in {what}")
            if obj is not None:
                found.append(obj)
            elif parsed.kind != "light_source":  # the clipping or bounds are not fully known
                shape.pov_unknown = _skipped_unknown(parsed, what)

    # -- pigments and textures (only a plain colour is kept) --------------------------------------

    def parse_pigment_block(self) -> np.ndarray | None:
        """Read ``{ ... }`` of a pigment: its plain colour (5,) or None for a pattern; the rest is skipped."""
        self.expect_sym("{")
        t = self.peek()
        color = None
        if t.kind == ID and isinstance(self.lookup(t.value), Pigment):
            self.tok()
            color = self.lookup(t.value).color
        elif self.starts_expression(t) and not (t.kind == ID and t.value in self.pattern_words):
            color = self.parse_color()
        self.skip_block(opened=True)
        return color

    def parse_texture_block(self) -> np.ndarray | None:
        """Read ``{ ... }`` of a texture or material: the colour of its plain pigment, or None."""
        open_tok = self.expect_sym("{")
        color = None
        t = self.peek()
        if t.kind == ID and isinstance(self.lookup(t.value), Texture):
            self.tok()
            color = self.lookup(t.value).color
        while True:
            t = self.tok()
            if t.is_sym("}"):
                return color
            if t.kind == EOF:
                self.error(f"missing '}}' to close the block opened at {open_tok.where()}", t)
            if t.is_id("pigment"):
                c = self.parse_pigment_block()
                color = c if c is not None else color
            elif t.is_id("texture"):
                c = self.parse_texture_block()
                color = c if c is not None else color
            elif t.is_sym("{"):
                self.skip_block(opened=True)
