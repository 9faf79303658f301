"""The angle-bounded quadtree triangulation (Section 3.2, Theorem 4; after Bern,
Eppstein and Gilbert's no-small-angle quadtree).

Construction, step by step (each step is vectorised over points, cells or tiles):

1. *Root squares* (Section 3.2, "choose a root square or collection of root
   squares"): the coordinate frame is rotated so its first axis follows the long
   diagonal (the diameter) of the input; a single row of ``m <= n`` equal squares
   of side ``S`` is laid along it, with ``S`` at least twice the points' height
   across the diagonal and at least the diagonal's length over ``n - 1`` (so at
   most ``n`` squares), and with a margin of ``S / 4`` around the points (the
   hull is well separated from the outside of the initial squares).
2. *Well separation* (BEG): a cell holding a point is split while any other point
   lies in the ``(2 R + 1) x (2 R + 1)`` block of same-size cells around it, or
   while its ``3 x 3`` block leaves the row.  ``R = 2``, so the warps of step 5
   (radius one square) of different points never overlap.
3. *Strengthened balance* (Section 3.2, first bullet): leaves touching at a side
   or a corner differ by at most one level; the split sets are closed under this
   rule by the bottom-up ripple of :mod:`ndtree.tree` (rebuilt here for a row of
   roots from integer cell sets).  Then BEG's requirement that a point's square be
   surrounded by empty squares of the *same* size: if a cell of the ``3 x 3``
   block around a point's square was split (by balance), the point's square is
   split too, and balance is restored again, until nothing changes.
4. *Tiles* (Fig. 6): every empty square is replaced by a tile from
   :mod:`planar._tiles`, chosen by the sizes of its neighbours through its corners:
   a corner is *fine* when a smaller leaf touches it.  Every side carries its
   midpoint and a quarter point next to each fine corner, so both sides of a
   square corner start with segments of equal length (the reason is in
   :mod:`planar._tiles`: with unequal first segments no triangulation keeps all
   angles in [36, 80]).  Sides are shared consistently because the subdivision of
   a segment depends only on its end points.
5. *Warping* (Section 3.2, last bullet): each point's square is split once more,
   the tile vertex of those four half-size tiles nearest the point is moved onto
   it, and the tile vertices around it follow a tent-shaped displacement of
   radius one square, so the distortion is spread over the ``3 x 3`` block.
6. *Local optimisation* (not in the paper): the warp alone leaves angles in about
   [34, 85.5] (about one triangle per point outside [36, 80]); a vectorised
   pattern search (:func:`improve_angles`) moves the Steiner vertices inside the
   points' 3 x 3 blocks until every angle is back in [36, 80].  It only ever
   improves the worst angle of a star, so it cannot invert a triangle; where it
   cannot reach the bounds it stops (never seen on the test catalogue).

Measured (tests/datasets catalogue, n = 1000): every angle in [36.0, 80.0] on
every dataset except ``tiny_separation`` (pairs 1e-12 apart: [35.97, 80.82]),
where float64 rounding of the rotated Steiner coordinates -- triangles there
are only ~100 ulps across -- moves angles by up to a degree; pairs 1e-9 apart
stay within [36, 80].  Steiner points: O(n + k) as in Theorem 4 but with a large
constant, 235 to 665 per input point (about 340 on uniform input; 3800 with
pairs 1e-9 apart, which need ~30 extra levels each), from the 5 x 5
separation and the tiles' interior vertices.  Triangle's ``q30`` uses 1.8 per
point (with angles up to 120).  Time on this 2-core machine: 5 s for 10^4
uniform points, 80 s and 11.5 GB for 10^5 (3.4e7 Steiner points; Triangle
``q30``: 1.2 s) -- the cost follows the output size.


Output: ``points[:n]`` are the input (bitwise), Steiner points follow; the domain
is the row of root squares (a rectangle in the rotated frame, a
:class:`~planar.domain.ConvexPolygon` in input coordinates).
"""
from __future__ import annotations

import time

import numpy as np

from ndtree._input import as_points
from ndtree._keys import unique as _unique
from ndtree.check import _RowIndex, _group_rows

from . import _tiles
from .quadtree import diameter_pair
from .domain import ConvexPolygon, convex_hull_ccw
from .result import PlanarTriangulation

__all__ = ["angle_bounded", "build_quadtree_triangulation", "Frame", "separated_tree", "corner_bits",
           "tile_mesh", "warp", "improve_angles", "SEPARATION"]

#: Crowding radius R of step 2: a point is alone in the (2R+1)^2 block of cells
#: around its square.  With 2, two points' squares are >= 3 cells apart, so their
#: warps (radius one square around a vertex of the square) are disjoint.  (R = 1
#: with a half-square warp saves ~28% of the Steiner points but leaves angles in
#: [32.6, 85.5] after the local optimisation: measured, not adopted.)
SEPARATION = 2

#: Radius of the uniform block (step 3): the 3 x 3 squares around a point's square
#: are leaves of its size, so the warp's support holds only leaves of known
#: position (and step 5 finds their vertices by grid keys).
UNIFORM = 1

#: Grid resolution needed by the vertices: leaf corners and quarter points live two
#: levels below a leaf; float64 must resolve them in the rotated frame.
_SUB = 2


