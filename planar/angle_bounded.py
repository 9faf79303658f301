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
   lies in the ``3 x 3`` block of same-size cells around it (``R = 1``), or while
   its ``3 x 3`` block leaves the row; then while the point's *warp support*
   (step 5) meets another point's.  A point's support is the Chebyshev ball
   around its vertex of radius ``d / GRADIENT`` (``d`` the vertex's distance to
   the point, ``GRADIENT = REACH = 0.13``, at most one square;
   :func:`warp_candidates`), so a point close to a tile vertex needs little room;
   of two overlapping supports the larger one's point moves down a level
   (:func:`_support_conflicts`), and once all are disjoint they grow into the
   room left, up to a square (:func:`_expand_supports`).  This replaced the fixed
   *gap* (every other point ``2 (1 + REACH) = 2.26`` squares away,
   :func:`gap_for`, still available as ``separated_tree(gap=...)``): 23.4 instead
   of 29.0 leaves and 253 instead of 311.5 Steiner points per point on uniform
   points, with the same worst slope.  (The gap rule had replaced the 5 x 5 rule,
   ``R = 2``, 7% more Steiner points again.)
3. *Strengthened balance* (Section 3.2, first bullet): leaves touching at a side
   or a corner differ by at most one level; the split sets are closed under this
   rule by the bottom-up ripple of :mod:`ndtree.tree` (rebuilt here for a row of
   roots from sorted packed cell keys per level).  Then BEG's requirement that
   a point's square be surrounded by empty squares of the *same* size: if a cell of the ``3 x 3``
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
   the vertex of the half-size tile holding the point that is nearest in
   Chebyshev distance (within ``REACH`` squares) is moved onto it, and the tile
   vertices around it follow a tent-shaped displacement over the point's support
   (step 2), so no two vertices move apart by more than ``GRADIENT`` times their
   distance.  Supports of different points are disjoint (step 2), so every
   vertex moves for at most one point.
6. *Local optimisation* (not in the paper): the warp alone leaves angles up to
   ~7 degrees outside [36, 80] (1.10 triangles per point outside); a vectorised
   pattern search (:func:`improve_angles`) moves the Steiner vertices inside the
   points' 3 x 3 blocks until every angle is back in [36, 80]: first the
   vertices of the violating triangles alone (110000 at 10^5 points, a third
   left after one round), their neighbours only where the count stops falling
   or once fewer than 1/64 of them are left (42 rounds at 10^5,
   ``stats["improve_rounds"]``; the cap is 200).  It only ever improves the
   worst angle of a star, so it cannot invert a triangle; where it cannot
   reach the bounds it stops and
   ``stats["unrepaired"]`` counts the triangles left outside (0 on the whole
   test catalogue and on 10^4 / 10^5 uniform points).
7. *Rounding* (not in the paper): rotating the Steiner points to output
   coordinates rounds them, which matters where tiles are only a few hundred
   ulps of the largest coordinate across (pairs 1e-12 apart, deep trees far from
   the origin): there the triangles of the deepest leaves are checked in output
   coordinates and the local optimisation runs once more on the violating ones
   (:func:`_repair_rounding`, ``stats["rounding_violations"]`` and
   ``stats["rounding_unrepaired"]``).

Leaves, mesh keys and the points of step 5 are processed in Z order (leaves by
their lowest corner, tile boundary vertices by interleaved-bit keys), so sorts
see long runs and lookups and gathers stay local; listing each leaf's own grid
vertices (those of its half-open square) leaf by leaf even gives them sorted,
so the tile mesh needs no sort of its vertex keys (:func:`tile_mesh`).

Measured (tests/datasets catalogue, n = 1000): every angle in [36.0, 80.0] on
every dataset, ``tiny_separation`` (pairs 1e-12 apart) included: there step 7
repairs 102 triangles that rounding had moved up to half a degree outside
(measured on exact coordinate differences; [36.03, 79.999] after it); pairs
needing more than ``MAX_LEVEL_BITS - ceil(log2 m)``
levels raise ValueError (for (0, 0), (0, 1e-14), (0, 1) rounding alone had
given [37.5, 82.9]) -- ``log2 (M / S)`` instead of ``log2 m`` when the largest
coordinate ``M`` is more squares than the row is long (input far from the
origin: the output's rounding is relative to ``M``; a pair 1e-11 apart next to
1e4 used to come out with angles up to 83 degrees).  Steiner points: O(n + k)
as in Theorem 4 but with a large constant, 135 to 549 per input point (264 on
the catalogue's uniform set; 5094 with pairs 1e-12 apart, which need ~30 extra levels each).  On 10^4 / 10^5
uniform points: 253.9 / 253.3 per point (the fixed gap before: 312.4 / 311.5),
about 23.4 leaves per point times 10.8 vertices per leaf; a config-0 tile
cannot have fewer than its 4 interior vertices (each square corner needs its
own apex, :mod:`planar._tiles`), so the constant is set by the leaves: a
point's vertex must be within ``GRADIENT`` of its support's radius, and the
tiles around it graded from there.  Triangle's ``q30`` uses 1.8 per point (with
angles up to 120).  Times: see the README (``benchmarks/bench_planar.py``).
The cost follows the output size (5.1e7 triangles at 10^5) and, on the
machines measured, fresh memory: a page touched for the first time costs ~10
microseconds there, so the pipeline reuses cache-sized pieces and avoids
numpy's buffered ``np.take(..., out=)`` (``mode="clip"``).

Output: ``points[:n]`` are the input (bitwise), Steiner points follow; the domain
is the row of root squares (a rectangle in the rotated frame, a
:class:`~planar.domain.ConvexPolygon` in input coordinates).
"""
from __future__ import annotations

import math
import time

import numpy as np

from ndtree import _budget, _memory, _threads
from ndtree._input import as_points
from ndtree._keys import argsort as _argsort, dilate, dilated_add, ranges as _ranges, undilate, unique as _unique
from ndtree._rows import RowIndex, group_rows

from . import _tiles, rectangles
from .quadtree import diameter_pair
from .domain import ConvexPolygon, convex_hull_ccw
from .result import PlanarTriangulation

__all__ = ["angle_bounded", "build_quadtree_triangulation", "Frame", "separated_tree", "corner_bits",
           "tile_mesh", "warp", "improve_angles", "gap_for", "SEPARATION", "REACH"]

#: Crowding radius R of step 2: a point is alone in the (2R+1)^2 block of cells
#: around its square.  R = 1 (the 3 x 3 block the warp works in); the disjointness
#: of warps comes from the gap rule (:func:`gap_for`), not from R.  (R = 2 alone
#: allowed warp centres 1.75 squares apart, less than the 2 two supports need,
#: and costs 7% more Steiner points.)
SEPARATION = 1

#: Chebyshev distance, in units of a point's square, within which the warp finds
#: a tile vertex: the vertices of the four half-size all-coarse tiles of the split
#: square are never farther than 0.125 from a point of the square
#: (tests/test_angle_bounded.py measures it); 0.13 leaves room for rounding.
REACH = 0.13


#: Depth limit of the tree below a unit root square, for a row of ``m <= 2``
#: squares (one level less per doubling of ``m``): pairs about 1e-13 of the
#: diameter apart need it; closer ones raise ValueError ("too close").  At the
#: limit float64 rounding moves angles by up to ~1 degree (tests/datasets'
#: ``tiny_separation``, pairs 1e-12 apart, 43 levels: [35.96, 80.69]).
MAX_LEVEL_BITS = 45


def gap_for(warp_radius=1.0):
    """The fixed gap rule (step 2 before the adaptive supports; ``separated_tree(gap=...)``
    with :func:`warp`'s fixed ``radius``): a point's square of side ``s`` needs every other
    point at Chebyshev distance ``>= 2 (warp_radius + REACH) s``; then the warp
    supports (radius ``warp_radius`` squares around vertices within ``REACH``
    squares of their points) of any two points are disjoint, whatever their
    levels (``|v_p - v_q| >= 2 (r + REACH) max(s_p, s_q) - REACH (s_p + s_q)
    >= r (s_p + s_q)``)."""
    return 2.0 * (warp_radius + REACH)


#: Largest slope of the warp (step 5): a point's support radius is its vertex's
#: Chebyshev distance over this (at most ``warp_radius`` squares), so every warp
#: moves neighbouring vertices apart by at most ``GRADIENT`` times their distance
#: -- the worst case of the fixed radius of one square, where the vertex may be
#: ``REACH`` away -- while a point near a tile vertex needs only a small support.
GRADIENT = REACH


def warp_candidates(G, level, cell, radius=1.0):
    """The tile vertex the warp moves onto each point, and its support radius.

    The point's square (``cell`` at ``level``) is split into four all-coarse
    tiles (the block around it is uniform, step 3); the candidates are the twelve
    vertices of the child tile holding the point (half-open), placed exactly as
    :func:`tile_mesh` places them, and the one nearest in Chebyshev distance ``d``
    is taken (first on ties; ``d <= REACH s``: a tile's vertices cover it within a
    quarter of its side).  Returns ``(index, vertex (n, 2), radius (n,))``: the
    vertex's column among :func:`_leaf_vertices` of the four children (grid
    vertices of children 0-3, then their interior ones), its grid coordinates,
    and the support radius ``min(d / GRADIENT, radius s)``."""
    t = _tiles.TILES[0]
    n = len(G)
    sc = np.ldexp(1.0, -(level + 1))
    a = np.floor(G / sc[:, None]).astype(np.int64)
    a = np.clip(a, 2 * cell, 2 * cell + 1)                   # the child (level + 1) holding the point
    kid = (a[:, 0] - 2 * cell[:, 0]) + 2 * (a[:, 1] - 2 * cell[:, 1])
    pos = np.concatenate([t.grid / 4.0, t.interior])          # (12, 2) in child units
    # as tile_mesh: (anchor + q / 4) * scale for grid vertices, (anchor + interior) * scale
    cand = (a[:, None, :] + pos[None]) * sc[:, None, None]
    d = np.abs(cand - G[:, None, :]).max(axis=2)
    j = np.argmin(d, axis=1)
    rows = np.arange(n)
    v = cand[rows, j]
    ng, ni = len(t.grid), len(t.interior)
    col = np.where(j < ng, ng * kid + j, 4 * ng + ni * kid + (j - ng))
    return col, v, np.minimum(d[rows, j] / GRADIENT, radius * np.ldexp(1.0, -level))


def _near_pairs(v, level, cap, rows=None, base=None):
    """Pairs ``(p, q)``, ``p != q``, that may have ``|v_p - v_q| < cap_p + cap_q``
    (Chebyshev; ``cap`` a function of the level, non-increasing), each from the
    side of the coarser point (``level[p] <= level[q]``; pairs of one level come
    both ways), found within ``2 cap_p`` of ``v_p``, level by level.  Other points
    are outside a point's empty 3 x 3 block, so the pairs are O(n) in all (a
    single search radius for all levels would pair a coarse point's radius with
    every point of a dense cluster).  With ``rows``: only pairs with an end in
    ``rows``.  ``base = (G, kd)`` (optional): the searches run on points ``G``
    (``kd``, their cKDTree, is built once by the caller and reused) within the
    radius widened by the points' largest offset ``|v - G|`` in squares of their
    level: a superset of the pairs (the callers compare ``|v_p - v_q|`` exactly)."""
    from scipy.spatial import cKDTree
    empty = (np.zeros(0, dtype=np.int64),) * 2
    if len(v) < 2:
        return empty
    ps, qs = [], []
    levels = np.unique(level)
    if base is None:
        X, kd_all, rho = v, None, 0.0
    else:
        X, kd_all = base
        # |v_p - v_q| <= |G_p - G_q| + (rho_p s_p + rho_q s_q) <= |G_p - G_q| + 2 rho s_p
        rho = float((np.abs(v - X).max(axis=1) * np.ldexp(1.0, level)).max())

    def radius(L):
        return (2 * cap(L) + 2 * rho * math.ldexp(1.0, -L)) * (1 + 1e-9)

    if rows is None:
        kd_all = cKDTree(X) if kd_all is None else kd_all
        for L in levels.tolist():
            A = np.flatnonzero(level == L)
            i, j = _pairs_within(X[A], kd_all, radius(L))
            ps.append(A[i])
            qs.append(j)
    else:
        rows = np.asarray(rows, dtype=np.int64)
        if not len(rows):
            return empty
        kd_all = cKDTree(X) if kd_all is None else kd_all
        v = X
        top = int(level[rows].max())
        for L in levels[levels <= top].tolist():
            r = radius(L)
            mine = rows[level[rows] == L]          # a row as the coarser end
            if len(mine):
                i, j = _pairs_within(v[mine], kd_all, r)
                ps.append(mine[i])
                qs.append(j)
            finer = rows[level[rows] >= L]         # a row as the finer end
            A = np.flatnonzero(level == L)
            i, j = _pairs_within(v[A], cKDTree(v[finer]), r)
            ps.append(A[i])
            qs.append(finer[j])
    p, q = np.concatenate(ps), np.concatenate(qs)
    keep = (p != q) & (level[q] >= level[p])
    return p[keep], q[keep]


def _pairs_within(Q, kd, r):
    """Pairs ``(i, j)``: the points ``kd.data[j]`` within Chebyshev distance ``r`` of
    ``Q[i]``; many queries in two halves on threads (scipy's pair search holds
    no lock: at 10^5 points 0.125 -> 0.086 s a call)."""
    from scipy.spatial import cKDTree

    def pairs(lo_hi):
        lo, hi = lo_hi
        pr = cKDTree(Q[lo:hi]).sparse_distance_matrix(kd, r, p=np.inf, output_type="ndarray")
        return pr["i"].astype(np.int64) + lo, pr["j"].astype(np.int64)

    k = len(Q)
    parts = [(0, k)] if k < _PAIR_SPLIT else [(0, k // 2), (k // 2, k)]
    out = _threads.run(pairs, parts)
    return np.concatenate([i for i, _ in out]), np.concatenate([j for _, j in out])


#: queries above which :func:`_pairs_within` splits its search in two
_PAIR_SPLIT = 1 << 13


def _support_conflicts(v, R, level, cap, rows=None, base=None):
    """Points whose warp support (open Chebyshev ball of radius ``R <= cap`` around
    ``v``) meets another's: of each overlapping pair (``|v_p - v_q| < R_p + R_q``),
    the one with the larger radius (both on a tie).  With ``rows``: among the pairs
    with an end in ``rows`` (the others are known disjoint); ``base``: see
    :func:`_near_pairs`."""
    bad = np.zeros(len(v), dtype=bool)
    p, q = _near_pairs(v, level, cap, rows, base)
    hit = np.abs(v[p] - v[q]).max(axis=1) < (R[p] + R[q]) * (1 + 1e-9)
    p, q = p[hit], q[hit]
    bad[p[R[p] >= R[q]]] = True
    bad[q[R[q] >= R[p]]] = True
    return bad


def _expand_supports(v, R, level, cap, grow=None, base=None):
    """Grow the disjoint supports ``R`` towards ``cap(level)`` (a point's square
    times the warp radius) where there is room: a smaller slope distorts the tiles
    less.  Every pair that could meet at full size splits the slack
    ``|v_p - v_q| - R_p - R_q >= 0`` in proportion to the room each has
    (``cap - R``), so the grown radii still sum to at most the distance; each
    point keeps its smallest share.  ``grow`` (optional, per point): the caps to grow
    to, when they are not ``cap(level)`` (proxies keep their radius); ``base``:
    see :func:`_near_pairs`."""
    c = cap(level) if grow is None else grow
    out = c.copy()
    p, q = _near_pairs(v, level, cap, base=base)
    d = np.abs(v[p] - v[q]).max(axis=1)
    near = d < (c[p] + c[q]) * (1 + 1e-9)
    p, q, d = p[near], q[near], d[near]
    room_p, room_q = c[p] - R[p], c[q] - R[q]
    slack = np.maximum(d - R[p] - R[q], 0.0)
    tot = room_p + room_q
    with np.errstate(invalid="ignore", divide="ignore"):
        share_p = np.where(tot > 0, slack * room_p / tot, 0.0)
        share_q = np.where(tot > 0, slack * room_q / tot, 0.0)
    # (1 - 1e-12): the shares' rounding may not push a pair's sum past its distance
    np.minimum.at(out, p, R[p] + share_p * (1 - 1e-12))
    np.minimum.at(out, q, R[q] + share_q * (1 - 1e-12))
    return np.maximum(np.minimum(out, c), np.minimum(R, c))


def _proxy_offset(G, level, cell):
    """A proxy's Chebyshev distance to the centre of its square, in squares."""
    sc = np.ldexp(1.0, np.asarray(level))
    return np.abs(G * sc[:, None] - (cell + 0.5)).max(axis=1)


