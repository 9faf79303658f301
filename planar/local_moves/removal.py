"""Removal of an interior Steiner vertex ``v`` with the best re-triangulation of its
link polygon: the exact minimum weight triangulation of the polygon
(:func:`planar.local_moves.star_mwt.polygon_mwt_batch`, the Gilbert--Klincsek
dynamic program; with angle bounds, over the triangulations whose triangles keep
them).  Every fan of a half-edge collapse is one of these triangulations, so the
removal is the best collapse-free way to delete ``v`` (Section 6 of the paper:
remove Steiner points).

The link of ``v`` is read in counter-clockwise order by following each corner's
link edge ``next -> prev`` to the corner that starts where it ends (exact: integer
ids), so the polygon handed to the dynamic program is simple.  Accepted when the
diagonals are shorter than ``v``'s edges by more than
:data:`~planar.local_moves.vertex_moves.GAIN_RTOL` of the two.
"""
from __future__ import annotations

import numpy as np

from ndtree.predicates import orient2d

from .geometry import lengths
from .star_mwt import polygon_mwt_batch
from .topology import Topology
from .vertex_moves import GAIN_RTOL, MoveContext, VertexMoves, empty_moves

__all__ = ["removal_moves", "ordered_links", "MAX_LINK"]

#: The largest link re-triangulated exactly (the dynamic program costs ``k**3``).
MAX_LINK = 12


def ordered_links(topo: Topology, v: np.ndarray, k: int) -> np.ndarray:
    """``(len(v), k)`` the links of interior vertices of degree ``k``, counter-clockwise.

    Parameters
    ----------
    topo : Topology
        The mesh's incidences.
    v : (s,) int64
        Interior vertices, each with exactly ``k`` corners.
    k : int
        Their degree.

    Returns
    -------
    (s, k) int64
        Row ``i``: the neighbours of ``v[i]`` in counter-clockwise order.
    """
    start = topo.corner_ptr[v]
    corners = start[:, None] + np.arange(k)                   # (s, k) corner ids
    nxt = topo.corner_next[corners]
    prv = topo.corner_prev[corners]
    # successor of corner j: the corner of the same vertex whose next is j's prev
    succ = np.argmax(nxt[:, None, :] == prv[:, :, None], axis=2)   # (s, k) local index
    out = np.empty((len(v), k), dtype=np.int64)
    cur = np.zeros(len(v), dtype=np.int64)
    rows = np.arange(len(v))
    for j in range(k):
        out[:, j] = nxt[rows, cur]
        cur = succ[rows, cur]
    return out


def removal_moves(P: np.ndarray, topo: Topology, cand: np.ndarray, ctx: MoveContext):
    """The valid length-decreasing removals of the interior vertices among ``cand``.

    Parameters
    ----------
    P : (nv, 2) float64
        Vertex coordinates.
    topo : Topology
        The mesh's incidences.
    cand : (k,) int64
        Steiner vertices to try, pairwise non-adjacent (boundary ones are skipped).
    ctx : MoveContext
        Scale and angle bounds.

    Returns
    -------
    moves : VertexMoves
        One row per accepted removal (``u = -2``).
    triangles : (r, MAX_LINK - 2, 3) int64
        The new triangles of each removal, padded with -1.
    """
    deg = topo.corner_ptr[cand + 1] - topo.corner_ptr[cand]
    cand = cand[~topo.on_boundary[cand] & (deg >= 3) & (deg <= MAX_LINK)]
    deg = topo.corner_ptr[cand + 1] - topo.corner_ptr[cand]
    scaled = P / ctx.scale
    angles = None if ctx.bounds is None else (ctx.bounds.lo, ctx.bounds.hi_effective)
    parts, tri_parts = [], []
    for k in np.unique(deg):
        v = cand[deg == k]
        link = ordered_links(topo, v, int(k))
        cost, tris, ok = polygon_mwt_batch(scaled, link, angles=angles, max_size=MAX_LINK)
        removed = lengths(np.repeat(P[v], k, axis=0), P[link.ravel()], ctx.scale).reshape(-1, k).sum(1)
        gain = removed - np.where(ok, cost, np.inf)
        ok &= gain > GAIN_RTOL * (removed + np.where(ok, cost, 0))
        # the scaled coordinates are exact copies unless they underflow: confirm on the raw ones
        t = tris[ok].reshape(-1, 3)
        exact = (orient2d(P[t[:, 0]], P[t[:, 1]], P[t[:, 2]]) > 0).reshape(-1, int(k) - 2).all(axis=1)
        sel = np.flatnonzero(ok)[exact]
        if not sel.size:
            continue
        pad = np.full((sel.size, MAX_LINK - 2, 3), -1, dtype=np.int64)
        pad[:, :int(k) - 2] = tris[sel]
        parts.append(VertexMoves(v[sel], np.full(sel.size, -2), np.zeros((sel.size, 2)), gain[sel]))
        tri_parts.append(pad)
    if not parts:
        return empty_moves(), np.zeros((0, MAX_LINK - 2, 3), dtype=np.int64)
    return VertexMoves.concat(parts), np.concatenate(tri_parts)
