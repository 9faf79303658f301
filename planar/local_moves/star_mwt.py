"""Minimum weight re-triangulation of the polygons left by vertex removals.

Removing a Steiner vertex ``v`` from a planar triangulation leaves a hole bounded by
the link of ``v`` (its neighbours in counter-clockwise order); the removal move of the
post-optimisation re-triangulates that polygon by the triangulation whose diagonals
have the least total length, optionally with every angle of every triangle within
bounds so that an angle guarantee of the mesh survives the move.  Section 6 of the
paper (Eppstein, "Approximating the Minimum Weight Steiner Triangulation") suggests
"removing Steiner points that do not contribute to decreased length" and other local
optimisations; this module is the exact step that makes such a move safe.

The optimum over the triangulations of a simple polygon is the interval dynamic
program of Gilbert (1979) and Klincsek (1980); here it runs for many polygons with
the same number of vertices at once: every step of the program acts on all stars of a
batch together, so the Python loops only run over the polygon size ``k``.

Which diagonals and triangles may be used is decided with the exact orientation
predicate :func:`ndtree.predicates.orient2d`, so a diagonal through a vertex, along a
straight run of the boundary or outside a reflex corner is never used and every
triangle returned has strictly positive orientation.
"""
from __future__ import annotations

import functools

import numpy as np

from ndtree.predicates import orient2d

from ..result import triangle_angles

__all__ = ["polygon_mwt_batch", "polygon_mwt", "valid_diagonals"]

# stars per chunk: about this many entries of the (k, k, k) orientation table per chunk
_TABLE_BUDGET = 1 << 22


# ----------------------------------------------------------------------------- index tables

@functools.lru_cache(maxsize=None)
def _triples(k):
    """The triples ``a < b < c`` of ``range(k)`` as index arrays ``(a, b, c)`` of length
    ``C(k, 3)``, and ``col (k, k, k)``: ``col[a, b, c]`` the position of the triple."""
    a, b, c = (np.array(v, dtype=np.intp) for v in zip(*[(a, b, c) for a in range(k)
                                                           for b in range(a + 1, k)
                                                           for c in range(b + 1, k)]))
    col = np.full((k, k, k), -1, dtype=np.intp)
    col[a, b, c] = np.arange(len(a))
    return a, b, c, col


@functools.lru_cache(maxsize=None)
def _diagonals(k):
    """The candidate diagonals ``(i, j)``, ``i < j`` not adjacent around the polygon, and
    for each the ``k - 4`` sides ``(s, s + 1 mod k)`` incident to neither end: arrays
    ``i, j (p,)`` and ``s (p, k - 4)``."""
    pairs = [(i, j) for i in range(k) for j in range(i + 2, k) if not (i == 0 and j == k - 1)]
    if not pairs:
        return np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros((0, max(k - 4, 0)), np.intp)
    i, j = (np.array(v, dtype=np.intp) for v in zip(*pairs))
    sides = [[s for s in range(k) if not {s, (s + 1) % k} & {a, b}] for a, b in pairs]
    return i, j, np.array(sides, dtype=np.intp).reshape(len(pairs), k - 4)


# ----------------------------------------------------------------------------- input

