"""Chains of bridges: the vertices and triangles that connect a corner star to a
square many times smaller (the cluster shortcut of Section 3.3, Figs. 7 and
8(a); the construction is described in :mod:`planar.nonobtuse.bridge`).

Shared by the nonobtuse pipeline's cluster shortcut
(:func:`planar.nonobtuse.clusters.triangulate_with_clusters`) and the stand-alone
:func:`planar.nonobtuse.bridge.cluster_tile`.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .templates import annulus, annulus_apothem, square_boundary, tile_block

__all__ = ["chains", "chain_size", "BLOCK_FRESH", "ANNULUS8_STEINER", "ANNULUS16_STEINER"]

#: Vertices of the 4 x 4 block of tiles other than its 32 boundary points and its
#: (bridged) centre.
BLOCK_FRESH = len(tile_block(4)[0]) - 32 - 1
#: Steiner points of the annulus with 8 segments a side (40 = 32 on the square and
#: the octagon's 8) and of the one with 16 (72 = 64 + 8).
ANNULUS8_STEINER, ANNULUS16_STEINER = len(annulus(8)[0]) - 40, len(annulus(16)[0]) - 72


def chain_size(levels):
    """New vertices of chains of ``levels`` bridges (:func:`chains`).

    Parameters
    ----------
    levels : int or int ndarray
        Bridges per chain, >= 1.

    Returns
    -------
    int or int ndarray
        Per chain: an octagon, an annulus's Steiner points, a 4 x 4 block's square
        boundary and its other vertices for each intermediate bridge, and an
        octagon and the 16-segment annulus's Steiner points for the last one.
    """
    return (8 + ANNULUS8_STEINER + 32 + BLOCK_FRESH) * (levels - 1) + 8 + ANNULUS16_STEINER


class _Block(NamedTuple):
    """The 4 x 4 block of all-coarse tiles of an intermediate bridge, on
    ``[0, 4]^2``, with its centre star removed."""
    points: np.ndarray        # (V, 2), the block's vertices
    tris: np.ndarray          # triangles not touching the centre
    boundary: np.ndarray      # (32,) ids of the square boundary, square_boundary(8) order
    fresh: np.ndarray         # ids of the vertices neither on the boundary nor the centre
    link: np.ndarray          # (8,) the centre's link, counter-clockwise from 0 degrees


def _centre_block():
    """:class:`_Block` (``tile_block(4)``, its boundary, its centre star's link)."""
    BP, BT = tile_block(4)
    b_c = int(np.flatnonzero(np.all(BP == 2.0, axis=1))[0])
    b_bnd = np.array([int(np.flatnonzero(np.all(BP == 4 * (s + 0.5), axis=1))[0]) for s in square_boundary(8)])
    fresh = np.setdiff1d(np.setdiff1d(np.arange(len(BP)), b_bnd), [b_c])
    star = np.any(BT == b_c, axis=1)
    lk = np.unique(BT[star][BT[star] != b_c])
    lk = lk[np.argsort(np.degrees(np.arctan2(BP[lk, 1] - 2.0, BP[lk, 0] - 2.0)) % 360)]
    return _Block(BP, BT[~star], b_bnd, fresh, lk)


def chains(centre, h1, R, depth, link, inner_bnd, base):
    """Vertices and triangles of ``K`` chains of bridges, vectorised over the chains.

    Bridge ``j`` of a chain replaces the centre of a corner star (tiles of side
    ``h``) by an octagon of apothem ``R[:, j] h``, joined to the star's link by
    16 triangles (8 thin, :func:`~planar.nonobtuse.templates.bridge`), and fills
    the octagon with an annulus template around a square; an intermediate
    bridge (annulus of 8 segments a side) puts a 4 x 4 block of all-coarse tiles
    in that square, whose centre star is the next bridge's; the last (annulus of
    16) leaves its square to the cluster's own tree.

    Parameters
    ----------
    centre : (K, 2) ndarray
        The chains' centres (the proxies' positions), grid units.
    h1 : (K,) ndarray
        Side of the tiles around each first bridge, grid units.
    R : (K, L) ndarray
        Ratios: bridge ``j`` of chain ``k`` at ``R[k, j]`` for ``j < depth[k]``.
    depth : (K,) int ndarray
        Bridges per chain, >= 1.
    link : (K, 8) int ndarray
        Final vertex ids of each first star's link, counter-clockwise from the
        ray at 0 degrees.
    inner_bnd : (K, 64) int ndarray
        Final ids of the boundary of each last square, in
        :func:`~planar.nonobtuse.templates.square_boundary` ``(16)`` order.
    base : int
        The first final id of the new vertices; chain after chain, as counted
        by :func:`chain_size`.

    Returns
    -------
    points : (V, 2) ndarray
        The new vertices, grid units.
    tris : (T, 3) int ndarray
        Counter-clockwise triangles in final ids.
    sigma : (K,) ndarray
        Side of each last square.

    References
    ----------
    Section 3.3 and Figs. 7, 8(a) of the paper: the clusters' connection
    (ours, :mod:`planar.nonobtuse.bridge`).
    """
    AP, AT = annulus(8)
    LP, LT = annulus(16)                         # the last one, around the cluster's own tree
    a8, a16 = annulus_apothem(8), annulus_apothem(16)
    ns8, ns16 = len(AP) - 40, len(LP) - 72
    BP, BT, b_bnd, fresh, lk = _centre_block()
    K = len(depth)
    h = np.asarray(h1, dtype=np.float64).copy()
    link = np.asarray(link).copy()
    sigma = np.zeros(K)
    pts, tris = [], []
    for lv in range(int(depth.max())):
        act = np.flatnonzero(depth > lv)
        last = depth[act] == lv + 1
        for grp in (act[last], act[~last]):
            if not len(grp):
                continue
            is_last = bool(depth[grp[0]] == lv + 1)
            k = len(grp)
            eps = R[grp, lv] * h[grp]
            sg = eps / (a16 if is_last else a8)
            c = centre[grp]
            ns = ns16 if is_last else ns8
            nnew = 8 + ns + (0 if is_last else 32 + len(fresh))
            ids0 = base + nnew * np.arange(k)
            base += nnew * k
            # local ids: octagon, annulus Steiner, then (not last) block boundary and block inside
            oct_ids = ids0[:, None] + np.arange(8)
            st_ids = ids0[:, None] + 8 + np.arange(ns)
            tpl, tpl_t, nq = (LP, LT, 64) if is_last else (AP, AT, 32)
            new = [c[:, None, :] + sg[:, None, None] * tpl[None, nq:]]
            if is_last:
                q_ids = inner_bnd[grp]
                sigma[grp] = sg
            else:
                q_ids = ids0[:, None] + 8 + ns + np.arange(32)
                f_ids = ids0[:, None] + 8 + ns + 32 + np.arange(len(fresh))
                new.append(c[:, None, :] + sg[:, None, None] * AP[None, :32])
                new.append(c[:, None, :] + sg[:, None, None] * (BP[fresh] / 4.0 - 0.5)[None])
            pts.append(np.concatenate(new, axis=1).reshape(-1, 2))
            # the bridge from the link to the octagon
            o = np.arange(8)
            thin = np.stack([oct_ids[:, o], oct_ids[:, (o - 1) % 8], link[grp][:, o]], axis=2)
            fat = np.stack([oct_ids[:, o], link[grp][:, o], link[grp][:, (o + 1) % 8]], axis=2)
            tris += [thin.reshape(-1, 3), fat.reshape(-1, 3)]
            amap = np.concatenate([q_ids, oct_ids, st_ids], axis=1)          # annulus template ids
            tris.append(np.take_along_axis(amap[:, None, :], tpl_t[None], axis=2).reshape(-1, 3))
            if not is_last:
                bmap = np.full((k, len(BP)), -1, dtype=np.int64)
                bmap[:, b_bnd] = q_ids
                bmap[:, fresh] = f_ids
                tris.append(np.take_along_axis(bmap[:, None, :], BT[None], axis=2).reshape(-1, 3))
                link[grp] = bmap[:, lk]
                h[grp] = sg / 4
    return np.concatenate(pts), np.concatenate(tris), sigma
