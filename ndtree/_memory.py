"""Fresh memory without numpy's transparent-huge-page advice.

numpy advises the kernel to back every large new array with 2 MB pages
(``madvise(MADV_HUGEPAGE)``).  Where the kernel's THP defrag policy is
``madvise`` -- the default of many distributions -- the first touch of each such
page may compact memory synchronously.  The builders here allocate and fill
10^7-row arrays once each, so they would pay that on every page (the system time it
costs is in ``docs/benchmarks.md``).  The heavy entry points therefore run with the advice off (:class:`plain_pages`) and restore numpy's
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

__all__ = ["plain_pages", "available_bytes", "ensure_fits", "trim"]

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
    ``/proc/meminfo``), in bytes; where that is not readable, the free physical
    pages (``os.sysconf``, which omits reclaimable caches, so it errs low); None
    where neither is known."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        pass
    try:  # pragma: no cover - not Linux
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return None


def ensure_fits(need, what):
    """Raise MemoryError, before allocating, when a job's predicted peak ``need``
    (bytes) exceeds the memory available: a clear message instead of the kernel's
    out-of-memory killer halfway through."""
    avail = available_bytes()
    if avail is not None and need > avail:
        raise MemoryError(f"{what} needs about {need / 2**30:.1f} GiB of memory at its peak, "
                          f"{avail / 2**30:.1f} GiB are available")


_TRIM = []


def trim():
    """Give the heap's free memory back to the kernel (glibc's ``malloc_trim(0)``;
    a no-op elsewhere).  Worker threads allocate from their own arenas, whose freed
    pieces glibc keeps; trimming between a builder's stages keeps the process's
    peak, and what it keeps after the call, closer to its live arrays."""
    if not _TRIM:
        fn = None
        try:
            import ctypes
            import ctypes.util
            name = ctypes.util.find_library("c")
            lib = ctypes.CDLL(name) if name else None
            fn = getattr(lib, "malloc_trim", None)
            if fn is not None:
                fn.argtypes, fn.restype = [ctypes.c_size_t], ctypes.c_int
        except (OSError, AttributeError):  # pragma: no cover - not glibc
            fn = None
        _TRIM.append(fn)
    if _TRIM[0] is not None:
        _TRIM[0](0)
