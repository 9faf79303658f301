"""Tiles for empty squares (Section 3.2, Fig. 6): the table, indexed by corner configuration.

Why corners, not sides.  In a triangulation with every angle in [36, 80] a
square corner (90 degrees) is split into exactly two angles (three would need
108), so it has exactly one interior edge, to a vertex A, and A is the apex of
both triangles standing on the two boundary segments at that corner.  If those
segments have lengths ``l1`` and ``l2``, the law of sines in the two triangles
gives ``|cA| / l = sin(beta) / sin(alpha + beta)`` with the corner angle alpha in
[36, 54] and the far base angle beta in [36, 80], a ratio that stays within
[0.73, 1.37]; so ``l1 / l2`` must lie within a factor 1.88.  Hence

* a square with only its four corners cannot be tiled at all (the four side
  triangles would share one apex, with four right angles), and
* the rule of Bern, Eppstein and Gilbert -- a side carries its midpoint only when
  the neighbour across it is smaller -- leaves corners with segments of lengths
  1/2 and 1 next to each other, ratio 2.

So every side of every leaf carries its midpoint, and a quarter point next to
each *fine* corner (a corner touched by a smaller leaf): both segments at a
corner then have length 1/4 (fine) or 1/2 (coarse).  A shared segment between
two leaves is subdivided by a rule that depends only on its end points (each end
point is fine or coarse, a property of the vertex), so neighbours agree; where a
leaf borders two smaller ones its side gets 1/4, 1/2, 3/4 -- the same points the
rule gives for a side with two fine corners.  The tile of a leaf therefore
depends only on its four corner bits: 16 configurations, 6 up to the symmetries
of the square.

The interior vertices of the six canonical tiles were found offline by a
numerical search -- random starts (apexes of equilateral triangles on the
boundary segments, merged), a stochastic local search, then SLSQP on the
max-min problem ``maximise t subject to t <= angle - 36, t <= 80 - angle`` for
the Delaunay triangulation of boundary and interior points, with basin hopping
-- and are stored below (margins 3.4 to 8 degrees, see :func:`tile_margins`);
every triangle of every tile is acute, so the Delaunay triangulation of a tile's
points is unique and is recomputed here at import.  The all-fine tile is four
half-size all-coarse tiles.  :func:`tile_margins` reports each tile's angle range
(tests assert them).
"""
from __future__ import annotations

import numpy as np

from ..result import triangle_angles

__all__ = ["Tile", "TILES", "tile_boundary", "tile_angles", "tile_margins", "counter_clockwise", "CANONICAL"]

#: Corner order: c0 = (0, 0), c1 = (1, 0), c2 = (1, 1), c3 = (0, 1); config = sum(bit_k << k).
CORNERS = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.int64)

# Interior vertices of the canonical tiles, unit square, keyed by corner bits (c0, c1, c2, c3).
CANONICAL = {
    (0, 0, 0, 0): [[0.377381, 0.377381], [0.668770, 0.331230], [0.622619, 0.622619],
                   [0.331230, 0.668770]],
    (1, 0, 0, 0): [[0.157680, 0.157680], [0.360427, 0.178645], [0.430640, 0.429361],
                   [0.621051, 0.620117], [0.302604, 0.647590], [0.189001, 0.361217],
                   [0.647590, 0.302604]],
    (1, 1, 0, 0): [[0.171892, 0.160146], [0.499107, 0.425921], [0.589556, 0.186695],
                   [0.828108, 0.160146], [0.793568, 0.344289], [0.676665, 0.664555],
                   [0.323335, 0.664555], [0.206432, 0.344289], [0.400731, 0.185614]],
    (1, 0, 1, 0): [[0.163518, 0.159238], [0.500000, 0.500000], [0.795390, 0.635894],
                   [0.684924, 0.315076], [0.837210, 0.843719], [0.635894, 0.795390],
                   [0.315076, 0.684924], [0.204610, 0.364106], [0.364106, 0.204610]],
    (1, 1, 1, 0): [[0.172386, 0.159131], [0.401116, 0.181663], [0.514103, 0.485897],
                   [0.834688, 0.168953], [0.640417, 0.200264], [0.840869, 0.827614],
                   [0.670653, 0.794267], [0.331637, 0.668363], [0.205733, 0.329347],
                   [0.818337, 0.598884], [0.809390, 0.358822]],
}


