"""planar.improve: every result valid (the validator), the input points and the domain
kept, the angle bounds kept, the total length never longer, the input untouched and
the output deterministic -- over the catalogue, every planar builder, and each move
checked alone against brute force."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import planar
from ndtree.predicates import orient2d
from planar.local_moves.geometry import AngleBounds
from planar.local_moves.removal import ordered_links, removal_moves
from planar.local_moves.select import independent_vertices, non_conflicting
from planar.local_moves.star_mwt import polygon_mwt_batch
from planar.local_moves.topology import Topology
from planar.local_moves.vertex_moves import MoveContext, collapse_moves
from planar.result import pow2_scale, triangle_angles

from datasets import make

QUADTREE = ["basic", "aligned", "truncated"]


def _judge(tri, out, bounds=None, inserts=False):
    assert planar.check(out) == []
    n = tri.n_input
    assert out.n_input == n
    assert np.array_equal(out.points[:n].view(np.uint64), tri.points[:n].view(np.uint64))
    assert out.total_edge_length <= tri.total_edge_length
    assert inserts or out.n_steiner <= tri.n_steiner
    if bounds is not None and len(out.triangles):
        ang = out.angles()
        assert ang.min() >= bounds[0] and ang.max() <= bounds[1]


@pytest.mark.parametrize("name", ["uniform", "clustered", "grid_corners", "collinear", "cocircular",
                                  "tiny_separation", "huge", "tiny", "mixed_scales", "offset_far"])
@pytest.mark.parametrize("variant", QUADTREE)
def test_quadtree_variants_over_the_catalogue(name, variant):
    pts = make(name, 60, 2, seed=2)
    if name == "collinear" and variant == "basic":
        pytest.skip("basic refuses collinear points (its hull has no area)")
    tri = planar.triangulate(pts, variant)
    out = planar.improve(tri)
    _judge(tri, out)
    assert out.stats["steiner_before"] == tri.n_steiner
    assert out.stats["steiner_after"] == out.n_steiner


@pytest.mark.parametrize("variant, bounds", [("angle-bounded", (36.0, 80.0)), ("nonobtuse", (0.0, 90.0))])
@pytest.mark.parametrize("name", ["uniform", "clustered", "grid_corners"])
def test_angle_variants_keep_their_bounds(variant, bounds, name):
    pts = make(name, 6, 2, seed=3)
    tri = planar.triangulate(pts, variant)
    out = planar.improve(tri, max_rounds=40)
    _judge(tri, out, bounds)
    if variant == "nonobtuse":
        assert out.angles().max() < 90.0
        assert out.n_steiner < tri.n_steiner


def test_every_baseline_and_polygon_builder():
    rng = np.random.default_rng(4)
    pts = rng.random((40, 2))
    t = np.sort(rng.random(9)) * 2 * np.pi
    poly = np.c_[np.cos(t), np.sin(t)]
    for tri in (planar.delaunay(pts), planar.greedy(pts), planar.mwt_polygon(poly),
                planar.triangulate_convex_polygon(poly)):
        out = planar.improve(tri)
        _judge(tri, out)
        assert out.variant == tri.variant
    # without Steiner points only flips can apply, and the greedy result is already flip-locked
    g = planar.greedy(pts)
    assert planar.improve(g).total_edge_length <= g.total_edge_length


def test_chosen_angle_bounds_and_refusals():
    pts = make("uniform", 30, 2, seed=5)
    tri = planar.triangulate(pts, "nonobtuse")
    out = planar.improve(tri, angles=(20, 90), max_rounds=30)
    _judge(tri, out, (20.0, 90.0))
    assert out.variant == "nonobtuse [20, 90]"          # no longer promises acute angles
    tight = planar.improve(tri, angles=(20, 89), max_rounds=5)
    assert tight.variant == "nonobtuse" and tight.angles().max() <= 89
    # without a promise, no angle gets worse than the input's
    b = planar.triangulate(pts, "basic")
    ib = planar.improve(b)
    assert ib.angles().min() >= b.angles().min() and ib.angles().max() <= b.angles().max()
    with pytest.raises(ValueError, match="angle bounds"):
        planar.improve(planar.delaunay(pts), angles=(36, 80))
    for bad in [(80, 36), (-1, 90), "wide", (1, 2, 3)]:
        with pytest.raises(ValueError, match="angles"):
            planar.improve(tri, angles=bad)
    with pytest.raises(ValueError, match="unknown moves"):
        planar.improve(tri, moves=("teleport",))
    with pytest.raises(ValueError, match="PlanarTriangulation"):
        planar.improve((tri.points, tri.triangles))


def test_input_untouched_deterministic_and_limits():
    pts = make("clustered", 80, 2, seed=6)
    tri = planar.triangulate(pts, "basic")
    P0, T0 = tri.points.copy(), tri.triangles.copy()
    a = planar.improve(tri)
    b = planar.improve(tri)
    assert np.array_equal(tri.points, P0) and np.array_equal(tri.triangles, T0)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.triangles, b.triangles)
    one = planar.improve(tri, max_rounds=1)
    assert one.stats["rounds"] == 1 and planar.check(one) == []
    quick = planar.improve(tri, time_limit=0.0)
    assert quick.stats["rounds"] == 1 and planar.check(quick) == []
    seen = []
    planar.improve(tri, max_rounds=3, progress=seen.append)
    assert [s["round"] for s in seen] == [1, 2, 3]
    from planar.local_moves import MOVES
    for m in MOVES:
        _judge(tri, planar.improve(tri, moves=(m,)), inserts=m == "insert")


def test_a_broken_triangulation_is_refused():
    tri = planar.triangulate(make("uniform", 20, 2, seed=1), "basic")
    T = tri.triangles.copy()
    T[0] = T[0, [0, 2, 1]]
    bad = planar.PlanarTriangulation(tri.points, np.vstack([T, T[:1]]), tri.n_input, domain=tri.domain)
    with pytest.raises(ValueError, match="not a triangulation"):
        planar.improve(bad)
    cw = planar.PlanarTriangulation(tri.points, tri.triangles[:, [0, 2, 1]], tri.n_input, domain=tri.domain)
    with pytest.raises(ValueError, match=r"triangles \[0, 1, 2, 3, 4\] are not counter-clockwise"):
        planar.improve(cw)


# ----------------------------------------------------------------------------- moves alone

def _fan_mesh(link, centre):
    """A star: ``centre`` (vertex ``k``) joined to the polygon ``link`` (vertices 0..k-1)."""
    P = np.vstack([link, centre]).astype(float)
    k = len(link)
    T = np.array([[k, i, (i + 1) % k] for i in range(k)])
    return P, T


def test_collapse_never_inverts_a_triangle():
    # a non-convex link: collapsing the centre into the reflex vertex 2 is valid, into
    # any other vertex it would fold a triangle at the reflex vertex over
    link = np.array([[0, 0], [4, 0], [1.2, 1], [4, 2], [0, 2]], dtype=float)
    P, T = _fan_mesh(link, [0.6, 1.0])
    topo = Topology(T, len(P))
    ctx = MoveContext(scale=pow2_scale(P), bounds=None, domain=None, n_input=5)
    found = collapse_moves(P, topo, np.array([5]), ctx)
    for u in found.u:
        # brute force: the collapsed fan, judged exactly
        new = T[(T != u).all(axis=1)].copy()
        new[new == 5] = u
        assert np.all(orient2d(P[new[:, 0]], P[new[:, 1]], P[new[:, 2]]) > 0)
    assert found.u.tolist() == [2]


def _brute_removal_cost(P, link):
    """Minimum total diagonal length over all triangulations of the polygon with every
    triangle CCW (exact), by recursion on the apex of side (0, k-1)."""
    from functools import lru_cache
    k = len(link)

    @lru_cache(None)
    def best(i, j):
        if j - i < 2:
            return 0.0
        out = np.inf
        for m in range(i + 1, j):
            a, b, c = P[link[i]], P[link[m]], P[link[j]]
            if orient2d(a, b, c) <= 0:
                continue
            d = sum(np.hypot(*(P[link[x]] - P[link[y]])) for x, y in ((i, m), (m, j)) if y - x > 1)
            out = min(out, best(i, m) + best(m, j) + d)
        return out
    return best(0, k - 1)


def test_removal_matches_brute_force_on_random_stars():
    rng = np.random.default_rng(8)
    for trial in range(40):
        k = int(rng.integers(3, 9))
        t = np.sort(rng.random(k)) * 2 * np.pi
        r = rng.uniform(0.3, 1.0, k)
        link = np.c_[r * np.cos(t), r * np.sin(t)]
        P, T = _fan_mesh(link, [0.0, 0.0])
        if np.any(orient2d(P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]) <= 0):
            continue
        topo = Topology(T, len(P))
        assert ordered_links(topo, np.array([k]), k)[0].tolist() == list(range(k))[
            ordered_links(topo, np.array([k]), k)[0][0]:] + list(range(k))[:ordered_links(topo, np.array([k]), k)[0][0]]
        ctx = MoveContext(scale=pow2_scale(P), bounds=None, domain=None, n_input=k)
        moves, tris = removal_moves(P, topo, np.array([k]), ctx)
        removed = np.hypot(*(link - 0.0).T).sum() / ctx.scale      # gains are in units of the scale
        cost = _brute_removal_cost(P, list(range(k))) / ctx.scale
        if removed - cost > 1e-9:
            assert moves.v.tolist() == [k]
            assert moves.gain[0] == pytest.approx(removed - cost, rel=1e-9, abs=1e-12)
            new = tris[0][tris[0, :, 0] >= 0]
            assert len(new) == k - 2
        else:
            assert moves.v.size == 0


def test_star_links_against_the_batch_dp_with_angles():
    # the removal's polygons and the DP agree on the link order used
    rng = np.random.default_rng(9)
    pts = rng.random((30, 2))
    tri = planar.triangulate(pts, "basic")
    T = np.asarray(tri.triangles, dtype=np.int64)
    topo = Topology(T, len(tri.points))
    deg = topo.corner_ptr[1:] - topo.corner_ptr[:-1]
    v = np.flatnonzero(~topo.on_boundary & (deg == 6))[:20]
    links = ordered_links(topo, v, 6)
    for vi, row in zip(v, links):
        ring = {tuple(sorted((a, b))) for a, b in zip(row, np.roll(row, -1))}
        star = T[(T == vi).any(axis=1)]
        opposite = {tuple(sorted(set(t) - {vi})) for t in star}
        assert ring == opposite
        # CCW around v
        assert np.all(orient2d(tri.points[vi], tri.points[row], tri.points[np.roll(row, -1)]) > 0)
    cost, _, ok = polygon_mwt_batch(tri.points, links, angles=(30, 90))
    assert ok.dtype == bool and cost.shape == (len(v),)


def test_independent_sets_and_conflicts():
    tri = planar.triangulate(make("uniform", 50, 2, seed=10), "basic")
    T = np.asarray(tri.triangles, dtype=np.int64)
    topo = Topology(T, len(tri.points))
    elig = np.ones(topo.nv, dtype=bool)
    I = independent_vertices(topo, elig, 3)
    assert I.size > topo.nv // 8
    assert not np.any(topo.has_edge(*np.array(np.meshgrid(I, I)).reshape(2, -1)))
    # two moves on adjacent vertices: only the better one survives
    e = topo.edge_keys[0]
    a, b = divmod(int(e), topo.nv)
    keep = non_conflicting(topo, np.array([a, b]), np.array([-1, -1]), np.array([1.0, 2.0]))
    assert keep.tolist() == [False, True]


def test_angle_bounds_open_and_closed():
    b = AngleBounds(0.0, 90.0, hi_open=True)
    assert b.hi_effective < 90.0
    assert AngleBounds(36, 80).hi_effective == 80


# ----------------------------------------------------------------------------- property

@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(3, 40), st.sampled_from(["basic", "aligned", "delaunay"]),
       st.sampled_from([0, 1, 2]))
def test_property_improve_is_valid(seed, n, variant, kind):
    rng = np.random.default_rng(seed)
    if kind == 0:
        pts = rng.random((n, 2))
    elif kind == 1:       # integer grid with collinear runs
        pts = np.unique(rng.integers(0, 6, (n, 2)).astype(float), axis=0)
    else:                 # near-duplicates: 1-ulp neighbours of a few points
        base = rng.random((max(3, n // 3), 2))
        pts = np.unique(np.vstack([base, np.nextafter(base, 2.0)]), axis=0)
    if len(pts) < 3 or np.linalg.matrix_rank(pts - pts[0]) < 2:
        return
    try:
        tri = planar.delaunay(pts) if variant == "delaunay" else planar.triangulate(pts, variant)
    except ValueError:
        return                                  # refused input (too close, collinear, ...)
    out = planar.improve(tri)
    _judge(tri, out)
    ang = triangle_angles(out.points, out.triangles)
    assert np.all(np.isfinite(ang))


def test_insertion_replaces_a_long_triangle_by_a_star():
    # a triangle with thin neighbours on its sides: the star from its centre to the six
    # vertices (about 2.6) is shorter than its three unit sides
    h = np.sqrt(3) / 2
    C = np.array([[0, 0], [1, 0], [0.5, h]])
    M = (C + np.roll(C, -1, axis=0)) / 2
    out_dir = M - C.mean(0)
    A = M + 0.01 * out_dir / np.linalg.norm(out_dir, axis=1)[:, None]
    V = np.array([C[0], A[0], C[1], A[1], C[2], A[2]])
    T = np.array([[0, 2, 4], [0, 1, 2], [2, 3, 4], [4, 5, 0]])
    tri = planar.PlanarTriangulation(V, T, 6, variant="test", domain=planar.ConvexPolygon(V))
    out = planar.improve(tri, moves=("insert",))
    _judge(tri, out, inserts=True)
    assert out.stats["moves"]["insert"] == 1 and out.n_steiner == 1
    star = np.hypot(*(V - out.points[6]).T).sum()
    assert out.total_edge_length == pytest.approx(tri.total_edge_length - 3.0 + star, rel=1e-12)
    assert star < 3.0
    # a Fermat-Weber point: the star is no longer from any nearby point
    for d in ([1e-3, 0], [0, 1e-3], [-1e-3, 0], [0, -1e-3]):
        assert np.hypot(*(V - out.points[6] - d).T).sum() >= star


def test_conjecture_experiment_reports_the_improved_weight():
    rows = planar.conjecture_experiment(n_polygons=1, sizes=(8,), k=2, seed=3)
    for r in rows:
        assert r["w_improved"] <= r["w_boundary"] * (1 + 1e-12)
        assert r["beats_boundary"] == bool(r["interior_steiner"] and r["improved_over_boundary"] < 1)