class Frame:
    """The rotated frame of Section 3 and the row of root squares (Section 3.2).

    ``to_grid(x)`` maps input coordinates to grid units (root squares are unit
    squares ``[i, i + 1] x [0, 1]``, ``0 <= i < m``); ``to_world(g)`` maps back.

    Parameters
    ----------
    points : (n, 2) float64
    mode : {"count", "height"}
        "count" (Section 3.2): the side is at least the diagonal over ``n - 1``, so
        there are at most ``n`` squares, and at least twice the height, with a
        quarter-square margin all round.  "height" (Section 3.3): the side is
        4/3 of the height (an eighth of a square of margin above and below), and
        at most ``4 n`` squares.
    """

    def __init__(self, points: np.ndarray, mode: str = "count"):
        P = np.asarray(points, dtype=np.float64)
        n = len(P)
        hull = convex_hull_ccw(P)
        i, j = _diameter_pair(P, hull)
        c = P.mean(axis=0)
        d = P[j] - P[i]
        d = d / float(np.abs(d).max() or 1.0)
        L = float(np.hypot(*d))
        if not L > 0:
            raise ValueError("all points coincide")
        e = d / L
        # exactly axis-parallel diameters stay exactly axis-parallel (no rounding)
        if e[1] == 0:
            e = np.array([1.0, 0.0])
        elif e[0] == 0:
            e = np.array([0.0, 1.0])
        self.e = e
        self.f = np.array([-e[1], e[0]])
        self.c = c
        U = self._rotate(P)
        u1, v1 = U.min(axis=0)
        u2, v2 = U.max(axis=0)
        width, height = u2 - u1, v2 - v1
        if mode == "count":
            # Section 3.2: margins of a quarter square (BEG's "central four of 16")
            mu = 0.25
            S = max(height / (1 - 2 * mu), width / max(n - 1, 1))
            m = int(np.ceil(width / S + 2 * mu - 1e-12))
        elif mode == "height":
            # Section 3.3: side proportional to the height, margins of an eighth
            # (the tree refines a few levels more near the row's edges instead)
            mu = 0.125
            S0 = height / (1 - 2 * mu)
            m = max(1, int(np.ceil(width / S0 + 2 * mu - 1e-12)) if S0 > 0 else 4 * n)
            m = min(m, 4 * n)
            # one square fewer, slightly larger, may cover less area
            unit = max(S0, width)            # compare areas in units of unit**2 (no overflow)
            cands = [(k * (max(S0, width / (k - 2 * mu)) / unit) ** 2, k) for k in {max(1, m - 1), m}]
            m = min(cands)[1]
            S = max(S0, width / (m - 2 * mu))
        else:
            raise ValueError(f"unknown frame mode {mode!r}")
        self.mu = mu
        self.S = float(S)
        self.m = max(m, 1)
        # centre the points in the row
        self.u0 = 0.5 * (u1 + u2) - 0.5 * self.m * self.S
        self.v0 = 0.5 * (v1 + v2) - 0.5 * self.S
        self.width, self.height = float(width), float(height)
        self.hull = hull

    def _rotate(self, X):
        Y = np.asarray(X, dtype=np.float64) - self.c
        return np.stack([Y @ self.e, Y @ self.f], axis=-1)

    def to_grid(self, X):
        U = self._rotate(X)
        return np.stack([(U[..., 0] - self.u0) / self.S, (U[..., 1] - self.v0) / self.S], axis=-1)

    def to_world(self, G):
        G = np.asarray(G, dtype=np.float64)
        u = self.u0 + self.S * G[..., 0]
        v = self.v0 + self.S * G[..., 1]
        return self.c + u[..., None] * self.e + v[..., None] * self.f

    def domain(self, height=1.0):
        """The row ``[0, m] x [0, height]`` as a ConvexPolygon in input coordinates."""
        corners = np.array([[0.0, 0.0], [self.m, 0.0], [self.m, height], [0.0, height]])
        return ConvexPolygon(self.to_world(corners))

    def hull_area(self, P, units=False):
        """Area of the input's convex hull, in input units (``units=True``: in units
        of the root square, S**2, which cannot overflow)."""
        h = P[self.hull]
        if len(h) < 3:
            return 0.0
        x, y = (h[:, 0] - h[:, 0].mean()) / self.S, (h[:, 1] - h[:, 1].mean()) / self.S
        a = float(0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))
        if units:
            return a
        with np.errstate(over="ignore"):
            return a * self.S * self.S


def _diameter_pair(P, hull):
    """The long diagonal of Section 3: planar.quadtree's exact rotating calipers."""
    if len(hull) < 2:
        order = np.lexsort((P[:, 1], P[:, 0]))
        return int(order[0]), int(order[-1])
    return diameter_pair(P, hull)


# ----------------------------------------------------------------------------- the tree

def _offsets(r):
    a = np.arange(-r, r + 1)
    return np.stack(np.meshgrid(a, a, indexing="ij"), axis=-1).reshape(-1, 2).astype(np.int64)


_NEIGH = np.array([[-1, -1], [-1, 0], [-1, 1], [0, -1], [0, 1], [1, -1], [1, 0], [1, 1]], dtype=np.int64)


def _unique_cells(c):
    if not len(c):
        return c.reshape(0, 2)
    order, starts, _ = _group_rows(np.ascontiguousarray(c, dtype=np.int64))
    return c[order[starts]]


