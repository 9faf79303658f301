"""The well-separated, strengthened-balanced quadtree of steps 2 and 3 of
:mod:`planar.angle_bounded` (Section 3.2; Bern, Eppstein and Gilbert's well
separation), over a row of root squares.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ndtree import _threads

from .cells import CellIndex, block_offsets, cells_union, in_row, take_rows, z_order
from .frame import MAX_LEVEL_BITS, PROXY_BLOCK, SEPARATION, UNIFORM
from .supports import expand_supports, proxy_block, support_conflicts, update_supports, warp_supports

__all__ = ["SeparatedTree", "separated_tree", "balance_full"]


class SeparatedTree:
    """Leaves of a balanced quadtree over a row of ``m`` unit root squares.

    Attributes
    ----------
    m : int
    split : list of (k, 2) int64
        Split cells per level (distinct, key order).
    leaf_anchor : (L, 2) int64, leaf_level : (L,) int64
        Leaves, in Z order of their lowest corner.
    point_level : (n,) int64, point_cell : (n, 2) int64
        The leaf holding each point (half-open cells).
    index : list of CellIndex
        The split cells of each level.
    leaf_index : dict of int to CellIndex
        Per level with leaves, their cells; ``first`` maps a cell's position to
        its leaf id.
    proxy : (n,) bool or None
        Cluster proxies (:func:`separated_tree`).
    """

    def __init__(self, m, split, point_level, point_cell):
        self.m = m
        self.split = split
        self.point_level = point_level
        self.point_cell = point_cell
        self.proxy = None                   # mask of cluster proxies (separated_tree)
        self.index = [CellIndex(s, lv, m) for lv, s in enumerate(split)]
        anchors, levels = [], []
        roots = np.stack([np.arange(m, dtype=np.int64), np.zeros(m, dtype=np.int64)], axis=1)
        anchors.append(roots[~self.is_split(roots, 0)])
        levels.append(np.zeros(len(anchors[-1]), dtype=np.int64))
        kids = np.array([[0, 0], [0, 1], [1, 0], [1, 1]], dtype=np.int64)
        for lv, s in enumerate(split):
            if not len(s):
                continue
            ch = ((s << 1)[:, None, :] + kids[None]).reshape(-1, 2)
            # the split children, from their side: each split cell of the next level
            # marks its slot under its parent (a quarter of the lookups of testing
            # every child)
            nxt = split[lv + 1] if lv + 1 < len(split) else ch[:0]
            pos = self.index[lv].find(nxt >> 1)
            if np.any(pos < 0):  # pragma: no cover - a split cell's parent is split
                raise RuntimeError("internal error: a split cell's parent is not split")
            taken = np.zeros(len(ch), dtype=bool)
            taken[4 * pos + 2 * (nxt[:, 0] & 1) + (nxt[:, 1] & 1)] = True
            ch = ch[~taken]
            anchors.append(ch)
            levels.append(np.full(len(ch), lv + 1, dtype=np.int64))
        anchor = np.concatenate(anchors)
        level = np.concatenate(levels)
        # leaves in Z order of their lowest corner (locality for the mesh's sorts and
        # lookups); per level, a lookup from anchor to leaf id
        order = z_order(anchor, level, m)
        self.leaf_anchor, self.leaf_level = take_rows(anchor, order), np.take(level, order)
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        self.leaf_index = {}
        s0 = 0
        for a_l, l_l in zip(anchors, levels):
            if len(a_l):
                ix = CellIndex(a_l, int(l_l[0]), m, first=True)
                ix.first = rank[s0 + ix.first]          # sorted position -> leaf id
                self.leaf_index[int(l_l[0])] = ix
            s0 += len(a_l)

    def leaf_of(self, level, cells):
        """Leaf ids of cells given by level and anchor (-1 where not a leaf)."""
        level = np.asarray(level, dtype=np.int64)
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        out = np.full(len(cells), -1, dtype=np.int64)
        for lv in np.unique(level):
            if int(lv) not in self.leaf_index:
                continue
            rows = np.flatnonzero(level == lv)
            ix = self.leaf_index[int(lv)]
            pos = ix.find(cells[rows])
            out[rows] = np.where(pos >= 0, ix.first[np.maximum(pos, 0)], -1)
        return out

    @property
    def depth(self):
        return int(self.leaf_level.max())

    def is_split(self, cells, level):
        if level >= len(self.index) or not len(self.index[level]) or not len(cells):
            return np.zeros(len(cells), dtype=bool)
        return self.index[level].find(cells) >= 0


def _parents_around(a, lv, m):
    """Parents (level ``lv - 1``) of the cells ``a`` of level ``lv`` and of their
    eight same-size neighbours in the row: the 2 x 2 parents on each cell's side
    of its own parent (a left child's left neighbour has the parent to the left)."""
    p = a >> 1
    sx = 2 * (a[:, 0] & 1) - 1
    sy = 2 * (a[:, 1] & 1) - 1
    q = np.concatenate([p, np.stack([p[:, 0] + sx, p[:, 1]], axis=1), np.stack([p[:, 0], p[:, 1] + sy], axis=1),
                        np.stack([p[:, 0] + sx, p[:, 1] + sy], axis=1)])
    return q[in_row(q, lv - 1, m)]


def balance_full(split, m, new=None):
    """Close split sets under the strengthened balance rule (Section 3.2), bottom-up:
    a split cell's eight same-size neighbours must exist, so their parents split.

    Parameters
    ----------
    split : list of (k, 2) int64
        Split cells per level (modified in place).
    m : int
        Number of root squares.
    new : list of (k, 2) int64, optional
        Per level, cells to add to a split set that is already closed; only they
        are propagated, then merged in (``new`` is consumed).

    Returns
    -------
    list of (k, 2) int64
        ``split``, closed.

    References
    ----------
    Section 3.2, first bullet (strengthened balance).
    """
    if new is None:
        for lv in range(len(split) - 1, 0, -1):
            if len(split[lv]):
                split[lv - 1] = cells_union(lv - 1, m, split[lv - 1], _parents_around(split[lv], lv, m))
        return split
    for lv in range(len(new) - 1, 0, -1):
        if len(new[lv]):
            new[lv - 1] = cells_union(lv - 1, m, new[lv - 1], _parents_around(new[lv], lv, m))
    for lv, a in enumerate(new):
        if len(a):
            split[lv] = cells_union(lv, m, split[lv], a)
    return split


def separated_tree(G, m, *, separation=SEPARATION, uniform=UNIFORM, gap=0.0, max_level=None, radius=None,
                   proxy=None, min_level=0):
    """The well-separated, fully balanced quadtree of BEG on grid points ``G (n, 2)``.

    Steps 2 and 3 of :mod:`planar.angle_bounded`: each point's square is split until
    no other point lies in its block and (with ``radius``) its warp support meets no
    other's; the split sets are closed under the strengthened balance rule, and
    every point's block is kept uniform (its cells leaves of the point's size), to a
    fixpoint; finally each point's square is split once more for the warp.

    Parameters
    ----------
    G : (n, 2) float64
        The points in grid units (:meth:`Frame.to_grid`).
    m : int
        Number of root squares.
    separation : int
        Crowding radius R: a point is alone in the (2R+1)^2 block of cells around
        its square.
    uniform : int
        Radius of the uniform block around a point's square (:data:`UNIFORM`).
    gap : float
        The fixed gap rule (:func:`gap_for`), used without ``radius``: every other
        point at Chebyshev distance ``>= gap`` squares.
    max_level : int, optional
        Depth limit (float64 resolution); default
        ``MAX_LEVEL_BITS - ceil(log2 m)``.
    radius : float, optional
        The warp's largest support, in squares: the supports are then the adaptive
        ones of :func:`~planar.angle_bounded.supports.warp_candidates`, and a point
        whose support meets another's is split further
        (:func:`~planar.angle_bounded.supports.support_conflicts`).
    proxy : (n,) bool, optional
        With ``radius``: points standing for clusters (:mod:`planar.clusters`):
        every other point is :data:`PROXY_BLOCK` squares away, the block of
        :func:`~planar.angle_bounded.supports.proxy_block` squares around the
        proxy's square is uniform, and the support is
        :func:`~planar.angle_bounded.supports.warp_supports`'.
    min_level : int
        Every leaf is at least this deep (a cluster's own tree, :mod:`planar.clusters`).

    Returns
    -------
    SeparatedTree
        With ``radius`` it also records each point's support (``warp_index``,
        ``warp_vertex``, ``warp_radius``); ``proxy`` is the mask (None without proxies).

    Raises
    ------
    ValueError
        Points still crowded at ``max_level`` ("too close", naming the closest pair),
        or proxies without ``radius``.

    References
    ----------
    Section 3.2 (well separation, strengthened balance, the warp's square);
    Bern, Eppstein and Gilbert's well-separated quadtree.
    """
    n = len(G)
    if proxy is not None:
        proxy = np.asarray(proxy, dtype=bool)
        if not proxy.any():
            proxy = None
        elif radius is None:
            raise ValueError("separated_tree: proxies need the adaptive supports (radius)")
    if max_level is None:
        # grid coordinates lie in [0, m]: below this level the tiles' triangles
        # (1/8 of a leaf) are under ~16 ulps across and rounding alone moves
        # their angles by degrees, so such inputs are refused, not mis-meshed
        max_level = MAX_LEVEL_BITS - int(np.ceil(np.log2(max(m, 1))))
    base, dnn = _nearest_other(G)
    pts = _Placement(G=G, m=m, proxy=proxy, blocks=block_offsets(uniform), max_level=max_level, base=base,
                     point_level=np.full(n, -1, dtype=np.int64), point_cell=np.zeros((n, 2), dtype=np.int64))
    split = _separate_points(pts, dnn, separation, uniform, gap)
    while len(split) < min_level + 1:
        split.append(np.zeros((0, 2), dtype=np.int64))
    for lv in range(min_level):
        every = np.stack(np.meshgrid(np.arange(m << lv), np.arange(1 << lv), indexing="ij"), -1).reshape(-1, 2)
        split[lv] = cells_union(lv, m, split[lv], every)
    pts.block_parents(split)
    balanced = False                # split closed under balance
    if radius is not None:
        # disjoint supports first, on the points alone (cheap rounds, no balancing):
        # a point whose support meets another's moves one level down
        pts.radius = radius
        pts.reach = radius if proxy is None else max(radius, PROXY_BLOCK + 0.5)
        pts.support = warp_supports(G, pts.point_level, pts.point_cell, radius, proxy)
        split = _separate_supports(pts, split)
        balanced = True
    split = _uniform_blocks(pts, split, balanced)
    return _finish_tree(pts, split)


@dataclass
class _Placement:
    """The points' squares while :func:`separated_tree` builds the tree: the leaf
    level and cell of each point (updated in place as points move down), their
    blocks, and with ``radius`` their warp supports (``(index, vertex, radius)`` of
    :func:`~planar.angle_bounded.supports.warp_supports`)."""

    G: np.ndarray
    m: int
    proxy: np.ndarray | None
    blocks: np.ndarray                      # offsets of the uniform block
    max_level: int
    base: tuple | None                      # (G, cKDTree(G)) for the support searches, or None
    point_level: np.ndarray
    point_cell: np.ndarray
    radius: float | None = None
    reach: float = 0.0                      # the largest support, in squares
    support: tuple | None = None

    def cap(self, level):
        """The largest support at ``level``: ``reach`` times the square."""
        return self.reach * np.ldexp(1.0, -np.asarray(level))

    def block_groups(self, rows):
        """``rows`` grouped by block: (rows, offsets) pairs (proxies by radius)."""
        if self.proxy is None:
            return [(rows, self.blocks)]
        out = [(rows[~self.proxy[rows]], self.blocks)]
        pr = rows[self.proxy[rows]]
        b = proxy_block(self.G[pr], self.point_level[pr], self.point_cell[pr])
        out += [(pr[b == r], block_offsets(int(r))) for r in np.unique(b)]
        return [(sel, off) for sel, off in out if len(sel)]

    def block_parents(self, split, rows=None):
        """The parents of the blocks of points ``rows`` (default: all) split."""
        rows = np.arange(len(self.G)) if rows is None else rows
        for sel, off in self.block_groups(rows):
            _add_block_parents(split, self.point_level[sel], self.point_cell[sel], off, self.m)

    def move_down(self, rows, added):
        """Points ``rows`` move one level down: their squares join ``added`` (split
        cells per level, extended to the new depth) and their blocks' parents too."""
        for lv in np.unique(self.point_level[rows]):
            sel = rows[self.point_level[rows] == lv]
            added[lv] = cells_union(lv, self.m, added[lv], self.point_cell[sel])     # its square splits
        self.point_level[rows] += 1
        _refuse_too_deep(self.point_level, self.max_level, self.G, self.base)
        self.point_cell[rows] = np.floor(self.G[rows] * np.ldexp(1.0, self.point_level[rows])[:, None]).astype(
            np.int64)
        while len(added) <= int(self.point_level.max()) + 1:
            added.append(np.zeros((0, 2), dtype=np.int64))
        self.block_parents(added, rows)

    def conflicts(self, rows=None):
        """Points whose support meets another's (among pairs with an end in ``rows``)."""
        s = self.support
        return support_conflicts(s[1], s[2], self.point_level, self.cap, rows, self.base)


def _nearest_other(G):
    """``(base, dnn)``: ``(G, cKDTree(G))`` (None for a single point) and each point's
    Chebyshev distance to its nearest other point (inf alone), which brackets the
    crowding test."""
    n = len(G)
    if n < 2:
        return None, np.full(n, np.inf)
    from scipy.spatial import cKDTree
    base = (G, cKDTree(G))
    return base, base[1].query(G, k=2, p=np.inf, workers=_threads.threads())[0][:, 1]


def _separate_points(pts, dnn, separation, uniform, gap):
    """Step 2 level by level: a point's cell is split while another point is in its
    (2 ``separation`` + 1)^2 block, its block leaves the row, or the gap rule fails;
    sets ``pts.point_level`` and ``pts.point_cell``; returns the split cells per level."""
    G, m, max_level = pts.G, pts.m, pts.max_level
    n = len(G)
    # the gap rule: a point's square of side s needs its nearest other point at
    # Chebyshev distance >= gap * s (first level where that holds, per point)
    need = np.zeros(n, dtype=np.int64)
    if gap > 0 and n > 1:
        with np.errstate(divide="ignore"):
            need = np.ceil(np.log2(gap / dnn)).clip(0, max_level + 1).astype(np.int64)
    crowd = block_offsets(separation)
    split = []
    active = np.arange(n)
    level = 0
    while active.size:
        if level > max_level:
            raise ValueError(_too_close_message(_closest_pair(G, active, pts.base), max_level))
        c = np.floor(G[active] * 2.0 ** level).astype(np.int64)
        sep = _block_inside(pts, c, active, level, uniform) & (need[active] <= level)
        if sep.any():
            sep &= _alone(c, level, m, dnn[active], sep, separation, crowd)
            if pts.proxy is not None and (sep & pts.proxy[active]).any():
                pr = np.flatnonzero(sep & pts.proxy[active])
                sep[pr] &= _proxy_alone(G, c[pr], level, m)
        done = active[sep]
        pts.point_level[done] = level
        pts.point_cell[done] = c[sep]
        split.append(CellIndex(c[~sep], level, m).cells)
        active = active[~sep]
        level += 1
    split.append(np.zeros((0, 2), dtype=np.int64))
    return split


def _block_inside(pts, c, active, level, uniform):
    """Points ``active`` (cells ``c`` at ``level``) whose block lies inside the row."""
    W, H = pts.m << level, 1 << level
    u = uniform
    if pts.proxy is not None:
        u = np.full(len(c), uniform, dtype=np.int64)
        pa = np.flatnonzero(pts.proxy[active])
        u[pa] = proxy_block(pts.G[active[pa]], np.full(len(pa), level), c[pa])
    # a proxy's block may widen (in squares) as it moves down later, to at most
    # PROXY_BLOCK squares of the finer level: inside the row if the widest is now
    w = u if pts.proxy is None else np.where(pts.proxy[active], PROXY_BLOCK, u)
    return (c[:, 0] - w >= 0) & (c[:, 0] + w < W) & (c[:, 1] - w >= 0) & (c[:, 1] + w < H)


def _alone(c, level, m, dn, sep, separation, crowd):
    """Among the cells ``c`` of ``level`` (``sep``: those still candidates), the ones
    whose (2R+1)^2 block (``crowd``) holds no other point; ``dn``: each point's
    nearest other point's distance."""
    # the (2R+1)^2 block reaches from R to R + 1 squares around the point: a
    # nearest point closer than R squares is in it, one R + 1 or more away
    # is not (with a margin for rounding), and only the others are looked up
    s_l = math.ldexp(1.0, -level)
    crowded = dn < separation * s_l * (1 - 1e-9)
    look = np.flatnonzero(sep & ~crowded & (dn < (separation + 1) * s_l * (1 + 1e-9)))
    total = np.where(crowded, 2, 1)
    if len(look):
        idx = CellIndex(c, level, m, counts=True)
        tl = np.zeros(len(look), dtype=np.int64)
        for off in crowd:
            hit = idx.find(c[look] + off)
            tl += np.where(hit >= 0, idx.counts[np.maximum(hit, 0)], 0)
        total[look] = tl
    return total == 1


def _proxy_alone(G, cp, level, m):
    """Proxies (cells ``cp`` at ``level``) whose block is empty of every other point,
    also of those separated a level or two above; checked at the widest radius,
    which holds every block the proxy may get further down (its squares then stay
    empty, so the final split of the points' squares keeps it uniform)."""
    every = CellIndex(np.floor(G * 2.0 ** level).astype(np.int64), level, m, counts=True)
    total = np.zeros(len(cp), dtype=np.int64)
    for off in block_offsets(PROXY_BLOCK):
        hit = every.find(cp + off)
        total += np.where(hit >= 0, every.counts[np.maximum(hit, 0)], 0)
    return total == 1


def _separate_supports(pts, split):
    """Move points down until their supports are disjoint (cheap rounds on the points
    alone), while the split cells so far are balanced on a second thread (the closure
    of the union is the closure of the first set plus the added cells); returns the
    balanced split cells."""
    def separate():
        """The split cells that moving the points down adds, per level."""
        added = [np.zeros((0, 2), dtype=np.int64) for _ in split]
        rows = np.flatnonzero(pts.conflicts())
        while len(rows):        # ends: every round moves a point down, and depth is bounded
            pts.move_down(rows, added)
            update_supports(pts.support, rows, pts.G, pts.point_level, pts.point_cell, pts.radius, pts.proxy)
            rows = np.flatnonzero(pts.conflicts(rows))
        return added

    added, split = _threads.run(lambda job: job(), (separate, lambda: balance_full(split, pts.m)))
    for lst in (split, added):
        while len(lst) < max(len(split), len(added)):
            lst.append(np.zeros((0, 2), dtype=np.int64))
    return balance_full(split, pts.m, added)


def _uniform_blocks(pts, split, balanced):
    """Step 3: balance, then keep each point's block uniform (a point whose block
    meets a split cell moves down), to a fixpoint; with supports, they stay disjoint
    as points move (searched on a second thread while the first balances)."""
    new = None                      # after the first round only new split cells propagate
    moved = None                    # the points moved down in the round before
    for _ in range(256):
        def blocks_and_balance(split=split, new=new, moved=moved):
            return _balance_and_blocks(pts, split, new, moved, balanced)

        if pts.radius is not None and moved is not None:
            def conflicts(moved=moved):
                update_supports(pts.support, moved, pts.G, pts.point_level, pts.point_cell, pts.radius,
                                pts.proxy)
                return pts.conflicts(moved)

            (split, bad), more = _threads.run(lambda job: job(), (blocks_and_balance, conflicts))
            bad |= more
        else:
            split, bad = blocks_and_balance()
        if not bad.any():
            return split
        rows = moved = np.flatnonzero(bad)
        new = [np.zeros((0, 2), dtype=np.int64) for _ in split]
        pts.move_down(rows, new)
        while len(split) < len(new):
            split.append(np.zeros((0, 2), dtype=np.int64))
    raise RuntimeError("internal error: well-separation did not converge")  # pragma: no cover


def _balance_and_blocks(pts, split, new, moved, balanced):
    """Balance (``new``: only the cells split since the last, closed round), then
    the points whose blocks meet a split cell: ``(split, bad)``."""
    m, point_level, point_cell = pts.m, pts.point_level, pts.point_cell
    if new is not None or not balanced:
        split = balance_full(split, m, new)
    n = len(point_level)
    bad = np.zeros(n, dtype=bool)
    if new is None or pts.proxy is not None:
        check = np.ones(n, dtype=bool)          # every point's block, against every split cell
    else:
        # the blocks were clear of the split cells of the round before, and split
        # sets only grow: only the moved points, and the points whose blocks meet
        # a cell split in this round (``new``, with what balance added), can fail
        check = np.zeros(n, dtype=bool)
        check[moved] = True
        _blocks_meeting(check, new, point_level, point_cell, pts.blocks, m)
    for lv in np.unique(point_level[check]):
        rows = np.flatnonzero(check & (point_level == lv))
        if not len(split[lv]):
            continue
        idx = CellIndex(split[lv], lv, m)
        for sel, off in pts.block_groups(rows):
            q = (point_cell[sel][:, None, :] + off[None]).reshape(-1, 2)
            bad[sel] = (idx.find(q) >= 0).reshape(len(sel), -1).any(axis=1)
    return split, bad


def _finish_tree(pts, split):
    """One more split of each point's square (the warp picks its vertex among four
    half-size tiles; the block around it is uniform, so balance still holds), the
    leaves listed on one thread while the supports grow on the other."""
    point_level, m = pts.point_level, pts.m
    for lv in np.unique(point_level):
        rows = np.flatnonzero(point_level == lv)
        split[lv] = cells_union(lv, m, split[lv], pts.point_cell[rows])
    while len(split) > 1 and not len(split[-1]):
        split.pop()
    jobs = [lambda: SeparatedTree(m, split, point_level, pts.point_cell)]
    support = pts.support
    if pts.radius is not None:
        grow = None
        if pts.proxy is not None:            # proxies keep their radius, the others grow to a square
            grow = np.where(pts.proxy, support[2], pts.radius * np.ldexp(1.0, -point_level))
        jobs.append(lambda: expand_supports(support[1], support[2], point_level, pts.cap, grow, pts.base))
    tree, *grown = _threads.run(lambda job: job(), jobs)
    tree.proxy = pts.proxy
    if pts.radius is not None:
        tree.warp_index, tree.warp_vertex, _ = support
        tree.warp_radius = grown[0]
    return tree


def _blocks_meeting(mark, cells, point_level, point_cell, blocks, m):
    """Set ``mark`` for the points whose block (``point_cell + blocks`` at their
    level) holds one of ``cells`` (per level, ``(k, 2)``): the blocks around the
    cells, looked up among the point cells of that level (distinct: two points of
    one level never share a cell, each would be in the other's block)."""
    for lv, c in enumerate(cells):
        if not len(c):
            continue
        rows = np.flatnonzero(point_level == lv)
        if not len(rows):
            continue
        ix = CellIndex(point_cell[rows], lv, m, first=True)
        hit = ix.find((c[:, None, :] - blocks[None]).reshape(-1, 2))
        mark[rows[ix.first[hit[hit >= 0]]]] = True


def _refuse_too_deep(point_level, max_level, G, base):
    """ValueError naming the closest pair among the points moved below ``max_level``
    (float64 resolution)."""
    if int(point_level.max()) > max_level:
        raise ValueError(_too_close_message(_closest_pair(G, np.flatnonzero(point_level > max_level), base),
                                            max_level))


def _closest_pair(G, rows, base):
    """The pair ``[i, j]`` (i < j) of points at the smallest Chebyshev distance with
    ``i`` among ``rows``: the pair that float64 cannot separate, named in a refusal
    (``base`` is ``(G, cKDTree(G))`` or None for a single point)."""
    rows = np.asarray(rows, dtype=np.int64)
    if base is None or len(G) < 2 or not len(rows):
        return rows[:2].tolist()
    dist, nb = base[1].query(G[rows], k=2, p=np.inf)
    # points that coincide in G come back in either order: the other one is the pair
    other = np.where(nb[:, 0] == rows, nb[:, 1], nb[:, 0])
    k = int(np.argmin(dist[:, 1]))
    return sorted([int(rows[k]), int(other[k])])


def _too_close_message(pair, max_level):
    """The refusal when float64 cannot resolve the squares a pair of points needs:
    with ``max_level < 1`` not even the root squares' children are resolved, which is
    the coordinates' magnitude against the extent (a translation helps), not the pair."""
    if max_level < 1:
        return ("the points' extent is too small relative to their distance from the origin for "
                "float64 to resolve one level below the root squares; translate the points "
                "towards the origin")
    return (f"points {list(pair)} are too close to separate within float64 resolution at these "
            f"coordinates (squares at most {max_level} levels below the root squares)")


def _add_block_parents(split, point_level, point_cell, blocks, m):
    """Each point's block cells must exist: their parents are split."""
    for lv in np.unique(point_level):
        if lv == 0:
            continue
        rows = np.flatnonzero(point_level == lv)
        q = (point_cell[rows][:, None, :] + blocks[None]).reshape(-1, 2) >> 1
        split[lv - 1] = cells_union(lv - 1, m, split[lv - 1], q)
