"""Vertex placement: each marching-cubes edge midpoint moved, in float64, onto the root of its edge polynomial."""

import numpy as np

from .. import roots as _roots


def place_vertices(verts, axes, gp, lines, method):
    """Exact float64 vertex positions from marching-cubes midpoints (``verts`` in padded index units).

    Returns (vertices (V, 3), weld keys (V,) int64 (node index for vertices on a node, else unique),
    on_surface (V,) bool (False for cap vertices on edges into the padding), nudge (V, 3): for a surface
    vertex that landed on a node, the vector along its edge to the edge's other end, else zero).
    """
    shape = np.array([len(a) for a in axes])
    v2 = np.rint(verts * 2.0).astype(np.int64)
    odd = (v2 & 1).astype(bool)
    axis = np.argmax(odd, axis=1)
    node = (v2 - odd) // 2 - 1  # start node of the edge, unpadded (may be -1 on the edge axis)
    rows = np.arange(len(v2))
    start = node[rows, axis]
    cap_low = start < 0
    cap_high = start >= shape[axis] - 1
    on_surface = ~(cap_low | cap_high)
    idx = node.copy()
    idx[rows[cap_low], axis[cap_low]] = 0
    vertices = np.empty((len(v2), 3))
    for a in range(3):
        vertices[:, a] = axes[a][np.clip(idx[:, a], 0, shape[a] - 1)]
    at_node = ~on_surface
    nudge = np.zeros_like(vertices)
    sel = np.flatnonzero(on_surface)
    ax = axis[sel]
    i = idx[sel, ax]
    columns = np.empty((lines[0].shape[0], sel.size))  # edge polynomials, one column each
    lo, hi = np.empty(sel.size), np.empty(sel.size)
    for a in range(3):
        mine = np.flatnonzero(ax == a)
        others = [b for b in range(3) if b != a]
        columns[:, mine] = lines[a][:, idx[sel[mine], others[0]], idx[sel[mine], others[1]]]
        lo[mine], hi[mine] = gp.params[a][i[mine]], gp.params[a][i[mine] + 1]
    s = _edge_roots(columns, lo, hi, method)
    world = gp.centre[ax] + gp.half[ax] * s
    for a in range(3):
        mine = np.flatnonzero(ax == a)
        ia = i[mine]
        x0, x1 = axes[a][ia], axes[a][ia + 1]
        x = np.clip(world[mine], x0, x1)
        at_lo = (s[mine] <= lo[mine]) | (x == x0)
        at_hi = ~at_lo & ((s[mine] >= hi[mine]) | (x == x1))
        x[at_lo] = x0[at_lo]
        x[at_hi] = x1[at_hi]
        vertices[sel[mine], a] = x
        idx[sel[mine[at_hi]], a] += 1
        at_node[sel[mine[at_lo | at_hi]]] = True
        nudge[sel[mine[at_lo]], a] = x1[at_lo] - x0[at_lo]
        nudge[sel[mine[at_hi]], a] = x0[at_hi] - x1[at_hi]
    node_key = (idx[:, 0] * shape[1] + idx[:, 1]) * shape[2] + idx[:, 2]
    keys = np.where(at_node, node_key, shape.prod() + rows)
    return vertices, keys, on_surface, nudge


def _horner(c, x):
    out = c[:, 0].copy()
    for k in range(1, c.shape[1]):
        out = out * x + c[:, k]
    return out


def _edge_roots(columns, lo, hi, method, *, iterations=100):
    """A root of each polynomial in [lo, hi] where the ends have opposite classes.

    ``columns`` (n+1, M) holds one polynomial per column, highest degree first. ``method`` 'sturm' /
    'closed' asks :func:`polyprims.roots.real_roots` and takes the first root in the edge; polynomials
    without one there (the node classes come from a separately rounded evaluation) and method 'auto'
    use Newton steps with a certificate, then a bracketed Newton iteration for the rest. Returns (M,)
    parameters in [lo, hi].
    """
    out = np.full(columns.shape[1], np.nan)
    if method in ("sturm", "closed"):
        r, off = _roots.real_roots(columns.T, lo, hi, method=method)
        has = off[1:] > off[:-1]
        out[has] = r[off[:-1][has]]
    todo = np.flatnonzero(np.isnan(out))
    if todo.size == out.size:
        x, ok = _fast_newton(columns, lo, hi)
        out[ok] = x[ok]
        todo = np.flatnonzero(~ok)
    elif todo.size:
        x, ok = _fast_newton(columns[:, todo], lo[todo], hi[todo])
        out[todo[ok]] = x[ok]
        todo = todo[~ok]
    if todo.size:
        out[todo] = _bracketed_newton(columns[:, todo].T, lo[todo], hi[todo], iterations=iterations)
    return out