def _check_input(points, polygons, angles, max_size):
    """The validated inputs ``(P (N, 2) float64, Q (S, k) intp, bounds or None)``."""
    if isinstance(max_size, (bool, np.bool_)) or not isinstance(max_size, (int, np.integer)) or max_size < 3:
        raise ValueError(f"max_size must be an integer >= 3, got {max_size!r}")
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2), got {P.shape}")
    Q = np.asarray(polygons)
    if Q.ndim != 2:
        raise ValueError(f"polygons must have shape (S, k), got {Q.shape}")
    if Q.size and Q.dtype.kind not in "iu":
        raise ValueError(f"polygons must hold integer vertex ids, got dtype {Q.dtype}")
    k = Q.shape[1]
    if k < 3:
        raise ValueError(f"polygons need at least 3 vertices, got k = {k}")
    if k > max_size:
        raise ValueError(f"polygons of {k} vertices exceed max_size = {max_size}")
    Q = Q.astype(np.intp)
    bad = np.flatnonzero(((Q < 0) | (Q >= len(P))).any(axis=1))
    if bad.size:
        raise ValueError(f"polygons: vertex ids out of range [0, {len(P)}) in rows {bad[:5].tolist()}")
    bad = np.flatnonzero(~np.isfinite(P[Q]).all(axis=(1, 2)))
    if bad.size:
        raise ValueError(f"polygons: non-finite coordinates in rows {bad[:5].tolist()}")
    bounds = None
    if angles is not None:
        try:
            lo, hi = (float(x) for x in angles)
        except (TypeError, ValueError):
            raise ValueError(f"angles must be None or a pair (lo, hi) of degrees, got {angles!r}") from None
        if not (0.0 <= lo <= hi <= 180.0):
            raise ValueError(f"angles must satisfy 0 <= lo <= hi <= 180, got ({lo}, {hi})")
        bounds = (lo, hi)
    return P, Q, bounds


# ----------------------------------------------------------------------------- geometry

def _orientations(X):
    """Exact orientations of every vertex triple of every star ``X (S, k, 2)``.

    Returns ``(o3 (S, C(k, 3)) int8`` for the triples ``a < b < c`` of :func:`_triples`,
    ``O (S, k**3) int8)`` the full antisymmetric table, ``O[:, (a k + b) k + c]`` the
    sign of ``orient2d(X[a], X[b], X[c])`` (0 where two indices coincide).  Each
    distinct triple is evaluated once.
    """
    S, k = X.shape[:2]
    a, b, c, _ = _triples(k)
    o3 = orient2d(X[:, a], X[:, b], X[:, c]).astype(np.int8)
    O = np.zeros((S, k ** 3), dtype=np.int8)
    for (p, q, r), sign in (((a, b, c), 1), ((b, c, a), 1), ((c, a, b), 1),
                            ((a, c, b), -1), ((c, b, a), -1), ((b, a, c), -1)):
        O[:, (p * k + q) * k + r] = o3 if sign > 0 else -o3
    return o3, O


def _in_angle(O, k, i, j):
    """Whether vertex ``j`` lies strictly inside the interior angle at vertex ``i``,
    ``(S, p)`` bool for index arrays ``i, j (p,)``.

    The polygon is counter-clockwise, so the interior angle at ``i`` turns
    counter-clockwise from the side towards ``n = i + 1`` to the side towards
    ``q = i - 1``.  At a convex or straight vertex (``orient(q, i, n) >= 0``) the
    direction to ``j`` must be strictly left of ``i -> n`` and strictly right of
    ``i -> q``; at a reflex vertex it must avoid the closed (convex) exterior angle.
    """
    def at(x, y, z):
        return O[:, (x * k + y) * k + z]

    q, n = (i - 1) % k, (i + 1) % k
    turn = at(q, i, n)
    convex = (at(i, n, j) > 0) & (at(i, j, q) > 0)
    reflex = ~((at(i, q, j) >= 0) & (at(i, j, n) >= 0))
    return np.where(turn >= 0, convex, reflex)


