"""The nonobtuse quadtree triangulation (Section 3.3, Theorem 5) -- what is built, and
how it differs from the paper.

What is built
-------------
* *Root squares* (Section 3.3, "we can do better in this problem"): the row of
  squares along the long diagonal has side proportional to the points' height
  across the diagonal -- 4/3 of it, an eighth of a square of margin above and
  below (the tree refines a few levels more near the row's edges) -- not
  expanded to at most n squares as in Section 3.2, so the covered area is a
  constant times ``diameter x height`` (measured: 2.3 to 3.6 times the hull's
  area on fat inputs).
* *Merged rectangles* (Fig. 8(b), :mod:`planar.rectangles`; ``merge=True``, the
  default): each square holding a point and two empty squares on either side are
  kept, longer runs of empty squares become rectangles with 16 acute triangles
  and 7 Steiner points each, so thin input keeps the side proportional to its
  height with O(n) Steiner points.  Measured: 300 points of height 1e-5 cover
  1.4 times the hull's area (86 times with ``merge=False``, whose ``4 n`` equal
  squares are ``diameter / (4 n)`` high); the row is capped at ``ROW_CAP = 2^20``
  squares for float64 (height 1e-12 of the length: ratio ~10^3).  The
  rectangles' triangles are acute with small angles (largest ``90 - 14.3 / w``
  degrees for a rectangle ``w`` squares long, at most 89.9965), so with
  rectangles the angle range is (0, 90); input whose row needs no merging (fat
  input) is unchanged, bit for bit.
* The well-separated, fully balanced quadtree, the acute tiles and the warp of
  :mod:`planar.angle_bounded` (every tile triangle has all angles in [40.5, 75.5]
  degrees), followed by the same local optimisation of the warped vertices, so
  every triangle of the squares keeps its angles in [36, 80] (up to float64
  rounding where triangles are ~100 ulps across) and is strictly acute;
  ``stats["max_angle"]`` records the largest angle and tests assert it is below
  90.

Measured
--------
Over the tests/datasets catalogue at n = 1000: max angle <= 80.0 degrees (min
>= 36.0) on every dataset except ``tiny_separation`` (pairs 1e-12 apart, float64
rounding: [36.01, 80.19]) and ``collinear`` (nearly collinear: 1012 rectangles,
angles in [0.007, 89.9968], area ratio 8.6e9 instead of 2.2e12); 212 to 550
Steiner points per input point (5049 with pairs 1e-12 apart).  Uniform points:
254.9 per point at 10^4 and 252.0 at 10^5 (with the fixed warp gap before: 311.4
and 311.1), 5.0e7 triangles; wall time best of 3 at 10^5 20.1 s and 3.4 GB
(before 29.6 s and 4.1 GB; see :mod:`planar.angle_bounded`, the same pipeline;
``stats["max_angle"]`` adds one pass over all triangles, ~4 s of CPU, on both
cores).

Differences from the paper (stated plainly)
-------------------------------------------
* **No cluster shortcut** (Fig. 7, 8a).  Points that stay unseparated for many
  levels are separated by ordinary splitting, so the Steiner count is
  O(n + sum over close pairs of log(size / separation)) -- the bound of the
  angle-bounded construction -- not O(n).  Two points 1e-9 apart cost about
  thirty levels of rings.  Why the shortcut was left out: a constant-size
  acute connection between a cluster's square (side sigma) and its outer square
  (side s >> sigma) must give every boundary segment of the inner square an
  apex whose foot falls inside that segment.  Thin acute triangles can reach
  far (as in the rectangles below), but a vertex at distance ~s sees the inner
  square as a window of width sigma, so it can be the far apex of only one thin
  triangle towards it; the wedges at the inner square's corners (towards the
  outer corners) then close only with more vertices at intermediate scales,
  and a construction that does this with O(1) of them -- the paper's mirrored
  copies of Fig. 7 and the connecting tile of Fig. 8(a) -- is not pinned down
  by the text alone.
* **Two strips, not three** (Fig. 8(b)): our tiles carry one point (the
  midpoint) on a side, the paper's two, so a rectangle splits into two narrow
  rectangles; each gets its long sides' midpoints and two interior points, as
  in the paper.  (An earlier version of this docstring claimed such a strip has
  no acute triangulation; it has -- the interior points sit almost above the
  long side's midpoint, :mod:`planar.rectangles`.)
"""
from __future__ import annotations

import time

import numpy as np

from ndtree import _threads
from ndtree._input import as_points

