"""Square boundaries of the planar quadtree (Section 2.1): grid vertices and slots.

:func:`square_vertices` and :func:`incidence_slots` describe each square's boundary
for the per-square minimum-length triangulation: which of its 4 side midpoints are
vertices (the neighbour across the side is smaller -- with the orthogonal balance
condition at most one extra vertex per side), one id per grid vertex shared by all
the squares around it, and where the input points sit, all decided from integer
tree coordinates.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ndtree import _threads
from ndtree._keys import dilate, morton_add, morton_axis_mask, unique

from .square_tree import SquareTree, grid_float

__all__ = ["leaf_slots", "incidence_slots", "square_vertices", "GridVertices", "SLOT_POS", "SLOT_SIDES",
           "N_SLOTS", "MORTON_DEPTH"]


# Boundary slots of a square, counter-clockwise from its lowest corner, in eighths of the
# side: corner i, then on side i a point before the midpoint, the midpoint, a point after it.
# Slot 4 i is corner i; 4 i + 2 the midpoint of side i; 4 i + 1 / 4 i + 3 an input point
# strictly between corner and midpoint (positions here are only for ordering).
N_SLOTS = 16
_C = np.array([[0, 0], [8, 0], [8, 8], [0, 8]])
SLOT_POS = np.array([_C[i] + (_C[(i + 1) % 4] - _C[i]) * j // 4 for i in range(4) for j in range(4)])
#: Bitmask of the sides (bit i = side i: bottom, right, top, left) each slot lies on.
SLOT_SIDES = np.array([(1 << i) | ((1 << ((i - 1) % 4)) if j == 0 else 0) for i in range(4) for j in range(4)],
                      dtype=np.int64)
#: Half-side positions of the grid slots in the 8-column layout (corner i, midpoint i).
_HALF8 = SLOT_POS[0::2] // 4


def _side_neighbour_split(st: SquareTree, leaves: np.ndarray) -> np.ndarray:
    """(q, 4) bool: the neighbour across side i has the leaf's size and is split, so
    side i's midpoint is a vertex (orthogonal balance: at most one per side)."""
    t = st.tree
    anc, lvl = t.leaf_anchor[leaves], t.leaf_level[leaves]
    out = np.zeros((len(leaves), 4), dtype=bool)
    steps = np.array([[0, -1], [1, 0], [0, 1], [-1, 0]])
    for level in np.unique(lvl):
        rows = np.flatnonzero(lvl == level)
        sset = t.split_levels[level] if level < len(t.split_levels) else None
        if sset is None or not len(sset):
            continue
        for i, s in enumerate(steps):
            nb = anc[rows] + s
            ok = np.all((nb >= 0) & (nb < (1 << int(level))), axis=1)
            if st.row_level is not None:
                # the row's top side borders the ignored part of the tree
                ok &= (nb[:, 1] >> max(int(level) - st.row_level, 0)) == 0
            hit = np.zeros(len(rows), dtype=bool)
            hit[ok] = sset.contains(nb[ok])
            out[rows, i] = hit
    return out


_XBITS = morton_axis_mask(2, 0)           # Morton key bits of x (odd positions below 63)
_YBITS = morton_axis_mask(2, 1)           # and of y (even positions)


def _morton(x, y):
    """Morton (Z-order) keys of coordinates below 2**31: ndtree's order of the leaves."""
    return (dilate(x, 2) << 1) | dilate(y, 2)


def _add_x(key, dx):
    """Morton key of ``(x + s, y)`` from that of ``(x, y)``, ``dx = dilate(s) << 1``."""
    return morton_add(key, dx, 2, 0)


def _add_y(key, dy):
    return morton_add(key, dy, 2, 1)


#: Deepest tree whose vertices :func:`square_vertices` names by Morton-order search
#: (fine coordinates up to 2**30, keys of 62 bits); deeper trees sort the grid keys.
MORTON_DEPTH = 30


