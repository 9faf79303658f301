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
from ._keys import pack_rows, row_ids, unique, unpack_rows
from ._tolerances import MAX_GRID_BITS
from .templates import TemplateBuilder, centre2, cube_faces, face_code, face_code_of, subdivision_faces
from .stellar import insert_points
from .tree import BALANCE_MODES, _build
from .triangulation import Triangulation

__all__ = ["triangulate", "triangulate_tree"]


def triangulate(points, *, truncate: bool = False, balance: str = "face") -> Triangulation:
    """Conforming simplicial triangulation of the root cube of ``points``' 2^d-tree.

    Parameters
    ----------
    points : (n, d) array_like
        Distinct finite points, n >= 2, any d >= 1.
    truncate : bool
        Use the truncated tree (Section 3.1): boxes of side <= root_size / n are
        not split and are triangulated with all their points as vertices.
    balance : {"face", "full"}

    Returns
    -------
    Triangulation
        ``points[:n]`` is the input, bitwise; simplices cover the root cube.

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
    tree = _build(pts, bool(truncate), balance)
    return triangulate_tree(tree, pts)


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
    """(m, F) split bits of the leaf's own faces (depth 0), by sorted neighbour queries."""
    d, m = tree.dim, tree.n_leaves
    offs, inc = _offset_face_incidence(d, R)
    nb = np.zeros((m, len(offs)), dtype=bool)
    A, L = tree.leaf_anchor, tree.leaf_level
    sets = tree._split_levels
    for level in unique(L):
        level = int(level)
        if level >= len(sets) or not len(sets[level]):
            continue
        rows = np.flatnonzero(L == level)
        cs = sets[level]
        if cs.keys is not None and cs.bits == level and not cs.origin.any():
            bits = cs.bits
            key = pack_rows(A[rows], bits)
            order = np.argsort(key)
            key, rows_s = key[order], rows[order]
            a = A[rows_s]
            for oi, o in enumerate(offs):
                q = key + sum(int(o[i]) << (bits * (d - 1 - i)) for i in range(d))
                pos = np.searchsorted(cs.keys, q)
                pos[pos == len(cs.keys)] = 0
                hit = cs.keys[pos] == q
                b = a + o
                hit &= np.all((b >= 0) & (b < (1 << level)), axis=1)
                nb[rows_s, oi] = hit
        else:
            for oi, o in enumerate(offs):
                nb[rows, oi] = cs.contains(A[rows] + o)
    return (nb.astype(np.uint8) @ inc.astype(np.uint8)) > 0


def _face_split_queries(tree, face, R, rows):
    """Cells whose split status decides sub-face ``face`` (depth >= 1) of leaves ``rows``:
    the level-(l+j) cells containing it.  Returns (row, level, cell anchors)."""
    lo, j, free = face
    d = tree.dim
    A = tree.leaf_anchor[rows]
    glo = (A << j) + np.array(lo, dtype=np.int64) // (1 << (R - j))
    fixed = [ax for ax in range(d) if ax not in free]
    side = 1 << R
    out_rows, out_cells = [], []
    for shift in itertools.product((-1, 0), repeat=len(fixed)):
        # cells inside the leaf itself are never split: skip them
        outside = any((s == -1 and lo[ax] == 0) or (s == 0 and lo[ax] == side)
                      for ax, s in zip(fixed, shift))
        if not outside:
            continue
        cell = glo.copy()
        for ax, s in zip(fixed, shift):
            cell[:, ax] += s
        out_rows.append(rows)
        out_cells.append(cell)
    if not out_rows:
        return rows[:0], tree.leaf_level[rows[:0]], np.zeros((0, d), dtype=np.int64)
    rows = np.concatenate(out_rows)
    return rows, tree.leaf_level[rows] + j, np.concatenate(out_cells)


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


def _split_lookup(tree, levels, cells):
    """Membership of cells (at various levels) in the tree's split sets."""
    out = np.zeros(len(cells), dtype=bool)
    sets = tree._split_levels
    for lv in unique(levels):
        lv = int(lv)
        if lv < len(sets) and len(sets[lv]):
            sel = np.flatnonzero(levels == lv)
            out[sel] = sets[lv].contains(cells[sel])
    return out


