"""planar at the edges of float64: points a few ulps apart, subnormal and near-overflow
coordinates, large offsets; and the messages and options of the entry point.

Every result is judged by the validator (``planar.check(tri, pts) == []``) with the
input rows bitwise unchanged, or must be a ``ValueError`` whose message is true.
"""
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import planar
from planar.variants import QUADTREE_VARIANTS

SMALL = settings(max_examples=12, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow])


def _judge(pts, variant):
    """The triangulation of ``pts`` (validated, input bitwise kept, caller's array
    untouched), or the ValueError it raised."""
    keep = pts.copy()
    try:
        tri = planar.triangulate(pts, variant)
    except ValueError as exc:
        assert np.array_equal(pts, keep)
        return exc
    assert np.array_equal(pts, keep)
    assert planar.check(tri, pts) == []
    assert tri.points[:len(pts)].tobytes() == pts.tobytes()
    return tri


# ----------------------------------------------------------------------------- ulp neighbours

def test_truncated_keeps_a_point_next_to_another():
    pts = np.array([[0.0, 0.0], [1e-14, 0.0], [1.0, 1.0]])
    tri = _judge(pts, "truncated")
    assert not isinstance(tri, Exception)


def test_truncated_keeps_ulp_neighbours():
    rng = np.random.default_rng(0)
    a = rng.random((250, 2))
    pts = np.concatenate([a, np.nextafter(a[:125], np.inf)])
    tri = _judge(pts, "truncated")
    assert not isinstance(tri, Exception)
    assert tri.stats["frame_turn"] is None          # the exact frame


@SMALL
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 24), k=st.integers(1, 4),
       ulps=st.integers(1, 3))
def test_ulp_neighbours_every_quadtree_variant(seed, n, k, ulps):
    rng = np.random.default_rng(seed)
    a = rng.random((n, 2)) * rng.choice([1.0, 1e3, 1e-3])
    b = a[:k].copy()
    for _ in range(ulps):
        b = np.nextafter(b, np.inf)
    pts = np.concatenate([a, b])
    for variant in QUADTREE_VARIANTS:
        out = _judge(pts, variant)
        if isinstance(out, ValueError):
            assert variant != "truncated", out      # floor squares hold several points
            msg = str(out)
            assert "truncate=True" not in msg       # planar.triangulate takes no such argument
            if "too close" in msg:
                assert "variant='truncated'" in msg


@pytest.mark.parametrize("variant", ["angle-bounded", "nonobtuse"])
def test_ulp_neighbours_graded_variants(variant):
    rng = np.random.default_rng(3)
    a = rng.random((12, 2))
    pts = np.concatenate([a, np.nextafter(a[:2], np.inf)])
    out = _judge(pts, variant)
    if isinstance(out, ValueError):
        assert "too close" in str(out)


def test_builder_refuses_to_drop_an_input_point(monkeypatch):
    from planar import variants
    real = variants._BUILDERS["aligned"]

    def dropping(pts):
        tri = real(pts)
        T = tri.simplices
        tri.simplices = T[~np.any(T == 0, axis=1)]
        return tri

    monkeypatch.setitem(variants._BUILDERS, "aligned", dropping)
    with pytest.raises(RuntimeError, match="input points 0 in no triangle"):
        planar.triangulate(np.random.default_rng(1).random((20, 2)), "aligned")


# ----------------------------------------------------------------------------- messages, options

def test_too_close_names_the_planar_remedy():
    pts = np.array([[0.0, 0.0], [1e-14, 0.0], [1.0, 1.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match="variant='truncated'") as info:
        planar.triangulate(pts, "aligned")
    assert "truncate=True" not in str(info.value)
    _judge(pts, "truncated")                        # and the advice works


@pytest.mark.parametrize("project", ["no", "yes", 0, 1, None, "False"])
def test_project_only_bool(project):
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    with pytest.raises(ValueError, match="project must be True or False"):
        planar.triangulate(pts, "aligned", project=project)
    with pytest.raises(ValueError, match="project must be True or False"):
        planar.to_plane(pts, project=project)


def test_project_bools_accepted():
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    for project in (True, False, np.True_, np.False_):
        planar.triangulate(pts, "aligned", project=project)


def test_not_coplanar_ties_by_row():
    # a regular tetrahedron's vertices in shuffled orders: three equal distances
    base = np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1], [0.3, 0.2, 0.1]])
    for perm in ([0, 1, 2, 3, 4], [3, 1, 0, 2, 4], [2, 3, 1, 0, 4]):
        with pytest.raises(ValueError) as info:
            planar.to_plane(base[perm])
        worst = str(info.value).split("worst rows ")[1].split(" at")[0]
        rows = [int(r) for r in worst.split(", ")]
        dist = [float(d) for d in str(info.value).split("distances ")[1].split(";")[0].split(", ")]
        for (r0, d0), (r1, d1) in zip(zip(rows, dist), zip(rows[1:], dist[1:])):
            assert d0 > d1 or (d0 == d1 and r0 < r1)