@dataclass
class GridVertices:
    """The grid vertices of the squares (Section 2.1): corners, and side midpoints where
    the neighbour across is smaller (orthogonal balance: at most one per side).

    ``gid[r, 2 i]`` is corner i of square r, ``gid[r, 2 i + 1]`` the midpoint of side i
    or -1; equal positions get equal ids, ``offset .. offset + n_ids - 1``, and
    ``fill(out)`` writes their construction-frame coordinates (bitwise the tree's ``grid_to_float``,
    the values the points were classified against).  Every id is a vertex of some
    square unless the tree has leaves outside ``st.leaves``."""

    mids: np.ndarray
    gid: np.ndarray
    n_ids: int
    fill: object                 # fill(out (n_ids, 2)): write the coordinates

    @property
    def xy(self):
        out = np.empty((self.n_ids, 2))
        self.fill(out)
        return out


def square_vertices(st: SquareTree, offset: int = 0) -> GridVertices:
    """Grid vertex ids of the squares ``st.leaves`` (Section 2.1).

    The leaves tile the root square and come in Morton order, each covering one
    interval of Morton codes of the finest grid, so the leaf holding a grid point
    ``v`` (half-open: ``v + (eps, eps)`` inside) is a search among the leaves' first
    codes -- with queries that arrive nearly sorted, because neighbours are close
    in Morton order.  Vertex ``v`` is then named by that leaf ``B``: ``v`` is B's
    lowest corner, or (balance) the midpoint of B's left or bottom side; on the root's
    right and top sides no leaf lies beyond and the positions are named by a sort of
    those few.  A side's midpoint is a vertex when the neighbour across is smaller:
    the leaf beyond the right (top) side's lower (left) end is deeper, and for the
    left (bottom) side the leaf on the left (below) finds this square beyond its
    right (top) side being shallower.  Ids: the leaves' lowest corners, then the
    bottom midpoints, the left midpoints and the root-side positions.  Trees deeper
    than :data:`MORTON_DEPTH` sort the grid keys instead.

    Parameters
    ----------
    st : SquareTree
        The tree and the leaves to describe.
    offset : int
        The first id (the builders number the input points first).

    Returns
    -------
    GridVertices
        The midpoints that are vertices, the ids around each square, and the
        coordinates of every id.

    References
    ----------
    Eppstein, Section 2.1 (the balanced quadtree's squares and their vertices).
    """
    t = st.tree
    if t.depth > MORTON_DEPTH:
        return _square_vertices_sorted(st, offset)
    M = t.leaf_key                           # the build's sorted Morton keys
    F = t.leaf_anchor << (t.depth - t.leaf_level)[:, None]      # lowest corners, finest grid
    if M is None:
        M = _morton(F[:, 0], F[:, 1])
    if len(M) > 1 and not np.all(M[1:] > M[:-1]):               # pragma: no cover - ndtree sorts leaves
        return _square_vertices_sorted(st, offset)
    nb = _neighbours(st, M, F)
    mids = _midpoints(nb)
    names = _midpoint_names(nb, mids, t.n_leaves, offset)
    gid = _grid_ids(nb, mids, names, M, offset)
    bpos = _root_side_ids(nb, gid, names.base_bd, np.int64(1) << t.depth)
    N, n_b, n_l = t.n_leaves, names.n_b, names.n_l
    depth, anchor, lv_all = t.depth, t.leaf_anchor, t.leaf_level
    hb, hl = np.flatnonzero(names.has_b), np.flatnonzero(names.has_l)

    def fill(out):               # coordinates, in id order
        grid_float(t, anchor, lv_all, out=out[:N])
        half = np.concatenate([2 * anchor[hb] + np.array([1, 0]), 2 * anchor[hl] + np.array([0, 1])])
        grid_float(t, half, np.concatenate([lv_all[hb], lv_all[hl]]) + 1, out=out[N:N + n_b + n_l])
        grid_float(t, bpos, np.full(len(bpos), depth), out=out[N + n_b + n_l:])

    return GridVertices(mids, gid, names.base_bd - offset + len(bpos), fill)


def _locate(M, key):
    """The leaf holding each finest-grid point of Morton key ``key`` (half-open)."""
    return np.searchsorted(M, key, side="right") - 1


