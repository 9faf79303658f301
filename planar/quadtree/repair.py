"""Flipping away triangles that rounding inverted when mapping back to the input frame.

Section 3 builds the quadtree in rotated coordinates.  All decisions are exact there,
but the delivered triangulation keeps the input points bitwise and maps only the
Steiner points back, so an input point within rounding distance of a square side
(collinear input lies on the row's bottom side up to 1e-17) can leave a sliver
triangle with zero or negative area in the output.  Such a triangle ``(a, b, p)`` has
its third vertex on (or just past) its longest edge ``ab``:

* if ``ab`` is interior, flip it: with the neighbour ``(b, a, x)`` the two triangles
  become ``(a, x, p)`` and ``(x, b, p)`` -- the same signed area (p splits the
  neighbour's triangle), and both positive when p lies on ``ab`` up to rounding;
* if ``ab`` is on the domain boundary, drop the triangle: ``p`` becomes a boundary
  vertex within rounding of the boundary line.

Rounds are vectorised; each triangle takes part in at most one repair per round.
The result is checked again until no triangle is non-positive.

Flips and drops cannot undo a Steiner point delivered onto (or across) an input point
it is joined to: :func:`steiner_near_inputs` finds such edges in the frame, and the
builder then uses the exact frame instead.
"""
from __future__ import annotations

import numpy as np

from ndtree.predicates import orient2d

__all__ = ["repair_inverted", "steiner_near_inputs"]


def repair_inverted(points, triangles, n_input: int, max_rounds: int = 64, *, candidates=None):
    """Return ``triangles`` with every non-positive triangle flipped or dropped.

    Parameters
    ----------
    points : (N, 2) float64
        The output vertices (input bitwise, Steiner points mapped back).
    triangles : (M, 3) int
        Triangles, counter-clockwise in the construction frame.
    n_input : int
        Number of input points (the first rows).
    max_rounds : int
        Rounds of repairs before giving up.
    candidates : (k,) int, optional
        Indices of the only triangles that can be non-positive (the builder proved
        the others keep their orientation, see
        :func:`planar.quadtree.squares.triangulate_squares`); default: every
        triangle with an input vertex (triangles of grid vertices alone have area
        >= side**2 / 8, far beyond rounding).  Later rounds check the triangles the
        round before changed.

    Returns
    -------
    (M', 3) int
        The repaired triangles (``triangles`` itself when nothing needed repair).

    Raises
    ------
    RuntimeError
        When ``max_rounds`` rounds leave a non-positive triangle.

    References
    ----------
    Eppstein, Section 3 (the rotated frame of the aligned quadtree).
    """
    P = np.asarray(points, dtype=np.float64)
    T = np.asarray(triangles)
    if candidates is None:
        cand = np.flatnonzero(np.any(T < n_input, axis=1))
    else:
        cand = np.unique(np.asarray(candidates, dtype=np.int64))
    alive = None
    copied = False
    for _ in range(max_rounds):
        if alive is not None:
            cand = cand[alive[cand]]
        s = orient2d(P[T[cand, 0]], P[T[cand, 1]], P[T[cand, 2]])
        bad = cand[s <= 0]
        if not len(bad):
            return T if alive is None else T[alive]
        if not copied:
            T = np.array(T, dtype=np.int64, copy=True)
            copied = True
        M = len(T)
        # the longest edge of each bad triangle: edge i runs T[:, i] -> T[:, i+1]
        V = P[T[bad]]
        d = V[:, [1, 2, 0]] - V
        e = np.argmax(np.einsum("tij,tij->ti", d, d), axis=1)
        a = T[bad, e]
        b = T[bad, (e + 1) % 3]
        p = T[bad, (e + 2) % 3]
        # neighbour across (a, b): the live triangle holding the directed edge (b, a)
        live = np.arange(M) if alive is None else np.flatnonzero(alive)
        A = T[live].ravel()
        B = T[live][:, [1, 2, 0]].ravel()
        span = int(P.shape[0])
        key = A * span + B
        order = np.argsort(key)
        q = b * span + a
        pos = np.searchsorted(key[order], q)
        pos = np.minimum(pos, len(order) - 1)
        hit = key[order][pos] == q
        nb_edge = np.where(hit, order[pos], -1)
        nb = np.where(hit, live[np.maximum(nb_edge, 0) // 3], -1)
        nb_corner = np.where(hit, nb_edge % 3, 0)
        # one repair per triangle per round
        owner = np.full(M, np.iinfo(np.int64).max)
        idx = np.arange(len(bad))
        np.minimum.at(owner, bad, idx)
        np.minimum.at(owner, nb[hit], idx[hit])
        go = (owner[bad] == idx) & (~hit | (owner[np.maximum(nb, 0)] == idx))
        drop = bad[go & ~hit]
        fl = go & hit
        t1, t2 = bad[fl], nb[fl]
        x = T[t2, (nb_corner[fl] + 2) % 3]
        T[t1] = np.stack([a[fl], x, p[fl]], axis=1)
        T[t2] = np.stack([x, b[fl], p[fl]], axis=1)
        if len(drop):
            if alive is None:
                alive = np.ones(M, dtype=bool)
            alive[drop] = False
        # next round: the changed triangles and the bad ones left for later
        cand = np.unique(np.concatenate([bad[~go], t1, t2]))
    raise RuntimeError("could not repair triangles inverted by rounding the rotated frame; "
                       "use variant='basic' (no rotation) for this input")


def steiner_near_inputs(work, triangles, n_input: int, margin: float, candidates) -> np.ndarray:
    """Edges ``(input id, Steiner id)`` of the triangles ``candidates`` whose ends lie
    within ``margin`` of each other in the construction frame ``work`` (Chebyshev
    distance, 0 excluded: an input point at a grid position is that vertex).

    ``margin`` bounds how far a vertex's output coordinates, mapped into the frame,
    lie from its frame coordinates (:func:`planar.quadtree.squares.rounding_margin`): the input
    is kept bitwise, a Steiner point is rounded at the output's magnitude, so far from
    the origin a grid vertex within ``margin`` of an input point can be delivered onto
    it or past it, and no flip repairs a zero-length edge.  Such an edge has both ends
    within ``margin`` and its triangle at most ``2 margin side`` of doubled area, below
    :func:`planar.quadtree.squares.triangulate_squares`' risk threshold: the risk
    candidates hold every one.

    Parameters
    ----------
    work : (N, 2) float64
        The vertices in the construction frame.
    triangles : (M, 3) int
        The triangles.
    n_input : int
        Number of input points (the first rows).
    margin : float
        The rounding bound (Chebyshev distance in the frame).
    candidates : (k,) int
        Indices of the triangles to search.

    Returns
    -------
    (e, 2) int64
        The edges, smaller id first.
    """
    T = np.asarray(triangles)[np.asarray(candidates, dtype=np.int64)]
    a = T.ravel()
    b = T[:, [1, 2, 0]].ravel()
    mixed = (a < n_input) != (b < n_input)
    a, b = a[mixed], b[mixed]
    W = np.asarray(work)
    d = np.max(np.abs(W[a] - W[b]), axis=1)
    near = (d <= margin) & (d > 0)
    e = np.stack([np.minimum(a[near], b[near]), np.maximum(a[near], b[near])], axis=1).astype(np.int64)
    return e
