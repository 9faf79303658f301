"""Exact Euclidean minimum spanning trees in any (small) dimension.

:func:`emst` returns the edges of a minimum spanning tree of the complete
Euclidean graph on ``n`` points, :func:`mst_length` its total length.

Algorithm (``method="numpy"``)
------------------------------
Borůvka's algorithm, with the "nearest foreign neighbour" queries answered
from a k-nearest-neighbour table wherever that table *proves* the answer, and
by exact KD-tree searches only where it cannot:

1. The points are translated and scaled by their bounding-box extent (so that
   squared distances neither overflow nor underflow), put into a
   :class:`scipy.spatial.cKDTree`, and the ``k`` nearest neighbours of every
   point are computed once, sorted by distance.
2. Each Borůvka round needs, for every current component ``C``, a shortest
   edge leaving ``C``.  For a point ``p`` whose neighbour list contains a point
   of another component, the first such entry is *exactly* ``p``'s nearest
   foreign point (the list holds the ``k`` nearest points in order, and every
   point outside it is at least as far as the last entry ``r_p``).  For a
   point whose whole list lies inside ``C``, ``r_p`` is only a *lower bound*
   on its foreign distance.  Every point therefore carries a lower bound
   ``lo_p`` and (possibly) a real foreign edge of length ``hi_p >= lo_p``.
   A component is *certified* when ``min_C hi <= min_C lo``: then the edge
   attaining ``min_C hi`` is a shortest edge leaving ``C``.
3. Points that block a certificate (``lo_p < min_C hi``) are resolved
   exactly: first by deeper k-NN searches bounded by ``min_C hi`` (each one
   either finds the nearest foreign point or raises ``lo_p``), and if that is
   not enough by a *label-bit split*: the blocking components get distinct
   codes ``1..q`` and all others code ``0``; for every bit ``b`` a KD-tree of
   the points whose code has the other value of ``b`` is built, so every point
   of another component lies in one of the trees queried for ``p`` and none of
   ``p``'s own component does.  The minimum over the bits is ``p``'s exact
   nearest foreign point.  Lower bounds stay valid in later rounds because
   foreign distances can only grow as components merge.
4. Certified components merge along their chosen edges; an acyclic subset of
   those edges is kept (a spanning forest of the component graph).

Exactness: every kept edge is a shortest edge leaving some current component,
and every certified value is either an exact nearest-foreign distance or is
no larger than proven lower bounds for all other points of the component, so
the chosen edge is a minimum of the cut (component, rest).  Keeping any
acyclic subset of such edges is safe even with ties: in each new tree root it
at the one component whose edge was not kept; every other component's kept
edge leads to its parent, and inserting the kept edges into an MST top-down by
the cut-exchange argument never removes a previously inserted edge.  Hence
the result is a minimum spanning tree of the complete graph (up to the
rounding of floating-point distances, which is the same one every exact
method in floating point has).  In one dimension the tree is simply the chain
of sorted points.

``method="mlpack"`` calls mlpack's dual-tree Borůvka (``pip install
mwst[fast]``), also exact.  ``method="auto"`` uses the numpy path, which on
the benchmarks in ``benchmarks/bench_emst.py`` is faster than mlpack for
uniform and clustered data in 2-D and 3-D.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree
from scipy.spatial import cKDTree

from ._input import as_points, check_option

__all__ = ["emst", "mst_length"]

_METHODS = ("auto", "numpy", "mlpack")

# neighbours per point in the k-NN table, by dimension (tuned on uniform data)
_DEFAULT_K = {1: 2, 2: 8, 3: 10, 4: 12, 5: 14, 6: 16, 7: 16, 8: 16}


def emst(points, *, method: str = "auto") -> np.ndarray:
    """Edges of an exact Euclidean minimum spanning tree.

    Parameters
    ----------
    points : (n, d) array_like of float, n >= 2, d >= 1
        Distinct, finite points.  Not modified.
    method : {"auto", "numpy", "mlpack"}, optional
        ``"numpy"`` is the pure numpy/scipy algorithm described in the module
        docstring; ``"mlpack"`` uses :func:`mlpack.emst` (optional extra
        ``fast``); ``"auto"`` (default) picks the faster available one, which
        is currently always ``"numpy"``.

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
    return cKDTree(Y, balanced_tree=False, compact_nodes=False)


