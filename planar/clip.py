"""Section 2.1's basic quadtree triangulation: the quadtree cut by the convex hull.

"We next cut the quadtree by adding the boundary of the convex hull of the input
point set. We add a Steiner vertex at each point where the boundary crosses a line
segment of the quadtree. Any quadtree squares entirely outside this boundary are
removed, as are the exterior portions of squares crossed by the boundary."

1. The squares the hull boundary meets are found by descending the tree with
   every hull edge at once (vectorised per level), keeping the (edge, cell) pairs
   whose closed boxes the edge meets -- an exact separating-axis test.
2. Every other square is entirely inside or outside; its centre decides, by an
   exact point-in-convex-polygon search.
3. A crossed square becomes the convex piece square ∩ hull: its boundary vertices
   inside the hull, the hull vertices inside the square, and the proper crossings
   of hull edges with its sides.  A crossing is computed by one formula from the
   hull edge and the quadtree line, so the squares on both sides of a segment get
   the same Steiner vertex.  Pieces are triangulated by the minimum-length dynamic
   program, batched by size, with collinear triples excluded by construction and
   every other orientation decided exactly.
"""
from __future__ import annotations

import time

import numpy as np

from ndtree.predicates import orient2d
from ndtree.tree import LeafIndex

from .domain import ConvexPolygon, convex_hull_ccw
from .minlength import min_length_triangulations
from .quadtree import SLOT_SIDES, build_square_tree
from .result import PlanarTriangulation
from .squares import SquareMesh, triangulate_squares

__all__ = ["basic", "hull_cells", "MIN_RELATIVE_WIDTH"]

#: Hulls thinner than this (area / diameter**2, i.e. width over diameter) are treated as
#: collinear by the basic variant: crossings of the hull with quadtree lines are rounded
#: to float64 (~1e-16 relative), and on a hull of relative width 1e-9 that rounding
#: already changes the covered area by more than the validator's 1e-9 tolerance.
MIN_RELATIVE_WIDTH = 1e-7


def _relative_width(H):
    """Area over squared extent of the polygon ``H``, computed in unit scale."""
    c = H.mean(axis=0)
    ext = float(np.ptp(H, axis=0).max())
    X = (H - c) / ext
    Xn = np.roll(X, -1, axis=0)
    return 0.5 * float(np.sum(X[:, 0] * Xn[:, 1] - X[:, 1] * Xn[:, 0]))


def _box(tree, anchor, level):
    lo = tree.grid_to_float(anchor, level)
    hi = tree.grid_to_float(anchor + 1, level)
    return lo, hi


def _segment_meets_box(a, b, lo, hi):
    """Exact closed intersection of segments ``a b`` with boxes ``[lo, hi]`` (all (k, 2))."""
    overlap = np.all((np.minimum(a, b) <= hi) & (np.maximum(a, b) >= lo), axis=1)
    corners = [lo, np.stack([hi[:, 0], lo[:, 1]], 1), hi, np.stack([lo[:, 0], hi[:, 1]], 1)]
    s = np.stack([orient2d(a, b, c) for c in corners], axis=1)
    separated = np.all(s > 0, axis=1) | np.all(s < 0, axis=1)
    return overlap & ~separated


def hull_cells(tree, hull_pts):
    """(edge, leaf) pairs: hull edge ``e`` (from ``hull_pts[e]`` to ``hull_pts[e+1]``)
    meets the closed box of ``leaf``."""
    h = len(hull_pts)
    A = hull_pts
    B = np.roll(hull_pts, -1, axis=0)
    index = LeafIndex(tree.leaf_anchor, tree.leaf_level)
    e = np.arange(h)
    cell = np.zeros((h, 2), dtype=np.int64)
    out_e, out_leaf = [], []
    offs = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.int64)
    level = 0
    split = tree._split_levels
    while len(e):
        is_split = split[level].contains(cell) if level < len(split) and len(split[level]) else \
            np.zeros(len(e), dtype=bool)
        leafy = ~is_split
        if leafy.any():
            lf = index.lookup(cell[leafy], level)
            out_e.append(e[leafy])
            out_leaf.append(lf)
        e, cell = e[is_split], cell[is_split]
        if not len(e):
            break
        level += 1
        e = np.repeat(e, 4)
        cell = (2 * np.repeat(cell, 4, axis=0)) + np.tile(offs, (len(cell), 1))
        lo, hi = _box(tree, cell, level)
        meet = _segment_meets_box(A[e], B[e], lo, hi)
        e, cell = e[meet], cell[meet]
    return np.concatenate(out_e), np.concatenate(out_leaf)


