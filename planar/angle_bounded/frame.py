"""The rotated frame and the row of root squares (Section 3.2, step 1), and the
constants that the construction's steps share (separation, warp reach and slope,
depth limit, tile angle bounds).
"""
from __future__ import annotations

import numpy as np

from ndtree import _threads

from ..quadtree import diameter_pair
from ..domain import ConvexPolygon, convex_hull_ccw

__all__ = ["Frame", "gap_for", "ANGLE_BOUNDS", "SEPARATION", "REACH", "GRADIENT", "MAX_LEVEL_BITS",
           "UNIFORM", "PROXY_BLOCK"]


#: Theorem 4's tile angles: every triangle of the output has all its angles within
#: [36, 80] degrees (the stored tiles', :mod:`planar.angle_bounded.tiles`; the warp's distortion is
#: undone by the local optimisation, and output rounding by the rounding repair).
ANGLE_BOUNDS = (36.0, 80.0)

#: Crowding radius R of step 2: a point is alone in the (2R+1)^2 block of cells
#: around its square.  R = 1 (the 3 x 3 block the warp works in); the disjointness
#: of warps comes from the supports (or the gap rule, :func:`gap_for`), not from R:
#: R = 2 alone would allow warp centres 1.75 squares apart, less than the 2 that
#: two supports need, and costs more Steiner points.
SEPARATION = 1

#: Chebyshev distance, in units of a point's square, within which the warp finds
#: a tile vertex: the vertices of the four half-size all-coarse tiles of the split
#: square are never farther than 0.125 from a point of the square
#: (tests/test_angle_bounded.py measures it); 0.13 leaves room for rounding.
REACH = 0.13


#: Depth limit of the tree below a unit root square, for a row of ``m <= 2``
#: squares (one level less per doubling of ``m``): pairs about 1e-13 of the
#: diameter apart need it; closer ones raise ValueError ("too close").  Near the
#: limit float64 rounding alone moves angles by up to about a degree, which the
#: rounding repair undoes (:func:`~planar.angle_bounded.rounding.repair_rounding`).
MAX_LEVEL_BITS = 45


def gap_for(warp_radius=1.0):
    """The fixed gap rule, the alternative to the adaptive supports of step 2.

    Used as ``separated_tree(gap=gap_for(r))`` with the fixed ``radius`` ``r`` of
    :func:`~planar.angle_bounded.warping.warp`: a point's square of side ``s`` needs
    every other point at Chebyshev distance ``>= 2 (r + REACH) s``; then the warp
    supports (radius ``r`` squares around vertices within ``REACH`` squares of their
    points) of any two points are disjoint, whatever their levels (``|v_p - v_q| >= 2 (r + REACH) max(s_p, s_q)
    - REACH (s_p + s_q) >= r (s_p + s_q)``).

    Parameters
    ----------
    warp_radius : float
        The warp's support radius ``r``, in squares.

    Returns
    -------
    float
        The gap, in squares.

    References
    ----------
    Section 3.2, last bullet (the warp's squares must not interact).
    """
    return 2.0 * (warp_radius + REACH)


#: Largest slope of the warp (step 5): a point's support radius is its vertex's
#: Chebyshev distance over this (at most ``warp_radius`` squares), so every warp
#: moves neighbouring vertices apart by at most ``GRADIENT`` times their distance
#: -- the worst case of the fixed radius of one square, where the vertex may be
#: ``REACH`` away -- while a point near a tile vertex needs only a small support.
GRADIENT = REACH


#: Radius of the uniform block (step 3): the 3 x 3 squares around a point's square
#: are leaves of its size, so the warp's support holds only leaves of known
#: position (and step 5 finds their vertices by grid keys).
UNIFORM = 1

