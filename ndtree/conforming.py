"""The conforming simplicial triangulation of a tree's leaves (Section 2.1, generalised to d).

Every leaf is triangulated by a template chosen by its configuration (which of
its faces are split, which hold input points); see :mod:`ndtree.templates` for
the rule that makes neighbouring leaves agree on every shared face, in every
face dimension.  The work is vectorised over leaves: configurations are found
with numpy, each distinct configuration is triangulated once in Python, and
the table is instantiated for all leaves of that configuration at once.

Vertices of the result: the input points (rows ``0 .. n-1``, unchanged), every
leaf corner, and the centres of the faces that the rule cones from their
centre (Steiner points).  With ``truncate=True`` a leaf at the floor may hold
several points; the first point of each face is its apex and the others are
inserted afterwards by stellar subdivision (:mod:`ndtree.stellar`).
"""
from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np

from ._input import as_points, check_option
from ._keys import argsort, dilate, lexsort2, morton_add, morton_fits, morton_keys, pack_rows, pad_index, row_ids, undilate, unique
from ._tolerances import MAX_GRID_BITS
from .templates import FaceIndex, TemplateBuilder, cube_faces, face_ids, orient_simplices, subdivision_faces
from .stellar import insert_points
from . import _budget, _threads
from ._memory import plain_pages
from .tree import BALANCE_MODES, build_tree
from .triangulation import Triangulation, lengths_into

__all__ = ["triangulate", "triangulate_tree"]


def triangulate(points, *, truncate: bool = False, balance: str = "face", max_bytes=None) -> Triangulation:
    """Conforming simplicial triangulation of the root cube of ``points``' 2^d-tree.

    Parameters
    ----------
    points : (n, d) array_like
        Distinct finite points, n >= 2, any d >= 1.
    truncate : bool
        Use the truncated tree (Section 3.1): boxes of side <= root_size / n are
        not split and are triangulated with all their points as vertices.
    balance : {"face", "full"}
    max_bytes : int, optional
        Refuse when the output's estimate (:mod:`ndtree._budget`: at least ``d!``
        simplices per leaf, so ``2**d d!`` for two points) exceeds this many bytes.
        None: the memory available.  Checked from ``n`` and ``d`` before the tree,
        and from the tree before its templates.

    Returns
    -------
    Triangulation
        ``points[:n]`` is the input, bitwise; simplices cover the root cube.

    Raises
    ------
    ValueError
        Bad input; or the output would exceed ``max_bytes``
        (:class:`ndtree._budget.OutputTooLarge`, also a ``MemoryError``).

    Examples
    --------
    >>> import numpy as np, ndtree
    >>> tri = ndtree.triangulate(np.array([[0.0, 0.0], [1.0, 1.0], [0.3, 0.6]]))
    >>> ndtree.check(tri)
    []
    >>> round(tri.total_edge_length, 3) > 0
    True
    """
    pts = as_points(points)
    check_option("balance", balance, BALANCE_MODES)
    if not isinstance(truncate, (bool, np.bool_)):
        raise ValueError(f"truncate must be True or False, got {truncate!r}")
    _budget.check_before_tree(len(pts), pts.shape[1], bool(truncate), max_bytes)
    from ._scale import build_scaled
    from .check import check

    def build(P):
        tree = build_tree(P, bool(truncate), balance, max_bytes=max_bytes)
        return triangulate_tree(tree, P, max_bytes=max_bytes)

    with plain_pages():                       # ndtree._memory: no huge-page faults
        return build_scaled(build, pts, check)   # exact 2**e near float64's ends (ndtree._scale)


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
    sets = tree._split_levels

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
    sets = tree._split_levels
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
    """True entries ``(row, col)`` of a sparse boolean matrix, with exact vectorised lookup."""

    def __init__(self, rows, cols, n_cols):
        self.n_cols = max(int(n_cols), 1)
        key = np.asarray(rows, dtype=np.int64) * self.n_cols + np.asarray(cols, dtype=np.int64)
        if len(key) > 1 and not np.all(key[1:] > key[:-1]):     # (np.nonzero's pairs come sorted)
            key = unique(key)
        self.key = key
        self.rows, self.cols = key // self.n_cols, key % self.n_cols

    def get(self, rows, cols):
        q = np.asarray(rows, dtype=np.int64) * self.n_cols + np.asarray(cols, dtype=np.int64)
        if not len(self.key):
            return np.zeros(q.shape, dtype=bool)
        pos = np.searchsorted(self.key, q)
        pos[pos == len(self.key)] = 0
        return self.key[pos] == q

    def cols_of(self, row):
        lo, hi = np.searchsorted(self.key, [row * self.n_cols, (row + 1) * self.n_cols])
        return self.cols[lo:hi]


