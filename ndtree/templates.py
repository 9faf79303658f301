"""Triangulations of one leaf box per configuration, as tables (like marching cubes).

A leaf is the box ``[0, 2**R]^d`` in local integer units (R = the template
resolution).  A *face* is ``(lo, depth, free)``: its lowest corner (local
units), its subdivision depth ``j`` (side ``2**(R - j)``) and the tuple of
axes along which it extends.  The conformity rule (Section 2.1, generalised to
d), applied to every face of every dimension, depends only on the face and the
tree, so two leaves sharing a face triangulate it alike:

* a face is **split** when its centre is a corner of some leaf; a split face is
  the union of its ``2**k`` dyadic children, each treated by the same rule;
* an unsplit face holding an input point in its relative interior is **coned
  from the point** (the lowest-numbered one, when several);
* an unsplit face whose lowest corner lies on no split or point-holding face is
  **pulled** from that corner: coned over its facets not containing the corner;
* otherwise it is **coned from its centre**, a Steiner point.

If a face is split, so are all its faces (the split neighbour cell has
corners at all their centres), so the rule never meets a split face with an
unsplit facet.
"""
from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np

from ._keys import row_ids
from .predicates import exact_det_sign

__all__ = ["Face", "cube_faces", "subdivision_faces", "TemplateBuilder", "face_code", "face_code_fits",
           "face_ids", "FaceIndex", "orient_simplices"]

Face = tuple  # (lo: tuple[int, ...], depth: int, free: tuple[int, ...])


def face_dim(face: Face) -> int:
    return len(face[2])


def face_side(face: Face, R: int) -> int:
    return 1 << (R - face[1])


@lru_cache(maxsize=None)
def cube_faces(d: int, R: int):
    """All faces of the leaf box of dimension 1 .. d-1 at depth 0, in a fixed order.

    The order (axis patterns lower / upper / free in lexicographic order) depends only
    on ``d`` and ``R``, so face indices into this tuple mean the same in every leaf.

    Parameters
    ----------
    d : int
        The dimension of the leaf box.
    R : int
        The template resolution: the leaf is ``[0, 2**R]^d`` in local units.

    Returns
    -------
    tuple of Face
        ``(lo, 0, free)`` for each face, ``lo`` a d-tuple of 0 and ``2**R`` and
        ``free`` its 1 .. d-1 free axes in increasing order (cached per ``(d, R)``).
    """
    out = []
    side = 1 << R
    for pattern in itertools.product((0, 1, 2), repeat=d):
        free = tuple(i for i in range(d) if pattern[i] == 2)
        if 0 < len(free) < d:
            lo = tuple(0 if p != 1 else side for p in pattern)
            out.append((lo, 0, free))
    return tuple(out)


@lru_cache(maxsize=None)
def sub_faces(face: Face, R: int):
    """All faces of ``face`` (dimension >= 1, excluding itself) at its own depth."""
    lo, j, free = face
    side = face_side(face, R)
    out = []
    for pattern in itertools.product((0, 1, 2), repeat=len(free)):
        sub_free = tuple(ax for ax, p in zip(free, pattern) if p == 2)
        if 0 < len(sub_free) < len(free):
            sub_lo = list(lo)
            for ax, p in zip(free, pattern):
                if p == 1:
                    sub_lo[ax] += side
            out.append((tuple(sub_lo), j, sub_free))
    return tuple(out)


@lru_cache(maxsize=None)
def facets(face: Face, R: int):
    lo, j, free = face
    side = face_side(face, R)
    out = []
    for ax in free:
        rest = tuple(a for a in free if a != ax)
        for up in (0, 1):
            sub_lo = list(lo)
            sub_lo[ax] += up * side
            out.append((tuple(sub_lo), j, rest))
    return tuple(out)


@lru_cache(maxsize=None)
def children(face: Face, R: int):
    """The 2^k dyadic children of a face (same dimension, depth + 1)."""
    lo, j, free = face
    half = face_side(face, R) // 2
    out = []
    for bits in itertools.product((0, 1), repeat=len(free)):
        c = list(lo)
        for ax, b in zip(free, bits):
            c[ax] += b * half
        out.append((tuple(c), j + 1, free))
    return tuple(out)


def subdivision_faces(face: Face, R: int):
    """Every face of dimension >= 1 of the depth+1 subdivision of ``face`` (incl. the children).

    These are the faces a split face hands to the conformity rule: its ``2**k`` dyadic
    children and all their faces of dimension 1 .. k-1 (corners are grid vertices and
    need no rule).

    Parameters
    ----------
    face : Face
        ``(lo, depth, free)`` with ``depth < R`` and at least one free axis.
    R : int
        The template resolution.

    Returns
    -------
    list of Face
        The distinct faces, all at depth ``depth + 1``, in sorted tuple order.
    """
    out = set()
    for ch in children(face, R):
        out.add(ch)
        out.update(sub_faces(ch, R))
    return sorted(out)


