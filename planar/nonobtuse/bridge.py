"""Acute connections across any scale gap: the building blocks of the cluster
shortcut of Theorem 5 (Section 3.3, Figs. 7 and 8(a)) -- our construction, not
the paper's mirrored copies.

The shortcut replaces the rings of squares that separate a tight cluster level by
level by a constant number of triangles.  Any such connection from a square of
side ``sigma`` to one of side ``s >> sigma`` has a triangle with a side ~``sigma``
and the others ~``s``: its apex angle is ~``sigma / s`` and, for it to be acute,
its two base angles lie within that of 90 degrees -- a *thin* triangle, acute
only if the far apex projects into the short side.  What is built here:

1. **The polar octagon** (:func:`bridge`).  Take a vertex ``v`` whose star is
   the canonical *corner star*: the eight triangles that four all-coarse tiles
   of :mod:`planar.angle_bounded.tiles` (side ``h``) have at their common corner.  Its link
   vertices lie exactly on the eight rays at multiples of 45 degrees (the side
   midpoints at ``h / 2`` on the axes, each tile's corner apex on a diagonal).
   Replace ``v`` by the regular octagon ``Pi`` of apothem ``eps`` whose edges
   are perpendicular to those rays: each edge and the link vertex it faces make
   a thin isosceles triangle (base angles ``90 - O(eps / h)`` degrees, acute),
   and each octagon vertex with the two link vertices beside it makes a triangle
   within ``O(eps / h)`` of the star triangle it replaces (angles 45, 63, 72 for
   ``eps -> 0``).  So one octagon bridges any ratio ``eps / h`` with 16
   triangles and 8 vertices.  (A *square* cannot take this role: the triangles
   standing inside it on its four sides would need base angles summing to more
   than 4 x 90 degrees at its four corners; an octagon has 8 x 135.)
2. **The annulus** (:func:`annulus`): an acute triangulation between the
   octagon (apothem :data:`ANNULUS_APOTHEM` for a unit square) and a centred
   square ``q`` whose sides carry 8 equal segments -- the boundary of a 4 x 4
   block of all-coarse tiles (72 Steiner points) -- or 16 (a quadtree whose
   root's ring of eighths is unsplit; 140 Steiner points, apothem
   :data:`ANNULUS16_APOTHEM`); four-fold rotational symmetry, found
   offline by a derivative-free search on the largest angle of the Delaunay
   triangulation (mirror symmetry is impossible: two mirrored pairs facing each
   other across a mirror line form an isosceles trapezoid, which is cyclic, so
   one of its two triangles has an angle of 90 degrees or more); largest angle
   :func:`annulus_margins`.
3. **The chain** (:func:`cluster_tile`, on the pipeline's own chain builder
   :func:`planar.nonobtuse.chains.chains`): a square of four all-coarse tiles whose
   centre star is bridged to a 4 x 4 block about ``ratio / 10`` times smaller,
   whose centre star is bridged again, ``depth`` times, the last annulus
   holding an 8 x 8 block: an acute triangulation of the square with
   ``457 + 208 depth`` vertices whatever ``ratio``, where the quadtree's rings
   need ``O(log(1 / ratio))`` per bridge.

float64 sets the limit: the thin triangles' margin below 90 degrees is
``~0.83 ratio`` radians, while rounding the vertices moves their angles by about
``ulp(coordinate) / (eps tan 22.5)``; :func:`cluster_tile` refuses chains whose
innermost octagon is too small for the margin (ValueError), so every triangle it
returns is acute in the stored coordinates.

:mod:`planar.nonobtuse.clusters` puts these blocks to work in the nonobtuse
triangulation: the warp there translates a cluster's square rigidly so that a
corner star sits exactly on the cluster's centre, and the last annulus (16
segments a side, :func:`annulus` ``(16)``) meets the cluster's own tree.

The pieces (octagon, annuli, corner star, tile blocks, :func:`bridge`,
:func:`max_ratio_error`) are defined in :mod:`planar.nonobtuse.templates` and the
chains in :mod:`planar.nonobtuse.chains`; this module offers the pieces together
with :func:`cluster_tile`.
"""
from __future__ import annotations

import math

import numpy as np

from ..domain import ConvexPolygon
from ..result import PlanarTriangulation
from .chains import chain_size, chains
from .templates import (ANNULUS16_APOTHEM, ANNULUS_APOTHEM, annulus, annulus_apothem, annulus_margins, bridge,
                        corner_star, max_ratio_error, octagon, square_boundary, tile_block)

__all__ = ["ANNULUS_APOTHEM", "ANNULUS16_APOTHEM", "annulus", "annulus_apothem", "annulus_margins",
           "corner_star", "bridge", "cluster_tile", "max_ratio_error", "octagon", "square_boundary"]


