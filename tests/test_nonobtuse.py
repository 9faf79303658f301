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
