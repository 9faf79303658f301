"""Former module path of :mod:`planar.quadtree.repair` (flipping away triangles that
rounding inverted when mapping back from Section 3's rotated frame); kept so that old
imports work."""
from .quadtree.repair import repair_inverted, steiner_near_inputs

__all__ = ["repair_inverted", "steiner_near_inputs"]
