"""What the mesh of a polyprim object depends on: its core shape, its box, its hash and its cost.

An object's ``Object.polyprim`` settings become a core shape in POV axes here (a leaf ``Poly`` or the
CSG of a boolean result's operands, placed relative to the result), together with the box it is
meshed in: a :class:`MeshJob`, the one record handed to ``polyprims.mesh``. :func:`object_hash`
digests everything that mesh depends on, so that the live handler remeshes only what changed.

Nothing here writes Blender data, and nothing here imports ``bpy``: objects are only read.
"""

import functools
import hashlib
from typing import NamedTuple

import numpy as np

from .. import polyprims as core
from ..polyprims import transforms as core_transforms
from ..polyprims.limits import MAX_NESTING
from . import axes


class MeshingError(Exception):
    """A user-facing failure while building or meshing an object (message is shown as it is)."""


#: Blender's boolean operation enum -> the core's CSG operation.
OPS = {"UNION": "union", "INTERSECT": "intersection", "DIFFERENCE": "difference", "MERGE": "merge"}


def pov_values(pg):
    """Return the ``values`` argument of ``polyprims.Poly.from_pov`` for the object's kind (exact copies)."""
    c = pg.coefficients
    if pg.kind == "PLANE":
        return [c[0], c[1], c[2], -c[3]]
    if pg.kind == "QUADRIC":
        abc, def_, ghi, j = pg.polynomial().to_quadric()
        return [*abc, *def_, *ghi, j]
    return c


def leaf_shape(obj):
    """Return the core ``Poly`` of a leaf object, in its own POV object axes (no transform)."""
    pg = obj.polyprim
    kind = pg.kind.lower()
    try:
        shape = core.Poly.from_pov(kind, pov_values(pg), order=pg.order if kind == "poly" else None)
    except ValueError as exc:
        raise MeshingError(f"{obj.name}: {exc}") from exc
    shape.inverse = bool(pg.inverse)
    shape.sturm = bool(pg.sturm)
    shape.name = obj.name
    return shape


def local_bounds_pov(obj):
    """Return the object's bounds box in POV object axes, ``((x0, y0, z0), (x1, y1, z1))``."""
    pg = obj.polyprim
    lo, hi = np.array(pg.bounds_min, float), np.array(pg.bounds_max, float)
    if np.any(hi <= lo):
        raise MeshingError(
            f"{obj.name}: bounds max must exceed bounds min on every axis "
            f"(min {tuple(np.round(lo, 4))}, max {tuple(np.round(hi, 4))})"
        )
    return axes.blender_to_pov_bounds(lo, hi)


@functools.lru_cache(maxsize=256)
def box_shape(bounds):
    """Return the box ``bounds`` (POV axes, a pair of 3-tuples) as a shape: six planes, finite bounds.

    Used as ``bounded_by`` of operand leaves, which in the core limits the box a leaf is meshed in, and
    as the box of an exported leaf. Cached (the core never changes a shape it is given, and transforming
    one copies it): every remesh of a boolean asks for the boxes of all its operands again.
    """
    (x0, y0, z0), (x1, y1, z1) = bounds
    planes = [
        core.Poly.from_pov("plane", v)
        for v in ((-1, 0, 0, -x0), (1, 0, 0, x1), (0, -1, 0, -y0), (0, 1, 0, y1), (0, 0, -1, -z0), (0, 0, 1, z1))
    ]
    return core.CSG("intersection", planes, local_bounds=bounds)


def relative_matrix(obj, frame):
    """Return the POV 4x4 matrix taking ``obj``'s local POV axes to ``frame``'s local POV axes."""
    rel = np.array(frame.matrix_world.inverted() @ obj.matrix_world, dtype=np.float64)
    return axes.blender_to_pov_matrix(rel)


def operand_objects(obj):
    """Return the operand objects of a boolean result that still exist, in order."""
    return [item.object for item in obj.polyprim.operands if item.object is not None]


def check_nesting(obj, depth):
    """Raise :class:`MeshingError` when booleans are nested deeper than the core's limit (a cycle, usually)."""
    if depth > MAX_NESTING:
        raise MeshingError(f"{obj.name}: booleans nested more than {MAX_NESTING} deep (a cycle?)")


def solid_shape(obj, frame, *, _depth=0):
    """Return the solid an object shows, as a core shape in ``frame``'s local POV axes.

    A leaf shows ``{f < 0}`` cut to its bounds box: it becomes the ``Poly`` with that box as
    ``bounded_by``, which makes the core mesh it as a solid closed within the box (the core grows
    each operand's box by a quarter grid step per operand visited before it, so that box faces of
    different operands never coincide: cut faces may sit up to that far out). An inverse leaf is
    intersected with its box instead (see the comment in the code). A boolean result
    becomes the CSG of its operands' solids.

    Returns
    -------
    (shape, bounds) : the core shape and its finite box in ``frame``'s POV axes.
    """
    check_nesting(obj, _depth)
    pg = obj.polyprim
    matrix = relative_matrix(obj, frame)
    if pg.kind == "CSG":
        shape, bounds = boolean_shape(obj, _depth=_depth + 1)
    else:
        bounds = local_bounds_pov(obj)
        shape = leaf_shape(obj)
        if pg.inverse:
            # The core complements an inverse leaf within its node's box, not within bounded_by, so an
            # inverse operand is cut to its box by a real intersection (exact, but six plane leaves more).
            shape = core.CSG("intersection", [shape, box_shape(bounds)])
        else:
            shape.bounded_by = box_shape(bounds)
    shape.name = obj.name
    if not np.array_equal(matrix, np.eye(4)):
        shape = shape.transformed(matrix)
        bounds = transform_bounds(bounds, matrix)
    return shape, bounds


