"""The cluster shortcut of the nonobtuse triangulation (planar.clusters; Theorem 5,
Figs. 7 and 8(a))."""
import numpy as np
import pytest

from ndtree.check import check
from planar.nonobtuse.clusters import ISOLATION, find_clusters
from planar.nonobtuse import max_angle, nonobtuse


def planted(n, sep, k=2, frac=0.2, seed=0):
    """n uniform points plus, for a fraction of them, k - 1 companions within sep."""
    rng = np.random.default_rng(seed)
    P = rng.random((n, 2))
    m = int(n * frac)
    extra = [P[:m] + sep * rng.uniform(-1, 1, (m, 2)) for _ in range(k - 1)]
    return np.concatenate([P] + extra), m


def test_find_clusters_finds_planted_groups_and_nothing_else():
    for k in (2, 3, 5, 8, 9, 40):
        P, m = planted(300, 1e-9, k=k, frac=0.2 if k < 9 else 0.05)
        groups = find_clusters(P)
        assert len(groups) == m
        assert all(len(g) == k for g in groups)
        assert all(np.ptp(P[g], axis=0).max() <= 2e-9 for g in groups)
    assert find_clusters(np.random.default_rng(1).random((5000, 2))) == []
    # a pair whose neighbours are only ISOLATION / 4 times farther is not a cluster
    # (the three together, isolated from (1, 1), are one)
    P = np.array([[0.0, 0.0], [1e-9, 0.0], [1e-9 * ISOLATION / 4, 0.0], [1.0, 1.0]])
    assert [g.tolist() for g in find_clusters(P)] == [[0, 1, 2]]
    # all points together are not a cluster; two coinciding points are left to the tree
    assert find_clusters(np.array([[0.0, 0.0], [1e-9, 0.0], [2e-9, 1e-9]])) == []
    assert find_clusters(np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])) == []


def _brute_clusters(P):
    """The maximal clusters by definition: every single-linkage component (MST
    forests at every threshold) tested against the Chebyshev distances."""
    from scipy.sparse import coo_matrix, csr_matrix
    from scipy.sparse.csgraph import connected_components, minimum_spanning_tree
    from scipy.spatial.distance import cdist
    D = cdist(P, P, "chebyshev")
    M = minimum_spanning_tree(csr_matrix(cdist(P, P))).tocoo()
    found = set()
    for t in np.unique(M.data):
        on = M.data <= t
        lab = connected_components(coo_matrix((np.ones(on.sum()), (M.row[on], M.col[on])), shape=D.shape),
                                   directed=False)[1]
        for c in np.unique(lab):
            g = np.flatnonzero(lab == c)
            if 2 <= len(g) < len(P):
                e = np.ptp(P[g], axis=0).max()
                if e > 0 and np.delete(D[g], g, axis=1).min() >= ISOLATION * e:
                    found.add(tuple(g))
    return {g for g in found if not any(set(g) < set(h) for h in found)}


