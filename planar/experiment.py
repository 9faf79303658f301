"""The experiments of Section 4 ("Properties of the MWST"), and a comparison of every
planar triangulation on random points or a point file.

Run them as ``python -m planar experiment NAME`` (``--help`` lists the options):

``theorem6``  Theorem 6, MWT versus MWST.  An isosceles triangle (long sides
              ``y = 1``) whose short side ``x = y / log2 n`` is replaced by a concave
              chain (:func:`planar.constructions.theorem6`).  The exact MWT
              (:func:`~planar.constructions.theorem6_mwt`: the forced fan plus the
              convex dynamic program) has length about ``n y``; the quadtree
              triangulation -- which approximates the MWST -- has length
              ``O(y + x log n) = O(y)``.  Measured: ``MWT / quadtree`` for every
              quadtree variant, and the least-squares line
              ``MWT / quadtree = a + b n / log2 n`` (the claim: ``b > 0``, a good line),
              plus the log-log exponent of the ratio against ``n / log2 n`` (1 if the
              ratio grows like ``n / log n``).
``theorem7``  Theorem 7, MWST versus MST.  ``n`` points evenly on the unit circle.
              Measured: ``quadtree / MST`` for every variant, next to ``MWT / MST``
              (the MWT by the convex dynamic program), and the lines
              ``L / MST = a + b log2 n`` (the claim: ``b > 0`` with ``R^2`` near 1).
``theorem8``  Theorem 8, convex polygons.  ``n`` evenly spaced points of the unit
              interval raised into a convex chain.  The proof's triangulation with
              Steiner points on the base
              (:func:`~planar.constructions.theorem8_boundary_steiner`) has length
              about 3; the exact MWT grows like ``log n`` -- for this nearly flat chain
              it is about ``1 + F(n-1) / (n-1)`` with ``F(m)`` the least external
              path length of a binary tree with ``m`` leaves (the paper's recurrence,
              column ``mwt_recurrence``).  Measured: ``MWT / boundary-Steiner`` and
              its line in ``log2 n``; the quadtree variants (MWST approximations,
              Corollary 1) stay ``O(1)`` times the boundary-Steiner length.
``random``    Uniform random points in the unit square (``--dist clustered``:
              Gaussian blobs).  Every quadtree variant and the baselines
              (:func:`~planar.baselines.delaunay`; :func:`~planar.baselines.greedy`
              while ``n <= --greedy-max``): total length, ratio to Delaunay, greedy
              and the exact MST, Steiner points, triangles, min and max angle, time.
a file        The same comparison on the points of a ``.node``, ``.npy`` or text/CSV
              file (:func:`planar.pointfile.read_points`).

Quadtree variants are taken from :data:`planar.VARIANTS` at run time; a variant that
rejects an input (``ValueError``, e.g. ``basic`` on collinear points) is recorded with
``status="error"`` and the message, any other exception as ``status="failed"`` (a bug:
listed at the end, exit status 1).

Seeds.  For ``random`` a seed draws the points.  The constructions are deterministic;
there seed 0 is the construction as the paper places it, and seed ``s > 0`` applies
a rigid motion (a rotation by a random angle and a shift by a random vector in the
unit square, the same for every ``n``) before triangulating, so that no measured
trend is an artefact of the construction's alignment with the quadtree grid.  The
reference lengths (MWT, MST, boundary-Steiner) are invariant under rigid motions and
are computed once per ``n``, on the canonical placement (blank ``seed`` in
``*_runs.csv``).

Guards.  Sizes above ``--mwt-max`` (the O(n^3) dynamic program) and ``--greedy-max``
(O(n^2) memory) are skipped for those methods.  Each method walks its sizes upwards;
once a run took longer than ``--time-budget`` seconds, or is predicted to (the time
extrapolated with the growth exponent measured between the last two sizes), the
method's larger sizes are skipped.  Skipped runs stay in the files with the reason.

Output (folder ``results/planar/<name>`` by default, ``<name>`` the experiment or the
file's stem): ``<name>.csv`` (the table, full precision), ``<name>_runs.csv`` (one
line per measurement: method, n, seed, status, length, Steiner points, triangles,
angles, time), ``<name>.json`` (settings, environment, runs, table, fits, timings),
``<name>.md`` (the table and fits in Markdown) and ``<name>.png``.

Timings of the default runs on the 2-core development machine are in
``docs/planar_experiments.md``.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
import zlib

import numpy as np

from ndtree._pool import run_tasks
from ndtree._progress import Progress
from ndtree._results import write_csv, write_json
from ndtree.experiment import linear_fit

__all__ = ["run_experiment", "make_points", "placement", "measure", "build_table", "fit",
           "table_columns", "format_table", "format_fits", "format_markdown", "plot_results",
           "configure_parser", "main", "least_external_path_length", "EXPERIMENTS",
           "DEFAULT_SIZES", "QUICK_SIZES", "DEFAULT_SEEDS", "QUICK_SEEDS", "RUN_COLUMNS",
           "DISTRIBUTIONS"]

#: The named experiments and what each checks.
EXPERIMENTS = {
    "theorem6": ("Theorem 6: MWT / quadtree grows like n / log n or faster (x = y / log2 n; the "
                 "proof's bounds give Omega(n))"),
    "theorem7": "Theorem 7: quadtree / MST grows like log n on a circle, next to MWT / MST",
    "theorem8": "Theorem 8: MWT / boundary-Steiner grows like log n on a flat convex chain",
    "random": "every quadtree variant and baseline on random points",
}

#: Default sizes: the default run of each experiment takes well under a minute on
#: two cores (measured timings in docs/planar_experiments.md).
DEFAULT_SIZES = {
    "theorem6": (16, 32, 64, 128, 256, 512, 1024, 2048),
    "theorem7": (16, 32, 64, 128, 256, 512, 1024, 2048, 4096),
    "theorem8": (16, 32, 64, 128, 256, 512, 1024, 2048),
    "random": (300, 1000, 3000, 10000),
}
#: ``--quick``: a few seconds each (the tests' size).
QUICK_SIZES = {
    "theorem6": (16, 32, 64, 128, 256),
    "theorem7": (16, 32, 64, 128, 256, 512, 1024),
    "theorem8": (16, 32, 64, 128, 256),
    "random": (200, 800),
}
DEFAULT_SEEDS = {"theorem6": (0, 1, 2), "theorem7": (0, 1, 2), "theorem8": (0, 1, 2),
                 "random": (0, 1, 2)}
QUICK_SEEDS = {"theorem6": (0,), "theorem7": (0,), "theorem8": (0,), "random": (0, 1)}

DEFAULT_TIME_BUDGET = 15.0
DEFAULT_MWT_MAX = 2048
DEFAULT_GREEDY_MAX = 3000

#: Prior growth exponents of the running time (used by the guard until two sizes
#: have been timed): the DP is O(n^3); greedy sorts O(n^2) candidates.
_EXPONENT_PRIOR = {"mwt": 3.0, "greedy": 2.0}
_EXPONENT_DEFAULT = 1.3

#: Columns of ``<name>_runs.csv`` (one measurement each).
RUN_COLUMNS = ("experiment", "method", "n", "seed", "status", "length", "steiner", "triangles",
               "min_angle", "max_angle", "time_s", "note")

_CONSTRUCTIONS = ("theorem6", "theorem7", "theorem8")
_REFERENCE = {"theorem6": ("mwt",), "theorem7": ("mst", "mwt"),
              "theorem8": ("boundary_steiner", "mwt")}
_BASELINES = ("delaunay", "greedy", "mst")


# ----------------------------------------------------------------------------- points

def _uniform(n, rng):
    return rng.random((n, 2))


def _clustered(n, rng):
    k = max(2, math.ceil(n ** (1.0 / 3.0)))
    centres = 0.1 + 0.8 * rng.random((k, 2))
    return centres[rng.integers(0, k, n)] + 0.02 * rng.standard_normal((n, 2))


#: ``random`` distributions, ``(n, rng) -> (n, 2)``.
DISTRIBUTIONS = {"uniform": _uniform, "clustered": _clustered}


def placement(name: str, seed) -> tuple[float, np.ndarray]:
    """The rigid motion of seed ``seed`` for construction ``name``: ``(angle, shift)``.

    Seed 0 (or ``None``) is the identity; other seeds draw an angle in ``[0, 2 pi)``
    and a shift in ``[0, 1)^2`` that depend only on ``(seed, name)``.

    >>> placement("theorem7", 0)
    (0.0, array([0., 0.]))
    >>> placement("theorem7", 3)[0] == placement("theorem7", 3)[0] != placement("theorem7", 4)[0]
    True
    """
    if not seed:
        return 0.0, np.zeros(2)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))
    return float(rng.uniform(0.0, 2.0 * math.pi)), rng.random(2)


def _construction(name, n):
    from . import constructions as C
    if name == "theorem6":
        return C.theorem6(n, C.theorem6_x(n))
    if name == "theorem7":
        return C.theorem7(n)
    if name == "theorem8":
        return C.theorem8(n)
    raise ValueError(f"unknown construction {name!r}")


def make_points(name: str, n: int, seed=0, dist: str = "uniform") -> np.ndarray:
    """The points of one run.

    ``name`` a construction: the paper's point set, moved by :func:`placement`
    (``seed`` 0 or ``None``: as constructed).  ``name == "random"``: ``n`` points of
    ``dist`` drawn from a generator seeded by ``(seed, n, dist)``.

    >>> p = make_points("theorem7", 8, seed=0)
    >>> np.allclose(np.hypot(p[:, 0], p[:, 1]), 1.0)
    True
    >>> q = make_points("theorem7", 8, seed=1)          # rotated and shifted
    >>> np.allclose(np.linalg.norm(q[1:] - q[:-1], axis=1), np.linalg.norm(p[1:] - p[:-1], axis=1))
    True
    """
    n = int(n)
    if name == "random":
        if dist not in DISTRIBUTIONS:
            raise ValueError(f"unknown distribution {dist!r}; expected one of {', '.join(DISTRIBUTIONS)}")
        ss = np.random.SeedSequence([int(seed or 0), n, zlib.crc32(dist.encode())])
        return np.ascontiguousarray(DISTRIBUTIONS[dist](n, np.random.default_rng(ss)))
    P = _construction(name, n)
    angle, shift = placement(name, seed)
    if angle == 0.0 and not shift.any():
        return P
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s], [s, c]])
    return np.ascontiguousarray(P @ R.T + shift)


def least_external_path_length(m: int) -> int:
    """``F(m)``: the least external path length of a binary tree with ``m`` leaves
    (the sum of the leaves' depths; a complete tree attains it).

    For Theorem 8's nearly flat chain every chord is about as long as its span, so a
    triangulation is a binary tree over the ``n - 1`` chain edges and its length is
    about ``1 + (external path length) / (n - 1)``: the minimum is the paper's
    recurrence ``L(m) = m/n + min L(a) + L(b)``.

    >>> [least_external_path_length(m) for m in (1, 2, 3, 4, 5, 8)]
    [0, 2, 5, 8, 12, 24]
    """
    m = int(m)
    if m < 1:
        raise ValueError(f"m must be >= 1, got {m}")
    k = m.bit_length() - 1                  # floor(log2 m)
    return m * k + 2 * (m - (1 << k))


# ----------------------------------------------------------------------------- one measurement

def _empty_run(experiment, method, n, seed, status="ok", note=""):
    r = {c: None for c in RUN_COLUMNS}
    r.update(experiment=experiment, method=method, n=int(n), seed=seed, status=status, note=note)
    return r


def _call(method, experiment, n, P):
    """Run one method on points ``P``; returns a triangulation or a length (MST)."""
    import planar
    from . import constructions as C
    if method == "mst":
        from ndtree.emst import mst_length
        return float(mst_length(P))
    if method == "mwt":
        if experiment == "theorem6":
            return C.theorem6_mwt(P)
        if experiment == "theorem7":
            return C.theorem7_mwt(n)
        if experiment == "theorem8":
            return C.theorem8_mwt(P)
        return planar.mwt_polygon(P)
    if method == "boundary_steiner":
        return C.theorem8_boundary_steiner(P)
    if method == "delaunay":
        return planar.delaunay(P)
    if method == "greedy":
        return planar.greedy(P)
    return planar.triangulate(P, method)


def measure(experiment: str, method: str, n: int, seed=0, *, points=None, dist="uniform",
            check=False) -> dict:
    """One measurement: build ``method``'s triangulation of the experiment's points and
    return a record with :data:`RUN_COLUMNS`.

    ``method`` is a quadtree variant (:data:`planar.VARIANTS`), ``"delaunay"``,
    ``"greedy"``, ``"mst"`` (the exact EMST; only ``length``), ``"mwt"`` (exact, by
    the dynamic program) or ``"boundary_steiner"`` (Theorem 8).  ``points`` overrides
    the generated points (point files).  With ``check``, the result is validated
    (:func:`planar.check`) and the defect codes are put in ``note``.

    ``ValueError`` (an input the method rejects) gives ``status="error"``,
    ``MemoryError`` ``"skipped"``, any other exception ``"failed"``; the message is
    the ``note``.  ``time_s`` is the method's wall time alone.

    >>> r = measure("theorem7", "mst", 6)
    >>> r["status"], round(r["length"], 12)
    ('ok', 5.0)
    """
    row = _empty_run(experiment, method, n, seed)
    try:
        P = points if points is not None else make_points(experiment, n, seed, dist)
        t0 = time.perf_counter()
        res = _call(method, experiment, n, P)
        row["time_s"] = time.perf_counter() - t0
    except ValueError as exc:
        row.update(status="error", note=f"ValueError: {exc}")
        return row
    except MemoryError:
        row.update(status="skipped", note="MemoryError: out of memory")
        return row
    except Exception as exc:  # noqa: BLE001 -- a bug in a method: record it, report it loudly
        row.update(status="failed", note=f"{type(exc).__name__}: {exc}")
        return row
    if isinstance(res, float):
        row["length"] = res
        return row
    s = res.summary()
    row.update(length=float(s["total_edge_length"]), steiner=int(s["steiner"]),
               triangles=int(s["triangles"]), min_angle=float(s["min_angle"]),
               max_angle=float(s["max_angle"]))
    if check:
        from ndtree.check import check as _check, defect_codes
        defects = _check(res, P)
        if defects:
            row.update(status="failed", note="check: " + ", ".join(sorted(defect_codes(defects)))
                       + f" ({defects[0][:120]})")
    return row


def _run_task(task):
    args, kwargs = task
    return measure(*args, **kwargs)


# ----------------------------------------------------------------------------- the run

class _Group:
    """One method: its sizes, walked upwards, all seeds of a size before the next."""

    def __init__(self, method, sizes, seeds, cap=None, cap_note=""):
        self.method = method
        self.sizes = list(sizes)
        self.seeds = list(seeds)
        self.cap, self.cap_note = cap, cap_note
        self.level = 0
        self.outstanding = 0
        self.current = []
        self.timed = []          # (n, worst time) of completed sizes

    @property
    def n(self):
        return self.sizes[self.level]

    def exponent(self):
        t = [(n, s) for n, s in self.timed if s >= 0.02]
        if len(t) >= 2:
            (n0, t0), (n1, t1) = t[-2], t[-1]
            return min(3.0, max(1.0, math.log(t1 / t0) / math.log(n1 / n0)))
        return _EXPONENT_PRIOR.get(self.method, _EXPONENT_DEFAULT)


def _guard(g, rows, budget):
    """Why the sizes after the current one must be skipped, or ``None``."""
    times = [r["time_s"] for r in rows if r["status"] == "ok" and r["time_s"] is not None]
    if not times or budget is None:
        return None
    n, t = rows[0]["n"], max(times)
    g.timed.append((n, t))
    if t > budget:
        return f"guard: n={n} took {t:.1f}s > time budget {budget:g}s"
    n_next = g.sizes[g.level + 1] if g.level + 1 < len(g.sizes) else None
    if n_next is None:
        return None
    e = g.exponent()
    pred = t * (n_next / n) ** e
    if pred > budget:
        return (f"guard: predicted {pred:.1f}s > time budget {budget:g}s "
                f"(n={n} took {t:.2f}s, time ~ n^{e:.2f})")
    return None


def _execute(experiment, groups, task_kwargs, jobs, budget, progress):
    rows = []
    available = []

    def skip_rest(g, reason):
        for n in g.sizes[g.level:]:
            note = g.cap_note if (g.cap is not None and n > g.cap) else reason
            for s in g.seeds:
                rows.append(_empty_run(experiment, g.method, n, s, "skipped", note))
                progress.update(info=f"{g.method} n={n} [skipped]")
        g.level = len(g.sizes)

    def open_level(g):
        while g.level < len(g.sizes) and g.cap is not None and g.n > g.cap:
            skip_rest(g, g.cap_note)
            return
        if g.level < len(g.sizes):
            available.extend((g, s) for s in g.seeds)
            g.outstanding = len(g.seeds)

    for g in groups:
        open_level(g)

    def finish(row, g):
        rows.append(row)
        g.current.append(row)
        g.outstanding -= 1
        info = f"{row['method']} n={row['n']}" + ("" if row["seed"] is None else f" seed={row['seed']}")
        if row["status"] != "ok":
            info += f" [{row['status']}]"
        progress.update(info=info)
        if g.outstanding:
            return
        done, g.current = g.current, []
        reason = _guard(g, done, budget)
        g.level += 1
        if g.level >= len(g.sizes):
            return
        if reason is not None:
            skip_rest(g, reason)
        else:
            open_level(g)

    def pop():
        # the costliest first (largest predicted time), so that the two workers end together
        i = max(range(len(available)),
                key=lambda k: available[k][0].n ** available[k][0].exponent())
        g, seed = available.pop(i)
        return ((experiment, g.method, g.n, seed), task_kwargs(g.method, g.n, seed)), g

    def died(task):
        return _empty_run(*task[0], "skipped", "worker process died (out of memory?)")

    run_tasks(lambda: bool(available), pop, finish, _run_task, died, jobs)
    return rows


def _variants():
    import planar
    return tuple(planar.VARIANTS)


def _file_label(path):
    stem = os.path.splitext(os.path.basename(os.fspath(path)))[0]
    safe = "".join(c if (c.isalnum() or c in "-_.") else "_" for c in stem)
    return safe or "points"


def run_experiment(name: str, sizes=None, seeds=None, out=None, *, quick: bool = False,
                   plot: bool = True, jobs=None, time_budget=DEFAULT_TIME_BUDGET,
                   mwt_max=DEFAULT_MWT_MAX, greedy_max=DEFAULT_GREEDY_MAX, dist="uniform",
                   check: bool = False, quiet: bool = False, stdout=None, stderr=None) -> dict:
    """Run one experiment; print the table and fits; write CSV, JSON, Markdown and PNG.

    Parameters
    ----------
    name : str
        A key of :data:`EXPERIMENTS` or the path of a point file.
    sizes, seeds : sequence of int, optional
        Default :data:`DEFAULT_SIZES` / :data:`DEFAULT_SEEDS` (with ``quick``:
        :data:`QUICK_SIZES` / :data:`QUICK_SEEDS`).  Ignored for a point file.
    out : path, optional
        Output folder, default ``results/planar/<name>``; ``False`` writes nothing.
    jobs : int, optional
        Worker processes (default ``min(2, cpu count)``; 1: this process).
    time_budget, mwt_max, greedy_max : the guards (module docstring).
    dist : str
        ``random`` only: a key of :data:`DISTRIBUTIONS`.
    check : bool
        Validate every triangulation with :func:`planar.check` (slower).

    Returns
    -------
    dict
        The JSON file's content: ``experiment``, ``claim``, ``settings``,
        ``environment``, ``runs``, ``columns``, ``table``, ``fits``, ``timings``,
        ``wall_time_s``, ``files``.
    """
    stdout = sys.stdout if stdout is None else stdout
    stderr = sys.stderr if stderr is None else stderr
    points = None
    if name in EXPERIMENTS:
        experiment, label = name, name
        sizes = list(sizes) if sizes is not None else list((QUICK_SIZES if quick else DEFAULT_SIZES)[name])
        seeds = list(seeds) if seeds is not None else list((QUICK_SEEDS if quick else DEFAULT_SEEDS)[name])
    elif os.path.isfile(os.fspath(name)):
        from .pointfile import read_points
        points = read_points(name)
        experiment, label = "file", _file_label(name)
        sizes, seeds = [len(points)], [0]
    else:
        raise ValueError(f"unknown experiment {name!r}: expected one of {', '.join(EXPERIMENTS)} "
                         f"or the path of a point file (no such file)")
    sizes = sorted({int(v) for v in sizes})
    seeds = sorted({int(s) for s in seeds})
    if not sizes or sizes[0] < 3:
        raise ValueError(f"sizes must be integers >= 3, got {sizes}")
    if not seeds or seeds[0] < 0:
        raise ValueError(f"seeds must be non-negative integers, got {seeds}")
    if dist not in DISTRIBUTIONS:
        raise ValueError(f"unknown distribution {dist!r}; expected one of {', '.join(DISTRIBUTIONS)}")
    if jobs is None:
        jobs = min(2, os.cpu_count() or 1)
    jobs = max(1, int(jobs))
    variants = _variants()

    mwt_note = f"n > --mwt-max {mwt_max} (the O(n^3) dynamic program)"
    greedy_note = f"n > --greedy-max {greedy_max} (greedy needs O(n^2) memory)"
    if experiment in _CONSTRUCTIONS:
        groups = [_Group(m, sizes, [None], cap=mwt_max if m == "mwt" else None, cap_note=mwt_note)
                  for m in _REFERENCE[experiment]]
        groups += [_Group(v, sizes, seeds) for v in variants]
    else:
        groups = [_Group("delaunay", sizes, seeds),
                  _Group("greedy", sizes, seeds, cap=greedy_max, cap_note=greedy_note),
                  _Group("mst", sizes, seeds)]
        groups += [_Group(v, sizes, seeds) for v in variants]
    method_order = [g.method for g in groups]

    def task_kwargs(method, n, seed):
        kw = {"check": check, "dist": dist}
        if points is not None:
            kw["points"] = points
        return kw

    total = sum(len(g.sizes) * len(g.seeds) for g in groups)
    t0 = time.perf_counter()
    with Progress(total, label=f"planar {label}", file=stderr, enabled=not quiet) as bar:
        rows = _execute(experiment, groups, task_kwargs, jobs, time_budget, bar)
    wall = time.perf_counter() - t0
    rows.sort(key=lambda r: (method_order.index(r["method"]), r["n"],
                             -1 if r["seed"] is None else r["seed"]))

    table = build_table(experiment, rows, sizes, seeds, variants)
    columns = table_columns(experiment, variants)
    fits = fit(experiment, table, variants)
    timings = _timings(rows, method_order)
    import scipy
    settings = {"name": label, "experiment": experiment, "sizes": sizes, "seeds": seeds,
                "variants": list(variants), "jobs": jobs, "time_budget_s": time_budget,
                "mwt_max": mwt_max, "greedy_max": greedy_max, "quick": bool(quick),
                "check": bool(check)}
    if experiment == "random":
        settings["dist"] = dist
    if experiment == "file":
        settings["file"] = os.path.abspath(os.fspath(name))
    if experiment in _CONSTRUCTIONS:
        settings["placements"] = {str(s): {"angle": placement(experiment, s)[0],
                                           "shift": placement(experiment, s)[1].tolist()}
                                  for s in seeds}
    result = {
        "experiment": label,
        "claim": EXPERIMENTS.get(experiment, f"every quadtree variant and baseline on {label}"),
        "settings": settings,
        "environment": {"python": platform.python_version(), "numpy": np.__version__,
                        "scipy": scipy.__version__, "platform": platform.platform(),
                        "cpu_count": os.cpu_count()},
        "wall_time_s": wall,
        "runs": rows,
        "columns": [c for c, _, _ in columns],
        "table": table,
        "fits": fits,
        "timings": timings,
        "files": {},
    }
    failed = [r for r in rows if r["status"] == "failed"]
    if not quiet:
        print(format_table(result), file=stdout)
        print("", file=stdout)
        print(format_fits(result), file=stdout)
    if out is not False:
        out = os.path.join("results", "planar", label) if out is None else os.fspath(out)
        os.makedirs(out, exist_ok=True)
        files = {"csv": os.path.join(out, f"{label}.csv"),
                 "runs_csv": os.path.join(out, f"{label}_runs.csv"),
                 "json": os.path.join(out, f"{label}.json"),
                 "markdown": os.path.join(out, f"{label}.md")}
        if plot:
            try:
                files["png"] = plot_results(result, os.path.join(out, f"{label}.png"))
            except ImportError:
                if not quiet:
                    print("matplotlib is not installed: no PNG; install the extra mwst[plot]",
                          file=stdout)
        result["files"] = files
        write_csv(files["csv"], [c for c, _, _ in columns], table)
        write_csv(files["runs_csv"], RUN_COLUMNS, rows)
        with open(files["markdown"], "w", encoding="utf-8") as fh:
            fh.write(format_markdown(result))
        write_json(result, files["json"])
        if not quiet:
            print("", file=stdout)
            for k, v in files.items():
                print(f"wrote {k:9s} {v}", file=stdout)
    if not quiet:
        n_ok = sum(r["status"] == "ok" for r in rows)
        print(f"{n_ok}/{len(rows)} runs measured; wall time {wall:.1f}s with {jobs} worker(s)",
              file=stdout)
        for r in failed:
            print(f"FAILED (a bug?): {r['method']} n={r['n']} seed={r['seed']}: {r['note']}",
                  file=stdout)
    return result


def _timings(rows, order):
    out = {}
    for m in order:
        ts = [r["time_s"] for r in rows if r["method"] == m and r["time_s"] is not None]
        ok = [r for r in rows if r["method"] == m and r["status"] == "ok"]
        out[m] = {"runs": len(ok), "total_s": float(sum(ts)), "max_s": float(max(ts)) if ts else None,
                  "max_n": max((r["n"] for r in ok), default=None)}
    return out


# ----------------------------------------------------------------------------- the table

def table_columns(experiment: str, variants) -> list:
    """``[(key, header, format)]`` of the experiment's table (and ``<name>.csv``)."""
    V = list(variants)
    if experiment == "theorem6":
        return ([("n", "n", "d"), ("seed", "seed", "d"), ("x", "x", "f4"),
                 ("n_over_log2n", "n/lg n", "f1"), ("mwt", "MWT", "g")]
                + [(v, v, "g") for v in V] + [(f"mwt_over_{v}", f"MWT/{v}", "f2") for v in V])
    if experiment == "theorem7":
        return ([("n", "n", "d"), ("seed", "seed", "d"), ("log2n", "lg n", "f0"),
                 ("mst", "MST", "g"), ("mwt", "MWT", "g"), ("mwt_over_mst", "MWT/MST", "f3")]
                + [(v, v, "g") for v in V] + [(f"{v}_over_mst", f"{v}/MST", "f3") for v in V])
    if experiment == "theorem8":
        return ([("n", "n", "d"), ("seed", "seed", "d"), ("log2n", "lg n", "f0"),
                 ("boundary_steiner", "bdry-Steiner", "g"), ("mwt", "MWT", "g"),
                 ("mwt_recurrence", "1+F(n-1)/(n-1)", "g"),
                 ("mwt_over_boundary_steiner", "MWT/bdry", "f3")]
                + [(v, v, "g") for v in V]
                + [(f"{v}_over_boundary_steiner", f"{v}/bdry", "f3") for v in V])
    return [("n", "n", "d"), ("seed", "seed", "d"), ("method", "method", "s"),
            ("length", "length", "g"), ("over_delaunay", "L/Delaunay", "f3"),
            ("over_greedy", "L/greedy", "f3"), ("over_mst", "L/MST", "f3"),
            ("steiner", "Steiner", "d"), ("triangles", "triangles", "d"),
            ("min_angle", "min angle", "g3"), ("max_angle", "max angle", "f2"),
            ("time_s", "time_s", "f3"), ("status", "status", "s"), ("note", "note", "s")]


def _div(a, b):
    return a / b if (a is not None and b is not None and b != 0) else None


def build_table(experiment: str, rows, sizes, seeds, variants) -> list:
    """The experiment's table (list of dicts keyed by :func:`table_columns`) from run
    records: per ``(n, seed)`` for the constructions, per ``(n, seed, method)``
    otherwise."""
    length = {}
    for r in rows:
        if r["status"] == "ok":
            length[(r["method"], r["n"], r["seed"])] = r["length"]
    V = list(variants)
    out = []
    if experiment in _CONSTRUCTIONS:
        from .constructions import theorem6_x
        for n in sizes:
            ref = {m: length.get((m, n, None)) for m in _REFERENCE[experiment]}
            for s in seeds:
                t = {"n": n, "seed": s}
                L = {v: length.get((v, n, s)) for v in V}
                if experiment == "theorem6":
                    t.update(x=theorem6_x(n), n_over_log2n=n / math.log2(n), mwt=ref["mwt"])
                    t.update(L)
                    t.update({f"mwt_over_{v}": _div(ref["mwt"], L[v]) for v in V})
                elif experiment == "theorem7":
                    t.update(log2n=math.log2(n), mst=ref["mst"], mwt=ref["mwt"],
                             mwt_over_mst=_div(ref["mwt"], ref["mst"]))
                    t.update(L)
                    t.update({f"{v}_over_mst": _div(L[v], ref["mst"]) for v in V})
                else:
                    bs = ref["boundary_steiner"]
                    t.update(log2n=math.log2(n), boundary_steiner=bs, mwt=ref["mwt"],
                             mwt_recurrence=1.0 + least_external_path_length(n - 1) / (n - 1),
                             mwt_over_boundary_steiner=_div(ref["mwt"], bs))
                    t.update(L)
                    t.update({f"{v}_over_boundary_steiner": _div(L[v], bs) for v in V})
                out.append(t)
        return out
    by = {(r["method"], r["n"], r["seed"]): r for r in rows}
    methods = [m for m in ("delaunay", "greedy") + tuple(V)]
    for n in sizes:
        for s in seeds:
            ref = {m: length.get((m, n, s)) for m in _BASELINES}
            for m in methods:
                r = by.get((m, n, s))
                if r is None:
                    continue
                L = r["length"] if r["status"] == "ok" else None
                out.append({"n": n, "seed": s, "method": m, "length": L,
                            "over_delaunay": _div(L, ref["delaunay"]),
                            "over_greedy": _div(L, ref["greedy"]), "over_mst": _div(L, ref["mst"]),
                            "steiner": r["steiner"], "triangles": r["triangles"],
                            "min_angle": r["min_angle"], "max_angle": r["max_angle"],
                            "time_s": r["time_s"], "status": r["status"], "note": r["note"]})
    return out


def _summary_rows(table):
    """``random``/file: the table averaged over seeds per (n, method); angles are the
    worst over the seeds."""
    keys = []
    for t in table:
        if (t["n"], t["method"]) not in keys:
            keys.append((t["n"], t["method"]))
    out = []
    for n, m in keys:
        ts = [t for t in table if (t["n"], t["method"]) == (n, m)]
        ok = [t for t in ts if t["status"] == "ok"]
        row = {"n": n, "method": m, "seeds": len(ok)}
        for k in ("length", "over_delaunay", "over_greedy", "over_mst", "steiner", "triangles",
                  "time_s"):
            v = [t[k] for t in ok if t[k] is not None]
            row[k] = float(np.mean(v)) if v else None
        a = [t["min_angle"] for t in ok if t["min_angle"] is not None]
        b = [t["max_angle"] for t in ok if t["max_angle"] is not None]
        row["min_angle"] = min(a) if a else None
        row["max_angle"] = max(b) if b else None
        notes = sorted({t["note"] for t in ts if t["status"] != "ok" and t["note"]})
        row["note"] = "; ".join(notes)
        out.append(row)
    return out


# ----------------------------------------------------------------------------- fits

def _pairs(table, xkey, ykey):
    pts = [(t[xkey], t[ykey]) for t in table if t.get(ykey) is not None]
    return np.array([p[0] for p in pts], dtype=float), np.array([p[1] for p in pts], dtype=float)


def _line(x, y):
    if len(np.unique(x)) < 2:
        return None
    return linear_fit(x, y)


def fit(experiment: str, table, variants) -> dict:
    """The fits of the paper's claim from the table.

    ``theorem6``: per variant ``v``, ``MWT / v = a + b n / log2 n`` (``a, b, b_se,
    r2``), the line against ``n`` itself (``a_n, b_n, r2_n``), the log-log exponents
    of ``MWT / v`` against ``n / log2 n`` and against ``n``, and the line of ``v``'s
    own length against ``log2 n``.  (With ``x = y / log n`` the proof bounds the
    quadtree by ``O(y + x log n) = O(y)``, so the paper's ratio is ``Omega(n)``;
    ``n / log n`` is what ``x = y`` would give.  Both lines are reported.)  ``theorem7``: per method (``mwt`` and the
    variants) ``L / MST = a + b log2 n`` over all sizes and over the upper half of the
    sizes.  ``theorem8``: ``MWT / boundary-Steiner = a + b log2 n``, the largest
    relative gap between the MWT and the recurrence, and per variant the line of
    ``v / boundary-Steiner`` in ``log2 n``.  ``random``/file: the per-method summary
    at the largest ``n``.  Every entry has a one-sentence ``verdict``.
    """
    V = list(variants)
    if experiment == "theorem6":
        out = []
        for v in V:
            x, y = _pairs(table, "n_over_log2n", f"mwt_over_{v}")
            xn, _ = _pairs(table, "n", f"mwt_over_{v}")
            e = {"method": v, "points": int(len(x))}
            lf = _line(x, y)
            if lf is None:
                e["verdict"] = "fewer than two sizes measured: no fit"
                out.append(e)
                continue
            ll = linear_fit(np.log(x), np.log(y))
            ln_ = linear_fit(xn, y)
            lln = linear_fit(np.log(xn), np.log(y))
            xq, yq = _pairs(table, "n", v)
            ql = _line(np.log2(xq), yq)
            e.update(a=lf["a"], b=lf["b"], b_se=lf["b_se"], r2=lf["r2"],
                     loglog_exponent=ll["b"], loglog_r2=ll["r2"],
                     a_n=ln_["a"], b_n=ln_["b"], r2_n=ln_["r2"], loglog_exponent_n=lln["b"],
                     length_min=float(yq.min()), length_max=float(yq.max()),
                     length_slope_log2n=None if ql is None else ql["b"],
                     ratio_at_max_n=float(y[x == x.max()].mean()), max_n=int(xn.max()))
            sig = lf["b_se"] is not None and lf["b"] > 2 * lf["b_se"]
            e["claim_holds"] = bool(lf["b"] > 0 and sig and (lf["r2"] or 0) > 0.9)
            e["verdict"] = (f"MWT/{v} = {lf['a']:.3g} + {lf['b']:.4g} n/log2 n"
                            + (f" (slope +- {lf['b_se']:.2g}" if lf["b_se"] is not None else " (")
                            + f", R^2 {_r2(lf['r2'])}); against n: slope {ln_['b']:.4g}, R^2 "
                            f"{_r2(ln_['r2'])}; log-log exponent {lln['b']:.3f} against n, "
                            f"{ll['b']:.3f} against n/log2 n; MWT/{v} = {e['ratio_at_max_n']:.4g} "
                            f"at n={e['max_n']}; {v} length {yq.min():.3g}..{yq.max():.3g} "
                            f"({0.0 if ql is None else ql['b']:+.3g} per doubling of n): "
                            + ("MWT/quadtree grows like n/log n or faster, as Theorem 6 says"
                               if e["claim_holds"] else "does NOT show the claimed growth"))
            out.append(e)
        return {"per_method": out}
    if experiment == "theorem7":
        out = []
        for m in ["mwt"] + V:
            key = "mwt_over_mst" if m == "mwt" else f"{m}_over_mst"
            x, y = _pairs(table, "log2n", key)
            e = {"method": m, "points": int(len(x))}
            lf = _line(x, y)
            if lf is None:
                e["verdict"] = "fewer than two sizes measured: no fit"
                out.append(e)
                continue
            xs = np.unique(x)
            upper = xs[len(xs) // 2:] if len(xs) >= 6 else xs
            sel = np.isin(x, upper)
            hi = _line(x[sel], y[sel])
            e.update(a=lf["a"], b=lf["b"], b_se=lf["b_se"], r2=lf["r2"],
                     upper_from_n=int(round(2 ** upper[0])), b_upper=None if hi is None else hi["b"],
                     a_upper=None if hi is None else hi["a"],
                     r2_upper=None if hi is None else hi["r2"],
                     b_upper_se=None if hi is None else hi["b_se"],
                     ratio_log_min_n=float((y / x)[x == x.min()].mean()),
                     ratio_log_max_n=float((y / x)[x == x.max()].mean()),
                     min_n=int(round(2 ** x.min())), max_n=int(round(2 ** x.max())))
            sig = lf["b_se"] is not None and lf["b"] > 2 * lf["b_se"]
            e["claim_holds"] = bool(lf["b"] > 0 and sig and (lf["r2"] or 0) > 0.9)
            name = "MWT" if m == "mwt" else m
            up = "" if hi is None or len(xs) < 6 else \
                f"; slope {hi['b']:.3g} (R^2 {_r2(hi['r2'])}) for n >= {e['upper_from_n']}"
            e["verdict"] = (f"{name}/MST = {lf['a']:.3g} + {lf['b']:.3g} log2 n"
                            + (f" (+- {lf['b_se']:.2g}" if lf["b_se"] is not None else " (")
                            + f", R^2 {_r2(lf['r2'])}){up}; {name}/(MST log2 n) "
                            f"{e['ratio_log_min_n']:.3g} at n={e['min_n']} -> "
                            f"{e['ratio_log_max_n']:.3g} at n={e['max_n']}: "
                            + ("grows linearly in log n" if e["claim_holds"]
                               else "does NOT show linear growth in log n"))
            out.append(e)
        return {"per_method": out}
    if experiment == "theorem8":
        x, y = _pairs(table, "log2n", "mwt_over_boundary_steiner")
        main = {"method": "mwt", "points": int(len(x))}
        lf = _line(x, y)
        if lf is None:
            main["verdict"] = "fewer than two sizes measured: no fit"
        else:
            sizes = sorted({t["n"] for t in table if t["mwt_over_boundary_steiner"] is not None})
            per_n = [np.mean([t["mwt_over_boundary_steiner"] for t in table
                              if t["n"] == n and t["mwt_over_boundary_steiner"] is not None])
                     for n in sizes]
            rec = [abs(t["mwt"] / t["mwt_recurrence"] - 1) for t in table if t["mwt"] is not None]
            inc = bool(all(b > a for a, b in zip(per_n, per_n[1:])))
            sig = lf["b_se"] is not None and lf["b"] > 2 * lf["b_se"]
            main.update(a=lf["a"], b=lf["b"], b_se=lf["b_se"], r2=lf["r2"], increasing=inc,
                        recurrence_max_rel_gap=max(rec) if rec else None,
                        claim_holds=bool(inc and lf["b"] > 0 and sig and (lf["r2"] or 0) > 0.9))
            main["verdict"] = (f"MWT/boundary-Steiner = {lf['a']:.3g} + {lf['b']:.3g} log2 n"
                               + (f" (+- {lf['b_se']:.2g}" if lf["b_se"] is not None else " (")
                               + f", R^2 {_r2(lf['r2'])}), "
                               + ("increasing" if inc else "NOT increasing") + " in n; MWT within "
                               f"{100 * main['recurrence_max_rel_gap']:.2g}% of 1 + F(n-1)/(n-1): "
                               + ("grows like log n, as Theorem 8 says" if main["claim_holds"]
                                  else "does NOT show the claimed growth"))
        quad = []
        for v in V:
            xv, yv = _pairs(table, "log2n", f"{v}_over_boundary_steiner")
            e = {"method": v, "points": int(len(xv))}
            lv = _line(xv, yv)
            if lv is None:
                e["verdict"] = "fewer than two sizes measured: no fit"
            else:
                e.update(a=lv["a"], b=lv["b"], b_se=lv["b_se"], r2=lv["r2"],
                         ratio_min=float(yv.min()), ratio_max=float(yv.max()))
                e["verdict"] = (f"{v}/boundary-Steiner {yv.min():.3g}..{yv.max():.3g}, slope "
                                f"{lv['b']:.3g} per doubling of n (an MWST approximation: O(1))")
            quad.append(e)
        return {"mwt": main, "per_variant": quad}
    summ = _summary_rows(table)
    if not summ:
        return {"at_max_n": []}
    nmax = max(t["n"] for t in summ)
    return {"at_max_n": [dict(t) for t in summ if t["n"] == nmax], "max_n": nmax}


def _r2(v):
    return "-" if v is None else f"{v:.4f}"


# ----------------------------------------------------------------------------- text output

def _fmt(v, kind):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if kind == "d":
        return str(int(v)) if not isinstance(v, str) else v
    if kind == "s":
        return str(v)
    if kind == "g":
        return f"{v:.5g}"
    if kind == "g3":
        return f"{v:.3g}"
    if kind.startswith("f"):
        return f"{v:.{int(kind[1:])}f}"
    return str(v)


def _render(columns, rows, markdown=False, note_width=70):
    head = [h for _, h, _ in columns]
    body = []
    for r in rows:
        cells = []
        for key, _, kind in columns:
            c = _fmt(r.get(key), kind)
            if key == "note" and len(c) > note_width:
                c = c[:note_width - 3] + "..."
            cells.append(c)
        body.append(cells)
    left = {i for i, (_, _, kind) in enumerate(columns) if kind == "s"}
    if markdown:
        lines = ["| " + " | ".join(head) + " |",
                 "|" + "|".join(":---" if i in left else "---:" for i in range(len(head))) + "|"]
        lines += ["| " + " | ".join(c.replace("|", "/") for c in b) + " |" for b in body]
        return "\n".join(lines)
    widths = [max([len(head[i])] + [len(b[i]) for b in body]) for i in range(len(head))]

    def line(cells):
        return "  ".join(c.ljust(widths[i]) if i in left else c.rjust(widths[i])
                         for i, c in enumerate(cells)).rstrip()

    return "\n".join([line(head), "  ".join("-" * w for w in widths)] + [line(b) for b in body])


_SUMMARY_COLUMNS = [("n", "n", "d"), ("method", "method", "s"), ("seeds", "seeds", "d"),
                    ("length", "length", "g"), ("over_delaunay", "L/Delaunay", "f3"),
                    ("over_greedy", "L/greedy", "f3"), ("over_mst", "L/MST", "f3"),
                    ("steiner", "Steiner", "f0"), ("triangles", "triangles", "f0"),
                    ("min_angle", "min angle", "g3"), ("max_angle", "max angle", "f2"),
                    ("time_s", "time_s", "f3"), ("note", "note", "s")]


def _display(result):
    exp = result["settings"]["experiment"]
    if exp in _CONSTRUCTIONS:
        return table_columns(exp, result["settings"]["variants"]), result["table"]
    return _SUMMARY_COLUMNS, _summary_rows(result["table"])


def _seed_means(columns, table):
    """Construction tables averaged over the seeds (placements), per n."""
    out = []
    for n in sorted({t["n"] for t in table}):
        ts = [t for t in table if t["n"] == n]
        row = {"n": n, "seed": f"mean of {len(ts)}" if len(ts) > 1 else ts[0]["seed"]}
        for key, _, _ in columns:
            if key in ("n", "seed"):
                continue
            v = [t[key] for t in ts if t.get(key) is not None]
            row[key] = float(np.mean(v)) if v else None
        out.append(row)
    return out


def format_table(result, markdown: bool = False, seed_means: bool = False) -> str:
    """The experiment's table as aligned text (or Markdown).  ``random`` and point
    files show the mean over seeds per (n, method), with the worst angles; with
    ``seed_means`` the constructions show the mean over the placements per n."""
    cols, rows = _display(result)
    if seed_means and result["settings"]["experiment"] in _CONSTRUCTIONS:
        rows = _seed_means(cols, rows)
        cols = [(k, h, "s" if k == "seed" else f) for k, h, f in cols]
    return _render(cols, rows, markdown=markdown)


def _fit_lines(result):
    exp = result["settings"]["experiment"]
    f = result["fits"]
    if exp == "theorem6":
        return ["Theorem 6 fit: MWT / quadtree = a + b n / log2 n, per quadtree variant"] + \
            [f"  {e['verdict']}" for e in f["per_method"]]
    if exp == "theorem7":
        return ["Theorem 7 fit: L / MST = a + b log2 n (b per doubling of n)"] + \
            [f"  {e['verdict']}" for e in f["per_method"]]
    if exp == "theorem8":
        return (["Theorem 8 fit: MWT / boundary-Steiner = a + b log2 n",
                 f"  {f['mwt']['verdict']}",
                 "  the quadtree variants against the boundary-Steiner triangulation:"]
                + [f"  {e['verdict']}" for e in f["per_variant"]])
    lines = [f"at n = {f.get('max_n')} (mean over seeds): length relative to Delaunay / MST"]
    for t in f["at_max_n"]:
        lines.append(f"  {t['method']:14s} L/Delaunay {_fmt(t['over_delaunay'], 'f3'):>6s}  "
                     f"L/MST {_fmt(t['over_mst'], 'f3'):>6s}  Steiner {_fmt(t['steiner'], 'f0'):>7s}"
                     f"  angles {_fmt(t['min_angle'], 'g3')}..{_fmt(t['max_angle'], 'f2')}  "
                     f"time {_fmt(t['time_s'], 'f3')}s" + (f"  [{t['note']}]" if t["note"] else ""))
    return lines


def _timing_lines(result):
    lines = ["time per method (s): " + ", ".join(
        f"{m} {t['total_s']:.2f} (max {_fmt(t['max_s'], 'f2')} at n<={_fmt(t['max_n'], 'd')})"
        for m, t in result["timings"].items())]
    skipped = {}
    for r in result["runs"]:
        if r["status"] in ("skipped", "error"):
            skipped.setdefault((r["method"], r["status"], r["note"]), []).append(r["n"])
    for (m, st, note), ns in skipped.items():
        ns = sorted(set(ns))
        lines.append(f"{st}: {m} n={','.join(map(str, ns))}: {note[:160]}")
    return lines


def format_fits(result) -> str:
    """The fits, verdicts, timings and skipped runs as text."""
    return "\n".join(_fit_lines(result) + [""] + _timing_lines(result))


def format_markdown(result) -> str:
    """The table, fits and timings as a Markdown section (for docs/planar_experiments.md)."""
    s = result["settings"]
    exp = s["experiment"]
    cmd = "python -m planar experiment " + (s["name"] if exp != "file" else s["file"])
    if s.get("quick"):
        cmd += " --quick"
    if exp in EXPERIMENTS:
        q = bool(s.get("quick"))
        if s["sizes"] != list((QUICK_SIZES if q else DEFAULT_SIZES)[exp]):
            cmd += " --sizes " + ",".join(map(str, s["sizes"]))
        if s["seeds"] != list((QUICK_SEEDS if q else DEFAULT_SEEDS)[exp]):
            cmd += " --seeds " + ",".join(map(str, s["seeds"]))
    for key, opt, default in (("time_budget_s", "--time-budget", DEFAULT_TIME_BUDGET),
                              ("mwt_max", "--mwt-max", DEFAULT_MWT_MAX),
                              ("greedy_max", "--greedy-max", DEFAULT_GREEDY_MAX)):
        if s.get(key) != default:
            cmd += f" {opt} {s.get(key):g}"
    if exp == "random" and s.get("dist", "uniform") != "uniform":
        cmd += f" --dist {s['dist']}"
    lines = [f"### {s['name']}", "", f"{result['claim']}.", "",
             f"`{cmd}` -- sizes {', '.join(map(str, s['sizes']))}; seeds "
             f"{', '.join(map(str, s['seeds']))}; variants {', '.join(s['variants'])}; "
             f"wall time {result['wall_time_s']:.1f} s with {s['jobs']} worker(s).", "",
             format_table(result, markdown=True, seed_means=True), ""]
    if s["experiment"] in _CONSTRUCTIONS and len(s["seeds"]) > 1:
        lines[-2:-2] = ["Mean over the placements (seed 0 as constructed, others rotated and shifted; "
                        f"every row in `{s['name']}.csv`).", ""]
    lines += [("- " + ln.strip()) if ln.startswith("  ") else ln for ln in _fit_lines(result)]
    lines += [""] + [f"- {ln}" for ln in _timing_lines(result)] + [""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- plots

_COLOURS = {"mwt": "black", "basic": "#1f77b4", "aligned": "#ff7f0e", "truncated": "#2ca02c",
            "angle-bounded": "#9467bd", "nonobtuse": "#8c564b", "delaunay": "#d62728",
            "greedy": "#e377c2", "mst": "0.5", "boundary_steiner": "#17becf"}
_MARKERS = {"basic": "o", "aligned": "s", "truncated": "^", "angle-bounded": "D",
            "nonobtuse": "v", "mwt": "*", "delaunay": "x", "greedy": "+", "boundary_steiner": "P"}
_EXTRA = ["#bcbd22", "#7f7f7f", "#aec7e8", "#ffbb78"]


#: Drawn hollow and larger: "truncated" equals "aligned" wherever no floor square holds
#: several points (the circle, the flat chain), and must stay visible on top of it.
_HOLLOW = {"truncated"}


def _style(m, i=0):
    st = {"color": _COLOURS.get(m, _EXTRA[i % len(_EXTRA)]), "marker": _MARKERS.get(m, "o")}
    if m in _HOLLOW:
        st.update(markerfacecolor="none", markeredgewidth=1.4)
    return st


def _by_x(table, xkey, ykey):
    """Per distinct x: mean, min, max of y over the seeds."""
    x, y = _pairs(table, xkey, ykey)
    xs = np.unique(x)
    if not len(xs):
        return xs, xs, xs, xs
    m = np.array([y[x == v].mean() for v in xs])
    lo = np.array([y[x == v].min() for v in xs])
    hi = np.array([y[x == v].max() for v in xs])
    return xs, m, lo, hi


def _errplot(ax, xs, m, lo, hi, label, style, **kw):
    yerr = np.vstack([m - lo, hi - m]) if len(xs) and np.any(hi > lo) else None
    ax.errorbar(xs, m, yerr=yerr, label=label, capsize=2, linestyle=kw.pop("linestyle", "none"),
                markersize=kw.pop("markersize", 5), **style, **kw)


def plot_results(result, path) -> str:
    """Draw the experiment's figure to ``path`` (PNG); returns ``path``.

    Raises ``ImportError`` without matplotlib (the extra ``mwst[plot]``).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    s = result["settings"]
    exp = s["experiment"]
    V = s["variants"]
    table, fits = result["table"], result["fits"]
    seeds = ", ".join(map(str, s["seeds"]))
    if exp == "theorem6":
        fig, (a1, a3, a2) = plt.subplots(1, 3, figsize=(17.5, 5.4), constrained_layout=True)
        for i, e in enumerate(fits["per_method"]):
            v = e["method"]
            st = _style(v, i)
            xs, m, lo, hi = _by_x(table, "n_over_log2n", f"mwt_over_{v}")
            if not len(xs):
                continue
            lab = v if "b" not in e else f"{v}: slope {e['b']:.3g}, R²={e['r2']:.3f}"
            _errplot(a1, xs, m, lo, hi, lab, st)
            xn, mn, lon, hin = _by_x(table, "n", f"mwt_over_{v}")
            lab = v if "b" not in e else f"{v}: exponent {e['loglog_exponent_n']:.3f} against n"
            _errplot(a3, xn, mn, lon, hin, lab, st, linestyle="-")
            if "b" in e:
                xx = np.linspace(0, xs.max() * 1.03, 50)
                a1.plot(xx, e["a"] + e["b"] * xx, color=st["color"], lw=1, alpha=0.6)
        a1.set_xlabel("n / log2 n")
        a1.set_ylabel("MWT length / quadtree length")
        a1.set_xlim(left=0)
        a1.set_ylim(bottom=0)
        a1.set_title("(a) MWT / quadtree against n / log2 n, least-squares lines", fontsize="medium")
        a1.grid(True, alpha=0.3)
        a1.legend(fontsize="small")
        xn = np.unique([t["n"] for t in table])
        if len(xn):
            ref = [t for t in table if t["n"] == xn.max()]
            for k, (f, name) in enumerate(((lambda n: n, "n"), (lambda n: n / np.log2(n), "n / log2 n"))):
                vals = [t.get(f"mwt_over_{V[0]}") for t in ref] if V else []
                vals = [v for v in vals if v is not None]
                if vals:
                    c = np.mean(vals) / f(xn.max())
                    a3.plot(xn, c * f(xn), color="0.5", ls=(":", "--")[k], lw=1,
                            label=f"~ {name} (through {V[0]} at the largest n)")
        a3.set_xscale("log", base=2)
        a3.set_yscale("log")
        a3.set_xlabel("n")
        a3.set_ylabel("MWT length / quadtree length")
        a3.set_title("(b) the same ratio against n, log-log", fontsize="medium")
        a3.grid(True, which="both", alpha=0.3)
        a3.legend(fontsize="small")
        xs, m, _, _ = _by_x(table, "n", "mwt")
        if len(xs):
            a2.plot(xs, m, "k*-", label="exact MWT", markersize=8)
            a2.plot(xs, xs - 1.0, color="0.5", ls=":", label="(n - 1) y: the forced fan's long edges")
        for i, v in enumerate(V):
            xs, m, lo, hi = _by_x(table, "n", v)
            if len(xs):
                _errplot(a2, xs, m, lo, hi, f"{v} quadtree", _style(v, i), linestyle="-")
        a2.set_xscale("log", base=2)
        a2.set_yscale("log")
        a2.set_xlabel("n")
        a2.set_ylabel("total edge length (y = 1)")
        a2.set_title("(c) lengths: MWT ~ n y; quadtree O(y + x log n) = O(y)", fontsize="medium")
        a2.grid(True, which="both", alpha=0.3)
        a2.legend(fontsize="small")
        fig.suptitle(f"Theorem 6: MWT = Omega(n) MWST -- isosceles triangle, long sides y = 1, short "
                     f"side x = 1/log2 n replaced by a concave chain of n - 1 points (quadtree: seeds "
                     f"{seeds}, bars min..max over placements)", fontsize="medium")
    elif exp == "theorem7":
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(12.5, 5.2), constrained_layout=True)
        for i, e in enumerate(fits["per_method"]):
            m_ = e["method"]
            key = "mwt_over_mst" if m_ == "mwt" else f"{m_}_over_mst"
            name = "MWT" if m_ == "mwt" else m_
            xs, m, lo, hi = _by_x(table, "log2n", key)
            if not len(xs):
                continue
            lab = name if "b" not in e else f"{name}/MST: {e['a']:.3g} + {e['b']:.3g} lg n, R²={e['r2']:.3f}"
            _errplot(a1, xs, m, lo, hi, lab, _style(m_, i))
            if "b" in e:
                xx = np.linspace(xs.min(), xs.max(), 50)
                a1.plot(xx, e["a"] + e["b"] * xx, color=_style(m_, i)["color"], lw=1, alpha=0.6)
            if e.get("b_upper") is not None and e["upper_from_n"] > e["min_n"]:
                xx = np.linspace(math.log2(e["upper_from_n"]), xs.max(), 20)
                a1.plot(xx, e["a_upper"] + e["b_upper"] * xx, color=_style(m_, i)["color"], lw=1.2, ls="--",
                        alpha=0.8, label=f"{name}, n >= {e['upper_from_n']}: slope {e['b_upper']:.3g}")
            _errplot(a2, 2.0 ** xs, m / xs, lo / xs, hi / xs, name, _style(m_, i), linestyle="-")
        a1.set_xlabel("log2 n")
        a1.set_ylabel("length / MST length")
        a1.set_title("(a) L / MST against log2 n; lines: all sizes (solid), upper half (dashed)")
        a1.grid(True, alpha=0.3)
        a1.legend(fontsize="small")
        a2.set_xscale("log", base=2)
        a2.set_xlabel("n")
        a2.set_ylabel("L / (MST log2 n)")
        a2.set_ylim(bottom=0)
        a2.set_title("(b) L / (MST log2 n): bounded if L = O(log n) MST")
        a2.grid(True, which="both", alpha=0.3)
        a2.legend(fontsize="small")
        fig.suptitle(f"Theorem 7: MWST = Omega(log n) MST -- n points evenly on the unit circle "
                     f"(quadtree: seeds {seeds}, bars min..max over placements; MWT exact by the "
                     f"convex DP)", fontsize="medium")
    elif exp == "theorem8":
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(12.5, 5.2), constrained_layout=True)
        e = fits["mwt"]
        xs, m, lo, hi = _by_x(table, "log2n", "mwt_over_boundary_steiner")
        if len(xs):
            lab = "MWT / boundary-Steiner" + ("" if "b" not in e else
                                              f": {e['a']:.3g} + {e['b']:.3g} lg n, R²={e['r2']:.4f}")
            _errplot(a1, xs, m, lo, hi, lab, _style("mwt"), markersize=9)
            if "b" in e:
                xx = np.linspace(xs.min(), xs.max(), 50)
                a1.plot(xx, e["a"] + e["b"] * xx, color="black", lw=1, alpha=0.6)
        for i, v in enumerate(V):
            xs, m, lo, hi = _by_x(table, "log2n", f"{v}_over_boundary_steiner")
            if len(xs):
                _errplot(a1, xs, m, lo, hi, f"{v} / boundary-Steiner", _style(v, i), linestyle="-")
        a1.set_xlabel("log2 n")
        a1.set_ylabel("length / boundary-Steiner length")
        a1.set_ylim(bottom=0)
        a1.set_title("(a) MWT grows like log n; Steiner triangulations stay O(1)")
        a1.grid(True, alpha=0.3)
        a1.legend(fontsize="small")
        xs, m, _, _ = _by_x(table, "n", "mwt")
        if len(xs):
            a2.plot(xs, m, "k*-", markersize=8, label="exact MWT")
        xs, m, _, _ = _by_x(table, "n", "mwt_recurrence")
        a2.plot(xs, m, color="0.4", ls="--", label="recurrence 1 + F(n-1)/(n-1)")
        xs, m, _, _ = _by_x(table, "n", "boundary_steiner")
        if len(xs):
            a2.plot(xs, m, color=_COLOURS["boundary_steiner"], marker="P", label="boundary-Steiner (proof)")
        for i, v in enumerate(V):
            xs, m, lo, hi = _by_x(table, "n", v)
            if len(xs):
                _errplot(a2, xs, m, lo, hi, f"{v} quadtree", _style(v, i), linestyle="-")
        a2.set_xscale("log", base=2)
        a2.set_xlabel("n")
        a2.set_ylabel("total edge length")
        a2.set_ylim(bottom=0)
        a2.set_title("(b) lengths")
        a2.grid(True, which="both", alpha=0.3)
        a2.legend(fontsize="small")
        fig.suptitle(f"Theorem 8: MWST of a convex polygon = O(1/log n) MWT -- n points of [0, 1] "
                     f"raised into a convex chain (height 1/n²; quadtree seeds {seeds})",
                     fontsize="medium")
    else:
        summ = _summary_rows(table)
        methods = list(dict.fromkeys(t["method"] for t in summ))
        fig, axes = plt.subplots(2, 2, figsize=(12.5, 8.8), constrained_layout=True)
        panels = [("over_delaunay", "length / Delaunay length", "(a) total length relative to Delaunay", False),
                  ("over_mst", "length / MST length", "(b) total length relative to the exact MST", False),
                  ("min_angle", "degrees (log scale)", "(c) smallest angle, worst over seeds", True),
                  ("time_s", "seconds", "(d) time (mean over seeds)", True)]
        single = len({t["n"] for t in summ}) == 1
        for ax, (key, ylab, title, logy) in zip(axes.ravel(), panels):
            for i, mth in enumerate(methods):
                rs = [t for t in summ if t["method"] == mth and t[key] is not None]
                if not rs:
                    continue
                st = _style(mth, i)
                ls = "none" if single else "-"
                ax.plot([t["n"] for t in rs], [t[key] for t in rs], linestyle=ls, label=mth, **st)
            ax.set_xscale("log")
            ns = sorted({t["n"] for t in summ})
            ax.set_xticks(ns)
            ax.set_xticklabels([str(n) for n in ns])
            ax.xaxis.set_minor_formatter(NullFormatter())
            if logy:
                ax.set_yscale("log")
            ax.set_xlabel("n")
            ax.set_ylabel(ylab)
            ax.set_title(title, fontsize="medium")
            ax.grid(True, which="both", alpha=0.3)
        axes[0, 0].legend(fontsize="small", ncol=2)
        what = (f"{s.get('dist', 'uniform')} random points, seeds {seeds}" if exp == "random"
                else f"the points of {os.path.basename(s.get('file', s['name']))}")
        fig.suptitle(f"Quadtree variants and baselines on {what} (greedy while n <= {s['greedy_max']})",
                     fontsize="medium")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- command line

def _int_list(text):
    try:
        return [int(t) for t in text.replace(",", " ").split()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected integers, got {text!r}") from None


def configure_parser(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``experiment`` options to ``p`` (a subparser of ``python -m planar``)."""
    p.description = ("Section 4 of Eppstein's paper as measurements: theorem6 (MWT / quadtree "
                     "~ n / log n), theorem7 (quadtree / MST ~ log n on a circle), theorem8 "
                     "(MWT / boundary-Steiner ~ log n on a flat convex chain), random (every "
                     "quadtree variant and baseline on random points), or a point file (.node, "
                     ".npy, text/CSV with x y columns).  Prints a table and fits; writes CSV, "
                     "JSON, Markdown and PNG.")
    p.add_argument("name", metavar="NAME",
                   help="theorem6, theorem7, theorem8, random, angles, or the path of a point file")
    p.add_argument("--points", default=None, metavar="FILE",
                   help="angles: measure on the points of this file instead of random points")
    sizes = "; ".join(f"{k}: {','.join(map(str, v))}" for k, v in DEFAULT_SIZES.items())
    p.add_argument("--sizes", type=_int_list, nargs="+", default=None, metavar="N",
                   help=f"point counts, e.g. '64,256,1024' (default: {sizes})")
    p.add_argument("--seeds", type=_int_list, nargs="+", default=None, metavar="S",
                   help="seeds: random points per seed; for the constructions 0 = as constructed, "
                        "s > 0 = a random rotation and shift (default: 0,1,2)")
    p.add_argument("--out", default=None,
                   help="output folder (default: results/planar/NAME, NAME the experiment or the "
                        "point file's stem)")
    p.add_argument("--quick", action="store_true",
                   help="small sizes and one seed (two for random): a few seconds")
    p.add_argument("--no-plot", action="store_true", help="do not draw the PNG")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes (default: min(2, CPUs); 1 = no subprocesses)")
    p.add_argument("--time-budget", type=float, default=DEFAULT_TIME_BUDGET,
                   help="seconds per run: once a method's run takes longer, or is predicted to, "
                        "its larger sizes are skipped (default: %(default)s)")
    p.add_argument("--mwt-max", type=int, default=DEFAULT_MWT_MAX,
                   help="largest n for the exact MWT (O(n^3) DP; default: %(default)s)")
    p.add_argument("--greedy-max", type=int, default=DEFAULT_GREEDY_MAX,
                   help="largest n for the greedy triangulation (default: %(default)s)")
    p.add_argument("--dist", choices=tuple(DISTRIBUTIONS), default="uniform",
                   help="random: point distribution (default: uniform in the unit square)")
    p.add_argument("--check", action="store_true",
                   help="validate every triangulation with planar.check (slower)")
    p.add_argument("--quiet", action="store_true", help="print nothing; files are still written")
    p.set_defaults(func=main)
    return p


def _flatten(lists):
    return None if lists is None else [v for sub in lists for v in sub]


def main(args: argparse.Namespace) -> int:
    """Run from parsed arguments; exit status 1 if a method failed (not a ValueError)."""
    name = args.name
    if name == "angles":                      # issue #4: angles per variant, against Triangle
        from .angles import main as angles_main
        return angles_main(args)
    if name not in EXPERIMENTS and not os.path.isfile(name):
        print(f"python -m planar experiment: {name!r} is neither an experiment "
              f"({', '.join(EXPERIMENTS)}) nor an existing point file", file=sys.stderr)
        return 2
    try:
        result = run_experiment(name, sizes=_flatten(args.sizes), seeds=_flatten(args.seeds),
                                out=args.out, quick=args.quick, plot=not args.no_plot,
                                jobs=args.jobs, time_budget=args.time_budget, mwt_max=args.mwt_max,
                                greedy_max=args.greedy_max, dist=args.dist, check=args.check,
                                quiet=args.quiet)
    except ValueError as exc:
        print(f"python -m planar experiment: {exc}", file=sys.stderr)
        return 2
    return 1 if any(r["status"] == "failed" for r in result["runs"]) else 0
