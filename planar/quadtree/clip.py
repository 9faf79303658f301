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
from dataclasses import dataclass, field

import numpy as np

from ndtree._keys import unique
from ndtree.predicates import orient2d
from ndtree.tree import LeafIndex

from ..domain import ConvexPolygon
from ..result import PlanarTriangulation
from .lemma1 import lemma1_record
from .minlength import min_length_triangulations
from .shared import drop_unused_vertices, hull_indices, inside_hull
from .square_tree import build_square_tree
from .squares import SquareMesh, triangulate_squares
from .vertices import N_SLOTS, SLOT_SIDES

__all__ = ["basic", "hull_cells", "MIN_RELATIVE_WIDTH"]

#: Hulls thinner than this (area / diameter**2, i.e. width over diameter) are treated as
#: collinear by the basic variant: crossings of the hull with quadtree lines are rounded
#: to float64 (~1e-16 relative), and on a hull of relative width 1e-9 that rounding
#: already changes the covered area by more than the validator's 1e-9 tolerance.
MIN_RELATIVE_WIDTH = 1e-7


#: An input point this many ulps (of the coordinates' magnitude) from a crossing hull
#: edge is a boundary vertex of its piece: the rounded crossings beside it can fall on
#: either side of it.
NEAR_HULL_ULPS = 64
#: ... but only when that distance is at most this fraction of its square's side: the
#: piece's vertices are ordered by angle around their centroid, which a vertex taken
#: onto the hull line from farther would spoil (a point 2e-15 inside a hull edge, in a
#: square 1.3e-14 across, became a reflex vertex and the piece's triangles left a hole).
SNAP_FRACTION = 2.0 ** -8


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
    """The (hull edge, leaf) pairs whose closed sets meet: step 1 of the clipping.

    Descends the tree with every hull edge at once (vectorised per level), keeping
    the (edge, cell) pairs whose closed boxes the edge meets -- an exact
    separating-axis test.

    Parameters
    ----------
    tree : ndtree.Tree
        The quadtree.
    hull_pts : (h, 2) float64
        The convex hull's vertices, counter-clockwise; edge ``e`` runs from
        ``hull_pts[e]`` to ``hull_pts[e + 1]``.

    Returns
    -------
    edge : (k,) int
        Hull edge of each pair.
    leaf : (k,) int
        Leaf of each pair.

    References
    ----------
    Eppstein, Section 2.1 (cutting the quadtree by the convex hull).
    """
    h = len(hull_pts)
    A = hull_pts
    B = np.roll(hull_pts, -1, axis=0)
    index = LeafIndex(tree.leaf_anchor, tree.leaf_level)
    e = np.arange(h)
    cell = np.zeros((h, 2), dtype=np.int64)
    out_e, out_leaf = [], []
    offs = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.int64)
    level = 0
    split = tree.split_levels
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


def basic(pts) -> PlanarTriangulation:
    """Section 2.1's basic variant: the quadtree triangulation clipped to the convex hull.

    Squares inside the hull are triangulated whole (:func:`triangulate_squares`);
    squares the hull crosses become the convex pieces square ∩ hull, with Steiner
    points where the hull crosses quadtree segments, triangulated by the
    minimum-length program.

    Parameters
    ----------
    pts : (n, 2) float64
        Distinct input points (validated by :func:`planar.triangulate`).

    Returns
    -------
    PlanarTriangulation
        Covering exactly the hull (``domain``); ``lemma1`` set.

    Raises
    ------
    ValueError
        For collinear points (the hull has no area), and for hulls thinner than
        :data:`MIN_RELATIVE_WIDTH` of their diameter.

    References
    ----------
    Eppstein, Section 2.1: "We next cut the quadtree by adding the boundary of the
    convex hull of the input point set."
    """
    t0 = time.perf_counter()
    n = len(pts)
    hull = hull_indices(pts)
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
    inside = others[inside_hull(H, centre)]
    tris = [triangulate_squares(mesh, inside)]
    empty_inside = inside[mesh.count[inside] == 0]
    extra_pts, piece_tris = _clip_pieces(mesh, H, hull, pe, pleaf)
    tris.append(piece_tris)
    P = np.concatenate([mesh.points, extra_pts]) if len(extra_pts) else mesh.points
    T = np.concatenate(tris)
    P, T, _ = drop_unused_vertices(P, T, n)
    stats = {"variant": "basic", "n": n, "steiner": len(P) - n, "squares": int(tree.n_leaves),
             "inside_squares": int(len(inside)), "crossed_squares": int(crossed.sum()),
             "depth": int(tree.depth), "time": time.perf_counter() - t0}
    tri = PlanarTriangulation(P, T, n, tree, variant="basic", stats=stats, domain=ConvexPolygon(H), copy=False)
    tri.lemma1 = lemma1_record(mesh, hull, empty_inside)   # measured on demand by lemma1_ratio(tri)
    return tri



