"""ndtree.improve: Steiner vertices removed by half-edge collapses (Section 6's local
optimisation), judged by the validator, by brute-force geometry and by the rules the
collapses must keep (exact orientation, the covered box, the total length, an angle
bound)."""
import itertools
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, strategies as st

import ndtree
from ndtree.check import Box
from ndtree.improve import dihedral_angles, triangle_angles
from ndtree.predicates import exact_det_sign, integer_det_signs, simplex_orientation
from ndtree.triangulation import Triangulation

import datasets


def _bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def _snapshot(tri):
    return np.array(tri.points, copy=True), np.array(tri.simplices, copy=True)


def _angles_brute(P, S):
    """Angles of every simplex computed independently of the module: for d = 2 the law
    of cosines, for d = 3 the angle at each edge between the other two vertices
    projected onto the plane orthogonal to the edge."""
    P = np.asarray(P, dtype=np.float64)
    X = P[S]
    if P.shape[1] == 2:
        out = []
        for i in range(3):
            a, b, c = X[:, i], X[:, (i + 1) % 3], X[:, (i + 2) % 3]
            u, w = b - a, c - a
            cos = np.einsum("ij,ij->i", u, w) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
            out.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
        return np.stack(out, axis=1)
    out = []
    for i, j in itertools.combinations(range(4), 2):
        k, l = (m for m in range(4) if m not in (i, j))
        e = X[:, j] - X[:, i]
        e = e / np.linalg.norm(e, axis=1, keepdims=True)

        def perp(p):
            r = p - X[:, i]
            return r - np.einsum("ij,ij->i", r, e)[:, None] * e

        a, b = perp(X[:, k]), perp(X[:, l])
        cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        out.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return np.stack(out, axis=1)


# ----------------------------------------------------------------------------- end to end

SIZES = {2: 120, 3: 40}


@pytest.mark.parametrize("truncate", [False, True])
@pytest.mark.parametrize("name", ["uniform", "clustered", "grid_corners", "collinear"])
@pytest.mark.parametrize("d", [2, 3])
def test_improved_triangulation_is_valid_shorter_and_keeps_the_input(d, name, truncate):
    pts = datasets.make(name, SIZES[d], d, seed=3)
    tri = ndtree.triangulate(pts, truncate=truncate)
    before_P, before_S = _snapshot(tri)
    out = ndtree.improve(tri)
    assert ndtree.check(out, pts) == []                 # the domain it carries: the root cube
    assert ndtree.check(out, pts, domain=Box.root_cube(tri.tree)) == []
    n = len(pts)
    assert out.n_input == n
    assert np.array_equal(_bits(out.points[:n]), _bits(pts))
    assert out.total_edge_length <= tri.total_edge_length
    assert out.n_steiner <= tri.n_steiner
    if name == "uniform":
        assert out.n_steiner < tri.n_steiner
        assert out.total_edge_length < tri.total_edge_length
    # every Steiner point left is one of the input triangulation's, in the same order
    kept = out.points[n:]
    rows = {tuple(r) for r in _bits(tri.points[n:]).tolist()}
    assert all(tuple(r) in rows for r in _bits(kept).tolist())
    # the input is untouched
    assert np.array_equal(_bits(tri.points), _bits(before_P))
    assert np.array_equal(tri.simplices, before_S)
    assert ndtree.check(tri, pts) == []
    assert out.variant == tri.variant and out.tree is None
    s = out.stats
    assert s["steiner_before"] == tri.n_steiner and s["steiner_after"] == out.n_steiner
    assert s["total_length_before"] == tri.total_edge_length
    assert s["total_length_after"] == out.total_edge_length
    assert s["removed"] == tri.n_steiner - out.n_steiner
    key = "dihedral" if d == 3 else "angle"
    A = _angles_brute(out.points, out.simplices)
    assert s[f"{key}_min_after"] == pytest.approx(A.min(), abs=1e-6)
    assert s[f"{key}_max_after"] == pytest.approx(A.max(), abs=1e-6)


