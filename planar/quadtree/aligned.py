"""Section 3's aligned quadtree triangulation and Theorem 3's truncated one.

:func:`aligned` triangulates every square of the aligned root row (Fig. 4) inside
and outside the hull; :func:`truncated` builds the same row without splitting
below r / n (Section 3.1), so floor squares may hold several points: those are
triangulated by stellar insertion and Delaunay flips constrained to the square
(Theorem 3).

The tree lives in a rotated frame that makes the diameter horizontal.  Everything
is decided exactly there; the output keeps the input bitwise and maps the Steiner
points back, and the few triangles that rounding could invert are checked and
flipped (:mod:`planar.quadtree.repair`).  When the rounded rotation merges input
points or leaves slivers the repair cannot flip, slightly tilted frames are tried
(:data:`FRAME_TURNS`), then the exact (identity) frame.
"""
from __future__ import annotations

import numpy as np

from ndtree.triangulation import disk_edges, unique_edges

from ..domain import ConvexPolygon
from ..result import PlanarTriangulation
from .flips import delaunay_flips
from .lemma1 import lemma1_record
from .repair import repair_inverted, steiner_near_inputs
from .shared import drop_unused_vertices, hull_indices
from .square_tree import FrameMerges, build_square_tree
from .squares import SquareMesh, rounding_margin, triangulate_multi, triangulate_squares

__all__ = ["aligned", "truncated", "build_quadtree", "build_in_frame", "RepairFailed", "FRAME_TURNS"]


def aligned(pts: np.ndarray) -> PlanarTriangulation:
    """Section 3's aligned quadtree triangulation of ``pts``.

    Parameters
    ----------
    pts : (n, 2) float64
        Distinct input points (validated by :func:`planar.triangulate`).

    Returns
    -------
    PlanarTriangulation
        Every square of the aligned root row triangulated; ``domain`` is the row.

    References
    ----------
    Eppstein, Section 3, Fig. 4 (the aligned root row), Theorem 2.
    """
    return build_quadtree(pts, aligned=True, truncate=False, variant="aligned")


def truncated(pts: np.ndarray) -> PlanarTriangulation:
    """Theorem 3's truncated quadtree triangulation of ``pts``.

    Parameters
    ----------
    pts : (n, 2) float64
        Distinct input points (validated by :func:`planar.triangulate`).

    Returns
    -------
    PlanarTriangulation
        The aligned root row split no further than r / n; floor squares holding
        several points are triangulated by stellar insertion and constrained
        Delaunay flips.

    References
    ----------
    Eppstein, Section 3.1, Theorem 3.
    """
    return build_quadtree(pts, aligned=True, truncate=True, variant="truncated")


#: Frame tilts (radians) tried in turn when rounding the rotated frame leaves slivers
#: the repair cannot flip away (input points within rounding of square corners there).
#: A tilt moves a point at distance r from the frame origin by about ``turn * r``: many
#: orders of magnitude more than the rounding (about 1e-16 r) that brought it within
#: reach of a corner, so the next frame puts it clear of that corner; and far too little
#: to matter to the construction, whose bound "is not sensitive to the exact alignment
#: of the quadtree box positions" (Section 3.2).  The tilts differ in size and sign, so
#: no two frames line the grid up the same way.
FRAME_TURNS = (0.0, 3e-7, -7e-7, 1.3e-6)


class RepairFailed(RuntimeError):
    """The rotated frame's rounding left triangles the repair cannot fix; the caller
    tries the next frame tilt (:func:`build_quadtree`)."""


def build_quadtree(pts: np.ndarray, *, aligned: bool, truncate: bool, variant: str) -> PlanarTriangulation:
    """Build in Section 3's rotated frames in turn, then in the exact frame.

    The rotated frames are tilted by :data:`FRAME_TURNS` in turn; the exact frame
    (``frame_turn`` None: the identity, whose root square takes the larger extent) is
    the last resort when rounding the rotation leaves slivers the repair cannot flip,
    and the frame when the rotation would merge distinct input points (points a few
    ulps apart, which a truncated floor square of Theorem 3 must keep apart).  The
    exact frame needs neither snap nor repair.

    Parameters
    ----------
    pts : (n, 2) float64
        Distinct input points.
    aligned : bool
        Section 3's aligned root row (else ndtree's root square, one frame).
    truncate : bool
        Theorem 3's truncation at r / n.
    variant : str
        The name recorded in the result.

    Returns
    -------
    PlanarTriangulation
        With ``stats["frame_turn"]`` the tilt used (None: the exact frame).

    Raises
    ------
    RuntimeError
        When every frame fails (not expected: the exact frame needs no repair).

    References
    ----------
    Eppstein, Sections 3 and 3.2 (the bound is insensitive to the alignment), Theorem 3.
    """
    err = None
    for turn in (FRAME_TURNS + (None,)) if aligned else (0.0,):
        try:
            tri = build_in_frame(pts, aligned=aligned, truncate=truncate, variant=variant, turn=turn)
        except RepairFailed as exc:
            err = exc
            continue
        except FrameMerges:
            tri = build_in_frame(pts, aligned=aligned, truncate=truncate, variant=variant, turn=None)
            turn = None
        tri.stats["frame_turn"] = turn
        return tri
    raise RuntimeError(f"{err}; tried frame tilts {FRAME_TURNS} and the exact frame")