def _proxy_block(G, level, cell):
    """Block radius (squares) of proxies: the support ``(1/2 + d / GRADIENT) s``
    (:func:`_supports`) fits in the block's ``b + 1/2`` squares."""
    return np.maximum(np.ceil(_proxy_offset(G, level, cell) / GRADIENT), 1).astype(np.int64)


def _supports(G, level, cell, radius, proxy=None):
    """:func:`warp_candidates`, except for proxies (``proxy``, a mask, optional):
    their vertex is the centre of their square (the common corner of its four
    tiles) and their support radius ``s / 2 + d / GRADIENT`` (the square moves
    rigidly by ``d <= s / 2``, the taper beyond has slope ``GRADIENT``)."""
    col, v, R = warp_candidates(G, level, cell, radius)
    if proxy is not None and proxy.any():
        i = np.flatnonzero(proxy)
        s = np.ldexp(1.0, -level[i])
        centre = (2 * cell[i] + 1) * np.ldexp(1.0, -(level[i] + 1))[:, None]
        col[i] = _CENTRE_COL
        v[i] = centre
        # (1/2 + d / GRADIENT) squares: within the block of _proxy_block squares
        R[i] = (0.5 + _proxy_offset(G[i], level[i], cell[i]) / GRADIENT) * s
    return col, v, R


#: Column of a square's centre among :func:`_leaf_vertices` of its four children:
#: corner (1, 1) of child 0.
_CENTRE_COL = int(np.flatnonzero(np.all(_tiles.TILES[0].grid == 4, axis=1))[0])


def _update_support(support, rows, G, level, cell, radius, proxy=None):
    """Recompute :func:`_supports` in place for the points ``rows``."""
    if len(rows):
        for out, val in zip(support, _supports(G[rows], level[rows], cell[rows], radius,
                                               None if proxy is None else proxy[rows])):
            out[rows] = val


#: Radius of the uniform block (step 3): the 3 x 3 squares around a point's square
#: are leaves of its size, so the warp's support holds only leaves of known
#: position (and step 5 finds their vertices by grid keys).
UNIFORM = 1

#: Largest block radius of a cluster's proxy point (:mod:`planar.clusters`): the
#: block of same-size leaves around its square holds the warp that translates the
#: square's four tiles rigidly onto the cluster's centre (a displacement ``d`` of up
#: to half a square, tapering at slope ``GRADIENT`` over ``d / GRADIENT <= 3.85``
#: squares beyond it); a proxy's block radius is ``ceil(d / GRADIENT)`` squares
#: (:func:`_proxy_block`), at least 1.
PROXY_BLOCK = 4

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
        at most ``4 n`` squares (or ``row_cap``, when runs of empty squares are
        merged into rectangles, :mod:`planar.rectangles`; collinear input keeps
        ``4 n``).
    row_cap : int, optional
        "height" only: the largest number of squares.
    """

    #: The world coordinates are the output's (a cluster's batch frame maps them
    #: again, so its rounding is not repaired there; :func:`_repair_rounding`).
    output = True

    def __init__(self, points: np.ndarray, mode: str = "count", *, row_cap=None):
        P = np.asarray(points, dtype=np.float64)
        n = len(P)
        self.magnitude = float(np.abs(P).max())         # the largest coordinate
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
            cap = 4 * n
            if row_cap is not None and S0 > 0:
                # rectangles' near-right angles need the side above 2^-22 of the
                # coordinates' magnitude (planar.rectangles: float64 margin)
                cap = max(cap, int(min(row_cap, width / (2.0 ** -22 * self.magnitude))))
            m = max(1, int(np.ceil(min(width / S0, cap) + 2 * mu - 1e-12)) if S0 > 0 else 4 * n)
            m = min(m, cap)
            # one square fewer, slightly larger, may cover less area
            unit = max(S0, width)            # compare areas in units of unit**2 (no overflow)
            cands = [(k * (max(S0, width / (k - 2 * mu)) / unit) ** 2, k) for k in {max(1, m - 1), m}]
            m = min(cands)[1]
            S = max(S0, width / (m - 2 * mu))
        else:
            raise ValueError(f"unknown frame mode {mode!r}")
        if not S > 0:
            # among subnormals the side (an extent over the row length) rounds to 0:
            # no grid of Section 3.2/3.3 exists at these coordinates
            raise ValueError(f"points {sorted([int(i), int(j)])} are too close to separate within "
                             "float64 resolution at these coordinates (the root squares' side rounds to 0 "
                             f"at an extent of {max(width, height)!r}); scale the points up by a power of two "
                             "(exact) and the result back")
        self.mu = mu
        self.S = float(S)
        self.m = max(m, 1)
        # centre the points in the row
        self.u0 = 0.5 * (u1 + u2) - 0.5 * self.m * self.S
        self.v0 = 0.5 * (v1 + v2) - 0.5 * self.S
        self.width, self.height = float(width), float(height)
        self.hull = hull
        # float64 resolution of the output, in bits above the root square: the row's
        # length or the coordinates' magnitude (far from the origin), in squares
        self.level_bits = int(np.ceil(np.log2(max(self.m, self.magnitude / self.S, 1.0))))

    def _rotate(self, X):
        Y = np.asarray(X, dtype=np.float64) - self.c
        return np.stack([Y @ self.e, Y @ self.f], axis=-1)

    def to_grid(self, X):
        U = self._rotate(X)
        return np.stack([(U[..., 0] - self.u0) / self.S, (U[..., 1] - self.v0) / self.S], axis=-1)

    def to_world(self, G, out=None):
        """Grid units to input coordinates; ``out`` may be ``G`` itself ((k, 2) float64)."""
        G = np.asarray(G, dtype=np.float64)
        u = self.u0 + self.S * G[..., 0]
        v = self.v0 + self.S * G[..., 1]
        if out is None:
            return self.c + u[..., None] * self.e + v[..., None] * self.f
        for k in range(2):
            np.multiply(u, self.e[k], out=out[..., k])
            out[..., k] += self.c[k]
            out[..., k] += v * self.f[k]
        return out

    def to_world_inplace(self, G, chunk=1 << 15):
        """:meth:`to_world` of a (k, 2) float64 ``G`` written over ``G`` (the same
        arithmetic), in cache-sized chunks, 16 a task on threads (disjoint rows)."""
        def task(i0):
            for i in range(i0, min(len(G), i0 + 16 * chunk), chunk):
                g = G[i:i + chunk]
                u = self.u0 + self.S * g[:, 0]
                v = self.v0 + self.S * g[:, 1]
                for k in range(2):
                    np.multiply(u, self.e[k], out=g[:, k])
                    g[:, k] += self.c[k]
                    g[:, k] += v * self.f[k]

        _threads.run(task, range(0, len(G), 16 * chunk), work=2 * len(G))
        return G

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

def _rows(A, idx):
    """``A[idx]`` for a 2-D ``A`` through ``np.take`` (several times faster than
    fancy indexing of rows in numpy 2.4)."""
    idx = np.asarray(idx)
    return np.take(A, idx.ravel(), axis=0).reshape(idx.shape + A.shape[1:])


def _set_rows(A, idx, V):
    """``A[idx] = V`` for a C-contiguous (k, 2) ``A``, as two 1-D scatters."""
    flat = A.reshape(-1)
    flat[2 * idx] = V[:, 0]
    flat[2 * idx + 1] = V[:, 1]


def _offsets(r):
    a = np.arange(-r, r + 1)
    return np.stack(np.meshgrid(a, a, indexing="ij"), axis=-1).reshape(-1, 2).astype(np.int64)


_NEIGH = np.array([[-1, -1], [-1, 0], [-1, 1], [0, -1], [0, 1], [1, -1], [1, 0], [1, 1]], dtype=np.int64)


def _in_row(c, level, m):
    return (c[:, 0] >= 0) & (c[:, 0] < (m << level)) & (c[:, 1] >= 0) & (c[:, 1] < (1 << level))


def _packable(level, m):
    """Cells of ``level`` in a row of ``m`` roots fit one int64 key ``x << (level+1) | y``."""
    return 2 * level + 2 + int(m).bit_length() <= 62


class _CellIndex:
    """The sorted set of distinct cells of one level; ``find`` gives positions or -1.

    One packed int64 key per cell (sort-based, see :mod:`ndtree._keys`) when the
    level allows, else the exact row hashing of :class:`ndtree._rows.RowIndex`.
    ``cells`` holds the distinct cells in key order.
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
        ok = _in_row(q, self.level, self.m)
        if not self.packed:
            return np.where(ok, self.index.find(q), -1)
        k = np.where(ok, (q[:, 0] << (self.level + 1)) | q[:, 1], -1)
        pos = np.minimum(np.searchsorted(self.keys, k), len(self.keys) - 1)
        return np.where(ok & (self.keys[pos] == k), pos, -1)


