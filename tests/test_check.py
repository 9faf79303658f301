"""Tests of the oracle ``ndtree.check``: valid hand-made / scipy triangulations pass,
and each single corruption is reported with its specific defect code."""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial import Delaunay

from ndtree.check import (
    DEFECT_CODES, MAX_REPORTED, Box, assert_valid, balance_violations as _balance_violations,
    assert_valid_tree, check, check_tree, defect_codes,
)
from ndtree.triangulation import Tree, Triangulation


# ----------------------------------------------------------------------------- builders

def make_tree(d, anchors, levels, *, root_lo=None, root_size=1.0, balance="face"):
    anchors = np.asarray(anchors, dtype=np.int64).reshape(-1, d)
    return Tree(root_lo=np.zeros(d) if root_lo is None else root_lo, root_size=root_size,
                leaf_anchor=anchors, leaf_level=np.asarray(levels, dtype=np.int64),
                point_leaf=np.zeros(0, np.intp), balance=balance, truncate=False,
                floor_level=None, n_input=0, split_levels=None)


def uniform_tree(d, k, **kw):
    anchors = np.array(list(itertools.product(range(2 ** k), repeat=d)), dtype=np.int64).reshape(-1, d)
    return make_tree(d, anchors, np.full(len(anchors), k), **kw)


def orient(points, simplices):
    """Make every simplex positively oriented (swap its first two vertices if needed)."""
    simplices = np.array(simplices, dtype=np.intp)
    p = np.asarray(points)[simplices]
    det = np.linalg.det(p[:, 1:] - p[:, :1]) if simplices.shape[1] > 1 else np.ones(len(simplices))
    neg = det < 0
    simplices[neg, 0], simplices[neg, 1] = simplices[neg, 1], simplices[neg, 0].copy()
    return simplices


def kuhn(d, k, *, root_lo=None, root_size=1.0, n_input=None, seed=0):
    """Kuhn (Freudenthal) triangulation of the level-k grid of the root cube, on a
    uniform level-k tree; a random subset of the grid vertices are the input points."""
    tree = uniform_tree(d, k, root_lo=root_lo, root_size=root_size)
    n = 2 ** k + 1
    grid = np.array(list(itertools.product(range(n), repeat=d)), dtype=np.int64).reshape(-1, d)
    gid = {tuple(g): i for i, g in enumerate(grid)}
    simplices = []
    for c in itertools.product(range(2 ** k), repeat=d):
        for perm in itertools.permutations(range(d)):
            v = np.array(c)
            s = [gid[tuple(v)]]
            for axis in perm:
                v = v.copy()
                v[axis] += 1
                s.append(gid[tuple(v)])
            simplices.append(s)
    points = tree.grid_to_float(grid, k)
    simplices = orient((grid / 2 ** k), simplices)
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(points))          # inputs first, then Steiner points
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    points = points[perm]
    simplices = inv[simplices]
    n_input = len(points) // 2 if n_input is None else n_input
    return Triangulation(points, simplices, n_input, tree=tree)


def delaunay(d, n_interior=12, seed=1):
    """scipy Delaunay of the unit cube's corners plus random interior points."""
    rng = np.random.default_rng(seed)
    corners = np.array(list(itertools.product((0.0, 1.0), repeat=d)))
    inner = rng.uniform(0.1, 0.9, size=(n_interior, d))
    points = np.concatenate([inner, corners])
    simplices = orient(points, Delaunay(points).simplices)
    return Triangulation(points, simplices, n_interior, tree=uniform_tree(d, 0))


def multiscale(K=50, root_lo=(0.0, 0.0), root_size=1.0):
    """A conforming 2D triangulation of the unit square graded towards the origin:
    the smallest triangles have side 2**-K of the root."""
    pts, index, tris = [], {}, []

    def v(x, y):  # x, y exact dyadic fractions of the root
        key = (x, y)
        if key not in index:
            index[key] = len(pts)
            pts.append(key)
        return index[key]

    for k in range(K):
        s = 2.0 ** -k
        h = s / 2
        q = h / 2
        # [h, s] x [0, h]: pentagon with the hanging midpoint (h, q) of its left edge
        tris += [(v(h, 0), v(s, 0), v(h, q)), (v(s, 0), v(s, h), v(h, q)), (v(s, h), v(h, h), v(h, q))]
        # [h, s] x [h, s]
        tris += [(v(h, h), v(s, h), v(s, s)), (v(h, h), v(s, s), v(h, s))]
        # [0, h] x [h, s]: pentagon with the midpoint (q, h) of its bottom edge
        tris += [(v(0, h), v(q, h), v(0, s)), (v(q, h), v(h, h), v(h, s)), (v(q, h), v(h, s), v(0, s))]
    h = 2.0 ** -K
    q = h / 2  # the innermost square, fanned from the origin through the ring's midpoints
    tris += [(v(0, 0), v(h, 0), v(h, q)), (v(0, 0), v(h, q), v(h, h)),
             (v(0, 0), v(h, h), v(q, h)), (v(0, 0), v(q, h), v(0, h))]
    frac = np.array(pts)
    tree = make_tree(2, [[0, 0]], [0], root_lo=np.asarray(root_lo, float), root_size=root_size)
    points = tree.root_lo + tree.root_size * frac
    simplices = orient(frac, tris)
    return Triangulation(points, simplices, 3, tree=tree)


def replace(tri, points=None, simplices=None, n_input=None, tree="same"):
    return Triangulation(tri.points if points is None else points,
                         tri.simplices if simplices is None else simplices,
                         tri.n_input if n_input is None else n_input,
                         tree=tri.tree if tree == "same" else tree)


def listed(msg):
    """The indices listed at the end of a defect message ``"...: i, j, ...)"``."""
    return [int(t) for t in msg.rstrip(")").rsplit(": ", 1)[-1].split(", ") if t != "..."]