def _split_configuration(tree, R):
    """Registry of queried faces and the split bits as :class:`SparseBits` (the BFS of
    split faces: children of split faces are queried only for the leaves where the
    parent is split)."""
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


def _row_signatures(rows, cols, m):
    """Exact ids of the per-row sets of True columns: ``(ids (m,), a row of each id)``
    (any row with that id represents it: its set is the id's).  The ``(row, col)``
    pairs are distinct (they come from :class:`SparseBits`)."""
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


def _carriers(tree, R, faces, split_bits):
    """Carrier face of every incidence: the unsplit face (of the leaf's subdivision)
    holding the point in its relative interior.  Returns pid, leaf, carrier id (exact in
    every d: :func:`ndtree.templates.face_ids`),
    carrier dim, lo (local), depth, free mask."""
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


# ----------------------------------------------------------------------------------------


def triangulate_tree(tree, pts, *, max_bytes=None) -> Triangulation:
    """Triangulate the leaves of a tree built by :func:`ndtree.build` from ``pts``
    (``max_bytes``: as :func:`triangulate`, checked before the templates)."""
    _budget.check_tree(tree, max_bytes)
    d, m, n = tree.dim, tree.n_leaves, len(pts)
    R = tree.incidence.resolution
    G = tree.depth + R                       # fine grid level naming every vertex
    if G > MAX_GRID_BITS:                    # pragma: no cover - guarded by the build
        raise ValueError("tree too deep for exact vertex coordinates; use truncate=True")
    faces, split_bits = _split_configuration(tree, R)

    # --- points -------------------------------------------------------------------------
    pid, leaf, fcode, fdim, flo, fdepth, ffree = _carriers(tree, R, faces, split_bits)
    corner = fdim == 0
    pointed = ~corner
    # first (lowest-numbered) point of each (leaf, carrier face); the others are inserted later
    pk = np.flatnonzero(pointed)
    pface_codes, pface_first, pface_inv = unique(fcode[pk], return_index=True, return_inverse=True)
    pface_inv = pface_inv.reshape(-1)
    order = lexsort2(pid[pk], leaf[pk].astype(np.int64) * max(1, len(pface_codes)) + pface_inv)
    pk_sorted = pk[order]
    grp_leaf, grp_face = leaf[pk_sorted], pface_inv[order]
    first = np.ones(len(pk_sorted), dtype=bool)
    first[1:] = (grp_leaf[1:] != grp_leaf[:-1]) | (grp_face[1:] != grp_face[:-1])
    first_rows = pk_sorted[first]
    extra_rows = pk_sorted[~first]
    p_rows, p_cols = leaf[first_rows], pface_inv[order][first]
    # (leaf, point column) -> first point id, as a lookup through sorted keys
    fp_key = p_rows.astype(np.int64) * max(1, len(pface_codes)) + p_cols
    fp_val = pid[first_rows]
    fp_order = argsort(fp_key)
    fp_key, fp_val = fp_key[fp_order], fp_val[fp_order]
    # carrier faces by column, for the templates
    pfaces = []
    for r in pk[pface_first]:
        pfaces.append((tuple(int(x) for x in flo[r]), int(fdepth[r]),
                       tuple(int(ax) for ax in np.flatnonzero(ffree[r]))))
    point_bits = SparseBits(p_rows, p_cols, len(pfaces))

    # --- configurations: the set of split faces and pointed faces of each leaf ----------
    nf = len(faces)
    conf_inv, conf_first = _row_signatures(np.concatenate([split_bits.rows, point_bits.rows]),
                                           np.concatenate([split_bits.cols, point_bits.cols + nf]), m)

    # --- instantiate templates ----------------------------------------------------------
    A, L = tree.leaf_anchor, tree.leaf_level
    face_sig = _face_signatures(faces, pfaces, split_bits, point_bits, d, R, m, conf_first)
    builder = TemplateBuilder(d, R)
    # Morton keys at level G of the 2^d corners of every leaf, once: a label's key is then
    # the key of the leaf corner it is nearest to on the upper faces, OR its small offset
    leaf_key = getattr(tree, "_leaf_key", None)
    if morton_fits(d, G + 1) and leaf_key is not None and d > 1:
        # from the lowest corners' keys (the build's, at level depth), each other corner by
        # one dilated add on an axis to a corner already known (Morton carries ride the gaps)
        dA = np.empty((m, 1 << d), dtype=np.int64)

        def corner_chunk(ab):     # on threads: own rows of dA
            a, b = ab
            out = dA[a:b]
            np.left_shift(leaf_key[a:b], d * (G - tree.depth), out=out[:, 0])
            shift = d * (G - L[a:b])
            for c in range(1, 1 << d):
                bit = (c & -c).bit_length() - 1       # the corner's lowest set bit: axis d-1-bit
                out[:, c] = morton_add(out[:, c ^ (1 << bit)], np.left_shift(1, shift + bit), d, d - 1 - bit)

        _threads.run(corner_chunk, _leaf_chunks(m))
    elif morton_fits(d, G + 1):
        # per axis the dilated lower and upper coordinate, then every corner by ORs
        side = [[dilate((A[:, i] + up) << (G - L), d) << (d - 1 - i) for up in (0, 1)] for i in range(d)]
        dA = np.empty((m, 1 << d), dtype=np.int64)
        for c, off in enumerate(itertools.product((0, 1), repeat=d)):
            dA[:, c] = side[0][off[0]]
            for i in range(1, d):
                dA[:, c] |= side[i][off[i]]
        del side
    else:
        dA = None
    # Templates, one per configuration (Python, O(configurations)), flattened into tables;
    # every leaf then reads its template's rows: vectorised passes over chunks of the
    # (leaf, label) and (leaf, simplex) instances, leaves in Morton order.
    npf = max(1, len(pface_codes))
    tab = _TemplateTables(d)
    got, todo, uses = {}, {}, []
    for t, r0 in enumerate(conf_first):
        split = frozenset(faces[i] for i in split_bits.cols_of(r0))
        pfs = point_bits.cols_of(r0)
        pointed = frozenset(pfaces[i] for i in pfs)
        key = (d, R, split, pointed)
        if key not in got and key not in todo:
            hit = _TEMPLATE_CACHE.get(key)
            if hit is not None:
                got[key] = hit
            else:
                todo[key] = builder.build_unoriented(split, pointed, {f: ids[t] for f, ids in face_sig.items()})
        uses.append((key, {pfaces[i]: i for i in pfs}))
    if todo:
        # the new templates' orientation and edges in one vectorised pass
        for key, prepared in zip(todo, _TemplateTables.prepare_many(list(todo.values()), d)):
            got[key] = prepared
            if len(_TEMPLATE_CACHE) >= _TEMPLATE_CACHE_SIZE:
                _TEMPLATE_CACHE.clear()
            _TEMPLATE_CACHE[key] = prepared
    for key, point_col in uses:
        tab.add(got[key], point_col)
    tab.finish()
    lab_start = _starts(tab.n_labels[conf_inv])

    # --- vertex identity -----------------------------------------------------------------
    # One int64 key per label instance (its Morton code at level G when that fits; point
    # labels get their leaf's lowest corner, a vertex in any case, and are overwritten
    # below); the distinct keys and each instance's rank among them (by segments, below).
    # Instances are made for chunks of leaves into preallocated arrays: the scratch arrays
    # stay small and are reused (fresh 10^7-row temporaries cost more in page faults
    # than the arithmetic on them).
    corner_fine = _fine_of_codes(tree, leaf[corner], flo[corner], R, G)
    packed = dA is not None
    if packed:
        keys = np.empty(int(lab_start[-1]), dtype=np.int64)

        def label_chunk(ab):      # on threads (ndtree._threads): own slice of keys
            a, b = ab
            c = conf_inv[a:b]
            _, lf, row = _instances(tab.n_labels[c], tab.label_offset[c])
            lf += a
            k0 = int(lab_start[a])
            keys[k0:k0 + len(lf)] = _grid_vertex_keys(A, G - L, tab, R, dA, lf, row)
            i = np.flatnonzero(np.take(tab.is_point, row))
            return i + k0, lf[i] * npf + np.take(tab.point_col, row[i])

        parts = _threads.run(label_chunk, _leaf_chunks(m))
        pt_i = np.concatenate([p[0] for p in parts])
        q = np.concatenate([p[1] for p in parts])
        del parts
        corner_key = morton_keys(corner_fine, G + 1)
    else:
        # too wide for a Morton key (deep trees, d >= 4): exact row ranks
        _, lab_leaf, lab_row = _instances(tab.n_labels[conf_inv], tab.label_offset[conf_inv])
        fine = _grid_vertex_keys(A, G - L, tab, R, dA, lab_leaf, lab_row)
        keys, corner_key = row_ids(fine, corner_fine, bits=G + 1)
        pt_i = np.flatnonzero(tab.is_point[lab_row])
        q = lab_leaf[pt_i].astype(np.int64) * npf + tab.point_col[lab_row[pt_i]]
        del lab_leaf, lab_row
    local = None
    if packed and d * (G + 1) + _SEG_BITS <= 63:
        # the distinct keys of each segment by a packed sort of a few thousand keys (in
        # cache), each key replaced by its rank there; the distinct keys of all are the
        # sorted union of the segments' (which barely overlap): no sort of every instance
        def rank_segment(s0):     # on threads: each segment in place
            seg = keys[s0:s0 + (1 << _SEG_BITS)]
            lu, inv = unique(seg, return_inverse=True)
            seg[:] = inv
            return lu

        local = _threads.run(rank_segment, range(0, len(keys), 1 << _SEG_BITS), work=len(keys))
        uniq = np.sort(np.concatenate(local)) if local else keys[:0].copy()
    else:
        uniq = np.sort(keys)
    if len(uniq):
        keep = np.empty(len(uniq), dtype=bool)
        keep[0] = True
        np.not_equal(uniq[1:], uniq[:-1], out=keep[1:])
        uniq = uniq[keep]
    vert_of_grid = np.full(len(uniq), -1, dtype=np.int64)
    # grid positions occupied by input points become those points
    pos = np.searchsorted(uniq, corner_key)
    ok = (pos < len(uniq))
    ok[ok] &= uniq[pos[ok]] == corner_key[ok]
    vert_of_grid[pos[ok]] = pid[corner][ok]
    steiner = np.flatnonzero(vert_of_grid < 0)
    vert_of_grid[steiner] = n + np.arange(len(steiner))
    if local is not None:
        vid = keys          # local ranks become vertex ids in place, segment by segment

        def name_segment(job):    # on threads
            s0, lu = job
            seg = keys[s0:s0 + (1 << _SEG_BITS)]
            g = np.take(vert_of_grid, np.searchsorted(uniq, lu))     # sorted queries: fast
            np.take(g, seg, out=seg, mode="clip")

        _threads.run(name_segment, zip(range(0, len(keys), 1 << _SEG_BITS), local), work=len(keys))
        del local
    elif packed:
        vid = keys          # keys become vertex ids in place, segment by segment
        for s0 in range(0, len(keys), 1 << 19):
            seg = keys[s0:s0 + (1 << 19)]
            np.take(vert_of_grid, np.searchsorted(uniq, seg), out=seg, mode="clip")
    else:
        rank = np.searchsorted(uniq, keys)
        vid = vert_of_grid[rank]
    # point labels: the first point of that (leaf, carrier face)
    vid[pt_i] = fp_val[np.searchsorted(fp_key, q)]
    # coordinates of the Steiner grid vertices, from their keys, written in place
    # (Tree.grid_to_float's formula, operation for operation: the same floats)
    points_out = np.empty((n + len(steiner), d), dtype=np.float64)
    points_out[:n] = pts
    xyz = points_out[n:]
    if not packed:
        rep = np.empty(len(uniq), dtype=np.int64)
        rep[rank] = np.arange(len(rank))
        xyz[:] = fine[rep[steiner]]
        del rank, fine, rep

    def coordinate_chunk(s0):     # on threads: own rows of xyz
        out = xyz[s0:s0 + (1 << 18)]
        if packed:
            skeys = np.take(uniq, steiner[s0:s0 + (1 << 18)])
            for i in range(d):
                out[:, i] = undilate(skeys >> (d - 1 - i), d)
        np.ldexp(out, -G, out=out)
        out *= tree.root_size
        out += tree.root_lo

    _threads.run(coordinate_chunk, range(0, len(steiner), 1 << 18))

    # simplices, by chunks of leaves into the preallocated result
    simp_start = _starts(tab.n_simplices[conf_inv])
    simplices = np.empty((int(simp_start[-1]), d + 1), dtype=np.int64)
    simplex_leaf = np.empty(len(simplices), dtype=np.int64)
    def simplex_chunk(ab):        # on threads: own slices of simplices, simplex_leaf
        a, b = ab
        c = conf_inv[a:b]
        _, lf, row = _instances(tab.n_simplices[c], tab.simplex_offset[c])
        lf += a
        s0 = int(simp_start[a])
        simplex_leaf[s0:s0 + len(lf)] = lf
        out = simplices[s0:s0 + len(lf)]
        np.take(tab.simplices, row, axis=0, out=out, mode="clip")     # clip: out unbuffered
        out += np.take(lab_start, lf, out=row, mode="clip")[:, None]
        np.take(vid, out, out=out, mode="clip")     # each index is read before its slot is written

    _threads.run(simplex_chunk, _leaf_chunks(m))
    if len(extra_rows):
        simplices, simplex_leaf = insert_points(points_out, simplices, simplex_leaf, tree,
                                                pid[extra_rows], leaf[extra_rows], fdim[extra_rows])
    touched = np.zeros(m, dtype=bool)
    touched[leaf[extra_rows]] = True
    tri = Triangulation(points_out, simplices, n, tree=tree, variant="ndtree", copy=False,
                        edges_fn=lambda: _owned_edges(tab, conf_inv, lab_start, vid, touched, simplices,
                                                      simplex_leaf, points_out, tree),
                        length_fn=lambda: _owned_length(tab, conf_inv, lab_start, vid, touched, simplices,
                                                        simplex_leaf, points_out, tree, R))
    tri.simplex_leaf = simplex_leaf
    tri.simplex_leaf.setflags(write=False)
    return tri