class SparseBits:
    """True entries ``(row, col)`` of a sparse boolean matrix, with exact vectorised lookup."""

    def __init__(self, rows, cols, n_cols):
        self.n_cols = max(int(n_cols), 1)
        key = unique(np.asarray(rows, dtype=np.int64) * self.n_cols + np.asarray(cols, dtype=np.int64))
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
        order = np.argsort(cols, kind="stable")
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
        q_col, q_rows, q_lev, q_cells = [], [], [], []
        for gi, g in enumerate(items):
            r, lv, cells = _face_split_queries(tree, g, R, unique(np.concatenate(need[g])))
            q_col.append(np.full(len(r), gi))
            q_rows.append(r)
            q_lev.append(lv)
            q_cells.append(cells)
        q_col, q_rows = np.concatenate(q_col), np.concatenate(q_rows)
        hit = _split_lookup(tree, np.concatenate(q_lev), np.concatenate(q_cells))
        new_col = np.empty(len(items), dtype=np.int64)
        for gi, g in enumerate(items):
            if g not in index:
                index[g] = len(faces)
                faces.append(g)
            new_col[gi] = index[g]
        rows, cols = q_rows[hit], new_col[q_col[hit]]
        all_rows.append(rows)     # each round is one depth deeper: no face is reached twice
        all_cols.append(cols)
    bits = SparseBits(np.concatenate(all_rows), np.concatenate(all_cols), len(faces))
    return faces, bits


