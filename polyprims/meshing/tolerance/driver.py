"""Refine an exact-vertex mesh until every triangle is certified within a tolerance of what it stands for.

:func:`refine` takes a closed mesh from the uniform mesher or the CSG layer (its ``face_source`` and
``sources``; faces with ``face_source`` -1 lie on planes of the box) and runs:

1. *Shape*: Delaunay flips and tangential smoothing with projection onto the exact surface, on the coarse
   mesh (cheap there; the marching-cubes triangles are poor).
2. *Refine*: rounds of sagitta-driven splitting. An edge is split when its midpoint, projected onto the
   edge's supports, moves by more than ``alpha * t``; children inherit a predicted sagitta (a quarter of
   their parent's) so that only edges of unknown sagitta are projected. Delaunay flips after each round.
   The rounds stop when fewer than a 500th of the edges are left to split (the certificate phase finishes
   those), after about ``log2(size / t) / 2 + 6`` rounds, and never split edges shorter than ``t / 2``
   (sagittas that do not shrink are singular sets). One more smoothing and flip round follows.
3. *Certify*: every surface triangle is checked by the offset certificate (Bernstein bounds of ``f`` on
   ``T +- t n``, :mod:`polyprims.adaptive.certify`), the few left by the vertex certificate (tiny triangles
   at singular points); the longest edge of each triangle that fails is split and the new triangles are
   checked again, until all pass or the budget (faces, rounds, edge length) is spent. Cap triangles lie in
   their box plane exactly and need no certificate.

The stats say how many triangles were certified, the certified bound, a sampled deviation and where
certification failed.
"""

from time import perf_counter

import numpy as np

from ...limits import TOLERANCE_MAX_FACES, TOLERANCE_MAX_ROUNDS
from ..stats import Message
from . import certify, operations, topology
from .geometry import norm
from .state import AdaptiveMesh
from .supports import Supports

_ALPHA = 1.0
"""Sagitta, as a fraction of the tolerance, above which an edge is split in the refine phase."""

_FEW = 0.002
"""The refine phase stops when fewer than this fraction of the edges are to be split."""


def _planes_of_caps(vertices, faces, face_source):
    """Find the plane (axis, value) of every cap face: the axis on which its corners spread least.

    Also returns the corners' spread along it (zero for faces exactly in their plane; the mesher's splices can
    leave a few off by rounding).
    """
    cap = np.flatnonzero(face_source < 0)
    tri = vertices[faces[cap]]
    spread = tri.max(axis=1) - tri.min(axis=1)
    axis = np.argmin(spread, axis=1)
    rows = np.arange(len(cap))
    value = tri[rows, 0, axis]
    keys = np.stack([axis.astype(np.float64), value], 1)
    planes, inverse = np.unique(keys, axis=0, return_inverse=True)
    return cap, inverse.ravel(), planes, spread[rows, axis]


