"""The quadtree variants of Sections 2-3 (basic, aligned, truncated) on the catalogue."""
import numpy as np
import pytest

import planar
from datasets import CATALOGUE, make
from ndtree.check import defect_codes

QUADTREE = ("basic", "aligned", "truncated")


def _ok(tri, pts):
    defects = planar.check(tri, pts)
    assert defects == [], defects
    assert np.array_equal(tri.points[:len(pts)].view(np.uint64), pts.view(np.uint64))
    assert tri.simplices.shape[1] == 3
    used = np.zeros(len(tri.points), dtype=bool)
    used[tri.simplices.ravel()] = True
    assert used[:len(pts)].all(), "every input point is a vertex"


@pytest.mark.parametrize("variant", QUADTREE)
@pytest.mark.parametrize("name", sorted(CATALOGUE))
@pytest.mark.parametrize("n", [40, 600])
def test_catalogue(name, variant, n):
    pts = make(name, n, 2, seed=n)
    if name == "collinear" and variant == "basic":
        with pytest.raises(ValueError, match="collinear"):
            planar.triangulate(pts, variant)
        return
    tri = planar.triangulate(pts, variant)
    _ok(tri, pts)
    assert tri.stats["variant"] == variant and tri.stats["n"] == len(pts)
    assert tri.stats["steiner"] == tri.n_steiner
    assert tri.stats["time"] > 0
    ang = tri.angles()
    assert ang.shape == (len(tri.simplices), 3)
    assert np.allclose(ang.sum(axis=1), 180.0)


@pytest.mark.parametrize("name", ["uniform", "clustered", "cocircular", "grid_corners", "root_faces"])
def test_basic_covers_the_hull(name):
    pts = make(name, 500, 2, seed=1)
    tri = planar.triangulate(pts, "basic")
    hull = planar.convex_hull_ccw(pts)
    H = pts[hull]
    area = 0.5 * np.sum(H[:, 0] * np.roll(H[:, 1], -1) - H[:, 1] * np.roll(H[:, 0], -1))
    T = tri.points[tri.simplices]
    covered = 0.5 * np.sum((T[:, 1, 0] - T[:, 0, 0]) * (T[:, 2, 1] - T[:, 0, 1])
                           - (T[:, 1, 1] - T[:, 0, 1]) * (T[:, 2, 0] - T[:, 0, 0]))
    np.testing.assert_allclose(covered, area, rtol=1e-10)


@pytest.mark.parametrize("variant", QUADTREE)
@pytest.mark.parametrize("name", ["uniform", "clustered", "cocircular", "grid_corners", "tiny_separation"])
def test_lemma1_ratio(name, variant):
    """Lemma 1 (Section 2.3): triangulated / untriangulated quadtree length <= 2.39 over
    the empty squares inside the hull (the lemma neglects squares holding points)."""
    pts = make(name, 1500, 2, seed=3)
    r = planar.lemma1_ratio(planar.triangulate(pts, variant))
    assert 1.0 < r <= 2.39


def test_aligned_row_fig4():
    """Section 3: the row of 2^k squares of side D / 2^k on the diameter, D / 2^k > y2 - y1."""
    rng = np.random.default_rng(5)
    pts = np.c_[rng.random(300) * 16, rng.random(300) * 0.7] @ np.array([[0.6, 0.8], [-0.8, 0.6]])
    tri = planar.triangulate(pts, "aligned")
    _ok(tri, pts)
    k = tri.stats["row_level"]
    D = tri.tree.root_size
    frame = tri.frame.to_frame(pts)
    height = np.ptp(frame[:, 1])
    assert D / 2 ** k > height and (k == 0 or D / 2 ** (k + 1) <= height)
    assert k >= 4
    # the domain is the row: width D, height D / 2^k
    np.testing.assert_allclose(tri.domain.volume * tri.domain.scale ** 2, D * D / 2 ** k, rtol=1e-12)


