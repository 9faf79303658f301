"""Exact orientation, in-circle and segment-meeting predicates on the rows of a fixed
point set, for the baselines (Delaunay, greedy, polygon MWT, ring heuristic).

A float filter with Shewchuk's a-priori error bounds decides most signs; where it
cannot, the sign is computed in exact integer arithmetic on an integer image of the
points (no tolerance ever decides topology).
"""
from __future__ import annotations

import numpy as np


# The float filters use the project's one set of error bounds (ndtree._tolerances:
# Shewchuk's ccwerrboundA / iccerrboundA and the underflow guard); coordinates are
# scaled by a power of two into [-1, 1] (exact), so tiny products only come from
# near-coincident points, which the guard sends to the exact path.
from ndtree._tolerances import (CCW_ERRBOUND_A as _CCW_BOUND, FILTER_TINY as _TINY,
                                INCIRCLE_ERRBOUND_A as _ICC_BOUND, UNIT_ROUNDOFF)


class ExactPredicates:
    """Exact geometric predicates on a fixed point set ``P (n, 2)``.

    ``X`` is ``P`` scaled by a power of two into [-1, 1) (exact, so every sign is
    that of ``P``).  The float filter decides most cases; the rest are evaluated
    in exact integer arithmetic: each coordinate is ``mantissa * 2**exponent``
    with a 53-bit integer mantissa, so ``mantissa << (exponent - min exponent)``
    is an exact integer image of the point set (a common power-of-two factor).

    Parameters
    ----------
    P : (n, 2) float64 ndarray
        The points; predicates take row indices into it.  Kept as ``P`` (not copied).

    Attributes
    ----------
    P, X : (n, 2) ndarray
        The points and their power-of-two scaled image (``X = P * 2**-exp``, or ``P``
        itself when scaling would lose subnormal bits).
    exp : int
        The scaling exponent: lengths measured on ``X`` are ``2**exp`` times smaller.

    References
    ----------
    J. R. Shewchuk, "Adaptive precision floating-point arithmetic and fast robust
    geometric predicates", Discrete Comput. Geom. 18 (1997): the error bounds
    ``ccwerrboundA`` and ``iccerrboundA`` of the float filter.
    """

    def __init__(self, P: np.ndarray):
        self.P = P
        big = float(np.abs(P).max()) if P.size else 0.0
        e = int(np.frexp(big)[1]) if big > 0 else 0
        X = np.ldexp(P, -e)
        if not np.array_equal(np.ldexp(X, e), P):     # subnormal coordinates lost bits
            X, e = P, 0
        self.X = X
        self.exp = e
        m, ex = np.frexp(P)
        self._mant = np.ldexp(m, 53).astype(np.int64)
        ex = ex.astype(np.int64) - 53
        nz = self._mant != 0
        emin = int(ex[nz].min()) if nz.any() else 0
        self._shift = np.where(nz, ex - emin, 0)
        self._xc = np.ascontiguousarray(X[:, 0])
        self._yc = np.ascontiguousarray(X[:, 1])
        self._xs = X[:, 0].tolist()
        self._ys = X[:, 1].tolist()
        self._int_cache: dict[int, tuple[int, int]] = {}

    # -- exact integer images
    def ints(self, idx) -> np.ndarray:
        """Exact integer coordinates of rows ``idx``, an object array ``(k, 2)``."""
        idx = np.asarray(idx, dtype=np.intp).ravel()
        m = self._mant[idx].ravel().tolist()
        s = self._shift[idx].ravel().tolist()
        out = np.empty(2 * len(idx), dtype=object)
        out[:] = [a << b for a, b in zip(m, s)]
        return out.reshape(-1, 2)

    def int_point(self, i: int) -> tuple[int, int]:
        """Exact integer coordinates of row ``i`` (cached, for the scalar predicates)."""
        v = self._int_cache.get(i)
        if v is None:
            m0, m1 = int(self._mant[i, 0]), int(self._mant[i, 1])
            s0, s1 = int(self._shift[i, 0]), int(self._shift[i, 1])
            v = (m0 << s0, m1 << s1)
            self._int_cache[i] = v
        return v

    # -- orientation
    def orient(self, i, j, k) -> np.ndarray:
        """Exact sign of ``orient2d(p_i, p_j, p_k)``: +1 counter-clockwise, -1 clockwise,
        0 collinear.  Index arrays broadcast; returns int8."""
        i, j, k = np.broadcast_arrays(np.asarray(i, dtype=np.intp), np.asarray(j, dtype=np.intp),
                                      np.asarray(k, dtype=np.intp))
        shape = i.shape
        i, j, k = i.ravel(), j.ravel(), k.ravel()
        xs, ys = self._xc, self._yc
        cx, cy = xs[k], ys[k]
        f1, f2 = xs[i] - cx, ys[j] - cy
        f3, f4 = ys[i] - cy, xs[j] - cx
        detl = f1 * f2
        detr = f3 * f4
        det = detl - detr
        detsum = np.abs(detl)
        detsum += np.abs(detr)
        sign = np.sign(det).astype(np.int8)
        doubt = ~(np.abs(det) > _CCW_BOUND * detsum) | (detsum < _TINY)
        idx = np.flatnonzero(doubt)
        if idx.size:
            # both products exactly zero (a zero factor): the sign 0 is exact
            zero = ((f1[idx] == 0) | (f2[idx] == 0)) & ((f3[idx] == 0) | (f4[idx] == 0))
            sign[idx[zero]] = 0
            idx = idx[~zero]
        if idx.size:
            A, B, C = self.ints(i[idx]), self.ints(j[idx]), self.ints(k[idx])
            d = (A[:, 0] - C[:, 0]) * (B[:, 1] - C[:, 1]) - (A[:, 1] - C[:, 1]) * (B[:, 0] - C[:, 0])
            sign[idx] = np.array([(v > 0) - (v < 0) for v in d], dtype=np.int8)
        return sign.reshape(shape)

    def orient1(self, i: int, j: int, k: int) -> int:
        """Scalar :meth:`orient` (for the Python-level mesh repairs)."""
        xs, ys = self._xs, self._ys
        f1, f2 = xs[i] - xs[k], ys[j] - ys[k]
        f3, f4 = ys[i] - ys[k], xs[j] - xs[k]
        detl, detr = f1 * f2, f3 * f4
        det = detl - detr
        ds = abs(detl) + abs(detr)
        if ds >= _TINY:
            if det > _CCW_BOUND * ds:
                return 1
            if -det > _CCW_BOUND * ds:
                return -1
        if (f1 == 0 or f2 == 0) and (f3 == 0 or f4 == 0):
            return 0
        (ax, ay), (bx, by), (cx, cy) = self.int_point(i), self.int_point(j), self.int_point(k)
        v = (ax - cx) * (by - cy) - (ay - cy) * (bx - cx)
        return (v > 0) - (v < 0)

    def incircle(self, a, b, c, d) -> np.ndarray:
        """Vectorised :meth:`incircle1` (float filter; doubtful rows decided exactly)."""
        a, b, c, d = (np.asarray(v, dtype=np.intp).ravel() for v in (a, b, c, d))
        X = self.X
        adx, ady = X[a, 0] - X[d, 0], X[a, 1] - X[d, 1]
        bdx, bdy = X[b, 0] - X[d, 0], X[b, 1] - X[d, 1]
        cdx, cdy = X[c, 0] - X[d, 0], X[c, 1] - X[d, 1]
        bc, cb = bdx * cdy, cdx * bdy
        ca, ac = cdx * ady, adx * cdy
        ab, ba = adx * bdy, bdx * ady
        al, bl, cl = adx * adx + ady * ady, bdx * bdx + bdy * bdy, cdx * cdx + cdy * cdy
        det = al * (bc - cb) + bl * (ca - ac) + cl * (ab - ba)
        perm = (np.abs(bc) + np.abs(cb)) * al + (np.abs(ca) + np.abs(ac)) * bl + (np.abs(ab) + np.abs(ba)) * cl
        sign = np.sign(det).astype(np.int8)
        doubt = ~(np.abs(det) > _ICC_BOUND * perm) | (perm < _TINY)
        for r in np.flatnonzero(doubt).tolist():
            sign[r] = self.incircle1(int(a[r]), int(b[r]), int(c[r]), int(d[r]))
        return sign

    def incircle1(self, a: int, b: int, c: int, d: int) -> int:
        """Exact sign of ``incircle(p_a, p_b, p_c, p_d)``: +1 when ``p_d`` lies strictly
        inside the circle through the counter-clockwise ``p_a, p_b, p_c``."""
        xs, ys = self._xs, self._ys
        adx, ady = xs[a] - xs[d], ys[a] - ys[d]
        bdx, bdy = xs[b] - xs[d], ys[b] - ys[d]
        cdx, cdy = xs[c] - xs[d], ys[c] - ys[d]
        bc, cb = bdx * cdy, cdx * bdy
        ca, ac = cdx * ady, adx * cdy
        ab, ba = adx * bdy, bdx * ady
        al, bl, cl = adx * adx + ady * ady, bdx * bdx + bdy * bdy, cdx * cdx + cdy * cdy
        det = al * (bc - cb) + bl * (ca - ac) + cl * (ab - ba)
        perm = (abs(bc) + abs(cb)) * al + (abs(ca) + abs(ac)) * bl + (abs(ab) + abs(ba)) * cl
        if perm >= _TINY:
            if det > _ICC_BOUND * perm:
                return 1
            if -det > _ICC_BOUND * perm:
                return -1
        (ax, ay), (bx, by), (cx, cy), (dx, dy) = (self.int_point(a), self.int_point(b),
                                                  self.int_point(c), self.int_point(d))
        adx, ady, bdx, bdy, cdx, cdy = ax - dx, ay - dy, bx - dx, by - dy, cx - dx, cy - dy
        v = ((adx * adx + ady * ady) * (bdx * cdy - cdx * bdy)
             + (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy)
             + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady))
        return (v > 0) - (v < 0)