@dataclass
class _Neighbours:
    """The leaves around each square of :func:`square_vertices` (row r: leaf ``L[r]``
    of side ``S[r]`` in finest-grid units, lowest corner ``(X[r], Y[r])``): ``R``
    beyond the right side's lower end, ``U`` beyond the top side's left end, ``D``
    beyond the upper right corner, valid where ``okx`` / ``oky`` / ``okd`` (inside
    the root square), with their levels."""

    L: np.ndarray
    full_row: bool              # st.leaves is every leaf
    row_of: np.ndarray | None   # leaf -> row, -1 outside st.leaves (None when full_row)
    anc: np.ndarray             # (q, 2) leaf anchors
    X: np.ndarray
    Y: np.ndarray
    S: np.ndarray
    sh: np.ndarray              # depth - level
    okx: np.ndarray
    oky: np.ndarray
    okd: np.ndarray
    KR: np.ndarray              # Morton keys of (x + s, y) and (x, y + s)
    KU: np.ndarray
    R: np.ndarray
    U: np.ndarray
    D: np.ndarray
    in_row_U: np.ndarray        # U is one of st.leaves (the row's top borders the ignored tree)
    lv: np.ndarray              # int8 levels of L, R, U, D
    lvR: np.ndarray
    lvU: np.ndarray
    lvD: np.ndarray


def _neighbours(st: SquareTree, M: np.ndarray, F: np.ndarray) -> _Neighbours:
    """The :class:`_Neighbours` of ``st.leaves`` by Morton-order search among the
    leaves' first keys ``M`` (lowest corners ``F`` on the finest grid)."""
    t = st.tree
    depth = t.depth
    N = t.n_leaves
    L = st.leaves
    q = len(L)
    full_row = q == N
    lv_all = t.leaf_level
    sh_all = depth - lv_all
    W = np.int64(1) << depth
    if full_row:
        K, X, Y, sh = M, F[:, 0], F[:, 1], sh_all
    else:
        K = _morton(F[L, 0], F[L, 1])
        X, Y, sh = F[L, 0], F[L, 1], sh_all[L]
    S = np.int64(1) << sh
    okx, oky = X + S < W, Y + S < W
    okd = okx & oky
    one = np.int64(1)
    KR = _add_x(K, one << (2 * sh + 1))                         # (x + s, y): beyond the right side
    KU = _add_y(K, one << (2 * sh))                             # (x, y + s): beyond the top
    KD = (KR & _XBITS) | (KU & _YBITS)                          # (x + s, y + s)
    locate = functools.partial(_locate, M)
    R, D = _threads.run(locate, [KR, KD], work=2 * len(KR))     # garbage where not ok (masked)
    # Morton order visits the children (x, y) of a cell as (0, 0), (0, 1), (1, 0), (1, 1)
    # and the first leaf below a cell holds its lowest corner: a bottom child's upper
    # sibling starts right after it, so its first leaf holds (x, y + s)
    U = L + 1
    top = np.flatnonzero(t.leaf_anchor[:, 1] & 1 if full_row else t.leaf_anchor[L, 1] & 1)
    U[top] = locate(KU[top])
    if full_row:
        row_of = None
        in_row_U = np.ones(q, dtype=bool)
    else:
        row_of = np.full(N, -1, dtype=np.intp)
        row_of[L] = np.arange(q)
        in_row_U = np.take(row_of, U) >= 0                      # the row's top borders the ignored tree
    lv8 = lv_all.astype(np.int8)                                # levels <= 53: small gathers
    lv = lv8 if full_row else lv8[L]
    lvR, lvU, lvD = np.take(lv8, R), np.take(lv8, U), np.take(lv8, D)
    anc = t.leaf_anchor if full_row else t.leaf_anchor[L]
    return _Neighbours(L, full_row, row_of, anc, X, Y, S, sh, okx, oky, okd, KR, KU, R, U, D, in_row_U,
                       lv, lvR, lvU, lvD)


