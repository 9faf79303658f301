"""Theorem 9 (Section 4.3): a triangulation of a convex polygon with Steiner points
only on its boundary, of weight O(1) times the minimum weight Steiner
triangulation, built as the theorem's proof gives it on Section 3's aligned root
row (Fig. 4, Fig. 10).
"""
from __future__ import annotations

import bisect
import math
import time

import numpy as np

from ..result import PlanarTriangulation
from .polygon import WeaklyConvexPolygon, lerp
from .regions import triangulate_with_repair


#: Two crossings of one split with the same edge whose parameters differ by at most this
#: are one point: they arise when a cell corner lies on the boundary (the vertical and the
#: horizontal split line then meet the edge at the same place, up to rounding).  Genuinely
#: distinct crossings this close would need cells 1e-14 of the edge long, below what the
#: rotated float frame resolves anyway.
CUT_MERGE_T = 1e-14

#: Pockets are split at most this deep; beyond it (float cells stop halving) the pocket is
#: triangulated as one region by the exact dynamic program instead.
MAX_SPLIT_DEPTH = 1100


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


class _Theorem9:
    """State of Theorem 9's construction.  Point ids: internal vertices 0..n-1, Steiner
    points n.. in creation order.  Every boundary point has a key ``(edge, t)`` (a vertex
    ``(i, 0)``), rotated-frame coordinates ``xr`` and input-frame coordinates ``xy``."""

    def __init__(self, poly: WeaklyConvexPolygon):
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
        xy = lerp(P[A], P[B], t) + 0.0                  # + 0.0: no -0.0 twin of 0.0
        if np.array_equal(xy, P[A]):
            return A
        if np.array_equal(xy, P[B]):
            return B
        kb = xy.tobytes()
        if kb in self.st_index:
            return self.st_index[kb]
        xr = lerp(self.Xr[A], self.Xr[B], t)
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
        A weakly convex polygon, CCW or CW (see :mod:`planar.convex_polygon`); n >= 3.

    Returns
    -------
    PlanarTriangulation
        ``points[:n]`` the input (bitwise), Steiner points after, all on the boundary;
        ``domain`` the polygon; ``stats``: ``variant`` ('theorem9'), ``n``, ``steiner``,
        ``weight`` (total edge length), ``root_level``, ``root_squares``, ``max_depth``,
        ``pockets``, ``regions``, ``dropped`` (Steiner points dropped by the repair),
        ``diameter`` (input rows), ``time``.

    Raises
    ------
    ValueError
        Bad input or a polygon that is not weakly convex and simple (naming the
        offending vertices; see :mod:`planar.convex_polygon`).

    References
    ----------
    D. Eppstein, "Approximating the minimum weight Steiner triangulation", Discrete
    Comput. Geom. 11 (1994) 163-191: Section 4.3, Theorem 9 and its proof; Section 3's
    aligned root row (Fig. 4, Fig. 10).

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
    poly = WeaklyConvexPolygon(vertices)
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
    tris, dropped = triangulate_with_repair(regions, XY, s1, s2, n, th.key)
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
