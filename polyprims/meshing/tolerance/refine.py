"""Refine an exact-vertex start mesh until every triangle is certified within a tolerance of what it stands for.

:func:`refine` takes a closed mesh from the uniform mesher or the tree layer (its ``face_source`` and
``sources``; faces with ``face_source`` -1 lie on planes of the box) and runs four stages:

1. *Sizing* (:mod:`.sizing`). At every vertex the exact Hessian gives the principal curvatures, hence the side
   ``L`` of the triangles that meet the tolerance there, and the number ``k`` of subdivision levels the surface
   allows above it (a coarse edge ``2^k L`` stays below half the curvature radius): the coarse target is
   ``2^k L``, graded so that it grows by at most ``_GRADE`` of the distance.
2. *Coarse remeshing* (:mod:`.remesh`): a few rounds of split, collapse, flip and smoothing on the small mesh
   bring its edges to the coarse targets and its triangles close to equilateral.
3. *Subdivision*. The projected midpoints of the coarse edges give each face's predicted deviation
   (:func:`.sizing.deviation_from_sagittas`) and so its number of levels; faces are split into four, level
   by level (new vertices at edge midpoints projected onto the exact surface), faces beside refined ones are
   closed conformingly and their new edges flipped. Children of good triangles are good triangles, so the
   quality of the coarse mesh carries over to the fine one at the cost of one projection per new vertex.
4. *Certification* (:mod:`.certify`): every surface face is checked; the edge of each face that fails whose
   midpoint moves most onto the surface is split (with the edge's other face), the new edges are flipped and
   the new faces checked again, until all pass or the budget (faces, rounds, edge length) is spent. Cap faces
   lie in their box plane and need no certificate. New vertices are always on the surface: an edge whose
   midpoint does not project stays whole. At a node (Kummer's, Barth's) a manifold mesh keeps a neck that
   splitting does not narrow: the nodes are found by Newton's method on the gradient, the mesh around them
   is pulled in (:meth:`_Fixer.contract`) until the neck lies within ``t`` of the node (the point
   certificate), and a neck too wide for that sends meshing back to a finer start grid. Within a few ``t`` of
   a node no offset certificate holds (the inner offset reaches the cone's other side): there faces have their
   longest edge split, and a face across the neck, whose longest edge does not project, has that edge split at
   the node itself where it passes next to it, flipped, or its corners pulled in, in that order.
"""

from time import perf_counter

import numpy as np

from ...limits import TOLERANCE_MAX_FACES, TOLERANCE_MAX_ROUNDS
from ...meshdata import vertex_sources
from ..stats import Message
from . import certify, remesh, sizing
from . import edges as E
from .geometry import dot, norm
from .sampling import min_angles
from .surface import Surfaces, cap_planes

_TARGET = 0.8
"""Design deviation of the final triangles, as a fraction of the tolerance."""

_GEOMETRY = 0.3
"""A coarse edge is at most this fraction of the curvature radius."""

_GRADE = 0.5
"""Coarse targets grow by at most this fraction of the distance."""

_LEVEL_SLACK = 1.2
"""A face gets the fewest levels that bring its predicted deviation below this many tolerances."""

_MAX_LEVELS = 8


class _Clock:
    def __init__(self):
        self.times = {}
        self.t = perf_counter()

    def __call__(self, stage):
        now = perf_counter()
        self.times[stage] = self.times.get(stage, 0.0) + now - self.t
        self.t = now


def refine(
    start,
    box,
    t,
    *,
    progress=None,
    max_faces=TOLERANCE_MAX_FACES,
    max_rounds=TOLERANCE_MAX_ROUNDS,
    widest=None,
    dropped=None,
):
    """Refine ``start`` until every triangle is within ``t`` of its surface (module docstring).

    Parameters
    ----------
    start : Mesh
        Closed, exact-vertex start mesh with ``face_source`` (-1 for cap faces on box planes) and ``sources``.
    box : array_like (2, 3)
        The meshing box (for scales and rounding bounds).
    t : float
        The tolerance, world units.
    progress : callable, optional, keyword-only
        ``progress(fraction, message)``.
    max_faces, max_rounds : int, keyword-only
        Budget: refinement stops (and says so) beyond these.
    widest : float, optional, keyword-only
        Certification stops when the neck at a node is wider than this many tolerances (``info["too_wide"]``;
        the caller starts again from a finer grid).
    dropped : ndarray of bool, shape (F,), optional, keyword-only
        Start faces the caller drops afterwards (a clipping solid's, :func:`mesh_to_tolerance`): they are refined
        like the others (so the rim, the crease where they meet the kept faces, follows both surfaces), but
        keep supports of their own (their caps too) and do not count in ``uncertified``.

    Returns
    -------
    vertices, faces, face_source, info
        ``info``: ``uncertified``, ``uncertified_box``, ``by_vertex``, ``rounds``, ``too_wide``, ``messages`` (coded
        :class:`~polyprims.meshing.stats.Message`), ``time`` (seconds per stage) and ``dropped`` ((F',) bool: the
        faces descending from ``dropped`` start faces; all False without it).
    """
    clock = _Clock()
    report = progress or (lambda fraction, message: None)
    mesh, surfaces, bounds = _setup(start, box, t, group=dropped)
    start_support = mesh.support.copy()  # the dropped faces' supports (refinement rewrites mesh.support)
    sizer = _Sizer(surfaces, t, surfaces.size, float(np.max(start.stats["step"])))
    clock("setup")
    _coarse(mesh, surfaces, sizer, t)
    frozen = sizer(mesh).frozen
    clock("coarse")
    report(0.2, f"coarse mesh: {len(mesh.faces)} triangles")
    messages = []
    unprojected = _subdivide(mesh, surfaces, t, frozen, max_faces, messages, clock, report)
    subdivided = len(mesh.faces)
    report(0.7, f"subdivided: {len(mesh.faces)} triangles")
    fixer = _Fixer(mesh, surfaces, bounds, t, max_faces, max_rounds, clock)
    fixer.widest = None if widest is None else widest * t
    fixer.run(report)
    _flip_caps(mesh, surfaces)
    if fixer.budget:
        messages.append(
            Message(
                "tolerance-budget",
                f"certification stopped at {len(mesh.faces)} triangles and {fixer.rounds} rounds "
                f"(max {max_faces} triangles, {max_rounds} rounds)",
            )
        )
    mesh.compact()
    out = np.zeros(len(mesh.faces), bool)
    if dropped is not None:  # supports are never shared between dropped and kept faces
        by_support = np.zeros(surfaces.n_sources + len(surfaces.planes), bool)
        by_support[start_support[np.asarray(dropped, bool)]] = True
        out = by_support[mesh.support]
    certified = fixer.certified | out
    uncertified = int((~certified).sum())
    where = None
    if uncertified:
        corners = mesh.vertices[mesh.faces[~certified]].reshape(-1, 3)
        where = (tuple(corners.min(axis=0).tolist()), tuple(corners.max(axis=0).tolist()))
        messages.append(
            Message(
                "tolerance-unmet",
                f"{uncertified} triangles could not be certified within tolerance {t:g} inside the box "
                f"{np.round(where[0], 6).tolist()} to {np.round(where[1], 6).tolist()} (singular points or budget)",
            )
        )
    face_source = np.where(surfaces.is_plane(mesh.support), -1, mesh.support).astype(np.int32)
    info = {
        "uncertified": uncertified,
        "uncertified_box": where,
        "by_vertex": fixer.by_vertex,
        "rounds": fixer.rounds,
        "unprojected": unprojected,
        "too_wide": fixer.too_wide,
        "first_failures": fixer.first_failures,
        "subdivided_faces": subdivided,
        "messages": messages,
        "time": clock.times,
        "dropped": out,
    }
    return mesh.vertices, mesh.faces, face_source, info


