"""The configuration of every leaf of a tree: which faces of its subdivision are split,
and which face carries each input point on it (Section 2.1, generalised to d; Theorem 10).

A leaf's triangulation depends only on its *configuration*: the set of faces of its
subdivision (at ``R`` grid levels below the leaf) whose centre is a corner of a
smaller neighbouring leaf (*split* faces), and the set of faces that carry an input
point in their relative interior (*pointed* faces).  Neighbouring leaves then agree
on every face they share (:mod:`ndtree.templates`).  Everything here is vectorised
over leaves: the split bits are found level by level from the tree's split cells,
and each leaf's configuration gets an exact integer id, so that every distinct
configuration is triangulated once.
"""
from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np

from ._keys import argsort, pack_rows, pad_index, unique
from .templates import FaceIndex, cube_faces, face_ids, subdivision_faces
from . import _threads

__all__ = ["SparseBits", "split_configuration", "row_signatures", "carriers", "face_signatures"]


# ----------------------------------------------------------------------------------------
# split bits of leaf faces


def _neighbour_offsets(d):
    """Offsets of the same-level cells around a leaf that can split one of its faces
    (at most d-1 nonzero entries: faces of dimension >= 1)."""
    offs = [o for o in itertools.product((-1, 0, 1), repeat=d) if 0 < sum(map(abs, o)) < d]
    return np.array(offs, dtype=np.int64).reshape(-1, d)


@lru_cache(maxsize=None)
def _offset_face_incidence(d, R):
    """(offsets, inc): the neighbour offsets and which of them touch which depth-0 face
    (the face's fixed axes take the side of the face, its free axes stay 0)."""
    offs = _neighbour_offsets(d)
    faces = cube_faces(d, R)
    lo = np.array([f[0] for f in faces], dtype=np.int64).reshape(len(faces), d)
    free = np.zeros((len(faces), d), dtype=bool)
    for i, f in enumerate(faces):
        free[i, list(f[2])] = True
    o = offs[:, None, :]
    ok_free = o == 0
    ok_low = (o == -1) | (o == 0)
    ok_high = (o == 0) | (o == 1)
    ok = np.where(free[None], ok_free, np.where(lo[None] == 0, ok_low, ok_high))
    inc = np.all(ok, axis=2)
    return offs, inc


def _depth0_split_bits(tree, faces, R):
    """(m, F) split bits of the leaf's own faces (depth 0): a face is split when a
    same-level neighbour cell across it is split (its centre is then a leaf corner)."""
    d, m = tree.dim, tree.n_leaves
    offs, inc = _offset_face_incidence(d, R)
    nb = np.zeros((len(offs), m), dtype=bool)         # neighbour offset x leaf
    A, L = tree.leaf_anchor, tree.leaf_level
    sets = tree.split_levels

    def one_level(level):       # levels write disjoint leaves: on threads (ndtree._threads)
        rows = np.flatnonzero(L == level)
        cs = sets[level]
        pad = cs.padded()
        if pad is not None:
            # a bitmap with a margin: the neighbour's index is the leaf's plus a constant
            bitmap, strides = pad
            base = pad_index(np.take(A, rows, axis=0), strides)
            for oi, o in enumerate(offs):
                nb[oi, rows] = np.take(bitmap, base + int(o @ strides))
        elif cs.keys is not None and cs.bits == level and not cs.origin.any():
            bits = cs.bits
            key = pack_rows(A[rows], bits)
            order = argsort(key)
            key, rows_s = key[order], rows[order]
            a = A[rows_s]
            for oi, o in enumerate(offs):
                q = key + sum(int(o[i]) << (bits * (d - 1 - i)) for i in range(d))
                pos = np.searchsorted(cs.keys, q)
                pos[pos == len(cs.keys)] = 0
                hit = cs.keys[pos] == q
                b = a + o
                hit &= np.all((b >= 0) & (b < (1 << level)), axis=1)
                nb[oi, rows_s] = hit
        else:
            for oi, o in enumerate(offs):
                nb[oi, rows] = cs.contains(A[rows] + o)

    _threads.run(one_level, [int(lv) for lv in unique(L) if lv < len(sets) and len(sets[int(lv)])], work=m)
    # a face is split when any neighbour touching it is: ORs of contiguous rows
    out = np.empty((m, inc.shape[1]), dtype=bool)
    for f in range(inc.shape[1]):
        out[:, f] = np.logical_or.reduce(nb[inc[:, f]], axis=0)
    return out


