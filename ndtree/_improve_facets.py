"""The orientation of the simplices a collapse creates, decided facet by facet (d = 2, 3).

Collapsing ``v`` into ``u`` turns each remaining simplex of ``v``'s star into the same
row with ``u`` in ``v``'s column: its orientation is the side of the row's facet
opposite ``v`` (the other ``d`` vertices, a hyperplane) that ``u`` lies on.  The
facet's data -- its first vertex ``F0`` and the normal ``n`` (the cofactors of its
edge vectors), with the absolute products of those cofactors -- is computed once per
star row, so each (move, row) costs a dot product ``(u - F0) . n`` instead of a
determinant.  The float value decides where it exceeds
:data:`ndtree._tolerances.FACET_ERRBOUND` times
the permanent (the sum of the absolute values of the determinant's products, as in
Shewchuk's orientation filters), with guards against underflow and overflow; the
rest is decided exactly by :func:`ndtree.predicates.simplex_orientation` on the full
rows.  Coordinates are first scaled by a power of two near the box's size (exact;
skipped if it would round a coordinate), so the products stay in range.
"""
from __future__ import annotations

import math

import numpy as np

from ._tolerances import FACET_ERRBOUND, FILTER_HUGE, FILTER_TINY
from .predicates import simplex_orientation

__all__ = ["FacetPlanes", "scaled_points"]

def scaled_points(P, scale):
    """``P * 2**-e`` with ``2**e`` near ``scale`` (the box's size), or ``P`` itself when
    that would round some coordinate (a subnormal result): the facet filter's
    coordinates, exact multiples of the points'."""
    if not (np.isfinite(scale) and scale > 0):
        return P
    e = math.frexp(scale)[1]
    Q = np.ldexp(P, -e)
    return Q if np.array_equal(np.ldexp(Q, e), P) else P


class FacetPlanes:
    """The facets opposite ``v`` of a round's star rows, ready for :meth:`signs`.

    Parameters
    ----------
    P : (N, d) float64 ndarray, d in (2, 3)
    Q : (N, d) float64 ndarray
        :func:`scaled_points` of ``P`` (the filter's coordinates).
    SR : (R, d+1) intp ndarray
        The star rows.
    col : (R,) intp ndarray
        The column of ``v`` in each row.
    others : (R, d) intp ndarray
        Each row without ``v``, in row order: the facet ``F0, F1, ...``.
    """

    def __init__(self, P, Q, SR, col, others):
        d = P.shape[1]
        self.P, self.Q, self.SR, self.col = P, Q, SR, col
        self.F0 = np.take(Q, others[:, 0], axis=0)
        b = np.take(Q, others[:, 1], axis=0)
        b -= self.F0
        self.n = n = np.empty((len(col), d))
        self.pn = pn = np.empty((len(col), d))
        if d == 2:
            # orientation = (-1)^c det(F1 - F0, u - F0) = (-1)^c (u - F0) . (-b_y, b_x)
            np.negative(b[:, 1], out=n[:, 0])
            n[:, 1] = b[:, 0]
            np.abs(n, out=pn)
            self.flip = (col & 1) == 1
        else:
            # orientation = (-1)^(c+1) det(u - F0, F1 - F0, F2 - F0) = (-1)^(c+1) (u - F0) . (b x c)
            c = np.take(Q, others[:, 2], axis=0)
            c -= self.F0
            for k, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):
                p, q = b[:, i] * c[:, j], b[:, j] * c[:, i]
                np.subtract(p, q, out=n[:, k])
                np.add(np.abs(p), np.abs(q), out=pn[:, k])
            self.flip = (col & 1) == 0

    def signs(self, r, u):
        """Exact orientation signs ``(len(r),)`` of star rows ``r`` with ``u`` (vertex ids,
        one per row) in place of ``v``."""
        ad = np.take(self.Q, u, axis=0) - np.take(self.F0, r, axis=0)
        n, pn = np.take(self.n, r, axis=0), np.take(self.pn, r, axis=0)
        det = np.einsum("ij,ij->i", ad, n)
        perm = np.einsum("ij,ij->i", np.abs(ad), pn)
        with np.errstate(invalid="ignore"):
            sure = (np.abs(det) > FACET_ERRBOUND * perm) & (perm > FILTER_TINY) & (perm < FILTER_HUGE)
        sign = np.sign(det).astype(np.int64)
        sign[np.take(self.flip, r)] *= -1
        doubt = np.flatnonzero(~sure)
        if doubt.size:
            R = self.SR[r[doubt]]
            R[np.arange(len(doubt)), self.col[r[doubt]]] = u[doubt]
            sign[doubt] = simplex_orientation(np.take(self.P, R, axis=0))
        return sign
