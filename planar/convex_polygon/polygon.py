"""The input of the convex-polygon builders: a validated weakly convex polygon in
internal counter-clockwise order, and the interpolation that places boundary
Steiner points on an input edge.
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from ndtree._input import as_points, format_rows
from ndtree.predicates import simplex_orientation

from ..domain import ConvexPolygon


class WeaklyConvexPolygon:
    """A validated weakly convex polygon in internal counter-clockwise order.

    ``V`` the input rows (bitwise), ``ids[i]`` the input row of internal vertex ``i``,
    ``P = V[ids]``; internal vertex 0 is a corner.  ``corner (n,)`` strict turns;
    sides of the strictly convex polygon are numbered by their first corner, ``side_out[i]``
    the side of edge ``i -> i + 1``, ``side_in[i]`` the side of edge ``i - 1 -> i``;
    ``r`` the number of corners, ``domain`` the :class:`~planar.domain.ConvexPolygon`
    of the corners.

    Parameters
    ----------
    vertices : (n, 2) array_like, n >= 3
        A weakly convex polygon, CCW or CW (see :mod:`planar.convex_polygon`).

    Raises
    ------
    ValueError
        Bad input (``ndtree._input.as_points``), all vertices collinear, a reflex
        vertex, a 180-degree reversal, or a boundary winding around more than once;
        the message names the offending vertices.
    """

    def __init__(self, vertices):
        V = as_points(vertices, min_points=3, name="vertices", dim=2)
        n = len(V)
        prev, nxt = np.roll(V, 1, axis=0), np.roll(V, -1, axis=0)
        turn = simplex_orientation(np.stack([prev, V, nxt], axis=1))       # at each vertex
        pos, neg = turn > 0, turn < 0
        if not (pos.any() or neg.any()):
            raise ValueError("vertices are all collinear: the polygon has no area")
        if pos.any() and neg.any():
            minority = np.flatnonzero(neg if neg.sum() <= pos.sum() else pos)
            raise ValueError(f"vertices do not form a convex polygon: the boundary turns the other way "
                             f"(reflex) at vertices {format_rows(minority)}")
        spikes = [int(i) for i in np.flatnonzero(turn == 0) if _exact_dot(prev[i], V[i], nxt[i]) < 0]
        if spikes:
            raise ValueError(f"vertices do not form a convex polygon: the boundary reverses direction "
                             f"(a 180-degree turn) at vertices {format_rows(spikes)}")
        # Exterior angles sum to 2 pi w for a closed, locally convex boundary; w = 1 iff simple.
        c = V.mean(axis=0)
        X = (V - c) / (float(np.abs(V - c).max()) or 1.0)
        a, b = X - np.roll(X, 1, axis=0), np.roll(X, -1, axis=0) - X
        ext = np.abs(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b)))
        w = int(round(float(ext.sum()) / (2 * math.pi)))
        if w != 1:
            full = int(np.argmax(np.cumsum(ext) > 2 * math.pi * (1 + 1e-9)))
            raise ValueError(f"vertices do not form a simple polygon: the boundary winds {w} times around "
                             f"(self-intersecting); it has turned through 360 degrees by vertex {full}, "
                             f"so edges among vertices 0..{full} cross later ones")
        order = np.arange(n) if pos.any() else (-np.arange(n)) % n
        corner_in = (turn != 0)[order]
        start = int(np.argmax(corner_in))                   # internal vertex 0 is a corner
        self.ids = np.roll(order, -start).astype(np.intp)
        self.V, self.n = V, n
        self.P = V[self.ids]
        self.corner = np.roll(corner_in, -start)
        cc = np.cumsum(self.corner)                          # corners in 0..i
        self.r = int(cc[-1])
        self.side_out = (cc - 1).astype(np.intp)
        self.side_in = np.where(self.corner, (cc - 2) % self.r, cc - 1).astype(np.intp)
        self.domain = ConvexPolygon(self.P[self.corner])


def _exact_dot(p, q, r) -> Fraction:
    """(q - p) . (r - q), exactly."""
    fx = [Fraction(float(v)) for v in (p[0], q[0], r[0])]
    fy = [Fraction(float(v)) for v in (p[1], q[1], r[1])]
    return (fx[1] - fx[0]) * (fx[2] - fx[1]) + (fy[1] - fy[0]) * (fy[2] - fy[1])


def lerp(A, B, t):
    """``A + t (B - A)``, evaluated from the nearer endpoint (from ``B`` with ``1 - t``, exact
    for t >= 1/2, when t > 1/2), so t = 0 and t = 1 give ``A`` and ``B`` bitwise and points
    near an endpoint never overshoot it; monotone in ``t`` on each half.

    Parameters
    ----------
    A, B : (..., 2) array_like
        The endpoints.
    t : array_like
        Parameters in [0, 1], broadcast against the rows of ``A`` and ``B``.

    Returns
    -------
    (..., 2) float64 ndarray
        The interpolated points.
    """
    A, B = np.asarray(A, dtype=np.float64), np.asarray(B, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[..., None]
    return np.where(t <= 0.5, A + t * (B - A), B + (1.0 - t) * (A - B))
