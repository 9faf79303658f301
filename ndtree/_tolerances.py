"""Every numerical tolerance of the package, each with the reason for its value.

Topology is never decided by a tolerance: tree positions are integers, input
points are classified against grid coordinates by exact float comparisons, and
orientation tests use a floating-point filter with an exact rational fallback
(:mod:`ndtree.predicates`). The values below only guard resolution and filter
errors.
"""
import numpy as np

#: A tree level is usable only while its cell side spans at least this many
#: units in the last place of the largest root coordinate.  Below that, the
#: float grid ``root_lo + root_size * a / 2**level`` stops being strictly
#: increasing and leaf corners would merge; 16 ulps leaves room for the centres
#: of sub-faces a few levels below the leaves (the template resolution).
RESOLUTION_ULPS = 16.0

#: Relative error bound factor of the floating-point orientation filter: a
#: determinant whose magnitude is below ``FILTER_FACTOR * d * eps * prod(row
#: norms)`` is recomputed exactly with rationals.  The rounding error of
#: Gaussian elimination with partial pivoting on d <= 8 rows stays well below
#: this (Higham, Accuracy and Stability, Sec. 9), so the filter never lets a
#: wrong sign through; a larger factor only costs more exact evaluations.
FILTER_FACTOR = 64.0

#: Largest integer grid level (bits per coordinate) used for vertex identity;
#: grid positions must convert to float64 exactly, hence at most 53 bits.
MAX_GRID_BITS = 53

EPS = np.finfo(np.float64).eps

#: Shewchuk's ccwerrboundA = (3 + 16 eps) eps for the 2-D orientation
#: (:func:`ndtree.predicates.orient2d`): with ``detsum = |(a-c)x (b-c)y| +
#: |(a-c)y (b-c)x|`` the float value of orient2d has the exact sign whenever
#: ``|det| > CCW_ERRBOUND_A * detsum`` (Shewchuk, Adaptive Precision
#: Floating-Point Arithmetic and Fast Robust Geometric Predicates, 1997), as long
#: as nothing overflows or underflows.  ``EPS`` is 2**-52, twice Shewchuk's epsilon
#: (the unit roundoff 2**-53), so the bound is conservative: more cases go to the
#: exact path, none with a wrong sign.
CCW_ERRBOUND_A = (3.0 + 16.0 * EPS) * EPS

#: Underflow guard of the 2-D orientation filter: the error bound above assumes
#: no product underflowed, so a ``detsum`` at or below this value (products near
#: the subnormal range, where rounding is absolute, not relative) is not trusted
#: and the sign is computed exactly.  Any value far above the smallest normal
#: (2.2e-308) and far below the scaled products' magnitude works.
ORIENT2D_TINY = 1e-280

#: Shewchuk's iccerrboundA = (10 + 96 eps) eps for the 2-D incircle test
#: (planar's Delaunay flips): with ``permanent`` the sum of the magnitudes of the
#: incircle determinant's products, the float value has the exact sign whenever
#: ``|det| > INCIRCLE_ERRBOUND_A * permanent`` (same reference and assumption as
#: :data:`CCW_ERRBOUND_A`).
INCIRCLE_ERRBOUND_A = (10.0 + 96.0 * EPS) * EPS
