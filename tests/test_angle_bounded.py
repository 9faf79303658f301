"""The angle-bounded quadtree triangulation (Section 3.2, Theorem 4): tiles, tree, output.

The validator (ndtree.check) is the oracle for validity; the tree is checked against
brute-force statements of its defining rules (strengthened balance, well separation,
uniform blocks) and the tile table against the rule that builds side points.
"""
import numpy as np
import pytest

from ndtree.check import check
from planar.angle_bounded import tiles as _tiles
from planar.angle_bounded import REACH, Frame, angle_bounded, corner_bits, gap_for, separated_tree
from planar.result import triangle_angles

import datasets

#: Tile angles (Fig. 6 replacement, see planar/angle_bounded/tiles.py): every tile triangle lies
#: within the paper's [36, 80].
TILE_LO, TILE_HI = 36.0, 80.0

#: The whole triangulation, after warping and the local optimisation, keeps every
#: angle in the paper's [36, 80], also in output coordinates: where float64
#: rounding of the rotated Steiner points matters (tiles only ~100 ulps across, as
#: for the catalogue's ``tiny_separation``, pairs 1e-12 apart) the optimisation
#: runs once more on the output (``stats["rounding_violations"]``).
OUT_LO, OUT_HI = 36.0, 80.0

DATASETS = ["uniform", "clustered", "grid_corners", "root_faces", "collinear", "cocircular",
            "tiny_separation", "huge", "tiny", "mixed_scales", "offset_far"]


def _catalogue(name, n, seed=0):
    return datasets.make(name, n, 2, seed)


# ----------------------------------------------------------------------------- tiles

@pytest.mark.parametrize("cfg", range(16))
def test_tile_angles_within_paper_bounds(cfg):
    t = _tiles.TILES[cfg]
    a = triangle_angles(t.points(), t.tris)
    assert a.min() >= TILE_LO and a.max() <= TILE_HI, (cfg, a.min(), a.max())


@pytest.mark.parametrize("cfg", range(16))
def test_tile_is_a_triangulation_of_the_unit_square_with_the_rule_boundary(cfg):
    t = _tiles.TILES[cfg]
    P = t.points()
    V = P[t.tris]
    cross = ((V[:, 1, 0] - V[:, 0, 0]) * (V[:, 2, 1] - V[:, 0, 1])
             - (V[:, 1, 1] - V[:, 0, 1]) * (V[:, 2, 0] - V[:, 0, 0]))
    assert np.all(cross > 0)                                   # counter-clockwise, non-degenerate
    np.testing.assert_allclose(cross.sum() / 2, 1.0, rtol=1e-12)   # covers the unit square once
    bits = [(cfg >> k) & 1 for k in range(4)]
    on_boundary = np.any((t.grid == 0) | (t.grid == 4), axis=1)
    got = {tuple(r) for r in t.grid[on_boundary]}
    want = {tuple(r) for r in _tiles.tile_boundary(bits)}
    assert got == want
    # interior vertices strictly inside
    assert np.all((t.interior > 0) & (t.interior < 1))
    # every boundary edge of the tile lies on the square's boundary
    e = np.concatenate([t.tris[:, [0, 1]], t.tris[:, [1, 2]], t.tris[:, [2, 0]]])
    key = np.sort(e, axis=1)
    _, idx, cnt = np.unique(key, axis=0, return_index=True, return_counts=True)
    once = key[idx[cnt == 1]]
    mid = P[once].mean(axis=1)
    assert np.all(np.any(np.isclose(mid, 0) | np.isclose(mid, 1), axis=1))


def test_unequal_corner_segments_are_infeasible_as_the_tiles_docstring_says():
    """The law-of-sines bound behind the corner rule: |cA| / l stays in [0.73, 1.37]."""
    alpha = np.radians(np.linspace(36, 54, 181))[:, None]
    beta = np.radians(np.linspace(36, 80, 441))[None, :]
    gamma = np.pi - alpha - beta
    ok = (gamma >= np.radians(36)) & (gamma <= np.radians(80))
    ratio = np.sin(beta) / np.sin(alpha + beta)
    assert ratio[ok].min() > 0.72 and ratio[ok].max() < 1.38
    assert ratio[ok].max() / ratio[ok].min() < 2          # so segments 1/2 and 1 cannot meet


# ----------------------------------------------------------------------------- tree

def _leaf_boxes(tree):
    s = np.ldexp(1.0, -tree.leaf_level)
    lo = tree.leaf_anchor * s[:, None]
    return lo, lo + s[:, None], s


