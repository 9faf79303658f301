"""Helpers the quadtree builders share (Sections 2.1 and 3): the convex hull of the
input, exact point-in-hull tests, and dropping the Steiner points no triangle uses.

Section 2.1's basic variant clips the quadtree to the convex hull, Section 3's
aligned frame starts from the hull's diameter, and Lemma 1 (Section 2.3) measures
the squares inside the hull; all take the hull from :func:`hull_indices`.
"""
from __future__ import annotations

import numpy as np

from ndtree.predicates import orient2d

from ..domain import convex_hull_ccw, hull_candidates

__all__ = ["hull_indices", "inside_hull", "drop_unused_vertices", "PREFILTER_MIN_POINTS", "QUADTREE_VARIANTS"]

#: The variants built from the quadtree of Sections 2-3 (:func:`planar.triangulate`).
QUADTREE_VARIANTS = ("basic", "aligned", "truncated")

#: Below this many points the hull is computed directly; from it on, the Akl-Toussaint
#: prefilter first drops the points clearly inside.
PREFILTER_MIN_POINTS = 64


def hull_indices(pts: np.ndarray) -> np.ndarray:
    """Indices of the strict convex hull vertices of ``pts``, counter-clockwise.

    The result equals :func:`planar.domain.convex_hull_ccw`; from
    :data:`PREFILTER_MIN_POINTS` points on, the Akl-Toussaint prefilter
    (:func:`planar.domain.hull_candidates`, which never drops a hull vertex) runs
    first, so the exact monotone chain sorts only the survivors.

    Parameters
    ----------
    pts : (n, 2) float64
        The input points.

    Returns
    -------
    (h,) intp
        Row indices into ``pts``, counter-clockwise from the lexicographically
        smallest hull vertex.
    """
    if len(pts) < PREFILTER_MIN_POINTS:
        return convex_hull_ccw(pts)
    cand = hull_candidates(pts, np.arange(len(pts)))
    return cand[convex_hull_ccw(pts[cand])]


def inside_hull(hull_pts: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Which points ``q`` lie in the closed convex polygon ``hull_pts``, decided exactly.

    A binary search for the wedge (fan triangle from ``hull_pts[0]``) holding each
    point, then three exact orientations (:func:`ndtree.predicates.orient2d`).

    Parameters
    ----------
    hull_pts : (h, 2) float64
        The polygon's vertices, counter-clockwise, strictly convex, h >= 3.
    q : (k, 2) float64
        The points to test.

    Returns
    -------
    (k,) bool
        True for points inside or on the boundary.
    """
    h = len(hull_pts)
    o = hull_pts[0]
    # wedge search: the largest i in [1, h-2] with q left of or on o -> hull[i]
    lo = np.ones(len(q), dtype=np.int64)
    hi = np.full(len(q), h - 2, dtype=np.int64)
    while np.any(lo < hi):
        mid = (lo + hi + 1) // 2
        left = orient2d(np.broadcast_to(o, q.shape), hull_pts[mid], q) >= 0
        lo = np.where(left & (lo < hi), mid, lo)
        hi = np.where(~left & (lo < hi), mid - 1, hi)
    i = lo
    s1 = orient2d(np.broadcast_to(o, q.shape), hull_pts[1], q)
    s2 = orient2d(np.broadcast_to(o, q.shape), hull_pts[h - 1], q)
    s3 = orient2d(hull_pts[i], hull_pts[i + 1], q)
    return (s1 >= 0) & (s2 <= 0) & (s3 >= 0)


def drop_unused_vertices(P: np.ndarray, T: np.ndarray, n: int):
    """Drop the Steiner points no triangle uses, renumbering in order.

    Input points (the first ``n`` rows) always stay, first and in order, so the
    result keeps the input bitwise as every builder must.

    Parameters
    ----------
    P : (N, 2) float64
        Vertices, input points first.
    T : (m, 3) int
        Triangles (vertex ids into ``P``).
    n : int
        Number of input points.

    Returns
    -------
    P : (N', 2) float64
        The used vertices.
    T : (m, 3) int
        The triangles renumbered.
    new : (N,) int or None
        The new id of each old vertex (-1: dropped), or None when every vertex is used
        (``P`` and ``T`` are then returned unchanged).
    """
    used = np.zeros(len(P), dtype=bool)
    used[T.ravel()] = True
    used[:n] = True
    if used.all():
        return P, T, None
    new = np.cumsum(used) - 1
    T = new[T]
    new[~used] = -1
    return P[used], T, new
