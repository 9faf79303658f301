"""The adjacency a round of local moves reads: each vertex's corners (its triangles,
with the vertex first), its neighbours, the boundary half-edges through it, and a
sorted table of the undirected edges for membership queries.

Built from scratch once per round by two sorts over the corners, so a round's
moves always see a consistent mesh; the moves of one round are chosen with disjoint
stars (:mod:`planar.local_moves.select`), so none of them invalidates another's view.
"""
from __future__ import annotations

import numpy as np

__all__ = ["Topology"]


class Topology:
    """The incidences of a triangulation ``T (m, 3)`` (counter-clockwise) on ``nv`` vertices.

    Attributes
    ----------
    corner_ptr : (nv + 1,) int64
        Vertex ``v``'s corners are ``corner_tri[corner_ptr[v]:corner_ptr[v + 1]]``.
    corner_tri : (3m,) int64
        The triangle of each corner, grouped by vertex.
    corner_next, corner_prev : (3m,) int64
        The vertices after and before the corner's vertex in its triangle
        (counter-clockwise): the link edge ``next -> prev`` of the vertex.
    degree : (nv,) int64
        Number of neighbours: corners, plus one for a boundary vertex.
    bnext, bprev : (nv,) int64
        For a vertex on the boundary, the heads of its outgoing and the tail of its
        incoming boundary half-edge (the domain lies to the left); -1 inside.
    pinched : (nv,) bool
        More than one boundary half-edge leaves the vertex (the region is pinched
        there): such a vertex is never moved or removed.
    edge_keys : (e,) int64
        Sorted keys ``min * nv + max`` of the undirected edges.
    twin : (3m,) int64
        For half-edge ``3t + i`` (from ``T[t, i]`` to ``T[t, (i + 1) % 3]``) the opposite
        half-edge, or -1 on the boundary.
    """

    def __init__(self, T: np.ndarray, nv: int):
        T = np.asarray(T, dtype=np.int64)
        self.nv = int(nv)
        self.T = T
        m = len(T)
        flat = T.ravel()
        order = np.argsort(flat, kind="stable")
        counts = np.bincount(flat, minlength=nv)
        self.corner_ptr = np.zeros(nv + 1, dtype=np.int64)
        np.cumsum(counts, out=self.corner_ptr[1:])
        self.corner_tri = order // 3
        pos = order % 3
        self.corner_next = T[self.corner_tri, (pos + 1) % 3]
        self.corner_prev = T[self.corner_tri, (pos + 2) % 3]
        # undirected edges: each interior edge is two half-edges (twins), a boundary edge one;
        # half-edge 3t + i runs from T[t, i] to T[t, i + 1]
        a = flat
        b = T[:, [1, 2, 0]].ravel()
        key = np.minimum(a, b) * nv + np.maximum(a, b)
        by_key = np.argsort(key, kind="stable")
        ks = key[by_key]
        same = ks[1:] == ks[:-1]
        self.twin = np.full(3 * m, -1, dtype=np.int64)
        self.twin[by_key[:-1][same]] = by_key[1:][same]
        self.twin[by_key[1:][same]] = by_key[:-1][same]
        first = np.ones(ks.size, dtype=bool)
        first[1:] = ~same
        self.edge_keys = ks[first]
        boundary = np.flatnonzero(self.twin < 0)               # half-edges on the boundary
        self.bnext = np.full(nv, -1, dtype=np.int64)
        self.bprev = np.full(nv, -1, dtype=np.int64)
        out_count = np.bincount(a[boundary], minlength=nv)
        self.bnext[a[boundary]] = b[boundary]
        self.bprev[b[boundary]] = a[boundary]
        self.pinched = out_count > 1
        self.on_boundary = out_count > 0
        self.degree = counts + self.on_boundary
        self.n_triangles = m

    def corners_of(self, v: np.ndarray):
        """The corners of the vertices ``v (k,)``: ``(owner (c,), corner (c,))``, where
        ``owner`` indexes ``v`` and ``corner`` the corner arrays, grouped by owner."""
        start = self.corner_ptr[v]
        count = self.corner_ptr[v + 1] - start
        owner = np.repeat(np.arange(len(v)), count)
        first = np.repeat(np.cumsum(count) - count, count)
        corner = np.repeat(start, count) + (np.arange(owner.size) - first)
        return owner, corner

    def neighbours_of(self, v: np.ndarray):
        """The neighbours of the vertices ``v (k,)``: ``(owner (c,), w (c,))`` -- the
        ``next`` vertex of every corner, and for a boundary vertex its boundary
        predecessor, which no corner lists as ``next``."""
        owner, corner = self.corners_of(v)
        w = self.corner_next[corner]
        extra = np.flatnonzero(self.bprev[v] >= 0)
        if extra.size:
            owner = np.concatenate([owner, extra])
            w = np.concatenate([w, self.bprev[v[extra]]])
        return owner, w

    def has_edge(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether ``(a, b)`` is an edge, elementwise (exact: a sorted-key lookup)."""
        key = np.minimum(a, b) * self.nv + np.maximum(a, b)
        i = np.searchsorted(self.edge_keys, key)
        i = np.minimum(i, len(self.edge_keys) - 1)
        return self.edge_keys[i] == key

    def neighbour_max(self, value: np.ndarray) -> np.ndarray:
        """``max(value[w])`` over the neighbours ``w`` of every vertex (``-inf``-like
        minimum of the dtype for a vertex with none)."""
        vals = value[self.corner_next]          # corners are grouped by vertex
        out = np.full(self.nv, np.iinfo(value.dtype).min if value.dtype.kind in "iu" else -np.inf,
                      dtype=value.dtype)
        has = self.corner_ptr[1:] > self.corner_ptr[:-1]
        if vals.size:
            red = np.maximum.reduceat(vals, self.corner_ptr[:-1][has])
            out[has] = red
        b = np.flatnonzero(self.bprev >= 0)
        out[b] = np.maximum(out[b], value[self.bprev[b]])
        return out
