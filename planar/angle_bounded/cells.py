"""Cells of the row of root squares: exact sorted cell sets per level, their unions,
Z order, block offsets, and row gathers shared by the construction's steps.
"""
from __future__ import annotations

import numpy as np

from ndtree._keys import argsort as _argsort, dilate, unique as _unique
from ndtree._rows import RowIndex, group_rows

__all__ = ["CellIndex", "cells_union", "z_order", "in_row", "block_offsets", "NEIGHBOURS", "take_rows",
           "set_rows"]


def take_rows(A, idx):
    """``A[idx]`` for a 2-D ``A`` through ``np.take`` (a gather of whole rows,
    cheaper than numpy's fancy indexing of rows).

    Parameters
    ----------
    A : (k, ...) array
    idx : int array
        Row indices, any shape.

    Returns
    -------
    array
        Of shape ``idx.shape + A.shape[1:]``.
    """
    idx = np.asarray(idx)
    return np.take(A, idx.ravel(), axis=0).reshape(idx.shape + A.shape[1:])


def set_rows(A, idx, V):
    """``A[idx] = V`` for a C-contiguous (k, 2) ``A``, as two 1-D scatters.

    Parameters
    ----------
    A : (k, 2) array, C-contiguous
        Written in place.
    idx : (j,) int
        Rows of ``A``.
    V : (j, 2) array
        The values.

    Returns
    -------
    None
        ``A`` is written in place.
    """
    flat = A.reshape(-1)
    flat[2 * idx] = V[:, 0]
    flat[2 * idx + 1] = V[:, 1]


def block_offsets(r):
    """The offsets of the ``(2r + 1)^2`` block of cells around a cell, x-major.

    Parameters
    ----------
    r : int
        The block's radius, in cells.

    Returns
    -------
    ((2r + 1)^2, 2) int64
    """
    a = np.arange(-r, r + 1)
    return np.stack(np.meshgrid(a, a, indexing="ij"), axis=-1).reshape(-1, 2).astype(np.int64)


#: The eight same-size neighbours of a cell, as offsets.
NEIGHBOURS = np.array([[-1, -1], [-1, 0], [-1, 1], [0, -1], [0, 1], [1, -1], [1, 0], [1, 1]], dtype=np.int64)


def in_row(c, level, m):
    """Which cells ``c (k, 2)`` of ``level`` lie in the row of ``m`` root squares.

    Parameters
    ----------
    c : (k, 2) int
    level : int
    m : int

    Returns
    -------
    (k,) bool
    """
    return (c[:, 0] >= 0) & (c[:, 0] < (m << level)) & (c[:, 1] >= 0) & (c[:, 1] < (1 << level))


def _packable(level, m):
    """Cells of ``level`` in a row of ``m`` roots fit one int64 key ``x << (level+1) | y``."""
    return 2 * level + 2 + int(m).bit_length() <= 62


class CellIndex:
    """The sorted set of distinct cells of one level; ``find`` gives positions or -1.

    One packed int64 key per cell (sort-based, see :mod:`ndtree._keys`) when the
    level allows, else the exact row hashing of :class:`ndtree._rows.RowIndex`.
    ``cells`` holds the distinct cells in key order.

    Parameters
    ----------
    cells : (k, 2) int
        Cells of ``level`` (repeats allowed).
    level : int
    m : int
        Number of root squares.
    counts : bool
        Keep each distinct cell's multiplicity (``counts``).
    first : bool
        Keep the input row of each distinct cell (``first``).
    """

    def __init__(self, cells, level, m, counts=False, first=False):
        c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        self.level, self.m = level, m
        self.packed = _packable(level, m)
        self.counts = None
        self.first = None             # with ``first=True``: input row of each distinct cell
        if self.packed:
            yb = level + 1
            res = _unique((c[:, 0] << yb) | c[:, 1], return_index=first, return_counts=counts)
            res = res if isinstance(res, tuple) else (res,)
            self.keys = res[0]
            if first:
                self.first = res[1]
            if counts:
                self.counts = res[-1]
            self.cells = np.stack([self.keys >> yb, self.keys & ((1 << yb) - 1)], axis=1)
        else:
            if len(c):
                order, starts, cnt = group_rows(c)
                u = c[order[starts]]
                o = np.lexsort((u[:, 1], u[:, 0]))
                self.cells, cnt = u[o], cnt[o]
                if first:
                    self.first = order[starts][o]
            else:
                self.cells, cnt = c, np.zeros(0, dtype=np.int64)
                self.first = np.zeros(0, dtype=np.int64)
            self.counts = cnt if counts else None
            self.index = RowIndex(self.cells)

    def __len__(self):
        return len(self.cells)

    def find(self, q):
        q = np.asarray(q, dtype=np.int64).reshape(-1, 2)
        if not len(self.cells) or not len(q):
            return np.full(len(q), -1, dtype=np.int64)
        ok = in_row(q, self.level, self.m)
        if not self.packed:
            return np.where(ok, self.index.find(q), -1)
        k = np.where(ok, (q[:, 0] << (self.level + 1)) | q[:, 1], -1)
        pos = np.minimum(np.searchsorted(self.keys, k), len(self.keys) - 1)
        return np.where(ok & (self.keys[pos] == k), pos, -1)


def cells_union(level, m, *parts):
    """Distinct cells of ``level`` among the arrays ``parts`` (key order).

    Parameters
    ----------
    level : int
    m : int
        Number of root squares.
    *parts : (k_i, 2) int arrays

    Returns
    -------
    (u, 2) int64
        The distinct cells, in :class:`CellIndex`'s key order.
    """
    c = np.concatenate([np.asarray(p, dtype=np.int64).reshape(-1, 2) for p in parts])
    return CellIndex(c, level, m).cells


def z_order(anchor, level, m):
    """Permutation sorting cells (any levels) by the Z order of their lowest corner
    (ties, which nested cells cannot have among leaves, by level); x-major order
    where the finest grid needs more than 31 bits.

    Parameters
    ----------
    anchor : (k, 2) int
        The cells' anchors at their levels.
    level : (k,) int
    m : int
        Number of root squares.

    Returns
    -------
    (k,) int64
        The permutation.
    """
    if not len(anchor):
        return np.zeros(0, dtype=np.int64)
    D = int(level.max())
    X = anchor[:, 0] << (D - level)
    Y = anchor[:, 1] << (D - level)
    if D + int(m).bit_length() <= 31:
        return _argsort(dilate(X, 2) | (dilate(Y, 2) << 1))
    return np.lexsort((Y, X))
