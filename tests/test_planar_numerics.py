"""planar at the edges of float64: points a few ulps apart, subnormal and near-overflow
coordinates, large offsets; and the messages and options of the entry point.

Every result is judged by the validator (``planar.check(tri, pts) == []``) with the
input rows bitwise unchanged, or must be a ``ValueError`` whose message is true.
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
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
