"""The validator's own exact predicates: orientation of simplices and the sign of a
dot product, each a floating-point filter with an exact integer fallback.

Written for :mod:`ndtree.check` alone (the constructions use
:mod:`ndtree.predicates`), so that a bug in one cannot hide itself in the other.

Filter.  Edge vectors are the rounded differences ``fl(p_i - p_0)`` of the raw
coordinates, scaled by one exact power of two per chunk so that nothing
overflows.  Each rounded difference is within ``eps`` (relative) of the exact one,
and the evaluation adds a few ``eps`` more, so the float value has the exact sign
whenever it exceeds a bound proportional to the *permanent* of the absolute
values (the same expression with every product positive):

* d = 2 (``ad - bc``): 4 eps, above the 3 eps of the two differences, one
  product and the subtraction;
* d = 3 (cofactor expansion): 8 eps, above the 7 eps of three differences, two
  products and three sums;
* d >= 4 (LU with partial pivoting): ``2**(d + 1) * d**2 * eps`` times Hadamard's
  bound ``prod |row|``, the first-order change of a determinant under relative
  row errors (``d eps prod |row|``) plus the backward error of LU, whose growth
  factor is at most ``2**(d - 1)``.

Values below :data:`TINY` (where products may have underflowed) or not finite
are doubtful too.  Doubtful cases are decided with Python integers: the
coordinates of a simplex are integer multiples of a common power of two, so the
determinant of their differences is an integer determinant (Bareiss elimination).
"""
from __future__ import annotations

import math

import numpy as np

from ._threads import run

__all__ = ["orientation_and_det", "simplex_signs", "dot_signs", "exact_det_sign", "CHUNK"]

EPS = float(np.finfo(np.float64).eps)

#: Below this magnitude a permanent may hold underflowed products: doubtful.
TINY = 2.0 ** -900

#: Simplices per chunk: (CHUNK, d + 1, d) float64 temporaries stay at a few MB.
CHUNK = 1 << 16


def _bound_factor(d: int) -> float:
    if d == 2:
        return 4 * EPS
    if d == 3:
        return 8 * EPS
    return float(2 ** (d + 1) * d * d) * EPS


def _det_and_perm(D: np.ndarray):
    """``(det, perm)`` of a stack of (k, d, d) edge-vector matrices (scaled, finite);
    ``perm`` the bound's magnitude (permanent of |D| for d <= 3, else Hadamard's)."""
    d = D.shape[-1]
    if d == 1:
        return D[:, 0, 0], np.abs(D[:, 0, 0])
    if d == 2:
        l = D[:, 0, 0] * D[:, 1, 1]
        r = D[:, 0, 1] * D[:, 1, 0]
        return l - r, np.abs(l) + np.abs(r)
    if d == 3:
        a, b, c = D[:, 0], D[:, 1], D[:, 2]
        m0 = b[:, 1] * c[:, 2] - b[:, 2] * c[:, 1]
        m1 = b[:, 2] * c[:, 0] - b[:, 0] * c[:, 2]
        m2 = b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0]
        A, B, C = np.abs(a), np.abs(b), np.abs(c)
        p0 = B[:, 1] * C[:, 2] + B[:, 2] * C[:, 1]
        p1 = B[:, 2] * C[:, 0] + B[:, 0] * C[:, 2]
        p2 = B[:, 0] * C[:, 1] + B[:, 1] * C[:, 0]
        det = a[:, 0] * m0 + a[:, 1] * m1 + a[:, 2] * m2
        return det, A[:, 0] * p0 + A[:, 1] * p1 + A[:, 2] * p2
    det = np.linalg.det(D)
    return det, np.prod(np.sqrt(np.einsum("kij,kij->ki", D, D)), axis=1)


def _exp_above(x: float) -> int:
    """``e`` with ``x * 2**-e`` in [0.5, 1) (0 for 0 or non-finite ``x``).  Applied with
    ``np.ldexp``: for subnormal ``x``, ``2**-e`` itself exceeds float64."""
    if not (np.isfinite(x) and x > 0):
        return 0
    return math.frexp(x)[1]


def exact_det_sign(rows) -> int:
    """Exact sign of the determinant of a square matrix of Python ints (Bareiss)."""
    a = [list(r) for r in rows]
    n = len(a)
    if n == 0:
        return 1
    sign, prev = 1, 1
    for k in range(n - 1):
        if a[k][k] == 0:
            swap = next((r for r in range(k + 1, n) if a[r][k] != 0), None)
            if swap is None:
                return 0
            a[k], a[swap] = a[swap], a[k]
            sign = -sign
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                a[i][j] = (a[i][j] * a[k][k] - a[i][k] * a[k][j]) // prev
        prev = a[k][k]
    last = a[n - 1][n - 1]
    return sign * ((last > 0) - (last < 0))