#: Largest block radius of a cluster's proxy point (:mod:`planar.clusters`): the
#: block of same-size leaves around its square holds the warp that translates the
#: square's four tiles rigidly onto the cluster's centre (a displacement ``d`` of up
#: to half a square, tapering at slope ``GRADIENT`` over ``d / GRADIENT <= 3.85``
#: squares beyond it); a proxy's block radius is ``ceil(d / GRADIENT)`` squares
#: (:func:`proxy_block`), at least 1.
PROXY_BLOCK = 4


class Frame:
    """The rotated frame of Section 3 and the row of root squares (Section 3.2).

    ``to_grid(x)`` maps input coordinates to grid units (root squares are unit
    squares ``[i, i + 1] x [0, 1]``, ``0 <= i < m``); ``to_world(g)`` maps back.

    Parameters
    ----------
    points : (n, 2) float64
    mode : {"count", "height"}
        "count" (Section 3.2): the side is at least the diagonal over ``n - 1``, so
        there are at most ``n`` squares, and at least twice the height, with a
        quarter-square margin all round.  "height" (Section 3.3): the side is
        4/3 of the height (an eighth of a square of margin above and below), and
        at most ``4 n`` squares (or ``row_cap``, when runs of empty squares are
        merged into rectangles, :mod:`planar.angle_bounded.rectangles`; collinear input keeps
        ``4 n``).
    row_cap : int, optional
        "height" only: the largest number of squares.
    """

    #: The world coordinates are the output's (a cluster's batch frame maps them
    #: again, so its rounding is not repaired there; :func:`repair_rounding`).
    output = True

    def __init__(self, points: np.ndarray, mode: str = "count", *, row_cap=None):
        P = np.asarray(points, dtype=np.float64)
        n = len(P)
        self.magnitude = float(np.abs(P).max())         # the largest coordinate
        hull = convex_hull_ccw(P)
        i, j = _diameter_pair(P, hull)
        c = P.mean(axis=0)
        d = P[j] - P[i]
        d = d / float(np.abs(d).max() or 1.0)
        L = float(np.hypot(*d))
        if not L > 0:
            raise ValueError("all points coincide")
        e = d / L
        # exactly axis-parallel diameters stay exactly axis-parallel (no rounding)
        if e[1] == 0:
            e = np.array([1.0, 0.0])
        elif e[0] == 0:
            e = np.array([0.0, 1.0])
        self.e = e
        self.f = np.array([-e[1], e[0]])
        self.c = c
        U = self._rotate(P)
        u1, v1 = U.min(axis=0)
        u2, v2 = U.max(axis=0)
        width, height = u2 - u1, v2 - v1
        if mode == "count":
            # Section 3.2: margins of a quarter square (BEG's "central four of 16")
            mu = 0.25
            S = max(height / (1 - 2 * mu), width / max(n - 1, 1))
            m = int(np.ceil(width / S + 2 * mu - 1e-12))
        elif mode == "height":
            # Section 3.3: side proportional to the height, margins of an eighth
            # (the tree refines a few levels more near the row's edges instead)
            mu = 0.125
            S0 = height / (1 - 2 * mu)
            cap = 4 * n
            if row_cap is not None and S0 > 0:
                # rectangles' near-right angles need the side above 2^-22 of the
                # coordinates' magnitude (planar.angle_bounded.rectangles: float64 margin)
                floor = 2.0 ** -22 * self.magnitude      # 0 where 2**-22 of it underflows
                cap = max(cap, int(min(row_cap, width / floor)) if floor > 0 else int(row_cap))
            m = max(1, int(np.ceil(min(width / S0, cap) + 2 * mu - 1e-12)) if S0 > 0 else 4 * n)
            m = min(m, cap)
            # one square fewer, slightly larger, may cover less area
            unit = max(S0, width)            # compare areas in units of unit**2 (no overflow)
            cands = [(k * (max(S0, width / (k - 2 * mu)) / unit) ** 2, k) for k in {max(1, m - 1), m}]
            m = min(cands)[1]
            S = max(S0, width / (m - 2 * mu))
        else:
            raise ValueError(f"unknown frame mode {mode!r}")
        if not S > 0:
            # among subnormals the side (an extent over the row length) rounds to 0:
            # no grid of Section 3.2/3.3 exists at these coordinates
            raise ValueError(f"points {sorted([int(i), int(j)])} are too close to separate within "
                             "float64 resolution at these coordinates (the root squares' side rounds to 0 "
                             f"at an extent of {max(width, height)!r}); scale the points up by a power of two "
                             "(exact) and the result back")
        self.mu = mu
        self.S = float(S)
        self.m = max(m, 1)
        # centre the points in the row
        self.u0 = 0.5 * (u1 + u2) - 0.5 * self.m * self.S
        self.v0 = 0.5 * (v1 + v2) - 0.5 * self.S
        self.width, self.height = float(width), float(height)
        self.hull = hull
        # float64 resolution of the output, in bits above the root square: the row's
        # length or the coordinates' magnitude (far from the origin), in squares
        self.level_bits = int(np.ceil(np.log2(max(self.m, self.magnitude / self.S, 1.0))))

    def _rotate(self, X):
        Y = np.asarray(X, dtype=np.float64) - self.c
        return np.stack([Y @ self.e, Y @ self.f], axis=-1)

    def to_grid(self, X):
        U = self._rotate(X)
        return np.stack([(U[..., 0] - self.u0) / self.S, (U[..., 1] - self.v0) / self.S], axis=-1)

    def to_world(self, G, out=None):
        """Grid units to input coordinates; ``out`` may be ``G`` itself ((k, 2) float64)."""
        G = np.asarray(G, dtype=np.float64)
        u = self.u0 + self.S * G[..., 0]
        v = self.v0 + self.S * G[..., 1]
        if out is None:
            return self.c + u[..., None] * self.e + v[..., None] * self.f
        for k in range(2):
            np.multiply(u, self.e[k], out=out[..., k])
            out[..., k] += self.c[k]
            out[..., k] += v * self.f[k]
        return out

    def to_world_inplace(self, G, chunk=1 << 15):
        """:meth:`to_world` of a (k, 2) float64 ``G`` written over ``G`` (the same
        arithmetic), in cache-sized chunks, 16 a task on threads (disjoint rows)."""
        def task(i0):
            for i in range(i0, min(len(G), i0 + 16 * chunk), chunk):
                g = G[i:i + chunk]
                u = self.u0 + self.S * g[:, 0]
                v = self.v0 + self.S * g[:, 1]
                for k in range(2):
                    np.multiply(u, self.e[k], out=g[:, k])
                    g[:, k] += self.c[k]
                    g[:, k] += v * self.f[k]

        _threads.run(task, range(0, len(G), 16 * chunk), work=2 * len(G))
        return G

    def domain(self, height=1.0):
        """The row ``[0, m] x [0, height]`` as a ConvexPolygon in input coordinates."""
        corners = np.array([[0.0, 0.0], [self.m, 0.0], [self.m, height], [0.0, height]])
        return ConvexPolygon(self.to_world(corners))

    def hull_area(self, P, units=False):
        """Area of the input's convex hull, in input units (``units=True``: in units
        of the root square, S**2, which cannot overflow)."""
        h = P[self.hull]
        if len(h) < 3:
            return 0.0
        x, y = (h[:, 0] - h[:, 0].mean()) / self.S, (h[:, 1] - h[:, 1].mean()) / self.S
        a = float(0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))
        if units:
            return a
        with np.errstate(over="ignore"):
            return a * self.S * self.S


def _diameter_pair(P, hull):
    """The long diagonal of Section 3: planar.quadtree's exact rotating calipers."""
    if len(hull) < 2:
        order = np.lexsort((P[:, 1], P[:, 0]))
        return int(order[0]), int(order[-1])
    return diameter_pair(P, hull)
