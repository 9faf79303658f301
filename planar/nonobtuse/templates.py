"""The fixed pieces of the cluster shortcut's bridges (Section 3.3, Figs. 7 and
8(a); our construction, described in :mod:`planar.nonobtuse.bridge`): the regular
octagon facing the eight rays of a corner star, the two annulus templates
between an octagon and a square, the corner star and ``k x k`` blocks of the
all-coarse tile of :mod:`planar.angle_bounded.tiles`, the triangles joining a link to an
octagon, and the float64 bound on how thin a bridge may be.
"""
from __future__ import annotations

import math

import numpy as np

from ..angle_bounded import tiles as _tiles
from ..result import triangle_angles

__all__ = ["ANNULUS_APOTHEM", "ANNULUS16_APOTHEM", "annulus", "annulus_apothem", "annulus_margins",
           "corner_star", "bridge", "max_ratio_error", "octagon", "square_boundary", "tile_block"]

#: Apothem of the annulus's octagon for the unit square ``q = [-1/2, 1/2]^2``.
ANNULUS_APOTHEM = 2.6143958

# A quarter of the annulus's Steiner points (the right-hand quarter); the others
# are these turned by 90, 180 and 270 degrees.
_QUARTER = np.array([
    [0.5954506, -0.4828232], [0.5635844, -0.3476849], [0.6442291, -0.2252379], [0.6389751, -0.0456179],
    [0.5742228, 0.0636794], [0.5734465, 0.1395638], [0.5555479, 0.2675834], [0.5985234, 0.3915389],
    [0.5363495, -0.5972232], [0.7189366, -0.4158721], [0.8338234, -0.1863726], [0.7923262, 0.1032135],
    [0.6457117, 0.2524254], [0.7344475, -0.6610576], [1.3506803, -0.0163848], [0.9676131, -0.9400106],
    [1.0860160, -0.4530396], [1.0528058, 0.4678307]])

#: Apothem of the octagon of the annulus with 16 segments a side (the square of a
#: cluster's own tree, whose ring of eighths stays unsplit).
ANNULUS16_APOTHEM = 3.0545952

# A quarter of its Steiner points (as for _QUARTER).
_QUARTER16 = np.array([
    [0.5457977, -0.4686240], [0.5669543, -0.4166028], [0.5375648, -0.3494751], [0.5444035, -0.2989431],
    [0.5997418, -0.2174354], [0.5616809, -0.1418744], [0.5538941, -0.0834865], [0.5678133, -0.0152615],
    [0.5395201, 0.0472891], [0.5371493, 0.0999198], [0.5632639, 0.1661298], [0.5721186, 0.2348627],
    [0.5389399, 0.2884570], [0.5494891, 0.3659122], [0.5362385, 0.4172795], [0.5605575, 0.4893443],
    [0.5434199, -0.5243775], [0.7057708, -0.5033648], [0.6764023, -0.3424007], [0.7555446, -0.2353788],
    [0.7347247, -0.0891429], [0.6621591, 0.0763659], [0.6780063, 0.1982540], [0.6044199, 0.2917852],
    [0.6734634, 0.4274979], [0.6103655, -0.6762884], [0.8746052, -0.4400930], [1.1156168, -0.1010301],
    [0.8327012, 0.1057213], [0.7272545, 0.2543000], [0.8561846, -0.7629104], [1.5750275, -0.0212974],
    [1.1288384, -1.0995995], [1.2674576, -0.5289762], [1.2446709, 0.5099826],
])

_T225 = math.tan(math.pi / 8)

_TEMPLATES = {8: (ANNULUS_APOTHEM, _QUARTER), 16: (ANNULUS16_APOTHEM, _QUARTER16)}


def _turns(P):
    """``P`` and its images under the rotations by 90, 180 and 270 degrees (exact)."""
    x, y = P[:, 0], P[:, 1]
    return np.concatenate([P, np.stack([-y, x], 1), np.stack([-x, -y], 1), np.stack([y, -x], 1)])


