"""The nonobtuse quadtree triangulation (Section 3.3, Theorem 5; differences in the module docstring)."""
import numpy as np
import pytest

from ndtree.check import check
from planar.angle_bounded import Frame
from planar.nonobtuse import nonobtuse

import datasets

DATASETS = ["uniform", "clustered", "grid_corners", "root_faces", "collinear", "cocircular",
            "tiny_separation", "huge", "tiny", "mixed_scales", "offset_far"]


@pytest.mark.parametrize("name", DATASETS)
def test_valid_and_acute_on_catalogue(name):
    P = datasets.make(name, 60, 2)
    tri = nonobtuse(P)
    assert check(tri, P) == []
    assert tri.points[:len(P)].tobytes() == P.tobytes()
    a = tri.angles()
    assert a.max() < 90.0, (name, a.max())          # every triangle strictly acute
    assert abs(tri.stats["max_angle"] - a.max()) < 1e-6
    assert tri.variant == "nonobtuse"


@pytest.mark.parametrize("name", ["uniform", "clustered", "cocircular"])
def test_medium_linear_steiner_and_area(name):
    P = datasets.make(name, 500, 2, seed=2)
    tri = nonobtuse(P)
    assert check(tri, P) == []
    assert tri.angles().max() < 90.0
    assert tri.n_steiner < 400 * len(P)          # measured 290-350 (gap rule, R = 1)
    # the row of squares covers O(1) times the hull for these fat point sets
    assert tri.stats["area_ratio"] < 6.0


def test_area_is_the_row_and_follows_the_height():
    """Section 3.3's root squares: side 4/3 of the height across the long diagonal
    (an eighth of a square of margin on each side), a row just long enough."""
    rng = np.random.default_rng(4)
    P = np.stack([rng.random(300) * 10.0, rng.random(300) * 0.5], axis=1)
    tri = nonobtuse(P)
    fr = Frame(P, "height")
    G = fr.to_grid(P)
    assert G[:, 1].min() >= 0.125 - 1e-9 and G[:, 1].max() <= 0.875 + 1e-9
    assert G[:, 0].min() >= 0.125 - 1e-9 and G[:, 0].max() <= fr.m - 0.125 + 1e-9
    # the side is as small as the margins allow: one of them is tight
    tight_v = np.isclose(G[:, 1].max() - G[:, 1].min(), 0.75, rtol=1e-9)
    tight_h = np.isclose(G[:, 0].max() - G[:, 0].min(), fr.m - 0.25, rtol=1e-9)
    assert tight_v or tight_h
    assert G[:, 0].max() - G[:, 0].min() > fr.m - 1.25                         # no spare square
    np.testing.assert_allclose(tri.stats["area"], fr.m * fr.S ** 2, rtol=1e-12)
    np.testing.assert_allclose(tri.stats["hull_area"], 10.0 * 0.5, rtol=0.1)
    assert tri.stats["area_ratio"] < 2.5
    assert check(tri, P) == []


def test_collinear_area_ratio_is_reported_infinite():
    P = np.stack([np.linspace(0, 1, 30), np.linspace(0, 2, 30)], axis=1)
    tri = nonobtuse(P)
    assert check(tri, P) == []
    assert tri.stats["hull_area"] == 0.0 and tri.stats["area_ratio"] == float("inf")


@pytest.mark.parametrize("bad", [
    [[1.0, 2.0]],
    [[0.0, 0.0], [np.inf, 1.0]],
    [[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]],
    np.zeros((3, 3)),
])
def test_bad_input_raises_value_error(bad):
    with pytest.raises(ValueError):
        nonobtuse(bad)


def test_bad_option_raises():
    with pytest.raises(ValueError):
        nonobtuse(datasets.make("uniform", 10, 2), separation=0)


# ----------------------------------------------------------------------------- Fig. 8(b): merged rectangles

from planar.angle_bounded import rectangles  # noqa: E402
from planar.result import triangle_angles  # noqa: E402


@pytest.mark.parametrize("w", [1.0, 2.0, 3.0, 7.5, 100.0, 4096.0])
def test_rectangle_triangulation_is_acute_and_tiles_the_rectangle(w):
    P, T = rectangles.rectangle_triangulation(w)
    V = P[T]
    cross = ((V[:, 1, 0] - V[:, 0, 0]) * (V[:, 2, 1] - V[:, 0, 1])
             - (V[:, 1, 1] - V[:, 0, 1]) * (V[:, 2, 0] - V[:, 0, 0]))
    assert np.all(cross > 0)                                   # counter-clockwise
    np.testing.assert_allclose(cross.sum() / 2, w, rtol=1e-12)   # areas add up to the rectangle's
    # every edge is shared by two triangles in opposite directions, except the
    # boundary, which is the rectangle's outline through its side points only
    E = np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
    fwd = {tuple(e) for e in E}
    assert len(fwd) == len(E)
    bnd = [e for e in E if (e[1], e[0]) not in fwd]
    B = P[np.array(bnd)]
    on_side = (np.isclose(B[..., 0], 0) | np.isclose(B[..., 0], w)).all(1) | \
              (np.isclose(B[..., 1], 0) | np.isclose(B[..., 1], 1)).all(1)
    assert on_side.all()
    np.testing.assert_allclose(np.hypot(*(B[:, 1] - B[:, 0]).T).sum(), 2 * w + 2, rtol=1e-12)
    np.testing.assert_array_equal(P[:6], [[0, 0], [w, 0], [w, 1], [0, 1], [0, 0.5], [w, 0.5]])
    # and the validator agrees: a conforming triangulation of exactly the rectangle
    from planar import ConvexPolygon, PlanarTriangulation
    assert check(PlanarTriangulation(P, T, 4, domain=ConvexPolygon(P[:4]))) == []
    a = triangle_angles(P, T)
    # every angle acute, with the margin the module docstring derives (~1 / (4 w) rad)
    assert a.max() < 90.0 - 0.5 * np.degrees(1 / (4 * w)), a.max()