def strictly_between(P, s, t, r):
    """For ``r`` collinear with ``s, t``: is ``r`` strictly inside segment ``st``?  Exact
    (coordinate comparisons along an axis on which ``s`` and ``t`` differ).

    Parameters
    ----------
    P : (n, 2) ndarray
        The points.
    s, t, r : int ndarray
        Row indices (same shape); ``P[s] != P[t]`` and ``r`` collinear with them.

    Returns
    -------
    bool ndarray
        Whether ``P[r]`` lies strictly between ``P[s]`` and ``P[t]``.
    """
    xs, xt, xr = P[s, 0], P[t, 0], P[r, 0]
    ys, yt, yr = P[s, 1], P[t, 1], P[r, 1]
    bx = (np.minimum(xs, xt) < xr) & (xr < np.maximum(xs, xt))
    by = (np.minimum(ys, yt) < yr) & (yr < np.maximum(ys, yt))
    return np.where(xs != xt, bx, by)


def segments_meet(G: ExactPredicates, p, q, a, b) -> np.ndarray:
    """Do segments ``p q`` and ``a b`` (index arrays) meet in a point other than a shared
    endpoint?  True for proper crossings, for an endpoint of one lying in the relative
    interior of the other (an edge passing through a point, collinear overlaps) and for
    identical segments.  Exact.

    Parameters
    ----------
    G : ExactPredicates
        The point set.
    p, q, a, b : int array_like
        Row indices of the endpoints; broadcast against each other.

    Returns
    -------
    bool ndarray
        Of the broadcast shape: whether ``p q`` and ``a b`` meet.
    """
    p, q, a, b = np.broadcast_arrays(*(np.asarray(v, dtype=np.intp) for v in (p, q, a, b)))
    shape = p.shape
    p, q, a, b = p.ravel(), q.ravel(), a.ravel(), b.ravel()
    if p.size == 0:
        return np.zeros(shape, dtype=bool)
    o1 = G.orient(p, q, a)
    o2 = G.orient(p, q, b)
    o3 = G.orient(a, b, p)
    o4 = G.orient(a, b, q)
    out = ((o1 * o2) < 0) & ((o3 * o4) < 0)
    P = G.P
    for s, t, r, o in ((p, q, a, o1), (p, q, b, o2), (a, b, p, o3), (a, b, q, o4)):
        cand = (o == 0) & (r != s) & (r != t)
        if cand.any():
            idx = np.flatnonzero(cand)
            out[idx] |= strictly_between(P, s[idx], t[idx], r[idx])
    out |= ((p == a) & (q == b)) | ((p == b) & (q == a))
    return out.reshape(shape)