def test_truncated_floor_and_multi_point_squares():
    """Theorem 3: no square below r / n; floor squares hold several points, triangulated inside."""
    rng = np.random.default_rng(0)
    base = rng.random((60, 2))
    pts = np.concatenate([base, base + 1e-9 * rng.standard_normal((60, 2)),
                          base + 1e-9 * rng.standard_normal((60, 2))])
    tri = planar.triangulate(pts, "truncated")
    _ok(tri, pts)
    t = tri.tree
    assert t.leaf_level.max() <= t.floor_level
    counts = np.bincount(t.point_leaf, minlength=t.n_leaves)
    assert counts.max() >= 3
    full = planar.triangulate(pts, "aligned")
    assert tri.n_steiner < full.n_steiner
    # Delaunay inside floor squares: no edge between two triangles of one multi-point
    # square has its opposite vertex strictly inside the other's circumcircle
    from planar.flips import incircle
    P, T = tri.points, tri.simplices
    cen = tri.frame.to_frame(P[T].mean(axis=1))             # the tree lives in the frame
    lo = t.leaf_lo
    hi = lo + t.leaf_size[:, None]
    inside = np.all((cen[:, None, :] > lo[None]) & (cen[:, None, :] < hi[None]), axis=2)
    leaf_of = np.argmax(inside, axis=1)
    multi = counts[leaf_of] >= 2
    assert multi.sum() > 20
    checked = 0
    for i in np.flatnonzero(multi):
        for j in np.flatnonzero(multi & (leaf_of == leaf_of[i])):
            shared = set(T[i]) & set(T[j])
            if j <= i or len(shared) != 2:
                continue
            d = (set(T[j]) - shared).pop()
            assert incircle(P[T[i][None, 0]], P[T[i][None, 1]], P[T[i][None, 2]], P[[d]])[0] <= 0
            checked += 1
    assert checked > 10


def test_steiner_points_grow_n_log_n_for_truncated():
    """Theorem 3: O(n log n) Steiner points."""
    ratios = []
    for n in (256, 1024, 4096):
        pts = make("clustered", n, 2, seed=7)
        tri = planar.triangulate(pts, "truncated")
        ratios.append(tri.n_steiner / (n * np.log2(n)))
    assert max(ratios) < 3.0


@pytest.mark.parametrize("variant", QUADTREE)
def test_bad_input(variant):
    with pytest.raises(ValueError, match="2-dimensional"):
        planar.triangulate(np.random.default_rng(0).random((10, 4)), variant)
    with pytest.raises(ValueError, match="duplicate"):
        planar.triangulate(np.array([[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]]), variant)
    with pytest.raises(ValueError, match="non-finite"):
        planar.triangulate(np.array([[0.0, np.nan], [1.0, 1.0], [0.5, 0.2]]), variant)
    with pytest.raises(ValueError, match="at least 2"):
        planar.triangulate(np.array([[0.0, 0.0]]), variant)
    with pytest.raises(ValueError, match="unknown variant"):
        planar.triangulate(np.random.default_rng(0).random((10, 2)), variant + "x")


def test_inputs_not_modified():
    pts = make("uniform", 200, 2, seed=0)
    ref = pts.copy()
    for v in QUADTREE:
        planar.triangulate(pts, v)
    assert np.array_equal(pts, ref)


def test_two_points_and_three():
    two = np.array([[0.0, 0.0], [1.0, 0.5]])
    for v in ("aligned", "truncated"):
        _ok(planar.triangulate(two, v), two)
    with pytest.raises(ValueError, match="collinear"):
        planar.triangulate(two, "basic")
    three = np.array([[0.0, 0.0], [1.0, 0.0], [0.2, 0.7]])
    for v in QUADTREE:
        _ok(planar.triangulate(three, v), three)


def test_planar_3d_input_is_projected_and_lifted_back():
    rng = np.random.default_rng(2)
    uv = rng.random((300, 2))
    origin = np.array([1.0, -2.0, 0.5])
    basis = np.array([[0.6, 0.8, 0.0], [0.0, 0.0, 1.0]])
    pts3 = origin + uv @ basis
    tri = planar.triangulate(pts3, "aligned")
    assert tri.plane is not None
    assert planar.check(tri) == []
    bent = pts3.copy()
    bent[0, 2] += 0.1 * np.cross(*basis)[2] + 0.1
    bent[0] += 0.1 * np.cross(*basis)
    with pytest.raises(ValueError):
        planar.triangulate(bent, "aligned")
    assert planar.check(planar.triangulate(bent, "aligned", project=True)) == []


def test_validator_catches_a_broken_planar_result():
    pts = make("uniform", 100, 2, seed=0)
    tri = planar.triangulate(pts, "basic")
    broken = planar.PlanarTriangulation(tri.points, tri.simplices[1:], tri.n_input, tri.tree,
                                        domain=tri.domain)
    assert "volume" in defect_codes(planar.check(broken, pts))