def _meets_sides(X, O, k, i, j, s):
    """Whether the open segment of each candidate diagonal ``(i, j)`` meets one of its
    non-incident sides ``(s, s + 1)``, ``(S, p)`` bool (touching counts: a polygon
    vertex on the open segment rejects it).

    With ``o1, o2`` the sides of the side's ends against the line ``i j`` and ``o3, o4``
    those of ``i, j`` against the side's line: a proper crossing has ``o1 o2 < 0`` and
    ``o3 o4 < 0``; otherwise the two can only meet where a side end is on the line
    ``i j`` (``o1 = 0`` or ``o2 = 0``), decided by exact coordinate comparisons along
    the line (along x unless ``i j`` is vertical).
    """
    t = (s + 1) % k
    I, J = i[:, None], j[:, None]
    o1 = O[:, (I * k + J) * k + s]
    o2 = O[:, (I * k + J) * k + t]
    o3 = O[:, (s * k + t) * k + I]
    o4 = O[:, (s * k + t) * k + J]
    meet = ((o1 * o2) < 0) & ((o3 * o4) < 0)
    r, p, m = np.nonzero((o1 == 0) | (o2 == 0))
    if r.size:
        xi, xj = X[r, i[p]], X[r, j[p]]
        xa, xb = X[r, s[p, m]], X[r, t[p, m]]
        axis = np.where(xi[:, 0] != xj[:, 0], 0, 1)
        e = np.arange(len(r))
        ui, uj, ua, ub = xi[e, axis], xj[e, axis], xa[e, axis], xb[e, axis]
        lo, hi = np.minimum(ui, uj), np.maximum(ui, uj)
        z1, z2 = o1[r, p, m] == 0, o2[r, p, m] == 0
        touch = (z1 & (lo < ua) & (ua < hi)) | (z2 & (lo < ub) & (ub < hi))
        cover = z1 & z2 & (lo < hi) & (np.minimum(ua, ub) <= lo) & (hi <= np.maximum(ua, ub))
        meet[r, p, m] |= touch | cover
    return meet.any(axis=2)


def _valid_chords(X, O):
    """``valid (S, k, k)`` bool, symmetric: the sides, and the diagonals whose open
    segment lies in the polygon's interior -- strictly inside the interior angle at both
    ends and meeting no side incident to neither end.  For a simple polygon the two
    together put the whole open segment in the interior: it starts inside and never
    meets the boundary."""
    S, k = X.shape[:2]
    valid = np.zeros((S, k, k), dtype=bool)
    w = np.arange(k)
    valid[:, w, (w + 1) % k] = True
    i, j, s = _diagonals(k)
    if i.size:
        ok = _in_angle(O, k, i, j) & _in_angle(O, k, j, i)
        if k > 4:
            ok &= ~_meets_sides(X, O, k, i, j, s)
        valid[:, i, j] = ok
    valid |= valid.transpose(0, 2, 1)
    return valid


def _allowed_triangles(X, o3, valid, bounds):
    """``(S, C(k, 3))`` bool: triangle ``(a, b, c)``, ``a < b < c``, may be used --
    strictly positively oriented, its three sides sides or valid diagonals, and with
    ``bounds = (lo, hi)`` every angle (by :func:`planar.result.triangle_angles`) in
    ``[lo, hi]``."""
    S, k = X.shape[:2]
    a, b, c, _ = _triples(k)
    ok = (o3 > 0) & valid[:, a, b] & valid[:, b, c] & valid[:, a, c]
    if bounds is not None:
        r, col = np.nonzero(ok)
        if r.size:
            local = np.stack([a[col], b[col], c[col]], axis=1) + (r * k)[:, None]
            ang = triangle_angles(X.reshape(-1, 2), local)
            ok[r, col] = ((ang >= bounds[0]) & (ang <= bounds[1])).all(axis=1)
    return ok


# ----------------------------------------------------------------------------- dynamic program