from . import angle_bounded as _ab
from . import clusters as _clusters
from . import rectangles as _rect

__all__ = ["nonobtuse", "max_angle"]


def max_angle(points, tris, chunk=1 << 16):
    """The largest angle (degrees) of triangles ``points[tris]``, from the same
    scaled coordinate differences as :func:`planar.result.triangle_angles`: the
    smallest cosine ``a . b / (|a| |b|)`` over all corners, one ``arccos`` at the
    end (no (T, 3) angle table; agrees with ``atan2`` to ~1e-12 degrees).  Each
    edge's difference and squared length is computed once and shared by its two
    corners (bitwise the same cosines: ``u - v == -(v - u)`` in IEEE arithmetic),
    in cache-sized chunks."""
    P = np.asarray(points, dtype=np.float64)
    T = np.asarray(tris)
    if not len(T):
        return 0.0
    span = np.ptp(P, axis=0).max() if len(P) else 1.0
    scale = span if np.isfinite(span) and span > 0 else 1.0
    px, py = P[:, 0] / scale, P[:, 1] / scale

    def smallest_cosine(i):       # on threads (ndtree._threads): a minimum, order-free
        t = T[i:i + chunk]
        x = [np.take(px, t[:, k]) for k in range(3)]
        y = [np.take(py, t[:, k]) for k in range(3)]
        # edge k: from corner k to corner k + 1
        ex = [x[(k + 1) % 3] - x[k] for k in range(3)]
        ey = [y[(k + 1) % 3] - y[k] for k in range(3)]
        ll = [ex[k] * ex[k] + ey[k] * ey[k] for k in range(3)]
        cmin = 1.0
        for k in range(3):
            kp = (k + 2) % 3                       # the edge into corner k, reversed
            c = -(ex[k] * ex[kp] + ey[k] * ey[kp]) / np.sqrt(ll[k] * ll[kp])
            cmin = min(cmin, float(c.min()))
        return cmin

    step = chunk * 16                 # a task: 16 cache-sized chunks
    parts = _threads.run(lambda s0: min(smallest_cosine(i) for i in range(s0, min(len(T), s0 + step), chunk)),
                         range(0, len(T), step), work=len(T))
    return float(np.degrees(np.arccos(max(-1.0, min(parts)))))


def nonobtuse(points, *, separation: int = _ab.SEPARATION, merge: bool = True, clusters: bool = True):
    """The nonobtuse quadtree triangulation (Section 3.3; see the module docstring
    for what differs from Theorem 5).

    Parameters
    ----------
    points : (n, 2) array_like
        Distinct finite points, n >= 2.
    separation : int
        Crowding radius of the well-separated tree (>= 1).
    merge : bool
        Merge runs of empty root squares into acute rectangles (Fig. 8(b),
        :mod:`planar.rectangles`): on thin input the row then keeps the side
        proportional to the height (up to ``ROW_CAP`` squares), so the covered
        area stays O(1) times the hull's.  ``False``: at most ``4 n`` equal
        squares and every angle in [36, 80].

    Returns
    -------
    PlanarTriangulation
        ``variant="nonobtuse"``; ``domain`` is the row of root squares;
        ``stats`` holds ``max_angle``, ``area``, ``hull_area``, ``area_ratio``,
        ``m``, ``depth``, ``time``; with merged rectangles also ``rectangles``,
        ``merged_squares`` and ``kept_squares``.

    Raises
    ------
    ValueError, MemoryError
        As :func:`planar.angle_bounded.angle_bounded`.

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
    frame = _ab.Frame(P, "height", row_cap=_rect.ROW_CAP if merge else None)
    def build(Q, fr, proxy):
        return _ab.build_quadtree_triangulation(Q, fr, separation=int(separation), variant="nonobtuse",
                                                merge=bool(merge), proxy=proxy)

    if clusters:
        tri = _clusters.triangulate_with_clusters(P, frame, build)
    else:
        tri = build(P, frame, None)
    with np.errstate(over="ignore"):
        area = frame.m * frame.S * frame.S
    hull = frame.hull_area(P)
    hull_units = frame.hull_area(P, units=True)       # in units of S**2: no overflow
    tri.stats.update({
        "max_angle": max_angle(tri.points, tri.simplices),
        "area": float(area), "hull_area": hull,
        "area_ratio": float(frame.m / hull_units) if hull_units > 0 else float("inf"),
        "time": time.perf_counter() - t0,
    })
    return tri