@pytest.mark.parametrize("name", ["uniform", "clustered", "grid_corners", "collinear", "mixed_scales"])
def test_tree_rules_brute_force(name):
    P = _catalogue(name, 40)
    fr = Frame(P)
    G = fr.to_grid(P)
    tree = separated_tree(G, fr.m, gap=gap_for(1.0))
    lo, hi, s = _leaf_boxes(tree)
    # the leaves tile the row exactly
    np.testing.assert_allclose((s * s).sum(), fr.m, rtol=1e-12)
    # strengthened balance: touching leaves (closed boxes meet) differ by <= 1 level
    touch = np.all((lo[:, None, :] <= hi[None, :, :]) & (lo[None, :, :] <= hi[:, None, :]), axis=2)
    dl = np.abs(tree.leaf_level[:, None] - tree.leaf_level[None, :])
    assert not np.any(touch & (dl > 1))
    # well separation: no other point in the 3 x 3 block of a point's separated square
    # nor within the gap (Chebyshev, in units of the square), and the 3 x 3 block
    # consists of leaves of that size (the square itself split once)
    for p in range(len(P)):
        lv, c = tree.point_level[p], tree.point_cell[p]
        cell = np.floor(G * 2.0 ** lv).astype(np.int64)
        near = np.all(np.abs(cell - c) <= 1, axis=1)
        assert near.sum() == 1
        d = np.abs(G - G[p]).max(axis=1) * 2.0 ** lv
        d[p] = np.inf
        assert d.min() >= gap_for(1.0)
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                q = c + np.array([dx, dy])
                if dx == 0 and dy == 0:
                    kids = 2 * q + np.array([[0, 0], [1, 0], [0, 1], [1, 1]])
                    assert np.all(tree.leaf_of(np.full(4, lv + 1), kids) >= 0)
                else:
                    assert tree.leaf_of(np.array([lv]), q[None])[0] >= 0


def test_reach_covers_the_split_square():
    """Every point of a split square has a vertex of the four child tiles (all
    coarse: the block around the square is uniform) within Chebyshev REACH."""
    from scipy.spatial import cKDTree
    t = _tiles.TILES[0]
    V = t.points()
    C = np.concatenate([(V + o) / 2 for o in [(0, 0), (1, 0), (0, 1), (1, 1)]])
    g = np.linspace(0, 1, 601)
    Q = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    _, j = cKDTree(C).query(Q)                      # the warp takes the Euclidean nearest
    cheb = np.abs(Q - C[j]).max(axis=1)
    assert cheb.max() <= REACH - 0.004, cheb.max()


def test_near_pairs_are_complete_and_linear_beside_a_dense_cluster():
    """_near_pairs finds every pair that could overlap at full size (brute force), and
    beside a dense cluster its output stays O(n): one search radius for all levels
    paired a coarse point's radius with every cluster point (148 s at 2e4 points)."""
    from planar.angle_bounded.supports import _near_pairs
    rng = np.random.default_rng(3)
    P = np.concatenate([rng.random((3000, 2)) * 1e-4 + 0.5, rng.random((10, 2))])
    fr = Frame(P)
    G = fr.to_grid(P)
    tree = separated_tree(G, fr.m, radius=1.0)
    lv, v = tree.point_level, tree.warp_vertex

    def cap(level):
        return np.ldexp(1.0, -np.asarray(level))

    p, q = _near_pairs(v, lv, cap)
    assert len(p) <= 40 * len(P)
    c = cap(lv)
    d = np.abs(v[:, None, :] - v[None, :, :]).max(axis=2)
    want = (d < c[:, None] + c[None, :]) & ~np.eye(len(P), dtype=bool)
    got = np.zeros_like(want)
    got[p, q] = got[q, p] = True
    assert not (want & ~got).any()
    rows = rng.choice(len(P), 50, replace=False)
    pr, qr = _near_pairs(v, lv, cap, rows)
    got = np.zeros_like(want)
    got[pr, qr] = got[qr, pr] = True
    touch = np.zeros(len(P), dtype=bool)
    touch[rows] = True
    assert not (want & (touch[:, None] | touch[None, :]) & ~got).any()


