"""Convex polygons (Section 4.3): Theorem 9's construction, the boundary-candidate MWT
dynamic program against exhaustive search, and the conjecture experiment."""
from __future__ import annotations

import math
from functools import lru_cache
from itertools import combinations

import numpy as np
import pytest

from ndtree.check import check
from ndtree.predicates import simplex_orientation
from planar.convex_polygon import (POLYGON_FAMILIES, conjecture_experiment, convex_polygon_sample,
                                   mwt_boundary_steiner, triangulate_convex_polygon)
from planar.domain import ConvexPolygon


# ----------------------------------------------------------------------------- helpers

def boundary_distance(V, Q):
    """Distance of each point of Q to the closed polygon boundary V (any orientation)."""
    A = V[:, None, :]
    B = np.roll(V, -1, axis=0)[:, None, :]
    AB = B - A
    t = np.clip(np.einsum("eqk,eqk->eq", Q[None] - A, np.broadcast_to(AB, (len(V), len(Q), 2)))
                / np.einsum("eqk,eqk->eq", AB, AB), 0, 1)
    foot = A + t[..., None] * AB
    return np.hypot(*(Q[None] - foot).transpose(2, 0, 1)).min(axis=0)


def assert_boundary_triangulation(tri, V, expect_variant=None):
    V = np.asarray(V, dtype=np.float64)
    assert check(tri, V) == []
    n = len(V)
    assert tri.n_input == n
    assert np.array_equal(tri.points[:n].view(np.uint64), V.view(np.uint64))
    assert tri.stats["steiner"] == tri.n_steiner == len(tri.points) - n
    if tri.n_steiner:
        mag = max(float(np.abs(V).max()), float(np.ptp(V, axis=0).max()))
        d = boundary_distance(V, tri.points[n:])
        assert d.max() <= 1e-13 * mag, d.max()
    assert np.all(simplex_orientation(tri.points[tri.triangles]) > 0)
    if expect_variant:
        assert tri.variant == expect_variant


def ccw_signed_area(V):
    return 0.5 * float(np.sum(V[:, 0] * np.roll(V[:, 1], -1) - V[:, 1] * np.roll(V[:, 0], -1)))


# a named catalogue: family generators and awkward cases
def catalogue():
    rng = np.random.default_rng(20240607)
    out = {}
    for fam in POLYGON_FAMILIES:
        for n in (3, 4, 5, 7, 16, 61):
            out[f"{fam}-{n}"] = convex_polygon_sample(fam, n, rng)
    base = convex_polygon_sample("circle", 40, rng)
    out["clockwise"] = base[::-1].copy()
    out["huge-offset"] = base * 1e6 + np.array([3e12, -7e11])
    out["huge"] = base * 1e150
    out["tiny"] = base * 1e-150 + 1e-149
    out["thin"] = base * np.array([1.0, 1e-7])
    rot = np.array([[0.6, 0.8], [-0.8, 0.6]])
    out["thin-rotated"] = (base * np.array([1.0, 1e-7])) @ rot
    out["square"] = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    out["rectangle-8x1"] = np.array([[0.0, 0.0], [8.0, 0.0], [8.0, 1.0], [0.0, 1.0]])
    out["axis-diamond"] = np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    out["regular-256"] = convex_polygon_sample("regular", 256)
    out["close-pair"] = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0 - 1e-9, 1.0 + 1e-9], [0.0, 1.0]])
    ang = np.sort(np.concatenate([rng.uniform(0, 1e-6, 5), rng.uniform(0, 2 * np.pi, 10)]))
    out["clustered-circle"] = np.column_stack([np.cos(ang), np.sin(ang)])
    # weakly convex: straight (collinear) input vertices, exact integers
    out["square-collinear"] = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]], float)
    out["strip-collinear"] = np.array([[x, 0] for x in range(6)] + [[x, 1] for x in range(5, -1, -1)], float)
    side = np.arange(30)
    out["square-30-per-side"] = np.concatenate([np.column_stack([side, 0 * side]),
                                                np.column_stack([0 * side + 30, side]),
                                                np.column_stack([30 - side, 0 * side + 30]),
                                                np.column_stack([0 * side, 30 - side])]).astype(float)
    return out


CATALOGUE = catalogue()


# ----------------------------------------------------------------------------- Theorem 9

