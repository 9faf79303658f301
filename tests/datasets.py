"""A named catalogue of nasty point sets, in any dimension: the inputs every builder is
judged on by the validator (CONTRIBUTING.md, "Correct first")."""
import numpy as np


def uniform(n, d, rng):
    return rng.random((n, d))


def clustered(n, d, rng):
    centres = rng.random((4, d))
    return centres[rng.integers(0, 4, n)] + 0.01 * rng.standard_normal((n, d))


def grid_corners(n, d, rng):
    """Points exactly on dyadic grid positions: they coincide with leaf corners."""
    k = max(2, int(round(n ** (1.0 / d))))
    k = 1 << int(np.ceil(np.log2(k)))
    axes = [np.arange(k + 1) / k] * d
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
    return g[rng.permutation(len(g))[:max(n, 2)]]


def root_faces(n, d, rng):
    """Points on the faces and at the corners of the unit cube (the root's boundary)."""
    corners = np.array([[(m >> i) & 1 for i in range(d)] for m in range(1 << d)], dtype=float)
    p = rng.random((n, d))
    axis = rng.integers(0, d, n)
    p[np.arange(n), axis] = rng.integers(0, 2, n)
    return np.unique(np.concatenate([corners, p]), axis=0)


def collinear(n, d, rng):
    t = np.sort(rng.random(n))
    direction = np.linspace(1.0, 0.3, d)
    return np.outer(t, direction) + 0.25