def _cells_union(level, m, *parts):
    """Distinct cells of ``level`` among the arrays ``parts`` (key order)."""
    c = np.concatenate([np.asarray(p, dtype=np.int64).reshape(-1, 2) for p in parts])
    return _CellIndex(c, level, m).cells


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
        self.index = [_CellIndex(s, lv, m) for lv, s in enumerate(split)]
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
        order = _z_order(anchor, level, m)
        self.leaf_anchor, self.leaf_level = _rows(anchor, order), np.take(level, order)
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        self._leaf_idx = {}
        s0 = 0
        for a_l, l_l in zip(anchors, levels):
            if len(a_l):
                ix = _CellIndex(a_l, int(l_l[0]), m, first=True)
                ix.first = rank[s0 + ix.first]          # sorted position -> leaf id
                self._leaf_idx[int(l_l[0])] = ix
            s0 += len(a_l)

    def leaf_of(self, level, cells):
        """Leaf ids of cells given by level and anchor (-1 where not a leaf)."""
        level = np.asarray(level, dtype=np.int64)
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        out = np.full(len(cells), -1, dtype=np.int64)
        for lv in np.unique(level):
            if int(lv) not in self._leaf_idx:
                continue
            rows = np.flatnonzero(level == lv)
            ix = self._leaf_idx[int(lv)]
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


def _z_order(anchor, level, m):
    """Permutation sorting cells (any levels) by the Z order of their lowest corner
    (ties, which nested cells cannot have among leaves, by level); x-major order
    where the finest grid needs more than 31 bits."""
    if not len(anchor):
        return np.zeros(0, dtype=np.int64)
    D = int(level.max())
    X = anchor[:, 0] << (D - level)
    Y = anchor[:, 1] << (D - level)
    if D + int(m).bit_length() <= 31:
        return _argsort(dilate(X, 2) | (dilate(Y, 2) << 1))
    return np.lexsort((Y, X))


def _parents_around(a, lv, m):
    """Parents (level ``lv - 1``) of the cells ``a`` of level ``lv`` and of their
    eight same-size neighbours in the row: the 2 x 2 parents on each cell's side
    of its own parent (a left child's left neighbour has the parent to the left)."""
    p = a >> 1
    sx = 2 * (a[:, 0] & 1) - 1
    sy = 2 * (a[:, 1] & 1) - 1
    q = np.concatenate([p, np.stack([p[:, 0] + sx, p[:, 1]], axis=1), np.stack([p[:, 0], p[:, 1] + sy], axis=1),
                        np.stack([p[:, 0] + sx, p[:, 1] + sy], axis=1)])
    return q[_in_row(q, lv - 1, m)]


def _balance_full(split, m, new=None):
    """Close split sets under the strengthened balance rule (Section 3.2), bottom-up:
    a split cell's eight same-size neighbours must exist, so their parents split.

    ``new`` (optional, per level): cells to add to a split set that is already
    closed; only they are propagated, then merged in (``new`` is consumed)."""
    if new is None:
        for lv in range(len(split) - 1, 0, -1):
            if len(split[lv]):
                split[lv - 1] = _cells_union(lv - 1, m, split[lv - 1], _parents_around(split[lv], lv, m))
        return split
    for lv in range(len(new) - 1, 0, -1):
        if len(new[lv]):
            new[lv - 1] = _cells_union(lv - 1, m, new[lv - 1], _parents_around(new[lv], lv, m))
    for lv, a in enumerate(new):
        if len(a):
            split[lv] = _cells_union(lv, m, split[lv], a)
    return split


def separated_tree(G, m, *, separation=SEPARATION, uniform=UNIFORM, gap=0.0, max_level=None, radius=None,
                   proxy=None, min_level=0):
    """The well-separated, fully balanced quadtree of BEG on grid points ``G (n, 2)``.

    Steps 2 and 3 of the module docstring.  ``max_level`` bounds the depth
    (float64 resolution); points still crowded there raise ValueError.  With
    ``radius`` (the warp's largest support, in squares) the supports are the
    adaptive ones of :func:`warp_candidates` and a point whose support meets
    another's is split further (:func:`_support_conflicts`), instead of the fixed
    ``gap`` rule; the tree then records each point's support (``warp_index``,
    ``warp_vertex``, ``warp_radius``).  ``proxy`` (a mask, optional, with
    ``radius``): points standing for clusters (:mod:`planar.clusters`): every other
    point is :data:`PROXY_BLOCK` squares away, the block of :func:`_proxy_block`
    squares around the proxy's square is uniform, and the support is
    :func:`_supports`'.  ``min_level``: every leaf is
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
    blocks = _offsets(uniform)
    crowd = _offsets(separation)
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
            u[pa] = _proxy_block(G[active[pa]], np.full(len(pa), level), c[pa])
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
                idx = _CellIndex(c, level, m, counts=True)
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
                every = _CellIndex(np.floor(G * 2.0 ** level).astype(np.int64), level, m, counts=True)
                total = np.zeros(len(pr), dtype=np.int64)
                for off in _offsets(PROXY_BLOCK):
                    hit = every.find(c[pr] + off)
                    total += np.where(hit >= 0, every.counts[np.maximum(hit, 0)], 0)
                sep[pr] &= total == 1
        done = active[sep]
        point_level[done] = level
        point_cell[done] = c[sep]
        split.append(_CellIndex(c[~sep], level, m).cells)
        active = active[~sep]
        level += 1
    split.append(np.zeros((0, 2), dtype=np.int64))
    while len(split) < min_level + 1:
        split.append(np.zeros((0, 2), dtype=np.int64))
    for lv in range(min_level):
        every = np.stack(np.meshgrid(np.arange(m << lv), np.arange(1 << lv), indexing="ij"), -1).reshape(-1, 2)
        split[lv] = _cells_union(lv, m, split[lv], every)
    def block_groups(rows):
        """``rows`` grouped by block: (rows, offsets) pairs (proxies by radius)."""
        if proxy is None:
            return [(rows, blocks)]
        out = [(rows[~proxy[rows]], blocks)]
        pr = rows[proxy[rows]]
        b = _proxy_block(G[pr], point_level[pr], point_cell[pr])
        out += [(pr[b == r], _offsets(int(r))) for r in np.unique(b)]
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

        support = _supports(G, point_level, point_cell, radius, proxy)

        def separate_supports():
            """The split cells that moving the points down adds, per level."""
            added = [np.zeros((0, 2), dtype=np.int64) for _ in split]
            rows = np.flatnonzero(_support_conflicts(support[1], support[2], point_level, cap, base=base))
            while len(rows):        # ends: every round moves a point down, and depth is bounded
                for lv in np.unique(point_level[rows]):
                    sel = rows[point_level[rows] == lv]
                    added[lv] = _cells_union(lv, m, added[lv], point_cell[sel])     # its square splits
                point_level[rows] += 1
                _refuse_too_deep(point_level, max_level, G, base)
                point_cell[rows] = np.floor(G[rows] * np.ldexp(1.0, point_level[rows])[:, None]).astype(np.int64)
                while len(added) <= int(point_level.max()) + 1:
                    added.append(np.zeros((0, 2), dtype=np.int64))
                block_parents(added, rows)
                _update_support(support, rows, G, point_level, point_cell, radius, proxy)
                rows = np.flatnonzero(_support_conflicts(support[1], support[2], point_level, cap, rows, base))
            return added

        # (the split cells so far are balanced on one thread meanwhile: the closure
        # of the union is the closure of the first set plus the added cells)
        added, split = _threads.run(lambda job: job(), (separate_supports, lambda: _balance_full(split, m)))
        for lst in (split, added):
            while len(lst) < max(len(split), len(added)):
                lst.append(np.zeros((0, 2), dtype=np.int64))
        split = _balance_full(split, m, added)
        balanced = True
    # Step 3: balance, then keep each point's 3 x 3 block uniform, to a fixpoint.
    new = None                      # after the first round only new split cells propagate
    moved = None                    # the points moved down in the round before
    for _ in range(256):
        def balance_and_blocks(split=split, new=new, moved=moved):
            """Balance, then the points whose blocks meet a split cell."""
            if new is not None or not balanced:
                split = _balance_full(split, m, new)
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
                    idx = _CellIndex(split[lv], lv, m)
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
                _update_support(support, moved, G, point_level, point_cell, radius, proxy)
                return _support_conflicts(support[1], support[2], point_level, cap, moved, base)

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
            new[lv] = _cells_union(lv, m, point_cell[sel])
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
        split[lv] = _cells_union(lv, m, split[lv], point_cell[rows])
    while len(split) > 1 and not len(split[-1]):
        split.pop()
    jobs = [lambda: SeparatedTree(m, split, point_level, point_cell)]
    if radius is not None:
        grow = None
        if proxy is not None:            # proxies keep their radius, the others grow to a square
            grow = np.where(proxy, support[2], radius * np.ldexp(1.0, -point_level))
        # (the leaves are listed on one thread while the supports grow on the other)
        jobs.append(lambda: _expand_supports(support[1], support[2], point_level, cap, grow, base))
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
        ix = _CellIndex(point_cell[rows], lv, m, first=True)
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
        split[lv - 1] = _cells_union(lv - 1, m, split[lv - 1], q)


# ----------------------------------------------------------------------------- tiles

def corner_bits(tree: SeparatedTree):
    """(L, 4) bool: corner k of each leaf (c0=(0,0), c1=(1,0), c2=(1,1), c3=(0,1))
    touches a smaller leaf, i.e. one of the same-size cells around it is split.

    Found from the split cells' side: each looks up its eight same-size
    neighbours among the leaves and marks the corners it touches (a third as
    many lookups as the leaves asking about their neighbours: a quadtree has
    about a third as many split cells as leaves)."""
    a, lv = tree.leaf_anchor, tree.leaf_level
    out = np.zeros((len(a), 4), dtype=bool)
    corners = [(0, 0), (1, 0), (1, 1), (0, 1)]
    # the corners of a leaf that a split neighbour at offset (dx, dy) touches: those
    # with dx in {-1, 0} (cx = 0) or {0, 1} (cx = 1), and likewise dy
    touched = [[k for k, (cx, cy) in enumerate(corners)
                if dx in ((-1, 0) if cx == 0 else (0, 1)) and dy in ((-1, 0) if cy == 0 else (0, 1))]
               for dx, dy in _NEIGH]

    def piece(task):              # on threads (ndtree._threads): rows set to True only
        level, r0 = task
        ix = tree._leaf_idx[level]          # the leaves of the level: anchor -> leaf id
        sp = tree.split[level][r0:r0 + _CORNER_PIECE]
        for (dx, dy), ks in zip(_NEIGH, touched):
            pos = ix.find(sp - np.array([dx, dy]))
            leaf = np.take(ix.first, pos[pos >= 0])
            for k in ks:
                out[leaf, k] = True

    # pieces of the split cells of every level with leaves (balanced over threads)
    tasks = [(lvl, r0) for lvl in np.unique(lv).tolist() if lvl < len(tree.split) and lvl in tree._leaf_idx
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
        :func:`_id_dtype`) in the first half of an int64 buffer, and this widens
        them in place, from the end: int64 entries ``[a, b)`` with ``a = ceil(b / 2)``
        cover int32 entries ``[2a, 2b)``, at or past ``b``, so they never
        overwrite an entry not yet read; each such range is converted in pieces
        on threads.  The first range is the buffer's second half, which
        :meth:`begin_output` fills while the local optimisation still reads the
        int32 ids (at 10^5 points the peak is then 0.3 GB higher, 2.6 GB, than
        widening after it, and ~0.5 s are off the critical path)."""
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


