"""What the mesh of a polyprim object depends on: its core shape, its box, its hash and its cost.

An object's ``Object.polyprim`` settings become a core shape in POV axes here (a leaf ``Poly`` or the
CSG of a boolean result's operands, placed relative to the result), together with the box it is
meshed in: a :class:`MeshJob`, the one record handed to ``polyprims.mesh``. :func:`object_hash`
digests everything that mesh depends on, so that the live handler remeshes only what changed.

Packed results. An imported CSG tree is one object: its operands are kept *packed* in the result
(``polyprim.packed``, the import plan's records as JSON, :func:`polyprims.importplan.pack`) until the
user expands them into objects (``object.polyprim_expand``). A packed tree gives the same core shape,
bit for bit, as the objects it expands into: leaf boxes are stored as Blender stores bounds (float32),
and an expanded operand keeps its exact float64 placement (``polyprim["exact_placement"]``) for as
long as its own transform is the one it was given (Blender's matrices are float32).

Operands. An operand of a boolean result is shown as part of its top result: its solid in that
result's frame, meshed on the same lattice (bounds and resolution) and so from the same cached leaf
meshes, then moved into the operand's own axes (:func:`mesh_job`, ``MeshJob.placement``).

Nothing here writes Blender data, and nothing here imports ``bpy``: objects are only read.
"""

import functools
import hashlib
from typing import NamedTuple

import numpy as np

from .. import polyprims as core
from ..polyprims import importplan
from ..polyprims import transforms as core_transforms
from ..polyprims.importplan import LeafItem
from ..polyprims.limits import MAX_NESTING
from . import axes
from .session import SESSION

#: The max deviation of each accuracy preset, as a fraction of the longest side of the bounds. Draft meshes the
#: sphere and torus in a few tenths of a second (live editing), Standard in up to a second, Fine takes seconds
#: (background beyond a second; README, "Tolerance meshing in Blender").
ACCURACY = {"DRAFT": 1e-3, "STANDARD": 1e-4, "FINE": 1e-5}


class MeshingError(Exception):
    """A user-facing failure while building or meshing an object (message is shown as it is)."""


#: Blender's boolean operation enum -> the core's CSG operation.
OPS = {"UNION": "union", "INTERSECT": "intersection", "DIFFERENCE": "difference", "MERGE": "merge"}
CSG_OPS = {op: name for name, op in OPS.items()}  # core operation -> Blender enum


def pov_values(kind, coefficients, order):
    """Return the ``values`` of ``polyprims.Poly.from_pov`` for a stored vector of ``kind`` (exact copies)."""
    c = list(coefficients)
    if kind == "PLANE":
        return [c[0], c[1], c[2], -c[3]]
    if kind == "QUADRIC":
        abc, def_, ghi, j = core.Polynomial.from_pov_vector(c, order).to_quadric()
        return [*abc, *def_, *ghi, j]
    return c


def primitive(kind, coefficients, order, *, inverse, sturm, name):
    """Return the core ``Poly`` of a stored leaf (``kind`` as ``Object.polyprim.kind``), in its own POV axes."""
    try:
        shape = core.Poly.from_pov(
            kind.lower(), pov_values(kind, coefficients, order), order=order if kind == "POLY" else None
        )
    except ValueError as exc:
        raise MeshingError(f"{name}: {exc}") from exc
    shape.inverse = bool(inverse)
    shape.sturm = bool(sturm)
    shape.name = name
    return shape


def leaf_shape(obj):
    """Return the core ``Poly`` of a leaf object, in its own POV object axes (no transform)."""
    pg = obj.polyprim
    return primitive(pg.kind, pg.coefficients, pg.order, inverse=pg.inverse, sturm=pg.sturm, name=obj.name)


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
    """Return the POV 4x4 matrix taking ``obj``'s local POV axes to ``frame``'s local POV axes.

    An operand expanded from a packed result keeps its exact placement while its own transform (basis
    and parent inverse) is still the one it was given.
    """
    pg = obj.polyprim
    exact = pg.get("exact_placement")
    if exact is not None and obj.parent == frame and list(pg.get("exact_seen", ())) == placement_seen(obj):
        return np.array(exact, dtype=np.float64).reshape(4, 4)
    rel = np.array(frame.matrix_world.inverted() @ obj.matrix_world, dtype=np.float64)
    return axes.blender_to_pov_matrix(rel)


def placement_seen(obj):
    """Return what must stay as it was for an exact placement to hold: the parent inverse and the basis."""
    return [float(v) for row in (*obj.matrix_parent_inverse, *obj.matrix_basis) for v in row]


def operand_objects(obj):
    """Return the operand objects of a boolean result that still exist, in order."""
    return [item.object for item in obj.polyprim.operands if item.object is not None]