#: Float angles closer than this (radians) may be misordered by the rounding of atan2
#: (a few ulps of pi); their order is decided exactly.
ANGLE_TIE = 1e-12


def _exact_angular_order(o, G_, ang, XY, cen):
    """``o`` (vertices sorted by group, then float angle around the group's centre)
    with the order of every run of nearly equal angles decided exactly: odd-even
    transposition passes swap neighbours ``a, b`` of one group with ``b`` clockwise of
    ``a`` as seen from the centre (exact orientation).  A piece is convex with the
    centre inside, so neighbours in its true cycle turn counter-clockwise by less than
    pi, and the exact test is the true order (a vertex a hair above a hull edge beside
    the square corner on it must come after the corner)."""
    g, a = G_[o], ang[o]
    tie = (g[1:] == g[:-1]) & (a[1:] - a[:-1] < ANGLE_TIE)
    if not tie.any():
        return o
    o = o.copy()
    cand = np.flatnonzero(tie)               # pair (i, i + 1) of the sorted order
    for _ in range(2 * (len(cand) + 1)):
        swapped = False
        for parity in (0, 1):
            i = cand[cand % 2 == parity]
            if not len(i):
                continue
            c = cen[G_[o[i]]]
            cw = orient2d(c, XY[o[i]], XY[o[i + 1]]) < 0
            i = i[cw]
            if len(i):
                o[i], o[i + 1] = o[i + 1], o[i].copy()
                swapped = True
        if not swapped:
            break
    return o


def _clip_pieces(mesh, H, hull, pe, pleaf):
    """Triangles of the pieces square ∩ hull of the crossed squares, and the new
    crossing points (numbered after ``mesh.points``).

    Vectorised over the (hull edge, square) pairs: every step is one numpy pass over
    all crossed squares at once.  Labels are bitmasks of the lines a piece vertex
    lies on: bits 0-3 the square's sides, bit 4 + r the square's r-th crossing hull
    edge; the dynamic program never forms a triangle of three vertices sharing a line.
    """
    if not len(pe):
        return np.zeros((0, 2)), np.zeros((0, 3), dtype=np.int64)
    cr = _Crossed.of(mesh, H, pe, pleaf)
    rows = _PieceRows()
    _kept_slot_vertices(cr, rows)
    XY = _edge_crossings(cr, rows)
    _hull_vertices_inside(mesh, cr, H, hull, rows)
    allP = np.concatenate([mesh.points, XY])
    ip, has = _interior_points(mesh, cr, H, hull, rows)
    pieces = _ordered_pieces(rows, allP, cr.Lc)
    return XY, _triangulate_pieces(pieces, allP, mesh.points, ip, has)


