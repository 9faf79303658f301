"""planar at the ends of float64's range: near-overflow coordinates (the validator's
per-square containment of Sections 2.2-3) and subnormal pairs a few ulps apart (the
exact power-of-two prescale, ``ndtree._scale``, and the rows of root squares of
Sections 3.2-3.3)."""
from __future__ import annotations

import re

import numpy as np
import pytest

import ndtree
import planar
from ndtree._scale import scale_exponent
from ndtree.triangulation import Tree

BIG3 = [[4.600491104988641e+307, 8.543210309104974e+307], [1.2957737305524788e+307, 8.526902992547774e+307],
        [2.802886302566987e+307, 3.8050552556182087e+307]]
TINY = 5e-324                                   # 2**-1074, the smallest subnormal
VARIANTS = list(dict.fromkeys(list(planar.VARIANTS) + ["angle-bounded", "nonobtuse"]))

#: the refusals a subnormal input may justify: its Steiner points have no float64 at
#: its magnitude, or (basic) all points lie on one line
SUBNORMAL_REFUSALS = r"below float64's normal range|collinear"


def test_basic_near_overflow_passes_the_square_check():
    """The centroids of BIG3's triangles sum coordinates beyond float64's largest
    value (3 * 6.2e307): the square check must locate them all the same."""
    P = np.array(BIG3)
    tri = planar.triangulate(P, "basic")
    assert ndtree.check(tri, P) == []
    V = np.asarray(tri.points)[tri.simplices]
    with np.errstate(over="ignore"):
        assert not np.isfinite(V.sum(axis=1)).all()        # the case this test is about


def test_square_check_still_catches_a_moved_tree_near_overflow():
    P = np.array(BIG3)
    tri = planar.triangulate(P, "basic")
    t = tri.tree
    side = t.root_size * 2.0 ** -int(t.leaf_level.max())
    tri.tree = Tree(root_lo=t.root_lo + side / 2, root_size=t.root_size, leaf_anchor=t.leaf_anchor,
                    leaf_level=t.leaf_level, point_leaf=t.point_leaf, balance=t.balance,
                    truncate=t.truncate, floor_level=t.floor_level, n_input=t.n_input)
    assert any(d.startswith("triangle-outside-square") for d in ndtree.check(tri, P))


@pytest.mark.parametrize("k", [1, 2, 3, 64])
def test_scale_exponent_sees_a_few_ulp_subnormal_extent(k):
    """``hi / 2 - lo / 2`` rounds a 1-ulp subnormal extent to 0: the extent must be
    taken exactly, so that such inputs are scaled into the normal range."""
    P = np.array([[k * TINY, 0.0], [0.0, 0.0]])
    e = scale_exponent(P)
    assert e > 0
    Q = np.ldexp(P, e)
    assert 0.5 <= np.ptp(Q) < 2.0 ** 129 and np.all(np.ldexp(Q, -e) == P)


@pytest.mark.parametrize("variant", VARIANTS)
def test_one_ulp_subnormal_pair(variant):
    """Every variant gives the same documented refusal on two points 2**-1074 apart:
    their Steiner points would be subnormals (basic: two points are collinear)."""
    P = np.array([[TINY, 0.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match="collinear" if variant == "basic" else "below float64's normal range"):
        planar.triangulate(P, variant)


def _subnormal_cases():
    cases = [[[k * TINY, 0.0], [0.0, 0.0]] for k in (1, 2, 3, 5, 8, 17, 64)]
    for k in (1, 2, 7, 64):
        for off in ((0.0, k * TINY), (k * TINY, k * TINY), (-k * TINY, 2 * TINY), (3 * TINY, -k * TINY)):
            cases.append([[k * TINY, 0.0], [0.0, 0.0], list(off)])
        cases.append([[1e-320 + k * TINY, 2e-321], [1e-320, 2e-321]])
    return cases


@pytest.mark.parametrize("variant", VARIANTS)
def test_subnormal_pairs_give_valid_output_or_a_documented_refusal(variant):
    """The class around the 1-ulp pair: pairs and triangles a few ulps apart among
    subnormals, at the origin and offset from it."""
    for P in _subnormal_cases():
        P = np.array(P)
        snap = P.copy()
        try:
            tri = planar.triangulate(P, variant)
        except ValueError as exc:
            assert re.search(SUBNORMAL_REFUSALS, str(exc)), (P.tolist(), str(exc))
        else:
            assert ndtree.check(tri, P) == [], P.tolist()
        assert np.array_equal(P, snap)


def test_frame_refuses_a_side_that_rounds_to_zero():
    """The row of root squares of Section 3.3 (side proportional to the height, over
    the row's length) built directly on a 1-ulp subnormal extent has no side: a
    ValueError naming the pair, not a division by zero."""
    from planar.angle_bounded import Frame
    with pytest.raises(ValueError, match=r"points \[0, 1\] are too close"):
        Frame(np.array([[TINY, 0.0], [0.0, 0.0]]), "height")


def test_nonobtuse_direct_call_on_a_one_ulp_pair():
    from planar.nonobtuse import nonobtuse
    with pytest.raises(ValueError, match="too close"):
        nonobtuse(np.array([[TINY, 0.0], [0.0, 0.0]]))
