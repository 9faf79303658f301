"""ndtree.triangulation.unique_edges against a brute-force set of vertex pairs."""
import itertools

import numpy as np
import pytest
from hypothesis import given, strategies as st

from ndtree.triangulation import unique_edges


def _brute(S):
    return sorted({(min(r[i], r[j]), max(r[i], r[j]))
                   for r in S.tolist() for i, j in itertools.combinations(range(len(r)), 2)})


@given(st.integers(2, 6), st.integers(1, 40), st.integers(1, 200), st.integers(0, 2**32 - 1))
def test_unique_edges_matches_brute_force(k, m, nv, seed):
    S = np.random.default_rng(seed).integers(0, nv, (m, k))
    E = unique_edges(S)
    assert E.dtype == np.intp and E.shape[1] == 2
    assert [tuple(e) for e in E.tolist()] == _brute(S)


@pytest.mark.parametrize("dtype", [np.int32, np.int64, np.uint16])
def test_unique_edges_input_untouched_any_int_dtype(dtype):
    S = np.array([[0, 1, 2], [2, 1, 3], [70000 % 65535, 0, 1]], dtype=dtype)
    before = S.copy()
    E = unique_edges(S)
    np.testing.assert_array_equal(S, before)
    assert [tuple(e) for e in E.tolist()] == _brute(S.astype(np.int64))


def test_unique_edges_large_labels_and_empty():
    S = np.array([[2**40, 5, 2**40 + 1]])            # beyond 2^31 labels: the row path
    assert unique_edges(S).tolist() == [[5, 2**40], [5, 2**40 + 1], [2**40, 2**40 + 1]]
    assert unique_edges(np.empty((0, 3), dtype=np.intp)).shape == (0, 2)


def _sorted(e):
    return e[np.lexsort((e[:, 1], e[:, 0]))]


def test_disk_edges_square_and_rejections():
    from ndtree.triangulation import disk_edges
    T = np.array([[0, 1, 2], [0, 2, 3]])              # the unit square, counter-clockwise
    cycle = np.array([0, 1, 2, 3])
    assert _sorted(disk_edges(T, 4, cycle)).tolist() == unique_edges(T).tolist()
    assert disk_edges(T, 4, cycle[:3]) is None        # a boundary vertex missing
    assert disk_edges(np.vstack([T, T]), 4, cycle) is None   # overlapping triangles
    assert disk_edges(T[:, :2], 4, cycle) is None


@pytest.mark.parametrize("variant", ["aligned", "truncated"])
@pytest.mark.parametrize("n", [40, 600])
def test_planar_row_edges_take_the_disk_path(variant, n):
    """The row variants list their edges without a sort (the row is a disk with a known
    boundary cycle); the result equals the generic sort over the whole catalogue."""
    import planar
    from datasets import CATALOGUE, make
    from ndtree.triangulation import disk_edges
    for name in sorted(CATALOGUE):
        pts = make(name, n, 2, seed=n)
        tri = planar.triangulate(pts, variant)
        fast = disk_edges(tri.simplices, len(tri.points), tri.boundary_cycle)
        assert fast is not None, name
        ref = unique_edges(tri.simplices)
        np.testing.assert_array_equal(_sorted(fast), ref, err_msg=name)
        np.testing.assert_array_equal(_sorted(np.asarray(tri.edges)), ref, err_msg=name)
