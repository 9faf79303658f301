"""Exact grouping and lookup of int64 rows (cell anchors, mesh keys) for the constructions.

:func:`group_rows` groups equal rows and :class:`RowIndex` finds rows in a fixed
table; both sort by a 64-bit hash of each row and fall back to an exact sort when two
different rows share a hash, so the result never depends on the hash being
collision-free.  (The validator, :mod:`ndtree.check`, has its own exact grouping and
shares none of this.)
"""
from __future__ import annotations

import numpy as np

__all__ = ["RowIndex", "group_rows", "members"]


_H0 = np.uint64(0x243F6A8885A308D3)
_H1 = np.uint64(0x9E3779B97F4A7C15)
_H2 = np.uint64(0xBF58476D1CE4E5B9)


def _row_hash(rows: np.ndarray) -> np.ndarray:
    """A 64-bit hash of each row of an (n, c) int64 array (uint64 arithmetic wraps)."""
    h = np.full(rows.shape[0], _H0, dtype=np.uint64)
    for j in range(rows.shape[1]):
        h ^= rows[:, j].astype(np.uint64)
        h *= _H1
        h ^= h >> np.uint64(29)
    h *= _H2
    h ^= h >> np.uint64(32)
    return h


def _void_rows(rows: np.ndarray) -> np.ndarray:
    rows = np.ascontiguousarray(rows)
    return rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()


def group_rows(rows: np.ndarray):
    """Group equal rows of an (n, c) int64 array.

    Exact: sorting is by a hash, and if two different rows share a hash we fall back
    to a lexicographic sort.

    Parameters
    ----------
    rows : (n, c) int64

    Returns
    -------
    order : (n,) intp
        ``rows[order]`` has equal rows contiguous.
    starts, counts : (g,) intp
        Group ``g`` is ``order[starts[g]:starts[g] + counts[g]]``.
    """
    n = rows.shape[0]
    if n == 0:
        return np.empty(0, np.intp), np.empty(0, np.intp), np.empty(0, np.intp)
    h = _row_hash(rows)
    order = np.argsort(h)
    rs = rows[order]
    same_row = np.all(rs[1:] == rs[:-1], axis=1)
    hs = h[order]
    if np.any((hs[1:] == hs[:-1]) & ~same_row):  # hash collision: sort exactly instead
        order = np.lexsort(rows.T[::-1])
        rs = rows[order]
        same_row = np.all(rs[1:] == rs[:-1], axis=1)
    starts = np.flatnonzero(np.concatenate([[True], ~same_row]))
    counts = np.diff(np.append(starts, n))
    return order, starts, counts


def members(order, counts, sel):
    """Row indices belonging to the groups selected by the bool mask ``sel``, sorted.

    Parameters
    ----------
    order, counts : (n,), (g,) intp
        As returned by :func:`group_rows`.
    sel : (g,) bool
        The groups wanted.

    Returns
    -------
    (k,) intp
    """
    return np.sort(order[np.repeat(sel, counts)])


class RowIndex:
    """Exact lookup of int64 rows in a fixed table: ``find(q)`` gives a matching table
    row index or -1.  Hash + searchsorted, with a void-sort fallback on collisions.

    Parameters
    ----------
    table : (m, c) int64
        The rows to find (distinct).
    """

    def __init__(self, table: np.ndarray):
        self.table = np.ascontiguousarray(table, dtype=np.int64)
        h = _row_hash(self.table)
        self.order = np.argsort(h)
        self.h = h[self.order]
        rs = self.table[self.order]
        collide = (self.h[1:] == self.h[:-1]) & ~np.all(rs[1:] == rs[:-1], axis=1)
        self.exact_hash = not bool(np.any(collide))
        if not self.exact_hash:
            v = _void_rows(self.table)
            self.order = np.argsort(v, kind="stable")
            self.v = v[self.order]

    def find(self, q: np.ndarray) -> np.ndarray:
        q = np.ascontiguousarray(q, dtype=np.int64)
        m = self.table.shape[0]
        if m == 0 or q.shape[0] == 0:
            return np.full(q.shape[0], -1, dtype=np.intp)
        if self.exact_hash:
            hq = _row_hash(q)
            pos = np.minimum(np.searchsorted(self.h, hq), m - 1)
            cand = self.order[pos]
            ok = (self.h[pos] == hq) & np.all(self.table[cand] == q, axis=1)
        else:
            vq = _void_rows(q)
            pos = np.minimum(np.searchsorted(self.v, vq), m - 1)
            cand = self.order[pos]
            ok = self.v[pos] == vq
        return np.where(ok, cand, -1)
