"""Named polynomial surfaces for the add-on's Add menu, derived here from their equations.

Each preset is a :class:`Preset`: the polynomial (in POV-Ray's object space: left-handed, y up),
the box it is meant to be meshed in, and a short description. The coefficients are computed by
polynomial arithmetic from the textbook equation, never typed in, so the equation in the
docstring is the whole truth. Surfaces of revolution and extrusions use POV's y axis as their
axis where it matters (it becomes Blender's z axis).

The inside of every preset is where the polynomial is negative, as POV-Ray has it; the sign of
each equation is chosen so that the "solid" one expects (ball, torus tube, heart) is inside.
"""

from dataclasses import dataclass
from math import sqrt

from .polynomial import Polynomial


@dataclass(frozen=True)
class Preset:
    """A named surface: ``polynomial`` < 0 inside, meant to be meshed inside ``bounds`` (POV axes)."""

    name: str
    label: str
    description: str
    polynomial: Polynomial
    bounds: tuple

    @property
    def kind(self):
        """The POV primitive that holds it: 'PLANE', 'QUADRIC', 'CUBIC', 'QUARTIC' or 'POLY'."""
        return kind_for_order(self.polynomial.order)


def kind_for_order(order):
    """Return the natural POV primitive kind for a polynomial of this order (1 plane ... 5+ poly)."""
    return {1: "PLANE", 2: "QUADRIC", 3: "CUBIC", 4: "QUARTIC"}.get(int(order), "POLY")


def _xyz():
    one = {(0, 0, 0): 1.0}
    return (
        Polynomial.from_terms({(1, 0, 0): 1.0}),
        Polynomial.from_terms({(0, 1, 0): 1.0}),
        Polynomial.from_terms({(0, 0, 1): 1.0}),
        Polynomial.from_terms(one),
    )


def _box(x, y, z):
    return ((-x, -y, -z), (x, y, z))


