"""Which Steiner vertices :func:`ndtree.improve.improve` tries to remove in a round.

A round collapses several vertices at once; their stars must not share a simplex,
so that the collapses do not interact (each one retiles its own star, Section 6's
"removing Steiner points" done in parallel).  Two vertices share a simplex exactly
when they share an edge, so the round's vertices form an *independent set* of the
edge graph.  It is chosen Luby-style: a candidate is taken when its rank is
smaller than every candidate neighbour's, the taken vertices and their neighbours
leave, and the pass repeats on the rest, so that the set is (nearly) maximal.
Everything is deterministic: the rank orders the vertices by their shortest
incident edge (short edges first, the collapses most likely to shorten the
triangulation) and breaks ties by a fixed hash of the vertex's original id.
"""
from __future__ import annotations

import numpy as np

__all__ = ["vertex_rank", "independent_set", "row_any", "SELECTION_PASSES"]

#: Luby passes per round: each takes the local minima of the rank among the
#: candidates left and removes their neighbours; after a few passes hardly any
#: candidate is left without a taken neighbour, and the next round picks up the rest.
SELECTION_PASSES = 6


def _mix(x):
    """A fixed 64-bit integer hash (the splitmix64 finaliser) of ``x`` (uint64): the
    tie-break of equal shortest edges, the same on every run and platform."""
    x = np.asarray(x, dtype=np.uint64).copy()
    with np.errstate(over="ignore"):
        x ^= x >> np.uint64(30)
        x *= np.uint64(0xBF58476D1CE4E5B9)
        x ^= x >> np.uint64(27)
        x *= np.uint64(0x94D049BB133111EB)
        x ^= x >> np.uint64(31)
    return x


def vertex_rank(n_vertices, edges, lengths):
    """The selection order of the vertices: ``rank (N,) int64``, a permutation of
    ``0 .. N-1``; smaller is taken first.

    Parameters
    ----------
    n_vertices : int
        N, the number of vertices.
    edges : (E, 2) int ndarray
        The edges of the triangulation.
    lengths : (E,) float64 ndarray
        Their lengths.

    Returns
    -------
    (N,) int64 ndarray
        The position of each vertex when the vertices are sorted by their shortest
        incident edge (a vertex without edges last), ties by :func:`_mix` of the id.
    """
    N = int(n_vertices)
    shortest = np.full(N, np.inf)
    if len(edges):
        np.minimum.at(shortest, edges[:, 0], lengths)
        np.minimum.at(shortest, edges[:, 1], lengths)
    order = np.lexsort((_mix(np.arange(N)), shortest))
    rank = np.empty(N, dtype=np.int64)
    rank[order] = np.arange(N)
    return rank


def row_any(B):
    """``B.any(axis=1)`` for a boolean ``(n, k)`` array with small ``k``, by or-ing its
    columns (numpy's reduction along a short axis is several times slower)."""
    out = B[:, 0].copy()
    for j in range(1, B.shape[1]):
        out |= B[:, j]
    return out


def independent_set(simplices, candidate, rank, passes=SELECTION_PASSES):
    """Candidates no two of which share a simplex, taken by rank (Luby's local minima).

    In each pass a candidate is taken when it is the smallest-ranked candidate of
    every simplex containing it (counted per vertex against its number of simplices,
    so no edge list is needed); the vertices of the taken ones' simplices then stop
    being candidates.

    Parameters
    ----------
    simplices : (M, d+1) intp ndarray
    candidate : (N,) bool ndarray
        The vertices that may be taken.
    rank : (N,) int64 ndarray
        Distinct ranks (:func:`vertex_rank`); smaller is taken first.
    passes : int
        At most this many passes.

    Returns
    -------
    (N,) bool ndarray
        The taken vertices: a subset of the candidates with a simplex each, no two
        in one simplex.
    """
    N = len(candidate)
    taken = np.zeros(N, dtype=bool)
    live = np.asarray(candidate, dtype=bool).copy()
    S = simplices
    has = row_any(live[S])
    if not has.all():
        S = S[has]
    n_rows = np.bincount(S.ravel(), minlength=N)     # a candidate's rows are all in S
    itype = np.int32 if N < 2 ** 31 - 1 else np.int64
    by_rank = np.empty(N + 1, dtype=itype)          # rank N: no candidate (vertex N: none)
    by_rank[rank] = np.arange(N, dtype=itype)
    by_rank[N] = N
    rank_of = rank.astype(itype)
    for _ in range(passes):
        r = np.where(live, rank_of, itype(N))[S]
        low = r[:, 0].copy()
        for j in range(1, S.shape[1]):
            np.minimum(low, r[:, j], out=low)
        keep = low < N
        k = int(np.count_nonzero(keep))
        if not k:
            break
        if k < 0.75 * len(S):                       # drop the rows without candidates
            S, low = S[keep], low[keep]
        winner = by_rank[low]
        new = live & (np.bincount(winner, minlength=N + 1)[:N] == n_rows)
        if not new.any():
            break
        taken |= new
        blocked = np.zeros(N, dtype=bool)
        blocked[S[np.append(new, False)[winner]].ravel()] = True
        live &= ~blocked
    return taken