def refine(
    mesh,
    sources,
    box,
    tolerance,
    *,
    alpha=_ALPHA,
    max_faces=TOLERANCE_MAX_FACES,
    max_rounds=TOLERANCE_MAX_ROUNDS,
    smooth_rounds=4,
    progress=None,
):
    """Refine ``mesh`` until every triangle is within ``tolerance`` of its surface (module docstring).

    Parameters
    ----------
    mesh : Mesh
        Closed, exact-vertex start mesh with ``face_source`` (-1 for cap faces on box planes).
    sources : list of Poly
        World-space primitives ``face_source`` refers to.
    box : array_like (2, 3)
        The meshing box (for scales and rounding bounds).
    tolerance : float
        World units.
    alpha : float, keyword-only
        Split threshold of the refine phase, as a fraction of ``tolerance``.
    max_faces, max_rounds : int, keyword-only
        Budget: refinement stops (and says so) beyond these.
    smooth_rounds : int, keyword-only
        Smoothing rounds on the start mesh.
    progress : callable, optional, keyword-only
        ``progress(fraction, message)``.

    Returns
    -------
    vertices, faces, face_source, info
        ``info``: ``uncertified``, ``uncertified_box``, ``by_vertex``, ``rounds``, ``messages`` (coded
        :class:`~polyprims.meshing.stats.Message`) and ``time`` (seconds per stage and operation).
    """
    t_start = perf_counter()
    box = np.asarray(box, dtype=np.float64)
    size = float(np.max(box[1] - box[0]))
    t = float(tolerance)
    report = progress or (lambda fraction, message: None)
    times = {"measure": 0.0, "split": 0.0, "edges": 0.0, "flips": 0.0, "certificates": 0.0}

    def clock(name, start):
        now = perf_counter()
        times[name] += now - start
        return now

    warnings = []
    cap, plane_of, planes, off_plane = _planes_of_caps(mesh.vertices, mesh.faces, mesh.face_source)
    supports = Supports(sources, planes, size)
    support = np.asarray(mesh.face_source, dtype=np.int64).copy()
    support[cap] = len(sources) + plane_of
    nf = len(mesh.faces)
    state = AdaptiveMesh(
        np.array(mesh.vertices, dtype=np.float64),
        np.array(mesh.faces, dtype=np.int64),
        support,
        np.full((nf, 3), np.nan),
        np.zeros(nf, bool),
    )
    bounds = [certify.SourceBounds(s, box, 2 * t) for s in sources]

    # 1. shape the coarse mesh (smoothing moves vertices only: the edge table stays valid)
    t0 = perf_counter()
    et = topology.edges(state.faces, state.nv)
    flips = operations.flip_edges(state, et)
    for _ in range(smooth_rounds):
        operations.smooth(state, supports)
        flips += operations.flip_edges(state, et)
    times["shape"] = perf_counter() - t0
    report(0.1, "shaping done")

    # 2. sagitta-driven refinement
    t0 = perf_counter()
    split_total, rounds = 0, 0
    # each round halves the edges that bend most; a smooth surface needs about log2(step / length) rounds,
    # and more only where sagittas do not shrink (singular sets), which the certificate phase handles
    refine_rounds = min(max_rounds, int(0.5 * np.log2(size / t)) + 6)
    while rounds < refine_rounds:
        c = perf_counter()
        s = operations.measure_sagittas(state, supports, et)
        c = clock("measure", c)
        # an edge shorter than t with a sagitta above alpha t is next to a singular set: the certificate
        # phase decides those (a smooth surface bends that much only at curvature radii below t)
        long_enough = operations.edge_lengths(state, et) > 0.5 * t
        rows = np.flatnonzero(np.isfinite(s) & (s > alpha * t) & long_enough)
        if len(rows) <= _FEW * len(s):
            break  # the few left are the certificate's business: splitting them here costs a round each
        if len(state.faces) + 3 * len(rows) > max_faces:
            warnings.append(
                Message("tolerance-budget", f"refinement stopped at {len(state.faces)} triangles (max {max_faces})")
            )
            break
        count, irregular = operations.split_edges(state, supports, et, rows)
        c = clock("split", c)
        split_total += count
        et = topology.edges(state.faces, state.nv)
        c = clock("edges", c)
        flips += operations.flip_edges(state, et, faces_mask=irregular, rounds=2)
        clock("flips", c)
        rounds += 1
        report(min(0.1 + 0.08 * rounds, 0.6), f"refining: {len(state.faces)} triangles")
    # one more round of smoothing and flips over the whole mesh: the splits leave the start mesh's
    # irregularities (caps, transitions between levels) that the certificate phase would keep
    c = perf_counter()
    operations.smooth(state, supports)
    flips += operations.flip_edges(state, et, rounds=1)
    clock("flips", c)
    times["refine"] = perf_counter() - t0

    # 3. certify, split what fails
    t0 = perf_counter()
    # cap faces lie in their plane: within t of it unless the start mesh left one off it by more
    state.certified |= supports.is_plane(state.support)
    min_edge = max(t / 4, 1e-9 * size)
    cert = _Certifier(state, supports, bounds, t, min_edge, max_faces, clock)
    et = cert.run(et, max_rounds, report)
    flips += cert.flips
    cert_rounds, by_vertex = cert.rounds, cert.by_vertex
    if cert.budget or cert.rounds >= max_rounds:
        warnings.append(
            Message(
                "tolerance-budget",
                f"certification stopped at {len(state.faces)} triangles and {cert.rounds} rounds "
                f"(max {max_faces} triangles, {max_rounds} rounds)",
            )
        )
    times["certify"] = perf_counter() - t0
    state.compact()
    face_source = np.where(supports.is_plane(state.support), -1, state.support).astype(np.int32)
    where = None
    uncertified = int((~state.certified).sum())
    if uncertified:
        corners = state.triangles(np.flatnonzero(~state.certified)).reshape(-1, 3)
        where = (tuple(corners.min(axis=0).tolist()), tuple(corners.max(axis=0).tolist()))
        warnings.append(
            Message(
                "tolerance-unmet",
                f"{uncertified} triangles could not be certified within tolerance {t:g} inside the box "
                f"{np.round(where[0], 6).tolist()} to {np.round(where[1], 6).tolist()} (singular points or budget)",
            )
        )
    times["refine_total"] = perf_counter() - t_start
    info = {
        "uncertified": uncertified,
        "uncertified_box": where,
        "by_vertex": by_vertex,
        "rounds": rounds + cert_rounds,
        "messages": warnings,
        "time": times,
    }
    return state.vertices, state.faces, face_source, info