@pytest.mark.parametrize("name", sorted(CATALOGUE))
def test_theorem9_valid_on_catalogue(name):
    V = CATALOGUE[name]
    tri = triangulate_convex_polygon(V)
    assert_boundary_triangulation(tri, V, "theorem9")
    assert tri.stats["weight"] == pytest.approx(tri.total_edge_length)
    assert tri.domain.volume > 0


def test_theorem9_domain_is_the_polygon():
    V = CATALOGUE["clockwise"]
    tri = triangulate_convex_polygon(V)
    assert check(tri, V, domain=ConvexPolygon(V[::-1])) == []
    P = tri.points[tri.triangles]
    tri_area = 0.5 * ((P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1])
                      - (P[:, 1, 1] - P[:, 0, 1]) * (P[:, 2, 0] - P[:, 0, 0]))
    assert np.all(tri_area > 0)
    assert tri_area.sum() == pytest.approx(abs(ccw_signed_area(V)), rel=1e-12)


def test_theorem9_root_row_follows_section3():
    # a 16 x 1 rectangle rotated: the diameter is its diagonal; width/height decides k
    for n, (w, h) in enumerate([(16.0, 1.0), (3.0, 1.0), (1.0, 1.0), (64.0, 0.5)]):
        V = np.array([[0, 0], [w, 0], [w, h], [0, h]])
        tri = triangulate_convex_polygon(V)
        assert_boundary_triangulation(tri, V)
        # rotated frame: the diagonal is horizontal, the height is the rectangle's
        # extent perpendicular to it: 2 w h / d
        d = math.hypot(w, h)
        H = 2 * w * h / d
        k = 0
        while k < 2 and d / 2 ** (k + 1) > H:            # n = 4 caps the row at 4 squares
            k += 1
        assert tri.stats["root_level"] == k
        assert tri.stats["root_squares"] == 2 ** k
    V = convex_polygon_sample("theorem8", 100, 3)         # flat: the cap n applies
    tri = triangulate_convex_polygon(V)
    assert tri.stats["root_squares"] == 64
    assert set(tri.stats["diameter"]) == {0, 1}           # the unit interval


def test_theorem9_every_input_vertex_and_steiner_points_only_on_boundary():
    rng = np.random.default_rng(7)
    for trial in range(40):
        fam = POLYGON_FAMILIES[trial % len(POLYGON_FAMILIES)]
        n = int(rng.integers(3, 80))
        V = convex_polygon_sample(fam, n, rng)
        A = rng.normal(size=(2, 2))
        if np.linalg.det(A) < 0:
            A[:, 0] *= -1
        V = V @ A.T * 10.0 ** rng.uniform(-3, 3) + rng.normal(size=2) * 10.0 ** rng.uniform(-3, 3)
        if rng.random() < 0.5:
            V = V[::-1].copy()
        tri = triangulate_convex_polygon(V)
        assert_boundary_triangulation(tri, V)
        assert np.isin(np.arange(n), tri.triangles).all()


def test_theorem9_robust_on_clustered_and_flat_polygons():
    # clusters of vertices 1e-10 .. 1e-3 rad apart on thin rotated ellipses: boundaries so
    # flat that Steiner points an ulp off their edge reverse thin triangles, which the
    # construction repairs by dropping them (stats["dropped"])
    rng = np.random.default_rng(2)
    repaired = 0
    for _ in range(120):
        ang = [rng.uniform(0, 2 * np.pi, rng.integers(3, 12))]
        for _c in range(rng.integers(1, 4)):
            ang.append(rng.uniform(0, 2 * np.pi) + rng.uniform(0, 10.0 ** rng.uniform(-10, -3),
                                                                rng.integers(2, 8)))
        ang = np.unique(np.mod(np.concatenate(ang), 2 * np.pi))
        V = np.column_stack([np.cos(ang), 10.0 ** rng.uniform(-3, 0) * np.sin(ang)])
        th = rng.uniform(0, 2 * np.pi)
        V = V @ np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
        try:
            tri = triangulate_convex_polygon(V)
        except ValueError:                       # rounding made the sample non-convex
            continue
        assert_boundary_triangulation(tri, V)
        repaired += tri.stats["dropped"] > 0
    assert repaired > 0


