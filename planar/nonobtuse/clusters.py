"""The cluster shortcut of the nonobtuse triangulation (Section 3.3, Theorem 5;
Figs. 7 and 8(a)) -- built with our own connection, :mod:`planar.nonobtuse.bridge`.

A *cluster* is a group of two or more points (not all) whose extent ``e`` (the
longer side of its bounding box, Chebyshev) is at most ``1 /`` :data:`ISOLATION`
of the distance to every other point; :func:`find_clusters` finds the maximal
ones, of any size, from the Euclidean minimum spanning tree, and the clusters
inside a cluster are found again when its own tree is built (step 3).  Without the
shortcut the quadtree separates it level by level, a ring of squares per level
(``O(log(D / e))`` Steiner points); with it:

1. The cluster is replaced by one *proxy* point at its centre.  The tree keeps
   every other point :data:`~planar.angle_bounded.PROXY_BLOCK` squares away and a
   uniform block of leaves around the proxy's square wide enough for its warp
   (at most ``PROXY_BLOCK`` squares), and the warp moves the square's four tiles
   rigidly so that their common corner lands on the proxy (the "local
   rearrangement" that places the cluster at the centre of its square): the
   proxy's star is the exact canonical corner star
   (:func:`planar.nonobtuse.templates.corner_star`).
2. The star is replaced by a chain of bridges (:func:`planar.nonobtuse.chains.chains`;
   :func:`~planar.nonobtuse.templates.bridge`,
   :func:`~planar.nonobtuse.templates.annulus`): octagon, annulus, a 4 x 4 block of
   tiles whose centre star is bridged again, until the square inside the last
   annulus (16 segments a side) has side ``>= INNER_MARGIN e``.  Each
   intermediate bridge shrinks the scale by ``ratio / (4 ANNULUS_APOTHEM)`` with
   208 vertices; the ratios are as small as float64 allows
   (:func:`~planar.nonobtuse.templates.max_ratio_error`) but not below
   :data:`RATIO_FLOOR` (:func:`_plan`).
3. The clusters inside their last squares are triangulated recursively, in
   batches of equal float64 depth limit, each batch one run of the pipeline on a
   row of unit squares (each square a cluster's, scaled; every leaf at least
   three levels deep, so the squares' boundaries are the ring of unsplit eighths
   the last annulus expects, which is checked).

Every triangle of the bridges is acute (the thin ones by ``~0.83 ratio`` radians
below 90 degrees), so the result stays nonobtuse.  A cluster whose proxy square
is too small for one bridge, whose own tree would need more depth than float64
leaves below its square, or whose inner mesh does not have the expected
boundary, is dissolved and its points are triangulated by the ordinary tree
(``stats["clusters_dissolved"]``).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ndtree import _threads

from .. import angle_bounded as _ab
from ..result import PlanarTriangulation
from .chains import chain_size, chains
from .templates import annulus_apothem, square_boundary

__all__ = ["find_clusters", "ISOLATION", "INNER_MARGIN", "RATIO_FLOOR", "triangulate_with_clusters"]

#: Smallest ratio of a cluster's distance to the other points over its extent:
#: what isolates a cluster enough to be bridged (Section 3.3, Figs. 7 and 8(a)).
#: Why ``2^15``: one bridge must land, i.e. the proxy's tiles (side ``h1``) must
#: hold an octagon whose last annulus (16 segments a side, apothem
#: ``ANNULUS16_APOTHEM`` = 3.05 per unit square) surrounds a square of
#: ``INNER_MARGIN = 8`` extents at a ratio of at most 1/16 (:func:`_plan`), so
#: ``h1 >= 128 * 3.05 * e ~ 391 e ~ 2^8.6 e``.  The tree gives the proxy the
#: coarsest square ``s`` whose block of ``PROXY_BLOCK = 4`` squares
#: (:mod:`planar.angle_bounded`) is empty of other points; one level coarser it
#: was not, so the distance ``D`` to the rest is below ``(4 + 1) 2 s``, and
#: ``h1 = s / 2 > D / 20``: ``D >= 20 * 391 e ~ 2^12.9 e`` is needed.  ``2^15``
#: leaves two levels of margin (other rules of the tree -- the row's edge, the
#: crowding radius, the warp's gap -- may put the proxy a level or two finer).  A larger value finds fewer clusters, and each
#: level of nesting spends ``log2(ISOLATION)`` of float64's 45 level bits, so
#: clusters inside clusters would be dissolved sooner.
ISOLATION = 2.0 ** 15
#: The square inside the last annulus is at least this many extents across: the
#: cluster's tree then leaves the square's ring of eighths unsplit.
INNER_MARGIN = 8.0
#: The thinnest bridge (ratio): its thin triangles are ~0.83 * ratio radians acute.
RATIO_FLOOR = 2.0 ** -16


def find_clusters(G, *, isolation=ISOLATION):
    """The maximal clusters of the points ``G`` (a cluster inside another is left
    to the recursion of :func:`triangulate_with_clusters`).

    A cluster ``C`` (2 to ``n - 1`` points) has extent ``e`` (its bounding box's
    longer side) with ``isolation * e`` at most the Chebyshev distance from ``C``
    to every other point.  Such a ``C`` is a connected component of the forest
    of Euclidean minimum-spanning-tree edges shorter than ``t`` for every ``t``
    in ``(sqrt(2) e, d]``, ``d`` the Euclidean distance from ``C`` to the rest
    (its own MST edges are at most its diameter, the edges leaving it at least
    ``d``), a range of at least ``isolation / sqrt(2)`` (``2^14.5``); so the
    components at every 7th power of two between the shortest and the longest
    MST edge find every cluster (prefix forests of the length-sorted MST, a
    sparse connected-components pass each; the step is ``(log2 isolation -
    1/2) / 2`` for other isolations).  A component
    is kept when its shortest leaving MST edge (the Euclidean distance to the
    rest) is at least ``isolation * e``; the Chebyshev distance, up to sqrt(2)
    smaller, is then confirmed by counting the points in a ball around it, and
    computed exactly only where that ball holds other points.  Where a cheap
    test shows that no cluster can exist (:func:`_no_cluster_possible`), the
    spanning tree is not built.

    Parameters
    ----------
    G : (n, 2) array_like
        Points (grid units of the frame, or any coordinates).
    isolation : float
        The ratio of distance to extent that makes a cluster (:data:`ISOLATION`).

    Returns
    -------
    list of int ndarray
        Each cluster's point indices, sorted; the clusters in order of their
        first index.  Empty for fewer than 3 points or coinciding points.

    References
    ----------
    Section 3.3 and Fig. 7 (clusters of the nonobtuse triangulation).

    Examples
    --------
    >>> import numpy as np
    >>> G = np.array([[0.0, 0.0], [1e-9, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    >>> [g.tolist() for g in find_clusters(G)]
    [[0, 1]]
    """
    G = np.asarray(G, dtype=np.float64)
    n = len(G)
    if n < 3 or _no_cluster_possible(G, isolation):
        return []
    from scipy.spatial import cKDTree
    from ndtree.emst import emst
    kd = None
    try:
        E = emst(G)                                        # sorted by length
    except ValueError:           # coinciding grid points: the tree names them ("too close")
        return []
    L = np.hypot(G[E[:, 0], 0] - G[E[:, 1], 0], G[E[:, 0], 1] - G[E[:, 1], 1])
    L = np.maximum.accumulate(L)                           # (rounding: keep the prefixes monotone)
    pos = L[L > 0]
    if not len(pos):
        return []
    # a cluster is a component for thresholds over log2(isolation) - 1/2 powers of two
    step = max(1, int((math.log2(isolation) - 0.5) // 2))
    levels = np.arange(math.floor(math.log2(pos[0])) + 1, math.floor(math.log2(L[-1])) + 1, step)
    taken = np.zeros(n, dtype=bool)
    found = []
    for j in levels[::-1]:                                 # the coarsest first: maximal clusters
        k = int(np.searchsorted(L, math.ldexp(1.0, int(j))))   # the forest: edges shorter than 2^j
        if k == 0:
            continue
        comp = _isolated_components(G, E, L, k, taken, isolation)
        if comp is None:
            continue
        if kd is None:
            kd = cKDTree(G)
        keep = comp.keep[_chebyshev_alone(G, kd, comp, isolation)]
        if not len(keep):
            continue
        groups = np.split(comp.members, np.append(comp.starts, len(comp.members))[1:])
        found += [np.sort(groups[s]) for s in keep]
        taken[np.concatenate([groups[s] for s in keep])] = True
    found.sort(key=lambda g: int(g[0]))
    return found


class _Components(NamedTuple):
    """Components of an MST forest that may be clusters (:func:`_isolated_components`)."""
    members: np.ndarray       # the points of the candidate components, grouped by component
    starts: np.ndarray        # first row of each component in ``members``
    sizes: np.ndarray         # points per component
    extent: np.ndarray        # each component's extent (bounding box's longer side)
    keep: np.ndarray          # the components isolated by the Euclidean distance to the rest


def _isolated_components(G, E, L, k, taken, isolation):
    """The components of the forest of the ``k`` shortest MST edges (``E`` sorted,
    lengths ``L``) whose shortest leaving MST edge is at least ``isolation`` times
    their extent, among the points not ``taken`` by a coarser cluster; None if
    there are none."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    n = len(G)
    A = coo_matrix((np.ones(k, dtype=np.int8), (E[:k, 0], E[:k, 1])), shape=(n, n)).tocsr()
    ncomp, lab = connected_components(A, directed=False)
    # per component: the longest MST edge inside (a lower bound of sqrt(2) e) and
    # the shortest leaving (the distance to the rest); the tree has no others
    inner = np.zeros(ncomp)
    np.maximum.at(inner, lab[E[:k, 0]], L[:k])
    leave = np.full(ncomp, np.inf)
    np.minimum.at(leave, lab[E[k:, 0]], L[k:])
    np.minimum.at(leave, lab[E[k:, 1]], L[k:])
    cand = np.flatnonzero((inner > 0) & (leave < np.inf) & (leave * math.sqrt(2) >= isolation * inner))
    if not len(cand):
        return None
    is_cand = np.zeros(ncomp, dtype=bool)
    is_cand[cand] = True
    mem = np.flatnonzero(is_cand[lab] & ~taken)
    if not len(mem):
        return None
    mem = mem[np.argsort(lab[mem], kind="stable")]
    cut = np.flatnonzero(np.diff(lab[mem])) + 1
    starts = np.concatenate([[0], cut])
    ext = (np.maximum.reduceat(G[mem], starts) - np.minimum.reduceat(G[mem], starts)).max(axis=1)
    comp = lab[mem[starts]]
    sizes = np.diff(np.append(starts, len(mem)))
    keep = np.flatnonzero((ext > 0) & (leave[comp] >= isolation * ext))
    if not len(keep):
        return None
    return _Components(mem, starts, sizes, ext, keep)


def _chebyshev_alone(G, kd, comp, isolation):
    """Per kept component of ``comp``: its Chebyshev distance to every other point
    is at least ``isolation`` times its extent.  No other point in the Chebyshev
    ball of radius ``(isolation + 1/2) e`` around the box's centre, else exactly
    (the rare near misses, one by one); ``kd`` is the tree of ``G``."""
    from scipy.spatial import cKDTree
    mem, starts, sizes, ext, keep = comp
    box_lo = np.minimum.reduceat(G[mem], starts)[keep]
    box_hi = np.maximum.reduceat(G[mem], starts)[keep]
    centre, rad = 0.5 * (box_lo + box_hi), (isolation + 0.5) * ext[keep]
    alone = kd.query_ball_point(centre, rad, p=np.inf, return_length=True) == sizes[keep]
    for i in np.flatnonzero(~alone):
        g = mem[starts[keep[i]]:starts[keep[i]] + sizes[keep[i]]]
        near = np.setdiff1d(kd.query_ball_point(centre[i], rad[i], p=np.inf), g)
        alone[i] = cKDTree(G[g]).query(G[near], p=np.inf)[0].min() >= isolation * ext[keep[i]]
    return alone


def _no_cluster_possible(G, isolation, max_cells=None):
    """True when ``G`` can have no cluster (a sufficient test, cheaper than the
    spanning tree: one nearest-neighbour query and a grid of occupied cells).

    Two points of a cluster lie in its bounding box, so the closest Chebyshev
    pair ``delta`` is at most its extent ``e``, and the spanning-tree edge leaving
    it is at least ``isolation e >= isolation delta`` long.  If the cells of side
    ``h = isolation delta / 4`` that hold points are connected through sides and
    corners, every cut of the points has its two sides in one cell or two
    touching ones, at most ``2 sqrt(2) h < isolation delta`` apart, so no
    spanning-tree edge is that long.  Grids of more than ``max_cells`` (default
    ``4 n``) cells are not tried (then the points are spread out at very different
    scales, and the test would most likely fail)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree
    n = len(G)
    delta = float(cKDTree(G).query(G, k=2, p=np.inf, workers=_threads.threads())[0][:, 1].min())
    if not delta > 0 or not np.isfinite(G).all():
        return False                    # coinciding points: find_clusters' own path
    h = isolation * delta / 4
    if not np.isfinite(h):
        return False
    lo = G.min(axis=0)
    span = np.floor((G.max(axis=0) - lo) / h) + 1
    if float(span[0]) * float(span[1]) > (4 * n if max_cells is None else max_cells):
        return False
    c = np.floor((G - lo) / h).astype(np.int64)
    key = np.unique(c[:, 0] * int(span[1]) + c[:, 1])
    k = len(key)
    if k == 1:
        return True
    cx, cy = key // int(span[1]), key % int(span[1])
    rows, cols = [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):          # each touching pair once
        qx, qy = cx + dx, cy + dy
        ok = (qx < span[0]) & (qy >= 0) & (qy < span[1])
        q = qx * int(span[1]) + qy
        pos = np.minimum(np.searchsorted(key, q), k - 1)
        hit = np.flatnonzero(ok & (key[pos] == q))
        rows.append(hit)
        cols.append(pos[hit])
    r, c2 = np.concatenate(rows), np.concatenate(cols)
    A = coo_matrix((np.ones(len(r), dtype=np.int8), (r, c2)), shape=(k, k)).tocsr()
    return connected_components(A, directed=False)[0] == 1


class _BatchFrame(_ab.Frame):
    """The identity frame of a row of ``m`` unit squares (one per cluster), with
    the float64 depth limit of the real squares they stand for and every leaf
    at least three levels deep.  Its coordinates are mapped again (into the
    cluster's last square), so the rounding repair does not run on them."""

    output = False

    def __init__(self, m, level_bits, magnitude):
        self.e, self.f, self.c = np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.zeros(2)
        self.u0 = self.v0 = 0.0
        self.S = 1.0
        self.m = int(m)
        self.mu = 0.0
        self.magnitude = float(magnitude)
        self.width, self.height = float(m), 1.0
        self.hull = None
        self.level_bits = int(level_bits)
        self.min_level = 3        # the ring of eighths: 16 segments a side for the last annulus


def _plan(h1, extent, mag):
    """The chains of bridges, for proxies whose tiles have sides ``h1 (K,)`` (grid
    units), clusters of extents ``extent (K,)`` and coordinates of size ``mag``:
    ``(ratios (K, L), depth (K,), sigma (K,))``, bridge ``j`` of chain ``k`` at
    ``ratios[k, j]`` for ``j < depth[k]``, and the side of each last square
    (``depth 0``: not even one bridge fits).  The last bridge lands on a square
    of side ``>= INNER_MARGIN extent`` (annulus of 16 segments a side); the ones
    before (annulus of 8, then a 4 x 4 block) shrink as far as float64,
    :data:`RATIO_FLOOR` and the room the next bridge needs allow, while landing
    at once would leave the cluster's tree more than 4 extra levels.  Vectorised
    over the chains, a round per bridge."""
    a8, a16 = annulus_apothem(8), annulus_apothem(16)
    h = np.asarray(h1, dtype=np.float64).copy()
    target = INNER_MARGIN * np.asarray(extent, dtype=np.float64)
    K = len(h)
    depth = np.zeros(K, dtype=np.int64)
    sigma = np.zeros(K)
    cols = []

    def r_min(h):                 # the float64 floor (max_ratio_error <= 1/64) and the design floor
        return np.maximum(RATIO_FLOOR, np.sqrt(64 * 2.0 * np.spacing(mag) / (2 * math.tan(math.pi / 8) * 0.83 * h)))

    act = np.arange(K)
    for _ in range(64):
        if not len(act):
            break
        ha, ta = h[act], target[act]
        r_land = np.maximum(r_min(ha), ta * a16 / ha)
        room = r_land <= 1 / 16                   # else no room for the last bridge: the chain fails
        # an intermediate bridge, as thin as allowed while the next one lands at a ratio <= 1/32
        r_int = np.maximum(r_min(ha), 128 * a8 * a16 * ta / ha)
        h_next = r_int * ha / a8 / 4
        land = ((r_land * ha / a16 <= 16 * ta) | (r_int > 1 / 16)
                | (np.maximum(r_min(h_next), ta * a16 / h_next) > 1 / 16))
        col = np.zeros(K)
        col[act] = np.where(land, r_land, r_int)
        cols.append(col)
        depth[act] += 1
        done = act[land & room]
        sigma[done] = r_land[land & room] * ha[land & room] / a16
        depth[act[~room]] = 0                      # (its ratios are ignored)
        go = ~land & room
        h[act[go]] = h_next[go]
        act = act[go]
    depth[act] = 0                                 # pragma: no cover - each step shrinks h by 2^-16
    R = np.stack(cols, axis=1) if cols else np.zeros((K, 0))
    return R, depth, sigma


def triangulate_with_clusters(P, frame, build, *, isolation=ISOLATION):
    """``build(P, frame, None)`` with the clusters of ``P`` shortcut (module
    docstring): the clusters become proxies, each proxy's star a chain of
    bridges, each cluster its own (recursive) triangulation; clusters that do
    not fit float64 are dissolved, up to four tries.

    Parameters
    ----------
    P : (n, 2) ndarray
        The input points.
    frame : planar.angle_bounded.Frame
        The row of root squares (grid coordinates, level bits).
    build : callable
        ``build(Q, frame, proxy) -> PlanarTriangulation``: the pipeline
        (:func:`planar.angle_bounded.build_quadtree_triangulation`); with a
        ``proxy`` mask it also returns each proxy's star, centre and tile side.
    isolation : float
        The cluster threshold (:data:`ISOLATION`).

    Returns
    -------
    PlanarTriangulation
        The triangulation; ``stats`` gains ``clusters`` (shortcut), ``bridges``
        and ``clusters_dissolved``.

    Raises
    ------
    ValueError
        As ``build``.

    References
    ----------
    Section 3.3, Theorem 5, Figs. 7 and 8(a); the connection is ours
    (:mod:`planar.nonobtuse.bridge`).
    """
    G = frame.to_grid(P)
    groups = find_clusters(G, isolation=isolation)
    dissolved = 0
    for _attempt in range(4):
        if not groups:
            tri = build(P, frame, None)
            tri.stats.update({"clusters": 0, "bridges": 0, "clusters_dissolved": dissolved})
            return tri
        out = _attempt_shortcut(P, frame, G, groups, build, isolation)
        if isinstance(out, PlanarTriangulation):
            out.stats["clusters_dissolved"] = out.stats.get("clusters_dissolved", 0) + dissolved
            return out
        bad = set(out)
        dissolved += len(bad)
        groups = [g for i, g in enumerate(groups) if i not in bad]
    tri = build(P, frame, None)                    # pragma: no cover - dissolving converges
    tri.stats.update({"clusters": 0, "bridges": 0, "clusters_dissolved": dissolved})
    return tri


def _attempt_shortcut(P, frame, G, groups, build, isolation):
    """One try: the triangulation, or the indices of the groups that failed."""
    n = len(P)
    K = len(groups)
    rows_of = np.repeat(np.arange(K), [len(g) for g in groups])
    allm = np.concatenate(groups)
    member = np.zeros(n, dtype=bool)
    member[allm] = True
    free = np.flatnonzero(~member)
    lo = np.full((K, 2), np.inf)
    hi = np.full((K, 2), -np.inf)
    np.minimum.at(lo, rows_of, G[allm])
    np.maximum.at(hi, rows_of, G[allm])
    centre_g = 0.5 * (lo + hi)
    extent = (hi - lo).max(axis=1)
    P_out = np.concatenate([P[free], frame.to_world(centre_g)])
    proxy = np.zeros(len(P_out), dtype=bool)
    proxy[len(free):] = True
    try:
        outer = build(P_out, frame, proxy)
    except ValueError as err:
        if "too close" not in str(err):
            raise
        # float64 cannot separate the proxies from the rest: dissolve every cluster, so
        # the plain build decides, and a refusal names rows of P, not of P_out
        return list(range(K))
    centre = outer.proxy_centre
    h1 = outer.proxy_tile
    mag = 2.0 ** frame.level_bits
    R, depth, sig = _plan(h1, extent, mag)
    fail = np.flatnonzero(depth == 0).tolist()
    if fail:
        return fail
    # float64: a cluster's tree may go MAX_LEVEL_BITS - log2(mag / sigma) levels below its
    # square and needs about log2(sigma / extent) + 3 (separation, the warp's split)
    room = _ab.MAX_LEVEL_BITS - np.ceil(np.log2(mag / sig))
    need = np.ceil(np.log2(sig / extent)) + 3
    fail = np.flatnonzero(need > room).tolist()
    if fail:
        return fail
    # the clusters' own trees, in batches of equal float64 depth limits (a batch's
    # tree has one limit, set by its smallest square)
    bits = np.ceil(np.log2(np.maximum(mag / sig, 1.0))).astype(np.int64)
    parts, fail, inner_stats = [], [], {"bridges": 0, "clusters_dissolved": 0}
    for b in np.unique(bits):
        ids = np.flatnonzero(bits == b)
        got = _inner_batch(G, groups, ids, centre, sig, int(b), build, isolation, inner_stats)
        if isinstance(got, list):
            fail += got
        else:
            parts.append(got)
    if fail:
        return sorted(fail)
    off = np.cumsum([0] + [len(p[0]) for p in parts])
    cl = np.concatenate([p[0] for p in parts])            # per inner vertex: its cluster
    uv = np.concatenate([p[1] for p in parts])            # ... its position in the unit square
    orig = np.concatenate([p[2] for p in parts])          # ... its input index (-1: Steiner)
    tris_i = np.concatenate([p[3] + o for p, o in zip(parts, off)])
    bnd = np.zeros((K, 64), dtype=np.int64)
    for p, o in zip(parts, off):
        bnd[p[5]] = p[4] + o
    # final numbering: inputs, the outer Steiner points, the chains' points, the inner Steiner points
    n_out = len(P_out)
    No = len(outer.points)
    keep = np.ones(len(outer.triangles), dtype=bool)
    keep[outer.proxy_stars.ravel()] = False
    To = outer.triangles[keep]
    omap = np.concatenate([free, np.full(K, -1), n + np.arange(No - n_out)])
    pst = outer.triangles[outer.proxy_stars]                              # (K, 8, 3)
    link = _star_link(outer.points, pst, len(free) + np.arange(K), frame)  # the proxies' output ids
    base = n + (No - n_out)
    # inner vertices: members keep their input ids, the others follow the chains
    is_in = orig >= 0
    n_chain = int(chain_size(depth).sum())
    imap = np.empty(len(cl), dtype=np.int64)
    imap[is_in] = orig[is_in]
    imap[~is_in] = base + n_chain + np.arange(int((~is_in).sum()))
    cpts, ctris, sigma = chains(centre, h1, R, depth, omap[link], imap[bnd], base)
    if not np.allclose(sigma, sig, rtol=1e-12, atol=0):  # pragma: no cover
        raise RuntimeError("internal error: the chains' last squares differ from the plan")
    # coordinates: inner points of cluster i: centre_i + sigma_i (u - 1/2), grid units
    ci = cl[~is_in]
    ig = centre[ci] + sig[ci][:, None] * (uv[~is_in] - 0.5)
    points = np.concatenate([np.zeros((n, 2)), outer.points[n_out:], frame.to_world(cpts), frame.to_world(ig)])
    points[:n] = P
    T = np.concatenate([omap[To], ctris, imap[tris_i]])
    if np.any(T < 0):  # pragma: no cover
        raise RuntimeError("internal error: a proxy vertex survived the shortcut")
    stats = dict(outer.stats)
    stats.update({"clusters": K, "bridges": int(depth.sum()) + inner_stats["bridges"],
                  "clusters_dissolved": inner_stats["clusters_dissolved"], "steiner": len(points) - n})
    out = PlanarTriangulation(points, T, n, None, variant=outer.variant, stats=stats, domain=outer.domain,
                              copy=False)
    cert = getattr(outer, "template_angles", None)
    if cert is not None:
        # the outer triangles keep their coordinates and their order: their template
        # copies stay certified (planar.angle_bounded._template_certificate)
        out.template_angles = (np.concatenate([cert[0][keep], np.zeros(len(ctris) + len(tris_i), dtype=bool)]),
                               cert[1])
    return out


def _star_link(points, star_tris, centre_ids, frame):
    """(K, 8) link vertices of each proxy, counter-clockwise from the ray at 0
    degrees of the grid frame (the corner star's link is on the eight rays at
    multiples of 45 degrees)."""
    K = len(star_tris)
    V = star_tris.reshape(K, -1)
    c = centre_ids[:, None]
    others = np.sort(np.where(V == c, np.iinfo(np.int64).max, V), axis=1)[:, :16]
    # each link vertex appears twice among the eight triangles
    link = others[:, ::2]
    if not np.array_equal(link, others[:, 1::2]):  # pragma: no cover
        raise RuntimeError("internal error: a proxy's star is not a wheel of eight triangles")
    d = points[link] - points[centre_ids][:, None, :]
    ray = np.rint(np.degrees(np.arctan2(d @ frame.f, d @ frame.e)) / 45.0).astype(np.int64) % 8
    if not np.array_equal(np.sort(ray, axis=1), np.broadcast_to(np.arange(8), ray.shape)):  # pragma: no cover
        raise RuntimeError("internal error: a proxy's link is not on the eight rays")
    return np.take_along_axis(link, np.argsort(ray, axis=1), axis=1)


def _inner_batch(G, groups, ids, centre, sig, bits, build, isolation, stats):
    """The trees of clusters ``ids``, each in its last square scaled to a unit square
    of a row; per inner vertex its cluster, unit-square position and input index
    (-1: Steiner), the triangles, each cluster's 64 boundary vertices and ``ids``;
    or the clusters that failed."""
    K = len(ids)
    rows_of = np.concatenate([np.full(len(groups[i]), j) for j, i in enumerate(ids)])
    allm = np.concatenate([groups[i] for i in ids])
    cid = ids[rows_of]
    unit = (G[allm] - centre[cid]) / sig[cid][:, None] + 0.5
    unit[:, 0] += rows_of
    try:
        inner = triangulate_with_clusters(unit, _BatchFrame(K, max(bits, int(np.ceil(np.log2(K)))), K), build,
                                          isolation=isolation)
    except ValueError as err:
        if "too close" not in str(err):
            raise
        return ids.tolist()          # float64's depth limit below these squares: dissolve them
    got = _split_batch(inner, K)
    if isinstance(got, list):
        return ids[got].tolist()
    vid, tris, bnd = got
    stats["bridges"] += inner.stats.get("bridges", 0)
    stats["clusters_dissolved"] += inner.stats.get("clusters_dissolved", 0)
    uv = inner.points[vid[:, 1]] - np.stack([vid[:, 0], np.zeros(len(vid))], axis=1)
    orig = np.where(vid[:, 1] < inner.n_input, allm[np.minimum(vid[:, 1], len(allm) - 1)], -1)
    return ids[vid[:, 0]], uv, orig, tris, bnd, ids


def _split_batch(tri, K):
    """Per cluster: its vertices ``(cluster, batch vertex)`` pairs, its triangles in
    their numbering, and its 64 boundary vertices (16 a side: the cluster's tree
    keeps the ring of eighths of its square unsplit, each leaf side with its
    midpoint); or the failed clusters."""
    P, T = tri.points, tri.triangles
    cl = np.floor(P[T].mean(axis=1)[:, 0]).astype(np.int64)
    pair = cl[:, None] * len(P) + T
    key, inv = np.unique(pair.ravel(), return_inverse=True)
    vid = np.stack([key // len(P), key % len(P)], axis=1)
    tris = inv.reshape(-1, 3)
    x = P[vid[:, 1], 0] - vid[:, 0]
    y = P[vid[:, 1], 1]
    on = (x == 0) | (x == 1) | (y == 0) | (y == 1)
    k = 16                                             # segments a side (the ring of eighths, halved)
    bnd = np.full((K, 4 * k), -1, dtype=np.int64)
    sq = square_boundary(k) + 0.5
    code = np.rint(sq[:, 0] * k).astype(np.int64) * (k + 1) + np.rint(sq[:, 1] * k).astype(np.int64)
    slot = np.full((k + 1) ** 2, -1, dtype=np.int64)
    slot[code] = np.arange(4 * k)
    xi, yi = x[on] * k, y[on] * k
    exact = (xi == np.rint(xi)) & (yi == np.rint(yi))
    s_on = np.full(int(on.sum()), -1, dtype=np.int64)
    s_on[exact] = slot[np.rint(xi[exact]).astype(np.int64) * (k + 1) + np.rint(yi[exact]).astype(np.int64)]
    cnt = np.bincount(vid[on, 0], minlength=K)
    ok_on = s_on >= 0
    bnd[vid[on, 0][ok_on], s_on[ok_on]] = np.flatnonzero(on)[ok_on]
    bad = np.flatnonzero((cnt != 4 * k) | np.any(bnd < 0, axis=1))
    if len(bad):
        return bad.tolist()
    return vid, tris, bnd
