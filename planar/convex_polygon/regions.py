"""Minimum weight triangulation of the convex regions the convex-polygon builders cut
a polygon into: a table of all triangulations for small regions, an interval
dynamic program for larger ones (and for the boundary-Steiner MWT), every
triangle's orientation decided exactly, and the repair that merges regions where
rounding leaves no positively oriented triangulation.
"""
from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ndtree.predicates import simplex_orientation


#: Regions with at most this many vertices are triangulated from the table of all their
#: triangulations (Catalan(6) = 132 for octagons), with each triangle's orientation decided
#: exactly; larger ones (only straight runs of collinear input vertices make them) by the
#: dynamic program.
TEMPLATE_MAX = 8


@lru_cache(maxsize=None)
def _templates(m: int):
    """All triangulations of the convex m-gon 0..m-1: ``(tris (c, m-2) rows into triples,
    diags (c, m-3) rows into pairs, triples (t, 3), pairs (p, 2))``; triples are CCW."""
    triples = list(combinations(range(m), 3))
    tix = {t: i for i, t in enumerate(triples)}
    pairs = list(combinations(range(m), 2))
    pix = {p: i for i, p in enumerate(pairs)}

    @lru_cache(maxsize=None)
    def tri(i, j):                                   # triangulations of the pocket i..j
        if j - i < 2:
            return ((),)
        out = []
        for k in range(i + 1, j):
            for a in tri(i, k):
                for b in tri(k, j):
                    out.append(a + b + ((i, k, j),))
        return tuple(out)

    all_t = tri(0, m - 1)
    T = np.array([[tix[t] for t in ts] for ts in all_t], dtype=np.intp).reshape(len(all_t), m - 2)
    diags = []
    for ts in all_t:
        es = {(a, b) for (i, k, j) in ts for (a, b) in ((i, k), (k, j), (i, j))
              if b - a > 1 and not (a == 0 and b == m - 1)}
        diags.append(sorted(pix[e] for e in es))
    Dg = np.array(diags, dtype=np.intp).reshape(len(all_t), m - 3)
    return T, Dg, np.array(triples, dtype=np.intp), np.array(pairs, dtype=np.intp)


def _share_side(s1, s2, cols):
    """Rows of point groups (columns ``cols`` of the side-label arrays) whose points all
    lie on one side of the strictly convex polygon (a combinatorially straight group)."""
    out = np.zeros(s1.shape[:-1] + (len(cols[0]),), dtype=bool)
    a = cols[0]
    for cand in (s1[..., a], s2[..., a]):
        ok = np.ones_like(out)
        for c in cols[1:]:
            ok &= (cand == s1[..., c]) | (cand == s2[..., c])
        out |= ok
    return out


