"""Convex polygons (Section 4.3): Theorem 9's triangulation with Steiner points only on
the boundary, the exact minimum weight triangulation over boundary Steiner candidates,
and the experiment behind the paper's conjecture.

``triangulate_convex_polygon``
    Theorem 9's construction, step by step as its proof gives it: rotate so that the
    diameter is horizontal, cut the polygon by the vertical lines of Section 3's aligned
    root row (Fig. 4, Fig. 10), connect the crossings by diagonals, then split
    quadtree-style, adding a Steiner point wherever a split line crosses the boundary,
    until each boundary pocket holds at most one corner.
``mwt_boundary_steiner``
    The minimum weight triangulation whose Steiner points are drawn from ``k`` evenly
    spaced candidates inside every edge: an O(N^3) interval dynamic program over the
    augmented cyclic sequence, N = n (k + 1).  ``k = 0`` is the plain polygon MWT.
``conjecture_experiment``
    The comparison the conjecture of Section 4.3 asks for, on generated polygons.

Input polygons (both builders)
------------------------------
``vertices (n, 2)``, n >= 3, in counter-clockwise or clockwise order, forming a
*weakly* convex polygon: every turn goes the same way or is exactly straight.  Straight
("collinear") vertices are kept -- every input vertex is a vertex of the output -- and
behave like boundary Steiner points; the polygon's *corners* are the vertices with a
strict turn.  Rejected with ``ValueError`` naming the offending vertices: turns in both
directions (a reflex vertex), a 180-degree reversal, a boundary that winds around more
than once (a self-intersecting star), all vertices collinear, duplicate vertices.
Turns are decided exactly (:func:`ndtree.predicates.simplex_orientation`).

The result's ``domain`` is :class:`~planar.domain.ConvexPolygon` of the corners; the
output points are the input vertices first (bitwise unchanged, in the input order),
then the Steiner points, all on the boundary (interpolated on their input edge in the
input frame, so within a few ulps of it).
"""
from __future__ import annotations

import bisect
import math
import time
from fractions import Fraction
from functools import lru_cache
from itertools import combinations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ndtree._input import as_points, format_rows
from ndtree._keys import unique
from ndtree.predicates import simplex_orientation

from .domain import ConvexPolygon
from .result import PlanarTriangulation

__all__ = ["triangulate_convex_polygon", "mwt_boundary_steiner", "conjecture_experiment",
           "convex_polygon_sample", "POLYGON_FAMILIES"]

#: Two crossings of one split with the same edge whose parameters differ by at most this
#: are one point: they arise when a cell corner lies on the boundary (the vertical and the
#: horizontal split line then meet the edge at the same place, up to rounding).  Genuinely
#: distinct crossings this close would need cells 1e-14 of the edge long, below what the
#: rotated float frame resolves anyway.
CUT_MERGE_T = 1e-14

#: Pockets are split at most this deep; beyond it (float cells stop halving) the pocket is
#: triangulated as one region by the exact dynamic program instead.
MAX_SPLIT_DEPTH = 1100

#: Regions with at most this many vertices are triangulated from the table of all their
#: triangulations (Catalan(6) = 132 for octagons), with each triangle's orientation decided
#: exactly; larger ones (only straight runs of collinear input vertices make them) by the
#: dynamic program.
TEMPLATE_MAX = 8


# ----------------------------------------------------------------------------- input

