"""Fresh memory without numpy's transparent-huge-page advice.

numpy advises the kernel to back every large new array with 2 MB pages
(``madvise(MADV_HUGEPAGE)``).  Where the kernel's THP defrag policy is
``madvise`` -- the default of many distributions, and of the machines this project
is measured on -- the first touch of each such page may compact memory
synchronously.  The builders here allocate and fill 10^7-row arrays once each, so
they pay that on every page: planar ``"truncated"`` on 10^6 points spent 2.5 s of
system time with the advice against 1.0 s without it (wall 6.3-6.9 s against
5.0-5.5 s in alternating runs; user time 5.0-5.7 s either way).  The heavy entry
points therefore run with the advice off (:class:`plain_pages`) and restore numpy's
setting when they return.  An explicit ``NUMPY_MADVISE_HUGEPAGE`` in the
environment is the user's choice and is left alone.
"""
from __future__ import annotations

import os
import threading

try:                                     # numpy >= 2
    from numpy._core.multiarray import _set_madvise_hugepage
except ImportError:  # pragma: no cover - numpy 1.x (Blender's)
    try:
        from numpy.core.multiarray import _set_madvise_hugepage
    except ImportError:
        _set_madvise_hugepage = None

__all__ = ["plain_pages", "available_bytes", "ensure_fits"]

_LOCK = threading.Lock()
_DEPTH = 0
_SAVED = True


def _active() -> bool:
    return _set_madvise_hugepage is not None and "NUMPY_MADVISE_HUGEPAGE" not in os.environ


class plain_pages:
    """Context manager: numpy's huge-page advice off inside (nested and threaded uses
    share one switch; the outermost exit restores numpy's setting).

    >>> import numpy as np
    >>> with plain_pages():
    ...     a = np.ones(10**6)
    """

    def __enter__(self):
        global _DEPTH, _SAVED
        self._on = _active()
        if self._on:
            with _LOCK:
                if _DEPTH == 0:
                    _SAVED = _set_madvise_hugepage(False)
                _DEPTH += 1
        return self

    def __exit__(self, *exc):
        global _DEPTH
        if self._on:
            with _LOCK:
                _DEPTH -= 1
                if _DEPTH == 0:
                    _set_madvise_hugepage(_SAVED)
        return False


def available_bytes():
    """Memory the kernel can give without swapping (``MemAvailable`` of
    ``/proc/meminfo``), in bytes; None where it is not known."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        return None
    return None  # pragma: no cover


def ensure_fits(need, what):
    """Raise MemoryError, before allocating, when a job's predicted peak ``need``
    (bytes) exceeds the memory available: a clear message instead of the kernel's
    out-of-memory killer halfway through."""
    avail = available_bytes()
    if avail is not None and need > avail:
        raise MemoryError(f"{what} needs about {need / 2**30:.1f} GiB of memory at its peak, "
                          f"{avail / 2**30:.1f} GiB are available")
