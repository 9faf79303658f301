"""Former module path of :mod:`planar.quadtree.clip` (Section 2.1's basic quadtree
triangulation, clipped to the convex hull); kept so that old imports work."""
from .quadtree.clip import ANGLE_TIE, MIN_RELATIVE_WIDTH, NEAR_HULL_ULPS, basic, hull_cells

__all__ = ["basic", "hull_cells", "MIN_RELATIVE_WIDTH"]