@pytest.mark.parametrize("name", ["uniform", "clustered", "mixed_scales", "root_faces"])
def test_adaptive_warp_supports_are_disjoint_and_gentle(name):
    """The default tree (adaptive supports): each point's support radius is at most
    its square and at least its vertex's distance over GRADIENT, supports of
    different points never overlap, and the warp moves the two ends of every mesh
    edge apart by at most GRADIENT times the edge's (Chebyshev) length."""
    from planar.angle_bounded import GRADIENT, tile_mesh, warp, warp_candidates
    P = _catalogue(name, 300, seed=1)
    fr = Frame(P)
    G = fr.to_grid(P)
    tree = separated_tree(G, fr.m, radius=1.0)
    s = np.ldexp(1.0, -tree.point_level)
    R, vx = tree.warp_radius, tree.warp_vertex
    d = np.abs(vx - G).max(axis=1)
    assert np.all(d <= REACH * s) and np.all(R <= s) and np.all(d <= GRADIENT * R * (1 + 1e-12))
    idx, v_again, _ = warp_candidates(G, tree.point_level, tree.point_cell, 1.0)
    np.testing.assert_array_equal(v_again, vx)
    dd = np.abs(vx[:, None, :] - vx[None, :, :]).max(axis=2)
    np.fill_diagonal(dd, np.inf)
    assert np.all(dd >= R[:, None] + R[None, :])
    mesh = tile_mesh(tree)
    v0, coords, movable, inner, _, _ = warp(mesh, tree, G, 1.0)
    np.testing.assert_array_equal(mesh.coords[v0], vx)
    np.testing.assert_array_equal(coords[v0], G)
    disp = coords - mesh.coords
    E = np.concatenate([mesh.tris[:, [0, 1]], mesh.tris[:, [1, 2]], mesh.tris[:, [2, 0]]])
    rel = np.abs(disp[E[:, 0]] - disp[E[:, 1]]).max(axis=1)
    length = np.abs(mesh.coords[E[:, 0]] - mesh.coords[E[:, 1]]).max(axis=1)
    assert np.all(rel <= GRADIENT * length * (1 + 1e-9) + 1e-15)


@pytest.mark.parametrize("name", ["uniform", "clustered", "mixed_scales"])
def test_warp_supports_are_disjoint(name):
    """The gap rule: support squares (radius 1 square around each point's vertex)
    of different points never overlap, so no vertex gets two displacements."""
    from planar.angle_bounded import tile_mesh, warp
    from planar.angle_bounded.mesh import leaf_tris as _leaf_tris
    P = _catalogue(name, 300, seed=1)
    fr = Frame(P)
    G = fr.to_grid(P)
    tree = separated_tree(G, fr.m, gap=gap_for(1.0))
    mesh = tile_mesh(tree)
    v0, coords, movable, inner, v0_tris, block_leaves = warp(mesh, tree, G, 1.0)
    block_tris = _leaf_tris(mesh, block_leaves)
    # v0_tris: every triangle at a point's vertex, once (assemble relies on it); inside the blocks
    at_v0 = np.flatnonzero(np.isin(mesh.tris, v0).any(axis=1))
    np.testing.assert_array_equal(np.intersect1d(v0_tris, at_v0), at_v0)
    assert len(np.unique(v0_tris)) == len(v0_tris) and np.isin(v0_tris, block_tris).all()
    # every vertex that moved, and every inner one, has its whole star in the blocks
    star = np.isin(mesh.tris, np.flatnonzero(movable | inner)).any(axis=1)
    assert np.isin(np.flatnonzero(star), block_tris).all()
    s = np.ldexp(1.0, -tree.point_level)
    ref = mesh.coords[v0]
    assert np.all(np.abs(ref - G).max(axis=1) <= REACH * s)
    d = np.abs(ref[:, None, :] - ref[None, :, :]).max(axis=2)
    np.fill_diagonal(d, np.inf)
    assert np.all(d >= s[:, None] + s[None, :] - 1e-12)
    np.testing.assert_array_equal(coords[v0], G)


@pytest.mark.parametrize("name", ["uniform", "clustered", "root_faces"])
def test_star_leaves_are_the_leaves_whose_tiles_hold_a_vertex(name):
    """Mesh.star_leaves (the local optimisation's shortcut to a vertex's star) gives
    exactly the leaves whose tiles have the vertex, for every vertex of the mesh."""
    from planar.angle_bounded import tile_mesh
    from planar.angle_bounded.warping import _leaf_vertices
    P = _catalogue(name, 200, seed=2)
    fr = Frame(P)
    tree = separated_tree(fr.to_grid(P), fr.m, gap=gap_for(1.0))
    mesh = tile_mesh(tree)
    # (tile_mesh lists the leaves by first interior vertex without a sort)
    assert np.all(np.diff(mesh._int_sorted) > 0)
    assert np.array_equal(np.sort(mesh._int_order), np.arange(len(tree.leaf_level)))
    ids = _leaf_vertices(mesh, np.arange(len(tree.leaf_level))[:, None])
    leaf, col = np.nonzero(ids >= 0)
    vert = ids[leaf, col]
    want = {}
    for v, lf in zip(vert.tolist(), leaf.tolist()):
        want.setdefault(v, set()).add(lf)
    assert set(want) == set(range(len(mesh.coords)))
    rng = np.random.default_rng(0)
    for v in rng.choice(len(mesh.coords), 400, replace=False).tolist() + [0, mesh.nb - 1, mesh.nb, len(mesh.coords) - 1]:
        assert set(mesh.star_leaves([v]).tolist()) == want[v], v
    many = rng.choice(len(mesh.coords), 300, replace=False)
    assert set(mesh.star_leaves(many).tolist()) == set().union(*(want[v] for v in many.tolist()))


