"""An independent validator for triangulations and trees: the project's oracle.

In the spirit of the ``checkmesh`` routine of Shewchuk's Triangle, :func:`check`
returns the list of defects it finds in a :class:`~ndtree.triangulation.Triangulation`
(an empty list when it is valid), and :func:`check_tree` does the same for a
:class:`~ndtree.triangulation.Tree`.  Nothing here uses the construction code:
a triangulation is judged only by its arrays, so it can check triangulations
however they were built (ours, scipy's, hand-made ones in tests).

Every defect message starts with a short stable code followed by ``": "``
(see :data:`DEFECT_CODES`), then names the problem, the number of offenders and
up to :data:`MAX_REPORTED` offending simplex / vertex / leaf indices.  Tests can
match on the code with :func:`defect_codes`.

All checks are vectorised with numpy (loops only run over the ``d + 1`` facets
of a simplex, over dimensions, over tree levels or over chunks of directions)
and work for any dimension ``d >= 1``.

Geometry is evaluated in normalised coordinates ``(points - origin) / scale``
(the root cube's corner and side by default) so that coordinates near 1e200 or
1e-200 neither overflow nor underflow, and degeneracy is judged relative to
each simplex's own size because leaves can be 2**-50 of the root.
"""
from __future__ import annotations

import itertools
import math

import numpy as np

from .predicates import simplex_orientation

__all__ = [
    "check", "check_tree", "assert_valid", "assert_valid_tree", "defect_codes",
    "Domain", "Box", "DEFECT_CODES", "MEASURE_RTOL", "ROUNDING_ULPS", "MAX_REPORTED",
]

#: Orientation is decided exactly (:func:`ndtree.predicates.simplex_orientation`: a
#: floating-point filter with a rational fallback): a simplex is degenerate only when its
#: vertices are exactly affinely dependent.  A relative threshold would reject valid
#: slivers -- an input point 1e-15 of a leaf's side away from the leaf's face is a genuine
#: vertex of a thin but proper simplex -- and would accept nothing the exact test rejects.
#: Relative tolerance of the covered volume and of the boundary (d-1)-measure against
#: the domain's.  Each simplex volume is exact to a few ulps; summing millions of them
#: pairwise loses at most ~1e-14, so 1e-9 leaves room while still catching one
#: missing or extra simplex out of ~1e8 of equal size.
MEASURE_RTOL = 1e-9

#: Rounding floor of the covered volume: output coordinates carry a few ulps of their
#: magnitude (boundary vertices computed on a rotated or interpolated boundary), so a
#: domain small against its distance from the origin may be covered up to its
#: boundary measure times that rounding off (e.g. a row of squares 6e-8 high near
#: 1e3: 1e-9 of its area).  This many ulps of the largest coordinate, times sqrt(d).
ROUNDING_ULPS = 16

#: At most this many offending indices are listed in a defect message.
MAX_REPORTED = 5

#: Deepest tree level accepted: anchors are int64 and must satisfy 0 <= a < 2**level.
MAX_TREE_LEVEL = 62

#: Rows of query arrays handled at once by the tree's neighbour lookups (memory bound).
_CHUNK_ROWS = 1 << 20

DEFECT_CODES = (
    # 1. structure
    "shape", "non-finite", "index-range", "repeated-vertex",
    # 2. orientation
    "degenerate", "inverted",
    # 3. vertices
    "duplicate-vertex", "unused-steiner",
    # 4. input points
    "missing-input", "moved-input",
    # 5. facets
    "duplicate-simplex", "facet-multiplicity", "facet-same-side",
    # 6. boundary
    "vertex-outside", "boundary-off-domain", "boundary-inward",
    # 7. measures
    "volume", "boundary-measure",
    # 8. tree
    "tree-shape", "tree-range", "tree-duplicate-leaf", "tree-overlap", "tree-cover", "balance",
)


# ----------------------------------------------------------------------------- helpers

def _fmt(idx, limit=MAX_REPORTED) -> str:
    idx = np.asarray(idx).ravel()
    text = ", ".join(str(int(i)) for i in idx[:limit])
    return text + (", ..." if idx.size > limit else "")