def _fast_newton(ct, lo, hi, *, steps=3):
    """A few plain Newton steps from the regula-falsi point, then a check.

    A row is accepted when the ends bracket a root, its last Newton step is within four ulps and the
    polynomial changes sign across the result (at the neighbouring floats), or when the value is exactly
    zero; the others go to :func:`_bracketed_newton`. ``ct`` is (n+1, M), one polynomial a column
    (contiguous rows keep Horner's rule fast).
    Returns (x (M,), accepted (M,) bool).
    """
    n = ct.shape[0] - 1
    dct = ct[:-1] * np.arange(n, 0, -1)[:, None]

    def horner(t, x):
        out = t[0].copy()
        for k in range(1, len(t)):
            out *= x
            out += t[k]
        return out

    fa, fb = horner(ct, lo), horner(ct, hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (lo * fb - hi * fa) / (fb - fa)
        x = np.where(np.isfinite(x), np.clip(x, lo, hi), 0.5 * (lo + hi))
        for _ in range(steps):
            x = np.clip(x - horner(ct, x) / horner(dct, x), lo, hi)
        fx = horner(ct, x)
        step = fx / horner(dct, x)
    small = np.abs(step) <= 4 * np.spacing(np.abs(x))
    # Converged inside the edge and certified by a sign change at the neighbouring floats (a root within
    # one ulp); the rest (noisy values next to singular points) go to the bracketed iteration.
    fl, fh = horner(ct, np.nextafter(x, lo)), horner(ct, np.nextafter(x, hi))
    certified = (np.sign(fl) * np.sign(fh) <= 0) | (np.sign(fl) * np.sign(fx) <= 0)
    ok = ((small & (x >= lo) & (x <= hi) & certified) | (fx == 0)) & (np.sign(fa) * np.sign(fb) < 0) & np.isfinite(x)
    return x, ok


def _bracketed_newton(c, a, b, *, iterations=100):
    """Root of each row's polynomial in its bracket [a, b] by Newton's method safeguarded by bisection.

    The bracket shrinks with the sign of every new value, a Newton step that leaves it is replaced by
    bisection, and a row stops when its Newton step is within two ulps (or the bracket is one ulp
    wide, or a value is exactly zero). Where the polynomial's own end values do not bracket a root (a
    root within rounding of an end), the end with the smaller magnitude is returned. Vectorised.
    """
    n = c.shape[1] - 1
    dc = c[:, :-1] * np.arange(n, 0, -1)
    a = np.array(a, dtype=np.float64)
    b = np.array(b, dtype=np.float64)
    fa, fb = _horner(c, a), _horner(c, b)
    out = np.where(np.abs(fa) <= np.abs(fb), a, b)
    active = np.flatnonzero(np.sign(fa) * np.sign(fb) < 0)
    a, b, fa, fb, c, dc = a[active], b[active], fa[active], fb[active], c[active], dc[active]
    x = (a * fb - b * fa) / (fb - fa)
    x = np.where((x > a) & (x < b), x, a + 0.5 * (b - a))
    for _ in range(iterations):
        if not active.size:
            break
        fx, dfx = _horner(c, x), _horner(dc, x)
        left = np.sign(fx) == np.sign(fa)
        a, fa = np.where(left, x, a), np.where(left, fx, fa)
        b, fb = np.where(left, b, x), np.where(left, fb, fx)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - fx / dfx
        ok = np.isfinite(newton) & (newton >= a) & (newton <= b)
        xn = np.where(ok, newton, a + 0.5 * (b - a))
        done = (
            (fx == 0)
            | (ok & (np.abs(xn - x) <= 2 * np.spacing(np.abs(x) + np.spacing(1.0))))
            | (np.nextafter(a, b) >= b)
        )
        xn = np.where(fx == 0, x, xn)
        if done.any():
            out[active[done]] = np.clip(xn[done], a[done], b[done])
            keep = ~done
            active, a, b, fa, fb, c, dc, xn = (v[keep] for v in (active, a, b, fa, fb, c, dc, xn))
        x = xn
    if active.size:
        out[active] = a + 0.5 * (b - a)
    return out
