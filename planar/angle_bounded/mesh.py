"""The tile mesh of step 4 of :mod:`planar.angle_bounded` (Section 3.2, Fig. 6):
every leaf of the separated tree replaced by the tile of its corner configuration,
with grid vertices shared exactly through integer keys.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ndtree import _memory, _threads
from ndtree._keys import argsort as _argsort, dilate, dilated_add, ranges as _ranges, undilate, unique as _unique
from ndtree._rows import RowIndex, group_rows

from . import tiles as _tiles
from .cells import NEIGHBOURS
from .tree import SeparatedTree

__all__ = ["Mesh", "tile_mesh", "corner_bits", "leaf_tris", "id_dtype", "LEAF_PIECE"]


#: Grid resolution needed by the vertices: leaf corners and quarter points live two
#: levels below a leaf; float64 must resolve them in the rotated frame.
_SUB = 2


def corner_bits(tree: SeparatedTree):
    """Which corners of each leaf touch a smaller leaf (the tiles' corner bits).

    Corner k of a leaf (c0=(0,0), c1=(1,0), c2=(1,1), c3=(0,1)) touches a smaller
    leaf when one of the same-size cells around it is split; the leaf's tile then
    has a quarter point next to that corner (:mod:`planar.angle_bounded.tiles`).

    Found from the split cells' side: each looks up its eight same-size
    neighbours among the leaves and marks the corners it touches (a third as
    many lookups as the leaves asking about their neighbours: a quadtree has
    about a third as many split cells as leaves).

    Parameters
    ----------
    tree : SeparatedTree
        The balanced tree; reads ``leaf_anchor``, ``leaf_level``, ``leaf_index``
        and ``split``.

    Returns
    -------
    (L, 4) bool
        One row per leaf (``L = len(tree.leaf_level)``), column k for corner c_k;
        the tile configuration of a leaf is ``sum(bit_k << k)``.
    """
    a, lv = tree.leaf_anchor, tree.leaf_level
    out = np.zeros((len(a), 4), dtype=bool)
    corners = [(0, 0), (1, 0), (1, 1), (0, 1)]
    # the corners of a leaf that a split neighbour at offset (dx, dy) touches: those
    # with dx in {-1, 0} (cx = 0) or {0, 1} (cx = 1), and likewise dy
    touched = [[k for k, (cx, cy) in enumerate(corners)
                if dx in ((-1, 0) if cx == 0 else (0, 1)) and dy in ((-1, 0) if cy == 0 else (0, 1))]
               for dx, dy in NEIGHBOURS]

    def piece(task):              # on threads (ndtree._threads): rows set to True only
        level, r0 = task
        ix = tree.leaf_index[level]          # the leaves of the level: anchor -> leaf id
        sp = tree.split[level][r0:r0 + _CORNER_PIECE]
        for (dx, dy), ks in zip(NEIGHBOURS, touched):
            pos = ix.find(sp - np.array([dx, dy]))
            leaf = np.take(ix.first, pos[pos >= 0])
            for k in ks:
                out[leaf, k] = True

    # pieces of the split cells of every level with leaves (balanced over threads)
    tasks = [(lvl, r0) for lvl in np.unique(lv).tolist() if lvl < len(tree.split) and lvl in tree.leaf_index
             for r0 in range(0, len(tree.split[lvl]), _CORNER_PIECE)]
    _threads.run(piece, tasks, work=len(a))
    return out


#: split cells per piece of :func:`corner_bits` (small temporaries, reused)
_CORNER_PIECE = 1 << 15


class _VertexKeys:
    """Exact int64 keys of grid vertices ``0 <= X <= m 2^D``, ``0 <= Y <= 2^D``:
    Z order (interleaved bits) when both fit 31 bits -- vertex ids then follow the
    plane, which keeps every later gather local -- else ``X << (D+1) | Y``, else
    rows (``mode == "rows"``, deep trees only)."""

    def __init__(self, D, m):
        self.D, self.m = D, m
        self.ybits = D + 1
        xb = D + 1 + int(m).bit_length()
        self.mode = "z" if xb <= 31 else ("xy" if xb + self.ybits <= 62 else "rows")

    def encode(self, X, Y):
        if self.mode == "z":
            return dilate(X, 2) | (dilate(Y, 2) << 1)
        return (X << self.ybits) | Y

    def decode(self, k):
        if self.mode == "z":
            return np.stack([undilate(k, 2), undilate(k >> 1, 2)], axis=1)
        return np.stack([k >> self.ybits, k & ((1 << self.ybits) - 1)], axis=1)

    def valid(self, X, Y):
        return (X >= 0) & (Y >= 0) & (X <= (self.m << self.D)) & (Y <= (1 << self.D))


class _VertexIndex:
    """Exact lookup of grid vertices ``(X, Y)`` at the mesh's key level, through
    the sorted keys of :class:`_VertexKeys` (row hashing for ``mode == "rows"``)."""

    def __init__(self, rows, codec):
        self.codec = codec
        self.ids = None                 # position in ``keys`` -> row, when rows are not in key order
        if codec.mode != "rows":
            self.keys = codec.encode(rows[:, 0], rows[:, 1])
            if len(self.keys) > 1 and np.any(self.keys[1:] < self.keys[:-1]):
                self.ids = _argsort(self.keys)
                self.keys = self.keys[self.ids]
        else:
            self.index = RowIndex(rows)

    def find(self, X, Y):
        X = np.asarray(X, dtype=np.int64)
        Y = np.asarray(Y, dtype=np.int64)
        if self.codec.mode == "rows":
            return self.index.find(np.stack([X.ravel(), Y.ravel()], axis=1)).reshape(X.shape)
        ok = self.codec.valid(X, Y)
        q = np.where(ok, self.codec.encode(X, Y), -1)
        pos = np.searchsorted(self.keys, q)
        pos = np.minimum(pos, len(self.keys) - 1)
        hit = ok & (self.keys[pos] == q)
        return np.where(hit, pos if self.ids is None else self.ids[pos], -1)


def _sorted_unique_rows(K):
    """``(unique rows sorted, inverse)`` for int64 rows (X, Y) too wide to pack."""
    order, starts, counts = group_rows(K)
    uid = np.empty(len(K), dtype=np.int64)
    uid[order] = np.repeat(np.arange(len(starts)), counts)
    u = K[order[starts]]
    # group_rows groups by hash; sort the groups lexicographically for determinism
    o = np.lexsort((u[:, 1], u[:, 0]))
    rank = np.empty(len(o), dtype=np.int64)
    rank[o] = np.arange(len(o))
    return u[o], rank[uid]


class Mesh:
    """Tile mesh in grid units: ``coords (V, 2)`` (grid vertices first -- in key
    order (:class:`_VertexKeys`), except that with Z-order keys those on the row's
    top and right edges come last -- then each leaf's interior vertices), ``tris (T, 3)`` counter-clockwise;
    per leaf the first id and number of its interior vertices (``leaf_interior``,
    ``leaf_nint``), of its triangles (``leaf_tri``, ``leaf_ntri``) and of its
    tile's grid vertices in ``grid_ids`` (``leaf_grid``, ``leaf_ngrid``);
    ``key_index``: ``(lookup of grid vertices by integer position, key level)``."""

    def __init__(self, coords, tris, keys, leaf_interior, leaf_nint, tris_buffer=None):
        self.leaf_interior = leaf_interior      # id of each leaf's first interior vertex
        self.leaf_nint = leaf_nint              # number of interior vertices of each leaf
        self.coords = coords
        self._pending = None                    # the triangles' writer (tile_mesh), if still running
        self.tris = tris
        self._tris_buffer = tris_buffer         # int64 (T, 3) whose first half holds int32 ``tris``
        self._keys = keys                       # (grid rows by vertex id or a function giving them, codec, key level)

    @property
    def tris(self):
        """(T, 3) vertex ids; waits for :func:`tile_mesh`'s writer where it still runs."""
        if self._pending is not None:
            self._pending.wait()
            self._pending = None
        return self._tris

    @tris.setter
    def tris(self, T):
        if self._pending is not None:
            self._pending.wait()
            self._pending = None
        self._tris = T

    def begin_output(self, low):
        """Start :meth:`tris_intp` on a thread of its own (:class:`ndtree._threads.Background`):
        its first step writes only the buffer's second half, which holds no int32
        entry, so readers of ``tris`` keep the tile mesh's ids until
        :meth:`tris_intp` is called (which then takes what is left of that step
        on all threads).  ``low`` (int array): the output id of each id below
        ``len(low)``, applied as the entries are widened."""
        T = self.tris
        buf = self._tris_buffer
        self._low = low
        if T.dtype == np.intp or buf is None or T.base is None or buf.ctypes.data != T.ctypes.data:
            return                                  # (renumbered by tris_intp, in place)
        src, dst = T.reshape(-1), buf.reshape(-1)
        b = len(src)
        if b > 1:
            a = (b + 1) // 2
            self._widened = b
            self._pieces = _threads.Pieces(lambda j0: self._widen_piece(src, dst, j0, b, low),
                                           range(a, b, _WIDEN_PIECE))
            self._widening = _threads.Background(self._pieces.drain)

    @property
    def output_begun(self):
        """True from :meth:`begin_output` until :meth:`tris_intp`: the renumbering of
        the triangles to output ids has started."""
        return getattr(self, "_low", None) is not None

    @staticmethod
    def _widen_piece(src, dst, j0, b, low):
        """``dst[j0:j1] = src[j0:j1]`` (``j1 = min(b, j0 + _WIDEN_PIECE)``; int32 to
        int64, ``dst`` past ``src``'s entries or the same array), ids below
        ``len(low)`` replaced by ``low``."""
        d = dst[j0:min(b, j0 + _WIDEN_PIECE)]
        np.copyto(d, src[j0:j0 + len(d)])
        if low is not None:
            # (ufuncs, a gather and a masked copy: numpy releases the GIL in each,
            # so the caller's thread runs meanwhile)
            k = len(low)
            np.copyto(d, np.take(low, np.minimum(d, k - 1)), where=d < k)

    @classmethod
    def _widen(cls, src, dst, a, b, low):
        """:meth:`_widen_piece` over ``[a, b)``, in pieces on threads."""
        _threads.run(lambda j0: cls._widen_piece(src, dst, j0, b, low), range(a, b, _WIDEN_PIECE), work=b - a)

    def tris_intp(self, low=None):
        """``tris`` as ``intp`` (the output's dtype), ids below ``len(low)`` replaced
        by ``low`` (optional; the one given to :meth:`begin_output` if it ran).

        The tile mesh keeps int32 ids (fewer than 2^30 vertices,
        :func:`id_dtype`) in the first half of an int64 buffer, and this widens
        them in place, from the end: int64 entries ``[a, b)`` with ``a = ceil(b / 2)``
        cover int32 entries ``[2a, 2b)``, at or past ``b``, so they never
        overwrite an entry not yet read; each such range is converted in pieces
        on threads.  The first range is the buffer's second half, which
        :meth:`begin_output` fills while the local optimisation still reads the
        int32 ids, off the critical path (at the cost of a higher peak than
        widening after it)."""
        widening = getattr(self, "_widening", None)
        if widening is not None:
            low = self._low
            # what the background thread has not taken yet, on every thread
            _threads.run(lambda _: self._pieces.drain(), range(_threads.threads()))
            widening.wait()
            self._widening = self._pieces = None
            b = (self._widened + 1) // 2            # the first range is done
        else:
            low = getattr(self, "_low", None) if low is None else low
            b = None
        self._low = None
        T = self.tris
        buf = self._tris_buffer
        if T.dtype == np.intp or buf is None or T.base is None or buf.ctypes.data != T.ctypes.data:
            T = T if T.dtype == np.intp else T.astype(np.intp)
            if low is not None:
                flat = T.reshape(-1)
                self._widen(flat, flat, 0, len(flat), low)       # (in place: same entries)
            self.tris, self._tris_buffer = T, None
            return T
        src, dst = T.reshape(-1), buf.reshape(-1)
        if b is None:
            _memory.trim()          # the work arrays' pages back first: the second half reuses them
            b = len(src)
        while b > 1:
            a = (b + 1) // 2
            self._widen(src, dst, a, b, low)
            b = a
        if b:
            v = int(src[0])                      # (its int64 covers int32 entries 0 and 1)
            dst[0] = low[v] if low is not None and v < len(low) else v
        self.tris, self._tris_buffer = buf, None
        return buf

    @property
    def key_index(self):
        rows, codec, D = self._keys
        return _VertexIndex(rows() if callable(rows) else rows, codec), D

    def star_leaves(self, v):
        """The leaves whose closed squares hold vertices ``v`` (distinct, ascending):
        an interior vertex's own leaf; for a grid vertex the leaves holding the four
        finest cells around it, found among the leaves' Z keys.  None unless the
        mesh has Z-order keys (:func:`_grid_ids_z`)."""
        rows, codec, D = self._keys
        if codec.mode != "z" or not hasattr(rows, "leaf_key"):
            return None
        v = np.asarray(v, dtype=np.int64)
        if not hasattr(self, "_int_order"):
            self._int_order = _argsort(self.leaf_interior)
            self._int_sorted = self.leaf_interior[self._int_order]
        inner = v >= self.nb
        vi = v[inner]
        parts = [self._int_order[np.searchsorted(self._int_sorted, vi, side="right") - 1]]
        XY = codec.decode(rows.allkeys[v[~inner]])
        W, H = codec.m << D, 1 << D
        for dx, dy in ((0, 0), (-1, 0), (0, -1), (-1, -1)):
            X, Y = XY[:, 0] + dx, XY[:, 1] + dy
            ok = (X >= 0) & (Y >= 0) & (X < W) & (Y < H)
            parts.append(np.searchsorted(rows.leaf_key, codec.encode(X[ok], Y[ok]), side="right") - 1)
        return _unique(np.concatenate(parts))


#: entries per piece when :meth:`Mesh.tris_intp` widens the triangles in place
_WIDEN_PIECE = 1 << 18


def id_dtype(n_ids):
    """The dtype of vertex ids: int32 for fewer than 2^30 vertices (half the memory
    of int64 ids; flat coordinate indices ``2 id + 1`` fit too), else int64.

    Parameters
    ----------
    n_ids : int
        Number of vertices.

    Returns
    -------
    type
        ``np.int32`` or ``np.int64``.
    """
    return np.int32 if n_ids < 2 ** 30 else np.int64


#: leaves per piece of the other references' search in :func:`_grid_ids_z`
_OTHER_PIECE = 1 << 14


def _grid_ids_z(tree, groups, tiles, g0s, nkey, codec, D, n_interior):
    """Grid-vertex ids for Z-order keys without sorting them: each vertex belongs
    to the leaf that holds it as a half-open square (the mesh is conforming, so
    it is a vertex of that leaf's tile), except those on the row's top and right
    edges.  A leaf's own vertices (quarter-grid offsets ``q`` below 4) have Z keys
    ``(Z(a) << 4 | Z(q)) << 2 shift`` for anchor ``a``: inside the leaf's Z range
    and increasing with ``Z(q)``, so listed leaf by leaf in the tree's Z order
    they are already sorted and their ids are their positions.  The other
    references (offset ``4 d + r`` with ``d`` in {0, 1}^2 not zero) have keys
    ``(Z(a + d) << 4 | Z(r)) << 2 shift`` and are found by one search among those
    keys, or among the few edge vertices.  (Only per-leaf Z keys are dilated.)

    Returns ``(nb, uid, coords, rows)``: the number of grid vertices, the id of
    each tile's grid vertex (the layout of :func:`tile_mesh`'s pass 1), the
    coordinate array (grid vertices filled in, ``n_interior`` rows left after
    them), and a function giving the grid vertices' integer coordinates as rows."""
    z = _ZGrid(tree, D)
    ekeys = z.edge_keys(groups, tiles)
    own = _owned_offsets(z, groups, tiles, len(tree.leaf_anchor))
    N1 = int(own.count.sum())
    nb = N1 + len(ekeys)
    coords = np.empty((nb + n_interior, 2))
    allkeys = np.empty(nb, dtype=np.int64)      # keys by id: the owned ones, then the edge ones
    uid = np.empty(nkey, dtype=id_dtype(nkey + n_interior))       # (nb <= nkey)
    for (cfg, rows), g0 in zip(groups, g0s):
        pos = own.pos[cfg]
        uid[g0:g0 + len(rows) * len(tiles[cfg].grid)].reshape(len(rows), -1)[:, pos] = \
            own.start[rows][:, None] + np.arange(len(pos))
    _write_owned(z, tree, tiles, own, allkeys[:N1], coords)
    coords[N1:nb] = np.ldexp(codec.decode(ekeys).astype(np.float64), -D)
    allkeys[N1:] = ekeys
    _other_ids(z, groups, g0s, tiles, own, ekeys, allkeys, uid)
    rows_fn = lambda: codec.decode(allkeys)       # noqa: E731
    rows_fn.allkeys, rows_fn.leaf_key = allkeys, z.leaf_key
    return nb, uid, coords, rows_fn


class _ZGrid:
    """Z keys of the quarter-grid offsets of the leaves of ``tree`` at key level
    ``D`` (:func:`_grid_ids_z`): the dilated anchors ``zx, zy`` (and of ``a + 1``),
    each leaf's key shift and its own lowest key ``leaf_key`` (ascending: the leaves
    are in Z order), and which leaves touch the row's top and right edges."""

    def __init__(self, tree, D):
        a, lv, m = tree.leaf_anchor, tree.leaf_level, tree.m
        self.shift2 = 2 * (D - _SUB - lv)
        # (the two axes on threads; ``a + 1`` by a dilated add, three operations)
        zx0, zy0 = _threads.run(lambda k: dilate(a[:, k], 2), (0, 1), work=2 * len(a))
        self.zx = [zx0, dilated_add(zx0, np.int64(1), 2)]
        self.zy = [zy0 << 1, dilated_add(zy0, np.int64(1), 2) << 1]
        self.top_leaf = a[:, 1] + 1 == np.left_shift(1, lv)
        self.right_leaf = a[:, 0] + 1 == m << lv
        self.leaf_key = ((self.zx[0] | self.zy[0]) << 4) << self.shift2

    @staticmethod
    def zq(q):
        """Z keys of quarter-grid offsets ``q (k, 2)`` below 4."""
        return dilate(q[:, 0], 2) | (dilate(q[:, 1], 2) << 1)

    def keys(self, rows, q):
        """Z keys of the offsets ``q (k, 2)`` (quarter grid, 0..4) of leaves ``rows``."""
        out = np.empty((len(rows), len(q)), dtype=np.int64)
        d, r = q >> 2, q & 3
        low = self.zq(r)
        for dx, dy in {(int(x), int(y)) for x, y in d}:
            cols = np.flatnonzero((d[:, 0] == dx) & (d[:, 1] == dy))
            za = (self.zx[dx][rows] | self.zy[dy][rows]) << 4
            out[:, cols] = (za[:, None] | low[cols][None]) << self.shift2[rows][:, None]
        return out

    def edge_keys(self, groups, tiles):
        """The distinct keys of the vertices on the row's top and right edges
        (nobody's own)."""
        top_leaf, right_leaf = self.top_leaf, self.right_leaf
        edge = []
        for cfg, rows in groups:
            q = tiles[cfg].grid
            sel = rows[top_leaf[rows] | right_leaf[rows]]
            if len(sel):
                on = ((q[None, :, 1] == 4) & top_leaf[sel][:, None]) | ((q[None, :, 0] == 4) & right_leaf[sel][:, None])
                edge.append(self.keys(sel, q)[on])
        return _unique(np.concatenate(edge)) if edge else np.zeros(0, dtype=np.int64)


class _Owned(NamedTuple):
    """The leaves' own grid vertices (:func:`_grid_ids_z`): per configuration the
    tile's owned offsets in Z order (``pos``); per leaf their number, its first id,
    and its configuration."""

    pos: dict
    count: np.ndarray
    start: np.ndarray
    cfg_of: np.ndarray


def _owned_offsets(z, groups, tiles, n_leaves):
    """:class:`_Owned` of the leaves."""
    own_pos, n_own = {}, np.zeros(n_leaves, dtype=np.int64)
    cfg_of = np.empty(n_leaves, dtype=np.int64)
    for cfg, rows in groups:
        q = tiles[cfg].grid
        pos = np.flatnonzero((q[:, 0] < 4) & (q[:, 1] < 4))
        own_pos[cfg] = pos[np.argsort(z.zq(q[pos]))]
        n_own[rows] = len(pos)
        cfg_of[rows] = cfg
    return _Owned(pos=own_pos, count=n_own, start=np.cumsum(n_own) - n_own, cfg_of=cfg_of)


def _write_owned(z, tree, tiles, own, okeys, coords):
    """The owned vertices' keys (``okeys``, in id order) and coordinates, by chunks
    of leaves in Z order: each chunk's writes stay in one small window of the id
    range (cache-local scatters), on threads (disjoint id ranges)."""
    a, lv = tree.leaf_anchor, tree.leaf_level
    scale = np.ldexp(1.0, -lv)
    ostart, n_own, shift2, leaf_key = own.start, own.count, z.shift2, z.leaf_key
    # per (config, rank of an owned offset): the offset and its Z key
    n_tab = max(len(p) for p in own.pos.values())
    QX, QY, ZQ = (np.zeros((16, n_tab), dtype=np.int64) for _ in range(3))
    for cfg, pos in own.pos.items():
        q = tiles[cfg].grid[pos]
        QX[cfg, :len(pos)], QY[cfg, :len(pos)], ZQ[cfg, :len(pos)] = q[:, 0], q[:, 1], z.zq(q)
    QX, QY, ZQ = QX.ravel(), QY.ravel(), ZQ.ravel()
    cfg_tab = own.cfg_of * n_tab                         # each leaf's row in the flat tables
    # (contiguous: np.take from a strided column would copy the whole column each call)
    ax, ay = np.ascontiguousarray(a[:, 0]), np.ascontiguousarray(a[:, 1])

    def own_chunk(l0, l1):
        """Owned vertices of leaves ``l0 .. l1`` (ids ``ostart[l0] ..``, contiguous):
        keys and coordinates written as slices, slot by slot."""
        s0, s1 = int(ostart[l0]), int(ostart[l1 - 1] + n_own[l1 - 1])
        lf = np.repeat(np.arange(l0, l1), n_own[l0:l1])
        # (config, rank) flat into the tables: 1-D gathers, not 2-D fancy indexing
        slot = np.take(cfg_tab, lf) + (np.arange(s0, s1) - np.take(ostart, lf))
        okeys[s0:s1] = np.take(leaf_key, lf) | (np.take(ZQ, slot) << np.take(shift2, lf))
        sc = np.take(scale, lf)
        coords[s0:s1, 0] = (np.take(ax, lf) + np.take(QX, slot) / 4.0) * sc
        coords[s0:s1, 1] = (np.take(ay, lf) + np.take(QY, slot) / 4.0) * sc

    N1 = len(okeys)
    _threads.run(lambda l0: own_chunk(l0, min(len(a), l0 + (1 << 14))), range(0, len(a), 1 << 14), work=N1)
    if N1 > 1 and np.any(okeys[1:] <= okeys[:-1]):  # pragma: no cover - see _grid_ids_z
        raise RuntimeError("internal error: owned grid vertices are not in Z order")


def _other_ids(z, groups, g0s, tiles, own, ekeys, allkeys, uid):
    """The ids of the other references (``uid``, in place): the owner is the leaf
    whose Z range holds the key (one search among the leaves' keys, a table ten
    times smaller than the vertices'), and the id is the owner's first id plus the
    rank of the offset among its own; edge vertices are searched among ``ekeys``."""
    ostart, shift2, leaf_key, cfg_of = own.start, z.shift2, z.leaf_key, own.cfg_of
    top_leaf, right_leaf = z.top_leaf, z.right_leaf
    N1 = len(allkeys) - len(ekeys)
    rank_tab = np.full((16, 16), -1, dtype=np.int64)       # (config, Z of an owned offset) -> rank
    for cfg, rows in groups:
        rank_tab[cfg, z.zq(tiles[cfg].grid[own.pos[cfg]])] = np.arange(len(own.pos[cfg]))
    rank_tab = rank_tab.ravel()                            # (flat: row config << 4)
    for (cfg, rows), g0 in zip(groups, g0s):
        q = tiles[cfg].grid
        other = np.setdiff1d(np.arange(len(q)), own.pos[cfg])
        if not len(other):
            continue
        other = other[np.argsort(z.zq(q[other]))]
        qo = q[other]
        top_col, right_col = qo[:, 1] == 4, qo[:, 0] == 4
        ug = uid[g0:g0 + len(rows) * len(q)].reshape(len(rows), -1)

        def search(r0, rows=rows, qo=qo, top_col=top_col, right_col=right_col, ug=ug, other=other):
            """Leaves ``rows[r0:]`` (a cache-sized piece, on threads): the ids of their
            other references; False if one has no owner."""
            rr = rows[r0:r0 + _OTHER_PIECE]
            k = z.keys(rr, qo)
            kf = k.reshape(-1)    # row by row: a leaf's neighbours are near in Z order
            o = np.searchsorted(leaf_key, kf, side="right") - 1
            zr = np.minimum((kf - np.take(leaf_key, o)) >> np.take(shift2, o), 15)   # (row-edge keys: any)
            ids = (np.take(ostart, o) + np.take(rank_tab, (np.take(cfg_of, o) << 4) | zr)).reshape(k.shape)
            on = (top_col[None] & top_leaf[rr][:, None]) | (right_col[None] & right_leaf[rr][:, None])
            if on.any():
                ids[on] = N1 + np.searchsorted(ekeys, k[on])
            blk = ug[r0:r0 + len(rr)]
            for j, col in enumerate(other.tolist()):      # (strided copies, no 2-D fancy indexing)
                blk[:, col] = ids[:, j]
            return np.array_equal(np.take(allkeys, np.minimum(ids, len(allkeys) - 1)), k)

        if not all(_threads.run(search, range(0, len(rows), _OTHER_PIECE), work=len(rows) * len(qo))):
            raise RuntimeError("internal error: a tile's grid vertex has no owner")  # pragma: no cover


def tile_mesh(tree: SeparatedTree, tiles=None):
    """Replace every leaf by the tile of its corner configuration (step 4).

    Boundary vertices of tiles (corners, midpoints, quarter points) are identified
    exactly by integer coordinates on the grid two levels below the deepest leaf;
    interior tile vertices belong to one leaf each.  With Z-order keys each grid
    vertex is owned by the leaf holding it as a half-open square, and the owned
    ones come out sorted, so only the other references are searched
    (:func:`_grid_ids_z`); deeper trees sort all keys.  Leaves are handled per
    configuration (16 groups), each group by broadcasting its tile over its leaves
    (in the tree's Z order, which keeps the lookups cache-friendly) and writing
    contiguous runs.

    Parameters
    ----------
    tree : SeparatedTree
        The balanced tree (:func:`~planar.angle_bounded.tree.separated_tree`).
    tiles : sequence of tiles, optional
        The 16 tiles by corner configuration (default :data:`planar.angle_bounded.tiles.TILES`).

    Returns
    -------
    Mesh
        In grid units; its triangles are written on a thread of their own (reading
        ``mesh.tris`` waits for them).

    Raises
    ------
    MemoryError
        When the mesh's predicted peak (56 bytes per triangle) exceeds the memory
        available (:func:`ndtree._memory.ensure_fits`).

    References
    ----------
    Section 3.2 and Fig. 6 (the tiles of the angle-bounded quadtree).
    """
    tiles = _tiles.TILES if tiles is None else tiles
    a = tree.leaf_anchor
    D = tree.depth + _SUB
    bits = corner_bits(tree)
    config = bits[:, 0] * 1 + bits[:, 1] * 2 + bits[:, 2] * 4 + bits[:, 3] * 8
    groups = [(cfg, np.flatnonzero(config == cfg)) for cfg in range(16)]
    groups = [(cfg, rows) for cfg, rows in groups if len(rows)]
    codec = _VertexKeys(D, tree.m)
    # each group writes one contiguous run of keys, interior vertices and triangles
    # (its leaves in Z order); per leaf the start of its run pieces
    sizes = np.array([[len(rows) * len(tiles[cfg].grid), len(rows) * len(tiles[cfg].interior),
                       len(rows) * len(tiles[cfg].tris)] for cfg, rows in groups]).reshape(-1, 3)
    gstart = np.cumsum(sizes, axis=0) - sizes
    n_tri = int(sizes[:, 2].sum())
    # the peak per triangle: the triangles (24 bytes at the end, half of them widened
    # during the local optimisation), the vertices (about half as many), and the
    # warp's and the local optimisation's work arrays; 56 bytes leaves a margin
    _memory.ensure_fits(56 * n_tri, f"the tile mesh ({n_tri:.3g} triangles, {len(a):.3g} leaves)")
    # pass 1: grid-vertex keys of every tile, deduplicated exactly
    nkey = int(sizes[:, 0].sum())
    n_int = int(sizes[:, 1].sum())
    grid_ids = _grid_ids_z if codec.mode == "z" else _grid_ids_sorted
    nb, uid, coords, rows_fn = grid_ids(tree, groups, tiles, gstart[:, 0], nkey, codec, D, n_int)
    # pass 2: interior vertices and triangles (int32 ids in the first half of the
    # int64 output buffer while the vertices allow, see Mesh.tris_intp)
    idt = id_dtype(nb + n_int)
    tris_buf = np.empty((n_tri, 3), dtype=np.int64)
    tris = tris_buf if idt is np.int64 else tris_buf.reshape(-1).view(idt)[:3 * n_tri].reshape(n_tri, 3)
    writers, start_tab, size_tab, rank = _interior_and_writers(tree, groups, gstart, tiles, coords, uid, tris, nb)
    # each leaf's interior vertices, grid references and triangles: start and count
    # (table lookups by configuration: one scatter instead of six per group)
    cf = config.astype(np.intp)
    leaf_nint, leaf_ngrid, leaf_ntri = (np.take(size_tab[j], cf) for j in range(3))
    leaf_int, leaf_grid, leaf_tri = (np.take(start_tab[j], cf) + rank * n for j, n in
                                     enumerate((leaf_nint, leaf_ngrid, leaf_ntri)))
    del rank
    mesh = Mesh(coords, tris, (rows_fn, codec, D), leaf_int, leaf_nint, tris_buf)
    if all(size_tab[0, cfg] > 0 for cfg, _ in groups):
        # the leaves by their first interior vertex (Mesh.star_leaves): the groups'
        # runs in order, each in its leaves' order (no sort)
        mesh._int_order = np.concatenate([rows for _, rows in groups])
        mesh._int_sorted = np.take(leaf_int, mesh._int_order)
    # the triangles are written on a thread of their own: the warp needs only the
    # vertices, and reading ``mesh.tris`` waits for them
    mesh._pending = _threads.Background(lambda: [write(0, k) for write, k in writers])
    # the triangles' layout: per configuration, its leaves' triangles in one run
    mesh.tri_groups = [(rows, int(t0), len(tiles[cfg].tris)) for (cfg, rows), (_, _, t0) in zip(groups, gstart)]
    mesh.nb = nb
    mesh.leaf_tri, mesh.leaf_ntri = leaf_tri, leaf_ntri
    mesh.grid_ids, mesh.leaf_grid, mesh.leaf_ngrid = uid, leaf_grid, leaf_ngrid
    return mesh


def _grid_ids_sorted(tree, groups, tiles, g0s, nkey, codec, D, n_interior):
    """:func:`_grid_ids_z` for keys that are not Z order (deep trees): every tile's
    grid-vertex keys, deduplicated exactly by a sort (packed keys) or by row hashing
    (``codec.mode == "rows"``); the grid vertices' rows are returned as an array."""
    a, lv = tree.leaf_anchor, tree.leaf_level
    packed = codec.mode != "rows"
    K = np.empty(nkey, dtype=np.int64) if packed else np.empty((nkey, 2), dtype=np.int64)
    for (cfg, rows), g0 in zip(groups, g0s):
        qb = tiles[cfg].grid
        shift = (D - _SUB - lv[rows])[:, None]
        X = ((4 * a[rows, 0])[:, None] + qb[None, :, 0]) << shift
        Y = ((4 * a[rows, 1])[:, None] + qb[None, :, 1]) << shift
        if packed:
            K[g0:g0 + X.size] = codec.encode(X, Y).ravel()
        else:
            K[g0:g0 + X.size] = np.stack([X.ravel(), Y.ravel()], axis=1)
    if packed:
        u = _unique(K)
        uid = np.searchsorted(u, K)
        ukeys = codec.decode(u)
        del u
    else:
        ukeys, uid = _sorted_unique_rows(K)
    del K
    nb = len(ukeys)
    coords = np.empty((nb + n_interior, 2))
    coords[:nb] = np.ldexp(ukeys.astype(np.float64), -D)          # exact: integers < 2^53
    return nb, uid, coords, ukeys


def _interior_and_writers(tree, groups, gstart, tiles, coords, uid, tris, nb):
    """Pass 2 of :func:`tile_mesh`: each group's interior vertices written into
    ``coords`` (on threads), and its triangles' writer (run later, on a thread of
    its own).  Returns ``(writers, start_tab, size_tab, rank)``: per group the writer
    and its number of leaves; per configuration the runs' starts and the tile's
    sizes (interior, grid, triangles); per leaf its rank in its group."""
    a, lv = tree.leaf_anchor, tree.leaf_level
    start_tab, size_tab = np.zeros((3, 16), dtype=np.int64), np.zeros((3, 16), dtype=np.int64)
    rank = np.empty(len(a), dtype=np.int64)
    writers = []
    for (cfg, rows), (g0, i0, t0) in zip(groups, gstart):
        t = tiles[cfg]
        g, k, nt = len(t.grid), len(t.interior), len(t.tris)
        i0 += nb
        ci = coords[i0:i0 + len(rows) * k].reshape(len(rows), k, 2)      # written in place
        _write_interior(ci, a, rows, np.ldexp(1.0, -lv[rows]), t)
        writers.append((_triangle_writer(t, len(rows), i0, tris[t0:t0 + len(rows) * nt].reshape(-1),
                                         uid[g0:g0 + len(rows) * g]), len(rows)))
        start_tab[:, cfg] = i0, g0, t0
        size_tab[:, cfg] = k, g, nt
        rank[rows] = np.arange(len(rows))
    return writers, start_tab, size_tab, rank


def _write_interior(ci, a, rows, scale, t):
    """The interior vertices of tile ``t`` in the leaves ``rows`` (anchors ``a``,
    sides ``scale``) into ``ci (len(rows), k, 2)``, in pieces on threads."""
    def interior(r0):
        r1 = min(len(rows), r0 + (1 << 14))
        np.add(a[rows[r0:r1]][:, None, :], t.interior[None], out=ci[r0:r1])
        ci[r0:r1] *= scale[r0:r1, None, None]

    _threads.run(interior, range(0, len(rows), 1 << 14), work=len(rows) * len(t.interior) * 2)


def _triangle_writer(t, n_rows, i0, tg, ug):
    """The writer of the triangles ``tg`` (flat) of ``n_rows`` leaves with tile ``t``:
    ``blocks(r_lo, r_hi)`` writes leaves ``r_lo .. r_hi``.  Per block of leaves it
    lists their vertex ids (grid ids from ``ug``, interior ids from ``i0``), then the
    triangles by a 1-D take with a fixed flat pattern (all cache-resident, instead
    of ``np.take(ids, t.tris, axis=1)`` over the whole group)."""
    g, k, nt = len(t.grid), len(t.interior), len(t.tris)
    idt = tg.dtype
    B = min(n_rows, 4096)
    pattern = (np.arange(0, B * (g + k), g + k, dtype=np.int64)[:, None] + t.tris.ravel()[None]).ravel()
    local = np.arange(B * k, dtype=idt).reshape(-1, k)

    def blocks(r_lo, r_hi):
        ids = np.empty((B, g + k), dtype=idt)
        for r0 in range(r_lo, r_hi, B):
            b = min(B, r_hi - r0)
            ids[:b, :g] = ug[r0 * g:(r0 + b) * g].reshape(-1, g)
            np.add(local[:b], i0 + r0 * k, out=ids[:b, g:])        # interior ids of the block
            # (mode="clip": with the default mode numpy writes through a fresh buffer)
            np.take(ids.reshape(-1), pattern[:b * nt * 3], out=tg[r0 * nt * 3:(r0 + b) * nt * 3], mode="clip")

    return blocks


def leaf_tris(mesh, leaf):
    """Ids of the triangles of leaves ``leaf`` (each leaf's triangles are contiguous).

    Parameters
    ----------
    mesh : Mesh
    leaf : (k,) int
        Leaf ids.

    Returns
    -------
    (t,) int
        The triangle ids, leaf by leaf.
    """
    return _ranges(mesh.leaf_tri[leaf], mesh.leaf_ntri[leaf])


#: leaves per piece of :func:`violating_tris` (~90000 triangles, cache-sized)
LEAF_PIECE = 1 << 12