def cluster_tile(ratio: float = 2.0 ** -12, depth: int = 1) -> PlanarTriangulation:
    """An acute triangulation of the unit square across ``depth`` bridges of ratio
    ``ratio``, built by the nonobtuse pipeline's own chain (:func:`planar.nonobtuse.chains.chains`).

    The square is four all-coarse tiles (side 1/2; its boundary: corners and
    the midpoints of the half sides, as a split quadtree leaf); the centre
    star is replaced by an octagon of apothem ``ratio / 2`` (:func:`bridge`),
    the annulus (:func:`annulus`) and a 4 x 4 block of all-coarse tiles, whose
    centre star is bridged again with the same ratio; the last bridge's annulus
    has 16 segments a side and holds an 8 x 8 block of tiles, where the
    pipeline puts a cluster's own tree.  ``stats["scale_gap"]``: the innermost
    tiles' side over the outer ones', ``(ratio / (4 a_8))^(depth - 1) ratio /
    (8 a_16)`` (``a_k``: :func:`annulus_apothem`); the vertex count does not
    depend on ``ratio``.

    Parameters
    ----------
    ratio : float
        Octagon apothem over the side of the tiles around it, in (0, 1/16].
    depth : int
        Number of bridges, >= 1.

    Returns
    -------
    PlanarTriangulation
        ``variant="cluster_tile"``, no input points, ``domain`` the unit square;
        ``stats`` holds ``ratio``, ``depth``, ``scale_gap`` and
        ``innermost_tile`` (the innermost tiles' side).

    Raises
    ------
    ValueError
        For a ratio outside (0, 1/16], a depth below 1, or a chain whose
        innermost octagon is too small for float64 to keep its thin triangles
        acute (:func:`max_ratio_error` above 1/64).

    References
    ----------
    Section 3.3, Theorem 5, Figs. 7 and 8(a): the cluster connection, here
    our octagon bridge instead of the paper's mirrored copies.

    Examples
    --------
    >>> import planar
    >>> from planar.nonobtuse.bridge import cluster_tile
    >>> tri = cluster_tile(2.0 ** -12, depth=2)
    >>> planar.check(tri)
    []
    >>> bool(tri.angles().max() < 90), tri.stats["scale_gap"] < 1e-8
    (True, True)
    """
    r = float(ratio)
    if not (math.isfinite(r) and 0 < r <= 1 / 16):
        raise ValueError(f"cluster_tile: ratio must be in (0, 1/16], got {ratio!r}")
    if isinstance(depth, bool) or not isinstance(depth, (int, np.integer)) or depth < 1:
        raise ValueError(f"cluster_tile: depth must be an integer >= 1, got {depth!r}")
    depth = int(depth)
    h = 0.5                                          # the side of the tiles around bridge k
    for level in range(depth):
        err = max_ratio_error(r, h, 1.0)
        if err > 1 / 64:
            raise ValueError(f"cluster_tile: bridge {level + 1} of {depth} needs an octagon of apothem "
                             f"{r * h:.3g}, too small for float64 to keep its thin triangles acute "
                             f"(rounding {err:.2g} of the margin; use a larger ratio or fewer levels)")
        h = r * h / annulus_apothem(8) / 4
    SP, ST, slink = corner_star()                    # the outer square's four tiles, side 1
    outer = 0.5 + 0.5 * SP                            # on [0, 1]^2, tiles of side 1/2
    n0 = len(outer)
    BP, BT = tile_block(8)                           # the innermost block, on [0, 8]^2
    bnd = [int(np.flatnonzero(np.all(BP == 8 * (q + 0.5), axis=1))[0]) for q in square_boundary(16)]
    inner_ids = n0 + chain_size(depth) + np.arange(len(BP))
    centre = outer[:1]
    cpts, ctris, sigma = chains(centre, np.array([0.5]), np.full((1, depth), r), np.array([depth]), slink[None],
                                 inner_ids[bnd][None], n0)
    P = np.concatenate([outer, cpts, centre + sigma[0] * (BP / 8.0 - 0.5)])
    T = np.concatenate([ST[~np.any(ST == 0, axis=1)], ctris, inner_ids[BT]])
    # the outer star's centre is unused: compact
    used = np.zeros(len(P), dtype=bool)
    used[T.ravel()] = True
    remap = np.cumsum(used) - 1
    P, T = P[used], remap[T]
    gap = float(sigma[0]) / 8 / 0.5
    square = ConvexPolygon(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]))
    return PlanarTriangulation(P, T, 0, variant="cluster_tile", domain=square,
                               stats={"ratio": r, "depth": depth, "scale_gap": gap, "innermost_tile": 0.5 * gap})