def _bounds_groups(caps: np.ndarray):
    """Group query points by a rounded-up cap (fewer bounded KD-tree calls).

    Yields ``(positions, bound)``: every position's cap is ``<= bound`` and
    ``bound`` exceeds the largest cap by at most a factor ``2**0.25``.
    """
    finite = np.isfinite(caps)
    if not finite.all():
        yield np.flatnonzero(~finite), np.inf
    pos = np.flatnonzero(finite)
    if not len(pos):
        return
    with np.errstate(divide="ignore"):
        key = np.ceil(np.log2(caps[pos]) * 4.0)
    key[~np.isfinite(key)] = -1e9  # caps of exactly zero
    order = np.argsort(key, kind="stable")
    ks = key[order]
    starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
    ends = np.r_[starts[1:], len(ks)]
    for s, e in zip(starts, ends):
        g = pos[order[s:e]]
        yield g, float(caps[g].max())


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
        self.inter = np.empty(0, np.intp)  # all others
        self.lo = np.zeros(n)  # lower bound on the foreign distance (interior points)
        self.ext_t = np.full(n, -1, np.intp)  # a known foreign edge (interior points)
        self.ext_d = np.full(n, np.inf)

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
        rows = np.arange(len(live))
        self.f = self.dist[live, j]
        self.ft = L[rows, j]

    def _bounds(self):
        """Per component: best known foreign edge ``minhi`` and ``minlo``."""
        comp, m, inter = self.comp, self.m, self.inter
        ci = comp[inter]
        et = self.ext_t[inter]
        ok = et >= 0
        ok[ok] = comp[et[ok]] != ci[ok]
        hi = np.where(ok, self.ext_d[inter], np.inf)
        minhi = np.full(m, np.inf)
        np.minimum.at(minhi, comp[self.live], self.f)
        np.minimum.at(minhi, ci, hi)
        minlo = np.full(m, np.inf)
        np.minimum.at(minlo, ci, self.lo[inter])
        self.hi_i, self.ci = hi, ci
        return minhi, minlo

    def _candidates(self, minhi):
        """Interior points whose lower bound is below their component's best edge."""
        sel = self.lo[self.inter] < minhi[self.ci]
        # a point whose known edge already matches its lower bound is exact
        sel &= self.hi_i > self.lo[self.inter]
        return self.inter[sel]

    def _record(self, Q, found_d, found_t, lower):
        """Store refined bounds for the points ``Q``."""
        et = self.ext_t[Q]
        valid = et >= 0
        valid[valid] = self.comp[et[valid]] != self.comp[Q[valid]]
        hit = found_t >= 0
        take = hit & (~valid | (found_d < self.ext_d[Q]))
        self.ext_t[Q[take]] = found_t[take]
        self.ext_d[Q[take]] = found_d[take]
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
                dd, ii = self.tree.query(self.Y[P], k=k, workers=-1,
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

    def _refine_split(self, Q, caps):
        """Exact nearest foreign point (below ``caps``) by the label-bit split."""
        comp, Y = self.comp, self.Y
        qc = comp[Q]
        blocking, qcode = np.unique(qc, return_inverse=True)
        qcode = qcode.reshape(-1) + 1
        code_of = np.zeros(self.m, np.intp)
        code_of[blocking] = np.arange(1, len(blocking) + 1)
        code = code_of[comp]
        found_d = np.full(len(Q), np.inf)
        found_t = np.full(len(Q), -1, np.intp)
        lower = np.full(len(Q), np.inf)
        for b in range(int(len(blocking)).bit_length()):
            bit = (code >> b) & 1
            qbit = (qcode >> b) & 1
            for s in (0, 1):
                src = np.flatnonzero(qbit == s)
                if not len(src):
                    continue
                pts = np.flatnonzero(bit != s)
                if not len(pts):
                    continue
                tree = _kdtree(Y[pts])
                for g, bound in _bounds_groups(caps[src]):
                    pos = src[g]
                    dd, ii = tree.query(Y[Q[pos]], k=1, workers=-1,
                                        distance_upper_bound=bound * (1 + 1e-9))
                    hit = ii < len(pts)
                    better = hit & (dd < found_d[pos])
                    found_d[pos[better]] = dd[better]
                    found_t[pos[better]] = pts[ii[better]]
                    lower[pos[~hit]] = np.minimum(lower[pos[~hit]], bound)
        lower = np.minimum(lower, found_d)
        self._record(Q, found_d, found_t, lower)

    def _resolve(self, minhi, minlo, full: bool):
        """Sharpen bounds of the points that block certificates."""
        if full:
            # components without any known foreign edge: one exact query each
            open_ = np.flatnonzero(~np.isfinite(minhi))
            if len(open_):
                inter, ci = self.inter, self.ci
                sel = np.isin(ci, open_)
                P, pc = inter[sel], ci[sel]
                order = np.lexsort((-self.lo[P], pc))  # largest lower bound first
                first = np.r_[True, pc[order][1:] != pc[order][:-1]]
                reps = P[order][first]
                self._refine_split(reps, np.full(len(reps), np.inf))
                minhi, minlo = self._bounds()
        Q = self._candidates(minhi)
        Q = Q[np.isfinite(minhi[self.comp[Q]])]
        if not len(Q):
            return
        rest = self._refine_knn(Q, minhi[self.comp[Q]], kmax=4 * self.k)
        if full and len(rest):
            minhi, minlo = self._bounds()
            Q = self._candidates(minhi)
            if len(Q):
                self._refine_split(Q, minhi[self.comp[Q]])

    # -- main loop ---------------------------------------------------------
    def run(self):
        ea, eb = [], []
        while self.m > 1:
            self._scan_live()
            minhi, minlo = self._bounds()
            cert = minhi <= minlo
            ncert = int(cert.sum())
            if ncert < self.m:
                # cheap deeper searches when only a few points block; the full
                # exact resolution when fewer than half the components certify
                full = 2 * ncert < self.m
                nblock = len(self._candidates(minhi))
                if full or nblock <= max(64, len(self.live) // 64):
                    self._resolve(minhi, minlo, full)
                    minhi, minlo = self._bounds()
                    cert = minhi <= minlo
            a, b = self._select(minhi, cert)
            self._merge(a, b, ea, eb)
        if not ea:
            return np.empty(0, np.intp), np.empty(0, np.intp)
        return self.perm[np.concatenate(ea)], self.perm[np.concatenate(eb)]

    def _select(self, minhi, cert):
        """One certified shortest edge ``a -> b`` per certified component."""
        m = self.m
        live, inter, comp = self.live, self.inter, self.comp
        sa = np.full(m, -1, np.intp)
        sb = np.full(m, -1, np.intp)
        cl = comp[live]
        w = np.flatnonzero(self.f == minhi[cl])
        sa[cl[w]] = live[w]
        sb[cl[w]] = self.ft[w]
        w = np.flatnonzero(self.hi_i == minhi[self.ci])
        w = w[sa[self.ci[w]] < 0]
        sa[self.ci[w]] = inter[w]
        sb[self.ci[w]] = self.ext_t[inter[w]]
        C = np.flatnonzero(cert & (sa >= 0))
        return sa[C], sb[C]

    def _merge(self, a, b, ea, eb):
        """Join components along an acyclic subset of the chosen edges."""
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
        k = _DEFAULT_K.get(d, 16)
    return _Boruvka(Y, k).run()