def codes(tri, **kw):
    return defect_codes(check(tri, **kw))


def split_one_side(tri):
    """Add the midpoint of an edge lying in an interior facet, splitting only one of
    the two simplices sharing that facet: a hanging vertex (d >= 2)."""
    S = tri.simplices
    d = tri.dim
    facets = {}
    for s, row in enumerate(S):
        for k in range(d + 1):
            facets.setdefault(tuple(sorted(np.delete(row, k))), []).append(s)
    facet, (s1, s2) = next((f, o) for f, o in facets.items() if len(o) == 2)
    u, w = facet[0], facet[1]
    mid = (tri.points[u] + tri.points[w]) / 2
    m = len(tri.points)
    row = S[s1]
    a = np.where(row == u, m, row)
    b = np.where(row == w, m, row)
    simplices = np.concatenate([np.delete(S, s1, axis=0), [a, b]])
    return replace(tri, points=np.concatenate([tri.points, [mid]]), simplices=simplices)


# ----------------------------------------------------------------------------- valid inputs

@pytest.mark.parametrize("d,k", [(1, 0), (1, 3), (2, 0), (2, 2), (3, 1), (3, 2), (4, 1)])
def test_kuhn_is_valid(d, k):
    tri = kuhn(d, k)
    assert check(tri) == []
    assert check(tri, tri.points[:tri.n_input].copy()) == []
    assert_valid(tri)


@pytest.mark.parametrize("d", [2, 3, 4])
def test_delaunay_is_valid(d):
    tri = delaunay(d)
    assert check(tri) == []


@pytest.mark.parametrize("root_lo,root_size", [((0.0, 0.0), 1.0), ((1e-200, -3e-200), 1e-200),
                                              ((-2e200, 1e200), 1e200)])
def test_multiscale_is_valid(root_lo, root_size):
    """Triangles 2**-50 of the root are not degenerate (the threshold is relative)."""
    tri = multiscale(50, root_lo, root_size)
    assert tri.edge_lengths.min() <= 2.0 ** -50 * root_size
    assert check(tri) == []


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("root_lo,root_size", [(1e-200, 1e-200), (-3e200, 1e200), (5e-310, 1e-300)])
def test_extreme_coordinates_are_valid(d, root_lo, root_size):
    tri = kuhn(d, 2, root_lo=np.full(d, root_lo), root_size=root_size)
    assert check(tri, tri.points[:tri.n_input]) == []


def test_without_tree_uses_bounding_box():
    tri = replace(kuhn(2, 1), tree=None)
    assert check(tri) == []
    shifted = replace(tri, points=tri.points * 3 + 7)
    assert check(shifted) == []


# ----------------------------------------------------------------------------- corruptions

@pytest.mark.parametrize("d", [1, 2, 3, 4])
def test_flipped_simplex_is_inverted(d):
    tri = kuhn(d, 3 if d == 1 else 1)
    S = tri.simplices.copy()
    S[3, [0, 1]] = S[3, [1, 0]]
    defects = check(replace(tri, simplices=S))
    assert "inverted" in defect_codes(defects)
    assert "degenerate" not in defect_codes(defects)
    msg = next(m for m in defects if m.startswith("inverted"))
    assert "(1 of" in msg and listed(msg) == [3]


@pytest.mark.parametrize("d", [1, 2, 3, 4])
def test_dropped_simplex(d):
    tri = kuhn(d, 1)
    c = codes(replace(tri, simplices=tri.simplices[1:]))
    assert {"boundary-off-domain", "volume"} <= c
    # in 1D the boundary "measure" counts points: dropping an end segment keeps two
    assert ("boundary-measure" in c) == (d > 1)
    assert "inverted" not in c and "facet-multiplicity" not in c
    # in 1D, dropping a middle segment leaves four boundary points
    tri = kuhn(d, 2)
    mid = np.flatnonzero(np.all((tri.points[tri.simplices] > 0) & (tri.points[tri.simplices] < 1), axis=(1, 2)))
    if d == 1:
        assert "boundary-measure" in codes(replace(tri, simplices=np.delete(tri.simplices, mid[0], axis=0)))


@pytest.mark.parametrize("d", [1, 2, 3])
def test_duplicated_simplex(d):
    tri = kuhn(d, 3 if d == 1 else 2)
    S = np.concatenate([tri.simplices, tri.simplices[5:6]])
    c = codes(replace(tri, simplices=S))
    assert {"duplicate-simplex", "volume"} <= c
    assert c & {"facet-multiplicity", "facet-same-side"}


@pytest.mark.parametrize("d", [2, 3, 4])
def test_hanging_vertex(d):
    tri = split_one_side(kuhn(d, 1))
    c = codes(tri)
    assert {"boundary-off-domain", "boundary-measure"} <= c
    assert not c & {"volume", "inverted", "degenerate"}   # the split preserved volume


def test_degenerate_simplex():
    tri = kuhn(2, 2)
    S = tri.simplices
    P = tri.points.copy()
    s = 7
    i = S[s, 2]
    P[i] = (P[S[s, 0]] + P[S[s, 1]]) / 2           # apex onto the opposite edge
    defects = check(replace(tri, points=P))
    assert "degenerate" in defect_codes(defects)
    assert s in listed(next(m for m in defects if m.startswith("degenerate")))


@pytest.mark.parametrize("rel", [1e-300, 1e-15, 1e-3])
@pytest.mark.parametrize("scale", [1.0, 2.0 ** -50])
def test_thin_slivers_are_valid(rel, scale):
    """A sliver of height rel * base is a proper simplex, however thin or small:
    orientation is decided exactly, not against a threshold."""
    pts = np.array([[0.0, 0.0], [scale, 0.0], [scale / 2, rel * scale]])
    tri = Triangulation(pts, [[0, 1, 2]], 3, tree=uniform_tree(2, 0))
    assert "degenerate" not in codes(tri)
    assert "inverted" not in codes(tri)
    flipped = Triangulation(pts, [[1, 0, 2]], 3, tree=uniform_tree(2, 0))
    assert "inverted" in codes(flipped)