def test_rectangle_width_must_be_positive():
    with pytest.raises(ValueError, match="positive"):
        rectangles.rectangle_triangulation(0.0)


def test_merged_row_partitions_the_row_and_shifts_points_exactly():
    rng = np.random.default_rng(3)
    m = 100000
    G = np.stack([np.sort(rng.random(40)) * (m - 0.25) + 0.125, rng.random(40) * 0.75 + 0.125], 1)
    G[:5, 0] = G[0, 0] + rng.random(5) * 1e-3                    # several points in one square
    row = rectangles.MergedRow.from_points(G, m)
    assert row.merges
    # the compressed squares cover the real row in order, without gaps or overlaps
    assert row.start[0] == 0 and np.array_equal(row.start[1:], (row.start + row.width)[:-1])
    assert row.start[-1] + row.width[-1] == m
    w = row.width[row.spacers]
    assert w.min() >= 2 and w.max() <= rectangles.WIDTH_MAX
    # every square within KEEP of a point's square is kept
    q = np.floor(G[:, 0]).astype(int)
    near = np.unique((q[:, None] + np.arange(-rectangles.KEEP, rectangles.KEEP + 1)).ravel().clip(0, m - 1))
    c = np.searchsorted(row.start, near, side="right") - 1
    assert np.all(row.width[c] == 1)
    Gc = row.compress(G)
    assert Gc[:, 0].max() < row.m_c and np.array_equal(Gc[:, 1], G[:, 1])
    back = row.to_real(Gc.copy())
    assert back.tobytes() == G.tobytes()                        # whole-square shifts: exact


def test_thin_input_area_follows_the_hull_with_rectangles():
    """Section 3.3: runs of empty squares merged into rectangles (Fig. 8(b)) keep the
    side proportional to the height, so the covered area is O(1) times the hull's
    where ``4 n`` equal squares cover ~d / (4 n h) times it."""
    rng = np.random.default_rng(5)
    n = 300
    P = np.stack([rng.random(n), rng.random(n) * 1e-5], axis=1)
    tri = nonobtuse(P)
    old = nonobtuse(P, merge=False)
    for t in (tri, old):
        assert check(t, P) == []
        assert t.points[:n].tobytes() == P.tobytes()
    st = tri.stats
    assert st["rectangles"] > 0
    assert st["area_ratio"] < 2.5 < 50 < old.stats["area_ratio"]      # measured 1.4 and 86
    a = tri.angles()
    assert a.max() < 90.0 and abs(st["max_angle"] - a.max()) < 1e-6
    # O(n): at most n + 1 runs (+ one rectangle per WIDTH_MAX squares), and the
    # kept squares are those within KEEP of a point's square (or single gaps)
    assert st["rectangles"] <= n + 1 + st["m"] // rectangles.WIDTH_MAX
    assert st["kept_squares"] <= (2 * rectangles.KEEP + 2) * n
    assert tri.n_steiner < 400 * n
    oa = old.angles()
    assert oa.min() >= 36.0 and oa.max() <= 80.0                    # merge=False: [36, 80] kept


def test_fat_input_does_not_merge():
    P = datasets.make("uniform", 200, 2)
    a, b = nonobtuse(P), nonobtuse(P, merge=False)
    assert "rectangles" not in a.stats
    assert a.points.tobytes() == b.points.tobytes() and np.array_equal(a.simplices, b.simplices)


def test_rows_of_many_squares_are_capped_for_float64():
    # height 1e-12 of the length: the row would need ~10^12 squares; ROW_CAP of them
    rng = np.random.default_rng(6)
    P = np.stack([rng.random(50), rng.random(50) * 1e-12], axis=1)
    tri = nonobtuse(P)
    assert tri.stats["m"] <= rectangles.ROW_CAP
    assert check(tri, P) == [] and tri.angles().max() < 90.0


