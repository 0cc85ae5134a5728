"""What each triangle of a tolerance mesh stands for, and how points are put onto it.

A *support* is a primitive's surface (a world-space :class:`polyprims.shapes.Poly`: the surface ``f = 0`` of its
object-space polynomial) or a plane of the box (``x_axis = value``, the cut caps). Supports ``0 .. S-1`` are the
sources, ``S ..`` the planes. A point on an edge between faces of two supports (a crease, a cap boundary) is put
onto both.

Projection, vectorised over points (all in the (3, N) layout NumPy broadcasts fastest):

- onto one surface: Newton steps along the exact gradient, ``p -= f grad f / |grad f|^2``; where that does not
  converge or drifts sideways (next to singular points, where the gradient vanishes) the nearest root of ``f``
  on a line through the point (across the surface, then along the gradient), by the certified univariate
  solver (:func:`polyprims.roots.real_roots` on :meth:`polyprims.polynomial.Polynomial.restrict`);
- onto a surface within a plane: the same Newton steps with the gradient's component across the plane removed;
- onto two surfaces: minimum-norm Gauss-Newton steps on ``(f1, f2) = 0``;
- onto one or two planes: the point itself (the midpoint of two points of a plane lies on it exactly).
"""

import numpy as np

from ... import roots as _roots
from .geometry import column_dot

_TOL = 1e-13
"""Newton has converged where ``|f| / |grad f|`` is below this fraction of the box size."""


class Surfaces:
    """The sources (world-space Polys) and box planes a tolerance mesh lies on.

    Parameters
    ----------
    sources : list of Poly
        The primitives (``transform`` maps object to world).
    planes : ndarray, shape (P, 2)
        ``(axis, value)`` per plane.
    size : float
        The box's longest side (scale of the convergence tests).
    """

    def __init__(self, sources, planes, size):
        self.sources = list(sources)
        self.planes = np.asarray(planes, dtype=np.float64).reshape(-1, 2)
        self.size = float(size)
        self._affine = [np.asarray(s.world_to_object, dtype=np.float64) for s in self.sources]
        self._second = [None] * len(self.sources)

    @property
    def n_sources(self):
        """Number of surface supports (the planes come after them)."""
        return len(self.sources)

    def is_plane(self, support):
        """Tell which support ids are planes (bool array like ``support``)."""
        return np.asarray(support) >= self.n_sources

    # ------------------------------------------------------------------ evaluation
    def object_coordinates(self, s, p):
        """Object-space coordinates (3, N) of world points ``p`` (3, N) for source ``s``."""
        a = self._affine[s]
        return a[:, :3] @ p + a[:, 3:]

    def value(self, s, p):
        """Value (N,) of source ``s`` at world points ``p`` (3, N)."""
        return self.sources[s].polynomial.at_coordinates(self.object_coordinates(s, p), [0])[0]

    def value_gradient(self, s, p):
        """Value (N,) and world gradient (3, N) of source ``s`` at world points ``p`` (3, N)."""
        out = self.sources[s].polynomial.at_coordinates(self.object_coordinates(s, p), [0, 1, 2, 3])
        return out[0], self._affine[s][:, :3].T @ out[1:]

    def gradient_hessian(self, s, p):
        """World gradient (3, N) and Hessian (3, 3, N) of source ``s`` at world points ``p`` (3, N)."""
        if self._second[s] is None:
            poly = self.sources[s].polynomial
            self._second[s] = [poly.derivative(axis) for axis in range(3)]
        coords = self.object_coordinates(s, p)
        a3 = self._affine[s][:, :3]
        rows = [d.at_coordinates(coords, [0, 1, 2, 3]) for d in self._second[s]]
        grad = a3.T @ np.stack([r[0] for r in rows])
        hess = np.stack([r[1:] for r in rows])  # (3, 3, N) object space
        hess = np.einsum("ia,ijn,jb->abn", a3, hess, a3)
        return grad, hess

    # ------------------------------------------------------------------ projection
    def project(self, s1, s2, p, direction, reach):
        """Points ``p`` (3, N) moved onto supports ``s1`` and ``s2`` (equal for a single support).

        Parameters
        ----------
        s1, s2 : int
            Support ids; the pair is one case (all points of a call share it).
        p : ndarray, shape (3, N)
            Starting points (edge midpoints).
        direction : ndarray, shape (3, N)
            A unit direction across the surface (the edge's mean face normal): on one surface a move must be
            mostly along it (sideways by at most half of ``reach``), and the fallback searches along it.
        reach : ndarray, shape (N,)
            How far a point may move; moves beyond it are failures.

        Returns
        -------
        q : ndarray, shape (3, N)
        ok : ndarray of bool, shape (N,)
            Whether ``q`` lies on the supports (to about 1e-13 of the box); where not, ``q`` is ``p``.
        """
        plane1, plane2 = s1 >= self.n_sources, s2 >= self.n_sources
        if plane1 and plane2:
            return p.copy(), np.ones(p.shape[1], bool)
        if plane1 or plane2:
            s, plane = (s2, s1) if plane1 else (s1, s2)
            axis = int(self.planes[plane - self.n_sources, 0])
            q, ok = self._newton(s, p, reach, axis=axis)
        elif s1 != s2:
            q, ok = self._two_surfaces(s1, s2, p, reach)
        else:
            q, ok = self._newton(s1, p, reach)
            ok &= _along(q - p, direction, reach)
            # Newton's method fails or drifts sideways next to singular points: the nearest root on the line
            # along the direction, then along the gradient, then along the direction twice as far
            for line, far in (("direction", 1.0), ("gradient", 1.0), ("direction", 2.0)):
                bad = np.flatnonzero(~ok)
                if not bad.size:
                    break
                d = direction[:, bad]
                if line == "gradient":
                    d = self.value_gradient(s1, p[:, bad])[1]
                q2, ok2 = self._line_root(s1, p[:, bad], d, far * reach[bad])
                q[:, bad[ok2]] = q2[:, ok2]
                ok[bad[ok2]] = True
        q[:, ~ok] = p[:, ~ok]
        return q, ok

    def _newton(self, s, p, reach, *, axis=None, iterations=8):
        q = p.copy()
        active = np.arange(p.shape[1])
        ok = np.zeros(p.shape[1], bool)
        tol2 = (_TOL * self.size) ** 2
        for _ in range(iterations + 1):
            f, g = self.value_gradient(s, q[:, active])
            if axis is not None:
                g[axis] = 0.0
            gg = column_dot(g, g)
            done = f * f <= tol2 * gg
            ok[active[done]] = True
            keep = ~done & (gg > 0)
            if not keep.any():
                break
            if not keep.all():
                active, f, g, gg = active[keep], f[keep], g[:, keep], gg[keep]
            q[:, active] -= (f / gg) * g
        d = q - p
        ok &= (column_dot(d, d) <= reach * reach) & np.isfinite(q).all(axis=0)
        q[:, ~ok] = p[:, ~ok]
        return q, ok

    def _line_root(self, s, p, direction, reach):
        """Nearest root of ``f`` along ``p + u d`` with ``|u| <= reach`` (certified univariate solver)."""
        src = self.sources[s]
        a = self._affine[s]
        d = direction / np.maximum(np.sqrt(column_dot(direction, direction)), 1e-300)
        origins = (a[:, :3] @ p + a[:, 3:]).T
        dirs = (a[:, :3] @ d).T
        coeffs = src.polynomial.restrict(origins, dirs)
        r, off = _roots.real_roots(coeffs, -reach, reach)
        q = p.copy()
        ok = off[1:] > off[:-1]
        if r.size:
            row = np.repeat(np.arange(len(reach)), np.diff(off))
            best = np.full(len(reach), np.inf)
            np.minimum.at(best, row, np.abs(r))
            pick = np.abs(r) == best[row]
            u = np.zeros(len(reach))
            u[row[pick]] = r[pick]
            q = p + u * d
        return q, ok

    def _two_surfaces(self, s1, s2, p, reach, *, iterations=8):
        q = p.copy()
        ok = np.zeros(p.shape[1], bool)
        active = np.arange(p.shape[1])
        tol2 = (_TOL * self.size) ** 2
        for _ in range(iterations + 1):
            f1, g1 = self.value_gradient(s1, q[:, active])
            f2, g2 = self.value_gradient(s2, q[:, active])
            a, b, c = column_dot(g1, g1), column_dot(g1, g2), column_dot(g2, g2)
            done = (f1 * f1 <= tol2 * a) & (f2 * f2 <= tol2 * c)
            ok[active[done]] = True
            det = a * c - b * b
            keep = ~done & (det > 1e-12 * a * c)
            active = active[keep]
            if not active.size:
                break
            f1, f2, g1, g2, a, b, c, det = (x[..., keep] for x in (f1, f2, g1, g2, a, b, c, det))
            q[:, active] -= ((c * f1 - b * f2) / det) * g1 + ((a * f2 - b * f1) / det) * g2
        d = q - p
        ok &= (column_dot(d, d) <= reach * reach) & np.isfinite(q).all(axis=0)
        q[:, ~ok] = p[:, ~ok]
        return q, ok


