"""Leaf templates as flat tables, and their instantiation over the leaves.

Each distinct leaf configuration (:mod:`ndtree._leaf_config`) is triangulated once
by :class:`ndtree.templates.TemplateBuilder`; its simplices are oriented and its
edges split by ownership (:mod:`ndtree._owned_edges`) once, and the result is
cached across calls.  The templates of one triangulation are then concatenated
into flat tables indexed by configuration (:class:`TemplateTables`), which every
leaf reads through :func:`instances`: a vectorised double loop over (leaf, table
row) pairs.
"""
from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ._keys import unique
from .templates import TemplateBuilder, orient_simplices

__all__ = ["TemplateTables", "PreparedTemplate", "leaf_templates", "starts", "instances", "pairs",
           "TEMPLATE_CACHE", "TEMPLATE_CACHE_SIZE"]


def starts(counts):
    """``[0, cumsum(counts)]`` as int64: where each item's rows start, then the total.

    Parameters
    ----------
    counts : (k,) array_like of int

    Returns
    -------
    (k + 1,) int64 ndarray
    """
    start = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    return start


def instances(counts, offset):
    """Every (item, table row) instance of a vectorised ``for i: for j in range(counts[i])``.

    Item ``i`` has ``counts[i]`` instances, reading table rows ``offset[i] + j``.
    Both outputs are running sums of their steps (no ``np.repeat`` with counts):
    the item steps by the gap to the next item with instances where its run
    starts, the row by one inside a run and by a jump to the next run's offset at
    its start.

    Parameters
    ----------
    counts : (k,) array_like of int
        Instances per item (>= 0).
    offset : (k,) array_like of int
        First table row of each item.

    Returns
    -------
    start : (k + 1,) int64 ndarray
        :func:`starts` of ``counts``.
    item, row : (sum(counts),) int64 ndarray
        Item and table row of every instance, items in order.
    """
    counts = np.asarray(counts, dtype=np.int64)
    start = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    total = int(start[-1])
    item = np.zeros(total, dtype=np.int64)
    row = np.ones(total, dtype=np.int64)
    if not total:
        return start, item, row
    ids = np.flatnonzero(counts)                 # items with instances
    s = start[ids]
    off = np.asarray(offset, dtype=np.int64)[ids]
    # item steps by the gap to the next item with instances where its run starts
    item[s[1:]] = np.diff(ids)
    item[0] = ids[0]
    np.cumsum(item, out=item)
    # row steps by 1 inside a run and jumps to the next run's offset at its start
    row[s[1:]] = off[1:] - off[:-1] - counts[ids[:-1]] + 1
    row[0] = off[0]
    np.cumsum(row, out=row)
    return start, item, row


#: Leaf templates by (d, R, split faces, pointed faces): a pure function of the key, so
#: they are kept across calls (experiments triangulate many point sets of one dimension).
TEMPLATE_CACHE: dict = {}
#: Templates kept at most; the cache is emptied when it is full.
TEMPLATE_CACHE_SIZE = 200_000


@lru_cache(maxsize=None)
def pairs(k):
    """``np.triu_indices(k, 1)``, once per k: the vertex pairs (edges) of a simplex of k vertices."""
    return np.triu_indices(k, 1)


class PreparedTemplate(NamedTuple):
    """One leaf template, oriented, with its edges split by ownership (labels local).

    Attributes
    ----------
    is_point : (L,) bool ndarray
        The label is an input point (the first point of a pointed face).
    grid : (L, d) int64 ndarray
        Grid position of each grid label, in units of the leaf side over ``2**R``
        (0 for point labels).
    simplices : (S, d + 1) int64 ndarray
        Positively oriented simplices, as labels.
    edge_u, edge_v : (E,) ndarray
        Owned inner edges (off the leaf's lower faces).
    lower_u, lower_v : (F,) ndarray
        Edges on the leaf's lower faces (owned only where those are the root's).
    lower : (F, d) bool ndarray
        The lower axes of each of those edges.
    point_faces : list of (label, face)
        Each point label and the face it is the apex of.
    grid_length : float
        Total length of the owned inner edges between grid labels.
    point_u, point_v : (P,) ndarray
        Owned inner edges at a point label.
    """

    is_point: np.ndarray
    grid: np.ndarray
    simplices: np.ndarray
    edge_u: np.ndarray
    edge_v: np.ndarray
    lower_u: np.ndarray
    lower_v: np.ndarray
    lower: np.ndarray
    point_faces: list
    grid_length: float
    point_u: np.ndarray
    point_v: np.ndarray


