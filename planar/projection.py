"""Planar point sets given in 3-D: the best-fit plane and 2-D coordinates in it.

:func:`to_plane` is what lets the 2-D suite take, say, the vertices of a flat
``trimesh.Trimesh``: it returns 2-D coordinates and the ``plane = (origin,
basis)`` that lifts them back (``origin + p2 @ basis``), which the planar
builders store as ``tri.plane`` and the exports (:mod:`ndtree.export`) use.

The coordinate frame is chosen so that it is exact where it can be:

* the normal of a plane in which one coordinate is constant is that axis
  exactly, and the basis then consists of the other two axes, so the 2-D
  coordinates of points on ``z = c`` are their ``x`` and ``y``, bitwise;
* otherwise the normal is the singular vector of the centred points with the
  smallest singular value (the least-squares plane);
* the normal's largest component ``k`` (in absolute value; the first of equals)
  is positive; ``basis[0]`` is the next coordinate axis ``(k + 1) % 3``
  projected onto the plane and normalised (its projection has length at least
  ``sqrt(2/3)``); ``basis[1] = normal x basis[0]``, so the frame ``(basis[0],
  basis[1], normal)`` is right-handed and, for a plane with constant
  coordinate ``k``, is the cyclic axis triple (``x = c``: ``y, z``; ``y = c``:
  ``z, x``; ``z = c``: ``x, y``);
* ``origin`` is the point of the plane nearest the coordinate origin, so that
  a plane through the coordinate origin keeps coordinates unshifted.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ndtree._input import as_points, format_rows

__all__ = ["PlaneFit", "fit_plane", "to_plane", "lift", "PLANARITY_RTOL"]

#: Default planarity tolerance of :func:`to_plane`, relative to the extent of the
#: points (the largest coordinate range).  Points that were computed on a plane
#: in float64 (rotated, transformed, read from text with 15+ digits) are off it
#: by some ulps of their coordinates, around 1e-16 relative; 1e-9 leaves seven
#: orders of magnitude for accumulated rounding, while still rejecting anything
#: visibly bent.  float32 data (STL files, many mesh formats) is off by ~1e-7
#: relative: pass ``tol`` (an absolute distance) or ``project=True`` for it.
PLANARITY_RTOL = 1e-9


class PlaneFit(NamedTuple):
    """The best-fit plane of a 3-D point set.

    origin : (3,) float64
        The point of the plane nearest the coordinate origin.
    basis : (2, 3) float64
        Orthonormal in-plane directions; ``origin + p2 @ basis`` lifts 2-D coordinates.
    normal : (3,) float64
        Unit normal, ``cross(basis[0], basis[1])``.
    max_residual : float
        Largest distance of a point from the plane.
    """
    origin: np.ndarray
    basis: np.ndarray
    normal: np.ndarray
    max_residual: float


def _frame(normal: np.ndarray):
    """Sign-normalised normal and the basis described in the module docstring."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    if n[np.argmax(np.abs(n))] < 0:
        n = -n
    k = int(np.argmax(np.abs(n)))
    j = (k + 1) % 3                        # cyclically after the normal's dominant axis
    b0 = np.zeros(3)
    b0[j] = 1.0
    b0 -= n[j] * n                         # (no -0.0 entries for axis normals)
    b0 /= np.linalg.norm(b0)
    b1 = np.cross(n, b0)
    b1 /= np.linalg.norm(b1)
    return n, np.stack([b0, b1])


def _residuals(P: np.ndarray, origin: np.ndarray, normal: np.ndarray) -> np.ndarray:
    return np.abs((P - origin) @ normal)


def fit_plane(points3d) -> PlaneFit:
    """Least-squares plane of ``points3d (n, 3)``, by SVD of the centred points.

    A plane with a constant coordinate (all ``z`` equal, say) is recognised
    exactly: its normal is that axis and its residual 0.  Fewer than three
    points, or collinear ones, lie on many planes; one of them is returned.
    The frame follows the rules of the module docstring.

    Parameters
    ----------
    points3d : (n, 3) array_like of float64, n >= 1
        Finite points; duplicates allowed; not modified.

    Returns
    -------
    PlaneFit
        ``origin (3,)``, ``basis (2, 3)``, ``normal (3,)`` (all float64) and
        ``max_residual``, the largest distance of a point from the plane.

    Raises
    ------
    ValueError
        ``points3d`` is not an ``(n, 3)`` array of finite real numbers with
        ``n >= 1``.

    Examples
    --------
    >>> import numpy as np
    >>> fit = fit_plane([[0.0, 0.0, 2.0], [1.0, 0.0, 2.0], [0.0, 1.0, 2.0]])
    >>> fit.normal.tolist(), fit.basis.tolist(), fit.origin.tolist(), fit.max_residual
    ([0.0, 0.0, 1.0], [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [0.0, 0.0, 2.0], 0.0)
    >>> fit = fit_plane([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])   # x + y + z = 1
    >>> np.round(fit.normal * np.sqrt(3), 12).tolist(), round(fit.max_residual, 12)
    ([1.0, 1.0, 1.0], 0.0)
    """
    P = as_points(points3d, min_points=1, dim=3, allow_duplicates=True, name="points3d")
    const = np.flatnonzero(np.ptp(P, axis=0) == 0)
    if const.size:                                  # exactly axis-aligned
        k = int(const[0])
        n = np.zeros(3)
        n[k] = 1.0
        n, basis = _frame(n)
        origin = np.zeros(3)
        origin[k] = P[0, k]
        return PlaneFit(origin, basis, n, 0.0)
    # work in units of the extent, centred: no overflow, no cancellation in the SVD
    centre = P.mean(axis=0)
    scale = float(np.ptp(P, axis=0).max())
    A = (P - centre) / scale
    R = np.linalg.qr(A, mode="r") if len(A) > 3 else A   # same right singular vectors, 3 x 3
    R = np.vstack([R, np.zeros((3 - len(R), 3))]) if len(R) < 3 else R
    _, _, vt = np.linalg.svd(R)
    n, basis = _frame(vt[2])
    origin = float(centre @ n) * n
    return PlaneFit(origin, basis, n, float(_residuals(P, origin, n).max()))


