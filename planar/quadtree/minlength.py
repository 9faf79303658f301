"""Minimum-length triangulations of the O(1) points of one quadtree square (Section 2.1).

"We simply triangulate each square with the minimum length triangulation of those
O(1) points, in constant time per square."  A square contributes a convex polygon
-- its corners, the midpoints of sides whose neighbour is smaller, input points on
its sides, and (Section 2.1's hull clipping) the crossings with the convex hull --
plus at most one input point in its interior.

:func:`min_length_triangulations` solves a batch of such polygons that share a
vertex count at once, vectorised over the batch, by the interval dynamic program
of Gilbert and Klincsek; an interior point adds a fan around it whose pockets are
solved by the same program.  Triangles are admitted only when their orientation is
exactly positive, so zero-area triangles on collinear side points are never used,
and because every triangle of a triangulated disc with a simple counter-clockwise
boundary is positive, the union is a valid triangulation of the piece even when
rounding has left a Steiner point an ulp off its side (degree argument: each point
of the piece is covered by exactly winding-number = 1 triangles).

:func:`empty_square_table` is the per-configuration table of Section 2.1 for the 16
midpoint configurations of an empty square, computed once by the same program.
:func:`exhaustive_min_length` is the slow oracle used by the tests.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations, product

import numpy as np

from ndtree._tolerances import FILTER_HUGE, FILTER_TINY, LOOSE_FILTER
from ndtree.predicates import orient2d, simplex_orientation

__all__ = ["min_length_triangulations", "empty_square_table", "square_cycle", "exhaustive_min_length",
           "SQUARE_CORNERS"]

#: Corners of the unit square, counter-clockwise from the lowest; side i runs from
#: corner i to corner i+1 (bottom, right, top, left), its midpoint is bit i of a
#: configuration.
SQUARE_CORNERS = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.int64)


def square_cycle(config: int) -> list[tuple[int, int]]:
    """Boundary cycle of an empty square in half-units: corners and the midpoints of the
    sides whose bit is set in ``config``, counter-clockwise from (0, 0).

    Parameters
    ----------
    config : int
        Midpoint configuration, 0..15 (bit i: side i -- bottom, right, top, left --
        has a midpoint).

    Returns
    -------
    list of (int, int)
        The cycle's points, in half-units of the side.
    """
    out = []
    for i in range(4):
        c, n = SQUARE_CORNERS[i] * 2, SQUARE_CORNERS[(i + 1) % 4] * 2
        out.append((int(c[0]), int(c[1])))
        if (config >> i) & 1:
            out.append((int((c[0] + n[0]) // 2), int((c[1] + n[1]) // 2)))
    return out


def _lengths(P):
    """Pairwise distances (K, K, G) of points (G, K, 2)."""
    X = np.ascontiguousarray(P.transpose(1, 2, 0))          # (K, 2, G): batch last, contiguous
    D = X[:, None] - X[None, :]
    return np.sqrt(D[:, :, 0] ** 2 + D[:, :, 1] ** 2)       # (K, K, G)


def _orient_all(P, triples):
    """Exact orientation signs (G, T) of the index triples ``triples (T, 3)``."""
    G = P.shape[0]
    if len(triples) == 0:
        return np.zeros((G, 0), dtype=np.int64)
    return orient2d(P[:, triples[:, 0]], P[:, triples[:, 1]], P[:, triples[:, 2]])


@lru_cache(maxsize=None)
def _chain_triples(m):
    """All (a, k, b) with a < k < b on the doubled cycle, as vertex indices mod m, for
    chains of length <= m - 1; plus a lookup (a, k, b) -> column."""
    trip = []
    col = {}
    for a in range(m):
        for g in range(2, m):
            b = a + g
            for k in range(a + 1, b):
                key = (a % m, k % m, b % m)
                if key not in col:
                    col[key] = len(trip)
                    trip.append(key)
    return np.array(trip, dtype=np.intp).reshape(-1, 3), col


def min_length_triangulations(P: np.ndarray, interior: np.ndarray | None = None, *,
                              labels: np.ndarray | None = None, exact_boundary: bool = True):
    """Minimum-length triangulations of a batch of polygons with m vertices each.

    The interval dynamic program of Gilbert and Klincsek, vectorised over the batch;
    with an interior point, a fan around it whose pockets the same program solves.

    Parameters
    ----------
    P : (G, m, 2) float64
        Polygon vertices, counter-clockwise, m >= 3.
    interior : (G, 2) float64 or None
        One point strictly inside each polygon (then it is local vertex ``m``).
    labels : (m,) or (G, m) int bitmasks, optional
        Bit j set when a vertex lies on boundary line j (a square side, a hull edge):
        a triangle of three vertices sharing a line has zero area by construction
        and is never used.  Without labels, collinearity is decided exactly.
    exact_boundary : bool
        Also decide the orientation of triangles of boundary vertices exactly.  With
        ``labels``, squares can skip this: their other boundary triples are
        far from degenerate (area >= side**2 / 8).  The triangles at an interior
        point are always decided exactly.

    Returns
    -------
    triangles : (G, t, 3) intp
        Local vertex indices, counter-clockwise; t = m - 2, or m with an interior point.
    cost : (G,) float64
        Total length of the diagonals (edges not on the polygon boundary); inf
        where no triangulation with positive triangles exists.

    Raises
    ------
    ValueError
        For polygons of fewer than 3 vertices.

    References
    ----------
    Eppstein, Section 2.1: "We simply triangulate each square with the minimum
    length triangulation of those O(1) points, in constant time per square."

    Examples
    --------
    >>> import numpy as np
    >>> sq = np.array([[[0., 0.], [1., 0.], [1., 1.], [0., 1.]]])
    >>> t, c = min_length_triangulations(sq)
    >>> t.shape, round(float(c[0]), 6)
    ((1, 2, 3), 1.414214)
    >>> t, c = min_length_triangulations(sq, np.array([[0.5, 0.5]]))
    >>> t.shape, round(float(c[0]), 6)
    ((1, 4, 3), 2.828427)
    """
    P = np.asarray(P, dtype=np.float64)
    G, m, _ = P.shape
    if m < 3:
        raise ValueError(f"polygons need at least 3 vertices, got {m}")
    has_p = interior is not None
    Q = np.concatenate([P, np.asarray(interior, dtype=np.float64)[:, None, :]], axis=1) if has_p else P
    # lengths are only compared within a polygon: normalise each by a power of two
    ext = np.abs(P - P[:, :1]).max(axis=(1, 2))
    e = np.frexp(np.where(ext > 0, ext, 1.0))[1]
    L = _lengths(np.ldexp(Q - P[:, :1], -e[:, None, None]))
    ok = _admissible_triples(Q, m, labels, exact_boundary)
    Wc, Kc = _chain_program(L, ok, m, G)
    if not has_p:
        cost = np.ldexp(Wc[0, m - 1], e)                   # back from the normalised unit
        tris = _unfold(Kc, m, G, np.zeros(G, dtype=np.intp), np.full(G, m - 1, dtype=np.intp))
        return tris, cost
    fan = _fan_program(Q, L, Wc, m)
    return _fan_triangles(Kc, fan, m), np.ldexp(fan.cost, e)


def _admissible_triples(Q, m, labels, exact_boundary):
    """``ok (T, G)``: which chain triples of :func:`_chain_triples` may be triangles --
    not three vertices on one labelled line, and (where decided exactly) positive."""
    G = Q.shape[0]
    trip, _ = _chain_triples(m)
    ok = np.ones((len(trip), G), dtype=bool)                 # (T, G)
    if labels is not None:
        lab = np.broadcast_to(np.asarray(labels, dtype=np.int64), (G, m)).T
        ok &= (lab[trip[:, 0]] & lab[trip[:, 1]] & lab[trip[:, 2]]) == 0
    if exact_boundary or labels is None:
        sel = np.flatnonzero(ok.any(axis=1))
        if len(sel):
            ok[sel] &= (_orient_all(Q, trip[sel]) > 0).T
    return ok


def _chain_program(L, ok, m, G):
    """The interval program over the boundary chains: ``Wc[a, g]`` the cost of the
    diagonals inside the chain a .. a+g (mod m), chord excluded (inf: no positive
    triangulation), ``Kc[a, g]`` the split offset of its apex triangle."""
    _, col = _chain_triples(m)
    Wc = np.full((m, m, G), np.inf)
    Kc = np.zeros((m, m, G), dtype=np.intp)
    Wc[:, 1] = 0.0
    for g in range(2, m):
        for a in range(m):
            b = (a + g) % m
            cands = []
            for j in range(1, g):
                k = (a + j) % m
                c = Wc[a, j] + Wc[k, g - j]
                if j >= 2:
                    c = c + L[a, k]
                if g - j >= 2:
                    c = c + L[k, b]
                c[~ok[col[(a, k, b)]]] = np.inf
                cands.append(c)
            C = np.stack(cands)
            best = np.argmin(C, axis=0)
            Wc[a, g] = np.take_along_axis(C, best[None], 0)[0]
            Kc[a, g] = best + 1
    return Wc, Kc


@dataclass
class _Fan:
    """The cheapest fan around the interior point (local vertex m) of each polygon."""

    cost: np.ndarray            # (G,) in the normalised unit; inf: none
    start: np.ndarray           # (G,) the first fan neighbour
    back: np.ndarray            # (G, m + 1) back pointers of the fan program


def _fan_program(Q, L, Wc, m) -> _Fan:
    """The fan around the interior point p = m: p's neighbours a_1 < ... < a_k around
    the cycle; triangle (a_i, a_{i+1}, p) must be positive; the pocket a_i .. a_{i+1}
    is a chain (cost ``Wc``).  Tried from every start vertex."""
    G = Q.shape[0]
    pidx = m
    fan_ok = np.zeros((m, m, G), dtype=bool)        # fan_ok[a, g]: triangle (a, a+g, p) positive
    pairs = np.array([(a, (a + g) % m, pidx) for a in range(m) for g in range(1, m)], dtype=np.intp)
    s = _orient_all(Q, pairs).T.reshape(m, m - 1, G) > 0
    fan_ok[:, 1:] = s
    best_cost = np.full(G, np.inf)
    best_start = np.zeros(G, dtype=np.intp)
    best_back = np.zeros((G, m + 1), dtype=np.intp)
    for s0 in range(m):
        F, B = _fan_from(s0, L, Wc, fan_ok, m, G)
        better = F[m] < best_cost
        best_cost = np.where(better, F[m], best_cost)
        best_start = np.where(better, s0, best_start)
        best_back[better] = B.T[better]
    return _Fan(best_cost, best_start, best_back)


def _fan_from(s0, L, Wc, fan_ok, m, G):
    """The fan program from start vertex ``s0``: ``F[t]`` the cheapest fan over the
    cycle s0 .. s0+t, ``B[t]`` the previous fan neighbour's offset."""
    pidx = m
    F = np.full((m + 1, G), np.inf)
    B = np.zeros((m + 1, G), dtype=np.intp)
    F[0] = L[pidx, s0]
    for t in range(1, m + 1):
        b = (s0 + t) % m
        cands = []
        for u in range(t):
            a = (s0 + u) % m
            g = t - u
            if g >= m:                   # one pocket around the whole cycle: not a fan
                cands.append(np.full(G, np.inf))
                continue
            c = F[u] + Wc[a, g]
            if g >= 2:
                c = c + L[a, b]
            if t < m:
                c = c + L[pidx, b]
            c[~fan_ok[a, g]] = np.inf
            cands.append(c)
        C = np.stack(cands)
        bu = np.argmin(C, axis=0)
        F[t] = np.take_along_axis(C, bu[None], 0)[0]
        B[t] = bu
    return F, B


