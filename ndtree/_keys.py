"""Exact integer keys for rows of small integers (cell anchors, grid vertices).

Rows are packed into one int64 by bit shifts when they fit (the common case);
otherwise rows are ranked axis by axis, which is exact for any width.
Packing and ranking both preserve lexicographic order of rows.
"""
from __future__ import annotations

import numpy as np

_BITS = 62  # usable bits of a non-negative int64 key


def _span_bits(a):
    """Bits needed for ``a - a.min()`` (0 for empty or constant arrays)."""
    if not len(a):
        return 0, 0
    lo = int(a.min())
    return lo, (int(a.max()) - lo).bit_length()


def argsort(a, kind=None):
    """A stable ``np.argsort`` for 1-D integer arrays, much faster when it can.

    When ``a - a.min()`` and the row index fit in 63 bits together, the keys are
    packed as ``(a - min) << b | index`` and sorted *by value* (numpy's
    vectorised value sort is faster than its argsort), and the index in the low
    bits makes it stable.
    Wider integer keys (up to 62 bits of span, e.g. 2-D Morton codes of 31 levels)
    are sorted by their top ``63 - b`` bits that way, and only the runs left tied
    there (points closer than the dropped bits resolve: rare) by the full key.
    Other arrays (floats, wider keys) fall back to ``np.argsort`` (stable).
    """
    a = np.asarray(a).ravel()
    if a.dtype.kind in "iub" and len(a) > 1024:
        lo, bits = _span_bits(a)
        ib = max(1, (len(a) - 1).bit_length())
        if bits + ib <= 63:
            packed = ((a.astype(np.int64) - lo) << ib) | np.arange(len(a), dtype=np.int64)
            packed.sort()
            return packed & ((1 << ib) - 1)
        if bits <= 62 and ib < 48:
            drop = bits + ib - 63
            packed = ((a.astype(np.int64) - lo) >> drop) << ib
            packed |= np.arange(len(a), dtype=np.int64)
            packed.sort()
            order = packed & ((1 << ib) - 1)
            packed >>= ib                       # the sorted top bits
            tie = packed[1:] == packed[:-1]
            if tie.any():
                # runs of equal top bits, each in index order: stable by the full key
                start = np.flatnonzero(tie & ~np.concatenate([[False], tie[:-1]]))
                end = np.flatnonzero(tie & ~np.concatenate([tie[1:], [False]])) + 2
                pos = ranges(start, end - start)
                run = np.repeat(np.arange(len(start)), end - start)
                sub = order[pos]
                order[pos] = sub[np.lexsort((a[sub], run))]
            return order
    return np.argsort(a, kind="stable")


def ranges(start, count):
    """``concatenate([arange(s, s + c) for s, c in zip(start, count)])`` (int64), as a
    running sum of steps (1 inside a range, a jump at each start), with no
    ``np.repeat``.  Zero counts are allowed."""
    count = np.asarray(count, dtype=np.int64)
    start = np.asarray(start, dtype=np.int64)
    total = int(count.sum())
    step = np.ones(total, dtype=np.int64)
    if not total:
        return step
    nz = np.flatnonzero(count)
    s, c = start[nz], count[nz]
    first = np.cumsum(c) - c
    step[0] = s[0]
    step[first[1:]] = s[1:] - (s[:-1] + c[:-1] - 1)
    return np.cumsum(step, out=step)


def lexsort2(secondary, primary):
    """``np.lexsort((secondary, primary))`` for two integer keys (stable), through one
    packed :func:`argsort` when both fit in 63 bits together."""
    secondary, primary = np.asarray(secondary).ravel(), np.asarray(primary).ravel()
    if len(primary) and secondary.dtype.kind in "iub" and primary.dtype.kind in "iub":
        slo, sb = _span_bits(secondary)
        plo, pb = _span_bits(primary)
        if sb == 0:             # a constant secondary key: the primary's stable order
            return argsort(primary)
        if sb + pb <= 62:
            key = ((primary.astype(np.int64) - plo) << sb) | (secondary.astype(np.int64) - slo)
            return argsort(key)
    return np.lexsort((secondary, primary))


