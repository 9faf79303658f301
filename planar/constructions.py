"""The point sets of the paper's Section 4 ("Properties of the MWST") and their exact
minimum weight triangulations.

* Theorem 6 (MWT versus MWST): an isosceles triangle whose short side is replaced by
  a concave chain -- :func:`theorem6`, :func:`theorem6_x`, :func:`theorem6_mwt`;
* Theorem 7 (MWST versus MST): evenly spaced points on the unit circle --
  :func:`theorem7`, :func:`theorem7_mwt`;
* Theorem 8 (convex polygons, MWST versus MWT): evenly spaced points on the unit
  interval raised into a convex chain -- :func:`theorem8`, :func:`theorem8_mwt`,
  :func:`theorem8_boundary_steiner`.

Every MWT here is exact: the polygon dynamic program of
:func:`planar.baselines.mwt_polygon` (the MWT of a point set in convex position is
the MWT of its convex polygon), plus, for Theorem 6, the fan the proof shows is
forced.  Results are :class:`~planar.result.PlanarTriangulation` objects that
:func:`ndtree.check` validates.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ndtree._input import as_points, format_rows

from .baselines import ExactPredicates, mwt_polygon
from .domain import ConvexPolygon
from .result import PlanarTriangulation

__all__ = ["theorem6", "theorem6_x", "theorem6_mwt", "theorem7", "theorem7_mwt",
           "theorem8", "theorem8_mwt", "theorem8_boundary_steiner"]


def _count(n, least, what):
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise ValueError(f"{what}: n must be an integer, got {n!r}")
    n = int(n)
    if n < least:
        raise ValueError(f"{what}: n must be at least {least}, got {n}")
    return n


def _positive(value, name, what):
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{what}: {name} must be a positive finite number, got {value!r}")
    return v


# ----------------------------------------------------------------------------- Theorem 6

def theorem6_x(n: int, y: float = 1.0) -> float:
    """The proof's choice of the short side of Theorem 6's triangle, ``x = y / log2 n``.

    Any base of the logarithm gives the same asymptotics; this choice makes
    MWT / MWST = Omega(n).

    Parameters
    ----------
    n : int, n >= 2
        Number of points of the construction.
    y : float
        The long side length, positive and finite.

    Returns
    -------
    float
        ``y / log2(n)``, to pass as ``x`` to :func:`theorem6`.

    Raises
    ------
    ValueError
        ``n`` is not an integer at least 2, or ``y`` is not positive and finite.

    References
    ----------
    Section 4, Theorem 6 (MWT versus MWST).

    Examples
    --------
    >>> from planar.constructions import theorem6_x
    >>> theorem6_x(1024)
    0.1
    """
    n = _count(n, 2, "theorem6_x")
    return _positive(y, "y", "theorem6_x") / math.log2(n)


def theorem6(n: int, x: float, y: float = 1.0, *, sag: float | None = None) -> np.ndarray:
    """Theorem 6's point set: an isosceles triangle (long sides ``y``, short side ``x``)
    whose short side is replaced by a concave chain of ``n - 1`` vertices.

    The apex is at the origin and the short side at ``X = h = sqrt(y^2 - x^2 / 4)``,
    from ``(h, -x/2)`` to ``(h, x/2)``.  Chain vertex ``k`` (``t = k / (n - 2)``) is
    ``(h - 4 sag t (1 - t), x (t - 1/2))``: a parabola through the ends of the short
    side that bows towards the apex by ``sag`` (default ``x / 4``), so the chain is
    concave seen from the apex and every chain vertex lies inside the triangle.

    Parameters
    ----------
    n : int, n >= 3
        Number of points (apex + ``n - 1`` chain vertices).
    x, y : float
        Short and long side lengths, ``0 < x < 2 y``.
    sag : float, optional
        How far the chain's middle bows towards the apex, ``0 < sag < h / 3``
        (then the chain vertices are seen from the apex in order, and stay inside
        the triangle).

    Returns
    -------
    points : (n, 2) float64
        Row 0 is the apex; rows ``1 .. n-1`` the chain, from ``(h, -x/2)`` to
        ``(h, x/2)`` (counter-clockwise around the apex).

    Examples
    --------
    >>> from planar.constructions import theorem6
    >>> p = theorem6(5, x=0.5)
    >>> p.shape, p[0].tolist(), p[1].tolist(), p[-1, 1].item()
    ((5, 2), [0.0, 0.0], [0.9682458365518543, -0.25], 0.25)
    """
    what = "theorem6"
    n = _count(n, 3, what)
    x = _positive(x, "x", what)
    y = _positive(y, "y", what)
    if not x < 2 * y:
        raise ValueError(f"{what}: need x < 2 y for an isosceles triangle, got x={x}, y={y}")
    h = math.sqrt(y * y - x * x / 4)
    sag = x / 4 if sag is None else _positive(sag, "sag", what)
    if not sag < h / 3:
        raise ValueError(f"{what}: sag must be below h / 3 = {h / 3!r}, got {sag!r}")
    t = np.arange(n - 1) / (n - 2)
    chain = np.stack([h - 4 * sag * t * (1 - t), x * (t - 0.5)], axis=1)
    chain[0] = (h, -x / 2)
    chain[-1] = (h, x / 2)
    return np.concatenate([[[0.0, 0.0]], chain])


def theorem6_mwt(points) -> PlanarTriangulation:
    """Exact minimum weight triangulation of a Theorem 6 point set.

    Why the fan is forced (the proof of Theorem 6): with ``A`` the apex and
    ``c_0, ..., c_m`` the chain, every triangle of any triangulation that has ``A`` as
    a corner is *empty*.  For ``i < j - 1`` the chain vertex ``c_{i+1}`` lies strictly
    inside ``A c_i c_j`` -- inside the wedge at ``A`` because the chain is seen from
    ``A`` in order, and on ``A``'s side of ``c_i c_j`` because the chain bows towards
    ``A`` -- so the only empty triangles at ``A`` are ``A c_i c_{i+1}``.  The triangles
    around ``A`` fill the wedge between its hull edges ``A c_0`` and ``A c_m``, so all
    ``m`` fan triangles are present.  What remains is the region between the chain and
    the short side ``c_0 c_m``, a convex polygon whose triangulations are exactly the
    rest; its MWT comes from :func:`~planar.baselines.mwt_polygon`.

    Every premise is verified on the given float points in exact arithmetic (the
    order around ``A``; ``c_{i+1}`` on ``A``'s side of every chord ``c_i c_j``, an
    O(n^2) check), so the result is exact for these coordinates; ``ValueError``
    otherwise.

    Parameters
    ----------
    points : (n, 2) array_like
        Apex first, then the chain in order (as :func:`theorem6` returns).

    Returns
    -------
    PlanarTriangulation
        ``domain`` the triangle ``A c_0 c_m``; ``stats["weight"]`` the total edge
        length, ``stats["fan_weight"]`` the length of the ``m + 1`` edges at the apex.

    Examples
    --------
    >>> from planar.constructions import theorem6, theorem6_mwt
    >>> tri = theorem6_mwt(theorem6(6, x=0.2))
    >>> len(tri.triangles), round(tri.stats["fan_weight"], 4)
    (7, 4.8626)
    >>> from planar import check
    >>> check(tri)
    []
    """
    t0 = time.perf_counter()
    P = as_points(points, min_points=3, dim=2)
    n = len(P)
    G = ExactPredicates(P)
    A = 0
    c = np.arange(1, n)
    m = n - 2                                     # chain c_0 .. c_m
    bad = np.flatnonzero(G.orient(A, c[:-1], c[1:]) <= 0)
    if bad.size:
        raise ValueError(f"theorem6_mwt: chain rows {format_rows(bad + 1)} are not seen from the apex "
                         f"(row 0) counter-clockwise in order")
    if G.orient(A, c[0], c[-1]) <= 0:
        raise ValueError("theorem6_mwt: the chain turns half way or more around the apex")
    if m >= 2:
        i, j = np.triu_indices(m + 1, 2)           # chords c_i c_j with j >= i + 2
        side_next = G.orient(c[i], c[j], c[i + 1])
        side_apex = G.orient(c[i], c[j], np.full(i.shape, A))
        bad = np.flatnonzero((side_next == 0) | (side_next != side_apex))
        if bad.size:
            k = bad[0]
            raise ValueError(f"theorem6_mwt: chain row {int(c[i[k] + 1])} is not strictly on the apex's "
                             f"side of the chord between rows {int(c[i[k]])} and {int(c[j[k]])}: "
                             f"the chain does not bow towards the apex")
    fan = np.stack([np.zeros(m, dtype=np.intp), c[:-1], c[1:]], axis=1)
    tris = [fan]
    if m >= 2:
        rest = mwt_polygon(P[1:])                  # the convex region chain + short side
        tris.append(rest.triangles + 1)
    T = np.concatenate(tris).astype(np.intp)
    tri = PlanarTriangulation(P, T, n, variant="theorem6_mwt",
                              domain=ConvexPolygon(P[[0, 1, n - 1]]))
    d = P[1:] - P[0]
    tri.stats = {"variant": "theorem6_mwt", "n": n, "steiner": 0, "time": time.perf_counter() - t0,
                 "weight": tri.total_edge_length, "fan_weight": float(np.hypot(d[:, 0], d[:, 1]).sum())}
    return tri


# ----------------------------------------------------------------------------- Theorem 7

def theorem7(n: int) -> np.ndarray:
    """Theorem 7's point set: ``n`` evenly spaced points on the unit circle.

    Point ``k`` is ``(cos 2 pi k / n, sin 2 pi k / n)``, counter-clockwise from
    ``(1, 0)``; for these points MWST = Omega(log n) MST.

    Parameters
    ----------
    n : int, n >= 3
        Number of points.

    Returns
    -------
    points : (n, 2) float64
        Counter-clockwise around the origin, row 0 at ``(1, 0)``.

    Raises
    ------
    ValueError
        ``n`` is not an integer at least 3.

    References
    ----------
    Section 4, Theorem 7 (MWST versus MST).

    Examples
    --------
    >>> from planar.constructions import theorem7
    >>> theorem7(4).round(12).tolist()
    [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [-0.0, -1.0]]
    """
    n = _count(n, 3, "theorem7")
    a = 2 * np.pi * np.arange(n) / n
    return np.stack([np.cos(a), np.sin(a)], axis=1)


def theorem7_mwt(n: int) -> PlanarTriangulation:
    """Exact MWT of :func:`theorem7`'s ``n`` points.

    The points are in convex position, so their MWT is the MWT of their polygon
    (:func:`~planar.baselines.mwt_polygon`).

    Parameters
    ----------
    n : int, n >= 3
        Number of points, as for :func:`theorem7`.

    Returns
    -------
    PlanarTriangulation
        The points of :func:`theorem7` (no Steiner points) with ``variant`` and
        ``stats["variant"]`` ``"theorem7_mwt"``; ``stats["weight"]`` the total
        edge length.

    Raises
    ------
    ValueError
        ``n`` is not an integer at least 3.

    References
    ----------
    Section 4, Theorem 7 (MWST versus MST).

    Examples
    --------
    >>> from planar.constructions import theorem7_mwt
    >>> tri = theorem7_mwt(6)          # 6 sides of length 1 and 3 diagonals sqrt(3)
    >>> round(tri.stats["weight"], 6)
    11.196152
    """
    tri = mwt_polygon(theorem7(n))
    tri.variant = tri.stats["variant"] = "theorem7_mwt"
    return tri


# ----------------------------------------------------------------------------- Theorem 8

def theorem8(n: int, height: float | None = None) -> np.ndarray:
    """Theorem 8's convex polygon: ``n`` evenly spaced points of the unit interval,
    raised into a strictly convex chain.

    Point ``k`` is ``(t, 4 height t (1 - t))`` with ``t = k / (n - 1)``: the ends stay
    at ``(0, 0)`` and ``(1, 0)``, the rest rise above the interval on a parabola (peak
    ``height`` at ``t = 1/2``), so the unit interval is the hull edge closing the
    chain.  The default ``height = 1 / n^2`` is "slight": the chain is then within
    ``O(1/n)`` of the interval in total, and the boundary Steiner triangulation has
    length about 3.  Strict convexity is verified in exact arithmetic.

    Parameters
    ----------
    n : int, n >= 3
        Number of points.
    height : float, optional
        The chain's peak above the interval, positive and finite; default ``1 / n^2``.

    Returns
    -------
    points : (n, 2) float64
        In chain order, left to right (clockwise around the polygon).

    Raises
    ------
    ValueError
        ``n`` is not an integer at least 3, ``height`` is not positive and finite,
        or ``height`` is too small for the chain to be strictly convex in float64.

    References
    ----------
    Section 4, Theorem 8 (convex polygons, MWST versus MWT).

    Examples
    --------
    >>> from planar.constructions import theorem8
    >>> theorem8(5, height=0.25).tolist()
    [[0.0, 0.0], [0.25, 0.1875], [0.5, 0.25], [0.75, 0.1875], [1.0, 0.0]]
    """
    what = "theorem8"
    n = _count(n, 3, what)
    h = 1.0 / (n * n) if height is None else _positive(height, "height", what)
    t = np.arange(n) / (n - 1)
    P = np.stack([t, 4 * h * t * (1 - t)], axis=1)
    P[-1] = (1.0, 0.0)
    G = ExactPredicates(P)
    k = np.arange(n)
    bad = np.flatnonzero(G.orient((k - 1) % n, k, (k + 1) % n) >= 0)   # clockwise: all turns < 0
    if bad.size:
        raise ValueError(f"{what}: height {h!r} is too small for n = {n} in float64: the chain is not "
                         f"strictly convex at rows {format_rows(bad)}")
    return P


def theorem8_mwt(points) -> PlanarTriangulation:
    """Exact MWT of a Theorem 8 polygon (the points in order), by the dynamic program.

    For a nearly flat chain every edge is about as long as its horizontal span, so
    the weight is about ``1 + F(n - 1) / (n - 1)``, ``F(m)`` the least external path
    length of a binary tree with ``m`` leaves (a balanced split of every chord): about
    ``1 + log2(n - 1)``, the paper's ``Theta(log n)`` recurrence.

    Parameters
    ----------
    points : (n, 2) array_like, n >= 3
        The polygon's vertices in order (as :func:`theorem8` returns).

    Returns
    -------
    PlanarTriangulation
        :func:`~planar.baselines.mwt_polygon` of ``points``, with ``variant`` and
        ``stats["variant"]`` ``"theorem8_mwt"``; ``stats["weight"]`` the total
        edge length.

    Raises
    ------
    ValueError
        ``points`` is not a valid simple polygon (as :func:`~planar.baselines.mwt_polygon`).

    References
    ----------
    Section 4, Theorem 8 (convex polygons, MWST versus MWT).

    Examples
    --------
    >>> from planar.constructions import theorem8, theorem8_mwt
    >>> tri = theorem8_mwt(theorem8(9))
    >>> round(tri.stats["weight"], 3)          # about 1 + F(8) / 8 = 1 + 24 / 8
    4.001
    """
    tri = mwt_polygon(points)
    tri.variant = tri.stats["variant"] = "theorem8_mwt"
    return tri


def theorem8_boundary_steiner(points) -> PlanarTriangulation:
    """The proof's Steiner triangulation of a Theorem 8 polygon: the unraised points
    ``(x_k, y_0)``, ``0 < k < n - 1``, are added on the base (the hull edge from the
    first to the last point); each raised point ``k`` is joined straight down to its
    foot, and each strip between consecutive verticals is split by its shorter
    diagonal (two end strips are single triangles).  Total length about 3: base,
    chain, and diagonals of about ``1 / (n - 1)`` each, plus the verticals.

    Parameters
    ----------
    points : (n, 2) array_like, n >= 3
        A convex chain above a horizontal base: ``y_0 == y_{n-1}``, ``x`` strictly
        increasing, interior points strictly above the base (as :func:`theorem8`).

    Returns
    -------
    PlanarTriangulation
        ``points[:n]`` the input, then the ``n - 2`` Steiner feet; ``2n - 4``
        triangles; ``domain`` the polygon.

    Examples
    --------
    >>> from planar.constructions import theorem8, theorem8_boundary_steiner
    >>> tri = theorem8_boundary_steiner(theorem8(64))
    >>> tri.n_steiner, len(tri.triangles), round(tri.total_edge_length, 3)
    (62, 124, 2.979)
    >>> from planar import check
    >>> check(tri)
    []
    """
    t0 = time.perf_counter()
    what = "theorem8_boundary_steiner"
    P = as_points(points, min_points=3, dim=2)
    n = len(P)
    if P[0, 1] != P[-1, 1]:
        raise ValueError(f"{what}: the base from row 0 to row {n - 1} must be horizontal "
                         f"(y {P[0, 1]!r} != {P[-1, 1]!r})")
    bad = np.flatnonzero(~(P[1:, 0] > P[:-1, 0]))
    if bad.size:
        raise ValueError(f"{what}: x must increase strictly; it does not after rows {format_rows(bad)}")
    bad = np.flatnonzero(~(P[1:-1, 1] > P[0, 1])) + 1
    if bad.size:
        raise ValueError(f"{what}: rows {format_rows(bad)} are not strictly above the base")
    G0 = ExactPredicates(P)
    k = np.arange(n)
    bad = np.flatnonzero(G0.orient((k - 1) % n, k, (k + 1) % n) >= 0)
    if bad.size:
        raise ValueError(f"{what}: the chain is not strictly convex at rows {format_rows(bad)}")
    feet = np.stack([P[1:-1, 0], np.full(n - 2, P[0, 1])], axis=1)
    Q = np.concatenate([P, feet])
    foot = np.concatenate([[0], n + np.arange(n - 2), [n - 1]])     # foot of chain point k
    tris = []
    for i in range(n - 1):
        a, b = i, i + 1                        # raised points
        fa, fb = foot[a], foot[b]
        if i == 0:
            tris.append((fa, fb, b))
        elif i == n - 2:
            tris.append((fa, fb, a))
        else:
            d1 = np.hypot(*(Q[b] - Q[fa]))       # diagonal foot(a) -> b
            d2 = np.hypot(*(Q[a] - Q[fb]))       # diagonal a -> foot(b)
            if d1 <= d2:
                tris += [(fa, fb, b), (fa, b, a)]
            else:
                tris += [(fa, fb, a), (fb, b, a)]
    T = np.array(tris, dtype=np.intp)
    G = ExactPredicates(Q)
    s = G.orient(T[:, 0], T[:, 1], T[:, 2])
    if np.any(s == 0):
        raise ValueError(f"{what}: zero-area triangles {format_rows(np.flatnonzero(s == 0))}")
    T[s < 0] = T[s < 0][:, [0, 2, 1]]
    domain = ConvexPolygon(P[np.concatenate([[0, n - 1], np.arange(n - 2, 0, -1)])])
    tri = PlanarTriangulation(Q, T, n, variant="theorem8_boundary_steiner", domain=domain)
    tri.stats = {"variant": "theorem8_boundary_steiner", "n": n, "steiner": n - 2,
                 "time": time.perf_counter() - t0, "weight": tri.total_edge_length}
    return tri
