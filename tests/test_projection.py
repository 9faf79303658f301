"""planar.projection: best-fit planes and 2-D coordinates of planar 3-D point sets."""
import re

import numpy as np
import pytest

from planar.projection import PLANARITY_RTOL, PlaneFit, fit_plane, lift, to_plane


def _plane_points(n, normal, origin, rng, spread=1.0):
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    helper = np.eye(3)[np.argmin(np.abs(normal))]
    e0 = np.cross(normal, helper)
    e0 /= np.linalg.norm(e0)
    e1 = np.cross(normal, e0)
    uv = spread * (rng.random((n, 2)) - 0.5)
    return np.asarray(origin, float) + uv[:, :1] * e0 + uv[:, 1:] * e1, normal


def _assert_frame(fit):
    B = fit.basis
    np.testing.assert_allclose(B @ B.T, np.eye(2), rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.cross(B[0], B[1]), fit.normal, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(fit.normal), 1.0, rtol=0, atol=1e-15)
    assert fit.normal[np.argmax(np.abs(fit.normal))] > 0
    # the origin is the foot of the perpendicular from 0: parallel to the normal
    np.testing.assert_allclose(np.cross(fit.origin, fit.normal), 0.0,
                               atol=1e-15 * max(1.0, np.linalg.norm(fit.origin)))


@pytest.mark.parametrize("normal", [[1, 2, 3], [-1, 0.5, 0.1], [0, -1, 1], [1e-3, 1e-3, -1]])
@pytest.mark.parametrize("offset", [[0, 0, 0], [5, -2, 7], [1e6, 2e6, -1e6]])
def test_fit_plane_recovers_the_plane(normal, offset):
    rng = np.random.default_rng(0)
    P, n = _plane_points(200, normal, offset, rng)
    fit = fit_plane(P)
    assert isinstance(fit, PlaneFit)
    _assert_frame(fit)
    np.testing.assert_allclose(abs(fit.normal @ n), 1.0, rtol=0, atol=1e-12)
    scale = np.abs(P).max()
    assert fit.max_residual <= 1e-14 * scale
    np.testing.assert_allclose(fit.max_residual, np.abs((P - fit.origin) @ fit.normal).max())


def test_fit_plane_least_squares_on_noisy_points():
    rng = np.random.default_rng(1)
    P, n = _plane_points(500, [0.3, -0.4, 0.5], [1, 1, 1], rng, spread=10.0)
    noise = 1e-3 * rng.standard_normal(len(P))
    fit = fit_plane(P + noise[:, None] * n)
    assert abs(fit.normal @ n) > 1 - 1e-8
    dist = np.abs((P + noise[:, None] * n - fit.origin) @ fit.normal)
    np.testing.assert_allclose(fit.max_residual, dist.max())
    assert 2e-3 < fit.max_residual < 6e-3


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_axis_aligned_planes_are_exact(axis):
    rng = np.random.default_rng(axis)
    P = rng.random((40, 3)) * 100 - 30
    P[:, axis] = 2.5
    fit = fit_plane(P)
    e = np.eye(3)
    assert fit.normal.tolist() == e[axis].tolist() and fit.max_residual == 0.0
    others = [(axis + 1) % 3, (axis + 2) % 3]                   # the cyclic, right-handed pair
    assert fit.basis.tolist() == [e[others[0]].tolist(), e[others[1]].tolist()]
    assert fit.origin.tolist() == (2.5 * e[axis]).tolist()
    p2, plane = to_plane(P)
    assert np.array_equal(p2, P[:, others])                    # bitwise the other coordinates
    assert np.array_equal(lift(p2, plane), P)


def test_to_plane_2d_passes_through():
    P = np.random.default_rng(2).random((10, 2))
    p2, plane = to_plane(P)
    assert plane is None and np.array_equal(p2, P) and p2 is not P
    p2, plane = to_plane(P.tolist())
    assert plane is None and p2.dtype == np.float64


def test_to_plane_round_trip_and_coordinates_are_isometric():
    rng = np.random.default_rng(3)
    P, n = _plane_points(100, [2, -1, 0.5], [3, 4, -5], rng, spread=4.0)
    p2, (origin, basis) = to_plane(P)
    assert p2.shape == (100, 2) and p2.flags.c_contiguous
    np.testing.assert_allclose(lift(p2, (origin, basis)), P, rtol=0, atol=1e-13)
    i, j = np.triu_indices(100, 1)
    np.testing.assert_allclose(np.linalg.norm(p2[i] - p2[j], axis=1),
                               np.linalg.norm(P[i] - P[j], axis=1), rtol=1e-12)