#: leaves per chunk of the instantiation loops; log2 of the vertex-key segment length
_CHUNK, _SEG_BITS = 1 << 16, 15


def _leaf_chunks(m):
    """``(a, b)`` leaf ranges of at most ``_CHUNK`` leaves covering ``0 .. m``."""
    return [(a, min(m, a + _CHUNK)) for a in range(0, m, _CHUNK)]


def _starts(counts):
    """``[0, cumsum(counts)]`` (int64)."""
    start = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    return start


def _instances(counts, offset):
    """For ``counts[i]`` instances of item ``i`` reading table rows ``offset[i] + j``:
    ``(start (len+1,), item, row)`` of every instance, items in order (a vectorised
    ``for i: for j in range(counts[i])``).  Both by running sums of their steps, which
    is ~2x faster than ``np.repeat`` with counts (numpy 2.4)."""
    counts = np.asarray(counts, dtype=np.int64)
    start = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    total = int(start[-1])
    item = np.zeros(total, dtype=np.int64)
    row = np.ones(total, dtype=np.int64)
    if not total:
        return start, item, row
    ids = np.flatnonzero(counts)                 # items with instances
    s = start[ids]
    off = np.asarray(offset, dtype=np.int64)[ids]
    # item steps by the gap to the next item with instances where its run starts
    item[s[1:]] = np.diff(ids)
    item[0] = ids[0]
    np.cumsum(item, out=item)
    # row steps by 1 inside a run and jumps to the next run's offset at its start
    row[s[1:]] = off[1:] - off[:-1] - counts[ids[:-1]] + 1
    row[0] = off[0]
    np.cumsum(row, out=row)
    return start, item, row


