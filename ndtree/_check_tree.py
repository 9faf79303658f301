"""The validator's check of a linear 2^d-tree (:func:`check_tree`): shapes, ranges,
duplicate and nested leaves, exact cover of the root, and 2:1 balance, on sorted
Morton keys where they fit in 64 bits and on exact row hashes otherwise."""
from __future__ import annotations

import itertools
import math

import numpy as np

from ._check_report import MAX_REPORTED, add_defect
from ._check_rows import RowIndex, group_rows, members, axis_mask, morton_fits, morton_keys

#: Deepest tree level accepted: anchors are int64 and must satisfy 0 <= a < 2**level.
MAX_TREE_LEVEL = 62

#: Rows of query arrays handled at once by the tree's neighbour lookups (memory bound).
_CHUNK_ROWS = 1 << 20


def tree_nodes(anchor: np.ndarray, level: np.ndarray):
    """Strict ancestors of the leaves, level by level.

    Parameters
    ----------
    anchor : (m, d) int64 ndarray
        Leaf anchors (leaf ``i`` is the cell ``anchor[i] / 2**level[i]``).
    level : (m,) int64 ndarray

    Returns
    -------
    dict
        ``{l: (k, d) int64 ndarray}``: the distinct anchors of the cells at level
        ``l`` that contain a leaf strictly.
    """
    internal = {}
    depth = int(level.max()) if level.size else 0
    for lv in range(depth, 0, -1):
        rows = anchor[level == lv]
        if lv in internal:
            rows = np.concatenate([rows, internal[lv]])
        if rows.shape[0] == 0:
            continue
        parents = rows >> 1
        order, starts, _ = group_rows(parents)
        internal[lv - 1] = parents[order[starts]]
    return internal


class _Sorted:
    """The leaves in Z-order: ``order`` sorts them by (Morton key, level); ``key`` and
    ``level`` are in that order, ``depth`` is the finest level (see
    :func:`ndtree._check_rows.morton_keys`)."""

    def __init__(self, anchor, level, depth):
        key = morton_keys(anchor, level, depth)
        self.order = np.lexsort((level, key))
        self.key = key[self.order]
        self.level = level[self.order]
        self.depth = depth


def _sorted_leaves(anchor, level):
    """:class:`_Sorted` of the leaves, or None when their keys do not fit 64 bits."""
    depth = int(level.max()) if level.size else 0
    return _Sorted(anchor, level, depth) if morton_fits(anchor.shape[1], depth) else None


def _dup_nested_sorted(srt, d):
    """Duplicate and nested leaves from the Z-order (exact, O(m log m)).

    Equal rows are adjacent.  Among distinct cells sorted by (key, level), everything
    inside cell g's key interval ``[key, key + 2**(d (depth - level)))`` directly follows
    g, so g contains another leaf iff the next distinct cell starts before g's end.
    Returns ``(dup_groups, dup_members, nested)``: the number of rows listed more than
    once, the sorted indices of their leaves, and an (m,) bool mask of leaves
    containing another leaf.
    """
    k, lv, order = srt.key, srt.level, srt.order
    m = k.size
    same = (k[1:] == k[:-1]) & (lv[1:] == lv[:-1])
    starts = np.flatnonzero(np.concatenate([[True], ~same]))
    counts = np.diff(np.append(starts, m))
    ku, lu = k[starts], lv[starts]
    end = ku + (np.uint64(1) << (np.uint64(d) * (np.uint64(srt.depth) - lu.astype(np.uint64))))
    nested_u = np.zeros(starts.size, dtype=bool)
    nested_u[:-1] = ku[1:] < end[:-1]
    nested = np.zeros(m, dtype=bool)
    nested[order] = np.repeat(nested_u, counts)
    dup = counts > 1
    return int(dup.sum()), np.sort(order[np.repeat(dup, counts)]), nested


