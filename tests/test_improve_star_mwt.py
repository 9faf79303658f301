"""planar.local_moves.star_mwt: minimum weight re-triangulation of star polygons.

The oracle is written here independently of the vectorised code: it enumerates every
triangulation of a small polygon combinatorially and keeps those whose triangles are
positively oriented (exact rationals) and whose diagonals lie in the polygon's
interior (an exact parametric segment test plus an exact point-in-polygon test of the
midpoint -- not the cone test the module uses), then takes the least total diagonal
length.  Larger convex polygons are compared with ``planar.mwt_polygon``; a large mixed
batch is checked for coverage, orientation and edge structure, and samples of it by
the validator ``planar.check``.
"""
from __future__ import annotations

import functools
from fractions import Fraction

import numpy as np
import pytest

from ndtree.predicates import orient2d
from planar import SimplePolygon, check, mwt_polygon
from planar.result import PlanarTriangulation, triangle_angles
from planar.local_moves.star_mwt import polygon_mwt, polygon_mwt_batch, valid_diagonals


# ----------------------------------------------------------------------------- exact oracle

def _fr(p):
    return (Fraction(float(p[0])), Fraction(float(p[1])))


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segments_meet(p, q, a, b, open_pq):
    """Whether segment ``p q`` (open when ``open_pq``, else closed) meets the closed
    segment ``a b``; exact, by solving ``p + t (q - p) = a + u (b - a)``."""
    d = (q[0] - p[0], q[1] - p[1])
    e = (b[0] - a[0], b[1] - a[1])
    ap = (a[0] - p[0], a[1] - p[1])
    den = d[0] * e[1] - d[1] * e[0]
    inside = (lambda t: 0 < t < 1) if open_pq else (lambda t: 0 <= t <= 1)
    if den != 0:
        t = (ap[0] * e[1] - ap[1] * e[0]) / den
        u = (ap[0] * d[1] - ap[1] * d[0]) / den
        return inside(t) and 0 <= u <= 1
    if ap[0] * d[1] - ap[1] * d[0] != 0:
        return False                                   # parallel, apart
    dd = d[0] * d[0] + d[1] * d[1]
    if dd == 0:
        return False
    bp = (b[0] - p[0], b[1] - p[1])
    ta = (ap[0] * d[0] + ap[1] * d[1]) / dd
    tb = (bp[0] * d[0] + bp[1] * d[1]) / dd
    lo, hi = min(ta, tb), max(ta, tb)
    return (lo < 1 and hi > 0) if open_pq else (lo <= 1 and hi >= 0)


