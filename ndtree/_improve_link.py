"""The link condition of a collapse's edge ``uv``: ``Lk(u) & Lk(v) == Lk(uv)``.

The standard topological safeguard of edge contraction (Dey, Edelsbrunner, Guha,
Nekhayev).  With the new simplices all positively oriented in a valid triangulation
it always holds (see :mod:`ndtree.improve`), and :func:`ndtree.improve.improve`
checks it anyway.  :func:`link_ok` decides most moves from ``v``'s star and the
edges at the targets: the vertex level exactly (a neighbour of ``v`` adjacent to
``u`` must be a vertex of ``Lk(uv)``), the higher levels by a necessary condition
(a violating face has all its vertices in ``Lk(uv)``); the few moves that condition
leaves in doubt get the full check :func:`link_ok_full`, face by face over the
stars of ``u`` and ``v``.
"""
from __future__ import annotations

from itertools import combinations

import numpy as np

from ._improve_select import row_any
from ._keys import argsort, ranges, unique

__all__ = ["link_ok", "link_ok_full"]


def link_ok(S, st, moves):
    """``(len(moves),)`` bool: the link condition of each move's edge ``uv``.

    ``LN``, the vertices of ``Lk(uv)``, are those of ``v``'s star rows holding ``u``
    (a bit mask over positions in ``v``'s neighbour list).  Vertex level: every other
    neighbour ``w`` of ``v`` must not be adjacent to ``u``, looked up among the edges
    of the targets' stars.  Higher levels: a face of ``Lk(u) & Lk(v)`` outside
    ``Lk(uv)`` has all its vertices in ``LN`` (once the vertex level holds), so a
    move whose ``v``-star has no such face (other than ``Lk(uv)``'s) passes; the rest
    get :func:`link_ok_full`.  Degrees above 63 (no 64-bit mask) get it directly.

    Parameters
    ----------
    S : (M, d+1) intp ndarray
        The simplices.
    st : ndtree._improve_moves.Stars
        The round's stars.
    moves : (n,) int ndarray
        Moves (indices into ``st.pg``, ``st.pu``), at most one per group.

    Returns
    -------
    (n,) bool ndarray

    References
    ----------
    T. K. Dey, H. Edelsbrunner, S. Guha, D. V. Nekhayev, "Topology preserving edge
    contraction", Publ. Inst. Math. (Beograd) 66 (1999).
    """
    n, d = len(moves), st.d
    ok = np.ones(n, dtype=bool)
    if d < 2 or not n:
        return ok
    if st.K > 64 or n * st.K ** (d - 1) >= 2 ** 62:
        return link_ok_full(S, st, moves)
    grp, u = st.pg[moves], st.pu[moves]
    lu = (moves - st.nb_start[grp]).astype(np.uint64)
    one = np.uint64(1)
    cnt = st.ssize[grp]
    wv = np.repeat(np.arange(n), cnt)
    L = st.loc[ranges(st.sstart[grp], cnt)].astype(np.uint64)
    bits = one << L
    rowbits = bits[:, 0].copy()
    for j in range(1, d):
        rowbits |= bits[:, j]
    ubit = one << lu
    on_uv = (rowbits & ubit[wv]) != 0
    ln = np.bitwise_or.reduceat(np.where(on_uv, rowbits, np.uint64(0)), np.cumsum(cnt) - cnt)
    ln &= ~ubit                                        # LN: the vertices of Lk(uv)
    # vertex level: the neighbours w of v off LN and other than u are not adjacent to u
    deg = st.deg[grp]
    wq = np.repeat(np.arange(n), deg)
    lw = (np.arange(len(wq)) - np.repeat(np.cumsum(deg) - deg, deg)).astype(np.uint64)
    far = (((ln[wq] >> lw) & one) == 0) & (lw != lu[wq])
    wq, w = wq[far], st.pu[st.nb_start[grp][wq[far]] + lw[far].astype(np.int64)]
    ok[wq[_target_edges(S, st.N, u[wq], w)]] = False
    if d >= 3:
        doubt = _faces_off_edge_link(L, wv, on_uv, ln, lu, n, st.K, d) & ok
        if doubt.any():
            ok[doubt] = link_ok_full(S, st, moves[doubt])
    return ok


