"""The Theorem 10 experiment (Section 5): :func:`run_experiment` runs every
(d, distribution, mode, n, seed), fits the results and writes the result files."""
from __future__ import annotations

import os
import sys
import time

from .._progress import Progress
from .files import environment, write_files
from .fits import fit
from .report import format_fits, format_table
from .scheduler import SizeLadder, execute, normalise_sizes
from .settings import (DEFAULT_DIMS, DEFAULT_MAX_SIMPLICES, DEFAULT_TIME_BUDGET, DISTRIBUTIONS,
                       MODES, check_names)

__all__ = ["run_experiment"]

#: The claim under test, as recorded in the JSON file.
CLAIM = ("Eppstein, Section 5, Theorem 10: total edge length <= exp(c d) log n * MST "
         "for the quadtree and truncated quadtree triangulations from one root box")


def run_experiment(dims=DEFAULT_DIMS, sizes=None, dists=tuple(DISTRIBUTIONS), modes=tuple(MODES),
                   seeds=(0,), out="results/theorem10", balance="face", quiet=False, *,
                   jobs=None, time_budget=DEFAULT_TIME_BUDGET, max_simplices=DEFAULT_MAX_SIMPLICES,
                   plot=True, stdout=None, stderr=None) -> dict:
    """Run the Theorem 10 experiment and write CSV, JSON and PNG to ``out``.

    Theorem 10 (Section 5) bounds the total edge length ``L`` of the 2^d-tree
    and truncated 2^d-tree triangulations from one root box by
    ``exp(c d) log n`` times the MST length; every run measures ``L/MST`` and
    ``L/(MST log2 n)``, and :func:`~ndtree.experiment.fits.fit` tests both
    parts of the bound on the records.

    Parameters
    ----------
    dims : sequence of int
        Dimensions (>= 1).
    sizes : None, sequence of int, or dict {d: sequence of int}
        ``None``: :data:`~ndtree.experiment.settings.DEFAULT_SIZES`.  A
        sequence applies to every d; a dict gives sizes per d (dimensions
        missing from it use the default).
    dists : sequence of str
        Keys of :data:`~ndtree.experiment.settings.DISTRIBUTIONS`.
    modes : sequence of str
        Keys of :data:`~ndtree.experiment.settings.MODES` (``"full"``, ``"truncated"``).
    seeds : sequence of int
        Random seeds (not empty).
    out : path or None
        Output folder (created); ``None`` writes nothing.
    balance : {"face", "full"}
        Balance rule of the tree.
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
    stdout, stderr : text stream or None
        Where the table and fits, and the progress bar, go (default: the
        ``sys`` streams).

    Returns
    -------
    dict
        The content of the JSON file: ``settings``, ``runs`` (records with
        :data:`~ndtree.experiment.settings.COLUMNS`), ``fits`` (see
        :func:`~ndtree.experiment.fits.fit`), ``environment``,
        ``wall_time_s`` and ``files``.

    Raises
    ------
    ValueError
        For a dimension below 1, an unknown distribution, mode or balance
        rule, no seeds, or a size below 2.
    """
    from ..tree import BALANCE_MODES

    stdout = sys.stdout if stdout is None else stdout
    stderr = sys.stderr if stderr is None else stderr
    dims = [int(d) for d in dims]
    if not dims or min(dims) < 1:
        raise ValueError(f"dims must be integers >= 1, got {dims}")
    dists, modes, seeds = list(dists), list(modes), [int(s) for s in seeds]
    check_names("distribution", dists, DISTRIBUTIONS)
    check_names("mode", modes, MODES)
    check_names("balance", [balance], BALANCE_MODES)
    if not seeds:
        raise ValueError("seeds must not be empty")
    size_map = normalise_sizes(sizes, dims)
    if jobs is None:
        jobs = min(2, os.cpu_count() or 1)
    jobs = max(1, int(jobs))

    ladders = [SizeLadder(d, dist, mode, size_map[d], seeds)
               for d in dims for dist in dists for mode in modes]
    total = sum(len(g.sizes) * len(g.seeds) for g in ladders)
    t0 = time.perf_counter()
    with Progress(total, label="theorem10", file=stderr, enabled=not quiet) as bar:
        rows = execute(ladders, balance, jobs, time_budget, max_simplices, bar)
    wall = time.perf_counter() - t0
    order = {(d, di, mo): i for i, (d, di, mo) in
             enumerate((d, di, mo) for d in dims for di in dists for mo in modes)}
    rows.sort(key=lambda r: (order[(r["d"], r["dist"], r["mode"])], r["n"], r["seed"]))

    fits = fit(rows)
    result = {
        "experiment": "theorem10",
        "claim": CLAIM,
        "settings": {"dims": dims, "sizes": {str(d): size_map[d] for d in dims}, "dists": dists,
                     "modes": modes, "seeds": seeds, "balance": balance, "jobs": jobs,
                     "time_budget_s": time_budget, "max_simplices": max_simplices},
        "environment": environment(),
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
        write_files(result, rows, fits, out, plot=plot, quiet=quiet, stdout=stdout)
    if not quiet:
        n_ok = sum(r["status"] == "ok" for r in rows)
        print(f"{n_ok}/{len(rows)} runs measured, {len(rows) - n_ok} skipped; "
              f"wall time {wall:.1f}s with {jobs} worker(s)", file=stdout)
    return result
