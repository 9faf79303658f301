"""``planar.triangulate``: the quadtree triangulations of Sections 2 and 3.

=============  ================================================================
variant        construction
=============  ================================================================
basic          Section 2.1: ndtree's root square, split until every point is
               alone, orthogonal balance, clipped to the convex hull (Steiner
               points where the hull crosses quadtree segments); covers exactly
               the hull.
aligned        Section 3: the aligned root row of Fig. 4; every square of the
               row triangulated, inside and outside the hull.
truncated      Theorem 3: ``aligned`` without splitting below r / n; floor
               squares holding several points triangulated inside (stellar
               insertion, then Delaunay flips constrained to the square).
angle-bounded  Theorem 4 (after Bern, Eppstein and Gilbert): all angles in
               [36, 80] degrees (``planar/angle_bounded.py``).
nonobtuse      Theorem 5: no angle of 90 degrees or more (``planar/nonobtuse.py``).
=============  ================================================================
"""
from __future__ import annotations

import functools
import time

import numpy as np

from ndtree._input import as_points, check_option
from ndtree._memory import plain_pages
from ndtree._scale import build_scaled

from .domain import ConvexPolygon, convex_hull_ccw
from .flips import delaunay_flips
from .repair import repair_inverted, steiner_near_inputs
from .quadtree import FrameMerges, build_square_tree
from .result import PlanarTriangulation
from .squares import (SquareMesh, lemma1_ratio as _lemma1, rounding_margin, triangulate_multi,
                      triangulate_squares)

__all__ = ["triangulate", "VARIANTS", "QUADTREE_VARIANTS", "lemma1_ratio"]

QUADTREE_VARIANTS = ("basic", "aligned", "truncated")
#: Every variant :func:`triangulate` accepts: the Section 2-3 quadtree variants, then
#: Theorem 4's angle-bounded and Theorem 5's nonobtuse triangulations.
VARIANTS = QUADTREE_VARIANTS + ("angle-bounded", "nonobtuse")


def triangulate(points, variant: str = "aligned", *, project: bool = False,
                max_bytes=None) -> PlanarTriangulation:
    """Quadtree triangulation of 2-D ``points`` (Eppstein, Sections 2-3).

    Parameters
    ----------
    points : (n, 2) array_like
        Distinct finite points, n >= 2 (3-D points on a plane are accepted and
        projected, see ``project``).
    variant : str
        One of :data:`VARIANTS`.
    project : bool
        For 3-D input: project onto the best-fit plane even when the points are not
        planar within tolerance.  Only ``True`` / ``False``.
    max_bytes : int, optional
        For ``"angle-bounded"`` and ``"nonobtuse"`` (hundreds of triangles per point,
        Theorems 4-5): refuse before any work when the mesh's estimate exceeds it
        (default: the memory available; :func:`ndtree._budget.check_planar_mesh`).
        The other variants' outputs are O(n) with small constants.

    Returns
    -------
    PlanarTriangulation
        ``points[:n]`` are the input (bitwise); ``stats`` holds ``variant``, ``n``,
        ``steiner``, ``squares`` and ``time`` (seconds).

    Raises
    ------
    ValueError
        For bad input (naming the rows), and for input float64 cannot triangulate
        with this variant, saying why: points too close to separate (the truncated
        variant keeps them, Theorem 3), an extent too small for the coordinates'
        magnitude, Steiner points beyond float64's range.

    Notes
    -----
    Coordinates beyond ``2**128`` in magnitude, or with an extent below ``2**-128``,
    are triangulated at an exact power-of-two scale and mapped back
    (:mod:`ndtree._scale`): the input rows bitwise, the Steiner points exactly.
    Every input point is a vertex of the result.

    Examples
    --------
    >>> import numpy as np, planar
    >>> pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.3, 0.4], [0.9, 0.7]])
    >>> tri = planar.triangulate(pts, "aligned")
    >>> planar.check(tri, pts)
    []
    >>> tri.n_input, tri.points.shape[1]
    (4, 2)
    """
    check_option("variant", variant, VARIANTS)
    from .projection import check_project
    check_project(project)
    plane = None
    raw = points
    arr = np.asarray(getattr(points, "vertices", points)) if not isinstance(points, np.ndarray) else points
    if getattr(arr, "ndim", 0) == 2 and arr.shape[1] == 3:
        from .projection import to_plane
        pts3 = as_points(raw, dim=3)
        pts, plane = to_plane(pts3, project=project)
    else:
        pts = as_points(raw, dim=2)
    t0 = time.perf_counter()
    builder = _BUILDERS[variant]
    if variant in ("angle-bounded", "nonobtuse"):
        builder = functools.partial(builder, max_bytes=max_bytes)
    elif max_bytes is not None:
        from ndtree._budget import limit
        limit(max_bytes)                      # the same validation of the option

    def build(P):
        try:
            tri = builder(P)
        except ValueError as exc:
            if _TREE_ADVICE not in str(exc):
                raise
            raise ValueError(str(exc).replace(_TREE_ADVICE, _PLANAR_ADVICE)) from None
        _require_inputs(tri, len(P))
        _refuse_coarse_rounding(tri, P, variant)
        return tri

    from ndtree.check import check
    with plain_pages():                       # ndtree._memory: no huge-page faults
        tri = build_scaled(build, pts, check)     # exact 2**e near float64's ends (ndtree._scale)
    tri.stats["time"] = time.perf_counter() - t0
    if plane is not None:
        tri.plane = plane
    return tri