class Tile:
    """One tile (see the module docstring).

    >>> t = TILES[0]                      # all corners coarse: corners and midpoints
    >>> len(t.grid), len(t.interior), len(t.tris)
    (8, 4, 14)
    >>> lo, hi = tile_margins()[0]
    >>> bool(36 <= lo and hi <= 80)
    True

    ``grid (kg, 2) int``: vertices on the cell's quarter grid (0..4), shared with
    neighbours by exact keys; ``interior (ki, 2) float``: vertices of this cell
    only; ``tris (t, 3)``: counter-clockwise, indices below ``kg`` are grid
    vertices, the rest interior.  ``boundary_q`` is an alias of ``grid``.
    """

    def __init__(self, grid, interior, tris):
        self.grid = np.asarray(grid, dtype=np.int64).reshape(-1, 2)
        self.interior = np.asarray(interior, dtype=np.float64).reshape(-1, 2)
        self.tris = np.asarray(tris, dtype=np.int64).reshape(-1, 3)

    @property
    def boundary_q(self):
        return self.grid

    def points(self):
        return np.concatenate([self.grid / 4.0, self.interior])


def tile_boundary(bits):
    """Quarter-grid boundary points of a tile, counter-clockwise from c0.

    Every side carries its midpoint, and a quarter point next to each fine
    corner, so that neighbouring tiles agree on their shared segments (module
    docstring).

    Parameters
    ----------
    bits : sequence of 4 bool or int
        The corner bits (c0, c1, c2, c3): true where the corner touches a smaller
        leaf (:func:`planar.angle_bounded.mesh.corner_bits`).

    Returns
    -------
    (8 + 2 sum(bits), 2) int64
        The points on the unit square's quarter grid (coordinates 0..4): per side
        from corner c_k, its corner, the quarter point if c_k is fine, the
        midpoint, the three-quarter point if c_{k+1} is fine.

    References
    ----------
    Section 3.2 and Fig. 6 (the tiles for empty squares).

    Examples
    --------
    >>> tile_boundary([0, 0, 0, 0]).tolist()
    [[0, 0], [2, 0], [4, 0], [4, 2], [4, 4], [2, 4], [0, 4], [0, 2]]
    """
    pts = []
    for k in range(4):
        a, b = CORNERS[k] * 4, CORNERS[(k + 1) % 4] * 4
        ts = [0] + ([1] if bits[k] else []) + [2] + ([3] if bits[(k + 1) % 4] else [])
        for t in ts:
            pts.append(a + (b - a) * t // 4)
    return np.array(pts, dtype=np.int64)


def counter_clockwise(P, T):
    """The triangles ``T`` with every clockwise one reversed.

    Parameters
    ----------
    P : (n, 2) ndarray
        Vertex coordinates.
    T : (t, 3) int ndarray
        Triangles, indices into ``P``; none degenerate.

    Returns
    -------
    (t, 3) int ndarray
        A copy of ``T`` whose rows are counter-clockwise (the ndtree convention
        for ``simplices``): a row with a negative cross product of its edge
        vectors has its last two vertices swapped.
    """
    V = P[T]
    cr = (V[:, 1, 0] - V[:, 0, 0]) * (V[:, 2, 1] - V[:, 0, 1]) - (V[:, 1, 1] - V[:, 0, 1]) * (V[:, 2, 0] - V[:, 0, 0])
    T = T.copy()
    T[cr < 0] = T[cr < 0][:, [0, 2, 1]]
    return T


def _delaunay_tile(grid, interior):
    from scipy.spatial import Delaunay
    P = np.concatenate([grid / 4.0, interior])
    T = Delaunay(P).simplices.astype(np.int64)
    return Tile(grid, interior, counter_clockwise(P, T))


def _sym(k):
    """The k-th symmetry of the unit square (k < 4: rotations by k * 90 degrees
    counter-clockwise; k >= 4: those after the reflection x <-> y)."""
    def f(P):
        P = np.asarray(P, dtype=np.float64)
        x, y = P[..., 0], P[..., 1]
        if k >= 4:
            x, y = y, x
        for _ in range(k % 4):
            x, y = 1.0 - y, x
        return np.stack([x, y], axis=-1)
    return f


def _corner_perm(k):
    """New corner index of each old corner under symmetry k."""
    f = _sym(k)
    img = f(CORNERS.astype(float))
    return [int(np.flatnonzero(np.all(CORNERS == np.rint(p), axis=1))[0]) for p in img]


def _all_fine_tile():
    """Four half-size all-coarse tiles (the fine corners make every segment 1/4)."""
    base = CANONICAL[(0, 0, 0, 0)]
    grid, inner = [], []
    for ox in (0, 2):
        for oy in (0, 2):
            b = tile_boundary((0, 0, 0, 0))        # quarter units of a unit tile: 0, 2, 4
            grid.append(b // 2 + np.array([ox, oy]))
            inner.append(np.asarray(base) / 2 + np.array([ox, oy]) / 4)
    g = np.concatenate(grid)
    _, first = np.unique(g, axis=0, return_index=True)
    return g[np.sort(first)], np.concatenate(inner)


def _fan_tile(bits):
    """Boundary points coned from the centre: the fallback for a configuration
    without a searched design (right angles at the corners' neighbours)."""
    grid = tile_boundary(bits)
    k = len(grid)
    tris = np.stack([np.arange(k), (np.arange(k) + 1) % k, np.full(k, k)], axis=1)
    return Tile(grid, [[0.5, 0.5]], tris)


def _build():
    canon = {k: (tile_boundary(k), np.asarray(v, dtype=np.float64)) for k, v in CANONICAL.items()}
    canon[(1, 1, 1, 1)] = _all_fine_tile()
    tiles = [None] * 16
    for bits, (grid, inner) in canon.items():
        for k in range(8):
            perm = _corner_perm(k)
            nb = [0, 0, 0, 0]
            for old, new in enumerate(perm):
                nb[new] = bits[old]
            cfg = sum(b << i for i, b in enumerate(nb))
            if tiles[cfg] is not None:
                continue
            f = _sym(k)
            g2 = np.rint(f(grid / 4.0) * 4).astype(np.int64)
            tiles[cfg] = _delaunay_tile(g2, f(inner))
    for cfg in range(16):
        if tiles[cfg] is None:
            tiles[cfg] = _fan_tile([(cfg >> i) & 1 for i in range(4)])
    return tiles


TILES = _build()


def tile_angles(tile: Tile) -> np.ndarray:
    """The angles of a tile's triangles.

    Parameters
    ----------
    tile : Tile
        One entry of :data:`TILES`.

    Returns
    -------
    (t, 3) ndarray
        Degrees, per triangle and corner (:func:`planar.result.triangle_angles`
        of the tile on the unit square).
    """
    return triangle_angles(tile.points(), tile.tris)


def tile_margins():
    """The smallest and largest angle of each of the 16 tiles, in degrees.

    The tests assert these ranges against the bounds the tiles were searched for
    (every angle in [36, 80], module docstring).

    Returns
    -------
    dict of int to (float, float) or None
        ``{config: (min angle, max angle)}`` keyed by corner configuration
        ``sum(bit_k << k)``; None for a configuration without a tile.

    References
    ----------
    Section 3.2 and Fig. 6 (the tiles for empty squares).
    """
    out = {}
    for cfg, t in enumerate(TILES):
        if t is None:
            out[cfg] = None
            continue
        a = tile_angles(t)
        out[cfg] = (float(a.min()), float(a.max()))
    return out