def _interval_dp(L, allowed):
    """The interval dynamic program, for all stars at once.

    ``W(i, j)`` is the least total length of the diagonals strictly inside the
    sub-polygon ``i, i + 1, ..., j`` (``W(i, i + 1) = 0``); with ``A(i, j) = W(i, j) +
    |X_i X_j|`` for a diagonal and ``A(i, i + 1) = 0`` for a side,
    ``W(i, j) = min_m A(i, m) + A(m, j)`` over the apexes ``i < m < j`` whose triangle
    ``(i, m, j)`` is allowed (infinite when none is); ``L (S, k, k)`` holds the
    lengths, ``allowed (S, C(k, 3))`` the triangles of :func:`_allowed_triangles`.  Gap by gap, all intervals of one
    gap together; ties go to the smallest ``m`` (``argmin`` takes the first).

    Returns ``cost (S,)`` = ``W(0, k - 1)`` (the side ``0, k - 1`` is not counted) and
    ``apex (S, k, k) intp``, the chosen ``m`` of every interval.
    """
    S, k = L.shape[:2]
    _, _, _, col = _triples(k)
    A = np.full((S, k, k), np.inf)
    w = np.arange(k - 1)
    A[:, w, w + 1] = 0.0
    apex = np.zeros((S, k, k), dtype=np.intp)
    cost = np.full(S, np.inf)
    for g in range(2, k):
        i = np.arange(k - g)[:, None]                    # (k - g, 1)
        m = i + np.arange(1, g)[None, :]                 # (k - g, g - 1)
        j = i + g
        cand = A[:, i, m] + A[:, m, j]                   # (S, k - g, g - 1)
        cand = np.where(allowed[:, col[i, m, j]], cand, np.inf)
        best = np.argmin(cand, axis=2)
        W = np.take_along_axis(cand, best[..., None], axis=2)[..., 0]
        apex[:, i[:, 0], j[:, 0]] = i[:, 0] + 1 + best
        if g == k - 1:
            cost = W[:, 0]
        else:
            A[:, i[:, 0], j[:, 0]] = W + L[:, i[:, 0], j[:, 0]]
    return cost, apex


def _unfold(apex, k):
    """The triangles ``(i, m, j)`` (local indices, ``i < m < j``) of the tree of intervals
    chosen by :func:`_interval_dp`, ``(S, k - 2, 3)``: a stack of intervals per star,
    one interval popped per step for all stars together (every star has ``k - 2``)."""
    S = apex.shape[0]
    r = np.arange(S)
    si = np.zeros((S, k), dtype=np.intp)
    sj = np.zeros((S, k), dtype=np.intp)
    sj[:, 0] = k - 1
    top = np.ones(S, dtype=np.intp)
    out = np.empty((S, k - 2, 3), dtype=np.intp)
    for t in range(k - 2):
        top -= 1
        i, j = si[r, top], sj[r, top]
        m = apex[r, i, j]
        out[:, t] = np.stack([i, m, j], axis=1)
        si[r, top], sj[r, top] = i, m
        top += m - i >= 2
        si[r, top], sj[r, top] = m, j
        top += j - m >= 2
    return out


def _solve(X, L, bounds):
    """Cost ``(S,)`` and local triangles ``(S, k - 2, 3)`` of one chunk of stars ``X``
    with pairwise lengths ``L (S, k, k)``."""
    k = X.shape[1]
    o3, O = _orientations(X)
    valid = _valid_chords(X, O)
    allowed = _allowed_triangles(X, o3, valid, bounds)
    cost, apex = _interval_dp(L, allowed)
    return cost, _unfold(apex, k)


# ----------------------------------------------------------------------------- public

