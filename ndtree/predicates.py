"""Robust orientation signs: a floating-point filter with an exact rational fallback.

Callers pass coordinates already normalised to the unit box of the cell they
work in (entries in [0, 1] up to rounding) together with the original float
coordinates for the exact path; see :func:`orientation_signs`.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np

from ._tolerances import CCW_ERRBOUND_A, EPS, FILTER_FACTOR, FILTER_TINY

__all__ = ["orientation_signs", "simplex_orientation", "exact_det_sign", "integer_det_signs", "orient2d"]


def filter_bound(d: int) -> float:
    """Absolute error bound of det(p1-p0, ..., pd-p0) for unit-box coordinates.

    Each normalised coordinate carries at most ~2 eps of error, a row of
    differences ~8 eps; by multilinearity and Hadamard's inequality (rows of norm
    <= sqrt(d)) the determinant moves by at most ~d^((d+2)/2) * 8 eps, and its
    evaluation (by LU, or for d <= 3 by the cofactor formula of :func:`det_small`,
    whose rounding is below ~30 eps for such rows) adds a term of the same order.
    FILTER_FACTOR covers both.
    """
    return FILTER_FACTOR * float(d) ** ((d + 2) / 2) * EPS


def exact_det_sign(rows) -> int:
    """Exact sign of a determinant of float (or Fraction) entries.

    Every entry is converted exactly to a rational; the rows are scaled by the common
    denominator (a positive factor, so the sign is kept) and the integer determinant is
    taken by fraction-free (Bareiss) elimination, whose divisions are all exact.  No
    rounding occurs, so the sign is right however close the matrix is to singular.

    Parameters
    ----------
    rows : (n, n) sequence of sequences of float, int or Fraction
        The square matrix, row by row; a nested list or a 2-D array.

    Returns
    -------
    int
        +1 or -1, the sign of the determinant, or 0 when it is exactly zero; +1 for
        the empty (0 by 0) matrix, whose determinant is 1.

    Raises
    ------
    ValueError
        An entry is NaN (it has no rational value).
    OverflowError
        An entry is infinite.
    """
    fr = [[Fraction(x) for x in r] for r in rows]
    n = len(fr)
    if n == 0:
        return 1
    den = 1
    for r in fr:
        for x in r:
            den = den * x.denominator // _gcd(den, x.denominator)
    a = [[int(x * den) for x in r] for r in fr]
    sign, prev = 1, 1
    for k in range(n - 1):
        if a[k][k] == 0:
            for r in range(k + 1, n):
                if a[r][k] != 0:
                    a[k], a[r] = a[r], a[k]
                    sign = -sign
                    break
            else:
                return 0
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                a[i][j] = (a[i][j] * a[k][k] - a[i][k] * a[k][j]) // prev
        prev = a[k][k]
    det = a[n - 1][n - 1]
    return sign if det > 0 else (-sign if det < 0 else 0)


def _gcd(a, b):
    while b:
        a, b = b, a % b
    return a


def det_small(m: np.ndarray) -> np.ndarray:
    """Determinants of ``m (s, d, d)`` for d <= 3 by the cofactor formula (elementwise
    numpy, several times faster than batched LU for such small matrices)."""
    d = m.shape[-1]
    if d == 1:
        return m[:, 0, 0].copy()
    if d == 2:
        return m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    a, b, c = m[:, 0], m[:, 1], m[:, 2]
    return (a[:, 0] * (b[:, 1] * c[:, 2] - b[:, 2] * c[:, 1])
            - a[:, 1] * (b[:, 0] * c[:, 2] - b[:, 2] * c[:, 0])
            + a[:, 2] * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0]))


def orientation_signs(unit: np.ndarray, original: np.ndarray) -> np.ndarray:
    """Signs of det(p1-p0, ..., pd-p0) for simplices ``(s, d+1, d)``.

    The float determinant of the normalised vertices decides every simplex where it
    exceeds :func:`filter_bound` in magnitude (the determinant's error bound for
    unit-box coordinates); the others are decided exactly by :func:`exact_det_sign`
    on the ``original`` coordinates.

    Parameters
    ----------
    unit : (s, d+1, d) float64 ndarray
        The vertices of each simplex, normalised to the unit box of their cell
        (entries in [0, 1] up to rounding).
    original : (s, d+1, d) float64 ndarray
        The same vertices in the input's float coordinates, used exactly (as
        rationals) where the filter cannot decide.

    Returns
    -------
    (s,) int64 ndarray
        +1 for a positively oriented simplex, -1 for a negatively oriented one, 0
        for a degenerate one.  ``unit`` must be ``original`` translated and scaled
        by a positive factor (up to the rounding :func:`filter_bound` allows for),
        so that both give the same signs.
    """
    s, k, d = unit.shape
    if s == 0:
        return np.zeros(0, dtype=np.int64)
    m = unit[:, 1:, :] - unit[:, :1, :]
    det = det_small(m) if d <= 3 else np.linalg.det(m)
    sign = np.sign(det).astype(np.int64)
    doubt = np.flatnonzero(np.abs(det) <= filter_bound(d))
    if doubt.size and d <= EXACT_INT_MAX_DIM:
        sign[doubt] = integer_det_signs(original[doubt])
        return sign
    for i in doubt:
        o = original[i]
        rows = [[Fraction(float(o[j, c])) - Fraction(float(o[0, c])) for c in range(d)]
                for j in range(1, k)]
        sign[i] = exact_det_sign(rows)
    return sign


#: Largest d whose exact fallback is :func:`integer_det_signs` (the determinant's
#: ``d!`` products); beyond it, Bareiss elimination on rationals per simplex.
EXACT_INT_MAX_DIM = 4


def integer_det_signs(original: np.ndarray) -> np.ndarray:
    """Exact signs of det(p1-p0, ..., pd-p0) for simplices ``(s, d+1, d)``, all at once.

    Every float is ``m * 2**e`` with an integer ``|m| < 2**53``; scaled by
    ``2**-min(e)`` over its simplex (a positive factor: the sign is kept) each
    coordinate is an exact integer, held as a Python int in an object array.  The
    differences and the determinant (the sum over the ``d!`` permutations) are then
    exact integer arithmetic, one numpy object-array operation per term for all
    simplices, instead of a rational elimination per simplex.

    Parameters
    ----------
    original : (s, d+1, d) float64 array_like
        Finite vertex coordinates.

    Returns
    -------
    (s,) int64 ndarray
        +1, -1, or 0 (vertices exactly affinely dependent).
    """
    from itertools import permutations

    X = np.asarray(original, dtype=np.float64)
    s, k, d = X.shape
    if s == 0:
        return np.zeros(0, dtype=np.int64)
    f, e = np.frexp(X)
    m = np.ldexp(f, 53).astype(np.int64)           # exact: |f| < 1 has 53 bits
    e = e.astype(np.int64) - 53
    zero = m == 0
    emin = np.where(zero, np.iinfo(np.int64).max, e).min(axis=(1, 2))
    emin[emin == np.iinfo(np.int64).max] = 0
    shift = np.where(zero, 0, e - emin[:, None, None])
    M = m.astype(object) << shift.astype(object)
    D = M[:, 1:, :] - M[:, :1, :]
    det = np.zeros(s, dtype=object)
    for perm in permutations(range(d)):
        inv = sum(1 for i in range(d) for j in range(i + 1, d) if perm[i] > perm[j])
        term = D[:, 0, perm[0]]
        for i in range(1, d):
            term = term * D[:, i, perm[i]]
        det = det - term if inv & 1 else det + term
    return (det > 0).astype(np.int64) - (det < 0).astype(np.int64)


def simplex_orientation(coords: np.ndarray) -> np.ndarray:
    """Exact signs of det(p1-p0, ..., pd-p0) for ``coords (s, d+1, d)`` in input units.

    Each simplex is translated to its first vertex and scaled by a power of two
    (exact) so that its edge vectors have norm <= 1; the filter of
    :func:`orientation_signs` then applies, and doubtful cases are decided
    exactly.  Works for coordinates near 1e200 or 1e-200.

    Parameters
    ----------
    coords : (s, d+1, d) float64 array_like
        The vertices of each simplex (converted to float64).

    Returns
    -------
    (s,) int64 ndarray
        +1 for a positively oriented simplex, -1 for a negatively oriented one, 0
        for a degenerate one (vertices exactly affinely dependent).
    """
    coords = np.asarray(coords, dtype=np.float64)
    s, k, d = coords.shape
    if s == 0:
        return np.zeros(0, dtype=np.int64)
    diff = coords - coords[:, :1, :]
    big = np.abs(diff.reshape(s, -1)).max(axis=1)
    big[big == 0] = 1.0
    _, e = np.frexp(big * np.sqrt(d))
    unit = np.ldexp(diff, -e[:, None, None])
    return orientation_signs(unit, coords)


def orient2d(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Exact signs of the 2-D orientation det(b - a, c - a) for point arrays ``(..., 2)``.

    A float filter decides almost every case: the sign of the float determinant is
    kept when it exceeds :data:`ndtree._tolerances.CCW_ERRBOUND_A` times the sum of
    the products' magnitudes (Shewchuk's error bound A) and that sum exceeds the
    underflow guard :data:`ndtree._tolerances.FILTER_TINY`; the rest are
    evaluated exactly with rationals.  Triples whose differences are beyond 1e100 or
    below 1e-100 are first scaled by an exact power of two each (the bound is
    relative, so it holds for the scaled values).

    Parameters
    ----------
    a, b, c : (..., 2) array_like
        The points, broadcast against each other.

    Returns
    -------
    (...) int64 ndarray
        +1 where ``a, b, c`` turn counter-clockwise, -1 clockwise, 0 collinear.

    References
    ----------
    J. R. Shewchuk, "Adaptive Precision Floating-Point Arithmetic and Fast Robust
    Geometric Predicates", Discrete Comput. Geom. 18 (1997).
    """
    a, b, c = (np.asarray(x, dtype=np.float64) for x in (a, b, c))
    a, b, c = np.broadcast_arrays(a, b, c)
    shape = a.shape[:-1]
    with np.errstate(over="ignore", invalid="ignore"):
        acx = a[..., 0] - c[..., 0]
        bcx = b[..., 0] - c[..., 0]
        acy = a[..., 1] - c[..., 1]
        bcy = b[..., 1] - c[..., 1]
    # an exact power-of-two scaling per triple keeps the products in range (the
    # filter's bound is relative, so it holds for the scaled values)
    big = np.maximum(np.maximum(np.abs(acx), np.abs(bcx)), np.maximum(np.abs(acy), np.abs(bcy)))
    if big.size and (np.max(big) > 1e100 or np.min(big[big > 0], initial=1.0) < 1e-100):
        e = np.frexp(np.where(big > 0, big, 1.0))[1]
        acx, bcx, acy, bcy = (np.ldexp(v, -e) for v in (acx, bcx, acy, bcy))
    left = acx * bcy
    right = acy * bcx
    det = left - right
    detsum = np.abs(left) + np.abs(right)
    with np.errstate(invalid="ignore"):
        sure = (np.abs(det) > CCW_ERRBOUND_A * detsum) & (detsum > FILTER_TINY)
    sign = np.sign(det).astype(np.int64)
    doubt = np.flatnonzero(~sure.ravel())
    if doubt.size:
        A, B, C = (x.reshape(-1, 2) for x in (a, b, c))
        flat = sign.reshape(-1)
        for i in doubt:
            ax, ay = Fraction(float(A[i, 0])), Fraction(float(A[i, 1]))
            v = ((Fraction(float(B[i, 0])) - ax) * (Fraction(float(C[i, 1])) - ay)
                 - (Fraction(float(B[i, 1])) - ay) * (Fraction(float(C[i, 0])) - ax))
            flat[i] = (v > 0) - (v < 0)
        sign = flat.reshape(shape)
    return sign
