"""Hidden crossings: roots on grid edges that the node signs miss, bounded by Bernstein coefficients.

Step 5 of :mod:`polyprims.meshing.leaf` says what is scanned and what counts as significant.

References
----------
J. M. Lane, R. F. Riesenfeld, "Bounds on a polynomial", BIT 21 (1981) (Descartes' rule of signs in the
Bernstein basis: a segment with at most one sign variation holds at most one root).
"""

import numpy as np

from .. import roots as _roots
from ..bernstein import halve, interval_matrix, variations
from ..horner import horner
from .records import HiddenScan

_SEGMENT = None  # edges per Bernstein segment along grid lines; None: 16 up to degree 4, else 8 (measured best)


def hidden_crossings(gp, inside, *, levels=24, deep_fraction=0.1):
    """Roots on grid edges beyond what the node classes show, as a :class:`HiddenScan` (hidden, detached, ...).

    *hidden*: extra roots on edges where the polynomial reaches the other class at one of 33 samples
    (a sliver at least about a 32nd of the step wide); *tangencies*: the others (touching, or roots
    closer than that, often at rounding level, where the count itself depends on rounding);
    *significant*: hidden crossings whose edge has no neighbouring node of the other class
    (*detached*) or whose sliver reaches deeper than ``deep_fraction`` of the step (a thin tube, a
    narrow gap): these are what ``refine='auto'`` acts on; *where* (K, 3) holds the world midpoints of
    their edges.

    Every grid line is cut into segments of 16 edges (8 above degree 4); the sign variations of the Bernstein
    coefficients on a segment bound its roots. Segments whose bound exceeds the class changes are
    split (de Casteljau) down to single edges, and edges still in doubt further, until every piece has
    at most one variation (0 or 1 certified roots) or ``levels`` halvings are spent; pieces left in doubt
    are counted by :func:`polyprims.roots.count_roots`. Roots within 1e-9 of a step from a node belong
    to the node (its class decides them) and are not hidden.
    """
    n = gp.local.order
    shape = inside.shape
    hidden = detached = tangencies = 0
    where = []
    seg_len = _SEGMENT or (16 if n <= 4 else 8)
    split = int(np.log2(seg_len))
    step = float(np.max(2 * gp.half / (np.array(shape) - 1)))
    flat = inside.ravel()
    strides = np.array([shape[1] * shape[2], shape[2], 1])
    sub = np.arange(seg_len)
    for axis in range(3):
        m = shape[axis]
        others = [b for b in range(3) if b != axis]
        coeffs = np.ascontiguousarray(gp.line_coeffs(axis).reshape(n + 1, -1))  # (n+1, L), highest first
        params = gp.params[axis]
        ds = (params[-1] - params[0]) / (m - 1)
        starts = np.arange(0, m - 1, seg_len)
        mats = interval_matrix(n, params[0] + starts * ds, params[0] + (starts + seg_len) * ds)
        # Bernstein coefficients of every line on every segment, one matrix product: (S, n+1, L). A
        # segment with at most one sign variation has at most one root, which its end classes then show,
        # so only segments with two or more variations can hold a hidden crossing.
        bern = (np.ascontiguousarray(mats.reshape(-1, n + 1)) @ coeffs).reshape(len(starts), n + 1, -1)
        seg, line = np.nonzero(variations(bern, axis=1) >= 2)
        if not seg.size:
            continue
        pieces = bern[seg, :, line]
        # classes of the nodes of those segments only
        j, k = np.divmod(line, shape[others[1]])
        base = j * strides[others[0]] + k * strides[others[1]]
        nodes = starts[seg][:, None] + np.arange(seg_len + 1)
        valid = nodes[:, 1:] <= m - 1
        cls = flat[base[:, None] + np.minimum(nodes, m - 1) * strides[axis]]
        ch_edges = (cls[:, 1:] != cls[:, :-1]) & valid  # (P, seg_len)
        sus = variations(pieces) > ch_edges.sum(axis=1)
        if not sus.any():
            continue
        pieces, seg, line, ch_edges, valid, cls = pieces[sus], seg[sus], line[sus], ch_edges[sus], valid[sus], cls[sus]
        for _ in range(split):
            left, right = halve(pieces)
            pieces = np.stack([left, right], axis=1).reshape(-1, n + 1)
        edge = (starts[seg][:, None] + sub).ravel()
        line = np.repeat(line, seg_len)
        real = valid.ravel()
        pieces, edge, line, ch = pieces[real], edge[real], line[real], ch_edges.ravel()[real]
        # The node classes are the authority at the ends (their values were rounded separately).
        for end, c in ((0, cls[:, :-1].ravel()[real]), (n, cls[:, 1:].ravel()[real])):
            pieces[:, end] = np.where(c, -np.abs(pieces[:, end]) - 1e-300, np.abs(pieces[:, end]))
        doubt = variations(pieces) > ch
        pieces, edge, line, ch = pieces[doubt], edge[doubt], line[doubt], ch[doubt]
        if not len(edge):
            continue
        count = np.zeros(len(edge), np.int64)
        owner = np.arange(len(edge))
        lo = params[0] + edge * ds
        width = np.full(len(edge), ds)
        tol = 1e-9 * ds
        # A piece whose coefficients are all within rounding of zero cannot be decided in float64: it
        # counts as a root pair here, and the depth test below calls it a tangency.
        noise = 64 * np.finfo(float).eps * np.abs(coeffs[:, line]).sum(axis=0)
        for _ in range(levels):
            v = variations(pieces)
            flat_piece = np.abs(pieces).max(axis=1) <= noise[owner]
            v = np.where(flat_piece & (v > 1), 2, v)
            done = (v <= 1) | flat_piece
            count += np.bincount(owner[done], weights=v[done], minlength=len(edge)).astype(np.int64)
            keep = ~done
            pieces, owner, lo, width = pieces[keep], owner[keep], lo[keep], width[keep]
            if not len(owner):
                break
            left, right = halve(pieces)
            pieces = np.concatenate([left, right])
            owner = np.concatenate([owner, owner])
            width = np.concatenate([0.5 * width, 0.5 * width])
            lo = np.concatenate([lo, lo + width[: len(lo)]])
        if len(owner):
            a = np.maximum(lo, params[0] + edge[owner] * ds + tol)
            b = np.minimum(lo + width, params[0] + (edge[owner] + 1) * ds - tol)
            ok = a <= b
            c = np.maximum(_roots.count_roots(coeffs[:, line[owner[ok]]].T, a[ok], b[ok]), 0)
            count += np.bincount(owner[ok], weights=c, minlength=len(edge)).astype(np.int64)
        # a root at a node shows in the Bernstein end coefficient; the node's class already accounts for it
        extra = count - ch
        mask = extra > 0
        if not mask.any():
            continue
        det = _detached(inside, axis, line[mask], edge[mask], shape)
        depth = _depth(
            gp,
            axis,
            coeffs[:, line[mask]],
            params[0] + edge[mask] * ds,
            ds,
            ch_end_inside=flat_inside_at(flat, strides, axis, others, shape, line[mask], edge[mask]),
            line=line[mask],
        )
        wide = depth > 1e-9 * step
        hidden += int(extra[mask][wide].sum())
        tangencies += int(extra[mask][~wide].sum())
        significant = det | (depth > deep_fraction * step)
        detached += int(significant.sum())
        if significant.any():
            j, k = np.divmod(line[mask][significant], shape[others[1]])
            node = np.empty((len(j), 3))
            node[:, axis] = params[0] + (edge[mask][significant] + 0.5) * ds
            node[:, others[0]] = gp.params[others[0]][j]
            node[:, others[1]] = gp.params[others[1]][k]
            where.append(gp.centre + gp.half * node)
    return HiddenScan(hidden, detached, tangencies, np.concatenate(where) if where else np.zeros((0, 3)))