def _strictly_inside(V, m):
    """Crossing number of the point ``m`` (not on the boundary) against polygon ``V``."""
    count = 0
    for s in range(len(V)):
        a, b = V[s], V[(s + 1) % len(V)]
        if (a[1] > m[1]) != (b[1] > m[1]):
            x = a[0] + (m[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            count += x > m[0]
    return count % 2 == 1


def _valid_diagonal(V, i, j):
    """The open segment ``V_i V_j`` lies in the open polygon: it meets no side at all
    (incident sides only meet it by overlapping) and its midpoint is inside."""
    k = len(V)
    if any(_segments_meet(V[i], V[j], V[s], V[(s + 1) % k], True) for s in range(k)):
        return False
    mid = ((V[i][0] + V[j][0]) / 2, (V[i][1] + V[j][1]) / 2)
    return _strictly_inside(V, mid)


def _half(r, d):
    c = r[0] * d[1] - r[1] * d[0]
    return 0 if c > 0 or (c == 0 and r[0] * d[0] + r[1] * d[1] > 0) else 1


def _ccw_before(r, d, e):
    """Angle of ``d`` below that of ``e``, both measured counter-clockwise from ``r`` in
    ``[0, 2 pi)``: first by half-turn, then by the cross product."""
    hd, he = _half(r, d), _half(r, e)
    return hd < he if hd != he else d[0] * e[1] - d[1] * e[0] > 0


def _in_angle(V, i, j):
    """``V_j`` strictly inside the angle at ``V_i`` swept counter-clockwise from the side
    to ``i + 1`` to the side to ``i - 1``."""
    k = len(V)
    o = V[i]
    r, d, e = ((V[x][0] - o[0], V[x][1] - o[1]) for x in ((i + 1) % k, j, (i - 1) % k))
    return _ccw_before(r, r, d) and _ccw_before(r, d, e)


def _rule_diagonal(V, i, j):
    """The module's rule, stated independently: inside the angle at both ends, and the
    open segment meets no side incident to neither end."""
    k = len(V)
    sides = [s for s in range(k) if not {s, (s + 1) % k} & {i, j}]
    return (_in_angle(V, i, j) and _in_angle(V, j, i)
            and not any(_segments_meet(V[i], V[j], V[s], V[(s + 1) % k], True) for s in sides))


@functools.lru_cache(maxsize=None)
def _all_triangulations(i, j):
    """Every triangulation of the chain ``i .. j`` closed by the chord ``i j``, as tuples
    of triangles ``(a, m, b)``: the apex of the chord, then both sides recursively."""
    if j - i < 2:
        return [()]
    return [left + right + ((i, m, j),) for m in range(i + 1, j)
            for left in _all_triangulations(i, m) for right in _all_triangulations(m, j)]


def _diagonals_of(tris, k):
    edges = {tuple(sorted(e)) for a, b, c in tris for e in ((a, b), (b, c), (a, c))}
    return sorted(e for e in edges if e[1] - e[0] not in (1, k - 1))


def _length(P, a, b):
    return float(np.hypot(P[b, 0] - P[a, 0], P[b, 1] - P[a, 1]))


def brute_force(P, angles=None, diagonal=_valid_diagonal):
    """Least total diagonal length over all valid triangulations of polygon ``P (k, 2)``
    (``inf`` if none) and the set of valid triangulations (as frozensets); a diagonal
    is valid by ``diagonal(V, i, j)``."""
    k = len(P)
    V = [_fr(p) for p in P]
    diag = {}
    tri_ok = {}

    def triangle_ok(t):
        if t not in tri_ok:
            a, b, c = t
            ok = _cross(V[a], V[b], V[c]) > 0
            if ok and angles is not None:
                ang = triangle_angles(P[[a, b, c]], np.array([[0, 1, 2]]))[0]
                ok = bool(np.all((ang >= angles[0]) & (ang <= angles[1])))
            tri_ok[t] = ok
        return tri_ok[t]

    best, good = np.inf, set()
    for tris in _all_triangulations(0, k - 1):
        if not all(triangle_ok(t) for t in tris):
            continue
        ds = _diagonals_of(tris, k)
        for d in ds:
            if d not in diag:
                diag[d] = diagonal(V, *d)
        if all(diag[d] for d in ds):
            good.add(frozenset(tris))
            best = min(best, sum(_length(P, a, b) for a, b in ds))
    return best, good


# ----------------------------------------------------------------------------- polygons

def convex_polygon(rng, k):
    t = np.sort(rng.uniform(0, 2 * np.pi, k))
    a, b = rng.uniform(0.5, 2.0, 2)
    return np.stack([a * np.cos(t), b * np.sin(t)], axis=1) + rng.normal(size=2)


def star_polygon(rng, k, rmin=0.2):
    while True:
        gaps = rng.uniform(0.2, 1.0, k)
        gaps *= 2 * np.pi / gaps.sum()
        if gaps.max() < 0.95 * np.pi:
            break
    t = np.cumsum(gaps) + rng.uniform(0, 2 * np.pi)
    r = rng.uniform(rmin, 1.0, k)
    return np.stack([r * np.cos(t), r * np.sin(t)], axis=1)


def is_simple_ccw(P):
    """Exact: distinct vertices, no fold-back, non-adjacent sides disjoint, positive area."""
    k = len(P)
    V = [_fr(p) for p in P]
    if len(set(V)) < k:
        return False
    for s in range(k):
        a, b, c = V[s - 1], V[s], V[(s + 1) % k]
        if _cross(a, b, c) == 0 and (a[0] - b[0]) * (c[0] - b[0]) + (a[1] - b[1]) * (c[1] - b[1]) > 0:
            return False
        for t in range(s + 2, k):
            if (t + 1) % k == s:
                continue
            if _segments_meet(V[s], V[(s + 1) % k], V[t], V[(t + 1) % k], False):
                return False
    return sum(V[s][0] * V[(s + 1) % k][1] - V[(s + 1) % k][0] * V[s][1] for s in range(k)) > 0


def grid_polygons(rng, count, kmax=8):
    """Lattice polygons rich in collinear vertices: subsets of the boundary points of a
    square (corners sometimes dropped), L shapes, and star polygons snapped to a coarse
    grid (kept when exactly simple)."""
    out = []
    for n in (2, 3):
        ring = ([(x, 0) for x in range(n)] + [(n, y) for y in range(n)]
                + [(x, n) for x in range(n, 0, -1)] + [(0, y) for y in range(n, 0, -1)])
        ring = np.array(ring, dtype=float)
        while len(out) < count // 3 * (n - 1):
            k = int(rng.integers(3, min(kmax, len(ring)) + 1))
            keep = np.sort(rng.choice(len(ring), k, replace=False))
            P = ring[keep]
            if is_simple_ccw(P):
                out.append(P)
    out.append(np.array([[0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2], [0, 1]], dtype=float))
    out.append(np.array([[0, 0], [2, 0], [2, 1], [1, 1], [0, 1]], dtype=float))
    while len(out) < count:
        k = int(rng.integers(4, kmax + 1))
        P = np.round(star_polygon(rng, k) * 3)
        if is_simple_ccw(P):
            out.append(P)
    return out


def run_one(P, angles=None):
    c, T, ok = polygon_mwt_batch(P, np.arange(len(P))[None], angles=angles)
    return float(c[0]), T[0], bool(ok[0])


def assert_matches_brute(P, angles=None, diagonal=_valid_diagonal):
    best, good = brute_force(P, angles, diagonal)
    c, T, ok = run_one(P, angles)
    assert ok == np.isfinite(best), (P.tolist(), c, best)
    if not ok:
        assert c == np.inf and np.all(T == -1)
        return False
    assert np.isclose(c, best, rtol=1e-12, atol=0), (P.tolist(), c, best)
    assert frozenset(tuple(t) for t in np.sort(T, axis=1)) in good
    assert np.all(orient2d(P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]) > 0)
    return True


# ----------------------------------------------------------------------------- brute force

@pytest.mark.parametrize("k", [3, 4, 5, 6, 7, 8])
def test_convex_against_brute_force(k):
    rng = np.random.default_rng(100 + k)
    for _ in range(30):
        assert assert_matches_brute(convex_polygon(rng, k))


@pytest.mark.parametrize("k", [4, 5, 6, 7, 8])
def test_star_shaped_against_brute_force(k):
    rng = np.random.default_rng(200 + k)
    for _ in range(40):
        assert assert_matches_brute(star_polygon(rng, k, rmin=0.05))


def test_collinear_lattice_against_brute_force():
    rng = np.random.default_rng(7)
    polys = grid_polygons(rng, 150)
    assert sum(orient2d(P, np.roll(P, -1, 0), np.roll(P, -2, 0)).tolist().count(0) > 0 for P in polys) > 80
    for P in polys:
        assert assert_matches_brute(P)


def test_angle_bounds_are_closed():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    assert run_one(sq, (45, 90))[2]
    assert not run_one(sq, (45.000001, 90))[2] and not run_one(sq, (45, 89.99999))[2]


def test_clockwise_or_degenerate_rows_are_infeasible():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    assert not run_one(sq[::-1].copy())[2]
    assert not run_one(np.array([[0, 0], [1, 0], [2, 0]], dtype=float))[2]
    assert run_one(sq)[2]


def random_polygons(rng, count, kmax=8):
    """Vertex sequences with no simplicity promised: distinct points of a small integer
    grid (many collinear triples, vertices on other sides) or random floats, in random
    order."""
    out = []
    square = np.array([(x, y) for x in range(5) for y in range(5)], dtype=float)
    strip = np.array([(x, y) for x in range(6) for y in range(2)], dtype=float)
    for n in range(count):
        k = int(rng.integers(3, kmax + 1))
        if n % 3 == 0:
            out.append(rng.uniform(-1, 1, (k, 2)))
        else:
            grid = square if n % 3 == 1 else strip        # the strip: runs of 4+ collinear
            out.append(grid[rng.choice(len(grid), k, replace=False)])
    return out


def _check_diagonals(P, reference):
    k = len(P)
    V = [_fr(p) for p in P]
    got = valid_diagonals(P, np.arange(k)[None])[0]
    want = np.zeros((k, k), dtype=bool)
    for i in range(k):
        for j in range(i + 2, k):
            if not (i == 0 and j == k - 1):
                want[i, j] = want[j, i] = reference(V, i, j)
    assert np.array_equal(got, want), (P.tolist(), np.argwhere(got != want).tolist())


def test_valid_diagonals_simple_polygons_against_interior_test():
    rng = np.random.default_rng(21)
    polys = ([star_polygon(rng, k, rmin=0.05) for k in range(3, 10) for _ in range(15)]
             + grid_polygons(rng, 120, kmax=10))
    assert sum(valid_diagonals(P, np.arange(len(P))[None])[0].sum() < len(P) * (len(P) - 3) for P in polys) > 100
    for P in polys:
        _check_diagonals(P, _valid_diagonal)


def test_valid_diagonals_any_polygon_against_rule():
    rng = np.random.default_rng(22)
    for P in random_polygons(rng, 450, kmax=9):
        _check_diagonals(P, _rule_diagonal)
    # vertices 3 and 5 lie on side 0-1: the diagonal 3-5 runs along it
    P = np.array([[0, 0], [4, 0], [4, 3], [3, 0], [2, 3], [1, 0]], dtype=float)
    _check_diagonals(P, _rule_diagonal)
    assert not valid_diagonals(P, np.arange(6)[None])[0, 3, 5]


def test_non_simple_polygons_against_brute_force():
    """Without simplicity the rules still hold exactly: the optimum over the
    triangulations whose triangles are positive and whose diagonals obey the rule."""
    rng = np.random.default_rng(23)
    outcomes = [assert_matches_brute(P, None, _rule_diagonal) for P in random_polygons(rng, 300)]
    assert 20 < sum(outcomes) < len(outcomes) - 20


@pytest.mark.parametrize("angles", [(30, 90), (36, 80), (20, 120), (45, 90)])
def test_angle_bounds_against_brute_force(angles):
    rng = np.random.default_rng(int(angles[0] * 1000 + angles[1]))
    polys = []
    for k in (3, 4, 5, 6, 7):
        base = np.stack([np.cos(np.arange(k) * 2 * np.pi / k), np.sin(np.arange(k) * 2 * np.pi / k)], 1)
        for _ in range(12):
            polys.append(base + rng.normal(scale=0.08, size=base.shape))
        for _ in range(6):
            polys.append(star_polygon(rng, k, rmin=0.6))
    polys += grid_polygons(rng, 30, kmax=7)
    polys = [P for P in polys if is_simple_ccw(P)]
    outcomes = [assert_matches_brute(P, angles) for P in polys]
    assert 5 < sum(outcomes) < len(outcomes) - 5            # both outcomes exercised


# ----------------------------------------------------------------------------- mwt_polygon

def test_convex_against_mwt_polygon():
    rng = np.random.default_rng(11)
    for k in range(3, 15):
        polys = np.stack([convex_polygon(rng, k) for _ in range(12)])
        P = polys.reshape(-1, 2)
        ids = np.arange(len(P)).reshape(-1, k)
        cost, T, ok = polygon_mwt_batch(P, ids)
        assert ok.all()
        for s in range(len(polys)):
            ref = mwt_polygon(polys[s]).stats["weight"]
            Q = polys[s]
            perimeter = np.hypot(*(np.roll(Q, -1, 0) - Q).T).sum()
            assert np.isclose(cost[s] + perimeter, ref, rtol=1e-12, atol=0), (k, s)
            assert set(T[s].ravel()) <= set(ids[s])


# ----------------------------------------------------------------------------- large batches

def _mixed_batch(rng, count):
    polys = []
    for n in range(count):
        k = int(rng.integers(3, 13))
        kind = n % 3
        if kind == 0:
            polys.append(convex_polygon(rng, k))
        elif kind == 1:
            polys.append(star_polygon(rng, k, rmin=0.05))
        else:
            P = np.round(star_polygon(rng, k) * 4)
            if is_simple_ccw(P):
                polys.append(P)
    sizes = np.array([len(P) for P in polys])
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    rows = [np.arange(offsets[n], offsets[n + 1]) for n in range(len(polys))]
    return np.concatenate(polys), rows


def test_mixed_batch_covers_every_polygon():
    rng = np.random.default_rng(5)
    P, rows = _mixed_batch(rng, 4000)
    assert len(rows) > 3000
    before = P.copy()
    cost, tris, ok = polygon_mwt(P, rows)
    assert np.array_equal(P, before)
    assert ok.all() and np.isfinite(cost).all()
    for n, (row, T) in enumerate(zip(rows, tris)):
        k = len(row)
        assert T.shape == (k - 2, 3)
        assert np.isin(T, row).all()
        assert np.all(orient2d(P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]) > 0)
        X = P[row]
        area = 0.5 * np.sum(X[:, 0] * np.roll(X[:, 1], -1) - np.roll(X[:, 0], -1) * X[:, 1])
        A, B, C = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
        tri_area = 0.5 * np.sum((B[:, 0] - A[:, 0]) * (C[:, 1] - A[:, 1]) - (B[:, 1] - A[:, 1]) * (C[:, 0] - A[:, 0]))
        assert np.isclose(tri_area, area, rtol=1e-12, atol=0), n
        # edge structure: every side once (forwards), every diagonal once each way
        loc = T - row[0]
        M = np.zeros((k, k), dtype=int)
        for a, b in ((0, 1), (1, 2), (2, 0)):
            np.add.at(M, (loc[:, a], loc[:, b]), 1)
        w = np.arange(k)
        side = np.zeros((k, k), dtype=bool)
        side[w, (w + 1) % k] = True
        assert M.max() <= 1 and np.all(M[side] == 1) and np.all(M.T[side] == 0)
        assert np.array_equal(M & ~side & ~side.T, M.T & ~side & ~side.T)
        if n % 97 == 0:
            tri = PlanarTriangulation(X, loc, k, domain=SimplePolygon(X))
            assert check(tri) == [], n


