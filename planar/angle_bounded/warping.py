"""The warp of step 5 of :mod:`planar.angle_bounded` (Section 3.2, last bullet):
each point's nearest tile vertex moves onto it, the vertices of its support follow a
tent-shaped displacement.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ndtree import _threads
from ndtree._keys import ranges as _ranges, unique as _unique

from .cells import block_offsets, set_rows, take_rows, z_order
from .frame import REACH
from .mesh import Mesh, leaf_tris, tile_mesh  # noqa: F401  (tile_mesh: the warp's input, reachable here)
from .supports import CENTRE_COL, proxy_block
from .tree import SeparatedTree

__all__ = ["warp"]


def _leaf_vertices(mesh, leaf):
    """Vertex ids (n, k) of the tiles of leaves ``leaf (n, L)``: their grid vertices
    (shared ones repeated) and interior vertices, ``-1`` padding."""
    if not leaf.size:
        return np.zeros((len(leaf), 0), dtype=np.int64)
    ok = leaf >= 0
    lf = np.maximum(leaf, 0)
    wg, wi = int(mesh.leaf_ngrid[lf].max()), int(mesh.leaf_nint[lf].max())
    jg, ji = np.arange(wg), np.arange(wi)
    g = np.where(ok[..., None] & (jg < mesh.leaf_ngrid[lf][..., None]),
                 mesh.leaf_grid[lf][..., None] + jg, -1)
    gid = np.where(g >= 0, mesh.grid_ids[np.maximum(g, 0)], -1)
    iid = np.where(ok[..., None] & (ji < mesh.leaf_nint[lf][..., None]),
                   mesh.leaf_interior[lf][..., None] + ji, -1)
    return np.concatenate([gid.reshape(len(leaf), -1), iid.reshape(len(leaf), -1)], axis=1)


#: points per chunk of :func:`warp` (~66000 (point, vertex) pairs: the chunk's
#: temporaries stay in cache, and each numpy call holds the lock for a while)
_WARP_CHUNK = 512

#: points per wave of chunks in :func:`warp` (the moves held at once)
_WARP_WAVE = 32 * _WARP_CHUNK


def warp(mesh: Mesh, tree: SeparatedTree, G: np.ndarray, radius: float = 1.0, *, inplace=False):
    """Step 5: move, for every point, the nearest tile vertex of its square onto it.

    The point's separated square C (level ``point_level``) was split once more
    (:func:`~planar.angle_bounded.tree.separated_tree`), so the candidates are the
    vertices of four half-size tiles: the nearest is within ``REACH`` (Chebyshev)
    of C's side.  Vertices within Chebyshev distance ``R`` of the moved vertex
    follow the tent displacement ``(p - v0) * (1 - dist / R)``.  With a tree built
    with ``radius`` (the default) the vertex and ``R`` are the ones
    ``separated_tree`` chose and made disjoint
    (:func:`~planar.angle_bounded.supports.warp_candidates`); with a ``gap`` tree
    the vertex is the Euclidean-nearest and ``R = radius`` squares
    (:func:`~planar.angle_bounded.frame.gap_for`, built with the same ``radius``).
    Either way the supports of different points are disjoint, so displacements
    never add up, and lie in the 3 x 3 block around C.  The block's vertices come
    from its leaves' tiles (no searches).  Cluster proxies (``tree.proxy``) move
    their square's four tiles rigidly (:func:`_warp_proxies`).

    Parameters
    ----------
    mesh : Mesh
        The tile mesh of ``tree`` (:func:`~planar.angle_bounded.mesh.tile_mesh`).
    tree : SeparatedTree
    G : (n, 2) float64
        The points in grid units.
    radius : float
        The support radius in squares, for a ``gap`` tree.
    inplace : bool
        Displace ``mesh.coords`` itself.

    Returns
    -------
    v0 : (n,) int
        The vertex each point takes.
    coords : (V, 2) float64
        The displaced grid coordinates of all vertices.
    movable : (V,) bool
        The Steiner vertices the warp moved.
    inner : (V,) bool
        The vertices strictly inside some point's 3 x 3 block.
    v0_tris : (k,) int
        The triangles of the leaves whose tiles have a point's vertex (every
        triangle at a ``v0``).
    block_leaves : (b,) int
        The blocks' leaves, ascending (their triangles,
        ``leaf_tris(mesh, block_leaves)``, are a large part of the mesh and are
        never listed all at once).

    References
    ----------
    Section 3.2, last bullet (warping the points' squares).
    """
    n_all = len(G)
    # points in Z order of their squares: the vertex lookups below then walk the
    # sorted key table nearly in order
    zo = z_order(tree.point_cell, tree.point_level, tree.m)
    proxy = getattr(tree, "proxy", None)
    if proxy is not None:
        zo = zo[~proxy[zo]]                 # proxies: _warp_proxies below
    t = _warp_targets(mesh, tree, G[zo], zo, radius)
    coords = mesh.coords if inplace else mesh.coords.copy()
    movable = np.zeros(len(coords), dtype=bool)
    inner = np.zeros(len(coords), dtype=bool)
    v0_leaves = _tent_moves(mesh, t, coords, movable, inner)
    v0 = t.v0
    coords[v0] = t.G
    movable[v0] = False
    inner[v0] = False
    blk_leaves = t.blk.ravel()
    blk_leaves = [blk_leaves[blk_leaves >= 0]]
    v0_in = np.empty(n_all, dtype=np.int64)
    v0_in[zo] = v0                                      # back to input order
    if proxy is not None:
        rows = np.flatnonzero(proxy)
        pv0, pleaves, pblock = _warp_proxies(mesh, tree, G, rows, coords, movable, inner)
        v0_in[rows] = pv0
        v0_leaves.append(pleaves)
        blk_leaves.append(pblock)
    v0_tris = leaf_tris(mesh, _unique(np.concatenate(v0_leaves)))
    block_leaves = _unique(np.concatenate(blk_leaves))           # blocks may overlap
    return v0_in, coords, movable, inner, v0_tris, block_leaves


class _WarpTargets(NamedTuple):
    """The points of :func:`warp` (in Z order): grid positions ``G``, levels ``lv``
    and cells ``c`` of their squares, the vertex ``v0`` each takes, at ``ref0``
    (unwarped) with displacement ``disp``, ``inv`` the inverse support radius, and
    ``blk`` the leaves of each 3 x 3 block (eight neighbours, then the square's four
    children)."""

    G: np.ndarray
    lv: np.ndarray
    c: np.ndarray
    v0: np.ndarray
    ref0: np.ndarray
    disp: np.ndarray
    inv: np.ndarray
    blk: np.ndarray


def _warp_targets(mesh, tree, G, zo, radius):
    """:class:`_WarpTargets` of the points ``zo`` (positions ``G``): the vertex is the
    one :func:`~planar.angle_bounded.tree.separated_tree` chose (adaptive supports)
    or the Euclidean-nearest among the vertices of the square's four child tiles."""
    n = len(zo)
    lv = tree.point_level[zo]
    c = tree.point_cell[zo]
    s = np.ldexp(1.0, -lv)
    kids = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.int64)
    child = (2 * c[:, None, :] + kids[None]).reshape(-1, 2)
    cleaf = tree.leaf_of(np.repeat(lv + 1, 4), child).reshape(n, 4)
    if np.any(cleaf < 0):  # pragma: no cover
        raise RuntimeError("internal error: a point's square was not split for the warp")
    # candidates: vertices of C's four child tiles
    cand = _leaf_vertices(mesh, cleaf)
    adaptive = getattr(tree, "warp_radius", None) is not None
    if adaptive:
        # the vertex and support separated_tree chose (and made disjoint)
        v0 = cand[np.arange(n), tree.warp_index[zo]]
        if not np.array_equal(mesh.coords[v0], tree.warp_vertex[zo]):  # pragma: no cover
            raise RuntimeError("internal error: the warp's vertex is not where separated_tree put it")
    else:
        d2 = ((take_rows(mesh.coords, np.maximum(cand, 0)) - G[:, None, :]) ** 2).sum(-1)
        d2[cand < 0] = np.inf
        v0 = cand[np.arange(n), np.argmin(d2, axis=1)]
    ref0 = mesh.coords[v0]
    disp = G - ref0
    if np.any(np.abs(disp).max(axis=1) > REACH * s):  # pragma: no cover - see REACH
        raise RuntimeError("internal error: a point is farther than REACH from its nearest tile vertex")
    # the warp support: vertices of the 3 x 3 block around C
    offs = block_offsets(1)
    offs = offs[np.any(offs != 0, axis=1)]
    nleaf = tree.leaf_of(np.repeat(lv, 8), (c[:, None, :] + offs[None]).reshape(-1, 2)).reshape(n, 8)
    blk = np.concatenate([nleaf, cleaf], axis=1)
    with np.errstate(divide="ignore"):                        # 1 / support radius (inf: no support)
        inv = 1.0 / tree.warp_radius[zo] if adaptive else np.ldexp(1.0, lv) / radius
    return _WarpTargets(G=G, lv=lv, c=c, v0=v0, ref0=ref0, disp=disp, inv=inv, blk=blk)


