"""Baselines the quadtree triangulations are measured against (DESIGN.md, "Peers"):

* :func:`delaunay` -- the Delaunay triangulation (scipy's Qhull), with the points
  Qhull drops in near-degenerate input put back exactly;
* :func:`greedy` -- the greedy triangulation: shortest non-crossing edges first;
* :func:`mwt_polygon` -- the exact minimum weight triangulation of a simple polygon
  by the O(n^3) dynamic program of Gilbert (1979) and Klincsek (1980);
* :func:`ring` -- the ring heuristic for convex polygons.

All return a :class:`~planar.result.PlanarTriangulation` whose ``domain`` is the
region it covers (the convex hull, or the polygon), so :func:`ndtree.check` can
judge it.  Nothing here uses a tolerance to decide topology: orientations,
in-circle tests and segment crossings are decided exactly (a floating-point
filter with Shewchuk's error bounds, and exact integer arithmetic where the
filter cannot decide; see :class:`_Geom`).

Conventions: inputs are checked by :func:`ndtree._input.as_points` and never
modified; ``points[:n]`` of every result are the input rows, bitwise.
"""
from __future__ import annotations

import functools
import math
import random
import time

import numpy as np

from ndtree._input import as_points, format_rows
from ndtree._keys import unique

from .domain import ConvexPolygon, PolygonDomain, convex_hull_ccw
from .result import PlanarTriangulation

__all__ = ["delaunay", "greedy", "mwt_polygon", "ring", "SimplePolygon"]

# ----------------------------------------------------------------------------- exact predicates

#: Shewchuk's unit roundoff (half an ulp of 1) and his a-priori error bounds of the
#: float evaluation of orient2d and incircle ("Adaptive Precision Floating-Point
#: Arithmetic and Fast Robust Geometric Predicates", 1997, ccwerrboundA, iccerrboundA).
#: A float result larger than the bound has the right sign; otherwise we decide exactly.
_EPS = 2.0 ** -53
_CCW_BOUND = (3.0 + 16.0 * _EPS) * _EPS
_ICC_BOUND = (10.0 + 96.0 * _EPS) * _EPS
#: The bounds assume no underflow.  Coordinates are scaled by a power of two into
#: [-1, 1] (exact), so products this small can only come from near-coincident points;
#: below it a product may have lost bits to underflow and we decide exactly.
_TINY = 2.0 ** -900