@pytest.mark.parametrize("D,m", [(10, 3), (25, 7), (28, 7), (60, 1)])   # z, z, xy, rows
def test_vertex_keys_and_cell_index_are_exact_in_every_mode(D, m):
    """Z-order, packed and row keys (deep trees) round-trip, keep distinct
    vertices distinct, and find exactly the stored ones."""
    from planar.angle_bounded.cells import CellIndex as _CellIndex
    from planar.angle_bounded.mesh import _VertexIndex, _VertexKeys
    rng = np.random.default_rng(D)
    X = rng.integers(0, (m << D) + 1, 500, dtype=np.int64)
    Y = rng.integers(0, (1 << D) + 1, 500, dtype=np.int64)
    X[:2], Y[:2] = [0, m << D], [0, 1 << D]                    # the extreme corners
    codec = _VertexKeys(D, m)
    rows = np.unique(np.stack([X, Y], axis=1), axis=0)
    if codec.mode != "rows":
        k = codec.encode(rows[:, 0], rows[:, 1])
        np.testing.assert_array_equal(codec.decode(k), rows)
        assert len(np.unique(k)) == len(rows)
        o = np.argsort(k)
        rows = rows[o]
    index = _VertexIndex(rows, codec)
    got = index.find(rows[:, 0], rows[:, 1])
    np.testing.assert_array_equal(got, np.arange(len(rows)))
    miss = index.find(rows[:, 0] + 1, rows[:, 1])               # neighbours not stored
    stored = {tuple(r) for r in rows}
    want = np.array([(x + 1, y) in stored for x, y in rows])
    np.testing.assert_array_equal(miss >= 0, want)
    assert np.all(index.find(np.array([-1, 0]), np.array([0, -1])) == -1)
    # cell sets at level D - 1 (packed below ~30 levels, rows beyond)
    lv = D - 1
    cells = np.stack([X % (m << lv), Y % (1 << lv)], axis=1)
    ci = _CellIndex(cells, lv, m, counts=True, first=True)
    u, cnt = np.unique(cells, axis=0, return_counts=True)
    np.testing.assert_array_equal(ci.cells, u)
    np.testing.assert_array_equal(ci.counts, cnt)
    np.testing.assert_array_equal(cells[ci.first], u)
    np.testing.assert_array_equal(ci.find(u), np.arange(len(u)))
    assert np.all(ci.find(np.array([[-1, 0], [0, 1 << lv], [m << lv, 0]])) == -1)


@pytest.mark.parametrize("name", ["uniform", "clustered", "root_faces", "collinear"])
def test_owner_rule_grid_ids_match_sorted_keys(name, monkeypatch):
    """With Z-order keys tile_mesh names each grid vertex by the leaf owning it
    (no sort of keys); with packed x-major keys it sorts them all.  Both must give
    the same triangles, vertex for vertex."""
    import planar.angle_bounded.mesh as ab
    P = _catalogue(name, 300, seed=2)
    fr = Frame(P)
    tree = separated_tree(fr.to_grid(P), fr.m, gap=gap_for(1.0))
    a = ab.tile_mesh(tree)
    assert a._keys[1].mode == "z"

    class XY(ab._VertexKeys):
        def __init__(self, D, m):
            super().__init__(D, m)
            self.mode = "xy"

    monkeypatch.setattr(ab, "_VertexKeys", XY)
    b = ab.tile_mesh(tree)
    assert len(a.coords) == len(b.coords)
    np.testing.assert_array_equal(a.coords[a.tris], b.coords[b.tris])
    # the key index still finds every grid vertex by its integer position
    index, D = a.key_index
    nb = len(a.coords) - int(a.leaf_nint.sum())
    X = np.ldexp(a.coords[:nb], D).astype(np.int64)
    np.testing.assert_array_equal(index.find(X[:, 0], X[:, 1]), np.arange(nb))


