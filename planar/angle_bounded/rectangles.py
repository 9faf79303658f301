"""Merged rectangles of the nonobtuse triangulation (Section 3.3, Fig. 8(b)).

When the row of root squares is much longer than the points need (thin input:
``m`` squares of side proportional to the height, ``m >> n``), Section 3.3 keeps
each square holding a point and two empty squares on either side -- the outer
one stays undivided by the balance condition -- and merges the rest into at most
``n + 1`` rectangles, each triangulated with acute triangles and O(1) Steiner
points.  So the covered area stays O(1) times the hull's (the row's height is
4/3 of the points' height) and the Steiner points O(n).

The tree is built on a *compressed* row (:class:`MergedRow`): the kept squares in
order, and one *spacer* square in place of each merged run (runs wider than
:data:`WIDTH_MAX` squares become several spacers).  Points are shifted by whole
squares (exact in float64), so the tree, the tiles, the warp and the local
optimisation see an ordinary row; each spacer is checked to be an undivided leaf
between undivided leaves, so its tile is the all-coarse one, whose side points
(corners and midpoints) are what the rectangle shares with its neighbours.  At the
end the spacer's tile is replaced by the rectangle's triangulation and every
vertex is shifted back to its real square.

The rectangle ``[0, w] x [0, 1]`` (grid units) shares ``(0, 0), (0, 1/2), (0, 1)``
and ``(w, 0), (w, 1/2), (w, 1)`` with its neighbours.  The paper's construction:
split it along the line through the two side midpoints into narrow rectangles
(two here, three in the paper, whose tiles have two points per side), and
triangulate each with the midpoints of its long sides and two interior points.
For the strip ``[0, w] x [0, h]`` (``h = 1/2``) the interior points are
``(w/2 -+ eps, h/2)``: the triangle on a half long side, e.g.
``(0, 0), (w/2, 0), (w/2 - eps, h/2)``, is acute exactly when its apex lies
outside the circle on that side (``eps (w/2 - eps) < h^2 / 4``) and its foot
inside it, so the apex must sit almost above the half side's end -- any ``w``
works.  ``eps = h^2 / (4 w)`` balances the two near-right angles (the apex angle
of that triangle and the angles at the interior points in the middle pair), so
the largest angle is about ``90 - (180 / pi) * h / (2 w)`` degrees (76.0 for
``w = 1``, 89.857 for ``w = 100``, 89.9965 for ``w = 4096``).  Eight acute
triangles per strip, seven Steiner points per rectangle; every angle is below 90
degrees, but angles near ``h / w`` radians are small -- Theorem 5 bounds the
largest angle only.

Precision: the near-right angles have a margin of ``~1 / (4 w)`` radians, and
vertex coordinates carry absolute rounding of ``~M 2^-52`` (``M`` the largest
coordinate) after the rotation to input coordinates, ``M 2^-52 / S`` grid units.
``w <= WIDTH_MAX = 2^12``, at most :data:`ROW_CAP` ``= 2^20`` squares and a side
``S >= 2^-22 M`` (:class:`planar.angle_bounded.Frame`; or the ``4 n`` squares of
the unmerged row, if more) keep that rounding ~2^14 times below the margin;
far from the origin with many squares the rectangles are narrowed to keep it
(:func:`width_limit`), and below two squares nothing is merged.
"""
from __future__ import annotations

import numpy as np

from . import tiles as _tiles

__all__ = ["MergedRow", "rectangle_triangulation", "width_limit", "KEEP", "WIDTH_MAX", "ROW_CAP"]

#: empty squares kept on either side of a square holding a point (Section 3.3: two;
#: the outer one stays undivided -- checked, see :meth:`MergedRow.spacers_ok`)
KEEP = 2
#: widest rectangle, in squares (a longer run becomes several rectangles)
WIDTH_MAX = 1 << 12
#: most root squares in a merged row (float64 margin of the near-right angles)
ROW_CAP = 1 << 20


