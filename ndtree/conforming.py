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

import numpy as np

from ._input import as_points, check_option
from ._keys import pack_rows, row_ids
from ._tolerances import MAX_GRID_BITS
from .templates import TemplateBuilder, cube_faces, face_code, face_code_of, subdivision_faces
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


def _depth0_split_bits(tree, faces, R):
    """(m, F) split bits of the leaf's own faces (depth 0), by sorted neighbour queries."""
    d, m = tree.dim, tree.n_leaves
    offs = _neighbour_offsets(d)
    # which offsets touch which face: the face's fixed axes take the side, free axes stay 0
    side = 1 << R
    inc = np.zeros((len(offs), len(faces)), dtype=bool)
    for fi, (lo, _, free) in enumerate(faces):
        for oi, o in enumerate(offs):
            ok = True
            for ax in range(d):
                if ax in free:
                    ok &= o[ax] == 0
                elif lo[ax] == 0:
                    ok &= o[ax] in (-1, 0)
                else:
                    ok &= o[ax] in (0, 1)
            inc[oi, fi] = ok
    nb = np.zeros((m, len(offs)), dtype=bool)
    A, L = tree.leaf_anchor, tree.leaf_level
    sets = tree._split_levels
    for level in np.unique(L):
        level = int(level)
        if level >= len(sets) or not len(sets[level]):
            continue
        rows = np.flatnonzero(L == level)
        cs = sets[level]
        if cs.keys is not None:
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


def _face_split_bits(tree, face, R, rows):
    """Split bits of sub-face ``face`` (depth >= 1) for leaves ``rows``."""
    lo, j, free = face
    d = tree.dim
    A, L = tree.leaf_anchor[rows], tree.leaf_level[rows]
    unit = 1 << (R - j)
    glo = (A << j) + np.array(lo, dtype=np.int64) // unit
    fixed = [ax for ax in range(d) if ax not in free]
    out = np.zeros(len(rows), dtype=bool)
    sets = tree._split_levels
    for lv in np.unique(L + j):
        lv = int(lv)
        if lv >= len(sets) or not len(sets[lv]):
            continue
        sel = np.flatnonzero(L + j == lv)
        for shift in itertools.product((-1, 0), repeat=len(fixed)):
            cell = glo[sel].copy()
            for ax, s in zip(fixed, shift):
                cell[:, ax] += s
            out[sel] |= sets[lv].contains(cell)
    return out


def _split_configuration(tree, R):
    """Registry of queried faces and the (m, C) split-bit matrix (the BFS of split faces)."""
    d, m = tree.dim, tree.n_leaves
    faces = list(cube_faces(d, R))
    bits = [col for col in _depth0_split_bits(tree, faces, R).T] if faces else []
    index = {f: i for i, f in enumerate(faces)}
    frontier = list(range(len(faces)))
    while frontier:
        # children of split faces, needed exactly for the leaves where a parent is split
        need = {}
        for ci in frontier:
            if not bits[ci].any():
                continue
            for g in subdivision_faces(faces[ci], R):
                need[g] = need.get(g, np.zeros(m, dtype=bool)) | bits[ci]
        frontier = []
        for g, mask in sorted(need.items()):
            rows = np.flatnonzero(mask)
            col = np.zeros(m, dtype=bool)
            col[rows] = _face_split_bits(tree, g, R, rows)
            if g in index:                      # reached from several parents
                bits[index[g]] |= col
                continue
            index[g] = len(faces)
            faces.append(g)
            bits.append(col)
            frontier.append(index[g])
    matrix = np.stack(bits, axis=1) if bits else np.zeros((m, 0), dtype=bool)
    return faces, index, matrix


# ----------------------------------------------------------------------------------------
# points: the face that carries each (point, leaf) incidence