def test_balance_is_closed():
    """The incremental balance of separated_tree leaves a split set that a full
    balance from scratch does not change."""
    from planar.angle_bounded.tree import balance_full as _balance_full
    P = _catalogue("clustered", 400, seed=5)
    fr = Frame(P)
    tree = separated_tree(fr.to_grid(P), fr.m, gap=gap_for(1.0))
    again = _balance_full([s.copy() for s in tree.split], fr.m)
    for s0, s1 in zip(tree.split, again):
        np.testing.assert_array_equal(s0, s1)


def test_corner_bits_match_brute_force():
    P = _catalogue("clustered", 30)
    fr = Frame(P)
    tree = separated_tree(fr.to_grid(P), fr.m, gap=gap_for(1.0))
    lo, hi, s = _leaf_boxes(tree)
    bits = corner_bits(tree)
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
    for k in range(4):
        v = lo + corners[k] * s[:, None]                      # (L, 2) corner k of every leaf
        # a smaller leaf touches the corner iff some leaf with half the size has it in its closed box
        inside = np.all((lo[None] <= v[:, None]) & (v[:, None] <= hi[None]), axis=2)
        smaller = inside & (s[None, :] < s[:, None])
        np.testing.assert_array_equal(bits[:, k], smaller.any(axis=1))


# ----------------------------------------------------------------------------- output

@pytest.mark.parametrize("name", DATASETS)
def test_valid_on_catalogue_small(name):
    P = _catalogue(name, 60)
    tri = angle_bounded(P)
    assert check(tri, P) == []
    assert tri.points[:len(P)].tobytes() == P.tobytes()
    a = tri.angles()
    assert a.min() >= OUT_LO - 1e-9 and a.max() <= OUT_HI + 1e-9, (name, a.min(), a.max())
    assert tri.variant == "angle-bounded"
    assert tri.stats["unrepaired"] == 0
    assert tri.stats.get("rounding_unrepaired", 0) == 0


@pytest.mark.parametrize("name", ["uniform", "clustered", "cocircular"])
def test_valid_medium_and_linear_steiner(name):
    P = _catalogue(name, 600, seed=3)
    tri = angle_bounded(P)
    assert check(tri, P) == []
    a = tri.angles()
    assert a.min() >= OUT_LO - 1e-9 and a.max() <= OUT_HI + 1e-9
    # O(n + k): without close pairs the Steiner count per point stays bounded
    assert tri.n_steiner < 400 * len(P)          # measured 290-350 (gap rule, R = 1)


def test_rounding_in_output_coordinates_is_repaired():
    """Pairs 1e-12 apart: the tiles there are ~100 ulps across, and rotating them to
    output coordinates left angles up to ~0.7 degrees outside [36, 80] (exactly
    measured); the local optimisation on the output brings them back."""
    P = _catalogue("tiny_separation", 200, seed=0)
    tri = angle_bounded(P)
    assert check(tri, P) == []
    assert tri.stats["rounding_violations"] > 0 and tri.stats["rounding_unrepaired"] == 0
    a = tri.angles()
    assert a.min() >= OUT_LO and a.max() <= OUT_HI, (a.min(), a.max())
    # far from the origin, where the output rounds relative to 1e3: pairs 1e-9 apart
    rng = np.random.default_rng(2)
    B = rng.random((100, 2))
    Q = np.concatenate([B, B[:50] + 1e-9 * rng.uniform(-1, 1, (50, 2))]) + [1000.0, -500.0]
    tri = angle_bounded(Q)
    assert check(tri, Q) == []
    assert tri.stats["rounding_violations"] > 0 and tri.stats["rounding_unrepaired"] == 0
    a = tri.angles()
    assert a.min() >= OUT_LO and a.max() <= OUT_HI, (a.min(), a.max())
    # uniform points: only the few deepest leaves are checked, nothing to repair
    tri = angle_bounded(np.random.default_rng(0).random((2000, 2)))
    assert tri.stats.get("rounding_violations", 0) == 0


def test_points_on_square_boundaries_and_tiny_separation():
    """Input on dyadic lines of the frame and pairs 1e-9 apart."""
    rng = np.random.default_rng(5)
    base = rng.random((20, 2))
    P = np.concatenate([base, base + [1e-9, 0.0], [[0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, 0.0]]])
    P = np.unique(P, axis=0)
    tri = angle_bounded(P)
    assert check(tri, P) == []
    a = tri.angles()
    assert a.min() >= OUT_LO - 1e-9 and a.max() <= OUT_HI + 1e-9


def test_two_points_and_axis_parallel_input():
    for P in (np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0.0, 0.0], [0.0, 3.0], [0.0, 1.0]])):
        tri = angle_bounded(P)
        assert check(tri, P) == []


