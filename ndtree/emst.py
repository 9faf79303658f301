"""Exact Euclidean minimum spanning trees in any (small) dimension.

:func:`emst` returns the edges of a minimum spanning tree of the complete
Euclidean graph on ``n`` points, :func:`mst_length` its total length.

Algorithm (``method="numpy"``)
------------------------------
Borůvka's algorithm in which every "shortest edge leaving a component" is
*proved*, from a k-nearest-neighbour table where that suffices and from exact
KD-tree searches (:class:`scipy.spatial.cKDTree`) only where it does not.

1. Points are translated and scaled by their largest bounding-box extent (so
   squared distances neither overflow nor underflow), renumbered in KD-tree
   leaf order (for memory locality), and the ``k`` nearest neighbours of
   every point are computed once, sorted by distance.
2. Every point ``p`` carries a lower bound ``lo_p`` on its *foreign
   distance* (to the nearest point of another component) and possibly a real
   foreign edge of length ``hi_p >= lo_p``.  If ``p``'s list holds a foreign
   point, the first one is exactly ``p``'s nearest foreign point
   (``lo_p = hi_p``), because every point off the list is at least as far as
   the list's last entry ``r_p``; otherwise ``lo_p = r_p``.  Foreign distances
   only grow as components merge, so lower bounds stay valid in later rounds.
3. A component ``C`` is *certified* when no point of ``C`` has
   ``lo_p < h_C = min_C hi``: then the edge attaining ``h_C`` is a shortest
   edge leaving ``C``.  Points that block certificates get sharper bounds or
   exact answers, cheapest first: bounded deeper k-NN searches (each either
   finds the nearest foreign point or proves ``lo_p >= h_C``); for small
   components, one ball query around the component (radius ``h_C`` plus its
   radius contains every foreign point within ``h_C`` of it) followed by
   direct comparison; and, for what is left, a *label-bit split*: blocking
   components get codes ``>= 1``, all others code 0, and for every code bit a
   KD-tree of the points whose bit differs is built, so that the trees
   searched for ``p`` together hold every point of another component and none
   of its own.  (Components whose boxes are at least their caps apart may
   share a code; the points that then go unsearched are provably farther
   than the cap.)  Groups of nearby points are first bounded together by
   ``nf(p) >= nf(centre) - radius``.
4. Certified components merge along their edges, keeping an acyclic subset
   (a spanning forest of the component graph).

Exactness: each kept edge ``e`` is a minimum-weight edge of the cut
``(C, rest)`` for its component ``C``, because its length is a real foreign
distance that is ``<=`` proven lower bounds on the foreign distances of all
points of ``C``.  Keeping any acyclic subset of such edges is safe even with
ties: root each new tree at the one component whose own edge was not kept;
every other component's kept edge then leads to its parent, and inserting the
kept edges into a minimum spanning tree top-down, each by the cut exchange
for its own component, never removes an edge inserted before.  Hence the
result is a minimum spanning tree of the complete graph, up to the rounding
of floating-point distances (as for any floating-point method).  In one
dimension the tree is simply the chain of sorted points.

``method="mlpack"`` calls mlpack's dual-tree Borůvka (optional extra ``fast``:
``pip install 'mwst[fast]'``), also exact.  ``method="auto"`` uses the numpy
path, the faster one on uniform or Gaussian points; mlpack is faster on strongly
clustered data (many tight, well separated clusters).  The ratios are in
``docs/benchmarks.md`` (``benchmarks/bench_emst.py``).
"""
from __future__ import annotations

import numpy as np
# scipy.sparse and scipy.spatial are imported where used: `import ndtree` stays light
# for every script that never asks for an MST

from ._input import as_points, check_option

__all__ = ["emst", "mst_length"]

_METHODS = ("auto", "numpy", "mlpack")

# neighbours per point in the k-NN table, by dimension (tuned on uniform data;
# any k >= 1 gives the same, exact, result)
_DEFAULT_K = {1: 2, 2: 8, 3: 8, 4: 8, 5: 10, 6: 8, 7: 8, 8: 8}