#: ndtree's advice for points too close to separate names its own argument; here the
#: truncated variant (Theorem 3: floor squares hold several points) is the remedy for
#: close points, translation for an extent too small for the coordinates' magnitude.
_TREE_ADVICE = "use truncate=True"
_PLANAR_ADVICE = ("use variant='truncated' (whose floor squares hold several points), or translate "
                  "the points towards the origin if they lie far from it")


def _require_inputs(tri, n):
    """Every input point must be a vertex of some triangle (a triangulation of the
    points, Section 2): raises ``RuntimeError`` naming the rows otherwise, rather than
    return a result without them."""
    used = np.zeros(n, dtype=bool)
    T = tri.simplices.ravel()
    used[T[T < n]] = True
    if not used.all():
        from ndtree._input import format_rows
        raise RuntimeError(f"internal error: the {tri.variant} triangulation leaves input points "
                           f"{format_rows(np.flatnonzero(~used))} in no triangle")


#: Steiner points rounded by more than this fraction of the extent (ulps of the
#: coordinates' magnitude: points far from the origin) may leave the boundary off the
#: domain by more than the validator accepts; such results are validated before return.
COARSE_ROUNDING = 2.0 ** -30
#: The rounding counted: this many ulps of the magnitude (a rotation there and back).
COARSE_ULPS = 64


def _refuse_coarse_rounding(tri, pts, variant):
    """Steiner points on the hull (Section 2.1's crossings, Theorems 4-5's boundary
    vertices) or on the rotated row's sides (Section 3) are rounded to float64 by up
    to an ulp of the coordinates' magnitude.  Where that is not negligible against the
    extent (an offset of 1e15 on an extent of 1e4: 1e-5), the result is validated, and
    refused with a ValueError naming the defects when rounding broke it."""
    ext = float(np.max(np.ptp(pts, axis=0)))
    mag = float(np.abs(pts).max())
    if not COARSE_ULPS * np.spacing(mag) > COARSE_ROUNDING * ext or mag < np.ldexp(1.0, -900):
        return                  # fine rounding; or subnormal arithmetic (ndtree._scale's concern)
    from ndtree.check import check, defect_codes
    defects = check(tri, pts)
    if not defects:
        return
    other = ("" if variant in ("aligned", "truncated") else
             ", or use variant='aligned' or 'truncated', whose exact frame needs no Steiner points on the hull")
    raise ValueError(
        f"the points lie too far from the origin for their extent ({ext:.3g} at magnitude {mag:.3g}): "
        f"the {variant} variant's float64 Steiner points are rounded off the region it covers "
        f"({', '.join(sorted(defect_codes(defects)))}); translate the points towards the origin{other}")


def _hull(pts):
    """``convex_hull_ccw(pts)``, with the Akl-Toussaint prefilter (which never drops a
    hull vertex) applied before the sort: the chain then sorts only the survivors."""
    from .domain import _hull_candidates
    if len(pts) < 64:
        return convex_hull_ccw(pts)
    cand = _hull_candidates(pts, np.arange(len(pts)))
    return cand[convex_hull_ccw(pts[cand])]


