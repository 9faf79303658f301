"""The planar quadtree on top of ndtree's tree (Sections 2.1, 3 and 3.1).

No second quadtree: :func:`build_square_tree` calls ndtree's builder, either with
its own root square (Section 2.1) or with the *aligned root row* of Section 3
(Fig. 4): coordinates rotated so that the longest segment between two input
points (the diameter) is horizontal, a root square of side ``D = x2 - x1`` with
its bottom on ``y = y1``, and the bottom row of its level-k subdivision forced
(every cell above the row is split), k the largest integer with
``D / 2**k > y2 - y1``.  Only the row's squares are triangulated; the rest of the
tree "can be ignored" (Section 3).  We cap k at ``floor(log2 n)`` so that the row
has at most n squares (the bound Section 3.2 asks of its initial squares); the cap
only binds for nearly collinear input, where the paper's k is unbounded, and the
row still holds every point.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ndtree._input import first_duplicate_pair
from ndtree._keys import unique
from ndtree.tree import build, build_tree, floor_level

from .frame import Frame, aligned_frame

__all__ = ["SquareTree", "build_square_tree", "FrameMerges", "grid_float", "FRAME_RESOLUTION_BITS",
           "SNAP_ROUNDS", "SNAP_ULPS"]


@dataclass
class SquareTree:
    """ndtree's tree in the construction frame plus what planar needs of it."""

    tree: object                 # ndtree.Tree, in frame coordinates
    frame: Frame
    frame_points: np.ndarray     # (n, 2) the input in frame coordinates
    row_level: int | None        # k of Section 3 (None: a single root square)
    leaves: np.ndarray           # (q,) the leaves to triangulate (the row's, or all)

    @property
    def root_lo(self):
        """The root square's lowest corner (frame coordinates)."""
        return self.tree.root_lo

    def row_rectangle(self):
        """Corners (4, 2), counter-clockwise, of the region the leaves cover, in frame
        coordinates: the aligned root row of Section 3 (Fig. 4), or the root square."""
        t = self.tree
        lo = t.root_lo
        hi_x = t.grid_to_float(np.array([1, 0]), 0)[0]
        top = t.grid_to_float(np.array([0, 1]), self.row_level or 0)[1]
        return np.array([[lo[0], lo[1]], [hi_x, lo[1]], [hi_x, top], [lo[0], top]])


def _root_row(P: np.ndarray, n: int):
    """Root square and row level k for frame coordinates P (Section 3, Fig. 4)."""
    lo = P.min(axis=0)
    hi = P.max(axis=0)
    # the larger extent: x in the diameter's frame, either axis in the exact frame
    D = float(np.max(hi - lo))
    if not D > 0:
        raise ValueError("all points coincide")
    for _ in range(64):      # round the side up until the float root square holds every point
        if np.all(lo + D >= hi):
            break
        D = float(np.nextafter(D, np.inf))
    k_cap = max(0, int(n).bit_length() - 1)          # floor(log2 n): at most n squares in the row
    k = 0
    while k < k_cap and lo[1] + np.ldexp(D, -(k + 1)) > hi[1]:
        k += 1
    return lo, D, k


def build_square_tree(points: np.ndarray, *, aligned: bool, truncate: bool, hull=None,
                      turn: float = 0.0) -> SquareTree:
    """The balanced quadtree of Section 2.1 or Section 3, truncated at r / n when asked
    (Section 3.1, r the root square's side).

    Parameters
    ----------
    points : (n, 2) float64
        Distinct input points.
    aligned : bool
        False: ndtree's root square (Section 2.1).  True: the aligned root row
        (Section 3, Fig. 4), in the frame of :func:`~planar.quadtree.aligned_frame`.
    truncate : bool
        Stop splitting at r / n (Section 3.1, Theorem 3).
    hull : (h,) int, optional
        The convex hull's vertex indices (needed when ``aligned``).
    turn : float or None
        The frame's tilt, see :func:`~planar.quadtree.aligned_frame`.

    Returns
    -------
    SquareTree

    Raises
    ------
    FrameMerges
        When the rounded rotation maps distinct input points to the same frame point
        (points a few ulps apart: no tree could keep them apart, and a truncated
        floor square would lose one), or when its rounding reaches the smallest
        squares (:func:`_rounding_too_coarse`); the caller then builds in the exact
        frame (``turn=None``), where nothing is rounded and so nothing is snapped.

    References
    ----------
    Eppstein, Section 2.1 (the balanced quadtree), Section 3 (Fig. 4, the aligned
    root row), Section 3.1 (truncation).
    """
    n = len(points)
    if not aligned:
        tree = build(points, truncate=truncate, balance="face")
        return SquareTree(tree, Frame.identity(), points, None, np.arange(tree.n_leaves))
    frame = aligned_frame(points, hull, turn)
    P = frame.to_frame(points)
    lo, D, k = _root_row(P, n)
    forced = [np.stack([np.arange(1 << level, dtype=np.int64), np.zeros(1 << level, dtype=np.int64)], axis=1)
              for level in range(k)]
    tree = build_tree(P, truncate, "face", root=(lo, D), forced=forced)
    # Points within rounding distance of a square side in the rotated frame are moved
    # onto it (in the frame only; the output keeps the input bitwise): mapped back,
    # such a point would otherwise make a sliver that rounding can invert.
    for _ in range(0 if frame.is_identity else SNAP_ROUNDS):
        P2 = _snap_to_sides(tree, P, lo, D, k)
        if P2 is None:
            break
        P = P2
        tree = build_tree(P, truncate, "face", root=(lo, D), forced=forced)
    if not frame.is_identity:
        pair = _merged_pair(tree, P) if truncate else None
        if pair is not None or _rounding_too_coarse(tree, P, lo, D, frame):
            raise FrameMerges(pair)
    lvl, anc = tree.leaf_level, tree.leaf_anchor
    row = (lvl >= k) & ((anc[:, 1] >> np.maximum(lvl - k, 0)) == 0)
    if truncate and k > floor_level(n):  # pragma: no cover - k <= floor(log2 n) <= ceil(log2 n)
        raise RuntimeError("internal error: root row below the truncation floor")
    return SquareTree(tree, frame, P, k, np.flatnonzero(row))


