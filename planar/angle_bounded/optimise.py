"""The local optimisation of step 6 of :mod:`planar.angle_bounded` (not in the
paper): a vectorised pattern search that moves Steiner vertices until every angle is
back in :data:`~planar.angle_bounded.frame.ANGLE_BOUNDS`, and the angle-violation
measure it optimises.
"""
from __future__ import annotations

import math

import numpy as np

from ndtree import _threads
from ndtree._keys import argsort as _argsort, ranges as _ranges

from .cells import take_rows
from .mesh import LEAF_PIECE, id_dtype, leaf_tris

__all__ = ["improve_angles", "tri_violation", "tri_violation_idx", "violating_tris"]


def violating_tris(mesh, X, leaves, changed, lo, hi, above=None):
    """Ids of the triangles of ``leaves`` with a vertex in ``changed`` and an angle
    outside ``[lo, hi]`` (coordinates ``X``), in the leaves' order: piece by piece
    of leaves on threads, so the 2.6e7 triangle ids of the blocks at 10^5 points
    are never listed at once (0.2 GB and ~0.9 s less than listing them).
    ``above = (mask, angle)`` (optional; ``mask`` over the mesh's triangles, all
    False): set where a triangle with a vertex in ``changed`` has an angle above
    ``angle`` or one outside ``[lo, hi]``."""
    tris = mesh.tris
    if above is not None:
        flag, c_above = above[0], math.cos(math.radians(above[1]))

    def piece(l0):                # on threads: the pieces' triangles are disjoint
        ids = leaf_tris(mesh, leaves[l0:l0 + LEAF_PIECE])
        Tc = take_rows(tris, ids)
        B = np.take(changed, Tc)
        r = np.flatnonzero(B[:, 0] | B[:, 1] | B[:, 2])
        V = take_rows(X, Tc[r])
        if above is None:
            return ids[r[tri_violation(V, lo, hi) > 0]]
        v, cmin = tri_violation(V, lo, hi, cmin=True)
        bad = v > 0
        flag[np.take(ids, r)] = bad | (cmin < c_above)
        return ids[r[bad]]

    parts = _threads.run(piece, range(0, len(leaves), LEAF_PIECE), work=int(mesh.leaf_ntri[leaves].sum()))
    return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)


def tri_violation(V, lo, hi, cmin=False):
    """Worst violation of [lo, hi] (degrees) over the angles of triangles ``V (..., 3, 2)``,
    negative when all angles are inside (a margin); +inf for non-positive orientation.
    ``cmin=True``: also the cosine of each triangle's largest angle.

    Computed from cosines (no arctan): ``(cos t - cos lo) / sin lo`` and
    ``(cos hi - cos t) / sin hi`` are first-order exact near the bounds, where the
    comparisons of the local optimisation happen, and monotone in ``t`` everywhere.
    """
    return _violation_xy(V[..., 0, 0], V[..., 0, 1], V[..., 1, 0], V[..., 1, 1], V[..., 2, 0], V[..., 2, 1],
                         lo, hi, cmin)


#: elements per piece of the elementwise kernels: their temporaries (64 KB) stay in
#: cache and below glibc's mmap threshold, so they are reused instead of being
#: fresh pages (page clearing is most of this machine's system time)
_PIECE = 1 << 13

#: rows of ``look`` per gather in :func:`improve_angles`
_LOOK_CHUNK = 1 << 14


def _violation_xy(x0, y0, x1, y1, x2, y2, lo, hi, cmin=False):
    """:func:`tri_violation` of the triangles with corners ``(x_k, y_k)`` (arrays),
    in pieces of :data:`_PIECE` elements."""
    k = len(x0)
    if k <= _PIECE:
        return _violation_piece(x0, y0, x1, y1, x2, y2, lo, hi, cmin)
    out = np.empty(k)
    cm = np.empty(k) if cmin else None
    for i in range(0, k, _PIECE):
        j = min(k, i + _PIECE)
        res = _violation_piece(x0[i:j], y0[i:j], x1[i:j], y1[i:j], x2[i:j], y2[i:j], lo, hi, cmin)
        if cmin:
            out[i:j], cm[i:j] = res
        else:
            out[i:j] = res
    return (out, cm) if cmin else out