#: leaf templates by (d, R, split faces, pointed faces): a pure function of the key, so
#: they are kept across calls (experiments triangulate many point sets of one dimension)
_TEMPLATE_CACHE: dict = {}
_TEMPLATE_CACHE_SIZE = 200_000


class _TemplateTables:
    """The templates of one triangulation as flat tables indexed by configuration."""

    def __init__(self, d):
        self.d = d
        self._parts = []

    @staticmethod
    def prepare_many(built, d):
        """One template's rows (independent of the run, so they are cached) for each of the templates ``built = [(labels, unoriented simplices, pos2)]``
        at once: their labels and simplices are stacked (labels renumbered apart), so
        orientation and the distinct edges take a few numpy calls in all."""
        n_lab = np.array([len(b[0]) for b in built], dtype=np.int64)
        n_simp = np.array([len(b[1]) for b in built], dtype=np.int64)
        l_off, s_off = _starts(n_lab), _starts(n_simp)
        total = int(l_off[-1])
        pos2 = np.concatenate([b[2] for b in built]).reshape(-1, d)
        simp = np.concatenate([b[1] + l_off[t] for t, b in enumerate(built)]).reshape(-1, d + 1)
        orient_simplices(simp, pos2)
        # distinct edges of every template (keys of distinct templates never meet), in
        # each template sorted by (u, v)
        ia, ib = _pairs(d + 1)
        a, b = simp[:, ia].ravel(), simp[:, ib].ravel()
        key = unique(np.minimum(a, b) * total + np.maximum(a, b))
        u, v = key // total, key % total
        e_off = np.searchsorted(u, l_off)
        lower = (pos2[u] + pos2[v]) == 0            # the edge lies on the leaf's lower face(s)
        inner = ~lower.any(axis=1)                  # owned by this leaf in any case
        out = []
        for t, (labels, _, _) in enumerate(built):
            l0, l1, s0, s1, e0, e1 = l_off[t], l_off[t + 1], s_off[t], s_off[t + 1], e_off[t], e_off[t + 1]
            is_pt = np.array([lab[0] == "p" for lab in labels], dtype=bool)
            grid = np.where(is_pt[:, None], 0, pos2[l0:l1] // 2)
            tu, tv, tin = u[e0:e1] - l0, v[e0:e1] - l0, inner[e0:e1]
            point_faces = [(j, lab[1]) for j, lab in enumerate(labels) if lab[0] == "p"]
            # owned edges between grid labels have a length fixed by the template (in
            # units of the leaf side over 2^R); those with a point label are measured
            gu, gv = tu[tin], tv[tin]
            at_pt = is_pt[gu] | is_pt[gv]
            dg = (grid[gu[~at_pt]] - grid[gv[~at_pt]]).astype(np.float64)
            glen = float(np.sqrt(np.einsum("ij,ij->i", dg, dg)).sum())
            out.append((is_pt, grid, simp[s0:s1] - l0, gu, gv, tu[~tin], tv[~tin],
                        lower[e0:e1][~tin], point_faces, glen, gu[at_pt], gv[at_pt]))
        return out

    def add(self, prepared, point_col):
        is_pt, grid, simp, u, v, lu, lv, lower, point_faces, glen, pu, pv = prepared
        pcol = np.full(len(is_pt), -1, dtype=np.int64)
        for j, face in point_faces:
            pcol[j] = point_col[face]
        self._parts.append((is_pt, grid, pcol, simp, u, v, lu, lv, lower, glen, pu, pv))

    def finish(self):
        d = self.d
        cols = list(zip(*self._parts)) if self._parts else [[]] * 12
        is_pt, grid, pcol, simp, u, v, lu, lv, lower, glen, pu, pv = cols

        def cat(a, shape, dtype):
            return np.concatenate(a) if len(a) else np.zeros(shape, dtype=dtype)

        def offsets(counts):
            return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)

        self.n_labels = np.array([len(x) for x in is_pt], dtype=np.int64)
        self.n_simplices = np.array([len(x) for x in simp], dtype=np.int64)
        self.n_edges = np.array([len(x) for x in u], dtype=np.int64)
        self.n_lower_edges = np.array([len(x) for x in lu], dtype=np.int64)
        self.label_offset, self.simplex_offset = offsets(self.n_labels), offsets(self.n_simplices)
        self.edge_offset, self.lower_edge_offset = offsets(self.n_edges), offsets(self.n_lower_edges)
        self.is_point = cat(is_pt, (0,), bool)
        self.grid = cat(grid, (0, d), np.int64)
        self.point_col = cat(pcol, (0,), np.int64)
        self.simplices = cat(simp, (0, d + 1), np.int64)
        self.edge_u, self.edge_v = cat(u, (0,), np.int64), cat(v, (0,), np.int64)
        self.lower_u, self.lower_v = cat(lu, (0,), np.int64), cat(lv, (0,), np.int64)
        self.lower = cat(lower, (0, d), bool)
        # for the total length: each template's owned grid-edge length (units of the
        # leaf side / 2^R) and its owned edges with a point label
        self.grid_length = np.array(glen, dtype=np.float64)
        self.n_point_edges = np.array([len(x) for x in pu], dtype=np.int64)
        self.point_edge_offset = offsets(self.n_point_edges)
        self.point_u, self.point_v = cat(pu, (0,), np.int64), cat(pv, (0,), np.int64)
        del self._parts


