"""The validator's combinatorial passes: facets (who shares which facet, from which
side) and edges, in buckets of bounded size.

Facets.  Facet ``k`` of a simplex is its sorted vertex row without column ``k``.
Whether the two simplices sharing a facet lie on opposite sides of it is decided
without geometry: for a simplex of orientation sign ``o`` whose vertex row has
inversion parity ``p``, the oriented simplex (sorted facet, apex) has orientation
``o * (-1)**(p + d - k)`` (moving the apex from sorted position ``k`` to the end
takes ``d - k`` transpositions).  Two simplices lie on opposite sides of their
common facet exactly when these signs differ -- the same exact answer as
evaluating both orientations, from the orientation signs already decided.  The
sign is stored as the lowest bit of the facet's packed key, so after one sort a
valid interior facet is a pair of keys ``2f, 2f + 1`` and a boundary facet a
single key.

Buckets.  Keys pack the vertex ids (``b`` bits each) into one int64.  When they
do not fit, or the facets are too many to sort at once, the facets are split by
the high bits of their smallest vertex id: a bucket's keys share those bits and
drop them, and each bucket is sorted on its own (memory bounded by
:data:`BUCKET_ITEMS` keys).
"""
from __future__ import annotations

import numpy as np

from ._check_rows import group_rows, members
from ._threads import run

__all__ = ["facet_pass", "facet_rows_pass", "simplex_edges_keys", "BUCKET_ITEMS"]

#: At most about this many keys are sorted at once (8 bytes each, plus owners).
BUCKET_ITEMS = 1 << 22

_KEY_BITS = 63          # non-negative int64


def id_bits(n: int) -> int:
    return max(1, int(n - 1).bit_length())


def bucket_bits(n_items: int, bits_needed: int, b: int):
    """High bits of the smallest vertex id to bucket by: enough to fit the keys in
    :data:`_KEY_BITS` and the buckets in :data:`BUCKET_ITEMS`; None if impossible."""
    need = max(0, bits_needed - _KEY_BITS)
    hb = max(need, int(max(n_items, 1) - 1).bit_length() - BUCKET_ITEMS.bit_length() + 2)
    hb = min(hb, b, 12)
    return None if hb < need else hb


def _groups(col: np.ndarray, shift: int, nb: int):
    """Stable grouping of rows by ``col >> shift`` into ``nb`` buckets: ``(order, starts)``."""
    if nb == 1:
        return np.arange(len(col)), np.array([0, len(col)])
    key = (col >> shift).astype(np.int16)
    order = np.argsort(key, kind="stable")
    starts = np.concatenate([[0], np.cumsum(np.bincount(key, minlength=nb))])
    return order, starts


def _pack(cols, b, low_mask):
    """Keys of vertex columns ``cols`` (first column masked by ``low_mask``)."""
    key = cols[0] & low_mask
    for c in cols[1:]:
        key = (key << b) | c
    return key