def _fan_triangles(Kc, fan: _Fan, m):
    """Triangles ``(G, m, 3)`` of the fans: walk the fan back (pairs (u, t) per
    polygon), then unfold the pockets; rows of -1 where no fan exists."""
    G = len(fan.cost)
    ar = np.arange(G)
    pidx = m
    fan_tris, pockets = [], []
    t = np.full(G, m, dtype=np.intp)
    alive = np.isfinite(fan.cost)
    for _ in range(m):
        if not (alive & (t > 0)).any():
            break
        go = alive & (t > 0)
        u = np.where(go, fan.back[ar, np.maximum(t, 0)], 0)
        a = (fan.start + u) % m
        b = (fan.start + t) % m
        fan_tris.append(np.where(go[:, None], np.stack([a, b, np.full(G, pidx)], axis=1), -1))
        pockets.append((np.where(go, a, -1), np.where(go, (t - u), 0)))
        t = np.where(go, u, t)
    n_tri = m
    out = np.full((G, n_tri, 3), -1, dtype=np.intp)
    fill = np.zeros(G, dtype=np.intp)
    for ft in fan_tris:
        sel = ft[:, 0] >= 0
        out[ar[sel], fill[sel]] = ft[sel]
        fill[sel] += 1
    for a, g in pockets:
        sel = (a >= 0) & (g >= 2)
        if not sel.any():
            continue
        idx = ar[sel]
        sub = _unfold(Kc[:, :, idx], m, len(idx), a[sel], (a[sel] + g[sel]) % m, chain_len=g[sel])
        for j in range(sub.shape[1]):
            row = sub[:, j]
            v = row[:, 0] >= 0
            out[idx[v], fill[idx[v]]] = row[v]
            fill[idx[v]] += 1
    out[~alive] = -1
    return out