#: Odd 64-bit multiplier of the hash that screens the target edges (Knuth's
#: multiplicative hashing with the golden ratio).
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def _target_edges(S, N, a, b):
    """``(len(a),)`` bool: ``(a[k], b[k])`` is an edge of the simplices ``S``, looked up
    among the pairs of the rows holding some ``a``.  The pairs are first screened by a
    bit table of the queries' hashes (about 16 slots per query), so only a few are
    searched for among the sorted queries."""
    if not len(a):
        return np.zeros(0, dtype=bool)
    queries = unique(a.astype(np.int64) * N + b)
    bits = int(min(26, max(16, (16 * len(queries)).bit_length())))
    shift = np.uint64(64 - bits)

    def slot(k):
        return ((k.view(np.uint64) * _GOLDEN) >> shift).astype(np.intp)

    table = np.zeros(1 << bits, dtype=bool)
    table[slot(queries)] = True
    isA = np.zeros(N, dtype=bool)
    isA[a] = True
    hr, hc = np.nonzero(isA[S])
    centre = S[hr, hc].astype(np.int64) * N
    found = np.zeros(len(queries), dtype=bool)
    with np.errstate(over="ignore"):
        for j in range(S.shape[1]):
            keys = centre + S[hr, j]
            keys = keys[table[slot(keys)]]
            at = np.minimum(np.searchsorted(queries, keys), len(queries) - 1)
            found[at[queries[at] == keys]] = True
    return found[np.searchsorted(queries, a.astype(np.int64) * N + b)]