def unique(a, return_index=False, return_inverse=False, return_counts=False):
    """``np.unique`` for 1-D arrays, always by sorting.

    numpy >= 2.3 answers ``np.unique(a)`` on integers with a hash table, which is
    far slower than sorting for large arrays, so hot paths call this instead.
    """
    a = np.asarray(a).ravel()
    need_order = return_index or return_inverse
    if need_order:
        # the first occurrence needs a stable order (argsort is stable)
        order = argsort(a)
        s = a[order]
    else:
        s = np.sort(a)
    flag = np.empty(len(s), dtype=bool)
    if len(s):
        flag[0] = True
        np.not_equal(s[1:], s[:-1], out=flag[1:])
    out = [s[flag]]
    if return_index:
        out.append(order[flag])
    if return_inverse:
        inv = np.empty(len(a), dtype=np.intp)
        inv[order] = np.cumsum(flag) - 1
        out.append(inv)
    if return_counts:
        idx = np.flatnonzero(flag)
        out.append(np.diff(np.append(idx, len(s))))
    return out[0] if len(out) == 1 else tuple(out)


def pack_rows(rows: np.ndarray, bits: int):
    """Return int64 keys for non-negative ``rows (k, d)`` whose entries are < 2**bits,
    or None when ``d * bits`` exceeds 62."""
    k, d = rows.shape
    if d * bits > _BITS:
        return None
    key = np.zeros(k, dtype=np.int64)
    for i in range(d):
        key <<= bits
        key |= rows[:, i]
    return key


def unpack_rows(keys: np.ndarray, bits: int, d: int) -> np.ndarray:
    """Inverse of :func:`pack_rows`."""
    mask = (1 << bits) - 1
    return np.stack([(keys >> (bits * (d - 1 - i))) & mask for i in range(d)], axis=1).astype(np.int64)


def row_ids(*blocks: np.ndarray, bits: int):
    """Dense exact ids for the rows of several ``(k_i, d)`` blocks, equal rows getting
    equal ids across blocks. Returns one id array per block (int64), increasing with
    the lexicographic order of the rows."""
    rows = np.concatenate(blocks) if len(blocks) > 1 else blocks[0]
    key = pack_rows(rows, bits)
    if key is None:
        key = np.zeros(len(rows), dtype=np.int64)
        for i in range(rows.shape[1]):
            # combine the previous rank with the next column and re-rank: exact, any width
            col_rank = unique(rows[:, i], return_inverse=True)[1]
            m = int(col_rank.max()) + 1 if len(col_rank) else 1
            key = unique(key * m + col_rank, return_inverse=True)[1].astype(np.int64)
    out, start = [], 0
    for b in blocks:
        out.append(key[start:start + len(b)])
        start += len(b)
    return out


def unique_rows(rows: np.ndarray, bits: int) -> np.ndarray:
    """Unique rows, sorted lexicographically."""
    if len(rows) == 0:
        return rows
    (ids,) = row_ids(rows, bits=bits)
    _, first = unique(ids, return_index=True)
    return rows[first]


def pad_index(rows: np.ndarray, strides: np.ndarray) -> np.ndarray:
    """``(rows + 1) @ strides`` for int64 ``rows (k, d)`` (column by column: numpy's
    integer matmul is slower)."""
    rows = np.asarray(rows, dtype=np.int64)
    idx = rows[:, 0] * int(strides[0])
    for i in range(1, rows.shape[1]):
        idx += rows[:, i] * int(strides[i]) if strides[i] != 1 else rows[:, i]
    idx += int(strides.sum())
    return idx


