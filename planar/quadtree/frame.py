"""Section 3's construction frame: a rigid motion that makes the input's diameter
horizontal.

Section 3 (Fig. 4) rotates the coordinates so that the longest segment between two
input points (the diameter) is horizontal; :func:`aligned_frame` builds that motion
from an exact rotating-calipers search (:func:`diameter_pair`), and :class:`Frame`
maps points into it and back.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Frame", "diameter_pair", "aligned_frame"]


@dataclass(frozen=True)
class Frame:
    """A rigid motion: frame coordinates ``y = (x - origin) @ R.T``; back ``x = origin + y @ R``.

    Attributes
    ----------
    origin : (2,) float64
        The input point that the frame's origin is.
    R : (2, 2) float64
        The rotation (rows: the frame's axes in input coordinates).
    """

    origin: np.ndarray
    R: np.ndarray

    @classmethod
    def identity(cls):
        """The exact frame: no motion (nothing is rounded)."""
        return cls(np.zeros(2), np.eye(2))

    @property
    def is_identity(self) -> bool:
        """Whether this is the exact frame (the identity)."""
        return bool(np.all(self.origin == 0) and np.all(self.R == np.eye(2)))

    def to_frame(self, x):
        """Frame coordinates of the points ``x (..., 2)`` (``x`` itself for the identity)."""
        if self.is_identity:
            return x
        d = np.asarray(x) - self.origin
        R = self.R        # written out: numpy's matmul of a (k, 2) by a (2, 2) costs more
        return np.stack([d[..., 0] * R[0, 0] + d[..., 1] * R[0, 1],
                         d[..., 0] * R[1, 0] + d[..., 1] * R[1, 1]], axis=-1)

    def from_frame(self, y, out=None):
        """Back to input coordinates; ``out (k, 2)``: write there (same values)."""
        if self.is_identity:
            if out is None:
                return y
            out[...] = y
            return out
        y = np.asarray(y)
        R, o = self.R, self.origin
        if out is None:
            return np.stack([o[0] + (y[..., 0] * R[0, 0] + y[..., 1] * R[1, 0]),
                             o[1] + (y[..., 0] * R[0, 1] + y[..., 1] * R[1, 1])], axis=-1)
        for j in range(2):
            c = out[..., j]
            np.multiply(y[..., 0], R[0, j], out=c)
            c += y[..., 1] * R[1, j]
            c += o[j]            # o + (a + b): the same roundings as above
        return out


def diameter_pair(points: np.ndarray, hull: np.ndarray) -> tuple[int, int]:
    """Indices of a farthest pair of points (the longest segment between input points).

    Rotating calipers, vectorised: the diameter is attained by an antipodal pair,
    and the vertex antipodal to hull edge e starts the first edge whose direction
    turns by pi or more from e's -- a search in the sorted edge angles.  The three
    vertices around it are tried with both ends of e (rounding of the angles only
    shifts the answer by one).  Distances are compared in float64: only near-equal
    diameters could be confused.

    Parameters
    ----------
    points : (n, 2) float64
        The points.
    hull : (h,) int
        Indices of their convex hull vertices, counter-clockwise.

    Returns
    -------
    (int, int)
        The two row indices, the smaller first.

    References
    ----------
    Eppstein, Section 3: the quadtree is aligned with the longest segment between
    two input points.
    """
    H = points[hull]
    h = len(H)
    c = H.mean(axis=0)
    scale = float(np.abs(H - c).max()) or 1.0
    X = (H - c) / scale
    if h <= 3:
        D = X[:, None, :] - X[None, :, :]
        i, j = divmod(int(np.argmax(np.einsum("ijk,ijk->ij", D, D))), h)
    else:
        t = np.roll(X, -1, axis=0) - X
        ang = np.unwrap(np.arctan2(t[:, 1], t[:, 0]))
        ang2 = np.concatenate([ang, ang + 2 * np.pi])
        j0 = np.searchsorted(ang2, ang + np.pi)            # first edge turned by >= pi
        cand_j = (j0[:, None] + np.array([-1, 0, 1])[None, :]) % h
        ends = np.stack([np.arange(h), (np.arange(h) + 1) % h], axis=1)
        I = np.repeat(ends, 3, axis=1).reshape(h, 2, 3)
        J = np.broadcast_to(cand_j[:, None, :], (h, 2, 3))
        d = X[I] - X[J]
        d2 = np.einsum("...k,...k->...", d, d)
        k = int(np.argmax(d2))
        i, j = int(I.ravel()[k]), int(J.ravel()[k])
    a, b = int(hull[i]), int(hull[j])
    return (a, b) if a < b else (b, a)


def aligned_frame(points: np.ndarray, hull: np.ndarray, turn: float = 0.0) -> Frame:
    """Section 3's frame: rotated so that the diameter is horizontal, the origin at its
    first endpoint.

    Parameters
    ----------
    points : (n, 2) float64
        The input points.
    hull : (h,) int
        Indices of their convex hull vertices, counter-clockwise.
    turn : float or None
        Tilt (radians) of the frame off the diameter: used only to retry when the
        rotated frame puts input points within rounding of square sides and corners
        in ways the repair cannot undo (rotated grids); the proof of Theorem 2 "is not
        sensitive to the exact alignment of the quadtree box positions" (Section
        3.2).  None: the exact frame (the identity), for input that any rounded
        rotation would merge (:func:`~planar.quadtree.build_square_tree`).

    Returns
    -------
    Frame

    References
    ----------
    Eppstein, Section 3 (Fig. 4) and Section 3.2.
    """
    if turn is None:
        return Frame.identity()
    a, b = diameter_pair(points, hull)
    u = points[b] - points[a]
    u = u / np.hypot(u[0], u[1])
    if turn:
        c, s = np.cos(turn), np.sin(turn)
        u = np.array([u[0] * c - u[1] * s, u[0] * s + u[1] * c])
    R = np.array([[u[0], u[1]], [-u[1], u[0]]])
    return Frame(points[a].copy(), R)
