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

:func:`leaf_slots` describes each square's boundary for the per-square
minimum-length triangulation: which of its 4 side midpoints are vertices (the
neighbour across the side is smaller -- with the orthogonal balance condition at
most one extra vertex per side) and where its input point sits, all decided from
integer tree coordinates.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ndtree.tree import _build, floor_level

__all__ = ["Frame", "SquareTree", "build_square_tree", "aligned_frame", "leaf_slots", "SLOT_POS",
           "SLOT_SIDES", "N_SLOTS"]


@dataclass(frozen=True)
class Frame:
    """A rigid motion: frame coordinates ``y = (x - origin) @ R.T``; back ``x = origin + y @ R``."""

    origin: np.ndarray
    R: np.ndarray

    @classmethod
    def identity(cls):
        return cls(np.zeros(2), np.eye(2))

    @property
    def is_identity(self) -> bool:
        return bool(np.all(self.origin == 0) and np.all(self.R == np.eye(2)))

    def to_frame(self, x):
        if self.is_identity:
            return x
        d = np.asarray(x) - self.origin
        R = self.R        # written out: a (k, 2) @ (2, 2) matmul is slow in numpy
        return np.stack([d[..., 0] * R[0, 0] + d[..., 1] * R[0, 1],
                         d[..., 0] * R[1, 0] + d[..., 1] * R[1, 1]], axis=-1)

    def from_frame(self, y):
        if self.is_identity:
            return y
        y = np.asarray(y)
        R, o = self.R, self.origin
        return np.stack([o[0] + (y[..., 0] * R[0, 0] + y[..., 1] * R[1, 0]),
                         o[1] + (y[..., 0] * R[0, 1] + y[..., 1] * R[1, 1])], axis=-1)


def diameter_pair(points: np.ndarray, hull: np.ndarray) -> tuple[int, int]:
    """Indices of a farthest pair of points (the longest segment between input points).

    Rotating calipers, vectorised: the diameter is attained by an antipodal pair,
    and the vertex antipodal to hull edge e starts the first edge whose direction
    turns by pi or more from e's -- a search in the sorted edge angles.  The three
    vertices around it are tried with both ends of e (rounding of the angles only
    shifts the answer by one).  Distances are compared in float64: only near-equal
    diameters could be confused.
    """
    H = points[hull]
    h = len(H)
    c = H.mean(axis=0)
    scale = float(np.abs(H - c).max()) or 1.0
    X = (H - c) / scale
    if h <= 3:
        D = X[:, None, :] - X[None, :, :]
        i, j = divmod(int(np.argmax(np.einsum("ijk,ijk->ij", D, D))), h)
    else:
        t = np.roll(X, -1, axis=0) - X
        ang = np.unwrap(np.arctan2(t[:, 1], t[:, 0]))
        ang2 = np.concatenate([ang, ang + 2 * np.pi])
        j0 = np.searchsorted(ang2, ang + np.pi)            # first edge turned by >= pi
        cand_j = (j0[:, None] + np.array([-1, 0, 1])[None, :]) % h
        ends = np.stack([np.arange(h), (np.arange(h) + 1) % h], axis=1)
        I = np.repeat(ends, 3, axis=1).reshape(h, 2, 3)
        J = np.broadcast_to(cand_j[:, None, :], (h, 2, 3))
        d = X[I] - X[J]
        d2 = np.einsum("...k,...k->...", d, d)
        k = int(np.argmax(d2))
        i, j = int(I.ravel()[k]), int(J.ravel()[k])
    a, b = int(hull[i]), int(hull[j])
    return (a, b) if a < b else (b, a)


