"""Output-size estimates, checked before anything large is built.

The tree is small next to its triangulation: a leaf of a d-dimensional tree holds
at least ``d!`` simplices (below), so the simplices grow like ``2**d d!`` even for
two points, and the leaf templates and face tables grow like ``3**d``.  Each
heavy entry point therefore estimates its output from what it knows cheaply (the
number of points, then the tree), compares the bytes with a limit (by default the
memory available) and refuses with a ``ValueError`` that states both, before the
templates or the simplices exist.  ``max_bytes=`` overrides the limit.

Per-leaf lower bound (the rule of :mod:`ndtree.templates`, by induction on the face
dimension k): an edge gets at least one simplex; a split k-face gets ``2**k``
children of at least ``k!`` each; a pulled one is coned over ``k`` facets of at
least ``(k-1)!`` each, ``k!`` in all; one coned from a point or centre is coned
over all ``2k`` facets, at least ``2 k!``.  So every leaf has at least ``d!``
simplices and a leaf with an input point in its interior at least ``2 d!``.  With
few split faces the bound is nearly exact (d = 8, two points: 10,402,560 bounded,
10,404,576 built); split faces and Steiner centres add more (built over bound,
60-300 points: 1.3-1.4 in d = 2, 1.8-2.3 in d = 3, 1.9-3.5 in d = 4).  A refusal
is therefore never premature, and a job that passes may still need a few times
the bound.
"""
from __future__ import annotations

import math

import numpy as np

from . import _memory

__all__ = ["OutputTooLarge", "limit", "refuse", "simplex_bytes", "prior_leaves", "table_bytes", "check_before_tree",
           "check_tree", "check_leaves", "check_planar_mesh"]


def limit(max_bytes=None):
    """The byte limit of a job: ``max_bytes``, or (None) the memory available
    (``MemAvailable``, see :func:`ndtree._memory.available_bytes`); None when
    neither is known (no check)."""
    if max_bytes is None:
        return _memory.available_bytes()
    if isinstance(max_bytes, (bool, np.bool_)) or not isinstance(max_bytes, (int, float, np.integer, np.floating)) \
            or not max_bytes > 0:
        raise ValueError(f"max_bytes must be a positive number of bytes or None, got {max_bytes!r}")
    return max_bytes


class OutputTooLarge(ValueError, MemoryError):
    """A job refused before it starts: its estimated output exceeds the byte limit.

    A ``ValueError`` (the request cannot be met as given; ``max_bytes=`` changes it)
    and a ``MemoryError`` (callers that report memory shortage catch it too)."""


def refuse(need, what, max_bytes=None):
    """Raise :class:`OutputTooLarge` when ``need`` bytes (a Python number, may be huge)
    exceed the limit of :func:`limit` (``max_bytes``, or the memory available)."""
    cap = limit(max_bytes)
    if cap is None or need <= cap:
        return
    have = (f"max_bytes={max_bytes!r} allows {cap / 2 ** 30:.3g} GiB" if max_bytes is not None
            else f"{cap / 2 ** 30:.3g} GiB are available (MemAvailable)")
    raise OutputTooLarge(f"{what} needs about {float(need):.3g} bytes ({float(need) / 2 ** 30:.3g} GiB); "
                         f"{have}; pass max_bytes= (bytes) to allow more")


def simplex_bytes(d: int) -> int:
    """Bytes per output simplex: its ``d + 1`` int64 vertex ids and its int64 leaf."""
    return 8 * (d + 2)


def table_bytes(d: int) -> int:
    """The face tables of the templates: per pair of faces of the leaf box
    (dimensions 1 .. d-1, ``3**d - 2**d - 1`` of them) and axis, a few booleans
    (the incidence of neighbour offsets and faces, and the containment of faces in
    faces, each built from three such arrays)."""
    f = 3 ** d - 2 ** d - 1
    return 4 * f * f * d


def prior_leaves(n: int, d: int, truncate: bool) -> int:
    """Fewest leaves any tree of ``n >= 2`` distinct points has: the root is split (it
    holds two points), each split adds ``2**d - 1`` leaves, and without truncation
    every leaf's closed box holds at most one point (Section 2.1), so there are at
    least ``n`` leaves."""
    k = (1 << d) - 1
    splits = 1 if truncate else max(1, -(-(n - 1) // k))
    return 1 + k * splits


def check_before_tree(n: int, d: int, truncate: bool, max_bytes=None, what="ndtree.triangulate"):
    """Refuse from ``n`` and ``d`` alone: at least :func:`prior_leaves` leaves of at
    least ``d!`` simplices each, plus the template tables."""
    m = prior_leaves(n, d, truncate)
    simp = m * math.factorial(d)
    refuse(simp * simplex_bytes(d) + table_bytes(d),
           f"{what} (d={d}, n={n}): the output, at least {m} leaves x {d}! simplices = {simp:.3g} simplices,",
           max_bytes)


def tree_simplex_bound(tree) -> int:
    """Lower bound on the simplices of ``tree``'s triangulation: ``d!`` per leaf and
    ``d!`` more per leaf with an input point strictly inside (module docstring)."""
    d = tree.dim
    pid, leaf, sig, codes, R = tree.incidence
    inside = np.all((codes > 0) & (codes < (2 << R)), axis=1) if len(codes) else np.zeros(0, bool)
    pointed = len(np.unique(leaf[inside])) if inside.any() else 0
    return (int(tree.n_leaves) + pointed) * math.factorial(d)


def check_tree(tree, max_bytes=None, what="ndtree.triangulate"):
    """Refuse a built tree whose triangulation would not fit, before its templates."""
    d = tree.dim
    simp = tree_simplex_bound(tree)
    refuse(simp * simplex_bytes(d) + table_bytes(d),
           f"{what} (d={d}, {tree.n_leaves} leaves): the output, at least {simp:.3g} simplices,", max_bytes)


def check_leaves(n_split: int, d: int, max_bytes=None, what="ndtree.build"):
    """Refuse a tree of ``n_split`` split cells before its leaves are made: each split
    cell has ``2**d`` children, stored as ``d`` int64 anchors, a level and a key."""
    m = 1 + ((1 << d) - 1) * int(n_split)
    refuse(m * 8 * (d + 2), f"{what} (d={d}): the tree, at least {m:.3g} leaves,", max_bytes)


#: Triangles per input point of planar's angle-bounded and nonobtuse meshes (~250
#: Steiner points per point, the tiles of Section 3.2): measured 509-515 on 3000
#: uniform or Gaussian points, 552-605 on clustered and collinear ones; the
#: estimate takes the low end, so a refusal is never premature.
PLANAR_TRIANGLES_PER_POINT = 500

#: Peak bytes per triangle of those meshes (the figure :func:`planar.angle_bounded.tile_mesh`
#: checks once the tree is known: 51-52 measured at 10^5 points, with a margin).
PLANAR_BYTES_PER_TRIANGLE = 56


def check_planar_mesh(n: int, what: str, max_bytes=None):
    """Refuse an angle-bounded or nonobtuse mesh of ``n`` points before any work: about
    :data:`PLANAR_TRIANGLES_PER_POINT` triangles per point of
    :data:`PLANAR_BYTES_PER_TRIANGLE` bytes each."""
    tris = PLANAR_TRIANGLES_PER_POINT * int(n)
    refuse(tris * PLANAR_BYTES_PER_TRIANGLE,
           f"{what} (n={n}): the mesh, about {PLANAR_TRIANGLES_PER_POINT} triangles per point = {tris:.3g} "
           f"triangles,", max_bytes)