@pytest.mark.parametrize("lift,expected", [(0.0, "degenerate"), (2.0 ** -53, None), (-(2.0 ** -53), "inverted")])
def test_orientation_is_exact(lift, expected):
    """(0, 0), (1, 1), (0.5, 0.5 + lift): flat for lift 0, a proper sliver of
    determinant +-2**-53 otherwise -- far below any relative threshold, decided exactly."""
    pts = np.array([[0.0, 0.0], [1.0, 1.0], [0.5, 0.5 + lift]])
    tri = Triangulation(pts, [[0, 1, 2]], 3, tree=uniform_tree(2, 0))
    found = codes(tri) & {"degenerate", "inverted"}
    assert found == ({expected} if expected else set())


def test_moved_input_point():
    tri = kuhn(3, 1)
    pts = tri.points[:tri.n_input].copy()
    assert check(tri, pts) == []
    moved = pts.copy()
    moved[2, 1] = np.nextafter(moved[2, 1], 2.0)
    defects = check(tri, moved)
    assert defect_codes(defects) == {"moved-input"}
    assert ": 2)" in defects[0]
    assert "moved-input" in codes(tri, points=pts[:-1])           # wrong count
    assert "moved-input" in codes(tri, points=pts[:, :2])         # wrong shape


def test_moved_input_is_bitwise():
    tri = kuhn(2, 1)
    pts = tri.points[:tri.n_input].copy()
    zero = np.flatnonzero(pts[:, 0] == 0.0)[0]
    pts[zero, 0] = -0.0
    assert "moved-input" in codes(tri, points=pts)


def test_moved_point_in_triangulation():
    tri = kuhn(2, 2)
    orig = tri.points[:tri.n_input].copy()
    P = tri.points.copy()
    P[0] += 1e-3
    assert "moved-input" in codes(replace(tri, points=P), points=orig)


def test_missing_input_point():
    tri = kuhn(2, 1)
    P = np.concatenate([[[0.3, 0.7]], tri.points])
    defects = check(replace(tri, points=P, simplices=tri.simplices + 1, n_input=tri.n_input + 1))
    assert defect_codes(defects) == {"missing-input"}
    assert "(1 of" in defects[0] and ": 0)" in defects[0]


def test_unused_steiner_point():
    tri = kuhn(2, 1)
    P = np.concatenate([tri.points, [[0.3, 0.7]]])
    defects = check(replace(tri, points=P))
    assert defect_codes(defects) == {"unused-steiner"}
    assert f": {len(P) - 1})" in defects[0]


def test_duplicate_vertex():
    tri = kuhn(2, 1)
    P = np.concatenate([tri.points, tri.points[4:5]])
    c = codes(replace(tri, points=P))
    assert c == {"duplicate-vertex", "unused-steiner"}
    # -0.0 and 0.0 are the same point
    Q = np.concatenate([tri.points, [[0.0, 0.0]]])
    Q[-1] *= -1.0
    assert "duplicate-vertex" in codes(replace(tri, points=Q))


def test_shape_and_index_defects():
    tri = kuhn(2, 1)
    S = tri.simplices.copy()
    S[2, 1] = len(tri.points)
    assert codes(replace(tri, simplices=S)) == {"index-range"}
    S = tri.simplices.copy()
    S[2, 1] = -1
    assert codes(replace(tri, simplices=S)) == {"index-range"}
    S = tri.simplices.copy()
    S[2, 1] = S[2, 0]
    assert "repeated-vertex" in codes(replace(tri, simplices=S))
    assert codes(replace(tri, simplices=tri.simplices[:, :2])) == {"shape"}
    assert codes(replace(tri, n_input=len(tri.points) + 1)) == {"shape"}
    P = tri.points.copy()
    P[1, 0] = np.nan
    assert codes(replace(tri, points=P)) == {"non-finite"}

    class Raw:  # duck-typed, with wrong dtypes
        points = tri.points.astype(np.float32)
        simplices = tri.simplices
        n_input = tri.n_input
        tree = None
    assert codes(Raw()) == {"shape"}
    Raw.points = tri.points
    Raw.simplices = tri.simplices.astype(np.int32)
    assert codes(Raw()) == {"shape"}


def test_facet_same_side():
    # unit square, two triangles; the second one folded over the diagonal
    P = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.8, 0.3]])
    good = Triangulation(P[:4], [[0, 1, 2], [0, 2, 3]], 4, tree=uniform_tree(2, 0))
    assert check(good) == []
    folded = Triangulation(P, orient(P, [[0, 1, 2], [0, 2, 3], [0, 2, 4]]), 5, tree=uniform_tree(2, 0))
    c = codes(folded)
    assert "facet-multiplicity" in c
    folded = Triangulation(P, orient(P, [[0, 1, 2], [0, 2, 4]]), 5, tree=uniform_tree(2, 0))
    assert "facet-same-side" in codes(folded)
    # 1D: segments [0, 1] and [0.5, 1] share the vertex 1 from the same side
    P1 = np.array([[0.0], [1.0], [0.5]])
    assert "facet-same-side" in codes(Triangulation(P1, [[0, 1], [2, 1]], 3, tree=uniform_tree(1, 0)))