def min_weight_dp(P, corner, required, allowed=None):
    """Minimum weight triangulation of a weakly convex polygon by interval DP.

    Points that are neither corners nor required may be skipped -- at no cost, since
    the boundary they lie on is straight.  Triangles with three points on one side are
    never formed: a chord ``i -> j`` with a corner strictly between is the only kind
    that gets an apex, and then no apex is collinear with ``i`` and ``j``.  O(m^3)
    time, ~12 m^2 bytes.

    Parameters
    ----------
    P : (m, 2) ndarray
        The points, counter-clockwise, starting at a corner.
    corner : (m,) bool array_like
        Strict corners (combinatorial).
    required : (m,) bool array_like
        Points that must be vertices (corners always are).
    allowed : (m + 1, m + 1, m + 1) bool ndarray, optional
        Triangles ``(i, k, j)``, i < k < j, that may be used (index m is point 0
        again) -- for regions whose Steiner points rounding has pushed off convex
        position (the exact orientation decides).

    Returns
    -------
    weight : float
        The total length of all edges, boundary included (``inf`` when ``allowed``
        leaves no triangulation).
    triangles : (m - 2 or fewer, 3) intp ndarray
        Local indices, counter-clockwise (none when ``weight`` is infinite).

    References
    ----------
    The interval dynamic program of P. D. Gilbert (1979) and G. T. Klincsek (1980),
    as in :func:`planar.baselines.mwt_polygon`.
    """
    m = len(P)
    N = m + 1                                        # the first point again closes the cycle
    Q = np.vstack([P, P[:1]])
    cor = np.append(np.asarray(corner, bool), True)
    req = np.append(np.asarray(required, bool), True) & ~cor
    cc = np.cumsum(cor)                              # corners among 0..x
    rc = np.cumsum(req)                              # required non-corners among 0..x
    org = Q.min(axis=0)
    scale = float(np.ptp(Q, axis=0).max()) or 1.0
    Z = (Q - org) / scale

    def dist(i, j):
        return np.hypot(Z[j, 0] - Z[i, 0], Z[j, 1] - Z[i, 1]) * scale

    # E[i, j] (i < j): weight of the pocket i..j plus its chord; mirrored into E[j, i] so
    # that both factors of the apex minimisation are contiguous sliding windows of E.
    E = np.full((N, N), np.inf)
    K = np.zeros((N, N), dtype=np.int32)
    C0 = np.full(N, np.inf)                          # pocket 0..j without its chord
    i = np.arange(N - 1)
    E[i, i + 1] = E[i + 1, i] = dist(i, i + 1)
    C0[1] = 0.0
    fE = E.reshape(-1)
    for g in range(2, N):
        i = np.arange(N - g)
        j = i + g
        W = sliding_window_view(fE, g - 1)
        S = W[1::N + 1][:N - g] + W[g * N + 1::N + 1][:N - g]     # E[i, k] + E[j, k], i < k < j
        if allowed is not None:
            S = np.where(allowed[i[:, None], i[:, None] + np.arange(1, g), j[:, None]], S, np.inf)
        kmin = np.argmin(S, axis=1)
        C = S[i, kmin]
        straight = cc[j - 1] - cc[i] == 0            # no corner strictly between: one side
        blocked = rc[j - 1] - rc[i] > 0              # ... with a required point on it
        C = np.where(straight, np.where(blocked, np.inf, 0.0), C)
        E[i, j] = E[j, i] = C + dist(i, j)
        K[i, j] = i + 1 + kmin
        C0[g] = C[0]
    last = N - 1
    js = np.arange(1, last)
    ok = (cc[last - 1] - cc[js] == 0) & (rc[last - 1] - rc[js] == 0)   # j .. v0 straight, free
    js = js[ok]
    tot = C0[js] + dist(js, last)
    jb = int(js[int(np.argmin(tot))])
    weight = float(tot.min())
    if not np.isfinite(weight):
        return weight, np.zeros((0, 3), dtype=np.intp)
    tris, stack = [], [(0, jb)]
    while stack:
        a, b = stack.pop()
        if cc[b - 1] - cc[a] == 0:                   # straight: no triangle, skipped points
            continue
        k = int(K[a, b])
        tris.append((a, k, b % m))
        stack += [(a, k), (k, b)]
    return weight, np.array(tris, dtype=np.intp).reshape(-1, 3)


def _region_corners(s1, s2):
    """Combinatorial corners of a region polygon (labels of its points, cyclic)."""
    m = len(s1)
    idx = np.arange(m)
    trip = np.stack([np.roll(idx, 1), idx, np.roll(idx, -1)])
    return ~_share_side(s1[None], s2[None], [trip[0], trip[1], trip[2]])[0]


#: Regions up to this size that no template fits get the DP with every triangle's
#: orientation decided exactly (O(m^3) predicates); larger ones the combinatorial DP.
EXACT_DP_MAX = 64