def aligned_frame(points: np.ndarray, hull: np.ndarray, turn: float = 0.0) -> Frame:
    """Section 3: rotate so that the diameter is horizontal (origin at its first endpoint).

    ``turn`` (radians) tilts the frame slightly off the diameter: used only to retry
    when the exact frame puts input points within rounding of square sides and corners
    in ways the repair cannot undo (rotated grids); the proof of Theorem 2 "is not
    sensitive to the exact alignment of the quadtree box positions" (Section 3.2).
    """
    a, b = diameter_pair(points, hull)
    u = points[b] - points[a]
    u = u / np.hypot(u[0], u[1])
    if turn:
        c, s = np.cos(turn), np.sin(turn)
        u = np.array([u[0] * c - u[1] * s, u[0] * s + u[1] * c])
    R = np.array([[u[0], u[1]], [-u[1], u[0]]])
    return Frame(points[a].copy(), R)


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
        return self.tree.root_lo

    def row_rectangle(self):
        """Corners (4, 2), counter-clockwise, of the region the leaves cover, in frame coordinates."""
        t = self.tree
        lo = t.root_lo
        hi_x = t.grid_to_float(np.array([1, 0]), 0)[0]
        top = t.grid_to_float(np.array([0, 1]), self.row_level or 0)[1]
        return np.array([[lo[0], lo[1]], [hi_x, lo[1]], [hi_x, top], [lo[0], top]])


def _root_row(P: np.ndarray, n: int):
    """Root square and row level k for frame coordinates P (Section 3, Fig. 4)."""
    lo = P.min(axis=0)
    hi = P.max(axis=0)
    D = float(hi[0] - lo[0])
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
    """The balanced quadtree of Section 2.1 (``aligned=False``: ndtree's root square) or
    Section 3 (``aligned=True``: the aligned root row), truncated at r / n when asked
    (Section 3.1, r the root square's side)."""
    n = len(points)
    if not aligned:
        from ndtree.tree import build
        tree = build(points, truncate=truncate, balance="face")
        return SquareTree(tree, Frame.identity(), points, None, np.arange(tree.n_leaves))
    frame = aligned_frame(points, hull, turn)
    P = frame.to_frame(points)
    lo, D, k = _root_row(P, n)
    forced = [np.stack([np.arange(1 << level, dtype=np.int64), np.zeros(1 << level, dtype=np.int64)], axis=1)
              for level in range(k)]
    tree = _build(P, truncate, "face", root=(lo, D), forced=forced)
    # Points within rounding distance of a square side in the rotated frame are moved
    # onto it (in the frame only; the output keeps the input bitwise): mapped back,
    # such a point would otherwise make a sliver that rounding can invert.
    for _ in range(SNAP_ROUNDS):
        P2 = _snap_to_sides(tree, P, lo, D, k)
        if P2 is None:
            break
        P = P2
        tree = _build(P, truncate, "face", root=(lo, D), forced=forced)
    lvl, anc = tree.leaf_level, tree.leaf_anchor
    row = (lvl >= k) & ((anc[:, 1] >> np.maximum(lvl - k, 0)) == 0)
    if truncate and k > floor_level(n):  # pragma: no cover - k <= floor(log2 n) <= ceil(log2 n)
        raise RuntimeError("internal error: root row below the truncation floor")
    return SquareTree(tree, frame, P, k, np.flatnonzero(row))


#: Rounds of moving near-side points onto square sides in the rotated frame (each
#: round rebuilds the tree; one is almost always enough).
SNAP_ROUNDS = 3
#: "Within rounding": this many ulps of the frame's coordinate magnitude.  A rotation
#: there and back moves a coordinate by a few ulps; 64 leaves room for both.
SNAP_ULPS = 64


def _snap_to_sides(tree, P, lo, D, k):
    """Frame points moved onto the sides of the leaves holding them, where they lie
    within :data:`SNAP_ULPS` ulps of a side but not on it; None when none does.
    The row's top side (never reached by the points) is left alone."""
    pid, leaf, sig, codes, R = tree._incidence
    mag = float(np.max(np.abs(np.concatenate([P.ravel(), lo, lo + D]))))
    delta = SNAP_ULPS * np.spacing(mag)
    lo_l = tree.leaf_lo[leaf]
    hi_l = tree.grid_to_float(tree.leaf_anchor[leaf] + 1, tree.leaf_level[leaf])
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


# ----------------------------------------------------------------------------- square boundaries

