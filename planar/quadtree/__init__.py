"""The 2-D quadtree construction of Sections 2-3, by task.

=================  ==============================================================
module             contents
=================  ==============================================================
``frame``          Section 3's rotation: the diameter (exact rotating calipers)
                   made horizontal (:class:`Frame`, :func:`aligned_frame`).
``square_tree``    ndtree's tree as the planar quadtree: Section 2.1's root square
                   or Section 3's aligned root row (Fig. 4), truncated at r / n
                   for Theorem 3 (:func:`build_square_tree`).
``vertices``       the squares' boundaries: grid vertex ids, side midpoints,
                   where the input points sit (:func:`square_vertices`).
``minlength``      per-square minimum-length triangulations (Section 2.1): the
                   dynamic program, the empty-square tables, the closed form.
``squares``        triangulating the squares (:class:`SquareMesh`).
``lemma1``         Lemma 1's ratio (Section 2.3).
``shared``         the hull and vertex helpers the builders share.
``clip``           Section 2.1's basic variant: the quadtree clipped to the hull.
``flips``          Lawson flips inside truncated squares (Theorem 3).
``repair``         flipping away triangles the rotated frame's rounding inverted.
``aligned``        Section 3's aligned and Theorem 3's truncated builders.
=================  ==============================================================

This package keeps the names of the former module ``planar.quadtree``.
"""
from .frame import Frame, aligned_frame, diameter_pair
from .square_tree import (FRAME_RESOLUTION_BITS, SNAP_ROUNDS, SNAP_ULPS, FrameMerges, SquareTree,
                          build_square_tree, grid_float)
from .vertices import (MORTON_DEPTH, N_SLOTS, SLOT_POS, SLOT_SIDES, GridVertices, incidence_slots, leaf_slots,
                       square_vertices)

__all__ = ["Frame", "SquareTree", "build_square_tree", "aligned_frame", "leaf_slots", "incidence_slots",
           "square_vertices", "GridVertices", "SLOT_POS", "SLOT_SIDES", "N_SLOTS", "MORTON_DEPTH"]
