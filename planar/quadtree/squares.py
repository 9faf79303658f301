"""Triangulating the squares of a planar quadtree (Section 2.1, Section 3.1).

Each square is triangulated with the minimum-length triangulation of its boundary
points -- corners, the midpoints that smaller neighbours put on its sides, input
points on its sides -- and its input point, grouped by boundary configuration:

* empty squares: the per-configuration table of :func:`planar.quadtree.minlength.empty_square_table`
  (16 midpoint configurations);
* a plain square around one input point: the 4-fan (always minimal);
* a square with midpoints around one input point: the cheapest valid one of its few
  candidate triangulations (:func:`planar.quadtree.minlength.min_length_square_point`, the
  same optimum as the dynamic program), one batch per configuration;
* one-point squares with input points inside their sides: the vectorised dynamic
  program of :func:`planar.quadtree.minlength.min_length_triangulations`;
* truncated squares holding several points (Theorem 3): the empty square's table
  triangulation, then every point inserted by exact stellar subdivision (ndtree's
  :func:`~ndtree.stellar.insert_points`, Lemma 4: any triangulation of the k points
  costs O(k s)), then Lawson flips to the Delaunay triangulation constrained to the
  square (:func:`planar.quadtree.flips.delaunay_flips`).

Conformity: the vertices on a shared side are the same from both squares -- the
grid vertices on it (corners; the midpoint of the larger square's side, which is a
corner of the smaller) and the input points on it (a point on a side lies in both
closed squares) -- and each square keeps its sides as edges subdivided exactly by
those vertices.

Vertex identity is exact: grid vertices are named from integer tree positions
(:func:`planar.quadtree.vertices.square_vertices`: each by the leaf whose lowest corner or
left / bottom midpoint it is, found by Morton-order search); an input point at a
grid position takes that vertex's place.  Geometry is decided exactly in the
construction frame, where the tree classified the points (Section 3 rotates the
input).  The output keeps the input bitwise and maps Steiner points back, which
can leave a sliver at an input point within rounding of a square side inverted;
the triangles that could be -- too little area in the frame for the rounding to
leave their orientation alone -- are flagged here, and
:func:`planar.quadtree.repair.repair_inverted` checks those exactly and flips the inverted
ones away; the validator checks the delivered result.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ndtree import _threads
from ndtree._keys import unique
from ndtree.stellar import insert_points

from .minlength import empty_square_table, min_length_square_point, min_length_triangulations
from .square_tree import SquareTree
from .vertices import N_SLOTS, SLOT_SIDES, incidence_slots, square_vertices

__all__ = ["SquareMesh", "triangulate_squares", "triangulate_multi", "rounding_margin", "cycle_columns",
           "CHUNK", "FRAME_ROUNDTRIP_ULPS"]


class SquareMesh:
    """Vertices of the squares, compact: for square r, ``vid[r, 2 i]`` is corner i and
    ``vid[r, 2 i + 1]`` the midpoint of side i or -1 (global vertex ids: input points
    first, then Steiner points); input points strictly between a corner and a midpoint
    of a one-point square (odd slots) are listed sparsely.  :meth:`slot_table` expands
    rows to the 16-slot layout of :mod:`planar.quadtree.vertices`.

    Parameters
    ----------
    st : SquareTree
        The tree and the squares to triangulate (``st.leaves``, one row each).
    points : (n, 2) float64
        The input points (the output keeps them bitwise, first).

    Attributes
    ----------
    q, n : int
        Number of squares and of input points.
    vid : (q, 8) int
        Vertex ids around each square (input points at grid positions take the
        grid vertex's place).
    config : (q,) uint8
        Midpoint configuration (bit i: side i has a midpoint vertex).
    count : (q,) int
        Input points in each closed square.
    interior_pid : (q,) int64
        The input point strictly inside a one-point square, or -1.
    work : (N, 2) float64
        Every vertex in the construction frame (where all decisions are made).
    points : (N, 2) float64
        The output coordinates: the input bitwise, Steiner points mapped back.
    """

    def __init__(self, st: SquareTree, points: np.ndarray):
        self.st = st
        q = len(st.leaves)
        self.q = q
        n = len(points)
        self.n = n
        gv = square_vertices(st, offset=n)                   # vertex ids: input points first
        self.mids = gv.mids
        inc_pid, inc_row, inc_slot = incidence_slots(st)
        self.inc_pid, self.inc_row, self.inc_slot = inc_pid, inc_row, inc_slot
        self.count = np.bincount(inc_row, minlength=q)
        self.level = st.tree.leaf_level[st.leaves]
        # bit i: side i's midpoint is a vertex (a smaller neighbour, or an input point there)
        m = gv.mids
        config = m[:, 0] | (m[:, 1] << 1) | (m[:, 2] << 2) | (m[:, 3] << 3)
        # input points at grid positions claim those vertices: every square referring to
        # the position holds the point in its closed box, so has the incidence (the
        # Steiner vertex left unused is dropped at the end)
        vid = gv.gid
        on_grid = np.flatnonzero((inc_slot >= 0) & (inc_slot % 2 == 0))
        g_row, g_col = inc_row[on_grid], inc_slot[on_grid] // 2
        vid[g_row, g_col] = inc_pid[on_grid]
        # every Steiner id is some square's vertex unless an input point claimed it or
        # the tree has leaves outside the row (their lowest corners are numbered too)
        self.steiner_all_used = not len(on_grid) and q == st.tree.n_leaves
        mid = g_col % 2 == 1
        np.bitwise_or.at(config, g_row[mid], 1 << (g_col[mid] // 2))
        self.vid = vid
        self.config = config.astype(np.uint8)
        # odd slots: points strictly inside a side of a one-point square (a square
        # holding several gets them by stellar insertion)
        single = self.count[inc_row] == 1
        odd = np.flatnonzero((inc_slot >= 0) & (inc_slot % 2 == 1) & single)
        self.odd_row, self.odd_slot, self.odd_pid = inc_row[odd], inc_slot[odd], inc_pid[odd]
        self.has_odd = np.zeros(q, dtype=bool)
        self.has_odd[self.odd_row] = True
        interior = (inc_slot < 0) & single
        self.interior_pid = np.full(q, -1, dtype=np.int64)
        self.interior_pid[inc_row[interior]] = inc_pid[interior]
        # Steiner coordinates; construction happens in the frame (where the tree
        # classified the points), `points` is the output: the input bitwise, Steiner
        # points mapped back
        N = n + gv.n_ids
        self.work = np.empty((N, 2))
        self.work[:n] = st.frame_points
        gv.fill(self.work[n:])
        self.points = np.empty((N, 2))
        self.points[:n] = points
        st.frame.from_frame(self.work[n:], out=self.points[n:])

    def slot_table(self, rows):
        """The 16-slot boundary table of the squares ``rows``.

        Parameters
        ----------
        rows : (k,) int
            Rows of the mesh.

        Returns
        -------
        present : (k, 16) bool
            Which slots hold a vertex.
        slot_vertex : (k, 16) int64
            Its id, or -1.
        """
        rows = np.asarray(rows, dtype=np.intp)
        sv = np.full((len(rows), N_SLOTS), -1, dtype=np.int64)
        sv[:, 0::2] = self.vid[rows]
        if len(self.odd_row):
            pos = np.full(self.q, -1, dtype=np.intp)
            pos[rows] = np.arange(len(rows))
            k = np.flatnonzero(pos[self.odd_row] >= 0)
            sv[pos[self.odd_row[k]], self.odd_slot[k]] = self.odd_pid[k]
        return sv >= 0, sv

    @property
    def present(self):
        """``(q, 16)`` bool: :meth:`slot_table`'s ``present`` of every square."""
        return self.slot_table(np.arange(self.q))[0]

    @property
    def slot_vertex(self):
        """``(q, 16)`` int64: :meth:`slot_table`'s ``slot_vertex`` of every square."""
        return self.slot_table(np.arange(self.q))[1]


#: Squares per threaded piece of :func:`triangulate_squares`.
CHUNK = 1 << 17

#: Bound, in ulps of the largest coordinate, on how far a vertex's frame coordinates lie
#: from its output coordinates mapped back into the frame: the snap of Section 3's
#: rotated points onto square sides (:data:`~planar.quadtree.square_tree.SNAP_ULPS` = 64)
#: plus a few roundings of each rotation.  (:data:`ndtree.check.ROUNDING_ULPS` is a
#: different bound: the validator's tolerance for boundary vertices.)
FRAME_ROUNDTRIP_ULPS = 128


def rounding_margin(mesh: SquareMesh) -> float:
    """Bound ``E`` on the distance between a vertex's frame coordinates and its output
    coordinates mapped into the frame (0 when the frame is the identity).

    Section 3 builds in a rotated frame and delivers the input bitwise with the
    Steiner points mapped back; this is the most a vertex can move in between
    (:data:`FRAME_ROUNDTRIP_ULPS` ulps of the largest frame or output coordinate).

    Parameters
    ----------
    mesh : SquareMesh
        The squares of an aligned or truncated construction.

    Returns
    -------
    float
        The bound ``E`` (Chebyshev distance in frame coordinates).
    """
    st = mesh.st
    if st.frame.is_identity:
        return 0.0
    # every frame coordinate lies in the root square; an output Steiner coordinate is
    # origin + a rotation of one, so at most |origin| + 2 max|frame| (R's rows have norm ~1)
    t = st.tree
    frame = float(np.abs(np.concatenate([t.root_lo, t.root_lo + t.root_size])).max())
    inputs = float(np.abs(mesh.points[:mesh.n]).max())
    mag = max(frame, inputs, float(np.abs(st.frame.origin).max()) + 2 * frame)
    return FRAME_ROUNDTRIP_ULPS * float(np.spacing(mag))


def _risk_threshold(side, E):
    """Twice the area a triangle in a square of side ``side`` needs in the frame to keep
    its orientation when every vertex moves by up to ``E``: moving the vertices changes
    det(b - a, c - a) by at most 8 E s + 8 E**2 (each edge is at most sqrt 2 s long);
    the factor 4 more covers the float evaluation of the determinant."""
    with np.errstate(over="ignore"):       # inf: every triangle checked
        return 32.0 * E * (side + E)


def cycle_columns(config: int) -> np.ndarray:
    """Columns of ``SquareMesh.vid`` around a square with midpoint configuration ``config``.

    Parameters
    ----------
    config : int
        Midpoint configuration, 0..15.

    Returns
    -------
    (4 + popcount(config),) intp
        The columns counter-clockwise from the lowest corner: the cycle of
        :func:`planar.quadtree.minlength.square_cycle`.
    """
    return np.array([c for i in range(4) for c in ((2 * i, 2 * i + 1) if (config >> i) & 1 else (2 * i,))],
                    dtype=np.intp)


def triangulate_squares(mesh: SquareMesh, rows: np.ndarray, *, risk: bool = False, tail=None):
    """Triangles of the squares ``rows`` holding at most one point (Section 2.1).

    Each square gets the minimum-length triangulation of its boundary points and its
    input point.  Squares are grouped by (midpoint configuration, interior point)
    with one counting sort and the groups are written straight into the output, in
    pieces of at most :data:`CHUNK` squares on threads (the layout does not depend
    on the chunking); squares with input points inside their sides go through the
    dynamic program.

    Parameters
    ----------
    mesh : SquareMesh
        The squares and their vertices.
    rows : (k,) int
        Rows of ``mesh``; those holding several points are skipped
        (:func:`triangulate_multi` triangulates them).
    risk : bool
        Also return the indices of the triangles whose orientation could change when
        the output maps the Steiner points back from Section 3's rotated frame (see
        :func:`planar.quadtree.repair.repair_inverted`): every other triangle has at
        least :func:`_risk_threshold` of (doubled) area in the frame.
    tail : (t, 3) int, optional
        More triangles (the multi-point squares') to append, all of them counted at risk.

    Returns
    -------
    T : (m, 3) intp
        Global vertex ids, counter-clockwise in the construction frame.
    risk : (r,) intp
        Only with ``risk=True`` (then the result is the pair ``(T, risk)``).

    References
    ----------
    Eppstein, Section 2.1 ("triangulate each square with the minimum length
    triangulation of those O(1) points"), Section 3.
    """
    rows = np.asarray(rows, dtype=np.intp)
    rows = rows[mesh.count[rows] < 2]
    odd = mesh.has_odd[rows]
    irr = rows[odd]
    reg = rows[~odd]
    order, counts, per = _group_regular(mesh, reg)
    irregular = _Irregular.of(mesh, irr)
    n_tail = 0 if tail is None else len(tail)
    T = np.empty((int((counts * per).sum()) + irregular.n_triangles + n_tail, 3), dtype=np.intp)
    job = _PieceJob(mesh, T, reg, order, per, risk, rounding_margin(mesh) if risk else 0.0,
                    mesh.st.tree.root_size * np.ldexp(1.0, -np.arange(128)))
    tasks, start = _piece_tasks(counts, per)
    flagged = [f for f in _threads.run(functools.partial(_run_piece, job), tasks) if f is not None]
    start = irregular.write(mesh, T, start, flagged)
    if n_tail:
        T[start:] = tail
        flagged.append(np.arange(start, len(T)))
        start = len(T)
    assert start == len(T)
    if not risk:
        return T
    return T, (np.concatenate(flagged) if flagged else np.zeros(0, dtype=np.intp))


def _group_regular(mesh, reg):
    """Counting sort of the squares ``reg`` by code ``config | has_point << 4``:
    ``(order, counts (32,), per (32,))``, ``per[c]`` the triangles per square of code c."""
    ip_reg = mesh.interior_pid[reg]
    code = mesh.config[reg] | ((ip_reg >= 0).astype(np.uint8) << 4)
    order = np.argsort(code, kind="stable")                   # a radix sort on uint8
    counts = np.bincount(code, minlength=32)
    pop = np.array([bin(c & 15).count("1") for c in range(32)])
    per = 4 + pop - np.where(np.arange(32) >= 16, 0, 2)       # triangles per square
    return order, counts, per


def _piece_tasks(counts, per):
    """Pieces ``(code, lo, hi, start)`` of at most :data:`CHUNK` squares of one code
    each, ``start`` the first output row of the piece; and the rows they fill."""
    bounds = np.r_[0, np.cumsum(counts)]
    tasks = []
    start = 0
    for c in np.flatnonzero(counts):
        c = int(c)
        for lo in range(int(bounds[c]), int(bounds[c + 1]), CHUNK):
            hi = min(lo + CHUNK, int(bounds[c + 1]))
            tasks.append((c, lo, hi, start))
            start += (hi - lo) * int(per[c])
    return tasks, start


@dataclass
class _PieceJob:
    """What every threaded piece of :func:`triangulate_squares` reads, and ``T``, the
    output it writes its own rows of."""

    mesh: SquareMesh
    T: np.ndarray
    reg: np.ndarray             # the squares without input points inside their sides
    order: np.ndarray           # reg sorted by code
    per: np.ndarray             # triangles per square of each code
    risk: bool
    E: float                    # rounding_margin(mesh) when risk
    side_of_level: np.ndarray   # square side at each level


def _run_piece(job: _PieceJob, task):
    """Triangulate one piece ``(code, lo, hi, start)``; returns its triangles at risk
    (output rows) or None."""
    c, lo, hi, start = task
    sel = job.reg[job.order[lo:hi]]
    G = len(sel)
    config, has_p = c & 15, c >= 16
    out = job.T[start:start + G * int(job.per[c])].reshape(G, -1, 3)
    R8 = np.take(job.mesh.vid, sel, axis=0)                     # (G, 8) global ids
    side = thr = None
    if job.risk:
        side = np.take(job.side_of_level, np.take(job.mesh.level, sel))
        thr = _risk_threshold(side, job.E)
    if not has_p:
        small = _empty_piece(out, R8, config, side, thr)
    elif len(cycle_columns(config)) == 4:
        small = _fan_piece(out, R8, job.mesh.work, job.mesh.interior_pid[sel], side, thr)
    else:
        small = _point_piece(out, R8, job.mesh.work, job.mesh.interior_pid[sel], config, side, thr, sel)
    k = out.shape[1]
    return None if small is None else (start + small[:, None] * k + np.arange(k)).ravel()


def _empty_piece(out, R8, config, side, thr):
    """Empty squares: the per-configuration table (Section 2.1).  Returns the squares
    whose triangles are at risk, or None without risk."""
    G = len(R8)
    _, local = empty_square_table(config)
    out.reshape(G, -1)[:] = R8[:, cycle_columns(config)[local].ravel()]
    if thr is None:
        return None
    # triangles of grid positions have area >= s**2 / 8 (half-side legs)
    with np.errstate(over="ignore"):    # an overflowed area is larger still
        return np.flatnonzero(~(side * side / 4 > thr))


def _fan_piece(out, R8, P, pid, side, thr):
    """Plain squares around an interior point: the 4-fan, always minimal (any other
    triangulation trades an edge ``|p c|`` for a diagonal, and ``|p c|`` is shorter
    than the diagonal for p inside); its triangles are positive since p is strictly
    inside.  Returns the squares at risk, or None without risk."""
    G = len(R8)
    o = out.reshape(G, 12)
    o[:, [0, 1, 3, 4, 6, 7, 9, 10]] = R8[:, [0, 2, 2, 4, 4, 6, 6, 0]]
    o[:, 2::3] = pid[:, None]
    if thr is None:
        return None
    # triangle i has doubled area s * (distance of p to side i)
    lo = np.take(P, R8[:, 0], axis=0)
    p = np.take(P, pid, axis=0)
    d = np.minimum(np.minimum(p[:, 0] - lo[:, 0], p[:, 1] - lo[:, 1]),
                   np.minimum(lo[:, 0] + side - p[:, 0], lo[:, 1] + side - p[:, 1]))
    with np.errstate(over="ignore"):
        return np.flatnonzero(~(side * d > thr))


def _point_piece(out, R8, P, pid, config, side, thr, sel):
    """Squares with midpoints around an interior point: the cheapest valid candidate
    (closed form, the same optimum as the dynamic program of Section 2.1's "minimum
    length triangulation").  Returns the squares at risk, or None without risk."""
    G = len(R8)
    cols = cycle_columns(config)
    m = len(cols)
    V = R8[:, cols]
    Q = np.take(P, V, axis=0)
    ip = np.take(P, pid, axis=0)
    tris, cost, margin = min_length_square_point(Q, ip, config)
    if not np.all(np.isfinite(cost)):  # pragma: no cover - a convex square always has one
        bad = sel[~np.isfinite(cost)]
        raise RuntimeError(f"internal error: no triangulation of squares {bad[:5].tolist()}")
    Vp = np.concatenate([V, pid[:, None]], axis=1)
    out[:] = np.take(Vp.ravel(), tris + ((m + 1) * np.arange(G))[:, None, None])
    if thr is None:
        return None
    # triangles at p have doubled area >= margin; the others are grid-shaped
    with np.errstate(over="ignore"):
        return np.flatnonzero(~((margin > thr) & (side * side / 4 > thr)))


@dataclass
class _Irregular:
    """Squares with input points strictly inside their sides (odd slots)."""

    rows: np.ndarray
    pres: np.ndarray | None = None          # (k, 16) slot table
    sv: np.ndarray | None = None
    m: np.ndarray | None = None             # (k,) boundary vertices per square
    n_triangles: int = 0

    @classmethod
    def of(cls, mesh, irr):
        if not len(irr):
            return cls(irr)
        pres, sv = mesh.slot_table(irr)
        m = pres.sum(axis=1)
        return cls(irr, pres, sv, m, int((m - 2 + 2 * (mesh.interior_pid[irr] >= 0)).sum()))

    def write(self, mesh, T, start, flagged):
        """The dynamic program over the 16-slot cycles, with every boundary orientation
        decided exactly, written to ``T[start:]``; all these triangles are flagged (at
        risk).  Returns the next free row."""
        if not len(self.rows):
            return start
        P = mesh.work
        ip = mesh.interior_pid[self.rows]
        key = self.m * 2 + (ip >= 0)
        for c in unique(key):
            g = np.flatnonzero(key == c)
            sel, has_p = self.rows[g], bool(c & 1)
            pres, sv = self.pres[g], self.sv[g]
            slots = np.nonzero(pres)[1].reshape(len(g), -1)                        # (G, m) in cycle order
            V = np.take_along_axis(sv, slots, axis=1)
            tris, cost = min_length_triangulations(P[V], P[ip[g]] if has_p else None,
                                                   labels=SLOT_SIDES[slots], exact_boundary=True)
            if not np.all(np.isfinite(cost)):  # pragma: no cover - a convex square always has one
                raise RuntimeError(f"internal error: no triangulation of squares {sel[:5].tolist()}")
            Vp = np.concatenate([V, ip[g][:, None]], axis=1) if has_p else V
            res = np.take_along_axis(Vp[:, None, :], tris, axis=2).reshape(-1, 3)
            T[start:start + len(res)] = res
            flagged.append(np.arange(start, start + len(res)))
            start += len(res)
        return start


def triangulate_multi(mesh: SquareMesh, rows: np.ndarray):
    """Truncated squares holding several points (Theorem 3): table triangulation of the
    empty square, then exact stellar insertion of the points (Lemma 4: any
    triangulation of the k points costs O(k s)), then (by the caller) Delaunay flips.

    Parameters
    ----------
    mesh : SquareMesh
        The squares.
    rows : (k,) int
        The rows holding several points.

    Returns
    -------
    triangles : (t, 3) int
        In the construction frame, counter-clockwise.
    triangle_row : (t,) intp
        The square of each triangle (:func:`planar.quadtree.flips.delaunay_flips`
        flips only inside one).

    References
    ----------
    Eppstein, Section 3.1, Theorem 3 and Lemma 4.
    """
    if not len(rows):
        return np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.intp)
    P = mesh.work
    tris, trow = [], []
    config = mesh.config[rows]
    for c in unique(config):
        sel = rows[config == c]
        cyc, local = empty_square_table(int(c))
        V = mesh.vid[sel][:, cycle_columns(int(c))]
        tris.append(V[:, local].reshape(-1, 3))
        trow.append(np.repeat(sel, len(local)))
    tris = np.concatenate(tris)
    trow = np.concatenate(trow)
    # the points to insert: all incidences of these squares not already grid vertices
    is_multi = np.zeros(mesh.q, dtype=bool)
    is_multi[rows] = True
    sel = is_multi[mesh.inc_row] & ((mesh.inc_slot < 0) | (mesh.inc_slot % 2 == 1))
    pid, prow, pslot = mesh.inc_pid[sel], mesh.inc_row[sel], mesh.inc_slot[sel]
    dim = np.where(pslot < 0, 2, 1)

    class _Rows:            # insert_points only needs the number of cells
        n_leaves = mesh.q

    tris, trow = insert_points(P, tris, trow, _Rows, pid, prow, dim)
    return tris, trow