def facet_pass(Ssorted: np.ndarray, tau: np.ndarray, n_vertices: int):
    """Facets of the simplices ``Ssorted (M, d + 1)`` (rows sorted), with side bits
    ``tau (M,) uint8`` (the bit of facet ``k`` is ``tau ^ (k & 1)``).

    Returns ``(boundary, multiple, same_side, edges)`` or None when the keys cannot
    be packed: ``boundary`` the (owner, k) pairs of facets in one simplex;
    ``multiple`` the owners of facets in more than two simplices; ``same_side`` the
    owner pairs (p, 2) of facets in two simplices from the same side; in 2-D, where
    facets are edges, ``edges`` the buckets ``(lo_key, hi_key, keys)`` of their sorted
    unique keys ``i << b | j`` (as :func:`simplex_edges_keys`), else None.
    """
    M, k1 = Ssorted.shape
    d = k1 - 1
    b = id_bits(n_vertices)
    hb, ib = _facet_buckets(Ssorted, d * b + 1, b)
    if hb is None:
        return None
    nb = 1 << hb
    shift = b - hb
    low_mask = np.int64((1 << shift) - 1)
    # facet 0's smallest vertex is column 1, the others' column 0
    o0, st0 = _groups(Ssorted[:, 0], shift, nb)
    o1, st1 = _groups(Ssorted[:, 1], shift, nb)
    bnd_owner, bnd_k, multi, pairs, edge_keys = [], [], [], [], []

    def bucket(j):                    # on threads: each bucket returns its own findings
        a = o0[st0[j]:st0[j + 1]]
        z = o1[st1[j]:st1[j + 1]]
        found = ([], [], [], [], [])
        if not len(a) and not len(z):
            return found
        Sa, Sz = Ssorted[a].astype(np.int64), Ssorted[z].astype(np.int64)
        ta, tz = tau[a].astype(np.int64), tau[z].astype(np.int64)
        keys = [(_pack([Sa[:, c] for c in range(k1) if c != k], b, low_mask) << 1) | (ta ^ (k & 1))
                for k in range(1, k1)]
        keys.append((_pack([Sz[:, c] for c in range(1, k1)], b, low_mask) << 1) | tz)
        del Sa, Sz
        key = np.concatenate(keys)
        del keys
        owner = np.concatenate([a] * d + [z])
        kk = np.concatenate([np.repeat(np.arange(1, k1), len(a)), np.zeros(len(z), np.int64)])
        if ib:
            key <<= ib
            key |= np.arange(len(key), dtype=np.int64)
            _analyse_indexed(key, ib, owner, kk, *found)
        else:
            _analyse(key, owner, kk, *found)
        if d == 2 and found[4]:           # in 2-D the facets are the edges: keep their keys
            found[4][0] |= (j << shift) << b
        return found

    for f in run(bucket, range(nb), work=M * k1 if nb > 1 else 0):
        bnd_owner += f[0]
        bnd_k += f[1]
        multi += f[2]
        pairs += f[3]
        edge_keys.append(f[4][0] if f[4] else np.empty(0, np.int64))
    boundary = (np.concatenate(bnd_owner) if bnd_owner else np.empty(0, np.int64),
                np.concatenate(bnd_k) if bnd_k else np.empty(0, np.int64))
    multiple = np.concatenate(multi) if multi else np.empty(0, np.int64)
    same = np.concatenate(pairs) if pairs else np.empty((0, 2), np.int64)
    edges = None
    if d == 2:
        edges = [(((j << shift) << b), (((j + 1) << shift) << b), k) for j, k in enumerate(edge_keys)]
    return boundary, multiple, same, edges