def _defect(out, code, what, idx=None, noun=None, total=None):
    """Append ``"code: what (k of total nouns: i, j, ...)"``."""
    assert code in DEFECT_CODES, code
    msg = f"{code}: {what}"
    if idx is not None:
        idx = np.asarray(idx).ravel()
        count = f"{idx.size} of {total}" if total is not None else f"{idx.size}"
        msg += f" ({count} {noun}: {_fmt(idx)})"
    out.append(msg)


def defect_codes(defects) -> set[str]:
    """The set of codes of a defect list, e.g. ``{"inverted", "volume"}``."""
    return {d.split(":", 1)[0] for d in defects}


_H0 = np.uint64(0x243F6A8885A308D3)
_H1 = np.uint64(0x9E3779B97F4A7C15)
_H2 = np.uint64(0xBF58476D1CE4E5B9)


def _row_hash(rows: np.ndarray) -> np.ndarray:
    """A 64-bit hash of each row of an (n, c) int64 array (uint64 arithmetic wraps)."""
    h = np.full(rows.shape[0], _H0, dtype=np.uint64)
    for j in range(rows.shape[1]):
        h ^= rows[:, j].astype(np.uint64)
        h *= _H1
        h ^= h >> np.uint64(29)
    h *= _H2
    h ^= h >> np.uint64(32)
    return h


def _void_rows(rows: np.ndarray) -> np.ndarray:
    rows = np.ascontiguousarray(rows)
    return rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()


def _group_rows(rows: np.ndarray):
    """Group equal rows of an (n, c) int64 array.

    Returns ``(order, starts, counts)``: ``rows[order]`` has equal rows contiguous,
    group ``g`` is ``order[starts[g]:starts[g] + counts[g]]``.  Exact: sorting is by
    a hash, and if two different rows share a hash we fall back to a lexicographic sort.
    """
    n = rows.shape[0]
    if n == 0:
        return np.empty(0, np.intp), np.empty(0, np.intp), np.empty(0, np.intp)
    h = _row_hash(rows)
    order = np.argsort(h)
    rs = rows[order]
    same_row = np.all(rs[1:] == rs[:-1], axis=1)
    hs = h[order]
    if np.any((hs[1:] == hs[:-1]) & ~same_row):  # hash collision: sort exactly instead
        order = np.lexsort(rows.T[::-1])
        rs = rows[order]
        same_row = np.all(rs[1:] == rs[:-1], axis=1)
    starts = np.flatnonzero(np.concatenate([[True], ~same_row]))
    counts = np.diff(np.append(starts, n))
    return order, starts, counts


def _members(order, counts, sel):
    """Row indices belonging to the groups selected by the bool mask ``sel``
    (``order``, ``counts`` as returned by :func:`_group_rows`), sorted."""
    return np.sort(order[np.repeat(sel, counts)])


class _RowIndex:
    """Exact lookup of int64 rows in a fixed table: ``find(q)`` gives a matching table
    row index or -1.  Hash + searchsorted, with a void-sort fallback on collisions."""

    def __init__(self, table: np.ndarray):
        self.table = np.ascontiguousarray(table, dtype=np.int64)
        h = _row_hash(self.table)
        self.order = np.argsort(h)
        self.h = h[self.order]
        rs = self.table[self.order]
        collide = (self.h[1:] == self.h[:-1]) & ~np.all(rs[1:] == rs[:-1], axis=1)
        self.exact_hash = not bool(np.any(collide))
        if not self.exact_hash:
            v = _void_rows(self.table)
            self.order = np.argsort(v, kind="stable")
            self.v = v[self.order]

    def find(self, q: np.ndarray) -> np.ndarray:
        q = np.ascontiguousarray(q, dtype=np.int64)
        m = self.table.shape[0]
        if m == 0 or q.shape[0] == 0:
            return np.full(q.shape[0], -1, dtype=np.intp)
        if self.exact_hash:
            hq = _row_hash(q)
            pos = np.minimum(np.searchsorted(self.h, hq), m - 1)
            cand = self.order[pos]
            ok = (self.h[pos] == hq) & np.all(self.table[cand] == q, axis=1)
        else:
            vq = _void_rows(q)
            pos = np.minimum(np.searchsorted(self.v, vq), m - 1)
            cand = self.order[pos]
            ok = self.v[pos] == vq
        return np.where(ok, cand, -1)