def _triangulate_regions(regions, XY, s1, s2):
    """Triangulate convex regions given as CCW lists of point ids: minimum weight among
    triangulations whose triangles are combinatorially non-degenerate and positively
    oriented (decided exactly).  Small regions use the template table in one vectorised
    pass per size; larger ones, and any region no template fits, the interval DP.

    Returns ``(triangles (t, 3) ids, failed)``: the regions (lists) for which rounding of
    their Steiner points leaves no positively oriented triangulation.
    """
    out, failed, rest = [], [], []
    by_size: dict[int, list] = {}
    for reg in regions:
        by_size.setdefault(len(reg), []).append(reg)
    for m, regs in sorted(by_size.items()):
        if m > TEMPLATE_MAX:
            rest += regs
            continue
        R = np.array(regs, dtype=np.intp)
        T, Dg, triples, pairs = _templates(m)
        orient = simplex_orientation(XY[R[:, triples]].reshape(-1, 3, 2)).reshape(len(R), len(triples))
        flat = _share_side(s1[R], s2[R], [triples[:, 0], triples[:, 1], triples[:, 2]])
        tri_ok = (orient > 0) & ~flat
        valid = tri_ok[:, T].all(axis=2)                             # (g, c)
        if m > 3:
            d = XY[R[:, pairs[:, 1]]] - XY[R[:, pairs[:, 0]]]
            wt = np.hypot(d[..., 0], d[..., 1])[:, Dg].sum(axis=2)
        else:
            wt = np.zeros((len(R), 1))
        wt = np.where(valid, wt, np.inf)
        best = np.argmin(wt, axis=1)
        good = np.isfinite(wt[np.arange(len(R)), best])
        chosen = triples[T[best[good]]]                              # (g', m-2, 3) local
        rows = R[good]
        out.append(np.take_along_axis(rows, chosen.reshape(len(rows), -1), axis=1).reshape(-1, 3))
        rest += [regs[i] for i in np.flatnonzero(~good)]
    for reg in rest:
        r = np.asarray(reg, dtype=np.intp)
        cor = _region_corners(s1[r], s2[r])
        st = int(np.argmax(cor))
        r, cor = np.roll(r, -st), np.roll(cor, -st)
        m = len(r)
        allowed = None
        if m <= EXACT_DP_MAX:
            ext = np.append(r, r[0])
            tr = np.array(list(combinations(range(m + 1), 3)), dtype=np.intp)
            tr = tr[tr[:, 2] - tr[:, 0] < m]                         # (0, k, m) is degenerate
            ok = simplex_orientation(XY[ext[tr]]) > 0
            ok &= ~_share_side(s1[ext], s2[ext], [tr[:, 0], tr[:, 1], tr[:, 2]])
            allowed = np.zeros((m + 1,) * 3, dtype=bool)
            allowed[tr[:, 0], tr[:, 1], tr[:, 2]] = ok
        w, tl = min_weight_dp(XY[r], cor, np.ones(m, bool), allowed)
        tri = r[tl]
        if not np.isfinite(w) or np.any(simplex_orientation(XY[tri]) <= 0):
            failed.append(list(reg))
        else:
            out.append(tri)
    tris = np.concatenate(out) if out else np.zeros((0, 3), dtype=np.intp)
    return tris, failed


def triangulate_with_repair(regions, XY, s1, s2, n, key):
    """Triangulate the regions; where rounding leaves a region no positively oriented
    triangulation (Steiner points interpolated on a boundary so flat that an ulp off the
    edge reverses a thin triangle), drop that region's Steiner points and merge every
    region around them into one -- the union of the regions at a boundary point is a
    convex region of the remaining points -- and triangulate again.  Terminates: with
    only input vertices left a region is exactly in (weak) convex position.

    Parameters
    ----------
    regions : list of list of int
        Convex regions as counter-clockwise lists of point ids.
    XY : (N, 2) ndarray
        Coordinates of the point ids: input vertices ``0..n-1``, Steiner points after.
    s1, s2 : (N,) int ndarray
        The sides of the strictly convex polygon each point lies on (a vertex on two,
        a Steiner point twice on one), which decide combinatorial straightness.
    n : int
        Number of input vertices (ids ``>= n`` are Steiner points).
    key : callable
        Boundary order of a point id (sorts a merged region counter-clockwise).

    Returns
    -------
    triangles : (t, 3) intp ndarray
        Point ids.
    dropped : set of int
        The Steiner ids left out.

    Raises
    ------
    RuntimeError
        A region of input vertices only has no positively oriented triangulation (an
        internal error: such a region is in weakly convex position exactly).
    """
    done = []
    dropped: set[int] = set()
    while regions:
        tris, failed = _triangulate_regions(regions, XY, s1, s2)
        done.append(tris)
        if not failed:
            break
        drop = {v for reg in failed for v in reg if v >= n}
        if not drop:
            raise RuntimeError(f"could not triangulate regions {failed[:3]} of input vertices only")
        # every region (done or not) touching a dropped point joins the merge
        touched = [reg for reg in failed]
        keep_done = []
        for t in done:
            hit = np.isin(t, list(drop)).any(axis=1)
            keep_done.append(t[~hit])
            touched += [list(row) for row in t[hit]]
        done = keep_done
        dropped |= drop
        # merge connected groups of touched regions through dropped points
        parent = list(range(len(touched)))

        def find(a):
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a
        owner: dict[int, int] = {}
        for ri, reg in enumerate(touched):
            for v in reg:
                if v in drop:
                    if v in owner:
                        parent[find(ri)] = find(owner[v])
                    else:
                        owner[v] = ri
        groups: dict[int, set] = {}
        for ri, reg in enumerate(touched):
            groups.setdefault(find(ri), set()).update(reg)
        regions = [sorted(g - dropped, key=key) for g in groups.values()]
        regions = [r for r in regions if len(r) >= 3]
    tris = np.concatenate(done) if done else np.zeros((0, 3), dtype=np.intp)
    return tris, dropped