class _Geom:
    """Exact geometric predicates on a fixed point set ``P (n, 2)``.

    ``X`` is ``P`` scaled by a power of two into [-1, 1) (exact, so every sign is
    that of ``P``).  The float filter decides most cases; the rest are evaluated
    in exact integer arithmetic: each coordinate is ``mantissa * 2**exponent``
    with a 53-bit integer mantissa, so ``mantissa << (exponent - min exponent)``
    is an exact integer image of the point set (a common power-of-two factor).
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


def _strictly_between(P, s, t, r):
    """For ``r`` collinear with ``s, t``: is ``r`` strictly inside segment ``st``?  Exact
    (coordinate comparisons along an axis on which ``s`` and ``t`` differ)."""
    xs, xt, xr = P[s, 0], P[t, 0], P[r, 0]
    ys, yt, yr = P[s, 1], P[t, 1], P[r, 1]
    bx = (np.minimum(xs, xt) < xr) & (xr < np.maximum(xs, xt))
    by = (np.minimum(ys, yt) < yr) & (yr < np.maximum(ys, yt))
    return np.where(xs != xt, bx, by)


def _conflict(G: _Geom, p, q, a, b) -> np.ndarray:
    """Do segments ``p q`` and ``a b`` (index arrays) meet in a point other than a shared
    endpoint?  True for proper crossings, for an endpoint of one lying in the relative
    interior of the other (an edge passing through a point, collinear overlaps) and for
    identical segments.  Exact."""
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
            out[idx] |= _strictly_between(P, s[idx], t[idx], r[idx])
    out |= ((p == a) & (q == b)) | ((p == b) & (q == a))
    return out.reshape(shape)


class _SegGrid:
    """A uniform grid of ``G x G`` square cells over the points, for finding pairs of
    segments that may meet.  A segment is cut into pieces of at most half a cell; each
    piece's bounding box, widened by a margin far above rounding, meets at most 2 x 2
    cells.  Two segments that meet at ``x`` both list the cell holding ``x``, so the
    pairs found are a superset of the meeting pairs (exact tests decide the rest)."""

    _MARGIN = 1e-7   # in cell units; interpolation errors are ~1e-16 * G

    def __init__(self, X: np.ndarray, cells: int):
        self.X = X
        self.lo = X.min(axis=0)
        ext = float(np.ptp(X, axis=0).max())
        self.G = max(1, int(math.ceil(math.sqrt(max(cells, 1)))))
        self.inv = self.G / ext if ext > 0 else 1.0

    def cells(self, i, j):
        """``(segment, cell)`` pairs, unique, for the segments ``X[i] X[j]``."""
        i = np.asarray(i, dtype=np.intp)
        j = np.asarray(j, dtype=np.intp)
        if i.size == 0:
            return np.empty(0, np.int64), np.empty(0, np.int64)
        A = (self.X[i] - self.lo) * self.inv
        D = (self.X[j] - self.lo) * self.inv - A
        m = np.maximum(1, np.ceil(2.0 * np.hypot(D[:, 0], D[:, 1]))).astype(np.int64)
        seg = np.repeat(np.arange(i.size, dtype=np.int64), m)
        first = np.cumsum(m) - m
        k = np.arange(seg.size, dtype=np.int64) - np.repeat(first, m)
        mm = m[seg].astype(np.float64)
        Q0 = A[seg] + (k / mm)[:, None] * D[seg]
        Q1 = A[seg] + ((k + 1) / mm)[:, None] * D[seg]
        G = self.G
        lo = np.clip(np.floor(np.minimum(Q0, Q1) - self._MARGIN), 0, G - 1).astype(np.int64)
        hi = np.clip(np.floor(np.maximum(Q0, Q1) + self._MARGIN), 0, G - 1).astype(np.int64)
        keys = []
        for dx in (0, 1):
            for dy in (0, 1):
                cx, cy = lo[:, 0] + dx, lo[:, 1] + dy
                ok = (cx <= hi[:, 0]) & (cy <= hi[:, 1])
                keys.append((seg[ok] * G + cx[ok]) * G + cy[ok])
        key = unique(np.concatenate(keys))
        return key // (G * G), key % (G * G)


    def _piece_cells(self, A, D, m, k):
        """``(row, cell)`` for piece ``k`` (of ``m``) of the segments ``A + t D`` (cell units)."""
        mm = m.astype(np.float64)
        Q0 = A + (k / mm)[:, None] * D
        Q1 = A + ((k + 1) / mm)[:, None] * D
        G = self.G
        lo = np.clip(np.floor(np.minimum(Q0, Q1) - self._MARGIN), 0, G - 1).astype(np.int64)
        hi = np.clip(np.floor(np.maximum(Q0, Q1) + self._MARGIN), 0, G - 1).astype(np.int64)
        rows, cells = [], []
        for dx in (0, 1):
            for dy in (0, 1):
                cx, cy = lo[:, 0] + dx, lo[:, 1] + dy
                ok = np.flatnonzero((cx <= hi[:, 0]) & (cy <= hi[:, 1]))
                rows.append(ok)
                cells.append(cx[ok] * G + cy[ok])
        return np.concatenate(rows), np.concatenate(cells)

    def survivors(self, G: _Geom, p, q, ka, kb):
        """Indices of the segments ``p q`` that meet none of the segments ``ka kb``
        (exact).  Pieces are examined in rounds -- first piece, last piece, second,
        second to last, ... -- and a segment leaves as soon as it meets one."""
        alive = np.ones(len(p), dtype=bool)
        se, ce = self.cells(ka, kb)
        if se.size == 0 or len(p) == 0:
            return np.flatnonzero(alive)
        o = np.argsort(ce, kind="stable")
        ce, se = ce[o], se[o]
        A = (self.X[p] - self.lo) * self.inv
        D = (self.X[q] - self.lo) * self.inv - A
        m = np.maximum(1, np.ceil(2.0 * np.hypot(D[:, 0], D[:, 1]))).astype(np.int64)
        for r in range(int(m.max())):
            cur = np.flatnonzero(alive & (m > r))
            if not cur.size:
                break
            mc = m[cur]
            k = np.where(r % 2 == 0, r // 2, mc - 1 - r // 2)
            rows, cells = self._piece_cells(A[cur], D[cur], mc, k)
            lo = np.searchsorted(ce, cells, side="left")
            cnt = np.searchsorted(ce, cells, side="right") - lo
            rr = cur[np.repeat(rows, cnt)]
            off = np.arange(rr.size, dtype=np.int64) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            ee = se[np.repeat(lo, cnt) + off]
            if rr.size:
                key = unique(rr.astype(np.int64) * len(ka) + ee)
                rr, ee = key // len(ka), key % len(ka)
                hit = _conflict(G, p[rr], q[rr], ka[ee], kb[ee])
                alive[rr[hit]] = False
        return np.flatnonzero(alive)


def _pairs(segA, cellA, segB, cellB, nB):
    """Unique ``(a, b)`` with a common cell, from two ``(segment, cell)`` lists."""
    if segA.size == 0 or segB.size == 0:
        return np.empty(0, np.int64), np.empty(0, np.int64)
    ob = np.argsort(cellB, kind="stable")
    cb, sb = cellB[ob], segB[ob]
    lo = np.searchsorted(cb, cellA, side="left")
    cnt = np.searchsorted(cb, cellA, side="right") - lo
    a = np.repeat(segA, cnt)
    off = np.arange(a.size, dtype=np.int64) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    b = sb[np.repeat(lo, cnt) + off]
    key = unique(a * nB + b)
    return key // nB, key % nB


# ----------------------------------------------------------------------------- shared helpers

def _require_finite_diameter(P: np.ndarray, what: str) -> None:
    """Refuse points whose diameter overflows float64 (e.g. coordinates of opposite
    signs near 1.8e308): their triangulation's edge lengths and total length have no
    float64 value, so no result could state them; halving first keeps the test itself
    finite."""
    lo, hi = P.min(axis=0), P.max(axis=0)
    with np.errstate(over="ignore"):
        half = np.hypot(*(hi * 0.5 - lo * 0.5))
    if not half <= np.finfo(np.float64).max / 2:
        i = [int(np.argmin(P[:, 0])), int(np.argmax(P[:, 0])), int(np.argmin(P[:, 1])), int(np.argmax(P[:, 1]))]
        raise ValueError(f"{what}: the points' diameter (2 * {float(half):.3g}) overflows float64, "
                         f"so edge lengths have no float64 value; extreme rows {format_rows(np.unique(i))}; "
                         "scale the points down by a power of two (exact)")


def _hull_or_raise(P: np.ndarray, what: str) -> np.ndarray:
    hull = convex_hull_ccw(P)
    if len(hull) < 3:
        raise ValueError(f"{what}: all {len(P)} points are collinear (the point set has no area), "
                         f"so there is no triangulation; first points: rows {format_rows(np.arange(len(P)))}")
    return hull


def _neighbours(T: np.ndarray, n: int) -> np.ndarray:
    """``N (m, 3)``: triangle across the edge opposite vertex ``k`` of each CCW triangle,
    -1 on the boundary.  Raises RuntimeError if a directed edge occurs twice."""
    m = len(T)
    u = np.concatenate([T[:, 1], T[:, 2], T[:, 0]]).astype(np.int64)
    v = np.concatenate([T[:, 2], T[:, 0], T[:, 1]]).astype(np.int64)
    key = u * n + v
    order = np.argsort(key)
    ks = key[order]
    if ks.size > 1 and np.any(ks[1:] == ks[:-1]):
        raise RuntimeError("inconsistent triangulation: a directed edge is used twice")
    twin = v * n + u
    pos = np.minimum(np.searchsorted(ks, twin), max(ks.size - 1, 0))
    hit = ks[pos] == twin
    nb = np.where(hit, order[pos] % m, -1)
    return nb.reshape(3, m).T.astype(np.intp)


def _stats(variant, n, t0, **more):
    out = {"variant": variant, "n": int(n), "steiner": 0, "time": time.perf_counter() - t0}
    out.update(more)
    return out


# ----------------------------------------------------------------------------- Delaunay

class _Mesh:
    """A mutable CCW triangle mesh (Python lists: ``T[t]`` vertices, ``N[t][k]`` the
    triangle across the edge opposite ``T[t][k]``, -1 on the hull), for the exact
    repairs of a Qhull result: flattening zero-area triangles, inserting dropped
    points, and Lawson's edge flips to keep the Delaunay property around them."""

    def __init__(self, G: _Geom, T: np.ndarray):
        self.G = G
        self.T = T.tolist()
        self.N = _neighbours(T, len(G.P)).tolist()
        self.alive = [True] * len(self.T)
        self.flips = 0
        rng = random.Random(0)
        self._rot = [rng.randrange(3) for _ in range(4093)]   # a fixed random sequence
        self._ri = 0

    def _repoint(self, t, old, new):
        if t >= 0:
            nb = self.N[t]
            nb[nb.index(old)] = new

    def _opposite(self, u, a, b):
        """Index in ``T[u]`` of its vertex other than ``a`` and ``b``."""
        tu = self.T[u]
        for j in range(3):
            if tu[j] != a and tu[j] != b:
                return j
        raise RuntimeError("corrupt mesh")

    def _flip(self, t, k):
        """Flip the edge opposite ``T[t][k]`` (call it p); returns the new triangles
        ``(t, u)``, both with p at index 0, or None if the quad is not strictly convex."""
        T, N, G = self.T, self.N, self.G
        u = N[t][k]
        p, a, b = T[t][k], T[t][(k + 1) % 3], T[t][(k + 2) % 3]
        j = self._opposite(u, a, b)
        d = T[u][j]
        if G.orient1(p, a, d) <= 0 or G.orient1(p, d, b) <= 0:
            return None
        n_bp, n_pa = N[t][(k + 1) % 3], N[t][(k + 2) % 3]
        # T[u] = [d, b, a] rotated by j: across (a, d) is opposite b, across (d, b) opposite a
        n_ad, n_db = N[u][(j + 1) % 3], N[u][(j + 2) % 3]
        T[t], N[t] = [p, a, d], [n_ad, u, n_pa]
        T[u], N[u] = [p, d, b], [n_db, n_bp, t]
        self._repoint(n_ad, u, t)
        self._repoint(n_bp, t, u)
        self.flips += 1
        return t, u

    def legalize(self, stack, general=False):
        """Lawson's flips: ``stack`` of ``(t, k)``; flip the edge opposite ``T[t][k]`` while
        the far vertex lies strictly inside the circumcircle (exact in-circle test).

        After inserting a point ``p`` only the edges opposite ``p`` need re-checking
        (the incremental algorithm); with ``general`` all four outer edges of each
        flipped quadrilateral are re-checked (Lawson's algorithm from any
        triangulation, which terminates: every flip lowers the lifted surface)."""
        T, N, G = self.T, self.N, self.G
        while stack:
            t, k = stack.pop()
            u = N[t][k]
            if u < 0:
                continue
            p, a, b = T[t][k], T[t][(k + 1) % 3], T[t][(k + 2) % 3]
            d = T[u][self._opposite(u, a, b)]
            if G.incircle1(p, a, b, d) > 0:
                r = self._flip(t, k)
                if r is not None:
                    # new t = [p, a, d], u = [p, d, b]: outer edges (a, d), (d, b) opposite p,
                    # and (p, a), (b, p) opposite d
                    stack.append((r[0], 0))
                    stack.append((r[1], 0))
                    if general:
                        stack.append((r[0], 2))
                        stack.append((r[1], 1))

    def arrays(self):
        live = [t for t, a in enumerate(self.alive) if a]
        return (np.array([self.T[t] for t in live], dtype=np.intp).reshape(-1, 3),
                np.array([self.N[t] for t in live], dtype=np.intp).reshape(-1, 3),
                np.array(live, dtype=np.intp))

    def remove_degenerate(self, t):
        """Remove the zero-area triangle ``t`` (collinear ``a, m, b`` with ``m`` between):
        flip its long edge ``ab`` (the neighbour ``(b, a, d)`` becomes ``(m, a, d)`` and
        ``(m, d, b)``), or drop it when ``ab`` is on the hull (``m`` joins the hull)."""
        T, N, G = self.T, self.N, self.G
        tri = T[t]
        P = G.P
        k = None
        for c in range(3):
            m_, a, b = tri[c], tri[(c + 1) % 3], tri[(c + 2) % 3]
            if _strictly_between(P, np.array([a]), np.array([b]), np.array([m_]))[0]:
                k = c
                break
        if k is None:
            raise RuntimeError(f"zero-area triangle {tri} without a middle vertex")
        u = N[t][k]
        if u < 0:
            for c in range(3):
                self._repoint(N[t][c], t, -1)
            self.alive[t] = False
            return []
        if G.orient1(*T[u]) <= 0:
            raise RuntimeError(f"two adjacent zero-area triangles {tri} and {T[u]}")
        p, a, b = T[t][k], T[t][(k + 1) % 3], T[t][(k + 2) % 3]
        j = self._opposite(u, a, b)
        d = T[u][j]
        n_bp, n_pa = N[t][(k + 1) % 3], N[t][(k + 2) % 3]
        n_ad, n_db = N[u][(j + 1) % 3], N[u][(j + 2) % 3]
        T[t], N[t] = [p, a, d], [n_ad, u, n_pa]
        T[u], N[u] = [p, d, b], [n_db, n_bp, t]
        self._repoint(n_ad, u, t)
        self._repoint(n_bp, t, u)
        self.flips += 1
        return [(t, 0), (u, 0)]

    def locate(self, p, t):
        """A live triangle whose closed region holds point ``p``, by a stochastic visibility
        walk from ``t`` (terminates with probability 1 in any triangulation); falls back
        to an exhaustive exact search if the walk takes too long or leaves the hull.
        Returns -1 when ``p`` lies outside the triangulated region."""
        T, N, G = self.T, self.N, self.G
        if t < 0 or t >= len(T) or not self.alive[t]:
            t = self.alive.index(True)
        for _ in range(4 * len(T) + 64):
            tri = T[t]
            self._ri = (self._ri + 1) % len(self._rot)
            r = self._rot[self._ri]
            nxt = t
            for s in range(3):
                k = (r + s) % 3
                if G.orient1(tri[(k + 1) % 3], tri[(k + 2) % 3], p) < 0:
                    nxt = N[t][k]
                    break
            if nxt == t:
                return t
            if nxt < 0:
                break
            t = nxt
        live = np.flatnonzero(self.alive)
        A = np.array([T[i] for i in live], dtype=np.intp)
        inside = np.all(np.stack([G.orient(A[:, (k + 1) % 3], A[:, (k + 2) % 3], p) >= 0
                                  for k in range(3)]), axis=0)
        hit = np.flatnonzero(inside)
        return int(live[hit[0]]) if hit.size else -1

    def insert(self, p, hint):
        """Insert point ``p`` (not yet a vertex) exactly, then legalize around it."""
        T, N, G = self.T, self.N, self.G
        t = self.locate(p, hint)
        if t < 0:
            return self._insert_outside(p)
        tri = T[t]
        zero = [k for k in range(3) if G.orient1(tri[(k + 1) % 3], tri[(k + 2) % 3], p) == 0]
        if len(zero) > 1:
            raise RuntimeError(f"point {p} coincides with a vertex of triangle {tri}")
        if not zero:
            a, b, c = tri
            na, nb, nc = N[t]
            t1, t2 = len(T), len(T) + 1
            T[t], N[t] = [p, b, c], [na, t1, t2]
            T.append([a, p, c])
            N.append([t, nb, t2])
            T.append([a, b, p])
            N.append([t, t1, nc])
            self.alive += [True, True]
            self._repoint(nb, t, t1)
            self._repoint(nc, t, t2)
            stack = [(t, 0), (t1, 1), (t2, 2)]
        else:
            k = zero[0]
            a, b, c = tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]
            u = N[t][k]
            n_ab, n_ca = N[t][(k + 2) % 3], N[t][(k + 1) % 3]
            t2 = len(T)
            T.append(None)
            N.append(None)
            self.alive.append(True)
            if u >= 0:
                j = self._opposite(u, b, c)
                d = T[u][j]
                n_bd, n_dc = N[u][(j + 1) % 3], N[u][(j + 2) % 3]
                u2 = len(T)
                T.append(None)
                N.append(None)
                self.alive.append(True)
            else:
                u2 = -1
            # t = [a, b, p], t2 = [a, p, c]; u = [d, c, p], u2 = [d, p, b]
            T[t], N[t] = [a, b, p], [u2, t2, n_ab]
            T[t2], N[t2] = [a, p, c], [u, n_ca, t]
            self._repoint(n_ca, t, t2)
            stack = [(t, 2), (t2, 1)]
            if u >= 0:
                T[u], N[u] = [d, c, p], [t2, u2, n_dc]
                T[u2], N[u2] = [d, p, b], [t, n_bd, u]
                self._repoint(n_bd, u, u2)
                stack += [(u, 2), (u2, 1)]
        self.legalize(stack)
        return t

    def _insert_outside(self, p):
        """Insert ``p`` outside the triangulated (convex) region: a triangle on every hull
        edge ``a b`` that ``p`` sees strictly (``orient(a, b, p) < 0``); these edges form
        one chain ``v_0 -> ... -> v_m`` of the counter-clockwise hull."""
        T, N, G = self.T, self.N, self.G
        seen = {}
        for t, (tri, nb, live) in enumerate(zip(T, N, self.alive)):
            if not live:
                continue
            for k in range(3):
                if nb[k] < 0:
                    a, b = tri[(k + 1) % 3], tri[(k + 2) % 3]
                    if G.orient1(a, b, p) < 0:
                        seen[a] = (b, t, k)
        if not seen:
            raise RuntimeError(f"point {p} is outside the triangulation but sees no hull edge")
        ends = set(b for b, _, _ in seen.values())
        starts = [a for a in seen if a not in ends]
        if len(starts) != 1:
            raise RuntimeError(f"the hull edges seen from point {p} do not form one chain")
        a = starts[0]
        new = []
        while a in seen:
            b, t, k = seen[a]
            new.append((a, b, t, k))
            a = b
        first = len(T)
        m = len(new)
        for i, (a, b, t, k) in enumerate(new):
            T.append([b, a, p])
            N.append([first + i - 1 if i > 0 else -1, first + i + 1 if i + 1 < m else -1, t])
            N[t][k] = first + i
            self.alive.append(True)
        self.legalize([(first + i, 2) for i in range(m)])
        return first

    def triangles(self) -> np.ndarray:
        return np.array([tri for tri, a in zip(self.T, self.alive) if a], dtype=np.intp).reshape(-1, 3)