def emst(points, *, method: str = "auto") -> np.ndarray:
    """Edges of an exact Euclidean minimum spanning tree.

    Parameters
    ----------
    points : (n, d) array_like of float, n >= 2, d >= 1
        Distinct, finite points.  Not modified.
    method : {"auto", "numpy", "mlpack"}, optional
        ``"numpy"`` is the pure numpy/scipy algorithm described in the module
        docstring; ``"mlpack"`` uses :func:`mlpack.emst` (optional extra
        ``fast``).  ``"auto"`` (default) uses ``"numpy"``, the faster one on
        uniform-like data; on data made of many tight, well separated
        clusters ``"mlpack"`` can be several times faster.

    Returns
    -------
    edges : (n - 1, 2) ndarray of intp
        Row ``[i, j]`` with ``i < j`` joins points ``i`` and ``j``.  Rows are
        sorted by edge length, then ``i``, then ``j``.  With tied distances
        any one of the minimum spanning trees is returned.

    Raises
    ------
    ValueError
        For invalid points (see :func:`ndtree._input.as_points`) or an unknown
        ``method``.
    ImportError
        If ``method="mlpack"`` and mlpack is not installed.

    Examples
    --------
    >>> import numpy as np
    >>> from ndtree.emst import emst
    >>> pts = np.array([[0.0, 0.0], [3.0, 0.0], [1.0, 0.0], [1.0, 1.5]])
    >>> emst(pts)
    array([[0, 2],
           [2, 3],
           [1, 2]])
    """
    X = as_points(points, min_points=2)
    check_option("method", method, _METHODS)
    a, b = _tree_edges(X, method)
    i, j = np.minimum(a, b), np.maximum(a, b)
    length = _lengths(X, i, j)
    order = np.lexsort((j, i, length))
    return np.stack([i[order], j[order]], axis=1).astype(np.intp, copy=False)


def mst_length(points, *, method: str = "auto") -> float:
    """Total length of a Euclidean minimum spanning tree.

    Parameters
    ----------
    points : (n, d) array_like of float, n >= 2, d >= 1
        Distinct, finite points.  Not modified.
    method : {"auto", "numpy", "mlpack"}, optional
        As for :func:`emst`.

    Returns
    -------
    length : float
        Sum of the Euclidean lengths of the tree's ``n - 1`` edges, each
        computed without intermediate overflow or underflow.

    Examples
    --------
    >>> from ndtree.emst import mst_length
    >>> mst_length([[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]])
    7.0
    >>> mst_length([[1e200], [3e200]])
    2e+200
    """
    X = as_points(points, min_points=2)
    check_option("method", method, _METHODS)
    a, b = _tree_edges(X, method)
    return float(np.sum(np.sort(_lengths(X, a, b))))


# ---------------------------------------------------------------------------
# helpers

def _tree_edges(X: np.ndarray, method: str):
    """Endpoints ``(a, b)`` of the tree edges, unordered."""
    n, d = X.shape
    if method == "mlpack":
        return _emst_mlpack(_normalise(X))
    if d == 1:
        order = np.argsort(X[:, 0], kind="stable")
        return order[:-1], order[1:]
    return _emst_numpy(_normalise(X))


