"""ndtree: balanced 2^d-trees, their conforming triangulations and exact EMSTs.

Data conventions (used throughout ``ndtree`` and ``planar``)
-----------------------------------------------------------
A triangulation is two arrays, as in :class:`scipy.spatial.Delaunay`:
``points (N, d) float64`` and ``simplices (M, d+1) intp``.  The first ``n``
rows of ``points`` are the input points, bitwise unchanged; Steiner points
follow.  Simplices are positively oriented.  Derived arrays (``edges``,
``edge_lengths``) are lazy, read-only properties.

A tree is arrays too: leaves as integer anchors ``leaf_anchor (m, d)`` plus
``leaf_level (m,)`` in Morton (Z) order, a *linear* 2^d-tree; leaf ``i`` is the
box ``root_lo + root_size * (leaf_anchor[i] + [0, 1]) / 2**leaf_level[i]``.
Integer coordinates make neighbour tests, balance and vertex identity exact.
"""
from .conforming import triangulate, triangulate_tree
from .tree import build, BALANCE_MODES
from .triangulation import Tree, Triangulation

__all__ = ["build", "triangulate", "triangulate_tree", "Tree", "Triangulation", "BALANCE_MODES"]

try:  # modules written alongside; exported when present
    from .check import check  # noqa: F401
    __all__.append("check")
except ImportError:  # pragma: no cover
    pass
try:
    from .emst import emst, mst_length  # noqa: F401
    __all__ += ["emst", "mst_length"]
except ImportError:  # pragma: no cover
    pass
from .improve import improve  # noqa: E402
__all__.append("improve")
