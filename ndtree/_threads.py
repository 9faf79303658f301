"""Independent numpy pieces on threads: numpy releases the GIL inside its array loops
(gathers, ufuncs, sorts), so disjoint slices of one big job run on both cores of a
small machine.  Results come back in task order and every task writes only its own
slice, so the output does not depend on the number of threads.

``MWST_THREADS=1`` (or :func:`set_threads`) runs everything in the calling thread;
the experiments' worker processes do that, as they already fill the cores.
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

__all__ = ["threads", "set_threads", "run", "Background", "Pieces"]

_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()
_THREADS: int | None = None


def _default() -> int:
    env = os.environ.get("MWST_THREADS", "").strip()
    if env:
        try:
            k = int(env)
        except ValueError:
            k = 0
        if k < 1:
            raise ValueError(f"MWST_THREADS must be a positive integer, got {env!r}")
        return k
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(cores, 4))


def threads() -> int:
    """Threads :func:`run` uses (``MWST_THREADS``, else the usable cores, at most 4)."""
    global _THREADS
    if _THREADS is None:
        _THREADS = _default()
    return _THREADS


def set_threads(k: int | None) -> None:
    """Use ``k`` threads from now on (None: back to the default)."""
    global _THREADS, _POOL
    if k is not None and (int(k) != k or k < 1):
        raise ValueError(f"threads must be an integer >= 1, got {k!r}")
    with _POOL_LOCK:
        _THREADS = None if k is None else int(k)
        if _POOL is not None:
            _POOL.shutdown(wait=True)
            _POOL = None


_WORKER = threading.local()


def _mark_worker():
    _WORKER.inside = True


#: below this many elements of work in all (``run(..., work=)``) the tasks run in the
#: calling thread: handing them to the pool costs more than the second core saves
MIN_WORK = 1 << 16


def run(fn, tasks, work=None) -> list:
    """``[fn(t) for t in tasks]``, on :func:`threads` threads when there are several tasks.
    ``work`` (optional): the elements the tasks touch in all; below :data:`MIN_WORK`
    they run serially.  Called from inside a task it runs serially (a task waiting on
    the pool it occupies could deadlock it)."""
    global _POOL
    tasks = list(tasks)
    k = threads()
    if (k <= 1 or len(tasks) <= 1 or getattr(_WORKER, "inside", False)
            or (work is not None and work < MIN_WORK)):
        return [fn(t) for t in tasks]
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max_workers=k, thread_name_prefix="mwst", initializer=_mark_worker)
        pool = _POOL
    return list(pool.map(fn, tasks))


class Background:
    """``fn()`` on a thread of its own while the caller goes on; :meth:`wait` joins
    it and re-raises what it raised (every time it is called).  With one thread
    (:func:`threads`), or inside a pool task, ``fn`` runs at once in the caller
    (what it raises propagates from the constructor).  Inside ``fn``,
    :func:`run` is serial: the pool's threads stay with the caller's work."""

    def __init__(self, fn):
        self._error = None
        self._thread = None
        if threads() <= 1 or getattr(_WORKER, "inside", False):
            fn()
            return

        def body():
            _mark_worker()
            try:
                fn()
            except BaseException as exc:  # re-raised by wait()
                self._error = exc

        self._thread = threading.Thread(target=body, name="mwst-background", daemon=True)
        self._thread.start()

    def wait(self):
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if self._error is not None:
            raise self._error


class Pieces:
    """Tasks taken one at a time by every thread that calls :meth:`drain` (a
    :class:`Background` thread first, say, then the caller's threads when they
    need the result): each task runs exactly once, whoever takes it."""

    def __init__(self, fn, tasks):
        self._fn = fn
        self._tasks = list(tasks)
        self._next = 0
        self._lock = threading.Lock()

    def drain(self):
        while True:
            with self._lock:
                i = self._next
                if i >= len(self._tasks):
                    return
                self._next = i + 1
            self._fn(self._tasks[i])