def _as_integers(values):
    """Float values as ``(ints, e)``: ``values[i] == ints[i] * 2**e`` exactly."""
    ratios = [float(v).as_integer_ratio() for v in values]
    den = max(q for _, q in ratios)          # denominators are powers of two
    return [p * (den // q) for p, q in ratios], den


def _exact_orientation(V: np.ndarray) -> int:
    """Exact orientation sign of one simplex ``V (d + 1, d)`` of float coordinates."""
    k, d = V.shape
    ints, _ = _as_integers(V.ravel().tolist())
    rows = [ints[i * d:(i + 1) * d] for i in range(k)]
    return exact_det_sign([[rows[i][c] - rows[0][c] for c in range(d)] for i in range(1, k)])


def orientation_and_det(P: np.ndarray, S: np.ndarray, unit: float):
    """Exact orientation signs ``(M,) int8`` of simplices ``S`` over points ``P``, and
    the sum of their determinants ``det(p1 - p0, ..., pd - p0) / unit**d`` as a float
    (for the covered volume; ``unit`` is the length unit, e.g. the domain's scale).

    Chunked (:data:`CHUNK` simplices at a time); each chunk is scaled by one exact
    power of two, doubtful simplices again by their own, then decided exactly.
    """
    M, k = S.shape
    d = P.shape[1]
    sign = np.empty(M, dtype=np.int8)
    det_part = np.zeros(-(-M // CHUNK), dtype=np.float64)

    def chunk(c0):                    # on threads: each chunk writes its own slice
        V = np.take(P, S[c0:c0 + CHUNK], axis=0)               # (c, d + 1, d)
        s, det, (half, g) = _signs(V)
        sign[c0:c0 + len(V)] = s
        mu, eu = math.frexp(unit)                 # scale / unit = (half / mu) * 2**(g - eu)
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            det_part[c0 // CHUNK] = float(np.sum(det)) * float(np.ldexp(half / mu, g - eu)) ** d

    run(chunk, range(0, M, CHUNK), work=M * k)
    return sign, math.fsum(det_part.tolist())


def simplex_signs(V: np.ndarray) -> np.ndarray:
    """Exact orientation signs ``(m,) int8`` of simplices given by their vertex
    coordinates ``V (m, d + 1, d)`` (e.g. a facet and an apex)."""
    V = np.asarray(V, dtype=np.float64)
    if not len(V):
        return np.zeros(0, dtype=np.int8)
    return np.concatenate([_signs(V[c0:c0 + CHUNK])[0] for c0 in range(0, len(V), CHUNK)])


def _signs(V):
    """``(sign, det, (half, g))`` of one chunk ``V (c, d + 1, d)``: exact signs, and the
    float determinants in units of ``scale = half * 2**g`` (``det * scale**d`` in raw
    units; ``scale`` itself may exceed float64 near its largest values)."""
    d = V.shape[2]
    with np.errstate(over="ignore", invalid="ignore"):
        D = V[:, 1:, :] - V[:, :1, :]
        big = float(np.max(np.abs(D))) if D.size else 0.0
        half = 1.0
        if not np.isfinite(big):                               # differences overflowed
            D = V[:, 1:, :] * 0.5 - V[:, :1, :] * 0.5
            big, half = float(np.max(np.abs(D))), 2.0
        g = _exp_above(big)
        D = np.ldexp(D, -g)
        det, perm = _det_and_perm(D)
        sure = (np.abs(det) > _bound_factor(d) * perm) & (perm > TINY) & np.isfinite(det)
    s = np.sign(det).astype(np.int8)
    for i in np.flatnonzero(~sure):
        s[i] = _exact_orientation(V[i])
    return s, det, (half, g)


def dot_signs(a: np.ndarray, o: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exact signs ``(m,) int8`` of ``(a - o) . (b - o)`` for point arrays ``(m, d)``:
    the angle at ``o`` is acute (> 0), right (0) or obtuse (< 0).

    Filter: each rounded difference is within eps, each product and sum adds one:
    ``3 eps`` (d = 2) of the sum of |products|, taken as ``(d + 2) eps``; doubtful
    cases are decided with Python integers.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        u = a - o
        v = b - o
        big = float(max(np.max(np.abs(u), initial=0.0), np.max(np.abs(v), initial=0.0)))
        if not np.isfinite(big):
            u, v = a * 0.5 - o * 0.5, b * 0.5 - o * 0.5
            big = float(max(np.max(np.abs(u), initial=0.0), np.max(np.abs(v), initial=0.0)))
        g = _exp_above(big)
        u = np.ldexp(u, -g)
        v = np.ldexp(v, -g)
        prod = u * v
        dot = prod.sum(axis=1)
        mag = np.abs(prod).sum(axis=1)
        d = a.shape[1]
        sure = (np.abs(dot) > (d + 2) * EPS * mag) & (mag > TINY) & np.isfinite(dot)
    out = np.sign(dot).astype(np.int8)
    for i in np.flatnonzero(~sure):
        ints, _ = _as_integers(np.concatenate([a[i], o[i], b[i]]).tolist())
        A, O, B = ints[:d], ints[d:2 * d], ints[2 * d:]
        val = sum((A[c] - O[c]) * (B[c] - O[c]) for c in range(d))
        out[i] = (val > 0) - (val < 0)
    return out
