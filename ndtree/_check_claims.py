"""The validator's checks of what a result claims beyond validity: its edge list,
edge lengths and total length (they must be those of its simplices), every
simplex inside the closed box of its leaf (Section 2.1: the triangulation refines
the tree, each leaf is triangulated on its own), and the angle bounds a planar
variant promises (Theorem 4: angles in [36, 80] degrees; Theorem 5: none of 90 or
more).  Chunked: temporaries stay at a few MB whatever the output size.
"""
from __future__ import annotations

import math

import numpy as np

from ._check_exact import CHUNK, dot_signs
from ._check_mesh import id_bits, simplex_edges_keys
from ._check_rows import RowIndex
from ._threads import run

__all__ = ["check_edges", "check_leaves", "check_angles", "check_squares", "SQUARE_ULPS", "LENGTH_RTOL", "LENGTH_ULPS",
           "ANGLE_TOL", "ANGLE_PROMISES"]

#: Relative tolerance of each edge length and of the total: a length evaluated from
#: the coordinates is within ~(d + 2) eps of the true one, and a total of 10^8 of
#: them summed pairwise within ~1e-14; 1e-12 leaves room and still sees one wrong
#: edge of average length among 10^9.
LENGTH_RTOL = 1e-12

#: Absolute part, in ulps of the largest coordinate times sqrt(d): a builder may
#: compute a length from exact grid geometry while the stored vertices are rounded
#: to float64 (each by at most half an ulp per coordinate).
LENGTH_ULPS = 4

#: Tolerance (degrees) of the angle bounds [36, 80]: angles are evaluated with
#: ``atan2(|cross|, dot)`` on coordinate differences, accurate to ~1e-13 degrees;
#: the variant's own measurement in the same coordinates may differ by as much, so
#: 1e-9 degrees separates rounding from a broken bound.  The nonobtuse bound
#: (< 90) is decided exactly instead (the sign of a dot product).
ANGLE_TOL = 1e-9

#: What each planar variant promises about its angles (``tri.variant``):
#: ``(lo, hi)`` in degrees, closed, or ``"acute"`` (every angle < 90, exact).
ANGLE_PROMISES = {"angle-bounded": (36.0, 80.0), "nonobtuse": "acute"}


def _pow2_exp(P):
    """The exponent ``e`` of a power of two above the coordinates' largest magnitude
    (0 if none): scaling by ``2**-e`` is exact for normal values, keeps differences and
    their squares in range, and ``2**e`` itself may exceed float64 (coordinates near
    1.8e308 have ``e = 1024``), so it is applied with ``np.ldexp``, never as a float."""
    m = float(np.max(np.abs(P))) if P.size else 0.0
    if not (np.isfinite(m) and m > 0):
        return 0
    return math.frexp(m)[1]


def _lengths(P, a, b, e):
    """``|P[b] - P[a]|`` in chunks (on threads, each writing its own slice), computed
    on the coordinates scaled by ``2**-e`` (:func:`_pow2_exp`: no overflow of the
    differences or of the squares) and scaled back."""
    out = np.empty(len(a), dtype=np.float64)
    step = CHUNK * 4

    def chunk(c0):
        D = np.ldexp(np.take(P, b[c0:c0 + step], axis=0), -e)
        D -= np.ldexp(np.take(P, a[c0:c0 + step], axis=0), -e)
        with np.errstate(over="ignore"):
            out[c0:c0 + len(D)] = np.ldexp(np.sqrt(np.einsum("ij,ij->i", D, D)), e)

    run(chunk, range(0, len(a), step), work=len(a))
    return out