def test_boundary_inward():
    P = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, -1.0]])
    tri = Triangulation(P, orient(P, [[0, 4, 1], [0, 2, 3]]), 5, tree=uniform_tree(2, 0))
    c = codes(tri)
    assert {"boundary-inward", "vertex-outside", "boundary-off-domain"} <= c
    # the domain test in isolation: a facet on y = 0 with the apex below / above
    box = Box.cube([0.0, 0.0], 1.0)
    facets = np.array([[[0.0, 0.0], [1.0, 0.0]]] * 2 + [[[0.0, 0.5], [1.0, 0.5]]])
    on, out = box.classify_boundary_facets(facets, np.array([[0.5, -1.0], [0.5, 0.5], [0.5, 0.7]]))
    assert on.tolist() == [True, True, False]
    assert out[:2].tolist() == [False, True]


def test_boundary_compared_exactly():
    tri = kuhn(2, 1)
    for axis, value, inward in [(1, 1.0, 0.0), (0, 0.0, 1.0)]:
        P = tri.points.copy()
        i = np.flatnonzero((P[:, axis] == value) & (P[:, 1 - axis] == 0.5))[0]
        P[i, axis] = np.nextafter(value, inward)    # one ulp inside the square
        c = codes(replace(tri, points=P), points=P[:tri.n_input])
        assert "boundary-off-domain" in c


def test_explicit_domain():
    tri = kuhn(2, 1)
    assert check(tri, domain=Box.cube([0.0, 0.0], 1.0)) == []
    assert check(tri, domain=Box([0.0, 0.0], [1.0, 1.0])) == []
    c = codes(tri, domain=Box([0.0, 0.0], [2.0, 1.0]))
    assert {"boundary-off-domain", "volume", "boundary-measure"} <= c
    with pytest.raises(TypeError):
        check(tri, domain="cube")


def test_message_lists_at_most_max_reported():
    tri = kuhn(2, 2)
    S = tri.simplices[:, [1, 0, 2]]              # every simplex inverted
    msg = next(m for m in check(replace(tri, simplices=S)) if m.startswith("inverted"))
    listed = msg.split(": ", 2)[-1].rstrip(")").split(", ")
    assert listed[-1] == "..." and len(listed) == MAX_REPORTED + 1
    assert f"{len(S)} of {len(S)}" in msg


def test_assert_valid_raises():
    tri = kuhn(2, 1)
    with pytest.raises(AssertionError, match="volume"):
        assert_valid(replace(tri, simplices=tri.simplices[1:]))


def test_codes_are_declared():
    tri = kuhn(2, 1)
    S = np.concatenate([tri.simplices[1:], tri.simplices[2:3, [1, 0, 2]]])
    for m in check(replace(tri, simplices=S)):
        assert m.split(":")[0] in DEFECT_CODES


def test_tree_dimension_mismatch():
    tri = kuhn(2, 1)
    assert "tree-shape" in codes(replace(tri, tree=uniform_tree(3, 1)))


# ----------------------------------------------------------------------------- trees

def children(d, anchor, level):
    offs = np.array(list(itertools.product((0, 1), repeat=d)), dtype=np.int64)
    return [(2 * np.asarray(anchor) + o, level + 1) for o in offs]


def refine(d, leaves, split):
    """Split the leaves whose (level, anchor) is in ``split`` (a list of (anchor, level))."""
    out = []
    for a, lv in leaves:
        if any(lv == l2 and np.array_equal(a, a2) for a2, l2 in split):
            out += children(d, a, lv)
        else:
            out.append((np.asarray(a), lv))
    return out


def tree_from(d, leaves, balance):
    return make_tree(d, [a for a, _ in leaves], [lv for _, lv in leaves], balance=balance)


def corner_tree(balance):
    """2D: leaf [.5, 1]^2 at level 1 touches leaf [.375, .5]^2 at level 3 at a corner only."""
    leaves = children(2, (0, 0), 0)
    leaves = refine(2, leaves, [((0, 0), 1), ((1, 0), 1), ((0, 1), 1)])
    leaves = refine(2, leaves, [((1, 1), 2)])
    return tree_from(2, leaves, balance)


def face_tree(balance):
    """2D: level-3 leaves share the face x = 0.5 with the level-1 leaf [.5, 1] x [0, .5]."""
    leaves = refine(2, children(2, (0, 0), 0), [((0, 0), 1)])
    leaves = refine(2, leaves, [((1, 1), 2)])
    return tree_from(2, leaves, balance)


@pytest.mark.parametrize("d,k", [(1, 0), (1, 4), (2, 3), (3, 2), (4, 1), (6, 1)])
@pytest.mark.parametrize("balance", ["face", "full"])
def test_uniform_tree_is_valid(d, k, balance):
    assert check_tree(uniform_tree(d, k, balance=balance)) == []


def test_corner_imbalance_only_full():
    assert check_tree(corner_tree("face")) == []
    defects = check_tree(corner_tree("full"))
    assert defect_codes(defects) == {"balance"}
    assert "(level 3) next to leaf" in defects[0] and "(level 1)" in defects[0]
    assert "[1, 1]" in defects[0]


@pytest.mark.parametrize("balance", ["face", "full"])
def test_face_imbalance(balance):
    tree = face_tree(balance)
    defects = check_tree(tree)
    assert defect_codes(defects) == {"balance"}
    small, _ = _balance_violations(tree)
    assert set(tree.leaf_level[small].tolist()) == {3}
    assert len(small) == 3  # (2, 3), (3, 2), (3, 3) touch the level-1 leaves (0, 1), (1, 0)


def test_unbalanced_tree_in_triangulation():
    tri = kuhn(2, 1)
    assert "balance" in codes(replace(tri, tree=face_tree("face")))