def balance_violations(tree, balance=None, internal=None, srt=None):
    """Leaves with a neighbour at least two levels larger (a violated 2:1 balance).

    The balance rule: leaves sharing a (d-1)-face (``"face"``, the paper's balance
    condition, Section 2.1) or touching at all (``"full"``, Section 3.2) differ by
    at most one level; written out on rows in :func:`_balance_violations_rows`.

    Parameters
    ----------
    tree : Tree
        Any object with ``leaf_anchor``, ``leaf_level`` and ``balance``.
    balance : {"face", "full"}, optional
        Default ``tree.balance``.
    internal : dict, optional
        :func:`tree_nodes` of the leaves, if already computed.
    srt : _Sorted, optional
        The leaves in Z-order, if already computed.

    Returns
    -------
    small, direction : ndarray
        One row per offending leaf, in increasing leaf order: the leaf and the
        offset towards its too-large neighbour.

    Notes
    -----
    In Z-order (when the keys fit 64 bits) a cell H at level k - 1 is a node of a tree
    tiling the root iff the leaf holding H's first finest cell -- one searchsorted over
    the sorted keys -- has level >= k - 1; H's key is its parent's key moved by one
    cell along the axes of delta, in the dilated arithmetic of interleaved bits
    (add/subtract within an axis' bit mask).  Otherwise the exact row lookup of
    :func:`_balance_violations_rows`.  Assumes the leaves tile the root.
    """
    balance = tree.balance if balance is None else balance
    anchor = np.asarray(tree.leaf_anchor, dtype=np.int64)
    level = np.asarray(tree.leaf_level, dtype=np.int64)
    if srt is None:
        srt = _sorted_leaves(anchor, level)
    if srt is None:
        return _balance_violations_rows(tree, balance, internal)
    return _balance_violations_sorted(anchor, level, balance, srt)


def _balance_violations_sorted(anchor, level, balance, srt):
    """:func:`balance_violations` on the Z-order ``srt`` (a :class:`_Sorted`)."""
    d = anchor.shape[1]
    L = srt.depth
    sel = np.flatnonzero(srt.level >= 2)                 # candidates, in Z-order
    if sel.size == 0:
        return np.empty(0, np.intp), np.empty((0, d), np.int64)
    cand = srt.order[sel]
    a = anchor[cand]
    lv = srt.level[sel]
    parent = a >> 1
    sign = np.where(a & 1, 1, -1).astype(np.int64)
    pside = np.left_shift(np.int64(1), lv - 1)[:, None]
    ok = np.where(sign > 0, parent + 1 < pside, parent >= 1)          # (n, d) move stays inside
    low = np.uint64(d) * (np.uint64(L) - (lv - 1).astype(np.uint64))  # bits below level lv - 1
    pkey = srt.key[sel] & ~((np.uint64(1) << low) - np.uint64(1))
    fields, moved = [], []
    for i in range(d):
        mask = axis_mask(d, L, i)
        unit = np.uint64(1) << (low + np.uint64(i))
        up = ((pkey | ~mask) + unit) & mask
        down = ((pkey & mask) - unit) & mask
        fields.append(pkey & mask)
        moved.append(np.where(sign[:, i] > 0, up, down))
    if balance == "face":
        eps = np.eye(d, dtype=np.int64)
    else:
        eps = np.array(list(itertools.product((0, 1), repeat=d))[1:], dtype=np.int64).reshape(-1, d)
    found_dir = np.zeros((cand.size, d), np.int64)
    found = np.zeros(cand.size, dtype=bool)
    for e in eps:
        h = np.zeros(cand.size, dtype=np.uint64)
        inside = np.ones(cand.size, dtype=bool)
        for i in range(d):
            h |= moved[i] if e[i] else fields[i]
            if e[i]:
                inside &= ok[:, i]
        j = np.searchsorted(srt.key, h, side="right") - 1
        new = inside & (srt.level[j] < lv - 1) & ~found
        found_dir[new] = sign[new] * e
        found |= new
    small = cand[found]
    back = np.argsort(small)
    return small[back], found_dir[found][back]