@lru_cache(maxsize=None)
def _pairs(k):
    """``np.triu_indices(k, 1)``, once per k."""
    return np.triu_indices(k, 1)


def _owned_edges(tab, conf, lab_start, vid, touched, simplices, simplex_leaf, points, tree):
    """Unique edges without a global sort: each edge is counted by the one leaf that
    contains the point just below its midpoint (midpoint - eps * (1, ..., 1); at the root's
    lower faces, just above).  That leaf contains the edge, since every simplex through
    the midpoint contains the edge; and only one leaf contains that point.  So a leaf
    owns its edges off its lower faces, and those on lower faces that are the root's."""
    _check_edge_tables(tab, lab_start, vid)
    ok = ~touched
    # the leaves' own edges, by chunks of leaves into the preallocated result
    cnt = np.where(ok, tab.n_edges[conf], 0)
    e_start = _starts(cnt)
    parts = _root_and_inserted_edges(tab, conf, lab_start, vid, touched, simplices, simplex_leaf, points, tree)
    start = int(e_start[-1])
    out = np.empty((start + sum(len(p[0]) for p in parts), 2), dtype=np.intp)
    def edge_chunk(ab):           # on threads: own rows of out
        a, b = ab
        _, eleaf, erow = _instances(cnt[a:b], tab.edge_offset[conf[a:b]])
        eleaf += a
        u, v = _edge_ends(lab_start, vid, eleaf, erow, tab.edge_u, tab.edge_v)
        e0, e1 = int(e_start[a]), int(e_start[b])
        if len(u) != e1 - e0:     # pragma: no cover - _instances makes sum(cnt[a:b]) rows
            raise RuntimeError("internal error: an edge chunk does not fill its rows")
        np.minimum(u, v, out=out[e0:e1, 0])
        np.maximum(u, v, out=out[e0:e1, 1])

    _threads.run(edge_chunk, _leaf_chunks(len(cnt)))
    for a, b in parts:
        np.minimum(a, b, out=out[start:start + len(a), 0])
        np.maximum(a, b, out=out[start:start + len(a), 1])
        start += len(a)
    return out


