"""The experiment behind Section 4.3's conjecture: generated convex polygons, and the
comparison of their MWT, the boundary-Steiner optimum and Theorem 9's construction.
"""
from __future__ import annotations

import time

import numpy as np

from ..local_moves import improve
from ..local_moves.topology import Topology

from .boundary_mwt import mwt_boundary_steiner
from .theorem9 import triangulate_convex_polygon


POLYGON_FAMILIES = ("circle", "ellipse", "regular", "theorem8")


def convex_polygon_sample(family: str, n: int, rng=None) -> np.ndarray:
    """A convex polygon (n, 2), counter-clockwise, of one of :data:`POLYGON_FAMILIES`:

    ``circle``    n random points on the unit circle;
    ``ellipse``   n random points on an ellipse of random aspect in [0.05, 0.5];
    ``regular``   the regular n-gon (deterministic);
    ``theorem8``  Theorem 8's chain: n evenly spaced points on the unit interval raised
                  slightly -- by h x (1 - x) with h = c / n, c random in [0.05, 0.2], so
                  every raise is far below the spacing 1 / (n - 1) -- to a convex chain,
                  closed by the unit interval: an edge with the raised points above it.
                  Boundary Steiner points under the raised points give weight ~3, the MWT
                  Theta(log n).

    Parameters
    ----------
    family : str
        One of :data:`POLYGON_FAMILIES`.
    n : int >= 3
        Number of vertices.
    rng : None, int or numpy.random.Generator, optional
        Seed or generator (``numpy.random.default_rng``); ``regular`` ignores it.

    Returns
    -------
    (n, 2) float64 ndarray
        The vertices, counter-clockwise.

    Raises
    ------
    ValueError
        ``n < 3`` or an unknown family.
    """
    rng = np.random.default_rng(rng)
    if n < 3:
        raise ValueError(f"a polygon needs n >= 3 vertices, got {n}")
    if family in ("circle", "ellipse"):
        for _ in range(100):
            ang = np.sort(rng.uniform(0, 2 * np.pi, n))
            if np.all(np.diff(np.append(ang, ang[0] + 2 * np.pi)) > 1e-9):
                break
        b = 1.0 if family == "circle" else float(rng.uniform(0.05, 0.5))
        return np.column_stack([np.cos(ang), b * np.sin(ang)])
    if family == "regular":
        ang = 2 * np.pi * np.arange(n) / n
        return np.column_stack([np.cos(ang), np.sin(ang)])
    if family == "theorem8":
        h = float(rng.uniform(0.05, 0.2)) / n
        x = np.arange(n) / (n - 1)
        chain = np.column_stack([x, h * x * (1 - x)])
        return chain[np.concatenate([[0], np.arange(n - 1, 0, -1)])]
    raise ValueError(f"unknown family={family!r}; expected one of {list(POLYGON_FAMILIES)}")


def _interior_steiner(tri) -> int:
    """Steiner vertices of ``tri`` not on its boundary (no boundary edge through them)."""
    topo = Topology(np.asarray(tri.simplices, dtype=np.int64), len(tri.points))
    return int(np.count_nonzero(~topo.on_boundary[tri.n_input:]))


def conjecture_experiment(n_polygons: int = 3, sizes=(8, 16, 32), k: int = 3, seed: int = 0,
                          families=POLYGON_FAMILIES) -> list[dict]:
    """Section 4.3's conjecture, measured: on generated convex polygons compare the
    minimum weight triangulation without Steiner points (``w_mwt``, the DP with k = 0),
    the optimum with ``k`` boundary candidates per edge (``w_boundary``) and Theorem 9's
    construction (``w_theorem9``).

    One row per polygon: ``family``, ``n``, ``index``, ``k``, the three weights, the
    Steiner counts ``steiner_boundary`` and ``steiner_theorem9``, the ratios
    ``boundary_over_mwt`` (<= 1: candidates only help), ``theorem9_over_boundary`` and
    ``theorem9_over_mwt``, and the times.  ``regular`` is deterministic and gives one
    row per size.

    Each boundary optimum is also post-optimised by :func:`planar.improve`, whose
    insertion move may add interior Steiner points: ``w_improved``,
    ``improved_over_boundary``, ``interior_steiner`` (Steiner vertices of the improved
    triangulation off its boundary) and ``beats_boundary`` -- True for a
    polygon where an interior Steiner point gives a lighter triangulation than the
    boundary-Steiner optimum over the same candidates, a counterexample to the
    conjecture within that family.

    Parameters
    ----------
    n_polygons : int
        Polygons per family and size (``regular``: one).
    sizes : sequence of int
        Vertex counts.
    k : int
        Boundary candidates per edge for ``w_boundary``.
    seed : int
        Seed of the generator the polygons are drawn from.
    families : sequence of str
        Families of :func:`convex_polygon_sample`.

    Returns
    -------
    list of dict
        One row per polygon, as above.

    References
    ----------
    D. Eppstein, "Approximating the minimum weight Steiner triangulation", Discrete
    Comput. Geom. 11 (1994) 163-191: the conjecture of Section 4.3.
    """
    rng = np.random.default_rng(seed)
    rows = []
    for family in families:
        for n in sizes:
            for index in range(1 if family == "regular" else n_polygons):
                V = convex_polygon_sample(family, n, rng)
                t = time.perf_counter()
                w0 = mwt_boundary_steiner(V, 0).stats["weight"]
                t_mwt = time.perf_counter() - t
                b = mwt_boundary_steiner(V, k)
                t = time.perf_counter()
                imp = improve(b)
                t_imp = time.perf_counter() - t
                w_imp = imp.total_edge_length
                interior = _interior_steiner(imp)
                th = triangulate_convex_polygon(V)
                w9 = th.total_edge_length
                wb = b.stats["weight"]
                rows.append(dict(family=family, n=int(n), index=index, k=int(k), w_mwt=w0,
                                 w_boundary=wb, w_theorem9=w9, steiner_boundary=b.n_steiner,
                                 steiner_theorem9=th.n_steiner, boundary_over_mwt=wb / w0,
                                 theorem9_over_boundary=w9 / wb, theorem9_over_mwt=w9 / w0,
                                 time_mwt=t_mwt, time_boundary=b.stats["time"],
                                 time_theorem9=th.stats["time"], w_improved=w_imp,
                                 improved_over_boundary=w_imp / b.total_edge_length,
                                 interior_steiner=interior,
                                 beats_boundary=bool(interior and w_imp < b.total_edge_length),
                                 time_improve=t_imp))
    return rows
