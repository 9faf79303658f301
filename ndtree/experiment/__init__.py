"""The Theorem 10 experiment: tree-triangulation length against MST length, in d dimensions.

Section 5, Theorem 10: *in any dimension d, the appropriate generalizations of
the quadtree and truncated quadtree triangulations, starting from a single root
box, use total edge length exp(c d) log n times the length of the MST for some
constant c.*

For each dimension ``d``, point distribution, mode (``full`` = the untruncated
tree of Section 2.1, ``truncated`` = the truncated tree of Section 3.1), size
``n`` and seed, :func:`run_experiment` builds ``ndtree.triangulate`` from the
single root cube of the points, measures its total edge length ``L`` and the
exact Euclidean MST length (:func:`ndtree.emst.mst_length`), and records
``L/MST`` and ``L/(MST log2 n)``.  The theorem says the second ratio is bounded
by ``exp(c d)`` uniformly in ``n``.  :func:`fit` reads that off the data:

(a) for each (d, distribution, mode), the least-squares line
    ``L/MST = a + b log2 n`` (its slope ``b``), and whether ``L/(MST log2 n)``
    at the largest ``n`` exceeds its value at the smallest ``n`` by more than
    the noise (a rise would mean growth faster than ``log n`` over the range);
(b) across ``d``, the line ``ln C_d = c d + c0`` through the empirical
    constants ``C_d = max over n and seeds of L/(MST log2 n)``, per
    distribution and mode and for the envelope over all of them.

Nothing is adjusted to agree with the theorem; a fit that does not support it
is reported as such.

Run it as ``python -m ndtree experiment`` (``--help`` lists the options); the
results go to ``results/theorem10/`` as ``theorem10.csv``, ``theorem10.json``,
``theorem10.png`` (L/MST and L/(MST log2 n) against n) and
``theorem10_constant.png`` (C_d against d).

Distributions (:data:`DISTRIBUTIONS`), each a function ``(n, d, rng) -> (n, d)``:

``uniform``    uniform in the unit cube;
``clustered``  Gaussian blobs: ``ceil(n**(1/3))`` centres uniform in
               ``[0.1, 0.9]^d``, standard deviation 0.02 per coordinate;
``sphere``     on the unit sphere S^{d-1} -- the Theorem 7 family (Section 4.2,
               points equally spaced on the unit circle, for which the quadtree
               length is Omega(log n) MST): in d = 2 exactly equally spaced
               with a random phase, in d >= 3 uniformly random on the sphere
               (normalised Gaussians);
``segment``    uniform on a long segment in general position (endpoints drawn
               near two opposite corners of the cube); the untruncated tree
               must separate the closest pair, at distance about 1/n^2.

The points depend only on (seed, d, distribution, n), so both modes see the
same point set.

Guards (per run, so that one configuration cannot blow up time or memory):
before triangulating, the tree is built (milliseconds) and the run is skipped
when ``leaves x simplices-per-leaf`` (a prior per d, or the largest ratio
measured so far at that d) exceeds ``max_simplices``; after a size of a
(d, dist, mode), its larger sizes are skipped when a run took longer than
``time_budget`` or made more simplices than ``max_simplices``, or is predicted
to (linear extrapolation in n).  Skipped runs stay in the table, CSV and JSON
with ``status="skipped"`` and the reason; so does an untruncated run whose
points are too close for float64 (the ``ValueError`` of the tree).

The default run (:data:`DEFAULT_SIZES`, one seed, two worker processes) took
29-37 s of wall time on the 2-core development machine while another job was
using about one core; the guard skips d=6 clustered and segment and d=6
uniform at n=8 (predicted > 600000 simplices; a d=6 run with a million
simplices takes 10-40 s).  ``--max-simplices 3000000`` includes them, at a few
minutes.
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

from .._pool import run_tasks
from .._progress import Progress
from .._results import write_csv, write_json

__all__ = ["run_experiment", "fit", "linear_fit", "run_one", "make_points", "default_sizes",
           "format_table", "format_fits", "plot_results", "configure_parser", "main",
           "DISTRIBUTIONS", "MODES", "DEFAULT_DIMS", "DEFAULT_SIZES", "COLUMNS"]


# ----------------------------------------------------------------------------------------
# point distributions


def _uniform(n, d, rng):
    return rng.random((n, d))


def _clustered(n, d, rng):
    k = max(2, math.ceil(n ** (1.0 / 3.0)))
    centres = 0.1 + 0.8 * rng.random((k, d))
    return centres[rng.integers(0, k, n)] + 0.02 * rng.standard_normal((n, d))


def _sphere(n, d, rng):
    if d < 2:
        raise ValueError("distribution 'sphere' needs d >= 2 (S^0 has only two points)")
    if d == 2:  # Theorem 7 exactly: n points equally spaced on the unit circle
        theta = 2.0 * np.pi * (np.arange(n) + rng.random()) / n
        return np.stack([np.cos(theta), np.sin(theta)], axis=1)
    x = rng.standard_normal((n, d))
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def _segment(n, d, rng):
    a = 0.2 * rng.random(d)
    b = 1.0 - 0.2 * rng.random(d)
    t = rng.random(n)
    return a + t[:, None] * (b - a)


#: name -> generator ``(n, d, rng) -> (n, d) float64``.
DISTRIBUTIONS = {"uniform": _uniform, "clustered": _clustered, "sphere": _sphere,
                 "segment": _segment}

#: mode name -> the ``truncate`` argument of :func:`ndtree.triangulate`.
MODES = {"full": False, "truncated": True}

DEFAULT_DIMS = (2, 3, 4, 5, 6)

#: Default sizes per dimension: geometric ranges chosen so that the whole
#: default run (4 distributions x 2 modes x these sizes, one seed) takes well
#: under a minute of wall time on a 2-core machine.  The number of simplices
#: per leaf grows roughly like 3^d d!, so the range shrinks fast with d.
DEFAULT_SIZES = {
    1: (4, 16, 64, 256, 1024, 4096, 16384),
    2: (4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192),
    3: (4, 8, 16, 32, 64, 128, 256, 512),
    4: (4, 8, 16, 32, 64),
    5: (4, 8, 16),
    6: (4, 8),
}

#: Per-run guards (defaults of ``--time-budget`` and ``--max-simplices``).
DEFAULT_TIME_BUDGET = 10.0
DEFAULT_MAX_SIMPLICES = 600_000

#: Columns of the CSV file, in order (also the keys of each run record).
COLUMNS = ("d", "dist", "mode", "balance", "n", "seed", "status", "total_edge_length",
           "mst_length", "L_over_mst", "L_over_mst_log2n", "n_steiner", "n_simplices",
           "n_leaves", "depth", "time_s", "mst_time_s", "note")


def default_sizes(d: int) -> tuple:
    """The default sizes for dimension ``d`` (beyond the table: 4 and 8)."""
    return DEFAULT_SIZES.get(int(d), (4, 8))


def make_points(dist: str, n: int, d: int, seed: int) -> np.ndarray:
    """The point set of one run; depends only on (seed, d, dist, n)."""
    _check_names("distribution", [dist], DISTRIBUTIONS)
    ss = np.random.SeedSequence([int(seed), int(d), int(n), zlib.crc32(dist.encode())])
    return np.ascontiguousarray(DISTRIBUTIONS[dist](int(n), int(d), np.random.default_rng(ss)),
                                dtype=np.float64)


def _check_names(what, names, allowed):
    bad = [x for x in names if x not in allowed]
    if bad:
        raise ValueError(f"unknown {what} {', '.join(repr(b) for b in bad)}; "
                         f"expected one of {', '.join(allowed)}")


# ----------------------------------------------------------------------------------------
# one run


#: Simplices per leaf assumed by the pre-run guard (the largest ratio measured
#: so far at the same d is used when it is larger).  The ratio depends on how
#: many faces of each leaf are split; these values are near the top of what
#: the four distributions give (d=6: from about 800 for a uniformly split root
#: up to about 9000 around a segment).
SIMPLICES_PER_LEAF_PRIOR = {1: 2.0, 2: 4.0, 3: 20.0, 4: 120.0, 5: 700.0, 6: 7000.0}


def _prior_spl(d):
    if d in SIMPLICES_PER_LEAF_PRIOR:
        return SIMPLICES_PER_LEAF_PRIOR[d]
    return SIMPLICES_PER_LEAF_PRIOR[6] * 10.0 ** (d - 6)


def _empty_row(d, dist, mode, balance, n, seed, status, note):
    row = {c: None for c in COLUMNS}
    row.update(d=int(d), dist=dist, mode=mode, balance=balance, n=int(n), seed=int(seed),
               status=status, note=note)
    return row


def run_one(d: int, dist: str, mode: str, n: int, seed: int, balance: str = "face", *,
            max_simplices: int | None = None, simplices_per_leaf: float | None = None) -> dict:
    """Triangulate one point set and measure it; returns a record with :data:`COLUMNS`.

    With ``max_simplices``, the tree is built first (milliseconds) and the run
    is skipped when ``leaves * simplices_per_leaf`` exceeds the budget
    (``simplices_per_leaf`` defaults to a prior per d).

    A ``ValueError`` from the point generator or from :func:`ndtree.triangulate`
    (e.g. two points too close for float64 to separate in the untruncated
    tree) gives ``status="skipped"`` with the message as ``note``; a
    ``MemoryError`` likewise.  Other exceptions propagate.
    """
    from .. import build, triangulate
    from ..emst import mst_length

    row = _empty_row(d, dist, mode, balance, n, seed, "ok", "")
    try:
        pts = make_points(dist, n, d, seed)
        if max_simplices is not None:
            leaves = build(pts, truncate=MODES[mode], balance=balance).n_leaves
            spl = simplices_per_leaf if simplices_per_leaf is not None else _prior_spl(d)
            predicted = leaves * spl
            if predicted > max_simplices:
                row.update(status="skipped", n_leaves=int(leaves),
                           note=f"guard: {leaves} leaves x {spl:.0f} simplices/leaf = "
                                f"{predicted:.3g} predicted simplices > budget {max_simplices}")
                return row
        t0 = time.perf_counter()
        tri = triangulate(pts, truncate=MODES[mode], balance=balance)
        L = float(tri.total_edge_length)
        t1 = time.perf_counter()
        mst = float(mst_length(pts))
        t2 = time.perf_counter()
    except ValueError as exc:
        row.update(status="skipped", note=f"ValueError: {exc}")
        return row
    except MemoryError:
        row.update(status="skipped", note="MemoryError: out of memory")
        return row
    ratio = L / mst
    row.update(total_edge_length=L, mst_length=mst, L_over_mst=ratio,
               L_over_mst_log2n=ratio / math.log2(n), n_steiner=int(tri.n_steiner),
               n_simplices=int(len(tri.simplices)), n_leaves=int(tri.tree.n_leaves),
               depth=int(tri.tree.depth), time_s=t1 - t0, mst_time_s=t2 - t1)
    return row


def _run_task(task):
    args, kwargs = task
    return run_one(*args, **kwargs)


# ----------------------------------------------------------------------------------------
# the run: groups of (d, dist, mode) walk their sizes upwards under the guards


class _Group:
    def __init__(self, d, dist, mode, sizes, seeds):
        self.d, self.dist, self.mode = d, dist, mode
        self.sizes, self.seeds = list(sizes), list(seeds)
        self.level = 0
        self.outstanding = 0
        self.current = []

    @property
    def n(self):
        return self.sizes[self.level]


def _guard_reason(rows, n_next, time_budget, max_simplices):
    """Why the sizes after the one of ``rows`` must be skipped, or ``None``.

    Skip when a run at the current size was skipped by the pre-run guard, took
    longer than the time budget or made more simplices than the budget, or
    when a linear extrapolation in n of the current size's worst run predicts
    that the next size would.
    """
    for r in rows:
        if r["status"] == "skipped" and r["note"].startswith("guard:"):
            return f"guard at n={r['n']}: {r['note'][len('guard: '):]}"
    ok = [r for r in rows if r["status"] == "ok"]
    if not ok:
        return None
    n = ok[0]["n"]
    t = max(r["time_s"] + r["mst_time_s"] for r in ok)
    s = max(r["n_simplices"] for r in ok)
    if time_budget is not None and t > time_budget:
        return f"guard: n={n} took {t:.1f}s > time budget {time_budget:g}s"
    if max_simplices is not None and s > max_simplices:
        return f"guard: n={n} made {s} simplices > budget {max_simplices}"
    f = n_next / n
    if time_budget is not None and t * f > time_budget:
        return f"guard: predicted {t * f:.1f}s > time budget {time_budget:g}s (n={n} took {t:.1f}s)"
    if max_simplices is not None and s * f > max_simplices:
        return (f"guard: predicted {int(s * f)} simplices > budget {max_simplices} "
                f"(n={n} made {s})")
    return None


def _normalise_sizes(sizes, dims):
    """``None`` | list of ints | {d: list} -> {d: sorted unique sizes}."""
    out = {}
    for d in dims:
        if sizes is None:
            s = default_sizes(d)
        elif isinstance(sizes, dict):
            s = sizes.get(d, default_sizes(d))
        else:
            s = sizes
        s = sorted({int(v) for v in s})
        if not s or s[0] < 2:
            raise ValueError(f"sizes must be integers >= 2, got {list(s)} for d={d}")
        out[d] = s
    return out


def _execute(groups, balance, jobs, time_budget, max_simplices, progress):
    """Run all groups; at most ``jobs`` runs at once, costliest (highest d, n) first.

    A group runs its sizes in increasing order, all seeds of a size before the
    next size, so that the guards can stop it before a size that would blow up.
    """
    rows = []
    available = []  # (group, seed)
    spl_by_d = {}   # largest measured simplices per leaf, per d (for the pre-run guard)
    for g in groups:
        available.extend((g, s) for s in g.seeds)
        g.outstanding = len(g.seeds)

    def finish(row, g):
        rows.append(row)
        g.current.append(row)
        g.outstanding -= 1
        if row["status"] == "ok" and row["n_leaves"]:
            spl = row["n_simplices"] / row["n_leaves"]
            spl_by_d[g.d] = max(spl_by_d.get(g.d, 0.0), spl)
        info = f"d={row['d']} {row['dist']} {row['mode']} n={row['n']}"
        if row["status"] != "ok":
            info += f" [{row['status']}]"
        progress.update(info=info)
        if g.outstanding:
            return
        # the group's size is complete: advance or stop under the guards
        level_rows, g.current = g.current, []
        g.level += 1
        if g.level >= len(g.sizes):
            return
        reason = _guard_reason(level_rows, g.n, time_budget, max_simplices)
        if reason is None:
            available.extend((g, s) for s in g.seeds)
            g.outstanding = len(g.seeds)
            return
        for n in g.sizes[g.level:]:
            for s in g.seeds:
                rows.append(_empty_row(g.d, g.dist, g.mode, balance, n, s, "skipped", reason))
                progress.update(info=f"d={g.d} {g.dist} {g.mode} n={n} [skipped]")
        g.level = len(g.sizes)

    def pop():
        i = max(range(len(available)), key=lambda k: (available[k][0].d, available[k][0].n))
        g, seed = available.pop(i)
        spl = max(_prior_spl(g.d), spl_by_d.get(g.d, 0.0))
        task = ((g.d, g.dist, g.mode, g.n, seed, balance),
                {"max_simplices": max_simplices, "simplices_per_leaf": spl})
        return task, g

    run_tasks(lambda: bool(available), pop, finish, _run_task, _died, jobs)
    return rows


def _died(task):
    d, dist, mode, n, seed, balance = task[0]
    return _empty_row(d, dist, mode, balance, n, seed, "skipped",
                      "worker process died (out of memory?)")


def run_experiment(dims=DEFAULT_DIMS, sizes=None, dists=tuple(DISTRIBUTIONS), modes=tuple(MODES),
                   seeds=(0,), out="results/theorem10", balance="face", quiet=False, *,
                   jobs=None, time_budget=DEFAULT_TIME_BUDGET, max_simplices=DEFAULT_MAX_SIMPLICES,
                   plot=True, stdout=None, stderr=None) -> dict:
    """Run the Theorem 10 experiment and write CSV, JSON and PNG to ``out``.

    Parameters
    ----------
    dims : sequence of int
    sizes : None, sequence of int, or dict {d: sequence of int}
        ``None``: :data:`DEFAULT_SIZES`.  A sequence applies to every d; a dict
        gives sizes per d (dimensions missing from it use the default).
    dists : sequence of str
        Keys of :data:`DISTRIBUTIONS`.
    modes : sequence of str
        Keys of :data:`MODES` (``"full"``, ``"truncated"``).
    seeds : sequence of int
    out : path or None
        Output folder (created); ``None`` writes nothing.
    balance : {"face", "full"}
    quiet : bool
        Print nothing (no table, no progress, no fits).
    jobs : int or None
        Parallel worker processes; ``None``: ``min(2, cpu count)``; 1 runs in
        this process.
    time_budget : float or None
        Seconds: once a run of a (d, dist, mode) takes longer (triangulation
        plus MST), or is predicted to (linearly in n), larger n are skipped.
    max_simplices : int or None
        The same guard on the number of simplices (memory).
    plot : bool
        Draw the PNGs (needs matplotlib, the extra ``mwst[plot]``).

    Returns
    -------
    dict
        The content of the JSON file: ``settings``, ``runs`` (records with
        :data:`COLUMNS`), ``fits`` (see :func:`fit`), ``environment``,
        ``wall_time_s`` and ``files``.
    """
    from ..tree import BALANCE_MODES

    stdout = sys.stdout if stdout is None else stdout
    stderr = sys.stderr if stderr is None else stderr
    dims = [int(d) for d in dims]
    if not dims or min(dims) < 1:
        raise ValueError(f"dims must be integers >= 1, got {dims}")
    dists, modes, seeds = list(dists), list(modes), [int(s) for s in seeds]
    _check_names("distribution", dists, DISTRIBUTIONS)
    _check_names("mode", modes, MODES)
    _check_names("balance", [balance], BALANCE_MODES)
    if not seeds:
        raise ValueError("seeds must not be empty")
    size_map = _normalise_sizes(sizes, dims)
    if jobs is None:
        jobs = min(2, os.cpu_count() or 1)
    jobs = max(1, int(jobs))

    groups = [_Group(d, dist, mode, size_map[d], seeds)
              for d in dims for dist in dists for mode in modes]
    total = sum(len(g.sizes) * len(g.seeds) for g in groups)
    t0 = time.perf_counter()
    with Progress(total, label="theorem10", file=stderr, enabled=not quiet) as bar:
        rows = _execute(groups, balance, jobs, time_budget, max_simplices, bar)
    wall = time.perf_counter() - t0
    order = {(d, di, mo): i for i, (d, di, mo) in
             enumerate((d, di, mo) for d in dims for di in dists for mo in modes)}
    rows.sort(key=lambda r: (order[(r["d"], r["dist"], r["mode"])], r["n"], r["seed"]))

    fits = fit(rows)
    import scipy
    result = {
        "experiment": "theorem10",
        "claim": ("Eppstein, Section 5, Theorem 10: total edge length <= exp(c d) log n * MST "
                  "for the quadtree and truncated quadtree triangulations from one root box"),
        "settings": {"dims": dims, "sizes": {str(d): size_map[d] for d in dims}, "dists": dists,
                     "modes": modes, "seeds": seeds, "balance": balance, "jobs": jobs,
                     "time_budget_s": time_budget, "max_simplices": max_simplices},
        "environment": {"python": platform.python_version(), "numpy": np.__version__,
                        "scipy": scipy.__version__, "platform": platform.platform(),
                        "cpu_count": os.cpu_count()},
        "wall_time_s": wall,
        "runs": rows,
        "fits": fits,
        "files": {},
    }
    if not quiet:
        print(format_table(rows), file=stdout)
        print("", file=stdout)
        print(format_fits(fits), file=stdout)
    if out is not None:
        os.makedirs(out, exist_ok=True)
        csv_path = os.path.join(out, "theorem10.csv")
        json_path = os.path.join(out, "theorem10.json")
        result["files"] = {"csv": csv_path, "json": json_path}
        if plot:
            try:
                pngs = plot_results(rows, fits, out)
            except ImportError:
                pngs = None
                if not quiet:
                    print("matplotlib is not installed: wrote CSV and JSON but no PNG; "
                          "install the extra mwst[plot] (pip install 'mwst[plot]')", file=stdout)
            if pngs:
                result["files"].update(pngs)
        write_csv(csv_path, COLUMNS, rows)
        write_json(result, json_path)
        if not quiet:
            print("", file=stdout)
            for k, v in result["files"].items():
                print(f"wrote {k:8s} {v}", file=stdout)
    if not quiet:
        n_ok = sum(r["status"] == "ok" for r in rows)
        print(f"{n_ok}/{len(rows)} runs measured, {len(rows) - n_ok} skipped; "
              f"wall time {wall:.1f}s with {jobs} worker(s)", file=stdout)
    return result


# ----------------------------------------------------------------------------------------
# fits


def linear_fit(x, y) -> dict:
    """Least-squares line ``y = a + b x``.

    Returns ``{"a", "b", "b_se", "r2", "points"}``; ``b_se`` (standard error of
    the slope) is ``None`` with fewer than three points, ``r2`` is ``None``
    when ``y`` is constant.  Fewer than two distinct ``x`` raise ``ValueError``.

    >>> f = linear_fit([1, 2, 3, 4], [3, 5, 7, 9])
    >>> round(f["a"], 12), round(f["b"], 12), f["r2"]
    (1.0, 2.0, 1.0)
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError("x and y must be 1-d arrays of the same length")
    if len(np.unique(x)) < 2:
        raise ValueError("a line needs at least two distinct x values")
    coef, se, r2 = _lstsq(np.stack([np.ones_like(x), x], axis=1), y)
    return {"a": float(coef[0]), "b": float(coef[1]), "b_se": se[1], "r2": r2,
            "points": int(len(x))}


