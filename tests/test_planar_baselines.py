"""Baselines: Delaunay, greedy, exact polygon MWT, ring heuristic (planar/baselines.py).

Oracles are slow, obviously correct loops in exact rational arithmetic, written here
independently of the vectorised code: segment meetings, the greedy scan, and the
enumeration of all triangulations of small polygons.  ``ndtree.check`` validates
every result against the region it claims to cover.
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, strategies as st
from scipy.spatial import Delaunay

import datasets
from ndtree.check import check, defect_codes
from planar import PlanarTriangulation, SimplePolygon, delaunay, greedy, mwt_polygon, ring
from planar.baselines import (ExactPredicates as _Geom, TriangleMesh as _Mesh, illegal_edges as _illegal_edges,
                              segments_meet as _conflict, triangle_neighbours as _neighbours)
from planar.domain import ConvexPolygon, convex_hull_ccw


# ----------------------------------------------------------------------------- exact references

def F(p):
    return (Fraction(float(p[0])), Fraction(float(p[1])))


def f_orient(a, b, c):
    v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return (v > 0) - (v < 0)


def f_on_closed(a, b, c):
    """c on the closed segment ab (exact)."""
    return (f_orient(a, b, c) == 0 and min(a[0], b[0]) <= c[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= c[1] <= max(a[1], b[1]))


def f_meet(p, q, a, b):
    """Segments pq and ab share a point other than a common endpoint (exact, by cases)."""
    shared = {p, q} & {a, b}
    if len(shared) == 2:
        return True                              # the same segment
    if len(shared) == 1:
        s = shared.pop()
        u = q if p == s else p                   # the other end of pq
        v = b if a == s else a                   # the other end of ab
        return f_on_closed(s, u, v) or f_on_closed(s, v, u)   # collinear overlap
    o1, o2, o3, o4 = f_orient(p, q, a), f_orient(p, q, b), f_orient(a, b, p), f_orient(a, b, q)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    return (f_on_closed(p, q, a) or f_on_closed(p, q, b) or f_on_closed(a, b, p)
            or f_on_closed(a, b, q))


def slow_greedy(P):
    """The greedy triangulation by its definition: every pair, shortest first (float64
    dx*dx + dy*dy, ties by (i, j)), kept unless it meets a kept edge (exact)."""
    n = len(P)
    Fp = [F(p) for p in P]
    pairs = []
    for i in range(n):
        for j in range(i + 1, n):
            dx = float(P[j, 0]) - float(P[i, 0])
            dy = float(P[j, 1]) - float(P[i, 1])
            pairs.append((dx * dx + dy * dy, i, j))
    pairs.sort()
    kept = []
    for _, i, j in pairs:
        if not any(f_meet(Fp[i], Fp[j], Fp[a], Fp[b]) for a, b in kept):
            kept.append((i, j))
    return sorted(kept)


def f_point_in_polygon(V, x):
    """x strictly inside the polygon V (list of Fraction points), even-odd rule; x must
    not be on the boundary."""
    inside = False
    n = len(V)
    for k in range(n):
        a, b = V[k], V[(k + 1) % n]
        if (a[1] > x[1]) != (b[1] > x[1]):
            xi = a[0] + (x[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if xi > x[0]:
                inside = not inside
    return inside


def all_polygon_triangulations(V):
    """Every triangulation of the simple polygon V (vertices in order), as lists of
    triangles, by the recursion on the triangle over edge (0, n-1).  A diagonal is valid
    when it meets no polygon edge away from its ends and its midpoint is inside."""
    n = len(V)
    Fv = [F(p) for p in V]

    def valid(i, j):
        if abs(i - j) in (1, n - 1):
            return True
        if any(f_meet(Fv[i], Fv[j], Fv[k], Fv[(k + 1) % n]) for k in range(n)):
            return False
        mid = ((Fv[i][0] + Fv[j][0]) / 2, (Fv[i][1] + Fv[j][1]) / 2)
        return f_point_in_polygon(Fv, mid)

    ok = {(i, j): valid(i, j) for i in range(n) for j in range(i + 1, n)}
    memo = {}

    def tri(i, j):
        if j - i < 2:
            return [[]]
        if (i, j) in memo:
            return memo[(i, j)]
        out = []
        for k in range(i + 1, j):
            if ok[(i, k)] and ok[(k, j)] and f_orient(Fv[i], Fv[k], Fv[j]) != 0:
                for left in tri(i, k):
                    for right in tri(k, j):
                        out.append(left + right + [(i, k, j)])
        memo[(i, j)] = out
        return out

    return tri(0, n - 1)


def triangulation_weight(V, tris):
    edges = set()
    for a, b, c in tris:
        for u, v in ((a, b), (b, c), (a, c)):
            edges.add((min(u, v), max(u, v)))
    return sum(math.dist(V[u], V[v]) for u, v in edges)


def edge_set(T):
    e = set()
    for a, b, c in np.asarray(T).tolist():
        for u, v in ((a, b), (b, c), (a, c)):
            e.add((min(u, v), max(u, v)))
    return e


def catalan(k):
    return math.comb(2 * k, k) // (k + 1)


def convex_polygon(n, rng):
    """A random strictly convex polygon: sorted angles on an ellipse, CCW."""
    a = np.sort(rng.uniform(0, 2 * np.pi, n))
    return np.stack([2 * np.cos(a), np.sin(a)], axis=1)


def star_polygon(n, rng):
    """A random simple (star-shaped) polygon, usually not convex, CCW."""
    a = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(0.3, 1.0, n)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


# ----------------------------------------------------------------------------- predicates

def test_orient_and_incircle_match_rationals_on_degenerate_inputs():
    rng = np.random.default_rng(0)
    grid = rng.integers(0, 4, (60, 2)) / 4.0                    # many collinear / cocircular
    near = 0.1 + rng.integers(-2, 3, (60, 2)) * 2.0 ** -52       # differences near rounding
    a = 2 * np.pi * np.arange(60) / 60
    circle = np.stack([np.cos(a), np.sin(a)], 1)                 # rounded cocircular
    for P in (grid, near, circle, 1e200 * grid, 1e-200 * grid):
        G = _Geom(P)
        idx = rng.integers(0, len(P), (400, 4))
        got = G.orient(idx[:, 0], idx[:, 1], idx[:, 2])
        want = [f_orient(F(P[i]), F(P[j]), F(P[k])) for i, j, k in idx[:, :3]]
        np.testing.assert_array_equal(got, want)
        assert [G.orient1(*map(int, r[:3])) for r in idx] == want
        got_c = G.incircle(idx[:, 0], idx[:, 1], idx[:, 2], idx[:, 3])
        want_c = []
        for r in idx:
            pa, pb, pc, pd = (F(P[i]) for i in r)
            m = [[p[0] - pd[0], p[1] - pd[1]] for p in (pa, pb, pc)]
            lift = [x * x + y * y for x, y in m]
            v = (lift[0] * (m[1][0] * m[2][1] - m[2][0] * m[1][1])
                 + lift[1] * (m[2][0] * m[0][1] - m[0][0] * m[2][1])
                 + lift[2] * (m[0][0] * m[1][1] - m[1][0] * m[0][1]))
            want_c.append((v > 0) - (v < 0))
        np.testing.assert_array_equal(got_c, want_c)
    assert (np.asarray(want) == 0).any() and (np.asarray(want_c) == 0).any()


@given(st.lists(st.tuples(st.integers(0, 4), st.integers(0, 4)), min_size=4, max_size=4))
def test_conflict_matches_case_analysis(pts):
    P = np.array(pts, dtype=float) / 4
    # distinct endpoints within each segment (segments are between distinct points)
    if pts[0] == pts[1] or pts[2] == pts[3]:
        return
    # the index model: equal coordinates are the same point
    ids = {}
    idx = [ids.setdefault(p, len(ids)) for p in pts]
    Q = np.array(list(ids), dtype=float) / 4
    G = _Geom(Q)
    got = bool(_conflict(G, idx[0], idx[1], idx[2], idx[3]))
    Fp = [F(p) for p in P]
    assert got == f_meet(Fp[0], Fp[1], Fp[2], Fp[3])


# ----------------------------------------------------------------------------- Delaunay

DELAUNAY_SETS = [("uniform", 400), ("clustered", 400), ("grid_corners", 400), ("root_faces", 400),
                 ("cocircular", 400), ("tiny_separation", 1000), ("huge", 400), ("tiny", 400),
                 ("mixed_scales", 600), ("offset_far", 400)]


def is_exactly_delaunay(tri):
    G = _Geom(tri.points)
    T = tri.triangles
    return _illegal_edges(G, T, _neighbours(T, len(tri.points)))[0].size == 0


@pytest.mark.parametrize("name,n", DELAUNAY_SETS)
def test_delaunay_valid_and_exactly_delaunay(name, n):
    P = datasets.make(name, n, 2, seed=2)
    before = P.copy()
    tri = delaunay(P)
    np.testing.assert_array_equal(P, before)
    assert isinstance(tri, PlanarTriangulation)
    assert check(tri, P) == []
    assert tri.n_steiner == 0 and tri.stats["steiner"] == 0 and tri.stats["n"] == len(P)
    on_boundary = len(np.unique(_boundary_vertices(tri)))
    assert len(convex_hull_ccw(P)) <= on_boundary
    assert len(tri.triangles) == 2 * len(P) - 2 - on_boundary
    assert is_exactly_delaunay(tri)


def _boundary_vertices(tri):
    N = _neighbours(tri.triangles, len(tri.points))
    t, k = np.nonzero(N < 0)
    T = tri.triangles
    return np.concatenate([T[t, (k + 1) % 3], T[t, (k + 2) % 3]])


def test_delaunay_repairs_are_exercised():
    """Qhull folds on pairs 1e-12 apart and drops points of a 1e-7 cluster; both are
    repaired exactly (thinning + insertion; insertion), and rounded cocircular points
    get flips."""
    tri = delaunay(datasets.make("tiny_separation", 1000, 2, seed=0))
    assert tri.stats["thinned"] > 0 and tri.stats["qhull_dropped"] > 0
    tri = delaunay(datasets.make("mixed_scales", 600, 2, seed=2))
    assert tri.stats["qhull_dropped"] > 100
    tri = delaunay(datasets.make("cocircular", 400, 2))
    assert tri.stats["flips"] > 0


@pytest.mark.parametrize("P", [
    # two of three points one ulp apart: thinning leaves two points, Qhull has nothing to do
    [[0.6369616873214543, 0.2697867137638703], [0.04097352393619469, 0.016527635528529094],
     [0.04097352393619468, 0.01652763552852909]],
    # collinear points and one a relative 1e-300 off their line: the thinned set is flat
    [[0.0, 0.0], [0.25, 0.0], [0.5, 0.0], [0.75, 0.0], [1.0, 0.0], [1.0, 1e-300]],
], ids=["ulp-pair", "flat-after-thinning"])
def test_delaunay_when_qhull_folds_on_every_thinning(P):
    """When Qhull folds on every thinned subset, the exact incremental algorithm starts
    from the fan of the exact hull: a valid, exactly Delaunay result, never an error."""
    P = np.array(P)
    tri = delaunay(P)
    assert tri.stats["thinned"] == 1.0
    assert check(tri, P) == []
    assert is_exactly_delaunay(tri)
    assert len(tri.triangles) == 2 * len(P) - 2 - len(np.unique(_boundary_vertices(tri)))


@pytest.mark.parametrize("build", [delaunay, greedy])
def test_baselines_refuse_a_diameter_beyond_float64(build):
    """Edge lengths of points spanning more than float64's range have no value: a
    ValueError naming the extreme rows, not a result with infinite lengths."""
    P = np.array([[1.1303455515035723e+308, 1.5718848524359058e+308], [340000000.0, 0.0], [510000000.0, 0.0]])
    with pytest.raises(ValueError, match="diameter .* overflows float64.*rows 0, 1"):
        build(P)
    Q = np.ldexp(P, -2)                       # the same shape, a quarter the size: fine
    assert check(build(Q), Q) == []
    # a triangle near float64's largest values: its covered volume is judged in range
    R = np.array([[1.63388658e+307, 1.22327589e+308], [1.42367877e+308, 1.04097833e+308],
                  [1.23062908e+308, 7.36975599e+307]])
    assert check(build(R), R) == []


def test_delaunay_equals_scipy_when_nothing_needs_repair():
    P = datasets.make("uniform", 500, 2, seed=7)
    tri = delaunay(P)
    assert tri.stats["qhull_dropped"] == tri.stats["flips"] == tri.stats["degenerate_removed"] == 0
    assert edge_set(tri.triangles) == edge_set(Delaunay(P).simplices)


def test_exact_insertion_inside_on_edges_and_outside():
    """The repair engine alone: insert points into a Delaunay triangulation of a subset
    -- inside triangles, on edges (grid points) and outside the current hull -- and get
    the Delaunay triangulation of all points (unique for these inputs)."""
    rng = np.random.default_rng(3)
    P = rng.random((200, 2))
    hull_first = set(convex_hull_ccw(P[:150]).tolist())
    T = Delaunay(P[:150]).simplices
    G = _Geom(P)
    T = np.where((G.orient(T[:, 0], T[:, 1], T[:, 2]) > 0)[:, None], T, T[:, [0, 2, 1]])
    mesh = _Mesh(G, T)
    outside = 0
    for p in range(150, 200):
        outside += mesh.locate(p, 0) < 0
        mesh.insert(p, 0)
    assert outside > 0
    tri = PlanarTriangulation(P, mesh.triangles(), len(P), domain=ConvexPolygon(P[convex_hull_ccw(P)]))
    assert check(tri, P) == []
    assert edge_set(tri.triangles) == edge_set(Delaunay(P).simplices)
    assert hull_first                                        # (the subset had a hull)
    # points on edges: a 4 x 4 grid, then the 9 cell centres and 24 edge midpoints
    g = np.stack(np.meshgrid(np.arange(4.0), np.arange(4.0)), -1).reshape(-1, 2)
    mids = np.concatenate([np.stack(np.meshgrid(np.arange(3) + 0.5, np.arange(3) + 0.5), -1).reshape(-1, 2),
                           np.stack(np.meshgrid(np.arange(3) + 0.5, np.arange(4.0)), -1).reshape(-1, 2),
                           np.stack(np.meshgrid(np.arange(4.0), np.arange(3) + 0.5), -1).reshape(-1, 2)])
    Q = np.concatenate([g, mids])
    G = _Geom(Q)
    T = Delaunay(g).simplices
    T = np.where((G.orient(T[:, 0], T[:, 1], T[:, 2]) > 0)[:, None], T, T[:, [0, 2, 1]])
    mesh = _Mesh(G, T)
    for p in range(len(g), len(Q)):
        mesh.insert(p, 0)
    tri = PlanarTriangulation(Q, mesh.triangles(), len(Q), domain=ConvexPolygon(g[[0, 3, 15, 12]]))
    assert check(tri, Q) == []
    assert is_exactly_delaunay(tri)


def test_delaunay_rejects_bad_input():
    with pytest.raises(ValueError, match="collinear"):
        delaunay([[0, 0], [1, 1], [2, 2], [3, 3]])
    with pytest.raises(ValueError, match="non-finite"):
        delaunay([[0, 0], [1, 0], [np.nan, 1]])
    with pytest.raises(ValueError, match="duplicate points: rows 0 and 3"):
        delaunay([[0, 0], [1, 0], [0, 1], [0, 0]])
    with pytest.raises(ValueError, match="2-dimensional"):
        delaunay(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="at least 3"):
        delaunay([[0, 0], [1, 0]])


def test_remove_degenerate_triangle():
    """A zero-area triangle (a, m, b collinear) is flipped away; on the hull it is dropped."""
    a, b, m, d, e = (0, 0), (2, 0), (1, 0), (1, 1), (1, -1)
    P = np.array([a, b, m, d, e], dtype=float)
    A, B, M, D, E = range(5)
    T = np.array([[A, B, D], [B, A, M], [M, A, E], [B, M, E]])
    G = _Geom(P)
    mesh = _Mesh(G, T)
    assert G.orient1(B, A, M) == 0
    mesh.legalize(mesh.remove_degenerate(1), general=True)
    tri = PlanarTriangulation(P, mesh.triangles(), 5, domain=ConvexPolygon(P[[A, E, B, D]]))
    assert check(tri, P) == []
    # on the hull: the flat triangle (b, a, m) with nothing across (a, b)
    T2 = np.array([[B, A, M], [M, A, E], [B, M, E]])
    P2 = P.copy()
    P2[D] = (5, 5)                              # unused here
    mesh = _Mesh(_Geom(P2), T2)
    assert mesh.remove_degenerate(0) == []
    T3 = mesh.triangles()
    assert len(T3) == 2
    tri = PlanarTriangulation(P2[[0, 1, 2, 4]], np.searchsorted([0, 1, 2, 4], T3), 4,
                              domain=ConvexPolygon(P2[[A, E, B]]))
    assert check(tri) == []


# ----------------------------------------------------------------------------- greedy

def greedy_sets():
    rng = np.random.default_rng(11)
    g = np.stack(np.meshgrid(np.arange(5), np.arange(5)), -1).reshape(-1, 2) / 4.0
    a = 2 * np.pi * np.arange(12) / 12
    circ = np.concatenate([np.stack([np.cos(a), np.sin(a)], 1), [[0.0, 0.0]]])
    col = np.concatenate([np.stack([np.arange(6) / 5, np.zeros(6)], 1),
                          np.stack([np.arange(6) / 5, np.arange(6) / 5], 1)[1:],
                          rng.random((8, 2))])
    return {
        "uniform": rng.random((30, 2)),
        "grid": g,                                           # ties and collinear points
        "circle+centre": circ,
        "collinear_rows": col,
        "root_faces": datasets.make("root_faces", 20, 2, seed=4),
        "clustered": datasets.make("clustered", 30, 2, seed=5),
    }


@pytest.mark.parametrize("name", list(greedy_sets()))
def test_greedy_equals_slow_definition(name):
    P = greedy_sets()[name]
    before = P.copy()
    tri, edges = greedy(P, return_edges=True)
    np.testing.assert_array_equal(P, before)
    want = slow_greedy(P)
    assert sorted(map(tuple, edges.tolist())) == want
    assert edge_set(tri.triangles) == set(want)
    assert check(tri, P) == []


@given(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=3, max_size=14, unique=True))
def test_greedy_property_small_integer_points(pts):
    # dyadic coordinates: collinear triples stay exactly collinear (with /6 they become
    # slivers 1e-17 wide, which the tolerance-based ConvexPolygon domain cannot judge)
    P = np.array(pts, dtype=float) / 8
    if len(convex_hull_ccw(P)) < 3:
        with pytest.raises(ValueError, match="collinear"):
            greedy(P)
        return
    tri, edges = greedy(P, return_edges=True)
    assert sorted(map(tuple, edges.tolist())) == slow_greedy(P)
    assert check(tri, P) == []


def test_greedy_faces_when_float_angles_misorder_edges():
    """At the origin, the directions to (X, X+1) and (X+1, X+2), X = 2^52, have equal
    float atan2 although the second is clockwise of the first: the rotation system is
    repaired by the exact orientation and the faces come out right."""
    X = 2.0 ** 52
    P = np.array([[0, 0], [X, X + 1], [X + 1, X + 2], [-X, 0.0], [0, -X]])
    assert np.arctan2(P[1, 1], P[1, 0]) == np.arctan2(P[2, 1], P[2, 0])
    assert _Geom(P).orient1(0, 1, 2) < 0
    tri, edges = greedy(P, return_edges=True)
    assert sorted(map(tuple, edges.tolist())) == slow_greedy(P)
    assert check(tri, P) == []


def test_greedy_valid_on_catalogue_and_counts():
    for name in ("uniform", "grid_corners", "cocircular", "clustered", "tiny_separation", "huge"):
        P = datasets.make(name, 300, 2, seed=1)
        tri, edges = greedy(P, return_edges=True)
        assert check(tri, P) == [], name
        hb = len(_boundary_vertices(tri)) // 2          # boundary edges = boundary points
        assert len(edges) == 3 * len(P) - 3 - hb
        assert len(tri.triangles) == 2 * len(P) - 2 - hb
        assert tri.stats["variant"] == "greedy" and tri.stats["steiner"] == 0


def test_greedy_is_not_longer_than_needed_against_delaunay():
    """Not a theorem, a sanity figure: on uniform points the greedy triangulation is
    known to be shorter than the Delaunay triangulation (both within a small factor
    of the MWT); measured here on 1000 points."""
    P = datasets.make("uniform", 1000, 2, seed=3)
    g, d = greedy(P), delaunay(P)
    assert g.total_edge_length < d.total_edge_length


def test_greedy_rejects_bad_input():
    with pytest.raises(ValueError, match="collinear"):
        greedy([[0, 0], [1, 0], [2, 0]])
    with pytest.raises(ValueError, match="duplicate"):
        greedy([[0, 0], [1, 0], [0, 1], [1, 0]])


# ----------------------------------------------------------------------------- mwt_polygon

def _assert_mwt_matches_enumeration(V, count=None):
    tris = all_polygon_triangulations(V)
    assert tris, "the enumeration found no triangulation"
    if count is not None:
        assert len(tris) == count
    best = min(triangulation_weight(V, t) for t in tris)
    tri = mwt_polygon(V)
    np.testing.assert_allclose(tri.stats["weight"], best, rtol=1e-12)
    np.testing.assert_allclose(tri.total_edge_length, best, rtol=1e-12)
    assert len(tri.triangles) == len(V) - 2
    assert check(tri, V) == []
    # the chosen triangulation is one of the enumerated ones
    assert edge_set(tri.triangles) in [edge_set(t) for t in tris]
    return tri


@pytest.mark.parametrize("n", range(3, 10))
def test_mwt_convex_equals_enumeration(n):
    rng = np.random.default_rng(n)
    for _ in range(3):
        V = convex_polygon(n, rng)
        tri = _assert_mwt_matches_enumeration(V, count=catalan(n - 2))
        assert tri.stats["convex"] and isinstance(tri.domain, ConvexPolygon)


@pytest.mark.parametrize("n", range(4, 10))
def test_mwt_nonconvex_equals_enumeration(n):
    rng = np.random.default_rng(100 + n)
    seen_nonconvex = False
    for _ in range(4):
        V = star_polygon(n, rng)
        tri = _assert_mwt_matches_enumeration(V)
        seen_nonconvex |= not tri.stats["convex"]
        if not tri.stats["convex"]:
            assert isinstance(tri.domain, SimplePolygon)
    assert seen_nonconvex


HANDMADE = {
    # convex with collinear vertices on its sides
    "square_with_midpoints": [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]],
    "triangle_with_side_points": [[0, 0], [1, 0], [2, 0], [3, 0], [1.5, 2]],
    # non-convex, with diagonals that would pass through a vertex or along an edge
    "L_with_midpoints": [[0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2], [0, 1]],
    "U_shape": [[0, 0], [3, 0], [3, 2], [2, 2], [2, 1], [1, 1], [1, 2], [0, 2]],
    "aligned_reflex": [[0, 0], [4, 0], [4, 1], [3, 1], [3, 2], [1, 2], [1, 1], [0, 1]],
    "comb": [[0, 0], [5, 0], [5, 2], [4, 2], [4, 1], [3, 1], [3, 2], [2, 2], [2, 1]],
}


@pytest.mark.parametrize("name", list(HANDMADE))
def test_mwt_handmade_equals_enumeration(name):
    V = np.array(HANDMADE[name], dtype=float)
    _assert_mwt_matches_enumeration(V)
    # either orientation, and a cyclic shift, give the same weight
    w = mwt_polygon(V).stats["weight"]
    np.testing.assert_allclose(mwt_polygon(V[::-1]).stats["weight"], w, rtol=1e-12)
    np.testing.assert_allclose(mwt_polygon(np.roll(V, 3, axis=0)).stats["weight"], w, rtol=1e-12)


def test_mwt_clockwise_input_keeps_rows_and_is_valid():
    V = star_polygon(9, np.random.default_rng(5))[::-1].copy()
    before = V.copy()
    tri = mwt_polygon(V)
    np.testing.assert_array_equal(V, before)
    np.testing.assert_array_equal(tri.points, V)
    assert check(tri, V) == []


def test_mwt_large_convex_is_valid_and_below_ring_and_fan():
    n = 300
    a = 2 * np.pi * np.arange(n) / n
    V = np.stack([np.cos(a), np.sin(a)], 1)
    tri = mwt_polygon(V)
    assert check(tri, V) == []
    fan = np.hypot(*(V[2:-1] - V[0]).T).sum() + np.hypot(*(np.roll(V, -1, 0) - V).T).sum()
    assert tri.stats["weight"] <= ring(V).stats["weight"] + 1e-9
    assert tri.stats["weight"] < fan


def test_mwt_rejects_bad_polygons():
    with pytest.raises(ValueError, match="not simple.*edge 0-1 and edge 2-3"):
        mwt_polygon([[0, 0], [1, 1], [1, 0], [0, 1]])
    with pytest.raises(ValueError, match="not simple"):         # a spike folding back
        mwt_polygon([[0, 0], [2, 0], [2, 2], [1, 1], [3, 3], [0, 2]])
    with pytest.raises(ValueError, match="not simple"):         # a vertex on another edge
        mwt_polygon([[0, 0], [2, 0], [2, 2], [1, 0], [0, 2]])
    with pytest.raises(ValueError, match="at least 3"):
        mwt_polygon([[0, 0], [1, 0]])
    with pytest.raises(ValueError, match="duplicate"):
        mwt_polygon([[0, 0], [1, 0], [1, 1], [1, 0]])


def test_simple_polygon_domain_catches_defects():
    V = np.array(HANDMADE["L_with_midpoints"], dtype=float)
    tri = mwt_polygon(V)
    assert isinstance(tri.domain, SimplePolygon) and check(tri) == []
    dom = tri.domain
    np.testing.assert_allclose(dom.volume * dom.scale ** 2, 3.0)
    np.testing.assert_allclose(dom.boundary_measure * dom.scale, 8.0)
    # a triangle across the notch (outside the L) and a missing triangle are caught
    T = tri.triangles
    bad = PlanarTriangulation(V, np.concatenate([T, [[3, 5, 4]]]), len(V), domain=dom)
    assert check(bad) != []
    short = PlanarTriangulation(V, T[1:], len(V), domain=dom)
    assert "volume" in defect_codes(check(short))


# ----------------------------------------------------------------------------- ring

@pytest.mark.parametrize("n", [3, 4, 5, 6, 7, 8, 9, 16, 17, 31, 64, 100])
def test_ring_valid_and_not_below_mwt(n):
    rng = np.random.default_rng(n)
    for V in (convex_polygon(n, rng), datasets.make("cocircular", n, 2)):
        r = ring(V)
        assert check(r, V) == []
        assert len(r.triangles) == n - 2
        m = mwt_polygon(V)
        assert r.stats["weight"] >= m.stats["weight"] * (1 - 1e-12)
        np.testing.assert_allclose(r.stats["weight"], r.total_edge_length)
        assert r.stats["rounds"] == max(1, math.ceil(math.log2(n)) - 1)


def test_ring_rule_on_an_octagon():
    """Round 1 cuts (0,1,2), (2,3,4), (4,5,6), (6,7,0); round 2 the square 0,2,4,6."""
    a = 2 * np.pi * np.arange(8) / 8
    r = ring(np.stack([np.cos(a), np.sin(a)], 1))
    want = {(0, 1, 2), (2, 3, 4), (4, 5, 6), (0, 6, 7), (0, 2, 4), (0, 4, 6)}
    assert {tuple(sorted(t)) for t in r.triangles.tolist()} == want


def test_ring_ratio_on_circles():
    """Measured ring / MWT on regular n-gons (a regression guard, not a theorem): 1 up to
    rounding for n a power of two, at most ~1.02 otherwise for n = 8 .. 1000."""
    ratios = {}
    for n in (8, 12, 50, 64, 100, 200, 256, 500, 1000):
        a = 2 * np.pi * np.arange(n) / n
        V = np.stack([np.cos(a), np.sin(a)], 1)
        ratios[n] = ring(V).stats["weight"] / mwt_polygon(V).stats["weight"]
    assert all(r >= 1 - 1e-12 for r in ratios.values())
    assert all(abs(ratios[n] - 1) < 1e-12 for n in (8, 64, 256))
    assert max(ratios.values()) < 1.05, ratios


def test_ring_rejects_non_convex_and_collinear():
    with pytest.raises(ValueError, match="not strictly convex at vertices 1, 4, 7$"):
        ring(HANDMADE["L_with_midpoints"])
    with pytest.raises(ValueError, match="not strictly convex at vertices 1, 3, 5, 7$"):
        ring(HANDMADE["square_with_midpoints"])