def _tent_moves(mesh, t, coords, movable, inner):
    """The tent displacements of the targets ``t`` (:class:`_WarpTargets`) written
    into ``coords``, with ``movable`` and ``inner`` set; returns, per chunk, the
    leaves whose tiles have a point's vertex.

    The support's vertices are read as (point, vertex) pairs grouped by point, a
    chunk of points at a time (cache-sized temporaries), from the unwarped
    coordinates; the moves are written after each wave of chunks."""
    n = len(t.v0)
    sc = np.ldexp(1.0, t.lv)
    flat_xy = mesh.coords.reshape(-1)
    ref_x, ref_y = np.ascontiguousarray(t.ref0[:, 0]), np.ascontiguousarray(t.ref0[:, 1])
    disp_x, disp_y = np.ascontiguousarray(t.disp[:, 0]), np.ascontiguousarray(t.disp[:, 1])
    cx, cy = np.ascontiguousarray(t.c[:, 0]), np.ascontiguousarray(t.c[:, 1])
    inv, v0_zo, blk = t.inv, t.v0, t.blk

    def chunk(span):              # on threads: reads only coordinates; the moves are written after
        p0, p1 = span
        cnt, aff, slot_leaf = _leaf_vertex_pairs(mesh, blk[p0:p1], slot_leaf=True)     # shared ids repeat
        # the leaves whose tiles have the point's vertex: their triangles are its star
        v0_leaves = slot_leaf[aff == np.repeat(v0_zo[p0:p1], cnt)]
        # per (point, vertex) pair: the vertex's coordinates (two 1-D gathers, contiguous
        # results) and the point's figures repeated
        a2 = 2 * aff
        ax, ay = np.take(flat_xy, a2), np.take(flat_xy, a2 + 1)
        with np.errstate(invalid="ignore"):             # 0 * inf at a vertex without support: no move
            r = np.maximum(np.abs(ax - np.repeat(ref_x[p0:p1], cnt)), np.abs(ay - np.repeat(ref_y[p0:p1], cnt)))
            r *= np.repeat(inv[p0:p1], cnt)
        # supports of distinct points are disjoint (step 2), so each moved
        # vertex gets one displacement; blocks may overlap, so only the support moves
        mv = np.flatnonzero(r < 1.0)
        pm = np.repeat(np.arange(p0, p1), cnt)[mv]
        w = 1.0 - np.take(r, mv)
        xy = np.empty((len(mv), 2))
        xy[:, 0] = np.take(ax, mv) + np.take(disp_x, pm) * w
        xy[:, 1] = np.take(ay, mv) + np.take(disp_y, pm) * w
        amv = np.take(aff, mv)
        movable[amv] = True       # (flags nobody reads here: concurrent writes of True)
        # for the local optimisation: the Steiner vertices strictly inside a
        # block (their whole star is in the block)
        scp = np.repeat(sc[p0:p1], cnt)
        lx = ax * scp
        lx -= np.repeat(cx[p0:p1], cnt)
        ly = ay * scp
        ly -= np.repeat(cy[p0:p1], cnt)
        inner[aff[(lx > -1) & (lx < 2) & (ly > -1) & (ly < 2)]] = True
        return amv, xy, v0_leaves

    # waves of chunks on threads, each wave's moves written before the next wave reads:
    # a vertex another point moved stays outside this point's support (the moved
    # vertex is within R_q of v_q, and separated_tree keeps |v_p - v_q| >=
    # (R_p + R_q)(1 + 1e-9)) and is inner through its own point, so the result is
    # that of reading the unwarped mesh throughout, without holding all moves at once
    v0_leaves = []
    for w0 in range(0, n, _WARP_WAVE):
        w1 = min(n, w0 + _WARP_WAVE)             # (a chunk ends with its wave)
        spans = [(p0, min(w1, p0 + _WARP_CHUNK)) for p0 in range(w0, w1, _WARP_CHUNK)]
        for amv, xy, v0l in _threads.run(chunk, spans, work=12 * n):
            set_rows(coords, amv, xy)
            v0_leaves.append(v0l)
    return v0_leaves