def _lstsq(X, y):
    """Coefficients, their standard errors (``None`` without residual degrees of
    freedom) and R^2 of the least-squares fit ``y ~ X``."""
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ coef
    m, k = X.shape
    rss = float(resid @ resid)
    tss = float(np.sum((y - y.mean()) ** 2))
    r2 = min(1.0, 1.0 - rss / tss) if tss > 0 else None
    if m > k:
        cov = rss / (m - k) * np.linalg.pinv(X.T @ X)
        se = [float(math.sqrt(max(v, 0.0))) for v in np.diag(cov)]
    else:
        se = [None] * k
    return coef, se, r2


def _stats(values):
    v = np.asarray(values, dtype=np.float64)
    sd = float(v.std(ddof=1)) if len(v) > 1 else None
    return {"mean": float(v.mean()), "sd": sd, "runs": int(len(v))}


def fit(rows, sigmas: float = 2.0) -> dict:
    """Fits of Theorem 10's claim, from run records (``status == "ok"`` only).

    Returns
    -------
    dict with
    ``per_config`` : list, one per (d, dist, mode) with at least one run:
        ``a, b, b_se, r2`` of ``L/MST = a + b log2 n`` over all runs;
        ``q, q_se``: the curvature of ``L/MST = a' + b' log2 n + q (log2 n)^2``
        fitted over the upper sizes ``n >= q_from_n`` (the largest half, at
        least four; none with fewer than four sizes): ``q`` significantly above
        0 means growth faster than log n at the large end of the range;
        ``ratio_log_min_n`` / ``ratio_log_max_n``: mean, sd and number of runs
        of ``L/(MST log2 n)`` at the smallest and largest measured n;
        ``rise`` (largest-n minus smallest-n value), ``noise`` and
        ``rise_exceeds_noise``: the rise is compared with ``sigmas`` standard
        errors of the difference; each end's standard error is the larger of
        the seed scatter (sd / sqrt(runs)) and the scatter of the per-n means
        about their own line in log2 n (which also captures the dyadic
        oscillation of tree sizes with n);
        ``faster_than_log``: True when ``q`` is significantly positive, False
        when it is not (or there is no rise), None when too few sizes to tell;
        ``verdict``: one sentence.
        A rise alone is not faster-than-log growth: with ``a < 0`` the ratio
        ``L/(MST log2 n) = b + a / log2 n`` climbs towards ``b``.
    ``across_d`` : list, one per (dist, mode): ``constants`` {d: C_d} with
        ``C_d = max over n and seeds of L/(MST log2 n)``, the fit
        ``ln C_d = c d + c0`` (``c, c0, c_se, r2``), ``factor_per_dim = exp(c)``
        and ``increments`` (ln C_{d+1} - ln C_d) / 1.
    ``across_d_overall`` : the same fit for the envelope (max over the
        (dist, mode) pairs at each d, using only the dimensions where every
        pair was measured, so that a missing pair cannot bend it), plus
        ``pooled``: one common slope ``c`` with an intercept per (dist, mode)
        (fixed effects) over all constants.
    """
    ok = [r for r in rows if r.get("status") == "ok"]
    keys = []
    for r in ok:
        k = (r["d"], r["dist"], r["mode"])
        if k not in keys:
            keys.append(k)
    per = [_fit_config(k, [r for r in ok if (r["d"], r["dist"], r["mode"]) == k], sigmas)
           for k in keys]

    # (b) the constant across d
    combos = []
    for e in per:
        if (e["dist"], e["mode"]) not in combos:
            combos.append((e["dist"], e["mode"]))
    across = []
    for dist, mode in combos:
        consts = {e["d"]: e["max_ratio_log"] for e in per if (e["dist"], e["mode"]) == (dist, mode)}
        across.append(dict(dist=dist, mode=mode, **_fit_dims(consts)))
    dims = sorted({e["d"] for e in per})
    complete = [d for d in dims
                if {(e["dist"], e["mode"]) for e in per if e["d"] == d} == set(combos)]
    envelope = {d: max(e["max_ratio_log"] for e in per if e["d"] == d) for d in complete}
    overall = dict(what="envelope: max over distributions and modes at each d where all were "
                        "measured", dims_left_out=[d for d in dims if d not in complete],
                   **_fit_dims(envelope))
    overall["pooled"] = _pooled_fit(across)
    return {"per_config": per, "across_d": across, "across_d_overall": overall,
            "sigmas": sigmas}


