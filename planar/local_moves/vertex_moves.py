"""The two moves of a Steiner vertex ``v`` judged on its star alone (Section 6 of the
paper: remove Steiner points and optimise locally):

* **half-edge collapse** ``v -> u`` into a neighbour ``u``: the triangles on the edge
  ``uv`` disappear, every other triangle of ``v``'s star gets ``u`` for ``v``.  It keeps
  a valid triangulation when every new triangle turns strictly counter-clockwise
  (decided exactly: ``v``'s link polygon is then star-shaped from ``u``) and the link
  condition holds (``u`` and ``v`` share no neighbour but the apexes of ``uv``'s
  triangles, so no edge is created twice).  A boundary vertex collapses only along
  the boundary, and only where the new boundary edge lies on the domain boundary,
  so the covered region stays the same.
* **relocation** of an interior ``v`` towards the point minimising the sum of the
  distances to its neighbours (one Weiszfeld step for the Fermat--Weber problem,
  tried at full, half and quarter length), valid when every triangle of the star
  still turns counter-clockwise.

Either is accepted only when every triangle it creates keeps the angle bounds and
the total edge length strictly decreases (by more than :data:`GAIN_RTOL` of the
lengths involved, so the float total cannot go up either).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ndtree.predicates import orient2d

from .geometry import AngleBounds, angles_ok, lengths, positive
from .topology import Topology

__all__ = ["MoveContext", "VertexMoves", "collapse_moves", "relocation_moves", "best_per_vertex",
           "empty_moves", "GAIN_RTOL", "RELOCATION_STEPS", "RELOCATION_RTOL"]

#: A move must shorten the edges it touches by more than this fraction of their
#: length: rounding in the lengths (a few ulps each) never makes a loss look like a gain.
GAIN_RTOL = 1e-12

#: Fractions of the Weiszfeld step tried for a relocation, longest first.
RELOCATION_STEPS = (1.0, 0.5, 0.25)

#: A relocation must shorten its star's edges by this fraction: smaller steps of the
#: Weiszfeld iteration change the total by little and would keep every vertex
#: moving for thousands of rounds.
RELOCATION_RTOL = 1e-3


@dataclass
class MoveContext:
    """What every move is judged against: the coordinate scale (a power of two), the
    angle bounds (or None), the domain (or None: then only an exactly straight
    boundary vertex may be removed) and the number of input vertices (never moved)."""

    scale: float
    bounds: AngleBounds | None
    domain: object
    n_input: int


@dataclass
class VertexMoves:
    """Candidate moves, one row each: vertex ``v``, collapse target ``u`` (-1 for a
    relocation of ``v``), new position ``at (k, 2)`` (of ``v`` for a relocation, of ``u``
    where ``relocate_u``: a merge, :mod:`planar.local_moves.merges`), the length ``gain``."""

    v: np.ndarray
    u: np.ndarray
    at: np.ndarray
    gain: np.ndarray
    relocate_u: np.ndarray = None

    def __post_init__(self):
        if self.relocate_u is None:
            self.relocate_u = np.zeros(len(self.v), dtype=bool)

    @classmethod
    def concat(cls, parts):
        return cls(*(np.concatenate([getattr(p, f) for p in parts])
                     for f in ("v", "u", "at", "gain", "relocate_u")))

    def subset(self, idx):
        return VertexMoves(self.v[idx], self.u[idx], self.at[idx], self.gain[idx], self.relocate_u[idx])


def _boundary_allowed(P, topo, v, u, pe, a, b, ctx):
    """For boundary pairs ``(v, u)`` (``u`` a boundary neighbour of ``v``): whether the
    boundary edge that replaces ``v``'s two lies on the domain boundary, facing out."""
    ok = np.ones(len(v), dtype=bool)
    bp = np.flatnonzero(topo.on_boundary[v])
    if not bp.size:
        return ok
    into_prev = u[bp] == topo.bprev[v[bp]]          # tail -> v -> head becomes tail -> head
    tail = np.where(into_prev, u[bp], topo.bprev[v[bp]])
    head = np.where(into_prev, topo.bnext[v[bp]], u[bp])
    # the apex of the triangle that will hold the new boundary edge
    slot = np.full(len(v), -1)
    slot[bp] = np.arange(bp.size)
    s = slot[pe]
    e_prev = (s >= 0) & (u[pe] == topo.bprev[v[pe]]) & (a == topo.bnext[v[pe]])
    e_next = (s >= 0) & (u[pe] == topo.bnext[v[pe]]) & (b == topo.bprev[v[pe]])
    apex = np.full(bp.size, -1)
    apex[s[e_prev]] = b[e_prev]
    apex[s[e_next]] = a[e_next]
    good = (apex >= 0) & (apex != u[bp])
    if ctx.domain is None:
        good &= _straight(P, tail, v[bp], head)
    else:
        g = np.flatnonzero(good)
        if g.size:
            facets = np.stack([P[tail[g]], P[head[g]]], axis=1)
            on, out = ctx.domain.classify_boundary_facets(facets, P[apex[g]])
            good[g] = on & out
    ok[bp] = good
    return ok


def _straight(P, a, v, b):
    return orient2d(P[a], P[v], P[b]) == 0


