"""Exact power-of-two prescaling at the entry points, for coordinates near the ends
of float64's range.

The constructions (the tree of Section 2.1, its triangulation, the planar variants
of Sections 2-3) form differences, products of differences and squared lengths of
the coordinates.  Near float64's largest values these overflow (an extent
``x_max - x_min`` of points spanning +-1.7e308 is already infinite); among subnormal
values they lose their relative precision (products of 1e-310 underflow to 0).
Multiplying every coordinate by ``2**e`` is exact for normal values and commutes
with every rounding of the construction, so the entry points build on
``points * 2**e`` with ``e`` chosen to bring the magnitudes into
``[2**-SAFE_EXP, 2**SAFE_EXP]``, and map the result back:

* the input rows are put back bitwise (the caller's values, not a round trip);
* the Steiner points are multiplied by ``2**-e``; one whose value does not survive
  that exactly (it would overflow, or round to a subnormal) cannot be delivered,
  and a ``ValueError`` names it;
* the tree's root box, a planar result's domain and frame, and edge lengths follow;
* scaling down is exact only for coordinates that stay normal: where some input
  coordinate would round (1e-300 among coordinates of 1e180), the construction runs
  at the input's own magnitude instead, and its result is kept only when the
  validator accepts it; otherwise a ``ValueError`` names the rows.

Inputs already in the safe range are left alone (``e = 0``): their results are the
same bitwise with and without this module.
"""
from __future__ import annotations

import copy
import sys

import numpy as np

from ._input import format_rows

__all__ = ["SAFE_EXP", "NotRepresentable", "scale_exponent", "prescale", "rounded_rows", "rounding_error",
           "build_scaled", "unscale_tree", "unscale_result"]

#: Coordinates are brought to at most ``2**SAFE_EXP`` in magnitude and extents to at
#: least ``2**-SAFE_EXP``: fourth powers (in-circle determinants, squared areas) of
#: such values stay normal, with room to spare.
SAFE_EXP = 128


def scale_exponent(P: np.ndarray) -> int:
    """The ``e`` for which ``P * 2**e`` lies in the safe range; 0 when ``P`` already does.

    Too large (largest magnitude above ``2**SAFE_EXP``): ``e`` brings it down to
    ``2**SAFE_EXP``, the least shift, so that the fewest small coordinates reach the
    subnormal range (where the product would round).  Too small (largest extent below
    ``2**-SAFE_EXP``): ``e`` brings the extent to about 1, but never the magnitude
    above ``2**SAFE_EXP``.  The extent is ``hi - lo`` below ``2**1022`` (exact among
    subnormals, where halving would round a 1-ulp extent ``2**-1074`` to 0) and
    ``hi / 2 - lo / 2`` above (which cannot overflow).
    """
    if not P.size:
        return 0
    # column by column: numpy reduces an (N, d) array along axis 0 several times slower
    lo = np.array([P[:, k].min() for k in range(P.shape[1])])
    hi = np.array([P[:, k].max() for k in range(P.shape[1])])
    mag = float(np.max(np.maximum(np.abs(lo), np.abs(hi))))
    if not np.isfinite(mag):
        return 0
    if mag < 2.0 ** 1022:                               # exact for subnormals, cannot overflow
        ext = float(np.max(hi - lo))
        e_ext = int(np.frexp(ext)[1])                   # extent < 2**e_ext
    else:                                               # halves of normal values are exact
        ext = float(np.max(hi * 0.5 - lo * 0.5))
        e_ext = int(np.frexp(ext)[1]) + 1
    if not ext > 0:
        return 0
    e_mag = int(np.frexp(mag)[1])                       # mag < 2**e_mag
    if e_mag > SAFE_EXP:
        return SAFE_EXP - e_mag
    if e_ext < -SAFE_EXP:
        return min(-e_ext, SAFE_EXP - e_mag)
    return 0


def prescale(P: np.ndarray):
    """``(P * 2**e, e)`` with ``e`` from :func:`scale_exponent` (``P`` itself when 0).

    Raises ``ValueError`` naming two rows that the scaling would merge (they differ
    only in bits below the subnormal range once the extent is brought into range).
    """
    e = scale_exponent(P)
    if e == 0:
        return P, 0
    Q = np.ldexp(P, e)
    if e < 0:
        from ._input import first_duplicate_pair
        pair = first_duplicate_pair(Q)
        if pair is not None:
            i, j = pair
            raise ValueError(f"points {i} and {j} differ by less than float64 resolves at the scale of "
                             f"the points' magnitude ({float(np.abs(P).max()):.3g}): their difference "
                             "is below 2**-1074 of it; move them apart or the points towards the origin")
    return Q, e


class NotRepresentable(ValueError):
    """A value of the construction has no float64 at the input's magnitude."""


def rounded_rows(P: np.ndarray, Q: np.ndarray, e: int) -> np.ndarray:
    """Rows of ``P`` that ``Q = P * 2**e`` does not hold exactly.

    Scaling down (``e < 0``) rounds a coordinate that lands below float64's normal
    range (a point at 1e-300 among points at 1e180, scaled by 2**-472): the built
    frame would place that point elsewhere than the caller's row, and a result mapped
    back would not be a triangulation of the caller's points.
    """
    if e >= 0:
        return np.empty(0, dtype=np.intp)
    return np.flatnonzero((np.ldexp(Q, -e) != P).any(axis=1))