def test_theorem9_is_within_a_constant_of_the_boundary_optimum():
    rng = np.random.default_rng(11)
    ratios = []
    for fam in ("circle", "ellipse", "regular"):
        for n in (6, 12, 24, 48):
            V = convex_polygon_sample(fam, n, rng)
            w9 = triangulate_convex_polygon(V).total_edge_length
            wb = mwt_boundary_steiner(V, 3).stats["weight"]
            ratios.append(w9 / wb)
    ratios = np.array(ratios)
    # Theorem 9's Steiner points are not among the candidates, so < 1 would be possible
    # in principle; on these families the optimum with k = 3 is never beaten
    assert ratios.min() > 1.0, ratios
    assert ratios.max() < 2.0, ratios                # measured 1.2 .. 1.7


def test_theorem9_beats_mwt_on_theorem8_chains():
    # Theorem 8: the MWT grows like log n, boundary Steiner points keep the weight O(1)
    w9, w0 = [], []
    for n in (8, 32, 128, 512):
        V = convex_polygon_sample("theorem8", n, 5)
        w9.append(triangulate_convex_polygon(V).total_edge_length)
        w0.append(mwt_boundary_steiner(V, 0).stats["weight"])
    assert max(w9) < 5.5, w9                         # measured 3.6 .. 5.0 up to n = 30000
    assert np.all(np.diff(w0) > 0.8), w0             # ~ +1.3 per factor 4 of n
    assert w0[-1] > 1.8 * w9[-1]


@pytest.mark.parametrize("bad, match", [
    ([[0, 0], [2, 0], [1, 0.2], [1, 2]], r"reflex\) at vertices 2"),
    ([[0, 0], [1, 1], [1, 0], [0, 1]], r"reflex\) at vertices 1, 2"),
    ([[0, 0], [4, 0], [4, 4], [0, 4], [0, 2], [0, 6]], r"reverses direction .* at vertices 4, 5"),
    ([[0, 0], [1, 0], [2, 0]], r"collinear"),
    ([[0, 0], [1, 0], [1, 1], [1, 0]], r"duplicate points: rows 1 and 3"),
    ([[0, 0], [1, 0]], r"at least 3"),
    ([[0, 0], [1, np.nan], [0, 1]], r"non-finite"),
])
def test_rejects_non_convex_input(bad, match):
    for fn in (triangulate_convex_polygon, lambda V: mwt_boundary_steiner(V, 1)):
        with pytest.raises(ValueError, match=match):
            fn(np.array(bad, dtype=float))


def test_rejects_star_polygon():
    ang = 4 * np.pi * np.arange(5) / 5                      # pentagram: every turn is left
    star = np.column_stack([np.cos(ang), np.sin(ang)])
    with pytest.raises(ValueError, match="winds 2 times"):
        triangulate_convex_polygon(star)
    with pytest.raises(ValueError, match="winds 2 times"):
        mwt_boundary_steiner(star, 0)


# ----------------------------------------------------------------------------- boundary MWT: oracles

def _candidates(V, k):
    """Augmented CCW sequence: (points, edge-label sets, required) -- built independently
    of the module (plain A + t (B - A))."""
    n = len(V)
    pts, labels, req = [], [], []
    for i in range(n):
        A, B = V[i], V[(i + 1) % n]
        pts.append(A)
        labels.append({i, (i - 1) % n})
        req.append(True)
        for j in range(1, k + 1):
            pts.append(A + j / (k + 1) * (B - A))
            labels.append({i})
            req.append(False)
    return np.array(pts), labels, np.array(req)


def _all_triangulations(m):
    @lru_cache(maxsize=None)
    def rec(i, j):
        if j - i < 2:
            return [()]
        return [a + b + ((i, k, j),) for k in range(i + 1, j) for a in rec(i, k) for b in rec(k, j)]
    return rec(0, m - 1)


