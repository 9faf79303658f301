"""The half-edge collapses of one round of :func:`ndtree.improve.improve`, vectorised
over the round's vertices (an independent set, :mod:`ndtree._improve_select`).

Collapsing vertex ``v`` into a neighbour ``u`` deletes the simplices on edge
``uv`` and replaces ``v`` by ``u`` in the rest of ``v``'s star.  For every taken
``v`` and every neighbour ``u`` (a *move* ``(v, u)``) this module finds

* the length change (:func:`move_gains`): the collapse removes ``v``'s edges and
  adds ``(u, w)`` for the neighbours ``w`` of ``v`` not adjacent to ``u``.  Under the
  link condition those are the neighbours of ``v`` off ``u``'s triangles in ``v``'s
  link, so the change is read off ``v``'s star alone;
* whether the new simplices are all positively oriented (exactly: the facet filter
  of :mod:`ndtree._improve_facets` for d = 2, 3, falling back to
  :func:`ndtree.predicates.simplex_orientation`) and within an angle bound
  (:func:`geometry_ok`);
* the link condition ``Lk(u) & Lk(v) == Lk(uv)`` in every dimension
  (:func:`ndtree._improve_link.link_ok`);

and applies the chosen moves (:func:`apply_moves`).
"""
from __future__ import annotations

import numpy as np

from ._improve_angles import CHUNK, simplex_angles
from ._improve_facets import FacetPlanes
from ._improve_select import row_any
from ._keys import argsort, ranges, unique
from .predicates import simplex_orientation
from .triangulation import lengths_into

__all__ = ["Stars", "move_gains", "geometry_ok", "apply_moves", "distances"]

#: Entries per chunk of the all-pairs length sums of :func:`move_gains`.
PAIR_CHUNK = 1 << 22


def distances(P, a, b, scale):
    """``|P[b] - P[a]|`` for index arrays ``a, b``, in units of ``scale`` and back."""
    out = np.empty(len(a), dtype=np.float64)
    for c0 in range(0, len(a), PAIR_CHUNK):
        lengths_into(P, a[c0:c0 + PAIR_CHUNK], b[c0:c0 + PAIR_CHUNK], scale, out[c0:c0 + PAIR_CHUNK])
    return out