def _face_split_hits(tree, face, R, rows):
    """The leaves among ``rows`` whose sub-face ``face`` (depth j >= 1) is split: some
    level-(l+j) cell containing it, outside the leaf, is split (its centre is then a leaf
    corner)."""
    lo, j, free = face
    d = tree.dim
    fixed = [ax for ax in range(d) if ax not in free]
    side = 1 << R
    # cells inside the leaf itself are never split: only shifts to the outside
    shifts = [sh for sh in itertools.product((-1, 0), repeat=len(fixed))
              if any((s == -1 and lo[ax] == 0) or (s == 0 and lo[ax] == side) for ax, s in zip(fixed, sh))]
    if not shifts or not len(rows):
        return rows[:0]
    off = np.array(lo, dtype=np.int64) // (1 << (R - j))
    lv_of = tree.leaf_level[rows] + j
    hit = np.zeros(len(rows), dtype=bool)
    sets = tree.split_levels
    for lv in unique(lv_of):
        lv = int(lv)
        if lv >= len(sets) or not len(sets[lv]):
            continue
        sel = np.flatnonzero(lv_of == lv)
        glo = np.take(tree.leaf_anchor, rows[sel], axis=0)
        glo <<= j
        glo += off
        h = np.zeros(len(sel), dtype=bool)
        pad = sets[lv].padded()
        if pad is not None:
            # a bitmap with a margin: each shifted cell's index is the base's plus a constant
            bitmap, strides = pad
            base = pad_index(glo, strides)
            for sh in shifts:
                h |= np.take(bitmap, base + sum(s * int(strides[ax]) for ax, s in zip(fixed, sh)))
        else:
            for sh in shifts:
                cell = glo.copy()
                for ax, s in zip(fixed, sh):
                    cell[:, ax] += s
                h |= sets[lv].contains(cell)
        hit[sel] = h
    return rows[hit]


def _may_split(face, d, R, balance):
    """Whether a sub-face at depth >= 1 can be split at all (which prunes the queries).

    A point in the relative interior of a k-face of leaf A lies in leaves of 2^(d-k)
    orthants around that face; leaves in orthants one step apart share a (d-1)-face
    piece near the point, so with face balance their levels differ by at most one and
    every leaf there is at most d - k levels below A.  Splitting a sub-face at depth j
    needs a leaf j + 1 levels below A at its centre: possible only when
    j <= d - k - 1, with k the dimension of the smallest face of A containing it.
    With full balance touching leaves differ by one level, so no sub-face splits.
    """
    if balance == "full":
        return False
    lo, j, free = face
    side = 1 << R
    on_boundary = sum(1 for ax in range(d) if ax not in free and lo[ax] in (0, side))
    return j <= on_boundary - 1


