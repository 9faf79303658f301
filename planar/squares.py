"""Triangulating the squares of a planar quadtree (Section 2.1, Section 3.1).

Each square is triangulated with the minimum-length triangulation of its boundary
points -- corners, the midpoints that smaller neighbours put on its sides, input
points on its sides -- and its input point, grouped by boundary configuration:

* empty squares: the per-configuration table of :func:`planar.minlength.empty_square_table`
  (16 midpoint configurations);
* squares holding one input point: the vectorised dynamic program of
  :func:`planar.minlength.min_length_triangulations`, one batch per configuration;
* truncated squares holding several points (Theorem 3): the empty square's table
  triangulation, then every point inserted by exact stellar subdivision (ndtree's
  :func:`~ndtree.stellar.insert_points`, Lemma 4: any triangulation of the k points
  costs O(k s)), then Lawson flips to the Delaunay triangulation constrained to the
  square (:func:`planar.flips.delaunay_flips`).

Conformity: the vertices on a shared side are the same from both squares -- the
grid vertices on it (corners; the midpoint of the larger square's side, which is a
corner of the smaller) and the input points on it (a point on a side lies in both
closed squares) -- and each square keeps its sides as edges subdivided exactly by
those vertices.

Vertex identity is exact: grid vertices are keyed by integer positions at level
``depth + 1``; an input point at a grid position takes that vertex's place.
Geometry is decided exactly in the construction frame, where the tree classified
the points (Section 3 rotates the input).  The output keeps the input bitwise and
maps Steiner points back, which can leave a sliver at an input point within
rounding of a square side inverted; :func:`planar.repair.repair_inverted` flips
those away and the validator checks the delivered result.
"""
from __future__ import annotations

import numpy as np

from ndtree._keys import unique
from ndtree.stellar import insert_points

from .minlength import empty_square_table, min_length_triangulations
from .quadtree import N_SLOTS, SLOT_POS, SLOT_SIDES, SquareTree, leaf_slots

__all__ = ["SquareMesh", "triangulate_squares", "triangulate_multi", "lemma1_ratio"]

_GRID_SLOTS = np.arange(0, N_SLOTS, 2)          # corners (4 i) and midpoints (4 i + 2)
_HALF = SLOT_POS // 4                             # slot positions in half-sides (grid slots only)


class SquareMesh:
    """Vertices of the squares: slot table, input incidences and Steiner coordinates."""

    def __init__(self, st: SquareTree, points: np.ndarray):
        self.st = st
        t = st.tree
        q = len(st.leaves)
        self.q = q
        n = len(points)
        self.n = n
        mids, inc_pid, inc_row, inc_slot = leaf_slots(st)
        self.mids = mids
        self.inc_pid, self.inc_row, self.inc_slot = inc_pid, inc_row, inc_slot
        self.count = np.bincount(inc_row, minlength=q)
        # present[r, s]: slot s is a vertex of square r
        present = np.zeros((q, N_SLOTS), dtype=bool)
        present[:, 0::4] = True
        present[:, 2::4] = mids
        on_grid = (inc_slot >= 0) & (inc_slot % 2 == 0)
        present[inc_row[on_grid], inc_slot[on_grid]] = True
        single = self.count[inc_row] == 1
        odd = (inc_slot >= 0) & (inc_slot % 2 == 1) & single
        present[inc_row[odd], inc_slot[odd]] = True
        self.present = present
        # grid keys of every present grid slot (level depth + 1, half-side units)
        depth = t.depth
        lvl = t.leaf_level[st.leaves]
        anc = t.leaf_anchor[st.leaves]
        rr, ss = np.nonzero(present[:, _GRID_SLOTS])
        ss = _GRID_SLOTS[ss]
        shift = (depth - lvl[rr])[:, None]
        keys = (2 * anc[rr] + _HALF[ss]) << shift
        n_keys, inv, first = _row_ids(keys, depth + 2)
        # input points at grid positions claim those vertices
        claim = np.full(n_keys, -1, dtype=np.int64)
        gi = np.flatnonzero(on_grid)
        if len(gi):
            claim[inv[_match(rr, ss, inc_row[gi], inc_slot[gi])]] = inc_pid[gi]
        free = claim < 0
        steiner_of_key = np.full(n_keys, -1, dtype=np.int64)
        steiner_of_key[free] = n + np.arange(int(free.sum()))
        vert_of_key = np.where(free, steiner_of_key, claim)
        slot_vertex = np.full((q, N_SLOTS), -1, dtype=np.int64)
        slot_vertex[rr, ss] = vert_of_key[inv]
        slot_vertex[inc_row[odd], inc_slot[odd]] = inc_pid[odd]
        self.slot_vertex = slot_vertex
        # Steiner coordinates: one representative grid key per Steiner vertex
        rep = keys[first[free]]
        frame_xy = t.grid_to_float(rep, depth + 1) if len(rep) else np.zeros((0, 2))
        # construction happens in the frame (where the tree classified the points);
        # `points` is the output: the input bitwise, Steiner points mapped back
        self.work = np.concatenate([st.frame_points, frame_xy])
        self.points = np.concatenate([points, st.frame.from_frame(frame_xy)])
        interior = (inc_slot < 0) & single
        self.interior_pid = np.full(q, -1, dtype=np.int64)
        self.interior_pid[inc_row[interior]] = inc_pid[interior]