class Stars:
    """The stars of the round's vertices ``V`` and their moves, as CSR arrays.

    Attributes
    ----------
    V : (G,) intp
        The taken vertices, increasing; vertex ``V[g]`` is *group* ``g``.
    rows, col, g : (R,) intp
        The simplices of the stars, grouped by ``g`` (each in one star, the vertices
        being independent); ``V[g]`` is column ``col`` of simplex ``rows``.
    SR : (R, d+1) intp
        ``simplices[rows]``.
    sstart, ssize : (G,) int64
        Each group's range of star rows.
    pg, pu : (Q,) intp
        The moves: collapse ``V[pg]`` into its neighbour ``pu``, sorted by group and
        then by ``pu``; the moves of a group are its neighbour list.
    nb_start, deg : (G,) int64
        Each group's range of moves (its neighbours).
    others : (R, d) intp
        The other vertices of each star row (without ``V[g]``), in row order.
    loc : (R, d) int64
        The same, as positions in the group's neighbour list.
    K : int
        One more than the largest degree (a base for keys of positions).
    """

    def __init__(self, S, taken):
        N, d1 = len(taken), S.shape[1]
        self.d = d = d1 - 1
        self.N = N
        self.V = V = np.flatnonzero(taken)
        self.G = G = len(V)
        hit = taken[S]
        rows = np.flatnonzero(row_any(hit))
        col = np.argmax(hit[rows], axis=1)
        g = np.searchsorted(V, S[rows, col])
        order = argsort(g)
        self.rows, self.col, self.g = rows[order], col[order], g[order]
        self.ssize = np.bincount(self.g, minlength=G).astype(np.int64)
        self.sstart = np.cumsum(self.ssize) - self.ssize
        self.SR = S[self.rows]
        self.others = others = self.SR[np.arange(d1)[None, :] != self.col[:, None]].reshape(-1, d)
        key = self.g[:, None].astype(np.int64) * N + others
        pkey, inv = unique(key, return_inverse=True)
        self.pkey = pkey
        self.pg = (pkey // N).astype(np.intp)
        self.pu = (pkey - self.pg * N).astype(np.intp)
        self.deg = np.bincount(self.pg, minlength=G).astype(np.int64)
        self.nb_start = np.cumsum(self.deg) - self.deg
        self.loc = inv.reshape(-1, d) - self.nb_start[self.g][:, None]
        self.K = int(self.deg.max()) + 1 if G else 1
        self.facets = None            # FacetPlanes of the rows, made on first use


def move_gains(P, st, scale, faces=None):
    """The length decrease of every move and its rounding margin's base.

    ``removed[g]``: the lengths of ``v``'s edges; ``added[q]``: the lengths
    ``|u w|`` for the neighbours ``w != u`` of ``v`` that do not share a triangle of
    ``v``'s star with ``u`` (the edges the move creates, when the link condition
    holds).  Computed as the sum over all neighbours ``w`` minus the sum over the
    link neighbours of ``u``.

    Parameters
    ----------
    P : (N, d) float64 ndarray
    st : Stars
    scale : float
        The unit of the length computations.
    faces : (N,) int64 ndarray, optional
        For d = 3: bit ``2 i`` (``2 i + 1``) set where a vertex lies on the box's lower
        (upper) face along axis ``i``.  A triangle of ``v``'s star lies in two of its
        tetrahedra unless it is on the box boundary (its three vertices on one face),
        so each star row's link pair is weighed by ``1/2`` or ``1`` instead of the
        pairs being deduplicated by a sort.  None: deduplicate.

    Returns
    -------
    gain : (Q,) float64 ndarray
        ``removed - added`` per move.
    size : (Q,) float64 ndarray
        ``removed + `` the all-neighbour sum: the magnitude the gain's rounding is
        relative to.
    """
    Q = len(st.pg)
    removed = np.bincount(st.pg, distances(P, st.V[st.pg], st.pu, scale), minlength=st.G)
    d, K = st.d, st.K
    # link neighbours: pairs of other vertices of a star row share a triangle with v
    ia, ib = np.triu_indices(d, 1)
    link = np.zeros(Q)
    if len(ia) and len(st.rows) and (d == 2 or (d == 3 and faces is not None)):
        base = st.nb_start[st.g]
        fv = faces[st.V[st.g]] if d == 3 else None
        for i, j in zip(ia, ib):
            a, b = st.others[:, i], st.others[:, j]
            dist = distances(P, a, b, scale)
            if d == 3:        # an interior triangle (v, a, b) is in two rows
                dist *= np.where((fv & faces[a] & faces[b]) != 0, 1.0, 0.5)
            link += np.bincount(base + st.loc[:, i], dist, minlength=Q)
            link += np.bincount(base + st.loc[:, j], dist, minlength=Q)
    elif len(ia) and len(st.rows):
        base = st.nb_start[st.g][:, None]
        la, lb = st.loc[:, ia], st.loc[:, ib]
        keys = unique(np.concatenate([((base + la) * K + lb).ravel(), ((base + lb) * K + la).ravel()]))
        lq, lw = keys // K, keys % K
        w = st.pu[st.nb_start[st.pg[lq]] + lw]
        link = np.bincount(lq, distances(P, st.pu[lq], w, scale), minlength=Q)
    # all neighbours w of v, for every move (v, u): each pair of neighbours once (the
    # distance counts for both moves), deg(v)^2 / 2 entries per group, in chunks
    total = np.zeros(Q)
    cnt = st.nb_start[st.pg] + st.deg[st.pg] - 1 - np.arange(Q)      # later neighbours
    cum = np.cumsum(cnt)
    a = 0
    while a < Q:
        b = max(a + 1, int(np.searchsorted(cum, cum[a] - cnt[a] + PAIR_CHUNK, side="right")))
        c = cnt[a:b]
        p = np.repeat(np.arange(a, b), c)
        q = ranges(np.arange(a, b) + 1, c)
        dist = distances(P, st.pu[p], st.pu[q], scale)
        total += np.bincount(q, dist, minlength=Q)
        total[a:b] += np.bincount(p - a, dist, minlength=b - a)
        a = b
    return removed[st.pg] - (total - link), removed[st.pg] + total


def _star_rows(st, moves):
    """The star rows that survive ``moves``: ``(which, r)``, ``r`` the row (index into
    the star arrays) and ``which`` the position in ``moves``; rows holding the target
    ``u`` vanish."""
    grp, u = st.pg[moves], st.pu[moves]
    cnt = st.ssize[grp]
    r = ranges(st.sstart[grp], cnt)
    which = np.repeat(np.arange(len(moves)), cnt)
    keep = ~row_any(st.SR[r] == u[which][:, None])
    return which[keep], r[keep]


def geometry_ok(P, st, moves, bound=None, Q=None):
    """``(len(moves),)`` bool: every new simplex of the move is positively oriented
    (exact: for d = 2, 3 by the facet filter of :mod:`ndtree._improve_facets`, else
    :func:`ndtree.predicates.simplex_orientation` on the new rows) and, with
    ``bound = (lo, hi)`` degrees, has all its angles
    (:func:`ndtree._improve_angles.simplex_angles`) in ``[lo, hi]``.  ``Q``: the
    filter's coordinates (:func:`ndtree._improve_facets.scaled_points`), default ``P``."""
    which, r = _star_rows(st, moves)
    u = st.pu[moves][which]
    if st.d in (2, 3):
        if st.facets is None:
            st.facets = FacetPlanes(P, P if Q is None else Q, st.SR, st.col, st.others)
        bad = np.empty(len(r), dtype=bool)
        for c0 in range(0, len(r), CHUNK):
            bad[c0:c0 + CHUNK] = st.facets.signs(r[c0:c0 + CHUNK], u[c0:c0 + CHUNK]) <= 0
    else:
        bad = np.zeros(len(r), dtype=bool)
        for c0 in range(0, len(r), CHUNK):
            R = st.SR[r[c0:c0 + CHUNK]]
            R[np.arange(len(R)), st.col[r[c0:c0 + CHUNK]]] = u[c0:c0 + CHUNK]
            bad[c0:c0 + CHUNK] = simplex_orientation(np.take(P, R, axis=0)) <= 0
    ok = np.bincount(which[bad], minlength=len(moves)) == 0
    if bound is not None:
        live = ok[which]
        which, r, u = which[live], r[live], u[live]
        for c0 in range(0, len(r), CHUNK):
            R = st.SR[r[c0:c0 + CHUNK]]
            R[np.arange(len(R)), st.col[r[c0:c0 + CHUNK]]] = u[c0:c0 + CHUNK]
            A = simplex_angles(np.take(P, R, axis=0))
            out = ~np.all((A >= bound[0]) & (A <= bound[1]), axis=1)
            ok[which[c0:c0 + CHUNK][out]] = False
    return ok


def apply_moves(S, st, groups, targets):
    """Collapse ``V[groups]`` into ``targets`` in ``S`` (modified in place): ``(simplices,
    changed)``, the simplices a view of ``S``'s first rows and ``changed`` the vertices
    of the collapsed stars.  The rows on the collapsed edges are removed by moving the
    last surviving rows into their places (no pass over the other rows)."""
    tgt = np.full(st.G, -1, dtype=np.intp)
    tgt[groups] = targets
    mine = tgt[st.g] >= 0
    r, c, R = st.rows[mine], st.col[mine], st.SR[mine]
    u = tgt[st.g[mine]]
    kill = row_any(R == u[:, None])
    S[r[~kill], c[~kill]] = u[~kill]
    changed = np.zeros(st.N, dtype=bool)
    changed[R.ravel()] = True
    dead = np.sort(r[kill])
    n_keep = len(S) - len(dead)
    tail_dead = np.zeros(len(S) - n_keep, dtype=bool)
    tail_dead[dead[dead >= n_keep] - n_keep] = True
    S[dead[dead < n_keep]] = S[n_keep + np.flatnonzero(~tail_dead)]
    return S[:n_keep], changed