def owner(obj):
    """Return the boolean result ``obj`` is an operand of (its parent, when that lists it), or None."""
    parent = obj.parent
    if parent is not None and parent.polyprim.enabled and parent.polyprim.kind == "CSG":
        if any(item.object == obj for item in parent.polyprim.operands):
            return parent
    return None


def check_nesting(obj, depth):
    """Raise :class:`MeshingError` when booleans are nested deeper than the core's limit (a cycle, usually)."""
    if depth > MAX_NESTING:
        raise MeshingError(f"{obj.name}: booleans nested more than {MAX_NESTING} deep (a cycle?)")


def leaf_solid(poly, bounds):
    """Return the solid a leaf shows, ``{f < 0}`` of ``poly`` cut to ``bounds`` (its own POV axes), as a shape.

    ``poly`` becomes the ``Poly`` with that box as ``bounded_by``, which makes the core mesh it as a solid
    closed within the box grown by its padding (two grid steps: cut faces may sit that far out; a plane is
    cut exactly at the box). An inverse leaf is intersected with its box instead: the core complements an
    inverse leaf within its node's box, not within ``bounded_by``, so it is cut by a real intersection
    (the box, one exact polyhedron, and one boolean more).
    """
    if poly.inverse:
        return core.CSG("intersection", [poly, box_shape(bounds)], name=poly.name)
    poly.bounded_by = box_shape(bounds)
    return poly


def solid_shape(obj, frame, *, _depth=0, record=None):
    """Return the solid an object shows, as a core shape in ``frame``'s local POV axes.

    A leaf shows :func:`leaf_solid`; a boolean result the CSG of its operands' solids (or of its packed
    tree). ``record``, a dict, receives every object's solid by object name.

    Returns
    -------
    (shape, bounds) : the core shape and its finite box in ``frame``'s POV axes.
    """
    check_nesting(obj, _depth)
    pg = obj.polyprim
    matrix = relative_matrix(obj, frame)
    if pg.kind == "CSG":
        shape, bounds = boolean_shape(obj, _depth=_depth + 1, record=record)
    else:
        bounds = local_bounds_pov(obj)
        shape = leaf_solid(leaf_shape(obj), bounds)
    shape.name = obj.name
    if not np.array_equal(matrix, np.eye(4)):
        shape = shape.transformed(matrix)
        bounds = transform_bounds(bounds, matrix)
    if record is not None:
        record[obj.name] = shape
    return shape, bounds


def boolean_shape(obj, *, _depth=0, record=None):
    """``(CSG of the operands' solids, its box)`` of a boolean result, in its own POV axes."""
    pg = obj.polyprim
    if pg.packed:
        return tree_shape(packed_items(pg), name=obj.name)
    parts = [solid_shape(o, obj, _depth=_depth, record=record) for o in operand_objects(obj)]
    if not parts:
        raise MeshingError(f"{obj.name}: a boolean result needs at least one operand")
    return combined(pg.operation, parts, name=obj.name)


def combined(operation, parts, *, name):
    """Return ``(CSG, box)`` of ``operation`` (Blender enum) over ``parts``, a list of ``(shape, box)``."""
    shape = core.CSG(OPS[operation], [p for p, _ in parts])
    bounds = combine_bounds(operation, [b for _, b in parts])
    if bounds is None:
        raise MeshingError(
            f"{name}: the operands' bounds do not overlap, so the {OPS[operation]} "
            "is empty; move the operands or enlarge their bounds"
        )
    return shape, bounds


def packed_items(pg):
    """Return the plan records of a packed result (children before parents, the root last)."""
    return _unpack(pg.packed)


@functools.lru_cache(maxsize=16)
def _unpack(text):
    return importplan.unpack(text)


