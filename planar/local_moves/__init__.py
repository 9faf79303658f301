"""Post-optimisation of planar triangulations (Section 6 of the paper): local moves that
keep every guarantee -- validity, the covered region, the input points, the angle
bounds, and a total edge length that never grows."""
from .api import improve, VARIANT_BOUNDS, MOVES

__all__ = ["improve", "VARIANT_BOUNDS", "MOVES"]