# Boundary slots of a square, counter-clockwise from its lowest corner, in eighths of the
# side: corner i, then on side i a point before the midpoint, the midpoint, a point after it.
# Slot 4 i is corner i; 4 i + 2 the midpoint of side i; 4 i + 1 / 4 i + 3 an input point
# strictly between corner and midpoint (positions here are only for ordering).
N_SLOTS = 16
_C = np.array([[0, 0], [8, 0], [8, 8], [0, 8]])
SLOT_POS = np.array([_C[i] + (_C[(i + 1) % 4] - _C[i]) * j // 4 for i in range(4) for j in range(4)])
#: Bitmask of the sides (bit i = side i: bottom, right, top, left) each slot lies on.
SLOT_SIDES = np.array([(1 << i) | ((1 << ((i - 1) % 4)) if j == 0 else 0) for i in range(4) for j in range(4)],
                      dtype=np.int64)


def _side_neighbour_split(st: SquareTree, leaves: np.ndarray) -> np.ndarray:
    """(q, 4) bool: the neighbour across side i has the leaf's size and is split, so
    side i's midpoint is a vertex (orthogonal balance: at most one per side)."""
    t = st.tree
    anc, lvl = t.leaf_anchor[leaves], t.leaf_level[leaves]
    out = np.zeros((len(leaves), 4), dtype=bool)
    steps = np.array([[0, -1], [1, 0], [0, 1], [-1, 0]])
    for level in np.unique(lvl):
        rows = np.flatnonzero(lvl == level)
        sset = t._split_levels[level] if level < len(t._split_levels) else None
        if sset is None or not len(sset):
            continue
        for i, s in enumerate(steps):
            nb = anc[rows] + s
            ok = np.all((nb >= 0) & (nb < (1 << int(level))), axis=1)
            if st.row_level is not None:
                # the row's top side borders the ignored part of the tree
                ok &= (nb[:, 1] >> max(int(level) - st.row_level, 0)) == 0
            hit = np.zeros(len(rows), dtype=bool)
            hit[ok] = sset.contains(nb[ok])
            out[rows, i] = hit
    return out


def leaf_slots(st: SquareTree):
    """Boundary slots and input points of the squares to triangulate.

    Returns
    -------
    mids : (q, 4) bool
        Side midpoints that are vertices.
    inc_pid, inc_row, inc_slot : (k,) int
        Every (input point, square) incidence of the closed squares: the row in
        ``st.leaves``, and the boundary slot the point occupies (0..15), or -1 when it
        lies strictly inside the square.  A point at a corner or midpoint position
        takes that slot (it *is* that vertex).
    """
    t = st.tree
    pid, leaf, sig, codes, R = t._incidence
    if R != 2:  # pragma: no cover - 2-D trees always use resolution 2
        raise RuntimeError("internal error: planar needs template resolution 2")
    row_of_leaf = np.full(t.n_leaves, -1, dtype=np.intp)
    row_of_leaf[st.leaves] = np.arange(len(st.leaves))
    r = row_of_leaf[leaf]
    keep = r >= 0
    pid, r, codes = pid[keep], r[keep], codes[keep]
    mids = _side_neighbour_split(st, st.leaves)
    cx, cy = codes[:, 0], codes[:, 1]
    slot = np.full(len(pid), -1, dtype=np.intp)
    on = (cx == 0) | (cx == 8) | (cy == 0) | (cy == 8)
    # side and position along it, counter-clockwise: bottom (y=0, x up), right (x=8, y up),
    # top (y=8, x down), left (x=0, y down); corners belong to the side they start
    side = np.select([(cy == 0) & (cx < 8), (cx == 8) & (cy < 8), (cy == 8) & (cx > 0), (cx == 0) & (cy > 0)],
                     [0, 1, 2, 3], -1)
    along = np.select([side == 0, side == 1, side == 2, side == 3], [cx, cy, 8 - cx, 8 - cy], 0)
    sub = np.select([along == 0, along < 4, along == 4, along < 8], [0, 1, 2, 3], 0)
    slot[on] = (4 * side + sub)[on]
    return mids, pid, r, slot