class SparseBits:
    """True entries ``(row, col)`` of a sparse boolean matrix, with exact vectorised lookup.

    The entries are kept as sorted keys ``row * n_cols + col``; :meth:`get` answers
    by a binary search and :meth:`cols_of` lists one row's columns.

    Parameters
    ----------
    rows, cols : (k,) array_like of int
        The True entries (duplicates allowed).
    n_cols : int
        Number of columns (at least 1 is used).

    Attributes
    ----------
    key : (k',) int64 ndarray
        The distinct entries' keys, increasing.
    rows, cols : (k',) int64 ndarray
        The distinct entries, in key order (by row, then column).
    """

    def __init__(self, rows, cols, n_cols):
        self.n_cols = max(int(n_cols), 1)
        key = np.asarray(rows, dtype=np.int64) * self.n_cols + np.asarray(cols, dtype=np.int64)
        if len(key) > 1 and not np.all(key[1:] > key[:-1]):     # (np.nonzero's pairs come sorted)
            key = unique(key)
        self.key = key
        self.rows, self.cols = key // self.n_cols, key % self.n_cols

    def get(self, rows, cols):
        """Whether each ``(rows[i], cols[i])`` is a True entry (bool array of their shape)."""
        q = np.asarray(rows, dtype=np.int64) * self.n_cols + np.asarray(cols, dtype=np.int64)
        if not len(self.key):
            return np.zeros(q.shape, dtype=bool)
        pos = np.searchsorted(self.key, q)
        pos[pos == len(self.key)] = 0
        return self.key[pos] == q

    def cols_of(self, row):
        """The True columns of ``row``, increasing."""
        lo, hi = np.searchsorted(self.key, [row * self.n_cols, (row + 1) * self.n_cols])
        return self.cols[lo:hi]


def split_configuration(tree, R):
    """The split faces of every leaf's subdivision.

    A face of a leaf's subdivision is *split* when its centre is a vertex of a
    smaller leaf beyond it, that is when a cell of the matching level outside the
    leaf and containing the face is split.  Such a face must be subdivided in the
    leaf's triangulation too, or the hanging vertex at its centre would break the
    conformity of the two leaves' triangulations (Section 2.1, generalised to d for
    Theorem 10).  The leaf's own faces (depth 0) are found from the same-level
    neighbour cells; then, breadth first, the subdivision faces of the faces split
    so far, queried only for the leaves where their parent face is split and only
    where the balance lets them split at all (:func:`_may_split`).

    Parameters
    ----------
    tree : Tree
        A tree from :func:`ndtree.tree.build_tree` (its split cells by level).
    R : int
        The template resolution (:func:`ndtree.tree.template_resolution`).

    Returns
    -------
    faces : list of Face
        Every queried face ``(lo, depth, free axes)``, in leaf-local grid units;
        the depth-0 faces come first, as :func:`ndtree.templates.cube_faces`.
    bits : SparseBits
        ``(leaf, face index)`` of every split face.

    References
    ----------
    Eppstein, "Approximating the minimum weight Steiner triangulation", Section 2.1
    (the quadtree triangulation) and Section 5, Theorem 10 (dimension d).
    """
    d = tree.dim
    faces = list(cube_faces(d, R))
    index = {f: i for i, f in enumerate(faces)}
    rows, cols = (np.nonzero(_depth0_split_bits(tree, faces, R)) if faces else
                  (np.zeros(0, np.int64), np.zeros(0, np.int64)))
    all_rows, all_cols = [rows], [cols]
    while len(rows):
        # subdivision faces of the split faces found in the last round
        order = argsort(cols)                   # stable (ndtree._keys)
        rows, cols = rows[order], cols[order]
        bounds = np.flatnonzero(np.diff(cols)) + 1
        need = {}
        for r, c_ in zip(np.split(rows, bounds), np.split(cols, bounds)):
            for g in subdivision_faces(faces[int(c_[0])], R):
                if _may_split(g, d, R, tree.balance):
                    need.setdefault(g, []).append(r)
        items = sorted(need)
        if not items:
            break
        rows, cols = [], []
        for g in items:
            if g not in index:
                index[g] = len(faces)
                faces.append(g)
            r = _face_split_hits(tree, g, R, unique(np.concatenate(need[g])))
            rows.append(r)
            cols.append(np.full(len(r), index[g], dtype=np.int64))
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        all_rows.append(rows)     # each round is one depth deeper: no face is reached twice
        all_cols.append(cols)
    bits = SparseBits(np.concatenate(all_rows), np.concatenate(all_cols), len(faces))
    return faces, bits