def _unfold(Kc, m, G, a, b, chain_len=None):
    """Triangles of chains a .. b from the split table (vectorised over the batch);
    rows padded with -1 to the longest chain's m - 2 triangles."""
    g0 = (b - a) % m if chain_len is None else chain_len
    width = int(g0.max()) - 1 if len(g0) else 0
    out = np.full((G, max(width, 0), 3), -1, dtype=np.intp)
    fill = np.zeros(G, dtype=np.intp)
    rows = np.arange(G)
    st_r, st_a, st_g = rows, a.astype(np.intp), g0.astype(np.intp)
    keep = st_g >= 2
    st_r, st_a, st_g = st_r[keep], st_a[keep], st_g[keep]
    while len(st_r):
        j = Kc[st_a, st_g, st_r]
        k = (st_a + j) % m
        bb = (st_a + st_g) % m
        out[st_r, _slots(fill, st_r)] = np.stack([st_a, k, bb], axis=1)
        left = j >= 2
        right = st_g - j >= 2
        st_r, st_a, st_g = (np.concatenate([st_r[left], st_r[right]]),
                            np.concatenate([st_a[left], k[right]]),
                            np.concatenate([j[left], (st_g - j)[right]]))
    return out


def _slots(fill, rows):
    """Next free slot of each row in ``rows`` (rows may repeat); advances ``fill``."""
    order = np.argsort(rows, kind="stable")
    r = rows[order]
    start = np.r_[0, np.flatnonzero(r[1:] != r[:-1]) + 1]
    rank = np.arange(len(r)) - np.repeat(start, np.diff(np.r_[start, len(r)]))
    slot = np.empty(len(rows), dtype=np.intp)
    slot[order] = fill[r] + rank
    np.add.at(fill, rows, 1)
    return slot


