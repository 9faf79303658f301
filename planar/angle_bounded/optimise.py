"""The local optimisation of step 6 of :mod:`planar.angle_bounded` (not in the
paper): a vectorised pattern search that moves Steiner vertices until every angle is
back in :data:`~planar.angle_bounded.frame.ANGLE_BOUNDS`, and the angle-violation
measure it optimises.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ndtree import _threads
from ndtree._keys import argsort as _argsort, ranges as _ranges

from .cells import take_rows
from .frame import ANGLE_BOUNDS
from .mesh import LEAF_PIECE, id_dtype, leaf_tris

__all__ = ["improve_angles", "tri_violation", "tri_violation_idx", "violating_tris"]


def violating_tris(mesh, X, leaves, changed, lo, hi, above=None):
    """Ids of the triangles of ``leaves`` with a vertex in ``changed`` and an angle
    outside ``[lo, hi]`` (coordinates ``X``), in the leaves' order: piece by piece
    of leaves on threads, so the blocks' triangle ids are never listed at once.
    ``above = (mask, angle)`` (optional; ``mask`` over the mesh's triangles, all
    False): set where a triangle with a vertex in ``changed`` has an angle above
    ``angle`` or one outside ``[lo, hi]``.

    Parameters
    ----------
    mesh : Mesh
    X : (V, 2) float64
        The coordinates.
    leaves : (k,) int
        Leaf ids.
    changed : (V,) bool
        The vertices that changed.
    lo, hi : float
        The bounds in degrees.
    above : (mask, angle), optional
        Also marks, in ``mask``, the triangles with an angle above ``angle``.

    Returns
    -------
    (b,) int
        The violating triangles' ids.
    """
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

    Parameters
    ----------
    V : (..., 3, 2) float64
        The triangles' corners.
    lo, hi : float
        The bounds in degrees (:data:`~planar.angle_bounded.frame.ANGLE_BOUNDS`).
    cmin : bool
        Also return the cosine of each triangle's largest angle.

    Returns
    -------
    (...) float64, or a pair of them with ``cmin``
        The violation in degrees (to first order near the bounds).
    """
    return _violation_xy(V[..., 0, 0], V[..., 0, 1], V[..., 1, 0], V[..., 1, 1], V[..., 2, 0], V[..., 2, 1],
                         lo, hi, cmin)


#: elements per piece of the elementwise kernels: their temporaries (64 KB) stay in
#: cache and below glibc's mmap threshold, so they are reused instead of being
#: fresh pages (whose clearing is costly)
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
        # table of V entries whose pages would all be touched, or a search among
        # the distinct values)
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
    """:func:`tri_violation` of triangles ``X[T]``, in cache-sized chunks.

    Parameters
    ----------
    X : (V, 2) float64
    T : (t, 3) int
    lo, hi : float
        The bounds in degrees.
    chunk : int
        Triangles per chunk.

    Returns
    -------
    (t,) float64
    """
    out = np.empty(len(T))
    for i in range(0, len(T), chunk):
        out[i:i + chunk] = tri_violation(take_rows(X, T[i:i + chunk]), lo, hi)
    return out