@dataclass
class _Crossed:
    """The (hull edge, crossed square) pairs, sorted by (leaf, edge): pair k joins
    hull edge ``pe[k]`` (from ``Ea[k]`` to ``Eb[k]``) and square ``g_of[k]`` (leaf
    ``cl[g]``, pairs ``gstart[g]`` on), the square's ``ebit[k]``-labelled crossing
    edge; ``pres, V (Lc, 16)`` the squares' slot tables and ``side (K, 16)`` the exact
    side of each slot vertex of edge k."""

    P: np.ndarray
    h: int
    pe: np.ndarray
    gstart: np.ndarray
    cl: np.ndarray
    Lc: int
    g_of: np.ndarray
    ebit: np.ndarray
    Ea: np.ndarray
    Eb: np.ndarray
    pres: np.ndarray
    V: np.ndarray
    side: np.ndarray

    @classmethod
    def of(cls, mesh, H, pe, pleaf):
        P = mesh.points
        h = len(H)
        # pairs sorted by (leaf, edge), unique; group g = crossed square, r = rank in group
        key = pleaf.astype(np.int64) * h + pe
        key = unique(key)
        pleaf, pe = key // h, key % h
        K = len(pe)
        gstart = np.flatnonzero(np.r_[True, pleaf[1:] != pleaf[:-1]])
        cl = pleaf[gstart]                                     # crossed leaves
        Lc = len(cl)
        g_of = np.repeat(np.arange(Lc), np.diff(np.r_[gstart, K]))
        r_of = np.arange(K) - gstart[g_of]
        if r_of.max() > 58:  # pragma: no cover - a square meets a handful of hull edges
            raise RuntimeError("internal error: a square meets more than 59 hull edges")
        ebit = np.left_shift(np.int64(1), 4 + r_of)
        Ea, Eb = H[pe], H[(pe + 1) % h]
        pres, V = mesh.slot_table(cl)                          # (Lc, 16)
        # side of every slot vertex w.r.t. every crossing edge of its square (exact)
        kk, ss = np.nonzero(pres[g_of])
        side = np.zeros((K, N_SLOTS), dtype=np.int64)
        side[kk, ss] = orient2d(Ea[kk], Eb[kk], P[V[g_of[kk], ss]])
        return cls(P, h, pe, gstart, cl, Lc, g_of, ebit, Ea, Eb, pres, V, side)


@dataclass
class _PieceRows:
    """Piece vertices as they are found: square, vertex id, line labels."""

    g: list = field(default_factory=list)
    v: list = field(default_factory=list)
    lab: list = field(default_factory=list)

    def add(self, g, v, lab):
        self.g.append(g)
        self.v.append(v)
        self.lab.append(lab)


def _kept_slot_vertices(cr: _Crossed, rows: _PieceRows):
    """Step 1: the square's boundary vertices inside the hull (left of or on every
    crossing edge), labelled with their sides and the edges they lie on."""
    keep = np.minimum.reduceat(np.where(cr.pres[cr.g_of], cr.side, 1), cr.gstart, axis=0) >= 0      # (Lc, 16)
    onbits = np.bitwise_or.reduceat(np.where(cr.side == 0, cr.ebit[:, None], 0), cr.gstart, axis=0)
    rg, rs = np.nonzero(cr.pres & keep)
    rows.add(rg, cr.V[rg, rs], SLOT_SIDES[rs] | onbits[rg, rs])


