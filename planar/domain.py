"""Convex polygonal domains for :func:`ndtree.check`: the convex hull (Section 2.1's
clipped quadtree covers exactly the hull), the aligned root row (Section 3, Fig. 4,
a rectangle in rotated coordinates) and convex input polygons (Theorem 9).

Boundary vertices such as the hull's crossings with quadtree lines (Section 2.1)
are computed by interpolation, so they lie on the boundary only up to rounding;
membership and "lies on an edge" are therefore judged within
:data:`BOUNDARY_RTOL` of the domain's coordinate magnitude.  Topology inside the
triangulation is still decided exactly by the validator.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np

from ndtree._check_exact import simplex_signs
from ndtree.check import Domain

__all__ = ["ConvexPolygon", "PolygonDomain", "BOUNDARY_RTOL", "convex_hull_ccw", "hull_candidates"]

#: Relative distance (to max(|coordinates|, extent)) within which a point counts as on
#: the boundary: interpolated crossings carry a few ulps of error, rotated coordinates
#: (Section 3's aligned frame, mapped back) a few more; 1e-11 leaves ample room while
#: staying far below the size of any leaf float64 can resolve.
BOUNDARY_RTOL = 1e-11


def convex_hull_ccw(points: np.ndarray) -> np.ndarray:
    """Indices of the strict convex hull vertices, counter-clockwise.

    The hull starts at the lexicographically smallest point (Andrew's monotone
    chain; collinear boundary points are not hull vertices).  Turns are decided
    exactly: a float cross product with an error bound, and rational arithmetic
    where the bound cannot decide, so the hull is that of the float64 points
    themselves.

    Parameters
    ----------
    points : (n, 2) array_like of float64
        Finite points; not modified.

    Returns
    -------
    (h,) intp
        Row indices into ``points``.  For fewer than three points, all of them in
        lexicographic order; for collinear points, the two ends.

    Examples
    --------
    >>> convex_hull_ccw([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5], [0.5, 0.0]]).tolist()
    [1, 0, 3, 2]
    """
    P = np.asarray(points, dtype=np.float64)
    order = np.lexsort((P[:, 1], P[:, 0]))
    if len(order) < 3:
        return order.copy()
    S = _below_overflow(P)                            # for the float filters only
    cand = hull_candidates(S, order)
    c = S[cand].mean(axis=0)
    mag = float(np.abs(S[cand] - c).max()) or 1.0
    Q = np.ldexp(S - c, -int(np.frexp(mag)[1]))      # exact power-of-two scaling: |Q| <= 1
    bound = 16 * np.finfo(float).eps
    X, Y = Q[:, 0].tolist(), Q[:, 1].tolist()
    PX, PY = P[:, 0].tolist(), P[:, 1].tolist()      # the exact fallback: the input itself

    def left_turn(i, j, k):
        cr = (X[j] - X[i]) * (Y[k] - Y[i]) - (Y[j] - Y[i]) * (X[k] - X[i])
        if cr > bound:
            return True
        if cr < -bound:
            return False
        ax, ay = Fraction(PX[i]), Fraction(PY[i])
        return (Fraction(PX[j]) - ax) * (Fraction(PY[k]) - ay) - (Fraction(PY[j]) - ay) * (Fraction(PX[k]) - ax) > 0

    def chain(idx):
        out = []
        for i in idx:
            while len(out) >= 2 and not left_turn(out[-2], out[-1], i):
                out.pop()
            out.append(i)
        return out

    cand = cand.tolist()
    lower = chain(cand)
    upper = chain(cand[::-1])
    return np.array(lower[:-1] + upper[:-1], dtype=np.intp)


def _below_overflow(P):
    """``P``, or near the top of the float64 range ``P`` scaled by the power of two that
    brings its largest magnitude into [1/8, 1/4), so that centres and differences
    cannot overflow.  The scale can push the smallest coordinates below the normal
    range; the bits lost are far under the float filters' bounds, and the exact
    fallbacks read the unscaled input."""
    big = float(np.abs(P).max())
    if not big > 2.0 ** 1000:
        return P
    return np.ldexp(P, -int(np.frexp(big)[1]) - 2)


def hull_candidates(P, order):
    """Points of ``order`` not clearly inside the polygon of the extreme points in
    x, y, x+y and x-y (Akl-Toussaint prefilter), still in lexicographic order.

    A point is dropped only when the float cross product puts it inside every edge
    by more than its rounding error, so no hull vertex is ever dropped; the exact
    chain of :func:`convex_hull_ccw` decides the rest.

    Parameters
    ----------
    P : (n, 2) float64
        The points (scaled below overflow, see :func:`convex_hull_ccw`).
    order : (k,) int
        Row indices into ``P``, lexicographically sorted.

    Returns
    -------
    (k',) int
        The entries of ``order`` that may be hull vertices, in the same order.
    """
    ext = np.unique(np.array([np.argmin(P[:, 0]), np.argmin(P[:, 0] + P[:, 1]), np.argmin(P[:, 1]),
                              np.argmax(P[:, 0] - P[:, 1]), np.argmax(P[:, 0]),
                              np.argmax(P[:, 0] + P[:, 1]), np.argmax(P[:, 1]),
                              np.argmin(P[:, 0] - P[:, 1])]))
    if len(ext) < 3:
        return order
    c = P[ext].mean(axis=0)
    ang = np.arctan2(P[ext, 1] - c[1], P[ext, 0] - c[0])
    poly = ext[np.argsort(ang)]
    mag = float(np.abs(P - c).max()) or 1.0
    Q = np.ldexp(P - c, -int(np.frexp(mag)[1]))      # centred and scaled to |Q| <= 1
    margin = 64 * np.finfo(float).eps
    inside = np.ones(len(P), dtype=bool)
    for a, b in zip(poly, np.roll(poly, -1)):
        cross = (Q[b, 0] - Q[a, 0]) * (Q[:, 1] - Q[a, 1]) - (Q[b, 1] - Q[a, 1]) * (Q[:, 0] - Q[a, 0])
        inside &= cross > margin
    return order[~inside[order]]


def _edge_vectors(V, scale):
    """``(V[i + 1] - V[i]) / scale`` for the polygon ``V (h, 2)``, each within an ulp
    of its own length.  Differences of the normalised vertices would carry the
    normalisation's rounding (an ulp of the coordinates), which for an edge a few ulps
    long is the whole vector, pointing anywhere; the raw difference of close floats is
    exact (Sterbenz), taken here at an exact power-of-two scale so it cannot overflow."""
    big = float(np.abs(V).max())
    k = int(np.frexp(big)[1]) if big > 0 else 0
    Vs = np.ldexp(V, -k)
    D = np.roll(Vs, -1, axis=0) - Vs
    return D * (np.ldexp(1.0, k) / scale) if k < 1000 else np.ldexp(D / scale, k)


def _exact_area2(V, origin, scale):
    """Twice the signed area of the polygon ``(V - origin) / scale``, computed exactly
    (rationals) and rounded once: for a nearly flat polygon (a hull vertex 1e-17 off the
    line of its neighbours) the float shoelace sum is all rounding, and its sign says
    nothing."""
    from fractions import Fraction
    Q = [(Fraction(float(x)) - Fraction(float(origin[0])), Fraction(float(y)) - Fraction(float(origin[1])))
         for x, y in V]
    total = sum(Q[i - 1][0] * Q[i][1] - Q[i - 1][1] * Q[i][0] for i in range(len(Q)))
    return float(total / (Fraction(float(scale)) ** 2))


class PolygonDomain(Domain):
    """What every polygonal domain shares: counter-clockwise ``vertices (h, 2)``, the
    normalised frame, area, perimeter and the boundary tolerance
    (:data:`BOUNDARY_RTOL` of the coordinates' magnitude, in normalised units)."""

    def _setup(self, vertices, scale, what):
        V = np.array(vertices, dtype=np.float64).reshape(-1, 2)
        if len(V) < 3:
            raise ValueError(f"{what} needs at least 3 vertices, got {len(V)}")
        self.vertices = V
        self.dim = 2
        self.origin = V.min(axis=0)
        with np.errstate(over="ignore", invalid="ignore"):   # inf, nan: refused below
            ext = float(np.ptp(V, axis=0).max())
            self.scale = float(scale) if scale else (ext if ext > 0 else 1.0)
            X = (V - self.origin) / self.scale
        if not (np.isfinite(ext) and np.isfinite(X).all()):
            raise ValueError(f"{what}: its extent {ext!r} has no float64 value at the scale "
                             f"{self.scale!r}; scale the vertices by a power of two (exact)")
        Xn = np.roll(X, -1, axis=0)
        terms = X[:, 0] * Xn[:, 1] - X[:, 1] * Xn[:, 0]
        area2 = float(np.sum(terms))
        if not area2 > 4 * len(X) * np.finfo(np.float64).eps * float(np.sum(np.abs(terms))):
            area2 = _exact_area2(V, self.origin, self.scale)   # nearly flat: rounding decides
        if not area2 > 0:
            raise ValueError("polygon vertices must be counter-clockwise with positive area")
        self.volume = area2 / 2
        self.boundary_measure = float(np.sum(np.hypot(*(Xn - X).T)))
        self.tol = BOUNDARY_RTOL * max(float(np.abs(V).max()), ext) / self.scale
        return X

    def _norm(self, points):
        return (np.asarray(points, dtype=np.float64) - self.origin) / self.scale


class ConvexPolygon(PolygonDomain):
    """The closed convex polygon with counter-clockwise ``vertices (h, 2)``.

    Parameters
    ----------
    vertices : (h, 2) array_like, h >= 3, counter-clockwise, strictly convex.
    scale : float, optional
        Unit of the normalised coordinates the validator works in (default: the
        polygon's largest extent).
    """

    def __init__(self, vertices, scale=None):
        X = self._setup(vertices, scale, "a convex polygon")
        self._X = X
        self._t = _edge_vectors(self.vertices, self.scale)
        self._c = X.mean(axis=0)                              # strictly inside
        ang = np.arctan2(X[:, 1] - self._c[1], X[:, 0] - self._c[0])
        self._start = np.argmin(ang)
        # increasing, in (-pi, pi]; rounding can tie or swap the angles of ulp-close
        # vertices, and searchsorted needs a sorted array, so the roll is made monotone
        self._ang = np.maximum.accumulate(np.roll(ang, -self._start))

    def _edge_dist(self, X, e):
        """Signed distance of normalised points X to the line of edge e (positive inside).

        An edge shorter than the normalised coordinates resolve (ulp-close vertices,
        e.g. 1e-300 apart at magnitude 1) has no line at this resolution: it constrains
        nothing (+inf), its neighbours do, and facets on it are matched exactly
        (:meth:`ConvexPolygon._exact_edges`)."""
        a = self._X[e]
        t = self._t[e]
        L = np.hypot(t[..., 0], t[..., 1])
        cross = t[..., 0] * (X[..., 1] - a[..., 1]) - t[..., 1] * (X[..., 0] - a[..., 0])
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(L > 0, cross / np.where(L > 0, L, 1.0), np.inf)

    def contains(self, points):
        """Within :data:`BOUNDARY_RTOL` of the closed polygon by the float distance to
        each edge line, or inside it exactly (a point the float test rejects is decided
        by exact orientations against every edge: the polygon's own vertices are always
        contained, however short and ill-directed their edges are)."""
        raw = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        X = self._norm(raw).reshape(-1, 2)
        out = np.ones(len(X), dtype=bool)
        for e in range(len(self._X)) if len(self._X) <= 64 else []:
            out &= self._edge_dist(X, np.full(len(X), e)) >= -self.tol
        if len(self._X) > 64:
            for e in self._candidate_edges(X):
                out &= self._edge_dist(X, e) >= -self.tol
        rej = np.flatnonzero(~out)
        if len(rej):
            out[rej] = self._exactly_inside(raw[rej])
        return out

    def _exactly_inside(self, Q):
        """Is each point of ``Q (k, 2)`` (input coordinates) left of or on every edge?
        Exact; chunked so no (k, h) block exceeds ~2^20 entries."""
        V = self.vertices
        h = len(V)
        Vn = np.roll(V, -1, axis=0)
        ok = np.ones(len(Q), dtype=bool)
        step = max(1, (1 << 20) // h)
        for s in range(0, len(Q), step):
            q = Q[s:s + step]
            tri = np.stack([np.broadcast_to(V[None], (len(q), h, 2)),
                            np.broadcast_to(Vn[None], (len(q), h, 2)),
                            np.broadcast_to(q[:, None], (len(q), h, 2))], axis=2)
            ok[s:s + step] = (simplex_signs(tri.reshape(-1, 3, 2)).reshape(len(q), h) >= 0).all(axis=1)
        return ok

    def _candidate_edges(self, X):
        """For each point the edge its direction from the centre hits, and both neighbours."""
        h = len(self._X)
        ang = np.arctan2(X[:, 1] - self._c[1], X[:, 0] - self._c[0])
        k = (np.searchsorted(self._ang, ang, side="right") - 1) % h
        e = (k + self._start) % h
        return [e, (e - 1) % h, (e + 1) % h]

    def classify_boundary_facets(self, facets, apex):
        F = self._norm(facets)                  # (F, 2, 2)
        on = np.zeros(len(F), dtype=bool)
        out = np.zeros(len(F), dtype=bool)
        if not len(F):
            return on, out
        raw_f = np.asarray(facets, dtype=np.float64)
        raw_a = np.asarray(apex, dtype=np.float64)
        mid = F.mean(axis=1)
        h = len(self._X)
        best = np.full(len(F), np.inf)
        edge = np.full(len(F), -1)
        for e in self._candidate_edges(mid):
            a = self._X[e]
            t = self._t[e]
            with np.errstate(invalid="ignore", divide="ignore"):    # an edge of length 0
                s = np.einsum("ij,ij->i", mid - a, t) / np.einsum("ij,ij->i", t, t)
            dist = np.maximum(np.abs(self._edge_dist(F[:, 0], e)), np.abs(self._edge_dist(F[:, 1], e)))
            ok = (dist <= self.tol) & (s >= -1e-9) & (s <= 1 + 1e-9) & (dist < best)
            best = np.where(ok, dist, best)
            edge = np.where(ok, e, edge)
        exact = self._exact_edges(raw_f, mid, edge)
        edge = np.where(exact >= 0, exact, edge)
        on = edge >= 0
        # a facet exactly on its edge's line: the simplex is on the domain's side iff the
        # apex is strictly left of the (counter-clockwise) edge, decided exactly
        x = np.flatnonzero(exact >= 0)
        if len(x):
            V = self.vertices
            ex = exact[x]
            out[x] = simplex_signs(np.stack([V[ex], V[(ex + 1) % h], raw_a[x]], axis=1)) > 0
        # otherwise the simplex must lie on the domain's side of the facet itself: orient the facet
        # along its edge's direction and decide the apex exactly (boundary vertices such
        # as hull crossings sit within rounding of the edge line, on either side of it)
        i = np.flatnonzero(on & (exact < 0))
        if len(i):
            t = self._t[edge[i]]
            f0, f1 = raw_f[i, 0], raw_f[i, 1]
            fwd = np.einsum("ij,ij->i", f1 - f0, t) > 0      # raw: normalising can merge close points
            s0 = np.where(fwd[:, None], f0, f1)
            s1 = np.where(fwd[:, None], f1, f0)
            out[i] = simplex_signs(np.stack([s0, s1, raw_a[i]], axis=1)) > 0
        return on, out

    def _exact_edges(self, raw_f, mid, guess):
        """For each facet ``raw_f (F, 2, 2)`` (input coordinates) the domain edge whose
        closed segment holds both its endpoints in exact arithmetic, or -1.  Among the
        candidates (the tolerance match ``guess`` and the edges around the facet's
        direction from the centre) the exact one wins: within rounding of the domain's
        scale, a facet a few ulps long lies near several edges (ulp-close hull
        vertices), and only exact incidence tells them apart."""
        V = self.vertices
        h = len(V)
        out = np.full(len(raw_f), -1)
        cands = [self._vertex_edges(raw_f), guess] + list(self._candidate_edges(mid))
        for e in cands:
            todo = np.flatnonzero((out < 0) & (e >= 0))
            if not len(todo):
                continue
            ee = e[todo]
            a, b = V[ee], V[(ee + 1) % h]
            lo, hi = np.minimum(a, b), np.maximum(a, b)
            ok = np.ones(len(todo), dtype=bool)
            for j in range(2):
                f = raw_f[todo, j]
                ok &= np.all((f >= lo) & (f <= hi), axis=1)
                ok &= simplex_signs(np.stack([a, b, f], axis=1)) == 0
            out[todo[ok]] = ee[ok]
        return out

    def _vertex_edges(self, raw_f):
        """The edge ``i`` (from vertex ``i`` to ``i + 1``) for facets whose endpoints are
        exactly two consecutive vertices of the polygon (bitwise equal coordinates,
        -0.0 = 0.0), else -1."""
        V = self.vertices
        h = len(V)
        both = np.concatenate([V, raw_f[:, 0], raw_f[:, 1]])
        _, inv = np.unique(both, axis=0, return_inverse=True)
        inv = inv.ravel()
        vertex_of = np.full(len(both), -1)
        vertex_of[inv[:h]] = np.arange(h)
        i = vertex_of[inv[h:h + len(raw_f)]]
        j = vertex_of[inv[h + len(raw_f):]]
        fwd = (i >= 0) & (j == (i + 1) % h)
        back = (j >= 0) & (i == (j + 1) % h)
        return np.where(fwd, i, np.where(back, j, -1))

    def __repr__(self):
        return f"ConvexPolygon({len(self.vertices)} vertices)"