class _Polygon:
    """A validated weakly convex polygon in internal counter-clockwise order.

    ``V`` the input rows (bitwise), ``ids[i]`` the input row of internal vertex ``i``,
    ``P = V[ids]``; internal vertex 0 is a corner.  ``corner (n,)`` strict turns;
    sides of the strictly convex polygon are numbered by their first corner, ``side_out[i]``
    the side of edge ``i -> i + 1``, ``side_in[i]`` the side of edge ``i - 1 -> i``.
    """

    def __init__(self, vertices):
        V = as_points(vertices, min_points=3, name="vertices", dim=2)
        n = len(V)
        prev, nxt = np.roll(V, 1, axis=0), np.roll(V, -1, axis=0)
        turn = simplex_orientation(np.stack([prev, V, nxt], axis=1))       # at each vertex
        pos, neg = turn > 0, turn < 0
        if not (pos.any() or neg.any()):
            raise ValueError("vertices are all collinear: the polygon has no area")
        if pos.any() and neg.any():
            minority = np.flatnonzero(neg if neg.sum() <= pos.sum() else pos)
            raise ValueError(f"vertices do not form a convex polygon: the boundary turns the other way "
                             f"(reflex) at vertices {format_rows(minority)}")
        spikes = [int(i) for i in np.flatnonzero(turn == 0) if _exact_dot(prev[i], V[i], nxt[i]) < 0]
        if spikes:
            raise ValueError(f"vertices do not form a convex polygon: the boundary reverses direction "
                             f"(a 180-degree turn) at vertices {format_rows(spikes)}")
        # Exterior angles sum to 2 pi w for a closed, locally convex boundary; w = 1 iff simple.
        c = V.mean(axis=0)
        X = (V - c) / (float(np.abs(V - c).max()) or 1.0)
        a, b = X - np.roll(X, 1, axis=0), np.roll(X, -1, axis=0) - X
        ext = np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b)))
        w = int(round(float(ext.sum()) / (2 * math.pi)))
        if w != 1:
            full = int(np.argmax(np.cumsum(ext) > 2 * math.pi * (1 + 1e-9)))
            raise ValueError(f"vertices do not form a simple polygon: the boundary winds {w} times around "
                             f"(self-intersecting); it has turned through 360 degrees by vertex {full}, "
                             f"so edges among vertices 0..{full} cross later ones")
        order = np.arange(n) if pos.any() else (-np.arange(n)) % n
        corner_in = (turn != 0)[order]
        start = int(np.argmax(corner_in))                   # internal vertex 0 is a corner
        self.ids = np.roll(order, -start).astype(np.intp)
        self.V, self.n = V, n
        self.P = V[self.ids]
        self.corner = np.roll(corner_in, -start)
        cc = np.cumsum(self.corner)                          # corners in 0..i
        self.r = int(cc[-1])
        self.side_out = (cc - 1).astype(np.intp)
        self.side_in = np.where(self.corner, (cc - 2) % self.r, cc - 1).astype(np.intp)
        self.domain = ConvexPolygon(self.P[self.corner])


def _exact_dot(p, q, r) -> Fraction:
    """(q - p) . (r - q), exactly."""
    fx = [Fraction(float(v)) for v in (p[0], q[0], r[0])]
    fy = [Fraction(float(v)) for v in (p[1], q[1], r[1])]
    return (fx[1] - fx[0]) * (fx[2] - fx[1]) + (fy[1] - fy[0]) * (fy[2] - fy[1])