def tree_shape(items, *, name):
    """Return ``(shape, box)`` of a packed tree: the same shape as the objects it expands into (module docstring)."""
    built = []
    for item in items:
        if isinstance(item, LeafItem):
            poly = primitive(
                item.kind.upper(), item.coefficients, item.order, inverse=item.inverse, sturm=item.sturm, name=item.name
            )
            shape, bounds = leaf_solid(poly, item.bounds), item.bounds
            if not np.array_equal(item.transform, np.eye(4)):
                shape = shape.transformed(item.transform)
                bounds = transform_bounds(bounds, item.transform)
        else:
            shape, bounds = combined(CSG_OPS[item.op], [built[c] for c in item.children], name=item.label or name)
        shape.name = item.name
        built.append((shape, bounds))
    shape, bounds = built[-1]
    shape.name = name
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
    """Everything ``polyprims.mesh`` needs for one object: shape and box in its POV axes, grid, options.

    ``placement`` (a POV 4x4 matrix, or None) moves the mesh into the object's own axes afterwards: an
    operand is meshed in its top result's axes (see the module docstring). ``tolerance`` (POV units), when
    set, meshes to that max deviation instead of on the grid (the core then chooses its start grid);
    ``accuracy`` names the preset that tolerance is on the object's own mesh ('' for none).
    """

    shape: object
    bounds: tuple
    resolution: int
    options: dict
    placement: object = None
    tolerance: float | None = None
    accuracy: str = ""

    def run(self, progress=None):
        """Mesh it: the only place where the add-on calls ``polyprims.mesh``.

        ``progress(fraction, message)`` is the core's callback; an exception it raises cancels the meshing.
        """
        sizing = {"resolution": self.resolution} if self.tolerance is None else {"tolerance": self.tolerance}
        m = core.mesh(self.shape, bounds=self.bounds, progress=progress, **sizing, **self.options)
        return m if self.placement is None else m.transformed(self.placement)


def top_result(obj):
    """Return the outermost boolean result that ``obj`` is an operand of (through nested results), or ``obj``."""
    top, depth = obj, 0
    while (up := owner(top)) is not None:
        top, depth = up, depth + 1
        check_nesting(obj, depth)
    return top


def mesh_job(obj):
    """Return the :class:`MeshJob` of ``obj``.

    For a leaf the shape is its bare ``Poly`` meshed in its bounds (the mesher closes the solid at the
    box); for a boolean result the shape is the CSG of its operands' solids (see :func:`solid_shape`). An
    operand is meshed as part of its top result: its solid there (a one-operand union, so that the core
    meshes it as a tree operand), with the top result's bounds, resolution and options.
    """
    top = top_result(obj)
    if top is obj:
        return own_job(obj)
    job, record = top_job(top)
    if obj.name not in record:  # not reached from the top (a stale operand entry): meshed on its own
        return own_job(obj)
    shape = core.CSG("union", [record[obj.name]])
    return job._replace(shape=shape, placement=np.linalg.inv(placement_in(obj, top)), accuracy="")


def placement_in(obj, top):
    """Return the POV matrix from ``obj``'s axes to those of ``top``, a result it is inside (as its solid is placed)."""
    matrix, o = np.eye(4), obj
    while o is not top:
        up = owner(o)
        matrix = relative_matrix(o, up) @ matrix
        o = up
    return matrix


def top_job(top):
    """Return ``(MeshJob, solids by object name)`` of a top result, kept while its hash stays the same."""
    key = (top.name, object_hash(top))
    hit = SESSION.top_jobs.get(key)
    if hit is None:
        record = {}
        hit = (own_job(top, record=record), record)
        SESSION.top_jobs.clear()  # one top result at a time: operands of the same result follow each other
        SESSION.top_jobs[key] = hit
    return hit


def own_job(obj, *, record=None):
    """Return the :class:`MeshJob` of ``obj`` on its own (not as an operand); ``record`` as in :func:`solid_shape`."""
    pg = obj.polyprim
    if pg.kind == "CSG":
        shape, bounds = boolean_shape(obj, record=record)
        # Pad so that no operand's box face lies exactly on the meshing box.
        pad = 1e-3 * float(np.max(np.subtract(bounds[1], bounds[0])))
        tolerance = job_tolerance(pg, bounds)
        bounds = (tuple(np.subtract(bounds[0], pad)), tuple(np.add(bounds[1], pad)))
        # One grid step for the whole tree (set from the operands at creation).
        return MeshJob(shape, bounds, int(pg.resolution), {}, tolerance=tolerance, accuracy=preset_of(pg))
    shape, bounds = leaf_shape(obj), local_bounds_pov(obj)
    if pg.kind == "PLANE":  # a half-space needs no grid: the core's CSG layer cuts it exactly to the box
        shape = core.CSG("union", [leaf_solid(shape, bounds)])
    tolerance = job_tolerance(pg, bounds)
    return MeshJob(shape, bounds, int(pg.resolution), mesh_options(pg), tolerance=tolerance, accuracy=preset_of(pg))


def job_tolerance(pg, bounds):
    """Return the max deviation asked of an object meshed in ``bounds`` (POV axes), in POV units, or None (grid).

    A relative one is a fraction of the box's longest side (a boolean's: the box of its operands, before
    padding); an absolute one is in the object's units.
    """
    if pg.deviation_mode == "GRID":
        return None
    if pg.deviation_mode == "ABSOLUTE":
        return axes.blender_to_pov_length(pg.max_deviation)
    return float(pg.max_deviation_relative) * float(np.max(np.subtract(bounds[1], bounds[0])))


