"""Output coordinates (step 7 of :mod:`planar.angle_bounded`, not in the paper): the
repair of angles that float64 rounding of the rotated Steiner points moved outside
the bounds, and the certificate of the triangles that are exact copies of their
tile's template (Section 3.2, Fig. 6).
"""
from __future__ import annotations

import numpy as np

from ndtree import _threads

from . import tiles as _tiles
from .cells import take_rows
from .frame import ANGLE_BOUNDS
from .mesh import LEAF_PIECE, leaf_tris
from .optimise import improve_angles, tri_violation_idx

__all__ = ["repair_rounding", "template_certificate", "touched_tris", "CERTIFY_BITS", "ROUNDING_BITS",
           "TEMPLATE_MAX_ANGLE"]


#: Bits of ulps above which a tile copied from its template keeps its angles in
#: output coordinates to ~1e-7 degrees (rounding moves a vertex by at most a few
#: ulps of the largest coordinate, an edge of ``2^-4`` of the leaf is
#: ``2^CERTIFY_BITS`` ulps or more); three levels above :data:`ROUNDING_BITS`, so
#: the rounding repair's leaves (two levels around the small ones) are excluded.
CERTIFY_BITS = 33

#: The largest angle of the stored tiles (:mod:`planar.angle_bounded.tiles`, exact in grid units).
TEMPLATE_MAX_ANGLE = max(float(_tiles.tile_angles(t).max()) for t in _tiles.TILES)


def touched_tris(mesh, leaves, touched):
    """Mask over the mesh's triangles: those of ``leaves`` with a vertex in ``touched``.

    Piece by piece of leaves on threads, so the blocks' triangle ids are never
    listed at once.

    Parameters
    ----------
    mesh : Mesh
    leaves : (k,) int
        Leaf ids.
    touched : (V,) bool
        A vertex mask.

    Returns
    -------
    (T,) bool
        Over the mesh's triangles.
    """
    out = np.zeros(len(mesh.tris), dtype=bool)

    def piece(l0):                # on threads: the pieces' triangles are disjoint
        ids = leaf_tris(mesh, leaves[l0:l0 + LEAF_PIECE])
        B = np.take(touched, take_rows(mesh.tris, ids))
        out[ids] = B[:, 0] | B[:, 1] | B[:, 2]

    _threads.run(piece, range(0, len(leaves), LEAF_PIECE), work=int(mesh.leaf_ntri[leaves].sum()))
    return out


def template_certificate(mesh, tree, blocked, exclude, X, S, n_tris):
    """The triangles that are exact copies of their leaf's template, and a bound on
    their angles in the output coordinates ``X``.

    A triangle of a tile not in ``blocked`` -- the triangles of the points' blocks
    (the supports, the optimisation's vertices and the points' stars all lie in
    blocks) that the warp left with an angle above :data:`TEMPLATE_MAX_ANGLE` or
    outside :data:`ANGLE_BOUNDS`, measured in grid units (:func:`violating_tris`), or that
    the local optimisation's sub-meshes hold; without the measurement every
    triangle the warp changed (:func:`touched_tris`) -- of a leaf not in
    ``exclude`` (merged rectangles' spacers) and not small (edges of
    ``2^CERTIFY_BITS`` ulps or more: the rounding repair never reaches it, and
    rounding moves its angles by less than 1e-6 degrees) is its template's
    triangle, or a warped one measured below the template's largest angle,
    scaled and translated in grid units, then rotated; so its angles are at most
    :data:`TEMPLATE_MAX_ANGLE` + 1e-5.
    :func:`planar.nonobtuse.max_angle` then measures only the other triangles,
    and everything where the result does not exceed the bound.

    Parameters
    ----------
    mesh : Mesh
    tree : SeparatedTree
    blocked : (T,) bool or None
        The triangles that are not copies (overwritten: it becomes the mask); None:
        every triangle of a large enough leaf is certified.
    exclude : (k,) int
        Leaves left out (merged rectangles' spacers).
    X : (V, 2) float64
        The output coordinates.
    S : float
        The root squares' side.
    n_tris : int
        The output's number of triangles (those past the tiles' are never certified).

    Returns
    -------
    mask : (n_tris,) bool
        The certified triangles.
    bound : float
        :data:`TEMPLATE_MAX_ANGLE` + 1e-5, a bound on their angles in degrees.

    References
    ----------
    Section 3.2 and Fig. 6: the tiles' angles are those of the stored templates.
    """
    lv = tree.leaf_level
    M = _abs_max(X)
    big = np.ldexp(S, -np.arange(int(lv.max()) + 1)) / 16 >= np.ldexp(np.spacing(M), CERTIFY_BITS)
    ok = big[lv]                               # (per level: ldexp over all leaves is slow)
    ok[exclude] = False
    end = max((t0 + len(rows) * nt for rows, t0, nt in mesh.tri_groups), default=0)
    if blocked is None:
        mask = np.ones(n_tris, dtype=bool)
    elif len(blocked) == n_tris:
        mask = np.logical_not(blocked, out=blocked)   # (its pages reused: fresh ones cost page faults)
    else:
        mask = np.ones(n_tris, dtype=bool)
        k = min(len(blocked), n_tris)
        mask[:k] = ~blocked[:k]
    mask[end:] = False                        # triangles appended after the tiles: never
    for rows, t0, nt in mesh.tri_groups:       # each configuration's triangles are one run
        mask[t0:t0 + len(rows) * nt].reshape(len(rows), nt)[:] &= ok[rows][:, None]
    return mask, TEMPLATE_MAX_ANGLE + 1e-5


