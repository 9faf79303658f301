"""Exact Euclidean minimum spanning trees: ``ndtree.emst``.

Every tree is checked against a brute-force MST of the complete graph
(Prim's algorithm on the dense distance matrix).
With tied distances several trees are minimal, so totals are compared, and the
returned edges are checked to form a spanning tree.
"""
from __future__ import annotations

import doctest
import importlib
import os
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial.distance import pdist, squareform

from ndtree.emst import emst, mst_length

M = importlib.import_module("ndtree.emst")  # the module (the package exports the function)

try:
    from hypothesis import HealthCheck, given, settings, strategies as st
    from hypothesis.extra import numpy as hnp
except ImportError:  # pragma: no cover
    given = None

try:
    import mlpack  # noqa: F401
    HAVE_MLPACK = True
except ImportError:  # pragma: no cover
    HAVE_MLPACK = False


def brute_length(X):
    """Total length of an MST of the complete graph: Prim on the distance matrix.

    (``scipy.sparse.csgraph.minimum_spanning_tree`` on a dense matrix drops
    entries below 1e-8 as "missing", so it is not used for the reference.)
    """
    D = squareform(pdist(np.asarray(X, dtype=float)))
    n = len(D)
    done = np.zeros(n, bool)
    done[0] = True
    best = D[0].copy()
    total = 0.0
    for _ in range(n - 1):
        best[done] = np.inf
        j = int(np.argmin(best))
        total += best[j]
        done[j] = True
        np.minimum(best, D[j], out=best)
    return total


def check_tree(X, E):
    """``E`` is a spanning tree of ``X`` in the documented format."""
    n = len(X)
    assert E.dtype == np.intp
    assert E.shape == (n - 1, 2)
    assert np.all(E[:, 0] < E[:, 1])
    assert E.min() >= 0 and E.max() < n
    G = coo_matrix((np.ones(n - 1), (E[:, 0], E[:, 1])), shape=(n, n))
    ncomp, _ = connected_components(G, directed=False)
    assert ncomp == 1
    # sorted by length, then i, then j (lengths as the module computes them,
    # which agree with the naive formula to rounding)
    length = M._lengths(X, E[:, 0], E[:, 1])
    key = np.lexsort((E[:, 1], E[:, 0], length))
    assert_array_equal(key, np.arange(n - 1))
    with np.errstate(over="ignore"):
        naive = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)
    if np.all(np.isfinite(naive)) and naive.min() > 1e-150:
        assert_allclose(length, naive, rtol=1e-14)
    return float(length.sum())


def assert_exact(X, **kw):
    X = np.asarray(X, dtype=float)
    E = emst(X, **kw)
    total = check_tree(X, E)
    ref = brute_length(X)
    assert_allclose(total, ref, rtol=1e-11)
    assert_allclose(mst_length(X, **kw), ref, rtol=1e-11)
    return E


def unique_rows(X):
    return np.unique(X, axis=0)


# ---------------------------------------------------------------------------
# random inputs in every dimension

@pytest.mark.parametrize("d", range(1, 9))
def test_uniform_random_matches_brute_force(d):
    rng = np.random.default_rng(100 + d)
    for n in (2, 3, 5, 17, 60, 250):
        assert_exact(rng.random((n, d)))


@pytest.mark.parametrize("d", range(1, 9))
def test_clustered_matches_brute_force(d):
    rng = np.random.default_rng(200 + d)
    for n, k, sigma in ((80, 3, 1e-3), (300, 12, 1e-2), (400, 40, 1e-4), (300, 2, 0.3)):
        centres = rng.random((k, d)) * 10
        X = centres[rng.integers(0, k, n)] + sigma * rng.standard_normal((n, d))
        assert_exact(X)


@pytest.mark.parametrize("d", range(1, 9))
def test_collinear_matches_brute_force(d):
    rng = np.random.default_rng(300 + d)
    direction = rng.standard_normal(d)
    X = unique_rows(np.outer(rng.random(300), direction) + rng.standard_normal(d))
    assert_exact(X)
    # equally spaced on a line: all neighbouring distances tie
    X = np.outer(np.arange(50.0), direction)
    assert_exact(X)