def _setup(start, box, t, *, group=None):
    """Return the mutable mesh of ``start`` (caps on their planes), its :class:`Surfaces` and rounding bounds.

    ``group`` (F,), optional: caps of different groups get different plane supports (:func:`.surface.cap_planes`).
    """
    box = np.asarray(box, dtype=np.float64)
    support, planes = cap_planes(start.vertices, start.faces, start.face_source, len(start.sources), group=group)
    surfaces = Surfaces(start.sources, planes, float(np.max(box[1] - box[0])))
    mesh = remesh.Mesh(np.array(start.vertices, dtype=np.float64), np.array(start.faces, dtype=np.int64), support)
    return mesh, surfaces, [certify.SourceBounds(s, box, 2 * t) for s in start.sources]


def check_start(start, box, t, *, widest=None, resolved=None, finer=None):
    """Tell why ``start`` is no start for tolerance meshing: ``"necks"``, ``"coarse"``, ``"topology"`` or None.

    Both checks run on the start mesh itself, before any remeshing, so a start given up costs its uniform mesh
    only. ``widest`` (tolerances): a neck at a singular point wider than that, by the probe of
    :meth:`_Fixer.contract` with every surface face counted as failing. ``resolved``: on a surface with no
    singular point found (next to one the curvature grows without bound), the largest curvature times the mean
    edge length at a vertex beyond that: a handle or tube narrower than the grid step can hide there
    (Clebsch's surface at 8 nodes), which the hidden-crossing scan does not see, and a mesh of the wrong genus
    cannot be certified. ``finer``: a callable returning the start at twice the resolution (or None); on a
    surface with no singular point found, a closed start whose parts or genus differ from that finer start's
    missed some of the surface (torus.pov's torus at 8 nodes, its hole closed over), which no refinement brings
    back.
    """
    mesh, surfaces, bounds = _setup(start, box, t)
    support = mesh.support
    fixer = _Fixer(mesh, surfaces, bounds, t, len(mesh.faces), 0, _Clock())
    fixer.widest = None if widest is None else widest * t
    fixer.contract(np.flatnonzero(~surfaces.is_plane(support)), probe=True)
    if fixer.too_wide:
        return "necks"
    if finer is not None and not fixer.nodes and start.is_closed():
        other = finer()
        if other is not None and other.is_closed() and _topology(other) != _topology(start):
            return "topology"
    if resolved is None:
        return None
    v = mesh.vertices
    local = _mean_edge_lengths(mesh, mesh.edges.lengths(v))
    for s in np.unique(support[~surfaces.is_plane(support)]).tolist():
        if s in fixer.nodes:  # next to a node the curvature grows without bound: the necks decide there
            continue
        idx = np.unique(mesh.faces[support == s].ravel())
        g, h = surfaces.gradient_hessian(s, v[idx].T)
        k1 = sizing.principal_curvatures(g, h)[0]
        if np.max(np.abs(k1) * local[idx], initial=0.0) > resolved:
            return "coarse"
    return None


def _topology(mesh):
    """Return the parts and total genus of a closed mesh."""
    return mesh.components(), mesh.genus()


def _mean_edge_lengths(mesh, lengths):
    """Return the mean length (V,) of the edges at every vertex, from the edges' ``lengths`` (E,)."""
    ends, nv = mesh.edges.ends.ravel(), len(mesh.vertices)
    total = np.bincount(ends, weights=np.repeat(lengths, 2), minlength=nv)
    return total / np.maximum(np.bincount(ends, minlength=nv), 1)


def _coarse(mesh, surfaces, sizer, t, *, rounds=12, smoothing=2):
    """Stage 2 (module docstring): remesh towards the coarse metric; its scale follows the predicted deviations.

    After each round the projected edge midpoints give every face's predicted deviation at its design level;
    the metric is scaled so that 49 faces in 50 are predicted within ``_SPREAD`` tolerances. The rounds stop
    when few edges change and the scale has settled. Vertices where the mesh does not resolve the surface
    (next to singular points) are left as they are: the certification stage refines there.
    """
    for r in range(rounds):
        sizes = sizer(mesh)
        split = remesh.split_long(mesh, surfaces, sizes.metric, frozen=sizes.frozen)
        sizes.extend(mesh, split)
        collapsed = remesh.collapse_short(mesh, sizes.metric, frozen=sizes.frozen)
        remesh.flip_delaunay(mesh, metric=sizes.metric)
        for _ in range(smoothing):
            remesh.smooth(mesh, surfaces, sizes.density, odt=True, frozen=sizes.frozen)
        remesh.flip_delaunay(mesh, metric=sizes.metric)
        ed = mesh.edges
        _, ok, sag = remesh.project_midpoints(mesh, surfaces, np.arange(len(ed)))
        dev = sizing.deviation_from_sagittas(np.where(ok, sag, 0.0)[ed.of_half].reshape(-1, 3))
        level = sizes.level[mesh.faces].max(axis=1)
        # faces of plane sources (clipping planes, intersections' planes) deviate by nothing at any size
        use = ~surfaces.is_plane(mesh.support) & ~sizes.frozen[mesh.faces].any(axis=1) & (dev > 0)
        change = 1.0
        if use.any():
            # a face the remeshing has not brought into the range of square metric lengths a remeshed face has
            # counts as if it had (the deviation goes with it): no wind-up of the scale while the mesh lags
            lm = remesh.metric_lengths(mesh.vertices, ed.ends[:, 0], ed.ends[:, 1], sizes.metric)
            lm2 = np.maximum(np.square(lm)[ed.of_half].reshape(-1, 3).mean(axis=1)[use], 1e-12)
            ratio = dev[use] * np.clip(lm2, *_FILL) / (np.exp2(2 * level[use]) * t * lm2)
            change = float(np.clip(np.sqrt(_SPREAD / np.percentile(ratio, 98)), 0.5, 2.0))
            sizer.scale *= change
            if _EQUALIZE:
                weight = np.ones(len(mesh.faces))
                weight[use] = np.clip(ratio / np.median(ratio), 0.25, 4.0) ** _EQUALIZE
                remesh.smooth(mesh, surfaces, sizes.density, odt=True, frozen=sizes.frozen, face_weight=weight)
        if r >= 2 and len(split) + collapsed < 0.01 * len(mesh.faces) and abs(change - 1.0) < 0.03:
            break
    # the metric allows long triangles; where one came out below 20 degrees, Euclidean flips and smoothing
    for _ in range(2):
        bad = min_angles(mesh.vertices, mesh.faces) < _MIN_ANGLE
        if not bad.any():
            break
        remesh.flip_delaunay(mesh, candidates=_edges_of(mesh, np.flatnonzero(bad)), rounds=2)
        sizes = sizer(mesh)
        remesh.smooth(mesh, surfaces, sizes.density, odt=True, frozen=sizes.frozen)
    mesh.compact()