def _illegal_edges(G: _Geom, T: np.ndarray, N: np.ndarray):
    """Interior edges that are not locally Delaunay (exact): ``(t, k)`` with the far
    vertex of the triangle across the edge opposite ``T[t, k]`` strictly inside the
    circumcircle of ``T[t]``; each edge once."""
    t, k = np.nonzero(N > np.arange(len(T))[:, None])
    if not t.size:
        return t, k
    u = N[t, k]
    p, a, b = T[t, k], T[t, (k + 1) % 3], T[t, (k + 2) % 3]
    Tu = T[u]
    far = Tu[np.arange(len(u)), np.argmax((Tu != a[:, None]) & (Tu != b[:, None]), axis=1)]
    bad = G.incircle(p, a, b, far) > 0
    return t[bad], k[bad]


def _qhull(G: _Geom, sub: np.ndarray):
    """Qhull's Delaunay triangles of the points ``sub`` (indices into ``G.P``), checked in
    exact arithmetic.  The coordinates are translated to their bounding-box centre and
    scaled by a power of two (Qhull's precision is relative to the coordinates'
    magnitude; the translation may round, so the result is re-checked on the exact
    points).  Returns ``(T, sign)`` or None if some triangle is inverted in exact
    arithmetic (a fold)."""
    X = G.X[sub]
    c = 0.5 * (X.min(axis=0) + X.max(axis=0))
    Q = X - c
    big = float(np.abs(Q).max())
    if big > 0:
        Q = np.ldexp(Q, -int(np.frexp(big)[1]))
    try:
        from scipy.spatial import Delaunay as _QhullDelaunay   # here: `import planar` stays light
        d = _QhullDelaunay(Q)
    except Exception:          # scipy raises QhullError for a (numerically) flat subset
        return None
    T = sub[np.asarray(d.simplices, dtype=np.intp)]
    s = G.orient(T[:, 0], T[:, 1], T[:, 2])
    if np.any(s < 0):
        return None
    return T, s


def _hull_fan(G: _Geom, hull: np.ndarray):
    """The fan of the strictly convex hull polygon ``hull`` (CCW) from its first vertex,
    as ``(T, sign)`` like :func:`_qhull`: every fan triangle has positive exact
    orientation, since no three consecutive vertices of a strictly convex polygon are
    collinear.  The points not on it are then inserted exactly and Lawson's flips make
    it Delaunay (:func:`delaunay`), whatever Qhull would have done with them."""
    h = np.asarray(hull, dtype=np.intp)
    T = np.stack([np.full(len(h) - 2, h[0]), h[1:-1], h[2:]], axis=1)
    s = G.orient(T[:, 0], T[:, 1], T[:, 2])
    if np.any(s <= 0):
        raise RuntimeError("delaunay: the exact convex hull is not strictly convex")
    return T, s


#: Relative separations (to the extent) below which points are set aside before Qhull
#: when Qhull's own result folds; Qhull works to about 1e-15 of the coordinates in
#: lifted (squared) terms, so points 1e-7 apart are safely distinct to it.  Tried in order.
_THIN = (1e-7, 1e-5)


def _thinned(X: np.ndarray, rel: float) -> np.ndarray:
    """Indices of ``X`` without the larger index of every pair closer than ``rel`` times
    the extent (each group of close points keeps its smallest index)."""
    from scipy.spatial import cKDTree
    ext = float(np.ptp(X, axis=0).max())
    pairs = cKDTree(X).query_pairs(rel * ext, output_type="ndarray")
    keep = np.ones(len(X), dtype=bool)
    keep[pairs[:, 1]] = False
    return np.flatnonzero(keep)


def _z_order(X: np.ndarray) -> np.ndarray:
    """A permutation of the rows of ``X`` along a Morton (Z) curve (16 bits per axis)."""
    if len(X) == 0:
        return np.empty(0, dtype=np.intp)
    lo = X.min(axis=0)
    ext = float(np.ptp(X, axis=0).max()) or 1.0
    q = np.minimum(((X - lo) / ext * 65535).astype(np.int64), 65535)
    key = np.zeros(len(X), dtype=np.int64)
    for bit in range(16):
        key |= ((q[:, 0] >> bit) & 1) << (2 * bit + 1)
        key |= ((q[:, 1] >> bit) & 1) << (2 * bit)
    return np.argsort(key, kind="stable")