def build_scaled(build, pts, validate=None):
    """``build(pts)`` at the exact scale of :func:`prescale`, mapped back by
    :func:`unscale_result`.

    Where the scale is not exact for every input coordinate (:func:`rounded_rows`),
    or the input is tiny (``e > 0``) and some Steiner point has no exact float64 at
    its magnitude, the construction in the input's own arithmetic is tried instead
    and kept when ``validate(tri, pts)`` finds no defect.  Otherwise a
    :class:`NotRepresentable` error is raised, also when that attempt fails (a
    refusal, or an internal or arithmetic error of constructions whose numerics
    assume the safe range): the documented refusal is the scale's inexactness or the
    Steiner points' lack of a float64, not the attempt's failure.
    """
    work, e = prescale(pts)
    lost = rounded_rows(pts, work, e)
    if lost.size:
        return _native_or_raise(build, pts, validate, rounding_error(pts, lost, e))
    tri = build(work)
    try:
        return unscale_result(tri, pts, e)
    except NotRepresentable as exc:
        if e <= 0 or validate is None:
            raise
        return _native_or_raise(build, pts, validate, exc)


def rounding_error(P, rows, e):
    """The refusal for input rows the exact scale ``2**e`` would round."""
    mag = float(np.abs(P).max())
    return NotRepresentable(
        f"input rows {format_rows(rows)}: the exact scale would round their coordinates "
        f"(2**{e} times the input brings coordinates up to {mag:.3g} to a safe magnitude, "
        "and takes these below float64's normal range), and the construction at the "
        "input's own magnitude failed; translate the points or set such coordinates to 0")


def _native_or_raise(build, pts, validate, exc):
    """``build(pts)`` without scaling, if ``validate`` accepts it; else raise ``exc``."""
    try:
        native = build(pts)
    except (ValueError, RuntimeError, ArithmeticError):
        raise exc from None
    if validate is not None and not validate(native, pts):
        return native
    raise exc


def _unscale(values, e, what, offset=0):
    """``values * 2**-e``, checked exact: raises :class:`NotRepresentable` naming the
    rows (plus ``offset``) whose value overflows or rounds."""
    with np.errstate(over="ignore"):                 # overflow: refused just below
        out = np.ldexp(values, -e)
        ok = np.isfinite(out) & (np.ldexp(out, e) == values)
    if out.ndim > 1:
        ok = ok.all(axis=tuple(range(1, out.ndim)))
    if not np.all(ok):
        bad = np.flatnonzero(~np.atleast_1d(ok)) + offset
        side = ("beyond float64's largest value: the region the construction covers overflows "
                "float64" if e < 0 else "below float64's normal range: they would round to subnormals")
        raise NotRepresentable(f"{what} {format_rows(bad)} lie {side} at the input's magnitude "
                               f"(built exactly at 2**{e} times the input); scale the points "
                               f"{'down' if e < 0 else 'up'} by a power of two (exact) and the "
                               "result back")
    return out


def unscale_tree(tree, e):
    """A copy of the tree with its root box in input units (a tree built on
    ``points * 2**e``); the built tree itself stays in built units, for the lazy
    length and edge extractors of a result that still refer to it."""
    if tree is None or e == 0:
        return tree
    lo = _unscale(np.asarray(tree.root_lo, dtype=np.float64), e, "the root box's lowest corner coordinates")
    size = _unscale(np.array([tree.root_size]), e, "the root box side")
    lo.setflags(write=False)
    out = copy.copy(tree)
    out.root_lo = lo
    out.root_size = float(size[0])
    out.frame_exponent = tree.frame_exponent + e
    for name in ("leaf_lo", "leaf_size"):
        out.__dict__.pop(name, None)             # cached in built units
    return out


def unscale_result(tri, original: np.ndarray, e: int):
    """A triangulation built on ``original * 2**e`` in input units: the input rows are
    ``original`` bitwise, Steiner points exactly ``2**-e`` times theirs (else
    ``ValueError`` naming them), root box, edge lengths, and a planar result's domain
    and frame likewise."""
    if e == 0:
        return tri
    n = len(original)
    P = np.empty(tri.points.shape)
    P[:n] = original
    P[n:] = _unscale(np.asarray(tri.points[n:]), e, "Steiner points (output rows)", offset=n)
    P.setflags(write=False)
    tri.points = P
    try:
        tri.tree = unscale_tree(tri.tree, e)
    except NotRepresentable:
        if len(tri.points[0]) != 2:
            raise
        tri.tree = None          # a planar result's root square lies beyond float64: no tree
    if getattr(tri, "_length_fn", None) is not None:
        fn = tri._length_fn

        def length():
            with np.errstate(over="ignore"):     # a total beyond float64's largest is inf
                return float(np.ldexp(fn(), -e))
        tri._length_fn = length
    if getattr(tri, "_edges_fn", None) is not None:
        fe = tri._edges_fn

        def edges():
            got = fe()
            if isinstance(got, tuple):
                with np.errstate(over="ignore"):
                    return got[0], np.ldexp(got[1], -e)
            return got
        tri._edges_fn = edges
    for name in ("edge_lengths", "total_edge_length"):
        tri.__dict__.pop(name, None)             # cached in built units: recomputed on demand
    dom = getattr(tri, "domain", None)
    if dom is not None and hasattr(dom, "vertices"):
        V = _unscale(np.asarray(dom.vertices), e, "the vertices of the covered region (domain)")
        try:
            with np.errstate(over="ignore"):         # an infinite scale: ValueError below
                scale = float(np.ldexp(dom.scale, -e))
            tri.domain = type(dom)(V, scale=scale)
        except ValueError:
            raise NotRepresentable(
                "the region the triangulation covers (its domain) has an extent beyond float64's "
                f"largest value at the input's magnitude (built exactly at 2**{e} times the input); "
                "scale the points down by a power of two (exact) and the result back") from None
    frame = getattr(tri, "frame", None)
    if frame is not None and hasattr(frame, "origin"):
        tri.frame = type(frame)(_unscale(np.asarray(frame.origin), e, "the frame origin"), frame.R)
    return tri