def row_signatures(rows, cols, m):
    """Exact ids of the per-row sets of True columns.

    Two rows get the same id exactly when their sets of columns are equal: with at
    most 62 distinct columns each set is a bitmask, otherwise the padded sorted
    column lists are compared as raw bytes.

    Parameters
    ----------
    rows, cols : (k,) array_like of int
        Distinct ``(row, col)`` pairs (as from :class:`SparseBits`).
    m : int
        Number of rows.

    Returns
    -------
    ids : (m,) int64 ndarray
        The id of each row's set, ``0 .. n_ids - 1``.
    rep : (n_ids,) int64 ndarray
        A row of each id (any row with that id represents it).
    """
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    distinct = unique(cols)
    if len(distinct) <= 62:
        # few distinct columns (always in 2-D): a bitmask per row is an exact signature
        bit = np.searchsorted(distinct, cols)
        if len(distinct) <= 52:
            # distinct powers of two below 2**53 sum exactly in float64: OR by bincount
            code = np.bincount(rows, weights=np.ldexp(1.0, bit), minlength=m).astype(np.int64)
        else:
            code = np.zeros(m, dtype=np.int64)
            np.bitwise_or.at(code, rows, np.left_shift(1, bit).astype(np.int64))
        # few distinct codes: rank them by a search in their sorted set, then the first row
        # of each rank by a packed (fast) stable sort of the small ranks
        inv = np.searchsorted(unique(code), code)
        rep = np.empty(int(inv.max()) + 1 if len(inv) else 0, dtype=np.int64)
        rep[inv] = np.arange(len(inv))              # some row of each id (no sort)
        return inv, rep
    order = np.lexsort((cols, rows))
    rows, cols = rows[order], cols[order]
    count = np.bincount(rows, minlength=m)
    width = int(count.max()) if len(count) and len(rows) else 0
    pad = np.full((m, max(width, 1)), -1, dtype=np.int64)
    if len(rows):
        start = np.concatenate([[0], np.cumsum(count)[:-1]])
        pad[rows, np.arange(len(rows)) - start[rows]] = cols
    pad = np.ascontiguousarray(pad)
    void = pad.view(np.dtype((np.void, pad.shape[1] * 8))).ravel()
    _, first, inv = np.unique(void, return_index=True, return_inverse=True)
    return inv.reshape(-1), first


# ----------------------------------------------------------------------------------------
# points: the face that carries each (point, leaf) incidence