def delaunay(points) -> PlanarTriangulation:
    """Delaunay triangulation of ``points`` by Qhull (:class:`scipy.spatial.Delaunay`).

    Qhull decides in floating point, with its own tolerances.  The result is re-checked
    in exact arithmetic and repaired exactly where needed, never by moving a point
    (Qhull's ``QJ`` joggle would):

    * triangles are oriented counter-clockwise by the exact orientation sign; if one is
      inverted relative to the others (a fold: Qhull misjudged near-coincident points,
      e.g. pairs 1e-12 apart), Qhull is rerun without the points closer than
      ``1e-7`` (then ``1e-5``) of the extent to a lower-numbered point, and those
      points are inserted exactly as below; if it still folds (or the thinned set is
      flat), Qhull is not used at all: the fan of the exact hull is the start and every
      other point is inserted exactly;
    * zero-area triangles are removed by flipping their long edge;
    * points Qhull drops as "coplanar" (near-coincident points, tight clusters far
      smaller than the extent) or that were set aside are inserted one by one, in
      Morton order: into the triangle or edge that holds them, or, outside the
      current hull, joined to the hull edges they see; each insertion is followed by
      Lawson's flips with the exact in-circle test (the incremental algorithm).  This
      runs in Python, a few hundred microseconds per point;
    * finally every interior edge is tested with the exact in-circle predicate (a
      vectorised float filter, exact arithmetic where it cannot decide) and Lawson's
      flips are applied where Qhull's float decisions were wrong (rounded cocircular
      points, near-coincident points).  The result is exactly Delaunay: no point lies
      strictly inside the circumcircle of a triangle adjacent to it.

    Grid points need none of this; rounded cocircular points need only flips (Qhull
    itself is slow on many cocircular points: about 20 s for 10^4).  ``stats``
    records what was repaired.

    Parameters
    ----------
    points : (n, 2) array_like, n >= 3
        Distinct, finite, not all collinear.  Not modified.

    Returns
    -------
    PlanarTriangulation
        ``points`` the input (bitwise), ``triangles (m, 3)`` CCW with
        ``m = 2n - 2 - h`` (``h`` points on the hull boundary), ``domain`` the
        :class:`~planar.domain.ConvexPolygon` of the exact convex hull, ``stats``
        with ``variant="delaunay"``, ``n``, ``steiner=0``, ``time`` (seconds),
        ``qhull_dropped`` (points inserted exactly), ``degenerate_removed``, ``flips``
        and ``thinned`` (the separation used to set points aside, 0 if none, 1 when
        only the hull's vertices were kept).

    Raises
    ------
    ValueError
        Bad input (shape, non-finite, duplicates; see ``ndtree._input.as_points``) or
        collinear points.

    Examples
    --------
    >>> import numpy as np
    >>> from planar.baselines import delaunay
    >>> tri = delaunay([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]])
    >>> tri.triangles.shape, tri.n_steiner
    ((4, 3), 0)
    >>> from planar import check
    >>> check(tri)
    []
    >>> delaunay([[0, 0], [1, 1], [2, 2]])
    Traceback (most recent call last):
    ...
    ValueError: delaunay: all 3 points are collinear (the point set has no area), so there is no triangulation; first points: rows 0, 1, 2
    """
    t0 = time.perf_counter()
    P = as_points(points, min_points=3, dim=2)
    n = len(P)
    _require_finite_diameter(P, "delaunay")
    hull = _hull_or_raise(P, "delaunay")
    G = _Geom(P)
    res = _qhull(G, np.arange(n))
    thinned = 0.0
    for rel in _THIN:
        if res is not None:
            break
        thinned = rel
        res = _qhull(G, _thinned(G.X, rel))
    if res is None:
        # the exact incremental algorithm from the hull alone (Qhull folds on every
        # thinned subset, e.g. when thinning leaves fewer than three points)
        thinned = 1.0
        res = _hull_fan(G, hull)
    T, s = res
    used = np.zeros(n, dtype=bool)
    used[T.ravel()] = True
    missing = np.flatnonzero(~used)
    degenerate = np.flatnonzero(s == 0)
    flips = 0
    Nb = _neighbours(T, n) if not degenerate.size else None
    illegal = _illegal_edges(G, T, Nb) if Nb is not None else None
    if missing.size or degenerate.size or illegal[0].size:
        mesh = _Mesh(G, T)
        for t in degenerate.tolist():
            if mesh.alive[t] and G.orient1(*mesh.T[t]) == 0:
                mesh.legalize(mesh.remove_degenerate(t), general=True)
        # spatial order keeps consecutive walks short
        last = -1
        for p in missing[_z_order(G.X[missing])].tolist():
            last = mesh.insert(p, last)
        # Lawson's flips wherever Qhull's (float) triangles are not Delaunay in exact terms
        Tm, Nm, live = mesh.arrays()
        tt, kk = _illegal_edges(G, Tm, Nm)
        mesh.legalize(list(zip(live[tt].tolist(), kk.tolist())), general=True)
        T = mesh.triangles()
        flips = mesh.flips
        if np.any(G.orient(T[:, 0], T[:, 1], T[:, 2]) <= 0):
            raise RuntimeError("delaunay: exact repair left a non-positive triangle")
    domain = ConvexPolygon(P[hull])
    stats = _stats("delaunay", n, t0, qhull_dropped=int(missing.size),
                   degenerate_removed=int(degenerate.size), flips=int(flips), thinned=thinned)
    return PlanarTriangulation(P, T, n, variant="delaunay", stats=stats, domain=domain)


# ----------------------------------------------------------------------------- greedy

def _boundary_chain(G: _Geom, hull: np.ndarray) -> np.ndarray:
    """All points on the hull boundary (hull vertices and points inside hull edges),
    counter-clockwise from ``hull[0]``.

    Each point is tested exactly against the hull edges whose angular sector, seen
    from an interior point ``c``, its float direction from ``c`` may fall in: the
    sectors within the direction's error bound, and their two neighbours.  A point
    inside edge ``e`` has its true angle strictly between those of ``e``'s ends; ulp-close
    hull vertices give sectors narrower than any float angle resolves, so the window
    can span several of them.  On edge ``a b`` means orientation 0 and strictly between
    ``a`` and ``b``."""
    P, X = G.P, G.X
    n, h = len(P), len(hull)
    c = X[hull].mean(axis=0)
    ang_h = np.arctan2(X[hull, 1] - c[1], X[hull, 0] - c[0])
    start = int(np.argmin(ang_h))
    seq = np.roll(np.arange(h), -start)            # hull positions by increasing angle
    mono = np.maximum.accumulate(ang_h[seq])       # rounding can swap ulp-close angles
    is_v = np.zeros(n, dtype=bool)
    is_v[hull] = True
    rows = np.flatnonzero(~is_v)
    D = X[rows] - c
    ang = np.arctan2(D[:, 1], D[:, 0])
    # direction error: the rounding of X - c (an ulp of |X| and |c| <= 1) over the
    # distance, plus arctan2's own, and the same again for the hull's angles
    with np.errstate(divide="ignore"):
        tol = 8 * _EPS / np.hypot(D[:, 0], D[:, 1]) + 8 * _EPS
    dh = np.hypot(X[hull, 0] - c[0], X[hull, 1] - c[1])
    tol += 8 * _EPS / float(dh.min()) + 8 * _EPS
    ext = np.concatenate([mono - 2 * np.pi, mono, mono + 2 * np.pi])
    k_lo = np.searchsorted(ext, ang - tol, side="right") - 2
    k_hi = np.searchsorted(ext, ang + tol, side="right")
    width = np.minimum(k_hi - k_lo + 1, h)
    width[~np.isfinite(tol)] = h
    rep = np.repeat(np.arange(rows.size), width)
    off = np.arange(rep.size) - np.repeat(np.cumsum(width) - width, width)
    e = seq[(k_lo[rep] + off) % h]                 # edge hull[e] -> hull[e + 1]
    r = rows[rep]
    a, b = hull[e], hull[(e + 1) % h]
    on = G.orient(a, b, r) == 0
    on[on] = _strictly_between(P, a[on], b[on], r[on])
    edge = np.full(n, -1, dtype=np.intp)
    edge[r[on]] = e[on]
    parts = []
    for e in range(h):
        a, b = hull[e], hull[(e + 1) % h]
        pts = np.flatnonzero(edge == e)
        axis = 0 if P[a, 0] != P[b, 0] else 1
        sgn = 1.0 if P[b, axis] > P[a, axis] else -1.0
        pts = pts[np.argsort(sgn * P[pts, axis], kind="stable")]
        parts.append(np.concatenate([[a], pts]))
    return np.concatenate(parts).astype(np.intp)


