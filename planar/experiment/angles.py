"""``python -m planar experiment angles``: the triangle angles of every method.

For every variant in :data:`planar.VARIANTS` (the quadtree variants and, where
registered, the angle-bounded (Theorem 4) and nonobtuse (Theorem 5) ones), the
Delaunay baseline and Shewchuk's Triangle quality meshes (switches ``q30`` and
``q33``, when the ``triangle`` package is installed) on the same points: Steiner
points, min and max angle over every triangle, total length (and its ratio to
``basic``, Delaunay and the MST), time.  Writes CSV, JSON and two PNGs: angle
histograms per method and Steiner points against n.

Examples::

    python -m planar experiment angles                 # uniform points, n = 1000, 10000
    python -m planar experiment angles --points my.node
"""
from __future__ import annotations

import csv
import json
import os
import sys
import time

import numpy as np

__all__ = ["run_angles", "ANGLE_SIZES", "QUICK_ANGLE_SIZES"]

ANGLE_SIZES = (1000, 10000)
QUICK_ANGLE_SIZES = (200, 1000)
COLUMNS = ("method", "n", "status", "steiner", "steiner_per_n", "triangles", "min_angle", "max_angle",
           "length", "length/basic", "length/delaunay", "length/mst", "area/hull", "seconds", "note")


def covered_area(tri, chunk=1 << 16):
    """Total area of the triangles of ``tri``.

    Parameters
    ----------
    tri : PlanarTriangulation
        Any triangulation with ``points`` and ``simplices``.
    chunk : int
        Triangles summed at a time (bounds the temporary memory).

    Returns
    -------
    float
    """
    P, T = tri.points, tri.simplices
    tot = 0.0
    for i in range(0, len(T), chunk):
        V = P[T[i:i + chunk]]
        tot += 0.5 * float(np.abs((V[:, 1, 0] - V[:, 0, 0]) * (V[:, 2, 1] - V[:, 0, 1])
                                  - (V[:, 1, 1] - V[:, 0, 1]) * (V[:, 2, 0] - V[:, 0, 0])).sum())
    return tot


def _triangle_quality(pts, switch):
    import triangle
    t0 = time.perf_counter()
    r = triangle.triangulate({"vertices": pts}, "Q" + switch)
    dt = time.perf_counter() - t0
    from ..result import PlanarTriangulation, orient_triangles
    V = np.asarray(r["vertices"], dtype=np.float64)
    if len(V) < len(pts) or not np.array_equal(V[:len(pts)], pts):  # pragma: no cover - Triangle keeps input order
        raise RuntimeError("Triangle reordered the input points")
    T = orient_triangles(V, r["triangles"])
    return PlanarTriangulation(V, T, len(pts), variant=f"triangle-{switch}"), dt


def _methods():
    import planar
    out = [(v, lambda p, v=v: planar.triangulate(p, v)) for v in planar.VARIANTS]
    out.append(("delaunay", planar.delaunay))
    try:
        import triangle  # noqa: F401
        out += [("triangle-q30", lambda p: _triangle_quality(p, "q30")),
                ("triangle-q33", lambda p: _triangle_quality(p, "q33"))]
    except ImportError:
        print("triangle is not installed (pip install triangle): the Triangle q30/q33 rows are skipped",
              file=sys.stderr)
    return out


def _hull_area(P):
    from ..domain import convex_hull_ccw
    h = P[convex_hull_ccw(P)]
    return 0.5 * abs(float(np.sum(h[:, 0] * np.roll(h[:, 1], -1) - np.roll(h[:, 0], -1) * h[:, 1])))


def _measure_method(name, fn, P, hull):
    """One method on ``P``: its row, and its angles (``None`` if it rejected the points)."""
    row = dict(method=name, n=len(P), status="ok", note="")
    t0 = time.perf_counter()
    try:
        res = fn(P)
    except ValueError as exc:
        row.update(status="error", note=str(exc)[:120])
        return row, None, None
    tri, dt = res if isinstance(res, tuple) else (res, time.perf_counter() - t0)
    ang = tri.angles()
    row.update(steiner=tri.n_steiner, steiner_per_n=tri.n_steiner / len(P),
               triangles=len(tri.simplices), min_angle=float(ang.min()), max_angle=float(ang.max()),
               length=tri.total_edge_length, seconds=dt,
               # covered area over the hull's (Theorem 5: O(1) for nonobtuse)
               **{"area/hull": covered_area(tri) / hull if hull > 0 else float("inf")})
    return row, tri, ang


def _measure_set(methods, P, rows, hist):
    """Every method on ``P``: rows appended to ``rows``, histograms to ``hist``; then the
    length ratios of the measured rows of this size."""
    import ndtree
    mst = ndtree.mst_length(P)
    hull = _hull_area(P)
    base = {}
    for name, fn in methods:
        row, tri, ang = _measure_method(name, fn, P, hull)
        rows.append(row)
        if tri is None:
            continue
        base[name] = tri.total_edge_length
        hist.setdefault(name, {})[len(P)] = np.histogram(ang.ravel(), bins=90, range=(0, 180))[0]
    for row in rows:
        if row["n"] == len(P) and row["status"] == "ok":
            for ref, key in (("basic", "length/basic"), ("delaunay", "length/delaunay")):
                row[key] = row["length"] / base[ref] if ref in base else float("nan")
            row["length/mst"] = row["length"] / mst


