"""The well-separated, strengthened-balanced quadtree of steps 2 and 3 of
:mod:`planar.angle_bounded` (Section 3.2; Bern, Eppstein and Gilbert's well
separation), over a row of root squares.
"""
from __future__ import annotations

import math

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
        Leaves, level by level.
    point_level : (n,) int64, point_cell : (n, 2) int64
        The leaf holding each point (half-open cells).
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

    ``new`` (optional, per level): cells to add to a split set that is already
    closed; only they are propagated, then merged in (``new`` is consumed)."""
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

    Steps 2 and 3 of the module docstring.  ``max_level`` bounds the depth
    (float64 resolution); points still crowded there raise ValueError.  With
    ``radius`` (the warp's largest support, in squares) the supports are the
    adaptive ones of :func:`warp_candidates` and a point whose support meets
    another's is split further (:func:`support_conflicts`), instead of the fixed
    ``gap`` rule; the tree then records each point's support (``warp_index``,
    ``warp_vertex``, ``warp_radius``).  ``proxy`` (a mask, optional, with
    ``radius``): points standing for clusters (:mod:`planar.clusters`): every other
    point is :data:`PROXY_BLOCK` squares away, the block of :func:`proxy_block`
    squares around the proxy's square is uniform, and the support is
    :func:`warp_supports`'.  ``min_level``: every leaf is
    at least this deep (a cluster's own tree, :mod:`planar.clusters`).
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
    point_level = np.full(n, -1, dtype=np.int64)
    point_cell = np.zeros((n, 2), dtype=np.int64)
    split = []
    blocks = block_offsets(uniform)
    crowd = block_offsets(separation)
    # the gap rule: a point's square of side s needs its nearest other point at
    # Chebyshev distance >= gap * s (first level where that holds, per point)
    need = np.zeros(n, dtype=np.int64)
    # each point's nearest other point (Chebyshev): brackets the crowding test
    dnn = np.full(n, np.inf)
    base = None                   # (G, its cKDTree): the support searches reuse it
    if n > 1:
        from scipy.spatial import cKDTree
        base = (G, cKDTree(G))
        dnn = base[1].query(G, k=2, p=np.inf, workers=_threads.threads())[0][:, 1]
    if gap > 0 and n > 1:
        with np.errstate(divide="ignore"):
            need = np.ceil(np.log2(gap / dnn)).clip(0, max_level + 1).astype(np.int64)
    active = np.arange(n)
    level = 0
    while active.size:
        if level > max_level:
            raise ValueError(_too_close_message(_closest_pair(G, active, base), max_level))
        c = np.floor(G[active] * 2.0 ** level).astype(np.int64)
        W, H = m << level, 1 << level
        u = uniform
        if proxy is not None:
            u = np.full(len(c), uniform, dtype=np.int64)
            pa = np.flatnonzero(proxy[active])
            u[pa] = proxy_block(G[active[pa]], np.full(len(pa), level), c[pa])
        # a proxy's block may widen (in squares) as it moves down later, to at most
        # PROXY_BLOCK squares of the finer level: inside the row if the widest is now
        w = u if proxy is None else np.where(proxy[active], PROXY_BLOCK, u)
        inside = ((c[:, 0] - w >= 0) & (c[:, 0] + w < W) & (c[:, 1] - w >= 0) & (c[:, 1] + w < H))
        sep = inside & (need[active] <= level)
        if sep.any():
            # the (2R+1)^2 block reaches from R to R + 1 squares around the point: a
            # nearest point closer than R squares is in it, one R + 1 or more away
            # is not (with a margin for rounding), and only the others are looked up
            s_l = math.ldexp(1.0, -level)
            dn = dnn[active]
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
            sep &= total == 1
            if proxy is not None and (sep & proxy[active]).any():
                # a proxy's block must be empty of every other point, also of those
                # separated a level or two above; checked at the widest radius, which
                # holds every block the proxy may get further down (its squares then
                # stay empty, so the final split of the points' squares keeps it uniform)
                pr = np.flatnonzero(sep & proxy[active])
                every = CellIndex(np.floor(G * 2.0 ** level).astype(np.int64), level, m, counts=True)
                total = np.zeros(len(pr), dtype=np.int64)
                for off in block_offsets(PROXY_BLOCK):
                    hit = every.find(c[pr] + off)
                    total += np.where(hit >= 0, every.counts[np.maximum(hit, 0)], 0)
                sep[pr] &= total == 1
        done = active[sep]
        point_level[done] = level
        point_cell[done] = c[sep]
        split.append(CellIndex(c[~sep], level, m).cells)
        active = active[~sep]
        level += 1
    split.append(np.zeros((0, 2), dtype=np.int64))
    while len(split) < min_level + 1:
        split.append(np.zeros((0, 2), dtype=np.int64))
    for lv in range(min_level):
        every = np.stack(np.meshgrid(np.arange(m << lv), np.arange(1 << lv), indexing="ij"), -1).reshape(-1, 2)
        split[lv] = cells_union(lv, m, split[lv], every)
    def block_groups(rows):
        """``rows`` grouped by block: (rows, offsets) pairs (proxies by radius)."""
        if proxy is None:
            return [(rows, blocks)]
        out = [(rows[~proxy[rows]], blocks)]
        pr = rows[proxy[rows]]
        b = proxy_block(G[pr], point_level[pr], point_cell[pr])
        out += [(pr[b == r], block_offsets(int(r))) for r in np.unique(b)]
        return [(sel, off) for sel, off in out if len(sel)]

    def block_parents(split, rows=None):
        rows = np.arange(n) if rows is None else rows
        for sel, off in block_groups(rows):
            _add_block_parents(split, point_level[sel], point_cell[sel], off, m)

    block_parents(split)
    balanced = False                # split closed under balance
    if radius is not None:
        # disjoint supports first, on the points alone (cheap rounds, no balancing):
        # a point whose support meets another's moves one level down
        reach = radius if proxy is None else max(radius, PROXY_BLOCK + 0.5)

        def cap(level):                            # the largest support: radius x the square
            return reach * np.ldexp(1.0, -np.asarray(level))

        support = warp_supports(G, point_level, point_cell, radius, proxy)

        def separate_supports():
            """The split cells that moving the points down adds, per level."""
            added = [np.zeros((0, 2), dtype=np.int64) for _ in split]
            rows = np.flatnonzero(support_conflicts(support[1], support[2], point_level, cap, base=base))
            while len(rows):        # ends: every round moves a point down, and depth is bounded
                for lv in np.unique(point_level[rows]):
                    sel = rows[point_level[rows] == lv]
                    added[lv] = cells_union(lv, m, added[lv], point_cell[sel])     # its square splits
                point_level[rows] += 1
                _refuse_too_deep(point_level, max_level, G, base)
                point_cell[rows] = np.floor(G[rows] * np.ldexp(1.0, point_level[rows])[:, None]).astype(np.int64)
                while len(added) <= int(point_level.max()) + 1:
                    added.append(np.zeros((0, 2), dtype=np.int64))
                block_parents(added, rows)
                update_supports(support, rows, G, point_level, point_cell, radius, proxy)
                rows = np.flatnonzero(support_conflicts(support[1], support[2], point_level, cap, rows, base))
            return added

        # (the split cells so far are balanced on one thread meanwhile: the closure
        # of the union is the closure of the first set plus the added cells)
        added, split = _threads.run(lambda job: job(), (separate_supports, lambda: balance_full(split, m)))
        for lst in (split, added):
            while len(lst) < max(len(split), len(added)):
                lst.append(np.zeros((0, 2), dtype=np.int64))
        split = balance_full(split, m, added)
        balanced = True
    # Step 3: balance, then keep each point's 3 x 3 block uniform, to a fixpoint.
    new = None                      # after the first round only new split cells propagate
    moved = None                    # the points moved down in the round before
    for _ in range(256):
        def balance_and_blocks(split=split, new=new, moved=moved):
            """Balance, then the points whose blocks meet a split cell."""
            if new is not None or not balanced:
                split = balance_full(split, m, new)
            bad = np.zeros(n, dtype=bool)
            if new is None or proxy is not None:
                check = np.ones(n, dtype=bool)          # every point's block, against every split cell
            else:
                # the blocks were clear of the split cells of the round before, and split
                # sets only grow: only the moved points, and the points whose blocks meet
                # a cell split in this round (``new``, with what balance added), can fail
                check = np.zeros(n, dtype=bool)
                check[moved] = True
                _blocks_meeting(check, new, point_level, point_cell, blocks, m)
            for lv in np.unique(point_level[check]):
                rows = np.flatnonzero(check & (point_level == lv))
                if len(split[lv]):
                    idx = CellIndex(split[lv], lv, m)
                    if proxy is None:
                        q = (point_cell[rows][:, None, :] + blocks[None]).reshape(-1, 2)
                        bad[rows] = (idx.find(q) >= 0).reshape(len(rows), -1).any(axis=1)
                    else:
                        for sel, off in block_groups(rows):
                            q = (point_cell[sel][:, None, :] + off[None]).reshape(-1, 2)
                            bad[sel] = (idx.find(q) >= 0).reshape(len(sel), -1).any(axis=1)
            return split, bad

        if radius is not None and moved is not None:
            # supports must stay disjoint as points move down (only the moved ones
            # change): searched on a second thread while the first balances
            def conflicts(moved=moved):
                update_supports(support, moved, G, point_level, point_cell, radius, proxy)
                return support_conflicts(support[1], support[2], point_level, cap, moved, base)

            (split, bad), more = _threads.run(lambda job: job(), (balance_and_blocks, conflicts))
            bad |= more
        else:
            split, bad = balance_and_blocks()
        if not bad.any():
            break
        rows = moved = np.flatnonzero(bad)
        new = [np.zeros((0, 2), dtype=np.int64) for _ in split]
        for lv in np.unique(point_level[rows]):
            sel = rows[point_level[rows] == lv]
            new[lv] = cells_union(lv, m, point_cell[sel])
        point_level[rows] += 1
        point_cell[rows] = np.floor(G[rows] * np.ldexp(1.0, point_level[rows])[:, None]).astype(np.int64)
        while len(split) <= int(point_level.max()) + 1:
            split.append(np.zeros((0, 2), dtype=np.int64))
            new.append(np.zeros((0, 2), dtype=np.int64))
        _refuse_too_deep(point_level, max_level, G, base)
        block_parents(new, rows)
    else:  # pragma: no cover - the fixpoint is reached in a few rounds
        raise RuntimeError("internal error: well-separation did not converge")
    # one more split of each point's square: the warp picks its vertex among four
    # half-size tiles (the block around it is uniform, so balance still holds)
    for lv in np.unique(point_level):
        rows = np.flatnonzero(point_level == lv)
        split[lv] = cells_union(lv, m, split[lv], point_cell[rows])
    while len(split) > 1 and not len(split[-1]):
        split.pop()
    jobs = [lambda: SeparatedTree(m, split, point_level, point_cell)]
    if radius is not None:
        grow = None
        if proxy is not None:            # proxies keep their radius, the others grow to a square
            grow = np.where(proxy, support[2], radius * np.ldexp(1.0, -point_level))
        # (the leaves are listed on one thread while the supports grow on the other)
        jobs.append(lambda: expand_supports(support[1], support[2], point_level, cap, grow, base))
    tree, *grown = _threads.run(lambda job: job(), jobs)
    tree.proxy = proxy
    if radius is not None:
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
