"""Warp supports (step 2 of :mod:`planar.angle_bounded`): the tile vertex each point's
warp moves onto, the Chebyshev ball its displacement tapers over, and the tests that
keep the supports of different points disjoint (Section 3.2, last bullet).
"""
from __future__ import annotations

import math

import numpy as np

from ndtree import _threads

from . import tiles as _tiles
from .frame import GRADIENT

__all__ = ["warp_candidates", "warp_supports", "update_supports", "support_conflicts", "expand_supports",
           "proxy_block", "CENTRE_COL"]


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
    and the support radius ``min(d / GRADIENT, radius s)``.

    Parameters
    ----------
    G : (n, 2) float64
        The points, grid units.
    level : (n,) int64
        The level of each point's separated square (side ``s = 2^-level``).
    cell : (n, 2) int64
        The points' squares at those levels.
    radius : float
        The largest support, in squares of the point's level.

    Returns
    -------
    index : (n,) int64
        The vertex's column among the four children's vertices.
    vertex : (n, 2) float64
        The vertex, grid units, bitwise as :func:`tile_mesh` places it.
    radius : (n,) float64
        The support radius, grid units: ``min(d / GRADIENT, radius s)``, so the
        tent displacement moves neighbours apart by at most ``GRADIENT`` times
        their distance.

    References
    ----------
    Section 3.2, last bullet (warping the points' squares).
    """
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
    no lock)."""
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


def support_conflicts(v, R, level, cap, rows=None, base=None):
    """Points whose warp support (open Chebyshev ball of radius ``R <= cap`` around
    ``v``) meets another's: of each overlapping pair (``|v_p - v_q| < R_p + R_q``),
    the one with the larger radius (both on a tie).  With ``rows``: among the pairs
    with an end in ``rows`` (the others are known disjoint).

    Parameters
    ----------
    v : (n, 2) float64
        The support centres (the warp's vertices), grid units.
    R : (n,) float64
        The support radii.
    level : (n,) int
        The points' levels.
    cap : callable
        The largest radius at a level (non-increasing).
    rows : (k,) int, optional
        Only pairs with an end in ``rows``.
    base : tuple, optional
        ``(G, cKDTree(G))``, see :func:`_near_pairs`.

    Returns
    -------
    (n,) bool
        The points to move down a level.

    References
    ----------
    Section 3.2, last bullet: the warps of different points must not interact.
    """
    bad = np.zeros(len(v), dtype=bool)
    p, q = _near_pairs(v, level, cap, rows, base)
    hit = np.abs(v[p] - v[q]).max(axis=1) < (R[p] + R[q]) * (1 + 1e-9)
    p, q = p[hit], q[hit]
    bad[p[R[p] >= R[q]]] = True
    bad[q[R[q] >= R[p]]] = True
    return bad


def expand_supports(v, R, level, cap, grow=None, base=None):
    """Grow the disjoint supports ``R`` towards ``cap(level)`` (a point's square
    times the warp radius) where there is room: a smaller slope distorts the tiles
    less.  Every pair that could meet at full size splits the slack
    ``|v_p - v_q| - R_p - R_q >= 0`` in proportion to the room each has
    (``cap - R``), so the grown radii still sum to at most the distance; each
    point keeps its smallest share.

    Parameters
    ----------
    v, R, level, cap, base
        As for :func:`support_conflicts` (the supports ``R`` disjoint).
    grow : (n,) float64, optional
        The caps to grow to, when they are not ``cap(level)`` (proxies keep their
        radius).

    Returns
    -------
    (n,) float64
        The grown radii, still pairwise disjoint.
    """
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


def proxy_block(G, level, cell):
    """Block radius of cluster proxies: the support ``(1/2 + d / GRADIENT) s``
    (:func:`warp_supports`) fits in the block's ``b + 1/2`` squares.

    Parameters
    ----------
    G : (k, 2) float64
        The proxies, grid units.
    level : (k,) int
        Their levels.
    cell : (k, 2) int
        Their squares at those levels.

    Returns
    -------
    (k,) int64
        The block radius ``b >= 1``, in squares.
    """
    return np.maximum(np.ceil(_proxy_offset(G, level, cell) / GRADIENT), 1).astype(np.int64)


def warp_supports(G, level, cell, radius, proxy=None):
    """:func:`warp_candidates`, except for proxies (``proxy``, a mask, optional):
    their vertex is the centre of their square (the common corner of its four
    tiles) and their support radius ``s / 2 + d / GRADIENT`` (the square moves
    rigidly by ``d <= s / 2``, the taper beyond has slope ``GRADIENT``).

    Parameters
    ----------
    G : (n, 2) float64
        The points, grid units.
    level : (n,) int
        Their levels.
    cell : (n, 2) int
        Their squares.
    radius : float
        The largest support, in squares.
    proxy : (n,) bool, optional
        Cluster proxies.

    Returns
    -------
    (index, vertex, radius)
        As :func:`warp_candidates`.
    """
    col, v, R = warp_candidates(G, level, cell, radius)
    if proxy is not None and proxy.any():
        i = np.flatnonzero(proxy)
        s = np.ldexp(1.0, -level[i])
        centre = (2 * cell[i] + 1) * np.ldexp(1.0, -(level[i] + 1))[:, None]
        col[i] = CENTRE_COL
        v[i] = centre
        # (1/2 + d / GRADIENT) squares: within the block of proxy_block squares
        R[i] = (0.5 + _proxy_offset(G[i], level[i], cell[i]) / GRADIENT) * s
    return col, v, R


#: Column of a square's centre among :func:`_leaf_vertices` of its four children:
#: corner (1, 1) of child 0.
CENTRE_COL = int(np.flatnonzero(np.all(_tiles.TILES[0].grid == 4, axis=1))[0])


def update_supports(support, rows, G, level, cell, radius, proxy=None):
    """Recompute :func:`warp_supports` in place for the points ``rows``.

    Parameters
    ----------
    support : (index, vertex, radius)
        Arrays over all points, updated in place.
    rows : (k,) int
        The points to update.
    G, level, cell, radius, proxy
        As for :func:`warp_supports`, over all points.

    Returns
    -------
    None
        ``support``'s three arrays are updated in place at ``rows``.
    """
    if len(rows):
        for out, val in zip(support, warp_supports(G[rows], level[rows], cell[rows], radius,
                                               None if proxy is None else proxy[rows])):
            out[rows] = val
