"""What each triangle of an adaptive mesh stands for, and how points are put onto it.

A *support* is either a primitive's surface (a :class:`polyprims.shapes.Poly` in world coordinates, the
surface ``f = 0`` of its object-space polynomial) or a plane of the box (``x_axis = value``, the cut caps).
Supports ``0 .. S-1`` are the sources, ``S ..`` the planes. An edge between two faces of different supports
lies on both (a crease, or a cap boundary); its new vertices are projected onto the intersection.

Projection (vectorised over points):

- onto one surface: Newton steps along the exact gradient, ``p -= f grad f / |grad f|²``; where that does
  not converge (next to singular points, where the gradient vanishes) a bracketed root of the restriction of
  ``f`` to the line through the point along a given direction, by the certified univariate solver
  (:func:`polyprims.roots.real_roots` on :meth:`polyprims.polynomial.Polynomial.restrict`);
- onto a surface within a plane: the same Newton steps with the gradient's component across the plane removed;
- onto two surfaces: minimum-norm Gauss-Newton steps on ``(f1, f2) = 0``;
- onto two planes (a box edge) or one plane: the point itself (midpoints of points on a plane stay on it).
"""

import numpy as np

from ... import roots as _roots
from .geometry import dot

EPS = np.finfo(float).eps


def _along(move, direction, reach):
    """Tell which moves (3, N) are at most ``reach`` long and sideways of ``direction`` by at most ``reach / 2``."""
    along = dot(move.T, direction.T)
    side2 = dot(move.T, move.T) - along * along
    return (side2 <= 0.25 * reach * reach) & (np.abs(along) <= reach)


class Supports:
    """The sources (world-space Polys) and box planes an adaptive mesh lies on.

    Parameters
    ----------
    sources : list of Poly
        The primitives (``transform`` maps object to world).
    planes : ndarray, shape (P, 2)
        ``(axis, value)`` per plane.
    size : float
        The box's longest side (scale for convergence tests).
    """

    def __init__(self, sources, planes, size):
        self.sources = list(sources)
        self.planes = np.asarray(planes, dtype=np.float64).reshape(-1, 2)
        self.size = float(size)
        self.degree = [max(s.polynomial.degree, 1) for s in self.sources]

    @property
    def n_sources(self):
        """Number of surface supports (the planes come after them)."""
        return len(self.sources)

    def is_plane(self, support):
        """(N,) bool: which support ids are planes."""
        return np.asarray(support) >= self.n_sources

    # ------------------------------------------------------------------ evaluation
    def value_gradient(self, s, p):
        """Value (N,) and world gradient (3, N) of source ``s`` at world points ``p`` (3, N)."""
        src = self.sources[s]
        affine = src.world_to_object
        coords = affine[:, :3] @ p + affine[:, 3:]
        out = src.polynomial.at_coordinates(coords, [0, 1, 2, 3])
        return out[0], affine[:, :3].T @ out[1:]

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
            A unit direction across the surface (the edge's mean face normal): a move must be mostly along it
            (sideways by at most half of ``reach``), and the bracketed fallback searches along it.
        reach : ndarray, shape (N,)
            How far a point may move; moves beyond it are failures.

        Returns
        -------
        q : ndarray, shape (3, N)
        ok : ndarray of bool, shape (N,)
            Whether ``q`` lies on the supports (to about 1e-12 of the box); where not, ``q`` is ``p``.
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
            # Newton's method fails or drifts sideways next to singular points: bracketed roots on the line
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

    def _converged(self, f, gg):
        tol = 1e-13 * self.size
        return f * f <= tol * tol * gg

    def _newton(self, s, p, reach, *, axis=None, iterations=8):
        q = p.copy()
        active = np.arange(p.shape[1])
        ok = np.zeros(p.shape[1], bool)
        for _ in range(iterations + 1):
            f, g = self.value_gradient(s, q[:, active])
            if axis is not None:
                g[axis] = 0.0
            gg = dot(g.T, g.T)
            done = self._converged(f, gg)
            ok[active[done]] = True
            keep = ~done & (gg > 0)
            active, f, g, gg = active[keep], f[keep], g[:, keep], gg[keep]
            if not active.size:
                break
            q[:, active] -= (f / gg) * g
        d = (q - p).T
        ok &= (dot(d, d) <= reach * reach) & np.isfinite(q).all(axis=0)
        q[:, ~ok] = p[:, ~ok]
        return q, ok

    def _line_root(self, s, p, direction, reach):
        """Nearest root of ``f`` along ``p + u d`` with ``|u| <= reach`` (certified univariate solver)."""
        src = self.sources[s]
        affine = src.world_to_object
        d = direction / np.maximum(np.sqrt(dot(direction.T, direction.T)), 1e-300)
        origins = (affine[:, :3] @ p + affine[:, 3:]).T
        dirs = (affine[:, :3] @ d).T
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
        for _ in range(iterations + 1):
            f1, g1 = self.value_gradient(s1, q[:, active])
            f2, g2 = self.value_gradient(s2, q[:, active])
            a, b, c = (dot(u.T, v.T) for u, v in ((g1, g1), (g1, g2), (g2, g2)))
            done = self._converged(f1, a) & self._converged(f2, c)
            ok[active[done]] = True
            det = a * c - b * b
            keep = ~done & (det > 1e-12 * a * c)
            active = active[keep]
            if not active.size:
                break
            f1, f2, g1, g2, a, b, c, det = (
                f1[keep],
                f2[keep],
                g1[:, keep],
                g2[:, keep],
                a[keep],
                b[keep],
                c[keep],
                det[keep],
            )
            q[:, active] -= ((c * f1 - b * f2) / det) * g1 + ((a * f2 - b * f1) / det) * g2
        d = (q - p).T
        ok &= (dot(d, d) <= reach * reach) & np.isfinite(q).all(axis=0)
        q[:, ~ok] = p[:, ~ok]
        return q, ok