def _in_row(c, level, m):
    return (c[:, 0] >= 0) & (c[:, 0] < (m << level)) & (c[:, 1] >= 0) & (c[:, 1] < (1 << level))


class SeparatedTree:
    """Leaves of a balanced quadtree over a row of ``m`` unit root squares.

    Attributes
    ----------
    m : int
    split : list of (k, 2) int64
        Split cells per level.
    leaf_anchor : (L, 2) int64, leaf_level : (L,) int64
    point_level : (n,) int64, point_cell : (n, 2) int64
        The leaf holding each point (half-open cells).
    """

    def __init__(self, m, split, point_level, point_cell):
        self.m = m
        self.split = split
        self.point_level = point_level
        self.point_cell = point_cell
        self.index = [(_RowIndex(s) if len(s) else None) for s in split]
        anchors, levels = [], []
        roots = np.stack([np.arange(m, dtype=np.int64), np.zeros(m, dtype=np.int64)], axis=1)
        anchors.append(roots[~self.is_split(roots, 0)])
        levels.append(np.zeros(len(anchors[-1]), dtype=np.int64))
        kids = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.int64)
        for lv, s in enumerate(split):
            if not len(s):
                continue
            ch = ((s << 1)[:, None, :] + kids[None]).reshape(-1, 2)
            ch = ch[~self.is_split(ch, lv + 1)]
            anchors.append(ch)
            levels.append(np.full(len(ch), lv + 1, dtype=np.int64))
        self.leaf_anchor = np.concatenate(anchors)
        self.leaf_level = np.concatenate(levels)

    @property
    def leaf_index(self):
        if getattr(self, "_leaf_index", None) is None:
            self._leaf_index = _RowIndex(np.concatenate([self.leaf_level[:, None], self.leaf_anchor], axis=1))
        return self._leaf_index

    def leaf_of(self, level, cells):
        """Leaf ids of cells given by level and anchor (-1 where not a leaf)."""
        return self.leaf_index.find(np.concatenate([np.asarray(level)[:, None], cells], axis=1))

    @property
    def depth(self):
        return int(self.leaf_level.max())

    def is_split(self, cells, level):
        if level >= len(self.index) or self.index[level] is None or not len(cells):
            return np.zeros(len(cells), dtype=bool)
        return self.index[level].find(cells) >= 0


def _balance_full(split, m):
    """Close split sets under the strengthened balance rule (Section 3.2), bottom-up:
    a split cell's eight same-size neighbours must exist, so their parents split."""
    for lv in range(len(split) - 1, 0, -1):
        a = split[lv]
        if not len(a):
            continue
        nb = (a[:, None, :] + _NEIGH[None]).reshape(-1, 2)
        nb = nb[_in_row(nb, lv, m)]
        par = np.concatenate([a >> 1, nb >> 1])
        split[lv - 1] = _unique_cells(np.concatenate([split[lv - 1], par]))
    return split


def separated_tree(G, m, *, separation=SEPARATION, uniform=UNIFORM, max_level=None):
    """The well-separated, fully balanced quadtree of BEG on grid points ``G (n, 2)``.

    Steps 2 and 3 of the module docstring.  ``max_level`` bounds the depth
    (float64 resolution); points still crowded there raise ValueError.
    """
    n = len(G)
    if max_level is None:
        max_level = 50 - int(np.ceil(np.log2(max(m, 1))))
    point_level = np.full(n, -1, dtype=np.int64)
    point_cell = np.zeros((n, 2), dtype=np.int64)
    split = []
    blocks = _offsets(uniform)
    crowd = _offsets(separation)
    active = np.arange(n)
    level = 0
    while active.size:
        if level > max_level:
            c = np.floor(G[active] * 2.0 ** level).astype(np.int64)
            order, starts, counts = _group_rows(c)
            raise ValueError(
                f"points {sorted(int(active[i]) for i in order[:2])} are too close to separate "
                f"within float64 resolution ({max_level} levels below the root squares)")
        c = np.floor(G[active] * 2.0 ** level).astype(np.int64)
        order, starts, counts = _group_rows(c)
        cells = c[order[starts]]
        idx = _RowIndex(cells)
        total = np.zeros(len(c), dtype=np.int64)
        for off in crowd:
            hit = idx.find(c + off)
            total += np.where(hit >= 0, counts[np.maximum(hit, 0)], 0)
        W, H = m << level, 1 << level
        inside = ((c[:, 0] - uniform >= 0) & (c[:, 0] + uniform < W)
                  & (c[:, 1] - uniform >= 0) & (c[:, 1] + uniform < H))
        sep = (total == 1) & inside
        done = active[sep]
        point_level[done] = level
        point_cell[done] = c[sep]
        split.append(_unique_cells(c[~sep]))
        active = active[~sep]
        level += 1
    split.append(np.zeros((0, 2), dtype=np.int64))
    _add_block_parents(split, point_level, point_cell, blocks)
    # Step 3: balance, then keep each point's 5 x 5 block uniform, to a fixpoint.
    for _ in range(64):
        split = _balance_full(split, m)
        idx = [(_RowIndex(s) if len(s) else None) for s in split]
        bad = np.zeros(n, dtype=bool)
        for off in blocks:
            q = point_cell + off
            for lv in np.unique(point_level):
                rows = np.flatnonzero(point_level == lv)
                if idx[lv] is not None:
                    bad[rows] |= idx[lv].find(q[rows]) >= 0
        if not bad.any():
            break
        rows = np.flatnonzero(bad)
        for lv in np.unique(point_level[rows]):
            sel = rows[point_level[rows] == lv]
            split[lv] = _unique_cells(np.concatenate([split[lv], point_cell[sel]]))
        point_level[rows] += 1
        point_cell[rows] = np.floor(G[rows] * np.ldexp(1.0, point_level[rows])[:, None]).astype(np.int64)
        while len(split) <= int(point_level.max()) + 1:
            split.append(np.zeros((0, 2), dtype=np.int64))
        if int(point_level.max()) > max_level:
            raise ValueError("points too close to separate within float64 resolution")
        _add_block_parents(split, point_level[rows], point_cell[rows], blocks)
    else:  # pragma: no cover - the fixpoint is reached in a few rounds
        raise RuntimeError("internal error: well-separation did not converge")
    # one more split of each point's square: the warp picks its vertex among four
    # half-size tiles (the block around it is uniform, so balance still holds)
    for lv in np.unique(point_level):
        rows = np.flatnonzero(point_level == lv)
        split[lv] = _unique_cells(np.concatenate([split[lv], point_cell[rows]]))
    while len(split) > 1 and not len(split[-1]):
        split.pop()
    return SeparatedTree(m, split, point_level, point_cell)