def improve_angles(coords, tris, movable, lo=ANGLE_BOUNDS[0], hi=ANGLE_BOUNDS[1], *, iters=200, seed=0, look=None,
                   check=None, changed=None, report=None, inplace=False, star_tris=None):
    """Local optimisation after the warp (step 6; a vectorised pattern search).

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
    the stars around triangles still outside the bounds; the neighbours of the
    bad triangles' vertices join (the sub-mesh is rebuilt around what is left)
    once the count of bad triangles stops falling or drops below 1/64 of the
    first count.

    Parameters
    ----------
    coords : (V, 2) float64
        Vertex coordinates.
    tris : (T, 3) int
        Counter-clockwise triangles.
    movable : (V,) bool
        The vertices that may move.
    lo, hi : float
        The angle bounds in degrees (default :data:`ANGLE_BOUNDS`).
    iters : int
        Largest number of rounds.
    seed : int
        Seed of the random priorities.
    look : (k,) int, optional
        Triangle ids where violations can be; must contain the whole star of every
        movable vertex.  Default: every triangle.
    check : (j,) int, optional
        A subset of ``look`` that narrows where violations are searched.
    changed : (V,) bool, optional
        Narrows the search to the triangles of ``look`` with a changed vertex.
    report : dict, optional
        Receives ``"unrepaired"`` (the number of triangles still outside
        ``[lo, hi]`` at the end), ``"rounds"`` (the rounds that moved vertices) and
        ``"stars"`` (the ids of the triangles at every vertex that may have moved:
        the sub-meshes' triangles; no other triangle changes).
    inplace : bool
        Move the vertices of ``coords`` itself.
    star_tris : callable, optional
        A function of vertex ids giving triangle ids of ``look`` that hold every
        triangle of ``look`` at those vertices, in ``look``'s order; the stars of
        the few candidate vertices are then read from there instead of scanning
        ``look``.

    Returns
    -------
    (V, 2) float64
        The moved coordinates (``coords`` itself with ``inplace=True``).

    References
    ----------
    Not in the paper: it restores the tile angles of Theorem 4 (Section 3.2) that
    the warp distorts.
    """
    report = {} if report is None else report
    report["unrepaired"] = 0
    report["stars"] = np.zeros(0, dtype=np.int64)
    X = coords if inplace else coords.copy()
    rng = np.random.default_rng(seed)
    if look is None:
        # (with star_tris and check, ``look`` is never read: no list of every triangle)
        look = np.zeros(0, dtype=np.int64) if star_tris is not None and check is not None else np.arange(len(tris))
    prob = _Problem(X, tris, movable, np.asarray(look), star_tris, lo, hi, [])
    bad = prob.violating(check, changed)
    report["unrepaired"] = int(len(bad))
    if not len(bad):
        return X
    # (flags over the vertices, reused: fresh pages cost their page faults)
    prob.scratch = [np.zeros(-(-len(X) // 64) * 64, dtype=bool) for _ in range(2)]
    mov_bad = np.take(movable, take_rows(tris, bad))
    stuck = int((~(mov_bad[:, 0] | mov_bad[:, 1] | mov_bad[:, 2])).sum())     # no movable vertex at all
    if not mov_bad.any():
        return X
    # first the stars of the bad triangles' own vertices; their neighbours join
    # only where the bad triangles stop decreasing
    s = prob.search(bad, ring=False)
    moved_sets = [s.ids]
    n_first = int((s.tv > 0).sum())
    rounds = 0
    n_bad = len(s.tv) + 1
    for it in range(iters):
        badt = np.flatnonzero(s.tv > 0)
        if not len(badt):
            break
        rounds = it + 1
        if not s.ringed and (len(badt) >= n_bad or 64 * len(badt) < n_first):
            # a stall in the first sub-mesh (no neighbours yet), or falling below
            # 1/64 of the first count (the first sub-mesh's per-round passes would
            # dominate the long tail): rebuilt around the bad triangles, with their
            # vertices' neighbours
            s.write_back(X)
            s = prob.search(s.ids[badt], ring=True)
            moved_sets.append(s.ids)
            badt = np.flatnonzero(s.tv > 0)
            n_bad = len(badt) + 1
        a = s.active(badt, n_bad)
        if not len(a):
            break
        n_bad = len(badt)
        _move_round(s, s.independent(a, rng), it, lo, hi)
    s.write_back(X)
    report["unrepaired"] = stuck + int((s.tv > 0).sum())
    report["rounds"] = rounds
    report["stars"] = np.concatenate(moved_sets)
    return X


#: the eight move directions of :func:`improve_angles` (diagonal and axis-parallel ones alternate)
_DIRS = np.stack([np.cos(np.linspace(0, 2 * np.pi, 8, endpoint=False)),
                  np.sin(np.linspace(0, 2 * np.pi, 8, endpoint=False))], 1)

#: first step of a vertex, in units of its star's mean edge (:func:`improve_angles`)
_STEP0 = 0.06


def _touches(mask, T):
    """Rows of T with a vertex in ``mask``."""
    B = np.take(mask, T)
    return B[:, 0] | B[:, 1] | B[:, 2]


@dataclass
class _Problem:
    """What :func:`improve_angles` works on: the coordinates ``X`` (moved in place),
    the triangles, the movable vertices, the triangles ``look`` where violations can
    be (``star_tris``: a shortcut to the stars of a few vertices), the bounds, and
    two reusable vertex masks."""

    X: np.ndarray
    tris: np.ndarray
    movable: np.ndarray
    look: np.ndarray
    star_tris: object
    lo: float
    hi: float
    scratch: list

    def violating(self, check, changed):
        """Ids of the triangles outside the bounds: among ``check`` if given, else
        among the triangles of ``look`` (with a vertex in ``changed`` if given)."""
        X, tris, lo, hi = self.X, self.tris, self.lo, self.hi
        if check is None and changed is None:
            return self.look[tri_violation_idx(X, take_rows(tris, self.look), lo, hi) > 0]
        if changed is None:
            check = np.asarray(check)
            return check[tri_violation_idx(X, take_rows(tris, check), lo, hi) > 0]
        # the rows of ``look`` with a changed vertex that violate the bounds
        return self.look_rows(changed, violating=True)

    def look_rows(self, mask, violating=False):
        """The triangles of ``look`` with a vertex in ``mask``: (ids, rows), by chunks
        of ``look`` (cache-sized gathers, no copy of all its rows; 16 chunks a task on
        threads, results in order).  ``violating=True``: only the ids of those outside
        the bounds."""
        look = self.look
        if self.star_tris is not None and not violating:
            look = self.star_tris(np.flatnonzero(mask))       # a superset of the rows wanted, in order
        tris, X, lo, hi, chunk = self.tris, self.X, self.lo, self.hi, _LOOK_CHUNK

        def task(i0):
            ids, rows = [], []
            for i in range(i0, min(len(look), i0 + 16 * chunk), chunk):
                Tc = take_rows(tris, look[i:i + chunk])
                r = np.flatnonzero(_touches(mask, Tc))
                if violating:
                    r = r[tri_violation(take_rows(X, Tc[r]), lo, hi) > 0]
                ids.append(look[i + r])
                rows.append(Tc[r])
            return ids, rows

        parts = _threads.run(task, range(0, len(look), 16 * chunk), work=len(look))
        ids = [a for p in parts for a in p[0]]
        if violating:
            return np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64)
        if not ids:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 3), dtype=tris.dtype)
        return np.concatenate(ids), np.concatenate([a for p in parts for a in p[1]])

    def search(self, bad, ring):
        """The :class:`_Search` on the compacted stars of the movable vertices of
        triangles ``bad`` (global ids) and, with ``ring``, of their neighbours."""
        X, tris = self.X, self.tris
        cand = self.scratch[0][:len(X)]
        cand.fill(False)
        cand[take_rows(tris, bad).ravel()] = True
        if ring:
            cand[self.look_rows(cand)[1].ravel()] = True       # neighbours make room
        cand &= self.movable                # (``look`` holds the whole star of each)
        ids, rows = self.look_rows(cand)
        used, Tl = _distinct(rows, len(X), mark=self.scratch[1])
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
        xl, yl = X[used, 0], X[used, 1]
        return _Search(ids=ids, Tl=Tl, used=used, xl=xl, yl=yl, cl=cl, fv=fv, ft=ft, o1=o1, o2=o2, nslot=nslot,
                       sstart=np.cumsum(nslot) - nslot, tv=_violations(Tl, xl, yl, self.lo, self.hi),
                       step=np.full(len(xl), _STEP0), pr=np.full(len(xl), -1.0), ringed=ring)