class FrameMerges(ValueError):
    """The rotated frame maps two distinct input points (``args[0]``, a row pair) to
    one frame point, or (``args[0]`` None) does not resolve the squares."""


#: The rotated frame is used only when its rounding stays below this many bits of the
#: root side (:func:`_rounding_too_coarse`; rows rounded by 1e-3 of their side fail
#: the validator's boundary measure, 1e-6 leaves a wide margin).
FRAME_RESOLUTION_BITS = 20

#: Rounds of moving near-side points onto square sides in the rotated frame (each
#: round rebuilds the tree; one is almost always enough).
SNAP_ROUNDS = 3
#: "Within rounding": this many ulps of the frame's coordinate magnitude.  A rotation
#: there and back moves a coordinate by a few ulps; 64 leaves room for both.
SNAP_ULPS = 64


def _merged_pair(tree, P):
    """Two input points at one frame point (rotation or snap merged them), or None.
    Only a truncated tree gets here with them (an untruncated one cannot separate
    them and refuses), and they share a floor leaf: only leaves holding several
    points are searched."""
    pid, leaf = tree.incidence[:2]
    many = np.bincount(leaf, minlength=tree.n_leaves) >= 2
    rows = unique(pid[many[leaf]])
    pair = first_duplicate_pair(P[rows]) if len(rows) > 1 else None
    return None if pair is None else (int(rows[pair[0]]), int(rows[pair[1]]))


def _rounding_too_coarse(tree, P, lo, D, frame) -> bool:
    """Whether the rotated frame's rounding (:data:`SNAP_ULPS` ulps of the output
    coordinates' magnitude, what a rotation there and back may move a point) reaches a
    quarter of the smallest square's side, or ``2**-FRAME_RESOLUTION_BITS`` of the root
    side: the squares and the row's sides are then not resolved in the frame (points
    far from the origin relative to their extent, e.g. an offset of 1e15 on a spacing
    of 1 to 1e4), and only the exact frame keeps the Steiner points on them."""
    mag = float(np.max(np.abs(np.concatenate([P.ravel(), lo, lo + D]))))
    mag += float(np.abs(frame.origin).max())            # output = origin + rotated frame point
    delta = SNAP_ULPS * np.spacing(mag)
    return bool(delta >= min(np.ldexp(D, -int(tree.depth)) / 4, np.ldexp(D, -FRAME_RESOLUTION_BITS)))


def _snap_to_sides(tree, P, lo, D, k):
    """Frame points moved onto the sides of the leaves holding them, where they lie
    within :data:`SNAP_ULPS` ulps of a side but not on it; None when none does.
    The row's top side (never reached by the points) is left alone."""
    pid, leaf, sig, codes, R = tree.incidence
    mag = float(np.max(np.abs(np.concatenate([P.ravel(), lo, lo + D]))))
    delta = SNAP_ULPS * np.spacing(mag)
    a, lv = np.take(tree.leaf_anchor, leaf, axis=0), np.take(tree.leaf_level, leaf)
    lo_l = grid_float(tree, a, lv)
    hi_l = grid_float(tree, a + 1, lv)
    top = lo[1] + np.ldexp(D, -k)
    x = P[pid]
    out = P.copy()
    moved = False
    for axis in range(2):
        d_lo = x[:, axis] - lo_l[:, axis]
        d_hi = hi_l[:, axis] - x[:, axis]
        near_lo = (d_lo > 0) & (d_lo <= delta)
        near_hi = (d_hi > 0) & (d_hi <= delta) & ~near_lo
        if axis == 1:
            near_hi &= hi_l[:, 1] < top
        for near, target in ((near_lo, lo_l[:, axis]), (near_hi, hi_l[:, axis])):
            if near.any():
                out[pid[near], axis] = target[near]
                moved = True
    return out if moved else None


def grid_float(tree, anchor, level, out=None):
    """``tree.grid_to_float(anchor, level)``, bitwise, as a product.

    ``ldexp(a, -l)`` is the exact product ``a * 2**-l``, so multiplying by
    ``2**-l`` gives the same values with cheaper arithmetic.

    Parameters
    ----------
    tree : ndtree.Tree
        The tree whose grid is meant.
    anchor : (k, 2) int
        Integer grid positions.
    level : (k,) int
        Their levels.
    out : (k, 2) float64, optional
        Write there.

    Returns
    -------
    (k, 2) float64
        The coordinates (``out`` when given).
    """
    if out is None:
        out = np.empty(anchor.shape, dtype=np.float64)
    np.multiply(anchor, np.ldexp(1.0, -np.asarray(level))[:, None], out=out)
    out *= tree.root_size
    out += tree.root_lo                   # root_lo + root_size * frac, as grid_to_float
    return out