def brute_force_violations(tree, balance):
    a = tree.leaf_anchor
    lv = tree.leaf_level
    d = tree.dim
    L = int(lv.max())
    lo = a << (L - lv)[:, None]
    hi = (a + 1) << (L - lv)[:, None]
    bad = set()
    for i, j in itertools.combinations(range(len(a)), 2):
        ov = np.minimum(hi[i], hi[j]) - np.maximum(lo[i], lo[j])
        if np.any(ov < 0):
            continue
        dim = int(np.sum(ov > 0))
        assert dim < d, "overlapping leaves"
        if (balance == "face" and dim == d - 1) or balance == "full":
            if abs(int(lv[i]) - int(lv[j])) >= 2:
                bad.add(i if lv[i] > lv[j] else j)
    return bad


@pytest.mark.parametrize("d,max_level,splits", [(1, 7, 12), (2, 5, 25), (3, 4, 12), (4, 3, 6)])
@pytest.mark.parametrize("balance", ["face", "full"])
def test_balance_matches_brute_force(d, max_level, splits, balance):
    rng = np.random.default_rng(d * 100 + max_level)
    n_unbalanced = 0
    for trial in range(6):
        leaves = [(np.zeros(d, np.int64), 0)]
        for _ in range(splits):
            cand = [i for i, (_, lv) in enumerate(leaves) if lv < max_level]
            # favour deep leaves so that imbalance is common
            w = np.array([4.0 ** leaves[i][1] for i in cand])
            i = cand[rng.choice(len(cand), p=w / w.sum())]
            a, lv = leaves.pop(i)
            leaves += children(d, a, lv)
        perm = rng.permutation(len(leaves))
        tree = tree_from(d, [leaves[i] for i in perm], balance)
        expected = brute_force_violations(tree, balance)
        small, direction = _balance_violations(tree)
        assert set(small.tolist()) == expected
        assert ("balance" in defect_codes(check_tree(tree))) == bool(expected)
        n_unbalanced += bool(expected)
        # the reported direction points at a neighbour >= 2 levels larger
        L = int(tree.leaf_level.max())
        lo = tree.leaf_anchor << (L - tree.leaf_level)[:, None]
        hi = (tree.leaf_anchor + 1) << (L - tree.leaf_level)[:, None]
        for b, dl in zip(small, direction):
            k = int(tree.leaf_level[b])
            assert np.any(dl != 0) and (balance == "full" or np.abs(dl).sum() == 1)
            cell = (tree.leaf_anchor[b] + dl) << (L - k)           # lowest corner of N
            owner = np.flatnonzero(np.all((lo <= cell) & (cell < hi), axis=1))
            assert len(owner) == 1 and tree.leaf_level[owner[0]] <= k - 2
    assert n_unbalanced >= 1  # the generator does produce unbalanced trees


def test_tree_tiling_defects():
    tree = uniform_tree(2, 2)
    a, lv = tree.leaf_anchor, tree.leaf_level
    assert check_tree(tree) == []
    c = defect_codes(check_tree(make_tree(2, a[1:], lv[1:])))
    assert c == {"tree-cover"}
    c = defect_codes(check_tree(make_tree(2, np.concatenate([a, a[3:4]]), np.append(lv, 2))))
    assert "tree-duplicate-leaf" in c and "tree-cover" in c
    # add the parent of leaf 0 as a leaf: it contains leaf 0 and three others
    parent = a[0] >> 1
    defects = check_tree(make_tree(2, np.concatenate([a, [parent]]), np.append(lv, 1)))
    assert {"tree-overlap", "tree-cover"} <= defect_codes(defects)
    assert f": {len(a)})" in next(m for m in defects if m.startswith("tree-overlap"))
    bad = a.copy()
    bad[5, 0] = 4
    assert defect_codes(check_tree(make_tree(2, bad, lv))) == {"tree-range"}
    assert defect_codes(check_tree(make_tree(2, a, lv, balance="corner"))) == {"tree-shape"}
    assert defect_codes(check_tree(make_tree(2, a, np.full(len(a), -1)))) == {"tree-range"}


def test_exact_cover_at_depth_60():
    """Exact integer volumes: one leaf at level 60 missing is noticed."""
    d = 2
    leaves = [(np.zeros(d, np.int64), 0)]
    for lv in range(60):  # refine towards the origin
        a, l0 = leaves.pop(0)
        leaves = children(d, a, l0) + leaves
    tree = tree_from(d, leaves, "face")
    assert check_tree(tree) == []
    assert tree.leaf_level.max() == 60
    assert defect_codes(check_tree(tree_from(d, leaves[1:], "face"))) == {"tree-cover"}


def test_assert_valid_tree():
    assert_valid_tree(uniform_tree(2, 1))
    with pytest.raises(AssertionError, match="balance"):
        assert_valid_tree(face_tree("face"))


def test_big_trees_are_fast():
    assert check_tree(uniform_tree(3, 5)) == []                     # 32768 leaves
    assert check_tree(uniform_tree(6, 2, balance="full")) == []     # 4096 leaves, 728 directions
    # deep d=6 tree: anchors need > 64 bits in total
    d = 6
    leaves = [(np.zeros(d, np.int64), 0)]
    for _ in range(12):
        a, l0 = leaves.pop(0)
        leaves = children(d, a, l0) + leaves
    tree = tree_from(d, leaves, "full")
    assert check_tree(tree) == []


def test_volume_allows_the_rounding_of_coordinates_far_from_the_origin():
    """A square 1e-7 wide near 1e3 whose bottom midpoint is rounded 2 ulps off the
    edge: its covered area is ~1e-6 off (relative) -- rounding, accepted -- while a
    missing triangle is still found."""
    from planar import ConvexPolygon, PlanarTriangulation
    c, L = 1000.0, 1e-7
    corners = np.array([[c, c], [c + L, c], [c + L, c + L], [c, c + L]])
    mid = np.array([c + L / 2, np.nextafter(np.nextafter(c, 0.0), 0.0)])     # 2 ulps below the edge
    centre = np.array([c + L / 2, c + L / 2])
    P = np.concatenate([corners, [mid, centre]])
    T = np.array([[0, 4, 5], [4, 1, 5], [1, 2, 5], [2, 3, 5], [3, 0, 5]])
    dom = ConvexPolygon(corners)
    tri = PlanarTriangulation(P, T, 4, domain=dom)
    assert check(tri) == []
    holed = PlanarTriangulation(P, T[1:], 4, domain=dom)
    assert check(holed) != []