@pytest.mark.parametrize("variant", QUADTREE)
@pytest.mark.parametrize("seed", range(6))
def test_rotated_scaled_grids(variant, seed):
    """Rotated grids put whole rows of points within rounding of hull edges (basic) and,
    in the aligned frame, of square sides and corners: slivers the construction must
    resolve exactly (repair, frame tilt) without moving an input point."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(4, 20))
    g = np.stack(np.meshgrid(np.arange(k), np.arange(k)), -1).reshape(-1, 2).astype(float)
    th = rng.random() * np.pi
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    pts = g @ R.T * [1e-3, 1.0, 1e5][seed % 3] + rng.random(2) * [0.0, 1.0, 1e3][seed % 3]
    _ok(planar.triangulate(pts, variant), pts)


def _triangle_set(tri):
    """The triangles as sets of vertex coordinates (bitwise): independent of numbering."""
    P = tri.points.view(np.uint64).reshape(-1, 2)
    keys = P[tri.simplices]                                          # (m, 3, 2)
    return {tuple(sorted(map(tuple, t.tolist()))) for t in keys}


@pytest.mark.parametrize("variant", QUADTREE)
@pytest.mark.parametrize("name", ["uniform", "clustered", "grid_corners", "root_faces", "collinear",
                                  "tiny_separation", "mixed_scales"])
def test_morton_vertex_naming_matches_sorted_keys(name, variant, monkeypatch):
    """planar.quadtree.square_vertices names grid vertices by Morton-order search among
    the leaves; trees deeper than MORTON_DEPTH sort integer grid keys instead.  Both
    must give the same triangulation."""
    from planar import quadtree
    pts = make(name, 500, 2, seed=4)
    if name == "collinear" and variant == "basic":
        return
    a = planar.triangulate(pts, variant)
    monkeypatch.setattr(quadtree, "MORTON_DEPTH", -1)
    b = planar.triangulate(pts, variant)
    _ok(b, pts)
    assert a.n_steiner == b.n_steiner
    assert _triangle_set(a) == _triangle_set(b)


def test_rounding_risk_flags_cover_every_inverted_triangle():
    """Section 3's rotated frame: mapping the Steiner points back can invert a triangle
    whose point lies (within rounding) on a chord through grid vertices of its square.
    triangulate_squares flags the triangles with too little area in the frame to be
    sure; every triangle the output really inverts must be among them (repair only
    checks those), and the delivered result is valid."""
    from ndtree.predicates import orient2d
    from planar.quadtree import build_square_tree
    from planar.squares import SquareMesh, triangulate_squares
    from planar.quadtree.shared import hull_indices as _hull

    def squares(pts):
        st = build_square_tree(pts, aligned=True, truncate=True, hull=_hull(pts))
        mesh = SquareMesh(st, pts)
        T, risk = triangulate_squares(mesh, np.flatnonzero(mesh.count < 2), risk=True)
        return st, mesh, T, risk

    rng = np.random.default_rng(3)
    pts = rng.random((3000, 2)) * [3.0, 1.0] + [1e3, 7.0]
    st, mesh, _, _ = squares(pts)
    # put interior points of squares with midpoints on chords between two of their grid
    # vertices (in the frame), keeping the hull and the extremes -- so the frame and
    # the tree stay -- and map them back to input coordinates
    keep = set(_hull(pts).tolist()) | set(np.argmin(st.frame_points, 0).tolist()) \
        | set(np.argmax(st.frame_points, 0).tolist())
    moved = pts.copy()
    for r in np.flatnonzero((mesh.interior_pid >= 0) & (mesh.config != 0)):
        p = int(mesh.interior_pid[r])
        if p in keep:
            continue
        v = mesh.vid[r][mesh.vid[r] >= 0]
        a, b = mesh.work[rng.choice(v, 2, replace=False)]
        moved[p] = st.frame.from_frame((a + rng.uniform(0.3, 0.7) * (b - a))[None])[0]
    st2, mesh, T, risk = squares(moved)
    assert np.array_equal(st2.frame.R, st.frame.R)
    P = mesh.points
    bad = np.flatnonzero(orient2d(P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]) <= 0)
    assert len(bad) > 0, "the construction should produce inverted triangles"
    assert np.isin(bad, risk).all()
    assert len(risk) < len(T) // 4
    _ok(planar.triangulate(moved, "truncated"), moved)