def rectangle_triangulation(w):
    """The acute triangulation of the rectangle ``[0, w] x [0, 1]`` (module docstring).

    Points 0-5 are the shared side points ``(0, 0), (w, 0), (w, 1), (0, 1),
    (0, 1/2), (w, 1/2)``; 6-8 the long sides' midpoints ``(w/2, 0), (w/2, 1/2),
    (w/2, 1)``; 9-12 the interior points ``(w/2 - eps, 1/4), (w/2 + eps, 1/4),
    (w/2 - eps, 3/4), (w/2 + eps, 3/4)`` with ``eps = 1 / (16 w)``, which
    balances the two near-right angles (every angle is below 90 degrees).

    Parameters
    ----------
    w : float
        The width in squares (grid units), ``w > 0``.

    Returns
    -------
    points : (13, 2) float64
        The vertices, grid units, in the order above.
    tris : (16, 3) int64
        The triangles, counter-clockwise: eight in each strip of height 1/2.

    Raises
    ------
    ValueError
        ``w`` is not a positive number.

    References
    ----------
    Section 3.3 and Fig. 8(b) (the merged rectangles); Theorem 5 bounds their
    largest angle.

    Examples
    --------
    >>> from planar.result import triangle_angles
    >>> P, T = rectangle_triangulation(100.0)
    >>> a = triangle_angles(P, T)
    >>> bool(a.max() < 90), round(float(a.max()), 3)
    (True, 89.857)
    """
    w = float(w)
    if not w > 0:
        raise ValueError(f"rectangle width must be positive, got {w!r}")
    return _points(np.array([w]))[0], _TRIS.copy()


# corner names: A (0, 0), B (w, 0), C (w, 1), D (0, 1), L (0, 1/2), R (w, 1/2),
# Mb (w/2, 0), M (w/2, 1/2), Mt (w/2, 1), Pl/Ql below and Pu/Qu above the middle line
_A, _B, _C, _D, _L, _R, _MB, _M, _MT, _PL, _QL, _PU, _QU = range(13)
_TRIS = np.array([
    # lower strip [0, w] x [0, 1/2]
    [_A, _MB, _PL], [_MB, _B, _QL], [_PL, _MB, _QL], [_PL, _QL, _M],
    [_M, _L, _PL], [_R, _M, _QL], [_A, _PL, _L], [_B, _R, _QL],
    # upper strip: the mirror image in y = 1/2 (orientation reversed back)
    [_D, _PU, _MT], [_MT, _QU, _C], [_PU, _QU, _MT], [_PU, _M, _QU],
    [_M, _PU, _L], [_R, _QU, _M], [_D, _L, _PU], [_C, _QU, _R],
], dtype=np.int64)


def _points(w):
    """(k, 13, 2): the points of :func:`rectangle_triangulation` for widths ``w (k,)``."""
    k = len(w)
    h = 0.5                                   # strip height
    eps = h * h / (4.0 * w)
    half = 0.5 * w
    X = np.zeros((k, 13))
    Y = np.zeros((k, 13))
    X[:, [_B, _C, _R]] = w[:, None]
    Y[:, [_C, _D, _MT]] = 1.0
    Y[:, [_L, _R, _M]] = 0.5
    X[:, [_MB, _M, _MT]] = half[:, None]
    X[:, _PL] = X[:, _PU] = half - eps
    X[:, _QL] = X[:, _QU] = half + eps
    Y[:, [_PL, _QL]] = 0.25
    Y[:, [_PU, _QU]] = 0.75
    return np.stack([X, Y], axis=-1)


def width_limit(ulp):
    """The widest rectangle whose near-right angles survive the output's rounding.

    The largest width ``w`` (in squares, at most :data:`WIDTH_MAX`) whose
    near-right angles keep a margin 2^14 times the rounding ``ulp`` of the output
    coordinates in grid units (the margin is ~``1 / (16 w)`` there), so that
    rounding cannot make a triangle of the rectangle obtuse.

    Parameters
    ----------
    ulp : float
        The output coordinates' rounding in grid units (``2^-52 M / S``: ``M`` the
        largest coordinate, ``S`` the root square's side); 0 or less for none.

    Returns
    -------
    int
        The width limit in squares, at most :data:`WIDTH_MAX`; below 2, no run
        is merged.
    """
    return int(min(WIDTH_MAX, 2.0 ** -14 / (16.0 * ulp))) if ulp > 0 else WIDTH_MAX