# ----------------------------------------------------------------------------- claims (issue 19 §3)

def with_claims(tri, *, edges=None, lengths=None, total=None):
    """``tri`` again, claiming the given ``edges`` / ``edge_lengths`` / ``total_edge_length``
    (each defaults to the true one, computed by the generic extractor)."""
    from ndtree.triangulation import edge_lengths, unique_edges
    E = unique_edges(tri.simplices) if edges is None else np.asarray(edges)
    L = edge_lengths(tri.points, E) if lengths is None else np.asarray(lengths)
    out = Triangulation(tri.points, tri.simplices, tri.n_input, tree=tri.tree,
                        edges_fn=lambda: (E, L),
                        length_fn=None if total is None else (lambda: total))
    return out


@pytest.mark.parametrize("d", [1, 2, 3])
def test_edge_claims_of_a_valid_result_pass(d):
    tri = kuhn(d, 2)
    assert check(with_claims(tri)) == []
    true = with_claims(tri).total_edge_length
    assert check(with_claims(tri, total=true * (1 + 1e-14))) == []     # rounding, not a defect


@pytest.mark.parametrize("d", [2, 3])
def test_wrong_edge_list(d):
    from ndtree.triangulation import unique_edges
    tri = kuhn(d, 2)
    E = unique_edges(tri.simplices)
    far = np.array([[0, len(tri.points) - 1]])                        # opposite corners: in no simplex
    assert not (np.all(E == far, axis=1)).any()
    for bad in (np.concatenate([E, far]), E[1:], np.concatenate([E, E[:1]]), E[:, ::-1]):
        defects = check(with_claims(tri, edges=bad, lengths=np.ones(len(bad))))
        assert "edge-set" in defect_codes(defects), bad.shape
    msg = next(m for m in check(with_claims(tri, edges=np.concatenate([E, far]))) if m.startswith("edge-set"))
    assert f"(0, {len(tri.points) - 1})" in msg


def test_wrong_edge_lengths_and_total():
    from ndtree.triangulation import edge_lengths, unique_edges
    tri = kuhn(2, 2)
    E = unique_edges(tri.simplices)
    L = edge_lengths(tri.points, E)
    L2 = L.copy()
    L2[3] *= 1 + 1e-9
    defects = check(with_claims(tri, lengths=L2, total=L.sum()))
    assert defect_codes(defects) == {"edge-length"}
    assert listed(defects[0]) == [3]
    # without a total of its own the result sums its (wrong) lengths: both are reported
    assert defect_codes(check(with_claims(tri, lengths=L2))) == {"edge-length", "total-edge-length"}
    # the reported class: a total of 7320.568 where the simplices' edges sum to 7312.932
    assert defect_codes(check(with_claims(tri, total=L.sum() * 7320.568 / 7312.932))) == {"total-edge-length"}
    assert defect_codes(check(with_claims(tri, total=L.sum() + 1e-9))) == {"total-edge-length"}


def test_simplex_outside_its_leaf():
    import ndtree
    X = np.random.default_rng(3).random((40, 2))
    tri = ndtree.triangulate(X)
    assert check(tri, X) == []
    wrong = Triangulation(tri.points, tri.simplices, tri.n_input, tree=tri.tree)
    wrong.simplex_leaf = np.roll(tri.simplex_leaf, 1)
    c = codes(wrong, points=X)
    assert c == {"simplex-outside-leaf"}
    wrong.simplex_leaf = tri.simplex_leaf[1:]
    assert codes(wrong, points=X) == {"simplex-outside-leaf"}


@pytest.mark.parametrize("d,truncate,balance", [(1, False, "face"), (2, True, "full"), (3, False, "face"),
                                                (3, True, "full"), (4, False, "face")])
def test_ndtree_modes_pass_with_their_claims(d, truncate, balance):
    import ndtree
    X = np.random.default_rng(d).random((30 if d == 4 else 80, d))
    tri = ndtree.triangulate(X, truncate=truncate, balance=balance)
    assert tri.simplex_leaf is not None
    assert check(tri, X) == []


def _planar(points, triangles, variant, tree=None):
    from planar.domain import ConvexPolygon, convex_hull_ccw
    from planar.result import PlanarTriangulation
    P = np.asarray(points, dtype=np.float64)
    return PlanarTriangulation(P, triangles, len(P), tree, variant=variant,
                               domain=ConvexPolygon(P[convex_hull_ccw(P)]))


def test_angle_bounds_of_the_variants():
    eq = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.75]]                        # angles 56.3, 56.3, 67.4
    right = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]                      # 45, 45, 90 exactly
    for v in ("angle-bounded", "nonobtuse", "aligned"):
        assert check(_planar(eq, [[0, 1, 2]], v)) == []
    assert codes(_planar(right, [[0, 1, 2]], "angle-bounded")) == {"angle-bound"}
    assert codes(_planar(right, [[0, 1, 2]], "nonobtuse")) == {"angle-bound"}     # 90 is not < 90
    assert check(_planar(right, [[0, 1, 2]], "aligned")) == []                    # no promise
    # one ulp short of 90 degrees is acute: decided exactly, not by a tolerance
    acute = [[0.0, 0.0], [1.0, 0.0], [np.nextafter(0.0, 1.0) * 2 ** 60, 1.0]]
    assert check(_planar(acute, [[0, 1, 2]], "nonobtuse")) == []
    # 81 degrees breaks [36, 80]
    t = np.radians(81.0)
    wide = [[0.0, 0.0], [1.0, 0.0], [np.cos(t) * 0.8, np.sin(t) * 0.8]]
    assert codes(_planar(wide, [[0, 1, 2]], "angle-bounded")) == {"angle-bound"}


