"""The nonobtuse quadtree triangulation (Section 3.3, Theorem 5) -- what is built, and
how it differs from the paper.

Modules: :mod:`~planar.nonobtuse.build` (:func:`nonobtuse`, :func:`max_angle`),
:mod:`~planar.nonobtuse.clusters` (finding clusters, the shortcut),
:mod:`~planar.nonobtuse.bridge` (the connection across a scale gap, and
:func:`~planar.nonobtuse.bridge.cluster_tile`), :mod:`~planar.nonobtuse.chains`
(chains of bridges) and :mod:`~planar.nonobtuse.templates` (their fixed pieces).
The merged rectangles are :mod:`planar.angle_bounded.rectangles`, the tiles :mod:`planar.angle_bounded.tiles`
(shared with :mod:`planar.angle_bounded`).

What is built
-------------
* *Root squares* (Section 3.3, "we can do better in this problem"): the row of
  squares along the long diagonal has side proportional to the points' height
  across the diagonal -- 4/3 of it, an eighth of a square of margin above and
  below (the tree refines a few levels more near the row's edges) -- not
  expanded to at most n squares as in Section 3.2, so the covered area is a
  constant times ``diameter x height``.
* *Merged rectangles* (Fig. 8(b), :mod:`planar.angle_bounded.rectangles`; ``merge=True``, the
  default): each square holding a point and two empty squares on either side are
  kept, longer runs of empty squares become rectangles with 16 acute triangles
  and 7 Steiner points each, so thin input keeps the side proportional to its
  height with O(n) Steiner points (``merge=False`` uses ``4 n`` equal squares,
  ``diameter / (4 n)`` high, whatever the height); the row is capped at
  ``ROW_CAP = 2^20`` squares, the float64 margin of the rectangles' near-right
  angles.  The rectangles' triangles are acute with small angles (largest
  ``90 - 14.3 / w`` degrees for a rectangle ``w`` squares long, at most
  89.9965), so with rectangles the angle range is (0, 90); input whose row needs
  no merging (fat input) gets the same output as with ``merge=False``, bit for
  bit.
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

Differences from the paper (stated plainly)
-------------------------------------------
* **Our own connection to clusters** (Figs. 7, 8(a); :mod:`planar.nonobtuse.clusters`,
  :mod:`planar.nonobtuse.bridge`), not the paper's mirrored copies, whose
  arrangement the text does not pin down.  A cluster (two or more points, of
  any number, whose extent is at most 2^-15 of their distance to the rest,
  :data:`~planar.nonobtuse.clusters.ISOLATION`; found from the minimum spanning
  tree) is replaced by a proxy point; the
  proxy's square moves rigidly onto it (the "local rearrangement"), so its star
  is the exact corner star of four tiles, whose link lies on the eight rays at
  multiples of 45 degrees.  The star's centre becomes a regular
  octagon facing those rays: each edge and the vertex it faces make a thin
  isosceles triangle, acute for any scale gap.  An annulus template, and
  4 x 4 blocks of tiles bridged again, lead down to a square 8 extents across
  that holds the cluster's own tree.  So a cluster costs O(1) Steiner points
  whatever its gap, where the ring-by-ring separation costs a ring of squares
  per level of the gap, and the count is O(n) as in Theorem 5, as far as
  float64 reaches.  The price: the thin triangles' angles come within
  ``0.83 ratio`` radians of 90 degrees (ratio >= 2^-16: above 89.9993
  degrees), so with clusters the angle range is (0, 90).  ``clusters=False``
  restores the ring-by-ring separation (O(n + sum of log(1 / gap)) Steiner
  points, angles in [36, 80]).
* **float64 limits the shortcut.**  A thin triangle's margin must exceed the
  rounding of its vertices (:func:`planar.nonobtuse.bridge.max_ratio_error`), so
  the thinnest bridge allowed grows as squares shrink, and a cluster's own tree
  gets the depth that float64 leaves below its square.  Clusters that do not
  fit are *dissolved* into the ordinary tree (``stats["clusters_dissolved"]``).
  A cluster inside a cluster needs two gaps of 2^15 or more plus its own tree's
  levels out of float64's 45 bits, so the inner one is usually dissolved
  (tests/test_clusters.py has such a case).
* **Two strips, not three** (Fig. 8(b)): our tiles carry one point (the
  midpoint) on a side, the paper's two, so a rectangle splits into two narrow
  rectangles; each gets its long sides' midpoints and two interior points, as
  in the paper (the interior points sit almost above the long side's midpoint,
  which makes every triangle acute whatever the width, :mod:`planar.angle_bounded.rectangles`).
"""
from .build import max_angle, nonobtuse

__all__ = ["nonobtuse", "max_angle"]
