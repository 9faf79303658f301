"""Acute connections across scale gaps (planar.cluster_bridge): the blocks of the
cluster shortcut of Theorem 5."""
import numpy as np
import pytest

import planar
from planar.nonobtuse import bridge as cb
from planar.nonobtuse import max_angle


@pytest.mark.parametrize("k", [8, 16])
def test_annulus_tiles_its_region_with_acute_triangles(k):
    P, T = cb.annulus(k)
    lo, hi = cb.annulus_margins(k)
    assert hi < 81.5 and lo > 17.0
    q = 4 * k
    # the square's boundary points and the octagon's 8 vertices lead the list
    assert np.array_equal(P[:q], cb.square_boundary(k))
    assert np.allclose(P[q:q + 8], cb.octagon(cb.annulus_apothem(k)))
    # every square edge and every octagon edge is an edge of exactly one triangle
    E = np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1)
    e, cnt = np.unique(E, axis=0, return_counts=True)
    bnd = {tuple(sorted((i, (i + 1) % q))) for i in range(q)}
    bnd |= {tuple(sorted((q + i, q + (i + 1) % 8))) for i in range(8)}
    once = {tuple(x) for x in e[cnt == 1]}
    assert once == bnd
    assert np.all(cnt <= 2)
    # counter-clockwise, and the region's area exactly
    V = P[T]
    cr = (V[:, 1, 0] - V[:, 0, 0]) * (V[:, 2, 1] - V[:, 0, 1]) - (V[:, 1, 1] - V[:, 0, 1]) * (V[:, 2, 0] - V[:, 0, 0])
    assert np.all(cr > 0)
    a = cb.annulus_apothem(k)
    assert 0.5 * cr.sum() == pytest.approx(8 * a * a * np.tan(np.pi / 8) - 1.0, rel=1e-12)


def test_corner_star_link_is_on_the_eight_rays():
    P, T, link = cb.corner_star()
    assert np.all(P[0] == 0)
    ang = np.degrees(np.arctan2(P[link, 1], P[link, 0])) % 360
    assert np.allclose(ang, np.arange(8) * 45.0, atol=1e-12)
    assert (np.any(T == 0, axis=1)).sum() == 8


@pytest.mark.parametrize("ratio,depth", [(2.0 ** -4, 1), (2.0 ** -12, 1), (2.0 ** -20, 1),
                                         (2.0 ** -12, 2), (2.0 ** -8, 3)])
def test_cluster_tile_is_valid_and_acute(ratio, depth):
    tri = cb.cluster_tile(ratio, depth)
    assert planar.check(tri) == []
    assert max_angle(tri.points, tri.triangles) < 90.0
    assert tri.angles().min() > 0
    # a constant number of vertices per bridge, whatever the ratio
    assert len(tri.points) == 457 + 208 * depth
    a8, a16 = cb.annulus_apothem(8), cb.annulus_apothem(16)
    assert tri.stats["scale_gap"] == pytest.approx((ratio / (4 * a8)) ** (depth - 1) * ratio / (8 * a16))


def test_cluster_tile_spans_the_gap_it_claims():
    tri = cb.cluster_tile(2.0 ** -12, 2)
    e = np.sqrt(((tri.points[tri.triangles[:, 1]] - tri.points[tri.triangles[:, 0]]) ** 2).sum(1))
    # the shortest edge is an edge of the innermost tiles (side innermost_tile)
    assert e.min() == pytest.approx(tri.stats["innermost_tile"] / 4, rel=0.5)


def test_thin_triangles_margin_shrinks_with_the_ratio():
    worst = [90 - max_angle(*(lambda t: (t.points, t.triangles))(cb.cluster_tile(r, 1))) for r in (2.0 ** -6, 2.0 ** -12)]
    # margin ~ 0.83 ratio radians
    assert worst[0] == pytest.approx(np.degrees(0.83 * 2.0 ** -6), rel=0.1)
    assert worst[1] == pytest.approx(np.degrees(0.83 * 2.0 ** -12), rel=0.1)


@pytest.mark.parametrize("ratio,depth,msg", [(0.0, 1, "ratio"), (0.1, 1, "ratio"), (float("nan"), 1, "ratio"),
                                             (2.0 ** -8, 0, "depth"), (2.0 ** -8, 1.5, "depth"),
                                             (2.0 ** -16, 2, "float64")])
def test_cluster_tile_rejects_bad_arguments(ratio, depth, msg):
    with pytest.raises(ValueError, match=msg):
        cb.cluster_tile(ratio, depth)