def test_batch_rows_are_independent_of_chunking_and_order():
    rng = np.random.default_rng(9)
    k = 12
    polys = np.stack([star_polygon(rng, k) for _ in range(3000)])     # more than one chunk
    P = polys.reshape(-1, 2)
    ids = np.arange(len(P)).reshape(-1, k)
    c1, T1, ok1 = polygon_mwt_batch(P, ids, angles=(10, 150))
    perm = rng.permutation(len(ids))
    c2, T2, ok2 = polygon_mwt_batch(P, ids[perm], angles=(10, 150))
    assert np.array_equal(c1[perm], c2) and np.array_equal(T1[perm], T2) and np.array_equal(ok1[perm], ok2)
    assert 0 < ok1.sum() < len(ok1)
    for s in rng.choice(len(ids), 20, replace=False):
        c, T, ok = polygon_mwt_batch(P, ids[s:s + 1], angles=(10, 150))
        assert c[0] == c1[s] and np.array_equal(T[0], T1[s]) and ok[0] == ok1[s]


def test_polygon_mwt_marks_infeasible_rows_none():
    P = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [3, 0], [4, 0], [3, 5]], dtype=float)
    cost, tris, ok = polygon_mwt(P, [np.array([0, 1, 2, 3]), np.array([4, 5, 6])], angles=(40, 90))
    assert ok.tolist() == [True, False] and tris[1] is None and cost[1] == np.inf
    assert np.isclose(cost[0], np.sqrt(2))
    empty = polygon_mwt(P, [])
    assert empty[0].shape == (0,) and empty[1] == [] and empty[2].shape == (0,)
    c, T, f = polygon_mwt_batch(P, np.zeros((0, 5), dtype=np.intp))
    assert c.shape == (0,) and T.shape == (0, 3, 3) and f.shape == (0,)


