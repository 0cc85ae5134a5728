"""Values of batches of univariate polynomials by Horner's rule: plain, and compensated (twice the precision).

Every polynomial evaluation of the solvers and the mesher goes through :func:`horner` (coefficients
highest degree first along the first axis, broadcast against the points) or, where the last bits of a
root matter, :func:`comp_horner`.

References
----------
N. J. Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM, 2002, ch. 5
(Horner's rule and its rounding error bound ``gamma_2n * sum |a_j| |x|^j``).
S. Graillat, Ph. Langlois, N. Louvet, "Compensated Horner scheme", 2005.
"""

import numpy as np

__all__ = ["horner", "comp_horner"]


def horner(c, x, *, derivative=False):
    """Values (and first derivatives) of polynomials at points, by Horner's rule.

    Parameters
    ----------
    c : ndarray, shape (n+1, ...)
        Coefficients, highest degree first along the first axis; each ``c[k]`` broadcasts against ``x``
        (for example (n+1, M) with ``x`` (M,): one polynomial a column). Contiguous ``c[k]`` keep the loop fast.
    x : array_like
        The points (real or complex).
    derivative : bool, keyword-only
        Also return ``p'(x)``, from the same pass.

    Returns
    -------
    p : ndarray
        ``p(x)``, of the broadcast shape of ``c[0]`` and ``x``.
    dp : ndarray
        ``p'(x)``, only with ``derivative=True``.

    Notes
    -----
    The rounding error of ``p(x)`` is at most ``gamma_2n * sum_j |a_j| |x|^j`` with
    ``gamma_k = k eps / (1 - k eps)`` (Higham, ch. 5): that sum is ``horner(abs(c), abs(x))``.

    Examples
    --------
    >>> horner(np.array([1.0, 0.0, -2.0]), np.array([0.0, 2.0]))  # x² - 2
    array([-2.,  2.])
    >>> horner(np.array([[1.0, 1.0], [0.0, -1.0]]), 3.0, derivative=True)  # x and x - 1
    (array([3., 2.]), array([1., 1.]))
    """
    x = np.asarray(x)
    p = np.empty(np.broadcast_shapes(np.shape(c[0]), x.shape), dtype=np.result_type(c[0], x))
    p[...] = c[0]
    dp = np.zeros_like(p) if derivative else None
    for k in range(1, len(c)):
        if derivative:
            dp *= x
            dp += p
        p *= x
        p += c[k]
    return (p, dp) if derivative else p


def _split(a):
    c = 134217729.0 * a  # 2**27 + 1 (Dekker)
    hi = c - (c - a)
    return hi, a - hi


def comp_horner(Q, x):
    """Compensated Horner (Graillat, Langlois, Louvet): p(x) as accurate as in twice float64 precision.

    ``Q`` is (d+1, R) coefficients, highest first, ``x`` is (R,); |coefficients|, |x| <= 1 keep
    Dekker's splitting free of overflow.  Returns ``p(x)`` and ``p'(x)`` (the latter plain Horner).
    """
    s = Q[0].copy()
    c = np.zeros_like(s)
    dp = np.zeros_like(s)
    xh, xl = _split(x)
    for j in range(1, Q.shape[0]):
        dp = dp * x + (s + c)
        p = s * x
        sh, sl = _split(s)
        pe = sl * xl - (((p - sh * xh) - sl * xh) - sh * xl)
        t = p + Q[j]
        z = t - p
        se = (p - (t - z)) + (Q[j] - z)
        c = c * x + (pe + se)
        s = t
    return s + c, dp
