"""The angle-bounded triangulation assembled from its steps (Section 3.2, Theorem 4):
tree, tiles, warp, local optimisation, output in input coordinates.
"""
from __future__ import annotations

import time

import numpy as np

from ndtree import _budget, _memory
from ndtree._input import as_points
from ndtree._keys import argsort as _argsort

from . import rectangles
from ..result import PlanarTriangulation
from .cells import take_rows
from .frame import ANGLE_BOUNDS, MAX_LEVEL_BITS, SEPARATION, Frame
from .mesh import leaf_tris, tile_mesh
from .optimise import improve_angles, violating_tris
from .rounding import TEMPLATE_MAX_ANGLE, repair_rounding, template_certificate, touched_tris
from .tree import separated_tree
from .warping import warp

__all__ = ["angle_bounded", "build_quadtree_triangulation", "assemble"]


def _renumbering(n, v0):
    """Mesh vertex ``v0[i]`` becomes output vertex ``i``: ``(src, dst, low)``, the
    ``<= 2 n`` ids exchanged (``src[k]`` becomes ``dst[k]``: ``v0`` and
    ``0 .. n-1``) and ``low``, the output id of each mesh id below ``n``."""
    src = np.concatenate([v0, np.setdiff1d(np.arange(n), v0, assume_unique=True)])
    dst = np.concatenate([np.arange(n), np.setdiff1d(v0, np.arange(n), assume_unique=True)])
    low = np.empty(n, dtype=np.int64)
    lo = src < n
    low[src[lo]] = dst[lo]
    return src, dst, low


def assemble(P, frame, mesh, v0, coords, tree, *, variant, stats, domain, v0_tris=None, repair=True,
             renumbering=None):
    """The output triangulation: input points first (bitwise), Steiner points after, ccw triangles.

    Mesh vertex ``v0[i]`` becomes output vertex ``i`` (:func:`_renumbering`, or
    ``renumbering``, the one given to :meth:`Mesh.begin_output`): a permutation
    that only exchanges the ``<= 2 n`` ids involved, so the triangles are
    renumbered in place where they touch one of those.  ``v0_tris`` (optional,
    distinct triangle ids) holds every triangle with a vertex in ``v0``; then
    only ids below ``n`` are searched among all triangles (a comparison, no
    gather, fused with the widening to ``intp``: :meth:`Mesh.tris_intp`).
    ``repair``: every triangle is a tile's (no merged rectangles, no proxies),
    so :func:`repair_rounding` may restore :data:`ANGLE_BOUNDS` in output coordinates.

    Parameters
    ----------
    P : (n, 2) float64
        The input points, copied bitwise into the first ``n`` output rows.
    frame : Frame
        Maps grid units to input coordinates (a rotation, det +1, so
        counter-clockwise tiles stay counter-clockwise).
    mesh : Mesh
        The warped tile mesh; its ``tris`` become the output's triangles
        (renumbered in place, and widened to ``intp`` by :meth:`Mesh.tris_intp`).
    v0 : (n,) int
        The mesh vertex each input point took in the warp.
    coords : (V, 2) float64
        Grid coordinates of all mesh vertices; overwritten with the output
        coordinates (the result holds this array).
    tree : SeparatedTree
        The tree of ``mesh``, for :func:`repair_rounding`.
    variant : str
        The result's ``variant``.
    stats : dict
        The result's ``stats``; :func:`repair_rounding` may add its counts.
    domain : ConvexPolygon
        The result's domain (the row of root squares, :meth:`Frame.domain`).
    v0_tris : (k,) int, optional
        Distinct triangle ids including every triangle with a vertex in ``v0``;
        required once :meth:`Mesh.begin_output` ran.
    repair : bool
        Run :func:`repair_rounding` on the output coordinates.
    renumbering : (src, dst, low), optional
        :func:`_renumbering` of ``(n, v0)``, when already computed.

    Returns
    -------
    PlanarTriangulation
        ``points (V, 2) float64`` (``points[:n]`` is ``P``), ``triangles (T, 3) intp``
        counter-clockwise, ``n_input = n``; the arrays are not copied.
    """
    n = len(P)
    V = len(coords)
    src, dst, low = _renumbering(n, v0) if renumbering is None else renumbering
    if v0_tris is None:
        if mesh.output_begun:  # pragma: no cover - build passes v0_tris
            raise RuntimeError("internal error: the output's renumbering began; assemble needs v0_tris")
        tris = mesh.tris
        perm_src = np.zeros(V, dtype=bool)
        perm_src[src] = True
        new_id = np.zeros(V, dtype=np.int64)
        new_id[src] = dst
        for c in range(3):
            col = tris[:, c]
            hit = np.flatnonzero(perm_src[col])
            col[hit] = new_id[col[hit]]
        low = None
    else:
        lo = src < n
        hi_id = np.zeros(V, dtype=bool)                # old ids >= n in src: the v0 above n
        hi_id[src[~lo]] = True
        # positions of the v0 ids >= n (found among the tile mesh's ids: the
        # widening below renumbers the ids below n)
        Tb = take_rows(mesh.tris, v0_tris)
        r, c = np.nonzero(np.take(hi_id, Tb))
        del hi_id
        order = _argsort(src[~lo])
        s_hi, d_hi = src[~lo][order], dst[~lo][order]
        vals = d_hi[np.searchsorted(s_hi, Tb[r, c])]
        del Tb
    moved = coords[src]
    points = frame.to_world_inplace(coords)
    points[dst] = frame.to_world(moved)
    points[:n] = P
    tris = mesh.tris_intp(low)
    if v0_tris is not None:
        tris[v0_tris[r], c] = vals
    if repair:
        repair_rounding(points, tris, n, stats, mesh, tree)
    # tiles are counter-clockwise in grid coordinates; the frame is a rotation (det +1)
    return PlanarTriangulation(points, tris, n, None, variant=variant, stats=stats,
                               domain=domain, copy=False)