def _id_dtype(n_ids):
    """int32 for fewer than 2^30 vertices (half the memory of the 5e7-triangle mesh
    at 10^5 points; flat coordinate indices ``2 id + 1`` fit too), else int64."""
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
    a, lv, m = tree.leaf_anchor, tree.leaf_level, tree.m
    shift2 = 2 * (D - _SUB - lv)
    # (the two axes on threads; ``a + 1`` by a dilated add, three operations)
    zx0, zy0 = _threads.run(lambda k: dilate(a[:, k], 2), (0, 1), work=2 * len(a))
    zx = [zx0, dilated_add(zx0, np.int64(1), 2)]
    zy = [zy0 << 1, dilated_add(zy0, np.int64(1), 2) << 1]
    del zx0, zy0
    scale = np.ldexp(1.0, -lv)

    def zq(q):
        return dilate(q[:, 0], 2) | (dilate(q[:, 1], 2) << 1)

    def keys(rows, q):
        """Z keys of the offsets ``q (k, 2)`` (quarter grid, 0..4) of leaves ``rows``."""
        out = np.empty((len(rows), len(q)), dtype=np.int64)
        d, r = q >> 2, q & 3
        low = zq(r)
        for dx, dy in {(int(x), int(y)) for x, y in d}:
            cols = np.flatnonzero((d[:, 0] == dx) & (d[:, 1] == dy))
            za = (zx[dx][rows] | zy[dy][rows]) << 4
            out[:, cols] = (za[:, None] | low[cols][None]) << shift2[rows][:, None]
        return out

    # the row's top and right edges: their vertices are nobody's own
    top_leaf = a[:, 1] + 1 == np.left_shift(1, lv)
    right_leaf = a[:, 0] + 1 == m << lv
    edge = []
    for cfg, rows in groups:
        q = tiles[cfg].grid
        sel = rows[top_leaf[rows] | right_leaf[rows]]
        if len(sel):
            on = ((q[None, :, 1] == 4) & top_leaf[sel][:, None]) | ((q[None, :, 0] == 4) & right_leaf[sel][:, None])
            edge.append(keys(sel, q)[on])
    ekeys = _unique(np.concatenate(edge)) if edge else np.zeros(0, dtype=np.int64)
    own_pos, n_own = {}, np.zeros(len(a), dtype=np.int64)
    for cfg, rows in groups:
        q = tiles[cfg].grid
        pos = np.flatnonzero((q[:, 0] < 4) & (q[:, 1] < 4))
        own_pos[cfg] = pos[np.argsort(zq(q[pos]))]
        n_own[rows] = len(pos)
    ostart = np.cumsum(n_own) - n_own
    N1 = int(n_own.sum())
    nb = N1 + len(ekeys)
    coords = np.empty((nb + n_interior, 2))
    allkeys = np.empty(nb, dtype=np.int64)      # keys by id: the owned ones, then the edge ones
    okeys = allkeys[:N1]
    uid = np.empty(nkey, dtype=_id_dtype(nkey + n_interior))       # (nb <= nkey)
    for (cfg, rows), g0 in zip(groups, g0s):
        pos = own_pos[cfg]
        uid[g0:g0 + len(rows) * len(tiles[cfg].grid)].reshape(len(rows), -1)[:, pos] = \
            ostart[rows][:, None] + np.arange(len(pos))
    # the owned vertices' keys and coordinates, by chunks of leaves in Z order: each
    # chunk's writes stay in one small window of the id range (cache-local scatters)
    cfg_of = np.empty(len(a), dtype=np.int64)
    for cfg, rows in groups:
        cfg_of[rows] = cfg
    # per (config, rank of an owned offset): the offset and its Z key
    n_tab = max(len(p) for p in own_pos.values())
    QX, QY, ZQ = (np.zeros((16, n_tab), dtype=np.int64) for _ in range(3))
    for cfg, pos in own_pos.items():
        q = tiles[cfg].grid[pos]
        QX[cfg, :len(pos)], QY[cfg, :len(pos)], ZQ[cfg, :len(pos)] = q[:, 0], q[:, 1], zq(q)
    QX, QY, ZQ = QX.ravel(), QY.ravel(), ZQ.ravel()
    cfg_tab = cfg_of * n_tab                             # each leaf's row in the flat tables
    leaf_key = ((zx[0] | zy[0]) << 4) << shift2          # ascending: the leaves are in Z order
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

    # (on threads: the chunks write disjoint id ranges)
    _threads.run(lambda l0: own_chunk(l0, min(len(a), l0 + (1 << 14))), range(0, len(a), 1 << 14), work=N1)
    if N1 > 1 and np.any(okeys[1:] <= okeys[:-1]):  # pragma: no cover - see the docstring
        raise RuntimeError("internal error: owned grid vertices are not in Z order")
    coords[N1:nb] = np.ldexp(codec.decode(ekeys).astype(np.float64), -D)
    allkeys[N1:] = ekeys
    # the other references: the owner is the leaf whose Z range holds the key (one
    # search among the leaves' keys, a table ten times smaller than the vertices'),
    # and the id is the owner's first id plus the rank of the offset among its own
    rank_tab = np.full((16, 16), -1, dtype=np.int64)       # (config, Z of an owned offset) -> rank
    for cfg, rows in groups:
        rank_tab[cfg, zq(tiles[cfg].grid[own_pos[cfg]])] = np.arange(len(own_pos[cfg]))
    rank_tab = rank_tab.ravel()                            # (flat: row config << 4)
    for (cfg, rows), g0 in zip(groups, g0s):
        q = tiles[cfg].grid
        other = np.setdiff1d(np.arange(len(q)), own_pos[cfg])
        if not len(other):
            continue
        other = other[np.argsort(zq(q[other]))]
        qo = q[other]
        top_col, right_col = qo[:, 1] == 4, qo[:, 0] == 4
        ug = uid[g0:g0 + len(rows) * len(q)].reshape(len(rows), -1)

        def search(r0, rows=rows, qo=qo, top_col=top_col, right_col=right_col, ug=ug, other=other):
            """Leaves ``rows[r0:]`` (a cache-sized piece, on threads): the ids of their
            other references; False if one has no owner."""
            rr = rows[r0:r0 + _OTHER_PIECE]
            k = keys(rr, qo)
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
    rows_fn = lambda: codec.decode(allkeys)       # noqa: E731
    rows_fn.allkeys, rows_fn.leaf_key = allkeys, leaf_key
    return nb, uid, coords, rows_fn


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
    """
    tiles = _tiles.TILES if tiles is None else tiles
    a, lv = tree.leaf_anchor, tree.leaf_level
    D = tree.depth + _SUB
    bits = corner_bits(tree)
    config = bits[:, 0] * 1 + bits[:, 1] * 2 + bits[:, 2] * 4 + bits[:, 3] * 8
    groups = [(cfg, np.flatnonzero(config == cfg)) for cfg in range(16)]
    groups = [(cfg, rows) for cfg, rows in groups if len(rows)]
    codec = _VertexKeys(D, tree.m)
    packed = codec.mode != "rows"
    # each group writes one contiguous run of keys, interior vertices and triangles
    # (its leaves in Z order); per leaf the start of its run pieces
    sizes = np.array([[len(rows) * len(tiles[cfg].grid), len(rows) * len(tiles[cfg].interior),
                       len(rows) * len(tiles[cfg].tris)] for cfg, rows in groups]).reshape(-1, 3)
    gstart = np.cumsum(sizes, axis=0) - sizes
    n_tri = int(sizes[:, 2].sum())
    # measured peak: 51-52 bytes per triangle at 10^5 points (the triangles, 24 bytes
    # at the end, half of them widened during the local optimisation; the vertices,
    # about half as many; the warp's and the local optimisation's work arrays), 56
    # with a margin
    _memory.ensure_fits(56 * n_tri, f"the tile mesh ({n_tri:.3g} triangles, {len(a):.3g} leaves)")
    # pass 1: grid-vertex keys of every tile, deduplicated exactly
    nkey = int(sizes[:, 0].sum())
    n_int = int(sizes[:, 1].sum())
    if codec.mode == "z":
        nb, uid, coords, rows_fn = _grid_ids_z(tree, groups, tiles, gstart[:, 0], nkey, codec, D, n_int)
    else:
        K = np.empty(nkey, dtype=np.int64) if packed else np.empty((nkey, 2), dtype=np.int64)
        for (cfg, rows), g0 in zip(groups, gstart[:, 0]):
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
        rows_fn = ukeys
        coords = np.empty((nb + n_int, 2))
        coords[:nb] = np.ldexp(ukeys.astype(np.float64), -D)          # exact: integers < 2^53
    # pass 2: interior vertices and triangles (int32 ids in the first half of the
    # int64 output buffer while the vertices allow, see Mesh.tris_intp)
    idt = _id_dtype(nb + n_int)
    tris_buf = np.empty((n_tri, 3), dtype=np.int64)
    tris = tris_buf if idt is np.int64 else tris_buf.reshape(-1).view(idt)[:3 * n_tri].reshape(n_tri, 3)
    # per configuration: the runs' starts and the tile's sizes; per leaf its rank in its group
    start_tab, size_tab = np.zeros((3, 16), dtype=np.int64), np.zeros((3, 16), dtype=np.int64)
    rank = np.empty(len(a), dtype=np.int64)
    writers = []                  # per group: its triangles' writer and its number of leaves
    for (cfg, rows), (g0, i0, t0) in zip(groups, gstart):
        t = tiles[cfg]
        g, k, nt = len(t.grid), len(t.interior), len(t.tris)
        scale = np.ldexp(1.0, -lv[rows])
        i0 += nb
        ci = coords[i0:i0 + len(rows) * k].reshape(len(rows), k, 2)      # written in place

        def interior(r0, ci=ci, rows=rows, scale=scale, t=t):
            r1 = min(len(rows), r0 + (1 << 14))
            np.add(a[rows[r0:r1]][:, None, :], t.interior[None], out=ci[r0:r1])
            ci[r0:r1] *= scale[r0:r1, None, None]

        _threads.run(interior, range(0, len(rows), 1 << 14), work=len(rows) * k * 2)
        # per block of leaves: their vertex ids, then the triangles by a 1-D take
        # with a fixed flat pattern (all cache-resident; several times faster than
        # ``np.take(ids, t.tris, axis=1)`` over the whole group)
        B = min(len(rows), 4096)
        pattern = (np.arange(0, B * (g + k), g + k, dtype=np.int64)[:, None] + t.tris.ravel()[None]).ravel()
        local = np.arange(B * k, dtype=idt).reshape(-1, k)
        tg = tris[t0:t0 + len(rows) * nt].reshape(-1)
        ug = uid[g0:g0 + len(rows) * g]

        def blocks(r_lo, r_hi, B=B, g=g, k=k, nt=nt, i0=i0, pattern=pattern, local=local, tg=tg, ug=ug):
            ids = np.empty((B, g + k), dtype=idt)
            for r0 in range(r_lo, r_hi, B):
                b = min(B, r_hi - r0)
                ids[:b, :g] = ug[r0 * g:(r0 + b) * g].reshape(-1, g)
                np.add(local[:b], i0 + r0 * k, out=ids[:b, g:])        # interior ids of the block
                # (mode="clip": with the default mode numpy writes through a fresh buffer)
                np.take(ids.reshape(-1), pattern[:b * nt * 3], out=tg[r0 * nt * 3:(r0 + b) * nt * 3], mode="clip")

        writers.append((blocks, len(rows)))
        del tg, ug
        start_tab[:, cfg] = i0, g0, t0
        size_tab[:, cfg] = k, g, nt
        rank[rows] = np.arange(len(rows))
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


# ----------------------------------------------------------------------------- warping

def _leaf_vertices(mesh, leaf):
    """Vertex ids (n, k) of the tiles of leaves ``leaf (n, L)``: their grid vertices
    (shared ones repeated) and interior vertices, ``-1`` padding."""
    if not leaf.size:
        return np.zeros((len(leaf), 0), dtype=np.int64)
    ok = leaf >= 0
    lf = np.maximum(leaf, 0)
    wg, wi = int(mesh.leaf_ngrid[lf].max()), int(mesh.leaf_nint[lf].max())
    jg, ji = np.arange(wg), np.arange(wi)
    g = np.where(ok[..., None] & (jg < mesh.leaf_ngrid[lf][..., None]),
                 mesh.leaf_grid[lf][..., None] + jg, -1)
    gid = np.where(g >= 0, mesh.grid_ids[np.maximum(g, 0)], -1)
    iid = np.where(ok[..., None] & (ji < mesh.leaf_nint[lf][..., None]),
                   mesh.leaf_interior[lf][..., None] + ji, -1)
    return np.concatenate([gid.reshape(len(leaf), -1), iid.reshape(len(leaf), -1)], axis=1)


#: points per chunk of :func:`warp` (~66000 (point, vertex) pairs: the chunk's
#: temporaries stay in cache; 2048 points took 1.2-1.8 s at 10^5 points, 256 1.0 s
#: in session 10; in session 12, alternating, 512 and 1024 took 1.26-1.52 s and
#: 256 1.39-1.66 s: half as many numpy calls, each holding the lock for a while)
_WARP_CHUNK = 512

#: points per wave of chunks in :func:`warp` (the moves held at once)
_WARP_WAVE = 32 * _WARP_CHUNK


def warp(mesh: Mesh, tree: SeparatedTree, G: np.ndarray, radius: float = 1.0, *, inplace=False):
    """Step 5: move, for every point, the nearest tile vertex of its square onto it.

    The point's separated square C (level ``point_level``) was split once more
    (``separated_tree``), so the candidates are the vertices of four half-size
    tiles: the nearest is within ``REACH`` (Chebyshev, 0.125 measured) of C's
    side.  Vertices within Chebyshev distance ``R`` of the moved vertex follow
    the tent displacement ``(p - v0) * (1 - dist / R)``.  With a tree built with
    ``radius`` (the default) the vertex and ``R`` are the ones
    :func:`separated_tree` chose and made disjoint (:func:`warp_candidates`);
    with a ``gap`` tree the vertex is the Euclidean-nearest and ``R = radius``
    squares (:func:`gap_for`, built with the same ``radius``).  Either way the
    supports of different points are disjoint, so displacements never add up,
    and lie in the 3 x 3 block around C.  The block's vertices come from its
    leaves' tiles (no searches).

    Returns ``(v0, coords, movable, inner, v0_tris, block_leaves)``:
    the vertex each point takes, the displaced grid coordinates of all vertices,
    which Steiner vertices the warp moved, which lie strictly inside some point's
    3 x 3 block, the triangles of the leaves whose tiles have a point's vertex
    (every triangle at a ``v0``), and the blocks' leaves (ascending; their
    triangles, ``_leaf_tris(mesh, block_leaves)``, are half the mesh at 10^5
    uniform points and are never listed all at once).  ``inplace=True``
    displaces ``mesh.coords`` itself.  Chunks of points run on threads.
    """
    n_all = len(G)
    G_all = G
    # points in Z order of their squares: the vertex lookups below then walk the
    # sorted key table nearly in order (much faster than in input order)
    zo = _z_order(tree.point_cell, tree.point_level, tree.m)
    proxy = getattr(tree, "proxy", None)
    if proxy is not None:
        zo = zo[~proxy[zo]]                 # proxies: _warp_proxies below
    n = len(zo)
    lv = tree.point_level[zo]
    c = tree.point_cell[zo]
    G = G[zo]
    s = np.ldexp(1.0, -lv)
    kids = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.int64)
    child = (2 * c[:, None, :] + kids[None]).reshape(-1, 2)
    cleaf = tree.leaf_of(np.repeat(lv + 1, 4), child).reshape(n, 4)
    if np.any(cleaf < 0):  # pragma: no cover
        raise RuntimeError("internal error: a point's square was not split for the warp")
    # candidates: vertices of C's four child tiles
    cand = _leaf_vertices(mesh, cleaf)
    adaptive = getattr(tree, "warp_radius", None) is not None
    if adaptive:
        # the vertex and support separated_tree chose (and made disjoint)
        v0 = cand[np.arange(n), tree.warp_index[zo]]
        if not np.array_equal(mesh.coords[v0], tree.warp_vertex[zo]):  # pragma: no cover
            raise RuntimeError("internal error: the warp's vertex is not where separated_tree put it")
    else:
        d2 = ((_rows(mesh.coords, np.maximum(cand, 0)) - G[:, None, :]) ** 2).sum(-1)
        d2[cand < 0] = np.inf
        v0 = cand[np.arange(n), np.argmin(d2, axis=1)]
    ref0 = mesh.coords[v0]
    disp = G - ref0
    if np.any(np.abs(disp).max(axis=1) > REACH * s):  # pragma: no cover - see REACH
        raise RuntimeError("internal error: a point is farther than REACH from its nearest tile vertex")
    # the warp support: vertices of the 3 x 3 block around C, as (point, vertex)
    # pairs grouped by point, a chunk of points at a time (cache-sized
    # temporaries); every read is of the unwarped coordinates, the moves are
    # written after the loop
    offs = _offsets(1)
    offs = offs[np.any(offs != 0, axis=1)]
    nleaf = tree.leaf_of(np.repeat(lv, 8), (c[:, None, :] + offs[None]).reshape(-1, 2)).reshape(n, 8)
    blk = np.concatenate([nleaf, cleaf], axis=1)
    with np.errstate(divide="ignore"):                        # 1 / support radius (inf: no support)
        inv = 1.0 / tree.warp_radius[zo] if adaptive else np.ldexp(1.0, lv) / radius
    sc = np.ldexp(1.0, lv)
    v0_zo = v0

    flat_xy = mesh.coords.reshape(-1)
    ref_x, ref_y = np.ascontiguousarray(ref0[:, 0]), np.ascontiguousarray(ref0[:, 1])
    disp_x, disp_y = np.ascontiguousarray(disp[:, 0]), np.ascontiguousarray(disp[:, 1])
    cx, cy = np.ascontiguousarray(c[:, 0]), np.ascontiguousarray(c[:, 1])

    coords = mesh.coords if inplace else mesh.coords.copy()
    movable = np.zeros(len(coords), dtype=bool)
    inner = np.zeros(len(coords), dtype=bool)

    def chunk(span):              # on threads: reads only coordinates; the moves are written after
        p0, p1 = span
        cnt, aff, slot_leaf = _leaf_vertex_pairs(mesh, blk[p0:p1], slot_leaf=True)     # shared ids repeat
        # the leaves whose tiles have the point's vertex: their triangles are its star
        v0_leaves = slot_leaf[aff == np.repeat(v0_zo[p0:p1], cnt)]
        # per (point, vertex) pair: the vertex's coordinates (two 1-D gathers, contiguous
        # results) and the point's figures repeated
        a2 = 2 * aff
        ax, ay = np.take(flat_xy, a2), np.take(flat_xy, a2 + 1)
        with np.errstate(invalid="ignore"):             # 0 * inf at a vertex without support: no move
            r = np.maximum(np.abs(ax - np.repeat(ref_x[p0:p1], cnt)), np.abs(ay - np.repeat(ref_y[p0:p1], cnt)))
            r *= np.repeat(inv[p0:p1], cnt)
        # supports of distinct points are disjoint (step 2), so each moved
        # vertex gets one displacement; blocks may overlap, so only the support moves
        mv = np.flatnonzero(r < 1.0)
        pm = np.repeat(np.arange(p0, p1), cnt)[mv]
        w = 1.0 - np.take(r, mv)
        xy = np.empty((len(mv), 2))
        xy[:, 0] = np.take(ax, mv) + np.take(disp_x, pm) * w
        xy[:, 1] = np.take(ay, mv) + np.take(disp_y, pm) * w
        amv = np.take(aff, mv)
        movable[amv] = True       # (flags nobody reads here: concurrent writes of True)
        # for the local optimisation: the Steiner vertices strictly inside a
        # block (their whole star is in the block)
        scp = np.repeat(sc[p0:p1], cnt)
        lx = ax * scp
        lx -= np.repeat(cx[p0:p1], cnt)
        ly = ay * scp
        ly -= np.repeat(cy[p0:p1], cnt)
        inner[aff[(lx > -1) & (lx < 2) & (ly > -1) & (ly < 2)]] = True
        return amv, xy, v0_leaves

    # waves of chunks on threads, each wave's moves written before the next wave reads:
    # a vertex another point moved stays outside this point's support (the moved
    # vertex is within R_q of v_q, and separated_tree keeps |v_p - v_q| >=
    # (R_p + R_q)(1 + 1e-9)) and is inner through its own point, so the result is
    # that of reading the unwarped mesh throughout (identical on the catalogue),
    # without holding all moves at once (0.16 GB and 45000 page faults at 10^5)
    v0_leaves = []
    for w0 in range(0, n, _WARP_WAVE):
        w1 = min(n, w0 + _WARP_WAVE)             # (a chunk ends with its wave)
        spans = [(p0, min(w1, p0 + _WARP_CHUNK)) for p0 in range(w0, w1, _WARP_CHUNK)]
        for amv, xy, v0l in _threads.run(chunk, spans, work=12 * n):
            _set_rows(coords, amv, xy)
            v0_leaves.append(v0l)
    coords[v0] = G
    movable[v0] = False
    inner[v0] = False
    blk_leaves = blk.ravel()
    blk_leaves = [blk_leaves[blk_leaves >= 0]]
    v0_in = np.empty(n_all, dtype=np.int64)
    v0_in[zo] = v0                                      # back to input order
    if proxy is not None:
        rows = np.flatnonzero(proxy)
        pv0, pleaves, pblock = _warp_proxies(mesh, tree, G_all, rows, coords, movable, inner)
        v0_in[rows] = pv0
        v0_leaves.append(pleaves)
        blk_leaves.append(pblock)
    v0_tris = _leaf_tris(mesh, _unique(np.concatenate(v0_leaves)))
    block_leaves = _unique(np.concatenate(blk_leaves))           # blocks may overlap
    return v0_in, coords, movable, inner, v0_tris, block_leaves


def _warp_proxies(mesh, tree, G, rows, coords, movable, inner):
    """The warp of cluster proxies (``rows``; :mod:`planar.clusters`): the four tiles
    of the proxy's square move rigidly by ``d``, the centre of the square onto the
    proxy (so its corner star stays the exact canonical one,
    :func:`planar.cluster_bridge.corner_star`), and the vertices of its
    block (:func:`_proxy_block`) beyond follow with weight
    ``(R - r) / (R - s / 2)`` (``r``: Chebyshev distance to the centre; ``R``
    from :func:`separated_tree`: slope at most ``GRADIENT``).  Updates ``coords``,
    ``movable`` and ``inner`` (the proxy's closed square is frozen); returns the
    proxies' vertices, their squares' child leaves and their blocks' leaves."""
    lv = tree.point_level[rows]
    c = tree.point_cell[rows]
    s = np.ldexp(1.0, -lv)
    kids = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.int64)
    k = len(rows)
    cleaf = tree.leaf_of(np.repeat(lv + 1, 4), (2 * c[:, None, :] + kids[None]).reshape(-1, 2)).reshape(k, 4)
    pb = _proxy_block(G[rows], lv, c)
    # the block's leaves, padded with -1 to the largest block (no leaf: no vertices)
    offs = _offsets(int(pb.max()))
    offs = offs[np.any(offs != 0, axis=1)]
    want = np.abs(offs).max(axis=1)[None, :] <= pb[:, None]
    q = (c[:, None, :] + offs[None]).reshape(-1, 2)
    nleaf = np.where(want.ravel(), tree.leaf_of(np.repeat(lv, len(offs)), q), -1).reshape(k, -1)
    if np.any(cleaf < 0) or np.any((nleaf < 0) & want):  # pragma: no cover - separated_tree keeps the block uniform
        raise RuntimeError("internal error: a proxy's block is not uniform")
    v0 = _leaf_vertices(mesh, cleaf)[np.arange(k), _CENTRE_COL]
    centre = coords[v0].copy()
    disp = G[rows] - centre
    R = tree.warp_radius[rows]
    blk = np.concatenate([nleaf, cleaf], axis=1)
    cnt, aff = _leaf_vertex_pairs(mesh, blk)
    own = np.repeat(np.arange(k), cnt)
    A = coords[aff]                                      # unwarped: no other support reaches here
    r = np.abs(A - centre[own]).max(axis=1)
    half = 0.5 * s[own]
    w = np.clip((R[own] - r) / (R[own] - half), 0.0, 1.0)
    mv = w > 0
    moved_ids = aff[mv]
    newxy = A[mv] + disp[own[mv]] * w[mv][:, None]
    # block-relative position, for the local optimisation's movable set
    lx = A[:, 0] / s[own] - c[own, 0]
    ly = A[:, 1] / s[own] - c[own, 1]
    b = pb[own]
    strictly = (lx > -b) & (lx < b + 1) & (ly > -b) & (ly < b + 1)
    frozen = aff[r <= half * (1 + 1e-12)]
    _set_rows(coords, moved_ids, newxy)
    movable[moved_ids] = True          # (the frozen square too: its neighbours' triangles changed)
    inner[aff[strictly]] = True
    inner[frozen] = False
    coords[v0] = G[rows]
    blk = blk.ravel()
    return v0, cleaf.ravel(), np.unique(blk[blk >= 0])