@lru_cache(maxsize=None)
def empty_square_table(config: int):
    """Minimum-length triangulation of the empty unit square with midpoint configuration
    ``config``: Section 2.1's per-configuration table, computed once by the dynamic
    program.  Ties (the two diagonals of a plain square) are broken by the lowest
    split index.

    Parameters
    ----------
    config : int
        Midpoint configuration, 0..15 (bit i: side i has a midpoint).

    Returns
    -------
    cycle : tuple of (int, int)
        The boundary points in half-units (:func:`square_cycle`).
    triangles : (t, 3) intp, read-only
        Indices into ``cycle``, counter-clockwise.

    References
    ----------
    Eppstein, Section 2.1.
    """
    cyc = square_cycle(config)
    P = np.array(cyc, dtype=np.float64)[None] / 2.0
    tris, cost = min_length_triangulations(P)
    if not np.isfinite(cost[0]):  # pragma: no cover - a convex polygon always has one
        raise RuntimeError("internal error: no triangulation of an empty square")
    t = tris[0]
    t.setflags(write=False)
    return tuple(cyc), t


# ----------------------------------------------------------------------------- oracle

def exhaustive_min_length(P: np.ndarray, interior=None) -> float:
    """Minimum total diagonal length over ALL triangulations of one polygon (plus an
    optional interior point), by brute-force enumeration: the oracle for tests.

    Enumerates maximal sets of pairwise non-crossing candidate diagonals whose
    faces are all positive triangles.

    Parameters
    ----------
    P : (m, 2) float64
        Polygon vertices, counter-clockwise.
    interior : (2,) float64, optional
        One point strictly inside.

    Returns
    -------
    float
        The minimum over all triangulations (inf when there is none).
    """
    P = np.asarray(P, dtype=np.float64)
    m = len(P)
    pts = P if interior is None else np.vstack([P, np.asarray(interior, dtype=np.float64)[None]])
    K = len(pts)
    boundary = {(i, (i + 1) % m) for i in range(m)} | {((i + 1) % m, i) for i in range(m)}
    cand = [(i, j) for i in range(K) for j in range(i + 1, K) if (i, j) not in boundary]

    def orient(a, b, c):
        return int(simplex_orientation(pts[[a, b, c]][None])[0])

    def crosses(e, f):
        a, b = e
        c, d = f
        if len({a, b, c, d}) < 4:
            # sharing an endpoint: overlap only if collinear and pointing the same way
            shared = ({a, b} & {c, d}).pop()
            o1 = a if b == shared else b
            o2 = c if d == shared else d
            if orient(shared, o1, o2) != 0:
                return False
            v1, v2 = pts[o1] - pts[shared], pts[o2] - pts[shared]
            return float(v1 @ v2) > 0
        s1, s2 = orient(a, b, c), orient(a, b, d)
        s3, s4 = orient(c, d, a), orient(c, d, b)
        if s1 * s2 < 0 and s3 * s4 < 0:
            return True
        # a vertex on the other segment's interior also forbids the pair
        def on(p, q, r):
            return orient(p, q, r) == 0 and min(pts[p][0], pts[q][0]) <= pts[r][0] <= max(pts[p][0], pts[q][0]) \
                and min(pts[p][1], pts[q][1]) <= pts[r][1] <= max(pts[p][1], pts[q][1])
        return on(a, b, c) or on(a, b, d) or on(c, d, a) or on(c, d, b)

    def inside_edge(e):
        # diagonal interior must lie inside the polygon: midpoint strictly inside (convex-ish tests)
        a, b = e
        mid = (pts[a] + pts[b]) / 2
        for i in range(m):
            j = (i + 1) % m
            v = (P[j][0] - P[i][0]) * (mid[1] - P[i][1]) - (P[j][1] - P[i][1]) * (mid[0] - P[i][0])
            if v <= 0:
                return False
        return True

    cand = [e for e in cand if inside_edge(e) and not any(crosses(e, (i, (i + 1) % m)) for i in range(m))]
    # Euler: a triangulation of m boundary + h interior points has 2h + m - 3 diagonals
    need = m - 3 + 3 * (K - m)
    lengths = {e: float(np.hypot(*(pts[e[0]] - pts[e[1]]))) for e in cand}
    compat = {e: {f for f in cand if f != e and not crosses(e, f)} for e in cand}

    def rec(chosen, allowed, total, start):
        """The cheapest completion of ``chosen`` diagonals (inf: none)."""
        if chosen == need:
            return total
        best = np.inf
        for idx in range(start, len(cand)):
            e = cand[idx]
            if e in allowed:
                best = min(best, rec(chosen + 1, allowed & compat[e], total + lengths[e], idx + 1))
        return best

    return rec(0, set(cand), 0.0, 0)