@pytest.mark.parametrize("d", range(1, 9))
def test_grid_with_many_ties(d):
    side = {1: 40, 2: 12, 3: 6, 4: 4, 5: 3, 6: 3, 7: 2, 8: 2}[d]
    g = np.stack(np.meshgrid(*[np.arange(side)] * d, indexing="ij"), -1).reshape(-1, d)
    X = g.astype(float)
    E = assert_exact(X)
    assert_allclose(mst_length(X), len(X) - 1)  # unit steps
    rng = np.random.default_rng(d)
    sub = unique_rows(X[rng.integers(0, len(X), max(2, len(X) // 2))])
    assert_exact(sub)
    assert len(E) == len(X) - 1


def test_mixed_scales_and_shapes():
    rng = np.random.default_rng(7)
    # a dense blob, a sparse halo and a far satellite
    X = np.vstack([rng.standard_normal((200, 3)) * 1e-3,
                   rng.standard_normal((50, 3)),
                   rng.standard_normal((20, 3)) * 1e-2 + 50])
    assert_exact(X)
    # points on a sphere, a thin slab, integer lattice jitter
    S = rng.standard_normal((300, 4))
    assert_exact(S / np.linalg.norm(S, axis=1)[:, None])
    assert_exact(rng.random((300, 3)) * [1, 1, 1e-6])
    assert_exact(unique_rows(rng.integers(0, 5, (300, 3)) + 1e-9 * rng.random((300, 3))))


# ---------------------------------------------------------------------------
# the internal exact paths, forced

def check_internal(X, k):
    """The raw numpy path with a ``k``-NN table of size ``k``: exact spanning tree."""
    X = np.asarray(X, dtype=float)
    a, b = M._emst_numpy(M._normalise(X), k=k)
    assert len(a) == len(X) - 1
    G = coo_matrix((np.ones(len(a)), (a, b)), shape=(len(X),) * 2)
    assert connected_components(G, directed=False)[0] == 1
    assert_allclose(np.linalg.norm(X[a] - X[b], axis=1).sum(), brute_length(X), rtol=1e-11)


@pytest.mark.parametrize("k", [1, 2, 4])
def test_small_neighbour_tables_force_exact_queries(k):
    """With tiny k-NN tables almost every certificate needs the exact queries."""
    rng = np.random.default_rng(k)
    for d in (2, 3, 5, 8):
        check_internal(rng.random((300, d)), k)
        check_internal(rng.random((8, d))[rng.integers(0, 8, 300)] + 1e-3 * rng.random((300, d)), k)


@pytest.mark.parametrize("disable", [("_refine_balls",),
                                     ("_refine_balls", "_refine_knn", "_exact_small")])
def test_label_bit_split_path(monkeypatch, disable):
    """The label-bit split (with colouring) alone must also be exact."""
    for name in disable:
        if name == "_refine_knn":
            monkeypatch.setattr(M._Boruvka, name, lambda self, Q, *a, **k: Q)
        else:
            monkeypatch.setattr(M._Boruvka, name, lambda self, *a, **k: None)
    rng = np.random.default_rng(11)
    for d in (2, 3, 6):
        for X in (rng.random((400, d)),
                  rng.random((30, d))[rng.integers(0, 30, 400)]
                  + 1e-3 * rng.standard_normal((400, d)),
                  unique_rows(np.outer(rng.random(400), rng.random(d)))):
            for k in (2, 8):
                check_internal(X, k)


def test_larger_clustered_input_uses_component_queries():
    rng = np.random.default_rng(5)
    X = rng.random((60, 3))[rng.integers(0, 60, 3000)] + 1e-4 * rng.standard_normal((3000, 3))
    assert_exact(X)


# ---------------------------------------------------------------------------
# API details

def test_two_and_three_points():
    E = emst([[0.0, 0.0], [3.0, 4.0]])
    assert_array_equal(E, [[0, 1]])
    assert E.dtype == np.intp
    assert mst_length([[0.0, 0.0], [3.0, 4.0]]) == 5.0
    assert_array_equal(emst([[0.0], [10.0], [1.0]]), [[0, 2], [1, 2]])
    assert_array_equal(emst([[5.0, 0, 0], [0, 0, 0]]), [[0, 1]])


def test_docstring_examples():
    res = doctest.testmod(M, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0 and res.attempted > 0


def test_input_not_modified_and_array_likes():
    rng = np.random.default_rng(3)
    X = rng.random((100, 3))
    keep = X.copy()
    X.setflags(write=False)
    E = emst(X)
    assert_array_equal(X, keep)
    assert_array_equal(emst(X.tolist()), E)
    assert_array_equal(emst(np.asfortranarray(keep)), E)
    Xi = np.arange(30).reshape(10, 3) ** 2
    assert_array_equal(emst(Xi), emst(Xi.astype(float)))
    assert_array_equal(emst(keep.astype(np.float32)), emst(keep.astype(np.float32).astype(float)))


@pytest.mark.parametrize("scale", [1e200, 1e-200, 1e300, 1e-300, 1e-310])
def test_extreme_scales(scale):
    """No overflow or underflow of squared distances, in the tree or its length."""
    rng = np.random.default_rng(9)
    X = rng.random((200, 3))
    L = mst_length(X * scale)
    assert np.isfinite(L) and L > 0
    assert_allclose(L, brute_length(X) * scale, rtol=1e-9)
    if scale >= 1e-300:  # normal numbers: the same tree as unscaled
        assert_array_equal(emst(X * scale), emst(X))
        assert_allclose(L, brute_length(X) * scale, rtol=1e-12)


def test_extent_beyond_float_range():
    rng = np.random.default_rng(4)
    X = (rng.random((100, 2)) - 0.5) * 1.7e308 * 1.5  # extents overflow, coordinates do not
    with np.errstate(over="ignore"):
        assert not np.all(np.isfinite(X.max(axis=0) - X.min(axis=0)))
    Z = X * 2.0 ** -1000  # exact rescaling
    assert_array_equal(emst(X), emst(Z))
    check_tree(Z, emst(X))
    E = emst(X)
    length = M._lengths(X, E[:, 0], E[:, 1])  # single edges stay finite
    assert np.all(np.isfinite(length))
    assert_allclose(length, M._lengths(Z, E[:, 0], E[:, 1]) * 2.0 ** 1000, rtol=1e-15)


@pytest.mark.parametrize("bad", [
    [[0.0, np.nan], [1.0, 1.0]],
    [[0.0, np.inf], [1.0, 1.0]],
    [[0.0, 1.0], [0.0, 1.0], [2.0, 3.0]],
    [[0.0, 1.0]],
    [0.0, 1.0, 2.0],
    np.zeros((3, 0)),
    [["a", "b"], ["c", "d"]],
])
def test_invalid_points(bad):
    with pytest.raises(ValueError):
        emst(bad)
    with pytest.raises(ValueError):
        mst_length(bad)


def test_unknown_method():
    with pytest.raises(ValueError, match="method"):
        emst([[0.0], [1.0]], method="delaunay")
    with pytest.raises(ValueError, match="method"):
        mst_length([[0.0], [1.0]], method="fast")


def test_mlpack_missing_gives_clear_import_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "mlpack", None)  # makes "import mlpack" fail
    with pytest.raises(ImportError, match="mwst\\[fast\\]"):
        emst([[0.0, 0.0], [1.0, 1.0]], method="mlpack")
    # the default path never needs it
    assert_array_equal(emst([[0.0, 0.0], [1.0, 1.0]]), [[0, 1]])
    assert_array_equal(emst([[0.0, 0.0], [1.0, 1.0]], method="numpy"), [[0, 1]])


@pytest.mark.skipif(not HAVE_MLPACK, reason="mlpack not installed")
@pytest.mark.parametrize("d", [1, 2, 3, 5, 8])
def test_mlpack_path_is_exact(d):
    rng = np.random.default_rng(d)
    for X in (rng.random((300, d)),
              rng.random((5, d))[rng.integers(0, 5, 300)] + 1e-3 * rng.random((300, d))):
        assert_exact(X, method="mlpack")
        assert_allclose(mst_length(X, method="mlpack"), mst_length(X, method="numpy"), rtol=1e-12)
    Z = rng.random((50, d))
    assert_allclose(mst_length(Z * 1e200, method="mlpack"), mst_length(Z) * 1e200, rtol=1e-12)


# ---------------------------------------------------------------------------
# property test

if given is not None:
    coords = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False,
                       width=32)

    @st.composite
    def point_sets(draw):
        d = draw(st.integers(1, 8))
        n = draw(st.integers(2, 40))
        if draw(st.booleans()):  # coarse lattice values: many ties
            X = draw(hnp.arrays(np.float64, (n, d), elements=st.integers(-3, 3).map(float)))
        else:
            X = draw(hnp.arrays(np.float64, (n, d), elements=coords))
        X = np.unique(X, axis=0)
        if len(X) < 2:
            X = np.vstack([X, X[:1] + 1.0]) if len(X) else np.eye(2, d)
        return X

    @settings(max_examples=50, deadline=None, derandomize=bool(os.environ.get("CI")),
              suppress_health_check=[HealthCheck.too_slow])
    @given(point_sets(), st.integers(1, 10))
    def test_property_matches_brute_force(X, k):
        assert_exact(X)
        check_internal(X, k)