def test_find_clusters_equals_the_definition():
    """Clusters of 1 to 30 points, some nested, thin or fat, at gaps 1e-12 to 1e-3
    of the input's size, on inputs scaled by 10^+-5 and offset: exactly the
    maximal clusters of the definition."""
    rng = np.random.default_rng(7)
    total = 0
    for _ in range(40):
        n = int(rng.integers(5, 80))
        P = rng.random((n, 2)) * 10 ** rng.uniform(-5, 5) + rng.uniform(-1e3, 1e3, 2)
        parts = [P]
        for c in rng.choice(n, int(rng.integers(0, n // 3 + 1)), replace=False):
            gap = 10 ** rng.uniform(-12, -3) * np.ptp(P, axis=0).max()
            g = P[c] + gap * rng.uniform(-1, 1, (int(rng.integers(1, 30)), 2)) * [1, rng.choice([1, 1e-3])]
            if rng.random() < 0.3:                     # a tight pair inside
                g = np.concatenate([g, g[:1] + gap * 1e-6 * rng.uniform(-1, 1, (1, 2))])
            parts.append(g)
        Q = np.unique(np.concatenate(parts), axis=0)
        got = {tuple(g) for g in find_clusters(Q)}
        assert got == _brute_clusters(Q)
        total += len(got)
    assert total > 100


def test_no_cluster_test_is_sound(monkeypatch):
    """planar.clusters._no_cluster_possible (the shortcut past the spanning tree):
    where it says no cluster can exist, the full search finds none; it says so on
    uniform points, and not where a cluster sits at the isolation threshold."""
    from planar.nonobtuse import clusters as cl
    rng = np.random.default_rng(11)
    cases = [rng.random((n, 2)) * 10 ** rng.uniform(-4, 4) + rng.uniform(-1e3, 1e3, 2)
             for n in (3, 10, 200, 3000)]
    cases += [planted(400, gap, k=int(rng.integers(2, 5)), frac=0.01, seed=s)[0]
              for s, gap in enumerate((1e-9, 1e-8, 1e-7, 5e-7, 1e-6, 1e-4, 1e-3))]
    # a pair e apart, the others ISOLATION e away on a grid: exactly a cluster
    e = 1e-6
    grid = np.stack(np.meshgrid(np.arange(6), np.arange(6)), -1).reshape(-1, 2) * ISOLATION * e
    edge = np.concatenate([[[0.0, 0.0], [e, 0.0]], grid[1:] + [e, 0.0]])
    cases.append(edge)
    quick = [cl._no_cluster_possible(np.asarray(P, float), ISOLATION) for P in cases]
    monkeypatch.setattr(cl, "_no_cluster_possible", lambda G, isolation: False)
    full = [find_clusters(P) for P in cases]
    for q, f in zip(quick, full):
        assert not (q and f)
    assert quick[:4] == [True] * 4
    assert [g.tolist() for g in full[-1]] == [[0, 1]] and not quick[-1]
    # a cell side past float64's range is no proof; nor are coinciding points
    with np.errstate(all="raise"):
        assert not cl._no_cluster_possible(np.array([[0.0, 0.0], [1e300, 0.0], [0.0, 1e300]]), ISOLATION)
    assert not cl._no_cluster_possible(np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]), ISOLATION)
    assert sum(bool(f) for f in full) >= 5


@pytest.mark.parametrize("sep", [1e-8, 1e-10, 1e-11])
def test_shortcut_is_valid_nonobtuse_and_smaller(sep):
    P, m = planted(400, sep)
    tri = nonobtuse(P)
    assert check(tri, P) == []
    assert max_angle(tri.points, tri.triangles) < 90.0
    assert tri.stats["max_angle"] < 90.0
    assert tri.stats["clusters"] + tri.stats["clusters_dissolved"] == m
    assert tri.stats["clusters"] >= 0.9 * m
    assert tri.stats["bridges"] >= tri.stats["clusters"]
    plain = nonobtuse(P, clusters=False)
    assert tri.n_steiner < 0.75 * plain.n_steiner
    # the plain tree keeps [36, 80]; the bridges' thin triangles are the price
    assert plain.angles().max() <= 80.5


def test_cost_per_cluster_does_not_grow_with_the_gap():
    """O(1) Steiner points per cluster (Theorem 5), where the rings cost one ring
    of squares per level: compare gaps of 1e-8 and 1e-11."""
    base = nonobtuse(np.random.default_rng(0).random((400, 2))).n_steiner
    cost, plain = {}, {}
    for sep in (1e-8, 1e-11):
        P, m = planted(400, sep, frac=0.1)
        tri = nonobtuse(P)
        assert tri.stats["clusters"] == m
        cost[sep] = (tri.n_steiner - base) / m
        plain[sep] = (nonobtuse(P, clusters=False).n_steiner - base) / m
    assert cost[1e-11] < 1.2 * cost[1e-8]
    assert plain[1e-11] > 1.3 * plain[1e-8]
    assert cost[1e-11] < 0.3 * plain[1e-11]


def test_nested_clusters():
    """A pair inside a triple: the triple is bridged; the pair, 5e-13 apart inside
    a square 3e-6 across, would need more float64 bits than remain below that
    square, so the recursive call dissolves it into the triple's own tree."""
    c = np.array([0.5, 0.5])
    P = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.05], [0.95, 0.5],
                  c, c + [4e-7, 1e-7], c + [4e-7 + 5e-13, 1e-7 + 2e-13]])
    tri = nonobtuse(P)
    assert check(tri, P) == []
    assert tri.stats["max_angle"] < 90.0
    assert tri.stats["clusters"] == 1 and tri.stats["bridges"] == 1
    assert tri.stats["clusters_dissolved"] == 1
    assert tri.n_steiner < nonobtuse(P, clusters=False).n_steiner


def test_clusters_in_thin_input_with_merged_rectangles():
    rng = np.random.default_rng(4)
    x = np.sort(rng.random(300))
    P = np.stack([x, 1e-4 * rng.random(300)], axis=1)
    P = np.concatenate([P, P[::10] + [3e-12, 2e-12]])
    tri = nonobtuse(P)
    assert check(tri, P) == []
    assert tri.stats["max_angle"] < 90.0
    assert tri.stats["clusters"] + tri.stats["clusters_dissolved"] == 30


def test_only_clusters():
    """Every point is in a pair (no free points for the outer tree)."""
    rng = np.random.default_rng(5)
    P = rng.random((50, 2))
    P = np.concatenate([P, P + 1e-10])
    tri = nonobtuse(P)
    assert check(tri, P) == []
    assert tri.stats["clusters"] + tri.stats["clusters_dissolved"] == 50
    assert tri.stats["max_angle"] < 90.0


def test_no_clusters_is_unchanged():
    P = np.random.default_rng(6).random((500, 2))
    a, b = nonobtuse(P), nonobtuse(P, clusters=False)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.triangles, b.triangles)
    assert a.stats["clusters"] == 0


def test_large_clusters_are_shortcut():
    """Clusters of 40 points (Theorem 5's clusters have any size): each bridged
    once, its own tree built recursively."""
    P, m = planted(300, 1e-9, k=40, frac=0.05)
    tri = nonobtuse(P)
    assert check(tri, P) == []
    assert tri.stats["max_angle"] < 90.0
    assert tri.stats["clusters"] == m and tri.stats["clusters_dissolved"] == 0
    # the rings around each cluster, ~4600 Steiner points at this gap, are saved
    assert tri.n_steiner < nonobtuse(P, clusters=False).n_steiner - 3000 * m