def _flip_caps(mesh, surfaces):
    """Delaunay flips between cap faces of one plane at cap faces with an angle under ``_MIN_ANGLE``.

    The closure of the subdivision and the certification's splits leave thin triangles along the caps'
    boundaries; flips in a plane are free, and the surface faces keep their certificates (only edges between two
    cap faces flip, in later rounds too: they are the edges of the cap faces just flipped).
    """
    caps = np.flatnonzero(surfaces.is_plane(mesh.support))
    thin = caps[min_angles(mesh.vertices, mesh.faces[caps]) < _MIN_ANGLE]
    if thin.size:
        remesh.flip_delaunay(mesh, candidates=_edges_of(mesh, thin), rounds=4)


_MIN_ANGLE = 20.0
"""The quality asked for: triangles' smallest angles at least this many degrees (on smooth surfaces)."""


_SPREAD = 0.98
"""The coarse metric is scaled until 49 faces in 50 are predicted within this many tolerances."""

_STRETCH = 2.0
"""Triangles are at most this many times longer along a direction of low curvature than across it."""


class _Sizes:
    """Per-vertex targets of one coarse round: metric (V, 3, 3), area density (V,), level (V,), frozen (V,)."""

    def __init__(self, metric, density, level, frozen):
        self.metric, self.density, self.level, self.frozen = metric, density, level, frozen

    def extend(self, mesh, ends):
        """Give the vertices appended at the midpoints of the edges ``ends`` (N, 2) their ends' mean targets."""
        if not len(ends):
            return
        self.metric = np.concatenate([self.metric, 0.5 * (self.metric[ends[:, 0]] + self.metric[ends[:, 1]])])
        self.density = np.concatenate([self.density, 0.5 * (self.density[ends[:, 0]] + self.density[ends[:, 1]])])
        self.level = np.concatenate([self.level, np.minimum(self.level[ends[:, 0]], self.level[ends[:, 1]])])
        self.frozen = np.concatenate([self.frozen, np.zeros(len(ends), bool)])


class _Sizer:
    """Per-vertex coarse metric ``M / 4^k`` and level ``k`` (module docstring, stage 1)."""

    def __init__(self, surfaces, t, size, step):
        self.surfaces = surfaces
        self.deviation = _TARGET * t
        self.longest = 0.5 * size
        self.finest = 0.25 * step
        self.scale = 1.0

    def __call__(self, mesh):
        """Return the :class:`_Sizes` at the vertices of ``mesh``."""
        v, faces, support = mesh.vertices, mesh.faces, mesh.support
        nv = len(v)
        ed = mesh.edges.ends
        length = mesh.edges.lengths(v)
        local = _mean_edge_lengths(mesh, length)
        level = np.full(nv, float(_MAX_LEVELS))
        frozen = np.zeros(nv, bool)
        parts = []
        e = self.deviation
        plane = self.surfaces.is_plane(support)
        for s in np.unique(support[~plane]).tolist():
            on = np.zeros(nv, bool)
            on[faces[support == s].ravel()] = True
            idx = np.flatnonzero(on)
            g, h = self.surfaces.gradient_hessian(s, v[idx].T)
            k1, k2, d1, d2 = sizing.principal_curvatures(g, h)
            gl = np.sqrt((g * g).sum(axis=0))
            # unresolved: the surface turns by a radian or more within an edge of a mesh already finer than the
            # start (or the gradient vanishes): next to a singular point, where refining does not resolve it
            stiff = (gl == 0) | ((np.abs(k1) * local[idx] >= _UNRESOLVED) & (local[idx] <= self.finest))
            frozen[idx] |= stiff
            m1 = np.abs(k1) / (6.0 * e)
            m2 = np.maximum(np.abs(k2) / (6.0 * e), m1 / _STRETCH**2)
            with np.errstate(divide="ignore"):
                k = np.round(np.log2(_GEOMETRY / np.sqrt(6.0 * e * np.abs(k1))))
            level[idx] = np.minimum(level[idx], np.where(stiff, 0, np.clip(k, 0, _MAX_LEVELS)))
            parts.append((idx, m1, m2, d1, d2, g / np.maximum(gl, 1e-300)))
        for _ in range(_MAX_LEVELS):  # at most one level more than a neighbour
            lower = level.copy()
            np.minimum.at(lower, ed[:, 0], level[ed[:, 1]] + 1)
            np.minimum.at(lower, ed[:, 1], level[ed[:, 0]] + 1)
            if np.array_equal(lower, level):
                break
            level = lower
        shrink = np.exp2(-2 * level) / self.scale**2
        floor = 1.0 / self.longest**2
        metric = np.zeros((nv, 3, 3))
        density = np.zeros(nv)
        top = np.zeros(nv)
        covered = np.zeros(nv, bool)
        cap_side = np.zeros(nv, bool)
        cap_side[faces[plane].ravel()] = True
        for idx, m1, m2, d1, d2, n in parts:
            c1 = np.maximum(m1 * shrink[idx], floor)
            c2 = np.maximum(m2 * shrink[idx], floor)
            # on a cap boundary the surface's normal lies in the cap: as fine there as across the surface
            cn = np.where(cap_side[idx], c1, 0.0)
            m = c1 * d1[:, None] * d1[None] + c2 * d2[:, None] * d2[None] + cn * n[:, None] * n[None]
            metric[idx] += m.transpose(2, 0, 1)
            density[idx] += np.sqrt(c1 * c2)
            top[idx] += c1
            covered[idx] = True
        metric[~covered] = floor * np.eye(3)  # inside caps
        density[~covered] = top[~covered] = floor
        # unresolved vertices keep their size: the remeshing leaves them (and the certification refines there)
        keep = 1.0 / np.maximum(local[frozen], 1e-300) ** 2
        metric[frozen] = keep[:, None, None] * np.eye(3)
        density[frozen] = top[frozen] = keep
        metric += floor * np.eye(3) * 1e-3  # the normal direction, so that no length is zero
        # grade: the smallest side grows by at most _GRADE of the distance
        side = 1.0 / np.sqrt(np.maximum(top, floor))
        graded = side
        for _ in range(8):
            lower = graded.copy()
            np.minimum.at(lower, ed[:, 0], graded[ed[:, 1]] + _GRADE * length)
            np.minimum.at(lower, ed[:, 1], graded[ed[:, 0]] + _GRADE * length)
            if np.array_equal(lower, graded):
                break
            graded = lower
        boost = np.square(side / graded)
        return _Sizes(metric * boost[:, None, None], density * boost, level.astype(np.int64), frozen)