def _add_block_parents(split, point_level, point_cell, blocks):
    """Each point's block cells must exist: their parents are split."""
    for lv in np.unique(point_level):
        if lv == 0:
            continue
        rows = np.flatnonzero(point_level == lv)
        q = (point_cell[rows][:, None, :] + blocks[None]).reshape(-1, 2) >> 1
        split[lv - 1] = _unique_cells(np.concatenate([split[lv - 1], q]))


# ----------------------------------------------------------------------------- tiles

def corner_bits(tree: SeparatedTree):
    """(L, 4) bool: corner k of each leaf (c0=(0,0), c1=(1,0), c2=(1,1), c3=(0,1))
    touches a smaller leaf, i.e. one of the same-size cells around it is split."""
    a, lv = tree.leaf_anchor, tree.leaf_level
    out = np.zeros((len(a), 4), dtype=bool)
    # the 8 same-size neighbours; corner k is touched by three of them
    nb_split = np.zeros((len(a), 3, 3), dtype=bool)
    for level in np.unique(lv):
        rows = np.flatnonzero(lv == level)
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                if dx == 0 and dy == 0:
                    continue
                q = a[rows] + np.array([dx, dy])
                nb_split[rows, dx + 1, dy + 1] = tree.is_split(q, int(level))
    for k, (cx, cy) in enumerate([(0, 0), (1, 0), (1, 1), (0, 1)]):
        xs = (0, 1) if cx == 0 else (1, 2)
        ys = (0, 1) if cy == 0 else (1, 2)
        out[:, k] = (nb_split[:, xs[0], ys[0]] | nb_split[:, xs[0], ys[1]]
                     | nb_split[:, xs[1], ys[0]] | nb_split[:, xs[1], ys[1]])
    return out


class _VertexIndex:
    """Exact lookup of grid vertices ``(X, Y)`` at the mesh's key level: one packed
    int64 key when ``X`` and ``Y`` fit (the common case), else row hashing."""

    def __init__(self, rows, xbits, ybits):
        self.packed = xbits + ybits <= 62
        self.ybits = ybits
        if self.packed:
            self.keys = (rows[:, 0] << ybits) | rows[:, 1]       # sorted: rows come sorted
        else:
            self.index = _RowIndex(rows)

    def find(self, X, Y):
        X = np.asarray(X, dtype=np.int64)
        Y = np.asarray(Y, dtype=np.int64)
        if not self.packed:
            return self.index.find(np.stack([X.ravel(), Y.ravel()], axis=1)).reshape(X.shape)
        q = (X << self.ybits) | Y
        pos = np.searchsorted(self.keys, q)
        pos = np.minimum(pos, len(self.keys) - 1)
        return np.where(self.keys[pos] == q, pos, -1)


def _sorted_unique_rows(K, xbits, ybits):
    """``(unique rows sorted, inverse)`` for int64 rows (X, Y)."""
    if xbits + ybits <= 62:
        key = (K[:, 0] << ybits) | K[:, 1]
        u, inv = _unique(key, return_inverse=True)
        return np.stack([u >> ybits, u & ((1 << ybits) - 1)], axis=1), inv
    order, starts, counts = _group_rows(K)
    uid = np.empty(len(K), dtype=np.int64)
    uid[order] = np.repeat(np.arange(len(starts)), counts)
    u = K[order[starts]]
    # _group_rows groups by hash; sort the groups lexicographically for determinism
    o = np.lexsort((u[:, 1], u[:, 0]))
    rank = np.empty(len(o), dtype=np.int64)
    rank[o] = np.arange(len(o))
    return u[o], rank[uid]