def cocircular(n, d, rng):
    """On the unit sphere (Theorem 7's family, in d dimensions)."""
    if d == 1:
        return np.array([[-1.0], [1.0]])
    if d == 2:
        a = 2 * np.pi * np.arange(n) / n
        return np.stack([np.cos(a), np.sin(a)], axis=1)
    x = rng.standard_normal((n, d))
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def tiny_separation(n, d, rng):
    """Pairs of points 1e-12 apart."""
    base = rng.random((max(1, n // 2), d))
    offset = np.zeros(d)
    offset[0] = 1e-12
    return np.concatenate([base, base + offset])


def huge(n, d, rng):
    return 1e200 * (rng.random((n, d)) - 0.5)


def tiny(n, d, rng):
    return 1e-200 * rng.random((n, d))


def mixed_scales(n, d, rng):
    """A tight cluster (1e-7) next to points spread over the unit cube."""
    far = rng.random((n - n // 2, d))
    near = 0.5 + 1e-7 * rng.random((n // 2, d))
    return np.concatenate([far, near])


def offset_far(n, d, rng):
    """Points far from the origin relative to their extent."""
    return 1e5 + rng.random((n, d))


CATALOGUE = {f.__name__: f for f in [uniform, clustered, grid_corners, root_faces, collinear,
                                     cocircular, tiny_separation, huge, tiny, mixed_scales,
                                     offset_far]}


def make(name, n, d, seed=0):
    rng = np.random.default_rng(seed)
    p = CATALOGUE[name](n, d, rng)
    # the catalogue promises distinct points
    _, first = np.unique(p, axis=0, return_index=True)
    return np.ascontiguousarray(p[np.sort(first)])


# --- fuzzing recipes -----------------------------------------------------------------------
# A recipe is a plain tuple of components and transforms (hypothesis draws it in
# tests/test_fuzz.py, so a failure shrinks to a short recipe), built here with numpy:
#   ("uniform", k, seed)            k points uniform in [0, 1)^d
#   ("dyadic", k, m, seed)          k points on the dyadic grid j / 2^m of the unit cube,
#                                   j in [0, 2^m]: on grid lines, root faces and corners
#   ("faces", k, seed)              k points with one coordinate exactly 0 or 1 (root faces)
#   ("ulp", k, ulps, seed)          ulp neighbours of k points already there (nextafter,
#                                   +-ulps steps along a random non-empty set of axes)
#   ("cluster", k, depth, seed)     nested clusters at scales 1e-1 .. 1e-depth around a
#                                   point already there, k points at every scale
#   ("near", k, s, seed)            k points 10^-s away from points already there, along
#                                   one random axis
#   ("edge", k, s, seed)            k points on segments between two points already there,
#                                   moved off them by 10^-s in a random direction (nearly
#                                   collinear triples, points just off hull edges)
#   ("sep300", k)                   k points 1e-300 apart next to the origin (representable
#                                   only there: 0.5 + 1e-300 == 0.5)
#   ("dup", k, seed)                k exact copies of rows already there (a 0.0 copied as -0.0)
# Transforms, applied to the whole set in order:
#   ("scale2", e)                   multiply by 2^e (exact unless it under- or overflows:
#                                   subnormals for e < -1022, near-overflow for e > 1000)
#   ("scale", f)                    multiply by the float f (rounds)
#   ("offset", c)                   add c to every coordinate (rounds)
#   ("mirror", mask)                negate the axes in the bit mask
# Output dtype and layout are separate (see ``as_input``).


def _rows_of(parts, d):
    return np.concatenate(parts) if parts else np.zeros((0, d))


def _component(c, P, d):
    """Rows that component ``c`` adds to the rows ``P`` built so far."""
    kind = c[0]
    if kind == "uniform":
        return np.random.default_rng(c[2]).random((c[1], d))
    if kind == "dyadic":
        rng = np.random.default_rng(c[3])
        return rng.integers(0, (1 << c[2]) + 1, (c[1], d)) / float(1 << c[2])
    if kind == "faces":
        rng = np.random.default_rng(c[2])
        p = rng.random((c[1], d))
        p[np.arange(c[1]), rng.integers(0, d, c[1])] = rng.integers(0, 2, c[1])
        return p
    if kind == "sep300":
        p = np.zeros((c[1], d))
        p[:, 0] = 1e-300 * np.arange(1, c[1] + 1)
        return p
    if not len(P):
        return np.zeros((0, d))
    rng = np.random.default_rng(c[-1])
    base = P[rng.integers(0, len(P), c[1])]
    if kind == "ulp":
        q = base.copy()
        axes = rng.random((c[1], d)) < 0.5
        axes[np.arange(c[1]), rng.integers(0, d, c[1])] = True
        sign = np.where(rng.random((c[1], 1)) < 0.5, -np.inf, np.inf)
        for _ in range(c[2]):
            q = np.where(axes, np.nextafter(q, sign), q)
        return q
    if kind == "near":
        q = base.copy()
        q[np.arange(c[1]), rng.integers(0, d, c[1])] += 10.0 ** -c[2]
        return q
    if kind == "edge":
        other = P[rng.integers(0, len(P), c[1])]
        t = rng.random((c[1], 1))
        return base + t * (other - base) + 10.0 ** -c[2] * rng.standard_normal((c[1], d))
    if kind == "cluster":
        out, centre = [], base
        for s in range(1, c[2] + 1):
            centre = centre + 10.0 ** -s * rng.random(centre.shape)
            out.append(centre)
        return _rows_of(out, d)
    if kind == "dup":
        q = base.copy()
        q[q == 0] = -0.0
        return q
    raise ValueError(f"unknown recipe component {kind!r}")


def _transform(t, P):
    kind = t[0]
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        if kind == "scale2":
            return np.ldexp(P, t[1])
        if kind == "scale":
            return P * t[1]
        if kind == "offset":
            return P + t[1]
        if kind == "mirror":
            sign = np.array([-1.0 if (t[1] >> i) & 1 else 1.0 for i in range(P.shape[1])])
            return P * sign
    raise ValueError(f"unknown recipe transform {kind!r}")


def compose(recipe, d):
    """The float64 ``(n, d)`` points of ``recipe`` (components, then transforms).

    Rows are deduplicated (first occurrence kept) except those a ``"dup"`` component
    adds, so duplicates appear only where the recipe asks for them.
    """
    parts, P = [], np.zeros((0, d))
    dups = []
    for c in recipe:
        if c[0] in ("scale2", "scale", "offset", "mirror"):
            continue
        rows = _component(c, P, d)
        if c[0] == "dup":
            dups.append(rows)
            continue
        parts.append(rows)
        P = _unique_rows(_rows_of(parts, d))
        parts = [P]
    P = _rows_of([P] + dups, d)
    for t in recipe:
        if t[0] in ("scale2", "scale", "offset", "mirror"):
            P = _transform(t, P)
    if not dups:
        P = _unique_rows(P)
    return np.ascontiguousarray(P, dtype=np.float64)


def _unique_rows(P):
    """Rows of ``P`` without repeats (``-0.0 == 0.0``), first occurrences in order."""
    if not len(P):
        return P
    _, first = np.unique(P + 0.0, axis=0, return_index=True)
    return P[np.sort(first)]


def as_input(P, dtype="float64", layout="C"):
    """``P`` as the caller hands it over: ``dtype`` float64, float32 or int64 (rounded),
    ``layout`` "C", "F", "strided" (a non-contiguous view), "readonly" or "list"."""
    with np.errstate(over="ignore", invalid="ignore"):
        if dtype == "float32":
            A = P.astype(np.float32)
        elif dtype == "int64":
            A = np.clip(np.round(P), -2.0**62, 2.0**62).astype(np.int64)
        else:
            A = P.astype(np.float64)
    if layout == "F":
        return np.asfortranarray(A)
    if layout == "strided":
        big = np.zeros((A.shape[0], 2 * A.shape[1]), dtype=A.dtype)
        big[:, ::2] = A
        return big[:, ::2]
    if layout == "readonly":
        A = A.copy()
        A.flags.writeable = False
        return A
    if layout == "list":
        return A.tolist()
    return np.ascontiguousarray(A)