def _normalise(X: np.ndarray) -> np.ndarray:
    """Translate and scale into ``[0, 1]^d`` (or ``[0, 2]^d``) by the largest extent.

    A uniform scale and a translation preserve every comparison of distances,
    and keep squared coordinate differences far from overflow and underflow.
    """
    lo = X.min(axis=0)
    hi = X.max(axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        ext = hi - lo
    if np.all(np.isfinite(ext)):
        s = float(ext.max())
        Y = (X - lo) / s
    else:  # extents beyond the float range: work with halves
        s = float((0.5 * hi - 0.5 * lo).max())
        Y = (0.5 * X - 0.5 * lo) / s
    return np.ascontiguousarray(Y)


def _lengths(X: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Euclidean lengths of the edges ``(i, j)``, scaled per edge (hypot-style)."""
    with np.errstate(over="ignore", invalid="ignore"):
        diff = X[i] - X[j]
        scale = np.abs(diff).max(axis=1)
        safe = np.where(scale > 0, scale, 1.0)
        q = diff / safe[:, None]
        return scale * np.sqrt(np.einsum("ij,ij->i", q, q))


def _emst_mlpack(Y: np.ndarray):
    try:
        import mlpack
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "method='mlpack' needs the optional dependency mlpack: "
            "pip install 'mwst[fast]' (or pip install mlpack)") from exc
    out = np.asarray(mlpack.emst(input_=Y)["output"])
    a = np.rint(out[:, 0]).astype(np.intp)
    b = np.rint(out[:, 1]).astype(np.intp)
    return a, b


def _kdtree(Y):
    from scipy.spatial import cKDTree
    return cKDTree(Y, balanced_tree=False, compact_nodes=False)


def _workers(nq: int) -> int:
    """Threads for a query of ``nq`` points (starting threads costs ~0.1 ms)."""
    return -1 if nq >= 8192 else 1


def _bounds_groups(caps: np.ndarray):
    """Group query points by a rounded-up cap (fewer bounded KD-tree calls).

    Yields ``(positions, bound)``: every position's cap is ``<= bound`` and
    ``bound`` exceeds the largest cap by at most a factor 2.
    """
    finite = np.isfinite(caps)
    if not finite.all():
        yield np.flatnonzero(~finite), np.inf
    pos = np.flatnonzero(finite)
    if not len(pos):
        return
    with np.errstate(divide="ignore"):
        key = np.ceil(np.log2(caps[pos]))
    key[~np.isfinite(key)] = -1e9  # caps of exactly zero
    order = np.argsort(key, kind="stable")
    ks = key[order]
    starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
    ends = np.r_[starts[1:], len(ks)]
    for s, e in zip(starts, ends):
        g = pos[order[s:e]]
        yield g, float(caps[g].max())


class _SplitIndex:
    """Nearest point of *another* component, by splitting on component-code bits.

    The components in ``codes_for`` get codes ``>= 1``, all others code 0.  For
    bit ``b`` and side ``s`` a KD-tree holds the points whose code has bit
    ``b`` different from ``s``.  A query point of code ``c`` is looked up, for
    every bit, in the tree of the other side of ``c``'s bit; the union of those
    trees is the set of points whose code differs from ``c``.

    Without ``caps`` every listed component gets its own code, so that union
    is exactly "all points of other components".  With ``caps`` components
    may share a code when their bounding boxes are at least
    ``max(cap_C, cap_D)`` apart (greedy colouring of the "closer than the
    cap" graph): the points left out are then at least ``cap_C`` away from
    every point of ``C``, so results are exact below ``cap_C`` and every lower
    bound is clipped at ``cap_C``.
    """

    def __init__(self, Y, comp, codes_for, m, caps=None):
        self.Y = Y
        q = len(codes_for)
        colour = np.arange(q)
        self.clip = np.full(m, np.inf)
        if caps is not None and q > 2:
            self.clip[codes_for] = caps
            colour = _colour(Y, comp, codes_for, m, caps)
        code_of = np.zeros(m, np.intp)
        code_of[codes_for] = colour + 1
        self.code_of = code_of
        self.code = code_of[comp]
        self.bits = int(colour.max() + 1).bit_length() if q else 0
        self._trees = {}

    def _tree(self, b, s):
        if (b, s) not in self._trees:
            pts = np.flatnonzero(((self.code >> b) & 1) != s)
            self._trees[b, s] = (_kdtree(self.Y[pts]) if len(pts) else None), pts
        return self._trees[b, s]

    def query(self, X, qcomp, bounds):
        """For query points ``X`` of components ``qcomp`` (all with codes).

        Returns ``found_d, found_t, lower``: the nearest point of another
        component among the searched ones if it lies within ``bounds`` (else
        ``inf, -1``), and a lower bound on the distance to the nearest searched
        point that covers the parts of the search that found nothing.  Points
        not searched are at least ``clip[qcomp]`` away (see the class notes).
        """
        qcode = self.code_of[qcomp]
        found_d = np.full(len(X), np.inf)
        found_t = np.full(len(X), -1, np.intp)
        lower = np.full(len(X), np.inf)
        for b in range(self.bits):
            qbit = (qcode >> b) & 1
            for s in (0, 1):
                src = np.flatnonzero(qbit == s)
                if not len(src):
                    continue
                tree, pts = self._tree(b, s)
                if tree is None:
                    continue
                for g, bound in _bounds_groups(bounds[src]):
                    pos = src[g]
                    dd, ii = tree.query(X[pos], k=1, workers=_workers(len(pos)),
                                        distance_upper_bound=bound * (1 + 1e-9))
                    hit = ii < len(pts)
                    better = hit & (dd < found_d[pos])
                    found_d[pos[better]] = dd[better]
                    found_t[pos[better]] = pts[ii[better]]
                    miss = pos[~hit]
                    lower[miss] = np.minimum(lower[miss], bound)
        return found_d, found_t, lower


def _colour(Y, comp, codes_for, m, caps, max_q=4096):
    """Greedy colouring of the components whose boxes are closer than their caps."""
    q = len(codes_for)
    if q > max_q:
        return np.arange(q)
    slot = np.full(m, -1, np.intp)
    slot[codes_for] = np.arange(q)
    pts = np.flatnonzero(slot[comp] >= 0)
    ps = slot[comp[pts]]
    order = np.argsort(ps, kind="stable")
    ps = ps[order]
    starts = np.flatnonzero(np.r_[True, ps[1:] != ps[:-1]])
    P = Y[pts[order]]
    lo = np.minimum.reduceat(P, starts, axis=0)
    hi = np.maximum.reduceat(P, starts, axis=0)
    # sweep along the widest axis for candidate pairs, then test the boxes
    ax = int(np.argmax(hi.max(axis=0) - lo.min(axis=0)))
    o = np.argsort(lo[:, ax], kind="stable")
    lo, hi, caps = lo[o], hi[o], np.asarray(caps, dtype=float)[o]
    reach_max = float(caps.max())
    end = np.searchsorted(lo[:, ax], hi[:, ax] + reach_max, side="left")
    end = np.maximum(end, np.arange(1, q + 1))
    count = end - np.arange(1, q + 1)
    if count.sum() > 64 * q:  # dense: colouring would not pay
        return np.arange(q)
    i = np.repeat(np.arange(q), count)
    j = np.arange(len(i)) - np.repeat(np.cumsum(count) - count, count) + i + 1
    gap = np.maximum(0.0, np.maximum(lo[j] - hi[i], lo[i] - hi[j]))
    reach = np.maximum(caps[i], caps[j])
    close = np.einsum("ij,ij->i", gap, gap) < reach * reach
    i, j = o[i[close]], o[j[close]]
    rows = np.concatenate([i, j])
    cols = np.concatenate([j, i])
    order = np.argsort(rows, kind="stable")
    indptr = np.searchsorted(rows[order], np.arange(q + 1))
    adj = cols[order].tolist()
    ptr = indptr.tolist()
    colour = [-1] * q
    for v in np.argsort(-np.diff(indptr), kind="stable").tolist():
        used = {colour[u] for u in adj[ptr[v]:ptr[v + 1]]}
        c = 0
        while c in used:
            c += 1
        colour[v] = c
    return np.asarray(colour, dtype=np.intp)


class _Boruvka:
    """State of the certified Borůvka iteration (see the module docstring)."""

    def __init__(self, Y: np.ndarray, k: int):
        n = len(Y)
        # renumber the points in the KD-tree's leaf order: neighbours then sit
        # close together in memory, which makes every later gather much faster
        self.perm = _kdtree(Y).indices
        Y = np.ascontiguousarray(Y[self.perm])
        self.Y = Y
        self.n = n
        self.k = k = min(k + 1, n)
        self.tree = _kdtree(Y)
        dist, idx = self.tree.query(Y, k=k, workers=-1)
        dist = dist.reshape(n, k)
        idx = idx.reshape(n, k)
        self.r = dist[:, -1].copy()  # every point off the list is at least this far
        if k > 1 and np.array_equal(idx[:, 0], np.arange(n)):
            dist, idx = dist[:, 1:], idx[:, 1:]  # drop self (always same component)
        self.dist = np.ascontiguousarray(dist)
        self.idx = np.ascontiguousarray(idx)
        self.comp = np.arange(n)
        self.m = n
        self.live = np.arange(n)  # points whose list still has a foreign entry
        self.inter = np.empty(0, np.intp)  # all the others ("interior" points)
        self.lo = np.zeros(n)  # lower bound on the foreign distance of interior points
        self.ext_t = np.full(n, -1, np.intp)  # a foreign edge found by a refinement
        self.ext_d = np.full(n, np.inf)
        self.has_ext = np.zeros(n, bool)  # ext_t >= 0

    # -- bookkeeping -------------------------------------------------------
    def _scan_live(self):
        """Exact nearest foreign entry of every live point; retire the others."""
        live = self.live
        comp = self.comp
        L = self.idx[live]
        cl = comp[live]
        mask = comp[L] != cl[:, None]
        has = mask.any(axis=1)
        if not has.all():
            new = live[~has]
            self.lo[new] = self.r[new]
            self.inter = np.concatenate([self.inter, new])
            live, mask, L, cl = live[has], mask[has], L[has], cl[has]
            self.live = live
        j = mask.argmax(axis=1)
        self.f = self.dist[live, j]
        self.ft = L[np.arange(len(live)), j]

    def _bounds(self):
        """Best known foreign edge ``minhi`` per component, and the certified ones.

        Also sets ``blocking``: the interior points whose lower bound is below
        their component's ``minhi`` (a component is certified iff it has none).
        """
        comp, m = self.comp, self.m
        minhi = np.full(m, np.inf)
        np.minimum.at(minhi, comp[self.live], self.f)
        E = np.flatnonzero(self.has_ext)
        ce = comp[E]
        ok = comp[self.ext_t[E]] != ce
        self.Ev, self.Ec = E[ok], ce[ok]
        np.minimum.at(minhi, self.Ec, self.ext_d[self.Ev])
        ci = comp[self.inter]
        blk = self.lo[self.inter] < minhi[ci]
        self.blocking = self.inter[blk]
        cert = np.ones(m, bool)
        cert[ci[blk]] = False
        return minhi, cert

    def _record(self, Q, found_d, found_t, lower):
        """Store refined bounds for the points ``Q``."""
        et = self.ext_t[Q]
        valid = et >= 0
        valid[valid] = self.comp[et[valid]] != self.comp[Q[valid]]
        hit = found_t >= 0
        take = hit & (~valid | (found_d < self.ext_d[Q]))
        self.ext_t[Q[take]] = found_t[take]
        self.ext_d[Q[take]] = found_d[take]
        self.has_ext[Q[take]] = True
        # exact where the found edge is no longer than every unexplored bound
        new_lo = np.where(hit & (found_d <= lower), found_d, lower)
        self.lo[Q] = np.maximum(self.lo[Q], new_lo)

    # -- exact queries -----------------------------------------------------
    def _refine_knn(self, Q, caps, kmax):
        """Deeper bounded k-NN searches in the global tree; returns the unresolved."""
        n, comp = self.n, self.comp
        k = min(2 * self.k, n)
        todo = np.arange(len(Q))
        while len(todo):
            nxt = []
            for g, bound in _bounds_groups(caps[todo]):
                pos = todo[g]
                P = Q[pos]
                dd, ii = self.tree.query(self.Y[P], k=k, workers=_workers(len(P)),
                                         distance_upper_bound=bound * (1 + 1e-9))
                dd = dd.reshape(len(P), k)
                ii = ii.reshape(len(P), k)
                valid = ii < n
                foreign = valid & (comp[np.where(valid, ii, 0)] != comp[P][:, None])
                has = foreign.any(axis=1)
                j = foreign.argmax(axis=1)
                rows = np.arange(len(P))
                found_d = np.where(has, dd[rows, j], np.inf)
                found_t = np.where(has, ii[rows, j], -1)
                full = valid[:, -1] & ~has
                # nothing foreign within the bound, or within the k-th distance
                lower = np.where(has, found_d, np.where(full, dd[:, -1], bound))
                self._record(P, found_d, found_t, lower)
                nxt.append(pos[full])
            todo = np.concatenate(nxt) if nxt else np.empty(0, np.intp)
            if k >= min(kmax, n):
                break
            k = min(2 * k, n)
        return Q[todo]

    def _refine_split(self, index, Q, caps):
        """Exact nearest foreign point (below ``caps``) of the points ``Q``."""
        found_d, found_t, lower = index.query(self.Y[Q], self.comp[Q], caps)
        lower = np.minimum(np.minimum(lower, found_d), index.clip[self.comp[Q]])
        self._record(Q, found_d, found_t, lower)

    def _refine_groups(self, index, minhi):
        """Lower bounds for whole groups of blocking points at once.

        A group of points of one component with centre ``c`` and radius ``rho``
        gets ``nf(p) >= nf(c) - rho`` for all its points, where ``nf(c)``, the
        distance from ``c`` to the nearest point of another component, comes
        from one query.  Groups are taken coarse to fine: whole components,
        then runs of the KD-tree order.  A group that does not reach its
        component's best edge is left to the next, finer level.
        """
        comp, Y = self.comp, self.Y
        cap = minhi.copy()
        prev = 0
        for level in (0, 4096, 512, 64, 8):
            Q = self.blocking
            if len(Q) < 2:
                return
            cq = comp[Q]
            if level == 0:
                order = np.argsort(cq, kind="stable")
                Q, cq = Q[order], cq[order]
                brk = cq[1:] != cq[:-1]
            else:
                key = Q // level
                brk = (key[1:] != key[:-1]) | (cq[1:] != cq[:-1])
            starts = np.flatnonzero(np.r_[True, brk])
            size = np.diff(np.r_[starts, len(Q)])
            P = Y[Q]
            lo_c = np.minimum.reduceat(P, starts, axis=0)
            hi_c = np.maximum.reduceat(P, starts, axis=0)
            centre = 0.5 * (lo_c + hi_c)
            gid = np.repeat(np.arange(len(starts)), size)
            diff = P - centre[gid]
            rho = np.sqrt(np.maximum.reduceat(np.einsum("ij,ij->i", diff, diff), starts))
            rho = rho * (1 + 1e-12) + 1e-300  # cover rounding in the radius
            gc = cq[starts]
            big = size >= 2
            if not big.any() or 4 * len(starts) < 5 * prev:
                continue  # nothing to group, or hardly finer than the last level
            prev = len(starts)
            g = np.flatnonzero(big)
            found_d, _, lower = index.query(centre[g], gc[g], cap[gc[g]] + rho[g])
            # nf(p) >= nf(centre) - rho for the searched points; the others
            # are at least clip away from every point of the component
            lb = np.minimum(np.minimum(found_d, lower) - rho[g], index.clip[gc[g]])
            # an upper estimate: every point of the group is within found + rho
            est = found_d + rho[g]
            np.minimum.at(cap, gc[g], est)
            upd = np.repeat(np.where(big, -np.inf, 0.0), size)
            upd[np.isin(gid, g)] = np.repeat(lb, size[g])
            self.lo[Q] = np.maximum(self.lo[Q], upd)
            # drop the points whose group is settled: bounds against current caps
            ci = comp[self.blocking]
            keep = self.lo[self.blocking] < np.minimum(minhi, cap)[ci]
            self.blocking = self.blocking[keep]

    def _exact_small(self, P, size):
        """Exact nearest foreign point of ``P`` (components of at most ``size``).

        The ``|C| + 1`` nearest points of a point of component ``C`` include one
        outside ``C``, so one unbounded k-NN query per point settles it.
        """
        need = size[self.comp[P]] + 1
        kk = np.minimum(self.n, 1 << np.ceil(np.log2(need)).astype(np.int64))
        for k in np.unique(kk):
            Q = P[kk == k]
            dd, ii = self.tree.query(self.Y[Q], k=int(k), workers=_workers(len(Q)))
            dd = dd.reshape(len(Q), -1)
            ii = ii.reshape(len(Q), -1)
            foreign = self.comp[ii] != self.comp[Q][:, None]
            j = foreign.argmax(axis=1)
            rows = np.arange(len(Q))
            self._record(Q, dd[rows, j], ii[rows, j], dd[rows, j])

    def _refine_balls(self, minhi, max_size=4096, max_pairs=1 << 17, max_total=1 << 24):
        """Exact foreign distances below the cap, for small compact components.

        For a component ``C`` with centre ``c``, radius ``rho`` and cap ``h``,
        every point of another component within ``h`` of some point of ``C``
        lies within ``h + rho`` of ``c``.  One k-NN query with ``k`` at least
        the size of that ball collects them all, and the blocking points of
        ``C`` are compared with them directly.  Components whose comparison
        would cost more than ``max_pairs`` distances are left alone.
        """
        comp, Y, m, n = self.comp, self.Y, self.m, self.n
        Q = self.blocking
        size = np.bincount(comp, minlength=m)
        cand = np.unique(comp[Q])
        cand = cand[(size[cand] <= max_size) & np.isfinite(minhi[cand])]
        if not len(cand):
            return
        slot = np.full(m, -1, np.intp)
        slot[cand] = np.arange(len(cand))
        pts = np.flatnonzero(slot[comp] >= 0)
        ps = slot[comp[pts]]
        order = np.argsort(ps, kind="stable")
        pts, ps = pts[order], ps[order]
        starts = np.flatnonzero(np.r_[True, ps[1:] != ps[:-1]])
        P = Y[pts]
        centre = 0.5 * (np.minimum.reduceat(P, starts, axis=0)
                        + np.maximum.reduceat(P, starts, axis=0))
        diff = P - centre[ps]
        rho = np.sqrt(np.maximum.reduceat(np.einsum("ij,ij->i", diff, diff), starts))
        cap = minhi[cand]
        r = (cap + rho) * (1 + 1e-9) + 1e-300
        count = np.asarray(self.tree.query_ball_point(
            centre, r, return_length=True, workers=_workers(len(cand))))
        # blocking points per candidate component
        qs = slot[comp[Q]]
        Q, qs = Q[qs >= 0], qs[qs >= 0]
        o = np.argsort(qs, kind="stable")
        Q, qs = Q[o], qs[o]
        nb = np.bincount(qs, minlength=len(cand))
        qstart = np.r_[0, np.cumsum(nb)]
        cost = nb * count
        ok = np.flatnonzero((nb > 0) & (cost <= max_pairs))
        ok = ok[np.cumsum(cost[ok]) <= max_total]
        if not len(ok):
            return
        # the balls' points as arrays: a k-NN query with k >= the ball's size
        kk = np.minimum(n, 1 << np.ceil(np.log2(np.maximum(count[ok], 1))).astype(np.int64))
        out_p, out_d, out_t, out_lo = [], [], [], []
        for k in np.unique(kk).tolist():
            sel = ok[kk == k]
            _, ii = self.tree.query(centre[sel], k=k, workers=_workers(len(sel)),
                                    distance_upper_bound=float(r[sel].max()) * (1 + 1e-9))
            ii = ii.reshape(len(sel), k)
            for t, i in enumerate(sel.tolist()):
                F = ii[t]
                F = F[F < n]
                F = F[comp[F] != cand[i]]
                B = Q[qstart[i]:qstart[i + 1]]
                if len(F):
                    D = Y[B][:, None, :] - Y[F][None, :, :]
                    D = np.einsum("ijk,ijk->ij", D, D)
                    j = D.argmin(axis=1)
                    fd = np.sqrt(D[np.arange(len(B)), j])
                    ft = F[j]
                else:
                    fd = np.full(len(B), np.inf)
                    ft = np.full(len(B), -1, np.intp)
                out_p.append(B)
                out_d.append(fd)
                out_t.append(ft)
                out_lo.append(np.minimum(fd, cap[i]))
        self._record(np.concatenate(out_p), np.concatenate(out_d),
                     np.concatenate(out_t), np.concatenate(out_lo))

    def _resolve(self, minhi, full: bool):
        """Sharpen the bounds of the points that block certificates."""
        comp = self.comp
        Q = self.blocking
        if full:
            # components without any known foreign edge: one exact query each
            P = Q[~np.isfinite(minhi[comp[Q]])]
            if len(P):
                pc = comp[P]
                order = np.lexsort((-self.lo[P], pc))  # largest lower bound first
                first = np.r_[True, pc[order][1:] != pc[order][:-1]]
                reps = P[order][first]
                size = np.bincount(comp, minlength=self.m)
                small = size[comp[reps]] <= 2048
                if small.any():
                    self._exact_small(reps[small], size)
                if not small.all():
                    big = reps[~small]
                    index = _SplitIndex(self.Y, comp, comp[big], self.m)
                    self._refine_split(index, big, np.full(len(big), np.inf))
                minhi, _ = self._bounds()
                Q = self.blocking
        # cheap: deeper searches in the global tree
        Q = Q[np.isfinite(minhi[comp[Q]])]
        if len(Q) and (not full or len(Q) <= max(4096, self.n // 16)):
            self._refine_knn(Q, minhi[comp[Q]], kmax=4 * self.k)
            minhi, _ = self._bounds()
        if not full or not len(self.blocking):
            return
        # exact for small components: one ball query each
        self._refine_balls(minhi)
        minhi, _ = self._bounds()
        if not len(self.blocking):
            return
        # exact: the label-bit split, on groups first, then on single points
        bc = np.unique(comp[self.blocking])
        index = _SplitIndex(self.Y, comp, bc, self.m, caps=minhi[bc])
        self._refine_groups(index, minhi)
        minhi, _ = self._bounds()
        # probe the most promising points of each component first: their exact
        # edges tighten the caps, which settles most of the others
        for _ in range(3):
            Q = self.blocking
            if len(Q) <= 4 * len(np.unique(comp[Q])) + 64:
                break
            cq = comp[Q]
            order = np.lexsort((self.lo[Q], cq))
            Q, cq = Q[order], cq[order]
            starts = np.flatnonzero(np.r_[True, cq[1:] != cq[:-1]])
            rank = np.arange(len(Q)) - np.repeat(starts, np.diff(np.r_[starts, len(Q)]))
            P = Q[rank < 4]
            self._refine_split(index, P, minhi[comp[P]])
            minhi, _ = self._bounds()
        Q = self.blocking
        if len(Q) and len(Q) <= max(4096, self.n // 16):
            self._refine_knn(Q, minhi[comp[Q]], kmax=2 * self.k)
            minhi, _ = self._bounds()
        Q = self.blocking
        if len(Q):
            self._refine_split(index, Q, minhi[comp[Q]])

    # -- main loop ---------------------------------------------------------
    def run(self):
        ea, eb = [], []
        while self.m > 1:
            self._scan_live()
            minhi, cert = self._bounds()
            ncert = int(np.count_nonzero(cert))
            if ncert < self.m:
                # cheap deeper searches when only a few points block; the full
                # exact resolution when fewer than half the components certify
                full = 2 * ncert < self.m
                if full or len(self.blocking) <= max(64, len(self.live) // 64):
                    self._resolve(minhi, full)
                    minhi, cert = self._bounds()
            a, b = self._select(minhi, cert)
            self._merge(a, b, ea, eb)
        if not ea:
            return np.empty(0, np.intp), np.empty(0, np.intp)
        return self.perm[np.concatenate(ea)], self.perm[np.concatenate(eb)]

    def _select(self, minhi, cert):
        """One certified shortest edge ``a -> b`` per certified component."""
        m = self.m
        live, comp = self.live, self.comp
        sa = np.full(m, -1, np.intp)
        sb = np.full(m, -1, np.intp)
        cl = comp[live]
        w = np.flatnonzero(self.f == minhi[cl])
        sa[cl[w]] = live[w]
        sb[cl[w]] = self.ft[w]
        Ev, Ec = self.Ev, self.Ec
        w = np.flatnonzero(self.ext_d[Ev] == minhi[Ec])
        w = w[sa[Ec[w]] < 0]
        sa[Ec[w]] = Ev[w]
        sb[Ec[w]] = self.ext_t[Ev[w]]
        C = np.flatnonzero(cert & (sa >= 0))
        return sa[C], sb[C]

    def _merge(self, a, b, ea, eb):
        """Join components along an acyclic subset of the chosen edges."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components, minimum_spanning_tree
        m, comp = self.m, self.comp
        ca, cb = comp[a], comp[b]
        G = coo_matrix((np.ones(len(a)), (ca, cb)), shape=(m, m)).tocsr()
        F = minimum_spanning_tree(G).tocoo()
        key = np.minimum(ca, cb) * m + np.maximum(ca, cb)
        fkey = np.minimum(F.row, F.col).astype(np.int64) * m + np.maximum(F.row, F.col)
        order = np.argsort(key, kind="stable")
        pos = order[np.searchsorted(key[order], fkey)]
        ea.append(a[pos])
        eb.append(b[pos])
        ncomp, lab = connected_components(G, directed=False)
        self.comp = lab[comp].astype(np.intp, copy=False)
        self.m = int(ncomp)


def _emst_numpy(Y: np.ndarray, k: int | None = None):
    n, d = Y.shape
    if k is None:
        k = _DEFAULT_K.get(d, 8)
    return _Boruvka(Y, k).run()