def _require_repaired_inputs(T, n):
    """The repair drops a sliver only where an input point becomes a boundary vertex;
    an input point it leaves in no triangle (rounding moved Steiner points around it
    past what flips undo) makes the rotated frame fail: :class:`RepairFailed`, and
    :func:`build_quadtree` tries the next tilt, then the exact frame."""
    used = np.zeros(n, dtype=bool)
    flat = T.ravel()
    used[flat[flat < n]] = True
    if not used.all():
        raise RepairFailed(f"the repair of the rotated frame left input points "
                           f"{np.flatnonzero(~used)[:5].tolist()} in no triangle")


def _repair_rotated(mesh, T, risk, n):
    """Triangles ``T`` with the ones the rotated frame's rounding inverted repaired.

    Raises :class:`FrameMerges` when a Steiner point would be delivered onto an input
    point (no flip repairs that), :class:`RepairFailed` when the repair fails.
    Returns ``(T, dropped)``, ``dropped`` True when a sliver was dropped (a vertex
    may then be unused)."""
    if len(steiner_near_inputs(mesh.work, T, n, rounding_margin(mesh), risk)):
        raise FrameMerges(None)               # a Steiner point delivered onto an input point
    m0 = len(T)
    try:
        T = repair_inverted(mesh.points, T, n, candidates=risk)
    except RuntimeError as exc:
        raise RepairFailed(str(exc)) from None
    if len(T) < m0:                           # a dropped sliver may leave a vertex unused
        _require_repaired_inputs(T, n)
        return T, True
    return T, False


def build_in_frame(pts: np.ndarray, *, aligned: bool, truncate: bool, variant: str, turn) -> PlanarTriangulation:
    """One construction of :func:`build_quadtree` in the frame tilted by ``turn``.

    Parameters
    ----------
    pts : (n, 2) float64
        Distinct input points.
    aligned, truncate, variant
        As :func:`build_quadtree`.
    turn : float or None
        The tilt of the rotated frame (radians), None for the exact frame
        (:func:`planar.quadtree.aligned_frame`).

    Returns
    -------
    PlanarTriangulation
        With ``boundary_cycle``, ``frame``, ``square_leaves`` and ``lemma1`` set.

    Raises
    ------
    FrameMerges
        The rotated frame merges input points or would deliver a Steiner point onto one.
    RepairFailed
        Rounding left triangles the repair cannot fix.

    References
    ----------
    Eppstein, Section 3 (Fig. 4), Section 3.1 and Theorem 3.
    """
    n = len(pts)
    hull = hull_indices(pts)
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
        T, dropped = _repair_rotated(mesh, T[0], T[1], n)
        all_used = all_used and not dropped
    cycle = _row_boundary(st, mesh.work)
    if rotated and _boundary_folds(st, mesh.work, mesh.points, cycle):
        raise FrameMerges(None)               # the exact frame keeps the side's order
    if all_used:
        P = mesh.points
    else:
        P, T, new = drop_unused_vertices(mesh.points, T, n)
        if new is not None:
            cycle = new[cycle]
            cycle = cycle[cycle >= 0]
    rect = st.frame.from_frame(st.row_rectangle())
    domain = ConvexPolygon(rect, scale=float(st.tree.root_size))
    stats = {"variant": variant, "n": n, "steiner": len(P) - n, "squares": int(mesh.q),
             "row_level": st.row_level, "depth": int(st.tree.depth)}
    tri = PlanarTriangulation(P, T, n, st.tree, variant=variant, stats=stats, domain=domain, copy=False,
                              edges_fn=lambda: _edges(T, len(P), cycle))
    tri.boundary_cycle = cycle
    tri.frame = st.frame
    tri.square_leaves = st.leaves
    tri.lemma1 = lemma1_record(mesh, hull)    # measured on demand by lemma1_ratio(tri)
    return tri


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


#: A boundary step must advance along its side by at least this fraction of its
#: length in input coordinates (it advances exactly in the construction frame).
FORWARD_FRACTION = 1e-6


def _boundary_folds(st, work, P, cycle) -> bool:
    """Whether the rounded rotation reverses a step of the row's boundary.

    In the construction frame the boundary runs forward along each side exactly; back
    in input coordinates two input points within rounding of a side but a few ulps
    apart across it (an ulp pair) may come in the opposite order along the side, and
    the boundary then folds back on itself (a facet facing into the domain).  Such an
    input is built in the exact frame instead (:func:`build_quadtree`)."""
    (x0, y0), (x1, _), (_, y1), _ = st.row_rectangle()
    W = work[cycle]
    side = np.select([(W[:, 1] == y0) & (W[:, 0] < x1), (W[:, 0] == x1) & (W[:, 1] < y1),
                      (W[:, 1] == y1) & (W[:, 0] > x0)], [0, 1, 2], 3)
    R = st.frame.R
    t = np.array([R[0], R[1], -R[0], -R[1]])[side]       # each side's direction in input coordinates
    D = P[np.roll(cycle, -1)] - P[cycle]
    ahead = D[:, 0] * t[:, 0] + D[:, 1] * t[:, 1]
    length = np.hypot(D[:, 0], D[:, 1])
    return bool(np.any((length > 0) & (ahead <= FORWARD_FRACTION * length)))


def _edges(T, n_vertices, cycle):
    """The edges without a sort (:func:`ndtree.triangulation.disk_edges`: the row is a
    disk with boundary ``cycle``), else by the generic sort.  (Takes the arrays, not the
    result, so the result's lazy extractor holds no reference back to it.)"""
    e = disk_edges(T, n_vertices, cycle)
    return unique_edges(T) if e is None else e
