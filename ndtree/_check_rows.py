"""The validator's exact grouping and lookup of int64 rows (facets, leaves, cells).

:func:`group_rows` groups equal rows and :class:`RowIndex` finds rows in a fixed
table; both sort by a 64-bit hash of each row and fall back to an exact sort when
two different rows share a hash, so no answer depends on the hash being
collision-free.  For :mod:`ndtree.check` only (the constructions have their own,
:mod:`ndtree._rows`).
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

    Exact: rows are sorted by a 64-bit hash, and if two different rows share a
    hash the rows are sorted lexicographically instead, so no grouping depends on
    the hash being collision-free.

    Parameters
    ----------
    rows : (n, c) int64 ndarray

    Returns
    -------
    order, starts, counts : (n,), (g,), (g,) intp ndarrays
        ``rows[order]`` has equal rows contiguous; group ``g`` is
        ``order[starts[g]:starts[g] + counts[g]]``.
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
    """Row indices belonging to the selected groups of :func:`group_rows`, sorted.

    Parameters
    ----------
    order, counts : ndarray
        As returned by :func:`group_rows`.
    sel : (g,) bool ndarray
        Which groups to list.

    Returns
    -------
    (k,) intp ndarray
        The rows of the selected groups, increasing.
    """
    return np.sort(order[np.repeat(sel, counts)])


class RowIndex:
    """Exact lookup of int64 rows in a fixed table.

    ``find(q)`` gives, for each query row, the index of an equal table row or -1.
    Rows are found by a 64-bit hash and a binary search; when two different table
    rows share a hash the table is sorted by its raw bytes instead, so answers never
    depend on the hash being collision-free.

    Parameters
    ----------
    table : (m, c) int64 array_like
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
            pos = np.minimum(_search_sorted(self.h, hq), m - 1)
            cand = self.order[pos]
            ok = (self.h[pos] == hq) & np.all(self.table[cand] == q, axis=1)
        else:
            vq = _void_rows(q)
            pos = np.minimum(np.searchsorted(self.v, vq), m - 1)
            cand = self.order[pos]
            ok = self.v[pos] == vq
        return np.where(ok, cand, -1)


#: Above this many queries :func:`_search_sorted` sorts them first.
_SORT_QUERIES = 1 << 16


def _search_sorted(table, q):
    """``np.searchsorted(table, q)``; many queries are searched in increasing order
    (a binary search for random hashes misses the cache at every step; in order,
    consecutive searches share their paths)."""
    if len(q) < _SORT_QUERIES:
        return np.searchsorted(table, q)
    order = np.argsort(q)
    pos = np.empty(len(q), dtype=np.intp)
    pos[order] = np.searchsorted(table, q[order])
    return pos


# ----------------------------------------------------------------------------- Morton keys

#: Widest Morton key used: ``d * L`` bits in a uint64, one bit to spare so that a cell's
#: end ``key + 2**(d (L - level))`` still fits.
MORTON_BITS = 63


def _spread_table(d: int) -> np.ndarray:
    """``t[v]`` = the 8 bits of ``v`` moved to bit positions ``0, d, 2d, ..., 7d``."""
    v = np.arange(256, dtype=np.uint64)
    t = np.zeros(256, dtype=np.uint64)
    for b in range(8):
        t |= ((v >> np.uint64(b)) & np.uint64(1)) << np.uint64(b * d)
    return t


def morton_fits(d: int, depth: int) -> bool:
    """Whether the Morton keys of :func:`morton_keys` for depth ``depth`` fit a uint64."""
    return d * depth <= MORTON_BITS


def morton_keys(anchor: np.ndarray, level: np.ndarray, depth: int) -> np.ndarray:
    """Z-order key of each cell ``(anchor, level)`` at the finest level ``depth``: the
    bits of ``anchor[:, i] << (depth - level)`` interleaved, bit ``b`` of axis ``i`` at
    position ``b * d + i`` (uint64; needs :func:`morton_fits`).

    A cell's descendants at every level are exactly the cells whose key lies in
    ``[key, key + 2**(d (depth - level)))`` (the Z-order curve visits a dyadic cube's
    cells consecutively, Morton 1966), which turns nesting, tiling and neighbour lookup
    of a linear 2^d-tree into comparisons of sorted integers.  Bits are spread a byte at
    a time through a 256-entry table.
    """
    m, d = anchor.shape
    assert morton_fits(d, depth), (d, depth)
    table = _spread_table(d)
    x = (anchor << (depth - level)[:, None]).astype(np.uint64)
    key = np.zeros(m, dtype=np.uint64)
    for j in range((depth + 7) // 8):
        for i in range(d):
            byte = (x[:, i] >> np.uint64(8 * j)) & np.uint64(255)
            shift = 8 * j * d + i
            if shift < 64:
                key |= table[byte] << np.uint64(shift)
    return key


def axis_mask(d: int, depth: int, axis: int) -> np.uint64:
    """The bits of a :func:`morton_keys` key holding coordinate ``axis``."""
    bits = 0
    for b in range(depth):
        bits |= 1 << (b * d + axis)
    return np.uint64(bits)