@lru_cache(maxsize=None)
def corners(face: Face, R: int):
    lo, j, free = face
    side = face_side(face, R)
    out = []
    for bits in itertools.product((0, 1), repeat=len(free)):
        c = list(lo)
        for ax, b in zip(free, bits):
            c[ax] += b * side
        out.append(tuple(c))
    return tuple(out)


@lru_cache(maxsize=None)
def faces_at_lowest_corner(face: Face, R: int):
    """Faces of ``face`` (dimension >= 1, not itself) that contain its lowest corner."""
    return tuple(g for g in sub_faces(face, R) if g[0] == face[0])


@lru_cache(maxsize=None)
def facets_off_lowest_corner(face: Face, R: int):
    return tuple(f for f in facets(face, R) if face[0] not in corners(f, R))


@lru_cache(maxsize=None)
def centre2(face: Face, R: int):
    """Twice the centre (integer), used for orientation of point and centre apexes."""
    lo, j, free = face
    side = face_side(face, R)
    c = [2 * x for x in lo]
    for ax in free:
        c[ax] += side
    return tuple(c)


def face_code(lo, depth, free_mask, d: int, R: int):
    """Integer code of faces, vectorised: ``lo (k, d)``, ``depth (k,)``, ``free_mask (k, d) bool``.

    The code is the mixed-radix number ``(depth, free mask, lo)`` with radices
    ``(., 2**d, (2**R + 1)**d)``: exact only while it fits int64, which
    :func:`face_code_fits` decides (with face balance ``R = d``, so up to d = 7);
    :func:`face_ids` and :class:`FaceIndex` are exact for every d.

    Parameters
    ----------
    lo : (k, d) int array_like
        Lowest corner of each face, in local units (0 .. ``2**R``).
    depth : (k,) int array_like
        Subdivision depth of each face (0 .. R).
    free_mask : (k, d) bool array_like
        The axes along which each face extends.
    d : int
        The dimension.
    R : int
        The template resolution.

    Returns
    -------
    (k,) int64 ndarray
        The codes; equal faces get equal codes, distinct faces distinct ones.

    Raises
    ------
    ValueError
        The codes of ``(d, R)`` do not fit int64 (:func:`face_code_fits` is False);
        use :func:`face_ids`.
    """
    if not face_code_fits(d, R):
        raise ValueError(f"face codes for d={d}, R={R} do not fit int64; use face_ids")
    base = (1 << R) + 1
    lo = np.asarray(lo, dtype=np.int64)
    code = np.zeros(lo.shape[0], dtype=np.int64)
    for i in range(d - 1, -1, -1):
        code = code * base + lo[:, i]
    mask = np.zeros(lo.shape[0], dtype=np.int64)
    for i in range(d):
        mask = mask * 2 + np.asarray(free_mask)[:, i]
    return (np.asarray(depth, dtype=np.int64) * (1 << d) + mask) * (base ** d) + code


@lru_cache(maxsize=None)
def face_code_fits(d: int, R: int) -> bool:
    """Whether every :func:`face_code` of a leaf's subdivision to depth R is below 2**63.

    Depths run to R, free masks below ``2**d`` and corner coordinates to ``2**R``
    (``2**R + 1`` values per axis), so the largest code is
    ``(R + 1) 2**d (2**R + 1)**d - 1`` (exact Python integers here).

    Parameters
    ----------
    d : int
        The dimension.
    R : int
        The template resolution.

    Returns
    -------
    bool
        True when that largest code is at most ``2**63 - 1`` (cached per ``(d, R)``).
    """
    return (R + 1) * (1 << d) * ((1 << R) + 1) ** d - 1 <= int(np.iinfo(np.int64).max)


def face_rows(faces, d: int):
    """``(lo (k, d) int64, depth (k,) int64, free (k, d) bool)`` of a list of faces."""
    k = len(faces)
    lo = np.array([f[0] for f in faces], dtype=np.int64).reshape(k, d)
    depth = np.array([f[1] for f in faces], dtype=np.int64).reshape(k)
    free = np.zeros((k, d), dtype=bool)
    rows = np.repeat(np.arange(k), [len(f[2]) for f in faces])
    free[rows, np.array([ax for f in faces for ax in f[2]], dtype=np.int64)] = True
    return lo, depth, free