class CellSet:
    """A set of cells at one level with fast exact membership.

    Anchors are packed into int64 keys when ``d * level <= 62``; otherwise
    relative to the set's bounding box when that fits (deep levels hold small
    clusters); otherwise the rows go into a Python set (rare: several tiny
    clusters far apart, deep in the tree).
    """

    def __init__(self, anchors: np.ndarray, level: int):
        self.level = level
        anchors = np.asarray(anchors, dtype=np.int64).reshape(-1, anchors.shape[-1])
        d = anchors.shape[1]
        self.bits = max(level, 1)
        keys = pack_rows(anchors, self.bits)
        if keys is not None and (len(keys) < 2 or bool(np.all(keys[1:] > keys[:-1]))):
            self.anchors, self.keys = anchors, keys      # already sorted and distinct
        else:
            self.anchors = unique_rows(anchors, self.bits)
            self.keys = pack_rows(self.anchors, self.bits)
        self.origin = np.zeros(d, dtype=np.int64)
        self._set = None
        self._dense = None
        cells = d * self.bits
        if self.keys is not None and (cells <= 22 or cells <= 26 and len(self.keys) * 64 >= (1 << cells)):
            # a dense bitmap answers membership without a search (shallow levels: at most
            # 4 MB whatever the set's size, or 64 MB for a set filling 1/64 of its level)
            self._dense = np.zeros(1 << (d * self.bits), dtype=bool)
            self._dense[self.keys] = True
        if self.keys is None and len(self.anchors):
            self.origin = self.anchors.min(axis=0)
            span = int((self.anchors - self.origin).max()) + 1
            self.bits = max(1, span.bit_length())
            self.keys = pack_rows(self.anchors - self.origin, self.bits)
            if self.keys is None:
                self._set = {r.tobytes() for r in self.anchors}
        self._pad = False       # not built yet (see padded)

    #: largest padded bitmap (bytes) :meth:`padded` builds; dense ones up to PAD_SMALL always
    PAD_LARGE, PAD_SMALL = 1 << 26, 1 << 22

    def padded(self):
        """``(bitmap, strides)`` or None: the set as a bitmap over the level's cells with a
        one-cell margin, ``bitmap[(a + 1) @ strides]`` for any ``a`` in ``[-1, 2**level]^d``
        (neighbours of cells need no bounds check).  Built on first use, when small enough."""
        if self._pad is False:
            self._pad = None
            d = self.anchors.shape[1]
            side = (1 << self.level) + 2
            size = side ** d
            if (not self.origin.any() and self._set is None and len(self.anchors)
                    and (size <= self.PAD_SMALL or size <= self.PAD_LARGE and len(self) * 64 >= size)):
                strides = np.array([side ** (d - 1 - i) for i in range(d)], dtype=np.int64)
                bitmap = np.zeros(size, dtype=bool)
                bitmap[pad_index(self.anchors, strides)] = True
                self._pad = (bitmap, strides)
        return self._pad

    def contains_near(self, query: np.ndarray) -> np.ndarray:
        """:meth:`contains` for ``query (k, d)`` anchors in ``[-1, 2**level]^d``."""
        pad = self.padded()
        if pad is None:
            return self.contains(query)
        bitmap, strides = pad
        return np.take(bitmap, pad_index(query, strides))

    def __len__(self):
        return len(self.anchors)

    def contains(self, query: np.ndarray) -> np.ndarray:
        """Mask of ``query (k, d)`` anchors in the set; anchors outside [0, 2**level) are absent."""
        query = np.asarray(query, dtype=np.int64)
        out = np.zeros(len(query), dtype=bool)
        if not len(self.anchors) or not len(query):
            return out
        if self._set is not None:
            q = np.ascontiguousarray(query)
            return np.fromiter((r.tobytes() in self._set for r in q), dtype=bool, count=len(q))
        rel = query - self.origin if self.origin.any() else query
        inside = ~np.any(rel >> self.bits, axis=1)        # 0 <= rel < 2**bits on every axis
        if not inside.any():
            return out
        qk = pack_rows(rel[inside], self.bits)
        if self._dense is not None:
            out[inside] = self._dense[qk]
            return out
        if len(qk) > 4096:
            # searching sorted queries walks the table once instead of jumping around it
            order = argsort(qk)
            pos = np.searchsorted(self.keys, qk[order])
            pos[pos == len(self.keys)] = 0
            hit = np.empty(len(qk), dtype=bool)
            hit[order] = self.keys[pos] == qk[order]
        else:
            pos = np.searchsorted(self.keys, qk)
            pos[pos == len(self.keys)] = 0
            hit = self.keys[pos] == qk
        out[inside] = hit
        return out


