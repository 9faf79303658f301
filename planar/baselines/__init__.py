"""Baselines the quadtree triangulations are measured against: the classical
triangulations of the input points without Steiner points.

* :func:`delaunay` -- the Delaunay triangulation (scipy's Qhull), with the points
  Qhull drops in near-degenerate input put back exactly;
* :func:`greedy` -- the greedy triangulation: shortest non-crossing edges first;
* :func:`mwt_polygon` -- the exact minimum weight triangulation of a simple polygon
  by the O(n^3) dynamic program of Gilbert (1979) and Klincsek (1980);
* :func:`ring` -- the ring heuristic for convex polygons.

All return a :class:`~planar.result.PlanarTriangulation` whose ``domain`` is the
region it covers (the convex hull, or the polygon), so :func:`ndtree.check` can
judge it.  Nothing here uses a tolerance to decide topology: orientations,
in-circle tests and segment crossings are decided exactly (a floating-point
filter with Shewchuk's error bounds, and exact integer arithmetic where the
filter cannot decide; see :class:`~planar.baselines.predicates.ExactPredicates`).

Conventions: inputs are checked by :func:`ndtree._input.as_points` and never
modified; ``points[:n]`` of every result are the input rows, bitwise.

Modules: :mod:`~planar.baselines.predicates` (exact predicates on point indices),
:mod:`~planar.baselines.grids` (segment and point grids),
:mod:`~planar.baselines.common` (input checks, adjacency, stats),
:mod:`~planar.baselines.delaunay_exact`, :mod:`~planar.baselines.greedy_edges`,
:mod:`~planar.baselines.polygon_mwt` and :mod:`~planar.baselines.ring_heuristic`.
"""
from __future__ import annotations

from .common import triangle_neighbours
from .delaunay_exact import TriangleMesh, delaunay, illegal_edges
from .greedy_edges import greedy
from .polygon_mwt import SimplePolygon, mwt_polygon
from .predicates import ExactPredicates, segments_meet
from .ring_heuristic import ring

__all__ = ["delaunay", "greedy", "mwt_polygon", "ring", "SimplePolygon"]