@dataclass
class _Search:
    """One compacted sub-mesh of :func:`improve_angles`: global triangle ids, local
    triangles ``Tl``, vertex ids ``used`` and coordinates ``xl, yl``, candidate flags
    ``cl``, and a CSR over (vertex, triangle) slots sorted by vertex (``fv`` the
    vertex, ``ft`` the triangle, ``o1, o2`` the slot's other two corners in
    counter-clockwise order; ``nslot, sstart`` per vertex); per triangle its
    violation ``tv``, per vertex its step ``step`` and priority ``pr`` (-1: inactive);
    ``ringed``: the neighbours are in."""

    ids: np.ndarray
    Tl: np.ndarray
    used: np.ndarray
    xl: np.ndarray
    yl: np.ndarray
    cl: np.ndarray
    fv: np.ndarray
    ft: np.ndarray
    o1: np.ndarray
    o2: np.ndarray
    nslot: np.ndarray
    sstart: np.ndarray
    tv: np.ndarray
    step: np.ndarray
    pr: np.ndarray
    ringed: bool

    def stars(self, vs):
        """(vertex, triangle) slot ids of the stars of candidate vertices ``vs``."""
        return _ranges(self.sstart[vs], self.nslot[vs])

    def write_back(self, X):
        """The sub-mesh's coordinates into ``X``."""
        X[self.used, 0] = self.xl
        X[self.used, 1] = self.yl

    def active(self, badt, n_bad):
        """The candidate vertices of the bad triangles ``badt``; after a round that did
        not reduce the bad triangles (``n_bad``: their count before it), also the
        candidates around them (one ring: neighbours make room)."""
        take = np.take
        a = _distinct(take_rows(self.Tl, badt), len(self.xl), inverse=False)
        a = a[take(self.cl, a)]
        if len(a) and len(badt) >= n_bad:
            a = _distinct(take_rows(self.Tl, take(self.ft, self.stars(a))), len(self.xl), inverse=False)
            a = a[take(self.cl, a)]
        return a

    def independent(self, a, rng):
        """An independent set of the active vertices ``a``: a vertex moves if it has
        the top random priority in every triangle of its star among the active
        vertices there."""
        take, pr = np.take, self.pr
        pr[a] = rng.random(len(a))                   # -1 for the inactive
        sl = self.stars(a)
        # (np.take: 1-D gathers, faster than fancy indexing)
        Pt = np.maximum(np.maximum(take(pr, take(self.fv, sl)), take(pr, take(self.o1, sl))),
                        take(pr, take(self.o2, sl)))
        na = take(self.nslot, a)
        win = np.logical_and.reduceat(np.repeat(take(pr, a), na) >= Pt, np.cumsum(na) - na)
        pr[a] = -1.0
        return a[win]