def octagon(apothem):
    """The regular octagon whose edges are perpendicular to the rays at multiples
    of 45 degrees (edge ``k`` faces the ray at ``45 k`` degrees, the link vertex
    of a corner star on it).

    Parameters
    ----------
    apothem : float
        Distance from the centre (the origin) to each edge.

    Returns
    -------
    (8, 2) ndarray
        The vertices, counter-clockwise from the one at 22.5 degrees.
    """
    a = math.pi / 8 + np.arange(8) * math.pi / 4
    r = apothem / math.cos(math.pi / 8)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def square_boundary(k=8):
    """The boundary points of the square ``[-1/2, 1/2]^2`` with ``k`` equal
    segments a side.

    Parameters
    ----------
    k : int
        Segments per side (8: a 4 x 4 block of tiles; 16: a cluster's square
        whose ring of eighths is unsplit, each side with its midpoint).

    Returns
    -------
    (4 k, 2) ndarray
        Counter-clockwise from ``(-1/2, -1/2)``.
    """
    t = np.arange(k) / k - 0.5
    o = np.full(k, -0.5)
    return np.concatenate([np.stack([t, o], 1), np.stack([-o, t], 1), np.stack([-t, -o], 1), np.stack([o, -t], 1)])


def _build_annulus(segments):
    from scipy.spatial import Delaunay
    apothem, quarter = _TEMPLATES[segments]
    P = np.concatenate([square_boundary(segments), octagon(apothem), _turns(quarter)])
    T = Delaunay(P).simplices.astype(np.int64)
    c = P[T].mean(axis=1)
    normals = np.stack([np.cos(np.arange(8) * math.pi / 4), np.sin(np.arange(8) * math.pi / 4)], 1)
    keep = (np.abs(c).max(axis=1) > 0.5) & np.all(c @ normals.T < apothem, axis=1)
    T = _tiles.counter_clockwise(P, T[keep])
    V = P[T]
    area = 0.5 * ((V[:, 1, 0] - V[:, 0, 0]) * (V[:, 2, 1] - V[:, 0, 1])
                  - (V[:, 1, 1] - V[:, 0, 1]) * (V[:, 2, 0] - V[:, 0, 0])).sum()
    want = 8 * apothem ** 2 * _T225 - 1.0
    if abs(area - want) > 1e-9 * want:  # pragma: no cover - checked at import
        raise RuntimeError("internal error: the annulus template does not tile its region")
    return P, T


_ANNULI = {k: _build_annulus(k) for k in _TEMPLATES}


def annulus_apothem(segments=8):
    """The octagon's apothem of an annulus template, for the unit square.

    Parameters
    ----------
    segments : {8, 16}
        Segments per side of the square.

    Returns
    -------
    float
        :data:`ANNULUS_APOTHEM` or :data:`ANNULUS16_APOTHEM`.
    """
    return _TEMPLATES[segments][0]


def annulus(segments=8):
    """The annulus template: an acute triangulation between the unit square
    ``[-1/2, 1/2]^2`` and the octagon of apothem :func:`annulus_apothem` around it.

    The Steiner points have four-fold rotational symmetry (a stored quarter,
    turned); the triangles are the Delaunay triangulation of all the points,
    restricted to the region between square and octagon (checked by area at
    import).

    Parameters
    ----------
    segments : {8, 16}
        Equal segments per side of the square.

    Returns
    -------
    points : ndarray
        ``points[:4 segments]`` the square's boundary (:func:`square_boundary`),
        the next 8 the octagon's vertices (:func:`octagon`), the rest the Steiner
        points.
    tris : (t, 3) int ndarray
        Counter-clockwise.

    Examples
    --------
    >>> P, T = annulus()
    >>> P.shape, T.shape
    ((112, 2), (184, 3))
    """
    P, T = _ANNULI[segments]
    return P.copy(), T.copy()


def annulus_margins(segments=8):
    """The angle range of an annulus template.

    Parameters
    ----------
    segments : {8, 16}
        Segments per side of the square.

    Returns
    -------
    (float, float)
        Smallest and largest angle, degrees.

    Examples
    --------
    >>> lo, hi = annulus_margins()
    >>> bool(hi < 82.0)
    True
    """
    A = triangle_angles(*_ANNULI[segments])
    return float(A.min()), float(A.max())