def test_angle_bounded_output_and_a_broken_one():
    from planar.angle_bounded import angle_bounded
    X = np.random.default_rng(0).random((20, 2))
    tri = angle_bounded(X)
    assert check(tri, X) == []
    P = tri.points.copy()
    T = tri.simplices
    s = tri.n_input + int(np.argmax(np.bincount(T.ravel())[tri.n_input:]))   # a Steiner vertex
    star = np.flatnonzero(np.any(T == s, axis=1))
    P[s] += 0.2 * (P[T[star[0]]].mean(axis=0) - P[s])                    # pulled into one triangle
    moved = type(tri)(P, T, tri.n_input, None, variant=tri.variant, domain=tri.domain)
    assert "angle-bound" in codes(moved, points=X)


def test_triangle_outside_its_square():
    P = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    one = _planar(P, [[0, 1, 2], [0, 2, 3]], "aligned", tree=uniform_tree(2, 0))
    assert check(one) == []
    four = _planar(P, [[0, 1, 2], [0, 2, 3]], "aligned", tree=uniform_tree(2, 1))
    defects = check(four)
    assert defect_codes(defects) == {"triangle-outside-square"}
    assert listed(defects[0]) == [0, 1]


@pytest.mark.parametrize("variant", ["basic", "aligned", "truncated", "nonobtuse"])
def test_planar_variants_pass_with_their_claims(variant):
    import planar
    X = np.random.default_rng(7).random((60, 2))
    tri = planar.triangulate(X, variant)
    assert planar.check(tri, X) == []


def test_planar_aligned_square_moved():
    """A rotated-frame result (Section 3's aligned row) whose tree is moved by half a
    square: its triangles straddle the moved squares."""
    import planar
    from ndtree.triangulation import Tree
    X = np.random.default_rng(8).random((60, 2))
    tri = planar.triangulate(X, "aligned")
    assert not tri.frame.is_identity
    t = tri.tree
    side = t.root_size * 2.0 ** -int(t.leaf_level.max())
    tri.tree = Tree(root_lo=t.root_lo + side / 2, root_size=t.root_size, leaf_anchor=t.leaf_anchor,
                    leaf_level=t.leaf_level, point_leaf=t.point_leaf, balance=t.balance,
                    truncate=t.truncate, floor_level=t.floor_level, n_input=t.n_input)
    assert "triangle-outside-square" in codes(tri, points=X)


def test_pair_input_and_type_error():
    tri = kuhn(2, 2)
    assert check((tri.points, tri.simplices)) == []
    assert check((tri.points, tri.simplices[1:])) != []
    with pytest.raises(TypeError, match="pair"):
        check(tri.points)
    with pytest.raises(TypeError):
        check(None)


def test_dot_signs_are_exact():
    from ndtree._check_exact import dot_signs
    o = np.zeros((3, 2))
    a = np.array([[1.0, 0.0]] * 3)
    tiny = np.nextafter(0.0, 1.0)
    b = np.array([[0.0, 1.0], [tiny, 1e300], [-tiny, 1.0]])
    assert dot_signs(a, o, b).tolist() == [0, 1, -1]


def test_validator_imports_no_construction_code():
    """The judging shares no code with the constructions it judges: the validator's
    modules import only numpy, each other and the thread runner, and the constructions
    import nothing from them."""
    import ast
    import pathlib
    root = pathlib.Path(__file__).resolve().parents[1]
    mine = {"check", "_check_exact", "_check_mesh", "_check_claims", "_check_rows", "_check_report", "_check_tree"}
    for name in mine:
        tree = ast.parse((root / "ndtree" / f"{name}.py").read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                assert node.module in mine | {"_threads"}, (name, node.module)
            elif isinstance(node, (ast.Import, ast.ImportFrom)) and not getattr(node, "level", 0):
                mods = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module]
                assert all(m.split(".")[0] in {"numpy", "math", "itertools", "__future__"} for m in mods), mods
    for path in list((root / "planar").rglob("*.py")) + list((root / "ndtree").rglob("*.py")):
        if path.stem in mine or path.stem == "__init__" or path.name == "domain.py":
            continue
        text = path.read_text()
        for bad in ("ndtree.check import _RowIndex", "_check_exact", "_check_mesh", "_check_claims", "_check_rows",
                    "_check_report", "_check_tree",
                    "from ndtree.check import _", "from .check import _"):
            assert bad not in text, (path.name, bad)


# --- the planar domain at the ends of float64: exact facet matching, no false positives
_ULP_CASES = {
    # two hull vertices one ulp apart, where float angles from the centre tie
    "ulp-hull-pair": [[0.8139124659736627, 0.3187013695626256], [0.0025037132871748025, 0.5717403752847331],
                      [0.345223800140011, 0.5903841584077582], [0.5035681814240742, 0.9567435177964857],
                      [0.26274938388839486, 0.9073818813779307], [0.9191386973310748, 0.5956495032744789],
                      [0.6222107135414439, 0.8579172470696854], [0.0025037132871748025, 0.5717403752847332]],
    # a triangle with a one-ulp side
    "ulp-triangle": [[0.6369616873214543, 0.2697867137638703], [0.04097352393619469, 0.016527635528529094],
                     [0.04097352393619468, 0.01652763552852909]],
    # hull edges 1e-300 long at magnitude 1: they vanish in the normalised frame
    "sep300-a": [[-0.9527729274559502, 0.9407079026446861], [-2e-300, 0.0], [-3e-300, 0.0],
                 [-0.0, 0.7040842465223761]],
    "sep300-b": [[0.5491637582486801, -0.5652013028913122], [0.017066387993202037, -0.9590740345274325],
                 [2e-300, -0.0], [3e-300, -0.0]],
}