class _Stars(NamedTuple):
    """The stars of the moving vertices ``sv`` in a round of :func:`improve_angles`:
    per slot its triangle ``tt``, the vertex ``(x0, y0)`` and the other corners, and
    the slot's star ``own``; per star its slot count ``nrow`` and first slot ``first``."""

    tt: np.ndarray
    x0: np.ndarray
    y0: np.ndarray
    x1: np.ndarray
    y1: np.ndarray
    x2: np.ndarray
    y2: np.ndarray
    nrow: np.ndarray
    first: np.ndarray
    own: np.ndarray


def _move_round(s, sv, it, lo, hi):
    """Round ``it`` for the independent vertices ``sv`` of :class:`_Search` ``s``: each
    tries the centroid of its link and four moves of its step (diagonal or
    axis-parallel, alternating) and keeps the best that improves its star's worst
    violation; the violations around moved vertices are refreshed and the steps
    grow after a success and halve after a failure."""
    take, xl, yl = np.take, s.xl, s.yl
    rows = s.stars(sv)
    r1, r2 = take(s.o1, rows), take(s.o2, rows)
    nrow = take(s.nslot, sv)
    xs, ys = take(xl, sv), take(yl, sv)
    st = _Stars(tt=take(s.ft, rows), x0=np.repeat(xs, nrow), y0=np.repeat(ys, nrow), x1=take(xl, r1),
                y1=take(yl, r1), x2=take(xl, r2), y2=take(yl, r2), nrow=nrow, first=np.cumsum(nrow) - nrow,
                own=np.repeat(np.arange(len(sv)), nrow))
    best_x, best_y = _best_moves(st, _moves(st, xs, ys, take(s.step, sv), it),
                                 np.maximum.reduceat(take(s.tv, st.tt), st.first), lo, hi)
    xl[sv] += best_x
    yl[sv] += best_y
    moved = (best_x != 0) | (best_y != 0)
    # refresh the violations of the triangles around moved vertices
    mt = st.tt[np.repeat(moved, nrow)]
    Tm = take_rows(s.Tl, mt)
    s.tv[mt] = _violation_xy(*(take(c, Tm[:, k]) for k in range(3) for c in (xl, yl)), lo, hi)
    s.step[sv[moved]] = np.minimum(s.step[sv[moved]] * 1.5, 0.25)
    s.step[sv[~moved]] *= 0.5