class Mesh:
    """Tile mesh in grid units: ``coords (V, 2)`` (grid vertices first, sorted by
    key, then each leaf's interior vertices), ``tris (T, 3)`` counter-clockwise,
    ``tri_leaf (T,)``; per leaf the first id and number of its interior vertices
    (``leaf_interior``, ``leaf_nint``) and of its triangles (``leaf_tri``,
    ``leaf_ntri``); ``key_index``: ``(lookup of grid vertices, key level)``."""

    def __init__(self, coords, tris, key_index, tri_leaf, leaf_interior, leaf_nint):
        self.leaf_interior = leaf_interior      # id of each leaf's first interior vertex
        self.leaf_nint = leaf_nint              # number of interior vertices of each leaf
        self.coords = coords
        self.tris = tris
        self.key_index = key_index
        self.tri_leaf = tri_leaf


def tile_mesh(tree: SeparatedTree, tiles=None):
    """Replace every leaf by the tile of its corner configuration (step 4).

    Boundary vertices of tiles (corners, midpoints, quarter points) are identified
    exactly by integer coordinates on the grid two levels below the deepest leaf;
    interior tile vertices belong to one leaf each.  Leaves are handled per
    configuration (16 groups), each group by broadcasting its tile over its leaves.
    """
    tiles = _tiles.TILES if tiles is None else tiles
    a, lv = tree.leaf_anchor, tree.leaf_level
    D = tree.depth + _SUB
    bits = corner_bits(tree)
    config = bits[:, 0] * 1 + bits[:, 1] * 2 + bits[:, 2] * 4 + bits[:, 3] * 8
    groups = [(cfg, np.flatnonzero(config == cfg)) for cfg in range(16)]
    groups = [(cfg, rows) for cfg, rows in groups if len(rows)]
    # pass 1: grid-vertex keys of every tile, deduplicated exactly
    key_rows = []
    for cfg, rows in groups:
        qb = tiles[cfg].grid
        shift = (D - _SUB - lv[rows])[:, None]
        X = ((4 * a[rows, 0])[:, None] + qb[None, :, 0]) << shift
        Y = ((4 * a[rows, 1])[:, None] + qb[None, :, 1]) << shift
        key_rows.append(np.stack([X.ravel(), Y.ravel()], axis=1))
    K = np.concatenate(key_rows)
    del key_rows
    ybits = D + 1
    xbits = D + 1 + int(tree.m).bit_length()
    ukeys, uid = _sorted_unique_rows(K, xbits, ybits)
    del K
    nb = len(ukeys)
    # pass 2: interior vertices and triangles
    icoords, tris, tri_leaf = [], [], []
    leaf_int = np.zeros(len(a), dtype=np.int64)
    leaf_nint = np.zeros(len(a), dtype=np.int64)
    leaf_tri = np.zeros(len(a), dtype=np.int64)
    leaf_ntri = np.zeros(len(a), dtype=np.int64)
    kslot = 0
    n_int = 0
    n_tri = 0
    for cfg, rows in groups:
        t = tiles[cfg]
        kb, ki = len(t.grid), len(t.interior)
        scale = np.ldexp(1.0, -lv[rows])
        icoords.append(((a[rows][:, None, :] + t.interior[None]) * scale[:, None, None]).reshape(-1, 2))
        # per leaf: the global ids of its tile's vertices (grid ones first), then one gather
        ids = np.empty((len(rows), kb + ki), dtype=np.int64)
        ids[:, :kb] = uid[kslot:kslot + len(rows) * kb].reshape(-1, kb)
        ids[:, kb:] = (nb + n_int) + np.arange(len(rows) * ki, dtype=np.int64).reshape(-1, ki)
        tris.append(ids[:, t.tris].reshape(-1, 3))
        tri_leaf.append(np.repeat(rows, len(t.tris)))
        leaf_int[rows] = nb + n_int + np.arange(len(rows)) * ki
        leaf_nint[rows] = ki
        leaf_tri[rows] = n_tri + np.arange(len(rows)) * len(t.tris)
        leaf_ntri[rows] = len(t.tris)
        kslot += len(rows) * kb
        n_int += len(rows) * ki
        n_tri += len(rows) * len(t.tris)
    bcoords = np.ldexp(ukeys.astype(np.float64), -D)
    coords = np.concatenate([bcoords] + icoords)
    mesh = Mesh(coords, np.concatenate(tris), (_VertexIndex(ukeys, xbits, ybits), D),
                np.concatenate(tri_leaf), leaf_int, leaf_nint)
    mesh.leaf_tri, mesh.leaf_ntri = leaf_tri, leaf_ntri
    return mesh


# ----------------------------------------------------------------------------- warping

def _grid_block(c, lv, lo, span, sub, D, index):
    """Vertex ids (n, (span*2^sub + 1)^2) of the grid positions of the ``span x span``
    block of level-``lv`` cells whose lowest cell is ``c + lo``, at ``sub`` levels below
    (``-1`` where no vertex)."""
    k = span * (1 << sub) + 1
    i = np.arange(k)
    sh = (D - lv - sub)[:, None]
    X = ((((c[:, 0] + lo) << sub)[:, None] + i[None]) << sh)
    Y = ((((c[:, 1] + lo) << sub)[:, None] + i[None]) << sh)
    XX = np.repeat(X, k, axis=1)
    YY = np.tile(Y, (1, k))
    return index.find(XX, YY)


def _interior_block(mesh, leaf, width):
    """Interior vertex ids (n, L * width) of leaves ``leaf (n, L)`` (``-1`` padding)."""
    j = np.arange(width)
    ids = mesh.leaf_interior[leaf][..., None] + j
    ok = (leaf[..., None] >= 0) & (j < mesh.leaf_nint[leaf][..., None])
    return np.where(ok, ids, -1).reshape(len(leaf), -1)


