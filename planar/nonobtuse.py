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
  ``stats["max_angle"]`` records the largest angle, exactly (the triangles that
  are copies of their templates, or warped ones the builder measured below the
  templates' 75.41 degrees, are measured only if the rest stays below that,
  :func:`max_angle`), and tests assert it is below 90.
* *The cluster shortcut* (Figs. 7, 8(a); ``clusters=True``, the default; see
  below): tight, isolated groups of points are bridged to their own small
  trees with a constant number of acute triangles each.

Measured
--------
Over the tests/datasets catalogue at n = 1000: max angle <= 80.0 degrees (min
>= 36.0) on every dataset except the two with clusters -- ``tiny_separation``
(pairs 1e-12 apart: the cluster shortcut, below; with ``clusters=False`` [36.02,
79.999], after the rounding repair of :mod:`planar.angle_bounded`) and
``mixed_scales`` (one cluster of 500 points 1e-7 across, shortcut once: angles
in [0.17, 89.92], 266 Steiner points per point against 275) -- and
``collinear`` (nearly collinear: 1012 rectangles, angles in [0.007, 89.9968],
area ratio 8.6e9 instead of 2.2e12); 212 to 550
Steiner points per input point; with pairs 1e-12 apart 1464 (455 of the 500
pairs bridged, angles in [0.0014, 89.99932]; 5049 with ``clusters=False``).
Planted pairs among 1000 uniform points cost 1812 to 2678 Steiner points each
for gaps of 1e-8 to 1e-11 (6050 to 8951 without the shortcut).  Uniform points:
254.9 per point at 10^4 and 252.0 at 10^5 (with the fixed warp gap
before: 311.4 and 311.1), 5.0e7 triangles; wall time best of 3 at 10^5 8.39-8.97 s
in four runs, and 2.6 GB (session 12; see :mod:`planar.angle_bounded`, the same
pipeline, 7.9-8.9 s; the test that no cluster exists adds 0.1 s (the cluster
search's spanning tree, 0.3 s, runs only where it fails), the certificate 0.05 s
and ``stats["max_angle"]`` 0.3 s, over the 7% of the triangles it does not certify).

Differences from the paper (stated plainly)
-------------------------------------------
* **Our own connection to clusters** (Figs. 7, 8(a); :mod:`planar.clusters`,
  :mod:`planar.cluster_bridge`), not the paper's mirrored copies, whose
  arrangement the text does not pin down.  A cluster (two or more points, of
  any number, whose extent is at most 2^-15 of their distance to the rest;
  found from the minimum spanning tree) is replaced by a proxy point; the
  proxy's square moves rigidly onto it (the "local rearrangement"), so its star
  is the exact corner star of four tiles, whose link lies on the eight rays at
  multiples of 45 degrees.  The star's centre becomes a regular
  octagon facing those rays: each edge and the vertex it faces make a thin
  isosceles triangle, acute for any scale gap.  An annulus template, and
  4 x 4 blocks of tiles bridged again, lead down to a square 8 extents across
  that holds the cluster's own tree.  So a cluster costs O(1) Steiner points
  whatever its gap -- 1800 to 2700 for a pair, against ~950 more per decade of
  gap without the shortcut -- and the count is O(n) as in Theorem 5, as far as
  float64 reaches.  The price: the thin triangles' angles come within
  ``0.83 ratio`` radians of 90 degrees (ratio >= 2^-16: above 89.9993
  degrees), so with clusters the angle range is (0, 90).  ``clusters=False``
  restores the ring-by-ring separation (O(n + sum of log(1 / gap)) Steiner
  points, angles in [36, 80]).
* **float64 limits the shortcut.**  A thin triangle's margin must exceed the
  rounding of its vertices (:func:`planar.cluster_bridge.max_ratio_error`), so
  the thinnest bridge allowed grows as squares shrink, and a cluster's own tree
  gets the depth that float64 leaves below its square.  Clusters that do not
  fit are *dissolved* into the ordinary tree (``stats["clusters_dissolved"]``):
  on the catalogue's pairs 1e-12 apart, 52 of 500.  A cluster inside a cluster
  needs two gaps of 2^15 or more plus its own tree's levels out of float64's 45
  bits, so the inner one is usually dissolved (tests/test_clusters.py has such a
  case).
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

from ndtree import _budget, _threads
from ndtree._input import as_points

from . import angle_bounded as _ab
from . import clusters as _clusters
from . import rectangles as _rect
from .result import _pow2_scale

__all__ = ["nonobtuse", "max_angle"]


def max_angle(points, tris, chunk=1 << 15, *, certified=None):
    """The largest angle (degrees) of triangles ``points[tris]``, from the same
    scaled coordinate differences as :func:`planar.result.triangle_angles` (a
    power of two, exact): the smallest cosine ``a . b / (|a| |b|)`` over all corners, one
    ``arccos`` at the end (no (T, 3) angle table; agrees with ``atan2`` to ~1e-12
    degrees).  Each edge's difference and squared length is computed once and
    shared by its two corners (bitwise the same cosines: ``u - v == -(v - u)`` in
    IEEE arithmetic), in cache-sized chunks, each corner's coordinates in one
    gather of rows (no scaled copy of the points).

    ``certified = (mask, bound)`` (optional): the triangles of ``mask`` have no
    angle above ``bound`` (the builder's template copies and the warped
    triangles it measured below the templates' largest angle,
    :func:`planar.angle_bounded._template_certificate`); only the others are
    measured, and all of them if their largest angle does not exceed ``bound``,
    so the result is the exact maximum either way."""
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
    scale = _pow2_scale(P)                   # a power of two: dividing is exact
    rows = None
    if skip is not None:
        # the rows measured (7% of them at 10^5 uniform points), listed first in
        # pieces on threads, then gathered chunk by chunk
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
            c = -(ex[k] * ex[kp] + ey[k] * ey[kp]) / np.sqrt(ll[k] * ll[kp])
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
    clusters : bool
        Shortcut tight, isolated groups of points (Figs. 7, 8(a),
        :mod:`planar.clusters`) with a constant number of triangles each,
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
