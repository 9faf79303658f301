"""The paper's Section 4 constructions (planar/constructions.py): Theorems 6, 7, 8.

The exact MWTs are checked against an exhaustive search over all triangulations of
small point sets (Theorem 6's forced fan) and against closed forms (Theorem 8's flat
limit); the growth rates the theorems are about are measured by least-squares fits.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from ndtree import mst_length
from ndtree.check import check
from planar import ring
from planar.constructions import (theorem6, theorem6_mwt, theorem6_x, theorem7, theorem7_mwt, theorem8,
                                  theorem8_boundary_steiner, theorem8_mwt)
from planar.domain import convex_hull_ccw
from test_planar_baselines import F, edge_set, f_meet, f_on_closed


def brute_force_mwt(P):
    """Least total edge length over all triangulations of the point set P: sets of
    ``3n - 3 - h`` pairwise non-meeting edges (no edge through a point), by
    backtracking with a bound.  Exact meeting tests; exponential, for n <= 7."""
    n = len(P)
    Fp = [F(p) for p in P]
    hull = convex_hull_ccw(P).tolist()
    h = sum(any(f_on_closed(Fp[hull[k]], Fp[hull[(k + 1) % len(hull)]], Fp[r]) for k in range(len(hull)))
            for r in range(n))
    target = 3 * n - 3 - h
    edges = [(i, j) for i in range(n) for j in range(i + 1, n)
             if not any(r not in (i, j) and f_on_closed(Fp[i], Fp[j], Fp[r]) for r in range(n))]
    edges.sort(key=lambda e: math.dist(P[e[0]], P[e[1]]))
    length = [math.dist(P[i], P[j]) for i, j in edges]
    meet = [[f_meet(Fp[a], Fp[b], Fp[c], Fp[d]) for (c, d) in edges] for (a, b) in edges]
    best = [math.inf, None]

    def rec(i, chosen, w):
        if w >= best[0]:
            return
        if len(chosen) == target:
            best[0], best[1] = w, list(chosen)
            return
        if len(chosen) + len(edges) - i < target:
            return
        if all(not meet[i][c] for c in chosen):
            chosen.append(i)
            rec(i + 1, chosen, w + length[i])
            chosen.pop()
        rec(i + 1, chosen, w)

    rec(0, [], 0.0)
    return best[0], {edges[k] for k in best[1]}


# ----------------------------------------------------------------------------- Theorem 6

@pytest.mark.parametrize("n,x,y", [(3, 0.5, 1.0), (4, 0.5, 1.0), (5, 0.3, 1.0), (6, 1.0, 1.0),
                                   (7, theorem6_x(7), 1.0), (7, 0.2, 2.0)])
def test_theorem6_mwt_equals_exhaustive_search(n, x, y):
    P = theorem6(n, x, y)
    assert P.shape == (n, 2)
    tri = theorem6_mwt(P)
    assert check(tri, P) == []
    w, edges = brute_force_mwt(P)
    np.testing.assert_allclose(tri.stats["weight"], w, rtol=1e-12)
    assert edge_set(tri.triangles) == edges
    # the forced fan: every apex-chain edge is present
    assert {(0, k) for k in range(1, n)} <= edges


def test_theorem6_geometry():
    n, x, y = 40, 0.3, 2.0
    P = theorem6(n, x, y)
    h = math.sqrt(y * y - x * x / 4)
    np.testing.assert_array_equal(P[0], [0, 0])
    np.testing.assert_allclose(np.hypot(*P[[1, -1]].T), [y, y])          # long sides
    np.testing.assert_allclose(np.hypot(*(P[-1] - P[1])), x)             # short side
    assert list(convex_hull_ccw(P)) == [0, 1, n - 1]                      # the triangle
    assert np.all(P[2:-1, 0] < h)                                         # chain bows inward
    assert np.all(np.diff(P[1:, 1]) > 0)


def test_theorem6_mwt_grows_linearly():
    """Theorem 6: with x = y / log n the MWT has weight Omega(y n).  The fan alone has
    n - 1 edges of length in [h - sag, y]; the fit of MWT / y against n has slope ~1."""
    y = 1.0
    ns = np.array([8, 16, 32, 64, 128, 256])
    W = []
    for n in ns:
        x = theorem6_x(n, y)
        P = theorem6(n, x, y)
        tri = theorem6_mwt(P)
        assert check(tri, P) == []
        h = math.sqrt(y * y - x * x / 4)
        fan = tri.stats["fan_weight"]
        assert (n - 1) * (h - x / 4) <= fan <= (n - 1) * y
        assert tri.stats["weight"] >= fan
        W.append(tri.stats["weight"])
        # and the ratio to the hull perimeter, MWT / (2y + x), grows ~ n / 2
        assert tri.stats["weight"] / (2 * y + x) > 0.4 * n
    W = np.array(W)
    slope, icpt = np.polyfit(ns, W / y, 1)
    resid = W / y - (slope * ns + icpt)
    assert 0.95 < slope < 1.0 and np.abs(resid).max() < 0.5


def test_theorem6_rejects_bad_input():
    with pytest.raises(ValueError, match="x < 2 y"):
        theorem6(5, 2.0, 1.0)
    with pytest.raises(ValueError, match="sag"):
        theorem6(5, 0.5, 1.0, sag=0.5)
    with pytest.raises(ValueError, match="at least 3"):
        theorem6(2, 0.5)
    with pytest.raises(ValueError, match="integer"):
        theorem6(5.0, 0.5)
    with pytest.raises(ValueError, match="positive"):
        theorem6(5, -0.5)
    P = theorem6(8, 0.5)
    flat = P.copy()
    flat[2:-1, 0] = P[1, 0] + 0.01 * np.sin(np.arange(5))                  # not bowing inward
    with pytest.raises(ValueError, match="bow towards the apex|not seen from the apex"):
        theorem6_mwt(flat)
    with pytest.raises(ValueError, match="not seen from the apex"):
        theorem6_mwt(np.concatenate([P[:1], P[1:][::-1]]))


# ----------------------------------------------------------------------------- Theorem 7

def test_theorem7_points_and_mst():
    for n in (3, 4, 17, 100):
        P = theorem7(n)
        assert P.shape == (n, 2)
        np.testing.assert_allclose(np.hypot(*P.T), 1.0)
        assert len(convex_hull_ccw(P)) == n
        np.testing.assert_allclose(mst_length(P), (n - 1) * 2 * math.sin(math.pi / n), rtol=1e-12)


def test_theorem7_mwt_over_mst_grows_like_log_n():
    """Theorem 7 (MWST = Omega(log n) MST) for the MWT, which the MWST lower-bounds.
    Bounds that hold for any n: perimeter + (n - 3) shortest diagonals <= MWT <= ring
    heuristic.  Measured: the ratio grows by ~1 per doubling of n (fit over 64..1024)."""
    ns = [8, 16, 32, 64, 128, 256, 512, 1024]
    ratio = []
    for n in ns:
        tri = theorem7_mwt(n)
        P = theorem7(n)
        assert check(tri, P) == []
        assert tri.variant == "theorem7_mwt" and len(tri.triangles) == n - 2
        w = tri.stats["weight"]
        per = n * 2 * math.sin(math.pi / n)
        assert per + (n - 3) * 2 * math.sin(2 * math.pi / n) <= w * (1 + 1e-12)
        assert w <= ring(P).stats["weight"] * (1 + 1e-12)
        ratio.append(w / mst_length(P))
    ratio = np.array(ratio)
    assert np.all(np.diff(ratio) > 0)
    slope, _ = np.polyfit(np.log2(ns[3:]), ratio[3:], 1)
    assert 0.8 < slope < 1.2, ratio


# ----------------------------------------------------------------------------- Theorem 8

def F_min_external_path(m):
    """Least external path length of a binary tree with m leaves."""
    k = m.bit_length() - 1
    return m * k + 2 * (m - 2 ** k)


def test_theorem8_points():
    for n in (3, 10, 64):
        P = theorem8(n)
        assert P.shape == (n, 2)
        np.testing.assert_allclose(P[:, 0], np.arange(n) / (n - 1))
        assert P[0, 1] == 0 and P[-1, 1] == 0 and np.all(P[1:-1, 1] > 0)
        hull = convex_hull_ccw(P).tolist()
        assert len(hull) == n                                  # strictly convex
        i = hull.index(0)
        assert hull[(i + 1) % n] == n - 1                      # the unit interval is a hull edge
    assert theorem8(5, height=0.25)[2, 1] == 0.25


def test_theorem8_mwt_is_the_flat_recurrence_and_grows_like_log_n():
    """For a nearly flat chain every edge is at least its horizontal span, so
    MWT >= 1 + F(n-1)/(n-1) (F: least external path length), and the balanced
    triangulation exceeds that only by the heights; the fit over n = 16..512 has slope
    ~1 per doubling (the paper's Theta(log n))."""
    ns = [16, 32, 64, 128, 256, 512]
    W, S = [], []
    for n in ns:
        P = theorem8(n)
        tri = theorem8_mwt(P)
        assert check(tri, P) == []
        assert len(tri.triangles) == n - 2
        w = tri.stats["weight"]
        flat = 1 + F_min_external_path(n - 1) / (n - 1)
        assert flat <= w <= flat + 1e-3
        W.append(w)
        steiner = theorem8_boundary_steiner(P)
        S.append(steiner.total_edge_length)
    W, S = np.array(W), np.array(S)
    slope, icpt = np.polyfit(np.log2(ns), W, 1)
    resid = W - (slope * np.log2(ns) + icpt)
    assert 0.97 < slope < 1.05 and np.abs(resid).max() < 0.05
    # MWT / (boundary Steiner triangulation) grows too: Theorem 8's Omega(log n)
    assert np.all(np.diff(W / S) > 0.25)


@pytest.mark.parametrize("n", [3, 4, 16, 100, 512])
def test_theorem8_boundary_steiner(n):
    P = theorem8(n)
    tri = theorem8_boundary_steiner(P)
    assert check(tri, P) == []
    assert tri.n_steiner == n - 2 and len(tri.triangles) == 2 * n - 4
    np.testing.assert_array_equal(tri.points[n:, 1], 0.0)
    np.testing.assert_array_equal(tri.points[n:, 0], P[1:-1, 0])
    L = tri.total_edge_length
    # base + chain + diagonals ~ 1 + 1 + (1 - 2/(n-1)), plus verticals <= n * height
    if n >= 16:
        assert abs(L - 3) < 3.0 / n
    assert L < 3 + 1e-9 + n / n ** 2


def test_theorem8_rejects_bad_input():
    with pytest.raises(ValueError, match="not strictly convex"):
        theorem8(64, height=1e-322)                    # subnormal heights lose the curve
    with pytest.raises(ValueError, match="positive"):
        theorem8(10, height=0.0)
    with pytest.raises(ValueError, match="at least 3"):
        theorem8(2)
    P = theorem8(10)
    Q = P.copy()
    Q[-1, 1] = 1e-3
    with pytest.raises(ValueError, match="horizontal"):
        theorem8_boundary_steiner(Q)
    with pytest.raises(ValueError, match="increase"):
        theorem8_boundary_steiner(P[::-1])
    Q = P.copy()
    Q[4, 1] = 0.0
    with pytest.raises(ValueError, match="above the base"):
        theorem8_boundary_steiner(Q)