_FILL = (0.64, 1.0)
"""The range of a remeshed face's mean square metric length (its edges are kept between 4/5 and 4/3)."""

_EQUALIZE = 1
"""Smoothing pulls towards faces in proportion to their predicted deviation to this power (evens them out)."""

_UNRESOLVED = 1.0
"""A vertex is unresolved where the largest curvature times its mean edge length reaches this."""


def _face_levels(mesh, sagitta, t, surfaces, frozen):
    """Levels per face from the signed sagittas (F, 3) of its edges, at most one apart across an edge.

    Faces at an unresolved vertex (``frozen``, (V,)) get no levels of their own: next to a singular point the
    deviation does not fall fourfold a level, and the certification stage refines only what fails there.
    """
    dev = sizing.deviation_from_sagittas(sagitta)
    with np.errstate(divide="ignore"):
        level = np.ceil(np.log(np.maximum(dev / (_LEVEL_SLACK * t), 1.0)) / np.log(4.0) - 1e-9)
    level = np.clip(level, 0, _MAX_LEVELS).astype(np.int64)
    plane = surfaces.is_plane(mesh.support)
    level[plane | frozen[mesh.faces].any(axis=1)] = 0
    pair = mesh.edges.half // 3
    # a cap face beside the surface refines with it: the closure then lies inside the cap, where flips are free
    for a, b in ((0, 1), (1, 0)):
        edge = plane[pair[:, a]] & ~plane[pair[:, b]]
        np.maximum.at(level, pair[edge, a], level[pair[edge, b]])
    for _ in range(_MAX_LEVELS + 1):
        new = level.copy()
        np.maximum.at(new, pair[:, 0], level[pair[:, 1]] - 1)
        np.maximum.at(new, pair[:, 1], level[pair[:, 0]] - 1)
        if np.array_equal(new, level):
            break
        level = new
    return level


def _subdivide(mesh, surfaces, t, frozen, max_faces, messages, clock, report):
    """Stage 3 (module docstring); returns the number of edges left whole (their midpoints did not project)."""
    ed = mesh.edges
    all_points, all_ok, sag = remesh.project_midpoints(mesh, surfaces, np.arange(len(ed)))
    sagitta = np.where(all_ok, sag, 0.0)[ed.of_half].reshape(-1, 3)
    level = _face_levels(mesh, sagitta, t, surfaces, frozen)
    clock("levels")
    unprojected = 0
    while level.max(initial=0) > 0:
        marked = level > 0
        if len(mesh.faces) + 3 * int(marked.sum()) > max_faces:
            messages.append(
                Message("tolerance-budget", f"subdivision stopped at {len(mesh.faces)} triangles (max {max_faces})")
            )
            break
        ed = mesh.edges
        every = bool(marked.all())
        if every:
            split = np.arange(len(ed))
        else:
            split = E.longest_edge_closure(ed, mesh.vertices, _edges_of(mesh, np.flatnonzero(marked)))
        if all_points is not None:
            points, ok = all_points[split], all_ok[split]
            all_points = None
        else:
            points, ok, _ = remesh.project_midpoints(mesh, surfaces, split)
        if not ok.all():
            # no vertex off the surface (next to a node it would never be certified): those edges stay whole
            split, points, every = split[ok], points[ok], False
        unprojected += int((~ok).sum())
        if every:
            mesh.faces, mesh.edges = E.subdivide(mesh.faces, ed, len(mesh.vertices))
            mesh.vertices = np.concatenate([mesh.vertices, points])
            mesh.support = np.repeat(mesh.support, 4)
            level = np.repeat(level - 1, 4)
        else:
            parent, changed, closure = remesh.split_at(mesh, split, points)
            level = np.maximum(level[parent] - 1, 0)
            level[changed[closure]] = 0
            remesh.flip_delaunay(mesh, surfaces=surfaces, deviation=t, candidates=_edges_of(mesh, changed[closure]))
        clock("subdivide")
        report(min(0.2 + 0.1 * len(mesh.faces) / max_faces, 0.7), f"subdividing: {len(mesh.faces)} triangles")
    return unprojected


_CONTRACTIONS = 8
"""At most this many contractions towards nodes (each halves a neck)."""

_DIVERGE = 8.0
"""Splitting stops for good where the failing faces grow to this many times the fewest since a contraction."""

_WIDE = 8.0
"""Necks wider than this many tolerances are pulled in to a quarter, narrower ones to half."""

_FALLOFF = 3.0
"""A contraction moves the vertices up to this many reaches from the node (less with the distance)."""

_LOCAL_PULLS = (0.85, 0.93, 0.97)
"""The corners of faces across a narrow neck move to these fractions of their distance to the node (the next
where a move would turn a face over)."""

_AT_NODE = 0.3
"""An edge across a narrow neck is split at the node where the node lies within this fraction of its length
(and ``t``) of it ..."""

_APART = 0.05
"""... and where no corner of its two faces lies within this many tolerances of the node."""

_NECK = 1.0
"""A failed face is part of a node's neck when its corners are within this many of its longest edges of it."""

_NODE_STARTS = 4096
"""Newton's method for nodes starts from at most this many corners, and at most this many nodes are kept."""

_NODE_STEPS = 12

_NODE_REACH = 64
"""A node counts only within this many tolerances (or four longest edges of its faces, or ``_NODE_SPAN`` of the
box) of the corner Newton's method started from."""

_NODE_SPAN = 0.02

_NARROWER = (0.5, 0.25)
"""Faces an offset of ``t`` does not certify are tried with these fractions of it (those no longer than
``_NARROW_EDGE`` tolerances: next to a node the inner offset reaches the cone's other side within ``t / sin a`` of
it, ``a`` the cone's half-angle, while the point certificate holds only within ``t``)."""

_NARROW_EDGE = 4.0

_RESOLVED_FACE = 0.5
"""A face is where the surface is resolved when its longest edge times the curvature at its corners is below this."""

_FAINT = 0.1
"""... and the gradient at its corners above this fraction of the median (:meth:`_Fixer.resolved`)."""


_QUARTERED_EDGE = 8.0
"""Faces left uncertified with edges shorter than this many tolerances are tried through their quarters ..."""

_QUARTER_LEVELS = 3
"""... split up to this many times (64 parts of edges under ``t``)."""