# ----------------------------------------------------------------------------- closed form

def _side_labels(cyc):
    """Bit i set when a cycle point (half-units) lies on side i (bottom, right, top, left)."""
    return [(1 if y == 0 else 0) | (2 if x == 2 else 0) | (4 if y == 2 else 0) | (8 if x == 0 else 0)
            for x, y in cyc]


@lru_cache(maxsize=None)
def _chain_triangulations(chain, lab):
    """All triangulations (tuples of CCW triangles) of the convex chain polygon ``chain``
    (a tuple of vertex indices in cycle order, closed by its last -> first chord) that
    use no triangle of three vertices on one side line (``lab``: side bits per
    vertex); () when there is none."""
    if len(chain) < 3:
        return ((),)
    out = []
    a, b = chain[0], chain[-1]
    for j in range(1, len(chain) - 1):
        k = chain[j]
        if lab[a] & lab[k] & lab[b]:
            continue
        for left in _chain_triangulations(chain[:j + 1], lab):
            for right in _chain_triangulations(chain[j:], lab):
                out.append(((a, k, b),) + left + right)
    return tuple(out)


@lru_cache(maxsize=None)
def square_point_candidates(config: int):
    """Every triangulation of the empty square ``config`` (:func:`square_cycle`) plus one
    interior point ``p`` (local index m), for the closed-form choice of
    :func:`min_length_square_point`.

    A triangulation with an interior point is a fan around ``p`` -- neighbours
    ``a_1 < ... < a_k`` around the cycle -- whose pockets between consecutive
    neighbours are triangulated from the boundary alone (the structure the dynamic
    program of :func:`min_length_triangulations` searches).  It is valid for a given
    ``p`` exactly when every fan triangle ``(a_i, a_i+1, p)`` is positive: ``p`` lies
    left of the chord ``a_i -> a_i+1``.  Pocket triangles are fixed shapes, positive
    unless their three vertices share a side (those are left out).

    Parameters
    ----------
    config : int
        Midpoint configuration, 0..15 (bit i: side i has a midpoint).

    Returns
    -------
    tris : (K, m, 3) intp
        The candidate triangulations (local indices, ``m`` the interior point).
    fan : (K, m) float64
        The fan neighbours (0/1).
    const : (K,) float64
        The length of the boundary-only diagonals in the unit square.
    lines : (J, 2) intp
        The chords whose side of ``p`` varies (not on one side line).
    need : (K, J) int64
        The sign ``p`` must have with respect to each chord (+1 left, -1 right, 0 no
        condition).

    References
    ----------
    Eppstein, Section 2.1 (the minimum-length triangulation of each square).
    """
    cyc = square_cycle(config)
    m = len(cyc)
    lab = tuple(_side_labels(cyc))
    xy = np.array(cyc, dtype=np.float64) / 2.0
    dist = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)).tolist()
    lines = [(a, b) for a in range(m) for b in range(a + 1, m) if not (lab[a] & lab[b])]
    line_col = {ab: j for j, ab in enumerate(lines)}
    tris, fans, consts, needs = [], [], [], []
    for A in (A for k in range(3, m + 1) for A in combinations(range(m), k)):
        fan = _fan_pockets(A, lab, line_col, xy)
        if fan is None:
            continue
        need, pockets = fan
        k = len(A)
        fan_tris = [(A[i], A[(i + 1) % k], m) for i in range(k)]
        chords = sum(dist[c[0]][c[-1]] for c, _ in pockets if len(c) > 2)
        f = np.zeros(m)
        f[list(A)] = 1.0
        for choice in product(*[t for _, t in pockets]):
            tris.append(fan_tris + [tr for part in choice for tr in part])
            fans.append(f)
            consts.append(chords + _pocket_diagonals(pockets, choice, dist, m))
            needs.append(need)
    T = np.array(tris, dtype=np.intp)
    out = (T, np.array(fans), np.array(consts), np.array(lines, dtype=np.intp).reshape(-1, 2),
           np.array(needs, dtype=np.int64).reshape(len(T), len(lines)))
    for a in out:
        a.setflags(write=False)
    return out


