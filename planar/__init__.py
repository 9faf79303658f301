"""planar: the 2-D quadtree triangulations of Eppstein's "Approximating the Minimum
Weight Steiner Triangulation", its baselines, constructions and experiments.

Data conventions are ndtree's (see :mod:`ndtree`): ``points (N, 2) float64`` with
the input first and bitwise unchanged, ``simplices (M, 3) intp`` counter-clockwise.
Every builder returns a :class:`PlanarTriangulation`; :func:`check` (ndtree's
validator) checks it against the region it claims to cover (``tri.domain``).
"""
from ndtree.check import check, assert_valid, defect_codes

from .domain import ConvexPolygon, convex_hull_ccw
from .result import PlanarTriangulation, triangle_angles

__all__ = ["check", "assert_valid", "defect_codes", "ConvexPolygon", "convex_hull_ccw",
           "PlanarTriangulation", "triangle_angles"]

# --- quadtree variants (Sections 2-3, Theorems 3-5)
# --- baselines (Delaunay, greedy, exact polygon MWT, ring heuristic)
# --- convex polygons (Theorem 9)