def _scaled_det(mats: np.ndarray):
    """``(det(A / s), s)`` for a stack of (k, k) matrices, ``s`` the largest row norm
    (1 where all rows vanish), so the first factor is in [-1, 1] whatever the scale."""
    if mats.shape[-1] == 0:
        return np.ones(mats.shape[0]), np.ones(mats.shape[0])
    s = np.sqrt(np.einsum("...ij,...ij->...i", mats, mats).max(axis=-1))
    s = np.where(s > 0, s, 1.0)
    return np.linalg.det(mats / s[:, None, None]), s


# ----------------------------------------------------------------------------- domains

class Domain:
    """The region a triangulation must cover, as :func:`check` sees it.

    Subclasses provide

    ``dim``, ``origin (d,)`` and ``scale``
        Geometry is evaluated in normalised coordinates ``(x - origin) / scale``.
    ``volume``
        The domain's d-volume in units of ``scale**d``.
    ``boundary_measure``
        The (d-1)-measure of its boundary in units of ``scale**(d-1)`` (for d = 1:
        the number of boundary points).
    ``contains(points)``
        ``(n,)`` bool, points (raw coordinates) in the closed domain.
    ``classify_boundary_facets(facets, apex)``
        For boundary facets with raw vertex coordinates ``facets (F, d, d)`` and the
        opposite vertex of their simplex ``apex (F, d)``: ``(on_boundary, outward)``,
        two ``(F,)`` bool arrays -- the facet lies in the domain boundary, and (where
        it does) the simplex lies on the domain's side of it (the facet faces outward).
    """

    dim: int
    origin: np.ndarray
    scale: float
    volume: float
    boundary_measure: float

    def contains(self, points) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def classify_boundary_facets(self, facets, apex):  # pragma: no cover - interface
        raise NotImplementedError


class Box(Domain):
    """The closed axis-parallel box ``[lo, hi]``; :meth:`cube` for the tree's root cube.

    Boundary facets are compared exactly: a facet lies on the boundary when all its
    vertices have the same coordinate, equal to ``lo[i]`` or ``hi[i]``, along some
    axis ``i`` (the construction places boundary vertices exactly there).
    """

    def __init__(self, lo, hi, scale=None):
        self.lo = np.array(lo, dtype=np.float64).ravel()
        self.hi = np.array(hi, dtype=np.float64).ravel()
        if self.lo.shape != self.hi.shape or self.lo.size < 1:
            raise ValueError(f"Box needs lo and hi of equal length >= 1, got {self.lo.shape} and {self.hi.shape}")
        self.dim = self.lo.size
        self.origin = self.lo
        if scale is None:
            scale = float(np.max(self.hi - self.lo))
        self.scale = float(scale) if np.isfinite(scale) and scale > 0 else 1.0
        ext = (self.hi - self.lo) / self.scale
        self.volume = float(np.prod(ext))
        self.boundary_measure = float(2 * sum(np.prod(np.delete(ext, i)) for i in range(self.dim)))

    @classmethod
    def cube(cls, lo, size):
        """The cube ``[lo, lo + size]^d``; ``hi = lo + size`` is computed exactly as
        ``Tree.grid_to_float`` computes the root's upper corner."""
        lo = np.array(lo, dtype=np.float64).ravel()
        size = float(size)
        box = cls(lo, lo + size * np.ones_like(lo), scale=size)
        box.volume = 1.0
        box.boundary_measure = 2.0 * box.dim
        return box

    @classmethod
    def root_cube(cls, tree):
        return cls.cube(tree.root_lo, tree.root_size)

    def contains(self, points):
        points = np.asarray(points, dtype=np.float64)
        return np.all((points >= self.lo) & (points <= self.hi), axis=-1)

    def classify_boundary_facets(self, facets, apex):
        facets = np.asarray(facets, dtype=np.float64)
        apex = np.asarray(apex, dtype=np.float64)
        on = np.zeros(facets.shape[0], dtype=bool)
        out = np.zeros(facets.shape[0], dtype=bool)
        for i in range(self.dim):
            on_lo = np.all(facets[:, :, i] == self.lo[i], axis=1)
            on_hi = np.all(facets[:, :, i] == self.hi[i], axis=1)
            on |= on_lo | on_hi
            out |= (on_lo & (apex[:, i] > self.lo[i])) | (on_hi & (apex[:, i] < self.hi[i]))
        return on, out

    def __repr__(self):
        return f"Box(lo={self.lo.tolist()}, hi={self.hi.tolist()})"