class _Certifier:
    """Phase 3 of :func:`refine`: certify, split the longest edge of what fails, again.

    While many faces fail, a round works on the whole mesh. When few do, the rounds run on the faces within
    two rings of them (a submesh whose border edges are not split), so that a round costs in proportion to
    the failures, not to the mesh; the submesh goes back into the mesh after up to eight rounds. The loop
    stops after ``max_rounds`` rounds, at the face budget, or when three sessions in a row did not bring
    the failures below nine tenths of the fewest so far (singular sets where no split helps).
    """

    def __init__(self, state, supports, bounds, t, min_edge, max_faces, clock):
        self.state, self.supports, self.bounds, self.t = state, supports, bounds, t
        self.min_edge, self.max_faces, self.clock = min_edge, max_faces, clock
        self.rounds = self.flips = self.by_vertex = self.failed = 0
        self.budget = False

    def check(self, state):
        """Certify the uncertified faces of ``state``; returns the ids of those that fail."""
        todo = np.flatnonzero(~state.certified)
        if not todo.size:
            return todo
        c = perf_counter()
        passed, vertex_ok = _certify_faces(state, self.supports, self.bounds, todo, self.t)
        self.clock("certificates", c)
        self.by_vertex += int(vertex_ok.sum())
        state.certified[todo[passed]] = True
        return todo[~passed]

    def split(self, state, et, failed, total_faces, outside=None):
        """Split the longest edge of each failed face (not border edges); returns the new edge table or None."""
        rows = _longest_edges(state, et, failed, self.min_edge)
        rows = rows[et.h1[rows] >= 0] if len(rows) else rows
        if not rows.size:
            return None
        if total_faces + 4 * len(rows) > self.max_faces:
            self.budget = True
            return None
        c = perf_counter()
        operations.split_edges(state, self.supports, et, rows, unprojected=self.t)
        c = self.clock("split", c)
        et = topology.edges(state.faces, state.nv)
        c = self.clock("edges", c)
        self.flips += operations.flip_edges(
            state, et, edge_mask=operations.new_edges(state, et), rounds=1, outside=outside
        )
        self.clock("flips", c)
        self.rounds += 1
        return et

    def run(self, et, max_rounds, report):
        """Certify the whole mesh; returns its edge table (up to date)."""
        state = self.state
        failed = self.check(state)
        best, stalls = len(failed), 0
        while failed.size and self.rounds < max_rounds and not self.budget and stalls < 3:
            if len(failed) > 0.1 * len(state.faces):
                new = self.split(state, et, failed, len(state.faces))
                if new is None:
                    break
                et = new
                failed = self.check(state)
            else:
                progressed = self._local(failed, max_rounds)
                et = topology.edges(state.faces, state.nv)
                failed = np.flatnonzero(~state.certified)
                if not progressed:
                    break
            # stop when the failures no longer shrink (next to singular sets they can grow without end)
            stalls = stalls + 1 if len(failed) > 0.9 * best else 0
            best = min(best, len(failed))
            report(min(0.6 + 0.01 * self.rounds, 0.95), f"certifying: {len(failed)} triangles left")
        self.failed = len(failed)
        return et

    def _local(self, failed, max_rounds, *, rings=2, inner_rounds=8):
        state = self.state
        region = np.zeros(len(state.faces), bool)
        region[failed] = True
        for _ in range(rings):
            near = np.zeros(state.nv, bool)
            near[state.faces[region].ravel()] = True
            region = near[state.faces].any(axis=1)
        sub = AdaptiveMesh(
            state.vertices, state.faces[region], state.support[region], state.sagitta[region], state.certified[region]
        )
        sub.unprojected = state.unprojected
        et = topology.edges(sub.faces, sub.nv)
        outside = np.zeros(state.nv, bool)
        outside[state.faces[~region].ravel()] = True
        rounds0 = self.rounds
        fails = np.flatnonzero(~sub.certified)
        for _ in range(inner_rounds):
            if not fails.size or self.rounds >= max_rounds:
                break
            new = self.split(sub, et, fails, len(state.faces) - int(region.sum()) + len(sub.faces), outside)
            if new is None:
                break
            et = new
            fails = self.check(sub)
        keep = ~region
        state.vertices, state.unprojected = sub.vertices, sub.unprojected
        state.faces = np.concatenate([state.faces[keep], sub.faces])
        state.support = np.concatenate([state.support[keep], sub.support])
        state.sagitta = np.concatenate([state.sagitta[keep], sub.sagitta])
        state.certified = np.concatenate([state.certified[keep], sub.certified])
        return self.rounds > rounds0