def test_spacers_next_to_split_squares_are_refused_and_more_squares_kept(monkeypatch):
    from planar import angle_bounded as ab
    rng = np.random.default_rng(7)
    P = np.stack([rng.random(40), rng.random(40) * 1e-4], axis=1)
    fr = Frame(P, "height", row_cap=rectangles.ROW_CAP)
    G = fr.to_grid(P)
    row = rectangles.MergedRow.from_points(G, fr.m, keep=0)     # spacers touch the points' squares
    tree = ab.separated_tree(row.compress(G), row.m_c, radius=1.0)
    assert not row.spacers_ok(tree)
    row = rectangles.MergedRow.from_points(G, fr.m)
    assert row.spacers_ok(ab.separated_tree(row.compress(G), row.m_c, radius=1.0))
    # the builder then keeps more squares until the spacers are clear
    monkeypatch.setattr(rectangles, "KEEP", 0)
    tri = nonobtuse(P)
    assert check(tri, P) == [] and tri.angles().max() < 90.0 and tri.stats["rectangles"] > 0


def test_thin_input_far_from_the_origin_keeps_rectangles_acute():
    # the row's side stays above 2^-22 of the coordinates' magnitude, so the
    # rectangles' near-right angles survive the rounding of the output
    rng = np.random.default_rng(8)
    P = np.stack([rng.random(200), rng.random(200) * 1e-7], axis=1) + [1e4, -3e3]
    tri = nonobtuse(P)
    assert check(tri, P) == []
    assert tri.angles().max() < 90.0
    assert tri.stats["rectangles"] > 0
    # (at least 4 n squares, or as many as 2^-22 of the magnitude allows)
    assert tri.stats["m"] == 4 * len(P) or tri.stats["root_size"] >= 2.0 ** -22 * np.abs(P).max()


def test_rectangles_narrow_as_rounding_grows():
    assert rectangles.width_limit(0.0) == rectangles.width_limit(2.0 ** -40) == rectangles.WIDTH_MAX
    assert rectangles.width_limit(2.0 ** -24) == 64
    assert rectangles.width_limit(2.0 ** -17) < 2                       # no merging at all
    # many points on a thin line far from the origin: 4 n squares, narrower rectangles
    rng = np.random.default_rng(9)
    n = 3000
    P = np.stack([rng.random(n), rng.random(n) * 1e-9], axis=1) + [1e5, 0.0]
    tri = nonobtuse(P)
    assert check(tri, P) == [] and tri.angles().max() < 90.0
    # measured: 607 rectangles of at most 14 squares (the limit without rounding: 4096)
    limit = rectangles.width_limit(2.0 ** -52 * np.abs(P).max() / tri.stats["root_size"])
    assert 2 <= limit < rectangles.WIDTH_MAX and tri.stats["rectangles"] > 0
    assert tri.stats["merged_squares"] <= limit * tri.stats["rectangles"]


@pytest.mark.parametrize("name", ["uniform", "clustered", "collinear", "mixed_scales", "offset_far"])
def test_certified_template_copies(name):
    """The builder's certificate: the triangles it marks (their templates' copies and
    warped ones measured below the templates' largest angle) are below the bound
    in output coordinates, and ``max_angle`` with it is the exact maximum (with
    merged rectangles and clusters too)."""
    import planar.angle_bounded as ab
    from planar.nonobtuse.clusters import triangulate_with_clusters
    from planar.nonobtuse import max_angle
    P = datasets.make(name, 400, 2, seed=3)
    frame = Frame(P, "height", row_cap=None)

    def build(Q, fr, proxy):
        return ab.build_quadtree_triangulation(Q, fr, variant="nonobtuse", merge=True, proxy=proxy, certify=True)

    tri = triangulate_with_clusters(P, frame, build)
    mask, bound = tri.template_angles
    assert len(mask) == len(tri.simplices)
    # far from the origin the tiles are too few ulps across to be certified: all measured
    assert mask.any() == (name != "offset_far")
    a = tri.angles()
    assert not mask.any() or a[mask].max() <= bound
    assert bound == ab.TEMPLATE_MAX_ANGLE + 1e-5
    if name == "uniform":
        # certified: template copies (their angles are a template triangle's) and
        # warped triangles of the points' blocks measured below the templates'
        # largest angle; measured: 93% of the triangles certified (50% with the
        # blocks left out whole), 30% of those warped ones
        from scipy.spatial import cKDTree

        from planar.angle_bounded.tiles import TILES
        from planar.result import triangle_angles
        tmpl = np.sort(np.concatenate([triangle_angles(t.points(), t.tris) for t in TILES]), 1)
        copy = cKDTree(tmpl).query(np.sort(a[mask], 1), p=np.inf)[0] < 1e-6
        assert mask.mean() > 0.85 and 0.1 < (~copy).mean() < 0.5
    assert max_angle(tri.points, tri.simplices, certified=(mask, bound)) == max_angle(tri.points, tri.simplices)
    # a bound above every angle falls back to measuring all triangles: still exact
    everything = np.ones(len(mask), dtype=bool)
    assert max_angle(tri.points, tri.simplices, certified=(everything, 90.0)) == max_angle(tri.points, tri.simplices)
    assert abs(max_angle(tri.points, tri.simplices) - a.max()) < 1e-9
    with pytest.raises(ValueError, match="rows"):
        max_angle(tri.points, tri.simplices, certified=(mask[:-1], bound))