def boolean_shape(obj, *, _depth=0):
    """``(CSG of the operands' solids, its box)`` of a boolean result, in its own POV axes."""
    parts = [solid_shape(o, obj, _depth=_depth) for o in operand_objects(obj)]
    if not parts:
        raise MeshingError(f"{obj.name}: a boolean result needs at least one operand")
    shape = core.CSG(OPS[obj.polyprim.operation], [p for p, _ in parts])
    bounds = combine_bounds(obj.polyprim.operation, [b for _, b in parts])
    if bounds is None:
        raise MeshingError(
            f"{obj.name}: the operands' bounds do not overlap, so the {OPS[obj.polyprim.operation]} "
            "is empty; move the operands or enlarge their bounds"
        )
    return shape, bounds


def transform_bounds(bounds, matrix):
    """Return the axis-aligned box around the 8 corners of ``bounds`` mapped by the 4x4 ``matrix``, as two tuples."""
    lo, hi = core_transforms.transform_bounds(bounds, np.asarray(matrix, dtype=np.float64))
    return tuple(lo), tuple(hi)


def combine_bounds(operation, boxes):
    """Return the box that holds ``operation`` of solids inside ``boxes``, or None when it is empty."""
    lo = np.array([b[0] for b in boxes], float)
    hi = np.array([b[1] for b in boxes], float)
    if operation == "INTERSECT":
        box = lo.max(axis=0), hi.min(axis=0)
    elif operation == "DIFFERENCE":
        box = lo[0], hi[0]
    else:
        box = lo.min(axis=0), hi.max(axis=0)
    if np.any(box[1] <= box[0]):
        return None
    return tuple(box[0]), tuple(box[1])


class MeshJob(NamedTuple):
    """Everything ``polyprims.mesh`` needs for one object: shape and box in its POV axes, grid, options."""

    shape: object
    bounds: tuple
    resolution: int
    options: dict

    def run(self):
        """Mesh it: the only place where the add-on calls ``polyprims.mesh``."""
        return core.mesh(self.shape, bounds=self.bounds, resolution=self.resolution, **self.options)


def mesh_job(obj):
    """Return the :class:`MeshJob` of ``obj``.

    For a leaf the shape is its bare ``Poly`` meshed in its bounds (the mesher closes the solid at
    the box); for a boolean result the shape is the CSG of its operands' solids (see :func:`solid_shape`).
    """
    pg = obj.polyprim
    if pg.kind == "CSG":
        shape, bounds = boolean_shape(obj)
        # Pad so that no operand's box face lies exactly on the meshing box.
        pad = 1e-3 * float(np.max(np.subtract(bounds[1], bounds[0])))
        bounds = (tuple(np.subtract(bounds[0], pad)), tuple(np.add(bounds[1], pad)))
        # One grid step for the whole tree (set from the operands at creation).
        return MeshJob(shape, bounds, int(pg.resolution), {})
    return MeshJob(leaf_shape(obj), local_bounds_pov(obj), int(pg.resolution), mesh_options(pg))


def mesh_options(pg):
    """Return the mesher options for ``polyprims.mesh`` from the settings."""
    return {"solver": "sturm" if pg.sturm else "auto", "refine": "off" if pg.refine == "OFF" else "auto"}


def object_hash(obj, *, _depth=0):
    """Return a hex digest of everything the mesh of ``obj`` depends on (for a leaf: not its own transform)."""
    pg = obj.polyprim
    if pg.kind != "CSG":
        return pg.settings_key()
    h = hashlib.sha1(f"CSG|{pg.operation}|{pg.resolution}".encode())
    if _depth > MAX_NESTING:
        return h.hexdigest()  # meshing reports the cycle; the hash only has to end
    for o in operand_objects(obj):
        h.update(o.name.encode())
        h.update(object_hash(o, _depth=_depth + 1).encode())
        h.update(np.array(obj.matrix_world.inverted() @ o.matrix_world, dtype=np.float64).tobytes())
    return h.hexdigest()


def estimated_cells(obj):
    """Return the rough cost of meshing ``obj``: grid cells times the number of leaves."""
    pg = obj.polyprim
    if pg.kind == "CSG":
        ops = operand_objects(obj)
        return sum(estimated_cells(o) for o in ops) if ops else 0
    lo, hi = np.array(pg.bounds_min, float), np.array(pg.bounds_max, float)
    ext = np.maximum(hi - lo, 1e-12)
    cells = np.maximum(np.round(ext / ext.max() * pg.resolution), 1)
    return float(np.prod(cells))