@pytest.mark.parametrize("d", [2, 3])
def test_deterministic(d):
    pts = datasets.make("clustered", SIZES[d], d, seed=5)
    a = ndtree.improve(ndtree.triangulate(pts, truncate=True))
    b = ndtree.improve(ndtree.triangulate(pts, truncate=True))
    assert np.array_equal(_bits(a.points), _bits(b.points))
    assert np.array_equal(a.simplices, b.simplices)
    assert a.total_edge_length == b.total_edge_length


def test_improving_an_improved_result_stays_valid():
    pts = datasets.make("uniform", 200, 2, seed=1)
    once = ndtree.improve(ndtree.triangulate(pts))
    twice = ndtree.improve(once)
    assert ndtree.check(twice, pts) == []
    assert twice.total_edge_length <= once.total_edge_length
    assert twice.n_steiner <= once.n_steiner


def test_higher_dimension():
    pts = datasets.make("uniform", 10, 4, seed=2)
    tri = ndtree.triangulate(pts, truncate=True)
    out = ndtree.improve(tri)
    assert ndtree.check(out, pts) == []
    assert out.n_steiner < tri.n_steiner
    assert out.total_edge_length < tri.total_edge_length


def test_rounds_time_limit_and_progress():
    pts = datasets.make("uniform", 150, 2, seed=4)
    tri = ndtree.triangulate(pts)
    seen = []
    one = ndtree.improve(tri, max_rounds=1, progress=lambda r, k: seen.append((r, k)))
    assert one.stats["rounds"] == 1 and seen == [(1, one.stats["removed"])]
    assert 0 < one.stats["removed"] < tri.n_steiner
    assert ndtree.check(one, pts) == []
    full = ndtree.improve(tri)
    assert full.n_steiner < one.n_steiner
    for none in (ndtree.improve(tri, max_rounds=0), ndtree.improve(tri, time_limit=0)):
        assert none.stats["rounds"] == 0 and none.n_steiner == tri.n_steiner
        assert np.array_equal(none.simplices, tri.simplices)
        assert none.total_edge_length == tri.total_edge_length
        assert ndtree.check(none, pts) == []


# ----------------------------------------------------------------------------- angle bounds

@pytest.mark.parametrize("d", [2, 3])
def test_angle_bound_is_kept(d):
    pts = datasets.make("grid_corners", SIZES[d], d, seed=7)     # the input's angles: [18.4, 126]
    tri = ndtree.triangulate(pts)
    A0 = _angles_brute(tri.points, tri.simplices)
    bound = (float(A0.min()) - 1e-9, float(A0.max()) + 1e-9)
    free = ndtree.improve(tri, dihedral=None)
    kept = ndtree.improve(tri, dihedral=bound)
    assert ndtree.check(kept, pts) == []
    A = _angles_brute(kept.points, kept.simplices)
    assert A.min() >= bound[0] - 1e-7 and A.max() <= bound[1] + 1e-7
    assert kept.n_steiner < tri.n_steiner                 # the bound still leaves moves
    Af = _angles_brute(free.points, free.simplices)
    assert Af.min() < bound[0] or Af.max() > bound[1]     # and it is what kept the angles
    assert kept.total_edge_length <= tri.total_edge_length


@pytest.mark.parametrize("d", [2, 3])
def test_angle_bound_of_the_input(d):
    pts = datasets.make("uniform", SIZES[d], d, seed=8)
    tri = ndtree.triangulate(pts, truncate=True)
    A0 = _angles_brute(tri.points, tri.simplices)
    out = ndtree.improve(tri, dihedral="input")
    assert ndtree.check(out, pts) == []
    A = _angles_brute(out.points, out.simplices)
    assert A.min() >= A0.min() - 1e-7 and A.max() <= A0.max() + 1e-7
    assert out.n_steiner < tri.n_steiner
    with pytest.raises(ValueError, match="'input'"):
        ndtree.improve(tri, dihedral="worst")