def test_input_not_modified_and_deterministic():
    P = _catalogue("uniform", 50)
    before = P.copy()
    t1 = angle_bounded(P)
    t2 = angle_bounded(P)
    assert np.array_equal(P, before)
    assert np.array_equal(t1.points, t2.points) and np.array_equal(t1.simplices, t2.simplices)


@pytest.mark.parametrize("bad", [
    [[0.0, 0.0]],                                   # one point
    [[0.0, 0.0], [np.nan, 1.0]],                    # non-finite
    [[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]],           # duplicate
    [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]],             # 3-D
    "abc",
])
def test_bad_input_raises_value_error(bad):
    with pytest.raises(ValueError):
        angle_bounded(bad)


def test_bad_options_raise():
    P = _catalogue("uniform", 10)
    with pytest.raises(ValueError):
        angle_bounded(P, separation=0)
    with pytest.raises(ValueError):
        angle_bounded(P, warp_radius=0)


def test_local_optimisation_never_worsens_and_never_inverts():
    """improve_angles moves independent sets only, so the worst angle of the mesh can
    only improve and no triangle can turn over -- checked on a deliberately jittered mesh."""
    from planar.angle_bounded import improve_angles, tile_mesh
    from planar.angle_bounded.optimise import tri_violation as _tri_violation
    P = _catalogue("uniform", 30, seed=9)
    fr = Frame(P)
    tree = separated_tree(fr.to_grid(P), fr.m)
    mesh = tile_mesh(tree)
    rng = np.random.default_rng(0)
    interior = np.zeros(len(mesh.coords), dtype=bool)
    interior[len(mesh.coords) - int(mesh.leaf_nint.sum()):] = True
    size = np.zeros(len(mesh.coords))
    for leaf in range(len(tree.leaf_level)):
        ids = mesh.leaf_interior[leaf] + np.arange(mesh.leaf_nint[leaf])
        size[ids] = np.ldexp(1.0, -int(tree.leaf_level[leaf]))
    X0 = mesh.coords.copy()
    X0[interior] += rng.normal(0, 0.02, (interior.sum(), 2)) * size[interior, None]
    before = _tri_violation(X0[mesh.tris], 36, 80)
    assert np.isfinite(before).all() and before.max() > 0        # the jitter broke some angles
    rep = {}
    X1 = improve_angles(X0, mesh.tris, interior, report=rep)
    after = _tri_violation(X1[mesh.tris], 36, 80)
    assert np.isfinite(after).all()                               # nothing inverted
    assert after.max() <= before.max()
    assert (after > 0).sum() < (before > 0).sum()
    assert rep["unrepaired"] == (after > 0).sum()                 # the report is exact
    assert np.array_equal(X1[~interior], X0[~interior])           # fixed vertices stay


def test_points_closer_than_float64_can_separate_raise():
    P = np.array([[0.0, 0.0], [1.0, 1.0], [0.5, 0.5], [0.5 + 1e-15, 0.5]])
    with pytest.raises(ValueError, match="too close"):
        angle_bounded(P)
    # 1e-14 apart: separable, but the tiles there would be ~10 ulps across and
    # rounding alone gave angles in [37.5, 82.9]: refused instead
    P = np.array([[0.0, 0.0], [0.0, 1e-14], [0.0, 1.0]])
    for fn in (angle_bounded, __import__("planar.nonobtuse", fromlist=["nonobtuse"]).nonobtuse):
        with pytest.raises(ValueError, match="too close"):
            fn(P)


# ----------------------------------------------------------------------------- properties

from hypothesis import given, strategies as st  # noqa: E402


@st.composite
def _point_sets(draw):
    n = draw(st.integers(2, 20))
    kind = draw(st.sampled_from(["float", "grid", "line", "wide"]))
    coord = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False, width=64)
    if kind == "grid":
        coord = st.integers(0, 8).map(lambda k: k / 8)
    pts = draw(st.lists(st.tuples(coord, coord), min_size=n, max_size=n))
    P = np.array(pts, dtype=float)
    if kind == "line":
        P[:, 0] = 0.25
    if kind == "wide":
        P[:, 1] *= 1e-3
    P = np.unique(P, axis=0)
    return P