def face_ids(*blocks, d: int, R: int):
    """Exact int64 ids of the faces of several blocks, equal faces getting equal ids across blocks.

    The ids are :func:`face_code` where that fits int64 (one pass, no sort); else the
    ranks of the rows ``(depth, free mask, lo)`` (:func:`ndtree._keys.row_ids`,
    exact at any width), so face identity stays exact in every dimension.  Ranks
    depend on the faces present, so ids are comparable only within one call: pass
    every block to be matched together.

    Parameters
    ----------
    *blocks : tuples ``(lo, depth, free_mask)``
        Block ``i`` holds ``lo (k_i, d)`` int, ``depth (k_i,)`` int and
        ``free_mask (k_i, d)`` bool, as for :func:`face_code`.
    d : int
        The dimension.
    R : int
        The template resolution.

    Returns
    -------
    list of (k_i,) int64 ndarray
        One id array per block, in the order of ``blocks``.
    """
    if face_code_fits(d, R):
        return [face_code(lo, depth, free, d, R) for lo, depth, free in blocks]
    rows = [np.column_stack([np.asarray(depth, dtype=np.int64).reshape(-1, 1),
                             np.asarray(free, dtype=np.int64).reshape(-1, d),
                             np.asarray(lo, dtype=np.int64).reshape(-1, d)]) for lo, depth, free in blocks]
    return row_ids(*rows, bits=R + 2)


class FaceIndex:
    """Exact lookup of faces ``(lo, depth, free_mask)`` in a fixed list of faces (by
    :func:`face_ids`: packed codes where they fit int64, row ranks otherwise)."""

    def __init__(self, faces, d: int, R: int):
        self.d, self.R = d, R
        self.rows = face_rows(faces, d)
        self.fits = face_code_fits(d, R)
        if self.fits:
            self._set_keys(face_code(*self.rows, d, R))

    def _set_keys(self, keys):
        self.order = np.argsort(keys, kind="stable")
        self.sorted = keys[self.order]

    def find(self, lo, depth, free):
        """Index in the list of each queried face, -1 where it is not listed."""
        if self.fits:
            q = face_code(lo, depth, free, self.d, self.R)
        else:
            reg, q = face_ids(self.rows, (lo, depth, free), d=self.d, R=self.R)
            self._set_keys(reg)
        out = np.full(len(q), -1, dtype=np.int64)
        if not len(self.sorted):
            return out
        pos = np.searchsorted(self.sorted, q)
        pos[pos >= len(self.sorted)] = 0
        hit = self.sorted[pos] == q
        out[hit] = self.order[pos[hit]]
        return out


def face_code_of(face: Face, d: int, R: int) -> int:
    lo, j, free = face
    mask = np.zeros((1, d), dtype=bool)
    mask[0, list(free)] = True
    return int(face_code(np.array([lo]), np.array([j]), mask, d, R)[0])