def warp(mesh: Mesh, tree: SeparatedTree, G: np.ndarray, radius: float = 1.0):
    """Step 5: move, for every point, the nearest tile vertex of its square onto it.

    The point's separated square C (level ``point_level``) was split once more
    (``separated_tree``), so the candidates are the vertices of four half-size
    tiles: the nearest is within about a tenth of C's side.  Vertices within
    Chebyshev distance ``radius`` (in units of C's side) of the moved vertex
    follow the tent displacement ``(p - v0) * (1 - dist / radius)``, so the
    distortion is spread over the 3 x 3 block around C.  Warp supports of
    different points are disjoint (separation >= 2 squares between them, radius
    <= 1), so displacements never add up.

    Returns ``(v0, coords, movable, inner, block_tris)``: the vertex each point
    takes, the displaced grid coordinates of all vertices, which Steiner vertices
    the warp moved, which lie strictly inside some point's 3 x 3 block, and the
    triangles of those blocks.
    """
    n = len(G)
    lv = tree.point_level
    c = tree.point_cell
    s = np.ldexp(1.0, -lv)
    index, D = mesh.key_index
    kids = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.int64)
    child = (2 * c[:, None, :] + kids[None]).reshape(-1, 2)
    cleaf = tree.leaf_of(np.repeat(lv + 1, 4), child).reshape(n, 4)
    if np.any(cleaf < 0):  # pragma: no cover
        raise RuntimeError("internal error: a point's square was not split for the warp")
    # candidates: vertices of C's four child tiles (grid three levels below C, and interiors)
    cand = np.concatenate([_grid_block(c, lv, 0, 1, 3, D, index),
                           _interior_block(mesh, cleaf, int(mesh.leaf_nint[cleaf].max()))], axis=1)
    d2 = ((mesh.coords[np.maximum(cand, 0)] - G[:, None, :]) ** 2).sum(-1)
    d2[cand < 0] = np.inf
    v0 = cand[np.arange(n), np.argmin(d2, axis=1)]
    ref0 = mesh.coords[v0]
    disp = G - ref0
    # the warp support: vertices of the 3 x 3 block around C
    offs = _offsets(1)
    offs = offs[np.any(offs != 0, axis=1)]
    nleaf = tree.leaf_of(np.repeat(lv, 8), (c[:, None, :] + offs[None]).reshape(-1, 2)).reshape(n, 8)
    width = int(max(mesh.leaf_nint[np.maximum(nleaf, 0)].max(), mesh.leaf_nint[cleaf].max()))
    aff = np.concatenate([_grid_block(c, lv, -1, 3, 2, D, index), cand[:, :81],
                          _interior_block(mesh, nleaf, width), cand[:, 81:]], axis=1)
    ok = aff >= 0
    pid = np.broadcast_to(np.arange(n)[:, None], aff.shape)[ok]
    aff = aff[ok]
    r = np.abs(mesh.coords[aff] - ref0[pid]).max(axis=1) / (radius * s[pid])
    w = np.clip(1.0 - r, 0.0, 1.0)
    coords = mesh.coords.copy()
    # repeated ids get identical values, so plain assignment is exact
    coords[aff] = mesh.coords[aff] + disp[pid] * w[:, None]
    coords[v0] = G
    movable = np.zeros(len(coords), dtype=bool)
    movable[aff[w > 0]] = True
    movable[v0] = False
    # for the local optimisation: the triangles of each block's leaves, and the
    # Steiner vertices strictly inside a block (their whole star is in the block)
    local = mesh.coords[aff] * np.ldexp(1.0, lv[pid])[:, None] - c[pid]
    inner = np.zeros(len(coords), dtype=bool)
    inner[aff[np.all((local > -1) & (local < 2), axis=1)]] = True
    inner[v0] = False
    blk_leaves = np.concatenate([nleaf.ravel(), cleaf.ravel()])
    self_tris = _leaf_tris(mesh, blk_leaves[blk_leaves >= 0])
    return v0, coords, movable, inner, self_tris


def _leaf_tris(mesh, leaf):
    """Ids of the triangles of leaves ``leaf`` (each leaf's triangles are contiguous)."""
    start, cnt = mesh.leaf_tri[leaf], mesh.leaf_ntri[leaf]
    return np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt - start, cnt)