@pytest.mark.parametrize("d", [2, 3])
def test_infeasible_angle_bound_is_refused(d):
    pts = datasets.make("uniform", SIZES[d], d, seed=7)
    tri = ndtree.triangulate(pts)
    worst = float(_angles_brute(tri.points, tri.simplices).min())
    with pytest.raises(ValueError, match="does not meet.*smallest angle"):
        ndtree.improve(tri, dihedral=(worst + 1.0, 180.0))


def test_bad_arguments():
    tri = ndtree.triangulate(datasets.make("uniform", 20, 2, seed=1))
    for bad in [(10.0, 5.0), (-1.0, 90.0), (0.0, 181.0), "ab", (1.0,)]:
        with pytest.raises(ValueError, match="dihedral"):
            ndtree.improve(tri, dihedral=bad)
    with pytest.raises(ValueError, match="max_rounds"):
        ndtree.improve(tri, max_rounds=-1)
    with pytest.raises(ValueError, match="time_limit"):
        ndtree.improve(tri, time_limit="soon")
    with pytest.raises(ValueError, match="progress"):
        ndtree.improve(tri, progress=3)
    four = ndtree.triangulate(datasets.make("uniform", 5, 4, seed=1))
    with pytest.raises(ValueError, match="d = 4"):
        ndtree.improve(four, dihedral=(0.0, 180.0))
    other = Triangulation(tri.points, tri.simplices, tri.n_input)
    other.domain = object()
    with pytest.raises(ValueError, match="box"):
        ndtree.improve(other)
    with pytest.raises(ValueError, match="Triangulation"):
        ndtree.improve((tri.points, tri.simplices))


# ----------------------------------------------------------------------------- hand-made meshes

def _brute_moves(P, S, v):
    """Every collapse of ``v`` by brute force: ``(gain, all new simplices positive (float
    determinants, far from zero here), link condition holds (vertex level), u)``."""
    P = np.asarray(P, dtype=np.float64)
    star = S[(S == v).any(axis=1)]
    nb = sorted(set(star.ravel().tolist()) - {v})
    edges = {tuple(sorted(e)) for s in S.tolist() for e in itertools.combinations(s, 2)}
    adj = lambda a: {b for e in edges for b in e if a in e} - {a}
    out = []
    for u in nb:
        new = star[~(star == u).any(axis=1)].copy()
        new[new == v] = u
        det = np.linalg.det(P[new][:, 1:] - P[new][:, :1])
        removed = sum(np.linalg.norm(P[w] - P[v]) for w in nb)
        added = sum(np.linalg.norm(P[w] - P[u]) for w in nb if w != u and tuple(sorted((u, w))) not in edges)
        common = adj(u) & adj(v)
        link = set(star[(star == u).any(axis=1)].ravel().tolist()) - {u, v}
        out.append((removed - added, bool((det > 1e-9).all()), common == link, u))
    return sorted(out, key=lambda m: (-m[0], m[3]))


# a unit square: corners and five input points, one Steiner point (row 9) whose every
# shortening collapse inverts a triangle (its link is far from convex); found by a
# random search over Delaunay triangulations of dyadic points
SQUARE = ([[0.0, 0.0], [0.0, 1.0], [0.0625, 0.375], [0.125, 0.0625], [0.5, 0.25], [0.625, 0.3125],
           [0.8125, 0.5], [1.0, 0.0], [1.0, 1.0], [0.4375, 0.125]],
          [[2, 1, 0], [2, 5, 1], [7, 9, 0], [5, 9, 7], [8, 6, 7], [6, 5, 7], [6, 8, 1], [5, 6, 1],
           [3, 2, 0], [9, 3, 0], [3, 9, 2], [2, 4, 5], [4, 9, 5], [9, 4, 2]])