def collapse_moves(P: np.ndarray, topo: Topology, cand: np.ndarray, ctx: MoveContext) -> VertexMoves:
    """Every valid length-decreasing half-edge collapse of the vertices ``cand``.

    Parameters
    ----------
    P : (nv, 2) float64
        Vertex coordinates.
    topo : Topology
        The mesh's incidences.
    cand : (k,) int64
        Steiner vertices to try, pairwise non-adjacent.
    ctx : MoveContext
        Scale, bounds, domain.

    Returns
    -------
    VertexMoves
        The valid collapses ``v -> u`` with their gains (possibly several per ``v``).
    """
    owner, u = topo.neighbours_of(cand)
    v = cand[owner]
    keep = ~topo.on_boundary[v] | (u == topo.bnext[v]) | (u == topo.bprev[v])
    v, u = v[keep], u[keep]
    npair = len(v)
    if not npair:
        return empty_moves()
    # the star's triangles with u for v: the ones on uv vanish, the rest must stay CCW
    pe, corner = topo.corners_of(v)
    a, b, uu = topo.corner_next[corner], topo.corner_prev[corner], u[pe]
    gone = (a == uu) | (b == uu)
    live = np.flatnonzero(~gone)
    ok_e = np.ones(len(pe), dtype=bool)
    A, B, C = P[uu[live]], P[a[live]], P[b[live]]
    ok_e[live] = positive(A, B, C) & angles_ok(A, B, C, ctx.bounds, ctx.scale)
    valid = np.bincount(pe, weights=~ok_e, minlength=npair) == 0
    shared = np.bincount(pe, weights=gone, minlength=npair)
    valid &= _boundary_allowed(P, topo, v, u, pe, a, b, ctx)
    # lengths: all of v's edges go; u gains an edge to each neighbour it lacks
    pw, w = topo.neighbours_of(v)
    uw = u[pw]
    other = w != uw
    exists = other & topo.has_edge(uw, w)
    valid &= np.bincount(pw, weights=exists, minlength=npair) == shared     # link condition
    removed = np.bincount(pw, weights=lengths(P[v[pw]], P[w], ctx.scale), minlength=npair)
    new = np.flatnonzero(other & ~exists)
    added = np.bincount(pw[new], weights=lengths(P[uw[new]], P[w[new]], ctx.scale), minlength=npair)
    gain = removed - added
    valid &= gain > GAIN_RTOL * (removed + added)
    sel = np.flatnonzero(valid)
    return VertexMoves(v[sel], u[sel], np.zeros((sel.size, 2)), gain[sel])


def relocation_moves(P: np.ndarray, topo: Topology, cand: np.ndarray, ctx: MoveContext) -> VertexMoves:
    """Every valid length-decreasing relocation of the interior vertices among ``cand``.

    Parameters
    ----------
    P : (nv, 2) float64
        Vertex coordinates.
    topo : Topology
        The mesh's incidences.
    cand : (k,) int64
        Steiner vertices to try, pairwise non-adjacent (boundary ones are skipped).
    ctx : MoveContext
        Scale, bounds.

    Returns
    -------
    VertexMoves
        For each vertex the longest valid step among :data:`RELOCATION_STEPS`.
    """
    cand = cand[~topo.on_boundary[cand]]
    if not cand.size:
        return empty_moves()
    s = ctx.scale
    owner, w = topo.neighbours_of(cand)
    X = P[cand] / s
    W = P[w] / s
    dist = np.hypot(*(W - X[owner]).T)
    inv = 1.0 / np.maximum(dist, np.finfo(float).tiny)
    tot = np.bincount(owner, weights=inv, minlength=cand.size)
    F = np.stack([np.bincount(owner, weights=inv * W[:, k], minlength=cand.size) for k in range(2)], 1)
    F /= tot[:, None]
    before = np.bincount(owner, weights=dist, minlength=cand.size)
    pc, corner = topo.corners_of(cand)
    a, b = topo.corner_next[corner], topo.corner_prev[corner]
    best_gain = np.zeros(cand.size)
    best_at = np.zeros((cand.size, 2))
    for t in RELOCATION_STEPS[::-1]:                 # longer steps overwrite shorter ones
        Q = (X + t * (F - X)) * s
        ok = positive(Q[pc], P[a], P[b]) & angles_ok(Q[pc], P[a], P[b], ctx.bounds, s)
        valid = np.bincount(pc, weights=~ok, minlength=cand.size) == 0
        valid &= np.any(Q != P[cand], axis=1)
        after = np.bincount(owner, weights=lengths(Q[owner], P[w], s), minlength=cand.size)
        gain = before - after
        take = valid & (gain > RELOCATION_RTOL * before) & (gain > best_gain)
        best_gain[take] = gain[take]
        best_at[take] = Q[take]
    sel = np.flatnonzero(best_gain > 0)
    return VertexMoves(cand[sel], np.full(sel.size, -1), best_at[sel], best_gain[sel])


def best_per_vertex(moves: VertexMoves) -> VertexMoves:
    """The move of largest gain for each vertex.

    Parameters
    ----------
    moves : VertexMoves
        Candidates, any number per vertex.

    Returns
    -------
    VertexMoves
        One per vertex (ties: the smallest target id, plain collapse before merge).
    """
    if not len(moves.v):
        return moves
    order = np.lexsort((moves.relocate_u, moves.u, -moves.gain, moves.v))
    first = np.ones(order.size, dtype=bool)
    first[1:] = moves.v[order][1:] != moves.v[order][:-1]
    return moves.subset(order[first])


def empty_moves() -> VertexMoves:
    """An empty set of moves.

    Returns
    -------
    VertexMoves
    """
    z = np.zeros(0, dtype=np.int64)
    return VertexMoves(z, z.copy(), np.zeros((0, 2)), np.zeros(0))