# ----------------------------------------------------------------------------- triangulation

def check(tri, points=None, *, domain=None) -> list[str]:
    """Defects of triangulation ``tri``; ``[]`` when it is valid.

    Parameters
    ----------
    tri : Triangulation (or any object with ``points``, ``simplices``, ``n_input``, ``tree``)
    points : (n, d) array, optional
        The input points: ``tri.points[:tri.n_input]`` must equal them bitwise.
    domain : None or Domain
        The region to cover.  None means ``tri.domain`` when the triangulation
        carries one (planar results do), else the root cube of ``tri.tree``
        (or, without a tree, the bounding box of ``tri.points``).

    Checked: array shapes and dtypes, index range, repeated vertices in a simplex;
    positive orientation (decided exactly);
    duplicate and unused Steiner vertices; missing or moved input points; facets in
    more than two simplices, duplicate simplices, interior facets whose opposite
    vertices are not strictly on opposite sides; vertices outside the domain, boundary
    facets not on the domain boundary or facing inward; covered volume and boundary
    measure against the domain's (:data:`MEASURE_RTOL`, and for the volume the
    rounding of the coordinates along the boundary, :data:`ROUNDING_ULPS`); and, when ``tri.tree`` is
    set, everything :func:`check_tree` checks.
    """
    out: list[str] = []
    P = np.asarray(tri.points)
    S = np.asarray(tri.simplices)
    tree = getattr(tri, "tree", None)

    # ---- 1. shapes and dtypes
    if P.ndim != 2 or P.shape[1] < 1:
        _defect(out, "shape", f"points must have shape (N, d) with d >= 1, got {P.shape}")
        return out
    N, d = P.shape
    if P.dtype != np.float64:
        _defect(out, "shape", f"points must be float64, got {P.dtype}")
        return out
    if S.ndim != 2 or S.shape[1] != d + 1:
        _defect(out, "shape", f"simplices must have shape (M, {d + 1}) for d = {d}, got {S.shape}")
        return out
    if S.dtype != np.intp:
        _defect(out, "shape", f"simplices must be intp, got {S.dtype}")
        if S.dtype.kind not in "iu":
            return out
        S = S.astype(np.intp)
    M = S.shape[0]
    try:
        n_input = int(tri.n_input)
    except (TypeError, ValueError):
        _defect(out, "shape", f"n_input must be an int, got {tri.n_input!r}")
        return out
    if not 0 <= n_input <= N:
        _defect(out, "shape", f"n_input = {n_input} not in [0, N = {N}]")
        return out
    bad = np.flatnonzero(~np.all(np.isfinite(P), axis=1))
    if bad.size:
        _defect(out, "non-finite", "points with nan or inf coordinates", bad, "points", N)
        return out
    bad = np.flatnonzero(np.any((S < 0) | (S >= N), axis=1))
    if bad.size:
        _defect(out, "index-range", f"vertex indices outside [0, {N})", bad, "simplices", M)
        return out
    Ssorted = np.sort(S, axis=1)
    bad = np.flatnonzero(np.any(Ssorted[:, 1:] == Ssorted[:, :-1], axis=1))
    if bad.size:
        _defect(out, "repeated-vertex", "a vertex repeated within a simplex", bad, "simplices", M)

    # ---- the domain (and the tree, which defines the default domain)
    tree_ok = False
    if tree is not None:
        tree_defects = check_tree(tree)
        out.extend(tree_defects)
        tree_ok = not any(t.startswith("tree-shape") for t in tree_defects)
        if tree_ok and tree.dim != d:
            _defect(out, "tree-shape", f"tree has dimension {tree.dim}, points have {d}")
            tree_ok = False
    if domain is None:
        domain = getattr(tri, "domain", None)   # e.g. planar results carry their region
    if domain is None:
        if tree_ok:
            domain = Box.root_cube(tree)
        elif N:
            domain = Box(P.min(axis=0), P.max(axis=0))
        else:
            domain = Box(np.zeros(d), np.ones(d))
    elif not isinstance(domain, Domain):
        raise TypeError(f"domain must be None or a Domain, got {domain!r}")
    if domain.dim != d:
        raise ValueError(f"domain has dimension {domain.dim}, points have {d}")

    # ---- 3. vertices: duplicates, unused Steiner points; 4. missing / moved input
    order, starts, counts = _group_rows((P + 0.0).view(np.int64))  # + 0.0: -0.0 == 0.0
    dup = counts > 1
    if dup.any():
        gmin = np.minimum.reduceat(order, starts)                  # first row of each group
        show = np.flatnonzero(dup)[np.argsort(gmin[dup])][:MAX_REPORTED]
        firsts = [np.sort(order[starts[g]:starts[g] + counts[g]]) for g in show]
        pairs = ", ".join("=".join(str(int(i)) for i in g[:3]) + ("=..." if g.size > 3 else "") for g in firsts)
        _defect(out, "duplicate-vertex",
                f"{int(dup.sum())} groups of equal points ({int(counts[dup].sum())} points), e.g. rows {pairs}"
                + (", ..." if dup.sum() > MAX_REPORTED else ""))
    used = np.bincount(S.ravel(), minlength=N) > 0
    bad = np.flatnonzero(~used[n_input:]) + n_input
    if bad.size:
        _defect(out, "unused-steiner", "Steiner points in no simplex", bad, "Steiner points", N - n_input)
    bad = np.flatnonzero(~used[:n_input])
    if bad.size:
        _defect(out, "missing-input", "input points in no simplex", bad, "input points", n_input)
    if points is not None:
        Q = np.asarray(points, dtype=np.float64)
        if Q.ndim != 2 or Q.shape[1] != d:
            _defect(out, "moved-input", f"input points have shape {Q.shape}, expected ({n_input}, {d})")
        else:
            if Q.shape[0] != n_input:
                _defect(out, "moved-input", f"{Q.shape[0]} input points given but n_input = {n_input}")
            k = min(Q.shape[0], n_input)
            a = np.ascontiguousarray(P[:k]).view(np.uint64)
            b = np.ascontiguousarray(Q[:k]).view(np.uint64)
            bad = np.flatnonzero(np.any(a != b, axis=1))
            if bad.size:
                _defect(out, "moved-input", "points[:n_input] differ (bitwise) from the input",
                        bad, "input points", k)

    bad = np.flatnonzero(~domain.contains(P))
    if bad.size:
        _defect(out, "vertex-outside", f"vertices outside the domain {domain!r}", bad, "points", N)

    # ---- 2. orientation, in normalised coordinates, relative to each simplex's size
    X = (P - domain.origin) / domain.scale
    orient = simplex_orientation(P[S]) if M else np.zeros(0, dtype=np.int64)
    degenerate = orient == 0
    inverted = orient < 0
    if degenerate.any():
        _defect(out, "degenerate",
                "det(p1 - p0, ..., pd - p0) == 0 (exact)", np.flatnonzero(degenerate), "simplices", M)
    if inverted.any():
        _defect(out, "inverted", "negative orientation det(p1 - p0, ..., pd - p0) < 0",
                np.flatnonzero(inverted), "simplices", M)

    # ---- 5. duplicate simplices and facets
    order, starts, counts = _group_rows(Ssorted.astype(np.int64))
    dup = counts > 1
    if dup.any():
        _defect(out, "duplicate-simplex", f"{int(dup.sum())} vertex sets used by several simplices",
                _members(order, counts, dup), "simplices", M)

    # facet k of simplex s: sorted vertices without column k; its apex is Ssorted[s, k]
    cols = np.arange(d + 1)
    F = np.concatenate([Ssorted[:, cols != k] for k in range(d + 1)])          # (M(d+1), d)
    apex = np.concatenate([Ssorted[:, k] for k in range(d + 1)])
    owner = np.tile(np.arange(M), d + 1)
    order, starts, counts = _group_rows(F.astype(np.int64))

    many = counts > 2
    if many.any():
        idx = np.unique(owner[_members(order, counts, many)])
        _defect(out, "facet-multiplicity", f"{int(many.sum())} facets in more than two simplices",
                idx, "simplices", M)

    pair = counts == 2
    if pair.any():
        f1 = order[starts[pair]]
        f2 = order[starts[pair] + 1]
        o = [simplex_orientation(np.concatenate([P[F[f1]], P[a][:, None, :]], axis=1))
             for a in (apex[f1], apex[f2])]
        bad = ~(o[0] * o[1] < 0)
        if bad.any():
            idx = np.unique(np.stack([owner[f1[bad]], owner[f2[bad]]], axis=1))
            _defect(out, "facet-same-side",
                    f"{int(bad.sum())} interior facets whose two opposite vertices are not strictly on "
                    f"opposite sides", idx, "simplices", M)

    # ---- 6. boundary facets; 7. measures
    single = counts == 1
    fb = order[starts[single]]
    Fb = F[fb]
    on, outward = domain.classify_boundary_facets(P[Fb], P[apex[fb]])
    if (~on).any():
        _defect(out, "boundary-off-domain",
                f"{int((~on).sum())} boundary facets (in one simplex) not on the domain boundary",
                np.unique(owner[fb[~on]]), "simplices", M)
    inward = on & ~outward
    if inward.any():
        _defect(out, "boundary-inward", f"{int(inward.sum())} boundary facets facing into the domain",
                np.unique(owner[fb[inward]]), "simplices", M)

    vol_det, vol_s = _scaled_det(X[S[:, 1:]] - X[S[:, :1]]) if M else (np.zeros(0), np.zeros(0))
    volume = float(np.sum(vol_det * vol_s ** d)) / math.factorial(d)
    rounding = ROUNDING_ULPS * math.sqrt(d) * float(np.spacing(np.abs(P).max())) / domain.scale if N else 0.0
    if not abs(volume - domain.volume) <= MEASURE_RTOL * domain.volume + rounding * domain.boundary_measure:
        _defect(out, "volume", f"covered volume {volume!r} != domain volume {domain.volume!r} "
                               f"(units of scale^d, scale = {domain.scale!r})")
    if d == 1:
        area = float(Fb.shape[0])
    else:
        base = X[Fb[:, 0]]
        Eb = X[Fb[:, 1:]] - base[:, None, :]                          # (B, d-1, d)
        s = np.sqrt(np.einsum("...ij,...ij->...i", Eb, Eb).max(axis=-1)) if Fb.shape[0] else np.zeros(0)
        s = np.where(s > 0, s, 1.0)
        Eb = Eb / s[:, None, None]
        gram = np.einsum("bik,bjk->bij", Eb, Eb)
        g = np.linalg.det(gram) if Fb.shape[0] else np.zeros(0)
        area = float(np.sum(np.sqrt(np.maximum(g, 0.0)) * s ** (d - 1))) / math.factorial(d - 1)
    if not abs(area - domain.boundary_measure) <= MEASURE_RTOL * domain.boundary_measure:
        _defect(out, "boundary-measure", f"boundary (d-1)-measure {area!r} != domain's "
                                         f"{domain.boundary_measure!r} (units of scale^(d-1))")
    return out


