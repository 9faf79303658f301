"""The nonobtuse quadtree triangulation's entry point, :func:`nonobtuse` (Section
3.3, Theorem 5), and :func:`max_angle`, the exact largest angle it records in
``stats`` (what is built, and how it differs from the paper:
:mod:`planar.nonobtuse`).
"""
from __future__ import annotations

import time

import numpy as np

from ndtree import _budget, _threads
from ndtree._input import as_points

from .. import angle_bounded as _ab
from ..angle_bounded import rectangles as _rect
from ..result import pow2_scale
from . import clusters as _clusters

__all__ = ["nonobtuse", "max_angle"]


def max_angle(points, tris, chunk=1 << 15, *, certified=None):
    """The largest angle (degrees) of the triangles ``points[tris]``, exactly.

    The angles come from the same scaled coordinate differences as
    :func:`planar.result.triangle_angles` (divided by a power of two, exact): the
    smallest cosine ``a . b / (|a| |b|)`` over all corners, one ``arccos`` at the
    end (no (T, 3) angle table; agrees with ``atan2`` to ~1e-12 degrees).  Each
    edge's difference and squared length is computed once and shared by its two
    corners (bitwise the same cosines: ``u - v == -(v - u)`` in IEEE
    arithmetic), in cache-sized chunks on threads, each corner's coordinates in
    one gather of rows (no scaled copy of the points).

    Parameters
    ----------
    points : (N, 2) array_like
        Vertex coordinates.
    tris : (T, 3) array_like of int
        Triangles, indices into ``points``.
    chunk : int
        Triangles per chunk.
    certified : tuple (mask, bound), optional
        The triangles of ``mask`` ((T,) bool) have no angle above ``bound``
        (the builder's template copies and the warped triangles it measured
        below the templates' largest angle:
        :func:`planar.angle_bounded.build_quadtree_triangulation` with
        ``certify=True``).  Only the others are measured, and all of them if
        their largest angle does not exceed ``bound``, so the result is the
        exact maximum either way.

    Returns
    -------
    float
        The largest angle in degrees; 0.0 without triangles.

    Raises
    ------
    ValueError
        If ``mask`` does not have one row per triangle.

    Examples
    --------
    >>> import numpy as np
    >>> round(max_angle(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), [[0, 1, 2]]), 9)
    90.0
    """
    P = np.ascontiguousarray(points, dtype=np.float64)
    T = np.asarray(tris)
    if not len(T):
        return 0.0
    if certified is not None:
        mask, bound = certified
        if len(mask) != len(T):
            raise ValueError(f"certified mask has {len(mask)} rows for {len(T)} triangles")
        out = _largest(P, T, chunk, np.asarray(mask, dtype=bool))
        return out if out > bound else _largest(P, T, chunk, None)
    return _largest(P, T, chunk, None)


def _largest(P, T, chunk, skip):
    """:func:`max_angle` over the rows of ``T`` not in ``skip`` (None: all)."""
    scale = pow2_scale(P)                   # a power of two: dividing is exact
    rows = None
    if skip is not None:
        # the rows measured, listed first in pieces on threads, then gathered
        # chunk by chunk
        piece = 1 << 22
        rows = np.concatenate(_threads.run(lambda i: i + np.flatnonzero(~skip[i:i + piece]),
                                           range(0, len(skip), piece), work=len(skip)) or [np.zeros(0, np.int64)])
    n = len(T) if rows is None else len(rows)

    def smallest_cosine(i):       # on threads (ndtree._threads): a minimum, order-free
        t = T[i:i + chunk] if rows is None else np.take(T, rows[i:i + chunk], axis=0)
        if not len(t):
            return 1.0
        V = np.take(P, t, axis=0)                       # (c, 3, 2)
        V /= scale
        # edge k: from corner k to corner k + 1
        ex = [V[:, (k + 1) % 3, 0] - V[:, k, 0] for k in range(3)]
        ey = [V[:, (k + 1) % 3, 1] - V[:, k, 1] for k in range(3)]
        ll = [ex[k] * ex[k] + ey[k] * ey[k] for k in range(3)]
        cmin = 1.0
        for k in range(3):
            kp = (k + 2) % 3                       # the edge into corner k, reversed
            with np.errstate(invalid="ignore", divide="ignore"):
                c = -(ex[k] * ex[kp] + ey[k] * ey[kp]) / np.sqrt(ll[k] * ll[kp])
            # an angle float64 cannot measure here (its sides' squares underflow, as in
            # subnormal arithmetic) counts as 180 degrees: the statistic never understates
            c[np.isnan(c)] = -1.0
            cmin = min(cmin, float(c.min()))
        return cmin

    if not n:
        return 0.0
    step = chunk * 32                 # a task: 32 cache-sized chunks
    parts = _threads.run(lambda s0: min(smallest_cosine(i) for i in range(s0, min(n, s0 + step), chunk)),
                         range(0, n, step), work=n)
    return float(np.degrees(np.arccos(max(-1.0, min(parts)))))