# the unit cube: corners and four input points, one Steiner point (row 12) every
# collapse of which inverts a tetrahedron
CUBE = ([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 1.0, 1.0], [0.375, 1.0, 1.0],
         [0.4375, 0.0, 0.125], [0.6875, 0.625, 0.625], [0.6875, 0.625, 0.6875], [1.0, 0.0, 0.0],
         [1.0, 0.0, 1.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.375, 0.125, 0.75]],
        [[12, 6, 9, 8], [6, 12, 3, 2], [6, 4, 10, 2], [4, 6, 10, 11], [4, 6, 3, 2], [4, 12, 9, 1],
         [12, 4, 3, 1], [5, 12, 2, 0], [5, 12, 6, 2], [5, 6, 10, 2], [6, 5, 10, 8], [12, 5, 6, 8],
         [12, 5, 9, 1], [5, 12, 9, 8], [12, 5, 1, 0], [12, 7, 6, 3], [7, 4, 6, 3], [4, 7, 12, 3],
         [7, 12, 6, 9], [7, 4, 12, 9], [6, 7, 9, 11], [7, 4, 9, 11], [4, 7, 6, 11], [9, 6, 11, 8],
         [6, 10, 11, 8], [3, 12, 1, 2], [12, 1, 2, 0], [5, 2, 8, 0], [10, 5, 2, 8]])


@pytest.mark.parametrize("mesh", [SQUARE, CUBE], ids=["square", "cube"])
def test_a_collapse_that_would_invert_is_refused(mesh):
    P, S = np.array(mesh[0]), np.array(mesh[1])
    n = len(P) - 1
    tri = Triangulation(P, S, n)
    assert ndtree.check(tri) == []
    moves = _brute_moves(P, S, n)
    # shortening moves the link condition allows, refused by orientation alone
    assert any(gain > 0.1 and link and not ok for gain, ok, link, _ in moves)
    assert not any(ok and gain > 0 for gain, ok, _, _ in moves)
    out = ndtree.improve(tri)
    assert out.n_steiner == 1
    assert sorted(map(sorted, out.simplices.tolist())) == sorted(map(sorted, S.tolist()))
    assert ndtree.check(out) == []


def test_a_valid_collapse_in_a_hand_made_mesh_is_taken():
    P = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]])
    S = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    out = ndtree.improve(Triangulation(P, S, 4))
    assert out.n_steiner == 0 and len(out.simplices) == 2
    assert ndtree.check(out) == []
    assert out.total_edge_length == pytest.approx(4 + np.sqrt(2))


def test_a_boundary_vertex_stays_on_the_boundary():
    """v on the bottom side: collapsing it into the interior point c removes the most
    length and passes the orientation (no simplex is left to orient) and link tests, but
    uncovers the triangle under c; only collapses along the side keep the square."""
    P = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.3], [0.5, 0.0]])
    S = np.array([[0, 5, 4], [5, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    tri = Triangulation(P, S, 5)
    assert ndtree.check(tri) == []
    moves = _brute_moves(P, S, 5)
    assert moves[0][3] == 4 and moves[0][1:3] == (True, True)
    out = ndtree.improve(tri, dihedral=None)      # the collapse leaves the input's angle range
    assert out.n_steiner == 0
    assert ndtree.check(out) == []
    assert {tuple(sorted(t)) for t in out.simplices.tolist()} >= {(0, 1, 4)}
    assert ndtree.improve(tri).n_steiner == 1     # by default no angle gets worse than the input's


# ----------------------------------------------------------------------------- property test

@st.composite
def small_sets(draw):
    d = draw(st.sampled_from([2, 3]))
    n = draw(st.integers(2, 40 if d == 2 else 25))
    seed = draw(st.integers(0, 2 ** 31))
    kind = draw(st.sampled_from(["uniform", "dyadic", "faces", "clusters"]))
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        P = rng.random((n, d))
    elif kind == "dyadic":
        P = rng.integers(0, 9, (n, d)) / 8.0
    elif kind == "faces":
        P = rng.random((n, d))
        P[np.arange(n), rng.integers(0, d, n)] = rng.integers(0, 2, n)
    else:
        P = rng.random((1, d)) + 10.0 ** -rng.integers(1, 8) * rng.random((n, d))
    P = np.unique(P, axis=0)
    if len(P) < 2:
        P = np.array([[0.0] * d, [1.0] * d])
    return P, draw(st.booleans())


@given(small_sets())
def test_property_improved_meshes_are_valid(case):
    P, truncate = case
    tri = ndtree.triangulate(P, truncate=truncate)
    out = ndtree.improve(tri)
    assert ndtree.check(out, P) == []
    assert out.total_edge_length <= tri.total_edge_length
    assert out.n_steiner <= tri.n_steiner


# ----------------------------------------------------------------------------- angles and predicates

def test_dihedral_angles_of_known_tetrahedra():
    corner = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    a = dihedral_angles(corner, [[0, 1, 2, 3], [1, 0, 2, 3]])
    ref = np.degrees(np.arccos(1 / np.sqrt(3)))
    assert np.allclose(a[0], [90, 90, 90, ref, ref, ref], atol=1e-12)
    assert np.allclose(sorted(a[1]), sorted(a[0]), atol=1e-12)      # either orientation
    regular = np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]])
    assert np.allclose(dihedral_angles(regular * 1e200, [[0, 1, 2, 3]]), np.degrees(np.arccos(1 / 3)))
    assert np.allclose(dihedral_angles(regular * 1e-200, [[0, 1, 2, 3]]), np.degrees(np.arccos(1 / 3)))
    rng = np.random.default_rng(0)
    X = rng.random((500, 3))
    T = np.array([rng.permutation(500)[:4] for _ in range(300)])
    assert np.allclose(dihedral_angles(X, T), _angles_brute(X, T), atol=1e-6)
    with pytest.raises(ValueError):
        dihedral_angles(X, [[0, 1, 2, 500]])