class MergedRow:
    """A row of ``m`` real root squares compressed to the kept ones and spacers.

    ``start (c,) int64``, ``width (c,) int64``: real first square and number of
    real squares of each compressed square (1 for kept squares, >= 2 for the
    spacers, which become rectangles); ``m_c = c`` compressed squares in all.
    """

    def __init__(self, m, start, width):
        self.m = int(m)
        self.start = start
        self.width = width
        self.m_c = len(start)
        self.spacers = np.flatnonzero(width > 1)

    @classmethod
    def from_points(cls, G, m, keep=KEEP, width_max=WIDTH_MAX):
        """The squares within ``keep`` of a square holding a point of ``G`` (grid
        units of the real row) are kept; runs of at least two other squares are
        merged (at most ``width_max`` squares per rectangle)."""
        q = np.unique(np.clip(np.floor(G[:, 0]), 0, m - 1).astype(np.int64))
        lo = np.maximum(q - keep, 0)
        hi = np.minimum(q + keep + 1, m)              # kept: [lo, hi) around each point square
        # free squares before each point square's interval (after the previous one)
        prev_hi = np.concatenate([[0], hi[:-1]])
        free = np.maximum(lo - prev_hi, 0)
        # runs of free squares, with the one after the last interval
        g_start = np.concatenate([prev_hi, hi[-1:]])
        g_len = np.concatenate([free, [m - hi[-1]]])
        merged = g_len >= 2
        # compressed squares: every real square except those of merged runs, plus
        # the spacers of those runs, in order of their real start
        pieces = np.where(merged, -(-g_len // width_max), 0)
        gs, gl = g_start[merged], g_len[merged]
        if not len(gs):
            return cls(m, np.arange(m, dtype=np.int64), np.ones(m, dtype=np.int64))
        inside = np.zeros(m + 1, dtype=np.int64)      # difference array of the merged runs (disjoint)
        inside[gs] += 1
        inside[gs + gl] -= 1
        kept = np.flatnonzero(np.cumsum(inside[:m]) == 0)
        # spacers: each run split into ``pieces`` near-equal integer widths (>= 2 when
        # width_max >= 4; a piece of one square stays an ordinary square)
        run = np.repeat(np.arange(len(gs)), pieces[merged])
        j = np.arange(len(run)) - np.repeat(np.cumsum(pieces[merged]) - pieces[merged], pieces[merged])
        p = pieces[merged][run]
        s_start = gs[run] + (gl[run] * j) // p
        s_end = gs[run] + (gl[run] * (j + 1)) // p
        start = np.concatenate([kept, s_start])
        width = np.concatenate([np.ones(len(kept), dtype=np.int64), s_end - s_start])
        order = np.argsort(start, kind="stable")
        return cls(m, start[order], width[order])

    @property
    def merges(self):
        """True when some run of squares is merged."""
        return len(self.spacers) > 0

    def compress(self, G):
        """Grid points of the real row moved to the compressed row (by whole squares:
        exact); every point must lie in a kept square."""
        q = np.clip(np.floor(G[:, 0]), 0, self.m - 1).astype(np.int64)
        c = np.searchsorted(self.start, q, side="right") - 1
        if np.any(self.width[c] != 1):  # pragma: no cover - kept squares hold the points
            raise RuntimeError("internal error: a point lies in a merged rectangle")
        out = np.array(G, dtype=np.float64)
        out[:, 0] -= (self.start[c] - c).astype(np.float64)
        return out

    def spacers_ok(self, tree):
        """Every spacer and its neighbours in the compressed row are undivided root
        squares (so the spacer's tile is the all-coarse one and its short sides
        carry only their midpoints)."""
        s = np.unique(np.concatenate([self.spacers - 1, self.spacers, self.spacers + 1]))
        s = s[(s >= 0) & (s < self.m_c)]
        cells = np.stack([s, np.zeros_like(s)], axis=1)
        return bool(np.all(tree.leaf_of(np.zeros(len(s), dtype=np.int64), cells) >= 0))

    def to_real(self, coords):
        """Compressed grid coordinates to real ones, in place: x in compressed square
        ``c`` goes to ``start[c] + (x - c) * width[c]`` (kept squares: a shift by
        whole squares; shared sides land on the same real position from both sides)."""
        x = coords[:, 0]
        for i in range(0, len(x), 1 << 16):
            xs = x[i:i + (1 << 16)]
            c = np.clip(np.floor(xs), 0, self.m_c - 1).astype(np.int64)
            xs -= c
            xs *= self.width[c]
            xs += self.start[c]
        return coords

    def substitute(self, mesh, coords, tree):
        """Replace the spacers' tiles by their rectangles' triangulations.

        ``coords``: the mesh's vertices in *real* grid units (:meth:`to_real`).
        The spacer's corners and side midpoints are kept (shared with its
        neighbours), its other six vertices take the rectangle's long-side
        midpoints and interior points, one vertex per rectangle is appended (the
        middle line's midpoint); 14 triangles are overwritten in place and 2 per
        rectangle appended.  Returns ``(coords, tris)``."""
        k = len(self.spacers)
        lf = tree.leaf_of(np.zeros(k, dtype=np.int64), np.stack([self.spacers, np.zeros(k, dtype=np.int64)], 1))
        ng, ni, nt = mesh.leaf_ngrid[lf], mesh.leaf_nint[lf], mesh.leaf_ntri[lf]
        t0 = _tiles.TILES[0]
        if np.any(lf < 0) or np.any(ng != len(t0.grid)) or np.any(ni != 4) or np.any(nt != len(t0.tris)):
            raise RuntimeError("internal error: a spacer's tile is not the all-coarse one")  # pragma: no cover
        gid = mesh.grid_ids[mesh.leaf_grid[lf][:, None] + np.arange(8)]
        # each grid vertex's role, from its position in the real rectangle
        x0 = self.start[self.spacers].astype(np.float64)
        w = self.width[self.spacers].astype(np.float64)
        G = coords[gid]
        fx = np.rint((G[..., 0] - x0[:, None]) / w[:, None] * 2).astype(np.int64)     # 0, 1, 2
        fy = np.rint(G[..., 1] * 2).astype(np.int64)
        role_of = np.full(9, -1, dtype=np.int64)
        for r, (a, b) in {_A: (0, 0), _B: (2, 0), _C: (2, 2), _D: (0, 2), _L: (0, 1), _R: (2, 1),
                          _MB: (1, 0), _MT: (1, 2)}.items():
            role_of[3 * a + b] = r
        role = role_of[3 * fx + fy]
        if np.any(np.sort(role, axis=1) != np.array(sorted([_A, _B, _C, _D, _L, _R, _MB, _MT]))):
            raise RuntimeError("internal error: unexpected spacer vertices")  # pragma: no cover
        ids = np.empty((k, 13), dtype=np.int64)
        np.put_along_axis(ids, role, gid, axis=1)
        V = len(coords)
        ids[:, _M] = V + np.arange(k)
        ids[:, [_PL, _QL, _PU, _QU]] = mesh.leaf_interior[lf][:, None] + np.arange(4)
        pts = _points(w)
        pts[..., 0] += x0[:, None]
        new = ids[:, [_MB, _MT, _PL, _QL, _PU, _QU]]
        coords[new.ravel()] = pts[:, [_MB, _MT, _PL, _QL, _PU, _QU]].reshape(-1, 2)
        coords = np.concatenate([coords, pts[:, _M]])
        tri = ids[np.arange(k)[:, None, None], _TRIS[None]]          # (k, 16, 3)
        tris = mesh.tris
        slots = mesh.leaf_tri[lf][:, None] + np.arange(14)
        tris[slots.ravel()] = tri[:, :14].reshape(-1, 3)
        tris = np.concatenate([tris, tri[:, 14:].reshape(-1, 3)])
        return coords, tris