def _violation_piece(x0, y0, x1, y1, x2, y2, lo, hi, with_cmin=False):
    ax, ay = x1 - x0, y1 - y0      # edge 0 -> 1
    bx, by = x2 - x1, y2 - y1      # edge 1 -> 2
    cx, cy = x0 - x2, y0 - y2      # edge 2 -> 0
    la = ax * ax + ay * ay
    lb = bx * bx + by * by
    lc = cx * cx + cy * cy
    cr = ax * by - ay * bx
    with np.errstate(invalid="ignore", divide="ignore"):
        c0 = -(ax * cx + ay * cy) / np.sqrt(la * lc)
        c1 = -(ax * bx + ay * by) / np.sqrt(la * lb)
        c2 = -(bx * cx + by * cy) / np.sqrt(lb * lc)
    cmax = np.maximum(np.maximum(c0, c1), c2)        # smallest angle
    cmin = np.minimum(np.minimum(c0, c1), c2)        # largest angle
    clo, slo = np.cos(np.radians(lo)), np.sin(np.radians(lo))
    chi, shi = np.cos(np.radians(hi)), np.sin(np.radians(hi))
    v = np.maximum((cmax - clo) / slo, (chi - cmin) / shi) * (180.0 / np.pi)
    v = np.where(cr > 0, v, np.inf)
    return (v, cmin) if with_cmin else v


