"""The measures a local move is judged by: exact orientation, angles against the
bounds the result must keep, and edge lengths, all on coordinate triples so that a
moved vertex's candidate position is judged before it is written.

Lengths and angles are computed on coordinates divided by one power of two for the
whole mesh (:func:`planar.result.pow2_scale`: exact), so they neither overflow near
float64's largest values nor lose bits near its smallest.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ndtree.predicates import orient2d

from ..result import corner_angles as triple_angles   # the measure the results are judged by

__all__ = ["AngleBounds", "positive", "triple_angles", "angles_ok", "lengths"]

#: Margin (degrees) under an open bound such as nonobtuse's ``< 90``: the float
#: angle is accurate to ~1e-13 degrees, so an angle measured this far below the bound
#: is below it exactly (the validator decides acuteness exactly).
OPEN_MARGIN = 1e-7


#: Degrees by which the moves tighten every bound: the validator and
#: :func:`triple_angles` measure angles to ~1e-13 degrees, so an angle accepted this far
#: inside a bound is inside it however it is measured.
BOUND_MARGIN = 1e-10


@dataclass(frozen=True)
class AngleBounds:
    """The angles every triangle a move creates must have: ``lo <= angle <= hi``
    (``angle < hi`` when ``hi_open``; Theorem 4's [36, 80], Theorem 5's < 90)."""

    lo: float
    hi: float
    hi_open: bool = False

    @property
    def hi_effective(self) -> float:
        return self.hi - OPEN_MARGIN if self.hi_open else self.hi

    def describe(self) -> str:
        return f"[{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'} degrees"


def positive(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Whether the triangles ``(A, B, C)`` turn strictly counter-clockwise, decided
    exactly (:func:`ndtree.predicates.orient2d`): the validity test of every move.

    Parameters
    ----------
    A, B, C : (k, 2) float64
        The corners.

    Returns
    -------
    (k,) bool
    """
    if len(A) == 0:
        return np.zeros(0, dtype=bool)
    return orient2d(A, B, C) > 0


def angles_ok(A, B, C, bounds: AngleBounds | None, scale: float) -> np.ndarray:
    """Whether every angle of the triangles ``(A, B, C)`` lies within ``bounds``.

    Decided without trigonometry per angle: with ``c = |a x b|`` and ``d = a . b`` for
    the two edge vectors at a corner, the angle is at least ``lo`` exactly when
    ``c cos(lo) - d sin(lo) >= 0`` and at most ``hi`` when ``d sin(hi) - c cos(hi) >= 0``
    (the sines of ``angle - lo`` and ``hi - angle``, scaled).  The bounds are first
    tightened by :data:`BOUND_MARGIN`, so an accepted angle is inside them also as
    :func:`triple_angles` measures it.  Only meaningful for triangles that are
    :func:`positive` (a degenerate corner passes).

    Parameters
    ----------
    A, B, C : (k, 2) float64
        The corners.
    bounds : AngleBounds or None
        None accepts every triangle.
    scale : float
        A power of two near the coordinates' magnitude.

    Returns
    -------
    (k,) bool
    """
    if bounds is None or len(A) == 0:
        return np.ones(len(A), dtype=bool)
    lo = np.radians(bounds.lo + BOUND_MARGIN) if bounds.lo > 0 else None
    hi = np.radians(bounds.hi_effective - BOUND_MARGIN) if bounds.hi_effective < 180 else None
    V = [np.asarray(X, dtype=np.float64) / scale for X in (A, B, C)]
    ok = np.ones(len(V[0]), dtype=bool)
    for i in range(3):
        a = V[(i + 1) % 3] - V[i]
        b = V[(i + 2) % 3] - V[i]
        cross = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
        if lo is not None:
            ok &= cross * np.cos(lo) - dot * np.sin(lo) >= 0
        if hi is not None:
            ok &= dot * np.sin(hi) - cross * np.cos(hi) >= 0
    return ok


def lengths(A: np.ndarray, B: np.ndarray, scale: float) -> np.ndarray:
    """The lengths ``|B - A|`` in units of ``scale`` (each coordinate divided first,
    so differences of values near float64's largest do not overflow).

    Parameters
    ----------
    A, B : (k, 2) float64
        The endpoints.
    scale : float
        A power of two.

    Returns
    -------
    (k,) float64
    """
    D = np.asarray(B, dtype=np.float64) / scale - np.asarray(A, dtype=np.float64) / scale
    return np.hypot(D[:, 0], D[:, 1])