class TemplateBuilder:
    """Builds leaf templates for one (d, R), memoising face triangulations across templates.

    The triangulation of a leaf face depends only on the split / point status of
    the faces in its closure; :func:`ndtree._leaf_config.face_signatures` numbers those
    restricted statuses (``face_sig``), and a face's triangulation is reused by
    every template that shares ``(face, face_sig)``.
    """

    def __init__(self, d: int, R: int):
        self.d, self.R = d, R
        self.labels = {}          # label -> id
        self.label_list = []
        self.memo = {}
        self._pos2 = np.zeros((64, d), dtype=np.int64)   # doubled local position per label id

    def _label(self, lab):
        i = self.labels.get(lab)
        if i is None:
            i = self.labels[lab] = len(self.label_list)
            self.label_list.append(lab)
            if i == len(self._pos2):
                self._pos2 = np.concatenate([self._pos2, np.zeros_like(self._pos2)])
            # a point apex sits at its face's centre, which keeps every orientation sign
            self._pos2[i] = centre2(lab[1], self.R) if lab[0] == "p" else [2 * x for x in lab[1]]
        return i

    def build(self, split: frozenset, pointed: frozenset, face_sig: dict):
        """Triangulate the leaf box for one configuration.

        Parameters
        ----------
        split : faces that are split.
        pointed : faces holding an input point in their relative interior (the
            leaf itself, ``((0,)*d, 0, tuple(range(d)))``, when the point is inside).
        face_sig : ``{depth-0 face: hashable}`` identifying the configuration of
            each depth-0 face's closure (used as memo key).

        Returns
        -------
        labels : list of vertex labels: ``("g", coords)`` a grid vertex in local
            units, or ``("p", face)`` the (first) input point of that face.
        simplices : (s, d+1) int array into ``labels``, positively oriented.
        """
        labels, arr, pos = self.build_unoriented(split, pointed, face_sig)
        orient_simplices(arr, pos)
        self.last_positions = pos       # doubled local coordinates of the labels
        return labels, arr

    def build_unoriented(self, split: frozenset, pointed: frozenset, face_sig: dict):
        """:meth:`build` without the orientation step, and the labels' doubled local
        positions: ``(labels, simplices, pos2)``; :func:`orient_simplices` finishes it
        (callers batch that over many templates)."""
        d, R = self.d, self.R
        local = {}

        def tri(face, root):
            key = (face, root, face_sig.get(root)) if root is not None else None
            memo = self.memo if key is not None else local
            if key is None:
                key = face
            got = memo.get(key)
            if got is not None:
                return got
            k = face_dim(face)
            if k == 0:
                res = np.array([[self._label(("g", face[0]))]], dtype=np.int64)
            elif face in split:
                res = np.concatenate([tri(ch, root) for ch in children(face, R)])
            else:
                def sub_root(f):
                    return f if face[1] == 0 else root
                if face in pointed:
                    apex = self._label(("p", face))
                    base = [tri(f, sub_root(f)) for f in facets(face, R)]
                else:
                    v = face[0]
                    blocked = any((g in split or g in pointed) for g in faces_at_lowest_corner(face, R))
                    if not blocked:
                        apex = self._label(("g", v))
                        base = [tri(f, sub_root(f)) for f in facets_off_lowest_corner(face, R)]
                    else:
                        apex = self._label(("g", tuple(x // 2 for x in centre2(face, R))))
                        base = [tri(f, sub_root(f)) for f in facets(face, R)]
                base = np.concatenate(base)
                res = np.concatenate([np.full((len(base), 1), apex, dtype=np.int64), base], axis=1)
            memo[key] = res
            return res

        cell = ((0,) * d, 0, tuple(range(d)))
        simp = tri(cell, None) if d > 0 else np.zeros((0, 1), dtype=np.int64)
        # labels in a canonical order (not the builder's history), so a configuration's
        # template is one array whatever was built before it (results are reproducible)
        seen = np.zeros(len(self.label_list), dtype=bool)
        seen[simp.ravel()] = True
        lab = self.label_list
        used = sorted(np.flatnonzero(seen).tolist(), key=lab.__getitem__)
        labels = [lab[i] for i in used]
        used = np.array(used, dtype=np.int64)
        rank = np.empty(len(seen), dtype=np.int64)
        rank[used] = np.arange(len(used))
        arr = rank[simp]
        return labels, arr, self._pos2[used]


def orient_simplices(arr, pos):
    """Make simplices positively oriented, in place, by swapping their first two labels.

    Orientation is decided on the labels' positions in doubled local coordinates
    (integers, so the signs are exact).  A point apex is placed at its face's centre,
    which keeps every sign (each apex stays inside the relative interior of the face it
    cones, on the same side of every facet hyperplane it is coned over).

    Parameters
    ----------
    arr : (s, d+1) int64 ndarray
        Simplices as rows of label indices into ``pos``; rewritten in place.
    pos : (L, d) int64 ndarray
        Doubled local coordinates of each label.

    Returns
    -------
    None

    Raises
    ------
    RuntimeError
        A simplex is degenerate (an internal error: the conformity rule never produces
        flat simplices).
    """
    det = _orient(pos[arr])
    if (det == 0).any():  # pragma: no cover - the rule never produces flat simplices
        raise RuntimeError("internal error: degenerate simplex in a leaf template")
    neg = det < 0
    if neg.any():
        arr[neg, 0], arr[neg, 1] = arr[neg, 1].copy(), arr[neg, 0].copy()


def _orient(p):
    """Signs of det(p1-p0, ..., pd-p0) for integer-valued float coordinates (exact sign)."""
    m = p[:, 1:, :] - p[:, :1, :]
    d = m.shape[1]
    if d in (2, 3) and len(m):
        # small integers: the determinant is exact in int64, by its formula
        m = m.astype(np.int64)
        if d == 2:
            det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
        else:
            det = (m[:, 0, 0] * (m[:, 1, 1] * m[:, 2, 2] - m[:, 1, 2] * m[:, 2, 1])
                   - m[:, 0, 1] * (m[:, 1, 0] * m[:, 2, 2] - m[:, 1, 2] * m[:, 2, 0])
                   + m[:, 0, 2] * (m[:, 1, 0] * m[:, 2, 1] - m[:, 1, 1] * m[:, 2, 0]))
        return np.sign(det).astype(np.float64)
    det = np.linalg.det(m) if m.shape[1] > 0 else np.ones(len(p))
    sign = np.sign(np.round(det, 6))
    # integer matrices: |det| >= 1 unless zero; recheck the doubtful ones exactly
    doubt = np.abs(det) < 4
    for i in np.flatnonzero(doubt):
        sign[i] = exact_det_sign(m[i].astype(np.int64).tolist())
    return sign
