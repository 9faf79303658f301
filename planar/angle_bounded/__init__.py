"""The angle-bounded quadtree triangulation (Section 3.2, Theorem 4; after Bern,
Eppstein and Gilbert's no-small-angle quadtree).

Construction, step by step (each step is vectorised over points, cells or tiles):

1. *Root squares* (Section 3.2, "choose a root square or collection of root
   squares"; :class:`~planar.angle_bounded.frame.Frame`): the coordinate frame is
   rotated so its first axis follows the long diagonal (the diameter) of the
   input; a single row of ``m <= n`` equal squares of side ``S`` is laid along it,
   with ``S`` at least twice the points' height across the diagonal and at least
   the diagonal's length over ``n - 1`` (so at most ``n`` squares), and with a
   margin of ``S / 4`` around the points (the hull is well separated from the
   outside of the initial squares).
2. *Well separation* (BEG; :mod:`~planar.angle_bounded.tree`): a cell holding a
   point is split while any other point lies in the ``3 x 3`` block of same-size
   cells around it (``R = 1``), or while its ``3 x 3`` block leaves the row; then
   while the point's *warp support* (step 5) meets another point's.  A point's
   support is the Chebyshev ball around its vertex of radius ``d / GRADIENT``
   (``d`` the vertex's distance to the point, ``GRADIENT = REACH = 0.13``, at most
   one square; :func:`~planar.angle_bounded.supports.warp_candidates`), so a point
   close to a tile vertex needs little room; of two overlapping supports the
   larger one's point moves down a level
   (:func:`~planar.angle_bounded.supports.support_conflicts`), and once all are
   disjoint they grow into the room left, up to a square
   (:func:`~planar.angle_bounded.supports.expand_supports`).  The fixed *gap* rule
   (every other point ``2 (1 + REACH) = 2.26`` squares away, :func:`gap_for`) is
   available as ``separated_tree(gap=...)``; the adaptive supports need fewer
   leaves for the same worst slope.
3. *Strengthened balance* (Section 3.2, first bullet): leaves touching at a side
   or a corner differ by at most one level; the split sets are closed under this
   rule by the bottom-up ripple of :mod:`ndtree.tree` (rebuilt here for a row of
   roots from sorted packed cell keys per level).  Then BEG's requirement that
   a point's square be surrounded by empty squares of the *same* size: if a cell of the ``3 x 3``
   block around a point's square was split (by balance), the point's square is
   split too, and balance is restored again, until nothing changes.
4. *Tiles* (Fig. 6; :mod:`~planar.angle_bounded.mesh`): every empty square is
   replaced by a tile from :mod:`planar.angle_bounded.tiles`, chosen by the sizes of its
   neighbours through its corners: a corner is *fine* when a smaller leaf touches
   it.  Every side carries its midpoint and a quarter point next to each fine
   corner, so both sides of a square corner start with segments of equal length
   (the reason is in :mod:`planar.angle_bounded.tiles`: with unequal first segments no
   triangulation keeps all angles in :data:`ANGLE_BOUNDS`).  Sides are shared
   consistently because the subdivision of a segment depends only on its end
   points.
5. *Warping* (Section 3.2, last bullet; :mod:`~planar.angle_bounded.warping`):
   each point's square is split once more, the vertex of the half-size tile
   holding the point that is nearest in Chebyshev distance (within ``REACH``
   squares) is moved onto it, and the tile vertices around it follow a
   tent-shaped displacement over the point's support (step 2), so no two vertices
   move apart by more than ``GRADIENT`` times their distance.  Supports of
   different points are disjoint (step 2), so every vertex moves for at most one
   point.
6. *Local optimisation* (not in the paper; :mod:`~planar.angle_bounded.optimise`):
   the warp alone leaves some angles outside :data:`ANGLE_BOUNDS` (``[36, 80]``);
   a vectorised pattern search (:func:`improve_angles`) moves the Steiner vertices
   inside the points' 3 x 3 blocks until every angle is back inside: first the
   vertices of the violating triangles alone, their neighbours only where the
   count stops falling or once fewer than 1/64 of them are left
   (``stats["improve_rounds"]`` counts the rounds; the cap is 200).  It only ever
   improves the worst angle of a star, so it cannot invert a triangle; where it
   cannot reach the bounds it stops and ``stats["unrepaired"]`` counts the
   triangles left outside.
7. *Rounding* (not in the paper; :mod:`~planar.angle_bounded.rounding`): rotating
   the Steiner points to output coordinates rounds them, which matters where
   tiles are only a few hundred ulps of the largest coordinate across (pairs
   1e-12 apart, deep trees far from the origin): there the triangles of the
   deepest leaves are checked in output coordinates and the local optimisation
   runs once more on the violating ones
   (:func:`~planar.angle_bounded.rounding.repair_rounding`,
   ``stats["rounding_violations"]`` and ``stats["rounding_unrepaired"]``).

Leaves, mesh keys and the points of step 5 are processed in Z order (leaves by
their lowest corner, tile boundary vertices by interleaved-bit keys), so sorts
see long runs and lookups and gathers stay local; listing each leaf's own grid
vertices (those of its half-open square) leaf by leaf even gives them sorted,
so the tile mesh needs no sort of its vertex keys (:func:`tile_mesh`).

Limits: pairs needing more than ``MAX_LEVEL_BITS - ceil(log2 m)`` levels raise
ValueError -- ``log2 (M / S)`` instead of ``log2 m`` when the largest coordinate
``M`` is more squares than the row is long (input far from the origin: the
output's rounding is relative to ``M``).  Steiner points: O(n + k) as in
Theorem 4, with a large constant: a config-0 tile cannot have fewer than its 4
interior vertices (each square corner needs its own apex, :mod:`planar.angle_bounded.tiles`),
so the constant is set by the leaves: a point's vertex must be within
``GRADIENT`` of its support's radius, and the tiles around it graded from there.
The cost follows the output size and the fresh memory it touches (first-touch
page faults), so the pipeline reuses cache-sized pieces and avoids numpy's
buffered ``np.take(..., out=)`` (``mode="clip"``).  Measurements: docs/benchmarks.md.

Output: ``points[:n]`` are the input (bitwise), Steiner points follow; the domain
is the row of root squares (a rectangle in the rotated frame, a
:class:`~planar.domain.ConvexPolygon` in input coordinates).

Modules: :mod:`~planar.angle_bounded.frame` (root squares, constants),
:mod:`~planar.angle_bounded.supports` (warp supports), :mod:`~planar.angle_bounded.cells`
(cell sets), :mod:`~planar.angle_bounded.tree` (steps 2-3),
:mod:`~planar.angle_bounded.mesh` (step 4), :mod:`~planar.angle_bounded.warping`
(step 5), :mod:`~planar.angle_bounded.optimise` (step 6),
:mod:`~planar.angle_bounded.rounding` (step 7), :mod:`~planar.angle_bounded.assembly`
(the builders).
"""
from __future__ import annotations

from .assembly import angle_bounded, assemble, build_quadtree_triangulation
from .frame import (ANGLE_BOUNDS, GRADIENT, MAX_LEVEL_BITS, PROXY_BLOCK, REACH, SEPARATION, UNIFORM, Frame,
                    gap_for)
from .mesh import Mesh, corner_bits, tile_mesh
from .optimise import improve_angles
from .rounding import CERTIFY_BITS, ROUNDING_BITS, TEMPLATE_MAX_ANGLE
from .supports import warp_candidates
from .tree import SeparatedTree, separated_tree
from .warping import warp

__all__ = ["angle_bounded", "build_quadtree_triangulation", "Frame", "separated_tree", "corner_bits",
           "tile_mesh", "warp", "improve_angles", "gap_for", "SEPARATION", "REACH", "ANGLE_BOUNDS",
           "GRADIENT", "MAX_LEVEL_BITS", "PROXY_BLOCK", "UNIFORM", "CERTIFY_BITS", "ROUNDING_BITS",
           "TEMPLATE_MAX_ANGLE", "Mesh", "SeparatedTree", "assemble", "warp_candidates"]