def carriers(tree, R, faces, split_bits):
    """The carrier face of every (point, leaf) incidence of ``tree.incidence``.

    The carrier is the unsplit face of the leaf's subdivision that holds the point
    in its relative interior: starting from the leaf's own face containing the
    point, the search descends into the subdivision while the face found is split.
    A point becomes a vertex of its leaf's triangulation by coning that face from
    the point (corners are vertices already).

    Parameters
    ----------
    tree : Tree
        With :attr:`Tree.incidence`.
    R : int
        The template resolution.
    faces : list of Face
    split_bits : SparseBits
        The split faces, as from :func:`split_configuration`.

    Returns
    -------
    pid, leaf : (k,) ndarray
        The incidences.
    code : (k,) ndarray
        Carrier id (exact in every d: :func:`ndtree.templates.face_ids`).
    dim : (k,) int64 ndarray
        Carrier dimension (0: the point is a corner of the leaf's grid).
    lo : (k, d) int64 ndarray
        Carrier's lowest corner, in leaf-local grid units.
    depth : (k,) int64 ndarray
        Carrier's subdivision depth.
    free : (k, d) bool ndarray
        Carrier's free axes.
    """
    pid, leaf, sig, codes, _ = tree.incidence
    d = tree.dim
    codes = codes.astype(np.int64)
    k = len(pid)
    depth = np.zeros(k, dtype=np.int64)
    index = FaceIndex(faces, d, R)            # exact in every d (templates.face_ids)
    active = np.ones(k, dtype=bool)
    lo = np.zeros((k, d), dtype=np.int64)
    free = np.zeros((k, d), dtype=bool)
    for j in range(R + 1):
        step = 2 << (R - j)                 # code units between grid lines at depth j
        rows = np.flatnonzero(active)
        c = codes[rows]
        on_line = (c % step) == 0
        lo[rows] = np.where(on_line, c // 2, (c // step) * (step // 2))
        free[rows] = ~on_line
        depth[rows] = j
        col = index.find(lo[rows], depth[rows], free[rows])
        dim = free[rows].sum(axis=1)
        is_split = (col >= 0) & (dim > 0) & (dim < d)
        is_split[is_split] = split_bits.get(leaf[rows[is_split]], col[is_split])
        active[rows[~is_split]] = False
        if not active.any():
            break
    (fc,) = face_ids((lo, depth, free), d=d, R=R)
    return pid, leaf, fc, free.sum(axis=1), lo, depth, free


def _face_arrays(faces, d, R):
    lo = np.array([f[0] for f in faces], dtype=np.int64).reshape(len(faces), d)
    free = np.zeros((len(faces), d), dtype=bool)
    for i, f in enumerate(faces):
        free[i, list(f[2])] = True
    side = np.array([1 << (R - f[1]) for f in faces], dtype=np.int64)
    return lo, free, side


def _contained(outer, inner, d, R):
    """(len(outer), len(inner)) bool: which inner faces lie in which closed outer faces."""
    olo, ofree, oside = _face_arrays(outer, d, R)
    ilo, ifree, iside = _face_arrays(inner, d, R)
    ihi = ilo + np.where(ifree, iside[:, None], 0)
    o_lo, o_hi = olo[:, None, :], (olo + oside[:, None])[:, None, :]
    along_free = (ilo[None] >= o_lo) & (ihi[None] <= o_hi)
    along_fixed = ~ifree[None] & (ilo[None] == o_lo)
    return np.all(np.where(ofree[:, None, :], along_free, along_fixed), axis=2)


def face_signatures(faces, pfaces, split_bits, point_bits, d, R, m, leaves):
    """Per face of the leaf box, the id of each representative's configuration on that face.

    Two leaves whose split and pointed faces agree within the closure of a depth-0
    face triangulate that face alike, so the template builder keys its memo of face
    triangulations by these ids (:meth:`ndtree.templates.TemplateBuilder.build_unoriented`).

    Parameters
    ----------
    faces, pfaces : list of Face
        The queried faces and the pointed (carrier) faces, indexing the columns of
        ``split_bits`` and ``point_bits``.
    split_bits, point_bits : SparseBits
        ``(leaf, column)`` of the split faces and the pointed faces.
    d, R : int
        Dimension and template resolution.
    m : int
        Number of leaves.
    leaves : (t,) int ndarray
        The configurations' representative leaves.

    Returns
    -------
    dict
        ``{depth-0 face: (t,) int64 ids}``; ``ids[i]`` is that of ``leaves[i]``.
    """
    out = {}
    roots = list(cube_faces(d, R))
    if not roots:
        return out
    # only the representatives' entries: their index among ``leaves``, or -1
    slot = np.full(m, -1, dtype=np.int64)
    slot[leaves] = np.arange(len(leaves))
    s_rows, p_rows = slot[split_bits.rows], slot[point_bits.rows]
    s_sel, p_sel = s_rows >= 0, p_rows >= 0
    s_rows, s_cols = s_rows[s_sel], split_bits.cols[s_sel]
    p_rows, p_cols = p_rows[p_sel], point_bits.cols[p_sel]
    sin = _contained(roots, faces, d, R) if faces else np.zeros((len(roots), 0), bool)
    pin = _contained(roots, pfaces, d, R) if pfaces else np.zeros((len(roots), 0), bool)
    nf = len(faces)
    for r, f in enumerate(roots):
        s_ok = sin[r][s_cols] if nf else np.zeros(0, bool)
        p_ok = pin[r][p_cols] if len(pfaces) else np.zeros(0, bool)
        rows = np.concatenate([s_rows[s_ok], p_rows[p_ok]])
        cols = np.concatenate([s_cols[s_ok], p_cols[p_ok] + nf])
        out[f] = row_signatures(rows, cols, len(leaves))[0]
    return out