def _leaf_vertex_pairs(mesh, leaf, slot_leaf=False):
    """Vertex ids of the tiles of leaves ``leaf (n, L)`` (-1: none), grouped by row:
    ``(count (n,), ids)``; a row's tiles' grid vertices (shared ones repeated) and
    interior vertices, ``ids[sum(count[:i]):][:count[i]]`` for row i.  With
    ``slot_leaf=True`` also the leaf of each id."""
    n, L = leaf.shape
    lf = leaf.ravel()
    ok = lf >= 0
    lf = np.where(ok, lf, 0)
    ng = np.where(ok, mesh.leaf_ngrid[lf], 0)
    ni = np.where(ok, mesh.leaf_nint[lf], 0)
    tot = ng + ni
    start = np.cumsum(tot) - tot
    ids = np.empty(int(tot.sum()), dtype=mesh.grid_ids.dtype)    # (int32 where the ids allow)
    # slots of leaf j: its grid vertices, then its interior vertices
    gs = _ranges(start, ng)
    ids[gs] = np.take(mesh.grid_ids, _ranges(mesh.leaf_grid[lf], ng))
    del gs
    ids[_ranges(start + ng, ni)] = _ranges(mesh.leaf_interior[lf], ni)
    if slot_leaf:
        return tot.reshape(n, L).sum(axis=1), ids, np.repeat(lf, tot)
    return tot.reshape(n, L).sum(axis=1), ids


def _leaf_tris(mesh, leaf):
    """Ids of the triangles of leaves ``leaf`` (each leaf's triangles are contiguous)."""
    return _ranges(mesh.leaf_tri[leaf], mesh.leaf_ntri[leaf])


#: leaves per piece of :func:`_violating_tris` (~90000 triangles, cache-sized)
_LEAF_PIECE = 1 << 12


