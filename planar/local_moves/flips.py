"""Length-decreasing edge flips: the diagonal ``ab`` of the quadrilateral ``acbd``
formed by its two triangles is replaced by ``cd`` when both new triangles turn
strictly counter-clockwise (decided exactly: the quadrilateral is then convex),
``|cd|`` is shorter than ``|ab|`` and the new triangles keep the angle bounds.

Each round flips a set of edges no two of which share a triangle (every triangle
takes part in at most its best flip), so the flips are independent.  Boundary edges
have one triangle and are never flipped: the covered region is unchanged.
"""
from __future__ import annotations

import numpy as np

from .geometry import angles_ok, lengths, positive
from .topology import Topology
from .vertex_moves import GAIN_RTOL, MoveContext

__all__ = ["flip_round"]


def flip_round(P: np.ndarray, T: np.ndarray, topo: Topology, ctx: MoveContext):
    """Apply one round of independent length-decreasing flips.

    Parameters
    ----------
    P : (nv, 2) float64
        Vertex coordinates.
    T : (m, 3) int64
        Counter-clockwise triangles; not modified.
    topo : Topology
        The incidences of ``T``.
    ctx : MoveContext
        Scale and angle bounds.

    Returns
    -------
    T_new : (m, 3) int64
        The triangles after the flips (a new array).
    touched : (k,) int64
        The vertices of the flipped quadrilaterals.
    gain : float
        The total length removed, in units of ``ctx.scale``.
    """
    h1 = np.flatnonzero(topo.twin > np.arange(topo.twin.size))     # one half-edge per interior edge
    h2 = topo.twin[h1]
    t1, i1 = h1 // 3, h1 % 3
    t2, i2 = h2 // 3, h2 % 3
    a, b, c = T[t1, i1], T[t1, (i1 + 1) % 3], T[t1, (i1 + 2) % 3]
    d = T[t2, (i2 + 2) % 3]
    gain = lengths(P[a], P[b], ctx.scale) - lengths(P[c], P[d], ctx.scale)
    cand = np.flatnonzero(gain > GAIN_RTOL * lengths(P[a], P[b], ctx.scale))
    a, b, c, d, t1, t2, gain = (x[cand] for x in (a, b, c, d, t1, t2, gain))
    ok = positive(P[c], P[a], P[d]) & positive(P[d], P[b], P[c])
    ok &= angles_ok(P[c], P[a], P[d], ctx.bounds, ctx.scale) & angles_ok(P[d], P[b], P[c], ctx.bounds, ctx.scale)
    a, b, c, d, t1, t2, gain = (x[ok] for x in (a, b, c, d, t1, t2, gain))
    T_new = T.copy()
    if not gain.size:
        return T_new, np.zeros(0, dtype=np.int64), 0.0
    # every triangle keeps only its best flip: rank the flips (largest gain first)
    rank = np.empty(gain.size, dtype=np.int64)
    rank[np.lexsort((np.arange(gain.size), -gain))] = np.arange(gain.size)
    best = np.full(len(T), gain.size, dtype=np.int64)
    np.minimum.at(best, t1, rank)
    np.minimum.at(best, t2, rank)
    take = (best[t1] == rank) & (best[t2] == rank)
    a, b, c, d, t1, t2 = (x[take] for x in (a, b, c, d, t1, t2))
    T_new[t1] = np.stack([c, a, d], axis=1)
    T_new[t2] = np.stack([d, b, c], axis=1)
    return T_new, np.unique(np.concatenate([a, b, c, d])), float(gain[take].sum())