def check_edges(tri, P, Ssorted, defect, edge_buckets=None):
    """``edges`` equal, as a set of rows ``i < j`` without repeats, to the simplices'
    edges; ``edge_lengths[k]`` the length of ``edges[k]``; ``total_edge_length`` the
    sum of the simplices' edge lengths (:data:`LENGTH_RTOL`, :data:`LENGTH_ULPS`).
    ``edge_buckets``: the simplices' edges as :func:`ndtree._check_mesh.facet_pass`
    lists them in 2-D (else they are listed here)."""
    N, d = P.shape
    if edge_buckets is not None:         # 2-D: the facet pass listed the edges already
        b, nb, bucket = id_bits(N), len(edge_buckets), edge_buckets.__getitem__
    else:
        got = simplex_edges_keys(Ssorted, N)
        if got is None:                  # more than 2**31 vertices: not packable
            return
        b, nb, bucket = got
    E = np.asarray(tri.edges)
    if E.ndim != 2 or E.shape[1] != 2 or E.dtype.kind not in "iu":
        defect("edge-set", f"edges must be an (E, 2) integer array, got {E.shape} {E.dtype}")
        return
    E = E.astype(np.int64, copy=False)
    bad = np.flatnonzero(np.any((E < 0) | (E >= N), axis=1) | (E[:, 0] >= E[:, 1]))
    if bad.size:
        defect("edge-set", f"edges with a vertex outside [0, {N}) or not i < j", bad, "edges", len(E))
        return
    claimed = np.sort((E[:, 0] << b) | E[:, 1])
    rep = np.flatnonzero(claimed[1:] == claimed[:-1])
    unit = _pow2_exp(P)

    def judge(j):                     # on threads: one bucket of the simplices' edges
        lo, hi, own = bucket(j)
        i0, i1 = np.searchsorted(claimed, [lo, hi])
        mine = claimed[i0:i1]
        extra = missing = np.empty(0, np.int64)
        if len(mine) != len(own) or not np.array_equal(mine, own):
            u = np.unique(mine)
            extra = np.setdiff1d(u, own, assume_unique=True)
            missing = np.setdiff1d(own, u, assume_unique=True)
        with np.errstate(over="ignore"):      # a total beyond float64 is inf, as claimed
            length = float(np.sum(_lengths(P, own >> b, own & ((1 << b) - 1), unit)))
        return len(own), length, extra, missing

    found = run(judge, range(nb), work=len(Ssorted) if nb > 1 else 0)
    n_own = sum(f[0] for f in found)
    total = math.fsum(f[1] for f in found)
    extra = [f[2] for f in found]
    missing = [f[3] for f in found]
    mask = (1 << b) - 1
    if rep.size:
        k = np.unique(claimed[rep])
        defect("edge-set", f"{len(k)} edges listed more than once, e.g. "
                           + ", ".join(f"({int(x >> b)}, {int(x & mask)})" for x in k[:5]))
    for what, parts in (("in no simplex", extra), ("of the simplices missing from edges", missing)):
        k = np.concatenate(parts) if parts else np.empty(0, np.int64)
        if len(k):
            defect("edge-set", f"{len(k)} edges {what}, e.g. "
                               + ", ".join(f"({int(x >> b)}, {int(x & mask)})" for x in k[:5])
                               + (", ..." if len(k) > 5 else ""))
    slack = LENGTH_ULPS * math.sqrt(d) * float(np.spacing(np.max(np.abs(P)))) if N else 0.0
    L = np.asarray(tri.edge_lengths)
    if L.shape != (len(E),):
        defect("edge-length", f"edge_lengths has shape {L.shape}, edges {len(E)} rows")
    else:
        own = _lengths(P, E[:, 0], E[:, 1], unit)
        with np.errstate(invalid="ignore"):
            off = ~((L == own) | (np.abs(L - own) <= LENGTH_RTOL * own + slack))   # == : inf
        if off.any():
            i = np.flatnonzero(off)
            defect("edge-length", f"edge_lengths differ from |p_j - p_i| (e.g. edge {int(i[0])}: "
                                  f"{float(L[i[0]])!r} != {float(own[i[0]])!r})", i, "edges", len(E))
    T = float(tri.total_edge_length)
    if not (T == total or abs(T - total) <= LENGTH_RTOL * total + slack * n_own):
        defect("total-edge-length", f"total_edge_length {T!r} != {total!r}, the sum over the "
                                    f"simplices' {n_own} edges")


