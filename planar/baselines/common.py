"""Input checks and small helpers shared by the baselines: the float64 diameter check,
the exact convex hull (refusing collinear input), triangle adjacency and the
``stats`` record every baseline returns.
"""
from __future__ import annotations

import time

import numpy as np

from ndtree._input import format_rows

from ..domain import convex_hull_ccw


# ----------------------------------------------------------------------------- shared helpers

def require_finite_diameter(P: np.ndarray, what: str) -> None:
    """Refuse points whose diameter overflows float64 (e.g. coordinates of opposite
    signs near 1.8e308): their triangulation's edge lengths and total length have no
    float64 value, so no result could state them; halving first keeps the test itself
    finite."""
    lo, hi = P.min(axis=0), P.max(axis=0)
    with np.errstate(over="ignore"):
        half = np.hypot(*(hi * 0.5 - lo * 0.5))
    if not half <= np.finfo(np.float64).max / 2:
        i = [int(np.argmin(P[:, 0])), int(np.argmax(P[:, 0])), int(np.argmin(P[:, 1])), int(np.argmax(P[:, 1]))]
        raise ValueError(f"{what}: the points' diameter (2 * {float(half):.3g}) overflows float64, "
                         f"so edge lengths have no float64 value; extreme rows {format_rows(np.unique(i))}; "
                         "scale the points down by a power of two (exact)")


def hull_or_raise(P: np.ndarray, what: str) -> np.ndarray:
    hull = convex_hull_ccw(P)
    if len(hull) < 3:
        raise ValueError(f"{what}: all {len(P)} points are collinear (the point set has no area), "
                         f"so there is no triangulation; first points: rows {format_rows(np.arange(len(P)))}")
    return hull


def triangle_neighbours(T: np.ndarray, n: int) -> np.ndarray:
    """``N (m, 3)``: triangle across the edge opposite vertex ``k`` of each CCW triangle,
    -1 on the boundary.  Raises RuntimeError if a directed edge occurs twice."""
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
    out = {"variant": variant, "n": int(n), "steiner": 0, "time": time.perf_counter() - t0}
    out.update(more)
    return out
