"""The ring heuristic for strictly convex polygons: cut off every second vertex of the
ring until a triangle is left.
"""
from __future__ import annotations

import time

import numpy as np

from ndtree._input import format_rows

from ..result import PlanarTriangulation
from .common import baseline_stats
from .polygon_mwt import CheckedPolygon, ccw_triangles


# ----------------------------------------------------------------------------- ring heuristic

def ring(vertices) -> PlanarTriangulation:
    """The ring heuristic for a strictly convex polygon.

    Rule: let the ring be the vertices ``r_0, ..., r_{m-1}`` in counter-clockwise order,
    starting at input vertex 0.  While ``m > 3``, cut off every second vertex: add the
    chords ``r_{2t} r_{2t+2}`` (indices mod ``m``) and the triangles
    ``(r_{2t}, r_{2t+1}, r_{2t+2})`` for ``t = 0, ..., floor(m/2) - 1``; the new ring is
    ``r_0, r_2, r_4, ...`` (``ceil(m/2)`` vertices; for odd ``m`` the last vertex
    ``r_{m-1}`` stays, joined to ``r_0`` by an existing edge).  A final ring of 3 is the
    last triangle; a ring of 4 is finished by its two cuts.  About ``log2 n`` rounds,
    each adding chords of total length at most the ring's perimeter.

    Parameters
    ----------
    vertices : (n, 2) array_like, n >= 3
        A strictly convex polygon in order, either orientation.  Not modified.

    Returns
    -------
    PlanarTriangulation
        ``triangles (n - 2, 3)`` CCW, ``domain`` the polygon, ``stats`` with
        ``variant="ring"``, ``weight`` (total edge length, perimeter included) and
        ``rounds``.

    Raises
    ------
    ValueError
        Bad input, a polygon that is not simple or not strictly convex (naming the
        offending vertices).

    Examples
    --------
    >>> import numpy as np
    >>> from planar.baselines import ring
    >>> a = 2 * np.pi * np.arange(8) / 8
    >>> tri = ring(np.stack([np.cos(a), np.sin(a)], 1))
    >>> tri.stats["rounds"], len(tri.triangles)
    (2, 6)
    >>> from planar import check
    >>> check(tri)
    []
    """
    t0 = time.perf_counter()
    poly = CheckedPolygon(vertices, "ring")
    bad = np.flatnonzero(poly.turn <= 0)
    if bad.size:
        raise ValueError(f"ring: the polygon is not strictly convex at vertices "
                         f"{format_rows(np.sort(poly.perm[bad]))}")
    cur = list(range(poly.n))
    tris, rounds = [], 0
    while len(cur) > 3:
        m = len(cur)
        tris += [(cur[2 * t], cur[2 * t + 1], cur[(2 * t + 2) % m]) for t in range(m // 2)]
        cur = cur[0::2]
        rounds += 1
        if m == 4:
            cur = []
    if len(cur) == 3:
        tris.append(tuple(cur))
        rounds += 1
    T = poly.perm[np.array(tris, dtype=np.intp)]
    P = poly.input
    T = ccw_triangles(P, T)
    tri = PlanarTriangulation(P, T, poly.n, variant="ring", domain=poly.domain())
    tri.stats = baseline_stats("ring", poly.n, t0, weight=tri.total_edge_length, rounds=rounds)
    return tri