def lift(points2d, plane) -> np.ndarray:
    """``origin + points2d @ basis``: 2-D coordinates back in 3-D.

    The inverse of :func:`to_plane` on the plane: the lifted points are the
    projections of the original points onto it.

    Parameters
    ----------
    points2d : (n, 2) array_like of float64
        Coordinates in the plane.
    plane : (origin (3,), basis (2, 3))
        As :func:`to_plane` returns it (or :class:`PlaneFit`'s first two fields).

    Returns
    -------
    (n, 3) float64
        A new array.

    Examples
    --------
    >>> lift([[3.0, 4.0]], ([0.0, 0.0, 5.0], [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])).tolist()
    [[3.0, 4.0, 5.0]]
    """
    origin, basis = np.asarray(plane[0], dtype=np.float64), np.asarray(plane[1], dtype=np.float64)
    return origin + np.asarray(points2d, dtype=np.float64) @ basis


def check_project(project):
    """``project`` must be a bool (``True`` / ``False``, numpy's too): any other value,
    a string such as ``'no'`` included, would be read by its truthiness."""
    if not isinstance(project, (bool, np.bool_)):
        raise ValueError(f"project must be True or False, got {project!r}")
    return bool(project)


#: Distances equal to this relative precision rank as ties (ordered by row): the
#: residuals of symmetric points differ only by the rounding of the plane fit.
TIE_RTOL = 1e-9


def _worst_first(dist, rows):
    """``rows`` by decreasing ``dist``, ties (equal within :data:`TIE_RTOL` of the
    largest) by increasing row: an order that does not depend on the rounding of the
    linear algebra."""
    d = dist[rows]
    top = float(d.max()) if len(d) else 0.0
    key = np.round(d / (top * TIE_RTOL)) if top > 0 else d
    return rows[np.lexsort((rows, -key))]


def to_plane(points, *, project: bool = False, tol: float | None = None):
    """2-D coordinates of ``points`` and the plane they came from.

    Parameters
    ----------
    points : (n, 2) or (n, 3) array_like, or a trimesh object (its vertices)
    project : bool
        3-D input only: project points that are off the plane onto it instead
        of raising.
    tol : float, optional
        Largest distance (in the units of the points) a point may have from the
        best-fit plane.  Default: :data:`PLANARITY_RTOL` times the extent (the
        largest coordinate range).

    Returns
    -------
    points2d : (n, 2) float64
        2-D input: a validated copy, unchanged.  3-D input: ``(p - origin) @ basis.T``.
    plane : (origin (3,), basis (2, 3)) or None
        None for 2-D input; else as in :class:`PlaneFit`, ``origin + points2d @ basis``
        being the projections of the points onto the plane.

    Raises
    ------
    ValueError
        For other dimensions; and for 3-D points farther than ``tol`` from
        their best-fit plane (unless ``project``), naming the rows (worst first)
        and their distances (ties by row); and for ``project`` other than True / False.

    Examples
    --------
    >>> p2, plane = to_plane([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> plane is None, p2.shape
    (True, (3, 2))
    >>> p2, plane = to_plane([[0.0, 0.0, 5.0], [3.0, 0.0, 5.0], [0.0, 4.0, 5.0]])
    >>> p2.tolist(), plane[0].tolist()
    ([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]], [0.0, 0.0, 5.0])
    >>> to_plane([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    Traceback (most recent call last):
    ...
    ValueError: points are not coplanar: 4 of 4 lie farther than 1e-09 (1e-09 x extent 1) from their best-fit plane; worst rows 0, 1, 2, 3 at distances 0.433, 0.144, 0.144, 0.144; pass project=True to project them onto it, or a larger tol
    """
    check_project(project)
    P = as_points(points, min_points=1, allow_duplicates=True)
    d = P.shape[1]
    if d == 2:
        return P, None
    if d != 3:
        raise ValueError(f"points must be 2-D or 3-D for a planar triangulation, got shape {P.shape}")
    fit = fit_plane(P)
    extent = float(np.ptp(P, axis=0).max())
    if tol is None:
        limit = PLANARITY_RTOL * extent
        how = f"{PLANARITY_RTOL:g} x extent {extent:g}"
    else:
        limit = float(tol)
        if not (limit >= 0 and np.isfinite(limit)):
            raise ValueError(f"tol must be a finite distance >= 0, got {tol!r}")
        how = "tol"
    if not project and fit.max_residual > limit:
        dist = _residuals(P, fit.origin, fit.normal)
        bad = np.flatnonzero(dist > limit)
        bad = _worst_first(dist, bad)
        shown = bad[:5]
        raise ValueError(
            f"points are not coplanar: {bad.size} of {len(P)} lie farther than {limit:.3g} "
            f"({how}) from their best-fit plane; worst rows {format_rows(bad)} at distances "
            + ", ".join(f"{dist[i]:.3g}" for i in shown) + (", ..." if bad.size > 5 else "")
            + "; pass project=True to project them onto it, or a larger tol")
    points2d = (P - fit.origin) @ fit.basis.T
    return np.ascontiguousarray(points2d), (fit.origin, fit.basis)
