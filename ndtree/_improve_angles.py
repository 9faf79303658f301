"""Angles of simplices given by their vertex coordinates: the triangle angles (d = 2)
and the dihedral angles (d = 3) that :func:`ndtree.improve.improve` reports and, with
``dihedral=``, bounds.  Each simplex is first translated to its first vertex and
scaled by a power of two (exact) so that coordinates near 1e200 or 1e-200 neither
overflow nor underflow; angles are ``atan2(|sin|, cos)`` of the scaled vectors,
accurate to ~1e-13 degrees also near 0 and 180.
"""
from __future__ import annotations

import numpy as np

from ._threads import run

__all__ = ["simplex_angles", "TET_EDGES", "CHUNK"]

#: The edges of a tetrahedron ``(p0, p1, p2, p3)`` in the column order of
#: :func:`simplex_angles` for d = 3: the dihedral angle at edge ``(i, j)``.
TET_EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))

#: Simplices per chunk of the callers' loops (a few MB of temporaries).
CHUNK = 1 << 18

#: Simplices per chunk of :func:`angle_range` (temporaries that stay in cache).
RANGE_CHUNK = 1 << 14


def _scaled(X):
    """``X - X[:, :1]`` times a power of two per simplex, the largest entry in [0.5, 1)
    (a multiplication by the power, exact, where it is a normal float; ``ldexp``
    otherwise)."""
    D = X - X[:, :1]
    big = np.abs(D.reshape(len(D), -1)).max(axis=1)
    big[~(big > 0) | ~np.isfinite(big)] = 1.0
    e = np.frexp(big)[1]
    if len(e) and (e.min() < -1000 or e.max() > 1000):
        return np.ldexp(D, -e[:, None, None])
    D *= np.ldexp(1.0, -e)[:, None, None]
    return D


def _unit_power(x, y, z):
    """The vectors ``(x, y, z)`` (component arrays), scaled by a power of two per row
    (largest component in [0.5, 1)) when some are small enough for the products that
    follow to underflow; as they are otherwise."""
    big = np.maximum(np.maximum(np.abs(x), np.abs(y)), np.abs(z))
    if not len(big) or big.min() > 1e-100:
        return x, y, z
    big[~(big > 0)] = 1.0
    e = -np.frexp(big)[1]
    return np.ldexp(x, e), np.ldexp(y, e), np.ldexp(z, e)


def triangle_angles_of(X):
    """Angles ``(m, 3)`` in degrees of triangles ``X (m, 3, 2)``; column ``i`` is the
    angle at vertex ``i``."""
    D = _scaled(np.asarray(X, dtype=np.float64))
    out = np.empty((len(D), 3))
    for i in range(3):
        e1 = D[:, (i + 1) % 3] - D[:, i]
        e2 = D[:, (i + 2) % 3] - D[:, i]
        cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        out[:, i] = np.degrees(np.arctan2(np.abs(cross), np.einsum("ij,ij->i", e1, e2)))
    return out


def dihedral_angles_of(X):
    """Dihedral angles ``(m, 6)`` in degrees of tetrahedra ``X (m, 4, 3)``, at the edges
    :data:`TET_EDGES`: ``180 - `` the angle between the outward normals of the two
    faces through the edge (the faces opposite the other two vertices)."""
    D = _scaled(np.asarray(X, dtype=np.float64))
    c = [[D[:, i, a] for a in range(3)] for i in range(4)]      # c[vertex][axis], (m,)
    normals = []
    for k in range(4):
        a, b, q = (j for j in range(4) if j != k)
        u = [c[b][t] - c[a][t] for t in range(3)]
        w = [c[q][t] - c[a][t] for t in range(3)]
        n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
        inward = sum(n[t] * (c[k][t] - c[a][t]) for t in range(3)) > 0
        flip = np.where(inward, -1.0, 1.0)
        normals.append(_unit_power(*(n[t] * flip for t in range(3))))
    out = np.empty((len(D), 6))
    for col, (i, j) in enumerate(TET_EDGES):
        k, l = (m for m in range(4) if m not in (i, j))
        (ax, ay, az), (bx, by, bz) = normals[k], normals[l]
        sin = np.sqrt((ay * bz - az * by) ** 2 + (az * bx - ax * bz) ** 2 + (ax * by - ay * bx) ** 2)
        out[:, col] = 180.0 - np.degrees(np.arctan2(sin, ax * bx + ay * by + az * bz))
    return out


def simplex_angles(X):
    """The angles of simplices ``X (m, d+1, d)``: triangle angles ``(m, 3)`` for d = 2,
    dihedral angles ``(m, 6)`` for d = 3 (ValueError for other d)."""
    X = np.asarray(X, dtype=np.float64)
    d = X.shape[-1]
    if d == 2:
        return triangle_angles_of(X)
    if d == 3:
        return dihedral_angles_of(X)
    raise ValueError(f"angles are defined here for d = 2 (triangle angles) and d = 3 "
                     f"(dihedral angles), got d = {d}")


def angle_range(P, S):
    """``(min, argmin simplex, max, argmax simplex)`` of :func:`simplex_angles` over the
    simplices ``S`` of points ``P``, in chunks on threads (:mod:`ndtree._threads`);
    ``(nan, -1, nan, -1)`` without simplices."""
    def chunk(c0):
        A = simplex_angles(np.take(P, S[c0:c0 + RANGE_CHUNK], axis=0))
        a_min, a_max = A.min(axis=1), A.max(axis=1)
        k, m = int(np.argmin(a_min)), int(np.argmax(a_max))
        return float(a_min[k]), c0 + k, float(a_max[m]), c0 + m

    parts = run(chunk, range(0, len(S), RANGE_CHUNK), work=len(S))
    if not parts:
        return float("nan"), -1, float("nan"), -1
    lo = min(parts, key=lambda p: (p[0], p[1]))
    hi = max(parts, key=lambda p: (p[2], -p[3]))
    return lo[0], lo[1], hi[2], hi[3]
