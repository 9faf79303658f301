"""The minimum weight triangulation of a convex polygon whose Steiner points are drawn
from evenly spaced candidates inside every edge (Section 4.3), exact over that
family by an interval dynamic program.
"""
from __future__ import annotations

import time

import numpy as np

from ndtree._keys import unique

from ..result import PlanarTriangulation
from .polygon import WeaklyConvexPolygon, lerp
from .regions import min_weight_dp


def mwt_boundary_steiner(vertices, k: int = 0, *, max_points: int = 6000) -> PlanarTriangulation:
    """Minimum weight triangulation of a convex polygon whose Steiner points are drawn from
    ``k`` evenly spaced candidates inside each edge (at ``t = j / (k + 1)``, j = 1..k).

    Exact over that family: the interval dynamic program of :func:`min_weight_dp` on the
    augmented cyclic sequence of N = n (k + 1) points, O(N^3) time (vectorised over the
    apex with numpy) and O(N^2) memory (~12 N^2 bytes).  Candidates are optional -- a
    straight run of boundary is crossed at no cost -- and zero-area triangles are never
    formed.  ``k = 0`` is the exact minimum weight triangulation of the polygon.  The
    candidates for ``k`` are bitwise among those for ``2 k + 1``, so the weight is
    (weakly) decreasing along k, 2k + 1, 4k + 3, ...

    Parameters
    ----------
    vertices : (n, 2) array_like
        A weakly convex polygon, CCW or CW (see :mod:`planar.convex_polygon`).
    k : int >= 0
        Candidates per edge.
    max_points : int
        Refuse (``ValueError``) when N = n (k + 1) exceeds this: memory grows as 12 N^2
        bytes (430 MB at 6000) and time as N^3 / 6.

    Returns
    -------
    PlanarTriangulation
        Only the candidates used appear as Steiner points; ``stats``: ``variant``
        ('mwt_boundary_steiner'), ``n``, ``k``, ``candidates``, ``steiner``, ``weight``
        (the optimum, total edge length including the boundary), ``time``.

    Raises
    ------
    ValueError
        ``k < 0``, N = n (k + 1) above ``max_points``, bad input or a polygon that is
        not weakly convex and simple.

    References
    ----------
    D. Eppstein, "Approximating the minimum weight Steiner triangulation", Discrete
    Comput. Geom. 11 (1994) 163-191: Section 4.3 (boundary Steiner points of convex
    polygons; Theorem 8 shows they can lower the weight by a factor Theta(log n)).

    Examples
    --------
    >>> import numpy as np, planar
    >>> tri = planar.mwt_boundary_steiner([[0, 0], [4, 0], [4, 1], [0, 1]], k=0)
    >>> round(tri.stats["weight"], 6)      # perimeter 10 plus one diagonal sqrt(17)
    14.123106
    """
    t0 = time.perf_counter()
    k = int(k)
    if k < 0:
        raise ValueError(f"k must be >= 0, got {k}")
    poly = WeaklyConvexPolygon(vertices)
    n = poly.n
    if n * (k + 1) > max_points:
        raise ValueError(f"n (k + 1) = {n * (k + 1)} points exceed max_points = {max_points} "
                         f"(the DP needs ~{12 * (n * (k + 1)) ** 2 / 1e9:.1f} GB); lower k or raise max_points")
    P = poly.P
    t = np.arange(1, k + 1) / (k + 1)
    A = np.repeat(np.arange(n), k)
    cand = lerp(P[A], P[(A + 1) % n], np.tile(t, n)) if k else np.zeros((0, 2))
    keep = ~(np.all(cand == P[A], axis=1) | np.all(cand == P[(A + 1) % n], axis=1))
    if k:                                   # (candidates equal to a neighbour: tiny edges)
        same_prev = np.zeros(len(cand), bool)
        same_prev[1:] = np.all(cand[1:] == cand[:-1], axis=1) & (A[1:] == A[:-1])
        keep &= ~same_prev
    # augmented sequence: vertex i, then its edge's kept candidates
    seq_vert = np.concatenate([np.arange(n), np.full(len(cand), -1)])
    seq_key = np.concatenate([np.arange(n) * (k + 1), A * (k + 1) + np.tile(np.arange(1, k + 1), n)])
    seq_cand = np.concatenate([np.full(n, -1), np.arange(len(cand))])
    sel = np.concatenate([np.ones(n, bool), keep])
    order = np.argsort(seq_key[sel], kind="stable")
    sv, sc = seq_vert[sel][order], seq_cand[sel][order]
    XY = np.where((sv >= 0)[:, None], P[np.maximum(sv, 0)], cand[np.maximum(sc, 0)] if k else 0.0)
    corner = (sv >= 0) & poly.corner[np.maximum(sv, 0)]
    required = sv >= 0
    weight, tl = min_weight_dp(XY, corner, required)
    used = unique(tl.ravel())
    used_c = used[sv[used] < 0]
    new_id = np.full(len(sv), -1, dtype=np.intp)
    new_id[sv >= 0] = poly.ids[sv[sv >= 0]]
    new_id[used_c] = n + np.arange(len(used_c))
    points = np.vstack([poly.V, XY[used_c]])
    T = new_id[tl]
    res = PlanarTriangulation(points, T, n, variant="mwt_boundary_steiner", domain=poly.domain)
    res.stats.update(variant="mwt_boundary_steiner", n=n, k=k, candidates=int(keep.sum()),
                     steiner=int(len(used_c)), weight=weight, time=time.perf_counter() - t0)
    return res