# ----------------------------------------------------------------------------- magnitudes

ALL_VARIANTS = planar.VARIANTS


def _true_magnitude_error(exc):
    """A refusal at the ends of float64's range must say so, and never with a message
    about the geometry that is false here."""
    msg = str(exc)
    for false in ("all points coincide", "counter-clockwise", "data must be finite"):
        assert false not in msg, msg
    assert not re.search(r"(-\d+|\b0) levels", msg), msg
    return msg


@pytest.mark.parametrize("mag", [1e-300, 1e-310, 1e-313, 1e-318])
@pytest.mark.parametrize("variant", ALL_VARIANTS)
def test_subnormal_coordinates(variant, mag):
    rng = np.random.default_rng(7)
    for _ in range(3 if variant in QUADTREE_VARIANTS else 1):    # subnormal arithmetic is slow
        pts = rng.random((5, 2)) * mag
        out = _judge(pts, variant)
        if isinstance(out, ValueError):
            assert "below float64's normal range" in _true_magnitude_error(out)


@pytest.mark.parametrize("variant", ALL_VARIANTS)
def test_near_overflow_coordinates(variant):
    rng = np.random.default_rng(11)
    for lo, hi in ((3e307, 8e307), (-8e307, -3e307), (-6e307, 6e307), (-1.7e308, 1.7e308)):
        u = rng.random((6, 2))
        pts = lo * (1 - u) + hi * u                 # finite also when hi - lo is not
        out = _judge(pts, variant)
        if isinstance(out, ValueError):
            assert "beyond float64's largest value" in _true_magnitude_error(out)
            assert "scale the points down by a power of two" in str(out)


def test_spanning_the_float_range_is_not_coincident():
    pts = np.array([[-1.7e308, 0.0], [1.7e308, 1e300], [0.0, 1.7e308], [1e300, -1e308]])
    for variant in ALL_VARIANTS:
        out = _judge(pts, variant)
        if isinstance(out, ValueError):
            _true_magnitude_error(out)
    # and the advice works: scaled down by a power of two, every variant succeeds
    for variant in ALL_VARIANTS:
        assert not isinstance(_judge(np.ldexp(pts, -4), variant), Exception)


@pytest.mark.parametrize("variant", ALL_VARIANTS)
def test_scaled_copies_agree(variant):
    """A prescaled build is the unit build times the power of two, bitwise."""
    pts = np.random.default_rng(5).random((10, 2))
    ref = planar.triangulate(pts, variant)
    for k in (-1000, 900):                          # both outside [2**-128, 2**128]
        big = np.ldexp(pts, k)
        tri = _judge(big, variant)
        assert not isinstance(tri, Exception)
        assert np.array_equal(tri.simplices, ref.simplices)
        assert np.array_equal(tri.points, np.ldexp(ref.points, k))


@pytest.mark.parametrize("offset", [1e15, -1e15, 1e12])
def test_offsets(offset):
    rng = np.random.default_rng(2)
    for spread in (1e2, 1e4):
        pts = np.unique(np.round(rng.random((30, 2)) * spread) + offset, axis=0)
        results = {variant: _judge(pts, variant) for variant in ALL_VARIANTS}
        for variant, out in results.items():
            if isinstance(out, ValueError):
                msg = _true_magnitude_error(out)
                # advice that works: a variant it names triangulates these points, or
                # the translation it suggests lets this variant do so
                named = [v for v in ("aligned", "truncated", "basic")
                         if f"variant='{v}'" in msg or f"or '{v}'" in msg]
                works = any(not isinstance(results[v], Exception) for v in named)
                translate = "translate the points towards the origin" in msg
                if translate:
                    works |= not isinstance(_judge(pts - offset, variant), Exception)
                assert works or not (named or translate), (variant, msg)


@pytest.mark.parametrize("truncate", [False, True])
def test_ndtree_prescale(truncate):
    import ndtree
    pts = np.random.default_rng(4).random((12, 2))
    ref = ndtree.triangulate(pts, truncate=truncate)
    for k in (-1000, 960):
        big = np.ldexp(pts, k)
        keep = big.copy()
        tri = ndtree.triangulate(big, truncate=truncate)
        assert np.array_equal(big, keep)
        assert ndtree.check(tri, big) == []
        assert tri.points[:len(big)].tobytes() == big.tobytes()
        assert np.array_equal(tri.simplices, ref.simplices)
        tree = ndtree.build(big, truncate=truncate)
        assert tree.root_size == np.ldexp(ref.tree.root_size, k)
    span = np.array([[-1.7e308, 0.0], [1.7e308, 1e300], [0.0, 1.7e308]])
    with pytest.raises(ValueError, match="beyond float64's largest value"):
        ndtree.triangulate(span, truncate=truncate)