def facet_rows_pass(Ssorted: np.ndarray, tau: np.ndarray, n_vertices: int):
    """:func:`facet_pass` for vertex ids too wide to pack into one int64 key (d >= 4
    with many vertices): the same buckets by the high bits of each facet's smallest
    vertex id, so that every copy of a facet lands in one bucket and no bucket holds
    much more than :data:`BUCKET_ITEMS` facets, each grouped as rows
    (:func:`ndtree._check_rows.group_rows`, exact).

    Parameters
    ----------
    Ssorted : (M, d + 1) int ndarray
        The simplices' vertex rows, each sorted.
    tau : (M,) uint8 ndarray
        Side bits, as for :func:`facet_pass`.
    n_vertices : int
        Number of vertices (ids are below it).

    Returns
    -------
    tuple
        ``(boundary, multiple, same_side, None)`` as :func:`facet_pass`.
    """
    M, k1 = Ssorted.shape
    d = k1 - 1
    b = id_bits(n_vertices)
    hb = 0
    while hb < min(b, 15):
        shift = b - hb
        c0 = np.bincount(Ssorted[:, 0] >> shift, minlength=1 << hb)
        c1 = np.bincount(Ssorted[:, 1] >> shift, minlength=1 << hb)
        if int(np.max(d * c0 + c1)) <= BUCKET_ITEMS:
            break
        hb += 1
    nb, shift = 1 << hb, b - hb
    o0, st0 = _groups(Ssorted[:, 0], shift, nb)        # facets 1..d: smallest vertex in column 0
    o1, st1 = _groups(Ssorted[:, 1], shift, nb)        # facet 0: in column 1
    cols = np.arange(k1)

    def bucket(j):
        a, z = o0[st0[j]:st0[j + 1]], o1[st1[j]:st1[j + 1]]
        if not len(a) and not len(z):
            return None
        F = np.concatenate([Ssorted[a][:, cols != k] for k in range(1, k1)] + [Ssorted[z][:, 1:]])
        owner = np.concatenate([a] * d + [z]).astype(np.int64)
        kk = np.concatenate([np.repeat(np.arange(1, k1), len(a)), np.zeros(len(z), np.int64)])
        side = tau[owner] ^ (kk & 1).astype(np.uint8)
        order, starts, counts = group_rows(F.astype(np.int64))
        one = order[starts[counts == 1]]
        multiple = np.unique(owner[members(order, counts, counts > 2)])
        two = np.flatnonzero(counts == 2)
        f1, f2 = order[starts[two]], order[starts[two] + 1]
        bad = side[f1] == side[f2]
        return owner[one], kk[one], multiple, np.stack([owner[f1[bad]], owner[f2[bad]]], axis=1)

    found = [f for f in run(bucket, range(nb), work=M * k1 if nb > 1 else 0) if f is not None]
    if not found:
        return (np.empty(0, np.int64), np.empty(0, np.int64)), np.empty(0, np.int64), \
            np.empty((0, 2), np.int64), None
    cat = [np.concatenate([f[i] for f in found]) for i in range(4)]
    return (cat[0], cat[1]), np.unique(cat[2]), cat[3], None


def _facet_buckets(Ssorted, need, b):
    """``(hb, ib)``: bucket by the top ``hb`` bits of the facets' smallest vertex id so
    that the keys fit and no bucket exceeds :data:`BUCKET_ITEMS` facets, and, where the
    keys leave room, ``ib`` low bits for each facet's position in its bucket (the sort
    then carries the owners: no lookup afterwards; 0 when there is no room).
    ``(None, 0)`` when the keys cannot be packed at all."""
    M, k1 = Ssorted.shape
    hb = max(0, need - _KEY_BITS)
    fallback = None
    while hb <= min(b, 12):
        shift = b - hb
        if hb:
            c0 = np.bincount(Ssorted[:, 0] >> shift, minlength=1 << hb)
            c1 = np.bincount(Ssorted[:, 1] >> shift, minlength=1 << hb)
            fmax = int(np.max((k1 - 1) * c0 + c1))
        else:
            fmax = M * k1
        if fmax <= BUCKET_ITEMS:
            ib = max(1, (fmax - 1).bit_length())
            if need - hb + ib <= _KEY_BITS:
                return hb, ib
            if fallback is None:
                fallback = hb
            if hb >= 10:
                break
        hb += 1
    return (fallback, 0) if fallback is not None else (None, 0)


def _analyse_indexed(sk, ib, owner, kk, bnd_owner, bnd_k, multi, pairs, uniq):
    """:func:`_analyse` for keys ``(facet << 1 | side) << ib | position``: sorted, the
    positions come with them."""
    sk.sort()
    pos = sk & ((1 << ib) - 1)
    sk >>= ib
    f = sk >> 1
    start = np.flatnonzero(np.concatenate([[True], f[1:] != f[:-1]]))
    count = np.diff(np.append(start, len(sk)))
    uniq.append(f[start])
    one = count == 1
    two = count == 2
    second = sk[np.minimum(start + 1, len(sk) - 1)]
    bad2 = two & (((sk[start] & 1) == 1) | ((second & 1) == 0))
    many = count > 2
    if one.any():
        hit = pos[start[one]]
        bnd_owner.append(owner[hit])
        bnd_k.append(kk[hit])
    if many.any():
        multi.append(np.unique(owner[pos[np.repeat(many, count)]]))
    if bad2.any():
        s2 = start[bad2]
        pairs.append(np.stack([owner[pos[s2]], owner[pos[s2 + 1]]], axis=1))