def _moves(st, xs, ys, step, it):
    """The moves tried in round ``it``: the centroid of each link (each link vertex
    is in two star triangles) and four of the eight directions, of the vertex's step
    in units of its star's mean edge length."""
    x0, y0, x1, y1, x2, y2, nrow, first = st.x0, st.y0, st.x1, st.y1, st.x2, st.y2, st.nrow, st.first
    cen_x = np.add.reduceat(x1 + x2, first) / (2 * nrow) - xs
    cen_y = np.add.reduceat(y1 + y2, first) / (2 * nrow) - ys
    el = (np.hypot(x1 - x0, y1 - y0) + np.hypot(x2 - x1, y2 - y1) + np.hypot(x0 - x2, y0 - y2)) / 3
    hs = np.add.reduceat(el, first) / nrow * step
    return [(cen_x, cen_y)] + [(ux * hs, uy * hs) for ux, uy in _DIRS[(it % 2)::2]]


def _best_moves(st, moves, best_v, lo, hi):
    """Per star the move (``(dx, dy)``, zero for none) whose star's worst violation is
    lowest and below ``best_v`` (the current one) by more than 1e-9; the moves'
    stars are measured on threads, by pieces."""
    take, own, first = np.take, st.own, st.first
    x0, y0, x1, y1, x2, y2 = st.x0, st.y0, st.x1, st.y1, st.x2, st.y2

    def worst(move):
        dx, dy = move
        v = np.empty(len(x0))
        for i in range(0, len(x0), _PIECE):
            sl = slice(i, i + _PIECE)
            o = own[sl]
            v[sl] = _violation_piece(x0[sl] + take(dx, o), y0[sl] + take(dy, o), x1[sl], y1[sl], x2[sl], y2[sl],
                                     lo, hi)
        return np.maximum.reduceat(v, first)

    best_x = np.zeros(len(first))
    best_y = np.zeros(len(first))
    for (dx, dy), ww in zip(moves, _threads.run(worst, moves, work=5 * len(x0))):
        better = ww < best_v - 1e-9
        best_v = np.where(better, ww, best_v)
        best_x = np.where(better, dx, best_x)
        best_y = np.where(better, dy, best_y)
    return best_x, best_y


def _violations(Tl, xl, yl, lo, hi):
    """:func:`tri_violation` of the local triangles ``Tl`` (coordinates ``xl, yl``),
    in pieces on threads."""
    tv = np.empty(len(Tl))
    chunk = _LOOK_CHUNK

    def task(i0):             # on threads: disjoint slices of tv
        for i in range(i0, min(len(Tl), i0 + 16 * chunk), _PIECE):
            Tc = Tl[i:i + _PIECE]
            tv[i:i + len(Tc)] = _violation_piece(*(np.take(c, Tc[:, k]) for k in range(3) for c in (xl, yl)),
                                                 lo, hi)

    _threads.run(task, range(0, len(Tl), 16 * chunk), work=len(Tl))
    return tv