def _detached(inside, axis, line_index, edge, shape):
    """Which of the given edges have no node of the other class among their side neighbours."""
    others = [b for b in range(3) if b != axis]
    j, k = np.unravel_index(line_index, (shape[others[0]], shape[others[1]]))
    idx = np.zeros((len(edge), 3), np.int64)
    idx[:, axis] = edge
    idx[:, others[0]] = j
    idx[:, others[1]] = k
    own = inside[idx[:, 0], idx[:, 1], idx[:, 2]]
    attached = np.zeros(len(edge), bool)
    for step in (0, 1):
        for b in others:
            for d in (-1, 1):
                q = idx.copy()
                q[:, axis] += step
                q[:, b] += d
                ok = (q[:, b] >= 0) & (q[:, b] < shape[b])
                qq = np.clip(q, 0, np.array(shape) - 1)
                attached |= ok & (inside[qq[:, 0], qq[:, 1], qq[:, 2]] != own)
    return ~attached


def flat_inside_at(flat, strides, axis, others, shape, line, edge):
    """Class of the start node of each (line, edge) along ``axis``."""
    j, k = np.divmod(line, shape[others[1]])
    return flat[j * strides[others[0]] + k * strides[others[1]] + edge * strides[axis]]


def _depth(gp, axis, coeffs, lo, ds, *, ch_end_inside, line, samples=33):
    """How far (world units) the hidden part of each edge reaches into the other class.

    ``coeffs`` (n+1, M) holds the edge polynomials, one a column, highest degree first. Each is sampled at
    ``samples`` points; at the sample most of the other class the
    first-order distance ``|f| / |grad f|`` (exact gradient of the grid polynomial) is the estimate.
    Zero where no sample is of the other class (a sliver thinner than a 32nd of the step).
    """
    t = lo[:, None] + ds * np.linspace(0.0, 1.0, samples)[None, :]
    vals = horner(coeffs[:, :, None], t)
    signed = np.where(ch_end_inside[:, None], vals, -vals)  # > 0 means the other class
    best = np.argmax(signed, axis=1)
    rows = np.arange(len(t))
    depth = np.zeros(len(t))
    other = signed[rows, best] > 0
    if other.any():
        others = [b for b in range(3) if b != axis]
        j, k = np.divmod(line[other], len(gp.params[others[1]]))
        pts = np.empty((int(other.sum()), 3))
        pts[:, axis] = t[rows[other], best[other]]
        pts[:, others[0]] = gp.params[others[0]][j]
        pts[:, others[1]] = gp.params[others[1]][k]
        value, grad = gp.local.value_and_gradient(pts)
        gnorm = np.linalg.norm(grad / gp.half, axis=1)
        depth[other] = np.abs(value) / np.where(gnorm > 0, gnorm, np.inf)
    return depth
