"""Former module path of :mod:`planar.quadtree.squares` (triangulating the squares of
the planar quadtree, Sections 2.1 and 3.1); kept so that old imports work."""
from .quadtree.lemma1 import square_lemma1_ratio as lemma1_ratio
from .quadtree.squares import (CHUNK, FRAME_ROUNDTRIP_ULPS, SquareMesh, rounding_margin, triangulate_multi,
                               triangulate_squares)

#: Former name of :data:`planar.quadtree.squares.FRAME_ROUNDTRIP_ULPS`.
ROUNDING_ULPS = FRAME_ROUNDTRIP_ULPS

__all__ = ["SquareMesh", "triangulate_squares", "triangulate_multi", "lemma1_ratio"]
