"""Input checks and small helpers shared by the baselines: the float64 diameter check,
the exact convex hull (refusing collinear input), triangle adjacency and the
``stats`` record every baseline returns.
"""
from __future__ import annotations

import time

import numpy as np

from ndtree._input import format_rows

from ..domain import convex_hull_ccw

def require_finite_diameter(P: np.ndarray, what: str) -> None:
    """Refuse points whose diameter overflows float64 (e.g. coordinates of opposite
    signs near 1.8e308): their triangulation's edge lengths and total length have no
    float64 value, so no result could state them; halving first keeps the test itself
    finite.

    Parameters
    ----------
    P : (n, 2) ndarray
        Checked, finite points.
    what : str
        The caller's name, for the message.

    Returns
    -------
    None
        Returns only when the diameter is a finite float64.

    Raises
    ------
    ValueError
        The diameter exceeds the largest float64; names the extreme rows.
    """
    lo, hi = P.min(axis=0), P.max(axis=0)
    with np.errstate(over="ignore"):
        half = np.hypot(*(hi * 0.5 - lo * 0.5))
    if not half <= np.finfo(np.float64).max / 2:
        i = [int(np.argmin(P[:, 0])), int(np.argmax(P[:, 0])), int(np.argmin(P[:, 1])), int(np.argmax(P[:, 1]))]
        raise ValueError(f"{what}: the points' diameter (2 * {float(half):.3g}) overflows float64, "
                         f"so edge lengths have no float64 value; extreme rows {format_rows(np.unique(i))}; "
                         "scale the points down by a power of two (exact)")


def hull_or_raise(P: np.ndarray, what: str) -> np.ndarray:
    """The exact convex hull of ``P``, refusing collinear points (no triangulation).

    Parameters
    ----------
    P : (n, 2) ndarray
        Checked, finite points.
    what : str
        The caller's name, for the message.

    Returns
    -------
    (h,) ndarray
        Row indices of the hull's vertices, counter-clockwise
        (:func:`~planar.domain.convex_hull_ccw`).

    Raises
    ------
    ValueError
        All points are collinear.
    """
    hull = convex_hull_ccw(P)
    if len(hull) < 3:
        raise ValueError(f"{what}: all {len(P)} points are collinear (the point set has no area), "
                         f"so there is no triangulation; first points: rows {format_rows(np.arange(len(P)))}")
    return hull


def triangle_neighbours(T: np.ndarray, n: int) -> np.ndarray:
    """Adjacency of a counter-clockwise triangle mesh.

    Parameters
    ----------
    T : (m, 3) int ndarray
        Triangles, counter-clockwise, as rows of vertex indices.
    n : int
        Number of vertices (indices are below ``n``).

    Returns
    -------
    N : (m, 3) intp ndarray
        ``N[t, k]`` the triangle across the edge opposite vertex ``T[t, k]``, -1 on the
        boundary.

    Raises
    ------
    RuntimeError
        A directed edge occurs twice (the triangles are not a consistently oriented
        mesh).
    """
    m = len(T)
    u = np.concatenate([T[:, 1], T[:, 2], T[:, 0]]).astype(np.int64)
    v = np.concatenate([T[:, 2], T[:, 0], T[:, 1]]).astype(np.int64)
    key = u * n + v
    order = np.argsort(key)
    ks = key[order]
    if ks.size > 1 and np.any(ks[1:] == ks[:-1]):
        raise RuntimeError("inconsistent triangulation: a directed edge is used twice")
    twin = v * n + u
    pos = np.minimum(np.searchsorted(ks, twin), max(ks.size - 1, 0))
    hit = ks[pos] == twin
    nb = np.where(hit, order[pos] % m, -1)
    return nb.reshape(3, m).T.astype(np.intp)


def baseline_stats(variant, n, t0, **more):
    """The ``stats`` dict of a baseline's result.

    Parameters
    ----------
    variant : str
        The builder's name.
    n : int
        Number of input points.
    t0 : float
        ``time.perf_counter()`` at the builder's start.
    **more
        Builder-specific entries, appended in the order given.

    Returns
    -------
    dict
        ``variant``, ``n``, ``steiner`` (always 0: the baselines add no points),
        ``time`` (seconds since ``t0``), then ``more``.
    """
    out = {"variant": variant, "n": int(n), "steiner": 0, "time": time.perf_counter() - t0}
    out.update(more)
    return out