def _tri_violation(V, lo, hi):
    """Worst violation of [lo, hi] (degrees) over the angles of triangles ``V (..., 3, 2)``,
    negative when all angles are inside (a margin); +inf for non-positive orientation.

    Computed from cosines (no arctan): ``(cos t - cos lo) / sin lo`` and
    ``(cos hi - cos t) / sin hi`` are first-order exact near the bounds, where the
    comparisons of the local optimisation happen, and monotone in ``t`` everywhere.
    """
    ax, ay = V[..., 1, 0] - V[..., 0, 0], V[..., 1, 1] - V[..., 0, 1]      # edge 0 -> 1
    bx, by = V[..., 2, 0] - V[..., 1, 0], V[..., 2, 1] - V[..., 1, 1]      # edge 1 -> 2
    cx, cy = V[..., 0, 0] - V[..., 2, 0], V[..., 0, 1] - V[..., 2, 1]      # edge 2 -> 0
    la = ax * ax + ay * ay
    lb = bx * bx + by * by
    lc = cx * cx + cy * cy
    cr = ax * by - ay * bx
    with np.errstate(invalid="ignore", divide="ignore"):
        c0 = -(ax * cx + ay * cy) / np.sqrt(la * lc)
        c1 = -(ax * bx + ay * by) / np.sqrt(la * lb)
        c2 = -(bx * cx + by * cy) / np.sqrt(lb * lc)
    cmax = np.maximum(np.maximum(c0, c1), c2)        # smallest angle
    cmin = np.minimum(np.minimum(c0, c1), c2)        # largest angle
    clo, slo = np.cos(np.radians(lo)), np.sin(np.radians(lo))
    chi, shi = np.cos(np.radians(hi)), np.sin(np.radians(hi))
    v = np.maximum((cmax - clo) / slo, (chi - cmin) / shi) * (180.0 / np.pi)
    return np.where(cr > 0, v, np.inf)


def _tri_violation_idx(X, T, lo, hi, chunk=1 << 16):
    """:func:`_tri_violation` of triangles ``X[T]``, in cache-sized chunks."""
    out = np.empty(len(T))
    for i in range(0, len(T), chunk):
        out[i:i + chunk] = _tri_violation(X[T[i:i + chunk]], lo, hi)
    return out


def improve_angles(coords, tris, movable, lo=36.0, hi=80.0, *, iters=40, seed=0, look=None):
    """Local optimisation after the warp (a vectorised pattern search).

    Vertices in ``movable`` that belong to a triangle with an angle outside
    ``[lo, hi]`` -- and their neighbours -- are moved to improve the worst angle of
    their star: each round an independent set of them (no two share a triangle;
    chosen by random priorities) tries eight moves of its own step length and the
    centroid of its link, and keeps the best if it improves the star's worst angle
    (the step grows after a success and halves after a failure).  Moving only
    independent vertices makes every accepted move an exact improvement of the
    stars involved, so the worst angle never gets worse and no triangle inverts.
    Works on the compacted sub-mesh of the stars involved.  ``look`` (triangle ids,
    optional) says where violations can be and must contain the whole star of
    every movable vertex; by default every triangle is examined.
    """
    X = coords.copy()
    rng = np.random.default_rng(seed)
    look = np.arange(len(tris)) if look is None else np.asarray(look)
    T2 = tris[look]
    viol = _tri_violation_idx(X, T2, lo, hi)
    bad = look[viol > 0]
    if not len(bad):
        return X
    near = np.zeros(len(X), dtype=bool)
    near[T2.ravel()] = True
    cand = np.zeros(len(X), dtype=bool)
    cand[tris[bad].ravel()] = True
    ring = cand[T2].any(axis=1)                   # grow by one ring: neighbours make room
    cand[T2[ring].ravel()] = True
    cand &= movable & near              # a vertex of ``near`` has its whole star in T2
    if not cand.any():
        return X
    star_t = np.flatnonzero(cand[T2].any(axis=1))
    # compact: local vertex numbering of the stars' vertices
    used, Tl = _unique(T2[star_t].ravel(), return_inverse=True)
    Tl = Tl.reshape(-1, 3)
    Xl = X[used]
    cl = cand[used]
    flat = Tl.ravel()
    owner = np.repeat(np.arange(len(Tl)), 3)
    keep = cl[flat]
    fv, ft = flat[keep], owner[keep]
    order = np.argsort(fv, kind="stable")
    fv, ft = fv[order], ft[order]
    start = np.flatnonzero(np.concatenate([[True], fv[1:] != fv[:-1]]))
    verts = fv[start]                                         # candidate vertices (local ids)
    cnt = np.diff(np.append(start, len(fv)))
    slot_all = np.repeat(np.arange(len(verts)), cnt)
    e = np.concatenate([Tl[:, [0, 1]], Tl[:, [1, 2]], Tl[:, [2, 0]]])
    e = e[cl[e[:, 0]] & cl[e[:, 1]]]
    el = np.sqrt(((Xl[Tl] - Xl[np.roll(Tl, 1, axis=1)]) ** 2).sum(-1)).mean(axis=1)
    h = np.add.reduceat(el[ft], start) / cnt
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    dirs = np.stack([np.cos(ang), np.sin(ang)], 1)
    step = np.full(len(verts), 0.06)          # per vertex, in units of its star's mean edge
    corner_all = Tl[ft] == fv[:, None]
    tv_all = _tri_violation_idx(Xl, Tl, lo, hi)
    for _ in range(iters):
        worst = np.maximum.reduceat(tv_all[ft], start)
        active = np.zeros(len(Xl), dtype=bool)
        active[verts[worst > 0]] = True
        if not active.any():
            break
        nb = e[active[e[:, 0]] | active[e[:, 1]]]
        active[nb.ravel()] = True
        active &= cl
        pr = rng.random(len(Xl))
        top = active.copy()
        ea = e[active[e[:, 0]] & active[e[:, 1]]]
        lose = np.where(pr[ea[:, 0]] < pr[ea[:, 1]], ea[:, 0], ea[:, 1])
        top[lose] = False
        sel = top[verts]
        sv = verts[sel]
        rows = sel[slot_all]
        tv, tt = fv[rows], ft[rows]
        Vt = Xl[Tl[tt]]
        corner = corner_all[rows]
        first = np.flatnonzero(np.concatenate([[True], tv[1:] != tv[:-1]]))
        best_v = worst[sel]
        best_d = np.zeros((len(sv), 2))
        nrow = np.diff(np.append(first, len(tv)))
        slot = np.repeat(np.arange(len(sv)), nrow)
        cen = np.add.reduceat(Vt.sum(axis=1) - Xl[tv], first) / (2 * nrow)[:, None] - Xl[sv]
        hs = (h * step)[sel][:, None]
        for d in [cen] + [d * hs for d in dirs]:
            Vn = Vt + corner[..., None] * d[slot][:, None, :]
            ww = np.maximum.reduceat(_tri_violation(Vn, lo, hi), first)
            better = ww < best_v - 1e-9
            best_v = np.where(better, ww, best_v)
            best_d = np.where(better[:, None], d, best_d)
        Xl[sv] += best_d
        moved = np.any(best_d != 0, axis=1)
        # refresh the violations of the triangles around moved vertices
        mt = tt[moved[slot]]
        tv_all[mt] = _tri_violation(Xl[Tl[mt]], lo, hi)
        step[np.flatnonzero(sel)[moved]] = np.minimum(step[np.flatnonzero(sel)[moved]] * 1.5, 0.25)
        step[np.flatnonzero(sel)[~moved]] *= 0.5
    X[used] = Xl
    return X