def build_quadtree_triangulation(P, frame, *, separation=SEPARATION, warp_radius=1.0,
                                 variant="angle-bounded", improve=True, merge=False, proxy=None,
                                 certify=False):
    """Steps 2-7 on the rotated frame ``frame``: tree, tiles, warp, local optimisation
    of the warped vertices, output; shared by :func:`angle_bounded` and
    :func:`planar.nonobtuse.nonobtuse`.

    Parameters
    ----------
    P : (n, 2) float64
        The input points.
    frame : Frame
        The rotated frame and root squares (or a cluster's batch frame,
        :mod:`planar.clusters`).
    separation : int
        Crowding radius R (step 2).
    warp_radius : float
        The warp's largest support, in squares (step 5).
    variant : str
        The result's ``variant``.
    improve : bool
        Run the local optimisation (step 6).
    merge : bool
        Runs of empty root squares become acute rectangles (Section 3.3,
        Fig. 8(b); :mod:`planar.angle_bounded.rectangles`).
    proxy : (n,) bool, optional
        Cluster proxies (:mod:`planar.clusters`); the result then carries
        ``proxy_stars`` ((k, 8) ids of the triangles at each proxy, whose vertex is
        the proxy's output vertex), ``proxy_centre`` (that vertex in grid units)
        and ``proxy_tile`` (the side of the four tiles around it, grid units).
    certify : bool
        The result also carries ``template_angles``
        (:func:`~planar.angle_bounded.rounding.template_certificate`).

    Returns
    -------
    PlanarTriangulation
        Input points first (bitwise), Steiner points after; ``stats`` as listed in
        :mod:`planar.angle_bounded`.

    Raises
    ------
    ValueError
        Pairs of points closer than float64 can separate.
    MemoryError
        When the tile mesh's predicted peak exceeds the memory available.

    References
    ----------
    Section 3.2 and Theorem 4 (the angle-bounded quadtree); Section 3.3 (rectangles).
    """
    t0 = time.perf_counter()
    tree, G, row = _tree_on_row(P, frame, separation, warp_radius, merge, proxy)
    t1 = time.perf_counter()
    mesh = tile_mesh(tree)
    _memory.trim()                # (ndtree._memory.trim: the threads' freed pieces back between stages)
    t2 = time.perf_counter()
    v0, coords, movable, inner, v0_tris, block_leaves = warp(mesh, tree, G, warp_radius, inplace=True)
    _memory.trim()
    output = _OutputIds(mesh, len(P), v0, enabled=row is None)
    t3 = time.perf_counter()
    rep_, blocked = {}, None
    if improve:
        coords, blocked = _optimise(mesh, tree, coords, v0, movable, inner, block_leaves, certify, rep_, output)
    output.begin()
    if certify:
        # the blocks' triangles the warp changed to an angle above the templates' or
        # with a vertex the local optimisation moved: the others are copies of their
        # templates or below their largest angle (template_certificate)
        if not improve or blocked is None:
            movable[v0] = True
            blocked = touched_tris(mesh, block_leaves, movable)
        if improve:
            blocked[rep_["stars"]] = True
    t4 = time.perf_counter()
    stats = {"m": frame.m, "depth": tree.depth, "leaves": int(len(tree.leaf_level)),
             "root_size": frame.S, "n": len(P),
             "time_tree": t1 - t0, "time_tiles": t2 - t1, "time_warp": t3 - t2, "time_improve": t4 - t3,
             # triangles the local optimisation left outside ANGLE_BOUNDS (grid units)
             "unrepaired": rep_["unrepaired"] if improve else None,
             "improve_rounds": rep_.get("rounds", 0) if improve else None}
    if row is not None:
        coords, mesh.tris = row.substitute(mesh, row.to_real(coords), tree)
        stats.update({"rectangles": int(len(row.spacers)), "merged_squares": int(row.width[row.spacers].sum()),
                      "kept_squares": int(row.m_c - len(row.spacers))})
    stars = None
    if tree.proxy is not None:
        stars, centres = _proxy_stars(mesh, tree, coords, v0, v0_tris)
    tri = assemble(P, frame, mesh, v0, coords, tree, variant=variant, stats=stats, domain=frame.domain(),
                   v0_tris=v0_tris, repair=row is None and tree.proxy is None and frame.output,
                   renumbering=output.renumbering)
    tri.stats["steiner"] = tri.n_steiner
    if certify:
        spacers = np.zeros(0, dtype=np.int64)
        if row is not None:
            k = len(row.spacers)
            spacers = tree.leaf_of(np.zeros(k, dtype=np.int64), np.stack([row.spacers, np.zeros(k, dtype=np.int64)], 1))
        tri.template_angles = template_certificate(mesh, tree, blocked, spacers, tri.points, frame.S,
                                                   len(tri.simplices))
    if stars is not None:
        tri.proxy_stars = stars
        tri.proxy_centre = centres
        tri.proxy_tile = np.ldexp(1.0, -(tree.point_level[tree.proxy] + 1))
    return tri