def test_non_planar_input_names_the_worst_rows_and_distances():
    rng = np.random.default_rng(4)
    P, n = _plane_points(30, [1, 1, 0.2], [0, 0, 0], rng)
    P[17] += 0.02 * n
    P[3] -= 0.01 * n
    with pytest.raises(ValueError) as err:
        to_plane(P)
    msg = str(err.value)
    assert "not coplanar" in msg and "project=True" in msg
    m = re.search(r"worst rows ([\d, .]+) at distances ([\d.e+-]+), ([\d.e+-]+)", msg)
    assert m, msg
    assert m.group(1).split(", ")[:2] == ["17", "3"]
    dist = np.abs((P - fit_plane(P).origin) @ fit_plane(P).normal)
    assert float(m.group(2)) == pytest.approx(dist[17], rel=1e-2)
    assert float(m.group(3)) == pytest.approx(dist[3], rel=1e-2)
    assert float(m.group(2)) > 0.01


def test_tolerance_tol_and_project():
    rng = np.random.default_rng(5)
    P, n = _plane_points(50, [0, 1, 1], [1, 2, 3], rng)
    extent = np.ptp(P, axis=0).max()
    # well inside the default relative tolerance: accepted
    Q = P + (0.1 * PLANARITY_RTOL * extent) * np.sin(np.arange(50))[:, None] * n
    to_plane(Q)
    # outside it: rejected by default, accepted with a larger tol or projected
    R = P + (10 * PLANARITY_RTOL * extent) * np.sin(np.arange(50))[:, None] * n
    with pytest.raises(ValueError, match="not coplanar"):
        to_plane(R)
    with pytest.raises(ValueError, match=r"lie farther than 1e-12 \(tol\)"):
        to_plane(R, tol=1e-12)
    to_plane(R, tol=1e-6)
    p2, plane = to_plane(R, project=True)
    lifted = lift(p2, plane)
    fit = fit_plane(R)
    np.testing.assert_allclose((lifted - fit.origin) @ fit.normal, 0.0, atol=1e-15)
    np.testing.assert_allclose(lifted, R, atol=20 * PLANARITY_RTOL * extent)
    # a cube corner set is far from planar; project=True still works
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    with pytest.raises(ValueError, match="8 of 8"):
        to_plane(cube)
    assert to_plane(cube, project=True)[0].shape == (8, 2)
    with pytest.raises(ValueError, match="tol must be"):
        to_plane(R, tol=-1.0)


@pytest.mark.parametrize("shape", [(5, 1), (5, 4)])
def test_other_dimensions_raise(shape):
    with pytest.raises(ValueError, match="2-D or 3-D"):
        to_plane(np.random.default_rng(0).random(shape))
    with pytest.raises(ValueError, match="3-dimensional"):
        fit_plane(np.random.default_rng(0).random(shape))


def test_bad_input_is_rejected_at_the_boundary():
    with pytest.raises(ValueError, match=r"non-finite .* rows 1"):
        to_plane([[0.0, 0, 0], [np.inf, 0, 0], [0, 1.0, 0]])
    with pytest.raises(ValueError, match="shape"):
        to_plane(np.zeros(6))


def test_huge_and_tiny_coordinates():
    rng = np.random.default_rng(6)
    P, n = _plane_points(40, [1, 2, 2], [0, 0, 0], rng)
    for s in (1e-150, 1e150):
        fit = fit_plane(P * s)
        assert abs(fit.normal @ n) > 1 - 1e-12
        p2, plane = to_plane(P * s)
        np.testing.assert_allclose(lift(p2, plane), P * s, rtol=0, atol=1e-14 * s)


def test_trimesh_flat_mesh_then_triangulate_and_lift_back():
    trimesh = pytest.importorskip("trimesh")
    import ndtree
    flat = trimesh.creation.annulus(r_min=0.5, r_max=1.0, height=1e-3)  # a thin 3-D solid
    with pytest.raises(ValueError, match="not coplanar"):
        to_plane(flat)
    rot = trimesh.transformations.rotation_matrix(0.7, [1, 2, 3])
    t = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    P = trimesh.transform_points(np.column_stack([np.cos(t), np.sin(t), np.zeros(24)]), rot)
    p2, plane = to_plane(trimesh.PointCloud(P))
    tri = ndtree.triangulate(p2)
    tri.plane = plane
    m = tri.to_trimesh()
    np.testing.assert_allclose(m.vertices[: len(P)], P, rtol=0, atol=1e-14)
    np.testing.assert_allclose(abs(np.cross(*plane[1]) @ rot[:3, 2]), 1.0, rtol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_few_or_collinear_points_still_give_a_frame(n):
    P = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [2.0, 4.0, 6.0]])[:n] + [0.5, -1.0, 2.0]
    fit = fit_plane(P)
    _assert_frame(fit)
    assert fit.max_residual <= 1e-15 * 8
    p2, plane = to_plane(P)
    np.testing.assert_allclose(lift(p2, plane), P, rtol=0, atol=1e-14)