def polygon_mwt_batch(points, polygons, *, angles=None, max_size=16):
    """Minimum weight triangulations of many simple polygons with ``k`` vertices each.

    The re-triangulation step of a vertex removal (paper, Section 6: local
    optimisation by removing Steiner points): the best triangulation of each polygon
    is the one whose diagonals have the least total length, found by the interval
    dynamic program of Gilbert and Klincsek, vectorised over the stars.  A diagonal
    ``(i, j)`` may be used only when it lies strictly inside the polygon: ``j`` strictly
    inside the interior angle at ``i`` and ``i`` inside that at ``j`` (a straight angle
    counts as convex), and its open segment meets no side incident to neither end
    (touching counts, so a diagonal through a vertex is refused).  Every triangle used
    has strictly positive exact orientation (:func:`ndtree.predicates.orient2d`),
    and with ``angles = (lo, hi)`` all its angles, as measured by
    :func:`planar.result.triangle_angles`, lie in ``[lo, hi]`` -- the guarantee an
    angle-bounded mesh must keep through the move.

    Parameters
    ----------
    points : (N, 2) float64
        The vertex coordinates (those used must be finite).  Not modified.
    polygons : (S, k) intp
        Vertex ids into ``points``; each row a simple polygon in counter-clockwise
        order (non-convex allowed, consecutive vertices may be exactly collinear),
        ``3 <= k <= max_size``.  Not modified.  Rows that are not simple or not
        counter-clockwise get no guarantee beyond the rules above (a clockwise row is
        infeasible).
    angles : None or (lo, hi)
        Angle bounds in degrees, ``0 <= lo <= hi <= 180``; ``None`` for none.
    max_size : int
        The largest ``k`` accepted (the work per star grows as ``k**3``).

    Returns
    -------
    cost : (S,) float64
        The total length (``np.hypot`` of the coordinate differences) of the diagonals
        of the best triangulation, sides not counted; ``+inf`` where infeasible.
    triangles : (S, k - 2, 3) intp
        Global vertex ids, each row counter-clockwise; ``-1`` on infeasible rows.
        Among equal costs the apex with the smallest position wins, interval by
        interval, so the output is deterministic.
    feasible : (S,) bool
        Whether a triangulation obeying the rules exists (always, without angle
        bounds, for a simple counter-clockwise polygon).

    Raises
    ------
    ValueError
        Wrong shapes or dtypes, ``k < 3`` or ``k > max_size``, ids out of range,
        non-finite coordinates, bad angle bounds, or a star so large that its lengths
        overflow float64.

    References
    ----------
    P. D. Gilbert, "New results in planar triangulations", Report R-850, Coordinated
    Science Laboratory, University of Illinois (1979).  G. T. Klincsek, "Minimal
    triangulations of polygonal domains", Annals of Discrete Mathematics 9 (1980).
    D. Eppstein, "Approximating the minimum weight Steiner triangulation", Section 6.

    Examples
    --------
    >>> import numpy as np
    >>> from planar.local_moves.star_mwt import polygon_mwt_batch
    >>> P = np.array([[0, 0], [2, 0], [2, 1], [0, 1]], dtype=float)
    >>> cost, tris, ok = polygon_mwt_batch(P, [[0, 1, 2, 3]])
    >>> round(float(cost[0]), 6), tris[0].tolist(), ok.tolist()
    (2.236068, [[0, 1, 3], [1, 2, 3]], [True])
    """
    P, Q, bounds = _check_input(points, polygons, angles, max_size)
    S, k = Q.shape
    cost = np.full(S, np.inf)
    tris = np.full((S, k - 2, 3), -1, dtype=np.intp)
    step = max(1, _TABLE_BUDGET // k ** 3)
    for lo in range(0, S, step):
        Qc = Q[lo:lo + step]
        X = P[Qc]
        with np.errstate(over="ignore", invalid="ignore"):
            D = X[:, None, :, :] - X[:, :, None, :]
            L = np.hypot(D[..., 0], D[..., 1])           # L[:, i, j] = |X_i X_j|
            bad = np.flatnonzero(~np.isfinite(L.sum(axis=(1, 2))))
        if bad.size:
            raise ValueError(f"polygons: the lengths of rows {(lo + bad[:5]).tolist()} overflow float64")
        c, T = _solve(X, L, bounds)
        cost[lo:lo + step] = c
        tris[lo:lo + step] = np.take_along_axis(Qc, T.reshape(len(Qc), -1), axis=1).reshape(T.shape)
    feasible = np.isfinite(cost)
    tris[~feasible] = -1
    return cost, tris, feasible


def valid_diagonals(points, polygons, *, max_size=16):
    """The diagonals :func:`polygon_mwt_batch` may use, for every polygon of a batch.

    Diagonal ``(i, j)`` (vertices not adjacent around the polygon) is valid when ``j``
    lies strictly inside the interior angle at ``i`` (the angle turning
    counter-clockwise from the side to ``i + 1`` to the side to ``i - 1``; a straight
    angle counts as convex) and ``i`` strictly inside that at ``j``, and its open
    segment meets no side incident to neither end (touching counts).  For a simple
    counter-clockwise polygon this is exactly "the open segment lies in the polygon's
    interior"; every decision is an exact :func:`ndtree.predicates.orient2d` sign or an
    exact coordinate comparison.

    Parameters
    ----------
    points : (N, 2) float64
        The vertex coordinates.  Not modified.
    polygons : (S, k) intp
        Vertex ids, one polygon per row, ``3 <= k <= max_size``.  Not modified.
    max_size : int
        The largest ``k`` accepted.

    Returns
    -------
    (S, k, k) bool
        Symmetric; ``True`` at the valid diagonals, ``False`` on the diagonal of the
        matrix and at the polygon's sides.

    Raises
    ------
    ValueError
        As :func:`polygon_mwt_batch`.
    """
    P, Q, _ = _check_input(points, polygons, None, max_size)
    S, k = Q.shape
    out = np.zeros((S, k, k), dtype=bool)
    w = np.arange(k)
    step = max(1, _TABLE_BUDGET // k ** 3)
    for lo in range(0, S, step):
        X = P[Q[lo:lo + step]]
        valid = _valid_chords(X, _orientations(X)[1])
        valid[:, w, (w + 1) % k] = False
        valid[:, (w + 1) % k, w] = False
        out[lo:lo + step] = valid
    return out


def polygon_mwt(points, polygons, *, angles=None, max_size=16):
    """Minimum weight triangulations of polygons of mixed sizes.

    Groups the rows by size and runs :func:`polygon_mwt_batch` once per size; the
    rules and the result of each row are those of the batch function.

    Parameters
    ----------
    points : (N, 2) float64
        The vertex coordinates.  Not modified.
    polygons : sequence of 1-D int arrays, or a 1-D object array of them
        One simple counter-clockwise polygon per row, as vertex ids into ``points``,
        each with ``3 <= k_s <= max_size`` vertices.  Not modified.
    angles : None or (lo, hi)
        Angle bounds in degrees, as in :func:`polygon_mwt_batch`.
    max_size : int
        The largest row size accepted.

    Returns
    -------
    cost : (S,) float64
        Total diagonal length of each best triangulation; ``+inf`` where infeasible.
    triangles : list of (k_s - 2, 3) intp arrays or None
        Global vertex ids, counter-clockwise; ``None`` for an infeasible row.
    feasible : (S,) bool
        Whether each row has a triangulation obeying the rules.

    Raises
    ------
    ValueError
        A row that is not a 1-D integer array, a size outside ``[3, max_size]``, or any
        problem :func:`polygon_mwt_batch` refuses.

    Examples
    --------
    >>> import numpy as np
    >>> from planar.local_moves.star_mwt import polygon_mwt
    >>> P = np.array([[0, 0], [2, 0], [2, 1], [0, 1], [1, -1]], dtype=float)
    >>> cost, tris, ok = polygon_mwt(P, [[0, 1, 2], [0, 4, 1, 2, 3]])
    >>> [t.tolist() for t in tris]
    [[[0, 1, 2]], [[0, 1, 3], [1, 2, 3], [0, 4, 1]]]
    """
    if isinstance(polygons, np.ndarray) and polygons.ndim == 0:
        raise ValueError("polygons must be a sequence of 1-D integer arrays")
    rows = list(polygons)
    arrs = []
    for n, row in enumerate(rows):
        a = np.asarray(row)
        if a.ndim != 1 or (a.size and a.dtype.kind not in "iu"):
            raise ValueError(f"polygons row {n} is not a 1-D integer array (shape {a.shape}, dtype {a.dtype})")
        if not 3 <= len(a) <= max_size:
            raise ValueError(f"polygons row {n} has {len(a)} vertices, outside [3, max_size = {max_size}]")
        arrs.append(a.astype(np.intp))
    sizes = np.array([len(a) for a in arrs], dtype=np.intp)
    cost = np.full(len(arrs), np.inf)
    feasible = np.zeros(len(arrs), dtype=bool)
    tris = [None] * len(arrs)
    for k in np.unique(sizes):
        idx = np.flatnonzero(sizes == k)
        c, T, ok = polygon_mwt_batch(points, np.stack([arrs[n] for n in idx]), angles=angles,
                                     max_size=max_size)
        cost[idx] = c
        feasible[idx] = ok
        for n, t, f in zip(idx, T, ok):
            if f:
                tris[n] = t
    return cost, tris, feasible