def _edge_crossings(cr: _Crossed, rows: _PieceRows) -> np.ndarray:
    """Step 2: proper crossings of the squares' cycle edges (slot s -> next present
    slot) with hull edges.  A crossing is identified by (hull edge, axis, line,
    value) -- one formula for both squares beside a quadtree segment -- and numbered
    after the mesh's points.  Returns the new points' coordinates."""
    P, pres, V, side = cr.P, cr.pres, cr.V, cr.side
    N0 = len(P)
    cyc = np.argsort(~pres, axis=1, kind="stable")         # present slots first, in order
    cnt = pres.sum(axis=1)
    pos = np.empty_like(cyc)
    np.put_along_axis(pos, cyc, np.arange(N_SLOTS)[None, :].repeat(cr.Lc, 0), axis=1)
    nxt = np.take_along_axis(cyc, (pos + 1) % cnt[:, None], axis=1)                     # (Lc, 16)
    ks, js = np.nonzero(pres[cr.g_of])
    gs = cr.g_of[ks]
    jn = nxt[gs, js]
    su, sw = side[ks, js], side[ks, jn]
    cross = su * sw < 0
    ks, js, jn, gs = ks[cross], js[cross], jn[cross], gs[cross]
    u, w = P[V[gs, js]], P[V[gs, jn]]
    a, b = cr.Ea[ks], cr.Eb[ks]
    horiz = u[:, 1] == w[:, 1]
    c_line = np.where(horiz, u[:, 1], u[:, 0])             # the quadtree line's coordinate
    ax_ = np.where(horiz, 1, 0)                            # the axis the line fixes
    a_fix, b_fix = a[np.arange(len(a)), ax_], b[np.arange(len(b)), ax_]
    a_free, b_free = a[np.arange(len(a)), 1 - ax_], b[np.arange(len(b)), 1 - ax_]
    straddle = (np.minimum(a_fix, b_fix) < c_line) & (c_line < np.maximum(a_fix, b_fix))
    with np.errstate(divide="ignore", invalid="ignore"):
        val = a_free + (c_line - a_fix) / (b_fix - a_fix) * (b_free - a_free)
    u_free, w_free = u[np.arange(len(u)), 1 - ax_], w[np.arange(len(w)), 1 - ax_]
    val = np.clip(val, np.minimum(u_free, w_free), np.maximum(u_free, w_free))
    ks, js, jn, gs, ax_, c_line, val, u_free, w_free = (x[straddle] for x in
                                                        (ks, js, jn, gs, ax_, c_line, val, u_free, w_free))
    lab = (SLOT_SIDES[js] & SLOT_SIDES[jn] & 0xF) | cr.ebit[ks]
    at_u, at_w = val == u_free, val == w_free
    vid = np.where(at_u, V[gs, js], np.where(at_w, V[gs, jn], -1))
    new = vid < 0
    # crossing identity: (hull edge, axis, line, value) -- one formula for both squares
    ck = np.stack([cr.pe[ks[new]], ax_[new], c_line[new].view(np.int64), val[new].view(np.int64)], axis=1)
    XY = np.zeros((0, 2))
    if len(ck):
        order = np.lexsort(ck.T[::-1])
        sk = ck[order]
        first = np.r_[True, np.any(sk[1:] != sk[:-1], axis=1)]
        rank = np.cumsum(first) - 1
        ids = np.empty(len(ck), dtype=np.int64)
        ids[order] = rank
        vid[np.flatnonzero(new)] = N0 + ids
        rep = order[first]
        cx = np.where(ax_[new][rep] == 0, c_line[new][rep], val[new][rep])
        cy = np.where(ax_[new][rep] == 0, val[new][rep], c_line[new][rep])
        XY = np.stack([cx, cy], axis=1)
    rows.add(gs, vid, lab)
    return XY


def _hull_vertices_inside(mesh, cr: _Crossed, H, hull, rows: _PieceRows):
    """Step 3: the hull vertices inside each crossed square's closed box."""
    tree = mesh.st.tree
    lo, hi = _box(tree, tree.leaf_anchor[cr.cl], tree.leaf_level[cr.cl])
    for end in (cr.pe, (cr.pe + 1) % cr.h):
        q = H[end]
        inside = np.all((q >= lo[cr.g_of]) & (q <= hi[cr.g_of]), axis=1)
        rows.add(cr.g_of[inside], hull[end[inside]], cr.ebit[inside])


def _interior_points(mesh, cr: _Crossed, H, hull, rows: _PieceRows):
    """Step 4: the square's own input point, a boundary vertex of its piece when it
    lies on a crossing hull edge's line (exactly) or within rounding of the edge
    (:data:`NEAR_HULL_ULPS`: nearly collinear hull points, e.g. a rotated grid's rows,
    whose crossings beside it are rounded by as much), if that is small against its
    square (:data:`SNAP_FRACTION`).  Returns ``(ip, has)``: each
    square's point and whether it stays an interior point of the piece."""
    P, g_of, Ea, Eb = cr.P, cr.g_of, cr.Ea, cr.Eb
    ip = mesh.interior_pid[cr.cl]
    is_hull_vertex = np.zeros(mesh.n, dtype=bool)
    is_hull_vertex[hull] = True
    has = ip >= 0
    has[has] &= ~is_hull_vertex[ip[has]]
    kp = np.flatnonzero(has[g_of])
    q = P[ip[g_of[kp]]]
    on_line = orient2d(Ea[kp], Eb[kp], q) == 0
    ext = float(np.ptp(H, axis=0).max())                   # normalise: no under/overflow
    t = (Eb[kp] - Ea[kp]) / ext
    dq = (q - Ea[kp]) / ext
    tt = np.einsum("ij,ij->i", t, t)
    dist = np.abs(t[:, 0] * dq[:, 1] - t[:, 1] * dq[:, 0]) / np.sqrt(tt)
    along = np.einsum("ij,ij->i", t, dq) / tt
    mag = float(np.abs(H).max())
    tree = mesh.st.tree
    side = np.ldexp(tree.root_size / ext, -tree.leaf_level[cr.cl[g_of[kp]]])
    on_line |= ((dist <= NEAR_HULL_ULPS * np.spacing(mag) / ext) & (dist <= SNAP_FRACTION * side)
                & (along > 0) & (along < 1))
    kp = kp[on_line]
    rows.add(g_of[kp], ip[g_of[kp]], cr.ebit[kp])
    has[g_of[kp]] = False
    return ip, has