def _midpoints(nb: _Neighbours) -> np.ndarray:
    """``(q, 4)`` bool: side i's midpoint is a vertex (the neighbour across is smaller)."""
    mids = np.zeros((len(nb.L), 4), dtype=bool)
    mids[:, 1] = nb.okx & (nb.lvR > nb.lv)
    mids[:, 2] = nb.oky & (nb.lvU > nb.lv) & nb.in_row_U
    a = np.take(nb.R, np.flatnonzero(nb.okx & (nb.lvR < nb.lv)))            # a smaller leaf left of R[a]
    mids[a if nb.full_row else nb.row_of[a], 3] = True
    a = np.take(nb.U, np.flatnonzero(nb.oky & (nb.lvU < nb.lv) & nb.in_row_U))  # a smaller leaf below U[a]
    mids[a if nb.full_row else nb.row_of[a], 0] = True
    return mids


@dataclass
class _MidpointNames:
    """How the corners beyond each square are named when they are not a leaf's lowest
    corner (rows ``r_mid``, ``u_mid``: on R's left / U's bottom side; ``d_lmid``,
    ``d_bmid``: on D's left / bottom side), which leaves' bottom / left midpoints are
    vertices, and the ids of those (``rank_b``, ``rank_l``, per leaf)."""

    r_mid: np.ndarray
    u_mid: np.ndarray
    d_lmid: np.ndarray
    d_bmid: np.ndarray
    has_b: np.ndarray
    has_l: np.ndarray
    n_b: int
    n_l: int
    rank_b: np.ndarray
    rank_l: np.ndarray
    base_bd: int                # the first id of the root-side positions


def _midpoint_names(nb: _Neighbours, mids: np.ndarray, N: int, offset: int) -> _MidpointNames:
    """The :class:`_MidpointNames` of the squares (``N`` leaves, ids from ``offset``)."""
    one = np.int64(1)
    # how the corners beyond are named: a lowest corner, else a left / bottom midpoint.
    # The corner (x + s, y) lies on R's left side; R is at most one level shallower
    # (balance), and then it starts at y exactly when this square is a bottom child.
    # Likewise for U; D (corner to corner) is at most two levels shallower: the four
    # leaves around the corner are face neighbours in turn
    anc, lv = nb.anc, nb.lv
    bx, by = (anc[:, 0] & 1).astype(bool), (anc[:, 1] & 1).astype(bool)
    r_mid = np.flatnonzero(nb.okx & (nb.lvR < lv) & by)
    u_mid = np.flatnonzero(nb.oky & (nb.lvU < lv) & bx)
    ds = np.flatnonzero(nb.okd & (nb.lvD < lv))
    span = (one << (lv[ds] - nb.lvD[ds]).astype(np.int64)) - 1
    xd_off = ((anc[ds, 0] + 1) & span) != 0                     # x + s inside D's bottom side
    yd_off = ((anc[ds, 1] + 1) & span) != 0
    d_lmid = ds[~xd_off & yd_off]                               # on D's left side
    d_bmid = ds[xd_off]                                         # on D's bottom side
    own_b, own_l = np.flatnonzero(mids[:, 0]), np.flatnonzero(mids[:, 3])
    has_b = np.zeros(N, dtype=bool)                             # leaves whose bottom midpoint is a vertex
    has_b[np.take(nb.L, own_b)] = True
    has_b[np.take(nb.U, u_mid)] = True
    has_b[np.take(nb.D, d_bmid)] = True
    has_l = np.zeros(N, dtype=bool)
    has_l[np.take(nb.L, own_l)] = True
    has_l[np.take(nb.R, r_mid)] = True
    has_l[np.take(nb.D, d_lmid)] = True
    n_b, n_l = int(has_b.sum()), int(has_l.sum())
    rank_b = np.cumsum(has_b)                                   # ids of the bottom midpoints
    rank_b += offset + N - 1
    rank_l = np.cumsum(has_l)                                   # and of the left midpoints
    rank_l += offset + N + n_b - 1
    return _MidpointNames(r_mid, u_mid, d_lmid, d_bmid, has_b, has_l, n_b, n_l, rank_b, rank_l,
                          offset + N + n_b + n_l)