def _root_and_inserted_edges(tab, conf, lab_start, vid, touched, simplices, simplex_leaf, points, tree):
    """The owned edges that are not a leaf template's inner edges, as ``[(a, b), ...]``:
    those on the root's lower faces, and every owned edge of the leaves whose simplices
    came from stellar insertion (``touched``)."""
    parts = []
    at_root = ~touched & np.any(tree.leaf_anchor == 0, axis=1)
    if at_root.any():
        _, eleaf, erow = _instances(np.where(at_root, tab.n_lower_edges[conf], 0),
                                    tab.lower_edge_offset[conf])
        keep = ~np.any(np.take(tab.lower, erow, axis=0) & (np.take(tree.leaf_anchor, eleaf, axis=0) != 0), axis=1)
        parts.append(_edge_ends(lab_start, vid, eleaf[keep], erow[keep], tab.lower_u, tab.lower_v))
    if touched.any():
        g = _owned_edges_geometric(simplices, simplex_leaf, touched, points, tree)
        parts.append((g[:, 0], g[:, 1]))
    return parts


def _owned_length(tab, conf, lab_start, vid, touched, simplices, simplex_leaf, points, tree, R):
    """The total edge length without listing the edges, by the ownership rule of
    :func:`_owned_edges`.  An owned inner edge between two grid labels has the length
    its template gives it (in units of the leaf side over 2^R), so those sum per leaf
    as ``template length x leaf side``; only edges at a point label, on the root's
    lower faces or in stellar-inserted leaves are measured from coordinates (in 2-D
    about 40% of them).  Equal to ``edge_lengths.sum()`` up to rounding (the
    template lengths are the exact lengths of the grid positions), and independent
    of chunking and threads (one ``np.sum`` over an array in leaf order)."""
    _check_edge_tables(tab, lab_start, vid)
    ok = ~touched
    unit = np.ldexp(1.0, -(tree.leaf_level.astype(np.int64) + R))        # root units
    grid = float(np.dot(np.where(ok, tab.grid_length[conf], 0.0), unit)) * tree.root_size
    cnt = np.where(ok, tab.n_point_edges[conf], 0)
    e_start = _starts(cnt)
    parts = _root_and_inserted_edges(tab, conf, lab_start, vid, touched, simplices, simplex_leaf, points, tree)
    start = int(e_start[-1])
    lengths = np.empty(start + sum(len(p[0]) for p in parts), dtype=np.float64)
    scale = tree.root_size

    def length_chunk(ab):         # on threads: own slice of lengths
        a, b = ab
        _, eleaf, erow = _instances(cnt[a:b], tab.point_edge_offset[conf[a:b]])
        eleaf += a
        u, v = _edge_ends(lab_start, vid, eleaf, erow, tab.point_u, tab.point_v)
        lengths_into(points, u, v, scale, lengths[e_start[a]:e_start[b]])

    _threads.run(length_chunk, _leaf_chunks(len(cnt)))
    for a, b in parts:
        lengths_into(points, a, b, scale, lengths[start:start + len(a)])
        start += len(a)
    return grid + float(lengths.sum())


