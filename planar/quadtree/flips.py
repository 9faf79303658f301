"""Lawson flips to the Delaunay triangulation constrained to each square (Theorem 3).

Truncated squares holding several points (Section 3.1) are first triangulated by
stellar insertion; flipping every interior edge whose opposite vertex lies strictly
inside the circumcircle (Lawson's algorithm, which terminates at the constrained
Delaunay triangulation) gives them well-shaped triangles.  A square's sides are never
flipped -- an edge is flippable only when both its triangles lie in the same square --
so conformity with the neighbours is untouched.

Flips are applied in rounds, vectorised: every illegal edge is found at once, and a
set of flips sharing no triangle is applied together.  In-circle tests are exact
(a float filter with Shewchuk's error bound, rationals where it cannot decide).
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np

from ndtree._tolerances import FILTER_TINY, INCIRCLE_ERRBOUND_A

__all__ = ["delaunay_flips", "incircle"]



def incircle(a, b, c, d) -> np.ndarray:
    """Exact in-circle signs: > 0 when ``d`` lies strictly inside the circle through
    the counter-clockwise triangle ``(a, b, c)``.

    A float filter with Shewchuk's error bound, rational arithmetic where it cannot
    decide; each test is scaled by a power of two (exact) to keep the degree-4
    products in range.

    Parameters
    ----------
    a, b, c, d : (k, 2) array_like
        The triangles' vertices and the points tested.

    Returns
    -------
    (k,) int
        +1 inside, 0 on the circle, -1 outside.
    """
    a, b, c, d = (np.asarray(x, dtype=np.float64) for x in (a, b, c, d))
    adx, ady = a[:, 0] - d[:, 0], a[:, 1] - d[:, 1]
    bdx, bdy = b[:, 0] - d[:, 0], b[:, 1] - d[:, 1]
    cdx, cdy = c[:, 0] - d[:, 0], c[:, 1] - d[:, 1]
    # exact power-of-two scaling per test keeps the degree-4 products in range (the
    # filter's bound is relative, so it holds for the scaled values)
    big = np.max(np.abs(np.stack([adx, ady, bdx, bdy, cdx, cdy])), axis=0)
    if big.size and (big.max() > 1e60 or big[big > 0].min(initial=1.0) < 1e-60):
        s = -np.frexp(np.where(big > 0, big, 1.0))[1]
        adx, ady, bdx, bdy, cdx, cdy = (np.ldexp(v, s) for v in (adx, ady, bdx, bdy, cdx, cdy))
    bdxcdy, cdxbdy = bdx * cdy, cdx * bdy
    cdxady, adxcdy = cdx * ady, adx * cdy
    adxbdy, bdxady = adx * bdy, bdx * ady
    alift = adx * adx + ady * ady
    blift = bdx * bdx + bdy * bdy
    clift = cdx * cdx + cdy * cdy
    det = alift * (bdxcdy - cdxbdy) + blift * (cdxady - adxcdy) + clift * (adxbdy - bdxady)
    perm = ((np.abs(bdxcdy) + np.abs(cdxbdy)) * alift + (np.abs(cdxady) + np.abs(adxcdy)) * blift
            + (np.abs(adxbdy) + np.abs(bdxady)) * clift)
    sure = (np.abs(det) > INCIRCLE_ERRBOUND_A * perm) & (perm > FILTER_TINY)
    sign = np.sign(det).astype(np.int64)
    for i in np.flatnonzero(~sure):
        A, B, C, D = ([Fraction(float(v)) for v in x[i]] for x in (a, b, c, d))
        m = [[A[0] - D[0], A[1] - D[1]], [B[0] - D[0], B[1] - D[1]], [C[0] - D[0], C[1] - D[1]]]
        lift = [r[0] * r[0] + r[1] * r[1] for r in m]
        v = (lift[0] * (m[1][0] * m[2][1] - m[2][0] * m[1][1])
             + lift[1] * (m[2][0] * m[0][1] - m[0][0] * m[2][1])
             + lift[2] * (m[0][0] * m[1][1] - m[1][0] * m[0][1]))
        sign[i] = (v > 0) - (v < 0)
    return sign


def delaunay_flips(points, triangles, triangle_group, max_rounds: int = 10_000):
    """Flip to the Delaunay triangulation constrained to each group (square).

    Lawson's algorithm in vectorised rounds: every edge whose opposite vertex lies
    strictly inside the circumcircle is found at once, and a set of flips sharing no
    triangle is applied together.

    Parameters
    ----------
    points : (N, 2) float64
        The vertices.
    triangles : (M, 3) int
        Counter-clockwise triangles.
    triangle_group : (M,) int
        Edges between triangles of different groups, and boundary edges, stay.
    max_rounds : int
        Safety bound on the rounds (Lawson's algorithm terminates).

    Returns
    -------
    (M, 3) int64
        The flipped triangles, counter-clockwise.

    Raises
    ------
    RuntimeError
        When ``max_rounds`` rounds do not reach the Delaunay triangulation
        (internal error).

    References
    ----------
    Eppstein, Section 3.1, Theorem 3 (the truncated squares holding several points).
    """
    P = np.asarray(points, dtype=np.float64)
    T = np.array(triangles, dtype=np.int64, copy=True)
    grp = np.asarray(triangle_group)
    M = len(T)
    if M == 0:
        return T
    for _ in range(max_rounds):
        # directed edges (T[t, i], T[t, i+1]) with opposite vertex T[t, i+2]
        a = T.ravel()
        b = T[:, [1, 2, 0]].ravel()
        tid = np.repeat(np.arange(M), 3)
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        order = np.lexsort((hi, lo))
        lo_s, hi_s = lo[order], hi[order]
        same = (lo_s[1:] == lo_s[:-1]) & (hi_s[1:] == hi_s[:-1])
        i1 = order[:-1][same]
        i2 = order[1:][same]
        t1, t2 = tid[i1], tid[i2]
        inner = grp[t1] == grp[t2]
        i1, i2, t1, t2 = i1[inner], i2[inner], t1[inner], t2[inner]
        if not len(i1):
            break
        e1 = i1 % 3
        e2 = i2 % 3
        va, vb = T[t1, e1], T[t1, (e1 + 1) % 3]
        vc = T[t1, (e1 + 2) % 3]
        vd = T[t2, (e2 + 2) % 3]
        bad = incircle(P[va], P[vb], P[vc], P[vd]) > 0
        if not bad.any():
            break
        f = np.flatnonzero(bad)
        # a set of flips sharing no triangle: each triangle keeps its lowest-numbered flip
        owner = np.full(M, np.iinfo(np.int64).max)
        np.minimum.at(owner, t1[f], f)
        np.minimum.at(owner, t2[f], f)
        keep = f[(owner[t1[f]] == f) & (owner[t2[f]] == f)]
        A, B, C, D = va[keep], vb[keep], vc[keep], vd[keep]
        T[t1[keep]] = np.stack([A, D, C], axis=1)
        T[t2[keep]] = np.stack([D, B, C], axis=1)
    else:  # pragma: no cover - Lawson's algorithm terminates after O(k^2) flips
        raise RuntimeError("internal error: Delaunay flips did not terminate")
    return T