# ----------------------------------------------------------------------------------------
# Morton (Z-order) keys by dilated integers: bit b of axis i goes to bit d * b + (d - 1 - i)

_SPREAD = {
    2: (31, [(16, 0x0000FFFF0000FFFF), (8, 0x00FF00FF00FF00FF), (4, 0x0F0F0F0F0F0F0F0F),
             (2, 0x3333333333333333), (1, 0x5555555555555555)]),
    3: (20, [(32, 0x001F00000000FFFF), (16, 0x001F0000FF0000FF), (8, 0x100F00F00F00F00F),
             (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)]),
}


def morton_max_bits(d: int) -> int:
    """Most bits per axis of an int64 Morton key here (0: no Morton keys in ``d`` axes)."""
    return 62 if d == 1 else _SPREAD[d][0] if d in _SPREAD else 0


def morton_fits(d: int, bits: int) -> bool:
    """Whether coordinates below ``2**bits`` in ``d`` axes have an int64 Morton key here."""
    return bits <= morton_max_bits(d)


def dilate(x: np.ndarray, d: int) -> np.ndarray:
    """Spread the bits of ``x`` (int64, < 2**bits with :func:`morton_fits`) ``d`` apart."""
    x = np.asarray(x, dtype=np.int64)
    if d == 1:
        return x.copy()
    width, steps = _SPREAD[d]
    x = x & ((1 << width) - 1)
    t = np.empty_like(x)            # in place, one scratch buffer: no temporaries per step
    for shift, mask in steps:
        np.left_shift(x, shift, out=t)
        x |= t
        x &= mask
    return x


def undilate(x: np.ndarray, d: int) -> np.ndarray:
    """Inverse of :func:`dilate` (bits at positions ``d * b``)."""
    x = np.asarray(x, dtype=np.int64)
    if d == 1:
        return x.copy()
    width, steps = _SPREAD[d]
    x = x & steps[-1][1]
    t = np.empty_like(x)
    for (shift, _), (_, mask) in zip(steps[::-1], list(steps[::-1])[1:] + [(0, (1 << width) - 1)]):
        np.right_shift(x, shift, out=t)
        x |= t
        x &= mask
    return x


def dilated_mask(d: int) -> int:
    """The bits a dilated integer may use (``0b..0101`` in 2-D)."""
    return (1 << 62) - 1 if d == 1 else _SPREAD[d][1][-1][1]


def dilated_add(a: np.ndarray, b: np.ndarray, d: int) -> np.ndarray:
    """``dilate(x + y)`` from ``a = dilate(x)``, ``b = dilate(y)`` (carries ride the gaps)."""
    if d == 1:
        return a + b
    m = dilated_mask(d)
    return ((a | ~np.int64(m)) + b) & np.int64(m)


def morton_keys(rows: np.ndarray, bits: int):
    """Morton keys of ``rows (k, d)`` below ``2**bits``, or None where they do not fit."""
    k, d = rows.shape
    if not morton_fits(d, bits):
        return None
    from . import _threads                  # the axes on threads (ndtree._threads)
    parts = _threads.run(lambda i: dilate(rows[:, i], d) << (d - 1 - i), range(d), work=rows.size)
    key = parts[0]
    for p in parts[1:]:
        key |= p
    return key


def morton_rows(keys: np.ndarray, d: int) -> np.ndarray:
    """Inverse of :func:`morton_keys`."""
    return np.stack([undilate(keys >> (d - 1 - i), d) for i in range(d)], axis=1)


def morton_axis_mask(d: int, axis: int) -> np.int64:
    """The bits of ``axis`` in a ``d``-axis Morton key."""
    return np.int64((dilated_mask(d) << (d - 1 - axis)) & ((1 << 63) - 1))      # below the sign bit


def morton_add(key: np.ndarray, delta: np.ndarray, d: int, axis: int) -> np.ndarray:
    """Morton key of the cell ``axis`` steps further, from ``key`` and ``delta`` (the key of
    the step: ``dilate(s, d) << (d - 1 - axis)``); the other axes' bits are set so the
    carries ride through them, then restored."""
    m = morton_axis_mask(d, axis)
    return (((key | ~m) + delta) & m) | (key & ~m)