def _fixed_sign(xy, a, b):
    """p's side of ``a -> b`` when a and b share a side line (the square's centre's)."""
    centre = np.array([0.5, 0.5])
    d = (xy[b] - xy[a]) @ np.array([[0.0, 1.0], [-1.0, 0.0]]) @ (centre - xy[a])
    return 1 if d > 0 else -1


def _fan_pockets(A, lab, line_col, xy):
    """For the fan neighbours ``A`` (increasing cycle indices): ``(need, pockets)``
    with ``need (J,)`` the side ``p`` must have of each chord and ``pockets`` the
    ``(chain, triangulations)`` between consecutive neighbours; None when no ``p``
    inside the square makes the fan valid or a pocket has no triangulation."""
    m = len(lab)
    k = len(A)
    need = np.zeros(len(line_col), dtype=np.int64)
    pockets = []
    for i in range(k):
        x, y = A[i], A[(i + 1) % k]
        a, b, sgn = (x, y, 1) if x < y else (y, x, -1)   # (x, y, p) > 0 <=> sgn * side(a -> b) > 0
        if not lab[a] & lab[b]:
            need[line_col[(a, b)]] = sgn
        elif _fixed_sign(xy, a, b) != sgn:
            return None
        chain = tuple((x + j) % m for j in range((y - x) % m + 1))
        tri = _chain_triangulations(chain, lab)
        if not tri:
            return None
        pockets.append((chain, tri))
    return need, pockets