def _fit_config(key, rs, sigmas):
    d, dist, mode = key
    ns = sorted({r["n"] for r in rs})
    e = {"d": d, "dist": dist, "mode": mode, "sizes": ns, "runs": len(rs)}
    by_n = {n: [r["L_over_mst_log2n"] for r in rs if r["n"] == n] for n in ns}
    e["ratio_log_min_n"] = dict(n=ns[0], **_stats(by_n[ns[0]]))
    e["ratio_log_max_n"] = dict(n=ns[-1], **_stats(by_n[ns[-1]]))
    e["max_ratio_log"] = float(max(r["L_over_mst_log2n"] for r in rs))
    e.update(a=None, b=None, b_se=None, r2=None, q=None, q_se=None, q_from_n=None, rise=None,
             noise=None,
             rise_exceeds_noise=None, faster_than_log=None)
    if len(ns) < 2:
        e["verdict"] = f"only one size (n={ns[0]}): no fit"
        return e
    x = np.array([math.log2(r["n"]) for r in rs])
    y = np.array([r["L_over_mst"] for r in rs])
    lf = linear_fit(x, y)
    e.update(a=lf["a"], b=lf["b"], b_se=lf["b_se"], r2=lf["r2"])
    if len(ns) >= 4:
        # curvature over the upper sizes only: the asymptotic question is whether the
        # growth in log n speeds up at large n, not how it starts at n = 4
        n_from = ns[-max(4, math.ceil(len(ns) / 2))]
        sel = x >= math.log2(n_from)
        xs = x[sel]
        coef, se, _ = _lstsq(np.stack([np.ones_like(xs), xs, xs * xs], axis=1), y[sel])
        e.update(q=float(coef[2]), q_se=se[2], q_from_n=int(n_from))
    # noise of the per-n means of L/(MST log2 n)
    means = np.array([np.mean(by_n[n]) for n in ns])
    resid_sd = 0.0
    if len(ns) >= 3:
        lf2 = linear_fit(np.log2(ns), means)
        res = means - (lf2["a"] + lf2["b"] * np.log2(ns))
        resid_sd = float(np.sqrt(np.sum(res ** 2) / (len(ns) - 2)))

    def se_at(n):
        v = by_n[n]
        seed_se = float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else 0.0
        return max(seed_se, resid_sd)

    lo, hi = e["ratio_log_min_n"]["mean"], e["ratio_log_max_n"]["mean"]
    rise = hi - lo
    noise = sigmas * math.hypot(se_at(ns[0]), se_at(ns[-1]))
    e.update(rise=rise, noise=noise)
    slope = f"b = {lf['b']:.3g}"
    if lf["b_se"] is not None:
        sig = abs(lf["b"]) > sigmas * lf["b_se"]
        trend = ("grows with log2 n" if lf["b"] > 0 else "falls with log2 n") if sig \
            else "flat in log2 n within noise"
        slope += f" +- {lf['b_se']:.2g} (L/MST {trend})"
    span = f"L/(MST log2 n) {lo:.3g} at n={ns[0]} -> {hi:.3g} at n={ns[-1]}"
    convex = None
    if e["q"] is not None and e["q_se"] is not None:
        convex = e["q"] > sigmas * e["q_se"]
    if noise == 0.0:
        verdict = f"{span}; noise unknown (one seed, two sizes): no conclusion"
        if rise > 0:
            verdict += " (it rose)"
    elif rise <= noise:
        e["rise_exceeds_noise"] = False
        e["faster_than_log"] = False
        verdict = f"{span}: no rise beyond noise {noise:.2g}: consistent with L = O(log n) MST"
    else:
        e["rise_exceeds_noise"] = True
        verdict = f"{span}: ROSE by {rise:.3g} > noise {noise:.2g}"
        if convex is None:
            verdict += ("; too few sizes to tell faster-than-log growth from the climb of "
                        "b + a/log2 n to b: no conclusion")
        elif convex:
            e["faster_than_log"] = True
            verdict += (f"; L/MST is convex in log2 n for n >= {e['q_from_n']} (q = {e['q']:.3g} "
                        f"+- {e['q_se']:.2g}): faster than log n over this range -- does NOT "
                        "support the bound here (unless pre-asymptotic)")
        else:
            e["faster_than_log"] = False
            verdict += (f"; but L/MST has no significant curvature in log2 n for n >= "
                        f"{e['q_from_n']} (q = {e['q']:.3g} +- {e['q_se']:.2g}) and a = {lf['a']:.3g}"
                        + (" < 0, so the rise is L/(MST log2 n) = b + a/log2 n climbing to "
                           f"b = {lf['b']:.3g}: consistent with O(log n)" if lf["a"] < 0 else
                           ": consistent with O(log n) within noise"))
    e["verdict"] = f"{slope}; {verdict}"
    return e