def _certify_faces(state, supports, bounds, rows, t):
    """Certify faces ``rows``: the offset certificate, then the vertex certificate; (passed, by_vertex)."""
    passed = np.zeros(len(rows), bool)
    by_vertex = np.zeros(len(rows), bool)
    sup = state.support[rows]
    for s in np.unique(sup).tolist():
        sel = np.flatnonzero(sup == s)
        if s >= supports.n_sources:
            passed[sel] = True
            continue
        tri = state.triangles(rows[sel])
        ok = certify.certify_offset(supports.sources[s], bounds[s], tri, t)
        rest = np.flatnonzero(~ok)
        if rest.size:
            small = _small(tri[rest], t)
            rest = rest[small]
        if rest.size:
            corners = state.faces[rows[sel[rest]]]
            verts, inv = np.unique(corners.ravel(), return_inverse=True)
            radius = np.full(len(verts), 0.05 * t)
            err = certify.vertex_errors(supports.sources[s], bounds[s], state.vertices[verts], radius)
            vok = certify.certify_by_vertex(tri[rest], err[inv.reshape(-1, 3)], t)
            ok[rest[vok]] = True
            by_vertex[sel[rest[vok]]] = True
        passed[sel] = ok
    return passed, by_vertex


def _small(tri, t):
    """Triangles small enough for the vertex certificate (longest edge under the tolerance)."""
    e = norm(tri - tri[:, [1, 2, 0]])
    return np.sort(e, axis=1)[:, 1] < t


def _longest_edges(state, et, faces, min_edge):
    """Edge ids of the longest edge of each face in ``faces`` (once each), skipping edges below ``min_edge``."""
    h = 3 * faces[:, None] + np.arange(3)
    tri = state.vertices[state.faces[faces]]
    length = norm(tri[:, [1, 2, 0]] - tri)
    k = np.argmax(length, axis=1)
    e = et.of_half[h[np.arange(len(faces)), k]]
    e = e[length[np.arange(len(faces)), k] > min_edge]
    return np.unique(e)