@dataclass
class _Pieces:
    """The pieces' boundary cycles, counter-clockwise: vertex ``Vv[gst[g] + i]`` (with
    labels ``Lb``) is vertex i of square g's piece of ``cntg[g]``; ``good`` marks the
    pieces with area (the others only touch the hull)."""

    Vv: np.ndarray
    Lb: np.ndarray
    cntg: np.ndarray
    gst: np.ndarray
    good: np.ndarray


def _ordered_pieces(rows: _PieceRows, allP, Lc) -> _Pieces:
    """Step 5: dedupe (square, vertex), OR the labels; order each piece
    counter-clockwise around its centre (:func:`_exact_angular_order`)."""
    G_ = np.concatenate(rows.g)
    Vv = np.concatenate(rows.v).astype(np.int64)
    Lb = np.concatenate(rows.lab).astype(np.int64)
    o = np.lexsort((Vv, G_))
    G_, Vv, Lb = G_[o], Vv[o], Lb[o]
    firsts = np.flatnonzero(np.r_[True, (G_[1:] != G_[:-1]) | (Vv[1:] != Vv[:-1])])
    Lb = np.bitwise_or.reduceat(Lb, firsts)
    G_, Vv = G_[firsts], Vv[firsts]
    cntg = np.bincount(G_, minlength=Lc)
    XYv = allP[Vv]
    cen = np.stack([np.bincount(G_, XYv[:, i], minlength=Lc) for i in range(2)], axis=1) / np.maximum(cntg, 1)[:, None]
    ang = np.arctan2(XYv[:, 1] - cen[G_, 1], XYv[:, 0] - cen[G_, 0])
    o = np.lexsort((ang, G_))
    o = _exact_angular_order(o, G_, ang, XYv, cen)
    G_, Vv, Lb = G_[o], Vv[o], Lb[o]
    gst = np.r_[0, np.cumsum(cntg)[:-1]]
    common = np.full(Lc, -1, dtype=np.int64)
    np.bitwise_and.at(common, G_, Lb)
    good = (cntg >= 3) & (common == 0)          # else the square only touches the hull
    return _Pieces(Vv, Lb, cntg, gst, good)


def _triangulate_pieces(pc: _Pieces, allP, P, ip, has) -> np.ndarray:
    """Step 6: minimum-length triangulations of the pieces, batched by (size,
    interior point); counter-clockwise, zero-area triangles dropped."""
    out = []
    for m in np.unique(pc.cntg[pc.good]):
        for hp in (False, True):
            sel = np.flatnonzero(pc.good & (pc.cntg == m) & (has == hp))
            if not len(sel):
                continue
            idx = pc.gst[sel][:, None] + np.arange(m)[None, :]
            Vm, Lm = pc.Vv[idx], pc.Lb[idx]
            if m == 3 and not hp:
                out.append(Vm)
                continue
            tris, cost = min_length_triangulations(allP[Vm], P[ip[sel]] if hp else None, labels=Lm,
                                                   exact_boundary=True)
            if not np.all(np.isfinite(cost)):
                raise RuntimeError("internal error: a clipped square piece has no valid triangulation")
            Vp = np.concatenate([Vm, ip[sel][:, None]], axis=1) if hp else Vm
            out.append(np.take_along_axis(Vp, tris.reshape(len(sel), -1), axis=1).reshape(-1, 3))
    T = np.concatenate(out) if out else np.zeros((0, 3), dtype=np.int64)
    if len(T):                      # 3-vertex pieces came in angular order: make them CCW
        s = orient2d(allP[T[:, 0]], allP[T[:, 1]], allP[T[:, 2]])
        T = T[s != 0]
        s = s[s != 0]
        T[s < 0] = T[s < 0][:, [0, 2, 1]]
    return T