def _fit_dims(consts):
    ds = sorted(consts)
    out = {"constants": {str(d): consts[d] for d in ds}}
    if len(ds) < 2:
        out.update(c=None, c0=None, c_se=None, r2=None, factor_per_dim=None, increments=None,
                   verdict="fewer than two dimensions: no fit")
        return out
    logs = [math.log(consts[d]) for d in ds]
    lf = linear_fit(ds, logs)
    inc = [(logs[i + 1] - logs[i]) / (ds[i + 1] - ds[i]) for i in range(len(ds) - 1)]
    out.update(c=lf["b"], c0=lf["a"], c_se=lf["b_se"], r2=lf["r2"],
               factor_per_dim=math.exp(lf["b"]), increments=inc)
    if len(inc) >= 3 and all(inc[i + 1] > inc[i] for i in range(len(inc) - 1)):
        shape = ("the per-dimension increments of ln C_d increase steadily: faster than "
                 "exponential in d over this range -- exp(c d) does not describe it here")
    elif len(inc) >= 2 and inc[-1] > 1.5 * max(inc[:-1]) and inc[-1] > 0.2:
        shape = ("the last increment of ln C_d is the largest: possibly faster than "
                 "exponential in d")
    elif len(inc) < 2:
        shape = "two dimensions only: the shape of the growth cannot be judged"
    else:
        shape = "no steady acceleration of ln C_d: consistent with exp(c d)"
    r2 = "" if lf["r2"] is None else f", R^2 {lf['r2']:.3f}"
    out["verdict"] = f"c = {lf['b']:.3f} (x{math.exp(lf['b']):.2f} per dimension{r2}); {shape}"
    return out