@given(_point_sets())
def test_property_valid_and_bounded(P):
    if len(P) < 2:
        return
    from planar.nonobtuse import nonobtuse
    for fn in (angle_bounded, nonobtuse, lambda P: nonobtuse(P, merge=False)):
        try:
            tri = fn(P)
        except ValueError as e:               # only for pairs float64 cannot separate
            assert "too close" in str(e)
            continue
        assert check(tri, P) == []
        a = tri.angles()
        if "rectangles" in tri.stats or tri.stats.get("clusters"):
            # nonobtuse with merged rectangles (Fig. 8(b)) or bridged clusters: acute only
            assert a.max() < 90.0, a.max()
            continue
        # float64 rounding of Steiner coordinates only matters for pairs closer
        # than ~1e-10 of the extent (as for the catalogue's tiny_separation);
        # angle-bounded repairs it in output coordinates, nonobtuse does not
        d = np.abs(P[:, None, :] - P[None, :, :]).max(axis=2)
        np.fill_diagonal(d, np.inf)
        close = d.min() < 1e-10 * max(np.ptp(P, axis=0).max(), 1e-300)
        slack = 1.0 if close and tri.variant != "angle-bounded" else 1e-9
        assert a.min() >= OUT_LO - slack and a.max() <= OUT_HI + slack, (a.min(), a.max())


def test_a_mesh_too_large_for_memory_is_refused_before_it_is_built(monkeypatch):
    from ndtree import _memory
    from planar.nonobtuse import nonobtuse
    avail = _memory.available_bytes()
    assert avail is None or avail > 0
    monkeypatch.setattr(_memory, "available_bytes", lambda: 1 << 20)       # 1 MiB left
    P = np.random.default_rng(0).random((50, 2))
    for fn in (angle_bounded, nonobtuse):
        with pytest.raises(MemoryError, match=r"needs about .* GiB .* available"):
            fn(P)
    monkeypatch.setattr(_memory, "available_bytes", lambda: None)         # unknown: no check
    assert check(angle_bounded(P), P) == []


def test_far_from_the_origin_float64_resolution_follows_the_coordinates():
    """The output lives at the input's magnitude: a pair 1e-11 apart is separable
    near the origin but only ~5 ulps wide at 1e4, so it is refused there (it
    used to come out with angles off by degrees)."""
    from planar.nonobtuse import nonobtuse
    P = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.5], [0.5 + 1e-11, 0.5]])
    # (nonobtuse's cluster shortcut, tests/test_clusters.py, would bridge the pair)
    for fn in (angle_bounded, lambda X: nonobtuse(X, clusters=False)):
        tri = fn(P)
        a = tri.angles()
        assert check(tri, P) == [] and a.min() >= OUT_LO - 1e-6 and a.max() <= OUT_HI + 1e-6
        with pytest.raises(ValueError, match="too close"):
            fn(P + 1e4)
    # a pair the magnitude leaves room for still works far out
    Q = P.copy()
    Q[3, 0] = 0.5 + 1e-6
    tri = angle_bounded(Q + 1e4)
    a = tri.angles()
    assert check(tri, Q + 1e4) == [] and a.min() >= OUT_LO - 1e-6 and a.max() <= OUT_HI + 1e-6


@pytest.mark.parametrize("T", [1, 2, 3, 5, 7, 1000, 87382, 300001])
def test_triangles_widened_in_place(T):
    """Mesh.tris_intp: int32 ids kept in the first half of the int64 buffer come out
    as the same int64 rows in that buffer (widened from the end, on threads)."""
    from planar.angle_bounded import Mesh
    buf = np.empty((T, 3), dtype=np.int64)
    small = buf.reshape(-1).view(np.int32)[:3 * T].reshape(T, 3)
    ref = np.random.default_rng(T).integers(0, 2 ** 30, (T, 3))
    small[:] = ref
    mesh = Mesh(None, small, None, None, None, buf)
    out = mesh.tris_intp()
    assert out is buf and out.dtype == np.intp
    np.testing.assert_array_equal(out, ref)
    assert mesh.tris_intp() is out                 # idempotent
    # a mesh whose triangles are not in its buffer is converted by a copy
    other = Mesh(None, ref.astype(np.int32), None, None, None, None)
    np.testing.assert_array_equal(other.tris_intp(), ref)