def _row_signatures(rows, cols, m):
    """Exact ids of the per-row sets of True columns: ``(ids (m,), first row of each id)``."""
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    distinct = unique(cols)
    if len(distinct) <= 62:
        # few distinct columns (always in 2-D): a bitmask per row is an exact signature
        bit = np.searchsorted(distinct, cols)
        code = np.zeros(m, dtype=np.int64)
        np.bitwise_or.at(code, rows, np.left_shift(1, bit).astype(np.int64))
        _, first, inv = unique(code, return_index=True, return_inverse=True)
        return inv, first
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
    holding the point in its relative interior.  Returns pid, leaf, carrier code,
    carrier dim, lo (local), depth, free mask."""
    pid, leaf, sig, codes, _ = tree._incidence
    d = tree.dim
    codes = codes.astype(np.int64)
    k = len(pid)
    depth = np.zeros(k, dtype=np.int64)
    face_codes = np.array([face_code_of(f, d, R) for f in faces], dtype=np.int64)
    order = np.argsort(face_codes)
    sorted_codes = face_codes[order]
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
        fc = face_code(lo[rows], depth[rows], free[rows], d, R)
        dim = free[rows].sum(axis=1)
        pos = np.searchsorted(sorted_codes, fc)
        pos[pos >= len(sorted_codes)] = 0
        known = (sorted_codes[pos] == fc) if len(sorted_codes) else np.zeros(len(rows), bool)
        col = order[pos] if len(sorted_codes) else pos
        is_split = known & (dim > 0) & (dim < d)
        is_split[is_split] = split_bits.get(leaf[rows[is_split]], col[is_split])
        active[rows[~is_split]] = False
        if not active.any():
            break
    fc = face_code(lo, depth, free, d, R)
    return pid, leaf, fc, free.sum(axis=1), lo, depth, free


# ----------------------------------------------------------------------------------------


def triangulate_tree(tree, pts) -> Triangulation:
    """Triangulate the leaves of a tree built by :func:`ndtree.build` from ``pts``."""
    d, m, n = tree.dim, tree.n_leaves, len(pts)
    R = tree._incidence[4]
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
    order = np.lexsort((pid[pk], pface_inv, leaf[pk]))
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
    fp_order = np.argsort(fp_key)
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
    face_sig = _face_signatures(faces, pfaces, split_bits, point_bits, d, R, m)
    builder = TemplateBuilder(d, R)
    by_conf = np.argsort(conf_inv, kind="stable")
    bounds = np.searchsorted(conf_inv[by_conf], np.arange(len(conf_first) + 1))
    blocks = []             # (rows, template simplices, vertex ids, is_point) per configuration
    fine_blocks = []        # fine grid coordinates of the grid labels, per configuration
    for t, r0 in enumerate(conf_first):
        split = frozenset(faces[i] for i in split_bits.cols_of(r0))
        pfs = point_bits.cols_of(r0)
        pointed_set = frozenset(pfaces[i] for i in pfs)
        labels, simp = builder.build(split, pointed_set, {f: ids[r0] for f, ids in face_sig.items()})
        rows = by_conf[bounds[t]:bounds[t + 1]]
        is_pt = np.array([lab[0] == "p" for lab in labels])
        grid_local = np.array([lab[1] for lab in labels if lab[0] != "p"], dtype=np.int64).reshape(-1, d)
        # grid vertices: fine coordinates of the leaf corner plus the local offset
        lv = (G - L[rows])[:, None, None]
        fine_blocks.append(((A[rows][:, None, :] << lv) + (grid_local[None] << (lv - R))).reshape(-1, d))
        vid = np.full((len(rows), len(labels)), -1, dtype=np.int64)
        if is_pt.any():
            col_of = {pfaces[i]: i for i in pfs}
            pcols = np.array([col_of[lab[1]] for lab in labels if lab[0] == "p"], dtype=np.int64)
            q = rows[:, None].astype(np.int64) * max(1, len(pface_codes)) + pcols[None, :]
            pos = np.searchsorted(fp_key, q.ravel())
            vid[:, is_pt] = fp_val[pos].reshape(len(rows), -1)
        pos2 = np.array([centre2(lab[1], R) if lab[0] == "p" else tuple(2 * x for x in lab[1])
                         for lab in labels], dtype=np.int64).reshape(len(labels), d)
        blocks.append((rows, simp, vid, is_pt, pos2))

    # --- vertex identity -----------------------------------------------------------------
    # One int64 key per grid-vertex instance (fine coordinates packed row-major); the
    # distinct keys by a value sort, each instance's rank by a search.  The blocks list
    # leaves in Morton order, so the searches walk the sorted keys nearly in order.
    block_keys = [pack_rows(f, G + 1) for f in fine_blocks]
    corner_fine = _fine_of_codes(tree, leaf[corner], flo[corner], R, G)
    corner_key = pack_rows(corner_fine, G + 1)
    packed = corner_key is not None and all(k is not None for k in block_keys)
    if not packed:
        # too wide to pack (deep trees in high d): exact row ranks
        ids = row_ids(*fine_blocks, corner_fine, bits=G + 1)
        block_keys, corner_key = list(ids[:-1]), ids[-1]
    uniq = np.concatenate(block_keys) if block_keys else np.zeros(0, np.int64)
    uniq.sort()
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
    # coordinates of the Steiner grid vertices, from their keys
    if packed:
        steiner_fine = unpack_rows(uniq[steiner], G + 1, d)
    else:
        all_fine = np.concatenate(fine_blocks)
        all_ids = np.concatenate(block_keys)
        rep = np.empty(len(uniq), dtype=np.int64)
        rep[all_ids] = np.arange(len(all_ids))
        steiner_fine = all_fine[rep[steiner]]
    steiner_xyz = tree.grid_to_float(steiner_fine, G)
    points_out = np.concatenate([pts, steiner_xyz.reshape(-1, d)])

    simplices, simplex_leaf = [], []
    for (rows, simp, vid, is_pt, _), keys in zip(blocks, block_keys):
        vid[:, ~is_pt] = vert_of_grid[np.searchsorted(uniq, keys)].reshape(len(rows), -1)
        simplices.append(vid[:, simp].reshape(-1, d + 1))
        simplex_leaf.append(np.repeat(rows, len(simp)))
    simplices = np.concatenate(simplices)
    simplex_leaf = np.concatenate(simplex_leaf)
    if len(extra_rows):
        simplices, simplex_leaf = insert_points(points_out, simplices, simplex_leaf, tree,
                                                pid[extra_rows], leaf[extra_rows], fdim[extra_rows])
    touched = np.zeros(m, dtype=bool)
    touched[leaf[extra_rows]] = True
    tri = Triangulation(points_out, simplices, n, tree=tree, variant="ndtree", copy=False,
                        edges_fn=lambda: _owned_edges(blocks, touched, simplices, simplex_leaf,
                                                      points_out, tree, R))
    tri.simplex_leaf = simplex_leaf
    tri.simplex_leaf.setflags(write=False)
    return tri


def _local_edges(simp, nl):
    k = simp.shape[1]
    ia, ib = np.triu_indices(k, 1)
    a, b = simp[:, ia].ravel(), simp[:, ib].ravel()
    key = unique(np.minimum(a, b) * nl + np.maximum(a, b))
    return key // nl, key % nl


def _owned_edges(blocks, touched, simplices, simplex_leaf, points, tree, R):
    """Unique edges without a global sort: each edge is counted by the one leaf that
    contains the point just below its midpoint (midpoint - eps * (1, ..., 1); at the root's
    lower faces, just above).  That leaf contains the edge, since every simplex through
    the midpoint contains the edge; and only one leaf contains that point."""
    A = tree.leaf_anchor
    out = []
    for rows, simp, vid, _, pos2 in blocks:
        keep = ~touched[rows]
        rows, vid = rows[keep], vid[keep]
        if not len(rows):
            continue
        u, v = _local_edges(simp, len(pos2))
        lower = (pos2[u] + pos2[v]) == 0                 # the edge lies on the leaf's lower face
        always = ~lower.any(axis=1)
        out.append(np.stack([vid[:, u[always]].ravel(), vid[:, v[always]].ravel()], axis=1))
        if not always.all():
            lw = lower[~always]
            at_root = A[rows] == 0                       # lower face on the root boundary
            own = np.all(~lw[None] | at_root[:, None, :], axis=2)
            r, e = np.nonzero(own)
            uu, vv = u[~always][e], v[~always][e]
            out.append(np.stack([vid[r, uu], vid[r, vv]], axis=1))
    if touched.any():
        out.append(_owned_edges_geometric(simplices, simplex_leaf, touched, points, tree))
    e = np.concatenate(out) if out else np.zeros((0, 2), dtype=np.intp)
    lo = np.minimum(e[:, 0], e[:, 1])
    np.maximum(e[:, 0], e[:, 1], out=e[:, 1])
    e[:, 0] = lo
    return e


def _owned_edges_geometric(simplices, simplex_leaf, touched, points, tree):
    """The same ownership rule for leaves whose simplices came from stellar insertion,
    read off exact coordinates (vertices on a leaf face equal its float bound exactly)."""
    sel = touched[simplex_leaf]
    s, sl = simplices[sel], simplex_leaf[sel]
    k = s.shape[1]
    ia, ib = np.triu_indices(k, 1)
    a, b = s[:, ia].ravel(), s[:, ib].ravel()
    lf = np.repeat(sl, len(ia))
    N = len(points)
    key = unique((lf.astype(np.int64) * N + np.minimum(a, b)) * N + np.maximum(a, b))
    lf, i, j = key // (N * N), (key // N) % N, key % N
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


def _face_signatures(faces, pfaces, split_bits, point_bits, d, R, m):
    """For each depth-0 face of the leaf box, an id per leaf of the split / point
    status restricted to that face's closure (the memo key of its triangulation)."""
    out = {}
    roots = list(cube_faces(d, R))
    if not roots:
        return out
    sin = _contained(roots, faces, d, R) if faces else np.zeros((len(roots), 0), bool)
    pin = _contained(roots, pfaces, d, R) if pfaces else np.zeros((len(roots), 0), bool)
    nf = len(faces)
    for r, f in enumerate(roots):
        s_ok = sin[r][split_bits.cols] if nf else np.zeros(0, bool)
        p_ok = pin[r][point_bits.cols] if len(pfaces) else np.zeros(0, bool)
        rows = np.concatenate([split_bits.rows[s_ok], point_bits.rows[p_ok]])
        cols = np.concatenate([split_bits.cols[s_ok], point_bits.cols[p_ok] + nf])
        out[f] = _row_signatures(rows, cols, m)[0]
    return out


def _fine_of_codes(tree, leaf, lo_local, R, G):
    A, L = tree.leaf_anchor[leaf], tree.leaf_level[leaf]
    return (A << (G - L)[:, None]) + (lo_local << (G - L - R)[:, None])