@pytest.mark.parametrize("name", sorted(_ULP_CASES))
def test_convex_domain_judges_ulp_scale_boundaries_exactly(name):
    """Valid triangulations whose hull has ulp-short edges pass (each facet is matched
    to its hull edge exactly); the same triangle flipped inward is still caught."""
    import planar
    P = np.array(_ULP_CASES[name])
    tri = planar.delaunay(P)
    assert check(tri, P) == []
    flipped = planar.PlanarTriangulation(tri.points, tri.triangles[:, ::-1], len(P), domain=tri.domain)
    assert "boundary-inward" in defect_codes(check(flipped, P)) or \
        "inverted" in " ".join(check(flipped, P))


# ----------------------------------------------------------------------------- tree check in Z-order

def _chain_tree(d, depth, rng):
    """Refine one random child per level down to ``depth``: deep, often unbalanced."""
    leaves = [(np.zeros(d, np.int64), 0)]
    for _ in range(depth):
        i = len(leaves) - 1 - int(rng.integers(min(len(leaves), 2 ** d)))
        a, lv = leaves.pop(i)
        leaves += children(d, a, lv)
    perm = rng.permutation(len(leaves))
    return [leaves[i] for i in perm]


@pytest.mark.parametrize("d,depth", [(1, 62), (2, 31), (2, 32), (3, 21), (3, 22), (7, 9), (8, 7)])
@pytest.mark.parametrize("balance", ["face", "full"])
def test_tree_check_zorder_matches_rows_at_the_key_width(d, depth, balance, monkeypatch):
    """At and just beyond 63 key bits (d * depth) the Z-order check and the row-lookup
    check give the same defects, and the balance violations equal the brute force, on
    valid, unbalanced and corrupted (duplicate, nested, missing leaf) trees."""
    import importlib
    chk = importlib.import_module("ndtree._check_tree")
    rng = np.random.default_rng(d * 1000 + depth)
    for trial in range(3):
        leaves = _chain_tree(d, depth, rng)
        anchors = np.array([a for a, _ in leaves], np.int64)
        levels = np.array([lv for _, lv in leaves], np.int64)
        parent_of_0 = (anchors[0] >> 1, levels[0] - 1)
        variants = [
            (anchors, levels),
            (np.concatenate([anchors, anchors[2:3]]), np.append(levels, levels[2])),
            (np.concatenate([anchors, parent_of_0[0][None]]), np.append(levels, parent_of_0[1])),
            (anchors[1:], levels[1:]),
        ]
        for a, lv in variants:
            tree = make_tree(d, a, lv, balance=balance)
            fast = check_tree(tree)
            with monkeypatch.context() as mp:
                mp.setattr(chk, "morton_fits", lambda *args: False)
                slow = check_tree(tree)
            assert fast == slow
        tree = make_tree(d, anchors, levels, balance=balance)
        small, direction = _balance_violations(tree)
        assert np.all(np.diff(small) > 0)
        if len(anchors) <= 200:   # the brute force is quadratic
            assert set(small.tolist()) == brute_force_violations(tree, balance)


def test_convex_polygon_holds_its_own_vertices_across_ulp_short_edges():
    # a thin quadrilateral with two edges one ulp long: normalising the vertices
    # rounds those edges to arbitrary directions, whose lines cut off the far vertices
    from planar.domain import ConvexPolygon
    V = np.array([[0.0054576273035222824, 0.08328263276880031], [0.47067000506544227, 0.7732647882168812],
                  [0.4706700050654423, 0.7732647882168813], [0.005457627303522283, 0.08328263276880032]])
    dom = ConvexPolygon(V)
    assert dom.contains(V).all()
    assert dom.contains(V.mean(axis=0)[None]).all()
    far = V[1] + 1e-3 * (V[1] - V[0])            # beyond the thin end: outside
    assert not dom.contains(far[None]).any()
    side = V.mean(axis=0) + [0.01, -0.01]        # off the long side: outside
    assert not dom.contains(side[None]).any()


# --- the facet pass for vertex ids too wide to pack (d >= 4 with many vertices)

@pytest.mark.parametrize("d", [2, 3, 4])
def test_facet_rows_pass_judges_as_the_packed_pass(d, monkeypatch):
    """With the packed keys made impossible (``_KEY_BITS``) and buckets made tiny
    (``BUCKET_ITEMS``), the row pass gives the same defects as the packed pass on a
    valid triangulation and on each corruption: dropped, duplicated, folded."""
    import ndtree
    import ndtree._check_mesh as cm
    P = np.random.default_rng(d).random((40 if d < 4 else 12, d))
    tri = ndtree.triangulate(P, truncate=True)
    S = tri.simplices
    cases = {"valid": S, "dropped": S[1:], "duplicated": np.concatenate([S, S[5:6]]),
             "flipped": np.concatenate([S[:3], S[3:4, [1, 0] + list(range(2, d + 1))], S[4:]])}
    packed = {k: codes((tri.points, v)) for k, v in cases.items()}
    monkeypatch.setattr(cm, "_KEY_BITS", 4)
    monkeypatch.setattr(cm, "BUCKET_ITEMS", 64)
    assert cm.facet_pass(np.sort(S, axis=1), np.zeros(len(S), np.uint8), len(tri.points)) is None
    rows = {k: codes((tri.points, v)) for k, v in cases.items()}
    assert rows == packed
    assert rows["valid"] == set() and rows["dropped"] and rows["duplicated"] and rows["flipped"]