#: Output coordinates are checked for rounding when the deepest tiles' edges are
#: fewer than 2^ROUNDING_BITS ulps of the largest coordinate (rounding then moves
#: angles by more than ~2^-(ROUNDING_BITS - 2) radians, 2e-7 degrees).
ROUNDING_BITS = 30


def _abs_max(X):
    """``max |X|`` (0 if empty) without an ``|X|`` temporary, in pieces on threads."""
    flat = X.reshape(-1)
    piece = 1 << 22
    parts = _threads.run(lambda i: (float(flat[i:i + piece].max()), -float(flat[i:i + piece].min())),
                         range(0, len(flat), piece), work=len(flat))
    return max((max(p) for p in parts), default=0.0)


def repair_rounding(X, T, n, stats, mesh, tree, lo=ANGLE_BOUNDS[0], hi=ANGLE_BOUNDS[1]):
    """Restore ``[lo, hi]`` in output coordinates where float64 rounding moved angles outside it.

    The local optimisation runs once more, in output coordinates, where float64
    rounding of the rotated Steiner points can leave angles outside ``[lo, hi]``
    (tiles a few hundred ulps across: pairs 1e-12 apart, or deep trees far from
    the origin).  Only the triangles of leaves whose tiles' edges (about 1/16 of
    the side) are fewer than 2^:data:`ROUNDING_BITS` ulps of the largest
    coordinate are checked; :func:`improve_angles` then moves the Steiner points
    around the violating ones, with the input points and the domain's boundary
    fixed (their stars lie in leaves at most two levels coarser, by the
    strengthened balance).

    Parameters
    ----------
    X : (V, 2) float64
        Output coordinates, ``n`` input points first; Steiner points are moved in place.
    T : (T, 3) int
        The triangles.
    n : int
        Number of input points (fixed).
    stats : dict
        Reads ``root_size``; gains ``rounding_violations`` (found) and
        ``rounding_unrepaired`` (left) when small tiles exist.
    mesh : Mesh
    tree : SeparatedTree
    lo, hi : float
        The angle bounds in degrees (default :data:`ANGLE_BOUNDS`).

    Returns
    -------
    None
        ``X`` and ``stats`` are updated in place.
    """
    lv = tree.leaf_level
    M = _abs_max(X)
    # per level (ldexp over all leaves is slow): the levels whose tiles are small
    small = np.ldexp(stats["root_size"], -np.arange(int(lv.max()) + 1)) / 16 < np.ldexp(np.spacing(M), ROUNDING_BITS)
    if not small.any():
        return
    deep = int(np.flatnonzero(small)[0])
    check = leaf_tris(mesh, np.flatnonzero(lv >= deep))
    bad = check[tri_violation_idx(X, take_rows(T, check), lo, hi) > 0]
    stats["rounding_violations"] = int(len(bad))
    stats["rounding_unrepaired"] = 0
    if not len(bad):
        return
    near = leaf_tris(mesh, np.flatnonzero(lv >= deep - 2))
    Tn = take_rows(T, near)

    def around(mask):             # the triangles of ``near`` with a vertex in ``mask``
        return np.flatnonzero(np.take(mask, Tn).any(axis=1))

    # the bad triangles' vertices and their neighbours, and every triangle at them
    cand = np.zeros(len(X), dtype=bool)
    cand[take_rows(T, bad).ravel()] = True
    cand[Tn[around(cand)].ravel()] = True
    at = around(cand)
    look = near[at]
    # interior vertices: every link vertex of the star appears in two of its triangles
    S = Tn[at]
    v = S.ravel()
    o = np.stack([S[:, [1, 2, 0]].ravel(), S[:, [2, 0, 1]].ravel()], axis=1)
    sel = cand[v]
    pair = np.concatenate([np.stack([v[sel], o[sel, 0]], 1), np.stack([v[sel], o[sel, 1]], 1)])
    key, cnt = np.unique(pair, axis=0, return_counts=True)
    movable = cand.copy()
    movable[:n] = False
    movable[key[cnt != 2, 0]] = False
    rep = {}
    improve_angles(X, T, movable, lo, hi, look=look, check=bad, report=rep, inplace=True)
    stats["rounding_unrepaired"] = int(rep["unrepaired"])