#: Frame tilts (radians) tried in turn when rounding the rotated frame leaves slivers the
#: repair cannot flip away (input points within rounding of square corners there).
FRAME_TURNS = (0.0, 3e-7, -7e-7, 1.3e-6)


def _quadtree(pts, *, aligned, truncate, variant):
    """Section 3's rotated frames in turn (:data:`FRAME_TURNS`), then the exact frame
    (``frame_turn`` None: the identity, whose root square takes the larger extent):
    the last resort when rounding the rotation leaves slivers the repair cannot flip,
    and the frame when the rotation would merge distinct input points (points a few
    ulps apart, which a truncated floor square of Theorem 3 must keep apart).  The
    exact frame needs neither snap nor repair; Section 3.2's bound "is not sensitive
    to the exact alignment"."""
    err = None
    for turn in (FRAME_TURNS + (None,)) if aligned else (0.0,):
        try:
            tri = _quadtree_once(pts, aligned=aligned, truncate=truncate, variant=variant, turn=turn)
        except _RepairFailed as exc:
            err = exc
            continue
        except FrameMerges:
            tri = _quadtree_once(pts, aligned=aligned, truncate=truncate, variant=variant, turn=None)
            turn = None
        tri.stats["frame_turn"] = turn
        return tri
    raise RuntimeError(f"{err}; tried frame tilts {FRAME_TURNS} and the exact frame")


class _RepairFailed(RuntimeError):
    pass


def _require_repaired_inputs(T, n):
    """The repair drops a sliver only where an input point becomes a boundary vertex;
    an input point it leaves in no triangle (rounding moved Steiner points around it
    past what flips undo) makes the rotated frame fail: :class:`_RepairFailed`, and
    :func:`_quadtree` tries the next tilt, then the exact frame."""
    used = np.zeros(n, dtype=bool)
    flat = T.ravel()
    used[flat[flat < n]] = True
    if not used.all():
        raise _RepairFailed(f"the repair of the rotated frame left input points "
                            f"{np.flatnonzero(~used)[:5].tolist()} in no triangle")


def _quadtree_once(pts, *, aligned, truncate, variant, turn):
    n = len(pts)
    hull = _hull(pts)
    st = build_square_tree(pts, aligned=aligned, truncate=truncate, hull=hull, turn=turn)
    mesh = SquareMesh(st, pts)
    rotated = not st.frame.is_identity
    multi = np.flatnonzero(mesh.count >= 2)
    tail = None
    if len(multi):
        # floor squares holding several points (their triangles are all checked below)
        mt, mrow = triangulate_multi(mesh, multi)
        tail = delaunay_flips(mesh.work, mt, mrow)
    T = triangulate_squares(mesh, np.arange(mesh.q), risk=rotated, tail=tail)
    all_used = mesh.steiner_all_used
    if rotated:
        T, risk = T
        if len(steiner_near_inputs(mesh.work, T, n, rounding_margin(mesh), risk)):
            raise FrameMerges(None)               # a Steiner point delivered onto an input point
        m0 = len(T)
        try:
            T = repair_inverted(mesh.points, T, n, candidates=risk)
        except RuntimeError as exc:
            raise _RepairFailed(str(exc)) from None
        if len(T) < m0:                           # a dropped sliver may leave a vertex unused
            all_used = False
            _require_repaired_inputs(T, n)
    cycle = _row_boundary(st, mesh.work)
    if all_used:
        P = mesh.points
    else:
        P, T, new = _compress(mesh.points, T, n)
        if new is not None:
            cycle = new[cycle]
            cycle = cycle[cycle >= 0]
    rect = st.frame.from_frame(st.row_rectangle())
    domain = ConvexPolygon(rect, scale=float(st.tree.root_size))
    stats = {"variant": variant, "n": n, "steiner": len(P) - n, "squares": int(mesh.q),
             "row_level": st.row_level, "depth": int(st.tree.depth)}
    tri = PlanarTriangulation(P, T, n, st.tree, variant=variant, stats=stats, domain=domain, copy=False,
                              edges_fn=lambda: _edges(T, len(P), cycle))
    tri.boundary_cycle = cycle                # the row's boundary vertices, counter-clockwise
    tri.frame = st.frame                      # the tree lives in this frame (Section 3's rotation)
    tri.square_leaves = st.leaves             # the tree's leaves that were triangulated (the row)
    tri._lemma1 = (mesh, hull, None)          # measured on demand by lemma1_ratio(tri)
    return tri