def _tree_on_row(P, frame, separation, warp_radius, merge, proxy):
    """Steps 2-3 on the frame's row, or (``merge``) on the row with runs of empty
    squares merged (:class:`planar.angle_bounded.rectangles.MergedRow`), keeping more squares
    while balance reaches a spacer.  Returns ``(tree, G, row)``: the tree, the
    points in its grid units, and the merged row (None if nothing merged)."""
    G = frame.to_grid(P)
    # float64 resolution is set by the real row (and the coordinates' magnitude),
    # whatever the tree is built on
    max_level = MAX_LEVEL_BITS - frame.level_bits
    min_level = getattr(frame, "min_level", 0)
    row = None
    keep = rectangles.KEEP
    # the widest rectangle whose near-right angles survive the output's rounding
    width_max = rectangles.width_limit(2.0 ** -52 * frame.magnitude / frame.S)
    while merge and width_max >= 2:
        row = rectangles.MergedRow.from_points(G, frame.m, keep=keep, width_max=width_max)
        if not row.merges:
            row = None
            break
        Gc = row.compress(G)
        tree = separated_tree(Gc, row.m_c, separation=separation, radius=warp_radius, max_level=max_level,
                              proxy=proxy, min_level=min_level)
        if row.spacers_ok(tree):
            return tree, Gc, row
        keep += 1                      # balance reached a spacer: keep more squares
    tree = separated_tree(G, frame.m, separation=separation, radius=warp_radius, max_level=max_level,
                          proxy=proxy, min_level=min_level)
    return tree, G, None


class _OutputIds:
    """The output's renumbering (:func:`_renumbering`), begun at most once: the
    triangles are then widened to intp and renumbered on a thread of their own
    (:meth:`Mesh.begin_output`) while the local optimisation (one thread) reads the
    tile mesh's ids.  Not ``enabled`` for merged rows (their triangles change)."""

    def __init__(self, mesh, n, v0, enabled):
        self.mesh, self.n, self.v0, self.enabled = mesh, n, v0, enabled
        self.renumbering = None

    def begin(self):
        if self.enabled and self.renumbering is None:
            self.renumbering = _renumbering(self.n, self.v0)
            self.mesh.begin_output(self.renumbering[2])