def _triangles_of_triangulation(G: _Geom, ea, eb, n_expected):
    """The triangular faces of a triangulation given as its edges ``(ea, eb)``.

    At each vertex the edges are sorted counter-clockwise (exactly: by half-plane, a
    float angle, then a check of consecutive pairs with the exact orientation and an
    exact re-sort where it fails); two consecutive edges ``v a``, ``v b`` spanning less
    than a half-turn bound a face, the triangle ``v a b``, kept once (at its smallest
    vertex)."""
    P = G.P
    n = len(P)
    src = np.concatenate([ea, eb]).astype(np.intp)
    dst = np.concatenate([eb, ea]).astype(np.intp)
    dx = P[dst, 0] - P[src, 0]
    dy = P[dst, 1] - P[src, 1]
    upper = (P[dst, 1] > P[src, 1]) | ((P[dst, 1] == P[src, 1]) & (P[dst, 0] > P[src, 0]))
    half = np.where(upper, 0, 1)
    ang = np.arctan2(dy, dx)
    order = np.lexsort((ang, half, src))
    src, dst, half = src[order], dst[order], half[order]
    same = (src[1:] == src[:-1]) & (half[1:] == half[:-1])
    bad = np.flatnonzero(same & (G.orient(src[1:], dst[:-1], dst[1:]) <= 0))
    if bad.size:
        indptr = np.searchsorted(src, np.arange(n + 1))
        for v in unique(src[bad]).tolist():
            s0, s1 = indptr[v], indptr[v + 1]
            nbrs = dst[s0:s1].tolist()
            hv = half[s0:s1].tolist()

            def cmp(x, y, v=v):
                hx, hy = x[1], y[1]
                if hx != hy:
                    return hx - hy
                return -G.orient1(v, x[0], y[0])
            items = sorted(zip(nbrs, hv), key=functools.cmp_to_key(cmp))
            dst[s0:s1] = [it[0] for it in items]
            half[s0:s1] = [it[1] for it in items]
    indptr = np.searchsorted(src, np.arange(n + 1))
    deg = np.diff(indptr)
    nxt = np.arange(src.size) + 1
    last = indptr[1:] - 1
    nxt[last[deg > 0]] = indptr[:-1][deg > 0]
    a, b = dst, dst[nxt]
    face = G.orient(src, a, b) > 0
    keep = face & (src < a) & (src < b)
    T = np.stack([src[keep], a[keep], b[keep]], axis=1)
    if len(T) != n_expected:
        raise RuntimeError(f"the edges bound {len(T)} triangles, expected {n_expected}")
    return T


#: At most this many candidates that pass steps 1-2 are resolved among themselves per
#: batch (step 3 compares all their pairs); the rest of the batch is scanned again.
_MAX_SURVIVORS = 1024


