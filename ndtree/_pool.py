"""Running an experiment's measurements on worker processes (shared by ``python -m
ndtree experiment`` and ``python -m planar experiment``).

The caller owns the scheduling policy: ``pop()`` hands out the next task (and may
choose the costliest first), ``finish(row, tag)`` records a result and may make more
tasks available (the size guards).  A worker that dies (out of memory, say) turns its
task and every task in flight into ``died(task)`` rows, and a fresh pool carries on.
"""
from __future__ import annotations

from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

__all__ = ["make_pool", "run_tasks"]


def make_pool(jobs: int) -> ProcessPoolExecutor:
    import multiprocessing as mp
    # forkserver: no fork of a process that may hold threads (BLAS, the progress loop),
    # and workers import numpy/scipy once each
    ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
    from ._threads import set_threads
    # the workers fill the cores already: no threads inside them (ndtree._threads)
    return ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=set_threads, initargs=(1,))


def run_tasks(pending, pop, finish, run_task, died, jobs: int) -> None:
    """Run tasks until ``pending()`` is false and none is in flight.

    ``pop() -> (task, tag)``; ``run_task(task) -> row`` (a module-level function, so
    that it pickles); ``finish(row, tag)``; ``died(task) -> row``.  ``jobs <= 1`` runs
    in this process.
    """
    if jobs <= 1:
        while pending():
            task, tag = pop()
            finish(run_task(task), tag)
        return
    ex = make_pool(jobs)
    inflight = {}
    try:
        while pending() or inflight:
            while pending() and len(inflight) < jobs:
                task, tag = pop()
                inflight[ex.submit(run_task, task)] = (task, tag)
            done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
            broken = False
            for fut in done:
                task, tag = inflight.pop(fut)
                try:
                    row = fut.result()
                except BrokenProcessPool:
                    broken = True
                    row = died(task)
                finish(row, tag)
            if broken:
                for task, tag in list(inflight.values()):
                    finish(died(task), tag)
                inflight.clear()
                ex.shutdown(wait=False, cancel_futures=True)
                ex = make_pool(jobs)
    finally:
        ex.shutdown(wait=True, cancel_futures=True)