def _optimise(mesh, tree, coords, v0, movable, inner, block_leaves, certify, report, output):
    """Step 6 on the warped mesh: ``(coords, blocked)``.  Only the warp distorts
    tiles, so violations are in the points' blocks, at the vertices it changed
    (``movable``, which gains ``v0``); every Steiner vertex strictly inside a block
    (``inner``) may move (also beyond the warp's support: a triangle straddling its
    edge needs both sides to give).  With Z-order keys the stars are read from the
    leaves holding the vertices, the output's renumbering begins once the
    violations are listed, and (``certify``) ``blocked`` marks in the same pass the
    blocks' triangles the warp changed to an angle above the templates'."""
    changed = movable
    changed[v0] = True
    if mesh.star_leaves([]) is None:
        coords = improve_angles(coords, mesh.tris, inner, look=leaf_tris(mesh, block_leaves), changed=changed,
                                report=report, inplace=True)
        return coords, None
    in_block = np.zeros(len(tree.leaf_level), dtype=bool)
    in_block[block_leaves] = True

    def star_tris(v):
        lf = mesh.star_leaves(v)
        return leaf_tris(mesh, lf[in_block[lf]])

    blocked = np.zeros(len(mesh.tris), dtype=bool) if certify else None
    bad0 = violating_tris(mesh, coords, block_leaves, changed, *ANGLE_BOUNDS,
                          None if blocked is None else (blocked, TEMPLATE_MAX_ANGLE))
    output.begin()
    coords = improve_angles(coords, mesh.tris, inner, check=bad0, report=report, inplace=True, star_tris=star_tris)
    return coords, blocked


def _proxy_stars(mesh, tree, coords, v0, v0_tris):
    """``(stars, centres)``: the eight triangles at each proxy's vertex (their order
    survives :func:`assemble`) and the vertex in grid units of the real row."""
    rows = np.flatnonzero(tree.proxy)
    T0 = take_rows(mesh.tris, v0_tris)
    pos = np.full(len(coords), -1, dtype=np.int64)
    pos[v0[rows]] = np.arange(len(rows))
    at = np.take(pos, T0)
    r, c = np.nonzero(at >= 0)
    owner = at[r, c]
    order = np.argsort(owner, kind="stable")
    if not np.array_equal(np.bincount(owner, minlength=len(rows)), np.full(len(rows), 8)):  # pragma: no cover
        raise RuntimeError("internal error: a proxy's star is not the eight triangles of a corner star")
    stars = v0_tris[r[order]].reshape(len(rows), 8)
    return stars, coords[v0[rows]].copy()            # (assemble overwrites coords)


def angle_bounded(points, *, separation: int = SEPARATION, warp_radius: float = 1.0,
                  max_bytes=None) -> PlanarTriangulation:
    """The angle-bounded quadtree triangulation of Section 3.2 (Theorem 4).

    Parameters
    ----------
    points : (n, 2) array_like
        Distinct finite points, n >= 2.
    separation : int
        Crowding radius R (step 2), >= 1.
    warp_radius : float
        Support of the warp in squares (step 5), in (0, 1].
    max_bytes : int, optional
        Refuse before any work when the mesh's estimate (about 500 triangles of
        56 bytes per input point, :func:`ndtree._budget.check_planar_mesh`)
        exceeds this many bytes; None: the memory available.

    Returns
    -------
    PlanarTriangulation
        ``variant="angle-bounded"``; ``domain`` is the row of root squares;
        ``stats`` holds ``m`` (root squares), ``depth``, ``leaves``, ``time``.

    Raises
    ------
    ValueError
        Bad input (fewer than two distinct finite points), or pairs of points
        closer than float64 can separate; or the estimate exceeds ``max_bytes``
        (:class:`ndtree._budget.OutputTooLarge`, also a ``MemoryError``).
    MemoryError
        Before the tile mesh is built, when its predicted peak (about 56 bytes
        per triangle, ~29 KB per uniform input point) exceeds the memory available.

    Examples
    --------
    >>> import numpy as np
    >>> from planar.angle_bounded import angle_bounded
    >>> from ndtree.check import check
    >>> pts = np.random.default_rng(0).random((50, 2))
    >>> tri = angle_bounded(pts)
    >>> check(tri, pts)
    []
    """
    t0 = time.perf_counter()
    P = as_points(points, dim=2)
    if int(separation) != separation or separation < 1:
        raise ValueError(f"separation must be an integer >= 1, got {separation!r}")
    if not 0 < warp_radius <= 1:
        raise ValueError(f"warp_radius must be in (0, 1], got {warp_radius!r}")
    _budget.check_planar_mesh(len(P), "planar.angle_bounded", max_bytes)
    frame = Frame(P, "count")
    tri = build_quadtree_triangulation(P, frame, separation=int(separation), warp_radius=warp_radius)
    tri.stats["time"] = time.perf_counter() - t0
    return tri
