"""Lemma 1 (Section 2.3): the triangulated quadtree is at most a constant times
longer than the untriangulated one.

:func:`lemma1_ratio` measures the ratio on a quadtree variant's result, over the
empty squares whose closed boxes lie inside the convex hull (the lemma neglects
squares holding input points).  The builders attach a :class:`Lemma1Squares`
record (``tri.lemma1``): references to the vertex ids and frame coordinates of the
triangulated squares, enough to measure on demand without keeping the whole square
mesh alive.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ndtree.triangulation import unique_edges

from .minlength import empty_square_table
from .shared import QUADTREE_VARIANTS, inside_hull
from .squares import SquareMesh, cycle_columns, triangulate_squares

__all__ = ["Lemma1Squares", "lemma1_record", "lemma1_ratio", "square_lemma1_ratio"]


@dataclass(frozen=True)
class Lemma1Squares:
    """What :func:`lemma1_ratio` needs of a quadtree variant's squares.

    Attributes
    ----------
    work : (N, 2) float64
        Construction-frame coordinates of the mesh vertices (the ids in ``vid``).
    vid : (q, 8) int
        Vertex ids around each square (``SquareMesh.vid``: corner i in column 2 i,
        the midpoint of side i or -1 in column 2 i + 1).
    config : (q,) uint8
        Midpoint configuration of each square (bit i: side i has a midpoint).
    count : (q,) int
        Input points in each closed square.
    rows : (k,) int or None
        The empty squares inside the hull, when the builder knows them (Section
        2.1's clipped quadtree); None: decided on demand from ``tree``, ``leaves``
        and ``hull_frame``.
    tree : ndtree.Tree or None
        The tree in the construction frame (for the squares' corners).
    leaves : (q,) int or None
        The tree leaf of each square.
    hull_frame : (h, 2) float64 or None
        The convex hull's vertices in the construction frame, counter-clockwise.
    """

    work: np.ndarray
    vid: np.ndarray
    config: np.ndarray
    count: np.ndarray
    rows: np.ndarray | None = None
    tree: object = None
    leaves: np.ndarray | None = None
    hull_frame: np.ndarray | None = None


def lemma1_record(mesh: SquareMesh, hull: np.ndarray, rows: np.ndarray | None = None) -> Lemma1Squares:
    """The :class:`Lemma1Squares` of ``mesh`` (no copies of its arrays).

    Parameters
    ----------
    mesh : SquareMesh
        The triangulated squares of a quadtree variant.
    hull : (h,) int
        Indices of the input's convex hull vertices, counter-clockwise.
    rows : (k,) int, optional
        The empty squares inside the hull when already known; default: decided on
        demand by :func:`lemma1_ratio`.

    Returns
    -------
    Lemma1Squares
    """
    st = mesh.st
    if rows is not None:
        return Lemma1Squares(mesh.work, mesh.vid, mesh.config, mesh.count, rows=rows)
    return Lemma1Squares(mesh.work, mesh.vid, mesh.config, mesh.count, tree=st.tree, leaves=st.leaves,
                         hull_frame=st.frame_points[hull])


def lemma1_ratio(tri) -> float:
    """Lemma 1's ratio (Section 2.3) for a quadtree variant's result: the length of the
    triangulated quadtree over the untriangulated one, over the empty squares whose
    closed boxes lie inside the convex hull (the lemma neglects squares holding points).

    Parameters
    ----------
    tri : PlanarTriangulation
        A result of :func:`planar.triangulate` with a variant of
        :data:`QUADTREE_VARIANTS` (it carries ``tri.lemma1``).

    Returns
    -------
    float
        The ratio, measured in the construction frame; nan when no empty square lies
        inside the hull (or the hull has no area).

    Raises
    ------
    ValueError
        When ``tri`` is not a quadtree variant's result.

    References
    ----------
    Eppstein, "Approximating the Minimum Weight Steiner Triangulation", Section 2.3,
    Lemma 1 (the ratio is at most about 2.39).

    Examples
    --------
    >>> import numpy as np, planar
    >>> tri = planar.triangulate(np.random.default_rng(0).random((500, 2)), "aligned")
    >>> 1.0 < planar.lemma1_ratio(tri) <= 2.39
    True
    """
    data = getattr(tri, "lemma1", None)
    if data is None:
        raise ValueError("lemma1_ratio needs the result of a quadtree variant "
                         f"({', '.join(QUADTREE_VARIANTS)}), got variant {tri.variant!r}")
    rows = data.rows
    if rows is None:
        if len(data.hull_frame) < 3:
            return float("nan")
        rows = _empty_inside_hull(data)
    if not len(rows):
        return float("nan")
    vid = data.vid[rows]
    T = _empty_square_triangles(vid, data.config[rows])
    pres = np.zeros((len(rows), 16), dtype=bool)
    V = np.full((len(rows), 16), -1, dtype=np.int64)
    V[:, 0::2] = vid
    pres[:, 0::2] = vid >= 0
    return _ratio(data.work, T, pres, V)


def _empty_inside_hull(data: Lemma1Squares) -> np.ndarray:
    """The empty squares whose four corners lie in the closed hull (exact tests)."""
    t = data.tree
    empty = np.flatnonzero(data.count == 0)
    lv, an = t.leaf_level[data.leaves[empty]], t.leaf_anchor[data.leaves[empty]]
    inside = np.ones(len(empty), dtype=bool)
    for off in ((0, 0), (1, 0), (1, 1), (0, 1)):
        inside &= inside_hull(data.hull_frame, t.grid_to_float(an + np.array(off), lv))
    return empty[inside]


def _empty_square_triangles(vid: np.ndarray, config: np.ndarray) -> np.ndarray:
    """Triangles of empty squares: the per-configuration table (Section 2.1)."""
    out = []
    for c in np.unique(config):
        c = int(c)
        _, local = empty_square_table(c)
        V = vid[config == c][:, cycle_columns(c)]
        out.append(V[:, local].reshape(-1, 3))
    return np.concatenate(out)


def square_lemma1_ratio(mesh: SquareMesh, rows: np.ndarray) -> float:
    """Lemma 1's ratio over the squares ``rows`` of ``mesh``.

    Total length of their triangulation over the length of the untriangulated
    quadtree (the square sides, each segment counted once), measured in the
    construction frame.  Section 2.3 bounds it by about 2.39 for the squares of the
    quadtree inside the hull under the assumption that squares holding input points
    are negligible, so callers pass the empty squares inside the hull: with an input
    point at the centre of every square the plain ratio would be
    (2 + 2 sqrt 2) / 2 ~ 2.41 (each square's 4-fan adds 2 sqrt 2 to the 2 units of
    side it does not share).

    Parameters
    ----------
    mesh : SquareMesh
        The squares of a quadtree variant.
    rows : (k,) int
        Rows of ``mesh`` to measure over.

    Returns
    -------
    float
        The ratio; nan for no rows.

    References
    ----------
    Eppstein, Section 2.3, Lemma 1.
    """
    if not len(rows):
        return float("nan")
    T = triangulate_squares(mesh, rows)
    pres, V = mesh.slot_table(rows)
    return _ratio(mesh.work, T, pres, V)


def _ratio(P, T, pres, V) -> float:
    """Length of the edges of ``T`` over that of the square sides: the segments
    between consecutive present slots ``pres, V (k, 16)`` around each square, each
    counted once."""
    E = unique_edges(T)
    total = float(np.hypot(*(P[E[:, 1]] - P[E[:, 0]]).T).sum())
    # side segments: consecutive present slots around each square
    order = np.argsort(~pres, axis=1, kind="stable")          # present slots first, in cycle order
    cnt = pres.sum(axis=1)
    a = np.take_along_axis(V, order, axis=1)
    nxt = (np.arange(pres.shape[1])[None, :] + 1) % cnt[:, None]
    b = np.take_along_axis(a, nxt, axis=1)
    valid = np.arange(pres.shape[1])[None, :] < cnt[:, None]
    seg = np.stack([a[valid], b[valid]], axis=1)
    S = unique_edges(seg)
    sides = float(np.hypot(*(P[S[:, 1]] - P[S[:, 0]]).T).sum())
    return total / sides