def _grid_ids(nb: _Neighbours, mids: np.ndarray, names: _MidpointNames, M: np.ndarray, offset: int):
    """``gid (q, 8)``: corner i of square r in column 2 i, the midpoint of side i (or
    -1) in column 2 i + 1; the root-side positions are left for :func:`_root_side_ids`."""
    L, R, U, D = nb.L, nb.R, nb.U, nb.D
    q = len(L)
    one = np.int64(1)
    dtype = np.int32 if names.base_bd + 3 * q < np.iinfo(np.int32).max else np.int64
    gid = np.empty((q, 8), dtype=dtype)
    gid[:, 0] = L + offset
    c = gid[:, 2]
    np.add(R, offset, out=c)
    c[names.r_mid] = np.take(names.rank_l, np.take(R, names.r_mid))
    c = gid[:, 6]
    np.add(U, offset, out=c)
    c[names.u_mid] = np.take(names.rank_b, np.take(U, names.u_mid))
    c = gid[:, 4]
    np.add(D, offset, out=c)
    c[names.d_lmid] = np.take(names.rank_l, np.take(D, names.d_lmid))
    c[names.d_bmid] = np.take(names.rank_b, np.take(D, names.d_bmid))
    gid[:, 1::2] = -1
    own_b, own_l = np.flatnonzero(mids[:, 0]), np.flatnonzero(mids[:, 3])
    gid[own_b, 1] = np.take(names.rank_b, np.take(L, own_b))
    gid[own_l, 7] = np.take(names.rank_l, np.take(L, own_l))
    sh = nb.sh
    r = np.flatnonzero(mids[:, 1])                              # lowest corner of the upper right neighbour
    gid[r, 3] = _locate(M, _add_y(nb.KR[r], one << (2 * sh[r] - 2))) + offset
    r = np.flatnonzero(mids[:, 2])                              # lowest corner of the right upper neighbour
    gid[r, 5] = _locate(M, _add_x(nb.KU[r], one << (2 * sh[r] - 1))) + offset
    return gid