def _write(rows, hist, out):
    with open(os.path.join(out, "angles.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)
    with open(os.path.join(out, "angles.json"), "w") as fh:
        json.dump({"rows": rows, "histograms": {m: {str(n): h.tolist() for n, h in d.items()}
                                                 for m, d in hist.items()}}, fh, indent=1, default=float)


def run_angles(points_by_n: dict, out: str, *, plot: bool = True, quiet: bool = False) -> dict:
    """Measure every method on each point set; write CSV, JSON (and PNGs) to ``out``.

    The methods are every variant of :data:`planar.VARIANTS`, Delaunay and, when the
    ``triangle`` package is installed, Triangle's quality meshes ``q30`` and ``q33``.
    A method that rejects the points (``ValueError``) gets ``status="error"``.

    Parameters
    ----------
    points_by_n : dict
        ``n -> points (n, 2)``.
    out : str
        Output folder (created): ``angles.csv``, ``angles.json``, ``angles_hist.png``,
        ``angles_steiner.png``.
    plot : bool
        Draw the PNGs (needs matplotlib).
    quiet : bool
        Do not print the table.

    Returns
    -------
    dict
        ``rows`` (one per method and size, :data:`COLUMNS`) and ``histograms``
        (``method -> n -> counts`` of the angles in 2-degree bins).

    References
    ----------
    Eppstein, Approximating the Minimum Weight Steiner Triangulation, Theorem 4
    (angle-bounded) and Theorem 5 (nonobtuse).
    """
    os.makedirs(out, exist_ok=True)
    rows, hist = [], {}
    methods = _methods()
    for n, P in points_by_n.items():
        _measure_set(methods, P, rows, hist)
    _write(rows, hist, out)
    if not quiet:
        print(format_rows(rows))
    if plot:
        _plot(rows, hist, out)
    return {"rows": rows, "histograms": hist}


def format_rows(rows) -> str:
    """The rows of :func:`run_angles` as an aligned text table.

    Parameters
    ----------
    rows : list of dict

    Returns
    -------
    str
    """
    head = f"{'method':>14} {'n':>7} {'Steiner':>8} {'S/n':>6} {'min°':>7} {'max°':>7} " \
           f"{'L/basic':>8} {'L/Del':>6} {'L/MST':>6} {'A/hull':>7} {'time s':>7}"
    lines = [head]
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"{r['method']:>14} {r['n']:>7}  {r['status']}: {r['note'][:60]}")
            continue
        lines.append(f"{r['method']:>14} {r['n']:>7} {r['steiner']:>8} {r['steiner_per_n']:>6.2f} "
                     f"{r['min_angle']:>7.2f} {r['max_angle']:>7.2f} {r.get('length/basic', float('nan')):>8.3f} "
                     f"{r.get('length/delaunay', float('nan')):>6.3f} {r['length/mst']:>6.2f} "
                     f"{r['area/hull']:>7.2f} {r['seconds']:>7.2f}")
    return "\n".join(lines)


def _plot(rows, hist, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    methods = list(hist)
    nmax = max(max(d) for d in hist.values())
    fig, axes = plt.subplots(len(methods), 1, figsize=(7, 1.3 * len(methods) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    edges = np.linspace(0, 180, 91)
    for ax, m in zip(axes, methods):
        h = hist[m].get(nmax, next(iter(hist[m].values())))
        ax.bar(edges[:-1], h / max(h.sum(), 1), width=2.0, align="edge", color="#1f77b4")
        for a in (36, 80, 90):
            ax.axvline(a, color="grey", lw=0.6, ls=":")
        ax.set_ylabel(m, rotation=0, ha="right", fontsize=8)
        ax.set_yticks([])
    axes[-1].set_xlabel(f"triangle angle (degrees), n = {nmax}; dotted: 36, 80, 90")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "angles_hist.png"), dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4))
    for m in methods:
        pts = sorted((r["n"], r["steiner"]) for r in rows if r["method"] == m and r["status"] == "ok")
        if pts:
            ax.plot(*zip(*pts), marker="o", label=m)
    ax.set_xscale("log")
    ax.set_yscale("symlog")
    ax.set_xlabel("n")
    ax.set_ylabel("Steiner points")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "angles_steiner.png"), dpi=110)
    plt.close(fig)


def main(args) -> int:
    """Entry point from ``python -m planar experiment angles``.

    Uniform random points of the sizes ``--sizes`` (default :data:`ANGLE_SIZES`,
    with ``--quick`` :data:`QUICK_ANGLE_SIZES`) drawn with the first seed, or the
    points of ``--points``.

    Parameters
    ----------
    args : argparse.Namespace
        The options of :func:`planar.experiment.cli.configure_parser`.

    Returns
    -------
    int
        Exit status: 0, or 2 if the points were rejected (``ValueError``).
    """
    sizes = [v for sub in args.sizes for v in sub] if args.sizes else None
    seed = args.seeds[0][0] if args.seeds else 0
    try:
        if getattr(args, "points", None):
            from ..pointfile import read_points
            P = read_points(args.points)
            points_by_n = {len(P): P}
            label = os.path.splitext(os.path.basename(args.points))[0]
        else:
            sizes = sizes or (QUICK_ANGLE_SIZES if args.quick else ANGLE_SIZES)
            rng = np.random.default_rng(seed)
            points_by_n = {n: rng.random((n, 2)) for n in sizes}
            label = "angles"
        out = args.out or os.path.join("results", "planar", label)
        run_angles(points_by_n, out, plot=not args.no_plot, quiet=args.quiet)
    except ValueError as exc:
        print(f"python -m planar experiment angles: {exc}", file=sys.stderr)
        return 2
    return 0