def check_leaves(tri, P, S, tree, defect):
    """Every vertex of simplex ``s`` in the closed box of leaf ``tri.simplex_leaf[s]``
    (``root_lo + root_size * [anchor, anchor + 1] / 2**level``, the tree's own
    definition, so the comparison is exact)."""
    L = np.asarray(tri.simplex_leaf)
    M = len(S)
    m = len(tree.leaf_level)
    if L.shape != (M,) or L.dtype.kind not in "iu":
        defect("simplex-outside-leaf", f"simplex_leaf must be ({M},) integers, got {L.shape} {L.dtype}")
        return
    bad = np.flatnonzero((L < 0) | (L >= m))
    if bad.size:
        defect("simplex-outside-leaf", f"simplex_leaf outside [0, {m})", bad, "simplices", M)
        return
    anchor = np.asarray(tree.leaf_anchor).astype(np.float64)
    lv = -np.asarray(tree.leaf_level)[:, None]
    lo0 = np.asarray(tree.root_lo, dtype=np.float64)
    size = float(tree.root_size)
    # in a frame where the root side is near 1 (an exact power-of-two scale): at the
    # ends of float64's range the product size * fraction leaves the normal range
    # and rounds differently from the grid the tree was built on
    k = 0 if 2.0 ** -900 < size < 2.0 ** 900 else -int(np.frexp(size)[1])
    if k:
        lo0, size, P = np.ldexp(lo0, k), float(np.ldexp(size, k)), np.ldexp(P, k)
    leaf_lo = lo0 + size * np.ldexp(anchor, lv)
    anchor += 1.0
    leaf_hi = lo0 + size * np.ldexp(anchor, lv)
    del anchor, lv

    def chunk(c0):
        lf = L[c0:c0 + CHUNK]
        lo = np.take(leaf_lo, lf, axis=0)[:, None, :]
        hi = np.take(leaf_hi, lf, axis=0)[:, None, :]
        V = np.take(P, S[c0:c0 + CHUNK], axis=0)
        return np.flatnonzero(((V < lo) | (V > hi)).any(axis=2).any(axis=1)) + c0

    out = [o for o in run(chunk, range(0, M, CHUNK), work=M * S.shape[1]) if len(o)]
    if out:
        defect("simplex-outside-leaf", "simplices with a vertex outside the closed box of their leaf "
                                       "(simplex_leaf)", np.concatenate(out), "simplices", M)


def check_angles(tri, P, S, defect):
    """The angle bound ``tri.variant`` promises (:data:`ANGLE_PROMISES`), if any."""
    promise = ANGLE_PROMISES.get(getattr(tri, "variant", None))
    if promise is None or P.shape[1] != 2 or S.shape[1] != 3:
        return
    M = len(S)
    out = []
    worst = [math.inf, -math.inf]
    for c0 in range(0, M, CHUNK):
        V = np.take(P, S[c0:c0 + CHUNK], axis=0)              # (c, 3, 2)
        if promise == "acute":
            s = np.stack([dot_signs(V[:, (i + 1) % 3], V[:, i], V[:, (i + 2) % 3]) for i in range(3)], axis=1)
            off = np.any(s <= 0, axis=1)
        else:
            W = np.ldexp(V, -_pow2_exp(V))      # exact; differences cannot overflow
            ang = np.empty((len(V), 3))
            for i in range(3):
                a = W[:, (i + 1) % 3] - W[:, i]
                b = W[:, (i + 2) % 3] - W[:, i]
                cross = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
                ang[:, i] = np.degrees(np.arctan2(cross, np.einsum("ij,ij->i", a, b)))
            lo, hi = promise
            off = np.any((ang < lo - ANGLE_TOL) | (ang > hi + ANGLE_TOL), axis=1)
            if off.any():
                worst = [min(worst[0], float(ang[off].min())), max(worst[1], float(ang[off].max()))]
        if off.any():
            out.append(np.flatnonzero(off) + c0)
    if out:
        what = ("an angle of 90 degrees or more (exact)" if promise == "acute" else
                f"an angle outside [{promise[0]}, {promise[1]}] degrees (tolerance {ANGLE_TOL}; "
                f"offenders span [{worst[0]:.6f}, {worst[1]:.6f}])")
        defect("angle-bound", f"variant {tri.variant!r} promises no triangle with {what}; found",
               np.concatenate(out), "triangles", M)


#: Tolerance of the per-square containment of planar quadtree results, in ulps of
#: the largest output or frame coordinate: the tree of the aligned variants lives in a rotated
#: frame (Section 3), and mapping the output back into it rounds each coordinate by a
#: few ulps, on top of the up to 64 ulps by which near-side points were snapped onto
#: square sides there.  In an unrotated frame the comparison is exact.
SQUARE_ULPS = 256


def _square_shift(P, lo0, size, origin):
    """The ``k >= 0`` for which the coordinates, the root square and the frame origin
    scaled by ``2**-k`` stay below ``2**1020`` in magnitude: the centroid (a sum of
    three coordinates), its offset from the root corner and the offsets from the frame
    origin then cannot overflow.  Scaling by a power of two is exact for normal values
    and preserves every comparison of the containment test, so it changes no verdict;
    ``k = 0`` (nothing scaled) below that magnitude."""
    parts = [float(np.max(np.abs(P))) if P.size else 0.0, float(np.max(np.abs(lo0))), abs(size)]
    if origin is not None:
        parts.append(float(np.max(np.abs(origin))))
    m = max(parts)
    if not np.isfinite(m):
        return 0
    return max(0, math.frexp(m)[1] - 1020)