def _pooled_fit(across):
    """ln C = c d + c0[dist, mode]: one slope, an intercept per pair (fixed effects)."""
    used = [e for e in across if len(e["constants"]) >= 2]
    if not used:
        return None
    xs, ys = [], []
    for e in used:
        ds = np.array([int(k) for k in e["constants"]], dtype=np.float64)
        ls = np.log(np.array(list(e["constants"].values()), dtype=np.float64))
        xs.append(ds - ds.mean())
        ys.append(ls - ls.mean())
    x, y = np.concatenate(xs), np.concatenate(ys)
    sxx = float(x @ x)
    c = float(x @ y) / sxx
    dof = len(x) - len(used) - 1
    rss = float(np.sum((y - c * x) ** 2))
    c_se = math.sqrt(rss / dof / sxx) if dof > 0 else None
    return {"c": c, "c_se": c_se, "factor_per_dim": math.exp(c), "points": int(len(x)),
            "pairs": len(used)}


# ----------------------------------------------------------------------------------------
# output


def _fmt(v, kind):
    if v is None:
        return "-"
    if kind == "g":
        return f"{v:.5g}"
    if kind == "g4":
        return f"{v:.4g}"
    if kind == "f2":
        return f"{v:.2f}"
    if kind == "f3":
        return f"{v:.3f}"
    if kind == "t":
        return f"{v:.2f}"
    return str(v)