def _violating_tris(mesh, X, leaves, changed, lo, hi, above=None):
    """Ids of the triangles of ``leaves`` with a vertex in ``changed`` and an angle
    outside ``[lo, hi]`` (coordinates ``X``), in the leaves' order: piece by piece
    of leaves on threads, so the 2.6e7 triangle ids of the blocks at 10^5 points
    are never listed at once (0.2 GB and ~0.9 s less than listing them).
    ``above = (mask, angle)`` (optional; ``mask`` over the mesh's triangles, all
    False): set where a triangle with a vertex in ``changed`` has an angle above
    ``angle`` or one outside ``[lo, hi]``."""
    tris = mesh.tris
    if above is not None:
        flag, c_above = above[0], math.cos(math.radians(above[1]))

    def piece(l0):                # on threads: the pieces' triangles are disjoint
        ids = _leaf_tris(mesh, leaves[l0:l0 + _LEAF_PIECE])
        Tc = _rows(tris, ids)
        B = np.take(changed, Tc)
        r = np.flatnonzero(B[:, 0] | B[:, 1] | B[:, 2])
        V = _rows(X, Tc[r])
        if above is None:
            return ids[r[_tri_violation(V, lo, hi) > 0]]
        v, cmin = _tri_violation(V, lo, hi, cmin=True)
        bad = v > 0
        flag[np.take(ids, r)] = bad | (cmin < c_above)
        return ids[r[bad]]

    parts = _threads.run(piece, range(0, len(leaves), _LEAF_PIECE), work=int(mesh.leaf_ntri[leaves].sum()))
    return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)


def _tri_violation(V, lo, hi, cmin=False):
    """Worst violation of [lo, hi] (degrees) over the angles of triangles ``V (..., 3, 2)``,
    negative when all angles are inside (a margin); +inf for non-positive orientation.
    ``cmin=True``: also the cosine of each triangle's largest angle.

    Computed from cosines (no arctan): ``(cos t - cos lo) / sin lo`` and
    ``(cos hi - cos t) / sin hi`` are first-order exact near the bounds, where the
    comparisons of the local optimisation happen, and monotone in ``t`` everywhere.
    """
    return _violation_xy(V[..., 0, 0], V[..., 0, 1], V[..., 1, 0], V[..., 1, 1], V[..., 2, 0], V[..., 2, 1],
                         lo, hi, cmin)


#: elements per piece of the elementwise kernels: their temporaries (64 KB) stay in
#: cache and below glibc's mmap threshold, so they are reused instead of being
#: fresh pages (page clearing is most of this machine's system time)
_PIECE = 1 << 13

#: rows of ``look`` per gather in :func:`improve_angles`
_LOOK_CHUNK = 1 << 14


def _violation_xy(x0, y0, x1, y1, x2, y2, lo, hi, cmin=False):
    """:func:`_tri_violation` of the triangles with corners ``(x_k, y_k)`` (arrays),
    in pieces of :data:`_PIECE` elements."""
    k = len(x0)
    if k <= _PIECE:
        return _violation_piece(x0, y0, x1, y1, x2, y2, lo, hi, cmin)
    out = np.empty(k)
    cm = np.empty(k) if cmin else None
    for i in range(0, k, _PIECE):
        j = min(k, i + _PIECE)
        res = _violation_piece(x0[i:j], y0[i:j], x1[i:j], y1[i:j], x2[i:j], y2[i:j], lo, hi, cmin)
        if cmin:
            out[i:j], cm[i:j] = res
        else:
            out[i:j] = res
    return (out, cm) if cmin else out


def _violation_piece(x0, y0, x1, y1, x2, y2, lo, hi, with_cmin=False):
    ax, ay = x1 - x0, y1 - y0      # edge 0 -> 1
    bx, by = x2 - x1, y2 - y1      # edge 1 -> 2
    cx, cy = x0 - x2, y0 - y2      # edge 2 -> 0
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
    v = np.where(cr > 0, v, np.inf)
    return (v, cmin) if with_cmin else v