def _check_edge_tables(tab, lab_start, vid):
    """Raise unless every edge row of the template tables names labels of its own
    template and ``vid`` has one entry per label instance.  Then every index that
    :func:`_edge_ends` gathers is in range (a row ``r < n_edges[t]`` of an instantiated
    template ``t`` reads labels ``< n_labels[t]``, offset by the leaf's ``lab_start``),
    so its unbuffered ``mode="clip"`` gathers never clip.  O(table rows), not O(edges)."""
    if len(vid) != int(lab_start[-1]):      # pragma: no cover - one vertex id per label
        raise RuntimeError("internal error: vertex ids and label instances disagree")
    for u, v, n, off in ((tab.edge_u, tab.edge_v, tab.n_edges, tab.edge_offset),
                         (tab.lower_u, tab.lower_v, tab.n_lower_edges, tab.lower_edge_offset),
                         (tab.point_u, tab.point_v, tab.n_point_edges, tab.point_edge_offset)):
        t = np.repeat(np.arange(len(n)), n)
        if len(u) != len(t) or (len(t) and not np.array_equal(off, _starts(n)[:-1])):
            raise RuntimeError("internal error: an edge table's rows and counts disagree")  # pragma: no cover
        lim = tab.n_labels[t]
        if len(t) and not ((u >= 0) & (u < lim) & (v >= 0) & (v < lim)).all():
            raise RuntimeError("internal error: a template edge names a label outside its template")  # pragma: no cover