class TemplateTables:
    """The templates of one triangulation as flat tables indexed by configuration.

    Templates are added in configuration order (:meth:`add`); :meth:`finish` then
    concatenates them: template ``t``'s labels are rows ``label_offset[t] ..
    label_offset[t] + n_labels[t]`` of ``is_point``, ``grid`` and ``point_col``, and
    likewise its simplices, owned inner edges (``edge_u``, ``edge_v``), edges on the
    leaf's lower faces (``lower_u``, ``lower_v``, with the lower axes in ``lower``)
    and owned inner edges at a point label (``point_u``, ``point_v``); labels are
    local to the template.  ``grid_length[t]`` is the total length of the
    template's owned inner edges between grid labels, in units of the leaf side
    over ``2**R``.
    """

    def __init__(self, d):
        self.d = d
        self._parts = []

    @staticmethod
    def prepare_many(built, d):
        """The :class:`PreparedTemplate` of each of ``built = [(labels, unoriented
        simplices, pos2)]`` (independent of the run, so they are cached), all at once:
        their labels and simplices are stacked (labels renumbered apart), so
        orientation and the distinct edges take a few numpy calls in all."""
        n_lab = np.array([len(b[0]) for b in built], dtype=np.int64)
        n_simp = np.array([len(b[1]) for b in built], dtype=np.int64)
        l_off, s_off = starts(n_lab), starts(n_simp)
        total = int(l_off[-1])
        pos2 = np.concatenate([b[2] for b in built]).reshape(-1, d)
        simp = np.concatenate([b[1] + l_off[t] for t, b in enumerate(built)]).reshape(-1, d + 1)
        orient_simplices(simp, pos2)
        # distinct edges of every template (keys of distinct templates never meet), in
        # each template sorted by (u, v)
        ia, ib = pairs(d + 1)
        a, b = simp[:, ia].ravel(), simp[:, ib].ravel()
        key = unique(np.minimum(a, b) * total + np.maximum(a, b))
        u, v = key // total, key % total
        e_off = np.searchsorted(u, l_off)
        lower = (pos2[u] + pos2[v]) == 0            # the edge lies on the leaf's lower face(s)
        inner = ~lower.any(axis=1)                  # owned by this leaf in any case
        out = []
        for t, (labels, _, _) in enumerate(built):
            l0, l1, s0, s1, e0, e1 = l_off[t], l_off[t + 1], s_off[t], s_off[t + 1], e_off[t], e_off[t + 1]
            is_pt = np.array([lab[0] == "p" for lab in labels], dtype=bool)
            grid = np.where(is_pt[:, None], 0, pos2[l0:l1] // 2)
            tu, tv, tin = u[e0:e1] - l0, v[e0:e1] - l0, inner[e0:e1]
            point_faces = [(j, lab[1]) for j, lab in enumerate(labels) if lab[0] == "p"]
            # owned edges between grid labels have a length fixed by the template (in
            # units of the leaf side over 2^R); those with a point label are measured
            gu, gv = tu[tin], tv[tin]
            at_pt = is_pt[gu] | is_pt[gv]
            dg = (grid[gu[~at_pt]] - grid[gv[~at_pt]]).astype(np.float64)
            glen = float(np.sqrt(np.einsum("ij,ij->i", dg, dg)).sum())
            out.append(PreparedTemplate(is_pt, grid, simp[s0:s1] - l0, gu, gv, tu[~tin], tv[~tin],
                                        lower[e0:e1][~tin], point_faces, glen, gu[at_pt], gv[at_pt]))
        return out

    def add(self, prepared, point_col):
        """Append one configuration's template; ``point_col[face]`` is the point
        column (among all pointed faces) of each of its pointed faces."""
        p = prepared
        pcol = np.full(len(p.is_point), -1, dtype=np.int64)
        for j, face in p.point_faces:
            pcol[j] = point_col[face]
        self._parts.append((p.is_point, p.grid, pcol, p.simplices, p.edge_u, p.edge_v, p.lower_u,
                            p.lower_v, p.lower, p.grid_length, p.point_u, p.point_v))

    def finish(self):
        """Concatenate the added templates into the flat tables (the attributes above)."""
        d = self.d
        cols = list(zip(*self._parts)) if self._parts else [[]] * 12
        is_pt, grid, pcol, simp, u, v, lu, lv, lower, glen, pu, pv = cols

        def cat(a, shape, dtype):
            return np.concatenate(a) if len(a) else np.zeros(shape, dtype=dtype)

        def offsets(counts):
            return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)

        self.n_labels = np.array([len(x) for x in is_pt], dtype=np.int64)
        self.n_simplices = np.array([len(x) for x in simp], dtype=np.int64)
        self.n_edges = np.array([len(x) for x in u], dtype=np.int64)
        self.n_lower_edges = np.array([len(x) for x in lu], dtype=np.int64)
        self.label_offset, self.simplex_offset = offsets(self.n_labels), offsets(self.n_simplices)
        self.edge_offset, self.lower_edge_offset = offsets(self.n_edges), offsets(self.n_lower_edges)
        self.is_point = cat(is_pt, (0,), bool)
        self.grid = cat(grid, (0, d), np.int64)
        self.point_col = cat(pcol, (0,), np.int64)
        self.simplices = cat(simp, (0, d + 1), np.int64)
        self.edge_u, self.edge_v = cat(u, (0,), np.int64), cat(v, (0,), np.int64)
        self.lower_u, self.lower_v = cat(lu, (0,), np.int64), cat(lv, (0,), np.int64)
        self.lower = cat(lower, (0, d), bool)
        # for the total length: each template's owned grid-edge length (units of the
        # leaf side / 2^R) and its owned edges with a point label
        self.grid_length = np.array(glen, dtype=np.float64)
        self.n_point_edges = np.array([len(x) for x in pu], dtype=np.int64)
        self.point_edge_offset = offsets(self.n_point_edges)
        self.point_u, self.point_v = cat(pu, (0,), np.int64), cat(pv, (0,), np.int64)
        del self._parts


