"""A named catalogue of nasty point sets, in any dimension (DESIGN.md, Tests)."""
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