def _faces_off_edge_link(L, wv, on_uv, ln, lu, n, K, d):
    """``(n,)`` bool: moves whose ``v``-star has a face of 2 .. d-1 vertices, all in
    ``LN`` (bit mask ``ln``), that is not a face of ``Lk(uv)`` (the faces of the rows
    holding ``u``, without ``u``): the only candidates for a violation above the vertex
    level."""
    Ls = np.sort(L, axis=1)
    inln_s = ((ln[wv][:, None] >> Ls) & np.uint64(1)) == 1      # (rows, d): vertex in LN
    Ls = Ls.astype(np.int64)
    doubt = np.zeros(n, dtype=bool)
    for s in range(2, d):
        cand, link = [], []
        for cols in combinations(range(d), s):
            cols = list(cols)
            F = Ls[:, cols]
            keys = _face_keys(wv, F, K)
            all_in = np.all(inln_s[:, cols], axis=1)
            avoid = ~row_any(F == lu.astype(np.int64)[wv][:, None])
            link.append(keys[on_uv & avoid])
            cand.append(keys[~on_uv & all_in])
        cand = unique(np.concatenate(cand))
        off = cand[~np.isin(cand, unique(np.concatenate(link)), assume_unique=True)]
        doubt[off // K ** s] = True
    return doubt


def _face_keys(which, F, K):
    """Exact int64 keys ``which * K**s + F[:, 0] * K**(s-1) + ...`` of rows ``(which, F)``
    (entries of ``F`` in ``[0, K)``; the caller keeps ``(max(which) + 1) * K**s``
    below ``2**62``)."""
    key = which.astype(np.int64)
    for i in range(F.shape[1]):
        key = key * K + F[:, i]
    return key


def _star_of_targets(S, st, moves):
    """The stars of the moves' targets ``u``, as the other vertices of each star row
    (positions in ``v``'s neighbour list, ``K - 1`` for a vertex not adjacent to
    ``v``, such as ``v`` itself) with the move of each row."""
    d = st.d
    u = st.pu[moves]
    U, inv = unique(u, return_inverse=True)
    isU = np.zeros(st.N, dtype=bool)
    isU[U] = True
    hr, hc = np.nonzero(isU[S])
    hv = S[hr, hc]
    order = argsort(hv)
    hr, hc, hv = hr[order], hc[order], hv[order]
    ustart = np.searchsorted(hv, U)
    usize = np.searchsorted(hv, U, side="right") - ustart
    cnt = usize[inv]
    pos = ranges(ustart[inv], cnt)
    which = np.repeat(np.arange(len(moves)), cnt)
    R = S[hr[pos]]
    others = R[np.arange(d + 1)[None, :] != hc[pos][:, None]].reshape(-1, d)
    grp = st.pg[moves][which]
    key = grp[:, None].astype(np.int64) * st.N + others
    at = np.minimum(np.searchsorted(st.pkey, key), len(st.pkey) - 1)
    loc = np.where(st.pkey[at] == key, at - st.nb_start[grp][:, None], st.K - 1)
    return which, np.sort(loc, axis=1)


def link_ok_full(S, st, moves):
    """``(len(moves),)`` bool: the link condition of each move's edge ``uv``, every level.

    For each face size ``s = 1 .. d-1``: the ``(s-1)``-simplices in both ``Lk(u)``
    and ``Lk(v)`` are exactly those of ``Lk(uv)``.  ``Lk(uv)`` is always contained in
    the intersection, so the counts are compared: the distinct faces of ``v``'s star
    rows (without ``v``, avoiding ``u``) that also occur in ``u``'s star rows (without
    ``u``, avoiding ``v``), against the distinct faces of the rows holding both.
    Faces are written in positions of ``v``'s neighbour list, so keys stay small;
    the moves are taken in chunks whose keys fit in 62 bits.

    References
    ----------
    T. K. Dey, H. Edelsbrunner, S. Guha, D. V. Nekhayev, "Topology preserving edge
    contraction", Publ. Inst. Math. (Beograd) 66 (1999): the link condition.
    """
    n, d = len(moves), st.d
    ok = np.ones(n, dtype=bool)
    if d < 2 or not n:
        return ok
    span = st.K ** (d - 1)
    if span >= 2 ** 62:
        raise ValueError(f"vertex degree {st.K - 1} too large for the link condition's keys in d = {d}")
    step = max(1, min(1 << 17, (2 ** 62) // span - 1))
    for c0 in range(0, n, step):
        ok[c0:c0 + step] = _link_ok_chunk(S, st, moves[c0:c0 + step])
    return ok


def _link_ok_chunk(S, st, moves):
    """:func:`link_ok_full` for moves whose face keys fit in 62 bits."""
    n, d, K = len(moves), st.d, st.K
    grp = st.pg[moves]
    lu = moves - st.nb_start[grp]                 # u's position in v's neighbour list
    cnt = st.ssize[grp]
    wv = np.repeat(np.arange(n), cnt)
    Lv = np.sort(st.loc[ranges(st.sstart[grp], cnt)], axis=1)
    on_uv = row_any(Lv == lu[wv][:, None])
    wu, Lu = _star_of_targets(S, st, moves)
    ok = np.ones(n, dtype=bool)
    for s in range(1, d):
        kv, kuv, ku = [], [], []
        for cols in combinations(range(d), s):
            F = Lv[:, list(cols)]
            avoid = ~row_any(F == lu[wv][:, None])
            kv.append(_face_keys(wv[avoid], F[avoid], K))
            both = avoid & on_uv
            kuv.append(_face_keys(wv[both], F[both], K))
            H = Lu[:, list(cols)]
            near = H[:, -1] < K - 1              # rows sorted: the last is the largest
            ku.append(_face_keys(wu[near], H[near], K))
        div = K ** s
        inter = np.intersect1d(unique(np.concatenate(kv)), unique(np.concatenate(ku)), assume_unique=True)
        n_inter = np.bincount(inter // div, minlength=n)
        n_uv = np.bincount(unique(np.concatenate(kuv)) // div, minlength=n)
        ok &= n_inter == n_uv
    return ok