def greedy(points, *, return_edges: bool = False):
    """The greedy triangulation: edges by increasing length, each kept unless it meets
    an edge already kept.

    Two segments *meet* when they share a point other than a common endpoint: a
    proper crossing, an endpoint of one inside the other (an edge through an input
    point) or a collinear overlap -- all decided exactly.  An edge through an input
    point ``r`` is never kept: its parts ``p r``, ``r q`` come first, and either one is
    kept (and overlaps it) or is blocked by a kept edge that blocks it too.

    Order: by ``dx*dx + dy*dy`` in float64 (on the coordinates scaled by a power of
    two, which leaves the order of the unscaled values unchanged unless they overflow
    or underflow), ties by ``(i, j)`` with ``i < j``.

    Algorithm.  All ``n (n - 1) / 2`` candidates are sorted once (O(n^2 log n) time,
    O(n^2) memory: fine to n ~ 10^4).  The hull boundary segments are kept first
    (nothing ever meets them, so this changes nothing) and the scan stops once the
    ``3n - 3 - h`` edges of a triangulation are kept.  Candidates are processed in
    batches, vectorised:

    1. *wedge filter*: at an endpoint ``p`` the candidate's direction falls between two
       consecutive kept edges ``p a``, ``p b`` (float angles locate the wedge, exact
       orientations confirm it); if ``a b`` is kept and ``q`` lies strictly beyond it,
       ``p q`` crosses ``a b`` -- rejected.  This removes nearly all candidates;
    2. the rest are tested against the kept edges met in a uniform grid (``_SegGrid``);
    3. the survivors (at most ``_MAX_SURVIVORS``; the batch is cut after them) are
       resolved in order among themselves: a survivor is kept unless it meets an
       earlier survivor kept in this batch.

    Vertices around which every wedge is an empty kept triangle ("closed") can get no
    further edge; their candidates are dropped from the list now and then.  Measured
    on 2 shared cores: n = 2000 in 1.3-1.9 s (uniform, clustered, grid, cocircular
    points); inputs with a large share of points on the hull boundary are slower
    (half of 2000 points on the sides of a square: about 12 s).

    Parameters
    ----------
    points : (n, 2) array_like, n >= 3
        Distinct, finite, not all collinear.  Not modified.
    return_edges : bool, optional
        Also return the kept edges ``(3n - 3 - h, 2)``, ``i < j``, in the order kept
        (hull boundary segments first).

    Returns
    -------
    PlanarTriangulation (and edges if ``return_edges``)
        The faces of the kept edges, CCW; ``domain`` the convex hull; ``stats`` with
        ``variant="greedy"``, ``n``, ``steiner=0``, ``time``, ``edges``,
        ``candidates_scanned``, ``batches``, ``full_tests`` (candidates that reached
        step 2).

    Examples
    --------
    >>> import numpy as np
    >>> from planar.baselines import greedy
    >>> sq = np.array([[0, 0], [2, 0], [2, 1], [0, 1], [0.9, 0.5]])
    >>> tri, edges = greedy(sq, return_edges=True)
    >>> len(tri.triangles), len(edges)
    (4, 8)
    >>> from planar import check
    >>> check(tri)
    []
    """
    t0 = time.perf_counter()
    P = as_points(points, min_points=3, dim=2)
    _require_finite_diameter(P, "greedy")
    n = len(P)
    hull = _hull_or_raise(P, "greedy")
    G = _Geom(P)
    X = G.X
    chain = _boundary_chain(G, hull)
    hb = len(chain)
    total = 3 * n - 3 - hb
    bd_a = chain
    bd_b = np.roll(chain, -1)

    # all candidates, sorted by float squared length, ties by (i, j)
    I, J = np.triu_indices(n, 1)
    I = I.astype(np.int32)
    J = J.astype(np.int32)
    d = X[J] - X[I]
    key = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
    del d
    order = np.argsort(key, kind="stable")
    del key
    I, J = I[order], J[order]
    del order
    bkey = np.minimum(bd_a, bd_b).astype(np.int64) * n + np.maximum(bd_a, bd_b)
    bkey = np.sort(bkey)
    ck = I.astype(np.int64) * n + J
    isb = bkey[np.minimum(np.searchsorted(bkey, ck), bkey.size - 1)] == ck
    del ck
    I, J = I[~isb], J[~isb]
    del isb

    kept_a = [np.minimum(bd_a, bd_b).astype(np.intp)]
    kept_b = [np.maximum(bd_a, bd_b).astype(np.intp)]
    n_kept = hb
    on_bd = np.zeros(n, dtype=bool)
    on_bd[chain] = True
    bd_next = np.full(n, -1, dtype=np.intp)
    bd_prev = np.full(n, -1, dtype=np.intp)
    bd_next[chain] = np.roll(chain, -1)
    bd_prev[chain] = np.roll(chain, 1)
    closed = np.zeros(n, dtype=bool)
    grid = _SegGrid(X, n)
    pgrid = _PointGrid(X, grid)
    pos, batch, batches, full_tests, scanned, pruned = 0, 2048, 0, 0, 0, 0
    closed_at_prune = 0
    while n_kept < total and pos < len(I):
        p = I[pos:pos + batch].astype(np.intp)
        q = J[pos:pos + batch].astype(np.intp)
        pos += len(p)
        scanned += len(p)
        batches += 1
        ka = np.concatenate(kept_a)
        kb = np.concatenate(kept_b)
        kept_a, kept_b = [ka], [kb]
        rot = _Rotation(G, ka, kb)
        alive = rot.wedge_alive(p, q) & rot.wedge_alive(q, p)
        idx = np.flatnonzero(alive)
        full_tests += idx.size
        if idx.size:
            # step 2: against kept edges sharing a grid cell, piece by piece from both
            # ends (most candidates meet a kept edge near an end and leave early)
            idx = idx[grid.survivors(G, p[idx], q[idx], ka, kb)]
        if idx.size > _MAX_SURVIVORS:
            # resolve only the first survivors; the rest of the batch is scanned again,
            # against the edges kept by then (so the order of decisions is unchanged)
            unscanned = len(p) - idx[_MAX_SURVIVORS]
            pos -= unscanned
            scanned -= unscanned
            idx = idx[:_MAX_SURVIVORS]
        if idx.size:
            # step 3: in order, among the survivors (all pairs with overlapping boxes)
            sp, sq_ = p[idx], q[idx]
            lo = np.minimum(X[sp], X[sq_])
            hi = np.maximum(X[sp], X[sq_])
            box = ((lo[:, None, 0] <= hi[None, :, 0]) & (lo[None, :, 0] <= hi[:, None, 0])
                   & (lo[:, None, 1] <= hi[None, :, 1]) & (lo[None, :, 1] <= hi[:, None, 1]))
            u, v = np.nonzero(np.triu(box, 1))
            if u.size:
                meet = _conflict(G, sp[u], sq_[u], sp[v], sq_[v])
                u, v = u[meet], v[meet]
            o = np.argsort(v, kind="stable")
            u, v = u[o], v[o]
            ptr = np.searchsorted(v, np.arange(idx.size + 1)).tolist()
            ul = u.tolist()
            keep = [False] * idx.size
            room = total - n_kept
            for s in range(idx.size):
                if room == 0:
                    break
                if not any(keep[w] for w in ul[ptr[s]:ptr[s + 1]]):
                    keep[s] = True
                    room -= 1
            keep = np.array(keep, dtype=bool)
            kept_a.append(sp[keep])
            kept_b.append(sq_[keep])
            n_kept += int(keep.sum())
            frac = idx.size / max(len(p), 1)
        else:
            frac = 0.0
        # closed vertices can get no further edge: drop their candidates now and then
        if n_kept < total:
            rot = _Rotation(G, np.concatenate(kept_a), np.concatenate(kept_b))
            closed |= rot.closed_vertices(closed, on_bd, bd_prev, bd_next, pgrid)
            nc = int(closed.sum())
            if nc - closed_at_prune >= max(1, n // 50):
                m = ~(closed[I[pos:]] | closed[J[pos:]])
                pruned += int((~m).sum())
                I, J = I[pos:][m], J[pos:][m]
                pos = 0
                closed_at_prune = nc
        # grow the batch while few candidates survive the filters (cheap batches)
        if frac < 0.02:
            batch = min(batch * 2, 1 << 18)
        elif frac > 0.2:
            batch = max(batch // 2, 1024)
    ka = np.concatenate(kept_a)
    kb = np.concatenate(kept_b)
    if n_kept != total:
        raise RuntimeError(f"greedy: kept {n_kept} edges, a triangulation has {total}")
    T = _triangles_of_triangulation(G, ka, kb, 2 * n - 2 - hb)
    stats = _stats("greedy", n, t0, edges=int(n_kept), candidates_scanned=int(scanned),
                   candidates_pruned=int(pruned), batches=batches, full_tests=int(full_tests))
    tri = PlanarTriangulation(P, T, n, variant="greedy", stats=stats, domain=ConvexPolygon(P[hull]))
    if return_edges:
        return tri, np.stack([ka, kb], axis=1).astype(np.intp)
    return tri


class _PointGrid:
    """The points bucketed in the cells of a :class:`_SegGrid` (CSR by cell)."""

    def __init__(self, X, grid: _SegGrid):
        self.grid = grid
        G = grid.G
        c = np.clip(np.floor((X - grid.lo) * grid.inv), 0, G - 1).astype(np.int64)
        cid = c[:, 0] * G + c[:, 1]
        self.order = np.argsort(cid, kind="stable")
        self.start = np.searchsorted(cid[self.order], np.arange(G * G + 1))
        self.known_empty = np.empty(0, dtype=np.int64)   # keys of triangles found empty

    def nonempty_triangles(self, G: _Geom, v, a, b, max_cells=64):
        """True where the closed triangle ``v a b`` holds an input point other than its
        corners (exact), or covers more than ``max_cells`` cells (not examined)."""
        grid = self.grid
        X = G.X
        tri = np.stack([X[v], X[a], X[b]], axis=1)
        lo = np.clip(np.floor((tri.min(axis=1) - grid.lo) * grid.inv), 0, grid.G - 1).astype(np.int64)
        hi = np.clip(np.floor((tri.max(axis=1) - grid.lo) * grid.inv), 0, grid.G - 1).astype(np.int64)
        ncx = hi[:, 0] - lo[:, 0] + 1
        ncy = hi[:, 1] - lo[:, 1] + 1
        ncell = ncx * ncy
        out = ncell > max_cells
        sel = np.flatnonzero(~out)
        if not sel.size:
            return out
        nc = ncell[sel]
        r = np.repeat(sel, nc)
        loc = np.arange(r.size) - np.repeat(np.cumsum(nc) - nc, nc)
        cid = (lo[r, 0] + loc // ncy[r]) * grid.G + (lo[r, 1] + loc % ncy[r])
        cnt = self.start[cid + 1] - self.start[cid]
        rr = np.repeat(r, cnt)
        off = np.arange(rr.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        x = self.order[np.repeat(self.start[cid], cnt) + off]
        other = (x != v[rr]) & (x != a[rr]) & (x != b[rr])
        rr, x = rr[other], x[other]
        if rr.size:
            inside = ((G.orient(v[rr], a[rr], x) >= 0) & (G.orient(a[rr], b[rr], x) >= 0)
                      & (G.orient(b[rr], v[rr], x) >= 0))
            out[rr[inside]] = True
        return out


class _Rotation:
    """The kept edges around each vertex in counter-clockwise order.  The order comes
    from float angles; every conclusion drawn from it is confirmed exactly."""

    def __init__(self, G: _Geom, ka, kb):
        self.G = G
        n = self.n = len(G.P)
        X = G.X
        src = np.concatenate([ka, kb])
        dst = np.concatenate([kb, ka])
        ang = np.arctan2(X[dst, 1] - X[src, 1], X[dst, 0] - X[src, 0]) + np.pi    # [0, 2 pi]
        order = np.lexsort((ang, src))
        self.src, self.dst = src[order], dst[order]
        self.comb = self.src * 8.0 + ang[order]
        self.indptr = np.searchsorted(self.src, np.arange(n + 1))
        self.ekey = np.sort(np.minimum(ka, kb).astype(np.int64) * n + np.maximum(ka, kb))

    def has_edge(self, a, b):
        if self.ekey.size == 0:
            return np.zeros(len(a), dtype=bool)
        qk = np.minimum(a, b).astype(np.int64) * self.n + np.maximum(a, b)
        pos = np.minimum(np.searchsorted(self.ekey, qk), self.ekey.size - 1)
        return self.ekey[pos] == qk

    def wedge_alive(self, p, q):
        """False where candidate ``p q`` provably meets a kept edge, seen from ``p``:
        ``q`` lies on the ray of a kept edge ``p a`` (an overlap), or the direction of
        ``q`` is strictly inside the wedge of consecutive kept edges ``p a``, ``p b`` (less
        than a half-turn), ``a b`` is kept and ``q`` lies strictly beyond it (a crossing)."""
        G = self.G
        alive = np.ones(len(p), dtype=bool)
        if len(p) == 0:
            return alive
        X = G.X
        ip = self.indptr
        sel = np.flatnonzero(ip[p + 1] > ip[p])
        if not sel.size:
            return alive
        ps, qs = p[sel], q[sel]
        th = np.arctan2(X[qs, 1] - X[ps, 1], X[qs, 0] - X[ps, 0]) + np.pi
        s0, s1 = ip[ps], ip[ps + 1]
        k = np.clip(np.searchsorted(self.comb, ps * 8.0 + th, side="right"), s0, s1)
        a = self.dst[np.where(k - 1 < s0, s1 - 1, k - 1)]
        b = self.dst[np.where(k >= s1, s0, k)]
        dead = np.zeros(sel.size, dtype=bool)
        for c in (a, b):                        # overlap with a kept edge on the same ray
            col = np.flatnonzero(G.orient(ps, c, qs) == 0)
            if col.size:
                dead[col[~_strictly_between(G.P, c[col], qs[col], ps[col])]] = True
        c = np.flatnonzero(~dead & (a != b))
        c = c[G.orient(ps[c], a[c], b[c]) > 0]
        c = c[(G.orient(ps[c], a[c], qs[c]) > 0) & (G.orient(ps[c], qs[c], b[c]) > 0)]
        c = c[self.has_edge(a[c], b[c])]
        c = c[G.orient(a[c], b[c], qs[c]) < 0]
        dead[c] = True
        alive[sel[dead]] = False
        return alive

    def closed_vertices(self, closed, on_bd, bd_prev, bd_next, pgrid: _PointGrid):
        """Vertices (not yet in ``closed``) around which every wedge of consecutive kept
        edges is an empty triangle ``v a b`` with ``a b`` kept -- except, at a hull boundary
        point, the outside wedge from its boundary predecessor to its successor.  No
        candidate at such a vertex can be kept: its direction is along a kept edge (an
        overlap) or inside a closed wedge, and ``q`` is then beyond ``a b`` (a crossing).
        The float order of the edges is confirmed by ``orient(v, a, b) > 0`` for each
        wedge: angles off by ulps cannot add up to a second turn."""
        G = self.G
        n = self.n
        ip = self.indptr
        deg = np.diff(ip)
        ent = np.flatnonzero(~closed[self.src])
        out = np.zeros(n, dtype=bool)
        if not ent.size:
            return out
        v = self.src[ent]
        nxt = ent + 1
        wrap = nxt == ip[v + 1]
        nxt[wrap] = ip[v[wrap]]
        a, b = self.dst[ent], self.dst[nxt]
        outside = on_bd[v] & (a == bd_prev[v]) & (b == bd_next[v])
        good = ~outside & (deg[v] >= 2) & (a != b)
        g = np.flatnonzero(good)
        g = g[G.orient(v[g], a[g], b[g]) > 0]
        g = g[self.has_edge(a[g], b[g])]
        ok = outside.copy()
        ok[g] = True
        # a vertex is a candidate when all its entries are ok so far ...
        bad_v = np.zeros(n, dtype=bool)
        bad_v[v[~ok]] = True
        # ... and closed when its wedge triangles are also empty (checked only for the
        # candidates; triangles found empty are remembered: kept edges stay kept)
        g = g[~bad_v[v[g]]]
        if g.size:
            tri = np.sort(np.stack([v[g], a[g], b[g]], axis=1), axis=1).astype(np.int64)
            key = (tri[:, 0] * n + tri[:, 1]) * n + tri[:, 2]
            known = pgrid.known_empty
            if known.size:
                pos = np.minimum(np.searchsorted(known, key), known.size - 1)
                fresh = known[pos] != key
            else:
                fresh = np.ones(g.size, dtype=bool)
            f = np.flatnonzero(fresh)
            full = pgrid.nonempty_triangles(G, v[g[f]], a[g[f]], b[g[f]])
            bad_v[v[g[f[full]]]] = True
            pgrid.known_empty = unique(np.concatenate([known, key[f[~full]]]))
        out[unique(v)] = True
        out &= ~bad_v
        return out


# ----------------------------------------------------------------------------- polygons

class SimplePolygon(PolygonDomain):
    """The closed region of a simple polygon, as a :class:`ndtree.check.Domain`.

    ``contains`` and ``classify_boundary_facets`` compare every query with every edge
    (vectorised, in chunks: O(queries x edges), fine for the polygon sizes the O(n^3)
    dynamic program handles).  As in :class:`~planar.domain.ConvexPolygon`, "on the
    boundary" is judged within :data:`~planar.domain.BOUNDARY_RTOL`.

    Parameters
    ----------
    vertices : (h, 2) array_like
        A simple polygon, counter-clockwise.

    Examples
    --------
    >>> from planar.baselines import SimplePolygon
    >>> L = SimplePolygon([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]])
    >>> L.contains([[0.5, 0.5], [1.5, 1.5], [1, 1.5]]).tolist()
    [True, False, True]
    >>> round(L.volume, 6)          # area 3 in units of scale**2 = 4
    0.75
    """

    _CHUNK = 1 << 20

    def __init__(self, vertices, scale=None):
        X = self._setup(vertices, scale, "a polygon")
        Xn = np.roll(X, -1, axis=0)
        self._A, self._B = X, Xn
        T = Xn - X
        self._L = np.hypot(T[:, 0], T[:, 1])

    def _dist(self, X):
        """Signed distance to each edge's line (positive inside, ``(k, h)``) and the
        distance to each closed edge segment."""
        A, B, L = self._A, self._B, self._L
        T = B - A
        rx = X[:, None, 0] - A[None, :, 0]
        ry = X[:, None, 1] - A[None, :, 1]
        signed = (T[None, :, 0] * ry - T[None, :, 1] * rx) / L
        t = np.clip((rx * T[None, :, 0] + ry * T[None, :, 1]) / (L * L), 0.0, 1.0)
        seg = np.hypot(rx - t * T[None, :, 0], ry - t * T[None, :, 1])
        return signed, seg

    def contains(self, points):
        X = self._norm(points).reshape(-1, 2)
        out = np.zeros(len(X), dtype=bool)
        step = max(1, self._CHUNK // len(self._A))
        A, B = self._A, self._B
        for s in range(0, len(X), step):
            Y = X[s:s + step]
            _, seg = self._dist(Y)
            on = (seg <= self.tol).any(axis=1)
            # even-odd rule, ray to +x
            ya, yb = A[None, :, 1], B[None, :, 1]
            cross = (ya > Y[:, None, 1]) != (yb > Y[:, None, 1])
            with np.errstate(divide="ignore", invalid="ignore"):
                xint = A[None, :, 0] + (Y[:, None, 1] - ya) * (B[None, :, 0] - A[None, :, 0]) / (yb - ya)
            inside = (cross & (xint > Y[:, None, 0])).sum(axis=1) % 2 == 1
            out[s:s + step] = on | inside
        return out

    def classify_boundary_facets(self, facets, apex):
        F = self._norm(facets)
        Ap = self._norm(apex).reshape(-1, 2)
        on = np.zeros(len(F), dtype=bool)
        out = np.zeros(len(F), dtype=bool)
        step = max(1, self._CHUNK // len(self._A))
        for s in range(0, len(F), step):
            sl = slice(s, s + step)
            s0, d0 = self._dist(F[sl, 0])
            s1, d1 = self._dist(F[sl, 1])
            hit = (d0 <= self.tol) & (d1 <= self.tol) & (np.abs(s0) <= self.tol) & (np.abs(s1) <= self.tol)
            sa, _ = self._dist(Ap[sl])
            on[sl] = hit.any(axis=1)
            out[sl] = (hit & (sa > 0)).any(axis=1)
        return on, out

    def __repr__(self):
        return f"SimplePolygon({len(self.vertices)} vertices)"


class _Polygon:
    """A checked simple polygon: vertices made counter-clockwise, with exact turn signs,
    convexity and the validity of every diagonal."""

    def __init__(self, vertices, what):
        V = as_points(vertices, min_points=3, dim=2, name="vertices")
        _require_finite_diameter(V, what)
        n = len(V)
        G = _Geom(V)
        i0 = int(np.lexsort((V[:, 1], V[:, 0]))[0])
        s0 = G.orient1((i0 - 1) % n, i0, (i0 + 1) % n)
        if s0 == 0:
            raise ValueError(f"{what}: vertices {(i0 - 1) % n}, {i0}, {(i0 + 1) % n} fold back along one "
                             f"line: the polygon is not simple")
        perm = np.arange(n) if s0 > 0 else np.concatenate([[0], np.arange(n - 1, 0, -1)])
        self.input = V
        self.perm = perm                       # working vertex w is input vertex perm[w]
        self.V = V[perm]
        self.n = n
        self.G = G if s0 > 0 else _Geom(self.V)
        G = self.G
        w = np.arange(n)
        self.turn = G.orient((w - 1) % n, w, (w + 1) % n)
        self._check_simple(what)
        self.convex = bool(np.all(self.turn >= 0))

    def _check_simple(self, what):
        n, G = self.n, self.G
        a = np.arange(n)
        b = (a + 1) % n
        grid = _SegGrid(G.X, n)
        s, c = grid.cells(a, b)
        u, v = _pairs(s, c, s, c, n)
        lt = u < v
        u, v = u[lt], v[lt]
        bad = _conflict(G, a[u], b[u], a[v], b[v])
        if bad.any():
            k = np.flatnonzero(bad)[:5]
            pairs = "; ".join(f"edge {int(self.perm[u[i]])}-{int(self.perm[b[u[i]]])} and "
                              f"edge {int(self.perm[v[i]])}-{int(self.perm[b[v[i]]])}" for i in k)
            raise ValueError(f"{what}: the polygon is not simple ({int(bad.sum())} pairs of edges "
                             f"meet away from a shared vertex: {pairs})")

    def valid_diagonals(self) -> np.ndarray:
        """``valid (n, n)`` bool, symmetric: polygon edges and the diagonals whose relative
        interior lies in the polygon's interior (so no diagonal passes through a vertex or
        runs along an edge).  Convex polygons: a chord is on the boundary exactly when all
        vertices of one of its two chains are straight (turn 0).  Otherwise: inside the
        interior angle at both ends, and meeting no edge (exact tests, pairs from a grid)."""
        n, G = self.n, self.G
        valid = np.zeros((n, n), dtype=bool)
        w = np.arange(n)
        if self.convex:
            corner = (self.turn > 0).astype(np.int64)
            C = np.concatenate([[0], np.cumsum(corner)])      # C[k] = corners among 0..k-1
            i, j = np.triu_indices(n, 2)
            inner = C[j] - C[i + 1]                           # corners strictly between i and j
            outer = C[n] - (C[j + 1] - C[i])                  # corners outside [i, j]
            ok = (inner > 0) & (outer > 0)
            valid[i[ok], j[ok]] = True
        else:
            i, j = np.triu_indices(n, 2)
            keep = ~((i == 0) & (j == n - 1))
            i, j = i[keep], j[keep]
            ok = self._in_cone(i, j) & self._in_cone(j, i)
            i, j = i[ok], j[ok]
            a = np.arange(n)
            b = (a + 1) % n
            grid = _SegGrid(G.X, n)
            ok = np.zeros(len(i), dtype=bool)
            step = 1 << 16
            for s in range(0, len(i), step):
                ok[s + grid.survivors(G, i[s:s + step], j[s:s + step], a, b)] = True
            valid[i[ok], j[ok]] = True
        valid[w, (w + 1) % n] = True
        valid |= valid.T
        return valid

    def _in_cone(self, i, j):
        """Direction from vertex ``i`` to vertex ``j`` strictly inside the interior angle at
        ``i`` (CCW polygon: the interior turns counter-clockwise from the edge to ``i+1``
        to the edge to ``i-1``)."""
        n, G = self.n, self.G
        nx, pv = (i + 1) % n, (i - 1) % n
        t = self.turn[i]
        left_next = G.orient(i, nx, j)        # > 0: j left of i -> i+1
        right_prev = G.orient(i, j, pv)       # > 0: i-1 left of i -> j
        convex = (left_next > 0) & (right_prev > 0)
        reflex = ~((G.orient(i, pv, j) >= 0) & (G.orient(i, j, nx) >= 0))
        straight = left_next > 0
        return np.where(t > 0, convex, np.where(t < 0, reflex, straight))

    def domain(self):
        if self.convex:
            return ConvexPolygon(self.input[self.perm[self.turn > 0]])
        return SimplePolygon(self.input[self.perm])


def _mwt_dp(X: np.ndarray, valid: np.ndarray):
    """The O(n^3) dynamic program (Gilbert 1979; Klincsek 1980) over the polygon
    ``X (n, 2)`` (vertex order, edge ``(0, n-1)`` closing it).

    ``W(i, j)`` is the least total length of the edges of a triangulation of the
    sub-polygon ``i, i+1, ..., j`` other than the chord ``i j``:
    ``W(i, i+1) = 0`` and ``W(i, j) = min_k W(i, k) + |ik| + W(k, j) + |kj|`` over
    ``i < k < j`` with ``i k`` and ``k j`` edges or valid diagonals.  With
    ``A(i, j) = W(i, j) + |ij|`` (infinite for invalid chords) this is a min-plus
    product ``W(i, j) = min_k A(i, k) + A(k, j)``, evaluated gap by gap; rows are stored
    skewed, ``R[i, t] = A(i, i + t)`` and ``C[j, t] = A(j - t, j)``, so that for a gap ``g``
    both operands are plain strided views ``R[:n-g, 1:g]`` and ``C[g:, g-1:0:-1]``.

    Returns ``(weight, triangles)``: the total length of all edges (perimeter included)
    and the ``n - 2`` triangles ``(i, k, j)``, ``i < k < j``.
    """
    n = len(X)
    R = np.full((n, n), np.inf)
    C = np.full((n, n), np.inf)
    K = np.zeros((n, n), dtype=np.int32)
    # lengths and validity, skewed: LS[i, t] = |X[i] X[i+t]|
    for t in range(1, n):
        D = X[t:] - X[:-t]
        L = np.hypot(D[:, 0], D[:, 1])
        ok = valid[np.arange(n - t), np.arange(t, n)]
        Lk = np.where(ok, L, np.inf)
        if t == 1:
            R[:n - 1, 1] = Lk
            C[1:, 1] = Lk
        else:
            # stash lengths of the chords of gap t in R[:, t] until the gap is reached
            R[:n - t, t] = Lk
    for g in range(2, n):
        m = n - g
        S = R[:m, 1:g] + C[g:, g - 1:0:-1]
        k = np.argmin(S, axis=1)
        W = S[np.arange(m), k]
        A = W + R[:m, g]                       # + |i, i+g| (inf when invalid)
        R[:m, g] = A
        C[g:, g] = A
        K[:m, g] = k + 1
    weight = float(R[0, n - 1])
    if not np.isfinite(weight):
        raise RuntimeError("no triangulation found: the polygon has no valid diagonals")
    tris = []
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        k = i + int(K[i, j - i])
        tris.append((i, k, j))
        if k - i >= 2:
            stack.append((i, k))
        if j - k >= 2:
            stack.append((k, j))
    return weight, np.array(tris, dtype=np.intp).reshape(-1, 3)


def mwt_polygon(vertices) -> PlanarTriangulation:
    """Exact minimum weight triangulation of a simple polygon (no Steiner points).

    The O(n^3) dynamic program of Gilbert (1979) and Klincsek (1980), see
    :func:`_mwt_dp`; its inner minimisation over ``k`` is vectorised (n = 1000 convex
    runs in about a second).  A diagonal is valid when its relative interior lies in
    the polygon's interior -- decided exactly, so diagonals through a vertex or along
    collinear edges are excluded, and with them every zero-area triangle (a triangle
    whose three sides are edges or valid diagonals has positive area).

    Parameters
    ----------
    vertices : (n, 2) array_like, n >= 3
        The polygon's vertices in order, either orientation; a simple polygon
        (edges meet only at shared vertices, consecutive collinear vertices allowed).
        Not modified.

    Returns
    -------
    PlanarTriangulation
        ``points`` the vertices as given, ``triangles (n - 2, 3)`` CCW; ``domain``
        :class:`~planar.domain.ConvexPolygon` (of the corners) for convex polygons,
        else :class:`SimplePolygon`; ``stats`` with ``variant="mwt_polygon"``, ``n``,
        ``steiner=0``, ``time``, ``weight`` (total length of all edges, perimeter
        included) and ``convex``.

    Raises
    ------
    ValueError
        Bad input, or a polygon that is not simple (naming two edges that meet).

    Examples
    --------
    >>> import numpy as np
    >>> from planar.baselines import mwt_polygon
    >>> hexagon = np.stack([np.cos(np.arange(6) * np.pi / 3), np.sin(np.arange(6) * np.pi / 3)], 1)
    >>> tri = mwt_polygon(hexagon)
    >>> len(tri.triangles), round(tri.stats["weight"], 6)     # 6 sides + 3 short diagonals
    (4, 11.196152)
    >>> mwt_polygon([[0, 0], [1, 0], [2, 0], [1, 1]]).triangles.tolist()   # (0, 2) is not a diagonal
    [[0, 1, 3], [1, 2, 3]]
    >>> mwt_polygon([[0, 0], [1, 1], [1, 0], [0, 1]])
    Traceback (most recent call last):
    ...
    ValueError: mwt_polygon: the polygon is not simple (1 pairs of edges meet away from a shared vertex: edge 0-1 and edge 2-3)
    """
    t0 = time.perf_counter()
    poly = _Polygon(vertices, "mwt_polygon")
    valid = poly.valid_diagonals()
    w, T = _mwt_dp(poly.G.X, valid)
    T = poly.perm[T]
    P = poly.input
    T = _ccw(P, T)
    weight = math.ldexp(w, poly.G.exp)
    stats = _stats("mwt_polygon", poly.n, t0, weight=weight, convex=poly.convex)
    return PlanarTriangulation(P, T, poly.n, variant="mwt_polygon", stats=stats, domain=poly.domain())


def _ccw(P, T):
    G = _Geom(P)
    s = G.orient(T[:, 0], T[:, 1], T[:, 2])
    if np.any(s == 0):
        raise RuntimeError(f"zero-area triangles in rows {format_rows(np.flatnonzero(s == 0))}")
    T = T.copy()
    T[s < 0] = T[s < 0][:, [0, 2, 1]]
    return T


# ----------------------------------------------------------------------------- ring heuristic

def ring(vertices) -> PlanarTriangulation:
    """The ring heuristic for a strictly convex polygon.

    Rule: let the ring be the vertices ``r_0, ..., r_{m-1}`` in counter-clockwise order,
    starting at input vertex 0.  While ``m > 3``, cut off every second vertex: add the
    chords ``r_{2t} r_{2t+2}`` (indices mod ``m``) and the triangles
    ``(r_{2t}, r_{2t+1}, r_{2t+2})`` for ``t = 0, ..., floor(m/2) - 1``; the new ring is
    ``r_0, r_2, r_4, ...`` (``ceil(m/2)`` vertices; for odd ``m`` the last vertex
    ``r_{m-1}`` stays, joined to ``r_0`` by an existing edge).  A final ring of 3 is the
    last triangle; a ring of 4 is finished by its two cuts.  About ``log2 n`` rounds,
    each adding chords of total length at most the ring's perimeter.

    Parameters
    ----------
    vertices : (n, 2) array_like, n >= 3
        A strictly convex polygon in order, either orientation.  Not modified.

    Returns
    -------
    PlanarTriangulation
        ``triangles (n - 2, 3)`` CCW, ``domain`` the polygon, ``stats`` with
        ``variant="ring"``, ``weight`` (total edge length, perimeter included) and
        ``rounds``.

    Raises
    ------
    ValueError
        Bad input, a polygon that is not simple or not strictly convex (naming the
        offending vertices).

    Examples
    --------
    >>> import numpy as np
    >>> from planar.baselines import ring
    >>> a = 2 * np.pi * np.arange(8) / 8
    >>> tri = ring(np.stack([np.cos(a), np.sin(a)], 1))
    >>> tri.stats["rounds"], len(tri.triangles)
    (2, 6)
    >>> from planar import check
    >>> check(tri)
    []
    """
    t0 = time.perf_counter()
    poly = _Polygon(vertices, "ring")
    bad = np.flatnonzero(poly.turn <= 0)
    if bad.size:
        raise ValueError(f"ring: the polygon is not strictly convex at vertices "
                         f"{format_rows(np.sort(poly.perm[bad]))}")
    cur = list(range(poly.n))
    tris, rounds = [], 0
    while len(cur) > 3:
        m = len(cur)
        tris += [(cur[2 * t], cur[2 * t + 1], cur[(2 * t + 2) % m]) for t in range(m // 2)]
        cur = cur[0::2]
        rounds += 1
        if m == 4:
            cur = []
    if len(cur) == 3:
        tris.append(tuple(cur))
        rounds += 1
    T = poly.perm[np.array(tris, dtype=np.intp)]
    P = poly.input
    T = _ccw(P, T)
    tri = PlanarTriangulation(P, T, poly.n, variant="ring", domain=poly.domain())
    tri.stats = _stats("ring", poly.n, t0, weight=tri.total_edge_length, rounds=rounds)
    return tri
