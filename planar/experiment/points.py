"""The point sets of the experiments: the paper's constructions (Theorems 6, 7, 8),
moved rigidly per seed, and random points."""
from __future__ import annotations

import math
import zlib

import numpy as np

__all__ = ["DISTRIBUTIONS", "placement", "construction", "make_points"]


def _uniform(n, rng):
    return rng.random((n, 2))


def _clustered(n, rng):
    k = max(2, math.ceil(n ** (1.0 / 3.0)))
    centres = 0.1 + 0.8 * rng.random((k, 2))
    return centres[rng.integers(0, k, n)] + 0.02 * rng.standard_normal((n, 2))


#: ``random`` distributions, ``(n, rng) -> (n, 2)``.
DISTRIBUTIONS = {"uniform": _uniform, "clustered": _clustered}


def placement(name: str, seed) -> tuple[float, np.ndarray]:
    """The rigid motion of seed ``seed`` for construction ``name``.

    Seed 0 (or ``None``) is the identity; other seeds draw an angle in ``[0, 2 pi)``
    and a shift in ``[0, 1)^2`` that depend only on ``(seed, name)``, so that no
    measured trend is an artefact of the construction's alignment with the quadtree
    grid.

    Parameters
    ----------
    name : str
        The construction (``"theorem6"``, ``"theorem7"``, ``"theorem8"``).
    seed : int or None
        The placement's seed.

    Returns
    -------
    tuple of (float, ndarray)
        ``(angle, shift)``: the rotation angle in radians and the shift, shape ``(2,)``.

    Examples
    --------
    >>> placement("theorem7", 0)
    (0.0, array([0., 0.]))
    >>> placement("theorem7", 3)[0] == placement("theorem7", 3)[0] != placement("theorem7", 4)[0]
    True
    """
    if not seed:
        return 0.0, np.zeros(2)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))
    return float(rng.uniform(0.0, 2.0 * math.pi)), rng.random(2)


def construction(name: str, n: int) -> np.ndarray:
    """The paper's point set ``name`` with ``n`` points, as the paper places it.

    Parameters
    ----------
    name : str
        ``"theorem6"`` (:func:`planar.constructions.theorem6` with the short side
        ``x = theorem6_x(n)``), ``"theorem7"`` (points on the unit circle) or
        ``"theorem8"`` (a flat convex chain).
    n : int
        Number of points.

    Returns
    -------
    ndarray, shape (n, 2)

    Raises
    ------
    ValueError
        For an unknown construction.

    References
    ----------
    Eppstein, Approximating the Minimum Weight Steiner Triangulation, Section 4,
    Theorems 6, 7 and 8.
    """
    from .. import constructions as C
    if name == "theorem6":
        return C.theorem6(n, C.theorem6_x(n))
    if name == "theorem7":
        return C.theorem7(n)
    if name == "theorem8":
        return C.theorem8(n)
    raise ValueError(f"unknown construction {name!r}")


def make_points(name: str, n: int, seed=0, dist: str = "uniform") -> np.ndarray:
    """The points of one run.

    Parameters
    ----------
    name : str
        A construction: the paper's point set, moved by :func:`placement` (``seed`` 0
        or ``None``: as constructed).  ``"random"``: ``n`` points of ``dist`` drawn
        from a generator seeded by ``(seed, n, dist)``.
    n : int
        Number of points.
    seed : int or None
        The placement (constructions) or the generator's seed (``random``).
    dist : str
        ``random`` only: a key of :data:`DISTRIBUTIONS`.

    Returns
    -------
    ndarray, shape (n, 2)

    Raises
    ------
    ValueError
        For an unknown distribution or construction.

    Examples
    --------
    >>> p = make_points("theorem7", 8, seed=0)
    >>> np.allclose(np.hypot(p[:, 0], p[:, 1]), 1.0)
    True
    >>> q = make_points("theorem7", 8, seed=1)          # rotated and shifted
    >>> np.allclose(np.linalg.norm(q[1:] - q[:-1], axis=1), np.linalg.norm(p[1:] - p[:-1], axis=1))
    True
    """
    n = int(n)
    if name == "random":
        if dist not in DISTRIBUTIONS:
            raise ValueError(f"unknown distribution {dist!r}; expected one of {', '.join(DISTRIBUTIONS)}")
        ss = np.random.SeedSequence([int(seed or 0), n, zlib.crc32(dist.encode())])
        return np.ascontiguousarray(DISTRIBUTIONS[dist](n, np.random.default_rng(ss)))
    P = construction(name, n)
    angle, shift = placement(name, seed)
    if angle == 0.0 and not shift.any():
        return P
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s], [s, c]])
    return np.ascontiguousarray(P @ R.T + shift)
