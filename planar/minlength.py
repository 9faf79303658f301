"""Former module path of :mod:`planar.quadtree.minlength` (minimum-length
triangulations of the points of one quadtree square, Section 2.1); kept so that old
imports work."""
from .quadtree.minlength import (SQUARE_CORNERS, empty_square_table, exhaustive_min_length,
                                 min_length_square_point, min_length_triangulations, square_cycle,
                                 square_point_candidates)

__all__ = ["min_length_triangulations", "empty_square_table", "square_cycle", "exhaustive_min_length",
           "SQUARE_CORNERS"]
