"""Former module path of :mod:`planar.quadtree.flips` (Lawson flips inside truncated
squares, Theorem 3); kept so that old imports work."""
from .quadtree.flips import delaunay_flips, incircle

__all__ = ["delaunay_flips", "incircle"]