def check_squares(tri, P, S, defect):
    """Every triangle of a planar quadtree result inside one square of its tree
    (Sections 2.2-3: each square is triangulated on its own, clipped to the hull in
    the basic variant): some square must hold its three vertices (closed, within
    :data:`SQUARE_ULPS` in a rotated frame).  The candidate is the square holding the
    centroid, and for slivers along a side (whose rounded centroid may lie a few ulps
    across it) the squares holding the centroid moved by that much along each axis.
    Near float64's largest values everything is first scaled by a power of two
    (:func:`_square_shift`), so that the centroid cannot overflow."""
    tree = tri.tree
    frame = getattr(tri, "frame", None)
    leaves = getattr(tri, "square_leaves", None)
    leaves = np.arange(len(tree.leaf_level)) if leaves is None else np.asarray(leaves)
    anchor = np.asarray(tree.leaf_anchor)[leaves]
    level = np.asarray(tree.leaf_level)[leaves]
    lo0 = np.asarray(tree.root_lo, dtype=np.float64)
    size = float(tree.root_size)
    rotated = frame is not None and not frame.is_identity
    origin = np.asarray(frame.origin, dtype=np.float64) if rotated else None
    k = _square_shift(P, lo0, size, origin)
    if k:                                     # exact: sums of three and differences stay finite
        P, lo0, size = np.ldexp(P, -k), np.ldexp(lo0, -k), float(np.ldexp(size, -k))
        origin = None if origin is None else np.ldexp(origin, -k)
    if rotated:                               # y = (x - origin) @ R.T, the frame's definition
        R = np.asarray(frame.R, dtype=np.float64)
        D = P - origin
        Y = np.stack([D[:, 0] * R[0, 0] + D[:, 1] * R[0, 1], D[:, 0] * R[1, 0] + D[:, 1] * R[1, 1]], axis=1)
    else:
        Y = P
    # output coordinates round at their own magnitude (far from the origin: more than
    # the frame's), and the frame's coordinates at theirs
    mag = max(float(np.max(np.abs(Y))), float(np.max(np.abs(P)))) if len(Y) else 0.0
    tol = SQUARE_ULPS * float(np.spacing(mag)) if rotated else 0.0
    tables = {}
    for lv in np.unique(level):
        sel = np.flatnonzero(level == lv)
        tables[int(lv)] = (sel, RowIndex(anchor[sel]))
    M = len(S)
    # a sliver along a square side may have its rounded centroid a few ulps across it:
    # such triangles are located again from the centroid moved by that much
    nudge = (max(tol, 4 * float(np.spacing(np.max(np.abs(Y))))) if len(Y) else 0.0) / size
    top = 1.0 - 2.0 ** -53

    def locate(cen):
        where = np.full(len(cen), -1, dtype=np.int64)
        cen = np.clip(cen, 0.0, top)
        for lv, (sel, index) in tables.items():
            todo = np.flatnonzero(where < 0)
            if not len(todo):
                break
            hit = index.find(np.floor(np.ldexp(cen[todo], lv)).astype(np.int64))
            ok = hit >= 0
            where[todo[ok]] = sel[hit[ok]]
        return where

    def inside(V, where):
        ok = where >= 0
        w = np.flatnonzero(ok)
        an = anchor[where[w]].astype(np.float64)
        lv = -level[where[w]][:, None]
        lo = (lo0 + size * np.ldexp(an, lv) - tol)[:, None, :]
        hi = (lo0 + size * np.ldexp(an + 1.0, lv) + tol)[:, None, :]
        ok[w] = ~((V[w] < lo) | (V[w] > hi)).any(axis=2).any(axis=1)
        return ok

    def chunk(c0):
        V = np.take(Y, S[c0:c0 + CHUNK], axis=0)                  # (c, 3, 2)
        cen = (V.sum(axis=1) / 3.0 - lo0) / size
        ok = inside(V, locate(cen))
        for dx in (-nudge, 0.0, nudge):
            for dy in (-nudge, 0.0, nudge):
                bad = np.flatnonzero(~ok)
                if not len(bad):
                    break
                ok[bad] = inside(V[bad], locate(cen[bad] + np.array([dx, dy])))
        return np.flatnonzero(~ok) + c0

    out = [o for o in run(chunk, range(0, M, CHUNK), work=3 * M) if len(o)]
    if out:
        defect("triangle-outside-square", "triangles inside no triangulated square (located by their centroid)"
                                          + (f" (tolerance {tol!r} in the rotated frame)" if rotated else ""),
               np.concatenate(out), "triangles", M)