def _quarters(tri):
    """Split triangles (K, 3, 3) at their edge midpoints: (4K, 3, 3), the four of each in a row."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, bc, ca = 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)
    out = np.stack([np.stack(x, axis=1) for x in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))], axis=1)
    return out.reshape(-1, 3, 3)


def _newton_step(h, g):
    """Return the Newton steps ``h^+ g`` (N, 3) for Hessians (N, 3, 3) and gradients (N, 3).

    A linear solve where ``h`` is well conditioned, the pseudo-inverse (minimum norm, so along a double line the
    step stays across it) where not.
    """
    scale = np.abs(h).max(axis=(1, 2))
    good = np.abs(np.linalg.det(h)) > 1e-9 * scale**3
    out = np.empty_like(g)
    out[good] = np.linalg.solve(h[good], g[good][:, :, None])[:, :, 0]
    bad = ~good
    if bad.any():
        out[bad] = np.einsum("nij,nj->ni", np.linalg.pinv(h[bad]), g[bad])
    return out


def _nearest(points, nodes, *, chunk=1 << 12):
    """Index (N,) of the nearest of ``nodes`` (K, 3) to each of ``points`` (N, 3)."""
    out = np.empty(len(points), np.int64)
    for c0 in range(0, len(points), chunk):
        d = points[c0 : c0 + chunk, None, :] - nodes[None]
        out[c0 : c0 + chunk] = np.argmin(dot(d, d), axis=1)
    return out


def _edges_of(mesh, faces):
    """Return the edges (sorted ids) of ``faces`` (face ids)."""
    return np.unique(mesh.edges.of_half.reshape(-1, 3)[faces].ravel())


class _Fixer:
    """Stage 4 of :func:`refine`: certify, split the longest edge of what fails, again."""

    def __init__(self, mesh, surfaces, bounds, t, max_faces, max_rounds, clock):
        self.mesh, self.surfaces, self.bounds, self.t = mesh, surfaces, bounds, t
        self.max_faces, self.max_rounds, self.clock = max_faces, max_rounds, clock
        self.rounds = self.by_vertex = self.splits = 0
        self.budget = False
        self.certified = np.zeros(len(mesh.faces), bool)
        self.min_edge = max(t / 4, 1e-9 * surfaces.size)
        self.nodes = {}
        self.widest, self.too_wide = None, False  # world units
        self.quartered = False  # whether :meth:`check` tries the faces left through their quarters
        self._typical = {}

    def check(self, rows):
        """Certify faces ``rows`` (those of planes pass); returns the ones that fail."""
        mesh, surfaces = self.mesh, self.surfaces
        sup = mesh.support[rows]
        passed = surfaces.is_plane(sup)
        face_edges = mesh.edges.of_half.reshape(-1, 3)
        for s in np.unique(sup[~passed]).tolist():
            sel = np.flatnonzero(sup == s)
            f = rows[sel]
            ok = certify.certify_faces(
                mesh.vertices, mesh.faces[f], face_edges[f], mesh.edges.ends, surfaces, s, self.bounds[s], self.t
            )
            rest = np.flatnonzero(~ok)
            for frac in _NARROWER:  # next to a node an offset of t reaches across the cone: a narrower one may not
                tri = mesh.vertices[mesh.faces[f[rest]]]
                rest = rest[norm(tri - tri[:, [1, 2, 0]]).max(axis=1) < _NARROW_EDGE * self.t]
                if not rest.size:
                    break
                fr = f[rest]
                narrow = certify.certify_faces(
                    mesh.vertices, mesh.faces[fr], face_edges[fr], mesh.edges.ends, surfaces, s, self.bounds[s],
                    frac * self.t,
                )  # fmt: skip
                ok[rest[narrow]] = True
                rest = rest[~narrow]
            rest = np.flatnonzero(~ok)
            if rest.size:
                tri = mesh.vertices[mesh.faces[f[rest]]]
                small = np.sort(norm(tri - tri[:, [1, 2, 0]]), axis=1)[:, 1] < self.t
                rest = rest[small]
            if rest.size:
                corners = mesh.faces[f[rest]]
                verts, inv = np.unique(corners.ravel(), return_inverse=True)
                radius = np.full(len(verts), 0.05 * self.t)
                err = certify.vertex_errors(surfaces, s, self.bounds[s], mesh.vertices[verts], radius)
                vok = certify.certify_by_vertex(mesh.vertices[corners], err[inv.reshape(-1, 3)], self.t)
                ok[rest[vok]] = True
                self.by_vertex += int(vok.sum())
            if s in self.nodes and not ok.all():
                rest = np.flatnonzero(~ok)
                nodes, err = self.nodes[s]
                tri = mesh.vertices[mesh.faces[f[rest]]]
                near = _nearest(tri[:, 0], nodes)
                pok = certify.certify_by_point(tri, nodes[near], err[near], self.t)
                ok[rest[pok]] = True
                self.by_vertex += int(pok.sum())
            rest = np.flatnonzero(~ok)
            if rest.size:  # the point certificate about a surface point next to the face's enclosing ball's centre
                tri = mesh.vertices[mesh.faces[f[rest]]]
                centre = certify.enclosing_centres(tri)
                small = norm(tri - centre[:, None, :]).max(axis=1) < self.t
                rest, tri = rest[small], tri[small]
                q, found = surfaces._newton(s, centre[small].T, np.full(len(rest), 0.5 * self.t))
                rest, tri, q = rest[found], tri[found], q.T[found]
            if rest.size:
                err = certify.vertex_errors(surfaces, s, self.bounds[s], q, np.full(len(rest), 0.05 * self.t))
                bok = certify.certify_by_point(tri, q, err, self.t)
                ok[rest[bok]] = True
                self.by_vertex += int(bok.sum())
            rest = np.flatnonzero(~ok) if self.quartered else ()
            if len(rest):  # small faces next to a node: each of their quarters (and theirs) by a point certificate
                tri = mesh.vertices[mesh.faces[f[rest]]]
                small = norm(tri - tri[:, [1, 2, 0]]).max(axis=1) < _QUARTERED_EDGE * self.t
                qok = self._by_quarters(s, tri[small])
                ok[rest[small][qok]] = True
                self.by_vertex += int(qok.sum())
            passed[sel] = ok
        self.certified[rows[passed]] = True
        self.clock("certify")
        return rows[~passed]

    def _by_quarters(self, s, tri):
        """Certify triangles (K, 3, 3) of source ``s`` through their quarters: (K,) bool.

        A triangle is within ``t`` of the surface where each of its quarters (split at the edge midpoints, up to
        ``_QUARTER_LEVELS`` times) is: a quarter whose smallest enclosing ball has radius ``r`` is where ``f``
        changes sign on the sphere of radius ``t - r`` about that ball's centre (:func:`.certify.vertex_errors`).
        Next to a node a face across the neck, some ``t`` from the node, passes so where splitting its edges
        (whose midpoints do not project) stalled: :meth:`run` tries the faces it leaves so, last.
        """
        owner, parts = np.arange(len(tri)), tri
        for _ in range(_QUARTER_LEVELS):  # the parts not certified yet are quartered again
            parts, owner = _quarters(parts), np.repeat(owner, 4)
            centre = certify.enclosing_centres(parts)
            room = self.t - norm(parts - centre[:, None, :]).max(axis=1) * (1 + 1e-12)
            good = room > 0
            rows = np.flatnonzero(good)
            if rows.size:
                err = certify.vertex_errors(self.surfaces, s, self.bounds[s], centre[rows], room[rows])
                good[rows] = np.isfinite(err)
            parts, owner = parts[~good], owner[~good]
            if not owner.size:
                break
        ok = np.ones(len(tri), bool)
        ok[owner] = False
        return ok

    def run(self, report):
        """Certify every face, then split and certify again while faces fail (within the budget).

        Next to a node where the neck is narrow (:meth:`narrow_necks`) only the point certificate holds: there a
        face has its longest edge split, and where that edge does not project (the face lies across the neck,
        and a split of another edge only makes more such faces) that edge is split at the node, flipped, or its
        corners pulled in towards the node, in the same round. When splitting stalls (next to a node the neck of
        a manifold mesh shrinks only by a constant per level), the mesh around the nodes next to the faces left
        is pulled in (:meth:`contract`), up to ``_CONTRACTIONS`` times. Each round looks at every face not yet
        certified (some could not be split before). Splitting stops for good where the failing faces grow to
        ``_DIVERGE`` times the fewest since the last contraction. The faces left are tried once more through their
        quarters (:meth:`_by_quarters`).
        """
        failed = self.check(np.arange(len(self.mesh.faces)))
        self.first_failures = len(failed)
        if self.widest is not None and failed.size:
            self.contract(failed, probe=True)  # a neck too wide already: no use refining this start
            if self.too_wide:
                return
        best = len(failed)  # the fewest failing since the last contraction
        stalls, contractions, diverged = 0, 0, False
        while self.rounds < self.max_rounds and not self.certified.all():
            neck = self.narrow_necks(failed)
            stuck = neck.copy()
            stuck[neck] = ~self._longest_splits(failed[neck])
            new = self._split_at_nodes(failed[stuck]) if stuck.any() else None
            done = np.zeros(len(failed), bool)  # faces changed already (children keep their parent's row)
            if new is not None:
                done = np.isin(failed, new)
                stuck &= ~done
            flipped = self._flip_across(failed[stuck]) if stuck.any() else None
            if flipped is not None:
                new = flipped if new is None else np.union1d(new, flipped)
                done |= np.isin(failed, flipped)
                stuck &= ~done
            for pull in _LOCAL_PULLS if stuck.any() else ():  # gentler pulls where a move would turn a face over
                pulled = self.contract(failed[stuck], pull=pull)  # moves only: the face ids stay
                if pulled is not None:
                    new = pulled if new is None else np.union1d(new, pulled)
                    break
            rest = ~stuck & ~done
            splits = stalls < 3 and not diverged and rest.any()
            more = self.split(failed[rest], longest=neck[rest]) if splits else None
            if more is not None:
                new = more if new is None else np.union1d(new, more)
            if new is None:
                if self.budget or contractions >= _CONTRACTIONS:
                    break
                contractions += 1
                new = self.contract(np.flatnonzero(~self.certified))
                if new is None:
                    break
                new = np.union1d(new, np.flatnonzero(~self.certified))
                stalls, best = 0, None
            self.rounds += 1
            self.clock("fix")
            self.check(new)
            failed = np.flatnonzero(~self.certified)  # with the faces that failed before and could not be split
            count = len(failed)
            stalls = 0 if best is None else stalls + 1 if count > 0.9 * best else 0
            best = count if best is None else min(best, count)
            # splitting that multiplies the failing faces (next to singular points that are not nodes) stops
            diverged |= count > _DIVERGE * best
            report(min(0.7 + 0.01 * self.rounds, 0.95), f"certifying: {len(failed)} triangles left")
        if not self.certified.all() and not self.too_wide:  # last, so that it changes no refinement before
            self.quartered = True
            self.check(np.flatnonzero(~self.certified))

    def _necks(self, s, faces):
        """Return, for ``faces`` of source ``s``: their nearest known node, whether they lie on its neck, its reach.

        ``neck``: the face lies about the node (its farthest corner within ``_NECK`` times its longest edge, or
        ``4 t``), not at some distance where splitting refines it. ``reach`` (K,): per node, the farthest corner
        of its neck's faces (0 without any).
        """
        nodes = self.nodes[s][0]
        tri = self.mesh.vertices[self.mesh.faces[faces]]
        near = _nearest(tri[:, 0], nodes)
        far = norm(tri - nodes[near][:, None, :]).max(axis=1)
        neck = far <= np.maximum(_NECK * norm(tri - tri[:, [1, 2, 0]]).max(axis=1), 4 * self.t)
        reach = np.zeros(len(nodes))
        np.maximum.at(reach, near[neck], far[neck])
        return near, neck, reach

    def _split_at_nodes(self, faces):
        """Split the longest edges of ``faces`` (across a neck) that pass next to a known node at the node itself.

        The node, certified on the surface, becomes a vertex, and the edges from it run along the cone's straight
        lines, where midpoints project again. An edge qualifies where the node lies within ``_AT_NODE`` of its
        length (and ``t``) of it, away from its ends; one edge a node. Returns the faces changed or None.
        """
        mesh, t = self.mesh, self.t
        v = mesh.vertices
        rows = np.unique(self._longest_edges(faces)[0])
        sup = mesh.support[mesh.edges.half[rows, 0] // 3]
        picked, points = [], []
        for s in set(np.unique(sup).tolist()) & set(self.nodes):
            r = rows[sup == s]
            nodes = self.nodes[s][0]
            a, b = v[mesh.edges.ends[r, 0]], v[mesh.edges.ends[r, 1]]
            mid = 0.5 * (a + b)
            k = _nearest(mid, nodes)
            d = b - a
            u = dot(nodes[k] - a, d) / np.maximum(dot(d, d), 1e-300)
            off = norm(a + u[:, None] * d - nodes[k])
            good = (u > 0.1) & (u < 0.9) & (off <= np.minimum(_AT_NODE * norm(d), t))
            # not where a corner of the two faces lies at the node already (it would make a zero-length edge)
            h = mesh.edges.half[r]
            quad = [mesh.edges.ends[r, 0], mesh.edges.ends[r, 1], E.opposite(mesh.faces, h[:, 0])]
            quad = np.stack(quad + [E.opposite(mesh.faces, h[:, 1])], 1)
            good &= norm(v[quad] - nodes[k][:, None, :]).min(axis=1) > _APART * t
            r, k, off = r[good], k[good], off[good]
            order = np.lexsort((off, k))
            _, first = np.unique(k[order], return_index=True)
            picked.append(r[order[first]])
            points.append(nodes[k[order[first]]])
        if not picked or not sum(len(p) for p in picked):
            return None
        rows, points = np.concatenate(picked), np.concatenate(points)
        _, changed, _ = remesh.split_at(mesh, rows, points)
        self.certified = np.concatenate([self.certified, np.zeros(len(mesh.faces) - len(self.certified), bool)])
        self.certified[changed] = False
        return changed

    def _flip_across(self, faces):
        """Flip the longest edges of ``faces`` (across a neck) where the Delaunay test asks; return the faces changed.

        However much the two faces turn (none turns over); None where nothing flipped.
        """
        mesh = self.mesh
        flipped = np.zeros(len(mesh.faces), bool)
        rows = np.unique(self._longest_edges(faces)[0])
        remesh.flip_delaunay(mesh, candidates=rows, rounds=1, max_turn=-0.9, flipped=flipped)
        changed = np.flatnonzero(flipped)
        self.certified[changed] = False
        return changed if changed.size else None

    def _longest_edges(self, faces):
        """Return the longest edge of each of ``faces`` (edge ids) and its length."""
        mesh = self.mesh
        tri = mesh.vertices[mesh.faces[faces]]
        side = norm(tri - tri[:, [1, 2, 0]])
        longest = np.argmax(side, axis=1)
        rows = np.arange(len(faces))
        return mesh.edges.of_half.reshape(-1, 3)[faces, longest], side[rows, longest]

    def _longest_splits(self, faces):
        """Tell which ``faces`` have a longest edge that can be split (long enough, its midpoint projects)."""
        rows, length = self._longest_edges(faces)
        return remesh.project_midpoints(self.mesh, self.surfaces, rows)[1] & (length > self.min_edge)

    def narrow_necks(self, failed):
        """Tell which ``failed`` faces lie across a neck at a known node no wider than ``_WIDE`` tolerances."""
        out = np.zeros(len(failed), bool)
        sup = self.mesh.support[failed]
        for s in set(np.unique(sup).tolist()) & set(self.nodes):
            sel = np.flatnonzero(sup == s)
            near, neck, reach = self._necks(s, failed[sel])
            out[sel] = neck & (reach[near] <= _WIDE * self.t)
        return out

    def resolved(self, faces):
        """Tell which ``faces`` lie where the surface is resolved (cap faces do).

        There, at every corner, the largest curvature times the face's longest edge is under ``_RESOLVED_FACE``
        and the gradient is above ``_FAINT`` times its median on the surface (next to a singular point that is
        not a node, as the heart's, the gradient fades while the curvature stays bounded).
        """
        mesh, surfaces = self.mesh, self.surfaces
        corners = mesh.faces[faces]
        tri = mesh.vertices[corners]
        longest = norm(tri - tri[:, [1, 2, 0]]).max(axis=1)
        out = np.ones(len(faces), bool)
        sup = mesh.support[faces]
        for s in np.unique(sup[~surfaces.is_plane(sup)]).tolist():
            sel = np.flatnonzero(sup == s)
            ids, inv = np.unique(corners[sel].ravel(), return_inverse=True)
            g, h = surfaces.gradient_hessian(s, mesh.vertices[ids].T)
            gl = norm(g.T)
            k1 = np.where(gl > _FAINT * self.typical_gradient(s), np.abs(sizing.principal_curvatures(g, h)[0]), np.inf)
            out[sel] = k1[inv.reshape(-1, 3)].max(axis=1) * longest[sel] < _RESOLVED_FACE
        return out

    def typical_gradient(self, s):
        """Return the median gradient length of source ``s`` at (at most 4096 of) the mesh's vertices on it."""
        if s not in self._typical:
            mesh = self.mesh
            ids = np.unique(mesh.faces[mesh.support == s].ravel())
            ids = ids[np.linspace(0, len(ids) - 1, min(len(ids), 4096)).astype(np.int64)]
            self._typical[s] = float(np.median(norm(self.surfaces.value_gradient(s, mesh.vertices[ids].T)[1].T)))
        return self._typical[s]

    def find_nodes(self, s, faces):
        """Add the singular points of source ``s`` next to ``faces``, with their certified distances, to those known.

        Newton's method on ``grad f = 0`` from the faces' corners; a point counts where the gradient vanishes
        (to 1e-9 of its typical size on the mesh) and :func:`.certify.vertex_errors` puts it within ``t / 4``
        of the surface. Returns all the nodes known on ``s`` (K, 3).
        """
        mesh, surfaces = self.mesh, self.surfaces
        start = np.unique(mesh.faces[faces].ravel())
        if len(start) > _NODE_STARTS:
            start = start[np.linspace(0, len(start) - 1, _NODE_STARTS).astype(np.int64)]
        longest = np.zeros(len(mesh.vertices))
        tri = mesh.vertices[mesh.faces[faces]]
        np.maximum.at(longest, mesh.faces[faces].ravel(), np.repeat(norm(tri - tri[:, [1, 2, 0]]).max(axis=1), 3))
        limit = np.maximum(np.maximum(_NODE_REACH * self.t, 4 * longest[start]), _NODE_SPAN * surfaces.size)
        p = mesh.vertices[start].T.copy()
        scale = float(np.median(norm(surfaces.value_gradient(s, p)[1].T)))
        with np.errstate(all="ignore"):
            for _ in range(_NODE_STEPS):
                g, h = surfaces.gradient_hessian(s, p)
                p = p - _newton_step(h.transpose(2, 0, 1), g.T).T
            g = surfaces.gradient_hessian(s, p)[0]
            moved = norm((p - mesh.vertices[start].T).T)
            good = np.isfinite(p).all(axis=0) & (norm(g.T) <= 1e-9 * scale) & (moved <= limit)
        nodes, err = p[:, good].T, np.zeros(0)
        if len(nodes):
            cell = np.round(nodes / (0.01 * self.t)).astype(np.int64)
            _, first = np.unique(cell, axis=0, return_index=True)
            nodes = nodes[np.sort(first)][:_NODE_STARTS]
            # f grows only quadratically away from a node: its sign shows beyond rounding at a quarter of t
            err = certify.vertex_errors(surfaces, s, self.bounds[s], nodes, np.full(len(nodes), 0.25 * self.t))
            nodes, err = nodes[np.isfinite(err)], err[np.isfinite(err)]
        if s in self.nodes:  # the nodes found before stay (faces failing now may lie at others)
            known, known_err = self.nodes[s]
            fresh = norm(nodes - known[_nearest(nodes, known)]) > 0.01 * self.t
            nodes, err = np.concatenate([known, nodes[fresh]]), np.concatenate([known_err, err[fresh]])
        if len(nodes):
            self.nodes[s] = (nodes, err)
        return nodes

    def contract(self, failed, *, probe=False, pull=0.5):
        """Pull the mesh around the nodes next to ``failed`` faces in; returns the faces touched or None.

        A node's reach ``r`` is the farthest corner of the failed faces nearest it that lie about it (within
        ``_NECK`` times their longest edge, or ``4 t``). Vertices within ``r`` move half the way to the node (a
        quarter of it beyond ``_WIDE`` tolerances), those up to ``_FALLOFF r`` less (none beyond), along the
        line to the node (a cone's generator), then onto the surface by Newton's method. Moves that would turn
        a face over are undone. The neck a manifold mesh keeps at a node so narrows until the point
        certificate holds for it. A neck no wider than ``_WIDE`` tolerances moves only the corners of its failed
        faces, and by ``pull`` of their distance to the node. With ``widest`` set, a reach beyond it stops the
        certification instead (``too_wide``); ``probe`` only looks for that.
        """
        mesh, surfaces = self.mesh, self.surfaces
        v, faces = mesh.vertices, mesh.faces
        sup = mesh.support[failed]
        movers, targets = [], []
        for s in np.unique(sup[~surfaces.is_plane(sup)]).tolist():
            f = failed[sup == s]
            nodes = self.find_nodes(s, f)
            if not len(nodes):
                continue
            _, neck, reach = self._necks(s, f)
            if self.widest is not None and reach.max(initial=0.0) > self.widest:
                self.too_wide = True
                return None
            if probe or not neck.any():
                continue
            # the vertices within _FALLOFF reaches of a node pulled in: those in the box of those balls first
            act = reach > 0
            span = _FALLOFF * reach[act, None]
            lo_box, hi_box = (nodes[act] - span).min(axis=0), (nodes[act] + span).max(axis=0)
            inside = np.all((v >= lo_box) & (v <= hi_box), axis=1)
            own = np.flatnonzero(inside)
            near_faces = np.flatnonzero(inside[faces].any(axis=1))
            lo, hi, third = vertex_sources(len(v), faces[near_faces], mesh.support[near_faces])
            own = own[(lo[own] == s) & (hi[own] == s) & ~third[own]]
            k = _nearest(v[own], nodes)
            r = norm(v[own] - nodes[k])
            # a narrow neck: only its own corners move (moving all around it breaks certified faces by the
            # thousand, and splits about it only multiply the faces across the neck)
            corner = np.zeros(len(v), bool)
            corner[faces[f[neck]].ravel()] = True
            keep = (r < _FALLOFF * reach[k]) & ((reach[k] > _WIDE * self.t) | corner[own])
            own, k, r = own[keep], k[keep], r[keep]
            if not own.size:
                continue
            inner = np.where(reach[k] > _WIDE * self.t, 0.25, pull)
            factor = inner + (1.0 - inner) * np.clip((r / np.maximum(reach[k], 1e-300) - 1.0) / (_FALLOFF - 1.0), 0, 1)
            start = nodes[k] + factor[:, None] * (v[own] - nodes[k])
            q, ok = surfaces._newton(s, start.T, norm(start - v[own]) + 0.25 * r)
            movers.append(own[ok])
            targets.append(q.T[ok])
        if not movers or not sum(len(m) for m in movers):
            return None
        moved, target = np.concatenate(movers), np.concatenate(targets)
        is_moved = np.zeros(len(v), bool)
        is_moved[moved] = True
        around = np.flatnonzero(is_moved[faces].any(axis=1))  # the faces a move can turn
        before = mesh.face_normals(around)
        old = v[moved].copy()
        v[moved] = target
        for _ in range(4):  # undo moves that turned a face over or made a sliver
            n2 = mesh.face_normals(around)
            bad = dot(n2, before) <= 0.2 * norm(n2) * norm(before)
            back = np.zeros(len(v), bool)
            back[faces[around[bad]].ravel()] = True
            back = back[moved] & np.any(v[moved] != old, axis=1)
            if not back.any():
                break
            v[moved[back]] = old[back]
        touched = np.zeros(len(v), bool)
        touched[moved[np.any(v[moved] != old, axis=1)]] = True
        hit = around[touched[faces[around]].any(axis=1)]
        if not hit.size:
            return None
        self.certified[hit] = False
        return hit

    def split(self, failed, *, longest=None):
        """Split, in each failed face, the edge whose midpoint is farthest from the surface; returns the new faces.

        Faces where ``longest`` (bool, like ``failed``) have their longest edge split instead.

        From the second round on, every edge of a face that still fails is split where the surface is resolved
        there (:meth:`resolved`): a single split seldom suffices twice, and the closure of each round makes new
        faces that fail. Next to singular points more splits do not narrow a neck (the contraction does): one
        edge a face there.
        """
        mesh = self.mesh
        fe = mesh.edges.of_half.reshape(-1, 3)[failed]
        rows, inv = np.unique(fe.ravel(), return_inverse=True)
        length = mesh.edges.lengths(mesh.vertices, rows)
        inv = inv.reshape(-1, 3)
        points, ok, sag = remesh.project_midpoints(mesh, self.surfaces, rows)
        # no vertex off the surface: an edge whose midpoint does not project (next to a node) stays whole, and
        # the contraction towards the node narrows what is left
        score = np.where(ok & (length > self.min_edge), np.abs(sag), -np.inf)
        longest = np.zeros(len(failed), bool) if longest is None else longest
        by = np.where(longest[:, None], np.where(np.isfinite(score), length, -np.inf)[inv], score[inv])
        pick = inv[np.arange(len(failed)), np.argmax(by, axis=1)]
        if self.splits:  # failing after a split already: all edges where the surface is resolved
            pick = np.concatenate([pick, inv[self.resolved(failed)].ravel()])
        pick = np.unique(pick[np.isfinite(score[pick])])
        if not pick.size:
            return None
        if len(mesh.faces) + 4 * len(pick) > self.max_faces:
            self.budget = True
            return None
        grown = E.longest_edge_closure(mesh.edges, mesh.vertices, rows[pick])
        extra = np.setdiff1d(grown, rows[pick])
        rows, points = rows[pick], points[pick]
        if extra.size:
            more, use, _ = remesh.project_midpoints(mesh, self.surfaces, extra)
            rows, points = np.concatenate([rows, extra[use]]), np.concatenate([points, more[use]])
        _, changed, _ = remesh.split_at(mesh, rows, points)
        self.certified = np.concatenate([self.certified, np.zeros(len(mesh.faces) - len(self.certified), bool)])
        flipped = np.zeros(len(mesh.faces), bool)
        flipped[changed] = True
        remesh.flip_delaunay(
            mesh,
            surfaces=self.surfaces,
            deviation=self.t,
            candidates=_edges_of(mesh, changed),
            rounds=2,
            flipped=flipped,
        )
        changed = np.flatnonzero(flipped)
        self.certified[changed] = False
        self.splits += 1
        return changed