def _root_side_ids(nb: _Neighbours, gid: np.ndarray, base_bd: int, W) -> np.ndarray:
    """Name the corners on the root's right and top sides (no leaf lies beyond) by a
    sort of those few, from ``base_bd`` on, in ``gid``; returns their positions
    ``(k, 2)`` on the finest grid (``W`` its size)."""
    X, Y, S = nb.X, nb.Y, nb.S
    bx = []
    for col, ok, dx, dy in ((2, nb.okx, 1, 0), (4, nb.okd, 1, 1), (6, nb.oky, 0, 1)):
        rb = np.flatnonzero(~ok)
        bx.append((col, rb, X[rb] + dx * S[rb], Y[rb] + dy * S[rb]))
    bkey = np.concatenate([x * (W + 1) + y for _, _, x, y in bx])
    bpos = np.zeros((0, 2), dtype=np.int64)
    if len(bkey):
        ukey, inv = unique(bkey, return_inverse=True)
        start = 0
        for col, rb, _, _ in bx:
            gid[rb, col] = base_bd + inv[start:start + len(rb)]
            start += len(rb)
        bpos = np.stack([ukey // (W + 1), ukey % (W + 1)], axis=1)
    return bpos


def _square_vertices_sorted(st: SquareTree, offset: int = 0) -> GridVertices:
    """:func:`square_vertices` for trees deeper than :data:`MORTON_DEPTH`: grid keys at
    level ``depth + 1`` (half-sides), deduplicated by one sort."""
    t = st.tree
    depth = t.depth
    L = st.leaves
    q = len(L)
    mids = _side_neighbour_split(st, L)
    present = np.zeros((q, 8), dtype=bool)
    present[:, 0::2] = True
    present[:, 1::2] = mids
    rr, cc = np.nonzero(present)
    lvl, anc = t.leaf_level[L], t.leaf_anchor[L]
    keys = (2 * anc[rr] + _HALF8[cc]) << (depth - lvl[rr])[:, None]
    n_ids, inv, first = _row_ids(keys, depth + 2)
    gid = np.full((q, 8), -1, dtype=np.int64)
    gid[rr, cc] = inv + offset

    def fill(out):
        out[...] = t.grid_to_float(keys[first], depth + 1)

    return GridVertices(mids, gid, n_ids, fill)


def _row_ids(keys, bits):
    """Ids of the rows of ``keys (k, 2)`` (entries < 2**bits), sort-based: returns the
    number of distinct rows, the id of each row, and one row index per id."""
    if not len(keys):
        return 0, np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    if 2 * bits <= 62:                      # one int64 per row: a plain sort
        flat = (keys[:, 0] << bits) | keys[:, 1]
        order = np.argsort(flat)
        s = flat[order]
        new = np.empty(len(s), dtype=bool)
        new[0] = True
        np.not_equal(s[1:], s[:-1], out=new[1:])
    else:
        order = np.lexsort((keys[:, 1], keys[:, 0]))
        s = keys[order]
        new = np.r_[True, np.any(s[1:] != s[:-1], axis=1)]
    rank = np.cumsum(new) - 1
    inv = np.empty(len(keys), dtype=np.intp)
    inv[order] = rank
    return int(rank[-1]) + 1, inv, order[new]


def incidence_slots(st: SquareTree):
    """Every (input point, square) incidence of the closed squares ``st.leaves``.

    A point on a side lies in both closed squares beside it, so both list it and
    both put it on their boundary (conformity, Section 2.1).  A point at a corner or
    midpoint position takes that slot (it *is* that vertex).  Decided from the
    tree's integer codes of the points' positions in their leaves (ndtree's
    resolution-2 template codes, in eighths of the side).

    Parameters
    ----------
    st : SquareTree
        The tree and the squares.

    Returns
    -------
    pid : (k,) int
        Input point of each incidence.
    row : (k,) intp
        Its square: the position in ``st.leaves``.
    slot : (k,) intp
        The boundary slot the point occupies (0..15, :data:`SLOT_POS`), or -1 when
        it lies strictly inside.

    Raises
    ------
    RuntimeError
        When the tree's template resolution is not 2 (internal error).
    """
    t = st.tree
    pid, leaf, sig, codes, R = t.incidence
    if R != 2:  # pragma: no cover - 2-D trees always use resolution 2
        raise RuntimeError("internal error: planar needs template resolution 2")
    if len(st.leaves) == t.n_leaves:
        r = leaf
    else:
        row_of_leaf = np.full(t.n_leaves, -1, dtype=np.intp)
        row_of_leaf[st.leaves] = np.arange(len(st.leaves))
        r = row_of_leaf[leaf]
        keep = r >= 0
        pid, r, codes = pid[keep], r[keep], codes[keep]
    cx, cy = codes[:, 0], codes[:, 1]
    slot = np.full(len(pid), -1, dtype=np.intp)
    on = np.flatnonzero((cx == 0) | (cx == 8) | (cy == 0) | (cy == 8))
    if len(on):
        cx, cy = cx[on], cy[on]
        # side and position along it, counter-clockwise: bottom (y=0, x up), right (x=8, y up),
        # top (y=8, x down), left (x=0, y down); corners belong to the side they start
        side = np.select([(cy == 0) & (cx < 8), (cx == 8) & (cy < 8), (cy == 8) & (cx > 0), (cx == 0) & (cy > 0)],
                         [0, 1, 2, 3], -1)
        along = np.select([side == 0, side == 1, side == 2, side == 3], [cx, cy, 8 - cx, 8 - cy], 0)
        sub = np.select([along == 0, along < 4, along == 4, along < 8], [0, 1, 2, 3], 0)
        slot[on] = 4 * side + sub
    return pid, r, slot


def leaf_slots(st: SquareTree):
    """Boundary slots and input points of the squares to triangulate.

    Parameters
    ----------
    st : SquareTree
        The tree and the squares.

    Returns
    -------
    mids : (q, 4) bool
        Side midpoints that are vertices.
    inc_pid, inc_row, inc_slot : (k,) int
        As :func:`incidence_slots`.
    """
    return (square_vertices(st).mids,) + incidence_slots(st)