def _edge_ends(lab_start, vid, eleaf, erow, tab_u, tab_v):
    """Vertex ids ``(a, b)`` of the edge instances (leaf ``eleaf``, table row ``erow``);
    overwrites ``eleaf`` (10^7-row arrays: each buffer is reused once free).  The
    gathers are unbuffered (``mode="clip"`` with ``out``); their indices are in range
    by :func:`_check_edge_tables`."""
    base = np.take(lab_start, eleaf)
    u = np.take(tab_u, erow, out=eleaf, mode="clip")     # clip: no buffered copy of out
    u += base
    v = np.take(tab_v, erow)
    v += base
    a = np.take(vid, u, out=base, mode="clip")
    b = np.take(vid, v, out=u, mode="clip")
    return a, b


def _owned_edges_geometric(simplices, simplex_leaf, touched, points, tree):
    """The same ownership rule for leaves whose simplices came from stellar insertion,
    read off exact coordinates (vertices on a leaf face equal its float bound exactly).

    The distinct ``(leaf, i, j)`` triples are found by a sort on the leaf and the pair
    as two keys (:func:`ndtree._keys.lexsort2`: packed only when both fit in 62 bits,
    else a lexsort), exact for any number of leaves and vertices: a single packed
    ``(leaf * N + i) * N + j`` exceeds int64 once ``m N^2 > 2^63`` (10^6 points).
    Returns the owned pairs ``(k, 2)``, ``i < j``, sorted by leaf, then pair."""
    sel = touched[simplex_leaf]
    s, sl = simplices[sel], simplex_leaf[sel]
    ia, ib = _pairs(s.shape[1])
    a, b = s[:, ia].ravel(), s[:, ib].ravel()
    i = np.minimum(a, b).astype(np.int64, copy=False)
    j = np.maximum(a, b).astype(np.int64, copy=False)
    lf = np.repeat(sl.astype(np.int64, copy=False), len(ia))
    vb = max(1, (len(points) - 1).bit_length())
    order = lexsort2((i << vb) | j, lf) if 2 * vb <= 62 else np.lexsort((j, i, lf))
    lf, i, j = lf[order], i[order], j[order]
    first = np.ones(len(lf), dtype=bool)
    first[1:] = (lf[1:] != lf[:-1]) | (i[1:] != i[:-1]) | (j[1:] != j[:-1])
    lf, i, j = lf[first], i[first], j[first]
    lo = tree.leaf_lo[lf]
    lower = (points[i] == lo) & (points[j] == lo)
    own = np.all(~lower | (tree.leaf_anchor[lf] == 0), axis=1)
    return np.stack([i[own], j[own]], axis=1)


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


def _face_signatures(faces, pfaces, split_bits, point_bits, d, R, m, leaves):
    """For each depth-0 face of the leaf box, an id per leaf of ``leaves`` (the
    configurations' representatives) of the split / point status restricted to that
    face's closure (the memo key of its triangulation); ``ids[i]`` is that of ``leaves[i]``."""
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
        out[f] = _row_signatures(rows, cols, len(leaves))[0]
    return out


def _grid_vertex_keys(anchor, shift, tab, R, corner_keys, leaf, row):
    """Grid vertices ``(anchor << shift) + (grid << (shift - R))`` of label instances
    (leaf ``leaf[k]``, template row ``row[k]``): their Morton keys at level G when they
    fit in int64, else the fine coordinate rows ``(k, d)``.

    ``corner_keys[l, c]`` is the key of leaf l's corner ``anchor + c`` (c in {0, 1}^d,
    row-major); a label with coordinate ``2**R`` (the upper face) on the axes of c and
    below on the others is that corner's key OR the label's remaining offset, since the
    offset's bits lie below the corner's (no carries)."""
    d = anchor.shape[1]
    sh = np.take(shift, leaf)
    if corner_keys is None:
        return ((np.take(anchor, leaf, axis=0) << sh[:, None])
                + (np.take(tab.grid, row, axis=0) << (sh - R)[:, None]))
    upper = tab.grid == (1 << R)
    corner = (upper * (1 << np.arange(d - 1, -1, -1))).sum(axis=1)
    low = morton_keys(np.where(upper, 0, tab.grid), R + 1)
    sh -= R
    sh *= d
    key = np.take(low, row)
    key <<= sh
    flat = np.left_shift(leaf, d, out=sh)          # corner_keys has 2^d columns
    tmp = np.take(corner, row)
    flat += tmp
    key |= np.take(corner_keys.ravel(), flat, out=tmp, mode="clip")     # clip: out unbuffered
    return key


def _fine_of_codes(tree, leaf, lo_local, R, G):
    A, L = np.take(tree.leaf_anchor, leaf, axis=0), tree.leaf_level[leaf]
    return (A << (G - L)[:, None]) + (lo_local << (G - L - R)[:, None])