def corner_star():
    """The corner star of four all-coarse tiles of side 1 around the origin.

    Returns
    -------
    points : (V, 2) ndarray
        ``points[0]`` the centre, then the four tiles' other points.
    tris : (T, 3) int ndarray
        The tiles' triangles, counter-clockwise.
    link : (8,) int ndarray
        The centre's link vertices, counter-clockwise from the ray at 0 degrees;
        they lie on the rays at 0, 45, ..., 315 degrees exactly (an internal
        check), which is what lets :func:`octagon` face them.
    """
    P, T = tile_block(2)
    P = P - 1.0
    c = int(np.flatnonzero(np.all(P == 0.0, axis=1))[0])
    star = np.flatnonzero(np.any(T == c, axis=1))
    link = np.unique(T[star][T[star] != c])
    ang = np.degrees(np.arctan2(P[link, 1], P[link, 0])) % 360
    link = link[np.argsort(ang)]
    if len(star) != 8 or not np.allclose(np.sort(ang), np.arange(8) * 45.0, atol=1e-12):  # pragma: no cover
        raise RuntimeError("internal error: the all-coarse tiles' corner star is not the canonical one")
    order = np.concatenate([[c], np.setdiff1d(np.arange(len(P)), [c])])
    inv = np.empty(len(P), dtype=np.int64)
    inv[order] = np.arange(len(P))
    return P[order], inv[T], inv[link]


def tile_block(k):
    """A ``k x k`` block of all-coarse tiles (:data:`planar.angle_bounded.tiles.TILES` ``[0]``).

    Parameters
    ----------
    k : int
        Tiles per side.

    Returns
    -------
    points : (V, 2) ndarray
        On ``[0, k]^2`` (tiles of side 1): first the grid vertices, shared
        between neighbouring tiles (merged by their exact quarter-grid keys),
        then each tile's interior vertices.
    tris : (T, 3) int ndarray
        Counter-clockwise.
    """
    t = _tiles.TILES[0]
    ij = np.stack(np.meshgrid(np.arange(k), np.arange(k), indexing="xy"), -1).reshape(-1, 2)
    g = (4 * ij[:, None, :] + t.grid[None]).reshape(-1, 2)                 # quarter units
    keys, ginv = np.unique(g, axis=0, return_inverse=True)
    ginv = ginv.reshape(len(ij), -1)
    inner = (ij[:, None, :] + t.interior[None]).reshape(-1, 2)
    ni = len(t.interior)
    iid = len(keys) + np.arange(len(ij) * ni).reshape(len(ij), ni)
    local = np.concatenate([ginv, iid], axis=1)                            # (tiles, grid + interior)
    T = np.take_along_axis(local[:, None, :], t.tris[None], axis=2).reshape(-1, 3)
    return np.concatenate([keys / 4.0, inner]), T


def bridge(link, octagon_ids):
    """Triangles that join a corner star's link to the octagon replacing its centre.

    Parameters
    ----------
    link : (8,) array_like of int
        The link vertices, counter-clockwise from the ray at 0 degrees
        (:func:`corner_star`).
    octagon_ids : (8,) array_like of int
        The octagon's vertices in :func:`octagon`'s order (vertex ``k`` at
        ``22.5 + 45 k`` degrees).

    Returns
    -------
    (16, 3) int ndarray
        Counter-clockwise: first the thin triangle on octagon edge ``k``
        (facing link vertex ``k``; isosceles, base angles ``90 - O(apothem /
        h)`` degrees for tiles of side ``h``), then the one at octagon vertex
        ``k`` with link vertices ``k`` and ``k + 1``.

    References
    ----------
    Section 3.3, Figs. 7 and 8(a) (the paper's connection to clusters; this one
    is ours, :mod:`planar.nonobtuse.bridge`).
    """
    link = np.asarray(link)
    o = np.asarray(octagon_ids)
    k = np.arange(8)
    thin = np.stack([o[k], o[(k - 1) % 8], link[k]], axis=1)
    fat = np.stack([o[k], link[k], link[(k + 1) % 8]], axis=1)
    return np.concatenate([thin, fat])


def max_ratio_error(ratio, scale, magnitude):
    """How far float64 rounding may move the thin triangles' base angles,
    relative to their margin below 90 degrees.

    The margin is about ``0.83 ratio`` radians; the rounding of a vertex (half an
    ulp of ``magnitude``, twice for the three vertices involved) over the
    octagon's edge moves the angles by at most ``2 ulp / edge``.  Below 1/64
    every triangle stays acute with room to spare.

    Parameters
    ----------
    ratio : float or ndarray
        Octagon apothem over the side of the tiles around it.
    scale : float or ndarray
        Side of those tiles.
    magnitude : float
        Size of the coordinates (their largest absolute value).

    Returns
    -------
    float or ndarray
        The rounding over the margin.
    """
    edge = 2 * _T225 * ratio * scale
    err = 2.0 * np.spacing(float(magnitude)) / edge
    return err / (0.83 * ratio)