def _along(move, direction, reach):
    """Tell which moves (3, N) are at most ``reach`` long and sideways of ``direction`` by at most ``reach / 2``."""
    along = column_dot(move, direction)
    side2 = column_dot(move, move) - along * along
    return (side2 <= 0.25 * reach * reach) & (np.abs(along) <= reach)


def cap_planes(vertices, faces, support_of_face, n_sources, *, group=None):
    """Give every cap face (support -1) a plane support ``n_sources + i``; return (support, planes (P, 2)).

    A cap face's plane is the axis on which its corners spread least, at its first corner's coordinate.
    ``group`` (F,) int or bool, optional: caps of different groups get different supports on the same plane
    (the caps of clipping solids, dropped after refinement, beside the kept ones).
    """
    support = np.asarray(support_of_face, dtype=np.int64).copy()
    cap = np.flatnonzero(support < 0)
    if not cap.size:
        return support, np.zeros((0, 2))
    tri = vertices[faces[cap]]
    axis = np.argmin(tri.max(axis=1) - tri.min(axis=1), axis=1)
    value = tri[np.arange(len(cap)), 0, axis]
    rows = [axis.astype(np.float64), value]
    if group is not None:
        rows.append(np.asarray(group, dtype=np.float64)[cap])
    planes, inverse = np.unique(np.stack(rows, 1), axis=0, return_inverse=True)
    support[cap] = n_sources + inverse.ravel()
    return support, planes[:, :2]
