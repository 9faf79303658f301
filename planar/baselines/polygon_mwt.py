"""The exact minimum weight triangulation of a simple polygon (the O(n^3) dynamic
program of Gilbert 1979 and Klincsek 1980) and :class:`SimplePolygon`, the domain
of its result when the polygon is not convex.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ndtree._input import as_points, format_rows

from ..domain import ConvexPolygon, PolygonDomain
from ..result import PlanarTriangulation
from .common import baseline_stats, require_finite_diameter
from .grids import SegmentGrid, cell_pairs
from .predicates import ExactPredicates, segments_meet


# ----------------------------------------------------------------------------- polygons

class SimplePolygon(PolygonDomain):
    """The closed region of a simple polygon, as a :class:`ndtree.check.Domain`.

    ``contains`` and ``classify_boundary_facets`` compare every query with every edge
    (vectorised, in chunks: O(queries x edges), fine for the polygon sizes the O(n^3)
    dynamic program handles).  As in :class:`~planar.domain.ConvexPolygon`, "on the
    boundary" is judged within :data:`~planar.domain.BOUNDARY_RTOL`.

    Parameters
    ----------
    vertices : (h, 2) array_like
        A simple polygon, counter-clockwise.

    Examples
    --------
    >>> from planar.baselines import SimplePolygon
    >>> L = SimplePolygon([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]])
    >>> L.contains([[0.5, 0.5], [1.5, 1.5], [1, 1.5]]).tolist()
    [True, False, True]
    >>> round(L.volume, 6)          # area 3 in units of scale**2 = 4
    0.75
    """

    _CHUNK = 1 << 20

    def __init__(self, vertices, scale=None):
        X = self._setup(vertices, scale, "a polygon")
        Xn = np.roll(X, -1, axis=0)
        self._A, self._B = X, Xn
        T = Xn - X
        self._L = np.hypot(T[:, 0], T[:, 1])

    def _dist(self, X):
        """Signed distance to each edge's line (positive inside, ``(k, h)``) and the
        distance to each closed edge segment."""
        A, B, L = self._A, self._B, self._L
        T = B - A
        rx = X[:, None, 0] - A[None, :, 0]
        ry = X[:, None, 1] - A[None, :, 1]
        signed = (T[None, :, 0] * ry - T[None, :, 1] * rx) / L
        t = np.clip((rx * T[None, :, 0] + ry * T[None, :, 1]) / (L * L), 0.0, 1.0)
        seg = np.hypot(rx - t * T[None, :, 0], ry - t * T[None, :, 1])
        return signed, seg

    def contains(self, points):
        X = self._norm(points).reshape(-1, 2)
        out = np.zeros(len(X), dtype=bool)
        step = max(1, self._CHUNK // len(self._A))
        A, B = self._A, self._B
        for s in range(0, len(X), step):
            Y = X[s:s + step]
            _, seg = self._dist(Y)
            on = (seg <= self.tol).any(axis=1)
            # even-odd rule, ray to +x
            ya, yb = A[None, :, 1], B[None, :, 1]
            cross = (ya > Y[:, None, 1]) != (yb > Y[:, None, 1])
            with np.errstate(divide="ignore", invalid="ignore"):
                xint = A[None, :, 0] + (Y[:, None, 1] - ya) * (B[None, :, 0] - A[None, :, 0]) / (yb - ya)
            inside = (cross & (xint > Y[:, None, 0])).sum(axis=1) % 2 == 1
            out[s:s + step] = on | inside
        return out

    def classify_boundary_facets(self, facets, apex):
        F = self._norm(facets)
        Ap = self._norm(apex).reshape(-1, 2)
        on = np.zeros(len(F), dtype=bool)
        out = np.zeros(len(F), dtype=bool)
        step = max(1, self._CHUNK // len(self._A))
        for s in range(0, len(F), step):
            sl = slice(s, s + step)
            s0, d0 = self._dist(F[sl, 0])
            s1, d1 = self._dist(F[sl, 1])
            hit = (d0 <= self.tol) & (d1 <= self.tol) & (np.abs(s0) <= self.tol) & (np.abs(s1) <= self.tol)
            sa, _ = self._dist(Ap[sl])
            on[sl] = hit.any(axis=1)
            out[sl] = (hit & (sa > 0)).any(axis=1)
        return on, out

    def __repr__(self):
        return f"SimplePolygon({len(self.vertices)} vertices)"


class CheckedPolygon:
    """A checked simple polygon: vertices made counter-clockwise, with exact turn signs,
    convexity and the validity of every diagonal.

    Parameters
    ----------
    vertices : (n, 2) array_like, n >= 3
        The polygon's vertices in order, either orientation.
    what : str
        The caller's name, for messages.

    Attributes
    ----------
    input : (n, 2) ndarray
        The vertices as given (checked by ``ndtree._input.as_points``).
    perm : (n,) ndarray
        Working vertex ``w`` is input vertex ``perm[w]``; the working order is
        counter-clockwise.
    V, G : the working vertices and their :class:`ExactPredicates`.
    n : int
    turn : (n,) int8 ndarray
        Exact turn sign at each working vertex (+1 left, 0 straight, -1 reflex).
    convex : bool
        No reflex vertex.

    Raises
    ------
    ValueError
        Bad input, a diameter that overflows float64, or a polygon that is not simple.
    """

    def __init__(self, vertices, what):
        V = as_points(vertices, min_points=3, dim=2, name="vertices")
        require_finite_diameter(V, what)
        n = len(V)
        G = ExactPredicates(V)
        i0 = int(np.lexsort((V[:, 1], V[:, 0]))[0])
        s0 = G.orient1((i0 - 1) % n, i0, (i0 + 1) % n)
        if s0 == 0:
            raise ValueError(f"{what}: vertices {(i0 - 1) % n}, {i0}, {(i0 + 1) % n} fold back along one "
                             f"line: the polygon is not simple")
        perm = np.arange(n) if s0 > 0 else np.concatenate([[0], np.arange(n - 1, 0, -1)])
        self.input = V
        self.perm = perm                       # working vertex w is input vertex perm[w]
        self.V = V[perm]
        self.n = n
        self.G = G if s0 > 0 else ExactPredicates(self.V)
        G = self.G
        w = np.arange(n)
        self.turn = G.orient((w - 1) % n, w, (w + 1) % n)
        self._check_simple(what)
        self.convex = bool(np.all(self.turn >= 0))

    def _check_simple(self, what):
        n, G = self.n, self.G
        a = np.arange(n)
        b = (a + 1) % n
        grid = SegmentGrid(G.X, n)
        s, c = grid.cells(a, b)
        u, v = cell_pairs(s, c, s, c, n)
        lt = u < v
        u, v = u[lt], v[lt]
        bad = segments_meet(G, a[u], b[u], a[v], b[v])
        if bad.any():
            k = np.flatnonzero(bad)[:5]
            pairs = "; ".join(f"edge {int(self.perm[u[i]])}-{int(self.perm[b[u[i]]])} and "
                              f"edge {int(self.perm[v[i]])}-{int(self.perm[b[v[i]]])}" for i in k)
            raise ValueError(f"{what}: the polygon is not simple ({int(bad.sum())} pairs of edges "
                             f"meet away from a shared vertex: {pairs})")

    def valid_diagonals(self) -> np.ndarray:
        """``valid (n, n)`` bool, symmetric: polygon edges and the diagonals whose relative
        interior lies in the polygon's interior (so no diagonal passes through a vertex or
        runs along an edge).  Convex polygons: a chord is on the boundary exactly when all
        vertices of one of its two chains are straight (turn 0).  Otherwise: inside the
        interior angle at both ends, and meeting no edge (exact tests, pairs from a grid)."""
        n, G = self.n, self.G
        valid = np.zeros((n, n), dtype=bool)
        w = np.arange(n)
        if self.convex:
            corner = (self.turn > 0).astype(np.int64)
            C = np.concatenate([[0], np.cumsum(corner)])      # C[k] = corners among 0..k-1
            i, j = np.triu_indices(n, 2)
            inner = C[j] - C[i + 1]                           # corners strictly between i and j
            outer = C[n] - (C[j + 1] - C[i])                  # corners outside [i, j]
            ok = (inner > 0) & (outer > 0)
            valid[i[ok], j[ok]] = True
        else:
            i, j = np.triu_indices(n, 2)
            keep = ~((i == 0) & (j == n - 1))
            i, j = i[keep], j[keep]
            ok = self._in_cone(i, j) & self._in_cone(j, i)
            i, j = i[ok], j[ok]
            a = np.arange(n)
            b = (a + 1) % n
            grid = SegmentGrid(G.X, n)
            ok = np.zeros(len(i), dtype=bool)
            step = 1 << 16
            for s in range(0, len(i), step):
                ok[s + grid.survivors(G, i[s:s + step], j[s:s + step], a, b)] = True
            valid[i[ok], j[ok]] = True
        valid[w, (w + 1) % n] = True
        valid |= valid.T
        return valid

    def _in_cone(self, i, j):
        """Direction from vertex ``i`` to vertex ``j`` strictly inside the interior angle at
        ``i`` (CCW polygon: the interior turns counter-clockwise from the edge to ``i+1``
        to the edge to ``i-1``)."""
        n, G = self.n, self.G
        nx, pv = (i + 1) % n, (i - 1) % n
        t = self.turn[i]
        left_next = G.orient(i, nx, j)        # > 0: j left of i -> i+1
        right_prev = G.orient(i, j, pv)       # > 0: i-1 left of i -> j
        convex = (left_next > 0) & (right_prev > 0)
        reflex = ~((G.orient(i, pv, j) >= 0) & (G.orient(i, j, nx) >= 0))
        straight = left_next > 0
        return np.where(t > 0, convex, np.where(t < 0, reflex, straight))

    def domain(self):
        """The region as a domain: :class:`~planar.domain.ConvexPolygon` of the corners
        when convex, else :class:`SimplePolygon`."""
        if self.convex:
            return ConvexPolygon(self.input[self.perm[self.turn > 0]])
        return SimplePolygon(self.input[self.perm])


def _mwt_dp(X: np.ndarray, valid: np.ndarray):
    """The O(n^3) dynamic program (Gilbert 1979; Klincsek 1980) over the polygon
    ``X (n, 2)`` (vertex order, edge ``(0, n-1)`` closing it).

    ``W(i, j)`` is the least total length of the edges of a triangulation of the
    sub-polygon ``i, i+1, ..., j`` other than the chord ``i j``:
    ``W(i, i+1) = 0`` and ``W(i, j) = min_k W(i, k) + |ik| + W(k, j) + |kj|`` over
    ``i < k < j`` with ``i k`` and ``k j`` edges or valid diagonals.  With
    ``A(i, j) = W(i, j) + |ij|`` (infinite for invalid chords) this is a min-plus
    product ``W(i, j) = min_k A(i, k) + A(k, j)``, evaluated gap by gap; rows are stored
    skewed, ``R[i, t] = A(i, i + t)`` and ``C[j, t] = A(j - t, j)``, so that for a gap ``g``
    both operands are plain strided views ``R[:n-g, 1:g]`` and ``C[g:, g-1:0:-1]``.

    Returns ``(weight, triangles)``: the total length of all edges (perimeter included)
    and the ``n - 2`` triangles ``(i, k, j)``, ``i < k < j``.
    """
    n = len(X)
    R = np.full((n, n), np.inf)
    C = np.full((n, n), np.inf)
    K = np.zeros((n, n), dtype=np.int32)
    # lengths and validity, skewed: LS[i, t] = |X[i] X[i+t]|
    for t in range(1, n):
        D = X[t:] - X[:-t]
        L = np.hypot(D[:, 0], D[:, 1])
        ok = valid[np.arange(n - t), np.arange(t, n)]
        Lk = np.where(ok, L, np.inf)
        if t == 1:
            R[:n - 1, 1] = Lk
            C[1:, 1] = Lk
        else:
            # stash lengths of the chords of gap t in R[:, t] until the gap is reached
            R[:n - t, t] = Lk
    for g in range(2, n):
        m = n - g
        S = R[:m, 1:g] + C[g:, g - 1:0:-1]
        k = np.argmin(S, axis=1)
        W = S[np.arange(m), k]
        A = W + R[:m, g]                       # + |i, i+g| (inf when invalid)
        R[:m, g] = A
        C[g:, g] = A
        K[:m, g] = k + 1
    weight = float(R[0, n - 1])
    if not np.isfinite(weight):
        raise RuntimeError("no triangulation found: the polygon has no valid diagonals")
    tris = []
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        k = i + int(K[i, j - i])
        tris.append((i, k, j))
        if k - i >= 2:
            stack.append((i, k))
        if j - k >= 2:
            stack.append((k, j))
    return weight, np.array(tris, dtype=np.intp).reshape(-1, 3)


def mwt_polygon(vertices) -> PlanarTriangulation:
    """Exact minimum weight triangulation of a simple polygon (no Steiner points).

    The O(n^3) dynamic program of Gilbert (1979) and Klincsek (1980), see
    :func:`_mwt_dp`; its inner minimisation over ``k`` is vectorised.  A diagonal is
    valid when its relative interior lies in the polygon's interior -- decided
    exactly, so diagonals through a vertex or along collinear edges are excluded, and
    with them every zero-area triangle (a triangle whose three sides are edges or
    valid diagonals has positive area).

    Parameters
    ----------
    vertices : (n, 2) array_like, n >= 3
        The polygon's vertices in order, either orientation; a simple polygon
        (edges meet only at shared vertices, consecutive collinear vertices allowed).
        Not modified.

    Returns
    -------
    PlanarTriangulation
        ``points`` the vertices as given, ``triangles (n - 2, 3)`` CCW; ``domain``
        :class:`~planar.domain.ConvexPolygon` (of the corners) for convex polygons,
        else :class:`SimplePolygon`; ``stats`` with ``variant="mwt_polygon"``, ``n``,
        ``steiner=0``, ``time``, ``weight`` (total length of all edges, perimeter
        included) and ``convex``.

    Raises
    ------
    ValueError
        Bad input, or a polygon that is not simple (naming two edges that meet).
    RuntimeError
        No valid triangulation was found (an internal error: every simple polygon has
        one).

    References
    ----------
    P. D. Gilbert, "New results in planar triangulations", Report R-850, Coordinated
    Science Laboratory, University of Illinois (1979).  G. T. Klincsek, "Minimal
    triangulations of polygonal domains", Annals of Discrete Mathematics 9 (1980).

    Examples
    --------
    >>> import numpy as np
    >>> from planar.baselines import mwt_polygon
    >>> hexagon = np.stack([np.cos(np.arange(6) * np.pi / 3), np.sin(np.arange(6) * np.pi / 3)], 1)
    >>> tri = mwt_polygon(hexagon)
    >>> len(tri.triangles), round(tri.stats["weight"], 6)     # 6 sides + 3 short diagonals
    (4, 11.196152)
    >>> mwt_polygon([[0, 0], [1, 0], [2, 0], [1, 1]]).triangles.tolist()   # (0, 2) is not a diagonal
    [[0, 1, 3], [1, 2, 3]]
    >>> mwt_polygon([[0, 0], [1, 1], [1, 0], [0, 1]])
    Traceback (most recent call last):
    ...
    ValueError: mwt_polygon: the polygon is not simple (1 pairs of edges meet away from a shared vertex: edge 0-1 and edge 2-3)
    """
    t0 = time.perf_counter()
    poly = CheckedPolygon(vertices, "mwt_polygon")
    valid = poly.valid_diagonals()
    w, T = _mwt_dp(poly.G.X, valid)
    T = poly.perm[T]
    P = poly.input
    T = ccw_triangles(P, T)
    weight = math.ldexp(w, poly.G.exp)
    stats = baseline_stats("mwt_polygon", poly.n, t0, weight=weight, convex=poly.convex)
    return PlanarTriangulation(P, T, poly.n, variant="mwt_polygon", stats=stats, domain=poly.domain())


def ccw_triangles(P, T):
    """The triangles ``T`` with every clockwise one reversed (exact orientation).

    Parameters
    ----------
    P : (n, 2) ndarray
        The points.
    T : (m, 3) int ndarray
        Triangles of positive area, either orientation.  Not modified.

    Returns
    -------
    (m, 3) ndarray
        ``T`` with the rows of negative orientation reordered ``(0, 2, 1)``.

    Raises
    ------
    RuntimeError
        A triangle has zero area (an internal error of the caller).
    """
    G = ExactPredicates(P)
    s = G.orient(T[:, 0], T[:, 1], T[:, 2])
    if np.any(s == 0):
        raise RuntimeError(f"zero-area triangles in rows {format_rows(np.flatnonzero(s == 0))}")
    T = T.copy()
    T[s < 0] = T[s < 0][:, [0, 2, 1]]
    return T