def leaf_templates(conf_first, faces, split_bits, pfaces, point_bits, face_sig, d, R):
    """The template tables of one triangulation: one template per configuration.

    Each configuration's template is taken from :data:`TEMPLATE_CACHE` or built by
    :class:`ndtree.templates.TemplateBuilder` from its representative leaf's split
    and pointed faces; the new ones are oriented and their edges split by
    ownership in one vectorised pass (:meth:`TemplateTables.prepare_many`).

    Parameters
    ----------
    conf_first : (t,) int ndarray
        A representative leaf of each configuration (:func:`ndtree._leaf_config.row_signatures`).
    faces, pfaces : list of Face
        The queried faces and the pointed faces (columns of the two bit sets).
    split_bits, point_bits : SparseBits
        The split and the pointed faces of every leaf.
    face_sig : dict
        :func:`ndtree._leaf_config.face_signatures` of the representatives.
    d, R : int
        Dimension and template resolution.

    Returns
    -------
    TemplateTables
        Finished: template ``t`` is configuration ``t``'s.
    """
    builder = TemplateBuilder(d, R)
    tab = TemplateTables(d)
    got, todo, uses = {}, {}, []
    for t, r0 in enumerate(conf_first):
        split = frozenset(faces[i] for i in split_bits.cols_of(r0))
        pfs = point_bits.cols_of(r0)
        pointed = frozenset(pfaces[i] for i in pfs)
        key = (d, R, split, pointed)
        if key not in got and key not in todo:
            hit = TEMPLATE_CACHE.get(key)
            if hit is not None:
                got[key] = hit
            else:
                todo[key] = builder.build_unoriented(split, pointed, {f: ids[t] for f, ids in face_sig.items()})
        uses.append((key, {pfaces[i]: i for i in pfs}))
    if todo:
        # the new templates' orientation and edges in one vectorised pass
        for key, prepared in zip(todo, TemplateTables.prepare_many(list(todo.values()), d)):
            got[key] = prepared
            if len(TEMPLATE_CACHE) >= TEMPLATE_CACHE_SIZE:
                TEMPLATE_CACHE.clear()
            TEMPLATE_CACHE[key] = prepared
    for key, point_col in uses:
        tab.add(got[key], point_col)
    tab.finish()
    return tab