def _pocket_diagonals(pockets, choice, dist, m):
    """Length of the pockets' own diagonals in the triangulations ``choice``: a pocket
    of g + 1 vertices has g - 2 of them, the triangle edges that are neither cycle
    sides nor the pocket's closing chord (each counted from both its triangles, half
    each time)."""
    extra = 0.0
    for (chain, _), part in zip(pockets, choice):
        for u, v in _inner_edges(chain, part, m):
            extra += dist[u][v] / 2
    return extra


def _inner_edges(chain, part, m):
    """Edges of the triangles ``part`` of the pocket ``chain`` that are diagonals of it."""
    ends = {chain[0], chain[-1]}
    return [(u, v) for a, b, c in part for u, v in ((a, b), (b, c), (c, a))
            if (v - u) % m not in (1, m - 1) and {u, v} != ends]


#: Up to this many chords, the valid candidates of every sign pattern come from a table.
_TABLE_LINES = 4


@lru_cache(maxsize=None)
def _candidate_matrices(config: int):
    """Candidates plus what picks the valid ones: ``pen[code]`` (0 or inf per candidate)
    for the sign pattern ``code = sum(pos_j << j) + sum(neg_j << (J + j))`` when there
    are few chords, else the bitmasks each candidate needs."""
    T, fan, const, lines, need = square_point_candidates(config)
    J = len(lines)
    w = 1 << np.arange(J, dtype=np.int64)
    req_pos = ((need > 0) * w).sum(axis=1)
    req_neg = ((need < 0) * w).sum(axis=1)
    pen = None
    if J <= _TABLE_LINES:
        code = np.arange(1 << (2 * J), dtype=np.int64)[:, None]
        pos, neg = code & ((1 << J) - 1), code >> J
        ok = ((pos & req_pos) == req_pos) & ((neg & req_neg) == req_neg)
        pen = np.where(ok, 0.0, np.inf)
    return T, np.ascontiguousarray(fan.T), const, lines, pen, req_pos, req_neg