def _warp_proxies(mesh, tree, G, rows, coords, movable, inner):
    """The warp of cluster proxies (``rows``; :mod:`planar.clusters`): the four tiles
    of the proxy's square move rigidly by ``d``, the centre of the square onto the
    proxy (so its corner star stays the exact canonical one,
    :func:`planar.cluster_bridge.corner_star`), and the vertices of its
    block (:func:`proxy_block`) beyond follow with weight
    ``(R - r) / (R - s / 2)`` (``r``: Chebyshev distance to the centre; ``R``
    from :func:`separated_tree`: slope at most ``GRADIENT``).  Updates ``coords``,
    ``movable`` and ``inner`` (the proxy's closed square is frozen); returns the
    proxies' vertices, their squares' child leaves and their blocks' leaves."""
    lv = tree.point_level[rows]
    c = tree.point_cell[rows]
    s = np.ldexp(1.0, -lv)
    kids = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.int64)
    k = len(rows)
    cleaf = tree.leaf_of(np.repeat(lv + 1, 4), (2 * c[:, None, :] + kids[None]).reshape(-1, 2)).reshape(k, 4)
    pb = proxy_block(G[rows], lv, c)
    # the block's leaves, padded with -1 to the largest block (no leaf: no vertices)
    offs = block_offsets(int(pb.max()))
    offs = offs[np.any(offs != 0, axis=1)]
    want = np.abs(offs).max(axis=1)[None, :] <= pb[:, None]
    q = (c[:, None, :] + offs[None]).reshape(-1, 2)
    nleaf = np.where(want.ravel(), tree.leaf_of(np.repeat(lv, len(offs)), q), -1).reshape(k, -1)
    if np.any(cleaf < 0) or np.any((nleaf < 0) & want):  # pragma: no cover - separated_tree keeps the block uniform
        raise RuntimeError("internal error: a proxy's block is not uniform")
    v0 = _leaf_vertices(mesh, cleaf)[np.arange(k), CENTRE_COL]
    centre = coords[v0].copy()
    disp = G[rows] - centre
    R = tree.warp_radius[rows]
    blk = np.concatenate([nleaf, cleaf], axis=1)
    cnt, aff = _leaf_vertex_pairs(mesh, blk)
    own = np.repeat(np.arange(k), cnt)
    A = coords[aff]                                      # unwarped: no other support reaches here
    r = np.abs(A - centre[own]).max(axis=1)
    half = 0.5 * s[own]
    w = np.clip((R[own] - r) / (R[own] - half), 0.0, 1.0)
    mv = w > 0
    moved_ids = aff[mv]
    newxy = A[mv] + disp[own[mv]] * w[mv][:, None]
    # block-relative position, for the local optimisation's movable set
    lx = A[:, 0] / s[own] - c[own, 0]
    ly = A[:, 1] / s[own] - c[own, 1]
    b = pb[own]
    strictly = (lx > -b) & (lx < b + 1) & (ly > -b) & (ly < b + 1)
    frozen = aff[r <= half * (1 + 1e-12)]
    set_rows(coords, moved_ids, newxy)
    movable[moved_ids] = True          # (the frozen square too: its neighbours' triangles changed)
    inner[aff[strictly]] = True
    inner[frozen] = False
    coords[v0] = G[rows]
    blk = blk.ravel()
    return v0, cleaf.ravel(), np.unique(blk[blk >= 0])