def _analyse(key, owner, kk, bnd_owner, bnd_k, multi, pairs, uniq):
    """Sort one bucket's facet keys and sort out its boundary, multiple and same-side facets."""
    sk = np.sort(key)
    f = sk >> 1
    start = np.flatnonzero(np.concatenate([[True], f[1:] != f[:-1]]))
    count = np.diff(np.append(start, len(sk)))
    uniq.append(f[start])
    one = count == 1
    two = count == 2
    # a pair from opposite sides is 2f, 2f + 1: the first key even, the second odd
    second = sk[np.minimum(start + 1, len(sk) - 1)]
    bad2 = two & (((sk[start] & 1) == 1) | ((second & 1) == 0))
    many = count > 2
    occ = key >> 1
    if one.any():
        bk = f[start[one]]
        hit = _member(bk, occ)
        bnd_owner.append(owner[hit])
        bnd_k.append(kk[hit])
    if many.any():
        multi.append(np.unique(owner[_member(f[start[many]], occ)]))
    if bad2.any():
        hit = _member(f[start[bad2]], occ)
        o = owner[hit][np.argsort(occ[hit], kind="stable")]
        pairs.append(o.reshape(-1, 2))


def _sorted_unique(keys):
    """``np.unique`` of an int64 array by an in-place value sort (numpy's hashing
    ``unique`` is slower on large arrays)."""
    keys.sort()
    if len(keys) < 2:
        return keys
    keep = np.empty(len(keys), dtype=bool)
    keep[0] = True
    np.not_equal(keys[1:], keys[:-1], out=keep[1:])
    return keys[keep]


def _member_mask(sorted_keys, q):
    pos = np.minimum(np.searchsorted(sorted_keys, q), len(sorted_keys) - 1)
    return sorted_keys[pos] == q


#: Bits of the bitmap that prefilters :func:`_member` (a 1 MB bool table).
_FILTER_BITS = 20


def _member(sorted_keys, q):
    """Positions of the queries ``q`` found in ``sorted_keys``.  Few keys against many
    queries (the boundary facets of a bucket): a bitmap of the keys' low bits first
    discards almost every query with one gather, then only the candidates are searched."""
    if not len(sorted_keys) or not len(q):
        return np.empty(0, np.intp)
    if 16 * len(sorted_keys) < len(q):
        mask = (1 << _FILTER_BITS) - 1
        table = np.zeros(1 << _FILTER_BITS, dtype=bool)
        table[sorted_keys & mask] = True
        cand = np.flatnonzero(table[q & mask])
        return cand[_member_mask(sorted_keys, q[cand])]
    return np.flatnonzero(_member_mask(sorted_keys, q))


def simplex_edges_keys(Ssorted: np.ndarray, n_vertices: int):
    """The simplices' unique edges as sorted packed keys ``i << b | j`` (``i < j``),
    one array per bucket of ``i``'s high bits; None when the keys do not fit.

    Returns ``(b, nb, bucket)``: ``bucket(j)`` for ``j < nb`` gives ``(lo_key, hi_key,
    keys)``, the bucket's key range and its sorted unique keys.
    """
    M, k1 = Ssorted.shape
    b = id_bits(n_vertices)
    if 2 * b > _KEY_BITS:
        return None
    pairs = [(i, j) for i in range(k1) for j in range(i + 1, k1)]
    hb = bucket_bits(M * len(pairs), 2 * b, b)
    if hb is None:
        return None
    nb = 1 << hb
    shift = b - hb
    groups = [_groups(Ssorted[:, i], shift, nb) for i in range(k1 - 1)]

    def bucket(j):
        parts = []
        for i in range(k1 - 1):
            o, st = groups[i]
            rows = Ssorted[o[st[j]:st[j + 1]]].astype(np.int64)
            for jj in range(i + 1, k1):
                parts.append((rows[:, i] << b) | rows[:, jj])
        keys = _sorted_unique(np.concatenate(parts)) if parts else np.empty(0, np.int64)
        return (j << shift) << b, ((j + 1) << shift) << b, keys

    return b, nb, bucket
