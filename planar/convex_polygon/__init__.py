"""Convex polygons (Section 4.3): Theorem 9's triangulation with Steiner points only on
the boundary, the exact minimum weight triangulation over boundary Steiner candidates,
and the experiment behind the paper's conjecture.

``triangulate_convex_polygon``
    Theorem 9's construction, step by step as its proof gives it: rotate so that the
    diameter is horizontal, cut the polygon by the vertical lines of Section 3's aligned
    root row (Fig. 4, Fig. 10), connect the crossings by diagonals, then split
    quadtree-style, adding a Steiner point wherever a split line crosses the boundary,
    until each boundary pocket holds at most one corner.
``mwt_boundary_steiner``
    The minimum weight triangulation whose Steiner points are drawn from ``k`` evenly
    spaced candidates inside every edge: an O(N^3) interval dynamic program over the
    augmented cyclic sequence, N = n (k + 1).  ``k = 0`` is the plain polygon MWT.
``conjecture_experiment``
    The comparison the conjecture of Section 4.3 asks for, on generated polygons.

Input polygons (both builders)
------------------------------
``vertices (n, 2)``, n >= 3, in counter-clockwise or clockwise order, forming a
*weakly* convex polygon: every turn goes the same way or is exactly straight.  Straight
("collinear") vertices are kept -- every input vertex is a vertex of the output -- and
behave like boundary Steiner points; the polygon's *corners* are the vertices with a
strict turn.  Rejected with ``ValueError`` naming the offending vertices: turns in both
directions (a reflex vertex), a 180-degree reversal, a boundary that winds around more
than once (a self-intersecting star), all vertices collinear, duplicate vertices.
Turns are decided exactly (:func:`ndtree.predicates.simplex_orientation`).

The result's ``domain`` is :class:`~planar.domain.ConvexPolygon` of the corners; the
output points are the input vertices first (bitwise unchanged, in the input order),
then the Steiner points, all on the boundary (interpolated on their input edge in the
input frame, so within a few ulps of it).

Modules: :mod:`~planar.convex_polygon.polygon` (input validation, boundary
interpolation), :mod:`~planar.convex_polygon.regions` (minimum weight triangulation
of the regions), :mod:`~planar.convex_polygon.theorem9`,
:mod:`~planar.convex_polygon.boundary_mwt` and :mod:`~planar.convex_polygon.conjecture`.
"""
from __future__ import annotations

from .boundary_mwt import mwt_boundary_steiner
from .conjecture import POLYGON_FAMILIES, conjecture_experiment, convex_polygon_sample
from .regions import EXACT_DP_MAX, TEMPLATE_MAX
from .theorem9 import CUT_MERGE_T, MAX_SPLIT_DEPTH, triangulate_convex_polygon

__all__ = ["triangulate_convex_polygon", "mwt_boundary_steiner", "conjecture_experiment",
           "convex_polygon_sample", "POLYGON_FAMILIES"]