def lemma1_ratio(tri) -> float:
    """Lemma 1's ratio (Section 2.3) for a quadtree variant's result: the length of the
    triangulated quadtree over the untriangulated one, over the empty squares whose
    closed boxes lie inside the convex hull (the lemma neglects squares holding points).

    Examples
    --------
    >>> import numpy as np, planar
    >>> tri = planar.triangulate(np.random.default_rng(0).random((500, 2)), "aligned")
    >>> 1.0 < planar.lemma1_ratio(tri) <= 2.39
    True
    """
    from .clip import _inside_hull
    data = getattr(tri, "_lemma1", None)
    if data is None:
        raise ValueError("lemma1_ratio needs the result of a quadtree variant "
                         f"({', '.join(QUADTREE_VARIANTS)}), got variant {tri.variant!r}")
    mesh, hull, rows = data
    if rows is None:
        if len(hull) < 3:
            return float("nan")
        st = mesh.st
        t = st.tree
        empty = np.flatnonzero(mesh.count == 0)
        lv, an = t.leaf_level[st.leaves[empty]], t.leaf_anchor[st.leaves[empty]]
        inside = np.ones(len(empty), dtype=bool)
        Hf = st.frame_points[hull]
        for off in ((0, 0), (1, 0), (1, 1), (0, 1)):
            inside &= _inside_hull(Hf, t.grid_to_float(an + np.array(off), lv))
        rows = empty[inside]
    return _lemma1(mesh, rows)


def _row_boundary(st, work):
    """Vertex ids on the boundary of the row rectangle, counter-clockwise from its lowest
    corner.  In the construction frame every vertex on a side lies on it exactly (grid
    positions and the points classified against them)."""
    (x0, y0), (x1, _), (_, y1), _ = st.row_rectangle()
    X, Y = work[:, 0], work[:, 1]
    on = ((X == x0) | (X == x1) | (Y == y0) | (Y == y1)) & (X >= x0) & (X <= x1) & (Y >= y0) & (Y <= y1)
    ids = np.flatnonzero(on)
    x, y = X[ids], Y[ids]
    # corners belong to the side they start: bottom, right, top, left
    side = np.select([(y == y0) & (x < x1), (x == x1) & (y < y1), (y == y1) & (x > x0)], [0, 1, 2], 3)
    along = np.select([side == 0, side == 1, side == 2], [x, y, -x], -y)
    return ids[np.lexsort((along, side))]


def _edges(T, n_vertices, cycle):
    """The edges without a sort (:func:`ndtree.triangulation.disk_edges`: the row is a
    disk with boundary ``cycle``), else by the generic sort.  (Takes the arrays, not the
    result, so the result's lazy extractor holds no reference back to it.)"""
    from ndtree.triangulation import disk_edges, unique_edges
    e = disk_edges(T, n_vertices, cycle)
    return unique_edges(T) if e is None else e


def _compress(P, T, n):
    """Drop Steiner points no triangle uses (and renumber, keeping the order); input
    points stay first.  Returns ``(P, T, new)``, ``new`` the new id of each old vertex
    (-1: dropped) or None when every vertex is used."""
    used = np.zeros(len(P), dtype=bool)
    used[T.ravel()] = True
    used[:n] = True
    if used.all():
        return P, T, None
    new = np.cumsum(used) - 1
    T = new[T]
    new[~used] = -1
    return P[used], T, new


def _aligned(pts):
    return _quadtree(pts, aligned=True, truncate=False, variant="aligned")


def _truncated(pts):
    return _quadtree(pts, aligned=True, truncate=True, variant="truncated")


def _basic(pts):
    from .clip import basic
    return basic(pts)


def _angle_bounded(pts, max_bytes=None):
    from .angle_bounded import angle_bounded
    return angle_bounded(pts, max_bytes=max_bytes)


def _nonobtuse(pts, max_bytes=None):
    from .nonobtuse import nonobtuse
    return nonobtuse(pts, max_bytes=max_bytes)


_BUILDERS = {"basic": _basic, "aligned": _aligned, "truncated": _truncated,
             "angle-bounded": _angle_bounded, "nonobtuse": _nonobtuse}