def exhaustive_boundary_mwt(V, k):
    """Every subset of candidates, every triangulation of the resulting polygon; a triangle
    with its three points on one polygon edge is degenerate.  Returns the least total
    edge length (boundary included)."""
    pts, labels, req = _candidates(np.asarray(V, float), k)
    opt = np.flatnonzero(~req)
    best = math.inf
    for r in range(len(opt) + 1):
        for chosen in combinations(opt.tolist(), r):
            use = np.sort(np.concatenate([np.flatnonzero(req), chosen]).astype(int))
            m = len(use)
            for tris in _all_triangulations(m):
                if any(labels[use[a]] & labels[use[b]] & labels[use[c]] for a, b, c in tris):
                    continue
                edges = {(min(x, y), max(x, y)) for a, b, c in tris for x, y in ((a, b), (b, c), (a, c))}
                w = sum(math.dist(pts[use[x]], pts[use[y]]) for x, y in edges)
                best = min(best, w)
    return best


def subset_dp_boundary_mwt(V, k):
    """Every subset of candidates; for each, the textbook O(m^3) polygon MWT recursion with
    zero-area triangles (decided exactly) forbidden.  Exact coordinates required."""
    pts, _, req = _candidates(np.asarray(V, float), k)
    opt = np.flatnonzero(~req)
    best = math.inf
    for r in range(len(opt) + 1):
        for chosen in combinations(opt.tolist(), r):
            use = np.sort(np.concatenate([np.flatnonzero(req), chosen]).astype(int))
            Q = pts[use]
            m = len(Q)
            ori = {}

            @lru_cache(maxsize=None)
            def cost(i, j):                     # pocket i..j, chord excluded
                if j - i < 2:
                    return 0.0
                out = math.inf
                for kk in range(i + 1, j):
                    if (i, kk, j) not in ori:
                        ori[(i, kk, j)] = int(simplex_orientation(Q[[i, kk, j]][None])[0])
                    if ori[(i, kk, j)] <= 0:
                        continue
                    out = min(out, cost(i, kk) + cost(kk, j) + math.dist(Q[i], Q[kk]) + math.dist(Q[kk], Q[j]))
                return out
            best = min(best, cost(0, m - 1) + math.dist(Q[0], Q[m - 1]))
    return best


def _random_convex(rng, n, scale=1.0):
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    return np.column_stack([np.cos(ang), rng.uniform(0.3, 1.0) * np.sin(ang)]) * scale


@pytest.mark.parametrize("n, k", [(3, 1), (3, 2), (4, 1), (5, 1), (4, 0), (6, 0), (8, 0)])
def test_boundary_mwt_matches_exhaustive_search(n, k):
    rng = np.random.default_rng(100 * n + k)
    for _ in range(4 if n * (k + 1) <= 8 else 2):
        V = _random_convex(rng, n)
        tri = mwt_boundary_steiner(V, k)
        assert_boundary_triangulation(tri, V, "mwt_boundary_steiner")
        ref = exhaustive_boundary_mwt(V, k)
        assert tri.stats["weight"] == pytest.approx(ref, rel=1e-12)
        assert tri.total_edge_length == pytest.approx(ref, rel=1e-12)


def test_boundary_mwt_matches_subset_dp_on_weakly_convex_integer_polygons():
    # midpoints and quarter points of small integers are exact, so the oracle decides
    # zero area exactly -- including straight input vertices
    polys = [np.array([[0, 0], [4, 0], [0, 4]], float),
             np.array([[0, 0], [2, 0], [4, 0], [4, 4], [0, 4]], float),
             np.array([[0, 0], [4, 0], [4, 2], [4, 4], [2, 4], [0, 4]], float),
             np.array([[0, 0], [8, 0], [12, 4], [4, 8]], float)]
    for V in polys:
        for k in (0, 1) if len(V) > 4 else (0, 1, 3):
            if len(V) * (k + 1) > 12:
                continue
            tri = mwt_boundary_steiner(V, k)
            assert_boundary_triangulation(tri, V)
            assert tri.stats["weight"] == pytest.approx(subset_dp_boundary_mwt(V, k), rel=1e-12)


def test_boundary_mwt_k0_is_the_polygon_mwt():
    rng = np.random.default_rng(3)
    for n in (3, 5, 7, 9):
        V = _random_convex(rng, n, scale=3.0)
        tri = mwt_boundary_steiner(V, 0)
        assert tri.n_steiner == 0
        assert_boundary_triangulation(tri, V)
        assert tri.stats["weight"] == pytest.approx(subset_dp_boundary_mwt(V, 0), rel=1e-12)