_TABLE = (("d", "d", "s"), ("dist", "dist", "s"), ("mode", "mode", "s"), ("n", "n", "s"),
          ("seed", "seed", "s"), ("L", "total_edge_length", "g"), ("MST", "mst_length", "g"),
          ("L/MST", "L_over_mst", "f2"), ("L/(MST lg n)", "L_over_mst_log2n", "f3"),
          ("steiner", "n_steiner", "s"), ("simplices", "n_simplices", "s"),
          ("leaves", "n_leaves", "s"), ("depth", "depth", "s"), ("time_s", "time_s", "t"),
          ("note", "note", "s"))


def format_table(rows) -> str:
    """Aligned text table of run records (numbers right-aligned)."""
    head = [h for h, _, _ in _TABLE]
    body = []
    for r in rows:
        cells = []
        for _, key, kind in _TABLE:
            v = r.get(key)
            if key == "time_s" and v is not None and r.get("mst_time_s") is not None:
                v = v + r["mst_time_s"]
            if key == "note":
                v = v or ("" if r.get("status") == "ok" else r.get("status"))
                if v and len(v) > 110:
                    v = v[:107] + "..."
            cells.append(_fmt(v, kind) if key != "note" else (v or ""))
        body.append(cells)
    widths = [max([len(head[i])] + [len(b[i]) for b in body]) for i in range(len(head))]
    left = {"dist", "mode", "note"}

    def line(cells):
        out = []
        for i, c in enumerate(cells):
            out.append(c.ljust(widths[i]) if head[i] in left else c.rjust(widths[i]))
        return "  ".join(out).rstrip()

    sep = "  ".join("-" * w for w in widths)
    return "\n".join([line(head), sep] + [line(b) for b in body])


def format_fits(fits) -> str:
    """The fitted constants and verdicts as text."""
    sig = fits["sigmas"]
    lines = ["Theorem 10, fit (a): L/MST = a + b log2 n per (d, distribution, mode)",
             "  rise = L/(MST log2 n) at the largest n minus at the smallest n; noise = "
             f"{sig:g} standard errors of that difference; q = curvature of L/MST in log2 n "
             "over the upper half of the sizes (faster than log n if q > 0 beyond noise)"]
    head = ("d", "dist", "mode", "sizes", "a", "b", "+-", "R^2", "q", "+-",
            "L/(MST lg n)@max n", "rise", "noise", "rise>noise", "faster than log")
    yn = lambda v: "-" if v is None else ("YES" if v else "no")  # noqa: E731
    body = []
    for e in fits["per_config"]:
        sizes = f"{e['sizes'][0]}..{e['sizes'][-1]}" if len(e["sizes"]) > 1 else str(e["sizes"][0])
        body.append((str(e["d"]), e["dist"], e["mode"], sizes, _fmt(e["a"], "g4"),
                     _fmt(e["b"], "g4"), _fmt(e["b_se"], "g4"), _fmt(e["r2"], "f2"),
                     _fmt(e["q"], "g4"), _fmt(e["q_se"], "g4"),
                     _fmt(e["ratio_log_max_n"]["mean"], "g4"), _fmt(e["rise"], "g4"),
                     _fmt(e["noise"], "g4"), yn(e["rise_exceeds_noise"]),
                     yn(e["faster_than_log"])))
    widths = [max([len(head[i])] + [len(b[i]) for b in body]) for i in range(len(head))]

    def fmt_row(cells):
        return "  " + "  ".join(c.ljust(widths[i]) if i in (1, 2, 3) else c.rjust(widths[i])
                                for i, c in enumerate(cells)).rstrip()

    lines.append(fmt_row(head))
    lines.extend(fmt_row(b) for b in body)
    per = fits["per_config"]
    judged = [e for e in per if e["rise_exceeds_noise"] is not None]
    rising = [e for e in judged if e["rise_exceeds_noise"]]
    faster = [e for e in per if e["faster_than_log"]]
    undecided = [e for e in rising if e["faster_than_log"] is None]
    lines.append(f"  L/(MST log2 n) at the largest n exceeds its smallest-n value beyond noise in "
                 f"{len(rising)} of {len(judged)} configurations with a noise estimate"
                 + (f" ({len(per) - len(judged)} more have one size or no noise estimate)"
                    if len(per) > len(judged) else "") + ".")
    if rising:
        lines.append(f"  Of those, {len(faster)} grow faster than log n over the measured range "
                     f"(significant curvature q > 0), {len(undecided)} have too few sizes to "
                     f"tell, and {len(rising) - len(faster) - len(undecided)} are a line in "
                     "log2 n (a rise from a < 0, still O(log n)).")
    if faster:
        lines.append("  NOT supported over the measured range (faster than log n):")
        for e in faster:
            lines.append(f"    d={e['d']} {e['dist']} {e['mode']}: {e['verdict']}")
    elif judged:
        lines.append("  No configuration shows growth faster than log n: consistent with "
                     "Theorem 10's L = O(log n) MST at each d.")
    lines.append("")
    lines.append("Theorem 10, fit (b): ln C_d = c d + c0, C_d = max over n and seeds of "
                 "L/(MST log2 n)")
    for e in fits["across_d"]:
        lines.append(f"  {e['dist']:9s} {e['mode']:9s} " + _dims_text(e))
    o = fits["across_d_overall"]
    left = f" (d={','.join(map(str, o['dims_left_out']))} left out: not every pair measured)" \
        if o.get("dims_left_out") else ""
    lines.append(f"  {'overall':9s} {'envelope':9s} " + _dims_text(o) + left)
    p = o.get("pooled")
    if p:
        se = "" if p["c_se"] is None else f" +- {p['c_se']:.3f}"
        lines.append(f"  {'overall':9s} {'pooled':9s} c = {p['c']:.3f}{se} (x{p['factor_per_dim']:.2f} "
                     f"per dimension), one slope with an intercept per (distribution, mode), "
                     f"{p['points']} constants")
    return "\n".join(lines)