def _row_ids(keys, bits):
    """Ids of the rows of ``keys (k, 2)`` (entries < 2**bits), sort-based: returns the
    number of distinct rows, the id of each row, and one row index per id."""
    if not len(keys):
        return 0, np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    if 2 * bits <= 62:                      # one int64 per row: a plain sort
        flat = (keys[:, 0] << bits) | keys[:, 1]
        order = np.argsort(flat)
        s = flat[order]
        new = np.empty(len(s), dtype=bool)
        new[0] = True
        np.not_equal(s[1:], s[:-1], out=new[1:])
    else:
        order = np.lexsort((keys[:, 1], keys[:, 0]))
        s = keys[order]
        new = np.r_[True, np.any(s[1:] != s[:-1], axis=1)]
    rank = np.cumsum(new) - 1
    inv = np.empty(len(keys), dtype=np.intp)
    inv[order] = rank
    return int(rank[-1]) + 1, inv, order[new]


def _match(rows, slots, qr, qs):
    """Positions j with (rows[j], slots[j]) == (qr[i], qs[i]) for each query (all present)."""
    key = rows.astype(np.int64) * N_SLOTS + slots
    qk = qr.astype(np.int64) * N_SLOTS + qs
    order = np.argsort(key)
    pos = np.searchsorted(key[order], qk)
    return order[pos]


def triangulate_squares(mesh: SquareMesh, rows: np.ndarray):
    """Triangles (global vertex ids, counter-clockwise in the construction frame) of
    the squares ``rows``."""
    P = mesh.work
    out = []
    present = mesh.present[rows]
    interior = mesh.interior_pid[rows]
    multi = mesh.count[rows] >= 2
    mask = (present * (1 << np.arange(N_SLOTS))).sum(axis=1)
    code = mask * 2 + (interior >= 0)
    code = np.where(multi, -1, code)
    codes, inv = unique(code, return_inverse=True)
    order = np.argsort(inv, kind="stable")
    bounds = np.searchsorted(inv[order], np.arange(len(codes) + 1))
    for gi, c in enumerate(codes):
        sel = rows[order[bounds[gi]:bounds[gi + 1]]]
        if c < 0:
            continue
        msk, has_p = int(c) >> 1, bool(c & 1)
        slots = np.array([s for s in range(N_SLOTS) if (msk >> s) & 1], dtype=np.intp)
        V = mesh.slot_vertex[sel][:, slots]                       # (G, m) global ids
        if not has_p and not (msk & 0xAAAA):                      # an empty square: the table
            config = sum(1 << i for i in range(4) if (msk >> (4 * i + 2)) & 1)
            _, local = empty_square_table(config)
            out.append(V[:, local].reshape(-1, 3))
            continue
        if has_p and len(slots) == 4:
            # a plain square around an interior point: the 4-fan is always minimal (any
            # other triangulation trades an edge |p c| for a diagonal, and |p c| < the
            # diagonal for p inside); its triangles are positive since p is strictly inside
            pid = mesh.interior_pid[sel][:, None]
            fan = np.stack([np.concatenate([V[:, [i, (i + 1) % 4]], pid], axis=1) for i in range(4)], axis=1)
            out.append(fan.reshape(-1, 3))
            continue
        ip = P[mesh.interior_pid[sel]] if has_p else None
        # boundary triples not collinear by construction are far from degenerate
        # unless an input point sits on a side (odd slots): then decide them exactly
        tris, cost = min_length_triangulations(P[V], ip, labels=SLOT_SIDES[slots],
                                               exact_boundary=bool(msk & 0xAAAA))
        if not np.all(np.isfinite(cost)):  # pragma: no cover - a convex square always has one
            bad = sel[~np.isfinite(cost)]
            raise RuntimeError(f"internal error: no triangulation of squares {bad[:5].tolist()}")
        Vp = np.concatenate([V, mesh.interior_pid[sel][:, None]], axis=1) if has_p else V
        out.append(np.take_along_axis(Vp, tris.reshape(len(sel), -1), axis=1).reshape(-1, 3))
    return np.concatenate(out) if out else np.zeros((0, 3), dtype=np.int64)