def min_length_square_point(P: np.ndarray, interior: np.ndarray, config: int):
    """:func:`min_length_triangulations` for squares with midpoint configuration
    ``config`` and one interior point, in closed form: the cheapest valid one of the
    few candidate triangulations (:func:`square_point_candidates`).

    The side of ``p`` with respect to each chord is decided exactly (a float filter,
    then :func:`ndtree.predicates.orient2d`); lengths in float64.

    Parameters
    ----------
    P : (G, m, 2) float64
        The cycle of each square (corners exactly on their grid, so the
        boundary-only diagonals have the unit square's lengths times the side).
    interior : (G, 2) float64
        A point strictly inside each square.
    config : int
        The squares' midpoint configuration (m = 4 + its bit count).

    Returns
    -------
    triangles : (G, m, 3) intp
        Like the dynamic program's (ties may pick another triangulation of the same
        length); local index m is the interior point.
    cost : (G,) float64
        Total diagonal length.
    margin : (G,) float64
        A lower bound on the doubled area of every triangle at ``p`` (0 where unsure).

    References
    ----------
    Eppstein, Section 2.1 (the minimum-length triangulation of each square).
    """
    T, fanT, const, lines, pen, req_pos, req_neg = _candidate_matrices(config)
    G, m, _ = P.shape
    # lengths are only compared within a square: in units of a power of two near its side
    e = np.frexp(np.abs(P[:, :, 0] - P[:, :1, 0]).max(axis=1))[1]
    d = np.ldexp(P - interior[:, None, :], -e[:, None, None])      # vertices relative to p, scaled
    side = np.abs(d[:, :, 0] - d[:, :1, 0]).max(axis=1)
    L = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)                    # (G, m): |p a|
    # (einsum: a plain C loop -- BLAS threads only contend on these thin products)
    cost = np.einsum("ga,ak->gk", L, fanT) + side[:, None] * const[None, :]     # (G, K)
    # a fan triangle on a side has doubled area >= s / 2 * (distance of p to that side)
    dist = np.minimum(np.minimum(-d[:, 0, 0], -d[:, 0, 1]), np.minimum(d[:, 0, 0] + side, d[:, 0, 1] + side))
    margin = 0.5 * side * dist
    if len(lines):
        a, b = d[:, lines[:, 0]], d[:, lines[:, 1]]                  # (G, J, 2), relative to p
        with np.errstate(over="ignore", invalid="ignore"):
            left = a[..., 0] * b[..., 1]
            right = a[..., 1] * b[..., 0]
            det = left - right                                      # orient(a, b, p)
            detsum = np.abs(left) + np.abs(right)
            sure = (np.abs(det) > LOOSE_FILTER * detsum) & (detsum > FILTER_TINY) & (detsum < FILTER_HUGE)
        sgn = np.sign(det)
        g, j = np.nonzero(~sure)
        if len(g):
            sgn[g, j] = orient2d(P[g, lines[j, 0]], P[g, lines[j, 1]], interior[g])
        adet = np.where(sure, np.abs(det), 0.0)
        margin = np.minimum(margin, adet.min(axis=1))
        # candidate k is invalid where p is on the wrong side of one of its fan chords
        J = len(lines)
        w = 1 << np.arange(J, dtype=np.int64)
        pos = (sgn > 0) @ w
        neg = (sgn < 0) @ w
        if pen is not None:
            cost += pen[pos | (neg << J)]
        else:
            ok = ((pos[:, None] & req_pos) == req_pos) & ((neg[:, None] & req_neg) == req_neg)
            cost[~ok] = np.inf
    best = np.argmin(cost, axis=1)
    with np.errstate(over="ignore"):
        return T[best], np.ldexp(cost[np.arange(G), best], e), np.ldexp(margin, 2 * e)