def nonobtuse(points, *, separation: int = _ab.SEPARATION, merge: bool = True, clusters: bool = True,
              max_bytes=None):
    """The nonobtuse quadtree triangulation (Section 3.3, Theorem 5): every angle
    below 90 degrees, O(n) Steiner points (:mod:`planar.nonobtuse` states what is
    built and what differs from the paper).

    Parameters
    ----------
    points : (n, 2) array_like
        Distinct finite points, n >= 2.
    separation : int
        Crowding radius of the well-separated tree (>= 1).
    merge : bool
        Merge runs of empty root squares into acute rectangles (Fig. 8(b),
        :mod:`planar.angle_bounded.rectangles`): on thin input the row then keeps the side
        proportional to the height (up to ``ROW_CAP`` squares), so the covered
        area stays O(1) times the hull's.  ``False``: at most ``4 n`` equal
        squares and every angle in [36, 80].
    clusters : bool
        Shortcut tight, isolated groups of points (Figs. 7, 8(a),
        :mod:`planar.nonobtuse.clusters`) with a constant number of triangles each,
        whose thinnest angles reach within 0.0007 degrees of 90.  ``False``:
        separate them ring by ring (angles in [36, 80]).
    max_bytes : int, optional
        As :func:`planar.angle_bounded.angle_bounded`.

    Returns
    -------
    PlanarTriangulation
        ``variant="nonobtuse"``; ``domain`` is the row of root squares;
        ``stats`` holds ``max_angle``, ``area``, ``hull_area``, ``area_ratio``,
        ``m``, ``depth``, ``time``; with merged rectangles also ``rectangles``,
        ``merged_squares`` and ``kept_squares``; with ``clusters=True`` also
        ``clusters`` (shortcut), ``bridges`` and ``clusters_dissolved``.

    Raises
    ------
    ValueError, MemoryError
        As :func:`planar.angle_bounded.angle_bounded`.

    References
    ----------
    Section 3.3 and Theorem 5 (nonobtuse triangulation with O(n) Steiner
    points); Figs. 7 and 8 (clusters, merged rectangles).

    Examples
    --------
    >>> import numpy as np
    >>> from planar.nonobtuse import nonobtuse
    >>> from ndtree.check import check
    >>> pts = np.random.default_rng(1).random((40, 2))
    >>> tri = nonobtuse(pts)
    >>> check(tri, pts), bool(tri.angles().max() < 90)
    ([], True)
    """
    t0 = time.perf_counter()
    P = as_points(points, dim=2)
    if int(separation) != separation or separation < 1:
        raise ValueError(f"separation must be an integer >= 1, got {separation!r}")
    _budget.check_planar_mesh(len(P), "planar.nonobtuse", max_bytes)
    frame = _ab.Frame(P, "height", row_cap=_rect.ROW_CAP if merge else None)
    def build(Q, fr, proxy):
        return _ab.build_quadtree_triangulation(Q, fr, separation=int(separation), variant="nonobtuse",
                                                merge=bool(merge), proxy=proxy, certify=True)

    if clusters:
        tri = _clusters.triangulate_with_clusters(P, frame, build)
    else:
        tri = build(P, frame, None)
    with np.errstate(over="ignore"):
        area = frame.m * frame.S * frame.S
    hull = frame.hull_area(P)
    hull_units = frame.hull_area(P, units=True)       # in units of S**2: no overflow
    certified = getattr(tri, "template_angles", None)
    if certified is not None:
        del tri.template_angles
    tri.stats.update({
        "max_angle": max_angle(tri.points, tri.simplices, certified=certified),
        "area": float(area), "hull_area": hull,
        "area_ratio": float(frame.m / hull_units) if hull_units > 0 else float("inf"),
        "time": time.perf_counter() - t0,
    })
    return tri