def _build():
    x, y, z, one = _xyz()
    r2 = x**2 + y**2 + z**2
    out = []

    def add(name, label, description, poly, bounds):
        # Arithmetic adds declared orders (x * y is declared order 2 + ...): keep the true degree.
        out.append(Preset(name, label, description, poly.tight(), bounds))

    big_r, small_r = 1.0, 0.35
    add(
        "TORUS",
        "Torus",
        "(x²+y²+z²+R²−r²)² − 4R²(x²+z²), R = 1, r = 0.35, around the y axis",
        (r2 + (big_r**2 - small_r**2)) ** 2 - (x**2 + z**2) * (4 * big_r**2),
        _box(1.45, 0.45, 1.45),
    )
    add("SPHERE", "Sphere", "x² + y² + z² − 1", r2 - 1.0, _box(1.2, 1.2, 1.2))
    add(
        "ROMAN",
        "Steiner's Roman Surface",
        "x²y² + y²z² + z²x² − xyz (double lines, pinch points)",
        x**2 * y**2 + y**2 * z**2 + z**2 * x**2 - x * y * z,
        _box(0.6, 0.6, 0.6),
    )

    mu2 = 1.3
    lam = (3 * mu2 - 1) / (3 - mu2)
    s2 = sqrt(2.0)
    p, q = one - z - x * s2, one - z + x * s2
    r, s = one + z + y * s2, one + z - y * s2
    add(
        "KUMMER",
        "Kummer Quartic",
        "(x²+y²+z²−μ²)² − λ·pqrs, μ² = 1.3, λ = (3μ²−1)/(3−μ²) (16 nodes)",
        (r2 - mu2) ** 2 - p * q * r * s * lam,
        _box(2.5, 2.5, 2.5),
    )

    phi = (1 + sqrt(5.0)) / 2
    add(
        "BARTH",
        "Barth Sextic",
        "4(φ²x²−y²)(φ²y²−z²)(φ²z²−x²) − (1+2φ)(x²+y²+z²−1)² (65 nodes)",
        (x**2 * phi**2 - y**2) * (y**2 * phi**2 - z**2) * (z**2 * phi**2 - x**2) * 4.0
        - (r2 - 1.0) ** 2 * (1 + 2 * phi),
        _box(1.6, 1.6, 1.6),
    )
    add("CAYLEY", "Cayley Cubic", "x² + y² + z² − 2xyz − 1 (4 nodes)", r2 - x * y * z * 2.0 - 1.0, _box(2.0, 2.0, 2.0))
    add(
        "CLEBSCH",
        "Clebsch Cubic",
        "81(x³+y³+z³) − 189(x²y+x²z+y²x+y²z+z²x+z²y) + 54xyz + 126(xy+yz+zx) − 9(x²+y²+z²) − 9(x+y+z) + 1",
        (x**3 + y**3 + z**3) * 81.0
        - (x**2 * y + x**2 * z + y**2 * x + y**2 * z + z**2 * x + z**2 * y) * 189.0
        + x * y * z * 54.0
        + (x * y + y * z + z * x) * 126.0
        - r2 * 9.0
        - (x + y + z) * 9.0
        + 1.0,
        _box(1.2, 1.2, 1.2),
    )
    add(
        "MONKEY_SADDLE",
        "Monkey Saddle",
        "y − (x³ − 3xz²), solid below the saddle",
        y - (x**3 - x * z**2 * 3.0),
        ((-1.0, -2.2, -1.0), (1.0, 2.2, 1.0)),
    )
    add(
        "FOLIUM",
        "Folium of Descartes",
        "x³ + z³ − 3xz, the curve extruded along y (its loop is inside)",
        x**3 + z**3 - x * z * 3.0,
        ((-2.0, -0.5, -2.0), (2.0, 0.5, 2.0)),
    )
    add(
        "LEMNISCATE",
        "Lemniscate of Bernoulli",
        "(x²+y²+z²)² − 2(x²−y²−z²), revolved about the x axis",
        r2**2 - (x**2 - y**2 - z**2) * 2.0,
        ((-1.5, -0.45, -0.45), (1.5, 0.45, 0.45)),
    )
    add(
        "PIRIFORM",
        "Piriform",
        "x⁴ − x³ + y² + z², the pear curve revolved about the x axis",
        x**4 - x**3 + y**2 + z**2,
        ((-0.2, -0.4, -0.4), (1.2, 0.4, 0.4)),
    )
    add(
        "WITCH",
        "Witch of Agnesi",
        "y(x² + z² + 1) − 1, revolved about the y axis (solid under the hat)",
        y * (x**2 + z**2 + 1.0) - 1.0,
        ((-3.0, 0.0, -3.0), (3.0, 1.1, 3.0)),
    )
    # Helicoid x sin(y) − z cos(y) = 0 with sin and cos replaced by Taylor polynomials (order 7),
    # accurate to 1e-2 over the half turn |y| <= pi/2.
    sin_y = y - y**3 * (1 / 6) + y**5 * (1 / 120)
    cos_y = one - y**2 * 0.5 + y**4 * (1 / 24) - y**6 * (1 / 720)
    add(
        "HELIX",
        "Helix (Helicoid)",
        "x·sin(y) − z·cos(y) with Taylor sin, cos (half a turn about y)",
        x * sin_y - z * cos_y,
        ((-1.0, -1.5, -1.0), (1.0, 1.5, 1.0)),
    )
    add(
        "HEART",
        "Heart",
        "(x² + y² + 9/4 z² − 1)³ − x²y³ − 9/80 z²y³ (Taubin's heart, y up)",
        (x**2 + y**2 + z**2 * 2.25 - 1.0) ** 3 - x**2 * y**3 - z**2 * y**3 * (9 / 80),
        ((-1.3, -1.1, -0.8), (1.3, 1.3, 0.8)),
    )
    return {p.name: p for p in out}


_PRESETS = None


def presets():
    """All presets as an ordered dict ``name -> Preset`` (built once, on first use)."""
    global _PRESETS
    if _PRESETS is None:
        _PRESETS = _build()
    return _PRESETS


def get(name):
    """Return the preset called ``name`` (case-insensitive); ``KeyError`` lists the valid names."""
    table = presets()
    key = str(name).upper()
    if key not in table:
        raise KeyError(f"unknown preset {name!r}; choose one of {', '.join(table)}")
    return table[key]


def default_polynomial(kind, order=None):
    """Return a starting polynomial and POV bounds for a bare kind from the Add menu.

    Parameters
    ----------
    kind : {'PLANE', 'QUADRIC', 'CUBIC', 'QUARTIC', 'POLY'}
    order : int, optional
        Only for 'POLY' (2..35, default 5).

    Returns
    -------
    (Polynomial, bounds)
    """
    x, y, z, one = _xyz()
    kind = kind.upper()
    if kind == "PLANE":
        return y.tight(), _box(1.0, 1.0, 1.0)
    if kind == "QUADRIC":
        return (x**2 + y**2 + z**2 - 1.0).tight(), _box(1.2, 1.2, 1.2)
    if kind == "CUBIC":
        return presets()["CAYLEY"].polynomial, presets()["CAYLEY"].bounds
    if kind == "QUARTIC":
        return presets()["TORUS"].polynomial, presets()["TORUS"].bounds
    if kind == "POLY":
        n = 5 if order is None else int(order)
        even = max(2, n - n % 2)
        poly = (x**even + y**even + z**even - 1.0).tight().padded(n)
        return poly, _box(1.2, 1.2, 1.2)
    raise ValueError(f"kind must be one of PLANE, QUADRIC, CUBIC, QUARTIC, POLY; got {kind!r}")