def _distinct(T, V, inverse=True, mark=None):
    """The distinct values of ``T`` (ints in ``[0, V)``), ascending, by a mask of
    ``V`` flags (no sort); with ``inverse``, also ``T`` renumbered by their rank
    (what ``np.unique(T, return_inverse=True)`` gives, reshaped like ``T``).
    ``mark`` (optional): a bool array of at least ``V`` rounded up to 64 entries
    to use for the flags (overwritten)."""
    flat = T.reshape(-1)
    size = -(-V // 64) * 64
    if mark is None or len(mark) < size:
        mark = np.zeros(size, dtype=bool)
    else:
        mark = mark[:size]
        mark.fill(False)
    mark[flat] = True
    used = np.flatnonzero(mark)
    if not inverse:
        return used
    if 2 * T.size < V and not hasattr(np, "bitwise_count"):          # numpy < 2.0 (Blender's)
        out = np.empty(flat.shape, dtype=id_dtype(len(used)))

        def search(i):
            out[i:i + (1 << 18)] = np.searchsorted(used, flat[i:i + (1 << 18)])

        _threads.run(search, range(0, len(flat), 1 << 18), work=len(flat))
        return used, out.reshape(T.shape)
    if 2 * T.size < V:
        # fewer values than ids: each value's rank is the count of flags below it, from
        # the flags packed 64 to a word (a table V / 8 bytes long, instead of a rank
        # table of V entries whose pages would all be touched: at 10^5 points
        # 0.5 s, a search among the distinct values 0.16 s, this 0.07 s)
        words = np.packbits(mark, bitorder="little").view(np.uint64)
        del mark
        cnt = np.bitwise_count(words)
        below = np.cumsum(cnt, dtype=np.int64)
        below -= cnt
        out = np.empty(flat.shape, dtype=id_dtype(len(used)))       # (int32: half the sub-mesh's memory)
        one = np.uint64(1)

        def piece(i):            # on threads: disjoint slices of out
            v = flat[i:i + (1 << 16)]
            w = v >> 6
            low = np.left_shift(one, (v & 63).astype(np.uint64)) - one
            out[i:i + len(v)] = np.take(below, w) + np.bitwise_count(np.take(words, w) & low)

        _threads.run(piece, range(0, len(flat), 1 << 16), work=len(flat))
        return used, out.reshape(T.shape)
    rank = np.empty(V, dtype=id_dtype(len(used)))        # only the used entries are written or read
    rank[used] = np.arange(len(used))
    return used, np.take(rank, T)


def tri_violation_idx(X, T, lo, hi, chunk=1 << 16):
    """:func:`tri_violation` of triangles ``X[T]``, in cache-sized chunks."""
    out = np.empty(len(T))
    for i in range(0, len(T), chunk):
        out[i:i + chunk] = tri_violation(take_rows(X, T[i:i + chunk]), lo, hi)
    return out


def improve_angles(coords, tris, movable, lo=36.0, hi=80.0, *, iters=200, seed=0, look=None, check=None,
                   changed=None, report=None, inplace=False, star_tris=None):
    """Local optimisation after the warp (a vectorised pattern search).

    Vertices in ``movable`` that belong to a triangle with an angle outside
    ``[lo, hi]`` -- and their neighbours -- are moved to improve the worst angle of
    their star: each round an independent set of them (no two share a triangle;
    chosen by random priorities) tries four moves of its own step length (the
    diagonal or the axis-parallel ones, alternating) and the centroid of its
    link, and keeps the best if it improves the star's worst angle (the step
    grows after a success and halves after a failure).  Moving only
    independent vertices makes every accepted move an exact improvement of the
    stars involved, so the worst angle never gets worse and no triangle inverts.
    Works on the compacted sub-mesh of the stars involved, and each round only on
    the stars around triangles still outside the bounds.  ``look`` (triangle ids,
    optional) says where violations can be and must contain the whole star of
    every movable vertex; by default every triangle is examined.  ``check``
    (optional, a subset of ``look``) narrows where violations are searched;
    ``changed`` (optional, a vertex mask) narrows it to the triangles of ``look``
    with a changed vertex.  ``report`` (a dict, optional) receives
    ``"unrepaired"``: the number of triangles still outside ``[lo, hi]`` at the
    end, ``"rounds"``: the rounds that moved vertices, and ``"stars"``: the ids
    of the triangles at every vertex that may have moved (the sub-meshes'
    triangles; no other triangle changes).  ``inplace=True``
    moves the vertices of ``coords`` itself.  ``star_tris`` (optional): a function
    of vertex ids giving triangle ids of ``look`` that hold every triangle of
    ``look`` at those vertices, in ``look``'s order; the stars of the few
    candidate vertices are then read from there instead of scanning ``look``.
    """
    report = {} if report is None else report
    report["unrepaired"] = 0
    report["stars"] = np.zeros(0, dtype=np.int64)
    X = coords if inplace else coords.copy()
    rng = np.random.default_rng(seed)
    if look is None:
        # (with star_tris and check, ``look`` is never read: no list of every triangle)
        look = np.zeros(0, dtype=np.int64) if star_tris is not None and check is not None else np.arange(len(tris))
    look = np.asarray(look)
    chunk = _LOOK_CHUNK

    def touches(mask, T):
        """Rows of T with a vertex in ``mask``."""
        B = np.take(mask, T)
        return B[:, 0] | B[:, 1] | B[:, 2]

    def look_rows(mask, violating=False):
        """The triangles of ``look`` with a vertex in ``mask``: (ids, rows), by chunks
        of ``look`` (cache-sized gathers, no copy of all its rows; 16 chunks a task on
        threads, results in order).  ``violating=True``: only the ids of those outside
        ``[lo, hi]``."""
        def task(i0):
            ids, rows = [], []
            for i in range(i0, min(len(look), i0 + 16 * chunk), chunk):
                Tc = take_rows(tris, look[i:i + chunk])
                r = np.flatnonzero(touches(mask, Tc))
                if violating:
                    r = r[tri_violation(take_rows(X, Tc[r]), lo, hi) > 0]
                ids.append(look[i + r])
                rows.append(Tc[r])
            return ids, rows
        nonlocal look
        full = look
        if star_tris is not None and not violating:
            look = star_tris(np.flatnonzero(mask))       # a superset of the rows wanted, in order
        parts = _threads.run(task, range(0, len(look), 16 * chunk), work=len(look))
        look = full
        ids = [a for p in parts for a in p[0]]
        if violating:
            return np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64)
        if not ids:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=tris.dtype)
        return np.concatenate(ids), np.concatenate([a for p in parts for a in p[1]])

    if check is None and changed is None:
        bad = look[tri_violation_idx(X, take_rows(tris, look), lo, hi) > 0]
    elif changed is None:
        check = np.asarray(check)
        bad = check[tri_violation_idx(X, take_rows(tris, check), lo, hi) > 0]
    else:
        # the rows of ``look`` with a changed vertex that violate the bounds
        bad = look_rows(changed, violating=True)
    report["unrepaired"] = int(len(bad))
    if not len(bad):
        return X
    # (flags over the vertices, reused: a fresh 25 MB at 10^5 points costs its page faults)
    scratch = [np.zeros(-(-len(X) // 64) * 64, dtype=bool) for _ in range(2)]
    mov_bad = np.take(movable, take_rows(tris, bad))
    stuck = int((~(mov_bad[:, 0] | mov_bad[:, 1] | mov_bad[:, 2])).sum())     # no movable vertex at all
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    dirs = np.stack([np.cos(ang), np.sin(ang)], 1)

    def submesh(bad, ring):
        """The compacted stars of the movable vertices of triangles ``bad`` (global
        ids) and, with ``ring``, of their neighbours: global triangle ids, local
        triangles, vertex ids and coordinates, candidate flags, and a CSR over
        (vertex, triangle) slots sorted by vertex, with the slot's other two corners
        in counter-clockwise order."""
        cand = scratch[0][:len(X)]
        cand.fill(False)
        cand[take_rows(tris, bad).ravel()] = True
        if ring:
            cand[look_rows(cand)[1].ravel()] = True       # neighbours make room
        cand &= movable                     # (``look`` holds the whole star of each)
        ids, rows = look_rows(cand)
        used, Tl = _distinct(rows, len(X), mark=scratch[1])
        cl = cand[used]
        flat = Tl.ravel()
        keep = cl[flat]
        fv = flat[keep]
        ft = np.repeat(np.arange(len(Tl), dtype=Tl.dtype), 3)[keep]
        o1 = Tl[:, [1, 2, 0]].ravel()[keep]
        o2 = Tl[:, [2, 0, 1]].ravel()[keep]
        order = _argsort(fv)
        fv, ft, o1, o2 = _threads.run(lambda v: np.take(v, order), (fv, ft, o1, o2), work=4 * len(order))
        nslot = np.bincount(fv, minlength=len(used))
        return ids, Tl, used, X[used, 0], X[used, 1], cl, fv, ft, o1, o2, nslot, np.cumsum(nslot) - nslot

    def violations(Tl, xl, yl):
        tv = np.empty(len(Tl))

        def task(i0):             # on threads: disjoint slices of tv
            for i in range(i0, min(len(Tl), i0 + 16 * chunk), _PIECE):
                Tc = Tl[i:i + _PIECE]
                tv[i:i + len(Tc)] = _violation_piece(*(np.take(c, Tc[:, k]) for k in range(3) for c in (xl, yl)),
                                                     lo, hi)

        _threads.run(task, range(0, len(Tl), 16 * chunk), work=len(Tl))
        return tv

    # first the stars of the bad triangles' own vertices; their neighbours join
    # only where the bad triangles stop decreasing (at 10^5 points: the last one
    # or two of ~110000)
    ringed = False
    if not mov_bad.any():
        return X
    ids, Tl, used, xl, yl, cl, fv, ft, o1, o2, nslot, sstart = submesh(bad, ringed)
    moved_sets = [ids]
    tv_all = violations(Tl, xl, yl)
    n_first = int((tv_all > 0).sum())
    step = np.full(len(xl), 0.06)          # per vertex, in units of its star's mean edge
    pr = np.full(len(xl), -1.0)

    def stars(vs):
        """(vertex, triangle) slot ids of the stars of candidate vertices ``vs``."""
        return _ranges(sstart[vs], nslot[vs])

    take = np.take
    rounds = 0
    n_bad = len(tv_all) + 1
    for it in range(iters):
        badt = np.flatnonzero(tv_all > 0)
        if not len(badt):
            break
        rounds = it + 1
        # active: the candidates of bad triangles; after a round that did not reduce
        # the bad triangles, also the candidates around them (one ring: neighbours
        # make room).  A stall in the first sub-mesh (no neighbours yet) first
        # rebuilds it around what is left, with the neighbours; so does falling
        # below 1/64 of the first count (the first sub-mesh is ~30 times the
        # second: its per-round passes dominate the long tail).  At 10^5 points:
        # the ring every round took 88 rounds and 8.1 s, only after a stall 38
        # rounds and 5.1 s, with the first sub-mesh without neighbours 53 rounds
        # and 3.1-3.5 s, and rebuilt at 1/64 42 rounds and ~0.2 s less (0
        # unrepaired each time).
        if not ringed and (len(badt) >= n_bad or 64 * len(badt) < n_first):
            # the sub-mesh is rebuilt around the bad triangles, with their vertices' neighbours
            X[used, 0] = xl
            X[used, 1] = yl
            ringed = True
            ids, Tl, used, xl, yl, cl, fv, ft, o1, o2, nslot, sstart = submesh(ids[badt], ringed)
            moved_sets.append(ids)
            tv_all = violations(Tl, xl, yl)
            step = np.full(len(xl), 0.06)
            pr = np.full(len(xl), -1.0)
            badt = np.flatnonzero(tv_all > 0)
            n_bad = len(badt) + 1
        a = _distinct(take_rows(Tl, badt), len(xl), inverse=False)
        a = a[take(cl, a)]
        if not len(a):
            break
        if len(badt) >= n_bad:
            a = _distinct(take_rows(Tl, take(ft, stars(a))), len(xl), inverse=False)
            a = a[take(cl, a)]
        n_bad = len(badt)
        # an independent set: a vertex moves if it has the top priority in every
        # triangle of its star among the active vertices there
        pr[a] = rng.random(len(a))                   # -1 for the inactive
        sl = stars(a)
        # (np.take: 1-D gathers ~1.5x faster than fancy indexing in numpy 2.4)
        Pt = np.maximum(np.maximum(take(pr, take(fv, sl)), take(pr, take(o1, sl))), take(pr, take(o2, sl)))
        na = take(nslot, a)
        win = np.logical_and.reduceat(np.repeat(take(pr, a), na) >= Pt, np.cumsum(na) - na)
        pr[a] = -1.0
        sv = a[win]
        rows = stars(sv)
        tt = take(ft, rows)
        r1, r2 = take(o1, rows), take(o2, rows)
        x1, y1 = take(xl, r1), take(yl, r1)
        x2, y2 = take(xl, r2), take(yl, r2)
        nrow = take(nslot, sv)
        first = np.cumsum(nrow) - nrow
        xs, ys = take(xl, sv), take(yl, sv)
        x0, y0 = np.repeat(xs, nrow), np.repeat(ys, nrow)
        best_v = np.maximum.reduceat(take(tv_all, tt), first)
        best_x = np.zeros(len(sv))
        best_y = np.zeros(len(sv))
        # the centroid of the link (each link vertex is in two star triangles)
        cen_x = np.add.reduceat(x1 + x2, first) / (2 * nrow) - xs
        cen_y = np.add.reduceat(y1 + y2, first) / (2 * nrow) - ys
        # step unit: the mean edge length of the star
        el = (np.hypot(x1 - x0, y1 - y0) + np.hypot(x2 - x1, y2 - y1) + np.hypot(x0 - x2, y0 - y2)) / 3
        hs = np.add.reduceat(el, first) / nrow * take(step, sv)
        # the centroid of the link and four of the eight directions (alternating
        # diagonal and axis-parallel rounds)
        moves = [(cen_x, cen_y)] + [(ux * hs, uy * hs) for ux, uy in dirs[(it % 2)::2]]

        own = np.repeat(np.arange(len(sv)), nrow)

        def worst(move):          # on threads: each move's star worst violations, by pieces
            dx, dy = move
            v = np.empty(len(x0))
            for i in range(0, len(x0), _PIECE):
                sl = slice(i, i + _PIECE)
                o = own[sl]
                v[sl] = _violation_piece(x0[sl] + take(dx, o), y0[sl] + take(dy, o), x1[sl], y1[sl], x2[sl], y2[sl],
                                         lo, hi)
            return np.maximum.reduceat(v, first)

        for (dx, dy), ww in zip(moves, _threads.run(worst, moves, work=5 * len(x0))):
            better = ww < best_v - 1e-9
            best_v = np.where(better, ww, best_v)
            best_x = np.where(better, dx, best_x)
            best_y = np.where(better, dy, best_y)
        xl[sv] += best_x
        yl[sv] += best_y
        moved = (best_x != 0) | (best_y != 0)
        # refresh the violations of the triangles around moved vertices
        mt = tt[np.repeat(moved, nrow)]
        Tm = take_rows(Tl, mt)
        tv_all[mt] = _violation_xy(*(take(c, Tm[:, k]) for k in range(3) for c in (xl, yl)), lo, hi)
        step[sv[moved]] = np.minimum(step[sv[moved]] * 1.5, 0.25)
        step[sv[~moved]] *= 0.5
    X[used, 0] = xl
    X[used, 1] = yl
    report["unrepaired"] = stuck + int((tv_all > 0).sum())
    report["rounds"] = rounds
    report["stars"] = np.concatenate(moved_sets)
    return X