def _lerp(A, B, t):
    """``A + t (B - A)``, evaluated from the nearer endpoint (from ``B`` with ``1 - t``, exact
    for t >= 1/2, when t > 1/2), so t = 0 and t = 1 give ``A`` and ``B`` bitwise and points
    near an endpoint never overshoot it; monotone in ``t`` on each half."""
    A, B = np.asarray(A, dtype=np.float64), np.asarray(B, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[..., None]
    return np.where(t <= 0.5, A + t * (B - A), B + (1.0 - t) * (A - B))


def _diameter_pair(P: np.ndarray) -> tuple[int, int]:
    """A farthest pair of the strictly convex polygon ``P`` (CCW): exhaustive in blocks for
    small h, rotating calipers (Shamos) otherwise.  Float distances: near-equal diameters
    may be confused, which Section 3's construction tolerates (it only needs a long chord)."""
    h = len(P)
    c = P.mean(axis=0)
    X = (P - c) / (float(np.abs(P - c).max()) or 1.0)
    if h <= 2048:
        D = X[:, None, :] - X[None, :, :]
        d2 = np.einsum("ijk,ijk->ij", D, D)
        i, j = divmod(int(np.argmax(d2)), h)
        return i, j
    x, y = X[:, 0].tolist(), X[:, 1].tolist()

    def area2(i, j, k):
        return (x[j] - x[i]) * (y[k] - y[i]) - (y[j] - y[i]) * (x[k] - x[i])

    best, pair, j = -1.0, (0, 1), 1
    for i in range(h):
        i1 = (i + 1) % h
        for _ in range(h):
            if area2(i, i1, (j + 1) % h) > area2(i, i1, j):
                j = (j + 1) % h
            else:
                break
        for a in (i, i1):
            d = (x[a] - x[j]) ** 2 + (y[a] - y[j]) ** 2
            if d > best:
                best, pair = d, (a, j)
    return pair


# ----------------------------------------------------------------------------- region triangulation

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


def _min_weight_dp(P, corner, required, allowed=None):
    """Minimum weight triangulation of a weakly convex polygon by interval DP.

    ``P (m, 2)`` counter-clockwise, starting at a corner; ``corner (m,)`` strict corners
    (combinatorial); ``required (m,)`` points that must be vertices (corners always are).
    Points that are neither may be skipped -- at no cost, since the boundary they lie on
    is straight.  Triangles with three points on one side are never formed: a chord
    ``i -> j`` with a corner strictly between is the only kind that gets an apex, and
    then no apex is collinear with ``i`` and ``j``.

    ``allowed``, optional ``(m + 1, m + 1, m + 1)`` bool (index m is point 0 again):
    triangles ``(i, k, j)``, i < k < j, that may be used -- for regions whose Steiner
    points rounding has pushed off convex position (the exact orientation decides).

    Returns ``(weight, triangles (m-2 or fewer, 3) local CCW indices)``; ``weight`` is the
    total length of all edges, boundary included (``inf`` and no triangles when
    ``allowed`` leaves no triangulation).  O(m^3) time, ~12 m^2 bytes.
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
        w, tl = _min_weight_dp(XY[r], cor, np.ones(m, bool), allowed)
        tri = r[tl]
        if not np.isfinite(w) or np.any(simplex_orientation(XY[tri]) <= 0):
            failed.append(list(reg))
        else:
            out.append(tri)
    tris = np.concatenate(out) if out else np.zeros((0, 3), dtype=np.intp)
    return tris, failed


def _triangulate_with_repair(regions, XY, s1, s2, n, key):
    """Triangulate the regions; where rounding leaves a region no positively oriented
    triangulation (Steiner points interpolated on a boundary so flat that an ulp off the
    edge reverses a thin triangle), drop that region's Steiner points and merge every
    region around them into one -- the union of the regions at a boundary point is a
    convex region of the remaining points -- and triangulate again.  Terminates: with
    only input vertices left a region is exactly in (weak) convex position.

    Returns ``(triangles, dropped Steiner ids)``.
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


# ----------------------------------------------------------------------------- Theorem 9

class _Theorem9:
    """State of Theorem 9's construction.  Point ids: internal vertices 0..n-1, Steiner
    points n.. in creation order.  Every boundary point has a key ``(edge, t)`` (a vertex
    ``(i, 0)``), rotated-frame coordinates ``xr`` and input-frame coordinates ``xy``."""

    def __init__(self, poly: _Polygon):
        self.poly = poly
        self.n = poly.n
        a, b = _diameter_pair(poly.P[poly.corner])
        cid = np.flatnonzero(poly.corner)
        self.diam = (int(cid[a]), int(cid[b]))
        u = poly.P[self.diam[1]] - poly.P[self.diam[0]]
        u = u / math.hypot(float(u[0]), float(u[1]))
        d = poly.P - poly.P[self.diam[0]]
        self.Xr = np.column_stack([d @ u, d[:, 1] * u[0] - d[:, 0] * u[1]])   # rotation, det +1
        self.st_edge: list[int] = []
        self.st_t: list[float] = []
        self.st_xr: list[tuple] = []
        self.st_xy: list[np.ndarray] = []
        self.st_index: dict[bytes, int] = {}
        self.regions: list[list[int]] = []
        self.max_depth = 0
        self.pockets = 0

    # -- points
    def key(self, pid):
        return (pid, 0.0) if pid < self.n else (self.st_edge[pid - self.n], self.st_t[pid - self.n])

    def xr(self, pid):
        return self.Xr[pid] if pid < self.n else self.st_xr[pid - self.n]

    def point(self, e, t, axis, value):
        """The boundary point at parameter t of edge e, on the split line ``axis = value``."""
        n = self.n
        A, B = e, (e + 1) % n
        if t <= 0.0:
            return A
        if t >= 1.0:
            return B
        P = self.poly.P
        xy = _lerp(P[A], P[B], t) + 0.0                  # + 0.0: no -0.0 twin of 0.0
        if np.array_equal(xy, P[A]):
            return A
        if np.array_equal(xy, P[B]):
            return B
        kb = xy.tobytes()
        if kb in self.st_index:
            return self.st_index[kb]
        xr = _lerp(self.Xr[A], self.Xr[B], t)
        xr[axis] = value
        pid = n + len(self.st_edge)
        self.st_index[kb] = pid
        self.st_edge.append(e)
        self.st_t.append(float(t))
        self.st_xr.append(xr)
        self.st_xy.append(xy)
        return pid

    def interior(self, p, q):
        """Input vertices strictly inside the boundary chain from p forward to q."""
        n = self.n
        eP, tP = self.key(p)
        eQ, tQ = self.key(q)
        dQ = n if (eQ == eP and tQ < tP) else (eQ - eP) % n
        last = dQ - 1 + (tQ > 0)
        return (eP + np.arange(1, last + 1)) % n if last > 0 else np.zeros(0, dtype=np.intp)

    def corners_in(self, ids):
        return int(self.poly.corner[ids].sum()) if len(ids) else 0

    # -- the recursion of Theorem 9's proof
    def subchain(self, a, b, cell_of, stack, depth):
        """The chain a -> b between consecutive cut points: its fill for the parent region
        if it is straight, else a pocket (one corner: a triangle; more: split further)."""
        ids = self.interior(a, b)
        k = self.corners_in(ids)
        if k == 0:
            return ids.tolist()
        if k == 1:
            self.regions.append([a, *ids.tolist(), b])
        else:
            v = int(ids[np.argmax(self.poly.corner[ids])])
            stack.append((a, b, cell_of(v), depth))
        return []

    def cut_chain(self, p, q, ids, lines):
        """Cut points, in chain order, where the split lines ``[(axis, value)]`` meet the
        chain p, ids..., q (the chain's own endpoints excluded)."""
        n = self.n
        chain = [p, *ids.tolist(), q]
        r = len(ids)
        XR = np.vstack([self.xr(p), self.Xr[ids].reshape(-1, 2), self.xr(q)])
        edges = np.array([self.key(p)[0], *ids.tolist()], dtype=np.intp)
        t_lo = np.concatenate([[self.key(p)[1]], np.zeros(r)])
        t_hi = np.concatenate([np.ones(r), [self.key(q)[1] if q >= n else 1.0]])
        cuts = []                                                 # (position, t, pid)
        for axis, value in lines:
            s = np.sign(XR[:, axis] - value)
            for pos in np.flatnonzero(s[1:-1] == 0) + 1:
                cuts.append((int(pos), 0.0, chain[pos]))
            seg = np.flatnonzero(s[:-1] * s[1:] < 0)
            if not seg.size:
                continue
            A, B = edges[seg], (edges[seg] + 1) % n
            xa, xb = self.Xr[A, axis], self.Xr[B, axis]
            ts = (value - xa) / (xb - xa)
            for pos, t, e in zip(seg.tolist(), ts.tolist(), edges[seg].tolist()):
                if t <= t_lo[pos]:
                    if pos >= 1:
                        cuts.append((pos, 0.0, chain[pos]))
                elif t >= t_hi[pos]:
                    if pos + 1 <= r:
                        cuts.append((pos + 1, 0.0, chain[pos + 1]))
                else:
                    cuts.append((pos, t, None, e, axis, value))
        cuts.sort(key=lambda c: (c[0], c[1]))
        out: list[int] = []
        last = None
        for c in cuts:
            if last is not None and c[0] == last[0] and abs(c[1] - last[1]) <= CUT_MERGE_T:
                continue
            last = c
            pid = c[2] if c[2] is not None else self.point(c[3], c[1], c[4], c[5])
            if pid in (p, q) or (out and out[-1] == pid):
                continue
            out.append(pid)
        return out

    def pocket(self, p, q, cell, depth, stack):
        """Theorem 9's proof, one split: the pocket bounded by the chain p -> q and the
        diagonal q - p lies in the square ``cell = (x0, y0, size)``."""
        self.pockets += 1
        self.max_depth = max(self.max_depth, depth)
        ids = self.interior(p, q)
        x0, y0, size = cell
        half = size / 2
        xm, ym = x0 + half, y0 + half
        if depth >= MAX_SPLIT_DEPTH or not (x0 < xm < x0 + size and y0 < ym < y0 + size):
            self.regions.append([p, *ids.tolist(), q])               # unsplittable in floats
            return

        def cell_of(v):
            X = self.Xr[v]
            return (xm if X[0] > xm else x0, ym if X[1] > ym else y0, half)

        cuts = self.cut_chain(p, q, ids, [(0, xm), (1, ym)])
        if not cuts:                                 # the chain lies in one child: descend
            v = int(ids[np.argmax(self.poly.corner[ids])])
            stack.append((p, q, cell_of(v), depth + 1))
            return
        region = [p]
        for a, b in zip([p, *cuts], [*cuts, q]):
            region += self.subchain(a, b, cell_of, stack, depth + 1)
            region.append(b)
        self.regions.append(region)                  # between the old and new diagonals

    def root_cuts(self, axis, values):
        """Crossings of the whole boundary with the lines ``axis = values`` (sorted):
        ``(edge, t, value)`` rows, vertices on a line as ``(i, 0, value)``."""
        X = self.Xr[:, axis]
        values = np.asarray(values, dtype=np.float64)
        out = []
        if not len(values):
            return out
        at = np.minimum(np.searchsorted(values, X), len(values) - 1)
        for i in np.flatnonzero(values[at] == X):
            out.append((int(i), 0.0, float(values[at[i]])))
        xa, xb = X, np.roll(X, -1)
        lo, hi = np.minimum(xa, xb), np.maximum(xa, xb)
        j0 = np.searchsorted(values, lo, side="right")
        j1 = np.searchsorted(values, hi, side="left")
        for e in np.flatnonzero(j1 > j0):
            v = values[j0[e]:j1[e]]
            ts = (v - xa[e]) / (xb[e] - xa[e])
            out += [(int(e), float(t), float(c)) for t, c in zip(ts, v)]
        return out

    def build(self):
        n = self.n
        Xr = self.Xr
        x1, y1 = Xr.min(axis=0)
        x2, y2 = Xr.max(axis=0)
        L, H = float(x2 - x1), float(y2 - y1)
        k_cap = max(0, int(n).bit_length() - 1)                    # at most n squares
        k = 0
        while k < k_cap and L / 2.0 ** (k + 1) > H:                 # Section 3: L / 2^k > H
            k += 1
        M = 1 << k
        s = L / M
        self.root = dict(level=k, squares=M, side=s, x1=float(x1), y1=float(y1))
        stack: list = []
        lines = x1 + s * np.arange(1, M)
        if M == 1:                                   # one root square: its first split
            xm, ym = x1 + L / 2, y1 + L / 2
            cuts = [c + (0,) for c in self.root_cuts(0, [xm])] + [c + (1,) for c in self.root_cuts(1, [ym])]

            def cell_of(v):
                X = Xr[v]
                return (float(xm if X[0] > xm else x1), float(ym if X[1] > ym else y1), L / 2)
            depth = 1
        else:
            cuts = [c + (0,) for c in self.root_cuts(0, lines)]

            def cell_of(v):
                col = int(np.searchsorted(lines, Xr[v, 0]))
                return (float(x1 + s * col), float(y1), s)
            depth = 0
        pids = [self.point(e, t, ax, c) for (e, t, c, ax) in cuts]
        order = sorted(range(len(pids)), key=lambda i: self.key(pids[i]))
        seq = []
        for i in order:
            if not seq or seq[-1] != pids[i]:
                seq.append(pids[i])
        if len(seq) > 1 and seq[0] == seq[-1]:
            seq.pop()
        line_of = {pids[i]: cuts[i][2] for i in range(len(pids))}
        if len(seq) < 2:
            # The polygon is thinner than the float grid of its coordinates: the crossings
            # of a line with the upper and the lower chain round to one point.  No Steiner
            # point can help there; triangulate the input vertices alone (exactly convex).
            self.regions = [list(range(n))]
            self.st_edge, self.st_t, self.st_xr, self.st_xy = [], [], [], []
            return self
        structured = False
        if M > 1 and len(seq) == 2 * (M - 1):
            left = int(np.argmin(Xr[:, 0]))
            st = bisect.bisect_left([self.key(p) for p in seq], (left, 0.0))
            seq_l = seq[st:] + seq[:st]                  # from the leftmost vertex, CCW
            got = [line_of[p] for p in seq_l]
            structured = got == list(lines) + list(lines[::-1])
        if structured:
            # Fig. 10: chords D_l U_l on each line, diagonals D_l D_{l+1} and U_{l+1} U_l.
            D, U = seq_l[:M - 1], seq_l[M - 1:][::-1]
            # The end pockets hold the extreme vertices (corners strictly inside), so they
            # are never straight and leave no points to the quadrilaterals.
            self.subchain(U[0], D[0], cell_of, stack, depth)             # left end
            self.subchain(D[-1], U[-1], cell_of, stack, depth)           # right end
            for l in range(M - 2):
                region = [D[l], *self.subchain(D[l], D[l + 1], cell_of, stack, depth),
                          D[l + 1], U[l + 1], *self.subchain(U[l + 1], U[l], cell_of, stack, depth),
                          U[l]]
                self.regions.append(region)
        else:
            # One region between all first cut points (the single root square's split, or
            # the root row when rounding spoils the two-crossings-per-line pattern).
            region = []
            for a, b in zip(seq, seq[1:] + seq[:1]):
                region.append(a)
                region += self.subchain(a, b, cell_of, stack, depth)
            if len(region) >= 3:
                self.regions.append(region)
        while stack:
            p, q, cell, d = stack.pop()
            self.pocket(p, q, cell, d, stack)
        return self


def triangulate_convex_polygon(vertices) -> PlanarTriangulation:
    """Theorem 9: a triangulation of a convex polygon with Steiner points only on its
    boundary, of weight O(1) times the polygon's minimum weight Steiner triangulation.

    Construction (the proof of Theorem 9, on Section 3's aligned root row):

    1. rotate so that the diameter (the longest vertex pair) is horizontal; with the
       polygon's extent ``x1..x2`` by ``y1..y2`` take ``k`` the largest integer with
       ``(x2 - x1) / 2^k > y2 - y1``, capped so the row has at most ``n`` squares;
    2. the row's vertical lines cut the polygon: a Steiner point where each crosses the
       boundary, the chord between the two crossings, and in each square the diagonals
       joining its crossings on the upper chain and on the lower chain (Fig. 10); the
       quadrilateral between them gets one more diagonal;
    3. each remaining pocket -- a boundary chain closed by a diagonal, inside one square --
       is split quadtree-style: a Steiner point wherever the square's split lines cross
       the chain, diagonals joining consecutive cut points, and the region between the
       old and the new diagonals (at most six points: a convex chain meets a line at most
       twice) triangulated with O(1) diagonals -- its minimum weight triangulation;
    4. a pocket with one corner left is a triangle; with none it is a straight piece of
       boundary.  (Balance is not needed: nothing is triangulated inside the squares.)

    With a single root square (the polygon is fat: ``(x2 - x1) / 2 <= y2 - y1``) step 2
    is that square's first split.

    Robustness: the split geometry is decided in the rotated float frame, consistently
    (each point has one rotated position); the Steiner points themselves are interpolated
    on their input edge in the input frame, so they lie within an ulp of it.  Each region's
    triangulation is chosen among those whose triangles are positively oriented, decided
    exactly; where a boundary is so flat that no such choice exists (vertex clusters
    ~1e-7 apart), the offending Steiner points are dropped and the regions around them
    merged (``stats["dropped"]``).  Limits: a polygon thinner than the float grid of its
    coordinates gets no Steiner points at all; and when its width is below ~1e-7 of its
    coordinates' magnitude, the ulp-level offsets of Steiner points change the covered
    area by more than :func:`ndtree.check`'s 1e-9 volume tolerance.

    Parameters
    ----------
    vertices : (n, 2) array_like
        A weakly convex polygon, CCW or CW (see the module docstring); n >= 3.

    Returns
    -------
    PlanarTriangulation
        ``points[:n]`` the input (bitwise), Steiner points after, all on the boundary;
        ``domain`` the polygon; ``stats``: ``variant`` ('theorem9'), ``n``, ``steiner``,
        ``weight`` (total edge length), ``root_level``, ``root_squares``, ``max_depth``,
        ``pockets``, ``regions``, ``diameter`` (input rows), ``time``.

    Examples
    --------
    >>> import numpy as np, planar
    >>> sq = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    >>> tri = planar.triangulate_convex_polygon(sq)
    >>> planar.check(tri, sq)
    []
    >>> planar.triangulate_convex_polygon([[0, 0], [1, 1], [1, 0], [0, 1]])
    Traceback (most recent call last):
    ...
    ValueError: vertices do not form a convex polygon: the boundary turns the other way (reflex) at vertices 1, 2
    """
    t0 = time.perf_counter()
    poly = _Polygon(vertices)
    th = _Theorem9(poly).build()
    n = poly.n
    st_xy = np.array(th.st_xy, dtype=np.float64).reshape(-1, 2)
    XY = np.vstack([poly.P, st_xy])                              # internal ids
    ns = len(st_xy)
    se = np.array(th.st_edge, dtype=np.intp)
    s1 = np.concatenate([poly.side_in, poly.side_out[se]])
    s2 = np.concatenate([poly.side_out, poly.side_out[se]])
    regions = []
    for reg in th.regions:
        clean = [v for i, v in enumerate(reg) if v != reg[i - 1]]
        if len(clean) >= 3:
            regions.append(clean)
    tris, dropped = _triangulate_with_repair(regions, XY, s1, s2, n, th.key)
    keep = np.ones(ns, dtype=bool)
    keep[np.array(sorted(dropped), dtype=np.intp) - n] = False
    out_id = np.full(n + ns, -1, dtype=np.intp)
    out_id[:n] = poly.ids
    out_id[n + np.flatnonzero(keep)] = n + np.arange(int(keep.sum()))
    T = out_id[tris]
    st_xy = st_xy[keep]
    ns = len(st_xy)
    points = np.vstack([poly.V, st_xy])
    res = PlanarTriangulation(points, T, n, variant="theorem9", domain=poly.domain)
    res.stats.update(variant="theorem9", n=n, steiner=ns, weight=res.total_edge_length,
                     root_level=th.root["level"], root_squares=th.root["squares"],
                     max_depth=th.max_depth, pockets=th.pockets, regions=len(regions),
                     dropped=len(dropped),
                     diameter=(int(poly.ids[th.diam[0]]), int(poly.ids[th.diam[1]])),
                     time=time.perf_counter() - t0)
    return res


# ----------------------------------------------------------------------------- boundary MWT

def mwt_boundary_steiner(vertices, k: int = 0, *, max_points: int = 6000) -> PlanarTriangulation:
    """Minimum weight triangulation of a convex polygon whose Steiner points are drawn from
    ``k`` evenly spaced candidates inside each edge (at ``t = j / (k + 1)``, j = 1..k).

    Exact over that family: the interval dynamic program of :func:`_min_weight_dp` on the
    augmented cyclic sequence of N = n (k + 1) points, O(N^3) time (vectorised over the
    apex with numpy) and O(N^2) memory (~12 N^2 bytes).  Candidates are optional -- a
    straight run of boundary is crossed at no cost -- and zero-area triangles are never
    formed.  ``k = 0`` is the exact minimum weight triangulation of the polygon.  The
    candidates for ``k`` are bitwise among those for ``2 k + 1``, so the weight is
    (weakly) decreasing along k, 2k + 1, 4k + 3, ...

    Parameters
    ----------
    vertices : (n, 2) array_like
        A weakly convex polygon, CCW or CW (see the module docstring).
    k : int >= 0
        Candidates per edge.
    max_points : int
        Refuse (``ValueError``) when N = n (k + 1) exceeds this: memory grows as 12 N^2
        bytes (430 MB at 6000) and time as N^3 / 6.

    Returns
    -------
    PlanarTriangulation
        Only the candidates used appear as Steiner points; ``stats``: ``variant``
        ('mwt_boundary_steiner'), ``n``, ``k``, ``candidates``, ``steiner``, ``weight``
        (the optimum, total edge length including the boundary), ``time``.

    Examples
    --------
    >>> import numpy as np, planar
    >>> tri = planar.mwt_boundary_steiner([[0, 0], [4, 0], [4, 1], [0, 1]], k=0)
    >>> round(tri.stats["weight"], 6)      # perimeter 10 plus one diagonal sqrt(17)
    14.123106
    """
    t0 = time.perf_counter()
    k = int(k)
    if k < 0:
        raise ValueError(f"k must be >= 0, got {k}")
    poly = _Polygon(vertices)
    n = poly.n
    if n * (k + 1) > max_points:
        raise ValueError(f"n (k + 1) = {n * (k + 1)} points exceed max_points = {max_points} "
                         f"(the DP needs ~{12 * (n * (k + 1)) ** 2 / 1e9:.1f} GB); lower k or raise max_points")
    P = poly.P
    t = np.arange(1, k + 1) / (k + 1)
    A = np.repeat(np.arange(n), k)
    cand = _lerp(P[A], P[(A + 1) % n], np.tile(t, n)) if k else np.zeros((0, 2))
    keep = ~(np.all(cand == P[A], axis=1) | np.all(cand == P[(A + 1) % n], axis=1))
    if k:                                   # (candidates equal to a neighbour: tiny edges)
        same_prev = np.zeros(len(cand), bool)
        same_prev[1:] = np.all(cand[1:] == cand[:-1], axis=1) & (A[1:] == A[:-1])
        keep &= ~same_prev
    # augmented sequence: vertex i, then its edge's kept candidates
    seq_vert = np.concatenate([np.arange(n), np.full(len(cand), -1)])
    seq_key = np.concatenate([np.arange(n) * (k + 1), A * (k + 1) + np.tile(np.arange(1, k + 1), n)])
    seq_cand = np.concatenate([np.full(n, -1), np.arange(len(cand))])
    sel = np.concatenate([np.ones(n, bool), keep])
    order = np.argsort(seq_key[sel], kind="stable")
    sv, sc = seq_vert[sel][order], seq_cand[sel][order]
    XY = np.where((sv >= 0)[:, None], P[np.maximum(sv, 0)], cand[np.maximum(sc, 0)] if k else 0.0)
    corner = (sv >= 0) & poly.corner[np.maximum(sv, 0)]
    required = sv >= 0
    weight, tl = _min_weight_dp(XY, corner, required)
    used = unique(tl.ravel())
    used_c = used[sv[used] < 0]
    new_id = np.full(len(sv), -1, dtype=np.intp)
    new_id[sv >= 0] = poly.ids[sv[sv >= 0]]
    new_id[used_c] = n + np.arange(len(used_c))
    points = np.vstack([poly.V, XY[used_c]])
    T = new_id[tl]
    res = PlanarTriangulation(points, T, n, variant="mwt_boundary_steiner", domain=poly.domain)
    res.stats.update(variant="mwt_boundary_steiner", n=n, k=k, candidates=int(keep.sum()),
                     steiner=int(len(used_c)), weight=weight, time=time.perf_counter() - t0)
    return res


# ----------------------------------------------------------------------------- experiment

POLYGON_FAMILIES = ("circle", "ellipse", "regular", "theorem8")


def convex_polygon_sample(family: str, n: int, rng=None) -> np.ndarray:
    """A convex polygon (n, 2), counter-clockwise, of one of :data:`POLYGON_FAMILIES`:

    ``circle``    n random points on the unit circle;
    ``ellipse``   n random points on an ellipse of random aspect in [0.05, 0.5];
    ``regular``   the regular n-gon (deterministic);
    ``theorem8``  Theorem 8's chain: n evenly spaced points on the unit interval raised
                  slightly -- by h x (1 - x) with h = c / n, c random in [0.05, 0.2], so
                  every raise is far below the spacing 1 / (n - 1) -- to a convex chain,
                  closed by the unit interval: an edge with the raised points above it.
                  Boundary Steiner points under the raised points give weight ~3, the MWT
                  Theta(log n).
    """
    rng = np.random.default_rng(rng)
    if n < 3:
        raise ValueError(f"a polygon needs n >= 3 vertices, got {n}")
    if family in ("circle", "ellipse"):
        for _ in range(100):
            ang = np.sort(rng.uniform(0, 2 * np.pi, n))
            if np.all(np.diff(np.append(ang, ang[0] + 2 * np.pi)) > 1e-9):
                break
        b = 1.0 if family == "circle" else float(rng.uniform(0.05, 0.5))
        return np.column_stack([np.cos(ang), b * np.sin(ang)])
    if family == "regular":
        ang = 2 * np.pi * np.arange(n) / n
        return np.column_stack([np.cos(ang), np.sin(ang)])
    if family == "theorem8":
        h = float(rng.uniform(0.05, 0.2)) / n
        x = np.arange(n) / (n - 1)
        chain = np.column_stack([x, h * x * (1 - x)])
        return chain[np.concatenate([[0], np.arange(n - 1, 0, -1)])]
    raise ValueError(f"unknown family={family!r}; expected one of {list(POLYGON_FAMILIES)}")


def conjecture_experiment(n_polygons: int = 3, sizes=(8, 16, 32), k: int = 3, seed: int = 0,
                          families=POLYGON_FAMILIES) -> list[dict]:
    """Section 4.3's conjecture, measured: on generated convex polygons compare the
    minimum weight triangulation without Steiner points (``w_mwt``, the DP with k = 0),
    the optimum with ``k`` boundary candidates per edge (``w_boundary``) and Theorem 9's
    construction (``w_theorem9``).

    One row per polygon: ``family``, ``n``, ``index``, ``k``, the three weights, the
    Steiner counts ``steiner_boundary`` and ``steiner_theorem9``, the ratios
    ``boundary_over_mwt`` (<= 1: candidates only help), ``theorem9_over_boundary`` and
    ``theorem9_over_mwt``, and the times.  ``regular`` is deterministic and gives one
    row per size.
    """
    rng = np.random.default_rng(seed)
    rows = []
    for family in families:
        for n in sizes:
            for index in range(1 if family == "regular" else n_polygons):
                V = convex_polygon_sample(family, n, rng)
                t = time.perf_counter()
                w0 = mwt_boundary_steiner(V, 0).stats["weight"]
                t_mwt = time.perf_counter() - t
                b = mwt_boundary_steiner(V, k)
                th = triangulate_convex_polygon(V)
                w9 = th.total_edge_length
                wb = b.stats["weight"]
                rows.append(dict(family=family, n=int(n), index=index, k=int(k), w_mwt=w0,
                                 w_boundary=wb, w_theorem9=w9, steiner_boundary=b.n_steiner,
                                 steiner_theorem9=th.n_steiner, boundary_over_mwt=wb / w0,
                                 theorem9_over_boundary=w9 / wb, theorem9_over_mwt=w9 / w0,
                                 time_mwt=t_mwt, time_boundary=b.stats["time"],
                                 time_theorem9=th.stats["time"]))
    return rows