def test_triangle_angles():
    rng = np.random.default_rng(1)
    X = rng.random((300, 2))
    T = np.array([rng.permutation(300)[:3] for _ in range(200)])
    A = triangle_angles(X, T)
    assert np.allclose(A.sum(axis=1), 180.0)
    assert np.allclose(A, _angles_brute(X, T), atol=1e-6)


def _fraction_sign(x):
    d = x.shape[1]
    return exact_det_sign([[Fraction(float(x[j, c])) - Fraction(float(x[0, c])) for c in range(d)]
                           for j in range(1, d + 1)])


@pytest.mark.parametrize("d", [1, 2, 3, 4])
def test_integer_det_signs_match_rational_elimination(d):
    rng = np.random.default_rng(d)
    for scale in (1.0, 2.0 ** -60, 3e-300, 1e200, 5e-324):
        X = rng.integers(-3, 4, (300, d + 1, d)).astype(float) * scale
        X[::3] += rng.random((100, d + 1, d)) * 1e-17 * scale
        X[1::5] = -X[1::5]
        want = np.array([_fraction_sign(x) for x in X])
        assert np.array_equal(integer_det_signs(X), want)
        assert np.array_equal(simplex_orientation(X), want)
        assert (want == 0).any() and (want != 0).any()


def _link_condition_brute(S, u, v):
    """Lk(u) & Lk(v) == Lk(uv) over the faces of every dimension, by sets of frozensets."""
    faces = {frozenset(c) for s in S.tolist() for k in range(1, len(s) + 1) for c in itertools.combinations(s, k)}

    def link(*xs):
        xs = set(xs)
        return {f - xs for f in faces if xs <= f and len(f) > len(xs)}

    return (link(u) & link(v)) == link(u, v)


# a Delaunay tetrahedralisation of the cube whose edge (2, 5) passes the link condition at
# the vertex level (the common neighbours of 2 and 5 are Lk(2 5)'s vertices) but fails it
# at the edge level
EDGE_LEVEL = ([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 1.0, 1.0], [0.8125, 0.9375, 0.125],
               [0.8125, 0.9375, 0.625], [0.875, 0.1875, 0.125], [1.0, 0.0, 0.0], [1.0, 0.0, 1.0],
               [1.0, 1.0, 0.0], [1.0, 1.0, 1.0]],
              [[6, 5, 8, 10], [5, 6, 9, 10], [5, 6, 8, 1], [5, 6, 1, 0], [6, 5, 2, 0], [4, 5, 9, 2],
               [6, 4, 9, 2], [4, 6, 5, 2], [6, 4, 5, 9], [5, 1, 2, 0], [3, 5, 1, 2], [5, 3, 10, 2],
               [9, 5, 10, 2], [5, 8, 10, 1], [3, 5, 10, 1], [6, 2, 7, 0], [9, 6, 2, 7], [6, 8, 1, 7],
               [1, 6, 7, 0], [8, 6, 10, 7], [6, 9, 10, 7]])