# ----------------------------------------------------------------------------- clipping

@SMALL
@given(k=st.integers(1, 7), j=st.integers(1, 3), eps=st.sampled_from([1e-30, 1e-20, 1e-17, 1e-15, 5e-324]),
       left=st.sampled_from([0.0, 0.1, 0.3]), diagonal=st.booleans())
def test_basic_point_on_quadtree_line_just_inside_hull_edge(k, j, eps, left, diagonal):
    """A point on a quadtree line a hair inside a hull edge: its piece's vertices (the
    corner on the edge and the point just above) must keep their order."""
    x = (2 * k - 1) / 16.0 if j == 1 else k / 8.0
    if diagonal:                                    # hull edge y = x, the point just above it
        pts = np.array([[0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [x, x + eps]])
    else:                                           # hull edge y = 0
        pts = np.array([[0.0, 1.0], [left, 0.0], [1.0, 0.0], [max(x, left + 1 / 64), eps]])
    out = _judge(pts, "basic")
    assert not isinstance(out, Exception), out


def test_basic_issue_example():
    pts = np.array([[0, 1], [0.1, 0], [1, 0], [0.5, 1e-20]])
    assert not isinstance(_judge(pts, "basic"), Exception)


# ----------------------------------------------------------------------------- Steiner points onto inputs

def test_truncated_ulp_pair_at_the_root_corner():
    """The root square's corner (max x, min y in the frame) is made of the coordinates
    of a 1-ulp pair: delivered at the offset's rounding it lands on input 2; the exact
    frame keeps every input point."""
    pts = np.array([[100000.96123073048, -100000.0779677632], [100000.76770771116, -100000.77262678562],
                    [100000.76770771116, -100000.77262678563]])
    tri = _judge(pts, "truncated")
    assert not isinstance(tri, Exception)
    assert tri.stats["frame_turn"] is None
    out = _judge(pts, "aligned")                   # the pair is too close for an untruncated tree
    assert isinstance(out, ValueError) and "too close" in str(out)


def test_rotated_frame_refuses_steiner_points_on_inputs():
    from planar.quadtree import FrameMerges
    from planar.quadtree.aligned import build_in_frame as _quadtree_once
    pts = np.array([[100000.96123073048, -100000.0779677632], [100000.76770771116, -100000.77262678562],
                    [100000.76770771116, -100000.77262678563]])
    with pytest.raises(FrameMerges):
        _quadtree_once(pts, aligned=True, truncate=True, variant="truncated", turn=0.0)


def test_steiner_near_inputs_edges():
    from planar.repair import steiner_near_inputs
    work = np.array([[0.0, 0.0], [1.0, 1.0], [1e-12, 0.0], [0.0, 0.0], [1.0, 0.0]])
    T = np.array([[0, 2, 1], [3, 4, 1]])
    assert steiner_near_inputs(work, T, 2, 1e-11, [0, 1]).tolist() == [[0, 2]]   # 3 == 0: the vertex itself
    assert steiner_near_inputs(work, T, 2, 1e-13, [0, 1]).tolist() == []
    assert steiner_near_inputs(work, T, 2, 1e-11, [1]).tolist() == []


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 30), k=st.integers(1, 3), exp=st.integers(3, 12),
       spread=st.sampled_from([1.0, 10.0, 1e3]), axis=st.integers(0, 2))
@example(seed=70, n=3, k=3, exp=7, spread=1e3, axis=1)      # each lost an input point to the
@example(seed=83, n=3, k=2, exp=6, spread=10.0, axis=0)     # rotated frame's rounding
@example(seed=118, n=9, k=1, exp=4, spread=1.0, axis=1)
def test_ulp_pairs_at_offsets(seed, n, k, exp, spread, axis):
    """Random points at offsets 1e3 .. 1e12 with 1-ulp neighbours: truncated keeps every
    point (validated); aligned triangulates them or refuses the pair as too close."""
    rng = np.random.default_rng(seed)
    a = rng.random((n, 2)) * spread + 10.0 ** exp * rng.choice([1.0, -1.0], size=2)
    b = a[:min(k, n)].copy()
    cols = [0, 1] if axis == 2 else [axis]
    b[:, cols] = np.nextafter(b[:, cols], np.inf)
    pts = np.concatenate([a, b])
    if len(np.unique(pts, axis=0)) < len(pts):
        return
    tri = _judge(pts, "truncated")
    assert not isinstance(tri, Exception), tri
    out = _judge(pts, "aligned")
    if isinstance(out, ValueError):
        assert "too close" in str(out) and "variant='truncated'" in str(out), out
