"""polyprims: POV-Ray's algebraic primitives (poly, cubic, quartic, quadric, plane) as exact meshes.

The pure core: NumPy, scikit-image and manifold3d only; it never imports ``bpy`` nor the
``operators`` package, and uses relative imports only so that it also works inside an extension
package (``bl_ext.<repo>.polyprims.polyprims``).
"""

from .errors import PolyprimsError, PovSyntaxError
from .polynomial import Polynomial
from .shapes import CSG, Poly, Shape
from .meshing import mesh
from .pov import Scene, dumps, load, loads

__all__ = [
    "PolyprimsError",
    "PovSyntaxError",
    "Polynomial",
    "Shape",
    "Poly",
    "CSG",
    "mesh",
    "loads",
    "load",
    "dumps",
    "Scene",
]