def _balance_violations_rows(tree, balance=None, internal=None):
    """Leaves with a neighbour (across a face, or touching at all for 'full') at least
    two levels larger: ``(small, direction)`` arrays, one row per offending leaf.

    For leaf B at level k and direction delta, let N = B + delta be the equal-size
    neighbour cell (inside the root).  A leaf A touching B in the face selected by delta
    is >= 2 levels larger iff A contains N, iff the parent H of N (level k - 1) is not a
    node of the tree (neither a leaf nor split).  Every unbalanced pair is seen from its
    smaller leaf, so this covers the 'neighbour >= 2 levels smaller' case as well.

    Many directions share H: along axis i, N_i >> 1 is either B's parent's coordinate p_i
    (always a node) or p_i + s_i with s_i = +1 for odd and -1 for even anchors.  So only
    H = p + s * eps needs a lookup, for eps in {0, 1}^d minus 0 ('full', 2^d - 1 of them)
    or the unit vectors ('face', d of them), with direction delta = s * eps.
    Assumes the leaves tile the root (checked separately).
    """
    balance = tree.balance if balance is None else balance
    anchor = np.asarray(tree.leaf_anchor, dtype=np.int64)
    level = np.asarray(tree.leaf_level, dtype=np.int64)
    d = anchor.shape[1]
    if internal is None:
        internal = tree_nodes(anchor, level)
    nodes = [np.concatenate([level[:, None], anchor], axis=1)]
    nodes += [np.concatenate([np.full((a.shape[0], 1), lv, np.int64), a], axis=1) for lv, a in internal.items()]
    index = RowIndex(np.concatenate(nodes))

    cand = np.flatnonzero(level >= 2)
    if cand.size == 0:
        return np.empty(0, np.intp), np.empty((0, d), np.int64)
    a = anchor[cand]
    lv = level[cand]
    parent = a >> 1
    sign = np.where(a & 1, 1, -1).astype(np.int64)
    pside = np.left_shift(np.int64(1), lv - 1)[:, None, None]
    if balance == "face":
        eps = np.eye(d, dtype=np.int64)
    else:
        eps = np.array(list(itertools.product((0, 1), repeat=d))[1:], dtype=np.int64).reshape(-1, d)
    found_dir = np.zeros((cand.size, d), np.int64)
    found = np.zeros(cand.size, dtype=bool)
    step = max(1, _CHUNK_ROWS // cand.size)
    for c0 in range(0, eps.shape[0], step):
        D = sign[:, None, :] * eps[None, c0:c0 + step, :]          # (n, k, d) directions
        H = parent[:, None, :] + D                                 # (n, k, d) at level l - 1
        inside = np.all((H >= 0) & (H < pside), axis=2)
        q = np.concatenate([np.broadcast_to((lv - 1)[:, None, None], H.shape[:2] + (1,)), H], axis=2)
        hit = index.find(q.reshape(-1, d + 1)).reshape(H.shape[:2])
        viol = inside & (hit < 0)
        new = viol.any(axis=1) & ~found
        rows = np.flatnonzero(new)
        found_dir[rows] = D[rows, np.argmax(viol[rows], axis=1)]
        found |= new
    return cand[found], found_dir[found]


def check_tree(tree, *, balance=None) -> list[str]:
    """Defects of a linear 2^d-tree; ``[]`` when it is valid.

    Checked: shapes and dtypes; levels in [0, MAX_TREE_LEVEL] and anchors in
    [0, 2**level); no duplicate leaf; no leaf containing another; leaves covering the
    root exactly (exact integer volume sum); and 2:1 balance of kind ``balance``
    (default ``tree.balance``): 'face' -- leaves sharing a (d-1)-dimensional face piece
    differ by at most one level; 'full' -- leaves touching at all (corners included) do.
    """
    out: list[str] = []
    anchor = np.asarray(tree.leaf_anchor)
    level = np.asarray(tree.leaf_level)
    root_lo = np.asarray(tree.root_lo)
    balance = tree.balance if balance is None else balance
    if anchor.ndim != 2 or anchor.shape[1] < 1 or anchor.dtype != np.int64:
        add_defect(out, "tree-shape", f"leaf_anchor must be (m, d) int64 with d >= 1, got {anchor.shape} {anchor.dtype}")
        return out
    m, d = anchor.shape
    if level.shape != (m,) or level.dtype != np.int64:
        add_defect(out, "tree-shape", f"leaf_level must be ({m},) int64, got {level.shape} {level.dtype}")
        return out
    if root_lo.shape != (d,) or not np.all(np.isfinite(root_lo)):
        add_defect(out, "tree-shape", f"root_lo must be ({d},) and finite, got {root_lo!r}")
        return out
    size = tree.root_size
    if not (np.isfinite(size) and size > 0):
        add_defect(out, "tree-shape", f"root_size must be finite and > 0, got {size!r}")
        return out
    if balance not in ("face", "full"):
        add_defect(out, "tree-shape", f"balance must be 'face' or 'full', got {balance!r}")
        return out
    if m == 0:
        add_defect(out, "tree-cover", "the tree has no leaves")
        return out

    bad = np.flatnonzero((level < 0) | (level > MAX_TREE_LEVEL))
    if bad.size:
        add_defect(out, "tree-range", f"leaf levels outside [0, {MAX_TREE_LEVEL}]", bad, "leaves", m)
        return out
    side = np.left_shift(np.int64(1), level)[:, None]
    bad = np.flatnonzero(np.any((anchor < 0) | (anchor >= side), axis=1))
    if bad.size:
        add_defect(out, "tree-range", "leaf anchors outside [0, 2**level) (leaf outside the root)", bad, "leaves", m)
        return out

    # duplicates, and nesting: a leaf that is an ancestor of another leaf
    rows = np.concatenate([level[:, None], anchor], axis=1)
    srt = _sorted_leaves(anchor, level)
    internal = None
    if srt is not None:
        n_dup, dup_members, nested = _dup_nested_sorted(srt, d)
    else:
        order, starts, counts = group_rows(rows)
        dup = counts > 1
        n_dup, dup_members = int(dup.sum()), members(order, counts, dup)
        internal = tree_nodes(anchor, level)
        nested = np.zeros(m, dtype=bool)
        for lv, cells in internal.items():
            sel = np.flatnonzero(level == lv)
            if sel.size:
                nested[sel] = RowIndex(cells).find(anchor[sel]) >= 0
    if n_dup:
        add_defect(out, "tree-duplicate-leaf", f"{n_dup} leaves listed more than once",
                   dup_members, "leaves", m)
    if nested.any():
        add_defect(out, "tree-overlap", "leaves containing other leaves", np.flatnonzero(nested), "leaves", m)

    # exact volume, in units of the finest cell: sum_l count_l * 2^(d (L - l)) == 2^(d L)
    depth = int(level.max())
    per_level = np.bincount(level, minlength=depth + 1)
    total = sum(int(c) << (d * (depth - lv)) for lv, c in enumerate(per_level))
    full = 1 << (d * depth)
    if total != full:
        g = math.gcd(total, full)
        add_defect(out, "tree-cover", f"leaf volumes sum to {total // g}/{full // g} of the root "
                                   f"(gaps or overlaps)")

    if out:  # balance assumes an exact tiling
        return out
    small, direction = balance_violations(tree, balance, internal, srt)
    if small.size:
        leaf_index = RowIndex(rows)
        items = []
        for b, dlt in zip(small[:MAX_REPORTED], direction[:MAX_REPORTED]):
            k = int(level[b])
            nb = anchor[b] + dlt
            big = -1
            for lv in range(k - 2, -1, -1):
                hit = leaf_index.find(np.concatenate([[lv], nb >> (k - lv)])[None, :])[0]
                if hit >= 0:
                    big = int(hit)
                    break
            items.append(f"leaf {int(b)} (level {k}) next to leaf {big} (level "
                         f"{int(level[big]) if big >= 0 else '?'}) in direction {dlt.tolist()}")
        what = "across a (d-1)-face" if balance == "face" else "touching (any face dimension)"
        add_defect(out, "balance", f"balance={balance!r} violated: {small.size} leaves have a neighbour {what} "
                                f"at least 2 levels larger, e.g. " + "; ".join(items)
                                + ("; ..." if small.size > MAX_REPORTED else ""))
    return out


def assert_valid_tree(tree, *, balance=None) -> None:
    """Raise AssertionError listing the defects of ``tree`` if :func:`check_tree` finds any."""
    defects = check_tree(tree, balance=balance)
    if defects:
        raise AssertionError(f"invalid tree {tree!r}:\n  " + "\n  ".join(defects))