def _distinct(T, V, inverse=True, mark=None):
    """The distinct values of ``T`` (ints in ``[0, V)``), ascending, by a mask of
    ``V`` flags (no sort); with ``inverse``, also ``T`` renumbered by their rank
    (what ``np.unique(T, return_inverse=True)`` gives, reshaped like ``T``).
    ``mark`` (optional): a bool array of at least ``V`` rounded up to 64 entries
    to use for the flags (overwritten)."""
    flat = T.reshape(-1)
    size = -(-V // 64) * 64
    if mark is None or len(mark) < size:
        mark = np.zeros(size, dtype=bool)
    else:
        mark = mark[:size]
        mark.fill(False)
    mark[flat] = True
    used = np.flatnonzero(mark)
    if not inverse:
        return used
    if 2 * T.size < V and not hasattr(np, "bitwise_count"):          # numpy < 2.0 (Blender's)
        out = np.empty(flat.shape, dtype=_id_dtype(len(used)))

        def search(i):
            out[i:i + (1 << 18)] = np.searchsorted(used, flat[i:i + (1 << 18)])

        _threads.run(search, range(0, len(flat), 1 << 18), work=len(flat))
        return used, out.reshape(T.shape)
    if 2 * T.size < V:
        # fewer values than ids: each value's rank is the count of flags below it, from
        # the flags packed 64 to a word (a table V / 8 bytes long, instead of a rank
        # table of V entries whose pages would all be touched: at 10^5 points
        # 0.5 s, a search among the distinct values 0.16 s, this 0.07 s)
        words = np.packbits(mark, bitorder="little").view(np.uint64)
        del mark
        cnt = np.bitwise_count(words)
        below = np.cumsum(cnt, dtype=np.int64)
        below -= cnt
        out = np.empty(flat.shape, dtype=_id_dtype(len(used)))       # (int32: half the sub-mesh's memory)
        one = np.uint64(1)

        def piece(i):            # on threads: disjoint slices of out
            v = flat[i:i + (1 << 16)]
            w = v >> 6
            low = np.left_shift(one, (v & 63).astype(np.uint64)) - one
            out[i:i + len(v)] = np.take(below, w) + np.bitwise_count(np.take(words, w) & low)

        _threads.run(piece, range(0, len(flat), 1 << 16), work=len(flat))
        return used, out.reshape(T.shape)
    rank = np.empty(V, dtype=_id_dtype(len(used)))        # only the used entries are written or read
    rank[used] = np.arange(len(used))
    return used, np.take(rank, T)


def _tri_violation_idx(X, T, lo, hi, chunk=1 << 16):
    """:func:`_tri_violation` of triangles ``X[T]``, in cache-sized chunks."""
    out = np.empty(len(T))
    for i in range(0, len(T), chunk):
        out[i:i + chunk] = _tri_violation(_rows(X, T[i:i + chunk]), lo, hi)
    return out


def improve_angles(coords, tris, movable, lo=36.0, hi=80.0, *, iters=200, seed=0, look=None, check=None,
                   changed=None, report=None, inplace=False, star_tris=None):
    """Local optimisation after the warp (a vectorised pattern search).

    Vertices in ``movable`` that belong to a triangle with an angle outside
    ``[lo, hi]`` -- and their neighbours -- are moved to improve the worst angle of
    their star: each round an independent set of them (no two share a triangle;
    chosen by random priorities) tries four moves of its own step length (the
    diagonal or the axis-parallel ones, alternating) and the centroid of its
    link, and keeps the best if it improves the star's worst angle (the step
    grows after a success and halves after a failure).  Moving only
    independent vertices makes every accepted move an exact improvement of the
    stars involved, so the worst angle never gets worse and no triangle inverts.
    Works on the compacted sub-mesh of the stars involved, and each round only on
    the stars around triangles still outside the bounds.  ``look`` (triangle ids,
    optional) says where violations can be and must contain the whole star of
    every movable vertex; by default every triangle is examined.  ``check``
    (optional, a subset of ``look``) narrows where violations are searched;
    ``changed`` (optional, a vertex mask) narrows it to the triangles of ``look``
    with a changed vertex.  ``report`` (a dict, optional) receives
    ``"unrepaired"``: the number of triangles still outside ``[lo, hi]`` at the
    end, ``"rounds"``: the rounds that moved vertices, and ``"stars"``: the ids
    of the triangles at every vertex that may have moved (the sub-meshes'
    triangles; no other triangle changes).  ``inplace=True``
    moves the vertices of ``coords`` itself.  ``star_tris`` (optional): a function
    of vertex ids giving triangle ids of ``look`` that hold every triangle of
    ``look`` at those vertices, in ``look``'s order; the stars of the few
    candidate vertices are then read from there instead of scanning ``look``.
    """
    report = {} if report is None else report
    report["unrepaired"] = 0
    report["stars"] = np.zeros(0, dtype=np.int64)
    X = coords if inplace else coords.copy()
    rng = np.random.default_rng(seed)
    if look is None:
        # (with star_tris and check, ``look`` is never read: no list of every triangle)
        look = np.zeros(0, dtype=np.int64) if star_tris is not None and check is not None else np.arange(len(tris))
    look = np.asarray(look)
    chunk = _LOOK_CHUNK

    def touches(mask, T):
        """Rows of T with a vertex in ``mask``."""
        B = np.take(mask, T)
        return B[:, 0] | B[:, 1] | B[:, 2]

    def look_rows(mask, violating=False):
        """The triangles of ``look`` with a vertex in ``mask``: (ids, rows), by chunks
        of ``look`` (cache-sized gathers, no copy of all its rows; 16 chunks a task on
        threads, results in order).  ``violating=True``: only the ids of those outside
        ``[lo, hi]``."""
        def task(i0):
            ids, rows = [], []
            for i in range(i0, min(len(look), i0 + 16 * chunk), chunk):
                Tc = _rows(tris, look[i:i + chunk])
                r = np.flatnonzero(touches(mask, Tc))
                if violating:
                    r = r[_tri_violation(_rows(X, Tc[r]), lo, hi) > 0]
                ids.append(look[i + r])
                rows.append(Tc[r])
            return ids, rows
        nonlocal look
        full = look
        if star_tris is not None and not violating:
            look = star_tris(np.flatnonzero(mask))       # a superset of the rows wanted, in order
        parts = _threads.run(task, range(0, len(look), 16 * chunk), work=len(look))
        look = full
        ids = [a for p in parts for a in p[0]]
        if violating:
            return np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64)
        if not ids:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=tris.dtype)
        return np.concatenate(ids), np.concatenate([a for p in parts for a in p[1]])

    if check is None and changed is None:
        bad = look[_tri_violation_idx(X, _rows(tris, look), lo, hi) > 0]
    elif changed is None:
        check = np.asarray(check)
        bad = check[_tri_violation_idx(X, _rows(tris, check), lo, hi) > 0]
    else:
        # the rows of ``look`` with a changed vertex that violate the bounds
        bad = look_rows(changed, violating=True)
    report["unrepaired"] = int(len(bad))
    if not len(bad):
        return X
    # (flags over the vertices, reused: a fresh 25 MB at 10^5 points costs its page faults)
    scratch = [np.zeros(-(-len(X) // 64) * 64, dtype=bool) for _ in range(2)]
    mov_bad = np.take(movable, _rows(tris, bad))
    stuck = int((~(mov_bad[:, 0] | mov_bad[:, 1] | mov_bad[:, 2])).sum())     # no movable vertex at all
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    dirs = np.stack([np.cos(ang), np.sin(ang)], 1)

    def submesh(bad, ring):
        """The compacted stars of the movable vertices of triangles ``bad`` (global
        ids) and, with ``ring``, of their neighbours: global triangle ids, local
        triangles, vertex ids and coordinates, candidate flags, and a CSR over
        (vertex, triangle) slots sorted by vertex, with the slot's other two corners
        in counter-clockwise order."""
        cand = scratch[0][:len(X)]
        cand.fill(False)
        cand[_rows(tris, bad).ravel()] = True
        if ring:
            cand[look_rows(cand)[1].ravel()] = True       # neighbours make room
        cand &= movable                     # (``look`` holds the whole star of each)
        ids, rows = look_rows(cand)
        used, Tl = _distinct(rows, len(X), mark=scratch[1])
        cl = cand[used]
        flat = Tl.ravel()
        keep = cl[flat]
        fv = flat[keep]
        ft = np.repeat(np.arange(len(Tl), dtype=Tl.dtype), 3)[keep]
        o1 = Tl[:, [1, 2, 0]].ravel()[keep]
        o2 = Tl[:, [2, 0, 1]].ravel()[keep]
        order = _argsort(fv)
        fv, ft, o1, o2 = _threads.run(lambda v: np.take(v, order), (fv, ft, o1, o2), work=4 * len(order))
        nslot = np.bincount(fv, minlength=len(used))
        return ids, Tl, used, X[used, 0], X[used, 1], cl, fv, ft, o1, o2, nslot, np.cumsum(nslot) - nslot

    def violations(Tl, xl, yl):
        tv = np.empty(len(Tl))

        def task(i0):             # on threads: disjoint slices of tv
            for i in range(i0, min(len(Tl), i0 + 16 * chunk), _PIECE):
                Tc = Tl[i:i + _PIECE]
                tv[i:i + len(Tc)] = _violation_piece(*(np.take(c, Tc[:, k]) for k in range(3) for c in (xl, yl)),
                                                     lo, hi)

        _threads.run(task, range(0, len(Tl), 16 * chunk), work=len(Tl))
        return tv

    # first the stars of the bad triangles' own vertices; their neighbours join
    # only where the bad triangles stop decreasing (at 10^5 points: the last one
    # or two of ~110000)
    ringed = False
    if not mov_bad.any():
        return X
    ids, Tl, used, xl, yl, cl, fv, ft, o1, o2, nslot, sstart = submesh(bad, ringed)
    moved_sets = [ids]
    tv_all = violations(Tl, xl, yl)
    n_first = int((tv_all > 0).sum())
    step = np.full(len(xl), 0.06)          # per vertex, in units of its star's mean edge
    pr = np.full(len(xl), -1.0)

    def stars(vs):
        """(vertex, triangle) slot ids of the stars of candidate vertices ``vs``."""
        return _ranges(sstart[vs], nslot[vs])

    take = np.take
    rounds = 0
    n_bad = len(tv_all) + 1
    for it in range(iters):
        badt = np.flatnonzero(tv_all > 0)
        if not len(badt):
            break
        rounds = it + 1
        # active: the candidates of bad triangles; after a round that did not reduce
        # the bad triangles, also the candidates around them (one ring: neighbours
        # make room).  A stall in the first sub-mesh (no neighbours yet) first
        # rebuilds it around what is left, with the neighbours; so does falling
        # below 1/64 of the first count (the first sub-mesh is ~30 times the
        # second: its per-round passes dominate the long tail).  At 10^5 points:
        # the ring every round took 88 rounds and 8.1 s, only after a stall 38
        # rounds and 5.1 s, with the first sub-mesh without neighbours 53 rounds
        # and 3.1-3.5 s, and rebuilt at 1/64 42 rounds and ~0.2 s less (0
        # unrepaired each time).
        if not ringed and (len(badt) >= n_bad or 64 * len(badt) < n_first):
            # the sub-mesh is rebuilt around the bad triangles, with their vertices' neighbours
            X[used, 0] = xl
            X[used, 1] = yl
            ringed = True
            ids, Tl, used, xl, yl, cl, fv, ft, o1, o2, nslot, sstart = submesh(ids[badt], ringed)
            moved_sets.append(ids)
            tv_all = violations(Tl, xl, yl)
            step = np.full(len(xl), 0.06)
            pr = np.full(len(xl), -1.0)
            badt = np.flatnonzero(tv_all > 0)
            n_bad = len(badt) + 1
        a = _distinct(_rows(Tl, badt), len(xl), inverse=False)
        a = a[take(cl, a)]
        if not len(a):
            break
        if len(badt) >= n_bad:
            a = _distinct(_rows(Tl, take(ft, stars(a))), len(xl), inverse=False)
            a = a[take(cl, a)]
        n_bad = len(badt)
        # an independent set: a vertex moves if it has the top priority in every
        # triangle of its star among the active vertices there
        pr[a] = rng.random(len(a))                   # -1 for the inactive
        sl = stars(a)
        # (np.take: 1-D gathers ~1.5x faster than fancy indexing in numpy 2.4)
        Pt = np.maximum(np.maximum(take(pr, take(fv, sl)), take(pr, take(o1, sl))), take(pr, take(o2, sl)))
        na = take(nslot, a)
        win = np.logical_and.reduceat(np.repeat(take(pr, a), na) >= Pt, np.cumsum(na) - na)
        pr[a] = -1.0
        sv = a[win]
        rows = stars(sv)
        tt = take(ft, rows)
        r1, r2 = take(o1, rows), take(o2, rows)
        x1, y1 = take(xl, r1), take(yl, r1)
        x2, y2 = take(xl, r2), take(yl, r2)
        nrow = take(nslot, sv)
        first = np.cumsum(nrow) - nrow
        xs, ys = take(xl, sv), take(yl, sv)
        x0, y0 = np.repeat(xs, nrow), np.repeat(ys, nrow)
        best_v = np.maximum.reduceat(take(tv_all, tt), first)
        best_x = np.zeros(len(sv))
        best_y = np.zeros(len(sv))
        # the centroid of the link (each link vertex is in two star triangles)
        cen_x = np.add.reduceat(x1 + x2, first) / (2 * nrow) - xs
        cen_y = np.add.reduceat(y1 + y2, first) / (2 * nrow) - ys
        # step unit: the mean edge length of the star
        el = (np.hypot(x1 - x0, y1 - y0) + np.hypot(x2 - x1, y2 - y1) + np.hypot(x0 - x2, y0 - y2)) / 3
        hs = np.add.reduceat(el, first) / nrow * take(step, sv)
        # the centroid of the link and four of the eight directions (alternating
        # diagonal and axis-parallel rounds)
        moves = [(cen_x, cen_y)] + [(ux * hs, uy * hs) for ux, uy in dirs[(it % 2)::2]]

        own = np.repeat(np.arange(len(sv)), nrow)

        def worst(move):          # on threads: each move's star worst violations, by pieces
            dx, dy = move
            v = np.empty(len(x0))
            for i in range(0, len(x0), _PIECE):
                sl = slice(i, i + _PIECE)
                o = own[sl]
                v[sl] = _violation_piece(x0[sl] + take(dx, o), y0[sl] + take(dy, o), x1[sl], y1[sl], x2[sl], y2[sl],
                                         lo, hi)
            return np.maximum.reduceat(v, first)

        for (dx, dy), ww in zip(moves, _threads.run(worst, moves, work=5 * len(x0))):
            better = ww < best_v - 1e-9
            best_v = np.where(better, ww, best_v)
            best_x = np.where(better, dx, best_x)
            best_y = np.where(better, dy, best_y)
        xl[sv] += best_x
        yl[sv] += best_y
        moved = (best_x != 0) | (best_y != 0)
        # refresh the violations of the triangles around moved vertices
        mt = tt[np.repeat(moved, nrow)]
        Tm = _rows(Tl, mt)
        tv_all[mt] = _violation_xy(*(take(c, Tm[:, k]) for k in range(3) for c in (xl, yl)), lo, hi)
        step[sv[moved]] = np.minimum(step[sv[moved]] * 1.5, 0.25)
        step[sv[~moved]] *= 0.5
    X[used, 0] = xl
    X[used, 1] = yl
    report["unrepaired"] = stuck + int((tv_all > 0).sum())
    report["rounds"] = rounds
    report["stars"] = np.concatenate(moved_sets)
    return X


# ----------------------------------------------------------------------------- assembly

def _renumbering(n, v0):
    """Mesh vertex ``v0[i]`` becomes output vertex ``i``: ``(src, dst, low)``, the
    ``<= 2 n`` ids exchanged (``src[k]`` becomes ``dst[k]``: ``v0`` and
    ``0 .. n-1``) and ``low``, the output id of each mesh id below ``n``."""
    src = np.concatenate([v0, np.setdiff1d(np.arange(n), v0, assume_unique=True)])
    dst = np.concatenate([np.arange(n), np.setdiff1d(v0, np.arange(n), assume_unique=True)])
    low = np.empty(n, dtype=np.int64)
    lo = src < n
    low[src[lo]] = dst[lo]
    return src, dst, low


def assemble(P, frame, mesh, v0, coords, tree, *, variant, stats, domain, v0_tris=None, repair=True,
             renumbering=None):
    """Input points first (bitwise), Steiner points after; ccw triangles.

    Mesh vertex ``v0[i]`` becomes output vertex ``i`` (:func:`_renumbering`, or
    ``renumbering``, the one given to :meth:`Mesh.begin_output`): a permutation
    that only exchanges the ``<= 2 n`` ids involved, so the triangles are
    renumbered in place where they touch one of those.  ``v0_tris`` (optional,
    distinct triangle ids) holds every triangle with a vertex in ``v0``; then
    only ids below ``n`` are searched among all triangles (a comparison, no
    gather, fused with the widening to ``intp``: :meth:`Mesh.tris_intp`).
    ``repair``: every triangle is a tile's (no merged rectangles, no proxies),
    so :func:`_repair_rounding` may restore [36, 80] in output coordinates."""
    n = len(P)
    V = len(coords)
    src, dst, low = _renumbering(n, v0) if renumbering is None else renumbering
    if v0_tris is None:
        if getattr(mesh, "_low", None) is not None:  # pragma: no cover - build passes v0_tris
            raise RuntimeError("internal error: the output's renumbering began; assemble needs v0_tris")
        tris = mesh.tris
        perm_src = np.zeros(V, dtype=bool)
        perm_src[src] = True
        new_id = np.zeros(V, dtype=np.int64)
        new_id[src] = dst
        for c in range(3):
            col = tris[:, c]
            hit = np.flatnonzero(perm_src[col])
            col[hit] = new_id[col[hit]]
        low = None
    else:
        lo = src < n
        hi_id = np.zeros(V, dtype=bool)                # old ids >= n in src: the v0 above n
        hi_id[src[~lo]] = True
        # positions of the v0 ids >= n (found among the tile mesh's ids: the
        # widening below renumbers the ids below n)
        Tb = _rows(mesh.tris, v0_tris)
        r, c = np.nonzero(np.take(hi_id, Tb))
        del hi_id
        order = _argsort(src[~lo])
        s_hi, d_hi = src[~lo][order], dst[~lo][order]
        vals = d_hi[np.searchsorted(s_hi, Tb[r, c])]
        del Tb
    moved = coords[src]
    points = frame.to_world_inplace(coords)
    points[dst] = frame.to_world(moved)
    points[:n] = P
    tris = mesh.tris_intp(low)
    if v0_tris is not None:
        tris[v0_tris[r], c] = vals
    if repair:
        _repair_rounding(points, tris, n, stats, mesh, tree)
    # tiles are counter-clockwise in grid coordinates; the frame is a rotation (det +1)
    return PlanarTriangulation(points, tris, n, None, variant=variant, stats=stats,
                               domain=domain, copy=False)


def build_quadtree_triangulation(P, frame, *, separation=SEPARATION, warp_radius=1.0,
                                 variant="angle-bounded", improve=True, merge=False, proxy=None,
                                 certify=False):
    """Steps 2-5 on the rotated frame ``frame``, then the local optimisation of the
    warped vertices; shared by :func:`angle_bounded` and :func:`planar.nonobtuse.nonobtuse`.
    ``merge=True``: runs of empty root squares become acute rectangles
    (Section 3.3, Fig. 8(b); :mod:`planar.rectangles`).  ``proxy`` (a mask of the
    points, optional): cluster proxies (:mod:`planar.clusters`); the result then
    carries ``proxy_stars`` ((k, 8) ids of the triangles at each proxy, whose
    vertex is the proxy's output vertex), ``proxy_centre`` (that vertex in grid
    units) and ``proxy_tile`` (the side of the four tiles around it, grid units).
    ``certify=True``: the result also carries ``template_angles``, see
    :func:`_template_certificate`."""
    t0 = time.perf_counter()
    G = frame.to_grid(P)
    # float64 resolution is set by the real row (and the coordinates' magnitude),
    # whatever the tree is built on
    max_level = MAX_LEVEL_BITS - frame.level_bits
    row = None
    keep = rectangles.KEEP
    # the widest rectangle whose near-right angles survive the output's rounding
    width_max = rectangles.width_limit(2.0 ** -52 * frame.magnitude / frame.S)
    while merge and width_max >= 2:
        row = rectangles.MergedRow.from_points(G, frame.m, keep=keep, width_max=width_max)
        if not row.merges:
            row = None
            break
        Gc = row.compress(G)
        tree = separated_tree(Gc, row.m_c, separation=separation, radius=warp_radius, max_level=max_level,
                              proxy=proxy, min_level=getattr(frame, "min_level", 0))
        if row.spacers_ok(tree):
            G = Gc
            break
        keep += 1                      # balance reached a spacer: keep more squares
    if row is None:
        tree = separated_tree(G, frame.m, separation=separation, radius=warp_radius, max_level=max_level,
                              proxy=proxy, min_level=getattr(frame, "min_level", 0))
    t1 = time.perf_counter()
    mesh = tile_mesh(tree)
    _memory.trim()                # (ndtree._memory.trim: the threads' freed pieces back between stages)
    t2 = time.perf_counter()
    v0, coords, movable, inner, v0_tris, block_leaves = warp(mesh, tree, G, warp_radius, inplace=True)
    _memory.trim()
    renumbering = None

    def begin_output():
        # the output's triangles: widened to intp and renumbered on a thread of their
        # own while the local optimisation (one thread) reads the tile mesh's ids
        nonlocal renumbering
        if row is None and renumbering is None:
            renumbering = _renumbering(len(P), v0)
            mesh.begin_output(renumbering[2])
    t3 = time.perf_counter()
    blocked = None
    if improve:
        # only the warp distorts tiles, so violations are in the points' blocks, at
        # the vertices it changed; every Steiner vertex strictly inside a block may
        # move (also beyond the warp's support: a triangle straddling its edge
        # needs both sides to give)
        changed = movable
        changed[v0] = True
        rep_ = {}
        if mesh.star_leaves([]) is not None:
            # stars read from the leaves holding the vertices (Z-order keys)
            in_block = np.zeros(len(tree.leaf_level), dtype=bool)
            in_block[block_leaves] = True

            def star_tris(v):
                lf = mesh.star_leaves(v)
                return _leaf_tris(mesh, lf[in_block[lf]])

            # (with ``certify``: the blocks' triangles the warp changed to an angle above
            # the templates', marked in the same pass)
            blocked = np.zeros(len(mesh.tris), dtype=bool) if certify else None
            bad0 = _violating_tris(mesh, coords, block_leaves, changed, 36.0, 80.0,
                                   None if blocked is None else (blocked, TEMPLATE_MAX_ANGLE))
            begin_output()
            coords = improve_angles(coords, mesh.tris, inner, check=bad0, report=rep_, inplace=True,
                                    star_tris=star_tris)
        else:
            coords = improve_angles(coords, mesh.tris, inner, look=_leaf_tris(mesh, block_leaves), changed=changed,
                                    report=rep_, inplace=True)
    begin_output()
    if certify:
        # the blocks' triangles the warp changed to an angle above the templates' or
        # with a vertex the local optimisation moved: the others are copies of their
        # templates or below their largest angle (:func:`_template_certificate`)
        if not improve or blocked is None:
            movable[v0] = True
            blocked = _touched_tris(mesh, block_leaves, movable)
        if improve:
            blocked[rep_["stars"]] = True
    t4 = time.perf_counter()
    stats = {"m": frame.m, "depth": tree.depth, "leaves": int(len(tree.leaf_level)),
             "root_size": frame.S, "n": len(P),
             "time_tree": t1 - t0, "time_tiles": t2 - t1, "time_warp": t3 - t2, "time_improve": t4 - t3,
             # triangles the local optimisation left outside [36, 80] (grid units)
             "unrepaired": rep_["unrepaired"] if improve else None,
             "improve_rounds": rep_.get("rounds", 0) if improve else None}
    if row is not None:
        coords, mesh.tris = row.substitute(mesh, row.to_real(coords), tree)
        stats.update({"rectangles": int(len(row.spacers)), "merged_squares": int(row.width[row.spacers].sum()),
                      "kept_squares": int(row.m_c - len(row.spacers))})
    stars = None
    if tree.proxy is not None:
        # the eight triangles at each proxy's vertex (their order survives assemble)
        rows = np.flatnonzero(tree.proxy)
        T0 = _rows(mesh.tris, v0_tris)
        pos = np.full(len(coords), -1, dtype=np.int64)
        pos[v0[rows]] = np.arange(len(rows))
        at = np.take(pos, T0)
        r, c = np.nonzero(at >= 0)
        owner = at[r, c]
        order = np.argsort(owner, kind="stable")
        if not np.array_equal(np.bincount(owner, minlength=len(rows)), np.full(len(rows), 8)):  # pragma: no cover
            raise RuntimeError("internal error: a proxy's star is not the eight triangles of a corner star")
        stars = v0_tris[r[order]].reshape(len(rows), 8)
        centres = coords[v0[rows]].copy()            # grid units of the real row (assemble overwrites coords)
    tri = assemble(P, frame, mesh, v0, coords, tree, variant=variant, stats=stats, domain=frame.domain(),
                   v0_tris=v0_tris, repair=row is None and tree.proxy is None and frame.output,
                   renumbering=renumbering)
    tri.stats["steiner"] = tri.n_steiner
    if certify:
        spacers = np.zeros(0, dtype=np.int64)
        if row is not None:
            k = len(row.spacers)
            spacers = tree.leaf_of(np.zeros(k, dtype=np.int64), np.stack([row.spacers, np.zeros(k, dtype=np.int64)], 1))
        tri.template_angles = _template_certificate(mesh, tree, blocked, spacers, tri.points, frame.S,
                                                    len(tri.simplices))
    if stars is not None:
        tri.proxy_stars = stars
        tri.proxy_centre = centres
        tri.proxy_tile = np.ldexp(1.0, -(tree.point_level[tree.proxy] + 1))
    return tri


def angle_bounded(points, *, separation: int = SEPARATION, warp_radius: float = 1.0,
                  max_bytes=None) -> PlanarTriangulation:
    """The angle-bounded quadtree triangulation of Section 3.2 (Theorem 4).

    Parameters
    ----------
    points : (n, 2) array_like
        Distinct finite points, n >= 2.
    separation : int
        Crowding radius R (step 2), >= 1.
    warp_radius : float
        Support of the warp in squares (step 5), in (0, 1].
    max_bytes : int, optional
        Refuse before any work when the mesh's estimate (about 500 triangles of
        56 bytes per input point, :func:`ndtree._budget.check_planar_mesh`)
        exceeds this many bytes; None: the memory available.

    Returns
    -------
    PlanarTriangulation
        ``variant="angle-bounded"``; ``domain`` is the row of root squares;
        ``stats`` holds ``m`` (root squares), ``depth``, ``leaves``, ``time``.

    Raises
    ------
    ValueError
        Bad input (fewer than two distinct finite points), or pairs of points
        closer than float64 can separate; or the estimate exceeds ``max_bytes``
        (:class:`ndtree._budget.OutputTooLarge`, also a ``MemoryError``).
    MemoryError
        Before the tile mesh is built, when its predicted peak (about 56 bytes
        per triangle, ~29 KB per uniform input point) exceeds the memory available.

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
    if int(separation) != separation or separation < 1:
        raise ValueError(f"separation must be an integer >= 1, got {separation!r}")
    if not 0 < warp_radius <= 1:
        raise ValueError(f"warp_radius must be in (0, 1], got {warp_radius!r}")
    _budget.check_planar_mesh(len(P), "planar.angle_bounded", max_bytes)
    frame = Frame(P, "count")
    tri = build_quadtree_triangulation(P, frame, separation=int(separation), warp_radius=warp_radius)
    tri.stats["time"] = time.perf_counter() - t0
    return tri


#: Bits of ulps above which a tile copied from its template keeps its angles in
#: output coordinates to ~1e-7 degrees (rounding moves a vertex by at most a few
#: ulps of the largest coordinate, an edge of ``2^-4`` of the leaf is
#: ``2^CERTIFY_BITS`` ulps or more); three levels above :data:`ROUNDING_BITS`, so
#: the rounding repair's leaves (two levels around the small ones) are excluded.
CERTIFY_BITS = 33

#: The largest angle of the stored tiles (:mod:`planar._tiles`, exact in grid units).
TEMPLATE_MAX_ANGLE = max(float(_tiles.tile_angles(t).max()) for t in _tiles.TILES)


def _touched_tris(mesh, leaves, touched):
    """Mask over the mesh's triangles: those of ``leaves`` with a vertex in
    ``touched`` (a vertex mask), piece by piece of leaves on threads (the blocks'
    2.6e7 triangle ids at 10^5 points are never listed at once)."""
    out = np.zeros(len(mesh.tris), dtype=bool)

    def piece(l0):                # on threads: the pieces' triangles are disjoint
        ids = _leaf_tris(mesh, leaves[l0:l0 + _LEAF_PIECE])
        B = np.take(touched, _rows(mesh.tris, ids))
        out[ids] = B[:, 0] | B[:, 1] | B[:, 2]

    _threads.run(piece, range(0, len(leaves), _LEAF_PIECE), work=int(mesh.leaf_ntri[leaves].sum()))
    return out


def _template_certificate(mesh, tree, blocked, exclude, X, S, n_tris):
    """``(mask (n_tris,) bool, bound)``: the triangles that are exact copies of their
    leaf's template, and a bound on their angles in the output coordinates ``X``.

    A triangle of a tile not in ``blocked`` -- the triangles of the points' blocks
    (the supports, the optimisation's vertices and the points' stars all lie in
    blocks) that the warp left with an angle above :data:`TEMPLATE_MAX_ANGLE` or
    outside [36, 80], measured in grid units (:func:`_violating_tris`), or that
    the local optimisation's sub-meshes hold; without the measurement every
    triangle the warp changed (:func:`_touched_tris`) -- of a leaf not in
    ``exclude`` (merged rectangles' spacers) and not small (edges of
    ``2^CERTIFY_BITS`` ulps or more: the rounding repair never reaches it, and
    rounding moves its angles by less than 1e-6 degrees) is its template's
    triangle, or a warped one measured below the template's largest angle,
    scaled and translated in grid units, then rotated; so its angles are at most
    :data:`TEMPLATE_MAX_ANGLE` + 1e-5.
    :func:`planar.nonobtuse.max_angle` then measures only the other triangles
    (7% of them at 10^5 uniform points; 51% with the blocks left out whole, 36%
    with every triangle the warp changed), and everything where the result
    does not exceed the bound."""
    lv = tree.leaf_level
    M = _abs_max(X)
    big = np.ldexp(S, -np.arange(int(lv.max()) + 1)) / 16 >= np.ldexp(np.spacing(M), CERTIFY_BITS)
    ok = big[lv]                               # (per level: ldexp over all leaves is slow)
    ok[exclude] = False
    end = max((t0 + len(rows) * nt for rows, t0, nt in mesh.tri_groups), default=0)
    if blocked is None:
        mask = np.ones(n_tris, dtype=bool)
    elif len(blocked) == n_tris:
        mask = np.logical_not(blocked, out=blocked)   # (its pages: a fresh 50 MB cost 0.2 s)
    else:
        mask = np.ones(n_tris, dtype=bool)
        k = min(len(blocked), n_tris)
        mask[:k] = ~blocked[:k]
    mask[end:] = False                        # triangles appended after the tiles: never
    for rows, t0, nt in mesh.tri_groups:       # each configuration's triangles are one run
        mask[t0:t0 + len(rows) * nt].reshape(len(rows), nt)[:] &= ok[rows][:, None]
    return mask, TEMPLATE_MAX_ANGLE + 1e-5


#: Output coordinates are checked for rounding when the deepest tiles' edges are
#: fewer than 2^ROUNDING_BITS ulps of the largest coordinate (rounding then moves
#: angles by more than ~2^-(ROUNDING_BITS - 2) radians, 2e-7 degrees).
ROUNDING_BITS = 30


def _abs_max(X):
    """``max |X|`` (0 if empty) without an ``|X|`` temporary, in pieces on threads."""
    flat = X.reshape(-1)
    piece = 1 << 22
    parts = _threads.run(lambda i: (float(flat[i:i + piece].max()), -float(flat[i:i + piece].min())),
                         range(0, len(flat), piece), work=len(flat))
    return max((max(p) for p in parts), default=0.0)


def _repair_rounding(X, T, n, stats, mesh, tree, lo=36.0, hi=80.0):
    """The local optimisation once more, in output coordinates, where float64
    rounding of the rotated Steiner points can leave angles outside ``[lo, hi]``
    (tiles a few hundred ulps across: pairs 1e-12 apart, or deep trees far from
    the origin).  Only the triangles of leaves whose tiles' edges (about 1/16 of
    the side) are fewer than 2^:data:`ROUNDING_BITS` ulps of the largest
    coordinate are checked; :func:`improve_angles` then moves the Steiner points
    around the violating ones, with the input points and the domain's boundary
    fixed (their stars lie in leaves at most two levels coarser, by the
    strengthened balance).  ``stats`` gains ``rounding_violations`` (found) and
    ``rounding_unrepaired`` (left).  Moves points of ``X`` (output coordinates,
    ``n`` input points first) in place."""
    lv = tree.leaf_level
    M = _abs_max(X)
    # per level (ldexp over all leaves is slow): the levels whose tiles are small
    small = np.ldexp(stats["root_size"], -np.arange(int(lv.max()) + 1)) / 16 < np.ldexp(np.spacing(M), ROUNDING_BITS)
    if not small.any():
        return
    deep = int(np.flatnonzero(small)[0])
    check = _leaf_tris(mesh, np.flatnonzero(lv >= deep))
    bad = check[_tri_violation_idx(X, _rows(T, check), lo, hi) > 0]
    stats["rounding_violations"] = int(len(bad))
    stats["rounding_unrepaired"] = 0
    if not len(bad):
        return
    near = _leaf_tris(mesh, np.flatnonzero(lv >= deep - 2))
    Tn = _rows(T, near)

    def around(mask):             # the triangles of ``near`` with a vertex in ``mask``
        return np.flatnonzero(np.take(mask, Tn).any(axis=1))

    # the bad triangles' vertices and their neighbours, and every triangle at them
    cand = np.zeros(len(X), dtype=bool)
    cand[_rows(T, bad).ravel()] = True
    cand[Tn[around(cand)].ravel()] = True
    at = around(cand)
    look = near[at]
    # interior vertices: every link vertex of the star appears in two of its triangles
    S = Tn[at]
    v = S.ravel()
    o = np.stack([S[:, [1, 2, 0]].ravel(), S[:, [2, 0, 1]].ravel()], axis=1)
    sel = cand[v]
    pair = np.concatenate([np.stack([v[sel], o[sel, 0]], 1), np.stack([v[sel], o[sel, 1]], 1)])
    key, cnt = np.unique(pair, axis=0, return_counts=True)
    movable = cand.copy()
    movable[:n] = False
    movable[key[cnt != 2, 0]] = False
    rep = {}
    improve_angles(X, T, movable, lo, hi, look=look, check=bad, report=rep, inplace=True)
    stats["rounding_unrepaired"] = int(rep["unrepaired"])