def _inside_hull(hull_pts, q):
    """Exact: points ``q (k, 2)`` in the closed convex polygon ``hull_pts`` (CCW)."""
    h = len(hull_pts)
    o = hull_pts[0]
    # wedge search: the largest i in [1, h-2] with q left of or on o -> hull[i]
    lo = np.ones(len(q), dtype=np.int64)
    hi = np.full(len(q), h - 2, dtype=np.int64)
    while np.any(lo < hi):
        mid = (lo + hi + 1) // 2
        left = orient2d(np.broadcast_to(o, q.shape), hull_pts[mid], q) >= 0
        lo = np.where(left & (lo < hi), mid, lo)
        hi = np.where(~left & (lo < hi), mid - 1, hi)
    i = lo
    s1 = orient2d(np.broadcast_to(o, q.shape), hull_pts[1], q)
    s2 = orient2d(np.broadcast_to(o, q.shape), hull_pts[h - 1], q)
    s3 = orient2d(hull_pts[i], hull_pts[i + 1], q)
    return (s1 >= 0) & (s2 <= 0) & (s3 >= 0)


def basic(pts) -> PlanarTriangulation:
    """Section 2.1: the quadtree triangulation clipped to the convex hull."""
    t0 = time.perf_counter()
    n = len(pts)
    hull = convex_hull_ccw(pts)
    if len(hull) < 3:
        raise ValueError("the points are collinear: their convex hull has no area, so the 'basic' "
                         "variant (clipped to the hull, Section 2.1) has nothing to triangulate; "
                         "use variant='aligned' or 'truncated' (Section 3), which cover a row of squares")
    H = pts[hull]
    width = _relative_width(H)
    if width < MIN_RELATIVE_WIDTH:
        raise ValueError(
            f"the points are nearly collinear: their convex hull's width is {width:.3g} of its "
            f"diameter (< {MIN_RELATIVE_WIDTH:g}), too thin for float64 Steiner points on its boundary "
            "(Section 2.1 clips the quadtree to the hull); use variant='aligned' or 'truncated'")
    st = build_square_tree(pts, aligned=False, truncate=False)
    tree = st.tree
    mesh = SquareMesh(st, pts)
    pe, pleaf = hull_cells(tree, H)
    crossed = np.zeros(tree.n_leaves, dtype=bool)
    crossed[pleaf] = True
    others = np.flatnonzero(~crossed)
    centre = tree.grid_to_float(2 * tree.leaf_anchor[others] + 1, tree.leaf_level[others] + 1)
    inside = others[_inside_hull(H, centre)]
    tris = [triangulate_squares(mesh, inside)]
    empty_inside = inside[mesh.count[inside] == 0]
    extra_pts, piece_tris = _clip_pieces(mesh, H, hull, pe, pleaf)
    tris.append(piece_tris)
    P = np.concatenate([mesh.points, extra_pts]) if len(extra_pts) else mesh.points
    T = np.concatenate(tris)
    from .variants import _compress
    P, T = _compress(P, T, n)
    stats = {"variant": "basic", "n": n, "steiner": len(P) - n, "squares": int(tree.n_leaves),
             "inside_squares": int(len(inside)), "crossed_squares": int(crossed.sum()),
             "depth": int(tree.depth), "time": time.perf_counter() - t0}
    tri = PlanarTriangulation(P, T, n, tree, variant="basic", stats=stats, domain=ConvexPolygon(H))
    tri._lemma1 = (mesh, hull, empty_inside)
    return tri