def test_boundary_mwt_k0_matches_baselines_mwt_polygon():
    baselines = pytest.importorskip("planar.baselines")
    if not hasattr(baselines, "mwt_polygon"):
        pytest.skip("planar.baselines.mwt_polygon not available")
    rng = np.random.default_rng(4)
    polys = [_random_convex(rng, n, scale=2.0) for n in (3, 6, 20, 60)]
    polys += [convex_polygon_sample("theorem8", 40, 1), convex_polygon_sample("regular", 30),
              CATALOGUE["square-collinear"], CATALOGUE["strip-collinear"], CATALOGUE["clockwise"]]
    for V in polys:
        ours = mwt_boundary_steiner(V, 0)
        ref = baselines.mwt_polygon(V)
        assert ours.stats["weight"] == pytest.approx(ref.total_edge_length, rel=1e-12)
        assert ours.total_edge_length == pytest.approx(ref.total_edge_length, rel=1e-12)


def test_boundary_mwt_weakly_decreasing_in_nested_k():
    rng = np.random.default_rng(9)
    for fam in ("ellipse", "theorem8", "circle"):
        V = convex_polygon_sample(fam, 9, rng)
        ws = [mwt_boundary_steiner(V, k).stats["weight"] for k in (0, 1, 3, 7, 15)]
        assert np.all(np.diff(ws) <= 1e-12 * ws[0]), ws
    # and the candidates really are nested: every Steiner point for k is one for 2k + 1
    V = convex_polygon_sample("theorem8", 7, 1)
    a = mwt_boundary_steiner(V, 5)
    from planar.convex_polygon.polygon import lerp as _lerp
    n = len(V)
    cand = {tuple(_lerp(V[i], V[(i + 1) % n], j / 12)) for i in range(n) for j in range(1, 12)}
    assert a.n_steiner > 0
    assert all(tuple(p) in cand for p in a.points[n:])


def test_boundary_mwt_theorem8_candidates_under_the_chain():
    # with one candidate under every raised point (k = n - 2 on the unit interval) the
    # weight is about 3 while the MWT (k = 0) grows like log n
    n = 24
    V = convex_polygon_sample("theorem8", n, 2)
    w_k = mwt_boundary_steiner(V, n - 2).stats["weight"]
    w_0 = mwt_boundary_steiner(V, 0).stats["weight"]
    assert 2.9 < w_k < 3.1
    assert w_0 > 1.5 * w_k


def test_boundary_mwt_uses_only_used_candidates_and_limits():
    V = convex_polygon_sample("ellipse", 12, 4)
    tri = mwt_boundary_steiner(V, 4)
    assert check(tri, V) == []                    # 'unused-steiner' would show up here
    assert tri.stats["candidates"] == 48
    with pytest.raises(ValueError, match="max_points"):
        mwt_boundary_steiner(V, 1000)
    with pytest.raises(ValueError, match="k must be"):
        mwt_boundary_steiner(V, -1)


# ----------------------------------------------------------------------------- experiment

def test_conjecture_experiment_small():
    rows = conjecture_experiment(n_polygons=2, sizes=(6, 10), k=2, seed=1)
    assert len(rows) == 2 * 2 * 3 + 2               # 'regular' gives one row per size
    keys = {"family", "n", "index", "k", "w_mwt", "w_boundary", "w_theorem9", "steiner_boundary",
            "steiner_theorem9", "boundary_over_mwt", "theorem9_over_boundary", "theorem9_over_mwt"}
    for r in rows:
        assert keys <= set(r)
        assert r["w_boundary"] <= r["w_mwt"] * (1 + 1e-12)
        assert r["boundary_over_mwt"] == pytest.approx(r["w_boundary"] / r["w_mwt"])
        V = convex_polygon_sample(r["family"], r["n"], 0)
        if r["family"] == "regular":             # deterministic: the perimeter bounds all three
            per = float(np.sum(np.hypot(*(np.roll(V, -1, axis=0) - V).T)))
            assert min(r["w_mwt"], r["w_boundary"], r["w_theorem9"]) >= per
        assert r["theorem9_over_boundary"] == pytest.approx(r["w_theorem9"] / r["w_boundary"])
    again = conjecture_experiment(n_polygons=2, sizes=(6, 10), k=2, seed=1)
    assert [r["w_theorem9"] for r in again] == [r["w_theorem9"] for r in rows]