def triangulate_multi(mesh: SquareMesh, rows: np.ndarray):
    """Truncated squares holding several points (Theorem 3): table triangulation of the
    empty square, then exact stellar insertion of the points, then (by the caller)
    Delaunay flips.  Returns (triangles, triangle_row), in the construction frame."""
    if not len(rows):
        return np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.intp)
    P = mesh.work
    tris, trow = [], []
    grid_mask = mesh.present[rows][:, _GRID_SLOTS]
    config = (grid_mask[:, 1::2] * (1 << np.arange(4))).sum(axis=1)
    for c in unique(config):
        sel = rows[config == c]
        cyc, local = empty_square_table(int(c))
        slots = np.array([s for s in _GRID_SLOTS if (s % 4 == 0) or (int(c) >> (s // 4)) & 1], dtype=np.intp)
        V = mesh.slot_vertex[sel][:, slots]
        tris.append(V[:, local].reshape(-1, 3))
        trow.append(np.repeat(sel, len(local)))
    tris = np.concatenate(tris)
    trow = np.concatenate(trow)
    # the points to insert: all incidences of these squares not already grid vertices
    is_multi = np.zeros(mesh.q, dtype=bool)
    is_multi[rows] = True
    sel = is_multi[mesh.inc_row] & ((mesh.inc_slot < 0) | (mesh.inc_slot % 2 == 1))
    pid, prow, pslot = mesh.inc_pid[sel], mesh.inc_row[sel], mesh.inc_slot[sel]
    dim = np.where(pslot < 0, 2, 1)

    class _Rows:            # insert_points only needs the number of cells
        n_leaves = mesh.q

    tris, trow = insert_points(P, tris, trow, _Rows, pid, prow, dim)
    return tris, trow


def lemma1_ratio(mesh: SquareMesh, rows: np.ndarray) -> float:
    """Lemma 1's ratio over the squares ``rows``: total length of their triangulation
    over the length of the untriangulated quadtree (the square sides, each segment
    counted once), measured in the construction frame.

    Section 2.3 bounds it by about 2.39 for the squares of the quadtree inside the
    hull under the assumption that squares holding input points are negligible, so
    callers pass the empty squares inside the hull (DESIGN.md: with an input point at
    the centre of every square the plain ratio would be (2 + 2 sqrt 2) / 2 ~ 2.41).
    """
    from ndtree.triangulation import unique_edges

    if not len(rows):
        return float("nan")
    T = triangulate_squares(mesh, rows)
    E = unique_edges(T)
    P = mesh.work
    total = float(np.hypot(*(P[E[:, 1]] - P[E[:, 0]]).T).sum())
    V = mesh.slot_vertex[rows]
    pres = mesh.present[rows]
    # side segments: consecutive present slots around each square
    order = np.argsort(~pres, axis=1, kind="stable")          # present slots first, in cycle order
    cnt = pres.sum(axis=1)
    a = np.take_along_axis(V, order, axis=1)
    nxt = (np.arange(pres.shape[1])[None, :] + 1) % cnt[:, None]
    b = np.take_along_axis(a, nxt, axis=1)
    valid = np.arange(pres.shape[1])[None, :] < cnt[:, None]
    seg = np.stack([a[valid], b[valid]], axis=1)
    S = unique_edges(seg)
    sides = float(np.hypot(*(P[S[:, 1]] - P[S[:, 0]]).T).sum())
    return total / sides