def _dims_text(e):
    consts = ", ".join(f"d={d}: {v:.3g}" for d, v in e["constants"].items())
    if e["c"] is None:
        return f"{e['verdict']} [{consts}]"
    se = "" if e["c_se"] is None else f" +- {e['c_se']:.3f}"
    return f"c = {e['c']:.3f}{se}, c0 = {e['c0']:.2f}; {e['verdict'].split('; ', 1)[1]} [{consts}]"


_COLOURS = {"uniform": "#1f77b4", "clustered": "#ff7f0e", "sphere": "#2ca02c",
            "segment": "#d62728"}


def _line_style(dist, mode):
    """Colour per distribution; full = thick solid filled, truncated = thin dashed hollow
    (drawn on top, so where the two coincide both stay visible)."""
    col = _COLOURS.get(dist, "0.3")
    if mode == "full":
        return dict(color=col, linestyle="-", linewidth=2.4, alpha=0.55, marker="o",
                    markersize=5, label=f"{dist}, {mode}")
    return dict(color=col, linestyle="--", linewidth=1.2, marker="s", markersize=3.5,
                markerfacecolor="white", label=f"{dist}, {mode}")


def plot_results(rows, fits, out) -> dict:
    """Draw ``theorem10.png`` and ``theorem10_constant.png`` into ``out``.

    Raises ``ImportError`` when matplotlib is missing (extra ``mwst[plot]``).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ok = [r for r in rows if r["status"] == "ok"]
    dims = sorted({r["d"] for r in rows})
    combos = []
    for r in rows:
        if (r["dist"], r["mode"]) not in combos:
            combos.append((r["dist"], r["mode"]))
    files = {}
    nd = max(1, len(dims))
    fig, axes = plt.subplots(2, nd, figsize=(3.3 * nd + 0.6, 6.8), squeeze=False,
                             constrained_layout=True)
    for j, d in enumerate(dims):
        missing = []
        for dist, mode in combos:
            rs = [r for r in ok if (r["d"], r["dist"], r["mode"]) == (d, dist, mode)]
            if not rs:
                missing.append(f"{dist} {mode}")
                continue
            ns = sorted({r["n"] for r in rs})
            for i, key in enumerate(("L_over_mst", "L_over_mst_log2n")):
                vals = [[r[key] for r in rs if r["n"] == n] for n in ns]
                mean = np.array([np.mean(v) for v in vals])
                lo = mean - np.array([np.min(v) for v in vals])
                hi = np.array([np.max(v) for v in vals]) - mean
                axes[i, j].errorbar(ns, mean, yerr=[lo, hi] if max(map(len, vals)) > 1 else None,
                                    capsize=2, **_line_style(dist, mode))
        for i in range(2):
            ax = axes[i, j]
            ax.set_xscale("log", base=2)
            ax.set_yscale("log")
            ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.yaxis.set_minor_formatter(NullFormatter())
            ax.grid(True, which="major", alpha=0.35)
            ax.grid(True, which="minor", alpha=0.12)
            ax.set_xlabel("n")
        title = f"d = {d}"
        if missing:
            # name a distribution once when all its modes are missing
            gone = []
            for dist in dict.fromkeys(di for di, _ in combos):
                ms = [m for di, m in combos if di == dist]
                miss = [m for m in ms if f"{dist} {m}" in missing]
                if miss and len(miss) == len(ms):
                    gone.append(dist)
                elif miss:
                    gone.extend(f"{dist} {m}" for m in miss)
            title += "\nno data (skipped): " + ", ".join(gone)
        axes[0, j].set_title(title, fontsize="medium" if not missing else "small")
    axes[0, 0].set_ylabel("L / MST")
    axes[1, 0].set_ylabel("L / (MST log2 n)")
    handles = [Line2D([], [], **_line_style(dist, mode)) for dist, mode in combos]
    if handles:
        fig.legend(handles, [h.get_label() for h in handles], loc="outside lower center",
                   ncol=min(4, len(handles)), fontsize="small", frameon=False)
    fig.suptitle("Theorem 10: total edge length L of the 2^d-tree triangulation vs MST length "
                 "(top: L/MST; bottom: L/(MST log2 n), bounded if L = O(log n) MST; log-log axes)",
                 fontsize="medium")
    path = os.path.join(out, "theorem10.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    files["png"] = path

    # C_d against d, log-y, with the fitted exp(c d + c0) lines
    fig, ax = plt.subplots(figsize=(7.2, 5.0), constrained_layout=True)
    for e in fits["across_d"]:
        ds = np.array([int(k) for k in e["constants"]], dtype=float)
        cs = list(e["constants"].values())
        st = _line_style(e["dist"], e["mode"])
        st["label"] += f" (c={e['c']:.2f})" if e["c"] is not None else ""
        shift = -0.07 if e["mode"] == "full" else 0.07  # side by side where they coincide
        ax.plot(ds + shift, cs, **{**st, "linestyle": "none", "alpha": 0.9})
        if e["c"] is not None:
            xx = np.linspace(ds.min(), ds.max(), 50)
            ax.plot(xx, np.exp(e["c0"] + e["c"] * xx), linestyle=st["linestyle"],
                    color=st["color"], linewidth=1, alpha=0.6)
    o = fits["across_d_overall"]
    if o["c"] is not None:
        ds = [int(k) for k in o["constants"]]
        xx = np.linspace(min(ds), max(ds), 50)
        ax.plot(xx, np.exp(o["c0"] + o["c"] * xx), color="black", linewidth=2, alpha=0.5,
                label=f"envelope fit: c={o['c']:.2f}")
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.set_xlabel("d")
    ax.set_xticks(dims)
    ax.set_ylabel("C_d = max over n of L / (MST log2 n)")
    ax.set_title("Theorem 10: growth of the constant with d; lines: fits ln C_d = c d + c0",
                 fontsize="medium")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="x-small", ncol=2)
    path = os.path.join(out, "theorem10_constant.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    files["png_constant"] = path
    return files


# ----------------------------------------------------------------------------------------
# command line


def _int_list(text):
    try:
        vals = [int(t) for t in text.replace(",", " ").split()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected integers, got {text!r}") from None
    return vals


def _name_list(allowed, what):
    def parse(text):
        vals = [t for t in text.replace(",", " ").split() if t]
        bad = [v for v in vals if v not in allowed]
        if bad:
            raise argparse.ArgumentTypeError(
                f"unknown {what} {', '.join(repr(b) for b in bad)}; "
                f"choose from {', '.join(allowed)}")
        return vals
    return parse


def _size_spec(text):
    """``64,256`` (all d) or ``2:64,256`` (that d only)."""
    if ":" in text:
        d, _, rest = text.partition(":")
        try:
            d = int(d)
        except ValueError:
            raise argparse.ArgumentTypeError(f"bad size spec {text!r}: expected D:N,N,...") from None
        return (d, _int_list(rest))
    return (None, _int_list(text))


def configure_parser(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``experiment`` options to ``p`` (a subparser of ``python -m ndtree``)."""
    p.description = ("Theorem 10 (Eppstein, Section 5): the 2^d-tree and truncated 2^d-tree "
                     "triangulations from a single root box have total edge length L <= "
                     "exp(c d) log n times the MST length.  Measures L/MST and L/(MST log2 n) "
                     "over dimensions, distributions, modes and sizes; prints a table and the "
                     "fits; writes CSV, JSON and PNG.")
    p.add_argument("--dims", type=_int_list, nargs="+", default=None,
                   metavar="D", help="dimensions, e.g. '2,3,4' or '2 3 4' (default: "
                                     + ",".join(map(str, DEFAULT_DIMS)) + ")")
    sizes_help = "; ".join(f"d={d}: {s[0]}..{s[-1]}" for d, s in DEFAULT_SIZES.items() if d > 1)
    p.add_argument("--sizes", type=_size_spec, nargs="+", default=None, metavar="SPEC",
                   help="point counts: '64,256,1024' for every d, or 'D:N,N,...' for one d "
                        "(others keep the default); default: geometric per d, doubling: "
                        + sizes_help)
    p.add_argument("--dists", type=_name_list(tuple(DISTRIBUTIONS), "distribution"), nargs="+",
                   default=None, metavar="NAME",
                   help="point distributions: uniform (unit cube), clustered (Gaussian blobs), "
                        "sphere (unit sphere S^{d-1}, the Theorem 7 family), segment (a segment "
                        "in general position) (default: all)")
    p.add_argument("--modes", type=_name_list(tuple(MODES), "mode"), nargs="+",
                   default=None, metavar="MODE",
                   help="full = untruncated tree (Section 2.1), truncated = truncated tree "
                        "(Section 3.1) (default: both)")
    p.add_argument("--balance", choices=("face", "full"), default="face",
                   help="balance rule of the tree (default: face)")
    p.add_argument("--seeds", type=_int_list, nargs="+", default=None, metavar="S",
                   help="random seeds, e.g. '0,1,2' (default: 0)")
    p.add_argument("--out", default=os.path.join("results", "theorem10"),
                   help="output folder for theorem10.csv/.json/.png (default: results/theorem10)")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes (default: min(2, number of CPUs); 1 = no subprocesses)")
    p.add_argument("--time-budget", type=float, default=DEFAULT_TIME_BUDGET,
                   help="seconds per run: once a run of a (d, dist, mode) takes longer, or is "
                        "predicted to (linear in n), its larger n are skipped (noted in the table; default: %(default)s)")
    p.add_argument("--max-simplices", type=int, default=DEFAULT_MAX_SIMPLICES,
                   help="the same guard on the number of simplices (memory; default: %(default)s)")
    p.add_argument("--no-plot", action="store_true", help="do not draw the PNGs")
    p.add_argument("--quiet", action="store_true",
                   help="print nothing (no table, progress or fits); files are still written")
    p.set_defaults(func=main)
    return p


def _flatten(lists, default=None):
    if lists is None:
        return list(default)
    return [v for sub in lists for v in sub]


def main(args: argparse.Namespace) -> int:
    """Run the experiment from parsed arguments; returns the exit status."""
    dims = _flatten(args.dims, DEFAULT_DIMS)
    sizes = None
    if args.sizes:
        common, per = None, {}
        for d, vals in args.sizes:
            if d is None:
                common = (common or []) + vals
            else:
                per.setdefault(d, []).extend(vals)
        if per:
            sizes = {d: per.get(d, common if common else default_sizes(d)) for d in dims}
        else:
            sizes = common
    run_experiment(dims=dims, sizes=sizes, dists=_flatten(args.dists, DISTRIBUTIONS),
                   modes=_flatten(args.modes, MODES), seeds=_flatten(args.seeds, (0,)), out=args.out,
                   balance=args.balance, quiet=args.quiet, jobs=args.jobs,
                   time_budget=args.time_budget, max_simplices=args.max_simplices,
                   plot=not args.no_plot)
    return 0
