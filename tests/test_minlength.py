"""Per-square minimum-length triangulations (Section 2.1) against exhaustive search."""
import numpy as np
import pytest

from planar.minlength import (empty_square_table, exhaustive_min_length, min_length_triangulations,
                              square_cycle)
from planar.quadtree import SLOT_SIDES


def _area(Q, T):
    a, b, c = Q[T[:, 0]], Q[T[:, 1]], Q[T[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def _labels(config):
    cyc = np.array(square_cycle(config))
    return ((cyc[:, 1] == 0) * 1 | (cyc[:, 0] == 2) * 2 | (cyc[:, 1] == 2) * 4 | (cyc[:, 0] == 0) * 8)


@pytest.mark.parametrize("config", range(16))
def test_empty_square_table_is_minimal_and_valid(config):
    cyc, tris = empty_square_table(config)
    P = np.array(cyc, dtype=float) / 2
    A = _area(P, tris)
    assert np.all(A > 0)
    assert np.isclose(A.sum(), 1.0)
    assert len(tris) == len(cyc) - 2
    edges = {tuple(sorted((int(t[i]), int(t[(i + 1) % 3])))) for t in tris for i in range(3)}
    m = len(cyc)
    boundary = {tuple(sorted((i, (i + 1) % m))) for i in range(m)}
    diag = sum(np.hypot(*(P[a] - P[b])) for a, b in edges - boundary)
    assert boundary <= edges
    assert np.isclose(diag, exhaustive_min_length(P))


@pytest.mark.parametrize("seed", range(12))
def test_dp_with_interior_point_matches_exhaustive(seed):
    rng = np.random.default_rng(seed)
    config = int(rng.integers(16))
    P = np.array(square_cycle(config), dtype=float) / 2
    # random points, and points collinear with grid vertices (centre, quarter lines, diagonals)
    special = [np.array([0.5, 0.5]), np.array([0.25, 0.5]), np.array([0.3, 0.3]), np.array([0.5, 0.25])]
    ip = special[seed % 4] if seed < 4 else rng.random(2) * 0.98 + 0.01
    tris, cost = min_length_triangulations(P[None], ip[None], labels=_labels(config))
    assert np.isclose(cost[0], exhaustive_min_length(P, ip))
    Q = np.vstack([P, ip])
    T = tris[0]
    assert np.all(T >= 0) and len(T) == len(P)
    A = _area(Q, T)
    assert np.all(A > 0) and np.isclose(A.sum(), 1.0)


@pytest.mark.parametrize("seed", range(6))
def test_dp_boundary_point_and_batches(seed):
    """A batch mixing squares with a point on a side: each row equals its exhaustive optimum."""
    rng = np.random.default_rng(100 + seed)
    rows = []
    for _ in range(5):
        cyc = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.5, 1.0), (0.0, 1.0)]
        x = float(rng.random() * 0.9 + 0.05)
        rows.append([cyc[0], (x, 0.0)] + cyc[1:])
    P = np.array(rows)
    slots = np.array([0, 1, 4, 8, 10, 12])             # corner, side point, corner, corner, mid, corner
    tris, cost = min_length_triangulations(P, labels=SLOT_SIDES[slots])
    for g in range(len(P)):
        assert np.isclose(cost[g], exhaustive_min_length(P[g]))
        assert np.all(_area(P[g], tris[g]) > 0)


def test_no_triangulation_when_interior_point_is_outside():
    sq = np.array([[[0., 0.], [1., 0.], [1., 1.], [0., 1.]]])
    _, cost = min_length_triangulations(sq, np.array([[2.0, 2.0]]))
    assert not np.isfinite(cost[0])


def test_lemma1_assumption_centre_point_ratio():
    """Lemma 1 neglects the squares holding input points: with a point at the centre of a
    plain square the ratio is (2 + 2 sqrt 2) / 2 ~ 2.41 per unit, above 2.39 and no
    contradiction (docs/construction.md, Lemma 1)."""
    sq = np.array([[[0., 0.], [1., 0.], [1., 1.], [0., 1.]]])
    _, cost = min_length_triangulations(sq, np.array([[0.5, 0.5]]))
    assert np.isclose(cost[0], 2 * np.sqrt(2))


def test_plain_square_with_interior_point_is_the_four_fan():
    """The shortcut planar.squares takes for 4 corners + 1 interior point."""
    rng = np.random.default_rng(9)
    ip = rng.random((500, 2)) * 0.999 + 0.0005
    sq = np.array([[0., 0.], [1., 0.], [1., 1.], [0., 1.]])[None].repeat(len(ip), 0)
    _, cost = min_length_triangulations(sq, ip)
    fan = np.hypot(*(sq - ip[:, None, :]).transpose(2, 0, 1)).sum(axis=1)
    np.testing.assert_allclose(cost, fan, rtol=1e-12)


@pytest.mark.parametrize("config", range(16))
def test_closed_form_square_point_matches_exhaustive(config):
    """planar.squares picks, for a square with midpoints and one interior point, the
    cheapest valid candidate of square_point_candidates: the exhaustive optimum, and
    the dynamic program's, also for points on chords through grid vertices."""
    from planar.minlength import min_length_square_point, square_point_candidates
    rng = np.random.default_rng(config)
    P = np.array(square_cycle(config), dtype=float) / 2
    special = np.array([[0.5, 0.5], [0.25, 0.5], [0.5, 0.25], [0.25, 0.25], [0.75, 0.5], [0.25, 0.75],
                        [0.3, 0.3], [0.6, 0.8]])
    ip = np.concatenate([special, rng.random((8, 2)) * 0.98 + 0.01])
    scale = 2.0 ** rng.integers(-30, 30, len(ip))
    off = rng.random((len(ip), 2)) * 8
    Q = P[None] * scale[:, None, None] + off[:, None, :]
    q = ip * scale[:, None] + off
    tris, cost, margin = min_length_square_point(Q, q, config)
    dp_tris, dp_cost = min_length_triangulations(Q, q, labels=_labels(config), exact_boundary=False)
    np.testing.assert_allclose(cost, dp_cost, rtol=1e-12)
    assert len(square_point_candidates(config)[0]) >= 5
    for g in range(len(ip)):
        if g < 8 or g % 3 == 0:                     # the oracle is slow: a sample
            assert np.isclose(cost[g] / scale[g], exhaustive_min_length(P, ip[g]))
        W = np.vstack([Q[g], q[g]])
        A = _area(W, tris[g])
        assert np.all(A > 0) and np.isclose(A.sum(), scale[g] ** 2)
        # the margin bounds the doubled area of the triangles at the point
        at_p = np.any(tris[g] == len(P), axis=1)
        assert np.all(2 * A[at_p] >= margin[g] * (1 - 1e-12))