@pytest.mark.parametrize("T", [1, 2, 3, 7, 1000, 300001])
@pytest.mark.parametrize("early", [True, False])
def test_triangles_renumbered_while_widened(T, early):
    """Mesh.begin_output / tris_intp(low): ids below len(low) become low[id], on the
    int32 buffer (the first range on a thread of its own while the int32 ids stay
    readable) and on triangles already intp or outside their buffer."""
    from ndtree import _threads
    from planar.angle_bounded import Mesh
    rng = np.random.default_rng(T)
    V, n = 5000, 700
    ref = rng.integers(0, V, (T, 3))
    ref[0, 0] = 3                                  # entry 0 (the last one widened) is renumbered
    low = rng.permutation(V)[:n]
    want = np.where(ref < n, low[np.minimum(ref, n - 1)], ref)
    buf = np.empty((T, 3), dtype=np.int64)
    small = buf.reshape(-1).view(np.int32)[:3 * T].reshape(T, 3)
    small[:] = ref
    mesh = Mesh(None, small, None, None, None, buf)
    _threads.set_threads(2)
    try:
        if early:
            mesh.begin_output(low)
            np.testing.assert_array_equal(mesh.tris, ref)     # the int32 ids, unchanged meanwhile
            out = mesh.tris_intp()
        else:
            out = mesh.tris_intp(low)
    finally:
        _threads.set_threads(None)
    assert out is buf
    np.testing.assert_array_equal(out, want)
    for tris in (ref.astype(np.int32), ref.copy()):            # a copy; in place
        other = Mesh(None, tris, None, None, None, None)
        if early:
            other.begin_output(low)
            got = other.tris_intp()
        else:
            got = other.tris_intp(low)
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("packed", [True, False])
def test_distinct_search_equals_rank_table(packed, monkeypatch):
    """_distinct: the packed-flag ranks (few values; without numpy 2's
    bitwise_count, a search among the used ids) and the rank table (many) give
    np.unique's values and inverse, int32 ids too, at word edges too."""
    from planar.angle_bounded.optimise import _distinct
    if not packed:
        monkeypatch.delattr(np, "bitwise_count", raising=False)
    elif not hasattr(np, "bitwise_count"):
        pytest.skip("numpy < 2.0")
    rng = np.random.default_rng(4)
    edges = np.array([0, 63, 64, 65, 127, 128, 10 ** 6 - 1])
    for V, k in ((10 ** 6, 1000), (1000, 5000), (4 * 10 ** 6, 200000), (10 ** 6 + 5, 300)):
        for dt in (np.int64, np.int32):
            T = np.concatenate([edges[edges < V], rng.integers(0, V, 3 * k)])[:3 * k].astype(dt).reshape(k, 3)
            used, inv = _distinct(T, V)
            u, i = np.unique(T, return_inverse=True)
            np.testing.assert_array_equal(used, u)
            np.testing.assert_array_equal(inv, i.reshape(T.shape))
            np.testing.assert_array_equal(_distinct(T, V, inverse=False), u)


@pytest.mark.parametrize("chunk, wave", [(7, 20), (3, 3), (64, 4096)])
def test_warp_does_not_depend_on_its_chunks(chunk, wave, monkeypatch):
    """warp() runs in waves of chunks of points; any sizes (a wave that is not a
    whole number of chunks too) give the same displaced vertices, also in place
    (where a later wave reads what an earlier one wrote)."""
    import planar.angle_bounded.warping as ab
    P = _catalogue("uniform", 400, seed=4)
    fr = Frame(P)
    G = fr.to_grid(P)
    tree = separated_tree(G, fr.m, radius=1.0)
    ref = ab.warp(ab.tile_mesh(tree), tree, G, 1.0, inplace=True)
    monkeypatch.setattr(ab, "_WARP_CHUNK", chunk)
    monkeypatch.setattr(ab, "_WARP_WAVE", wave)
    got = ab.warp(ab.tile_mesh(tree), tree, G, 1.0, inplace=True)
    for a, b in zip(ref, got):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("variant", ["angle-bounded", "nonobtuse"])
def test_too_close_names_a_pair_that_is_close(variant):
    """The refusal names the closest pair, not the first two rows in cell order: here
    rows (0, 3) and (1, 2) are a few ulps apart while rows 1 and 3 are 1.7e-3 apart."""
    import re
    import planar
    P = np.array([[0.07015452159011319, 0.06228356221668192], [0.07136488129521056, 0.06399473217152193],
                  [0.07136488129521058, 0.06399473217152195], [0.07015452159011316, 0.0622835622166819]])
    with pytest.raises(ValueError, match="too close") as err:
        planar.triangulate(P, variant)
    i, j = map(int, re.search(r"points \[(\d+), (\d+)\]", str(err.value)).groups())
    assert np.abs(P[i] - P[j]).max() < 1e-15
    # two points that coincide in the grid frame: the pair is still two rows
    Q = np.array([[0.6369616873214543, 0.2697867137638703], [0.04097352393619469, 0.016527635528529094],
                  [0.04097352393619468, 0.01652763552852909]])
    with pytest.raises(ValueError, match=r"points \[1, 2\] are too close"):
        planar.triangulate(Q, variant)