# ----------------------------------------------------------------------------- assembly

def assemble(P, frame, mesh, v0, coords, tree, *, variant, stats, domain):
    """Input points first (bitwise), Steiner points after; ccw triangles."""
    n = len(P)
    V = len(coords)
    out_index = np.full(V, -1, dtype=np.int64)
    out_index[v0] = np.arange(n)
    steiner = np.flatnonzero(out_index < 0)
    out_index[steiner] = n + np.arange(len(steiner))
    W = frame.to_world(coords[steiner])
    points = np.concatenate([P, W])
    T = out_index[mesh.tris]
    # tiles are counter-clockwise in grid coordinates; the frame is a rotation (det +1)
    return PlanarTriangulation(points, T.astype(np.intp, copy=False), n, None, variant=variant, stats=stats,
                               domain=domain)


def build_quadtree_triangulation(P, frame, *, separation=SEPARATION, warp_radius=1.0,
                                 variant="angle-bounded", improve=True):
    """Steps 2-5 on the rotated frame ``frame``, then the local optimisation of the
    warped vertices; shared by :func:`angle_bounded` and :func:`planar.nonobtuse.nonobtuse`."""
    t0 = time.perf_counter()
    G = frame.to_grid(P)
    tree = separated_tree(G, frame.m, separation=separation)
    t1 = time.perf_counter()
    mesh = tile_mesh(tree)
    t2 = time.perf_counter()
    v0, coords, movable, inner, block_tris = warp(mesh, tree, G, warp_radius)
    t3 = time.perf_counter()
    if improve:
        # only the warp distorts tiles, so violations are in the points' blocks; every
        # Steiner vertex strictly inside a block may move (also beyond the warp's
        # support: a triangle straddling its edge needs both sides to give)
        coords = improve_angles(coords, mesh.tris, inner, look=block_tris)
    t4 = time.perf_counter()
    stats = {"m": frame.m, "depth": tree.depth, "leaves": int(len(tree.leaf_level)),
             "root_size": frame.S, "n": len(P),
             "time_tree": t1 - t0, "time_tiles": t2 - t1, "time_warp": t3 - t2, "time_improve": t4 - t3}
    tri = assemble(P, frame, mesh, v0, coords, tree, variant=variant, stats=stats, domain=frame.domain())
    tri.stats["steiner"] = tri.n_steiner
    return tri


def angle_bounded(points, *, separation: int = SEPARATION, warp_radius: float = 1.0) -> PlanarTriangulation:
    """The angle-bounded quadtree triangulation of Section 3.2 (Theorem 4).

    Parameters
    ----------
    points : (n, 2) array_like
        Distinct finite points, n >= 2.
    separation : int
        Crowding radius R (step 2), >= 2.
    warp_radius : float
        Support of the warp in squares (step 5), in (0, 1].

    Returns
    -------
    PlanarTriangulation
        ``variant="angle-bounded"``; ``domain`` is the row of root squares;
        ``stats`` holds ``m`` (root squares), ``depth``, ``leaves``, ``time``.

    Examples
    --------
    >>> import numpy as np
    >>> from planar.angle_bounded import angle_bounded
    >>> from ndtree.check import check
    >>> pts = np.random.default_rng(0).random((50, 2))
    >>> tri = angle_bounded(pts)
    >>> check(tri, pts)
    []
    """
    t0 = time.perf_counter()
    P = as_points(points, dim=2)
    if int(separation) != separation or separation < 2:
        raise ValueError(f"separation must be an integer >= 2, got {separation!r}")
    if not 0 < warp_radius <= 1:
        raise ValueError(f"warp_radius must be in (0, 1], got {warp_radius!r}")
    frame = Frame(P, "count")
    tri = build_quadtree_triangulation(P, frame, separation=int(separation), warp_radius=warp_radius)
    tri.stats["time"] = time.perf_counter() - t0
    return tri