# ----------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("points, polygons, kw", [
    (np.zeros((5, 2)), np.array([[0, 1]]), {}),                          # k < 3
    (np.zeros((20, 2)), np.arange(17)[None], {}),                        # k > max_size
    (np.zeros((20, 2)), np.arange(6)[None], {"max_size": 5}),
    (np.zeros((5, 2)), np.array([0, 1, 2]), {}),                         # 1-D
    (np.zeros((5, 3)), np.array([[0, 1, 2]]), {}),                       # points (N, 3)
    (np.zeros(10), np.array([[0, 1, 2]]), {}),
    (np.zeros((5, 2)), np.array([[0, 1, 5]]), {}),                       # id out of range
    (np.zeros((5, 2)), np.array([[0, -1, 2]]), {}),
    (np.zeros((5, 2)), np.array([[0.0, 1.0, 2.0]]), {}),                  # float ids
    (np.array([[0, 0], [1, 0], [np.nan, 1]]), np.array([[0, 1, 2]]), {}),
    (np.array([[0, 0], [1e308, 0], [0, 1e308]]), np.array([[0, 1, 2]]), {}),   # lengths overflow
    (np.eye(3)[:, :2], np.array([[0, 1, 2]]), {"angles": (90, 30)}),
    (np.eye(3)[:, :2], np.array([[0, 1, 2]]), {"angles": (30,)}),
    (np.eye(3)[:, :2], np.array([[0, 1, 2]]), {"angles": (-1, 90)}),
    (np.eye(3)[:, :2], np.array([[0, 1, 2]]), {"max_size": 2}),
])
def test_bad_input_batch(points, polygons, kw):
    with pytest.raises(ValueError):
        polygon_mwt_batch(points, polygons, **kw)


@pytest.mark.parametrize("polygons", [
    [np.array([0, 1])], [np.array([[0, 1, 2]])], [np.array([0.0, 1.0, 2.0])], [np.array([0, 1, 29])],
    [np.arange(17)], np.array(5),
])
def test_bad_input_mixed(polygons):
    with pytest.raises(ValueError):
        polygon_mwt(np.zeros((20, 2)), polygons)
