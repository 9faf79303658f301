"""Which vertices one round may move at once: an independent set (no two adjacent),
so their stars share no triangle and each move is judged on a mesh no other move of
the round changes (Luby's local-maximum rule on hashed priorities; deterministic).
"""
from __future__ import annotations

import numpy as np

from .topology import Topology

__all__ = ["hashed_priority", "independent_vertices"]


def hashed_priority(ids: np.ndarray, salt: int) -> np.ndarray:
    """``(k,) int64`` pseudo-random priorities of the vertex ids, distinct for distinct
    ids (a bijective 64-bit mix of ``id`` and ``salt``), the same on every run."""
    x = (np.asarray(ids, dtype=np.uint64) + np.uint64((salt * 0x9E3779B97F4A7C15) % 2**64))
    with np.errstate(over="ignore"):
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        x = x ^ (x >> np.uint64(31))
    return (x >> np.uint64(1)).astype(np.int64)          # non-negative, still distinct


def independent_vertices(topo: Topology, eligible: np.ndarray, salt: int) -> np.ndarray:
    """The eligible vertices whose priority exceeds every eligible neighbour's.

    Parameters
    ----------
    topo : Topology
        The mesh's incidences.
    eligible : (nv,) bool
        The vertices that may move this round.
    salt : int
        Varies the priorities from round to round.

    Returns
    -------
    (k,) int64
        The selected vertices, increasing; no two share an edge.
    """
    prio = np.full(topo.nv, -1, dtype=np.int64)
    ids = np.flatnonzero(eligible)
    prio[ids] = hashed_priority(ids, salt)
    best = topo.neighbour_max(prio)
    return ids[prio[ids] > best[ids]]