def assert_valid(tri, points=None, *, domain=None) -> None:
    """Raise AssertionError listing the defects of ``tri`` if :func:`check` finds any."""
    defects = check(tri, points, domain=domain)
    if defects:
        raise AssertionError(f"invalid triangulation {tri!r}:\n  " + "\n  ".join(defects))


# ----------------------------------------------------------------------------- tree

def _tree_nodes(anchor: np.ndarray, level: np.ndarray):
    """Strict ancestors of the leaves: ``{l: (k, d) int64 unique anchors}`` for each level."""
    internal = {}
    depth = int(level.max()) if level.size else 0
    for lv in range(depth, 0, -1):
        rows = anchor[level == lv]
        if lv in internal:
            rows = np.concatenate([rows, internal[lv]])
        if rows.shape[0] == 0:
            continue
        parents = rows >> 1
        order, starts, _ = _group_rows(parents)
        internal[lv - 1] = parents[order[starts]]
    return internal


def _balance_violations(tree, balance=None, internal=None):
    """Leaves with a neighbour (across a face, or touching at all for 'full') at least
    two levels larger: ``(small, direction)`` arrays, one row per offending leaf.

    For leaf B at level k and direction delta, let N = B + delta be the equal-size
    neighbour cell (inside the root).  A leaf A touching B in the face selected by delta
    is >= 2 levels larger iff A contains N, iff the parent H of N (level k - 1) is not a
    node of the tree (neither a leaf nor split).  Every unbalanced pair is seen from its
    smaller leaf, so this covers the 'neighbour >= 2 levels smaller' case as well.

    Many directions share H: along axis i, N_i >> 1 is either B's parent's coordinate p_i
    (always a node) or p_i + s_i with s_i = +1 for odd and -1 for even anchors.  So only
    H = p + s * eps needs a lookup, for eps in {0, 1}^d minus 0 ('full', 2^d - 1 of them)
    or the unit vectors ('face', d of them), with direction delta = s * eps.
    Assumes the leaves tile the root (checked separately).
    """
    balance = tree.balance if balance is None else balance
    anchor = np.asarray(tree.leaf_anchor, dtype=np.int64)
    level = np.asarray(tree.leaf_level, dtype=np.int64)
    d = anchor.shape[1]
    if internal is None:
        internal = _tree_nodes(anchor, level)
    nodes = [np.concatenate([level[:, None], anchor], axis=1)]
    nodes += [np.concatenate([np.full((a.shape[0], 1), lv, np.int64), a], axis=1) for lv, a in internal.items()]
    index = _RowIndex(np.concatenate(nodes))

    cand = np.flatnonzero(level >= 2)
    if cand.size == 0:
        return np.empty(0, np.intp), np.empty((0, d), np.int64)
    a = anchor[cand]
    lv = level[cand]
    parent = a >> 1
    sign = np.where(a & 1, 1, -1).astype(np.int64)
    pside = np.left_shift(np.int64(1), lv - 1)[:, None, None]
    if balance == "face":
        eps = np.eye(d, dtype=np.int64)
    else:
        eps = np.array(list(itertools.product((0, 1), repeat=d))[1:], dtype=np.int64).reshape(-1, d)
    found_dir = np.zeros((cand.size, d), np.int64)
    found = np.zeros(cand.size, dtype=bool)
    step = max(1, _CHUNK_ROWS // cand.size)
    for c0 in range(0, eps.shape[0], step):
        D = sign[:, None, :] * eps[None, c0:c0 + step, :]          # (n, k, d) directions
        H = parent[:, None, :] + D                                 # (n, k, d) at level l - 1
        inside = np.all((H >= 0) & (H < pside), axis=2)
        q = np.concatenate([np.broadcast_to((lv - 1)[:, None, None], H.shape[:2] + (1,)), H], axis=2)
        hit = index.find(q.reshape(-1, d + 1)).reshape(H.shape[:2])
        viol = inside & (hit < 0)
        new = viol.any(axis=1) & ~found
        rows = np.flatnonzero(new)
        found_dir[rows] = D[rows, np.argmax(viol[rows], axis=1)]
        found |= new
    return cand[found], found_dir[found]


def check_tree(tree, *, balance=None) -> list[str]:
    """Defects of a linear 2^d-tree; ``[]`` when it is valid.

    Checked: shapes and dtypes; levels in [0, MAX_TREE_LEVEL] and anchors in
    [0, 2**level); no duplicate leaf; no leaf containing another; leaves covering the
    root exactly (exact integer volume sum); and 2:1 balance of kind ``balance``
    (default ``tree.balance``): 'face' -- leaves sharing a (d-1)-dimensional face piece
    differ by at most one level; 'full' -- leaves touching at all (corners included) do.
    """
    out: list[str] = []
    anchor = np.asarray(tree.leaf_anchor)
    level = np.asarray(tree.leaf_level)
    root_lo = np.asarray(tree.root_lo)
    balance = tree.balance if balance is None else balance
    if anchor.ndim != 2 or anchor.shape[1] < 1 or anchor.dtype != np.int64:
        _defect(out, "tree-shape", f"leaf_anchor must be (m, d) int64 with d >= 1, got {anchor.shape} {anchor.dtype}")
        return out
    m, d = anchor.shape
    if level.shape != (m,) or level.dtype != np.int64:
        _defect(out, "tree-shape", f"leaf_level must be ({m},) int64, got {level.shape} {level.dtype}")
        return out
    if root_lo.shape != (d,) or not np.all(np.isfinite(root_lo)):
        _defect(out, "tree-shape", f"root_lo must be ({d},) and finite, got {root_lo!r}")
        return out
    size = tree.root_size
    if not (np.isfinite(size) and size > 0):
        _defect(out, "tree-shape", f"root_size must be finite and > 0, got {size!r}")
        return out
    if balance not in ("face", "full"):
        _defect(out, "tree-shape", f"balance must be 'face' or 'full', got {balance!r}")
        return out
    if m == 0:
        _defect(out, "tree-cover", "the tree has no leaves")
        return out

    bad = np.flatnonzero((level < 0) | (level > MAX_TREE_LEVEL))
    if bad.size:
        _defect(out, "tree-range", f"leaf levels outside [0, {MAX_TREE_LEVEL}]", bad, "leaves", m)
        return out
    side = np.left_shift(np.int64(1), level)[:, None]
    bad = np.flatnonzero(np.any((anchor < 0) | (anchor >= side), axis=1))
    if bad.size:
        _defect(out, "tree-range", "leaf anchors outside [0, 2**level) (leaf outside the root)", bad, "leaves", m)
        return out

    # duplicates
    rows = np.concatenate([level[:, None], anchor], axis=1)
    order, starts, counts = _group_rows(rows)
    dup = counts > 1
    if dup.any():
        _defect(out, "tree-duplicate-leaf", f"{int(dup.sum())} leaves listed more than once",
                _members(order, counts, dup), "leaves", m)

    # nesting: a leaf that is an ancestor of another leaf
    internal = _tree_nodes(anchor, level)
    nested = np.zeros(m, dtype=bool)
    for lv, cells in internal.items():
        sel = np.flatnonzero(level == lv)
        if sel.size:
            nested[sel] = _RowIndex(cells).find(anchor[sel]) >= 0
    if nested.any():
        _defect(out, "tree-overlap", "leaves containing other leaves", np.flatnonzero(nested), "leaves", m)

    # exact volume, in units of the finest cell: sum_l count_l * 2^(d (L - l)) == 2^(d L)
    depth = int(level.max())
    per_level = np.bincount(level, minlength=depth + 1)
    total = sum(int(c) << (d * (depth - lv)) for lv, c in enumerate(per_level))
    full = 1 << (d * depth)
    if total != full:
        g = math.gcd(total, full)
        _defect(out, "tree-cover", f"leaf volumes sum to {total // g}/{full // g} of the root "
                                   f"(gaps or overlaps)")

    if out:  # balance assumes an exact tiling
        return out
    small, direction = _balance_violations(tree, balance, internal)
    if small.size:
        leaf_index = _RowIndex(rows)
        items = []
        for b, dlt in zip(small[:MAX_REPORTED], direction[:MAX_REPORTED]):
            k = int(level[b])
            nb = anchor[b] + dlt
            big = -1
            for lv in range(k - 2, -1, -1):
                hit = leaf_index.find(np.concatenate([[lv], nb >> (k - lv)])[None, :])[0]
                if hit >= 0:
                    big = int(hit)
                    break
            items.append(f"leaf {int(b)} (level {k}) next to leaf {big} (level "
                         f"{int(level[big]) if big >= 0 else '?'}) in direction {dlt.tolist()}")
        what = "across a (d-1)-face" if balance == "face" else "touching (any face dimension)"
        _defect(out, "balance", f"balance={balance!r} violated: {small.size} leaves have a neighbour {what} "
                                f"at least 2 levels larger, e.g. " + "; ".join(items)
                                + ("; ..." if small.size > MAX_REPORTED else ""))
    return out


def assert_valid_tree(tree, *, balance=None) -> None:
    """Raise AssertionError listing the defects of ``tree`` if :func:`check_tree` finds any."""
    defects = check_tree(tree, balance=balance)
    if defects:
        raise AssertionError(f"invalid tree {tree!r}:\n  " + "\n  ".join(defects))