def preset_of(pg):
    """Return the accuracy preset whose tolerance the settings hold ('' for a grid or another tolerance).

    A relative max deviation set by hand to a preset's value counts as that preset, so that choosing the
    preset afterwards (which remeshes nothing) shows the time it took.
    """
    if pg.deviation_mode == "GRID":
        return ""
    if pg.accuracy != "CUSTOM":
        return pg.accuracy
    if pg.deviation_mode == "RELATIVE":
        for name, relative in ACCURACY.items():
            if abs(pg.max_deviation_relative - relative) <= 1e-6 * relative:  # the property is a float32
                return name
    return ""


def mesh_options(pg):
    """Return the mesher options for ``polyprims.mesh`` from the settings."""
    return {"solver": "sturm" if pg.sturm else "auto", "refine": "off" if pg.refine == "OFF" else "auto"}


def object_hash(obj, *, _depth=0):
    """Return a hex digest of everything the mesh of ``obj`` depends on (for a leaf: not its own transform).

    An operand is meshed with its top result's accuracy (:func:`mesh_job`), so that accuracy (the result's
    resolution or max deviation) is part of the operand's hash.
    """
    if _depth == 0:
        try:
            top = top_result(obj)
        except MeshingError:  # a cycle: meshing reports it
            top = obj
        if top is not obj:
            own = object_hash(obj, _depth=1)
            return hashlib.sha1(f"{own}|in {top.name}|{top.polyprim.accuracy_key()}".encode()).hexdigest()
    pg = obj.polyprim
    if pg.kind != "CSG":
        return pg.settings_key()
    h = hashlib.sha1(f"CSG|{pg.operation}|{pg.accuracy_key()}".encode())
    if pg.packed:
        h.update(pg.packed.encode())
        return h.hexdigest()
    if _depth > MAX_NESTING:
        return h.hexdigest()  # meshing reports the cycle; the hash only has to end
    for o in operand_objects(obj):
        h.update(o.name.encode())
        h.update(object_hash(o, _depth=_depth + 1).encode())
        h.update(relative_matrix(o, obj).tobytes())
    return h.hexdigest()


#: Grid cells the core meshes in a second, roughly: the unit in which :func:`estimated_cells` states costs.
CELLS_PER_SECOND = 4e6

#: Seconds that tolerance meshing of one primitive takes at 1e-4 of its box before anything was measured
#: (0.3 to 2 s for the presets; the time goes as 1 / tolerance, like the triangle count).
TOLERANCE_PRIOR_S = 0.5


def estimated_cells(obj):
    """Return the rough cost of meshing ``obj``: grid cells times the number of leaves.

    To a tolerance, the cost is the estimated time in grid cells' worth (:data:`CELLS_PER_SECOND`): the
    last tolerance run's core time scaled by the ratio of the tolerances, or a prior per primitive.
    """
    pg = obj.polyprim
    if pg.deviation_mode != "GRID" or owner(obj) is not None:  # an operand is meshed with its top result's job
        job = mesh_job(obj)
        if job.tolerance is not None:
            if pg.stat_tolerance > 0 and pg.stat_core_ms > 0:
                seconds = pg.stat_core_ms / 1000 * pg.stat_tolerance / job.tolerance
            else:
                size = float(np.max(np.subtract(job.bounds[1], job.bounds[0])))
                seconds = TOLERANCE_PRIOR_S * 1e-4 * size / job.tolerance * max(len(job.shape.leaves()), 1)
            return CELLS_PER_SECOND * seconds
    if pg.kind == "CSG":
        if pg.packed:
            return packed_cells(packed_items(pg), int(pg.resolution))
        ops = operand_objects(obj)
        return sum(estimated_cells(o) for o in ops) if ops else 0
    lo, hi = np.array(pg.bounds_min, float), np.array(pg.bounds_max, float)
    ext = np.maximum(hi - lo, 1e-12)
    cells = np.maximum(np.round(ext / ext.max() * pg.resolution), 1)
    return float(np.prod(cells))


def packed_cells(items, resolution):
    """Return the grid cells of a packed tree's leaves at the tree's one grid step (its box / resolution)."""
    boxes = np.array(
        [transform_bounds(i.bounds, i.transform) for i in items if isinstance(i, LeafItem)], dtype=np.float64
    )
    if not len(boxes):
        return 0.0
    size = boxes[:, 1].max(axis=0) - boxes[:, 0].min(axis=0)
    step = max(float(size.max()), 1e-12) / max(resolution - 1, 1)
    return float(np.sum(np.prod(np.maximum(np.ceil((boxes[:, 1] - boxes[:, 0]) / step), 1), axis=1)))
