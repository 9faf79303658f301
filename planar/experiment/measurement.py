"""One measurement: a method's triangulation (or the MST's length) of one run's points,
as a record with the columns :data:`~planar.experiment.defaults.RUN_COLUMNS`."""
from __future__ import annotations

import time

from .defaults import RUN_COLUMNS
from .points import make_points

__all__ = ["empty_run", "call_method", "measure", "run_task"]


def empty_run(experiment, method, n, seed, status="ok", note="") -> dict:
    """A run record with every measured column ``None``.

    Parameters
    ----------
    experiment, method : str
        The experiment and the method of the run.
    n : int
        Number of points.
    seed : int or None
        The run's seed (``None``: a reference measured once per ``n``).
    status, note : str
        ``"ok"``, ``"error"``, ``"skipped"`` or ``"failed"``, and why.

    Returns
    -------
    dict
        Keyed by :data:`~planar.experiment.defaults.RUN_COLUMNS`.
    """
    r = {c: None for c in RUN_COLUMNS}
    r.update(experiment=experiment, method=method, n=int(n), seed=seed, status=status, note=note)
    return r


def call_method(method, experiment, n, P):
    """Run one method on points ``P``.

    Parameters
    ----------
    method : str
        ``"mst"``, ``"mwt"``, ``"boundary_steiner"``, ``"delaunay"``, ``"greedy"`` or a
        quadtree variant of :data:`planar.VARIANTS`.
    experiment : str
        Picks the exact MWT: the construction's own dynamic program for Theorems 6, 7
        and 8, :func:`planar.mwt_polygon` otherwise.
    n : int
        Number of points (Theorem 7's MWT is computed from ``n`` alone).
    P : ndarray, shape (n, 2)
        The points.

    Returns
    -------
    PlanarTriangulation or float
        The triangulation, or the MST's length for ``"mst"``.

    References
    ----------
    Eppstein, Approximating the Minimum Weight Steiner Triangulation, Section 4
    (Theorems 6, 7, 8: the constructions and their MWTs).
    """
    import planar
    from .. import constructions as C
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
    """One measurement: build ``method``'s triangulation of the experiment's points.

    ``ValueError`` (an input the method rejects) gives ``status="error"``,
    ``MemoryError`` ``"skipped"``, any other exception ``"failed"``; the message is
    the ``note``.  ``time_s`` is the method's wall time alone.

    Parameters
    ----------
    experiment : str
        A key of :data:`~planar.experiment.defaults.EXPERIMENTS` or ``"file"``.
    method : str
        A quadtree variant (:data:`planar.VARIANTS`), ``"delaunay"``, ``"greedy"``,
        ``"mst"`` (the exact EMST; only ``length``), ``"mwt"`` (exact, by the dynamic
        program) or ``"boundary_steiner"`` (Theorem 8).
    n : int
        Number of points.
    seed : int or None
        The seed of :func:`~planar.experiment.points.make_points`.
    points : ndarray, optional
        Overrides the generated points (point files).
    dist : str
        ``random`` only: the distribution.
    check : bool
        Validate the result (:func:`planar.check`) and put the defect codes in ``note``.

    Returns
    -------
    dict
        A record with :data:`~planar.experiment.defaults.RUN_COLUMNS`.

    Examples
    --------
    >>> r = measure("theorem7", "mst", 6)
    >>> r["status"], round(r["length"], 12)
    ('ok', 5.0)
    """
    row = empty_run(experiment, method, n, seed)
    try:
        P = points if points is not None else make_points(experiment, n, seed, dist)
        t0 = time.perf_counter()
        res = call_method(method, experiment, n, P)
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


def run_task(task) -> dict:
    """Worker entry point: ``task = (args, kwargs)`` of :func:`measure`.

    Parameters
    ----------
    task : tuple of (tuple, dict)

    Returns
    -------
    dict
        The run record.
    """
    args, kwargs = task
    return measure(*args, **kwargs)
