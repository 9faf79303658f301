"""Inserting the extra points of truncated floor boxes by stellar subdivision (Section 3.1).

A box at the truncation floor may hold several input points.  The leaf
templates already cone each face (and the box) from its lowest-numbered
point; every other point ``q`` is inserted afterwards: the simplices whose
closed set contains ``q`` (exactly those containing the minimal face through
``q``) are each replaced by the simplices obtained by substituting ``q`` for
one of their vertices with a positive barycentric coordinate.

Why neighbours still agree: inserting ``q`` restricts, on every face through
``q``, to the stellar subdivision of that face's triangulation, and does not
touch faces avoiding ``q``.  All leaves insert their points in one global order
(carrier-face dimension, then point number), so every shared face receives the
same insertions in the same order from each side.  Lemma 4 bounds the extra
length: O(k s) for k points in a box of side s.

The work is vectorised over boxes: round r inserts the r-th extra point of
every box at once.
"""
from __future__ import annotations

import numpy as np

from . import _threads
from ._keys import unique
from .predicates import simplex_orientation

__all__ = ["insert_points"]


def insert_points(points, simplices, simplex_leaf, tree, extra_pid, extra_leaf, extra_dim):
    """Return ``(simplices, simplex_leaf)`` after inserting the extra points.

    Each extra point ``q`` of a leaf replaces every simplex of that leaf whose closed
    set contains it by the simplices obtained by substituting ``q`` for one vertex with
    a positive barycentric coordinate (a stellar subdivision).  The incidences are
    inserted in one global order, by carrier-face dimension and then point number, so
    that every face shared by two leaves receives the same insertions in the same order
    from both sides and the result stays conforming.

    Parameters
    ----------
    points : (N, d) float64 ndarray
        Vertex coordinates (input points first); ``extra_pid`` indexes them.
    simplices : (M, d+1) int ndarray
        Positively oriented simplices, rows of vertex indices into ``points``.
    simplex_leaf : (M,) int ndarray
        The leaf (cell) of each simplex, an index below ``tree.n_leaves``.
    tree : Tree, or any object with an ``n_leaves`` attribute
        Only the number of leaves is read.
    extra_pid : (k,) int ndarray
        The point to insert in each incidence, a non-negative index into ``points``.
    extra_leaf : (k,) int ndarray
        The leaf that receives each point; the point lies in its closed box.
    extra_dim : (k,) int ndarray
        The dimension of each point's carrier face (the face holding it in its
        relative interior; ``d`` for a full-dimensional cell); it orders the
        insertions.

    Returns
    -------
    simplices : (M', d+1) ndarray, dtype of ``simplices``
        The simplices of the leaves without extra points, in their input order,
        followed by those of the leaves that received points.
    simplex_leaf : (M',) ndarray, dtype of ``simplex_leaf``
        The leaf of each returned simplex.

    Raises
    ------
    RuntimeError
        A point lies in none of its leaf's simplices (an internal error: every extra
        point lies in the closed box its leaf's simplices cover).

    References
    ----------
    Eppstein, "Approximating the minimum weight Steiner triangulation", Section 3.1
    (truncated floor boxes) and Lemma 4 (the inserted points add O(k s) length for k
    points in a box of side s).
    """
    d = points.shape[1]
    order = np.lexsort((extra_pid, extra_dim))          # the global insertion order
    extra_pid, extra_leaf = extra_pid[order], extra_leaf[order]
    # round number of each incidence within its leaf (stable in the global order)
    by_leaf = np.argsort(extra_leaf, kind="stable")
    lf = extra_leaf[by_leaf]
    start = np.concatenate([[0], np.flatnonzero(lf[1:] != lf[:-1]) + 1])
    rank = np.arange(len(lf)) - np.repeat(start, np.diff(np.concatenate([start, [len(lf)]])))
    rounds = np.empty(len(lf), dtype=np.int64)
    rounds[by_leaf] = rank

    touched = np.zeros(tree.n_leaves, dtype=bool)
    touched[extra_leaf] = True
    work = touched[simplex_leaf]
    ws, wl = simplices[work], simplex_leaf[work]
    point_of_leaf = np.full(tree.n_leaves, -1, dtype=np.int64)
    for r in range(int(rounds.max()) + 1 if len(rounds) else 0):
        sel = rounds == r
        point_of_leaf[:] = -1
        point_of_leaf[extra_leaf[sel]] = extra_pid[sel]
        q = point_of_leaf[wl]
        cand = np.flatnonzero(q >= 0)
        cs, cl, cq = ws[cand], wl[cand], q[cand]
        verts = points[cs]                                  # (c, d+1, d)
        qv = points[cq]                                     # (c, d)
        signs = np.empty((len(cand), d + 1), dtype=np.int64)
        for i in range(d + 1):
            orig = verts.copy()
            orig[:, i, :] = qv
            signs[:, i] = simplex_orientation(orig)
        inside = np.all(signs >= 0, axis=1)
        hit_leaves = unique(cl[inside])
        if len(hit_leaves) != int(sel.sum()):  # pragma: no cover - points lie in their boxes
            raise RuntimeError("internal error: a truncated box's point lies in none of its simplices")
        rows, cols = np.nonzero(signs[inside] > 0)
        src = cand[inside][rows]
        new = ws[src].copy()
        new[np.arange(len(src)), cols] = q[src]
        dead = np.zeros(len(ws), dtype=bool)
        dead[cand[inside]] = True
        ws = np.concatenate([ws[~dead], new])
        wl = np.concatenate([wl[~dead], wl[src]])
    return _kept_then(simplices, simplex_leaf, ~work, ws, wl)


def _kept_then(simplices, simplex_leaf, keep, ws, wl, chunk=1 << 20):
    """``(concatenate([simplices[keep], ws]), concatenate([simplex_leaf[keep], wl]))`` with
    one pass over the 10^7-row arrays: the kept rows are compressed straight into the
    result, chunk by chunk on threads (ndtree._threads)."""
    starts = list(range(0, len(keep), chunk))
    counts = [int(np.count_nonzero(keep[a:a + chunk])) for a in starts]
    at = np.cumsum([0] + counts)
    n_keep = int(at[-1])
    out_s = np.empty((n_keep + len(ws),) + simplices.shape[1:], dtype=simplices.dtype)
    out_l = np.empty(n_keep + len(wl), dtype=simplex_leaf.dtype)

    def part(j):
        a = starts[j]
        np.compress(keep[a:a + chunk], simplices[a:a + chunk], axis=0, out=out_s[at[j]:at[j + 1]])
        np.compress(keep[a:a + chunk], simplex_leaf[a:a + chunk], out=out_l[at[j]:at[j + 1]])

    _threads.run(part, range(len(starts)), work=len(keep))
    out_s[n_keep:] = ws
    out_l[n_keep:] = wl
    return out_s, out_l