def _carriers(tree, R, faces, index, split_bits):
    """Carrier face of every incidence: the unsplit face (of the leaf's subdivision)
    holding the point in its relative interior.  Returns pid, leaf, carrier code,
    carrier dim, lo (local), depth, free mask."""
    pid, leaf, sig, codes, _ = tree._incidence
    d = tree.dim
    top = 2 << R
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
        is_split[is_split] = split_bits[leaf[rows[is_split]], col[is_split]]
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
    faces, index, split_bits = _split_configuration(tree, R)

    # --- points -------------------------------------------------------------------------
    pid, leaf, fcode, fdim, flo, fdepth, ffree = _carriers(tree, R, faces, index, split_bits)
    corner = fdim == 0
    pointed = ~corner
    # first (lowest-numbered) point of each (leaf, carrier face); the others are inserted later
    pk = np.flatnonzero(pointed)
    pface_codes, pface_inv = np.unique(fcode[pk], return_inverse=True)
    pface_inv = pface_inv.reshape(-1)
    order = np.lexsort((pid[pk], pface_inv, leaf[pk]))
    pk_sorted = pk[order]
    grp_leaf, grp_face = leaf[pk_sorted], pface_inv[order]
    first = np.ones(len(pk_sorted), dtype=bool)
    first[1:] = (grp_leaf[1:] != grp_leaf[:-1]) | (grp_face[1:] != grp_face[:-1])
    first_rows = pk_sorted[first]
    extra_rows = pk_sorted[~first]
    point_bits = np.zeros((m, len(pface_codes)), dtype=bool)
    point_bits[leaf[first_rows], pface_inv[order][first]] = True
    first_pid = {}
    # (leaf, point column) -> first point id, as a dense lookup through sorted keys
    fp_key = leaf[first_rows].astype(np.int64) * max(1, len(pface_codes)) + pface_inv[order][first]
    fp_val = pid[first_rows]
    fp_order = np.argsort(fp_key)
    fp_key, fp_val = fp_key[fp_order], fp_val[fp_order]
    # carrier faces by column, for the templates
    pfaces = []
    for code in pface_codes:
        r = pk[np.searchsorted(fcode[pk], code) if False else np.flatnonzero(fcode[pk] == code)[0]]
        pfaces.append((tuple(int(x) for x in flo[r]), int(fdepth[r]),
                       tuple(int(ax) for ax in np.flatnonzero(ffree[r]))))

    # --- configurations -----------------------------------------------------------------
    sig = np.concatenate([split_bits, point_bits], axis=1)
    packed = np.packbits(sig, axis=1) if sig.shape[1] else np.zeros((m, 1), dtype=np.uint8)
    packed = np.ascontiguousarray(packed)
    void = packed.view(np.dtype((np.void, packed.shape[1]))).ravel()
    _, conf_first, conf_inv = np.unique(void, return_index=True, return_inverse=True)
    conf_inv = conf_inv.reshape(-1)

    # --- instantiate templates ----------------------------------------------------------
    A, L = tree.leaf_anchor, tree.leaf_level
    simplex_blocks, leaf_blocks = [], []
    grid_blocks = []        # fine coordinates of the grid vertices referenced, per block
    label_kind = []         # per block: (is_point (s, d+1) bool, vertex ids or grid index)
    face_sig = _face_signatures(faces, pfaces, split_bits, point_bits, d, R)
    builder = TemplateBuilder(d, R)
    for t, r0 in enumerate(conf_first):
        split = frozenset(faces[i] for i in np.flatnonzero(split_bits[r0]))
        pfs = np.flatnonzero(point_bits[r0])
        pointed_set = frozenset(pfaces[i] for i in pfs)
        labels, simp = builder.build(split, pointed_set, {f: ids[r0] for f, ids in face_sig.items()})
        rows = np.flatnonzero(conf_inv == t)
        nl = len(labels)
        is_pt = np.array([lab[0] == "p" for lab in labels])
        local = np.array([lab[1] if lab[0] != "p" else (0,) * d for lab in labels],
                         dtype=np.int64).reshape(nl, d)
        col_of = {f: i for i, f in zip(pfs, (pfaces[i] for i in pfs))}
        pcols = np.array([col_of[lab[1]] if lab[0] == "p" else -1 for lab in labels], dtype=np.int64)
        # vertex ids per (leaf, label): grid vertices get fine coordinates; points their id
        shift = (G - L[rows] - R)[:, None, None]
        fine = (A[rows][:, None, :] << (G - L[rows])[:, None, None]) + (local[None] << shift)
        vid = np.full((len(rows), nl), -1, dtype=np.int64)
        if is_pt.any():
            q = rows[:, None].astype(np.int64) * max(1, len(pface_codes)) + pcols[None, is_pt]
            pos = np.searchsorted(fp_key, q.ravel())
            vid[:, is_pt] = fp_val[pos].reshape(len(rows), -1)
        simplex_blocks.append((rows, simp, vid, fine, is_pt))

    # --- vertex identity -----------------------------------------------------------------
    all_fine = np.concatenate([b[3][:, ~b[4], :].reshape(-1, d) for b in simplex_blocks])
    corner_fine = _fine_of_codes(tree, leaf[corner], flo[corner], R, G)
    (gid_all, gid_corner) = row_ids(all_fine, corner_fine, bits=G + 1)
    uniq, inv = np.unique(gid_all, return_inverse=True)
    inv = inv.reshape(-1)
    vert_of_grid = np.full(len(uniq), -1, dtype=np.int64)
    # grid positions occupied by input points become those points
    pos = np.searchsorted(uniq, gid_corner)
    ok = (pos < len(uniq))
    ok[ok] &= uniq[pos[ok]] == gid_corner[ok]
    vert_of_grid[pos[ok]] = pid[corner][ok]
    steiner = np.flatnonzero(vert_of_grid < 0)
    vert_of_grid[steiner] = n + np.arange(len(steiner))
    # coordinates of Steiner grid vertices: one representative fine row each
    rep = np.empty(len(uniq), dtype=np.int64)
    rep[inv] = np.arange(len(inv))
    steiner_fine = all_fine[rep[steiner]]
    steiner_xyz = tree.grid_to_float(steiner_fine, G)
    points_out = np.concatenate([pts, steiner_xyz.reshape(-1, d)])

    simplices, simplex_leaf, start = [], [], 0
    for rows, simp, vid, fine, is_pt in simplex_blocks:
        cnt = len(rows) * int((~is_pt).sum())
        vid[:, ~is_pt] = vert_of_grid[inv[start:start + cnt]].reshape(len(rows), -1)
        start += cnt
        simplices.append(vid[:, simp].reshape(-1, d + 1))
        simplex_leaf.append(np.repeat(rows, len(simp)))
    simplices = np.concatenate(simplices)
    simplex_leaf = np.concatenate(simplex_leaf)
    if len(extra_rows):
        simplices, simplex_leaf = insert_points(points_out, simplices, simplex_leaf, tree,
                                                pid[extra_rows], leaf[extra_rows], fdim[extra_rows])
    order = np.argsort(simplex_leaf, kind="stable")      # simplices grouped by leaf, Morton order
    tri = Triangulation(points_out, simplices[order], n, tree=tree, variant="ndtree")
    tri.simplex_leaf = simplex_leaf[order]
    tri.simplex_leaf.setflags(write=False)
    return tri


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


def _face_signatures(faces, pfaces, split_bits, point_bits, d, R):
    """For each depth-0 face of the leaf box, an id per leaf of the split / point
    status restricted to that face's closure (the memo key of its triangulation)."""
    out = {}
    roots = list(cube_faces(d, R))
    if not roots:
        return out
    sin = _contained(roots, faces, d, R) if faces else np.zeros((len(roots), 0), bool)
    pin = _contained(roots, pfaces, d, R) if pfaces else np.zeros((len(roots), 0), bool)
    for r, f in enumerate(roots):
        sub = np.concatenate([split_bits[:, sin[r]], point_bits[:, pin[r]]], axis=1)
        if sub.shape[1] == 0:
            out[f] = np.zeros(len(split_bits), dtype=np.int64)
            continue
        packed = np.ascontiguousarray(np.packbits(sub, axis=1))
        void = packed.view(np.dtype((np.void, packed.shape[1]))).ravel()
        out[f] = np.unique(void, return_inverse=True)[1].reshape(-1)
    return out


def _fine_of_codes(tree, leaf, lo_local, R, G):
    A, L = tree.leaf_anchor[leaf], tree.leaf_level[leaf]
    return (A << (G - L)[:, None]) + (lo_local << (G - L - R)[:, None])
