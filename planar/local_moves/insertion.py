"""Insertion of a Steiner point where it shortens the total: a triangle and its
neighbours across its sides form a polygon of up to six vertices; when the star
from one new interior point ``p`` to the polygon's vertices is shorter than the
triangle's interior sides it replaces, the patch is re-triangulated as that star.

This is the move behind Section 4.3's question -- does a convex polygon's MWST need
Steiner points only on its boundary? -- which a convex polygon with one interior
Steiner point answered in the negative: :func:`planar.conjecture_experiment` runs
:func:`planar.improve` with this move on the boundary-Steiner optima.

``p`` is the polygon's Fermat--Weber point (least total distance to its vertices,
which is the star's length), by Weiszfeld's iteration from the centroid.  The star is
valid when each of its triangles turns strictly counter-clockwise (exact: ``p`` then
lies in the polygon's kernel) and keeps the angle bounds.  Patches of one round share
no triangle (each triangle keeps only its best patch), so the insertions are
independent.
"""
from __future__ import annotations

import numpy as np

from .geometry import angles_ok, lengths, positive
from .topology import Topology
from .vertex_moves import GAIN_RTOL, MoveContext

__all__ = ["insertion_round", "WEISZFELD_ITERATIONS"]

#: Weiszfeld iterations for the new point (the star's length converges linearly).
WEISZFELD_ITERATIONS = 30


def _patches(T, topo):
    """Each triangle's patch: ``(m, 6)`` polygon vertex ids (counter-clockwise, -1 where
    a side is on the boundary) and the neighbour triangle across each side."""
    m = len(T)
    h = np.arange(3 * m).reshape(m, 3)                 # half-edge 3t + i: T[t, i] -> T[t, i + 1]
    tw = topo.twin[h]
    nbr = np.where(tw >= 0, tw // 3, -1)
    apex = np.where(tw >= 0, T.ravel()[np.where(tw >= 0, (tw // 3) * 3 + (tw % 3 + 2) % 3, 0)], -1)
    poly = np.full((m, 6), -1, dtype=np.int64)
    poly[:, 0::2] = T
    poly[:, 1::2] = apex
    return poly, nbr


def _may_gain(P, T, poly, removed, s):
    """A necessary condition for a shorter star: for ``p`` in the triangle (its kernel
    lies there), ``|pa| + |pb| + |pc|`` is at least half the perimeter (triangle
    inequality per side) and each apex across a side is at least its height over
    that side from ``p``; so the star is shorter only if the heights sum to less than
    half the interior sides' length."""
    height = np.zeros(len(T))
    for j in range(3):
        a, d, b = T[:, j], poly[:, 2 * j + 1], T[:, (j + 1) % 3]
        has = d >= 0
        A, B, D = P[a] / s, P[b] / s, P[np.maximum(d, 0)] / s
        side = np.hypot(*(B - A).T)
        cross = np.abs((B - A)[:, 0] * (D - A)[:, 1] - (B - A)[:, 1] * (D - A)[:, 0])
        height += np.where(has, cross / np.maximum(side, np.finfo(float).tiny), 0.0)
    return height < 0.5 * removed


def _fermat_weber(X, mask, iterations):
    """The point of least total distance to the rows' valid vertices ``X (m, 6, 2)``."""
    cnt = mask.sum(axis=1, keepdims=True)
    p = (X * mask[..., None]).sum(axis=1) / cnt
    for _ in range(iterations):
        d = np.hypot(*(X - p[:, None, :]).transpose(2, 0, 1))
        w = np.where(mask, 1.0 / np.maximum(d, np.finfo(float).tiny), 0.0)
        p = (X * w[..., None]).sum(axis=1) / w.sum(axis=1, keepdims=True)
    return p


def insertion_round(P: np.ndarray, T: np.ndarray, topo: Topology, ctx: MoveContext):
    """Apply one round of independent length-decreasing insertions.

    Parameters
    ----------
    P : (nv, 2) float64
        Vertex coordinates.
    T : (m, 3) int64
        Counter-clockwise triangles.
    topo : Topology
        The incidences of ``T``.
    ctx : MoveContext
        Scale and angle bounds.

    Returns
    -------
    P_new : (nv + r, 2) float64
        The coordinates with the ``r`` new points appended.
    T_new : (m + 2 r, 3) int64
        The triangles after the insertions.
    touched : (k,) int64
        The vertices of the re-triangulated patches and the new points.
    """
    s = ctx.scale
    poly, nbr = _patches(T, topo)
    inner = nbr >= 0
    removed = np.where(inner, lengths(P[T.ravel()], P[T[:, [1, 2, 0]].ravel()], s).reshape(-1, 3), 0.0).sum(1)
    cand = np.flatnonzero((inner.sum(axis=1) >= 2) & _may_gain(P, T, poly, removed, s))
    poly, nbr, removed = poly[cand], nbr[cand], removed[cand]
    mask = poly >= 0
    X = np.where(mask[..., None], P[np.maximum(poly, 0)] / s, 0.0)
    p = _fermat_weber(X, mask, WEISZFELD_ITERATIONS)
    star = np.where(mask, np.hypot(*(X - p[:, None, :]).transpose(2, 0, 1)), 0.0).sum(axis=1)
    gain = removed - star
    ok = gain > GAIN_RTOL * (removed + star)
    Q = p * s
    # the star's triangles (p, q_i, q_next): consecutive valid polygon vertices
    nxt = np.empty_like(poly)
    for j in range(6):
        k = (j + 1) % 6
        nxt[:, j] = np.where(mask[:, k], poly[:, k], poly[:, (j + 2) % 6])
    rows, cols = np.nonzero(mask & ok[:, None])
    good = positive(Q[rows], P[poly[rows, cols]], P[nxt[rows, cols]])
    good &= angles_ok(Q[rows], P[poly[rows, cols]], P[nxt[rows, cols]], ctx.bounds, s)
    ok[np.unique(rows[~good])] = False
    sel = np.flatnonzero(ok)
    # each triangle keeps its best patch (the centre triangle and its neighbours)
    rank = np.empty(sel.size, dtype=np.int64)
    rank[np.lexsort((sel, -gain[sel]))] = np.arange(sel.size)
    best = np.full(len(T), sel.size, dtype=np.int64)
    members = np.concatenate([cand[sel][:, None], nbr[sel]], axis=1)        # (r, 4), -1 absent
    for j in range(4):
        has = members[:, j] >= 0
        np.minimum.at(best, members[has, j], rank[has])
    keep = np.all((members < 0) | (best[np.maximum(members, 0)] == rank[:, None]), axis=1)
    sel, members = sel[keep], members[keep]
    if not sel.size:
        return P, T, np.zeros(0, dtype=np.int64)
    new_ids = len(P) + np.arange(sel.size)
    r_rows, r_cols = np.nonzero(mask[sel])
    fan = np.stack([new_ids[r_rows], poly[sel][r_rows, r_cols], nxt[sel][r_rows, r_cols]], axis=1)
    drop = np.zeros(len(T), dtype=bool)
    drop[members[members >= 0]] = True
    T_new = np.concatenate([T[~drop], fan])
    P_new = np.concatenate([P, Q[sel]])
    touched = np.concatenate([poly[sel][mask[sel]], new_ids])
    return P_new, T_new, touched
