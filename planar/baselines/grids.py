"""Uniform grids over a point set, for the baselines' exact searches: which segments
may meet (:class:`SegmentGrid`, :func:`cell_pairs`) and which points a triangle may
hold (:class:`PointGrid`).  The grids only propose candidate pairs; the exact
predicates of :mod:`planar.baselines.predicates` decide.
"""
from __future__ import annotations

import math

import numpy as np

from ndtree._keys import unique

from .predicates import ExactPredicates, segments_meet


class SegmentGrid:
    """A uniform grid of ``G x G`` square cells over the points, for finding pairs of
    segments that may meet.  A segment is cut into pieces of at most half a cell; each
    piece's bounding box, widened by a margin far above rounding, meets at most 2 x 2
    cells.  Two segments that meet at ``x`` both list the cell holding ``x``, so the
    pairs found are a superset of the meeting pairs (exact tests decide the rest).

    Parameters
    ----------
    X : (n, 2) ndarray
        The points (the scaled coordinates ``ExactPredicates.X``); segments are given
        as pairs of row indices.
    cells : int
        About how many cells: the grid has ``ceil(sqrt(cells))`` columns and rows over
        the points' bounding square.
    """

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

    def survivors(self, G: ExactPredicates, p, q, ka, kb):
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
                hit = segments_meet(G, p[rr], q[rr], ka[ee], kb[ee])
                alive[rr[hit]] = False
        return np.flatnonzero(alive)


def cell_pairs(segA, cellA, segB, cellB, nB):
    """The pairs of segments from two lists that share a grid cell.

    Parameters
    ----------
    segA, cellA : (k,) int64 ndarray
        ``(segment, cell)`` pairs of the first list (:meth:`SegmentGrid.cells`).
    segB, cellB : (l,) int64 ndarray
        The same for the second list.
    nB : int
        Number of segments in the second list (``segB < nB``).

    Returns
    -------
    a, b : int64 ndarray
        Every pair ``(a, b)`` of a first-list and a second-list segment with a common
        cell, once, sorted by ``(a, b)``.
    """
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


class PointGrid:
    """The points bucketed in the cells of a :class:`SegmentGrid` (CSR by cell), for
    testing triangles for points inside; ``known_empty`` remembers (as sorted keys)
    the triangles found empty.

    Parameters
    ----------
    X : (n, 2) ndarray
        The points, in the grid's frame (the ``X`` the grid was built on).
    grid : SegmentGrid
        The grid whose cells bucket the points.
    """

    def __init__(self, X, grid: SegmentGrid):
        self.grid = grid
        G = grid.G
        c = np.clip(np.floor((X - grid.lo) * grid.inv), 0, G - 1).astype(np.int64)
        cid = c[:, 0] * G + c[:, 1]
        self.order = np.argsort(cid, kind="stable")
        self.start = np.searchsorted(cid[self.order], np.arange(G * G + 1))
        self.known_empty = np.empty(0, dtype=np.int64)   # keys of triangles found empty

    def nonempty_triangles(self, G: ExactPredicates, v, a, b, max_cells=64):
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