def _leaf_vertex_pairs(mesh, leaf, slot_leaf=False):
    """Vertex ids of the tiles of leaves ``leaf (n, L)`` (-1: none), grouped by row:
    ``(count (n,), ids)``; a row's tiles' grid vertices (shared ones repeated) and
    interior vertices, ``ids[sum(count[:i]):][:count[i]]`` for row i.  With
    ``slot_leaf=True`` also the leaf of each id."""
    n, L = leaf.shape
    lf = leaf.ravel()
    ok = lf >= 0
    lf = np.where(ok, lf, 0)
    ng = np.where(ok, mesh.leaf_ngrid[lf], 0)
    ni = np.where(ok, mesh.leaf_nint[lf], 0)
    tot = ng + ni
    start = np.cumsum(tot) - tot
    ids = np.empty(int(tot.sum()), dtype=mesh.grid_ids.dtype)    # (int32 where the ids allow)
    # slots of leaf j: its grid vertices, then its interior vertices
    gs = _ranges(start, ng)
    ids[gs] = np.take(mesh.grid_ids, _ranges(mesh.leaf_grid[lf], ng))
    del gs
    ids[_ranges(start + ng, ni)] = _ranges(mesh.leaf_interior[lf], ni)
    if slot_leaf:
        return tot.reshape(n, L).sum(axis=1), ids, np.repeat(lf, tot)
    return tot.reshape(n, L).sum(axis=1), ids