def _clip_pieces(mesh, H, hull, pe, pleaf):
    """Triangles of the pieces square ∩ hull of the crossed squares, and the new
    crossing points (numbered after ``mesh.points``)."""
    P = mesh.points
    N0 = len(P)
    h = len(H)
    order = np.argsort(pleaf, kind="stable")
    pe, pleaf = pe[order], pleaf[order]
    starts = np.flatnonzero(np.r_[True, pleaf[1:] != pleaf[:-1]])
    ends = np.r_[starts[1:], len(pleaf)]
    hull_id = hull
    crossing_ids: dict = {}
    crossing_xy: list = []
    pieces = {}          # (m, has_p) -> lists of (vertex ids, labels, interior id)
    tree = mesh.st.tree
    is_hull_vertex = np.zeros(mesh.n, dtype=bool)
    is_hull_vertex[hull] = True
    for s, e_ in zip(starts, ends):
        leaf = int(pleaf[s])
        edges = np.unique(pe[s:e_])
        lo, hi = (v[0] for v in _box(tree, tree.leaf_anchor[leaf][None], tree.leaf_level[leaf]))
        slots = np.flatnonzero(mesh.present[leaf])
        cyc = mesh.slot_vertex[leaf, slots]
        cyc_lab = SLOT_SIDES[slots]
        C = P[cyc]
        Ea, Eb = H[edges], H[(edges + 1) % h]
        m = len(cyc)
        # side of every cycle vertex w.r.t. every crossing hull edge, exactly
        side = orient2d(np.repeat(Ea, m, 0), np.repeat(Eb, m, 0), np.tile(C, (len(edges), 1))).reshape(len(edges), m)
        keep = np.all(side >= 0, axis=0)
        verts, labs = [], []
        for j in range(m):
            k = (j + 1) % m
            if keep[j]:
                lab = int(cyc_lab[j])
                for ei in np.flatnonzero(side[:, j] == 0):
                    lab |= 1 << (4 + int(ei))
                verts.append(int(cyc[j]))
                labs.append(lab)
            # proper crossings of the cycle edge (j, k) with hull edges
            u, w = C[j], C[k]
            horizontal = u[1] == w[1]
            axis_side = int(cyc_lab[j] & cyc_lab[k])          # the square side both lie on
            hits = []
            for ei in np.flatnonzero(side[:, j] * side[:, k] < 0):
                a, b = Ea[ei], Eb[ei]
                if horizontal:
                    yc = u[1]
                    if not (min(a[1], b[1]) < yc < max(a[1], b[1])):
                        continue
                    x = a[0] + (yc - a[1]) / (b[1] - a[1]) * (b[0] - a[0])
                    x = min(max(x, min(u[0], w[0])), max(u[0], w[0]))
                    pt, t = (x, yc), (x - u[0]) / (w[0] - u[0])
                    key = (int(edges[ei]), 0, float(yc), float(x))
                else:
                    xc = u[0]
                    if not (min(a[0], b[0]) < xc < max(a[0], b[0])):
                        continue
                    y = a[1] + (xc - a[0]) / (b[0] - a[0]) * (b[1] - a[1])
                    y = min(max(y, min(u[1], w[1])), max(u[1], w[1]))
                    pt, t = (xc, y), (y - u[1]) / (w[1] - u[1])
                    key = (int(edges[ei]), 1, float(xc), float(y))
                if pt == (float(u[0]), float(u[1])):
                    vid = int(cyc[j])
                elif pt == (float(w[0]), float(w[1])):
                    vid = int(cyc[k])
                else:
                    vid = crossing_ids.get(key)
                    if vid is None:
                        vid = N0 + len(crossing_xy)
                        crossing_ids[key] = vid
                        crossing_xy.append(pt)
                hits.append((t, vid, (axis_side & 0xF) | (1 << (4 + int(ei)))))
            for t, vid, lab in sorted(hits):
                if not verts or verts[-1] != vid:
                    verts.append(vid)
                    labs.append(lab)
        # hull vertices inside the closed square (input points: the square's own point)
        for ei, ed in enumerate(edges):
            for end in (ed, (ed + 1) % h):
                q = H[end]
                if np.all(q >= lo) and np.all(q <= hi):
                    vid = int(hull_id[end])
                    if vid in verts:
                        continue
                    lab = 0
                    for ej, ed2 in enumerate(edges):
                        if ed2 == end or (ed2 + 1) % h == end:
                            lab |= 1 << (4 + ej)
                    verts.append(vid)
                    labs.append(lab)
        if len(verts) >= 2 and verts[0] == verts[-1]:
            verts.pop()
            labs.pop()
        if len(set(verts)) < 3:
            continue
        # counter-clockwise order around the piece's centroid (the piece is convex)
        allxy = np.array([P[v] if v < N0 else crossing_xy[v - N0] for v in verts], dtype=np.float64)
        cen = allxy.mean(axis=0)
        ang = np.arctan2(allxy[:, 1] - cen[1], allxy[:, 0] - cen[0])
        o = np.argsort(ang, kind="stable")
        verts = [verts[i] for i in o]
        labs = [labs[i] for i in o]
        # merge labels of repeated vertices (a vertex found twice)
        uniq, ulab = [], []
        for v, lb in zip(verts, labs):
            if v in uniq:
                ulab[uniq.index(v)] |= lb
            else:
                uniq.append(v)
                ulab.append(lb)
        ip = int(mesh.interior_pid[leaf])
        has_p = ip >= 0 and not is_hull_vertex[ip] and ip not in uniq
        if has_p:
            on = orient2d(Ea, Eb, np.broadcast_to(P[ip], Ea.shape)) == 0
            if on.any():           # an input point on a hull edge is a boundary vertex of the piece
                has_p = False
                lab = sum(1 << (4 + int(ei)) for ei in np.flatnonzero(on))
                xy = np.array([P[v] if v < N0 else crossing_xy[v - N0] for v in uniq] + [P[ip]])
                ang = np.arctan2(xy[:, 1] - cen[1], xy[:, 0] - cen[0])
                o = np.argsort(ang, kind="stable")
                uniq = [(uniq + [ip])[i] for i in o]
                ulab = [(ulab + [lab])[i] for i in o]
        common = -1
        for lb in ulab:
            common &= lb
        if common:                 # all on one line: the square only touches the hull
            continue
        pieces.setdefault((len(uniq), has_p), []).append((uniq, ulab, ip))
    XY = np.array(crossing_xy, dtype=np.float64).reshape(-1, 2)
    allP = np.concatenate([P, XY])
    out = []
    for (m, has_p), items in pieces.items():
        V = np.array([it[0] for it in items], dtype=np.int64)
        L = np.array([it[1] for it in items], dtype=np.int64)
        ipd = np.array([it[2] for it in items], dtype=np.int64)
        if m == 3 and not has_p:
            out.append(V)
            continue
        tris, cost = min_length_triangulations(allP[V], allP[ipd] if has_p else None, labels=L,
                                               exact_boundary=True)
        if not np.all(np.isfinite(cost)):
            raise RuntimeError("internal error: a clipped square piece has no valid triangulation")
        Vp = np.concatenate([V, ipd[:, None]], axis=1) if has_p else V
        out.append(np.take_along_axis(Vp, tris.reshape(len(V), -1), axis=1).reshape(-1, 3))
    T = np.concatenate(out) if out else np.zeros((0, 3), dtype=np.int64)
    # pieces of three vertices were taken in angular order: make sure they are CCW and proper
    if len(T):
        s = orient2d(allP[T[:, 0]], allP[T[:, 1]], allP[T[:, 2]])
        T = T[s != 0]
        s = s[s != 0]
        T[s < 0] = T[s < 0][:, [0, 2, 1]]
    return XY, T