def test_link_condition_matches_brute_force():
    from ndtree._improve_link import link_ok, link_ok_full
    from ndtree._improve_moves import Stars
    from ndtree._improve_select import independent_set, vertex_rank
    from ndtree.triangulation import edge_lengths, unique_edges

    meshes = [(np.array(SQUARE[0]), np.array(SQUARE[1]), 9), (np.array(CUBE[0]), np.array(CUBE[1]), 12),
              (np.array(EDGE_LEVEL[0]), np.array(EDGE_LEVEL[1]), 5), (np.array(EDGE_LEVEL[0]), np.array(EDGE_LEVEL[1]), 2)]
    for d, seed in ((2, 1), (3, 2)):
        tri = ndtree.triangulate(datasets.make("uniform", 12 if d == 3 else 30, d, seed=seed))
        meshes.append((np.asarray(tri.points), np.asarray(tri.simplices), tri.n_input))
    failing = edge_level = 0
    for P, S, n in meshes:
        steiner = np.zeros(len(P), dtype=bool)
        steiner[n:] = True
        E = unique_edges(S)
        if len(P) == len(EDGE_LEVEL[0]):          # v = vertex n alone, the others as targets
            taken = np.zeros(len(P), dtype=bool)
            taken[n] = True
        else:
            taken = independent_set(S, steiner, vertex_rank(len(P), E, edge_lengths(P, E)))
        st = Stars(S, taken)
        want = np.array([_link_condition_brute(S, u, st.V[g]) for g, u in zip(st.pg, st.pu)])
        assert np.array_equal(link_ok_full(S, st, np.arange(len(st.pg))), want)
        for q in range(int(st.deg.max())):          # the fast path takes one move per group
            moves = (st.nb_start + q)[st.deg > q]
            assert np.array_equal(link_ok(S, st, moves), want[moves])
        failing += int((~want).sum())
        if len(P) == len(EDGE_LEVEL[0]):
            edge_level += int(not want[np.flatnonzero(st.pu == (2 if n == 5 else 5))[0]])
    assert failing > 0                   # the meshes include moves the condition refuses
    assert edge_level == 2               # ... and (2, 5), refused above the vertex level


@pytest.mark.parametrize("d", [2, 3])
def test_facet_filter_signs_match_simplex_orientation(d):
    """The per-facet orientation filter against the exact predicate on the full rows:
    random rows, rows made flat (the target on the facet's hyperplane, dyadic so the
    coordinates are exact) and nearly flat, at several scales."""
    from ndtree._improve_facets import FacetPlanes, scaled_points
    rng = np.random.default_rng(d)
    for scale in (1.0, 1e-200, 1e200, 2.0 ** -40):
        m = 400
        P = rng.integers(0, 9, (m * (d + 2), d)) / 8.0
        P[: m * (d + 2) // 2] += rng.random((m * (d + 2) // 2, d)) * 1e-15
        P *= scale
        SR = np.arange(m * (d + 1)).reshape(m, d + 1)
        col = rng.integers(0, d + 1, m)
        u = m * (d + 1) + rng.integers(0, m, m)
        others = SR[np.arange(d + 1)[None, :] != col[:, None]].reshape(m, d)
        planes = FacetPlanes(P, scaled_points(P, scale), SR, col, others)
        got = planes.signs(np.arange(m), u)
        R = SR.copy()
        R[np.arange(m), col] = u
        want = simplex_orientation(P[R])
        assert np.array_equal(got, want)
        assert (want == 0).any() and (want > 0).any() and (want < 0).any()
    tiny = np.array([[1e-300, 1.0], [0.5, 0.25]])
    assert scaled_points(tiny, 1e200) is tiny          # scaling would round 1e-300: kept
    assert np.array_equal(scaled_points(tiny, 1.0) * 2, tiny)
